//! Readers for pose files: TUM trajectories and the same eight columns comma separated.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Files larger than this are refused rather than read into memory.
const MAX_FILE_BYTES: u64 = 512 * 1024 * 1024;
/// How far a quaternion's norm may stray from 1 before it is an error instead of being normalised.
const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// A pose file layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// `timestamp tx ty tz qx qy qz qw`, whitespace separated, `#` comments.
    Tum,
    /// The same columns comma separated, no header (ETH Zurich's hand_eye_calibration layout).
    Csv,
}

impl Format {
    /// Guesses the format from the first data line of a file.
    fn detect(line: &str) -> Option<Format> {
        if line.contains(',') {
            Some(Format::Csv)
        } else {
            let fields: Vec<&str> = line.split_whitespace().collect();
            let numeric = fields.iter().all(|f| f.parse::<f64>().is_ok());
            (numeric && (fields.len() == 7 || fields.len() == 8)).then_some(Format::Tum)
        }
    }
}

/// One pose with the line it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct StampedPose {
    /// Seconds, when the file has timestamps.
    pub time: Option<f64>,
    /// The pose as stored in the file (its direction is given by the conventions).
    pub pose: Isometry3<f64>,
    /// One-based line number in the file.
    pub line: usize,
}

/// All poses of one file, in time order.
#[derive(Debug, Clone)]
pub struct PoseStream {
    /// Where they came from.
    pub path: PathBuf,
    /// The layout that was read.
    pub format: Format,
    /// The poses, sorted by time where there are timestamps, without repeated timestamps.
    pub poses: Vec<StampedPose>,
    /// Things the user should know (sorted, dropped duplicates).
    pub warnings: Vec<String>,
}

impl PoseStream {
    /// Whether every pose carries a timestamp.
    pub fn has_times(&self) -> bool {
        !self.poses.is_empty() && self.poses.iter().all(|p| p.time.is_some())
    }
}

/// Reads a pose file, detecting its format unless one is given.
pub fn read_poses(path: &Path, format: Option<Format>) -> Result<PoseStream> {
    let io_error = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let size = std::fs::metadata(path).map_err(io_error)?.len();
    if size > MAX_FILE_BYTES {
        return Err(Error::Parse {
            path: path.to_path_buf(),
            line: 0,
            message: format!(
                "the file is {size} bytes, more than the {MAX_FILE_BYTES} bytes a pose file may have"
            ),
        });
    }
    let bytes = std::fs::read(path).map_err(io_error)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let valid = e
            .as_bytes()
            .get(..e.utf8_error().valid_up_to())
            .unwrap_or_default();
        let line = 1 + valid.iter().filter(|&&b| b == b'\n').count();
        Error::Parse {
            path: path.to_path_buf(),
            line,
            message: "the file is not UTF-8 text".into(),
        }
    })?;
    parse_poses(&text, path, format)
}

