//! The window's panels: data and parameters on the left, the sphere in the centre, Table 1 and
//! the result at the bottom, and the sweep tab.

use std::sync::Arc;

use eframe::egui_wgpu;
use egui::{Color32, RichText, Ui};
use handeye::evaluate::TruthErrors;
use handeye::motion::{Motions, Side};
use handeye::pipeline::{Calibration, Prepared};
use handeye::pose::{Conventions, EyeConvention, HandConvention, PairingMethod, Setup};
use handeye::select::{Method, Metric};
use handeye::solve::Solver;

use super::sphere::{PointInstance, SphereCallback};
use super::{HandeyeApp, Role, Tab};

const LIGHT: [f32; 4] = [0.20, 0.45, 0.85, 0.55];
const FAINT: [f32; 4] = [0.55, 0.55, 0.60, 0.35];
const CODEBOOK: [f32; 4] = [0.05, 0.05, 0.10, 1.0];
const RING: [f32; 4] = [0.90, 0.30, 0.10, 1.0];
pub(crate) const INCONSISTENT: [f32; 4] = [0.80, 0.0, 0.65, 0.9];

/// The whole window. Every panel is resizable and scrolls, so nothing is cut off at
/// 1280×720: the result and Export sit at the top of the right panel, Table 1 below the sphere.
pub fn ui(app: &mut HandeyeApp, ui: &mut Ui) {
    menu_ui(app, ui);
    problems_ui(app, ui);
    notes_ui(app, ui);
    verdict_ui(app, ui);
    let height = ui.available_height();
    egui::Panel::left("parameters")
        .resizable(true)
        .default_size(300.0)
        .min_size(240.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| parameters_ui(app, ui));
        });
    if app.tab == Tab::Calibration {
        egui::Panel::right("result")
            .resizable(true)
            .default_size(340.0)
            .min_size(280.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    follow_ui(app, ui);
                    result_ui(app, ui);
                    ui.add_space(10.0);
                    coverage_ui(app, ui);
                    ui.add_space(10.0);
                    checks_ui(app, ui);
                });
            });
        egui::Panel::bottom("table")
            .resizable(true)
            .default_size((height * 0.36).clamp(200.0, 420.0))
            .min_size(120.0)
            .show(ui, |ui| {
                // Not shrunk to the rows in so far: the panel keeps its height while they come.
                let width = ui.available_width();
                egui::ScrollArea::both()
                    .auto_shrink(false)
                    .show(ui, |ui| table_ui(app, ui, width));
            });
    }
    let ctx = ui.ctx().clone();
    super::prompt::prompt_ui(app, &ctx);
    super::help::help_ui(app, &ctx);
    egui::CentralPanel::default().show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.selectable_value(&mut app.tab, Tab::Calibration, "Sphere and Table 1");
            ui.selectable_value(&mut app.tab, Tab::Sweep, "Codebook sweep (Fig. 3/4)");
            ui.separator();
            status_ui(app, ui);
        });
        ui.separator();
        match app.tab {
            Tab::Calibration => sphere_ui(app, ui),
            Tab::Sweep => super::sweep::sweep_ui(app, ui),
        }
    });
}

/// The verdict on the current X, from every check, as a banner across the window.
fn verdict_ui(app: &HandeyeApp, ui: &mut Ui) {
    let Some(verdict) = app.shown().and_then(|c| c.verdict.as_ref()) else {
        return;
    };
    let recomputing = app.recomputing();
    use handeye::verdict::Level;
    let colour = |level: Level| match level {
        Level::Good => Color32::from_rgb(20, 130, 50),
        Level::Doubtful => Color32::from_rgb(180, 110, 0),
        Level::Wrong => Color32::from_rgb(180, 30, 30),
    };
    egui::Panel::top("verdict").show(ui, |ui| {
        // Wrapped: a verdict's reason can be longer than the window is wide.
        ui.add(
            egui::Label::new(
                RichText::new(window_terms(&verdict.line()))
                    .strong()
                    .color(colour(verdict.level)),
            )
            .wrap(),
        );
        if recomputing {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.weak("of the previous settings: recomputing");
            });
        }
        egui::CollapsingHeader::new("every check")
            .id_salt("verdict checks")
            .show(ui, |ui| {
                for check in &verdict.checks {
                    ui.label(
                        RichText::new(format!(
                            "{} ({}): {}",
                            check.level.word(),
                            check.name,
                            window_terms(&check.message)
                        ))
                        .color(colour(check.level)),
                    );
                }
            });
    });
}

/// Errors across the top of the window, where they are seen whatever panel is scrolled.
fn problems_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    if app.problems.is_empty() {
        return;
    }
    egui::Panel::top("problems").show(ui, |ui| {
        let mut dismissed = None;
        egui::Frame::new()
            .fill(Color32::from_rgb(255, 232, 230))
            .inner_margin(6.0)
            .corner_radius(4.0)
            .show(ui, |ui| {
                for (k, problem) in app.problems.iter().enumerate() {
                    ui.label(
                        RichText::new(window_terms(&problem.text))
                            .color(Color32::from_rgb(160, 20, 20)),
                    );
                    if ui.small_button("Dismiss").clicked() {
                        dismissed = Some(k);
                    }
                }
            });
        if let Some(k) = dismissed {
            app.problems.remove(k);
        }
        ui.add_space(6.0);
    });
}

/// What an opened or restored session needs the user to know, until dismissed.
fn notes_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    if app.notes.is_empty() {
        return;
    }
    egui::Panel::top("notes").show(ui, |ui| {
        for note in &app.notes {
            ui.label(RichText::new(format!("⚠ {note}")).color(Color32::from_rgb(170, 100, 0)));
        }
        if ui.small_button("dismiss").clicked() {
            app.notes.clear();
        }
    });
}

fn menu_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    use super::help::{Command, Page};
    use super::prompt::Purpose;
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
                for command in [Command::OpenHand, Command::OpenEye, Command::OpenTruth] {
                    if item(ui, command, true) {
                        chosen = Some(command);
                    }
                }
                if item(ui, Command::OpenByPath, true) {
                    chosen = Some(Command::OpenByPath);
                }
                let mut following = app.follow.is_some();
                let can_follow = app.hand.path.is_some() && app.eye.path.is_some();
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

fn status_ui(app: &HandeyeApp, ui: &mut Ui) {
    if app.preparing.is_some() {
        ui.spinner();
        ui.label("reading the conventions, units and time offset, pairing…");
    } else if app.data.is_none() {
        ui.weak("no data set");
    } else if !app.results.done {
        ui.spinner();
        let elapsed = app
            .results
            .started
            .map_or(0.0, |s| s.elapsed().as_secs_f64());
        let pending: Vec<&str> = Method::ALL
            .iter()
            .filter(|m| !app.results.rows.contains_key(m))
            .map(|m| m.name())
            .collect();
        ui.label(format!(
            "computing {} … {:.1} s",
            pending.join(", "),
            elapsed
        ));
    } else if let Some(c) = app.shown() {
        ui.label(format!(
            "{} with {} motions in {:.1} ms",
            c.method.name(),
            c.counts.used,
            c.seconds * 1e3
        ));
    }
    if let Some(status) = &app.status {
        ui.separator();
        // Truncated: a long path must not widen the panel under the sphere.
        ui.add(
            egui::Label::new(RichText::new(status).color(Color32::from_rgb(40, 140, 60)))
                .truncate(),
        );
    }
}

