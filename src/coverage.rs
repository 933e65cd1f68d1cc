//! Does the recording excite X enough? The spread of the rotation axes, the largest gap between
//! them, the rotation angles, and the conditioning of the solver's system, each with a verdict
//! in plain words and the direction that is missing.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use crate::motion::{MotionPair, Motions, Picked, Side};

/// Smallest scatter eigenvalue (of 1/3 for axes spread evenly) below which coverage is weak,
/// and below which it is poor.
const SPREAD_WEAK: f64 = 0.08;
const SPREAD_POOR: f64 = 0.02;
/// Largest eigenvalue above which the axes crowd around one direction.
const CONCENTRATED: f64 = 0.85;
/// Directions sampled to find the largest gap between axes.
const GAP_SAMPLES: usize = 800;
/// At most this many axes enter the gap search; more add nothing to a gap of a few degrees.
const GAP_AXES: usize = 2000;
/// Axes or angles per task of the sums over all candidates.
const CHUNK: usize = 65_536;

/// How good the excitation is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Axes spread over the sphere, rotations large enough.
    Good,
    /// X is determined but some direction is poorly excited.
    Weak,
    /// X is barely or not determined by these motions.
    Poor,
}

/// The coverage report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coverage {
    /// Whose axes were examined.
    pub side: Side,
    /// Motions examined (those left after pre-selection).
    pub motions: usize,
    /// Eigenvalues of the axes' scatter matrix Σ r rᵀ / n, largest first; they sum to 1 and are
    /// 1/3 each for axes spread evenly over the sphere.
    pub scatter_eigenvalues: [f64; 3],
    /// The eigenvectors, in the frame of the motions (the camera for eye axes).
    pub scatter_axes: [[f64; 3]; 3],
    /// The largest angle from any direction to its nearest axis (r and -r the same), degrees.
    pub largest_gap_deg: f64,
    /// The direction at the centre of that gap.
    pub gap_direction: [f64; 3],
    /// Rotation angles of all relative motions in 15° bins from 0° to 180°.
    pub angle_histogram: [usize; 12],
    /// Median rotation angle of the examined motions, degrees.
    pub median_angle_deg: f64,
    /// Singular values of the dual-quaternion system of the selected motions, largest first.
    pub singular_values: Vec<f64>,
    /// σ6 / σ1 of that system: how far it is from a third null direction.
    pub conditioning: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// What is wrong and what to do, in plain words.
    pub warnings: Vec<String>,
}

/// Reports on the motions left after pre-selection (`candidates`), all motions (`all`, for the
/// angle histogram) and the motions given to the solver (`selected`).
pub fn coverage(
    candidates: &Motions,
    all: &Motions,
    selected: &[MotionPair],
    side: Side,
) -> Coverage {
    coverage_with(
        candidates,
        angle_histogram(&all.angles),
        selected,
        None,
        side,
    )
}

/// How many of `angles` (radians) fall in each 15° bin from 0° to 180°: the coverage report's
/// histogram of all motions' rotation angles. Counted in fixed chunks on every core.
pub fn angle_histogram(angles: &[f64]) -> [usize; 12] {
    angles
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut histogram = [0usize; 12];
            for &angle in chunk {
                let bin = ((angle.to_degrees() / 15.0) as usize).min(11);
                if let Some(slot) = histogram.get_mut(bin) {
                    *slot += 1;
                }
            }
            histogram
        })
        .reduce(
            || [0usize; 12],
            |mut a, b| {
                for (a, b) in a.iter_mut().zip(b) {
                    *a += b;
                }
                a
            },
        )
}

