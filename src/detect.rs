//! Detection of the pose conventions and of mixed length units, before calibrating.
//!
//! Units: the screw pitch (translation along the rotation axis) of a relative motion is the
//! same for hand and eye whatever X is and whichever way the poses point (it survives
//! inversion and conjugation), so the ratio of hand to eye pitches is the ratio of their
//! length units.
//!
//! Conventions: the files may hold each pose either way round (`base_from_gripper` or its
//! inverse, `camera_from_target` or its inverse), and the camera may ride on the gripper or
//! stand in the world. With the poses read the right way, `H_k X E_k = C` for every frame k
//! (hand pose H, eye pose E, C the other fixed transform). Each reading is scored by the rotation
//! residual of the X solved for it (Daniilidis, after bringing the hand translations to the
//! eye's unit with the pitch ratio).
//!
//! The four readings of the pose directions fall into two classes that the residual tells
//! apart, and within a class into a tie that no residual can break: inverting both hand and eye
//! poses turns `H X E = C` into `H⁻¹ C E⁻¹ = X`, the same equations with X and C swapped. So
//! reading the hand poses inverted where the eye poses should have been gives an X that fits
//! exactly as well, and is the pattern's pose in the base frame instead of the camera's on the
//! gripper. The mounting is a relabelling too: eye-to-hand with the hand poses as given is
//! eye-in-hand with them inverted. The tie is broken by stated priors, strongest first:
//!
//! 1. what the user declared (`--hand-poses`, `--eye-poses`, `--setup`);
//! 2. size: what is mounted on the gripper (the camera eye-in-hand, the pattern eye-to-hand)
//!    sits closer to it than the fixed part sits to the base or tracker (centimetres against
//!    decimetres or metres);
//! 3. the field of view: read as `camera_from_target`, the pattern's position lies in front of
//!    the camera within its field of view, close to the optical axis (z in OpenCV's and ROS's
//!    optical frames); read the other way round, the same numbers give the camera's position
//!    seen from the pattern, as far off the pattern's z axis as the camera's viewing angle.
//!    It speaks only when one reading stays near the axis and the other does not (a camera
//!    that looks at its pattern square on, or a frame with another optical axis, gives no
//!    answer);
//! 4. the default mounting, eye-in-hand.
//!
//! A prior that cannot tell (sizes within 1.5× of each other, both readings near the axis)
//! abstains and says so; the choice and every reason for it are reported, with the X the tied
//! reading would give.

use nalgebra::{Isometry3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::{Config, TimeOffset};
use crate::motion::{MotionPair, axis_angle};
use crate::pose::{Conventions, EyeConvention, Frames, HandConvention, PoseStream, Setup};
use crate::solve::{Solver, solve};
use crate::stats::median;

/// Motions used for scoring, at most.
const MAX_MOTIONS: usize = 600;
/// Frames used for the fixed transform C and the field-of-view prior, at most.
const MAX_FRAMES: usize = 600;
/// Motions with smaller eye rotations say little about X.
const MIN_ANGLE_DEG: f64 = 10.0;
/// One class of readings fits clearly better when its residual is this many times smaller.
pub const CLEAR_SEPARATION: f64 = 2.0;
/// The size prior abstains when the mounted and the fixed transform are within this factor.
pub(crate) const SIZE_UNDECIDED: f64 = 1.5;
/// The field-of-view prior speaks when one reading keeps the pattern within
/// [`FOV_NARROW_DEG`] of the camera's optical axis (median; [`FOV_EDGE_DEG`] for nine frames in
/// ten) and the other reading puts it at least twice as far off, beyond [`FOV_NARROW_DEG`].
const FOV_NARROW_DEG: f64 = 25.0;
const FOV_EDGE_DEG: f64 = 45.0;

/// How the conventions are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// What is not declared is detected: the class of readings by the residual, the tie by the
    /// priors.
    #[default]
    Auto,
    /// The declared conventions (defaults where not declared) are used as they are; detection
    /// only warns.
    Given,
}

/// What the user said about the conventions; `None` where they said nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Declared {
    /// `--hand-poses`.
    pub hand_poses: Option<HandConvention>,
    /// `--eye-poses`.
    pub eye_poses: Option<EyeConvention>,
    /// `--setup`.
    pub setup: Option<Setup>,
}

impl Declared {
    /// Everything declared, as the given conventions say.
    pub fn all(conventions: Conventions) -> Declared {
        Declared {
            hand_poses: Some(conventions.hand_poses),
            eye_poses: Some(conventions.eye_poses),
            setup: Some(conventions.setup),
        }
    }

