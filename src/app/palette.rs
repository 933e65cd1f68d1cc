//! The window's colours for the sphere's points, in one place: the scene, the legend and the
//! tests read them from here.

// The sphere's points: rejected axes faint, pre-selected light, selected ringed, codebook dark.

/// A pre-selected axis.
pub(crate) const LIGHT: [f32; 4] = [0.20, 0.45, 0.85, 0.55];

/// An axis θt rejected (View ▸ Show axes rejected by θt).
pub(crate) const FAINT: [f32; 4] = [0.55, 0.55, 0.60, 0.35];

/// A codebook vector.
pub(crate) const CODEBOOK: [f32; 4] = [0.05, 0.05, 0.10, 1.0];

/// The ring around a selected motion's axis.
pub(crate) const RING: [f32; 4] = [0.90, 0.30, 0.10, 1.0];

/// A motion the consistency filter rejected.
pub(crate) const INCONSISTENT: [f32; 4] = [0.80, 0.0, 0.65, 0.9];

/// The colour of a cell's axes (View ▸ Colour axes by cluster).
pub(crate) fn cluster_colour(cell: u32) -> [f32; 4] {
    // Golden-ratio hues keep neighbouring cell numbers apart.
    let hue = (cell as f32 * 0.618_034).fract();
    let rgb = egui::ecolor::Hsva::new(hue, 0.75, 0.85, 1.0).to_rgb();
    [rgb[0], rgb[1], rgb[2], 0.8]
}
