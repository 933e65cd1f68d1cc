//! The LBG vector quantizer (Linde, Buzo and Gray 1980, the paper's reference [7]) for unit
//! rotation axes: grow the codebook by splitting, refine it by Lloyd iterations.

use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::stats::random_unit;

mod bounds;
mod search;
mod summary;
mod tally;

use bounds::*;
use search::*;
pub use summary::{SUMMARY_BINS_PER_CELL, fine_grid};
use tally::*;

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
    /// The command-line and CSV name.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Hemisphere => "hemisphere",
            Metric::Axial => "axial",
        }
    }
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
            Metric::Hemisphere => axes.iter().map(|a| self.prepared(a)).collect(),
            Metric::Axial => axes.to_vec(),
        }
    }

    /// One axis as [`Metric::prepare`] makes it.
    pub fn prepared(self, axis: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Metric::Hemisphere if axis.z < 0.0 => -axis,
            _ => *axis,
        }
    }
}

/// Default points per cell in the coarse stages. The coarse stages only seed the codebook that
/// the final stage refines on all points: measured on the samples (108/500, 190/1100, 270/600,
/// both metrics, before the coarse threshold), the final distortion is within -5% to +2% of
/// the all-points algorithm's and the Table 1 errors within 0.5%. 8 rather than 32 (the first
/// choice) takes a quarter less time at 190/1100 and 270/600 with codebooks as good.
pub const COARSE_POINTS_PER_CELL: usize = 8;

/// Default convergence threshold of the coarse stages. Their codebooks only seed the next
/// split, and iterating them to the final threshold mostly polishes cells that are split again
/// right after. Measured over 8 synthetic sequences at each of 108/500, 190/1100 and 270/600:
/// LBG needs 14 %, 21 % and 6 % fewer instructions on average (at most 1.3 % more on any of
/// the 24), the final distortion is the same on average (within -4 % to +6 % per sequence);
/// tested in selection.rs.
pub const COARSE_THRESHOLD: f64 = 0.03;

/// Parameters of the LBG algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LbgConfig {
    /// Lloyd iterations stop when the relative decrease of distortion falls below this.
    pub threshold: f64,
    /// Size of the random displacement that splits a codevector in two.
    pub perturbation: f64,
    /// At most this many Lloyd iterations after each split.
    pub max_iterations: usize,
    /// Splitting stages short of the final size train on every n-th point, keeping about this
    /// many points per cell (`None`: every stage on all points, the paper's algorithm). The
    /// final stage always trains on all points, so the last word is the full data's.
    pub coarse_points_per_cell: Option<usize>,
    /// Lloyd iterations of the splitting stages short of the final size stop at this relative
    /// decrease, or at `threshold` if that is larger (`None`: `threshold`, the paper's
    /// algorithm). The final stage always iterates to `threshold`.
    #[serde(default = "default_coarse_threshold")]
    pub coarse_threshold: Option<f64>,
    /// Large sets of axes are trained on as a weighted summary of about this many bins per
    /// codevector (the splitting stages short of the final size on coarser summaries of the
    /// same axes), and the codebook is then applied to every axis exactly (`None`: train on
    /// the axes). Axes as many but in too few directions to summarise train their final stage
    /// on every n-th axis, about this many per codevector, and are then assigned exactly too.
    /// The paper's algorithm on the axes (`coarse_points_per_cell: None`) never summarises.
    #[serde(default = "default_summary")]
    pub summary_bins_per_cell: Option<usize>,
}

fn default_summary() -> Option<usize> {
    Some(SUMMARY_BINS_PER_CELL)
}

fn default_coarse_threshold() -> Option<f64> {
    Some(COARSE_THRESHOLD)
}

impl LbgConfig {
    /// Bins per codevector of the summary, when this configuration summarises at all (the
    /// paper's training on the axes never does).
    fn summary_per_cell(&self) -> Option<usize> {
        self.summary_bins_per_cell
            .filter(|_| self.coarse_points_per_cell.is_some())
    }

