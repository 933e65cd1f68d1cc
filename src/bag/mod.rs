//! ROS 2 bags as input: a rosbag2 folder (its `metadata.yaml` and files) or one `.mcap` or
//! `.db3` file. [`Bag::info`] lists what a bag holds (topics, types, counts, rates, every tf
//! frame pair); [`Bag::read`] reads the hand and the eye stream it is told to take, each from
//! the tf tree between two frames ([`Source::Tf`], composed along the tree at every stamp) or
//! from a topic of poses ([`Source::Topic`]). Only the topics needed are decoded; the header
//! stamps are the timestamps. The streams come out as the text readers' do, so everything
//! downstream (alignment, detection, pairing) is the same.

pub mod cdr;
pub mod storage;
pub mod tf;

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

pub use cdr::Kind;
pub use storage::{Storage, Topic};

use crate::error::{Error, Result};
use crate::pose::{Format, PoseStream, StampedPose};

/// Where one stream comes from in a bag.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The transform `parent_from_child` along the tf tree (`/tf` and `/tf_static`).
    Tf {
        /// The frame the poses are in, such as `base_link`.
        parent: String,
        /// The frame whose pose they are, such as `tool0`.
        child: String,
    },
    /// A topic of `PoseStamped`, `PoseWithCovarianceStamped`, `TransformStamped` or
    /// `Odometry`: the pose of the message's child in its `header.frame_id`.
    Topic(String),
}

impl Source {
    /// `parent:child`, as `--hand-tf` and `--eye-tf` take it.
    pub fn tf(text: &str) -> std::result::Result<Source, String> {
        match text.split_once(':') {
            Some((parent, child))
                if !parent.trim().is_empty()
                    && !child.trim().is_empty()
                    && !child.contains(':') =>
            {
                Ok(Source::Tf {
                    parent: parent.trim().trim_start_matches('/').to_string(),
                    child: child.trim().trim_start_matches('/').to_string(),
                })
            }
            _ => Err(format!(
                "`{text}`: give two tf frames as PARENT:CHILD, such as base_link:tool0 (the \
                 pose of CHILD in PARENT)"
            )),
        }
    }

    /// How the stream is named in messages: `tf base_link → tool0` or the topic.
    pub fn describe(&self) -> String {
        match self {
            Source::Tf { parent, child } => format!("tf {parent} → {child}"),
            Source::Topic(topic) => format!("topic {topic}"),
        }
    }
}

/// Where both streams come from in a bag, as a session saves it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BagSources {
    /// The hand's source.
    pub hand: Source,
    /// The eye's source.
    pub eye: Source,
}

/// The longest frame or topic name taken (tf2 allows 256; a session from elsewhere may hold
/// anything).
const MAX_NAME_CHARS: usize = 256;

impl BagSources {
    /// Refuses names that no bag could hold: empty, longer than 256 characters, or with
    /// control characters.
    pub fn validate(&self) -> std::result::Result<(), String> {
        self.hand.validate()?;
        self.eye.validate()
    }
}

impl Source {
    /// Refuses names that no bag could hold: empty, longer than 256 characters, or with
    /// control characters.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let names = match self {
            Source::Tf { parent, child } => vec![parent, child],
            Source::Topic(topic) => vec![topic],
        };
        for name in names {
            if name.is_empty()
                || name.chars().count() > MAX_NAME_CHARS
                || name.chars().any(char::is_control)
            {
                return Err(format!(
                    "the bag stream name {:?} is not a tf frame or topic: names are 1 to \
                     {MAX_NAME_CHARS} characters without control characters",
                    crate::pose::printable(&name.chars().take(80).collect::<String>())
                ));
            }
        }
        Ok(())
    }
}

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    /// The topic as declared.
    pub topic: Topic,
    /// Its messages.
    pub messages: u64,
    /// The first and last receive time, seconds.
    pub span_s: (f64, f64),
}

impl TopicInfo {
    /// Messages per second over its span (none for fewer than two messages).
    pub fn rate_hz(&self) -> Option<f64> {
        let span = self.span_s.1 - self.span_s.0;
        (self.messages >= 2 && span > 0.0).then(|| (self.messages - 1) as f64 / span)
    }

    /// Whether handeye reads poses from it (as a stream or as tf).
    pub fn kind(&self) -> Option<Kind> {
        Kind::of(&self.topic.type_name).filter(|_| is_cdr(&self.topic))
    }
}

