//! What every pose reader shares: the formats, the reader options, a pose as read and a stream
//! of them, the limits on what a file may hold, bounded reading of files into text, splitting
//! lines into fields, and the common end of every reader (scale, order, count). The readers
//! ([`super::read`] for line formats and the dispatch, [`super::table`], [`super::matrix`],
//! [`super::yaml`]) and the writer import from here, never from each other's dispatcher.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};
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

/// The largest translation component read, in the file's own unit: a billion of any length
/// unit is no pose, and beyond it squares and products in the solvers lose all meaning.
pub const MAX_TRANSLATION: f64 = 1e9;

/// The largest timestamp magnitude: nanoseconds since 1970 reach 1.8e18 in 2026.
pub const MAX_TIMESTAMP: f64 = 1e19;

/// The largest rotation-vector (angle-axis, θu) norm in radians; past it `sin` and `cos` of the
/// angle carry no digits.
pub const MAX_ROTATION_VECTOR: f64 = 1e6;

/// Factors that `--hand-scale`, `--eye-scale` and sessions may apply to translations.
pub const SCALE_LIMITS: (f64, f64) = (1e-9, 1e9);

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
    /// A stream read from a ROS 2 bag (`handeye::bag`), not a text format: `--bag` reads it.
    Rosbag2,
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
            Format::Rosbag2 => "ros2-bag",
        }
    }

    /// Whether one file of this format holds both the hand and the eye poses.
    pub fn holds_both(self) -> bool {
        matches!(self, Format::Opencv | Format::Moveit | Format::EasyHandeye)
    }

    /// Guesses the format from the whole text, or from its first data line.
    pub(super) fn detect(text: &str, first_line: &str) -> Option<Format> {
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
        // vpPoseVector documents without their `rows:`/`cols:`.
        if first_line.starts_with("data:") || (text.contains("---") && text.contains("data:")) {
            return Some(Format::Visp);
        }
        let fields: Vec<&str> = if first_line.contains(',') {
            first_line.split(',').map(str::trim).collect()
        } else {
            first_line.split_whitespace().collect()
        };
        let numeric = fields.iter().all(|f| f.parse::<f64>().is_ok());
        if !numeric {
            // A header names at least x, y, z and a rotation: one or two words are no table.
            let named = fields.len() >= 4
                && fields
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
#[serde(default)]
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

impl ReadOptions {
    /// Refuses a scale outside [`SCALE_LIMITS`] and an Euler order that is not three of x, y, z
    /// with no axis twice in a row.
    pub fn validate(&self) -> std::result::Result<(), String> {
        check_scale(self.scale)?;
        let [a, b, c] = self.euler_order;
        let axes = [a, b, c].iter().all(|x| b"xyz".contains(x));
        if !axes || a == b || b == c {
            return Err(format!(
                "the Euler order {:?} is not an order of the axes x, y, z with no axis twice in a \
                 row (zyx, xyz, zyz, …)",
                String::from_utf8_lossy(&self.euler_order)
            ));
        }
        Ok(())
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
    /// The index the file gives the pose by name (OpenCV `T1_k`/`T2_k`, ViSP `pose_fPe_k`), by
    /// which hand and eye are paired when neither has timestamps.
    pub key: Option<u64>,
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
    /// The same stream with every translation multiplied by `factor`.
    pub fn scaled(&self, factor: f64) -> PoseStream {
        let mut scaled = self.clone();
        for pose in &mut scaled.poses {
            pose.pose.translation.vector *= factor;
        }
        scaled
    }

    /// Whether every pose carries a timestamp.
    pub fn has_times(&self) -> bool {
        !self.poses.is_empty() && self.poses.iter().all(|p| p.time.is_some())
    }

    /// Whether this stream and `other` both carry timestamps and the stamps of neither are all
    /// among the other's: two clocks (a tracker and a camera), whose offset is worth
    /// estimating. Streams stamped on one clock, one of them with samples dropped, are not.
    pub fn two_clocks(&self, other: &PoseStream) -> bool {
        if !(self.has_times() && other.has_times()) {
            return false;
        }
        let (shorter, longer) = if self.poses.len() <= other.poses.len() {
            (self, other)
        } else {
            (other, self)
        };
        let mut stamps: Vec<f64> = longer.poses.iter().filter_map(|p| p.time).collect();
        stamps.sort_by(f64::total_cmp);
        let among = |t: f64| {
            let k = stamps.partition_point(|&s| s < t - SAME_TIME_S);
            stamps.get(k).is_some_and(|&s| (s - t).abs() <= SAME_TIME_S)
        };
        !shorter.poses.iter().filter_map(|p| p.time).all(among)
    }
}

/// Timestamps this close are one sample's on one clock, seconds: for pairing by index, for
/// telling two clocks apart and a stream from its inverse.
pub(crate) const SAME_TIME_S: f64 = 1e-6;

/// Whether two samples are stamped alike: both at the same time within [`SAME_TIME_S`], or
/// neither stamped.
pub(crate) fn stamped_alike(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() <= SAME_TIME_S,
        (None, None) => true,
        _ => false,
    }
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
    read_bounded_to(path, MAX_FILE_BYTES, "a pose file")
}

/// [`read_bounded`] without the check that the bytes are text: for a file being written,
/// whose tail past its last newline may be anything until it is written.
pub fn read_bounded_bytes(path: &Path) -> Result<Vec<u8>> {
    read_limited(path, MAX_FILE_BYTES, "a pose file", false)
}

/// The bytes of a file, refusing more than `limit` (what `kind` of file may have), counted on
/// what is read.
pub fn read_bounded_to(path: &Path, limit: u64, kind: &str) -> Result<Vec<u8>> {
    read_limited(path, limit, kind, true)
}

/// [`read_bounded_to`], checking that the bytes are text as they come when `text` is set.
fn read_limited(path: &Path, limit: u64, kind: &str, text: bool) -> Result<Vec<u8>> {
    use std::io::Read;
    let io_error = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = |size: u64| Error::Parse {
        path: path.to_path_buf(),
        line: 0,
        message: format!("the file is {size} bytes, more than the {limit} bytes {kind} may have"),
    };
    let size = std::fs::metadata(path).map_err(io_error)?.len();
    if size > limit {
        return Err(too_large(size));
    }
    let mut file = std::fs::File::open(path).map_err(io_error)?;
    let mut bytes = Vec::new();
    let mut chunk = vec![0u8; READ_CHUNK];
    // Bytes known to be UTF-8 without NUL: a device of zeros or of random bytes is refused at
    // its first chunk instead of after `limit` bytes (512 MiB and 1.3 GB of memory for
    // /dev/zero).
    let mut text_up_to = 0;
    loop {
        let n = match file.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(io_error(e)),
        };
        bytes.extend_from_slice(chunk.get(..n).unwrap_or_default());
        if bytes.len() as u64 > limit {
            break;
        }
        if !text {
            continue;
        }
        let fresh = bytes.get(text_up_to..).unwrap_or_default();
        let valid = match std::str::from_utf8(fresh) {
            Ok(_) => fresh.len(),
            // A character cut by the chunk's end is completed by the next one.
            Err(e) if e.error_len().is_none() => e.valid_up_to(),
            Err(_) => return Err(not_text(bytes, path)),
        };
        if fresh.get(..valid).unwrap_or_default().contains(&0) {
            // Up to the valid text, so that the NUL, not a character cut at the chunk's end,
            // is what is named.
            bytes.truncate(text_up_to + valid);
            return Err(not_text(bytes, path));
        }
        text_up_to += valid;
    }
    if bytes.len() as u64 > limit {
        return Err(Error::Parse {
            path: path.to_path_buf(),
            line: 0,
            message: format!(
                "more than the {limit} bytes {kind} may have (a device or a stream that does \
                 not end?)"
            ),
        });
    }
    Ok(bytes)
}

/// What a file read so far is refused for, as [`text_from_bytes`] says it.
fn not_text(bytes: Vec<u8>, path: &Path) -> Error {
    match text_from_bytes(bytes, path) {
        Err(e) => e,
        Ok(_) => Error::Parse {
            path: path.to_path_buf(),
            line: 0,
            message: "the file is not UTF-8 text".into(),
        },
    }
}

/// Bytes read at a time.
const READ_CHUNK: usize = 1 << 16;

/// The bytes as text without a leading UTF-8 byte-order mark (editors on Windows write one), or
/// an error naming the line where they stop being UTF-8.
pub fn text_from_bytes(mut bytes: Vec<u8>, path: &Path) -> Result<String> {
    if bytes.starts_with(BOM) {
        bytes.drain(..BOM.len());
    }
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
    // UTF-16 without its byte-order mark is valid UTF-8 with a NUL beside every character.
    if let Some(at) = text.find('\0') {
        let line = 1 + text.get(..at).unwrap_or_default().matches('\n').count();
        return Err(Error::Parse {
            path: path.to_path_buf(),
            line,
            message: "the file holds NUL bytes: it is UTF-16 or binary, not UTF-8 text; save it \
                      as UTF-8"
                .into(),
        });
    }
    Ok(text)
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

/// Text for a terminal: a path or a quoted field (from a session from elsewhere) may hold a
/// terminal's escape sequences, which are never echoed; line breaks and tabs stay.
pub fn printable(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() && c != '\n' && c != '\t' {
                '\u{fffd}'
            } else {
                c
            }
        })
        .collect()
}

