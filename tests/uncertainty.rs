//! The bootstrap: its 95% intervals contain the true X about 95% of the time, also when
//! neighbouring frames share their errors (blocks of frames are resampled), it is exact on
//! noise-free data, deterministic and stoppable; the final fit makes X a matter of the data, not
//! of the selection's seed.

use handeye::evaluate::EvalConfig;
use handeye::pipeline;
use handeye::pose::Frames;
use handeye::synth::{StreamConfig, SynthConfig, synthesize, synthesize_streams};
use handeye::uncertainty::{Uncertainty, block_length, resample, resample_blocks};
use handeye::{Config, Error};
use nalgebra::Isometry3;
use rand::SeedableRng;

fn config() -> Config {
    Config {
        codebook: 100,
        eval: EvalConfig {
            movements: 10,
            repetitions: 1,
            ..EvalConfig::default()
        },
        ..Config::default()
    }
}

fn estimate_and_intervals(
    frames: &Frames,
    config: &Config,
    resamples: usize,
) -> (Isometry3<f64>, Uncertainty) {
    let x = pipeline::calibrate(frames, &config.checked().unwrap(), None)
        .unwrap()
        .x;
    let u = pipeline::bootstrap(frames, &config.checked().unwrap(), &x, resamples, |_| true)
        .unwrap()
        .unwrap();
    (x, u)
}

/// Fractions of the six components of X whose 95% interval holds the truth, over recordings.
fn coverage(
    recordings: impl Iterator<Item = (Frames, Isometry3<f64>)>,
    config: &Config,
) -> (usize, usize) {
    let (mut inside, mut total) = (0, 0);
    for (frames, truth) in recordings {
        let (x, u) = estimate_and_intervals(&frames, config, 100);
        assert_eq!(u.samples + u.failed, 100);
        inside += u.contains(&x, &truth).iter().filter(|&&hit| hit).count();
        total += 6;
    }
    (inside, total)
}

#[test]
fn ninety_five_percent_intervals_contain_the_truth_about_95_percent_of_the_time() {
    let recordings = (1..=40).map(|seed| {
        let s = synthesize(&SynthConfig {
            frames: 40,
            seed,
            ..SynthConfig::default()
        });
        (s.frames, s.x)
    });
    let (inside, total) = coverage(recordings, &config());
    // Measured: 231 of 240 (96%).
    assert!(
        (90 * total..=99 * total).contains(&(100 * inside)),
        "{inside} of {total}"
    );
}

/// A recording of 40 s at 30 Hz whose eye errors wander with a correlation time of 0.2 s on top
/// of the jitter, as a detector's do while the view changes slowly.
fn correlated(seed: u64) -> handeye::synth::Synthetic {
    synthesize(&SynthConfig {
        frames: 1200,
        seed,
        rate_hz: 30.0,
        eye_rotation_noise_deg: 0.05,
        eye_translation_noise: 0.3,
        eye_wander_rotation_deg: 0.15,
        eye_wander_translation: 1.0,
        wander_time_s: 0.2,
        ..SynthConfig::default()
    })
}

/// X by the final fit from a quick start (Daniilidis on motions across the recording), without
/// the selection: what the bootstrap is about is the fit.
fn quick_estimate(frames: &Frames) -> Isometry3<f64> {
    let n = frames.len();
    let motions: Vec<handeye::motion::MotionPair> = (0..n)
        .step_by(5)
        .flat_map(|i| [n / 10, n / 4, n / 2].map(|span| (i, i + span)))
        .filter_map(|(i, j)| handeye::motion::MotionPair::between(frames, i, j))
        .collect();
    let start = handeye::solve::solve(handeye::solve::Solver::Daniilidis, &motions).unwrap();
    handeye::solve::frames::fit_frames(frames, &start)
        .unwrap()
        .x
}

#[test]
fn intervals_hold_the_truth_when_neighbouring_frames_share_their_errors() {
    use rayon::prelude::*;
    let config = config();
    let hits: Vec<usize> = (1..=100u64)
        .into_par_iter()
        .map(|seed| {
            let s = correlated(seed);
            let x = quick_estimate(&s.frames);
            let u = pipeline::bootstrap(&s.frames, &config.checked().unwrap(), &x, 200, |_| true)
                .unwrap()
                .unwrap();
            u.contains(&x, &s.x).iter().filter(|&&hit| hit).count()
        })
        .collect();
    let (inside, total) = (hits.iter().sum::<usize>(), 6 * hits.len());
    // 200 resamples, as the app and the README suggest (percentiles of 100 are a little
    // narrow). Measured: 547 of 600 (91%). One frame at a time, see below.
    assert!(
        (90 * total..=99 * total).contains(&(100 * inside)),
        "{inside} of {total}"
    );
}

