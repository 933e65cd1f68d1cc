//! Finding each point's nearest codevectors: brute force, a k-d tree for large codebooks, and
//! neighbour lists of codevectors, which bound where a point's new cell can be.

use std::num::NonZero;
use std::sync::OnceLock;

use kiddo::{Eytzinger, KdTree, SquaredEuclidean, VecOfArenas};
use nalgebra::Vector3;
use rayon::prelude::*;

use super::tally::*;
use super::*;

/// A k-d tree of the codevectors: kiddo's immutable tree with leaves of 16 instead of its
/// default 32, which measured 1-5 % fewer instructions for these short neighbour queries.
pub(super) type Tree = KdTree<f64, u32, Eytzinger, VecOfArenas<f64, u32, 3, 16>, 3, 16>;

/// A point's cell, its runner-up and a bound on the rest (Hamerly's bounds with the runner-up
/// kept by name): `upper` is the exact distance to the codevector of `cell` after every pass,
/// `rest` a lower bound on the distance to every codevector other than `cell` and `second`.
///
/// A point near the border of two cells keeps both distances exact, which costs two distances
/// a pass; only a point near a third cell needs a search. With one lower bound for all other
/// codevectors, nine in ten searches found the point's cell unchanged.
#[derive(Debug, Clone, Copy)]
pub(super) struct PointState {
    pub(super) cell: u32,
    pub(super) second: u32,
    pub(super) upper: f64,
    pub(super) rest: f64,
}

/// The three nearest codevectors offered so far; ties go to the first offered.
#[derive(Debug, Clone, Copy)]
pub(super) struct Nearest {
    pub(super) first: (u32, f64),
    pub(super) second: (u32, f64),
    pub(super) third: f64,
}

impl Nearest {
    pub(super) fn new(cell: u32, distance: f64) -> Nearest {
        Nearest {
            first: (cell, distance),
            second: (cell, f64::INFINITY),
            third: f64::INFINITY,
        }
    }

    pub(super) fn offer(&mut self, cell: u32, distance: f64) {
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
    pub(super) fn state(self, unseen: f64) -> PointState {
        PointState {
            cell: self.first.0,
            second: self.second.0,
            upper: self.first.1,
            rest: self.third.min(unseen),
        }
    }
}

/// Nearest, second- and third-nearest codevector of one point by brute force; ties go to the
/// lower index.
pub(super) fn search(x: &Vector3<f64>, vectors: &[Vector3<f64>], metric: Metric) -> PointState {
    let mut near = Nearest::new(0, f64::INFINITY);
    for (k, c) in vectors.iter().enumerate() {
        near.offer(k as u32, metric.euclidean(x, c));
    }
    near.state(f64::INFINITY)
}

/// Finds the nearest and second-nearest codevector of a point: by brute force for small
/// codebooks, through a k-d tree of the codevectors (and, for the axial metric, their
/// negations) for large ones.
pub(super) enum Searcher<'a> {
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
pub(super) struct Neighbours {
    /// `NEIGHBOURS` cell indices per cell, nearest first.
    pub(super) cells: Vec<u32>,
    /// Their distances from the cell's codevector when built (infinite for padding).
    pub(super) distances: Vec<f64>,
    /// When built, every codevector not in a cell's list was at least this far from it.
    pub(super) radius: Vec<f64>,
    /// How far each codevector moved since.
    pub(super) drift: Vec<f64>,
    /// The largest drift.
    pub(super) max_drift: f64,
    /// The mean radius when built, to tell when the lists have gone stale.
    pub(super) mean_radius: f64,
}

impl Neighbours {
    /// The number of codevectors the lists are for.
    pub(super) fn len(&self) -> usize {
        self.radius.len()
    }

    /// Every codevector outside cell k's list is at least this far from codevector k. `k` is
    /// a cell of the codebook the lists were built for (one radius and one drift per cell).
    pub(super) fn radius(&self, k: usize) -> f64 {
        self.radius[k] - self.drift[k] - self.max_drift
    }

    /// Cell k's list, the distances it was built with, and how much nearer to codevector k
    /// than that any of its members can have come since. `k` is a cell, as for `radius`:
    /// the lists hold `NEIGHBOURS` entries per cell.
    pub(super) fn list(&self, k: usize) -> (&[u32], &[f64], f64) {
        let range = k * NEIGHBOURS..(k + 1) * NEIGHBOURS;
        (
            &self.cells[range.clone()],
            &self.distances[range],
            self.drift[k] + self.max_drift,
        )
    }

