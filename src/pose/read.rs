//! Readers for pose files: detection of the format, the options every reader shares, and the
//! line formats (TUM trajectories and the same columns comma separated). The other formats
//! live in [`super::table`] (CSV with a header), [`super::matrix`] (4×4 and 3×4 rows) and
//! [`super::yaml`] (OpenCV FileStorage, MoveIt Calibration, easy_handeye2, ViSP).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Files larger than this are refused rather than read into memory.
pub const MAX_FILE_BYTES: u64 = 512 * 1024 * 1024;
/// Lines longer than this are refused: no pose line comes near it, and error messages that
/// quote a line must stay readable.
pub(crate) const MAX_LINE_BYTES: usize = 1 << 20;
/// Files with more poses than this are refused before they are parsed: a recording of an hour
/// at 250 Hz fits, and nothing downstream could use more (see `pipeline::MAX_FRAMES`).
pub(crate) const MAX_POSES: usize = 1_000_000;
/// Quoted file content in messages is cut to this many characters.
const MAX_QUOTE_CHARS: usize = 60;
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
    /// CSV (or whitespace separated) with a header naming the columns, in any order.
    Table,
    /// One 4×4 matrix per line, row-major (16 numbers, 17 with a leading timestamp), or 3×4
    /// rows KITTI style (12 numbers, 13 with a timestamp).
    Matrix,
    /// OpenCV FileStorage YAML with `!!opencv-matrix` 4×4 entries (handeye_calib_camodocal:
    /// `T1_k` hand, `T2_k` eye).
    Opencv,
    /// MoveIt Calibration's samples (`effector_wrt_world`, `object_wrt_sensor`).
    Moveit,
    /// easy_handeye2's samples (`robot`, `tracking`).
    EasyHandeye,
    /// ViSP's vpPoseVector YAML (translation, then θu), one pose per document or file.
    Visp,
}

impl Format {
    /// Every format, for help texts and dialogs.
    pub const ALL: [Format; 8] = [
        Format::Tum,
        Format::Csv,
        Format::Table,
        Format::Matrix,
        Format::Opencv,
        Format::Moveit,
        Format::EasyHandeye,
        Format::Visp,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Format::Tum => "tum",
            Format::Csv => "csv",
            Format::Table => "table",
            Format::Matrix => "matrix",
            Format::Opencv => "opencv",
            Format::Moveit => "moveit",
            Format::EasyHandeye => "easy-handeye",
            Format::Visp => "visp",
        }
    }

    /// Whether one file of this format holds both the hand and the eye poses.
    pub fn holds_both(self) -> bool {
        matches!(self, Format::Opencv | Format::Moveit | Format::EasyHandeye)
    }

    /// Guesses the format from the whole text, or from its first data line.
    fn detect(text: &str, first_line: &str) -> Option<Format> {
        if first_line.starts_with("%YAML") || text.contains("!!opencv-matrix") {
            return Some(Format::Opencv);
        }
        if text.contains("effector_wrt_world") || text.contains("object_wrt_sensor") {
            return Some(Format::Moveit);
        }
        if text.contains("tracking:") && text.contains("robot:") {
            return Some(Format::EasyHandeye);
        }
        if text.contains("rows:") && text.contains("data:") {
            return Some(Format::Visp);
        }
        let fields: Vec<&str> = if first_line.contains(',') {
            first_line.split(',').map(str::trim).collect()
        } else {
            first_line.split_whitespace().collect()
        };
        let numeric = fields.iter().all(|f| f.parse::<f64>().is_ok());
        if !numeric {
            let named = fields
                .iter()
                .any(|f| f.chars().any(|c| c.is_ascii_alphabetic()));
            return named.then_some(Format::Table);
        }
        match fields.len() {
            7 | 8 if first_line.contains(',') => Some(Format::Csv),
            7 | 8 => Some(Format::Tum),
            12 | 13 | 16 | 17 => Some(Format::Matrix),
            _ => None,
        }
    }
}

