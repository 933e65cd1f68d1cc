//! Property tests: for random X and random well-conditioned motions every solver recovers X;
//! every format reads back what its writer wrote; vq never uses a motion twice nor more than
//! asked, and exhaustive search never more than asked.

use std::collections::HashSet;
use std::path::Path;

use handeye::motion::{MotionPair, Motions};
use handeye::pose::{
    Format, ReadOptions, Role, StampedPose, parse_poses_with, write_poses, write_samples,
};
use handeye::select::{LbgConfig, Metric, exhaustive, vq};
use handeye::solve::{Solver, solve};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    // Rejection of the near-zero draws keeps the direction uniform enough and well defined.
    prop::array::uniform3(-1.0..1.0f64)
        .prop_filter("not too short", |v| Vector3::from(*v).norm() > 0.1)
        .prop_map(|v| Vector3::from(v).normalize())
}

fn rotation() -> impl Strategy<Value = UnitQuaternion<f64>> {
    prop::array::uniform4(-1.0..1.0f64)
        .prop_filter("not too short", |q| {
            q.iter().map(|v| v * v).sum::<f64>() > 0.01
        })
        .prop_map(|[w, i, j, k]| UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k)))
}

fn isometry(translation: f64) -> impl Strategy<Value = Isometry3<f64>> {
    (prop::array::uniform3(-translation..translation), rotation())
        .prop_map(|(t, r)| Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), r))
}

/// A hand motion: rotation by 30°–150° about a random axis, translation up to 500 mm.
fn hand_motion() -> impl Strategy<Value = Isometry3<f64>> {
    (
        unit_vector(),
        0.52..2.62f64,
        prop::array::uniform3(-500.0..500.0f64),
    )
        .prop_map(|(axis, angle, t)| {
            Isometry3::from_parts(
                Translation3::new(t[0], t[1], t[2]),
                UnitQuaternion::from_scaled_axis(axis * angle),
            )
        })
}

/// The smallest angle between the rotation axes of any two motions, folded to [0°, 90°]: two
/// motions with axes this far apart or more determine X.
fn widest_axis_spread(motions: &[Isometry3<f64>]) -> f64 {
    let axes: Vec<Vector3<f64>> = motions
        .iter()
        .filter_map(|m| m.rotation.axis().map(|a| a.into_inner()))
        .collect();
    let mut widest = 0.0f64;
    for (k, a) in axes.iter().enumerate() {
        for b in axes.iter().skip(k + 1) {
            widest = widest.max(a.dot(b).abs().clamp(0.0, 1.0).acos().to_degrees());
        }
    }
    widest
}

proptest! {
    // A fixed seed: the bounds below hold with a margin over 20,000 random cases, and CI must
    // not depend on the draw.
    #![proptest_config(ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_4a11),
        ..ProptestConfig::default()
    })]

    #[test]
    fn every_solver_recovers_a_random_x_from_noise_free_motions(
        gripper_from_camera in isometry(300.0),
        hand in prop::collection::vec(hand_motion(), 3..8),
    ) {
        // Well conditioned: some two axes at least 45° apart.
        prop_assume!(widest_axis_spread(&hand) > 45.0);
        let motions: Vec<MotionPair> = hand
            .iter()
            .map(|a| MotionPair {
                frames: (0, 1),
                gripper_j_from_gripper_i: *a,
                camera_j_from_camera_i: gripper_from_camera.inverse() * a * gripper_from_camera,
            })
            .collect();
        // Relative to the largest translation in the problem.
        let scale = hand
            .iter()
            .map(|a| a.translation.vector.norm())
            .fold(gripper_from_camera.translation.vector.norm(), f64::max)
            .max(1.0);
        for solver in Solver::ALL {
            let x = solve(solver, &motions).map_err(|e| TestCaseError::fail(e.to_string()))?;
            if solver == Solver::Daniilidis {
                // ±q are one rotation; the printed quaternion is the one with w ≥ 0.
                prop_assert!(x.rotation.w >= 0.0);
            }
            let rotation = x.rotation.angle_to(&gripper_from_camera.rotation);
            let translation =
                (x.translation.vector - gripper_from_camera.translation.vector).norm();
            // Measured over 20,000 cases of this seed: Daniilidis, Park and Horaud within
            // 1.3e-13 rad, Tsai 1.8e-9 (tan(φ/2) of a pre-rotated X of up to 120°), Andreff
            // 2.5e-9 (its joint 12-unknown system mixes rotation and translation rows);
            // translations within 1.1e-9 of the largest translation here and 6.2e-9 in a run of
            // random seeds (the shared system (R_A - I) t_X = … with nearly parallel axes).
            // The fixed-data tests in solvers.rs hold 1e-9.
            let rotation_bound = match solver {
                Solver::Tsai | Solver::Andreff => 1e-8,
                _ => 1e-9,
            };
            prop_assert!(
                rotation < rotation_bound,
                "{solver:?}: rotation error {rotation:e} rad"
            );
            prop_assert!(
                translation < 2e-8 * scale,
                "{solver:?}: translation error {translation:e} mm of {scale:.0} mm"
            );
        }
    }
}

/// A translation component: mostly millimetre-sized, sometimes tiny or as huge as the readers
/// accept, and zero.
fn coordinate() -> impl Strategy<Value = f64> {
    let huge = handeye::pose::MAX_TRANSLATION;
    prop_oneof![
        6 => -2000.0..2000.0f64,
        1 => -1e-200..1e-200f64,
        1 => -huge..=huge,
        1 => Just(0.0),
    ]
}

