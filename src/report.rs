//! The result and its forms: the JSON export (also the app's), ground-truth files, TUM output
//! for synthetic data, and the plain-text summary.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde_json::{Map, Value, json};

use crate::config::Config;
use crate::error::{Error, Result};
use crate::evaluate::TruthErrors;
use crate::input::InputFile;
use crate::pipeline::Calibration;
use crate::pose::Setup;
use crate::recording::Recording;

/// The tool's version, written into every result.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// What `a_from_b` means, written into every JSON file.
pub const NAMING: &str = "a_from_b maps coordinates in frame b into frame a";

/// How the Cardan angles of the error columns are defined.
pub const CARDAN: &str = "difference rotation R = Rz(z) * Ry(y) * Rx(x): about x first, then y, \
                          then z, all about fixed axes; absolute values, degrees";

/// A transform as `{"matrix": 4×4 row-major, "translation": [x,y,z], "quaternion_xyzw": [...]}`.
pub fn transform_json(pose: &Isometry3<f64>) -> Value {
    let m = pose.to_homogeneous();
    let matrix: Vec<Vec<f64>> = (0..4)
        .map(|r| (0..4).map(|c| m[(r, c)]).collect())
        .collect();
    let q = pose.rotation.quaternion();
    json!({
        "matrix": matrix,
        "translation": [pose.translation.x, pose.translation.y, pose.translation.z],
        "quaternion_xyzw": [q.i, q.j, q.k, q.w],
    })
}

/// The result JSON: X and its inverse, conventions (with what detection found), units,
/// parameters, counts, errors, inputs, the time offset, and every warning of the recording and
/// the calibration.
pub fn result_json(
    calibration: &Calibration,
    config: &Config,
    inputs: &[InputFile],
    recording: Option<&Recording>,
) -> Value {
    let verdict = calibration.verdict.as_ref();
    let setup = config.conventions.setup;
    let units = recording.map(|r| r.units);
    let mut root = Map::new();
    root.insert("tool".into(), json!("handeye"));
    root.insert("version".into(), json!(VERSION));
    if let Some(v) = verdict {
        root.insert("verdict".into(), json!(v));
    }
    root.insert(setup.result_name().into(), transform_json(&calibration.x));
    root.insert(
        setup.inverse_name().into(),
        transform_json(&calibration.x.inverse()),
    );
    root.insert(
        "units".into(),
        json!({
            "translation": units.map_or("the length unit of the input poses", |u| u.name()),
            "translation_source": units.map(|u| u.source),
            "camera_to_pattern_distance": units.map(|u| u.camera_distance),
            "angles": "degrees",
            "quaternion": "unit quaternion, components x y z w",
        }),
    );
    let mut conventions = conventions_json(config);
    if let (Some(d), Some(object)) = (
        recording.and_then(|r| r.detection.as_ref()),
        conventions.as_object_mut(),
    ) {
        object.insert(
            "detection".into(),
            detection_json(d, units.map_or("units", |u| u.name())),
        );
    }
    root.insert("conventions".into(), conventions);
    let pairing = recording.map(|r| &r.pairing);
    root.insert(
        "time_offset_s".into(),
        json!(pairing.and_then(|p| p.time_offset_s)),
    );
    if let Some(a) = recording.and_then(|r| r.alignment.as_ref()) {
        root.insert("time_alignment".into(), json!(a));
    }
    root.insert("selection".into(), json!(calibration.method.name()));
    root.insert("solver".into(), json!(config.solver.name()));
    root.insert("parameters".into(), json!(config));
    root.insert("counts".into(), json!(calibration.counts));
    root.insert("errors".into(), json!(calibration.errors));
    if let Some(truth) = &calibration.truth {
        root.insert("truth_errors".into(), json!(truth));
    }
    root.insert("coverage".into(), json!(calibration.coverage));
    if let Some(c) = &calibration.consistency {
        root.insert(
            "consistency".into(),
            json!({
                "examined": c.examined,
                "rejected": c.rejected(),
                "rejected_angle": c.rejected_angle,
                "rejected_pitch": c.rejected_pitch,
                "angle_tolerance_deg": c.angle_tolerance_deg,
                "pitch_tolerance": c.pitch_tolerance,
                "automatic": c.automatic,
                "median_angle_gap_deg": c.median_angle_gap_deg,
                "median_pitch_gap": c.median_pitch_gap,
            }),
        );
    }
    if let Some(r) = &calibration.robust {
        root.insert("robust".into(), json!(r));
    }
    if let Some(r) = &calibration.refinement {
        root.insert("refinement".into(), json!(r));
    }
    if let Some(f) = &calibration.frame_fit {
        root.insert("frame_fit".into(), json!(f));
        // The selection's own X, before the final fit: what Table 1 compares.
        let mut selected = transform_json(&calibration.selected.x);
        if let Some(object) = selected.as_object_mut() {
            object.insert("errors".into(), json!(calibration.selected.errors));
            if let Some(t) = &calibration.selected.truth {
                object.insert("truth_errors".into(), json!(t));
            }
        }
        root.insert("before_frame_fit".into(), selected);
    }
    if let Some(u) = &calibration.uncertainty {
        root.insert("uncertainty".into(), json!(u));
    }
    root.insert("seconds".into(), json!(calibration.seconds));
    root.insert(
        "inputs".into(),
        Value::Array(
            inputs
                .iter()
                .map(|f| json!({"role": f.role, "path": f.path.display().to_string(), "sha256": f.sha256}))
                .collect(),
        ),
    );
    let warnings: Vec<&String> = recording
        .map(|r| r.warnings.as_slice())
        .unwrap_or_default()
        .iter()
        .chain(&calibration.warnings)
        .collect();
    root.insert("warnings".into(), json!(warnings));
    Value::Object(root)
}

