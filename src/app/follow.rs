//! File ▸ Follow files: a recording read while it is being written. Twice a second the app
//! looks at both files; when one grew, the complete lines are read again (a last line without
//! its newline waits for it), the streams are paired and the result is recomputed, and the
//! window says what to move next and, once the verdict is good and X is as well determined as
//! the user asked, that the recording is enough.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use handeye::input::{InputFile, InputText};
use handeye::pipeline::Calibration;
use handeye::pose::{self, PoseStream};

use super::{About, HandeyeApp, Input};
use handeye::input::InputRole;

/// How often the files are looked at.
pub const EVERY: Duration = Duration::from_millis(500);

/// One followed file: how far it had grown.
#[derive(Debug, Clone)]
struct Tail {
    path: PathBuf,
    len: u64,
    modified: Option<SystemTime>,
}

impl Tail {
    fn new(path: &Path) -> Tail {
        let meta = std::fs::metadata(path).ok();
        Tail {
            path: path.to_path_buf(),
            len: meta.as_ref().map_or(0, |m| m.len()),
            modified: meta.and_then(|m| m.modified().ok()),
        }
    }

    /// Whether the file changed since it was last read.
    fn changed(&self) -> bool {
        let now = Tail::new(&self.path);
        now.len != self.len || now.modified != self.modified
    }
}

/// What "enough" means: X determined to within these (1σ, worst axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub translation_mm: f64,
    pub rotation_deg: f64,
}

impl Default for Target {
    fn default() -> Self {
        Target {
            translation_mm: 1.0,
            rotation_deg: 0.2,
        }
    }
}

/// Following both files of a recording.
#[derive(Debug, Clone)]
pub struct Follow {
    hand: Tail,
    /// `None` when one file holds both streams.
    eye: Option<Tail>,
    checked: Instant,
    pub target: Target,
    /// Frames paired at each re-read, with when: for "+N frames in the last seconds".
    pub growth: Vec<(Instant, usize)>,
}

/// How well X is determined (1σ, worst axis): millimetres and degrees, from the bootstrap when
/// it ran, otherwise from the final fit's covariance.
pub fn determination(c: &Calibration, unit: &str) -> Option<(f64, f64)> {
    let to_mm = match unit {
        "m" => 1000.0,
        "cm" => 10.0,
        _ => 1.0,
    };
    let worst = |v: [f64; 3]| v.into_iter().fold(0.0, f64::max);
    if let Some(u) = &c.uncertainty {
        let t = worst(u.translation.map(|i| i.std));
        let r = worst(u.rotation_deg.map(|i| i.std));
        return Some((t * to_mm, r));
    }
    let f = c.frame_fit.as_ref()?;
    Some((
        worst(f.predicted_translation_std) * to_mm,
        worst(f.predicted_rotation_std_deg),
    ))
}

/// What the follow panel says about the result on screen: enough, or what is missing.
pub fn advice(c: &Calibration, unit: &str, target: &Target) -> (bool, String) {
    use handeye::verdict::Level;
    let good = c.verdict.as_ref().is_some_and(|v| v.level == Level::Good);
    let determined = determination(c, unit);
    let within =
        determined.is_some_and(|(t, r)| t <= target.translation_mm && r <= target.rotation_deg);
    match (good, determined) {
        (true, Some((t, r))) if within => (
            true,
            format!(
                "the recording is enough: the verdict is good and X is determined to ±{t:.2} mm \
                 and ±{r:.3}° (target ±{:.2} mm, ±{:.3}°); you can stop recording",
                target.translation_mm, target.rotation_deg
            ),
        ),
        (_, Some((t, r))) if !within => (
            false,
            format!(
                "keep recording: X is determined to ±{t:.2} mm and ±{r:.3}° (target ±{:.2} mm, \
                 ±{:.3}°); {}",
                target.translation_mm,
                target.rotation_deg,
                next_move(c)
            ),
        ),
        _ => (
            false,
            format!(
                "keep recording: the verdict is not good yet ({}); {}",
                c.verdict
                    .as_ref()
                    .map_or("not judged".into(), |v| v.level.word().to_string()),
                next_move(c)
            ),
        ),
    }
}