    pub(super) fn drifted(&mut self, moved: &[f64]) {
        for (d, m) in self.drift.iter_mut().zip(moved) {
            *d += m;
            self.max_drift = self.max_drift.max(*d);
        }
    }

    /// Rebuilding costs a tree query per codevector; it pays once drift has eaten into the radii.
    pub(super) fn stale(&self) -> bool {
        self.max_drift.is_nan() || 4.0 * self.max_drift >= self.mean_radius
    }
}

/// How many neighbours the local search tries before falling back to the tree.
pub(super) const NEIGHBOURS: usize = 14;

/// Codebooks at least this large are searched through a k-d tree.
pub(super) const TREE_FROM: usize = 32;

/// Subtrees of at least this many codevectors are built on both cores.
pub(super) const PARALLEL_TREE_FROM: usize = 256;

/// A k-d tree of the codevectors (and, for the axial metric, their negations: entry k + i is
/// -c_i).
pub(super) fn build_tree(vectors: &[Vector3<f64>], metric: Metric) -> Option<Box<Tree>> {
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
    pub(super) fn new(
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
                    let (_, built, shrink) = n.list(own);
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
    pub(super) fn search_near(
        &self,
        x: &Vector3<f64>,
        previous: usize,
        metric: Metric,
    ) -> PointState {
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
    pub(super) fn search_list(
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
        let Some(own) = vectors.get(previous) else {
            return Err(previous);
        };
        // The lists are for these codevectors (`Searcher::new`): `previous` is one of their cells.
        let (radius, (list, built, shrink)) =
            (neighbours.radius(previous), neighbours.list(previous));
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
            // A list holds cells of these codevectors.
            near.offer(cell, metric.euclidean(x, &vectors[cell as usize]));
        }
        if near.first.1 <= outside {
            Ok(near.state(unseen))
        } else {
            Err(near.first.0 as usize)
        }
    }

    /// A lower bound on the distance from codevector k to its nearest other codevector.
    pub(super) fn nearest_other_bound(&self, k: usize, metric: Metric) -> f64 {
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
                let (list, built, shrink) = neighbours.list(k);
                let mut nearest = neighbours.radius(k);
                for (&j, &built) in list.iter().zip(built) {
                    // Sorted by the distance when built: none further on can be nearer.
                    if built - shrink >= nearest {
                        break;
                    }
                    if j as usize != k {
                        nearest = nearest.min(metric.movement(own, &vectors[j as usize]));
                    }
                }
                nearest.max(0.0)
            }
        }
    }

    pub(super) fn vectors(&self) -> &[Vector3<f64>] {
        match self {
            Searcher::Brute(vectors) | Searcher::Tree { vectors, .. } => vectors,
        }
    }

    pub(super) fn neighbours(&self) -> Option<&Neighbours> {
        match self {
            Searcher::Brute(_) => None,
            Searcher::Tree { neighbours, .. } => Some(neighbours),
        }
    }