/// The conventions block written into every JSON file.
pub fn conventions_json(config: &Config) -> Value {
    let c = &config.conventions;
    json!({
        "naming": NAMING,
        "hand_poses": c.hand_poses,
        "eye_poses": c.eye_poses,
        "setup": c.setup,
        "relative_motions": relative_motions(c.setup),
        "cardan": CARDAN,
    })
}

/// What the relative motions A and B are for a mounting.
pub fn relative_motions(setup: Setup) -> &'static str {
    match setup {
        Setup::EyeInHand => {
            "A = gripper_j_from_gripper_i, B = camera_j_from_camera_i, A X = X B with X = \
             gripper_from_camera"
        }
        Setup::EyeToHand => {
            "A = base_from_gripper_j * gripper_from_base_i (the base's motion seen from the \
             gripper), B = camera_j_from_camera_i, A X = X B with X = base_from_camera"
        }
    }
}

/// What detection found: every reading with its residual and the X it gives, the choice and
/// its reasons.
pub fn detection_json(d: &crate::detect::Detection, unit: &str) -> Value {
    let reading = |c: &crate::pose::Conventions| json!({"hand_poses": c.hand_poses, "eye_poses": c.eye_poses, "setup": c.setup});
    json!({
        "mode": d.mode,
        "chosen": reading(&d.chosen),
        "given": reading(&d.given),
        "tied": d.tied.as_ref().map(reading),
        "classes_separated_by": d.separation,
        "clear": d.clear,
        "contradicted": d.contradicted,
        "reasons": d.reasons,
        "doubts": d.doubts,
        "unit_ratio": d.unit_ratio,
        "candidates": d.candidates.iter().map(|c| json!({
            "hand_poses": c.conventions.hand_poses,
            "eye_poses": c.conventions.eye_poses,
            "setup": c.conventions.setup,
            "fits": c.fits,
            "rotation_residual_deg": c.rotation_residual_deg,
            "translation_residual": c.translation_residual,
            "x_translation_length": c.x_length(),
            "mounted_length": c.mounted_length,
            "fixed_length": c.fixed_length,
            "eye_off_axis_deg": c.eye_off_axis_deg,
            "meaning": crate::detect::meaning(c, unit),
        })).collect::<Vec<_>>(),
    })
}

/// The conventions in one line: what was read how, and why.
pub fn conventions_line(d: &crate::detect::Detection, units: &crate::recording::Units) -> String {
    let mut line = format!("conventions: {}", crate::detect::describe(&d.chosen));
    if let Some(c) = d.chosen_candidate() {
        let _ = write!(line, "; X is {}", crate::detect::meaning(c, units.name()));
    }
    line.push_str(match (d.mode, d.chosen == d.given, d.clear) {
        (crate::detect::Mode::Given, ..) => " (as given)",
        (_, false, _) => " (detected)",
        (_, true, true) => " (as declared or the defaults, and the data agree)",
        (_, true, false) => " (as declared or the defaults: the data cannot tell)",
    });
    for reason in &d.reasons {
        let _ = write!(line, "\n  because {reason}");
    }
    for doubt in &d.doubts {
        let _ = write!(line, "\n  ? {doubt}");
    }
    line
}

