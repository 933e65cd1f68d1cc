//! The entry points shared by the fuzz targets under `fuzz/` and the regression tests that
//! replay what they found: arbitrary bytes through a pose, truth or session reader, with the
//! checks that turn "silently produced nonsense" into a finding.

use std::path::Path;

use crate::pose::{
    AngleUnit, Format, QuatOrder, ReadOptions, Role, parse_poses_with, text_from_bytes,
};

/// Parses `data` as `format` (or detects it) for both roles and with both quaternion orders and
/// angle units. Panics only when a reader broke its contract: a pose that is not finite, a
/// rotation that is not unit, times out of order, fewer than 3 poses, or an error without a
/// line number inside the file.
pub fn parse_any(data: &[u8], format: Option<Format>) {
    let path = Path::new("fuzz-input");
    let Ok(text) = text_from_bytes(data.to_vec(), path) else {
        return;
    };
    // YAML counts a lone carriage return as a line break too (old Mac files).
    let lines = 1 + text.matches('\n').count() + text.matches('\r').count();
    for role in [Role::Hand, Role::Eye] {
        for (quat_order, angle_unit) in [
            (QuatOrder::Xyzw, AngleUnit::Degrees),
            (QuatOrder::Wxyz, AngleUnit::Radians),
        ] {
            let options = ReadOptions {
                format,
                role: Some(role),
                quat_order,
                angle_unit,
                ..ReadOptions::default()
            };
            match parse_poses_with(&text, path, &options) {
                Ok(stream) => check_stream(&stream.poses),
                Err(crate::error::Error::Parse { line, .. }) => {
                    assert!(
                        line <= lines + 1,
                        "error line {line} beyond the {lines} lines"
                    );
                }
                Err(_) => {}
            }
        }
    }
}

fn check_stream(poses: &[crate::pose::StampedPose]) {
    assert!(
        poses.len() >= 3,
        "a stream of {} poses was accepted",
        poses.len()
    );
    for p in poses {
        let t = p.pose.translation.vector;
        assert!(
            t.iter().all(|v| v.is_finite()),
            "non-finite translation {t:?}"
        );
        let q = p.pose.rotation.quaternion();
        assert!(
            (q.norm() - 1.0).abs() < 1e-9,
            "rotation of norm {}",
            q.norm()
        );
        assert!(p.time.is_none_or(f64::is_finite), "non-finite time");
    }
    let times: Vec<f64> = poses.iter().filter_map(|p| p.time).collect();
    assert!(
        times.windows(2).all(|w| w[0] < w[1]),
        "times not strictly increasing"
    );
}

/// Parses `data` as a ground-truth (or result) JSON for both setups. Panics when an accepted
/// transform is not rigid.
pub fn parse_truth_any(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for setup in [crate::pose::Setup::EyeInHand, crate::pose::Setup::EyeToHand] {
        if let Ok(x) = crate::pose::parse_truth(text, Path::new("fuzz-truth.json"), setup) {
            let t = x.translation.vector;
            assert!(
                t.iter().all(|v| v.is_finite()),
                "non-finite translation {t:?}"
            );
            let q = x.rotation.quaternion();
            assert!(
                (q.norm() - 1.0).abs() < 1e-9,
                "rotation of norm {}",
                q.norm()
            );
        }
    }
}

/// Parses `data` as a session file and, when it is one, checks its inputs (which do not
/// exist) and writes it back to text: none of it may panic.
pub fn parse_session_any(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(session) = crate::session::Session::from_json(text, Path::new("fuzz.session.json")) {
        let _ = session.x();
        let _ = session.to_json();
        for check in session.check_inputs(None) {
            let _ = check.message();
        }
    }
}

/// Numbers of any finite magnitude as poses through the whole pipeline: `data` as
/// little-endian f64s, six per pose (translation, rotation vector), poses alternately hand and
/// eye, read as tables, made ready (units, detection, pairing) and calibrated by every method
/// with a small configuration. Nothing may panic, and nothing may hang (the fuzzer's timeout).
pub fn calibrate_numbers(data: &[u8]) {
    let values: Vec<f64> = data
        .chunks_exact(8)
        .filter_map(|c| <[u8; 8]>::try_from(c).ok())
        .map(f64::from_le_bytes)
        .filter(|v| v.is_finite())
        .collect();
    let (mut hand, mut eye) = (
        String::from("t,x,y,z,rx,ry,rz\n"),
        String::from("t,x,y,z,rx,ry,rz\n"),
    );
    for (k, pose) in values.chunks_exact(6).enumerate() {
        let line = format!(
            "{},{}\n",
            k / 2,
            pose.iter()
                .map(|v| format!("{v:e}"))
                .collect::<Vec<_>>()
                .join(",")
        );
        if k % 2 == 0 {
            hand.push_str(&line);
        } else {
            eye.push_str(&line);
        }
    }
    let read = |text: &str, role: Role| {
        let options = ReadOptions {
            role: Some(role),
            ..ReadOptions::default()
        };
        parse_poses_with(text, Path::new("fuzz-numbers.csv"), &options)
    };
    let (Ok(hand), Ok(eye)) = (read(&hand, Role::Hand), read(&eye, Role::Eye)) else {
        return;
    };
    let mut config = crate::Config {
        codebook: 8,
        ..crate::Config::default()
    };
    config.eval.movements = 10;
    config.eval.repetitions = 2;
    let how = crate::recording::Interpretation {
        declared: Default::default(),
        mode: crate::detect::Mode::Auto,
        declared_unit: None,
        fix_units: true,
        every: 1,
    };
    let Ok(recording) = crate::recording::prepare(hand, eye, &config, &how) else {
        return;
    };
    for method in crate::select::Method::ALL {
        let calibrated = (config.selecting(method).checked()).and_then(|config| {
            crate::pipeline::calibrate(&recording.pairing.frames, &config, None)
        });
        if let Ok(calibration) = calibrated {
            let t = calibration.x.translation.vector;
            assert!(t.iter().all(|v| v.is_finite()), "non-finite X {t:?}");
            let _ = crate::verdict::judge(&recording, &calibration);
        }
    }
}
