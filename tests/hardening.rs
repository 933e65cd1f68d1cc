//! The second hardening pass: numbers too large or too small for the arithmetic are refused at
//! their line instead of hanging a solver; OpenCV and ViSP poses pair by the index in their
//! names; indices, documents and folders that were skipped or misread silently are errors.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use handeye::pose::{
    Conventions, Format, PairingMethod, ReadOptions, Role, pair_streams, parse_poses_with,
    read_poses_with,
};
use handeye::synth::{SynthConfig, synthesize};
use handeye::{Config, Error, pipeline};
use nalgebra::{Isometry3, Matrix4};

fn options(role: Role, format: Option<Format>) -> ReadOptions {
    ReadOptions {
        format,
        role: Some(role),
        ..ReadOptions::default()
    }
}

/// The line and message of a parse error.
fn refused(text: &str, format: Option<Format>) -> (usize, String) {
    match parse_poses_with(text, Path::new("poses.txt"), &options(Role::Hand, format)) {
        Err(Error::Parse { line, message, .. }) => (line, message),
        other => panic!("expected a parse error for {format:?}, got {other:?}"),
    }
}

/// Noise-free synthetic frames with a known X.
fn exact(frames: usize) -> handeye::synth::Synthetic {
    synthesize(&SynthConfig {
        frames,
        eye_rotation_noise_deg: 0.0,
        eye_translation_noise: 0.0,
        ..SynthConfig::default()
    })
}

fn row_major(pose: &Isometry3<f64>) -> String {
    let m: Matrix4<f64> = pose.to_homogeneous();
    let values: Vec<String> = (0..4)
        .flat_map(|r| (0..4).map(move |c| (r, c)))
        .map(|(r, c)| format!("{:e}", m[(r, c)]))
        .collect();
    values.join(", ")
}

fn opencv_entry(name: &str, pose: &Isometry3<f64>) -> String {
    format!(
        "{name}: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [ {} ]\n",
        row_major(pose)
    )
}

fn visp_text(pose: &Isometry3<f64>) -> String {
    let t = pose.translation.vector;
    let u = pose.rotation.scaled_axis();
    format!(
        "rows: 6\ncols: 1\ndata:\n  - [{:e}]\n  - [{:e}]\n  - [{:e}]\n  - [{:e}]\n  - [{:e}]\n  - [{:e}]\n",
        t.x, t.y, t.z, u.x, u.y, u.z
    )
}

fn rotation_error_deg(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    a.rotation.angle_to(&b.rotation).to_degrees()
}

#[test]
fn a_translation_of_1e308_is_refused_at_its_line_in_every_format() {
    let huge = "1e308";
    let tum = format!("0 0 0 0 0 0 0 1\n1 {huge} 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n");
    let csv = format!("0,0,0,0,0,0,0,1\n1,{huge},0,0,0,0,0,1\n2,0,0,0,0,0,0,1\n");
    let table = format!("t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n1,{huge},0,0,0,0,0\n2,0,0,0,0,0,0\n");
    let matrix =
        format!("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 {huge} 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n");
    let identity = "1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1";
    let big = format!("1, 0, 0, {huge}, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1");
    let mut opencv = String::from("%YAML:1.0\nframeCount: 3\n");
    for (k, data) in [identity, &big, identity].iter().enumerate() {
        for prefix in ["T1", "T2"] {
            opencv.push_str(&format!(
                "{prefix}_{k}: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [ {data} ]\n"
            ));
        }
    }
    let mut moveit = String::new();
    for data in [identity, &big, identity] {
        moveit.push_str(&format!(
            "- effector_wrt_world: [{data}]\n  object_wrt_sensor: [{identity}]\n"
        ));
    }
    let mut easy = String::from("samples:\n");
    for x in ["0", huge, "0"] {
        easy.push_str(&format!(
            "  - robot:\n      translation: {{x: {x}, y: 0, z: 0}}\n      rotation: {{x: 0, y: 0, z: 0, w: 1}}\n    tracking:\n      translation: {{x: 0, y: 0, z: 0}}\n      rotation: {{x: 0, y: 0, z: 0, w: 1}}\n"
        ));
    }
    let visp = format!(
        "data: [0, 0, 0, 0, 0, 0]\n---\ndata: [{huge}, 0, 0, 0, 0, 0]\n---\ndata: [0, 0, 0, 0, 0, 0]\n"
    );
    for (text, format, line) in [
        (tum, Format::Tum, 2),
        (csv, Format::Csv, 2),
        (table, Format::Table, 3),
        (matrix, Format::Matrix, 2),
        (opencv, Format::Opencv, 13),
        (moveit, Format::Moveit, 3),
        (easy, Format::EasyHandeye, 8),
        (visp, Format::Visp, 3),
    ] {
        for given in [None, Some(format)] {
            let (at, message) = refused(&text, given);
            assert_eq!(at, line, "{format:?}: {message}");
            assert!(
                message.contains("the translation component 1e308 is larger than 1e9"),
                "{format:?}: {message}"
            );
        }
    }
}

#[test]
fn rotation_vectors_too_long_for_sin_and_cos_are_refused() {
    let table = "t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n1,0,0,0,1.3e154,1.3e154,0\n2,0,0,0,0,0,0\n";
    let (line, message) = refused(table, None);
    assert_eq!(line, 3);
    assert!(message.contains("rad, more than 1e6"), "{message}");
    let visp = "data: [0, 0, 0, 0, 0, 0]\n---\ndata: [0, 0, 0, 2e6, 0, 0]\n---\ndata: [0, 0, 0, 0, 0, 0]\n";
    let (line, message) = refused(visp, Some(Format::Visp));
    assert_eq!(line, 3);
    assert!(message.contains("a norm (angle) of 2e6 rad"), "{message}");
    // 2π and a little more are still rotations.
    let fine = "t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n1,0,0,0,7,0,0\n2,0,0,0,0,0,0\n";
    let stream = parse_poses_with(fine, Path::new("p.csv"), &options(Role::Hand, None)).unwrap();
    assert_eq!(stream.poses.len(), 3);
}

#[test]
fn timestamps_beyond_nanoseconds_since_1970_are_refused() {
    let (line, message) = refused(
        "0 0 0 0 0 0 0 1\n1e300 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n",
        None,
    );
    assert_eq!(line, 2);
    assert!(
        message.contains("the timestamp 1e300 is beyond 1e19"),
        "{message}"
    );
    // Nanosecond stamps of today are timestamps.
    let ns = "1765900000000000000 0 0 0 0 0 0 1\n1765900000100000000 1 0 0 0 0 0 1\n1765900000200000000 2 0 0 0 0 0 1\n";
    assert!(parse_poses_with(ns, Path::new("ns.txt"), &options(Role::Hand, None)).is_ok());
}

