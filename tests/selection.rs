//! Pre-selection and the selection methods: exact counts, each motion used as the method
//! promises, determinism, and agreement with brute force.

use handeye::motion::{Motions, Side, axis_angle};
use handeye::pipeline::{self, Prepared};
use handeye::select::{LbgConfig, Method, Metric, best_pairs, exhaustive, temporal, vq};
use handeye::synth::{SynthConfig, synthesize};
use handeye::{Config, Error};
use nalgebra::{UnitQuaternion, Vector3};

fn motions(frames: usize, seed: u64) -> (handeye::pose::Frames, Motions) {
    let synthetic = synthesize(&SynthConfig {
        frames,
        seed,
        ..SynthConfig::default()
    });
    let all = Motions::all(&synthetic.frames, Side::Eye);
    (synthetic.frames, all)
}

/// The paper's LBG, the reference for the faster training: every stage on every axis, iterated
/// to the full threshold, no summary.
fn papers_lbg() -> LbgConfig {
    LbgConfig {
        coarse_points_per_cell: None,
        coarse_threshold: None,
        summary_bins_per_cell: None,
        ..LbgConfig::default()
    }
}

/// Every `step`-th of `points` is in its nearest cell of `codebook` (exact ties either way).
fn assert_nearest_cells(
    points: &[Vector3<f64>],
    codebook: &handeye::select::Codebook,
    metric: Metric,
    step: usize,
) {
    let size = codebook.vectors.len();
    for (k, p) in points.iter().enumerate().step_by(step) {
        let d = |c: usize| metric.distance(p, &codebook.vectors[c]);
        let nearest = (0..size).map(d).fold(f64::INFINITY, f64::min);
        assert!(
            d(codebook.assignment[k] as usize) <= nearest + 1e-12,
            "{metric:?} axis {k}"
        );
    }
}

#[test]
fn all_relative_motions_are_there_once() {
    let (frames, all) = motions(40, 1);
    assert_eq!(all.len(), 40 * 39 / 2);
    let mut seen = std::collections::HashSet::new();
    for &(i, j) in &all.frames {
        assert!(i < j && j < 40);
        assert!(seen.insert((i, j)));
    }
    // Axis and angle agree with the eye motion rebuilt from the poses.
    let k = 123;
    let (i, j) = all.frames[k];
    let pair = handeye::motion::MotionPair::between(&frames, i as usize, j as usize).unwrap();
    let (axis, angle) = axis_angle(&pair.camera_j_from_camera_i.rotation);
    assert!((all.axes[k] - axis).norm() < 1e-12 && (all.angles[k] - angle).abs() < 1e-12);
}

#[test]
fn preselection_keeps_angles_strictly_inside_the_interval() {
    let degrees = [5.0, 15.0, 15.5, 90.0, 164.5, 165.0, 179.0, 200.0, 350.0];
    let mut set = Motions::default();
    for (k, d) in degrees.iter().enumerate() {
        let rotation = UnitQuaternion::from_scaled_axis(Vector3::x() * f64::to_radians(*d));
        let (axis, angle) = axis_angle(&rotation);
        set.frames.push((0, k as u32 + 1));
        set.axes.push(axis);
        set.angles.push(angle);
        set.angle_gaps.push(0.0);
        set.pitch_gaps.push(0.0);
    }
    let kept = set.preselect(15f64.to_radians());
    let kept_degrees: Vec<i64> = kept
        .angles
        .iter()
        .map(|a| a.to_degrees().round() as i64)
        .collect();
    // 200° is 160° about -x and passes; 350° is 10° about -x and does not.
    assert_eq!(kept_degrees, vec![16, 90, 165, 160]);
    assert_eq!(kept.frames, vec![(0, 3), (0, 4), (0, 5), (0, 8)]);
}

