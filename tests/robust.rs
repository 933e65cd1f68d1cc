//! Robust estimation (RANSAC) and nonlinear refinement (Levenberg-Marquardt): bad poses do not
//! spoil X, and refinement never raises the cost and lowers the error on average.

use handeye::consistency::ConsistencyConfig;
use handeye::evaluate::EvalConfig;
use handeye::motion::MotionPair;
use handeye::pipeline::{self, Calibration};
use handeye::solve::refine::{cost, refine, scales};
use handeye::solve::robust::RobustConfig;
use handeye::solve::{Solver, solve};
use handeye::synth::{SynthConfig, Synthetic, synthesize};
use handeye::{Config, Error};

fn quick() -> Config {
    Config {
        eval: EvalConfig {
            movements: 10,
            repetitions: 2,
            ..EvalConfig::default()
        },
        ..Config::default()
    }
}

fn without_filter(config: Config) -> Config {
    Config {
        consistency: ConsistencyConfig {
            enabled: false,
            ..ConsistencyConfig::default()
        },
        ..config
    }
}

fn robust(config: Config) -> Config {
    Config {
        robust: RobustConfig {
            enabled: true,
            ..RobustConfig::default()
        },
        ..config
    }
}

fn recording(seed: u64, outlier_fraction: f64) -> Synthetic {
    synthesize(&SynthConfig {
        frames: 108,
        seed,
        outlier_fraction,
        ..SynthConfig::default()
    })
}

fn run(synthetic: &Synthetic, config: &Config) -> Calibration {
    pipeline::calibrate(
        &synthetic.frames,
        &config.checked().unwrap(),
        Some(&synthetic.x),
    )
    .unwrap()
}

#[test]
fn ransac_keeps_x_within_twice_the_clean_error_with_five_percent_bad_eye_poses() {
    // Mean errors over the seeds: one clean run can be lucky by a factor of two.
    let (mut clean_sum, mut robust_sum, mut plain_sum) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    let seeds = 1..=5;
    for seed in seeds.clone() {
        let (clean, dirty) = (recording(seed, 0.0), recording(seed, 0.05));
        // The consistency filter would catch these poses too; switched off, RANSAC alone has
        // to.
        let plain = without_filter(quick());
        // The selections' X: the final fit over every frame is robust by itself and would hide
        // what RANSAC does.
        let clean_error = run(&clean, &plain).selected.truth.unwrap();
        let plain_error = run(&dirty, &plain).selected.truth.unwrap();
        let result = run(&dirty, &robust(plain));
        let robust_error = result.selected.truth.unwrap();
        let label = format!("seed {seed}: clean {clean_error:?}, robust {robust_error:?}");
        for (sum, e) in [
            (&mut clean_sum, clean_error),
            (&mut robust_sum, robust_error),
            (&mut plain_sum, plain_error),
        ] {
            sum[0] += e.rotation_angle_deg;
            sum[1] += e.translation_abs;
        }
        // Each seed on its own: RANSAC within 3× of the clean error, the plain solver worse.
        assert!(
            robust_error.rotation_angle_deg < 3.0 * clean_error.rotation_angle_deg,
            "{label}"
        );
        assert!(
            robust_error.translation_abs < 3.0 * clean_error.translation_abs,
            "{label}"
        );
        assert!(
            plain_error.translation_abs > 2.0 * clean_error.translation_abs
                && plain_error.rotation_angle_deg > 2.0 * clean_error.rotation_angle_deg,
            "{label}, plain {plain_error:?}"
        );
        eprintln!(
            "seed {seed}: rotation clean {:.4}° plain {:.4}° robust {:.4}°; translation clean \
             {:.3} plain {:.3} robust {:.3}",
            clean_error.rotation_angle_deg,
            plain_error.rotation_angle_deg,
            robust_error.rotation_angle_deg,
            clean_error.translation_abs,
            plain_error.translation_abs,
            robust_error.translation_abs
        );

        // The outliers are the motions through the corrupted poses.
        let report = result.robust.unwrap();
        let bad = |&(i, j): &(u32, u32)| {
            dirty.corrupted.contains(&(i as usize)) || dirty.corrupted.contains(&(j as usize))
        };
        let selected_bad = result.selection.frames.iter().filter(|f| bad(f)).count();
        let rejected_bad = report.outliers.iter().filter(|f| bad(f)).count();
        assert_eq!(report.motions, result.selection.frames.len());
        assert_eq!(report.inliers + report.outliers.len(), report.motions);
        assert!(
            rejected_bad as f64 >= 0.9 * selected_bad as f64,
            "seed {seed}: {rejected_bad} of {selected_bad} bad motions rejected"
        );
        // 4σ thresholds on two residual kinds lose about 1% of the good motions.
        let rejected_good = report.outliers.len() - rejected_bad;
        assert!(
            rejected_good * 50 < report.motions,
            "seed {seed}: {rejected_good} good motions rejected"
        );
    }
    // Measured (means over seeds 1-5): RANSAC 0.92× the clean rotation error and 0.84× its
    // translation error; the plain solver 6.8× and 4.1×.
    assert!(
        robust_sum[0] < 2.0 * clean_sum[0],
        "{robust_sum:?} vs {clean_sum:?}"
    );
    assert!(
        robust_sum[1] < 2.0 * clean_sum[1],
        "{robust_sum:?} vs {clean_sum:?}"
    );
    assert!(
        plain_sum[0] > 5.0 * clean_sum[0],
        "{plain_sum:?} vs {clean_sum:?}"
    );
    assert!(
        plain_sum[1] > 3.0 * clean_sum[1],
        "{plain_sum:?} vs {clean_sum:?}"
    );
}

