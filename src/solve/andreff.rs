//! Andreff, Horaud and Espiau (2001): rotation and translation as one linear system through
//! Kronecker products, the rotation then projected onto SO(3).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Translation3};

use super::{nearest_rotation, solve_translation};
use crate::error::{Error, Result};
use crate::motion::MotionPair;

pub(super) fn solve(motions: &[MotionPair]) -> Result<Isometry3<f64>> {
    let n = motions.len();
    let identity = Matrix3::<f64>::identity();
    let mut lhs = DMatrix::zeros(12 * n, 12);
    let mut rhs = DVector::zeros(12 * n);
    for (k, m) in motions.iter().enumerate() {
        let r_hand = *m
            .gripper_j_from_gripper_i
            .rotation
            .to_rotation_matrix()
            .matrix();
        let r_eye = *m
            .camera_j_from_camera_i
            .rotation
            .to_rotation_matrix()
            .matrix();
        let t_hand = m.gripper_j_from_gripper_i.translation.vector;
        let t_eye = m.camera_j_from_camera_i.translation.vector;
        let row = 12 * k;
        // R_A R_X - R_X R_B = 0  ⇔  (I ⊗ R_A - R_Bᵀ ⊗ I) vec(R_X) = 0 (column-major vec).
        let rotation_block = identity.kronecker(&r_hand) - r_eye.transpose().kronecker(&identity);
        lhs.view_mut((row, 0), (9, 9)).copy_from(&rotation_block);
        // R_X t_B + (I - R_A) t_X = t_A  with  R_X t_B = (t_Bᵀ ⊗ I) vec(R_X).
        lhs.view_mut((row + 9, 0), (3, 9))
            .copy_from(&t_eye.transpose().kronecker(&identity));
        lhs.view_mut((row + 9, 9), (3, 3))
            .copy_from(&(identity - r_hand));
        rhs.rows_mut(row + 9, 3).copy_from(&t_hand);
    }
    let svd = lhs.svd(true, true);
    let solution = svd
        .solve(&rhs, 1e-12 * svd.singular_values.max())
        .map_err(|e| Error::Degenerate(format!("the Andreff system could not be solved: {e}")))?;
    let r_estimate = Matrix3::from_column_slice(&solution.as_slice()[..9]);
    let rotation = nearest_rotation(&r_estimate)?;
    // The linear solution's translation is tied to an R that is not quite a rotation under
    // noise; re-solving it for the projected rotation keeps the two consistent.
    let translation = solve_translation(motions, &rotation)?;
    Ok(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}
