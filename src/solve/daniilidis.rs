//! Daniilidis' dual-quaternion solver (IJRR 1999), the one the paper uses.
//!
//! Each motion gives six linear equations in the eight coefficients of X's unit dual
//! quaternion; X lies in the two-dimensional null space of the stacked 6n×8 matrix, where the
//! two unit-norm constraints pick it out by a quadratic.
//!
//! The rows of a motion weigh its rotation (unit quaternions) against its translation (dual
//! parts, in length units), so the system is not invariant to the length unit: in millimetres
//! the translations swamp the rotations, and a reading whose motions translate far (inverted
//! hand poses, a base far from the gripper) gets a rotation bent by translation noise. The
//! translations are therefore divided by their median length before the system is built, and
//! X's translation multiplied back: the same X in any unit, and exact data still solved exactly.

use nalgebra::{
    DMatrix, Isometry3, Quaternion, SVector, Translation3, UnitDualQuaternion, UnitQuaternion,
};

use rayon::prelude::*;

use super::skew;
use crate::error::{Error, Result};
use crate::motion::MotionPair;

/// Real and dual parts of a motion's unit dual quaternion, signed so that the scalar of the
/// real part is non-negative.
fn aligned(motion: &nalgebra::Isometry3<f64>) -> (Quaternion<f64>, Quaternion<f64>) {
    let dq = UnitDualQuaternion::from_isometry(motion);
    let (real, dual) = (dq.as_ref().real, dq.as_ref().dual);
    if real.w < 0.0 {
        (-real, -dual)
    } else {
        (real, dual)
    }
}

/// Motions per block when the system is reduced: 6,000 rows of 8 columns at a time.
const BLOCK: usize = 1000;

/// A matrix with the singular values and right singular vectors of the stacked 6n×8 system
/// whose null space holds X's dual quaternion: the system itself for up to [`BLOCK`] motions,
/// else its 8×8 triangular factor R, reduced block by block (QR of R stacked on the next
/// block), so that a million motions need 8×8 numbers rather than 48 million and no accuracy
/// is lost to forming normal equations.
pub(crate) fn system(motions: &[MotionPair]) -> DMatrix<f64> {
    system_scaled(motions, 1.0 / length_scale(motions))
}

/// The median translation length of the motions' hand and eye sides: the unit the system is
/// built in (1 when every motion is a pure rotation).
fn length_scale(motions: &[MotionPair]) -> f64 {
    let mut lengths: Vec<f64> = motions
        .iter()
        .flat_map(|m| {
            [
                m.gripper_j_from_gripper_i.translation.vector.norm(),
                m.camera_j_from_camera_i.translation.vector.norm(),
            ]
        })
        .filter(|l| l.is_finite() && *l > 0.0)
        .collect();
    if lengths.is_empty() {
        return 1.0;
    }
    let middle = lengths.len() / 2;
    *lengths.select_nth_unstable_by(middle, f64::total_cmp).1
}

/// Blocks per group of the reduction: groups are reduced on every core, each to its own R, and
/// the groups' factors then in order. The groups depend only on the number of motions, so the
/// result is the same on any number of threads.
const GROUP: usize = 16;

/// [`system`] with translations multiplied by `scale`.
fn system_scaled(motions: &[MotionPair], scale: f64) -> DMatrix<f64> {
    if motions.len() <= BLOCK {
        return stacked(motions, scale);
    }
    let reduce = |r: DMatrix<f64>, rows: DMatrix<f64>| {
        let mut both = DMatrix::<f64>::zeros(r.nrows() + rows.nrows(), 8);
        both.rows_mut(0, r.nrows()).copy_from(&r);
        both.rows_mut(r.nrows(), rows.nrows()).copy_from(&rows);
        both.qr().r()
    };
    let groups: Vec<DMatrix<f64>> = motions
        .par_chunks(BLOCK * GROUP)
        .map(|group| {
            group
                .chunks(BLOCK)
                .fold(DMatrix::<f64>::zeros(0, 8), |r, block| {
                    reduce(r, stacked(block, scale))
                })
        })
        .collect();
    groups.into_iter().fold(DMatrix::<f64>::zeros(0, 8), reduce)
}

/// The stacked 6n×8 system of the motions, translations multiplied by `scale` (a dual part is
/// linear in the translation).
fn stacked(motions: &[MotionPair], scale: f64) -> DMatrix<f64> {
    let mut system = DMatrix::<f64>::zeros(6 * motions.len(), 8);
    for (k, m) in motions.iter().enumerate() {
        let (a, a_dual) = aligned(&m.gripper_j_from_gripper_i);
        let (b, b_dual) = aligned(&m.camera_j_from_camera_i);
        let (a, a_dual, b, b_dual) = (
            a.imag(),
            a_dual.imag() * scale,
            b.imag(),
            b_dual.imag() * scale,
        );
        let row = 6 * k;
        system.fixed_view_mut::<3, 1>(row, 0).copy_from(&(a - b));
        system
            .fixed_view_mut::<3, 3>(row, 1)
            .copy_from(&skew(&(a + b)));
        system
            .fixed_view_mut::<3, 1>(row + 3, 0)
            .copy_from(&(a_dual - b_dual));
        system
            .fixed_view_mut::<3, 3>(row + 3, 1)
            .copy_from(&skew(&(a_dual + b_dual)));
        system
            .fixed_view_mut::<3, 1>(row + 3, 4)
            .copy_from(&(a - b));
        system
            .fixed_view_mut::<3, 3>(row + 3, 5)
            .copy_from(&skew(&(a + b)));
    }
    system
}

