//! The input files: what each is for, a record of its bytes for results and sessions, and
//! reading a file, once, into the pose streams or the ground truth it holds. The command line,
//! the app (also while it follows growing files) and sessions read their files through here,
//! so that the three read a file alike; [`crate::recording::prepare`] takes it from there.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::pose::{self, PoseStream, ReadOptions, Role, Setup};

/// What an input file is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputRole {
    /// The robot's or tracker's poses.
    Hand,
    /// The camera's poses against the pattern.
    Eye,
    /// The ground-truth X.
    Truth,
}

impl InputRole {
    /// Every role, in the order results list them.
    pub const ALL: [InputRole; 3] = [InputRole::Hand, InputRole::Eye, InputRole::Truth];

    /// The role's name in results, sessions and messages: "hand", "eye", "truth".
    pub fn name(self) -> &'static str {
        match self {
            InputRole::Hand => "hand",
            InputRole::Eye => "eye",
            InputRole::Truth => "truth",
        }
    }

    /// The role of a name (a session's), `None` for a role handeye does not use.
    pub fn from_name(name: &str) -> Option<InputRole> {
        InputRole::ALL.into_iter().find(|r| r.name() == name)
    }

    /// The pose stream a role's file holds (`None` for the truth).
    pub fn stream(self) -> Option<Role> {
        match self {
            InputRole::Hand => Some(Role::Hand),
            InputRole::Eye => Some(Role::Eye),
            InputRole::Truth => None,
        }
    }
}

impl From<Role> for InputRole {
    fn from(role: Role) -> InputRole {
        match role {
            Role::Hand => InputRole::Hand,
            Role::Eye => InputRole::Eye,
        }
    }
}

impl std::fmt::Display for InputRole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An input file as recorded in a result: its role, path and SHA-256.
#[derive(Debug, Clone, PartialEq)]
pub struct InputFile {
    /// What the file is for.
    pub role: InputRole,
    /// As given by the user.
    pub path: PathBuf,
    /// Hex SHA-256 of the content.
    pub sha256: String,
}

impl InputFile {
    /// Hashes a file, or for a directory (ViSP's pose files) the names and contents of its
    /// files in name order.
    pub fn new(role: InputRole, path: &Path) -> Result<InputFile> {
        Ok(InputFile {
            role,
            path: path.to_path_buf(),
            sha256: sha256_of(path)?,
        })
    }

    /// Records content that did not come from a file of its own (the bundled sample).
    pub fn from_bytes(role: InputRole, path: &Path, bytes: &[u8]) -> InputFile {
        InputFile {
            role,
            path: path.to_path_buf(),
            sha256: hex(&Sha256::digest(bytes)),
        }
    }
}

