//! The desktop app: loads hand/eye sequences, shows the rotation axes and the codebook on a
//! wgpu-rendered sphere, recomputes live in a background worker as parameters change, shows the
//! paper's Table 1 and Fig. 3/4, and exports the result JSON. It computes no calibration itself:
//! every number comes from the library through [`worker`].

mod bag;
pub mod follow;
mod help;
mod history;
mod loaded;
mod palette;
mod panels;
pub mod prompt;
mod results;
mod scene;
pub mod session;
pub mod sphere;
mod sweep;
pub mod worker;

#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Instant;

use handeye::Config;
use handeye::export::FrameNames;
use handeye::input::{InputFile, InputRole, InputText, Reading, StreamInput, TruthInput};
use handeye::pipeline::Calibration;
use handeye::pose::{self, Conventions, Pairing, PoseStream};
use handeye::report;
use handeye::select::Method;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use loaded::Loaded;
use results::Results;
use sphere::{OrbitCamera, PointInstance};
use worker::{DataSet, Request, Response, Worker};

/// The bundled sample: the paper's *Synth* size, so the window opens with data from anywhere.
const SAMPLE_HAND: &str = include_str!("../../sample_data/synth108/hand.tum");
const SAMPLE_EYE: &str = include_str!("../../sample_data/synth108/eye.tum");
const SAMPLE_TRUTH: &str = include_str!("../../sample_data/synth108/truth.json");

/// What `handeye gui` opens the window with.
#[derive(Debug, Default, Clone)]
pub struct Launch {
    /// Hand poses instead of the bundled sample.
    pub hand: Option<PathBuf>,
    /// Eye poses instead of the bundled sample.
    pub eye: Option<PathBuf>,
    /// A ground truth.
    pub truth: Option<PathBuf>,
    /// Follow the hand and eye files as they grow.
    pub follow: bool,
}

/// Opens the window and returns when it is closed. The app's own process set-up happens here,
/// not in the command line: the panic hook that saves the session, the autosave slot and the
/// calculation threads at a lower priority.
pub fn launch(launch: Launch) -> anyhow::Result<()> {
    let slot = session::Slot::default();
    session::install_panic_hook(slot.clone());
    worker::configure_threads();
    let initial = Initial {
        hand: launch.hand,
        eye: launch.eye,
        truth: launch.truth,
        follow: launch.follow,
        autosave: session::default_autosave_path().map(|path| (path, slot)),
    };
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("handeye: hand-eye calibration")
            .with_inner_size([1400.0, 900.0])
            .with_min_inner_size([900.0, 600.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    eframe::run_native(
        "handeye",
        options,
        Box::new(|cc| {
            let mut app = HandeyeApp::new(cc, initial);
            app.panels_on_clear();
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| {
        anyhow::anyhow!(
            "the window could not be opened ({e}): start the app on a desktop session, or use \
             `handeye calibrate` on the command line"
        )
    })
}

/// Files given on the command line.
#[derive(Debug, Default, Clone)]
pub struct Initial {
    pub hand: Option<PathBuf>,
    pub eye: Option<PathBuf>,
    pub truth: Option<PathBuf>,
    /// Follow the hand and eye files as they grow.
    pub follow: bool,
    /// Where to autosave the session, and the slot the panic hook writes from.
    pub autosave: Option<(PathBuf, session::Slot)>,
}

/// The window's settings. The parameters and the reading options belong to a data set: they
/// are not carried to the next start (the sample opens with its own) but kept with each data set
/// in `recent`, so reopening one restores how it was calibrated.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    #[serde(skip)]
    pub config: Config,
    /// Quaternion order, Euler angles, scale: how pose files are read.
    #[serde(skip)]
    pub reading: Reading,
    pub show_rejected: bool,
    pub colour_by_cluster: bool,
    /// Data sets opened before, newest first, each with the settings it was last used with.
    #[serde(rename = "recent_sets")]
    pub recent: Vec<RecentSet>,
    pub camera: OrbitCamera,
    /// The frames File ▸ Export X for a robot names; empty: X's own (gripper or base, camera).
    #[serde(default)]
    pub robot_frames: RobotFrames,
}

/// The parent and child frame names of the robot exports, as typed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotFrames {
    pub parent: String,
    pub child: String,
}

impl RobotFrames {
    /// The names to write: the typed ones, `default` where none is typed.
    pub fn names(&self, default: FrameNames) -> handeye::error::Result<FrameNames> {
        let typed = |t: &str, d: String| {
            if t.trim().is_empty() {
                d
            } else {
                t.trim().to_string()
            }
        };
        FrameNames::new(
            &typed(&self.parent, default.parent),
            &typed(&self.child, default.child),
        )
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            config: Config::default(),
            reading: Reading::default(),
            show_rejected: true,
            colour_by_cluster: false,
            recent: Vec::new(),
            camera: OrbitCamera::default(),
            robot_frames: RobotFrames::default(),
        }
    }
}

/// A data set opened before: its files and how it was read and calibrated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecentSet {
    pub hand: PathBuf,
    /// The same as `hand` for a file holding both streams.
    pub eye: PathBuf,
    pub truth: Option<PathBuf>,
    pub reading: Reading,
    pub config: Config,
}

impl RecentSet {
    /// "hand.csv + eye.csv in /data/run3", for menus.
    pub fn label(&self) -> String {
        let name = |p: &Path| {
            p.file_name()
                .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into())
        };
        let folder = self
            .hand
            .parent()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        let files = if self.hand == self.eye {
            name(&self.hand)
        } else {
            format!("{} + {}", name(&self.hand), name(&self.eye))
        };
        if folder.is_empty() {
            files
        } else {
            format!("{files} in {folder}")
        }
    }
}

/// What an error is about: it stays until that changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum About {
    /// Reading a file for this role.
    Input(InputRole),
    /// Pairing the hand and eye streams.
    Pairing,
    /// Writing the result.
    Export,
    /// Opening or saving a session.
    Session,
    /// A calculation that failed or panicked.
    Calculation,
}

/// An error shown in the window until what it is about changes.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub about: About,
    pub text: String,
}

/// One loaded input: its poses and how it is recorded in a result.
#[derive(Clone)]
pub struct Input {
    pub stream: PoseStream,
    pub record: InputFile,
    pub name: String,
    /// The file it came from (`None` for the bundled sample), to read again when the reading
    /// options change.
    pub path: Option<PathBuf>,
}

/// What a pairing job was started with: applied with its result, whatever changed meanwhile.
struct PrepareJob {
    job: u64,
    /// The data set it continues (a followed recording), if any.
    lineage: Option<u64>,
    names: (String, String),
    inputs: Vec<InputFile>,
    truth: Option<Isometry3<f64>>,
    /// The unit the truth file states.
    truth_unit: Option<&'static str>,
    /// New files: what detection applied is said.
    detected: bool,
    reading: Reading,
}

/// A prepared recording (or why not) with the job it answers.
type PairingAnswer = (PrepareJob, Result<handeye::recording::Recording, String>);