#[test]
fn temporal_uses_consecutive_frames() {
    let selection = temporal(6);
    assert_eq!(
        selection.frames,
        vec![(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]
    );
}

#[test]
fn vq_uses_each_motion_at_most_once_and_at_most_k() {
    let (_, all) = motions(80, 2);
    let candidates = all.preselect(15f64.to_radians());
    for metric in [Metric::Hemisphere, Metric::Axial] {
        for k in [1, 7, 64, 200, 333] {
            let selection = vq(&candidates, k, metric, &LbgConfig::default(), 1);
            assert_eq!(selection.cells.len(), k, "{metric:?}");
            assert!(selection.frames.len() <= k);
            assert!(
                selection.frames.len() >= k * 9 / 10,
                "{metric:?} k {k}: {}",
                selection.frames.len()
            );
            let mut distinct = selection.frames.clone();
            distinct.sort_unstable();
            distinct.dedup();
            assert_eq!(
                distinct.len(),
                selection.frames.len(),
                "{metric:?} k {k}: a motion used twice"
            );
            let sizes: usize = selection.cells.iter().map(|c| c.size).sum();
            assert_eq!(sizes, candidates.len());
            // The chosen motion is the member nearest to the codevector: check against a
            // brute-force partition.
            let points = metric.prepare(&candidates.axes);
            let codevectors: Vec<Vector3<f64>> =
                selection.cells.iter().map(|c| c.codevector).collect();
            let nearest = |p: &Vector3<f64>| {
                (0..codevectors.len())
                    .min_by(|&a, &b| {
                        metric
                            .distance(p, &codevectors[a])
                            .total_cmp(&metric.distance(p, &codevectors[b]))
                    })
                    .unwrap()
            };
            let cell_of: Vec<usize> = points.iter().map(nearest).collect();
            for (c, cell) in selection.cells.iter().enumerate() {
                let members: Vec<usize> = (0..points.len()).filter(|&p| cell_of[p] == c).collect();
                assert_eq!(members.len(), cell.size, "{metric:?} k {k} cell {c}");
                let best = members.iter().copied().min_by(|&a, &b| {
                    metric
                        .distance(&points[a], &cell.codevector)
                        .total_cmp(&metric.distance(&points[b], &cell.codevector))
                });
                // Equal up to rounding: two axes can lie at the same distance.
                let d = |p: Option<usize>| {
                    p.map_or(f64::NAN, |p| metric.distance(&points[p], &cell.codevector))
                };
                assert_eq!(cell.chosen.is_some(), best.is_some());
                assert!(
                    d(cell.chosen) <= d(best) + 1e-15,
                    "{metric:?} k {k} cell {c}: {} vs {}",
                    d(cell.chosen),
                    d(best)
                );
                assert!(cell.chosen.is_none_or(|p| cell_of[p] == c));
            }
            assert!(selection.warnings.is_empty());
        }
    }
}

#[test]
fn vq_is_deterministic_for_a_seed() {
    let (_, all) = motions(60, 4);
    let candidates = all.preselect(15f64.to_radians());
    let a = vq(
        &candidates,
        150,
        Metric::Hemisphere,
        &LbgConfig::default(),
        7,
    );
    let b = vq(
        &candidates,
        150,
        Metric::Hemisphere,
        &LbgConfig::default(),
        7,
    );
    assert_eq!(a.frames, b.frames);
    assert_eq!(a.cells, b.cells);
    let c = vq(
        &candidates,
        150,
        Metric::Hemisphere,
        &LbgConfig::default(),
        8,
    );
    assert_ne!(a.cells, c.cells);
}

#[test]
fn a_codebook_larger_than_the_motions_is_clamped_with_a_warning() {
    let (_, all) = motions(20, 5);
    let candidates = all.preselect(15f64.to_radians());
    let m = candidates.len();
    let selection = vq(
        &candidates,
        m + 1000,
        Metric::Hemisphere,
        &LbgConfig::default(),
        1,
    );
    assert_eq!(selection.cells.len(), m);
    assert_eq!(selection.warnings.len(), 1);
    assert!(
        selection.warnings[0].contains("clamped"),
        "{:?}",
        selection.warnings
    );
}

#[test]
fn exhaustive_keeps_the_best_pairs_of_a_brute_force_ranking() {
    let (_, all) = motions(30, 6);
    let candidates = all.preselect(15f64.to_radians());
    let m = candidates.len();
    let mut ranking = Vec::new();
    for i in 0..m {
        for j in i + 1..m {
            ranking.push((
                (candidates.axes[i].dot(&candidates.axes[j])).abs(),
                i as u32,
                j as u32,
            ));
        }
    }
    ranking.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let best = best_pairs(&candidates, 50);
    assert_eq!(best.len(), 50);
    for (pair, expected) in best.iter().zip(&ranking) {
        assert_eq!((pair.score, pair.first, pair.second), *expected);
    }
}

#[test]
fn exhaustive_uses_both_motions_of_each_pair_with_or_without_duplicates() {
    let (_, all) = motions(50, 7);
    let candidates = all.preselect(15f64.to_radians());
    let selection = exhaustive(&candidates, 100, false);
    assert_eq!(selection.frames.len(), 200);
    let mut distinct = selection.frames.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(distinct.len() < 200, "the best pairs share motions");
    let deduplicated = exhaustive(&candidates, 100, true);
    assert_eq!(deduplicated.frames.len(), distinct.len());
}

#[test]
fn a_threshold_that_removes_every_motion_is_an_error() {
    let synthetic = synthesize(&SynthConfig {
        frames: 30,
        ..SynthConfig::default()
    });
    let config = Config {
        theta_t_deg: 89.9,
        ..Config::default()
    };
    match pipeline::calibrate(&synthetic.frames, &config.checked().unwrap(), None) {
        Err(e @ Error::TooFewMotions { .. }) => assert!(e.to_string().contains("lower θt"), "{e}"),
        other => panic!("{other:?}"),
    }
    // Temporal order has no pre-selection and still runs.
    assert!(
        pipeline::calibrate(
            &synthetic.frames,
            &config.selecting(Method::Temporal).checked().unwrap(),
            None
        )
        .is_ok()
    );
}

#[test]
fn counts_are_reported_per_stage() {
    let synthetic = synthesize(&SynthConfig {
        frames: 50,
        ..SynthConfig::default()
    });
    let config = Config {
        codebook: 100,
        ..Config::default()
    };
    let prepared = Prepared::new(&synthetic.frames, Side::Eye).unwrap();
    let preselected = prepared.motions.preselect(config.theta_t()).len();
    let vq = pipeline::calibrate_prepared(
        &synthetic.frames,
        &prepared,
        &config.checked().unwrap(),
        None,
    )
    .unwrap();
    assert_eq!(vq.counts.frames, 50);
    assert_eq!(vq.counts.relative, 1225);
    assert_eq!(vq.counts.preselected, preselected);
    assert_eq!(vq.counts.used, vq.counts.distinct);
    assert!(vq.counts.used <= 100);
    let all = pipeline::calibrate_prepared(
        &synthetic.frames,
        &prepared,
        &config.selecting(Method::All).checked().unwrap(),
        None,
    )
    .unwrap();
    assert_eq!(all.counts.used, preselected);
    let temporal = pipeline::calibrate(
        &synthetic.frames,
        &config.selecting(Method::Temporal).checked().unwrap(),
        None,
    )
    .unwrap();
    assert_eq!((temporal.counts.relative, temporal.counts.used), (49, 49));
    let exhaustive = pipeline::calibrate(
        &synthetic.frames,
        &config.selecting(Method::Exhaustive).checked().unwrap(),
        None,
    )
    .unwrap();
    assert_eq!(exhaustive.counts.used, 200);
}

/// The fine grid a data set computes once gives the selection binning the axes again gives.
#[test]
fn a_grid_computed_once_selects_as_binning_again_does() {
    use handeye::select::{fine_grid, vq_on_grid};
    let (_, all) = motions(700, 3);
    let candidates = all.preselect(15f64.to_radians());
    // Summarised: more than 512 axes per codevector.
    assert!(candidates.len() > 100 * 512);
    for metric in [Metric::Hemisphere, Metric::Axial] {
        let config = LbgConfig::default();
        let grid = fine_grid(&candidates.axes, metric);
        assert_eq!(grid.len(), candidates.len());
        let (binned, given) = (
            vq(&candidates, 100, metric, &config, 5),
            vq_on_grid(&candidates, Some(&grid), 100, metric, &config, 5),
        );
        assert_eq!(binned.frames, given.frames, "{metric:?}");
        assert_eq!(binned.cell_of, given.cell_of, "{metric:?}");
        // A grid shifted by one bin groups the axes into other blocks and selects
        // differently: the grid given is used, not recomputed.
        let bins = grid.iter().max().map_or(1, |&g| g + 1);
        let shifted: Vec<u32> = grid.iter().map(|&g| (g + 1) % bins).collect();
        let other = vq_on_grid(&candidates, Some(&shifted), 100, metric, &config, 5);
        assert_ne!(other.frames, given.frames, "{metric:?}");
    }
    // Through the pipeline, whose data set keeps the grid of all motions and reads the
    // candidates' bins at their own indices: the selection binning the candidates gives.
    let synthetic = synthesize(&SynthConfig {
        frames: 700,
        seed: 3,
        ..SynthConfig::default()
    });
    let prepared = Prepared::new(&synthetic.frames, Side::Eye).unwrap();
    for metric in [Metric::Hemisphere, Metric::Axial] {
        let mut config = Config {
            codebook: 100,
            metric,
            seed: 5,
            ..Config::default()
        };
        config.consistency.enabled = false;
        let config = config.checked().unwrap();
        for _ in 0..2 {
            let piped =
                pipeline::calibrate_prepared(&synthetic.frames, &prepared, &config, None).unwrap();
            let direct = vq(&candidates, 100, metric, &LbgConfig::default(), 5);
            assert_eq!(piped.selection.frames, direct.frames, "{metric:?}");
        }
    }
}

/// A sweep given the other side's motions computes this side's and bins those.
#[test]
fn a_sweep_given_the_other_sides_motions_selects_as_with_its_own() {
    let synthetic = synthesize(&SynthConfig {
        frames: 700,
        seed: 2,
        ..SynthConfig::default()
    });
    let config = Config {
        codebook: 100,
        ..Config::default()
    }
    .checked()
    .unwrap();
    let sweep = |side| {
        let prepared = Prepared::new(&synthetic.frames, side).unwrap();
        pipeline::sweep_prepared(
            &synthetic.frames,
            &prepared,
            &config,
            &[80, 100],
            &[Metric::Hemisphere, Metric::Axial],
            None,
            |_| true,
        )
        .unwrap()
    };
    let (own, other) = (sweep(Side::Eye), sweep(Side::Hand));
    assert_eq!(own.len(), 4);
    for (a, b) in own.iter().zip(&other) {
        assert_eq!(
            (a.metric, a.codebook, a.used),
            (b.metric, b.codebook, b.used)
        );
        assert_eq!(a.errors, b.errors, "{:?} {}", a.metric, a.codebook);
    }
}

/// The window's rows share their candidates: each the same as calibrating it alone, in the
/// order asked, and no row after `each` says stop.
#[test]
fn methods_calibrated_together_give_what_each_gives_alone() {
    let synthetic = synthesize(&SynthConfig {
        frames: 60,
        seed: 4,
        ..SynthConfig::default()
    });
    let prepared = Prepared::new(&synthetic.frames, Side::Eye).unwrap();
    let config = Config {
        codebook: 80,
        ..Config::default()
    }
    .checked()
    .unwrap();
    let order = [
        Method::Vq,
        Method::Temporal,
        Method::All,
        Method::Exhaustive,
    ];
    let mut rows = Vec::new();
    pipeline::calibrate_methods(
        &synthetic.frames,
        &prepared,
        &config,
        &order,
        Some(&synthetic.x),
        |method, result| {
            rows.push((method, result.unwrap()));
            true
        },
    );
    assert_eq!(rows.iter().map(|r| r.0).collect::<Vec<_>>(), order);
    for (method, together) in &rows {
        let alone = pipeline::calibrate_prepared(
            &synthetic.frames,
            &prepared,
            &config.selecting(*method),
            Some(&synthetic.x),
        )
        .unwrap();
        assert_eq!(together.method, *method);
        assert_eq!(together.x, alone.x, "{method:?}");
        assert_eq!(together.counts, alone.counts, "{method:?}");
        assert_eq!(
            together.selection.frames, alone.selection.frames,
            "{method:?}"
        );
        assert_eq!(together.errors, alone.errors, "{method:?}");
        assert_eq!(together.coverage, alone.coverage, "{method:?}");
    }
    // Stopping after the second row.
    let mut seen = Vec::new();
    pipeline::calibrate_methods(
        &synthetic.frames,
        &prepared,
        &config,
        &order,
        None,
        |m, _| {
            seen.push(m);
            seen.len() < 2
        },
    );
    assert_eq!(seen, [Method::Vq, Method::Temporal]);
    // θt leaving too few motions: every row that selects among them says so.
    let few = synthesize(&SynthConfig {
        frames: 30,
        ..SynthConfig::default()
    });
    let prepared = Prepared::new(&few.frames, Side::Eye).unwrap();
    let strict = config.with(|c| c.theta_t_deg = 89.9).unwrap();
    let mut failed = Vec::new();
    pipeline::calibrate_methods(&few.frames, &prepared, &strict, &order, None, |m, r| {
        if r.is_err() {
            failed.push(m);
        }
        true
    });
    assert_eq!(failed, [Method::Vq, Method::All, Method::Exhaustive]);
}

#[test]
fn coarse_stages_on_a_sample_keep_the_codebook_as_good_as_training_on_all_points() {
    use handeye::select::lbg;
    use rand::SeedableRng;
    for (frames, size, seed) in [(108, 500, 1), (270, 600, 3)] {
        let (_, all) = motions(frames, seed);
        let candidates = all.preselect(15f64.to_radians());
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let points = metric.prepare(&candidates.axes);
            let train = |config: LbgConfig| {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
                lbg(&points, size, metric, &config, &mut rng)
            };
            // The paper's algorithm: every stage on all points, iterated to the threshold.
            let paper = LbgConfig {
                coarse_points_per_cell: None,
                coarse_threshold: None,
                ..LbgConfig::default()
            };
            let (exact, coarse) = (train(paper), train(LbgConfig::default()));
            assert_eq!(coarse.vectors.len(), size);
            // The final partition is still each point's nearest codevector.
            for (k, p) in points.iter().enumerate().step_by(97) {
                let nearest = (0..size)
                    .min_by(|&a, &b| {
                        metric
                            .distance(p, &coarse.vectors[a])
                            .total_cmp(&metric.distance(p, &coarse.vectors[b]))
                    })
                    .unwrap();
                let d = |c: usize| metric.distance(p, &coarse.vectors[c]);
                assert!(d(coarse.assignment[k] as usize) <= d(nearest) + 1e-12);
            }
            // Measured: -9.1% to +1.6% (lower is better).
            let ratio = coarse.mean_distortion() / exact.mean_distortion();
            assert!(
                (0.85..1.06).contains(&ratio),
                "{frames}/{size} {metric:?}: {ratio}"
            );
        }
    }
}