/// [`coverage`] from the histogram of all motions' rotation angles ([`angle_histogram`], which
/// a data set computes once), with the singular values of the selected motions'
/// dual-quaternion system when the solver already has them
/// ([`crate::solve::solve_with_values`]).
pub fn coverage_with<'a>(
    candidates: impl Into<Picked<'a>>,
    angle_histogram: [usize; 12],
    selected: &[MotionPair],
    singular_values: Option<Vec<f64>>,
    side: Side,
) -> Coverage {
    // A million candidates at real-recording sizes: the sums run on every core without a copy
    // of the axes, in fixed chunks added in order (the same sums on any number of threads).
    let candidates: Picked = candidates.into();
    // Picked ones in chunks of the picked, so the sums are those of a copy of them.
    let (sum, count) = match candidates.parts() {
        (all, None) => {
            crate::stats::axis_scatter(&all.axes, CHUNK, |a| is_defined(a).then_some(*a))
        }
        (all, Some(indices)) => crate::stats::axis_scatter(indices, CHUNK, |&k| {
            all.axes.get(k).filter(|a| is_defined(a)).copied()
        }),
    };
    let scatter: Matrix3<f64> = sum / count.max(1) as f64;
    // Unit axes give a bounded scatter; a decomposition that still fails reports no coverage.
    let eigen = crate::numeric::eigen3(scatter, "axis scatter").unwrap_or(SymmetricEigen {
        eigenvectors: Matrix3::identity(),
        eigenvalues: Vector3::zeros(),
    });
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let scatter_eigenvalues = order.map(|k| eigen.eigenvalues[k].max(0.0));
    let scatter_axes = order.map(|k| {
        let v = eigen.eigenvectors.column(k);
        [v[0], v[1], v[2]]
    });
    let (largest_gap_deg, gap_direction) = largest_gap(&gap_sample(&candidates, count));
    // Without a copy of a million angles, as the consistency filter's medians; of a whole set,
    // its whole column of angles, as before.
    let median_angle = match candidates.parts() {
        (all, None) => crate::stats::median_f64(all.angles.len(), |k| all.angles.get(k).copied()),
        (all, Some(indices)) => crate::stats::median_f64(indices.len(), |i| {
            indices.get(i).and_then(|&k| all.angles.get(k)).copied()
        }),
    };
    let median_angle_deg = median_angle.map_or(0.0, f64::to_degrees);
    let singular_values = singular_values.unwrap_or_else(|| system_singular_values(selected));
    let conditioning = match (singular_values.first(), singular_values.get(5)) {
        (Some(&first), Some(&sixth)) if first > 0.0 => sixth / first,
        _ => 0.0,
    };
    let frame = match side {
        Side::Eye => "camera",
        Side::Hand => "gripper",
    };
    let mut warnings = Vec::new();
    let [l1, _, l3] = scatter_eigenvalues;
    let mut verdict = Verdict::Good;
    if count < 2 {
        verdict = Verdict::Poor;
        warnings
            .push("fewer than two motions with a defined rotation axis: record rotations".into());
    } else if l1 > CONCENTRATED {
        verdict = Verdict::Poor;
        warnings.push(format!(
            "rotations are mostly about the {frame}'s {} ({:.0}% of the axis spread): tilt it about the other two axes too",
            describe(&Vector3::from(scatter_axes[0])),
            100.0 * l1
        ));
    } else if l3 < SPREAD_WEAK {
        verdict = if l3 < SPREAD_POOR {
            Verdict::Poor
        } else {
            Verdict::Weak
        };
        warnings.push(format!(
            "hardly any rotation about the {frame}'s {} (smallest axis spread {:.3}, 0.333 when even): rotate about it too",
            describe(&Vector3::from(scatter_axes[2])),
            l3
        ));
    }
    if largest_gap_deg > 45.0 && verdict != Verdict::Poor {
        warnings.push(format!(
            "no rotation axis within {largest_gap_deg:.0}° of the {frame}'s {}: rotations about it would fill the gap",
            describe(&gap_direction)
        ));
    }
    if median_angle_deg < 20.0 && median_angle.is_some() {
        verdict = verdict.max_severity(Verdict::Weak);
        warnings.push(format!(
            "rotations are small (median {median_angle_deg:.0}° after pre-selection): larger rotations, towards 90°, lower the error"
        ));
    }
    if singular_values.len() == 8 && conditioning < 1e-3 {
        verdict = verdict.max_severity(Verdict::Poor);
        warnings.push(format!(
            "the solver's system is close to a third null direction (σ6/σ1 = {conditioning:.1e}): X is poorly determined"
        ));
    }
    Coverage {
        side,
        motions: candidates.len(),
        scatter_eigenvalues,
        scatter_axes,
        largest_gap_deg,
        gap_direction: [gap_direction.x, gap_direction.y, gap_direction.z],
        angle_histogram,
        median_angle_deg,
        singular_values,
        conditioning,
        verdict,
        warnings,
    }
}

