//! The desktop app: loads hand/eye sequences, shows the rotation axes and the codebook on a
//! wgpu-rendered sphere, recomputes live in a background worker as parameters change, shows the
//! paper's Table 1 and Fig. 3/4, and exports the result JSON. It computes no calibration itself:
//! every number comes from the library through [`worker`].

mod panels;
pub mod session;
pub mod sphere;
mod sweep;
pub mod worker;

#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Instant;

use handeye::Config;
use handeye::pipeline::{Calibration, Prepared};
use handeye::pose::{self, Conventions, Pairing, PoseStream, ReadOptions};
use handeye::report::{self, InputFile};
use handeye::select::Method;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use sphere::{OrbitCamera, PointInstance};
use worker::{DataSet, Request, Response, Worker};

/// The bundled sample: the paper's *Synth* size, so the window opens with data from anywhere.
const SAMPLE_HAND: &str = include_str!("../../sample_data/synth108/hand.tum");
const SAMPLE_EYE: &str = include_str!("../../sample_data/synth108/eye.tum");
const SAMPLE_TRUTH: &str = include_str!("../../sample_data/synth108/truth.json");

/// Files given on the command line.
#[derive(Debug, Default, Clone)]
pub struct Initial {
    pub hand: Option<PathBuf>,
    pub eye: Option<PathBuf>,
    pub truth: Option<PathBuf>,
    /// Where to autosave the session, and the slot the panic hook writes from.
    pub autosave: Option<(PathBuf, session::Slot)>,
}

/// What persists between runs.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub config: Config,
    /// Quaternion order, Euler angles, scale: how pose files are read.
    pub reading: Reading,
    pub show_rejected: bool,
    pub colour_by_cluster: bool,
    pub recent: Vec<PathBuf>,
    pub camera: OrbitCamera,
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
        }
    }
}

/// How pose files are read: the options of every reader, with a scale per stream.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Reading {
    pub options: ReadOptions,
    pub hand_scale: f64,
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
    pub fn for_role(&self, role: pose::Role) -> ReadOptions {
        ReadOptions {
            role: Some(role),
            scale: match role {
                pose::Role::Hand => self.hand_scale,
                pose::Role::Eye => self.eye_scale,
            },
            ..self.options
        }
    }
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

/// Which file a dialog or a drop is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Hand,
    Eye,
    Truth,
}

