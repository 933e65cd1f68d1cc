//! Synthetic hand-held sequences with a known X, like the paper's *Synth*: a camera sweeping
//! smoothly over a calibration pattern with small rotations between frames, the hand poses
//! following from X, and zero-mean Gaussian noise on the eye poses.

use std::f64::consts::TAU;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::pose::{Format, Frames, PoseStream, StampedPose};

/// Parameters of a synthetic sequence. Lengths are millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SynthConfig {
    /// Number of frames.
    pub frames: usize,
    /// Seed of the trajectory, of X and of the noise.
    pub seed: u64,
    /// Frame rate, for the timestamps.
    pub rate_hz: f64,
    /// Standard deviation of the eye rotation noise per axis, degrees.
    pub eye_rotation_noise_deg: f64,
    /// Standard deviation of the eye translation noise per axis, mm.
    pub eye_translation_noise: f64,
    /// Standard deviation of the hand rotation noise per axis, degrees.
    pub hand_rotation_noise_deg: f64,
    /// Standard deviation of the hand translation noise per axis, mm.
    pub hand_translation_noise: f64,
    /// A deliberately bad recording: the camera only rolls about its optical axis while it
    /// moves, so every rotation axis is the camera's z.
    pub single_axis: bool,
    /// Fraction of eye poses grossly corrupted (a failed pattern detection), in [0, 1].
    pub outlier_fraction: f64,
    /// Rotation of a corrupted eye pose about a random axis, degrees.
    pub outlier_rotation_deg: f64,
    /// Displacement of a corrupted eye pose in a random direction, mm.
    pub outlier_translation: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            frames: 108,
            seed: 1,
            rate_hz: 25.0,
            eye_rotation_noise_deg: 0.1,
            eye_translation_noise: 0.5,
            hand_rotation_noise_deg: 0.0,
            hand_translation_noise: 0.0,
            single_axis: false,
            outlier_fraction: 0.0,
            outlier_rotation_deg: 5.0,
            outlier_translation: 30.0,
        }
    }
}

/// A synthetic sequence and its truth.
#[derive(Debug, Clone)]
pub struct Synthetic {
    /// Noisy frames (`base_from_gripper`, `camera_from_target`) with timestamps.
    pub frames: Frames,
    /// The true X, `gripper_from_camera`.
    pub gripper_from_camera: Isometry3<f64>,
    /// Indices of the corrupted eye poses, ascending.
    pub corrupted: Vec<usize>,
}

/// A smooth periodic signal: a sum of two sines with seeded phases.
struct Wave {
    amplitude: f64,
    frequencies: [f64; 2],
    phases: [f64; 2],
}

impl Wave {
    fn new(rng: &mut ChaCha8Rng, amplitude: f64) -> Wave {
        Wave {
            amplitude,
            frequencies: [rng.random_range(0.6..1.4), rng.random_range(1.5..2.5)],
            phases: [rng.random_range(0.0..TAU), rng.random_range(0.0..TAU)],
        }
    }

    /// Value at u in [0, 1] (the whole sequence).
    fn at(&self, u: f64) -> f64 {
        let [f1, f2] = self.frequencies;
        let [p1, p2] = self.phases;
        self.amplitude * (0.75 * (TAU * f1 * u + p1).sin() + 0.25 * (TAU * f2 * u + p2).sin())
    }
}

/// The camera's smooth path: where it is and where it looks at each u in [0, 1].
struct Trajectory {
    azimuth: Wave,
    elevation: Wave,
    distance: Wave,
    roll: Wave,
    tilt: Wave,
    pan: Wave,
    azimuth_offset: f64,
    single_axis: bool,
}

impl Trajectory {
    fn new(rng: &mut ChaCha8Rng, single_axis: bool) -> Trajectory {
        Trajectory {
            azimuth: Wave::new(rng, 70f64.to_radians()),
            elevation: Wave::new(rng, 20f64.to_radians()),
            distance: Wave::new(rng, 80.0),
            roll: Wave::new(rng, 40f64.to_radians()),
            tilt: Wave::new(rng, 12f64.to_radians()),
            pan: Wave::new(rng, 12f64.to_radians()),
            azimuth_offset: rng.random_range(0.0..TAU),
            single_axis,
        }
    }

