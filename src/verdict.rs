//! One verdict for X, `good`, `doubtful` or `wrong`, with its reasons in plain words, from
//! every check the recording and the calibration went through.
//!
//! A calibration tool's worst failure is a wrong X with a reassuring report, so each check
//! speaks only of what it measured and the verdict is the worst of them:
//!
//! - conventions: a reading that contradicts the data is wrong; a reading the data cannot tell
//!   from another, or a tie the priors could not break, is doubtful;
//! - residuals against the data's own noise: hand and eye rotation angles of one motion agree
//!   whatever X is, so their gaps measure the noise without X; the rotation residual of X over
//!   the same motions is about 2.3 times the median gap when X explains them (the residual has
//!   three noisy components, the gap one), far more when conventions, units or clocks are wrong;
//! - plausibility: what is mounted on the gripper sits closer to it than the fixed part to the
//!   base, and closer than the pattern is to the camera;
//! - the final fit: the fit over every frame moves the selection's X by about a frame's noise
//!   when the motions and the frames agree, by hundreds of times when a reading is wrong;
//! - determination: how well the motions pin X down, from the bootstrap's intervals when it ran,
//!   else from the final fit's Jacobian with the frames' correlation accounted for; judged by how
//!   far the uncertainty moves the pattern in the camera's view (0.5 % of its distance, 0.3°),
//!   and never good when the motions turn about one axis, whatever the figures say;
//! - the recording: a clock offset that could not be pinned down, a small recording that θt
//!   thinned, most motions rejected as inconsistent, most frames far off the fit.
//!
//! The checks use the final X and fixed sets of motions and frames, not the selection's, so a
//! small change of θt or of the codebook does not flip the verdict.

use std::fmt::Write as _;

use serde::Serialize;

use crate::motion::{MotionPair, invariant_gaps};
use crate::pipeline::Calibration;
use crate::recording::Recording;
use crate::stats::median;

/// How far X can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    /// Every check passed.
    Good,
    /// X may be right, but a check could not confirm it or found it poorly determined.
    Doubtful,
    /// X does not fit the data, or the data were read wrongly.
    Wrong,
}

impl Level {
    /// The word for the summary and the banner.
    pub fn word(self) -> &'static str {
        match self {
            Level::Good => "good",
            Level::Doubtful => "doubtful",
            Level::Wrong => "wrong",
        }
    }
}

/// One check and what it found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What was checked, in a word or two.
    pub name: &'static str,
    /// Its finding.
    pub level: Level,
    /// What it measured, and for a doubtful or wrong finding what to do.
    pub message: String,
}

/// The verdict and every check behind it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// The worst of the checks.
    pub level: Level,
    /// Every check, worst first.
    pub checks: Vec<Check>,
}

impl Verdict {
    /// The checks that made the verdict what it is (all of them when it is good).
    pub fn reasons(&self) -> impl Iterator<Item = &Check> {
        self.checks
            .iter()
            .filter(move |c| c.level == self.level || self.level == Level::Good)
    }

    /// The verdict in one line: the word and the first reason.
    pub fn line(&self) -> String {
        if self.level == Level::Good {
            return format!("verdict: good: all {} checks pass", self.checks.len());
        }
        let worst: Vec<&Check> = self
            .checks
            .iter()
            .filter(|c| c.level == self.level)
            .collect();
        let more = match worst.len() {
            0 | 1 => String::new(),
            n => format!(" (and {} more)", n - 1),
        };
        let first = worst
            .first()
            .map_or(String::new(), |c| format!(": {}", c.message));
        format!("verdict: {}{first}{more}", self.level.word())
    }

    /// The verdict and every check, one per line.
    pub fn text(&self) -> String {
        let mut s = self.line();
        s.push('\n');
        for check in &self.checks {
            let _ = writeln!(
                s,
                "  {} ({}): {}",
                check.level.word(),
                check.name,
                check.message
            );
        }
        s
    }
}

