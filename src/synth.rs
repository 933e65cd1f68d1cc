//! Synthetic recordings with a known X, like the paper's *Synth*: a camera sweeping smoothly
//! over a calibration pattern with small rotations between frames, the hand poses following
//! from X, and noise on the poses.
//!
//! Eye-in-hand, the camera sits on the gripper and the pattern lies in the world, some way from
//! the robot's base (or the tracker); eye-to-hand, the camera is fixed in the world and the
//! pattern rides on the gripper. Either way the camera moves relative to the pattern along the
//! same kind of path, so the eye poses look alike. Noise is white jitter, optionally with a
//! slowly wandering error on top (what a real pattern detector does as the view changes), and
//! optionally gross outliers. [`synthesize_streams`] makes a tracker and a camera recording at
//! their own rates on their own clocks, with gaps where the pattern was not seen.

use std::f64::consts::TAU;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::pose::{Format, Frames, PoseStream, Setup, StampedPose};
use crate::stats::random_unit;

/// Parameters of a synthetic sequence. Lengths are millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SynthConfig {
    /// Number of frames.
    pub frames: usize,
    /// Seed of the trajectory, of X and of the noise.
    pub seed: u64,
    /// Frame rate, for the timestamps.
    pub rate_hz: f64,
    /// Camera on the gripper (X = `gripper_from_camera`) or fixed in the world with the pattern
    /// on the gripper (X = `base_from_camera`).
    pub setup: Setup,
    /// Standard deviation of the eye rotation noise per axis, degrees.
    pub eye_rotation_noise_deg: f64,
    /// Standard deviation of the eye translation noise per axis, mm.
    pub eye_translation_noise: f64,
    /// Standard deviation of a slowly wandering eye rotation error per axis, degrees (0: none).
    pub eye_wander_rotation_deg: f64,
    /// Standard deviation of a slowly wandering eye translation error per axis, mm (0: none).
    pub eye_wander_translation: f64,
    /// Correlation time of the wandering error, seconds.
    pub wander_time_s: f64,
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
            setup: Setup::EyeInHand,
            eye_rotation_noise_deg: 0.1,
            eye_translation_noise: 0.5,
            eye_wander_rotation_deg: 0.0,
            eye_wander_translation: 0.0,
            wander_time_s: 0.5,
            hand_rotation_noise_deg: 0.0,
            hand_translation_noise: 0.0,
            single_axis: false,
            outlier_fraction: 0.0,
            outlier_rotation_deg: 5.0,
            outlier_translation: 30.0,
        }
    }
}

impl SynthConfig {
    /// The noise of a hand-held recording, as `handeye synth --real-like` makes it: a detector's
    /// 0.5° and 3 mm on the eye poses with an error that wanders as the view changes, a
    /// tracker's 0.05° and 0.2 mm on the hand poses, and 2 % of the eye poses wrong.
    pub fn hand_held() -> SynthConfig {
        SynthConfig {
            eye_rotation_noise_deg: 0.5,
            eye_translation_noise: 3.0,
            hand_rotation_noise_deg: 0.05,
            hand_translation_noise: 0.2,
            outlier_fraction: 0.02,
            eye_wander_rotation_deg: 0.2,
            eye_wander_translation: 1.0,
            wander_time_s: 0.2,
            ..SynthConfig::default()
        }
    }
}

/// A synthetic sequence and its truth.
#[derive(Debug, Clone)]
pub struct Synthetic {
    /// Noisy frames with timestamps, as files hold them: `base_from_gripper` and
    /// `camera_from_target` (for the pipeline's own conventions see [`Synthetic::pipeline_frames`]).
    pub frames: Frames,
    /// The true X: `gripper_from_camera` eye-in-hand, `base_from_camera` eye-to-hand.
    pub x: Isometry3<f64>,
    /// The other fixed transform: `base_from_target` eye-in-hand, `gripper_from_target`
    /// eye-to-hand.
    pub constant: Isometry3<f64>,
    /// Where the camera was.
    pub setup: Setup,
    /// Indices of the corrupted eye poses, ascending.
    pub corrupted: Vec<usize>,
}