#[test]
fn exhaustive_search_refuses_what_would_take_hours_and_says_what_to_do() {
    let (frames, _) = motions(600, 4);
    let config = Config::default();
    let error = pipeline::calibrate(
        &frames,
        &config.selecting(Method::Exhaustive).checked().unwrap(),
        None,
    )
    .unwrap_err();
    let Error::TooManyPairs {
        motions,
        pairs,
        limit,
    } = &error
    else {
        panic!("{error}")
    };
    assert!(*motions > 100_000 && *pairs > *limit, "{error}");
    assert!(error.to_string().contains("use --select vq"), "{error}");
    // vq on the same data is fine.
    let vq = pipeline::calibrate(&frames, &config.checked().unwrap(), None).unwrap();
    assert_eq!(vq.counts.used, 500);
}

#[test]
fn coarse_stages_stop_at_their_own_threshold_and_never_iterate_longer_than_the_final_one() {
    use handeye::select::lbg;
    use rand::SeedableRng;
    let (_, all) = motions(108, 1);
    let points = Metric::Hemisphere.prepare(&all.preselect(15f64.to_radians()).axes);
    let train = |coarse_threshold| {
        let config = LbgConfig {
            coarse_threshold,
            ..LbgConfig::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        lbg(&points, 500, Metric::Hemisphere, &config, &mut rng)
    };
    let (coarse, full) = (train(Some(0.03)), train(None));
    // Nine splitting stages (1 to 500 codevectors) each iterate at least once; the coarse
    // threshold stops the stages short of the final size earlier, so fewer in all.
    assert!(
        coarse.iterations >= 9 && coarse.iterations < full.iterations,
        "{} coarse against {} full iterations",
        coarse.iterations,
        full.iterations
    );
    // The shortcut costs nothing in quality: the final stage trains on every axis to the final
    // threshold either way, and the codebook's distortion is no more than 1 % above the full
    // training's (it may settle lower, in another local optimum).
    let distortion = |c: &handeye::select::Codebook| c.distortion;
    let (coarse_d, full_d) = (distortion(&coarse), distortion(&full));
    assert!(coarse_d <= 1.01 * full_d, "{coarse_d} against {full_d}");
    // A coarse threshold below the final one changes nothing: the larger of the two applies.
    assert_eq!(train(Some(1e-9)), full);
}

#[test]
fn selected_motions_are_found_by_their_place_among_all_pairs() {
    let (_, motions) = motions(9, 1);
    assert_eq!(Motions::frames_of_all(motions.len()), Some(9));
    for (k, &(i, j)) in motions.frames.iter().enumerate() {
        assert_eq!(Motions::index_in_all(9, i as usize, j as usize), Some(k));
    }
    assert_eq!(Motions::index_in_all(9, 3, 3), None);
    assert_eq!(Motions::index_in_all(9, 3, 9), None);
    assert_eq!(Motions::frames_of_all(35), None);
    assert_eq!(Motions::frames_of_all(0), Some(1));
}

#[test]
fn a_summary_of_a_million_axes_trains_codebooks_as_good_as_the_papers_training_on_every_axis() {
    use handeye::select::lbg;
    use rand::SeedableRng;
    // 1,500 frames: 1.1 million motions, a minute of a 30 Hz camera.
    let (_, all) = motions(1500, 7);
    let candidates = all.preselect(15f64.to_radians());
    assert!(candidates.len() > 900_000);
    let size = 500;
    for metric in [Metric::Hemisphere, Metric::Axial] {
        let points = metric.prepare(&candidates.axes);
        let train = |config: LbgConfig, seed| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            lbg(&points, size, metric, &config, &mut rng)
        };
        let paper = papers_lbg();
        for seed in [1, 2] {
            let (exact, summarised) = (train(paper, seed), train(LbgConfig::default(), seed));
            assert_eq!(summarised.vectors.len(), size);
            assert_eq!(summarised.assignment.len(), points.len());
            // Every axis is in its nearest cell, as after training on the axes.
            assert_nearest_cells(&points, &summarised, metric, 997);
            // Measured: +1.1 % and +0.1 % (hemisphere), +1.1 % and +0.7 % (axial); which bins
            // the axes fall in moves it by about a percent either way.
            let ratio = summarised.mean_distortion() / exact.mean_distortion();
            assert!(
                ratio < 1.02,
                "{metric:?} seed {seed}: the summary's distortion is {ratio:.4} times the paper's"
            );
        }
    }
}

