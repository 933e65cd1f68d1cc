//! The LBG vector quantizer (Linde, Buzo and Gray 1980, the paper's reference [7]) for unit
//! rotation axes: grow the codebook by splitting, refine it by Lloyd iterations.

use std::num::NonZero;
use std::sync::OnceLock;

use kiddo::{Eytzinger, KdTree, SquaredEuclidean, VecOfArenas};
use nalgebra::{Matrix3, Vector3};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::stats::random_unit;

/// A k-d tree of the codevectors: kiddo's immutable tree with leaves of 16 instead of its
/// default 32, which measured 1-5 % fewer instructions for these short neighbour queries.
type Tree = KdTree<f64, u32, Eytzinger, VecOfArenas<f64, u32, 3, 16>, 3, 16>;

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
            Metric::Hemisphere => axes
                .iter()
                .map(|a| if a.z < 0.0 { -a } else { *a })
                .collect(),
            Metric::Axial => axes.to_vec(),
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
}

fn default_coarse_threshold() -> Option<f64> {
    Some(COARSE_THRESHOLD)
}

impl Default for LbgConfig {
    fn default() -> Self {
        LbgConfig {
            threshold: 1e-3,
            perturbation: 1e-3,
            max_iterations: 100,
            coarse_points_per_cell: Some(COARSE_POINTS_PER_CELL),
            coarse_threshold: default_coarse_threshold(),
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
    // A pass is a few hundred microseconds of work for both cores. From a thread outside
    // rayon's pool, every pass would hand its work to the pool and sleep until it is done, two
    // thread wake-ups per pass (34,000 context switches in 40 runs at 190/1100, against 4,000
    // from inside the pool); on a worker, a pass only lets the other worker take half.
    rayon::scope(|_| train(points, size, metric, config, rng))
}

fn train(
    points: &[Vector3<f64>],
    size: usize,
    metric: Metric,
    config: &LbgConfig,
    rng: &mut ChaCha8Rng,
) -> Codebook {
    let size = size.min(points.len()).max(1);
    let mut vectors = vec![centroid_of_all(points, metric)];
    // The points the current stage trains on: all of them, or every `stride`-th.
    let mut stride = 1;
    let mut sample: Vec<Vector3<f64>> = Vec::new();
    let mut states = full_search(points, &vectors, metric);
    let mut iterations = 0;
    // The last stage's neighbour lists, still valid for its final codebook.
    let mut lists: Option<Neighbours> = None;
    while vectors.len() < size && !points.is_empty() {
        let split_count = vectors.len().min(size - vectors.len());
        let target = vectors.len() + split_count;
        let wanted = match config.coarse_points_per_cell {
            Some(per_cell) if target < size => (points.len() / (target * per_cell.max(1))).max(1),
            _ => 1,
        };
        if wanted != stride {
            let previous = (std::mem::take(&mut states), stride);
            stride = wanted;
            if stride > 1 {
                sample = points.iter().step_by(stride).copied().collect();
            }
            let working = if stride > 1 { &sample[..] } else { points };
            let searcher = Searcher::new(&vectors, metric, lists.take());
            states = search_from(working, stride, &previous, &searcher, metric);
        }
        let working = if stride > 1 { &sample[..] } else { points };
        let cell_distortion = cell_sums(&states, vectors.len(), metric);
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
        let mut tally = searcher.reassign_split(working, &twins, displacement, metric, &mut states);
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
                &vectors,
                metric,
                &moved,
                &mut states,
                previous_lists,
            );
        }
        lists = neighbours;
    }
    if stride > 1 {
        states = full_search(points, &vectors, metric);
    }
    Codebook {
        assignment: states.iter().map(|s| s.cell).collect(),
        distances: states.iter().map(|s| metric.distortion(s.upper)).collect(),
        vectors,
        iterations,
    }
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

/// A point's cell, its runner-up and a bound on the rest (Hamerly's bounds with the runner-up
/// kept by name): `upper` is the exact distance to the codevector of `cell` after every pass,
/// `rest` a lower bound on the distance to every codevector other than `cell` and `second`.
///
/// A point near the border of two cells keeps both distances exact, which costs two distances
/// a pass; only a point near a third cell needs a search. With one lower bound for all other
/// codevectors, nine in ten searches found the point's cell unchanged.
#[derive(Debug, Clone, Copy)]
struct PointState {
    cell: u32,
    second: u32,
    upper: f64,
    rest: f64,
}

/// The three nearest codevectors offered so far; ties go to the first offered.
#[derive(Debug, Clone, Copy)]
struct Nearest {
    first: (u32, f64),
    second: (u32, f64),
    third: f64,
}

impl Nearest {
    fn new(cell: u32, distance: f64) -> Nearest {
        Nearest {
            first: (cell, distance),
            second: (cell, f64::INFINITY),
            third: f64::INFINITY,
        }
    }

