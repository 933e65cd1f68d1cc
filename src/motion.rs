//! Relative motions between frames (paper section 4.1): all N(N-1)/2 of them, their rotation
//! axes and angles, and the pre-selection by rotation angle.
//!
//! Only what selection needs is kept per motion (the two frame indices, the unit rotation axis
//! and the angle); the full hand and eye transforms are rebuilt from the poses for the few
//! motions that reach the solver.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::pose::Frames;

/// Whose rotation axes drive the selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The camera's relative motions (the paper's choice).
    #[default]
    Eye,
    /// The hand's relative motions.
    Hand,
}

/// One relative motion from frame i to frame j, both sides, satisfying `A X = X B`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionPair {
    /// Frame indices (i, j).
    pub frames: (u32, u32),
    /// A: the hand motion, `gripper_j_from_gripper_i`.
    pub gripper_j_from_gripper_i: Isometry3<f64>,
    /// B: the eye motion, `camera_j_from_camera_i`.
    pub camera_j_from_camera_i: Isometry3<f64>,
}

impl MotionPair {
    /// The relative motion from frame i to frame j. Indices must be in range.
    pub fn between(frames: &Frames, i: usize, j: usize) -> Option<MotionPair> {
        let base_from_gripper_i = frames.base_from_gripper.get(i)?;
        let base_from_gripper_j = frames.base_from_gripper.get(j)?;
        let camera_i_from_target = frames.camera_from_target.get(i)?;
        let camera_j_from_target = frames.camera_from_target.get(j)?;
        Some(MotionPair {
            frames: (i as u32, j as u32),
            gripper_j_from_gripper_i: base_from_gripper_j.inv_mul(base_from_gripper_i),
            camera_j_from_camera_i: camera_j_from_target * camera_i_from_target.inverse(),
        })
    }
}

/// Relative motions as selection sees them: frame pairs with the unit rotation axis and the
/// rotation angle of one side, in structure-of-arrays form.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Motions {
    /// Frame indices (i, j), i < j.
    pub frames: Vec<(u32, u32)>,
    /// Unit rotation axis, in the frame of motion i (`axis_in_camera_i` or `axis_in_gripper_i`);
    /// zero for a rotation by zero.
    pub axes: Vec<Vector3<f64>>,
    /// Rotation angle in radians, in [0, π].
    pub angles: Vec<f64>,
    /// |θ_hand - θ_eye|, radians: zero whatever X is, so a large gap marks a bad pose.
    pub angle_gaps: Vec<f32>,
    /// Difference of the screw pitches (translation along the rotation axis) of hand and
    /// eye, in the input's length unit: also zero whatever X is.
    pub pitch_gaps: Vec<f32>,
}

/// Motions of a larger set picked by index and read in place: what selection chooses from,
/// without a copy (at 5,000 frames the candidates' copy of the motions was 550 MB).
#[derive(Debug, Clone, Copy)]
pub struct Picked<'a> {
    all: &'a Motions,
    /// Indices into `all`, in order; `None`: all of them.
    indices: Option<&'a [usize]>,
}

impl<'a> From<&'a Motions> for Picked<'a> {
    fn from(all: &'a Motions) -> Picked<'a> {
        Picked { all, indices: None }
    }
}

