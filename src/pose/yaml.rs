//! YAML pose files of the common hand-eye tools:
//!
//! - OpenCV FileStorage with `!!opencv-matrix` 4×4 entries, as handeye_calib_camodocal writes
//!   them: `frameCount`, `T1_0`, `T2_0`, … (`T1` hand, `T2` eye; a file with other names is one
//!   stream of all its 4×4 matrices in order).
//! - MoveIt Calibration's samples: a list of `effector_wrt_world` (hand) and
//!   `object_wrt_sensor` (eye), 16 numbers row-major each.
//! - easy_handeye2's samples: a list (or `samples:`) of `robot` (hand) and `tracking` (eye), each
//!   `translation {x y z}` and `rotation {x y z w}`.
//! - ViSP's vpPoseVector: `rows: 6`, `cols: 1`, `data:` tx ty tz θux θuy θuz; one pose per YAML
//!   document, or a directory of such files (ViSP's `pose_fPe_1.yaml` or `pose_rPe_1.yaml`,
//!   `pose_cPo_1.yaml`, …).

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, Vector3};
use yaml_rust2::parser::{Event, Parser};
use yaml_rust2::{Yaml, YamlLoader};

use super::matrix::isometry_from_rows;
use super::text::{
    Format, MAX_POSES, PoseStream, QuatOrder, ReadOptions, Role, StampedPose, finish, parse_error,
    read_text_file, unit_quaternion,
};
use crate::error::{Error, Result};

/// Documents nested deeper than this are refused: no pose format needs more, and a hostile file
/// must not exhaust the stack.
const MAX_DEPTH: usize = 64;
/// YAML files larger than this are refused (64 MiB: about 200,000 MoveIt samples).
const MAX_YAML_BYTES: usize = 64 << 20;

/// The one-based lines of every occurrence of `needle`, in one pass: looking each one up from
/// the start would be quadratic in a file of many samples.
fn occurrence_lines(text: &str, needle: &str) -> Vec<usize> {
    let (mut line, mut scanned) = (1, 0);
    text.match_indices(needle)
        .map(|(at, _)| {
            line += text
                .get(scanned..at)
                .unwrap_or_default()
                .matches('\n')
                .count();
            scanned = at;
            line
        })
        .collect()
}

/// The line of the `k`-th occurrence, or 1.
fn nth(lines: &[usize], k: usize) -> usize {
    lines.get(k).copied().unwrap_or(1)
}

/// Walks the parser's events once before anything is built: nesting deeper than
/// [`MAX_DEPTH`] (flow brackets or block indentation alike) and aliases are refused. The
/// document tree is dropped recursively and aliases are expanded by copying, so either could
/// exhaust the stack or the memory on a hostile file; no pose format uses them.
fn check_structure(text: &str, path: &Path) -> Result<()> {
    let mut parser = Parser::new_from_str(text);
    let mut depth = 0usize;
    loop {
        let (event, marker) = match parser.next_token() {
            Ok(next) => next,
            // The loader reports syntax errors with their message.
            Err(_) => return Ok(()),
        };
        let line = marker.line().max(1);
        match event {
            Event::StreamEnd => return Ok(()),
            Event::SequenceStart(..) | Event::MappingStart(..) => {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(parse_error(
                        path,
                        line,
                        format!(
                            "lists and maps nest deeper than {MAX_DEPTH} levels here: this is \
                             not a pose file"
                        ),
                    ));
                }
            }
            Event::SequenceEnd | Event::MappingEnd => depth = depth.saturating_sub(1),
            Event::Alias(_) => {
                return Err(parse_error(
                    path,
                    line,
                    "a YAML alias (`*name`): pose files do not use aliases; write the values \
                     out"
                    .into(),
                ));
            }
            _ => {}
        }
    }
}

fn load(text: &str, path: &Path) -> Result<Vec<Yaml>> {
    // A YAML tree takes ten times its text or more; the line formats may be larger.
    if text.len() > MAX_YAML_BYTES {
        return Err(parse_error(
            path,
            0,
            format!(
                "the YAML text is {} bytes, more than the {MAX_YAML_BYTES} bytes a YAML pose \
                 file may have: convert it to a line format (TUM, CSV)",
                text.len()
            ),
        ));
    }
    // OpenCV writes `%YAML:1.0`, which is not a valid YAML directive.
    let cleaned: String = text
        .lines()
        .map(|l| if l.starts_with("%YAML") { "" } else { l })
        .collect::<Vec<_>>()
        .join("\n");
    check_structure(&cleaned, path)?;
    YamlLoader::load_from_str(&cleaned).map_err(|e| {
        parse_error(
            path,
            e.marker().line().max(1),
            format!("not valid YAML: {}", e.info()),
        )
    })
}

