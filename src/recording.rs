//! A recording made ready for calibration: the hand and eye streams as read, brought into one
//! length unit, onto one clock and into the pipeline's conventions, and paired into frames.
//! The one way in for the command line, the app and sessions, so that the three read a
//! recording alike.
//!
//! Order matters: the unit ratio first (screw pitches need no conventions and no X), then the
//! time offset (the calibration residual, tried in both classes of readings since the wrong
//! class fits at no offset), then the reading of the pose directions and the mounting at that
//! offset ([`crate::detect`]), then the pairing in the chosen reading.

use serde::Serialize;

use crate::config::{Config, TimeOffset};
use crate::detect::{self, Declared, Detection, Mode};
use crate::error::{Error, Result};
use crate::input::Reading;
use crate::pose::{Conventions, EyeConvention, Frames, HandConvention, Pairing, PoseStream, Setup};
use crate::timing::{self, TimeAlignment};

/// How to interpret the streams beyond reading them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Interpretation {
    /// What the user declared about the conventions.
    pub declared: Declared,
    /// Detect what is not declared, or take the declarations (and defaults) as they are.
    pub mode: Mode,
    /// The length unit both streams are in when the user said so ("mm" after `--hand-units`
    /// and `--eye-units`); a unit mismatch is then only warned about, never fixed.
    pub declared_unit: Option<&'static str>,
    /// Whether a mismatch of the two streams' units by a power of ten may be fixed by scaling
    /// one of them (off when the user gave units or scales).
    pub fix_units: bool,
    /// Keep every k-th paired frame (1: all).
    pub every: usize,
}

/// Where a length unit came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UnitSource {
    /// Given by the user (`--hand-units`/`--eye-units`, which convert to millimetres).
    Given,
    /// Guessed from the camera-to-pattern distance: a camera sees a pattern from 1 cm to 5 m.
    Detected,
    /// Neither: lengths are "units" of the input.
    Unknown,
}

/// The length unit of the calibration's lengths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Units {
    /// "mm", "m", or `None` when unknown.
    pub length: Option<&'static str>,
    /// Where it came from.
    pub source: UnitSource,
    /// Median camera-to-pattern distance in that unit, the figure a detected unit rests on.
    pub camera_distance: f64,
}

impl Units {
    /// The unit's name for a length in a message: "mm", "m", or "units" when unknown.
    pub fn name(&self) -> &'static str {
        self.length.unwrap_or("units")
    }

    /// The unit with its source, for summaries: "m (detected from a camera-to-pattern
    /// distance of 0.93)".
    pub fn describe(&self) -> String {
        match (self.length, self.source) {
            (Some(unit), UnitSource::Given) => format!("{unit} (given)"),
            (Some(unit), _) => format!(
                "{unit} (detected: the camera sees the pattern from {:.3} {unit})",
                self.camera_distance
            ),
            (None, _) => format!(
                "the input's unit (not detected: the camera-to-pattern distance is {:.3})",
                self.camera_distance
            ),
        }
    }

    /// The unit of frames from their camera-to-pattern distance, unless one was declared.
    pub fn of(frames: &Frames, declared: Option<&'static str>) -> Units {
        let mut distances: Vec<f64> = frames
            .camera_from_target
            .iter()
            .map(|p| p.translation.vector.norm())
            .filter(|d| d.is_finite())
            .collect();
        let camera_distance = if distances.is_empty() {
            f64::NAN
        } else {
            let middle = distances.len() / 2;
            *distances.select_nth_unstable_by(middle, f64::total_cmp).1
        };
        if let Some(unit) = declared {
            return Units {
                length: Some(unit),
                source: UnitSource::Given,
                camera_distance,
            };
        }
        // An endoscope sees its pattern from a centimetre, a room camera from metres: 0.01 to
        // 5 is metres, 10 to 5,000 millimetres, and between them the tool does not guess.
        let length = if (0.01..=5.0).contains(&camera_distance) {
            Some("m")
        } else if (10.0..=5000.0).contains(&camera_distance) {
            Some("mm")
        } else {
            None
        };
        Units {
            length,
            source: if length.is_some() {
                UnitSource::Detected
            } else {
                UnitSource::Unknown
            },
            camera_distance,
        }
    }
}

