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
    /// Coarser summaries for the splitting stages short of the final size, coarsest first.
    pub(super) levels: Vec<Level>,
}

/// A coarser summary of the same axes, for the splitting stages short of the final size: the
/// bins of the fine summary merged into about [`COARSE_BINS_PER_CELL`] bins per codevector of
/// the stage, by the same rule (a bin of more than twice its share split, down to the fine
/// summary's bins). The coarse stages only seed the next split, as the strided samples do
/// without a summary; unlike a sample of the bins (a lattice in grid order, which trained up
/// to 6 % worse codebooks), every axis counts, with its weight, in every stage.
pub(super) struct Level {
    /// The largest stage (codebook size after the split) that trains on this level.
    pub(super) up_to: usize,
    /// Each bin's point, weight and spread, as in [`Summary`].
    pub(super) points: Vec<Vector3<f64>>,
    pub(super) weights: Vec<f64>,
    pub(super) spread: Vec<f64>,
    /// For each bin of the fine summary, its bin here.
    pub(super) of_bin: Vec<u32>,
    /// For each bin here, one bin of the fine summary inside it.
    pub(super) first: Vec<u32>,
}

/// Bins per codevector of the coarse levels.
pub const COARSE_BINS_PER_CELL: usize = 32;

/// Whether `axes` axes are enough to summarise for a codebook of `size` with `per_cell` bins
/// per codevector: at least [`MIN_AXES_PER_BIN`] per bin. [`Summary::new`] may still decline
/// axes that fill too few bins.
pub(super) fn enough_axes(axes: usize, size: usize, per_cell: usize) -> bool {
    let wanted = size.max(1).saturating_mul(per_cell.max(1));
    axes >= wanted.saturating_mul(MIN_AXES_PER_BIN)
}

/// Each axis's bin on the finest grid as `metric` prepares it ([`Metric::prepare`], without a
/// copy of the axes), as [`Summary::new`] takes it for the prepared axes. The same every time
/// for the same axes, so a data set computes it once.
pub fn fine_grid(axes: &[Vector3<f64>], metric: Metric) -> Vec<u32> {
    fine_grid_of(axes, metric)
}