/// The hex SHA-256 of a file's content, or for a directory of the names and contents of its
/// files in name order.
pub fn sha256_of(path: &Path) -> Result<String> {
    let mut hasher = Sha256::new();
    if !path.is_dir() {
        hash_file(&mut hasher, path)?;
        return Ok(hex(&hasher.finalize()));
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    for file in &files {
        hasher.update(
            file.file_name()
                .map(|n| n.as_encoded_bytes())
                .unwrap_or_default(),
        );
        hash_file(&mut hasher, file)?;
    }
    Ok(hex(&hasher.finalize()))
}

/// Adds a file's content to a hash: a regular file streamed whole, whatever its size (a ROS 2
/// bag has gigabytes), anything else bounded like every read, so that a session naming
/// `/dev/zero` does not hang.
fn hash_file(hasher: &mut Sha256, path: &Path) -> Result<()> {
    use std::io::Read as _;
    if !path.is_file() {
        hasher.update(pose::read_bounded(path)?);
        return Ok(());
    }
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut buffer = vec![0u8; 1 << 20];
    loop {
        match file.read(&mut buffer) {
            Ok(0) => return Ok(()),
            Ok(n) => hasher.update(buffer.get(..n).unwrap_or_default()),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(io(e)),
        }
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .fold(String::with_capacity(2 * bytes.len()), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// How pose files are read: the options of every reader, with a scale per stream (the
/// command line's `--format`, `--quat-order`, … and `--hand-scale`/`--eye-scale`, the app's
/// reading options, a session's reading).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Reading {
    /// The options both streams are read with; their scale is 1 and their role unset.
    pub options: ReadOptions,
    /// The factor the hand translations are multiplied by.
    pub hand_scale: f64,
    /// The factor the eye translations are multiplied by.
    pub eye_scale: f64,
}

impl Default for Reading {
    fn default() -> Self {
        Reading {
            options: ReadOptions::default(),
            hand_scale: 1.0,
            eye_scale: 1.0,
        }
    }
}

impl Reading {
    /// The reader options for one stream.
    pub fn for_role(&self, role: Role) -> ReadOptions {
        ReadOptions {
            role: Some(role),
            scale: self.scale(role),
            ..self.options
        }
    }

    /// The scale of one stream.
    pub fn scale(&self, role: Role) -> f64 {
        match role {
            Role::Hand => self.hand_scale,
            Role::Eye => self.eye_scale,
        }
    }
}

/// One pose stream as read, with the record of its file.
#[derive(Debug, Clone)]
pub struct StreamInput {
    /// The poses.
    pub stream: PoseStream,
    /// The file they came from.
    pub record: InputFile,
}

/// A ground truth as read, with the record of its file.
#[derive(Debug, Clone)]
pub struct TruthInput {
    /// X in the pipeline's conventions and the file's unit.
    pub x: Isometry3<f64>,
    /// The length unit the file states (mm or m), if any.
    pub unit: Option<&'static str>,
    /// The file it came from.
    pub record: InputFile,
}

/// An input read once: its bytes hashed, and its text kept for every stream parsed from it.
/// Reading once matters for a pipe, which gives its content only once, for a file being
/// written meanwhile, and for a file of both streams, parsed twice from the same bytes.
#[derive(Debug, Clone)]
pub struct InputText {
    path: PathBuf,
    sha256: String,
    /// `None` for a directory of ViSP pose files, which the ViSP reader reads file by file.
    text: Option<String>,
    /// Whether one ViSP pose file stands for its numbered sequence beside it (a file read
    /// whole), or the text is all there is (the complete lines of a growing file).
    siblings: bool,
}

impl InputText {
    /// Reads a file (or hashes a directory of ViSP pose files).
    pub fn read(path: &Path) -> Result<InputText> {
        // Only a regular file or a folder is looked into: a pipe gives its bytes once.
        if (path.is_file() || path.is_dir()) && crate::bag::storage_of(path).is_some() {
            return Err(Error::Parse {
                path: path.to_path_buf(),
                line: 0,
                message: pose::BAG_AS_TEXT.into(),
            });
        }
        if path.is_dir() {
            return Ok(InputText {
                path: path.to_path_buf(),
                sha256: sha256_of(path)?,
                text: None,
                siblings: false,
            });
        }
        Ok(InputText {
            siblings: true,
            ..InputText::from_bytes(path, pose::read_bounded(path)?)?
        })
    }

    /// Takes bytes read by the caller (the complete lines of a growing file) as the content of
    /// `path`: all there is, so a single ViSP pose file does not stand for files beside it.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<InputText> {
        // The record of exactly these bytes, before they become the text (no copy).
        let sha256 = hex(&Sha256::digest(&bytes));
        Ok(InputText {
            path: path.to_path_buf(),
            sha256,
            text: Some(pose::text_from_bytes(bytes, path)?),
            siblings: false,
        })
    }

    /// The record of this content in a role.
    pub fn record(&self, role: InputRole) -> InputFile {
        InputFile {
            role,
            path: self.path.clone(),
            sha256: self.sha256.clone(),
        }
    }

    /// Parses one stream with the reading's options for it.
    pub fn stream(&self, role: Role, reading: &Reading) -> Result<StreamInput> {
        let options = reading.for_role(role);
        let stream = match &self.text {
            Some(text) if self.siblings => pose::parse_file_text(text, &self.path, &options)?,
            Some(text) => pose::parse_poses_with(text, &self.path, &options)?,
            None => pose::read_poses_with(&self.path, &options)?,
        };
        Ok(StreamInput {
            stream,
            record: self.record(role.into()),
        })
    }

    /// Parses the stream of `role` and, when the file's format holds both streams (OpenCV,
    /// MoveIt, easy_handeye2, a table of both), the other one too.
    pub fn streams(
        &self,
        role: Role,
        reading: &Reading,
    ) -> Result<(StreamInput, Option<StreamInput>)> {
        let this = self.stream(role, reading)?;
        if !this.stream.format.holds_both() {
            return Ok((this, None));
        }
        let other = match role {
            Role::Hand => Role::Eye,
            Role::Eye => Role::Hand,
        };
        Ok((this, Some(self.stream(other, reading)?)))
    }

    /// Parses the content as a ground-truth file of the given mounting.
    pub fn truth(&self, setup: Setup) -> Result<TruthInput> {
        let Some(text) = &self.text else {
            return Err(Error::Json {
                path: self.path.clone(),
                message: "is a folder: a ground truth is a JSON file".into(),
            });
        };
        let (x, unit) = pose::parse_truth_and_unit(text, &self.path, setup)?;
        Ok(TruthInput {
            x,
            unit,
            record: self.record(InputRole::Truth),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn role_names_round_trip_and_serialise_as_before() {
        for role in InputRole::ALL {
            assert_eq!(InputRole::from_name(role.name()), Some(role));
            assert_eq!(
                serde_json::to_string(&role).ok(),
                Some(format!("\"{}\"", role.name()))
            );
        }
        assert_eq!(InputRole::from_name("calibration"), None);
        assert_eq!(InputRole::from(Role::Eye).stream(), Some(Role::Eye));
        assert_eq!(InputRole::Truth.stream(), None);
    }

    #[test]
    fn a_file_of_both_streams_gives_both_from_one_read() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("handeye-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|source| Error::Io {
            path: dir.clone(),
            source,
        })?;
        let path = dir.join("samples.yaml");
        let rows = "- effector_wrt_world: [1, 0, 0, 0.1, 0, 1, 0, 0.2, 0, 0, 1, 0.3, 0, 0, 0, 1]\n  \
                    object_wrt_sensor: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0.5, 0, 0, 0, 1]\n\
                    - effector_wrt_world: [0, -1, 0, 0.4, 1, 0, 0, 0.5, 0, 0, 1, 0.6, 0, 0, 0, 1]\n  \
                    object_wrt_sensor: [0, 0, 1, 0.05, 0, 1, 0, 0, -1, 0, 0, 0.5, 0, 0, 0, 1]\n\
                    - effector_wrt_world: [1, 0, 0, 2, 0, 0, -1, 0.0, 0, 1, 0, 0.25, 0, 0, 0, 1]\n  \
                    object_wrt_sensor: [-1, 0, 0, 3, 0, -1, 0, 0.05, 0, 0, 1, 0.45, 0, 0, 0, 1]\n";
        std::fs::write(&path, rows).map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        let text = InputText::read(&path)?;
        let reading = Reading {
            eye_scale: 10.0,
            ..Reading::default()
        };
        let (eye, hand) = text.streams(Role::Eye, &reading)?;
        let _ = std::fs::remove_dir_all(&dir);
        let hand = hand.ok_or_else(|| Error::InvalidParameter("no hand stream".into()))?;
        assert_eq!(hand.record.role, InputRole::Hand);
        assert_eq!(eye.record.role, InputRole::Eye);
        assert_eq!(hand.record.sha256, eye.record.sha256);
        assert_eq!(hand.record.sha256, hex(&Sha256::digest(rows.as_bytes())));
        assert_eq!((hand.stream.poses.len(), eye.stream.poses.len()), (3, 3));
        // Each stream has its own scale.
        assert!((hand.stream.poses[2].pose.translation.x - 2.0).abs() < 1e-12);
        assert!((eye.stream.poses[2].pose.translation.x - 30.0).abs() < 1e-12);
        Ok(())
    }
}
