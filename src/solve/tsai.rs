//! Tsai and Lenz (1989): rotation from modified Rodrigues parameters, then translation.
//!
//! Tsai's unknown tan(φ/2)·n is infinite when X rotates by 180°, a common mounting (a camera
//! looking back along the gripper), and ill-conditioned near it; OpenCV's implementation fails
//! there. Writing X = X′R₀⁻¹ turns `A X = X B` into `A X′ = X′ (R₀⁻¹ B R₀)`, the same equations
//! for X′. When X's angle is over 90°, the solve is repeated with R₀ a half turn about x, y and
//! z, and the X that fits the rotations best is kept: one of the four X′ has an angle of at
//! most 120° whatever X is, so one of them is well conditioned.

use nalgebra::{DMatrix, DVector, Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::{least_squares, positive_quaternion, skew, solve_translation};
use crate::error::Result;
use crate::motion::MotionPair;

pub(super) fn solve(motions: &[MotionPair]) -> Result<Isometry3<f64>> {
    let rotation = match rotation_with(motions, &UnitQuaternion::identity()) {
        Ok(r) if r.angle() <= std::f64::consts::FRAC_PI_2 => r,
        first => {
            // (rotation residual, X) for every pre-rotation that solved.
            let mut solved: Vec<(f64, UnitQuaternion<f64>)> = first
                .as_ref()
                .map(|r| (residual(motions, r), *r))
                .into_iter()
                .collect();
            for axis in [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()] {
                let flip = UnitQuaternion::from_axis_angle(&axis, std::f64::consts::PI);
                if let Ok(r_prime) = rotation_with(motions, &flip) {
                    let r = r_prime * flip.inverse();
                    solved.push((residual(motions, &r), r));
                }
            }
            match solved.into_iter().min_by(|a, b| a.0.total_cmp(&b.0)) {
                Some((_, r)) => r,
                None => first?,
            }
        }
    };
    let translation = solve_translation(motions, &rotation)?;
    Ok(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}

/// Σ of the squared rotation residuals: how well a rotation fits.
fn residual(motions: &[MotionPair], rotation: &UnitQuaternion<f64>) -> f64 {
    motions
        .iter()
        .map(|m| super::refine::rotation_residual(m, rotation).norm_squared())
        .sum()
}

/// Tsai's rotation X′ of `A X′ = X′ (R₀⁻¹ B R₀)`.
fn rotation_with(
    motions: &[MotionPair],
    pre_rotation: &UnitQuaternion<f64>,
) -> Result<UnitQuaternion<f64>> {
    let n = motions.len();
    let mut lhs = DMatrix::zeros(3 * n, 3);
    let mut rhs = DVector::zeros(3 * n);
    for (k, m) in motions.iter().enumerate() {
        let eye = pre_rotation.inverse() * m.camera_j_from_camera_i.rotation * pre_rotation;
        // P = 2 sin(θ/2) r, which is twice the vector part of the unit quaternion.
        let p_hand = positive_quaternion(&m.gripper_j_from_gripper_i.rotation).imag() * 2.0;
        let p_eye = positive_quaternion(&eye).imag() * 2.0;
        lhs.fixed_view_mut::<3, 3>(3 * k, 0)
            .copy_from(&skew(&(p_hand + p_eye)));
        rhs.fixed_rows_mut::<3>(3 * k).copy_from(&(p_eye - p_hand));
    }
    // The solution is P' = tan(φ/2) n of X′'s rotation (angle φ about n).
    let cayley: Vector3<f64> = least_squares(lhs, &rhs, "Tsai rotation")?;
    let angle = 2.0 * cayley.norm().atan();
    Ok(Unit::try_new(cayley, 1e-15)
        .map(|axis| UnitQuaternion::from_axis_angle(&axis, angle))
        .unwrap_or_else(UnitQuaternion::identity))
}
