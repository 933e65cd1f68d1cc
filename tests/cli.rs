//! The `handeye` binary end to end: synth → calibrate → JSON, table, sweep, and one-line errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn handeye(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_handeye"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = handeye(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn synth(dir: &Path, frames: usize) -> (String, String, String) {
    let out = dir.to_str().unwrap();
    ok(&[
        "synth",
        "--out",
        out,
        "--frames",
        &frames.to_string(),
        "--seed",
        "5",
    ]);
    let file = |name: &str| dir.join(name).to_str().unwrap().to_string();
    (file("hand.tum"), file("eye.tum"), file("truth.json"))
}

fn matrix(value: &Value) -> Vec<f64> {
    value["matrix"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
        .collect()
}

#[test]
fn calibrate_writes_the_result_json() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, truth) = synth(dir.path(), 60);
    let out: PathBuf = dir.path().join("result.json");
    let summary = ok(&[
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--truth",
        &truth,
        "--codebook",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        summary
            .contains("gripper_from_camera (vq, solver daniilidis, then fitted over every frame)"),
        "{summary}"
    );
    assert!(summary.contains("against the truth"), "{summary}");
    // The verdict comes first.
    assert!(
        summary.lines().next().unwrap().starts_with("verdict: good"),
        "{summary}"
    );
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(json["verdict"]["level"], "good");
    assert!(json["verdict"]["checks"].as_array().unwrap().len() >= 4);
    // The final fit over every frame, and the selection's X before it.
    assert_eq!(json["frame_fit"]["frames"], 60);
    assert!(json["before_frame_fit"]["errors"]["translation_percent"].is_f64());
    for key in [
        "gripper_from_camera",
        "camera_from_gripper",
        "units",
        "conventions",
        "selection",
        "solver",
        "parameters",
        "counts",
        "errors",
        "seconds",
        "inputs",
        "version",
        "truth_errors",
    ] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    assert_eq!(json["selection"], "vq");
    assert_eq!(json["conventions"]["hand_poses"], "base_from_gripper");
    assert_eq!(json["counts"]["frames"], 60);
    assert_eq!(json["counts"]["relative"], 60 * 59 / 2);
    assert_eq!(json["parameters"]["codebook"], 200);
    assert_eq!(json["inputs"][0]["sha256"].as_str().unwrap().len(), 64);
    // X and its inverse multiply to the identity; X is close to the truth.
    let x = matrix(&json["gripper_from_camera"]);
    let truth_json: Value =
        serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    let t = matrix(&truth_json["gripper_from_camera"]);
    let translation_error: f64 = [3, 7, 11]
        .iter()
        .map(|&k| (x[k] - t[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(translation_error < 3.0, "{translation_error} mm");
    let inverse = matrix(&json["camera_from_gripper"]);
    let x = nalgebra::Matrix4::from_row_slice(&x);
    let inverse = nalgebra::Matrix4::from_row_slice(&inverse);
    assert!((x * inverse - nalgebra::Matrix4::identity()).norm() < 1e-9);
    let q = json["gripper_from_camera"]["quaternion_xyzw"]
        .as_array()
        .unwrap();
    assert_eq!(q.len(), 4);
}

#[test]
fn table_prints_every_method_and_the_truth_rows() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, truth) = synth(dir.path(), 50);
    let table = ok(&[
        "table",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--truth",
        &truth,
        "--codebook",
        "100",
        "--repetitions",
        "10",
    ]);
    for row in [
        "temporal",
        "exhaustive",
        "vq",
        "all",
        "gt, temporal",
        "gt, vq",
        "vq + all frames",
        "gt, vq + all frames",
    ] {
        assert!(
            table.lines().any(|l| l.starts_with(row)),
            "no {row} row in\n{table}"
        );
    }
    let json: Value = serde_json::from_str(&ok(&[
        "table",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--codebook",
        "100",
        "--repetitions",
        "10",
        "--json",
    ]))
    .unwrap();
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[2]["method"], "vq");
    assert!(rows[2]["after_frame_fit"]["errors"]["translation_percent"].is_f64());
    assert!(
        rows[2]["errors"]["translation_percent"].as_f64().unwrap()
            < rows[0]["errors"]["translation_percent"].as_f64().unwrap()
    );
}