impl Verdict {
    fn max_severity(self, other: Verdict) -> Verdict {
        match (self, other) {
            (Verdict::Poor, _) | (_, Verdict::Poor) => Verdict::Poor,
            (Verdict::Weak, _) | (_, Verdict::Weak) => Verdict::Weak,
            _ => Verdict::Good,
        }
    }

    /// One word for the summary.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Good => "good",
            Verdict::Weak => "weak",
            Verdict::Poor => "poor",
        }
    }
}

/// "z axis", or "axis (0.71, 0.71, 0.00)" when no coordinate axis is within 20°.
fn describe(v: &Vector3<f64>) -> String {
    let names = ["x", "y", "z"];
    let (k, largest) = v
        .iter()
        .enumerate()
        .map(|(k, c)| (k, c.abs()))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    if largest > 20f64.to_radians().cos() {
        format!("{} axis", names.get(k).copied().unwrap_or("?"))
    } else {
        format!("axis ({:.2}, {:.2}, {:.2})", v.x, v.y, v.z)
    }
}

/// Whether a motion has a rotation axis: the identity's is zero.
fn is_defined(axis: &Vector3<f64>) -> bool {
    axis.norm() > 0.5
}

/// The axes the gap is looked for among: at most about `GAP_AXES` of the candidates' defined
/// axes (`defined` of them), evenly strided.
fn gap_sample(candidates: &Picked, defined: usize) -> Vec<Vector3<f64>> {
    let step = defined.div_ceil(GAP_AXES).max(1);
    if defined == candidates.len() {
        // Every axis defined (as pre-selection leaves them): the strided ones are read where
        // they are, not found by walking a million axes on one core (3 ms at 1,500 frames).
        return (0..candidates.len())
            .step_by(step)
            .filter_map(|k| candidates.axis(k).copied())
            .collect();
    }
    candidates
        .axes()
        .filter(|a| is_defined(a))
        .step_by(step)
        .copied()
        .collect()
}

/// The largest angle between a direction and its nearest axis, over directions spread evenly on
/// the sphere (a Fibonacci lattice), and the direction where it occurs.
fn largest_gap(axes: &[Vector3<f64>]) -> (f64, Vector3<f64>) {
    if axes.is_empty() {
        return (90.0, Vector3::z());
    }
    let step = axes.len().div_ceil(GAP_AXES).max(1);
    let sample: Vec<&Vector3<f64>> = axes.iter().step_by(step).collect();
    // The nearest of ±a in Euclidean distance is the axis of largest |a·d|: a k-d tree of both
    // finds it without trying every axis for every direction.
    let entries: Vec<[f64; 3]> = sample
        .iter()
        .flat_map(|a| [[a.x, a.y, a.z], [-a.x, -a.y, -a.z]])
        .collect();
    let tree = ImmutableKdTree::new_from_slice(&entries).ok();
    let mut worst = (0.0f64, Vector3::z());
    for d in gap_directions() {
        let found = tree.as_ref().and_then(|tree| {
            let item = tree
                .query(&[d.x, d.y, d.z])
                .nearest_one::<SquaredEuclidean<f64>>()
                .execute()
                .item;
            sample.get(item as usize / 2)
        });
        let nearest = match found {
            Some(a) => a.dot(&d).abs(),
            None => sample
                .iter()
                .map(|a| a.dot(&d).abs())
                .fold(0.0f64, f64::max),
        };
        let gap = nearest.min(1.0).acos().to_degrees();
        if gap > worst.0 {
            worst = (gap, d);
        }
    }
    worst
}

