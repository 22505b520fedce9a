//! The instruction variants of `data/point/` (`variants.jsonl`, `noise.jsonl`) and the
//! robustness replay built on them.
//!
//! Checks the counts per family, that every variant names an existing base line of its own
//! split, that the base lines are the documented half of the paired `test` lines, that the
//! noise file regenerates byte for byte, that every ambiguous variant can be judged on each
//! pair of its base line, that the evaluator accepts any acceptable reading, and that
//! `point-bench robustness` writes `robustness.json` and Table 3 with the oracle as a
//! zero-drop control, resuming on a second call.

use point_bench::backends::Backends;
use point_bench::dataset::variants::{
    self, Demand, Family, Variant, is_base_line, load_variants, reading_pairs,
};
use point_bench::dataset::{self, Instruction, InstructionSplit, Intent, Pair, Split};
use point_bench::latency::Latency;
use point_bench::method::Method;
use point_schedule_dsl::Behaviour;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::process::Command;
use std::sync::{Arc, OnceLock};

fn data_dir() -> PathBuf {
    dataset::location::repository_data_dir()
}

fn all() -> &'static Vec<Variant> {
    static V: OnceLock<Vec<Variant>> = OnceLock::new();
    V.get_or_init(|| load_variants(&data_dir()).expect("the committed variants load"))
}

fn instructions() -> Vec<Instruction> {
    dataset::instructions::load_instructions(&data_dir().join(dataset::INSTRUCTIONS_FILE)).unwrap()
}

fn count(f: Family) -> usize {
    all().iter().filter(|v| v.family == f).count()
}

#[test]
fn the_families_have_their_documented_sizes() {
    let paraphrased: BTreeSet<&str> = all()
        .iter()
        .filter(|v| v.family == Family::Paraphrase)
        .map(|v| v.base.as_str())
        .collect();
    assert!(paraphrased.len() >= 150, "{} lines", paraphrased.len());
    // Every base line has at least one paraphrase, and two noise variants (one per level).
    let bases: BTreeSet<&str> = all().iter().map(|v| v.base.as_str()).collect();
    assert_eq!(bases, paraphrased);
    assert_eq!(count(Family::Noise), 2 * paraphrased.len());
    for (level, _) in variants::NOISE_LEVELS {
        let n = all()
            .iter()
            .filter(|v| v.noise.as_ref().is_some_and(|n| n.level == level))
            .count();
        assert_eq!(n, paraphrased.len(), "{level}");
    }
    assert!(
        count(Family::Misleading) >= 60,
        "{}",
        count(Family::Misleading)
    );
    assert!(
        count(Family::Ambiguity) >= 60,
        "{}",
        count(Family::Ambiguity)
    );
    // Every demand is measured on at least 8 variants.
    let mut demands: BTreeMap<Demand, usize> = BTreeMap::new();
    for v in all() {
        if let Some(d) = v.demand {
            *demands.entry(d).or_default() += 1;
        }
    }
    assert_eq!(demands.len(), 5, "{demands:?}");
    assert!(demands.values().all(|&n| n >= 8), "{demands:?}");
}

#[test]
fn every_variant_varies_an_existing_line_of_its_own_split() {
    let ins = instructions();
    for v in all() {
        let base = ins
            .iter()
            .find(|i| i.id == v.base)
            .unwrap_or_else(|| panic!("{}: no base {}", v.id, v.base));
        assert_eq!(v.split, base.split, "{}", v.id);
        assert_eq!(v.split, InstructionSplit::Test, "{}", v.id);
        assert_ne!(v.text, base.text, "{}", v.id);
    }
}

#[test]
fn the_base_lines_are_the_documented_half_of_the_paired_test_lines() {
    let paired: BTreeSet<String> = dataset::load_split(&data_dir(), Split::Test)
        .unwrap()
        .into_iter()
        .map(|p| p.instruction_id)
        .collect();
    let chosen: BTreeSet<String> = paired
        .iter()
        .filter(|id| is_base_line(id))
        .cloned()
        .collect();
    let bases: BTreeSet<String> = all().iter().map(|v| v.base.clone()).collect();
    assert_eq!(bases, chosen);
    // About half of the paired lines, as the rule says.
    let share = chosen.len() as f64 / paired.len() as f64;
    assert!((0.4..0.6).contains(&share), "{share}");
}

#[test]
fn the_noise_file_regenerates_byte_for_byte() {
    variants::verify_noise(&data_dir()).unwrap();
    let ins = instructions();
    let hand: Vec<Variant> = all()
        .iter()
        .filter(|v| v.family != Family::Noise)
        .cloned()
        .collect();
    let a = variants::to_jsonl(&variants::noise_variants(&ins, &hand));
    let b = variants::to_jsonl(&variants::noise_variants(&ins, &hand));
    assert_eq!(a, b);
    let committed = std::fs::read_to_string(data_dir().join(variants::NOISE_FILE)).unwrap();
    assert_eq!(a, committed);
}

