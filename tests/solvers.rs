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
            let truth = &synthetic.x;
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
    let truth = synthetic.x;
    for method in Method::ALL {
        for solver in Solver::ALL {
            let config = Config {
                solver,
                codebook: 100,
                ..Config::default()
            };
            let result = pipeline::calibrate(
                &synthetic.frames,
                &config.selecting(method).checked().unwrap(),
                Some(&truth),
            )
            .unwrap();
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
    let gripper_from_target = synthetic.x;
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
        pipeline::calibrate(&frames, &config.checked().unwrap(), Some(&base_from_camera)).unwrap();
    let t = result.truth.unwrap();
    assert!(t.rotation_angle_deg.to_radians() < 1e-9, "{t:?}");
    assert!(t.translation_abs < 1e-7, "{t:?}");
}

/// Found by the property tests: pure rotations (no translation at all) made Daniilidis divide
/// 0 by 0 and left Andreff's joint system without scale; X turned by 176° made Tsai's
/// tan(φ/2) ill-conditioned (8.8e-9 rad).
#[test]
fn every_solver_recovers_x_from_pure_rotations_and_a_half_turned_x() {
    let q = |i: f64, j: f64, k: f64, w: f64| {
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k))
    };
    let x = Isometry3::from_parts(
        Translation3::identity(),
        q(
            0.8169962387727269,
            -0.325967902768656,
            -0.4745621650181424,
            0.03244724532398245,
        ),
    );
    let hand = [
        q(
            0.03271538278212758,
            -0.10892998710059021,
            -0.48966087794796626,
            0.8644629467171575,
        ),
        q(
            -0.5520022135797538,
            -0.051353325372145986,
            -0.5739294902125522,
            0.6027116494980285,
        ),
        q(
            0.4878119307814815,
            0.4541411087694922,
            0.6651718271804852,
            0.3366627598030916,
        ),
        q(
            0.3164864839351227,
            0.20329394591412187,
            0.5165503374217428,
            0.7692097411958153,
        ),
        q(
            -0.10330105770316368,
            0.0,
            -0.33267074465201,
            0.9373681598657407,
        ),
    ];
    let motions: Vec<MotionPair> = hand
        .iter()
        .map(|r| {
            let a = Isometry3::from_parts(Translation3::identity(), *r);
            MotionPair {
                frames: (0, 1),
                gripper_j_from_gripper_i: a,
                camera_j_from_camera_i: x.inverse() * a * x,
            }
        })
        .collect();
    for solver in Solver::ALL {
        let found = solve(solver, &motions).unwrap();
        let rotation = rotation_error(&found, &x);
        assert!(
            rotation < 1e-12,
            "{solver:?}: rotation error {rotation:e} rad"
        );
        assert!(found.translation.vector.norm() < 1e-9, "{solver:?}");
    }
}