/// Whether a first data line starts YAML: a document marker, a list item, or `key:` followed
/// by a space or the end of the line (a CSV header has no such colon).
pub(crate) fn looks_like_yaml(first_line: &str) -> bool {
    if first_line.starts_with("---") || first_line.starts_with("- ") || first_line == "-" {
        return true;
    }
    let Some((key, rest)) = first_line.split_once(':') else {
        return false;
    };
    let key = key.trim_matches(|c| c == '"' || c == '\'');
    !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'))
        && (rest.is_empty() || rest.starts_with(char::is_whitespace))
}

/// The error for YAML of none of the layouts handeye reads, after YAML's limits and syntax.
pub(crate) fn unknown_layout(text: &str, path: &Path) -> Error {
    if let Err(error) = load(text, path) {
        return error;
    }
    let line = super::text::data_lines(text)
        .next()
        .map_or(1, |(line, _)| line);
    parse_error(
        path,
        line,
        "this is YAML, but of none of the layouts handeye reads: OpenCV FileStorage (T1_k, T2_k \
         matrices), MoveIt Calibration (effector_wrt_world, object_wrt_sensor), easy_handeye2 \
         (robot, tracking) or ViSP (data: tx ty tz θux θuy θuz); convert it to one of them or \
         to TUM lines"
            .into(),
    )
}

/// The numbers of a node: a sequence (nested sequences flattened) of numbers.
fn numbers(node: &Yaml) -> Option<Vec<f64>> {
    match node {
        Yaml::Array(items) => {
            let mut out = Vec::with_capacity(items.len());
            for item in items {
                match item {
                    Yaml::Array(_) => out.extend(numbers(item)?),
                    _ => out.push(number(item)?),
                }
            }
            Some(out)
        }
        _ => None,
    }
}

fn number(node: &Yaml) -> Option<f64> {
    let value = match node {
        Yaml::Real(_) => node.as_f64(),
        Yaml::Integer(i) => Some(*i as f64),
        Yaml::String(s) => s.trim().parse().ok(),
        _ => None,
    }?;
    value.is_finite().then_some(value)
}

/// An OpenCV matrix node (`rows`, `cols`, `data`) or a plain list of 16 numbers.
fn matrix(node: &Yaml) -> Option<Vec<f64>> {
    if node.as_hash().is_some() {
        numbers(&node["data"])
    } else {
        numbers(node)
    }
}

/// Reads the poses of one stream from a YAML file.
pub(crate) fn parse(
    text: &str,
    path: &Path,
    format: Format,
    options: &ReadOptions,
) -> Result<Vec<StampedPose>> {
    let documents = load(text, path)?;
    let role = options.role.unwrap_or(Role::Hand);
    if documents.len() > 1 && format != Format::Visp {
        // The separators that start the second and later documents are the last `---` lines.
        let dashes: Vec<usize> = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.starts_with("---"))
            .map(|(k, _)| k + 1)
            .collect();
        let line = dashes
            .len()
            .checked_sub(documents.len() - 1)
            .and_then(|k| dashes.get(k))
            .copied()
            .unwrap_or(0);
        return Err(parse_error(
            path,
            line,
            format!(
                "the file holds {} YAML documents (separated by `---`), and a {} file has one: \
                 split it into one file per document, or remove the extra ones",
                documents.len(),
                format.name()
            ),
        ));
    }
    match format {
        Format::Opencv => opencv(documents.first().unwrap_or(&Yaml::Null), text, path, role),
        Format::Moveit => moveit(documents.first().unwrap_or(&Yaml::Null), text, path, role),
        Format::EasyHandeye => {
            easy_handeye(documents.first().unwrap_or(&Yaml::Null), text, path, role)
        }
        _ => {
            let lines = occurrence_lines(text, "data");
            documents
                .iter()
                .enumerate()
                .map(|(k, doc)| {
                    let line = nth(&lines, k);
                    Ok(StampedPose {
                        time: None,
                        pose: visp(doc).map_err(|m| parse_error(path, line, m))?,
                        line,
                        key: None,
                    })
                })
                .collect()
        }
    }
}

