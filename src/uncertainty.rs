//! Uncertainty of X by the bootstrap: resample the frames with replacement, fit X again on
//! each resample, and read standard deviations and 95% percentile intervals off the spread of
//! the results.
//!
//! At 30 Hz neighbouring frames share their errors (a pattern detector errs alike on similar
//! views, a wandering clock or a slow tracker drift moves many frames at once), and resampling
//! single frames would treat each as independent evidence: intervals far too narrow. So the
//! frames are resampled in blocks of consecutive frames (the moving-block bootstrap), each
//! block as long as the errors remember (see [`block_length`]; shorter blocks cut correlated
//! runs apart and narrow the intervals). Measured on synthetic 30 Hz recordings with an error
//! wandering with a correlation time of 0.2 s: with it dominant, 95 % intervals held the truth
//! in 95 % of cases (blocks of 60–90 frames); under 0.5° of white jitter, 90 % (blocks of 30–50
//! frames; with blocks of τ alone, 6–7 frames, 88 %).
//!
//! Translation is reported per component of X's translation. Rotation is reported as the small
//! rotation from the estimate to each resampled X, about X's own x, y and z axes, in degrees:
//! unlike Euler angles it has no wrap-around and no gimbal lock, and it reads directly as "X's
//! rotation is known to ±0.05° about its x axis".

use nalgebra::{Isometry3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::pose::Frames;
use crate::stats::median;

/// A standard deviation and a 95% interval of one component.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Standard deviation over the resamples.
    pub std: f64,
    /// 2.5th percentile.
    pub low: f64,
    /// 97.5th percentile.
    pub high: f64,
    /// Resamples more than three interval widths outside the interval: a few solutions far
    /// off make the standard deviation many times what the interval suggests.
    pub far: usize,
}

impl Interval {
    /// Whether the value lies in [low, high].
    pub fn contains(&self, value: f64) -> bool {
        self.low <= value && value <= self.high
    }
}

/// The bootstrap's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Uncertainty {
    /// Resamples that gave an X.
    pub samples: usize,
    /// Consecutive frames per resampled block (1: frames resampled one by one).
    pub block_frames: usize,
    /// Resamples on which selection or the solver failed (left out).
    pub failed: usize,
    /// Components x, y, z of X's translation, in the input's length unit.
    pub translation: [Interval; 3],
    /// Rotation from the estimate to the resampled X about X's x, y and z axes, degrees; the
    /// estimate itself is at zero.
    pub rotation_deg: [Interval; 3],
}

impl Uncertainty {
    /// For each of the six components, whether `truth` lies in its 95% interval.
    pub fn contains(&self, estimate: &Isometry3<f64>, truth: &Isometry3<f64>) -> [bool; 6] {
        let deviation = rotation_deviation_deg(estimate, truth);
        let t = truth.translation.vector;
        [
            self.translation[0].contains(t.x),
            self.translation[1].contains(t.y),
            self.translation[2].contains(t.z),
            self.rotation_deg[0].contains(deviation.x),
            self.rotation_deg[1].contains(deviation.y),
            self.rotation_deg[2].contains(deviation.z),
        ]
    }
}

/// The rotation from `estimate` to `other` as a rotation vector in the estimate's frame,
/// degrees.
pub fn rotation_deviation_deg(estimate: &Isometry3<f64>, other: &Isometry3<f64>) -> Vector3<f64> {
    (estimate.rotation.inverse() * other.rotation)
        .scaled_axis()
        .map(f64::to_degrees)
}

/// The frames at the given indices.
pub fn pick(frames: &Frames, indices: &[usize]) -> Frames {
    let take = |poses: &[Isometry3<f64>]| -> Vec<Isometry3<f64>> {
        indices
            .iter()
            .filter_map(|&k| poses.get(k).copied())
            .collect()
    };
    Frames {
        base_from_gripper: take(&frames.base_from_gripper),
        camera_from_target: take(&frames.camera_from_target),
        times: frames
            .times
            .as_ref()
            .map(|t| indices.iter().filter_map(|&k| t.get(k).copied()).collect()),
    }
}

/// The frames at indices drawn uniformly with replacement, in ascending order so that temporal
/// order still means neighbouring frames.
pub fn resample(frames: &Frames, rng: &mut ChaCha8Rng) -> Frames {
    resample_blocks(frames, 1, rng)
}

/// A moving-block resample: blocks of `block` consecutive frames (wrapping around at the end)
/// from starts drawn uniformly, as many as make up the recording's length again, each block in
/// order and the blocks in the order of their starts.
pub fn resample_blocks(frames: &Frames, block: usize, rng: &mut ChaCha8Rng) -> Frames {
    pick(frames, &block_indices(frames.len(), block, rng))
}

/// The indices of a moving-block resample of `n` frames (see [`resample_blocks`]).
pub fn block_indices(n: usize, block: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    if n == 0 {
        return Vec::new();
    }
    let block = block.clamp(1, n);
    let mut starts: Vec<usize> = (0..n.div_ceil(block))
        .map(|_| rng.random_range(0..n))
        .collect();
    starts.sort_unstable();
    starts
        .iter()
        .flat_map(|&s| (0..block).map(move |k| (s + k) % n))
        .take(n)
        .collect()
}

/// Longest block of the bootstrap, as a fraction of the recording: with fewer than ten blocks
/// the resamples hardly differ from the recording.
const MAX_BLOCK_FRACTION: usize = 10;

/// Sokal's window: the autocorrelation is summed over this many times τ.
const SOKAL_WINDOW: f64 = 5.0;

/// Block length in integrated autocorrelation times.
const BLOCK_TIMES_TAU: f64 = 6.0;

/// Block length in correlation lengths of a wandering error.
const BLOCK_TIMES_MEMORY: f64 = 8.0;

