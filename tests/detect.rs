//! Convention and unit detection: recordings written every wrong way are read right by `auto`,
//! with a warning that names the flags; readings that tie are resolved by the stated priors and
//! never by the residual alone; the shared ETH recordings read the same from either hand file.

mod common;

use common::{eth, quick, read, stream};
use handeye::Config;
use handeye::detect::{Declared, Mode, detect};
use handeye::pipeline;
use handeye::pose::{Conventions, EyeConvention, Frames, HandConvention, PoseStream, Role, Setup};
use handeye::recording::{Interpretation, prepare};
use handeye::synth::{SynthConfig, Synthetic, synthesize};

fn recording(seed: u64, setup: Setup) -> Synthetic {
    synthesize(&SynthConfig {
        frames: 60,
        seed,
        setup,
        ..SynthConfig::default()
    })
}

/// How a recording is written to its files.
#[derive(Debug, Clone, Copy)]
struct Written {
    invert_hand: bool,
    invert_eye: bool,
    /// Hand translations multiplied by this (0.001: the hand in metres, the eye in mm).
    hand_scale: f64,
    /// Eye translations multiplied by this.
    eye_scale: f64,
}

const AS_IS: Written = Written {
    invert_hand: false,
    invert_eye: false,
    hand_scale: 1.0,
    eye_scale: 1.0,
};

fn files(s: &Synthetic, w: Written) -> (PoseStream, PoseStream) {
    let times = s.frames.times.clone().unwrap_or_default();
    let hand = s
        .frames
        .base_from_gripper
        .iter()
        .map(|p| {
            let mut p = if w.invert_hand { p.inverse() } else { *p };
            p.translation.vector *= w.hand_scale;
            p
        })
        .collect();
    let eye = s
        .frames
        .camera_from_target
        .iter()
        .map(|p| {
            let mut p = if w.invert_eye { p.inverse() } else { *p };
            p.translation.vector *= w.eye_scale;
            p
        })
        .collect();
    (stream(hand, &times, "hand"), stream(eye, &times, "eye"))
}

fn raw_frames(s: &Synthetic, w: Written) -> Frames {
    let (hand, eye) = files(s, w);
    Frames::new(
        hand.poses.iter().map(|p| p.pose).collect(),
        eye.poses.iter().map(|p| p.pose).collect(),
    )
}

/// Reads the written files with `auto` (and `declared`), calibrates, and returns the
/// recording's warnings, the conventions it chose and X's errors against the truth (degrees, mm).
fn auto(s: &Synthetic, w: Written, declared: Declared) -> (Vec<String>, Conventions, f64, f64) {
    let (hand, eye) = files(s, w);
    let how = Interpretation {
        declared,
        mode: Mode::Auto,
        fix_units: true,
        every: 1,
        ..Interpretation::default()
    };
    let mut config = quick();
    let recording = prepare(hand, eye, &config, &how).unwrap();
    config.conventions = recording.conventions;
    let result = pipeline::calibrate(
        &recording.pairing.frames,
        &config.checked().unwrap(),
        Some(&s.x),
    )
    .unwrap();
    let truth = result.truth.unwrap();
    (
        recording.warnings,
        recording.conventions,
        truth.rotation_angle_deg,
        truth.translation_abs,
    )
}

/// Every way of writing a recording wrong, and the flags that state it.
fn wrong_ways(setup: Setup) -> Vec<(Written, Vec<&'static str>)> {
    let setup_flag = match setup {
        Setup::EyeInHand => vec![],
        Setup::EyeToHand => vec!["--setup eye-to-hand"],
    };
    let with = |flags: &[&'static str]| {
        let mut all = flags.to_vec();
        all.extend(&setup_flag);
        all
    };
    vec![
        (AS_IS, with(&[])),
        (
            Written {
                invert_hand: true,
                ..AS_IS
            },
            with(&["--hand-poses gripper_from_base"]),
        ),
        (
            Written {
                invert_eye: true,
                ..AS_IS
            },
            with(&["--eye-poses target_from_camera"]),
        ),
        (
            Written {
                invert_hand: true,
                invert_eye: true,
                ..AS_IS
            },
            with(&[
                "--hand-poses gripper_from_base",
                "--eye-poses target_from_camera",
            ]),
        ),
        (
            Written {
                hand_scale: 1e-3,
                ..AS_IS
            },
            with(&["--hand-units m --eye-units mm"]),
        ),
        (
            Written {
                eye_scale: 1e-3,
                invert_eye: true,
                ..AS_IS
            },
            with(&[
                "--hand-units mm --eye-units m",
                "--eye-poses target_from_camera",
            ]),
        ),
    ]
}