fn parameters_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    use super::prompt::Purpose;
    ui.heading("Data");
    egui::Grid::new("data").num_columns(2).show(ui, |ui| {
        ui.label("Hand");
        let full = |input: &super::Input| {
            input.path.as_ref().map_or_else(
                || "the bundled sample".to_string(),
                |p| p.display().to_string(),
            )
        };
        if ui
            .link(&app.hand.name)
            .on_hover_text(format!("{}\nOpen hand poses… (Ctrl+H)", full(&app.hand)))
            .clicked()
        {
            app.dialog(Purpose::Open(Role::Hand));
        }
        ui.end_row();
        ui.label("Eye");
        if ui
            .link(&app.eye.name)
            .on_hover_text(format!("{}\nOpen eye poses… (Ctrl+E)", full(&app.eye)))
            .clicked()
        {
            app.dialog(Purpose::Open(Role::Eye));
        }
        ui.end_row();
        ui.label("Truth");
        let truth = app
            .truth
            .as_ref()
            .map_or("none (optional)".to_string(), |(_, r)| {
                r.path.display().to_string()
            });
        if ui
            .link(truth)
            .on_hover_text("Open ground truth… (Ctrl+T)")
            .clicked()
        {
            app.dialog(Purpose::Open(Role::Truth));
        }
        ui.end_row();
        if let Some(pairing) = &app.pairing {
            ui.label("Frames");
            let how = match pairing.method {
                PairingMethod::ByIndex => "paired by index".to_string(),
                PairingMethod::ByKey => "paired by the index in the pose names".to_string(),
                PairingMethod::Interpolated => {
                    format!("paired by time, {} dropped", pairing.dropped)
                }
            };
            ui.label(format!("{} ({how})", pairing.paired));
            ui.end_row();
        }
    });
    // What reading and pairing noticed (repeated timestamps, gaps, dropped poses).
    if let Some(pairing) = &app.pairing {
        for warning in &pairing.warnings {
            ui.label(
                RichText::new(format!("⚠ {}", window_terms(warning)))
                    .color(Color32::from_rgb(170, 110, 0)),
            );
        }
    }
    if let Some(role) = app.awaiting {
        let (opened, missing) = match role {
            Role::Eye => (&app.hand.name, "eye"),
            _ => (&app.eye.name, "hand"),
        };
        ui.label(
            RichText::new(format!(
                "{opened} is open: now open the {missing} poses of the same recording"
            ))
            .strong()
            .color(Color32::from_rgb(30, 90, 170)),
        );
    }
    if let Some(applied) = &app.applied {
        ui.label(RichText::new(applied).weak());
    }
    ui.horizontal_wrapped(|ui| {
        if ui.button("Open hand…").clicked() {
            app.dialog(Purpose::Open(Role::Hand));
        }
        if ui.button("Open eye…").clicked() {
            app.dialog(Purpose::Open(Role::Eye));
        }
        if ui.button("Open ground truth…").clicked() {
            app.dialog(Purpose::Open(Role::Truth));
        }
        if ui
            .button("Type a path…")
            .on_hover_text("Open a file by its path, typed or pasted (Ctrl+L)")
            .clicked()
        {
            let role = app.awaiting.unwrap_or(Role::Hand);
            app.prompt = Some(super::prompt::PathPrompt::new(Purpose::Open(role), app));
        }
    });
    // The sample is on screen: the last data set is one click away.
    if app.hand.path.is_none()
        && app.eye.path.is_none()
        && let Some(last) = app.settings.recent.first().cloned()
        && ui
            .button(format!("Reopen {}", last.label()))
            .on_hover_text("With the reading options and parameters it was last used with")
            .clicked()
    {
        app.open_recent(&last);
    }
    reading_ui(app, ui);
    time_offset_ui(app, ui);
    ui.add_space(8.0);
    conventions_ui(app, ui);
    ui.add_space(8.0);
    ui.heading("Parameters");
    let max_codebook = app.results.preselected.unwrap_or(5000).max(1);
    let focus = app.focus.take();
    let focus_on = |response: &egui::Response, field| {
        if focus == Some(field) {
            response.request_focus();
            response.scroll_to_me(Some(egui::Align::Center));
        }
    };
    let config = &mut app.settings.config;
    // θt on a row of its own, the slider across the panel: about 0.15° a pixel at the default
    // width, 0.1° steps, and the number beside it drags in hundredths or takes a typed value.
    ui.horizontal(|ui| {
        let label = ui.label("θt");
        let field = ui
            .add(
                egui::DragValue::new(&mut config.theta_t_deg)
                    .range(0.0..=89.9)
                    .speed(0.02)
                    .fixed_decimals(2)
                    .suffix("°"),
            )
            .labelled_by(label.id)
            .on_hover_text("Drag for fine steps, or double-click and type (Ctrl+1)");
        focus_on(&field, super::help::Field::ThetaT);
        ui.weak("keeps rotation angles in (θt, 180° − θt)");
    });
    // Less than the width left: a slider as wide as the panel would widen it every frame.
    ui.spacing_mut().slider_width = (ui.available_width() - 24.0).clamp(120.0, 600.0);
    ui.add(
        egui::Slider::new(&mut config.theta_t_deg, 0.0..=45.0)
            .show_value(false)
            .step_by(0.1),
    )
    .on_hover_text("Pre-selection keeps rotation angles in (θt, 180°-θt)");
    ui.spacing_mut().slider_width = 100.0;
    egui::Grid::new("parameters").num_columns(2).show(ui, |ui| {
        let label = ui.label("Codebook");
        ui.horizontal(|ui| {
            ui.add(
                egui::Slider::new(&mut config.codebook, 2..=max_codebook.max(2))
                    .logarithmic(true)
                    .show_value(false),
            )
            .on_hover_text(format!(
                "Up to the {max_codebook} motions left after pre-selection"
            ));
            let field = ui
                .add(egui::DragValue::new(&mut config.codebook).range(2..=max_codebook.max(2)))
                .labelled_by(label.id)
                .on_hover_text("Drag, or double-click and type (Ctrl+2)");
            focus_on(&field, super::help::Field::Codebook);
        });
        ui.end_row();
        let label = ui.label("Selection");
        egui::ComboBox::from_id_salt("select")
            .selected_text(config.select.name())
            .show_ui(ui, |ui| {
                for method in Method::ALL {
                    ui.selectable_value(&mut config.select, method, method.name());
                }
            })
            .response
            .labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Solver");
        egui::ComboBox::from_id_salt("solver")
            .selected_text(config.solver.name())
            .show_ui(ui, |ui| {
                for solver in Solver::ALL {
                    ui.selectable_value(&mut config.solver, solver, solver.name());
                }
            })
            .response
            .labelled_by(label.id);
        ui.end_row();
        ui.label("Axes from");
        ui.horizontal(|ui| {
            ui.selectable_value(&mut config.axes, Side::Eye, "eye");
            ui.selectable_value(&mut config.axes, Side::Hand, "hand");
        });
        ui.end_row();
        ui.label("Metric");
        ui.horizontal(|ui| {
            ui.selectable_value(&mut config.metric, Metric::Hemisphere, "hemisphere")
                .on_hover_text("The paper's: axes flipped onto z ≥ 0, Euclidean distance");
            ui.selectable_value(&mut config.metric, Metric::Axial, "axial")
                .on_hover_text("r and -r are one axis: distance 1-|r·c|");
        });
        ui.end_row();
        let label = ui.label("Seed");
        ui.add(egui::DragValue::new(&mut config.seed))
            .labelled_by(label.id);
        ui.end_row();
        ui.label("Consistency");
        ui.checkbox(
            &mut config.consistency.enabled,
            "reject disagreeing motions",
        )
        .on_hover_text(
            "Drop motions whose hand and eye rotation angles or screw pitches disagree \
             (5 robust standard deviations): they come from bad poses",
        );
        ui.end_row();
        ui.label("Robust");
        ui.checkbox(
            &mut config.robust.enabled,
            "RANSAC over the selected motions",
        )
        .on_hover_text(
            "Minimal sets of two motions, inliers within 4σ of the rotation and translation \
                 residuals, a final fit on the inliers",
        );
        ui.end_row();
        ui.label("Refine");
        ui.checkbox(&mut config.refine, "Levenberg-Marquardt")
            .on_hover_text(
                "Minimise the rotation and translation residuals of A X = X B, each weighted \
                 by its noise",
            );
        ui.end_row();
        ui.label("Uncertainty");
        ui.horizontal(|ui| {
            let mut on = config.bootstrap > 0;
            if ui
                .checkbox(&mut on, "bootstrap")
                .on_hover_text(
                    "Resample the frames, recalibrate each resample, and show 1σ and 95% \
                     intervals of X",
                )
                .changed()
            {
                config.bootstrap = if on { 200 } else { 0 };
            }
            if on {
                ui.add(
                    egui::DragValue::new(&mut config.bootstrap)
                        .range(2..=5000)
                        .suffix(" resamples"),
                );
            }
        });
        ui.end_row();
    });
}

