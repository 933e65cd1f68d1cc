//! Data selection (paper section 4): which relative motions go into the solver.
//!
//! Each method takes candidate motions and returns the frame pairs to use; none of them
//! touches the solver.

mod exhaustive;
mod lbg;
mod temporal;
mod vq;

pub use exhaustive::{ScoredPair, best_pairs, exhaustive};
pub use lbg::{
    COARSE_POINTS_PER_CELL, COARSE_THRESHOLD, Codebook, LbgConfig, Metric, NearestPoint,
    SUMMARY_BINS_PER_CELL, fine_grid, lbg, lbg_on_grid,
};
pub use temporal::temporal;
pub use vq::{VqCell, vq, vq_on_grid};

use serde::{Deserialize, Serialize};

/// A selection method, as named on the command line (`--select`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default,
)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Consecutive frames (i, i+1), no pre-selection: the paper's baseline.
    Temporal,
    /// The best pairs of motions by |r_i·r_j| (paper section 4.2, its reference \[8\]).
    Exhaustive,
    /// Vector quantization of the rotation axes (paper section 4.3).
    #[default]
    Vq,
    /// Every pre-selected motion.
    All,
}

impl Method {
    /// The four methods in the order of the paper's Table 1 (plus `all`).
    pub const ALL: [Method; 4] = [
        Method::Temporal,
        Method::Exhaustive,
        Method::Vq,
        Method::All,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Temporal => "temporal",
            Method::Exhaustive => "exhaustive",
            Method::Vq => "vq",
            Method::All => "all",
        }
    }
}

/// The motions a method chose.
#[derive(Debug, Clone, Default)]
pub struct Selection {
    /// Frame pairs (i, j) of the chosen motions, in the order they enter the solver; exhaustive
    /// search may repeat a motion.
    pub frames: Vec<(u32, u32)>,
    /// The codebook and its cells, for vq.
    pub cells: Vec<VqCell>,
    /// For vq, the cell of each candidate motion.
    pub cell_of: Vec<u32>,
    /// Things the user should know (a clamped codebook size, for example).
    pub warnings: Vec<String>,
}
