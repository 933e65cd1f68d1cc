//! The paper's pipeline end to end: relative motions → pre-selection → selection → solver →
//! evaluation, for one method or for all rows of Table 1.

use std::borrow::Cow;
use std::sync::OnceLock;
use std::time::Instant;

use nalgebra::Isometry3;
use rayon::prelude::*;
use serde::Serialize;

use crate::config::{Checked, Config};
use crate::consistency::{self, Consistency};
use crate::coverage::{Coverage, angle_histogram, coverage_with};
use crate::error::{Error, Result};
use crate::evaluate::{MotionErrors, TruthErrors, motion_errors, motion_errors_each, truth_errors};
use crate::motion::{MotionPair, Motions, Picked};
use crate::pose::Frames;
use crate::select::{self, Method, Selection};
use crate::solve::frames::FrameFit;
use crate::solve::refine::{self, Refinement};
use crate::solve::robust::{self, Robust};
use crate::solve::solve_with_values;
use crate::uncertainty::{self, Uncertainty};

/// Exhaustive search scores about 10⁹ pairs a second on two cores: beyond this it refuses
/// (about 400 frames at θt = 15°) rather than run for minutes or hours.
pub const MAX_EXHAUSTIVE_PAIRS: f64 = 5e9;

/// How many motions each stage had.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Counts {
    /// Frames (paired poses).
    pub frames: usize,
    /// Relative motions considered: N(N-1)/2, or N-1 for temporal order.
    pub relative: usize,
    /// Motions left after pre-selection by angle (temporal order has none).
    pub preselected: usize,
    /// Of those, motions the consistency filter rejected.
    pub inconsistent: usize,
    /// Equations given to the solver (exhaustive search may repeat a motion).
    pub used: usize,
    /// Distinct motions among those.
    pub distinct: usize,
}

/// A recording this small is thinned too much when θt drops more than [`THINNED`] of its
/// motions: too few remain to average the noise (on 10 poses, θt = 15° dropped 20 of 45 and X
/// fell outside OpenCV's test bound; with θt = 0 it passed).
const SMALL_RECORDING: usize = 30;
const THINNED: f64 = 0.3;

impl Counts {
    /// What to say when θt thinned a small recording much, naming θt.
    pub fn thinned_small(&self) -> Option<String> {
        let dropped = self.relative.checked_sub(self.preselected)?;
        (self.frames <= SMALL_RECORDING
            && self.relative > 0
            && dropped as f64 > THINNED * self.relative as f64)
            .then(|| {
                format!(
                    "θt dropped {dropped} of the {} motions of this small recording: lower θt \
                     (0 keeps all), or record more poses",
                    self.relative
                )
            })
    }
}

/// One X with its errors.
#[derive(Debug, Clone, Serialize)]
pub struct Solution {
    /// The transform.
    #[serde(skip)]
    pub x: Isometry3<f64>,
    /// Table 1 errors of the predicted eye motions.
    pub errors: MotionErrors,
    /// Errors against the ground truth, when one was given.
    #[serde(rename = "truth_errors", skip_serializing_if = "Option::is_none")]
    pub truth: Option<TruthErrors>,
}

/// The outcome of one calibration.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The method that chose the motions.
    pub method: Method,
    /// X: `gripper_from_camera` (eye-in-hand) or `base_from_camera` (eye-to-hand), after the
    /// final fit over every frame when it ran.
    pub x: Isometry3<f64>,
    /// The X the selected motions give before the final fit, with its errors: what Table 1 and
    /// the codebook sweep compare (the paper's comparison of selections; the final fit brings
    /// every selection to nearly the same X). The same as `x` without the final fit.
    pub selected: Solution,
    /// Motion counts per stage.
    pub counts: Counts,
    /// What selection chose.
    pub selection: Selection,
    /// Table 1 errors of the predicted eye motions.
    pub errors: MotionErrors,
    /// Errors against the ground truth, when one was given.
    pub truth: Option<TruthErrors>,
    /// Whether the motions excite X enough.
    pub coverage: Coverage,
    /// The consistency filter's tolerances and rejections, when it ran.
    pub consistency: Option<Consistency>,
    /// What RANSAC found, with `--robust`.
    pub robust: Option<Robust>,
    /// What refinement did, with `--refine`.
    pub refinement: Option<Refinement>,
    /// What the final fit over every frame did, when it ran.
    pub frame_fit: Option<FrameFit>,
    /// Standard deviations and 95% intervals of X, when the bootstrap ran.
    pub uncertainty: Option<Uncertainty>,
    /// How far X can be trusted, once judged against its recording
    /// ([`crate::verdict::judge`]).
    pub verdict: Option<crate::verdict::Verdict>,
    /// Wall time of motions, pre-selection, selection and solving (not the evaluation).
    pub seconds: f64,
    /// Things the user should know.
    pub warnings: Vec<String>,
}

