//! ROS 2 bags: the fixtures in tests/fixtures/bags were written by rosbags 0.11.9 (another
//! implementation's CDR and storage; scripts/make-bag-fixtures.py) from the noise-free
//! recording in tests/fixtures/bags/source, so every stream read from them must be that
//! recording in metres, and X its truth.

use std::path::{Path, PathBuf};

use handeye::bag::{Bag, Source, Storage};
use handeye::pose::{self, Role};
use nalgebra::Isometry3;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/bags")
        .join(name)
}

const STORAGES: [(&str, Storage); 2] = [
    ("robot_mcap", Storage::Mcap),
    ("robot_sqlite", Storage::Sqlite),
];

/// The source recording's poses in metres, with the bags' stamps.
fn source(role: Role) -> Vec<(f64, Isometry3<f64>)> {
    let file = match role {
        Role::Hand => "source/hand.tum",
        Role::Eye => "source/eye.tum",
    };
    let stream = pose::read_poses(&fixture(file), None).unwrap();
    stream
        .poses
        .iter()
        .map(|p| {
            let mut pose = p.pose;
            pose.translation.vector /= 1000.0;
            (1_700_000_000.0 + p.time.unwrap(), pose)
        })
        .collect()
}

fn tf(parent: &str, child: &str) -> Source {
    Source::Tf {
        parent: parent.into(),
        child: child.into(),
    }
}

fn topic(name: &str) -> Source {
    Source::Topic(name.into())
}

/// Asserts a stream is the source's, stamp for stamp, to `tolerance` in every matrix entry.
fn assert_stream(stream: &pose::PoseStream, expected: &[(f64, Isometry3<f64>)], tolerance: f64) {
    assert_eq!(stream.poses.len(), expected.len());
    for (got, (t, pose)) in stream.poses.iter().zip(expected) {
        let dt = (got.time.unwrap() - t).abs();
        assert!(dt < 1e-6, "stamp {} against {t}", got.time.unwrap());
        let gap = (got.pose.to_matrix() - pose.to_matrix()).abs().max();
        assert!(gap < tolerance, "pose off by {gap:e} at {t}");
    }
}

#[test]
fn both_storages_compose_the_hand_along_a_tf_chain_through_static_frames() {
    let hand = source(Role::Hand);
    let eye = source(Role::Eye);
    for (name, storage) in STORAGES {
        let bag = Bag::open(&fixture(name)).unwrap();
        assert_eq!(bag.storage, storage, "{name}");
        // base_link → link_3 → link_6 moving, link_6 → tool0 static.
        let read = bag
            .read(
                &tf("base_link", "tool0"),
                &tf("camera_optical_frame", "target"),
                &mut |_, _| {},
            )
            .unwrap();
        assert_stream(&read.hand, &hand, 1e-12);
        assert_stream(&read.eye, &eye, 1e-12);
        assert_eq!(read.frames.hand_parent, "base_link");
        assert_eq!(read.frames.hand_child, "tool0");
        assert_eq!(read.frames.eye_parent, "camera_optical_frame");
        // Asked the other way round, the tree gives the inverse.
        let back = bag
            .read(
                &tf("tool0", "base_link"),
                &tf("target", "camera_optical_frame"),
                &mut |_, _| {},
            )
            .unwrap();
        let inverted: Vec<_> = hand.iter().map(|(t, p)| (*t, p.inverse())).collect();
        assert_stream(&back.hand, &inverted, 1e-12);
        // Through the static world frame above the base, the world's offset multiplies in.
        let world = bag
            .read(&tf("world", "tool0"), &topic("/aruco/pose"), &mut |_, _| {})
            .unwrap();
        let world_from_base = world.hand.poses[0].pose * hand[0].1.inverse();
        for (got, (_, base_from_tool0)) in world.hand.poses.iter().zip(&hand) {
            let gap = (got.pose.to_matrix() - (world_from_base * base_from_tool0).to_matrix())
                .abs()
                .max();
            assert!(gap < 1e-12, "{name}: {gap:e}");
        }
        assert!((world_from_base.rotation.angle() - 0.3).abs() < 1e-12);
    }
}

#[test]
fn every_pose_message_type_gives_the_eye_stream_by_its_header_stamps() {
    let eye = source(Role::Eye);
    for (name, _) in STORAGES {
        let bag = Bag::open(&fixture(name)).unwrap();
        // The receive times lag the stamps by 35 ms: the stamps must be the ones read.
        for eye_topic in [
            "/aruco/pose",
            "/marker/transform",
            "/camera/odom",
            "/marker/pose_cov",
        ] {
            let read = bag
                .read(&tf("base_link", "tool0"), &topic(eye_topic), &mut |_, _| {})
                .unwrap();
            assert_stream(&read.eye, &eye, 1e-12);
            assert_eq!(
                read.frames.eye_parent, "camera_optical_frame",
                "{eye_topic}"
            );
            let child = if eye_topic.contains("pose") {
                ""
            } else {
                "target"
            };
            assert_eq!(read.frames.eye_child, child, "{eye_topic}");
        }
        // A topic of poses as the hand too (an optical tracker's).
        let read = bag
            .read(
                &topic("/marker/transform"),
                &topic("/aruco/pose"),
                &mut |_, _| {},
            )
            .unwrap();
        assert_stream(&read.hand, &eye, 1e-12);
    }
}