impl<'a> Picked<'a> {
    /// The motions of `all` at `indices`, in that order; `None` when an index is past the end
    /// of the frames, axes or angles (what selection reads: every picked motion then has all
    /// three).
    pub fn new(all: &'a Motions, indices: &'a [usize]) -> Option<Picked<'a>> {
        let len = Picked::readable(all);
        indices.iter().all(|&k| k < len).then_some(Picked {
            all,
            indices: Some(indices),
        })
    }

    /// How many motions of `all` have a frame pair, an axis and an angle.
    fn readable(all: &Motions) -> usize {
        all.frames.len().min(all.axes.len()).min(all.angles.len())
    }

    /// How many were picked (of a whole set, the motions with a frame pair, axis and angle).
    pub fn len(&self) -> usize {
        self.indices
            .map_or_else(|| Picked::readable(self.all), <[usize]>::len)
    }

    /// Whether none were.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The set they were picked from, and their indices in it (`None`: all of them).
    pub fn parts(&self) -> (&'a Motions, Option<&'a [usize]>) {
        (self.all, self.indices)
    }

    /// The index in the whole set of the k-th picked motion.
    fn index(&self, k: usize) -> Option<usize> {
        match self.indices {
            None => (k < self.len()).then_some(k),
            Some(indices) => indices.get(k).copied(),
        }
    }

    /// The frame pair of the k-th picked motion.
    pub fn frames(&self, k: usize) -> Option<(u32, u32)> {
        self.all.frames.get(self.index(k)?).copied()
    }

    /// The rotation axis of the k-th picked motion.
    pub fn axis(&self, k: usize) -> Option<&'a Vector3<f64>> {
        self.all.axes.get(self.index(k)?)
    }

    /// The rotation angle of the k-th picked motion.
    pub fn angle(&self, k: usize) -> Option<f64> {
        self.all.angles.get(self.index(k)?).copied()
    }

    /// The picked motions' axes in order.
    pub fn axes(&self) -> impl Iterator<Item = &'a Vector3<f64>> + '_ {
        (0..self.len()).filter_map(|k| self.axis(k))
    }

    /// `f` of every picked motion's value in `column` (the frames, axes or angles, which `new`
    /// checked; of a shorter column the values there are), gathered in order on every core.
    pub fn gather<T: Copy + Sync + 'a, U: Send>(
        &self,
        column: impl Fn(&'a Motions) -> &'a [T],
        f: impl Fn(&T) -> U + Sync + Send,
    ) -> Vec<U> {
        let values = column(self.all);
        match self.indices {
            None => values.par_iter().with_min_len(16_384).map(f).collect(),
            // Indexed, so collected in place without a list of pieces: every index is below
            // the column's length (checked first).
            Some(indices) if indices.iter().all(|&k| k < values.len()) => indices
                .par_iter()
                .with_min_len(16_384)
                .map(|&k| f(&values[k]))
                .collect(),
            Some(indices) => indices
                .par_iter()
                .with_min_len(16_384)
                .filter_map(|&k| values.get(k).map(&f))
                .collect(),
        }
    }
}

/// The hand-eye invariants of one motion: how far its hand and eye rotation angles and screw
/// pitches disagree. `A = X B X⁻¹` makes both zero for any X.
pub fn invariant_gaps(pair: &MotionPair) -> (f64, f64) {
    gaps(
        pair,
        axis_angle(&pair.gripper_j_from_gripper_i.rotation),
        axis_angle(&pair.camera_j_from_camera_i.rotation),
    )
}

/// [`invariant_gaps`] with both sides' axes and angles already known.
fn gaps(
    pair: &MotionPair,
    (axis_in_gripper, angle_hand): (Vector3<f64>, f64),
    (axis_in_camera, angle_eye): (Vector3<f64>, f64),
) -> (f64, f64) {
    let pitch_hand = pair
        .gripper_j_from_gripper_i
        .translation
        .vector
        .dot(&axis_in_gripper);
    let pitch_eye = pair
        .camera_j_from_camera_i
        .translation
        .vector
        .dot(&axis_in_camera);
    // Near 180° the folding into [0, π] may pick opposite axis signs on the two sides, which
    // flips one pitch; only the magnitudes are comparable there.
    let near_half_turn = std::f64::consts::PI - angle_hand.min(angle_eye) < 5f64.to_radians();
    let pitch_gap = if near_half_turn {
        (pitch_hand.abs() - pitch_eye.abs()).abs()
    } else {
        (pitch_hand - pitch_eye).abs()
    };
    ((angle_hand - angle_eye).abs(), pitch_gap)
}

