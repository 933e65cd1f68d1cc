//! Uncertainty of X by the bootstrap: resample the frames with replacement, run selection and
//! solver again on each resample, and read standard deviations and 95% percentile intervals off
//! the spread of the results.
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

/// A standard deviation and a 95% interval of one component.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Standard deviation over the resamples.
    pub std: f64,
    /// 2.5th percentile.
    pub low: f64,
    /// 97.5th percentile.
    pub high: f64,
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

/// The frames at indices drawn uniformly with replacement, in ascending order so that temporal
/// order still means neighbouring frames.
pub fn resample(frames: &Frames, rng: &mut ChaCha8Rng) -> Frames {
    let n = frames.len();
    let mut indices: Vec<usize> = (0..n).map(|_| rng.random_range(0..n.max(1))).collect();
    indices.sort_unstable();
    let pick = |poses: &[Isometry3<f64>]| -> Vec<Isometry3<f64>> {
        indices
            .iter()
            .filter_map(|&k| poses.get(k).copied())
            .collect()
    };
    Frames {
        base_from_gripper: pick(&frames.base_from_gripper),
        camera_from_target: pick(&frames.camera_from_target),
        times: frames
            .times
            .as_ref()
            .map(|t| indices.iter().filter_map(|&k| t.get(k).copied()).collect()),
    }
}

/// Standard deviation and percentile interval of the values (sorted in place).
fn interval(values: &mut [f64]) -> Interval {
    let n = values.len();
    if n == 0 {
        return Interval {
            std: f64::NAN,
            low: f64::NAN,
            high: f64::NAN,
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
    Interval {
        std: variance.sqrt(),
        low: quantile(0.025),
        high: quantile(0.975),
    }
}

/// The statistics of the resampled solutions around the estimate.
pub fn summarize(
    estimate: &Isometry3<f64>,
    solutions: &[Isometry3<f64>],
    failed: usize,
) -> Uncertainty {
    let column = |f: &dyn Fn(&Isometry3<f64>) -> f64| -> Interval {
        let mut values: Vec<f64> = solutions.iter().map(f).collect();
        interval(&mut values)
    };
    let deviation = |x: &Isometry3<f64>| rotation_deviation_deg(estimate, x);
    Uncertainty {
        samples: solutions.len(),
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