/// A hand-held minute (a 30 Hz camera with 0.5° of noise, tracker poses at 100 Hz, paired at a
/// known offset): the noisy small rotations scatter thinly over the hemisphere beside the dense
/// bundles, and the axes occupy more than twice the finest-grid bins the summary wants (so its
/// partition starts on a coarser grid, which the summary's unit tests check). The codebook is
/// as good as the paper's training on every axis.
#[test]
fn a_hand_held_recordings_summary_trains_codebooks_as_good_as_the_papers() {
    use handeye::select::{fine_grid, lbg};
    use rand::SeedableRng;
    let frames = handeye::synth::hand_held_frames(55.0).unwrap();
    let all = Motions::all(&frames, Side::Eye);
    let candidates = all.preselect(15f64.to_radians());
    assert_eq!(candidates.len(), 1_082_573);
    let (size, metric) = (500, Metric::Hemisphere);
    let points = metric.prepare(&candidates.axes);
    let mut occupied = fine_grid(&points, metric);
    occupied.sort_unstable();
    occupied.dedup();
    let wanted = size * handeye::select::SUMMARY_BINS_PER_CELL;
    assert!(occupied.len() > 2 * wanted, "{} fine bins", occupied.len());
    let train = |config: LbgConfig| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        lbg(&points, size, metric, &config, &mut rng)
    };
    let paper = train(papers_lbg());
    let summarised = train(LbgConfig::default());
    assert_eq!(summarised.assignment.len(), points.len());
    assert_nearest_cells(&points, &summarised, metric, 997);
    // Measured: +0.99 % (seed 1) and -0.39 % (seed 2); from the finest grid's 144,000 bins
    // +0.73 % and -0.29 %.
    let ratio = summarised.mean_distortion() / paper.mean_distortion();
    assert!(
        ratio < 1.02,
        "the summary's distortion is {ratio:.4} times the paper's"
    );
}

