//! The final fit over every frame: X and the other fixed transform C of `H_k X E_k = C`,
//! refined together over all paired frames by robust Levenberg-Marquardt, starting from the
//! selection's solution.
//!
//! The paper's selection picks a small, well-spread set of relative motions to solve from. The
//! motions are pairs of frames, though, and all N(N-1)/2 of them hold no more information than
//! the N frames do, with each frame's error shared by the N-1 motions it takes part in. So the
//! final estimate uses the frames themselves: every frame's residual is the rotation and the
//! translation of `C⁻¹ H_k X E_k` (the identity when X and C are right), each divided by its
//! robust noise scale, and frames far off (a failed detection, a tracker glitch) are weighted
//! down by iteratively reweighted least squares with Cauchy weights. X then depends on the data,
//! not on which motions the selection's seed happened to pick; and each frame's error counts
//! once, which is what the bootstrap's resampling needs (see [`crate::uncertainty`]).

use nalgebra::{Isometry3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use crate::pose::Frames;

/// Rounds of reweighting: the weights settle in two or three.
const ROUNDS: usize = 3;
/// Cauchy's scale on the normalised six-component residual: a frame whose residual is this far
/// out (2σ on each component) counts half.
const CAUCHY: f64 = 4.9;
/// The median length of a three-component standard normal vector, in σ.
const MEDIAN_CHI3: f64 = 1.5382;

/// What the final fit did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameFit {
    /// X after the fit.
    #[serde(skip)]
    pub x: Isometry3<f64>,
    /// C after the fit: `base_from_target` eye-in-hand, `gripper_from_target` eye-to-hand.
    #[serde(skip)]
    pub constant: Isometry3<f64>,
    /// Frames fitted.
    pub frames: usize,
    /// Frames with a weight of at least one half (the rest are far off the fit).
    pub inliers: usize,
    /// Robust noise of a frame's rotation, degrees per axis.
    pub rotation_noise_deg: f64,
    /// Robust noise of a frame's translation, length units per axis.
    pub translation_noise: f64,
    /// Rotation from the starting X to the fitted one, degrees.
    pub rotation_change_deg: f64,
    /// Distance between their translations.
    pub translation_change: f64,
    /// Standard deviations of X's translation (x, y, z) and of small rotations about X's own
    /// axes (degrees) predicted by the fit's Jacobian, were the frames' errors independent; the
    /// bootstrap's blocks account for their correlation.
    pub predicted_translation_std: [f64; 3],
    /// The same for the rotation, degrees.
    pub predicted_rotation_std_deg: [f64; 3],
    /// Evaluations of the minimiser in all rounds: builds of the normal equations and of the
    /// cost.
    pub evaluations: usize,
    /// Each frame's final weight (1 on the fit, towards 0 far off it).
    #[serde(skip)]
    pub weights: Vec<f64>,
    /// The residual scales the weights were computed with: rotation (radians) and translation.
    #[serde(skip)]
    pub scales: (f64, f64),
}

/// The residual of one frame: rotation vector (radians) and translation of `C⁻¹ H X E`.
pub fn frame_residual(
    base_from_gripper: &Isometry3<f64>,
    camera_from_target: &Isometry3<f64>,
    x: &Isometry3<f64>,
    constant: &Isometry3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let d = constant.inv_mul(&(base_from_gripper * x * camera_from_target));
    (d.rotation.scaled_axis(), d.translation.vector)
}

/// Every frame's residual at X and C, in frame order.
pub fn frame_residuals<'a>(
    frames: &'a Frames,
    x: &'a Isometry3<f64>,
    constant: &'a Isometry3<f64>,
) -> impl Iterator<Item = (Vector3<f64>, Vector3<f64>)> + 'a {
    frames
        .base_from_gripper
        .iter()
        .zip(&frames.camera_from_target)
        .map(|(h, e)| frame_residual(h, e, x, constant))
}