impl Motions {
    /// N when `len` is N(N-1)/2: as many motions as [`Motions::all`] makes of N frames.
    pub fn frames_of_all(len: usize) -> Option<usize> {
        let n = ((1.0 + (1.0 + 8.0 * len as f64).sqrt()) / 2.0).round() as usize;
        (n * n.saturating_sub(1) / 2 == len).then_some(n)
    }

    /// Where [`Motions::all`] of `n` frames puts the motion of frames i < j (row i holds the
    /// motions (i, j > i)).
    pub fn index_in_all(n: usize, i: usize, j: usize) -> Option<usize> {
        (i < j && j < n).then(|| i * (n - 1) - i * i.saturating_sub(1) / 2 + (j - i - 1))
    }

    /// All N(N-1)/2 relative motions of the frames, with the axes of `side`.
    pub fn all(frames: &Frames, side: Side) -> Motions {
        let n = frames.len();
        let total = n * n.saturating_sub(1) / 2;
        // Filled in place, row i holding the motions (i, j > i): at 5,000 frames the 12.5
        // million motions take 600 MB, and per-row vectors joined afterwards would need as much
        // again.
        let mut all = Motions {
            frames: vec![(0, 0); total],
            axes: vec![Vector3::zeros(); total],
            angles: vec![0.0; total],
            angle_gaps: vec![0.0; total],
            pitch_gaps: vec![0.0; total],
        };
        let mut rows = Vec::with_capacity(n);
        {
            let (mut f, mut a, mut t) =
                (&mut all.frames[..], &mut all.axes[..], &mut all.angles[..]);
            let (mut g, mut p) = (&mut all.angle_gaps[..], &mut all.pitch_gaps[..]);
            for i in 0..n {
                let len = n - i - 1;
                let (f0, f1) = std::mem::take(&mut f).split_at_mut(len);
                let (a0, a1) = std::mem::take(&mut a).split_at_mut(len);
                let (t0, t1) = std::mem::take(&mut t).split_at_mut(len);
                let (g0, g1) = std::mem::take(&mut g).split_at_mut(len);
                let (p0, p1) = std::mem::take(&mut p).split_at_mut(len);
                rows.push((i, f0, a0, t0, g0, p0));
                (f, a, t, g, p) = (f1, a1, t1, g1, p1);
            }
            rows.into_par_iter().for_each(|(i, f, a, t, g, p)| {
                for (k, j) in (i + 1..n).enumerate() {
                    let Some(pair) = MotionPair::between(frames, i, j) else {
                        continue;
                    };
                    let hand = axis_angle(&pair.gripper_j_from_gripper_i.rotation);
                    let eye = axis_angle(&pair.camera_j_from_camera_i.rotation);
                    let (axis, angle) = match side {
                        Side::Eye => eye,
                        Side::Hand => hand,
                    };
                    let (angle_gap, pitch_gap) = gaps(&pair, hand, eye);
                    if let (Some(f), Some(a), Some(t), Some(g), Some(p)) = (
                        f.get_mut(k),
                        a.get_mut(k),
                        t.get_mut(k),
                        g.get_mut(k),
                        p.get_mut(k),
                    ) {
                        (*f, *a, *t) = (pair.frames, axis, angle);
                        (*g, *p) = (angle_gap as f32, pitch_gap as f32);
                    }
                }
            });
        }
        all
    }

    /// Consecutive motions (i, i+1) only, with the axes of `side`.
    pub fn consecutive(frames: &Frames, side: Side) -> Motions {
        let mut motions = Motions::with_capacity(frames.len().saturating_sub(1));
        for i in 1..frames.len() {
            if let Some(pair) = MotionPair::between(frames, i - 1, i) {
                motions.push(&pair, side);
            }
        }
        motions
    }

