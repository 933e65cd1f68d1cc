//! Every pose format reads: hand-written fixtures of each (tests/fixtures/formats) give the
//! same three hand poses (and, for files holding both streams, the same three eye poses), and
//! a calibration from a MoveIt samples file recovers X.

use std::path::{Path, PathBuf};

use handeye::pose::{
    self, AngleUnit, Format, PoseStream, QuatOrder, ReadOptions, Role, read_poses_with,
};
use handeye::{Config, Error};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/formats")
        .join(name)
}

fn pose(t: [f64; 3], axis: Vector3<f64>, degrees: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_scaled_axis(axis * degrees.to_radians()),
    )
}

fn hand_poses() -> [Isometry3<f64>; 3] {
    [
        pose([0.1, 0.2, 0.3], Vector3::z(), 0.0),
        pose([0.4, 0.5, 0.6], Vector3::z(), 90.0),
        pose([-0.1, 0.0, 0.25], Vector3::x(), 90.0),
    ]
}

fn eye_poses() -> [Isometry3<f64>; 3] {
    [
        pose([0.0, 0.0, 0.5], Vector3::z(), 0.0),
        pose([0.05, 0.0, 0.5], Vector3::y(), 90.0),
        pose([0.0, 0.05, 0.45], Vector3::z(), 180.0),
    ]
}

fn read(name: &str, role: Role) -> PoseStream {
    let options = ReadOptions {
        role: Some(role),
        ..ReadOptions::default()
    };
    read_poses_with(&fixture(name), &options).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn assert_poses(stream: &PoseStream, expected: &[Isometry3<f64>], format: Format) {
    assert_eq!(stream.format, format, "{}", stream.path.display());
    assert_eq!(stream.poses.len(), expected.len());
    for (k, (got, want)) in stream.poses.iter().zip(expected).enumerate() {
        let dt = (got.pose.translation.vector - want.translation.vector).norm();
        let dr = got.pose.rotation.angle_to(&want.rotation);
        assert!(
            dt < 1e-9 && dr < 1e-9,
            "{} pose {k}: {:?} vs {want:?}",
            stream.path.display(),
            got.pose
        );
    }
}

#[test]
fn csv_with_a_header_reads_quaternions_in_any_column_order_and_ignores_other_columns() {
    let stream = read("table_quaternion.csv", Role::Hand);
    assert_poses(&stream, &hand_poses(), Format::Table);
    assert_eq!(stream.poses[1].time, Some(0.04));
    assert_eq!(stream.warnings.len(), 1);
    assert!(stream.warnings[0].contains("columns ignored: frame"));
}

#[test]
fn a_header_with_a_rotation_vector_reads() {
    let stream = read("table_rotvec.txt", Role::Hand);
    assert_poses(&stream, &hand_poses(), Format::Table);
}

#[test]
fn euler_angles_read_in_the_stated_order_and_unit() {
    let stream = read("table_euler.csv", Role::Hand);
    assert_poses(&stream, &hand_poses(), Format::Table);
    // The order matters once two angles are non-zero: zyx is Rz(yaw) Ry(pitch) Rx(roll).
    let text = "x,y,z,roll,pitch,yaw\n0,0,0,0.3,0.2,0.1\n0,0,0,0,0,0\n0,0,0,0,0,0\n";
    let parse = |order: &[u8; 3], unit| {
        let options = ReadOptions {
            euler_order: *order,
            angle_unit: unit,
            ..ReadOptions::default()
        };
        pose::parse_poses_with(text, Path::new("e.csv"), &options)
            .unwrap()
            .poses[0]
            .pose
            .rotation
    };
    let rotation = |axis: Vector3<f64>, angle: f64| UnitQuaternion::from_scaled_axis(axis * angle);
    let zyx =
        rotation(Vector3::z(), 0.1) * rotation(Vector3::y(), 0.2) * rotation(Vector3::x(), 0.3);
    let xyz =
        rotation(Vector3::x(), 0.3) * rotation(Vector3::y(), 0.2) * rotation(Vector3::z(), 0.1);
    assert!(parse(b"zyx", AngleUnit::Radians).angle_to(&zyx) < 1e-12);
    assert!(parse(b"xyz", AngleUnit::Radians).angle_to(&xyz) < 1e-12);
    let degrees = parse(b"zyx", AngleUnit::Degrees);
    let small = rotation(Vector3::z(), 0.1f64.to_radians())
        * rotation(Vector3::y(), 0.2f64.to_radians())
        * rotation(Vector3::x(), 0.3f64.to_radians());
    assert!(degrees.angle_to(&small) < 1e-12);
}

#[test]
fn a_header_without_rotation_columns_names_what_it_found() {
    let error =
        pose::parse_poses("time,x,y,z,a,b\n0,1,2,3,4,5\n", Path::new("h.csv"), None).unwrap_err();
    let Error::Parse { line, message, .. } = &error else {
        panic!("{error}")
    };
    assert_eq!(*line, 1);
    // The pose columns by name, the others counted (a session may name any file).
    assert!(
        message.contains("time, x, y, z and 2 other columns") && message.contains("qx qy qz qw"),
        "{message}"
    );
}

#[test]
fn four_by_four_matrices_with_timestamps_read() {
    let stream = read("matrix4.txt", Role::Hand);
    assert_poses(&stream, &hand_poses(), Format::Matrix);
    assert_eq!(stream.poses[2].time, Some(0.08));
}

#[test]
fn kitti_rows_read() {
    let stream = read("kitti.txt", Role::Hand);
    assert_poses(&stream, &hand_poses(), Format::Matrix);
    assert_eq!(stream.poses[0].time, None);
}

#[test]
fn a_matrix_that_is_not_a_rotation_is_refused_with_its_line() {
    let text = "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 2 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n";
    let error = pose::parse_poses(text, Path::new("m.txt"), None).unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with("m.txt:2: the upper-left 3×3 block is not a rotation"),
        "{error}"
    );
    let column_major = "1 0 0 0 0 1 0 0 0 0 1 0 5 6 7 1\n";
    let error = pose::parse_poses(&column_major.repeat(3), Path::new("c.txt"), None).unwrap_err();
    assert!(error.to_string().contains("column-major"), "{error}");
}