#[test]
fn denormal_translations_are_zero() {
    let text = "0 1e-310 2e-310 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2e-320 0 3 0 0 0 1\n";
    // Tiny but normal numbers stay as they are.
    let tiny = "0 1e-300 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 0 0 3 0 0 0 1\n";
    let stream = parse_poses_with(tiny, Path::new("t.txt"), &options(Role::Hand, None)).unwrap();
    assert_eq!(stream.poses[0].pose.translation.x, 1e-300);
    let stream = parse_poses_with(text, Path::new("d.txt"), &options(Role::Hand, None)).unwrap();
    let t: Vec<f64> = stream
        .poses
        .iter()
        .flat_map(|p| {
            p.pose
                .translation
                .vector
                .iter()
                .copied()
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(t, [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 3.0]);
}

#[test]
fn scales_and_euler_orders_that_mean_nothing_are_refused_by_the_reader() {
    let text = "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n";
    for scale in [0.0, -1.0, f64::INFINITY, f64::NAN, 1e308, 1e-320] {
        let options = ReadOptions {
            scale,
            ..options(Role::Hand, None)
        };
        let message = parse_poses_with(text, Path::new("s.txt"), &options)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("is not a factor from 1e-9 to 1e9"),
            "{scale}: {message}"
        );
    }
    for order in [[0u8, 0, 0], *b"zzx", *b"xyy", *b"abc"] {
        let options = ReadOptions {
            euler_order: order,
            ..options(Role::Hand, None)
        };
        let message = parse_poses_with(text, Path::new("s.txt"), &options)
            .unwrap_err()
            .to_string();
        assert!(message.contains("is not an order of the axes"), "{message}");
    }
}

/// The binary, killed after a minute: these cases used to hang forever, so a run that does not
/// end is the failure, not a slow machine.
fn run(args: &[&str], dir: &Path) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_handeye"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("{args:?} did not end within a minute");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn extreme_numbers_end_the_commands_with_an_error_instead_of_hanging() {
    let dir = tempfile::tempdir().unwrap();
    assert!(
        run(&["synth", "--out", ".", "--frames", "30"], dir.path())
            .status
            .success()
    );
    let hand = std::fs::read_to_string(dir.path().join("hand.tum")).unwrap();
    let big: String = hand
        .lines()
        .enumerate()
        .map(|(k, line)| {
            let mut fields: Vec<String> = line.split_whitespace().map(String::from).collect();
            if k == 4 && fields.len() == 8 {
                fields[1] = "1e308".into();
            }
            fields.join(" ") + "\n"
        })
        .collect();
    std::fs::write(dir.path().join("big.tum"), big).unwrap();
    for command in [
        &["calibrate"][..],
        &["table"],
        &["sweep", "--out", "sweep.csv"],
    ] {
        let args = [command, &["--hand", "big.tum", "--eye", "eye.tum"]].concat();
        let out = run(&args, dir.path());
        assert_eq!(out.status.code(), Some(1), "{command:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("big.tum:5: the translation component 1e308"),
            "{command:?}: {stderr}"
        );
    }
    for scale in ["inf", "nan", "1e308", "1e-320", "0", "-1"] {
        let out = run(
            &[
                "calibrate",
                "--hand",
                "hand.tum",
                "--eye",
                "eye.tum",
                "--hand-scale",
                scale,
            ],
            dir.path(),
        );
        assert!(!out.status.success(), "--hand-scale {scale} was accepted");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("a scale is a positive factor"), "{stderr}");
    }
}

#[test]
fn opencv_pairs_t1_and_t2_by_their_index_and_names_the_unmatched() {
    let synthetic = exact(31);
    let frames = &synthetic.frames;
    let mut text = String::from("%YAML:1.0\nframeCount: 30\n");
    for k in 0..30 {
        text.push_str(&opencv_entry(
            &format!("T1_{k}"),
            &frames.base_from_gripper[k],
        ));
        // T2_5 is missing and a T2_30 without a T1_30 is extra: by position, every eye pose
        // from the fifth on would meet the wrong hand pose.
        if k != 5 {
            text.push_str(&opencv_entry(
                &format!("T2_{k}"),
                &frames.camera_from_target[k],
            ));
        }
    }
    text.push_str(&opencv_entry("T2_30", &frames.camera_from_target[30]));
    let path = Path::new("camodocal.yml");
    let hand = parse_poses_with(&text, path, &options(Role::Hand, None)).unwrap();
    let eye = parse_poses_with(&text, path, &options(Role::Eye, None)).unwrap();
    assert_eq!((hand.poses.len(), eye.poses.len()), (30, 30));
    let pairing = pair_streams(&hand, &eye, &Conventions::default(), None).unwrap();
    assert_eq!(pairing.method, PairingMethod::ByKey);
    assert_eq!(pairing.paired, 29);
    // The sixth frame is T1_6 with T2_6, not T1_6 with T2_7.
    let hand_error = rotation_error_deg(
        &pairing.frames.base_from_gripper[5],
        &frames.base_from_gripper[6],
    );
    let eye_error = rotation_error_deg(
        &pairing.frames.camera_from_target[5],
        &frames.camera_from_target[6],
    );
    assert!(
        hand_error < 1e-9 && eye_error < 1e-9,
        "{hand_error}° {eye_error}°"
    );
    let warning = pairing.warnings.join("\n");
    assert!(
        warning.contains("hand pose index 5 in camodocal.yml has no eye pose")
            && warning.contains("eye pose index 30 in camodocal.yml has no hand pose"),
        "{warning}"
    );
    let calibration =
        pipeline::calibrate(&pairing.frames, &Config::default().checked().unwrap(), None).unwrap();
    let error = rotation_error_deg(&calibration.x, &synthetic.x);
    let offset = (calibration.x.translation.vector - synthetic.x.translation.vector).norm();
    assert!(error < 1e-6 && offset < 1e-6, "{error}° {offset}");
}

#[test]
fn opencv_indices_that_are_no_index_or_repeat_are_errors_naming_them() {
    let pose = Isometry3::identity();
    let file = |names: &[&str]| -> String {
        let mut text = String::from("%YAML:1.0\n");
        for name in names {
            text.push_str(&opencv_entry(name, &pose));
        }
        text
    };
    let cases = [
        (
            file(&["T1_0", "T2_0", "T1_1", "T2_1", "T1_-5", "T2_2"]),
            22,
            "`T1_-5`: the index after T1_ is not a whole number",
        ),
        (
            file(&["T1_0", "T1_1", "T1_12345678901234567890123"]),
            12,
            "`T1_12345678901234567890123`: the index after T1_",
        ),
        (
            file(&["T1_0", "T1_05", "T1_5"]),
            12,
            "`T1_05` and `T1_5` both have the index 5",
        ),
    ];
    for (text, line, words) in cases {
        let (at, message) = refused(&text, Some(Format::Opencv));
        assert!(message.contains(words), "{message}");
        assert_eq!(at, line, "{message}");
    }
}

#[test]
fn a_second_yaml_document_is_an_error_where_one_is_expected() {
    let pose = Isometry3::identity();
    let mut text = String::from("%YAML:1.0\n");
    for k in 0..3 {
        text.push_str(&opencv_entry(&format!("T1_{k}"), &pose));
    }
    text.push_str("---\n");
    text.push_str(&opencv_entry("T1_3", &pose));
    let (line, message) = refused(&text, Some(Format::Opencv));
    assert_eq!(line, 17);
    assert!(
        message.contains("the file holds 2 YAML documents"),
        "{message}"
    );
}

