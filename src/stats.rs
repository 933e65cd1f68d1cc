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
