//! Sessions: everything needed to redo or review a calibration in one JSON file — the input
//! files with their SHA-256, how they were read, the parameters and the result. Opening a
//! session tells whether its inputs have changed or gone since it was saved. Sessions are
//! written atomically and never over one of their own inputs.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::{Error, Result};
use crate::input::{InputFile, InputRole, Reading};
use crate::pose::{ReadOptions, Role};
use crate::report::write_atomic;

/// The largest session file read.
pub const MAX_SESSION_BYTES: usize = 16 << 20;

/// The session format's version; a newer one is refused with a message rather than misread.
pub const SESSION_VERSION: u32 = 1;

/// One input file as it was when the session was saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionInput {
    /// "hand", "eye" or "truth".
    pub role: String,
    /// Absolute path (a directory for ViSP pose files).
    pub path: PathBuf,
    /// Hex SHA-256 of the content then.
    pub sha256: String,
}

impl SessionInput {
    /// The input's role, `None` for one handeye does not use (a hand-edited or foreign
    /// session), which is neither read nor hashed.
    pub fn role(&self) -> Option<InputRole> {
        InputRole::from_name(&self.role)
    }
}

/// How the inputs were read and thinned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionReading {
    /// Reader options of the hand file.
    pub hand: ReadOptions,
    /// Reader options of the eye file.
    pub eye: ReadOptions,
    /// Every k-th paired frame was kept (1: all).
    pub every: usize,
    /// The length unit the user declared for both streams ("mm" or "m"), which reopening
    /// takes again rather than detecting it anew; absent when none was declared.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub declared_unit: Option<String>,
    /// Where the streams were read in a ROS 2 bag, when the input is one (both inputs are then
    /// the bag).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bag: Option<crate::bag::BagSources>,
}

impl SessionReading {
    /// The reading of both streams, keeping every `every`-th frame.
    pub fn new(reading: &Reading, every: usize) -> SessionReading {
        SessionReading {
            hand: reading.for_role(Role::Hand),
            eye: reading.for_role(Role::Eye),
            every,
            declared_unit: None,
            bag: None,
        }
    }

    /// The same reading from a ROS 2 bag's streams.
    pub fn from_bag(self, bag: Option<crate::bag::BagSources>) -> SessionReading {
        SessionReading { bag, ..self }
    }

    /// The same reading with the length unit the user declared, if any.
    pub fn declaring(self, unit: Option<&str>) -> SessionReading {
        SessionReading {
            declared_unit: unit.map(str::to_string),
            ..self
        }
    }

    /// The declared unit as handeye names it (see [`SessionReading::validate`]).
    pub fn declared(&self) -> Option<&'static str> {
        self.declared_unit
            .as_deref()
            .and_then(crate::pose::length_unit)
    }

    /// How both streams are read: the hand's options (the two differ only in their scale,
    /// [`SessionReading::validate`]) with each stream's scale.
    pub fn reading(&self) -> Reading {
        Reading {
            options: shared_options(&self.hand),
            hand_scale: self.hand.scale,
            eye_scale: self.eye.scale,
        }
    }

    /// Refuses what no command line could ask for: `every` 0, a scale outside
    /// [`crate::pose::SCALE_LIMITS`], an Euler order that is no order.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.every == 0 {
            return Err("\"every\" is 0: keep every 1st frame (1) or more".into());
        }
        if let Some(unit) = self
            .declared_unit
            .as_deref()
            .filter(|u| crate::pose::length_unit(u).is_none())
        {
            return Err(format!(
                "\"declared_unit\" is {unit:?}: handeye declares \"mm\" or \"m\", or nothing"
            ));
        }
        for (role, options) in [("hand", &self.hand), ("eye", &self.eye)] {
            options
                .validate()
                .map_err(|e| format!("the {role} reading: {e}"))?;
        }
        // Both streams are read with one set of options and a scale each, as handeye writes
        // them: a session that reads them otherwise would be read otherwise than it says.
        if shared_options(&self.hand) != shared_options(&self.eye) {
            return Err(
                "the hand and eye readings differ in more than their scale: handeye \
                        reads both streams with the same format, quaternion order and angles"
                    .into(),
            );
        }
        if let Some(bag) = &self.bag {
            bag.validate()?;
        }
        Ok(())
    }
}

