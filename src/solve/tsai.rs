//! Tsai and Lenz (1989): rotation from modified Rodrigues parameters, then translation.

use nalgebra::{DMatrix, DVector, Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::{least_squares, positive_quaternion, skew, solve_translation};
use crate::error::Result;
use crate::motion::MotionPair;

pub(super) fn solve(motions: &[MotionPair]) -> Result<Isometry3<f64>> {
    let n = motions.len();
    let mut lhs = DMatrix::zeros(3 * n, 3);
    let mut rhs = DVector::zeros(3 * n);
    for (k, m) in motions.iter().enumerate() {
        // P = 2 sin(θ/2) r, which is twice the vector part of the unit quaternion.
        let p_hand = positive_quaternion(&m.gripper_j_from_gripper_i.rotation).imag() * 2.0;
        let p_eye = positive_quaternion(&m.camera_j_from_camera_i.rotation).imag() * 2.0;
        lhs.fixed_view_mut::<3, 3>(3 * k, 0)
            .copy_from(&skew(&(p_hand + p_eye)));
        rhs.fixed_rows_mut::<3>(3 * k).copy_from(&(p_eye - p_hand));
    }
    // The solution is P' = tan(φ/2) n of X's rotation (angle φ about n).
    let cayley: Vector3<f64> = least_squares(lhs, &rhs, "Tsai rotation")?;
    let angle = 2.0 * cayley.norm().atan();
    let rotation = Unit::try_new(cayley, 1e-15)
        .map(|axis| UnitQuaternion::from_axis_angle(&axis, angle))
        .unwrap_or_else(UnitQuaternion::identity);
    let translation = solve_translation(motions, &rotation)?;
    Ok(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}
