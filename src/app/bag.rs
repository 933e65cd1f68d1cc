//! File ▸ Open ROS 2 bag…: a bag opens to a picker of its tf frame pairs and topics of poses
//! with their rates (read on a thread, `bag::Bag::info`); the hand and eye chosen there are
//! read on a thread too (`bag::Bag::read`), and become the two inputs as two files would,
//! in metres, declared (ROS's unit), then paired once.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};

use egui::{Color32, RichText};
use handeye::bag::{Bag, BagInfo, BagSources, BagStreams, Kind, Source};
use handeye::input::{InputFile, InputRole};

use super::{HandeyeApp, Input};

/// One stream's choice in the picker: two tf frames, or a topic.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Choice {
    /// Read from tf (else from `topic`).
    pub tf: bool,
    /// The tf parent frame.
    pub parent: String,
    /// The tf child frame.
    pub child: String,
    /// The topic of poses.
    pub topic: String,
}

impl Choice {
    fn of(source: Option<&Source>) -> Choice {
        match source {
            Some(Source::Tf { parent, child }) => Choice {
                tf: true,
                parent: parent.clone(),
                child: child.clone(),
                topic: String::new(),
            },
            Some(Source::Topic(topic)) => Choice {
                tf: false,
                topic: topic.clone(),
                ..Choice::default()
            },
            None => Choice {
                tf: true,
                ..Choice::default()
            },
        }
    }

    /// The source, or what is missing.
    pub fn source(&self) -> Result<Source, &'static str> {
        if self.tf {
            if self.parent.is_empty() || self.child.is_empty() {
                return Err("choose both frames");
            }
            Ok(Source::Tf {
                parent: self.parent.clone(),
                child: self.child.clone(),
            })
        } else if self.topic.is_empty() {
            Err("choose a topic")
        } else {
            Ok(Source::Topic(self.topic.clone()))
        }
    }
}

/// What a thread of the picker answers.
type Answer<T> = Receiver<Result<T, String>>;

/// Where the picker is.
enum State {
    /// Its topics and tf are being read.
    Listing(Answer<(Bag, BagInfo)>),
    /// Shown, for a choice.
    Ready(Bag, BagInfo),
    /// The chosen streams are being read.
    Reading(Bag, BagInfo, BagSources, Answer<(BagStreams, String)>),
}

/// The bag being opened, until its streams are read or the picker is closed.
pub struct BagPicker {
    /// The bag as given.
    pub path: PathBuf,
    state: State,
    /// The hand's choice.
    pub hand: Choice,
    /// The eye's choice.
    pub eye: Choice,
    /// Why the last reading failed, shown in the picker.
    pub problem: Option<String>,
    /// The streams a session named: chosen, and read as soon as the listing is in.
    preset: Option<BagSources>,
    /// How far the thread has read, in thousandths (a large bag takes seconds).
    progress: Arc<AtomicU64>,
}

impl BagPicker {
    /// Whether the picker waits for a thread.
    pub fn busy(&self) -> bool {
        !matches!(self.state, State::Ready(..))
    }

    /// How far the running thread has read, 0 to 1.
    pub fn done(&self) -> f32 {
        self.progress.load(Ordering::Relaxed) as f32 / 1000.0
    }

    /// The bag's listing, once read.
    pub fn info(&self) -> Option<&BagInfo> {
        match &self.state {
            State::Ready(_, info) | State::Reading(_, info, _, _) => Some(info),
            State::Listing(_) => None,
        }
    }
}

impl HandeyeApp {
    /// Opens a bag to the picker: its listing is read on a thread.
    pub fn open_bag(&mut self, path: &Path) {
        self.open_bag_with(path, None);
    }

    /// Opens a bag to the picker; with a session's `preset` streams, they are chosen and read
    /// as soon as the listing is in, and the session's declarations stand.
    pub fn open_bag_with(&mut self, path: &Path, preset: Option<BagSources>) {
        let bag = match Bag::open(path) {
            Ok(bag) => bag,
            Err(e) => {
                self.fail(super::About::Input(InputRole::Hand), e.to_string());
                return;
            }
        };
        let (tx, rx) = channel();
        let waker = self.waker();
        let progress = Arc::new(AtomicU64::new(0));
        let done = progress.clone();
        std::thread::spawn(move || {
            let info = bag
                .info(&mut |read, total| done.store(read * 1000 / total.max(1), Ordering::Relaxed))
                .map_err(|e| e.to_string());
            let _ = tx.send(info.map(|info| (bag, info)));
            waker.wake();
        });
        self.bag_picker = Some(BagPicker {
            path: path.to_path_buf(),
            state: State::Listing(rx),
            hand: Choice::default(),
            eye: Choice::default(),
            problem: None,
            preset,
            progress,
        });
    }

