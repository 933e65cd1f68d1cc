//! The sphere panel: the rendered axes with the frame's axes, the largest gap in the
//! coverage, the hovered cell and the legend.

use eframe::egui_wgpu;
use egui::{Color32, Ui};
use handeye::motion::{Motions, Side};
use handeye::select::Method;

use super::*;
use crate::app::HandeyeApp;
use crate::app::scene::axis_stride;
use crate::app::sphere::SphereCallback;

pub(crate) fn sphere_ui(app: &mut HandeyeApp, ui: &mut Ui) {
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
    ui.painter().add(egui_wgpu::Callback::new_paint_callback(
        rect,
        SphereCallback {
            camera: app.settings.camera,
            points,
            generation,
            rect,
        },
    ));
    let stride = app
        .results
        .candidates()
        .as_ref()
        .map_or(1, |(p, _)| axis_stride(p.motions.len()));
    frame_axes_ui(app, ui, rect);
    gap_ui(app, ui, rect);
    hover_highlight_ui(app, ui, rect, &response);
    legend_ui(app, ui, rect, stride);
}

/// The x, y and z axes of the frame the rotation axes are expressed in, at the sphere's rim.
pub(crate) fn frame_axes_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect) {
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
pub(crate) fn axes_frame(app: &HandeyeApp) -> &'static str {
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
pub(crate) fn gap_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect) {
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
pub(crate) const GAP_WORTH_DRAWING_DEG: f64 = 20.0;

/// The codebook entry under the pointer, ringed, and the motion chosen for it.
pub(crate) fn hover_highlight_ui(
    app: &HandeyeApp,
    ui: &Ui,
    rect: egui::Rect,
    response: &egui::Response,
) {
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
pub(crate) fn hovered_cell<'a>(
    app: &'a HandeyeApp,
    rect: egui::Rect,
    response: &egui::Response,
) -> Option<(&'a handeye::select::VqCell, egui::Pos2)> {
    let pointer = response.hover_pos()?;
    let Some(Ok(vq)) = app.results.rows().get(&Method::Vq) else {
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
pub(crate) fn chosen_axis(
    app: &HandeyeApp,
    cell: &handeye::select::VqCell,
) -> Option<((u32, u32), glam::Vec3)> {
    let ((i, j), _) = cell.motion?;
    let (prepared, _) = app.results.candidates().as_ref()?;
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

pub(crate) fn legend_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect, stride: usize) {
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
pub(crate) fn hover_ui(app: &HandeyeApp, ui: &Ui, rect: egui::Rect, response: &egui::Response) {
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