    /// Whether a reading agrees with everything declared.
    pub fn allows(&self, c: &Conventions) -> bool {
        self.hand_poses.is_none_or(|h| h == c.hand_poses)
            && self.eye_poses.is_none_or(|e| e == c.eye_poses)
            && self.setup.is_none_or(|s| s == c.setup)
    }

    /// The declared conventions with the defaults where nothing was declared.
    pub fn with_defaults(&self) -> Conventions {
        Conventions {
            hand_poses: self.hand_poses.unwrap_or_default(),
            eye_poses: self.eye_poses.unwrap_or_default(),
            setup: self.setup.unwrap_or_default(),
        }
    }
}

/// One way of reading the files and the X it gives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Candidate {
    /// Pose directions and mounting.
    pub conventions: Conventions,
    /// Median rotation residual of `A X = X B` with X solved for this reading, degrees.
    pub rotation_residual_deg: f64,
    /// Median translation residual divided by the median hand translation.
    pub translation_residual: f64,
    /// X for this reading (`gripper_from_camera` or `base_from_camera`), eye length unit.
    #[serde(skip)]
    pub x: Isometry3<f64>,
    /// The other fixed transform C of `H X E = C` (`base_from_target` or `gripper_from_target`).
    #[serde(skip)]
    pub constant: Isometry3<f64>,
    /// Translation length of what is mounted on the gripper (the camera eye-in-hand, the
    /// pattern eye-to-hand), eye length unit.
    pub mounted_length: f64,
    /// Translation length of the fixed part from the base (the pattern eye-in-hand, the camera
    /// eye-to-hand).
    pub fixed_length: f64,
    /// Median angle of the eye poses' translations, read as `camera_from_target` the way this
    /// reading takes them, from the camera's z axis (its optical axis in OpenCV's and ROS's
    /// optical frames), degrees: small when the pattern stays in the field of view.
    pub eye_off_axis_deg: f64,
    /// Whether this reading is in the class that fits.
    pub fits: bool,
}

impl Candidate {
    /// Length of X's translation.
    pub fn x_length(&self) -> f64 {
        self.x.translation.vector.norm()
    }
}

/// What detection found and chose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Detection {
    /// The mode the choice was made in.
    pub mode: Mode,
    /// Every reading (4 pose directions × 2 mountings), the chosen one first, then the rest of
    /// the class that fits, then the others by residual.
    pub candidates: Vec<Candidate>,
    /// The reading to calibrate with: the best by the priors (auto) or the given one.
    pub chosen: Conventions,
    /// The conventions the flags (and the defaults) say.
    pub given: Conventions,
    /// The reading that fits exactly as well with the same mounting and gives the other X
    /// (X and C swapped), when there is one.
    pub tied: Option<Conventions>,
    /// Residual of the class that does not fit over the one that does (≥ 1).
    pub separation: f64,
    /// Whether the residual tells the classes apart clearly ([`CLEAR_SEPARATION`]).
    pub clear: bool,
    /// Why the chosen reading was taken, in plain words.
    pub reasons: Vec<String>,
    /// What detection could not settle, in plain words (each one makes the verdict doubtful).
    pub doubts: Vec<String>,
    /// Whether the chosen reading contradicts the data (given mode, or declarations that do
    /// not fit): the calibration is wrong.
    pub contradicted: bool,
    /// Hand translation unit over eye translation unit, from the screw pitches (1 when the
    /// units agree; 0.001 for hand in metres and eye in millimetres).
    pub unit_ratio: Option<f64>,
    /// The unit flags to use, when the units differ by a power of ten.
    pub unit_flags: Option<String>,
    /// What to tell the user, with the numbers and the flags.
    pub warnings: Vec<String>,
}

impl Detection {
    /// The candidate for some conventions.
    pub fn candidate(&self, c: &Conventions) -> Option<&Candidate> {
        self.candidates.iter().find(|k| k.conventions == *c)
    }

    /// The chosen candidate.
    pub fn chosen_candidate(&self) -> Option<&Candidate> {
        self.candidate(&self.chosen)
    }

    /// The reading detection would choose in auto mode, when it differs from the given one.
    pub fn fix(&self) -> Option<Conventions> {
        let best = self.candidates.iter().find(|c| c.fits)?.conventions;
        (best != self.given).then_some(best)
    }
}