#[test]
fn info_counts_every_topic_and_frame_pair() {
    for (name, storage) in STORAGES {
        let bag = Bag::open(&fixture(name)).unwrap();
        let info = bag.info(&mut |_, _| {}).unwrap();
        assert_eq!(info.storage, storage);
        assert!(info.warnings.is_empty(), "{:?}", info.warnings);
        let topics: Vec<(&str, &str, u64)> = info
            .topics
            .iter()
            .map(|t| {
                (
                    t.topic.name.as_str(),
                    t.topic.type_name.as_str(),
                    t.messages,
                )
            })
            .collect();
        assert_eq!(
            topics,
            [
                ("/aruco/pose", "geometry_msgs/msg/PoseStamped", 60),
                ("/camera/image", "sensor_msgs/msg/Image", 60),
                ("/camera/odom", "nav_msgs/msg/Odometry", 60),
                (
                    "/marker/pose_cov",
                    "geometry_msgs/msg/PoseWithCovarianceStamped",
                    60
                ),
                (
                    "/marker/transform",
                    "geometry_msgs/msg/TransformStamped",
                    60
                ),
                ("/tf", "tf2_msgs/msg/TFMessage", 120),
                ("/tf_static", "tf2_msgs/msg/TFMessage", 1),
            ],
            "{name}"
        );
        assert_eq!(info.messages(), 421);
        // 60 frames 40 ms apart.
        let rate = info.topics[0].rate_hz().unwrap();
        assert!((rate - 25.0).abs() < 1e-4, "{rate}");
        let (first, last) = info.span_s().unwrap();
        assert!((last - first - 2.395).abs() < 1e-6, "{first} {last}");
        let pairs: Vec<(&str, &str, usize, bool)> = info
            .pairs
            .iter()
            .map(|p| (p.parent.as_str(), p.child.as_str(), p.count, p.is_static))
            .collect();
        assert_eq!(
            pairs,
            [
                ("world", "base_link", 1, true),
                ("base_link", "link_3", 60, false),
                ("link_3", "link_6", 60, false),
                ("camera_optical_frame", "target", 60, false),
                ("link_6", "tool0", 1, true),
            ]
        );
        let (hand, eye) = info.suggest();
        assert_eq!(hand, Some(tf("base_link", "tool0")));
        assert_eq!(eye, Some(topic("/aruco/pose")));
    }
}

#[test]
fn a_bag_killed_mid_write_reads_up_to_the_damage_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let whole = std::fs::read(fixture("robot_mcap/robot_mcap.mcap")).unwrap();
    let hand = source(Role::Hand);
    let mut counts = Vec::new();
    // Inside the second and the third of its four zstd chunks.
    for fraction in [0.3, 0.48] {
        let cut = dir.path().join(format!("cut{fraction}.mcap"));
        std::fs::write(&cut, &whole[..(whole.len() as f64 * fraction) as usize]).unwrap();
        let bag = Bag::open(&cut).unwrap();
        let read = bag
            .read(
                &tf("base_link", "tool0"),
                &topic("/aruco/pose"),
                &mut |_, _| {},
            )
            .unwrap();
        let warning = read
            .hand
            .warnings
            .iter()
            .find(|w| w.contains("reading stopped at byte"))
            .unwrap_or_else(|| panic!("no damage warning in {:?}", read.hand.warnings));
        assert!(warning.contains("killed mid-write"), "{warning}");
        let n = read.hand.poses.len();
        assert!(
            (3..60).contains(&n),
            "{n} hand poses from {fraction} of the file"
        );
        // What was read is the recording's beginning, exactly.
        assert_stream(&read.hand, &hand[..n], 1e-12);
        counts.push(n);
    }
    assert!(counts[0] < counts[1], "{counts:?}");
}

