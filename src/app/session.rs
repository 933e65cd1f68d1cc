//! The app's sessions: Save session… and Open session… (the same files as `handeye calibrate
//! --session`), and the autosave that survives a crash. The session is rebuilt twice a second
//! into a shared slot and written to disk when it changed (at most every few seconds, on a
//! thread of its own so that an fsync never stalls a frame); a panic
//! hook writes the slot's newest state before the process dies, and a clean exit deletes the
//! file, so an autosave found at start-up means the last run did not end normally and is
//! restored.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use handeye::pose;
use handeye::report;
use handeye::session::{InputState, Session, SessionReading};

use super::{About, HandeyeApp, is_sample, sample_input, sample_truth};
use handeye::input::InputRole;

/// How often the session is rebuilt into the slot the panic hook writes.
const SNAPSHOT_EVERY: Duration = Duration::from_millis(500);
/// How often, at most, a changed session is written to disk.
const WRITE_EVERY: Duration = Duration::from_secs(3);
/// The file name of the autosave in the app's storage directory.
pub const AUTOSAVE_NAME: &str = "autosave.session.json";

/// The newest session text and where it goes, shared with the panic hook.
pub type Slot = Arc<Mutex<Option<(PathBuf, String)>>>;

/// A session text and where to write it.
type Job = (PathBuf, String);

/// The autosave of one window.
pub struct Autosave {
    pub path: PathBuf,
    pub slot: Slot,
    /// When the session was last rebuilt.
    checked: Option<Instant>,
    /// The last session seen, without its time stamp, to tell a change.
    last: Option<Session>,
    /// The text of a change not written yet.
    pending: Option<String>,
    /// When the last write was queued.
    written: Option<Instant>,
    /// Writes (with their fsync) happen on this thread, never on the UI thread, in order.
    writer: Option<(Sender<Job>, JoinHandle<()>)>,
}

impl Autosave {
    pub fn new(path: PathBuf, slot: Slot) -> Autosave {
        let (tx, rx) = channel::<Job>();
        let writer = std::thread::Builder::new()
            .name("autosave".into())
            .spawn(move || {
                while let Ok(mut job) = rx.recv() {
                    // Only the newest of the queued sessions matters.
                    while let Ok(newer) = rx.try_recv() {
                        job = newer;
                    }
                    let (path, text) = job;
                    if let Some(dir) = path.parent() {
                        let _ = std::fs::create_dir_all(dir);
                    }
                    let _ = report::write_atomic(&path, text.as_bytes());
                }
            })
            .ok()
            .map(|handle| (tx, handle));
        Autosave {
            path,
            slot,
            checked: None,
            last: None,
            pending: None,
            written: None,
            writer,
        }
    }

    /// Waits for the writes queued so far.
    fn flush(&mut self) {
        if let Some((tx, handle)) = self.writer.take() {
            drop(tx);
            let _ = handle.join();
        }
    }
}

/// Where the autosave lives: the app's storage directory (`~/.local/share/handeye` on Linux).
pub fn default_autosave_path() -> Option<PathBuf> {
    eframe::storage_dir("handeye").map(|dir| dir.join(AUTOSAVE_NAME))
}

/// Writes the slot's session when the process panics, then runs the previous hook.
pub fn install_panic_hook(slot: Slot) {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        // try_lock: the panicking thread may hold the lock.
        if let Ok(guard) = slot.try_lock()
            && let Some((path, text)) = guard.as_ref()
        {
            let _ = report::write_atomic(path, text.as_bytes());
        }
        previous(info);
    }));
}

impl HandeyeApp {
    /// The current session: the open files, how they are read, the parameters and the result
    /// of the chosen method (when it has finished).
    pub fn session(&self) -> Session {
        let inputs = self.loaded.records();
        // A unit fix of the recording is part of how the files were read.
        let reading = (self.loaded.recording())
            .map_or(self.settings.reading, |r| r.reading(&self.settings.reading));
        let reading = SessionReading::new(&reading, 1)
            .declaring(self.declared_unit)
            .from_bag(self.bag_sources.clone());
        // The result with the inputs and parameters it was computed from.
        let result =
            self.current()
                .zip(self.results.request().as_ref())
                .map(|(c, (data, config))| {
                    report::result_json(c, config, &data.inputs, data.recording.as_deref())
                });
        Session::new(&inputs, reading, &self.settings.config, result)
    }

    /// Saves the session atomically (never over an input).
    pub fn save_session(&mut self, path: &Path) {
        match self.session().save(path) {
            Ok(()) => self.status = Some(format!("saved session {}", path.display())),
            Err(e) => self.fail(About::Session, e.to_string()),
        }
    }

    /// Opens a session: its reading options, parameters and files; inputs that changed or
    /// moved since it was saved are named in the notes.
    pub fn open_session(&mut self, path: &Path) {
        let session = match Session::open(path) {
            Ok(s) => s,
            Err(e) => {
                self.fail(About::Session, e.to_string());
                return;
            }
        };
        self.clear_problems(About::Session);
        self.apply_session(&session, Some(path));
        if self.problems.is_empty() {
            self.status = Some(format!("opened session {}", path.display()));
        }
    }