/// C for a given X: the mean of `H X E` over the frames (`None` without frames).
pub fn fit_constant(frames: &Frames, x: &Isometry3<f64>) -> Option<Isometry3<f64>> {
    let products: Vec<Isometry3<f64>> = frames
        .base_from_gripper
        .iter()
        .zip(&frames.camera_from_target)
        .map(|(h, e)| h * x * e)
        .collect();
    if products.is_empty() {
        return None;
    }
    let translation = products
        .iter()
        .map(|p| p.translation.vector)
        .sum::<Vector3<f64>>()
        / products.len() as f64;
    let rotation = crate::solve::mean_rotation(products.iter().map(|p| p.rotation))?;
    Some(Isometry3::from_parts(
        Translation3::from(translation),
        rotation,
    ))
}

/// Robust per-axis scales of the two residual kinds at X and C, with floors so that noise-free
/// data do not divide by zero.
fn scales(frames: &Frames, x: &Isometry3<f64>, constant: &Isometry3<f64>) -> (f64, f64) {
    let (rotations, translations): (Vec<f64>, Vec<f64>) = frame_residuals(frames, x, constant)
        .map(|(r, t)| (r.norm(), t.norm()))
        .unzip();
    let median = |v: Vec<f64>| crate::stats::median(v).unwrap_or(0.0);
    let length = x
        .translation
        .vector
        .norm()
        .max(constant.translation.vector.norm())
        .max(1e-300);
    (
        (median(rotations) / MEDIAN_CHI3).max(1e-12),
        (median(translations) / MEDIAN_CHI3).max(1e-12 * length),
    )
}

/// X and C as corrections of their starting points: rotation vectors applied on the right and
/// translation offsets in units of the translation scale, so that the twelve parameters have
/// comparable sizes.
struct Problem<'a> {
    frames: &'a Frames,
    weights: &'a [f64],
    x0: Isometry3<f64>,
    c0: Isometry3<f64>,
    rotation_scale: f64,
    translation_scale: f64,
    params: SVector<f64, 12>,
}

impl Problem<'_> {
    fn transforms(&self, p: &SVector<f64, 12>) -> (Isometry3<f64>, Isometry3<f64>) {
        let part = |start: &Isometry3<f64>, k: usize| {
            Isometry3::from_parts(
                Translation3::from(
                    start.translation.vector
                        + self.translation_scale * Vector3::new(p[k + 3], p[k + 4], p[k + 5]),
                ),
                start.rotation
                    * UnitQuaternion::from_scaled_axis(Vector3::new(p[k], p[k + 1], p[k + 2])),
            )
        };
        (part(&self.x0, 0), part(&self.c0, 6))
    }

    #[cfg(test)]
    fn residual_vector(&self, p: &SVector<f64, 12>) -> nalgebra::DVector<f64> {
        let (x, c) = self.transforms(p);
        let n = self.frames.len();
        let mut out = nalgebra::DVector::zeros(6 * n);
        for (k, ((r, t), w)) in frame_residuals(self.frames, &x, &c)
            .zip(self.weights)
            .enumerate()
        {
            let w = w.sqrt();
            out.fixed_rows_mut::<3>(6 * k)
                .copy_from(&(r * (w / self.rotation_scale)));
            out.fixed_rows_mut::<3>(6 * k + 3)
                .copy_from(&(t * (w / self.translation_scale)));
        }
        out
    }
}

