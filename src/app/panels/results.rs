//! The result side: the verdict's checks, the coverage report, Table 1, following growing
//! files, and X with its uncertainty and Export.

use egui::{Color32, RichText, Ui};
use handeye::pipeline::Calibration;
use handeye::select::Method;

use super::*;
use crate::app::HandeyeApp;

/// The consistency filter, RANSAC, refinement and the bootstrap of the current result.
pub(crate) fn checks_ui(app: &HandeyeApp, ui: &mut Ui) {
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
            "{}: 1σ and 95% interval",
            handeye::report::uncertainty_heading(u)
        ));
        let (translation, rotation) = handeye::report::uncertainty_rows(u, &c.x, app.unit());
        egui::Grid::new("uncertainty")
            .num_columns(3)
            .striped(true)
            .show(ui, |ui| {
                let labels = translation
                    .iter()
                    .map(|r| (format!("t{} ({})", r.axis, app.unit()), r))
                    .chain(rotation.iter().map(|r| (format!("rot. {}", r.axis), r)));
                for (label, row) in labels {
                    ui.label(label);
                    ui.label(RichText::new(&row.estimate).monospace());
                    ui.label(RichText::new(&row.interval).monospace());
                    ui.end_row();
                }
            });
        ui.weak("rotation: small rotations about X's own axes, from the estimate");
        let warnings = [
            handeye::report::few_resamples(u),
            handeye::report::far_resamples(u),
        ];
        for line in warnings.into_iter().flatten() {
            ui.colored_label(Color32::from_rgb(160, 100, 0), format!("⚠ {line}"));
        }
    } else if let Some((done, total)) = app.results.bootstrap_progress() {
        ui.add(
            egui::ProgressBar::new(done as f32 / total.max(1) as f32)
                .text(format!("bootstrap {done}/{total}")),
        );
    } else if let Some(e) = &app.results.bootstrap_error() {
        ui.colored_label(Color32::from_rgb(170, 40, 40), e);
    } else {
        ui.weak("tick Uncertainty → bootstrap for intervals of X");
    }
}

/// The coverage report beside the sphere: is the recording good enough, and if not, why.
pub(crate) fn coverage_ui(app: &HandeyeApp, ui: &mut Ui) {
    ui.heading("Coverage");
    let Some(c) = app.shown() else {
        if app.loaded().data().is_some() {
            app.busy(ui);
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
pub(crate) fn table_ui(app: &mut HandeyeApp, ui: &mut Ui, width: f32) {
    ui.heading("Table 1: errors of eye motions predicted by X");
    let rows: Vec<(Method, Option<&Calibration>, Option<&String>)> = Method::ALL
        .iter()
        .map(|m| match app.results.rows().get(m) {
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
    let extras = handeye::report::table_extras(rows.iter().filter_map(|r| r.1), app.shown());
    if app.loaded().data().is_none() && app.preparing.is_some() {
        ui.horizontal(|ui| {
            app.busy(ui);
            ui.weak("pairing the streams…");
        });
        return;
    }
    if app.loaded().data().is_none() {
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
                let stale = !app.results.fresh().contains(method);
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
                        app.busy(ui);
                    }
                }
                ui.end_row();
            }
            if let Some((name, c)) = &extras.final_fit {
                ui.label(RichText::new(name).strong()).on_hover_text(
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
            let mut truth_rows = extras.truth.clone();
            if !truth_rows.is_empty() {
                let best_gt = [
                    truth_rows
                        .iter()
                        .map(|r| r.2.translation_percent)
                        .fold(f64::INFINITY, f64::min),
                    truth_rows
                        .iter()
                        .map(|r| r.2.rotation.quaternion)
                        .fold(f64::INFINITY, f64::min),
                ];
                truth_rows.extend(extras.final_truth.clone());
                for (name, c, t) in truth_rows {
                    let good = good(c);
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
pub(crate) fn follow_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    let Some(follow) = &app.follow else { return };
    let frames = app.pairing().map_or(0, |p| p.paired);
    let added = match (follow.growth.first(), follow.growth.last()) {
        (Some((_, first)), Some((_, last))) => last.saturating_sub(*first),
        _ => 0,
    };
    let advice = app
        .shown()
        .map(|c| crate::app::follow::advice(c, app.unit(), &follow.target));
    let mut target = follow.target;
    let mut stop = false;
    egui::Frame::new()
        .fill(Color32::from_rgb(232, 242, 255))
        .inner_margin(6.0)
        .corner_radius(4.0)
        .show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                app.busy(ui);
                ui.label(
                    RichText::new(format!(
                        "following {} and {}: {frames} frames, +{added} in the last 10 s",
                        app.loaded().hand().name,
                        app.loaded().eye().name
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
pub(crate) fn result_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    use crate::app::help::Command;
    let name = app.settings.config.conventions.setup.result_name();
    ui.heading(format!("Result: {name}"));
    let exportable = app.current().is_some();
    let Some(c) = app.shown() else {
        if app.loaded().data().is_none() {
            ui.weak("no result for these files");
        } else {
            ui.horizontal(|ui| {
                app.busy(ui);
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
            app.busy(ui);
        }
    });
    if let Some(command) = command {
        let ctx = ui.ctx().clone();
        app.command(&ctx, command);
    }
}
