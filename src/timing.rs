//! Time alignment of unsynchronised hand and eye streams (`--time-offset auto`).
//!
//! Both streams see the same rotation, so their angular speeds agree at every instant whatever
//! X is and whatever the pose conventions are (the angle of a relative rotation survives
//! inversion and conjugation). The offset is found in two steps:
//!
//! 1. the peak of the normalised cross-correlation of the two angular speeds, resampled onto a
//!    common grid, coarse (5 ms steps over the search range) then fine (0.25 ms) with a
//!    parabola through the peak;
//! 2. the calibration residual: pair the streams at that offset, solve X (Daniilidis) from
//!    motions across the recording, and search (golden section) for the offset that minimises
//!    the mean rotation residual of `A X = X B`; twice, the second time with X solved at the
//!    first refined offset. Unlike the speeds, the residual compares whole rotations, so it
//!    sees misalignment in every direction, and it uses the poses rather than derivatives.
//!
//! The offset is the number of seconds to add to eye timestamps to put them on the hand clock.

use nalgebra::{Isometry3, Translation3};
use serde::Serialize;

use crate::config::{Config, TimeOffset};
use crate::error::{Error, Result};
use crate::motion::MotionPair;
use crate::pose::{Conventions, Pairing, PoseStream, pair_streams};
use crate::solve::{Solver, solve};

/// What alignment found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeAlignment {
    /// Seconds to add to eye timestamps to bring them onto the hand clock.
    pub offset_s: f64,
    /// The offset at the cross-correlation peak, before refinement.
    pub correlation_offset_s: f64,
    /// The normalised cross-correlation at the peak (1 would be a perfect match).
    pub correlation: f64,
    /// Mean rotation residual of `A X = X B` at the offset, degrees.
    pub residual_deg: f64,
    /// The same with no offset (and the same X), for comparison.
    pub residual_at_zero_deg: f64,
}

/// Search range of `--time-offset auto`, seconds either way.
pub const MAX_OFFSET_S: f64 = 1.0;

/// Pairs the streams after bringing the eye timestamps onto the hand clock as `config` says;
/// with `auto`, also what the estimate found.
pub fn pair(
    hand: &PoseStream,
    eye: &PoseStream,
    config: &Config,
) -> Result<(Pairing, Option<TimeAlignment>)> {
    let (offset, alignment) = match config.time_offset {
        TimeOffset::None => (None, None),
        TimeOffset::Seconds(s) => (Some(s), None),
        TimeOffset::Auto => {
            let found = estimate_offset(hand, eye, &config.conventions, MAX_OFFSET_S)?;
            (Some(found.offset_s), Some(found))
        }
    };
    let mut pairing = match offset {
        Some(s) => pair_streams(hand, &shift(eye, s), &config.conventions, config.max_gap_s)?,
        None => pair_streams(hand, eye, &config.conventions, config.max_gap_s)?,
    };
    pairing.time_offset_s = offset;
    Ok((pairing, alignment))
}

/// The eye stream with `offset_s` added to every timestamp.
pub fn shift(eye: &PoseStream, offset_s: f64) -> PoseStream {
    let mut shifted = eye.clone();
    for pose in &mut shifted.poses {
        pose.time = pose.time.map(|t| t + offset_s);
    }
    shifted
}

/// Angular speed samples (time, rad/s) at the midpoints of consecutive poses; pairs further
/// apart than five typical periods (the pattern was not seen) are left out.
fn angular_speed(poses: &[(f64, Isometry3<f64>)]) -> Vec<(f64, f64)> {
    let mut periods: Vec<f64> = poses.windows(2).map(|w| w[1].0 - w[0].0).collect();
    periods.sort_by(|a, b| a.total_cmp(b));
    let typical = periods.get(periods.len() / 2).copied().unwrap_or(0.0);
    poses
        .windows(2)
        .filter_map(|w| {
            let dt = w[1].0 - w[0].0;
            (dt > 0.0 && dt <= 5.0 * typical).then(|| {
                let angle = w[0].1.rotation.angle_to(&w[1].1.rotation);
                (0.5 * (w[0].0 + w[1].0), angle / dt)
            })
        })
        .collect()
}

