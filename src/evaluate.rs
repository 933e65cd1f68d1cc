//! The paper's Table 1 measures: how well X predicts the eye motions from the hand motions, over
//! randomly drawn relative movements, and how far X is from a ground truth.
//!
//! Difference rotations are decomposed into Cardan angles with nalgebra's `euler_angles`:
//! `R = Rz(γ) · Ry(β) · Rx(α)`, i.e. a rotation about x first, then y, then z, all about the
//! fixed axes; the table reports |α|, |β|, |γ| as "Cardan x, y, z".

use nalgebra::{Isometry3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::motion::MotionPair;
use crate::pose::Frames;

/// How the random relative movements are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EvalConfig {
    /// Movements drawn per repetition (the paper: 100).
    pub movements: usize,
    /// Repetitions averaged (the paper: 100).
    pub repetitions: usize,
    /// Seed of the draw, so that every method is judged on the same movements.
    pub seed: u64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            movements: 100,
            repetitions: 100,
            seed: 1,
        }
    }
}

/// Rotation error measures of a difference rotation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RotationErrors {
    /// Norm of the difference of the two unit quaternions after sign alignment (at most √2).
    pub quaternion: f64,
    /// |α|, |β|, |γ| of the difference rotation, degrees.
    pub cardan_deg: [f64; 3],
}

/// The Table 1 columns for one result.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotionErrors {
    /// Mean relative error of the norm of the predicted eye translation, percent.
    pub translation_percent: f64,
    /// Mean angle between predicted and measured eye translation, degrees.
    pub translation_direction_deg: f64,
    /// Mean rotation errors of the predicted eye motions.
    pub rotation: RotationErrors,
    /// Movements that entered the means.
    pub samples: usize,
}

/// Errors of X against a known X (the paper's "gt" rows).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TruthErrors {
    /// |t - t_true| / |t_true|, percent.
    pub translation_percent: f64,
    /// |t - t_true| in the input's length unit.
    pub translation_abs: f64,
    /// Rotation errors of X's rotation against the true one.
    pub rotation: RotationErrors,
    /// Angle of the difference rotation, degrees.
    pub rotation_angle_deg: f64,
}

/// Rotation errors of `estimate` against `reference`.
pub fn rotation_errors(
    estimate: &UnitQuaternion<f64>,
    reference: &UnitQuaternion<f64>,
) -> RotationErrors {
    let (q, r) = (estimate.quaternion(), reference.quaternion());
    let aligned = if q.dot(r) < 0.0 { -q } else { *q };
    let difference = estimate.inverse() * reference;
    let (x, y, z) = difference.euler_angles();
    RotationErrors {
        quaternion: (aligned - r).norm(),
        cardan_deg: [
            x.abs().to_degrees(),
            y.abs().to_degrees(),
            z.abs().to_degrees(),
        ],
    }
}

/// The Table 1 errors of X: each drawn movement's eye motion
/// is predicted as `B' = X⁻¹ A X` and compared with the measured B.
pub fn motion_errors(frames: &Frames, x: &Isometry3<f64>, config: &EvalConfig) -> MotionErrors {
    motion_errors_each(frames, std::slice::from_ref(x), config)
        .pop()
        .unwrap_or_default()
}

/// Movements drawn and judged at a time: the judging runs on every core, and the draws stay
/// bounded in memory however many the evaluation asks for.
const DRAW_BLOCK: usize = 4096;

