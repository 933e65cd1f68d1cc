//! Horaud and Dornaika (1995): the unit quaternion of X as the eigenvector of least eigenvalue
//! of a 4×4 matrix, then translation by least squares.

use nalgebra::{Isometry3, Matrix4, Quaternion, Translation3, UnitQuaternion};

use super::{positive_quaternion, solve_translation};
use crate::error::{Error, Result};
use crate::motion::MotionPair;

/// The matrix of q·p as a function of p, in (w, x, y, z) coordinates.
fn left(q: &Quaternion<f64>) -> Matrix4<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    Matrix4::new(w, -x, -y, -z, x, w, -z, y, y, z, w, -x, z, -y, x, w)
}

/// The matrix of p·q as a function of p, in (w, x, y, z) coordinates.
fn right(q: &Quaternion<f64>) -> Matrix4<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    Matrix4::new(w, -x, -y, -z, x, w, z, -y, y, -z, w, x, z, y, -x, w)
}

pub(super) fn solve(motions: &[MotionPair]) -> Result<Isometry3<f64>> {
    // q_A q_X = q_X q_B for every motion: minimise Σ |(L(q_A) - R(q_B)) q_X|² over unit q_X.
    let normal: Matrix4<f64> = motions
        .iter()
        .map(|m| {
            let q_hand = positive_quaternion(&m.gripper_j_from_gripper_i.rotation);
            let q_eye = positive_quaternion(&m.camera_j_from_camera_i.rotation);
            let d = left(&q_hand) - right(&q_eye);
            d.transpose() * d
        })
        .sum();
    let eigen = crate::numeric::eigen4(normal, "Horaud eigenproblem")?;
    let least = eigen.eigenvalues.imin();
    let v = eigen.eigenvectors.column(least);
    let q = Quaternion::new(v[0], v[1], v[2], v[3]);
    if q.norm().is_nan() || q.norm() <= 0.5 {
        return Err(Error::Degenerate(
            "the Horaud eigenproblem has no unit solution".into(),
        ));
    }
    let rotation = UnitQuaternion::from_quaternion(q);
    let translation = solve_translation(motions, &rotation)?;
    Ok(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}