/// Relative motions of a data set, computed once and reused while parameters change.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// All N(N-1)/2 motions with the axes of `config.axes`.
    pub motions: Motions,
    /// Whose axes these are.
    pub side: crate::motion::Side,
    /// The median distance of the camera from the pattern: the length scale of the data, for
    /// tolerances that must not depend on the unit.
    pub translation_scale: f64,
    /// Each motion's bin on vq's finest summary grid, per metric (hemisphere, axial): made
    /// when vq first needs it, then reused by every θt, codebook size and sweep point.
    grids: [OnceLock<Vec<u32>>; 2],
    /// The coverage report's histogram of all motions' rotation angles, made when first asked
    /// for: it depends on the data set alone (a pass over 1.17 M angles, about 2 ms of every
    /// recompute at 1,500 frames before).
    angle_histogram: OnceLock<[usize; 12]>,
}

/// The most frames whose N(N-1)/2 relative motions are computed: 8,000 frames are 32 million
/// motions, about 4.6 GB. Beyond it the machine would swap or be killed, so the user is asked
/// to thin the recording (`--every K`) instead.
pub const MAX_FRAMES: usize = 8_000;

impl Prepared {
    /// Computes all relative motions of the frames, refusing more than [`MAX_FRAMES`].
    pub fn new(frames: &Frames, side: crate::motion::Side) -> Result<Prepared> {
        if frames.len() > MAX_FRAMES {
            return Err(Error::TooManyFrames {
                frames: frames.len(),
                limit: MAX_FRAMES,
            });
        }
        Ok(Prepared {
            motions: Motions::all(frames, side),
            side,
            translation_scale: translation_scale(frames),
            grids: Default::default(),
            angle_histogram: OnceLock::new(),
        })
    }

    /// The histogram of all motions' rotation angles in the coverage report
    /// ([`crate::coverage::angle_histogram`]), computed once: of the motions as [`Prepared::new`]
    /// made them (like the grids, it is not made again if `motions` is changed afterwards).
    pub fn angle_histogram(&self) -> [usize; 12] {
        *self
            .angle_histogram
            .get_or_init(|| crate::coverage::angle_histogram(&self.motions.angles))
    }

    /// The fine grid's bin of each of `candidates` for `metric`: what [`select::vq_on_grid`]
    /// takes. Only candidates of these very motions are read from the grid (at their own
    /// index); for candidates of other motions, `None`, and the summary bins them afresh.
    fn grid_of(&self, candidates: Picked, metric: select::Metric) -> Option<Vec<u32>> {
        let (all, indices) = candidates.parts();
        if !std::ptr::eq(all, &self.motions) {
            return None;
        }
        let slot = match metric {
            select::Metric::Hemisphere => &self.grids[0],
            select::Metric::Axial => &self.grids[1],
        };
        let grid = slot.get_or_init(|| select::fine_grid(&self.motions.axes, metric));
        // Each candidate's bin is at its own index.
        match indices {
            // The grid holds a bin for each of these motions' axes.
            None => grid.get(..candidates.len()).map(<[u32]>::to_vec),
            // `Picked::new` checked every index against these motions' axes.
            Some(indices) => Some(
                indices
                    .par_iter()
                    .with_min_len(16_384)
                    .map(|&k| grid.get(k).copied().unwrap_or(0))
                    .collect(),
            ),
        }
    }
}

/// The median distance of the camera from the pattern.
fn translation_scale(frames: &Frames) -> f64 {
    let mut distances: Vec<f64> = frames
        .camera_from_target
        .iter()
        .map(|p| p.translation.vector.norm())
        .collect();
    let middle = distances.len() / 2;
    if distances.is_empty() {
        1.0
    } else {
        *distances
            .select_nth_unstable_by(middle, |a, b| a.total_cmp(b))
            .1
    }
}

/// Runs the configuration's method (`config.select`) on the frames, timing it from the
/// relative motions on, as the paper does.
pub fn calibrate(
    frames: &Frames,
    config: &Checked,
    truth: Option<&Isometry3<f64>>,
) -> Result<Calibration> {
    // On a worker of rayon's pool, so that the pipeline's many short parallel steps do not
    // each hand their work over from this thread and sleep until it is done (see `lbg`).
    rayon::scope(|_| calibrate_timed(frames, None, config, truth, Instant::now()))
}

/// [`calibrate`] reusing already computed motions; `seconds` then excludes computing them.
pub fn calibrate_prepared(
    frames: &Frames,
    prepared: &Prepared,
    config: &Checked,
    truth: Option<&Isometry3<f64>>,
) -> Result<Calibration> {
    rayon::scope(|_| calibrate_timed(frames, Some(prepared), config, truth, Instant::now()))
}

