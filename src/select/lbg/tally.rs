//! The tallies of the cells (sums, counts and distortion) and the Lloyd update of the
//! codevectors from them.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::search::*;
use super::*;

/// One assignment pass's sums per cell: what the centroid update and the convergence test
/// need, gathered on both cores while the points are assigned rather than in a sequential
/// pass of their own.
pub(super) struct Tally {
    pub(super) cells: Vec<CellSum>,
    /// Scatter matrices, the sums of x xᵀ (axial metric only).
    pub(super) scatters: Vec<Matrix3<f64>>,
    /// Total distortion.
    pub(super) total: f64,
}

/// One cell's points: how many, their weight, their weighted sum and their distortion.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct CellSum {
    pub(super) count: usize,
    pub(super) weight: f64,
    pub(super) sum: Vector3<f64>,
    pub(super) distortion: f64,
}

/// The points' weights: each summarised point stands for the axes of its bin
/// ([`super::summary`]), with its weight and the distortion of those axes about the point
/// itself (the spread, the same for any codevector); without weights every point counts once
/// with no spread. A weight of one multiplies exactly, so unweighted training gives the same
/// codebook as before weights existed.
#[derive(Debug, Clone, Copy)]
pub(super) struct Weights<'a>(pub(super) Option<(&'a [f64], &'a [f64])>);

impl<'a> Weights<'a> {
    /// The weight of point `p`. With weights, the slices are as long as the points.
    pub(super) fn of(&self, p: usize) -> f64 {
        self.0.map_or(1.0, |(w, _)| w[p])
    }

    /// The spread of point `p`.
    pub(super) fn spread(&self, p: usize) -> f64 {
        self.0.map_or(0.0, |(_, s)| s[p])
    }

    /// The weights of the points from `start` on (a chunk of them).
    pub(super) fn from(&self, start: usize) -> Weights<'a> {
        Weights(
            self.0
                .map(|(w, s)| (&w[start.min(w.len())..], &s[start.min(s.len())..])),
        )
    }
}

impl Tally {
    pub(super) fn new(cells: usize, metric: Metric) -> Tally {
        Tally {
            cells: vec![CellSum::default(); cells],
            scatters: vec![Matrix3::zeros(); if metric == Metric::Axial { cells } else { 0 }],
            total: 0.0,
        }
    }

    pub(super) fn add(
        &mut self,
        x: &Vector3<f64>,
        (w, spread): (f64, f64),
        state: &PointState,
        metric: Metric,
    ) {
        let cell = state.cell as usize;
        let d = w * metric.distortion(state.upper) + spread;
        if let Some(sum) = self.cells.get_mut(cell) {
            sum.count += 1;
            sum.weight += w;
            sum.sum += x * w;
            sum.distortion += d;
        }
        if let Some(scatter) = self.scatters.get_mut(cell) {
            *scatter += x * x.transpose() * w;
        }
        self.total += d;
    }

    pub(super) fn merge(mut self, other: Tally) -> Tally {
        for (a, b) in self.cells.iter_mut().zip(other.cells) {
            a.count += b.count;
            a.weight += b.weight;
            a.sum += b.sum;
            a.distortion += b.distortion;
        }
        for (a, b) in self.scatters.iter_mut().zip(other.scatters) {
            *a += b;
        }
        self.total += other.total;
        self
    }
}

/// Runs `step` on every point's state on both cores and tallies the resulting cells. The
/// points are cut into chunks that depend only on their number and the chunks' sums are added
/// in order, so that the sums, and with them the codebook, do not depend on the number of
/// threads or on how rayon scheduled the work.
pub(super) fn assign(
    points: &[Vector3<f64>],
    weights: Weights,
    states: &mut [PointState],
    cells: usize,
    metric: Metric,
    step: impl Fn(&mut PointState, &Vector3<f64>) + Sync,
) -> Tally {
    // At most 64 chunks: each holds a tally as large as the codebook.
    let chunk = points.len().div_ceil(64).max(4096);
    let parts: Vec<Tally> = states
        .par_chunks_mut(chunk)
        .zip(points.par_chunks(chunk))
        .enumerate()
        .map(|(c, (states, points))| {
            let weights = weights.from(c * chunk);
            let mut tally = Tally::new(cells, metric);
            for (p, (state, x)) in states.iter_mut().zip(points).enumerate() {
                step(state, x);
                tally.add(x, (weights.of(p), weights.spread(p)), state, metric);
            }
            tally
        })
        .collect();
    parts
        .into_iter()
        .reduce(Tally::merge)
        .unwrap_or_else(|| Tally::new(cells, metric))
}

