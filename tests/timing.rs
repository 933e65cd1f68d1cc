//! Time alignment: a tracker at 100 Hz and a camera at 30 Hz on clocks 40 ms apart are aligned
//! to within 2 ms, camera jitter that drowns the angular speeds does not stop it, streams of
//! different motions are refused, and calibrating with `auto` gives the calibration of the
//! true offset.

mod common;

use handeye::config::TimeOffset;
use handeye::pose::{Conventions, PoseStream};
use handeye::synth::{StreamConfig, Streams, SynthConfig, synthesize_streams};
use handeye::timing::{estimate_offset, pair};
use handeye::{Config, Error, pipeline};
use nalgebra::Isometry3;

fn streams(seed: u64, offset_s: f64) -> Streams {
    synthesize_streams(
        &SynthConfig {
            seed,
            ..SynthConfig::default()
        },
        &StreamConfig {
            offset_s,
            ..StreamConfig::default()
        },
    )
}

const GIVEN: [Conventions; 1] = [Conventions {
    hand_poses: handeye::pose::HandConvention::BaseFromGripper,
    eye_poses: handeye::pose::EyeConvention::CameraFromTarget,
    setup: handeye::pose::Setup::EyeInHand,
}];

#[test]
fn a_40_ms_offset_between_100_hz_and_30_hz_streams_is_found_within_2_ms() {
    for seed in 1..=5 {
        for truth in [0.040, -0.120, 0.0] {
            let s = streams(seed, truth);
            assert!(s.hand.poses.len() > 1900 && s.eye.poses.len() > 550);
            let found = estimate_offset(&s.hand, &s.eye, &GIVEN, 1.0).unwrap();
            assert!(
                (found.offset_s - truth).abs() < 2e-3,
                "seed {seed}, true {truth}: {found:?}"
            );
            let [low, high] = found.interval_s;
            assert!(low <= found.offset_s && found.offset_s <= high, "{found:?}");
            assert!(high - low < 0.02, "{found:?}");
            assert!(found.curvature_deg_per_s2 > 0.0, "{found:?}");
            assert!(found.correlation > 0.8, "{found:?}");
            if truth != 0.0 {
                assert!(
                    found.residual_deg < 0.7 * found.residual_at_zero_deg,
                    "{found:?}"
                );
            }
        }
    }
}

/// The normalised correlation of the two streams' angular speeds, each from consecutive poses
/// (no smoothing), at the true lag: what a plain cross-correlation has to work with.
fn raw_correlation(hand: &PoseStream, eye: &PoseStream, lag: f64) -> f64 {
    let speeds = |s: &PoseStream| -> Vec<(f64, f64)> {
        s.poses
            .windows(2)
            .filter_map(|w| {
                let (t0, t1) = (w[0].time?, w[1].time?);
                let angle = w[0].pose.rotation.angle_to(&w[1].pose.rotation);
                Some((0.5 * (t0 + t1), angle / (t1 - t0)))
            })
            .collect()
    };
    let (hand, eye) = (speeds(hand), speeds(eye));
    let at = |samples: &[(f64, f64)], t: f64| {
        let k = samples.partition_point(|s| s.0 < t);
        let ((t0, v0), (t1, v1)) = (*samples.get(k.checked_sub(1)?)?, *samples.get(k)?);
        Some(v0 + (t - t0) / (t1 - t0) * (v1 - v0))
    };
    let pairs: Vec<(f64, f64)> = eye
        .iter()
        .filter_map(|&(t, v)| Some((v, at(&hand, t + lag)?)))
        .collect();
    let n = pairs.len() as f64;
    let (ma, mb) = pairs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in &pairs {
        ab += (x - ma) * (y - mb);
        aa += (x - ma).powi(2);
        bb += (y - mb).powi(2);
    }
    ab / (aa * bb).sqrt()
}

#[test]
fn camera_jitter_that_drowns_the_angular_speeds_still_gives_the_offset_within_5_ms() {
    // A minute of sweeping under a camera with 1.5° of jitter at 30 Hz: differentiated, the
    // jitter is many times the speeds' own variation, yet over a second the poses turn far more
    // than they jitter. Measured on these seeds: raw correlations -0.03 to 0.09, the offset
    // within 2.9 ms (1.7 ms RMS).
    for seed in 1..=8 {
        let truth = 0.075;
        let s = synthesize_streams(
            &SynthConfig {
                seed,
                eye_rotation_noise_deg: 1.5,
                eye_translation_noise: 3.0,
                ..SynthConfig::default()
            },
            &StreamConfig {
                duration_s: 60.0,
                offset_s: truth,
                gaps: 4,
                ..StreamConfig::default()
            },
        );
        let raw = raw_correlation(&s.hand, &s.eye, truth);
        assert!(
            raw.abs() < 0.1,
            "seed {seed}: the raw speeds still correlate {raw}"
        );
        let found = estimate_offset(&s.hand, &s.eye, &GIVEN, 1.0).unwrap();
        assert!(
            (found.offset_s - truth).abs() < 5e-3,
            "seed {seed}: {found:?}, raw correlation {raw}"
        );
        let [low, high] = found.interval_s;
        assert!(low < truth && truth < high, "seed {seed}: {found:?}");
    }
}

#[test]
fn streams_of_different_motions_are_refused_for_want_of_a_minimum() {
    let (a, b) = (streams(1, 0.0), streams(2, 0.0));
    let error = estimate_offset(&a.hand, &b.eye, &GIVEN, 1.0).unwrap_err();
    assert!(matches!(error, Error::TimeOffset(_)));
    let message = error.to_string();
    assert!(message.contains("no clear minimum"), "{message}");
    assert!(message.contains("--time-offset SECONDS"), "{message}");
}

