//! `handeye bag info`: what a ROS 2 bag holds, and how to calibrate from it.

use std::path::PathBuf;

use anyhow::{Context, Result};
use handeye::bag::{Bag, BagInfo, Source};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: BagCommand,
}

#[derive(clap::Subcommand)]
enum BagCommand {
    /// Topics (type, messages, rate), the time span and every tf frame pair of a bag, and a
    /// calibrate command for it.
    Info {
        /// The bag: the folder `ros2 bag record` made, or the .mcap or .db3 file in it.
        #[arg(value_name = "BAG")]
        bag: PathBuf,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
}

pub fn run(args: Args) -> Result<()> {
    match args.command {
        BagCommand::Info { bag, quiet } => info(&bag, quiet),
    }
}

fn info(path: &std::path::Path, quiet: bool) -> Result<()> {
    let bag = Bag::open(path).context("opening the bag")?;
    let bar = super::progress(
        100,
        quiet || bag.bytes() < super::BAG_PROGRESS_BYTES,
        "reading the bag",
    );
    let info = bag
        .info(&mut |done, total| bar.set_position(done * 100 / total.max(1)))
        .context("reading the bag")?;
    bar.finish_and_clear();
    for warning in &info.warnings {
        note!("warning: {}", handeye::pose::printable(warning));
    }
    print_info(&bag, &info)
}

fn print_info(bag: &Bag, info: &BagInfo) -> Result<()> {
    let (first, last) = info.span_s().unwrap_or((0.0, 0.0));
    let span = last - first;
    sayln!(
        "{}: {}, {} file{}, {}, {} messages over {span:.2} s (receive times {first:.3} to \
         {last:.3} s)",
        bag.path.display(),
        info.storage.name(),
        info.files.len(),
        if info.files.len() == 1 { "" } else { "s" },
        size(info.bytes),
        info.messages()
    );
    sayln!(
        "\ntopics (messages, rate by receive time; `pose`: readable as a stream, `tf`: the tree):"
    );
    let width = info
        .topics
        .iter()
        .map(|t| t.topic.name.chars().count())
        .max()
        .unwrap_or(0);
    let type_width = info
        .topics
        .iter()
        .map(|t| t.topic.type_name.chars().count())
        .max()
        .unwrap_or(0);
    for t in &info.topics {
        let role = match t.kind() {
            Some(handeye::bag::Kind::TfMessage) => "tf",
            Some(_) => "pose",
            None => "",
        };
        sayln!(
            "  {:width$}  {:type_width$}  {:>8}  {:>10}  {role}",
            printable(&t.topic.name),
            printable(&t.topic.type_name),
            t.messages,
            t.rate_hz()
                .map_or("-".to_string(), |r| format!("{r:.1} Hz")),
        );
    }
    if info.pairs.is_empty() {
        sayln!("\nno tf frame pairs (no /tf or /tf_static messages)");
    } else {
        sayln!("\ntf frame pairs (parent → child, transforms, rate by stamp):");
        let width = info
            .pairs
            .iter()
            .map(|p| p.parent.chars().count() + p.child.chars().count() + 3)
            .max()
            .unwrap_or(0);
        for p in &info.pairs {
            let how = if p.is_static {
                "static".to_string()
            } else {
                p.rate_hz.map_or("-".to_string(), |r| format!("{r:.1} Hz"))
            };
            sayln!(
                "  {:width$}  {:>8}  {how}",
                printable(&format!("{} → {}", p.parent, p.child)),
                p.count
            );
        }
    }
    let (hand, eye) = info.suggest();
    if let (Some(hand), Some(eye)) = (hand, eye) {
        let flag = |role: &str, s: &Source| match s {
            Source::Tf { parent, child } => format!("--{role}-tf {parent}:{child}"),
            Source::Topic(t) => format!("--{role}-topic {t}"),
        };
        sayln!(
            "\ncalibrate, for example (check the frames: the hand is the robot's base to its \
             flange, the eye the camera to the pattern):\n  handeye calibrate --bag {} {} {}",
            printable(&bag.path.display().to_string()),
            printable(&flag("hand", &hand)),
            printable(&flag("eye", &eye))
        );
    }
    Ok(())
}

fn printable(text: &str) -> String {
    handeye::pose::printable(text)
}

fn size(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= 1e9 {
        format!("{:.2} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.1} kB", b / 1e3)
    }
}