    fn offer(&mut self, cell: u32, distance: f64) {
        if distance < self.first.1 {
            self.third = self.second.1;
            self.second = self.first;
            self.first = (cell, distance);
        } else if distance < self.second.1 {
            self.third = self.second.1;
            self.second = (cell, distance);
        } else if distance < self.third {
            self.third = distance;
        }
    }

    /// The state, with `unseen` a lower bound on the distance to every codevector not offered.
    fn state(self, unseen: f64) -> PointState {
        PointState {
            cell: self.first.0,
            second: self.second.0,
            upper: self.first.1,
            rest: self.third.min(unseen),
        }
    }
}

fn metric_normalize(v: Vector3<f64>, metric: Metric) -> Vector3<f64> {
    match metric {
        Metric::Hemisphere => v,
        Metric::Axial => v.try_normalize(0.0).unwrap_or(Vector3::z()),
    }
}

/// Nearest, second- and third-nearest codevector of one point by brute force; ties go to the
/// lower index.
fn search(x: &Vector3<f64>, vectors: &[Vector3<f64>], metric: Metric) -> PointState {
    let mut near = Nearest::new(0, f64::INFINITY);
    for (k, c) in vectors.iter().enumerate() {
        near.offer(k as u32, metric.euclidean(x, c));
    }
    near.state(f64::INFINITY)
}

/// Finds the nearest and second-nearest codevector of a point: by brute force for small
/// codebooks, through a k-d tree of the codevectors (and, for the axial metric, their
/// negations) for large ones.
enum Searcher<'a> {
    Brute(&'a [Vector3<f64>]),
    Tree {
        vectors: &'a [Vector3<f64>],
        metric: Metric,
        /// Built when first needed: kept neighbour lists settle almost every search, so most
        /// passes need no tree.
        tree: OnceLock<Option<Box<Tree>>>,
        neighbours: Neighbours,
    },
}

/// Each codevector's nearest other codevectors, and a radius within which there are no others.
///
/// The lists are kept while codevectors move a little: the radius then shrinks by the drift of
/// the codevector and the largest drift of any other, which keeps the guarantee exact.
struct Neighbours {
    /// `NEIGHBOURS` cell indices per cell, nearest first.
    cells: Vec<u32>,
    /// Their distances from the cell's codevector when built (infinite for padding).
    distances: Vec<f64>,
    /// When built, every codevector not in a cell's list was at least this far from it.
    radius: Vec<f64>,
    /// How far each codevector moved since.
    drift: Vec<f64>,
    /// The largest drift.
    max_drift: f64,
    /// The mean radius when built, to tell when the lists have gone stale.
    mean_radius: f64,
}

impl Neighbours {
    /// Every codevector outside cell k's list is at least this far from codevector k.
    fn radius(&self, k: usize) -> Option<f64> {
        let (r, d) = (self.radius.get(k)?, self.drift.get(k)?);
        Some(r - d - self.max_drift)
    }

    /// Cell k's list, the distances it was built with, and how much nearer to codevector k
    /// than that any of its members can have come since.
    fn list(&self, k: usize) -> Option<(&[u32], &[f64], f64)> {
        let range = k * NEIGHBOURS..(k + 1) * NEIGHBOURS;
        let (cells, built) = (self.cells.get(range.clone())?, self.distances.get(range)?);
        Some((cells, built, self.drift.get(k)? + self.max_drift))
    }

