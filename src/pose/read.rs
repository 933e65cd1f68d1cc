//! Reading pose files: detection of the format and the dispatch to its reader, and the line
//! formats (TUM trajectories and the same columns comma separated). The other formats live in
//! [`super::table`] (CSV with a header), [`super::matrix`] (4×4 and 3×4 rows) and
//! [`super::yaml`] (OpenCV FileStorage, MoveIt Calibration, easy_handeye2, ViSP); what they
//! share is in [`super::text`].

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3};

use crate::error::{Error, Result};

use super::text::{
    Format, MAX_LINE_BYTES, PoseStream, QuatOrder, ReadOptions, StampedPose, data_lines, finish,
    parse_error, read_text_file, room_for_another, same_width, split_fields, unit_quaternion,
};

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
    parse_file_text(&text, path, options)
}

/// Parses the text of the file at `path` (read once by the caller): as [`parse_poses_with`],
/// except that one ViSP pose file stands for its numbered sequence beside it.
pub fn parse_file_text(text: &str, path: &Path, options: &ReadOptions) -> Result<PoseStream> {
    let parsed = parse_poses_with(text, path, options);
    // One ViSP pose file stands for its numbered sequence.
    if let Err(Error::TooFewPoses { count: 1, .. }) = parsed
        && parse_poses_with(
            text,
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

/// Refuses text with a line too long or too many lines to be a pose file, before parsing it.
fn check_size(text: &str, path: &Path) -> Result<()> {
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
    }
    Ok(())
}

/// Parses pose text with the given options.
pub fn parse_poses_with(text: &str, path: &Path, options: &ReadOptions) -> Result<PoseStream> {
    // Text that did not come through `text_from_bytes` may still start with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // Old Mac files end their lines with a carriage return alone.
    let unix;
    let lone_cr = text.contains('\r') && text.replace("\r\n", "").contains('\r');
    let text = if lone_cr {
        unix = text.replace("\r\n", "\n").replace('\r', "\n");
        unix.as_str()
    } else {
        text
    };
    options
        .validate()
        .map_err(|message| parse_error(path, 0, message))?;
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
        (None, Some((line, content))) => match Format::detect(text, content) {
            // YAML of another layout: its limits apply, and the table reader is no help.
            None | Some(Format::Table) if super::yaml::looks_like_yaml(content) => {
                return Err(super::yaml::unknown_layout(text, path));
            }
            Some(format) => format,
            None => {
                return Err(Error::UnknownFormat {
                    path: path.to_path_buf(),
                    line,
                });
            }
        },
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
        Format::Rosbag2 => return Err(parse_error(path, 0, BAG_AS_TEXT.into())),
    };
    finish(path, format, poses, warnings, options.scale)
}

/// What a ROS 2 bag given as a pose file is told.
pub(crate) const BAG_AS_TEXT: &str = "is a ROS 2 bag, not a pose file: give it as --bag with \
    --hand-tf PARENT:CHILD (or --hand-topic) and --eye-tf or --eye-topic (`handeye bag info` \
    lists its frames and topics); in the window, File ▸ Open ROS 2 bag…";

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
        room_for_another(poses.len(), path, line)?;
        poses.push(pose_from_fields(&fields, path, line, options.quat_order)?);
    }
    Ok(poses)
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
        key: None,
    })
}
