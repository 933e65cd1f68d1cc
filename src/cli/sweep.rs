//! `handeye sweep`: vq errors against codebook size (the paper's Fig. 3, and Fig. 4 with a
//! ground truth), written as CSV and plotted.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use handeye::pipeline::{self, SweepPoint};
use handeye::select::{Method, Metric};
use serde::Serialize;

use super::{InputArgs, MethodArgs, load, progress};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: InputArgs,
    #[command(flatten)]
    method: MethodArgs,
    /// Codebook sizes as START:END:STEP (END included when it falls on a step).
    #[arg(long, default_value = "50:1100:50", value_name = "START:END:STEP")]
    codebook: String,
    /// Only this metric [default: both, to compare them].
    #[arg(long, value_parser = super::choice::<Metric>())]
    metric: Option<Metric>,
    /// CSV file to write.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Also plot to this file (.png or .svg).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
}

/// The most codebook sizes one sweep computes.
const MAX_SWEEP_SIZES: usize = 1_000;

/// Parses START:END:STEP into the sizes it names.
pub fn parse_range(text: &str) -> Result<Vec<usize>> {
    let parts: Vec<&str> = text.split(':').collect();
    let numbers: Vec<usize> = parts
        .iter()
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--codebook {text}: expected START:END:STEP, whole numbers"))?;
    let (start, end, step) = match numbers.as_slice() {
        [start, end, step] => (*start, *end, *step),
        [start, end] => (*start, *end, 1),
        [single] => (*single, *single, 1),
        _ => bail!("--codebook {text}: expected START:END:STEP"),
    };
    if start == 0 || step == 0 || end < start {
        bail!("--codebook {text}: START and STEP must be at least 1 and END at least START");
    }
    if start == 1 {
        bail!(
            "--codebook {text}: a codebook of 1 selects one motion, and X needs two with different \
             axes: start at 2"
        );
    }
    let max = handeye::config::MAX_CODEBOOK;
    if end > max {
        bail!("--codebook {text}: END must be at most {max}, the largest codebook handeye allows");
    }
    // Checked before anything is allocated: each size is a whole calibration.
    let count = (end - start) / step + 1;
    if count > MAX_SWEEP_SIZES {
        bail!(
            "--codebook {text} asks for {count} codebook sizes, more than the {MAX_SWEEP_SIZES} \
             a sweep computes: use a larger STEP"
        );
    }
    Ok((start..=end).step_by(step).collect())
}

#[derive(Serialize)]
struct Row {
    metric: &'static str,
    codebook: usize,
    used: usize,
    translation_percent: f64,
    translation_direction_deg: f64,
    rotation_quaternion: f64,
    cardan_x_deg: f64,
    cardan_y_deg: f64,
    cardan_z_deg: f64,
    gt_translation_percent: Option<f64>,
    gt_rotation_quaternion: Option<f64>,
    gt_rotation_deg: Option<f64>,
    seconds: f64,
}

pub fn run(args: Args) -> Result<()> {
    let sizes = parse_range(&args.codebook)?;
    let metrics = match args.metric {
        Some(metric) => vec![metric],
        None => vec![Metric::Hemisphere, Metric::Axial],
    };
    let mut config = args.method.config(&args.input, sizes[0], None, Method::Vq);
    config.validate()?;
    if let Some(plot) = &args.plot {
        handeye::session::refuse_same_outputs(&[("--out", &args.out), ("--plot", plot)])?;
    }
    for out in std::iter::once(&args.out).chain(&args.plot) {
        handeye::report::check_output(out)?;
        // A sweep reads its session, never writes it.
        if let Some(session) = &args.input.session {
            handeye::session::refuse_inputs(out, [session.as_path()])?;
        }
    }
    let loaded = load(&args.input, &mut config)?;
    for out in std::iter::once(&args.out).chain(&args.plot) {
        handeye::session::refuse_inputs(out, loaded.input_paths())?;
    }
    use handeye::report::{OutputKind, refuse_foreign};
    refuse_foreign(&args.out, OutputKind::SweepCsv)?;
    if let Some(plot) = &args.plot {
        refuse_foreign(plot, OutputKind::Plot)?;
    }
    if let Some(plot) = &args.plot {
        super::plot::is_svg(plot)?;
    }
    let bar = progress(sizes.len() * metrics.len(), args.input.quiet, "sweep");
    let points = pipeline::sweep(
        loaded.frames(),
        &config.checked()?,
        &sizes,
        &metrics,
        loaded.truth.as_ref(),
        || bar.inc(1),
    )
    .context("sweeping the codebook size")?;
    bar.finish_and_clear();
    if let Some(p) = points
        .iter()
        .find(|p| p.codebook > p.candidates)
        .filter(|_| !args.input.quiet)
    {
        let above = sizes.iter().filter(|&&size| size > p.candidates).count();
        note!(
            "note: {above} of the sizes are above the {n} motions left after θt and the \
             consistency filter: each is clamped to {n} and gives one result, computed once \
             per metric (a lower θt keeps more motions)",
            n = p.candidates
        );
    }
    write_csv(&args.out, &points)?;
    if let Some(plot) = &args.plot {
        super::plot::plot_sweep(plot, &points)?;
    }
    if !args.input.quiet {
        sayln!(
            "wrote {} sweep points to {}{}",
            points.len(),
            args.out.display(),
            args.plot
                .as_ref()
                .map(|p| format!(" and the plot to {}", p.display()))
                .unwrap_or_default()
        );
    }
    Ok(())
}

fn write_csv(path: &std::path::Path, points: &[SweepPoint]) -> Result<()> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    for p in points {
        writer.serialize(Row {
            metric: p.metric.name(),
            codebook: p.codebook,
            used: p.used,
            translation_percent: p.errors.translation_percent,
            translation_direction_deg: p.errors.translation_direction_deg,
            rotation_quaternion: p.errors.rotation.quaternion,
            cardan_x_deg: p.errors.rotation.cardan_deg[0],
            cardan_y_deg: p.errors.rotation.cardan_deg[1],
            cardan_z_deg: p.errors.rotation.cardan_deg[2],
            gt_translation_percent: p.truth.map(|t| t.translation_percent),
            gt_rotation_quaternion: p.truth.map(|t| t.rotation.quaternion),
            gt_rotation_deg: p.truth.map(|t| t.rotation_angle_deg),
            seconds: p.seconds,
        })?;
    }
    let bytes = writer.into_inner().context("writing the sweep CSV")?;
    handeye::report::write_atomic(path, &bytes)?;
    Ok(())
}