/// Residual over gap, above which X does not explain the motions, and above which that is
/// doubtful (2.3 when it does, for isotropic noise).
const RESIDUAL_WRONG: f64 = 8.0;
const RESIDUAL_DOUBTFUL: f64 = 4.5;
/// The camera-to-pattern distances, metres, within which a given unit is plausible: an
/// endoscope's few millimetres to a room camera's metres.
const GIVEN_UNIT_METRES: (f64, f64) = (0.002, 20.0);
/// The median gap between hand and eye rotation angles, as a fraction of the median angle,
/// above which the streams do not describe one motion, and above which that is doubtful.
const AGREEMENT_WRONG: f64 = 0.2;
const AGREEMENT_DOUBTFUL: f64 = 0.08;
/// X is poorly determined when the standard deviation of a rotation about one of its axes
/// exceeds this, degrees, ...
const ROTATION_STD_DEG: f64 = 0.5;
/// ... or when X's uncertainty moves the pattern, as the camera sees it, by more than this
/// fraction of its distance (translation plus rotation times the distance; 0.5 % is 0.3° of
/// view, about three pixels of a 640-pixel image over 60°).
const VIEW_FRACTION: f64 = 0.005;
/// Less than this share of the rotation axes' spread off their main axis (2/3 when even) and
/// the motions turn about one axis: X's translation along it is not determined.
const ONE_AXIS_SPREAD: f64 = 0.01;
/// Rotations below this angle, radians, have axes too noisy to count.
const ONE_AXIS_MIN_ANGLE: f64 = 0.087;
/// What turning about one axis means for X, with the share of the axes' spread off it.
fn one_axis_words(off_axis: f64) -> String {
    format!(
        "the motions turn about one axis ({:.2} % of the axis spread off it), which leaves X's \
         translation along it undetermined; rotate about the other two axes too",
        100.0 * off_axis
    )
}
/// The final fit moving the selection's X by more than this many times a frame's rotation
/// noise, or its translation noise, says the motions and the frames disagree.
const FIT_MOVE_ROTATION: f64 = 10.0;
const FIT_MOVE_TRANSLATION: f64 = 20.0;
/// Moves below these (degrees, and a fraction of X's length) never count as disagreeing.
const FIT_MOVE_MIN_DEG: f64 = 0.05;
const FIT_MOVE_MIN_FRACTION: f64 = 1e-3;
/// Without the final fit's noise, a time offset known only to within this many seconds either
/// way is doubtful.
const OFFSET_INTERVAL_S: f64 = 0.03;

/// Frames this far apart measure the camera's angular speed (consecutive frames would measure
/// its jitter).
const SPEED_SPAN_S: f64 = 0.5;

/// The median angular speed of the camera over half a second, degrees per second (none without
/// timestamps).
fn median_angular_speed_deg(frames: &crate::pose::Frames) -> Option<f64> {
    let times = frames.times.as_ref()?;
    let poses = &frames.camera_from_target;
    let mut speeds = Vec::new();
    let mut j = 0;
    for (i, (e0, t0)) in poses.iter().zip(times).enumerate() {
        j = j.max(i + 1);
        while times.get(j).is_some_and(|t| t - t0 < SPEED_SPAN_S) {
            j += 1;
        }
        let (Some(e1), Some(t1)) = (poses.get(j), times.get(j)) else {
            break;
        };
        let dt = t1 - t0;
        if dt > 0.0 && dt < 2.0 * SPEED_SPAN_S {
            speeds.push((e0.rotation.inverse() * e1.rotation).angle().to_degrees() / dt);
        }
    }
    median(speeds)
}

