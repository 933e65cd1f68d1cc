//! Tests of the real app through egui_kittest: it starts with the sample, recomputes when
//! parameters change, draws K codebook entries, exports the CLI's JSON, and survives bad files.
//! The snapshot test renders through wgpu (lavapipe on CI).

use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use handeye::select::{Method, Metric};

use super::{HandeyeApp, Initial};
use handeye::input::InputRole;

fn harness() -> Harness<'static, HandeyeApp> {
    harness_with(Initial::default())
}

/// The app as `handeye gui` starts it with `initial`.
fn harness_with(initial: Initial) -> Harness<'static, HandeyeApp> {
    Harness::builder()
        .with_size([1400.0, 900.0])
        .build_eframe(move |cc| HandeyeApp::new(cc, initial))
}

/// The sample's hand and eye poses as files in `dir`.
fn sample_files(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let (hand, eye) = (dir.join("hand.tum"), dir.join("eye.tum"));
    std::fs::write(&hand, super::SAMPLE_HAND).unwrap();
    std::fs::write(&eye, super::SAMPLE_EYE).unwrap();
    (hand, eye)
}

/// Where every frame is rasterised on the CPU, a running calculation shows a still mark that
/// asks for no further frames; elsewhere the spinner, which asks for every frame.
#[test]
fn where_frames_are_costly_a_calculation_is_shown_without_asking_for_frames() {
    for costly in [true, false] {
        let mut harness = Harness::new_ui(move |ui| super::busy(ui, costly));
        harness.step();
        assert_eq!(harness.query_by_label("…").is_some(), costly);
        assert_eq!(
            harness.ctx.has_requested_repaint(),
            !costly,
            "costly: {costly}"
        );
    }
}

/// Files given on the command line are paired once: a second pairing of the same files took
/// the cores while the first one's result was thrown away.
#[test]
fn files_given_at_start_are_paired_once() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye) = sample_files(dir.path());
    let mut harness = harness_with(Initial {
        hand: Some(hand),
        eye: Some(eye),
        ..Initial::default()
    });
    settle(&mut harness);
    let app = harness.state();
    assert_eq!(app.pairings, 1);
    assert_eq!(app.pairing().map(|p| p.paired), Some(108));
    assert!(app.loaded.hand().path.is_some() && app.loaded.eye().path.is_some());
    // The sample alone is paired once too, and followed files.
    let mut sample = self::harness();
    settle(&mut sample);
    assert_eq!(sample.state().pairings, 1);
    let (hand, eye) = (dir.path().join("hand.tum"), dir.path().join("eye.tum"));
    let mut followed = harness_with(Initial {
        hand: Some(hand),
        eye: Some(eye),
        follow: true,
        ..Initial::default()
    });
    settle(&mut followed);
    assert_eq!(followed.state().pairings, 1);
    assert!(followed.state().follow.is_some());
    assert_eq!(followed.state().pairing().map(|p| p.paired), Some(108));
}

/// Where frames are costly, news from a calculation asks for a frame after a short delay (one
/// frame for all the news meanwhile); elsewhere at once.
#[test]
fn where_frames_are_costly_news_waits_briefly_for_its_frame() {
    for costly in [true, false] {
        let ctx = egui::Context::default();
        let delays = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let seen = delays.clone();
        ctx.set_request_repaint_callback(move |info| seen.lock().unwrap().push(info.delay));
        super::wake_for(&ctx, costly);
        let expected = if costly {
            super::COSTLY_WAKE
        } else {
            Duration::ZERO
        };
        assert_eq!(*delays.lock().unwrap(), vec![expected], "costly: {costly}");
    }
}

/// Where frames are costly, frames that no input asked for are spaced while a calculation runs;
/// input, an idle window or a cheap renderer are never made to wait.
#[test]
fn where_frames_are_costly_frames_without_input_are_paced_while_calculating() {
    let spacing = super::COSTLY_FRAME_SPACING;
    let early = Duration::from_millis(40);
    let wait = |costly, computing, asked, since| super::pacing(costly, computing, asked, since);
    assert_eq!(wait(true, true, false, Some(early)), Some(spacing - early));
    assert_eq!(wait(true, true, false, Some(spacing)), None);
    assert_eq!(wait(true, true, false, None), None);
    assert_eq!(wait(true, true, true, Some(early)), None);
    assert_eq!(wait(true, false, false, Some(early)), None);
    assert_eq!(wait(false, true, false, Some(early)), None);
    // The app waits on its own frames: a frame right after one while a pairing runs (one that
    // never answers, so that no news comes but the test's own).
    let mut harness = harness();
    settle(&mut harness);
    let app = harness.state_mut();
    app.frames_are_costly = true;
    app.preparing = Some(u64::MAX);
    let ctx = app.ctx.clone();
    assert!(app.computing());
    app.news.store(false, std::sync::atomic::Ordering::Release);
    app.last_frame = Some(std::time::Instant::now());
    let waited = app.pace(&ctx);
    assert!(
        waited > spacing / 2 && waited <= spacing + Duration::from_millis(20),
        "waited {waited:?}"
    );
    // News from a calculation is shown at once, and news arriving during a wait ends it.
    use std::sync::atomic::Ordering;
    app.news.store(true, Ordering::Release);
    assert!(app.pace(&ctx) < spacing / 4);
    let news = app.news.clone();
    let sender = std::thread::spawn(move || {
        std::thread::sleep(spacing / 5);
        news.store(true, Ordering::Release);
    });
    let waited = app.pace(&ctx);
    sender.join().unwrap();
    assert!(
        waited >= spacing / 5 && waited < spacing / 2,
        "waited {waited:?}"
    );
    app.preparing = None;
    app.frames_are_costly = false;
    settle(&mut harness);
}

/// Steps the UI until every Table 1 row of the newest request is in.
fn settle(harness: &mut Harness<'_, HandeyeApp>) {
    let start = Instant::now();
    loop {
        harness.step();
        let app = harness.state();
        let results = &app.results;
        // A pairing in flight means newer data (and rows) are coming.
        if app.preparing.is_none()
            && results.done()
            && Method::ALL.iter().all(|m| results.rows().contains_key(m))
        {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the worker did not finish"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    harness.run_steps(2);
}

/// Steps the UI until the streams are paired (pairing runs off the UI thread).
fn paired(harness: &mut Harness<'_, HandeyeApp>) {
    let start = Instant::now();
    harness.step();
    while harness.state().preparing.is_some() {
        harness.step();
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the pairing did not finish"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    harness.run_steps(2);
}

/// Steps the UI until the sweep tab has its points.
fn settle_sweep(harness: &mut Harness<'_, HandeyeApp>) {
    let start = Instant::now();
    while harness.state().sweep.points.is_none() {
        harness.step();
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the sweep did not finish"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn codebook_entries(app: &HandeyeApp) -> usize {
    let (points, _) = app.points();
    points
        .iter()
        .filter(|p| p.colour == super::palette::CODEBOOK)
        .count()
}

#[test]
fn starts_with_the_sample_and_fills_every_row() {
    let mut harness = harness();
    settle(&mut harness);
    let app = harness.state();
    assert_eq!(app.pairing().map(|p| p.paired), Some(108));
    for method in Method::ALL {
        let row = app.results.rows().get(&method).unwrap().as_ref().unwrap();
        assert!(
            row.errors.translation_percent.is_finite() && row.errors.rotation.quaternion > 0.0,
            "{method:?}"
        );
    }
    // The table shows the numbers, and the gt rows since the sample has a truth.
    let vq = app.results.rows()[&Method::Vq].as_ref().unwrap();
    let shown = format!("{:.2}", vq.errors.translation_percent);
    assert!(
        harness.query_all_by_label(&shown).count() >= 1,
        "{shown} is not shown"
    );
    harness.get_by_label("gt, vq");
    harness.get_by_label("gt, temporal");
    // The coverage panel gives its verdict in words.
    harness.get_by_label("Coverage");
    let verdict = match app.current().unwrap().coverage.verdict {
        handeye::coverage::Verdict::Good => "rotation axes spread over every direction",
        handeye::coverage::Verdict::Weak => "weak: some direction is poorly excited",
        handeye::coverage::Verdict::Poor => "poor: X is barely determined",
    };
    harness.get_by_label(verdict);
}

#[test]
fn moving_theta_t_changes_the_preselected_count_and_the_table() {
    let mut harness = harness();
    settle(&mut harness);
    let before = harness.state().current().unwrap().clone();
    harness.state_mut().settings.config.theta_t_deg = 40.0;
    settle(&mut harness);
    let after = harness.state().current().unwrap();
    assert!(
        after.counts.preselected < before.counts.preselected,
        "{:?} {:?}",
        after.counts,
        before.counts
    );
    assert_ne!(after.errors, before.errors);
    assert_eq!(after.counts.relative, before.counts.relative);
}

#[test]
fn codebook_size_k_puts_k_entries_on_the_sphere() {
    let mut harness = harness();
    harness.state_mut().settings.config.codebook = 37;
    settle(&mut harness);
    assert_eq!(codebook_entries(harness.state()), 37);
    harness.state_mut().settings.config.codebook = 120;
    settle(&mut harness);
    assert_eq!(codebook_entries(harness.state()), 120);
}

#[test]
fn export_writes_the_same_json_as_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye) = sample_files(dir.path());
    let mut harness = harness();
    harness.state_mut().loaded.set_truth(None);
    harness.state_mut().open(InputRole::Hand, &hand);
    harness.state_mut().open(InputRole::Eye, &eye);
    harness.state_mut().settings.config.codebook = 200;
    settle(&mut harness);
    let exported = dir.path().join("app.json");
    harness.state_mut().export(&exported);
    let cli = dir.path().join("cli.json");
    let args = [
        "handeye",
        "calibrate",
        "--hand",
        hand.to_str().unwrap(),
        "--eye",
        eye.to_str().unwrap(),
        "--codebook",
        "200",
        "--quiet",
        "--out",
        cli.to_str().unwrap(),
    ];
    crate::cli::run_args(args).unwrap();
    let read = |p: &std::path::Path| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        // Wall time differs from run to run; everything else must match.
        v.as_object_mut().unwrap().remove("seconds");
        v
    };
    assert_eq!(read(&exported), read(&cli));
}

#[test]
fn a_malformed_file_shows_its_error_and_keeps_the_data() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.tum");
    std::fs::write(
        &bad,
        "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n2 0 0 oops 0 0 0 1\n",
    )
    .unwrap();
    let mut harness = harness();
    settle(&mut harness);
    let frames_before = harness.state().loaded.data().map(|d| d.id);
    harness.state_mut().open(InputRole::Eye, &bad);
    harness.run_steps(3);
    let app = harness.state();
    let error = app.error().unwrap();
    assert!(error.contains("broken.tum:3"), "{error}");
    assert_eq!(app.loaded.data().map(|d| d.id), frames_before);
    assert_eq!(app.loaded.eye().name, "sample synth108/eye.tum");
    harness.get_by_label(&error);
}

