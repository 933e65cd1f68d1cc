//! Pairing of a hand stream with an eye stream: by index when they are in step, otherwise by
//! interpolating the hand pose at each eye timestamp.

use nalgebra::{Isometry3, Translation3};

use super::{Conventions, PoseStream, StampedPose};
use crate::error::{Error, Result};

/// Timestamps closer than this are taken as equal when deciding whether to pair by index.
const SAME_TIME_TOLERANCE_S: f64 = 1e-6;

/// Hand and eye poses in step, frame by frame, in the pipeline's conventions.
#[derive(Debug, Clone, Default)]
pub struct Frames {
    /// `base_from_gripper` of each frame (for eye-to-hand: `gripper_from_base`, see
    /// [`Conventions::hand_to_internal`]).
    pub base_from_gripper: Vec<Isometry3<f64>>,
    /// `camera_from_target` of each frame.
    pub camera_from_target: Vec<Isometry3<f64>>,
    /// Eye timestamp of each frame, when the files had timestamps.
    pub times: Option<Vec<f64>>,
}

impl Frames {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.base_from_gripper.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.base_from_gripper.is_empty()
    }

    /// Builds frames from poses already in the pipeline's conventions.
    pub fn new(
        base_from_gripper: Vec<Isometry3<f64>>,
        camera_from_target: Vec<Isometry3<f64>>,
    ) -> Self {
        Frames {
            base_from_gripper,
            camera_from_target,
            times: None,
        }
    }
}

impl Frames {
    /// Every `k`-th frame, starting with the first: thins a long recording whose N(N-1)/2
    /// relative motions would not fit in memory. `k` of 0 or 1 keeps all.
    pub fn every(&self, k: usize) -> Frames {
        let k = k.max(1);
        Frames {
            base_from_gripper: self.base_from_gripper.iter().step_by(k).copied().collect(),
            camera_from_target: self.camera_from_target.iter().step_by(k).copied().collect(),
            times: self
                .times
                .as_ref()
                .map(|t| t.iter().step_by(k).copied().collect()),
        }
    }
}

/// How the two streams were paired.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PairingMethod {
    /// Pose k of the hand file with pose k of the eye file.
    ByIndex,
    /// Each eye pose with the hand pose interpolated at its timestamp.
    Interpolated,
}