fn opencv(root: &Yaml, text: &str, path: &Path, role: Role) -> Result<Vec<StampedPose>> {
    let Some(entries) = root.as_hash() else {
        return Err(parse_error(
            path,
            1,
            "an OpenCV FileStorage file is a mapping of names to matrices".into(),
        ));
    };
    let prefix = match role {
        Role::Hand => "T1_",
        Role::Eye => "T2_",
    };
    let has = |prefix: &str| {
        entries
            .keys()
            .any(|k| k.as_str().is_some_and(|k| k.starts_with(prefix)))
    };
    let paired = has("T1_");
    if has("T2_") && !paired {
        return Err(parse_error(
            path,
            1,
            "the file holds T2_k (eye) matrices but no T1_k (hand) ones: give the hand poses \
             too (T1_0, T1_1, …)"
                .into(),
        ));
    }
    let mut key_lines = std::collections::HashMap::new();
    for (index, text_line) in text.lines().enumerate() {
        if let Some((key, _)) = text_line.split_once(':') {
            key_lines.entry(key.trim()).or_insert(index + 1);
        }
    }
    let line_of = |name: &str| key_lines.get(name).copied().unwrap_or(1);
    let mut chosen: Vec<(u64, &str, &Yaml)> = Vec::new();
    for (key, value) in entries {
        let Some(name) = key.as_str() else { continue };
        let index = if paired {
            let Some(digits) = name.strip_prefix(prefix) else {
                continue;
            };
            digits.parse::<u64>().map_err(|_| {
                parse_error(
                    path,
                    line_of(name),
                    format!(
                        "`{}`: the index after {prefix} is not a whole number from 0 to {}: name \
                         the matrices {prefix}0, {prefix}1, …",
                        super::text::shorten(name),
                        u64::MAX
                    ),
                )
            })?
        } else if value.as_hash().is_some_and(|h| !h.is_empty()) && !value["data"].is_badvalue() {
            chosen.len() as u64
        } else {
            continue;
        };
        chosen.push((index, name, value));
    }
    chosen.sort_by_key(|(k, _, _)| *k);
    if let Some((a, b)) = chosen.windows(2).find_map(|w| match w {
        [a, b] if a.0 == b.0 => Some((a, b)),
        _ => None,
    }) {
        return Err(parse_error(
            path,
            line_of(b.1),
            format!(
                "`{}` and `{}` both have the index {}: each pose needs its own index",
                a.1, b.1, a.0
            ),
        ));
    }
    chosen
        .into_iter()
        .map(|(index, name, value)| {
            let line = line_of(name);
            let rows = matrix(value).ok_or_else(|| {
                parse_error(
                    path,
                    line,
                    format!("{name}: the matrix data are not numbers"),
                )
            })?;
            // The shape the file declares must be the data's and a pose's.
            let declared = (value["rows"].as_i64(), value["cols"].as_i64());
            if let (Some(r), Some(c)) = declared
                && (!matches!((r, c), (4, 4) | (3, 4)) || r * c != rows.len() as i64)
            {
                return Err(parse_error(
                    path,
                    line,
                    format!(
                        "{name}: rows: {r} and cols: {c} with {} numbers: a pose is a 4×4 (or \
                         3×4) matrix of as many numbers",
                        rows.len()
                    ),
                ));
            }
            let pose = isometry_from_rows(&rows)
                .map_err(|m| parse_error(path, line, format!("{name}: {m}")))?;
            Ok(StampedPose {
                time: None,
                pose,
                line,
                key: paired.then_some(index),
            })
        })
        .collect()
}

/// The list of samples: the root itself or its `samples` entry.
fn samples<'a>(root: &'a Yaml, path: &Path) -> Result<&'a Vec<Yaml>> {
    root.as_vec()
        .or_else(|| root["samples"].as_vec())
        .ok_or_else(|| {
            parse_error(
                path,
                1,
                "expected a list of samples (at the top or under `samples:`)".into(),
            )
        })
}

fn moveit(root: &Yaml, text: &str, path: &Path, role: Role) -> Result<Vec<StampedPose>> {
    let key = match role {
        Role::Hand => "effector_wrt_world",
        Role::Eye => "object_wrt_sensor",
    };
    let lines = occurrence_lines(text, key);
    samples(root, path)?
        .iter()
        .enumerate()
        .map(|(k, sample)| {
            let line = nth(&lines, k);
            let rows = numbers(&sample[key]).ok_or_else(|| {
                parse_error(
                    path,
                    line,
                    format!("sample {}: no 16 numbers under `{key}`", k + 1),
                )
            })?;
            let pose = isometry_from_rows(&rows)
                .map_err(|m| parse_error(path, line, format!("sample {}: {m}", k + 1)))?;
            Ok(StampedPose {
                time: None,
                pose,
                line,
                key: None,
            })
        })
        .collect()
}