/// Whether a wgpu adapter exists; CI sets HANDEYE_REQUIRE_GPU so that a missing one fails.
fn gpu_available() -> bool {
    let instance = eframe::egui_wgpu::wgpu::Instance::default();
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()));
    match adapter {
        Ok(_) => true,
        Err(e) if std::env::var_os("HANDEYE_REQUIRE_GPU").is_some() => {
            panic!("HANDEYE_REQUIRE_GPU is set but no wgpu adapter was found: {e}")
        }
        Err(e) => {
            eprintln!(
                "snapshot test skipped: no wgpu adapter ({e}); install mesa-vulkan-drivers libvulkan1"
            );
            false
        }
    }
}

/// The app rendered through wgpu in the light theme, for snapshots.
fn wgpu_harness() -> Harness<'static, HandeyeApp> {
    Harness::builder()
        .with_size([1400.0, 900.0])
        .with_theme(egui::Theme::Light)
        .wgpu()
        .build_eframe(|cc| HandeyeApp::new(cc, Initial::default()))
}

#[test]
fn the_window_renders_the_sphere_and_the_table() {
    if !gpu_available() {
        return;
    }
    let mut harness = wgpu_harness();
    assert!(harness.state().has_gpu());
    settle(&mut harness);
    // Timings in the status line and the time column change from run to run: allow the pixels
    // of a few dozen digits.
    let options = egui_kittest::SnapshotOptions::new().max_failed_pixels(6000);
    harness.snapshot_options("app_sample", &options);
    harness.state_mut().tab = super::Tab::Sweep;
    settle_sweep(&mut harness);
    harness.run_steps(3);
    harness.snapshot_options("sweep_tab", &options);
}

/// The real window lets its clear paint the panels' background (a fill over the whole window
/// cost a software renderer 60–90 ms a frame). A test harness clears to transparent, so the
/// frame without the fills, laid over that clear colour, must be the frame the fills drew, in
/// either theme.
#[test]
fn panels_painted_by_the_clear_look_as_their_own_fills_did() {
    if !gpu_available() {
        return;
    }
    let mut harness = wgpu_harness();
    settle(&mut harness);
    let themes = [(egui::Theme::Light, 248), (egui::Theme::Dark, 27)];
    let mut filled = Vec::new();
    for (theme, _) in themes {
        harness.ctx.set_theme(theme);
        harness.run_steps(2);
        filled.push(harness.render().unwrap());
    }
    harness.state_mut().panels_on_clear();
    // A second call changes nothing (it would otherwise take the transparent fill for the
    // panels' colour).
    harness.state_mut().panels_on_clear();
    for ((theme, grey), filled) in themes.into_iter().zip(filled) {
        harness.ctx.set_theme(theme);
        harness.run_steps(2);
        let visuals = harness.ctx.global_style().visuals.clone();
        assert_eq!(visuals.panel_fill, egui::Color32::TRANSPARENT);
        let clear = eframe::App::clear_color(harness.state(), &visuals);
        assert_eq!(
            clear,
            egui::Color32::from_gray(grey).to_normalized_gamma_f32()
        );
        let cleared = harness.render().unwrap();
        assert_eq!(filled.dimensions(), cleared.dimensions());
        let (mut see_through, mut differ) = (0usize, 0usize);
        for (f, c) in filled.pixels().zip(cleared.pixels()) {
            if c[3] < 255 {
                see_through += 1;
            }
            // Premultiplied "over": what the window shows where the clear lies under the frame.
            let behind = 1.0 - f32::from(c[3]) / 255.0;
            let shown = |k: usize| f32::from(c[k]) + clear[k] * 255.0 * behind;
            if (0..3).any(|k| (shown(k) - f32::from(f[k])).abs() > 2.0) {
                differ += 1;
            }
        }
        let pixels = (filled.width() * filled.height()) as usize;
        assert!(
            see_through > pixels / 2,
            "{theme:?}: {see_through} of {pixels} show the clear"
        );
        // 55 pixels of the translucent sphere round differently in the light theme; a scroll
        // area's fade lost with the panels' colour was 843.
        assert!(
            differ < 200,
            "{theme:?}: {differ} of {pixels} differ by more than 2 levels"
        );
    }
}

/// The sphere is drawn into a texture of its own and laid into each frame, drawn again only
/// when its points, camera or size change: after each such change its pixels are those of a
/// window that started with it, not the view before.
#[test]
fn the_sphere_is_drawn_again_when_its_camera_points_or_size_change() {
    if !gpu_available() {
        return;
    }
    type Change = fn(&mut Harness<'static, HandeyeApp>);
    let changes: [(&str, Change); 3] = [
        ("camera", |h| {
            h.state_mut().settings.camera = super::sphere::OrbitCamera {
                yaw: 0.7,
                pitch: 0.9,
                distance: 3.4,
            }
        }),
        ("points", |h| {
            let settings = &mut h.state_mut().settings;
            settings.show_rejected = !settings.show_rejected;
        }),
        ("size", |h| {
            h.set_size(egui::vec2(1280.0, 760.5));
        }),
    ];
    let sphere_pixels = |harness: &mut Harness<'static, HandeyeApp>| {
        let image = harness.render().unwrap();
        let ppp = harness.ctx.pixels_per_point();
        let rect = harness.state().sphere_rect.unwrap();
        let (x0, y0) = ((rect.min.x * ppp) as u32, (rect.min.y * ppp) as u32);
        let (w, h) = ((rect.width() * ppp) as u32, (rect.height() * ppp) as u32);
        let mut pixels = Vec::new();
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                pixels.push(image.get_pixel(x, y).0);
            }
        }
        pixels
    };
    let differ = |a: &[[u8; 4]], b: &[[u8; 4]]| {
        if a.len() != b.len() {
            return a.len().max(b.len());
        }
        a.iter()
            .zip(b)
            .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 2))
            .count()
    };
    for (what, change) in changes {
        let mut changed = wgpu_harness();
        settle(&mut changed);
        let before = sphere_pixels(&mut changed);
        change(&mut changed);
        settle(&mut changed);
        let after = sphere_pixels(&mut changed);
        let mut fresh = wgpu_harness();
        change(&mut fresh);
        settle(&mut fresh);
        let expected = sphere_pixels(&mut fresh);
        assert!(
            differ(&before, &after) > 100,
            "{what}: the sphere stayed as it was"
        );
        assert_eq!(
            differ(&after, &expected),
            0,
            "{what}: of {} pixels",
            after.len()
        );
    }
}

#[test]
fn the_ui_does_not_wait_for_the_worker_and_shows_the_last_change() {
    let mut harness = harness();
    settle(&mut harness);
    // Three changes in a row: each frame returns at once, and the last one's rows land (the
    // worker's tests check that the older ones are dropped).
    for codebook in [40, 60, 80] {
        harness.state_mut().settings.config.codebook = codebook;
        harness.step();
    }
    let id = harness.state().results.id();
    assert!(
        !harness.state().results.done(),
        "a frame waited for the computation"
    );
    settle(&mut harness);
    let app = harness.state();
    assert_eq!(app.results.id(), id);
    assert_eq!(app.current().map(|c| c.selection.cells.len()), Some(80));
    assert_eq!(codebook_entries(app), 80);
}