/// A stream's reader options without what is the stream's own (its role and scale).
fn shared_options(options: &ReadOptions) -> ReadOptions {
    ReadOptions {
        role: None,
        scale: 1.0,
        ..*options
    }
}

/// A saved calibration session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Session {
    /// Format version, [`SESSION_VERSION`].
    pub handeye_session: u32,
    /// When it was saved, seconds since 1970 (UTC).
    pub saved_unix_s: u64,
    /// The inputs with their hashes.
    pub inputs: Vec<SessionInput>,
    /// How they were read.
    pub reading: SessionReading,
    /// Every parameter of the calibration.
    pub config: Config,
    /// The result JSON of the calibration, when there was one.
    pub result: Option<serde_json::Value>,
}

/// What became of an input since the session was saved.
#[derive(Debug, Clone, PartialEq)]
pub enum InputState {
    /// Same content.
    Unchanged,
    /// Different content; the new hash.
    Changed(String),
    /// Not readable at the recorded path (the reason), nor beside the session file.
    Missing(String),
    /// A pipe or a device: its content can be read only once, so it is not compared with the
    /// session's but read for the calculation (and hashed then).
    NotAFile,
    /// Not at the recorded path but found beside the session file (a folder that was moved or
    /// copied whole); `changed` holds the new hash when its content differs too.
    Moved {
        /// Where it is now.
        to: PathBuf,
        /// The new hash, when the content changed as well.
        changed: Option<String>,
    },
}

/// An input and its state.
#[derive(Debug, Clone, PartialEq)]
pub struct InputCheck {
    /// What the input is for (checks are made of inputs of known roles only).
    pub role: InputRole,
    /// The input as recorded.
    pub input: SessionInput,
    /// Its state now.
    pub state: InputState,
}

impl InputCheck {
    /// Where to read the input now: the recorded path, or where it moved to.
    pub fn path(&self) -> &Path {
        match &self.state {
            InputState::Moved { to, .. } => to,
            _ => &self.input.path,
        }
    }

    /// A sentence for the user when the input is not as it was, else `None`.
    pub fn message(&self) -> Option<String> {
        let (role, path) = (&self.input.role, self.input.path.display());
        let short = |hash: &str| hash.get(..12).unwrap_or(hash).to_string();
        match &self.state {
            InputState::Unchanged => None,
            InputState::NotAFile => Some(format!(
                "the {role} file {path} is a pipe or a device: it is read once for the \
                 calculation, not compared with the session's"
            )),
            InputState::Changed(now) => Some(format!(
                "the {role} file {path} has changed since the session was saved (SHA-256 {}… \
                 then, {}… now): the results are recomputed from the file as it is now",
                short(&self.input.sha256),
                short(now)
            )),
            InputState::Missing(why) => Some(format!(
                "the {role} file {path} cannot be read ({why}): put it back or open its \
                 recording again"
            )),
            InputState::Moved { to, changed: None } => Some(format!(
                "the {role} file is no longer at {path}; the unchanged copy at {} is used",
                to.display()
            )),
            InputState::Moved {
                to,
                changed: Some(now),
            } => Some(format!(
                "the {role} file is no longer at {path}, and the file of its name at {} has \
                 other content (SHA-256 {}… then, {}… now): the results are recomputed from it",
                to.display(),
                short(&self.input.sha256),
                short(now)
            )),
        }
    }
}

