//! Sessions: saved with the inputs' SHA-256, opened again with the same parameters and result,
//! changed, moved and missing inputs named; outputs written atomically and never over an input.

use std::path::Path;
use std::process::{Command, Output};

use handeye::input::{InputFile, InputRole};
use handeye::session::{InputState, Session, SessionReading};
use handeye::{Config, Error};

fn handeye(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_handeye"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// A small recording in a fresh directory.
fn recording() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let out = handeye(
        &["synth", "--out", ".", "--frames", "40", "--seed", "3"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", text(&out));
    dir
}

fn session_of(dir: &Path) -> Session {
    let inputs = [
        InputFile::new(InputRole::Hand, &dir.join("hand.tum")).unwrap(),
        InputFile::new(InputRole::Eye, &dir.join("eye.tum")).unwrap(),
    ];
    let reading = SessionReading {
        hand: Default::default(),
        eye: Default::default(),
        every: 1,
        declared_unit: None,
        bag: None,
    };
    let config = Config {
        theta_t_deg: 20.0,
        codebook: 123,
        ..Config::default()
    };
    Session::new(&inputs, reading, &config, None)
}

#[test]
fn a_saved_session_opens_with_the_same_inputs_and_parameters() {
    let dir = recording();
    let session = session_of(dir.path());
    let path = dir.path().join("s.session.json");
    session.save(&path).unwrap();
    let opened = Session::open(&path).unwrap();
    assert_eq!(opened, session);
    assert_eq!(opened.config.codebook, 123);
    assert!(opened.input(InputRole::Hand).unwrap().path.is_absolute());
    let checks = opened.check_inputs(Some(&path));
    assert_eq!(checks.len(), 2);
    assert!(checks.iter().all(|c| c.state == InputState::Unchanged));
    assert!(checks.iter().all(|c| c.message().is_none()));
    // Written atomically: nothing but the session and the recording in the directory.
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["eye.tum", "hand.tum", "s.session.json", "truth.json"]
    );
}

#[test]
fn changed_moved_and_missing_inputs_are_named() {
    let dir = recording();
    let path = dir.path().join("s.json");
    session_of(dir.path()).save(&path).unwrap();
    // Changed: one appended comment line.
    let eye = dir.path().join("eye.tum");
    let mut content = std::fs::read_to_string(&eye).unwrap();
    content.push_str("# edited\n");
    std::fs::write(&eye, content).unwrap();
    let checks = Session::open(&path).unwrap().check_inputs(Some(&path));
    assert_eq!(checks[0].state, InputState::Unchanged);
    assert!(matches!(checks[1].state, InputState::Changed(_)));
    let message = checks[1].message().unwrap();
    assert!(message.contains("the eye file"), "{message}");
    assert!(
        message.contains("has changed since the session was saved"),
        "{message}"
    );
    // Moved with the session: found beside it.
    let moved = dir.path().join("moved");
    std::fs::create_dir(&moved).unwrap();
    for name in ["hand.tum", "s.json"] {
        std::fs::rename(dir.path().join(name), moved.join(name)).unwrap();
    }
    let path = moved.join("s.json");
    let checks = Session::open(&path).unwrap().check_inputs(Some(&path));
    assert_eq!(
        checks[0].state,
        InputState::Moved {
            to: moved.join("hand.tum"),
            changed: None
        }
    );
    assert_eq!(checks[0].path(), moved.join("hand.tum"));
    // Missing: the eye file is neither where it was nor beside the session.
    std::fs::remove_file(&eye).unwrap();
    let checks = Session::open(&path).unwrap().check_inputs(Some(&path));
    assert!(matches!(checks[1].state, InputState::Missing(_)));
    assert!(checks[1].message().unwrap().contains("cannot be read"));
}

#[test]
fn a_session_is_never_written_over_an_input() {
    let dir = recording();
    let hand = dir.path().join("hand.tum");
    let before = std::fs::read(&hand).unwrap();
    let error = session_of(dir.path()).save(&hand).unwrap_err();
    assert!(
        matches!(error, Error::WouldOverwriteInput { .. }),
        "{error}"
    );
    assert!(error.to_string().contains("never writes its inputs"));
    assert_eq!(std::fs::read(&hand).unwrap(), before);
}

#[test]
fn files_that_are_not_sessions_are_refused_with_the_reason() {
    let cases = [
        ("{", "not a session file (invalid JSON"),
        ("{\"tool\": \"handeye\"}", "not a handeye session"),
        ("{\"handeye_session\": 99}", "session version 99 is newer"),
        (
            "{\"handeye_session\": 1, \"inputs\": 3}",
            "a malformed session",
        ),
    ];
    for (text, expected) in cases {
        let error = Session::from_json(text, Path::new("x.json")).unwrap_err();
        let message = error.to_string();
        assert!(message.starts_with("x.json: "), "{message}");
        assert!(message.contains(expected), "{message}");
    }
}

#[test]
fn a_session_with_parameters_out_of_range_is_refused() {
    let dir = recording();
    let mut session = session_of(dir.path());
    session.config.theta_t_deg = 95.0;
    let message = Session::from_json(&session.to_json().unwrap(), Path::new("edited.json"))
        .unwrap_err()
        .to_string();
    assert!(
        message.starts_with("edited.json: a malformed session"),
        "{message}"
    );
    assert!(
        message.contains("θt = 95° is outside [0°, 90°)"),
        "{message}"
    );
}

#[test]
fn a_session_whose_reading_means_nothing_is_refused() {
    let dir = recording();
    type Edit = fn(&mut Session);
    let edits: [(Edit, &str); 6] = [
        (|s| s.reading.every = 0, "\"every\" is 0"),
        (
            |s| s.reading.declared_unit = Some("cm".into()),
            "\"declared_unit\" is \"cm\"",
        ),
        (
            |s| s.reading.hand.scale = 0.0,
            "the hand reading: the scale 0 is not a factor",
        ),
        (
            |s| s.reading.eye.scale = -1.0,
            "the eye reading: the scale -1 is not a factor",
        ),
        (|s| s.reading.hand.scale = 1e308, "the scale 1e308 is not"),
        (
            |s| s.reading.hand.euler_order = [0, 0, 0],
            "is not an order of the axes",
        ),
    ];
    for (edit, words) in edits {
        let mut session = session_of(dir.path());
        edit(&mut session);
        let message = Session::from_json(&session.to_json().unwrap(), Path::new("edited.json"))
            .unwrap_err()
            .to_string();
        assert!(
            message.starts_with("edited.json: a malformed session"),
            "{message}"
        );
        assert!(message.contains(words), "{words}: {message}");
    }
}

#[test]
fn the_cli_saves_reopens_and_notices_changes() {
    let dir = recording();
    let d = dir.path();
    let out = handeye(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--theta-t",
            "20",
            "--codebook",
            "150",
            "--session",
            "run.json",
            "--out",
            "result.json",
        ],
        d,
    );
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("saved the session to run.json"));
    let session = Session::open(&d.join("run.json")).unwrap();
    assert_eq!(session.config.theta_t_deg, 20.0);
    assert_eq!(session.config.codebook, 150);
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("result.json")).unwrap()).unwrap();
    assert_eq!(session.result.as_ref(), Some(&result));

    // Reopened alone: the session's parameters, the same X.
    let out = handeye(&["calibrate", "--session", "run.json"], d);
    assert!(out.status.success(), "{}", text(&out));
    let said = text(&out);
    assert!(said.contains("opened session run.json"), "{said}");
    assert!(said.contains("the recomputed X is the session's"), "{said}");
    assert!(said.contains("θt = 20°"), "{said}");

    // A changed input is named, and the X recomputed from it.
    let hand = d.join("hand.tum");
    let content = std::fs::read_to_string(&hand).unwrap();
    let edited: Vec<&str> = content
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(5)
        .collect();
    std::fs::write(&hand, edited.join("\n")).unwrap();
    let out = handeye(&["calibrate", "--session", "run.json"], d);
    assert!(out.status.success(), "{}", text(&out));
    let said = text(&out);
    assert!(said.contains("warning: the hand file"), "{said}");
    assert!(
        said.contains("has changed since the session was saved"),
        "{said}"
    );
    // The difference is said in the recording's unit.
    assert!(
        said.lines().any(
            |l| l.starts_with("the recomputed X differs from the session's by")
                && l.ends_with(" mm")
        ),
        "{said}"
    );

    // A missing input stops with one line naming it.
    std::fs::remove_file(d.join("eye.tum")).unwrap();
    let out = handeye(&["calibrate", "--session", "run.json"], d);
    assert!(!out.status.success());
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("the eye file"), "{said}");
    assert!(said.contains("cannot be read"), "{said}");
}