fn easy_handeye(root: &Yaml, text: &str, path: &Path, role: Role) -> Result<Vec<StampedPose>> {
    let key = match role {
        Role::Hand => "robot",
        Role::Eye => "tracking",
    };
    let lines = occurrence_lines(text, &format!("{key}:"));
    samples(root, path)?
        .iter()
        .enumerate()
        .map(|(k, sample)| {
            let line = nth(&lines, k);
            let node = &sample[key];
            // ROS messages may wrap the transform in `transform:`.
            let node = if node["translation"].is_badvalue() {
                &node["transform"]
            } else {
                node
            };
            let (t, r) = (&node["translation"], &node["rotation"]);
            let field = |n: &Yaml, name: &str| number(&n[name]);
            let error = || {
                parse_error(
                    path,
                    line,
                    format!(
                        "sample {}: `{key}` needs translation {{x, y, z}} and rotation {{x, y, z, w}}",
                        k + 1
                    ),
                )
            };
            let (Some(x), Some(y), Some(z)) = (field(t, "x"), field(t, "y"), field(t, "z")) else {
                return Err(error());
            };
            let (Some(qx), Some(qy), Some(qz), Some(qw)) =
                (field(r, "x"), field(r, "y"), field(r, "z"), field(r, "w"))
            else {
                return Err(error());
            };
            let rotation = unit_quaternion(Quaternion::new(qw, qx, qy, qz), path, line, QuatOrder::Xyzw)?;
            Ok(StampedPose {
                time: None,
                pose: Isometry3::from_parts(Translation3::new(x, y, z), rotation),
                line,
                key: None,
            })
        })
        .collect()
}

/// A vpPoseVector document: translation, then θu (a rotation vector in radians).
fn visp(doc: &Yaml) -> std::result::Result<Isometry3<f64>, String> {
    let values = numbers(&doc["data"]).ok_or("expected `data:` with six numbers")?;
    let &[tx, ty, tz, ux, uy, uz] = values.as_slice() else {
        return Err(format!(
            "a vpPoseVector has six numbers (tx ty tz θux θuy θuz), not {}",
            values.len()
        ));
    };
    Ok(Isometry3::from_parts(
        Translation3::new(tx, ty, tz),
        super::text::rotation_vector(Vector3::new(ux, uy, uz))?,
    ))
}

/// The digits at the end of a file stem (`pose_fPe_12` → `12`).
fn trailing_digits(name: &str) -> &str {
    name.get(prefix(name).len()..).unwrap_or_default()
}

/// The number at the end of a file stem (`pose_fPe_12` → 12), for natural ordering and
/// pairing.
fn trailing_number(name: &str) -> Option<u64> {
    trailing_digits(name).parse().ok()
}

/// A file stem without its trailing number: `pose_fPe_12` → `pose_fPe_`.
fn prefix(stem: &str) -> &str {
    stem.trim_end_matches(|c: char| c.is_ascii_digit())
}

/// A directory of ViSP pose files, ordered by the number in their names. ViSP keeps hand
/// (`pose_fPe_k`, in current ViSP `pose_rPe_k`) and eye (`pose_cPo_k`) files side by side:
/// with several name prefixes, the role picks `fPe`/`rPe` or `cPo`, or `only_prefix` the one
/// given.
pub(crate) fn read_visp_directory(dir: &Path, options: &ReadOptions) -> Result<PoseStream> {
    read_visp_files(dir, options, None)
}

/// The poses of the files next to `file` whose names differ from its name only in the number:
/// opening one of ViSP's pose files opens its whole sequence.
pub(crate) fn read_visp_siblings(file: &Path, options: &ReadOptions) -> Option<Result<PoseStream>> {
    let stem = file.file_stem()?.to_str()?;
    let dir = file
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    (trailing_number(stem).is_some()).then(|| read_visp_files(dir, options, Some(prefix(stem))))
}