/// The directions the largest gap is looked for in: a Fibonacci lattice over the upper
/// hemisphere only, as r and -r are the same axis.
fn gap_directions() -> impl Iterator<Item = Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..GAP_SAMPLES).map(move |k| {
        let z = 1.0 - (k as f64 + 0.5) / GAP_SAMPLES as f64;
        let radius = (1.0 - z * z).max(0.0).sqrt();
        let theta = golden * k as f64;
        Vector3::new(radius * theta.cos(), radius * theta.sin(), z)
    })
}

/// Singular values of Daniilidis' 6n×8 system for the selected motions, largest first.
fn system_singular_values(selected: &[MotionPair]) -> Vec<f64> {
    if selected.len() < 2 {
        return Vec::new();
    }
    crate::solve::dual_quaternion_singular_values(selected)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gap by trying every axis for every direction, as the tree must find it.
    fn brute_gap(axes: &[Vector3<f64>]) -> f64 {
        gap_directions()
            .map(|d| {
                let nearest = axes.iter().map(|a| a.dot(&d).abs()).fold(0.0, f64::max);
                nearest.min(1.0).acos().to_degrees()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_gap_sample_is_every_nth_defined_axis() {
        use crate::synth::{SynthConfig, synthesize};
        let frames = synthesize(&SynthConfig {
            frames: 120,
            seed: 2,
            ..SynthConfig::default()
        })
        .frames;
        let mut motions = Motions::all(&frames, Side::Eye);
        let walk = |motions: &Motions| -> Vec<Vector3<f64>> {
            let defined: Vec<Vector3<f64>> = (motions.axes.iter())
                .filter(|a| is_defined(a))
                .copied()
                .collect();
            let step = defined.len().div_ceil(GAP_AXES);
            defined.into_iter().step_by(step).collect()
        };
        // 7,140 motions, every axis defined: every fourth, from the first.
        assert_eq!(motions.len(), 7140);
        assert!(motions.axes.iter().all(|a| a.norm() > 0.5));
        let all = gap_sample(&(&motions).into(), motions.len());
        assert_eq!(all.len(), 1785);
        assert_eq!(all, walk(&motions));
        assert_eq!(all[1], motions.axes[4]);
        // Two without an axis: the ranks skip them (ranks 0-4 are motions 0, 2, 3, 4, 5).
        motions.axes[1] = Vector3::zeros();
        motions.axes[6] = Vector3::zeros();
        let some = gap_sample(&(&motions).into(), motions.len() - 2);
        assert_eq!(some, walk(&motions));
        assert_eq!(some[1], motions.axes[5]);
    }

    #[test]
    fn the_tree_finds_the_gap_of_the_brute_force_search() {
        // A band of axes around the equator, one cluster near z, and axes pointing down (the
        // tree holds ±a, so -z counts as z).
        let mut axes = Vec::new();
        for k in 0..300 {
            let t = k as f64 * 0.021;
            axes.push(Vector3::new(t.cos(), t.sin(), 0.1 * (3.0 * t).sin()).normalize());
        }
        for k in 0..40 {
            let t = k as f64 * 0.3;
            axes.push(Vector3::new(0.05 * t.cos(), 0.05 * t.sin(), -1.0).normalize());
        }
        let (gap, direction) = largest_gap(&axes);
        assert!((gap - brute_gap(&axes)).abs() < 1e-9, "{gap}");
        assert!(gap > 20.0 && gap < 70.0, "{gap}");
        assert!((direction.norm() - 1.0).abs() < 1e-12);
        assert_eq!(largest_gap(&[Vector3::z()]).0, brute_gap(&[Vector3::z()]));
        assert!((largest_gap(&[Vector3::z()]).0 - 90.0).abs() < 0.1);
    }
}