/// The offset between the eye and hand clocks: none, estimated, or given. Changing it pairs the
/// streams again.
fn time_offset_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    use handeye::config::TimeOffset;
    let before = app.settings.config.time_offset;
    let mut offset = before;
    ui.horizontal(|ui| {
        ui.label("Time offset");
        ui.selectable_value(&mut offset, TimeOffset::None, "none");
        ui.selectable_value(&mut offset, TimeOffset::Auto, "auto")
            .on_hover_text(
                "Estimate the seconds to add to the eye timestamps: where the residual of \
                 H X E = C over every frame is smallest, within ±1 s",
            );
        let mut seconds = match offset {
            TimeOffset::Seconds(s) => s,
            _ => app
                .pairing
                .as_ref()
                .and_then(|p| p.time_offset_s)
                .unwrap_or(0.0),
        };
        if ui
            .selectable_label(matches!(offset, TimeOffset::Seconds(_)), "fixed")
            .clicked()
        {
            offset = TimeOffset::Seconds(seconds);
        }
        if let TimeOffset::Seconds(_) = offset
            && ui
                .add(egui::DragValue::new(&mut seconds).speed(0.001).suffix(" s"))
                .changed()
        {
            offset = TimeOffset::Seconds(seconds);
        }
    });
    time_offset_words(app, ui, offset);
    if offset != before {
        app.settings.config.time_offset = offset;
        app.repair();
    }
}

/// The offset in use, and where an estimate came from, each number with what it means.
fn time_offset_words(app: &HandeyeApp, ui: &mut Ui, offset: handeye::config::TimeOffset) {
    use handeye::config::TimeOffset;
    let applied = app.pairing.as_ref().and_then(|p| p.time_offset_s);
    // Wrapped lines, not a grid: grid cells do not wrap and would widen the panel.
    let line = |ui: &mut Ui, key: &str, text: String, hover: Option<&str>| {
        ui.horizontal_wrapped(|ui| {
            ui.weak(key);
            let label = ui.label(text);
            if let Some(hover) = hover {
                label.on_hover_text(hover);
            }
        });
    };
    let seconds = applied.unwrap_or(0.0);
    let how = match offset {
        TimeOffset::None => "none: the timestamps as recorded".to_string(),
        TimeOffset::Auto if app.pairing.is_none() => "not estimated yet".to_string(),
        TimeOffset::Auto => format!("{seconds:+.4} s added to every eye timestamp (the estimate)"),
        TimeOffset::Seconds(_) => {
            format!("{seconds:+.4} s added to every eye timestamp (fixed by you)")
        }
    };
    line(ui, "applied", how, None);
    if let Some(a) = &app.alignment {
        let [low, high] = a.interval_s;
        line(
            ui,
            "estimate",
            format!(
                "{:+.4} s, within 2σ from {low:+.4} to {high:+.4} s",
                a.offset_s
            ),
            Some("Where the rotation residual of H X E = C over every frame is lowest"),
        );
        line(
            ui,
            "residual",
            format!(
                "{:.3}° at the estimate, {:.3}° with no offset",
                a.residual_deg, a.residual_at_zero_deg
            ),
            None,
        );
        if let Some(peak) = a.correlation_offset_s {
            line(
                ui,
                "cross-check",
                format!(
                    "angular speeds correlate best ({:.2}) at {peak:+.4} s",
                    a.correlation
                ),
                Some(
                    "A second, coarser estimate from the speeds alone: it may differ by a frame \
                     or two; the estimate above is the one used",
                ),
            );
        }
    }
}

/// How files are read: quaternion order, Euler angles, units. Changing them reads the opened
/// files again.
fn reading_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    use handeye::pose::{AngleUnit, QuatOrder};
    let before = app.settings.reading;
    let reading = &mut app.settings.reading;
    egui::CollapsingHeader::new("Reading options").show(ui, |ui| {
        egui::Grid::new("reading").num_columns(2).show(ui, |ui| {
            ui.label("Quaternion");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut reading.options.quat_order, QuatOrder::Xyzw, "x y z w");
                ui.selectable_value(&mut reading.options.quat_order, QuatOrder::Wxyz, "w x y z");
            });
            ui.end_row();
            ui.label("roll pitch yaw");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut reading.options.angle_unit, AngleUnit::Degrees, "deg");
                ui.selectable_value(&mut reading.options.angle_unit, AngleUnit::Radians, "rad");
                let mut order = String::from_utf8_lossy(&reading.options.euler_order).into_owned();
                let label = ui.label("order");
                if ui
                    .add(egui::TextEdit::singleline(&mut order).desired_width(36.0))
                    .labelled_by(label.id)
                    .changed()
                {
                    let bytes = order.to_ascii_lowercase().into_bytes();
                    if let &[a, b, c] = bytes.as_slice()
                        && [a, b, c].iter().all(|x| b"xyz".contains(x))
                    {
                        reading.options.euler_order = [a, b, c];
                    }
                }
            });
            ui.end_row();
            let label = ui.label("Hand scale");
            ui.add(egui::DragValue::new(&mut reading.hand_scale).speed(0.01))
                .labelled_by(label.id)
                .on_hover_text("Multiplies the hand translations: 1000 for metres to millimetres");
            ui.end_row();
            let label = ui.label("Eye scale");
            ui.add(egui::DragValue::new(&mut reading.eye_scale).speed(0.01))
                .labelled_by(label.id)
                .on_hover_text("Multiplies the eye translations: 1000 for metres to millimetres");
            ui.end_row();
        });
    });
    if app.settings.reading != before {
        app.reread();
    }
}

/// The detection's warnings, each with the button that applies its fix.
fn detection_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    let Some(d) = app.detection.clone() else {
        return;
    };
    let warn = Color32::from_rgb(170, 110, 0);
    for warning in &d.warnings {
        ui.label(RichText::new(format!("⚠ {}", window_terms(warning))).color(warn));
    }
    // Readings that fit equally well: both offered, the plausible one first, each with the X
    // it would give.
    if let Some(tied) = d.tied {
        ui.label("Two readings fit the poses equally well:");
        let unit = app.unit();
        let current = app.settings.config.conventions;
        for (k, reading) in [d.chosen, tied].into_iter().enumerate() {
            let Some(candidate) = d.candidate(&reading) else {
                continue;
            };
            let head = if k == 0 { "plausible" } else { "other" };
            let text = format!(
                "{head}: {}: {}",
                handeye::detect::describe(&reading),
                handeye::detect::meaning(candidate, unit)
            );
            if ui.selectable_label(current == reading, text).clicked() && current != reading {
                app.set_conventions(reading);
            }
        }
    }
    if let Some(better) = d.fix()
        && ui
            .button(format!(
                "Use {} and {}",
                better.hand_poses.name(),
                better.eye_poses.name()
            ))
            .clicked()
    {
        app.set_conventions(better);
    }
    if let (Some(ratio), Some(_)) = (d.unit_ratio, &d.unit_flags) {
        let factor = 10f64.powf(-ratio.log10().round());
        if ui
            .button(format!("Scale the hand translations by {factor}"))
            .clicked()
        {
            app.settings.reading.hand_scale *= factor;
            app.reread();
        }
    }
}

