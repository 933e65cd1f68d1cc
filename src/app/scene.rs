//! The sphere's scene: the points drawn for the rotation axes (pre-selected, rejected,
//! inconsistent, coloured by cluster) and the codebook, built from the library's motions and
//! selection for [`super::sphere`] to render.

use std::sync::Arc;

use handeye::motion::Motions;
use handeye::pipeline::{Calibration, Prepared};

use super::palette::*;
use super::sphere::PointInstance;

/// The sphere draws at most about this many axes (every n-th beyond): a software renderer keeps
/// them interactive, and 40,000 dots already fill the sphere.
pub const MAX_DRAWN_AXES: usize = 40_000;

/// Every how many-th axis the sphere draws.
pub fn axis_stride(motions: usize) -> usize {
    motions.div_ceil(MAX_DRAWN_AXES).max(1)
}

/// Motions the consistency filter rejected are drawn red whether or not `show_rejected` is on:
/// they point at bad poses. The rings are the motions the chosen method selected; the codebook
/// entries are drawn when that method is vq.
pub fn sphere_points(
    candidates: Option<&(Arc<Prepared>, f64)>,
    selected: Option<&Calibration>,
    show_rejected: bool,
    by_cluster: bool,
) -> Vec<PointInstance> {
    let Some((prepared, theta_t)) = candidates else {
        return Vec::new();
    };
    let consistency = selected.and_then(|c| c.consistency.as_ref());
    let vq = selected.map(|c| &c.selection);
    let motions = &prepared.motions;
    let flip = |a: &nalgebra::Vector3<f64>| {
        let a = if a.z < 0.0 { -a } else { *a };
        [a.x as f32, a.y as f32, a.z as f32]
    };
    let stride = axis_stride(motions.len());
    let mut points = Vec::with_capacity(motions.len() / stride + 2048);
    let mut candidate_index = 0usize;
    let cell_of = vq.map(|s| s.cell_of.as_slice()).unwrap_or_default();
    for k in 0..motions.len() {
        let Some(axis) = motions.axes.get(k) else {
            continue;
        };
        let drawn = k % stride == 0;
        let passes = motions.passes(k, *theta_t);
        if passes && consistency.is_some_and(|c| c.judge(motions, k).is_some()) {
            // Rejected motions are few and point at bad poses: all of them are drawn.
            points.push(PointInstance::disc(flip(axis), 4.0, INCONSISTENT));
        } else if passes {
            if drawn {
                let colour = match cell_of.get(candidate_index) {
                    Some(&cell) if by_cluster => cluster_colour(cell),
                    _ => LIGHT,
                };
                points.push(PointInstance::disc(flip(axis), 3.0, colour));
            }
            candidate_index += 1;
        } else if drawn && show_rejected && axis.norm() > 0.0 {
            points.push(PointInstance::disc(flip(axis), 2.5, FAINT));
        }
    }
    if let Some(selection) = vq {
        // The selected motions by their place among all N(N-1)/2, not by a search through
        // millions of them on the UI thread.
        let indices: Vec<usize> = match Motions::frames_of_all(motions.len()) {
            Some(n) => selection
                .frames
                .iter()
                .filter_map(|&(i, j)| {
                    let k = Motions::index_in_all(n, i as usize, j as usize)?;
                    (motions.frames.get(k) == Some(&(i, j))).then_some(k)
                })
                .collect(),
            None => Vec::new(),
        };
        let indices = if indices.len() == selection.frames.len() {
            indices
        } else {
            let chosen: std::collections::HashSet<(u32, u32)> =
                selection.frames.iter().copied().collect();
            (0..motions.len())
                .filter(|&k| motions.frames.get(k).is_some_and(|f| chosen.contains(f)))
                .collect()
        };
        // Every motion the method used is ringed, θt or not: temporal order takes
        // consecutive frames whatever their angle.
        for k in indices {
            if let Some(axis) = motions.axes.get(k) {
                points.push(PointInstance::ring(flip(axis), 8.0, RING));
            }
        }
        for cell in &selection.cells {
            let c = cell
                .codevector
                .try_normalize(0.0)
                .unwrap_or(cell.codevector);
            points.push(PointInstance::disc(flip(&c), 6.0, CODEBOOK));
        }
    }
    points
}