impl Session {
    /// A session of the given inputs, reading, parameters and result. Input paths are made
    /// absolute so the session opens from any working directory.
    pub fn new(
        inputs: &[InputFile],
        reading: SessionReading,
        config: &Config,
        result: Option<serde_json::Value>,
    ) -> Session {
        Session {
            handeye_session: SESSION_VERSION,
            saved_unix_s: unix_now(),
            inputs: inputs
                .iter()
                .map(|i| SessionInput {
                    role: i.role.name().to_string(),
                    // Content that is no file (the app's bundled sample) keeps its name.
                    path: std::fs::canonicalize(&i.path).unwrap_or_else(|_| i.path.clone()),
                    sha256: i.sha256.clone(),
                })
                .collect(),
            reading,
            config: config.clone(),
            result,
        }
    }

    /// The X of the saved result, when there is one.
    pub fn x(&self) -> Option<nalgebra::Isometry3<f64>> {
        let result = self.result.as_ref()?;
        let setup = self.config.conventions.setup;
        crate::pose::truth_from_json(result, Path::new("session"), setup).ok()
    }

    /// The input of a role, if the session has one.
    pub fn input(&self, role: InputRole) -> Option<&SessionInput> {
        self.inputs.iter().find(|i| i.role() == Some(role))
    }

    /// The session as pretty JSON; an input path that JSON cannot hold (not UTF-8) is an error,
    /// never an empty or partial session.
    pub fn to_json(&self) -> Result<String> {
        if let Some(input) = self.inputs.iter().find(|i| i.path.to_str().is_none()) {
            return Err(Error::InvalidParameter(format!(
                "the {} file's path {} is not valid UTF-8, which a session file (JSON) cannot \
                 hold: rename the file or its folder",
                input.role,
                input.path.display()
            )));
        }
        serde_json::to_string_pretty(self)
            .map_err(|e| Error::InvalidParameter(format!("the session cannot be written: {e}")))
    }

    /// Writes the session atomically, refusing to write over one of its inputs or over a file
    /// that is not a session.
    pub fn save(&self, path: &Path) -> Result<()> {
        refuse_inputs(path, self.inputs.iter().map(|i| i.path.as_path()))?;
        crate::report::refuse_foreign(path, crate::report::OutputKind::Session)?;
        let text = self.to_json()?;
        write_atomic(path, text.as_bytes())
    }

    /// Reads a session file.
    pub fn open(path: &Path) -> Result<Session> {
        let bytes = crate::pose::read_bounded_to(path, MAX_SESSION_BYTES as u64, "a session")?;
        let text = crate::pose::text_from_bytes(bytes, path)?;
        Session::from_json(&text, path)
    }

    /// Parses session text; `path` names the source in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Session> {
        let json_error = |message: String| Error::Json {
            path: path.to_path_buf(),
            message,
        };
        // A JSON tree takes ten times its text and more: checked before it is built.
        if text.len() > MAX_SESSION_BYTES {
            return Err(json_error(format!(
                "the file is {} bytes, more than the {MAX_SESSION_BYTES} bytes a session may have \
                 (one of a 5,000-frame recording is under 1 MB): this is not a session file",
                text.len()
            )));
        }
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            json_error(format!(
                "line {}: not a session file (invalid JSON: {e})",
                e.line()
            ))
        })?;
        match value
            .get("handeye_session")
            .and_then(serde_json::Value::as_u64)
        {
            None => {
                return Err(json_error(
                    "not a handeye session (no \"handeye_session\" version): open a file that \
                     `handeye calibrate --session` or the app's Save session wrote"
                        .into(),
                ));
            }
            Some(v) if v > u64::from(SESSION_VERSION) => {
                return Err(json_error(format!(
                    "session version {v} is newer than this handeye reads \
                     ({SESSION_VERSION}): update handeye"
                )));
            }
            Some(_) => {}
        }
        let session: Session = serde_json::from_value(value)
            .map_err(|e| json_error(format!("a malformed session: {e}")))?;
        // Hand-edited parameters are checked as the command line's are.
        session
            .config
            .validate()
            .map_err(|e| json_error(format!("a malformed session: {e}")))?;
        session
            .reading
            .validate()
            .map_err(|e| json_error(format!("a malformed session: {e}")))?;
        Ok(session)
    }

    /// Inputs of roles handeye does not know (a hand-edited or foreign session), which are
    /// neither read nor hashed.
    pub fn unknown_inputs(&self) -> Vec<&SessionInput> {
        self.inputs.iter().filter(|i| i.role().is_none()).collect()
    }

    /// Inputs outside the session file's folder: a session from elsewhere may name any file
    /// (`/etc/shadow`), so the user is told which files will be read before they are.
    pub fn inputs_outside(&self, session_path: &Path) -> Vec<&SessionInput> {
        let folder = std::fs::canonicalize(session_path)
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf));
        self.inputs
            .iter()
            .filter(|i| i.role().is_some())
            .filter(|i| {
                let path = std::fs::canonicalize(&i.path).unwrap_or_else(|_| i.path.clone());
                folder.as_ref().is_none_or(|f| !path.starts_with(f))
            })
            .collect()
    }

    /// Hashes every input of a known role again. `session_path` is where the session file is,
    /// to find inputs moved together with it.
    pub fn check_inputs(&self, session_path: Option<&Path>) -> Vec<InputCheck> {
        self.inputs
            .iter()
            .filter_map(|input| {
                Some(InputCheck {
                    role: input.role()?,
                    input: input.clone(),
                    state: input_state(input, session_path),
                })
            })
            .collect()
    }
}

