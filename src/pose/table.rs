//! CSV with a header naming the columns, in any order, comma or whitespace separated: a time
//! (`t`, `time`, `timestamp`, `stamp`, `%time`), a translation (`x y z` or `tx ty tz`) and one
//! rotation: a quaternion (`qx qy qz qw`, any order), a rotation vector (`rx ry rz`, radians) or
//! Euler angles (`roll pitch yaw`, about x, y and z, in the order and unit the options state).
//! Other columns are ignored, with a warning naming them.

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::text::{
    AngleUnit, QuatOrder, ReadOptions, StampedPose, data_lines, parse_error, rotation_vector,
    shorten, unit_quaternion,
};
use crate::error::Result;

/// Column names every table layout knows.
const POSE_COLUMNS: [&str; 20] = [
    "t",
    "time",
    "timestamp",
    "stamp",
    "x",
    "y",
    "z",
    "tx",
    "ty",
    "tz",
    "qx",
    "qy",
    "qz",
    "qw",
    "rx",
    "ry",
    "rz",
    "roll",
    "pitch",
    "yaw",
];

/// The header's names for a message: those of pose columns, the others only counted, because
/// a file that is no pose file (named by a session from elsewhere) is nobody's business.
fn known_names(names: &[String]) -> String {
    let known: Vec<&str> = names
        .iter()
        .map(String::as_str)
        .filter(|n| POSE_COLUMNS.contains(n))
        .collect();
    let others = names.len() - known.len();
    match (known.is_empty(), others) {
        (true, _) => format!("{others} columns, none of them a pose column"),
        (false, 0) => shorten(&known.join(", ")),
        (false, _) => format!("{} and {others} other columns", shorten(&known.join(", "))),
    }
}

/// The rotation columns found.
enum Rotation {
    Quaternion([usize; 4]),
    Vector([usize; 3]),
    Euler([usize; 3]),
}

