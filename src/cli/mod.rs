//! Command-line front end: the arguments shared by the subcommands, loading of the inputs, and
//! dispatch. Each subcommand lives in its own file.

/// `eprintln!` that never panics: a closed or full stderr loses the message, not the run.
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// `print!` that never panics: see [`write_stdout`].
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*))?
    };
}

/// `println!` that never panics: see [`write_stdout`].
macro_rules! sayln {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*)))?
    };
}

mod bag;
mod calibrate;
mod plot;
mod sweep;
mod synth;
mod table;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use handeye::Config;
use handeye::config::TimeOffset;
use handeye::consistency::ConsistencyConfig;
use handeye::detect::{Declared, Mode};
use handeye::evaluate::EvalConfig;
use handeye::input::{InputFile, InputRole, InputText, Reading};
use handeye::motion::Side;
use handeye::named::Named;
use handeye::pose::{
    self, AngleUnit, EyeConvention, Format, HandConvention, QuatOrder, ReadOptions, Setup,
};
use handeye::recording::Unasked;
use handeye::recording::{Interpretation, Recording};
use handeye::select::{LbgConfig, Method, Metric};
use handeye::solve::Solver;
use handeye::solve::robust::RobustConfig;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Isometry3;

#[derive(Parser)]
#[command(
    name = "handeye",
    version,
    about = "Hand-eye calibration (A X = X B) with automatic data selection by vector quantization",
    long_about = "Hand-eye calibration (A X = X B) with automatic data selection by vector \
                  quantization (Schmidt, Vogt, Niemann 2004).\n\nEvery transform is named a_from_b: \
                  it maps coordinates in frame b into frame a. Hand poses are base_from_gripper and \
                  eye poses camera_from_target unless --hand-poses / --eye-poses say otherwise."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Calibrate: print X and its errors, optionally write the result JSON.
    Calibrate(calibrate::Args),
    /// The paper's Table 1: temporal, exhaustive, vq and all with the same parameters.
    Table(table::Args),
    /// The paper's Fig. 3/4: errors against codebook size, as CSV and a plot.
    Sweep(sweep::Args),
    /// Write a synthetic hand-held sequence with a known X.
    Synth(synth::Args),
    /// ROS 2 bags: `bag info BAG` lists topics, rates and tf frame pairs.
    Bag(bag::Args),
    /// Open the app (the default with no arguments), optionally with files.
    #[cfg(feature = "gui")]
    Gui(GuiArgs),
    /// Without the app, `gui` says so instead of being an unknown command.
    #[cfg(not(feature = "gui"))]
    #[command(hide = true)]
    Gui {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
        rest: Vec<String>,
    },
}

#[cfg(feature = "gui")]
#[derive(clap::Args, Default)]
struct GuiArgs {
    /// Hand poses to open instead of the bundled sample.
    #[arg(long, value_name = "FILE")]
    hand: Option<PathBuf>,
    /// Eye poses to open instead of the bundled sample.
    #[arg(long, value_name = "FILE")]
    eye: Option<PathBuf>,
    /// A ground truth to open.
    #[arg(long, value_name = "FILE")]
    truth: Option<PathBuf>,
    /// Follow the hand and eye files as they are written (File ▸ Follow files).
    #[arg(long, requires_all = ["hand", "eye"])]
    follow: bool,
    /// A ROS 2 bag to open (its folder, or the .mcap or .db3 file): it opens to the picker
    /// of its frame pairs and topics.
    #[arg(long, value_name = "BAG", conflicts_with_all = ["hand", "eye", "follow"])]
    bag: Option<PathBuf>,
}

/// Opens the window; returns when it is closed.
#[cfg(feature = "gui")]
fn gui(args: GuiArgs) -> Result<()> {
    crate::app::launch(crate::app::Launch {
        // The bag's picker reads both streams; opened as the hand, it opens to the picker.
        hand: args.hand.or(args.bag),
        eye: args.eye,
        truth: args.truth,
        follow: args.follow,
    })
}

/// Without the app, no arguments print the commands.
#[cfg(not(feature = "gui"))]
fn no_window() -> Result<()> {
    use clap::CommandFactory;
    Cli::command().print_help()?;
    note!(
        "\nthis handeye was built without its window (the cargo feature `gui`): use the commands \
         above"
    );
    Ok(())
}

/// Writes to stdout. A reader that went away (`| head`) ends the printing, not the run, so
/// the outputs are still written; a full or failing device is an error that says so.
pub fn write_stdout(args: std::fmt::Arguments<'_>) -> Result<()> {
    use std::io::Write as _;
    match std::io::stdout().lock().write_fmt(args) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e).context(
            "cannot write to the standard output (a full disk, or a closed file?): redirect it \
             elsewhere or pass -q",
        ),
        _ => Ok(()),
    }
}