#[test]
fn the_cli_never_writes_an_input() {
    let dir = recording();
    let d = dir.path();
    let before = std::fs::read(d.join("eye.tum")).unwrap();
    for flag in ["--out", "--session"] {
        let out = handeye(
            &[
                "calibrate",
                "--hand",
                "hand.tum",
                "--eye",
                "eye.tum",
                flag,
                "eye.tum",
            ],
            d,
        );
        assert!(!out.status.success(), "{flag}");
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(said.contains("never writes its inputs"), "{flag}: {said}");
        assert_eq!(std::fs::read(d.join("eye.tum")).unwrap(), before);
    }
    let sweep = [
        "sweep",
        "--hand",
        "hand.tum",
        "--eye",
        "eye.tum",
        "--codebook",
        "50:100:50",
    ];
    for outputs in [
        &["--out", "eye.tum"][..],
        &["--out", "sweep.csv", "--plot", "eye.tum"][..],
    ] {
        let out = handeye(&[&sweep[..], outputs].concat(), d);
        assert!(!out.status.success(), "{outputs:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("never writes its inputs"));
        assert_eq!(std::fs::read(d.join("eye.tum")).unwrap(), before);
    }
    // Outputs are readable like any file, although written through a private temporary file.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let out = handeye(
            &[
                "calibrate",
                "--hand",
                "hand.tum",
                "--eye",
                "eye.tum",
                "--out",
                "r.json",
            ],
            d,
        );
        assert!(out.status.success());
        let mode = std::fs::metadata(d.join("r.json"))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o644);
    }
}