/// A ground-truth file: `{"gripper_from_camera": {"matrix": ...}}` (or `base_from_camera`).
pub fn truth_json(x: &Isometry3<f64>, config: &Config) -> Value {
    let mut root = Map::new();
    root.insert(
        config.conventions.setup.result_name().into(),
        transform_json(x),
    );
    root.insert("conventions".into(), conventions_json(config));
    root.insert("units".into(), json!({"translation": "mm"}));
    Value::Object(root)
}

/// Writes a file by writing a temporary file beside it and renaming it over the target, so a
/// crash never leaves a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let target = output_target(path)?;
    let write_error =
        |source: std::io::Error| output_error(path, format!("cannot write it: {source}"));
    let mut temporary = output_temporary(&target, "")?;
    temporary.write_all(bytes).map_err(write_error)?;
    temporary.as_file().sync_all().map_err(write_error)?;
    temporary
        .persist(&target)
        .map_err(|e| write_error(e.error))?;
    Ok(())
}

fn output_error(path: &Path, message: String) -> Error {
    Error::Output {
        path: path.to_path_buf(),
        message,
    }
}

/// Checks an output path before anything is written: a regular file that is not read-only,
/// or a new name in a folder that exists. Returns the file to replace: a symbolic link's
/// target, so that the link stays.
pub fn output_target(path: &Path) -> Result<PathBuf> {
    if path.as_os_str().to_string_lossy().ends_with('/') || path.is_dir() {
        return Err(output_error(
            path,
            "is a folder: give a file name inside it".into(),
        ));
    }
    match std::fs::metadata(path) {
        Ok(meta) if !meta.is_file() => {
            return Err(output_error(
                path,
                "is not a regular file (a device, a pipe or a socket), and handeye writes only \
                 regular files: choose another name"
                    .into(),
            ));
        }
        Ok(meta) if meta.permissions().readonly() => {
            return Err(output_error(
                path,
                "is read-only, and handeye does not replace it: make it writable or choose \
                 another name"
                    .into(),
            ));
        }
        Ok(_) => return std::fs::canonicalize(path).map_err(|e| output_error(path, e.to_string())),
        Err(_) => {}
    }
    // A link to nothing: the rename would replace the link itself, and another output naming
    // the missing target would not be recognised as the same file.
    if let Ok(link) = std::fs::read_link(path) {
        return Err(output_error(
            path,
            format!(
                "is a symbolic link to {}, which does not exist: create the target first or \
                 remove the link",
                link.display()
            ),
        ));
    }
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(output_error(
            path,
            format!(
                "cannot be written: the folder {} does not exist (create it first)",
                dir.display()
            ),
        ));
    }
    Ok(path.to_path_buf())
}

/// [`output_target`], and whether its folder takes a new file (read-only, /sys, /proc): what
/// the command line checks before a calculation, so that it does not end in a failed write.
/// The probe file is removed when dropped; `write_atomic` needs none, its temporary file is
/// the test.
pub fn check_output(path: &Path) -> Result<()> {
    let target = output_target(path)?;
    let dir = folder_of(&target);
    output_builder()
        .prefix(".handeye-probe.")
        .tempfile_in(dir)
        .map_err(|e| output_error(path, format!("cannot write beside it: {e}")))?;
    Ok(())
}

/// What an output is, to tell a file of the same kind (replaced) from any other (kept).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// A result JSON (`calibrate --out`, Export).
    Result,
    /// A session JSON.
    Session,
    /// The sweep's CSV.
    SweepCsv,
    /// The sweep's plot, PNG or SVG.
    Plot,
    /// X in a robot's format (`calibrate --export`).
    Export,
}

