//! `handeye calibrate`: one calibration, its summary and optionally the result JSON.

use std::path::PathBuf;

use anyhow::{Context, Result};
use handeye::{pipeline, report};

use super::{InputArgs, MethodArgs, MetricArg, SelectArg, load, progress, select_method};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: InputArgs,
    #[command(flatten)]
    method: MethodArgs,
    /// Selection method.
    #[arg(long, value_enum, default_value = "vq")]
    select: SelectArg,
    /// Codebook size for vq (clamped to the motions left after pre-selection).
    #[arg(long, default_value_t = 500)]
    codebook: usize,
    /// How vq compares axes: the paper's hemisphere (z ≥ 0) or axial (r and -r are one axis).
    #[arg(long, value_enum, default_value = "hemisphere")]
    metric: MetricArg,
    /// Write the result JSON here.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Resample the frames this many times and report standard deviations and 95% intervals
    /// of X (200 is a good start; 0: no bootstrap).
    #[arg(long, default_value_t = 0, value_name = "N")]
    bootstrap: usize,
}

pub fn run(args: Args) -> Result<()> {
    let mut config = args.method.config(
        &args.input,
        args.codebook,
        Some(args.metric),
        select_method(args.select),
    );
    config.bootstrap = args.bootstrap;
    config.validate()?;
    let loaded = load(&args.input, &mut config)?;
    let frames = &loaded.pairing.frames;
    let mut calibration =
        pipeline::calibrate(frames, &config, config.select, loaded.truth.as_ref())
            .context("calibrating")?;
    if config.bootstrap > 0 {
        let bar = progress(config.bootstrap, args.input.quiet, "bootstrap");
        calibration.uncertainty = pipeline::bootstrap(
            frames,
            &config,
            config.select,
            &calibration.x,
            config.bootstrap,
            |done| {
                bar.set_position(done as u64);
                true
            },
        )
        .context("estimating the uncertainty of X")?;
        bar.finish_and_clear();
    }
    if !args.input.quiet {
        for warning in &calibration.warnings {
            eprintln!("warning: {warning}");
        }
        print!("{}", report::summary(&calibration, &config));
    }
    // Printed by `load` already; the JSON carries them with the calibration's own.
    calibration.warnings.extend(loaded.warnings.iter().cloned());
    if let Some(out) = &args.out {
        let json = report::result_json(
            &calibration,
            &config,
            &loaded.inputs,
            loaded.pairing.time_offset_s,
        );
        let text = serde_json::to_string_pretty(&json)?;
        report::write_atomic(out, text.as_bytes())?;
        if !args.input.quiet {
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}
