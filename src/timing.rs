//! Time alignment of unsynchronised hand and eye streams (`--time-offset auto`).
//!
//! The offset is the number of seconds to add to eye timestamps to put them on the hand clock.
//! It is found by the calibration residual: pair each eye pose E with the hand pose H
//! interpolated at its time plus the offset; with the poses right, `H X E = C` (C the pattern's
//! pose in the base frame) for every frame, so the RMS rotation of `C⁻¹ H X E` over the frames,
//! with X and C solved again at every offset, is the best any X can do there. The residual
//! compares whole poses rather than derivatives, so camera jitter that drowns the angular speeds
//! in noise hardly moves it, and each frame's error is its own, so the frames are independent
//! evidence. It is scanned over the whole search window (10 ms steps), then refined by
//! golden-section search.
//!
//! The cross-correlation of the two streams' angular speeds (both smoothed over the same
//! window, since jitter differentiates into noise) is computed too and reported beside it: it
//! needs no conventions and shows whether the streams record the same motion, but it is not
//! trusted for the offset. The estimate is refused only when the residual has no clear
//! minimum; how sharp the minimum is (its curvature, and the offsets whose residual is within
//! two standard errors of it) is part of the result.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use crate::config::{Config, TimeOffset};
use crate::error::{Error, Result};
use crate::pose::{Conventions, Pairing, PoseStream, pair_streams};

/// What alignment found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeAlignment {
    /// Seconds to add to eye timestamps to bring them onto the hand clock: the residual's
    /// minimum.
    pub offset_s: f64,
    /// The offsets whose residual is within two standard errors of the minimum, seconds.
    pub interval_s: [f64; 2],
    /// Curvature of the RMS residual at the minimum, degrees per second squared (a parabola
    /// through the residuals within 20 ms of it): larger is sharper.
    pub curvature_deg_per_s2: f64,
    /// RMS rotation residual of `H X E = C` over the frames at the offset, degrees.
    pub residual_deg: f64,
    /// The same with no offset, for comparison.
    pub residual_at_zero_deg: f64,
    /// The standard error of the RMS residual, degrees.
    pub residual_error_deg: f64,
    /// The offset at the peak of the angular speeds' cross-correlation, when they overlap.
    pub correlation_offset_s: Option<f64>,
    /// The normalised cross-correlation at that peak (1 would be a perfect match).
    pub correlation: f64,
    /// The reading of the poses the residual was computed in.
    pub conventions: Conventions,
}

/// Search range of `--time-offset auto`, seconds either way.
pub const MAX_OFFSET_S: f64 = 1.0;
/// Step of the residual's scan over the window.
const SCAN_STEP_S: f64 = 0.01;
/// Motions in the scan, at most; the refinement uses all of them.
const SCAN_MOTIONS: usize = 1500;
/// The minimum is clear when the residual rises this many standard errors above it somewhere
/// in the window.
const CLEAR_RISE: f64 = 4.0;

