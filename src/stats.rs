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

/// The value at position `n / 2` in `f32::total_cmp` order of the `n` values `value` gives for
/// `0..len` (`None` skips an item): what `select_nth_unstable_by(n / 2, f32::total_cmp)` of them
/// collected would return, without collecting them. A million consistency gaps were copied out
/// and selected in place at every recompute, about a tenth of it at 1,500 frames; here one pass
/// counts the values by the top 16 bits of their order key, and a second selects among the few
/// that share the median's bucket. `value` must give the same answer both times.
pub(crate) fn median_f32(len: usize, value: impl Fn(usize) -> Option<f32>) -> Option<f32> {
    // Unsigned keys in total_cmp order: negative floats reversed below the positive ones.
    let key = |v: f32| {
        let bits = v.to_bits();
        if bits >> 31 == 1 {
            !bits
        } else {
            bits | 1 << 31
        }
    };
    let k = bucketed_median(len, |i| value(i).map(key), |k| (k >> 16) as usize)?;
    Some(f32::from_bits(if k >> 31 == 1 {
        k & !(1 << 31)
    } else {
        !k
    }))
}

/// [`median_f32`] of f64 values, in `f64::total_cmp` order (its buckets: sign, exponent and the
/// top four bits of the mantissa).
pub(crate) fn median_f64(len: usize, value: impl Fn(usize) -> Option<f64>) -> Option<f64> {
    let key = |v: f64| {
        let bits = v.to_bits();
        if bits >> 63 == 1 {
            !bits
        } else {
            bits | 1 << 63
        }
    };
    let k = bucketed_median(len, |i| value(i).map(key), |k| (k >> 48) as usize)?;
    Some(f64::from_bits(if k >> 63 == 1 {
        k & !(1 << 63)
    } else {
        !k
    }))
}

/// The key at position `n / 2` of the `n` keys `key` gives, by a count of their buckets (below
/// 65,536) and a selection among the keys of the median's bucket.
fn bucketed_median<K: Ord + Copy>(
    len: usize,
    key: impl Fn(usize) -> Option<K>,
    bucket: impl Fn(K) -> usize,
) -> Option<K> {
    let mut counts = vec![0usize; 1 << 16];
    let mut n = 0usize;
    for k in (0..len).filter_map(&key) {
        if let Some(count) = counts.get_mut(bucket(k)) {
            *count += 1;
        }
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let mut rank = n / 2;
    let mut median_bucket = 0;
    for (b, &count) in counts.iter().enumerate() {
        if rank < count {
            median_bucket = b;
            break;
        }
        rank -= count;
    }
    let mut same: Vec<K> = Vec::with_capacity(counts.get(median_bucket).copied().unwrap_or(0));
    same.extend(
        (0..len)
            .filter_map(&key)
            .filter(|&k| bucket(k) == median_bucket),
    );
    // The bucket holds the rank-th of its keys, unless `key` changed its answers.
    if rank >= same.len() {
        return None;
    }
    Some(*same.select_nth_unstable(rank).1)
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

    /// What [`median_f32`] stands for: the values collected and selected in place.
    fn selected(values: &[Option<f32>]) -> Option<u32> {
        let mut kept: Vec<f32> = values.iter().flatten().copied().collect();
        let middle = kept.len() / 2;
        (!kept.is_empty()).then(|| {
            kept.select_nth_unstable_by(middle, f32::total_cmp)
                .1
                .to_bits()
        })
    }

    #[test]
    fn the_bucketed_median_is_the_selected_one_to_the_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let special = [
            0.0f32,
            -0.0,
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
            f32::from_bits(1),
            -1.5,
            1e-30,
        ];
        for len in [0usize, 1, 2, 3, 4, 5, 10, 101, 1000, 65_537] {
            for kind in 0..5 {
                let values: Vec<Option<f32>> = (0..len)
                    .map(|k| match kind {
                        // Gaps as the consistency filter has them: small, positive, a few octaves.
                        0 => Some(rng.random_range(0.0f32..1e-3).powi(2)),
                        // Signed and far apart.
                        1 => Some(
                            rng.random_range(-1e6f32..1e6) * rng.random_range(0.0f32..1.0).powi(8),
                        ),
                        // The awkward ones, mixed with skipped items.
                        2 => (k % 3 != 1).then(|| special[rng.random_range(0..special.len())]),
                        // All in one bucket: the second pass selects among all of them.
                        3 => Some(1.0 + (k % 7) as f32 * f32::EPSILON),
                        // Every value the same.
                        _ => Some(0.25),
                    })
                    .collect();
                let median = median_f32(len, |i| values.get(i).copied().flatten());
                assert_eq!(
                    median.map(f32::to_bits),
                    selected(&values),
                    "{len} values of kind {kind}"
                );
            }
        }
        // The same for f64, from the same values widened and from angles as the coverage
        // report has them.
        for len in [0usize, 1, 2, 7, 1000, 65_537] {
            let values: Vec<Option<f64>> = (0..len)
                .map(|k| match k % 4 {
                    0 => Some(rng.random_range(0.26f64..2.88)),
                    1 => Some(f64::from(special[rng.random_range(0..special.len())])),
                    2 => Some(-rng.random_range(0.0f64..1e-300)),
                    _ => (k % 8 != 3).then(|| rng.random_range(0.26f64..0.27)),
                })
                .collect();
            let mut kept: Vec<f64> = values.iter().flatten().copied().collect();
            let middle = kept.len() / 2;
            let selected = (!kept.is_empty()).then(|| {
                kept.select_nth_unstable_by(middle, f64::total_cmp)
                    .1
                    .to_bits()
            });
            let median = median_f64(len, |i| values.get(i).copied().flatten());
            assert_eq!(median.map(f64::to_bits), selected, "{len} f64 values");
        }
        // Nothing given, nothing kept.
        assert_eq!(median_f32(0, |_| Some(1.0)), None);
        assert_eq!(median_f32(1000, |_| None), None);
        // The upper median of an even count, as select_nth_unstable at n / 2 gives it.
        let four = [4.0f32, 1.0, 3.0, 2.0];
        assert_eq!(median_f32(4, |i| four.get(i).copied()), Some(3.0));
    }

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
