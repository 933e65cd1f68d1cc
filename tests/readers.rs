//! Pose readers: both layouts, detection, and a clear error (file and line) for every kind of
//! bad input.

use std::path::Path;

use handeye::Error;
use handeye::pose::{Format, parse_poses, read_poses};

const TUM: &str = "# timestamp tx ty tz qx qy qz qw\n\
0.0 1 2 3 0 0 0 1\n\
\n\
0.04 1.5 2 3 0 0 0.0998334 0.9950042\n\
0.08 2 2 3 0 0.0998334 0 0.9950042\n";

fn parse(text: &str) -> handeye::Result<handeye::pose::PoseStream> {
    parse_poses(text, Path::new("poses.txt"), None)
}

fn parse_error(text: &str) -> (usize, String) {
    match parse(text) {
        Err(Error::Parse {
            line,
            message,
            path,
        }) => {
            assert_eq!(path, Path::new("poses.txt"));
            (line, message)
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn reads_tum_with_comments_and_blank_lines() {
    let stream = parse(TUM).unwrap();
    assert_eq!(stream.format, Format::Tum);
    assert_eq!(stream.poses.len(), 3);
    assert_eq!(stream.poses[1].time, Some(0.04));
    assert_eq!(stream.poses[1].line, 4);
    assert_eq!(stream.poses[1].pose.translation.x, 1.5);
    let angle = stream.poses[1].pose.rotation.angle();
    assert!((angle - 0.2).abs() < 1e-6, "{angle}");
    assert!(stream.warnings.is_empty());
}

#[test]
fn reads_comma_separated_and_detects_it() {
    let csv = TUM.replace(' ', ",");
    let stream = parse(&csv).unwrap();
    assert_eq!(stream.format, Format::Csv);
    assert_eq!(stream.poses.len(), 3);
    let tum = parse(TUM).unwrap();
    for (a, b) in stream.poses.iter().zip(&tum.poses) {
        assert_eq!(a.pose, b.pose);
        assert_eq!(a.time, b.time);
    }
    let spaced = "0, 1, 2, 3, 0, 0, 0, 1\n1, 1, 2, 3, 0, 0, 0, 1\n2, 1, 2, 3, 0, 0, 0, 1\n";
    assert_eq!(parse(spaced).unwrap().poses.len(), 3);
}

#[test]
fn seven_columns_mean_no_timestamps() {
    let text = "1 2 3 0 0 0 1\n1 2 4 0 0 0 1\n1 2 5 0 0 0 1\n";
    let stream = parse(text).unwrap();
    assert!(!stream.has_times());
    assert_eq!(stream.poses.len(), 3);
}

#[test]
fn a_near_unit_quaternion_is_normalised() {
    let text = "0 0 0 0 0 0 0 1.0005\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n";
    let stream = parse(text).unwrap();
    assert!((stream.poses[0].pose.rotation.norm() - 1.0).abs() < 1e-15);
}

#[test]
fn a_quaternion_far_from_unit_is_an_error_naming_the_line() {
    let (line, message) = parse_error("0 0 0 0 0 0 0 1\n1 0 0 0 0.5 0 0 1\n2 0 0 0 0 0 0 1\n");
    assert_eq!(line, 2);
    assert!(message.contains("norm"), "{message}");
}

#[test]
fn a_malformed_line_names_file_and_line() {
    let (line, message) = parse_error("0 0 0 0 0 0 0 1\n1 0 0 zero 0 0 0 1\n");
    assert_eq!(line, 2);
    assert!(message.contains("`zero` is not a number"), "{message}");
    let error = parse("0 0 0 0 0 0 0 1\n1 0 0 zero 0 0 0 1\n")
        .unwrap_err()
        .to_string();
    assert!(error.starts_with("poses.txt:2: "), "{error}");
}

#[test]
fn a_wrong_number_of_columns_is_an_error() {
    let (line, message) = parse_error("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n");
    assert_eq!(line, 2);
    assert!(message.contains("same columns"), "{message}");
    let (line, message) = parse_error("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1 5 6\n");
    assert_eq!(line, 2);
    assert!(message.contains("found 10"), "{message}");
}

#[test]
fn nan_and_infinity_are_errors() {
    for bad in ["NaN", "inf", "-inf"] {
        let (line, message) = parse_error(&format!("0 0 0 0 0 0 0 1\n1 {bad} 0 0 0 0 0 1\n"));
        assert_eq!(line, 2);
        assert!(message.contains("not a finite number"), "{bad}: {message}");
    }
}

#[test]
fn fewer_than_three_poses_is_an_error() {
    match parse("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n") {
        Err(Error::TooFewPoses { count: 2, .. }) => {}
        other => panic!("{other:?}"),
    }
    match parse("# only a comment\n") {
        Err(Error::TooFewPoses { count: 0, .. }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_unknown_format_is_an_error_naming_the_first_data_line() {
    match parse("# poses\n1 2 3 4 5\n0 0 0 0 0 0 0 1\n") {
        Err(e @ Error::UnknownFormat { line: 2, .. }) => {
            assert!(e.to_string().contains("--format"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    // A header line is not unknown: it names the columns of a table.
    let table =
        parse("time x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n");
    assert_eq!(table.unwrap().format, Format::Table);
}

#[test]
fn out_of_order_timestamps_are_sorted_with_a_warning() {
    let stream = parse("0.2 3 0 0 0 0 0 1\n0.0 1 0 0 0 0 0 1\n0.1 2 0 0 0 0 0 1\n").unwrap();
    let times: Vec<f64> = stream.poses.iter().filter_map(|p| p.time).collect();
    assert_eq!(times, vec![0.0, 0.1, 0.2]);
    assert_eq!(stream.poses[0].pose.translation.x, 1.0);
    assert_eq!(stream.warnings.len(), 1);
    assert!(
        stream.warnings[0].contains("sorted"),
        "{:?}",
        stream.warnings
    );
}

#[test]
fn repeated_timestamps_keep_the_first_with_a_warning() {
    let stream =
        parse("0 1 0 0 0 0 0 1\n0 9 0 0 0 0 0 1\n1 2 0 0 0 0 0 1\n2 3 0 0 0 0 0 1\n").unwrap();
    assert_eq!(stream.poses.len(), 3);
    assert_eq!(stream.poses[0].pose.translation.x, 1.0);
    assert_eq!(stream.warnings.len(), 1);
    assert!(
        stream.warnings[0].contains("lines 2"),
        "{:?}",
        stream.warnings
    );
}

#[test]
fn files_are_read_and_missing_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hand.tum");
    std::fs::write(&path, TUM).unwrap();
    assert_eq!(read_poses(&path, None).unwrap().poses.len(), 3);
    let missing = dir.path().join("missing.tum");
    let error = read_poses(&missing, None).unwrap_err().to_string();
    assert!(
        error.contains("missing.tum") && error.contains("cannot read"),
        "{error}"
    );
    let binary = dir.path().join("binary.tum");
    std::fs::write(&binary, b"0 0 0 0 0 0 0 1\n\xff\xfe\n").unwrap();
    let error = read_poses(&binary, None).unwrap_err().to_string();
    assert!(
        error.contains("binary.tum:2") && error.contains("UTF-8"),
        "{error}"
    );
}

#[test]
fn a_forced_format_is_used() {
    // Whitespace-separated text read as CSV is one field per line: a clear parse error.
    let (line, message) = match parse_poses(TUM, Path::new("poses.txt"), Some(Format::Csv)) {
        Err(Error::Parse { line, message, .. }) => (line, message),
        other => panic!("{other:?}"),
    };
    assert_eq!(line, 2);
    assert!(message.contains("not a number"), "{message}");
}