fn conventions_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    ui.heading("Conventions");
    detection_ui(app, ui);
    let mut c: Conventions = app.settings.config.conventions;
    egui::Grid::new("conventions")
        .num_columns(2)
        .show(ui, |ui| {
            let label = ui.label("Hand poses");
            egui::ComboBox::from_id_salt("hand_poses")
                .selected_text(match c.hand_poses {
                    HandConvention::BaseFromGripper => "base_from_gripper",
                    HandConvention::GripperFromBase => "gripper_from_base",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(
                        &mut c.hand_poses,
                        HandConvention::BaseFromGripper,
                        "base_from_gripper",
                    );
                    ui.selectable_value(
                        &mut c.hand_poses,
                        HandConvention::GripperFromBase,
                        "gripper_from_base",
                    );
                })
                .response
                .labelled_by(label.id);
            ui.end_row();
            let label = ui.label("Eye poses");
            egui::ComboBox::from_id_salt("eye_poses")
                .selected_text(match c.eye_poses {
                    EyeConvention::CameraFromTarget => "camera_from_target",
                    EyeConvention::TargetFromCamera => "target_from_camera",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(
                        &mut c.eye_poses,
                        EyeConvention::CameraFromTarget,
                        "camera_from_target",
                    );
                    ui.selectable_value(
                        &mut c.eye_poses,
                        EyeConvention::TargetFromCamera,
                        "target_from_camera",
                    );
                })
                .response
                .labelled_by(label.id);
            ui.end_row();
            ui.label("Setup");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut c.setup, Setup::EyeInHand, "eye-in-hand");
                ui.selectable_value(&mut c.setup, Setup::EyeToHand, "eye-to-hand");
            });
            ui.end_row();
        });
    app.set_conventions(c);
}

/// The sphere's points: rejected axes faint, pre-selected light, selected ringed, codebook dark.
/// The sphere draws at most about this many axes (every n-th beyond): a software renderer keeps
/// them interactive, and 40,000 dots already fill the sphere.
pub const MAX_DRAWN_AXES: usize = 40_000;

/// Every how many-th axis the sphere draws.
pub fn axis_stride(motions: usize) -> usize {
    motions.div_ceil(MAX_DRAWN_AXES).max(1)
}

/// Motions the consistency filter rejected are drawn red whether or not `show_rejected` is on:
/// they point at bad poses. The rings are the motions the chosen method selected; the codebook
/// entries are drawn when that method is vq.
pub fn sphere_points(
    candidates: Option<&(Arc<Prepared>, f64)>,
    selected: Option<&Calibration>,
    show_rejected: bool,
    by_cluster: bool,
) -> Vec<PointInstance> {
    let Some((prepared, theta_t)) = candidates else {
        return Vec::new();
    };
    let consistency = selected.and_then(|c| c.consistency.as_ref());
    let vq = selected.map(|c| &c.selection);
    let motions = &prepared.motions;
    let flip = |a: &nalgebra::Vector3<f64>| {
        let a = if a.z < 0.0 { -a } else { *a };
        [a.x as f32, a.y as f32, a.z as f32]
    };
    let stride = axis_stride(motions.len());
    let mut points = Vec::with_capacity(motions.len() / stride + 2048);
    let mut candidate_index = 0usize;
    let cell_of = vq.map(|s| s.cell_of.as_slice()).unwrap_or_default();
    for k in 0..motions.len() {
        let Some(axis) = motions.axes.get(k) else {
            continue;
        };
        let drawn = k % stride == 0;
        let passes = motions.passes(k, *theta_t);
        if passes && consistency.is_some_and(|c| c.judge(motions, k).is_some()) {
            // Rejected motions are few and point at bad poses: all of them are drawn.
            points.push(PointInstance::disc(flip(axis), 4.0, INCONSISTENT));
        } else if passes {
            if drawn {
                let colour = match cell_of.get(candidate_index) {
                    Some(&cell) if by_cluster => cluster_colour(cell),
                    _ => LIGHT,
                };
                points.push(PointInstance::disc(flip(axis), 3.0, colour));
            }
            candidate_index += 1;
        } else if drawn && show_rejected && axis.norm() > 0.0 {
            points.push(PointInstance::disc(flip(axis), 2.5, FAINT));
        }
    }
    if let Some(selection) = vq {
        // The selected motions by their place among all N(N-1)/2, not by a search through
        // millions of them on the UI thread.
        let indices: Vec<usize> = match Motions::frames_of_all(motions.len()) {
            Some(n) => selection
                .frames
                .iter()
                .filter_map(|&(i, j)| {
                    let k = Motions::index_in_all(n, i as usize, j as usize)?;
                    (motions.frames.get(k) == Some(&(i, j))).then_some(k)
                })
                .collect(),
            None => Vec::new(),
        };
        let indices = if indices.len() == selection.frames.len() {
            indices
        } else {
            let chosen: std::collections::HashSet<(u32, u32)> =
                selection.frames.iter().copied().collect();
            (0..motions.len())
                .filter(|&k| motions.frames.get(k).is_some_and(|f| chosen.contains(f)))
                .collect()
        };
        // Every motion the method used is ringed, θt or not: temporal order takes
        // consecutive frames whatever their angle.
        for k in indices {
            if let Some(axis) = motions.axes.get(k) {
                points.push(PointInstance::ring(flip(axis), 8.0, RING));
            }
        }
        for cell in &selection.cells {
            let c = cell
                .codevector
                .try_normalize(0.0)
                .unwrap_or(cell.codevector);
            points.push(PointInstance::disc(flip(&c), 6.0, CODEBOOK));
        }
    }
    points
}

fn cluster_colour(cell: u32) -> [f32; 4] {
    // Golden-ratio hues keep neighbouring cell numbers apart.
    let hue = (cell as f32 * 0.618_034).fract();
    let rgb = egui::ecolor::Hsva::new(hue, 0.75, 0.85, 1.0).to_rgb();
    [rgb[0], rgb[1], rgb[2], 0.8]
}

fn sphere_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    let (rect, response) =
        ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    let scroll = if response.hovered() {
        ui.input(|i| i.smooth_scroll_delta.y)
    } else {
        0.0
    };
    app.settings.camera.orbit(response.drag_delta(), scroll);
    if response.double_clicked() {
        app.settings.camera = Default::default();
    }
    app.sphere_rect = Some(rect);
    hover_ui(app, ui, rect, &response);
    if !app.has_gpu() {
        ui.painter().text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            "The sphere needs a wgpu renderer, which this window does not have.",
            egui::FontId::proportional(16.0),
            ui.visuals().weak_text_color(),
        );
        return;
    }
    let (points, generation) = app.points();
    let ppp = ui.ctx().pixels_per_point();
    ui.painter().add(egui_wgpu::Callback::new_paint_callback(
        rect,
        SphereCallback {
            camera: app.settings.camera,
            points,
            generation,
            pixels_per_point: ppp,
            size_px: [rect.width() * ppp, rect.height() * ppp],
        },
    ));
    let stride = app
        .results
        .candidates
        .as_ref()
        .map_or(1, |(p, _)| axis_stride(p.motions.len()));
    frame_axes_ui(app, ui, rect);
    gap_ui(app, ui, rect);
    hover_highlight_ui(app, ui, rect, &response);
    legend_ui(app, ui, rect, stride);
}

/// The x, y and z axes of the frame the rotation axes are expressed in, at the sphere's rim.
fn frame_axes_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect) {
    let camera = &app.settings.camera;
    let painter = ui.painter_at(rect);
    let colours = [
        Color32::from_rgb(200, 40, 40),
        Color32::from_rgb(30, 150, 50),
        Color32::from_rgb(40, 80, 210),
    ];
    for (k, name) in ["x", "y", "z"].into_iter().enumerate() {
        let mut unit = glam::Vec3::ZERO;
        unit[k] = 1.0;
        let (Some(from), Some(to), Some(at)) = (
            camera.project(rect, unit),
            camera.project(rect, unit * 1.12),
            camera.project(rect, unit * 1.2),
        ) else {
            continue;
        };
        // Behind the sphere, an axis is drawn faint.
        let behind = unit.dot(camera.eye_dir()) < -0.2;
        let colour = if behind {
            colours[k].gamma_multiply(0.35)
        } else {
            colours[k]
        };
        painter.line_segment([from, to], egui::Stroke::new(2.5, colour));
        // Kept inside the view: z points at its top edge.
        let inner = rect.shrink(10.0);
        let at = egui::pos2(
            at.x.clamp(inner.left(), inner.right()),
            at.y.clamp(inner.top(), inner.bottom()),
        );
        let at = if at.distance(to) < 6.0 {
            to + egui::vec2(10.0, 0.0)
        } else {
            at
        };
        painter.text(
            at,
            egui::Align2::CENTER_CENTER,
            name,
            egui::FontId::proportional(16.0),
            colour,
        );
    }
}