/// Seconds since 1970 (UTC), the sessions' time stamps.
pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

fn input_state(input: &SessionInput, session_path: Option<&Path>) -> InputState {
    // Reading a pipe here would leave nothing for the calculation.
    let special = std::fs::metadata(&input.path).is_ok_and(|m| !m.is_file() && !m.is_dir());
    if special {
        return InputState::NotAFile;
    }
    let hash = crate::input::sha256_of;
    match hash(&input.path) {
        Ok(now) if now == input.sha256 => InputState::Unchanged,
        Ok(now) => InputState::Changed(now),
        Err(error) => {
            let beside = session_path
                .and_then(Path::parent)
                .zip(input.path.file_name())
                .map(|(dir, name)| dir.join(name));
            match beside.map(|p| (hash(&p), p)) {
                Some((Ok(now), to)) => InputState::Moved {
                    to,
                    changed: (now != input.sha256).then_some(now),
                },
                _ => InputState::Missing(match error {
                    Error::Io { source, .. } => source.to_string(),
                    other => other.to_string(),
                }),
            }
        }
    }
}

/// Refuses two outputs that name one file (`--out r.json --session r.json`): the second write
/// would silently replace the first.
pub fn refuse_same_outputs(outputs: &[(&str, &Path)]) -> Result<()> {
    // A file that does not exist yet is named by its folder's real path and its name, so that
    // `r.json` and `./r.json` are one file.
    let resolve = |p: &Path| -> PathBuf {
        if let Ok(real) = std::fs::canonicalize(p) {
            return real;
        }
        let absolute = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        let folder = absolute
            .parent()
            .and_then(|d| std::fs::canonicalize(d).ok());
        match (folder, absolute.file_name()) {
            (Some(folder), Some(name)) => folder.join(name),
            _ => absolute,
        }
    };
    for (k, (flag, path)) in outputs.iter().enumerate() {
        for (other_flag, other) in outputs.iter().skip(k + 1) {
            if resolve(path) == resolve(other) {
                return Err(Error::InvalidParameter(format!(
                    "{flag} and {other_flag} both name {}: the second would overwrite the first; \
                     give each its own file",
                    path.display()
                )));
            }
        }
    }
    Ok(())
}

/// Refuses an output path that is one of the inputs: handeye never writes its inputs.
pub fn refuse_inputs<'a>(output: &Path, inputs: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    let canonical = |p: &Path| std::fs::canonicalize(p).ok();
    let Some(out) = canonical(output) else {
        // A file that does not exist yet is no input.
        return Ok(());
    };
    if inputs
        .into_iter()
        .any(|i| canonical(i).is_some_and(|i| i == out))
    {
        return Err(Error::WouldOverwriteInput {
            path: output.to_path_buf(),
        });
    }
    Ok(())
}