    /// Whether `axes` axes for a codebook of `size` are many enough for [`lbg`] to train on a
    /// summary of them (the test on their count alone: axes in too few directions are still
    /// trained on as they are).
    pub fn summarises(&self, axes: usize, size: usize) -> bool {
        self.summary_per_cell()
            .is_some_and(|per_cell| summary::enough_axes(axes, size, per_cell))
    }
}

impl Default for LbgConfig {
    fn default() -> Self {
        LbgConfig {
            threshold: 1e-3,
            perturbation: 1e-3,
            max_iterations: 100,
            coarse_points_per_cell: Some(COARSE_POINTS_PER_CELL),
            coarse_threshold: default_coarse_threshold(),
            summary_bins_per_cell: default_summary(),
        }
    }
}

/// A cell's point nearest to its codevector and that point's distortion, `None` for an empty
/// cell.
pub type NearestPoint = Option<(usize, f64)>;

/// A trained codebook and the partition of the points it induces.
#[derive(Debug, Clone, PartialEq)]
pub struct Codebook {
    /// The codevectors.
    pub vectors: Vec<Vector3<f64>>,
    /// For each point, the index of its nearest codevector.
    pub assignment: Vec<u32>,
    /// For each codevector, the point of its cell nearest to it and that point's distortion
    /// (the first of equals), `None` for an empty cell: the real motion vq picks for the cell.
    pub nearest: Vec<NearestPoint>,
    /// The points' distortions about their codevectors, summed.
    pub distortion: f64,
    /// Total Lloyd iterations run.
    pub iterations: usize,
}

impl Codebook {
    /// Mean distortion of the points about their codevectors.
    pub fn mean_distortion(&self) -> f64 {
        self.distortion / self.assignment.len().max(1) as f64
    }
}

/// Points per chunk of [`assign_all`] for `len` points and `cells` cells, from those two alone
/// (so the same on any number of threads): enough chunks for both cores on a few tens of
/// thousands of points, at most 64, and at most 2^20 nearest-point slots in all (24 MB), since
/// each chunk keeps one per cell.
fn assign_chunk(len: usize, cells: usize) -> usize {
    let chunks = (len / 8192)
        .clamp(1, 64)
        .min((1 << 20) / cells.max(1))
        .max(1);
    len.div_ceil(chunks).max(1)
}

/// Writes each point's cell into `assignment` on every core, from `nearest(k)`, point k's cell
/// and distortion; returns each of the `cells` cells' nearest point (as [`Codebook::nearest`])
/// and the distortions' sum. Without a distortion per point kept: at 5,000 frames that was
/// 90 MB at the peak. Chunks of a fixed size are added in order, so the result does not depend
/// on the number of threads, and a later point replaces an earlier one only when strictly
/// nearer, so the first of equals stays.
pub(super) fn assign_all(
    assignment: &mut [u32],
    cells: usize,
    nearest: impl Fn(usize) -> (u32, f64) + Sync,
) -> (Vec<NearestPoint>, f64) {
    let offer = |best: &mut [NearestPoint], cell: u32, k: usize, d: f64| {
        if let Some(b) = best.get_mut(cell as usize)
            && d < b.map_or(f64::INFINITY, |(_, bd)| bd)
        {
            *b = Some((k, d));
        }
    };
    let chunk = assign_chunk(assignment.len(), cells);
    let parts: Vec<(Vec<NearestPoint>, f64)> = assignment
        .par_chunks_mut(chunk)
        .enumerate()
        .map(|(c, out)| {
            let mut best = vec![None; cells];
            let mut total = 0.0;
            for (i, slot) in out.iter_mut().enumerate() {
                let k = c * chunk + i;
                let (cell, d) = nearest(k);
                *slot = cell;
                total += d;
                offer(&mut best, cell, k, d);
            }
            (best, total)
        })
        .collect();
    let mut best = vec![None; cells];
    let mut total = 0.0;
    for (part, sum) in parts {
        for (cell, found) in part.into_iter().enumerate() {
            if let Some((k, d)) = found {
                offer(&mut best, cell as u32, k, d);
            }
        }
        total += sum;
    }
    (best, total)
}