#[test]
fn resampling_single_frames_of_correlated_errors_would_be_overconfident() {
    // The same fit, resampled frame by frame: the intervals are far too narrow.
    let (mut inside, mut total) = (0, 0);
    for seed in 1..=20 {
        let s = correlated(seed);
        let x = quick_estimate(&s.frames);
        let fit = handeye::solve::frames::fit_frames(&s.frames, &x).unwrap();
        let solutions: Vec<Isometry3<f64>> = (0..100)
            .map(|k| {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(k);
                let drawn = resample(&s.frames, &mut rng);
                handeye::solve::frames::refit(&drawn, &fit).unwrap()
            })
            .collect();
        let u = handeye::uncertainty::summarize(&fit.x, &solutions, 0, 1);
        inside += u.contains(&fit.x, &s.x).iter().filter(|&&hit| hit).count();
        total += 6;
    }
    // Measured: 45%.
    assert!(100 * inside < 70 * total, "{inside} of {total}");
}

#[test]
fn blocks_are_as_long_as_the_errors_stay_correlated() {
    for seed in 1..=3 {
        let white = synthesize(&SynthConfig {
            frames: 300,
            seed,
            ..SynthConfig::default()
        });
        // Six times an integrated autocorrelation time of one frame.
        assert!(block_length(&white.frames, &white.x) <= 9, "seed {seed}");
        // An autoregressive error with a correlation of 0.846 from frame to frame has an
        // integrated autocorrelation time of 12 frames.
        let s = correlated(seed);
        let block = block_length(&s.frames, &s.x);
        assert!((45..=110).contains(&block), "seed {seed}: {block}");
    }
}

#[test]
fn the_halves_of_a_long_real_like_recording_agree_and_the_seed_hardly_matters() {
    // 40 s of a tracker at 100 Hz and a camera at 30 Hz with 0.5° and 3 mm of jitter, a
    // wandering error and 3% of failed detections.
    let streams = synthesize_streams(
        &SynthConfig {
            seed: 1,
            outlier_fraction: 0.03,
            ..SynthConfig::hand_held()
        },
        &StreamConfig {
            duration_s: 40.0,
            gaps: 4,
            ..StreamConfig::default()
        },
    );
    let config = Config {
        codebook: 300,
        ..config()
    };
    let (pairing, _) = handeye::timing::pair(&streams.hand, &streams.eye, &config).unwrap();
    let frames = &pairing.frames;
    let n = frames.len();
    assert!(n > 1000, "{n}");
    let half = |range: std::ops::Range<usize>| Frames {
        base_from_gripper: frames.base_from_gripper[range.clone()].to_vec(),
        camera_from_target: frames.camera_from_target[range.clone()].to_vec(),
        times: frames.times.as_ref().map(|t| t[range].to_vec()),
    };
    let (x1, u1) = estimate_and_intervals(&half(0..n / 2), &config, 100);
    let (x2, u2) = estimate_and_intervals(&half(n / 2..n), &config, 100);
    // Intervals that overlap on every component, translation and rotation (the rotation
    // intervals are about each estimate, so the other's deviation is compared). Measured over
    // seeds 1 to 20 of this recording: the halves agree on all six components in 18 (seeds 10
    // and 11 each miss on one, by under a fifth of an interval), and the 95% intervals of the
    // halves hold the truth in 217 of 240 components (90%).
    let deviation = handeye::uncertainty::rotation_deviation_deg(&x1, &x2);
    for k in 0..3 {
        let (a, b) = (&u1.translation[k], &u2.translation[k]);
        assert!(
            a.low <= b.high && b.low <= a.high,
            "translation {k}: {a:?} {b:?}"
        );
        let (a, b) = (&u1.rotation_deg[k], &u2.rotation_deg[k]);
        let shifted = (b.low + deviation[k], b.high + deviation[k]);
        assert!(
            a.low <= shifted.1 && shifted.0 <= a.high,
            "rotation {k}: {a:?} {b:?} {deviation}"
        );
    }
    // Over ten seeds of the selection, X moves by far less than the intervals are wide.
    let (x, u) = estimate_and_intervals(frames, &config, 100);
    let seeds: Vec<Isometry3<f64>> = (1..=10)
        .map(|seed| {
            let c = Config {
                seed,
                ..config.clone()
            };
            pipeline::calibrate(frames, &c.checked().unwrap(), None)
                .unwrap()
                .x
        })
        .collect();
    let std = |values: Vec<f64>| {
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (values.len() - 1) as f64).sqrt()
    };
    for k in 0..3 {
        let spread = std(seeds.iter().map(|s| s.translation.vector[k]).collect());
        let width = u.translation[k].high - u.translation[k].low;
        assert!(
            spread < 0.25 * width,
            "translation {k}: {spread} against {width}"
        );
        let spread = std(seeds
            .iter()
            .map(|s| handeye::uncertainty::rotation_deviation_deg(&x, s)[k])
            .collect());
        let width = u.rotation_deg[k].high - u.rotation_deg[k].low;
        assert!(
            spread < 0.25 * width,
            "rotation {k}: {spread} against {width}"
        );
    }
}