    fn drifted(&mut self, moved: &[f64]) {
        for (d, m) in self.drift.iter_mut().zip(moved) {
            *d += m;
            self.max_drift = self.max_drift.max(*d);
        }
    }

    /// Rebuilding costs a tree query per codevector; it pays once drift has eaten into the radii.
    fn stale(&self) -> bool {
        self.max_drift.is_nan() || 4.0 * self.max_drift >= self.mean_radius
    }
}

/// How many neighbours the local search tries before falling back to the tree.
const NEIGHBOURS: usize = 14;

/// Codebooks at least this large are searched through a k-d tree.
const TREE_FROM: usize = 32;

/// Subtrees of at least this many codevectors are built on both cores.
const PARALLEL_TREE_FROM: usize = 256;

/// A k-d tree of the codevectors (and, for the axial metric, their negations: entry k + i is
/// -c_i).
fn build_tree(vectors: &[Vector3<f64>], metric: Metric) -> Option<Box<Tree>> {
    let mut entries: Vec<[f64; 3]> = vectors.iter().map(|v| [v.x, v.y, v.z]).collect();
    if metric == Metric::Axial {
        entries.extend(vectors.iter().map(|v| [-v.x, -v.y, -v.z]));
    }
    Tree::builder()
        .with_parallel_construction_threshold(PARALLEL_TREE_FROM)
        .build_from_slice(&entries)
        .ok()
        .map(Box::new)
}

impl<'a> Searcher<'a> {
    /// `previous`: the lists of these codevectors from the last pass, kept unless stale; stale
    /// ones still bound how far each codevector's new list reaches, which narrows the queries.
    fn new(
        vectors: &'a [Vector3<f64>],
        metric: Metric,
        previous: Option<Neighbours>,
    ) -> Searcher<'a> {
        if vectors.len() < TREE_FROM {
            return Searcher::Brute(vectors);
        }
        let previous = previous.filter(|n| n.radius.len() == vectors.len());
        let hint = match previous {
            Some(neighbours) if !neighbours.stale() => {
                return Searcher::Tree {
                    vectors,
                    metric,
                    tree: OnceLock::new(),
                    neighbours,
                };
            }
            other => other,
        };
        let Some(tree) = build_tree(vectors, metric) else {
            return Searcher::Brute(vectors);
        };
        let k = vectors.len();
        // Written in place, one list per task: no list of its own to allocate and gather.
        let mut cells = vec![0u32; k * NEIGHBOURS];
        let mut distances = vec![f64::INFINITY; k * NEIGHBOURS];
        let mut radius = vec![f64::INFINITY; k];
        cells
            .par_chunks_mut(NEIGHBOURS)
            .zip(distances.par_chunks_mut(NEIGHBOURS))
            .zip(radius.par_iter_mut())
            .zip(vectors.par_iter())
            .enumerate()
            .for_each(|(own, (((list, built), radius), c))| {
                // Its own entry and the list (the radius is then the last one's distance); for
                // the axial metric both entries of a cell (±c) can appear, so twice as many.
                let asked = match metric {
                    Metric::Hemisphere => NEIGHBOURS + 1,
                    Metric::Axial => 2 * NEIGHBOURS + 2,
                };
                let asked = NonZero::new(asked).unwrap_or(NonZero::<usize>::MIN);
                // The old list's members are still within its last distance plus the drift of
                // both ends, so the new list lies within that too.
                let reach = hint.as_ref().and_then(|n| {
                    let (_, built, shrink) = n.list(own)?;
                    let reach = built.last()? + shrink;
                    reach.is_finite().then_some(reach * (1.0 + 1e-9) + 1e-12)
                });
                let at = [c.x, c.y, c.z];
                let query = tree.query(&at).nearest_n::<SquaredEuclidean<f64>>(asked);
                let found = match reach {
                    Some(reach) => query
                        .within::<SquaredEuclidean<f64>>(reach * reach)
                        .execute(),
                    None => query.execute(),
                };
                let mut filled = 0;
                let mut edge = None;
                for item in &found {
                    let cell = item.item as usize % k;
                    let seen = list
                        .get(..filled)
                        .is_some_and(|l| l.contains(&(cell as u32)));
                    if cell == own || seen {
                        continue;
                    }
                    let distance = item.distance.max(0.0).sqrt();
                    match (list.get_mut(filled), built.get_mut(filled)) {
                        (Some(l), Some(b)) => {
                            (*l, *b) = (cell as u32, distance);
                            filled += 1;
                        }
                        _ => {
                            edge = Some(distance);
                            break;
                        }
                    }
                }
                // Padding: the cell itself, infinitely far.
                for l in list.iter_mut().skip(filled) {
                    *l = own as u32;
                }
                // Every entry not returned is at least as far as the last one returned, or
                // beyond the reach when fewer were found than asked (infinitely far without
                // one: the tree holds no others).
                *radius = edge.unwrap_or(if found.len() == asked.get() {
                    found
                        .last()
                        .map_or(0.0, |item| item.distance.max(0.0).sqrt())
                } else {
                    reach.unwrap_or(f64::INFINITY)
                });
            });
        let finite: Vec<f64> = radius.iter().copied().filter(|r| r.is_finite()).collect();
        let neighbours = Neighbours {
            cells,
            distances,
            mean_radius: finite.iter().sum::<f64>() / finite.len().max(1) as f64,
            drift: vec![0.0; radius.len()],
            max_drift: 0.0,
            radius,
        };
        Searcher::Tree {
            vectors,
            metric,
            tree: OnceLock::from(Some(tree)),
            neighbours,
        }
    }