/// Refuses to replace an existing file that is not handeye's output of this kind: an output
/// name mistyped as a pose file or a document should not cost that file. Empty files and
/// handeye's own outputs are replaced; nothing is read past the first 16 MiB.
pub fn refuse_foreign(path: &Path, kind: OutputKind) -> Result<()> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    if !meta.is_file() || meta.len() == 0 {
        return Ok(());
    }
    let limit = crate::session::MAX_SESSION_BYTES as u64;
    let mut head = Vec::new();
    {
        use std::io::Read as _;
        let file = std::fs::File::open(path).map_err(|e| output_error(path, e.to_string()))?;
        file.take(limit)
            .read_to_end(&mut head)
            .map_err(|e| output_error(path, e.to_string()))?;
    }
    let json_with = |key: &str| {
        serde_json::from_slice::<Value>(&head)
            .ok()
            .is_some_and(|v| v.get(key).is_some())
    };
    let ours = match kind {
        OutputKind::Result => json_with("conventions"),
        OutputKind::Session => json_with("handeye_session"),
        OutputKind::SweepCsv => head.starts_with(b"metric,codebook,used,"),
        OutputKind::Plot => {
            head.starts_with(b"\x89PNG")
                || String::from_utf8_lossy(&head[..head.len().min(4096)]).contains("<svg")
        }
        // Every exported file says what it holds in its first lines.
        OutputKind::Export => crate::export::is_export(&head),
    };
    if ours {
        return Ok(());
    }
    Err(output_error(
        path,
        format!(
            "exists and is not a {} of handeye's, and handeye does not replace other files: \
             choose another name, or remove it first",
            match kind {
                OutputKind::Result => "result JSON",
                OutputKind::Session => "session",
                OutputKind::SweepCsv => "sweep CSV",
                OutputKind::Export => "robot export",
                OutputKind::Plot => "plot",
            }
        ),
    ))
}

/// The folder a file is in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Temporary files of runs killed before they renamed them are removed after this long.
const STALE_TEMPORARY: std::time::Duration = std::time::Duration::from_secs(600);