/// Runs the command line and turns an error into one line on stderr and exit code 1 (usage
/// errors are the argument parser's: exit code 2, with the usage).
pub fn run() -> ExitCode {
    let result = match Cli::try_parse() {
        Ok(cli) => dispatch(cli),
        Err(e) => e.exit(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            // A typed error often carries its source's words already: say them once.
            let mut line = String::new();
            for cause in error.chain().map(|c| c.to_string()) {
                if !line.contains(&cause) {
                    if !line.is_empty() {
                        line.push_str(": ");
                    }
                    line.push_str(&cause);
                }
            }
            note!("error: {}", pose::printable(&line));
            ExitCode::FAILURE
        }
    }
}

/// Runs the command line on given arguments (the first is the program name).
#[cfg(all(test, feature = "gui"))]
pub fn run_args<I: IntoIterator<Item = T>, T: Into<std::ffi::OsString> + Clone>(
    args: I,
) -> Result<()> {
    dispatch(Cli::try_parse_from(args)?)
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Calibrate(args)) => calibrate::run(args),
        Some(Command::Table(args)) => table::run(args),
        Some(Command::Sweep(args)) => sweep::run(args),
        Some(Command::Synth(args)) => synth::run(args),
        Some(Command::Bag(args)) => bag::run(args),
        #[cfg(feature = "gui")]
        Some(Command::Gui(args)) => gui(args),
        #[cfg(feature = "gui")]
        None => gui(GuiArgs::default()),
        #[cfg(not(feature = "gui"))]
        None => no_window(),
        #[cfg(not(feature = "gui"))]
        Some(Command::Gui { .. }) => anyhow::bail!(
            "this handeye was built without its window (the cargo feature `gui`): build it with \
             the default features (`cargo build --release`), or use the commands of `handeye \
             --help`"
        ),
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum UnitArg {
    M,
    Cm,
    Mm,
}

impl UnitArg {
    /// The factor to millimetres.
    fn to_mm(self) -> f64 {
        match self {
            UnitArg::M => 1000.0,
            UnitArg::Cm => 10.0,
            UnitArg::Mm => 1.0,
        }
    }
}