/// Answers of file dialogs, which run on their own threads so the UI never waits.
enum Dialog {
    Chosen(prompt::Purpose, PathBuf),
    /// The dialog could not open: the path field is offered instead.
    Failed(prompt::Purpose),
    Cancelled,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tab {
    Calibration,
    Sweep,
}

pub struct HandeyeApp {
    pub settings: Settings,
    /// The inputs, their declarations and the paired data set: written by loading and
    /// pairing only.
    loaded: Loaded,
    pub results: Results,
    /// Errors, each kept until what it is about changes.
    pub problems: Vec<Problem>,
    pub status: Option<String>,
    /// What was applied to the data set on screen (detected conventions, units, a recent
    /// data set's settings), in words.
    pub applied: Option<String>,
    /// Which stream still has to be opened before the data can be paired.
    pub awaiting: Option<InputRole>,
    /// The path field, when a path is being typed (or no file dialog could open).
    pub prompt: Option<prompt::PathPrompt>,
    /// Undo and redo of parameter, reading and convention changes.
    pub history: history::History,
    /// The Help window on screen.
    pub help: Option<help::Page>,
    /// Frame intervals, when `HANDEYE_FRAME_LOG` names a file to write them to at exit.
    pub frame_log: Option<FrameLog>,
    /// Tests ask for the typed path field as where no dialog can open: on a desktop, a real
    /// dialog would wait for a person.
    #[cfg(test)]
    pub no_dialogs: bool,
    /// A number field to put the keyboard in on the next frame.
    pub focus: Option<help::Field>,
    /// New files were read: if their streams run on two clocks, the offset is estimated.
    fresh_clocks: bool,
    /// File ▸ Follow files: the files re-read as they grow.
    pub follow: Option<follow::Follow>,
    /// The next data set continues the current one (a followed recording grew).
    keep_lineage: bool,
    /// The pairing job whose answer is awaited: the newest one; older answers are dropped.
    pub preparing: Option<u64>,
    prepared: (Sender<PairingAnswer>, Receiver<PairingAnswer>),
    /// What to say was applied once the job in flight succeeds (a reopened data set).
    pending_applied: Option<String>,
    ctx: egui::Context,
    /// Things to know about an opened or restored session (changed inputs, for example).
    pub notes: Vec<String>,
    pub autosave: Option<session::Autosave>,
    pub tab: Tab,
    pub sweep: sweep::SweepState,
    /// Where the sphere was last drawn, for hovering.
    pub sphere_rect: Option<egui::Rect>,
    points: Arc<Vec<PointInstance>>,
    points_generation: u64,
    points_key: Option<(u64, Method, u64, bool, bool)>,
    requested: Option<(u64, Config)>,
    next_id: u64,
    worker: Worker,
    sweep_worker: Worker,
    dialogs: (Sender<Dialog>, Receiver<Dialog>),
    gpu: bool,
    /// The wgpu adapter, for About.
    pub renderer: Option<String>,
    /// Whether every frame is rasterised on the CPU (a software adapter such as Mesa's
    /// llvmpipe): a frame then costs about 40 ms of the cores a calculation needs, so while one
    /// runs the window shows progress once a second instead of animating (continuous frames
    /// made the calculations two to three times slower).
    pub frames_are_costly: bool,
    /// How many pairings were started: each reads, detects and aligns the whole recording.
    pub pairings: u64,
    /// The panels' colour of each theme (dark, light), when the window's clear paints it and
    /// the panels draw no fill of their own (see [`HandeyeApp::panels_on_clear`]).
    panel_clear: Option<[egui::Color32; 2]>,
    /// When the last frame started (see [`HandeyeApp::pace`]).
    last_frame: Option<Instant>,
    /// Set by the calculation threads when they send something: a frame that shows news is
    /// never paced.
    news: Arc<std::sync::atomic::AtomicBool>,
    /// The length unit a session declared for its files (`calibrate --hand-units … --eye-units
    /// …`), taken as given rather than detected; `None` for files opened otherwise.
    pub declared_unit: Option<&'static str>,
    /// A ROS 2 bag being opened: its picker, until the streams are read or it is closed.
    bag_picker: Option<bag::BagPicker>,
    /// Where the inputs were read in a bag, when they came from one (a session saves it).
    bag_sources: Option<handeye::bag::BagSources>,
    /// The frames the bag's streams were read between.
    bag_frames: Option<handeye::bag::StreamFrames>,
    /// The streams a session opened from a bag names, for the picker that reads them.
    session_bag: Option<handeye::bag::BagSources>,
}

impl HandeyeApp {
    /// Builds the app, installs the sphere renderer and loads the sample or the given files.
    pub fn new(cc: &eframe::CreationContext<'_>, initial: Initial) -> HandeyeApp {
        add_fallback_font(&cc.egui_ctx);
        // Light, like the paper's Fig. 2: dark codebook dots on a pale sphere.
        cc.egui_ctx.set_theme(egui::Theme::Light);
        let gpu = cc.wgpu_render_state.as_ref().map(sphere::install).is_some();
        let frames_are_costly = cc.wgpu_render_state.as_ref().is_some_and(|state| {
            state.adapter.get_info().device_type == eframe::wgpu::DeviceType::Cpu
        });
        let renderer = cc.wgpu_render_state.as_ref().map(|state| {
            let info = state.adapter.get_info();
            format!("wgpu {:?} on {}", info.backend, info.name)
        });
        let settings: Settings = cc
            .storage
            .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
            .unwrap_or_default();
        let news = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let waker = Waker {
            ctx: cc.egui_ctx.clone(),
            news: news.clone(),
            frames_are_costly,
        };
        let wake = |waker: &Waker| {
            let waker = waker.clone();
            move || waker.wake()
        };
        let mut app = HandeyeApp {
            settings,
            loaded: Loaded::new(
                sample_input(InputRole::Hand),
                sample_input(InputRole::Eye),
                sample_truth(),
            ),
            results: Results::default(),
            problems: Vec::new(),
            status: None,
            applied: None,
            awaiting: None,
            prompt: None,
            history: history::History::default(),
            help: None,
            focus: None,
            frame_log: std::env::var_os("HANDEYE_FRAME_LOG").map(|p| FrameLog::new(p.into())),
            #[cfg(test)]
            no_dialogs: false,
            fresh_clocks: false,
            follow: None,
            keep_lineage: false,
            preparing: None,
            prepared: channel(),
            pending_applied: None,
            ctx: cc.egui_ctx.clone(),
            notes: Vec::new(),
            autosave: None,
            tab: Tab::Calibration,
            sweep: sweep::SweepState::default(),
            sphere_rect: None,
            points: Arc::new(Vec::new()),
            points_generation: 0,
            points_key: None,
            requested: None,
            next_id: 1,
            worker: Worker::start(wake(&waker)),
            sweep_worker: Worker::start(wake(&waker)),
            dialogs: channel(),
            gpu,
            renderer,
            frames_are_costly,
            pairings: 0,
            panel_clear: None,
            last_frame: None,
            news,
            declared_unit: None,
            bag_picker: None,
            bag_sources: None,
            bag_frames: None,
            session_bag: None,
        };
        let files_given = initial.hand.is_some() || initial.eye.is_some();
        match (&initial.hand, &initial.eye) {
            (Some(hand), Some(eye)) => {
                if !initial.follow {
                    app.open_set(hand, eye, initial.truth.as_deref());
                } else if app.load_set(hand, eye, initial.truth.as_deref()) {
                    // Following reads the files again as they are and pairs them: once.
                    app.start_follow();
                }
            }
            _ => {
                let given = [
                    (InputRole::Hand, initial.hand),
                    (InputRole::Eye, initial.eye),
                    (InputRole::Truth, initial.truth),
                ];
                for (role, path) in given {
                    if let Some(path) = path {
                        app.open(role, &path);
                    }
                }
            }
        }
        if let Some((path, slot)) = initial.autosave {
            let left_behind = path.exists();
            app.autosave = Some(session::Autosave::new(path.clone(), slot));
            if left_behind && !files_given {
                app.restore_autosave();
            } else if left_behind {
                // Files were asked for: the crashed run's session is kept, not replaced.
                let kept = path.with_extension(format!("recovered-{}.json", std::process::id()));
                if std::fs::rename(&path, &kept).is_ok() {
                    app.notes.push(format!(
                        "the last run did not end normally; its session was kept as {}: File → \
                         Open session… restores it",
                        kept.display()
                    ));
                }
            }
        }
        // Files given on the command line are already being paired: pairing them again would
        // take the cores while the first pairing's result is thrown away.
        if app.preparing.is_none() {
            app.repair();
        }
        app
    }