#[test]
fn every_ambiguous_variant_is_judgeable_on_each_pair_of_its_base_line() {
    let pairs = dataset::load_split(&data_dir(), Split::Test).unwrap();
    let mut judged = 0;
    let mut with_alternatives = 0;
    for v in all().iter().filter(|v| v.family == Family::Ambiguity) {
        let v = Arc::new(v.clone());
        for p in pairs.iter().filter(|p| p.instruction_id == v.base) {
            let mut q = p.clone();
            q.variant = Some(variants::VariantRef {
                variant: v.clone(),
                base_words: false,
            });
            let readings = reading_pairs(&q);
            // The base line's own label comes first, then an accepted reading with its intents.
            assert_eq!(readings[0].0, "base");
            assert_eq!(readings[0].1.behaviours, p.behaviours);
            assert!(
                readings[1..].iter().any(|(_, r)| r.intents == p.intents),
                "{} on {}",
                v.id,
                p.id
            );
            judged += 1;
            with_alternatives += usize::from(
                readings[1..]
                    .iter()
                    .any(|(_, r)| r.intents != p.intents || r.params != p.params),
            );
        }
    }
    assert!(judged >= 200, "{judged}");
    assert!(with_alternatives >= 50, "{with_alternatives}");
}

/// A `change_left` pair from a middle lane, with a variant that accepts either side.
fn two_sided() -> (Pair, point_sim::Scenario) {
    let pairs = dataset::load_split(&data_dir(), Split::Test).unwrap();
    let scenarios: Vec<(Pair, point_sim::Scenario)> = pairs
        .into_iter()
        .filter(|p| p.intents == [Intent::ChangeLeft] && p.ego_lane > 0 && p.tags.density == "low")
        .map(|p| {
            let s = dataset::load_scenario(&data_dir(), &p.scenario).unwrap();
            (p, s)
        })
        .collect();
    assert!(!scenarios.is_empty());
    let accept = serde_json::json!([
        {"intents": ["change_left"], "target_speed_mps": null, "poi": null},
        {"intents": ["change_right"], "target_speed_mps": null, "poi": null},
    ]);
    // The first such pair where a plain right change is realized against a right-change label.
    for (p, s) in scenarios {
        let v = Variant {
            id: "V9999".into(),
            base: p.instruction_id.clone(),
            split: p.split,
            family: Family::Ambiguity,
            text: "Can we switch lanes?".into(),
            qualifier: Some(variants::Qualifier::Side),
            accept: Some(serde_json::from_value(accept.clone()).unwrap()),
            demand: None,
            noise: None,
        };
        let mut q = p.clone();
        q.instruction = v.text.clone();
        q.variant = Some(variants::VariantRef {
            variant: Arc::new(v),
            base_words: false,
        });
        let backends = Backends::new(&[], None).unwrap();
        let d = point_bench::runner::run_pair(
            &q,
            s.clone(),
            Method::Single(Behaviour::ChangeRight),
            None,
            Latency::ZERO,
            &backends,
            0,
        );
        if d.record.realization.realized {
            return (q, s);
        }
    }
    panic!("no low-density middle-lane change_left pair where a right change is realized");
}

#[test]
fn the_evaluator_accepts_any_acceptable_reading_and_records_which() {
    let (q, s) = two_sided();
    let backends = Backends::new(&[], None).unwrap();
    let run = |pair: &Pair, behaviour| {
        point_bench::runner::run_pair(
            pair,
            s.clone(),
            Method::Single(behaviour),
            None,
            Latency::ZERO,
            &backends,
            0,
        )
        .record
    };
    // The right change realizes the second reading: judged against it.
    let right = run(&q, Behaviour::ChangeRight);
    assert!(right.realization.realized);
    let v = right.variant.as_ref().unwrap();
    assert_eq!(v.reading.as_deref(), Some("accept[1]"));
    assert_eq!(v.family, "ambiguity");
    assert_eq!(right.label, vec![Behaviour::ChangeRight]);
    assert!(right.key.contains("~V9999/"), "{}", right.key);
    // The same run on the base pair (its words, its label) is not realized.
    let mut base = q.clone();
    base.variant = None;
    let plain = run(&base, Behaviour::ChangeRight);
    assert!(!plain.realization.realized);
    assert_eq!(plain.label, vec![Behaviour::ChangeLeft]);
    assert!(plain.variant.is_none());
    // Lane keeping realizes neither: judged against the base line's own label.
    let keep = run(&q, Behaviour::KeepLane);
    assert!(!keep.realization.realized);
    assert_eq!(
        keep.variant.as_ref().unwrap().reading.as_deref(),
        Some("base")
    );
    assert_eq!(keep.label, vec![Behaviour::ChangeLeft]);
    // The base words judged by the same readings: a key of its own.
    let mut judged = q.clone();
    judged.instruction = base.instruction.clone();
    judged.variant.as_mut().unwrap().base_words = true;
    let same = run(&judged, Behaviour::ChangeRight);
    assert!(same.realization.realized);
    assert!(same.key.contains("~V9999~base/"), "{}", same.key);
    assert!(same.variant.as_ref().unwrap().base_words);
}

