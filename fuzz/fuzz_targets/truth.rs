//! Fuzzes the ground-truth JSON reader: any bytes must give a result or a typed error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    handeye::fuzzing::parse_truth_any(data);
});
