//! The path field: a path typed or pasted instead of chosen in a file dialog. It comes up by
//! itself when no dialog can open (no desktop portal, as under Xvfb or over SSH), and from
//! File ▸ Open by path… / Export to path… at any time.

use std::path::{Path, PathBuf};
use std::time::Duration;

use egui::{Color32, RichText};

use super::HandeyeApp;
use handeye::input::InputRole;

/// A dialog that answers "nothing chosen" this fast never opened: nobody cancels that quickly.
pub const NO_DIALOG_WITHIN: Duration = Duration::from_millis(700);

/// What a path is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    Open(InputRole),
    /// A ROS 2 bag: its folder, or its .mcap or .db3 file.
    OpenBag,
    Export,
    /// X in a robot's format (`calibrate --export`).
    ExportFor(handeye::export::Format),
    OpenSession,
    SaveSession,
}

impl Purpose {
    /// The dialog's or the field's title.
    pub fn title(self) -> &'static str {
        match self {
            Purpose::Open(InputRole::Hand) => "Open hand poses",
            Purpose::Open(InputRole::Eye) => "Open eye poses",
            Purpose::Open(InputRole::Truth) => "Open ground truth",
            Purpose::OpenBag => "Open ROS 2 bag",
            Purpose::Export => "Export result",
            Purpose::ExportFor(_) => "Export X for a robot",
            Purpose::OpenSession => "Open session",
            Purpose::SaveSession => "Save session",
        }
    }

    /// Whether the path names a file to write (it need not exist).
    pub(crate) fn writes(self) -> bool {
        matches!(
            self,
            Purpose::Export | Purpose::ExportFor(_) | Purpose::SaveSession
        )
    }
}

/// Whether a native file dialog can open at all. On Linux rfd talks to the desktop portal over
/// the session bus (or runs zenity); without either there is no dialog to wait for.
pub fn dialogs_possible() -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    let bus = std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some_and(|a| !a.is_empty())
        || std::env::var_os("XDG_RUNTIME_DIR")
            .is_some_and(|dir| Path::new(&dir).join("bus").exists());
    let zenity = std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join("zenity").is_file()));
    bus || zenity
}

/// The path field on screen.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPrompt {
    pub purpose: Purpose,
    pub text: String,
    /// Why the field came up instead of a dialog.
    pub reason: Option<String>,
    focused: bool,
}

impl PathPrompt {
    /// A field for `purpose`, started in the folder of the files on screen.
    pub fn new(purpose: Purpose, app: &HandeyeApp) -> PathPrompt {
        let folder = (app.loaded().hand().path)
            .as_ref()
            .or(app.loaded().eye().path.as_ref())
            .and_then(|p| p.parent())
            .filter(|p| !p.as_os_str().is_empty())
            .map(|p| p.to_path_buf())
            .or_else(|| std::env::current_dir().ok());
        let name = match purpose {
            Purpose::Export => "handeye-result.json",
            Purpose::ExportFor(format) => format.file_name(),
            Purpose::SaveSession => "handeye.session.json",
            _ => "",
        };
        let text = folder.map_or_else(
            || name.to_string(),
            |f| {
                let mut t = f.join(name).display().to_string();
                if name.is_empty() && !t.ends_with(std::path::MAIN_SEPARATOR) {
                    t.push(std::path::MAIN_SEPARATOR);
                }
                t
            },
        );
        PathPrompt {
            purpose,
            text,
            reason: None,
            focused: false,
        }
    }

    /// The same field, saying why it is there.
    pub fn because(mut self, reason: &str) -> PathPrompt {
        self.reason = Some(reason.to_string());
        self
    }
}

/// A typed or pasted path as a path: surrounding blanks and quotes, a `file://` prefix and a
/// leading `~` are what people paste.
pub fn typed_path(text: &str) -> Option<PathBuf> {
    let text = text.trim();
    let text = text
        .strip_prefix('"')
        .and_then(|t| t.strip_suffix('"'))
        .or_else(|| text.strip_prefix('\'').and_then(|t| t.strip_suffix('\'')))
        .unwrap_or(text);
    let text = text.strip_prefix("file://").unwrap_or(text);
    if text.is_empty() {
        return None;
    }
    if let Some(rest) = text.strip_prefix("~/")
        && let Some(home) = std::env::var_os("HOME")
    {
        return Some(PathBuf::from(home).join(rest));
    }
    Some(PathBuf::from(text))
}

