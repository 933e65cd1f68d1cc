//! Poses as matrices: one 4×4 matrix per line in row-major order (16 numbers, 17 with a leading
//! timestamp) or KITTI's 3×4 rows (12 numbers, 13 with a timestamp), whitespace or comma
//! separated. The conversion of a matrix into a rigid transform is shared with the YAML
//! readers.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3};

use super::text::{Format, StampedPose, data_lines, parse_error, same_width, split_fields};
use crate::error::Result;

/// How far RᵀR may stray from the identity (in the largest entry) before the matrix is refused
/// rather than projected onto the nearest rotation.
const ORTHONORMAL_TOLERANCE: f64 = 1e-3;

/// The rigid transform of the first twelve numbers of a row-major 3×4 or 4×4 matrix (and the
/// last row, when given, must be 0 0 0 1). The error says what is wrong, without file context.
pub(crate) fn isometry_from_rows(numbers: &[f64]) -> std::result::Result<Isometry3<f64>, String> {
    let (top, bottom) = match numbers.len() {
        12 => (numbers, None),
        16 => (numbers.get(..12).unwrap_or_default(), numbers.get(12..)),
        n => {
            return Err(format!(
                "a pose matrix has 12 (3×4) or 16 (4×4) numbers, not {n}"
            ));
        }
    };
    if let Some(last) = bottom {
        let expected = [0.0, 0.0, 0.0, 1.0];
        if last.iter().zip(expected).any(|(v, e)| (v - e).abs() > 1e-6) {
            return Err(format!(
                "the last row of the 4×4 matrix is {last:?}, not [0, 0, 0, 1]: the numbers are \
                 not a rigid transform in row-major order (a column-major file needs transposing)"
            ));
        }
    }
    if numbers.iter().any(|v| !v.is_finite()) {
        return Err("the matrix has a number that is not finite".into());
    }
    let at = |r: usize, c: usize| top.get(4 * r + c).copied().unwrap_or(f64::NAN);
    let rotation = Matrix3::from_fn(at);
    let error = (rotation.transpose() * rotation - Matrix3::identity())
        .abs()
        .max();
    // Written so that a NaN error fails too.
    let orthonormal = error <= ORTHONORMAL_TOLERANCE;
    if !orthonormal || rotation.determinant() <= 0.0 {
        return Err(format!(
            "the upper-left 3×3 block is not a rotation (RᵀR differs from I by {error:.2e}, \
             determinant {}): check the layout is row-major with the translation in the \
             last column",
            crate::numeric::short_number(rotation.determinant())
        ));
    }
    let translation = Translation3::new(at(0, 3), at(1, 3), at(2, 3));
    let rotation = crate::numeric::rotation_from_matrix(&rotation);
    Ok(Isometry3::from_parts(translation, rotation))
}

/// Reads matrix lines.
pub(crate) fn parse(text: &str, path: &Path) -> Result<Vec<StampedPose>> {
    let mut poses = Vec::new();
    let mut width = None;
    for (line, content) in data_lines(text) {
        let fields = split_fields(content, Format::Matrix, path, line)?;
        let (time, numbers) = match fields.len() {
            12 | 16 => (None, fields.as_slice()),
            13 | 17 => (fields.first().copied(), fields.get(1..).unwrap_or_default()),
            n => {
                return Err(parse_error(
                    path,
                    line,
                    format!(
                        "expected a 4×4 matrix row-major (16 numbers, 17 with a leading \
                         timestamp) or a 3×4 one (12 or 13), found {n} numbers"
                    ),
                ));
            }
        };
        same_width(&mut width, fields.len(), path, line)?;
        let pose = isometry_from_rows(numbers).map_err(|m| parse_error(path, line, m))?;
        super::text::room_for_another(poses.len(), path, line)?;
        poses.push(StampedPose {
            time,
            pose,
            line,
            key: None,
        });
    }
    Ok(poses)
}