#[test]
fn the_sweep_tab_computes_both_metrics_in_the_background() {
    let mut harness = harness();
    // Not the default metric, so that the order below is the one in use first.
    harness.state_mut().settings.config.metric = Metric::Axial;
    settle(&mut harness);
    harness.state_mut().tab = super::Tab::Sweep;
    // While it runs, the points so far are drawn and the time left is estimated.
    let start = Instant::now();
    let mut seen_partial = 0;
    let mut seen_estimate = false;
    while harness.state().sweep.points.is_none() {
        harness.step();
        let sweep = &harness.state().sweep;
        if sweep.points.is_none() && !sweep.partial.is_empty() {
            seen_partial = seen_partial.max(sweep.partial.len());
            if let Some(left) = sweep.seconds_left() {
                let words = format!("about {} left", super::sweep::duration_words(left));
                seen_estimate |= harness.query_all_by_label_contains("about ").count() > 0;
                assert!(words.ends_with(" left"));
            }
        }
        assert!(start.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        seen_partial > 0 && seen_estimate,
        "{seen_partial} {seen_estimate}"
    );
    harness.run_steps(2);
    let sweep = &harness.state().sweep;
    let points = sweep.points.as_ref().unwrap();
    // Sizes 50, 100, …, 1100 (the sample keeps more motions than that), for both metrics,
    // the one in use first.
    assert_eq!(points.len(), 2 * 22);
    let metrics: Vec<Metric> = points.iter().map(|p| p.metric).collect();
    assert_eq!(metrics[..22], [Metric::Axial; 22]);
    assert_eq!(metrics[22..], [Metric::Hemisphere; 22]);
    assert!(
        points
            .iter()
            .all(|p| p.truth.is_some() && p.used <= p.codebook)
    );
    harness.get_by_label("rotation error of X vs. truth (quaternion)");
    // How long it took, the curve in use first.
    let (first, all) = sweep.took;
    assert!(first.unwrap() <= all.unwrap(), "{:?}", sweep.took);
    harness.get_by_label_contains("44 points in ");
    harness.get_by_label_contains(", the axial curve in ");
}

#[test]
fn hovering_a_codebook_entry_shows_its_cell_and_motion() {
    let mut harness = harness();
    harness.state_mut().settings.config.codebook = 30;
    settle(&mut harness);
    let app = harness.state();
    let rect = app.sphere_rect.unwrap();
    let camera = app.settings.camera;
    let vq = app.results.rows()[&Method::Vq].as_ref().unwrap();
    // A codebook entry on the visible side, with a chosen motion.
    let (cell, position) = vq
        .selection
        .cells
        .iter()
        .filter(|c| c.chosen.is_some())
        .find_map(|c| {
            let v = c.codevector.normalize();
            let v = if v.z < 0.0 { -v } else { v };
            let p = glam::Vec3::new(v.x as f32, v.y as f32, v.z as f32);
            (p.dot(camera.eye_dir()) > 0.2).then(|| (c.clone(), camera.project(rect, p).unwrap()))
        })
        .unwrap();
    harness.hover_at(position);
    harness.run_steps(3);
    let text = format!("cell of {} axes", cell.size);
    let tooltip = harness.query(egui_kittest::kittest::By::new().label_contains(&text));
    assert!(tooltip.is_some(), "no tooltip containing {text:?}");
    assert!(
        harness
            .query(egui_kittest::kittest::By::new().label_contains("chosen motion: frames"))
            .is_some()
    );
}

/// Opens a 108-frame recording with 5% corrupted eye poses in the harness.
fn open_corrupted(harness: &mut Harness<'_, HandeyeApp>) {
    let dir = tempfile::tempdir().unwrap();
    let synthetic = handeye::synth::synthesize(&handeye::synth::SynthConfig {
        outlier_fraction: 0.05,
        ..Default::default()
    });
    let times = synthetic.frames.times.clone().unwrap();
    let (hand, eye) = (dir.path().join("hand.tum"), dir.path().join("eye.tum"));
    let text = |poses| handeye::report::tum_text(&times, poses, "test").unwrap();
    std::fs::write(&hand, text(&synthetic.frames.base_from_gripper)).unwrap();
    std::fs::write(&eye, text(&synthetic.frames.camera_from_target)).unwrap();
    harness.state_mut().loaded.set_truth(None);
    harness.state_mut().open(InputRole::Hand, &hand);
    harness.state_mut().open(InputRole::Eye, &eye);
}

#[test]
fn a_corrupted_recording_with_every_check_renders() {
    if !gpu_available() {
        return;
    }
    let mut harness = wgpu_harness();
    open_corrupted(&mut harness);
    let config = &mut harness.state_mut().settings.config;
    config.robust.enabled = true;
    config.refine = true;
    config.bootstrap = 40;
    settle(&mut harness);
    let start = Instant::now();
    while harness
        .state()
        .current()
        .and_then(|c| c.uncertainty.as_ref())
        .is_none()
    {
        harness.step();
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no bootstrap result"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    harness.run_steps(3);
    let options = egui_kittest::SnapshotOptions::new().max_failed_pixels(6000);
    harness.snapshot_options("app_checks", &options);
}

#[test]
fn inconsistent_motions_are_drawn_red_and_counted() {
    let mut harness = harness();
    open_corrupted(&mut harness);
    settle(&mut harness);
    let red = |app: &HandeyeApp| {
        app.points()
            .0
            .iter()
            .filter(|p| p.colour == super::palette::INCONSISTENT)
            .count()
    };
    let app = harness.state();
    let vq = app.results.rows()[&Method::Vq].as_ref().unwrap();
    let rejected = vq.consistency.unwrap().rejected();
    assert!(rejected > 300, "{rejected}");
    assert_eq!(vq.counts.inconsistent, rejected);
    assert_eq!(red(app), rejected);
    harness.get_by_label(&handeye::report::consistency_line(
        vq.consistency.as_ref().unwrap(),
        app.unit(),
    ));

    harness.get_by_label("reject disagreeing motions").click();
    harness.run_steps(2);
    settle(&mut harness);
    let app = harness.state();
    assert!(!app.settings.config.consistency.enabled);
    let vq = app.results.rows()[&Method::Vq].as_ref().unwrap();
    assert!(vq.consistency.is_none());
    assert_eq!(red(app), 0);
}

#[test]
fn robust_and_refine_recompute_and_report() {
    let mut harness = harness();
    settle(&mut harness);
    // Below the fold of the parameters panel: clicked through AccessKit.
    harness
        .get_by_label("RANSAC over the selected motions")
        .click_accesskit();
    harness
        .get_by_label("Levenberg-Marquardt")
        .click_accesskit();
    harness.run_steps(2);
    settle(&mut harness);
    let app = harness.state();
    assert!(app.settings.config.robust.enabled && app.settings.config.refine);
    let vq = app.results.rows()[&Method::Vq].as_ref().unwrap();
    let (robust, refinement) = (vq.robust.as_ref().unwrap(), vq.refinement.as_ref().unwrap());
    assert_eq!(robust.motions, 500);
    assert!(robust.inliers > 480, "{robust:?}");
    assert!(refinement.cost_after <= refinement.cost_before);
    harness.get_by_label(&handeye::report::robust_line(robust, app.unit()));
    harness.get_by_label(&handeye::report::refinement_line(refinement, app.unit()));
}

#[test]
fn the_bootstrap_runs_after_the_rows_and_lands_in_the_result_and_the_export() {
    let mut harness = harness();
    settle(&mut harness);
    // Below the fold of the parameters panel: clicked through AccessKit, as a screen reader would.
    harness.get_by_label("bootstrap").click_accesskit();
    harness.run_steps(2);
    assert_eq!(harness.state().settings.config.bootstrap, 200);
    // Fewer resamples keep the test short.
    harness.state_mut().settings.config.bootstrap = 16;
    harness.run_steps(2);
    settle(&mut harness);
    let start = Instant::now();
    while harness
        .state()
        .current()
        .and_then(|c| c.uncertainty.as_ref())
        .is_none()
    {
        harness.step();
        assert!(harness.state().results.bootstrap_error().is_none());
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no bootstrap result"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    harness.run_steps(2);
    let app = harness.state();
    let current = app.current().unwrap();
    let u = current.uncertainty.clone().unwrap();
    assert_eq!(u.samples + u.failed, 16);
    assert!(u.translation.iter().all(|i| i.std > 0.0 && i.low < i.high));
    let tx = format!(
        "{:.3} ± {:.3}",
        current.x.translation.x, u.translation[0].std
    );
    harness.get_by_label(&tx);
    let dir = tempfile::tempdir().unwrap();
    let exported = dir.path().join("x.json");
    harness.state_mut().export(&exported);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&exported).unwrap()).unwrap();
    assert_eq!(
        json["uncertainty"]["samples"].as_u64(),
        Some(u.samples as u64)
    );
}

#[test]
fn every_pose_format_opens_and_files_with_both_streams_fill_both() {
    use handeye::pose::Format;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats");
    let mut harness = harness();
    settle(&mut harness);
    for (file, format) in [
        ("table_quaternion.csv", Format::Table),
        ("table_rotvec.txt", Format::Table),
        ("table_euler.csv", Format::Table),
        ("matrix4.txt", Format::Matrix),
        ("kitti.txt", Format::Matrix),
        ("visp_documents.yaml", Format::Visp),
        ("visp_mixed/pose_fPe_1.yaml", Format::Visp),
    ] {
        // The same file for both reads each side; pairing then refuses the same poses twice.
        harness.state_mut().open(InputRole::Hand, &dir.join(file));
        harness.state_mut().open(InputRole::Eye, &dir.join(file));
        paired(&mut harness);
        let app = harness.state();
        let error = app.error().unwrap_or_default();
        assert!(error.contains("hold the same poses"), "{file}: {error}");
        assert_eq!(app.loaded.hand().stream.format, format, "{file}");
        assert_eq!(app.loaded.eye().stream.format, format, "{file}");
        assert_eq!(app.loaded.hand().stream.poses.len(), 3, "{file}");
        assert_eq!(app.loaded.eye().stream.poses.len(), 3, "{file}");
    }
    for (file, format) in [
        ("camodocal.yml", Format::Opencv),
        ("moveit_samples.yaml", Format::Moveit),
        ("easy_handeye2_samples.yaml", Format::EasyHandeye),
    ] {
        harness.state_mut().open(InputRole::Eye, &dir.join(file));
        paired(&mut harness);
        let app = harness.state();
        assert_eq!(app.error(), None, "{file}");
        assert_eq!(app.loaded.hand().stream.format, format, "{file}");
        assert_eq!(app.loaded.eye().stream.format, format, "{file}");
        // The eye stream of every fixture starts 0.5 from the pattern; the hand's does not.
        assert_eq!(
            app.loaded.eye().stream.poses[0].pose.translation.z,
            0.5,
            "{file}"
        );
        assert_eq!(
            app.loaded.hand().stream.poses[0].pose.translation.z,
            0.3,
            "{file}"
        );
    }
    // Reading options apply to the opened files at once.
    harness.state_mut().settings.reading.hand_scale = 1000.0;
    harness.state_mut().reread();
    assert_eq!(
        harness.state().loaded.hand().stream.poses[0]
            .pose
            .translation
            .z,
        300.0
    );
    assert_eq!(
        harness.state().loaded.eye().stream.poses[0]
            .pose
            .translation
            .z,
        0.5
    );
}

#[test]
fn auto_time_offset_aligns_unsynchronised_streams_and_shows_the_estimate() {
    let s = handeye::synth::synthesize_streams(
        &Default::default(),
        &handeye::synth::StreamConfig {
            duration_s: 8.0,
            offset_s: 0.04,
            ..Default::default()
        },
    );
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, stream: &handeye::pose::PoseStream| {
        let times: Vec<f64> = stream.poses.iter().map(|p| p.time.unwrap()).collect();
        let poses: Vec<_> = stream.poses.iter().map(|p| p.pose).collect();
        let path = dir.path().join(name);
        std::fs::write(
            &path,
            handeye::report::tum_text(&times, &poses, "synthetic").unwrap(),
        )
        .unwrap();
        path
    };
    let mut harness = harness();
    harness.state_mut().loaded.set_truth(None);
    harness
        .state_mut()
        .open(InputRole::Hand, &write("hand.tum", &s.hand));
    harness
        .state_mut()
        .open(InputRole::Eye, &write("eye.tum", &s.eye));
    settle(&mut harness);
    // New files on two clocks: the offset is estimated from the start, and said.
    let applied = harness.state().applied.clone().unwrap();
    assert!(applied.contains("s estimated"), "{applied}");
    assert!(harness.state().alignment().is_some());
    harness.get_by_label("none").click();
    harness.run_steps(2);
    settle(&mut harness);
    assert_eq!(harness.state().pairing().unwrap().time_offset_s, None);
    harness.get_by_label("auto").click();
    harness.run_steps(2);
    settle(&mut harness);
    let app = harness.state();
    let alignment = *app.alignment().unwrap();
    assert!((alignment.offset_s - 0.04).abs() < 2e-3, "{alignment:?}");
    assert_eq!(
        app.pairing().unwrap().time_offset_s,
        Some(alignment.offset_s)
    );
    // Each number with what it is: the offset applied, the estimate and its interval.
    let [low, high] = alignment.interval_s;
    harness.get_by_label(&format!(
        "{:+.4} s added to every eye timestamp (the estimate)",
        alignment.offset_s
    ));
    harness.get_by_label(&format!(
        "{:+.4} s, within 2σ from {low:+.4} to {high:+.4} s",
        alignment.offset_s
    ));
}

#[test]
fn wrong_conventions_and_units_are_flagged_with_one_click_fixes() {
    let synthetic = handeye::synth::synthesize(&handeye::synth::SynthConfig {
        frames: 60,
        ..Default::default()
    });
    let times = synthetic.frames.times.clone().unwrap();
    let dir = tempfile::tempdir().unwrap();
    // Eye poses inverted (target_from_camera) and hand translations in metres.
    let eye: Vec<_> = synthetic
        .frames
        .camera_from_target
        .iter()
        .map(|p| p.inverse())
        .collect();
    let hand: Vec<_> = synthetic
        .frames
        .base_from_gripper
        .iter()
        .map(|p| {
            let mut p = *p;
            p.translation.vector /= 1000.0;
            p
        })
        .collect();
    let (hand_path, eye_path) = (dir.path().join("hand.tum"), dir.path().join("eye.tum"));
    std::fs::write(
        &hand_path,
        handeye::report::tum_text(&times, &hand, "m").unwrap(),
    )
    .unwrap();
    std::fs::write(
        &eye_path,
        handeye::report::tum_text(&times, &eye, "mm").unwrap(),
    )
    .unwrap();
    let mut harness = harness();
    harness
        .state_mut()
        .loaded
        .set_truth(Some(handeye::input::TruthInput {
            x: synthetic.x,
            unit: None,
            record: handeye::input::InputFile::from_bytes(
                handeye::input::InputRole::Truth,
                std::path::Path::new("truth"),
                b"",
            ),
        }));
    harness.state_mut().open(InputRole::Hand, &hand_path);
    harness.state_mut().open(InputRole::Eye, &eye_path);
    paired(&mut harness);
    // New files: the reading and the units are detected, applied and said.
    let state = harness.state();
    assert_eq!(
        state.settings.config.conventions.eye_poses,
        handeye::pose::EyeConvention::TargetFromCamera
    );
    let recording = state.loaded.recording().unwrap();
    assert_eq!(recording.hand_scale, 1000.0);
    assert_eq!(recording.warnings.len(), 2, "{:?}", recording.warnings);
    // In the window's terms: no command-line flag is shown.
    for warning in recording.detection.iter().flat_map(|d| &d.warnings) {
        let shown = super::panels::window_terms(warning);
        assert!(!shown.contains("--"), "{shown}");
        harness.get_by_label(&format!("⚠ {shown}"));
    }
    settle(&mut harness);
    let truth = harness.state().current().unwrap().truth.unwrap();
    assert!(
        truth.rotation_angle_deg < 0.3 && truth.translation_abs < 3.0,
        "{truth:?}"
    );
    // A wrong reading chosen by hand is named, with the button that puts it right.
    harness
        .state_mut()
        .set_conventions(handeye::pose::Conventions::default());
    paired(&mut harness);
    let d = harness.state().detection().cloned().unwrap();
    assert!(d.contradicted, "{d:?}");
    harness.get_by_label_contains("set Eye poses to target_from_camera");
    harness
        .get_by_label("Use base_from_gripper and target_from_camera")
        .click();
    paired(&mut harness);
    assert_eq!(
        harness.state().settings.config.conventions.eye_poses,
        handeye::pose::EyeConvention::TargetFromCamera
    );
    assert_eq!(harness.state().detection().unwrap().fix(), None);
    settle(&mut harness);
}

#[test]
fn the_sphere_draws_a_stated_subsample_of_two_million_axes() {
    let synthetic = handeye::synth::synthesize(&handeye::synth::SynthConfig {
        frames: 2000,
        ..Default::default()
    });
    let prepared = std::sync::Arc::new(
        handeye::pipeline::Prepared::new(&synthetic.frames, handeye::motion::Side::Eye).unwrap(),
    );
    assert_eq!(prepared.motions.len(), 1_999_000);
    let stride = super::scene::axis_stride(prepared.motions.len());
    assert_eq!(stride, 50);
    let points = super::scene::sphere_points(Some(&(prepared, 0.26)), None, true, false);
    assert!(
        (39_000..=super::scene::MAX_DRAWN_AXES).contains(&points.len()),
        "{}",
        points.len()
    );
}

#[test]
fn opening_a_recording_drops_the_samples_truth() {
    let mut harness = harness();
    assert!(harness.state().loaded.truth().is_some());
    let dir = tempfile::tempdir().unwrap();
    let hand = dir.path().join("hand.tum");
    std::fs::write(&hand, super::SAMPLE_HAND).unwrap();
    harness.state_mut().open(InputRole::Hand, &hand);
    assert!(harness.state().loaded.truth().is_none());
}

/// The sample written to files, opened, with parameters that differ from the defaults.
fn open_sample_files(harness: &mut Harness<'_, HandeyeApp>, dir: &std::path::Path) {
    let (hand, eye) = sample_files(dir);
    harness.state_mut().open(InputRole::Hand, &hand);
    harness.state_mut().open(InputRole::Eye, &eye);
    harness.state_mut().settings.config.codebook = 180;
    harness.state_mut().settings.config.theta_t_deg = 22.0;
    settle(harness);
}

/// The app's hand file is `hand.tum` in `dir`, by its canonical path.
fn assert_hand_is(app: &HandeyeApp, dir: &std::path::Path) {
    let expected = dir.join("hand.tum").canonicalize().unwrap();
    assert_eq!(app.loaded.hand().path.as_deref(), Some(expected.as_path()));
}

#[test]
fn a_saved_session_reopens_with_its_files_parameters_and_result() {
    let dir = tempfile::tempdir().unwrap();
    let mut first = harness();
    open_sample_files(&mut first, dir.path());
    let path = dir.path().join("s.session.json");
    first.state_mut().save_session(&path);
    assert!(
        first.state().error().is_none(),
        "{:?}",
        first.state().error()
    );
    let x = first.state().current().unwrap().x;

    let mut second = harness();
    second.state_mut().open_session(&path);
    settle(&mut second);
    let app = second.state();
    assert!(app.error().is_none(), "{:?}", app.error());
    assert!(app.notes.is_empty(), "{:?}", app.notes);
    assert_eq!(app.settings.config.codebook, 180);
    assert_eq!(app.settings.config.theta_t_deg, 22.0);
    assert_hand_is(app, dir.path());
    assert_eq!(app.current().unwrap().x, x);
    assert!(
        app.loaded.truth().is_none(),
        "the sample's truth does not come back"
    );

    // The same session in the CLI: same inputs, same X.
    let args = [
        "handeye",
        "calibrate",
        "--session",
        path.to_str().unwrap(),
        "--quiet",
    ];
    crate::cli::run_args(args).unwrap();

    // An edited input is named when the session is opened again.
    let eye = dir.path().join("eye.tum");
    std::fs::write(&eye, format!("{}# edited\n", super::SAMPLE_EYE)).unwrap();
    let mut third = harness();
    third.state_mut().open_session(&path);
    settle(&mut third);
    let notes = third.state().notes.join("\n");
    assert!(notes.contains("the eye file"), "{notes}");
    assert!(
        notes.contains("has changed since the session was saved"),
        "{notes}"
    );
    third.get_by_label(&format!("⚠ {}", third.state().notes[0]));
    // Saving over an input is refused, and the input stays as it was.
    let before = std::fs::read(&eye).unwrap();
    third.state_mut().save_session(&eye);
    assert!(
        third
            .state()
            .error()
            .unwrap()
            .contains("never writes its inputs")
    );
    third.state_mut().export(&eye);
    assert_eq!(std::fs::read(&eye).unwrap(), before);
}

#[test]
fn the_autosave_is_written_by_the_panic_hook_and_restored_after_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let autosave = dir.path().join("state").join(super::session::AUTOSAVE_NAME);
    let slot = super::session::Slot::default();
    let with_autosave = |slot: super::session::Slot| {
        let path = autosave.clone();
        Harness::builder()
            .with_size([1400.0, 900.0])
            .build_eframe(move |cc| {
                HandeyeApp::new(
                    cc,
                    Initial {
                        autosave: Some((path, slot)),
                        ..Initial::default()
                    },
                )
            })
    };
    let mut first = with_autosave(slot.clone());
    open_sample_files(&mut first, dir.path());
    first.run_steps(3);
    // Written on the autosave thread.
    let start = Instant::now();
    while !autosave.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "no autosave at {}",
            autosave.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }

    // A crash: the panic hook writes the newest state even when the file is gone.
    std::fs::remove_file(&autosave).unwrap();
    first.state_mut().settings.config.codebook = 181;
    std::thread::sleep(Duration::from_millis(600));
    first.run_steps(1);
    super::session::install_panic_hook(slot.clone());
    let crashed = std::panic::catch_unwind(|| panic!("a bug"));
    let _ = std::panic::take_hook();
    assert!(crashed.is_err());
    let written = handeye::session::Session::open(&autosave).unwrap();
    assert_eq!(written.config.codebook, 181);
    drop(first);

    // The next start restores it and says so.
    let mut second = with_autosave(super::session::Slot::default());
    settle(&mut second);
    let app = second.state();
    assert_eq!(app.settings.config.codebook, 181);
    assert_eq!(app.settings.config.theta_t_deg, 22.0);
    assert_hand_is(app, dir.path());
    assert!(
        app.notes[0].contains("restored the session autosaved"),
        "{:?}",
        app.notes
    );
    // A clean exit removes it: nothing to restore next time.
    second.state_mut().end_autosave();
    assert!(!autosave.exists());
}

