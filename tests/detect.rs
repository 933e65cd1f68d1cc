//! Convention and unit detection: every wrong reading of the pose files and a mm/m mix is
//! found and named, and a right reading raises nothing.

use handeye::detect::detect;
use handeye::pose::{Conventions, EyeConvention, Frames, HandConvention, Setup};
use handeye::synth::{SynthConfig, synthesize};

/// The synthetic recording as files would hold it: hand and eye poses inverted or not, hand
/// translations scaled.
fn files(seed: u64, invert_hand: bool, invert_eye: bool, hand_scale: f64) -> Frames {
    let s = synthesize(&SynthConfig {
        frames: 60,
        seed,
        ..SynthConfig::default()
    });
    let hand = s
        .frames
        .base_from_gripper
        .iter()
        .map(|p| {
            let mut p = if invert_hand { p.inverse() } else { *p };
            p.translation.vector *= hand_scale;
            p
        })
        .collect();
    let eye = s
        .frames
        .camera_from_target
        .iter()
        .map(|p| if invert_eye { p.inverse() } else { *p })
        .collect();
    Frames::new(hand, eye)
}

fn reading(hand_poses: HandConvention, eye_poses: EyeConvention) -> Conventions {
    Conventions {
        hand_poses,
        eye_poses,
        setup: Setup::EyeInHand,
    }
}

#[test]
fn each_wrong_reading_is_detected_and_named() {
    use EyeConvention::*;
    use HandConvention::*;
    for seed in 1..=3 {
        for (invert_hand, invert_eye) in [(true, false), (false, true), (true, true)] {
            let raw = files(seed, invert_hand, invert_eye, 1.0);
            let d = detect(&raw, &Conventions::default()).unwrap();
            let want = reading(
                if invert_hand {
                    GripperFromBase
                } else {
                    BaseFromGripper
                },
                if invert_eye {
                    TargetFromCamera
                } else {
                    CameraFromTarget
                },
            );
            let label = format!("seed {seed}, hand inverted {invert_hand}, eye {invert_eye}");
            assert_eq!(d.suggestion, Some(want), "{label}: {d:?}");
            let best = d.candidates[0];
            assert_eq!(best.conventions, want);
            // 0.1° of eye noise: the right reading fits to a fraction of a degree, the given
            // wrong one to several degrees.
            assert!(best.rotation_residual_deg < 0.5, "{label}: {best:?}");
            assert!(
                d.given.rotation_residual_deg > 3.0,
                "{label}: {:?}",
                d.given
            );
            let warning = &d.warnings[0];
            if invert_hand {
                assert!(
                    warning.contains("pass --hand-poses gripper_from_base"),
                    "{warning}"
                );
            }
            if invert_eye {
                assert!(
                    warning.contains("pass --eye-poses target_from_camera"),
                    "{warning}"
                );
            }
            assert!(warning.contains("--conventions auto"));
            // The other way round: files in the inverted conventions, given as such, are fine.
            assert_eq!(detect(&raw, &want).unwrap().suggestion, None);
        }
    }
}

#[test]
fn right_readings_raise_nothing() {
    for seed in 1..=3 {
        let d = detect(&files(seed, false, false, 1.0), &Conventions::default()).unwrap();
        assert_eq!(d.suggestion, None);
        assert!(d.warnings.is_empty(), "{:?}", d.warnings);
        let ratio = d.unit_ratio.unwrap();
        assert!((ratio - 1.0).abs() < 0.01, "{ratio}");
    }
}

#[test]
fn metres_against_millimetres_are_named_with_the_flags_to_pass() {
    for seed in 1..=3 {
        let d = detect(&files(seed, false, false, 0.001), &Conventions::default()).unwrap();
        let ratio = d.unit_ratio.unwrap();
        assert!((ratio / 0.001 - 1.0).abs() < 0.01, "{ratio}");
        assert_eq!(
            d.unit_flags.as_deref(),
            Some("--hand-units m --eye-units mm")
        );
        assert!(
            d.warnings
                .iter()
                .any(|w| w.contains("pass --hand-units m --eye-units mm"))
        );
        // The other way round.
        let d = detect(&files(seed, false, false, 1000.0), &Conventions::default()).unwrap();
        assert_eq!(
            d.unit_flags.as_deref(),
            Some("--hand-units mm --eye-units m")
        );
        let d = detect(&files(seed, false, false, 0.1), &Conventions::default()).unwrap();
        assert_eq!(
            d.unit_flags.as_deref(),
            Some("--hand-units cm --eye-units mm")
        );
    }
}

#[test]
fn a_unit_mix_does_not_hide_a_wrong_reading() {
    let raw = files(2, true, false, 0.001);
    let d = detect(&raw, &Conventions::default()).unwrap();
    assert_eq!(
        d.suggestion,
        Some(reading(
            HandConvention::GripperFromBase,
            EyeConvention::CameraFromTarget
        ))
    );
    assert_eq!(d.warnings.len(), 2, "{:?}", d.warnings);
}