#[test]
fn auto_recovers_x_from_every_wrong_way_of_writing_a_recording() {
    for setup in [Setup::EyeInHand, Setup::EyeToHand] {
        for (written, flags) in wrong_ways(setup) {
            for seed in 1..=5 {
                let s = recording(seed, setup);
                // Nothing declared: for eye-to-hand that is the mounting swapped too.
                let (warnings, conventions, rotation, translation) =
                    auto(&s, written, Declared::default());
                let label = format!("{setup:?}, {written:?}, seed {seed}: {warnings:?}");
                assert_eq!(conventions.setup, setup, "{label}");
                // 0.1° and 0.5 mm of eye noise: X within a fraction of a degree and a few mm.
                assert!(
                    rotation < 0.3 && translation < 3.0,
                    "{label}: {rotation}° {translation} mm"
                );
                let all = warnings.join("\n");
                for flag in &flags {
                    assert!(all.contains(flag), "{label}: no {flag}");
                }
                if flags.is_empty() {
                    assert!(warnings.is_empty(), "{label}");
                }
            }
        }
    }
}

#[test]
fn declared_conventions_are_kept_and_the_rest_detected() {
    use EyeConvention::*;
    use HandConvention::*;
    for seed in 1..=3 {
        let s = recording(seed, Setup::EyeToHand);
        let written = Written {
            invert_eye: true,
            ..AS_IS
        };
        let declared = Declared {
            setup: Some(Setup::EyeToHand),
            ..Declared::default()
        };
        let (_, conventions, rotation, translation) = auto(&s, written, declared);
        assert_eq!(
            conventions,
            Conventions {
                hand_poses: BaseFromGripper,
                eye_poses: TargetFromCamera,
                setup: Setup::EyeToHand
            }
        );
        assert!(
            rotation < 0.3 && translation < 3.0,
            "{rotation}° {translation} mm"
        );
    }
}

#[test]
fn tied_readings_fit_equally_well_and_the_priors_choose() {
    for seed in 1..=5 {
        let s = recording(seed, Setup::EyeInHand);
        // The eye file inverted: hand inverted instead fits exactly as well.
        let raw = raw_frames(
            &s,
            Written {
                invert_eye: true,
                ..AS_IS
            },
        );
        let d = detect(&raw, &Declared::default(), Mode::Auto, "mm").unwrap();
        let chosen = *d.chosen_candidate().unwrap();
        let tied = *d.candidate(&d.tied.unwrap()).unwrap();
        assert_eq!(
            chosen.conventions.eye_poses,
            EyeConvention::TargetFromCamera
        );
        assert_eq!(tied.conventions.hand_poses, HandConvention::GripperFromBase);
        assert!(d.clear && d.separation > 10.0, "{d:?}");
        // Within the noise of each other: the residual cannot break the tie ...
        let ratio = tied.rotation_residual_deg / chosen.rotation_residual_deg;
        assert!((ratio - 1.0).abs() < 0.15, "{ratio}");
        // ... and the tied X is the pattern's pose in the base frame (X and C swapped).
        assert!((tied.x_length() - chosen.constant.translation.vector.norm()).abs() < 5.0);
        assert!((tied.x_length() - s.constant.translation.vector.norm()).abs() < 5.0);
        assert!(chosen.mounted_length < 0.5 * chosen.fixed_length);
        // The reasons name the prior and the tied reading's X.
        let reasons = d.reasons.join("\n");
        assert!(reasons.contains("what sits on the gripper"), "{reasons}");
        assert!(
            reasons.contains("the pattern's pose in the base frame"),
            "{reasons}"
        );
    }
}