/// Linear interpolation of samples at t, `None` outside them or across a left-out gap.
fn sample_at(samples: &[(f64, f64)], t: f64, max_step: f64) -> Option<f64> {
    let after = samples.partition_point(|s| s.0 < t);
    let (t1, v1) = *samples.get(after)?;
    if after == 0 {
        return (t1 == t).then_some(v1);
    }
    let (t0, v0) = *samples.get(after - 1)?;
    if t1 - t0 > max_step {
        return None;
    }
    let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    Some(v0 + s * (v1 - v0))
}

fn timed(stream: &PoseStream) -> Vec<(f64, Isometry3<f64>)> {
    stream
        .poses
        .iter()
        .filter_map(|p| Some((p.time?, p.pose)))
        .collect()
}

/// Normalised cross-correlation of the eye speed with the hand speed shifted by `lag`.
fn correlation(
    eye: &[(f64, f64)],
    hand: &[(f64, f64)],
    grid: &[f64],
    lag: f64,
    max_step: f64,
) -> Option<f64> {
    let pairs: Vec<(f64, f64)> = grid
        .iter()
        .filter_map(|&t| {
            Some((
                sample_at(eye, t, max_step)?,
                sample_at(hand, t + lag, max_step)?,
            ))
        })
        .collect();
    if pairs.len() < 10 {
        return None;
    }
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
    (aa > 0.0 && bb > 0.0).then(|| ab / (aa * bb).sqrt())
}

/// The hand pose interpolated at t (lerp, slerp).
fn hand_at(hand: &[(f64, Isometry3<f64>)], t: f64) -> Option<Isometry3<f64>> {
    let after = hand.partition_point(|h| h.0 < t);
    let (t1, p1) = *hand.get(after)?;
    let (t0, p0) = if after == 0 {
        (t1, p1)
    } else {
        *hand.get(after - 1)?
    };
    let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    let translation = p0.translation.vector.lerp(&p1.translation.vector, s);
    let rotation = p0
        .rotation
        .try_slerp(&p1.rotation, s, 1e-12)
        .unwrap_or(p0.rotation);
    Some(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}

/// Motions between eye poses at least this far apart in time enter the residual: long
/// enough for rotations that determine X, short enough to keep their number linear.
const MOTION_SPAN_S: [f64; 3] = [0.5, 1.0, 2.0];

/// Eye pose index pairs (i, j) for the residual: each pose with the poses 0.5, 1 and 2 s later.
fn motion_pairs(eye: &[(f64, Isometry3<f64>)]) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    for (i, (ti, _)) in eye.iter().enumerate() {
        for span in MOTION_SPAN_S {
            let j = eye.partition_point(|(t, _)| *t < ti + span);
            if j < eye.len() {
                pairs.push((i, j));
            }
        }
    }
    pairs
}

/// The motions (i, j) with the hand interpolated at the eye times plus `offset`, in the
/// pipeline's conventions; pairs without a hand pose are skipped.
fn motions_at(
    hand: &[(f64, Isometry3<f64>)],
    eye: &[(f64, Isometry3<f64>)],
    pairs: &[(usize, usize)],
    offset: f64,
    conventions: &Conventions,
) -> Vec<MotionPair> {
    let frame = |k: usize| -> Option<(Isometry3<f64>, Isometry3<f64>)> {
        let (t, e) = eye.get(k)?;
        let h = hand_at(hand, t + offset)?;
        Some((
            conventions.hand_to_internal(h),
            conventions.eye_to_internal(*e),
        ))
    };
    pairs
        .iter()
        .filter_map(|&(i, j)| {
            let ((hi, ei), (hj, ej)) = (frame(i)?, frame(j)?);
            Some(MotionPair {
                frames: (i as u32, j as u32),
                gripper_j_from_gripper_i: hj.inv_mul(&hi),
                camera_j_from_camera_i: ej * ei.inverse(),
            })
        })
        .collect()
}

/// Mean rotation residual (radians) of X over the motions.
fn rotation_residual(motions: &[MotionPair], x: &Isometry3<f64>) -> f64 {
    if motions.is_empty() {
        return f64::INFINITY;
    }
    motions
        .iter()
        .map(|m| crate::solve::refine::residuals(m, x).0.norm())
        .sum::<f64>()
        / motions.len() as f64
}