/// Which stream of a file that holds both is wanted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// The robot's or tracker's poses.
    Hand,
    /// The camera's poses against the pattern.
    Eye,
}

/// Quaternion component order in headerless line formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum QuatOrder {
    /// `qx qy qz qw` (TUM, ROS, Eigen's coeffs()).
    #[default]
    Xyzw,
    /// `qw qx qy qz` (Eigen's constructor, many robot controllers).
    Wxyz,
}

/// Unit of Euler angle columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AngleUnit {
    /// Degrees.
    #[default]
    Degrees,
    /// Radians.
    Radians,
}

/// What every reader needs besides the text.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReadOptions {
    /// The format, or `None` to detect it.
    pub format: Option<Format>,
    /// Which stream to take from a file that holds both.
    pub role: Option<Role>,
    /// Quaternion order of TUM and headerless CSV lines.
    pub quat_order: QuatOrder,
    /// Unit of `roll pitch yaw` columns.
    pub angle_unit: AngleUnit,
    /// Order in which `roll pitch yaw` compose, as the axes of the leftmost factor first:
    /// `zyx` is R = Rz(yaw) Ry(pitch) Rx(roll).
    pub euler_order: [u8; 3],
    /// Factor applied to every translation (for example 1000 for metres to millimetres).
    pub scale: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            format: None,
            role: None,
            quat_order: QuatOrder::Xyzw,
            angle_unit: AngleUnit::Degrees,
            euler_order: *b"zyx",
            scale: 1.0,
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
    read_poses_with(
        path,
        &ReadOptions {
            format,
            ..ReadOptions::default()
        },
    )
}

/// Reads a pose file (or a directory of ViSP pose files) with the given options.
pub fn read_poses_with(path: &Path, options: &ReadOptions) -> Result<PoseStream> {
    if path.is_dir() {
        return super::yaml::read_visp_directory(path, options);
    }
    let text = read_text_file(path)?;
    let parsed = parse_poses_with(&text, path, options);
    // One ViSP pose file stands for its numbered sequence.
    if let Err(Error::TooFewPoses { count: 1, .. }) = parsed
        && parse_poses_with(
            &text,
            path,
            &ReadOptions {
                format: Some(Format::Visp),
                ..*options
            },
        )
        .is_err_and(|e| matches!(e, Error::TooFewPoses { count: 1, .. }))
        && let Some(sequence) = super::yaml::read_visp_siblings(path, options)
    {
        return sequence;
    }
    parsed
}

/// The text of a file handeye reads (a pose, truth or session file), refusing files larger
/// than 512 MiB and text that is not UTF-8, with the file (and line) in the error.
pub fn read_text_file(path: &Path) -> Result<String> {
    text_from_bytes(read_bounded(path)?, path)
}

/// The bytes of a file, refusing more than [`MAX_FILE_BYTES`]. The limit is checked on what is
/// read, not only on the size the file system reports, so that a device (`/dev/zero`) or a pipe
/// cannot make handeye read forever.
pub fn read_bounded(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let io_error = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = |size: u64| Error::Parse {
        path: path.to_path_buf(),
        line: 0,
        message: format!(
            "the file is {size} bytes, more than the {MAX_FILE_BYTES} bytes a pose file may have"
        ),
    };
    let size = std::fs::metadata(path).map_err(io_error)?.len();
    if size > MAX_FILE_BYTES {
        return Err(too_large(size));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(io_error)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(Error::Parse {
            path: path.to_path_buf(),
            line: 0,
            message: format!(
                "more than the {MAX_FILE_BYTES} bytes a pose file may have (a device or a \
                 stream that does not end?)"
            ),
        });
    }
    Ok(bytes)
}