#[test]
fn the_reading_that_fits_is_the_one_aligned() {
    // The hand file inverted: only readings of the other class fit at any offset.
    let s = streams(4, 0.05);
    let mut inverted = s.hand.clone();
    for p in &mut inverted.poses {
        p.pose = p.pose.inverse();
    }
    let flipped = Conventions {
        hand_poses: handeye::pose::HandConvention::GripperFromBase,
        ..GIVEN[0]
    };
    let found = estimate_offset(&inverted, &s.eye, &[GIVEN[0], flipped], 1.0).unwrap();
    assert_eq!(found.conventions, flipped);
    assert!((found.offset_s - 0.05).abs() < 2e-3, "{found:?}");
}

#[test]
fn calibrating_with_auto_matches_calibrating_with_the_true_offset() {
    let s = streams(3, 0.040);
    let calibrate = |time_offset| {
        let config = Config {
            time_offset,
            codebook: 300,
            ..Config::default()
        };
        let (pairing, alignment) = pair(&s.hand, &s.eye, &config).unwrap();
        let result =
            pipeline::calibrate(&pairing.frames, &config.checked().unwrap(), Some(&s.x)).unwrap();
        (result, pairing, alignment)
    };
    let (auto, auto_pairing, alignment) = calibrate(TimeOffset::Auto);
    let (known, known_pairing, none) = calibrate(TimeOffset::Seconds(0.040));
    let (ignored, _, _) = calibrate(TimeOffset::None);
    assert!(none.is_none());
    let estimated = alignment.unwrap().offset_s;
    assert_eq!(auto_pairing.time_offset_s, Some(estimated));
    assert_eq!(known_pairing.time_offset_s, Some(0.040));
    let distance = |a: &Isometry3<f64>, b: &Isometry3<f64>| {
        (
            a.rotation.angle_to(&b.rotation).to_degrees(),
            (a.translation.vector - b.translation.vector).norm(),
        )
    };
    let (rotation, translation) = distance(&auto.x, &known.x);
    assert!(
        rotation < 0.02 && translation < 0.2,
        "{rotation}° {translation} mm"
    );
    let (auto_truth, known_truth, ignored_truth) = (
        auto.truth.unwrap(),
        known.truth.unwrap(),
        ignored.truth.unwrap(),
    );
    assert!(
        auto_truth.rotation_angle_deg < 1.5 * known_truth.rotation_angle_deg + 0.01,
        "{auto_truth:?} vs {known_truth:?}"
    );
    // Ignoring 40 ms of offset costs accuracy.
    assert!(
        ignored_truth.translation_abs > 2.0 * known_truth.translation_abs,
        "{ignored_truth:?} vs {known_truth:?}"
    );
}

#[test]
fn auto_needs_timestamps_and_says_what_to_do() {
    let s = streams(1, 0.04);
    let mut untimed = s.eye.clone();
    for p in &mut untimed.poses {
        p.time = None;
    }
    let error = estimate_offset(&s.hand, &untimed, &GIVEN, 1.0).unwrap_err();
    assert!(matches!(error, Error::TimeOffset(_)));
    assert!(
        error.to_string().contains("--time-offset SECONDS"),
        "{error}"
    );
}

/// An offset left open: streams stamped at different times are aligned, one clock is paired as
/// it is, and an estimate refused (here: too few eye poses to estimate from) leaves them paired
/// as recorded, with the reason.
#[test]
fn an_offset_left_open_is_estimated_for_two_clocks_only() {
    use handeye::recording::{Interpretation, Unasked, prepare_unasked};
    let s = handeye::synth::synthesize(&SynthConfig {
        frames: 60,
        ..SynthConfig::default()
    });
    let stream = |poses: &[Isometry3<f64>], times: &[f64], name: &str| {
        common::stream(poses.to_vec(), times, name)
    };
    let times: Vec<f64> = (0..60).map(|k| k as f64 * 0.1).collect();
    let hand = stream(&s.frames.base_from_gripper, &times, "hand");
    let how = Interpretation::default();
    let config = Config::default();
    // One clock: nothing to estimate.
    let eye = stream(&s.frames.camera_from_target, &times, "eye");
    let (_, offset, how_set) = prepare_unasked(hand.clone(), eye, &config, &how).unwrap();
    assert_eq!(offset, TimeOffset::None);
    assert!(matches!(how_set, Unasked::OneClock), "{how_set:?}");
    // Stamped 0.03 s later: estimated.
    let later: Vec<f64> = times.iter().map(|t| t + 0.03).collect();
    let eye = stream(&s.frames.camera_from_target, &later, "eye");
    let (recording, offset, how_set) = prepare_unasked(hand.clone(), eye, &config, &how).unwrap();
    assert_eq!(offset, TimeOffset::Auto);
    assert!(matches!(how_set, Unasked::Estimated), "{how_set:?}");
    assert!(recording.alignment.is_some());
    // Eight eye poses: too few to estimate from, paired as recorded all the same.
    let eye = stream(&s.frames.camera_from_target[..8], &later[..8], "eye");
    let (recording, offset, how_set) = prepare_unasked(hand, eye, &config, &how).unwrap();
    assert_eq!(offset, TimeOffset::None);
    let Unasked::Refused(reason) = how_set else {
        panic!("{how_set:?}")
    };
    assert!(
        reason.to_string().contains("could not be estimated"),
        "{reason}"
    );
    assert_eq!(recording.pairing.frames.len(), 8);
}