#[test]
fn opencv_file_storage_gives_t1_as_hand_and_t2_as_eye() {
    assert_poses(
        &read("camodocal.yml", Role::Hand),
        &hand_poses(),
        Format::Opencv,
    );
    assert_poses(
        &read("camodocal.yml", Role::Eye),
        &eye_poses(),
        Format::Opencv,
    );
}

#[test]
fn moveit_samples_give_effector_and_object_poses() {
    assert_poses(
        &read("moveit_samples.yaml", Role::Hand),
        &hand_poses(),
        Format::Moveit,
    );
    assert_poses(
        &read("moveit_samples.yaml", Role::Eye),
        &eye_poses(),
        Format::Moveit,
    );
}

#[test]
fn easy_handeye2_samples_give_robot_and_tracking_poses() {
    let file = "easy_handeye2_samples.yaml";
    assert_poses(&read(file, Role::Hand), &hand_poses(), Format::EasyHandeye);
    assert_poses(&read(file, Role::Eye), &eye_poses(), Format::EasyHandeye);
}

#[test]
fn visp_pose_vectors_read_from_documents_and_from_a_directory_in_number_order() {
    assert_poses(
        &read("visp_documents.yaml", Role::Hand),
        &hand_poses(),
        Format::Visp,
    );
    // pose_fPe_1, pose_fPe_2, pose_fPe_10: by number, not by name.
    assert_poses(&read("visp", Role::Hand), &hand_poses(), Format::Visp);
}

#[test]
fn a_file_with_both_streams_needs_to_know_which_one() {
    let error = pose::read_poses(&fixture("moveit_samples.yaml"), None).unwrap_err();
    assert!(
        error.to_string().contains("holds both hand and eye poses"),
        "{error}"
    );
}

#[test]
fn quaternion_order_and_scale_apply_to_line_formats() {
    let wxyz = "0 1 2 3 0.70710678118 0 0 0.70710678118\n1 1 2 3 1 0 0 0\n2 1 2 3 1 0 0 0\n";
    let options = ReadOptions {
        quat_order: QuatOrder::Wxyz,
        scale: 1000.0,
        ..ReadOptions::default()
    };
    let stream = pose::parse_poses_with(wxyz, Path::new("w.tum"), &options).unwrap();
    let first = stream.poses[0].pose;
    assert_eq!(
        first.translation.vector,
        Vector3::new(1000.0, 2000.0, 3000.0)
    );
    let want = UnitQuaternion::from_scaled_axis(Vector3::z() * 90f64.to_radians());
    assert!(first.rotation.angle_to(&want) < 1e-9);
    // Read as xyzw, the same numbers are a different rotation.
    let plain = pose::parse_poses(wxyz, Path::new("w.tum"), None).unwrap();
    assert!(plain.poses[0].pose.rotation.angle_to(&want) > 0.1);
}