    /// The inputs, their declarations and the paired data set, to read.
    pub fn loaded(&self) -> &Loaded {
        &self.loaded
    }

    /// The current recording's pairing: one source, the recording, so it cannot be another
    /// data set's.
    pub fn pairing(&self) -> Option<&Pairing> {
        self.loaded.recording().map(|r| &r.pairing)
    }

    /// What `--time-offset auto` found for the current recording.
    pub fn alignment(&self) -> Option<&handeye::timing::TimeAlignment> {
        self.loaded.recording().and_then(|r| r.alignment.as_ref())
    }

    /// Whether the files look like other conventions or units than the settings say.
    pub fn detection(&self) -> Option<&handeye::detect::Detection> {
        self.loaded.recording().and_then(|r| r.detection.as_ref())
    }

    fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    /// Loads a file for a role and pairs the streams again; on failure the current data stay
    /// and the error is shown until that input changes.
    pub fn open(&mut self, role: InputRole, path: &Path) {
        // Other files: a unit a session declared for the old ones is not theirs.
        self.declared_unit = None;
        if self.load(role, path, true) {
            self.repair();
        }
    }

    /// Reads a file into a role without pairing; true when it was read. A `fresh` file is new
    /// data: its conventions are detected afresh and its history starts.
    fn load(&mut self, role: InputRole, path: &Path, fresh: bool) -> bool {
        // A bag holds both streams, chosen in its picker, which reads them on a thread.
        if role != InputRole::Truth && handeye::bag::storage_of(path).is_some() {
            if self.bag_picker.as_ref().is_none_or(|p| p.path != path) {
                let preset = self.session_bag.take();
                self.open_bag_with(path, preset);
            }
            return false;
        }
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        // Read once: a pipe gives its content only once, and a file of both streams is parsed
        // twice from the same bytes.
        let text = InputText::read(path).map_err(|e| e.to_string());
        let Some(stream) = role.stream() else {
            let setup = self.settings.config.conventions.setup;
            return match text.and_then(|t| t.truth(setup).map_err(|e| e.to_string())) {
                Ok(truth) => {
                    self.loaded.set_truth(Some(truth));
                    self.clear_problems(About::Input(InputRole::Truth));
                    true
                }
                Err(e) => {
                    self.fail(About::Input(InputRole::Truth), e);
                    false
                }
            };
        };
        let loaded = text.and_then(|text| {
            let (this, other) = text
                .streams(stream, &self.settings.reading)
                .map_err(|e| e.to_string())?;
            let input = |read: StreamInput| Input {
                stream: read.stream,
                record: read.record,
                name: name.clone(),
                path: Some(path.to_path_buf()),
            };
            Ok((input(this), other.map(input)))
        });
        match loaded {
            Ok((input, other)) => {
                // The bundled sample's truth says nothing about other recordings.
                if (self.loaded.truth()).is_some_and(|t| is_sample(&t.record.path)) {
                    self.loaded.set_truth(None);
                }
                let both = other.is_some();
                self.loaded.set_stream(stream, input);
                if let Some(other) = other {
                    self.loaded.set_stream(other_stream(stream), other);
                }
                if fresh {
                    self.bag_sources = None;
                    self.bag_frames = None;
                    self.loaded.declare(Default::default());
                    self.history.clear();
                    self.fresh_clocks = true;
                    // Other files: the followed ones are no longer on screen.
                    self.follow = None;
                }
                self.clear_problems(About::Input(role));
                if both {
                    self.clear_problems(About::Input(InputRole::Hand));
                    self.clear_problems(About::Input(InputRole::Eye));
                }
                true
            }
            Err(e) => {
                self.fail(About::Input(role), e.to_string());
                false
            }
        }
    }

    /// Opens a hand and an eye file (one file with both streams: the same path twice) and an
    /// optional truth, then pairs once.
    pub fn open_set(&mut self, hand: &Path, eye: &Path, truth: Option<&Path>) {
        if self.load_set(hand, eye, truth) {
            self.repair();
        }
    }

    fn load_set(&mut self, hand: &Path, eye: &Path, truth: Option<&Path>) -> bool {
        self.declared_unit = None;
        let mut read = self.load(InputRole::Hand, hand, true);
        if eye != hand {
            read &= self.load(InputRole::Eye, eye, true);
        }
        if let Some(truth) = truth {
            self.load(InputRole::Truth, truth, true);
        }
        read
    }

    /// Reopens a data set with the reading options and parameters it was last used with.
    pub fn open_recent(&mut self, set: &RecentSet) {
        let before = (self.settings.reading, self.settings.config.clone());
        self.settings.reading = set.reading;
        self.settings.config = set.config.clone();
        if !self.load_set(&set.hand, &set.eye, set.truth.as_deref()) {
            (self.settings.reading, self.settings.config) = before;
            return;
        }
        // It was calibrated with these conventions: they stand, as in a session.
        self.loaded.declare((
            handeye::detect::Declared::all(set.config.conventions),
            handeye::detect::Mode::Given,
        ));
        let c = &self.settings.config;
        self.pending_applied = Some(format!(
            "reopened with the settings of last time: {}; θt {:.1}°, codebook {}, {} selection, \
             {} solver",
            handeye::detect::describe(&c.conventions),
            c.theta_t_deg,
            c.codebook,
            c.select.name(),
            c.solver.name()
        ));
        self.repair();
    }