/// The bytes as text without a leading UTF-8 byte-order mark (editors on Windows write one), or
/// an error naming the line where they stop being UTF-8.
pub fn text_from_bytes(mut bytes: Vec<u8>, path: &Path) -> Result<String> {
    if bytes.starts_with(BOM) {
        bytes.drain(..BOM.len());
    }
    String::from_utf8(bytes).map_err(|e| {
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
    })
}

/// The UTF-8 encoding of U+FEFF, the byte-order mark.
const BOM: &[u8] = "\u{feff}".as_bytes();

/// Lines with content: one-based number and trimmed text, without blanks and `#` comments.
pub(crate) fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> + Clone {
    text.lines()
        .enumerate()
        .map(|(index, line)| (index + 1, line.trim()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'))
}

/// Parses pose text; `path` is only used to name the source in errors and warnings.
pub fn parse_poses(text: &str, path: &Path, format: Option<Format>) -> Result<PoseStream> {
    parse_poses_with(
        text,
        path,
        &ReadOptions {
            format,
            ..ReadOptions::default()
        },
    )
}

/// Text from a file cut short for an error message.
pub(crate) fn shorten(text: &str) -> String {
    match text.char_indices().nth(MAX_QUOTE_CHARS) {
        Some((at, _)) => format!("{}…", text.get(..at).unwrap_or_default()),
        None => text.to_string(),
    }
}

/// Refuses text with a line too long or too many lines to be a pose file, before parsing it.
fn check_size(text: &str, path: &Path) -> Result<()> {
    let mut data = 0usize;
    for (index, line) in text.lines().enumerate() {
        if line.len() > MAX_LINE_BYTES {
            return Err(parse_error(
                path,
                index + 1,
                format!(
                    "this line is {} bytes long, more than the {MAX_LINE_BYTES} bytes a pose file's \
                     line may have: this is not a pose file",
                    line.len()
                ),
            ));
        }
        let trimmed = line.trim();
        if !trimmed.is_empty() && !trimmed.starts_with('#') {
            data += 1;
            // One more for a header line.
            if data > MAX_POSES + 1 {
                return Err(parse_error(
                    path,
                    index + 1,
                    format!(
                        "more than {MAX_POSES} poses: split the recording or keep every k-th line"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Parses pose text with the given options.
pub fn parse_poses_with(text: &str, path: &Path, options: &ReadOptions) -> Result<PoseStream> {
    // Text that did not come through `text_from_bytes` may still start with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    check_size(text, path)?;
    let first = data_lines(text).next();
    let format = match (options.format, first) {
        (Some(format), _) => format,
        (None, None) => {
            return Err(Error::TooFewPoses {
                path: path.to_path_buf(),
                count: 0,
            });
        }
        (None, Some((line, content))) => {
            Format::detect(text, content).ok_or(Error::UnknownFormat {
                path: path.to_path_buf(),
                line,
            })?
        }
    };
    if format.holds_both() && options.role.is_none() {
        return Err(parse_error(
            path,
            1,
            format!(
                "this {} file holds both hand and eye poses: give it as both --hand and --eye \
                 (or --samples)",
                format.name()
            ),
        ));
    }
    let (poses, warnings) = match format {
        Format::Tum | Format::Csv => (parse_lines(text, path, format, options)?, Vec::new()),
        Format::Table => super::table::parse(text, path, options)?,
        Format::Matrix => (super::matrix::parse(text, path)?, Vec::new()),
        Format::Opencv | Format::Moveit | Format::EasyHandeye | Format::Visp => {
            (super::yaml::parse(text, path, format, options)?, Vec::new())
        }
    };
    finish(path, format, poses, warnings, options.scale)
}

/// Scales, orders by time and checks the count: the common end of every reader.
pub(crate) fn finish(
    path: &Path,
    format: Format,
    mut poses: Vec<StampedPose>,
    warnings: Vec<String>,
    scale: f64,
) -> Result<PoseStream> {
    if scale != 1.0 {
        for p in &mut poses {
            p.pose.translation.vector *= scale;
        }
    }
    let mut stream = PoseStream {
        path: path.to_path_buf(),
        format,
        poses,
        warnings,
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

/// TUM and headerless CSV lines.
fn parse_lines(
    text: &str,
    path: &Path,
    format: Format,
    options: &ReadOptions,
) -> Result<Vec<StampedPose>> {
    let mut poses = Vec::new();
    let mut width = None;
    for (line, content) in data_lines(text) {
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
        same_width(&mut width, fields.len(), path, line)?;
        poses.push(pose_from_fields(&fields, path, line, options.quat_order)?);
    }
    Ok(poses)
}

/// Refuses a line whose number of fields differs from the first line's.
pub(crate) fn same_width(
    width: &mut Option<usize>,
    fields: usize,
    path: &Path,
    line: usize,
) -> Result<()> {
    let first = *width.get_or_insert(fields);
    if first == fields {
        return Ok(());
    }
    Err(parse_error(
        path,
        line,
        format!(
            "this line has {fields} numbers but earlier lines have {first}: every line needs the \
             same columns"
        ),
    ))
}

pub(crate) fn parse_error(path: &Path, line: usize, message: String) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// The numbers of one line, split by commas for CSV and by whitespace otherwise.
pub(crate) fn split_fields(
    content: &str,
    format: Format,
    path: &Path,
    line: usize,
) -> Result<Vec<f64>> {
    let raw: Vec<&str> = if format == Format::Csv || content.contains(',') {
        content.split(',').map(str::trim).collect()
    } else {
        content.split_whitespace().collect()
    };
    raw.iter()
        .map(|field| {
            let value: f64 = field.parse().map_err(|_| {
                parse_error(
                    path,
                    line,
                    format!(
                        "`{}` is not a number ({format:?} layout expected)",
                        shorten(field)
                    ),
                )
            })?;
            if value.is_finite() {
                Ok(value)
            } else {
                Err(parse_error(
                    path,
                    line,
                    format!("`{}` is not a finite number", shorten(field)),
                ))
            }
        })
        .collect()
}

fn pose_from_fields(
    fields: &[f64],
    path: &Path,
    line: usize,
    order: QuatOrder,
) -> Result<StampedPose> {
    let (time, rest) = match fields {
        [t, rest @ ..] if fields.len() == 8 => (Some(*t), rest),
        _ => (None, fields),
    };
    let &[tx, ty, tz, a, b, c, d] = rest else {
        return Err(parse_error(path, line, "expected 7 pose numbers".into()));
    };
    let quaternion = match order {
        QuatOrder::Xyzw => Quaternion::new(d, a, b, c),
        QuatOrder::Wxyz => Quaternion::new(a, b, c, d),
    };
    Ok(StampedPose {
        time,
        pose: Isometry3::from_parts(
            Translation3::new(tx, ty, tz),
            unit_quaternion(quaternion, path, line, order)?,
        ),
        line,
    })
}

/// A unit quaternion from file numbers, refusing norms far from 1 (a wrong column order or a
/// rotation that is not a quaternion).
pub(crate) fn unit_quaternion(
    q: Quaternion<f64>,
    path: &Path,
    line: usize,
    order: QuatOrder,
) -> Result<UnitQuaternion<f64>> {
    let norm = q.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE || !norm.is_finite() {
        let (expected, other) = match order {
            QuatOrder::Xyzw => ("x y z w", "wxyz"),
            QuatOrder::Wxyz => ("w x y z", "xyzw"),
        };
        return Err(parse_error(
            path,
            line,
            format!(
                "the quaternion (w x y z) = ({} {} {} {}) has norm {norm:.6}, not 1: check the \
                 column order ({expected} expected; --quat-order {other} for the other) and that \
                 the rotation is a unit quaternion",
                q.w, q.i, q.j, q.k
            ),
        ));
    }
    Ok(UnitQuaternion::from_quaternion(q))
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
