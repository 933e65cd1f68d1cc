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

/// The largest codebook (and `--pairs`): the paper's largest is 1100.
pub const MAX_CODEBOOK: usize = 100_000;
/// The most bootstrap resamples: each is a whole selection and solve.
pub const MAX_BOOTSTRAP: usize = 10_000;
/// The most random movements one evaluation draws (movements × repetitions).
pub const MAX_EVALUATION_DRAWS: usize = 10_000_000;
/// The most Lloyd iterations after a split.
pub const MAX_LBG_ITERATIONS: usize = 10_000;
/// The most RANSAC hypotheses.
pub const MAX_HYPOTHESES: usize = 1_000_000;
/// The largest time offset given in seconds: a day.
pub const MAX_TIME_OFFSET_S: f64 = 86_400.0;

/// The parameters of one calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
// A session saved before a field existed reads it as the default: sessions load forever.
#[serde(default)]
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

/// A configuration checked against every limit ([`Config::checked`]): the only kind the
/// pipeline runs, so no stage checks it again and none can be handed an unchecked one. Read
/// through `Deref`; a change goes through [`Checked::with`], which checks again.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked(Config);

impl std::ops::Deref for Checked {
    type Target = Config;

    fn deref(&self) -> &Config {
        &self.0
    }
}

impl Checked {
    /// The same parameters for another selection method (one row of Table 1): the method is
    /// not limited, so this needs no check.
    pub fn selecting(&self, method: Method) -> Checked {
        Checked(self.0.selecting(method))
    }

    /// The parameters changed by `change`, checked again.
    pub fn with(&self, change: impl FnOnce(&mut Config)) -> crate::Result<Checked> {
        let mut config = self.0.clone();
        change(&mut config);
        config.checked()
    }
}

impl Config {
    /// The same parameters for another selection method.
    pub fn selecting(&self, method: Method) -> Config {
        Config {
            select: method,
            ..self.clone()
        }
    }

    /// These parameters, checked ([`Config::validate`]).
    pub fn checked(&self) -> crate::Result<Checked> {
        self.validate()?;
        Ok(Checked(self.clone()))
    }

    /// θt in radians.
    pub fn theta_t(&self) -> f64 {
        self.theta_t_deg.to_radians()
    }

    /// The number of pairs exhaustive search keeps.
    pub fn exhaustive_pairs(&self) -> usize {
        self.pairs.unwrap_or(self.codebook)
    }

    /// Checks ranges a user can get wrong, and the limits that keep a calculation to seconds
    /// and its memory bounded.
    pub fn validate(&self) -> crate::Result<()> {
        use crate::Error::InvalidParameter;
        if !(0.0..90.0).contains(&self.theta_t_deg) {
            return Err(InvalidParameter(format!(
                "θt = {}° is outside [0°, 90°): the kept interval (θt, 180°-θt) would be empty",
                crate::numeric::short_number(self.theta_t_deg)
            )));
        }
        // One codevector selects one motion, and X needs two whose rotation axes differ.
        if self.codebook < 2 {
            return Err(InvalidParameter(format!(
                "the codebook size {} is less than 2: one motion cannot fix X, which needs two \
                 whose rotation axes differ (the paper uses 50 to 1100)",
                self.codebook
            )));
        }
        if self.codebook > MAX_CODEBOOK {
            return Err(InvalidParameter(format!(
                "the codebook size {} is larger than the {MAX_CODEBOOK} handeye allows (the \
                 paper's largest is 1100; a codebook larger than the motions is clamped to them)",
                self.codebook
            )));
        }
        if self.pairs.is_some_and(|p| p < 2) {
            return Err(InvalidParameter(
                "--pairs must be at least 2: X needs two motions whose rotation axes differ".into(),
            ));
        }
        if self.pairs.is_some_and(|p| p > MAX_CODEBOOK) {
            return Err(InvalidParameter(format!(
                "--pairs must be at most {MAX_CODEBOOK}"
            )));
        }
        if self.eval.movements == 0 || self.eval.repetitions == 0 {
            return Err(InvalidParameter(
                "the evaluation needs at least one movement and one repetition".into(),
            ));
        }
        let draws = self.eval.movements.checked_mul(self.eval.repetitions);
        if draws.is_none_or(|d| d > MAX_EVALUATION_DRAWS) {
            return Err(InvalidParameter(format!(
                "--movements {} × --repetitions {} random movements are more than the \
                 {MAX_EVALUATION_DRAWS} an evaluation may draw (the paper's 100 × 100 is 10000)",
                self.eval.movements, self.eval.repetitions
            )));
        }
        let lbg = &self.lbg;
        let fraction = |v: f64| v.is_finite() && v > 0.0 && v < 1.0;
        if !fraction(lbg.threshold) {
            return Err(InvalidParameter(format!(
                "--lbg-threshold {} is not a fraction above 0 and below 1 (the relative decrease \
                 of distortion at which LBG stops; the paper uses 0.001)",
                crate::numeric::short_number(lbg.threshold)
            )));
        }
        if let Some(coarse) = lbg.coarse_threshold.filter(|&t| !fraction(t)) {
            return Err(InvalidParameter(format!(
                "the LBG coarse threshold {} is not a fraction above 0 and below 1",
                crate::numeric::short_number(coarse)
            )));
        }
        if !(lbg.perturbation.is_finite() && lbg.perturbation > 0.0 && lbg.perturbation < 1.0)
            || lbg.max_iterations > MAX_LBG_ITERATIONS
            || lbg.coarse_points_per_cell == Some(0)
            || lbg.summary_bins_per_cell == Some(0)
        {
            return Err(InvalidParameter(format!(
                "the LBG settings are out of range: the perturbation is a fraction above 0 and \
                 below 1, at most {MAX_LBG_ITERATIONS} iterations, at least 1 point and 1 summary bin \
                 per cell"
            )));
        }
        if let TimeOffset::Seconds(s) = self.time_offset
            && !(s.is_finite() && s.abs() <= MAX_TIME_OFFSET_S)
        {
            return Err(InvalidParameter(format!(
                "--time-offset {} s is beyond ±{MAX_TIME_OFFSET_S} s: give the eye clock's \
                 offset in seconds, or auto",
                crate::numeric::short_number(s)
            )));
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
        if self.bootstrap > MAX_BOOTSTRAP {
            return Err(InvalidParameter(format!(
                "--bootstrap {} is more than the {MAX_BOOTSTRAP} resamples handeye draws (200 \
                 give 95% intervals to a few percent)",
                self.bootstrap
            )));
        }
        if self.robust.max_hypotheses == 0 {
            return Err(InvalidParameter(
                "RANSAC needs at least one hypothesis".into(),
            ));
        }
        if self.robust.max_hypotheses > MAX_HYPOTHESES {
            return Err(InvalidParameter(format!(
                "RANSAC may draw at most {MAX_HYPOTHESES} hypotheses"
            )));
        }
        Ok(())
    }
}