/// [`fine_grid`] of points read through a [`PointSource`].
fn fine_grid_of<S: PointSource + ?Sized>(points: &S, metric: Metric) -> Vec<u32> {
    (0..points.len())
        .into_par_iter()
        .with_min_len(8192)
        .map(|k| bin(&metric.prepared(&points.at(k)), FINE) as u32)
        .collect()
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

/// The count pyramid of the finest grid's `counts`, up to one bin a face: level l has sides
/// of FINE >> l; bin (face, i, j) of a level holds bins (face, 2i.., 2j..) of the level below.
fn pyramid(counts: Vec<u32>) -> Vec<Vec<u32>> {
    let mut pyramid = vec![counts];
    let mut side = FINE;
    while side > 1 {
        let half = side / 2;
        let below = &pyramid[pyramid.len() - 1];
        let mut level = vec![0u32; 6 * half * half];
        for face in 0..6 {
            for i in 0..side {
                for j in 0..side {
                    level[(face * half + i / 2) * half + j / 2] +=
                        below[(face * side + i) * side + j];
                }
            }
        }
        pyramid.push(level);
        side = half;
    }
    pyramid
}

/// The leaves of the count pyramid from a grid of `coarse` bins a side down: a block of at
/// most `cap` axes (or of the finest grid) is one bin. Returns each fine grid bin's leaf
/// (`u32::MAX` for empty ones) and each leaf's first fine grid bin, leaves in a fixed order.
fn partition(levels: &[Vec<u32>], coarse: usize, cap: usize) -> (Vec<u32>, Vec<u32>) {
    if coarse < FINE {
        return walk(levels, coarse, cap);
    }
    // From the finest grid every occupied bin is a leaf, met in index order: the walk's
    // leaves, without a push and a pop for each of the 393,216 bins (the summary's own
    // partition at 1,500 frames, 1.1-1.7 ms of a recompute on one core).
    let mut of_fine = vec![u32::MAX; 6 * FINE * FINE];
    let mut first = Vec::new();
    let counts = levels.first().map_or(&[][..], |c| &c[..]);
    for (k, (&count, leaf)) in counts.iter().zip(of_fine.iter_mut()).enumerate() {
        if count > 0 {
            *leaf = first.len() as u32;
            first.push(k as u32);
        }
    }
    (of_fine, first)
}

/// [`partition`] by walking the pyramid depth first from each bin of the coarse grid.
fn walk(levels: &[Vec<u32>], coarse: usize, cap: usize) -> (Vec<u32>, Vec<u32>) {
    let mut of_fine = vec![u32::MAX; 6 * FINE * FINE];
    let mut first = Vec::new();
    visit_leaves(levels, coarse, cap, |l, face, i, j| {
        let block = 1 << l;
        let leaf = first.len() as u32;
        for fi in i * block..(i + 1) * block {
            for fj in j * block..(j + 1) * block {
                of_fine[(face * FINE + fi) * FINE + fj] = leaf;
            }
        }
        first.push(((face * FINE + i * block) * FINE + j * block) as u32);
    });
    (of_fine, first)
}

/// How many leaves [`partition`] makes from a grid of `coarse` bins a side, without making
/// them.
fn leaf_count(levels: &[Vec<u32>], coarse: usize, cap: usize) -> usize {
    if coarse >= FINE {
        return levels
            .first()
            .map_or(0, |counts| counts.iter().filter(|&&c| c > 0).count());
    }
    let mut leaves = 0;
    visit_leaves(levels, coarse, cap, |_, _, _, _| leaves += 1);
    leaves
}

/// Calls `leaf` with (level, face, i, j) for each leaf of the pyramid from a grid of `coarse`
/// bins a side down, in [`partition`]'s order: depth first, a block of at most `cap` axes (or
/// of the finest grid) a leaf.
fn visit_leaves(
    levels: &[Vec<u32>],
    coarse: usize,
    cap: usize,
    mut leaf: impl FnMut(usize, usize, usize, usize),
) {
    let top = coarse.max(1).trailing_zeros();
    // Level l of the pyramid has sides of FINE >> l.
    let top = (FINE.trailing_zeros() - top) as usize;
    let mut stack: Vec<(usize, usize, usize, usize)> = Vec::new();
    for face in 0..6 {
        for i in 0..coarse {
            for j in 0..coarse {
                stack.push((top, face, i, j));
                while let Some((l, face, i, j)) = stack.pop() {
                    let side = FINE >> l;
                    let count = levels
                        .get(l)
                        .and_then(|level| level.get((face * side + i) * side + j))
                        .map_or(0, |&c| c as usize);
                    if count == 0 {
                        continue;
                    }
                    if count <= cap || l == 0 {
                        leaf(l, face, i, j);
                    } else {
                        for (di, dj) in [(1, 1), (1, 0), (0, 1), (0, 0)] {
                            stack.push((l - 1, face, 2 * i + di, 2 * j + dj));
                        }
                    }
                }
            }
        }
    }
}

/// The coarsest grid of at least `wanted` bins over the area the axes can fill (`faces` cube
/// faces).
fn area_grid(faces: usize, wanted: usize) -> usize {
    let mut coarse = 1;
    while faces * coarse * coarse < wanted && coarse < FINE {
        coarse *= 2;
    }
    coarse
}

/// The grid the summary's partition of about `wanted` bins starts from: [`area_grid`], or for
/// the hemisphere metric a coarser one while its partition still has `wanted` leaves. Axes fill
/// only part of that area, and a hand-held recording's noisy small rotations scatter them
/// thinly over much of the rest: at 1,500 frames (codebook 500) the finest grid held 144,000
/// occupied bins where the summary wants 64,000, and its final stage took twice as long as on
/// the 70,000 bins of the next coarser start, for the same distortion. The axial metric keeps
/// the area's grid: its bins train as their mean direction, exact only to second order in
/// their size, and the coarser start ended 0.4-0.8 % higher (docs/PERFORMANCE.md).
fn start_grid(
    levels: &[Vec<u32>],
    faces: usize,
    wanted: usize,
    cap: usize,
    metric: Metric,
) -> usize {
    let mut coarse = area_grid(faces, wanted);
    if metric == Metric::Hemisphere {
        // Only while the partition changes: a start coarser than needed for the same leaves
        // would also pull the coarse levels' starts down with it (see `coarse_levels`).
        let mut leaves = leaf_count(levels, coarse, cap);
        while coarse > 1 {
            let coarser = leaf_count(levels, coarse / 2, cap);
            if coarser < wanted || coarser == leaves {
                break;
            }
            (coarse, leaves) = (coarse / 2, coarser);
        }
    }
    coarse
}

/// Each bin's training point, weight and spread from its axes' count and sum.
///
/// Hemisphere: the sum of |x - c|² over a bin is w |m - c|² plus its spread w (1 - |m|²)
/// about the mean m. Axial: the sum of 1 - x·c is w |m| (1 - m̂·c) plus w (1 - |m|), so the
/// bin trains as m̂ with weight w |m| (exact while its axes lie on one side of the
/// codevector's plane, which holds for all but far codevectors).
fn finish(
    sums: &[Vector3<f64>],
    mut weights: Vec<f64>,
    metric: Metric,
) -> (Vec<Vector3<f64>>, Vec<f64>, Vec<f64>) {
    let mut centres = Vec::with_capacity(sums.len());
    let mut spread = Vec::with_capacity(sums.len());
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
    (centres, weights, spread)
}

/// The coarse levels for the splitting stages (see [`Level`]), coarsest first: the fine bins'
/// counts and sums merged into the leaves of a coarser partition of the same pyramid. A level
/// starts no finer than the summary's own partition did (`start`, from [`start_grid`]): with
/// its larger cap it then merges whole summary bins, and never splits one between leaves.
/// A stage whose level would not have at most half the bins of the next finer one trains on
/// that finer one.
fn coarse_levels(
    pyramid: &[Vec<u32>],
    first_cell: &[u32],
    (counts, sums): (&[f64], &[Vector3<f64>]),
    stages: &[usize],
    (faces, start): (usize, usize),
    axes: usize,
    metric: Metric,
) -> Vec<Level> {
    let mut levels: Vec<Level> = Vec::new();
    let mut finer = first_cell.len();
    for &stage in stages.iter().rev() {
        let wanted = stage.saturating_mul(COARSE_BINS_PER_CELL).max(1);
        let coarse = area_grid(faces, wanted).min(start);
        let cap = (2 * axes / wanted).max(1);
        let (of_fine, first_fine) = partition(pyramid, coarse, cap);
        let bins = first_fine.len();
        if 2 * bins > finer {
            // Too close to the next finer level (or the summary's own bins) to pay for its
            // own: the stage trains on that one.
            continue;
        }
        // A summary bin lies inside one leaf of any partition of the same pyramid from a start
        // no finer than its own, since a block within the summary's cap is within every larger
        // cap.
        let of_bin: Vec<u32> = first_cell
            .iter()
            .map(|&cell| of_fine.get(cell as usize).copied().unwrap_or(0))
            .collect();
        let (mut weights, mut merged) = (vec![0.0f64; bins], vec![Vector3::zeros(); bins]);
        let mut first = vec![u32::MAX; bins];
        for (b, &to) in of_bin.iter().enumerate() {
            if let (Some(w), Some(m), Some(f), Some(count), Some(sum)) = (
                weights.get_mut(to as usize),
                merged.get_mut(to as usize),
                first.get_mut(to as usize),
                counts.get(b),
                sums.get(b),
            ) {
                *w += count;
                *m += sum;
                *f = (*f).min(b as u32);
            }
        }
        let (points, weights, spread) = finish(&merged, weights, metric);
        finer = bins;
        levels.push(Level {
            up_to: stage,
            points,
            weights,
            spread,
            of_bin,
            first,
        });
    }
    // Built finest first; stages run coarsest first.
    levels.reverse();
    levels
}

impl Summary {
    /// For each bin of level `finer` (the summary's own bins past the last level), the bin of
    /// the coarser level `coarse` that holds it.
    pub(super) fn parents(&self, coarse: usize, finer: usize) -> Vec<u32> {
        // Training only moves to finer levels, so `coarse` is one of the levels.
        let coarse = &self.levels[coarse];
        let bin = |fine: u32| coarse.of_bin.get(fine as usize).copied().unwrap_or(0);
        match self.levels.get(finer) {
            Some(level) => level.first.iter().map(|&b| bin(b)).collect(),
            None => (0..self.points.len() as u32).map(bin).collect(),
        }
    }

    /// Summarises the axes for a codebook of `size` with about `per_cell` bins per codevector;
    /// `None` when that would not be at least [`MIN_AXES_PER_BIN`] times fewer points, or
    /// when the axes fill fewer than [`MIN_BINS_PER_CELL`] bins per codevector (a recording of
    /// few motion directions).
    ///
    /// `grid`, when as long as the points, is each point's bin on the finest grid
    /// ([`fine_grid`]), computed once for a data set rather than at every call.
    pub(super) fn new<S: PointSource + ?Sized>(
        points: &S,
        grid: Option<&[u32]>,
        size: usize,
        per_cell: usize,
        metric: Metric,
    ) -> Option<Summary> {
        let wanted = size.max(1).saturating_mul(per_cell.max(1));
        if !enough_axes(points.len(), size, per_cell) {
            return None;
        }
        // A hemisphere holds three of the six faces' area.
        let faces = match metric {
            Metric::Hemisphere => 3,
            Metric::Axial => 6,
        };
        // A bin of more than twice its share of the axes is split into the four of the next
        // finer grid, down to the finest, so dense regions get small bins.
        let cap = (2 * points.len() / wanted).max(1);
        let mut stages = Vec::new();
        let mut target = 2;
        while target < size {
            stages.push(target);
            target *= 2;
        }
        // A grid that is not the finest grid's bins of these points is binned afresh.
        let grid = grid.filter(|g| {
            g.len() == points.len() && g.par_iter().all(|&b| (b as usize) < 6 * FINE * FINE)
        });
        let summary = Summary::on_grid(points, grid, (wanted, cap), &stages, faces, metric)?;
        let enough = summary.points.len() * MIN_AXES_PER_BIN <= points.len()
            && summary.points.len() >= size.saturating_mul(MIN_BINS_PER_CELL);
        enough.then_some(summary)
    }

    /// The summary of about `wanted` bins (from the grid of [`start_grid`]), a bin split where
    /// it holds more than `cap` axes, with coarser levels for the splitting `stages` (see
    /// [`coarse_levels`]; `faces`: how many cube faces the axes can fill). `None` when a point
    /// is not a unit vector: the bounds of `apply` hold only for unit axes, and anything else
    /// (which pre-selection never passes on) trains on the axes themselves.
    fn on_grid<S: PointSource + ?Sized>(
        points: &S,
        grid: Option<&[u32]>,
        (wanted, cap): (usize, usize),
        stages: &[usize],
        faces: usize,
        metric: Metric,
    ) -> Option<Summary> {
        let own;
        let grid = match grid {
            Some(grid) => grid,
            None => {
                own = fine_grid_of(points, metric);
                &own[..]
            }
        };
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
        let pyramid = pyramid(counts);
        // Each fine bin's summary bin: a coarse bin within its cap is one bin, others split.
        let coarse = start_grid(&pyramid, faces, wanted, cap, metric);
        let (of_fine, first_cell) = partition(&pyramid, coarse, cap);
        let bins = first_cell.len();
        // Every occupied fine bin lies in a counted block: of_fine holds a bin for it.
        let bin_of: Vec<u32> = grid
            .par_iter()
            .with_min_len(8192)
            .map(|&g| of_fine[g as usize])
            .collect();
        // The points of chunk c are c * chunk.. in order, as a slice's chunks would be. The
        // unit check rides on this pass: on its own it was a pass over a million axes read
        // through their indices, 7 ms of a 114 ms recompute at 1,500 frames.
        let unit = |x: &Vector3<f64>| (x.norm_squared() - 1.0).abs() < 1e-6;
        let parts: Vec<(Vec<f64>, Vec<Vector3<f64>>, bool)> = bin_of
            .par_chunks(chunk)
            .enumerate()
            .map(|(c, bin_of)| {
                let (mut counts, mut sums) = (vec![0.0f64; bins], vec![Vector3::zeros(); bins]);
                let mut all_unit = true;
                for (i, &b) in bin_of.iter().enumerate() {
                    let x = points.at(c * chunk + i);
                    all_unit &= unit(&x);
                    counts[b as usize] += 1.0;
                    sums[b as usize] += x;
                }
                (counts, sums, all_unit)
            })
            .collect();
        if !parts.iter().all(|&(_, _, all_unit)| all_unit) {
            return None;
        }
        // Added in chunk order, not by rayon's reduction (whose order depends on the threads):
        // floating-point sums are then the same on any number of threads.
        let mut parts = parts.into_iter();
        let (mut weights, mut sums, _) = parts.next().unwrap_or_default();
        for (counts, part, _) in parts {
            for (a, b) in weights.iter_mut().zip(counts) {
                *a += b;
            }
            for (a, b) in sums.iter_mut().zip(part) {
                *a += b;
            }
        }
        let levels = coarse_levels(
            &pyramid,
            &first_cell,
            (&weights, &sums),
            stages,
            (faces, coarse),
            points.len(),
            metric,
        );
        let (centres, weights, spread) = finish(&sums, weights, metric);
        let radius = bin_of
            .par_chunks(chunk)
            .enumerate()
            .map(|(c, bins)| {
                let mut radius = vec![0.0f64; centres.len()];
                for (i, &b) in bins.iter().enumerate() {
                    let r = &mut radius[b as usize];
                    *r = r.max((points.at(c * chunk + i) - centres[b as usize]).norm());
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
        Some(Summary {
            points: centres,
            weights,
            spread,
            bin_of,
            radius,
            levels,
        })
    }

    /// Every axis's nearest codevector and its distortion, exactly: what training on the axes
    /// would end with for these codevectors (up to exact ties).
    ///
    /// `states` are the bins' states after training on them, for these codevectors: a bin
    /// whose state bounds every other codevector beyond the reach of its axes needs no search.
    /// `lists`, the training's last neighbour lists for these codevectors, bound the others:
    /// a bin well inside its cell's list needs only the list's codevectors
    /// ([`Searcher::candidates_near`]).
    pub(super) fn apply<S: PointSource + ?Sized>(
        &self,
        points: &S,
        vectors: &[Vector3<f64>],
        (states, lists): (&[PointState], Option<Neighbours>),
        metric: Metric,
    ) -> (Vec<u32>, Vec<NearestPoint>, f64) {
        // The summary is of these points: one bin per point.
        debug_assert_eq!(self.bin_of.len(), points.len());
        // The training's lists, kept unless they went stale; the tree only if a bin needs it.
        let searcher = Searcher::new(vectors, metric, lists);
        // Per bin, the codevectors its axes can be nearest to: any axis of the bin is within
        // r of its point (triangle inequality), so a codevector farther than the nearest by
        // more than 2r is nearer to none of them.
        let lists: Vec<Reach> = self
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
                        return Reach::One(s.cell);
                    }
                    return Reach::Many(searcher.candidates_near(centre, s.cell, reach, metric));
                }
                Reach::Many(searcher.candidates(centre, reach, metric))
            })
            .collect();
        let mut assignment = vec![0; self.bin_of.len()];
        let (nearest, distortion) = assign_all(&mut assignment, vectors.len(), |k| {
            let x = &points.at(k);
            // One bin per axis (as many as `assignment`), bins index the lists, and the lists
            // hold cells of these codevectors.
            let list = lists[self.bin_of[k] as usize].cells();
            // In index order with a strict comparison: ties go to the lower index, as in a
            // brute-force search.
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
        });
        (assignment, nearest, distortion)
    }
}