/// A session written on 2026-12-16 (the sample, default parameters): sessions of today's
/// format must load in every later version.
const TODAYS_SESSION: &str = include_str!("fixtures/sessions/2026-12-16.session.json");

#[test]
fn a_session_of_2026_12_16_loads_and_fields_it_lacks_read_as_their_defaults() {
    let path = Path::new("2026-12-16.session.json");
    let session = Session::from_json(TODAYS_SESSION, path).unwrap();
    assert_eq!(session.config, Config::default());
    assert_eq!(session.inputs.len(), 2);
    assert_eq!(session.inputs[0].path, Path::new("hand.tum"));
    // Fields a future version adds are missing from today's file: removed here, they read as
    // the defaults (frame_fit as off, as sessions from before it existed were computed).
    let mut value: serde_json::Value = serde_json::from_str(TODAYS_SESSION).unwrap();
    let config = value["config"].as_object_mut().unwrap();
    for key in [
        "lbg",
        "robust",
        "bootstrap",
        "consistency",
        "eval",
        "frame_fit",
    ] {
        config.remove(key).unwrap();
    }
    config["conventions"]
        .as_object_mut()
        .unwrap()
        .remove("setup")
        .unwrap();
    value["reading"]["hand"]
        .as_object_mut()
        .unwrap()
        .remove("scale")
        .unwrap();
    let older = Session::from_json(&value.to_string(), path).unwrap();
    let expected = Config {
        frame_fit: false,
        ..Config::default()
    };
    assert_eq!(older.config, expected);
    assert_eq!(older.reading.hand.scale, 1.0);
}

#[test]
fn a_session_whose_streams_are_read_otherwise_than_by_scale_is_refused() {
    let path = Path::new("edited.session.json");
    let mut value: serde_json::Value = serde_json::from_str(TODAYS_SESSION).unwrap();
    // Another scale per stream is what handeye writes: it loads, and reads back as it was.
    value["reading"]["eye"]["scale"] = serde_json::json!(1000.0);
    let scaled = Session::from_json(&value.to_string(), path).unwrap();
    let reading = scaled.reading.reading();
    assert_eq!((reading.hand_scale, reading.eye_scale), (1.0, 1000.0));
    assert_eq!(
        handeye::session::SessionReading::new(&reading, scaled.reading.every),
        scaled.reading
    );
    // Another quaternion order for the eye stream alone is not: it would be read as the hand's.
    value["reading"]["eye"]["quat_order"] = serde_json::json!("wxyz");
    let error = Session::from_json(&value.to_string(), path)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("the hand and eye readings differ in more than their scale"),
        "{error}"
    );
}

/// Units declared when a session was saved are declared again when it is reopened, not
/// detected anew: the result's unit is "given" both times.
#[test]
fn a_session_keeps_the_declared_units() {
    let dir = recording();
    let unit_source = |json: &str| -> String {
        let value: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(json)).unwrap()).unwrap();
        value["units"]["translation_source"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let saved = handeye(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--hand-units",
            "mm",
            "--eye-units",
            "mm",
            "--codebook",
            "100",
            "--session",
            "s.json",
            "--out",
            "first.json",
            "--quiet",
        ],
        dir.path(),
    );
    assert!(saved.status.success(), "{}", text(&saved));
    assert_eq!(unit_source("first.json"), "given");
    let session: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(session["reading"]["declared_unit"], "mm");
    let reopened = handeye(
        &[
            "calibrate",
            "--session",
            "s.json",
            "--out",
            "again.json",
            "--quiet",
        ],
        dir.path(),
    );
    assert!(reopened.status.success(), "{}", text(&reopened));
    assert_eq!(unit_source("again.json"), "given");
    // Without declared units the session says nothing of them, and the unit is detected.
    let plain = handeye(
        &[
            "calibrate",
            "--hand",
            "hand.tum",
            "--eye",
            "eye.tum",
            "--codebook",
            "100",
            "--session",
            "p.json",
            "--quiet",
        ],
        dir.path(),
    );
    assert!(plain.status.success(), "{}", text(&plain));
    let session = std::fs::read_to_string(dir.path().join("p.json")).unwrap();
    assert!(!session.contains("declared_unit"), "{session}");
}