impl Problem<'_> {
    /// The rows of the Jacobian and of the residuals at `p` of each frame in `range`, in frame order.
    ///
    /// Analytic, to first order in the residual (the inverse Jacobians of SO(3)'s logarithm
    /// taken as the identity, which near the fit they are): with D = C⁻¹ H X E, a rotation δθ
    /// of X on the right turns D's rotation by R_Eᵀ δθ and moves its translation by
    /// -R_C⁻¹ R_H R_X [t_E]× δθ; X's translation moves D's by R_C⁻¹ R_H; a rotation γ of C turns
    /// D's rotation by -R_Dᵀ γ and moves its translation by [t_D]× γ; C's translation moves it
    /// by -R_C⁻¹.
    fn for_each_block(
        &self,
        p: &SVector<f64, 12>,
        range: std::ops::Range<usize>,
        mut visit: impl FnMut(usize, &SMatrix<f64, 6, 12>, &SVector<f64, 6>),
    ) {
        let (x, c) = self.transforms(p);
        let c_inverse = c.rotation.inverse().to_rotation_matrix().into_inner();
        let r_x = x.rotation.to_rotation_matrix().into_inner();
        let s = self.translation_scale;
        let mut block = SMatrix::<f64, 6, 12>::zeros();
        let skip = range.start;
        for (k, ((h, e), w)) in self
            .frames
            .base_from_gripper
            .iter()
            .zip(&self.frames.camera_from_target)
            .zip(self.weights)
            .enumerate()
            .skip(skip)
            .take(range.len())
        {
            let d = c.inv_mul(&(h * x * e));
            let r_e = e.rotation.to_rotation_matrix().into_inner();
            let r_h = h.rotation.to_rotation_matrix().into_inner();
            let r_d = d.rotation.to_rotation_matrix().into_inner();
            let c_h = c_inverse * r_h;
            let (wr, wt) = (
                w.sqrt() / self.rotation_scale,
                w.sqrt() / self.translation_scale,
            );
            let mut set = |r: usize, col: usize, part: nalgebra::Matrix3<f64>| {
                block.fixed_view_mut::<3, 3>(r, col).copy_from(&part);
            };
            set(0, 0, r_e.transpose() * wr);
            set(
                3,
                0,
                -(c_h * r_x * e.translation.vector.cross_matrix()) * wt,
            );
            set(3, 3, c_h * (s * wt));
            set(0, 6, -r_d.transpose() * wr);
            set(3, 6, d.translation.vector.cross_matrix() * wt);
            set(3, 9, -c_inverse * (s * wt));
            let mut residual = SVector::<f64, 6>::zeros();
            residual
                .fixed_rows_mut::<3>(0)
                .copy_from(&(d.rotation.scaled_axis() * wr));
            residual
                .fixed_rows_mut::<3>(3)
                .copy_from(&(d.translation.vector * wt));
            visit(k, &block, &residual);
        }
    }
}

/// Frames per task of the sums over frames; a fixed size, so that the sums are added in the
/// same order, and come out the same, on any number of threads.
const FRAMES_PER_TASK: usize = 128;

/// The frame ranges of the tasks over `n` frames, in order.
fn tasks(n: usize) -> impl IndexedParallelIterator<Item = std::ops::Range<usize>> {
    (0..n.div_ceil(FRAMES_PER_TASK))
        .into_par_iter()
        .map(move |t| t * FRAMES_PER_TASK..((t + 1) * FRAMES_PER_TASK).min(n))
}

impl Problem<'_> {
    /// The normal equations JᵀJ and Jᵀr at `p`, accumulated frame by frame (no 6n × 12 matrix
    /// is built), with the sum of squared residuals.
    fn normal_equations(
        &self,
        p: &SVector<f64, 12>,
    ) -> (SMatrix<f64, 12, 12>, SVector<f64, 12>, f64) {
        let parts: Vec<(SMatrix<f64, 12, 12>, SVector<f64, 12>, f64)> = tasks(self.frames.len())
            .map(|range| {
                let mut normal = SMatrix::<f64, 12, 12>::zeros();
                let mut gradient = SVector::<f64, 12>::zeros();
                let mut squares = 0.0;
                self.for_each_block(p, range, |_, block, residual| {
                    normal += block.transpose() * block;
                    gradient += block.transpose() * residual;
                    squares += residual.norm_squared();
                });
                (normal, gradient, squares)
            })
            .collect();
        parts.into_iter().fold(
            (SMatrix::zeros(), SVector::zeros(), 0.0),
            |(n, g, s), (pn, pg, ps)| (n + pn, g + pg, s + ps),
        )
    }
}