/// The block length for these frames at X: six times the integrated autocorrelation time τ of
/// the frames' residuals (`C⁻¹ H X E`, each component over its own spread, C the mean of
/// `H X E`) or eight times the correlation length of a slowly wandering part, whichever is
/// longer, at most a tenth of the recording.
pub fn block_length(frames: &Frames, x: &Isometry3<f64>) -> usize {
    let n = frames.len();
    let limit = (n / MAX_BLOCK_FRACTION).max(1);
    let Some(constant) = crate::solve::frames::fit_constant(frames, x) else {
        return 1;
    };
    let residuals: Vec<[f64; 6]> = crate::solve::frames::frame_residuals(frames, x, &constant)
        .map(|(r, t)| [r.x, r.y, r.z, t.x, t.y, t.z])
        .collect();
    if residuals.len() < 4 {
        return 1;
    }
    // Each component centred, clipped at three robust standard deviations (a few failed
    // detections would otherwise dominate the sums and hide the correlation of the rest) and
    // scaled, its autocorrelation averaged over the six.
    let columns: Vec<Vec<f64>> = (0..6)
        .map(|c| {
            let values: Vec<f64> = residuals.iter().map(|r| r[c]).collect();
            let centre = median(values.clone()).unwrap_or(0.0);
            let spread =
                1.4826 * median(values.iter().map(|v| (v - centre).abs()).collect()).unwrap_or(0.0);
            let clip = 3.0 * spread.max(1e-300);
            let values: Vec<f64> = values
                .iter()
                .map(|v| (v - centre).clamp(-clip, clip))
                .collect();
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let centred: Vec<f64> = values.iter().map(|v| v - mean).collect();
            let spread = centred
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
                .max(1e-300);
            centred.iter().map(|v| v / spread).collect()
        })
        .collect();
    let autocorrelation = |lag: usize| {
        columns
            .iter()
            .map(|c| {
                c.iter()
                    .zip(c.iter().skip(lag))
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
            })
            .sum::<f64>()
            / 6.0
    };
    // τ = 1 + 2 Σ ρ(lag) over a window of M lags, M the first with M ≥ 5 τ(M) (Sokal's
    // automatic window).
    let rho: Vec<f64> = (1..limit.max(2)).map(autocorrelation).collect();
    let mut tau = 1.0;
    let mut window = 0;
    for (lag, r) in (1..).zip(&rho) {
        if lag as f64 >= SOKAL_WINDOW * tau {
            break;
        }
        tau += 2.0 * r;
        window = lag;
    }
    // A slowly wandering error under strong white jitter has a small τ but a long memory,
    // and blocks must outlast the memory, not τ: its correlation length ℓ = Σ ρ / ρ(1) (for
    // an autoregressive error 1 / (1 - φ)), read only where ρ(1) stands out of the noise
    // of an autocorrelation of independent frames (about 1 / √(6 n)).
    let first = rho.first().copied().unwrap_or(0.0);
    let memory = if first > 3.0 / (6.0 * n as f64).sqrt() {
        rho.iter().take(window.max(1)).sum::<f64>() / first
    } else {
        0.0
    };
    let block = (BLOCK_TIMES_TAU * tau.max(1.0)).max(BLOCK_TIMES_MEMORY * memory);
    (block.round() as usize).clamp(1, limit)
}

/// Standard deviation and percentile interval of the values (sorted in place).
fn interval(values: &mut [f64]) -> Interval {
    let n = values.len();
    if n == 0 {
        return Interval {
            std: f64::NAN,
            low: f64::NAN,
            high: f64::NAN,
            far: 0,
        };
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>()
        / (n.saturating_sub(1).max(1)) as f64;
    values.sort_by(|a, b| a.total_cmp(b));
    let quantile = |q: f64| {
        let position = q * (n - 1) as f64;
        let (below, above) = (position.floor() as usize, position.ceil() as usize);
        let fraction = position - below as f64;
        let at = |k: usize| values.get(k).copied().unwrap_or(f64::NAN);
        at(below) * (1.0 - fraction) + at(above) * fraction
    };
    let (low, high) = (quantile(0.025), quantile(0.975));
    // Floored, so that resamples all alike but for rounding are not far from each other.
    let scale = low.abs().max(high.abs()).max(1.0);
    let reach = (FAR_WIDTHS * (high - low)).max(1e-9 * scale);
    let far = values
        .iter()
        .filter(|&&v| v < low - reach || v > high + reach)
        .count();
    Interval {
        std: variance.sqrt(),
        low,
        high,
        far,
    }
}

/// Interval widths outside the interval beyond which a resample is far off (for normal
/// resamples 1.96 + 3 × 3.92 = 13.7 σ out: none ever is).
const FAR_WIDTHS: f64 = 3.0;

/// The statistics of the resampled solutions around the estimate.
pub fn summarize(
    estimate: &Isometry3<f64>,
    solutions: &[Isometry3<f64>],
    failed: usize,
    block_frames: usize,
) -> Uncertainty {
    let column = |f: &dyn Fn(&Isometry3<f64>) -> f64| -> Interval {
        let mut values: Vec<f64> = solutions.iter().map(f).collect();
        interval(&mut values)
    };
    let deviation = |x: &Isometry3<f64>| rotation_deviation_deg(estimate, x);
    Uncertainty {
        samples: solutions.len(),
        block_frames,
        failed,
        translation: [
            column(&|x| x.translation.x),
            column(&|x| x.translation.y),
            column(&|x| x.translation.z),
        ],
        rotation_deg: [
            column(&|x| deviation(x).x),
            column(&|x| deviation(x).y),
            column(&|x| deviation(x).z),
        ],
    }
}
