//! Ground-truth files: X from a truth or result JSON (the readers' matrix and magnitude checks
//! apply), and the truth in the recording's length unit.

use std::path::Path;

use nalgebra::Isometry3;
use serde_json::Value;

use super::{Setup, StampedPose};
use crate::error::{Error, Result};

/// Reads X from a ground-truth or result JSON file.
pub fn read_truth(path: &Path, setup: Setup) -> Result<Isometry3<f64>> {
    let text = super::read_text_file(path)?;
    parse_truth(&text, path, setup)
}

/// Parses ground-truth JSON text; `path` names the source in errors.
pub fn parse_truth(text: &str, path: &Path, setup: Setup) -> Result<Isometry3<f64>> {
    parse_truth_and_unit(text, path, setup).map(|(x, _)| x)
}

/// [`parse_truth`] and the length unit the file states (`"units": {"translation": "mm"}`),
/// when it is one handeye converts (mm or m), from one parse of the text.
pub fn parse_truth_and_unit(
    text: &str,
    path: &Path,
    setup: Setup,
) -> Result<(Isometry3<f64>, Option<&'static str>)> {
    let json_error = |message: String| Error::Json {
        path: path.to_path_buf(),
        message,
    };
    // A JSON tree takes ten times its text and more: checked before it is built.
    let limit = crate::session::MAX_SESSION_BYTES;
    if text.len() > limit {
        return Err(json_error(format!(
            "the file is {} bytes, more than the {limit} bytes a ground-truth or result JSON \
             may have: this is not one",
            text.len()
        )));
    }
    let value: Value = serde_json::from_str(text)
        .map_err(|e| json_error(format!("line {}: not valid JSON: {e}", e.line())))?;
    let unit = value
        .get("units")
        .and_then(|u| u.get("translation"))
        .and_then(Value::as_str)
        .and_then(length_unit);
    Ok((truth_from_json(&value, path, setup)?, unit))
}

/// A length unit handeye converts between, by its name: "mm" or "m".
pub fn length_unit(name: &str) -> Option<&'static str> {
    match name {
        "mm" => Some("mm"),
        "m" => Some("m"),
        _ => None,
    }
}

/// The truth in the recording's length unit when it states another (a truth in mm against a
/// recording in metres), with a note saying so; otherwise as it is. A truth without a stated
/// unit is taken to be in the recording's.
pub fn truth_in_unit(
    truth: Isometry3<f64>,
    stated: Option<&str>,
    unit: Option<&str>,
) -> (Isometry3<f64>, Option<String>) {
    let factor = match (stated, unit) {
        (Some("mm"), Some("m")) => 1e-3,
        (Some("m"), Some("mm")) => 1e3,
        _ => return (truth, None),
    };
    let mut converted = truth;
    converted.translation.vector *= factor;
    let (stated, unit) = (stated.unwrap_or_default(), unit.unwrap_or_default());
    let note = format!(
        "the truth's translation is in {stated}, the recording's in {unit}: compared in {unit}"
    );
    (converted, Some(note))
}

/// The X of a parsed ground-truth or result JSON; `path` names the source in errors.
pub fn truth_from_json(value: &Value, path: &Path, setup: Setup) -> Result<Isometry3<f64>> {
    let json_error = |message: String| Error::Json {
        path: path.to_path_buf(),
        message,
    };
    let key = setup.result_name();
    let other = match setup {
        Setup::EyeInHand => Setup::EyeToHand,
        Setup::EyeToHand => Setup::EyeInHand,
    };
    // A truth of the other mounting usually means the poses were read the wrong way round, not
    // that the truth file is at fault: say so.
    if value.get(key).is_none() && value.get(other.result_name()).is_some() {
        return Err(json_error(format!(
            "holds \"{}\" ({}), but the poses are read as {}, whose X is \"{key}\": if the \
             truth's mounting is right, the pose conventions are not (check --hand-poses, \
             --eye-poses and --setup, or leave them to detection)",
            other.result_name(),
            other.name(),
            setup.name()
        )));
    }
    let rows = value
        .get(key)
        .and_then(|t| t.get("matrix"))
        .and_then(Value::as_array)
        .ok_or_else(|| json_error(format!("no \"{key}\": {{\"matrix\": [[...], ...]}} entry")))?;
    let numbers: Vec<f64> = rows
        .iter()
        .filter_map(Value::as_array)
        .flatten()
        .filter_map(Value::as_f64)
        .collect();
    if rows.len() != 4 || numbers.len() != 16 {
        return Err(json_error(format!(
            "\"{key}\".matrix must be 4 rows of 4 numbers"
        )));
    }
    // The pose reader's checks: a rotation block, a last row of 0 0 0 1, a sane translation.
    let x = super::isometry_from_rows(&numbers)
        .map_err(|m| json_error(format!("\"{key}\".matrix: {m}")))?;
    let pose = StampedPose {
        time: None,
        pose: x,
        line: 0,
        key: None,
    };
    super::text::check_magnitudes(&pose)
        .map_err(|m| json_error(format!("\"{key}\".matrix: {m}")))?;
    Ok(x)
}