/// What is wrong with a path before it is used, in words (`None`: it can be used).
fn problem(purpose: Purpose, path: &Path) -> Option<&'static str> {
    if purpose.writes() {
        if path.is_dir() {
            return Some("this is a folder: add a file name");
        }
        let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
        return parent
            .is_some_and(|p| !p.is_dir())
            .then_some("the folder does not exist");
    }
    if purpose == Purpose::OpenBag {
        return (handeye::bag::storage_of(path).is_none()).then_some(
            "no ROS 2 bag here: give the folder ros2 bag record made, or its .mcap or .db3 file",
        );
    }
    if path.is_dir() && handeye::bag::storage_of(path).is_some() {
        None
    } else if path.is_dir() {
        Some("this is a folder: add the file name")
    } else if !path.exists() {
        Some("no such file")
    } else {
        None
    }
}

/// Draws the path field; Enter (or the button) carries the path out, Escape closes it.
pub fn prompt_ui(app: &mut HandeyeApp, ctx: &egui::Context) {
    let Some(mut prompt) = app.prompt.clone() else {
        return;
    };
    let mut open = true;
    let mut confirmed = false;
    egui::Window::new(prompt.purpose.title())
        .id(egui::Id::unique("path prompt"))
        .collapsible(false)
        .resizable(false)
        .default_width(560.0)
        .anchor(egui::Align2::CENTER_TOP, egui::vec2(0.0, 80.0))
        .open(&mut open)
        .show(ctx, |ui| {
            if let Some(reason) = &prompt.reason {
                ui.label(RichText::new(reason).color(Color32::from_rgb(170, 110, 0)));
            }
            if let Purpose::Open(role) = &mut prompt.purpose {
                ui.horizontal(|ui| {
                    ui.label("as");
                    ui.selectable_value(role, InputRole::Hand, "hand poses");
                    ui.selectable_value(role, InputRole::Eye, "eye poses");
                    ui.selectable_value(role, InputRole::Truth, "ground truth");
                });
            }
            let field = ui.add(
                egui::TextEdit::singleline(&mut prompt.text)
                    .id(egui::Id::unique("path field"))
                    .hint_text("/path/to/file")
                    .desired_width(f32::INFINITY),
            );
            if !prompt.focused {
                field.request_focus();
                prompt.focused = true;
            }
            let entered = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            let path = typed_path(&prompt.text);
            let trouble = path.as_deref().map(|p| problem(prompt.purpose, p));
            ui.horizontal(|ui| {
                let action = if prompt.purpose.writes() {
                    "Write"
                } else {
                    "Open"
                };
                let ready = matches!(trouble, Some(None));
                if ui.add_enabled(ready, egui::Button::new(action)).clicked() || entered && ready {
                    confirmed = true;
                }
                match trouble {
                    Some(Some(why)) => {
                        ui.label(RichText::new(why).color(Color32::from_rgb(170, 40, 40)));
                    }
                    None => {
                        ui.weak("type or paste a path");
                    }
                    Some(None) => {
                        ui.weak("Enter to confirm · Escape to close");
                    }
                }
            });
        });
    if ctx.input(|i| i.key_pressed(egui::Key::Escape)) {
        open = false;
    }
    if confirmed && let Some(path) = typed_path(&prompt.text) {
        app.prompt = None;
        let purpose = prompt.purpose;
        app.carry_out(purpose, &path);
        // The other stream of the recording is asked for next, in the same folder; also when
        // the other file on screen is from another folder (another recording, most likely).
        if let (Purpose::Open(InputRole::Hand | InputRole::Eye), Some(role)) =
            (purpose, app.awaiting)
        {
            let what = match role {
                InputRole::Eye => "now the eye poses of the same recording",
                _ => "now the hand poses of the same recording",
            };
            app.prompt = Some(PathPrompt::new(Purpose::Open(role), app).because(what));
        } else if let Purpose::Open(opened @ (InputRole::Hand | InputRole::Eye)) = purpose {
            let (other, other_input) = match opened {
                InputRole::Hand => (InputRole::Eye, app.loaded().eye()),
                _ => (InputRole::Hand, app.loaded().hand()),
            };
            let elsewhere = other_input
                .path
                .as_ref()
                .is_some_and(|p| p != &path && p.parent() != path.parent());
            if elsewhere && let Some(kept) = other_input.path.clone() {
                let words = format!(
                    "the {} poses on screen are {}, from another folder: type those of the \
                     same recording, or Escape to keep them",
                    if other == InputRole::Eye {
                        "eye"
                    } else {
                        "hand"
                    },
                    kept.display()
                );
                let mut next = PathPrompt::new(Purpose::Open(other), app).because(&words);
                if let Some(folder) = path.parent() {
                    next.text = format!("{}{}", folder.display(), std::path::MAIN_SEPARATOR);
                }
                app.prompt = Some(next);
            }
        }
    } else if open {
        app.prompt = Some(prompt);
    } else {
        app.prompt = None;
    }
}
