//! docs/ERRORS.md is the catalogue of every error a user can see. Each entry there
//! (`### \`id\``, then `> words of the message`) has a case here that provokes the error and
//! checks that the message carries those words, and every case here has its entry there.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

mod common;

use handeye::pose::{Format, ReadOptions, Role, parse_poses_with, read_poses};
use handeye::select::Method;
use handeye::synth::{SynthConfig, synthesize};
use handeye::{Config, pipeline};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The message of reading `text` as `format` (detected when `None`) for the hand.
fn parse(text: &str, format: Option<Format>) -> String {
    let options = ReadOptions {
        format,
        role: Some(Role::Hand),
        ..ReadOptions::default()
    };
    match parse_poses_with(text, Path::new("poses.txt"), &options) {
        Ok(_) => panic!("{text:?} was read"),
        Err(e) => e.to_string(),
    }
}

/// stderr of the binary run in `dir`.
fn cli(args: &[&str], dir: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_handeye"))
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Five motions that all rotate about z: nothing fixes X's translation along it.
fn motions_about_one_axis() -> Vec<handeye::motion::MotionPair> {
    let x = Isometry3::from_parts(Translation3::new(1.0, 2.0, 3.0), UnitQuaternion::identity());
    (1..6)
        .map(|k| {
            let a = Isometry3::from_parts(
                Translation3::new(k as f64, 0.0, 0.0),
                UnitQuaternion::from_scaled_axis(Vector3::z() * 0.3 * k as f64),
            );
            handeye::motion::MotionPair {
                frames: (0, k),
                gripper_j_from_gripper_i: a,
                camera_j_from_camera_i: x.inverse() * a * x,
            }
        })
        .collect()
}

fn recording(dir: &Path, frames: usize) {
    let out = Command::new(env!("CARGO_BIN_EXE_handeye"))
        .args(["synth", "--out", ".", "--frames", &frames.to_string()])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(out.status.success());
}

fn calibrate(frames: &handeye::pose::Frames, config: &Config, method: Method) -> String {
    let checked = config.selecting(method).checked();
    match checked.and_then(|config| pipeline::calibrate(frames, &config, None)) {
        Ok(_) => panic!("calibrated"),
        Err(e) => e.to_string(),
    }
}

fn synthetic(frames: usize) -> handeye::pose::Frames {
    synthesize(&SynthConfig {
        frames,
        ..SynthConfig::default()
    })
    .frames
}

fn invalid(config: Config) -> String {
    config.validate().unwrap_err().to_string()
}

const TUM: &str = "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n";

/// An MCAP file of `count` PoseStamped messages on `/pose`, of the type name and encoding
/// given, CDR little endian as ROS 2 writes them, and `others` further topics without
/// messages.
fn write_mcap(path: &Path, type_name: &str, encoding: &str, count: u32, others: usize) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut writer = mcap::Writer::new(file).unwrap();
    let schema = writer.add_schema(type_name, "ros2msg", b"").unwrap();
    let channel = writer
        .add_channel(schema, "/pose", encoding, &Default::default())
        .unwrap();
    for k in 0..others {
        writer
            .add_channel(
                schema,
                &format!("/other_{k}"),
                encoding,
                &Default::default(),
            )
            .unwrap();
    }
    for k in 0..count {
        let mut data = vec![0u8, 1, 0, 0];
        data.extend((1_700_000_000 + k as i32).to_le_bytes());
        data.extend(0u32.to_le_bytes());
        data.extend(4u32.to_le_bytes());
        data.extend(b"cam\0");
        for v in [0.1 * k as f64, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0] {
            data.extend(v.to_le_bytes());
        }
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: k,
            log_time: u64::from(k),
            publish_time: u64::from(k),
        };
        writer.write_to_known_channel(&header, &data).unwrap();
    }
    writer.finish().unwrap();
}

/// Provokes one error in a scratch directory and returns its message.
type Case = Box<dyn Fn(&Path) -> String>;