/// [`calibrate_prepared`] for each of `methods` in turn, computing the candidates
/// (pre-selection and the consistency filter, which the methods other than temporal order
/// share) once: the window's table fills four rows per change of θt, and at 1,500 frames each
/// row computed them again. `each` gets every result as it is done and returns whether to go
/// on. A row's `seconds` then excludes candidates computed for an earlier row.
pub fn calibrate_methods(
    frames: &Frames,
    prepared: &Prepared,
    config: &Checked,
    methods: &[Method],
    truth: Option<&Isometry3<f64>>,
    mut each: impl FnMut(Method, Result<Calibration>) -> bool,
) {
    let mut shared: Option<(Option<Cow<Prepared>>, Candidates)> = None;
    for &method in methods {
        let start = Instant::now();
        let config = config.selecting(method);
        // On a worker of rayon's pool, as `calibrate` runs; `each` runs outside it.
        let result = rayon::scope(|_| {
            if method == Method::Temporal {
                return calibrate_timed(frames, Some(prepared), &config, truth, start);
            }
            // A failure (too few motions at this θt) is every such row's: computed again for
            // each, as it is quick.
            if shared.is_none() {
                // Made as for vq when vq is among the rows, so that they carry its grid
                // whichever row comes first.
                let vq = methods.contains(&Method::Vq);
                let first = if vq {
                    config.selecting(Method::Vq)
                } else {
                    config.clone()
                };
                shared = prepare(frames, Some(prepared), &first).ok();
            }
            match &shared {
                Some((all, candidates)) => {
                    let source = all.as_deref().unwrap_or(prepared);
                    calibrate_on(frames, Some(source), candidates, &config, truth, start)
                }
                None => calibrate_timed(frames, Some(prepared), &config, truth, start),
            }
        });
        if !each(method, result) {
            return;
        }
    }
}

/// The motions `config.select` chooses from, and all motions: `prepared` when it holds the
/// axes of `config.axes`, computed afresh when it holds the other side's (the axes changed
/// since) or is missing. Temporal order selects from the consecutive motions alone: it takes
/// `prepared` as it is, for the coverage report's angles of all motions, and computes none.
fn prepare<'a>(
    frames: &Frames,
    prepared: Option<&'a Prepared>,
    config: &Config,
) -> Result<(Option<Cow<'a, Prepared>>, Candidates)> {
    let prepared = match prepared {
        _ if config.select == Method::Temporal => prepared.map(Cow::Borrowed),
        Some(prepared) if prepared.side == config.axes => Some(Cow::Borrowed(prepared)),
        _ => Some(Cow::Owned(Prepared::new(frames, config.axes)?)),
    };
    let candidates = candidates(frames, prepared.as_deref(), config)?;
    Ok((prepared, candidates))
}

/// Everything up to X: what the evaluation and the bootstrap build on.
struct Fit {
    x: Isometry3<f64>,
    counts: Counts,
    selection: Selection,
    /// Motions the final solve used.
    motions: Vec<MotionPair>,
    consistency: Option<Consistency>,
    robust: Option<Robust>,
    refinement: Option<Refinement>,
    frame_fit: Option<FrameFit>,
    /// The selection's X (after RANSAC and refinement, before the final fit over all frames).
    selected_x: Isometry3<f64>,
    /// The singular values of Daniilidis' system of `motions`, when the final solve built it.
    system_values: Option<Vec<f64>>,
}

/// The motions selection chooses from, which depend on θt, the axes and the consistency
/// filter but not on the selection's own parameters: a sweep over codebook sizes computes them
/// once and lends them to every point.
struct Candidates {
    /// Motions left after pre-selection and the consistency filter (temporal: consecutive).
    pool: Pool,
    /// Frames, relative, pre-selected and inconsistent counts.
    counts: Counts,
    /// The filter's report, when it ran.
    consistency: Option<Consistency>,
    /// Noise estimates of the invariants, for RANSAC's thresholds.
    noise: Consistency,
    /// The motions' bins on vq's finest grid for one metric ([`Prepared`]'s, kept for vq).
    grid: Option<(select::Metric, Vec<u32>)>,
}

/// Which motions the candidates are.
enum Pool {
    /// Temporal order's consecutive motions, made for it.
    Consecutive(Motions),
    /// The indices of the prepared motions that stay: read in place, not copied.
    Kept(Vec<usize>),
}

impl Candidates {
    /// The candidates as motions: kept ones read in `all`, the prepared motions they were
    /// kept from (an error without them, or when they are not those motions).
    fn picked<'a>(&'a self, all: Option<&'a Motions>) -> Result<Picked<'a>> {
        match (&self.pool, all) {
            (Pool::Consecutive(motions), _) => Ok(motions.into()),
            (Pool::Kept(indices), Some(all)) => Picked::new(all, indices).ok_or_else(|| {
                Error::InvalidParameter(
                    "the candidates index motions that are not the ones given".into(),
                )
            }),
            (Pool::Kept(_), None) => Err(Error::InvalidParameter(
                "the candidates need the motions they were kept from".into(),
            )),
        }
    }