impl Synthetic {
    /// The frames in the pipeline's conventions (eye-to-hand hand poses are inverted, see
    /// [`crate::pose::Conventions::hand_to_internal`]).
    pub fn pipeline_frames(&self) -> Frames {
        let conventions = crate::pose::Conventions {
            setup: self.setup,
            ..Default::default()
        };
        Frames {
            base_from_gripper: self
                .frames
                .base_from_gripper
                .iter()
                .map(|p| conventions.hand_to_internal(*p))
                .collect(),
            ..self.frames.clone()
        }
    }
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

    /// The camera's pose in the pattern's frame at u in [0, 1].
    fn target_from_camera(&self, u: f64) -> Isometry3<f64> {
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
/// random numbers, the transform mounted on the gripper (the camera eye-in-hand, the pattern
/// eye-to-hand), the trajectory, and the noise of each side.
fn setup(config: &SynthConfig) -> (ChaCha8Rng, Isometry3<f64>, Trajectory, Noise, Noise) {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mounted = random_hand_eye(&mut rng);
    let trajectory = Trajectory::new(&mut rng, config.single_axis);
    let eye_noise = Noise::new(config.eye_rotation_noise_deg, config.eye_translation_noise);
    let hand_noise = Noise::new(
        config.hand_rotation_noise_deg,
        config.hand_translation_noise,
    );
    (rng, mounted, trajectory, eye_noise, hand_noise)
}

/// Where the fixed part stands in the base's frame, from a stream of its own (so that the rest
/// of a sequence does not change with it): eye-in-hand the pattern 500 mm to 900 mm from the
/// robot's base (or the tracker) and up to 300 mm below or above it; eye-to-hand the camera
/// 700 mm to 1,300 mm from the base, looking back at the workspace.
fn world_placement(config: &SynthConfig) -> Isometry3<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x5eed_ba5e);
    let (near, far) = match config.setup {
        Setup::EyeInHand => (500.0, 900.0),
        Setup::EyeToHand => (700.0, 1300.0),
    };
    let distance = rng.random_range(near..far);
    let bearing = rng.random_range(0.0..TAU);
    let height = rng.random_range(-300.0..300.0);
    let heading = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(0.0..TAU));
    Isometry3::from_parts(
        Translation3::new(distance * bearing.cos(), distance * bearing.sin(), height),
        heading,
    )
}

/// The true X, the other fixed transform, and a function from the camera's pose in the
/// pattern's frame to the gripper's pose in the base's frame.
struct Rig {
    x: Isometry3<f64>,
    constant: Isometry3<f64>,
}

impl Rig {
    fn new(config: &SynthConfig, mounted: Isometry3<f64>) -> Rig {
        let world = world_placement(config);
        match config.setup {
            // X = gripper_from_camera, constant = base_from_target.
            Setup::EyeInHand => Rig {
                x: mounted,
                constant: world,
            },
            // X = base_from_camera, constant = gripper_from_target.
            Setup::EyeToHand => Rig {
                x: world,
                constant: mounted,
            },
        }
    }

    fn base_from_gripper(
        &self,
        setup: Setup,
        target_from_camera: &Isometry3<f64>,
    ) -> Isometry3<f64> {
        match setup {
            // base_from_target * target_from_camera * camera_from_gripper
            Setup::EyeInHand => self.constant * target_from_camera * self.x.inverse(),
            // base_from_camera * camera_from_target * target_from_gripper
            Setup::EyeToHand => self.x * target_from_camera.inverse() * self.constant.inverse(),
        }
    }
}

/// Makes a sequence. The camera looks at the pattern's centre from 300 mm to 500 mm, sweeping
/// in azimuth and elevation, rolling and wobbling.
pub fn synthesize(config: &SynthConfig) -> Synthetic {
    let (mut rng, mounted, trajectory, eye_noise, hand_noise) = setup(config);
    let rig = Rig::new(config, mounted);
    let n = config.frames.max(2);
    let mut frames = Frames::default();
    let mut times = Vec::with_capacity(n);
    let mut wander = Wander::new(config, 1.0 / config.rate_hz);
    for k in 0..n {
        let u = k as f64 / (n - 1) as f64;
        let target_from_camera = trajectory.target_from_camera(u);
        frames.base_from_gripper.push(hand_noise.apply(
            &rig.base_from_gripper(config.setup, &target_from_camera),
            &mut rng,
        ));
        let camera_from_target = eye_noise.apply(&target_from_camera.inverse(), &mut rng);
        frames
            .camera_from_target
            .push(wander.apply(&camera_from_target));
        times.push(k as f64 / config.rate_hz);
    }
    frames.times = Some(times);
    let corrupted = corrupt(&mut frames.camera_from_target, config);
    Synthetic {
        frames,
        x: rig.x,
        constant: rig.constant,
        setup: config.setup,
        corrupted,
    }
}

