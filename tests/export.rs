//! The files robots load (`handeye::export`): every writer's output read back gives X to 1e-9,
//! in metres for the ROS formats; URDF's rpy is checked against its own convention (fixed axes
//! x, y, z: R = Rz(yaw) Ry(pitch) Rx(roll)), not only by a round trip.

use handeye::export::{Format, FrameNames, Target, is_export, write};
use handeye::pose::Setup;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use yaml_rust2::{Yaml, YamlLoader};

/// A gripper_from_camera in mm with a rotation far from any axis.
fn x_in_mm() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(-25.472_113, 25.774_5, 95.289_07),
        UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(-0.221, -0.950, 0.219)),
            56.353f64.to_radians(),
        ),
    )
}

fn target(setup: Setup, unit: Option<&'static str>) -> Target {
    Target {
        setup,
        unit,
        frames: FrameNames::new("tool0", "camera_color_optical_frame").unwrap(),
    }
}

/// X in metres, as every ROS file holds it.
fn in_metres(x: &Isometry3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts((x.translation.vector * 1e-3).into(), x.rotation)
}

fn assert_same(read: &Isometry3<f64>, expected: &Isometry3<f64>, what: &str) {
    let dt = (read.translation.vector - expected.translation.vector).norm();
    let dr = read.rotation.angle_to(&expected.rotation);
    assert!(
        dt < 1e-9 && dr < 1e-9,
        "{what}: {dt:e} in translation, {dr:e} rad"
    );
}

fn isometry(t: [f64; 3], q: [f64; 4]) -> Isometry3<f64> {
    let q = Quaternion::new(q[3], q[0], q[1], q[2]);
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::new_unchecked(q),
    )
}

/// `--flag value` pairs of ROS 2's static_transform_publisher, from the words given.
fn publisher_arguments(words: &[&str]) -> (Isometry3<f64>, String, String) {
    let value = |flag: &str| -> &str {
        let at = words.iter().position(|w| *w == flag).unwrap();
        words[at + 1]
    };
    let number = |flag: &str| value(flag).parse::<f64>().unwrap();
    let x = isometry(
        [number("--x"), number("--y"), number("--z")],
        [
            number("--qx"),
            number("--qy"),
            number("--qz"),
            number("--qw"),
        ],
    );
    (
        x,
        value("--frame-id").into(),
        value("--child-frame-id").into(),
    )
}

/// The publisher's arguments among `words` are X in metres from tool0 to the camera's frame.
fn assert_publishes_x(words: &[&str], what: &str) {
    let (read, parent, child) = publisher_arguments(words);
    assert_same(&read, &in_metres(&x_in_mm()), what);
    assert_eq!(
        (parent.as_str(), child.as_str()),
        ("tool0", "camera_color_optical_frame"),
        "{what}"
    );
}

/// X of [`x_in_mm`] written in `format` for an eye-in-hand recording in mm.
fn written(format: Format) -> String {
    write(format, &x_in_mm(), &target(Setup::EyeInHand, Some("mm"))).unwrap()
}

fn yaml(text: &str) -> Yaml {
    YamlLoader::load_from_str(text).unwrap().remove(0)
}

fn float(y: &Yaml) -> f64 {
    y.as_f64().unwrap_or_else(|| panic!("{y:?} is not a float"))
}

fn transform_yaml(y: &Yaml) -> Isometry3<f64> {
    let t = &y["translation"];
    let r = &y["rotation"];
    isometry(
        [float(&t["x"]), float(&t["y"]), float(&t["z"])],
        [
            float(&r["x"]),
            float(&r["y"]),
            float(&r["z"]),
            float(&r["w"]),
        ],
    )
}

#[test]
fn the_static_transform_publisher_command_reads_back_in_metres() {
    let text = written(Format::Ros2Static);
    let command = text.lines().find(|l| !l.starts_with('#')).unwrap();
    let words: Vec<&str> = command.split_whitespace().collect();
    assert_eq!(
        &words[..4],
        &["ros2", "run", "tf2_ros", "static_transform_publisher"]
    );
    assert_publishes_x(&words, "ros2-static");
}

#[test]
fn the_launch_file_starts_that_publisher_with_the_same_arguments() {
    let text = written(Format::Ros2Launch);
    assert!(text.contains("def generate_launch_description():"));
    assert!(text.contains("executable=\"static_transform_publisher\""));
    // One node per frame pair, in the letters ROS takes for a node name.
    assert!(
        text.contains("name=\"handeye_tool0_to_camera_color_optical_frame\""),
        "{text}"
    );
    let target = Target {
        frames: FrameNames::new("robot1/tool0", "cam.optical-frame").unwrap(),
        ..target(Setup::EyeInHand, Some("mm"))
    };
    let other = write(Format::Ros2Launch, &x_in_mm(), &target).unwrap();
    assert!(
        other.contains("name=\"handeye_robot1_tool0_to_cam_optical_frame\""),
        "{other}"
    );
    let list = &text[text.find("arguments=[").unwrap()..];
    let list = &list[..list.find(']').unwrap()];
    // The quoted strings of the list, in order.
    let words: Vec<&str> = list.split('"').skip(1).step_by(2).collect();
    assert_eq!(words.len(), 18, "{words:?}");
    assert_publishes_x(&words, "ros2-launch");
}