#[cfg(test)]
fn solve(motions: &[MotionPair]) -> Result<Isometry3<f64>> {
    solve_with_values(motions).map(|(x, _)| x)
}

/// X, and the system's singular values largest first.
pub(super) fn solve_with_values(motions: &[MotionPair]) -> Result<(Isometry3<f64>, Vec<f64>)> {
    let n = motions.len();
    let length = length_scale(motions);
    let system = system_scaled(motions, 1.0 / length);
    let svd = crate::numeric::svd(system, false, true, "SVD of the dual-quaternion system")?;
    let Some(v_t) = svd.v_t else {
        return Err(Error::Degenerate(
            "the SVD of the dual-quaternion system failed".into(),
        ));
    };
    let sigma = &svd.singular_values;
    if v_t.nrows() < 8 || sigma.len() < 8 {
        return Err(Error::Degenerate(format!(
            "{n} motion(s) give fewer than 8 equations for the 8 dual-quaternion unknowns"
        )));
    }
    // Noise lifts σ7 and σ8 off zero; a third small value means a larger null space.
    if sigma[5] <= 1e-10 * sigma[0] {
        return Err(Error::Degenerate(format!(
            "the null space of the dual-quaternion system is more than two-dimensional \
             (singular values σ6 = {:.3e}, σ1 = {:.3e}): the motions do not determine X",
            sigma[5], sigma[0]
        )));
    }
    let v7: SVector<f64, 8> = v_t.row(6).transpose().fixed_rows::<8>(0).into_owned();
    let v8: SVector<f64, 8> = v_t.row(7).transpose().fixed_rows::<8>(0).into_owned();
    let (u1, w1) = (v7.fixed_rows::<4>(0), v7.fixed_rows::<4>(4));
    let (u2, w2) = (v8.fixed_rows::<4>(0), v8.fixed_rows::<4>(4));
    // X = l1 v7 + l2 v8 must satisfy |real|² = 1 and real·dual = 0 (Daniilidis eqs. 34, 35).
    let orthogonality = [u1.dot(&w1), u1.dot(&w2) + u2.dot(&w1), u2.dot(&w2)];
    let real_norm = |l1: f64, l2: f64| (l1 * u1 + l2 * u2).norm_squared() / (l1 * l1 + l2 * l2);
    let best = quadratic_directions(orthogonality)
        .into_iter()
        .filter(|&(l1, l2)| l1 * l1 + l2 * l2 > 0.0)
        .max_by(|&(a1, a2), &(b1, b2)| real_norm(a1, a2).total_cmp(&real_norm(b1, b2)));
    let Some((l1, l2)) = best else {
        return Err(Error::Degenerate(
            "the dual-quaternion constraints have no solution in the null space".into(),
        ));
    };
    let x = l1 * v7 + l2 * v8;
    let real = Quaternion::new(x[0], x[1], x[2], x[3]);
    let dual = Quaternion::new(x[4], x[5], x[6], x[7]);
    let scale = real.norm();
    if scale.is_nan() || scale <= 1e-12 {
        return Err(Error::Degenerate(
            "the dual-quaternion solution has no rotation part".into(),
        ));
    }
    // ±(real, dual) are the same transform; w ≥ 0 makes the printed quaternion canonical.
    let sign = if real.w < 0.0 { -1.0 } else { 1.0 };
    let (real, dual) = (real * (sign / scale), dual * (sign / scale));
    // t = 2 q_dual q_real*, the inverse of nalgebra's dual = ½ t q_real; back in the input's unit.
    let translation = (dual * real.conjugate() * 2.0).imag() * length;
    let mut values: Vec<f64> = sigma.iter().copied().collect();
    values.sort_by(|a, b| b.total_cmp(a));
    Ok((
        Isometry3::from_parts(
            Translation3::from(translation),
            UnitQuaternion::from_quaternion(real),
        ),
        values,
    ))
}

