//! Small statistics shared by the stages that need robust summaries of their residuals.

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