/// The frame the axes are drawn in, in words.
fn axes_frame(app: &HandeyeApp) -> &'static str {
    match app.settings.config.axes {
        Side::Eye => "camera",
        Side::Hand => "gripper",
    }
}

/// Where on the sphere the largest gap between rotation axes is (flipped onto z ≥ 0) and what
/// to say there, when it is wide enough to point at.
pub fn gap_marker(app: &HandeyeApp) -> Option<(glam::Vec3, String)> {
    let report = &app.shown()?.coverage;
    if report.largest_gap_deg < GAP_WORTH_DRAWING_DEG {
        return None;
    }
    let [x, y, z] = report.gap_direction;
    let d = glam::Vec3::new(x as f32, y as f32, z as f32).normalize_or_zero();
    let d = if d.z < 0.0 { -d } else { d };
    let text = format!(
        "rotate about this axis next: no motion within {:.0}°",
        report.largest_gap_deg
    );
    Some((d, text))
}

/// The direction furthest from every rotation axis: the axis to rotate about next.
fn gap_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect) {
    let Some((d, text)) = gap_marker(app) else {
        return;
    };
    let camera = &app.settings.camera;
    let Some(at) = camera.project(rect, d) else {
        return;
    };
    let front = d.dot(camera.eye_dir()) > -0.02;
    let colour = Color32::from_rgb(230, 120, 0);
    let painter = ui.painter_at(rect);
    let stroke = egui::Stroke::new(if front { 3.0 } else { 1.5 }, colour);
    painter.circle_stroke(at, 14.0, stroke);
    painter.circle_stroke(at, 5.0, stroke);
    // On a pale plate: the words sit over the axes' dots.
    let galley = painter.layout_no_wrap(
        text,
        egui::FontId::proportional(13.0),
        if front {
            colour
        } else {
            colour.gamma_multiply(0.6)
        },
    );
    let mut place = egui::Rect::from_min_size(at + egui::vec2(18.0, -22.0), galley.size());
    if place.right() > rect.right() - 4.0 {
        place = place.translate(egui::vec2(-(place.width() + 36.0), 0.0));
    }
    painter.rect_filled(
        place.expand(3.0),
        3.0,
        Color32::from_rgba_unmultiplied(255, 255, 255, 225),
    );
    painter.galley(place.min, galley, colour);
}

/// A gap this wide is worth pointing at on the sphere; below it the axes cover the sphere.
const GAP_WORTH_DRAWING_DEG: f64 = 20.0;

/// The codebook entry under the pointer, ringed, and the motion chosen for it.
fn hover_highlight_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect, response: &egui::Response) {
    let Some((cell, screen)) = hovered_cell(app, rect, response) else {
        return;
    };
    let painter = ui.painter_at(rect);
    painter.circle_stroke(
        screen,
        11.0,
        egui::Stroke::new(2.5, Color32::from_rgb(250, 200, 0)),
    );
    if let Some((_, axis)) = chosen_axis(app, cell)
        && let Some(at) = app.settings.camera.project(rect, axis)
    {
        painter.line_segment(
            [screen, at],
            egui::Stroke::new(1.5, Color32::from_rgb(250, 200, 0)),
        );
        painter.circle_stroke(
            at,
            7.0,
            egui::Stroke::new(2.0, Color32::from_rgb(250, 200, 0)),
        );
    }
}

/// The codebook entry within 8 points of the pointer, with its place on screen.
fn hovered_cell<'a>(
    app: &'a HandeyeApp,
    rect: egui::Rect,
    response: &egui::Response,
) -> Option<(&'a handeye::select::VqCell, egui::Pos2)> {
    let pointer = response.hover_pos()?;
    let Some(Ok(vq)) = app.results.rows.get(&Method::Vq) else {
        return None;
    };
    if app.settings.config.select != Method::Vq {
        return None;
    }
    let camera = &app.settings.camera;
    vq.selection
        .cells
        .iter()
        .filter_map(|cell| {
            let c = cell.codevector.try_normalize(0.0)?;
            let c = if c.z < 0.0 { -c } else { c };
            let p = glam::Vec3::new(c.x as f32, c.y as f32, c.z as f32);
            let front = p.dot(camera.eye_dir()) > -0.02;
            let screen = camera.project(rect, p)?;
            let distance = screen.distance(pointer);
            (front && distance < 8.0).then_some((distance, cell, screen))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, cell, screen)| (cell, screen))
}

/// The rotation axis (flipped onto z ≥ 0) of the motion chosen for a cell.
fn chosen_axis(
    app: &HandeyeApp,
    cell: &handeye::select::VqCell,
) -> Option<((u32, u32), glam::Vec3)> {
    let ((i, j), _) = cell.motion?;
    let (prepared, _) = app.results.candidates.as_ref()?;
    let motions = &prepared.motions;
    let n = Motions::frames_of_all(motions.len())?;
    let k = Motions::index_in_all(n, i as usize, j as usize)?;
    let axis = motions.axes.get(k)?;
    let a = if axis.z < 0.0 { -axis } else { *axis };
    Some(((i, j), glam::Vec3::new(a.x as f32, a.y as f32, a.z as f32)))
}

/// The sphere's legend: what each colour is, for the chosen method and frame.
pub fn legend_entries(app: &HandeyeApp) -> Vec<([f32; 4], String)> {
    let select = app.settings.config.select;
    let mut entries = vec![
        (LIGHT, "pre-selected axis".to_string()),
        (FAINT, "rejected by θt".into()),
        (INCONSISTENT, "rejected: hand and eye disagree".into()),
    ];
    if select == Method::Vq {
        entries.push((CODEBOOK, "codebook entry".into()));
    }
    entries.push((RING, format!("selected motion ({})", select.name())));
    entries.push(([0.90, 0.45, 0.10, 1.0], "z = 0 circle".into()));
    entries.push((
        [0.85, 0.16, 0.16, 1.0],
        format!("x y z: the {} frame's axes", axes_frame(app)),
    ));
    entries
}

fn legend_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect, stride: usize) {
    let painter = ui.painter_at(rect);
    let entries = legend_entries(app);
    // On a pale plate: the legend sits over the sphere's dots when the view is small.
    let font = egui::FontId::proportional(13.0);
    let widest = entries
        .iter()
        .map(|(_, label)| {
            painter
                .layout_no_wrap(label.clone(), font.clone(), Color32::BLACK)
                .size()
                .x
        })
        .fold(0.0, f32::max);
    painter.rect_filled(
        egui::Rect::from_min_size(
            rect.left_top() + egui::vec2(6.0, 2.0),
            egui::vec2(widest + 30.0, entries.len() as f32 * 18.0 + 6.0),
        ),
        4.0,
        Color32::from_rgba_unmultiplied(250, 250, 252, 215),
    );
    let mut y = rect.top() + 12.0;
    for (colour, label) in entries {
        let c = Color32::from_rgba_unmultiplied(
            (colour[0] * 255.0) as u8,
            (colour[1] * 255.0) as u8,
            (colour[2] * 255.0) as u8,
            (colour[3].max(0.5) * 255.0) as u8,
        );
        painter.circle_filled(egui::pos2(rect.left() + 16.0, y), 4.5, c);
        painter.text(
            egui::pos2(rect.left() + 28.0, y),
            egui::Align2::LEFT_CENTER,
            label,
            egui::FontId::proportional(13.0),
            ui.visuals().text_color(),
        );
        y += 18.0;
    }
    if stride > 1 {
        painter.text(
            egui::pos2(rect.left() + 10.0, y + 4.0),
            egui::Align2::LEFT_CENTER,
            format!("1 axis in {stride} shown"),
            egui::FontId::proportional(12.0),
            ui.visuals().weak_text_color(),
        );
    }
    painter.text(
        rect.right_bottom() - egui::vec2(10.0, 10.0),
        egui::Align2::RIGHT_BOTTOM,
        "drag to orbit · wheel to zoom · double-click to reset",
        egui::FontId::proportional(12.0),
        ui.visuals().weak_text_color(),
    );
}