    fn base_from_camera(&self, u: f64) -> Isometry3<f64> {
        let (az, el) = (
            self.azimuth_offset + self.azimuth.at(u),
            50f64.to_radians() + self.elevation.at(u),
        );
        let d = 400.0 + self.distance.at(u);
        let position = Point3::new(
            d * el.cos() * az.cos(),
            d * el.cos() * az.sin(),
            d * el.sin(),
        );
        // Camera z looks at the pattern's centre (OpenCV camera convention), then rolls about its
        // optical axis and wobbles off it, as a hand would.
        let (look, wobble) = if self.single_axis {
            // A fixed viewing direction and only roll: every relative rotation is about the
            // camera's z axis.
            let fixed = Point3::new(0.0, -200.0, 400.0);
            let look = UnitQuaternion::face_towards(&(Point3::origin() - fixed), &Vector3::z());
            (
                look,
                UnitQuaternion::from_euler_angles(0.0, 0.0, 2.0 * self.roll.at(u)),
            )
        } else {
            let look = UnitQuaternion::face_towards(&(Point3::origin() - position), &Vector3::z());
            (
                look,
                UnitQuaternion::from_euler_angles(self.tilt.at(u), self.pan.at(u), self.roll.at(u)),
            )
        };
        Isometry3::from_parts(Translation3::from(position.coords), look * wobble)
    }
}

/// The seeded draws every synthetic recording starts with, in a fixed order: the stream of
/// random numbers, X, the trajectory, and the noise of each side.
fn setup(config: &SynthConfig) -> (ChaCha8Rng, Isometry3<f64>, Trajectory, Noise, Noise) {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let gripper_from_camera = random_hand_eye(&mut rng);
    let trajectory = Trajectory::new(&mut rng, config.single_axis);
    let eye_noise = Noise::new(config.eye_rotation_noise_deg, config.eye_translation_noise);
    let hand_noise = Noise::new(
        config.hand_rotation_noise_deg,
        config.hand_translation_noise,
    );
    (rng, gripper_from_camera, trajectory, eye_noise, hand_noise)
}

/// Makes a sequence. The pattern lies in the base's xy plane at the origin; the camera looks
/// at it from 300 mm to 500 mm, sweeping in azimuth and elevation, rolling and wobbling.
pub fn synthesize(config: &SynthConfig) -> Synthetic {
    let (mut rng, gripper_from_camera, trajectory, eye_noise, hand_noise) = setup(config);
    let n = config.frames.max(2);
    let mut frames = Frames::default();
    let mut times = Vec::with_capacity(n);
    for k in 0..n {
        let u = k as f64 / (n - 1) as f64;
        let base_from_camera = trajectory.base_from_camera(u);
        let base_from_gripper = base_from_camera * gripper_from_camera.inverse();
        let camera_from_target = base_from_camera.inverse();
        frames
            .base_from_gripper
            .push(hand_noise.apply(&base_from_gripper, &mut rng));
        frames
            .camera_from_target
            .push(eye_noise.apply(&camera_from_target, &mut rng));
        times.push(k as f64 / config.rate_hz);
    }
    frames.times = Some(times);
    let corrupted = corrupt(&mut frames.camera_from_target, config);
    Synthetic {
        frames,
        gripper_from_camera,
        corrupted,
    }
}

/// Two unsynchronised streams of one continuous motion, as a tracker and a camera record it.
#[derive(Debug, Clone)]
pub struct Streams {
    /// `base_from_gripper` at the hand rate, on the hand clock from 0.
    pub hand: PoseStream,
    /// `camera_from_target` at the eye rate, stamped by the eye clock.
    pub eye: PoseStream,
    /// The true X.
    pub gripper_from_camera: Isometry3<f64>,
}

