//! Every input the fuzzers (fuzz/, `scripts/fuzz.sh`) ever found a problem with, replayed
//! through the same checks: tests/fixtures/fuzz/<target>/ holds them, one directory per target.

use std::path::Path;

use handeye::pose::Format;

fn format_of(target: &str) -> Option<Format> {
    match target {
        "detect" => None,
        "easy_handeye" => Some(Format::EasyHandeye),
        name => Format::ALL.into_iter().find(|f| f.name() == name),
    }
}

#[test]
fn every_fuzzer_finding_is_fixed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz");
    let mut replayed = 0;
    for target in std::fs::read_dir(&root).unwrap() {
        let target = target.unwrap().path();
        let name = target.file_name().unwrap().to_str().unwrap().to_string();
        let known = ["detect", "truth", "session", "numbers"].contains(&name.as_str());
        assert!(
            known || format_of(&name).is_some(),
            "{name} is no fuzz target"
        );
        for input in std::fs::read_dir(&target).unwrap() {
            let input = input.unwrap().path();
            let bytes = std::fs::read(&input).unwrap();
            // Panics, as the fuzzer's target does, if a reader breaks its contract.
            match name.as_str() {
                "truth" => handeye::fuzzing::parse_truth_any(&bytes),
                "session" => handeye::fuzzing::parse_session_any(&bytes),
                "numbers" => handeye::fuzzing::calibrate_numbers(&bytes),
                _ => handeye::fuzzing::parse_any(&bytes, format_of(&name)),
            }
            replayed += 1;
        }
    }
    assert!(
        replayed >= 1,
        "no findings replayed from {}",
        root.display()
    );
}
