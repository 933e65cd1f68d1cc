//! `handeye synth`: a synthetic hand-held sequence with a known X, written as TUM files; with
//! `--real-like`, a recording that looks like a real one (a tracker at 100 Hz and a camera at
//! 30 Hz on clocks of their own, gaps, jitter and a wandering detector error, eye poses as
//! `target_from_camera`, metres, headerless CSV as ETH's datasets are written).

use super::parse_whole;
use std::path::PathBuf;

use anyhow::{Context, Result};
use handeye::pose::{Format, StampedPose, write_poses};
use handeye::synth::{StreamConfig, SynthConfig, synthesize, synthesize_streams};
use handeye::{Config, report};

#[derive(clap::Args)]
pub struct Args {
    /// Directory to write hand.tum, eye.tum and truth.json into (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Number of frames.
    #[arg(long, default_value_t = 108, value_parser = parse_whole::<usize>, allow_negative_numbers = true)]
    frames: usize,
    /// Seed of the trajectory, of X and of the noise.
    #[arg(long, default_value_t = 1, value_parser = parse_whole::<u64>, allow_negative_numbers = true)]
    seed: u64,
    /// Frame rate for the timestamps, Hz.
    #[arg(long, default_value_t = 25.0, allow_negative_numbers = true)]
    rate: f64,
    /// Eye rotation noise, standard deviation per axis, degrees [default: 0.1; 0.5 with
    /// --real-like].
    #[arg(long, allow_negative_numbers = true)]
    eye_rotation_noise: Option<f64>,
    /// Eye translation noise, standard deviation per axis, mm [default: 0.5; 3 with
    /// --real-like].
    #[arg(long, allow_negative_numbers = true)]
    eye_translation_noise: Option<f64>,
    /// Hand rotation noise, standard deviation per axis, degrees [default: 0; 0.05 with
    /// --real-like].
    #[arg(long, allow_negative_numbers = true)]
    hand_rotation_noise: Option<f64>,
    /// Hand translation noise, standard deviation per axis, mm [default: 0; 0.2 with
    /// --real-like].
    #[arg(long, allow_negative_numbers = true)]
    hand_translation_noise: Option<f64>,
    /// A deliberately bad recording: the camera only rolls about its optical axis.
    #[arg(long)]
    single_axis: bool,
    /// Fraction of eye poses grossly corrupted (failed detections), 0 to 1 [default: 0; 0.02
    /// with --real-like].
    #[arg(long, value_name = "FRACTION", allow_negative_numbers = true)]
    outliers: Option<f64>,
    /// Rotation of a corrupted eye pose, degrees.
    #[arg(long, default_value_t = SynthConfig::default().outlier_rotation_deg, allow_negative_numbers = true)]
    outlier_rotation: f64,
    /// Displacement of a corrupted eye pose, mm.
    #[arg(long, default_value_t = SynthConfig::default().outlier_translation, allow_negative_numbers = true)]
    outlier_translation: f64,
    /// Write a recording like a real one instead: hand.csv from a tracker at 100 Hz, eye.csv
    /// from a camera at 30 Hz (`target_from_camera`) with its own clock, gaps where the pattern
    /// was out of view, a wandering detector error; metres, `t,x,y,z,qx,qy,qz,qw` lines.
    /// --frames and --rate do not apply.
    #[arg(long)]
    real_like: bool,
    /// With --real-like: seconds recorded.
    #[arg(long, default_value_t = 40.0, allow_negative_numbers = true)]
    duration: f64,
    /// With --real-like: seconds the camera's clock is behind the tracker's (what
    /// `--time-offset auto` should find).
    #[arg(long, default_value_t = 0.12, allow_negative_numbers = true)]
    clock_offset: f64,
    /// With --real-like: intervals without eye poses.
    #[arg(long, default_value_t = 4, value_parser = parse_whole::<usize>, allow_negative_numbers = true)]
    gaps: usize,
    /// Replace the recording files if DIR already holds them.
    #[arg(long)]
    force: bool,
}

/// Longest --real-like recording, seconds (an hour at 100 Hz is 360,000 hand poses).
const MAX_DURATION_S: f64 = 3_600.0;
/// Most gaps of a --real-like recording.
const MAX_GAPS: usize = 1_000;
/// Largest clock offset, seconds (what `--time-offset auto` searches).
const MAX_CLOCK_OFFSET_S: f64 = 1.0;

pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        (3..=handeye::pipeline::MAX_FRAMES * 10).contains(&args.frames),
        "--frames must be from 3 to {}",
        handeye::pipeline::MAX_FRAMES * 10
    );
    anyhow::ensure!(
        args.rate >= 0.01 && args.rate <= 1e4,
        "--rate must be from 0.01 to 10000 Hz"
    );
    let (plain, held) = (SynthConfig::default(), SynthConfig::hand_held());
    let outliers = args.outliers.unwrap_or(if args.real_like {
        held.outlier_fraction
    } else {
        plain.outlier_fraction
    });
    anyhow::ensure!(
        (0.0..=1.0).contains(&outliers),
        "--outliers is a fraction of the eye poses, from 0 to 1"
    );
    anyhow::ensure!(
        (0.0..=180.0).contains(&args.outlier_rotation),
        "--outlier-rotation must be from 0 to 180 degrees"
    );
    anyhow::ensure!(
        (0.0..=10_000.0).contains(&args.outlier_translation),
        "--outlier-translation must be from 0 to 10000 mm"
    );
    // Noise beyond these is no longer a recording of the trajectory.
    let pick = |given: Option<f64>, [plain, real, limit]: [f64; 3], flag: &str| -> Result<f64> {
        let value = given.unwrap_or(if args.real_like { real } else { plain });
        anyhow::ensure!(
            (0.0..=limit).contains(&value),
            "{flag} must be from 0 to {limit}"
        );
        Ok(value)
    };
    let eye_rotation_noise = pick(
        args.eye_rotation_noise,
        [
            plain.eye_rotation_noise_deg,
            held.eye_rotation_noise_deg,
            90.0,
        ],
        "--eye-rotation-noise (degrees)",
    )?;
    let eye_translation_noise = pick(
        args.eye_translation_noise,
        [
            plain.eye_translation_noise,
            held.eye_translation_noise,
            1000.0,
        ],
        "--eye-translation-noise (mm)",
    )?;
    let hand_rotation_noise = pick(
        args.hand_rotation_noise,
        [
            plain.hand_rotation_noise_deg,
            held.hand_rotation_noise_deg,
            90.0,
        ],
        "--hand-rotation-noise (degrees)",
    )?;
    let hand_translation_noise = pick(
        args.hand_translation_noise,
        [
            plain.hand_translation_noise,
            held.hand_translation_noise,
            1000.0,
        ],
        "--hand-translation-noise (mm)",
    )?;
    let config = SynthConfig {
        frames: args.frames,
        seed: args.seed,
        rate_hz: args.rate,
        eye_rotation_noise_deg: eye_rotation_noise,
        eye_translation_noise,
        hand_rotation_noise_deg: hand_rotation_noise,
        hand_translation_noise,
        single_axis: args.single_axis,
        outlier_fraction: outliers,
        outlier_rotation_deg: args.outlier_rotation,
        outlier_translation: args.outlier_translation,
        ..SynthConfig::default()
    };
    if args.real_like {
        return real_like(&args, config);
    }
    let args = Args {
        outliers: Some(outliers),
        eye_rotation_noise: Some(eye_rotation_noise),
        eye_translation_noise: Some(eye_translation_noise),
        hand_rotation_noise: Some(hand_rotation_noise),
        hand_translation_noise: Some(hand_translation_noise),
        ..args
    };
    let synthetic = synthesize(&config);
    let command = format!(
        "handeye synth --frames {} --seed {} --rate {} --eye-rotation-noise {} --eye-translation-noise {} \
         --hand-rotation-noise {} --hand-translation-noise {}{}{}",
        args.frames,
        args.seed,
        args.rate,
        eye_rotation_noise,
        eye_translation_noise,
        hand_rotation_noise,
        hand_translation_noise,
        if args.single_axis {
            " --single-axis"
        } else {
            ""
        },
        if outliers > 0.0 {
            format!(
                " --outliers {} --outlier-rotation {} --outlier-translation {}",
                outliers, args.outlier_rotation, args.outlier_translation
            )
        } else {
            String::new()
        }
    );
    let times = synthetic.frames.times.clone().unwrap_or_default();
    let hand = report::tum_text(
        &times,
        &synthetic.frames.base_from_gripper,
        &format!("base_from_gripper (hand), mm, made by: {command}"),
    )?;
    let eye = report::tum_text(
        &times,
        &synthetic.frames.camera_from_target,
        &format!("camera_from_target (eye), mm, made by: {command}"),
    )?;
    let truth = report::truth_json(&synthetic.x, &Config::default());
    refuse_existing(&args, &["hand.tum", "eye.tum", "truth.json"])?;
    make_folder(&args)?;
    report::write_atomic(&args.out.join("hand.tum"), hand.as_bytes())?;
    report::write_atomic(&args.out.join("eye.tum"), eye.as_bytes())?;
    report::write_atomic(
        &args.out.join("truth.json"),
        serde_json::to_string_pretty(&truth)?.as_bytes(),
    )?;
    sayln!(
        "wrote {} frames to {} (hand.tum, eye.tum, truth.json)",
        args.frames,
        args.out.display()
    );
    Ok(())
}