    pub(super) fn into_neighbours(self) -> Option<Neighbours> {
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
    pub(super) fn reassign_split(
        &self,
        points: &[Vector3<f64>],
        weights: Weights,
        twins: &[Option<u32>],
        displacement: f64,
        metric: Metric,
        states: &mut [PointState],
    ) -> Tally {
        let (vectors, neighbours) = (self.vectors(), self.neighbours());
        assign(
            points,
            weights,
            states,
            vectors.len(),
            metric,
            |state, x| {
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
                        near.offer(c, metric.euclidean(x, &vectors[c as usize]));
                    }
                }
                let candidate = near.state(state.rest - displacement);
                let outside = match neighbours {
                    Some(n) => n.radius(candidate.cell as usize) - candidate.upper,
                    None => f64::INFINITY,
                };
                if candidate.upper <= candidate.rest && candidate.upper <= outside {
                    *state = candidate;
                } else {
                    *state = self.search_near(x, candidate.cell as usize, metric);
                }
            },
        )
    }

    /// [`Searcher::candidates`] for a point in or near cell `own`: from that cell's neighbour
    /// list when the list's radius shuts out every other codevector, else through the tree.
    pub(super) fn candidates_near(
        &self,
        x: &Vector3<f64>,
        own: u32,
        reach: f64,
        metric: Metric,
    ) -> Vec<u32> {
        self.candidates_in_list(x, own, reach, metric)
            .unwrap_or_else(|| self.candidates(x, reach, metric))
    }

    /// [`Searcher::candidates`] from cell `own`'s neighbour list; `None` when codevectors
    /// outside the list could be among them.
    fn candidates_in_list(
        &self,
        x: &Vector3<f64>,
        own: u32,
        reach: f64,
        metric: Metric,
    ) -> Option<Vec<u32>> {
        let (vectors, neighbours) = (self.vectors(), self.neighbours()?);
        let k = own as usize;
        let upper = metric.euclidean(x, vectors.get(k)?);
        // The nearest is at most `upper` away, so candidates are within `limit`; every
        // codevector outside the list is at least radius - upper away (triangle inequality).
        let limit = upper + reach;
        if neighbours.radius(k) - upper <= limit {
            return None;
        }
        let (list, built, shrink) = neighbours.list(k);
        let mut found = vec![(own, upper)];
        for (&cell, &built) in list.iter().zip(built) {
            // Sorted by the distance when built: none from here on is within the limit.
            if built - shrink - upper > limit {
                break;
            }
            if cell != own {
                let d = metric.euclidean(x, vectors.get(cell as usize)?);
                if d <= limit {
                    found.push((cell, d));
                }
            }
        }
        let nearest = found.iter().map(|&(_, d)| d).fold(f64::INFINITY, f64::min);
        let mut cells: Vec<u32> = found
            .into_iter()
            .filter(|&(_, d)| d <= nearest + reach)
            .map(|(c, _)| c)
            .collect();
        cells.sort_unstable();
        cells.dedup();
        Some(cells)
    }

    /// Every cell whose codevector is within `reach` of the nearest one's distance from `x`
    /// (`d <= d_nearest + reach`), in index order: for any point within `reach / 2` of `x`,
    /// its nearest codevector (ties to the lower index) is among them.
    pub(super) fn candidates(&self, x: &Vector3<f64>, reach: f64, metric: Metric) -> Vec<u32> {
        let vectors = self.vectors();
        let k = vectors.len();
        if let Some(tree) = self.tree() {
            // Entries per cell in the tree: one, or ±c for the axial metric.
            let entries = match metric {
                Metric::Hemisphere => k,
                Metric::Axial => 2 * k,
            };
            for asked in [8, 32] {
                let asked = asked.min(entries);
                let found = tree
                    .query(&[x.x, x.y, x.z])
                    .nearest_n::<SquaredEuclidean<f64>>(
                        NonZero::new(asked).unwrap_or(NonZero::<usize>::MIN),
                    )
                    .execute();
                let Some(nearest) = found.first() else {
                    break;
                };
                let limit = nearest.distance.max(0.0).sqrt() + reach;
                // Entries not returned are at least as far as the last returned one.
                let complete = found.len() < asked
                    || found
                        .last()
                        .is_some_and(|item| item.distance.max(0.0).sqrt() > limit);
                if complete {
                    let mut cells: Vec<u32> = found
                        .iter()
                        .filter(|item| item.distance.max(0.0).sqrt() <= limit)
                        .map(|item| (item.item as usize % k) as u32)
                        .collect();
                    cells.sort_unstable();
                    cells.dedup();
                    return cells;
                }
            }
        }
        let limit = search(x, vectors, metric).upper + reach;
        (0..k as u32)
            .filter(|&cell| metric.euclidean(x, &vectors[cell as usize]) <= limit)
            .collect()
    }

    /// The k-d tree of the codevectors, built when first asked for (`None` for brute force, or
    /// when it cannot be built). The searcher's metric is its callers': one tree serves
    /// `search`, `candidates` and `nearest`.
    fn tree(&self) -> Option<&Tree> {
        match self {
            Searcher::Brute(_) => None,
            Searcher::Tree {
                vectors,
                metric,
                tree,
                ..
            } => tree.get_or_init(|| build_tree(vectors, *metric)).as_deref(),
        }
    }

    /// The nearest codevector and its distance; ties go to either.
    pub(super) fn nearest(&self, x: &Vector3<f64>, metric: Metric) -> (u32, f64) {
        let vectors = self.vectors();
        let found = self.tree().map(|tree| {
            tree.query(&[x.x, x.y, x.z])
                .nearest_one::<SquaredEuclidean<f64>>()
                .execute()
                .item as usize
                % vectors.len().max(1)
        });
        match found.and_then(|cell| Some((cell as u32, vectors.get(cell)?))) {
            Some((cell, c)) => (cell, metric.euclidean(x, c)),
            None => {
                let state = search(x, vectors, metric);
                (state.cell, state.upper)
            }
        }
    }

    pub(super) fn search(&self, x: &Vector3<f64>, metric: Metric) -> PointState {
        let vectors = self.vectors();
        let Some(tree) = self.tree() else {
            return search(x, vectors, metric);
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
        // The tree holds each codevector once (twice for the axial metric, as ±c): item % k
        // is a cell.
        let distance = |cell: usize| metric.euclidean(x, &vectors[cell]);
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

/// Each point's nearest codevector alone, with no bounds (`rest` 0): for a codebook trained on
/// a sample, applied to every point once. Neighbouring points in index order need not have
/// neighbouring axes (on a recording turning about one axis they do not), so each is one tree
/// query: inheriting from the point before searched nine in ten points there, and six in ten
/// of those reached the tree after their neighbour lists.
pub(super) fn nearest_of_all(
    points: &[Vector3<f64>],
    searcher: &Searcher,
    metric: Metric,
) -> Vec<PointState> {
    points
        .par_iter()
        .with_min_len(4096)
        .map(|x| {
            let (cell, upper) = searcher.nearest(x, metric);
            PointState {
                cell,
                second: cell,
                upper,
                rest: 0.0,
            }
        })
        .collect()
}

pub(super) fn full_search(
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
pub(super) fn search_from(
    points: &[Vector3<f64>],
    stride: usize,
    (previous, previous_stride): &(Vec<PointState>, usize),
    searcher: &Searcher,
    metric: Metric,
) -> Vec<PointState> {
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
                let inherited = before.map(|(y, last)| inherit(x, y, last, searcher, metric));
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

/// The state of point `x` from the state `last` of a point `y` near it for the same
/// codevectors: its distances to `last`'s two cells, and `last`'s bound on the rest moved by
/// the distance between the two (the triangle inequality). `Err` with the nearer cell when
/// these do not settle it.
pub(super) fn inherit(
    x: &Vector3<f64>,
    y: &Vector3<f64>,
    last: PointState,
    searcher: &Searcher,
    metric: Metric,
) -> Result<PointState, u32> {
    let (vectors, neighbours) = (searcher.vectors(), searcher.neighbours());
    let distance = |c: u32| {
        vectors
            .get(c as usize)
            .map_or(f64::INFINITY, |v| metric.euclidean(x, v))
    };
    let (a, b) = (distance(last.cell), distance(last.second));
    let (near, far) = if b < a {
        ((last.second, b), (last.cell, a))
    } else {
        ((last.cell, a), (last.second, b))
    };
    let rest = last.rest - metric.movement(x, y);
    let outside = neighbours.map_or(f64::INFINITY, |n| n.radius(near.0 as usize) - near.1);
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
}

/// The nearest codevector of every point of a finer summary, from the states of the coarser
/// one it refines (`parent[p]`: the coarse bin holding point p's bin): each bin inherits its
/// parent's cells and bounds, as in [`search_from`]. The result is the same as a full search.
pub(super) fn search_from_parents(
    points: &[Vector3<f64>],
    parent: &[u32],
    (coarse, states): (&[Vector3<f64>], &[PointState]),
    searcher: &Searcher,
    metric: Metric,
) -> Vec<PointState> {
    // One parent per point (`Summary::parents`): a shorter list would drop states.
    debug_assert_eq!(parent.len(), points.len());
    points
        .par_iter()
        .zip(parent)
        .with_min_len(4096)
        .map(|(x, &p)| {
            let from = coarse.get(p as usize).zip(states.get(p as usize));
            match from.map(|(y, last)| inherit(x, y, *last, searcher, metric)) {
                Some(Ok(state)) => state,
                Some(Err(cell)) => searcher.search_near(x, cell as usize, metric),
                None => searcher.search(x, metric),
            }
        })
        .collect()
}

/// The largest movement of the codevectors in each cell's neighbour list: how much nearer any
/// of them can have come to a point of the cell.
pub(super) fn list_drift(neighbours: &Neighbours, moved: &[f64]) -> Vec<f64> {
    neighbours
        .cells
        .chunks(NEIGHBOURS)
        .map(|list| {
            list.iter()
                .map(|&j| moved[j as usize])
                .fold(0.0f64, f64::max)
        })
        .collect()
}