fn write_visp(dir: &Path, names_and_poses: &[(String, Isometry3<f64>)]) {
    std::fs::create_dir_all(dir).unwrap();
    for (name, pose) in names_and_poses {
        std::fs::write(dir.join(name), visp_text(pose)).unwrap();
    }
}

#[test]
fn visp_folders_pair_by_the_number_in_the_names() {
    let synthetic = exact(31);
    let frames = &synthetic.frames;
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("visp");
    let mut files = Vec::new();
    for k in 1..=30 {
        // ViSP's fPe is the flange in the base, the hand pose; cPo the object in the camera.
        files.push((
            format!("pose_fPe_{k}.yaml"),
            frames.base_from_gripper[k - 1],
        ));
        if k != 5 {
            files.push((
                format!("pose_cPo_{k}.yaml"),
                frames.camera_from_target[k - 1],
            ));
        }
    }
    files.push(("pose_cPo_31.yaml".into(), frames.camera_from_target[30]));
    write_visp(&dir, &files);
    let hand = read_poses_with(&dir, &options(Role::Hand, None)).unwrap();
    let eye = read_poses_with(&dir, &options(Role::Eye, None)).unwrap();
    let pairing = pair_streams(&hand, &eye, &Conventions::default(), None).unwrap();
    assert_eq!(pairing.method, PairingMethod::ByKey);
    assert_eq!(pairing.paired, 29);
    let warning = pairing.warnings.join("\n");
    assert!(
        warning.contains("hand pose index 5 in") && warning.contains("eye pose index 31 in"),
        "{warning}"
    );
    let error = rotation_error_deg(
        &pairing.frames.base_from_gripper[4],
        &frames.base_from_gripper[5],
    );
    assert!(error < 1e-9, "{error}");
    let calibration =
        pipeline::calibrate(&pairing.frames, &Config::default().checked().unwrap(), None).unwrap();
    let offset = (calibration.x.translation.vector - synthetic.x.translation.vector).norm();
    assert!(offset < 1e-6, "{offset}");
}

#[test]
fn visp_folders_that_repeat_a_number_or_hold_the_other_role_are_refused() {
    let root = tempfile::tempdir().unwrap();
    let pose = Isometry3::identity();
    let twice = root.path().join("twice");
    write_visp(
        &twice,
        &[
            ("pose_fPe_4.yaml".into(), pose),
            ("pose_fPe_05.yaml".into(), pose),
            ("pose_fPe_5.yaml".into(), pose),
        ],
    );
    let message = read_poses_with(&twice, &options(Role::Hand, None))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("pose_fPe_05.yaml and") && message.contains("carry the same number"),
        "{message}"
    );
    let hand_only = root.path().join("hand_only");
    write_visp(
        &hand_only,
        &(1..=4)
            .map(|k| (format!("pose_fPe_{k}.yaml"), pose))
            .collect::<Vec<_>>(),
    );
    let message = read_poses_with(&hand_only, &options(Role::Eye, None))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("holds only pose_fPe_… files, which are ViSP's hand poses"),
        "{message}"
    );
    assert!(read_poses_with(&hand_only, &options(Role::Hand, None)).is_ok());
    let empty = root.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let message = read_poses_with(&empty, &options(Role::Hand, None))
        .unwrap_err()
        .to_string();
    assert!(message.contains("holds no pose files"), "{message}");
    let long = root.path().join("long");
    write_visp(
        &long,
        &[
            ("pose_fPe_1.yaml".into(), pose),
            ("pose_fPe_2.yaml".into(), pose),
            ("pose_fPe_12345678901234567890123.yaml".into(), pose),
        ],
    );
    let message = read_poses_with(&long, &options(Role::Hand, None))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("is larger than 18446744073709551615"),
        "{message}"
    );
}

#[test]
fn every_that_leaves_too_few_frames_says_so_instead_of_blaming_theta_t() {
    let dir = tempfile::tempdir().unwrap();
    assert!(
        run(&["synth", "--out", ".", "--frames", "30"], dir.path())
            .status
            .success()
    );
    let out = run(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--every",
            "1000000",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--every 1000000 keeps 1 of the 30 paired frames")
            && stderr.contains("use a K of at most 14"),
        "{stderr}"
    );
    assert!(!stderr.contains("θt"), "{stderr}");
}

#[test]
fn yaml_of_an_unknown_layout_is_named_as_yaml_and_keeps_yaml_limits() {
    let (line, message) = refused("# a robot log\nsamples:\n  - pose: [1, 2, 3]\n", None);
    assert_eq!(line, 2);
    assert!(
        message.contains("this is YAML, but of none of the layouts handeye reads"),
        "{message}"
    );
    // The nesting limit holds without --format.
    let deep = format!("root:\n{}1\n", "- ".repeat(100_000));
    let (_, message) = refused(&deep, None);
    assert!(
        message.contains("nest deeper than 64 levels")
            || message.contains("recursion limit exceeded"),
        "{message}"
    );
    // A CSV header is still a table.
    let table = "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,1,0,0,0,0,0,1\n2,2,0,0,0,0,0,1\n";
    assert!(parse_poses_with(table, Path::new("t.csv"), &options(Role::Hand, None)).is_ok());
}