    /// Nearest and second-nearest codevector of a point that was last in cell `previous`:
    /// first among that cell's neighbours, which settles it when the best found is nearer than
    /// any codevector outside the list can be; otherwise by a full search. `rest` then bounds
    /// the third-nearest and everything the search did not look at.
    fn search_near(&self, x: &Vector3<f64>, previous: usize, metric: Metric) -> PointState {
        // A point that left its cell's neighbourhood is most likely near the best cell found
        // there: one more local search from that cell before the tree.
        let mut from = previous;
        for _ in 0..2 {
            match self.search_list(x, from, metric) {
                Ok(state) => return state,
                Err(best) if best != from => from = best,
                Err(_) => break,
            }
        }
        self.search(x, metric)
    }

    /// The local search from cell `previous`: the state if it settles the point, otherwise the
    /// best cell it found.
    fn search_list(
        &self,
        x: &Vector3<f64>,
        previous: usize,
        metric: Metric,
    ) -> Result<PointState, usize> {
        let Searcher::Tree {
            vectors,
            neighbours,
            ..
        } = self
        else {
            return Err(previous);
        };
        // `shrink`: how much nearer a neighbour may have come since the lists were built.
        let (Some(own), Some(radius), Some((list, built, shrink))) = (
            vectors.get(previous),
            neighbours.radius(previous),
            neighbours.list(previous),
        ) else {
            return Err(previous);
        };
        let d_own = metric.euclidean(x, own);
        // Any codevector outside the list is at least radius - d_own from x.
        let outside = radius - d_own;
        let mut near = Nearest::new(previous as u32, d_own);
        let mut unseen = outside;
        for (&cell, &built) in list.iter().zip(built) {
            // Triangle inequality: no neighbour from here on can be nearer than this, and the
            // list is sorted by the distance it was built with.
            let beyond = built - shrink - d_own;
            if beyond >= near.second.1 {
                unseen = unseen.min(beyond);
                break;
            }
            if cell as usize == previous {
                continue;
            }
            let d = vectors
                .get(cell as usize)
                .map_or(f64::INFINITY, |c| metric.euclidean(x, c));
            near.offer(cell, d);
        }
        if near.first.1 <= outside {
            Ok(near.state(unseen))
        } else {
            Err(near.first.0 as usize)
        }
    }

