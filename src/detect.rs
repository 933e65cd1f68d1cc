//! Detection of wrong pose conventions and mixed length units, before calibrating.
//!
//! Units: the screw pitch (translation along the rotation axis) of a relative motion is the
//! same for hand and eye whatever X is and whichever way the poses point (it survives
//! inversion and conjugation), so the ratio of hand to eye pitches is the ratio of their
//! length units.
//!
//! Conventions: inverting every hand pose (or every eye pose) keeps each motion's rotation
//! angle and pitch but conjugates it by a different pose per motion, so no single X solves
//! `A X = X B` any more. Each way of reading the files is therefore scored by the rotation
//! residual of the X solved for it (Daniilidis, after bringing the hand translations to the
//! eye's unit with the pitch ratio, since rotation and translation are solved together); the
//! right one is at the noise level, the wrong ones far above. (A rotation-only score is not
//! enough: on a camera that always looks at the pattern, inverted hand rotations fit nearly
//! as well.) Inverting the hand poses and switching eye-in-hand for eye-to-hand give the same
//! equations, so the data cannot tell them apart: the setup is taken as given and only the pose
//! directions are judged.

use nalgebra::Isometry3;
use serde::Serialize;

use crate::config::{Config, TimeOffset};
use crate::motion::{MotionPair, axis_angle};
use crate::pose::{Conventions, EyeConvention, Frames, HandConvention, PoseStream};
use crate::solve::{Solver, solve};

/// Motions used for scoring, at most.
const MAX_MOTIONS: usize = 600;
/// Motions with smaller eye rotations say little about X.
const MIN_ANGLE_DEG: f64 = 10.0;
/// A given reading is "clearly worse" when its residual exceeds the best one's this many times.
const CLEARLY_WORSE: f64 = 3.0;

/// One way of reading the files and how well X fits it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Candidate {
    /// The conventions (the setup as given).
    pub conventions: Conventions,
    /// Median rotation residual of `A X = X B` with X solved for this reading, degrees.
    pub rotation_residual_deg: f64,
    /// Median translation residual divided by the median hand translation.
    pub translation_residual: f64,
}

/// What detection found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Detection {
    /// Every reading with the given setup, best first.
    pub candidates: Vec<Candidate>,
    /// The reading the user gave.
    pub given: Candidate,
    /// Hand translation unit over eye translation unit, from the screw pitches (1 when the
    /// units agree; 0.001 for hand in metres and eye in millimetres).
    pub unit_ratio: Option<f64>,
    /// The conventions to use instead, when the given ones are clearly worse.
    pub suggestion: Option<Conventions>,
    /// The unit flags to use, when the units differ.
    pub unit_flags: Option<String>,
    /// What to tell the user, with the numbers.
    pub warnings: Vec<String>,
}

/// Frame pairs spread over the recording with sizeable eye rotations.
fn motion_pairs(frames: &Frames) -> Vec<(usize, usize)> {
    let n = frames.len();
    let mut pairs = Vec::new();
    for span in [n / 10, n / 4, n / 2, 1 + n / 3] {
        for i in 0..n.saturating_sub(span.max(1)) {
            pairs.push((i, i + span.max(1)));
        }
    }
    pairs.retain(|&(i, j)| {
        let (Some(a), Some(b)) = (
            frames.camera_from_target.get(i),
            frames.camera_from_target.get(j),
        ) else {
            return false;
        };
        a.rotation.angle_to(&b.rotation) > MIN_ANGLE_DEG.to_radians()
    });
    let stride = pairs.len().div_ceil(MAX_MOTIONS).max(1);
    pairs.into_iter().step_by(stride).collect()
}

fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let middle = values.len() / 2;
    Some(
        *values
            .select_nth_unstable_by(middle, |a, b| a.total_cmp(b))
            .1,
    )
}