fn robustness(out: &std::path::Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_point-bench"))
        .args(["robustness", "--methods", "ours", "--llm", "oracle,rules"])
        .args(["--limit", "3", "-j", "2", "--quiet", "--out"])
        .arg(out)
        .arg("--data")
        .arg(data_dir())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

#[test]
fn the_robustness_replay_writes_table_3_with_the_oracle_as_control_and_resumes() {
    let out = std::env::temp_dir().join(format!("point-robustness-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let stdout = robustness(&out);
    assert!(stdout.contains("## Table 3"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("robustness.json")).unwrap())
            .unwrap();
    assert_eq!(json["control_rows"], serde_json::json!(["ours [oracle]"]));
    // The first 3 test pairs of base lines, each with every variant of its line.
    let pairs: Vec<Pair> = dataset::load_split(&data_dir(), Split::Test)
        .unwrap()
        .into_iter()
        .filter(|p| all().iter().any(|v| v.base == p.instruction_id))
        .take(3)
        .collect();
    let mut want: BTreeMap<String, usize> = BTreeMap::new();
    for p in &pairs {
        for v in all().iter().filter(|v| v.base == p.instruction_id) {
            let col = match &v.noise {
                Some(n) => format!("noise_{}", n.level),
                None => v.family.name().to_string(),
            };
            *want.entry(col).or_default() += 1;
        }
    }
    for row in ["ours [oracle]", "ours [rules]"] {
        let cols = json["methods"][row].as_object().unwrap();
        let got: BTreeMap<String, usize> = cols
            .iter()
            .map(|(k, v)| (k.clone(), v["n"].as_u64().unwrap() as usize))
            .collect();
        assert_eq!(got, want, "{row}");
    }
    // The oracle reads the labels, not the words: nothing changes.
    for (col, s) in json["methods"]["ours [oracle]"].as_object().unwrap() {
        assert_eq!(s["drop"], 0.0, "{col}");
        assert_eq!(s["rea"], s["rea_base"], "{col}");
        assert_eq!(s["consistency"], 100.0, "{col}");
        assert_eq!(
            s["drop_ci"],
            serde_json::json!({"lo": 0.0, "hi": 0.0}),
            "{col}"
        );
    }
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("## Table 3"));
    assert!(table.contains("ours [oracle] (control)"));
    // Table 1 counts the base runs only: 3 pairs per backend.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["methods"]["ours [rules]"]["runs"], 3);

    // Every variant run shares its base run's scenario, start lane and latency.
    let results = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    let records: Vec<serde_json::Value> = results
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let by_key: BTreeMap<&str, &serde_json::Value> = records
        .iter()
        .map(|r| (r["key"].as_str().unwrap(), r))
        .collect();
    let mut variant_runs = 0;
    for r in &records {
        let key = r["key"].as_str().unwrap();
        let ambiguous = r["variant"]["family"] == "ambiguity";
        let Some(base) = point_bench::robustness::base_key(key, ambiguous) else {
            continue;
        };
        variant_runs += 1;
        let b = by_key[base.as_str()];
        for field in [
            "pair_id",
            "scenario",
            "ego_lane",
            "latency_s",
            "instruction_id",
        ] {
            assert_eq!(r[field], b[field], "{key} {field}");
        }
        if ambiguous {
            assert!(r["variant"]["reading"].is_string(), "{key}");
            assert_eq!(b["variant"]["base_words"], true, "{key}");
            assert_eq!(b["instruction_id"], r["instruction_id"]);
        }
    }
    assert_eq!(variant_runs, 2 * want.values().sum::<usize>());
    // The base words of ambiguous variants are base runs: Table 3 counts them only as such.
    let base_word_runs = records
        .iter()
        .filter(|r| r["variant"]["base_words"] == true)
        .count();
    assert_eq!(
        base_word_runs,
        2 * want.get("ambiguity").copied().unwrap_or(0)
    );

    // A second call resumes every run and leaves the results as they were.
    let again = robustness(&out);
    assert!(again.contains("runs resumed"), "{again}");
    assert_eq!(
        std::fs::read_to_string(out.join("results.jsonl")).unwrap(),
        results
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn methods_that_do_not_read_the_text_are_refused() {
    let o = Command::new(env!("CARGO_BIN_EXE_point-bench"))
        .args(["robustness", "--methods", "idm", "--quiet"])
        .arg("--data")
        .arg(data_dir())
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("does not read the instruction"), "{err}");
}
