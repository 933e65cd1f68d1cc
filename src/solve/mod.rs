//! Solvers of `A X = X B`: motions in, X out, or a typed error saying why not.
//!
//! Daniilidis' dual-quaternion method (the paper's) and the other four that OpenCV's
//! `calibrateHandEye` offers. The checks for degenerate input live here once, not per solver.

mod andreff;
mod daniilidis;
pub mod frames;
mod horaud;
mod park;
pub mod refine;
pub mod robust;
mod tsai;

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::motion::{MotionPair, axis_angle};

/// A solver, as named on the command line (`--solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// Daniilidis 1999: dual quaternions, rotation and translation at once (the paper's).
    #[default]
    Daniilidis,
    /// Tsai and Lenz 1989: modified Rodrigues parameters, then translation.
    Tsai,
    /// Park and Martin 1994: rotation from the logarithms of the rotations, then translation.
    Park,
    /// Horaud and Dornaika 1995: unit quaternion from a 4×4 eigenproblem, then translation.
    Horaud,
    /// Andreff et al. 2001: rotation and translation as one linear Kronecker-product system.
    Andreff,
}

impl Solver {
    /// Every solver.
    pub const ALL: [Solver; 5] = [
        Solver::Daniilidis,
        Solver::Tsai,
        Solver::Park,
        Solver::Horaud,
        Solver::Andreff,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Solver::Daniilidis => "daniilidis",
            Solver::Tsai => "tsai",
            Solver::Park => "park",
            Solver::Horaud => "horaud",
            Solver::Andreff => "andreff",
        }
    }
}

/// The singular values of Daniilidis' 6n×8 system for these motions, largest first: two are
/// zero for noise-free data, and a small third one means X is poorly determined.
pub fn dual_quaternion_singular_values(motions: &[MotionPair]) -> Vec<f64> {
    let mut values: Vec<f64> = daniilidis::system(motions)
        .singular_values()
        .iter()
        .copied()
        .collect();
    values.sort_by(|a, b| b.total_cmp(a));
    values
}

/// Rotation axes closer than this to one common direction do not determine X.
const PARALLEL_AXES_DEG: f64 = 0.5;

/// Solves `A X = X B` for X (`gripper_from_camera` for eye-in-hand).
pub fn solve(solver: Solver, motions: &[MotionPair]) -> Result<Isometry3<f64>> {
    solve_with_values(solver, motions).map(|(x, _)| x)
}

/// [`solve`], with the singular values of Daniilidis' system (largest first, as
/// [`dual_quaternion_singular_values`] gives them) when that solver ran: the coverage report
/// shows them, and at a million motions building the system twice took a third of the time.
pub fn solve_with_values(
    solver: Solver,
    motions: &[MotionPair],
) -> Result<(Isometry3<f64>, Option<Vec<f64>>)> {
    check_excitation(motions)?;
    let (x, values) = match solver {
        Solver::Daniilidis => {
            let (x, values) = daniilidis::solve_with_values(motions)?;
            (x, Some(values))
        }
        Solver::Tsai => (tsai::solve(motions)?, None),
        Solver::Park => (park::solve(motions)?, None),
        Solver::Horaud => (horaud::solve(motions)?, None),
        Solver::Andreff => (andreff::solve(motions)?, None),
    };
    let finite = x.translation.vector.iter().all(|v| v.is_finite())
        && x.rotation.coords.iter().all(|v| v.is_finite());
    if finite {
        Ok((x, values))
    } else {
        Err(Error::Degenerate(format!(
            "the {} solver produced a non-finite result from {} motions",
            solver.name(),
            motions.len()
        )))
    }
}

/// The rotation of X by Park and Martin alone, with [`solve`]'s check of the rotation axes, for
/// callers that need only the rotation many times over (the time-offset scan): the
/// translation's least squares took most of Park's time. Unlike [`solve`] it does not refuse
/// a hand that hardly rotates (the translation's system would be singular): the scan's
/// residual is then high at every offset, and the scan says it has no clear minimum.
///
/// The motions come as what the scan keeps of them: each one's eye rotation axis as
/// [`eye_axis`] gives it, and its hand and eye rotation logarithms (α, β), in the same order.
/// The eye side is the same at every offset, so the scan computes it once.
pub fn park_rotation(
    eye_axes: &[Option<Vector3<f64>>],
    logs: &[(Vector3<f64>, Vector3<f64>)],
) -> Result<UnitQuaternion<f64>> {
    check_axes(eye_axes, |axis| *axis)?;
    let rotation = park::rotation_of_logs(logs.iter().copied())?;
    if rotation.coords.iter().all(|v| v.is_finite()) {
        Ok(rotation)
    } else {
        Err(Error::Degenerate(format!(
            "the park solver produced a non-finite rotation from {} motions",
            logs.len()
        )))
    }
}

/// A motion's eye rotation axis as the check of the rotation axes counts it: none for a
/// motion that does not rotate.
pub fn eye_axis(camera_j_from_camera_i: &UnitQuaternion<f64>) -> Option<Vector3<f64>> {
    let (axis, angle) = axis_angle(camera_j_from_camera_i);
    (angle > 1e-9).then_some(axis)
}