/// How two unsynchronised streams are recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamConfig {
    /// Length of the recording, seconds.
    pub duration_s: f64,
    /// The tracker's (or robot's) rate, Hz.
    pub hand_rate_hz: f64,
    /// The camera's rate, Hz.
    pub eye_rate_hz: f64,
    /// The eye clock runs this far behind the hand clock: adding it to the eye timestamps puts
    /// them on the hand clock.
    pub offset_s: f64,
    /// Intervals of 0.3 s to 1.5 s in which the pattern was not seen (no eye poses).
    pub gaps: usize,
}

impl Default for StreamConfig {
    fn default() -> Self {
        StreamConfig {
            duration_s: 20.0,
            hand_rate_hz: 100.0,
            eye_rate_hz: 30.0,
            offset_s: 0.0,
            gaps: 0,
        }
    }
}

impl StreamConfig {
    /// `duration_s` of hand-held recording as `handeye synth --real-like` makes it by default:
    /// a tracker at 100 Hz and a camera at 30 Hz whose clock is 0.12 s behind, with four gaps.
    pub fn hand_held(duration_s: f64) -> StreamConfig {
        StreamConfig {
            duration_s,
            offset_s: 0.12,
            gaps: 4,
            ..StreamConfig::default()
        }
    }
}

/// The duration of one sweep of the trajectory in [`synthesize_streams`], seconds.
const SWEEP_S: f64 = 20.0;

/// Two unsynchronised streams of one continuous motion, as a tracker and a camera record it.
#[derive(Debug, Clone)]
pub struct Streams {
    /// `base_from_gripper` at the hand rate, on the hand clock from 0.
    pub hand: PoseStream,
    /// `camera_from_target` at the eye rate, stamped by the eye clock.
    pub eye: PoseStream,
    /// The true X (`gripper_from_camera` or `base_from_camera`).
    pub x: Isometry3<f64>,
    /// The other fixed transform (`base_from_target` or `gripper_from_target`).
    pub constant: Isometry3<f64>,
}

/// The frames of `duration_s` of hand-held recording ([`SynthConfig::hand_held`] and
/// [`StreamConfig::hand_held`], the streams `handeye synth --real-like` writes, made without
/// the files), paired by time at their known clock offset: what the benchmarks and the tests of
/// a real-like minute calibrate.
pub fn hand_held_frames(duration_s: f64) -> crate::Result<Frames> {
    let stream = StreamConfig::hand_held(duration_s);
    let streams = synthesize_streams(&SynthConfig::hand_held(), &stream);
    let known = crate::Config {
        time_offset: crate::config::TimeOffset::Seconds(stream.offset_s),
        ..crate::Config::default()
    };
    let recording =
        crate::recording::prepare(streams.hand, streams.eye, &known, &Default::default())?;
    Ok(recording.pairing.frames)
}