/// A recording ready for calibration.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The hand stream as read, scaled by `hand_scale`.
    pub hand: PoseStream,
    /// The eye stream as read, scaled by `eye_scale`.
    pub eye: PoseStream,
    /// Factor the unit check applied to the hand translations (1: none).
    pub hand_scale: f64,
    /// Factor the unit check applied to the eye translations (1: none).
    pub eye_scale: f64,
    /// The paired frames in the pipeline's conventions, and how they were paired.
    pub pairing: Pairing,
    /// What `--time-offset auto` found.
    pub alignment: Option<TimeAlignment>,
    /// What detection found and chose.
    pub detection: Option<Detection>,
    /// The conventions the frames are in.
    pub conventions: Conventions,
    /// The length unit.
    pub units: Units,
    /// Everything the user should know about reading and pairing, in order.
    pub warnings: Vec<String>,
}

impl Recording {
    /// How the streams were read when they were asked to be read as `given`: with the unit
    /// fix folded into the scales, so that reading them so again (a session) needs no fix.
    pub fn reading(&self, given: &Reading) -> Reading {
        Reading {
            hand_scale: given.hand_scale * self.hand_scale,
            eye_scale: given.eye_scale * self.eye_scale,
            ..*given
        }
    }
}

/// One reading of each class of [`crate::detect`]: the time offset depends only on the class.
fn class_representatives(how: &Interpretation) -> Vec<Conventions> {
    match how.mode {
        Mode::Given => vec![how.declared.with_defaults()],
        Mode::Auto => [
            HandConvention::BaseFromGripper,
            HandConvention::GripperFromBase,
        ]
        .into_iter()
        .map(|hand_poses| Conventions {
            hand_poses,
            eye_poses: EyeConvention::CameraFromTarget,
            setup: Setup::EyeInHand,
        })
        .collect(),
    }
}

/// Detection of the raw streams at an offset (the poses paired as they are).
fn detect_at(
    hand: &PoseStream,
    eye: &PoseStream,
    config: &Config,
    how: &Interpretation,
    offset: Option<f64>,
    unit: &str,
) -> Option<Detection> {
    detect::check_streams(hand, eye, config, &how.declared, how.mode, offset, unit)
}

/// Frames whose rotations are compared by [`check_rotations`] at most (evenly spaced).
const ROTATION_CHECK_FRAMES: usize = 500;

/// Refuses paired streams whose rotations cannot belong to one rigid motion: the rotation
/// angle of every motion is the same for hand and eye (A X = X B), whatever the conventions,
/// so a hand that hardly rotates while the eye does (or the reverse) is a wrong file, a wrong
/// column, or Euler angles in the wrong unit, and no X fits it.
fn check_rotations(frames: &Frames, hand: &PoseStream, eye: &PoseStream) -> Result<()> {
    let n = frames.len();
    let step = n.div_ceil(ROTATION_CHECK_FRAMES).max(1);
    let median_angle = |poses: &[nalgebra::Isometry3<f64>]| {
        let Some(first) = poses.first() else {
            return 0.0;
        };
        let angles = poses
            .iter()
            .step_by(step)
            .map(|p| first.rotation.angle_to(&p.rotation).to_degrees())
            .collect();
        crate::stats::median(angles).unwrap_or(0.0)
    };
    let h = median_angle(&frames.base_from_gripper);
    let e = median_angle(&frames.camera_from_target);
    let (large, small) = (h.max(e), h.min(e));
    if large > MOVING_DEG && small < DISAGREEING_FRACTION * large {
        let (still, moving, still_deg, moving_deg) = if h < e {
            ("hand", "eye", h, e)
        } else {
            ("eye", "hand", e, h)
        };
        return Err(Error::RotationsDisagree(format!(
            "the {still} poses ({}) turn by {still_deg:.3}° from the first frame (median) while \
             the {moving} poses ({}) turn by {moving_deg:.1}°: the rotation of one motion is \
             the same for hand and eye, so one file's rotations are not what they seem (a \
             wrong file or column, positions without rotations, Euler angles in the wrong unit \
             (--angles), or streams misaligned in time: check --time-offset)",
            if h < e {
                hand.path.display()
            } else {
                eye.path.display()
            },
            if h < e {
                eye.path.display()
            } else {
                hand.path.display()
            },
        )));
    }
    Ok(())
}