#[test]
fn ransac_recovers_x_exactly_from_noise_free_data() {
    let synthetic = synthesize(&SynthConfig {
        frames: 50,
        seed: 7,
        eye_rotation_noise_deg: 0.0,
        eye_translation_noise: 0.0,
        ..SynthConfig::default()
    });
    for solver in Solver::ALL {
        let config = robust(Config {
            solver,
            codebook: 100,
            ..quick()
        });
        let result = run(&synthetic, &config);
        let error = result.truth.unwrap();
        assert!(error.rotation_angle_deg.to_radians() < 1e-9, "{solver:?}");
        assert!(error.translation_abs < 1e-7, "{solver:?}: {error:?}");
        assert!(result.robust.unwrap().inliers >= 2);
    }
}

#[test]
fn fixed_thresholds_are_used_as_given() {
    let synthetic = recording(2, 0.05);
    let config = robust(without_filter(quick()));
    let config = Config {
        robust: RobustConfig {
            rotation_threshold_deg: Some(0.75),
            translation_threshold: Some(5.0),
            ..config.robust
        },
        ..config
    };
    let result = run(&synthetic, &config);
    let report = result.robust.unwrap();
    assert_eq!(report.rotation_threshold_deg, 0.75);
    assert_eq!(report.translation_threshold, 5.0);
    // Inliers are judged against the fit before the last one, so they lie within the
    // thresholds of the final X up to how far that last fit moved.
    let inliers: Vec<MotionPair> = result
        .selection
        .frames
        .iter()
        .filter(|f| !report.outliers.contains(f))
        .filter_map(|&(i, j)| MotionPair::between(&synthetic.frames, i as usize, j as usize))
        .collect();
    assert_eq!(inliers.len(), report.inliers);
    for m in &inliers {
        let (r, t) = handeye::solve::refine::residuals(m, &result.x);
        assert!(r.norm().to_degrees() < 1.2 * 0.75, "{m:?}");
        assert!(t.norm() < 1.2 * 5.0, "{m:?}");
    }
}

#[test]
fn ransac_on_a_single_axis_recording_says_why_it_fails() {
    let synthetic = synthesize(&SynthConfig {
        frames: 60,
        single_axis: true,
        ..SynthConfig::default()
    });
    let error = pipeline::calibrate(&synthetic.frames, &robust(quick()).checked().unwrap(), None)
        .unwrap_err();
    assert!(matches!(error, Error::Degenerate(_)), "{error}");
    assert!(error.to_string().contains("RANSAC"), "{error}");
}

