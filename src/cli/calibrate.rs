//! `handeye calibrate`: one calibration, its summary and optionally the result JSON.

use std::path::PathBuf;

use anyhow::{Context, Result};
use handeye::export::{self, Format, FrameNames, Target};
use handeye::named::Named;
use handeye::report::{OutputKind, refuse_foreign};
use handeye::select::{Method, Metric};
use handeye::{pipeline, report};

use super::{InputArgs, MethodArgs, load, parse_whole, progress};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: InputArgs,
    #[command(flatten)]
    method: MethodArgs,
    /// Selection method.
    #[arg(long, value_parser = super::choice::<Method>(), default_value = "vq")]
    select: Method,
    /// Codebook size for vq (clamped to the motions left after pre-selection).
    #[arg(long, default_value_t = 500, value_parser = parse_whole::<usize>, allow_negative_numbers = true)]
    codebook: usize,
    /// How vq compares axes: the paper's hemisphere (z ≥ 0) or axial (r and -r are one axis).
    #[arg(long, value_parser = super::choice::<Metric>(), default_value = "hemisphere")]
    metric: Metric,
    /// Write the result JSON here.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also write X for a robot: ros2-static (a static_transform_publisher command),
    /// ros2-launch (a Python launch file), urdf (a fixed joint), easy-handeye2 (its .calib
    /// YAML), opencv (FileStorage YAML) or moveit (a TransformStamped in YAML); FORMAT:FILE
    /// writes a file, FORMAT alone prints it (with --quiet, alone on standard output). May be
    /// given more than once, with at most one printed.
    #[arg(long, value_name = "FORMAT[:FILE]", value_parser = parse_export)]
    export: Vec<(Format, Option<PathBuf>)>,
    /// The frame X maps into, as the exported files name it (default: from a bag, the frame
    /// its hand stream gives; otherwise gripper, or base when the camera is fixed).
    #[arg(long, value_name = "FRAME", requires = "export")]
    parent_frame: Option<String>,
    /// The frame X maps from, as the exported files name it (default: from a bag, the eye
    /// stream's frame; otherwise camera): the frame the eye poses are in, usually the camera's
    /// optical frame.
    #[arg(long, value_name = "FRAME", requires = "export")]
    child_frame: Option<String>,
    /// Resample the frames this many times and report standard deviations and 95% intervals
    /// of X (200 is a good start; 0: no bootstrap).
    #[arg(long, default_value_t = 0, value_name = "N", value_parser = parse_whole::<usize>, allow_negative_numbers = true)]
    bootstrap: usize,
}

/// `FORMAT` or `FORMAT:FILE`, split at the first colon (a Windows path keeps its own).
fn parse_export(text: &str) -> std::result::Result<(Format, Option<PathBuf>), String> {
    let (name, file) = match text.split_once(':') {
        Some((name, file)) => (name, Some(file)),
        None => (text, None),
    };
    let format = Format::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Format::CHOICES.iter().map(|f| f.name()).collect();
        format!("{name:?} is not a format: one of {}", names.join(", "))
    })?;
    match file {
        Some("") => Err(format!("{text:?}: no file name after the colon")),
        file => Ok((format, file.map(PathBuf::from))),
    }
}

/// The frames the exported files name: the user's, else a bag's (the frames its streams were
/// read between), else X's own names.
fn export_frames(
    args: &Args,
    conventions: &handeye::pose::Conventions,
    bag: Option<&handeye::bag::StreamFrames>,
) -> Result<FrameNames> {
    let default = bag
        .and_then(|frames| frames.x_frames(conventions))
        .and_then(|(parent, child)| FrameNames::new(&parent, &child).ok())
        .unwrap_or_else(|| FrameNames::default_for(conventions.setup));
    FrameNames::new(
        args.parent_frame.as_deref().unwrap_or(&default.parent),
        args.child_frame.as_deref().unwrap_or(&default.child),
    )
    .context("--parent-frame and --child-frame")
}