#[test]
fn the_file_menus_session_commands_save_and_reopen_the_parameters() {
    use super::prompt::Purpose;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("menu.session.json");
    let mut harness = harness();
    harness.state_mut().no_dialogs = true;
    settle(&mut harness);
    harness.state_mut().settings.config.codebook = 77;
    settle(&mut harness);
    // The menu's command, then its path, typed as where no file dialog can open.
    let through_menu = |harness: &mut Harness<'_, HandeyeApp>, label: &str, purpose| {
        harness.get_by_label("File").click();
        harness.run_steps(2);
        harness.get_by_label(label).click();
        let start = Instant::now();
        while harness.state().prompt.as_ref().map(|p| p.purpose) != Some(purpose) {
            harness.step();
            assert!(start.elapsed() < Duration::from_secs(10), "no path field");
            std::thread::sleep(Duration::from_millis(5));
        }
        harness.state_mut().prompt.as_mut().unwrap().text = path.display().to_string();
        harness.run_steps(2);
        harness
            .get_by_role(egui::accesskit::Role::TextInput)
            .focus();
        harness.key_press(egui::Key::Enter);
        harness.run_steps(3);
        assert!(harness.state().prompt.is_none());
    };
    through_menu(&mut harness, "Save session…", Purpose::SaveSession);
    let saved = handeye::session::Session::open(&path).unwrap();
    assert_eq!(saved.config.codebook, 77);
    // Changed, then reopened: the session's parameters come back.
    harness.state_mut().settings.config.codebook = 55;
    settle(&mut harness);
    through_menu(&mut harness, "Open session…", Purpose::OpenSession);
    settle(&mut harness);
    let app = harness.state();
    assert_eq!(app.settings.config.codebook, 77);
    assert_eq!(app.current().map(|c| c.selection.cells.len()), Some(77));
}