/// How [`prepare_unasked`] settled a time offset the user left open.
#[derive(Debug)]
pub enum Unasked {
    /// Stamped alike (one clock, or no timestamps): paired as they are.
    OneClock,
    /// Stamped at different times: the offset was estimated.
    Estimated,
    /// Stamped at different times, but the estimate was refused, for this reason: paired as
    /// recorded.
    Refused(Error),
}

/// [`prepare`] with the time offset left open (`config.time_offset` is not read): streams
/// stamped at different times ([`PoseStream::two_clocks`]) are aligned as with
/// [`TimeOffset::Auto`], since pairing a tracker's and a camera's poses as recorded puts every
/// frame's two a latency apart (7 mm and 1.4° off on the bundled tracker sample). An estimate
/// refused leaves them paired as recorded; when that fails too, its error is returned, as
/// before the estimate was made unasked. With the recording, the offset it was made with.
pub fn prepare_unasked(
    hand: PoseStream,
    eye: PoseStream,
    config: &Config,
    how: &Interpretation,
) -> Result<(Recording, TimeOffset, Unasked)> {
    let with = |time_offset| Config {
        time_offset,
        ..config.clone()
    };
    if !hand.two_clocks(&eye) {
        let recording = prepare(hand, eye, &with(TimeOffset::None), how)?;
        return Ok((recording, TimeOffset::None, Unasked::OneClock));
    }
    match prepare(hand.clone(), eye.clone(), &with(TimeOffset::Auto), how) {
        Ok(recording) => Ok((recording, TimeOffset::Auto, Unasked::Estimated)),
        Err(refused) => {
            let recording = prepare(hand, eye, &with(TimeOffset::None), how)?;
            Ok((recording, TimeOffset::None, Unasked::Refused(refused)))
        }
    }
}

/// The median rotation from the first frame above which a stream counts as rotating.
const MOVING_DEG: f64 = 5.0;
/// A stream that turns by less than this fraction of the other's cannot be its partner.
const DISAGREEING_FRACTION: f64 = 0.25;