/// A recording turning about one axis has axes enough to summarise in too few directions:
/// its final stage trains on a sample of them (on all of them it took 37 passes and 2.1 s at
/// 1,500 frames), and the codebook is still applied to every axis exactly.
#[test]
fn axes_in_too_few_directions_train_on_a_sample_and_every_axis_gets_its_nearest_cell() {
    use handeye::select::lbg;
    use rand::SeedableRng;
    let synthetic = synthesize(&SynthConfig {
        frames: 600,
        seed: 2,
        single_axis: true,
        ..SynthConfig::default()
    });
    let candidates = Motions::all(&synthetic.frames, Side::Eye).preselect(15f64.to_radians());
    let size = 100;
    // Enough to summarise by their count (128 bins per codevector, 4 axes per bin)...
    assert!(LbgConfig::default().summarises(candidates.len(), size));
    assert_eq!(candidates.len(), 140_362);
    // ...but all within a few degrees of the roll axis (their mean, flipped onto z ≥ 0, is
    // nearly a unit vector).
    let flipped = Metric::Hemisphere.prepare(&candidates.axes);
    let mean = flipped.iter().sum::<Vector3<f64>>() / flipped.len() as f64;
    assert!(mean.norm() > 0.99, "mean axis {mean}");
    for metric in [Metric::Hemisphere, Metric::Axial] {
        let points = metric.prepare(&candidates.axes);
        let train = |config: LbgConfig| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
            lbg(&points, size, metric, &config, &mut rng)
        };
        let paper = train(papers_lbg());
        let sampled = train(LbgConfig::default());
        assert_eq!(sampled.vectors.len(), size);
        assert_eq!(sampled.assignment.len(), points.len());
        assert_nearest_cells(&points, &sampled, metric, 97);
        // Every cell with points has its nearest one, a point of the cell at its own
        // distance, and no point of the cell is nearer.
        assert_eq!(sampled.nearest.len(), size);
        for (k, p) in points.iter().enumerate().step_by(97) {
            let cell = sampled.assignment[k] as usize;
            let Some((nearest, d)) = sampled.nearest[cell] else {
                panic!("{metric:?}: cell {cell} holds point {k} but has no nearest point");
            };
            assert_eq!(sampled.assignment[nearest] as usize, cell);
            let own = metric.distance(&points[nearest], &sampled.vectors[cell]);
            assert!((own - d).abs() < 1e-12);
            assert!(d <= metric.distance(p, &sampled.vectors[cell]) + 1e-12);
        }
        // Measured: +4.9 % (hemisphere) and +4.4 % (axial) above the paper's training; the
        // sample costs a few percent of distortion on axes that cannot determine X anyway.
        let ratio = sampled.mean_distortion() / paper.mean_distortion();
        assert!(
            ratio < 1.10,
            "{metric:?}: the sample's distortion is {ratio:.4} times the paper's"
        );
    }
}