/// Pairs the streams after bringing the eye timestamps onto the hand clock as `config` says;
/// with `auto`, also what the estimate found (in `config`'s conventions).
pub fn pair(
    hand: &PoseStream,
    eye: &PoseStream,
    config: &Config,
) -> Result<(Pairing, Option<TimeAlignment>)> {
    let (offset, alignment) = match config.time_offset {
        TimeOffset::None => (None, None),
        TimeOffset::Seconds(s) => (Some(s), None),
        TimeOffset::Auto => {
            let found = estimate_offset(hand, eye, &[config.conventions], MAX_OFFSET_S)?;
            (Some(found.offset_s), Some(found))
        }
    };
    let mut pairing = match offset {
        Some(s) => pair_streams(hand, &shift(eye, s), &config.conventions, config.max_gap_s)?,
        None => pair_streams(hand, eye, &config.conventions, config.max_gap_s)?,
    };
    pairing.time_offset_s = offset;
    // Paired by index or by name, a given offset shifts nothing: not reported as added. (An
    // estimate needs timestamps, and one of zero leaves stamps in step paired by index.)
    if let TimeOffset::Seconds(s) = config.time_offset
        && s != 0.0
        && pairing.method != crate::pose::PairingMethod::Interpolated
    {
        pairing.warnings.push(format!(
            "the time offset of {s} s shifts nothing: the poses are paired {}, not by time \
             (both files need timestamps to pair by time)",
            match pairing.method {
                crate::pose::PairingMethod::ByKey => "by the index in their names",
                _ => "by index",
            }
        ));
        pairing.time_offset_s = None;
    }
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

/// A stream's timed poses and the longest step interpolated across.
struct Timed {
    poses: Vec<(f64, Isometry3<f64>)>,
    max_step: f64,
}

fn timed(stream: &PoseStream) -> Vec<(f64, Isometry3<f64>)> {
    stream
        .poses
        .iter()
        .filter_map(|p| Some((p.time?, p.pose)))
        .collect()
}

/// The median spacing of the timestamps.
fn period(poses: &[(f64, Isometry3<f64>)]) -> f64 {
    let mut d: Vec<f64> = poses.windows(2).map(|w| w[1].0 - w[0].0).collect();
    if d.is_empty() {
        return 0.0;
    }
    let middle = d.len() / 2;
    *d.select_nth_unstable_by(middle, f64::total_cmp).1
}

/// The pose interpolated at t (lerp, slerp) from the samples around it, `after` being the first
/// sample at or after t; `None` outside the samples or across a gap longer than `max_step`.
fn interpolate(
    poses: &[(f64, Isometry3<f64>)],
    after: usize,
    t: f64,
    max_step: f64,
) -> Option<Isometry3<f64>> {
    let (t1, p1) = *poses.get(after)?;
    if after == 0 {
        return (t1 == t).then_some(p1);
    }
    let (t0, p0) = *poses.get(after - 1)?;
    if t1 - t0 > max_step {
        return None;
    }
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

/// Interpolated poses at times that mostly increase: the bracketing sample is walked to from
/// the last one instead of searched for, which the offset scan's millions of lookups need.
struct Walk<'a> {
    poses: &'a [(f64, Isometry3<f64>)],
    after: usize,
}

impl Walk<'_> {
    /// The hand stream's times are sorted (the readers sort them and refuse non-finite ones).
    fn at(&mut self, t: f64, max_step: f64) -> Option<Isometry3<f64>> {
        // As the search: no sample is at or after a NaN time.
        if t.is_nan() {
            return None;
        }
        // Times that went back (which sorted grids never do) are searched for.
        if self
            .after
            .checked_sub(1)
            .and_then(|k| self.poses.get(k))
            .is_some_and(|h| h.0 >= t)
        {
            self.after = self.poses.partition_point(|h| h.0 < t);
        }
        while self.poses.get(self.after).is_some_and(|h| h.0 < t) {
            self.after += 1;
        }
        interpolate(self.poses, self.after, t, max_step)
    }
}

/// Angular speed (rad/s) on `grid`, each from the poses `window` apart around the grid time:
/// a derivative over a long baseline, so that pose jitter averages out.
fn smoothed_speed(
    poses: &[(f64, Isometry3<f64>)],
    grid: &[f64],
    window: f64,
    max_step: f64,
) -> Vec<Option<f64>> {
    let (mut early, mut late) = (Walk { poses, after: 0 }, Walk { poses, after: 0 });
    grid.iter()
        .map(|&t| {
            let a = early.at(t - 0.5 * window, max_step)?;
            let b = late.at(t + 0.5 * window, max_step)?;
            Some(a.rotation.angle_to(&b.rotation) / window)
        })
        .collect()
}

/// Entries of a [`SpeedTable`] at most: 64 MB, a recording of hours at the finest spacing.
const MAX_SPEED_TABLE: f64 = 4e6;

/// A smoothed angular speed ([`smoothed_speed`]) on a uniform grid, read between its points by
/// linear interpolation.
struct SpeedTable {
    start: f64,
    spacing: f64,
    values: Vec<Option<f64>>,
}

impl SpeedTable {
    /// The speed of `poses` over `span` (from, to), at `spacing` or coarser where the span
    /// would need more than [`MAX_SPEED_TABLE`] entries; `None` for an empty or non-finite span.
    fn new(
        poses: &[(f64, Isometry3<f64>)],
        (from, to): (f64, f64),
        spacing: f64,
        window: f64,
        max_step: f64,
    ) -> Option<SpeedTable> {
        let length = to - from;
        if !(length.is_finite() && length > 0.0 && spacing.is_finite() && spacing > 0.0) {
            return None;
        }
        let spacing = spacing.max(length / MAX_SPEED_TABLE);
        // At most MAX_SPEED_TABLE + 2 entries: the one past `to` too.
        let count = (length / spacing).ceil() as usize + 2;
        let times: Vec<f64> = (0..count).map(|k| from + k as f64 * spacing).collect();
        Some(SpeedTable {
            start: from,
            spacing,
            values: smoothed_speed(poses, &times, window, max_step),
        })
    }