/// Hovering a codebook entry shows its cell size and the chosen motion.
fn hover_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect, response: &egui::Response) {
    let (Some(pointer), Some((cell, _))) =
        (response.hover_pos(), hovered_cell(app, rect, response))
    else {
        return;
    };
    let text = match cell.motion {
        Some(((i, j), angle)) => format!(
            "cell of {} axes\nchosen motion: frames {i} → {j}\nrotation angle {:.1}°",
            cell.size,
            angle.to_degrees()
        ),
        None => format!("empty cell ({} axes)", cell.size),
    };
    egui::Tooltip::always_open(
        ui.ctx().clone(),
        ui.layer_id(),
        egui::Id::unique("codebook tooltip"),
        pointer,
    )
    .show(|ui| ui.label(text));
}

/// The consistency filter, RANSAC, refinement and the bootstrap of the current result.
fn checks_ui(app: &HandeyeApp, ui: &mut Ui) {
    let Some(c) = app.shown() else { return };
    let unit = app.unit();
    ui.heading("Checks");
    match &c.consistency {
        Some(k) => ui.label(handeye::report::consistency_line(k, unit)),
        None => ui.weak("consistency filter off"),
    };
    if let Some(r) = &c.robust {
        ui.label(handeye::report::robust_line(r, unit));
    }
    if let Some(r) = &c.refinement {
        ui.label(handeye::report::refinement_line(r, unit));
    }
    if let Some(f) = &c.frame_fit {
        ui.label(handeye::report::frame_fit_line(f, unit));
    }
    ui.add_space(6.0);
    if let Some(u) = &c.uncertainty {
        ui.heading("Uncertainty");
        ui.label(format!(
            "{} bootstrap resamples{}: 1σ and 95% interval",
            u.samples,
            if u.failed > 0 {
                format!(" ({} failed)", u.failed)
            } else {
                String::new()
            }
        ));
        let t = c.x.translation.vector;
        egui::Grid::new("uncertainty")
            .num_columns(3)
            .striped(true)
            .show(ui, |ui| {
                let d = handeye::report::micrometre_decimals(app.unit());
                for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
                    let i = &u.translation[k];
                    ui.label(format!("t{axis} ({})", app.unit()));
                    ui.label(RichText::new(format!("{:.d$} ± {:.d$}", t[k], i.std)).monospace());
                    ui.label(RichText::new(format!("[{:.d$}, {:.d$}]", i.low, i.high)).monospace());
                    ui.end_row();
                }
                for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
                    let i = &u.rotation_deg[k];
                    ui.label(format!("rot. {axis}"));
                    ui.label(RichText::new(format!("± {:.4}°", i.std)).monospace());
                    ui.label(
                        RichText::new(format!("[{:+.4}°, {:+.4}°]", i.low, i.high)).monospace(),
                    );
                    ui.end_row();
                }
            });
        ui.weak("rotation: small rotations about X's own axes, from the estimate");
    } else if let Some((done, total)) = app.results.bootstrap_progress {
        ui.add(
            egui::ProgressBar::new(done as f32 / total.max(1) as f32)
                .text(format!("bootstrap {done}/{total}")),
        );
    } else if let Some(e) = &app.results.bootstrap_error {
        ui.colored_label(Color32::from_rgb(170, 40, 40), e);
    } else {
        ui.weak("tick Uncertainty → bootstrap for intervals of X");
    }
}

/// A Table 1 column: its heading and how to read it off a calibration.
type Column = (&'static str, fn(&Calibration) -> f64);

/// The coverage report beside the sphere: is the recording good enough, and if not, why.
fn coverage_ui(app: &HandeyeApp, ui: &mut Ui) {
    ui.heading("Coverage");
    let Some(c) = app.shown() else {
        if app.data.is_some() {
            ui.spinner();
        } else {
            ui.weak("no data set");
        }
        return;
    };
    let report = &c.coverage;
    // Evidence, not praise: whether X is good is the verdict's to say, from every check.
    let (colour, words) = match report.verdict {
        handeye::coverage::Verdict::Good => (
            ui.visuals().text_color(),
            "rotation axes spread over every direction",
        ),
        handeye::coverage::Verdict::Weak => (
            Color32::from_rgb(190, 120, 0),
            "weak: some direction is poorly excited",
        ),
        handeye::coverage::Verdict::Poor => (
            Color32::from_rgb(180, 30, 30),
            "poor: X is barely determined",
        ),
    };
    ui.label(RichText::new(words).strong().color(colour));
    for warning in &report.warnings {
        ui.label(RichText::new(format!("⚠ {}", window_terms(warning))).color(colour));
    }
    ui.add_space(6.0);
    let [l1, l2, l3] = report.scatter_eigenvalues;
    egui::Grid::new("coverage numbers").num_columns(2).show(ui, |ui| {
        ui.label("axis spread");
        ui.label(format!("{l1:.2} / {l2:.2} / {l3:.2}"))
            .on_hover_text("Eigenvalues of the axes' scatter matrix; 0.33 each when the axes are spread evenly");
        ui.end_row();
        ui.label("largest gap");
        ui.label(format!("{:.0}°", report.largest_gap_deg))
            .on_hover_text("The largest angle from any direction to its nearest rotation axis");
        ui.end_row();
        ui.label("median rotation");
        ui.label(format!("{:.0}°", report.median_angle_deg));
        ui.end_row();
        ui.label("σ6 / σ1");
        ui.label(format!("{:.1e}", report.conditioning))
            .on_hover_text("Of the dual-quaternion system: near zero means a third null direction");
        ui.end_row();
    });
    ui.add_space(6.0);
    ui.label(RichText::new("rotation angles of all motions").weak());
    let top = report
        .angle_histogram
        .iter()
        .copied()
        .max()
        .unwrap_or(1)
        .max(1) as f32;
    let (rect, _) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 70.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let width = rect.width() / report.angle_histogram.len() as f32;
    let theta_t = app.settings.config.theta_t_deg as f32;
    for (bin, &count) in report.angle_histogram.iter().enumerate() {
        let height = (rect.height() - 14.0) * count as f32 / top;
        let left = rect.left() + bin as f32 * width;
        let centre_deg = bin as f32 * 15.0 + 7.5;
        let kept = centre_deg > theta_t && centre_deg < 180.0 - theta_t;
        let fill = if kept {
            Color32::from_rgb(70, 120, 200)
        } else {
            Color32::from_gray(180)
        };
        painter.rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(left + 1.0, rect.bottom() - 14.0 - height),
                egui::pos2(left + width - 1.0, rect.bottom() - 14.0),
            ),
            1.0,
            fill,
        );
    }
    let anchors = [
        egui::Align2::LEFT_BOTTOM,
        egui::Align2::CENTER_BOTTOM,
        egui::Align2::RIGHT_BOTTOM,
    ];
    for (label, anchor) in [0, 90, 180].into_iter().zip(anchors) {
        painter.text(
            egui::pos2(
                rect.left() + rect.width() * label as f32 / 180.0,
                rect.bottom(),
            ),
            anchor,
            format!("{label}°"),
            egui::FontId::proportional(11.0),
            ui.visuals().weak_text_color(),
        );
    }
}