pub fn run(args: Args) -> Result<()> {
    let mut config = args
        .method
        .config(&args.input, args.codebook, Some(args.metric), args.select);
    config.bootstrap = args.bootstrap;
    config.validate()?;
    // The names given are checked before anything is read; the pair once the setup, and with
    // it the default parent, is known.
    for (which, name) in [("parent", &args.parent_frame), ("child", &args.child_frame)] {
        if let Some(name) = name {
            export::check_name(which, name).with_context(|| format!("--{which}-frame"))?;
        }
    }
    if args
        .export
        .iter()
        .filter(|(_, file)| file.is_none())
        .count()
        > 1
    {
        anyhow::bail!(
            "more than one --export without a file: printed together they would run into one \
             another; give all but one a file (FORMAT:FILE)"
        );
    }
    let export_files: Vec<&PathBuf> = args.export.iter().filter_map(|(_, f)| f.as_ref()).collect();
    let mut outputs: Vec<(&str, &std::path::Path)> = Vec::new();
    outputs.extend(args.out.iter().map(|o| ("--out", o.as_path())));
    outputs.extend(
        args.input
            .session
            .iter()
            .map(|s| ("--session", s.as_path())),
    );
    outputs.extend(export_files.iter().map(|f| ("--export", f.as_path())));
    if outputs.len() > 1 {
        handeye::session::refuse_same_outputs(&outputs)?;
    }
    // Before the calculation: an output that cannot be written should not cost its time. The
    // session is an output only when the inputs are given; alone, it is read.
    let input = &args.input;
    let saving = input.hand.is_some()
        || input.eye.is_some()
        || input.samples.is_some()
        || input.bag.is_some();
    let session_out = input.session.iter().filter(|_| saving);
    for out in args
        .out
        .iter()
        .chain(session_out.clone())
        .chain(export_files.iter().copied())
    {
        handeye::report::check_output(out)?;
    }
    let loaded = load(&args.input, &mut config)?;
    for out in args
        .out
        .iter()
        .chain(&args.input.session)
        .chain(export_files.iter().copied())
    {
        handeye::session::refuse_inputs(out, loaded.input_paths())?;
    }
    for out in &export_files {
        refuse_foreign(out, OutputKind::Export)?;
    }
    let frames = export_frames(&args, &config.conventions, loaded.bag_frames.as_ref())?;
    let target = Target {
        setup: config.conventions.setup,
        unit: loaded.recording.units.length,
        frames,
    };
    // A ROS file needs metres: a recording of unknown unit is refused before it is computed.
    for (format, _) in &args.export {
        export::check(*format, &target)?;
    }
    if let Some(out) = &args.out {
        refuse_foreign(out, OutputKind::Result)?;
    }
    for out in session_out {
        refuse_foreign(out, OutputKind::Session)?;
    }
    let frames = loaded.frames();
    // Checked before the files were read; checked again as loading left it (a session's).
    let config = config.checked()?;
    let mut calibration =
        pipeline::calibrate(frames, &config, loaded.truth.as_ref()).context("calibrating")?;
    if config.bootstrap > 0 {
        let bar = progress(config.bootstrap, args.input.quiet, "bootstrap");
        calibration.uncertainty =
            pipeline::bootstrap(frames, &config, &calibration.x, config.bootstrap, |done| {
                bar.set_position(done as u64);
                true
            })
            .context("estimating the uncertainty of X")?;
        bar.finish_and_clear();
    }
    calibration.verdict = Some(handeye::verdict::judge(&loaded.recording, &calibration));
    // A printed export is standard output's alone, so that it can be piped: what would be
    // printed beside it goes to standard error.
    let printed = args.export.iter().any(|(_, file)| file.is_none());
    macro_rules! tell {
        ($($arg:tt)*) => {
            if printed {
                note!($($arg)*);
            } else {
                sayln!($($arg)*);
            }
        };
    }
    if !args.input.quiet {
        for warning in &calibration.warnings {
            note!("warning: {warning}");
        }
        let summary = report::summary(&calibration, &config, Some(&loaded.recording));
        if printed {
            use std::io::Write as _;
            let _ = write!(std::io::stderr(), "{summary}");
        } else {
            say!("{summary}");
        }
    }
    let json = report::result_json(
        &calibration,
        &config,
        &loaded.inputs,
        Some(&loaded.recording),
    );
    if let Some(out) = &args.out {
        // JSON holds text: a path that is not UTF-8 is named with replacement characters.
        for input in &loaded.inputs {
            if input.path.to_str().is_none() && !args.input.quiet {
                note!(
                    "warning: the {} file's path {} is not valid UTF-8; {} names it with \
                     replacement characters",
                    input.role,
                    input.path.display(),
                    out.display()
                );
            }
        }
        let text = serde_json::to_string_pretty(&json)?;
        report::write_atomic(out, text.as_bytes())?;
        if !args.input.quiet {
            tell!("wrote {}", out.display());
        }
    }
    // X goes into a robot from these files: a verdict other than good is said even when
    // nothing else is.
    if let Some(verdict) = calibration
        .verdict
        .as_ref()
        .filter(|v| !args.export.is_empty() && v.level != handeye::verdict::Level::Good)
    {
        note!(
            "warning: exporting X for a robot with {}: check it before a robot moves by it",
            verdict.line()
        );
    }
    for (format, file) in &args.export {
        let text = export::write(*format, &calibration.x, &target)?;
        match file {
            Some(file) => {
                report::write_atomic(file, text.as_bytes())?;
                if !args.input.quiet {
                    tell!("wrote {} ({})", file.display(), format.name());
                }
            }
            None => say!("{text}"),
        }
    }
    match (&loaded.opened, &args.input.session) {
        (Some(opened), _) => {
            if !args.input.quiet {
                let unit = loaded.recording.units.name();
                tell!("{}", compared_with_session(opened, &calibration.x, unit));
            }
        }
        (None, Some(path)) => {
            let session = handeye::session::Session::new(
                &loaded.inputs,
                loaded.reading.clone(),
                &config,
                Some(json),
            );
            session.save(path)?;
            if !args.input.quiet {
                tell!("saved the session to {}", path.display());
            }
        }
        (None, None) => {}
    }
    Ok(())
}

/// Whether the recomputed X is the one the session saved.
fn compared_with_session(
    session: &handeye::session::Session,
    x: &nalgebra::Isometry3<f64>,
    unit: &str,
) -> String {
    let Some(saved) = session.x() else {
        return "the session holds no result to compare with".into();
    };
    let rotation = saved.rotation.angle_to(&x.rotation).to_degrees();
    let translation = (saved.translation.vector - x.translation.vector).norm();
    if rotation < 1e-9 && translation < 1e-9 {
        "the recomputed X is the session's".into()
    } else {
        format!(
            "the recomputed X differs from the session's by {rotation:.4}° and {translation:.4} {unit}"
        )
    }
}
