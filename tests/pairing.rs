//! Pairing of hand and eye streams: by index, by interpolation at eye timestamps, and the
//! errors when they cannot be paired.

use std::path::Path;

use handeye::Error;
use handeye::pose::{
    Conventions, EyeConvention, HandConvention, PairingMethod, PoseStream, pair_streams,
    parse_poses,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn stream(name: &str, rows: &[(Option<f64>, Isometry3<f64>)]) -> PoseStream {
    let text: String = rows
        .iter()
        .map(|(t, p)| {
            let q = p.rotation.quaternion();
            let v = p.translation.vector;
            let time = t.map(|t| format!("{t} ")).unwrap_or_default();
            format!(
                "{time}{} {} {} {} {} {} {}\n",
                v.x, v.y, v.z, q.i, q.j, q.k, q.w
            )
        })
        .collect();
    parse_poses(&text, Path::new(name), None).unwrap()
}

/// A hand moving along x at 1 unit/s while turning about z at 0.5 rad/s.
fn hand_at(t: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t, 0.0, 0.0),
        UnitQuaternion::from_scaled_axis(Vector3::z() * 0.5 * t),
    )
}

fn eye_at(k: usize) -> Isometry3<f64> {
    Isometry3::translation(0.0, k as f64, 1.0)
}

#[test]
fn equal_timestamps_pair_by_index() {
    let hand = stream(
        "h",
        &(0..5)
            .map(|k| (Some(k as f64 * 0.1), hand_at(k as f64)))
            .collect::<Vec<_>>(),
    );
    let eye = stream(
        "e",
        &(0..5)
            .map(|k| (Some(k as f64 * 0.1), eye_at(k)))
            .collect::<Vec<_>>(),
    );
    let pairing = pair_streams(&hand, &eye, &Conventions::default(), None).unwrap();
    assert_eq!(pairing.method, PairingMethod::ByIndex);
    assert_eq!((pairing.paired, pairing.dropped), (5, 0));
    assert_eq!(pairing.frames.base_from_gripper[3], hand.poses[3].pose);
}

#[test]
fn no_timestamps_and_equal_lengths_pair_by_index() {
    let hand = stream(
        "h",
        &(0..4)
            .map(|k| (None, hand_at(k as f64)))
            .collect::<Vec<_>>(),
    );
    let eye = stream("e", &(0..4).map(|k| (None, eye_at(k))).collect::<Vec<_>>());
    let pairing = pair_streams(&hand, &eye, &Conventions::default(), None).unwrap();
    assert_eq!(pairing.method, PairingMethod::ByIndex);
    assert_eq!(pairing.paired, 4);
    assert!(pairing.frames.times.is_none());
}

#[test]
fn different_timestamps_interpolate_the_hand_and_drop_eye_poses_outside() {
    // Hand at 10 Hz over [0, 2] s; eye at 0.25 s steps from -0.5 s to 2.5 s.
    let hand = stream(
        "h",
        &(0..=20)
            .map(|k| (Some(k as f64 / 10.0), hand_at(k as f64 / 10.0)))
            .collect::<Vec<_>>(),
    );
    let eye_times: Vec<f64> = (0..=12).map(|k| -0.5 + 0.25 * k as f64).collect();
    let eye = stream(
        "e",
        &eye_times
            .iter()
            .enumerate()
            .map(|(k, &t)| (Some(t), eye_at(k)))
            .collect::<Vec<_>>(),
    );
    let pairing = pair_streams(&hand, &eye, &Conventions::default(), None).unwrap();
    assert_eq!(pairing.method, PairingMethod::Interpolated);
    // -0.5 and -0.25 are before the hand stream, 2.25 and 2.5 after it.
    assert_eq!((pairing.paired, pairing.dropped), (9, 4));
    assert!(
        pairing.warnings.iter().any(|w| w.contains("4 of 13")),
        "{:?}",
        pairing.warnings
    );
    let times = pairing.frames.times.clone().unwrap();
    assert_eq!(times.first(), Some(&0.0));
    assert_eq!(times.last(), Some(&2.0));
    for (t, pose) in times.iter().zip(&pairing.frames.base_from_gripper) {
        let expected = hand_at(*t);
        assert!(
            (pose.translation.vector - expected.translation.vector).norm() < 1e-12,
            "t = {t}"
        );
        assert!(
            pose.rotation.angle_to(&expected.rotation) < 1e-12,
            "t = {t}"
        );
    }
    // The eye pose itself is kept unchanged.
    assert_eq!(pairing.frames.camera_from_target[0], eye.poses[2].pose);
}

#[test]
fn max_gap_drops_eye_poses_far_from_hand_samples() {
    // Hand samples at 0, 1, 2, 3 s; eye at 0.05 (near 0) and 0.5 (0.5 s from both) and so on.
    let hand = stream(
        "h",
        &(0..4)
            .map(|k| (Some(k as f64), hand_at(k as f64)))
            .collect::<Vec<_>>(),
    );
    let eye_times = [0.05, 0.5, 1.02, 1.5, 2.97, 2.5];
    let eye = stream(
        "e",
        &eye_times
            .iter()
            .enumerate()
            .map(|(k, &t)| (Some(t), eye_at(k)))
            .collect::<Vec<_>>(),
    );
    let pairing = pair_streams(&hand, &eye, &Conventions::default(), Some(0.1)).unwrap();
    assert_eq!((pairing.paired, pairing.dropped), (3, 3));
}