    fn with_capacity(capacity: usize) -> Motions {
        Motions {
            frames: Vec::with_capacity(capacity),
            axes: Vec::with_capacity(capacity),
            angles: Vec::with_capacity(capacity),
            angle_gaps: Vec::with_capacity(capacity),
            pitch_gaps: Vec::with_capacity(capacity),
        }
    }

    /// Appends one motion with the axis and angle of `side`.
    pub fn push(&mut self, pair: &MotionPair, side: Side) {
        let rotation = match side {
            Side::Eye => pair.camera_j_from_camera_i.rotation,
            Side::Hand => pair.gripper_j_from_gripper_i.rotation,
        };
        let (axis, angle) = axis_angle(&rotation);
        let (angle_gap, pitch_gap) = invariant_gaps(pair);
        self.frames.push(pair.frames);
        self.axes.push(axis);
        self.angles.push(angle);
        self.angle_gaps.push(angle_gap as f32);
        self.pitch_gaps.push(pitch_gap as f32);
    }

    /// Number of motions.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Whether motion `k` passes the pre-selection with threshold `theta_t` (radians).
    ///
    /// The paper keeps angles in (θt, 180°-θt) and in (180°+θt, 360°-θt); the angles here are
    /// already folded into [0°, 180°] (a rotation by θ > 180° about r is one by 360°-θ about -r),
    /// so the single interval covers both.
    pub fn passes(&self, k: usize, theta_t: f64) -> bool {
        self.angles
            .get(k)
            .is_some_and(|&a| a > theta_t && a < std::f64::consts::PI - theta_t)
    }

    /// The motions whose rotation angle lies in (θt, 180°-θt) (paper section 4.1).
    pub fn preselect(&self, theta_t: f64) -> Motions {
        self.subset(&self.preselected(theta_t))
    }

    /// The indices of the motions [`Motions::preselect`] keeps, in order.
    pub fn preselected(&self, theta_t: f64) -> Vec<usize> {
        crate::stats::filter_map_exact(self.len(), |k| self.passes(k, theta_t).then_some(k))
    }

    /// The motions at the given indices, in that order (indices past the end are skipped).
    pub fn subset(&self, indices: &[usize]) -> Motions {
        let len = self
            .frames
            .len()
            .min(self.axes.len())
            .min(self.angles.len())
            .min(self.angle_gaps.len())
            .min(self.pitch_gaps.len());
        let in_range: Vec<usize>;
        let indices = if indices.iter().all(|&k| k < len) {
            indices
        } else {
            in_range = indices.iter().copied().filter(|&k| k < len).collect();
            &in_range
        };
        // Every index is below every column's length (checked above).
        fn gather<T: Copy + Send + Sync>(column: &[T], indices: &[usize]) -> Vec<T> {
            indices
                .par_iter()
                .with_min_len(16_384)
                .map(|&k| column[k])
                .collect()
        }
        let ((frames, axes), (angles, (angle_gaps, pitch_gaps))) = rayon::join(
            || {
                rayon::join(
                    || gather(&self.frames, indices),
                    || gather(&self.axes, indices),
                )
            },
            || {
                (
                    gather(&self.angles, indices),
                    rayon::join(
                        || gather(&self.angle_gaps, indices),
                        || gather(&self.pitch_gaps, indices),
                    ),
                )
            },
        );
        Motions {
            frames,
            axes,
            angles,
            angle_gaps,
            pitch_gaps,
        }
    }
}

/// Unit rotation axis and angle in [0, π] of a rotation; the axis is zero for the identity.
pub fn axis_angle(rotation: &UnitQuaternion<f64>) -> (Vector3<f64>, f64) {
    // Choosing w >= 0 folds the angle into [0, π], so that θ and 360°-θ about -r coincide.
    let q = rotation.quaternion();
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let sin_half = v.norm();
    let angle = 2.0 * sin_half.atan2(w);
    if sin_half > 0.0 {
        (v / sin_half, angle)
    } else {
        (Vector3::zeros(), 0.0)
    }
}