/// One parent → child pair of the tf tree.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePair {
    /// `header.frame_id`.
    pub parent: String,
    /// `child_frame_id`.
    pub child: String,
    /// Transforms published for it.
    pub count: usize,
    /// Whether it came from `/tf_static`.
    pub is_static: bool,
    /// Transforms per second by their stamps (none for a static pair).
    pub rate_hz: Option<f64>,
}

/// What a bag holds.
#[derive(Debug, Clone)]
pub struct BagInfo {
    /// Its storage.
    pub storage: Storage,
    /// Its files, in order.
    pub files: Vec<PathBuf>,
    /// Their size.
    pub bytes: u64,
    /// Every topic, by name.
    pub topics: Vec<TopicInfo>,
    /// Every tf frame pair, by child.
    pub pairs: Vec<FramePair>,
    /// Things the user should know (damage, messages that are no poses).
    pub warnings: Vec<String>,
}

impl BagInfo {
    /// The first and last receive time over all topics, seconds.
    pub fn span_s(&self) -> Option<(f64, f64)> {
        let with = self.topics.iter().filter(|t| t.messages > 0);
        let first = with.clone().map(|t| t.span_s.0).reduce(f64::min)?;
        let last = with.map(|t| t.span_s.1).reduce(f64::max)?;
        Some((first, last))
    }

    /// Messages in all topics.
    pub fn messages(&self) -> u64 {
        self.topics.iter().map(|t| t.messages).sum()
    }
}

/// The frames the two streams were read between, from which an export names X's frames.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct StreamFrames {
    /// The hand's parent frame (the robot's base).
    pub hand_parent: String,
    /// The hand's child frame (the flange or tool), empty when the messages name none.
    pub hand_child: String,
    /// The eye's parent frame (the camera).
    pub eye_parent: String,
    /// The eye's child frame (the pattern), empty when the messages name none.
    pub eye_child: String,
}

impl StreamFrames {
    /// X's frames, (parent, child), as the streams name them in the conventions they were read
    /// in: eye-in-hand the gripper and the camera, eye-to-hand the base and the camera. `None`
    /// when a frame it needs has no name (a pose topic names no child).
    pub fn x_frames(&self, conventions: &crate::pose::Conventions) -> Option<(String, String)> {
        use crate::pose::{EyeConvention, HandConvention, Setup};
        let (base, gripper) = match conventions.hand_poses {
            HandConvention::BaseFromGripper => (&self.hand_parent, &self.hand_child),
            HandConvention::GripperFromBase => (&self.hand_child, &self.hand_parent),
        };
        let camera = match conventions.eye_poses {
            EyeConvention::CameraFromTarget => &self.eye_parent,
            EyeConvention::TargetFromCamera => &self.eye_child,
        };
        let parent = match conventions.setup {
            Setup::EyeInHand => gripper,
            Setup::EyeToHand => base,
        };
        (!parent.is_empty() && !camera.is_empty()).then(|| (parent.clone(), camera.clone()))
    }
}

/// The hand and eye streams read from a bag.
#[derive(Debug, Clone)]
pub struct BagStreams {
    /// Hand poses, `parent_from_child` of the hand's source.
    pub hand: PoseStream,
    /// Eye poses, `parent_from_child` of the eye's source.
    pub eye: PoseStream,
    /// The frames they were read between.
    pub frames: StreamFrames,
}

/// A ROS 2 bag on disk.
#[derive(Debug, Clone)]
pub struct Bag {
    /// As given: the folder or the file.
    pub path: PathBuf,
    /// Its storage.
    pub storage: Storage,
    /// Its files, in order (a split recording has several).
    pub files: Vec<PathBuf>,
    /// Files its metadata lists that are not there.
    pub missing: Vec<PathBuf>,
}

/// Most messages of one pose topic (the text readers' limit on poses).
const MAX_TOPIC_POSES: usize = 1_000_000;

/// Whether a path is a ROS 2 bag: a folder with a rosbag2 `metadata.yaml`, or a file that
/// starts as MCAP or SQLite 3 do.
pub fn storage_of(path: &Path) -> Option<Storage> {
    if path.is_dir() {
        let metadata = read_metadata(path)?;
        if !metadata.contains("rosbag2_bagfile_information") {
            return None;
        }
        return Some(if metadata.contains("storage_identifier: mcap") {
            Storage::Mcap
        } else {
            Storage::Sqlite
        });
    }
    Storage::of_file(path)
}