fn stream() -> impl Strategy<Value = Vec<StampedPose>> {
    (
        prop::collection::vec(
            (
                prop::array::uniform3(coordinate()),
                rotation(),
                1e-6..2.0f64,
            ),
            3..20,
        ),
        0.0..2e9f64,
        any::<bool>(),
    )
        .prop_map(|(poses, start, with_times)| {
            let mut time = start;
            poses
                .into_iter()
                .enumerate()
                .map(|(k, (t, r, step))| {
                    time += step;
                    StampedPose {
                        time: with_times.then_some(time),
                        pose: Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), r),
                        line: k + 1,
                        key: None,
                    }
                })
                .collect()
        })
}

fn read_back(text: &str, format: Format, role: Role) -> Result<Vec<StampedPose>, TestCaseError> {
    let options = ReadOptions {
        format: Some(format),
        role: Some(role),
        ..ReadOptions::default()
    };
    parse_poses_with(text, Path::new("written"), &options)
        .map(|s| s.poses)
        .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))
}

fn assert_same(
    written: &[Isometry3<f64>],
    read: &[StampedPose],
    format: Format,
) -> Result<(), TestCaseError> {
    prop_assert_eq!(written.len(), read.len());
    for (w, r) in written.iter().zip(read) {
        let rotation = w.rotation.angle_to(&r.pose.rotation);
        prop_assert!(
            rotation < 1e-12,
            "{:?}: rotation off by {:e} rad",
            format,
            rotation
        );
        prop_assert_eq!(
            w.translation.vector,
            r.pose.translation.vector,
            "{:?}",
            format
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    #[test]
    fn single_stream_formats_read_back_what_they_wrote(
        poses in stream(),
        format in prop::sample::select(vec![
            Format::Tum, Format::Csv, Format::Table, Format::Matrix, Format::Visp,
        ]),
    ) {
        let text = write_poses(format, &poses).map_err(|e| TestCaseError::fail(e.to_string()))?;
        // Detection finds the format too, for all but the table's header-less cousins.
        for given in [Some(format), None] {
            let options = ReadOptions { format: given, role: Some(Role::Hand), ..ReadOptions::default() };
            let read = parse_poses_with(&text, Path::new("written"), &options)
                .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
            prop_assert_eq!(read.format, format);
            let written: Vec<Isometry3<f64>> = poses.iter().map(|p| p.pose).collect();
            assert_same(&written, &read.poses, format)?;
            // ViSP has no timestamps; the others keep them exactly.
            let expected: Vec<Option<f64>> = if format == Format::Visp {
                vec![None; poses.len()]
            } else {
                poses.iter().map(|p| p.time).collect()
            };
            let times: Vec<Option<f64>> = read.poses.iter().map(|p| p.time).collect();
            prop_assert_eq!(times, expected);
        }
    }

    #[test]
    fn two_stream_formats_read_back_both_streams(
        hand in prop::collection::vec(isometry(2000.0), 3..15),
        eye_seed in prop::collection::vec(isometry(2000.0), 15),
        format in prop::sample::select(vec![Format::Opencv, Format::Moveit, Format::EasyHandeye]),
    ) {
        let eye = &eye_seed[..hand.len()];
        let text = write_samples(format, &hand, eye).map_err(|e| TestCaseError::fail(e.to_string()))?;
        assert_same(&hand, &read_back(&text, format, Role::Hand)?, format)?;
        assert_same(eye, &read_back(&text, format, Role::Eye)?, format)?;
    }
}

/// Candidate motions with random axes and angles (only axes, angles and frames matter to
/// selection).
fn candidates() -> impl Strategy<Value = Motions> {
    prop::collection::vec((unit_vector(), 0.3..2.8f64), 1..300).prop_map(|drawn| {
        let n = drawn.len();
        Motions {
            frames: (0..n as u32).map(|k| (k, k + 1)).collect(),
            axes: drawn.iter().map(|(a, _)| *a).collect(),
            angles: drawn.iter().map(|(_, t)| *t).collect(),
            angle_gaps: vec![0.0; n],
            pitch_gaps: vec![0.0; n],
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    #[test]
    fn vq_uses_each_motion_at_most_once_and_never_more_than_asked(
        motions in candidates(),
        codebook in 1usize..400,
        axial in any::<bool>(),
        all_points in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let metric = if axial { Metric::Axial } else { Metric::Hemisphere };
        let config = LbgConfig {
            coarse_points_per_cell: if all_points { None } else { LbgConfig::default().coarse_points_per_cell },
            coarse_threshold: if all_points { None } else { LbgConfig::default().coarse_threshold },
            summary_bins_per_cell: if all_points { None } else { LbgConfig::default().summary_bins_per_cell },
            ..LbgConfig::default()
        };
        let selection = vq(&motions, codebook, metric, &config, seed);
        prop_assert!(selection.frames.len() <= codebook.min(motions.len()));
        prop_assert!(!selection.frames.is_empty());
        let distinct: HashSet<(u32, u32)> = selection.frames.iter().copied().collect();
        prop_assert_eq!(distinct.len(), selection.frames.len(), "a motion was used twice");
        let known: HashSet<(u32, u32)> = motions.frames.iter().copied().collect();
        prop_assert!(distinct.is_subset(&known), "a selected motion is not a candidate");
    }

    #[test]
    fn exhaustive_search_never_uses_more_than_asked(
        motions in candidates(),
        pairs in 1usize..200,
    ) {
        let available = motions.len() * (motions.len() - 1) / 2;
        let repeated = exhaustive(&motions, pairs, false);
        prop_assert_eq!(repeated.frames.len(), 2 * pairs.min(available));
        let deduplicated = exhaustive(&motions, pairs, true);
        prop_assert!(deduplicated.frames.len() <= 2 * pairs);
        let distinct: HashSet<(u32, u32)> = deduplicated.frames.iter().copied().collect();
        prop_assert_eq!(distinct.len(), deduplicated.frames.len(), "--dedup used a motion twice");
    }
}
