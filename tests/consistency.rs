//! The consistency filter: hand and eye rotation angles and screw pitches agree whatever X is,
//! so motions touching a corrupted pose are found before X is known.

use handeye::Config;
use handeye::consistency::{self, ConsistencyConfig, Reason};
use handeye::evaluate::EvalConfig;
use handeye::motion::{Motions, Side};
use handeye::pipeline::{self, Prepared};
use handeye::synth::{SynthConfig, synthesize};

fn quick() -> EvalConfig {
    EvalConfig {
        repetitions: 5,
        ..EvalConfig::default()
    }
}

#[test]
fn the_invariants_vanish_on_noise_free_data_whatever_x_is() {
    for seed in 1..=3 {
        let synthetic = synthesize(&SynthConfig {
            frames: 40,
            seed,
            eye_rotation_noise_deg: 0.0,
            eye_translation_noise: 0.0,
            ..SynthConfig::default()
        });
        let motions = Motions::all(&synthetic.frames, Side::Eye);
        assert_eq!(motions.len(), 40 * 39 / 2);
        let worst_angle = motions.angle_gaps.iter().fold(0f32, |a, &b| a.max(b));
        let worst_pitch = motions.pitch_gaps.iter().fold(0f32, |a, &b| a.max(b));
        assert!(worst_angle < 1e-6, "seed {seed}: angle gap {worst_angle}");
        // Pitches are some hundred mm at most; f32 keeps about 1e-5 of that.
        assert!(worst_pitch < 1e-3, "seed {seed}: pitch gap {worst_pitch}");
    }
}

#[test]
fn clean_recordings_lose_no_motion() {
    for (frames, seed) in [(108, 1), (190, 2), (270, 3)] {
        let synthetic = synthesize(&SynthConfig {
            frames,
            seed,
            ..SynthConfig::default()
        });
        let config = Config {
            eval: quick(),
            ..Config::default()
        };
        let result =
            pipeline::calibrate(&synthetic.frames, &config.checked().unwrap(), None).unwrap();
        let report = result.consistency.unwrap();
        assert_eq!(report.rejected(), 0, "{frames} frames: {report:?}");
        assert_eq!(report.examined, result.counts.preselected);
        assert_eq!(result.counts.inconsistent, 0);
        // 0.1° of rotation noise per axis on each eye pose: the automatic angle tolerance is
        // a fraction of a degree, the pitch tolerance a few mm.
        assert!(
            (0.4..1.2).contains(&report.angle_tolerance_deg),
            "{report:?}"
        );
        assert!((1.0..8.0).contains(&report.pitch_tolerance), "{report:?}");
    }
}

#[test]
fn motions_through_a_corrupted_pose_are_rejected_and_the_rest_kept() {
    let synthetic = synthesize(&SynthConfig {
        frames: 108,
        outlier_fraction: 0.05,
        ..SynthConfig::default()
    });
    assert_eq!(synthetic.corrupted.len(), 5);
    let prepared = Prepared::new(&synthetic.frames, Side::Eye).unwrap();
    let candidates = prepared.motions.preselect(15f64.to_radians());
    let report = consistency::tolerances(
        &candidates,
        &ConsistencyConfig::default(),
        prepared.translation_scale,
    );
    let (mut bad, mut bad_rejected, mut good, mut good_rejected) = (0, 0, 0, 0);
    for k in 0..candidates.len() {
        let (i, j) = candidates.frames[k];
        let touches = synthetic.corrupted.contains(&(i as usize))
            || synthetic.corrupted.contains(&(j as usize));
        let rejected = report.judge(&candidates, k).is_some();
        if touches {
            bad += 1;
            bad_rejected += usize::from(rejected);
        } else {
            good += 1;
            good_rejected += usize::from(rejected);
        }
    }
    // A 5° rotation and 30 mm shift of one pose changes the angle or the pitch of nearly every
    // motion through it; the few it misses are those where the change happens to lie across
    // the rotation axis.
    assert!(
        bad_rejected as f64 > 0.8 * bad as f64,
        "{bad_rejected} of {bad}"
    );
    assert_eq!(good_rejected, 0, "of {good} clean motions");

    let (kept, filtered) = consistency::filter(candidates.clone(), report);
    assert_eq!(filtered.rejected(), bad_rejected);
    assert_eq!(kept.len(), candidates.len() - bad_rejected);

    // Judged in place among all motions, as the pipeline does: the same motions stay, in
    // order, with the same counts.
    let preselected = prepared.motions.preselected(15f64.to_radians());
    let verdicts: Vec<Option<Reason>> = preselected
        .iter()
        .map(|&k| report.judge(&prepared.motions, k))
        .collect();
    let passing: Vec<usize> = preselected
        .iter()
        .zip(&verdicts)
        .filter(|(_, v)| v.is_none())
        .map(|(&k, _)| k)
        .collect();
    let count = |reason| verdicts.iter().filter(|&&v| v == Some(reason)).count();
    let mut in_place = preselected.clone();
    let report_in_place = consistency::judge_in_place(&prepared.motions, &mut in_place, report);
    assert_eq!(in_place, passing);
    assert_eq!(in_place.capacity(), in_place.len(), "the rest given back");
    assert_eq!(report_in_place.rejected(), bad_rejected);
    assert!(count(Reason::Angle) > 0, "both kinds are counted apart");
    assert_eq!(
        (
            report_in_place.rejected_angle,
            report_in_place.rejected_pitch
        ),
        (count(Reason::Angle), count(Reason::Pitch))
    );
    assert_eq!(prepared.motions.subset(&in_place), kept);
}

