//! A weighted summary of the axes for LBG at real-recording sizes.
//!
//! A minute of a 30 Hz camera is over a million relative motions, and LBG's final stage over
//! all of them was most of a recompute. Axes are points on the unit sphere: binned on a
//! cube-map grid (equal-angle, so bins are nearly equal in area; a bin holding more than twice
//! its share is split down to a 0.35° grid, so dense regions get small bins), each occupied
//! bin is one training point at its axes' mean, weighted by their count, with their spread
//! about the mean. For the hemisphere metric, Lloyd iterations on the bins minimise the same
//! distortion as on the axes, up to the axes of a bin all going to one cell: a cell's centroid
//! is the weighted mean of its bins' means, and a bin's distortion is its mean's plus its
//! spread. For the axial metric the same holds to second order in a bin's size (its update,
//! the principal axis of the cell's scatter, sees each bin as its mean direction).
//!
//! The trained codebook is then applied to every axis exactly: per bin, the codevectors its
//! axes can be nearest to (within twice its radius of the nearest, by the triangle inequality),
//! and each axis compared with those. So the partition, the cell sizes and the motion chosen
//! per cell are those of the codebook over all axes; only the codebook's training saw the
//! summary.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::search::*;
use super::*;

/// Bins the summary aims at per codevector, unless told otherwise. Measured at 1,500 frames
/// (codebook 500, 990,000 axes, 4 seeds, both metrics) against the paper's training on every
/// axis: 48 bins per cell ended 0.8–3.1 % above its distortion, 128 (the finest grid there,
/// 60,000 bins) −0.2 to +1.1 % (docs/PERFORMANCE.md).
pub const SUMMARY_BINS_PER_CELL: usize = 128;

/// Below this many axes per bin the summary saves too little to pay for itself, and LBG trains
/// on the axes.
const MIN_AXES_PER_BIN: usize = 4;

/// The finest grid: 6 × 256² bins, 0.35° across (a chunk's counts take 1.5 MB); a power of
/// two, so that every coarser grid's bins are blocks of its bins.
const FINE: usize = 256;

/// Fewer occupied bins per codevector than this (axes in few directions) and LBG trains on
/// the axes.
const MIN_BINS_PER_CELL: usize = 4;

/// The bins of the axes: one weighted training point each.
pub(super) struct Summary {
    /// Each occupied bin's mean axis (for the axial metric normalised to a unit vector).
    pub(super) points: Vec<Vector3<f64>>,
    /// How many axes each bin holds (for the axial metric times the length of their mean,
    /// see `on_grid`).
    pub(super) weights: Vec<f64>,
    /// The distortion of each bin's axes about its point.
    pub(super) spread: Vec<f64>,
    /// For each axis, its bin (an index into `points`).
    pub(super) bin_of: Vec<u32>,
    /// For each bin, the largest distance of its axes from its point.
    pub(super) radius: Vec<f64>,
}

/// The cube-map bin of a vector on a grid of `side` × `side` bins per face.
fn bin(v: &Vector3<f64>, side: usize) -> usize {
    let a = v.abs();
    let (face, u, w, major) = if a.x >= a.y && a.x >= a.z {
        (usize::from(v.x < 0.0), v.y, v.z, a.x)
    } else if a.y >= a.z {
        (2 + usize::from(v.y < 0.0), v.x, v.z, a.y)
    } else {
        (4 + usize::from(v.z < 0.0), v.x, v.y, a.z)
    };
    if major <= 0.0 || !major.is_finite() {
        return 0;
    }
    // Equal-angle coordinates: atan(u / major) spans ±45° over a face.
    let cell = |t: f64| {
        let f = ((t / major).atan() / std::f64::consts::FRAC_PI_4 + 1.0) * 0.5;
        ((f * side as f64) as usize).min(side - 1)
    };
    (face * side + cell(u)) * side + cell(w)
}