pub(super) fn cell_sums(
    states: &[PointState],
    weights: Weights,
    cells: usize,
    metric: Metric,
) -> Vec<f64> {
    let mut sums = vec![0.0; cells];
    for (p, s) in states.iter().enumerate() {
        if let Some(sum) = sums.get_mut(s.cell as usize) {
            *sum += weights.of(p) * metric.distortion(s.upper) + weights.spread(p);
        }
    }
    sums
}

/// Moves each codevector to its cell's centroid (from the tally of the points' cells) and
/// re-seeds empty cells.
pub(super) fn update(
    points: &[Vector3<f64>],
    states: &[PointState],
    tally: &Tally,
    vectors: &mut [Vector3<f64>],
    metric: Metric,
) {
    let k = vectors.len();
    let mut counts: Vec<usize> = tally.cells.iter().map(|c| c.count).collect();
    counts.resize(k, 0);
    for (cell, sum) in tally.cells.iter().enumerate().take(k) {
        if sum.count == 0 {
            continue;
        }
        vectors[cell] = match (metric, tally.scatters.get(cell)) {
            (Metric::Axial, Some(scatter)) => principal_axis(scatter, &vectors[cell]),
            _ => sum.sum / sum.weight,
        };
    }
    if counts.iter().all(|&c| c > 0) {
        return;
    }
    let mut distortion: Vec<f64> = tally.cells.iter().map(|c| c.distortion).collect();
    distortion.resize(k, 0.0);
    let mut taken: Vec<usize> = Vec::new();
    for cell in 0..k {
        if counts[cell] > 0 {
            continue;
        }
        // Re-seed with the worst-fitting point of the worst cell, so no cell stays empty while
        // another holds distinct points.
        let donor = (0..k)
            .filter(|&d| counts[d] > 1)
            .max_by(|&a, &b| distortion[a].total_cmp(&distortion[b]).then(b.cmp(&a)));
        let Some(donor) = donor.filter(|&d| distortion[d] > 0.0) else {
            continue;
        };
        let worst = states
            .iter()
            .enumerate()
            .filter(|(p, s)| s.cell as usize == donor && !taken.contains(p))
            .max_by(|(_, a), (_, b)| a.upper.total_cmp(&b.upper));
        if let Some((p, s)) = worst {
            vectors[cell] = points[p];
            distortion[donor] -= metric.distortion(s.upper);
            counts[donor] -= 1;
            taken.push(p);
        }
    }
}

/// The centroid of all points, the codebook of size one.
pub(super) fn centroid_of_all(
    points: &[Vector3<f64>],
    weights: Weights,
    metric: Metric,
) -> Vector3<f64> {
    match metric {
        Metric::Hemisphere => {
            let (sum, weight) = (points.iter().enumerate()).fold(
                (Vector3::zeros(), 0.0),
                |(sum, weight), (p, x)| {
                    let w = weights.of(p);
                    (sum + x * w, weight + w)
                },
            );
            if weight > 0.0 { sum / weight } else { sum }
        }
        Metric::Axial => {
            let scatter: Matrix3<f64> = (points.iter().enumerate())
                .map(|(p, x)| x * x.transpose() * weights.of(p))
                .sum();
            principal_axis(&scatter, &Vector3::z())
        }
    }
}

/// The principal eigenvector of a scatter matrix, signed like `reference`.
pub(super) fn principal_axis(scatter: &Matrix3<f64>, reference: &Vector3<f64>) -> Vector3<f64> {
    let Ok(eigen) = crate::numeric::eigen3(*scatter, "cell scatter") else {
        return *reference;
    };
    let v: Vector3<f64> = eigen
        .eigenvectors
        .column(eigen.eigenvalues.imax())
        .into_owned();
    if v.dot(reference) < 0.0 { -v } else { v }
}