#[test]
fn a_panic_in_a_calculation_is_reported_and_the_worker_keeps_working() {
    let mut harness = harness();
    settle(&mut harness);
    harness.state().worker.send(super::worker::Request::Crash);
    let start = Instant::now();
    while !harness
        .state()
        .error()
        .is_some_and(|e| e.contains("internal error while calculating (a bug on purpose)"))
    {
        harness.step();
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no crash reported"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // The restarted worker calculates again.
    harness.state_mut().problems.clear();
    harness.state_mut().settings.config.codebook = 123;
    settle(&mut harness);
    let app = harness.state();
    assert!(app.error().is_none(), "{:?}", app.error());
    assert_eq!(app.current().unwrap().counts.used, 123);
}

#[test]
fn warnings_from_reading_the_files_are_shown_beside_the_data() {
    let mut harness = harness();
    settle(&mut harness);
    let dir = tempfile::tempdir().unwrap();
    let synthetic = handeye::synth::synthesize(&handeye::synth::SynthConfig::default());
    let mut times = synthetic.frames.times.clone().unwrap();
    // One timestamp written twice in the hand file.
    times[10] = times[9];
    let (hand, eye) = (dir.path().join("hand.tum"), dir.path().join("eye.tum"));
    let text = |times: &[f64], poses| handeye::report::tum_text(times, poses, "test").unwrap();
    std::fs::write(&hand, text(&times, &synthetic.frames.base_from_gripper)).unwrap();
    let eye_times = synthetic.frames.times.clone().unwrap();
    std::fs::write(&eye, text(&eye_times, &synthetic.frames.camera_from_target)).unwrap();
    harness.state_mut().loaded.set_truth(None);
    harness.state_mut().open(InputRole::Hand, &hand);
    harness.state_mut().open(InputRole::Eye, &eye);
    settle(&mut harness);
    let warnings = harness.state().pairing().unwrap().warnings.clone();
    let repeated = warnings
        .iter()
        .find(|w| w.contains("repeated") || w.contains("same timestamp") || w.contains("duplicate"))
        .unwrap_or_else(|| panic!("{warnings:?}"));
    harness.get_by_label(&format!("⚠ {repeated}"));
}

/// The sample's eye stream with every timestamp moved by `shift` seconds: it pairs with the
/// sample's hand stream only when the shift is small.
fn shifted_eye(shift: f64) -> String {
    super::SAMPLE_EYE
        .lines()
        .map(|line| match line.split_once(' ') {
            Some((t, rest)) if !line.starts_with('#') => match t.parse::<f64>() {
                Ok(t) => format!("{:.6} {rest}", t + shift),
                Err(_) => line.to_string(),
            },
            _ => line.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_failed_pairing_clears_the_result_and_an_export_never_mixes_two_computations() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = harness();
    settle(&mut harness);
    let sample_x = harness.state().current().unwrap().x;
    // Hand poses of a new recording with eye poses that cannot be paired with them.
    let hand = dir.path().join("hand.tum");
    let far = dir.path().join("far_eye.tum");
    let eye = dir.path().join("eye.tum");
    std::fs::write(&hand, super::SAMPLE_HAND).unwrap();
    std::fs::write(&far, shifted_eye(5000.0)).unwrap();
    std::fs::write(&eye, super::SAMPLE_EYE).unwrap();
    harness.state_mut().open(InputRole::Hand, &hand);
    harness.run_steps(3);
    {
        let app = harness.state();
        // One new file beside the sample's other: no pairing is tried, nothing is shown.
        assert_eq!(app.awaiting, Some(InputRole::Eye));
        assert!(app.error().is_none(), "{:?}", app.error());
        assert!(app.current().is_none() && app.shown().is_none());
        // Waiting for the user is not calculating: no progress mark, no paced frames.
        assert!(!app.computing());
    }
    harness.get_by_label_contains("now open the eye poses of the same recording");
    harness.state_mut().open(InputRole::Eye, &far);
    paired(&mut harness);
    let out = dir.path().join("result.json");
    {
        let app = harness.state();
        let error = app.error().unwrap();
        assert!(
            error.contains("pairing hand.tum with far_eye.tum"),
            "{error}"
        );
        assert!(app.loaded.data().is_none() && app.results.rows().is_empty());
        assert!(app.current().is_none() && app.shown().is_none());
        assert!(!app.computing());
    }
    // No old X beside the new names, and nothing to export.
    assert!(
        harness
            .query_by_label_contains(&format!("{:.6}", sample_x.translation.vector.x))
            .is_none()
    );
    harness.get_by_label("no result: open both files of a recording");
    harness.state_mut().export(&out);
    assert!(!out.exists());
    assert!(
        harness
            .state()
            .error()
            .unwrap()
            .contains("nothing to export")
    );
    // The right eye file: the pairing error goes, and the export is of this computation.
    harness.state_mut().open(InputRole::Eye, &eye);
    settle(&mut harness);
    {
        let app = harness.state();
        assert!(
            app.problems
                .iter()
                .all(|p| p.about != super::About::Pairing),
            "{:?}",
            app.problems
        );
    }
    harness.state_mut().export(&out);
    let json = read_json(&out);
    let app = harness.state();
    let x = app.current().unwrap().x;
    let t = &json["gripper_from_camera"]["translation"];
    assert_eq!(t[0].as_f64().unwrap(), x.translation.vector.x);
    assert_eq!(
        json["counts"]["frames"].as_u64().unwrap() as usize,
        app.current().unwrap().counts.frames
    );
    let names: Vec<&str> = json["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["path"].as_str().unwrap())
        .collect();
    assert!(
        names.iter().any(|n| n.ends_with("/eye.tum")) && !names.iter().any(|n| n.contains("far")),
        "{names:?}"
    );
}

#[test]
fn while_parameters_recompute_the_old_row_is_shown_but_not_exported() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = harness();
    harness.state_mut().no_dialogs = true;
    settle(&mut harness);
    harness.state_mut().settings.config.codebook = 77;
    // The frame that sends the request: the old row is on screen, marked, not exportable.
    harness.step();
    let app = harness.state();
    if !app.results.done() {
        assert!(app.recomputing());
        assert!(app.current().is_none());
        let out = dir.path().join("early.json");
        harness.state_mut().export(&out);
        assert!(!out.exists());
    }
    settle(&mut harness);
    let out = dir.path().join("late.json");
    harness.state_mut().export(&out);
    let json = read_json(&out);
    assert_eq!(json["parameters"]["codebook"].as_u64(), Some(77));
    assert_eq!(json["counts"]["used"].as_u64(), Some(77));
}

#[test]
fn parameters_and_readings_stay_with_their_data_set_and_the_last_one_reopens_in_one_click() {
    let dir = tempfile::tempdir().unwrap();
    let mut first = harness();
    open_sample_files(&mut first, dir.path());
    first.state_mut().settings.config.theta_t_deg = 31.0;
    first.state_mut().remember_set();
    let stored = serde_json::to_value(&first.state().settings).unwrap();
    // What persists: view settings and the recent data sets, not one data set's parameters.
    assert!(stored.get("config").is_none() && stored.get("reading").is_none());
    let recent: Vec<super::RecentSet> =
        serde_json::from_value(stored["recent_sets"].clone()).unwrap();
    assert_eq!(recent.len(), 1);
    assert_eq!(recent[0].config.theta_t_deg, 31.0);

    // The next start: the sample with its own settings, and the last data set one click away.
    let settings: super::Settings = serde_json::from_value(stored).unwrap();
    let mut second = harness();
    second.state_mut().settings = settings;
    settle(&mut second);
    assert_eq!(
        second.state().settings.config.theta_t_deg,
        handeye::Config::default().theta_t_deg
    );
    assert!(second.state().loaded.hand().path.is_none());
    second
        .get_by_label(&format!(
            "Reopen hand.tum + eye.tum in {}",
            dir.path().display()
        ))
        .click();
    settle(&mut second);
    let app = second.state();
    assert_hand_is(app, dir.path());
    assert_eq!(app.settings.config.theta_t_deg, 31.0);
    assert_eq!(app.settings.config.codebook, 180);
    assert!(
        app.applied
            .as_ref()
            .is_some_and(|a| a.contains("settings of last time") && a.contains("θt 31.0°")),
        "{:?}",
        app.applied
    );
}

#[test]
fn new_files_start_from_detection_and_say_what_was_applied() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = harness();
    // A convention set for the sample does not carry over to new files.
    let mut c = harness.state().settings.config.conventions;
    c.eye_poses = handeye::pose::EyeConvention::TargetFromCamera;
    harness.state_mut().set_conventions(c);
    open_sample_files(&mut harness, dir.path());
    let app = harness.state();
    assert_eq!(
        app.settings.config.conventions.eye_poses,
        handeye::pose::EyeConvention::CameraFromTarget
    );
    let applied = app.applied.clone().unwrap();
    assert!(applied.starts_with("detected: "), "{applied}");
    harness.get_by_label(&applied);
}

#[test]
fn an_error_goes_when_the_input_it_was_about_is_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.tum");
    std::fs::write(&bad, "0 0 0 0 0 0 0 1\n1 0 0 oops 0 0 0 1\n").unwrap();
    let mut harness = harness();
    open_sample_files(&mut harness, dir.path());
    harness.state_mut().open(InputRole::Hand, &bad);
    assert!(harness.state().error().unwrap().contains("broken.tum:2"));
    // A good hand file replaces the bad one: its error is gone; an export error stays apart.
    harness
        .state_mut()
        .export(&dir.path().join("no_such_folder").join("x.json"));
    harness
        .state_mut()
        .open(InputRole::Hand, &dir.path().join("hand.tum"));
    let app = harness.state();
    assert!(
        app.problems
            .iter()
            .all(|p| p.about != super::About::Input(InputRole::Hand)),
        "{:?}",
        app.problems
    );
    assert!(
        app.problems.iter().all(|p| p.about == super::About::Export),
        "{:?}",
        app.problems
    );
}

#[test]
fn without_a_file_dialog_a_typed_path_opens_and_exports() {
    use super::prompt::Purpose;
    let dir = tempfile::tempdir().unwrap();
    let (hand, eye) = sample_files(dir.path());
    let mut harness = harness();
    settle(&mut harness);
    // A dialog that came back at once never opened: the path field comes up, saying why.
    harness
        .state()
        .dialogs
        .0
        .send(super::Dialog::Failed(Purpose::Open(InputRole::Hand)))
        .unwrap();
    harness.run_steps(2);
    let reason = harness
        .state()
        .prompt
        .as_ref()
        .unwrap()
        .reason
        .clone()
        .unwrap();
    assert!(reason.contains("no file dialog could open"), "{reason}");
    harness.get_by_label(&reason);
    // Typed: the hand file, then the eye file is asked for in the same folder.
    let type_path = |harness: &mut Harness<'_, HandeyeApp>, path: &std::path::Path| {
        harness.state_mut().prompt.as_mut().unwrap().text.clear();
        harness.run_steps(2);
        let field = harness.get_by_role(egui::accesskit::Role::TextInput);
        field.focus();
        field.type_text(&format!("  \"{}\" ", path.display()));
        harness.run_steps(2);
        harness.key_press(egui::Key::Enter);
        harness.run_steps(3);
    };
    type_path(&mut harness, &hand);
    let prompt = harness.state().prompt.clone().unwrap();
    assert_eq!(prompt.purpose, Purpose::Open(InputRole::Eye));
    assert!(prompt.text.starts_with(&dir.path().display().to_string()));
    type_path(&mut harness, &eye);
    assert!(harness.state().prompt.is_none());
    settle(&mut harness);
    assert_hand_is(harness.state(), dir.path());
    // Export to path… (Ctrl+Shift+S), typed.
    harness.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::S,
    );
    harness.run_steps(2);
    assert_eq!(
        harness.state().prompt.as_ref().map(|p| p.purpose),
        Some(Purpose::Export)
    );
    let out = dir.path().join("typed.json");
    type_path(&mut harness, &out);
    let json = read_json(&out);
    assert_eq!(
        json["gripper_from_camera"]["translation"][2].as_f64(),
        Some(harness.state().current().unwrap().x.translation.vector.z)
    );
    // A hand file from another folder: the eye file on screen belongs elsewhere, so the eye
    // file of the same recording is asked for (Escape keeps the old one).
    let other = tempfile::tempdir().unwrap();
    let moved = other.path().join("hand.tum");
    std::fs::write(&moved, super::SAMPLE_HAND).unwrap();
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::L);
    harness.run_steps(2);
    type_path(&mut harness, &moved);
    let prompt = harness.state().prompt.clone().unwrap();
    assert_eq!(prompt.purpose, Purpose::Open(InputRole::Eye));
    assert!(
        prompt
            .reason
            .as_ref()
            .unwrap()
            .contains("from another folder"),
        "{prompt:?}"
    );
    assert!(prompt.text.starts_with(&other.path().display().to_string()));
    harness.key_press(egui::Key::Escape);
    harness.run_steps(2);
    assert!(harness.state().prompt.is_none());
    // A path that is not there is named before anything is tried.
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::L);
    harness.run_steps(2);
    harness.state_mut().prompt.as_mut().unwrap().text = "/no/such/file.tum".into();
    harness.run_steps(2);
    harness.get_by_label("no such file");
}