#[test]
fn the_urdf_joint_holds_x_as_urdf_reads_rpy() {
    let attribute = |text: &str, name: &str| -> Vec<f64> {
        let start = text.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        let end = start + text[start..].find('"').unwrap();
        text[start..end]
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect()
    };
    for x in [
        x_in_mm(),
        Isometry3::identity(),
        Isometry3::rotation(Vector3::y() * 1.2),
    ] {
        let text = write(Format::Urdf, &x, &target(Setup::EyeInHand, Some("mm"))).unwrap();
        assert!(text.contains("<parent link=\"tool0\"/>"), "{text}");
        assert!(text.contains("<child link=\"camera_color_optical_frame\"/>"));
        assert!(text.contains("type=\"fixed\""));
        let (xyz, rpy) = (attribute(&text, "xyz"), attribute(&text, "rpy"));
        // URDF's convention, built from its three rotations about fixed axes.
        let about = |axis: Vector3<f64>, angle: f64| {
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle)
        };
        let rotation =
            about(Vector3::z(), rpy[2]) * about(Vector3::y(), rpy[1]) * about(Vector3::x(), rpy[0]);
        let read = Isometry3::from_parts(Translation3::new(xyz[0], xyz[1], xyz[2]), rotation);
        assert_same(&read, &in_metres(&x), "urdf");
    }
}

#[test]
fn easy_handeye2s_calibration_file_names_the_setup_and_reads_back() {
    let x = x_in_mm();
    for (setup, kind) in [
        (Setup::EyeInHand, "eye_in_hand"),
        (Setup::EyeToHand, "eye_on_base"),
    ] {
        let text = write(Format::EasyHandeye2, &x, &target(setup, Some("mm"))).unwrap();
        let doc = yaml(&text);
        let parameters = &doc["parameters"];
        assert_eq!(parameters["calibration_type"].as_str(), Some(kind));
        // The frame easy_handeye2 publishes from is the one the user named as the parent.
        let from = match setup {
            Setup::EyeInHand => "robot_effector_frame",
            Setup::EyeToHand => "robot_base_frame",
        };
        assert_eq!(parameters[from].as_str(), Some("tool0"));
        assert_eq!(
            parameters["tracking_base_frame"].as_str(),
            Some("camera_color_optical_frame")
        );
        assert_same(&transform_yaml(&doc["transform"]), &in_metres(&x), kind);
    }
}

#[test]
fn the_transform_stamped_yaml_reads_back() {
    let x = x_in_mm();
    let doc = yaml(&written(Format::Moveit));
    assert_eq!(doc["header"]["frame_id"].as_str(), Some("tool0"));
    assert_eq!(
        doc["child_frame_id"].as_str(),
        Some("camera_color_optical_frame")
    );
    assert_same(&transform_yaml(&doc["transform"]), &in_metres(&x), "moveit");
}

#[test]
fn opencv_filestorage_keeps_the_poses_unit_and_reads_back() {
    let x = x_in_mm();
    // OpenCV's own unit: whatever the poses were in, even when it is not known.
    for unit in [Some("mm"), None] {
        let text = write(Format::Opencv, &x, &target(Setup::EyeInHand, unit)).unwrap();
        assert!(text.starts_with("%YAML:1.0\n---\n"), "{text}");
        // OpenCV's header is not YAML 1.2's; the rest is.
        let doc = yaml(text.trim_start_matches("%YAML:1.0\n"));
        let data = |key: &str, n: usize| -> Vec<f64> {
            let m = &doc[key];
            assert_eq!(m["dt"].as_str(), Some("d"));
            let data: Vec<f64> = m["data"].as_vec().unwrap().iter().map(float).collect();
            assert_eq!(data.len(), n, "{key}");
            data
        };
        let m = data("gripper_from_camera", 16);
        let matrix = nalgebra::Matrix4::from_row_slice(&m);
        assert_eq!(&m[12..], &[0.0, 0.0, 0.0, 1.0]);
        let read = Isometry3::from_parts(
            Translation3::new(matrix[(0, 3)], matrix[(1, 3)], matrix[(2, 3)]),
            UnitQuaternion::from_matrix(&matrix.fixed_view::<3, 3>(0, 0).into_owned()),
        );
        assert_same(&read, &x, "opencv 4 × 4");
        let r = nalgebra::Matrix3::from_row_slice(&data("rotation", 9));
        assert!((r - x.rotation.to_rotation_matrix().into_inner()).norm() < 1e-12);
        let t = data("translation", 3);
        assert!((Vector3::from_row_slice(&t) - x.translation.vector).norm() < 1e-12);
        assert_eq!(doc["parent_frame"].as_str(), Some("tool0"));
        assert_eq!(
            doc["child_frame"].as_str(),
            Some("camera_color_optical_frame")
        );
        let expected = unit.unwrap_or("the poses' unit");
        assert_eq!(doc["translation_unit"].as_str(), Some(expected));
    }
}

