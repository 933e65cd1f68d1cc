//! The paper's Table 1 measures: how well X predicts the eye motions from the hand motions, over
//! randomly drawn relative movements, and how far X is from a ground truth.
//!
//! Difference rotations are decomposed into Cardan angles with nalgebra's `euler_angles`:
//! `R = Rz(γ) · Ry(β) · Rx(α)`, i.e. a rotation about x first, then y, then z, all about the
//! fixed axes; the table reports |α|, |β|, |γ| as "Cardan x, y, z".

use nalgebra::{Isometry3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::motion::MotionPair;
use crate::pose::Frames;

/// How the random relative movements are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EvalConfig {
    /// Movements drawn per repetition (the paper: 100).
    pub movements: usize,
    /// Repetitions averaged (the paper: 100).
    pub repetitions: usize,
    /// Seed of the draw, so that every method is judged on the same movements.
    pub seed: u64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            movements: 100,
            repetitions: 100,
            seed: 1,
        }
    }
}

/// Rotation error measures of a difference rotation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RotationErrors {
    /// Norm of the difference of the two unit quaternions after sign alignment (at most √2).
    pub quaternion: f64,
    /// |α|, |β|, |γ| of the difference rotation, degrees.
    pub cardan_deg: [f64; 3],
}

/// The Table 1 columns for one result.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotionErrors {
    /// Mean relative error of the norm of the predicted eye translation, percent.
    pub translation_percent: f64,
    /// Mean angle between predicted and measured eye translation, degrees.
    pub translation_direction_deg: f64,
    /// Mean rotation errors of the predicted eye motions.
    pub rotation: RotationErrors,
    /// Movements that entered the means.
    pub samples: usize,
}

/// Errors of X against a known X (the paper's "gt" rows).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TruthErrors {
    /// |t - t_true| / |t_true|, percent.
    pub translation_percent: f64,
    /// |t - t_true| in the input's length unit.
    pub translation_abs: f64,
    /// Rotation errors of X's rotation against the true one.
    pub rotation: RotationErrors,
    /// Angle of the difference rotation, degrees.
    pub rotation_angle_deg: f64,
}

/// Rotation errors of `estimate` against `reference`.
pub fn rotation_errors(
    estimate: &UnitQuaternion<f64>,
    reference: &UnitQuaternion<f64>,
) -> RotationErrors {
    let (q, r) = (estimate.quaternion(), reference.quaternion());
    let aligned = if q.dot(r) < 0.0 { -q } else { *q };
    let difference = estimate.inverse() * reference;
    let (x, y, z) = difference.euler_angles();
    RotationErrors {
        quaternion: (aligned - r).norm(),
        cardan_deg: [
            x.abs().to_degrees(),
            y.abs().to_degrees(),
            z.abs().to_degrees(),
        ],
    }
}

/// The Table 1 errors of X: each drawn movement's eye motion
/// is predicted as `B' = X⁻¹ A X` and compared with the measured B.
pub fn motion_errors(frames: &Frames, x: &Isometry3<f64>, config: &EvalConfig) -> MotionErrors {
    let n = frames.len();
    if n < 2 {
        return MotionErrors::default();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let x_inverse = x.inverse();
    let mut sums = MotionErrors::default();
    let (mut translation_samples, mut samples) = (0usize, 0usize);
    for _ in 0..config.repetitions * config.movements {
        let i = rng.random_range(0..n);
        let j = (i + rng.random_range(1..n)) % n;
        let Some(m) = MotionPair::between(frames, i.min(j), i.max(j)) else {
            continue;
        };
        let predicted = x_inverse * m.gripper_j_from_gripper_i * x;
        let measured = &m.camera_j_from_camera_i;
        let rotation = rotation_errors(&predicted.rotation, &measured.rotation);
        sums.rotation.quaternion += rotation.quaternion;
        for (s, r) in sums.rotation.cardan_deg.iter_mut().zip(rotation.cardan_deg) {
            *s += r;
        }
        samples += 1;
        let (t_predicted, t_measured) = (predicted.translation.vector, measured.translation.vector);
        let norm = t_measured.norm();
        if norm > 1e-12 {
            sums.translation_percent += 100.0 * (t_predicted.norm() - norm).abs() / norm;
            sums.translation_direction_deg += t_predicted.angle(&t_measured).to_degrees();
            translation_samples += 1;
        }
    }
    let per = |sum: f64, count: usize| {
        if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        }
    };
    MotionErrors {
        translation_percent: per(sums.translation_percent, translation_samples),
        translation_direction_deg: per(sums.translation_direction_deg, translation_samples),
        rotation: RotationErrors {
            quaternion: per(sums.rotation.quaternion, samples),
            cardan_deg: sums.rotation.cardan_deg.map(|c| per(c, samples)),
        },
        samples,
    }
}

/// Errors of `x` against the true X.
pub fn truth_errors(x: &Isometry3<f64>, truth: &Isometry3<f64>) -> TruthErrors {
    let difference = x.translation.vector - truth.translation.vector;
    let truth_norm = truth.translation.vector.norm();
    TruthErrors {
        translation_percent: if truth_norm > 0.0 {
            100.0 * difference.norm() / truth_norm
        } else {
            f64::NAN
        },
        translation_abs: difference.norm(),
        rotation: rotation_errors(&x.rotation, &truth.rotation),
        rotation_angle_deg: x.rotation.angle_to(&truth.rotation).to_degrees(),
    }
}