/// Units, clock, conventions and pairing of two streams as read. `config` gives the time
/// offset and the largest gap to interpolate across; its conventions are ignored (they come
/// from `how`), and the caller takes [`Recording::conventions`] into its config.
pub fn prepare(
    hand: PoseStream,
    eye: PoseStream,
    config: &Config,
    how: &Interpretation,
) -> Result<Recording> {
    let mut warnings = Vec::new();
    let (mut hand, mut eye) = (hand, eye);
    let (mut hand_scale, mut eye_scale) = (1.0, 1.0);
    // The unit ratio needs no conventions and survives a small misalignment of the clocks.
    let given_offset = match config.time_offset {
        TimeOffset::Seconds(s) => Some(s),
        _ => None,
    };
    // The camera-to-pattern distance does not depend on which way the eye poses point.
    let unit_of = |eye: &PoseStream| {
        Units::of(
            &Frames::new(Vec::new(), eye.poses.iter().map(|p| p.pose).collect()),
            how.declared_unit,
        )
        .name()
    };
    let mut unit = unit_of(&eye);
    // The check of the streams as read, when they are checked for their units; kept for the
    // conventions below if nothing it saw changes (about 1 ms of a 270-frame `calibrate`).
    let mut as_read = (how.fix_units && how.declared_unit.is_none())
        .then(|| detect_at(&hand, &eye, config, how, given_offset, unit));
    let power = (as_read.as_ref().and_then(Option::as_ref))
        .and_then(|d| d.unit_ratio)
        .and_then(detect::unit_power);
    if let Some(power) = power {
        as_read = None;
        // Both into the smaller unit: the numbers of the stream in the larger unit grow.
        let factor = 10f64.powi(power.abs());
        let flags = detect::unit_flags_for(power);
        // Numbers 100 times apart are metres against centimetres, the one such pair in use.
        // Centimetres would then be read as millimetres (a camera sees its pattern from 10 to
        // 5,000 of either), and a ROS export would be ten times too short: both streams go on
        // to millimetres, which the camera-to-pattern distance tells.
        let onwards = if power.abs() == 2 { 10.0 } else { 1.0 };
        let (scale_smaller, scale_larger) = (factor * onwards, onwards);
        let (smaller, larger, scales) = if power < 0 {
            ("hand", "eye", (scale_smaller, scale_larger))
        } else {
            ("eye", "hand", (scale_larger, scale_smaller))
        };
        (hand_scale, eye_scale) = scales;
        if hand_scale != 1.0 {
            hand = hand.scaled(hand_scale);
        }
        if eye_scale != 1.0 {
            eye = eye.scaled(eye_scale);
            // The conventions' words below give lengths in the unit of the scaled streams.
            unit = unit_of(&eye);
        }
        let (done, why) = if onwards == 1.0 {
            (
                format!("they were multiplied by {factor}"),
                "the units differ".to_string(),
            )
        } else {
            (
                "read as metres against centimetres, both were converted to millimetres".into(),
                format!(
                    "the {smaller} translations multiplied by {scale_smaller}, the {larger} ones \
                     by {scale_larger}"
                ),
            )
        };
        warnings.push(format!(
            "the {smaller} translations are {factor} times smaller than the {larger} ones along \
             the same rotation axes, where they must be equal: {done} ({why}; {flags} says so, \
             or give --hand-scale/--eye-scale)"
        ));
    }
    // Streams in different time units have no offset to find: said as what it is.
    if config.time_offset == TimeOffset::Auto && hand.has_times() && eye.has_times() {
        crate::pose::check_time_units(&hand, &eye)?;
    }
    let alignment = match config.time_offset {
        TimeOffset::Auto => Some(timing::estimate_offset(
            &hand,
            &eye,
            &class_representatives(how),
            timing::MAX_OFFSET_S,
        )?),
        _ => None,
    };
    let offset = alignment.map(|a| a.offset_s).or(given_offset);
    let mut detection = match as_read.filter(|_| offset == given_offset) {
        Some(detection) => detection,
        None => detect_at(&hand, &eye, config, how, offset, unit),
    };
    // The flags fix the numbers as they are in the files; after given units or scales the
    // streams were already scaled, and the same advice would go round in a circle.
    if !how.fix_units
        && let Some(d) = detection.as_mut()
    {
        d.after_given_units();
    }
    let conventions = detection
        .as_ref()
        .map_or(how.declared.with_defaults(), |d| d.chosen);
    let paired = Config {
        conventions,
        time_offset: offset.map_or(TimeOffset::None, TimeOffset::Seconds),
        ..config.clone()
    };
    let (mut pairing, _) = timing::pair(&hand, &eye, &paired)?;
    check_rotations(&pairing.frames, &hand, &eye)?;
    warnings.extend(pairing.warnings.iter().cloned());
    if let Some(d) = &detection {
        warnings.extend(d.warnings.iter().cloned());
    }
    let every = how.every.max(1);
    if every > 1 {
        let before = pairing.frames.len();
        pairing.frames = pairing.frames.every(every);
        if pairing.frames.len() < 3 {
            return Err(Error::InvalidParameter(format!(
                "--every {every} keeps {} of the {before} paired frames, and a calibration needs \
                 at least 3: use a K of at most {}",
                pairing.frames.len(),
                (before.saturating_sub(1) / 2).max(1)
            )));
        }
        warnings.push(format!(
            "--every {every}: kept {} of {before} frames",
            pairing.frames.len()
        ));
    }
    let units = Units::of(&pairing.frames, how.declared_unit);
    Ok(Recording {
        hand,
        eye,
        hand_scale,
        eye_scale,
        pairing,
        alignment,
        detection,
        conventions,
        units,
        warnings,
    })
}
