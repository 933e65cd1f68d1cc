//! Park and Martin (1994): the rotation that best maps the logarithms of the eye rotations onto
//! those of the hand rotations, then translation by least squares.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::{nearest_rotation, solve_translation};
use crate::error::Result;
use crate::motion::MotionPair;

pub(super) fn solve(motions: &[MotionPair]) -> Result<Isometry3<f64>> {
    let rotation = rotation(motions)?;
    let translation = solve_translation(motions, &rotation)?;
    Ok(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}

/// The rotation of X alone.
pub(super) fn rotation(motions: &[MotionPair]) -> Result<UnitQuaternion<f64>> {
    // α = log R_A = R_X log R_B, so R_X = (MᵀM)^(-1/2) Mᵀ with M = Σ β αᵀ; that closed form is
    // the orthogonal Procrustes solution of Σ α βᵀ, computed here by SVD, which also works with
    // just two motions where MᵀM is singular.
    rotation_of_logs(motions.iter().map(|m| {
        (
            m.gripper_j_from_gripper_i.rotation.scaled_axis(),
            m.camera_j_from_camera_i.rotation.scaled_axis(),
        )
    }))
}

/// [`rotation`] from each motion's hand and eye rotation logarithms (α, β).
pub(super) fn rotation_of_logs(
    logs: impl Iterator<Item = (Vector3<f64>, Vector3<f64>)>,
) -> Result<UnitQuaternion<f64>> {
    let correlation: Matrix3<f64> = logs.map(|(alpha, beta)| alpha * beta.transpose()).sum();
    nearest_rotation(&correlation)
}