#[test]
fn metres_come_from_a_known_unit_and_every_number_is_a_float() {
    let x = x_in_mm();
    let metres = Isometry3::from_parts(Translation3::new(0.1, 0.0, 1.0), x.rotation);
    let text = write(
        Format::Moveit,
        &metres,
        &target(Setup::EyeInHand, Some("m")),
    )
    .unwrap();
    assert_same(
        &transform_yaml(&yaml(&text)["transform"]),
        &metres,
        "metres",
    );
    // Zero and one are floats to YAML and rclpy ("0.0", "1.0"), never in exponent form.
    assert!(
        text.contains("y: 0.0\n") && text.contains("z: 1.0\n"),
        "{text}"
    );
    let tiny = Isometry3::translation(1e-7, 0.0, 0.0);
    let text = write(
        Format::EasyHandeye2,
        &tiny,
        &target(Setup::EyeInHand, Some("m")),
    )
    .unwrap();
    assert!(text.contains("x: 0.0000001\n"), "{text}");
    // Without a known unit no ROS file is written, and the error says what to give.
    for format in Format::ALL.into_iter().filter(|f| f.in_metres()) {
        let error = write(format, &x, &target(Setup::EyeInHand, None)).unwrap_err();
        assert!(
            error.to_string().contains("--hand-units and --eye-units"),
            "{}: {error}",
            format.name()
        );
    }
}

#[test]
fn frame_names_are_tf_names() {
    for good in [
        "base_link",
        "robot1/tool0",
        "camera.optical-frame",
        "_x",
        "0",
    ] {
        assert!(FrameNames::new(good, "camera").is_ok(), "{good}");
    }
    let long = "a".repeat(257);
    for (parent, child, flag) in [
        ("", "camera", "the parent frame \"\": it is empty"),
        ("tool 0", "camera", "the parent frame"),
        ("tool0", "cam\"era", "the child frame"),
        ("tool0", "<camera>", "the child frame"),
        ("tool0", "ca$(rm)", "the child frame"),
        // tf2 refuses a leading '/'; a leading '-' is an option to the publisher.
        ("/camera", "camera", "must start with"),
        ("-x", "camera", "must start with"),
        ("tool0", "--ros-args", "must start with"),
        ("tool0", "a--b", "holds \"--\""),
        ("tool0", "camera/", "a part between '/'"),
        ("tool0", "a//b", "a part between '/'"),
        ("tool0", "a/../b", "a part between '/'"),
        ("tool0", "kamera_ü", "'ü' is not allowed"),
        (long.as_str(), "camera", "longer than 256"),
        ("tool0", "tool0", "both \"tool0\""),
    ] {
        let error = FrameNames::new(parent, child).unwrap_err().to_string();
        assert!(error.contains(flag), "{parent:?} {child:?}: {error}");
    }
    assert_eq!(
        FrameNames::default_for(Setup::EyeToHand),
        FrameNames::new("base", "camera").unwrap()
    );
}

/// Names YAML would read as numbers, booleans or null stay names: they are quoted.
#[test]
fn frame_names_stay_strings_in_yaml() {
    for child in ["true", "1.5", "null", "0x1F", "no"] {
        let target = Target {
            setup: Setup::EyeInHand,
            unit: Some("mm"),
            frames: FrameNames::new("0", child).unwrap(),
        };
        let moveit = yaml(&write(Format::Moveit, &x_in_mm(), &target).unwrap());
        assert_eq!(moveit["child_frame_id"].as_str(), Some(child));
        assert_eq!(moveit["header"]["frame_id"].as_str(), Some("0"));
        let calib = yaml(&write(Format::EasyHandeye2, &x_in_mm(), &target).unwrap());
        assert_eq!(
            calib["parameters"]["tracking_base_frame"].as_str(),
            Some(child)
        );
        assert_eq!(
            calib["parameters"]["robot_effector_frame"].as_str(),
            Some("0")
        );
    }
}

/// Only a whole export is one of handeye's: a robot's URDF with an exported joint pasted into
/// it is the user's file.
#[test]
fn only_a_whole_export_is_replaced() {
    for format in Format::ALL {
        let text = written(format);
        assert!(is_export(text.as_bytes()), "{}", format.name());
    }
    let joint = written(Format::Urdf);
    let robot = format!(
        "<robot name=\"arm\">\n  <link name=\"base\"/>\n  <link name=\"tool0\"/>\n{joint}</robot>\n"
    );
    assert!(!is_export(robot.as_bytes()));
    let long = format!("{joint}{}", "<!-- more -->\n".repeat(400));
    assert!(!is_export(long.as_bytes()));
    assert!(!is_export(
        b"my notes\nabout the arm\nand the camera\n(handeye's x)\n"
    ));
}
