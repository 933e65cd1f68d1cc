//! Robust estimation of X: RANSAC over the selected motions with minimal sets of two motions
//! whose rotation axes are not parallel, inliers judged by the rotation and translation
//! residuals of `A X = X B`, and a final fit on the inliers.
//!
//! The default thresholds come from the data: the hand-eye invariants (see
//! [`crate::consistency`]) give the noise of rotation angles and screw pitches without knowing
//! X, and a residual of one motion carries about the same noise per component. After the best
//! hypothesis, the noise is re-estimated from its inliers' residuals and the inliers are chosen
//! again, so a poor first guess of the noise does not decide the result.

use nalgebra::Isometry3;
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::refine::residuals;
use super::{Solver, solve};
use crate::error::{Error, Result};
use crate::motion::{MotionPair, axis_angle};

/// The parameters of `--robust`; part of [`crate::config::Config`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RobustConfig {
    /// Whether RANSAC replaces the plain solve.
    pub enabled: bool,
    /// A fixed rotation threshold in degrees instead of the automatic one.
    pub rotation_threshold_deg: Option<f64>,
    /// A fixed translation threshold in the input's length unit instead of the automatic one.
    pub translation_threshold: Option<f64>,
    /// At most this many hypotheses (fewer when the inlier ratio allows).
    pub max_hypotheses: usize,
}

impl Default for RobustConfig {
    fn default() -> Self {
        RobustConfig {
            enabled: false,
            rotation_threshold_deg: None,
            translation_threshold: None,
            max_hypotheses: 1000,
        }
    }
}

/// Thresholds are this many standard deviations per component: |r|²/σ² of a 3-vector is χ²
/// with three degrees of freedom, which stays below 4² in 99.9% of cases.
const SIGMAS: f64 = 4.0;
/// Minimal-set axes closer than this give an ill-conditioned hypothesis.
const MIN_AXIS_ANGLE_DEG: f64 = 10.0;
/// Probability of drawing at least one all-inlier minimal set.
const CONFIDENCE: f64 = 0.999;
/// Rounds of re-estimating the noise from the inliers and choosing them again.
const ROUNDS: usize = 2;

/// The noise per residual component the thresholds start from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Rotation noise, radians.
    pub rotation: f64,
    /// Translation noise, length units.
    pub translation: f64,
}

/// What RANSAC found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Robust {
    /// Motions examined.
    pub motions: usize,
    /// Motions kept as inliers (the final fit uses these).
    pub inliers: usize,
    /// Hypotheses tried.
    pub hypotheses: usize,
    /// Rotation threshold of the final inlier choice, degrees.
    pub rotation_threshold_deg: f64,
    /// Translation threshold of the final inlier choice, length units.
    pub translation_threshold: f64,
    /// Frame pairs of the motions rejected as outliers.
    pub outliers: Vec<(u32, u32)>,
}

/// Inlier mask and truncated cost of X over the motions.
fn score(
    motions: &[MotionPair],
    x: &Isometry3<f64>,
    rotation_threshold: f64,
    translation_threshold: f64,
) -> (Vec<bool>, usize, f64) {
    let mut mask = Vec::with_capacity(motions.len());
    let (mut count, mut cost) = (0, 0.0);
    for m in motions {
        let (r, t) = residuals(m, x);
        let e =
            (r.norm() / rotation_threshold).powi(2) + (t.norm() / translation_threshold).powi(2);
        let inlier = r.norm() < rotation_threshold && t.norm() < translation_threshold;
        mask.push(inlier);
        count += usize::from(inlier);
        cost += e.min(2.0);
    }
    (mask, count, cost)
}

fn chosen(motions: &[MotionPair], mask: &[bool]) -> Vec<MotionPair> {
    motions
        .iter()
        .zip(mask)
        .filter(|(_, inlier)| **inlier)
        .map(|(m, _)| *m)
        .collect()
}

