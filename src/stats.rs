//! Small statistics shared by the stages that need robust summaries of their residuals.

/// The median of the values (the upper one of an even count), `None` without values.
pub(crate) fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let middle = values.len() / 2;
    Some(*values.select_nth_unstable_by(middle, f64::total_cmp).1)
}
