//! Hostile inputs meet a stated limit with a clear error, quickly, instead of exhausting memory,
//! the stack or time: a 1 GB file, a 2 MiB line, a million and more poses, deeply nested and
//! self-multiplying YAML, more frames than the relative motions can be held for.

use std::path::Path;

mod common;

use handeye::pose::{Format, ReadOptions, Role, parse_poses_with, read_poses};
use handeye::synth::{SynthConfig, synthesize};
use handeye::{Config, Error, pipeline};

fn parse_error(text: &str, format: Option<Format>) -> (usize, String) {
    let options = ReadOptions {
        format,
        role: Some(Role::Hand),
        ..ReadOptions::default()
    };
    match parse_poses_with(text, Path::new("hostile.txt"), &options) {
        Err(Error::Parse { line, message, .. }) => (line, message),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn a_one_gigabyte_file_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.txt");
    // Sparse: one line of a billion zero bytes that takes no disk space.
    std::fs::File::create(&path)
        .unwrap()
        .set_len(1 << 30)
        .unwrap();
    let message = read_poses(&path, None).unwrap_err().to_string();
    assert!(
        message.starts_with(&path.display().to_string()),
        "{message}"
    );
    assert!(
        message.contains("1073741824 bytes, more than the 536870912 bytes"),
        "{message}"
    );
}

#[test]
fn a_line_of_two_mebibytes_is_refused_with_its_line_number() {
    let mut text = String::from("# header\n0 0 0 0 0 0 0 1\n");
    text.push_str(&"1".repeat(2 << 20));
    text.push('\n');
    let (line, message) = parse_error(&text, None);
    assert_eq!(line, 3);
    assert!(
        message.contains("2097152 bytes long, more than the 1048576"),
        "{message}"
    );
}

#[test]
fn quoted_content_in_messages_is_cut_short() {
    let field = "x".repeat(100_000);
    let text = format!("0 0 0 0 0 0 0 1\n0 0 0 {field} 0 0 0 1\n");
    let (line, message) = parse_error(&text, Some(Format::Tum));
    assert_eq!(line, 2);
    assert!(message.len() < 200, "{} characters", message.len());
    assert!(
        message.contains(&format!("`{}…`", "x".repeat(60))),
        "{message}"
    );
}

#[test]
fn more_than_a_million_poses_are_refused_at_the_first_line_past_the_limit() {
    let text = "1 0 0 0 0 0 0 1\n".repeat(1_000_002);
    let (line, message) = parse_error(&text, None);
    assert_eq!(line, 1_000_001);
    assert!(message.contains("more than 1000000 poses"), "{message}");
    // A million exactly is read (repeated timestamps then collapse to one pose).
    let fine = "0 0 0 0 0 0 1\n".repeat(1_000_000);
    let options = ReadOptions {
        role: Some(Role::Hand),
        ..ReadOptions::default()
    };
    let stream = parse_poses_with(&fine, Path::new("long.txt"), &options).unwrap();
    assert_eq!(stream.poses.len(), 1_000_000);
}

#[test]
fn deeply_nested_yaml_is_refused_however_it_nests() {
    let block_sequences = format!("{}1\n", "- ".repeat(100_000));
    let flow_sequences = format!("data: {}1{}\n", "[".repeat(100_000), "]".repeat(100_000));
    let mut block_mappings = String::new();
    for depth in 0..200 {
        block_mappings.push_str(&format!("{}k{depth}:\n", " ".repeat(depth)));
    }
    block_mappings.push_str(&format!("{}data: [1, 2, 3, 4, 5, 6]\n", " ".repeat(200)));
    for text in [block_sequences, flow_sequences, block_mappings] {
        let (line, message) = parse_error(&text, Some(Format::Visp));
        assert!(line >= 1, "{message}");
        // yaml-rust2's own limit on flow brackets may answer first.
        assert!(
            message.contains("nest deeper than 64 levels")
                || message.contains("not valid YAML: recursion limit exceeded"),
            "{message}"
        );
    }
    // 64 levels are still read as far as the format goes.
    let fine = format!("{}1\n", "- ".repeat(60));
    let (_, message) = parse_error(&fine, Some(Format::Visp));
    assert!(!message.contains("nest deeper"), "{message}");
}

#[test]
fn yaml_aliases_that_multiply_are_refused() {
    // Nine levels of ten copies each would expand to a billion values.
    let mut text = String::from("a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n");
    for k in 1..10 {
        let refs = vec![format!("*a{}", k - 1); 10].join(", ");
        text.push_str(&format!("a{k}: &a{k} [{refs}]\n"));
    }
    let (line, message) = parse_error(&text, Some(Format::Opencv));
    assert_eq!(line, 2);
    assert!(message.contains("YAML alias"), "{message}");
}

#[test]
fn a_huge_yaml_file_is_refused_before_it_is_parsed() {
    let text = format!(
        "%YAML:1.0\n{}",
        "# padding padding padding\n".repeat(3_000_000)
    );
    let (_, message) = parse_error(&text, Some(Format::Opencv));
    assert!(
        message.contains("more than the 67108864 bytes"),
        "{message}"
    );
}

#[test]
fn more_frames_than_motions_can_be_held_for_is_a_typed_error_naming_every() {
    let synthetic = synthesize(&SynthConfig {
        frames: pipeline::MAX_FRAMES + 1,
        ..SynthConfig::default()
    });
    let error = pipeline::calibrate(
        &synthetic.frames,
        &Config::default().checked().unwrap(),
        None,
    )
    .unwrap_err();
    assert!(matches!(
        error,
        Error::TooManyFrames {
            frames: 8001,
            limit: 8000
        }
    ));
    let message = error.to_string();
    assert!(message.contains("32004000 relative motions"), "{message}");
    assert!(message.contains("--every K (K = 2 fits)"), "{message}");
    // Thinned as the message says, it fits.
    let thinned = synthetic.frames.every(2);
    assert_eq!(thinned.len(), 4001);
    assert!(thinned.len() <= pipeline::MAX_FRAMES);
}

#[test]
fn every_keeps_every_kth_frame_from_the_first() {
    let synthetic = synthesize(&SynthConfig {
        frames: 10,
        ..SynthConfig::default()
    });
    let thinned = synthetic.frames.every(3);
    assert_eq!(thinned.len(), 4);
    for (k, frame) in [0, 3, 6, 9].into_iter().enumerate() {
        assert_eq!(
            thinned.base_from_gripper[k],
            synthetic.frames.base_from_gripper[frame]
        );
        assert_eq!(
            thinned.camera_from_target[k],
            synthetic.frames.camera_from_target[frame]
        );
    }
}

#[test]
fn a_device_that_never_ends_is_refused_after_the_size_limit() {
    let dir = tempfile::tempdir().unwrap();
    let Some(endless) = common::endless_text(dir.path()) else {
        eprintln!("skipped: no mkfifo to make a stream that never ends");
        return;
    };
    let message = read_poses(&endless, None).unwrap_err().to_string();
    assert!(
        message.contains("a device or a stream that does not end"),
        "{message}"
    );
    // A device of zeros or random bytes is not text: refused at its first bytes, not after the
    // limit (512 MiB and 1.3 GB of memory for /dev/zero).
    for (device, words) in [
        ("/dev/zero", "the file holds NUL bytes"),
        ("/dev/urandom", "not UTF-8 text"),
    ] {
        let device = Path::new(device);
        if !device.exists() {
            continue;
        }
        let message = read_poses(device, None).unwrap_err().to_string();
        assert!(message.contains(words), "{message}");
        // Hashing an input (for results and sessions) reads it the same way.
        let message = handeye::input::InputFile::new(handeye::input::InputRole::Hand, device)
            .unwrap_err()
            .to_string();
        assert!(message.contains(words), "{message}");
    }
}

#[test]
fn the_pose_limit_counts_poses_not_lines() {
    // 520,000 ViSP documents take 1,040,000 lines: more lines than the limit, fewer poses.
    let text = "---\ndata: [0, 0, 0, 0, 0, 0]\n".repeat(520_000);
    let options = ReadOptions {
        format: Some(Format::Visp),
        role: Some(Role::Hand),
        ..ReadOptions::default()
    };
    let stream = parse_poses_with(&text, Path::new("poses.yaml"), &options).unwrap();
    assert_eq!(stream.poses.len(), 520_000);
}