    /// Reads the opened files again with the current reading options (the sample stays).
    pub fn reread(&mut self) {
        let both =
            self.loaded.hand().path.is_some() && self.loaded.hand().path == self.loaded.eye().path;
        // The same data read another way: what was declared about it stands.
        let declared = self.loaded.declared();
        let paths = [
            (InputRole::Hand, self.loaded.hand().path.clone()),
            (
                InputRole::Eye,
                self.loaded.eye().path.clone().filter(|_| !both),
            ),
        ];
        for (role, path) in paths {
            // A bag's streams do not depend on the text readers' options.
            let from_bag = |input: &Input| input.stream.format == pose::Format::Rosbag2;
            let in_bag = match role {
                InputRole::Eye => from_bag(self.loaded.eye()),
                _ => from_bag(self.loaded.hand()),
            };
            if let Some(path) = path.filter(|_| !in_bag) {
                self.load(role, &path, false);
            }
        }
        self.loaded.declare(declared);
        self.repair();
    }

    /// Adds an error; the same text about the same thing is shown once.
    pub fn fail(&mut self, about: About, text: String) {
        let problem = Problem { about, text };
        if !self.problems.contains(&problem) {
            self.problems.push(problem);
        }
    }

    /// Removes the errors about one thing, now that it changed.
    pub fn clear_problems(&mut self, about: About) {
        self.problems.retain(|p| p.about != about);
    }

    /// Every error on screen, one per line (`None` when there is none).
    #[cfg(test)]
    pub fn error(&self) -> Option<String> {
        (!self.problems.is_empty()).then(|| {
            self.problems
                .iter()
                .map(|p| p.text.as_str())
                .collect::<Vec<_>>()
                .join("\n")
        })
    }

    /// Forgets the result: the inputs changed, or their pairing failed.
    fn clear_result(&mut self) {
        self.loaded.clear_data();
        self.results = Results::default();
        self.requested = None;
        self.points = Arc::new(Vec::new());
        self.points_key = None;
        self.points_generation += 1;
        self.sweep = sweep::SweepState::default();
    }

    /// Keeps the current data set at the front of the recent ones, with its settings.
    fn remember_set(&mut self) {
        let (Some(hand), Some(eye)) = (
            self.loaded.hand().path.clone(),
            self.loaded.eye().path.clone(),
        ) else {
            return;
        };
        let truth = (self.loaded.truth())
            .map(|t| t.record.path.clone())
            .filter(|p| !is_sample(p));
        let set = RecentSet {
            hand,
            eye,
            truth,
            reading: self.settings.reading,
            config: self.settings.config.clone(),
        };
        let recent = &mut self.settings.recent;
        recent.retain(|r| !(r.hand == set.hand && r.eye == set.eye));
        recent.insert(0, set);
        recent.truncate(8);
    }

    /// Pairs the two streams again (new files or new conventions) and starts a new data set.
    /// Until both streams are files of one recording (not one file and the sample) there is no
    /// data set and no result.
    pub fn repair(&mut self) {
        let sample = |input: &Input| input.path.is_none();
        self.awaiting = match (sample(self.loaded.hand()), sample(self.loaded.eye())) {
            (false, true) => Some(InputRole::Eye),
            (true, false) => Some(InputRole::Hand),
            _ => None,
        };
        if self.awaiting.is_some() {
            self.clear_result();
            self.clear_problems(About::Pairing);
            self.applied = None;
            self.preparing = None;
            return;
        }
        // Streams of new files stamped on their own clocks (a tracker and a camera) are rarely
        // in step: their offset is estimated unless the user says otherwise.
        if std::mem::take(&mut self.fresh_clocks)
            && self.settings.config.time_offset == handeye::config::TimeOffset::None
            && (self.loaded.hand().stream).two_clocks(&self.loaded.eye().stream)
        {
            self.settings.config.time_offset = handeye::config::TimeOffset::Auto;
        }
        let reading = &self.settings.reading;
        let how = handeye::recording::Interpretation {
            declared: self.loaded.declared().0,
            mode: self.loaded.declared().1,
            declared_unit: self.declared_unit,
            fix_units: self.declared_unit.is_none()
                && reading.hand_scale == 1.0
                && reading.eye_scale == 1.0,
            every: 1,
        };
        let job = self.id();
        let lineage = std::mem::take(&mut self.keep_lineage)
            .then(|| self.loaded.data().map(|d| d.lineage))
            .flatten();
        if lineage.is_none() {
            // Other inputs or another reading of them: nothing of the old result stays on
            // screen while the new one is prepared.
            self.clear_result();
        }
        self.clear_problems(About::Pairing);
        let inputs = self.loaded.records();
        let job = PrepareJob {
            job,
            lineage,
            names: (
                self.loaded.hand().name.clone(),
                self.loaded.eye().name.clone(),
            ),
            inputs,
            truth: self.loaded.truth().map(|t| t.x),
            truth_unit: self.loaded.truth().and_then(|t| t.unit),
            detected: self.loaded.declared().1 == handeye::detect::Mode::Auto
                && self.loaded.hand().path.is_some(),
            reading: self.settings.reading,
        };
        self.preparing = Some(job.job);
        self.pairings += 1;
        let (hand, eye) = (
            self.loaded.hand().stream.clone(),
            self.loaded.eye().stream.clone(),
        );
        let config = self.settings.config.clone();
        let tx = self.prepared.0.clone();
        let waker = self.waker();
        // Reading the poses' conventions, the units and the time offset of a long recording
        // takes seconds: off the UI thread, like every calculation.
        let spawned = std::thread::Builder::new()
            .name("handeye-prepare".into())
            .spawn(move || {
                worker::configure_priority();
                let run = std::panic::AssertUnwindSafe(|| {
                    handeye::recording::prepare(hand, eye, &config, &how).map_err(|e| e.to_string())
                });
                let result = std::panic::catch_unwind(run)
                    .unwrap_or_else(|_| Err(crashed("a panic while pairing")));
                let _ = tx.send((job, result));
                waker.wake();
            });
        if let Err(e) = spawned {
            self.preparing = None;
            self.fail(About::Pairing, format!("pairing could not start: {e}"));
        }
    }

    /// Takes in a prepared recording: the data set the worker computes on.
    fn apply_prepared(
        &mut self,
        job: PrepareJob,
        result: Result<handeye::recording::Recording, String>,
    ) {
        match result {
            Ok(recording) => {
                self.clear_problems(About::Pairing);
                self.settings.config.conventions = recording.conventions;
                if let Some(words) = self.pending_applied.take() {
                    self.applied = Some(words);
                } else if job.detected {
                    self.applied = Some(applied_words(&recording, &job.reading));
                }
                let id = self.id();
                let recording = Arc::new(recording);
                self.loaded.set_data(DataSet {
                    id,
                    frames: Arc::new(recording.pairing.frames.clone()),
                    truth: job
                        .truth
                        .map(|x| pose::truth_in_unit(x, job.truth_unit, recording.units.length).0),
                    recording: Some(recording),
                    inputs: Arc::new(job.inputs),
                    lineage: job.lineage.unwrap_or(id),
                });
                self.remember_set();
                if let (Some(f), Some(p)) = (
                    &mut self.follow,
                    self.loaded.recording().map(|r| &r.pairing),
                ) {
                    f.growth.push((Instant::now(), p.paired));
                    f.growth
                        .retain(|(at, _)| at.elapsed() < std::time::Duration::from_secs(10));
                }
            }
            Err(e) => {
                self.clear_result();
                self.applied = None;
                self.pending_applied = None;
                let (hand, eye) = &job.names;
                self.fail(About::Pairing, format!("pairing {hand} with {eye}: {e}"));
            }
        }
        // Detection's choice is not a step to undo.
        self.history.resync(self.history_state());
    }