/// The hand/eye unit ratio from the pitches of motions with the larger eye pitches.
fn unit_ratio(motions: &[MotionPair]) -> Option<f64> {
    let mut pitches: Vec<(f64, f64)> = motions
        .iter()
        .map(|m| {
            let (axis_a, _) = axis_angle(&m.gripper_j_from_gripper_i.rotation);
            let (axis_b, _) = axis_angle(&m.camera_j_from_camera_i.rotation);
            (
                m.gripper_j_from_gripper_i
                    .translation
                    .vector
                    .dot(&axis_a)
                    .abs(),
                m.camera_j_from_camera_i
                    .translation
                    .vector
                    .dot(&axis_b)
                    .abs(),
            )
        })
        .collect();
    pitches.sort_by(|a, b| b.1.total_cmp(&a.1));
    pitches.truncate(pitches.len().div_ceil(2));
    median(
        pitches
            .iter()
            .filter(|(_, b)| *b > 0.0)
            .map(|(a, b)| a / b)
            .collect(),
    )
}

/// The flags for a unit ratio that is a power of ten other than 1.
fn unit_flags(ratio: f64) -> Option<String> {
    let exponent = ratio.log10();
    let k = exponent.round();
    if k == 0.0 || (exponent - k).abs() > 0.1 {
        return None;
    }
    let names = [(0, "mm"), (1, "cm"), (3, "m")];
    // hand unit / eye unit = 10^k with units expressed in mm: hand = eye + k (in log10 mm).
    let flags = names.iter().find_map(|&(eye, eye_name)| {
        let hand = eye - k as i32;
        names
            .iter()
            .find(|(h, _)| *h == hand)
            .map(|(_, hand_name)| format!("--hand-units {hand_name} --eye-units {eye_name}"))
    });
    Some(flags.unwrap_or_else(|| format!("--hand-scale {}", 10f64.powf(-k))))
}

/// Checks the streams as stored in the files: pairs them without converting the poses, with
/// the time offset already found (`time_offset_s`, so that `--time-offset auto` is estimated
/// once, with the given conventions), and scores every reading against `config`'s conventions.
pub fn check_streams(
    hand: &PoseStream,
    eye: &PoseStream,
    config: &Config,
    time_offset_s: Option<f64>,
) -> Option<Detection> {
    let raw = Config {
        conventions: Conventions::default(),
        time_offset: time_offset_s.map_or(TimeOffset::None, TimeOffset::Seconds),
        ..config.clone()
    };
    let (pairing, _) = crate::timing::pair(hand, eye, &raw).ok()?;
    detect(&pairing.frames, &config.conventions)
}