/// The weighted sum of squared normalised residuals, without building them.
fn cost(problem: &Problem<'_>, p: &SVector<f64, 12>) -> f64 {
    let (x, c) = problem.transforms(p);
    let (h, e) = (
        &problem.frames.base_from_gripper,
        &problem.frames.camera_from_target,
    );
    let n = h.len().min(e.len()).min(problem.weights.len());
    let parts: Vec<f64> = tasks(n)
        .map(|range| {
            h[range.clone()]
                .iter()
                .zip(&e[range.clone()])
                .zip(&problem.weights[range])
                .map(|((h, e), w)| {
                    let (r, t) = frame_residual(h, e, &x, &c);
                    w * (r.norm_squared() / problem.rotation_scale.powi(2)
                        + t.norm_squared() / problem.translation_scale.powi(2))
                })
                .sum::<f64>()
        })
        .collect();
    parts.into_iter().sum()
}

/// Fits X and C over every frame, starting from `start` (X from the selection's solver).
/// `None` when there are fewer than three frames or C cannot be formed.
pub fn fit_frames(frames: &Frames, start: &Isometry3<f64>) -> Option<FrameFit> {
    let n = frames.len();
    if n < 3 {
        return None;
    }
    let c = fit_constant(frames, start)?;
    let Reweighted {
        x,
        constant: c,
        weights,
        scales: (rotation_scale, translation_scale),
        evaluations,
    } = reweighted(
        frames,
        (*start, c),
        ROUNDS,
        None,
        Minimiser::LevenbergMarquardt,
    );
    let (predicted_translation_std, predicted_rotation_std_deg) =
        predicted_std(frames, &weights, &x, &c, rotation_scale, translation_scale);
    Some(FrameFit {
        x,
        constant: c,
        frames: n,
        inliers: weights.iter().filter(|w| **w >= 0.5).count(),
        rotation_noise_deg: rotation_scale.to_degrees(),
        translation_noise: translation_scale,
        rotation_change_deg: start.rotation.angle_to(&x.rotation).to_degrees(),
        translation_change: (x.translation.vector - start.translation.vector).norm(),
        predicted_translation_std,
        predicted_rotation_std_deg,
        evaluations,
        weights,
        scales: (rotation_scale, translation_scale),
    })
}

/// How one round of the weighted fit is minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Minimiser {
    /// Robust from a start far off: the selection's X.
    LevenbergMarquardt,
    /// Damped Gauss-Newton on the normal equations: quick from a start close to the optimum,
    /// as a bootstrap resample's is to the full fit's.
    GaussNewton,
}

/// Gauss-Newton steps of a round, at most: from the full fit's optimum a resample's optimum is
/// two or three steps away.
const GAUSS_NEWTON_STEPS: usize = 6;

/// The outcome of the reweighted rounds.
struct Reweighted {
    x: Isometry3<f64>,
    constant: Isometry3<f64>,
    weights: Vec<f64>,
    scales: (f64, f64),
    evaluations: usize,
}

/// The Cauchy weights of the frames at X and C with these scales.
fn cauchy_weights(
    frames: &Frames,
    x: &Isometry3<f64>,
    c: &Isometry3<f64>,
    (rotation_scale, translation_scale): (f64, f64),
) -> Vec<f64> {
    frame_residuals(frames, x, c)
        .map(|(r, t)| {
            let d2 = r.norm_squared() / rotation_scale.powi(2)
                + t.norm_squared() / translation_scale.powi(2);
            1.0 / (1.0 + d2 / (CAUCHY * CAUCHY))
        })
        .collect()
}

