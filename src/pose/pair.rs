//! Pairing of a hand stream with an eye stream: by index when they are in step, otherwise by
//! interpolating the hand pose at each eye timestamp.

use nalgebra::{Isometry3, Translation3};

use super::text::stamped_alike;
use super::{Conventions, PoseStream, StampedPose};
use crate::error::{Error, Result};

/// Without `--max-gap`, an eye pose further than this many median hand sample intervals from
/// a hand sample is dropped rather than paired with a hand pose interpolated across a gap.
pub const DEFAULT_GAP_INTERVALS: f64 = 5.0;

/// Eye poses paired per hand sample at most: beyond it the hand poses are mostly made up by
/// interpolation (3 hand poses against 2,000 eye poses).
pub const MAX_EYE_POSES_PER_HAND_SAMPLE: usize = 20;

/// Refuses a pairing in which far more eye poses were paired than hand samples lie among them.
fn check_density(
    hand: &PoseStream,
    eye: &PoseStream,
    pairs: &[(Isometry3<f64>, &StampedPose)],
) -> Result<()> {
    let times = || pairs.iter().filter_map(|(_, e)| e.time);
    let (Some(first), Some(last)) = (times().reduce(f64::min), times().reduce(f64::max)) else {
        return Ok(());
    };
    let inside = hand
        .poses
        .iter()
        .filter_map(|p| p.time)
        .filter(|&t| t >= first && t <= last)
        .count();
    // The samples on either side that bound the span count too.
    if pairs.len() > MAX_EYE_POSES_PER_HAND_SAMPLE * (inside + 2) {
        return Err(Error::SparseHand {
            hand: hand.path.clone(),
            eye: eye.path.clone(),
            hand_samples: inside,
            eye_poses: pairs.len(),
        });
    }
    Ok(())
}

/// The median interval between consecutive timestamps.
fn median_interval(stream: &PoseStream) -> Option<f64> {
    let times: Vec<f64> = stream.poses.iter().filter_map(|p| p.time).collect();
    let gaps = times
        .windows(2)
        .filter_map(|w| match w {
            [a, b] => Some(b - a),
            _ => None,
        })
        .collect();
    crate::stats::median(gaps)
}

