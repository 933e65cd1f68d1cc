//! Fuzzes the tum reader: any bytes must give poses or a typed error, never a panic,
//! hang or unbounded allocation.
#![no_main]

use handeye::pose::Format;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    handeye::fuzzing::parse_any(data, Some(Format::Tum));
});