#[test]
fn sweep_writes_csv_for_both_metrics_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, truth) = synth(dir.path(), 40);
    let csv = dir.path().join("sweep.csv");
    let png = dir.path().join("sweep.png");
    ok(&[
        "sweep",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--truth",
        &truth,
        "--codebook",
        "20:100:20",
        "--repetitions",
        "5",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1 + 2 * 5, "{text}");
    assert!(lines[0].starts_with("metric,codebook,used,translation_percent"));
    assert!(lines[1].starts_with("hemisphere,20,"));
    assert!(lines[6].starts_with("axial,20,"));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let svg = dir.path().join("sweep.svg");
    ok(&[
        "sweep",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--codebook",
        "20:40:20",
        "--metric",
        "axial",
        "--repetitions",
        "2",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 3);
    // Sizes past the motions left after θt are clamped to them, said once, computed once.
    let out = handeye(&[
        "sweep",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--codebook",
        "200:5000:1600",
        "--metric",
        "hemisphere",
        "--repetitions",
        "2",
        "--out",
        csv.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("note: 3 of the sizes are above the ") && stderr.contains("computed once"),
        "{stderr}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    // The three clamped rows: the same motions used and the same errors.
    assert!(
        rows[2][2..12] == rows[1][2..12] && rows[3][2..12] == rows[1][2..12],
        "{text}"
    );
}

#[test]
fn inverted_conventions_give_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 40);
    // Invert every hand pose in the file.
    let inverted: String = std::fs::read_to_string(&hand)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|f| f.parse().unwrap()).collect();
            let pose = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::new(v[1], v[2], v[3]),
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    v[7], v[4], v[5], v[6],
                )),
            )
            .inverse();
            let q = pose.rotation.quaternion();
            let t = pose.translation.vector;
            format!(
                "{} {} {} {} {} {} {} {}\n",
                v[0], t.x, t.y, t.z, q.i, q.j, q.k, q.w
            )
        })
        .collect();
    let inverted_path = dir.path().join("inverted.tum");
    std::fs::write(&inverted_path, inverted).unwrap();
    let a = ok(&[
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--codebook",
        "50",
        "--repetitions",
        "1",
    ]);
    let b = ok(&[
        "calibrate",
        "--hand",
        inverted_path.to_str().unwrap(),
        "--eye",
        &eye,
        "--hand-poses",
        "gripper_from_base",
        "--codebook",
        "50",
        "--repetitions",
        "1",
    ]);
    let translation = |s: &str| {
        s.lines()
            .find(|l| l.contains("translation ["))
            .unwrap()
            .to_string()
    };
    assert_eq!(translation(&a), translation(&b));

    // Without the flag, `auto` (the default) reads it right and names the flag; `given` keeps
    // the default reading and says that it does not fit.
    let args = |extra: &'static str| {
        let mut v = vec![
            "calibrate".to_string(),
            "--hand".into(),
            inverted_path.to_str().unwrap().into(),
            "--eye".into(),
            eye.clone(),
            "--codebook".into(),
            "50".into(),
            "--repetitions".into(),
            "1".into(),
        ];
        if !extra.is_empty() {
            v.extend(["--conventions".to_string(), extra.to_string()]);
        }
        v
    };
    let auto = handeye(&args("").iter().map(String::as_str).collect::<Vec<_>>());
    let stderr = String::from_utf8_lossy(&auto.stderr);
    assert!(
        stderr.contains(
            "warning: reading the poses as hand poses gripper_from_base, eye poses \
             camera_from_target, eye-in-hand (--hand-poses gripper_from_base)"
        ),
        "{stderr}"
    );
    assert_eq!(
        translation(&String::from_utf8_lossy(&auto.stdout)),
        translation(&a)
    );
    let given = handeye(&args("given").iter().map(String::as_str).collect::<Vec<_>>());
    let stderr = String::from_utf8_lossy(&given.stderr);
    assert!(
        stderr.contains("warning: the poses as given do not fit")
            && stderr.contains("(--hand-poses gripper_from_base)"),
        "{stderr}"
    );
    // A right reading says nothing about conventions.
    let right = handeye(&[
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--codebook",
        "50",
        "--repetitions",
        "1",
    ]);
    assert!(
        !String::from_utf8_lossy(&right.stderr).contains("warning"),
        "{}",
        String::from_utf8_lossy(&right.stderr)
    );
}

#[test]
fn errors_exit_with_1_and_usage_errors_with_2() {
    let usage = handeye(&["calibrate", "--hand", "h.tum"]);
    assert_eq!(usage.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&usage.stderr).contains("--eye"));
    let missing = handeye(&[
        "calibrate",
        "--hand",
        "/nonexistent/h.tum",
        "--eye",
        "e.tum",
    ]);
    assert_eq!(missing.status.code(), Some(1));
    let text = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(text.lines().count(), 1, "{text}");
    assert_eq!(text.matches("No such file").count(), 1, "{text}");
}

#[test]
fn a_bad_file_is_one_line_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, _, _) = synth(dir.path(), 20);
    let bad = dir.path().join("bad.tum");
    std::fs::write(
        &bad,
        "0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n0.2 0 0 x 0 0 0 1\n",
    )
    .unwrap();
    let out = handeye(&["calibrate", "--hand", &hand, "--eye", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8(out.stderr).unwrap();
    let error_lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(error_lines.len(), 1, "{stderr}");
    assert!(error_lines[0].contains("bad.tum:3"), "{stderr}");
    let missing = handeye(&[
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        "/nonexistent/eye.tum",
    ]);
    assert!(!missing.status.success());
    assert!(
        String::from_utf8(missing.stderr)
            .unwrap()
            .contains("/nonexistent/eye.tum")
    );
}

#[test]
fn eye_to_hand_names_the_result_base_from_camera() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 30);
    let out = dir.path().join("r.json");
    ok(&[
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--setup",
        "eye-to-hand",
        "--codebook",
        "50",
        "--repetitions",
        "1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(json.get("base_from_camera").is_some() && json.get("camera_from_base").is_some());
    assert_eq!(json["conventions"]["setup"], "eye-to-hand");
}

#[test]
fn bad_eye_poses_are_rejected_by_the_consistency_filter_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&[
        "synth",
        "--out",
        out,
        "--frames",
        "60",
        "--outliers",
        "0.05",
    ]);
    let file = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let (hand, eye, json) = (file("hand.tum"), file("eye.tum"), file("r.json"));
    let calibrate = |extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            "--hand",
            &hand,
            "--eye",
            &eye,
            "--movements",
            "10",
            "--repetitions",
            "2",
            "--out",
            &json,
        ];
        args.extend_from_slice(extra);
        let summary = ok(&args);
        let result: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        (summary, result)
    };
    let (summary, result) = calibrate(&[]);
    let c = &result["consistency"];
    let rejected = c["rejected"].as_u64().unwrap();
    // 3 corrupted poses of 60 are in 3 × 59 - 3 = 174 motions; most of them go.
    assert!((120..=174).contains(&rejected), "{c}");
    assert_eq!(
        rejected,
        c["rejected_angle"].as_u64().unwrap() + c["rejected_pitch"].as_u64().unwrap()
    );
    assert_eq!(result["counts"]["inconsistent"].as_u64(), Some(rejected));
    assert!(c["automatic"].as_bool().unwrap());
    assert!(
        summary.contains(&format!("consistency: {rejected} of ")),
        "{summary}"
    );

    let (_, result) = calibrate(&["--no-consistency", "--quiet"]);
    assert!(result.get("robust").is_none() && result.get("refinement").is_none());
    assert!(result.get("consistency").is_none());
    assert_eq!(result["counts"]["inconsistent"].as_u64(), Some(0));

    let bad = handeye(&[
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--max-pitch-gap=-1",
    ]);
    assert!(!bad.status.success());
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        stderr.contains("--max-pitch-gap must be a positive length"),
        "{stderr}"
    );
}