/// The input files and how to read them.
#[derive(clap::Args)]
struct InputArgs {
    /// Hand poses (robot or tracker): a file, or a directory of ViSP pose files.
    #[arg(long, value_name = "FILE", required_unless_present_any = ["samples", "session", "bag"])]
    hand: Option<PathBuf>,
    /// Eye poses (camera against the calibration pattern): a file or a ViSP directory.
    #[arg(long, value_name = "FILE", required_unless_present_any = ["samples", "session", "bag"])]
    eye: Option<PathBuf>,
    /// A ROS 2 bag (the folder `ros2 bag record` made, or its .mcap or .db3 file), MCAP or
    /// SQLite: the hand and eye poses are read from it as --hand-tf or --hand-topic and
    /// --eye-tf or --eye-topic say, stamped by their message headers, in metres.
    #[arg(long, value_name = "BAG", conflicts_with_all = ["hand", "eye", "samples"])]
    bag: Option<PathBuf>,
    /// From a bag: the hand poses as the transform between two tf frames, PARENT:CHILD (the
    /// pose of CHILD in PARENT, such as base_link:tool0), composed along the tf tree at each
    /// stamp with /tf_static applied.
    #[arg(long, value_name = "PARENT:CHILD", value_parser = parse_tf, requires = "bag", conflicts_with = "hand_topic")]
    hand_tf: Option<handeye::bag::Source>,
    /// From a bag: the hand poses from a topic of PoseStamped, PoseWithCovarianceStamped,
    /// TransformStamped or Odometry (an optical tracker's pose topic).
    #[arg(long, value_name = "TOPIC", requires = "bag")]
    hand_topic: Option<String>,
    /// From a bag: the eye poses as the transform between two tf frames, PARENT:CHILD (such
    /// as camera_optical_frame:target, the pattern in the camera).
    #[arg(long, value_name = "PARENT:CHILD", value_parser = parse_tf, requires = "bag", conflicts_with = "eye_topic")]
    eye_tf: Option<handeye::bag::Source>,
    /// From a bag: the eye poses from a topic of poses (a marker detector's, such as
    /// /aruco/pose).
    #[arg(long, value_name = "TOPIC", requires = "bag")]
    eye_topic: Option<String>,
    /// A session file. With --hand/--eye (or --samples, or --bag), `calibrate` saves the session there:
    /// inputs with SHA-256, reading options, parameters, result. Alone, the inputs, reading
    /// options and parameters come from the session (parameter flags are then ignored), and
    /// inputs changed since it was saved are named.
    #[arg(long, value_name = "FILE")]
    session: Option<PathBuf>,
    /// One file with both streams (OpenCV T1_/T2_, MoveIt or easy_handeye2 samples): the same
    /// as giving it as --hand and --eye.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["hand", "eye"])]
    samples: Option<PathBuf>,
    /// File layout, detected from the content when not given: tum, csv, table, matrix, opencv,
    /// moveit, easy-handeye or visp.
    #[arg(long, value_parser = parse_format)]
    format: Option<Format>,
    /// Quaternion order in TUM and headerless CSV lines.
    #[arg(long, value_parser = choice::<QuatOrder>(), default_value = "xyzw")]
    quat_order: QuatOrder,
    /// Unit of `roll pitch yaw` columns.
    #[arg(long, value_parser = choice::<AngleUnit>(), default_value = "deg")]
    angles: AngleUnit,
    /// How `roll pitch yaw` (about x, y, z) compose, leftmost factor first: zyx is
    /// R = Rz(yaw) Ry(pitch) Rx(roll).
    #[arg(long, default_value = "zyx", value_parser = parse_euler_order)]
    euler_order: [u8; 3],
    /// Length unit of the hand translations; with --eye-units both are converted to mm (not
    /// with --bag: a bag's lengths are metres).
    #[arg(long, value_enum, value_name = "UNIT", conflicts_with = "bag")]
    hand_units: Option<UnitArg>,
    /// Length unit of the eye translations; with --hand-units both are converted to mm (not
    /// with --bag).
    #[arg(long, value_enum, value_name = "UNIT", conflicts_with = "bag")]
    eye_units: Option<UnitArg>,
    /// Multiply the hand translations by this factor (after --hand-units).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR", value_parser = parse_scale, allow_negative_numbers = true)]
    hand_scale: f64,
    /// Multiply the eye translations by this factor (after --eye-units).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR", value_parser = parse_scale, allow_negative_numbers = true)]
    eye_scale: f64,
    /// Direction of the hand poses in the file [default: detected, else base_from_gripper].
    #[arg(long, value_parser = choice::<HandConvention>())]
    hand_poses: Option<HandConvention>,
    /// Direction of the eye poses in the file [default: detected, else camera_from_target].
    #[arg(long, value_parser = choice::<EyeConvention>())]
    eye_poses: Option<EyeConvention>,
    /// Camera on the gripper (result gripper_from_camera) or fixed (result base_from_camera)
    /// [default: detected when the data can tell, else eye-in-hand].
    #[arg(long, value_parser = choice::<Setup>())]
    setup: Option<Setup>,
    /// Drop eye poses further than this from a hand sample when pairing by time, seconds.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    max_gap: Option<f64>,
    /// Keep every K-th paired frame (recordings too long for all N(N-1)/2 motions).
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = parse_every, allow_negative_numbers = true)]
    every: u64,
    /// `auto` (default): detect what --hand-poses, --eye-poses and --setup do not say: the
    /// pose directions by the calibration residual, and between readings that fit equally
    /// well by plausibility (see the README); `given`: read the poses as the flags (and their
    /// defaults) say, with a warning when another reading fits better.
    #[arg(long, value_parser = choice::<Mode>(), default_value = "auto")]
    conventions: Mode,
    /// Seconds to add to the eye timestamps to put them on the hand clock (negative numbers
    /// too), or `auto` to estimate them from the calibration residual. Without it, streams
    /// whose timestamps differ (two clocks) are aligned as with `auto`, others paired as they
    /// are.
    #[arg(long, value_name = "auto|SECONDS", value_parser = parse_time_offset, allow_negative_numbers = true)]
    time_offset: Option<TimeOffset>,
    /// A ground-truth X (JSON with "gripper_from_camera": {"matrix": ...}) for the gt errors.
    #[arg(long, value_name = "FILE")]
    truth: Option<PathBuf>,
    /// No progress bars, no summary.
    #[arg(long, short)]
    quiet: bool,
}