/// Judges the calibration of a recording.
pub fn judge(recording: &Recording, calibration: &Calibration) -> Verdict {
    let mut checks = Vec::new();
    let unit = recording.units.name();
    let frames = &recording.pairing.frames;
    // Conventions.
    match &recording.detection {
        Some(d) if d.contradicted => checks.push(Check {
            name: "conventions",
            level: Level::Wrong,
            message: d
                .warnings
                .first()
                .cloned()
                .unwrap_or_else(|| "the poses as read do not fit".into()),
        }),
        Some(d) if !d.doubts.is_empty() => {
            for doubt in &d.doubts {
                checks.push(Check {
                    name: "conventions",
                    level: Level::Doubtful,
                    message: doubt.clone(),
                });
            }
        }
        Some(d) => checks.push(Check {
            name: "conventions",
            level: Level::Good,
            message: format!(
                "{} (the other readings fit {:.1}× worse)",
                crate::detect::describe(&d.chosen),
                d.separation
            ),
        }),
        None => checks.push(Check {
            name: "conventions",
            level: Level::Doubtful,
            message: "too few motions with rotations over 10° to check which way the poses \
                      point"
                .into(),
        }),
    }
    // A mismatch still there after reading was not fixed (units or scales were given).
    if let Some(flags) = recording
        .detection
        .as_ref()
        .and_then(|d| d.unit_flags.as_ref())
    {
        checks.push(Check {
            name: "units",
            level: Level::Wrong,
            message: format!("the hand and eye translations are in different units: pass {flags}"),
        });
    }
    // A given unit the camera's distance from its pattern makes implausible (metres given for
    // millimetres): every length of X would be off by the factor, and nothing else shows it.
    let units = &recording.units;
    if units.source == crate::recording::UnitSource::Given {
        let in_metres = match units.length {
            Some("mm") => Some(units.camera_distance * 1e-3),
            Some("m") => Some(units.camera_distance),
            _ => None,
        };
        if let Some(metres) =
            in_metres.filter(|d| !(GIVEN_UNIT_METRES.0..=GIVEN_UNIT_METRES.1).contains(d))
        {
            checks.push(Check {
                name: "units",
                level: Level::Doubtful,
                message: format!(
                    "in the given units the camera sees its pattern from {} m, which no \
                     camera does: check --hand-units and --eye-units",
                    crate::numeric::fixed(metres, 4)
                ),
            });
        }
    }
    // Residuals against the data's own noise, on motions that do not depend on θt or the
    // codebook.
    let motions: Vec<MotionPair> = crate::detect::motion_pairs(frames)
        .iter()
        .filter_map(|&(i, j)| MotionPair::between(frames, i, j))
        .collect();
    let residual = median(
        motions
            .iter()
            .map(|m| crate::solve::refine::residuals(m, &calibration.x).0.norm())
            .collect(),
    );
    let gap = median(motions.iter().map(|m| invariant_gaps(m).0.abs()).collect());
    if let (Some(residual), Some(gap)) = (residual, gap) {
        // Noise-free data have gaps of zero: their residual is judged by itself.
        let ratio = residual / gap.max(1e-4f64.to_radians());
        let level = if ratio > RESIDUAL_WRONG {
            Level::Wrong
        } else if ratio > RESIDUAL_DOUBTFUL {
            Level::Doubtful
        } else {
            Level::Good
        };
        let message = format!(
            "the median rotation residual of X, {:.3}°, is {ratio:.1} times the median gap \
             between hand and eye rotation angles, {:.3}° (the data's own noise, whatever X is; \
             about 2.3 when X explains the motions){}",
            residual.to_degrees(),
            gap.to_degrees(),
            match level {
                Level::Good => "",
                _ =>
                    ": X does not explain the motions; check the conventions, the units and the \
                     time offset",
            }
        );
        checks.push(Check {
            name: "residuals",
            level,
            message,
        });
    }
    // The gaps against the motions themselves: when hand and eye angles disagree by a sizeable
    // part of the angles, the two streams do not describe one motion (radians read as degrees,
    // another recording's file, a clock far off), and the residual check above, measured
    // against those gaps, would pass anything.
    let angle = median(
        motions
            .iter()
            .map(|m| m.camera_j_from_camera_i.rotation.angle())
            .collect(),
    );
    if let (Some(gap), Some(angle)) = (gap, angle.filter(|a| *a > 0.0)) {
        let share = gap / angle;
        let level = if share > AGREEMENT_WRONG {
            Level::Wrong
        } else if share > AGREEMENT_DOUBTFUL {
            Level::Doubtful
        } else {
            Level::Good
        };
        let mut message = format!(
            "the hand and eye rotation angles of a motion differ by {:.3}° in the median, {:.1} % \
             of the median angle, {:.2}°",
            gap.to_degrees(),
            100.0 * share,
            angle.to_degrees()
        );
        if level != Level::Good {
            message.push_str(
                ": the two streams do not turn together; check the angle unit (--angles), that \
                 both files are of one recording, and the time offset",
            );
        }
        checks.push(Check {
            name: "agreement",
            level,
            message,
        });
    }
    // Plausibility of X: one check, so that it cannot pass and fail at once.
    let length = calibration.x.translation.vector.norm();
    let mut plausibility = size_plausibility(recording, calibration, unit);
    let camera_distance = recording.units.camera_distance;
    if recording.conventions.setup == crate::pose::Setup::EyeInHand
        && camera_distance.is_finite()
        && length > 2.0 * camera_distance
    {
        plausibility.level = Level::Doubtful;
        let _ = write!(
            plausibility.message,
            "; that is more than twice the camera's distance from the pattern \
             ({camera_distance:.4} {unit})"
        );
    }
    checks.push(plausibility);
    // The fit over every frame against the selection's X: it starts from it and moves it by
    // about a frame's noise or less when the selected motions and the frames tell one story
    // (measured: 0.3–3.9 times in rotation and 0.3–4.8 times in translation on the samples and
    // the ETH flights), but by hundreds of times when conventions or clocks are wrong.
    if let Some(f) = &calibration.frame_fit {
        let rotation = f.rotation_change_deg / f.rotation_noise_deg;
        let translation = f.translation_change / f.translation_noise;
        // Noise at its floor (noise-free frames) makes any rounding a multiple of it.
        let length = calibration.x.translation.vector.norm();
        let disagree = (rotation > FIT_MOVE_ROTATION && f.rotation_change_deg > FIT_MOVE_MIN_DEG)
            || (translation > FIT_MOVE_TRANSLATION
                && f.translation_change > FIT_MOVE_MIN_FRACTION * length);
        let mut message = format!(
            "the fit over every frame moved the selection's X by {:.3}° and {} {unit}, {rotation:.1} \
             and {translation:.1} times a frame's noise",
            f.rotation_change_deg,
            crate::numeric::fixed(f.translation_change, 4)
        );
        if disagree {
            message.push_str(
                ": the selected motions and the frames disagree; check the conventions, the \
                 time offset and the units",
            );
        }
        if rotation.is_finite() && translation.is_finite() {
            checks.push(Check {
                name: "final fit",
                level: if disagree {
                    Level::Doubtful
                } else {
                    Level::Good
                },
                message,
            });
        }
    }
    // Determination.
    // The share of the axes' spread off their main axis, for determination and conventions;
    // too few rotations to measure it claim nothing.
    let off_axis = off_axis_spread(&motions);
    checks.push(determination(recording, calibration, off_axis, unit));
    // Motions about one axis tell the readings of the poses apart poorly: the synthetic
    // single-axis recording, eye-in-hand, was read as eye-to-hand with a residual 32.6 times
    // lower than the other way round. A reading the data chose over the declared or default
    // one is then not confirmed.
    let chosen_over_given = recording
        .detection
        .as_ref()
        .is_some_and(|d| d.mode == crate::detect::Mode::Auto && d.chosen != d.given);
    if let Some(off_axis) = off_axis.filter(|o| *o < ONE_AXIS_SPREAD)
        && chosen_over_given
    {
        for check in checks
            .iter_mut()
            .filter(|c| c.name == "conventions" && c.level == Level::Good)
        {
            check.level = Level::Doubtful;
            let _ = write!(
                check.message,
                "; but it was chosen over the declared or default reading from motions that \
                 turn about one axis ({:.2} % of the axis spread off it), which tell the \
                 readings apart poorly: pass --hand-poses, --eye-poses and --setup if you know \
                 them",
                100.0 * off_axis
            );
        }
    }
    // The recording.
    if let Some(a) = &recording.alignment {
        let [low, high] = a.interval_s;
        let half = 0.5 * (high - low);
        // What the offset's uncertainty does to a frame: the camera turns by the angular speed
        // times it. Below the frames' own rotation noise it cannot move X beyond its noise.
        let speed = median_angular_speed_deg(frames);
        let smear = speed.map(|w| w * half);
        let noise = calibration.frame_fit.as_ref().map(|f| f.rotation_noise_deg);
        let loose = match (smear, noise) {
            (Some(smear), Some(noise)) => smear > noise,
            _ => half > OFFSET_INTERVAL_S,
        };
        let mut message = format!(
            "{:+.4} s, within ±{:.1} ms by the residual",
            a.offset_s,
            1e3 * half
        );
        if let (Some(smear), Some(speed)) = (smear, speed) {
            let _ = write!(
                message,
                "; at the median angular speed of {speed:.1}°/s that turns a frame by up to \
                 {smear:.2}°"
            );
            if let Some(noise) = noise {
                let _ = write!(message, ", against {noise:.2}° of noise per frame");
            }
        }
        if loose {
            message.push_str(
                ": the offset is poorly pinned down, and with it X; record faster motions",
            );
        }
        checks.push(Check {
            name: "time offset",
            level: if loose { Level::Doubtful } else { Level::Good },
            message,
        });
    }
    if let Some(message) = calibration.counts.thinned_small() {
        checks.push(Check {
            name: "pre-selection",
            level: Level::Doubtful,
            message,
        });
    }
    if let Some(c) = calibration
        .consistency
        .filter(|c| c.examined > 0 && c.rejected() * 5 > c.examined)
    {
        checks.push(Check {
            name: "consistency",
            level: Level::Doubtful,
            message: format!(
                "{} of {} motions disagree between hand and eye: check the conventions, the \
                 units and the time offset",
                c.rejected(),
                c.examined
            ),
        });
    }
    if let Some(f) = calibration
        .frame_fit
        .as_ref()
        .filter(|f| f.inliers * 5 < 4 * f.frames)
    {
        checks.push(Check {
            name: "frames",
            level: Level::Doubtful,
            message: format!(
                "only {} of {} frames fit X within their noise: bad detections or a wrong time \
                 offset",
                f.inliers, f.frames
            ),
        });
    }
    checks.sort_by_key(|c| std::cmp::Reverse(c.level));
    let level = checks.first().map_or(Level::Doubtful, |c| c.level);
    Verdict { level, checks }
}

