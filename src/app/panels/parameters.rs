//! The left panel's controls: θt, codebook and method, the time offset, how the files are
//! read, what detection found and the pose conventions.

use egui::{Color32, RichText, Ui};
use handeye::input::InputRole;
use handeye::motion::Side;
use handeye::pose::{Conventions, EyeConvention, HandConvention, PairingMethod, Setup};
use handeye::select::{Method, Metric};
use handeye::solve::Solver;

use super::*;
use crate::app::HandeyeApp;

pub(crate) fn parameters_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    use crate::app::prompt::Purpose;
    ui.heading("Data");
    egui::Grid::new("data").num_columns(2).show(ui, |ui| {
        ui.label("Hand");
        let full = |input: &crate::app::Input| {
            input.path.as_ref().map_or_else(
                || "the bundled sample".to_string(),
                |p| p.display().to_string(),
            )
        };
        if ui
            .link(&app.loaded().hand().name)
            .on_hover_text(format!(
                "{}\nOpen hand poses… (Ctrl+H)",
                full(app.loaded().hand())
            ))
            .clicked()
        {
            app.dialog(Purpose::Open(InputRole::Hand));
        }
        ui.end_row();
        ui.label("Eye");
        if ui
            .link(&app.loaded().eye().name)
            .on_hover_text(format!(
                "{}\nOpen eye poses… (Ctrl+E)",
                full(app.loaded().eye())
            ))
            .clicked()
        {
            app.dialog(Purpose::Open(InputRole::Eye));
        }
        ui.end_row();
        ui.label("Truth");
        let truth = (app.loaded().truth()).map_or("none (optional)".to_string(), |t| {
            t.record.path.display().to_string()
        });
        if ui
            .link(truth)
            .on_hover_text("Open ground truth… (Ctrl+T)")
            .clicked()
        {
            app.dialog(Purpose::Open(InputRole::Truth));
        }
        ui.end_row();
        if let Some(pairing) = app.pairing() {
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
    if let Some(pairing) = app.pairing() {
        for warning in &pairing.warnings {
            ui.label(
                RichText::new(format!("⚠ {}", window_terms(warning)))
                    .color(Color32::from_rgb(170, 110, 0)),
            );
        }
    }
    if let Some(role) = app.awaiting {
        let (opened, missing) = match role {
            InputRole::Eye => (&app.loaded().hand().name, "eye"),
            _ => (&app.loaded().eye().name, "hand"),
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
            app.dialog(Purpose::Open(InputRole::Hand));
        }
        if ui.button("Open eye…").clicked() {
            app.dialog(Purpose::Open(InputRole::Eye));
        }
        if ui.button("Open ground truth…").clicked() {
            app.dialog(Purpose::Open(InputRole::Truth));
        }
        if ui
            .button("Type a path…")
            .on_hover_text("Open a file by its path, typed or pasted (Ctrl+L)")
            .clicked()
        {
            let role = app.awaiting.unwrap_or(InputRole::Hand);
            app.prompt = Some(crate::app::prompt::PathPrompt::new(
                Purpose::Open(role),
                app,
            ));
        }
    });
    // The sample is on screen: the last data set is one click away.
    if app.loaded().hand().path.is_none()
        && app.loaded().eye().path.is_none()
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
    let max_codebook = app.results.preselected().unwrap_or(5000).max(1);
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
        focus_on(&field, crate::app::help::Field::ThetaT);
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
            focus_on(&field, crate::app::help::Field::Codebook);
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
pub(crate) fn time_offset_ui(app: &mut HandeyeApp, ui: &mut Ui) {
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
            _ => app.pairing().and_then(|p| p.time_offset_s).unwrap_or(0.0),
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
pub(crate) fn time_offset_words(
    app: &HandeyeApp,
    ui: &mut Ui,
    offset: handeye::config::TimeOffset,
) {
    use handeye::config::TimeOffset;
    let applied = app.pairing().and_then(|p| p.time_offset_s);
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
        TimeOffset::Auto if app.pairing().is_none() => "not estimated yet".to_string(),
        TimeOffset::Auto => format!("{seconds:+.4} s added to every eye timestamp (the estimate)"),
        TimeOffset::Seconds(_) => {
            format!("{seconds:+.4} s added to every eye timestamp (fixed by you)")
        }
    };
    line(ui, "applied", how, None);
    if let Some(a) = app.alignment() {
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
pub(crate) fn reading_ui(app: &mut HandeyeApp, ui: &mut Ui) {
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
pub(crate) fn detection_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    let Some(d) = app.detection().cloned() else {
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

pub(crate) fn conventions_ui(app: &mut HandeyeApp, ui: &mut Ui) {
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
