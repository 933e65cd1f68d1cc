//! The LBG vector quantizer (Linde, Buzo and Gray 1980, the paper's reference [7]) for unit
//! rotation axes: grow the codebook by splitting, refine it by Lloyd iterations.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How axes are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// The paper's: axes flipped onto z ≥ 0, squared Euclidean distance, codevectors are means.
    #[default]
    Hemisphere,
    /// r and -r are one axis: distance 1-|r·c|, codevectors are the principal eigenvector of
    /// their cell's scatter matrix; axes near z = 0 are not split in two.
    Axial,
}

impl Metric {
    /// Distance of axis `x` to codevector `c`.
    pub fn distance(self, x: &Vector3<f64>, c: &Vector3<f64>) -> f64 {
        match self {
            Metric::Hemisphere => (x - c).norm_squared(),
            Metric::Axial => 1.0 - x.dot(c).abs(),
        }
    }

    /// The points as this metric clusters them: flipped onto z ≥ 0 for the hemisphere.
    pub fn prepare(self, axes: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        match self {
            Metric::Hemisphere => axes
                .iter()
                .map(|a| if a.z < 0.0 { -a } else { *a })
                .collect(),
            Metric::Axial => axes.to_vec(),
        }
    }
}

/// Parameters of the LBG algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LbgConfig {
    /// Lloyd iterations stop when the relative decrease of distortion falls below this.
    pub threshold: f64,
    /// Size of the random displacement that splits a codevector in two.
    pub perturbation: f64,
    /// At most this many Lloyd iterations after each split.
    pub max_iterations: usize,
}

impl Default for LbgConfig {
    fn default() -> Self {
        LbgConfig {
            threshold: 1e-3,
            perturbation: 1e-3,
            max_iterations: 100,
        }
    }
}

/// A trained codebook and the partition of the points it induces.
#[derive(Debug, Clone, PartialEq)]
pub struct Codebook {
    /// The codevectors.
    pub vectors: Vec<Vector3<f64>>,
    /// For each point, the index of its nearest codevector.
    pub assignment: Vec<u32>,
    /// For each point, its distance to that codevector.
    pub distances: Vec<f64>,
    /// Total Lloyd iterations run.
    pub iterations: usize,
}

impl Codebook {
    /// Mean distance of the points to their codevectors.
    pub fn mean_distortion(&self) -> f64 {
        self.distances.iter().sum::<f64>() / self.distances.len().max(1) as f64
    }
}

/// Trains a codebook of `size` vectors on `points` (already prepared for the metric).
///
/// The codebook starts as the centroid of all points and doubles by splitting each codevector
/// with a small random displacement; when doubling would overshoot `size`, only the cells of
/// highest distortion are split. After each split, Lloyd iterations run until the relative
/// change of distortion drops below the threshold; an empty cell is re-seeded with the point
/// furthest from its codevector in the cell of highest distortion.
pub fn lbg(
    points: &[Vector3<f64>],
    size: usize,
    metric: Metric,
    config: &LbgConfig,
    rng: &mut ChaCha8Rng,
) -> Codebook {
    let size = size.min(points.len()).max(1);
    let mut vectors = vec![centroid(points, metric, None)];
    let (mut assignment, mut distances) = assign(points, &vectors, metric);
    let mut iterations = 0;
    while vectors.len() < size && !points.is_empty() {
        let split_count = vectors.len().min(size - vectors.len());
        let cell_distortion = cell_sums(&assignment, &distances, vectors.len());
        let mut order: Vec<usize> = (0..vectors.len()).collect();
        order.sort_by(|&a, &b| {
            cell_distortion[b]
                .total_cmp(&cell_distortion[a])
                .then(a.cmp(&b))
        });
        for &cell in order.iter().take(split_count) {
            let offset = random_unit(rng) * config.perturbation;
            let base = vectors[cell];
            vectors[cell] = metric_normalize(base + offset, metric);
            vectors.push(metric_normalize(base - offset, metric));
        }
        let mut previous = f64::INFINITY;
        for _ in 0..config.max_iterations.max(1) {
            (assignment, distances) = assign(points, &vectors, metric);
            iterations += 1;
            let total: f64 = distances.iter().sum();
            let converged = total <= 0.0
                || (previous.is_finite() && (previous - total) <= config.threshold * total);
            if converged {
                break;
            }
            previous = total;
            update(points, &assignment, &distances, &mut vectors, metric);
        }
    }
    Codebook {
        vectors,
        assignment,
        distances,
        iterations,
    }
}

