//! Nonlinear refinement of X: Levenberg-Marquardt (the `levenberg-marquardt` crate) on the
//! geometric residuals of `A X = X B`, starting from a linear solution.
//!
//! The linear solvers minimise algebraic errors that weigh rotation and translation by whatever
//! the formulation happens to do. Here each motion contributes its rotation residual (the
//! rotation vector of `R_Aᵀ R_X R_B R_Xᵀ`, radians) and its translation residual
//! (`R_A t_X + t_A - R_X t_B - t_X`, length units), each divided by its own noise scale, the
//! RMS of that residual kind at the starting point, so that neither kind dominates because of
//! the length unit.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{
    DVector, Dyn, Isometry3, OMatrix, Translation3, U6, UnitQuaternion, Vector3, Vector6,
};
use serde::Serialize;

use crate::motion::MotionPair;

/// What refinement did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Refinement {
    /// Weighted sum of squared residuals at the linear solution.
    pub cost_before: f64,
    /// The same at the refined X (never larger).
    pub cost_after: f64,
    /// Noise scale of the rotation residuals, radians (per component).
    pub rotation_scale: f64,
    /// Noise scale of the translation residuals, length units (per component).
    pub translation_scale: f64,
    /// Residual evaluations the minimiser used.
    pub evaluations: usize,
    /// How the minimiser stopped, in words.
    pub termination: String,
    /// Rotation between the linear and the refined X, degrees.
    pub rotation_change_deg: f64,
    /// Distance between their translations, length units.
    pub translation_change: f64,
}

/// The noise scales of the two residual kinds (per component) for weighting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// Rotation residual scale, radians.
    pub rotation: f64,
    /// Translation residual scale, length units.
    pub translation: f64,
}

/// The rotation residual of one motion for a rotation of X: R_Aᵀ R_X R_B R_Xᵀ as a rotation
/// vector, radians.
pub fn rotation_residual(motion: &MotionPair, rotation: &UnitQuaternion<f64>) -> Vector3<f64> {
    let a = &motion.gripper_j_from_gripper_i.rotation;
    let b = &motion.camera_j_from_camera_i.rotation;
    (a.inverse() * rotation * b * rotation.inverse()).scaled_axis()
}

/// The rotation residual (radians) and translation residual (length units) of one motion.
pub fn residuals(motion: &MotionPair, x: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = &motion.gripper_j_from_gripper_i;
    let b = &motion.camera_j_from_camera_i;
    let rotation = rotation_residual(motion, &x.rotation);
    let translation = a.rotation * x.translation.vector + a.translation.vector
        - x.rotation * b.translation.vector
        - x.translation.vector;
    (rotation, translation)
}

/// Scales from the RMS residuals at `x`, with floors so that noise-free data do not divide by
/// zero.
pub fn scales(motions: &[MotionPair], x: &Isometry3<f64>) -> Scales {
    let n = motions.len().max(1) as f64;
    let (mut rotation, mut translation, mut length) = (0.0, 0.0, 0.0);
    for m in motions {
        let (r, t) = residuals(m, x);
        rotation += r.norm_squared();
        translation += t.norm_squared();
        length += m.gripper_j_from_gripper_i.translation.vector.norm();
    }
    let length = (length / n).max(x.translation.vector.norm()).max(1e-300);
    Scales {
        rotation: (rotation / (3.0 * n)).sqrt().max(1e-12),
        translation: (translation / (3.0 * n)).sqrt().max(1e-12 * length),
    }
}

/// The weighted sum of squared residuals of X over the motions.
pub fn cost(motions: &[MotionPair], x: &Isometry3<f64>, scales: &Scales) -> f64 {
    motions
        .iter()
        .map(|m| {
            let (r, t) = residuals(m, x);
            r.norm_squared() / scales.rotation.powi(2)
                + t.norm_squared() / scales.translation.powi(2)
        })
        .sum()
}

/// X as a correction of the starting point: a rotation vector applied on the right and a
/// translation offset in units of the translation scale, so that all six parameters have
/// comparable sizes.
struct Problem<'a> {
    motions: &'a [MotionPair],
    start: Isometry3<f64>,
    scales: Scales,
    params: Vector6<f64>,
}

impl Problem<'_> {
    fn x(&self, p: &Vector6<f64>) -> Isometry3<f64> {
        let rotation =
            self.start.rotation * UnitQuaternion::from_scaled_axis(Vector3::new(p[0], p[1], p[2]));
        let translation = self.start.translation.vector
            + self.scales.translation * Vector3::new(p[3], p[4], p[5]);
        Isometry3::from_parts(Translation3::from(translation), rotation)
    }

    fn residual_vector(&self, p: &Vector6<f64>) -> DVector<f64> {
        let x = self.x(p);
        let mut out = DVector::zeros(6 * self.motions.len());
        for (k, m) in self.motions.iter().enumerate() {
            let (r, t) = residuals(m, &x);
            out.fixed_rows_mut::<3>(6 * k)
                .copy_from(&(r / self.scales.rotation));
            out.fixed_rows_mut::<3>(6 * k + 3)
                .copy_from(&(t / self.scales.translation));
        }
        out
    }
}

impl LeastSquaresProblem<f64, Dyn, U6> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U6>;
    type ParameterStorage = Owned<f64, U6>;

    fn set_params(&mut self, p: &Vector6<f64>) {
        self.params = *p;
    }

    fn params(&self) -> Vector6<f64> {
        self.params
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.residual_vector(&self.params);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U6>> {
        // Central differences: six parameters, and the residuals are cheap, so an analytic
        // Jacobian (with SO(3)'s right Jacobian away from zero) is not worth its risk.
        const STEP: f64 = 1e-6;
        let rows = 6 * self.motions.len();
        let mut jacobian = OMatrix::<f64, Dyn, U6>::zeros_generic(Dyn(rows), U6);
        for c in 0..6 {
            let mut plus = self.params;
            let mut minus = self.params;
            plus[c] += STEP;
            minus[c] -= STEP;
            let column =
                (self.residual_vector(&plus) - self.residual_vector(&minus)) / (2.0 * STEP);
            jacobian.set_column(c, &column);
        }
        jacobian.iter().all(|v| v.is_finite()).then_some(jacobian)
    }
}

/// Refines X over the motions. The result is never worse than the start by [`cost`]: if the
/// minimiser fails or ends higher, X stays as it was.
pub fn refine(motions: &[MotionPair], start: &Isometry3<f64>) -> (Isometry3<f64>, Refinement) {
    let scales = scales(motions, start);
    let cost_before = cost(motions, start, &scales);
    let problem = Problem {
        motions,
        start: *start,
        scales,
        params: Vector6::zeros(),
    };
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    let refined = problem.x(&problem.params);
    let cost_refined = cost(motions, &refined, &scales);
    let improved = cost_refined.is_finite() && cost_refined <= cost_before;
    let x = if improved { refined } else { *start };
    let refinement = Refinement {
        cost_before,
        cost_after: if improved { cost_refined } else { cost_before },
        rotation_scale: scales.rotation,
        translation_scale: scales.translation,
        evaluations: report.number_of_evaluations,
        termination: format!("{:?}", report.termination),
        rotation_change_deg: start.rotation.angle_to(&x.rotation).to_degrees(),
        translation_change: (x.translation.vector - start.translation.vector).norm(),
    };
    (x, refinement)
}