/// The paired frames and what it took to pair them.
#[derive(Debug, Clone)]
pub struct Pairing {
    /// The frames.
    pub frames: Frames,
    /// How they were paired.
    pub method: PairingMethod,
    /// Eye poses that found a hand pose.
    pub paired: usize,
    /// Eye poses dropped (outside the hand time range or too far from a hand sample).
    pub dropped: usize,
    /// Seconds added to the eye timestamps before pairing, when any were.
    pub time_offset_s: Option<f64>,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// Pairs a hand stream with an eye stream and applies the conventions.
///
/// `max_gap_s` drops eye poses further than that from the nearest hand sample when
/// interpolating.
pub fn pair_streams(
    hand: &PoseStream,
    eye: &PoseStream,
    conventions: &Conventions,
    max_gap_s: Option<f64>,
) -> Result<Pairing> {
    let mut warnings: Vec<String> = hand.warnings.iter().chain(&eye.warnings).cloned().collect();
    let same_length = hand.poses.len() == eye.poses.len();
    let (hand_timed, eye_timed) = (hand.has_times(), eye.has_times());
    let in_step = same_length
        && (!hand_timed
            || !eye_timed
            || hand.poses.iter().zip(&eye.poses).all(|(h, e)| {
                matches!((h.time, e.time), (Some(a), Some(b)) if (a - b).abs() <= SAME_TIME_TOLERANCE_S)
            }));
    let (pairs, method): (Vec<(Isometry3<f64>, &StampedPose)>, _) = if in_step {
        (
            hand.poses.iter().map(|h| h.pose).zip(&eye.poses).collect(),
            PairingMethod::ByIndex,
        )
    } else {
        match (hand_timed, eye_timed) {
            (true, true) => (
                interpolate(hand, eye, max_gap_s)?,
                PairingMethod::Interpolated,
            ),
            (false, false) => {
                return Err(Error::LengthMismatch {
                    hand: hand.path.clone(),
                    hand_count: hand.poses.len(),
                    eye: eye.path.clone(),
                    eye_count: eye.poses.len(),
                });
            }
            (true, false) => {
                return Err(Error::MixedTimestamps {
                    with_times: hand.path.clone(),
                    without_times: eye.path.clone(),
                });
            }
            (false, true) => {
                return Err(Error::MixedTimestamps {
                    with_times: eye.path.clone(),
                    without_times: hand.path.clone(),
                });
            }
        }
    };
    let paired = pairs.len();
    let dropped = eye.poses.len() - paired;
    if dropped > 0 {
        warnings.push(format!(
            "{dropped} of {} eye poses had no hand pose close enough in time and were dropped",
            eye.poses.len()
        ));
    }
    if paired < 3 {
        return Err(Error::TooFewPoses {
            path: eye.path.clone(),
            count: paired,
        });
    }
    let times = (method == PairingMethod::Interpolated || eye_timed)
        .then(|| pairs.iter().filter_map(|(_, e)| e.time).collect::<Vec<_>>())
        .filter(|t| t.len() == paired);
    let frames = Frames {
        base_from_gripper: pairs
            .iter()
            .map(|(h, _)| conventions.hand_to_internal(*h))
            .collect(),
        camera_from_target: pairs
            .iter()
            .map(|(_, e)| conventions.eye_to_internal(e.pose))
            .collect(),
        times,
    };
    Ok(Pairing {
        frames,
        method,
        paired,
        dropped,
        time_offset_s: None,
        warnings,
    })
}

/// For each eye pose, the hand pose interpolated at its time (linear translation, slerp).
fn interpolate<'e>(
    hand: &PoseStream,
    eye: &'e PoseStream,
    max_gap_s: Option<f64>,
) -> Result<Vec<(Isometry3<f64>, &'e StampedPose)>> {
    let hand_times: Vec<f64> = hand.poses.iter().filter_map(|p| p.time).collect();
    let (Some(&hand_start), Some(&hand_end)) = (hand_times.first(), hand_times.last()) else {
        return Ok(Vec::new());
    };
    let mut pairs = Vec::with_capacity(eye.poses.len());
    for eye_pose in &eye.poses {
        let Some(t) = eye_pose.time else { continue };
        if t < hand_start || t > hand_end {
            continue;
        }
        // Index of the first hand sample at or after t; t lies within the range so it exists.
        let after = hand_times.partition_point(|&h| h < t);
        let before = after.saturating_sub(1);
        let (Some(h0), Some(h1)) = (hand.poses.get(before), hand.poses.get(after)) else {
            continue;
        };
        let (t0, t1) = (h0.time.unwrap_or(t), h1.time.unwrap_or(t));
        let gap = (t - t0).min(t1 - t);
        if max_gap_s.is_some_and(|max| gap > max) {
            continue;
        }
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        let translation = h0
            .pose
            .translation
            .vector
            .lerp(&h1.pose.translation.vector, s);
        let rotation = h0
            .pose
            .rotation
            .try_slerp(&h1.pose.rotation, s, 1e-12)
            .unwrap_or(h0.pose.rotation);
        pairs.push((
            Isometry3::from_parts(Translation3::from(translation), rotation),
            eye_pose,
        ));
    }
    if pairs.is_empty() {
        let eye_times: Vec<f64> = eye.poses.iter().filter_map(|p| p.time).collect();
        return Err(Error::NoOverlap {
            hand: hand.path.clone(),
            hand_start,
            hand_end,
            eye: eye.path.clone(),
            eye_start: eye_times.first().copied().unwrap_or(f64::NAN),
            eye_end: eye_times.last().copied().unwrap_or(f64::NAN),
            gap_note: max_gap_s
                .map(|g| format!(" closer than --max-gap {g} s to a hand sample"))
                .unwrap_or_default(),
        });
    }
    Ok(pairs)
}
