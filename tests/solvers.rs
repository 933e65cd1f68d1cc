//! Every solver recovers a known X from noise-free motions, in both setups, and refuses
//! degenerate motion sets with a reason.

use handeye::motion::MotionPair;
use handeye::pose::{Conventions, Frames, Setup};
use handeye::select::Method;
use handeye::solve::{Solver, solve};
use handeye::synth::{SynthConfig, synthesize};
use handeye::{Config, Error, pipeline};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn noise_free(frames: usize, seed: u64) -> handeye::synth::Synthetic {
    synthesize(&SynthConfig {
        frames,
        seed,
        eye_rotation_noise_deg: 0.0,
        eye_translation_noise: 0.0,
        ..SynthConfig::default()
    })
}

fn rotation_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    a.rotation.angle_to(&b.rotation)
}

fn some_motions(frames: &Frames) -> Vec<MotionPair> {
    let n = frames.len();
    (0..n)
        .step_by(7)
        .flat_map(|i| (i + 5..n).step_by(11).map(move |j| (i, j)))
        .filter_map(|(i, j)| MotionPair::between(frames, i, j))
        .collect()
}

#[test]
fn every_solver_recovers_x_from_noise_free_motions() {
    for seed in 1..=5 {
        let synthetic = noise_free(60, seed);
        let motions = some_motions(&synthetic.frames);
        assert!(motions.len() > 20);
        for solver in Solver::ALL {
            let x = solve(solver, &motions).unwrap();
            let truth = &synthetic.gripper_from_camera;
            let rotation = rotation_error(&x, truth);
            let translation = (x.translation.vector - truth.translation.vector).norm();
            assert!(
                rotation < 1e-9,
                "{solver:?} seed {seed}: rotation error {rotation:e} rad"
            );
            // Translations are ~100 mm, so 1e-7 mm is a relative error of 1e-9.
            assert!(
                translation < 1e-7,
                "{solver:?} seed {seed}: translation error {translation:e}"
            );
        }
    }
}

#[test]
fn two_motions_with_non_parallel_axes_suffice() {
    let x = Isometry3::from_parts(
        Translation3::new(10.0, -20.0, 30.0),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1),
    );
    let motion = |axis: Vector3<f64>, angle: f64, t: Vector3<f64>| {
        let a = Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_scaled_axis(axis.normalize() * angle),
        );
        MotionPair {
            frames: (0, 1),
            gripper_j_from_gripper_i: a,
            camera_j_from_camera_i: x.inverse() * a * x,
        }
    };
    let motions = [
        motion(
            Vector3::new(1.0, 0.2, 0.0),
            0.7,
            Vector3::new(5.0, 1.0, -2.0),
        ),
        motion(
            Vector3::new(0.1, 1.0, 0.3),
            0.9,
            Vector3::new(-3.0, 4.0, 2.0),
        ),
    ];
    for solver in Solver::ALL {
        let estimate = solve(solver, &motions).unwrap();
        assert!(rotation_error(&estimate, &x) < 1e-9, "{solver:?}");
        assert!(
            (estimate.translation.vector - x.translation.vector).norm() < 1e-8,
            "{solver:?}"
        );
    }
}

#[test]
fn parallel_axes_are_refused_with_a_reason() {
    let x = Isometry3::from_parts(
        Translation3::new(1.0, 2.0, 3.0),
        UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    );
    let motions: Vec<MotionPair> = (1..10)
        .map(|k| {
            let a = Isometry3::from_parts(
                Translation3::new(k as f64, 0.0, 1.0),
                UnitQuaternion::from_scaled_axis(Vector3::z() * (0.2 * k as f64)),
            );
            MotionPair {
                frames: (0, k),
                gripper_j_from_gripper_i: a,
                camera_j_from_camera_i: x.inverse() * a * x,
            }
        })
        .collect();
    for solver in Solver::ALL {
        match solve(solver, &motions) {
            Err(Error::Degenerate(reason)) => assert!(reason.contains("parallel"), "{reason}"),
            other => panic!("{solver:?}: expected a degenerate-input error, got {other:?}"),
        }
    }
    match solve(Solver::Daniilidis, &motions[..1]) {
        Err(Error::Degenerate(reason)) => assert!(reason.contains("at least two"), "{reason}"),
        other => panic!("expected an error for one motion, got {other:?}"),
    }
}

#[test]
fn every_method_recovers_x_through_the_pipeline() {
    let synthetic = noise_free(108, 3);
    let truth = synthetic.gripper_from_camera;
    for method in Method::ALL {
        for solver in Solver::ALL {
            let config = Config {
                solver,
                codebook: 100,
                ..Config::default()
            };
            let result =
                pipeline::calibrate(&synthetic.frames, &config, method, Some(&truth)).unwrap();
            let t = result.truth.unwrap();
            assert!(
                t.rotation_angle_deg.to_radians() < 1e-9,
                "{method:?} {solver:?}: {t:?}"
            );
            assert!(t.translation_abs < 1e-7, "{method:?} {solver:?}: {t:?}");
            assert!(
                result.errors.rotation.quaternion < 1e-9,
                "{method:?} {solver:?}"
            );
        }
    }
}

#[test]
fn eye_to_hand_recovers_base_from_camera() {
    // A camera fixed in the world watching a pattern carried by the gripper.
    let synthetic = noise_free(80, 9);
    let base_from_camera = Isometry3::from_parts(
        Translation3::new(800.0, -150.0, 600.0),
        UnitQuaternion::from_euler_angles(2.5, 0.3, -0.8),
    );
    let gripper_from_target = synthetic.gripper_from_camera;
    // Reuse the synthetic gripper trajectory; the pattern rides on the gripper.
    let base_from_gripper: Vec<Isometry3<f64>> = synthetic.frames.base_from_gripper.clone();
    let camera_from_target: Vec<Isometry3<f64>> = base_from_gripper
        .iter()
        .map(|g| base_from_camera.inverse() * g * gripper_from_target)
        .collect();
    let conventions = Conventions {
        setup: Setup::EyeToHand,
        ..Conventions::default()
    };
    let frames = Frames::new(
        base_from_gripper
            .iter()
            .map(|p| conventions.hand_to_internal(*p))
            .collect(),
        camera_from_target
            .iter()
            .map(|p| conventions.eye_to_internal(*p))
            .collect(),
    );
    let config = Config {
        conventions,
        codebook: 80,
        ..Config::default()
    };
    let result =
        pipeline::calibrate(&frames, &config, Method::Vq, Some(&base_from_camera)).unwrap();
    let t = result.truth.unwrap();
    assert!(t.rotation_angle_deg.to_radians() < 1e-9, "{t:?}");
    assert!(t.translation_abs < 1e-7, "{t:?}");
}
