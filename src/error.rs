//! Typed errors of the library. Every variant that comes from a file names the file (and the
//! line, where there is one) and says what the user can do about it.

use std::path::PathBuf;

/// Everything that can go wrong between reading poses and exporting a result.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read at all.
    #[error("{path}: cannot read the file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A line that is not what the format expects (line 0: the file as a whole).
    #[error("{}{}: {message}", path.display(), at_line(*line))]
    Parse {
        /// The file.
        path: PathBuf,
        /// One-based line number.
        line: usize,
        /// What was expected and what to do.
        message: String,
    },
    /// An output that cannot or must not be written.
    #[error("{}: {message}", path.display())]
    Output {
        /// The output path given.
        path: PathBuf,
        /// Why, and what to do.
        message: String,
    },
    /// The format could not be recognised from the content.
    #[error(
        "{path}:{line}: unknown pose format: expected 8 numbers `timestamp tx ty tz qx qy qz qw` \
         (TUM, or comma separated), a header naming the columns, 12/16 numbers of a 3×4/4×4 \
         matrix (13/17 with a timestamp), or OpenCV, MoveIt, easy_handeye2 or ViSP YAML; pass \
         --format tum|csv|table|matrix|opencv|moveit|easy-handeye|visp if the file is one of \
         those"
    )]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// The first data line, which did not match any format.
        line: usize,
    },
    /// Too few poses to form two relative motions.
    #[error("{path}: only {count} poses; hand-eye calibration needs at least 3")]
    TooFewPoses {
        /// The file.
        path: PathBuf,
        /// How many poses it held.
        count: usize,
    },
    /// Hand and eye have different lengths and no timestamps to pair them by.
    #[error(
        "hand file {hand} has {hand_count} poses, eye file {eye} has {eye_count}, and they carry \
         no timestamps to pair them by: give both files timestamps or the same number of poses"
    )]
    LengthMismatch {
        /// Hand file.
        hand: PathBuf,
        /// Poses in the hand file.
        hand_count: usize,
        /// Eye file.
        eye: PathBuf,
        /// Poses in the eye file.
        eye_count: usize,
    },
    /// Only one of the two files has timestamps, and their lengths differ.
    #[error(
        "{with_times} has timestamps and {without_times} has none, and their pose counts differ: \
         give both files timestamps"
    )]
    MixedTimestamps {
        /// The file with timestamps.
        with_times: PathBuf,
        /// The file without.
        without_times: PathBuf,
    },
    /// The hand stream is far too sparse for the eye poses paired with it.
    #[error(
        "{eye_poses} eye poses of {eye} would be paired with hand poses interpolated between \
         only {hand_samples} samples of {hand}: most hand poses would be made up; record the \
         hand poses at a higher rate (at least a twentieth of the camera's)"
    )]
    SparseHand {
        /// Hand file.
        hand: PathBuf,
        /// Eye file.
        eye: PathBuf,
        /// Hand samples among the paired eye poses.
        hand_samples: usize,
        /// Eye poses paired.
        eye_poses: usize,
    },
    /// One stream turns far less than the other: no rigid motion does that.
    #[error("{0}")]
    RotationsDisagree(String),
    /// Too few frames could be paired (the files themselves may hold many poses).
    #[error(
        "only {paired} frame(s) of {hand} and {eye} could be paired, and hand-eye calibration \
         needs at least 3: check that the files belong together, their time offset \
         (--time-offset) and --max-gap"
    )]
    TooFewPaired {
        /// Hand file.
        hand: PathBuf,
        /// Eye file.
        eye: PathBuf,
        /// Frames paired.
        paired: usize,
    },
    /// The hand and eye files hold the same poses.
    #[error(
        "the hand input {hand} and the eye input {eye} hold the same poses: give the eye \
         poses' file or folder (the camera's poses against the pattern) as --eye (--samples \
         takes a file that holds both streams: OpenCV, MoveIt or easy_handeye2)"
    )]
    SameStreams {
        /// Hand file.
        hand: PathBuf,
        /// Eye file.
        eye: PathBuf,
    },
    /// One file holds the other's poses inverted, pose by pose.
    #[error(
        "the eye input {eye} holds the poses of the hand input {hand} inverted, pose by pose: \
         both describe one body's motion, and X would come out as the identity; give the eye \
         poses' file or folder (the camera's poses against the pattern) as --eye"
    )]
    InvertedStreams {
        /// Hand file.
        hand: PathBuf,
        /// Eye file.
        eye: PathBuf,
    },
    /// The time spans of the streams differ by a factor of a time unit.
    #[error(
        "the timestamps of {longer} span {longer_span:.6} and those of {shorter} span \
         {shorter_span:.6}, about {factor} times less: one file's timestamps are in other units \
         (milliseconds against seconds?); convert them to seconds"
    )]
    TimeUnits {
        /// The file with the longer span.
        longer: PathBuf,
        /// The file with the shorter span.
        shorter: PathBuf,
        /// Its span in its own units.
        longer_span: f64,
        /// The shorter span.
        shorter_span: f64,
        /// The factor in words.
        factor: String,
    },
    /// The hand and eye streams share no time.
    #[error(
        "no eye pose of {eye} ({eye_start:.3} s to {eye_end:.3} s) lies within the time range of \
         {hand} ({hand_start:.3} s to {hand_end:.3} s){gap_note}: {}check that both files use \
         the same clock",
        if gap_note.is_empty() { "" } else { "raise --max-gap, or " }
    )]
    NoOverlap {
        /// Hand file.
        hand: PathBuf,
        /// First hand timestamp.
        hand_start: f64,
        /// Last hand timestamp.
        hand_end: f64,
        /// Eye file.
        eye: PathBuf,
        /// First eye timestamp.
        eye_start: f64,
        /// Last eye timestamp.
        eye_end: f64,
        /// Extra words when --max-gap dropped the poses.
        gap_note: String,
    },
    /// Pre-selection by rotation angle left nothing (or too little) to calibrate with.
    #[error(
        "the rotation-angle threshold θt = {theta}° left {kept} of {total} relative motions; \
         at least 2 are needed: lower θt (--theta-t) or record larger rotations",
        theta = crate::numeric::short_number(*theta_t_deg)
    )]
    TooFewMotions {
        /// The threshold in degrees.
        theta_t_deg: f64,
        /// Motions that survived.
        kept: usize,
        /// Motions before pre-selection.
        total: usize,
    },
    /// The consistency filter rejected nearly every motion that θt kept.
    #[error(
        "the consistency filter left {kept} of the {preselected} motions that θt kept (tolerances \
         {angle} between hand and eye rotation angles, {pitch} between screw pitches); at least \
         2 are needed: raise --max-angle-gap / --max-pitch-gap (or leave them to the data), or \
         pass --no-consistency",
        angle = crate::numeric::short_number(*angle_deg) + "°",
        pitch = crate::numeric::short_number(*pitch)
    )]
    TooFewConsistent {
        /// Motions that passed θt.
        preselected: usize,
        /// Motions left.
        kept: usize,
        /// The angle tolerance, degrees.
        angle_deg: f64,
        /// The pitch tolerance, in the input's unit.
        pitch: f64,
    },
    /// The time offset between the streams could not be estimated.
    #[error("{0}")]
    TimeOffset(String),
    /// Exhaustive search would take hours.
    #[error(
        "exhaustive search over {motions} pre-selected motions would score {pairs:.2e} pairs, \
         more than the {limit:.0e} it is allowed (a few seconds): use --select vq, raise θt \
         (--theta-t), or use fewer frames (--every K)"
    )]
    TooManyPairs {
        /// Pre-selected motions.
        motions: usize,
        /// Pairs of them.
        pairs: f64,
        /// The most pairs exhaustive search scores.
        limit: f64,
    },
    /// Too many frames to hold all their relative motions in memory.
    #[error(
        "{frames} frames give {motions} relative motions, more than handeye holds in memory \
         ({limit} frames): keep every k-th frame with --every K (K = {every} fits), or use a \
         shorter recording",
        motions = frames * (frames - 1) / 2,
        every = frames.div_ceil(*limit)
    )]
    TooManyFrames {
        /// Paired frames.
        frames: usize,
        /// The most frames allowed.
        limit: usize,
    },
    /// An output would replace one of the calibration's input files.
    #[error(
        "{path} is an input of this calibration, and handeye never writes its inputs: choose \
         another file name"
    )]
    WouldOverwriteInput {
        /// The output path given.
        path: PathBuf,
    },
    /// The motions do not determine X.
    #[error("degenerate motion set: {0}")]
    Degenerate(String),
    /// A parameter is out of its range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// A ROS 2 bag that cannot be read, or does not hold what was asked of it.
    #[error("{}: {message}", path.display())]
    Bag {
        /// The bag (its folder or its file).
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// A ground-truth or result JSON file that does not have the expected shape.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// `:line` after a file name, or nothing for an error about the whole file.
fn at_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

/// Result type of the library.
pub type Result<T> = std::result::Result<T, Error>;