    /// Reads the picker's choice on a thread, hashing the bag meanwhile for the records.
    pub fn read_bag_choice(&mut self) {
        let Some(picker) = self.bag_picker.take() else {
            return;
        };
        let State::Ready(bag, info) = picker.state else {
            self.bag_picker = Some(picker);
            return;
        };
        let sources = match (picker.hand.source(), picker.eye.source()) {
            (Ok(hand), Ok(eye)) => BagSources { hand, eye },
            (Err(why), _) | (_, Err(why)) => {
                self.bag_picker = Some(BagPicker {
                    state: State::Ready(bag, info),
                    problem: Some(why.to_string()),
                    ..picker
                });
                return;
            }
        };
        let (tx, rx) = channel();
        let waker = self.waker();
        let reader = bag.clone();
        let streams = sources.clone();
        picker.progress.store(0, Ordering::Relaxed);
        let done = picker.progress.clone();
        std::thread::spawn(move || {
            let answer = reader
                .read_hashed(&streams.hand, &streams.eye, &mut |read, total| {
                    done.store(read * 1000 / total.max(1), Ordering::Relaxed)
                })
                .map_err(|e| e.to_string());
            let _ = tx.send(answer);
            waker.wake();
        });
        self.bag_picker = Some(BagPicker {
            state: State::Reading(bag, info, sources, rx),
            problem: None,
            ..picker
        });
    }

    /// Takes in what the picker's threads answered.
    pub fn receive_bag(&mut self) {
        let Some(mut picker) = self.bag_picker.take() else {
            return;
        };
        picker.state = match picker.state {
            State::Listing(rx) => match rx.try_recv() {
                Ok(Ok((bag, info))) => {
                    let (hand, eye) = match &picker.preset {
                        Some(preset) => (Some(preset.hand.clone()), Some(preset.eye.clone())),
                        None => info.suggest(),
                    };
                    picker.hand = Choice::of(hand.as_ref());
                    picker.eye = Choice::of(eye.as_ref());
                    let read_now = picker.preset.is_some();
                    picker.state = State::Ready(bag, info);
                    self.bag_picker = Some(picker);
                    if read_now {
                        self.read_bag_choice();
                    }
                    return;
                }
                Ok(Err(e)) => {
                    self.fail(super::About::Input(InputRole::Hand), e);
                    return;
                }
                Err(TryRecvError::Empty) => State::Listing(rx),
                Err(TryRecvError::Disconnected) => return,
            },
            State::Reading(bag, info, sources, rx) => match rx.try_recv() {
                Ok(Ok((read, sha256))) => {
                    let from_session = picker.preset.is_some();
                    self.take_bag_streams(&bag, read, &sha256, sources, from_session);
                    return;
                }
                Ok(Err(e)) => {
                    picker.problem = Some(e);
                    State::Ready(bag, info)
                }
                Err(TryRecvError::Empty) => State::Reading(bag, info, sources, rx),
                Err(TryRecvError::Disconnected) => State::Ready(bag, info),
            },
            ready => ready,
        };
        self.bag_picker = Some(picker);
    }

    /// The bag's streams become the hand and eye inputs of a fresh data set, in metres.
    fn take_bag_streams(
        &mut self,
        bag: &Bag,
        read: BagStreams,
        sha256: &str,
        sources: BagSources,
        from_session: bool,
    ) {
        let name = bag
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| bag.path.display().to_string());
        let input = |role: InputRole, stream, source: &Source| Input {
            stream,
            record: InputFile {
                role,
                path: bag.path.clone(),
                sha256: sha256.to_string(),
            },
            name: format!("{name} ({})", source.describe()),
            path: Some(bag.path.clone()),
        };
        self.loaded.set_stream(
            handeye::pose::Role::Hand,
            input(InputRole::Hand, read.hand, &sources.hand),
        );
        self.loaded.set_stream(
            handeye::pose::Role::Eye,
            input(InputRole::Eye, read.eye, &sources.eye),
        );
        if (self.loaded.truth()).is_some_and(|t| super::is_sample(&t.record.path)) {
            self.loaded.set_truth(None);
        }
        // A session's declarations were made when it opened; new data are detected afresh.
        if !from_session {
            self.loaded.declare(Default::default());
        }
        self.history.clear();
        self.fresh_clocks = true;
        self.follow = None;
        self.clear_problems(super::About::Input(InputRole::Hand));
        self.clear_problems(super::About::Input(InputRole::Eye));
        // ROS gives lengths in metres (REP 103).
        self.declared_unit = Some("m");
        self.bag_frames = Some(read.frames);
        self.bag_sources = Some(sources);
        self.repair();
    }
}