    fn apply_session(&mut self, session: &Session, path: Option<&Path>) {
        self.settings.reading = session.reading.reading();
        self.settings.config = session.config.clone();
        let mut notes: Vec<String> = session
            .unknown_inputs()
            .iter()
            .map(|i| {
                format!(
                    "ignored the input {} of role \"{}\", which handeye does not use",
                    i.path.display(),
                    i.role
                )
            })
            .collect();
        // A session from elsewhere may name any file: say which ones outside its folder it read.
        if let Some(path) = path {
            let outside: Vec<String> = session
                .inputs_outside(path)
                .iter()
                .filter(|i| !is_sample(&i.path))
                .map(|i| format!("{} ({})", i.path.display(), i.role))
                .collect();
            if !outside.is_empty() {
                notes.push(format!(
                    "the session reads files outside its folder: {}",
                    outside.join(", ")
                ));
            }
        }
        self.loaded.set_truth(None);
        // A session of a bag: the bag's picker reads the streams it names.
        self.session_bag = session.reading.bag.clone();
        // Every input is read before the pairing: pairing one new file with the other's old
        // one would only make an error about a combination nobody asked for.
        for check in session.check_inputs(path) {
            let role = check.role;
            self.clear_problems(About::Input(role));
            if is_sample(&check.input.path) {
                match role {
                    InputRole::Hand => {
                        (self.loaded).set_stream(pose::Role::Hand, sample_input(InputRole::Hand))
                    }
                    InputRole::Eye => {
                        (self.loaded).set_stream(pose::Role::Eye, sample_input(InputRole::Eye))
                    }
                    InputRole::Truth => self.loaded.set_truth(sample_truth()),
                }
                continue;
            }
            if let InputState::Missing(_) = check.state {
                if let Some(message) = check.message() {
                    self.fail(About::Input(role), message);
                }
                continue;
            }
            notes.extend(check.message());
            self.load(role, check.path(), true);
        }
        self.notes = notes;
        // The session's reading is the one it calibrated with, in the unit it declared.
        self.declared_unit = session.reading.declared();
        self.loaded.declare((
            handeye::detect::Declared::all(session.config.conventions),
            handeye::detect::Mode::Given,
        ));
        self.repair();
        self.history.clear();
    }

    /// Restores an autosave left by a run that did not end normally.
    pub fn restore_autosave(&mut self) {
        let Some(autosave) = &self.autosave else {
            return;
        };
        let path = autosave.path.clone();
        let Ok(session) = Session::open(&path) else {
            return;
        };
        self.apply_session(&session, None);
        let when = session.saved_unix_s;
        self.notes.insert(
            0,
            format!(
                "restored the session autosaved {} ago: handeye did not close normally last \
                 time",
                ago(when)
            ),
        );
    }

    /// Rebuilds the session at most twice a second; a change goes into the slot at once and to
    /// disk at most every few seconds. Returns when it wants to be called again: an idle window
    /// with everything written is not woken.
    pub fn autosave_tick(&mut self) -> Option<Duration> {
        let now = Instant::now();
        let since = self
            .autosave
            .as_ref()?
            .checked
            .map(|t| now.duration_since(t));
        if let Some(since) = since.filter(|s| *s < SNAPSHOT_EVERY) {
            // A change of this frame is looked at once the interval is over.
            return Some(SNAPSHOT_EVERY - since);
        }
        let session = self.session();
        let autosave = self.autosave.as_mut()?;
        autosave.checked = Some(now);
        // The time stamp would make every snapshot differ.
        let unstamped = Session {
            saved_unix_s: 0,
            ..session.clone()
        };
        if autosave.last.as_ref() != Some(&unstamped) {
            // A session that JSON cannot hold is not autosaved (Save session says why).
            let text = session.to_json().ok()?;
            if let Ok(mut slot) = autosave.slot.lock() {
                *slot = Some((autosave.path.clone(), text.clone()));
            }
            autosave.pending = Some(text);
            autosave.last = Some(unstamped);
        }
        let due = autosave
            .written
            .is_none_or(|at| now.duration_since(at) >= WRITE_EVERY);
        if due
            && let Some(text) = autosave.pending.take()
            && let Some((tx, _)) = &autosave.writer
            && tx.send((autosave.path.clone(), text)).is_ok()
        {
            autosave.written = Some(now);
        }
        autosave.pending.as_ref().map(|_| WRITE_EVERY)
    }

    /// A clean exit: the autosave is not needed any more.
    pub fn end_autosave(&mut self) {
        if let Some(autosave) = &mut self.autosave {
            // A write still queued must not recreate the file after it is removed.
            autosave.flush();
            let _ = std::fs::remove_file(&autosave.path);
            if let Ok(mut slot) = autosave.slot.lock() {
                *slot = None;
            }
        }
    }
}

fn ago(unix_s: u64) -> String {
    let seconds = handeye::session::unix_now().saturating_sub(unix_s);
    match seconds {
        0..=119 => format!("{seconds} s"),
        120..=7199 => format!("{} min", seconds / 60),
        _ => format!("{} h", seconds / 3600),
    }
}