/// RANSAC with `solver` on the motions, sampling with `seed`; returns X fitted on the inliers,
/// the inliers, and the report. Fails when no minimal set gives a hypothesis or the inliers do
/// not determine X.
pub fn ransac(
    solver: Solver,
    motions: &[MotionPair],
    config: &RobustConfig,
    noise: Noise,
    seed: u64,
) -> Result<(Isometry3<f64>, Vec<MotionPair>, Robust)> {
    let n = motions.len();
    let axes: Vec<_> = motions
        .iter()
        .map(|m| axis_angle(&m.camera_j_from_camera_i.rotation).0)
        .collect();
    let mut rotation_threshold = config
        .rotation_threshold_deg
        .map_or(SIGMAS * noise.rotation, f64::to_radians);
    let mut translation_threshold = config
        .translation_threshold
        .unwrap_or(SIGMAS * noise.translation);
    // Floors keep noise-free data (noise estimates of zero) from rejecting every motion on
    // rounding errors.
    let length = motions
        .iter()
        .map(|m| m.gripper_j_from_gripper_i.translation.vector.norm())
        .sum::<f64>()
        / n.max(1) as f64;
    let (min_rotation, min_translation) = (1e-9, 1e-9 * length.max(f64::MIN_POSITIVE));
    rotation_threshold = rotation_threshold.max(min_rotation);
    translation_threshold = translation_threshold.max(min_translation);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let min_cos = MIN_AXIS_ANGLE_DEG.to_radians().cos();
    let mut best: Option<(usize, f64, Vec<bool>)> = None;
    let mut needed = config.max_hypotheses;
    let mut hypotheses = 0;
    let mut draws = 0;
    while hypotheses < needed && draws < 20 * config.max_hypotheses && n >= 2 {
        draws += 1;
        let pick = sample(&mut rng, n, 2);
        let (i, j) = (pick.index(0), pick.index(1));
        let (Some(ai), Some(aj)) = (axes.get(i), axes.get(j)) else {
            continue;
        };
        if ai.dot(aj).abs() > min_cos {
            continue;
        }
        let (Some(&mi), Some(&mj)) = (motions.get(i), motions.get(j)) else {
            continue;
        };
        let Ok(x) = solve(solver, &[mi, mj]) else {
            continue;
        };
        hypotheses += 1;
        let (mask, count, cost) = score(motions, &x, rotation_threshold, translation_threshold);
        let better = best
            .as_ref()
            .is_none_or(|(c, e, _)| count > *c || (count == *c && cost < *e));
        if better {
            let ratio = count as f64 / n as f64;
            let all_inliers = ratio * ratio;
            needed = if all_inliers >= 1.0 - 1e-12 {
                hypotheses
            } else {
                let k = (1.0 - CONFIDENCE).ln() / (1.0 - all_inliers).ln();
                (k.ceil() as usize).clamp(20, config.max_hypotheses)
            };
            best = Some((count, cost, mask));
        }
    }
    let Some((_, _, mut mask)) = best else {
        return Err(Error::Degenerate(format!(
            "RANSAC found no pair among {n} motions with rotation axes at least \
             {MIN_AXIS_ANGLE_DEG}° apart that gives a solution"
        )));
    };
    let mut x = fit(solver, motions, &mask)?;
    for _ in 0..ROUNDS {
        if config.rotation_threshold_deg.is_none() || config.translation_threshold.is_none() {
            let inliers = chosen(motions, &mask);
            let count = inliers.len().max(1) as f64;
            let (mut r2, mut t2) = (0.0, 0.0);
            for m in &inliers {
                let (r, t) = residuals(m, &x);
                r2 += r.norm_squared();
                t2 += t.norm_squared();
            }
            if config.rotation_threshold_deg.is_none() {
                rotation_threshold = (SIGMAS * (r2 / (3.0 * count)).sqrt()).max(min_rotation);
            }
            if config.translation_threshold.is_none() {
                translation_threshold = (SIGMAS * (t2 / (3.0 * count)).sqrt()).max(min_translation);
            }
        }
        mask = score(motions, &x, rotation_threshold, translation_threshold).0;
        x = fit(solver, motions, &mask)?;
    }
    let inliers = chosen(motions, &mask);
    let outliers = motions
        .iter()
        .zip(&mask)
        .filter(|(_, inlier)| !**inlier)
        .map(|(m, _)| m.frames)
        .collect();
    let report = Robust {
        motions: n,
        inliers: inliers.len(),
        hypotheses,
        rotation_threshold_deg: config
            .rotation_threshold_deg
            .unwrap_or(rotation_threshold.to_degrees()),
        translation_threshold,
        outliers,
    };
    Ok((x, inliers, report))
}

fn fit(solver: Solver, motions: &[MotionPair], mask: &[bool]) -> Result<Isometry3<f64>> {
    let inliers = chosen(motions, mask);
    solve(solver, &inliers).map_err(|e| {
        Error::Degenerate(format!(
            "the {} RANSAC inliers of {} motions do not determine X (thresholds set by \
             --inlier-rotation / --inlier-translation may be too tight; without them the data's \
             noise sets them): {e}",
            inliers.len(),
            motions.len()
        ))
    })
}