/// The temporary file an output is written into before it is renamed over `target`: beside
/// it, named `.{name}.XXXXXX.handeye-tmp{suffix}`, so that the leftovers of a killed run are
/// recognised and removed by the next write of the same output.
pub fn output_temporary(target: &Path, suffix: &str) -> Result<tempfile::NamedTempFile> {
    let dir = folder_of(target);
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // The temporary name must fit where the target's name fits (255 bytes).
    let short: String = name.chars().take(64).collect();
    let prefix = format!(".{short}.");
    let tail = format!(".handeye-tmp{suffix}");
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries.flatten() {
            let file = entry.file_name().to_string_lossy().into_owned();
            let stale = entry
                .metadata()
                .ok()
                .and_then(|m| m.modified().ok())
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age > STALE_TEMPORARY);
            if file.starts_with(&prefix) && file.ends_with(&tail) && stale {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    output_builder()
        .prefix(&prefix)
        .suffix(&tail)
        .tempfile_in(dir)
        .map_err(|e| output_error(target, format!("cannot write beside it: {e}")))
}

/// A temporary-file builder for outputs: readable by others like any file a program writes
/// (tempfile's default is private).
pub fn output_builder() -> tempfile::Builder<'static, 'static> {
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    builder
}

/// Poses as a TUM trajectory (`timestamp tx ty tz qx qy qz qw`, read back bit for bit by the
/// TUM reader) under `header` as comment lines: the pose writer's TUM with a header.
pub fn tum_text(times: &[f64], poses: &[Isometry3<f64>], header: &str) -> Result<String> {
    let stamped: Vec<crate::pose::StampedPose> = times
        .iter()
        .zip(poses)
        .enumerate()
        .map(|(k, (t, pose))| crate::pose::StampedPose {
            time: Some(*t),
            pose: *pose,
            line: k + 1,
            key: None,
        })
        .collect();
    let mut text: String = header.lines().map(|line| format!("# {line}\n")).collect();
    text.push_str(&crate::pose::write_poses(
        crate::pose::Format::Tum,
        &stamped,
    )?);
    Ok(text)
}

/// A short human-readable summary of a calibration: the verdict first, then X, the counts, the
/// checks, the errors, the uncertainty and the coverage, lengths in the recording's unit.
pub fn summary(
    calibration: &Calibration,
    config: &Config,
    recording: Option<&Recording>,
) -> String {
    let verdict = calibration.verdict.as_ref();
    let setup = config.conventions.setup;
    let unit = recording.map_or("units", |r| r.units.name());
    let x = &calibration.x;
    let m = x.to_homogeneous();
    let q = x.rotation.quaternion();
    let c = &calibration.counts;
    let e = &calibration.errors;
    let mut s = String::new();
    if let Some(v) = verdict {
        s.push_str(&v.text());
    }
    let _ = writeln!(
        s,
        "{} ({}, solver {}{}), translation in {}:",
        setup.result_name(),
        calibration.method.name(),
        config.solver.name(),
        if calibration.frame_fit.is_some() {
            ", then fitted over every frame"
        } else {
            ""
        },
        recording.map_or("the input's unit".to_string(), |r| r.units.describe())
    );
    for r in 0..4 {
        let _ = writeln!(
            s,
            "  [{:>12.6} {:>12.6} {:>12.6} {:>12.6}]",
            m[(r, 0)],
            m[(r, 1)],
            m[(r, 2)],
            m[(r, 3)]
        );
    }
    let _ = writeln!(
        s,
        "  translation [{:.6}, {:.6}, {:.6}] {unit}  quaternion xyzw [{:.8}, {:.8}, {:.8}, {:.8}]",
        x.translation.x, x.translation.y, x.translation.z, q.i, q.j, q.k, q.w
    );
    let _ = writeln!(
        s,
        "motions: {} frames, {} relative, {} after θt = {}°, {} used ({} distinct)",
        c.frames,
        c.relative,
        c.preselected,
        crate::numeric::short_number(config.theta_t_deg),
        c.used,
        c.distinct
    );
    if let Some(k) = &calibration.consistency {
        let _ = writeln!(s, "{}", consistency_line(k, unit));
    }
    if let Some(r) = &calibration.robust {
        let _ = writeln!(s, "{}", robust_line(r, unit));
    }
    if let Some(r) = &calibration.refinement {
        let _ = writeln!(s, "{}", refinement_line(r, unit));
    }
    if let Some(f) = &calibration.frame_fit {
        let _ = writeln!(s, "{}", frame_fit_line(f, unit));
    }
    // Motions without translation leave the translation error undefined (JSON null), not NaN%.
    let translation =
        if e.translation_percent.is_finite() && e.translation_direction_deg.is_finite() {
            format!(
                "translation {:.3}% (direction {:.3}°)",
                e.translation_percent, e.translation_direction_deg
            )
        } else {
            "translation not measured (the motions do not translate)".to_string()
        };
    let _ = writeln!(
        s,
        "errors over {} random movements: {translation}, rotation {:.5} (quaternion), Cardan x \
         {:.3}° y {:.3}° z {:.3}°",
        e.samples,
        e.rotation.quaternion,
        e.rotation.cardan_deg[0],
        e.rotation.cardan_deg[1],
        e.rotation.cardan_deg[2]
    );
    if let Some(t) = &calibration.truth {
        let _ = writeln!(
            s,
            "against the truth: translation {} ({:.4} {unit}), rotation {:.5} (quaternion, \
             {:.4}°)",
            if t.translation_percent.is_finite() {
                format!("{:.3}%", t.translation_percent)
            } else {
                "of a zero truth".to_string()
            },
            t.translation_abs,
            t.rotation.quaternion,
            t.rotation_angle_deg
        );
    }
    if let Some(u) = &calibration.uncertainty {
        s.push_str(&uncertainty_summary(u, x, unit));
    }
    let _ = writeln!(s, "time: {:.1} ms", calibration.seconds * 1e3);
    s.push_str(&coverage_summary(&calibration.coverage));
    s
}

/// The final fit over every frame in one line.
pub fn frame_fit_line(f: &crate::solve::frames::FrameFit, unit: &str) -> String {
    format!(
        "fitted over every frame: {} of {} frames within their noise (per axis {:.3}° and {:.4} \
         {unit}); X moved by {:.4}° and {:.4} {unit} from the selection's solution",
        f.inliers,
        f.frames,
        f.rotation_noise_deg,
        f.translation_noise,
        f.rotation_change_deg,
        f.translation_change
    )
}

/// The consistency filter's result in one line, lengths in `unit`.
pub fn consistency_line(c: &crate::consistency::Consistency, unit: &str) -> String {
    format!(
        "consistency: {} of {} motions rejected ({} by rotation angle, {} by screw pitch); \
         tolerances {}° and {} {unit}{}",
        c.rejected(),
        c.examined,
        c.rejected_angle,
        c.rejected_pitch,
        crate::numeric::fixed(c.angle_tolerance_deg, 3),
        crate::numeric::fixed(c.pitch_tolerance, 4),
        if c.automatic {
            format!(
                " (5σ of the median gaps {:.3}° / {:.4} {unit})",
                c.median_angle_gap_deg, c.median_pitch_gap
            )
        } else {
            String::new()
        }
    )
}

/// The rows Table 1 adds below the selections' own, the same in the command line and the
/// window: the chosen method's X after the final fit over every frame, and each X against the
/// ground truth.
#[derive(Debug, Clone, Default)]
pub struct TableExtras<'a> {
    /// "vq + all frames" and the chosen calibration, when the final fit ran.
    pub final_fit: Option<(String, &'a Calibration)>,
    /// "gt, vq" and so on: each selection's own X against the truth, in the rows' order.
    pub truth: Vec<(String, &'a Calibration, TruthErrors)>,
    /// "gt, vq + all frames": the final X against the truth.
    pub final_truth: Option<(String, &'a Calibration, TruthErrors)>,
}

/// The extra rows of Table 1 for the selections' calibrations (in their order) and the chosen
/// method's.
pub fn table_extras<'a>(
    selections: impl IntoIterator<Item = &'a Calibration>,
    chosen: Option<&'a Calibration>,
) -> TableExtras<'a> {
    let chosen = chosen.filter(|c| c.frame_fit.is_some());
    let final_name = |c: &Calibration| format!("{} + all frames", c.method.name());
    TableExtras {
        final_fit: chosen.map(|c| (final_name(c), c)),
        truth: selections
            .into_iter()
            .filter_map(|c| {
                let t = c.selected.truth?;
                Some((format!("gt, {}", c.method.name()), c, t))
            })
            .collect(),
        final_truth: chosen.and_then(|c| Some((format!("gt, {}", final_name(c)), c, c.truth?))),
    }
}

/// The bootstrap's resamples, blocks and failures, for a heading: "200 bootstrap resamples in
/// blocks of 5 consecutive frames, as long as their errors stay correlated".
pub fn uncertainty_heading(u: &crate::uncertainty::Uncertainty) -> String {
    let mut s = format!("{} bootstrap resamples", u.samples);
    if u.block_frames > 1 {
        let _ = write!(
            s,
            " in blocks of {} consecutive frames, as long as their errors stay correlated",
            u.block_frames
        );
    }
    if u.failed > 0 {
        let _ = write!(s, ", {} failed", u.failed);
    }
    s
}

/// One axis of the bootstrap's intervals, as the summary and the window show it.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyRow {
    /// "x", "y" or "z".
    pub axis: &'static str,
    /// The estimate with its standard deviation: "12.345 ± 0.012", or "± 0.0123°" for a
    /// rotation (about X's own axes, from the estimate).
    pub estimate: String,
    /// The 95 % interval: "[12.321, 12.369]", or "[-0.0241°, +0.0239°]".
    pub interval: String,
}