    fn len(&self) -> usize {
        match &self.pool {
            Pool::Consecutive(motions) => motions.len(),
            Pool::Kept(indices) => indices.len(),
        }
    }
}

/// Pre-selection and the consistency filter (temporal order: the consecutive motions).
/// `prepared` must hold the axes of `config.axes` unless the method is temporal.
fn candidates(frames: &Frames, prepared: Option<&Prepared>, config: &Config) -> Result<Candidates> {
    let mut counts = Counts {
        frames: frames.len(),
        ..Counts::default()
    };
    let prepared = match (config.select, prepared) {
        (Method::Temporal, _) => {
            let consecutive = Motions::consecutive(frames, config.axes);
            counts.relative = consecutive.len();
            counts.preselected = counts.relative;
            let noise = consistency::tolerances(
                &consecutive,
                &config.consistency,
                translation_scale(frames),
            );
            return Ok(Candidates {
                pool: Pool::Consecutive(consecutive),
                counts,
                consistency: None,
                noise,
                grid: None,
            });
        }
        (_, Some(prepared)) => prepared,
        (_, None) => {
            return Err(Error::InvalidParameter(
                "relative motions are needed for this method".into(),
            ));
        }
    };
    // Indices until the end: the motions that stay are read through them, never copied.
    let mut preselected = prepared.motions.preselected(config.theta_t());
    counts.relative = prepared.motions.len();
    counts.preselected = preselected.len();
    let noise = consistency::tolerances_at(
        &prepared.motions,
        Some(&preselected),
        &config.consistency,
        prepared.translation_scale,
    );
    let (kept, report) = if config.consistency.enabled {
        // The indices that pass stay where they were: no second vector of them.
        let filtered = consistency::judge_in_place(&prepared.motions, &mut preselected, noise);
        counts.inconsistent = filtered.rejected();
        (preselected, Some(filtered))
    } else {
        (preselected, None)
    };
    if counts.preselected >= 2 && kept.len() < 2 {
        // θt kept enough; the consistency filter took them.
        return Err(Error::TooFewConsistent {
            preselected: counts.preselected,
            kept: kept.len(),
            angle_deg: noise.angle_tolerance_deg,
            pitch: noise.pitch_tolerance,
        });
    }
    if kept.len() < 2 {
        return Err(Error::TooFewMotions {
            theta_t_deg: config.theta_t_deg,
            kept: kept.len(),
            total: prepared.motions.len(),
        });
    }
    // Fetched only when vq will summarise these candidates.
    let grid = (config.select == Method::Vq && config.lbg.summarises(kept.len(), config.codebook))
        .then(|| Picked::new(&prepared.motions, &kept))
        .flatten()
        .and_then(|picked| prepared.grid_of(picked, config.metric))
        .map(|grid| (config.metric, grid));
    Ok(Candidates {
        pool: Pool::Kept(kept),
        counts,
        consistency: report,
        noise,
        grid,
    })
}

/// Selection, solver, RANSAC and refinement on given candidates, for `config.select`;
/// `source` holds the motions they were kept from ([`Candidates::picked`]).
fn fit_candidates(
    frames: &Frames,
    source: Option<&Motions>,
    candidates: &Candidates,
    config: &Checked,
) -> Result<Fit> {
    fit_picked(frames, candidates.picked(source)?, candidates, config)
}

/// [`fit_candidates`] on the candidates already read as `picked` (checked once by
/// [`Candidates::picked`] for every fit that reads them).
fn fit_picked(
    frames: &Frames,
    picked: Picked,
    candidates: &Candidates,
    config: &Checked,
) -> Result<Fit> {
    let Candidates {
        counts,
        consistency: report,
        noise,
        grid,
        ..
    } = candidates;
    let candidates = picked;
    let grid = grid
        .as_ref()
        .filter(|(metric, _)| *metric == config.metric)
        .map(|(_, grid)| &grid[..]);
    let (mut counts, report, noise) = (*counts, *report, *noise);
    let selection = match config.select {
        Method::Temporal => select::temporal(frames.len()),
        Method::Exhaustive => {
            let m = candidates.len() as f64;
            let pairs = m * (m - 1.0) / 2.0;
            if pairs > MAX_EXHAUSTIVE_PAIRS {
                return Err(Error::TooManyPairs {
                    motions: candidates.len(),
                    pairs,
                    limit: MAX_EXHAUSTIVE_PAIRS,
                });
            }
            select::exhaustive(candidates, config.exhaustive_pairs(), config.dedup)
        }
        Method::Vq => select::vq_on_grid(
            candidates,
            grid,
            config.codebook,
            config.metric,
            &config.lbg,
            config.seed,
        ),
        Method::All => Selection {
            frames: candidates.gather(|m| &m.frames, |&f| f),
            ..Selection::default()
        },
    };
    // On every core: "all motions" are a million at real-recording sizes.
    let motions: Vec<MotionPair> = selection
        .frames
        .par_iter()
        .with_min_len(4096)
        .filter_map(|&(i, j)| MotionPair::between(frames, i as usize, j as usize))
        .collect();
    counts.used = motions.len();
    counts.distinct = {
        let mut distinct = selection.frames.clone();
        distinct.sort_unstable();
        distinct.dedup();
        distinct.len()
    };
    let (x, motions, robust, system_values) = if config.robust.enabled {
        let noise = robust::Noise {
            rotation: noise.angle_sigma(),
            translation: noise.pitch_sigma(),
        };
        let (x, inliers, found) =
            robust::ransac(config.solver, &motions, &config.robust, noise, config.seed)?;
        (x, inliers, Some(found), None)
    } else {
        let (x, values) = solve_with_values(config.solver, &motions)?;
        (x, motions, None, values)
    };
    let (x, refinement) = if config.refine {
        let (x, done) = refine::refine(&motions, &x);
        (x, Some(done))
    } else {
        (x, None)
    };
    let frame_fit = config
        .frame_fit
        .then(|| crate::solve::frames::fit_frames(frames, &x))
        .flatten();
    Ok(Fit {
        x: frame_fit.as_ref().map_or(x, |f| f.x),
        selected_x: x,
        counts,
        selection,
        motions,
        consistency: report,
        robust,
        refinement,
        frame_fit,
        system_values,
    })
}