/// Candidates read in place among all motions select, pair and report as their copy does:
/// the pipeline no longer copies them.
#[test]
fn motions_picked_in_place_select_as_their_copy() {
    use handeye::coverage::{angle_histogram, coverage_with};
    use handeye::motion::{MotionPair, Picked};
    use handeye::select::vq_on_grid;
    let (frames, all) = motions(120, 4);
    // Every third motion that passes θt, so the picked ones are scattered through all.
    let indices: Vec<usize> = all
        .preselected(15f64.to_radians())
        .into_iter()
        .step_by(3)
        .collect();
    let copy = all.subset(&indices);
    let Some(picked) = Picked::new(&all, &indices) else {
        panic!("indices of these motions are accepted");
    };
    assert_eq!((picked.len(), copy.len()), (indices.len(), indices.len()));
    for metric in [Metric::Hemisphere, Metric::Axial] {
        let config = LbgConfig::default();
        let (a, b) = (
            vq(&copy, 150, metric, &config, 2),
            vq_on_grid(picked, None, 150, metric, &config, 2),
        );
        assert_eq!(a.frames, b.frames, "{metric:?}");
        assert_eq!(a.cell_of, b.cell_of, "{metric:?}");
        assert_eq!(a.cells, b.cells, "{metric:?}");
    }
    assert_eq!(
        exhaustive(&copy, 80, true).frames,
        exhaustive(picked, 80, true).frames
    );
    let selected: Vec<MotionPair> = copy
        .frames
        .iter()
        .take(40)
        .filter_map(|&(i, j)| MotionPair::between(&frames, i as usize, j as usize))
        .collect();
    let (a, b) = (
        coverage_with(
            &copy,
            angle_histogram(&all.angles),
            &selected,
            None,
            Side::Eye,
        ),
        coverage_with(
            picked,
            angle_histogram(&all.angles),
            &selected,
            None,
            Side::Eye,
        ),
    );
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    // Reading through the wrong indices selects differently: the indices are used.
    let shifted: Vec<usize> = indices.iter().map(|&k| k + 1).collect();
    let other = vq_on_grid(
        Picked::new(&all, &shifted).unwrap(),
        None,
        150,
        Metric::Hemisphere,
        &LbgConfig::default(),
        2,
    );
    assert_ne!(
        other.frames,
        vq(&copy, 150, Metric::Hemisphere, &LbgConfig::default(), 2).frames
    );
    // An index past the end is refused: every motion picked is there.
    assert!(Picked::new(&all, &[0, all.len(), 2]).is_none());
    let ends = [2, all.len() - 1];
    let Some(last) = Picked::new(&all, &ends) else {
        panic!("the last motion is there");
    };
    assert_eq!(last.gather(|m| &m.frames, |&f| f), all.subset(&ends).frames);
    assert_eq!(
        (last.frames(1), last.frames(2)),
        (all.frames.last().copied(), None)
    );
}

/// vq reads a million axes in place for its summary, flipping each on the way: the codebook
/// and partition are those of LBG on a flipped copy of them, with and without a summary.
#[test]
fn vq_trains_on_the_axes_in_place_as_on_their_copy() {
    use handeye::select::lbg;
    use rand::SeedableRng;
    let (_, all) = motions(700, 6);
    let candidates = all.preselect(15f64.to_radians());
    for codebook in [100, 500] {
        for metric in [Metric::Hemisphere, Metric::Axial] {
            let config = LbgConfig::default();
            // 100 codevectors summarise these 200,000 axes, 500 do not.
            assert_eq!(
                config.summarises(candidates.len(), codebook),
                codebook == 100
            );
            let selection = vq(&candidates, codebook, metric, &config, 9);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
            let copy = lbg(
                &metric.prepare(&candidates.axes),
                codebook,
                metric,
                &config,
                &mut rng,
            );
            assert_eq!(selection.cell_of, copy.assignment, "{metric:?} {codebook}");
            let vectors: Vec<_> = selection.cells.iter().map(|c| c.codevector).collect();
            assert_eq!(vectors, copy.vectors, "{metric:?} {codebook}");
        }
    }
}