#[test]
fn fixed_tolerances_reject_exactly_the_motions_beyond_them() {
    let synthetic = synthesize(&SynthConfig {
        frames: 60,
        ..SynthConfig::default()
    });
    let motions = Motions::all(&synthetic.frames, Side::Eye).preselect(0.2);
    let config = ConsistencyConfig {
        enabled: true,
        max_angle_gap_deg: Some(0.2),
        max_pitch_gap: Some(1.0),
    };
    let angle_beyond = motions
        .angle_gaps
        .iter()
        .filter(|&&g| f64::from(g).to_degrees() > 0.2)
        .count();
    let pitch_only = (0..motions.len())
        .filter(|&k| {
            f64::from(motions.angle_gaps[k]).to_degrees() <= 0.2
                && f64::from(motions.pitch_gaps[k]) > 1.0
        })
        .count();
    let tolerances = consistency::tolerances(&motions, &config, 400.0);
    let (kept, report) = consistency::filter(motions.clone(), tolerances);
    assert!(!report.automatic);
    assert!(angle_beyond > 0 && pitch_only > 0);
    assert_eq!(report.rejected_angle, angle_beyond);
    assert_eq!(report.rejected_pitch, pitch_only);
    assert_eq!(kept.len(), motions.len() - angle_beyond - pitch_only);
    for k in 0..kept.len() {
        assert_eq!(report.judge(&kept, k), None);
    }
    let first_angle = (0..motions.len())
        .find(|&k| f64::from(motions.angle_gaps[k]).to_degrees() > 0.2)
        .unwrap();
    assert_eq!(report.judge(&motions, first_angle), Some(Reason::Angle));
}

#[test]
fn the_filter_rescues_recordings_with_five_percent_bad_eye_poses() {
    let synthetic = |seed, outlier_fraction| {
        synthesize(&SynthConfig {
            frames: 108,
            seed,
            outlier_fraction,
            ..SynthConfig::default()
        })
    };
    let on = Config {
        eval: quick(),
        ..Config::default()
    };
    let off = Config {
        consistency: ConsistencyConfig {
            enabled: false,
            ..ConsistencyConfig::default()
        },
        ..on.clone()
    };
    // Mean errors over a few recordings: one clean recording can be lucky by a factor of five.
    let seeds = 1..=5u64;
    let (mut clean, mut filtered, mut unfiltered) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    for seed in seeds.clone() {
        let (good, bad) = (synthetic(seed, 0.0), synthetic(seed, 0.05));
        let truth = good.x;
        let error = |frames, config: &Config| {
            // The selection's X: the final fit over every frame is robust by itself and would
            // hide what the filter does.
            let e = pipeline::calibrate(frames, &config.checked().unwrap(), Some(&truth))
                .unwrap()
                .selected
                .truth
                .unwrap();
            [e.translation_abs, e.rotation_angle_deg]
        };
        for (sum, e) in [
            (&mut clean, error(&good.frames, &off)),
            (&mut filtered, error(&bad.frames, &on)),
            (&mut unfiltered, error(&bad.frames, &off)),
        ] {
            sum[0] += e[0];
            sum[1] += e[1];
        }
    }
    // Measured (sums over the seeds): clean 1.95 mm and 0.20°, filtered 1.1× and 1.7× those,
    // unfiltered 4.1× and 6.8×.
    for k in 0..2 {
        assert!(
            filtered[k] < 2.0 * clean[k],
            "{filtered:?} vs clean {clean:?}"
        );
        assert!(
            unfiltered[k] > 3.0 * clean[k],
            "{unfiltered:?} vs clean {clean:?}"
        );
    }
}

#[test]
fn fixed_tolerances_must_be_positive() {
    let config = Config {
        consistency: ConsistencyConfig {
            max_angle_gap_deg: Some(0.0),
            ..ConsistencyConfig::default()
        },
        ..Config::default()
    };
    let error = config.validate().unwrap_err().to_string();
    assert!(error.contains("--max-angle-gap"), "{error}");
}