/// Rounds of iteratively reweighted least squares from `start` (X, C): each round minimises
/// with the weights and scales of the round before, then the scales and the Cauchy weights are
/// computed afresh at the new fit. `weighted` starts from the start's own weights and scales
/// (a start already at a fit) instead of equal weights.
fn reweighted(
    frames: &Frames,
    start: (Isometry3<f64>, Isometry3<f64>),
    rounds: usize,
    weighted: Option<(f64, f64)>,
    minimiser: Minimiser,
) -> Reweighted {
    let (mut x, mut c) = start;
    let (mut scales, mut weights) = match weighted {
        Some(scales) => (scales, cauchy_weights(frames, &x, &c, scales)),
        None => (scales(frames, &x, &c), vec![1.0; frames.len()]),
    };
    let mut evaluations = 0;
    for _ in 0..rounds {
        let (fitted, used) = weighted_fit(frames, &weights, (x, c), scales, minimiser);
        (x, c) = fitted;
        evaluations += used;
        scales = self::scales(frames, &x, &c);
        weights = cauchy_weights(frames, &x, &c, scales);
    }
    Reweighted {
        x,
        constant: c,
        weights,
        scales,
        evaluations,
    }
}

/// One round of weighted minimisation from `start` (X, C) with fixed weights and scales; never
/// worse than the start. Returns the fit and the residual evaluations it took.
fn weighted_fit(
    frames: &Frames,
    weights: &[f64],
    start: (Isometry3<f64>, Isometry3<f64>),
    (rotation_scale, translation_scale): (f64, f64),
    minimiser: Minimiser,
) -> ((Isometry3<f64>, Isometry3<f64>), usize) {
    let problem = Problem {
        frames,
        weights,
        x0: start.0,
        c0: start.1,
        rotation_scale,
        translation_scale,
        params: SVector::zeros(),
    };
    let before = cost(&problem, &SVector::zeros());
    let (problem, evaluations, after) = match minimiser {
        Minimiser::LevenbergMarquardt => levenberg_marquardt(problem, before),
        Minimiser::GaussNewton => gauss_newton(problem, before),
    };
    let fitted = if after <= before {
        problem.transforms(&problem.params)
    } else {
        start
    };
    (fitted, evaluations)
}

/// Steps of a Levenberg-Marquardt round, at most (from a selection's X a round takes three to
/// five).
const MARQUARDT_STEPS: usize = 100;
/// The first damping, relative to JᵀJ's diagonal.
const MARQUARDT_DAMPING: f64 = 1e-3;

/// Levenberg-Marquardt on the normal equations (Nielsen's damping update, Marquardt's diagonal
/// scaling). With twelve parameters, JᵀJ (12 × 12) built frame by frame is far cheaper than
/// the QR factorisation of the 6n × 12 Jacobian that the `levenberg-marquardt` crate does at
/// every step: at 270 frames a fit took 28 ms with it. The residuals are divided by their
/// scales and the parameters are scaled corrections, so squaring J's condition costs
/// nothing measurable (noise-free frames still give X to 1e-9).
///
/// Both minimisers return the problem at its new parameters, the evaluations they took and
/// the cost there (`current` is the cost at the start).
fn levenberg_marquardt(mut problem: Problem<'_>, mut current: f64) -> (Problem<'_>, usize, f64) {
    let finite = |normal: &SMatrix<f64, 12, 12>, gradient: &SVector<f64, 12>| {
        normal.iter().all(|v| v.is_finite()) && gradient.iter().all(|v| v.is_finite())
    };
    let (mut normal, mut gradient, _) = problem.normal_equations(&problem.params);
    let mut evaluations = 1;
    if !finite(&normal, &gradient) {
        return (problem, evaluations, current);
    }
    let mut damping = MARQUARDT_DAMPING;
    let mut growth = 2.0;
    for _ in 0..MARQUARDT_STEPS {
        if !(current > 0.0 && damping.is_finite() && damping > 0.0) {
            break;
        }
        let mut damped = normal;
        for k in 0..12 {
            // A parameter no frame constrains keeps a floor, so the system stays definite.
            damped[(k, k)] += damping * normal[(k, k)].max(1e-12);
        }
        let Some(factor) = damped.cholesky() else {
            damping *= growth;
            growth *= 2.0;
            continue;
        };
        let step = factor.solve(&-gradient);
        if step.norm() <= 1e-12 * (1.0 + problem.params.norm()) {
            break;
        }
        let trial = problem.params + step;
        let trial_cost = cost(&problem, &trial);
        evaluations += 1;
        // The decrease the linear model predicts: -2 δ·g - δᵀ JᵀJ δ.
        let predicted = -2.0 * step.dot(&gradient) - step.dot(&(normal * step));
        let ratio = (current - trial_cost) / predicted;
        if !(trial_cost.is_finite() && trial_cost < current && ratio > 0.0) {
            damping *= growth;
            growth *= 2.0;
            continue;
        }
        let settled = current - trial_cost <= 1e-12 * current;
        problem.params = trial;
        current = trial_cost;
        if settled {
            break;
        }
        (normal, gradient, _) = problem.normal_equations(&problem.params);
        evaluations += 1;
        if !finite(&normal, &gradient) {
            break;
        }
        damping *= (1.0 - (2.0 * ratio - 1.0).powi(3)).max(1.0 / 3.0);
        growth = 2.0;
    }
    (problem, evaluations, current)
}

