//! The hostile-replies corpus (`crates/llm-client/tests/hostile/`) in closed loop: every
//! entry answers `ours` as `--llm reply:ENTRY` on a small native scenario, through the
//! library runner (`runner::run`, as `point-bench run --scenario S0051.json --instruction
//! "change to the left lane" --methods ours --llm reply:ENTRY` builds it). Each run must
//! write its record to `results.jsonl`, fall back to lane keeping exactly when the manifest
//! says so, carry no error, and simulate the whole scenario.

#[path = "../../llm-client/tests/hostile/corpus.rs"]
mod corpus;

use point_bench::dataset;
use point_bench::latency::Latency;
use point_bench::method::{LlmSpec, Method};
use point_bench::record::RunRecord;
use point_bench::runner::{self, RunConfig};
use point_schedule_dsl::Behaviour;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// Ticks of the scenario's 20 s at 0.1 s.
const STEPS: u32 = 200;

#[test]
fn every_hostile_reply_runs_to_the_end_and_falls_back_as_the_manifest_says() {
    let dir = tempfile::tempdir().unwrap();
    let entries = corpus::entries();
    assert!(entries.len() >= 30);
    // Committed entries are read in place; generated ones are written out first.
    let mut specs = BTreeMap::new();
    for (i, entry) in entries.iter().enumerate() {
        let path = match &entry.file {
            Some(f) => corpus::dir().join(f),
            None => {
                let p = dir
                    .path()
                    .join(format!("{i:02}-{}", entry.name().replace(':', "-")));
                std::fs::write(&p, entry.bytes()).unwrap();
                p
            }
        };
        let spec = LlmSpec::parse(&format!("reply:{}", path.display())).unwrap();
        specs.insert(spec.to_string(), (entry.clone(), spec));
    }
    assert_eq!(specs.len(), entries.len(), "one backend per entry");
    let out_dir: PathBuf = dir.path().join("out");
    let cfg = RunConfig {
        data_dir: dataset::location::repository_data_dir(),
        split: dataset::Split::Test,
        methods: vec![Method::Ours { context: true }],
        llms: specs.values().map(|(_, s)| s.clone()).collect(),
        model: None,
        jobs: 2,
        limit: None,
        filters: vec![],
        seed: 0,
        latencies: vec![Latency::Fixed(0.0)],
        out_dir: out_dir.clone(),
        progress: false,
        real_data: None,
        user: Some((
            corpus::scenario(),
            dataset::user::UserPair {
                instruction: corpus::INSTRUCTION.into(),
                intents: vec![],
                target_speed_mps: None,
                place: None,
                ego_agent: None,
            },
        )),
        shard: None,
        cancel: Default::default(),
        variants: None,
        variant_limit: None,
        request_timeout: None,
    };
    let started = Instant::now();
    runner::run(&cfg).expect("the runs complete");
    let took = started.elapsed();

    let text = std::fs::read_to_string(out_dir.join("results.jsonl")).unwrap();
    let records: Vec<RunRecord> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), entries.len(), "one record per entry");
    let mut wrong = Vec::new();
    for rec in &records {
        let Some((entry, _)) = specs.get(&rec.llm) else {
            wrong.push(format!("{}: a record for no entry", rec.key));
            continue;
        };
        let name = entry.name();
        let mut ensure = |ok: bool, why: String| {
            if !ok {
                wrong.push(format!("{name}: {why}"));
            }
        };
        ensure(rec.key.contains("@reply:"), format!("key {}", rec.key));
        ensure(rec.model == "reply", format!("model {}", rec.model));
        ensure(rec.error.is_none(), format!("error {:?}", rec.error));
        ensure(rec.steps == STEPS, format!("{} steps", rec.steps));
        ensure(
            rec.fallback != entry.accepted(),
            format!(
                "fallback {} for an entry expected {}",
                rec.fallback, entry.expect
            ),
        );
        ensure(
            rec.llm_usage.prompt_tokens == 0 && rec.llm_usage.completion_tokens == 0,
            format!("usage {:?}", rec.llm_usage),
        );
        // Nothing the reply says bypasses the speed limit.
        ensure(
            rec.scores.speed_limit == 1.0,
            format!("speed-limit score {}", rec.scores.speed_limit),
        );
        if entry.accepted() {
            ensure(
                rec.llm_usage.calls == 1,
                format!("{} calls", rec.llm_usage.calls),
            );
            ensure(
                rec.predicted.as_deref() == Some(&[Behaviour::ChangeLeft][..]),
                format!("predicted {:?}", rec.predicted),
            );
            ensure(
                rec.trace.steps_entered == ["change_left_1"],
                format!("steps entered {:?}", rec.trace.steps_entered),
            );
        } else {
            ensure(
                rec.llm_usage.calls == 2,
                format!("{} calls (initial + repair)", rec.llm_usage.calls),
            );
            ensure(
                rec.predicted.as_deref() == Some(&[Behaviour::KeepLane][..]),
                format!("predicted {:?}", rec.predicted),
            );
            ensure(
                rec.trace.planner_ticks.keys().eq(["keep_lane"]),
                format!("planners {:?}", rec.trace.planner_ticks),
            );
        }
    }
    let fallbacks = records.iter().filter(|r| r.fallback).count();
    println!(
        "{} closed-loop runs ({} fallbacks, {} accepted) in {:.1} s ({:.0} ms per run on 2 workers)",
        records.len(),
        fallbacks,
        records.len() - fallbacks,
        took.as_secs_f64(),
        took.as_secs_f64() * 1e3 / records.len() as f64
    );
    assert!(
        wrong.is_empty(),
        "{} problems:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