    /// Pairs again after the followed files grew: the rows of the shorter recording stay on
    /// screen, marked as recomputing, until the new ones arrive.
    pub fn repair_keeping_rows(&mut self) {
        self.keep_lineage = true;
        self.repair();
        self.keep_lineage = false;
    }

    /// Sets new conventions: re-pairs, and the result is recomputed.
    pub fn set_conventions(&mut self, conventions: Conventions) {
        if self.settings.config.conventions != conventions {
            self.settings.config.conventions = conventions;
            self.loaded.declare((
                handeye::detect::Declared::all(conventions),
                handeye::detect::Mode::Given,
            ));
            self.repair();
        }
    }

    /// Sends a request when the data or the parameters changed since the last one.
    fn request(&mut self) {
        let Some(data) = self.loaded.data().cloned() else {
            return;
        };
        let config = self.settings.config.clone();
        if self
            .requested
            .as_ref()
            .is_some_and(|(d, c)| *d == data.id && *c == config)
        {
            return;
        }
        let id = self.id();
        self.requested = Some((data.id, config.clone()));
        self.results.begin(id, &data, &config);
        self.worker.send(Request::Calibrate { id, data, config });
    }

    /// Takes in what the workers sent.
    fn receive(&mut self) {
        while let Ok(response) = self.worker.responses.try_recv() {
            if let Some(message) = self.results.take(response) {
                self.fail(About::Calculation, crashed(&message));
            }
        }
        while let Ok(response) = self.sweep_worker.responses.try_recv() {
            if let Response::Crashed { message } = &response {
                self.sweep.points = Some(Vec::new());
                self.fail(About::Calculation, crashed(message));
                continue;
            }
            self.sweep.receive(response);
        }
        while let Ok((job, result)) = self.prepared.1.try_recv() {
            if self.preparing == Some(job.job) {
                self.preparing = None;
                self.apply_prepared(job, result);
            }
        }
        while let Ok(dialog) = self.dialogs.1.try_recv() {
            match dialog {
                Dialog::Chosen(purpose, path) => {
                    self.status = None;
                    self.carry_out(purpose, &path);
                }
                Dialog::Cancelled => self.status = None,
                Dialog::Failed(purpose) => {
                    self.prompt = Some(prompt::PathPrompt::new(purpose, self).because(
                        "no file dialog could open here (no desktop portal or zenity): type or \
                         paste the path",
                    ));
                }
            }
        }
    }

    /// The length unit of the current recording ("units" when unknown).
    pub fn unit(&self) -> &'static str {
        self.loaded.recording().map_or("units", |r| r.units.name())
    }

    /// The result of the selected method for the data and parameters on screen, once it is in:
    /// what Export writes.
    pub fn current(&self) -> Option<&Calibration> {
        let (data, config) = self.results.request().as_ref()?;
        let method = self.settings.config.select;
        let current = self.loaded.data().is_some_and(|d| d.id == data.id)
            && *config == self.settings.config
            && self.results.fresh().contains(&method);
        current.then(|| self.shown()).flatten()
    }

    /// The selected method's row on screen: the current one, or while it is recomputed after a
    /// parameter change the previous one of the same data.
    pub fn shown(&self) -> Option<&Calibration> {
        let (data, _) = self.results.request().as_ref()?;
        if self.loaded.data().is_none_or(|d| d.lineage != data.lineage) {
            return None;
        }
        self.results
            .rows()
            .get(&self.settings.config.select)
            .and_then(|r| r.as_ref().ok())
            .map(|b| b.as_ref())
    }

    /// Whether the row on screen is being recomputed (it belongs to older parameters).
    pub fn recomputing(&self) -> bool {
        self.shown().is_some() && self.current().is_none()
    }

    /// Does what a chosen or typed path was for.
    pub fn carry_out(&mut self, purpose: prompt::Purpose, path: &Path) {
        use prompt::Purpose;
        match purpose {
            Purpose::Open(role) => self.open(role, path),
            Purpose::OpenBag => self.open_bag(path),
            Purpose::Export => self.export(path),
            Purpose::ExportFor(format) => self.export_for(format, path),
            Purpose::OpenSession => self.open_session(path),
            Purpose::SaveSession => self.save_session(path),
        }
    }