/// The flags that state a reading, relative to what was given ("the defaults" when none).
pub fn flags(c: &Conventions, given: &Conventions) -> String {
    let mut flags = Vec::new();
    if c.hand_poses != given.hand_poses {
        flags.push(format!("--hand-poses {}", c.hand_poses.name()));
    }
    if c.eye_poses != given.eye_poses {
        flags.push(format!("--eye-poses {}", c.eye_poses.name()));
    }
    if c.setup != given.setup {
        flags.push(format!("--setup {}", c.setup.name()));
    }
    if flags.is_empty() {
        "the defaults".into()
    } else {
        flags.join(" ")
    }
}

/// The reading in words: "hand poses base_from_gripper, eye poses target_from_camera,
/// eye-in-hand".
pub fn describe(c: &Conventions) -> String {
    format!(
        "hand poses {}, eye poses {}, {}",
        c.hand_poses.name(),
        c.eye_poses.name(),
        c.setup.name()
    )
}

/// A length with its unit, to a tenth of a millimetre.
fn length(value: f64, unit: &str) -> String {
    match unit {
        "mm" => format!("{value:.1} mm"),
        "m" => format!("{value:.4} m"),
        _ => format!("{value:.4} {unit}"),
    }
}

/// What a candidate's X would be, in words, with its length in `unit`.
pub fn meaning(candidate: &Candidate, unit: &str) -> String {
    let x = length(candidate.x_length(), unit);
    let c = length(candidate.constant.translation.vector.norm(), unit);
    match candidate.conventions.setup {
        Setup::EyeInHand if candidate.mounted_length <= candidate.fixed_length => format!(
            "gripper_from_camera of {x}: the camera {x} from the gripper, the pattern {c} from \
             the base"
        ),
        Setup::EyeInHand => format!(
            "gripper_from_camera of {x}, longer than the {c} it leaves between the base and the \
             pattern: what it holds is more likely the pattern's pose in the base frame than the \
             camera's on the gripper"
        ),
        Setup::EyeToHand if candidate.mounted_length <= candidate.fixed_length => format!(
            "base_from_camera of {x}: the camera {x} from the base, the pattern {c} from the \
             gripper"
        ),
        Setup::EyeToHand => format!(
            "base_from_camera of {x}, shorter than the {c} it leaves between the gripper and the \
             pattern: what it holds is more likely the pattern's pose on the gripper than the \
             camera's in the world"
        ),
    }
}