/// Answers of file dialogs, which run on their own threads so the UI never waits.
enum Dialog {
    Open(Role, PathBuf),
    Export(PathBuf),
    OpenSession(PathBuf),
    SaveSession(PathBuf),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tab {
    Calibration,
    Sweep,
}

/// The results of the newest request.
#[derive(Default)]
pub struct Results {
    pub id: u64,
    pub rows: BTreeMap<Method, Result<Box<Calibration>, String>>,
    pub candidates: Option<(Arc<Prepared>, f64)>,
    /// Requests the candidates and the vq row came from: old rows stay on screen until new
    /// ones replace them.
    pub candidates_id: u64,
    pub vq_id: u64,
    /// How many motions the candidates' θt keeps, counted once when they arrive.
    pub preselected: Option<usize>,
    /// Bootstrap resamples done of the total, while it runs.
    pub bootstrap_progress: Option<(usize, usize)>,
    /// Why the bootstrap failed.
    pub bootstrap_error: Option<String>,
    pub started: Option<Instant>,
    pub done: bool,
}

pub struct HandeyeApp {
    pub settings: Settings,
    pub hand: Input,
    pub eye: Input,
    pub truth: Option<(Isometry3<f64>, InputFile)>,
    pub pairing: Option<Pairing>,
    /// What `--time-offset auto` found for the current pairing.
    pub alignment: Option<handeye::timing::TimeAlignment>,
    /// Whether the files look like other conventions or units than the settings say.
    pub detection: Option<handeye::detect::Detection>,
    pub data: Option<DataSet>,
    /// The recording the data set was made from.
    pub recording: Option<Arc<handeye::recording::Recording>>,
    /// What the user declared about this data set's conventions, and whether the rest is
    /// detected (new files) or taken as declared (a convention chosen in the window, a session).
    pub declared: (handeye::detect::Declared, handeye::detect::Mode),
    pub results: Results,
    pub error: Option<String>,
    pub status: Option<String>,
    /// Things to know about an opened or restored session (changed inputs, for example).
    pub notes: Vec<String>,
    pub autosave: Option<session::Autosave>,
    pub tab: Tab,
    pub sweep: sweep::SweepState,
    /// Where the sphere was last drawn, for hovering.
    pub sphere_rect: Option<egui::Rect>,
    points: Arc<Vec<PointInstance>>,
    points_generation: u64,
    points_key: Option<(u64, u64, bool, bool)>,
    requested: Option<(u64, Config)>,
    next_id: u64,
    worker: Worker,
    sweep_worker: Worker,
    dialogs: (Sender<Dialog>, Receiver<Dialog>),
    gpu: bool,
}

impl HandeyeApp {
    /// Builds the app, installs the sphere renderer and loads the sample or the given files.
    pub fn new(cc: &eframe::CreationContext<'_>, initial: Initial) -> HandeyeApp {
        add_fallback_font(&cc.egui_ctx);
        // Light, like the paper's Fig. 2: dark codebook dots on a pale sphere.
        cc.egui_ctx.set_theme(egui::Theme::Light);
        let gpu = cc.wgpu_render_state.as_ref().map(sphere::install).is_some();
        let settings: Settings = cc
            .storage
            .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
            .unwrap_or_default();
        let wake = |ctx: &egui::Context| {
            let ctx = ctx.clone();
            move || ctx.request_repaint()
        };
        let mut app = HandeyeApp {
            settings,
            hand: sample_input(Role::Hand),
            eye: sample_input(Role::Eye),
            truth: sample_truth(),
            pairing: None,
            alignment: None,
            detection: None,
            data: None,
            recording: None,
            declared: Default::default(),
            results: Results::default(),
            error: None,
            status: None,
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
            worker: Worker::start(wake(&cc.egui_ctx)),
            sweep_worker: Worker::start(wake(&cc.egui_ctx)),
            dialogs: channel(),
            gpu,
        };
        let files_given = initial.hand.is_some() || initial.eye.is_some();
        let given = [
            (Role::Hand, initial.hand),
            (Role::Eye, initial.eye),
            (Role::Truth, initial.truth),
        ];
        for (role, path) in given {
            if let Some(path) = path {
                app.open(role, &path);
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
        app.repair();
        app
    }

    fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    /// Loads a file for a role; on failure the current data stay and the error is shown.
    pub fn open(&mut self, role: Role, path: &Path) {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        let read = |role: pose::Role| {
            pose::read_poses_with(path, &self.settings.reading.for_role(role)).and_then(|stream| {
                let kind = match role {
                    pose::Role::Hand => "hand",
                    pose::Role::Eye => "eye",
                };
                Ok(Input {
                    stream,
                    record: InputFile::new(kind, path)?,
                    name: name.clone(),
                    path: Some(path.to_path_buf()),
                })
            })
        };
        let loaded = match role {
            Role::Hand | Role::Eye => {
                let this = if role == Role::Hand {
                    pose::Role::Hand
                } else {
                    pose::Role::Eye
                };
                read(this).and_then(|input| {
                    // A file with both streams (OpenCV, MoveIt, easy_handeye2) fills both.
                    let other = if input.stream.format.holds_both() {
                        let other = match this {
                            pose::Role::Hand => pose::Role::Eye,
                            pose::Role::Eye => pose::Role::Hand,
                        };
                        Some(read(other)?)
                    } else {
                        None
                    };
                    Ok((input, other))
                })
            }
            Role::Truth => {
                match report::read_truth(path, self.settings.config.conventions.setup)
                    .and_then(|x| Ok((x, InputFile::new("truth", path)?)))
                {
                    Ok(truth) => {
                        self.truth = Some(truth);
                        self.remember(path);
                        self.error = None;
                        self.repair();
                    }
                    Err(e) => self.error = Some(e.to_string()),
                }
                return;
            }
        };
        match loaded {
            Ok((input, other)) => {
                // The bundled sample's truth says nothing about other recordings.
                let from_sample = |r: &InputFile| r.path.to_string_lossy().starts_with("sample ");
                if self.truth.as_ref().is_some_and(|(_, r)| from_sample(r)) {
                    self.truth = None;
                }
                match role {
                    Role::Hand => self.hand = input,
                    _ => self.eye = input,
                }
                // New data: its conventions are detected afresh.
                self.declared = Default::default();
                if let Some(other) = other {
                    match role {
                        Role::Hand => self.eye = other,
                        _ => self.hand = other,
                    }
                }
                self.remember(path);
                self.error = None;
                self.repair();
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Reads the opened files again with the current reading options (the sample stays).
    pub fn reread(&mut self) {
        let paths = [
            (Role::Hand, self.hand.path.clone()),
            (Role::Eye, self.eye.path.clone()),
        ];
        let both = self.hand.path.is_some() && self.hand.path == self.eye.path;
        // The same data read another way: what was declared about it stands.
        let declared = self.declared;
        for (role, path) in paths {
            if let Some(path) = path {
                self.open(role, &path);
                self.declared = declared;
                if both {
                    break;
                }
            }
        }
        self.repair();
    }

    fn remember(&mut self, path: &Path) {
        let recent = &mut self.settings.recent;
        recent.retain(|p| p != path);
        recent.insert(0, path.to_path_buf());
        recent.truncate(8);
    }

    /// Pairs the two streams again (new files or new conventions) and starts a new data set.
    pub fn repair(&mut self) {
        let config = &self.settings.config;
        let reading = &self.settings.reading;
        let how = handeye::recording::Interpretation {
            declared: self.declared.0,
            mode: self.declared.1,
            declared_unit: None,
            fix_units: reading.hand_scale == 1.0 && reading.eye_scale == 1.0,
            every: 1,
        };
        match handeye::recording::prepare(
            self.hand.stream.clone(),
            self.eye.stream.clone(),
            config,
            &how,
        ) {
            Ok(recording) => {
                self.settings.config.conventions = recording.conventions;
                self.alignment = recording.alignment;
                self.detection = recording.detection.clone();
                let id = self.id();
                let recording = Arc::new(recording);
                self.data = Some(DataSet {
                    id,
                    frames: Arc::new(recording.pairing.frames.clone()),
                    truth: self.truth.as_ref().map(|(x, _)| *x),
                    recording: Some(recording.clone()),
                });
                self.pairing = Some(recording.pairing.clone());
                self.recording = Some(recording);
            }
            Err(e) => {
                self.error = Some(format!(
                    "pairing {} with {}: {e}",
                    self.hand.name, self.eye.name
                ));
            }
        }
    }

    /// Sets new conventions: re-pairs, and the result is recomputed.
    pub fn set_conventions(&mut self, conventions: Conventions) {
        if self.settings.config.conventions != conventions {
            self.settings.config.conventions = conventions;
            self.declared = (
                handeye::detect::Declared::all(conventions),
                handeye::detect::Mode::Given,
            );
            self.repair();
        }
    }

    /// Sends a request when the data or the parameters changed since the last one.
    fn request(&mut self) {
        let Some(data) = self.data.clone() else {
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
        self.results.id = id;
        self.results.done = false;
        self.results.bootstrap_progress = None;
        self.results.bootstrap_error = None;
        self.results.started = Some(Instant::now());
        self.worker.send(Request::Calibrate { id, data, config });
    }

    /// Takes in what the workers sent.
    fn receive(&mut self) {
        while let Ok(response) = self.worker.responses.try_recv() {
            match response {
                Response::Motions {
                    id,
                    prepared,
                    theta_t,
                    preselected,
                } if id == self.results.id => {
                    self.results.preselected = Some(preselected);
                    self.results.candidates = Some((prepared, theta_t));
                    self.results.candidates_id = id;
                }
                Response::Row { id, method, result } if id == self.results.id => {
                    if method == Method::Vq {
                        self.results.vq_id = id;
                    }
                    self.results.rows.insert(method, result);
                }
                Response::Done { id, .. } if id == self.results.id => self.results.done = true,
                Response::Bootstrap {
                    id,
                    method,
                    done,
                    total,
                    result,
                } if id == self.results.id => match result {
                    None => self.results.bootstrap_progress = Some((done, total)),
                    Some(result) => {
                        self.results.bootstrap_progress = None;
                        match result {
                            Ok(judged) => {
                                if let Some(Ok(row)) = self.results.rows.get_mut(&method) {
                                    row.uncertainty = Some(judged.uncertainty);
                                    if judged.verdict.is_some() {
                                        row.verdict = judged.verdict;
                                    }
                                }
                            }
                            Err(e) => self.results.bootstrap_error = Some(e),
                        }
                    }
                },
                Response::Crashed { message } => {
                    self.results.done = true;
                    self.error = Some(crashed(&message));
                }
                _ => {}
            }
        }
        while let Ok(response) = self.sweep_worker.responses.try_recv() {
            if let Response::Crashed { message } = &response {
                self.sweep.points = Some(Vec::new());
                self.error = Some(crashed(message));
                continue;
            }
            self.sweep.receive(response);
        }
        while let Ok(dialog) = self.dialogs.1.try_recv() {
            match dialog {
                Dialog::Open(role, path) => self.open(role, &path),
                Dialog::Export(path) => self.export(&path),
                Dialog::OpenSession(path) => self.open_session(&path),
                Dialog::SaveSession(path) => self.save_session(&path),
            }
        }
    }

    /// The length unit of the current recording ("units" when unknown).
    pub fn unit(&self) -> &'static str {
        self.recording.as_ref().map_or("units", |r| r.units.name())
    }

    /// The result of the selected method, when it is in.
    pub fn current(&self) -> Option<&Calibration> {
        self.results
            .rows
            .get(&self.settings.config.select)
            .and_then(|r| r.as_ref().ok())
            .map(|b| b.as_ref())
    }

    /// Writes the result JSON, the same as `handeye calibrate --out`, atomically.
    pub fn export(&mut self, path: &Path) {
        let Some(calibration) = self.current() else {
            self.error = Some("nothing to export yet: the calibration has not finished".into());
            return;
        };
        let mut inputs = vec![self.hand.record.clone(), self.eye.record.clone()];
        if let Some((_, record)) = &self.truth {
            inputs.push(record.clone());
        }
        let json = report::result_json(
            calibration,
            &self.settings.config,
            &inputs,
            self.recording.as_deref(),
        );
        if let Err(e) =
            handeye::session::refuse_inputs(path, inputs.iter().map(|i| i.path.as_path()))
        {
            self.error = Some(e.to_string());
            return;
        }
        let written = serde_json::to_string_pretty(&json)
            .map_err(|e| e.to_string())
            .and_then(|text| {
                report::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())
            });
        match written {
            Ok(()) => self.status = Some(format!("exported {}", path.display())),
            Err(e) => self.error = Some(e),
        }
    }

    /// Opens a file dialog on its own thread.
    pub fn dialog(&self, role: Option<Role>) {
        let tx = self.dialogs.0.clone();
        let title = match role {
            Some(Role::Hand) => "Open hand poses",
            Some(Role::Eye) => "Open eye poses",
            Some(Role::Truth) => "Open ground truth",
            None => "Export result",
        };
        std::thread::spawn(move || {
            let dialog = rfd::FileDialog::new().set_title(title);
            let answer = match role {
                Some(role) => dialog.pick_file().map(|p| Dialog::Open(role, p)),
                None => dialog
                    .set_file_name("handeye-result.json")
                    .add_filter("JSON", &["json"])
                    .save_file()
                    .map(Dialog::Export),
            };
            if let Some(answer) = answer {
                let _ = tx.send(answer);
            }
        });
    }

    /// Opens a session dialog (open, or save) on its own thread.
    pub fn session_dialog(&self, save: bool) {
        let tx = self.dialogs.0.clone();
        std::thread::spawn(move || {
            let dialog = rfd::FileDialog::new().add_filter("handeye session", &["json"]);
            let answer = if save {
                dialog
                    .set_title("Save session")
                    .set_file_name("handeye.session.json")
                    .save_file()
                    .map(Dialog::SaveSession)
            } else {
                dialog
                    .set_title("Open session")
                    .pick_file()
                    .map(Dialog::OpenSession)
            };
            if let Some(answer) = answer {
                let _ = tx.send(answer);
            }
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
                Role::Truth
            } else if name.contains("eye") || name.contains("cam") {
                Role::Eye
            } else {
                Role::Hand
            };
            self.open(role, &path);
        }
    }

    /// Rebuilds the sphere's points when the motions, the selection or the toggles changed.
    fn update_points(&mut self) {
        let key = (
            self.results.candidates_id,
            self.results.vq_id,
            self.settings.show_rejected,
            self.settings.colour_by_cluster,
        );
        if self.points_key == Some(key) || self.results.candidates.is_none() {
            return;
        }
        self.points_key = Some(key);
        let vq = self
            .results
            .rows
            .get(&Method::Vq)
            .and_then(|r| r.as_ref().ok());
        self.points = Arc::new(panels::sphere_points(
            self.results.candidates.as_ref(),
            vq.map(|c| c.as_ref()),
            self.settings.show_rejected,
            self.settings.colour_by_cluster,
        ));
        self.points_generation += 1;
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let pressed = |key| {
            ctx.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, key)))
        };
        if pressed(Key::H) {
            self.dialog(Some(Role::Hand));
        }
        if pressed(Key::E) {
            self.dialog(Some(Role::Eye));
        }
        if pressed(Key::T) {
            self.dialog(Some(Role::Truth));
        }
        if pressed(Key::S) {
            self.dialog(None);
        }
    }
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

fn sample_input(role: Role) -> Input {
    let (text, name, kind) = match role {
        Role::Eye => (SAMPLE_EYE, "sample synth108/eye.tum", "eye"),
        _ => (SAMPLE_HAND, "sample synth108/hand.tum", "hand"),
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
        record: InputFile::from_bytes(kind, path, text.as_bytes()),
        name: name.to_string(),
        path: None,
    }
}

fn sample_truth() -> Option<(Isometry3<f64>, InputFile)> {
    let name = Path::new("sample synth108/truth.json");
    let x = report::parse_truth(SAMPLE_TRUTH, name, pose::Setup::EyeInHand).ok()?;
    Some((
        x,
        InputFile::from_bytes("truth", name, SAMPLE_TRUTH.as_bytes()),
    ))
}

impl eframe::App for HandeyeApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.receive();
        self.dropped(&ctx);
        self.shortcuts(&ctx);
        self.request();
        self.update_points();
        panels::ui(self, ui);
        self.autosave_tick();
        if self.autosave.is_some() {
            // A change made just after a write is written on a later frame.
            ctx.request_repaint_after(std::time::Duration::from_secs(1));
        }
        if !self.results.done || self.sweep.running() {
            // Keep the spinner and elapsed time moving while the worker runs.
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.settings);
    }

    fn on_exit(&mut self) {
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
        let Some(data) = self.data.clone() else {
            return;
        };
        let id = self.id();
        let max = self.results.preselected.unwrap_or(1000);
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