/// Parameters of pre-selection, selection, solver and evaluation.
#[derive(clap::Args)]
struct MethodArgs {
    /// Pre-selection threshold θt: keep rotation angles in (θt, 180°-θt), degrees.
    #[arg(
        long = "theta-t",
        default_value_t = 15.0,
        value_name = "DEGREES",
        allow_negative_numbers = true
    )]
    theta_t: f64,
    /// Exhaustive search keeps this many pairs [default: the codebook size].
    #[arg(long, value_parser = parse_whole::<usize>, allow_negative_numbers = true)]
    pairs: Option<usize>,
    /// Exhaustive search: use each motion once even when it is in several kept pairs.
    #[arg(long)]
    dedup: bool,
    /// Whose rotation axes are clustered and scored.
    #[arg(long, value_parser = choice::<Side>(), default_value = "eye")]
    axes: Side,
    /// Solver of A X = X B.
    #[arg(long, value_parser = choice::<Solver>(), default_value = "daniilidis")]
    solver: Solver,
    /// Seed of the LBG codebook splitting.
    #[arg(long, default_value_t = 1, value_parser = parse_whole::<u64>, allow_negative_numbers = true)]
    seed: u64,
    /// Random relative movements per evaluation repetition (Table 1).
    #[arg(long, default_value_t = 100, value_parser = parse_whole::<usize>, allow_negative_numbers = true)]
    movements: usize,
    /// Evaluation repetitions averaged (Table 1).
    #[arg(long, default_value_t = 100, value_parser = parse_whole::<usize>, allow_negative_numbers = true)]
    repetitions: usize,
    /// LBG stops when distortion falls by less than this fraction.
    #[arg(long, default_value_t = LbgConfig::default().threshold, allow_negative_numbers = true)]
    lbg_threshold: f64,
    /// Train every LBG stage on all axes to the full threshold, as the paper does (slower; by
    /// default the coarse stages use a strided sample of about 8 axes per cell and stop at a
    /// 3 % decrease, and only the last one trains on all axes to the threshold; from 512 axes
    /// per codevector on, the last stage trains on a weighted summary of about 128 bins per
    /// codevector, the earlier ones on coarser summaries of about 32, and the codebook is then
    /// applied to every axis).
    #[arg(long)]
    lbg_all_points: bool,
    /// Keep motions whose hand and eye rotation angles or screw pitches disagree.
    #[arg(long)]
    no_consistency: bool,
    /// Consistency filter: reject motions whose hand and eye rotation angles differ by more
    /// than this [default: 5 robust standard deviations of the data's own gaps].
    #[arg(long, value_name = "DEGREES", allow_negative_numbers = true)]
    max_angle_gap: Option<f64>,
    /// Consistency filter: reject motions whose screw pitches differ by more than this, in the
    /// input's length unit [default: 5 robust standard deviations].
    #[arg(long, value_name = "LENGTH", allow_negative_numbers = true)]
    max_pitch_gap: Option<f64>,
    /// RANSAC over the selected motions (minimal sets of two), then a fit on the inliers.
    #[arg(long)]
    robust: bool,
    /// RANSAC inlier threshold on the rotation residual [default: 4 σ of the data's noise].
    #[arg(long, value_name = "DEGREES", allow_negative_numbers = true)]
    inlier_rotation: Option<f64>,
    /// RANSAC inlier threshold on the translation residual, in the input's length unit
    /// [default: 4 σ of the data's noise].
    #[arg(long, value_name = "LENGTH", allow_negative_numbers = true)]
    inlier_translation: Option<f64>,
    /// Refine X by Levenberg-Marquardt on the rotation and translation residuals of the
    /// selected motions (before the final fit over all frames).
    #[arg(long)]
    refine: bool,
    /// Report X as the selection's solver gives it, as the paper does, without the final
    /// robust fit of X over every frame.
    #[arg(long)]
    no_frame_fit: bool,
}

impl MethodArgs {
    fn config(
        &self,
        input: &InputArgs,
        codebook: usize,
        metric: Option<Metric>,
        select: Method,
    ) -> Config {
        Config {
            conventions: input.declared().with_defaults(),
            theta_t_deg: self.theta_t,
            select,
            codebook,
            pairs: self.pairs,
            dedup: self.dedup,
            axes: self.axes,
            metric: metric.unwrap_or_default(),
            solver: self.solver,
            seed: self.seed,
            lbg: LbgConfig {
                threshold: self.lbg_threshold,
                coarse_points_per_cell: (!self.lbg_all_points)
                    .then_some(handeye::select::COARSE_POINTS_PER_CELL),
                coarse_threshold: (!self.lbg_all_points)
                    .then_some(handeye::select::COARSE_THRESHOLD),
                summary_bins_per_cell: (!self.lbg_all_points)
                    .then_some(handeye::select::SUMMARY_BINS_PER_CELL),
                ..LbgConfig::default()
            },
            eval: EvalConfig {
                movements: self.movements,
                repetitions: self.repetitions,
                ..EvalConfig::default()
            },
            max_gap_s: input.max_gap,
            time_offset: input.time_offset.unwrap_or_default(),
            consistency: ConsistencyConfig {
                enabled: !self.no_consistency,
                max_angle_gap_deg: self.max_angle_gap,
                max_pitch_gap: self.max_pitch_gap,
            },
            robust: RobustConfig {
                enabled: self.robust,
                rotation_threshold_deg: self.inlier_rotation,
                translation_threshold: self.inlier_translation,
                ..RobustConfig::default()
            },
            refine: self.refine,
            frame_fit: !self.no_frame_fit,
            bootstrap: 0,
        }
    }
}

/// A flag's value parser for one of the library's choices: its names are the possible values
/// (listed by `--help` and in the error for a wrong one).
fn choice<T: Named>() -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(T::CHOICES.iter().map(|c| c.name()))
        .try_map(|name| T::from_name(&name).ok_or("not one of the possible values"))
}

impl InputArgs {
    /// What the flags declare about the conventions.
    fn declared(&self) -> Declared {
        Declared {
            hand_poses: self.hand_poses,
            eye_poses: self.eye_poses,
            setup: self.setup,
        }
    }