    /// Writes the result JSON, the same as `handeye calibrate --out`, atomically: the X, the
    /// inputs and the parameters of one computation.
    pub fn export(&mut self, path: &Path) {
        let Some(calibration) = self.current() else {
            let why = if self.loaded.data().is_none() {
                "nothing to export: there is no result for these files (open both files of a \
                 recording, or fix the error shown)"
            } else {
                "nothing to export yet: the calibration for these settings has not finished"
            };
            self.fail(About::Export, why.into());
            return;
        };
        let Some((data, config)) = &self.results.request() else {
            return;
        };
        let json =
            report::result_json(calibration, config, &data.inputs, data.recording.as_deref());
        let inputs: Vec<PathBuf> = data.inputs.iter().map(|i| i.path.clone()).collect();
        let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string());
        let done = format!("exported {}", path.display());
        self.write_export(path, &inputs, report::OutputKind::Result, text, done);
    }

    /// Writes an export of the current result atomically, never over one of its `inputs` nor
    /// over a file that is not handeye's own output of this `kind`, and says how it went.
    fn write_export(
        &mut self,
        path: &Path,
        inputs: &[PathBuf],
        kind: report::OutputKind,
        text: Result<String, String>,
        done: String,
    ) {
        let written = text.and_then(|text| {
            handeye::session::refuse_inputs(path, inputs.iter().map(|p| p.as_path()))
                .and_then(|()| report::refuse_foreign(path, kind))
                .and_then(|()| report::write_atomic(path, text.as_bytes()))
                .map_err(|e| e.to_string())
        });
        match written {
            Ok(()) => {
                self.clear_problems(About::Export);
                self.status = Some(done);
            }
            Err(e) => self.fail(About::Export, e),
        }
    }

    /// The frame names an export writes where none is typed: the frames a bag's streams were
    /// read between, else X's own names.
    pub fn frame_defaults(&self, conventions: &handeye::pose::Conventions) -> FrameNames {
        (self.bag_frames.as_ref())
            .and_then(|f| f.x_frames(conventions))
            .and_then(|(parent, child)| FrameNames::new(&parent, &child).ok())
            .unwrap_or_else(|| FrameNames::default_for(conventions.setup))
    }

    /// Writes X in a robot's format, as `handeye calibrate --export FORMAT:FILE` does, between
    /// the frames typed in the menu (where none is typed, a bag's frames or X's own), atomically.
    pub fn export_for(&mut self, format: handeye::export::Format, path: &Path) {
        self.clear_problems(About::Export);
        let (Some(calibration), Some((data, config))) = (self.current(), self.results.request())
        else {
            self.fail(
                About::Export,
                "nothing to export yet: there is no result for the settings on screen".into(),
            );
            return;
        };
        let (x, setup) = (calibration.x, config.conventions.setup);
        let unit = data.recording.as_ref().map(|r| r.units);
        let inputs: Vec<PathBuf> = data.inputs.iter().map(|i| i.path.clone()).collect();
        let frames =
            match (self.settings.robot_frames).names(self.frame_defaults(&config.conventions)) {
                Ok(frames) => frames,
                Err(e) => {
                    self.fail(About::Export, e.to_string());
                    return;
                }
            };
        let target = handeye::export::Target {
            setup,
            unit: unit.and_then(|u| u.length),
            frames,
        };
        if handeye::export::check(format, &target).is_err() {
            // The command line's advice names its flags: here it is said in the window's terms.
            let seen = unit.map_or(String::new(), |u| {
                format!(
                    " (the camera sees the pattern from {:.3} in the poses' unit)",
                    u.camera_distance
                )
            });
            self.fail(
                About::Export,
                format!(
                    "{} files hold metres, and this recording's length unit was not \
                     detected{seen}: export opencv, which keeps the poses' unit, or calibrate \
                     on the command line with the units declared (hand-units and eye-units)",
                    format.name()
                ),
            );
            return;
        }
        let text = handeye::export::write(format, &x, &target).map_err(|e| e.to_string());
        let done = format!("exported {} ({})", path.display(), format.name());
        self.write_export(path, &inputs, report::OutputKind::Export, text, done);
    }

    /// Opens a file dialog on its own thread; when none can open, the path field comes up.
    pub fn dialog(&mut self, purpose: prompt::Purpose) {
        use prompt::Purpose;
        #[cfg(test)]
        let possible = prompt::dialogs_possible() && !self.no_dialogs;
        #[cfg(not(test))]
        let possible = prompt::dialogs_possible();
        if !possible {
            self.prompt = Some(prompt::PathPrompt::new(purpose, self).because(
                "no file dialog can open here (no desktop session bus): type or paste the path",
            ));
            return;
        }
        let tx = self.dialogs.0.clone();
        self.status = Some("file dialog open…".into());
        std::thread::spawn(move || {
            let started = Instant::now();
            let dialog = rfd::FileDialog::new().set_title(purpose.title());
            let answer = match purpose {
                Purpose::Open(_) => dialog.pick_file(),
                // A rosbag2 recording is a folder (its .mcap or .db3 file alone opens too,
                // through Open hand poses or the path field).
                Purpose::OpenBag => dialog.pick_folder(),
                Purpose::OpenSession => dialog.add_filter("handeye session", &["json"]).pick_file(),
                Purpose::Export => dialog
                    .set_file_name("handeye-result.json")
                    .add_filter("JSON", &["json"])
                    .save_file(),
                Purpose::ExportFor(format) => dialog.set_file_name(format.file_name()).save_file(),
                Purpose::SaveSession => dialog
                    .set_file_name("handeye.session.json")
                    .add_filter("handeye session", &["json"])
                    .save_file(),
            };
            let _ = tx.send(match answer {
                Some(path) => Dialog::Chosen(purpose, path),
                // Nobody cancels a dialog within a second: it never opened.
                None if started.elapsed() < prompt::NO_DIALOG_WITHIN => Dialog::Failed(purpose),
                None => Dialog::Cancelled,
            });
        });
    }

    /// Files dropped on the window: JSON is a ground truth; otherwise a name with "eye" or
    /// "cam" is the eye file, anything else the hand file.
    fn dropped(&mut self, ctx: &egui::Context) {
        let files: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        for path in files {
            let name = path.to_string_lossy().to_lowercase();
            let role = if name.ends_with(".json") {
                InputRole::Truth
            } else if name.contains("eye") || name.contains("cam") {
                InputRole::Eye
            } else {
                InputRole::Hand
            };
            self.open(role, &path);
        }
    }

    /// Rebuilds the sphere's points when the motions, the chosen method's selection or the
    /// toggles changed.
    fn update_points(&mut self) {
        let select = self.settings.config.select;
        let key = (
            self.results.candidates_id(),
            select,
            self.results.row_ids().get(&select).copied().unwrap_or(0),
            self.settings.show_rejected,
            self.settings.colour_by_cluster,
        );
        if self.points_key == Some(key) || self.results.candidates().is_none() {
            return;
        }
        self.points_key = Some(key);
        let selected = self
            .results
            .rows()
            .get(&select)
            .and_then(|r| r.as_ref().ok());
        self.points = Arc::new(scene::sphere_points(
            self.results.candidates().as_ref(),
            selected.map(|c| c.as_ref()),
            self.settings.show_rejected,
            self.settings.colour_by_cluster,
        ));
        self.points_generation += 1;
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        use help::Command;
        // Typing in a text field keeps its own Ctrl+Z and friends.
        let typing = ctx.egui_wants_keyboard_input();
        for command in Command::ALL {
            if typing && command.is_edit() {
                continue;
            }
            let shortcut = command.shortcut();
            if ctx.input_mut(|i| i.consume_shortcut(&shortcut)) {
                self.command(ctx, command);
            }
        }
    }

    /// Carries out a menu command or its shortcut.
    pub fn command(&mut self, ctx: &egui::Context, command: help::Command) {
        use help::Command;
        use prompt::Purpose;
        match command {
            Command::OpenHand => self.dialog(Purpose::Open(InputRole::Hand)),
            Command::OpenEye => self.dialog(Purpose::Open(InputRole::Eye)),
            Command::OpenTruth => self.dialog(Purpose::Open(InputRole::Truth)),
            Command::OpenBag => self.dialog(Purpose::OpenBag),
            Command::OpenByPath => {
                let role = self.awaiting.unwrap_or(InputRole::Hand);
                self.prompt = Some(prompt::PathPrompt::new(Purpose::Open(role), self));
            }
            Command::Export => self.dialog(Purpose::Export),
            Command::ExportToPath => {
                self.prompt = Some(prompt::PathPrompt::new(Purpose::Export, self));
            }
            Command::TypeThetaT => self.focus = Some(help::Field::ThetaT),
            Command::TypeCodebook => self.focus = Some(help::Field::Codebook),
            Command::Undo => self.undo(),
            Command::Redo => self.redo(),
            Command::Help => {
                self.help = match self.help {
                    Some(_) => None,
                    None => Some(help::Page::Shortcuts),
                }
            }
            Command::Quit => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
        }
    }
}

/// The data set as it was read, in words: what detection and the unit check applied.
fn applied_words(recording: &handeye::recording::Recording, reading: &Reading) -> String {
    let mut words = vec![format!(
        "detected: {}",
        handeye::detect::describe(&recording.conventions)
    )];
    words.push(format!("lengths in {}", recording.units.name()));
    for (name, factor) in [
        ("hand", recording.hand_scale * reading.hand_scale),
        ("eye", recording.eye_scale * reading.eye_scale),
    ] {
        if factor != 1.0 {
            words.push(format!("{name} translations × {factor}"));
        }
    }
    if let Some(a) = &recording.alignment {
        words.push(format!("time offset {:+.4} s estimated", a.offset_s));
    }
    words.join("; ")
}