#[test]
fn noise_free_data_give_intervals_of_zero_width_at_the_truth() {
    let synthetic = synthesize(&SynthConfig {
        frames: 30,
        seed: 4,
        eye_rotation_noise_deg: 0.0,
        eye_translation_noise: 0.0,
        ..SynthConfig::default()
    });
    let (_, u) = estimate_and_intervals(&synthetic.frames, &config(), 20);
    let truth = synthetic.x.translation.vector;
    for (k, interval) in u.translation.iter().enumerate() {
        assert!(interval.std < 1e-7, "{interval:?}");
        assert!((interval.low - truth[k]).abs() < 1e-7 && (interval.high - truth[k]).abs() < 1e-7);
    }
    for interval in &u.rotation_deg {
        assert!(interval.std < 1e-7 && interval.low.abs() < 1e-7 && interval.high.abs() < 1e-7);
    }
}

#[test]
fn the_bootstrap_is_deterministic_reports_progress_and_stops_when_asked() {
    let synthetic = synthesize(&SynthConfig {
        frames: 30,
        ..SynthConfig::default()
    });
    let config = config();
    let x = pipeline::calibrate(&synthetic.frames, &config.checked().unwrap(), None)
        .unwrap()
        .x;
    let run = |progress: &mut dyn FnMut(usize) -> bool| {
        pipeline::bootstrap(
            &synthetic.frames,
            &config.checked().unwrap(),
            &x,
            20,
            progress,
        )
        .unwrap()
    };
    let mut seen = Vec::new();
    let first = run(&mut |done| {
        seen.push(done);
        true
    });
    // Reported between batches: more than once, always more, ending with every resample.
    assert!(
        seen.len() > 1 && seen.windows(2).all(|w| w[0] < w[1]),
        "{seen:?}"
    );
    assert_eq!(seen.last(), Some(&20));
    assert_eq!(first, run(&mut |_| true));
    // Told to stop at the first report: no result.
    assert!(run(&mut |_| false).is_none());
    // Another seed draws other resamples.
    let other = Config {
        seed: 2,
        ..config.clone()
    };
    let second = pipeline::bootstrap(&synthetic.frames, &other.checked().unwrap(), &x, 20, |_| {
        true
    })
    .unwrap()
    .unwrap();
    assert_ne!(first.unwrap(), second);
}

#[test]
fn resampling_draws_n_frames_with_replacement_in_order() {
    let synthetic = synthesize(&SynthConfig {
        frames: 50,
        ..SynthConfig::default()
    });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let drawn = resample(&synthetic.frames, &mut rng);
    assert_eq!(drawn.len(), 50);
    let times = drawn.times.unwrap();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    let mut distinct = times.clone();
    distinct.dedup();
    // Drawing 50 of 50 with replacement leaves about 63% distinct.
    assert!((20..50).contains(&distinct.len()), "{}", distinct.len());
    // Each drawn frame is one of the originals, hand and eye together.
    let original = synthetic.frames.times.unwrap();
    for (k, t) in times.iter().enumerate() {
        let i = original.iter().position(|o| o == t).unwrap();
        assert_eq!(
            drawn.camera_from_target[k],
            synthetic.frames.camera_from_target[i]
        );
        assert_eq!(
            drawn.base_from_gripper[k],
            synthetic.frames.base_from_gripper[i]
        );
    }
}

