//! Helpers shared by the integration tests that read the shared real recordings or write
//! synthetic recordings to streams.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use handeye::pose::{Format, PoseStream, ReadOptions, Role, StampedPose};
use handeye::{Config, evaluate::EvalConfig};

/// The default configuration with a quick evaluation (ten movements, one repetition).
pub fn quick() -> Config {
    Config {
        eval: EvalConfig {
            movements: 10,
            repetitions: 1,
            ..EvalConfig::default()
        },
        ..Config::default()
    }
}

/// The shared ETH recordings, or `None` (with the reason printed) when they are not there; with
/// `HANDEYE_REQUIRE_REAL_DATA=1` their absence fails the test instead.
pub fn eth() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/real/eth");
    if dir.is_dir() {
        return Some(dir);
    }
    let why = format!(
        "{} is not there (a clone without the shared data)",
        dir.display()
    );
    assert!(
        std::env::var("HANDEYE_REQUIRE_REAL_DATA").as_deref() != Ok("1"),
        "HANDEYE_REQUIRE_REAL_DATA=1 but {why}"
    );
    eprintln!("skipped: {why}");
    None
}

/// One file of poses read as the given role.
pub fn read(path: &Path, role: Role) -> PoseStream {
    handeye::pose::read_poses_with(
        path,
        &ReadOptions {
            role: Some(role),
            ..ReadOptions::default()
        },
    )
    .unwrap()
}

/// A stream of poses at the given times, as a TUM file would give it.
pub fn stream(poses: Vec<nalgebra::Isometry3<f64>>, times: &[f64], name: &str) -> PoseStream {
    PoseStream {
        path: PathBuf::from(name),
        format: Format::Tum,
        poses: poses
            .into_iter()
            .zip(times)
            .enumerate()
            .map(|(k, (pose, &time))| StampedPose {
                time: Some(time),
                pose,
                line: k + 1,
                key: None,
            })
            .collect(),
        warnings: Vec::new(),
    }
}

/// A named pipe in `dir` that a thread fills with pose lines for as long as it is read: a
/// stream of valid text that never ends. `None` where `mkfifo` is missing.
pub fn endless_text(dir: &Path) -> Option<PathBuf> {
    let path = dir.join("endless.txt");
    let made = std::process::Command::new("mkfifo")
        .arg(&path)
        .status()
        .ok()?;
    if !made.success() {
        return None;
    }
    let writer = path.clone();
    std::thread::spawn(move || {
        use std::io::Write as _;
        let Ok(mut pipe) = std::fs::OpenOptions::new().write(true).open(&writer) else {
            return;
        };
        let lines = "0 0 0 0 0 0 0 1\n".repeat(4096);
        // Ends when the reader closes its end (the write fails with a broken pipe).
        while pipe.write_all(lines.as_bytes()).is_ok() {}
    });
    Some(path)
}
