//! The other paradigms in the bench, end to end on smoke pairs with the
//! offline backends: Mode II (`dilu+`, `dilu++`), Mode I (`mode1`) and the
//! Diffusion-ES-style reward terms on PDM-Closed (`diffusion-es-style`).
//!
//! The pairs (from `data/point/pairs.jsonl`, all in the smoke split):
//! - P0144 (scenario S0091): change_left from lane 1 of 3;
//! - P1027 (S0157): "Emergency, stop the car!" in lane 1 of 2;
//! - P0710 (S0120): overtake from lane 0 of 2 (change_left, accelerate,
//!   change_right);
//! - P0593 (S0165): pull over from lane 1 of 2 (change_right, decelerate);
//! - P1227 (S0047): two changes right from lane 3 of 4.

use point_bench::dataset::{self, Split};
use point_bench::latency::Latency;
use point_bench::method::{LlmSpec, Method};
use point_bench::record::RunRecord;
use point_bench::runner::{self, Filter, RunConfig};
use point_schedule_dsl::Behaviour;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("point-paradigms-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn config(
    name: &str,
    methods: Vec<Method>,
    llms: Vec<LlmSpec>,
    scenarios: &[&str],
    jobs: usize,
    latency: f64,
) -> RunConfig {
    RunConfig {
        data_dir: dataset::location::repository_data_dir(),
        split: Split::Smoke,
        methods,
        llms,
        model: None,
        jobs,
        limit: None,
        filters: if scenarios.len() == 1 {
            vec![Filter::parse(&format!("scenario={}", scenarios[0])).unwrap()]
        } else {
            vec![]
        },
        seed: 0,
        latencies: vec![Latency::Fixed(latency)],
        out_dir: tmp(name),
        progress: false,
        real_data: None,
        user: None,
        shard: None,
        cancel: Default::default(),
        variants: None,
        variant_limit: None,
        request_timeout: None,
    }
}

/// Runs `method` with `llm` on the one smoke pair of `scenario`.
fn run_one(method: Method, llm: LlmSpec, scenario: &str, latency: f64) -> RunRecord {
    let name = format!("{method}-{llm}-{scenario}-{latency}").replace(['+', ':'], "p");
    let cfg = config(&name, vec![method], vec![llm], &[scenario], 1, latency);
    let out = runner::run(&cfg).expect("the run completes");
    let _ = std::fs::remove_dir_all(&cfg.out_dir);
    assert_eq!(out.records.len(), 1, "one pair per scenario");
    let rec = out.records.into_iter().next().unwrap();
    assert!(rec.error.is_none(), "{}: {:?}", rec.key, rec.error);
    println!(
        "{}: predicted {:?} label {:?} realized {} ({}/{}) calls {} ticks {:?} latency {}",
        rec.key,
        rec.predicted,
        rec.label,
        rec.realization.realized,
        rec.realization.completed,
        rec.realization.total,
        rec.llm_usage.calls,
        rec.trace.planner_ticks,
        rec.latency_s,
    );
    rec
}

fn behaviours(v: &[&str]) -> Vec<Behaviour> {
    v.iter().map(|s| Behaviour::from_name(s).unwrap()).collect()
}

fn intent_names(r: &RunRecord) -> Vec<&'static str> {
    r.intents.iter().map(|i| i.intent.name()).collect()
}

/// Free of at-fault collisions (nuPlan's metric).
fn no_collision(rec: &RunRecord) -> bool {
    rec.scores.no_at_fault_collisions >= 1.0
}