fn cases() -> BTreeMap<&'static str, Case> {
    let mut cases: BTreeMap<&'static str, Case> = BTreeMap::new();
    let mut add = |id: &'static str, case: Case| {
        assert!(cases.insert(id, case).is_none(), "{id} twice");
    };
    add(
        "read/cannot-read",
        Box::new(|d| {
            read_poses(&d.join("missing.tum"), None)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "read/too-large",
        Box::new(|d| {
            let path = d.join("huge.tum");
            std::fs::File::create(&path)
                .unwrap()
                .set_len(600 << 20)
                .unwrap();
            read_poses(&path, None).unwrap_err().to_string()
        }),
    );
    add(
        "read/never-ends",
        Box::new(|d| match common::endless_text(d) {
            Some(endless) => read_poses(&endless, None).unwrap_err().to_string(),
            None => panic!("read/never-ends needs mkfifo to make a stream that never ends"),
        }),
    );
    add(
        "read/not-utf8",
        Box::new(|d| {
            let path = d.join("latin1.tum");
            std::fs::write(&path, b"# caf\xe9\n").unwrap();
            read_poses(&path, None).unwrap_err().to_string()
        }),
    );
    add(
        "read/long-line",
        Box::new(|_| parse(&"1".repeat(2 << 20), None)),
    );
    add(
        "read/too-many-poses",
        Box::new(|_| parse(&"1 0 0 0 0 0 0 1\n".repeat(1_000_002), None)),
    );
    add("read/unknown-format", Box::new(|_| parse("1 2 3\n", None)));
    add(
        "read/too-few-poses",
        Box::new(|_| parse("0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n", None)),
    );
    add(
        "read/holds-both",
        Box::new(|_| {
            let options = ReadOptions {
                format: Some(Format::Moveit),
                ..ReadOptions::default()
            };
            parse_poses_with("- {}\n", Path::new("samples.yaml"), &options)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "line/field-count",
        Box::new(|_| parse("0 0 0 0 0 1\n", Some(Format::Tum))),
    );
    add(
        "line/columns-change",
        Box::new(|_| parse("0 0 0 0 0 0 0 1\n0 0 0 0 0 0 1\n", Some(Format::Tum))),
    );
    add(
        "line/not-a-number",
        Box::new(|_| parse("0 0 zero 0 0 0 0 1\n", Some(Format::Tum))),
    );
    add(
        "line/not-finite",
        Box::new(|_| parse("0 0 inf 0 0 0 0 1\n", Some(Format::Tum))),
    );
    add(
        "line/quaternion-norm",
        Box::new(|_| parse("0 0 0 0 0 0 0 2\n", Some(Format::Tum))),
    );
    add(
        "matrix/count",
        Box::new(|_| parse(&format!("{}\n", "0 ".repeat(14)), Some(Format::Matrix))),
    );
    add(
        "matrix/last-row",
        Box::new(|_| parse("1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1\n", Some(Format::Matrix))),
    );
    add(
        "matrix/not-a-rotation",
        Box::new(|_| parse("2 0 0 0 0 1 0 0 0 0 1 0\n", Some(Format::Matrix))),
    );
    add(
        "table/no-translation",
        Box::new(|_| {
            parse(
                "time,a,b,c,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n",
                Some(Format::Table),
            )
        }),
    );
    add(
        "table/no-rotation",
        Box::new(|_| parse("time,x,y,z\n0,0,0,0\n", Some(Format::Table))),
    );
    add(
        "table/row-width",
        Box::new(|_| parse("x,y,z,qx,qy,qz,qw\n0,0,0,0,0,1\n", Some(Format::Table))),
    );
    add(
        "table/not-finite",
        Box::new(|_| parse("x,y,z,qx,qy,qz,qw\n0,a,0,0,0,0,1\n", Some(Format::Table))),
    );
    add(
        "yaml/invalid",
        Box::new(|_| parse("a: [1, 2\n", Some(Format::Visp))),
    );
    add(
        "yaml/too-deep",
        Box::new(|_| parse(&format!("{}1\n", "- ".repeat(100)), Some(Format::Visp))),
    );
    add(
        "yaml/alias",
        Box::new(|_| parse("a: &a [1]\nb: *a\n", Some(Format::Visp))),
    );
    add(
        "yaml/too-large",
        Box::new(|_| parse(&"# padding\n".repeat(7_000_000), Some(Format::Visp))),
    );
    add(
        "opencv/not-a-mapping",
        Box::new(|_| parse("%YAML:1.0\n- 1\n- 2\n", Some(Format::Opencv))),
    );
    add(
        "opencv/not-numbers",
        Box::new(|_| {
            parse(
                "%YAML:1.0\nT1_0: !!opencv-matrix\n   rows: 4\n   cols: 4\n   data: [a, b]\n",
                Some(Format::Opencv),
            )
        }),
    );
    add(
        "samples/not-a-list",
        Box::new(|_| parse("robot: 1\n", Some(Format::EasyHandeye))),
    );
    add(
        "moveit/no-matrix",
        Box::new(|_| parse("- effector_wrt_world: [1, 2]\n", Some(Format::Moveit))),
    );
    add(
        "easy-handeye/fields",
        Box::new(|_| {
            parse(
                "- robot: {translation: {x: 1}}\n",
                Some(Format::EasyHandeye),
            )
        }),
    );
    add(
        "visp/six-numbers",
        Box::new(|_| parse("rows: 6\ncols: 1\ndata: [1, 2, 3]\n", Some(Format::Visp))),
    );
    add(
        "visp/ambiguous-directory",
        Box::new(|d| {
            let dir = d.join("visp");
            std::fs::create_dir(&dir).unwrap();
            for name in ["a_1.yaml", "b_1.yaml"] {
                std::fs::write(dir.join(name), "data: [0, 0, 0, 0, 0, 0]\n").unwrap();
            }
            read_poses(&dir, None).unwrap_err().to_string()
        }),
    );
    add(
        "pair/length-mismatch",
        Box::new(|d| {
            std::fs::write(d.join("hand.txt"), "0 0 0 0 0 0 1\n".repeat(4)).unwrap();
            std::fs::write(d.join("eye.txt"), "0 0 0 0 0 0 1\n".repeat(3)).unwrap();
            cli(&["calibrate", "--hand", "hand.txt", "--eye", "eye.txt"], d)
        }),
    );
    add(
        "pair/mixed-timestamps",
        Box::new(|d| {
            std::fs::write(d.join("hand.txt"), TUM).unwrap();
            std::fs::write(d.join("eye.txt"), "0 0 0 0 0 0 1\n".repeat(4)).unwrap();
            cli(&["calibrate", "--hand", "hand.txt", "--eye", "eye.txt"], d)
        }),
    );
    add(
        "pair/no-overlap",
        Box::new(|d| {
            std::fs::write(d.join("hand.txt"), TUM).unwrap();
            let later = "10 0 0 0 0 0 0 1\n11 0 0 0 0 0 0 1\n12 0 0 0 0 0 0 1\n13 0 0 0 0 0 0 1\n";
            std::fs::write(d.join("eye.txt"), later).unwrap();
            cli(&["calibrate", "--hand", "hand.txt", "--eye", "eye.txt"], d)
        }),
    );
    add(
        "pair/time-offset",
        Box::new(|d| {
            std::fs::write(d.join("hand.txt"), TUM).unwrap();
            std::fs::write(d.join("eye.txt"), TUM).unwrap();
            let args = ["calibrate", "--hand", "hand.txt", "--eye", "eye.txt"];
            cli(&[&args[..], &["--time-offset", "auto"]].concat(), d)
        }),
    );
    add(
        "motions/too-many-frames",
        Box::new(|_| {
            calibrate(
                &synthetic(pipeline::MAX_FRAMES + 1),
                &Config::default(),
                Method::Vq,
            )
        }),
    );
    add(
        "motions/too-few",
        Box::new(|_| {
            let config = Config {
                theta_t_deg: 89.9,
                ..Config::default()
            };
            calibrate(&synthetic(20), &config, Method::Vq)
        }),
    );
    add(
        "exhaustive/too-many-pairs",
        Box::new(|_| {
            let config = Config {
                theta_t_deg: 0.0,
                ..Config::default()
            };
            calibrate(&synthetic(500), &config, Method::Exhaustive)
        }),
    );
    add(
        "solve/degenerate",
        Box::new(|_| {
            // Every rotation about one axis: nothing fixes X's translation along it.
            let motions = motions_about_one_axis();
            handeye::solve::solve(handeye::solve::Solver::Daniilidis, &motions)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "robust/no-pair",
        Box::new(|_| {
            // Every axis the same: no two motions make a hypothesis.
            let motions = motions_about_one_axis();
            let noise = handeye::solve::robust::Noise {
                rotation: 0.001,
                translation: 0.001,
            };
            handeye::solve::robust::ransac(
                handeye::solve::Solver::Daniilidis,
                &motions,
                &handeye::solve::robust::RobustConfig::default(),
                noise,
                1,
            )
            .unwrap_err()
            .to_string()
        }),
    );
    add(
        "params/theta-t",
        Box::new(|_| {
            invalid(Config {
                theta_t_deg: 95.0,
                ..Config::default()
            })
        }),
    );
    add(
        "params/codebook",
        Box::new(|_| {
            invalid(Config {
                codebook: 1,
                ..Config::default()
            })
        }),
    );
    add(
        "params/bootstrap",
        Box::new(|_| {
            invalid(Config {
                bootstrap: 1,
                ..Config::default()
            })
        }),
    );
    add(
        "params/positive",
        Box::new(|_| {
            let mut config = Config::default();
            config.consistency.max_angle_gap_deg = Some(-1.0);
            invalid(config)
        }),
    );
    add(
        "params/max-gap",
        Box::new(|_| {
            invalid(Config {
                max_gap_s: Some(-1.0),
                ..Config::default()
            })
        }),
    );
    add(
        "truth/no-transform",
        Box::new(|d| {
            std::fs::write(d.join("truth.json"), "{}").unwrap();
            handeye::pose::read_truth(&d.join("truth.json"), handeye::pose::Setup::EyeInHand)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "truth/other-setup",
        Box::new(|d| {
            let text =
                r#"{"gripper_from_camera": {"matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}"#;
            std::fs::write(d.join("truth.json"), text).unwrap();
            handeye::pose::read_truth(&d.join("truth.json"), handeye::pose::Setup::EyeToHand)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "truth/not-a-rotation",
        Box::new(|_| {
            let text =
                r#"{"gripper_from_camera": {"matrix": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}"#;
            handeye::pose::parse_truth(
                text,
                Path::new("truth.json"),
                handeye::pose::Setup::EyeInHand,
            )
            .unwrap_err()
            .to_string()
        }),
    );
    add(
        "session/not-a-session",
        Box::new(|_| {
            handeye::session::Session::from_json("{}", Path::new("s.json"))
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "session/newer",
        Box::new(|_| {
            handeye::session::Session::from_json(r#"{"handeye_session": 7}"#, Path::new("s.json"))
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "session/missing-input",
        Box::new(|d| {
            recording(d, 20);
            let args = [
                "calibrate",
                "--hand",
                "hand.tum",
                "--eye",
                "eye.tum",
                "--quiet",
            ];
            let out = Command::new(env!("CARGO_BIN_EXE_handeye"))
                .args([&args[..], &["--session", "s.json"]].concat())
                .current_dir(d)
                .output()
                .unwrap();
            assert!(out.status.success());
            std::fs::remove_file(d.join("eye.tum")).unwrap();
            cli(&["calibrate", "--session", "s.json"], d)
        }),
    );
    add(
        "output/input-file",
        Box::new(|d| {
            recording(d, 20);
            cli(
                &[
                    "calibrate",
                    "--hand",
                    "hand.tum",
                    "--eye",
                    "eye.tum",
                    "--out",
                    "hand.tum",
                ],
                d,
            )
        }),
    );
    add(
        "output/same-file",
        Box::new(|d| {
            recording(d, 20);
            cli(
                &[
                    "calibrate",
                    "--hand",
                    "hand.tum",
                    "--eye",
                    "eye.tum",
                    "--out",
                    "r.json",
                    "--session",
                    "./r.json",
                ],
                d,
            )
        }),
    );
    add(
        "table/all-failed",
        Box::new(|d| {
            // Pure translations: nothing passes θt and temporal order's axes are all parallel.
            let text: String = (0..12)
                .map(|i| format!("{i} {i} {} {} 0 0 0 1\n", i * i, i % 3))
                .collect();
            std::fs::write(d.join("hand.tum"), &text).unwrap();
            // Other translations: the same poses twice are refused before any method runs.
            let eye: String = (0..12)
                .map(|i| format!("{i} {} {} 1 0 0 0 1\n", 2 * i, i % 4))
                .collect();
            std::fs::write(d.join("eye.tum"), eye).unwrap();
            cli(
                &["table", "--hand", "hand.tum", "--eye", "eye.tum", "--quiet"],
                d,
            )
        }),
    );
    // The second hardening pass.
    add(
        "read/huge-translation",
        Box::new(|_| {
            parse(
                "0 0 0 0 0 0 0 1\n1 1e308 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n",
                None,
            )
        }),
    );
    add(
        "read/huge-timestamp",
        Box::new(|_| {
            parse(
                "0 0 0 0 0 0 0 1\n1e300 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n",
                None,
            )
        }),
    );
    add(
        "read/rotation-vector",
        Box::new(|_| parse("t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n1,0,0,0,1e7,0,0\n", None)),
    );
    add(
        "read/euler-angle",
        Box::new(|_| {
            parse(
                "t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n1,0,0,0,1e308,0,0\n",
                None,
            )
        }),
    );
    add(
        "read/scale",
        Box::new(|_| {
            let options = ReadOptions {
                role: Some(Role::Hand),
                scale: 0.0,
                ..ReadOptions::default()
            };
            parse_poses_with(TUM, Path::new("p.tum"), &options)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "read/euler-order",
        Box::new(|_| {
            let options = ReadOptions {
                role: Some(Role::Hand),
                euler_order: *b"zzx",
                ..ReadOptions::default()
            };
            parse_poses_with(TUM, Path::new("p.tum"), &options)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "yaml/unknown-layout",
        Box::new(|_| parse("samples:\n  - pose: [1, 2, 3]\n", None)),
    );
    add(
        "yaml/documents",
        Box::new(|_| {
            parse(
                "- effector_wrt_world: [1]\n---\n- effector_wrt_world: [1]\n",
                Some(Format::Moveit),
            )
        }),
    );
    let opencv = |names: &[&str]| -> String {
        let mut text = String::from("%YAML:1.0\n");
        for name in names {
            text.push_str(&format!(
                "{name}: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [ 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 ]\n"
            ));
        }
        text
    };
    let negative = opencv(&["T1_0", "T1_1", "T1_-5"]);
    add(
        "opencv/index",
        Box::new(move |_| parse(&negative, Some(Format::Opencv))),
    );
    let twice = opencv(&["T1_0", "T1_05", "T1_5"]);
    add(
        "opencv/same-index",
        Box::new(move |_| parse(&twice, Some(Format::Opencv))),
    );
    let visp = "rows: 6\ncols: 1\ndata: [0, 0, 0, 0, 0, 0]\n";
    add(
        "visp/no-files",
        Box::new(|d| read_poses(d, Some(Format::Visp)).unwrap_err().to_string()),
    );
    add(
        "visp/other-role",
        Box::new(move |d| {
            for k in 1..=3 {
                std::fs::write(d.join(format!("pose_fPe_{k}.yaml")), visp).unwrap();
            }
            let options = ReadOptions {
                role: Some(Role::Eye),
                ..ReadOptions::default()
            };
            handeye::pose::read_poses_with(d, &options)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "visp/same-number",
        Box::new(move |d| {
            for name in ["pose_fPe_4", "pose_fPe_05", "pose_fPe_5"] {
                std::fs::write(d.join(format!("{name}.yaml")), visp).unwrap();
            }
            read_poses(d, None).unwrap_err().to_string()
        }),
    );
    add(
        "visp/number-too-large",
        Box::new(move |d| {
            for name in [
                "pose_fPe_1",
                "pose_fPe_2",
                "pose_fPe_99999999999999999999999",
            ] {
                std::fs::write(d.join(format!("{name}.yaml")), visp).unwrap();
            }
            read_poses(d, None).unwrap_err().to_string()
        }),
    );
    add(
        "pair/same-poses",
        Box::new(|d| {
            recording(d, 20);
            cli(&["calibrate", "--hand", "hand.tum", "--eye", "hand.tum"], d)
        }),
    );
    add(
        "pair/inverted-poses",
        Box::new(|_| {
            let tum: String = (0..20)
                .map(|k| {
                    let half = 0.05 * k as f64;
                    format!("{k} {k} 1 0 0 0 {} {}\n", half.sin(), half.cos())
                })
                .collect();
            let hand = parse_poses_with(&tum, Path::new("h.tum"), &ReadOptions::default());
            let hand = hand.unwrap();
            let mut eye = hand.clone();
            eye.path = "e.tum".into();
            for p in &mut eye.poses {
                p.pose = p.pose.inverse();
            }
            handeye::pose::pair_streams(&hand, &eye, &handeye::pose::Conventions::default(), None)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "pair/time-units",
        Box::new(|_| {
            let tum = |scale: f64| -> String {
                (0..20)
                    .map(|k| format!("{} {k} 0 0 0 0 0 1\n", k as f64 * scale))
                    .collect()
            };
            let hand = parse_poses_with(&tum(1000.0), Path::new("h.tum"), &ReadOptions::default());
            let eye = parse_poses_with(&tum(1.0), Path::new("e.tum"), &ReadOptions::default());
            handeye::pose::pair_streams(
                &hand.unwrap(),
                &eye.unwrap(),
                &handeye::pose::Conventions::default(),
                None,
            )
            .unwrap_err()
            .to_string()
        }),
    );
    add(
        "pair/sparse-hand",
        Box::new(|_| {
            let hand = "0 0 0 0 0 0 0 1\n50 1 0 0 0 0 0 1\n100 2 0 0 0 0 0 1\n";
            let eye: String = (0..=1000)
                .map(|k| format!("{} {k} 0 0 0 0 0 1\n", k as f64 * 0.1))
                .collect();
            let hand = parse_poses_with(hand, Path::new("h.tum"), &ReadOptions::default());
            let eye = parse_poses_with(&eye, Path::new("e.tum"), &ReadOptions::default());
            handeye::pose::pair_streams(
                &hand.unwrap(),
                &eye.unwrap(),
                &handeye::pose::Conventions::default(),
                Some(1000.0),
            )
            .unwrap_err()
            .to_string()
        }),
    );
    add(
        "pair/rotations-disagree",
        Box::new(|d| {
            recording(d, 30);
            let still: String = std::fs::read_to_string(d.join("hand.tum"))
                .unwrap()
                .lines()
                .filter(|l| !l.starts_with('#'))
                .map(|l| {
                    let f: Vec<&str> = l.split_whitespace().collect();
                    format!("{} {} {} {} 0 0 0 1\n", f[0], f[1], f[2], f[3])
                })
                .collect();
            std::fs::write(d.join("still.tum"), still).unwrap();
            cli(&["calibrate", "--hand", "still.tum", "--eye", "eye.tum"], d)
        }),
    );
    add(
        "motions/inconsistent",
        Box::new(|_| {
            let mut config = Config::default();
            config.consistency.max_angle_gap_deg = Some(1e-300);
            calibrate(&synthetic(30), &config, Method::Vq)
        }),
    );
    add(
        "line/not-pose-data",
        Box::new(|_| parse("root:$6$hash:19000:0:99999:7:::\n", Some(Format::Tum))),
    );
    add(
        "session/too-large",
        Box::new(|_| {
            let text = format!("{{\"pad\": \"{}\"}}", " ".repeat(17 << 20));
            handeye::session::Session::from_json(&text, Path::new("s.json"))
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "sweep/codebook-one",
        Box::new(|d| {
            cli(
                &[
                    "sweep",
                    "--hand",
                    "h",
                    "--eye",
                    "e",
                    "--out",
                    "s.csv",
                    "--codebook",
                    "1:5",
                ],
                d,
            )
        }),
    );
    add(
        "synth/exists",
        Box::new(|d| {
            recording(d, 20);
            cli(&["synth", "--out", "."], d)
        }),
    );
    add(
        "output/plot-extension",
        Box::new(|d| {
            recording(d, 20);
            cli(
                &[
                    "sweep", "--hand", "hand.tum", "--eye", "eye.tum", "--out", "s.csv", "--plot",
                    "s.jpg",
                ],
                d,
            )
        }),
    );
    add(
        "truth/folder",
        Box::new(|d| {
            recording(d, 20);
            cli(
                &[
                    "calibrate",
                    "--hand",
                    "hand.tum",
                    "--eye",
                    "eye.tum",
                    "--truth",
                    ".",
                ],
                d,
            )
        }),
    );
    add(
        "truth/huge-translation",
        Box::new(|_| {
            let json = r#"{"gripper_from_camera": {"matrix": [[1,0,0,1e308],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}"#;
            handeye::pose::parse_truth(json, Path::new("t.json"), handeye::pose::Setup::EyeInHand)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "read/nul-bytes",
        Box::new(|d| {
            let path = d.join("utf16.csv");
            let bytes: Vec<u8> = "t,x,y,z\n"
                .encode_utf16()
                .flat_map(u16::to_be_bytes)
                .collect();
            std::fs::write(&path, bytes).unwrap();
            read_poses(&path, None).unwrap_err().to_string()
        }),
    );
    add(
        "params/lbg-coarse",
        Box::new(|_| {
            let mut config = Config::default();
            config.lbg.coarse_threshold = Some(-3.0);
            invalid(config)
        }),
    );
    add(
        "pair/too-few-paired",
        Box::new(|_| {
            let tum = |start: f64| -> String {
                (0..20)
                    .map(|k| format!("{} {k} 0 0 0 0 0 1\n", start + k as f64 * 0.1))
                    .collect()
            };
            let hand = parse_poses_with(&tum(0.0), Path::new("h.tum"), &ReadOptions::default());
            let eye = parse_poses_with(&tum(1.85), Path::new("e.tum"), &ReadOptions::default());
            handeye::pose::pair_streams(
                &hand.unwrap(),
                &eye.unwrap(),
                &handeye::pose::Conventions::default(),
                None,
            )
            .unwrap_err()
            .to_string()
        }),
    );
    add(
        "opencv/only-eye",
        Box::new(|_| {
            let mut text = String::from("%YAML:1.0\n");
            for k in 0..3 {
                text.push_str(&format!(
                    "T2_{k}: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [ 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 ]\n"
                ));
            }
            parse(&text, Some(Format::Opencv))
        }),
    );
    add(
        "pair/every",
        Box::new(|d| {
            recording(d, 20);
            cli(
                &[
                    "calibrate",
                    "--hand",
                    "hand.tum",
                    "--eye",
                    "eye.tum",
                    "--every",
                    "50",
                ],
                d,
            )
        }),
    );
    add(
        "params/codebook-limit",
        Box::new(|_| {
            invalid(Config {
                codebook: 100_001,
                ..Config::default()
            })
        }),
    );
    add(
        "params/pairs-limit",
        Box::new(|_| {
            invalid(Config {
                pairs: Some(100_001),
                ..Config::default()
            })
        }),
    );
    add(
        "params/bootstrap-limit",
        Box::new(|_| {
            invalid(Config {
                bootstrap: 1_000_000_000,
                ..Config::default()
            })
        }),
    );
    add(
        "params/evaluation-draws",
        Box::new(|_| {
            let mut config = Config::default();
            config.eval.movements = 1_000_000_000_000;
            invalid(config)
        }),
    );
    add(
        "params/lbg-threshold",
        Box::new(|_| {
            let mut config = Config::default();
            config.lbg.threshold = f64::NAN;
            invalid(config)
        }),
    );
    add(
        "params/lbg",
        Box::new(|_| {
            let mut config = Config::default();
            config.lbg.max_iterations = usize::MAX;
            invalid(config)
        }),
    );
    add(
        "params/time-offset",
        Box::new(|_| {
            invalid(Config {
                time_offset: handeye::config::TimeOffset::Seconds(1e308),
                ..Config::default()
            })
        }),
    );
    add(
        "params/hypotheses",
        Box::new(|_| {
            let mut config = Config::default();
            config.robust.max_hypotheses = usize::MAX;
            invalid(config)
        }),
    );
    add(
        "sweep/codebook-range",
        Box::new(|d| {
            cli(
                &[
                    "sweep",
                    "--hand",
                    "h",
                    "--eye",
                    "e",
                    "--out",
                    "s.csv",
                    "--codebook",
                    "2:18446744073709551615:1",
                ],
                d,
            )
        }),
    );
    add(
        "sweep/too-many-sizes",
        Box::new(|d| {
            cli(
                &[
                    "sweep",
                    "--hand",
                    "h",
                    "--eye",
                    "e",
                    "--out",
                    "s.csv",
                    "--codebook",
                    "2:100000:1",
                ],
                d,
            )
        }),
    );
    let write = |path: &Path| {
        handeye::report::write_atomic(path, b"{}")
            .unwrap_err()
            .to_string()
    };
    add("output/folder", Box::new(move |d| write(d)));
    add(
        "output/no-folder",
        Box::new(move |d| write(&d.join("missing/r.json"))),
    );
    add(
        "output/not-regular",
        Box::new(move |_| write(Path::new("/dev/null"))),
    );
    add(
        "output/read-only",
        Box::new(move |d| {
            let path = d.join("locked.json");
            std::fs::write(&path, "{}").unwrap();
            let mut permissions = std::fs::metadata(&path).unwrap().permissions();
            permissions.set_readonly(true);
            std::fs::set_permissions(&path, permissions).unwrap();
            write(&path)
        }),
    );
    add(
        "output/foreign",
        Box::new(move |d| {
            let path = d.join("poses.json");
            std::fs::write(&path, "[1, 2, 3]").unwrap();
            handeye::report::refuse_foreign(&path, handeye::report::OutputKind::Result)
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "output/dangling-link",
        Box::new(move |d| {
            let path = d.join("link.json");
            std::os::unix::fs::symlink(d.join("missing/result.json"), &path).unwrap();
            write(&path)
        }),
    );
    add(
        "output/cannot-write",
        Box::new(move |_| write(Path::new("/proc/handeye-result.json"))),
    );
    add(
        "session/not-utf8",
        Box::new(|_| {
            use std::os::unix::ffi::OsStrExt;
            let path = Path::new(std::ffi::OsStr::from_bytes(b"/tmp/hand-\xff.tum"));
            let inputs = [handeye::input::InputFile::from_bytes(
                handeye::input::InputRole::Hand,
                path,
                b"",
            )];
            let reading = handeye::session::SessionReading {
                hand: ReadOptions::default(),
                eye: ReadOptions::default(),
                every: 1,
                declared_unit: None,
                bag: None,
            };
            handeye::session::Session::new(&inputs, reading, &Config::default(), None)
                .to_json()
                .unwrap_err()
                .to_string()
        }),
    );
    add(
        "session/reading",
        Box::new(|_| {
            let reading = handeye::session::SessionReading {
                hand: ReadOptions {
                    scale: -1.0,
                    ..ReadOptions::default()
                },
                eye: ReadOptions::default(),
                every: 1,
                declared_unit: None,
                bag: None,
            };
            let session = handeye::session::Session::new(&[], reading, &Config::default(), None);
            handeye::session::Session::from_json(&session.to_json().unwrap(), Path::new("s.json"))
                .unwrap_err()
                .to_string()
        }),
    );
    // ROS 2 bags (tests/fixtures/bags, written by rosbags).
    let bags = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bags");
    let mcap = bags.join("robot_mcap");
    let tf = |parent: &str, child: &str| handeye::bag::Source::Tf {
        parent: parent.into(),
        child: child.into(),
    };
    let topic = |name: &str| handeye::bag::Source::Topic(name.into());
    let read = {
        let mcap = mcap.clone();
        move |hand: handeye::bag::Source, eye: handeye::bag::Source| {
            handeye::bag::Bag::open(&mcap)
                .unwrap()
                .read(&hand, &eye, &mut |_, _| {})
                .unwrap_err()
                .to_string()
        }
    };
    add(
        "bag/not-a-bag",
        Box::new(|d| {
            let path = d.join("poses.mcap");
            std::fs::write(&path, TUM).unwrap();
            handeye::bag::Bag::open(&path).unwrap_err().to_string()
        }),
    );
    add(
        "bag/empty-folder",
        Box::new(|d| handeye::bag::Bag::open(d).unwrap_err().to_string()),
    );
    add(
        "bag/compressed",
        Box::new(|d| {
            std::fs::write(
                d.join("metadata.yaml"),
                "rosbag2_bagfile_information:\n  compression_mode: FILE\n",
            )
            .unwrap();
            handeye::bag::Bag::open(d).unwrap_err().to_string()
        }),
    );
    {
        let mcap = mcap.clone();
        add(
            "bag/given-as-poses",
            Box::new(move |_| {
                handeye::input::InputText::read(&mcap)
                    .unwrap_err()
                    .to_string()
            }),
        );
    }
    {
        let mcap = mcap.clone();
        add(
            "bag/no-stream",
            Box::new(move |d| {
                let mcap = mcap.to_str().unwrap();
                cli(
                    &["calibrate", "--bag", mcap, "--hand-tf", "base_link:tool0"],
                    d,
                )
            }),
        );
    }
    // Streams the fixture cannot give, each with what it has.
    for (id, hand, eye) in [
        (
            "bag/no-frame",
            tf("base_link", "tool9"),
            topic("/aruco/pose"),
        ),
        (
            "bag/separate-trees",
            tf("base_link", "target"),
            topic("/aruco/pose"),
        ),
        (
            "bag/static-chain",
            tf("world", "base_link"),
            topic("/aruco/pose"),
        ),
        ("bag/no-topic", tf("base_link", "tool0"), topic("/nope")),
        (
            "bag/not-a-pose",
            tf("base_link", "tool0"),
            topic("/camera/image"),
        ),
        ("bag/tf-as-topic", tf("base_link", "tool0"), topic("/tf")),
    ] {
        let read = read.clone();
        add(id, Box::new(move |_| read(hand.clone(), eye.clone())));
    }
    add(
        "bag/two-parents",
        Box::new(|_| {
            let mut tree = handeye::bag::tf::TfTree::default();
            let pose = Isometry3::identity();
            tree.add("base", "tool0", 0.0, pose, false).unwrap();
            tree.add("odom", "tool0", 0.1, pose, false).unwrap();
            tree.lookup("base", "tool0").unwrap_err()
        }),
    );
    add(
        "bag/too-many-frames",
        Box::new(|_| {
            let mut tree = handeye::bag::tf::TfTree::default();
            let pose = Isometry3::identity();
            (0..=handeye::bag::tf::MAX_TF_FRAMES)
                .find_map(|k| tree.add("base", &format!("f{k}"), 0.0, pose, true).err())
                .unwrap()
        }),
    );
    add(
        "bag/too-many-transforms",
        Box::new(|_| {
            let mut tree = handeye::bag::tf::TfTree::default();
            let pose = Isometry3::identity();
            (0..=handeye::bag::tf::MAX_TF_SAMPLES)
                .find_map(|k| tree.add("base", "tool0", k as f64, pose, false).err())
                .unwrap()
        }),
    );
    // Small MCAP files of /pose: two poses, and five in ROS 1's encoding.
    let pose = "geometry_msgs/msg/PoseStamped";
    for (id, type_name, encoding, count, others) in [
        ("bag/too-few-poses", pose, "cdr", 2, 0),
        ("bag/not-cdr", "geometry_msgs/PoseStamped", "ros1", 5, 0),
        ("bag/too-many-topics", pose, "cdr", 3, 10_000),
        ("bag/topic-too-long", pose, "cdr", 1_000_001, 0),
    ] {
        add(
            id,
            Box::new(move |d| {
                let path = d.join("poses.mcap");
                write_mcap(&path, type_name, encoding, count, others);
                handeye::bag::Bag::open(&path)
                    .unwrap()
                    .read(&topic("/pose"), &topic("/pose"), &mut |_, _| {})
                    .unwrap_err()
                    .to_string()
            }),
        );
    }
    add(
        "cli/usage",
        Box::new(|d| cli(&["calibrate", "--hand", "h", "--eye", "e", "--bogus"], d)),
    );
    add("app/no-window", Box::new(|d| cli(&["gui"], d)));
    cases
}

/// `(id, words)` of every entry of docs/ERRORS.md.
fn catalogue() -> Vec<(String, String)> {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/ERRORS.md"))
            .unwrap();
    let mut entries = Vec::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        if let Some(id) = line.strip_prefix("### `").and_then(|l| l.strip_suffix('`')) {
            let words = lines
                .by_ref()
                .map(str::trim)
                .find(|l| !l.is_empty())
                .and_then(|l| l.strip_prefix("> "))
                .unwrap_or_else(|| panic!("{id}: no `> words` line after the heading"));
            entries.push((id.to_string(), words.to_string()));
        }
    }
    entries
}

#[test]
fn every_catalogued_error_is_provoked_and_says_what_the_catalogue_says() {
    let cases = cases();
    let entries = catalogue();
    let documented: Vec<&str> = entries.iter().map(|(id, _)| id.as_str()).collect();
    for id in cases.keys() {
        assert!(
            documented.contains(id),
            "{id} is tested but not in docs/ERRORS.md"
        );
    }
    for (id, words) in &entries {
        let case = cases
            .get(id.as_str())
            .unwrap_or_else(|| panic!("docs/ERRORS.md lists {id}, which no case provokes"));
        let dir = tempfile::tempdir().unwrap();
        let message = case(dir.path());
        // The catalogue quotes the message with `…` where file names and numbers vary.
        for part in words.split('…').map(str::trim).filter(|p| !p.is_empty()) {
            assert!(
                message.contains(part),
                "{id}: {part:?} is not in\n{message}"
            );
        }
    }
    assert!(entries.len() >= 50, "{} entries", entries.len());
}