/// The bootstrap's intervals, the translation's three axes in `unit` (to a micrometre) and the
/// rotation's three in degrees.
pub fn uncertainty_rows(
    u: &crate::uncertainty::Uncertainty,
    x: &Isometry3<f64>,
    unit: &str,
) -> ([UncertaintyRow; 3], [UncertaintyRow; 3]) {
    const AXES: [&str; 3] = ["x", "y", "z"];
    let d = micrometre_decimals(unit);
    let t = x.translation.vector;
    let translation = std::array::from_fn(|k| {
        let i = &u.translation[k];
        UncertaintyRow {
            axis: AXES[k],
            estimate: format!("{:.d$} ± {:.d$}", t[k], i.std),
            interval: format!("[{:.d$}, {:.d$}]", i.low, i.high),
        }
    });
    let rotation = std::array::from_fn(|k| {
        let i = &u.rotation_deg[k];
        UncertaintyRow {
            axis: AXES[k],
            estimate: format!("± {:.4}°", i.std),
            interval: format!("[{:+.4}°, {:+.4}°]", i.low, i.high),
        }
    });
    (translation, rotation)
}

/// The bootstrap's intervals: one line for the translation, one for the rotation.
pub fn uncertainty_summary(
    u: &crate::uncertainty::Uncertainty,
    x: &Isometry3<f64>,
    unit: &str,
) -> String {
    let mut s = format!(
        "uncertainty ({}): 1σ and 95% intervals\n",
        uncertainty_heading(u)
    );
    let (translation, rotation) = uncertainty_rows(u, x, unit);
    let join = |rows: &[UncertaintyRow], prefix: &str| {
        rows.iter()
            .map(|r| format!("{prefix}{} {} {}", r.axis, r.estimate, r.interval))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(s, "  translation ({unit}): {}", join(&translation, ""));
    let _ = writeln!(s, "  rotation: {}", join(&rotation, "about "));
    for line in [few_resamples(u), far_resamples(u)].into_iter().flatten() {
        let _ = writeln!(s, "  ! {line}");
    }
    s
}

/// Fewer resamples than this put the 2.5th and 97.5th percentiles at or next to the extremes.
pub const FEW_RESAMPLES: usize = 40;

/// What intervals from too few resamples are worth, when there were too few.
pub fn few_resamples(u: &crate::uncertainty::Uncertainty) -> Option<String> {
    (u.samples < FEW_RESAMPLES).then(|| {
        format!(
            "{} resamples are too few for 95% intervals: each is about the range of the \
             resamples, and the 1σ figures are rough; 200 is a good start",
            u.samples
        )
    })
}

/// What a few resamples far outside the intervals mean, when there are any.
pub fn far_resamples(u: &crate::uncertainty::Uncertainty) -> Option<String> {
    let far = (u.translation.iter().chain(&u.rotation_deg))
        .map(|i| i.far)
        .max()
        .filter(|&far| far > 0)?;
    Some(format!(
        "on the worst axis {far} of {} resamples lie more than three interval widths outside \
         its 95% interval: the 1σ figures are mostly theirs; in some resamples the motions \
         hardly pin X down",
        u.samples
    ))
}

/// Decimals that show a length in `unit` to a micrometre (in metres as in millimetres).
pub fn micrometre_decimals(unit: &str) -> usize {
    if unit == "m" { 6 } else { 3 }
}

/// The time alignment in one line.
pub fn alignment_line(a: &crate::timing::TimeAlignment) -> String {
    let [low, high] = a.interval_s;
    format!(
        "time offset: {:+.4} s added to the eye timestamps (estimated: where the rotation \
         residual is lowest, {:.3}° against {:.3}° without an offset; within 2σ of it from \
         {:+.4} to {:+.4} s{})",
        a.offset_s,
        a.residual_deg,
        a.residual_at_zero_deg,
        low,
        high,
        match a.correlation_offset_s {
            Some(peak) => format!(
                "; the angular speeds correlate best, {:.2}, at {peak:+.4} s",
                a.correlation
            ),
            None => String::new(),
        }
    )
}

/// RANSAC's result in one line, lengths in `unit`.
pub fn robust_line(r: &crate::solve::robust::Robust, unit: &str) -> String {
    format!(
        "robust: {} of {} motions are inliers after {} hypotheses (thresholds {}° and {} {unit})",
        r.inliers,
        r.motions,
        r.hypotheses,
        crate::numeric::fixed(r.rotation_threshold_deg, 3),
        crate::numeric::fixed(r.translation_threshold, 4)
    )
}

/// Refinement's result in one line, lengths in `unit`.
pub fn refinement_line(r: &crate::solve::refine::Refinement, unit: &str) -> String {
    format!(
        "refined: cost {:.4} → {:.4} (residual scales {:.4}° and {:.4} {unit}), X moved by \
         {:.4}° and {:.4} {unit}",
        r.cost_before,
        r.cost_after,
        r.rotation_scale.to_degrees(),
        r.translation_scale,
        r.rotation_change_deg,
        r.translation_change
    )
}

/// The coverage report in a few lines.
pub fn coverage_summary(coverage: &crate::coverage::Coverage) -> String {
    let [l1, l2, l3] = coverage.scatter_eigenvalues;
    let mut s = format!(
        "coverage: {}: axis spread {l1:.2} / {l2:.2} / {l3:.2} (0.33 each when even), largest gap \
         between axes {:.0}°, median rotation {:.0}°, σ6/σ1 of the solver's system {:.1e}\n",
        coverage.verdict.word(),
        coverage.largest_gap_deg,
        coverage.median_angle_deg,
        coverage.conditioning
    );
    for warning in &coverage.warnings {
        let _ = writeln!(s, "  ! {warning}");
    }
    s
}