#[test]
fn typed_paths_lose_quotes_blanks_and_file_prefixes() {
    use super::prompt::typed_path;
    let p = |s: &str| typed_path(s).map(|p| p.display().to_string());
    assert_eq!(p("  /a/b.csv \n"), Some("/a/b.csv".into()));
    assert_eq!(p("\"/a b/c.csv\""), Some("/a b/c.csv".into()));
    assert_eq!(p("'/a/c.csv'"), Some("/a/c.csv".into()));
    assert_eq!(p("file:///a/c.csv"), Some("/a/c.csv".into()));
    assert_eq!(p("   "), None);
    if let Some(home) = std::env::var_os("HOME") {
        let home = std::path::PathBuf::from(home).join("x.csv");
        assert_eq!(p("~/x.csv"), Some(home.display().to_string()));
    }
}

#[test]
fn undo_and_redo_step_through_parameter_and_convention_changes() {
    let mut harness = harness();
    settle(&mut harness);
    let theta = harness.state().settings.config.theta_t_deg;
    let codebook = harness.state().settings.config.codebook;
    harness.state_mut().settings.config.theta_t_deg = 30.0;
    harness.run_steps(2);
    harness.state_mut().settings.config.codebook = 40;
    harness.run_steps(2);
    let ctrl = egui::Modifiers::COMMAND;
    harness.key_press_modifiers(ctrl, egui::Key::Z);
    harness.run_steps(2);
    assert_eq!(harness.state().settings.config.codebook, codebook);
    assert_eq!(harness.state().settings.config.theta_t_deg, 30.0);
    harness.key_press_modifiers(ctrl, egui::Key::Z);
    harness.run_steps(2);
    assert_eq!(harness.state().settings.config.theta_t_deg, theta);
    harness.key_press_modifiers(ctrl | egui::Modifiers::SHIFT, egui::Key::Z);
    harness.run_steps(2);
    assert_eq!(harness.state().settings.config.theta_t_deg, 30.0);
    assert_eq!(harness.state().settings.config.codebook, codebook);
    // A convention is undone with its pairing: the data are paired again.
    let before = harness.state().loaded.data().unwrap().id;
    let mut c = harness.state().settings.config.conventions;
    c.setup = handeye::pose::Setup::EyeToHand;
    harness.state_mut().set_conventions(c);
    harness.run_steps(2);
    harness.key_press_modifiers(ctrl, egui::Key::Z);
    paired(&mut harness);
    let app = harness.state();
    assert_eq!(
        app.settings.config.conventions.setup,
        handeye::pose::Setup::EyeInHand
    );
    assert!(app.loaded.data().unwrap().id > before);
    settle(&mut harness);
    assert!(harness.state().current().is_some());
}

#[test]
fn the_menus_offer_help_quit_and_undo() {
    let mut harness = harness();
    settle(&mut harness);
    harness.get_by_label("File").click();
    harness.run_steps(2);
    for entry in ["Quit", "Open by path…", "Export to path…", "Recent"] {
        assert!(
            harness.query_all_by_label_contains(entry).count() >= 1,
            "{entry}"
        );
    }
    harness.key_press(egui::Key::Escape);
    harness.run_steps(2);
    harness.key_press(egui::Key::F1);
    harness.run_steps(2);
    assert_eq!(harness.state().help, Some(super::help::Page::Shortcuts));
    // Escape closes it, F1 toggles it.
    harness.key_press(egui::Key::Escape);
    harness.run_steps(2);
    assert_eq!(harness.state().help, None);
    harness.key_press(egui::Key::F1);
    harness.run_steps(2);
    harness.key_press(egui::Key::F1);
    harness.run_steps(2);
    assert_eq!(harness.state().help, None);
    harness.key_press(egui::Key::F1);
    harness.run_steps(2);
    harness.get_by_label("Undo a parameter or convention change");

    harness.get_by_label("Recording a good calibration").click();
    harness.run_steps(2);
    harness.get_by_label_contains("Rotate, do not only slide");
    harness.get_by_label("About").click();
    harness.run_steps(2);
    harness.get_by_label(&format!("handeye {}", env!("CARGO_PKG_VERSION")));
    harness.get_by_label("nothing: this window has no wgpu renderer");
}

#[test]
fn about_names_the_versions_in_cargo_lock() {
    let lock = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.lock")).unwrap();
    for (names, version) in super::help::VERSIONS {
        for name in names.split(" / ") {
            let entry = format!("name = \"{name}\"\nversion = \"{version}\"");
            assert!(lock.contains(&entry), "{entry} is not in Cargo.lock");
        }
    }
}

#[test]
fn library_messages_read_in_the_windows_terms() {
    use super::panels::window_terms;
    let cases = [
        (
            "the eye poses fit better inverted: pass --eye-poses target_from_camera",
            "the eye poses fit better inverted: set Eye poses to target_from_camera",
        ),
        (
            "use --hand-poses gripper_from_base --setup eye-to-hand.",
            "set Hand poses to gripper_from_base and set Setup to eye-to-hand.",
        ),
        (
            "the units differ, pass --hand-units m --eye-units mm",
            "the units differ, use the Scale button (hand lengths in m, eye in mm)",
        ),
        (
            "check the units (--hand-scale, --eye-scale)",
            "check the units (Reading options ▸ Hand scale, Reading options ▸ Eye scale)",
        ),
        (
            "or give --hand-scale/--eye-scale)",
            "or Reading options ▸ Hand scale/Reading options ▸ Eye scale)",
        ),
        (
            "could not be estimated: flat; give it with --time-offset SECONDS",
            "could not be estimated: flat; choose Time offset ▸ fixed and enter the seconds",
        ),
        (
            "(a few seconds): use --select vq, raise θt (--theta-t), or use fewer frames (--every K)",
            "(a few seconds): choose Selection ▸ vq, raise θt (the θt slider), or use fewer \
             frames (every Kth frame)",
        ),
        ("no flags here", "no flags here"),
    ];
    for (library, window) in cases {
        let said = window_terms(library);
        assert_eq!(said, window, "{library}");
        assert!(!said.contains("--"), "{said}");
    }
}

/// Lays the window out at a size and checks that what a technician needs is inside it and not
/// under another panel: the verdict, X with its unit, Export, θt and Table 1's last column.
fn check_layout(width: f32, height: f32, snapshot: &str) {
    let gpu = gpu_available();
    let builder = Harness::builder()
        .with_size([width, height])
        .with_theme(egui::Theme::Light);
    let builder = if gpu { builder.wgpu() } else { builder };
    let mut harness = builder.build_eframe(|cc| HandeyeApp::new(cc, Initial::default()));
    settle(&mut harness);
    let window = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(width, height));
    let inside = |label: &str, rect: egui::Rect| {
        assert!(
            window.contains_rect(rect),
            "{label} at {rect:?} is outside the {width}×{height} window"
        );
    };
    let result = harness.get_by_label("Result: gripper_from_camera").rect();
    inside("the result heading", result);
    for label in ["Export…", "Export to path…", "θt"] {
        let rect = harness.get_by_label(label).rect();
        inside(label, rect);
    }
    let used = harness.get_by_label("used").rect();
    inside("Table 1's last column", used);
    assert!(
        used.right() <= result.left(),
        "Table 1's last column ends at {} under the result panel from {}",
        used.right(),
        result.left()
    );
    inside(
        "X's translation",
        harness.get_by_label_contains("translation (mm)").rect(),
    );
    let verdict = harness.get_by_label_contains("verdict: ").rect();
    inside("the verdict", verdict);
    if gpu {
        let options = egui_kittest::SnapshotOptions::new().max_failed_pixels(6000);
        harness.snapshot_options(snapshot, &options);
    }
}