#[cfg(unix)]
#[test]
fn a_named_pipe_is_read_once() {
    let dir = tempfile::tempdir().unwrap();
    assert!(
        run(&["synth", "--out", ".", "--frames", "30"], dir.path())
            .status
            .success()
    );
    let fifo = dir.path().join("hand.fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let hand = std::fs::read(dir.path().join("hand.tum")).unwrap();
    // One writer, once: a reader that opens the pipe a second time waits forever.
    let writer = std::thread::spawn(move || std::fs::write(fifo, hand));
    let out = run(
        &[
            "calibrate",
            "--hand",
            "hand.fifo",
            "--eye",
            "eye.tum",
            "--quiet",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    writer.join().unwrap().unwrap();
}

#[test]
fn outputs_that_are_not_regular_files_or_are_read_only_are_refused_before_calculating() {
    let dir = tempfile::tempdir().unwrap();
    assert!(
        run(&["synth", "--out", ".", "--frames", "30"], dir.path())
            .status
            .success()
    );
    let calibrate = |out: &str| {
        let out = run(
            &[
                "calibrate",
                "--hand",
                "hand.tum",
                "--eye",
                "eye.tum",
                "--out",
                out,
            ],
            dir.path(),
        );
        assert_eq!(out.status.code(), Some(1));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    if Path::new("/dev/null").exists() {
        let stderr = calibrate("/dev/null");
        assert!(
            stderr.contains("/dev/null: is not a regular file"),
            "{stderr}"
        );
    }
    let locked = dir.path().join("locked.json");
    std::fs::write(&locked, "{}").unwrap();
    let mut permissions = std::fs::metadata(&locked).unwrap().permissions();
    permissions.set_readonly(true);
    std::fs::set_permissions(&locked, permissions).unwrap();
    let stderr = calibrate("locked.json");
    assert!(stderr.contains("locked.json: is read-only"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&locked).unwrap(), "{}");
    std::fs::create_dir(dir.path().join("folder")).unwrap();
    let stderr = calibrate("folder/");
    assert!(stderr.contains("folder/: is a folder"), "{stderr}");
    let stderr = calibrate("missing/result.json");
    assert!(
        stderr.contains("the folder missing does not exist"),
        "{stderr}"
    );
    // Nothing was calculated: the refusal came first.
    assert!(!stderr.contains("verdict"), "{stderr}");
}

#[test]
fn a_temporary_file_left_by_a_killed_run_is_removed_by_the_next_write() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("result.json");
    let stray = dir.path().join(".result.json.Ab12Cd.handeye-tmp");
    let fresh = dir.path().join(".result.json.Xy34Zw.handeye-tmp");
    std::fs::write(&stray, "half").unwrap();
    std::fs::write(&fresh, "being written").unwrap();
    let old = std::time::SystemTime::now() - Duration::from_secs(3600);
    std::fs::File::options()
        .write(true)
        .open(&stray)
        .unwrap()
        .set_modified(old)
        .unwrap();
    handeye::report::write_atomic(&target, b"{}").unwrap();
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "{}");
    assert!(!stray.exists(), "the stale temporary file stayed");
    // A recent one may belong to a run still writing.
    assert!(fresh.exists());
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[cfg(unix)]
#[test]
fn a_session_of_an_input_path_that_is_not_utf8_is_refused_and_the_old_one_kept() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    assert!(
        run(&["synth", "--out", ".", "--frames", "30"], dir.path())
            .status
            .success()
    );
    let strange = dir
        .path()
        .join(std::ffi::OsStr::from_bytes(b"hand-\xff.tum"));
    std::fs::copy(dir.path().join("hand.tum"), &strange).unwrap();
    let good = r#"{"handeye_session": 1}"#;
    std::fs::write(dir.path().join("good.session"), good).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_handeye"))
        .arg("calibrate")
        .arg("--hand")
        .arg(&strange)
        .args(["--eye", "eye.tum", "--session", "good.session", "--quiet"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("is not valid UTF-8"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("good.session")).unwrap(),
        good
    );
}

#[test]
fn opencv_rows_and_cols_must_be_the_data_and_a_pose() {
    let text = "%YAML:1.0\nT1_0: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 ]\n";
    let (line, message) = refused(text, Some(Format::Opencv));
    assert_eq!(line, 2);
    assert!(
        message.contains("T1_0: rows: 3 and cols: 3 with 16 numbers"),
        "{message}"
    );
}

#[test]
fn a_truth_matrix_whose_last_row_is_not_0_0_0_1_is_refused() {
    let json = r#"{"gripper_from_camera": {"matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,5]]}}"#;
    let message = handeye::pose::parse_truth(
        json,
        Path::new("truth.json"),
        handeye::pose::Setup::EyeInHand,
    )
    .unwrap_err()
    .to_string();
    assert!(
        message.contains("\"gripper_from_camera\".matrix: the last row of the 4×4 matrix"),
        "{message}"
    );
}

/// A synthetic recording in `dir` and the lines of its hand file.
fn synth_lines(dir: &Path, frames: usize) -> Vec<String> {
    assert!(
        run(
            &["synth", "--out", ".", "--frames", &frames.to_string()],
            dir
        )
        .status
        .success()
    );
    std::fs::read_to_string(dir.join("hand.tum"))
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

/// Rewrites each data line's fields with `edit`.
fn rewrite(lines: &[String], edit: impl Fn(usize, &mut Vec<String>)) -> String {
    lines
        .iter()
        .enumerate()
        .map(|(k, line)| {
            if line.starts_with('#') {
                return format!("{line}\n");
            }
            let mut fields: Vec<String> = line.split_whitespace().map(String::from).collect();
            edit(k, &mut fields);
            fields.join(" ") + "\n"
        })
        .collect()
}

fn calibrate_stderr(dir: &Path, hand: &str, eye: &str) -> (Option<i32>, String) {
    let out = run(&["calibrate", "--hand", hand, "--eye", eye], dir);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn recordings_that_cannot_be_one_motion_are_refused_instead_of_calibrated() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let lines = synth_lines(d, 60);
    // The same file twice.
    let (code, stderr) = calibrate_stderr(d, "hand.tum", "hand.tum");
    assert_eq!(code, Some(1));
    assert!(stderr.contains("hold the same poses"), "{stderr}");
    // The same file inverted pose by pose (ETH publishes its tracker's body both ways): every
    // motion is the same on both sides, and X came out as the identity, called good.
    let inverted = rewrite(&lines, |_, f| {
        let v: Vec<f64> = f.iter().filter_map(|x| x.parse().ok()).collect();
        if let [t, x, y, z, qx, qy, qz, qw] = v[..] {
            let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                qw, qx, qy, qz,
            ));
            let pose = Isometry3::from_parts(nalgebra::Translation3::new(x, y, z), q).inverse();
            let (p, r) = (pose.translation.vector, pose.rotation.coords);
            *f = [t, p.x, p.y, p.z, r.x, r.y, r.z, r.w]
                .iter()
                .map(|v| format!("{v:.9}"))
                .collect();
        }
    });
    std::fs::write(d.join("inverted.tum"), inverted).unwrap();
    let (code, stderr) = calibrate_stderr(d, "hand.tum", "inverted.tum");
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains("holds the poses of the hand input hand.tum inverted, pose by pose"),
        "{stderr}"
    );
    // A hand that never turns while the eye does.
    let still = rewrite(&lines, |_, f| {
        if f.len() == 8 {
            f.splice(4..8, ["0", "0", "0", "1"].map(String::from));
        }
    });
    std::fs::write(d.join("still.tum"), still).unwrap();
    let (code, stderr) = calibrate_stderr(d, "still.tum", "eye.tum");
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains("the hand poses (still.tum) turn by 0.000° from the first frame"),
        "{stderr}"
    );
    // Hand timestamps in milliseconds, eye in seconds.
    let millis = rewrite(&lines, |_, f| {
        if let Some(t) = f.first_mut().and_then(|t| t.parse::<f64>().ok()) {
            f[0] = format!("{}", t * 1000.0);
        }
    });
    std::fs::write(d.join("millis.tum"), millis).unwrap();
    let (code, stderr) = calibrate_stderr(d, "millis.tum", "eye.tum");
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains("about 1000 times less: one file's timestamps are in other units"),
        "{stderr}"
    );
}