impl Summary {
    /// Summarises the axes for a codebook of `size` with about `per_cell` bins per codevector;
    /// `None` when that would not be at least [`MIN_AXES_PER_BIN`] times fewer points, or
    /// when the axes fill fewer than [`MIN_BINS_PER_CELL`] bins per codevector (a recording of
    /// few motion directions).
    pub(super) fn new(
        points: &[Vector3<f64>],
        size: usize,
        per_cell: usize,
        metric: Metric,
    ) -> Option<Summary> {
        let wanted = size.max(1).saturating_mul(per_cell.max(1));
        // The bounds of `apply` hold for unit axes: anything else (which pre-selection never
        // passes on) trains on the axes themselves.
        let unit = |x: &Vector3<f64>| (x.norm_squared() - 1.0).abs() < 1e-6;
        if points.len() < wanted.saturating_mul(MIN_AXES_PER_BIN) || !points.par_iter().all(unit) {
            return None;
        }
        // A hemisphere holds three of the six faces' area.
        let faces = match metric {
            Metric::Hemisphere => 3,
            Metric::Axial => 6,
        };
        // The coarsest grid of at least `wanted` bins over where the axes can be; a bin of more
        // than twice its share of the axes is split into the four of the next finer grid,
        // down to the finest, so dense regions get small bins.
        let mut coarse = 1;
        while faces * coarse * coarse < wanted && coarse < FINE {
            coarse *= 2;
        }
        let cap = (2 * points.len() / wanted).max(1);
        let summary = Summary::on_grid(points, coarse, cap, metric);
        let enough = summary.points.len() * MIN_AXES_PER_BIN <= points.len()
            && summary.points.len() >= size.saturating_mul(MIN_BINS_PER_CELL);
        enough.then_some(summary)
    }