fn metric_normalize(v: Vector3<f64>, metric: Metric) -> Vector3<f64> {
    match metric {
        Metric::Hemisphere => v,
        Metric::Axial => v.try_normalize(0.0).unwrap_or(Vector3::z()),
    }
}

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

/// Nearest codevector of every point and its distance.
fn assign(
    points: &[Vector3<f64>],
    vectors: &[Vector3<f64>],
    metric: Metric,
) -> (Vec<u32>, Vec<f64>) {
    points
        .par_iter()
        .with_min_len(256)
        .map(|x| nearest(x, vectors, metric))
        .unzip()
}

/// The nearest codevector by brute force; ties go to the lower index.
pub(super) fn nearest(x: &Vector3<f64>, vectors: &[Vector3<f64>], metric: Metric) -> (u32, f64) {
    let mut best = (0u32, f64::INFINITY);
    for (k, c) in vectors.iter().enumerate() {
        let d = metric.distance(x, c);
        if d < best.1 {
            best = (k as u32, d);
        }
    }
    best
}

fn cell_sums(assignment: &[u32], distances: &[f64], cells: usize) -> Vec<f64> {
    let mut sums = vec![0.0; cells];
    for (&a, &d) in assignment.iter().zip(distances) {
        if let Some(s) = sums.get_mut(a as usize) {
            *s += d;
        }
    }
    sums
}

/// Moves each codevector to its cell's centroid and re-seeds empty cells.
fn update(
    points: &[Vector3<f64>],
    assignment: &[u32],
    distances: &[f64],
    vectors: &mut [Vector3<f64>],
    metric: Metric,
) {
    let k = vectors.len();
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); k];
    for (p, &a) in assignment.iter().enumerate() {
        if let Some(m) = members.get_mut(a as usize) {
            m.push(p as u32);
        }
    }
    let new: Vec<Option<Vector3<f64>>> = members
        .par_iter()
        .zip(vectors.par_iter())
        .map(|(m, previous)| {
            (!m.is_empty()).then(|| {
                let cell: Vec<Vector3<f64>> = m.iter().map(|&p| points[p as usize]).collect();
                centroid(&cell, metric, Some(previous))
            })
        })
        .collect();
    let mut sums = cell_sums(assignment, distances, k);
    for (cell, v) in new.into_iter().enumerate() {
        match v {
            Some(v) => vectors[cell] = v,
            None => {
                // Re-seed with the worst-fitting point of the worst cell, so no cell stays empty
                // while another one holds distinct points.
                let donor = (0..k).max_by(|&a, &b| sums[a].total_cmp(&sums[b]).then(b.cmp(&a)));
                let Some(donor) = donor.filter(|&d| sums[d] > 0.0) else {
                    continue;
                };
                let worst = members[donor]
                    .iter()
                    .copied()
                    .max_by(|&a, &b| distances[a as usize].total_cmp(&distances[b as usize]));
                if let Some(p) = worst {
                    vectors[cell] = points[p as usize];
                    sums[donor] -= distances[p as usize];
                    members[donor].retain(|&q| q != p);
                }
            }
        }
    }
}

/// The codevector of a set of points: their mean for the hemisphere metric, the principal
/// eigenvector of their scatter matrix (signed like `previous`) for the axial one.
fn centroid(
    points: &[Vector3<f64>],
    metric: Metric,
    previous: Option<&Vector3<f64>>,
) -> Vector3<f64> {
    let n = points.len().max(1) as f64;
    match metric {
        Metric::Hemisphere => points.iter().sum::<Vector3<f64>>() / n,
        Metric::Axial => {
            let scatter: Matrix3<f64> = points.iter().map(|p| p * p.transpose()).sum();
            let eigen = SymmetricEigen::new(scatter);
            let principal = eigen.eigenvalues.imax();
            let v: Vector3<f64> = eigen.eigenvectors.column(principal).into_owned();
            let reference = previous.copied().unwrap_or(Vector3::z());
            if v.dot(&reference) < 0.0 { -v } else { v }
        }
    }
}
