//! A proptest stand-in for the cargo-fuzz targets in `fuzz/`: the same
//! target functions on random bytes, on random token soup, and on
//! mutations of the example schedules. They must not panic.

mod common;

use common::{EXAMPLES, schedules_dir};
use point_schedule_dsl::fuzzing::{load_json, parse_text};
use proptest::prelude::*;

fn example_bytes() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for name in EXAMPLES {
        for ext in ["dsl", "json"] {
            out.push(std::fs::read(schedules_dir().join(format!("{name}.{ext}"))).unwrap());
        }
    }
    out
}

/// An example with some bytes overwritten, inserted or cut.
fn mutated() -> impl Strategy<Value = Vec<u8>> {
    let seeds = example_bytes();
    (
        0..seeds.len(),
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..8),
    )
        .prop_map(move |(i, edits)| {
            let mut b = seeds[i].clone();
            for (at, byte, kind) in edits {
                if b.is_empty() {
                    break;
                }
                let k = at.index(b.len());
                match kind {
                    0 => b[k] = byte,
                    1 => b.insert(k, byte),
                    _ => b.truncate(k),
                }
            }
            b
        })
}

fn token_soup() -> impl Strategy<Value = String> {
    let tok = prop::sample::select(vec![
        "schedule",
        "version",
        "1",
        "behaviours",
        "[",
        "]",
        "keep_lane",
        "change_left",
        ",",
        "step",
        "s",
        "{",
        "}",
        "plan",
        "(",
        ")",
        "done",
        "when",
        "all",
        "any",
        "not",
        "speed",
        ">",
        "<=",
        "20",
        "m/s",
        "m",
        "s",
        "timeout",
        "->",
        "abort",
        "skip",
        "goto",
        "next",
        "end",
        "guard",
        "then",
        "switch",
        "repeat",
        "until",
        "at",
        "most",
        "times",
        "captured",
        "\"p\"",
        "=",
        "target_speed",
        "-3.5",
        "gap",
        "left",
        "front",
        "for",
        "start",
        "hold",
        "in_lane",
        "target",
    ]);
    prop::collection::vec(tok, 0..60).prop_map(|v| v.join(" "))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn random_bytes(data in prop::collection::vec(any::<u8>(), 0..400)) {
        parse_text(&data);
        load_json(&data);
    }

    #[test]
    fn mutated_examples(data in mutated()) {
        parse_text(&data);
        load_json(&data);
    }

    #[test]
    fn token_soup_parses_or_fails_cleanly(text in token_soup()) {
        parse_text(text.as_bytes());
    }
}

#[test]
fn the_examples_themselves_pass_the_targets() {
    for b in example_bytes() {
        parse_text(&b);
        load_json(&b);
    }
}

#[test]
fn pathological_inputs() {
    let deep_json = "{\"version\":1,\"behaviours\":[],\"steps\":[{\"id\":\"a\",\"plan\":{\"planner\":\"keep_lane\"},\"done\":"
        .to_string()
        + &"{\"op\":\"not\",\"arg\":".repeat(5000)
        + "{\"op\":\"is_rightmost\"}"
        + &"}".repeat(5000)
        + ",\"timeout\":{\"after\":1,\"then\":{\"action\":\"skip\"}}}]}";
    load_json(deep_json.as_bytes());
    parse_text("all(".repeat(5000).as_bytes());
    parse_text("\"unterminated".as_bytes());
    parse_text("schedule version 99999999999999999999".as_bytes());
    parse_text("x \u{1F600} \\u{d800}".as_bytes());
}