#[test]
fn streams_a_bag_cannot_give_are_named_with_what_it_has() {
    let bag = Bag::open(&fixture("robot_mcap")).unwrap();
    let error = |hand: Source, eye: Source| {
        bag.read(&hand, &eye, &mut |_, _| {})
            .unwrap_err()
            .to_string()
    };
    let e = error(tf("base_link", "tool9"), topic("/aruco/pose"));
    assert!(
        e.contains("no tf frame `tool9`") && e.contains("link_6"),
        "{e}"
    );
    let e = error(tf("base_link", "target"), topic("/aruco/pose"));
    assert!(e.contains("separate tf trees"), "{e}");
    let e = error(tf("world", "base_link"), topic("/aruco/pose"));
    assert!(e.contains("static"), "{e}");
    let e = error(tf("base_link", "tool0"), topic("/camera/image"));
    assert!(
        e.contains("sensor_msgs/msg/Image") && e.contains("/aruco/pose"),
        "{e}"
    );
    let e = error(tf("base_link", "tool0"), topic("/tf"));
    assert!(e.contains("--eye-tf"), "{e}");
    let e = error(tf("base_link", "tool0"), topic("/nope"));
    assert!(e.contains("no topic `/nope`"), "{e}");
    assert!(Source::tf("base_link").is_err());
    assert!(Source::tf(":tool0").is_err());
    assert_eq!(Source::tf("/base_link:tool0"), Ok(tf("base_link", "tool0")));
}

#[test]
fn what_is_no_bag_is_refused_and_a_bag_given_as_poses_is_pointed_to_bag() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("poses.mcap");
    std::fs::write(&text, "0 0 0 0 0 0 0 1\n").unwrap();
    let e = Bag::open(&text).unwrap_err().to_string();
    assert!(e.contains("neither MCAP nor SQLite"), "{e}");
    let empty = dir.path().join("empty_bag");
    std::fs::create_dir(&empty).unwrap();
    let e = Bag::open(&empty).unwrap_err().to_string();
    assert!(e.contains("no .mcap or .db3"), "{e}");
    // rosbag2's own file compression is not MCAP's chunk compression.
    let compressed = dir.path().join("compressed");
    std::fs::create_dir(&compressed).unwrap();
    std::fs::write(
        compressed.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  compression_mode: file\n  storage_identifier: mcap\n",
    )
    .unwrap();
    let e = Bag::open(&compressed).unwrap_err().to_string();
    assert!(e.contains("ros2 bag decompress"), "{e}");
    // rosbag2 itself writes the mode in capitals.
    std::fs::write(
        compressed.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  compression_mode: MESSAGE\n  storage_identifier: mcap\n",
    )
    .unwrap();
    let e = Bag::open(&compressed).unwrap_err().to_string();
    assert!(e.contains("compression_mode message"), "{e}");
    // A split bag copied in part: the file that is there is read, the missing one named.
    let split = dir.path().join("split");
    std::fs::create_dir(&split).unwrap();
    std::fs::copy(
        fixture("robot_mcap/robot_mcap.mcap"),
        split.join("split_0.mcap"),
    )
    .unwrap();
    std::fs::write(
        split.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  relative_file_paths:\n  - split_0.mcap\n  - \
         split_1.mcap\n  storage_identifier: mcap\n",
    )
    .unwrap();
    let info = Bag::open(&split).unwrap().info(&mut |_, _| {}).unwrap();
    assert_eq!(info.messages(), 421);
    assert!(
        info.warnings
            .iter()
            .any(|w| w.contains("split_1.mcap, which is not there"))
    );
    // A FIFO named like a bag is not opened (it would block until a writer came).
    #[cfg(unix)]
    {
        let fifo = dir.path().join("pipe.mcap");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            assert!(Bag::open(&fifo).is_err());
        }
    }
    for path in [
        fixture("robot_mcap"),
        fixture("robot_sqlite/robot_sqlite.db3"),
    ] {
        let e = handeye::input::InputText::read(&path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--bag"), "{e}");
    }
}

#[test]
fn a_sqlite_row_that_is_no_message_is_left_out_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let db3 = dir.path().join("robot.db3");
    std::fs::copy(fixture("robot_sqlite/robot_sqlite.db3"), &db3).unwrap();
    let db = rusqlite::Connection::open(&db3).unwrap();
    let changed = db
        .execute(
            "UPDATE messages SET data = 'not bytes' WHERE id = (SELECT MIN(id) FROM messages \
             WHERE topic_id = (SELECT id FROM topics WHERE name = '/aruco/pose'))",
            [],
        )
        .unwrap();
    assert_eq!(changed, 1);
    drop(db);
    let read = Bag::open(&db3)
        .unwrap()
        .read(
            &tf("base_link", "tool0"),
            &topic("/aruco/pose"),
            &mut |_, _| {},
        )
        .unwrap();
    assert_eq!(read.eye.poses.len(), 59);
    assert_stream(&read.eye, &source(Role::Eye)[1..], 1e-12);
    assert!(
        read.hand
            .warnings
            .iter()
            .any(|w| w.contains("1 rows of the wanted topics are not a message")),
        "{:?}",
        read.hand.warnings
    );
}