    /// How the recording is interpreted beyond reading it.
    fn interpretation(&self, every: usize) -> Interpretation {
        let units_given = self.hand_units.is_some() || self.eye_units.is_some();
        Interpretation {
            declared: self.declared(),
            mode: self.conventions,
            declared_unit: (self.hand_units.is_some() && self.eye_units.is_some()).then_some("mm"),
            fix_units: !units_given && self.hand_scale == 1.0 && self.eye_scale == 1.0,
            every,
        }
    }

    /// The bag and the streams in it, from `--bag` and its stream flags.
    fn bag_sources(&self) -> Result<Sources> {
        let Some(bag) = &self.bag else {
            anyhow::bail!("give --bag");
        };
        let pick = |tf: &Option<handeye::bag::Source>, topic: &Option<String>, role: &str| match (
            tf, topic,
        ) {
            (Some(tf), _) => Ok(tf.clone()),
            (None, Some(topic)) => Ok(handeye::bag::Source::Topic(topic.clone())),
            (None, None) => Err(anyhow::anyhow!(
                "--bag needs the {role} stream: --{role}-tf PARENT:CHILD or --{role}-topic \
                     TOPIC (`handeye bag info {}` lists the frames and topics)",
                bag.display()
            )),
        };
        let sources = handeye::bag::BagSources {
            hand: pick(&self.hand_tf, &self.hand_topic, "hand")?,
            eye: pick(&self.eye_tf, &self.eye_topic, "eye")?,
        };
        sources.validate().map_err(anyhow::Error::msg)?;
        let mut interpretation = self.interpretation(self.every as usize);
        // ROS gives lengths in metres (REP 103): declared, so not guessed, unless the flags
        // say otherwise.
        let scaled = self.hand_units.is_some()
            || self.eye_units.is_some()
            || self.hand_scale != 1.0
            || self.eye_scale != 1.0;
        if !scaled {
            interpretation.declared_unit = Some("m");
            interpretation.fix_units = false;
        }
        Ok(Sources {
            hand: bag.clone(),
            eye: bag.clone(),
            truth: self.truth.clone(),
            reading: self.reading(),
            interpretation,
            opened: None,
            bag: Some(sources),
        })
    }

    /// The hand and eye paths (the samples file twice when given).
    fn paths(&self) -> Result<(&Path, &Path)> {
        match (&self.samples, &self.hand, &self.eye) {
            (Some(both), _, _) => Ok((both, both)),
            (None, Some(hand), Some(eye)) => Ok((hand, eye)),
            _ => anyhow::bail!("give --hand and --eye, or --samples"),
        }
    }

    /// How the flags say to read the files.
    fn reading(&self) -> Reading {
        Reading {
            options: ReadOptions {
                format: self.format,
                role: None,
                quat_order: self.quat_order,
                angle_unit: self.angles,
                euler_order: self.euler_order,
                scale: 1.0,
            },
            hand_scale: self.hand_units.map_or(1.0, UnitArg::to_mm) * self.hand_scale,
            eye_scale: self.eye_units.map_or(1.0, UnitArg::to_mm) * self.eye_scale,
        }
    }
}

/// The smallest and largest factor `--hand-scale` and `--eye-scale` take: a change of unit is at
/// most a few powers of ten, and beyond these the arithmetic on the poses means nothing.
use handeye::pose::SCALE_LIMITS;

/// A count or seed from the command line. A negative number is taken as the flag's value, not
/// as another flag, and refused with what a count is.
fn parse_whole<T>(text: &str) -> std::result::Result<T, String>
where
    T: std::str::FromStr<Err = std::num::ParseIntError>,
{
    text.trim().parse::<T>().map_err(|e| match e.kind() {
        std::num::IntErrorKind::PosOverflow => {
            format!("`{text}` is too large: no count or seed is that large")
        }
        _ => format!("`{text}` is not a whole number of 0 or more"),
    })
}

/// `--every K`: a whole number of 1 or more.
fn parse_every(text: &str) -> std::result::Result<u64, String> {
    match parse_whole::<u64>(text) {
        Ok(k) if k >= 1 => Ok(k),
        _ => Err(format!(
            "`{text}`: keep every K-th frame, K a whole number of 1 or more (1 keeps all)"
        )),
    }
}

fn parse_scale(text: &str) -> std::result::Result<f64, String> {
    let (low, high) = SCALE_LIMITS;
    match text.parse::<f64>() {
        Ok(f) if handeye::pose::check_scale(f).is_ok() => Ok(f),
        _ => Err(format!(
            "a scale is a positive factor from {low:e} to {high:e} (1000 turns metres into \
             millimetres)"
        )),
    }
}

fn parse_tf(text: &str) -> std::result::Result<handeye::bag::Source, String> {
    handeye::bag::Source::tf(text)
}

fn parse_format(text: &str) -> std::result::Result<Format, String> {
    Format::ALL
        .into_iter()
        .find(|f| f.name() == text)
        .ok_or_else(|| {
            let names: Vec<&str> = Format::ALL.iter().map(|f| f.name()).collect();
            format!("`{text}`: the formats are {}", names.join(", "))
        })
}