/// The picker's window.
pub fn bag_ui(app: &mut HandeyeApp, ctx: &egui::Context) {
    app.receive_bag();
    let Some(picker) = app.bag_picker.as_mut() else {
        return;
    };
    let mut open = true;
    let mut read = false;
    egui::Window::new("Open ROS 2 bag")
        .id(egui::Id::unique("bag picker"))
        .collapsible(false)
        .default_width(720.0)
        .anchor(egui::Align2::CENTER_TOP, egui::vec2(0.0, 60.0))
        .open(&mut open)
        .show(ctx, |ui| {
            ui.label(RichText::new(picker.path.display().to_string()).strong());
            let Some(info) = picker.info().cloned() else {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!(
                        "reading its topics and tf… {:.0} %",
                        100.0 * picker.done()
                    ));
                });
                return;
            };
            let span = info.span_s().map_or(0.0, |(a, b)| b - a);
            ui.label(format!(
                "{}, {} messages over {span:.1} s",
                info.storage.name(),
                info.messages()
            ));
            for warning in &info.warnings {
                ui.label(RichText::new(warning).color(Color32::from_rgb(170, 110, 0)));
            }
            let mut frames: Vec<String> = info
                .pairs
                .iter()
                .flat_map(|p| [p.parent.clone(), p.child.clone()])
                .collect();
            frames.sort();
            frames.dedup();
            let topics: Vec<String> = info
                .topics
                .iter()
                .filter(|t| t.kind().is_some_and(|k| k != Kind::TfMessage))
                .map(|t| t.topic.name.clone())
                .collect();
            ui.add_space(6.0);
            egui::Grid::new("bag streams")
                .num_columns(2)
                .spacing([12.0, 6.0])
                .show(ui, |ui| {
                    for (label, choice) in [
                        ("Hand (robot base to flange)", &mut picker.hand),
                        ("Eye (camera to pattern)", &mut picker.eye),
                    ] {
                        ui.label(label);
                        choice_ui(ui, label, choice, &frames, &topics);
                        ui.end_row();
                    }
                });
            if let Some(problem) = &picker.problem {
                ui.label(RichText::new(problem).color(Color32::from_rgb(200, 60, 60)));
            }
            ui.horizontal(|ui| {
                let busy = picker.busy();
                if ui
                    .add_enabled(!busy, egui::Button::new("Read and calibrate"))
                    .clicked()
                {
                    read = true;
                }
                if busy {
                    ui.spinner();
                    ui.label(format!(
                        "reading the streams… {:.0} %",
                        100.0 * picker.done()
                    ));
                }
            });
            ui.separator();
            egui::ScrollArea::both()
                .auto_shrink([false, true])
                .max_height(260.0)
                .show(ui, |ui| listing_ui(ui, &info));
        });
    if read {
        app.read_bag_choice();
    }
    if !open {
        app.bag_picker = None;
    }
}

/// One stream's row: tf with two frames, or a topic.
fn choice_ui(
    ui: &mut egui::Ui,
    id: &str,
    choice: &mut Choice,
    frames: &[String],
    topics: &[String],
) {
    ui.horizontal(|ui| {
        ui.selectable_value(&mut choice.tf, true, "tf");
        ui.add_enabled_ui(!topics.is_empty(), |ui| {
            ui.selectable_value(&mut choice.tf, false, "topic");
        });
        if choice.tf {
            for (which, value) in [("parent", &mut choice.parent), ("child", &mut choice.child)] {
                egui::ComboBox::from_id_salt((id, which))
                    .selected_text(if value.is_empty() {
                        which
                    } else {
                        value.as_str()
                    })
                    .show_ui(ui, |ui| {
                        for frame in frames {
                            ui.selectable_value(value, frame.clone(), frame);
                        }
                    });
                if which == "parent" {
                    ui.label("→");
                }
            }
        } else {
            egui::ComboBox::from_id_salt((id, "topic"))
                .selected_text(if choice.topic.is_empty() {
                    "topic"
                } else {
                    choice.topic.as_str()
                })
                .show_ui(ui, |ui| {
                    for topic in topics {
                        ui.selectable_value(&mut choice.topic, topic.clone(), topic);
                    }
                });
        }
    });
}

/// The tf frame pairs and the topics, with counts and rates.
fn listing_ui(ui: &mut egui::Ui, info: &BagInfo) {
    ui.label(RichText::new("tf frame pairs").strong());
    egui::Grid::new("bag pairs").striped(true).show(ui, |ui| {
        for p in &info.pairs {
            ui.label(format!("{} → {}", p.parent, p.child));
            ui.label(p.count.to_string());
            ui.label(if p.is_static {
                "static".to_string()
            } else {
                p.rate_hz.map_or("-".into(), |r| format!("{r:.1} Hz"))
            });
            ui.end_row();
        }
    });
    ui.add_space(6.0);
    ui.label(RichText::new("topics").strong());
    egui::Grid::new("bag topics").striped(true).show(ui, |ui| {
        for t in &info.topics {
            ui.label(&t.topic.name);
            ui.label(&t.topic.type_name);
            ui.label(t.messages.to_string());
            ui.label(t.rate_hz().map_or("-".into(), |r| format!("{r:.1} Hz")));
            ui.end_row();
        }
    });
}