#[test]
fn given_conventions_that_do_not_fit_are_named_with_the_fix() {
    for seed in 1..=3 {
        let s = recording(seed, Setup::EyeInHand);
        let raw = raw_frames(
            &s,
            Written {
                invert_hand: true,
                ..AS_IS
            },
        );
        let d = detect(&raw, &Declared::default(), Mode::Given, "mm").unwrap();
        assert_eq!(d.chosen, Conventions::default());
        assert!(d.contradicted);
        let warning = d.warnings.join("\n");
        assert!(warning.contains("do not fit"), "{warning}");
        assert!(
            warning.contains("--hand-poses gripper_from_base"),
            "{warning}"
        );
        assert_eq!(
            d.fix().map(|c| c.hand_poses),
            Some(HandConvention::GripperFromBase)
        );
        // Right as given: nothing to say.
        let right = detect(
            &raw_frames(&s, AS_IS),
            &Declared::default(),
            Mode::Given,
            "mm",
        )
        .unwrap();
        assert!(
            right.warnings.is_empty() && !right.contradicted,
            "{:?}",
            right.warnings
        );
        assert_eq!(right.fix(), None);
    }
}

#[test]
fn a_unit_mix_is_named_with_the_flags_to_pass() {
    for (scale, flags) in [
        (0.001, "--hand-units m --eye-units mm"),
        (1000.0, "--hand-units mm --eye-units m"),
        (0.1, "--hand-units cm --eye-units mm"),
    ] {
        let s = recording(2, Setup::EyeInHand);
        let raw = raw_frames(
            &s,
            Written {
                hand_scale: scale,
                ..AS_IS
            },
        );
        let d = detect(&raw, &Declared::default(), Mode::Given, "mm").unwrap();
        let ratio = d.unit_ratio.unwrap();
        assert!((ratio / scale - 1.0).abs() < 0.01, "{ratio}");
        assert_eq!(d.unit_flags.as_deref(), Some(flags));
        assert!(
            d.warnings.iter().any(|w| w.contains(flags)),
            "{:?}",
            d.warnings
        );
    }
}

/// Detection as the command line runs it with no flags: conventions detected, units fixed.
fn fixing_units() -> Interpretation {
    Interpretation {
        mode: Mode::Auto,
        fix_units: true,
        every: 1,
        ..Interpretation::default()
    }
}

/// The streams are checked once as read for their units; that check stands for the
/// conventions too only when nothing it saw changed. After a unit fix the conventions are
/// checked on the scaled streams, whose units then agree.
#[test]
fn the_conventions_are_checked_on_the_streams_as_the_unit_fix_left_them() {
    let s = recording(2, Setup::EyeInHand);
    let how = fixing_units();
    for (scale, hand_scale) in [(1.0, 1.0), (0.001, 1000.0), (1000.0, 1.0)] {
        let (hand, eye) = files(
            &s,
            Written {
                hand_scale: scale,
                ..AS_IS
            },
        );
        let recording = prepare(hand, eye, &quick(), &how).unwrap();
        // A hand in metres is multiplied up; a hand in micrometres leaves the eye to be.
        assert_eq!(recording.hand_scale, hand_scale, "hand written × {scale}");
        assert_eq!(
            recording.eye_scale,
            if scale > 1.0 { 1000.0 } else { 1.0 },
            "hand written × {scale}"
        );
        let detection = recording.detection.unwrap();
        let ratio = detection.unit_ratio.unwrap();
        assert!(
            (ratio - 1.0).abs() < 0.01,
            "hand written × {scale}: {ratio}"
        );
        assert_eq!(detection.unit_flags, None, "hand written × {scale}");
        assert_eq!(
            recording.conventions.hand_poses,
            HandConvention::BaseFromGripper
        );
        assert_eq!(
            recording.conventions.eye_poses,
            EyeConvention::CameraFromTarget
        );
    }
}

