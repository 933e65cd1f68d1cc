//! The verdict on X: good on a clean recording and stable while θt and the codebook move, wrong
//! with the fix when the conventions or units are wrong, doubtful when the motions leave X
//! loose or θt thins a small recording; on the shared real recordings never `good` for the
//! poorly conditioned one and never `wrong` for the tracker recordings.

mod common;

use common::{eth, quick, read, stream};
use handeye::Config;
use handeye::detect::{Declared, Mode};
use handeye::pipeline;
use handeye::pose::{Role, Setup};
use handeye::recording::{Interpretation, Recording, prepare};
use handeye::synth::{SynthConfig, Synthetic, synthesize};
use handeye::verdict::{Level, Verdict, judge};

/// The synthetic recording's files, the hand poses inverted and its translations scaled as
/// asked.
fn recording_of(
    s: &Synthetic,
    invert_hand: bool,
    hand_scale: f64,
    how: &Interpretation,
) -> Recording {
    let times = s.frames.times.clone().unwrap_or_default();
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
    prepare(
        stream(hand, &times, "hand"),
        stream(s.frames.camera_from_target.clone(), &times, "eye"),
        &quick(),
        how,
    )
    .unwrap()
}

fn verdict(recording: &Recording, config: &Config) -> Verdict {
    let config = Config {
        conventions: recording.conventions,
        ..config.clone()
    };
    let c =
        pipeline::calibrate(&recording.pairing.frames, &config.checked().unwrap(), None).unwrap();
    judge(recording, &c)
}

fn auto() -> Interpretation {
    Interpretation {
        mode: Mode::Auto,
        fix_units: true,
        every: 1,
        ..Interpretation::default()
    }
}

#[test]
fn a_clean_recording_is_good_whatever_theta_t_and_the_codebook() {
    for seed in 1..=3 {
        let s = synthesize(&SynthConfig {
            frames: 120,
            seed,
            ..SynthConfig::default()
        });
        let recording = recording_of(&s, false, 1.0, &auto());
        for theta_t_deg in [10.0, 15.0, 20.0] {
            for codebook in [200, 350, 500] {
                let config = Config {
                    theta_t_deg,
                    codebook,
                    ..quick()
                };
                let v = verdict(&recording, &config);
                assert_eq!(
                    v.level,
                    Level::Good,
                    "seed {seed}, θt {theta_t_deg}, {codebook}: {}",
                    v.text()
                );
                assert!(v.line().starts_with("verdict: good"), "{}", v.line());
                for name in ["conventions", "residuals", "determination"] {
                    assert!(
                        v.checks.iter().any(|c| c.name == name),
                        "no {name} check: {}",
                        v.text()
                    );
                }
            }
        }
    }
}

#[test]
fn conventions_given_wrong_are_wrong_and_the_verdict_names_the_fix() {
    let s = synthesize(&SynthConfig {
        frames: 80,
        seed: 4,
        ..SynthConfig::default()
    });
    let given = Interpretation {
        mode: Mode::Given,
        declared: Declared::default(),
        ..auto()
    };
    let v = verdict(&recording_of(&s, true, 1.0, &given), &quick());
    assert_eq!(v.level, Level::Wrong, "{}", v.text());
    assert!(
        v.line().contains("--hand-poses gripper_from_base"),
        "{}",
        v.line()
    );
    // The same files read with auto: good.
    let v = verdict(&recording_of(&s, true, 1.0, &auto()), &quick());
    assert_eq!(v.level, Level::Good, "{}", v.text());
}

#[test]
fn units_left_mixed_are_wrong_with_the_flags() {
    let s = synthesize(&SynthConfig {
        frames: 80,
        seed: 5,
        ..SynthConfig::default()
    });
    let kept = Interpretation {
        fix_units: false,
        ..auto()
    };
    let v = verdict(&recording_of(&s, false, 0.001, &kept), &quick());
    assert_eq!(v.level, Level::Wrong, "{}", v.text());
    // Units or scales were given (no fixing): the flags for the raw files would go round in a
    // circle, so the advice says what is still off after them.
    let units = v.checks.iter().find(|c| c.name == "units").unwrap();
    assert!(
        units
            .message
            .contains("with the ones given, the eye translations are still 10"),
        "{}",
        units.message
    );
}