/// [`motion_errors`] of each of `xs` on the same drawn movements, each movement's motions
/// computed once for all of them. The means are added in the order of the draws, so each
/// result is [`motion_errors`]'s to the last digit on any number of threads.
pub fn motion_errors_each(
    frames: &Frames,
    xs: &[Isometry3<f64>],
    config: &EvalConfig,
) -> Vec<MotionErrors> {
    let n = frames.len();
    if n < 2 || xs.is_empty() {
        return vec![MotionErrors::default(); xs.len()];
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let xs: Vec<(Isometry3<f64>, Isometry3<f64>)> = xs.iter().map(|x| (*x, x.inverse())).collect();
    let mut sums = vec![Sums::default(); xs.len()];
    let total = config.repetitions.saturating_mul(config.movements);
    let mut pairs: Vec<(usize, usize)> = Vec::with_capacity(DRAW_BLOCK.min(total));
    let mut judged: Vec<Option<Sample>> = Vec::with_capacity(DRAW_BLOCK.min(total) * xs.len());
    let mut drawn = 0;
    while drawn < total {
        let block = DRAW_BLOCK.min(total - drawn);
        drawn += block;
        pairs.clear();
        pairs.extend((0..block).map(|_| {
            let i = rng.random_range(0..n);
            let j = (i + rng.random_range(1..n)) % n;
            (i.min(j), i.max(j))
        }));
        judged.clear();
        judged.resize(block * xs.len(), None);
        judged
            .par_chunks_mut(xs.len())
            .zip(pairs.par_iter())
            .with_min_len(256)
            .for_each(|(out, &(i, j))| {
                if let Some(m) = MotionPair::between(frames, i, j) {
                    for (o, (x, x_inverse)) in out.iter_mut().zip(&xs) {
                        *o = Some(Sample::of(&m, x, x_inverse));
                    }
                }
            });
        for movement in judged.chunks(xs.len()) {
            for (sum, sample) in sums.iter_mut().zip(movement) {
                if let Some(sample) = sample {
                    sum.add(sample);
                }
            }
        }
    }
    sums.iter().map(Sums::means).collect()
}

/// One movement judged by one X.
#[derive(Debug, Clone, Copy)]
struct Sample {
    rotation: RotationErrors,
    /// The relative error of the translation's norm (percent) and the angle between the
    /// translations (degrees); none for a movement without translation.
    translation: Option<(f64, f64)>,
}

impl Sample {
    fn of(m: &MotionPair, x: &Isometry3<f64>, x_inverse: &Isometry3<f64>) -> Sample {
        let predicted = x_inverse * m.gripper_j_from_gripper_i * x;
        let measured = &m.camera_j_from_camera_i;
        let rotation = rotation_errors(&predicted.rotation, &measured.rotation);
        let (t_predicted, t_measured) = (predicted.translation.vector, measured.translation.vector);
        let norm = t_measured.norm();
        let translation = (norm > 1e-12).then(|| {
            (
                100.0 * (t_predicted.norm() - norm).abs() / norm,
                t_predicted.angle(&t_measured).to_degrees(),
            )
        });
        Sample {
            rotation,
            translation,
        }
    }
}

/// The sums of one X's samples, in the order drawn.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    errors: MotionErrors,
    translation_samples: usize,
}

impl Sums {
    fn add(&mut self, sample: &Sample) {
        let sums = &mut self.errors;
        sums.rotation.quaternion += sample.rotation.quaternion;
        for (s, r) in sums
            .rotation
            .cardan_deg
            .iter_mut()
            .zip(sample.rotation.cardan_deg)
        {
            *s += r;
        }
        sums.samples += 1;
        if let Some((percent, direction)) = sample.translation {
            sums.translation_percent += percent;
            sums.translation_direction_deg += direction;
            self.translation_samples += 1;
        }
    }

    fn means(&self) -> MotionErrors {
        let per = |sum: f64, count: usize| {
            if count > 0 {
                sum / count as f64
            } else {
                f64::NAN
            }
        };
        let (sums, samples) = (&self.errors, self.errors.samples);
        MotionErrors {
            translation_percent: per(sums.translation_percent, self.translation_samples),
            translation_direction_deg: per(
                sums.translation_direction_deg,
                self.translation_samples,
            ),
            rotation: RotationErrors {
                quaternion: per(sums.rotation.quaternion, samples),
                cardan_deg: sums.rotation.cardan_deg.map(|c| per(c, samples)),
            },
            samples,
        }
    }
}