#[test]
fn bootstrap_prints_and_writes_intervals() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 40);
    let json = dir.path().join("u.json");
    let args = [
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--codebook",
        "100",
        "--movements",
        "10",
        "--repetitions",
        "2",
        "--bootstrap",
        "20",
        "--out",
        json.to_str().unwrap(),
    ];
    let summary = ok(&args);
    assert!(
        summary.contains("uncertainty (20 bootstrap resamples in blocks of")
            && summary.contains(
                "consecutive frames, as long as their errors stay correlated): 1σ and 95% intervals"
            ),
        "{summary}"
    );
    let result: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let u = &result["uncertainty"];
    assert_eq!(
        u["samples"].as_u64().unwrap() + u["failed"].as_u64().unwrap(),
        20
    );
    for k in 0..3 {
        let t = &u["translation"][k];
        let (low, high) = (t["low"].as_f64().unwrap(), t["high"].as_f64().unwrap());
        assert!(low < high && t["std"].as_f64().unwrap() > 0.0, "{t}");
        let r = &u["rotation_deg"][k];
        assert!(
            r["low"].as_f64().unwrap() < r["high"].as_f64().unwrap(),
            "{r}"
        );
    }
    let mut one = args.to_vec();
    one[12] = "1";
    let out = handeye(&one);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bootstrap needs at least 2"));
}

#[test]
fn hand_poses_in_metres_with_eye_poses_in_millimetres_calibrate_with_units() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, truth) = synth(dir.path(), 40);
    // The same hand poses in metres.
    let metres: String = std::fs::read_to_string(&hand)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|f| f.parse().unwrap()).collect();
            format!(
                "{} {} {} {} {} {} {} {}\n",
                v[0],
                v[1] / 1000.0,
                v[2] / 1000.0,
                v[3] / 1000.0,
                v[4],
                v[5],
                v[6],
                v[7]
            )
        })
        .collect();
    let hand_m = dir.path().join("hand_m.tum");
    std::fs::write(&hand_m, metres).unwrap();
    let json = dir.path().join("r.json");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            "--hand",
            hand_m.to_str().unwrap(),
            "--eye",
            &eye,
            "--truth",
            &truth,
            "--codebook",
            "100",
            "--quiet",
            "--out",
            json.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        ok(&args);
        let result: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        result["truth_errors"]["translation_abs"].as_f64().unwrap()
    };
    let with_units = run(&["--hand-units", "m", "--eye-units", "mm"]);
    let with_scale = run(&["--hand-scale", "1000"]);
    // Noise of 0.5 mm per eye pose: X within a few mm once the units agree.
    assert!(with_units < 3.0, "{with_units}");
    assert!((with_units - with_scale).abs() < 1e-9);
    // Without them the mismatch is found by the screw pitches, fixed, and named.
    let out = handeye(&[
        "calibrate",
        "--hand",
        hand_m.to_str().unwrap(),
        "--eye",
        &eye,
        "--truth",
        &truth,
        "--codebook",
        "100",
        "--out",
        json.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("multiplied by 1000") && stderr.contains("--hand-units m --eye-units mm"),
        "{stderr}"
    );
    let result: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(
        (result["truth_errors"]["translation_abs"].as_f64().unwrap() - with_units).abs() < 1e-6
    );
    // Given, the mismatch is only warned about and X is nonsense (or the filter rejects almost
    // everything).
    let mixed = handeye(&[
        "calibrate",
        "--hand",
        hand_m.to_str().unwrap(),
        "--eye",
        &eye,
        "--truth",
        &truth,
        "--quiet",
        "--hand-scale",
        "1",
        "--eye-scale",
        "1.0000001",
        "--no-consistency",
        "--out",
        json.to_str().unwrap(),
    ]);
    if mixed.status.success() {
        let result: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert!(result["truth_errors"]["translation_abs"].as_f64().unwrap() > 10.0);
    }
}

