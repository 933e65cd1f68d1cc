//! Benchmarks of the whole `calibrate` pipeline at the paper's sizes, and of its stages.
//!
//! `cargo bench` prints medians; docs/PERFORMANCE.md records them next to the paper's figures.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use handeye::Config;
use handeye::evaluate::{EvalConfig, motion_errors};
use handeye::motion::{Motions, Side};
use handeye::pipeline::calibrate;
use handeye::select::{LbgConfig, Method, Metric, vq};
use handeye::synth::{SynthConfig, synthesize};

// The binary's allocator, so that the benchmarks time what the command and the app run.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn frames(n: usize, seed: u64) -> handeye::pose::Frames {
    synthesize(&SynthConfig {
        frames: n,
        seed,
        ..SynthConfig::default()
    })
    .frames
}

/// The whole pipeline as `handeye calibrate` runs it: motions, pre-selection, selection,
/// solving and the Table 1 evaluation (100 × 100 movements).
fn end_to_end(c: &mut Criterion) {
    let mut group = c.benchmark_group("calibrate");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(8));
    for (n, codebook, seed) in [(108, 500, 1), (190, 1100, 2), (270, 600, 3)] {
        let frames = frames(n, seed);
        let config = Config {
            codebook,
            ..Config::default()
        };
        group.bench_function(format!("vq {n} frames codebook {codebook}"), |b| {
            b.iter(|| calibrate(black_box(&frames), &config.checked().unwrap(), None).map(|r| r.x))
        });
    }
    let frames = frames(270, 3);
    let config = Config {
        codebook: 600,
        ..Config::default()
    };
    group.sample_size(10);
    group.bench_function("exhaustive 270 frames 600 pairs", |b| {
        b.iter(|| {
            calibrate(
                black_box(&frames),
                &config.selecting(Method::Exhaustive).checked().unwrap(),
                None,
            )
            .map(|r| r.x)
        })
    });
    group.finish();
}

/// Long recordings (issue "Speed and scale"): 2,000 and 5,000 frames, vq with codebook 1,000,
/// end to end. Peak memory is measured with `/usr/bin/time -v handeye calibrate` (see
/// docs/PERFORMANCE.md); criterion measures time only.
fn scale(c: &mut Criterion) {
    // `cargo test --all-targets` runs every benchmark once in a debug build; at these sizes that
    // is a minute and 2 GB for nothing, so the group runs only under `cargo bench`.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let mut group = c.benchmark_group("scale");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(30));
    for (n, seed) in [(2000, 4), (5000, 5)] {
        let frames = frames(n, seed);
        let config = Config {
            codebook: 1000,
            ..Config::default()
        };
        group.bench_function(format!("vq {n} frames codebook 1000"), |b| {
            b.iter(|| calibrate(black_box(&frames), &config.checked().unwrap(), None).map(|r| r.x))
        });
    }
    group.finish();
}

/// The stages on their own, to see where the time goes.
fn stages(c: &mut Criterion) {
    let mut group = c.benchmark_group("stages 270 frames");
    group.sample_size(20);
    let frames = frames(270, 3);
    group.bench_function("all relative motions", |b| {
        b.iter(|| Motions::all(black_box(&frames), Side::Eye))
    });
    let candidates = Motions::all(&frames, Side::Eye).preselect(15f64.to_radians());
    for metric in [Metric::Hemisphere, Metric::Axial] {
        group.bench_function(format!("vq selection codebook 600 {metric:?}"), |b| {
            b.iter(|| {
                vq(
                    black_box(&candidates),
                    600,
                    metric,
                    &LbgConfig::default(),
                    1,
                )
            })
        });
    }
    let x = synthesize(&SynthConfig {
        frames: 270,
        seed: 3,
        ..SynthConfig::default()
    })
    .x;
    group.bench_function("Table 1 evaluation 100 x 100", |b| {
        b.iter(|| motion_errors(black_box(&frames), &x, &EvalConfig::default()))
    });
    group.finish();
}

/// The final fit over every frame (on by default after selection): at the paper's largest size
/// and at a minute of a 30 Hz camera, from the X that vq gives, with the jitter and wandering
/// error of a real detector.
fn final_fit(c: &mut Criterion) {
    let mut group = c.benchmark_group("final fit");
    group.sample_size(20);
    for n in [270, 1_500] {
        let s = synthesize(&SynthConfig {
            frames: n,
            seed: 3,
            rate_hz: 30.0,
            eye_rotation_noise_deg: 0.5,
            eye_translation_noise: 3.0,
            eye_wander_rotation_deg: 0.2,
            eye_wander_translation: 1.0,
            wander_time_s: 0.2,
            outlier_fraction: 0.03,
            ..SynthConfig::default()
        });
        let config = Config {
            codebook: 500,
            frame_fit: false,
            ..Config::default()
        };
        let Ok(start) = calibrate(&s.frames, &config.checked().unwrap(), None) else {
            continue;
        };
        group.bench_function(format!("fit {n} frames"), |b| {
            b.iter(|| handeye::solve::frames::fit_frames(black_box(&s.frames), &start.x))
        });
        if let Some(fit) = handeye::solve::frames::fit_frames(&s.frames, &start.x) {
            group.bench_function(format!("bootstrap refit {n} frames"), |b| {
                b.iter(|| handeye::solve::frames::refit(black_box(&s.frames), &fit))
            });
        }
    }
    group.finish();
}

/// Issue 18's first target: a recomputation after a θt or codebook change, the motions already
/// computed, as the app's worker runs it (pre-selection, consistency filter, selection, solve,
/// the final fit, Table 1's evaluation); 1,500 frames with codebook 500 (synthetic, and a
/// hand-held real-like minute whose noisy axes scatter over more directions), and the paper's 270
/// with 600.
fn recompute(c: &mut Criterion) {
    let mut group = c.benchmark_group("recompute");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(10));
    let cases = [(270, 600, 3), (1500, 500, 7)]
        .map(|(n, codebook, seed)| (format!("{n} frames"), codebook, Some(frames(n, seed))));
    // A hand-held minute as `handeye synth --real-like --duration 55` writes it (a tracker at
    // 100 Hz, a camera at 30 Hz 0.12 s behind, four gaps, the detector's wandering error and 2 %
    // outliers), paired at the known offset: 1,530 frames.
    let real_like = (
        "real-like 1530 frames".to_string(),
        500,
        handeye::synth::hand_held_frames(55.0).ok(),
    );
    for (name, codebook, frames) in cases.into_iter().chain([real_like]) {
        let Some(frames) = frames else {
            eprintln!("recompute/vq {name}: the recording could not be paired; skipped");
            continue;
        };
        let Ok(prepared) = handeye::pipeline::Prepared::new(&frames, Side::Eye) else {
            continue;
        };
        let Ok(config) = Config {
            codebook,
            ..Config::default()
        }
        .checked() else {
            continue;
        };
        group.bench_function(format!("vq {name} codebook {codebook}"), |b| {
            b.iter(|| {
                handeye::pipeline::calibrate_prepared(black_box(&frames), &prepared, &config, None)
                    .map(|r| r.x)
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    // Plots would need fonts that a bare machine lacks; the numbers are what matter.
    config = Criterion::default().without_plots();
    targets = end_to_end, stages, scale, final_fit, recompute
}
criterion_main!(benches);