fn calibrate_timed(
    frames: &Frames,
    prepared: Option<&Prepared>,
    config: &Checked,
    truth: Option<&Isometry3<f64>>,
    start: Instant,
) -> Result<Calibration> {
    let (mut prepared, candidates) = prepare(frames, prepared, config)?;
    shed(&mut prepared);
    calibrate_on(
        frames,
        prepared.as_deref(),
        &candidates,
        config,
        truth,
        start,
    )
}

/// Frees what motions computed for one calibration alone no longer need once its candidates
/// are made (which read the rest in place): the invariants' gaps, only for the consistency
/// filter, and the fine grids, whose bins the candidates carry; 150 MB at 5,000 frames.
fn shed(prepared: &mut Option<Cow<Prepared>>) {
    if let Some(Cow::Owned(own)) = prepared.as_mut() {
        own.motions.angle_gaps = Vec::new();
        own.motions.pitch_gaps = Vec::new();
        own.grids = Default::default();
    }
}

/// [`calibrate_timed`] on candidates already computed from the motions `source` (none for
/// temporal order without them).
fn calibrate_on(
    frames: &Frames,
    source: Option<&Prepared>,
    candidates: &Candidates,
    config: &Checked,
    truth: Option<&Isometry3<f64>>,
    start: Instant,
) -> Result<Calibration> {
    let picked = candidates.picked(source.map(|p| &p.motions))?;
    // The coverage report's angle histogram is over all motions.
    let histogram = match (source, &candidates.pool) {
        (Some(all), _) => all.angle_histogram(),
        (None, Pool::Consecutive(consecutive)) => angle_histogram(&consecutive.angles),
        (None, Pool::Kept(_)) => angle_histogram(&[]),
    };
    let fit = fit_picked(frames, picked, candidates, config)?;
    let x = fit.x;
    let seconds = start.elapsed().as_secs_f64();

    // Independent of each other, and each a millisecond or two: one per core.
    let ((errors, selected_errors), coverage) = rayon::join(
        || {
            // The selection's X before the final fit is judged on the same movements.
            let xs = match fit.frame_fit {
                Some(_) => vec![x, fit.selected_x],
                None => vec![x],
            };
            let mut judged = motion_errors_each(frames, &xs, &config.eval).into_iter();
            (judged.next().unwrap_or_default(), judged.next())
        },
        || {
            let values = fit.system_values.clone();
            coverage_with(picked, histogram, &fit.motions, values, config.axes)
        },
    );
    let mut warnings = fit.selection.warnings.clone();
    warnings.extend(fit.counts.thinned_small());
    if let Some(c) = fit
        .consistency
        .filter(|c| c.examined > 0 && c.rejected() * 5 > c.examined)
    {
        warnings.push(format!(
            "the consistency filter rejected {} of {} motions: hand and eye disagree on many \
             motions, which points to wrong pose conventions, mixed units or unsynchronised \
             streams rather than to a few bad poses",
            c.rejected(),
            c.examined
        ));
    }
    if let Some(r) = fit.robust.as_ref().filter(|r| r.inliers * 2 < r.motions) {
        warnings.push(format!(
            "RANSAC kept only {} of {} motions as inliers: check the conventions and the \
             synchronisation before trusting X",
            r.inliers, r.motions
        ));
    }
    let selected = Solution {
        x: fit.selected_x,
        errors: selected_errors.unwrap_or(errors),
        truth: truth.map(|t| truth_errors(&fit.selected_x, t)),
    };
    Ok(Calibration {
        method: config.select,
        x,
        selected,
        counts: fit.counts,
        selection: fit.selection,
        errors,
        truth: truth.map(|t| truth_errors(&x, t)),
        coverage,
        consistency: fit.consistency,
        robust: fit.robust,
        refinement: fit.refinement,
        frame_fit: fit.frame_fit,
        uncertainty: None,
        verdict: None,
        seconds,
        warnings,
    })
}