/// Table 1; `width` is the panel's, for the lines under the table to wrap at.
fn table_ui(app: &mut HandeyeApp, ui: &mut Ui, width: f32) {
    ui.heading("Table 1: errors of eye motions predicted by X");
    let rows: Vec<(Method, Option<&Calibration>, Option<&String>)> = Method::ALL
        .iter()
        .map(|m| match app.results.rows.get(m) {
            Some(Ok(c)) => (*m, Some(c.as_ref()), None),
            Some(Err(e)) => (*m, None, Some(e)),
            None => (*m, None, None),
        })
        .collect();
    let columns: [Column; 6] = [
        ("transl. %", |c| c.selected.errors.translation_percent),
        ("rot. (quat)", |c| c.selected.errors.rotation.quaternion),
        ("Cardan x °", |c| c.selected.errors.rotation.cardan_deg[0]),
        ("Cardan y °", |c| c.selected.errors.rotation.cardan_deg[1]),
        ("Cardan z °", |c| c.selected.errors.rotation.cardan_deg[2]),
        ("time ms", |c| c.seconds * 1e3),
    ];
    // The rows compare selections by the X each gives; the final fit over every frame, which
    // brings them all to nearly one X, gets a row of its own.
    let last = app.shown().filter(|c| c.frame_fit.is_some());
    if app.data.is_none() && app.preparing.is_some() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.weak("pairing the streams…");
        });
        return;
    }
    if app.data.is_none() {
        ui.weak("no result: open both files of a recording");
        return;
    }
    let best: Vec<f64> = columns
        .iter()
        .map(|(_, f)| {
            rows.iter()
                .filter_map(|r| r.1.map(f))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    // The best of a column is bold; green only when its row's X is also judged good.
    let cell = |ui: &mut Ui, value: f64, best: f64, decimals: usize, good: bool| {
        if !value.is_finite() {
            ui.label(RichText::new("—").monospace())
                .on_hover_text("not measured: the motions do not translate");
            return;
        }
        let text = RichText::new(format!("{value:.decimals$}")).monospace();
        if value <= best && good {
            ui.label(text.strong().color(Color32::from_rgb(20, 130, 50)));
        } else if value <= best {
            ui.label(text.strong());
        } else {
            ui.label(text);
        }
    };
    let good = |c: &Calibration| {
        c.verdict
            .as_ref()
            .is_some_and(|v| v.level == handeye::verdict::Level::Good)
    };
    egui::Grid::new("table1")
        .striped(true)
        .num_columns(9)
        .show(ui, |ui| {
            ui.label(RichText::new("method").strong());
            for (name, _) in &columns {
                ui.label(RichText::new(*name).strong());
            }
            ui.label(RichText::new("used").strong());
            ui.end_row();
            for (method, calibration, error) in &rows {
                let mut label = if *method == app.settings.config.select {
                    RichText::new(format!("▶ {}", method.name())).strong()
                } else {
                    RichText::new(method.name())
                };
                let stale = !app.results.fresh.contains(method);
                if stale {
                    label = label.italics().weak();
                }
                let label = ui.label(label);
                if stale && calibration.is_some() {
                    label.on_hover_text("of the previous settings: being recomputed");
                }
                match (calibration, error) {
                    (Some(c), _) => {
                        for (k, (_, f)) in columns.iter().enumerate() {
                            let decimals = if k == 0 || k == 5 { 2 } else { 4 };
                            cell(ui, f(c), best[k], decimals, good(c));
                        }
                        ui.label(RichText::new(c.counts.used.to_string()).monospace());
                    }
                    (None, Some(e)) => {
                        // One short cell keeps the columns narrow; the reason is under the
                        // table and on hover.
                        ui.label(
                            RichText::new("failed, see below")
                                .color(Color32::from_rgb(170, 40, 40)),
                        )
                        .on_hover_text(window_terms(e));
                    }
                    (None, None) => {
                        ui.spinner();
                    }
                }
                ui.end_row();
            }
            if let Some(c) = last {
                ui.label(RichText::new(format!("{} + all frames", c.method.name())).strong())
                    .on_hover_text(
                        "The final X: fitted over every frame from the selection's solution",
                    );
                let e = &c.errors;
                let values = [
                    e.translation_percent,
                    e.rotation.quaternion,
                    e.rotation.cardan_deg[0],
                    e.rotation.cardan_deg[1],
                    e.rotation.cardan_deg[2],
                ];
                for (k, value) in values.iter().enumerate() {
                    let decimals = if k == 0 { 2 } else { 4 };
                    ui.label(RichText::new(format!("{value:.decimals$}")).monospace());
                }
                ui.label("");
                let frames = c.frame_fit.as_ref().map_or(0, |f| f.frames);
                ui.label(RichText::new(format!("{frames} fr.")).monospace());
                ui.end_row();
            }
            let mut truth_rows: Vec<(String, TruthErrors, bool)> = rows
                .iter()
                .filter_map(|(m, c, _)| {
                    c.and_then(|c| {
                        c.selected
                            .truth
                            .map(|t| (format!("gt, {}", m.name()), t, good(c)))
                    })
                })
                .collect();
            let final_truth = last.and_then(|c| {
                c.truth
                    .map(|t| (format!("gt, {} + all frames", c.method.name()), t, good(c)))
            });
            if !truth_rows.is_empty() {
                let best_gt = [
                    truth_rows
                        .iter()
                        .map(|r| r.1.translation_percent)
                        .fold(f64::INFINITY, f64::min),
                    truth_rows
                        .iter()
                        .map(|r| r.1.rotation.quaternion)
                        .fold(f64::INFINITY, f64::min),
                ];
                truth_rows.extend(final_truth);
                for (name, t, good) in truth_rows {
                    ui.label(name);
                    cell(ui, t.translation_percent, best_gt[0], 2, good);
                    cell(ui, t.rotation.quaternion, best_gt[1], 5, good);
                    for angle in t.rotation.cardan_deg {
                        ui.label(RichText::new(format!("{angle:.4}")).monospace());
                    }
                    ui.label("");
                    ui.label("");
                    ui.end_row();
                }
            }
        });
    ui.set_max_width(width - 16.0);
    for (method, _, error) in &rows {
        if let Some(e) = error {
            ui.add(
                egui::Label::new(
                    RichText::new(format!("{}: {}", method.name(), window_terms(e)))
                        .color(Color32::from_rgb(170, 40, 40)),
                )
                .wrap(),
            );
        }
    }
}

/// Following a recording being written: how far it has grown, the target, and whether it is
/// enough or what to move next.
fn follow_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    let Some(follow) = &app.follow else { return };
    let frames = app.pairing.as_ref().map_or(0, |p| p.paired);
    let added = match (follow.growth.first(), follow.growth.last()) {
        (Some((_, first)), Some((_, last))) => last.saturating_sub(*first),
        _ => 0,
    };
    let advice = app
        .shown()
        .map(|c| super::follow::advice(c, app.unit(), &follow.target));
    let mut target = follow.target;
    let mut stop = false;
    egui::Frame::new()
        .fill(Color32::from_rgb(232, 242, 255))
        .inner_margin(6.0)
        .corner_radius(4.0)
        .show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                ui.spinner();
                ui.label(
                    RichText::new(format!(
                        "following {} and {}: {frames} frames, +{added} in the last 10 s",
                        app.hand.name, app.eye.name
                    ))
                    .strong(),
                );
            });
            ui.horizontal_wrapped(|ui| {
                ui.label("enough when X is within ±");
                ui.add(
                    egui::DragValue::new(&mut target.translation_mm)
                        .range(0.001..=1000.0)
                        .speed(0.01)
                        .suffix(" mm"),
                );
                ui.label("and ±");
                ui.add(
                    egui::DragValue::new(&mut target.rotation_deg)
                        .range(0.0001..=10.0)
                        .speed(0.001)
                        .suffix("°"),
                );
                ui.weak("(1σ, worst axis)");
            });
            match &advice {
                Some((true, words)) => {
                    ui.label(
                        RichText::new(words)
                            .strong()
                            .color(Color32::from_rgb(20, 130, 50)),
                    );
                }
                Some((false, words)) => {
                    ui.label(RichText::new(words).color(Color32::from_rgb(30, 90, 170)));
                }
                None => {
                    ui.weak("waiting for enough poses to calibrate…");
                }
            }
            if ui.small_button("Stop following").clicked() {
                stop = true;
            }
        });
    if let Some(f) = &mut app.follow {
        f.target = target;
    }
    if stop {
        app.stop_follow();
    }
    ui.add_space(8.0);
}