/// Parses pose text; `path` is only used to name the source in errors and warnings.
pub fn parse_poses(text: &str, path: &Path, format: Option<Format>) -> Result<PoseStream> {
    let data_lines = text
        .lines()
        .enumerate()
        .map(|(index, line)| (index + 1, line.trim()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'));
    let first = data_lines.clone().next();
    let format = match (format, first) {
        (Some(format), _) => format,
        (None, None) => {
            return Err(Error::TooFewPoses {
                path: path.to_path_buf(),
                count: 0,
            });
        }
        (None, Some((line, content))) => Format::detect(content).ok_or(Error::UnknownFormat {
            path: path.to_path_buf(),
            line,
        })?,
    };
    let mut poses = Vec::new();
    let mut width = None;
    for (line, content) in data_lines {
        let fields = split_fields(content, format, path, line)?;
        if fields.len() != 7 && fields.len() != 8 {
            return Err(parse_error(
                path,
                line,
                format!(
                    "expected 8 numbers `timestamp tx ty tz qx qy qz qw` (or 7 without the \
                     timestamp), found {}",
                    fields.len()
                ),
            ));
        }
        if *width.get_or_insert(fields.len()) != fields.len() {
            return Err(parse_error(
                path,
                line,
                format!(
                    "this line has {} numbers but earlier lines have {}: every line needs the \
                     same columns",
                    fields.len(),
                    width.unwrap_or_default()
                ),
            ));
        }
        poses.push(pose_from_fields(&fields, path, line)?);
    }
    let mut stream = PoseStream {
        path: path.to_path_buf(),
        format,
        poses,
        warnings: Vec::new(),
    };
    order_by_time(&mut stream);
    if stream.poses.len() < 3 {
        return Err(Error::TooFewPoses {
            path: path.to_path_buf(),
            count: stream.poses.len(),
        });
    }
    Ok(stream)
}

fn parse_error(path: &Path, line: usize, message: String) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}

fn split_fields(content: &str, format: Format, path: &Path, line: usize) -> Result<Vec<f64>> {
    let raw: Vec<&str> = match format {
        Format::Tum => content.split_whitespace().collect(),
        Format::Csv => content.split(',').map(str::trim).collect(),
    };
    raw.iter()
        .map(|field| {
            let value: f64 = field.parse().map_err(|_| {
                parse_error(
                    path,
                    line,
                    format!("`{field}` is not a number ({format:?} layout expected)"),
                )
            })?;
            if value.is_finite() {
                Ok(value)
            } else {
                Err(parse_error(
                    path,
                    line,
                    format!("`{field}` is not a finite number"),
                ))
            }
        })
        .collect()
}

fn pose_from_fields(fields: &[f64], path: &Path, line: usize) -> Result<StampedPose> {
    let (time, rest) = match fields {
        [t, rest @ ..] if fields.len() == 8 => (Some(*t), rest),
        _ => (None, fields),
    };
    let &[tx, ty, tz, qx, qy, qz, qw] = rest else {
        return Err(parse_error(path, line, "expected 7 pose numbers".into()));
    };
    let quaternion = Quaternion::new(qw, qx, qy, qz);
    let norm = quaternion.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(parse_error(
            path,
            line,
            format!(
                "the quaternion (qx qy qz qw) = ({qx} {qy} {qz} {qw}) has norm {norm:.6}, not 1: \
                 check the column order (x y z w expected) and that the rotation is a unit \
                 quaternion"
            ),
        ));
    }
    Ok(StampedPose {
        time,
        pose: Isometry3::from_parts(
            Translation3::new(tx, ty, tz),
            UnitQuaternion::from_quaternion(quaternion),
        ),
        line,
    })
}

/// Sorts by timestamp and drops repeated timestamps, keeping the first, with warnings.
fn order_by_time(stream: &mut PoseStream) {
    if !stream.has_times() {
        return;
    }
    let time = |p: &StampedPose| p.time.unwrap_or(f64::NAN);
    if stream.poses.windows(2).any(|w| time(&w[0]) > time(&w[1])) {
        stream.warnings.push(format!(
            "{}: timestamps are out of order; the poses were sorted by time",
            stream.path.display()
        ));
        stream.poses.sort_by(|a, b| time(a).total_cmp(&time(b)));
    }
    let before = stream.poses.len();
    let mut repeated_lines = Vec::new();
    stream.poses.dedup_by(|later, earlier| {
        let same = time(later) == time(earlier);
        if same {
            repeated_lines.push(later.line);
        }
        same
    });
    if stream.poses.len() < before {
        stream.warnings.push(format!(
            "{}: {} repeated timestamps (lines {}); the first pose of each was kept",
            stream.path.display(),
            before - stream.poses.len(),
            summarize_lines(&repeated_lines)
        ));
    }
}

fn summarize_lines(lines: &[usize]) -> String {
    let shown: Vec<String> = lines.iter().take(5).map(usize::to_string).collect();
    if lines.len() > 5 {
        format!("{}, …", shown.join(", "))
    } else {
        shown.join(", ")
    }
}