/// Hand poses at `hand_rate_hz` and eye poses at `eye_rate_hz` over `duration_s` of one motion
/// (the trajectory of [`synthesize`], `config.frames` and `config.rate_hz` unused), the eye
/// clock running `offset_s` behind the hand clock: adding `offset_s` to the eye timestamps puts
/// them on the hand clock.
pub fn synthesize_streams(
    config: &SynthConfig,
    duration_s: f64,
    hand_rate_hz: f64,
    eye_rate_hz: f64,
    offset_s: f64,
) -> Streams {
    let (mut rng, gripper_from_camera, trajectory, eye_noise, hand_noise) = setup(config);
    let samples = |rate: f64| (duration_s * rate).floor() as usize + 1;
    let mut hand = Vec::new();
    for k in 0..samples(hand_rate_hz) {
        let t = k as f64 / hand_rate_hz;
        let base_from_gripper =
            trajectory.base_from_camera(t / duration_s) * gripper_from_camera.inverse();
        hand.push(StampedPose {
            time: Some(t),
            pose: hand_noise.apply(&base_from_gripper, &mut rng),
            line: k + 1,
        });
    }
    let mut eye = Vec::new();
    // The camera starts a little later than the tracker, as it would.
    let first = 0.1 + offset_s.abs();
    for k in 0..samples(eye_rate_hz) {
        let t = first + k as f64 / eye_rate_hz;
        if t > duration_s - offset_s.abs() - 0.1 {
            break;
        }
        let camera_from_target = trajectory.base_from_camera(t / duration_s).inverse();
        eye.push(StampedPose {
            time: Some(t - offset_s),
            pose: eye_noise.apply(&camera_from_target, &mut rng),
            line: k + 1,
        });
    }
    let stream = |poses, name: &str| PoseStream {
        path: name.into(),
        format: Format::Tum,
        poses,
        warnings: Vec::new(),
    };
    Streams {
        hand: stream(hand, "hand (synthetic)"),
        eye: stream(eye, "eye (synthetic)"),
        gripper_from_camera,
    }
}

/// Corrupts `outlier_fraction` of the poses, chosen by a random stream of their own so that the
/// rest of the sequence is the same as without outliers.
fn corrupt(poses: &mut [Isometry3<f64>], config: &SynthConfig) -> Vec<usize> {
    let count = (config.outlier_fraction.clamp(0.0, 1.0) * poses.len() as f64).round() as usize;
    if count == 0 {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x0b5e_55ed);
    let mut chosen = rand::seq::index::sample(&mut rng, poses.len(), count).into_vec();
    chosen.sort_unstable();
    for &k in &chosen {
        let direction = random_unit(&mut rng);
        let axis = nalgebra::Unit::new_normalize(random_unit(&mut rng));
        if let Some(pose) = poses.get_mut(k) {
            *pose = Isometry3::from_parts(
                Translation3::from(
                    pose.translation.vector + config.outlier_translation * direction,
                ),
                UnitQuaternion::from_axis_angle(&axis, config.outlier_rotation_deg.to_radians())
                    * pose.rotation,
            );
        }
    }
    chosen
}

/// A uniformly distributed unit vector.
fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let norm = v.norm();
        if norm > 1e-3 && norm <= 1.0 {
            return v / norm;
        }
    }
}

/// A plausible camera mount: a rotation of 30° to 150° about a random axis and an offset of up
/// to 60 mm sideways and 40 mm to 160 mm along the tool.
fn random_hand_eye(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let axis = nalgebra::Unit::new_unchecked(random_unit(rng));
    let angle = rng.random_range(30f64.to_radians()..150f64.to_radians());
    let translation = Vector3::new(
        rng.random_range(-60.0..60.0),
        rng.random_range(-60.0..60.0),
        rng.random_range(40.0..160.0),
    );
    Isometry3::from_parts(
        Translation3::from(translation),
        UnitQuaternion::from_axis_angle(&axis, angle),
    )
}

/// Zero-mean Gaussian perturbation of a pose.
struct Noise {
    rotation: Option<Normal<f64>>,
    translation: Option<Normal<f64>>,
}

impl Noise {
    fn new(rotation_deg: f64, translation: f64) -> Noise {
        let normal = |sigma: f64| {
            (sigma > 0.0)
                .then(|| Normal::new(0.0, sigma).ok())
                .flatten()
        };
        Noise {
            rotation: normal(rotation_deg.to_radians()),
            translation: normal(translation),
        }
    }

    fn apply(&self, pose: &Isometry3<f64>, rng: &mut ChaCha8Rng) -> Isometry3<f64> {
        let mut sample = |d: &Option<Normal<f64>>| {
            d.map_or(Vector3::zeros(), |d| {
                Vector3::new(d.sample(rng), d.sample(rng), d.sample(rng))
            })
        };
        let rotation = UnitQuaternion::from_scaled_axis(sample(&self.rotation));
        let translation = sample(&self.translation);
        Isometry3::from_parts(
            Translation3::from(pose.translation.vector + translation),
            rotation * pose.rotation,
        )
    }
}