/// The result X with its unit, and Export: at the top of the right panel so that it is never
/// below the fold.
fn result_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    use super::help::Command;
    let name = app.settings.config.conventions.setup.result_name();
    ui.heading(format!("Result: {name}"));
    let exportable = app.current().is_some();
    let Some(c) = app.shown() else {
        if app.data.is_none() {
            ui.weak("no result for these files");
        } else {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.weak("computing…");
            });
        }
        return;
    };
    let unit = app.unit();
    let d = handeye::report::micrometre_decimals(unit);
    let t = c.x.translation.vector;
    let q = c.x.rotation.quaternion();
    let (axis, angle) =
        c.x.rotation
            .axis_angle()
            .map_or(([0.0, 0.0, 1.0], 0.0), |(a, angle)| {
                ([a.x, a.y, a.z], angle.to_degrees())
            });
    ui.label(format!(
        "{}, {} solver{}",
        c.method.name(),
        app.settings.config.solver.name(),
        if c.frame_fit.is_some() {
            ", fitted over every frame"
        } else {
            ""
        }
    ));
    // Each value under its name: side by side they would widen the panel past 1280×720.
    let value = |ui: &mut Ui, name: String, text: String, mono: bool| {
        ui.weak(name);
        let text = RichText::new(text);
        ui.label(if mono { text.monospace() } else { text });
        ui.add_space(2.0);
    };
    value(
        ui,
        format!("translation ({unit}), length {:.d$} {unit}", t.norm()),
        format!("{:.d$}  {:.d$}  {:.d$}", t.x, t.y, t.z),
        true,
    );
    value(
        ui,
        "rotation".into(),
        format!(
            "{angle:.3}° about ({:.3}, {:.3}, {:.3})",
            axis[0], axis[1], axis[2]
        ),
        false,
    );
    value(
        ui,
        "quaternion x y z w".into(),
        format!("{:.5}  {:.5}  {:.5}  {:.5}", q.i, q.j, q.k, q.w),
        true,
    );
    egui::CollapsingHeader::new("4×4 matrix")
        .id_salt("matrix")
        .show(ui, |ui| {
            let m = c.x.to_homogeneous();
            egui::Grid::new("matrix").show(ui, |ui| {
                for r in 0..4 {
                    for col in 0..4 {
                        ui.label(RichText::new(format!("{:>10.6}", m[(r, col)])).monospace());
                    }
                    ui.end_row();
                }
            });
        });
    ui.label(format!(
        "{} frames · {} relative motions · {} after θt · {} inconsistent · {} used",
        c.counts.frames,
        c.counts.relative,
        c.counts.preselected,
        c.counts.inconsistent,
        c.counts.used
    ));
    for warning in &c.warnings {
        ui.label(
            RichText::new(format!("⚠ {}", window_terms(warning)))
                .color(Color32::from_rgb(170, 110, 0)),
        );
    }
    let json = serde_json::to_string_pretty(&handeye::report::transform_json(&c.x));
    let mut command = None;
    ui.horizontal_wrapped(|ui| {
        let why = "Export writes the result once it is computed for the settings on screen";
        if ui
            .add_enabled(exportable, egui::Button::new("Export…"))
            .on_hover_text(format!(
                "The result JSON, as `handeye calibrate --out` ({})",
                Command::Export.keys(ui.ctx())
            ))
            .on_disabled_hover_text(why)
            .clicked()
        {
            command = Some(Command::Export);
        }
        if ui
            .add_enabled(exportable, egui::Button::new("Export to path…"))
            .on_hover_text(format!(
                "Type or paste where to write it ({})",
                Command::ExportToPath.keys(ui.ctx())
            ))
            .on_disabled_hover_text(why)
            .clicked()
        {
            command = Some(Command::ExportToPath);
        }
        if ui
            .button("Copy X")
            .on_hover_text("Copy X as JSON")
            .clicked()
            && let Ok(json) = json
        {
            ui.ctx().copy_text(json);
        }
        if !exportable {
            ui.spinner();
        }
    });
    if let Some(command) = command {
        let ctx = ui.ctx().clone();
        app.command(&ctx, command);
    }
}

/// A library message in the window's own terms: the command-line flags it names become the
/// controls that do the same here ("--eye-poses target_from_camera" → "set Eye poses to
/// target_from_camera").
pub fn window_terms(message: &str) -> String {
    let mut out = String::with_capacity(message.len() + 32);
    let mut rest = message;
    let mut after_flag = false;
    while let Some(at) = rest.find("--") {
        let (before, after) = rest.split_at(at);
        // "pass --flag" reads "set …" once the flag is a control.
        let before = ["pass ", "give it with ", "give ", "use "]
            .iter()
            .find_map(|verb| before.strip_suffix(verb))
            .unwrap_or(before);
        if after_flag && before == " " {
            out.push_str(" and ");
        } else {
            out.push_str(before);
        }
        after_flag = true;
        let after = &after[2..];
        let name_len = after
            .find(|c: char| !(c.is_ascii_lowercase() || c == '-'))
            .unwrap_or(after.len());
        let (name, after) = after.split_at(name_len);
        // The flag's value: the next word, when there is one.
        let value_of = |text: &str| -> Option<(String, usize)> {
            let text_trimmed = text.strip_prefix(' ')?;
            let end = text_trimmed
                .find(|c: char| c.is_whitespace() || c == ',' || c == ')' || c == '/')
                .unwrap_or(text_trimmed.len());
            // A sentence's full stop is not part of the value.
            let value = text_trimmed[..end].trim_end_matches(['.', ';', ':']);
            (!value.is_empty() && !value.starts_with("--") && !value.starts_with('('))
                .then(|| (value.to_string(), 1 + value.len()))
        };
        let value = value_of(after);
        let consumed = value.as_ref().map_or(0, |(_, n)| *n);
        let (words, consumed) = match (name, value) {
            ("hand-poses", Some((v, _))) => (format!("set Hand poses to {v}"), consumed),
            ("eye-poses", Some((v, _))) => (format!("set Eye poses to {v}"), consumed),
            ("setup", Some((v, _))) => (format!("set Setup to {v}"), consumed),
            ("hand-units", Some((hand, _))) => {
                // Always followed by the eye's unit: the pair is one fix here.
                let tail = &after[consumed..];
                match tail
                    .strip_prefix(" --eye-units")
                    .and_then(|t| value_of(t).map(|v| (v, t)))
                {
                    Some(((eye, n), _)) => (
                        format!("use the Scale button (hand lengths in {hand}, eye in {eye})"),
                        consumed + " --eye-units".len() + n,
                    ),
                    None => (format!("hand lengths in {hand}"), consumed),
                }
            }
            ("eye-units", Some((v, _))) => (format!("eye lengths in {v}"), consumed),
            ("hand-scale", Some((v, _))) if v.parse::<f64>().is_ok() => {
                (format!("set Reading options ▸ Hand scale to {v}"), consumed)
            }
            ("eye-scale", Some((v, _))) if v.parse::<f64>().is_ok() => {
                (format!("set Reading options ▸ Eye scale to {v}"), consumed)
            }
            ("hand-scale", _) => ("Reading options ▸ Hand scale".into(), 0),
            ("eye-scale", _) => ("Reading options ▸ Eye scale".into(), 0),
            ("time-offset", _) => (
                "choose Time offset ▸ fixed and enter the seconds".into(),
                if after.starts_with(" SECONDS") {
                    " SECONDS".len()
                } else {
                    0
                },
            ),
            ("max-gap", Some((v, _))) => (format!("the largest pairing gap, {v}"), consumed),
            ("select", Some((v, _))) => (format!("choose Selection ▸ {v}"), consumed),
            ("solver", Some((v, _))) => (format!("choose Solver ▸ {v}"), consumed),
            ("codebook", Some((v, _))) => (format!("set Codebook to {v}"), consumed),
            ("theta-t", _) => ("the θt slider".into(), 0),
            ("every", Some((v, _))) => (format!("every {v}th frame"), consumed),
            (other, _) => (format!("the option {other}"), 0),
        };
        out.push_str(&words);
        rest = &after[consumed..];
    }
    out.push_str(rest);
    out
}