#[test]
fn blocks_are_runs_of_consecutive_frames() {
    let synthetic = synthesize(&SynthConfig {
        frames: 95,
        ..SynthConfig::default()
    });
    let original = synthetic.frames.times.clone().unwrap();
    let index = |t: f64| original.iter().position(|o| *o == t).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let drawn = resample_blocks(&synthetic.frames, 10, &mut rng);
    assert_eq!(drawn.len(), 95);
    let indices: Vec<usize> = drawn.times.unwrap().into_iter().map(index).collect();
    // Ten blocks of ten, cut to 95: within a block each frame follows the one before it,
    // wrapping around at the end of the recording.
    for block in indices.chunks(10) {
        for pair in block.windows(2) {
            assert_eq!(pair[1], (pair[0] + 1) % 95, "{block:?}");
        }
    }
}

#[test]
fn one_resample_is_refused() {
    let config = Config {
        bootstrap: 1,
        ..Config::default()
    };
    let error = config.validate().unwrap_err();
    assert!(matches!(error, Error::InvalidParameter(_)));
    assert!(error.to_string().contains("--bootstrap"), "{error}");
}

/// A few resamples far off inflate the standard deviation far past what the percentile
/// interval says: counted, and said in the summary, so that ± and [low, high] do not seem to
/// contradict each other (the robot arm turning about one axis: ±0.15 m against an interval
/// 0.02 m wide, from 3 of 200 resamples).
#[test]
fn far_resamples_are_counted_and_said() {
    use handeye::uncertainty::summarize;
    use nalgebra::{Translation3, UnitQuaternion};
    let estimate = Isometry3::identity();
    let near = |k: usize| {
        // Spread evenly over ±1 mm, as the bulk of the resamples.
        let t = (k as f64 / 196.0 - 0.5) * 2e-3;
        Isometry3::from_parts(Translation3::new(t, 0.0, 0.0), UnitQuaternion::identity())
    };
    let mut solutions: Vec<Isometry3<f64>> = (0..197).map(near).collect();
    let clean = summarize(&estimate, &solutions, 0, 1);
    assert!(clean.translation.iter().all(|i| i.far == 0));
    assert!(handeye::report::far_resamples(&clean).is_none());
    assert!(handeye::report::few_resamples(&clean).is_none());
    // Two resamples gave "95% intervals" that were only their range, without a word.
    for n in [2, handeye::report::FEW_RESAMPLES - 1] {
        let few = summarize(&estimate, &solutions[..n], 0, 1);
        let line = handeye::report::few_resamples(&few).expect("too few");
        assert!(
            line.starts_with(&format!("{n} resamples are too few")),
            "{line}"
        );
        let summary = handeye::report::uncertainty_summary(&few, &estimate, "mm");
        assert!(summary.contains(&line), "{summary}");
    }
    let enough = summarize(
        &estimate,
        &solutions[..handeye::report::FEW_RESAMPLES],
        0,
        1,
    );
    assert!(handeye::report::few_resamples(&enough).is_none());
    for far in [0.5, -0.7, 0.9] {
        solutions.push(Isometry3::from_parts(
            Translation3::new(far, 0.0, 0.0),
            UnitQuaternion::identity(),
        ));
    }
    let u = summarize(&estimate, &solutions, 0, 1);
    let x = &u.translation[0];
    assert_eq!(x.far, 3);
    assert!(x.std > 20.0 * (x.high - x.low), "{x:?}");
    assert_eq!(u.translation[1].far, 0);
    let line = handeye::report::far_resamples(&u).unwrap();
    assert!(
        line.starts_with("on the worst axis 3 of 200 resamples lie more than"),
        "{line}"
    );
    // Resamples alike but for rounding are not far from each other.
    let alike: Vec<Isometry3<f64>> = (0..200)
        .map(|k| {
            let t = 0.1 + if k % 50 == 0 { 1e-15 } else { 0.0 };
            Isometry3::from_parts(Translation3::new(t, 0.0, 0.0), UnitQuaternion::identity())
        })
        .collect();
    assert_eq!(summarize(&estimate, &alike, 0, 1).translation[0].far, 0);
    let summary = handeye::report::uncertainty_summary(&u, &estimate, "m");
    assert!(summary.contains(&format!("  ! {line}")), "{summary}");
}