#[test]
fn broken_yaml_names_the_line() {
    let text = "- effector_wrt_world: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n  object_wrt_sensor: [1, 0\n";
    let options = ReadOptions {
        role: Some(Role::Hand),
        ..ReadOptions::default()
    };
    let error = pose::parse_poses_with(text, Path::new("s.yaml"), &options).unwrap_err();
    let Error::Parse { line, message, .. } = &error else {
        panic!("{error}")
    };
    assert!(*line >= 2, "{error}");
    assert!(message.contains("not valid YAML"), "{message}");
    let nested = format!("data: {}1{}\n", "[".repeat(200), "]".repeat(200));
    let error = pose::parse_poses(&nested, Path::new("n.yaml"), Some(Format::Visp)).unwrap_err();
    assert!(error.to_string().contains("nest deeper"), "{error}");
}

#[test]
fn a_moveit_samples_file_calibrates_end_to_end() {
    let synthetic = handeye::synth::synthesize(&handeye::synth::SynthConfig {
        frames: 30,
        eye_rotation_noise_deg: 0.0,
        eye_translation_noise: 0.0,
        ..Default::default()
    });
    let rows = |p: &Isometry3<f64>| -> String {
        let m = p.to_homogeneous();
        let numbers: Vec<String> = (0..16)
            .map(|k| format!("{:.17e}", m[(k / 4, k % 4)]))
            .collect();
        format!("[{}]", numbers.join(", "))
    };
    let mut text = String::new();
    for (hand, eye) in synthetic
        .frames
        .base_from_gripper
        .iter()
        .zip(&synthetic.frames.camera_from_target)
    {
        text.push_str(&format!(
            "- effector_wrt_world: {}\n  object_wrt_sensor: {}\n",
            rows(hand),
            rows(eye)
        ));
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("samples.yaml");
    std::fs::write(&path, text).unwrap();
    let stream = |role| {
        read_poses_with(
            &path,
            &ReadOptions {
                role: Some(role),
                ..ReadOptions::default()
            },
        )
        .unwrap()
    };
    let config = Config {
        codebook: 100,
        ..Config::default()
    };
    let pairing = pose::pair_streams(
        &stream(Role::Hand),
        &stream(Role::Eye),
        &config.conventions,
        None,
    )
    .unwrap();
    let result = handeye::pipeline::calibrate(
        &pairing.frames,
        &config.checked().unwrap(),
        Some(&synthetic.x),
    )
    .unwrap();
    let error = result.truth.unwrap();
    assert!(
        error.rotation_angle_deg.to_radians() < 1e-9 && error.translation_abs < 1e-7,
        "{error:?}"
    );
}

#[test]
fn a_directory_of_current_visp_names_reads_rpe_as_hand_and_cpo_as_eye() {
    assert_poses(
        &read("visp_current", Role::Hand),
        &hand_poses(),
        Format::Visp,
    );
    assert_poses(&read("visp_current", Role::Eye), &eye_poses(), Format::Visp);
}

#[test]
fn a_visp_directory_with_hand_and_eye_files_gives_each_role_its_own() {
    assert_poses(&read("visp_mixed", Role::Hand), &hand_poses(), Format::Visp);
    assert_poses(&read("visp_mixed", Role::Eye), &eye_poses(), Format::Visp);
    // One file of a sequence opens the whole sequence, whatever the role.
    assert_poses(
        &read("visp_mixed/pose_cPo_2.yaml", Role::Hand),
        &eye_poses(),
        Format::Visp,
    );
}

#[test]
fn a_utf8_byte_order_mark_is_ignored_by_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "table_quaternion.csv",
        "table_euler.csv",
        "table_rotvec.txt",
        "matrix4.txt",
        "kitti.txt",
        "camodocal.yml",
        "moveit_samples.yaml",
        "easy_handeye2_samples.yaml",
        "visp_documents.yaml",
    ] {
        let text = std::fs::read(fixture(name)).unwrap();
        let marked = dir.path().join(name);
        std::fs::write(&marked, [&[0xEF, 0xBB, 0xBF][..], &text].concat()).unwrap();
        let options = ReadOptions {
            role: Some(Role::Hand),
            ..Default::default()
        };
        let plain = read_poses_with(&fixture(name), &options).unwrap();
        let read = read_poses_with(&marked, &options)
            .unwrap_or_else(|e| panic!("{name} with a byte-order mark: {e}"));
        assert_eq!(read.format, plain.format, "{name}");
        assert_eq!(read.poses.len(), plain.poses.len(), "{name}");
        for (a, b) in read.poses.iter().zip(&plain.poses) {
            assert_eq!(a.pose, b.pose, "{name}");
            assert_eq!(a.time, b.time, "{name}");
        }
    }
}