#[test]
fn different_lengths_without_timestamps_are_an_error() {
    let hand = stream(
        "hand.txt",
        &(0..5)
            .map(|k| (None, hand_at(k as f64)))
            .collect::<Vec<_>>(),
    );
    let eye = stream(
        "eye.txt",
        &(0..4).map(|k| (None, eye_at(k))).collect::<Vec<_>>(),
    );
    match pair_streams(&hand, &eye, &Conventions::default(), None) {
        Err(
            e @ Error::LengthMismatch {
                hand_count: 5,
                eye_count: 4,
                ..
            },
        ) => {
            let text = e.to_string();
            assert!(
                text.contains("hand.txt") && text.contains("eye.txt"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn time_ranges_that_do_not_overlap_are_an_error() {
    let hand = stream(
        "hand.txt",
        &(0..5)
            .map(|k| (Some(k as f64), hand_at(k as f64)))
            .collect::<Vec<_>>(),
    );
    // The error of eye poses stamped `k + shift` against this hand, with `max_gap`.
    let no_overlap = |shift: f64, max_gap: Option<f64>| {
        let eye = stream(
            "eye.txt",
            &(0..5)
                .map(|k| (Some(k as f64 + shift), eye_at(k)))
                .collect::<Vec<_>>(),
        );
        match pair_streams(&hand, &eye, &Conventions::default(), max_gap) {
            Err(e @ Error::NoOverlap { .. }) => e.to_string(),
            other => panic!("{other:?}"),
        }
    };
    let e = no_overlap(100.0, None);
    assert!(
        e.contains(": check that both files use the same clock"),
        "{e}"
    );
    // Poses the largest gap dropped: raising it is the first thing to try.
    let e = no_overlap(0.5, Some(0.0));
    assert!(
        e.contains("closer than --max-gap 0 s to a hand sample: raise --max-gap, or check"),
        "{e}"
    );
}

#[test]
fn conventions_invert_the_poses() {
    let hand = stream(
        "h",
        &(0..3)
            .map(|k| (None, hand_at(k as f64 + 1.0)))
            .collect::<Vec<_>>(),
    );
    let eye = stream("e", &(0..3).map(|k| (None, eye_at(k))).collect::<Vec<_>>());
    let conventions = Conventions {
        hand_poses: HandConvention::GripperFromBase,
        eye_poses: EyeConvention::TargetFromCamera,
        ..Conventions::default()
    };
    let pairing = pair_streams(&hand, &eye, &conventions, None).unwrap();
    let identity = pairing.frames.base_from_gripper[1] * hand.poses[1].pose;
    assert!(identity.translation.vector.norm() < 1e-12 && identity.rotation.angle() < 1e-12);
    let identity = pairing.frames.camera_from_target[2] * eye.poses[2].pose;
    assert!(identity.translation.vector.norm() < 1e-12);
}

/// Streams are on two clocks when the stamps of neither are all among the other's: a tracker
/// at 100 Hz and a camera at 30 Hz are, one clock with samples dropped is not, and streams
/// without stamps never are.
#[test]
fn two_clocks_are_told_from_one_clock_with_drops() {
    let at = |times: &[f64]| -> Vec<(Option<f64>, Isometry3<f64>)> {
        times
            .iter()
            .map(|&t| (Some(t), Isometry3::identity()))
            .collect()
    };
    let hundred: Vec<f64> = (0..300).map(|k| k as f64 * 0.01).collect();
    let thirty: Vec<f64> = (0..90).map(|k| 0.005 + k as f64 / 30.0).collect();
    let dropped: Vec<f64> = hundred
        .iter()
        .copied()
        .filter(|t| !(1.0..1.5).contains(t))
        .collect();
    let tracker = stream("hand", &at(&hundred));
    assert!(tracker.two_clocks(&stream("eye", &at(&thirty))));
    assert!(stream("eye", &at(&thirty)).two_clocks(&tracker));
    assert!(!tracker.two_clocks(&stream("eye", &at(&dropped))));
    assert!(!stream("eye", &at(&dropped)).two_clocks(&tracker));
    assert!(!tracker.two_clocks(&stream("eye", &at(&hundred))));
    // A millionth of a second is still one sample; a thousandth is not.
    let late: Vec<f64> = hundred.iter().map(|t| t + 1e-7).collect();
    assert!(!tracker.two_clocks(&stream("eye", &at(&late))));
    let later: Vec<f64> = hundred.iter().map(|t| t + 1e-3).collect();
    assert!(tracker.two_clocks(&stream("eye", &at(&later))));
    let unstamped: Vec<(Option<f64>, Isometry3<f64>)> =
        (0..300).map(|_| (None, Isometry3::identity())).collect();
    assert!(!tracker.two_clocks(&stream("eye", &unstamped)));
}