/// The minimum of `f` on [a, b] by golden-section search, to 10 µs.
fn golden_section(mut a: f64, mut b: f64, f: impl Fn(f64) -> f64) -> f64 {
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - golden * (b - a), a + golden * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > 1e-5 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - golden * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + golden * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// Estimates the offset between the streams (in the given conventions), searching
/// ±`max_offset_s`.
pub fn estimate_offset(
    hand: &PoseStream,
    eye: &PoseStream,
    conventions: &Conventions,
    max_offset_s: f64,
) -> Result<TimeAlignment> {
    let (hand_poses, eye_poses) = (timed(hand), timed(eye));
    let fail = |why: &str| {
        Error::TimeOffset(format!(
            "the time offset between {} and {} could not be estimated: {why}; give it with \
             --time-offset SECONDS",
            hand.path.display(),
            eye.path.display()
        ))
    };
    if hand_poses.len() < 10 || eye_poses.len() < 10 {
        return Err(fail("both streams need timestamps and at least 10 poses"));
    }
    let (hand_speed, eye_speed) = (angular_speed(&hand_poses), angular_speed(&eye_poses));
    let period = |s: &[(f64, f64)]| {
        let mut d: Vec<f64> = s.windows(2).map(|w| w[1].0 - w[0].0).collect();
        d.sort_by(|a, b| a.total_cmp(b));
        d.get(d.len() / 2).copied().unwrap_or(0.0)
    };
    let max_step = 5.0 * period(&eye_speed).max(period(&hand_speed));
    let (Some(&(start, _)), Some(&(end, _))) = (eye_speed.first(), eye_speed.last()) else {
        return Err(fail("the eye stream has no usable consecutive poses"));
    };
    // The eye speed's own sampling, doubled: finer adds nothing the interpolation does not.
    let step = (0.5 * period(&eye_speed)).max(1e-4);
    let grid: Vec<f64> = (0..)
        .map(|k| start + k as f64 * step)
        .take_while(|&t| t <= end)
        .collect();
    let scan = |from: f64, to: f64, by: f64| -> Option<(f64, f64)> {
        let steps = ((to - from) / by).round() as i64;
        (0..=steps)
            .filter_map(|k| {
                let lag = from + k as f64 * by;
                Some((
                    lag,
                    correlation(&eye_speed, &hand_speed, &grid, lag, max_step)?,
                ))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
    };
    let coarse = 5e-3;
    let Some((lag, _)) = scan(-max_offset_s, max_offset_s, coarse) else {
        return Err(fail(
            "the streams do not overlap in time within the search range",
        ));
    };
    let fine = 2.5e-4;
    let Some((peak, best)) = scan(lag - coarse, lag + coarse, fine) else {
        return Err(fail("the correlation has no peak"));
    };
    let at = |lag: f64| correlation(&eye_speed, &hand_speed, &grid, lag, max_step).unwrap_or(best);
    let (left, right) = (at(peak - fine), at(peak + fine));
    let curvature = left - 2.0 * best + right;
    let vertex = if curvature < 0.0 {
        peak + 0.5 * fine * (left - right) / curvature
    } else {
        peak
    };
    if best < 0.3 {
        return Err(fail(&format!(
            "the angular speeds of the two streams hardly correlate (best {best:.2}): they may \
             not record the same motion"
        )));
    }
    // The calibration residual, twice: X from the correlation's offset, then from the first
    // refined one.
    let pairs = motion_pairs(&eye_poses);
    let motions = |offset: f64| motions_at(&hand_poses, &eye_poses, &pairs, offset, conventions);
    let mut offset = vertex;
    let mut x = Isometry3::identity();
    for range in [0.05, 0.01] {
        x = solve(Solver::Daniilidis, &motions(offset)).map_err(|e| {
            fail(&format!(
                "X could not be solved at the estimated offset: {e}"
            ))
        })?;
        offset = golden_section(offset - range, offset + range, |o| {
            rotation_residual(&motions(o), &x)
        });
    }
    Ok(TimeAlignment {
        offset_s: offset,
        correlation_offset_s: vertex,
        correlation: best,
        residual_deg: rotation_residual(&motions(offset), &x).to_degrees(),
        residual_at_zero_deg: rotation_residual(&motions(0.0), &x).to_degrees(),
    })
}