fn parse_time_offset(text: &str) -> std::result::Result<TimeOffset, String> {
    if text.eq_ignore_ascii_case("auto") {
        return Ok(TimeOffset::Auto);
    }
    text.parse::<f64>()
        .ok()
        .filter(|s| s.is_finite())
        .map(TimeOffset::Seconds)
        .ok_or_else(|| format!("`{text}`: give `auto` or a number of seconds"))
}

fn parse_euler_order(text: &str) -> std::result::Result<[u8; 3], String> {
    let bytes = text.to_ascii_lowercase().into_bytes();
    match bytes.as_slice() {
        &[a, b, c] if [a, b, c].iter().all(|x| b"xyz".contains(x)) => Ok([a, b, c]),
        _ => Err(format!(
            "`{text}`: an Euler order is three of the letters x, y and z, such as zyx or xyz"
        )),
    }
}

/// Everything read from the input files.
struct Loaded {
    /// The session the inputs came from, when one was opened.
    opened: Option<handeye::session::Session>,
    /// How the inputs were read (with any unit fix folded into the scales), for a session to
    /// save.
    reading: handeye::session::SessionReading,
    /// The recording: streams, alignment, detection, pairing, units, warnings.
    recording: Recording,
    truth: Option<Isometry3<f64>>,
    inputs: Vec<InputFile>,
    /// The frames a bag's streams were read between, from which exports name X's frames.
    bag_frames: Option<handeye::bag::StreamFrames>,
}

/// Where the inputs are and how to read them: from the flags, or from an opened session.
struct Sources {
    hand: PathBuf,
    eye: PathBuf,
    truth: Option<PathBuf>,
    reading: Reading,
    interpretation: Interpretation,
    opened: Option<handeye::session::Session>,
    /// The streams in the bag, when the input is a ROS 2 bag (`hand` and `eye` are then the
    /// bag).
    bag: Option<handeye::bag::BagSources>,
}

impl Sources {
    fn new(input: &InputArgs, config: &mut Config) -> Result<Sources> {
        let given = input.hand.is_some()
            || input.eye.is_some()
            || input.samples.is_some()
            || input.bag.is_some();
        match (&input.session, given) {
            (Some(path), false) => Sources::from_session(path, input.quiet, config),
            _ if input.bag.is_some() => input.bag_sources(),
            _ => {
                let (hand, eye) = input.paths()?;
                let every = input.every as usize;
                Ok(Sources {
                    hand: hand.to_path_buf(),
                    eye: eye.to_path_buf(),
                    truth: input.truth.clone(),
                    reading: input.reading(),
                    interpretation: input.interpretation(every),
                    opened: None,
                    bag: None,
                })
            }
        }
    }

    fn from_session(path: &Path, quiet: bool, config: &mut Config) -> Result<Sources> {
        let session = handeye::session::Session::open(path).context("opening the session")?;
        for unknown in session.unknown_inputs() {
            note!(
                "{}",
                pose::printable(&format!(
                    "warning: {}: ignored the input {} of role \"{}\", which handeye does not \
                     use",
                    path.display(),
                    unknown.path.display(),
                    unknown.role
                ))
            );
        }
        let outside = session.inputs_outside(path);
        if !outside.is_empty() && !quiet {
            let list: Vec<String> = outside
                .iter()
                .map(|i| format!("{} ({})", i.path.display(), i.role))
                .collect();
            note!(
                "{}",
                pose::printable(&format!(
                    "note: the session {} reads files outside its folder: {}",
                    path.display(),
                    list.join(", ")
                ))
            );
        }
        let checks = session.check_inputs(Some(path));
        let mut missing = Vec::new();
        for check in &checks {
            match (&check.state, check.message()) {
                (handeye::session::InputState::Missing(_), Some(m)) => missing.push(m),
                (_, Some(m)) if !quiet => note!("warning: {}", pose::printable(&m)),
                _ => {}
            }
        }
        if !missing.is_empty() {
            anyhow::bail!("{}: {}", path.display(), missing.join("; "));
        }
        let find = |role: InputRole| {
            checks
                .iter()
                .find(|c| c.role == role)
                .map(|c| c.path().to_path_buf())
        };
        let (Some(hand), Some(eye)) = (find(InputRole::Hand), find(InputRole::Eye)) else {
            anyhow::bail!(
                "{}: the session names no hand or no eye file: it cannot be recomputed",
                path.display()
            );
        };
        *config = session.config.clone();
        if !quiet {
            note!(
                "opened session {} (the parameters are the session's)",
                path.display()
            );
        }
        // The session saved the reading it calibrated with: read it that way again.
        let interpretation = Interpretation {
            declared: Declared::all(config.conventions),
            mode: Mode::Given,
            declared_unit: session.reading.declared(),
            fix_units: false,
            every: session.reading.every,
        };
        Ok(Sources {
            hand,
            eye,
            truth: find(InputRole::Truth),
            reading: session.reading.reading(),
            interpretation,
            bag: session.reading.bag.clone(),
            opened: Some(session),
        })
    }
}

