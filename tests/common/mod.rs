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