fn split(line: &str) -> Vec<&str> {
    if line.contains(',') {
        line.split(',').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// Reads a table; returns the poses and warnings about ignored columns.
pub(crate) fn parse(
    text: &str,
    path: &Path,
    options: &ReadOptions,
) -> Result<(Vec<StampedPose>, Vec<String>)> {
    let mut lines = data_lines(text);
    let Some((header_line, header)) = lines.next() else {
        return Ok((Vec::new(), Vec::new()));
    };
    let names: Vec<String> = split(header)
        .iter()
        .map(|n| {
            n.trim_matches(|c| c == '"' || c == '\'')
                .to_ascii_lowercase()
        })
        .collect();
    let find = |candidates: &[&str]| {
        candidates
            .iter()
            .find_map(|c| names.iter().position(|n| n == c))
    };
    let column = |a: &str, b: &str| find(&[a, b]);
    let time = find(&["t", "time", "timestamp", "stamp", "%time", "time_s"]);
    let translation = match (column("x", "tx"), column("y", "ty"), column("z", "tz")) {
        (Some(x), Some(y), Some(z)) => [x, y, z],
        _ => {
            return Err(parse_error(
                path,
                header_line,
                format!(
                    "the header ({}) has no translation columns: name them x y z or tx ty tz",
                    known_names(&names)
                ),
            ));
        }
    };
    let quaternion = [find(&["qx"]), find(&["qy"]), find(&["qz"]), find(&["qw"])];
    let vector = [find(&["rx"]), find(&["ry"]), find(&["rz"])];
    let angles = [find(&["roll"]), find(&["pitch"]), find(&["yaw"])];
    let rotation = if let [Some(a), Some(b), Some(c), Some(d)] = quaternion {
        Rotation::Quaternion([a, b, c, d])
    } else if let [Some(a), Some(b), Some(c)] = vector {
        Rotation::Vector([a, b, c])
    } else if let [Some(a), Some(b), Some(c)] = angles {
        Rotation::Euler([a, b, c])
    } else {
        return Err(parse_error(
            path,
            header_line,
            format!(
                "the header ({}) has no rotation columns: name them qx qy qz qw (quaternion), \
                 rx ry rz (rotation vector, radians) or roll pitch yaw (Euler angles, see \
                 --euler-order and --angles)",
                known_names(&names)
            ),
        ));
    };
    let used: Vec<usize> = time
        .into_iter()
        .chain(translation)
        .chain(match &rotation {
            Rotation::Quaternion(c) => c.to_vec(),
            Rotation::Vector(c) | Rotation::Euler(c) => c.to_vec(),
        })
        .collect();
    let ignored: Vec<&str> = names
        .iter()
        .enumerate()
        .filter(|(k, _)| !used.contains(k))
        .map(|(_, n)| n.as_str())
        .collect();
    let mut warnings = Vec::new();
    if !ignored.is_empty() {
        warnings.push(format!(
            "{}: columns ignored: {}",
            path.display(),
            shorten(&ignored.join(", "))
        ));
    }
    let mut poses = Vec::new();
    // The largest Euler angle and its line: the angle unit is the easiest flag to get wrong,
    // and the numbers tell degrees from radians in most recordings.
    let mut largest_angle = (0.0f64, 0usize);
    for (line, content) in lines {
        let fields = split(content);
        if fields.len() != names.len() {
            return Err(parse_error(
                path,
                line,
                format!(
                    "this row has {} fields but the header names {}",
                    fields.len(),
                    names.len()
                ),
            ));
        }
        let value = |k: usize| -> Result<f64> {
            let field = fields.get(k).copied().unwrap_or_default();
            let name = names.get(k).map_or("?", String::as_str);
            field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    parse_error(
                        path,
                        line,
                        format!(
                            "`{}` in column {} is not a finite number",
                            shorten(field),
                            shorten(name)
                        ),
                    )
                })
        };
        let [x, y, z] = translation;
        let t = Translation3::new(value(x)?, value(y)?, value(z)?);
        let r = match rotation {
            Rotation::Quaternion([qx, qy, qz, qw]) => unit_quaternion(
                Quaternion::new(value(qw)?, value(qx)?, value(qy)?, value(qz)?),
                path,
                line,
                QuatOrder::Xyzw,
            )?,
            Rotation::Vector([a, b, c]) => {
                rotation_vector(Vector3::new(value(a)?, value(b)?, value(c)?))
                    .map_err(|message| parse_error(path, line, message))?
            }
            Rotation::Euler([roll, pitch, yaw]) => {
                let angles = [value(roll)?, value(pitch)?, value(yaw)?];
                // Beyond this, sine and cosine of the angle are rounding noise.
                if let Some(huge) = angles.iter().find(|a| a.abs() > MAX_EULER_ANGLE) {
                    return Err(parse_error(
                        path,
                        line,
                        format!(
                            "the Euler angle {} is beyond ±{MAX_EULER_ANGLE:e} (degrees or \
                             radians): it is no angle; check the column",
                            crate::numeric::short_number(*huge)
                        ),
                    ));
                }
                for angle in angles {
                    if angle.abs() > largest_angle.0 {
                        largest_angle = (angle.abs(), line);
                    }
                }
                euler(angles, options.euler_order, options.angle_unit)
            }
        };
        super::text::room_for_another(poses.len(), path, line)?;
        poses.push(StampedPose {
            time: time.map(value).transpose()?,
            pose: Isometry3::from_parts(t, r),
            line,
            key: None,
        });
    }
    if let Rotation::Euler(_) = rotation {
        let (largest, line) = largest_angle;
        let turn = std::f64::consts::TAU + 1e-6;
        match options.angle_unit {
            AngleUnit::Radians if largest > turn => warnings.push(format!(
                "{}:{line}: an Euler angle of {} is more than a full turn in radians: the angles \
                 look like degrees; pass --angles deg",
                path.display(),
                crate::numeric::fixed(largest, 2)
            )),
            AngleUnit::Degrees
                if poses.len() >= MIN_POSES_FOR_UNIT_HINT
                    && largest > 0.0
                    && largest <= std::f64::consts::PI + 1e-6 =>
            {
                warnings.push(format!(
                    "{}: every Euler angle is within ±π (the largest {} at line {line}), read as \
                     degrees: if they are radians, pass --angles rad",
                    path.display(),
                    crate::numeric::fixed(largest, 4)
                ));
            }
            _ => {}
        }
    }
    Ok((poses, warnings))
}

/// The largest Euler angle read, in the file's unit (a thousand turns in radians).
const MAX_EULER_ANGLE: f64 = 1e6;

/// Poses from which Euler angles all within ±π suggest radians read as degrees: a recording
/// this long that turns less than 3.2° about every axis is unusual.
const MIN_POSES_FOR_UNIT_HINT: usize = 10;

/// The rotation of Euler angles about x, y and z, composed in `order` (leftmost factor first:
/// `zyx` is Rz Ry Rx).
pub fn euler(angles: [f64; 3], order: [u8; 3], unit: AngleUnit) -> UnitQuaternion<f64> {
    let [roll, pitch, yaw] = match unit {
        AngleUnit::Degrees => angles.map(f64::to_radians),
        AngleUnit::Radians => angles,
    };
    order
        .iter()
        .map(|axis| match axis {
            b'x' => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll),
            b'y' => UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch),
            _ => UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        })
        .fold(UnitQuaternion::identity(), |product, factor| {
            product * factor
        })
}