/// How well X is determined: the bootstrap's standard deviations when it ran, else the final
/// fit's, scaled for the correlation of neighbouring frames' errors.
/// The size prior of the detection, on the final X: what rides on the gripper (the camera
/// eye-in-hand, the pattern eye-to-hand) sits closer to it than the fixed part to the base.
fn size_plausibility(recording: &Recording, calibration: &Calibration, unit: &str) -> Check {
    let frames = &recording.pairing.frames;
    let length = calibration.x.translation.vector.norm();
    let (mount, fixed) = match recording.conventions.setup {
        crate::pose::Setup::EyeInHand => ("gripper", "base"),
        crate::pose::Setup::EyeToHand => ("base", "gripper"),
    };
    let constant = calibration
        .frame_fit
        .as_ref()
        .map(|f| f.constant)
        .or_else(|| crate::solve::frames::fit_constant(frames, &calibration.x));
    let mut message = format!("the camera sits {length:.4} {unit} from the {mount}");
    let mut level = Level::Good;
    if let Some(c) = constant {
        let other = c.translation.vector.norm();
        let _ = write!(message, ", the pattern {other:.4} {unit} from the {fixed}");
        let (on_gripper, fixed_part) = match recording.conventions.setup {
            crate::pose::Setup::EyeInHand => (length, other),
            crate::pose::Setup::EyeToHand => (other, length),
        };
        if on_gripper > crate::detect::SIZE_UNDECIDED * fixed_part {
            level = Level::Doubtful;
            message.push_str(
                ": what rides on the gripper is usually closer to it than the fixed part is \
                 to the base",
            );
        }
    }
    Check {
        name: "plausibility",
        level,
        message,
    }
}

