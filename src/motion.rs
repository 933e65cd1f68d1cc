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
}

impl Motions {
    /// All N(N-1)/2 relative motions of the frames, with the axes of `side`.
    pub fn all(frames: &Frames, side: Side) -> Motions {
        let rotations: Vec<UnitQuaternion<f64>> = match side {
            Side::Eye => frames
                .camera_from_target
                .iter()
                .map(|p| p.rotation)
                .collect(),
            Side::Hand => frames
                .base_from_gripper
                .iter()
                .map(|p| p.rotation)
                .collect(),
        };
        let n = rotations.len();
        let rows: Vec<Motions> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut row = Motions::with_capacity(n - i - 1);
                for j in i + 1..n {
                    let relative = match side {
                        Side::Eye => rotations[j] * rotations[i].inverse(),
                        Side::Hand => rotations[j].inverse() * rotations[i],
                    };
                    let (axis, angle) = axis_angle(&relative);
                    row.push((i as u32, j as u32), axis, angle);
                }
                row
            })
            .collect();
        let mut all = Motions::with_capacity(n * n.saturating_sub(1) / 2);
        for row in rows {
            all.frames.extend(row.frames);
            all.axes.extend(row.axes);
            all.angles.extend(row.angles);
        }
        all
    }

    /// Consecutive motions (i, i+1) only, with the axes of `side`.
    pub fn consecutive(frames: &Frames, side: Side) -> Motions {
        let mut motions = Motions::with_capacity(frames.len().saturating_sub(1));
        for i in 1..frames.len() {
            if let Some(pair) = MotionPair::between(frames, i - 1, i) {
                let rotation = match side {
                    Side::Eye => pair.camera_j_from_camera_i.rotation,
                    Side::Hand => pair.gripper_j_from_gripper_i.rotation,
                };
                let (axis, angle) = axis_angle(&rotation);
                motions.push(((i - 1) as u32, i as u32), axis, angle);
            }
        }
        motions
    }

    fn with_capacity(capacity: usize) -> Motions {
        Motions {
            frames: Vec::with_capacity(capacity),
            axes: Vec::with_capacity(capacity),
            angles: Vec::with_capacity(capacity),
        }
    }

    fn push(&mut self, frames: (u32, u32), axis: Vector3<f64>, angle: f64) {
        self.frames.push(frames);
        self.axes.push(axis);
        self.angles.push(angle);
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
        let kept: Vec<usize> = (0..self.len())
            .filter(|&k| self.passes(k, theta_t))
            .collect();
        self.subset(&kept)
    }

    /// The motions at the given indices, in that order.
    pub fn subset(&self, indices: &[usize]) -> Motions {
        let mut out = Motions::with_capacity(indices.len());
        for &k in indices {
            if let (Some(&f), Some(&a), Some(&t)) =
                (self.frames.get(k), self.axes.get(k), self.angles.get(k))
            {
                out.push(f, a, t);
            }
        }
        out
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
