//! The bootstrap: its 95% intervals contain the true X about 95% of the time, it is exact on
//! noise-free data, deterministic, and stoppable.

use handeye::evaluate::EvalConfig;
use handeye::pipeline;
use handeye::select::Method;
use handeye::synth::{SynthConfig, synthesize};
use handeye::uncertainty::resample;
use handeye::{Config, Error};
use rand::SeedableRng;

fn config() -> Config {
    Config {
        codebook: 100,
        refine: true,
        eval: EvalConfig {
            movements: 10,
            repetitions: 1,
            ..EvalConfig::default()
        },
        ..Config::default()
    }
}

#[test]
fn ninety_five_percent_intervals_contain_the_truth_about_95_percent_of_the_time() {
    let config = config();
    let (mut inside, mut total) = ([0usize; 6], 0usize);
    for seed in 1..=40 {
        let synthetic = synthesize(&SynthConfig {
            frames: 40,
            seed,
            ..SynthConfig::default()
        });
        let estimate = pipeline::calibrate(&synthetic.frames, &config, Method::Vq, None)
            .unwrap()
            .x;
        let uncertainty = pipeline::bootstrap(
            &synthetic.frames,
            &config,
            Method::Vq,
            &estimate,
            100,
            |_| true,
        )
        .unwrap()
        .unwrap();
        assert_eq!(uncertainty.samples + uncertainty.failed, 100);
        let hits = uncertainty.contains(&estimate, &synthetic.x);
        for (count, hit) in inside.iter_mut().zip(hits) {
            *count += usize::from(hit);
        }
        total += 1;
    }
    // Measured: 226 of 240 (94%), per component 34 to 39 of 40; without --refine 213 (89%).
    let all: usize = inside.iter().sum();
    assert!(all * 100 >= 85 * 6 * total, "{inside:?} of {total}");
    assert!(inside.iter().all(|&k| k * 100 >= 80 * total), "{inside:?}");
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
    let config = config();
    let estimate = pipeline::calibrate(&synthetic.frames, &config, Method::Vq, None)
        .unwrap()
        .x;
    let u = pipeline::bootstrap(
        &synthetic.frames,
        &config,
        Method::Vq,
        &estimate,
        20,
        |_| true,
    )
    .unwrap()
    .unwrap();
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
    let x = pipeline::calibrate(&synthetic.frames, &config, Method::Vq, None)
        .unwrap()
        .x;
    let run = |progress: &mut dyn FnMut(usize) -> bool| {
        pipeline::bootstrap(&synthetic.frames, &config, Method::Vq, &x, 20, progress).unwrap()
    };
    let mut seen = Vec::new();
    let first = run(&mut |done| {
        seen.push(done);
        true
    });
    assert_eq!(seen, vec![8, 16, 20]);
    assert_eq!(first, run(&mut |_| true));
    assert!(run(&mut |done| done < 8).is_none());
    // Another seed draws other resamples.
    let other = Config {
        seed: 2,
        ..config.clone()
    };
    let second = pipeline::bootstrap(&synthetic.frames, &other, Method::Vq, &x, 20, |_| true)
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
fn one_resample_is_refused() {
    let config = Config {
        bootstrap: 1,
        ..Config::default()
    };
    let error = config.validate().unwrap_err();
    assert!(matches!(error, Error::InvalidParameter(_)));
    assert!(error.to_string().contains("--bootstrap"), "{error}");
}