/// Trains a codebook of `size` vectors on `points` (already prepared for the metric).
///
/// The codebook starts as the centroid of all points and doubles by splitting each codevector
/// with a small random displacement; when doubling would overshoot `size`, only the cells of
/// highest distortion are split. After each split, Lloyd iterations run until the relative
/// change of distortion drops below the threshold; an empty cell is re-seeded with the point
/// furthest from its codevector in the cell of highest distortion.
///
/// Assignment uses Hamerly's bounds, with each point's runner-up kept by name: a point nearer
/// to its codevector than to its runner-up and than a lower bound on every other codevector
/// keeps its cell without a search (or passes to the runner-up). The result is the same
/// partition as a brute-force search (up to exact ties).
pub fn lbg(
    points: &[Vector3<f64>],
    size: usize,
    metric: Metric,
    config: &LbgConfig,
    rng: &mut ChaCha8Rng,
) -> Codebook {
    lbg_on_grid(points, None, size, metric, config, rng)
}

/// Points that LBG reads where they are: a slice, or axes read in place and prepared for the
/// metric on the way ([`crate::select::vq_on_grid`]'s candidates), so that large sets need no
/// copy when they train on a summary.
pub(crate) trait PointSource: Sync {
    /// How many points.
    fn len(&self) -> usize;
    /// Point k, for k below `len`.
    fn at(&self, k: usize) -> Vector3<f64>;
    /// The points as a slice, when they are one.
    fn as_slice(&self) -> Option<&[Vector3<f64>]> {
        None
    }
}

impl PointSource for [Vector3<f64>] {
    fn len(&self) -> usize {
        <[Vector3<f64>]>::len(self)
    }

    fn at(&self, k: usize) -> Vector3<f64> {
        self[k]
    }

    fn as_slice(&self) -> Option<&[Vector3<f64>]> {
        Some(self)
    }
}

/// [`lbg`] with each point's bin on the summary's finest grid already known ([`fine_grid`]
/// of the points): the same codebook, without binning the points again.
pub fn lbg_on_grid(
    points: &[Vector3<f64>],
    grid: Option<&[u32]>,
    size: usize,
    metric: Metric,
    config: &LbgConfig,
    rng: &mut ChaCha8Rng,
) -> Codebook {
    lbg_on_source(points, grid, size, metric, config, rng)
}

/// [`lbg_on_grid`] on points read through `source`: a summary reads them in place, training
/// on the points themselves gathers them first.
pub(crate) fn lbg_on_source<S: PointSource + ?Sized>(
    source: &S,
    grid: Option<&[u32]>,
    size: usize,
    metric: Metric,
    config: &LbgConfig,
    rng: &mut ChaCha8Rng,
) -> Codebook {
    // A pass is a few hundred microseconds of work for both cores. From a thread outside
    // rayon's pool, every pass would hand its work to the pool and sleep until it is done, two
    // thread wake-ups per pass (34,000 context switches in 40 runs at 190/1100, against 4,000
    // from inside the pool); on a worker, a pass only lets the other worker take half.
    rayon::scope(|_| {
        let summary = config
            .summary_per_cell()
            .and_then(|per_cell| summary::Summary::new(source, grid, size, per_cell, metric));
        let Some(summary) = summary else {
            // Axes enough to summarise that the summary declined lie in too few directions
            // (a recording turning about one axis): on all of them the final stage took 37
            // passes and 2.1 s at 1,500 frames. Its codebook is trained on a sample instead,
            // as many axes per codevector as the summary would have had bins, and then
            // applied to every axis exactly.
            let final_per_cell = config
                .summary_per_cell()
                .filter(|_| config.summarises(source.len(), size));
            let gathered: Vec<Vector3<f64>>;
            let points = match source.as_slice() {
                Some(points) => points,
                None => {
                    gathered = (0..source.len())
                        .into_par_iter()
                        .with_min_len(8192)
                        .map(|k| source.at(k))
                        .collect();
                    &gathered
                }
            };
            let set = Set::Points(points, final_per_cell);
            return train(set, size, metric, config, rng).0;
        };
        let (trained, states, lists) = train(Set::Summary(&summary), size, metric, config, rng);
        let (assignment, nearest, distortion) =
            summary.apply(source, &trained.vectors, (&states, lists), metric);
        Codebook {
            vectors: trained.vectors,
            assignment,
            nearest,
            distortion,
            iterations: trained.iterations,
        }
    })
}