/// Damped Gauss-Newton: each step solved from the normal equations and taken only as far as it
/// lowers the cost (halved up to ten times), until the cost settles.
fn gauss_newton(mut problem: Problem<'_>, mut current: f64) -> (Problem<'_>, usize, f64) {
    let mut evaluations = 0;
    for _ in 0..GAUSS_NEWTON_STEPS {
        let (normal, gradient, _) = problem.normal_equations(&problem.params);
        evaluations += 1;
        if !(normal.iter().all(|v| v.is_finite()) && gradient.iter().all(|v| v.is_finite())) {
            break;
        }
        let Some(factor) = normal.cholesky() else {
            break;
        };
        let step = factor.solve(&-gradient);
        let mut length = 1.0;
        let accepted = loop {
            let trial = problem.params + step * length;
            let trial_cost = cost(&problem, &trial);
            evaluations += 1;
            if trial_cost.is_finite() && trial_cost <= current {
                break Some((trial, trial_cost));
            }
            length *= 0.5;
            if length < 1e-3 {
                break None;
            }
        };
        let Some((params, trial_cost)) = accepted else {
            break;
        };
        let settled = current - trial_cost <= 1e-10 * current.max(1e-300);
        problem.params = params;
        current = trial_cost;
        if settled {
            break;
        }
    }
    (problem, evaluations, current)
}

/// Reweighted rounds of a refit: the full fit's weights carry the first, its own the second.
const REFIT_ROUNDS: usize = 2;

/// X fitted again to other frames (a bootstrap resample of the fitted ones) the way the full
/// fit was, from the full fit's X, C and weights, with the scales and weights estimated again
/// on the resample (as the full fit estimated them on the recording), minimised by Gauss-Newton:
/// hundreds of resamples need it quick, and their optimum is close to the start.
pub fn refit(frames: &Frames, fit: &FrameFit) -> Option<Isometry3<f64>> {
    if frames.len() < 3 {
        return None;
    }
    Some(
        reweighted(
            frames,
            (fit.x, fit.constant),
            REFIT_ROUNDS,
            Some(fit.scales),
            Minimiser::GaussNewton,
        )
        .x,
    )
}

/// Sweeps of the symmetric eigen-decomposition before it gives up (a 12 × 12 matrix converges
/// in a few dozen).
const EIGEN_ITERATIONS: usize = 1_000;

/// An eigenvalue of the information this far below the largest leaves its direction
/// unconstrained.
const UNCONSTRAINED: f64 = 1e-12;