    /// A lower bound on the distance from codevector k to its nearest other codevector.
    fn nearest_other_bound(&self, k: usize, metric: Metric) -> f64 {
        let Some(own) = self.vectors().get(k) else {
            return 0.0;
        };
        match self {
            Searcher::Brute(vectors) => vectors
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != k)
                .map(|(_, c)| metric.movement(own, c))
                .fold(f64::INFINITY, f64::min),
            Searcher::Tree {
                vectors,
                neighbours,
                ..
            } => {
                // The nearest is in the list, or outside it and at least the radius away.
                let Some((list, built, shrink)) = neighbours.list(k) else {
                    return 0.0;
                };
                let mut nearest = neighbours.radius(k).unwrap_or(0.0);
                for (&j, &built) in list.iter().zip(built) {
                    // Sorted by the distance when built: none further on can be nearer.
                    if built - shrink >= nearest {
                        break;
                    }
                    if let Some(c) = vectors.get(j as usize).filter(|_| j as usize != k) {
                        nearest = nearest.min(metric.movement(own, c));
                    }
                }
                nearest.max(0.0)
            }
        }
    }

    fn vectors(&self) -> &[Vector3<f64>] {
        match self {
            Searcher::Brute(vectors) | Searcher::Tree { vectors, .. } => vectors,
        }
    }

    fn neighbours(&self) -> Option<&Neighbours> {
        match self {
            Searcher::Brute(_) => None,
            Searcher::Tree { neighbours, .. } => Some(neighbours),
        }
    }

    fn into_neighbours(self) -> Option<Neighbours> {
        match self {
            Searcher::Brute(_) => None,
            Searcher::Tree { neighbours, .. } => Some(neighbours),
        }
    }

    /// Reassigns the points after some codevectors were split in two (`twins[p]` is the new
    /// half of p, each half at most `displacement` from where p was). A point's new cell is
    /// almost always a half of its cell or of its runner-up, and every other codevector came
    /// nearer by at most the displacement, so the bounds settle most points with up to four
    /// distances; the rest are searched from their cell.
    fn reassign_split(
        &self,
        points: &[Vector3<f64>],
        twins: &[Option<u32>],
        displacement: f64,
        metric: Metric,
        states: &mut [PointState],
    ) -> Tally {
        let (vectors, neighbours) = (self.vectors(), self.neighbours());
        assign(points, states, vectors.len(), metric, |state, x| {
            let (cell, second) = (state.cell, state.second);
            let twin = |c: u32| twins.get(c as usize).copied().flatten();
            let family = [Some(cell), twin(cell), Some(second), twin(second)];
            let Some(mut near) = family.iter().flatten().next().and_then(|&c| {
                Some(Nearest::new(
                    c,
                    metric.euclidean(x, vectors.get(c as usize)?),
                ))
            }) else {
                *state = self.search_near(x, cell as usize, metric);
                return;
            };
            for (k, &c) in family.iter().enumerate().skip(1) {
                let repeat = family.get(..k).is_some_and(|before| before.contains(&c));
                if let (Some(c), false) = (c, repeat) {
                    let d = vectors
                        .get(c as usize)
                        .map_or(f64::INFINITY, |v| metric.euclidean(x, v));
                    near.offer(c, d);
                }
            }
            let candidate = near.state(state.rest - displacement);
            let outside = match neighbours {
                Some(n) => n
                    .radius(candidate.cell as usize)
                    .map_or(f64::NEG_INFINITY, |r| r - candidate.upper),
                None => f64::INFINITY,
            };
            if candidate.upper <= candidate.rest && candidate.upper <= outside {
                *state = candidate;
            } else {
                *state = self.search_near(x, candidate.cell as usize, metric);
            }
        })
    }

    fn search(&self, x: &Vector3<f64>, metric: Metric) -> PointState {
        let (vectors, tree) = match self {
            Searcher::Brute(vectors) => return search(x, vectors, metric),
            Searcher::Tree {
                vectors,
                metric,
                tree,
                ..
            } => match tree.get_or_init(|| build_tree(vectors, *metric)) {
                Some(tree) => (vectors, tree),
                None => return search(x, vectors, *metric),
            },
        };
        let k = vectors.len();
        // Each cell has at most two entries (±c), so five entries hold three distinct cells.
        let asked = match metric {
            Metric::Hemisphere => 3,
            Metric::Axial => 5,
        };
        let found = tree
            .query(&[x.x, x.y, x.z])
            .nearest_n::<SquaredEuclidean<f64>>(
                NonZero::new(asked).unwrap_or(NonZero::<usize>::MIN),
            )
            .execute();
        let mut cells = found.iter().map(|item| item.item as usize % k);
        let Some(first) = cells.next() else {
            return search(x, vectors, metric);
        };
        let distance = |cell: usize| {
            vectors
                .get(cell)
                .map_or(f64::INFINITY, |c| metric.euclidean(x, c))
        };
        let mut near = Nearest::new(first as u32, distance(first));
        for cell in cells {
            // Both entries (±c) of an axial cell can be among those found: offer a cell once
            // (a repeat of the third has its distance, which changes nothing).
            if cell != near.first.0 as usize && cell != near.second.0 as usize {
                near.offer(cell as u32, distance(cell));
            }
        }
        // Entries not returned are at least as far as the last returned one.
        let unseen = if found.len() == asked {
            found
                .last()
                .map_or(0.0, |item| item.distance.max(0.0).sqrt())
        } else {
            f64::INFINITY
        };
        near.state(unseen)
    }
}