/// Refuses motion sets that cannot determine X: fewer than two motions, or all rotation axes
/// parallel.
fn check_excitation(motions: &[MotionPair]) -> Result<()> {
    check_axes(motions, |m| eye_axis(&m.camera_j_from_camera_i.rotation))
}

/// [`check_excitation`] of motions given as `items`, `axis` the eye rotation axis of each.
fn check_axes<T: Sync>(
    items: &[T],
    axis: impl Fn(&T) -> Option<Vector3<f64>> + Sync,
) -> Result<()> {
    if items.len() < 2 {
        return Err(Error::Degenerate(format!(
            "{} motion(s) given; at least two with non-parallel rotation axes are needed",
            items.len()
        )));
    }
    // The scatter of the rotating motions' axes, the same on any number of threads.
    let (sum, count) = crate::stats::axis_scatter(items, 4096, axis);
    let spread = if count < 2 {
        0.0
    } else {
        let scatter: Matrix3<f64> = sum / count as f64;
        let mut eigenvalues: Vec<f64> = crate::numeric::eigen3(scatter, "axis scatter")?
            .eigenvalues
            .iter()
            .copied()
            .collect();
        eigenvalues.sort_by(|a, b| b.total_cmp(a));
        eigenvalues.get(1).copied().unwrap_or(0.0)
    };
    // Two unit axes at angle δ give a second scatter eigenvalue of sin²(δ/2).
    let limit = (PARALLEL_AXES_DEG.to_radians() / 2.0).sin().powi(2);
    if spread < limit {
        return Err(Error::Degenerate(format!(
            "the rotation axes of all {} motions are parallel (within {PARALLEL_AXES_DEG}°), so \
             the rotation about that axis and the translation along it are not determined: \
             record rotations about at least two different axes",
            items.len()
        )));
    }
    Ok(())
}

/// The cross-product matrix: `skew(v) * w == v.cross(w)`.
pub(crate) fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// A rotation's unit quaternion as (w, x, y, z) with w ≥ 0, so that hand and eye quaternions of
/// one motion have scalar parts of the same sign.
pub(crate) fn positive_quaternion(q: &UnitQuaternion<f64>) -> Quaternion<f64> {
    let q = *q.quaternion();
    if q.w < 0.0 { -q } else { q }
}

/// The least-squares translation of X given its rotation: `(R_A - I) t = R_X t_B - t_A`.
pub(crate) fn solve_translation(
    motions: &[MotionPair],
    rotation: &UnitQuaternion<f64>,
) -> Result<Vector3<f64>> {
    let n = motions.len();
    let mut lhs = DMatrix::zeros(3 * n, 3);
    let mut rhs = DVector::zeros(3 * n);
    let identity = Matrix3::identity();
    for (k, m) in motions.iter().enumerate() {
        let hand = &m.gripper_j_from_gripper_i;
        let eye = &m.camera_j_from_camera_i;
        lhs.fixed_view_mut::<3, 3>(3 * k, 0)
            .copy_from(&(hand.rotation.to_rotation_matrix().matrix() - identity));
        rhs.fixed_rows_mut::<3>(3 * k)
            .copy_from(&(rotation * eye.translation.vector - hand.translation.vector));
    }
    least_squares(lhs, &rhs, "translation")
}

/// Least-squares solution by SVD, refusing rank-deficient systems.
pub(crate) fn least_squares(
    lhs: DMatrix<f64>,
    rhs: &DVector<f64>,
    what: &str,
) -> Result<Vector3<f64>> {
    let svd = crate::numeric::svd(lhs, true, true, &format!("SVD of the {what} system"))?;
    let max = svd.singular_values.max();
    let min = svd.singular_values.min();
    if max.is_nan() || max <= 0.0 || min < 1e-12 * max {
        return Err(Error::Degenerate(format!(
            "the {what} system is rank deficient (singular values {max:.3e} to {min:.3e})"
        )));
    }
    let solution = svd
        .solve(rhs, 0.0)
        .map_err(|e| Error::Degenerate(format!("the {what} system could not be solved: {e}")))?;
    Ok(Vector3::new(solution[0], solution[1], solution[2]))
}

/// The nearest rotation to a 3×3 matrix (orthogonal Procrustes, determinant +1).
pub(crate) fn nearest_rotation(m: &Matrix3<f64>) -> Result<UnitQuaternion<f64>> {
    let svd = crate::numeric::svd3(*m, "SVD of the rotation estimate")?;
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(Error::Degenerate(
            "SVD of the rotation estimate failed".into(),
        ));
    };
    let mut correction = Matrix3::identity();
    correction[(2, 2)] = (u * v_t).determinant().signum();
    let r = u * correction * v_t;
    Ok(crate::numeric::rotation_from_matrix(&r))
}

/// The mean of rotations: the sign-aligned sum of their quaternions, normalised (the chordal
/// mean, accurate for rotations within tens of degrees of each other).
pub(crate) fn mean_rotation(
    rotations: impl Iterator<Item = UnitQuaternion<f64>>,
) -> Option<UnitQuaternion<f64>> {
    let mut sum = nalgebra::Vector4::zeros();
    let mut reference = None;
    for q in rotations {
        let q = q.into_inner().coords;
        let r = *reference.get_or_insert(q);
        sum += if q.dot(&r) < 0.0 { -q } else { q };
    }
    UnitQuaternion::try_new(nalgebra::Quaternion::from(sum), 1e-12)
}