/// Scores every reading of the paired raw frames (poses as stored in the files, paired with
/// no conversion) against the given conventions.
pub fn detect(raw: &Frames, given: &Conventions) -> Option<Detection> {
    let pairs = motion_pairs(raw);
    if pairs.len() < 3 {
        return None;
    }
    let readings: Vec<Conventions> = [
        (
            HandConvention::BaseFromGripper,
            EyeConvention::CameraFromTarget,
        ),
        (
            HandConvention::GripperFromBase,
            EyeConvention::CameraFromTarget,
        ),
        (
            HandConvention::BaseFromGripper,
            EyeConvention::TargetFromCamera,
        ),
        (
            HandConvention::GripperFromBase,
            EyeConvention::TargetFromCamera,
        ),
    ]
    .into_iter()
    .map(|(hand_poses, eye_poses)| Conventions {
        hand_poses,
        eye_poses,
        setup: given.setup,
    })
    .collect();
    let motions_for = |c: &Conventions, hand_scale: f64| -> Vec<MotionPair> {
        let hand: Vec<Isometry3<f64>> = raw
            .base_from_gripper
            .iter()
            .map(|p| {
                let mut p = c.hand_to_internal(*p);
                p.translation.vector *= hand_scale;
                p
            })
            .collect();
        let eye: Vec<Isometry3<f64>> = raw
            .camera_from_target
            .iter()
            .map(|p| c.eye_to_internal(*p))
            .collect();
        let frames = Frames::new(hand, eye);
        pairs
            .iter()
            .filter_map(|&(i, j)| MotionPair::between(&frames, i, j))
            .collect()
    };
    // Pitches do not depend on the reading: the unit ratio first, to score in one unit.
    let ratio = unit_ratio(&motions_for(given, 1.0));
    let hand_scale = ratio
        .filter(|r| *r > 0.0 && !(0.5..2.0).contains(r))
        .map_or(1.0, |r| 1.0 / r);
    let mut candidates: Vec<Candidate> = readings
        .iter()
        .map(|c| {
            let motions = motions_for(c, hand_scale);
            let (rotation, translation) = match solve(Solver::Daniilidis, &motions) {
                Ok(x) => {
                    let length = median(
                        motions
                            .iter()
                            .map(|m| m.gripper_j_from_gripper_i.translation.vector.norm())
                            .collect(),
                    )
                    .unwrap_or(1.0)
                    .max(f64::MIN_POSITIVE);
                    let residuals: Vec<_> = motions
                        .iter()
                        .map(|m| crate::solve::refine::residuals(m, &x))
                        .collect();
                    (
                        median(
                            residuals
                                .iter()
                                .map(|(r, _)| r.norm().to_degrees())
                                .collect(),
                        ),
                        median(residuals.iter().map(|(_, t)| t.norm() / length).collect()),
                    )
                }
                Err(_) => (None, None),
            };
            Candidate {
                conventions: *c,
                rotation_residual_deg: rotation.unwrap_or(f64::INFINITY),
                translation_residual: translation.unwrap_or(f64::INFINITY),
            }
        })
        .collect();
    candidates.sort_by(|a, b| {
        a.rotation_residual_deg
            .total_cmp(&b.rotation_residual_deg)
            .then(a.translation_residual.total_cmp(&b.translation_residual))
    });
    let given_candidate = *candidates
        .iter()
        .find(|c| c.conventions == *given)
        .or(candidates.first())?;
    let best = *candidates.first()?;
    let mut warnings = Vec::new();
    let suggestion = (best.conventions != *given
        && given_candidate.rotation_residual_deg
            > CLEARLY_WORSE * best.rotation_residual_deg.max(1e-9))
    .then_some(best.conventions);
    if let Some(better) = suggestion {
        let mut fixes = Vec::new();
        if better.hand_poses != given.hand_poses {
            let name = crate::report::hand_name(better.hand_poses);
            fixes.push(format!(
                "hand poses look like {name}: pass --hand-poses {name} (equivalently, the \
                 camera may be mounted the other way: check --setup)"
            ));
        }
        if better.eye_poses != given.eye_poses {
            let name = crate::report::eye_name(better.eye_poses);
            fixes.push(format!(
                "eye poses look like {name}: pass --eye-poses {name}"
            ));
        }
        warnings.push(format!(
            "{}; X fits that reading with a median rotation residual of {:.3}°, the given one \
             with {:.3}° (or pass --conventions auto)",
            fixes.join("; "),
            best.rotation_residual_deg,
            given_candidate.rotation_residual_deg
        ));
    }
    let flags = ratio.and_then(unit_flags);
    if let (Some(r), Some(f)) = (ratio, &flags) {
        warnings.push(format!(
            "hand translations are {r:.4} times the eye translations along the rotation axes, \
             where they should be equal: the units differ, pass {f}"
        ));
    } else if let Some(r) = ratio.filter(|r| !(0.5..2.0).contains(r)) {
        warnings.push(format!(
            "hand translations are {r:.3} times the eye translations along the rotation axes, \
             where they should be equal: check the units (--hand-scale, --eye-scale)"
        ));
    }
    Some(Detection {
        candidates,
        given: given_candidate,
        unit_ratio: ratio,
        suggestion,
        unit_flags: flags,
        warnings,
    })
}