    fn on_grid(points: &[Vector3<f64>], coarse: usize, cap: usize, metric: Metric) -> Summary {
        let grid: Vec<u32> = points
            .par_iter()
            .with_min_len(8192)
            .map(|x| bin(x, FINE) as u32)
            .collect();
        // Counts and sums in fixed chunks added in order: the same summary on any number of
        // threads.
        let chunk = points.len().div_ceil(4).max(65_536);
        let fine_bins = 6 * FINE * FINE;
        let counts: Vec<u32> = grid
            .par_chunks(chunk)
            .map(|grid| {
                let mut counts = vec![0u32; fine_bins];
                for &g in grid {
                    counts[g as usize] += 1;
                }
                counts
            })
            .reduce_with(|mut a, b| {
                for (a, b) in a.iter_mut().zip(b) {
                    *a += b;
                }
                a
            })
            .unwrap_or_default();
        // The count pyramid: level l has sides of FINE >> l; bin (face, i, j) of a level holds
        // bins (face, 2i.., 2j..) of the level below.
        let mut levels = vec![counts];
        let mut side = FINE;
        while side > coarse {
            let half = side / 2;
            let below = &levels[levels.len() - 1];
            let mut level = vec![0u32; 6 * half * half];
            for face in 0..6 {
                for i in 0..side {
                    for j in 0..side {
                        level[(face * half + i / 2) * half + j / 2] +=
                            below[(face * side + i) * side + j];
                    }
                }
            }
            levels.push(level);
            side = half;
        }
        // Each fine bin's summary bin: a coarse bin within its cap is one bin, others split.
        let mut of_fine = vec![u32::MAX; fine_bins];
        let mut bins = 0u32;
        let top = levels.len() - 1;
        let mut stack: Vec<(usize, usize, usize, usize)> = Vec::new();
        for face in 0..6 {
            for i in 0..coarse {
                for j in 0..coarse {
                    stack.push((top, face, i, j));
                    while let Some((l, face, i, j)) = stack.pop() {
                        let side = FINE >> l;
                        let count = levels[l][(face * side + i) * side + j] as usize;
                        if count == 0 {
                            continue;
                        }
                        if count <= cap || l == 0 {
                            let block = 1 << l;
                            for fi in i * block..(i + 1) * block {
                                for fj in j * block..(j + 1) * block {
                                    of_fine[(face * FINE + fi) * FINE + fj] = bins;
                                }
                            }
                            bins += 1;
                        } else {
                            for (di, dj) in [(1, 1), (1, 0), (0, 1), (0, 0)] {
                                stack.push((l - 1, face, 2 * i + di, 2 * j + dj));
                            }
                        }
                    }
                }
            }
        }
        // Every occupied fine bin lies in a counted block: of_fine holds a bin for it.
        let bin_of: Vec<u32> = grid
            .par_iter()
            .with_min_len(8192)
            .map(|&g| of_fine[g as usize])
            .collect();
        let bins = bins as usize;
        let parts: Vec<(Vec<f64>, Vec<Vector3<f64>>)> = bin_of
            .par_chunks(chunk)
            .zip(points.par_chunks(chunk))
            .map(|(bin_of, points)| {
                let (mut counts, mut sums) = (vec![0.0f64; bins], vec![Vector3::zeros(); bins]);
                for (&b, x) in bin_of.iter().zip(points) {
                    counts[b as usize] += 1.0;
                    sums[b as usize] += x;
                }
                (counts, sums)
            })
            .collect();
        // Added in chunk order, not by rayon's reduction (whose order depends on the threads):
        // floating-point sums are then the same on any number of threads.
        let mut parts = parts.into_iter();
        let (mut weights, mut sums) = parts.next().unwrap_or_default();
        for (counts, part) in parts {
            for (a, b) in weights.iter_mut().zip(counts) {
                *a += b;
            }
            for (a, b) in sums.iter_mut().zip(part) {
                *a += b;
            }
        }
        // Hemisphere: the sum of |x - c|² over a bin is w |m - c|² plus its spread
        // w (1 - |m|²) about the mean m. Axial: the sum of 1 - x·c is w |m| (1 - m̂·c) plus
        // w (1 - |m|), so the bin trains as m̂ with weight w |m| (exact while its axes lie on
        // one side of the codevector's plane, which holds for all but far codevectors).
        let mut centres = Vec::with_capacity(bins);
        let mut spread = Vec::with_capacity(bins);
        for (sum, w) in sums.iter().zip(weights.iter_mut()) {
            let mean = sum / w.max(1.0);
            let norm = mean.norm().min(1.0);
            match metric {
                Metric::Hemisphere => {
                    centres.push(mean);
                    spread.push(*w * (1.0 - norm * norm));
                }
                Metric::Axial => {
                    centres.push(mean.try_normalize(0.0).unwrap_or(mean));
                    spread.push(*w * (1.0 - norm));
                    *w *= norm;
                }
            }
        }
        let radius = bin_of
            .par_chunks(chunk)
            .zip(points.par_chunks(chunk))
            .map(|(bins, points)| {
                let mut radius = vec![0.0f64; centres.len()];
                for (&b, x) in bins.iter().zip(points) {
                    let r = &mut radius[b as usize];
                    *r = r.max((x - centres[b as usize]).norm());
                }
                radius
            })
            .reduce_with(|mut a, b| {
                for (a, b) in a.iter_mut().zip(b) {
                    *a = a.max(b);
                }
                a
            })
            .unwrap_or_default();
        Summary {
            points: centres,
            weights,
            spread,
            bin_of,
            radius,
        }
    }

