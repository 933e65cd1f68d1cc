//! The sweep plot (the paper's Fig. 3 and Fig. 4) drawn with plotters, to PNG or SVG.

use std::path::Path;

use anyhow::{Result, anyhow};
use handeye::pipeline::{SWEEP_SERIES, SweepPoint};
use handeye::select::Metric;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Bundled so that plots render the same on a machine without fonts.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Whether a plot path names SVG (else PNG); any other extension is refused.
pub fn is_svg(path: &Path) -> Result<bool> {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match extension.as_deref() {
        Some("svg") => Ok(true),
        Some("png") => Ok(false),
        _ => anyhow::bail!(
            "--plot {}: a plot is written as .png or .svg: give the file one of these extensions",
            path.display()
        ),
    }
}

/// Plots errors against codebook size, one line per metric; the truth panels appear when the
/// sweep had a ground truth.
pub fn plot_sweep(path: &Path, points: &[SweepPoint]) -> Result<()> {
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    let with_truth = points.iter().any(|p| p.truth.is_some());
    let size = if with_truth { (1200, 900) } else { (1200, 460) };
    let svg = is_svg(path)?;
    // Drawn into a temporary file beside the target and renamed over it, so a crash never
    // leaves half a plot.
    let target = handeye::report::output_target(path)?;
    let temporary = handeye::report::output_temporary(&target, if svg { ".svg" } else { ".png" })?;
    let drawn = temporary.path().to_path_buf();
    if svg {
        let root = SVGBackend::new(&drawn, size).into_drawing_area();
        draw(&root, points, with_truth)?;
        root.present()
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    } else {
        let root = BitMapBackend::new(&drawn, size).into_drawing_area();
        draw(&root, points, with_truth)?;
        root.present()
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    }
    temporary
        .persist(&target)
        .map_err(|e| anyhow!("{}: {}", path.display(), e.error))?;
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    points: &[SweepPoint],
    with_truth: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let panels = if with_truth {
        &SWEEP_SERIES[..]
    } else {
        &SWEEP_SERIES[..2]
    };
    let areas = root.split_evenly((panels.len() / 2, 2));
    let metrics = [Metric::Hemisphere, Metric::Axial];
    let colours = [RGBColor(31, 119, 180), RGBColor(214, 39, 40)];
    let max_size = points.iter().map(|p| p.codebook).max().unwrap_or(1) as f64;
    for (area, (title, value)) in areas.iter().zip(panels) {
        let values: Vec<f64> = points
            .iter()
            .filter_map(value)
            .filter(|v| v.is_finite())
            .collect();
        let top = values.iter().copied().fold(0.0, f64::max).max(1e-12) * 1.05;
        let mut chart = ChartBuilder::on(area)
            .caption(*title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..max_size * 1.02, 0.0..top)
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc("codebook size")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        for (metric, colour) in metrics.iter().zip(colours) {
            let line: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.metric == *metric)
                .filter_map(|p| value(p).map(|v| (p.codebook as f64, v)))
                .collect();
            if line.is_empty() {
                continue;
            }
            chart
                .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
                .map_err(|e| anyhow!("{e}"))?
                .label(metric.name())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(
                    line.iter()
                        .map(|&(x, y)| Circle::new((x, y), 3, colour.filled())),
                )
                .map_err(|e| anyhow!("{e}"))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    Ok(())
}
