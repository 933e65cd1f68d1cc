//! # handeye
//!
//! Hand-eye calibration (`A X = X B`) with automatic data selection after Schmidt, Vogt and
//! Niemann (2004), "Vector Quantization Based Data Selection for Hand-Eye Calibration".
//!
//! Data flows one way through the modules:
//!
//! 1. [`pose`]: read hand and eye poses ([`pose::read_poses`]), pair them in time
//!    ([`pose::pair_streams`]) and bring them into the conventions `base_from_gripper` and
//!    `camera_from_target`; [`timing`]: the time offset between unsynchronised streams;
//!    [`detect`]: whether the pose conventions and length units look wrong.
//! 2. [`motion`]: all N(N-1)/2 relative motions with their rotation axes and angles, and the
//!    pre-selection by angle (θt, 180°-θt); [`consistency`]: drop motions whose hand and eye
//!    rotation angles or screw pitches disagree.
//! 3. [`select`]: temporal order, exhaustive pair search, LBG vector quantization, or all.
//! 4. [`solve`]: Daniilidis' dual quaternions, Tsai-Lenz, Park-Martin, Horaud-Dornaika, Andreff.
//! 5. [`evaluate`]: the paper's Table 1 errors and errors against a ground truth;
//!    [`uncertainty`]: standard deviations and 95% intervals of X by the bootstrap.
//! 6. [`report`]: the JSON export and the summary; [`coverage`]: whether the motions excite X
//!    enough, in plain words.
//!
//! [`pipeline`] runs these stages for one method, for all rows of Table 1, or across codebook
//! sizes; [`synth`] makes sequences with a known X.
//!
//! Every transform is named `a_from_b`: it maps coordinates in frame b into frame a.

pub mod bag;
pub mod config;
pub mod consistency;
pub mod coverage;
pub mod detect;
pub mod error;
pub mod evaluate;
pub mod export;
pub mod fuzzing;
pub mod input;
pub mod motion;
pub mod named;
pub mod numeric;
pub mod pipeline;
pub mod pose;
pub mod recording;
pub mod report;
pub mod select;
pub mod session;
pub mod solve;
mod stats;
pub mod synth;
pub mod timing;
pub mod uncertainty;
pub mod verdict;

pub use config::Config;
pub use error::{Error, Result};
