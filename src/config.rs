//! Every tunable parameter in one place, shared by the command line, the app and the JSON
//! export so that the three cannot disagree.

use serde::{Deserialize, Serialize};

use crate::consistency::ConsistencyConfig;
use crate::evaluate::EvalConfig;
use crate::motion::Side;
use crate::pose::Conventions;
use crate::select::{LbgConfig, Method, Metric};
use crate::solve::Solver;
use crate::solve::robust::RobustConfig;

/// How the eye clock relates to the hand clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TimeOffset {
    /// Timestamps are on one clock already.
    #[default]
    None,
    /// Estimate the offset ([`crate::timing::estimate_offset`]).
    Auto,
    /// Add this many seconds to the eye timestamps.
    Seconds(f64),
}

/// The parameters of one calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Pose directions and mounting.
    pub conventions: Conventions,
    /// Pre-selection keeps rotation angles in (θt, 180°-θt); degrees.
    pub theta_t_deg: f64,
    /// The selection method.
    pub select: Method,
    /// Codebook size for vq.
    pub codebook: usize,
    /// Pairs kept by exhaustive search; `None` means the codebook size.
    pub pairs: Option<usize>,
    /// Exhaustive search: use each motion once even when it is in several kept pairs.
    pub dedup: bool,
    /// Whose rotation axes are clustered and scored.
    pub axes: Side,
    /// How axes are compared in vq.
    pub metric: Metric,
    /// The solver of `A X = X B`.
    pub solver: Solver,
    /// Seed of the LBG splitting.
    pub seed: u64,
    /// LBG's convergence parameters.
    pub lbg: LbgConfig,
    /// The Table 1 evaluation.
    pub eval: EvalConfig,
    /// Pairing drops eye poses further than this from a hand sample, seconds.
    pub max_gap_s: Option<f64>,
    /// The offset between the eye and the hand clocks.
    pub time_offset: TimeOffset,
    /// The consistency filter between pre-selection and selection.
    pub consistency: ConsistencyConfig,
    /// RANSAC over the selected motions instead of one plain solve.
    pub robust: RobustConfig,
    /// Levenberg-Marquardt refinement of X after the linear solve.
    pub refine: bool,
    /// The final fit of X over every frame ([`crate::solve::frames`]) after selection and
    /// solving. Sessions saved before it existed read as off, so they recompute as they were.
    #[serde(default)]
    pub frame_fit: bool,
    /// Bootstrap resamples for the uncertainty of X (0: none). Run by
    /// [`crate::pipeline::bootstrap`] for the one method the user chose, never per Table 1 row.
    pub bootstrap: usize,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            conventions: Conventions::default(),
            theta_t_deg: 15.0,
            select: Method::Vq,
            codebook: 500,
            pairs: None,
            dedup: false,
            axes: Side::Eye,
            metric: Metric::Hemisphere,
            solver: Solver::Daniilidis,
            seed: 1,
            lbg: LbgConfig::default(),
            eval: EvalConfig::default(),
            max_gap_s: None,
            time_offset: TimeOffset::None,
            consistency: ConsistencyConfig::default(),
            robust: RobustConfig::default(),
            refine: false,
            frame_fit: true,
            bootstrap: 0,
        }
    }
}

impl Config {
    /// θt in radians.
    pub fn theta_t(&self) -> f64 {
        self.theta_t_deg.to_radians()
    }

    /// The number of pairs exhaustive search keeps.
    pub fn exhaustive_pairs(&self) -> usize {
        self.pairs.unwrap_or(self.codebook)
    }

    /// Checks ranges a user can get wrong.
    pub fn validate(&self) -> crate::Result<()> {
        use crate::Error::InvalidParameter;
        if !(0.0..90.0).contains(&self.theta_t_deg) {
            return Err(InvalidParameter(format!(
                "θt = {}° is outside [0°, 90°): the kept interval (θt, 180°-θt) would be empty",
                self.theta_t_deg
            )));
        }
        if self.codebook == 0 {
            return Err(InvalidParameter(
                "the codebook size must be at least 1".into(),
            ));
        }
        if self.pairs == Some(0) {
            return Err(InvalidParameter("--pairs must be at least 1".into()));
        }
        if self.eval.movements == 0 || self.eval.repetitions == 0 {
            return Err(InvalidParameter(
                "the evaluation needs at least one movement and one repetition".into(),
            ));
        }
        if self.max_gap_s.is_some_and(|g| g.is_nan() || g < 0.0) {
            return Err(InvalidParameter(
                "--max-gap must be a non-negative number of seconds".into(),
            ));
        }
        let positive = [
            (
                self.consistency.max_angle_gap_deg,
                "--max-angle-gap must be a positive number of degrees",
            ),
            (
                self.consistency.max_pitch_gap,
                "--max-pitch-gap must be a positive length in the input's unit",
            ),
            (
                self.robust.rotation_threshold_deg,
                "--inlier-rotation must be a positive number of degrees",
            ),
            (
                self.robust.translation_threshold,
                "--inlier-translation must be a positive length in the input's unit",
            ),
        ];
        for (value, message) in positive {
            if value.is_some_and(|v| v.is_nan() || v <= 0.0) {
                return Err(InvalidParameter(message.into()));
            }
        }
        if self.bootstrap == 1 {
            return Err(InvalidParameter(
                "--bootstrap needs at least 2 resamples (100 or more for 95% intervals)".into(),
            ));
        }
        if self.robust.max_hypotheses == 0 {
            return Err(InvalidParameter(
                "RANSAC needs at least one hypothesis".into(),
            ));
        }
        Ok(())
    }
}