#[test]
fn hand_poses_are_not_interpolated_across_gaps_or_made_up_from_a_few_samples() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let lines = synth_lines(d, 300);
    // A gap of 5 s (125 samples at 25 Hz) in the hand stream.
    let gap: String = lines
        .iter()
        .enumerate()
        .filter(|(k, l)| l.starts_with('#') || !(100..225).contains(k))
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    std::fs::write(d.join("gap.tum"), gap).unwrap();
    let (code, stderr) = calibrate_stderr(d, "gap.tum", "eye.tum");
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stderr.contains("are not paired with a hand pose interpolated across the gap"),
        "{stderr}"
    );
    // The 125 eye poses inside the gap are dropped; those at its edges meet hand samples.
    assert!(stderr.contains("paired 175 frames"), "{stderr}");
    // Three hand poses for 300 eye poses.
    let data: Vec<&String> = lines.iter().filter(|l| !l.starts_with('#')).collect();
    let sparse: String = [0, 150, 299]
        .iter()
        .map(|&k| format!("{}\n", data[k]))
        .collect();
    std::fs::write(d.join("sparse.tum"), sparse).unwrap();
    let out = run(
        &[
            "calibrate",
            "--hand",
            "sparse.tum",
            "--eye",
            "eye.tum",
            "--max-gap",
            "100",
        ],
        d,
    );
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("300 eye poses of eye.tum would be paired with hand poses interpolated between only 3 samples"),
        "{stderr}"
    );
}

#[test]
fn long_runs_print_progress_lines_when_stderr_is_not_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    synth_lines(dir.path(), 30);
    let out = run(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--bootstrap",
            "20",
        ],
        dir.path(),
    );
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    let line = stderr
        .lines()
        .find(|l| l.starts_with("bootstrap: "))
        .unwrap_or_else(|| panic!("no progress line in {stderr}"));
    assert!(
        line.contains(" of 20 done after ") && line.ends_with(" s left"),
        "{line}"
    );
    // Bounded before anything runs: a billion resamples would take a day.
    let out = run(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--bootstrap",
            "1000000000",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("more than the 10000 resamples"));
}

#[test]
fn a_session_from_elsewhere_says_what_it_reads_and_echoes_nothing_that_is_not_pose_data() {
    let root = tempfile::tempdir().unwrap();
    let (here, elsewhere) = (root.path().join("here"), root.path().join("elsewhere"));
    std::fs::create_dir_all(&here).unwrap();
    std::fs::create_dir_all(&elsewhere).unwrap();
    synth_lines(&here, 30);
    let saved = run(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--session",
            "s.json",
            "--quiet",
        ],
        &here,
    );
    assert!(saved.status.success());
    let secret = elsewhere.join("shadow");
    std::fs::write(
        &secret,
        "root:$6$secrethash$abcdefghijklmnop:19000:0:99999:7:::\nuser:$6$other:19000:0:99999:7:::\n",
    )
    .unwrap();
    let path = here.join("s.json");
    let mut session: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let inputs = session["inputs"].as_array_mut().unwrap();
    for input in inputs.iter_mut() {
        if input["role"] == "hand" {
            input["path"] = serde_json::json!(secret.to_str().unwrap());
        }
    }
    inputs.push(serde_json::json!({
        "role": "extra",
        "path": "/proc/self/environ",
        "sha256": "00"
    }));
    std::fs::write(&path, serde_json::to_string(&session).unwrap()).unwrap();
    let out = run(&["calibrate", "--session", "s.json"], &here);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "reads files outside its folder: {} (hand)",
            secret.display()
        )),
        "{stderr}"
    );
    assert!(
        stderr.contains("ignored the input /proc/self/environ of role \"extra\""),
        "{stderr}"
    );
    for leak in ["secrethash", "root:", "PATH="] {
        assert!(!stderr.contains(leak), "{leak} in {stderr}");
    }
    // Read as TUM by force, the line is still not quoted; a pose line's bad field is.
    let (line, message) = refused("root:$6$secrethash:19000:0:99999:7:::\n", Some(Format::Tum));
    assert_eq!(line, 1);
    assert!(message.contains("its content is not shown"), "{message}");
    assert!(!message.contains("secrethash"), "{message}");
    let (_, message) = refused("0 0 0 0 0 0 0 1\n1 0 0 x0 0 0 0 1\n", Some(Format::Tum));
    assert!(message.contains("`x0` is not a number"), "{message}");
}

#[cfg(unix)]
#[test]
fn a_named_pipe_in_a_session_is_read_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 30);
    let fifo = d.join("hand.fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let hand = std::fs::read(d.join("hand.tum")).unwrap();
    let feed = |fifo: std::path::PathBuf, hand: Vec<u8>| {
        std::thread::spawn(move || std::fs::write(fifo, hand))
    };
    let writer = feed(fifo.clone(), hand.clone());
    let saved = run(
        &[
            "calibrate",
            "--hand",
            "hand.fifo",
            "--eye",
            "eye.tum",
            "--session",
            "s.json",
            "--quiet",
        ],
        d,
    );
    assert!(
        saved.status.success(),
        "{}",
        String::from_utf8_lossy(&saved.stderr)
    );
    writer.join().unwrap().unwrap();
    let writer = feed(fifo, hand);
    let out = run(&["calibrate", "--session", "s.json"], d);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a pipe or a device"));
    writer.join().unwrap().unwrap();
}

#[test]
fn a_session_or_truth_file_too_large_for_a_json_tree_is_refused_before_it_is_parsed() {
    let text = format!(
        "{{\"handeye_session\": 1, \"pad\": \"{}\"}}",
        " ".repeat(17 << 20)
    );
    let message = handeye::session::Session::from_json(&text, Path::new("big.json"))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("more than the 16777216 bytes a session may have"),
        "{message}"
    );
    let message = handeye::pose::parse_truth(
        &text,
        Path::new("big.json"),
        handeye::pose::Setup::EyeInHand,
    )
    .unwrap_err()
    .to_string();
    assert!(
        message.contains("more than the 16777216 bytes"),
        "{message}"
    );
}

