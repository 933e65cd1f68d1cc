//! Reassignment after a Lloyd update by the bounds each point keeps: most points keep their
//! cell without a search.

use nalgebra::Vector3;

use super::search::*;
use super::tally::*;
use super::*;

/// One assignment pass after the codevectors moved by `moved`, with the neighbour lists of the
/// last pass (drifted by `moved`); returns the lists for the next pass and the new cells' sums.
pub(super) fn reassign(
    points: &[Vector3<f64>],
    weights: Weights,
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
        let radius = (0..n.len()).map(|k| n.radius(k)).collect();
        (list_drift(n, moved), radius)
    });
    let searcher = Searcher::new(vectors, metric, previous);
    let lists = searcher.neighbours();
    // Half the distance from each codevector to its nearest neighbour: a point closer than that
    // to its own codevector cannot be closer to any other (Hamerly's second test).
    // Sequential: on both cores it measured within the noise.
    // What a point needs of its cell, in one place.
    // The lists carried over are for this codebook: Lloyd iterations keep its size.
    debug_assert!(
        carried
            .as_ref()
            .is_none_or(|(d, _)| d.len() == vectors.len())
    );
    let cells: Vec<CellBounds> = vectors
        .iter()
        .enumerate()
        .map(|(k, &vector)| CellBounds {
            vector,
            half_gap: searcher.nearest_other_bound(k, metric) / 2.0,
            drift: carried.as_ref().map_or(largest, |(d, _)| d[k]),
            carried_radius: carried.as_ref().map_or(f64::INFINITY, |(_, r)| r[k]),
            radius: lists.map_or(f64::INFINITY, |n| n.radius(k)),
        })
        .collect();
    let tally = assign(
        points,
        weights,
        states,
        vectors.len(),
        metric,
        |state, x| {
            let cell = state.cell as usize;
            // Every point is in a cell of these codevectors.
            let own = &cells[cell];
            let upper = metric.euclidean(x, &own.vector);
            // Every codevector outside the cell's list is at least this far from x.
            let outside = own.radius - upper;
            state.rest = (state.rest - own.drift).min(own.carried_radius - upper);
            state.upper = upper;
            if upper <= own.half_gap {
                return;
            }
            let runner_up = metric.euclidean(x, &cells[state.second as usize].vector);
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
        },
    );
    (searcher.into_neighbours(), tally)
}

/// A cell as one assignment pass sees it.
pub(super) struct CellBounds {
    pub(super) vector: Vector3<f64>,
    /// Half the distance to the nearest other codevector (Hamerly's second test): a point
    /// nearer than this is nearer to this codevector than to any other.
    pub(super) half_gap: f64,
    /// How much nearer the codevectors of the cell's last list (all, without lists) came.
    pub(super) drift: f64,
    /// Every codevector outside the last list is at least this far (infinite without lists).
    pub(super) carried_radius: f64,
    /// The same for the current list.
    pub(super) radius: f64,
}
