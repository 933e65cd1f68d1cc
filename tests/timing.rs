//! Time alignment: a tracker at 100 Hz and a camera at 30 Hz on clocks 40 ms apart are aligned
//! to within 2 ms, and calibrating with `auto` gives the calibration of the true offset.

use handeye::config::TimeOffset;
use handeye::select::Method;
use handeye::synth::{Streams, SynthConfig, synthesize_streams};
use handeye::timing::{estimate_offset, pair};
use handeye::{Config, Error, pipeline};

fn streams(seed: u64, offset_s: f64) -> Streams {
    synthesize_streams(
        &SynthConfig {
            seed,
            ..SynthConfig::default()
        },
        20.0,
        100.0,
        30.0,
        offset_s,
    )
}

#[test]
fn a_40_ms_offset_between_100_hz_and_30_hz_streams_is_found_within_2_ms() {
    for seed in 1..=5 {
        for truth in [0.040, -0.120, 0.0] {
            let s = streams(seed, truth);
            assert!(s.hand.poses.len() > 1900 && s.eye.poses.len() > 550);
            let found = estimate_offset(&s.hand, &s.eye, &Default::default(), 1.0).unwrap();
            // Measured on these seeds: within 1.2 ms.
            assert!(
                (found.offset_s - truth).abs() < 2e-3,
                "seed {seed}, true {truth}: {found:?}"
            );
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
        let result = pipeline::calibrate(
            &pairing.frames,
            &config,
            Method::Vq,
            Some(&s.gripper_from_camera),
        )
        .unwrap();
        (result, pairing, alignment)
    };
    let (auto, auto_pairing, alignment) = calibrate(TimeOffset::Auto);
    let (known, known_pairing, none) = calibrate(TimeOffset::Seconds(0.040));
    let (ignored, _, _) = calibrate(TimeOffset::None);
    assert!(none.is_none());
    let estimated = alignment.unwrap().offset_s;
    assert_eq!(auto_pairing.time_offset_s, Some(estimated));
    assert_eq!(known_pairing.time_offset_s, Some(0.040));
    let rotation = auto.x.rotation.angle_to(&known.x.rotation).to_degrees();
    let translation = (auto.x.translation.vector - known.x.translation.vector).norm();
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
    let error = estimate_offset(&s.hand, &untimed, &Default::default(), 1.0).unwrap_err();
    assert!(matches!(error, Error::TimeOffset(_)));
    assert!(
        error.to_string().contains("--time-offset SECONDS"),
        "{error}"
    );
}
