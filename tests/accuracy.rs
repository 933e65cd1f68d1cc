//! On noisy hand-held sequences the paper's ordering holds for the X each selection gives
//! (before the final fit over every frame): vq far below temporal order, exhaustive search
//! close to vq; and errors stay within bounds set by the noise.

use handeye::Config;
use handeye::evaluate::{EvalConfig, motion_errors, rotation_errors, truth_errors};
use handeye::pipeline::{self, Calibration};
use handeye::select::Method;
use handeye::synth::{SynthConfig, synthesize};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn row(rows: &[(Method, handeye::Result<Calibration>)], method: Method) -> &Calibration {
    rows.iter()
        .find(|(m, _)| *m == method)
        .and_then(|(_, r)| r.as_ref().ok())
        .unwrap_or_else(|| panic!("{method:?} failed"))
}

#[test]
fn vq_beats_temporal_order_by_far_on_noisy_sequences() {
    for (frames, codebook, seed) in [(108, 500, 1), (190, 1100, 2), (270, 600, 3)] {
        let synthetic = synthesize(&SynthConfig {
            frames,
            seed,
            ..SynthConfig::default()
        });
        let config = Config {
            codebook,
            eval: EvalConfig {
                repetitions: 20,
                ..EvalConfig::default()
            },
            ..Config::default()
        };
        let truth = synthetic.x;
        let rows = pipeline::table(&synthetic.frames, &config.checked().unwrap(), Some(&truth));
        let (temporal, vq, exhaustive) = (
            row(&rows, Method::Temporal),
            row(&rows, Method::Vq),
            row(&rows, Method::Exhaustive),
        );
        let label = format!("{frames} frames");
        assert!(
            vq.selected.errors.translation_percent * 5.0
                < temporal.selected.errors.translation_percent,
            "{label}: {} vs {}",
            vq.selected.errors.translation_percent,
            temporal.selected.errors.translation_percent
        );
        assert!(
            vq.selected.errors.rotation.quaternion * 5.0
                < temporal.selected.errors.rotation.quaternion,
            "{label}"
        );
        let (vq_truth, temporal_truth) =
            (vq.selected.truth.unwrap(), temporal.selected.truth.unwrap());
        assert!(
            vq_truth.rotation_angle_deg * 5.0 < temporal_truth.rotation_angle_deg,
            "{label}"
        );
        // Noise of 0.1° and 0.5 mm on the eye poses: X within a quarter degree and 2 mm.
        assert!(vq_truth.rotation_angle_deg < 0.25, "{label}: {vq_truth:?}");
        assert!(vq_truth.translation_abs < 2.0, "{label}: {vq_truth:?}");
        assert!(
            vq.selected.errors.translation_percent < 2.0,
            "{label}: {:?}",
            vq.selected.errors
        );
        // The final fit over every frame from vq's X is no worse than vq's own.
        let last = vq.truth.unwrap();
        assert!(
            last.rotation_angle_deg < 0.25 && last.translation_abs < 2.0,
            "{label}: {last:?}"
        );
        // Exhaustive search lands close to vq.
        let ratio =
            exhaustive.selected.errors.rotation.quaternion / vq.selected.errors.rotation.quaternion;
        assert!(
            (0.5..2.0).contains(&ratio),
            "{label}: exhaustive / vq = {ratio}"
        );
        assert_eq!(vq.counts.used, vq.counts.distinct);
        assert_eq!(
            exhaustive.counts.used,
            2 * codebook
                .min(exhaustive.counts.preselected * (exhaustive.counts.preselected - 1) / 2)
        );
    }
}

#[test]
fn the_error_measures_are_zero_for_the_true_x_and_grow_with_its_error() {
    let synthetic = synthesize(&SynthConfig {
        frames: 60,
        eye_rotation_noise_deg: 0.0,
        eye_translation_noise: 0.0,
        ..SynthConfig::default()
    });
    let truth = synthetic.x;
    let config = EvalConfig::default();
    let exact = motion_errors(&synthetic.frames, &truth, &config);
    assert_eq!(exact.samples, 10_000);
    assert!(
        exact.translation_percent < 1e-9 && exact.rotation.quaternion < 1e-9,
        "{exact:?}"
    );
    let nudge = |degrees: f64| {
        truth
            * Isometry3::from_parts(
                Translation3::new(0.0, 0.0, 0.0),
                UnitQuaternion::from_scaled_axis(Vector3::x() * degrees.to_radians()),
            )
    };
    let small = motion_errors(&synthetic.frames, &nudge(0.5), &config);
    let large = motion_errors(&synthetic.frames, &nudge(2.0), &config);
    assert!(
        small.rotation.quaternion > 1e-4
            && large.rotation.quaternion > 3.0 * small.rotation.quaternion
    );
    let gt = truth_errors(&nudge(2.0), &truth);
    assert!((gt.rotation_angle_deg - 2.0).abs() < 1e-9, "{gt:?}");
    // A pure 2° rotation about x: Cardan x is 2°, y and z are 0, the quaternion difference is
    // 2 sin(0.5°).
    let r = rotation_errors(
        &UnitQuaternion::from_scaled_axis(Vector3::x() * 2f64.to_radians()),
        &UnitQuaternion::identity(),
    );
    assert!(
        (r.cardan_deg[0] - 2.0).abs() < 1e-9
            && r.cardan_deg[1].abs() < 1e-9
            && r.cardan_deg[2].abs() < 1e-9
    );
    assert!(
        (r.quaternion - 2.0 * 0.5f64.to_radians().sin()).abs() < 1e-12,
        "{r:?}"
    );
}

#[test]
fn the_evaluation_is_seeded() {
    let synthetic = synthesize(&SynthConfig::default());
    let x = synthetic.x;
    let a = motion_errors(&synthetic.frames, &x, &EvalConfig::default());
    let b = motion_errors(&synthetic.frames, &x, &EvalConfig::default());
    assert_eq!(a, b);
    let c = motion_errors(
        &synthetic.frames,
        &x,
        &EvalConfig {
            seed: 2,
            ..EvalConfig::default()
        },
    );
    assert_ne!(a, c);
}