fn read_visp_files(
    dir: &Path,
    options: &ReadOptions,
    only_prefix: Option<&str>,
) -> Result<PoseStream> {
    let io_error = |source| Error::Io {
        path: dir.to_path_buf(),
        source,
    };
    let all: Vec<(String, Option<u64>, std::path::PathBuf)> = std::fs::read_dir(dir)
        .map_err(io_error)?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml"))
        })
        // A pipe or a device among the pose files would block or never end; the hash of the
        // folder covers its regular files only, and so does the reading.
        .filter(|p| p.is_file())
        .filter_map(|p| {
            let stem = p.file_stem()?.to_str()?.to_string();
            let number = trailing_number(&stem);
            Some((prefix(&stem).to_string(), number, p))
        })
        .collect();
    if all.is_empty() {
        return Err(parse_error(
            dir,
            0,
            "the directory holds no pose files (ViSP's pose_fPe_1.yaml, pose_cPo_1.yaml, …, or \
             other .yaml files): give the directory or a file of the recording"
                .into(),
        ));
    }
    let mut prefixes: Vec<&str> = all.iter().map(|(p, _, _)| p.as_str()).collect();
    prefixes.sort_unstable();
    prefixes.dedup();
    // Older ViSP names the robot poses fPe (flange), current ViSP rPe (reference).
    let hand_keys: &[&str] = &["fPe", "rPe"];
    let keys: &[&str] = match options.role {
        Some(Role::Eye) => &["cPo"],
        _ => hand_keys,
    };
    let wanted = match (only_prefix, prefixes.as_slice()) {
        (Some(p), _) => p.to_string(),
        (None, [one]) => {
            // A folder of only the other role's files is the wrong folder, not this role's poses.
            let other: &[&str] = if keys == hand_keys {
                &["cPo"]
            } else {
                hand_keys
            };
            if other.iter().any(|key| one.contains(key)) && !keys.iter().any(|k| one.contains(k)) {
                return Err(parse_error(
                    dir,
                    0,
                    format!(
                        "the directory holds only {one}… files, which are ViSP's {} poses, but \
                         it was given for the {} poses: give the folder or a file of the {} \
                         poses ({}…)",
                        if keys == hand_keys { "eye" } else { "hand" },
                        if keys == hand_keys { "hand" } else { "eye" },
                        if keys == hand_keys { "hand" } else { "eye" },
                        keys.join("…/"),
                    ),
                ));
            }
            (*one).to_string()
        }
        (None, many) => {
            let matching: Vec<&&str> = many
                .iter()
                .filter(|p| keys.iter().any(|key| p.contains(key)))
                .collect();
            match matching.as_slice() {
                [one] => (**one).to_string(),
                _ => {
                    return Err(parse_error(
                        dir,
                        0,
                        format!(
                            "the directory holds pose files named {}: give one of the files \
                             (its sequence is read) instead of the directory",
                            many.iter()
                                .map(|p| format!("{p}…"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                }
            }
        }
    };
    let mut files: Vec<(Option<u64>, std::path::PathBuf)> = all
        .into_iter()
        .filter(|(p, _, _)| *p == wanted)
        .map(|(_, n, p)| (n, p))
        .collect();
    files.sort();
    for (number, file) in &files {
        let stem = file
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default();
        if number.is_none() && !trailing_digits(stem).is_empty() {
            return Err(parse_error(
                file,
                0,
                format!(
                    "the number in the name `{}` is larger than {}: number the pose files \
                     1, 2, 3, …",
                    super::text::shorten(stem),
                    u64::MAX
                ),
            ));
        }
    }
    if let Some((a, b)) = files.windows(2).find_map(|w| match w {
        [(Some(x), a), (Some(y), b)] if x == y => Some((a, b)),
        _ => None,
    }) {
        return Err(parse_error(
            b,
            0,
            format!(
                "{} and {} carry the same number: each pose file needs its own (rename or remove \
                 one)",
                a.display(),
                b.display()
            ),
        ));
    }
    let numbered = files.iter().all(|(n, _)| n.is_some());
    if files.len() > MAX_POSES {
        return Err(parse_error(
            dir,
            0,
            format!(
                "{} pose files, more than the {MAX_POSES} poses handeye reads",
                files.len()
            ),
        ));
    }
    let mut poses = Vec::with_capacity(files.len());
    for (k, (number, file)) in files.iter().enumerate() {
        let text = read_text_file(file)?;
        let docs = load(&text, file)?;
        let line = nth(&occurrence_lines(&text, "data"), 0);
        let doc = docs.first().unwrap_or(&Yaml::Null);
        let pose = visp(doc).map_err(|m| parse_error(file, line, m))?;
        let stamped = StampedPose {
            time: None,
            pose,
            // In a directory the pose's place in the order stands in for a line.
            line: k + 1,
            key: number.filter(|_| numbered),
        };
        // Checked here too, so that the error names the file rather than the folder.
        super::text::check_magnitudes(&stamped).map_err(|m| parse_error(file, line, m))?;
        poses.push(stamped);
    }
    finish(dir, Format::Visp, poses, Vec::new(), options.scale)
}
