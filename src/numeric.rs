//! Bounded numerical routines. nalgebra's iterative decompositions (SVD, symmetric eigen, the
//! nearest rotation) loop until they converge, which never happens on NaN or on numbers whose
//! squares overflow; here each runs at most a fixed number of iterations and says so.

use nalgebra::{
    DMatrix, Dyn, Matrix3, Matrix4, Rotation3, SVD, SymmetricEigen, U3, U4, UnitQuaternion,
};

use crate::error::{Error, Result};

/// A number for a message: plain where that is short, in exponent form where it would run to
/// hundreds of digits (`1e308`).
pub fn short_number(v: f64) -> String {
    if v == 0.0 || (1e-4..1e9).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A number with `decimals` places where that is short, in exponent form otherwise.
pub fn fixed(v: f64, decimals: usize) -> String {
    if v == 0.0 || (1e-4..1e9).contains(&v.abs()) || !v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// Iterations allowed to one decomposition: well-conditioned 3×3 to 12×12 problems converge in
/// tens; NaN never does.
pub(crate) const ITERATIONS: usize = 1_000;

fn failed(what: &str) -> Error {
    Error::Degenerate(format!(
        "the {what} did not converge (the numbers are too large, too small or not numbers): \
         check the units and values of the pose files"
    ))
}

/// SVD of a dynamic matrix, bounded.
pub(crate) fn svd(m: DMatrix<f64>, u: bool, v: bool, what: &str) -> Result<SVD<f64, Dyn, Dyn>> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err(failed(what));
    }
    m.try_svd(u, v, f64::EPSILON, ITERATIONS)
        .ok_or_else(|| failed(what))
}

/// SVD of a 3×3 matrix, bounded.
pub(crate) fn svd3(m: Matrix3<f64>, what: &str) -> Result<SVD<f64, U3, U3>> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err(failed(what));
    }
    m.try_svd(true, true, f64::EPSILON, ITERATIONS)
        .ok_or_else(|| failed(what))
}

/// Eigen-decomposition of a symmetric 3×3 matrix, bounded.
pub(crate) fn eigen3(m: Matrix3<f64>, what: &str) -> Result<SymmetricEigen<f64, U3>> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err(failed(what));
    }
    SymmetricEigen::try_new(m, f64::EPSILON, ITERATIONS).ok_or_else(|| failed(what))
}

/// Eigen-decomposition of a symmetric 4×4 matrix, bounded.
pub(crate) fn eigen4(m: Matrix4<f64>, what: &str) -> Result<SymmetricEigen<f64, U4>> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err(failed(what));
    }
    SymmetricEigen::try_new(m, f64::EPSILON, ITERATIONS).ok_or_else(|| failed(what))
}

/// The rotation nearest to a finite matrix that is already close to one (the callers check
/// that), as nalgebra's `from_matrix` finds it but with a bounded number of iterations.
pub(crate) fn rotation_from_matrix(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    if !m.iter().all(|x| x.is_finite()) {
        return UnitQuaternion::identity();
    }
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_eps(
        m,
        f64::EPSILON,
        ITERATIONS,
        Rotation3::identity(),
    ))
}
