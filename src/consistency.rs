//! The consistency filter: a stage between pre-selection and selection that drops relative
//! motions whose hand and eye sides cannot belong to one rigid X.
//!
//! `A = X B X⁻¹` makes the rotation angles of A and B equal and their screw pitches
//! (translation along the rotation axis) equal, whatever X is. A pose with a bad detection, a
//! tracker glitch or a dropped timestamp breaks these invariants for every motion it is part
//! of, so such motions can be found before X is known.
//!
//! The tolerances are scale-free by default: a multiple of the robust spread (median absolute
//! gap) of the candidates themselves, so they fit whatever the tracker's and the pattern's noise
//! is and whatever the length unit; a user can fix them instead.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::motion::Motions;

/// How the filter decides; part of [`crate::config::Config`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ConsistencyConfig {
    /// Whether the filter runs at all.
    pub enabled: bool,
    /// A fixed angle tolerance in degrees instead of the automatic one.
    pub max_angle_gap_deg: Option<f64>,
    /// A fixed pitch tolerance in the input's length unit instead of the automatic one.
    pub max_pitch_gap: Option<f64>,
}

impl Default for ConsistencyConfig {
    fn default() -> Self {
        ConsistencyConfig {
            enabled: true,
            max_angle_gap_deg: None,
            max_pitch_gap: None,
        }
    }
}

/// Automatic tolerances are this many robust standard deviations: far enough out that clean
/// Gaussian noise loses about one motion in a million.
pub const SIGMAS: f64 = 5.0;
/// The median of |e| for zero-mean Gaussian e is 0.6745 σ.
const MEDIAN_TO_SIGMA: f64 = 1.0 / 0.674_489_75;
/// Floors keep noise-free data from getting tolerances of zero.
const MIN_ANGLE_GAP_DEG: f64 = 0.05;
/// The pitch floor, as a fraction of the median translation length of the eye motions.
const MIN_PITCH_GAP_FRACTION: f64 = 1e-4;

/// Why a motion was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    /// Hand and eye rotation angles differ by more than the tolerance.
    Angle,
    /// Their screw pitches differ by more than the tolerance (and the angles agree).
    Pitch,
}

/// The tolerances in force and what they did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Consistency {
    /// Angle tolerance, degrees.
    pub angle_tolerance_deg: f64,
    /// Pitch tolerance, in the input's length unit.
    pub pitch_tolerance: f64,
    /// Whether the tolerances came from the data (true) or from the user.
    pub automatic: bool,
    /// Median angle gap of the candidates, degrees.
    pub median_angle_gap_deg: f64,
    /// Median pitch gap of the candidates.
    pub median_pitch_gap: f64,
    /// Motions examined.
    pub examined: usize,
    /// Rejected because the angles disagree.
    pub rejected_angle: usize,
    /// Rejected because the pitches disagree (angles within tolerance).
    pub rejected_pitch: usize,
}

impl Consistency {
    /// The robust standard deviation of the angle gaps, radians.
    pub fn angle_sigma(&self) -> f64 {
        (MEDIAN_TO_SIGMA * self.median_angle_gap_deg).to_radians()
    }

    /// The robust standard deviation of the pitch gaps, length units.
    pub fn pitch_sigma(&self) -> f64 {
        MEDIAN_TO_SIGMA * self.median_pitch_gap
    }

    /// Motions rejected for either reason.
    pub fn rejected(&self) -> usize {
        self.rejected_angle + self.rejected_pitch
    }

    /// Whether motion `k` of `motions` fails, and why.
    pub fn judge(&self, motions: &Motions, k: usize) -> Option<Reason> {
        let angle_gap = f64::from(*motions.angle_gaps.get(k)?).to_degrees();
        let pitch_gap = f64::from(*motions.pitch_gaps.get(k)?);
        // NaN gaps (a broken pose) fail too.
        let within =
            |gap: f64, tolerance: f64| gap.partial_cmp(&tolerance).is_some_and(|o| o.is_le());
        if !within(angle_gap, self.angle_tolerance_deg) {
            Some(Reason::Angle)
        } else if !within(pitch_gap, self.pitch_tolerance) {
            Some(Reason::Pitch)
        } else {
            None
        }
    }
}

