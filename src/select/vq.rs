//! Vector-quantization data selection (paper section 4.3): cluster the rotation axes with LBG
//! and take, per cell, the real motion whose axis is nearest to the codevector.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::lbg::{PointSource, lbg_on_source};
use super::{LbgConfig, Metric, Selection};
use crate::motion::{Motions, Picked};

/// One cell of the codebook and the motion chosen for it.
#[derive(Debug, Clone, PartialEq)]
pub struct VqCell {
    /// The codevector (for the hemisphere metric inside the unit ball, z ≥ 0).
    pub codevector: Vector3<f64>,
    /// How many candidate motions fell into the cell.
    pub size: usize,
    /// Index into the candidates of the motion nearest to the codevector.
    pub chosen: Option<usize>,
    /// That motion's frame pair (i, j) and rotation angle in radians.
    pub motion: Option<((u32, u32), f64)>,
}

/// The candidates' axes as `metric` prepares them, read in place: a summary of a million
/// axes then needs no flipped copy of them (276 MB at 5,000 frames).
struct PreparedAxes<'a> {
    candidates: Picked<'a>,
    metric: Metric,
}

impl PointSource for PreparedAxes<'_> {
    fn len(&self) -> usize {
        self.candidates.len()
    }

    fn at(&self, k: usize) -> Vector3<f64> {
        // Every motion below `len` has an axis (`Picked::new` checks the indices, a whole set
        // counts only the motions with one); a zero would keep the axes from being summarised.
        let axis = self.candidates.axis(k);
        debug_assert!(axis.is_some(), "motion {k} of {} has no axis", self.len());
        axis.map_or_else(Vector3::zeros, |a| self.metric.prepared(a))
    }
}

/// Selects at most `codebook_size` motions, each used once, one per non-empty cell.
pub fn vq(
    candidates: &Motions,
    codebook_size: usize,
    metric: Metric,
    config: &LbgConfig,
    seed: u64,
) -> Selection {
    vq_on_grid(candidates, None, codebook_size, metric, config, seed)
}

/// [`vq`] with the candidates' bins on the summary's finest grid already known
/// ([`super::fine_grid`] of their axes as `metric` prepares them): the same selection. The
/// candidates may be picked from a larger set in place.
pub fn vq_on_grid<'a>(
    candidates: impl Into<Picked<'a>>,
    grid: Option<&[u32]>,
    codebook_size: usize,
    metric: Metric,
    config: &LbgConfig,
    seed: u64,
) -> Selection {
    let candidates: Picked = candidates.into();
    let mut warnings = Vec::new();
    if codebook_size > candidates.len() {
        warnings.push(format!(
            "codebook size {codebook_size} is larger than the {} motions left after \
             pre-selection; it was clamped to {}",
            candidates.len(),
            candidates.len()
        ));
    }
    let points = PreparedAxes { candidates, metric };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let codebook = lbg_on_source(&points, grid, codebook_size, metric, config, &mut rng);
    let mut cells: Vec<VqCell> = codebook
        .vectors
        .iter()
        .map(|&codevector| VqCell {
            codevector,
            size: 0,
            chosen: None,
            motion: None,
        })
        .collect();
    for &cell in &codebook.assignment {
        if let Some(c) = cells.get_mut(cell as usize) {
            c.size += 1;
        }
    }
    for (c, nearest) in cells.iter_mut().zip(&codebook.nearest) {
        c.chosen = nearest.map(|(p, _)| p);
    }
    for cell in &mut cells {
        cell.motion = cell
            .chosen
            .and_then(|p| Some((candidates.frames(p)?, candidates.angle(p)?)));
    }
    let frames = cells
        .iter()
        .filter_map(|c| c.chosen.and_then(|p| candidates.frames(p)))
        .collect();
    Selection {
        frames,
        cells,
        cell_of: codebook.assignment,
        warnings,
    }
}
