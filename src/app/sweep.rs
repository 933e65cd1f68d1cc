//! The sweep tab: the paper's Fig. 3 (errors of predicted eye motions against codebook size)
//! and, with a ground truth, Fig. 4 (errors of X itself), computed by the sweep worker.

use egui::Ui;
use egui_plot::{Legend, Line, Plot, PlotPoints, VLine};
use handeye::pipeline::{SWEEP_SERIES, SweepPoint};
use handeye::select::Metric;

use super::HandeyeApp;
use super::worker::Response;

/// Progress and result of the newest sweep.
#[derive(Default)]
pub struct SweepState {
    id: u64,
    pub data_id: u64,
    pub done: usize,
    pub total: usize,
    /// Every point, once the sweep has finished.
    pub points: Option<Vec<SweepPoint>>,
    /// The points so far, drawn while the sweep runs.
    pub partial: Vec<SweepPoint>,
    pub started: Option<std::time::Instant>,
    /// Seconds from the start until the first metric's curve (the one in use) was complete,
    /// and until every point was.
    pub took: (Option<f64>, Option<f64>),
}

impl SweepState {
    pub fn start(&mut self, id: u64, data_id: u64, total: usize) {
        *self = SweepState {
            id,
            data_id,
            done: 0,
            total,
            points: None,
            partial: Vec::new(),
            started: Some(std::time::Instant::now()),
            took: (None, None),
        };
    }

    /// Seconds left, from the time the points so far took.
    pub fn seconds_left(&self) -> Option<f64> {
        let elapsed = self.started?.elapsed().as_secs_f64();
        (self.done > 0 && self.points.is_none())
            .then(|| elapsed / self.done as f64 * self.total.saturating_sub(self.done) as f64)
    }

    pub fn running(&self) -> bool {
        self.id != 0 && self.points.is_none()
    }

    pub fn receive(&mut self, response: Response) {
        if let Response::Sweep {
            id,
            total,
            points,
            finished,
        } = response
            && id == self.id
        {
            self.done = points.len();
            self.total = total;
            let elapsed = self.started.map(|t| t.elapsed().as_secs_f64());
            let first = points.first().map(|p| p.metric);
            let first_done = points.iter().filter(|p| Some(p.metric) == first).count();
            if self.took.0.is_none() && first.is_some() && 2 * first_done >= total {
                self.took.0 = elapsed;
            }
            if finished {
                self.took.1 = elapsed;
                self.points = Some(points);
                self.partial.clear();
            } else {
                self.partial = points;
            }
        }
    }
}

/// Up to this many pre-selected motions the sweep starts when its tab is opened.
pub const QUICK_SWEEP_MOTIONS: usize = 20_000;

pub fn sweep_ui(app: &mut HandeyeApp, ui: &mut Ui) {
    let stale = app
        .loaded()
        .data()
        .is_some_and(|d| d.id != app.sweep.data_id);
    ui.horizontal(|ui| {
        // A sweep over a long recording takes minutes on a small machine: it starts by itself
        // only when it is quick.
        let quick = app
            .results
            .preselected()
            .is_some_and(|n| n <= QUICK_SWEEP_MOTIONS);
        if ui.button("Compute sweep").clicked()
            || (quick && app.sweep.id == 0 && app.loaded().data().is_some())
            || quick && stale && app.sweep.points.is_some()
        {
            app.start_sweep();
        }
        if !quick && !app.sweep.running() && app.sweep.points.is_none() {
            ui.weak(format!(
                "{} motions pass θt: the sweep takes a while, press Compute sweep",
                app.results.preselected().unwrap_or(0)
            ));
        }
        if app.sweep.running() {
            app.busy(ui);
            let fraction = app.sweep.done as f32 / app.sweep.total.max(1) as f32;
            ui.add(
                egui::ProgressBar::new(fraction)
                    .desired_width(240.0)
                    .show_percentage(),
            );
            match app.sweep.seconds_left() {
                Some(left) => ui.label(format!("about {} left", duration_words(left))),
                None => ui.weak("estimating the time left…"),
            };
        }
        ui.label(format!(
            "vq at codebook sizes 50, 100, …; current size {}",
            app.settings.config.codebook
        ));
        if let (Some(points), (first, Some(all))) = (&app.sweep.points, app.sweep.took) {
            let curve = match (points.first(), first) {
                (Some(p), Some(first)) => {
                    format!(", the {} curve in {first:.1} s", p.metric.name())
                }
                _ => String::new(),
            };
            ui.weak(format!("{} points in {all:.1} s{curve}", points.len()));
        }
    });
    // Drawn as the points arrive.
    let points = match &app.sweep.points {
        Some(points) => points,
        None if !app.sweep.partial.is_empty() => &app.sweep.partial,
        None => return,
    };
    let with_truth = points.iter().any(|p| p.truth.is_some());
    let panels = if with_truth {
        &SWEEP_SERIES[..]
    } else {
        &SWEEP_SERIES[..2]
    };
    let height = (ui.available_height() / if with_truth { 2.0 } else { 1.0 } - 30.0).max(120.0);
    let width = ui.available_width() / 2.0 - 12.0;
    let current = app.settings.config.codebook as f64;
    egui::Grid::new("sweep plots")
        .num_columns(2)
        .show(ui, |ui| {
            for (k, (title, value)) in panels.iter().enumerate() {
                ui.vertical(|ui| {
                    ui.label(egui::RichText::new(*title).strong());
                    Plot::new(*title)
                        .width(width)
                        .height(height)
                        .legend(Legend::default())
                        .x_axis_label("codebook size")
                        // From zero: a tight axis makes a 1 % wobble look like a trend.
                        .include_y(0.0)
                        .show(ui, |plot| {
                            for (metric, name) in
                                [(Metric::Hemisphere, "hemisphere"), (Metric::Axial, "axial")]
                            {
                                let line: Vec<[f64; 2]> = points
                                    .iter()
                                    .filter(|p| p.metric == metric)
                                    .filter_map(|p| value(p).map(|v| [p.codebook as f64, v]))
                                    .collect();
                                plot.line(Line::new(name, PlotPoints::from(line)).width(2.0));
                            }
                            plot.vline(VLine::new("current size", current));
                        });
                });
                if k % 2 == 1 {
                    ui.end_row();
                }
            }
        });
}

/// "40 s", "3 min 10 s": a duration for a person.
pub fn duration_words(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}