#[test]
fn a_samples_file_gives_both_streams() {
    let dir = tempfile::tempdir().unwrap();
    let samples = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/formats/easy_handeye2_samples.yaml");
    let json = dir.path().join("r.json");
    let out = handeye(&[
        "calibrate",
        "--samples",
        samples.to_str().unwrap(),
        "--codebook",
        "3",
        "--theta-t",
        "0",
        "--out",
        json.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("read 3 hand poses") && stderr.contains("3 eye poses"),
        "{stderr}"
    );
    let given_twice = handeye(&[
        "calibrate",
        "--samples",
        samples.to_str().unwrap(),
        "--hand",
        "x",
    ]);
    assert!(!given_twice.status.success());
}

#[test]
fn time_offset_auto_is_reported_and_written() {
    let s = handeye::synth::synthesize_streams(
        &Default::default(),
        &handeye::synth::StreamConfig {
            offset_s: 0.04,
            ..Default::default()
        },
    );
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, stream: &handeye::pose::PoseStream| {
        let times: Vec<f64> = stream.poses.iter().map(|p| p.time.unwrap()).collect();
        let poses: Vec<_> = stream.poses.iter().map(|p| p.pose).collect();
        let path = dir.path().join(name);
        std::fs::write(
            &path,
            handeye::report::tum_text(&times, &poses, "synthetic").unwrap(),
        )
        .unwrap();
        path.to_str().unwrap().to_string()
    };
    let (hand, eye) = (write("hand.tum", &s.hand), write("eye.tum", &s.eye));
    let json = dir.path().join("r.json");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            "--hand",
            &hand,
            "--eye",
            &eye,
            "--codebook",
            "100",
            "--movements",
            "10",
            "--repetitions",
            "2",
            "--out",
            json.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = handeye(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let result: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        (String::from_utf8_lossy(&out.stderr).into_owned(), result)
    };
    let (stderr, result) = run(&["--time-offset", "auto"]);
    let offset = result["time_offset_s"].as_f64().unwrap();
    assert!((offset - 0.04).abs() < 2e-3, "{offset}");
    assert!(stderr.contains("time offset: +0.04"), "{stderr}");
    let (_, result) = run(&["--time-offset", "0.04"]);
    assert_eq!(result["time_offset_s"].as_f64(), Some(0.04));
    // Unasked, streams on two clocks are aligned all the same; asked for none, they are not.
    let (stderr, result) = run(&[]);
    let offset = result["time_offset_s"].as_f64().unwrap();
    assert!((offset - 0.04).abs() < 2e-3, "{offset}");
    assert!(stderr.contains("stamped at different times"), "{stderr}");
    let (_, result) = run(&["--time-offset", "0"]);
    assert_eq!(result["time_offset_s"].as_f64(), Some(0.0));
    let bad = handeye(&[
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--time-offset",
        "soon",
    ]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("give `auto` or a number of seconds"));
}

#[test]
fn format_is_forced_by_name_and_unknown_names_list_the_formats() {
    let kitti = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats/kitti.txt");
    // The eye file: the same rotations, other translations (the same file twice is refused).
    let dir = tempfile::tempdir().unwrap();
    let shifted: String = std::fs::read_to_string(&kitti)
        .unwrap()
        .lines()
        .map(|line| {
            let fields: Vec<String> = line
                .split_whitespace()
                .enumerate()
                .map(|(k, f)| match (k, f.parse::<f64>()) {
                    (3 | 7 | 11, Ok(v)) => format!("{}", v + 0.5),
                    _ => f.to_string(),
                })
                .collect();
            fields.join(" ") + "\n"
        })
        .collect();
    let eye = dir.path().join("kitti_eye.txt");
    std::fs::write(&eye, shifted).unwrap();
    let (kitti, eye) = (kitti.to_str().unwrap(), eye.to_str().unwrap());
    let base = ["calibrate", "--hand", kitti, "--eye", eye, "--theta-t", "0"];
    let forced = handeye(
        &[
            &base[..],
            &["--codebook", "2", "--format", "matrix", "--quiet"],
        ]
        .concat(),
    );
    assert!(
        forced.status.success(),
        "{}",
        String::from_utf8_lossy(&forced.stderr)
    );
    let wrong = handeye(&[&base[..], &["--format", "nope"]].concat());
    let stderr = String::from_utf8_lossy(&wrong.stderr);
    assert!(
        stderr.contains(
            "the formats are tum, csv, table, matrix, opencv, moveit, easy-handeye, visp"
        ),
        "{stderr}"
    );
}

#[test]
fn a_real_like_recording_needs_no_flags_but_the_time_offset() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&[
        "synth",
        "--real-like",
        "--out",
        out,
        "--duration",
        "20",
        "--seed",
        "4",
    ]);
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_data/tracker_camera");
    for folder in [dir.path(), bundled.as_path()] {
        let file = |name: &str| folder.join(name).to_str().unwrap().to_string();
        let result = dir.path().join("result.json");
        ok(&[
            "calibrate",
            "--hand",
            &file("hand.csv"),
            "--eye",
            &file("eye.csv"),
            "--time-offset",
            "auto",
            "--truth",
            &file("truth.json"),
            "--codebook",
            "200",
            "--out",
            result.to_str().unwrap(),
        ]);
        let json: Value = serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
        // The truth says the unit its numbers are in: metres, like the recording.
        let truth: Value =
            serde_json::from_str(&std::fs::read_to_string(file("truth.json")).unwrap()).unwrap();
        assert_eq!(truth["units"]["translation"], "m", "{folder:?}");
        assert_eq!(
            json["conventions"]["eye_poses"], "target_from_camera",
            "{folder:?}"
        );
        assert_eq!(json["conventions"]["hand_poses"], "base_from_gripper");
        assert_eq!(json["units"]["translation"], "m");
        let offset = json["time_offset_s"].as_f64().unwrap();
        assert!((offset - 0.12).abs() < 0.01, "{folder:?}: {offset}");
        let truth = &json["truth_errors"];
        assert!(
            truth["translation_abs"].as_f64().unwrap() < 0.002,
            "{folder:?}: {truth}"
        );
        assert!(
            truth["rotation_angle_deg"].as_f64().unwrap() < 0.2,
            "{folder:?}: {truth}"
        );
        assert_ne!(json["verdict"]["level"], "wrong");
    }
    // Limits named before anything is made.
    for (flag, value) in [
        ("--duration", "1e9"),
        ("--clock-offset", "5"),
        ("--gaps", "100000"),
    ] {
        let out = handeye(&["synth", "--real-like", "--out", out, flag, value]);
        assert_eq!(out.status.code(), Some(1));
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(flag),
            "{flag}"
        );
        // Refused, it leaves no folder behind.
        let fresh = dir.path().join("never");
        let refused = handeye(&[
            "synth",
            "--real-like",
            flag,
            value,
            "--out",
            fresh.to_str().unwrap(),
        ]);
        assert_eq!(refused.status.code(), Some(1));
        assert!(!fresh.exists(), "{flag}: {fresh:?} was made");
    }
}