/// Frame pairs spread over the recording with sizeable eye rotations (at most 600, whatever the
/// parameters of a calibration: the verdict judges X on them too).
pub(crate) fn motion_pairs(frames: &Frames) -> Vec<(usize, usize)> {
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

/// The power of ten a unit ratio is, when it is one other than 1 (within 10 %).
pub fn unit_power(ratio: f64) -> Option<i32> {
    let exponent = ratio.log10();
    let k = exponent.round();
    (k != 0.0 && (exponent - k).abs() <= 0.1 && k.abs() <= 6.0).then_some(k as i32)
}

/// The flags for a unit ratio that is a power of ten other than 1.
fn unit_flags(ratio: f64) -> Option<String> {
    unit_power(ratio).map(unit_flags_for)
}

/// The flags that say so when the hand numbers are 10^k times the eye numbers.
pub fn unit_flags_for(k: i32) -> String {
    let names = [(0, "mm"), (1, "cm"), (3, "m")];
    // The numbers' ratio is 10^k, so the units' ratio is 10^-k: hand = eye - k in log10 mm.
    let flags = names.iter().find_map(|&(eye, eye_name)| {
        let hand = eye - k;
        names
            .iter()
            .find(|(h, _)| *h == hand)
            .map(|(_, hand_name)| format!("--hand-units {hand_name} --eye-units {eye_name}"))
    });
    flags.unwrap_or_else(|| format!("--hand-scale {}", 10f64.powi(-k)))
}

/// The warning on a unit mismatch by a power of ten, with the flags that fix it.
fn unit_warning(ratio: f64, flags: &str) -> String {
    format!(
        "hand translations are {ratio:.4} times the eye translations along the rotation axes, \
         where they should be equal: the units differ, pass {flags}"
    )
}

impl Detection {
    /// Rewords a unit mismatch for streams already scaled by given units or scales: the flags
    /// fix the numbers as they are in the files, so after given ones they would go round in a
    /// circle; say what is still off instead.
    pub(crate) fn after_given_units(&mut self) {
        let (Some(ratio), Some(flags)) = (self.unit_ratio, self.unit_flags.clone()) else {
            return;
        };
        let (larger, smaller, factor) = if ratio >= 1.0 {
            ("hand", "eye", ratio)
        } else {
            ("eye", "hand", 1.0 / ratio)
        };
        let factor = crate::numeric::fixed(factor, 1);
        let old = unit_warning(ratio, &flags);
        for warning in self.warnings.iter_mut().filter(|w| **w == old) {
            *warning = format!(
                "after the units or scales given, the {larger} translations are {factor} times \
                 the {smaller} ones along the rotation axes, where they should be equal: check \
                 the units against the files (the same for both, when both are in one)"
            );
        }
        self.unit_flags = Some(format!(
            "other --hand-units/--eye-units (or --hand-scale/--eye-scale): with the ones given, \
             the {larger} translations are still {factor} times the {smaller} ones"
        ));
    }
}

/// Checks the streams as stored in the files: pairs them without converting the poses, with
/// the time offset already found (`time_offset_s`), and detects the reading.
pub fn check_streams(
    hand: &PoseStream,
    eye: &PoseStream,
    config: &Config,
    declared: &Declared,
    mode: Mode,
    time_offset_s: Option<f64>,
    unit: &str,
) -> Option<Detection> {
    let raw = Config {
        conventions: Conventions::default(),
        time_offset: time_offset_s.map_or(TimeOffset::None, TimeOffset::Seconds),
        ..config.clone()
    };
    let (pairing, _) = crate::timing::pair(hand, eye, &raw).ok()?;
    detect(&pairing.frames, declared, mode, unit)
}

/// The pose directions of the four readings, eye-in-hand.
const DIRECTIONS: [(HandConvention, EyeConvention); 4] = [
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
];

/// The eye-in-hand reading whose equations a reading shares: eye-to-hand with the hand poses
/// one way is eye-in-hand with them the other way.
pub fn equivalent_eye_in_hand(c: &Conventions) -> Conventions {
    Conventions {
        hand_poses: match c.setup {
            Setup::EyeInHand => c.hand_poses,
            Setup::EyeToHand => c.hand_poses.inverted(),
        },
        eye_poses: c.eye_poses,
        setup: Setup::EyeInHand,
    }
}

/// The class of a reading: readings of one class tie (they share equations up to swapping X
/// and C); the two classes do not.
fn class(c: &Conventions) -> bool {
    let c = equivalent_eye_in_hand(c);
    (c.hand_poses == HandConvention::GripperFromBase)
        != (c.eye_poses == EyeConvention::TargetFromCamera)
}

/// The solution of one eye-in-hand reading.
#[derive(Debug, Clone, Copy)]
struct Solved {
    rotation_residual_deg: f64,
    translation_residual: f64,
    x: Isometry3<f64>,
    constant: Isometry3<f64>,
}

/// The mean of rigid transforms: translations averaged, rotations by
/// [`crate::solve::mean_rotation`].
fn mean_transform(transforms: &[Isometry3<f64>]) -> Option<Isometry3<f64>> {
    let n = transforms.len() as f64;
    let translation = transforms
        .iter()
        .map(|t| t.translation.vector)
        .sum::<Vector3<f64>>()
        / n;
    let rotation = crate::solve::mean_rotation(transforms.iter().map(|t| t.rotation))?;
    Some(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}

/// The median and the 90th percentile of the angles between the directions and the z axis,
/// degrees.
fn off_axis_deg(directions: impl Iterator<Item = Vector3<f64>>) -> (f64, f64) {
    let mut angles: Vec<f64> = directions
        .filter_map(|v| v.try_normalize(1e-12))
        .map(|u| u.z.clamp(-1.0, 1.0).acos().to_degrees())
        .collect();
    if angles.is_empty() {
        return (90.0, 90.0);
    }
    angles.sort_by(f64::total_cmp);
    let at = |q: f64| {
        angles
            .get(((angles.len() - 1) as f64 * q).round() as usize)
            .copied()
            .unwrap_or(90.0)
    };
    (at(0.5), at(0.9))
}

/// Detects the reading of the paired raw frames (poses as stored in the files, paired with no
/// conversion): in [`Mode::Auto`] the best reading allowed by `declared`, in [`Mode::Given`]
/// the declared one with defaults, with warnings when the data disagree. Lengths in messages
/// are in `unit`.
pub fn detect(raw: &Frames, declared: &Declared, mode: Mode, unit: &str) -> Option<Detection> {
    let pairs = motion_pairs(raw);
    if pairs.len() < 3 {
        return None;
    }
    let frame_stride = raw.len().div_ceil(MAX_FRAMES).max(1);
    let internal = |c: &Conventions, hand_scale: f64| -> Frames {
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
        Frames::new(hand, eye)
    };
    let motions_of = |frames: &Frames| -> Vec<MotionPair> {
        pairs
            .iter()
            .filter_map(|&(i, j)| MotionPair::between(frames, i, j))
            .collect()
    };
    // Pitches do not depend on the reading: the unit ratio first, to score in one unit.
    let ratio = unit_ratio(&motions_of(&internal(&Conventions::default(), 1.0)));
    let hand_scale = ratio
        .filter(|r| *r > 0.0 && !(0.5..2.0).contains(r))
        .map_or(1.0, |r| 1.0 / r);
    let solved: Vec<(Conventions, Option<Solved>)> = DIRECTIONS
        .iter()
        .map(|&(hand_poses, eye_poses)| {
            let c = Conventions {
                hand_poses,
                eye_poses,
                setup: Setup::EyeInHand,
            };
            let frames = internal(&c, hand_scale);
            let motions = motions_of(&frames);
            let solution = solve(Solver::Daniilidis, &motions).ok().and_then(|x| {
                let length = median(
                    motions
                        .iter()
                        .map(|m| m.gripper_j_from_gripper_i.translation.vector.norm())
                        .collect(),
                )?
                .max(f64::MIN_POSITIVE);
                let residuals: Vec<_> = motions
                    .iter()
                    .map(|m| crate::solve::refine::residuals(m, &x))
                    .collect();
                let constants: Vec<Isometry3<f64>> = (0..frames.len())
                    .step_by(frame_stride)
                    .filter_map(|k| {
                        Some(
                            frames.base_from_gripper.get(k)?
                                * x
                                * frames.camera_from_target.get(k)?,
                        )
                    })
                    .collect();
                Some(Solved {
                    rotation_residual_deg: median(
                        residuals
                            .iter()
                            .map(|(r, _)| r.norm().to_degrees())
                            .collect(),
                    )?,
                    translation_residual: median(
                        residuals.iter().map(|(_, t)| t.norm() / length).collect(),
                    )?,
                    x,
                    constant: mean_transform(&constants)?,
                })
            });
            (c, solution)
        })
        .collect();
    // How far off the camera's axis each eye direction puts the pattern.
    let off_axis_of = |eye: EyeConvention| {
        let c = Conventions {
            eye_poses: eye,
            ..Conventions::default()
        };
        off_axis_deg(
            raw.camera_from_target
                .iter()
                .step_by(frame_stride)
                .map(|p| c.eye_to_internal(*p).translation.vector),
        )
    };
    let as_read = off_axis_of(EyeConvention::CameraFromTarget);
    let inverted = off_axis_of(EyeConvention::TargetFromCamera);
    // The same for the hand stream, as if it were the camera's: given as --eye, the robot's or
    // tracker's poses put no point steadily before a z axis, while the camera's do.
    let hand_off_axis = |invert: bool| {
        off_axis_deg(raw.base_from_gripper.iter().step_by(frame_stride).map(|p| {
            if invert {
                p.inverse().translation.vector
            } else {
                p.translation.vector
            }
        }))
    };
    let (hand_as_read, hand_inverted) = (hand_off_axis(false), hand_off_axis(true));
    let off_axis = |e: EyeConvention| match e {
        EyeConvention::CameraFromTarget => as_read.0,
        EyeConvention::TargetFromCamera => inverted.0,
    };
    let class_residual = |fits: bool| {
        solved
            .iter()
            .filter(|(c, _)| class(c) == fits)
            .filter_map(|(_, s)| s.map(|s| s.rotation_residual_deg))
            .fold(f64::INFINITY, f64::min)
    };
    let (residual_true, residual_false) = (class_residual(true), class_residual(false));
    if !residual_true.is_finite() && !residual_false.is_finite() {
        return None;
    }
    let fitting = residual_true <= residual_false;
    let (best, worst) = if fitting {
        (residual_true, residual_false)
    } else {
        (residual_false, residual_true)
    };
    let separation = if best > 0.0 {
        (worst / best).min(1e6)
    } else if worst > 0.0 {
        1e6
    } else {
        1.0
    };
    let clear = separation >= CLEAR_SEPARATION;
    let mut candidates: Vec<Candidate> = Vec::with_capacity(8);
    for setup in [Setup::EyeInHand, Setup::EyeToHand] {
        for &(hand_poses, eye_poses) in &DIRECTIONS {
            let conventions = Conventions {
                hand_poses,
                eye_poses,
                setup,
            };
            let equivalent = equivalent_eye_in_hand(&conventions);
            let Some(s) = solved
                .iter()
                .find(|(c, _)| *c == equivalent)
                .and_then(|(_, s)| *s)
            else {
                continue;
            };
            let (x_length, c_length) = (
                s.x.translation.vector.norm(),
                s.constant.translation.vector.norm(),
            );
            let (mounted_length, fixed_length) = match setup {
                Setup::EyeInHand => (x_length, c_length),
                Setup::EyeToHand => (c_length, x_length),
            };
            candidates.push(Candidate {
                conventions,
                rotation_residual_deg: s.rotation_residual_deg,
                translation_residual: s.translation_residual,
                x: s.x,
                constant: s.constant,
                mounted_length,
                fixed_length,
                eye_off_axis_deg: off_axis(eye_poses),
                fits: class(&conventions) == fitting,
            });
        }
    }
    // The priors' votes: +1 for, -1 against, 0 abstaining.
    let size_vote = |c: &Candidate| {
        let ratio = c.fixed_length / c.mounted_length.max(f64::MIN_POSITIVE);
        if ratio >= SIZE_UNDECIDED {
            1
        } else if ratio <= 1.0 / SIZE_UNDECIDED {
            -1
        } else {
            0
        }
    };
    let in_view = |(median, p90): (f64, f64), other: (f64, f64)| {
        median <= FOV_NARROW_DEG
            && p90 <= FOV_EDGE_DEG
            && other.0 > FOV_NARROW_DEG
            && other.0 >= 2.0 * median
    };
    let fov_says = if in_view(as_read, inverted) {
        Some((EyeConvention::CameraFromTarget, as_read.0, inverted.0))
    } else if in_view(inverted, as_read) {
        Some((EyeConvention::TargetFromCamera, inverted.0, as_read.0))
    } else {
        None
    };
    let fov_vote = |c: &Candidate| match fov_says {
        Some((e, ..)) if e == c.conventions.eye_poses => 1,
        Some(_) => -1,
        None => 0,
    };
    let default_setup = declared.setup.unwrap_or_default();
    let given = declared.with_defaults();
    let key = |c: &Candidate| {
        (
            c.fits,
            size_vote(c),
            fov_vote(c),
            c.conventions.setup == default_setup,
            c.conventions == given,
        )
    };
    candidates.sort_by(|a, b| {
        key(b)
            .cmp(&key(a))
            .then(a.rotation_residual_deg.total_cmp(&b.rotation_residual_deg))
    });
    let allowed = candidates
        .iter()
        .find(|c| declared.allows(&c.conventions))
        .copied();
    // Without a clear class the residual cannot say which way the poses point, and the priors
    // only break ties within a class: the given reading stands, doubted.
    let chosen = match mode {
        Mode::Auto if clear => allowed.map_or(given, |c| c.conventions),
        _ => given,
    };
    // The chosen one first.
    if let Some(k) = candidates.iter().position(|c| c.conventions == chosen) {
        let c = candidates.remove(k);
        candidates.insert(0, c);
    }
    let chosen_candidate = candidates.first().copied()?;
    let tied = candidates
        .iter()
        .find(|c| {
            c.fits == chosen_candidate.fits
                && c.conventions.setup == chosen.setup
                && equivalent_eye_in_hand(&c.conventions) != equivalent_eye_in_hand(&chosen)
        })
        .copied();
    let best_overall = candidates.iter().find(|c| c.fits).copied();
    let mut reasons = Vec::new();
    let mut doubts = Vec::new();
    let mut warnings = Vec::new();
    let contradicted = clear && !chosen_candidate.fits;
    // Why this class.
    if clear {
        reasons.push(format!(
            "the poses read this way fit X with a median rotation residual of {:.3}°, the other \
             way round {:.3}° ({separation:.1}×)",
            best, worst
        ));
    } else {
        doubts.push(format!(
            "the readings of the pose directions fit too alike to tell apart (median rotation \
             residuals {best:.3}° and {worst:.3}°, {separation:.2}× apart where \
             {CLEAR_SEPARATION:.0}× would tell): the recording does not tell which way the \
             poses point, usually because its rotations are too small or about too few axes"
        ));
    }
    // Why this one of the tie.
    if let Some(t) = tied {
        let chosen_size = size_vote(&chosen_candidate);
        if chosen_size > 0 && size_vote(&t) < 0 {
            reasons.push(format!(
                "what sits on the gripper is {:.4} {unit} from it, the fixed part {:.4} {unit} \
                 from the base; read the other way round, what sits on the gripper would be \
                 {:.4} {unit} from it and further than the fixed part from the base",
                chosen_candidate.mounted_length, chosen_candidate.fixed_length, t.mounted_length
            ));
        } else if chosen_size <= 0 && mode == Mode::Auto {
            // The size prior compares, within a reading, what rides on the gripper with the
            // fixed part: said with those two lengths, not the two readings' X.
            let weighed = if chosen_size == 0 {
                format!("too alike (under {SIZE_UNDECIDED}×) to tell by size from")
            } else {
                "which speaks against this reading, though not for".to_string()
            };
            doubts.push(format!(
                "read this way, what sits on the gripper is {:.4} {unit} from it and the fixed \
                 part {:.4} {unit} from the base, {weighed} the tied reading, whose X is {:.4} \
                 {unit}: declare --hand-poses and --eye-poses if you know them",
                chosen_candidate.mounted_length,
                chosen_candidate.fixed_length,
                t.x_length()
            ));
        }
    }
    // A declaration the data contradict: the declared eye direction puts the pattern off the
    // camera's axis, or the declared poses fit only the mounting nobody declared.
    let declared_poses = declared.hand_poses.is_some() || declared.eye_poses.is_some();
    if let Some((e, near, far)) = fov_says
        && chosen.eye_poses != e
    {
        // Said as what it is: the user's declaration, or the default the data could not
        // overrule, and in either case the flag that reads them the other way.
        let (how, which) = match declared.eye_poses {
            Some(_) => ("declared", "the declared eye poses"),
            None => ("the default", "they"),
        };
        doubts.push(format!(
            "read as {} ({how}), the eye poses put the pattern {far:.0}° from the camera's \
             optical axis (median), read as {} {near:.0}°: {which} look inverted; pass \
             --eye-poses {} if so",
            chosen.eye_poses.name(),
            e.name(),
            e.name()
        ));
    }
    if declared_poses && declared.setup.is_none() && chosen.setup != default_setup {
        doubts.push(format!(
            "with the declared pose directions the data fit only as {}, not as {} (the \
             default): pass --setup {} if that is the mounting, otherwise a declared direction \
             is wrong",
            chosen.setup.name(),
            default_setup.name(),
            chosen.setup.name()
        ));
    }
    match (fov_says, declared.setup) {
        (Some((e, _, _)), _) if chosen.eye_poses != e => {}
        (Some((e, near, far)), _) => reasons.push(format!(
            "read as {}, the eye poses keep the pattern {near:.0}° from the camera's optical \
             axis (median), inside its field of view; read the other way, {far:.0}°",
            e.name()
        )),
        (None, None) if mode == Mode::Auto && chosen.setup == Setup::EyeInHand => reasons.push(
            "the camera is taken to be on the gripper (eye-in-hand, the default): with the \
                 eye poses inverted the same data would also fit a camera fixed in the world \
                 (pass --setup eye-to-hand if it is)"
                .into(),
        ),
        _ => {}
    }
    // Swapped files: the hand poses keep a point near their z axis under one reading, as a
    // camera keeps its pattern, and the eye poses do so at best twice as loosely.
    let nearer = |a: (f64, f64), b: (f64, f64)| if a.0 <= b.0 { a } else { b };
    let hand_best = nearer(hand_as_read, hand_inverted);
    let eye_best = nearer(as_read, inverted);
    if hand_best.0 <= FOV_NARROW_DEG
        && hand_best.1 <= FOV_EDGE_DEG
        && eye_best.0 >= 2.0 * hand_best.0.max(1.0)
    {
        doubts.push(format!(
            "the hand poses look like a camera's view of its pattern (a point {:.0}° from their \
             z axis, median) and the eye poses less so ({:.0}°): are --hand and --eye swapped? \
             Swapped files give X inverted, and every other check passes",
            hand_best.0, eye_best.0
        ));
    }
    if declared_poses || declared.setup.is_some() {
        reasons.push(format!(
            "declared: {}",
            [
                declared
                    .hand_poses
                    .map(|h| format!("hand poses {}", h.name())),
                declared
                    .eye_poses
                    .map(|e| format!("eye poses {}", e.name())),
                declared.setup.map(|s| s.name().to_string()),
            ]
            .into_iter()
            .flatten()
            .collect::<Vec<_>>()
            .join(", ")
        ));
    }
    // Warnings: a chosen reading that does not fit, or a tie resolved against the given one.
    if contradicted {
        if let Some(b) = best_overall {
            warnings.push(format!(
                "the poses as {} do not fit (median rotation residual {:.3}° against {:.3}°): X \
                 is wrong; read them as {} ({}), giving {}",
                match mode {
                    Mode::Given => "given",
                    Mode::Auto => "declared",
                },
                chosen_candidate.rotation_residual_deg,
                b.rotation_residual_deg,
                describe(&b.conventions),
                flags(&b.conventions, &given),
                meaning(&b, unit)
            ));
        }
    } else if mode == Mode::Given
        && let Some(b) = best_overall.filter(|b| b.conventions != chosen && size_vote(b) > 0)
        && size_vote(&chosen_candidate) < 0
    {
        warnings.push(format!(
            "the poses as given fit, but so does the reading {} ({}), and only that one gives a \
             plausible X: {}; as given: {}",
            describe(&b.conventions),
            flags(&b.conventions, &given),
            meaning(&b, unit),
            meaning(&chosen_candidate, unit)
        ));
    } else if mode == Mode::Auto && chosen != given {
        warnings.push(format!(
            "reading the poses as {} ({}): {}",
            describe(&chosen),
            flags(&chosen, &given),
            meaning(&chosen_candidate, unit)
        ));
    }
    if mode == Mode::Auto
        && let Some(t) = tied.filter(|t| t.fits)
    {
        reasons.push(format!(
            "the tied reading {} ({}) fits as well but gives {}",
            describe(&t.conventions),
            flags(&t.conventions, &given),
            meaning(&t, unit)
        ));
    }
    let flags_for_units = ratio.and_then(unit_flags);
    if let (Some(r), Some(f)) = (ratio, &flags_for_units) {
        warnings.push(unit_warning(r, f));
    } else if let Some(r) = ratio.filter(|r| !(0.5..2.0).contains(r)) {
        warnings.push(format!(
            "hand translations are {r:.3} times the eye translations along the rotation axes, \
             where they should be equal: check the units (--hand-scale, --eye-scale)"
        ));
        doubts.push(format!(
            "the hand and eye translations disagree by a factor of {r:.3}, which is no change of \
             unit: check the units and the pairing"
        ));
    }
    Some(Detection {
        mode,
        candidates,
        chosen,
        given,
        tied: tied.map(|t| t.conventions),
        separation,
        clear,
        reasons,
        doubts,
        contradicted,
        unit_ratio: ratio,
        unit_flags: flags_for_units,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_classes_pair_the_readings_that_share_equations() {
        use EyeConvention::*;
        use HandConvention::*;
        let c = |h, e, s| Conventions {
            hand_poses: h,
            eye_poses: e,
            setup: s,
        };
        let eih = Setup::EyeInHand;
        let eth = Setup::EyeToHand;
        assert_eq!(
            class(&c(BaseFromGripper, CameraFromTarget, eih)),
            class(&c(GripperFromBase, TargetFromCamera, eih))
        );
        assert_ne!(
            class(&c(BaseFromGripper, CameraFromTarget, eih)),
            class(&c(GripperFromBase, CameraFromTarget, eih))
        );
        assert_eq!(
            class(&c(GripperFromBase, CameraFromTarget, eih)),
            class(&c(BaseFromGripper, CameraFromTarget, eth))
        );
        assert_eq!(
            equivalent_eye_in_hand(&c(BaseFromGripper, TargetFromCamera, eth)),
            c(GripperFromBase, TargetFromCamera, eih)
        );
    }

    #[test]
    fn unit_powers_are_whole_and_within_ten_percent() {
        assert_eq!(unit_power(1e-3), Some(-3));
        assert_eq!(unit_power(1000.0 * 1.2), Some(3));
        assert_eq!(unit_power(0.5), None);
        assert_eq!(unit_power(1.05), None);
        assert_eq!(unit_power(3.0e-2), None);
        assert_eq!(
            unit_flags(1e-3).as_deref(),
            Some("--hand-units m --eye-units mm")
        );
        assert_eq!(
            unit_flags(1e-1).as_deref(),
            Some("--hand-units cm --eye-units mm")
        );
        assert_eq!(
            unit_flags(1e-2).as_deref(),
            Some("--hand-units m --eye-units cm")
        );
    }
}