#[test]
fn what_the_fresh_sweep_found_is_handled() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 30);
    // A ViSP folder's error names the file and its line, not the folder.
    let visp = d.join("visp");
    let mut big = Isometry3::identity();
    big.translation.vector.x = 1e308;
    write_visp(
        &visp,
        &[
            ("pose_fPe_1.yaml".into(), Isometry3::identity()),
            ("pose_fPe_2.yaml".into(), big),
            ("pose_fPe_3.yaml".into(), Isometry3::identity()),
        ],
    );
    let message = read_poses_with(&visp, &options(Role::Hand, None))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("pose_fPe_2.yaml:3: the translation component 1e308"),
        "{message}"
    );
    // Lines of words and numbers from another file are not quoted; control characters never.
    let (_, message) = refused("user, hunter2, s3cr3t, 1, 2, 3\n", Some(Format::Csv));
    assert!(!message.contains("hunter2"), "{message}");
    let (_, message) = refused(
        "0 0 0 0 0 0 0 1\n1 0 0 \x1b[31mx 0 0 0 1\n",
        Some(Format::Tum),
    );
    assert!(!message.contains('\x1b'), "{message:?}");
    // 1e308 in a quaternion is printed as 1e308.
    let (_, message) = refused("0 0 0 0 1e308 0 0 1\n", Some(Format::Tum));
    assert!(message.contains("(1 1e308 0 0) has norm inf"), "{message}");
    // Old Mac line endings read; UTF-16 without its mark is named.
    let mac = "0 0 0 0 0 0 0 1\r1 1 0 0 0 0 0 1\r2 2 0 0 0 0 0 1\r";
    assert_eq!(
        parse_poses_with(mac, Path::new("mac.txt"), &options(Role::Hand, None))
            .unwrap()
            .poses
            .len(),
        3
    );
    let utf16: Vec<u8> = "t,x,y,z,qx,qy,qz,qw\n"
        .encode_utf16()
        .flat_map(u16::to_be_bytes)
        .collect();
    std::fs::write(d.join("utf16.csv"), utf16).unwrap();
    let message = handeye::pose::read_poses(&d.join("utf16.csv"), None)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("holds NUL bytes: it is UTF-16"),
        "{message}"
    );
    // A truth that is no pose.
    let json =
        r#"{"gripper_from_camera": {"matrix": [[1,0,0,1e308],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}"#;
    let message =
        handeye::pose::parse_truth(json, Path::new("t.json"), handeye::pose::Setup::EyeInHand)
            .unwrap_err()
            .to_string();
    assert!(message.contains("larger than 1e9"), "{message}");
    // Command lines.
    let fails = |args: &[&str], words: &str| {
        let out = run(args, d);
        assert!(!out.status.success(), "{args:?} succeeded");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(words), "{args:?}: {stderr}");
        stderr.into_owned()
    };
    let base = ["--hand", "hand.tum", "--eye", "eye.tum"];
    let with = |head: &[&'static str], tail: &[&'static str]| -> Vec<&'static str> {
        [head, &base, tail].concat()
    };
    fails(
        &[
            "synth",
            "--out",
            "o",
            "--outliers",
            "0.1",
            "--outlier-rotation",
            "nan",
        ],
        "--outlier-rotation must be from 0 to 180 degrees",
    );
    fails(
        &with(&["sweep"], &["--out", "s.csv", "--plot", "s.jpg"]),
        "a plot is written as .png or .svg",
    );
    fails(
        &with(&["sweep"], &["--out", "s.csv", "--codebook", "1:5"]),
        "a codebook of 1 selects one motion",
    );
    // A negative number is the flag's value, refused by what the flag takes, never taken for
    // another flag ("unexpected argument '-1'").
    for (flags, words) in [
        (
            ["--codebook", "-1"],
            "`-1` is not a whole number of 0 or more",
        ),
        (["--seed", "-3"], "`-3` is not a whole number of 0 or more"),
        (
            ["--seed", "18446744073709551616"],
            "`18446744073709551616` is too large",
        ),
        (["--every", "-2"], "K a whole number of 1 or more"),
        (["--every", "0"], "K a whole number of 1 or more"),
        (["--theta-t", "-5"], "θt = -5° is outside [0°, 90°)"),
        (
            ["--max-gap", "-1"],
            "--max-gap must be a non-negative number of seconds",
        ),
    ] {
        let stderr = fails(&with(&["calibrate"], &flags), words);
        assert!(!stderr.contains("unexpected argument"), "{stderr}");
    }
    fails(
        &["synth", "--out", "o", "--frames", "-4"],
        "`-4` is not a whole number of 0 or more",
    );
    let stderr = fails(
        &with(&["calibrate"], &["--movements", "18446744073709551615"]),
        "random movements are more than the 10000000",
    );
    assert!(!stderr.contains(" = "), "{stderr}");
    std::fs::create_dir(d.join("truth_dir")).unwrap();
    fails(
        &with(&["calibrate"], &["--truth", "truth_dir"]),
        "truth_dir: is a folder: a ground truth is a JSON file",
    );
    let stderr = fails(&["calibrate", "--session", "/dev/zero"], "/dev/zero");
    assert!(!stderr.contains("writes only regular files"), "{stderr}");
    // A sweep reads its session and never writes over it.
    assert!(
        run(
            &with(&["calibrate"], &["--session", "s.json", "--quiet"]),
            d
        )
        .status
        .success()
    );
    let before = std::fs::read(d.join("s.json")).unwrap();
    fails(
        &["sweep", "--session", "s.json", "--out", "s.json"],
        "is an input of this calibration",
    );
    assert_eq!(std::fs::read(d.join("s.json")).unwrap(), before);
}

#[test]
fn what_the_second_sweep_found_is_handled() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let pose = Isometry3::identity();
    // OpenCV with eye matrices only is not a hand stream too.
    let mut text = String::from("%YAML:1.0\n");
    for k in 0..3 {
        text.push_str(&opencv_entry(&format!("T2_{k}"), &pose));
    }
    let (_, message) = refused(&text, Some(Format::Opencv));
    assert!(
        message.contains("holds T2_k (eye) matrices but no T1_k"),
        "{message}"
    );
    // Indices that never meet: the message counts frames, not the files' poses.
    let mut text = String::from("%YAML:1.0\n");
    for k in 0..3 {
        text.push_str(&opencv_entry(&format!("T1_{k}"), &pose));
        text.push_str(&opencv_entry(&format!("T2_{}", k + 10), &pose));
    }
    let hand = parse_poses_with(&text, Path::new("o.yml"), &options(Role::Hand, None)).unwrap();
    let eye = parse_poses_with(&text, Path::new("o.yml"), &options(Role::Eye, None)).unwrap();
    let message = pair_streams(&hand, &eye, &Conventions::default(), None)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("only 0 frame(s) of o.yml and o.yml could be paired"),
        "{message}"
    );
    // A long but valid output name: the temporary file's name must fit too.
    let long = d.join("r".repeat(245));
    handeye::report::write_atomic(&long, b"{}").unwrap();
    assert_eq!(std::fs::read(&long).unwrap(), b"{}");
    // A header of another file names none of its columns.
    let (_, message) = refused("user,hunter2,s3cr3t,secret_key\n1,2,3,4\n", None);
    assert!(
        message.contains("4 columns, none of them a pose column"),
        "{message}"
    );
    assert!(!message.contains("hunter2"), "{message}");
    // Lines ending in CR, then in LF.
    let mixed = "0 0 0 0 0 0 0 1\r1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n";
    let stream = parse_poses_with(mixed, Path::new("m.txt"), &options(Role::Hand, None)).unwrap();
    assert_eq!(stream.poses.len(), 3);
    // A session is read against the session limit.
    if Path::new("/dev/zero").exists() {
        let message = handeye::session::Session::open(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(message.contains("the file holds NUL bytes"), "{message}");
    }
    let out = run(&["synth", "--out", ".", "--rate", "1e-300"], d);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rate must be from 0.01"));
}

#[test]
fn extreme_tolerances_and_thresholds_print_short() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 30);
    let out = run(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--max-angle-gap",
            "1e308",
            "--theta-t",
            "1e-300",
        ],
        d,
    );
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("1.000e308°"), "{text}");
    assert!(text.contains("after θt = 1e-300°"), "{text}");
    assert!(!text.contains("00000000000000000000"), "{text}");
    // A threshold that admits nothing is named, not only the motion set.
    let out = run(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--robust",
            "--inlier-rotation",
            "1e-9",
        ],
        d,
    );
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--inlier-rotation / --inlier-translation may be too tight"),
        "{stderr}"
    );
}

#[test]
fn synth_writes_no_recording_its_gaps_have_swallowed() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        &[
            "synth",
            "--real-like",
            "--out",
            ".",
            "--gaps",
            "100",
            "--duration",
            "5",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("leave 501 hand and 0 eye poses") && stderr.contains("use fewer --gaps"),
        "{stderr}"
    );
    assert!(!dir.path().join("eye.csv").exists());
}