#[test]
fn rotations_about_one_axis_leave_x_loose_and_say_so() {
    let s = synthesize(&SynthConfig {
        frames: 120,
        seed: 6,
        single_axis: true,
        ..SynthConfig::default()
    });
    let v = verdict(&recording_of(&s, false, 1.0, &auto()), &quick());
    assert_eq!(v.level, Level::Doubtful, "{}", v.text());
    let check = v.checks.iter().find(|c| c.name == "determination").unwrap();
    assert_eq!(check.level, Level::Doubtful, "{}", v.text());
    assert!(check.message.contains("undetermined"), "{}", check.message);
    // The tie the size prior could not break is said with the lengths it compared (what rides
    // on the gripper against the fixed part), not with the two readings' X.
    assert!(
        v.checks.iter().any(|c| c.name == "conventions"
            && c.message.contains("what sits on the gripper is")
            && c.message
                .contains("too alike (under 1.5×) to tell by size from the tied reading")),
        "{}",
        v.text()
    );
    // Nor can such motions confirm a reading of the poses: `synth --single-axis` as it comes,
    // eye-in-hand, reads best as eye-to-hand, 32.6 times better than the other way round.
    let s = synthesize(&SynthConfig {
        single_axis: true,
        ..SynthConfig::default()
    });
    let v = verdict(&recording_of(&s, false, 1.0, &auto()), &quick());
    let conventions = v.checks.iter().find(|c| c.name == "conventions").unwrap();
    assert_eq!(conventions.level, Level::Doubtful, "{}", v.text());
    assert!(
        conventions
            .message
            .contains("pass --hand-poses, --eye-poses and --setup if you know them"),
        "{}",
        conventions.message
    );
}

#[test]
fn a_small_recording_thinned_by_theta_t_is_doubtful() {
    let s = synthesize(&SynthConfig {
        frames: 10,
        seed: 7,
        ..SynthConfig::default()
    });
    let recording = recording_of(&s, false, 1.0, &auto());
    let config = Config {
        theta_t_deg: 60.0,
        codebook: 5,
        ..quick()
    };
    let v = verdict(&recording, &config);
    // The summary's warnings say so too.
    let c =
        pipeline::calibrate(&recording.pairing.frames, &config.checked().unwrap(), None).unwrap();
    assert!(
        c.warnings
            .iter()
            .any(|w| w.contains("θt dropped") && w.contains("of the 45 motions")),
        "{:?}",
        c.warnings
    );
    let check = v.checks.iter().find(|c| c.name == "pre-selection");
    assert!(
        check.is_some_and(|c| c.level == Level::Doubtful),
        "{}",
        v.text()
    );
    assert!(v.level >= Level::Doubtful);
    let config = Config {
        theta_t_deg: 0.0,
        codebook: 5,
        ..quick()
    };
    let v = verdict(&recording, &config);
    assert!(
        v.checks.iter().all(|c| c.name != "pre-selection"),
        "{}",
        v.text()
    );
}

#[test]
fn the_real_recordings_get_an_honest_verdict() {
    let Some(dir) = eth() else {
        return;
    };
    let config = Config {
        time_offset: handeye::config::TimeOffset::Auto,
        ..quick()
    };
    let judge_files = |hand: &str, eye: &str| {
        let recording = prepare(
            read(&dir.join(hand), Role::Hand),
            read(&dir.join(eye), Role::Eye),
            &config,
            &auto(),
        )
        .unwrap();
        (verdict(&recording, &config), recording)
    };
    // Rotations about one axis: X is not determined, and the verdict says so.
    let (v, _) = judge_files(
        "robot_arm_sim/robot_arm_sim_hand.csv",
        "robot_arm_sim/robot_arm_sim_camera.csv",
    );
    assert_ne!(v.level, Level::Good, "{}", v.text());
    // Read as detected, X is 3.3 m long and the fit over every frame moves the selection's X
    // by 29° and 1.4 m, hundreds of times a frame's noise; one plausibility check, not a
    // passing and a failing one.
    // The eye poses as read by default look inverted: said as the default, with the flag.
    assert!(
        v.checks.iter().any(|c| c.name == "conventions"
            && c.message
                .contains("read as camera_from_target (the default)")
            && c.message.contains("pass --eye-poses target_from_camera")),
        "{}",
        v.text()
    );
    let fit = v.checks.iter().find(|c| c.name == "final fit").unwrap();
    assert_eq!(fit.level, Level::Doubtful, "{}", v.text());
    assert!(fit.message.contains("disagree"), "{}", fit.message);
    let plausible: Vec<_> = v
        .checks
        .iter()
        .filter(|c| c.name == "plausibility")
        .collect();
    assert_eq!(plausible.len(), 1, "{}", v.text());
    assert_eq!(plausible[0].level, Level::Doubtful, "{}", v.text());
    // Read the right way round, the final fit claims ±2.8 mm, which the one axis of rotation
    // makes meaningless (the bootstrap: ±146 mm).
    let declared = Interpretation {
        declared: Declared {
            hand_poses: Some(handeye::pose::HandConvention::BaseFromGripper),
            eye_poses: Some(handeye::pose::EyeConvention::TargetFromCamera),
            setup: None,
        },
        ..auto()
    };
    let recording = prepare(
        read(
            &dir.join("robot_arm_sim/robot_arm_sim_hand.csv"),
            Role::Hand,
        ),
        read(
            &dir.join("robot_arm_sim/robot_arm_sim_camera.csv"),
            Role::Eye,
        ),
        &config,
        &declared,
    )
    .unwrap();
    let v = verdict(&recording, &config);
    let determination = v.checks.iter().find(|c| c.name == "determination").unwrap();
    assert_eq!(determination.level, Level::Doubtful, "{}", v.text());
    assert!(
        determination.message.contains("turn about one axis")
            && determination.message.contains("cannot be trusted"),
        "{}",
        determination.message
    );
    // The depth camera of the tracker recordings: read right, so never wrong.
    for (hand, eye) in [
        (
            "5_falcon/5_falcon_merged-2017-04-07-12-36-38_falcon_vicon.csv",
            "5_falcon/5_falcon_merged-2017-04-07-12-36-38_W_d.csv",
        ),
        (
            "5_falcon/5_falcon_merged_vicon_falcon-2017-04-07-12-36-38.csv",
            "5_falcon/5_falcon_merged-2017-04-07-12-36-38_W_d.csv",
        ),
    ] {
        let (v, recording) = judge_files(hand, eye);
        assert_ne!(v.level, Level::Wrong, "{hand}: {}", v.text());
        assert_eq!(recording.conventions.setup, Setup::EyeInHand);
        let conventions = v.checks.iter().find(|c| c.name == "conventions").unwrap();
        assert_ne!(conventions.level, Level::Wrong, "{}", v.text());
        eprintln!("{hand}: {}", v.text());
    }
}

