//! Fuzzes the JSON loader: load, re-serialize, round-trip, check, render.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    point_schedule_dsl::fuzzing::load_json(data);
});