    /// Every axis's nearest codevector and its distortion, exactly: what training on the axes
    /// would end with for these codevectors (up to exact ties).
    ///
    /// `states` are the bins' states after training on them, for these codevectors: a bin
    /// whose state bounds every other codevector beyond the reach of its axes needs no search.
    pub(super) fn apply(
        &self,
        points: &[Vector3<f64>],
        vectors: &[Vector3<f64>],
        states: &[PointState],
        metric: Metric,
    ) -> (Vec<u32>, Vec<f64>) {
        let searcher = Searcher::new(vectors, metric, None);
        // Per bin, the codevectors its axes can be nearest to: any axis of the bin is within
        // r of its point (triangle inequality), so a codevector farther than the nearest by
        // more than 2r is nearer to none of them.
        let lists: Vec<Vec<u32>> = self
            .points
            .par_iter()
            .zip(&self.radius)
            .enumerate()
            .map(|(b, (centre, &r))| {
                // With room for rounding: the tree's distances and `euclidean`'s are computed
                // differently (and the axial one loses digits near zero).
                let reach = 2.0 * r * (1.0 + 1e-9) + 1e-7;
                // The training's bounds: its cell at `upper`, its runner-up, and every other
                // codevector at least `rest` away. Most bins lie inside their cell by more
                // than their axes' reach, and their one candidate is their cell.
                if let Some(s) = states.get(b)
                    && let Some(own) = vectors.get(s.cell as usize)
                {
                    let runner_up = match vectors.get(s.second as usize) {
                        Some(c) if s.second != s.cell => metric.euclidean(centre, c),
                        _ => f64::INFINITY,
                    };
                    let upper = metric.euclidean(centre, own);
                    if runner_up.min(s.rest) > upper + reach {
                        return vec![s.cell];
                    }
                }
                searcher.candidates(centre, reach, metric)
            })
            .collect();
        points
            .par_iter()
            .zip(&self.bin_of)
            .with_min_len(8192)
            .map(|(x, &b)| {
                // Bins index the lists, and the lists hold cells of these codevectors.
                let list = &lists[b as usize];
                // In index order with a strict comparison: ties go to the lower index, as in
                // a brute-force search.
                let mut best = (0u32, f64::INFINITY);
                for &cell in list {
                    let d = metric.euclidean(x, &vectors[cell as usize]);
                    if d < best.1 {
                        best = (cell, d);
                    }
                }
                if list.is_empty() {
                    // Not for unit axes and finite codevectors; brute force keeps it exact.
                    let state = search(x, vectors, metric);
                    best = (state.cell, state.upper);
                }
                (best.0, metric.distortion(best.1))
            })
            .unzip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn bins_cover_every_face_and_stay_in_range() {
        let side = 7;
        let mut seen = vec![false; 6 * side * side];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..20_000 {
            let b = bin(&random_unit(&mut rng), side);
            seen[b] = true;
        }
        assert!(seen.iter().all(|s| *s));
        assert_eq!(bin(&Vector3::zeros(), side), 0);
        assert_eq!(bin(&Vector3::new(f64::NAN, 0.0, 0.0), side), 0);
    }

    #[test]
    fn the_exact_assignment_matches_a_brute_force_search() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let axes: Vec<Vector3<f64>> = (0..60_000).map(|_| random_unit(&mut rng)).collect();
            let points = metric.prepare(&axes);
            let summary = Summary::new(&points, 100, 24, metric).unwrap();
            assert!(summary.points.len() * MIN_AXES_PER_BIN <= points.len());
            assert_eq!(summary.bin_of.len(), points.len());
            // A bin's weight, mean and spread give its axes' distortion from any codevector:
            // exactly for the hemisphere, and for the axial metric up to the few bins that
            // straddle the codevector's plane.
            for _ in 0..5 {
                let c = metric.prepare(&[random_unit(&mut rng)])[0];
                let direct: f64 = points
                    .iter()
                    .map(|x| metric.distortion(metric.euclidean(x, &c)))
                    .sum();
                let binned: f64 = (0..summary.points.len())
                    .map(|b| {
                        let d = metric.distortion(metric.euclidean(&summary.points[b], &c));
                        summary.weights[b] * d + summary.spread[b]
                    })
                    .sum();
                let tolerance = match metric {
                    Metric::Hemisphere => 1e-9,
                    Metric::Axial => 1e-3,
                };
                assert!(
                    (binned - direct).abs() <= tolerance * direct,
                    "{metric:?}: {binned} against {direct}"
                );
            }
            let vectors: Vec<Vector3<f64>> =
                metric.prepare(&(0..100).map(|_| random_unit(&mut rng)).collect::<Vec<_>>());
            // With the bins' states for these codevectors (most bins then need no search)
            // and without (every bin searched), the same as brute force over the axes.
            let states = full_search(&summary.points, &vectors, metric);
            for states in [&states[..], &[]] {
                let (cells, distances) = summary.apply(&points, &vectors, states, metric);
                for (p, x) in points.iter().enumerate() {
                    let brute = search(x, &vectors, metric);
                    assert_eq!(cells[p], brute.cell, "{metric:?} axis {p}");
                    assert!((distances[p] - metric.distortion(brute.upper)).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn lbg_on_a_summary_assigns_every_axis_as_brute_force_does() {
        // Through `lbg`, so that `apply` gets the states training ended with (bounds carried
        // through drift and swaps, not fresh ones).
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let axes: Vec<Vector3<f64>> = (0..60_000).map(|_| random_unit(&mut rng)).collect();
            let points = metric.prepare(&axes);
            assert!(Summary::new(&points, 40, SUMMARY_BINS_PER_CELL, metric).is_some());
            let codebook = lbg(&points, 40, metric, &LbgConfig::default(), &mut rng);
            assert_eq!(codebook.vectors.len(), 40);
            for (p, x) in points.iter().enumerate() {
                let brute = search(x, &codebook.vectors, metric);
                assert_eq!(codebook.assignment[p], brute.cell, "{metric:?} axis {p}");
                assert!((codebook.distances[p] - metric.distortion(brute.upper)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_summary_is_the_same_on_any_number_of_threads() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let axes: Vec<Vector3<f64>> = (0..300_000).map(|_| random_unit(&mut rng)).collect();
        let points = Metric::Hemisphere.prepare(&axes);
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| Summary::new(&points, 100, 128, Metric::Hemisphere).unwrap())
        };
        let (one, three) = (on(1), on(3));
        assert_eq!(one.points, three.points);
        assert_eq!(one.weights, three.weights);
        assert_eq!(one.spread, three.spread);
        assert_eq!(one.bin_of, three.bin_of);
        assert_eq!(one.radius, three.radius);
    }

    #[test]
    fn too_few_axes_or_too_few_directions_are_not_summarised() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let axes: Vec<Vector3<f64>> = (0..5_000).map(|_| random_unit(&mut rng)).collect();
        let points = Metric::Hemisphere.prepare(&axes);
        assert!(Summary::new(&points, 100, 24, Metric::Hemisphere).is_none());
        // 200,000 axes in ten exact directions fill ten bins on any grid.
        let directions: Vec<Vector3<f64>> = (0..10).map(|_| random_unit(&mut rng)).collect();
        let points: Vec<Vector3<f64>> = Metric::Hemisphere
            .prepare(&(0..200_000).map(|k| directions[k % 10]).collect::<Vec<_>>());
        assert!(Summary::new(&points, 100, 24, Metric::Hemisphere).is_none());
        // One axis that is not a unit vector (a zero or NaN axis) and the bounds would not
        // hold: the axes train as they are.
        let mut points = Metric::Axial.prepare(
            &(0..100_000)
                .map(|_| random_unit(&mut rng))
                .collect::<Vec<_>>(),
        );
        assert!(Summary::new(&points, 10, 24, Metric::Axial).is_some());
        for odd in [Vector3::zeros(), Vector3::new(f64::NAN, 0.0, 0.0)] {
            points[500] = odd;
            assert!(Summary::new(&points, 10, 24, Metric::Axial).is_none());
        }
    }

    #[test]
    fn a_codebook_of_zero_is_one_codevector_as_without_the_summary() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let axes: Vec<Vector3<f64>> = (0..100_000).map(|_| random_unit(&mut rng)).collect();
        let points = Metric::Hemisphere.prepare(&axes);
        let codebook = lbg(
            &points,
            0,
            Metric::Hemisphere,
            &LbgConfig::default(),
            &mut rng,
        );
        assert_eq!(codebook.vectors.len(), 1);
        assert_eq!(codebook.assignment.len(), points.len());
    }
}