/// Standard deviations of X's parameters from the Gauss-Newton covariance σ² (JᵀWJ)⁻¹ at the
/// fit (the residuals are already divided by their scales, so σ is 1).
fn predicted_std(
    frames: &Frames,
    weights: &[f64],
    x: &Isometry3<f64>,
    c: &Isometry3<f64>,
    rotation_scale: f64,
    translation_scale: f64,
) -> ([f64; 3], [f64; 3]) {
    let problem = Problem {
        frames,
        weights,
        x0: *x,
        c0: *c,
        rotation_scale,
        translation_scale,
        params: SVector::zeros(),
    };
    let nothing = ([f64::NAN; 3], [f64::NAN; 3]);
    let (information, _, squares) = problem.normal_equations(&SVector::zeros());
    if !(information.iter().all(|v| v.is_finite()) && squares.is_finite()) {
        return nothing;
    }
    // Equilibrated to a unit diagonal first: the rotations are in radians over their noise and
    // the translations in units of theirs, so on noise-free frames (scales at their floors)
    // the rotations' information is 1e24 times the translations', and every translation would
    // look unconstrained beside it. The covariance is unchanged by the scaling.
    // A parameter no frame informs at all keeps a zero row, and is unconstrained below.
    let diagonal = information.diagonal();
    let unit = diagonal.map(|d| if d > 0.0 { 1.0 / d.sqrt() } else { 0.0 });
    let equilibrated: SMatrix<f64, 12, 12> =
        SMatrix::from_fn(|i, j| information[(i, j)] * unit[i] * unit[j]);
    // By eigenvalues rather than an inverse: motions about one axis leave directions of X that
    // no frame constrains (the translation along that axis), and their standard deviation is
    // infinite, not whatever an inverse of a nearly singular matrix gives.
    let Some(eigen) =
        nalgebra::SymmetricEigen::try_new(equilibrated, f64::EPSILON, EIGEN_ITERATIONS)
    else {
        return nothing;
    };
    let largest = eigen.eigenvalues.max();
    if largest.is_nan() || largest <= 0.0 {
        return nothing;
    }
    // The variance of a normalised residual, as the fit left them (1 for Gaussian noise at the
    // robust scales).
    let dof = (6.0 * frames.len() as f64 - 12.0).max(1.0);
    let variance = squares / dof;
    // X's parameters: rotation (radians) and translation (in units of the translation scale).
    let std = |k: usize| {
        if diagonal[k] <= 0.0 {
            return f64::INFINITY;
        }
        let mut sum = 0.0;
        for (i, &lambda) in eigen.eigenvalues.iter().enumerate() {
            let weight = eigen.eigenvectors[(k, i)].powi(2);
            if lambda <= UNCONSTRAINED * largest {
                if weight > UNCONSTRAINED.sqrt() {
                    return f64::INFINITY;
                }
                continue;
            }
            sum += weight / lambda;
        }
        (sum * variance).sqrt() * unit[k]
    };
    (
        [0, 1, 2].map(|k| std(k + 3) * translation_scale),
        [0, 1, 2].map(|k| std(k).to_degrees()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{SynthConfig, synthesize};

    fn problem_at<'a>(frames: &'a Frames, weights: &'a [f64], x: Isometry3<f64>) -> Problem<'a> {
        let c = fit_constant(frames, &x).unwrap();
        let (rotation_scale, translation_scale) = scales(frames, &x, &c);
        Problem {
            frames,
            weights,
            x0: x,
            c0: c,
            rotation_scale,
            translation_scale,
            params: SVector::zeros(),
        }
    }

    #[test]
    fn the_analytic_jacobian_is_the_numeric_one_near_the_fit() {
        let s = synthesize(&SynthConfig {
            frames: 40,
            ..SynthConfig::default()
        });
        let weights: Vec<f64> = (0..40).map(|k| 0.5 + 0.01 * k as f64).collect();
        // A start a little off, so that the residuals are those of a fit in progress.
        let start = s.x
            * Isometry3::from_parts(
                Translation3::new(0.3, -0.2, 0.1),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.002, -0.001, 0.0015)),
            );
        let mut problem = problem_at(&s.frames, &weights, start);
        problem.params = SVector::from_iterator((0..12).map(|k| 1e-3 * (k as f64 - 5.5)));
        let mut analytic = nalgebra::DMatrix::<f64>::zeros(6 * 40, 12);
        problem.for_each_block(&problem.params, 0..40, |k, block, _| {
            analytic.fixed_view_mut::<6, 12>(6 * k, 0).copy_from(block);
        });
        const STEP: f64 = 1e-6;
        for column in 0..12 {
            let (mut plus, mut minus) = (problem.params, problem.params);
            plus[column] += STEP;
            minus[column] -= STEP;
            let numeric =
                (problem.residual_vector(&plus) - problem.residual_vector(&minus)) / (2.0 * STEP);
            let difference = (analytic.column(column) - &numeric).norm();
            // Measured: translation columns within 1e-7, rotation columns within 0.5 % (the
            // logarithm's Jacobian taken as the identity; the residuals here are ~0.2°).
            assert!(
                difference <= 1e-2 * numeric.norm().max(1e-9),
                "column {column}: {difference} against {}",
                numeric.norm()
            );
        }
    }

    #[test]
    fn noise_free_frames_give_x_to_1e_9() {
        let s = synthesize(&SynthConfig {
            frames: 30,
            eye_rotation_noise_deg: 0.0,
            eye_translation_noise: 0.0,
            ..SynthConfig::default()
        });
        let start = s.x
            * Isometry3::from_parts(
                Translation3::new(2.0, -1.0, 3.0),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.01, -0.02, 0.015)),
            );
        let fit = fit_frames(&s.frames, &start).unwrap();
        assert!(fit.x.rotation.angle_to(&s.x.rotation) < 1e-9);
        assert!((fit.x.translation.vector - s.x.translation.vector).norm() < 1e-9 * 100.0);
        assert!((fit.constant.translation.vector - s.constant.translation.vector).norm() < 1e-7);
        assert_eq!(fit.inliers, 30);
    }

    #[test]
    fn the_fit_converges_in_few_steps_and_the_same_on_any_number_of_threads() {
        let s = synthesize(&SynthConfig {
            frames: 300,
            eye_rotation_noise_deg: 0.5,
            eye_translation_noise: 3.0,
            outlier_fraction: 0.03,
            ..SynthConfig::default()
        });
        let start = s.x
            * Isometry3::from_parts(
                Translation3::new(4.0, -2.0, 3.0),
                UnitQuaternion::from_scaled_axis(Vector3::new(0.02, -0.03, 0.01)),
            );
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| fit_frames(&s.frames, &start).unwrap())
        };
        let (one, three) = (on(1), on(3));
        assert_eq!(one.x, three.x);
        assert_eq!(one.evaluations, three.evaluations);
        // Measured: 26 (normal equations and costs, three rounds of about four steps each).
        assert!(one.evaluations <= 40, "{} evaluations", one.evaluations);
        // With the weights and scales fixed, the minimiser reaches the same optimum from the
        // truth as from the start far off: it, not the start, decides where a round ends.
        let c = fit_constant(&s.frames, &s.x).unwrap();
        let scales = scales(&s.frames, &s.x, &c);
        let weights = cauchy_weights(&s.frames, &s.x, &c, scales);
        let round = |x: Isometry3<f64>| {
            let c = fit_constant(&s.frames, &x).unwrap();
            let ((x, _), _) = weighted_fit(
                &s.frames,
                &weights,
                (x, c),
                scales,
                Minimiser::LevenbergMarquardt,
            );
            x
        };
        let (far, near) = (round(start), round(s.x));
        assert!(far.rotation.angle_to(&near.rotation) < 1e-9);
        assert!((far.translation.vector - near.translation.vector).norm() < 1e-7);
        // Measured 0.27° and 1.4 against the truth (0.5° and 3 of noise per frame, 3 % outliers).
        assert!(one.x.rotation.angle_to(&s.x.rotation).to_degrees() < 0.5);
        assert!((one.x.translation.vector - s.x.translation.vector).norm() < 3.0);
    }
}