/// `calibrate` in `dir` with extra arguments; the exit code, and stdout (the summary with the
/// verdict) followed by stderr.
fn calibrate_with(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let out = run(&[&["calibrate"], args].concat(), dir);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

#[test]
fn swapped_hand_and_eye_files_are_doubted() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 60);
    let (code, stderr) = calibrate_with(d, &["--hand", "hand.tum", "--eye", "eye.tum"]);
    assert_eq!(code, Some(0));
    assert!(stderr.contains("verdict: good"), "{stderr}");
    assert!(!stderr.contains("swapped"), "{stderr}");
    // Swapped, the same data fit X inverted exactly; only the view of the pattern tells.
    let (code, stderr) = calibrate_with(d, &["--hand", "eye.tum", "--eye", "hand.tum"]);
    assert_eq!(code, Some(0));
    assert!(stderr.contains("verdict: doubtful"), "{stderr}");
    assert!(stderr.contains("are --hand and --eye swapped?"), "{stderr}");
    // The bundled recordings, where the robot's poses also keep a point within 25° of their z
    // axis (median), but less tightly than the camera its pattern.
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_data");
    for (folder, hand, eye, extra) in [
        ("synth270", "hand.tum", "eye.tum", &[][..]),
        (
            "tracker_camera",
            "hand.csv",
            "eye.csv",
            &["--time-offset", "auto"][..],
        ),
    ] {
        let file = |name: &str| {
            samples
                .join(folder)
                .join(name)
                .to_str()
                .unwrap()
                .to_string()
        };
        for (h, e, swapped) in [(hand, eye, false), (eye, hand, true)] {
            let (code, out) = calibrate_with(
                d,
                &[&["--hand", &file(h), "--eye", &file(e)], extra].concat(),
            );
            assert_eq!(code, Some(0), "{out}");
            assert_eq!(
                out.contains("are --hand and --eye swapped?"),
                swapped,
                "{folder}: {out}"
            );
            assert_eq!(out.contains("verdict: good"), !swapped, "{folder}: {out}");
        }
    }
}

/// The hand file as a table of Euler angles (zyx), in degrees or radians.
fn euler_table(dir: &Path, degrees: bool) {
    let text = std::fs::read_to_string(dir.join("hand.tum")).unwrap();
    let mut table = String::from("t,x,y,z,roll,pitch,yaw\n");
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|f| f.parse().unwrap())
            .collect();
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            v[7], v[4], v[5], v[6],
        ));
        let (roll, pitch, yaw) = q.euler_angles();
        let angle = |a: f64| if degrees { a.to_degrees() } else { a };
        table.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            v[0],
            v[1],
            v[2],
            v[3],
            angle(roll),
            angle(pitch),
            angle(yaw)
        ));
    }
    std::fs::write(dir.join("hand.csv"), table).unwrap();
}

#[test]
fn euler_angles_in_the_wrong_unit_are_named_and_the_verdict_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 60);
    euler_table(d, true);
    let (code, stderr) = calibrate_with(d, &["--hand", "hand.csv", "--eye", "eye.tum"]);
    assert_eq!(code, Some(0));
    assert!(stderr.contains("verdict: good"), "{stderr}");
    assert!(!stderr.contains("--angles"), "{stderr}");
    // Degrees read as radians: the hand turns at random, and the angles no longer agree.
    let (code, stderr) = calibrate_with(
        d,
        &["--hand", "hand.csv", "--eye", "eye.tum", "--angles", "rad"],
    );
    assert_eq!(code, Some(0));
    assert!(
        stderr.contains(
            "more than a full turn in radians: the angles look like degrees; pass \
                         --angles deg"
        ),
        "{stderr}"
    );
    assert!(stderr.contains("verdict: wrong"), "{stderr}");
    assert!(
        stderr.contains("wrong (agreement): the hand and eye rotation angles of a motion differ"),
        "{stderr}"
    );
    // Radians read as degrees: rotations of a few degrees at most.
    euler_table(d, false);
    let (_, stderr) = calibrate_with(d, &["--hand", "hand.csv", "--eye", "eye.tum"]);
    assert!(
        stderr.contains("every Euler angle is within ±π") && stderr.contains("pass --angles rad"),
        "{stderr}"
    );
    // The hand hardly turns while the eye does: refused, after the hint.
    assert!(
        stderr.contains("one file's rotations are not what they seem"),
        "{stderr}"
    );
    let (_, stderr) = calibrate_with(
        d,
        &["--hand", "hand.csv", "--eye", "eye.tum", "--angles", "rad"],
    );
    assert!(stderr.contains("verdict: good"), "{stderr}");
}

#[test]
fn a_declared_eye_direction_the_data_contradict_is_doubted_and_the_truth_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 60);
    let wrong = [
        "--hand",
        "hand.tum",
        "--eye",
        "eye.tum",
        "--eye-poses",
        "target_from_camera",
    ];
    let (code, stderr) = calibrate_with(d, &wrong);
    assert_eq!(code, Some(0));
    assert!(stderr.contains("verdict: doubtful"), "{stderr}");
    assert!(
        stderr
            .contains("the declared eye poses look inverted; pass --eye-poses camera_from_target"),
        "{stderr}"
    );
    assert!(
        stderr.contains("the data fit only as eye-to-hand, not as eye-in-hand"),
        "{stderr}"
    );
    let (code, stderr) = calibrate_with(d, &[&wrong[..], &["--truth", "truth.json"]].concat());
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains(
            "holds \"gripper_from_camera\" (eye-in-hand), but the poses are read as \
                         eye-to-hand"
        ),
        "{stderr}"
    );
    // Declared with the mounting, nothing is left to doubt but the view.
    let (_, stderr) = calibrate_with(d, &[&wrong[..], &["--setup", "eye-to-hand"]].concat());
    assert!(!stderr.contains("fit only as"), "{stderr}");
}

#[test]
fn synth_does_not_replace_a_recording_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 30);
    let before = std::fs::read(d.join("hand.tum")).unwrap();
    let out = run(&["synth", "--out", ".", "--frames", "40", "--seed", "9"], d);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("already holds hand.tum, eye.tum, truth.json")
            && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(d.join("hand.tum")).unwrap(), before);
    let out = run(
        &[
            "synth", "--out", ".", "--frames", "40", "--seed", "9", "--force",
        ],
        d,
    );
    assert!(out.status.success());
    assert_ne!(std::fs::read(d.join("hand.tum")).unwrap(), before);
}

#[test]
fn an_output_that_is_a_link_to_nothing_is_refused_and_the_link_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 30);
    std::os::unix::fs::symlink(d.join("elsewhere.json"), d.join("r.json")).unwrap();
    let (code, stderr) = calibrate_with(
        d,
        &["--hand", "hand.tum", "--eye", "eye.tum", "--out", "r.json"],
    );
    assert_eq!(code, Some(1));
    assert!(stderr.contains("which does not exist"), "{stderr}");
    assert!(
        std::fs::symlink_metadata(d.join("r.json"))
            .unwrap()
            .is_symlink()
    );
    assert!(!d.join("elsewhere.json").exists());
    // Two outputs, one a link to the other's file: one file, refused.
    std::fs::write(d.join("elsewhere.json"), "{}").unwrap();
    let (code, stderr) = calibrate_with(
        d,
        &[
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--out",
            "r.json",
            "--session",
            "elsewhere.json",
        ],
    );
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains("the second would overwrite the first"),
        "{stderr}"
    );
}