/// The time between frames and whether a calculation ran meanwhile, for measuring how live the
/// window stays (docs/PERFORMANCE.md); written as CSV when the window closes.
pub struct FrameLog {
    path: PathBuf,
    last: Option<Instant>,
    /// Interval since the previous frame, time spent building this one (ms), calculating,
    /// eframe's CPU time of the previous frame (building, tessellating, rendering; ms, without
    /// its pacing wait), and how many Table 1 rows of the current request are on screen.
    frames: Vec<(f64, f64, bool, f64, usize)>,
    started: Option<Instant>,
    previous_cpu_ms: f64,
    /// How long this frame waited to be paced: eframe counts it in the frame's CPU time.
    waited_ms: f64,
}

impl FrameLog {
    /// At most this many frames are kept (about an hour at 20 frames a second).
    const MAX_FRAMES: usize = 72_000;

    fn new(path: PathBuf) -> FrameLog {
        FrameLog {
            path,
            last: None,
            frames: Vec::new(),
            started: None,
            previous_cpu_ms: f64::NAN,
            waited_ms: 0.0,
        }
    }

    fn frame(&mut self, previous_cpu_s: Option<f32>, waited: std::time::Duration) {
        self.previous_cpu_ms =
            previous_cpu_s.map_or(f64::NAN, |s| f64::from(s) * 1e3 - self.waited_ms);
        self.waited_ms = waited.as_secs_f64() * 1e3;
        let now = Instant::now();
        self.started = Some(now);
        self.last = self.last.or(Some(now));
    }

    fn built(&mut self, computing: bool, rows: usize) {
        let now = Instant::now();
        if let (Some(last), Some(started)) = (self.last, self.started)
            && self.frames.len() < Self::MAX_FRAMES
        {
            let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
            self.frames.push((
                ms(started.duration_since(last)),
                ms(now.duration_since(started)),
                computing,
                self.previous_cpu_ms,
                rows,
            ));
        }
        self.last = self.started;
    }

    fn write(&self) {
        let mut text =
            String::from("interval_ms,build_ms,computing,previous_frame_cpu_ms,fresh_rows\n");
        for (interval, build, computing, cpu, rows) in &self.frames {
            text.push_str(&format!(
                "{interval:.3},{build:.3},{},{cpu:.3},{rows}\n",
                u8::from(*computing)
            ));
        }
        if let Err(e) = std::fs::write(&self.path, text) {
            eprintln!(
                "handeye: the frame log {} was not written: {e}",
                self.path.display()
            );
        }
    }
}

/// The bundled sample's inputs are recorded as `sample …`, not as files.
pub fn is_sample(path: &Path) -> bool {
    path.to_string_lossy().starts_with("sample ")
}

/// What the window says when a calculation panicked.
fn crashed(message: &str) -> String {
    format!(
        "internal error while calculating ({message}): the calculation restarted and the session \
         is autosaved; change a parameter to try again, and please report this"
    )
}

/// DejaVu Sans (bundled, as for the CLI's plots) behind egui's own font, for θ, ≥, ▶, ⚠ and
/// the other symbols a calibration tool needs.
fn add_fallback_font(ctx: &egui::Context) {
    use egui::epaint::text::{FontInsert, FontPriority, InsertFontFamily};
    let families = [egui::FontFamily::Proportional, egui::FontFamily::Monospace]
        .map(|family| InsertFontFamily {
            family,
            priority: FontPriority::Lowest,
        })
        .to_vec();
    ctx.add_font(FontInsert::new(
        "DejaVuSans",
        egui::FontData::from_static(include_bytes!("../../assets/fonts/DejaVuSans.ttf")),
        families,
    ));
}

fn sample_input(role: InputRole) -> Input {
    let (text, name, role) = match role {
        InputRole::Eye => (SAMPLE_EYE, "sample synth108/eye.tum", InputRole::Eye),
        _ => (SAMPLE_HAND, "sample synth108/hand.tum", InputRole::Hand),
    };
    let path = Path::new(name);
    // The bundled sample is checked by the tests; an empty stream would only mean no data.
    let stream = pose::parse_poses(text, path, None).unwrap_or(PoseStream {
        path: path.to_path_buf(),
        format: pose::Format::Tum,
        poses: Vec::new(),
        warnings: Vec::new(),
    });
    Input {
        stream,
        record: InputFile::from_bytes(role, path, text.as_bytes()),
        name: name.to_string(),
        path: None,
    }
}

/// The stream a two-stream file gives besides the one asked for.
fn other_stream(role: pose::Role) -> pose::Role {
    match role {
        pose::Role::Hand => pose::Role::Eye,
        pose::Role::Eye => pose::Role::Hand,
    }
}

fn sample_truth() -> Option<TruthInput> {
    let name = Path::new("sample synth108/truth.json");
    let x = pose::parse_truth(SAMPLE_TRUTH, name, pose::Setup::EyeInHand).ok()?;
    Some(TruthInput {
        x,
        unit: None,
        record: InputFile::from_bytes(InputRole::Truth, name, SAMPLE_TRUTH.as_bytes()),
    })
}

impl HandeyeApp {
    /// A calculation is running: see [`busy`].
    pub(crate) fn busy(&self, ui: &mut egui::Ui) {
        busy(ui, self.frames_are_costly);
    }
}

/// Where frames are costly, frames that neither input nor news asked for start at least this far
/// apart while a calculation runs: they only let egui's layout settle.
const COSTLY_FRAME_SPACING: std::time::Duration = std::time::Duration::from_millis(500);

/// How often a paced frame looks for news while it waits.
const NEWS_POLL: std::time::Duration = std::time::Duration::from_millis(10);

impl HandeyeApp {
    /// Whether a calculation runs: a pairing, the rows of a data set not all in, their
    /// bootstrap (which runs after the rows are done), or a sweep. Without a data set (one file
    /// open, the other awaited) nothing is calculating.
    fn computing(&self) -> bool {
        self.preparing.is_some()
            || self.bag_picker.as_ref().is_some_and(|p| p.busy())
            || self.sweep.running()
            || self.results.bootstrap_progress().is_some()
            || (self.loaded.data().is_some() && !self.results.done())
    }

    /// Spaces the frames that no input asked for while a calculation runs, where frames are
    /// costly. egui asks for the next frame itself whenever the layout changes (new widgets, a
    /// grid's or a scroll area's new size), and a frame that changes the layout again asks for
    /// another: on a software adapter, opening a 1,500-frame recording drew 20 frames before
    /// its first row, back to back, 70-100 ms of both cores each (before the panels' fill and
    /// the sphere's redraw left the frames). Waiting here leaves the cores to the calculation;
    /// a frame with input or with news from a calculation is drawn at once, and news arriving
    /// during the wait ends it. Returns the wait.
    fn pace(&mut self, ctx: &egui::Context) -> std::time::Duration {
        // A second pass of the same frame (egui reruns one when the layout asks for it) has
        // handed its input to the first: it is never made to wait.
        if ctx.current_pass_index() > 0 {
            return std::time::Duration::ZERO;
        }
        use std::sync::atomic::Ordering;
        let start = Instant::now();
        let asked = ctx.input(|i| !i.raw.events.is_empty() || i.pointer.any_down());
        let news = self.news.swap(false, Ordering::AcqRel);
        let since = self.last_frame.map(|last| last.elapsed());
        if let Some(wait) = pacing(
            self.frames_are_costly,
            self.computing(),
            asked || news,
            since,
        ) {
            let until = start + wait;
            while !self.news.swap(false, Ordering::AcqRel) {
                let now = Instant::now();
                if now >= until {
                    break;
                }
                std::thread::sleep((until - now).min(NEWS_POLL));
            }
        }
        self.last_frame = Some(Instant::now());
        start.elapsed()
    }