#[test]
fn a_table_in_which_every_method_failed_exits_with_an_error() {
    // Pure translations: no rotation passes θt, and temporal order's motions are all parallel.
    let dir = tempfile::tempdir().unwrap();
    let text: String = (0..12)
        .map(|i| {
            format!(
                "{i} {} {} {} 0 0 0 1\n",
                i as f64,
                (i * i) as f64 * 0.3,
                i % 3
            )
        })
        .collect();
    let (hand, eye) = (dir.path().join("hand.tum"), dir.path().join("eye.tum"));
    std::fs::write(&hand, &text).unwrap();
    // Other translations: the same file twice is refused before any method runs.
    let eye_text: String = (0..12)
        .map(|i| format!("{i} {} {} 1 0 0 0 1\n", 2.0 * i as f64, i % 4))
        .collect();
    std::fs::write(&eye, eye_text).unwrap();
    let (hand, eye) = (hand.to_str().unwrap(), eye.to_str().unwrap());
    for json in [false, true] {
        let mut args = vec!["table", "--hand", hand, "--eye", eye, "--quiet"];
        if json {
            args.push("--json");
        }
        let out = handeye(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("every method failed"), "{stderr}");
        // The table (or its JSON) is still printed, naming each failure.
        let stdout = String::from_utf8_lossy(&out.stdout);
        let failures = if json {
            stdout.matches("\"error\"").count()
        } else {
            stdout.matches("failed:").count()
        };
        assert_eq!(failures, 4, "{stdout}");
    }
}

#[test]
fn two_outputs_naming_one_file_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 30);
    let result = dir.path().join("r.json");
    let same = dir.path().join(".").join("r.json");
    let calibrate = [
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--quiet",
        "--out",
        result.to_str().unwrap(),
        "--session",
        same.to_str().unwrap(),
    ];
    let csv = dir.path().join("x.csv");
    let sweep = [
        "sweep",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--quiet",
        "--codebook",
        "10:20:10",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        csv.to_str().unwrap(),
    ];
    for (args, flags) in [
        (&calibrate[..], "--out and --session"),
        (&sweep[..], "--out and --plot"),
    ] {
        let out = handeye(args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(&format!("{flags} both name")) && stderr.contains("give each its own"),
            "{stderr}"
        );
    }
    assert!(!result.exists() && !csv.exists());
}