impl Bag {
    /// Opens a bag: a rosbag2 folder (the files its `metadata.yaml` lists, else its `.mcap` or
    /// `.db3` files by name) or a single `.mcap` or `.db3` file.
    pub fn open(path: &Path) -> Result<Bag> {
        let error = |message: String| Error::Bag {
            path: path.to_path_buf(),
            message,
        };
        if !path.exists() {
            return Err(error("no such file or folder".into()));
        }
        if !path.is_dir() {
            let storage = Storage::of_file(path).ok_or_else(|| {
                error(
                    "is neither MCAP nor SQLite 3: a ROS 2 bag is a folder made by `ros2 bag \
                     record`, or the .mcap or .db3 file inside it"
                        .into(),
                )
            })?;
            return Ok(Bag {
                path: path.to_path_buf(),
                storage,
                files: vec![path.to_path_buf()],
                missing: Vec::new(),
            });
        }
        let metadata = read_metadata(path);
        // rosbag2 writes the mode in either case (`FILE`, `file`); only its own key counts.
        let mode = metadata.as_deref().and_then(|text| {
            text.lines()
                .filter_map(|l| l.trim().strip_prefix("compression_mode:"))
                .map(|v| {
                    v.trim()
                        .trim_matches(|c| c == '"' || c == '\'')
                        .to_ascii_lowercase()
                })
                .find(|v| v == "file" || v == "message")
        });
        if let Some(mode) = mode {
            return Err(error(format!(
                "was recorded compressed by rosbag2 (compression_mode {mode}): handeye reads \
                 MCAP's own chunk compression but not rosbag2's; decompress it with `ros2 bag \
                 decompress` (or record with `--storage-preset-profile zstd_fast`)"
            )));
        }
        let listed = metadata
            .as_deref()
            .map(|text| listed_files(text, path))
            .unwrap_or_default();
        let (mut files, missing): (Vec<PathBuf>, Vec<PathBuf>) =
            listed.into_iter().partition(|p| p.is_file());
        if files.is_empty() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|source| Error::Io {
                    path: path.to_path_buf(),
                    source,
                })?
                .filter_map(|entry| entry.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "mcap" || e == "db3"))
                .collect();
            found.sort();
            files = found;
        }
        let Some(first) = files.first() else {
            return Err(error(
                "holds no .mcap or .db3 file: a ROS 2 bag is the folder `ros2 bag record` makes"
                    .into(),
            ));
        };
        let storage = Storage::of_file(first)
            .ok_or_else(|| error(format!("{} is neither MCAP nor SQLite 3", first.display())))?;
        if let Some(other) = files.iter().find(|f| Storage::of_file(f) != Some(storage)) {
            return Err(error(format!(
                "{} is not {} like {}: a bag is in one storage",
                other.display(),
                storage.name(),
                first.display()
            )));
        }
        Ok(Bag {
            path: path.to_path_buf(),
            storage,
            files,
            missing,
        })
    }

    /// What the user should know before anything is read: files the metadata lists that are
    /// not there (a split recording copied in part).
    fn notes(&self) -> Vec<String> {
        self.missing
            .iter()
            .map(|f| {
                format!(
                    "{}: its metadata.yaml lists {}, which is not there: the bag is read without \
                     it",
                    self.path.display(),
                    f.display()
                )
            })
            .collect()
    }

    /// The total size of the bag's files.
    pub fn bytes(&self) -> u64 {
        self.files
            .iter()
            .filter_map(|f| std::fs::metadata(f).ok())
            .map(|m| m.len())
            .sum()
    }

    /// Topics, counts, rates and the tf tree's frame pairs. Decodes only tf.
    pub fn info(&self, progress: &mut dyn FnMut(u64, u64)) -> Result<BagInfo> {
        let mut tree = tf::TfTree::default();
        let mut bad = BadMessages::default();
        let walk = storage::walk(
            self.storage,
            &self.files,
            &mut |topic| is_cdr(topic) && Kind::of(&topic.type_name) == Some(Kind::TfMessage),
            &mut |topic, receive_ns, data| {
                self.add_tf(&mut tree, topic, receive_ns, data, &mut bad)
            },
            progress,
        )?;
        tree.finish();
        let mut topics: Vec<TopicInfo> = walk
            .topics
            .into_iter()
            .map(|(topic, count)| TopicInfo {
                topic,
                messages: count.messages,
                span_s: (count.first_ns as f64 * 1e-9, count.last_ns as f64 * 1e-9),
            })
            .collect();
        topics.sort_by(|a, b| a.topic.name.cmp(&b.topic.name));
        let pairs = tree
            .pairs()
            .into_iter()
            .map(|(parent, child, count, is_static, rate_hz)| FramePair {
                parent,
                child,
                count,
                is_static,
                rate_hz,
            })
            .collect();
        let mut warnings = self.notes();
        warnings.extend(walk.damage);
        warnings.extend(bad.warnings());
        Ok(BagInfo {
            storage: self.storage,
            files: self.files.clone(),
            bytes: self.bytes(),
            topics,
            pairs,
            warnings,
        })
    }

    fn add_tf(
        &self,
        tree: &mut tf::TfTree,
        topic: &Topic,
        receive_ns: u64,
        data: &[u8],
        bad: &mut BadMessages,
    ) -> Result<()> {
        let is_static = topic.name.ends_with("tf_static");
        let samples = match cdr::decode(Kind::TfMessage, data) {
            Ok(samples) => samples,
            Err(why) => {
                bad.note(&topic.name, why);
                return Ok(());
            }
        };
        for s in samples {
            match s.pose() {
                Ok(pose) => {
                    let stamp = if s.unstamped && !is_static {
                        bad.unstamped(&topic.name);
                        receive_ns as f64 * 1e-9
                    } else {
                        s.stamp_s
                    };
                    let (parent, child) = (frame(&s.parent), frame(&s.child));
                    tree.add(parent, child, stamp, pose, is_static)
                        .map_err(|message| Error::Bag {
                            path: self.path.clone(),
                            message,
                        })?;
                }
                Err(why) => bad.note(&topic.name, format!("{} → {}: {why}", s.parent, s.child)),
            }
        }
        Ok(())
    }

    /// Reads the hand and the eye stream from their sources in one pass over the bag.
    pub fn read(
        &self,
        hand: &Source,
        eye: &Source,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<BagStreams> {
        let error = |message: String| Error::Bag {
            path: self.path.clone(),
            message,
        };
        let wants_tf = matches!(hand, Source::Tf { .. }) || matches!(eye, Source::Tf { .. });
        // A relative name is resolved in the root namespace, as `ros2 topic echo` does.
        let topic_of = |s: &Source| match s {
            Source::Topic(t) if !t.starts_with('/') => Some(format!("/{t}")),
            Source::Topic(t) => Some(t.clone()),
            Source::Tf { .. } => None,
        };
        let (hand_topic, eye_topic) = (topic_of(hand), topic_of(eye));
        let mut tree = tf::TfTree::default();
        let mut bad = BadMessages::default();
        let mut hand_samples = TopicSamples::default();
        let mut eye_samples = TopicSamples::default();
        let walk = storage::walk(
            self.storage,
            &self.files,
            &mut |topic| {
                let kind = Kind::of(&topic.type_name).filter(|_| is_cdr(topic));
                let is_tf = kind == Some(Kind::TfMessage);
                let named = Some(&topic.name) == hand_topic.as_ref()
                    || Some(&topic.name) == eye_topic.as_ref();
                (wants_tf && is_tf) || (named && kind.is_some() && !is_tf)
            },
            &mut |topic, receive_ns, data| {
                let kind = Kind::of(&topic.type_name);
                if kind == Some(Kind::TfMessage) {
                    return self.add_tf(&mut tree, topic, receive_ns, data, &mut bad);
                }
                let Some(kind) = kind else { return Ok(()) };
                for (wanted, samples) in [
                    (&hand_topic, &mut hand_samples),
                    (&eye_topic, &mut eye_samples),
                ] {
                    if wanted.as_ref() == Some(&topic.name) {
                        samples
                            .add(kind, topic, receive_ns, data, &mut bad)
                            .map_err(error)?;
                    }
                }
                Ok(())
            },
            progress,
        )?;
        // What is missing may be missing because the file is damaged: said with it.
        let first_damage = walk.damage.first().cloned();
        let damaged = |message: String| match &first_damage {
            Some(damage) => error(format!("{message} ({damage})")),
            None => error(message),
        };
        let topics: Vec<Topic> = walk.topics.iter().map(|(t, _)| t.clone()).collect();
        for (name, wanted) in [("hand", &hand_topic), ("eye", &eye_topic)] {
            if let Some(wanted) = wanted {
                check_topic(wanted, name, &topics).map_err(damaged)?;
            }
        }
        let seen_tf = topics
            .iter()
            .any(|t| is_cdr(t) && Kind::of(&t.type_name) == Some(Kind::TfMessage));
        if wants_tf && !seen_tf {
            return Err(damaged(
                "has no /tf or /tf_static topic (no TFMessage at all): name a topic of poses \
                 instead (`handeye bag info` lists them)"
                    .into(),
            ));
        }
        let repeated_tf = tree.finish();
        let mut warnings = self.notes();
        warnings.extend(walk.damage);
        warnings.extend(bad.warnings());
        if repeated_tf > 0 {
            warnings.push(format!(
                "{repeated_tf} tf transforms repeated a stamp already published for their frame \
                 pair; the first of each was kept"
            ));
        }
        let mut streams = Vec::new();
        for (name, source, samples) in [("hand", hand, hand_samples), ("eye", eye, eye_samples)] {
            let (poses, frames, mut notes) = match source {
                Source::Tf { parent, child } => {
                    let (poses, skipped) = tree.lookup(parent, child).map_err(damaged)?;
                    let mut notes = Vec::new();
                    if skipped > 0 {
                        notes.push(format!(
                            "{}: {skipped} stamps were left out where a frame between them had \
                             no transform near enough (before its first, after its last, or in \
                             a gap)",
                            source.describe()
                        ));
                    }
                    (poses, (parent.clone(), child.clone()), notes)
                }
                Source::Topic(_) => {
                    let frames = samples.frames.clone();
                    let mut notes = Vec::new();
                    if samples.other_frames > 0 {
                        notes.push(format!(
                            "{}: {} messages are in another frame than the first's `{}`: one \
                             stream must be the poses of one frame in one other; name the topic \
                             of one camera or tracker",
                            source.describe(),
                            samples.other_frames,
                            samples.frames.0
                        ));
                    }
                    (samples.poses, frames, notes)
                }
            };
            // Said with the hand stream once; an error of either stream says them too, as they
            // often are its reason.
            let context = warnings.clone();
            if name == "hand" {
                notes.append(&mut warnings);
            }
            streams.push((self.stream(name, source, poses, notes, &context)?, frames));
        }
        let mut streams = streams.into_iter();
        let (Some((hand, (hand_parent, hand_child))), Some((eye, (eye_parent, eye_child)))) =
            (streams.next(), streams.next())
        else {
            return Err(error("no streams were read".into()));
        };
        Ok(BagStreams {
            hand,
            eye,
            frames: StreamFrames {
                hand_parent,
                hand_child,
                eye_parent,
                eye_child,
            },
        })
    }

    /// Reads as [`Bag::read`] does while the bag is hashed on a second thread for the
    /// records (the SHA-256 of [`crate::input::sha256_of`]): the command line and the window
    /// read bags so.
    pub fn read_hashed(
        &self,
        hand: &Source,
        eye: &Source,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<(BagStreams, String)> {
        let (read, sha256) = std::thread::scope(|scope| {
            let hashing = scope.spawn(|| crate::input::sha256_of(&self.path));
            let read = self.read(hand, eye, progress);
            (read, hashing.join())
        });
        let sha256 = sha256.map_err(|_| Error::Bag {
            path: self.path.clone(),
            message: "hashing the bag failed".into(),
        })??;
        Ok((read?, sha256))
    }

    /// A stream as the text readers make one: sorted, without repeated stamps, at least 3.
    fn stream(
        &self,
        role: &str,
        source: &Source,
        mut samples: Vec<(f64, Isometry3<f64>)>,
        mut warnings: Vec<String>,
        context: &[String],
    ) -> Result<PoseStream> {
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        let before = samples.len();
        samples.dedup_by(|later, earlier| later.0 == earlier.0);
        if samples.len() < before {
            warnings.push(format!(
                "{}: {} messages repeated a stamp; the first of each was kept",
                source.describe(),
                before - samples.len()
            ));
        }
        if samples.len() < 3 {
            return Err(Error::Bag {
                path: self.path.clone(),
                message: format!(
                    "the {role} stream ({}) has {} poses; hand-eye calibration needs at least \
                     3{}",
                    source.describe(),
                    samples.len(),
                    context
                        .iter()
                        .chain(&warnings)
                        .map(|w| format!("; {w}"))
                        .collect::<String>()
                ),
            });
        }
        let poses = samples
            .into_iter()
            .enumerate()
            .map(|(k, (t, pose))| StampedPose {
                time: Some(t),
                pose,
                line: k + 1,
                key: None,
            })
            .collect();
        crate::pose::finish(&self.path, Format::Rosbag2, poses, warnings, 1.0)
    }
}

/// tf's frame names with the leading slash ROS 1 used, which tf2 ignores.
fn frame(name: &str) -> &str {
    name.strip_prefix('/').unwrap_or(name)
}

/// Refuses a topic that the bag does not have or whose messages are no poses.
fn check_topic(wanted: &str, role: &str, topics: &[Topic]) -> std::result::Result<(), String> {
    let poses: Vec<String> = topics
        .iter()
        .filter(|t| is_cdr(t) && Kind::of(&t.type_name).is_some_and(|k| k != Kind::TfMessage))
        .map(|t| format!("{} ({})", t.name, t.type_name))
        .collect();
    let listed = if poses.is_empty() {
        "it has no topic of poses".to_string()
    } else {
        format!("its topics of poses are {}", poses.join(", "))
    };
    let Some(topic) = topics.iter().find(|t| t.name == wanted) else {
        return Err(format!(
            "has no topic `{wanted}` for the {role} poses; {listed}"
        ));
    };
    let kind = Kind::of(&topic.type_name);
    if topic.type_name.is_empty() {
        return Err(format!(
            "the topic `{wanted}` has no message type (its schema is missing): the bag is \
             damaged or not made by rosbag2; {listed}"
        ));
    }
    if !is_cdr(topic) {
        return Err(format!(
            "the topic `{wanted}` is encoded as `{}`, not CDR: handeye reads ROS 2 bags \
             (convert a ROS 1 bag with `rosbags-convert`)",
            topic.encoding
        ));
    }
    match kind {
        Some(Kind::TfMessage) => Err(format!(
            "`{wanted}` is tf ({}): name two of its frames with --{role}-tf PARENT:CHILD \
             instead",
            topic.type_name
        )),
        None => {
            let names: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
            Err(format!(
                "the topic `{wanted}` holds {}, which is no pose; handeye reads {}; {listed}",
                topic.type_name,
                names.join(", ")
            ))
        }
        Some(_) => Ok(()),
    }
}

/// Whether a topic's messages are CDR, as every ROS 2 bag's are.
fn is_cdr(topic: &Topic) -> bool {
    topic.encoding.eq_ignore_ascii_case("cdr")
}

/// The poses of one topic as they are read.
#[derive(Default)]
struct TopicSamples {
    poses: Vec<(f64, Isometry3<f64>)>,
    /// The parent and child frame of the first message.
    frames: (String, String),
    /// Messages whose parent frame is not the first message's.
    other_frames: usize,
}

impl TopicSamples {
    fn add(
        &mut self,
        kind: Kind,
        topic: &Topic,
        receive_ns: u64,
        data: &[u8],
        bad: &mut BadMessages,
    ) -> std::result::Result<(), String> {
        let samples = match cdr::decode(kind, data) {
            Ok(samples) => samples,
            Err(why) => {
                bad.note(&topic.name, why);
                return Ok(());
            }
        };
        for s in samples {
            if self.poses.len() >= MAX_TOPIC_POSES {
                return Err(format!(
                    "the topic {} holds more than {MAX_TOPIC_POSES} poses, the most handeye \
                     reads: cut the bag to the calibration (`ros2 bag convert`)",
                    topic.name
                ));
            }
            match s.pose() {
                Ok(pose) => {
                    if self.poses.is_empty() {
                        self.frames = (frame(&s.parent).to_string(), frame(&s.child).to_string());
                    } else if frame(&s.parent) != self.frames.0 {
                        self.other_frames += 1;
                    }
                    let stamp = if s.unstamped {
                        bad.unstamped(&topic.name);
                        receive_ns as f64 * 1e-9
                    } else {
                        s.stamp_s
                    };
                    self.poses.push((stamp, pose));
                }
                Err(why) => bad.note(&topic.name, why),
            }
        }
        Ok(())
    }
}

/// Messages that were no poses, or carried no stamp, counted per topic for one warning each.
#[derive(Default)]
struct BadMessages {
    /// Topic → (count, the first reason).
    dropped: std::collections::BTreeMap<String, (usize, String)>,
    /// Topic → messages stamped zero, given their receive time instead.
    unstamped: std::collections::BTreeMap<String, usize>,
}

impl BadMessages {
    fn note(&mut self, topic: &str, why: String) {
        self.dropped.entry(topic.to_string()).or_insert((0, why)).0 += 1;
    }

    fn unstamped(&mut self, topic: &str) {
        *self.unstamped.entry(topic.to_string()).or_default() += 1;
    }

    fn warnings(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .dropped
            .iter()
            .map(|(topic, (n, why))| {
                format!("{topic}: {n} messages were no pose and were left out (the first: {why})")
            })
            .collect();
        out.extend(self.unstamped.iter().map(|(topic, n)| {
            format!(
                "{topic}: {n} messages have a zero header stamp; their receive time was used \
                 instead, which lags by the transport's delay"
            )
        }));
        out
    }
}

/// A rosbag2 folder's `metadata.yaml` (at most 1 MiB: it lists topics and files), if any.
fn read_metadata(folder: &Path) -> Option<String> {
    // Only a regular file is opened: a FIFO would block until a writer comes.
    if !std::fs::metadata(folder.join("metadata.yaml")).is_ok_and(|m| m.is_file()) {
        return None;
    }
    let bytes =
        crate::pose::read_bounded_to(&folder.join("metadata.yaml"), 1 << 20, "metadata").ok()?;
    String::from_utf8(bytes).ok()
}

/// The files a rosbag2 `metadata.yaml` lists under `relative_file_paths`, beside it. The
/// list is read line by line as rosbag2 writes it (`- name` items), not by a YAML parser: the
/// file is untrusted and only this list is needed.
fn listed_files(metadata: &str, folder: &Path) -> Vec<PathBuf> {
    let mut lines = metadata
        .lines()
        .skip_while(|l| l.trim() != "relative_file_paths:");
    let _ = lines.next();
    lines
        .map_while(|l| l.trim().strip_prefix("- "))
        .map(|p| p.trim().trim_matches(|c| c == '"' || c == '\''))
        // Names only: a path out of the folder is not the bag's.
        .filter(|p| !p.contains('/') && !p.contains('\\') && *p != ".." && *p != ".")
        .map(|p| folder.join(p))
        .collect()
}

impl BagInfo {
    /// A likely hand and eye source, for the example `bag info` prints and the window's first
    /// choice: the hand the longest moving chain of the largest tf tree (root to leaf), the
    /// eye the first topic of poses, else a moving leaf pair off the hand's chain.
    pub fn suggest<'a>(&'a self) -> (Option<Source>, Option<Source>) {
        use std::collections::{HashMap, HashSet};
        let parent_of: HashMap<&str, &FramePair> =
            self.pairs.iter().map(|p| (p.child.as_str(), p)).collect();
        let parents: HashSet<&str> = self.pairs.iter().map(|p| p.parent.as_str()).collect();
        // Each frame's depth below its root and whether an edge above it moves, walked once
        // per frame (memoised), so a tree of thousands of frames costs their number.
        let mut memo: HashMap<&str, (usize, bool)> = HashMap::new();
        for start in parent_of.keys() {
            let mut path: Vec<&str> = Vec::new();
            let mut seen: HashSet<&str> = HashSet::new();
            let mut at = *start;
            let base = loop {
                if let Some(known) = memo.get(at) {
                    break *known;
                }
                let Some(edge) = parent_of.get(at).filter(|_| seen.insert(at)) else {
                    break (0, false);
                };
                path.push(at);
                at = edge.parent.as_str();
            };
            let (mut depth, mut moving) = base;
            for frame in path.into_iter().rev() {
                depth += 1;
                moving |= parent_of.get(frame).is_some_and(|e| !e.is_static);
                memo.insert(frame, (depth, moving));
            }
        }
        let leaf = memo
            .iter()
            .filter(|(frame, (_, moving))| *moving && !parents.contains(*frame))
            .max_by(|a, b| a.1.0.cmp(&b.1.0).then_with(|| b.0.cmp(a.0)))
            .map(|(frame, _)| *frame);
        // The leaf's chain up to the root.
        let hand_chain: Option<Vec<&str>> = leaf.map(|leaf| {
            let mut chain = vec![leaf];
            let mut seen: HashSet<&str> = [leaf].into();
            while let Some(edge) = chain.last().and_then(|f| parent_of.get(f)) {
                if !seen.insert(edge.parent.as_str()) {
                    break;
                }
                chain.push(&edge.parent);
            }
            chain
        });
        let is_parent = |frame: &str| parents.contains(frame);
        // The chain's top is where its motion starts: static edges above it (a world frame
        // over the robot's base) are left off.
        let hand = hand_chain.as_ref().and_then(|chain| {
            let top = chain
                .iter()
                .zip(chain.iter().skip(1))
                .rev()
                .find(|(child, _)| parent_of.get(*child).is_some_and(|e| !e.is_static))
                .map(|(_, parent)| *parent)?;
            Some(Source::Tf {
                parent: top.to_string(),
                child: chain.first()?.to_string(),
            })
        });
        let on_chain: HashSet<&str> = hand_chain.iter().flatten().copied().collect();
        let on_hand = |frame: &str| on_chain.contains(frame);
        let eye = self
            .topics
            .iter()
            .find(|t| t.messages > 0 && t.kind().is_some_and(|k| k != Kind::TfMessage))
            .map(|t| Source::Topic(t.topic.name.clone()))
            .or_else(|| {
                // A moving leaf pair in another tree than the hand's (the marker detector's
                // camera → pattern), else any moving leaf pair off the hand's chain.
                let root_of = |frame: &'a str| -> &'a str {
                    let mut at = frame;
                    let mut seen: HashSet<&str> = [frame].into();
                    while let Some(edge) = parent_of.get(at) {
                        if !seen.insert(edge.parent.as_str()) {
                            break;
                        }
                        at = &edge.parent;
                    }
                    at
                };
                let leaves = || {
                    self.pairs
                        .iter()
                        .filter(|p| !p.is_static && !is_parent(&p.child) && !on_hand(&p.child))
                };
                leaves()
                    .find(|p| !on_hand(root_of(&p.parent)))
                    .or_else(|| leaves().next())
                    .map(|p| Source::Tf {
                        parent: p.parent.clone(),
                        child: p.child.clone(),
                    })
            });
        // A name no bag stream may have (control characters) is not suggested.
        let fits = |s: &Source| s.validate().is_ok();
        let (hand, eye) = (hand.filter(fits), eye.filter(fits));
        (hand, eye)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topic(name: &str, type_name: &str, encoding: &str) -> Topic {
        Topic {
            name: name.into(),
            type_name: type_name.into(),
            encoding: encoding.into(),
        }
    }

    #[test]
    fn a_topic_of_another_encoding_or_without_a_type_is_named_as_such() {
        let topics = [
            topic("/pose", "geometry_msgs/PoseStamped", "ros1"),
            topic("/bare", "", "cdr"),
            topic("/aruco/pose", "geometry_msgs/msg/PoseStamped", "cdr"),
        ];
        let e = check_topic("/pose", "eye", &topics).unwrap_err();
        assert!(e.contains("encoded as `ros1`, not CDR"), "{e}");
        let e = check_topic("/bare", "eye", &topics).unwrap_err();
        assert!(e.contains("no message type"), "{e}");
        assert!(check_topic("/aruco/pose", "eye", &topics).is_ok());
        // Only the CDR topic is offered.
        let e = check_topic("/nope", "eye", &topics).unwrap_err();
        assert!(e.ends_with("its topics of poses are /aruco/pose (geometry_msgs/msg/PoseStamped)"));
    }

    fn pair(parent: &str, child: &str, is_static: bool) -> FramePair {
        FramePair {
            parent: parent.into(),
            child: child.into(),
            count: if is_static { 1 } else { 100 },
            is_static,
            rate_hz: (!is_static).then_some(100.0),
        }
    }

    #[test]
    fn the_suggestion_is_the_longest_moving_chain_below_its_static_top() {
        // world -static-> base -> link_1 -> … -> link_5000 -static-> tool, and a camera tree.
        let mut pairs = vec![pair("world", "base", true), pair("base", "link_1", false)];
        for k in 1..5000 {
            pairs.push(pair(
                &format!("link_{k}"),
                &format!("link_{}", k + 1),
                false,
            ));
        }
        pairs.push(pair("link_5000", "tool", true));
        pairs.push(pair("base", "short", false));
        pairs.push(pair("camera", "tag", false));
        let info = BagInfo {
            storage: Storage::Mcap,
            files: Vec::new(),
            bytes: 0,
            topics: Vec::new(),
            pairs,
            warnings: Vec::new(),
        };
        let (hand, eye) = info.suggest();
        assert_eq!(
            hand,
            Some(Source::Tf {
                parent: "base".into(),
                child: "tool".into()
            })
        );
        assert_eq!(
            eye,
            Some(Source::Tf {
                parent: "camera".into(),
                child: "tag".into()
            })
        );
    }

    #[test]
    fn a_frame_under_two_parents_is_named_among_the_frames() {
        let mut tree = tf::TfTree::default();
        tree.add("base", "tool0", 0.0, Isometry3::identity(), false)
            .unwrap();
        tree.add("odom", "tool0", 0.1, Isometry3::identity(), false)
            .unwrap();
        assert!(tree.frames().contains("odom"));
        let e = tree.lookup("odom", "tool0").unwrap_err();
        assert!(e.contains("two parents"), "{e}");
    }
}