/// Text from a file cut short for an error message.
pub(crate) fn shorten(text: &str) -> String {
    match text.char_indices().nth(MAX_QUOTE_CHARS) {
        Some((at, _)) => format!("{}…", printable(text.get(..at).unwrap_or_default())),
        None => printable(text),
    }
}

/// Refuses the pose after the [`MAX_POSES`]th, at its line, before it is stored.
pub(crate) fn room_for_another(poses: usize, path: &Path, line: usize) -> Result<()> {
    if poses < MAX_POSES {
        return Ok(());
    }
    Err(parse_error(
        path,
        line,
        format!("more than {MAX_POSES} poses: split the recording or keep every k-th line"),
    ))
}

/// Scales, orders by time and checks the count: the common end of every reader.
pub(crate) fn finish(
    path: &Path,
    format: Format,
    mut poses: Vec<StampedPose>,
    warnings: Vec<String>,
    scale: f64,
) -> Result<PoseStream> {
    check_scale(scale).map_err(|message| parse_error(path, 0, message))?;
    if let Some(extra) = poses.get(MAX_POSES) {
        room_for_another(MAX_POSES, path, extra.line)?;
    }
    for p in &mut poses {
        check_magnitudes(p).map_err(|message| parse_error(path, p.line, message))?;
        p.pose.translation.vector *= scale;
        // Subnormal lengths are zero: their reciprocal, by which the solvers normalise
        // lengths, is infinite.
        for v in p.pose.translation.vector.iter_mut() {
            if !v.is_normal() {
                *v = 0.0;
            }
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

/// Refuses a scale factor outside [`SCALE_LIMITS`] (0, negative, inf and NaN among them).
pub fn check_scale(scale: f64) -> std::result::Result<(), String> {
    let (low, high) = SCALE_LIMITS;
    if scale.is_finite() && (low..=high).contains(&scale) {
        Ok(())
    } else {
        Err(format!(
            "the scale {} is not a factor from {low:e} to {high:e}: give the factor that turns \
             the file's length unit into the other file's (1000 turns metres into millimetres)",
            crate::numeric::short_number(scale)
        ))
    }
}

/// Refuses numbers whose magnitude makes the arithmetic meaningless.
pub(crate) fn check_magnitudes(p: &StampedPose) -> std::result::Result<(), String> {
    for v in p.pose.translation.vector.iter() {
        if !v.is_finite() || v.abs() > MAX_TRANSLATION {
            return Err(format!(
                "the translation component {v:e} is larger than {MAX_TRANSLATION:e} in any \
                 unit: this is not a pose (check the columns and the format)"
            ));
        }
    }
    if !p.pose.rotation.coords.iter().all(|c| c.is_finite()) {
        return Err("the rotation is not finite: check the rotation columns".into());
    }
    match p.time {
        Some(t) if !t.is_finite() || t.abs() > MAX_TIMESTAMP => Err(format!(
            "the timestamp {t:e} is beyond {MAX_TIMESTAMP:e} (nanoseconds since 1970 are below \
             2e18): check the timestamp column"
        )),
        _ => Ok(()),
    }
}

/// The rotation of a rotation vector (angle-axis, radians), refusing norms past
/// [`MAX_ROTATION_VECTOR`].
pub(crate) fn rotation_vector(v: Vector3<f64>) -> std::result::Result<UnitQuaternion<f64>, String> {
    let angle = v.norm();
    if angle.is_finite() && angle <= MAX_ROTATION_VECTOR {
        Ok(UnitQuaternion::from_scaled_axis(v))
    } else {
        Err(format!(
            "the rotation vector ({:e} {:e} {:e}) has a norm (angle) of {angle:e} rad, more than \
             {MAX_ROTATION_VECTOR:e}: check the rotation columns and their unit",
            v.x, v.y, v.z
        ))
    }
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
    // Content is quoted only from lines that look like pose data: a file named by a session
    // from elsewhere may be any file, and its first line is nobody's business.
    let numbers = content
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|f| f.parse::<f64>().is_ok())
        .count();
    // Three numbers and at most one field that is not one: a user's slip, not another file.
    let pose_like = numbers >= 3 && numbers + 1 >= raw.len();
    raw.iter()
        .map(|field| {
            let value: f64 = field.parse().map_err(|_| {
                let message = if pose_like {
                    format!(
                        "`{}` is not a number ({format:?} layout expected)",
                        shorten(field)
                    )
                } else {
                    format!(
                        "this line is not pose data ({numbers} numbers in {} fields; its content \
                         is not shown): check that this is a pose file ({format:?} layout \
                         expected)",
                        raw.len()
                    )
                };
                parse_error(path, line, message)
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
                "the quaternion (w x y z) = ({} {} {} {}) has norm {}, not 1: check the \
                 column order ({expected} expected; --quat-order {other} for the other) and that \
                 the rotation is a unit quaternion",
                crate::numeric::short_number(q.w),
                crate::numeric::short_number(q.i),
                crate::numeric::short_number(q.j),
                crate::numeric::short_number(q.k),
                crate::numeric::short_number(norm)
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