/// The window's flags; a build without the window refuses `gui` before reading them.
#[cfg(feature = "gui")]
#[test]
fn following_needs_both_files() {
    let out = handeye(&["gui", "--follow"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--hand") && stderr.contains("--eye"),
        "{stderr}"
    );
}

#[test]
fn a_scale_that_is_not_a_positive_factor_is_refused_as_usage() {
    for value in ["0", "-1", "inf", "nan", "1e308", "1e-320", "x"] {
        for flag in ["--hand-scale", "--eye-scale"] {
            let out = handeye(&["calibrate", "--hand", "h", "--eye", "e", flag, value]);
            assert_eq!(out.status.code(), Some(2), "{flag} {value}");
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(
                stderr.contains(flag) && stderr.contains("a scale is a positive factor"),
                "{stderr}"
            );
        }
    }
    // The edges are accepted (the files are then missing: an error, not a usage error).
    let out = handeye(&[
        "calibrate",
        "--hand",
        "h",
        "--eye",
        "e",
        "--hand-scale",
        "1e9",
    ]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn every_calibrate_flag_reaches_its_parameter() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 60);
    let out = dir.path().join("r.json");
    let run = |flags: &[&str]| -> Value {
        let mut args = vec![
            "calibrate",
            "--hand",
            &hand,
            "--eye",
            &eye,
            "--quiet",
            "--movements",
            "5",
            "--repetitions",
            "2",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(flags);
        ok(&args);
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
    };
    let defaults = run(&[]);
    let p = &defaults["parameters"];
    assert_eq!(p["eval"]["movements"], 5);
    assert_eq!(p["eval"]["repetitions"], 2);
    // Each flag moves its own field away from the default, and only that field.
    let cases: [(&[&str], &str, Value); 20] = [
        (&["--theta-t", "12.5"], "/theta_t_deg", 12.5.into()),
        (&["--codebook", "77"], "/codebook", 77.into()),
        (
            &["--select", "exhaustive", "--pairs", "40"],
            "/pairs",
            40.into(),
        ),
        (&["--select", "all"], "/select", "all".into()),
        (
            &["--select", "exhaustive", "--dedup"],
            "/dedup",
            true.into(),
        ),
        (&["--axes", "hand"], "/axes", "hand".into()),
        (&["--solver", "park"], "/solver", "park".into()),
        (&["--metric", "axial"], "/metric", "axial".into()),
        (&["--seed", "9"], "/seed", 9.into()),
        (
            &["--lbg-threshold", "0.002"],
            "/lbg/threshold",
            0.002.into(),
        ),
        (&["--lbg-all-points"], "/lbg/coarse_threshold", Value::Null),
        (
            &["--lbg-all-points"],
            "/lbg/summary_bins_per_cell",
            Value::Null,
        ),
        (&["--max-gap", "0.5"], "/max_gap_s", 0.5.into()),
        (&["--no-consistency"], "/consistency/enabled", false.into()),
        (
            &["--max-angle-gap", "2"],
            "/consistency/max_angle_gap_deg",
            2.0.into(),
        ),
        (
            &["--max-pitch-gap", "3"],
            "/consistency/max_pitch_gap",
            3.0.into(),
        ),
        (&["--robust"], "/robust/enabled", true.into()),
        (&["--refine"], "/refine", true.into()),
        (&["--no-frame-fit"], "/frame_fit", false.into()),
        (&["--bootstrap", "20"], "/bootstrap", 20.into()),
    ];
    for (flags, pointer, expected) in cases {
        let json = run(flags);
        let got = json["parameters"].pointer(pointer).unwrap();
        assert_eq!(*got, expected, "{flags:?}");
        assert_ne!(p.pointer(pointer).unwrap(), got, "{flags:?} is the default");
    }
    let json = run(&["--robust", "--inlier-rotation", "1.5"]);
    assert_eq!(json["parameters"]["robust"]["rotation_threshold_deg"], 1.5);
    let json = run(&["--time-offset", "0.01"]);
    assert_ne!(json["parameters"]["time_offset"], p["time_offset"]);
    assert_eq!(json["time_offset_s"], 0.01);
    // --every thins the frames the calibration sees.
    assert_eq!(defaults["counts"]["frames"], 60, "{}", defaults["counts"]);
    let json = run(&["--every", "2"]);
    assert_eq!(json["counts"]["frames"], 30, "{}", json["counts"]);
}

/// `--export` writes X for robots beside the JSON: the same X, in metres, between the frames
/// named; a bad format, file or frame name fails before any pose is read; a file that is not
/// an export of handeye's is not replaced.
#[test]
fn calibrate_exports_x_for_robots() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 40);
    let (out, urdf) = (dir.path().join("r.json"), dir.path().join("joint.urdf"));
    let base = [
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--codebook",
        "100",
        "--quiet",
    ];
    let urdf_arg = format!("urdf:{}", urdf.display());
    let printed = ok(&[
        &base[..],
        &[
            "--out",
            out.to_str().unwrap(),
            "--export",
            &urdf_arg,
            "--export",
            "moveit",
            "--parent-frame",
            "tool0",
            "--child-frame",
            "camera_link",
        ],
    ]
    .concat());
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(json["units"]["translation"], "mm");
    let x = matrix(&json["gripper_from_camera"]);
    // With --quiet, stdout is the printed export alone: a TransformStamped in metres.
    let doc = yaml_rust2::YamlLoader::load_from_str(&printed)
        .unwrap()
        .remove(0);
    assert_eq!(
        doc["header"]["frame_id"].as_str(),
        Some("tool0"),
        "{printed}"
    );
    assert_eq!(doc["child_frame_id"].as_str(), Some("camera_link"));
    let t = &doc["transform"]["translation"];
    for (k, axis) in [(3, "x"), (7, "y"), (11, "z")] {
        let metres = t[axis].as_f64().unwrap();
        assert!(
            (metres * 1e3 - x[k]).abs() < 1e-9,
            "{axis}: {metres} m, {} mm",
            x[k]
        );
    }
    let joint = std::fs::read_to_string(&urdf).unwrap();
    assert!(joint.contains("<parent link=\"tool0\"/>"), "{joint}");
    // Writing it again replaces handeye's own export.
    ok(&[&base[..], &["--export", urdf_arg.as_str()]].concat());
    // Another file of that name is not replaced.
    let notes = dir.path().join("notes.txt");
    std::fs::write(&notes, "my notes").unwrap();
    let notes_arg = format!("opencv:{}", notes.display());
    let failed = handeye(&[&base[..], &["--export", notes_arg.as_str()]].concat());
    assert!(!failed.status.success());
    let error = String::from_utf8_lossy(&failed.stderr);
    assert!(
        error.contains("notes.txt") && error.contains("not a"),
        "{error}"
    );
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "my notes");
    // Mistakes are named before the (missing) poses are read.
    for (args, expected) in [
        (
            &["--export", "rviz"][..],
            "not a format: one of ros2-static",
        ),
        (&["--export", "urdf:"][..], "no file name after the colon"),
        (
            &["--export", "urdf", "--parent-frame", "tool 0"][..],
            "--parent-frame: invalid parameter: the parent frame \"tool 0\"",
        ),
    ] {
        let missing = [
            "calibrate",
            "--hand",
            "no-such-hand.csv",
            "--eye",
            "no-such-eye.csv",
        ];
        let failed = handeye(&[&missing[..], args].concat());
        assert!(!failed.status.success(), "{args:?}");
        let error = String::from_utf8_lossy(&failed.stderr);
        assert!(error.contains(expected), "{args:?}: {error}");
        assert!(!error.contains("no-such-hand"), "{args:?}: {error}");
    }
    // The default parent is known once the setup is: here gripper, which the child cannot be.
    let same = handeye(&[&base[..], &["--export", "urdf", "--child-frame", "gripper"]].concat());
    assert!(!same.status.success());
    let error = String::from_utf8_lossy(&same.stderr);
    assert!(error.contains("both \"gripper\""), "{error}");
}