impl Loaded {
    /// The input files' paths, which no output may replace.
    fn input_paths(&self) -> impl Iterator<Item = &Path> {
        self.inputs.iter().map(|i| i.path.as_path())
    }

    /// The paired frames.
    fn frames(&self) -> &handeye::pose::Frames {
        &self.recording.pairing.frames
    }
}

/// Reads the inputs and makes them ready for calibration ([`handeye::recording::prepare`]):
/// units, time offset, conventions, pairing. `config`'s conventions become the ones the
/// recording was read in; with a session opened, `config` becomes the session's.
fn load(input: &InputArgs, config: &mut Config) -> Result<Loaded> {
    let sources = Sources::new(input, config)?;
    let (hand_path, eye_path) = (sources.hand.as_path(), sources.eye.as_path());
    // Each file is read once, and a file of both streams once for both: a pipe gives its
    // content only once.
    let mut bag_frames = None;
    let (hand, eye) = match &sources.bag {
        Some(streams) => {
            let (hand, eye, frames) = read_bag(hand_path, streams, &sources.reading, input.quiet)?;
            bag_frames = Some(frames);
            (hand, eye)
        }
        None => {
            let hand_text = InputText::read(hand_path).context("reading the hand poses")?;
            let eye_text = if hand_path == eye_path {
                None
            } else {
                Some(InputText::read(eye_path).context("reading the eye poses")?)
            };
            let hand = hand_text
                .stream(pose::Role::Hand, &sources.reading)
                .context("reading the hand poses")?;
            let eye = eye_text
                .as_ref()
                .unwrap_or(&hand_text)
                .stream(pose::Role::Eye, &sources.reading)
                .context("reading the eye poses")?;
            (hand, eye)
        }
    };
    let (hand_count, eye_count) = (hand.stream.poses.len(), eye.stream.poses.len());
    // What the readers noticed often explains why pairing fails (an angle unit): said first.
    let read_warnings: Vec<String> = (hand.stream.warnings.iter())
        .chain(&eye.stream.warnings)
        .cloned()
        .collect();
    let mut inputs = vec![hand.record, eye.record];
    // As the window does: the offset of streams stamped at different times is estimated
    // unless --time-offset (or an opened session) gives it.
    let mut offset_note = None;
    let prepared = if input.time_offset.is_none() && sources.opened.is_none() {
        handeye::recording::prepare_unasked(
            hand.stream,
            eye.stream,
            config,
            &sources.interpretation,
        )
        .map(|(recording, time_offset, how)| {
            config.time_offset = time_offset;
            offset_note = match how {
                Unasked::OneClock => None,
                Unasked::Estimated => Some(
                    "note: the hand and eye poses are stamped at different times (two \
                     clocks, or two rates): their offset was estimated (--time-offset 0 pairs \
                     them as recorded)"
                        .to_string(),
                ),
                Unasked::Refused(error) => Some(format!(
                    "warning: the hand and eye poses are stamped at different times, but \
                     their offset could not be estimated ({error}): paired as recorded; give \
                     --time-offset SECONDS if they are not on one clock"
                )),
            };
            recording
        })
    } else {
        handeye::recording::prepare(hand.stream, eye.stream, config, &sources.interpretation)
    };
    let recording = match prepared {
        Ok(recording) => recording,
        Err(error) => {
            if !input.quiet {
                for warning in &read_warnings {
                    note!("warning: {warning}");
                }
            }
            return Err(error).context("pairing hand and eye poses");
        }
    };
    config.conventions = recording.conventions;
    let reading = handeye::session::SessionReading::new(
        &recording.reading(&sources.reading),
        sources.interpretation.every,
    )
    .declaring(sources.interpretation.declared_unit)
    .from_bag(sources.bag.clone());
    let truth = match sources.truth.as_deref() {
        Some(path) => {
            let truth = InputText::read(path)
                .and_then(|text| text.truth(config.conventions.setup))
                .context("reading the ground truth")?;
            inputs.push(truth.record);
            let (truth, note) = pose::truth_in_unit(truth.x, truth.unit, recording.units.length);
            if let Some(note) = note.filter(|_| !input.quiet) {
                note!("note: {note}");
            }
            Some(truth)
        }
        None => None,
    };
    if !input.quiet {
        for warning in &recording.warnings {
            note!("warning: {warning}");
        }
        let pairing = &recording.pairing;
        let how = match pairing.method {
            pose::PairingMethod::ByIndex => "by index".to_string(),
            pose::PairingMethod::ByKey => "by the index in the pose names".to_string(),
            pose::PairingMethod::Interpolated => format!(
                "by time, hand interpolated at each eye timestamp ({} eye poses dropped)",
                pairing.dropped
            ),
        };
        note!(
            "read {hand_count} hand poses ({}) and {eye_count} eye poses ({}); paired {} frames \
             {how}",
            display(hand_path),
            display(eye_path),
            pairing.paired
        );
        if let Some(line) = offset_note {
            note!("{line}");
        }
        if let Some(a) = &recording.alignment {
            note!("{}", handeye::report::alignment_line(a));
        } else if let Some(s) = pairing.time_offset_s {
            note!("time offset: {s:+.4} s added to the eye timestamps");
        }
        if let Some(d) = &recording.detection {
            note!("{}", handeye::report::conventions_line(d, &recording.units));
        }
    }
    Ok(Loaded {
        opened: sources.opened,
        reading,
        recording,
        truth,
        inputs,
        bag_frames,
    })
}