fn full_search(
    points: &[Vector3<f64>],
    vectors: &[Vector3<f64>],
    metric: Metric,
) -> Vec<PointState> {
    let searcher = Searcher::new(vectors, metric, None);
    points
        .par_iter()
        .with_min_len(4096)
        .map(|x| searcher.search(x, metric))
        .collect()
}

/// The nearest codevector of every point of a new sample (every `stride`-th point). Motions
/// next to each other in index order are motions from one frame to neighbouring frames, with
/// nearly the same axis: each point inherits the cells and bounds of the point before it, moved
/// by the distance between the two (the triangle inequality), which settles most points with
/// three distances. The others, and the first point of each chunk, are searched starting from
/// that cell or from the cell of the nearest point by index of the previous sample. The result
/// is the same as a full search.
fn search_from(
    points: &[Vector3<f64>],
    stride: usize,
    (previous, previous_stride): &(Vec<PointState>, usize),
    searcher: &Searcher,
    metric: Metric,
) -> Vec<PointState> {
    let (vectors, neighbours) = (searcher.vectors(), searcher.neighbours());
    let distance = |x: &Vector3<f64>, c: u32| {
        vectors
            .get(c as usize)
            .map_or(f64::INFINITY, |v| metric.euclidean(x, v))
    };
    let chunk = 4096;
    let mut states = vec![
        PointState {
            cell: 0,
            second: 0,
            upper: f64::INFINITY,
            rest: f64::NEG_INFINITY,
        };
        points.len()
    ];
    states
        .par_chunks_mut(chunk)
        .zip(points.par_chunks(chunk))
        .enumerate()
        .for_each(|(c, (states, points))| {
            let mut before: Option<(&Vector3<f64>, PointState)> = None;
            for (k, (state, x)) in states.iter_mut().zip(points).enumerate() {
                // A point of the previous sample keeps its state: the codebook is the same.
                let index = (c * chunk + k) * stride;
                let step = (*previous_stride).max(1);
                if let Some(known) = previous
                    .get(index / step)
                    .filter(|_| index.is_multiple_of(step))
                {
                    *state = *known;
                    before = Some((x, *state));
                    continue;
                }
                let inherited = before.map(|(y, last): (&Vector3<f64>, PointState)| {
                    let (a, b) = (distance(x, last.cell), distance(x, last.second));
                    let (near, far) = if b < a {
                        ((last.second, b), (last.cell, a))
                    } else {
                        ((last.cell, a), (last.second, b))
                    };
                    let rest = last.rest - metric.movement(x, y);
                    let outside = neighbours.map_or(f64::INFINITY, |n| {
                        n.radius(near.0 as usize)
                            .map_or(f64::NEG_INFINITY, |r| r - near.1)
                    });
                    if near.1 <= rest && near.1 <= outside {
                        Ok(PointState {
                            cell: near.0,
                            second: far.0,
                            upper: near.1,
                            rest,
                        })
                    } else {
                        Err(near.0)
                    }
                });
                *state = match inherited {
                    Some(Ok(found)) => found,
                    Some(Err(cell)) => searcher.search_near(x, cell as usize, metric),
                    None => {
                        let guess = previous.get(index / step).map_or(0, |s| s.cell as usize);
                        searcher.search_near(x, guess, metric)
                    }
                };
                before = Some((x, *state));
            }
        });
    states
}