    /// The speed at t, `None` outside the table or next to a point without one.
    fn at(&self, t: f64) -> Option<f64> {
        let u = (t - self.start) / self.spacing;
        if !(u >= 0.0 && u < self.values.len() as f64) {
            return None;
        }
        let below = u.floor();
        // Finite and within the table's length, checked above.
        let k = below as usize;
        let (a, b) = ((*self.values.get(k)?)?, (*self.values.get(k + 1)?)?);
        Some(a + (b - a) * (u - below))
    }
}

/// Normalised cross-correlation of two series, over the samples present in both.
fn correlation(a: &[Option<f64>], b: &[Option<f64>]) -> Option<f64> {
    let pairs: Vec<(f64, f64)> = a
        .iter()
        .zip(b)
        .filter_map(|(x, y)| Some(((*x)?, (*y)?)))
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

/// The peak of the smoothed angular speeds' cross-correlation over ±`max_offset_s` (5 ms, then
/// 0.5 ms steps): where the eye speed, shifted by the offset, best matches the hand speed.
fn correlation_peak(
    hand: &[(f64, Isometry3<f64>)],
    eye: &[(f64, Isometry3<f64>)],
    max_offset_s: f64,
) -> Option<(f64, f64)> {
    let (hand_period, eye_period) = (period(hand), period(eye));
    let window = (4.0 * hand_period.max(eye_period)).max(0.1);
    let max_step = 5.0 * hand_period.max(eye_period);
    let (start, end) = (eye.first()?.0, eye.last()?.0);
    let step = (0.5 * eye_period).max(1e-3);
    let count = ((end - start) / step).floor();
    if !(10.0..=2e6).contains(&count) {
        return None;
    }
    let grid: Vec<f64> = (0..count as usize)
        .map(|k| start + k as f64 * step)
        .collect();
    let eye_speed = smoothed_speed(eye, &grid, window, max_step);
    // Every lag reads the hand's speed at the grid times shifted: tabulated once over all the
    // times the lags reach, finer than the hand's samples (the speed bends only where the
    // window's ends cross a sample), and read by linear interpolation. Slerping afresh for
    // each of the 422 lags took 136 ms of the 240 ms of the estimate at 1,500 frames, this
    // 25 ms; on five real-like recordings the peak stayed on its 0.5 ms step in four and moved
    // by one step in the fifth (at 1/4 of the hand's period it moved on the first one tried).
    let hand_speed = SpeedTable::new(
        hand,
        // The coarse scan's last lag can pass the range by half a step, the fine scan by one more.
        (start - max_offset_s - 0.01, end + max_offset_s + 0.01),
        (step.min(hand_period) / 16.0).max(1e-5),
        window,
        max_step,
    )?;
    let at = |lag: f64| {
        let shifted: Vec<Option<f64>> = grid.iter().map(|t| hand_speed.at(t + lag)).collect();
        correlation(&eye_speed, &shifted)
    };
    let scan = |from: f64, to: f64, by: f64| -> Option<(f64, f64)> {
        let steps = ((to - from) / by).round() as i64;
        // The lags on every core, the peak picked in order (the last of equal ones, as before).
        let lags: Vec<(f64, f64)> = (0..=steps)
            .into_par_iter()
            .filter_map(|k| {
                let lag = from + k as f64 * by;
                Some((lag, at(lag)?))
            })
            .collect();
        lags.into_iter().max_by(|a, b| a.1.total_cmp(&b.1))
    };
    let (coarse, _) = scan(-max_offset_s, max_offset_s, 5e-3)?;
    scan(coarse - 5e-3, coarse + 5e-3, 5e-4)
}

/// Motions between eye poses this far apart in time enter the residual: a few per pose, so
/// their number stays linear, and long enough for rotations well above the camera's jitter
/// (on a slow sweep half a second rotates by a few degrees only).
const MOTION_SPAN_S: [f64; 5] = [0.5, 1.0, 2.0, 5.0, 10.0];

/// Eye pose index pairs (i, j) for the residual: each pose with the poses 0.5, 1, 2, 5 and 10 s
/// later.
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

/// What the residual needs of the eye stream, the same at every offset and so computed once
/// per reading: each eye pose's rotation in the pipeline's conventions, and per motion pair
/// (i, j) the eye motion's rotation logarithm (Park-Martin's β) and its axis for the check of
/// the rotation axes. Recomputed at each of the scan's hundreds of offsets, they were a quarter
/// of the estimate's instructions.
struct EyeSide {
    camera_from_target: Vec<UnitQuaternion<f64>>,
    pairs: Vec<(usize, usize)>,
    /// camera_j_from_camera_i's logarithm and axis, per pair.
    camera_logs: Vec<Vector3<f64>>,
    axes_in_camera: Vec<Option<Vector3<f64>>>,
}

impl EyeSide {
    fn new(
        eye: &[(f64, Isometry3<f64>)],
        pairs: &[(usize, usize)],
        conventions: &Conventions,
    ) -> EyeSide {
        let camera_from_target: Vec<Isometry3<f64>> = eye
            .iter()
            .map(|(_, e)| conventions.eye_to_internal(*e))
            .collect();
        let mut side = EyeSide {
            camera_from_target: camera_from_target.iter().map(|e| e.rotation).collect(),
            pairs: Vec::with_capacity(pairs.len()),
            camera_logs: Vec::with_capacity(pairs.len()),
            axes_in_camera: Vec::with_capacity(pairs.len()),
        };
        for &(i, j) in pairs {
            let (Some(ei), Some(ej)) = (camera_from_target.get(i), camera_from_target.get(j))
            else {
                continue;
            };
            // As `MotionPair` has it.
            let camera_j_from_camera_i = (ej * ei.inverse()).rotation;
            side.pairs.push((i, j));
            side.camera_logs.push(camera_j_from_camera_i.scaled_axis());
            side.axes_in_camera
                .push(crate::solve::eye_axis(&camera_j_from_camera_i));
        }
        side
    }
}

/// The residual at one offset, frame by frame: with each eye pose E paired to the hand pose H
/// at its time plus the offset, the rotations of `C⁻¹ H X E` (C the pattern's fixed pose) are the
/// identity when the offset is right. X's rotation starts from Park-Martin on the motions
/// (the residual is about rotations only, and on small noisy motions Daniilidis' joint solve
/// lets translation noise bend the rotation by degrees); X and C are then refined by turns,
/// each the mean rotation given the other. Returns the mean squared rotation residual and its
/// standard error (radians²): every frame's noise is its own, so the frames are independent.
/// `None` when X cannot be solved or too few eye poses have a hand pose (where the hand stream
/// has none: before or after it, or across a gap, where that pose would be made up).
fn residual(
    hand: &Timed,
    eye: &[(f64, Isometry3<f64>)],
    side: &EyeSide,
    offset: f64,
    conventions: &Conventions,
) -> Option<(f64, f64)> {
    let mut walk = Walk {
        poses: &hand.poses,
        after: 0,
    };
    // The hand pose at each eye pose's time plus the offset (its rotation).
    let base_from_gripper: Vec<Option<UnitQuaternion<f64>>> = eye
        .iter()
        .map(|(t, _)| {
            let h = walk.at(t + offset, hand.max_step)?;
            Some(conventions.hand_to_internal(h).rotation)
        })
        .collect();
    let frames: Vec<(UnitQuaternion<f64>, UnitQuaternion<f64>)> = base_from_gripper
        .iter()
        .zip(&side.camera_from_target)
        .filter_map(|(h, e)| Some(((*h)?, *e)))
        .collect();
    // Offsets that leave most of the recording without a hand pose are not comparable.
    if frames.len() * 2 < eye.len() || frames.len() < 10 {
        return None;
    }
    // The motions whose both poses have a hand pose: gripper_j_from_gripper_i's logarithm.
    let mut axes = Vec::with_capacity(side.pairs.len());
    let mut logs = Vec::with_capacity(side.pairs.len());
    let eye_side = side
        .pairs
        .iter()
        .zip(&side.camera_logs)
        .zip(&side.axes_in_camera);
    for ((&(i, j), beta), axis) in eye_side {
        let (Some(Some(hi)), Some(Some(hj))) = (base_from_gripper.get(i), base_from_gripper.get(j))
        else {
            continue;
        };
        logs.push(((hj.inverse() * hi).scaled_axis(), *beta));
        axes.push(*axis);
    }
    let mut x = crate::solve::park_rotation(&axes, &logs).ok()?;
    let mut c = UnitQuaternion::identity();
    for _ in 0..4 {
        c = crate::solve::mean_rotation(frames.iter().map(|(h, e)| h * x * e))?;
        x = crate::solve::mean_rotation(frames.iter().map(|(h, e)| h.inverse() * c * e.inverse()))?;
    }
    let values: Vec<f64> = frames
        .iter()
        .map(|(h, e)| (c.inverse() * h * x * e).angle().powi(2))
        .collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    Some((mean, (variance / n).sqrt()))
}

/// Golden-section steps at most: 0.618^200 shrinks any interval of finite floats below 10 µs.
const GOLDEN_ITERATIONS: usize = 200;

/// The minimum of `f` on [a, b] by golden-section search, to 10 µs.
fn golden_section(mut a: f64, mut b: f64, f: impl Fn(f64) -> f64) -> f64 {
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - golden * (b - a), a + golden * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    // Bounded as well: far from zero, b - a stops shrinking at the spacing of the floats.
    for _ in 0..GOLDEN_ITERATIONS {
        if b - a <= 1e-5 {
            break;
        }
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

/// Estimates the offset between the streams, searching ±`max_offset_s`, in whichever of the
/// given readings fits best (readings of the two classes of [`crate::detect`] fit at different
/// offsets, or not at all).
pub fn estimate_offset(
    hand: &PoseStream,
    eye: &PoseStream,
    readings: &[Conventions],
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
    if !(max_offset_s.is_finite() && max_offset_s > 0.0) {
        return Err(fail(
            "the search range must be a positive number of seconds",
        ));
    }
    let hand_timed = Timed {
        max_step: 5.0 * period(&hand_poses),
        poses: hand_poses.clone(),
    };
    let all_pairs = motion_pairs(&eye_poses);
    let stride = all_pairs.len().div_ceil(SCAN_MOTIONS).max(1);
    let scan_pairs: Vec<(usize, usize)> = all_pairs.iter().copied().step_by(stride).collect();
    let steps = (max_offset_s / SCAN_STEP_S).round() as i64;
    // The scan: every reading at every offset of the window.
    let mut best: Option<(f64, f64, Conventions)> = None;
    let mut scans = Vec::new();
    for conventions in readings {
        let side = EyeSide::new(&eye_poses, &scan_pairs, conventions);
        // On every core: the offsets are independent, and the results come in order.
        let curve: Vec<(f64, f64, f64)> = (-steps..=steps)
            .into_par_iter()
            .filter_map(|k| {
                let offset = k as f64 * SCAN_STEP_S;
                let (mean, error) = residual(&hand_timed, &eye_poses, &side, offset, conventions)?;
                Some((offset, mean, error))
            })
            .collect();
        if let Some(&(offset, mean, _)) = curve.iter().min_by(|a, b| a.1.total_cmp(&b.1))
            && best.is_none_or(|(_, m, _)| mean < m)
        {
            best = Some((offset, mean, *conventions));
        }
        scans.push((*conventions, curve));
    }
    let Some((coarse, _, conventions)) = best else {
        return Err(fail(
            "the streams do not overlap in time within the search range, or X cannot be solved \
             at any offset",
        ));
    };
    let Some((_, curve)) = scans.iter().find(|(c, _)| *c == conventions) else {
        return Err(fail("the scan lost its own reading"));
    };
    // The angular speeds' correlation is a second opinion, independent of the residual's
    // minimum: both at once.
    let (peak, refined) = rayon::join(
        || correlation_peak(&hand_poses, &eye_poses, max_offset_s),
        || -> Result<_> {
            let side = EyeSide::new(&eye_poses, &all_pairs, &conventions);
            let at = |offset: f64| residual(&hand_timed, &eye_poses, &side, offset, &conventions);
            let cost = |offset: f64| at(offset).map_or(f64::INFINITY, |(m, _)| m);
            let offset = golden_section(
                (coarse - 1.5 * SCAN_STEP_S).max(-max_offset_s),
                (coarse + 1.5 * SCAN_STEP_S).min(max_offset_s),
                cost,
            );
            let Some((minimum, error)) = at(offset) else {
                return Err(fail("X cannot be solved at the residual's minimum"));
            };
            // Sharpness: the largest rise over the window, in standard errors (both of the
            // scan's own motions), and the offsets within two standard errors of the minimum.
            let (scan_low, scan_error) = curve
                .iter()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map_or((minimum, error), |&(_, m, e)| (m, e));
            let rise = curve
                .iter()
                .map(|(_, m, _)| m - scan_low)
                .fold(0.0f64, f64::max);
            let scan_error = scan_error.max(1e-12);
            let error = error.max(1e-12);
            let at_edge = (offset.abs() - max_offset_s).abs() < 2.0 * SCAN_STEP_S;
            if rise < CLEAR_RISE * scan_error || at_edge {
                return Err(fail(&format!(
                    "the calibration residual has no clear minimum within ±{max_offset_s} s (it \
                     varies by {:.3}° RMS at most, {:.1} standard errors{}): the streams may not \
                     record the same motion, or the offset lies outside the range",
                    ((scan_low + rise).sqrt() - scan_low.sqrt()).to_degrees(),
                    rise / scan_error,
                    if at_edge {
                        ", and is lowest at the edge of the range"
                    } else {
                        ""
                    }
                )));
            }
            let within = |o: f64| cost(o) <= minimum + 2.0 * error;
            // Outwards in the scan's steps to the first offset outside, then bisection.
            let bound = |direction: f64| {
                let mut inside = offset;
                let mut outside = None;
                for k in 1..=steps.saturating_mul(2) {
                    let o = offset + direction * k as f64 * SCAN_STEP_S;
                    if o.abs() > max_offset_s {
                        break;
                    }
                    if within(o) {
                        inside = o;
                    } else {
                        outside = Some(o);
                        break;
                    }
                }
                let Some(mut outside) = outside else {
                    return inside;
                };
                for _ in 0..8 {
                    let middle = 0.5 * (inside + outside);
                    if within(middle) {
                        inside = middle;
                    } else {
                        outside = middle;
                    }
                }
                inside
            };
            let (below, above) = rayon::join(|| bound(-1.0), || bound(1.0));
            let interval_s = [below, above];
            // A parabola r = a + b d + c d² through the residuals within 20 ms of the minimum.
            let samples: Vec<(f64, f64)> = (-4..=4)
                .into_par_iter()
                .filter_map(|k| {
                    let d = k as f64 * 5e-3;
                    let r = cost(offset + d);
                    r.is_finite().then_some((d, r.sqrt().to_degrees()))
                })
                .collect();
            let curvature_deg_per_s2 = parabola_curvature(&samples);
            // Where no offset fits better than none (clocks already in step), none is the
            // estimate: the search's last microseconds would be its own noise, and shifting
            // the eye stream by them drops poses at the ends.
            let at_zero = cost(0.0);
            let (offset, minimum) = if at_zero <= minimum {
                (0.0, at_zero)
            } else {
                (offset, minimum)
            };
            let interval_s = [interval_s[0].min(offset), interval_s[1].max(offset)];
            Ok((
                offset,
                interval_s,
                curvature_deg_per_s2,
                minimum,
                error,
                at_zero,
            ))
        },
    );
    let (offset, interval_s, curvature_deg_per_s2, minimum, error, at_zero) = refined?;
    Ok(TimeAlignment {
        offset_s: offset,
        interval_s,
        curvature_deg_per_s2,
        residual_deg: minimum.sqrt().to_degrees(),
        residual_at_zero_deg: at_zero.sqrt().to_degrees(),
        residual_error_deg: (0.5 * error / minimum.sqrt().max(1e-12)).to_degrees(),
        correlation_offset_s: peak.map(|p| p.0),
        correlation: peak.map_or(f64::NAN, |p| p.1),
        conventions,
    })
}

/// Twice the quadratic coefficient of the least-squares parabola through the samples (the
/// second derivative), 0 when there are too few.
fn parabola_curvature(samples: &[(f64, f64)]) -> f64 {
    if samples.len() < 3 {
        return 0.0;
    }
    let mut normal = nalgebra::Matrix3::<f64>::zeros();
    let mut rhs = nalgebra::Vector3::<f64>::zeros();
    for &(d, r) in samples {
        let row = nalgebra::Vector3::new(1.0, d, d * d);
        normal += row * row.transpose();
        rhs += row * r;
    }
    normal
        .lu()
        .solve(&rhs)
        .map_or(0.0, |coefficients| 2.0 * coefficients[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_walk_gives_the_searched_pose_whichever_way_the_times_go() {
        // Samples every 10 ms with a 100 ms gap after the 20th, turning about z.
        let poses: Vec<(f64, Isometry3<f64>)> = (0..40)
            .map(|k| {
                let t = 0.01 * k as f64 + if k >= 20 { 0.1 } else { 0.0 };
                let pose = Isometry3::from_parts(
                    Translation3::new(t, 2.0 * t, 0.0),
                    UnitQuaternion::from_scaled_axis(nalgebra::Vector3::z() * t),
                );
                (t, pose)
            })
            .collect();
        let searched = |t: f64| interpolate(&poses, poses.partition_point(|h| h.0 < t), t, 0.05);
        // Before the samples, on one, between, in the gap, after; then backwards, then jumps.
        let forward: Vec<f64> = (-5..60).map(|k| 0.0083 * k as f64).collect();
        let backward: Vec<f64> = forward.iter().rev().copied().collect();
        // Exactly on samples going back, on both sides of the gap, and a NaN.
        let on_samples = [
            poses[21].0,
            poses[20].0,
            poses[19].0,
            poses[20].0,
            poses[0].0,
        ];
        let jumps = [0.3, 0.0, 0.45, 0.195, 0.195, 0.5, 0.01, 0.0, f64::NAN, 0.2];
        let mut walk = Walk {
            poses: &poses,
            after: 0,
        };
        let (mut found, mut missing) = (0, 0);
        for &t in forward
            .iter()
            .chain(&backward)
            .chain(&on_samples)
            .chain(&jumps)
        {
            let (walked, expected) = (walk.at(t, 0.05), searched(t));
            assert_eq!(walked, expected, "at t = {t}");
            if expected.is_some() {
                found += 1;
            } else {
                missing += 1;
            }
        }
        // Both kinds were seen: the gap and the ends return none.
        assert!(
            found > 60 && missing > 20,
            "{found} found, {missing} missing"
        );
    }

    #[test]
    fn the_speed_table_reads_the_smoothed_speed_between_its_points() {
        // Samples every 10 ms turning by t² about z (speed 2t), with a 150 ms gap at 0.4 s.
        let poses: Vec<(f64, Isometry3<f64>)> = (0..80)
            .map(|k| 0.01 * k as f64 + if k >= 40 { 0.15 } else { 0.0 })
            .map(|t| {
                let turn = UnitQuaternion::from_scaled_axis(nalgebra::Vector3::z() * t * t);
                (t, Isometry3::from_parts(Translation3::identity(), turn))
            })
            .collect();
        let (window, max_step, spacing) = (0.05, 0.05, 0.01 / 16.0);
        let Some(table) = SpeedTable::new(&poses, (-0.2, 1.2), spacing, window, max_step) else {
            panic!("a finite span makes a table");
        };
        let direct = |t: f64| smoothed_speed(&poses, &[t], window, max_step)[0];
        let (mut compared, mut edges) = (0, 0);
        for k in 0..=4000 {
            let t = -0.3 + k as f64 * 0.000_377;
            match (table.at(t), direct(t)) {
                (Some(read), Some(exact)) => {
                    // Linear between points 0.625 ms apart: the speed's slope (2 rad/s²)
                    // times half a spacing would be 6e-4 for the nearest point.
                    assert!(
                        (read - exact).abs() < 1e-4,
                        "at {t}: {read} against {exact}"
                    );
                    compared += 1;
                }
                (None, None) => {}
                // Only within one spacing of where the speed starts or stops.
                (read, exact) => {
                    let near = [t - spacing, t + spacing].map(|u| direct(u).is_some());
                    assert!(near[0] != near[1], "at {t}: {read:?} against {exact:?}");
                    edges += 1;
                }
            }
        }
        assert!(
            compared > 1500 && edges < 10,
            "{compared} compared, {edges} edges"
        );
        // Outside the table: none, and no table for an empty or endless span.
        assert_eq!(
            (table.at(-0.21), table.at(1.3), table.at(f64::NAN)),
            (None, None, None)
        );
        assert!(SpeedTable::new(&poses, (1.0, 1.0), spacing, window, max_step).is_none());
        assert!(SpeedTable::new(&poses, (0.0, f64::INFINITY), spacing, window, max_step).is_none());
        // A span of hours is tabulated coarser, within the bound.
        let Some(long) = SpeedTable::new(&poses, (0.0, 1e5), spacing, window, max_step) else {
            panic!("a long span makes a table");
        };
        assert!(long.values.len() as f64 <= MAX_SPEED_TABLE + 2.0);
    }
}