#[test]
fn a_clean_eye_to_hand_recording_is_good_and_plausible() {
    for seed in 1..=3 {
        let s = synthesize(&SynthConfig {
            frames: 120,
            seed,
            setup: Setup::EyeToHand,
            ..SynthConfig::default()
        });
        let recording = recording_of(&s, false, 1.0, &auto());
        assert_eq!(recording.conventions.setup, Setup::EyeToHand);
        let v = verdict(&recording, &quick());
        assert_eq!(v.level, Level::Good, "seed {seed}: {}", v.text());
        let plausibility = v.checks.iter().find(|c| c.name == "plausibility").unwrap();
        assert!(
            plausibility.message.contains("from the base"),
            "{}",
            plausibility.message
        );
    }
}

#[test]
fn noise_free_frames_determine_x_exactly() {
    let s = synthesize(&SynthConfig {
        frames: 120,
        seed: 2,
        eye_rotation_noise_deg: 0.0,
        eye_translation_noise: 0.0,
        ..SynthConfig::default()
    });
    let recording = recording_of(&s, false, 1.0, &auto());
    let config = Config {
        conventions: recording.conventions,
        ..quick()
    };
    let c =
        pipeline::calibrate(&recording.pairing.frames, &config.checked().unwrap(), None).unwrap();
    let v = judge(&recording, &c);
    assert_eq!(v.level, Level::Good, "{}", v.text());
    // Zero noise puts the fit's scales at their floors; the translations were once called
    // unconstrained beside the rotations' information, 1e24 times theirs.
    let fit = c.frame_fit.unwrap();
    for std in fit.predicted_translation_std {
        assert!(std.is_finite() && std < 1e-6, "{std}");
    }
    for std in fit.predicted_rotation_std_deg {
        assert!(std.is_finite() && std < 1e-9, "{std}");
    }
}

#[test]
fn without_the_final_fit_determination_is_judged_by_the_axes_alone() {
    let no_fit = Config {
        frame_fit: false,
        ..quick()
    };
    let clean = synthesize(&SynthConfig {
        frames: 120,
        seed: 3,
        ..SynthConfig::default()
    });
    let v = verdict(&recording_of(&clean, false, 1.0, &auto()), &no_fit);
    let check = v.checks.iter().find(|c| c.name == "determination").unwrap();
    assert_eq!(check.level, Level::Good, "{}", v.text());
    assert!(check.message.contains("--bootstrap"), "{}", check.message);
    assert!(
        v.checks.iter().all(|c| c.name != "final fit"),
        "{}",
        v.text()
    );
    let one_axis = synthesize(&SynthConfig {
        frames: 120,
        seed: 6,
        single_axis: true,
        ..SynthConfig::default()
    });
    let v = verdict(&recording_of(&one_axis, false, 1.0, &auto()), &no_fit);
    let check = v.checks.iter().find(|c| c.name == "determination").unwrap();
    assert_eq!(check.level, Level::Doubtful, "{}", v.text());
    assert!(
        check.message.contains("turn about one axis"),
        "{}",
        check.message
    );
}