/// Hand poses at `streams.hand_rate_hz` and eye poses at `streams.eye_rate_hz` over
/// `streams.duration_s` of one motion (the trajectory of [`synthesize`] at one sequence per
/// 20 s; `config.frames` and `config.rate_hz` are unused), the eye clock running `streams.offset_s` behind the hand
/// clock, with `streams.gaps` intervals without eye poses. Outliers corrupt that fraction of
/// the eye poses.
pub fn synthesize_streams(config: &SynthConfig, streams: &StreamConfig) -> Streams {
    let (mut rng, mounted, trajectory, eye_noise, hand_noise) = setup(config);
    let rig = Rig::new(config, mounted);
    let duration_s = streams.duration_s;
    let samples = |rate: f64| (duration_s * rate).floor() as usize + 1;
    // The sweep's pace does not depend on the recording's length: one sequence of
    // [`synthesize`] every 20 s, the waves going on beyond it.
    let target_from_camera = |t: f64| trajectory.target_from_camera(t / SWEEP_S);
    let mut hand = Vec::new();
    for k in 0..samples(streams.hand_rate_hz) {
        let t = k as f64 / streams.hand_rate_hz;
        let target_from_camera = target_from_camera(t);
        hand.push(StampedPose {
            time: Some(t),
            pose: hand_noise.apply(
                &rig.base_from_gripper(config.setup, &target_from_camera),
                &mut rng,
            ),
            line: k + 1,
            key: None,
        });
    }
    let gaps = gaps(config.seed, streams);
    let mut eye = Vec::new();
    let mut wander = Wander::new(config, 1.0 / streams.eye_rate_hz);
    let offset = streams.offset_s;
    // The camera starts a little later than the tracker, as it would.
    let first = 0.1 + offset.abs();
    for k in 0..samples(streams.eye_rate_hz) {
        let t = first + k as f64 / streams.eye_rate_hz;
        if t > duration_s - offset.abs() - 0.1 {
            break;
        }
        // The detector's error wanders on while the pattern is out of view.
        let camera_from_target =
            wander.apply(&eye_noise.apply(&target_from_camera(t).inverse(), &mut rng));
        if gaps.iter().any(|(from, to)| (*from..*to).contains(&t)) {
            continue;
        }
        eye.push(StampedPose {
            time: Some(t - offset),
            pose: camera_from_target,
            line: eye.len() + 1,
            key: None,
        });
    }
    let mut eye_poses: Vec<Isometry3<f64>> = eye.iter().map(|p| p.pose).collect();
    corrupt(&mut eye_poses, config);
    for (stamped, pose) in eye.iter_mut().zip(eye_poses) {
        stamped.pose = pose;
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
        x: rig.x,
        constant: rig.constant,
    }
}

/// Intervals (on the hand clock) without eye poses, from a stream of their own.
fn gaps(seed: u64, streams: &StreamConfig) -> Vec<(f64, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0cc1_0de5);
    (0..streams.gaps)
        .map(|_| {
            let length = rng.random_range(0.3..1.5);
            let start =
                rng.random_range(0.0..(streams.duration_s - length).max(0.0) + f64::EPSILON);
            (start, start + length)
        })
        .collect()
}

/// A slowly wandering pose error: a first-order autoregressive process per component with the
/// configured standard deviation and correlation time, applied after the white jitter.
struct Wander {
    rotation: Vector3<f64>,
    translation: Vector3<f64>,
    sigma_rotation: f64,
    sigma_translation: f64,
    /// Correlation from one sample to the next.
    rho: f64,
    rng: ChaCha8Rng,
}

impl Wander {
    fn new(config: &SynthConfig, step_s: f64) -> Wander {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x00a1_3e11);
        let sigma_rotation = config.eye_wander_rotation_deg.max(0.0).to_radians();
        let sigma_translation = config.eye_wander_translation.max(0.0);
        let rho = if config.wander_time_s > 0.0 && step_s.is_finite() {
            (-step_s / config.wander_time_s).exp()
        } else {
            0.0
        };
        // Started in its stationary distribution, so the first frames are no better than the rest.
        let rotation = gaussian(&mut rng) * sigma_rotation;
        let translation = gaussian(&mut rng) * sigma_translation;
        Wander {
            rotation,
            translation,
            sigma_rotation,
            sigma_translation,
            rho,
            rng,
        }
    }

    fn apply(&mut self, pose: &Isometry3<f64>) -> Isometry3<f64> {
        if self.sigma_rotation == 0.0 && self.sigma_translation == 0.0 {
            return *pose;
        }
        let innovation = (1.0 - self.rho * self.rho).sqrt();
        self.rotation =
            self.rho * self.rotation + innovation * self.sigma_rotation * gaussian(&mut self.rng);
        self.translation = self.rho * self.translation
            + innovation * self.sigma_translation * gaussian(&mut self.rng);
        Isometry3::from_parts(
            Translation3::from(pose.translation.vector + self.translation),
            UnitQuaternion::from_scaled_axis(self.rotation) * pose.rotation,
        )
    }
}

/// Three independent standard normal numbers.
fn gaussian(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let normal = rand_distr::StandardNormal;
    Vector3::new(normal.sample(rng), normal.sample(rng), normal.sample(rng))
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