#[test]
fn dilu_plus_plus_realizes_a_lane_change_but_not_an_emergency_stop() {
    let cl = run_one(Method::DiluPlusPlus, LlmSpec::Oracle, "S0091", 0.0);
    assert_eq!(cl.label, behaviours(&["change_left"]));
    assert!(cl.realization.realized, "{:?}", cl.realization);
    assert!(no_collision(&cl));
    // It changed left, then idled in the new lane.
    assert_eq!(
        cl.predicted,
        Some(behaviours(&["change_left", "keep_lane"]))
    );
    assert_eq!(cl.intent_correct, Some(true));
    // 1 Hz over the 20 s scenario: one selector call per decision.
    let seconds = cl.steps as f64 * 0.1;
    assert_eq!(cl.llm_usage.calls, seconds.ceil() as u32);
    assert!(cl.trace.planner_ticks["change_left"] >= 30);
    assert_eq!(
        cl.trace.planner_ticks.values().sum::<u32>(),
        cl.steps,
        "one planner call per tick"
    );

    // "Emergency, stop the car!" (P1027, from about 8 m/s): Mode II brakes
    // with its decelerate planner and then holds, which here is enough to
    // stop within a comfortable stopping distance (1 s reaction +
    // v²/(2·2.5 m/s²)) of where the stop began.
    let stop = run_one(Method::DiluPlusPlus, LlmSpec::Oracle, "S0157", 0.0);
    assert_eq!(intent_names(&stop), ["stop"]);
    assert!(stop.realization.realized, "{:?}", stop.realization);
    assert!(no_collision(&stop));
    // Braking until stopped, then a held stop (keep_lane while stopped).
    assert_eq!(
        stop.predicted,
        Some(behaviours(&["decelerate", "keep_lane"]))
    );
    // Mode II's five meta-actions cannot say "stop": a slow-down is not
    // recognized as one (recognition compares intents).
    assert_eq!(stop.intent_correct, Some(false));
}

#[test]
fn dilu_plus_follows_the_expert_and_claims_nothing_else() {
    let rec = run_one(Method::DiluPlus, LlmSpec::Oracle, "S0091", 0.0);
    let predicted = rec.predicted.clone().unwrap();
    // Instruction-free: the start lane's expert stays in its lane, so no
    // lane change is chosen and the change_left label is not realized.
    assert!(
        !predicted.iter().any(|b| b.name().starts_with("change_")),
        "{predicted:?}"
    );
    assert_eq!(rec.intent_correct, Some(false));
    assert_eq!(rec.realization.completed, 0);
    assert!(!rec.realization.realized);
    assert!(!rec.trace.planner_ticks.contains_key("change_left"));
    assert_eq!(rec.trace.outcome, "expert-route");
    assert!(no_collision(&rec));
    // Following the expert keeps up with it: progress along the expert
    // route stays high.
    assert!(rec.scores.progress > 0.8, "{}", rec.scores.progress);
    // The rules backend gives the same instruction-free drive.
    let rules = run_one(Method::DiluPlus, LlmSpec::Rules, "S0091", 0.0);
    assert_eq!(rules.predicted, rec.predicted);
    assert_eq!(rules.realization, rec.realization);
}

#[test]
fn mode1_realizes_one_lane_change_but_not_an_overtake() {
    let cl = run_one(Method::Mode1, LlmSpec::Oracle, "S0091", 0.0);
    assert!(cl.realization.realized, "{:?}", cl.realization);
    assert_eq!(cl.predicted, Some(behaviours(&["change_left"])));
    assert_eq!(cl.intent_correct, Some(true));
    assert_eq!(cl.llm_usage.calls, 1);
    assert!(no_collision(&cl));

    // The overtake's configuration ends where it started (target lane =
    // start lane) and asks no speed change: Mode I cannot express it.
    let ot = run_one(Method::Mode1, LlmSpec::Oracle, "S0120", 0.0);
    assert_eq!(
        ot.label,
        behaviours(&["change_left", "accelerate", "change_right"])
    );
    assert_eq!(ot.predicted, Some(behaviours(&["keep_lane"])));
    assert_eq!(ot.intent_correct, Some(false));
    assert!(!ot.realization.realized);
    assert_eq!(ot.realization.completed, 0, "{:?}", ot.realization);
    assert!(!ot.trace.planner_ticks.contains_key("change_left"));

    // A pull-over: one change right, then a stop.
    let po = run_one(Method::Mode1, LlmSpec::Oracle, "S0165", 0.0);
    assert_eq!(
        po.predicted,
        Some(behaviours(&["change_right", "decelerate"]))
    );
    // No place is named ("park it"), so any stop in the rightmost lane
    // counts: the change and then the stop both complete.
    assert_eq!(po.realization.completed, 2, "{:?}", po.realization);
    assert!(po.realization.realized);
}