/// The motion the recording lacks most, in words.
fn next_move(c: &Calibration) -> String {
    let report = &c.coverage;
    let [x, y, z] = report.gap_direction;
    if report.largest_gap_deg >= 20.0 {
        format!(
            "rotate about ({x:.2}, {y:.2}, {z:.2}) in the {} frame next (no motion within \
             {:.0}° of it; the ring on the sphere)",
            match report.side {
                handeye::motion::Side::Eye => "camera",
                handeye::motion::Side::Hand => "gripper",
            },
            report.largest_gap_deg
        )
    } else {
        "tilt by larger angles about several axes".into()
    }
}

/// The complete lines of a file being written: up to its last newline.
fn complete_lines(path: &Path) -> handeye::Result<Vec<u8>> {
    // Checked as text only up to the last newline, by the reader after this.
    let mut bytes = pose::read_bounded_bytes(path)?;
    let end = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    bytes.truncate(end);
    Ok(bytes)
}

impl HandeyeApp {
    /// Starts following the files on screen (both must be files).
    pub fn start_follow(&mut self) {
        let (Some(hand), Some(eye)) = (
            self.loaded.hand().path.clone(),
            self.loaded.eye().path.clone(),
        ) else {
            self.fail(
                About::Input(InputRole::Hand),
                "Follow files needs a hand and an eye file: open both first".into(),
            );
            return;
        };
        let both = hand == eye;
        self.follow = Some(Follow {
            hand: Tail::new(&hand),
            eye: (!both).then(|| Tail::new(&eye)),
            checked: Instant::now(),
            target: self
                .follow
                .as_ref()
                .map_or_else(Target::default, |f| f.target),
            growth: Vec::new(),
        });
        self.reread_followed();
    }

    pub fn stop_follow(&mut self) {
        self.follow = None;
    }

    /// Called every frame: re-reads the files when they grew, at most twice a second. Returns
    /// when to look again.
    pub fn follow_tick(&mut self) -> Option<Duration> {
        let follow = self.follow.as_ref()?;
        let since = follow.checked.elapsed();
        if since < EVERY {
            return Some(EVERY - since);
        }
        // One pairing at a time: a newer read would supersede it before it ever finished on a
        // long recording, and the window would show no growth until the writer stopped.
        if self.preparing.is_some() {
            return Some(EVERY);
        }
        let changed = follow.hand.changed() || follow.eye.as_ref().is_some_and(Tail::changed);
        if let Some(follow) = &mut self.follow {
            follow.checked = Instant::now();
        }
        if changed {
            self.reread_followed();
        }
        Some(EVERY)
    }

    /// Reads the complete lines of the followed files and pairs them again; what was declared
    /// about the data and the undo history stay.
    fn reread_followed(&mut self) {
        let Some(follow) = self.follow.clone() else {
            return;
        };
        // Looked at before reading: what a writer appends meanwhile is seen as a change at the
        // next look, never taken as read.
        let tails = (
            Tail::new(&follow.hand.path),
            follow.eye.as_ref().map(|t| Tail::new(&t.path)),
        );
        let read = |path: &Path, role: pose::Role| -> Result<(PoseStream, InputFile), String> {
            let bytes = complete_lines(path).map_err(|e| e.to_string())?;
            let read = InputText::from_bytes(path, bytes)
                .and_then(|text| text.stream(role, &self.settings.reading))
                .map_err(|e| e.to_string())?;
            Ok((read.stream, read.record))
        };
        let eye_path = follow.eye.as_ref().map_or(&follow.hand.path, |t| &t.path);
        let hand = read(&follow.hand.path, pose::Role::Hand);
        let eye = read(eye_path, pose::Role::Eye);
        match (hand, eye) {
            (Ok((hand, hand_record)), Ok((eye, eye_record))) => {
                let name = |p: &Path| {
                    p.file_name()
                        .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into())
                };
                (self.loaded).set_stream(
                    pose::Role::Hand,
                    Input {
                        stream: hand,
                        record: hand_record,
                        name: name(&follow.hand.path),
                        path: Some(follow.hand.path.clone()),
                    },
                );
                (self.loaded).set_stream(
                    pose::Role::Eye,
                    Input {
                        stream: eye,
                        record: eye_record,
                        name: name(eye_path),
                        path: Some(eye_path.clone()),
                    },
                );
                self.clear_problems(About::Input(InputRole::Hand));
                self.clear_problems(About::Input(InputRole::Eye));
                self.repair_keeping_rows();
            }
            // Too few complete lines yet is what the start of a recording looks like.
            (Err(e), _) | (_, Err(e)) => {
                self.status = Some(format!("following: waiting for poses ({e})"));
            }
        }
        if let Some(f) = &mut self.follow {
            (f.hand, f.eye) = tails;
        }
    }
}