/// Directions (l1, l2) solving a·l1² + b·l1·l2 + c·l2² = 0; the discriminant is clamped at zero
/// because noise can push a double root slightly complex. The roots are taken in the stable
/// homogeneous form (q, a) and (c, q) with q = −(b + sign(b)·√Δ)/2, never divided: when a and
/// c both vanish (pure rotations, no translation at all) a quotient would be 0/0.
fn quadratic_directions([a, b, c]: [f64; 3]) -> Vec<(f64, f64)> {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if scale == 0.0 || !scale.is_finite() {
        return vec![(1.0, 0.0), (0.0, 1.0)];
    }
    let (a, b, c) = (a / scale, b / scale, c / scale);
    let root = (b * b - 4.0 * a * c).max(0.0).sqrt();
    let q = -0.5 * (b + b.signum() * root);
    let directions: Vec<(f64, f64)> = [(q, a), (c, q)]
        .into_iter()
        .filter(|&(l1, l2)| l1.is_finite() && l2.is_finite() && l1 * l1 + l2 * l2 > 1e-30)
        .collect();
    if directions.is_empty() {
        vec![(1.0, 0.0), (0.0, 1.0)]
    } else {
        directions
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{SynthConfig, synthesize};

    #[test]
    fn the_reduced_system_keeps_the_singular_values_and_the_solution() {
        let synthetic = synthesize(&SynthConfig {
            frames: 200,
            ..SynthConfig::default()
        });
        let motions: Vec<MotionPair> = (0..200)
            .flat_map(|i| (i + 1..200).map(move |j| (i, j)))
            .filter_map(|(i, j)| MotionPair::between(&synthetic.frames, i, j))
            .collect();
        // More than one group of blocks, the last of them partial.
        assert!(motions.len() > BLOCK * GROUP && !motions.len().is_multiple_of(BLOCK * GROUP));
        let (full, reduced) = (stacked(&motions, 1.0), system_scaled(&motions, 1.0));
        // The groups are fixed: the same factor, to the bit, on any number of threads.
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            assert_eq!(pool.install(|| system_scaled(&motions, 1.0)), reduced);
        }
        assert_eq!((reduced.nrows(), reduced.ncols()), (8, 8));
        let values = |m: &DMatrix<f64>| {
            let mut v: Vec<f64> = m.singular_values().iter().copied().collect();
            v.sort_by(|a, b| b.total_cmp(a));
            v
        };
        let (a, b) = (values(&full), values(&reduced));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-9 * a[0], "{a:?} vs {b:?}");
        }
        // The singular values the solver reports are the system's, as the coverage report
        // computes them without a solver.
        let (x, reported) = solve_with_values(&motions).unwrap();
        let own = values(&system(&motions));
        assert_eq!(reported.len(), 8);
        for (x, y) in reported.iter().zip(&own) {
            assert!((x - y).abs() <= 1e-12 * own[0], "{reported:?} vs {own:?}");
        }
        // The same X as from the full system, solved the way it was before the reduction.
        let truth = synthetic.x;
        assert!(x.rotation.angle_to(&truth.rotation) < 1e-3);
    }

    #[test]
    fn the_solution_is_the_same_in_any_length_unit() {
        let synthetic = synthesize(&SynthConfig {
            frames: 40,
            ..SynthConfig::default()
        });
        let motions: Vec<MotionPair> = (0..40)
            .flat_map(|i| (i + 1..40).map(move |j| (i, j)))
            .filter_map(|(i, j)| MotionPair::between(&synthetic.frames, i, j))
            .collect();
        let in_metres: Vec<MotionPair> = motions
            .iter()
            .map(|m| {
                let mut m = *m;
                m.gripper_j_from_gripper_i.translation.vector *= 1e-3;
                m.camera_j_from_camera_i.translation.vector *= 1e-3;
                m
            })
            .collect();
        let (mm, m) = (solve(&motions).unwrap(), solve(&in_metres).unwrap());
        assert!(mm.rotation.angle_to(&m.rotation) < 1e-12);
        let t = mm.translation.vector;
        assert!((m.translation.vector * 1e3 - t).norm() < 1e-9 * t.norm());
    }

    #[test]
    fn inverted_readings_fit_as_well_as_the_right_one() {
        // Inverting both hand and eye poses turns H X E = C into H⁻¹ C E⁻¹ = X: the same
        // equations with X and C swapped. Unnormalised, the millimetre translations of the
        // inverted hand poses bent its rotation by degrees.
        let synthetic = synthesize(&SynthConfig {
            frames: 60,
            ..SynthConfig::default()
        });
        let residual = |frames: &crate::pose::Frames| {
            let motions: Vec<MotionPair> = (0..60)
                .flat_map(|i| (i + 1..60).map(move |j| (i, j)))
                .filter_map(|(i, j)| MotionPair::between(frames, i, j))
                .filter(|m| m.camera_j_from_camera_i.rotation.angle() > 0.2)
                .collect();
            let x = solve(&motions).unwrap();
            let mut r: Vec<f64> = motions
                .iter()
                .map(|m| crate::solve::refine::residuals(m, &x).0.norm())
                .collect();
            r.sort_by(f64::total_cmp);
            r[r.len() / 2].to_degrees()
        };
        let inverted = crate::pose::Frames::new(
            synthetic
                .frames
                .base_from_gripper
                .iter()
                .map(|p| p.inverse())
                .collect(),
            synthetic
                .frames
                .camera_from_target
                .iter()
                .map(|p| p.inverse())
                .collect(),
        );
        let (right, swapped) = (residual(&synthetic.frames), residual(&inverted));
        assert!(
            right < 0.3 && (swapped / right - 1.0).abs() < 0.1,
            "{right}° {swapped}°"
        );
    }
}