/// The share of the motions' rotation-axis spread off their main axis (the scatter's two
/// smaller eigenvalues over its trace; 2/3 for axes spread evenly), on the verdict's own
/// motions, so that it does not move with θt or the codebook (the coverage report's is on
/// the pre-selected ones).
fn off_axis_spread(motions: &[MotionPair]) -> Option<f64> {
    let (scatter, _) = crate::stats::axis_scatter(motions, 4096, |m| {
        let rotation = &m.camera_j_from_camera_i.rotation;
        (rotation.angle() > ONE_AXIS_MIN_ANGLE)
            .then(|| rotation.axis().map(|a| a.into_inner()))
            .flatten()
    });
    let eigen = crate::numeric::eigen3(scatter, "axis scatter").ok()?;
    let total = eigen.eigenvalues.sum();
    (total > 0.0).then(|| 1.0 - eigen.eigenvalues.max() / total)
}

fn determination(
    recording: &Recording,
    calibration: &Calibration,
    off_axis: Option<f64>,
    unit: &str,
) -> Check {
    let x = &calibration.x;
    // Motions about one axis leave X's translation along it to the small rotations about the
    // others and to noise that is rarely as independent as the fit assumes: a robot arm's
    // simulated recording turning about one axis measured ±2.8 mm by the fit and ±146 mm by
    // the bootstrap.
    let off_axis = off_axis.unwrap_or(f64::INFINITY);
    let one_axis = off_axis < ONE_AXIS_SPREAD;
    let (translation, rotation, source) = if let Some(u) = &calibration.uncertainty {
        (
            u.translation.map(|i| i.std),
            u.rotation_deg.map(|i| i.std),
            format!("{} bootstrap resamples", u.samples),
        )
    } else if let Some(f) = &calibration.frame_fit {
        let block = crate::uncertainty::block_length(&recording.pairing.frames, x);
        // An error correlated over τ frames makes the frames count τ times less: the block is
        // six times τ.
        let inflation = (block as f64 / 6.0).max(1.0).sqrt();
        (
            f.predicted_translation_std.map(|s| s * inflation),
            f.predicted_rotation_std_deg.map(|s| s * inflation),
            "the final fit".to_string(),
        )
    } else {
        // No uncertainty to judge: whether the motions turn about more than one axis is all
        // there is.
        let coverage = &calibration.coverage;
        let message = if one_axis {
            format!(
                "the motions leave part of X undetermined: {}",
                one_axis_words(off_axis)
            )
        } else {
            format!(
                "the motions' rotations excite every direction of X (coverage {}); how closely \
                 they pin it down was not measured without the final fit: --bootstrap 200 \
                 measures it",
                coverage.verdict.word()
            )
        };
        return Check {
            name: "determination",
            level: if one_axis {
                Level::Doubtful
            } else {
                Level::Good
            },
            message,
        };
    };
    let length = x.translation.vector.norm();
    let distance = recording.units.camera_distance;
    // NaN (not measured) and infinity (not determined) both win.
    let worst = |values: [f64; 3]| {
        values.iter().copied().fold(0.0f64, |a, b| {
            if a.is_nan() || b.is_nan() {
                f64::NAN
            } else {
                a.max(b)
            }
        })
    };
    let (worst_rotation, worst_translation) = (worst(rotation), worst(translation));
    if !(worst_rotation.is_finite() && worst_translation.is_finite()) {
        return Check {
            name: "determination",
            level: Level::Doubtful,
            message: format!(
                "the motions leave part of X undetermined (from {source}): {}",
                calibration.coverage.warnings.first().map_or(
                    "rotate about more axes and by larger angles",
                    String::as_str
                )
            ),
        };
    }
    // How far X's uncertainty moves the pattern in the camera's view, over its distance.
    let view = (worst_translation + worst_rotation.to_radians() * distance) / distance;
    let loose = !(worst_rotation <= ROTATION_STD_DEG && view <= VIEW_FRACTION);

    let mut message = format!(
        "X is determined to ±{worst_rotation:.3}° and ±{worst_translation:.4} {unit} (1σ, worst \
         axis, from {source}), which moves the pattern by {:.2} % of its distance as the camera \
         sees it",
        100.0 * view
    );
    let advice = calibration.coverage.warnings.first().map_or(
        "rotate about more axes and by larger angles",
        String::as_str,
    );
    if loose {
        let _ = write!(message, ": too loose for X's {length:.4} {unit}; {advice}");
    } else if one_axis {
        let _ = write!(
            message,
            ", but that figure cannot be trusted: {}",
            one_axis_words(off_axis)
        );
    }
    Check {
        name: "determination",
        level: if loose || one_axis {
            Level::Doubtful
        } else {
            Level::Good
        },
        message,
    }
}