/// The motions vq selects on a noisy recording, and the true X.
fn selected(seed: u64) -> (Vec<MotionPair>, nalgebra::Isometry3<f64>) {
    let synthetic = synthesize(&SynthConfig {
        frames: 60,
        seed,
        hand_rotation_noise_deg: 0.05,
        hand_translation_noise: 0.2,
        ..SynthConfig::default()
    });
    let config = Config {
        codebook: 200,
        ..quick()
    };
    let result = pipeline::calibrate(&synthetic.frames, &config.checked().unwrap(), None).unwrap();
    let motions = result
        .selection
        .frames
        .iter()
        .filter_map(|&(i, j)| MotionPair::between(&synthetic.frames, i as usize, j as usize))
        .collect();
    (motions, synthetic.x)
}

#[test]
fn refinement_never_raises_the_cost_and_reaches_the_same_optimum_from_every_solver() {
    let seeds = 1..=20;
    let mut means = Vec::new();
    for solver in Solver::ALL {
        let (mut before, mut after) = ([0.0; 2], [0.0; 2]);
        for seed in seeds.clone() {
            let (motions, truth) = selected(seed);
            let linear = solve(solver, &motions).unwrap();
            let (refined, report) = refine(&motions, &linear);
            let weights = scales(&motions, &linear);
            let (c0, c1) = (
                cost(&motions, &linear, &weights),
                cost(&motions, &refined, &weights),
            );
            assert!(c1 <= c0, "{solver:?} seed {seed}: {c0} → {c1}");
            assert_eq!(report.cost_before, c0);
            assert!((report.cost_after - c1).abs() <= 1e-9 * c0);
            for (sum, x) in [(&mut before, linear), (&mut after, refined)] {
                sum[0] += x.rotation.angle_to(&truth.rotation).to_degrees();
                sum[1] += (x.translation.vector - truth.translation.vector).norm();
            }
        }
        means.push((solver, before.map(|s| s / 20.0), after.map(|s| s / 20.0)));
    }
    // Measured over these seeds (mean rotation and translation errors): every solver starts
    // at 0.061–0.065° and 0.54–0.57 mm (Daniilidis among them since its system is built in
    // the motions' own length unit) and ends at 0.058° and 0.52 mm: the same optimum, a little
    // better or worse against the truth than the start (a lower cost need not mean a smaller
    // error).
    let Some(&(_, _, last)) = means.iter().find(|(s, ..)| *s == Solver::Daniilidis) else {
        panic!("Daniilidis is one of the solvers");
    };
    for (solver, before, after) in &means {
        for k in 0..2 {
            assert!(
                (after[k] - last[k]).abs() <= 0.01 * last[k],
                "{solver:?} ends at {after:?}, Daniilidis at {last:?}"
            );
            assert!(
                after[k] < 1.1 * before[k],
                "{solver:?}: {before:?} → {after:?}"
            );
        }
    }
}

#[test]
fn refinement_keeps_an_exact_solution_exact() {
    let synthetic = synthesize(&SynthConfig {
        frames: 40,
        seed: 3,
        eye_rotation_noise_deg: 0.0,
        eye_translation_noise: 0.0,
        ..SynthConfig::default()
    });
    let config = Config {
        refine: true,
        codebook: 100,
        ..quick()
    };
    let result = run(&synthetic, &config);
    let error = result.truth.unwrap();
    assert!(error.rotation_angle_deg.to_radians() < 1e-9, "{error:?}");
    assert!(error.translation_abs < 1e-7, "{error:?}");
    let report = result.refinement.unwrap();
    assert!(report.cost_after <= report.cost_before);
}

#[test]
fn the_pipeline_refines_the_ransac_inliers() {
    let synthetic = recording(1, 0.05);
    let config = Config {
        refine: true,
        ..robust(without_filter(quick()))
    };
    let result = run(&synthetic, &config);
    let robust = result.robust.unwrap();
    let refinement = result.refinement.unwrap();
    // The cost at the start is 6 per motion by construction of the scales: the inliers only.
    assert!((refinement.cost_before - 6.0 * robust.inliers as f64).abs() < 1e-6);
    assert!(result.truth.unwrap().rotation_angle_deg < 0.1);
}