/// Bags smaller than this are read without a progress bar.
const BAG_PROGRESS_BYTES: u64 = 64 << 20;

/// Reads the hand and eye streams from a ROS 2 bag, hashing its files meanwhile for the
/// records, with a progress bar.
fn read_bag(
    path: &Path,
    streams: &handeye::bag::BagSources,
    reading: &Reading,
    quiet: bool,
) -> Result<(
    handeye::input::StreamInput,
    handeye::input::StreamInput,
    handeye::bag::StreamFrames,
)> {
    let bag = handeye::bag::Bag::open(path).context("opening the bag")?;
    // A small bag is read before a bar would be seen.
    let bar = progress(
        100,
        quiet || bag.bytes() < BAG_PROGRESS_BYTES,
        "reading the bag",
    );
    let read = bag
        .read_hashed(&streams.hand, &streams.eye, &mut |done, total| {
            bar.set_position(done * 100 / total.max(1))
        })
        .context("reading the bag");
    bar.finish_and_clear();
    let (read, sha256) = read?;
    let record = |role| InputFile {
        role,
        path: path.to_path_buf(),
        sha256: sha256.clone(),
    };
    Ok((
        handeye::input::StreamInput {
            stream: read.hand.scaled(reading.hand_scale),
            record: record(InputRole::Hand),
        },
        handeye::input::StreamInput {
            stream: read.eye.scaled(reading.eye_scale),
            record: record(InputRole::Eye),
        },
        read.frames,
    ))
}

fn display(path: &Path) -> String {
    path.display().to_string()
}

/// A progress bar, hidden when quiet (indicatif also hides it when stderr is not a terminal).
fn progress(len: usize, quiet: bool, what: &str) -> Progress {
    if quiet {
        return Progress::Hidden;
    }
    if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        return Progress::Lines(std::sync::Mutex::new(ProgressLines {
            what: what.to_string(),
            len: len as u64,
            done: 0,
            start: std::time::Instant::now(),
            printed: None,
        }));
    }
    let bar = ProgressBar::new(len as u64);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    Progress::Bar(bar)
}

/// Progress of a long run: indicatif's bar on a terminal; in a log or a CI job, where a bar is
/// invisible, a line every [`PROGRESS_LINE_EVERY`] with the time left.
enum Progress {
    Hidden,
    Bar(ProgressBar),
    Lines(std::sync::Mutex<ProgressLines>),
}

/// How often a progress line is printed when stderr is not a terminal.
const PROGRESS_LINE_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

struct ProgressLines {
    what: String,
    len: u64,
    done: u64,
    start: std::time::Instant,
    /// When the last line was printed; the first step prints one at once.
    printed: Option<std::time::Instant>,
}

impl ProgressLines {
    fn update(&mut self, done: u64) {
        self.done = done.min(self.len);
        let due = self
            .printed
            .is_none_or(|at| at.elapsed() >= PROGRESS_LINE_EVERY);
        if !due || self.done == 0 {
            return;
        }
        self.printed = Some(std::time::Instant::now());
        let elapsed = self.start.elapsed().as_secs_f64();
        let left = elapsed / self.done as f64 * (self.len - self.done) as f64;
        note!(
            "{}: {} of {} done after {elapsed:.0} s, about {left:.0} s left",
            self.what,
            self.done,
            self.len
        );
    }
}

impl Progress {
    fn set_position(&self, done: u64) {
        match self {
            Progress::Hidden => {}
            Progress::Bar(bar) => bar.set_position(done),
            Progress::Lines(lines) => {
                if let Ok(mut lines) = lines.lock() {
                    lines.update(done);
                }
            }
        }
    }

    fn inc(&self, step: u64) {
        match self {
            Progress::Hidden => {}
            Progress::Bar(bar) => bar.inc(step),
            Progress::Lines(lines) => {
                if let Ok(mut lines) = lines.lock() {
                    let done = lines.done + step;
                    lines.update(done);
                }
            }
        }
    }

    fn set_message(&self, message: String) {
        match self {
            Progress::Bar(bar) => bar.set_message(message),
            Progress::Lines(lines) => {
                if let Ok(mut lines) = lines.lock() {
                    lines.what = message;
                }
            }
            Progress::Hidden => {}
        }
    }

    fn finish_and_clear(&self) {
        if let Progress::Bar(bar) = self {
            bar.finish_and_clear();
        }
    }
}