/// The largest movement of the codevectors in each cell's neighbour list: how much nearer any
/// of them can have come to a point of the cell.
fn list_drift(neighbours: &Neighbours, moved: &[f64]) -> Vec<f64> {
    neighbours
        .cells
        .chunks(NEIGHBOURS)
        .map(|list| {
            list.iter()
                .filter_map(|&j| moved.get(j as usize))
                .fold(0.0f64, |a, &b| a.max(b))
        })
        .collect()
}

/// One assignment pass after the codevectors moved by `moved`, with the neighbour lists of the
/// last pass (drifted by `moved`); returns the lists for the next pass and the new cells' sums.
fn reassign(
    points: &[Vector3<f64>],
    vectors: &[Vector3<f64>],
    metric: Metric,
    moved: &[f64],
    states: &mut [PointState],
    previous: Option<Neighbours>,
) -> (Option<Neighbours>, Tally) {
    // A point's `rest` bounds the codevectors in its cell's last list (all of them without
    // lists): they came nearer by at most the list's drift, the others are beyond the list's
    // radius. Both together bound every other codevector, whatever the lists are now.
    let largest = moved.iter().fold(0.0f64, |a, &b| a.max(b));
    let carried: Option<(Vec<f64>, Vec<f64>)> = previous.as_ref().map(|n| {
        let radius = (0..n.radius.len())
            .map(|k| n.radius(k).unwrap_or(0.0))
            .collect();
        (list_drift(n, moved), radius)
    });
    let searcher = Searcher::new(vectors, metric, previous);
    let lists = searcher.neighbours();
    // Half the distance from each codevector to its nearest neighbour: a point closer than that
    // to its own codevector cannot be closer to any other (Hamerly's second test).
    // Sequential: on both cores it measured within the noise.
    // What a point needs of its cell, in one place.
    let cells: Vec<CellBounds> = vectors
        .iter()
        .enumerate()
        .map(|(k, &vector)| CellBounds {
            vector,
            half_gap: searcher.nearest_other_bound(k, metric) / 2.0,
            drift: carried
                .as_ref()
                .map_or(largest, |(d, _)| d.get(k).copied().unwrap_or(f64::INFINITY)),
            carried_radius: carried
                .as_ref()
                .map_or(f64::INFINITY, |(_, r)| r.get(k).copied().unwrap_or(0.0)),
            radius: lists.map_or(f64::INFINITY, |n| n.radius(k).unwrap_or(0.0)),
        })
        .collect();
    let tally = assign(points, states, vectors.len(), metric, |state, x| {
        let cell = state.cell as usize;
        let Some(own) = cells.get(cell) else {
            *state = searcher.search_near(x, cell, metric);
            return;
        };
        let upper = metric.euclidean(x, &own.vector);
        // Every codevector outside the cell's list is at least this far from x.
        let outside = own.radius - upper;
        state.rest = (state.rest - own.drift).min(own.carried_radius - upper);
        state.upper = upper;
        if upper <= own.half_gap {
            return;
        }
        let runner_up = cells
            .get(state.second as usize)
            .map_or(f64::INFINITY, |c| metric.euclidean(x, &c.vector));
        let bound = state.rest.min(outside);
        if upper <= runner_up && upper <= bound {
            return;
        }
        if runner_up < upper && runner_up <= bound {
            // The runner-up took the point over; the old cell becomes the runner-up.
            *state = PointState {
                cell: state.second,
                second: state.cell,
                upper: runner_up,
                rest: bound,
            };
            return;
        }
        *state = searcher.search_near(x, cell, metric);
    });
    (searcher.into_neighbours(), tally)
}

/// A cell as one assignment pass sees it.
struct CellBounds {
    vector: Vector3<f64>,
    /// Half the distance to the nearest other codevector (Hamerly's second test): a point
    /// nearer than this is nearer to this codevector than to any other.
    half_gap: f64,
    /// How much nearer the codevectors of the cell's last list (all, without lists) came.
    drift: f64,
    /// Every codevector outside the last list is at least this far (infinite without lists).
    carried_radius: f64,
    /// The same for the current list.
    radius: f64,
}