/// `--real-like`: the streams of [`synthesize_streams`], written as a real recording would be.
fn real_like(args: &Args, config: SynthConfig) -> Result<()> {
    anyhow::ensure!(
        args.duration.is_finite() && (5.0..=MAX_DURATION_S).contains(&args.duration),
        "--duration must be from 5 to {MAX_DURATION_S} seconds"
    );
    anyhow::ensure!(
        args.clock_offset.is_finite() && args.clock_offset.abs() <= MAX_CLOCK_OFFSET_S,
        "--clock-offset must be within ±{MAX_CLOCK_OFFSET_S} s (what --time-offset auto searches)"
    );
    anyhow::ensure!(args.gaps <= MAX_GAPS, "--gaps must be at most {MAX_GAPS}");
    // A detector's error wanders as the view changes.
    let held = SynthConfig::hand_held();
    let config = SynthConfig {
        eye_wander_rotation_deg: held.eye_wander_rotation_deg,
        eye_wander_translation: held.eye_wander_translation,
        wander_time_s: held.wander_time_s,
        ..config
    };
    let streams = synthesize_streams(
        &config,
        &StreamConfig {
            duration_s: args.duration,
            offset_s: args.clock_offset,
            gaps: args.gaps,
            ..StreamConfig::default()
        },
    );
    // Gaps can swallow a short recording whole: write nothing that cannot be calibrated.
    let (hand_count, eye_count) = (streams.hand.poses.len(), streams.eye.poses.len());
    anyhow::ensure!(
        hand_count >= 3 && eye_count >= 3,
        "--gaps {} in {} s leave {hand_count} hand and {eye_count} eye poses, and a recording \
         needs at least 3 of each: use fewer --gaps or a longer --duration",
        args.gaps,
        args.duration
    );
    // Metres, and the eye poses the way ETH's and camodocal's files hold them.
    let metres = |pose: &nalgebra::Isometry3<f64>| {
        let mut pose = *pose;
        pose.translation.vector /= 1000.0;
        pose
    };
    let hand: Vec<StampedPose> = streams
        .hand
        .poses
        .iter()
        .map(|p| StampedPose {
            pose: metres(&p.pose),
            ..*p
        })
        .collect();
    let eye: Vec<StampedPose> = streams
        .eye
        .poses
        .iter()
        .map(|p| StampedPose {
            pose: metres(&p.pose.inverse()),
            ..*p
        })
        .collect();
    let mut truth = report::truth_json(&metres(&streams.x), &Config::default());
    // This recording is in metres, and so is its X.
    truth["units"]["translation"] = serde_json::json!("m");
    refuse_existing(args, &["hand.csv", "eye.csv", "truth.json"])?;
    make_folder(args)?;
    report::write_atomic(
        &args.out.join("hand.csv"),
        write_poses(Format::Csv, &hand)?.as_bytes(),
    )?;
    report::write_atomic(
        &args.out.join("eye.csv"),
        write_poses(Format::Csv, &eye)?.as_bytes(),
    )?;
    report::write_atomic(
        &args.out.join("truth.json"),
        serde_json::to_string_pretty(&truth)?.as_bytes(),
    )?;
    sayln!(
        "wrote {} hand poses (100 Hz) and {} eye poses (30 Hz, target_from_camera, the camera's \
         clock {:+} s off) in metres to {} (hand.csv, eye.csv, truth.json)",
        hand.len(),
        eye.len(),
        args.clock_offset,
        args.out.display()
    );
    Ok(())
}

/// The output folder, made only once everything asked for has been checked and made: a refused
/// `synth` leaves nothing behind.
fn make_folder(args: &Args) -> Result<()> {
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))
}

/// A recording is often the only copy of a measurement: replacing one takes --force.
fn refuse_existing(args: &Args, names: &[&str]) -> Result<()> {
    let existing: Vec<&str> = names
        .iter()
        .copied()
        .filter(|name| std::fs::symlink_metadata(args.out.join(name)).is_ok())
        .collect();
    anyhow::ensure!(
        args.force || existing.is_empty(),
        "{} already holds {}: synth does not replace a recording; give another --out, or pass \
         --force to replace them",
        args.out.display(),
        existing.join(", ")
    );
    Ok(())
}
