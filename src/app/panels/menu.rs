//! The menu bar: File, Edit, View and Help, and the commands they start.

use egui::Ui;

use crate::app::HandeyeApp;

pub(crate) fn menu_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    use crate::app::help::{Command, Page};
    use crate::app::prompt::Purpose;
    let ctx = ui.ctx().clone();
    let item = |ui: &mut Ui, command: Command, enabled: bool| {
        ui.add_enabled(
            enabled,
            egui::Button::new(command.name()).shortcut_text(command.keys(&ctx)),
        )
        .clicked()
    };
    let mut chosen = None;
    egui::Panel::top("menu").show(ui, |ui| {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                for command in [
                    Command::OpenHand,
                    Command::OpenEye,
                    Command::OpenTruth,
                    Command::OpenBag,
                ] {
                    if item(ui, command, true) {
                        chosen = Some(command);
                    }
                }
                if item(ui, Command::OpenByPath, true) {
                    chosen = Some(Command::OpenByPath);
                }
                let mut following = app.follow.is_some();
                let can_follow =
                    app.loaded().hand().path.is_some() && app.loaded().eye().path.is_some();
                if ui
                    .add_enabled(
                        can_follow || following,
                        egui::Checkbox::new(&mut following, "Follow files"),
                    )
                    .on_hover_text(
                        "Read both files again as they grow (twice a second) while the recording \
                         is being made, recompute, and say when it is enough",
                    )
                    .on_disabled_hover_text("Open a hand and an eye file first")
                    .changed()
                {
                    if following {
                        app.start_follow();
                    } else {
                        app.stop_follow();
                    }
                }
                ui.menu_button("Recent", |ui| {
                    if app.settings.recent.is_empty() {
                        ui.weak("no data set opened yet");
                    }
                    for set in app.settings.recent.clone() {
                        if ui
                            .button(set.label())
                            .on_hover_text("Reopen with the settings it was last used with")
                            .clicked()
                        {
                            app.open_recent(&set);
                            ui.close();
                        }
                    }
                });
                ui.separator();
                let exportable = app.current().is_some();
                for command in [Command::Export, Command::ExportToPath] {
                    if item(ui, command, exportable) {
                        chosen = Some(command);
                    }
                }
                ui.add_enabled_ui(exportable, |ui| {
                    // A click into a frame name must not close the menu.
                    let config = egui::containers::menu::MenuConfig::new()
                        .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside);
                    let button = egui::containers::menu::SubMenuButton::new("Export X for a robot");
                    button.config(config).ui(ui, |ui| {
                        // Room for the frame names beside their labels.
                        ui.set_min_width(300.0);
                        let conventions = app
                            .results
                            .request()
                            .as_ref()
                            .map_or(app.settings.config.conventions, |(_, c)| c.conventions);
                        let default = app.frame_defaults(&conventions);
                        let frames = &mut app.settings.robot_frames;
                        egui::Grid::new("robot frames").show(ui, |ui| {
                            for (label, typed, hint) in [
                                ("parent frame", &mut frames.parent, default.parent),
                                ("child frame", &mut frames.child, default.child),
                            ] {
                                ui.label(label);
                                // A menu offers a new widget little width on its first frame.
                                ui.add_sized(
                                    [180.0, 20.0],
                                    egui::TextEdit::singleline(typed).hint_text(hint),
                                );
                                ui.end_row();
                            }
                        });
                        ui.separator();
                        for format in handeye::export::Format::ALL {
                            if ui
                                .button(format.name())
                                .on_hover_text(format!(
                                    "{}, X mapping the child frame into the parent, as \
                                     `handeye calibrate --export {}`",
                                    format.describe(),
                                    format.name()
                                ))
                                .clicked()
                            {
                                app.dialog(Purpose::ExportFor(format));
                                ui.close();
                            }
                        }
                    });
                });
                ui.separator();
                if ui.button("Open session…").clicked() {
                    app.dialog(Purpose::OpenSession);
                }
                if ui.button("Save session…").clicked() {
                    app.dialog(Purpose::SaveSession);
                }
                ui.separator();
                if item(ui, Command::Quit, true) {
                    chosen = Some(Command::Quit);
                }
            });
            ui.menu_button("Edit", |ui| {
                let (undo, redo) = app.history.can();
                if item(ui, Command::Undo, undo) {
                    chosen = Some(Command::Undo);
                }
                if item(ui, Command::Redo, redo) {
                    chosen = Some(Command::Redo);
                }
            });
            ui.menu_button("View", |ui| {
                ui.checkbox(&mut app.settings.show_rejected, "Show axes rejected by θt");
                ui.checkbox(
                    &mut app.settings.colour_by_cluster,
                    "Colour axes by cluster",
                );
                if ui.button("Reset view").clicked() {
                    app.settings.camera = Default::default();
                }
            });
            ui.menu_button("Help", |ui| {
                if item(ui, Command::Help, true) {
                    app.help = Some(Page::Shortcuts);
                }
                if ui.button("Recording a good calibration").clicked() {
                    app.help = Some(Page::Recording);
                }
                if ui.button("About handeye").clicked() {
                    app.help = Some(Page::About);
                }
            });
        });
    });
    if let Some(command) = chosen {
        app.command(&ctx, command);
    }
}