/// One assignment pass's sums per cell: what the centroid update and the convergence test
/// need, gathered on both cores while the points are assigned rather than in a sequential
/// pass of their own.
struct Tally {
    cells: Vec<CellSum>,
    /// Scatter matrices, the sums of x xᵀ (axial metric only).
    scatters: Vec<Matrix3<f64>>,
    /// Total distortion.
    total: f64,
}

/// One cell's points: how many, their sum and their distortion.
#[derive(Debug, Clone, Copy, Default)]
struct CellSum {
    count: usize,
    sum: Vector3<f64>,
    distortion: f64,
}

impl Tally {
    fn new(cells: usize, metric: Metric) -> Tally {
        Tally {
            cells: vec![CellSum::default(); cells],
            scatters: vec![Matrix3::zeros(); if metric == Metric::Axial { cells } else { 0 }],
            total: 0.0,
        }
    }

    fn add(&mut self, x: &Vector3<f64>, state: &PointState, metric: Metric) {
        let cell = state.cell as usize;
        let d = metric.distortion(state.upper);
        if let Some(sum) = self.cells.get_mut(cell) {
            sum.count += 1;
            sum.sum += x;
            sum.distortion += d;
        }
        if let Some(scatter) = self.scatters.get_mut(cell) {
            *scatter += x * x.transpose();
        }
        self.total += d;
    }

    fn merge(mut self, other: Tally) -> Tally {
        for (a, b) in self.cells.iter_mut().zip(other.cells) {
            a.count += b.count;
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
fn assign(
    points: &[Vector3<f64>],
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
        .map(|(states, points)| {
            let mut tally = Tally::new(cells, metric);
            for (state, x) in states.iter_mut().zip(points) {
                step(state, x);
                tally.add(x, state, metric);
            }
            tally
        })
        .collect();
    parts
        .into_iter()
        .reduce(Tally::merge)
        .unwrap_or_else(|| Tally::new(cells, metric))
}

fn cell_sums(states: &[PointState], cells: usize, metric: Metric) -> Vec<f64> {
    let mut sums = vec![0.0; cells];
    for s in states {
        if let Some(sum) = sums.get_mut(s.cell as usize) {
            *sum += metric.distortion(s.upper);
        }
    }
    sums
}

/// Moves each codevector to its cell's centroid (from the tally of the points' cells) and
/// re-seeds empty cells.
fn update(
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
            _ => sum.sum / sum.count as f64,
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
fn centroid_of_all(points: &[Vector3<f64>], metric: Metric) -> Vector3<f64> {
    match metric {
        Metric::Hemisphere => points.iter().sum::<Vector3<f64>>() / points.len().max(1) as f64,
        Metric::Axial => {
            let scatter: Matrix3<f64> = points.iter().map(|p| p * p.transpose()).sum();
            principal_axis(&scatter, &Vector3::z())
        }
    }
}

/// The principal eigenvector of a scatter matrix, signed like `reference`.
fn principal_axis(scatter: &Matrix3<f64>, reference: &Vector3<f64>) -> Vector3<f64> {
    let Ok(eigen) = crate::numeric::eigen3(*scatter, "cell scatter") else {
        return *reference;
    };
    let v: Vector3<f64> = eigen
        .eigenvectors
        .column(eigen.eigenvalues.imax())
        .into_owned();
    if v.dot(reference) < 0.0 { -v } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_axes(n: usize, seed: u64) -> Vec<Vector3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| random_unit(&mut rng)).collect()
    }

    #[test]
    fn bounded_reassignment_matches_brute_force() {
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let points = metric.prepare(&random_axes(3000, 7));
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let codebook = lbg(&points, 77, metric, &LbgConfig::default(), &mut rng);
            assert_eq!(codebook.vectors.len(), 77);
            for (p, x) in points.iter().enumerate() {
                let brute = search(x, &codebook.vectors, metric);
                assert_eq!(codebook.assignment[p], brute.cell, "{metric:?} point {p}");
                assert!((codebook.distances[p] - metric.distortion(brute.upper)).abs() < 1e-12);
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