#[test]
fn the_window_fits_1280_by_720_without_clipping() {
    check_layout(1280.0, 720.0, "app_1280x720");
}

#[test]
fn the_window_fits_1920_by_1080() {
    check_layout(1920.0, 1080.0, "app_1920x1080");
}

#[test]
fn ctrl_1_and_ctrl_2_type_theta_t_and_the_codebook_size() {
    let mut harness = harness();
    settle(&mut harness);
    let ctrl = egui::Modifiers::COMMAND;
    for (key, text) in [(egui::Key::Num1, "12.5"), (egui::Key::Num2, "64")] {
        harness.key_press_modifiers(ctrl, key);
        harness.run_steps(3);
        harness.key_press_modifiers(ctrl, egui::Key::A);
        harness.event(egui::Event::Text(text.into()));
        harness.run_steps(1);
        harness.key_press(egui::Key::Enter);
        harness.run_steps(3);
    }
    let config = &harness.state().settings.config;
    assert_eq!(config.theta_t_deg, 12.5);
    assert_eq!(config.codebook, 64);
    settle(&mut harness);
    assert_eq!(harness.state().current().unwrap().counts.used, 64);
}

/// Points of a colour on the sphere.
fn points_coloured(app: &HandeyeApp, colour: [f32; 4]) -> usize {
    let (points, _) = app.points();
    points.iter().filter(|p| p.colour == colour).count()
}

#[test]
fn the_sphere_rings_the_motions_of_the_chosen_method() {
    let mut harness = harness();
    harness.state_mut().settings.config.codebook = 40;
    settle(&mut harness);
    let ring = [0.90, 0.30, 0.10, 1.0];
    let vq_used = harness.state().results.rows()[&Method::Vq]
        .as_ref()
        .unwrap()
        .selection
        .frames
        .len();
    assert_eq!(points_coloured(harness.state(), ring), vq_used);
    assert_eq!(codebook_entries(harness.state()), 40);
    let legend = |app: &HandeyeApp| -> Vec<String> {
        super::panels::view::legend_entries(app)
            .into_iter()
            .map(|e| e.1)
            .collect()
    };
    let words = legend(harness.state());
    assert!(
        words.contains(&"selected motion (vq)".to_string()),
        "{words:?}"
    );
    assert!(words.contains(&"codebook entry".to_string()), "{words:?}");
    assert!(words.contains(&"x y z: the camera frame's axes".to_string()));
    harness.state_mut().settings.config.select = Method::Temporal;
    settle(&mut harness);
    let app = harness.state();
    let temporal = &app.results.rows()[&Method::Temporal]
        .as_ref()
        .unwrap()
        .selection;
    // Every temporal pair is ringed, those θt rejects too, and no codebook is drawn for it.
    assert!(temporal.frames.len() > 100 && temporal.frames.len() != vq_used);
    assert_eq!(points_coloured(app, ring), temporal.frames.len());
    assert_eq!(codebook_entries(app), 0);
    let words = legend(app);
    assert!(
        words.contains(&"selected motion (temporal)".to_string()),
        "{words:?}"
    );
    assert!(!words.contains(&"codebook entry".to_string()), "{words:?}");
}

#[test]
fn the_coverage_gap_is_pointed_at_on_the_sphere() {
    let mut harness = harness();
    settle(&mut harness);
    // The sample's axes leave a gap of about 60°: it is pointed at, in words, at the direction
    // the coverage report names (on the z ≥ 0 half the sphere shows).
    let app = harness.state();
    let coverage = &app.current().unwrap().coverage;
    let (at, text) = super::panels::view::gap_marker(app).unwrap();
    assert!(coverage.largest_gap_deg > 20.0);
    assert_eq!(
        text,
        format!(
            "rotate about this axis next: no motion within {:.0}°",
            coverage.largest_gap_deg
        )
    );
    let [x, y, z] = coverage.gap_direction;
    let named = glam::Vec3::new(x as f32, y as f32, z as f32).normalize();
    assert!(
        (at.dot(named).abs() - 1.0).abs() < 1e-5 && at.z >= 0.0,
        "{at:?}"
    );
}

#[test]
fn durations_read_as_a_person_says_them() {
    use super::sweep::duration_words;
    assert_eq!(duration_words(0.4), "0 s");
    assert_eq!(duration_words(42.0), "42 s");
    assert_eq!(duration_words(190.0), "3 min 10 s");
    assert_eq!(duration_words(7325.0), "2 h 2 min");
    assert_eq!(duration_words(-5.0), "0 s");
}

#[test]
fn following_growing_files_rereads_complete_lines_and_recomputes() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let sample = concat!(env!("CARGO_MANIFEST_DIR"), "/sample_data/tracker_camera/");
    let full = |name: &str| std::fs::read_to_string(format!("{sample}{name}")).unwrap();
    let (hand_text, eye_text) = (full("hand.csv"), full("eye.csv"));
    let lines = |text: &str| text.lines().map(|l| format!("{l}\n")).collect::<Vec<_>>();
    let (hand_lines, eye_lines) = (lines(&hand_text), lines(&eye_text));
    // The first 40 % of the recording is on disk when following starts.
    let split = |lines: &[String]| lines.len() * 2 / 5;
    let (hand_at, eye_at) = (split(&hand_lines), split(&eye_lines));
    let (hand, eye) = (dir.path().join("hand.csv"), dir.path().join("eye.csv"));
    std::fs::write(&hand, hand_lines[..hand_at].concat()).unwrap();
    std::fs::write(&eye, eye_lines[..eye_at].concat()).unwrap();
    let mut harness = harness();
    harness.state_mut().open_set(&hand, &eye, None);
    harness.state_mut().start_follow();
    settle(&mut harness);
    let frames_before = harness.state().pairing().unwrap().paired;
    let eye_before = harness.state().loaded.eye().stream.poses.len();
    assert_eq!(eye_before, eye_at);
    // A line being written: half of it on disk, no newline yet. It waits.
    let next = &eye_lines[eye_at];
    let (head, tail) = next.split_at(next.len() / 2);
    let append = |path: &std::path::Path, text: &str| {
        let mut file = std::fs::OpenOptions::new().append(true).open(path).unwrap();
        file.write_all(text.as_bytes()).unwrap();
        file.flush().unwrap();
    };
    append(&eye, head);
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(1300) {
        harness.step();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(harness.state().loaded.eye().stream.poses.len(), eye_before);
    assert!(
        harness.state().error().is_none(),
        "{:?}",
        harness.state().error()
    );
    // A writer appends the rest in five pieces while the app follows.
    let writer = {
        let (hand, eye) = (hand.clone(), eye.clone());
        let tail = tail.to_string();
        let hand_rest = hand_lines[hand_at..].to_vec();
        let eye_rest = eye_lines[eye_at + 1..].to_vec();
        std::thread::spawn(move || {
            let append = |path: &std::path::Path, text: &str| {
                let mut file = std::fs::OpenOptions::new().append(true).open(path).unwrap();
                file.write_all(text.as_bytes()).unwrap();
            };
            append(&eye, &tail);
            for k in 0..5 {
                let piece = |rest: &[String]| {
                    let n = rest.len().div_ceil(5);
                    rest[(k * n).min(rest.len())..((k + 1) * n).min(rest.len())].concat()
                };
                append(&hand, &piece(&hand_rest));
                append(&eye, &piece(&eye_rest));
                std::thread::sleep(Duration::from_millis(300));
            }
        })
    };
    let start = Instant::now();
    // Both files, not the eye's alone: a poll can read the hand file just before its last
    // piece lands and the eye file just after.
    let read = |h: &Harness<'static, HandeyeApp>| {
        let loaded = &h.state().loaded;
        (
            loaded.hand().stream.poses.len(),
            loaded.eye().stream.poses.len(),
        )
    };
    while read(&harness) < (hand_lines.len(), eye_lines.len()) {
        harness.step();
        let (hand_read, eye_read) = read(&harness);
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the app read {hand_read} of {} hand poses and {eye_read} of {} eye poses",
            hand_lines.len(),
            eye_lines.len()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    writer.join().unwrap();
    assert_eq!(read(&harness), (hand_lines.len(), eye_lines.len()));
    settle(&mut harness);
    let app = harness.state();
    let frames = app.pairing().unwrap().paired;
    assert!(frames > frames_before * 2, "{frames_before} → {frames}");
    assert_eq!(app.current().unwrap().counts.frames, frames);
    // The window says whether the recording is enough, against the target.
    let (_, words) = super::follow::advice(
        app.current().unwrap(),
        app.unit(),
        &app.follow.as_ref().unwrap().target,
    );
    assert!(
        words.starts_with("keep recording") || words.starts_with("the recording is enough"),
        "{words}"
    );
    harness.get_by_label(&words);
    harness.get_by_label_contains(&format!("following hand.csv and eye.csv: {frames} frames"));
    // An export records exactly the bytes the result came from.
    let out = dir.path().join("followed.json");
    harness.state_mut().export(&out);
    let json = read_json(&out);
    let sha = handeye::input::InputFile::from_bytes(
        handeye::input::InputRole::Eye,
        &eye,
        eye_text.as_bytes(),
    )
    .sha256;
    assert_eq!(json["inputs"][1]["sha256"].as_str(), Some(sha.as_str()));
}

#[test]
fn enough_needs_a_good_verdict_and_x_within_the_target() {
    let mut harness = harness();
    settle(&mut harness);
    let app = harness.state();
    let c = app.current().unwrap();
    let (t, r) = super::follow::determination(c, app.unit()).unwrap();
    assert!(t > 0.0 && r > 0.0);
    let loose = super::follow::Target {
        translation_mm: t * 2.0,
        rotation_deg: r * 2.0,
    };
    let tight = super::follow::Target {
        translation_mm: t / 2.0,
        rotation_deg: r / 2.0,
    };
    let good = c.verdict.as_ref().unwrap().level == handeye::verdict::Level::Good;
    assert!(good, "the sample's verdict is good");
    let (enough, words) = super::follow::advice(c, app.unit(), &loose);
    assert!(
        enough && words.starts_with("the recording is enough"),
        "{words}"
    );
    let (enough, words) = super::follow::advice(c, app.unit(), &tight);
    assert!(!enough && words.starts_with("keep recording"), "{words}");
    // The sample leaves a 59° gap: the advice names the axis to rotate about.
    assert!(words.contains("rotate about ("), "{words}");
}