/// Two printed exports would run into one another; an X the verdict doubts or rejects is said on
/// stderr even with --quiet, since a robot will move by it.
#[test]
fn exports_print_alone_and_a_bad_verdict_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 40);
    let base = ["calibrate", "--hand", &hand, "--eye", &eye, "--quiet"];
    let two = [&base[..], &["--export", "moveit", "--export", "urdf"]].concat();
    let failed = handeye(&two);
    assert!(!failed.status.success());
    let error = String::from_utf8_lossy(&failed.stderr);
    assert!(
        error.contains("more than one --export without a file"),
        "{error}"
    );
    // The hand poses declared in metres though they are in mm: the verdict is wrong.
    let wrong = [&base[..], &["--hand-units", "m", "--export", "moveit"]].concat();
    let out = handeye(&wrong);
    assert!(out.status.success());
    let error = String::from_utf8_lossy(&out.stderr);
    assert!(
        error.contains("warning: exporting X for a robot with verdict: wrong"),
        "{error}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("child_frame_id"));
}

/// A printed export without --quiet still has standard output to itself, the summary going to
/// standard error; frame names need an export; a ROS file of unknown unit is refused before
/// anything is computed.
#[test]
fn a_printed_export_owns_standard_output() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 40);
    let base = [
        "calibrate",
        "--hand",
        &hand,
        "--eye",
        &eye,
        "--codebook",
        "100",
    ];
    let out = handeye(&[&base[..], &["--export", "ros2-static"]].concat());
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    assert!(lines[1].starts_with("ros2 run tf2_ros static_transform_publisher"));
    assert!(String::from_utf8_lossy(&out.stderr).contains("verdict:"));
    let lonely = handeye(&[&base[..], &["--parent-frame", "tool0"]].concat());
    assert_eq!(lonely.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&lonely.stderr).contains("--export"));
    // Scaled so far that no unit fits: metres cannot be written.
    let scaled = [
        "--hand-scale",
        "1000",
        "--eye-scale",
        "1000",
        "--export",
        "urdf",
    ];
    let unknown = handeye(&[&base[..], &scaled[..]].concat());
    assert!(!unknown.status.success());
    let error = String::from_utf8_lossy(&unknown.stderr);
    assert!(
        error.contains("urdf files hold metres") && error.contains("--hand-units"),
        "{error}"
    );
    assert!(
        !error.contains("verdict"),
        "computed before refusing: {error}"
    );
}

fn bag_fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/bags")
        .join(name)
        .to_str()
        .unwrap()
        .to_string()
}

#[test]
fn a_ros2_bag_calibrates_to_its_truth_names_its_frames_and_reopens_as_a_session() {
    let dir = tempfile::tempdir().unwrap();
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(bag_fixture("source/truth.json")).unwrap())
            .unwrap();
    let mut expected = matrix(&truth["gripper_from_camera"]);
    // The truth is in mm, a bag in metres: the translation column scales.
    for k in [3, 7, 11] {
        expected[k] /= 1000.0;
    }
    for (bag, eye) in [
        ("robot_mcap", ["--eye-tf", "camera_optical_frame:target"]),
        ("robot_sqlite", ["--eye-topic", "/aruco/pose"]),
    ] {
        let out = dir.path().join(format!("{bag}.json"));
        let session = dir.path().join(format!("{bag}.session.json"));
        let bag = bag_fixture(bag);
        let printed = ok(&[
            "calibrate",
            "--bag",
            &bag,
            "--hand-tf",
            "base_link:tool0",
            eye[0],
            eye[1],
            "--out",
            out.to_str().unwrap(),
            "--session",
            session.to_str().unwrap(),
            "--export",
            "ros2-static",
            "-q",
        ]);
        // X's frames are the bag's: the flange the hand was read to and the camera's frame.
        assert!(
            printed.contains("--frame-id tool0 --child-frame-id camera_optical_frame"),
            "{printed}"
        );
        let result: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        let x = matrix(&result["gripper_from_camera"]);
        for (got, want) in x.iter().zip(&expected) {
            assert!((got - want).abs() < 1e-9, "{got} against {want}");
        }
        // Metres are declared by the bag, not guessed.
        let summary = String::from_utf8(
            handeye(&["calibrate", "--session", session.to_str().unwrap()]).stderr,
        )
        .unwrap();
        assert!(summary.contains("opened session"), "{summary}");
        let reopened = ok(&["calibrate", "--session", session.to_str().unwrap()]);
        assert!(reopened.contains("gripper_from_camera"), "{reopened}");
        let saved: Value =
            serde_json::from_str(&std::fs::read_to_string(&session).unwrap()).unwrap();
        assert_eq!(saved["reading"]["declared_unit"], "m");
        assert_eq!(
            saved["reading"]["bag"]["hand"]["tf"]["child"], "tool0",
            "{saved}"
        );
    }
}