/// The codevectors a bin's axes can be nearest to. Most bins have one, held in place rather
/// than in a vector of its own for each of 60,000 bins at 1,500 frames (whose lists took
/// 1.8-2.0 ms in all), which every axis then read from wherever the allocator had put it.
enum Reach {
    One(u32),
    Many(Vec<u32>),
}

impl Reach {
    fn cells(&self) -> &[u32] {
        match self {
            Reach::One(cell) => std::slice::from_ref(cell),
            Reach::Many(cells) => cells,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::assert_brute_partition;
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// `n` axes, every `every`-th uniform over the sphere, the others in bundles of `spread`
    /// about `centres` in turn: dense bundles over a thin scatter, as hand-held recordings are.
    fn scattered_bundles(
        rng: &mut ChaCha8Rng,
        n: usize,
        centres: &[Vector3<f64>],
        spread: f64,
        every: usize,
    ) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|k| {
                let a = random_unit(rng);
                if k % every == 0 {
                    a
                } else {
                    (centres[k % centres.len()] + a * spread).normalize()
                }
            })
            .collect()
    }

    /// The count pyramid of `axes` on the finest grid.
    fn pyramid_of(axes: &[Vector3<f64>]) -> Vec<Vec<u32>> {
        let mut counts = vec![0u32; 6 * FINE * FINE];
        for x in axes {
            counts[bin(x, FINE)] += 1;
        }
        pyramid(counts)
    }

