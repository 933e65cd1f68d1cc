//! `handeye table`: the paper's Table 1 on the user's data.

use std::fmt::Write as _;

use anyhow::Result;
use handeye::pipeline::{self, Calibration};
use handeye::select::{Method, Metric};
use serde_json::json;

use super::{InputArgs, MethodArgs, load, parse_whole, progress};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: InputArgs,
    #[command(flatten)]
    method: MethodArgs,
    /// Codebook size for vq; also the pair count of exhaustive search unless --pairs is given.
    #[arg(long, default_value_t = 500, value_parser = parse_whole::<usize>, allow_negative_numbers = true)]
    codebook: usize,
    /// How vq compares axes.
    #[arg(long, value_parser = super::choice::<Metric>(), default_value = "hemisphere")]
    metric: Metric,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let mut config = args
        .method
        .config(&args.input, args.codebook, Some(args.metric), Method::Vq);
    config.validate()?;
    let loaded = load(&args.input, &mut config)?;
    let frames = loaded.frames();
    let checked = config.checked()?;
    let bar = progress(Method::ALL.len(), args.input.quiet || args.json, "Table 1");
    let rows: Vec<(Method, handeye::Result<Calibration>)> = Method::ALL
        .iter()
        .map(|&method| {
            bar.set_message(format!("Table 1: {}", method.name()));
            let row =
                pipeline::calibrate(frames, &checked.selecting(method), loaded.truth.as_ref());
            bar.inc(1);
            (method, row)
        })
        .collect();
    bar.finish_and_clear();
    if args.json {
        let rows: Vec<serde_json::Value> = rows
            .iter()
            .map(|(method, row)| match row {
                Ok(c) => json!({
                    "method": method.name(),
                    "errors": c.selected.errors,
                    "truth_errors": c.selected.truth,
                    "seconds": c.seconds,
                    "counts": c.counts,
                    "after_frame_fit": c.frame_fit.as_ref().map(|f| json!({
                        "errors": c.errors,
                        "truth_errors": c.truth,
                        "frames": f.frames,
                        "inliers": f.inliers,
                    })),
                }),
                Err(e) => json!({"method": method.name(), "error": e.to_string()}),
            })
            .collect();
        sayln!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "parameters": config,
                "conventions": handeye::report::conventions_json(&config),
                "rows": rows,
            }))?
        );
    } else {
        say!(
            "{}",
            format_table(&rows, config.select, config.theta_t_deg, config.codebook)
        );
    }
    // The table is printed either way (it names each failure), but a table without one row is
    // no result: scripts must see that in the exit code.
    if let Some(first) = rows
        .iter()
        .all(|(_, row)| row.is_err())
        .then(|| rows.iter().find_map(|(_, row)| row.as_ref().err()))
        .flatten()
    {
        anyhow::bail!(
            "every method failed, for example: {first}; change the parameters (θt, codebook \
             size) or the data"
        );
    }
    Ok(())
}

/// The table as text, in the paper's columns: each selection's own X, then the final X of the
/// `chosen` method after the fit over every frame (which brings all selections close together).
pub fn format_table(
    rows: &[(Method, handeye::Result<Calibration>)],
    chosen: Method,
    theta_t_deg: f64,
    codebook: usize,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 1 (θt = {}°, codebook {codebook}; errors of eye motions predicted by X over random movements)",
        handeye::numeric::short_number(theta_t_deg)
    );
    let _ = writeln!(
        s,
        "{:<19} {:>9} {:>8} {:>11} {:>9} {:>9} {:>9} {:>10} {:>6}",
        "method",
        "transl.",
        "dir.",
        "rot.(quat)",
        "cardan x",
        "cardan y",
        "cardan z",
        "time",
        "used"
    );
    for (method, row) in rows {
        match row {
            Ok(c) => {
                error_row(
                    &mut s,
                    method.name(),
                    &c.selected.errors,
                    &format_seconds(c.seconds),
                    c.counts.used,
                );
            }
            Err(e) => {
                let _ = writeln!(s, "{:<19} failed: {e}", method.name());
            }
        }
    }
    let chosen = rows
        .iter()
        .find(|(m, _)| *m == chosen)
        .and_then(|(_, r)| r.as_ref().ok());
    let extras =
        handeye::report::table_extras(rows.iter().filter_map(|(_, r)| r.as_ref().ok()), chosen);
    if let Some((name, c)) = &extras.final_fit {
        error_row(
            &mut s,
            name,
            &c.errors,
            "",
            c.frame_fit.as_ref().map_or(0, |f| f.frames),
        );
    }
    let truth_rows: Vec<_> = extras.truth.into_iter().chain(extras.final_truth).collect();
    if !truth_rows.is_empty() {
        let _ = writeln!(s, "errors of X against the ground truth:");
        for (name, c, t) in truth_rows {
            let _ = writeln!(
                s,
                "{:<19} {:>9} {:>8} {:>11.5} {:>8.3}° {:>8.3}° {:>8.3}° {:>10} {:>6}",
                name,
                measured(t.translation_percent, 2, "%"),
                "",
                t.rotation.quaternion,
                t.rotation.cardan_deg[0],
                t.rotation.cardan_deg[1],
                t.rotation.cardan_deg[2],
                format_seconds(c.seconds),
                c.counts.used
            );
        }
    }
    s
}

/// One row of motion errors in the table's columns.
fn error_row(
    s: &mut String,
    name: &str,
    e: &handeye::evaluate::MotionErrors,
    time: &str,
    used: usize,
) {
    let _ = writeln!(
        s,
        "{:<19} {:>9} {:>8} {:>11.5} {:>8.3}° {:>8.3}° {:>8.3}° {:>10} {:>6}",
        name,
        measured(e.translation_percent, 2, "%"),
        measured(e.translation_direction_deg, 3, "°"),
        e.rotation.quaternion,
        e.rotation.cardan_deg[0],
        e.rotation.cardan_deg[1],
        e.rotation.cardan_deg[2],
        time,
        used
    );
}

/// A value with its unit, or "—" where it is not defined (motions without translation).
fn measured(value: f64, decimals: usize, unit: &str) -> String {
    if value.is_finite() {
        format!("{value:.decimals$}{unit}")
    } else {
        "—".to_string()
    }
}

fn format_seconds(seconds: f64) -> String {
    if seconds < 1.0 {
        format!("{:.1} ms", seconds * 1e3)
    } else {
        format!("{seconds:.2} s")
    }
}
