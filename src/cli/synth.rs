//! `handeye synth`: a synthetic hand-held sequence with a known X, written as TUM files.

use std::path::PathBuf;

use anyhow::{Context, Result};
use handeye::synth::{SynthConfig, synthesize};
use handeye::{Config, report};

#[derive(clap::Args)]
pub struct Args {
    /// Directory to write hand.tum, eye.tum and truth.json into (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Number of frames.
    #[arg(long, default_value_t = 108)]
    frames: usize,
    /// Seed of the trajectory, of X and of the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Frame rate for the timestamps, Hz.
    #[arg(long, default_value_t = 25.0)]
    rate: f64,
    /// Eye rotation noise, standard deviation per axis, degrees.
    #[arg(long, default_value_t = SynthConfig::default().eye_rotation_noise_deg)]
    eye_rotation_noise: f64,
    /// Eye translation noise, standard deviation per axis, mm.
    #[arg(long, default_value_t = SynthConfig::default().eye_translation_noise)]
    eye_translation_noise: f64,
    /// Hand rotation noise, standard deviation per axis, degrees.
    #[arg(long, default_value_t = 0.0)]
    hand_rotation_noise: f64,
    /// Hand translation noise, standard deviation per axis, mm.
    #[arg(long, default_value_t = 0.0)]
    hand_translation_noise: f64,
    /// A deliberately bad recording: the camera only rolls about its optical axis.
    #[arg(long)]
    single_axis: bool,
    /// Fraction of eye poses grossly corrupted (failed detections), 0 to 1.
    #[arg(long, default_value_t = 0.0, value_name = "FRACTION")]
    outliers: f64,
    /// Rotation of a corrupted eye pose, degrees.
    #[arg(long, default_value_t = SynthConfig::default().outlier_rotation_deg)]
    outlier_rotation: f64,
    /// Displacement of a corrupted eye pose, mm.
    #[arg(long, default_value_t = SynthConfig::default().outlier_translation)]
    outlier_translation: f64,
}

pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(args.frames >= 3, "--frames must be at least 3");
    anyhow::ensure!(args.rate > 0.0, "--rate must be positive");
    anyhow::ensure!(
        (0.0..=1.0).contains(&args.outliers),
        "--outliers is a fraction of the eye poses, from 0 to 1"
    );
    let config = SynthConfig {
        frames: args.frames,
        seed: args.seed,
        rate_hz: args.rate,
        eye_rotation_noise_deg: args.eye_rotation_noise,
        eye_translation_noise: args.eye_translation_noise,
        hand_rotation_noise_deg: args.hand_rotation_noise,
        hand_translation_noise: args.hand_translation_noise,
        single_axis: args.single_axis,
        outlier_fraction: args.outliers,
        outlier_rotation_deg: args.outlier_rotation,
        outlier_translation: args.outlier_translation,
        ..SynthConfig::default()
    };
    let synthetic = synthesize(&config);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let command = format!(
        "handeye synth --frames {} --seed {} --rate {} --eye-rotation-noise {} --eye-translation-noise {} \
         --hand-rotation-noise {} --hand-translation-noise {}{}{}",
        args.frames,
        args.seed,
        args.rate,
        args.eye_rotation_noise,
        args.eye_translation_noise,
        args.hand_rotation_noise,
        args.hand_translation_noise,
        if args.single_axis {
            " --single-axis"
        } else {
            ""
        },
        if args.outliers > 0.0 {
            format!(
                " --outliers {} --outlier-rotation {} --outlier-translation {}",
                args.outliers, args.outlier_rotation, args.outlier_translation
            )
        } else {
            String::new()
        }
    );
    let times = synthetic.frames.times.clone().unwrap_or_default();
    let hand = report::tum_text(
        &times,
        &synthetic.frames.base_from_gripper,
        &format!(
            "base_from_gripper (hand), mm, made by: {command}\ntimestamp tx ty tz qx qy qz qw"
        ),
    );
    let eye = report::tum_text(
        &times,
        &synthetic.frames.camera_from_target,
        &format!(
            "camera_from_target (eye), mm, made by: {command}\ntimestamp tx ty tz qx qy qz qw"
        ),
    );
    let truth = report::truth_json(&synthetic.x, &Config::default());
    report::write_atomic(&args.out.join("hand.tum"), hand.as_bytes())?;
    report::write_atomic(&args.out.join("eye.tum"), eye.as_bytes())?;
    report::write_atomic(
        &args.out.join("truth.json"),
        serde_json::to_string_pretty(&truth)?.as_bytes(),
    )?;
    println!(
        "wrote {} frames to {} (hand.tum, eye.tum, truth.json)",
        args.frames,
        args.out.display()
    );
    Ok(())
}