#[test]
fn a_codebook_of_one_is_refused_by_its_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 30);
    for flag in ["--codebook", "--pairs"] {
        let (code, stderr) =
            calibrate_with(d, &["--hand", "hand.tum", "--eye", "eye.tum", flag, "1"]);
        assert_eq!(code, Some(1));
        assert!(
            stderr.contains("is less than 2") || stderr.contains("must be at least 2"),
            "{flag}: {stderr}"
        );
    }
}

#[test]
fn a_full_or_closed_stdout_or_stderr_is_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 30);
    let args = ["calibrate", "--hand", "hand.tum", "--eye", "eye.tum"];
    if Path::new("/dev/full").exists() {
        let full = || {
            std::fs::OpenOptions::new()
                .write(true)
                .open("/dev/full")
                .unwrap()
        };
        let out = Command::new(env!("CARGO_BIN_EXE_handeye"))
            .args(args)
            .current_dir(d)
            .stdout(full())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("cannot write to the standard output"),
            "{stderr}"
        );
        // Messages to a full stderr are lost, not the run.
        let out = Command::new(env!("CARGO_BIN_EXE_handeye"))
            .args(args)
            .current_dir(d)
            .stderr(full())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0));
        assert!(String::from_utf8_lossy(&out.stdout).contains("verdict: good"));
    }
    // A reader that goes away (`| head -0`): the result file is still written.
    let mut child = Command::new(env!("CARGO_BIN_EXE_handeye"))
        .args(args)
        .args(["--out", "r.json"])
        .current_dir(d)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    assert_eq!(child.wait().unwrap().code(), Some(0));
    assert!(d.join("r.json").is_file());
}

#[test]
fn milliseconds_against_seconds_are_named_also_when_the_offset_is_estimated() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_data/tracker_camera");
    let hand = std::fs::read_to_string(samples.join("hand.csv")).unwrap();
    let in_ms: String = hand
        .lines()
        .map(|line| match line.split_once(',') {
            Some((t, rest)) => match t.parse::<f64>() {
                Ok(t) => format!("{},{rest}\n", t * 1000.0),
                Err(_) => format!("{line}\n"),
            },
            None => format!("{line}\n"),
        })
        .collect();
    std::fs::write(d.join("hand.csv"), in_ms).unwrap();
    let eye = samples.join("eye.csv");
    let (code, out) = calibrate_with(
        d,
        &[
            "--hand",
            "hand.csv",
            "--eye",
            eye.to_str().unwrap(),
            "--time-offset",
            "auto",
        ],
    );
    assert_eq!(code, Some(1));
    assert!(
        out.contains("about 1000 times less: one file's timestamps are in other units"),
        "{out}"
    );
}

#[test]
fn given_units_that_put_the_pattern_out_of_any_view_are_doubted_and_the_truth_is_compared_in_the_recordings_unit()
 {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_data/synth108");
    let file = |name: &str| sample.join(name).to_str().unwrap().to_string();
    let (hand, eye, truth) = (file("hand.tum"), file("eye.tum"), file("truth.json"));
    // Millimetres declared metres: the camera 426 m from its pattern.
    let (code, out) = calibrate_with(
        d,
        &[
            "--hand",
            &hand,
            "--eye",
            &eye,
            "--hand-units",
            "m",
            "--eye-units",
            "m",
        ],
    );
    assert_eq!(code, Some(0));
    assert!(out.contains("verdict: doubtful"), "{out}");
    assert!(
        out.contains("the camera sees its pattern from 426.0515 m, which no camera does"),
        "{out}"
    );
    // Units that disagree: the advice is not the flags for the raw files, which would go round
    // in a circle.
    let (_, out) = calibrate_with(
        d,
        &[
            "--hand",
            &hand,
            "--eye",
            &eye,
            "--hand-units",
            "m",
            "--eye-units",
            "mm",
        ],
    );
    assert!(out.contains("verdict: wrong"), "{out}");
    assert!(
        out.contains(
            "with the ones given, the hand translations are still 1001.3 times the eye ones"
        ),
        "{out}"
    );
    assert!(!out.contains("pass --hand-units mm --eye-units m"), "{out}");
    // Declared rightly, nothing to doubt.
    let (_, out) = calibrate_with(
        d,
        &[
            "--hand",
            &hand,
            "--eye",
            &eye,
            "--hand-units",
            "mm",
            "--eye-units",
            "mm",
        ],
    );
    assert!(out.contains("verdict: good"), "{out}");
    // Scaled to metres, the millimetre truth is compared in metres.
    let (code, out) = calibrate_with(
        d,
        &[
            "--hand",
            &hand,
            "--eye",
            &eye,
            "--hand-scale",
            "0.001",
            "--eye-scale",
            "0.001",
            "--truth",
            &truth,
        ],
    );
    assert_eq!(code, Some(0));
    assert!(
        out.contains("the truth's translation is in mm, the recording's in m: compared in m"),
        "{out}"
    );
    let line = out
        .lines()
        .find(|l| l.starts_with("against the truth"))
        .unwrap();
    let percent: f64 = line
        .split("translation ")
        .nth(1)
        .and_then(|t| t.split('%').next())
        .and_then(|t| t.parse().ok())
        .unwrap();
    assert!(percent < 1.0, "{line}");
}

#[test]
fn outputs_replace_only_handeyes_own_files_of_their_kind() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_lines(d, 30);
    let base = ["--hand", "hand.tum", "--eye", "eye.tum"];
    std::fs::copy(d.join("hand.tum"), d.join("victim.csv")).unwrap();
    let before = std::fs::read(d.join("victim.csv")).unwrap();
    for flag in ["--out", "--session"] {
        let (code, out) = calibrate_with(d, &[&base[..], &[flag, "victim.csv"]].concat());
        assert_eq!(code, Some(1), "{flag}");
        assert!(
            out.contains("handeye does not replace other files"),
            "{out}"
        );
        assert_eq!(std::fs::read(d.join("victim.csv")).unwrap(), before);
    }
    // Its own outputs are replaced, run after run.
    for _ in 0..2 {
        let (code, out) = calibrate_with(
            d,
            &[&base[..], &["--out", "r.json", "--session", "s.json"]].concat(),
        );
        assert_eq!(code, Some(0), "{out}");
    }
    // A result JSON is no session, and the other way round.
    let (code, out) = calibrate_with(d, &[&base[..], &["--out", "s.json"]].concat());
    assert_eq!(code, Some(1), "{out}");
    let out = run(
        &[
            "sweep",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--out",
            "victim.csv",
        ],
        d,
    );
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(std::fs::read(d.join("victim.csv")).unwrap(), before);
}
