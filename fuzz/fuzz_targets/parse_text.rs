//! Fuzzes the text parser: parse, print, re-parse, check, render.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    point_schedule_dsl::fuzzing::parse_text(data);
});
