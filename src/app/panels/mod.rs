//! The window's panels: data and parameters on the left, the sphere in the centre, Table 1 and
//! the result at the bottom, and the sweep tab.

use egui::{Color32, RichText, Ui};
use handeye::pipeline::Calibration;
use handeye::select::Method;

use super::{HandeyeApp, Tab};

mod menu;
mod parameters;
mod results;
pub(super) mod view;

use menu::*;
use parameters::*;
use results::*;
use view::*;

use super::palette::*;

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
    super::bag::bag_ui(app, &ctx);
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
                app.busy(ui);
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

fn status_ui(app: &HandeyeApp, ui: &mut Ui) {
    if app.preparing.is_some() {
        app.busy(ui);
        ui.label("reading the conventions, units and time offset, pairing…");
    } else if app.loaded().data().is_none() {
        ui.weak("no data set");
    } else if !app.results.done() {
        app.busy(ui);
        let elapsed = app
            .results
            .started()
            .map_or(0.0, |s| s.elapsed().as_secs_f64());
        let pending: Vec<&str> = Method::ALL
            .iter()
            .filter(|m| !app.results.rows().contains_key(m))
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

/// A Table 1 column: its heading and how to read it off a calibration.
type Column = (&'static str, fn(&Calibration) -> f64);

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