    /// From the finest grid, the partition's shortcut gives the walk's leaves in the walk's
    /// order, at any cap.
    #[test]
    fn the_finest_partition_is_the_walks() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let centres: Vec<Vector3<f64>> = (0..5).map(|_| random_unit(&mut rng)).collect();
        let axes = scattered_bundles(&mut rng, 60_000, &centres, 0.05, 3);
        let pyramid = pyramid_of(&axes);
        let occupied = pyramid[0].iter().filter(|&&c| c > 0).count();
        for cap in [1, 3, 1000] {
            let (of_fine, first) = partition(&pyramid, FINE, cap);
            assert_eq!(first.len(), occupied);
            assert_eq!((of_fine.clone(), first.clone()), walk(&pyramid, FINE, cap));
            // A coarser start merges bins: the walk, fewer leaves.
            let (_, coarser) = partition(&pyramid, FINE / 2, cap);
            assert_eq!(coarser.len() < first.len(), cap > 1, "cap {cap}");
        }
    }

    /// Axes in a few dense bundles over a thin scatter (a hand-held recording's noisy small
    /// rotations) occupy many more fine bins than the summary wants: the hemisphere's summary
    /// then starts on the coarsest grid whose partition still has the bins it wants, the axial
    /// one on the area's grid.
    #[test]
    fn a_thin_scatter_starts_the_hemisphere_summary_on_a_coarser_grid() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let centres: Vec<Vector3<f64>> = (0..5).map(|_| random_unit(&mut rng)).collect();
        let axes = scattered_bundles(&mut rng, 120_000, &centres, 0.1, 3);
        let (size, per_cell) = (100, 128);
        let wanted = size * per_cell;
        let cap = 2 * axes.len() / wanted;
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let points = metric.prepare(&axes);
            let pyramid = pyramid_of(&points);
            // Counting the leaves gives the partition's number of them.
            for coarse in [16, 64, 128, FINE] {
                for cap in [1, cap, 500] {
                    let (_, first) = partition(&pyramid, coarse, cap);
                    assert_eq!(
                        leaf_count(&pyramid, coarse, cap),
                        first.len(),
                        "{coarse} {cap}"
                    );
                }
            }
            let faces = if metric == Metric::Hemisphere { 3 } else { 6 };
            let area = area_grid(faces, wanted);
            let start = start_grid(&pyramid, faces, wanted, cap, metric);
            let summary = Summary::new(&points[..], None, size, per_cell, metric).unwrap();
            assert_eq!(summary.points.len(), leaf_count(&pyramid, start, cap));
            if metric == Metric::Axial {
                assert_eq!(start, area);
                continue;
            }
            // The finest grid the area asks for holds far more bins than wanted; the start
            // is the coarsest grid with at least as many as wanted.
            assert_eq!(area, 128);
            let at_area = leaf_count(&pyramid, area, cap);
            assert!(at_area > 2 * wanted, "{at_area} bins from the area's grid");
            assert!(start < area, "start {start}");
            assert!(summary.points.len() >= wanted && summary.points.len() < at_area);
            assert!(leaf_count(&pyramid, start / 2, cap) < wanted);
        }
    }

    /// A summary that starts on a coarse grid has bins larger than the blocks a coarse level
    /// would start from by its own area: the level then starts no finer, so that each summary
    /// bin lies in one of its bins and every axis counts once in every level.
    #[test]
    fn coarse_levels_never_split_a_summary_bin_of_a_coarse_start() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        // A dense bundle, which the summary splits down to single fine bins, beside a thin
        // scatter, which it keeps in whole blocks of a 4-per-face grid.
        let centre = Vector3::new(0.3, 0.2, 0.9);
        let axes = scattered_bundles(&mut rng, 102_000, &[centre], 0.15, 51);
        let metric = Metric::Hemisphere;
        let points = metric.prepare(&axes);
        let pyramid = pyramid_of(&points);
        let (start, cap) = (4, 50);
        let (of_fine, first_cell) = partition(&pyramid, start, cap);
        // Some summary bins are whole blocks of the 4-per-face grid: larger than the blocks
        // of the 8-per-face grid that the first stages' level would start from by its area.
        let mut sizes = vec![0usize; first_cell.len()];
        for &leaf in &of_fine {
            if let Some(n) = sizes.get_mut(leaf as usize) {
                *n += 1;
            }
        }
        let block = (FINE / 4) * (FINE / 4);
        assert!(sizes.contains(&block), "no whole coarse block");
        assert_eq!(area_grid(3, 2 * COARSE_BINS_PER_CELL), 8);
        let mut weights = vec![0.0; first_cell.len()];
        let mut sums = vec![Vector3::zeros(); first_cell.len()];
        for x in &points {
            let b = of_fine[bin(x, FINE)] as usize;
            weights[b] += 1.0;
            sums[b] += x;
        }
        let levels = coarse_levels(
            &pyramid,
            &first_cell,
            (&weights, &sums),
            &[2, 4],
            (3, start),
            points.len(),
            metric,
        );
        assert!(!levels.is_empty(), "{} summary bins", first_cell.len());
        for level in &levels {
            let total: f64 = level.weights.iter().sum();
            assert_eq!(total, points.len() as f64, "stage {}", level.up_to);
            // No level bin is left without axes, as one would be if a summary bin counted in
            // only one of the level bins it spans.
            assert!(level.first.iter().all(|&f| (f as usize) < first_cell.len()));
            assert!(
                level.weights.iter().all(|&w| w > 0.0),
                "stage {}",
                level.up_to
            );
            assert!(
                level
                    .of_bin
                    .iter()
                    .all(|&b| (b as usize) < level.points.len())
            );
        }
    }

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
            let summary = Summary::new(&points[..], None, 100, 24, metric).unwrap();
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
            let lists = || Searcher::new(&vectors, metric, None).into_neighbours();
            for with in [(&states[..], None), (&states[..], lists()), (&[][..], None)] {
                let (cells, nearest, distortion) =
                    summary.apply(&points[..], &vectors, with, metric);
                assert_brute_partition(&points, &vectors, (&cells, &nearest, distortion), metric);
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
            assert!(Summary::new(&points[..], None, 40, SUMMARY_BINS_PER_CELL, metric).is_some());
            let codebook = lbg(&points, 40, metric, &LbgConfig::default(), &mut rng);
            assert_eq!(codebook.vectors.len(), 40);
            assert_brute_partition(
                &points,
                &codebook.vectors,
                (&codebook.assignment, &codebook.nearest, codebook.distortion),
                metric,
            );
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
            pool.install(|| Summary::new(&points[..], None, 100, 128, Metric::Hemisphere).unwrap())
        };
        let (one, three) = (on(1), on(3));
        assert_eq!(one.points, three.points);
        assert_eq!(one.weights, three.weights);
        assert_eq!(one.spread, three.spread);
        assert_eq!(one.bin_of, three.bin_of);
        assert_eq!(one.radius, three.radius);
        assert_eq!(one.levels.len(), three.levels.len());
        for (a, b) in one.levels.iter().zip(&three.levels) {
            assert_eq!(a.points, b.points);
            assert_eq!(a.weights, b.weights);
            assert_eq!(a.of_bin, b.of_bin);
        }
    }

    /// The coarse levels are summaries of the same axes: each bin's point, weight and spread
    /// are its axes' mean, count and spread, so its distortion from any codevector is theirs;
    /// every level has at most half the bins of the next finer one and enough per codevector
    /// for the stages that train on it.
    #[test]
    fn coarse_levels_summarise_the_axes_for_every_splitting_stage() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        // Denser in one region, as real recordings are: the levels split there.
        let axes: Vec<Vector3<f64>> = (0..400_000)
            .map(|k| {
                let a = random_unit(&mut rng);
                if k % 3 == 0 {
                    (Vector3::new(0.3, 0.2, 0.9) + a * 0.1).normalize()
                } else {
                    a
                }
            })
            .collect();
        let metric = Metric::Hemisphere;
        let points = metric.prepare(&axes);
        let size = 300;
        let summary = Summary::new(&points[..], None, size, SUMMARY_BINS_PER_CELL, metric).unwrap();
        assert!(summary.levels.len() >= 3, "{} levels", summary.levels.len());
        let mut finer = summary.points.len();
        for level in summary.levels.iter().rev() {
            assert!(2 * level.points.len() <= finer);
            assert!(level.points.len() >= level.up_to * COARSE_BINS_PER_CELL / 2);
            assert!(level.up_to < size);
            finer = level.points.len();
            assert_eq!(level.of_bin.len(), summary.points.len());
            let total: f64 = level.weights.iter().sum();
            assert!((total - points.len() as f64).abs() < 1e-6);
            // Mean and count of each bin's axes, directly.
            let mut count = vec![0.0; level.points.len()];
            let mut sum = vec![Vector3::zeros(); level.points.len()];
            for (x, &b) in points.iter().zip(&summary.bin_of) {
                let l = level.of_bin[b as usize] as usize;
                count[l] += 1.0;
                sum[l] += x;
            }
            for (l, point) in level.points.iter().enumerate() {
                assert_eq!(count[l], level.weights[l]);
                assert!((sum[l] / count[l] - point).norm() < 1e-12);
                assert_eq!(level.of_bin[level.first[l] as usize] as usize, l);
            }
            let c = metric.prepare(&[random_unit(&mut rng)])[0];
            let direct: f64 = points.iter().map(|x| metric.distance(x, &c)).sum();
            let binned: f64 = (0..level.points.len())
                .map(|l| level.weights[l] * metric.distance(&level.points[l], &c) + level.spread[l])
                .sum();
            assert!(
                (binned - direct).abs() <= 1e-9 * direct,
                "{binned} {direct}"
            );
        }
        // Each stage short of the final size finds its level: the coarsest with room for it.
        for stage in [2, 16, 128, 256] {
            let level = summary.levels.iter().find(|l| l.up_to >= stage);
            assert!(level.is_some_and(|l| l.points.len() >= stage * COARSE_BINS_PER_CELL / 2));
        }
    }

    /// States inherited from a coarser level are what a full search finds.
    #[test]
    fn states_from_a_coarser_level_match_a_full_search() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let axes: Vec<Vector3<f64>> = (0..300_000).map(|_| random_unit(&mut rng)).collect();
            let points = metric.prepare(&axes);
            let summary =
                Summary::new(&points[..], None, 150, SUMMARY_BINS_PER_CELL, metric).unwrap();
            let vectors: Vec<Vector3<f64>> =
                metric.prepare(&(0..100).map(|_| random_unit(&mut rng)).collect::<Vec<_>>());
            let searcher = Searcher::new(&vectors, metric, None);
            let fine = summary.levels.len();
            for (coarse, finer) in [(0, 1), (0, fine), (fine - 1, fine)] {
                let at = |key: usize| {
                    summary
                        .levels
                        .get(key)
                        .map_or(&summary.points, |level| &level.points)
                };
                let states = full_search(at(coarse), &vectors, metric);
                let parent = summary.parents(coarse, finer);
                assert_eq!(parent.len(), at(finer).len());
                let inherited = search_from_parents(
                    at(finer),
                    &parent,
                    (at(coarse), &states),
                    &searcher,
                    metric,
                );
                for (x, state) in at(finer).iter().zip(&inherited) {
                    let brute = search(x, &vectors, metric);
                    assert_eq!(state.cell, brute.cell, "{metric:?} {coarse} -> {finer}");
                    assert!((state.upper - brute.upper).abs() < 1e-12);
                    // The bound on the rest holds.
                    for (k, c) in vectors.iter().enumerate() {
                        if k as u32 != state.cell && k as u32 != state.second {
                            assert!(metric.euclidean(x, c) >= state.rest - 1e-12);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn too_few_axes_or_too_few_directions_are_not_summarised() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let axes: Vec<Vector3<f64>> = (0..5_000).map(|_| random_unit(&mut rng)).collect();
        let points = Metric::Hemisphere.prepare(&axes);
        assert!(Summary::new(&points[..], None, 100, 24, Metric::Hemisphere).is_none());
        // 200,000 axes in ten exact directions fill ten bins on any grid.
        let directions: Vec<Vector3<f64>> = (0..10).map(|_| random_unit(&mut rng)).collect();
        let points: Vec<Vector3<f64>> = Metric::Hemisphere
            .prepare(&(0..200_000).map(|k| directions[k % 10]).collect::<Vec<_>>());
        assert!(Summary::new(&points[..], None, 100, 24, Metric::Hemisphere).is_none());
        // One axis that is not a unit vector (a zero or NaN axis) and the bounds would not
        // hold: the axes train as they are.
        let mut points = Metric::Axial.prepare(
            &(0..100_000)
                .map(|_| random_unit(&mut rng))
                .collect::<Vec<_>>(),
        );
        assert!(Summary::new(&points[..], None, 10, 24, Metric::Axial).is_some());
        for odd in [Vector3::zeros(), Vector3::new(f64::NAN, 0.0, 0.0)] {
            points[500] = odd;
            assert!(Summary::new(&points[..], None, 10, 24, Metric::Axial).is_none());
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
