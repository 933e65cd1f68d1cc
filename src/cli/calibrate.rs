//! `handeye calibrate`: one calibration, its summary and optionally the result JSON.

use std::path::PathBuf;

use anyhow::{Context, Result};
use handeye::{pipeline, report};

use super::{InputArgs, MethodArgs, MetricArg, SelectArg, load, select_method};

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
}

pub fn run(args: Args) -> Result<()> {
    let config = args.method.config(
        &args.input,
        args.codebook,
        Some(args.metric),
        select_method(args.select),
    );
    config.validate()?;
    let loaded = load(&args.input, &config)?;
    let calibration = pipeline::calibrate(
        &loaded.pairing.frames,
        &config,
        config.select,
        loaded.truth.as_ref(),
    )
    .context("calibrating")?;
    if !args.input.quiet {
        for warning in &calibration.warnings {
            eprintln!("warning: {warning}");
        }
        print!("{}", report::summary(&calibration, &config));
    }
    if let Some(out) = &args.out {
        let json = report::result_json(&calibration, &config, &loaded.inputs);
        let text = serde_json::to_string_pretty(&json)?;
        report::write_atomic(out, text.as_bytes())?;
        if !args.input.quiet {
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}