/// Refuses streams whose time spans differ by a factor of about 1000, 10⁶ or 10⁹: one file's
/// timestamps are in other units (ms against s), and pairing them would pair the eye poses
/// with the first instants of the hand stream.
pub(crate) fn check_time_units(hand: &PoseStream, eye: &PoseStream) -> Result<()> {
    let span = |s: &PoseStream| {
        let times: Vec<f64> = s.poses.iter().filter_map(|p| p.time).collect();
        match (times.first(), times.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    };
    let (h, e) = (span(hand), span(eye));
    if !(h > 0.0 && e > 0.0) {
        return Ok(());
    }
    let ratio = (h / e).max(e / h);
    for (factor, words) in [(1e3, "1000"), (1e6, "a million"), (1e9, "a billion")] {
        if (ratio / factor - 1.0).abs() < 0.2 {
            let (longer, shorter) = if h > e { (hand, eye) } else { (eye, hand) };
            return Err(Error::TimeUnits {
                longer: longer.path.clone(),
                shorter: shorter.path.clone(),
                longer_span: h.max(e),
                shorter_span: h.min(e),
                factor: words.into(),
            });
        }
    }
    Ok(())
}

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
    /// Poses of the same index in their names (OpenCV `T1_k`/`T2_k`, ViSP `pose_fPe_k`/
    /// `pose_cPo_k`), where the two files do not hold the same indices.
    ByKey,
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

/// Whether each pose of one stream is the inverse of the other's at the same place and time,
/// to the digits a text file keeps (a millionth of a radian, a millionth of the translation).
fn inverse_of_each_other(hand: &PoseStream, eye: &PoseStream) -> bool {
    hand.poses.len() == eye.poses.len()
        && hand.poses.len() >= 2
        && hand.poses.iter().zip(&eye.poses).all(|(h, e)| {
            let both = h.pose * e.pose;
            let scale = h.pose.translation.vector.norm().max(1.0);
            stamped_alike(h.time, e.time)
                && both.rotation.angle() < 1e-6
                && both.translation.vector.norm() < 1e-6 * scale
        })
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
    // One file given twice (not a file of both streams): X would be the identity's neighbour
    // and every check "good".
    if !hand.format.holds_both() && hand.poses == eye.poses {
        return Err(Error::SameStreams {
            hand: hand.path.clone(),
            eye: eye.path.clone(),
        });
    }
    // Or a file and its inverse (the same tracker body both ways, as ETH publishes it): every
    // motion is the same on both sides, and X the identity with a zero residual.
    if !hand.format.holds_both() && inverse_of_each_other(hand, eye) {
        return Err(Error::InvertedStreams {
            hand: hand.path.clone(),
            eye: eye.path.clone(),
        });
    }
    let same_length = hand.poses.len() == eye.poses.len();
    let (hand_timed, eye_timed) = (hand.has_times(), eye.has_times());
    let in_step = same_length
        && (!hand_timed
            || !eye_timed
            // Both stamped here: every pair of times is compared.
            || hand
                .poses
                .iter()
                .zip(&eye.poses)
                .all(|(h, e)| stamped_alike(h.time, e.time)));
    let keyed = |s: &PoseStream| !s.poses.is_empty() && s.poses.iter().all(|p| p.key.is_some());
    let by_key = !hand_timed && !eye_timed && keyed(hand) && keyed(eye);
    let same_keys = by_key
        && hand
            .poses
            .iter()
            .map(|p| p.key)
            .eq(eye.poses.iter().map(|p| p.key));
    let (pairs, method): (Vec<(Isometry3<f64>, &StampedPose)>, _) = if by_key && !same_keys {
        let (pairs, unmatched) = pair_by_key(hand, eye);
        warnings.push(unmatched);
        (pairs, PairingMethod::ByKey)
    } else if in_step {
        (
            hand.poses.iter().map(|h| h.pose).zip(&eye.poses).collect(),
            PairingMethod::ByIndex,
        )
    } else {
        match (hand_timed, eye_timed) {
            (true, true) => {
                check_time_units(hand, eye)?;
                // Given --max-gap bounds the distance to the nearest hand sample; by default no
                // hand pose is interpolated between samples further apart than a few of the
                // stream's intervals.
                let default_gap = median_interval(hand).map(|m| DEFAULT_GAP_INTERVALS * m);
                let max_interval = if max_gap_s.is_none() {
                    default_gap
                } else {
                    None
                };
                let pairs = interpolate(hand, eye, max_gap_s, max_interval)?;
                check_density(hand, eye, &pairs)?;
                if max_gap_s.is_none()
                    && pairs.len() < eye.poses.len()
                    && let Some(gap) = default_gap
                {
                    warnings.push(format!(
                        "eye poses between hand samples more than {gap:.3} s \
                         ({DEFAULT_GAP_INTERVALS} hand sample intervals) apart are not paired \
                         with a hand pose interpolated across the gap (--max-gap SECONDS to \
                         change it)"
                    ));
                }
                (pairs, PairingMethod::Interpolated)
            }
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
    if dropped > 0 && method != PairingMethod::ByKey {
        warnings.push(format!(
            "{dropped} of {} eye poses had no hand pose close enough in time and were dropped",
            eye.poses.len()
        ));
    }
    if paired < 3 {
        return Err(Error::TooFewPaired {
            hand: hand.path.clone(),
            eye: eye.path.clone(),
            paired,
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

/// Hand and eye poses of equal index, and a warning naming the indices of either side that
/// found no partner (dropped).
fn pair_by_key<'e>(
    hand: &PoseStream,
    eye: &'e PoseStream,
) -> (Vec<(Isometry3<f64>, &'e StampedPose)>, String) {
    let hand_by_key: std::collections::BTreeMap<u64, Isometry3<f64>> = hand
        .poses
        .iter()
        .filter_map(|p| Some((p.key?, p.pose)))
        .collect();
    let eye_keys: std::collections::BTreeSet<u64> =
        eye.poses.iter().filter_map(|p| p.key).collect();
    let pairs: Vec<_> = eye
        .poses
        .iter()
        .filter_map(|e| Some((*hand_by_key.get(&e.key?)?, e)))
        .collect();
    let list = |keys: Vec<u64>| {
        let shown: Vec<String> = keys.iter().take(10).map(u64::to_string).collect();
        let more = keys.len().saturating_sub(10);
        match more {
            0 => shown.join(", "),
            _ => format!("{} and {more} more", shown.join(", ")),
        }
    };
    let hand_only: Vec<u64> = hand_by_key
        .keys()
        .filter(|k| !eye_keys.contains(k))
        .copied()
        .collect();
    let eye_only: Vec<u64> = eye_keys
        .iter()
        .filter(|k| !hand_by_key.contains_key(k))
        .copied()
        .collect();
    let mut parts = Vec::new();
    if !hand_only.is_empty() {
        parts.push(format!(
            "hand pose index {} in {} has no eye pose",
            list(hand_only),
            hand.path.display()
        ));
    }
    if !eye_only.is_empty() {
        parts.push(format!(
            "eye pose index {} in {} has no hand pose",
            list(eye_only),
            eye.path.display()
        ));
    }
    let warning = format!(
        "paired {} frames by the index in the pose names; {}: dropped (check that no pose file \
         is missing)",
        pairs.len(),
        parts.join(", and ")
    );
    (pairs, warning)
}

/// The pose a fraction `s` of the way from `a` to `b`: translation linear, rotation by slerp
/// (`a`'s rotation where the two are opposite and slerp has no single answer).
pub fn interpolate_pose(a: &Isometry3<f64>, b: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    let translation = a.translation.vector.lerp(&b.translation.vector, s);
    let rotation = a
        .rotation
        .try_slerp(&b.rotation, s, 1e-12)
        .unwrap_or(a.rotation);
    Isometry3::from_parts(Translation3::from(translation), rotation)
}

/// For each eye pose, the hand pose interpolated at its time (linear translation, slerp).
fn interpolate<'e>(
    hand: &PoseStream,
    eye: &'e PoseStream,
    max_gap_s: Option<f64>,
    max_interval_s: Option<f64>,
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
        // An eye pose at a hand sample's time needs no interpolation, whatever the interval.
        let across = t0 != t && t1 != t && max_interval_s.is_some_and(|max| t1 - t0 > max);
        if max_gap_s.is_some_and(|max| gap > max) || across {
            continue;
        }
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        pairs.push((interpolate_pose(&h0.pose, &h1.pose, s), eye_pose));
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