/// Resamples per parallel batch of the bootstrap: progress is reported between batches.
const BOOTSTRAP_BATCH: usize = 8;

/// The bootstrap (`--bootstrap N`): N moving-block resamples of the frames
/// ([`uncertainty::resample_blocks`], blocks as long as the frames' errors stay correlated),
/// each fitted again around the `estimate` from the full data: with the final fit over all
/// frames by that fit alone, started from the estimate (the selection only supplies a start);
/// without it, by selection and solver as `calibrate` runs them (the Table 1 evaluation is
/// skipped), for the configuration's method. `progress` gets the resamples done and returns
/// whether to go on; stopping early returns `None`. Fails when more than half of the resamples
/// fail.
pub fn bootstrap(
    frames: &Frames,
    config: &Checked,
    estimate: &Isometry3<f64>,
    samples: usize,
    mut progress: impl FnMut(usize) -> bool,
) -> Result<Option<Uncertainty>> {
    use rand::SeedableRng;
    use rayon::prelude::*;
    let block = uncertainty::block_length(frames, estimate);
    // With the final fit, each resample is fitted again from it.
    let full_fit = config
        .frame_fit
        .then(|| crate::solve::frames::fit_frames(frames, estimate))
        .flatten();
    let mut solutions = Vec::with_capacity(samples);
    let mut failed = 0;
    let mut first_error = None;
    for start in (0..samples).step_by(BOOTSTRAP_BATCH) {
        let batch: Vec<Result<Isometry3<f64>>> = (start..(start + BOOTSTRAP_BATCH).min(samples))
            .into_par_iter()
            .map(|k| {
                // One stream per resample: the same resamples whatever the thread count.
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(config.seed);
                rng.set_stream(k as u64);
                let resampled = uncertainty::resample_blocks(frames, block, &mut rng);
                if let Some(full) = &full_fit {
                    return crate::solve::frames::refit(&resampled, full).ok_or_else(|| {
                        Error::Degenerate("the fit over the resampled frames failed".into())
                    });
                }
                let (mut own, candidates) = prepare(&resampled, None, config)?;
                shed(&mut own);
                fit_candidates(
                    &resampled,
                    own.as_deref().map(|p| &p.motions),
                    &candidates,
                    config,
                )
                .map(|f| f.x)
            })
            .collect();
        for result in batch {
            match result {
                Ok(x) => solutions.push(x),
                Err(e) => {
                    failed += 1;
                    first_error.get_or_insert(e);
                }
            }
        }
        if !progress(solutions.len() + failed) {
            return Ok(None);
        }
    }
    if solutions.len() < 2 || failed * 2 > samples {
        return Err(Error::Degenerate(format!(
            "the bootstrap failed on {failed} of {samples} resamples{}",
            first_error.map_or(String::new(), |e| format!(" (first: {e})"))
        )));
    }
    Ok(Some(uncertainty::summarize(
        estimate, &solutions, failed, block,
    )))
}

/// One row of Table 1 per method, each timed on its own; a method that fails keeps its error.
pub fn table(
    frames: &Frames,
    config: &Checked,
    truth: Option<&Isometry3<f64>>,
) -> Vec<(Method, Result<Calibration>)> {
    Method::ALL
        .iter()
        .map(|&method| (method, calibrate(frames, &config.selecting(method), truth)))
        .collect()
}

/// One point of the paper's Fig. 3/4: vq at one codebook size.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    /// The metric used.
    pub metric: select::Metric,
    /// Codebook size asked for.
    pub codebook: usize,
    /// Motions used.
    pub used: usize,
    /// Motions vq chose from (those left after θt and the consistency filter): a larger
    /// codebook is clamped to them.
    pub candidates: usize,
    /// Table 1 errors.
    pub errors: MotionErrors,
    /// Errors against ground truth.
    pub truth: Option<TruthErrors>,
    /// Seconds of selection and solving.
    pub seconds: f64,
}

