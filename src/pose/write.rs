//! Writers for every format the readers take, so that recordings can be converted between
//! tools (`handeye convert`) and every reader is tested against what its writer produced.
//! Numbers are written so that they read back bit for bit.

use std::fmt::Write as _;

use nalgebra::Isometry3;

use super::text::{Format, StampedPose};
use crate::error::{Error, Result};

/// A number that reads back exactly: plain decimals in the usual range, exponent form beyond
/// it (Rust's `{}` would write 1e-300 with three hundred zeros).
fn number(v: f64) -> String {
    let magnitude = v.abs();
    if v == 0.0 || (1e-5..1e15).contains(&magnitude) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn numbers(values: &[f64], separator: &str) -> String {
    values
        .iter()
        .map(|&v| number(v))
        .collect::<Vec<_>>()
        .join(separator)
}

/// The translation and the quaternion `x y z w` of a pose.
fn translation_quaternion(pose: &Isometry3<f64>) -> [f64; 7] {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    [t.x, t.y, t.z, q.i, q.j, q.k, q.w]
}

/// The 16 numbers of the pose's 4×4 matrix, row by row.
fn rows(pose: &Isometry3<f64>) -> [f64; 16] {
    let m = pose.to_homogeneous();
    std::array::from_fn(|k| m[(k / 4, k % 4)])
}

/// The timestamps of all poses, or none; a stream with only some is refused.
fn times(poses: &[StampedPose]) -> Result<Option<Vec<f64>>> {
    let times: Vec<f64> = poses.iter().filter_map(|p| p.time).collect();
    match times.len() {
        0 => Ok(None),
        n if n == poses.len() => Ok(Some(times)),
        n => Err(Error::InvalidParameter(format!(
            "{n} of {} poses have timestamps: a file needs them on all poses or none",
            poses.len()
        ))),
    }
}

/// Writes one stream in a format that holds one stream per file. Timestamps are kept by the
/// line formats (TUM, CSV, table, matrix) and dropped by ViSP, which has none. Formats that
/// hold both streams are written with [`write_samples`].
pub fn write_poses(format: Format, poses: &[StampedPose]) -> Result<String> {
    let times = times(poses)?;
    let timed = times.is_some();
    let mut out = String::new();
    // The line formats: an optional header, then one line of numbers per pose.
    let header = |with: &str, without: &str, rest: &str| {
        format!("{}{rest}\n", if timed { with } else { without })
    };
    let lines = match format {
        Format::Tum => Some((header("# timestamp ", "# ", "tx ty tz qx qy qz qw"), " ")),
        Format::Csv => Some((String::new(), ",")),
        Format::Table => Some((header("time,", "", "x,y,z,qx,qy,qz,qw"), ",")),
        Format::Matrix => Some((
            header("# timestamp, then ", "# ", "the 4x4 matrix row by row"),
            " ",
        )),
        _ => None,
    };
    if let Some((header, separator)) = lines {
        out.push_str(&header);
        for (k, p) in poses.iter().enumerate() {
            let mut values: Vec<f64> = times
                .as_ref()
                .and_then(|t| t.get(k).copied())
                .into_iter()
                .collect();
            if format == Format::Matrix {
                values.extend(rows(&p.pose));
            } else {
                values.extend(translation_quaternion(&p.pose));
            }
            out.push_str(&numbers(&values, separator));
            out.push('\n');
        }
        return Ok(out);
    }
    match format {
        Format::Visp => {
            for (k, p) in poses.iter().enumerate() {
                if k > 0 {
                    out.push_str("---\n");
                }
                let t = p.pose.translation.vector;
                let u = p.pose.rotation.scaled_axis();
                out.push_str("rows: 6\ncols: 1\ndata:\n");
                for v in [t.x, t.y, t.z, u.x, u.y, u.z] {
                    let _ = writeln!(out, "  - [{}]", number(v));
                }
            }
        }
        _ => {
            return Err(Error::InvalidParameter(format!(
                "a {} file holds both hand and eye poses: write both streams into it",
                format.name()
            )));
        }
    }
    Ok(out)
}

/// Writes paired hand and eye poses into one file of a format that holds both (OpenCV
/// `T1_k`/`T2_k`, MoveIt samples, easy_handeye2 samples).
pub fn write_samples(
    format: Format,
    hand: &[Isometry3<f64>],
    eye: &[Isometry3<f64>],
) -> Result<String> {
    if hand.len() != eye.len() {
        return Err(Error::InvalidParameter(format!(
            "{} hand poses and {} eye poses: a samples file pairs them one to one",
            hand.len(),
            eye.len()
        )));
    }
    let mut out = String::new();
    match format {
        Format::Opencv => {
            let _ = writeln!(out, "%YAML:1.0\nframeCount: {}", hand.len());
            for (k, (h, e)) in hand.iter().zip(eye).enumerate() {
                for (name, pose) in [("T1", h), ("T2", e)] {
                    let _ = writeln!(
                        out,
                        "{name}_{k}: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [ {} ]",
                        numbers(&rows(pose), ", ")
                    );
                }
            }
        }
        Format::Moveit => {
            for (h, e) in hand.iter().zip(eye) {
                let _ = writeln!(
                    out,
                    "- effector_wrt_world: [{}]\n  object_wrt_sensor: [{}]",
                    numbers(&rows(h), ", "),
                    numbers(&rows(e), ", ")
                );
            }
        }
        Format::EasyHandeye => {
            out.push_str("samples:\n");
            for (h, e) in hand.iter().zip(eye) {
                for (first, name, pose) in [(true, "robot", h), (false, "tracking", e)] {
                    let [x, y, z, qx, qy, qz, qw] = translation_quaternion(pose).map(number);
                    let lead = if first { "  - " } else { "    " };
                    let _ = writeln!(
                        out,
                        "{lead}{name}:\n      translation: {{x: {x}, y: {y}, z: {z}}}\n      \
                         rotation: {{x: {qx}, y: {qy}, z: {qz}, w: {qw}}}"
                    );
                }
            }
        }
        _ => {
            return Err(Error::InvalidParameter(format!(
                "a {} file holds one stream: write the hand and eye poses to two files",
                format.name()
            )));
        }
    }
    Ok(out)
}