/// Errors of `x` against the true X.
pub fn truth_errors(x: &Isometry3<f64>, truth: &Isometry3<f64>) -> TruthErrors {
    let difference = x.translation.vector - truth.translation.vector;
    let truth_norm = truth.translation.vector.norm();
    TruthErrors {
        translation_percent: if truth_norm > 0.0 {
            100.0 * difference.norm() / truth_norm
        } else {
            f64::NAN
        },
        translation_abs: difference.norm(),
        rotation: rotation_errors(&x.rotation, &truth.rotation),
        rotation_angle_deg: x.rotation.angle_to(&truth.rotation).to_degrees(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{SynthConfig, synthesize};
    use nalgebra::{Translation3, Vector3};

    /// The evaluation as one loop over the draws, summed as they come (the code before the
    /// blocks, word for word): what the blocks on every core must give to the last digit.
    fn one_by_one(frames: &Frames, x: &Isometry3<f64>, config: &EvalConfig) -> MotionErrors {
        let n = frames.len();
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let x_inverse = x.inverse();
        let mut sums = MotionErrors::default();
        let (mut translation_samples, mut samples) = (0usize, 0usize);
        for _ in 0..config.repetitions * config.movements {
            let i = rng.random_range(0..n);
            let j = (i + rng.random_range(1..n)) % n;
            let Some(m) = MotionPair::between(frames, i.min(j), i.max(j)) else {
                continue;
            };
            let predicted = x_inverse * m.gripper_j_from_gripper_i * x;
            let measured = &m.camera_j_from_camera_i;
            let rotation = rotation_errors(&predicted.rotation, &measured.rotation);
            sums.rotation.quaternion += rotation.quaternion;
            for (s, r) in sums.rotation.cardan_deg.iter_mut().zip(rotation.cardan_deg) {
                *s += r;
            }
            samples += 1;
            let (t_predicted, t_measured) =
                (predicted.translation.vector, measured.translation.vector);
            let norm = t_measured.norm();
            if norm > 1e-12 {
                sums.translation_percent += 100.0 * (t_predicted.norm() - norm).abs() / norm;
                sums.translation_direction_deg += t_predicted.angle(&t_measured).to_degrees();
                translation_samples += 1;
            }
        }
        let per = |sum: f64, count: usize| sum / count as f64;
        MotionErrors {
            translation_percent: per(sums.translation_percent, translation_samples),
            translation_direction_deg: per(sums.translation_direction_deg, translation_samples),
            rotation: RotationErrors {
                quaternion: per(sums.rotation.quaternion, samples),
                cardan_deg: sums.rotation.cardan_deg.map(|c| per(c, samples)),
            },
            samples,
        }
    }

    #[test]
    fn the_errors_of_several_x_are_each_ones_own_to_the_last_digit_on_any_number_of_threads() {
        let synthetic = synthesize(&SynthConfig {
            frames: 60,
            seed: 4,
            ..SynthConfig::default()
        });
        let frames = &synthetic.frames;
        let nudged = Isometry3::from_parts(
            Translation3::new(1.0, -2.0, 0.5),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.01, 0.0, -0.02)),
        ) * synthetic.x;
        // Two blocks and a part of a third, and fewer draws than one block.
        for (movements, repetitions) in [(100, 100), (7, 3)] {
            let config = EvalConfig {
                movements,
                repetitions,
                seed: 9,
            };
            let xs = [synthetic.x, nudged];
            let each = motion_errors_each(frames, &xs, &config);
            let one_thread = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap()
                .install(|| motion_errors_each(frames, &xs, &config));
            assert_eq!(each, one_thread);
            for (k, x) in xs.iter().enumerate() {
                let reference = one_by_one(frames, x, &config);
                assert_eq!(each[k], reference, "X {k}, {movements} × {repetitions}");
                assert_eq!(motion_errors(frames, x, &config), reference);
                assert_eq!(reference.samples, movements * repetitions);
            }
            // The nudged X predicts worse, and the true one from noisy frames not perfectly.
            assert!(each[1].rotation.quaternion > each[0].rotation.quaternion);
            assert!(each[0].translation_percent > 0.0);
        }
        assert!(motion_errors_each(frames, &[], &EvalConfig::default()).is_empty());
    }
}
