//! The Help menu's windows (shortcuts, how to record a good calibration, About) and the
//! commands that have shortcuts, listed once for the menus, the shortcuts and the help page.

use egui::{Key, KeyboardShortcut, Modifiers, RichText};

use super::HandeyeApp;

/// The versions About names; a test checks them against Cargo.lock.
pub const VERSIONS: [(&str, &str); 4] = [
    ("egui / eframe", "0.37.0"),
    ("wgpu", "30.0.2"),
    ("nalgebra", "0.34.2"),
    ("rfd", "0.18.0"),
];

/// What a menu entry or a shortcut does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    OpenHand,
    OpenEye,
    OpenTruth,
    OpenBag,
    OpenByPath,
    Export,
    ExportToPath,
    Undo,
    Redo,
    TypeThetaT,
    TypeCodebook,
    Help,
    Quit,
}

/// A number field a shortcut puts the keyboard in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    ThetaT,
    Codebook,
}

impl Command {
    /// Every command, the shifted shortcuts before their unshifted ones (egui matches Ctrl+S
    /// also when Shift is held).
    pub const ALL: [Command; 13] = [
        Command::ExportToPath,
        Command::Redo,
        Command::OpenHand,
        Command::OpenEye,
        Command::OpenTruth,
        Command::OpenBag,
        Command::OpenByPath,
        Command::Export,
        Command::Undo,
        Command::TypeThetaT,
        Command::TypeCodebook,
        Command::Help,
        Command::Quit,
    ];

    pub fn shortcut(self) -> KeyboardShortcut {
        let ctrl = Modifiers::COMMAND;
        let shifted = Modifiers::COMMAND | Modifiers::SHIFT;
        let (modifiers, key) = match self {
            Command::OpenHand => (ctrl, Key::H),
            Command::OpenEye => (ctrl, Key::E),
            Command::OpenTruth => (ctrl, Key::T),
            Command::OpenBag => (ctrl, Key::B),
            Command::OpenByPath => (ctrl, Key::L),
            Command::Export => (ctrl, Key::S),
            Command::ExportToPath => (shifted, Key::S),
            Command::Undo => (ctrl, Key::Z),
            Command::Redo => (shifted, Key::Z),
            Command::TypeThetaT => (ctrl, Key::Num1),
            Command::TypeCodebook => (ctrl, Key::Num2),
            Command::Help => (Modifiers::NONE, Key::F1),
            Command::Quit => (ctrl, Key::Q),
        };
        KeyboardShortcut::new(modifiers, key)
    }

    /// Shortcuts a text field has its own meaning for.
    pub fn is_edit(self) -> bool {
        matches!(self, Command::Undo | Command::Redo)
    }

    pub fn name(self) -> &'static str {
        match self {
            Command::OpenHand => "Open hand poses…",
            Command::OpenEye => "Open eye poses…",
            Command::OpenTruth => "Open ground truth…",
            Command::OpenBag => "Open ROS 2 bag…",
            Command::OpenByPath => "Open by path…",
            Command::Export => "Export result…",
            Command::ExportToPath => "Export to path…",
            Command::Undo => "Undo a parameter or convention change",
            Command::Redo => "Redo",
            Command::TypeThetaT => "Type θt (Enter applies it)",
            Command::TypeCodebook => "Type the codebook size (Enter applies it)",
            Command::Help => "Help",
            Command::Quit => "Quit",
        }
    }

    /// "Ctrl+Shift+S", as the menus show it.
    pub fn keys(self, ctx: &egui::Context) -> String {
        ctx.format_shortcut(&self.shortcut())
    }
}

/// The pages of the Help window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Page {
    Shortcuts,
    Recording,
    About,
}

/// The Help window, when one of its pages is open.
pub fn help_ui(app: &mut HandeyeApp, ctx: &egui::Context) {
    let Some(mut page) = app.help else { return };
    let mut open = true;
    egui::Window::new("Help")
        .id(egui::Id::unique("help window"))
        .collapsible(false)
        .default_width(520.0)
        .default_pos(egui::pos2(320.0, 90.0))
        .open(&mut open)
        .show(ctx, |ui| {
            ui.weak("Escape or F1 closes this window");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut page, Page::Shortcuts, "Shortcuts");
                ui.selectable_value(&mut page, Page::Recording, "Recording a good calibration");
                ui.selectable_value(&mut page, Page::About, "About");
            });
            ui.separator();
            match page {
                Page::Shortcuts => shortcuts_page(ui),
                Page::Recording => recording_page(ui),
                Page::About => about_page(ui, app.renderer.as_deref()),
            }
        });
    // Escape closes it, as it closes the path field (F1 toggles it: see `HandeyeApp::command`).
    if app.prompt.is_none() && ctx.input(|i| i.key_pressed(egui::Key::Escape)) {
        open = false;
    }
    app.help = open.then_some(page);
}

fn shortcuts_page(ui: &mut egui::Ui) {
    egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
        for command in Command::ALL {
            ui.label(RichText::new(command.keys(ui.ctx())).monospace());
            ui.label(command.name());
            ui.end_row();
        }
        for (keys, what) in [
            ("drag", "orbit the sphere"),
            ("wheel", "zoom the sphere"),
            ("double-click", "reset the view"),
            (
                "drop files",
                "open them (a name with eye or cam is the eye file)",
            ),
        ] {
            ui.label(RichText::new(keys).monospace());
            ui.label(what);
            ui.end_row();
        }
    });
}

/// What a technician needs to know before recording, in the order it matters.
pub const RECORDING_ADVICE: [&str; 7] = [
    "Rotate, do not only slide: X is found from rotations, and the pattern must stay in view. \
     Tilt the camera 30–60° about several different axes — left–right, up–down and about its \
     own optical axis — coming back through the middle between tilts.",
    "Cover every direction: the sphere shows each motion's rotation axis. Axes in a band or a \
     cluster leave X undetermined about the empty direction; the coverage panel names it.",
    "Move slowly and steadily: motion blur and an eye stream that lags the hand stream cost \
     more than they seem. Pause briefly at the ends of each tilt.",
    "Keep the pattern well inside the image and not too far away: its pose is most accurate \
     when it fills a good part of the view and is seen at an angle.",
    "Record at least 30 s (or 50–100 poses of a robot) from distinct orientations; the \
     automatic selection finds the informative pairs among them.",
    "Keep the clocks: timestamps of both streams on one clock, or let Time offset ▸ auto \
     estimate the offset, and check that its interval is small.",
    "Read the verdict: calibrate only from a recording the window calls good; otherwise it \
     says what to change.",
];

fn recording_page(ui: &mut egui::Ui) {
    for (k, advice) in RECORDING_ADVICE.iter().enumerate() {
        ui.horizontal_wrapped(|ui| {
            ui.label(RichText::new(format!("{}.", k + 1)).strong());
            ui.label(*advice);
        });
        ui.add_space(4.0);
    }
}

fn about_page(ui: &mut egui::Ui, renderer: Option<&str>) {
    ui.heading(format!("handeye {}", env!("CARGO_PKG_VERSION")));
    ui.label(
        "Hand-eye calibration (A X = X B) with automatic data selection by vector \
         quantization, after Schmidt, Vogt and Niemann (2004).",
    );
    ui.add_space(6.0);
    egui::Grid::new("versions").show(ui, |ui| {
        for (name, version) in VERSIONS {
            ui.label(name);
            ui.label(RichText::new(version).monospace());
            ui.end_row();
        }
        ui.label("sphere drawn by");
        ui.label(renderer.unwrap_or("nothing: this window has no wgpu renderer"));
        ui.end_row();
    });
}