/// What a codebook trains on.
#[derive(Clone, Copy)]
enum Set<'a> {
    /// The points themselves; the coarse stages on every n-th
    /// (`LbgConfig::coarse_points_per_cell`), the final stage too when a number of points per
    /// codevector is given.
    Points(&'a [Vector3<f64>], Option<usize>),
    /// A summary's bins; the coarse stages on its coarser levels.
    Summary(&'a summary::Summary),
}

impl<'a> Set<'a> {
    /// Which points a stage of `target` codevectors (of `size` in the end) trains on: for
    /// points the stride of the sample, 1 for all; for a summary the index of its level, one
    /// past the last for its bins.
    fn key(self, target: usize, size: usize, config: &LbgConfig) -> usize {
        match self {
            Set::Points(points, final_per_cell) => {
                let per_cell = match config.coarse_points_per_cell {
                    Some(per_cell) if target < size => Some(per_cell),
                    _ => final_per_cell,
                };
                per_cell.map_or(1, |per_cell| {
                    (points.len() / (target.max(1) * per_cell.max(1))).max(1)
                })
            }
            Set::Summary(summary) => summary
                .levels
                .iter()
                .position(|level| target < size && level.up_to >= target)
                .unwrap_or(summary.levels.len()),
        }
    }

    /// The finest key: all points, or the summary's bins.
    fn finest(self) -> usize {
        match self {
            Set::Points(..) => 1,
            Set::Summary(summary) => summary.levels.len(),
        }
    }

    /// The points of `key` and their weights; `sample` holds the strided points for a key
    /// above 1.
    fn at(self, key: usize, sample: &'a [Vector3<f64>]) -> (&'a [Vector3<f64>], Weights<'a>) {
        match self {
            Set::Points(points, _) => (if key > 1 { sample } else { points }, Weights(None)),
            Set::Summary(summary) => match summary.levels.get(key) {
                Some(level) => (
                    &level.points,
                    Weights(Some((&level.weights, &level.spread))),
                ),
                None => (
                    &summary.points,
                    Weights(Some((&summary.weights, &summary.spread))),
                ),
            },
        }
    }
}

/// Trains the codebook (see [`lbg`]); with each point's final state (its cell, runner-up and
/// bounds) and the last neighbour lists, both for the final codebook.
fn train(
    set: Set,
    size: usize,
    metric: Metric,
    config: &LbgConfig,
    rng: &mut ChaCha8Rng,
) -> (Codebook, Vec<PointState>, Option<Neighbours>) {
    let (points, _) = set.at(set.finest(), &[]);
    let size = size.min(points.len()).max(1);
    // The points the current stage trains on (`Set::key`). Axes start on all of them (one
    // codevector, no search) and move to a sample; a summary starts on the level of the first
    // stage. Coarse stages on a strided sample of the bins (a lattice in grid order) ended up
    // to 6 % above the paper's training on some seeds, so a summary's coarse stages train on
    // coarser summaries instead.
    let mut key = match set {
        Set::Points(..) => 1,
        Set::Summary(_) => set.key(2, size, config),
    };
    let mut sample: Vec<Vector3<f64>> = Vec::new();
    let (first, first_weights) = set.at(key, &[]);
    let mut vectors = vec![centroid_of_all(first, first_weights, metric)];
    let mut states = full_search(first, &vectors, metric);
    let mut iterations = 0;
    // The last stage's neighbour lists, still valid for its final codebook.
    let mut lists: Option<Neighbours> = None;
    while vectors.len() < size && !points.is_empty() {
        let split_count = vectors.len().min(size - vectors.len());
        let target = vectors.len() + split_count;
        let wanted = set.key(target, size, config);
        if wanted != key {
            let previous = std::mem::take(&mut states);
            let searcher = Searcher::new(&vectors, metric, lists.take());
            states = match set {
                Set::Points(points, _) => {
                    if wanted > 1 {
                        sample = points.iter().step_by(wanted).copied().collect();
                    }
                    let working = if wanted > 1 { &sample[..] } else { points };
                    search_from(working, wanted, &(previous, key), &searcher, metric)
                }
                Set::Summary(summary) => {
                    let (coarse, _) = set.at(key, &[]);
                    let (finer, _) = set.at(wanted, &[]);
                    let parent = summary.parents(key, wanted);
                    search_from_parents(finer, &parent, (coarse, &previous), &searcher, metric)
                }
            };
            key = wanted;
        }
        let (working, weights) = set.at(key, &sample);
        let cell_distortion = cell_sums(&states, weights, vectors.len(), metric);
        let mut order: Vec<usize> = (0..vectors.len()).collect();
        order.sort_by(|&a, &b| {
            cell_distortion[b]
                .total_cmp(&cell_distortion[a])
                .then(a.cmp(&b))
        });
        let mut twins: Vec<Option<u32>> = vec![None; vectors.len()];
        let mut displacement = 0.0f64;
        for &cell in order.iter().take(split_count) {
            let offset = random_unit(rng) * config.perturbation;
            let base = vectors[cell];
            let (plus, minus) = (
                metric_normalize(base + offset, metric),
                metric_normalize(base - offset, metric),
            );
            displacement = displacement
                .max(metric.movement(&base, &plus))
                .max(metric.movement(&base, &minus));
            vectors[cell] = plus;
            twins[cell] = Some(vectors.len() as u32);
            vectors.push(minus);
        }
        let searcher = Searcher::new(&vectors, metric, None);
        let mut tally =
            searcher.reassign_split(working, weights, &twins, displacement, metric, &mut states);
        let mut neighbours = searcher.into_neighbours();
        let threshold = match config.coarse_threshold {
            Some(coarse) if target < size => coarse.max(config.threshold),
            _ => config.threshold,
        };
        let mut previous = f64::INFINITY;
        for _ in 0..config.max_iterations.max(1) {
            iterations += 1;
            let total = tally.total;
            let converged =
                total <= 0.0 || (previous.is_finite() && (previous - total) <= threshold * total);
            if converged {
                break;
            }
            previous = total;
            let before = vectors.clone();
            update(working, &states, &tally, &mut vectors, metric);
            let moved: Vec<f64> = before
                .iter()
                .zip(&vectors)
                .map(|(old, new)| metric.movement(old, new))
                .collect();
            if let Some(n) = neighbours.as_mut() {
                n.drifted(&moved);
            }
            let previous_lists = neighbours.take();
            (neighbours, tally) = reassign(
                working,
                weights,
                &vectors,
                metric,
                &moved,
                &mut states,
                previous_lists,
            );
        }
        lists = neighbours;
    }
    if key != set.finest() {
        // Trained on a sample: every point's nearest codevector, once.
        let searcher = Searcher::new(&vectors, metric, lists.take());
        states = nearest_of_all(points, &searcher, metric);
        lists = searcher.into_neighbours();
    }
    let mut assignment = vec![0; states.len()];
    let (nearest, distortion) = assign_all(&mut assignment, vectors.len(), |k| {
        // As many states as points.
        states
            .get(k)
            .map_or((u32::MAX, 0.0), |s| (s.cell, metric.distortion(s.upper)))
    });
    let codebook = Codebook {
        assignment,
        nearest,
        distortion,
        vectors,
        iterations,
    };
    (codebook, states, lists)
}

impl Metric {
    /// The Euclidean distance of `x` to a codevector, or for the axial metric to the nearer of
    /// ±c (√(2-2|x·c|) for unit vectors); it obeys the triangle inequality that the bounds need.
    fn euclidean(self, x: &Vector3<f64>, c: &Vector3<f64>) -> f64 {
        match self {
            Metric::Hemisphere => (x - c).norm(),
            Metric::Axial => (2.0 - 2.0 * x.dot(c).abs()).max(0.0).sqrt(),
        }
    }

    /// The distortion for a Euclidean distance: d² for the hemisphere, 1-|x·c| = d²/2 for the
    /// axial metric.
    fn distortion(self, euclidean: f64) -> f64 {
        match self {
            Metric::Hemisphere => euclidean * euclidean,
            Metric::Axial => euclidean * euclidean / 2.0,
        }
    }

    /// How far a codevector moved, as far as the distances above can change by it.
    fn movement(self, old: &Vector3<f64>, new: &Vector3<f64>) -> f64 {
        match self {
            Metric::Hemisphere => (old - new).norm(),
            Metric::Axial => (old - new).norm().min((old + new).norm()),
        }
    }
}

fn metric_normalize(v: Vector3<f64>, metric: Metric) -> Vector3<f64> {
    match metric {
        Metric::Hemisphere => v,
        Metric::Axial => v.try_normalize(0.0).unwrap_or(Vector3::z()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_axes(n: usize, seed: u64) -> Vec<Vector3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| random_unit(&mut rng)).collect()
    }

    /// That a partition of `points` by `vectors` is brute force's: every point's cell, each
    /// cell's nearest point (the first of equals) with its distortion, and the distortions' sum.
    pub(super) fn assert_brute_partition(
        points: &[Vector3<f64>],
        vectors: &[Vector3<f64>],
        (assignment, nearest, distortion): (&[u32], &[NearestPoint], f64),
        metric: Metric,
    ) {
        assert_eq!(assignment.len(), points.len());
        assert_eq!(nearest.len(), vectors.len());
        let mut best: Vec<NearestPoint> = vec![None; vectors.len()];
        let mut total = 0.0;
        for (p, x) in points.iter().enumerate() {
            let brute = search(x, vectors, metric);
            assert_eq!(assignment[p], brute.cell, "{metric:?} point {p}");
            let d = metric.distortion(brute.upper);
            total += d;
            let b = &mut best[brute.cell as usize];
            if d < b.map_or(f64::INFINITY, |(_, bd)| bd) {
                *b = Some((p, d));
            }
        }
        assert_eq!(nearest, &best[..], "{metric:?}: each cell's nearest point");
        assert!(
            (distortion - total).abs() <= 1e-12 * total.max(1.0),
            "{metric:?}: {distortion} against {total}"
        );
    }

    #[test]
    fn the_partition_of_every_point_keeps_the_first_of_equals_on_any_number_of_threads() {
        // More points than a chunk, with a cell's nearest point repeated in a later chunk.
        let n = 2 * assign_chunk(1_000_000, 4) + 5;
        assert!(n / assign_chunk(n, 4) >= 2, "several chunks");
        // Chunks for both cores on small sets, and bounded slots for large codebooks.
        assert_eq!(60_000usize.div_ceil(assign_chunk(60_000, 100)), 7);
        assert!(10_000_000usize.div_ceil(assign_chunk(10_000_000, 100_000)) <= 10);
        let at = |k: usize| {
            (
                (k % 3) as u32,
                if k % 3 == 1 {
                    0.5
                } else {
                    1.0 + (k % 7) as f64
                },
            )
        };
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut assignment = vec![0; n];
            let (nearest, total) = pool.install(|| assign_all(&mut assignment, 4, at));
            assert!(assignment.iter().enumerate().all(|(k, &c)| c == at(k).0));
            // Cell 0: distortion 1 first at k = 0 (k % 7 == 0); cell 1: 0.5 first at k = 1;
            // cell 2: 1 + 2 % 7 ... the least is at k = 14 (14 % 3 == 2, 14 % 7 == 0).
            assert_eq!(
                nearest,
                vec![Some((0, 1.0)), Some((1, 0.5)), Some((14, 1.0)), None]
            );
            let sequential: f64 = (0..n).map(|k| at(k).1).sum();
            assert!(
                (total - sequential).abs() < 1e-9 * sequential,
                "{threads} threads"
            );
        }
    }

    #[test]
    fn bounded_reassignment_matches_brute_force() {
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let points = metric.prepare(&random_axes(3000, 7));
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let codebook = lbg(&points, 77, metric, &LbgConfig::default(), &mut rng);
            assert_eq!(codebook.vectors.len(), 77);
            assert_brute_partition(
                &points,
                &codebook.vectors,
                (&codebook.assignment, &codebook.nearest, codebook.distortion),
                metric,
            );
            for x in &points {
                let brute = search(x, &codebook.vectors, metric);
                assert!(
                    (metric.distortion(brute.upper)
                        - metric.distance(x, &codebook.vectors[brute.cell as usize]))
                    .abs()
                        < 1e-12
                );
            }
        }
    }

    /// Clustered axes (a few tight bundles, as a recording with few motion directions gives)
    /// and a codebook near the number of points: cells split, empty and are re-seeded, the
    /// neighbour lists go stale often, and the runner-up takes points over.
    #[test]
    fn bounds_hold_on_clustered_axes_and_large_codebooks() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let centres = random_axes(6, 12);
        let axes: Vec<Vector3<f64>> = (0..4000)
            .map(|p| {
                let spread = if p % 2 == 0 { 0.02 } else { 0.2 };
                (centres[p % 6] + random_unit(&mut rng) * spread * rng.random_range(0.0..1.0))
                    .normalize()
            })
            .collect();
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let points = metric.prepare(&axes);
            for size in [20, 900, 2500] {
                let mut rng = ChaCha8Rng::seed_from_u64(size as u64);
                let codebook = lbg(&points, size, metric, &LbgConfig::default(), &mut rng);
                for (p, x) in points.iter().enumerate() {
                    let brute = search(x, &codebook.vectors, metric);
                    let got = codebook.assignment[p] as usize;
                    // Exact ties may go either way; anything else must be the nearest.
                    let d = metric.euclidean(x, &codebook.vectors[got]);
                    assert!(
                        got == brute.cell as usize || d == brute.upper,
                        "{metric:?} size {size} point {p}: cell {got} at {d}, nearest {} at {}",
                        brute.cell,
                        brute.upper
                    );
                }
            }
        }
    }

    #[test]
    fn every_cell_is_used_when_points_are_distinct() {
        let points = Metric::Hemisphere.prepare(&random_axes(500, 2));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let codebook = lbg(
            &points,
            300,
            Metric::Hemisphere,
            &LbgConfig::default(),
            &mut rng,
        );
        let mut used = vec![false; 300];
        for &a in &codebook.assignment {
            used[a as usize] = true;
        }
        let empty = used.iter().filter(|u| !**u).count();
        assert!(empty <= 3, "{empty} empty cells");
    }

    #[test]
    fn distortion_falls_as_the_codebook_grows() {
        let points = Metric::Axial.prepare(&random_axes(2000, 4));
        let distortion = |k| {
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            lbg(&points, k, Metric::Axial, &LbgConfig::default(), &mut rng).mean_distortion()
        };
        let (d8, d64, d256) = (distortion(8), distortion(64), distortion(256));
        assert!(d8 > 2.0 * d64 && d64 > 2.0 * d256, "{d8} {d64} {d256}");
    }
}
