//! The coverage report: a single-axis recording is poor and names the axis, a planar one names
//! the missing direction, evenly spread axes are good.

use handeye::coverage::{Verdict, coverage};
use handeye::motion::{MotionPair, Motions, Side};
use handeye::synth::{SynthConfig, synthesize};
use handeye::{Config, pipeline};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};

/// Motions with the given axes (angle 50°), consistent with a fixed X.
fn motions_about(axes: &[Vector3<f64>]) -> (Motions, Vec<MotionPair>) {
    let x = Isometry3::from_parts(
        Translation3::new(10.0, 20.0, 30.0),
        UnitQuaternion::from_euler_angles(0.2, 0.4, 0.6),
    );
    let mut motions = Motions::default();
    let mut pairs = Vec::new();
    for (k, axis) in axes.iter().enumerate() {
        let b = Isometry3::from_parts(
            Translation3::new(k as f64, 1.0, 2.0),
            UnitQuaternion::from_scaled_axis(axis.normalize() * 50f64.to_radians()),
        );
        let pair = MotionPair {
            frames: (0, k as u32 + 1),
            gripper_j_from_gripper_i: x * b * x.inverse(),
            camera_j_from_camera_i: b,
        };
        motions.push(&pair, Side::Eye);
        pairs.push(pair);
    }
    (motions, pairs)
}

fn random_axes(n: usize, mut keep: impl FnMut(&Vector3<f64>) -> Vector3<f64>) -> Vec<Vector3<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    (0..n)
        .map(|_| {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            keep(&v).normalize()
        })
        .collect()
}

#[test]
fn evenly_spread_axes_are_good() {
    let (motions, pairs) = motions_about(&random_axes(600, |v| *v));
    let report = coverage(&motions, &motions, &pairs[..100], Side::Eye);
    assert_eq!(report.verdict, Verdict::Good, "{report:?}");
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert!(
        report
            .scatter_eigenvalues
            .iter()
            .all(|&l| (l - 1.0 / 3.0).abs() < 0.06),
        "{report:?}"
    );
    // 600 random axes leave caps of about 10° to 13° empty somewhere.
    assert!(report.largest_gap_deg < 20.0, "{}", report.largest_gap_deg);
    assert!((report.median_angle_deg - 50.0).abs() < 1e-6);
    assert_eq!(report.angle_histogram[3], 600);
    assert_eq!(report.angle_histogram.iter().sum::<usize>(), 600);
    assert_eq!(report.singular_values.len(), 8);
    assert!(report.conditioning > 1e-2, "{}", report.conditioning);
}

#[test]
fn axes_in_a_plane_name_the_missing_direction() {
    // Rotations about x and y only: nothing about z.
    let (motions, pairs) = motions_about(&random_axes(400, |v| Vector3::new(v.x, v.y, 0.0)));
    let report = coverage(&motions, &motions, &pairs, Side::Eye);
    assert_eq!(report.verdict, Verdict::Poor, "{report:?}");
    assert!(report.scatter_eigenvalues[2] < 1e-12);
    assert!(
        report.warnings[0].contains("hardly any rotation about the camera's z axis"),
        "{:?}",
        report.warnings
    );
    assert!(
        (report.largest_gap_deg - 90.0).abs() < 3.0,
        "{}",
        report.largest_gap_deg
    );
}

#[test]
fn a_single_axis_recording_is_poor_and_names_the_axis() {
    let synthetic = synthesize(&SynthConfig {
        single_axis: true,
        ..SynthConfig::default()
    });
    let config = Config {
        codebook: 100,
        ..Config::default()
    };
    let result = pipeline::calibrate(&synthetic.frames, &config.checked().unwrap(), None).unwrap();
    let report = &result.coverage;
    assert_eq!(report.verdict, Verdict::Poor, "{report:?}");
    assert!(report.scatter_eigenvalues[0] > 0.95, "{report:?}");
    assert!(
        report.warnings[0].contains("mostly about the camera's z axis"),
        "{:?}",
        report.warnings
    );
    // The hand's axes are the camera's seen through X: with --axes hand the frame is the gripper.
    let hand = Config {
        axes: Side::Hand,
        ..config
    };
    let result = pipeline::calibrate(&synthetic.frames, &hand.checked().unwrap(), None).unwrap();
    assert!(
        result.coverage.warnings[0].contains("gripper's"),
        "{:?}",
        result.coverage.warnings
    );
}

/// The histogram of all motions' angles is the data set's: a prepared data set keeps it, and
/// every recompute on it reports the same counts as the angles themselves give, all motions
/// counted once.
#[test]
fn the_angle_histogram_of_all_motions_is_kept_with_the_prepared_motions() {
    use handeye::coverage::angle_histogram;
    let synthetic = synthesize(&SynthConfig {
        frames: 60,
        seed: 3,
        ..SynthConfig::default()
    });
    let prepared = pipeline::Prepared::new(&synthetic.frames, Side::Eye).unwrap();
    let expected = angle_histogram(&prepared.motions.angles);
    assert_eq!(expected.iter().sum::<usize>(), 60 * 59 / 2);
    assert!(
        expected.iter().filter(|&&c| c > 0).count() > 3,
        "{expected:?}"
    );
    assert_eq!(prepared.angle_histogram(), expected);
    for theta_t in [5.0, 30.0] {
        let config = Config {
            theta_t_deg: theta_t,
            codebook: 40,
            ..Config::default()
        }
        .checked()
        .unwrap();
        let result =
            pipeline::calibrate_prepared(&synthetic.frames, &prepared, &config, None).unwrap();
        assert_eq!(result.coverage.angle_histogram, expected, "θt {theta_t}");
    }
    // By hand: 10°, 20° and 179° fall in the first, second and last bin.
    let by_hand = angle_histogram(&[10f64.to_radians(), 20f64.to_radians(), 179f64.to_radians()]);
    assert_eq!(by_hand, [1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]);
}

#[test]
fn the_median_angle_of_a_whole_set_reads_its_whole_column_of_angles() {
    // Angles with no frames or axes beside them: the median is still theirs (the upper one of
    // an even count), and small rotations are still said to be small.
    let motions = Motions {
        angles: vec![0.3, 0.1, 0.2, 0.05],
        ..Default::default()
    };
    let report = coverage(&motions, &motions, &[], Side::Eye);
    assert_eq!(report.median_angle_deg, 0.2f64.to_degrees());
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains("rotations are small")),
        "{:?}",
        report.warnings
    );
}