#[test]
fn a_session_of_other_files_restores_without_pairing_them_with_the_sample() {
    // Files unlike the sample's: opened one by one, the hand file would first have been paired
    // with the sample's eye poses and failed.
    let dir = tempfile::tempdir().unwrap();
    let sample = concat!(env!("CARGO_MANIFEST_DIR"), "/sample_data/tracker_camera/");
    for name in ["hand.csv", "eye.csv"] {
        std::fs::copy(format!("{sample}{name}"), dir.path().join(name)).unwrap();
    }
    let mut first = harness();
    first.state_mut().open_set(
        &dir.path().join("hand.csv"),
        &dir.path().join("eye.csv"),
        None,
    );
    settle(&mut first);
    let session = dir.path().join("tracker.session.json");
    first.state_mut().save_session(&session);
    let x = first.state().current().unwrap().x;
    let mut second = harness();
    settle(&mut second);
    second.state_mut().open_session(&session);
    settle(&mut second);
    let app = second.state();
    assert!(app.error().is_none(), "{:?}", app.error());
    // The session declares the reading detection chose, so the time offset is scanned in that
    // reading rather than in its class's representative: the same minimum to a few
    // microseconds (5 µs here), and X to a micrometre.
    let restored = app.current().unwrap().x;
    let moved = (restored.translation.vector - x.translation.vector).norm();
    let turned = restored.rotation.angle_to(&x.rotation);
    assert!(moved < 1e-5 && turned < 1e-5, "{moved} m, {turned} rad");
}

#[test]
fn a_truth_in_millimetres_is_compared_in_the_recordings_metres() {
    let dir = tempfile::tempdir().unwrap();
    let in_metres = |text: &str| -> String {
        text.lines()
            .map(|line| {
                let fields: Vec<&str> = line.split_whitespace().collect();
                if line.starts_with('#') || fields.len() != 8 {
                    return format!("{line}\n");
                }
                let mut out: Vec<String> = fields.iter().map(|f| f.to_string()).collect();
                for value in out.iter_mut().skip(1).take(3) {
                    *value = format!("{}", value.parse::<f64>().unwrap() / 1000.0);
                }
                out.join(" ") + "\n"
            })
            .collect()
    };
    let (hand, eye, truth) = (
        dir.path().join("hand.tum"),
        dir.path().join("eye.tum"),
        dir.path().join("truth.json"),
    );
    std::fs::write(&hand, in_metres(super::SAMPLE_HAND)).unwrap();
    std::fs::write(&eye, in_metres(super::SAMPLE_EYE)).unwrap();
    std::fs::write(&truth, super::SAMPLE_TRUTH).unwrap();
    let mut harness = harness();
    harness.state_mut().open(InputRole::Hand, &hand);
    harness.state_mut().open(InputRole::Eye, &eye);
    harness.state_mut().open(InputRole::Truth, &truth);
    settle(&mut harness);
    let exported = dir.path().join("app.json");
    harness.state_mut().export(&exported);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&exported).unwrap()).unwrap();
    assert_eq!(json["units"]["translation"], "m", "{}", json["units"]);
    let percent = json["truth_errors"]["translation_percent"]
        .as_f64()
        .unwrap();
    assert!(percent < 2.0, "{}", json["truth_errors"]);
}

/// File ▸ Export X for a robot writes what `calibrate --export` writes: X in metres between the
/// default frames; a file that is not an export of handeye's is kept.
#[test]
fn x_is_exported_for_a_robot_as_the_command_line_writes_it() {
    use handeye::export::Format;
    let dir = tempfile::tempdir().unwrap();
    let mut harness = harness();
    settle(&mut harness);
    let path = dir.path().join("tf.yaml");
    harness.state_mut().export_for(Format::Moveit, &path);
    let app = harness.state();
    assert!(app.error().is_none(), "{:?}", app.error());
    let x = app.current().unwrap().x;
    let metres_per = match app.loaded.recording().and_then(|r| r.units.length) {
        Some("mm") => 1e-3,
        Some("m") => 1.0,
        other => panic!("the sample's unit is {other:?}"),
    };
    let text = std::fs::read_to_string(&path).unwrap();
    let doc = yaml_rust2::YamlLoader::load_from_str(&text)
        .unwrap()
        .remove(0);
    assert_eq!(doc["header"]["frame_id"].as_str(), Some("gripper"));
    assert_eq!(doc["child_frame_id"].as_str(), Some("camera"));
    let t = &doc["transform"]["translation"];
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        let read = t[axis].as_f64().unwrap();
        assert!(
            (read - x.translation.vector[k] * metres_per).abs() < 1e-12,
            "{axis}"
        );
    }
    // The frames typed in the menu, X's own where none is typed; a bad name is said and nothing
    // is written.
    harness.state_mut().settings.robot_frames.parent = " tool0 ".into();
    harness.state_mut().export_for(Format::Urdf, &path);
    let joint = std::fs::read_to_string(&path).unwrap();
    assert!(
        joint.contains("<parent link=\"tool0\"/>") && joint.contains("<child link=\"camera\"/>")
    );
    harness.state_mut().settings.robot_frames.child = "my camera".into();
    harness.state_mut().export_for(Format::Moveit, &path);
    let error = harness.state().error().unwrap().to_string();
    assert!(error.contains("the child frame \"my camera\""), "{error}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), joint);
    harness.state_mut().settings.robot_frames = Default::default();
    // The path prompt offers the format's own file name.
    let purpose = super::prompt::Purpose::ExportFor(Format::Urdf);
    assert!(purpose.writes());
    let prompt = super::prompt::PathPrompt::new(purpose, harness.state());
    assert!(
        prompt.text.ends_with("handeye_joint.urdf"),
        "{}",
        prompt.text
    );
    let notes = dir.path().join("notes.txt");
    std::fs::write(&notes, "mine").unwrap();
    harness.state_mut().export_for(Format::Urdf, &notes);
    let error = harness.state().error().unwrap().to_string();
    assert!(error.contains("notes.txt"), "{error}");
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "mine");
}

/// A session's declared length unit is declared again when the window opens it (and saved with
/// it again); other files opened afterwards have theirs detected.
#[test]
fn a_sessions_declared_unit_is_kept_by_the_window() {
    let dir = tempfile::tempdir().unwrap();
    let mut first = harness();
    open_sample_files(&mut first, dir.path());
    let path = dir.path().join("s.session.json");
    first.state_mut().save_session(&path);
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert!(json["reading"].get("declared_unit").is_none());
    json["reading"]["declared_unit"] = "mm".into();
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    let mut second = harness();
    settle(&mut second);
    second.state_mut().open_session(&path);
    settle(&mut second);
    let app = second.state();
    assert!(app.error().is_none(), "{:?}", app.error());
    assert_eq!(app.declared_unit, Some("mm"));
    let units = app.loaded.recording().unwrap().units;
    assert_eq!(units.source, handeye::recording::UnitSource::Given);
    assert_eq!(units.length, Some("mm"));
    assert_eq!(app.session().reading.declared_unit.as_deref(), Some("mm"));
    let (hand, _) = sample_files(dir.path());
    second.state_mut().open(InputRole::Hand, &hand);
    assert_eq!(second.state().declared_unit, None);
}

/// Steps the UI until the bag picker has its listing (or is gone), or its streams are read.
fn bag_settled(harness: &mut Harness<'_, HandeyeApp>) {
    let start = Instant::now();
    harness.step();
    while harness
        .state()
        .bag_picker
        .as_ref()
        .is_some_and(|p| p.busy())
    {
        harness.step();
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the bag was not read"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    harness.run_steps(2);
}

/// File ▸ Open ROS 2 bag: the picker lists the bag and proposes its robot chain and its pose
/// topic; reading them calibrates in metres with the truth's X, the export names the bag's
/// frames, and a session saved from it reads the same streams again when reopened.
#[test]
fn a_ros2_bag_opens_to_its_picker_and_calibrates_from_the_chosen_streams() {
    let bag =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bags/robot_mcap");
    let mut harness = harness();
    settle(&mut harness);
    // Given as a hand file, a bag opens to its picker too.
    harness.state_mut().open(InputRole::Hand, &bag);
    bag_settled(&mut harness);
    let picker = harness.state().bag_picker.as_ref().unwrap();
    assert_eq!(picker.info().unwrap().messages(), 421);
    assert_eq!(picker.done(), 1.0);
    assert!(picker.hand.tf);
    assert_eq!(
        (picker.hand.parent.as_str(), picker.hand.child.as_str()),
        ("base_link", "tool0")
    );
    assert!(!picker.eye.tf);
    assert_eq!(picker.eye.topic, "/aruco/pose");
    harness.get_by_label("Read and calibrate").click();
    bag_settled(&mut harness);
    settle(&mut harness);
    let app = harness.state();
    assert!(app.bag_picker.is_none());
    assert!(app.error().is_none(), "{:?}", app.error());
    assert_eq!(app.loaded.hand().stream.poses.len(), 60);
    assert_eq!(app.loaded.hand().name, "robot_mcap (tf base_link → tool0)");
    assert_eq!(app.loaded.eye().name, "robot_mcap (topic /aruco/pose)");
    let units = app.loaded.recording().unwrap().units;
    assert_eq!(
        (units.length, units.source),
        (Some("m"), handeye::recording::UnitSource::Given)
    );
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(bag.with_file_name("source/truth.json")).unwrap(),
    )
    .unwrap();
    let x = app.current().unwrap().x.to_homogeneous();
    for r in 0..3 {
        for c in 0..4 {
            let mut want = truth["gripper_from_camera"]["matrix"][r][c]
                .as_f64()
                .unwrap();
            if c == 3 {
                want /= 1000.0;
            }
            assert!((x[(r, c)] - want).abs() < 1e-9, "({r}, {c})");
        }
    }
    // Untyped frame names are the bag's.
    let dir = tempfile::tempdir().unwrap();
    let tf = dir.path().join("tf.sh");
    harness
        .state_mut()
        .export_for(handeye::export::Format::Ros2Static, &tf);
    let command = std::fs::read_to_string(&tf).unwrap();
    assert!(
        command.contains("--frame-id tool0 --child-frame-id camera_optical_frame"),
        "{command}"
    );
    // A session keeps the bag's streams and reads them again.
    let session = dir.path().join("bag.session.json");
    harness.state_mut().save_session(&session);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&session).unwrap()).unwrap();
    assert_eq!(
        saved["reading"]["bag"]["eye"]["topic"], "/aruco/pose",
        "{saved}"
    );
    let mut reopened = super::tests::harness();
    settle(&mut reopened);
    reopened.state_mut().open_session(&session);
    bag_settled(&mut reopened);
    settle(&mut reopened);
    let app = reopened.state();
    assert!(app.error().is_none(), "{:?}", app.error());
    assert_eq!(app.loaded.eye().name, "robot_mcap (topic /aruco/pose)");
    let again = app.current().unwrap().x.to_homogeneous();
    assert!((again - x).abs().max() < 1e-12);
}