/// The median of the gaps at `indices` (0 for none). The gaps are f32: selecting among them
/// and widening the one selected gives the f64 median exactly (widening keeps the order).
fn median_gap(gaps: &[f32], indices: Option<&[usize]>) -> f64 {
    let median = match indices {
        // Indices past the end have no gap and are left out.
        Some(indices) => crate::stats::median_f32(indices.len(), |i| {
            indices.get(i).and_then(|&k| gaps.get(k)).copied()
        }),
        None => crate::stats::median_f32(gaps.len(), |i| gaps.get(i).copied()),
    };
    median.map_or(0.0, f64::from)
}

/// The tolerances for these candidates (without judging them yet). `translation_scale` is a
/// typical translation length of the motions, for the floor of the pitch tolerance.
pub fn tolerances(
    candidates: &Motions,
    config: &ConsistencyConfig,
    translation_scale: f64,
) -> Consistency {
    tolerances_at(candidates, None, config, translation_scale)
}

/// [`tolerances`] for the motions at `indices` of `motions` (all of them for `None`), without
/// copying them out first.
pub fn tolerances_at(
    motions: &Motions,
    indices: Option<&[usize]>,
    config: &ConsistencyConfig,
    translation_scale: f64,
) -> Consistency {
    let (median_angle, median_pitch) = rayon::join(
        || median_gap(&motions.angle_gaps, indices).to_degrees(),
        || median_gap(&motions.pitch_gaps, indices),
    );
    let auto_angle = (SIGMAS * MEDIAN_TO_SIGMA * median_angle).max(MIN_ANGLE_GAP_DEG);
    let auto_pitch = (SIGMAS * MEDIAN_TO_SIGMA * median_pitch)
        .max(MIN_PITCH_GAP_FRACTION * translation_scale)
        .max(f64::MIN_POSITIVE);
    Consistency {
        angle_tolerance_deg: config.max_angle_gap_deg.unwrap_or(auto_angle),
        pitch_tolerance: config.max_pitch_gap.unwrap_or(auto_pitch),
        automatic: config.max_angle_gap_deg.is_none() && config.max_pitch_gap.is_none(),
        median_angle_gap_deg: median_angle,
        median_pitch_gap: median_pitch,
        examined: indices.map_or(motions.len(), <[usize]>::len),
        ..Consistency::default()
    }
}

/// [`judge_at`] keeping the motions that pass in `indices` itself: no second vector of
/// indices (92 MB at 5,000 frames).
pub fn judge_in_place(
    motions: &Motions,
    indices: &mut Vec<usize>,
    tolerances: Consistency,
) -> Consistency {
    let mut report = tolerances;
    let verdicts: Vec<Option<Reason>> = indices
        .par_iter()
        .with_min_len(16_384)
        .map(|&k| report.judge(motions, k))
        .collect();
    debug_assert_eq!(verdicts.len(), indices.len());
    let mut verdict = verdicts.iter();
    indices.retain(|_| match verdict.next() {
        Some(Some(Reason::Angle)) => {
            report.rejected_angle += 1;
            false
        }
        Some(Some(Reason::Pitch)) => {
            report.rejected_pitch += 1;
            false
        }
        _ => true,
    });
    indices.shrink_to_fit();
    report
}

/// Of the motions at `indices`, those that pass `tolerances` (from [`tolerances_at`] on the
/// same indices), in order, and the report with the rejections counted. The indices are
/// motions of `motions` (as [`Motions::preselected`] gives them).
pub fn judge_at(
    motions: &Motions,
    indices: &[usize],
    tolerances: Consistency,
) -> (Vec<usize>, Consistency) {
    let mut kept = indices.to_vec();
    let report = judge_in_place(motions, &mut kept, tolerances);
    (kept, report)
}

/// Splits the candidates into those that pass `tolerances` (from [`tolerances`] on the same
/// candidates) and the report with the rejections counted.
pub fn filter(candidates: Motions, tolerances: Consistency) -> (Motions, Consistency) {
    let all: Vec<usize> = (0..candidates.len()).collect();
    let (kept, report) = judge_at(&candidates, &all, tolerances);
    if kept.len() == candidates.len() {
        return (candidates, report);
    }
    (candidates.subset(&kept), report)
}