#[test]
fn bag_info_lists_topics_and_frame_pairs_and_a_command_that_runs() {
    let bag = bag_fixture("robot_mcap");
    let info = ok(&["bag", "info", &bag]);
    for expected in [
        "mcap, 1 file",
        "421 messages over 2.40 s",
        "/aruco/pose",
        "geometry_msgs/msg/PoseStamped",
        "25.0 Hz  pose",
        "link_6 → tool0",
        "static",
        "base_link → link_3",
    ] {
        assert!(info.contains(expected), "{expected:?} missing from\n{info}");
    }
    let command = info
        .lines()
        .find_map(|l| l.trim().strip_prefix("handeye "))
        .unwrap();
    let args: Vec<&str> = command.split_whitespace().collect();
    assert_eq!(
        args,
        [
            "calibrate",
            "--bag",
            &bag,
            "--hand-tf",
            "base_link:tool0",
            "--eye-topic",
            "/aruco/pose"
        ]
    );
    assert!(ok(&args).contains("gripper_from_camera"));
    // A bag without its stream flags, and stream flags without a bag, are usage errors.
    let out = handeye(&["calibrate", "--bag", &bag, "--hand-tf", "base_link:tool0"]);
    assert_eq!(out.status.code(), Some(1));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--eye-tf PARENT:CHILD or --eye-topic"), "{e}");
    let out = handeye(&["calibrate", "--hand-tf", "a:b", "--eye-topic", "/x"]);
    assert_eq!(out.status.code(), Some(2));
    let out = handeye(&[
        "calibrate",
        "--bag",
        &bag,
        "--hand-tf",
        "tool0",
        "--eye-topic",
        "/x",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("PARENT:CHILD"), "{e}");
}

#[test]
fn a_bag_in_step_keeps_every_frame_with_the_time_offset_auto_and_refuses_unit_flags() {
    let dir = tempfile::tempdir().unwrap();
    let bag = bag_fixture("robot_mcap");
    let out = dir.path().join("r.json");
    // A relative topic name is the root namespace's, as ROS resolves it.
    ok(&[
        "calibrate",
        "--bag",
        &bag,
        "--hand-tf",
        "base_link:tool0",
        "--eye-topic",
        "aruco/pose",
        "--time-offset",
        "auto",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    let result: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    // The stamps are in step: no offset fits better than none, so none is taken.
    assert_eq!(
        result["time_offset_s"].as_f64(),
        Some(0.0),
        "{}",
        result["time_offset_s"]
    );
    assert_eq!(result["time_alignment"]["offset_s"].as_f64(), Some(0.0));
    // Lengths from a bag are metres: a unit flag would turn them into something else.
    let refused = handeye(&[
        "calibrate",
        "--bag",
        &bag,
        "--hand-tf",
        "base_link:tool0",
        "--eye-topic",
        "/aruco/pose",
        "--hand-units",
        "mm",
    ]);
    assert_eq!(refused.status.code(), Some(2));
}

#[test]
fn streams_on_two_clocks_are_aligned_unless_the_offset_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_data/tracker_camera");
    let file = |name: &str| bundled.join(name).to_str().unwrap().to_string();
    let result = dir.path().join("result.json");
    let run = |extra: &[&str]| {
        let (hand, eye, truth) = (file("hand.csv"), file("eye.csv"), file("truth.json"));
        let mut args: Vec<String> = ["calibrate", "--codebook", "200", "--truth", &truth]
            .into_iter()
            .chain(["--hand", &hand, "--eye", &eye])
            .chain(["--out", result.to_str().unwrap()])
            .map(String::from)
            .collect();
        args.extend(extra.iter().map(|a| a.to_string()));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = handeye(&args);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{stderr}");
        let json: Value = serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
        (stderr, json)
    };
    // A tracker at 100 Hz and a camera at 30 Hz, 0.12 s apart: estimated without being asked,
    // and said so.
    let (stderr, json) = run(&[]);
    assert!(
        stderr.contains("stamped at different times (two clocks, or two rates): their offset was"),
        "{stderr}"
    );
    let offset = json["time_offset_s"].as_f64().unwrap();
    assert!((offset - 0.12).abs() < 0.01, "{offset}");
    // Measured 0.6 mm and 0.09° from the truth (7.3 mm and 1.41° paired as recorded).
    let gt = &json["truth_errors"];
    assert!(gt["rotation_angle_deg"].as_f64().unwrap() < 0.3, "{gt}");
    // Given, the offset is the user's: here none.
    let (stderr, json) = run(&["--time-offset", "0"]);
    assert!(!stderr.contains("stamped at different times"), "{stderr}");
    assert_eq!(
        json["time_offset_s"].as_f64(),
        Some(0.0),
        "{}",
        json["time_offset_s"]
    );
    assert!(json["truth_errors"]["rotation_angle_deg"].as_f64().unwrap() > 0.5);
}

#[test]
fn an_offset_given_for_poses_paired_by_index_is_said_to_shift_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye, _) = synth(dir.path(), 40);
    // The same poses without their timestamps: seven columns a line.
    let strip = |path: &str, name: &str| {
        let text: String = std::fs::read_to_string(path)
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split_whitespace().skip(1).collect::<Vec<_>>().join(" ") + "\n")
            .collect();
        let out = dir.path().join(name);
        std::fs::write(&out, text).unwrap();
        out.to_str().unwrap().to_string()
    };
    let (hand, eye) = (strip(&hand, "hand.txt"), strip(&eye, "eye.txt"));
    let json = dir.path().join("r.json");
    let out = handeye(&[
        "calibrate",
        "--time-offset",
        "0.5",
        "--out",
        json.to_str().unwrap(),
        "--hand",
        &hand,
        "--eye",
        &eye,
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("the time offset of 0.5 s shifts nothing: the poses are paired by index"),
        "{stderr}"
    );
    assert!(!stderr.contains("added to the eye timestamps"), "{stderr}");
    let result: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(
        result["time_offset_s"].is_null(),
        "{}",
        result["time_offset_s"]
    );
}

/// Built without the window, `gui` says why instead of being an unknown command.
#[cfg(not(feature = "gui"))]
#[test]
fn gui_without_the_window_says_how_to_get_it() {
    let out = handeye(&["gui", "--hand", "hand.csv"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("built without its window"), "{stderr}");
}
