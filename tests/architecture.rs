//! The dependency rules of docs/ARCHITECTURE.md, checked: the library never imports the app or
//! the command line, the command line reaches the app through `app::launch` only, the window's
//! data set is written by loading and pairing only, and without the `gui` feature no GUI crate
//! is built.

use std::path::{Path, PathBuf};
use std::process::Command;

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Lines of `files` that name any of `needles` outside comments.
fn offending(files: &[PathBuf], needles: &[&str]) -> Vec<String> {
    let mut found = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(file).unwrap();
        for (k, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or_default();
            if let Some(needle) = needles.iter().find(|n| code.contains(*n)) {
                found.push(format!("{}:{}: {needle}", file.display(), k + 1));
            }
        }
    }
    found
}

#[test]
fn the_library_imports_neither_the_app_nor_the_command_line_nor_a_gui_crate() {
    let mut files = Vec::new();
    sources(&src(), &mut files);
    let library: Vec<PathBuf> = files
        .into_iter()
        .filter(|f| {
            !f.starts_with(src().join("app"))
                && !f.starts_with(src().join("cli"))
                && !f.ends_with("main.rs")
        })
        .collect();
    assert!(library.len() > 20, "{library:?}");
    let found = offending(
        &library,
        &[
            "crate::app",
            "crate::cli",
            "egui",
            "eframe",
            "wgpu",
            "winit",
            "rfd::",
            "glam::",
        ],
    );
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn the_command_line_reaches_the_app_only_through_launch() {
    let mut files = Vec::new();
    sources(&src().join("cli"), &mut files);
    let mut found = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for (k, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or_default();
            let mut rest = code;
            while let Some(at) = rest.find("app::") {
                let after = &rest[at + "app::".len()..];
                if !(after.starts_with("launch(") || after.starts_with("Launch ")) {
                    found.push(format!("{}:{}: {}", file.display(), k + 1, line.trim()));
                }
                rest = after;
            }
            for gui in ["egui", "eframe", "wgpu", "rfd::"] {
                if code.contains(gui) {
                    found.push(format!("{}:{}: {gui}", file.display(), k + 1));
                }
            }
        }
    }
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn only_loading_and_pairing_write_the_data_set_on_screen() {
    let app = src().join("app");
    let writers = [
        "mod.rs",
        "bag.rs",
        "loaded.rs",
        "follow.rs",
        "session.rs",
        "history.rs",
        "tests.rs",
    ];
    let mut files = Vec::new();
    sources(&app, &mut files);
    let readers: Vec<PathBuf> = files
        .into_iter()
        .filter(|f| !(f.parent() == Some(app.as_path()) && writers.iter().any(|w| f.ends_with(w))))
        .collect();
    // The panels, the prompt, the sweep, the scene, the sphere, the help and the results.
    assert!(readers.len() >= 12, "{readers:?}");
    assert!(readers.iter().any(|f| f.ends_with("panels/results.rs")));
    let found = offending(
        &readers,
        &[
            ".set_stream(",
            ".set_truth(",
            ".declare(",
            ".set_data(",
            ".clear_data(",
            "loaded =",
            "&mut self.loaded",
            "&mut app.loaded",
        ],
    );
    assert!(found.is_empty(), "{found:#?}");
}

/// The crates `cargo tree` lists for the library and binary (no dev-dependencies).
fn tree(features: &[&str]) -> String {
    let out = Command::new(env!("CARGO"))
        .args([
            "tree",
            "--offline",
            "-e",
            "normal,build",
            "--prefix",
            "none",
        ])
        .args(features)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn without_the_gui_feature_no_gui_crate_is_built() {
    let gui = ["egui", "eframe", "wgpu", "winit", "rfd"];
    let names = |text: &str| -> Vec<String> {
        text.lines()
            .filter_map(|l| l.split_whitespace().next())
            .filter(|name| gui.iter().any(|g| name.starts_with(g)))
            .map(String::from)
            .collect()
    };
    let with = names(&tree(&[]));
    for g in gui {
        assert!(with.iter().any(|n| n.starts_with(g)), "{g} not in {with:?}");
    }
    let without = names(&tree(&["--no-default-features"]));
    assert!(without.is_empty(), "{without:?}");
}
