//! Small statistics shared by the stages that need robust summaries of their residuals.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// The median of the values (the upper one of an even count), `None` without values.
pub(crate) fn median(mut values: Vec<f64>) -> Option<f64> {
    median_in_place(&mut values)
}

/// [`median`] of a slice, reordering it instead of taking it.
pub(crate) fn median_in_place(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let middle = values.len() / 2;
    Some(*values.select_nth_unstable_by(middle, f64::total_cmp).1)
}

/// Items per chunk of [`filter_map_exact`]: many chunks per core.
const FILTER_CHUNK: usize = 16_384;

/// `f` of every item of `0..len` that gives a value, in order, on every core into one vector
/// of exactly their number. Rayon's collect of a filter gathers growing pieces and joins them:
/// at 5,000 frames the pre-selected indices (92 MB) took 260 MB on the way. `f` runs twice per
/// item (to count, then to fill), so it should be cheap, and must give the same answer both
/// times; the result is the same on any number of threads.
pub(crate) fn filter_map_exact<T: Send + Copy + Default>(
    len: usize,
    f: impl Fn(usize) -> Option<T> + Sync,
) -> Vec<T> {
    let chunks = len.div_ceil(FILTER_CHUNK);
    let range = |c: usize| c * FILTER_CHUNK..((c + 1) * FILTER_CHUNK).min(len);
    let counts: Vec<usize> = (0..chunks)
        .into_par_iter()
        .map(|c| range(c).filter(|&k| f(k).is_some()).count())
        .collect();
    let mut out = vec![T::default(); counts.iter().sum()];
    let mut rest = &mut out[..];
    let mut pieces = Vec::with_capacity(chunks);
    for (c, &n) in counts.iter().enumerate() {
        let (piece, tail) = std::mem::take(&mut rest).split_at_mut(n);
        pieces.push((c, piece));
        rest = tail;
    }
    pieces.into_par_iter().for_each(|(c, piece)| {
        for (slot, value) in piece.iter_mut().zip(range(c).filter_map(&f)) {
            *slot = value;
        }
    });
    out
}

/// A uniformly distributed unit vector (rejection sampling in the unit ball).
pub(crate) fn random_unit(rng: &mut rand_chacha::ChaCha8Rng) -> nalgebra::Vector3<f64> {
    use rand::Rng as _;
    loop {
        let v = nalgebra::Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let norm = v.norm();
        if norm > 1e-3 && norm <= 1.0 {
            return v / norm;
        }
    }
}

/// The sum of a aᵀ over the axes `axis` gives for `items` (`None`: no axis), with their count:
/// on every core in fixed chunks of `chunk` items added in order, so the same sum on any
/// number of threads. The scatter matrix is the sum over the count.
pub(crate) fn axis_scatter<T: Sync>(
    items: &[T],
    chunk: usize,
    axis: impl Fn(&T) -> Option<Vector3<f64>> + Sync,
) -> (Matrix3<f64>, usize) {
    let parts: Vec<(Matrix3<f64>, usize)> = items
        .par_chunks(chunk.max(1))
        .map(|chunk| {
            chunk
                .iter()
                .filter_map(&axis)
                .fold((Matrix3::zeros(), 0), |(m, k), a| {
                    (m + a * a.transpose(), k + 1)
                })
        })
        .collect();
    parts
        .into_iter()
        .fold((Matrix3::zeros(), 0), |(m, k), (pm, pk)| (m + pm, k + pk))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_filter_keeps_what_a_plain_filter_keeps_in_order() {
        // A pattern that is neither all nor none of a chunk, and lengths at the chunk's edges.
        let keep = |k: usize| (k % 7 == 3 || k.is_multiple_of(11)).then_some(k as u64 * 3);
        for len in [
            0,
            1,
            5,
            FILTER_CHUNK - 1,
            FILTER_CHUNK,
            FILTER_CHUNK + 1,
            3 * FILTER_CHUNK + 7,
        ] {
            let plain: Vec<u64> = (0..len).filter_map(keep).collect();
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let exact = pool.install(|| filter_map_exact(len, keep));
                assert_eq!(exact, plain, "{len} items on {threads} threads");
                assert_eq!(exact.capacity(), plain.len(), "exactly as long");
            }
        }
        // Nothing kept, everything kept.
        assert!(filter_map_exact(50_000, |_| None::<u8>).is_empty());
        assert_eq!(filter_map_exact(50_000, Some).len(), 50_000);
    }
}