/// Numbers 100 times apart are centimetres against metres: both streams go on to millimetres,
/// so that the lengths are read in the unit they are in (centimetres read as millimetres made
/// X and its exports ten times too short).
#[test]
fn centimetres_against_metres_are_converted_to_millimetres_both() {
    let s = recording(2, Setup::EyeInHand);
    let how = fixing_units();
    // The synthetic recording is in mm: hand in cm and eye in m, then the other way round.
    for (hand_written, eye_written, hand_scale, eye_scale) in
        [(0.1, 0.001, 10.0, 1000.0), (0.001, 0.1, 1000.0, 10.0)]
    {
        let (hand, eye) = files(
            &s,
            Written {
                hand_scale: hand_written,
                eye_scale: eye_written,
                ..AS_IS
            },
        );
        let recording = prepare(hand, eye, &quick(), &how).unwrap();
        let case = format!("hand × {hand_written}, eye × {eye_written}");
        assert_eq!(
            (recording.hand_scale, recording.eye_scale),
            (hand_scale, eye_scale),
            "{case}"
        );
        assert_eq!(recording.units.length, Some("mm"), "{case}");
        assert!(
            recording
                .warnings
                .iter()
                .any(|w| w.contains("both were converted to millimetres")),
            "{case}: {:?}",
            recording.warnings
        );
        // The lengths the conventions are judged by are in that unit too.
        let words = format!("{:?}", recording.detection);
        assert!(!words.contains(" m from"), "{case}: {words}");
        let config = Config {
            conventions: recording.conventions,
            ..quick()
        };
        let x = pipeline::calibrate(&recording.pairing.frames, &config.checked().unwrap(), None)
            .unwrap()
            .x;
        let error = (x.translation.vector - s.x.translation.vector).norm();
        assert!(
            error < 0.05 * s.x.translation.vector.norm(),
            "{case}: X {} mm against the truth {} mm",
            x.translation.vector,
            s.x.translation.vector
        );
    }
}

#[test]
fn both_directions_of_one_real_hand_stream_give_one_x() {
    let Some(dir) = eth() else {
        return;
    };
    let folder = dir.join("5_falcon");
    let name = "5_falcon_merged";
    let hand_a = folder.join(format!("{name}-2017-04-07-12-36-38_falcon_vicon.csv"));
    let hand_b = folder.join(format!("{name}_vicon_falcon-2017-04-07-12-36-38.csv"));
    let eye = read(
        &folder.join(format!("{name}-2017-04-07-12-36-38_W_d.csv")),
        Role::Eye,
    );
    let config = Config {
        time_offset: handeye::config::TimeOffset::Auto,
        ..quick()
    };
    let how = Interpretation {
        fix_units: true,
        every: 1,
        ..Interpretation::default()
    };
    let results: Vec<_> = [hand_a, hand_b]
        .iter()
        .map(|path| {
            let recording = prepare(read(path, Role::Hand), eye.clone(), &config, &how).unwrap();
            let config = Config {
                conventions: recording.conventions,
                ..config.clone()
            };
            let x =
                pipeline::calibrate(&recording.pairing.frames, &config.checked().unwrap(), None)
                    .unwrap()
                    .x;
            (recording, x)
        })
        .collect();
    let [(a, xa), (b, xb)] = results.as_slice() else {
        panic!("two recordings");
    };
    // The two files are inverses of each other: the readings differ in the hand direction only.
    assert_ne!(a.conventions.hand_poses, b.conventions.hand_poses);
    assert_eq!(a.conventions.eye_poses, EyeConvention::TargetFromCamera);
    assert_eq!(b.conventions.eye_poses, EyeConvention::TargetFromCamera);
    assert_eq!(a.conventions.setup, Setup::EyeInHand);
    // ETH's W_E is target_from_camera; the camera is centimetres from the body.
    assert!(xa.translation.vector.norm() < 0.15, "{xa:?}");
    // Interpolating the hand poses one way round or the other pairs slightly different poses;
    // the final fit over all frames makes that immaterial (measured: 0.0002° and 0.01 mm).
    assert!(xa.rotation.angle_to(&xb.rotation).to_degrees() < 0.01);
    assert!((xa.translation.vector - xb.translation.vector).norm() < 1e-3);
    let offsets = [a, b].map(|r| r.alignment.unwrap().offset_s);
    assert!((offsets[0] - offsets[1]).abs() < 2e-3, "{offsets:?}");
}
