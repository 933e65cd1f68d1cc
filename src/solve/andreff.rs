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
    let mut rotation_rows = DMatrix::zeros(9 * n, 9);
    // Translations of hundreds of millimetres beside rotation entries of one would make the
    // system ill-conditioned (errors of 1e-5 rad on exact data); in units of their RMS length
    // both are of order one. The translation is solved again afterwards, so the unit drops out.
    let squares: f64 = motions
        .iter()
        .map(|m| {
            m.gripper_j_from_gripper_i.translation.vector.norm_squared()
                + m.camera_j_from_camera_i.translation.vector.norm_squared()
        })
        .sum();
    let unit = (squares / (2 * n).max(1) as f64).sqrt();
    let unit = if unit.is_finite() && unit > 0.0 {
        unit
    } else {
        1.0
    };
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
        let t_hand = m.gripper_j_from_gripper_i.translation.vector / unit;
        let t_eye = m.camera_j_from_camera_i.translation.vector / unit;
        let row = 12 * k;
        // R_A R_X - R_X R_B = 0  ⇔  (I ⊗ R_A - R_Bᵀ ⊗ I) vec(R_X) = 0 (column-major vec).
        let rotation_block = identity.kronecker(&r_hand) - r_eye.transpose().kronecker(&identity);
        lhs.view_mut((row, 0), (9, 9)).copy_from(&rotation_block);
        rotation_rows
            .view_mut((9 * k, 0), (9, 9))
            .copy_from(&rotation_block);
        // R_X t_B + (I - R_A) t_X = t_A  with  R_X t_B = (t_Bᵀ ⊗ I) vec(R_X).
        lhs.view_mut((row + 9, 0), (3, 9))
            .copy_from(&t_eye.transpose().kronecker(&identity));
        lhs.view_mut((row + 9, 9), (3, 3))
            .copy_from(&(identity - r_hand));
        rhs.rows_mut(row + 9, 3).copy_from(&t_hand);
    }
    let svd = crate::numeric::svd(lhs, true, true, "SVD of the Andreff system")?;
    let solution = svd
        .solve(&rhs, 1e-12 * svd.singular_values.max())
        .map_err(|e| Error::Degenerate(format!("the Andreff system could not be solved: {e}")))?;
    let mut r_estimate = Matrix3::from_column_slice(&solution.as_slice()[..9]);
    // Only the translation rows fix the scale of vec(R_X); without translations (pure
    // rotations) the joint solution is zero. Then vec(R_X) is the null vector of the rotation
    // rows, as in Andreff's paper, signed and scaled to determinant one.
    let det = r_estimate.determinant();
    if det.is_nan() || det <= 0.5 {
        let null = crate::numeric::svd(
            rotation_rows,
            false,
            true,
            "SVD of the Andreff rotation rows",
        )?;
        let v = null
            .v_t
            .as_ref()
            .and_then(|v_t| {
                let smallest = null.singular_values.imin();
                (v_t.nrows() > smallest).then(|| v_t.row(smallest).transpose())
            })
            .ok_or_else(|| {
                Error::Degenerate("the Andreff rotation system has no null vector".into())
            })?;
        let candidate = Matrix3::from_column_slice(v.as_slice());
        let det = candidate.determinant();
        if det.abs() < 1e-12 || !det.is_finite() {
            return Err(Error::Degenerate(
                "the Andreff rotation null vector is not a rotation".into(),
            ));
        }
        r_estimate = candidate * (det.signum() / det.abs().cbrt());
    }
    let rotation = nearest_rotation(&r_estimate)?;
    // The linear solution's translation is tied to an R that is not quite a rotation under
    // noise; re-solving it for the projected rotation keeps the two consistent.
    let translation = solve_translation(motions, &rotation)?;
    Ok(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}