    /// Lets the clear of each frame paint the panels' background instead of their own fills.
    /// On a software renderer (Mesa's llvmpipe) a fill is blended pixel by pixel: one over the
    /// whole window at 1280 × 720 cost 60–90 ms of the two cores a frame, the clear almost
    /// nothing. The window looks the same. Only the real window does this, since a test
    /// harness clears to transparent. Once: a second call would take the transparent fill for
    /// the panels' colour. A style set later brings the fills back, which costs only speed.
    pub fn panels_on_clear(&mut self) {
        if self.panel_clear.is_some() {
            return;
        }
        let fill_of = |theme| self.ctx.style_of(theme).visuals.panel_fill;
        self.panel_clear = Some([fill_of(egui::Theme::Dark), fill_of(egui::Theme::Light)]);
        self.ctx
            .all_styles_mut(|style| style.visuals.panel_fill = egui::Color32::TRANSPARENT);
    }

    /// The panels' colour that the clear paints, in the dark or the light theme.
    fn panel_clear(&self, dark: bool) -> Option<egui::Color32> {
        self.panel_clear
            .map(|[dark_fill, light_fill]| if dark { dark_fill } else { light_fill })
    }
}

/// How long a frame waits (see [`HandeyeApp::pace`]), `since` the last frame started.
fn pacing(
    frames_are_costly: bool,
    computing: bool,
    asked: bool,
    since: Option<std::time::Duration>,
) -> Option<std::time::Duration> {
    if !frames_are_costly || !computing || asked {
        return None;
    }
    COSTLY_FRAME_SPACING
        .checked_sub(since?)
        .filter(|wait| !wait.is_zero())
}

/// How a calculation thread tells the window it sent something: news for the pacing, and a
/// frame to show it.
#[derive(Clone)]
struct Waker {
    ctx: egui::Context,
    news: Arc<std::sync::atomic::AtomicBool>,
    frames_are_costly: bool,
}

impl Waker {
    fn wake(&self) {
        self.news.store(true, std::sync::atomic::Ordering::Release);
        wake_for(&self.ctx, self.frames_are_costly);
    }
}

impl HandeyeApp {
    /// The waker of this window's calculation threads.
    fn waker(&self) -> Waker {
        Waker {
            ctx: self.ctx.clone(),
            news: self.news.clone(),
            frames_are_costly: self.frames_are_costly,
        }
    }
}

/// How long news from a calculation waits for the frame that shows it where frames are costly:
/// news arriving meanwhile shares that frame.
const COSTLY_WAKE: std::time::Duration = std::time::Duration::from_millis(100);

/// Wakes the window for news from a calculation thread. An immediate request costs egui two
/// frames; where frames are costly (a software adapter: about 40 ms of both cores each at
/// 1280 × 720) a short delay costs one, shared by all the news of that interval.
fn wake_for(ctx: &egui::Context, frames_are_costly: bool) {
    if frames_are_costly {
        ctx.request_repaint_after(COSTLY_WAKE);
    } else {
        ctx.request_repaint();
    }
}

/// A calculation is running: a spinner, or where frames are costly (see
/// `HandeyeApp::frames_are_costly`) a still mark, since a spinner asks for every frame.
pub(crate) fn busy(ui: &mut egui::Ui, frames_are_costly: bool) {
    if frames_are_costly {
        ui.weak("…");
    } else {
        ui.spinner();
    }
}

impl eframe::App for HandeyeApp {
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        // eframe's own default where the panels paint themselves.
        self.panel_clear(visuals.dark_mode)
            .unwrap_or(egui::Color32::from_rgba_unmultiplied(12, 12, 12, 180))
            .to_normalized_gamma_f32()
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let waited = self.pace(&ctx);
        if let Some(log) = &mut self.frame_log {
            log.frame(frame.info().cpu_usage, waited);
        }
        self.receive();
        self.dropped(&ctx);
        self.shortcuts(&ctx);
        self.request();
        self.update_points();
        // Where the clear paints the panels, their colour stays in the stack of every Ui
        // within, though nothing paints it there: what is drawn "on the background" (a scroll
        // area's fade) takes its colour from the stack. The scope is there either way, so that
        // the panels' ids (and their sizes kept in egui's memory) do not depend on it; it
        // moved them once, so panel sizes and open sections saved before it start afresh.
        let behind = self
            .panel_clear(ctx.global_style().visuals.dark_mode)
            .unwrap_or(egui::Color32::TRANSPARENT);
        let info = egui::UiStackInfo::default().with_frame(egui::Frame::NONE.fill(behind));
        let window = egui::UiBuilder::new().id_salt("window").ui_stack_info(info);
        ui.scope_builder(window, |ui| panels::ui(self, ui));
        let pointer_down = ctx.input(|i| i.pointer.any_down());
        self.history.observe(self.history_state(), pointer_down);
        if let Some(again) = self.autosave_tick() {
            // A change made just after a write is written on a later frame.
            ctx.request_repaint_after(again);
        }
        if let Some(again) = self.follow_tick() {
            ctx.request_repaint_after(again);
        }
        let computing = self.computing();
        if let Some(log) = &mut self.frame_log {
            log.built(computing, self.results.fresh().len());
        }
        if computing {
            // Keep the spinner and the elapsed time moving at 20 frames a second, or the
            // progress once a second where frames cost the calculation its cores.
            let every = if self.frames_are_costly { 1000 } else { 50 };
            ctx.request_repaint_after(std::time::Duration::from_millis(every));
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        // The data set is remembered with the parameters it has now.
        if self.loaded.data().is_some() {
            self.remember_set();
        }
        eframe::set_value(storage, eframe::APP_KEY, &self.settings);
    }

    fn on_exit(&mut self) {
        if let Some(log) = &self.frame_log {
            log.write();
        }
        self.end_autosave();
    }
}

impl HandeyeApp {
    /// Whether the sphere can be drawn (a wgpu renderer is present).
    pub fn has_gpu(&self) -> bool {
        self.gpu
    }

    /// The sphere's points and their generation.
    pub fn points(&self) -> (Arc<Vec<PointInstance>>, u64) {
        (self.points.clone(), self.points_generation)
    }

    /// Asks the sweep worker for Fig. 3/4 at the current parameters.
    pub fn start_sweep(&mut self) {
        let Some(data) = self.loaded.data().cloned() else {
            return;
        };
        let id = self.id();
        let max = self.results.preselected().unwrap_or(1000);
        let step = 50;
        let sizes: Vec<usize> = (1..=(max.min(1100) / step).max(1))
            .map(|k| k * step)
            .collect();
        self.sweep.start(id, data.id, sizes.len() * 2);
        self.sweep_worker.send(Request::Sweep {
            id,
            data,
            config: self.settings.config.clone(),
            sizes,
        });
    }
}