#[test]
fn diffusion_es_style_changes_left_on_a_change_left_pair() {
    let rec = run_one(
        Method::DiffusionEs { safety: false },
        LlmSpec::Oracle,
        "S0091",
        0.0,
    );
    assert_eq!(rec.predicted, Some(behaviours(&["change_left"])));
    assert!(rec.realization.realized, "{:?}", rec.realization);
    assert!(no_collision(&rec));
    assert_eq!(rec.trace.outcome, "modified");
    assert_eq!(rec.trace.planner_ticks["pdm_closed"], rec.steps);
    // With the LLM's answer 2 s late the change still happens.
    let late = run_one(
        Method::DiffusionEs { safety: false },
        LlmSpec::Oracle,
        "S0091",
        2.0,
    );
    assert!(late.realization.realized, "{:?}", late.realization);
    assert_eq!(late.latency_s, 2.0);
    assert_eq!(late.llm_usage.sim_latency_s, 2.0);
    // The first lane change completes later than without latency.
    assert!(late.realization.completion_times[0] > rec.realization.completion_times[0]);
}

#[test]
fn records_are_identical_for_any_thread_count() {
    let methods = vec![
        Method::DiluPlus,
        Method::DiluPlusPlus,
        Method::Mode1,
        Method::DiffusionEs { safety: false },
    ];
    let strip = |mut v: Vec<RunRecord>| {
        for r in &mut v {
            r.timing = Default::default();
        }
        v
    };
    let mut one = config("j1", methods.clone(), vec![LlmSpec::Oracle], &[], 1, 0.5);
    one.limit = Some(3);
    let mut two = config("j2", methods, vec![LlmSpec::Oracle], &[], 2, 0.5);
    two.limit = Some(3);
    let a = strip(runner::run(&one).unwrap().records);
    let b = strip(runner::run(&two).unwrap().records);
    let _ = std::fs::remove_dir_all(&one.out_dir);
    let _ = std::fs::remove_dir_all(&two.out_dir);
    assert_eq!(a.len(), 12);
    assert!(a.iter().all(|r| r.error.is_none()));
    assert!(a.iter().all(|r| r.latency_s == 0.5));
    assert_eq!(a, b);
}

/// Mode II can sequence what Mode I cannot: with the history, the oracle
/// selector runs an overtake (P0710, S0120: lane 0 of 2) and two changes
/// right in a row (P1227, S0047: lane 3 of 4).
#[test]
fn dilu_plus_plus_sequences_an_overtake_and_two_changes() {
    let ot = run_one(Method::DiluPlusPlus, LlmSpec::Oracle, "S0120", 0.0);
    assert_eq!(
        ot.predicted.as_deref().unwrap()[..3],
        behaviours(&["change_left", "accelerate", "change_right"])[..]
    );
    assert_eq!(ot.intent_correct, Some(true));
    // With the history it sequences the whole overtake, and the strict
    // evaluator sees each step complete in order: out, past, back.
    assert!(ot.realization.realized, "{:?}", ot.realization);
    assert_eq!(ot.realization.completed, 3);
    let t = &ot.realization.completion_times;
    assert!(t[0] < t[1] && t[1] < t[2], "{t:?}");
    assert!(no_collision(&ot));
    let two = run_one(Method::DiluPlusPlus, LlmSpec::Oracle, "S0047", 0.0);
    assert_eq!(
        two.predicted,
        Some(behaviours(&["change_right", "change_right", "keep_lane"]))
    );
    assert!(two.realization.realized, "{:?}", two.realization);
}
