//! Finite numbers of any magnitude through reading, pairing, detection and every solver.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    handeye::fuzzing::calibrate_numbers(data);
});