/// A quantity plotted against codebook size: its title and how to read it off a point.
pub type SweepSeries = (&'static str, fn(&SweepPoint) -> Option<f64>);

/// The panels of the paper's Fig. 3 (errors of predicted eye motions) and Fig. 4 (errors of X
/// against the truth, present only with a ground truth), shared by the CLI's plot and the app.
pub const SWEEP_SERIES: [SweepSeries; 4] = [
    ("rotation error of eye motions (quaternion)", |p| {
        Some(p.errors.rotation.quaternion)
    }),
    ("translation error of eye motions (%)", |p| {
        Some(p.errors.translation_percent)
    }),
    ("rotation error of X vs. truth (quaternion)", |p| {
        p.truth.map(|t| t.rotation.quaternion)
    }),
    ("translation error of X vs. truth (%)", |p| {
        p.truth.map(|t| t.translation_percent)
    }),
];

/// Errors against codebook size for each metric (the paper's Fig. 3, and Fig. 4 with a truth).
/// `progress` is called after every point.
pub fn sweep(
    frames: &Frames,
    config: &Checked,
    sizes: &[usize],
    metrics: &[select::Metric],
    truth: Option<&Isometry3<f64>>,
    mut progress: impl FnMut(),
) -> Result<Vec<SweepPoint>> {
    let prepared = Prepared::new(frames, config.axes)?;
    sweep_prepared(frames, &prepared, config, sizes, metrics, truth, |_| {
        progress();
        true
    })
}

/// [`sweep`] on already computed motions. `progress` gets the number of points done after each
/// one and returns whether to go on; stopping early returns the points so far.
pub fn sweep_prepared(
    frames: &Frames,
    prepared: &Prepared,
    config: &Checked,
    sizes: &[usize],
    metrics: &[select::Metric],
    truth: Option<&Isometry3<f64>>,
    mut progress: impl FnMut(&[SweepPoint]) -> bool,
) -> Result<Vec<SweepPoint>> {
    let mut points = Vec::with_capacity(sizes.len() * metrics.len());
    let config = config.selecting(Method::Vq);
    // Every size checked first: a size past the candidates is not computed, but still has to
    // be one that could be.
    for &codebook in sizes {
        config.with(|c| c.codebook = codebook)?;
    }
    // The same for every point: only the codebook and the metric change.
    let (own, mut shared) = prepare(frames, Some(prepared), &config)?;
    // The motions the candidates came from: the caller's, or the other side's made by `prepare`.
    let source = own.as_deref().unwrap_or(prepared);
    let smallest = sizes.iter().copied().min().unwrap_or(1);
    for &metric in metrics {
        // Every point of this metric bins the same candidates: once.
        let grid = {
            let picked = shared.picked(Some(&source.motions))?;
            (config.lbg.summarises(shared.len(), smallest))
                .then(|| source.grid_of(picked, metric))
                .flatten()
                .map(|grid| (metric, grid))
        };
        shared.grid = grid;
        let picked = shared.picked(Some(&source.motions))?;
        let candidates = picked.len();
        // Every size from the candidates' number on is clamped to it and selects the same
        // motions: computed once (a sweep to 100,000 over 4,838 candidates computed 1,900
        // identical points in 205 s).
        let mut clamped: Option<SweepPoint> = None;
        for &codebook in sizes {
            if let Some(point) = clamped.as_ref().filter(|_| codebook >= candidates) {
                points.push(SweepPoint {
                    codebook,
                    seconds: 0.0,
                    ..point.clone()
                });
                if !progress(&points) {
                    return Ok(points);
                }
                continue;
            }
            // The figure compares selections, so the final fit (which brings every codebook
            // size to nearly the same X) is left out.
            let config = config.with(|c| {
                c.codebook = codebook;
                c.metric = metric;
                c.frame_fit = false;
            })?;
            // Not `calibrate`: a sweep point needs the errors but not the coverage report.
            let start = Instant::now();
            let fit = fit_picked(frames, picked, &shared, &config)?;
            let seconds = start.elapsed().as_secs_f64();
            let point = SweepPoint {
                metric,
                codebook,
                used: fit.counts.used,
                candidates,
                errors: motion_errors(frames, &fit.x, &config.eval),
                truth: truth.map(|t| truth_errors(&fit.x, t)),
                seconds,
            };
            if codebook >= candidates {
                clamped = Some(point.clone());
            }
            points.push(point);
            if !progress(&points) {
                return Ok(points);
            }
        }
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Side;
    use crate::synth::{SynthConfig, synthesize};

    /// A synthetic recording of `frames` frames and its motions.
    fn recording(frames: usize) -> (Frames, Prepared) {
        let synthetic = synthesize(&SynthConfig {
            frames,
            ..SynthConfig::default()
        });
        let prepared = Prepared::new(&synthetic.frames, Side::Eye).unwrap();
        (synthetic.frames, prepared)
    }

    /// Sizes from the candidates' number on are clamped to it: computed once, each point the
    /// first one's but for its size.
    #[test]
    fn sweep_sizes_past_the_candidates_are_computed_once() {
        let (frames, prepared) = recording(40);
        let config = Config::default().checked().unwrap();
        let sizes = [30, 5_000, 9_000, 20_000];
        let mut calls = 0;
        let points = sweep_prepared(
            &frames,
            &prepared,
            &config,
            &sizes,
            &[select::Metric::Hemisphere],
            None,
            |_| {
                calls += 1;
                true
            },
        )
        .unwrap();
        assert_eq!(calls, 4);
        let candidates = points[0].candidates;
        assert!((30..5_000).contains(&candidates), "{candidates}");
        assert_eq!(points.iter().map(|p| p.codebook).collect::<Vec<_>>(), sizes);
        assert!(points.iter().all(|p| p.candidates == candidates));
        for p in &points[2..] {
            assert_eq!(p.seconds, 0.0);
            assert_eq!(p.used, points[1].used);
            assert_eq!(p.errors, points[1].errors);
        }
        assert!(points[1].seconds > 0.0);
        // The clamped size computed on its own gives the same point.
        let alone = sweep_prepared(
            &frames,
            &prepared,
            &config,
            &[candidates],
            &[select::Metric::Hemisphere],
            None,
            |_| true,
        )
        .unwrap();
        assert_eq!(alone[0].errors, points[3].errors);
        assert_eq!(alone[0].used, points[3].used);
        // A size past the limit is refused though it would not be computed.
        let too_large = sweep_prepared(
            &frames,
            &prepared,
            &config,
            &[30, 5_000, crate::config::MAX_CODEBOOK + 1],
            &[select::Metric::Hemisphere],
            None,
            |_| true,
        );
        assert!(too_large.is_err());
    }

    /// Kept candidates read the motions they were kept from, and refuse to read without them
    /// or through motions their indices do not fit.
    #[test]
    fn kept_candidates_need_their_motions() {
        let (frames, prepared) = recording(60);
        let config = Config::default().checked().unwrap();
        let (_, kept) = prepare(&frames, Some(&prepared), &config).unwrap();
        let picked = kept.picked(Some(&prepared.motions)).unwrap();
        assert_eq!(
            picked.len(),
            kept.counts.preselected - kept.counts.inconsistent
        );
        assert!(kept.picked(None).is_err());
        let (_, fewer) = recording(30);
        assert!(kept.picked(Some(&fewer.motions)).is_err());
        assert!(fit_candidates(&frames, None, &kept, &config).is_err());
        // Temporal order's candidates are their own motions.
        let temporal = config.selecting(Method::Temporal);
        let (_, own) = prepare(&frames, None, &temporal).unwrap();
        assert_eq!(own.picked(None).unwrap().len(), 59);
    }

    /// Candidates that vq will summarise carry their bins, whichever row asks first; others
    /// do not pay for them.
    #[test]
    fn candidates_for_a_summarised_vq_carry_the_grid() {
        let (frames, prepared) = recording(700);
        let config = Config {
            codebook: 100,
            ..Config::default()
        }
        .checked()
        .unwrap();
        let (_, vq) = prepare(&frames, Some(&prepared), &config).unwrap();
        let (metric, grid) = vq.grid.as_ref().unwrap();
        assert_eq!(*metric, config.metric);
        assert_eq!(
            grid,
            &select::fine_grid(
                &vq.picked(Some(&prepared.motions))
                    .unwrap()
                    .axes()
                    .copied()
                    .collect::<Vec<_>>(),
                config.metric
            ),
            "the bins of these candidates"
        );
        // Read at their own indices; candidates of a copy of the motions get no grid (the
        // summary bins them itself).
        let Pool::Kept(kept) = &vq.pool else {
            panic!("vq's candidates are kept indices")
        };
        let copy = prepared.motions.clone();
        let direct = prepared
            .grid_of(Picked::new(&prepared.motions, kept).unwrap(), config.metric)
            .unwrap();
        assert_eq!(&direct, grid);
        assert!(
            prepared
                .grid_of(Picked::new(&copy, kept).unwrap(), config.metric)
                .is_none()
        );
        let whole = prepared
            .grid_of((&prepared.motions).into(), config.metric)
            .unwrap();
        assert_eq!(
            whole,
            select::fine_grid(&prepared.motions.axes, config.metric)
        );
        assert!(prepared.grid_of((&copy).into(), config.metric).is_none());
        // Each metric keeps its own grid: the sweep asks for both of one data set.
        let other = match config.metric {
            select::Metric::Hemisphere => select::Metric::Axial,
            select::Metric::Axial => select::Metric::Hemisphere,
        };
        assert_eq!(
            prepared.grid_of((&prepared.motions).into(), other).unwrap(),
            select::fine_grid(&prepared.motions.axes, other)
        );
        assert_ne!(select::fine_grid(&prepared.motions.axes, other), whole);
        let all = config.selecting(Method::All);
        assert!(
            prepare(&frames, Some(&prepared), &all)
                .unwrap()
                .1
                .grid
                .is_none()
        );
        // A codebook too large to summarise these candidates: no grid either.
        let large = config.with(|c| c.codebook = 1000).unwrap();
        assert!(
            prepare(&frames, Some(&prepared), &large)
                .unwrap()
                .1
                .grid
                .is_none()
        );
    }
}
