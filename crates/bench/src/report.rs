//! Aggregates run records into `summary.json`, `table.md` and `table.csv`:
//! Table 1 (one row per method), Table 2 (ablations), breakdowns per intent,
//! per density and per instruction split (`tune` in-sample, `test` held
//! out), the latency sweep and a timing block.
//!
//! **Uncertainty.** REA and intent accuracy carry 95 % confidence intervals
//! from a percentile bootstrap clustered by instruction ([`cluster_ci`]):
//! each instruction has about three pairs whose outcomes are correlated, so
//! whole instructions are resampled, [`BOOTSTRAP_RESAMPLES`] times, with a
//! fixed seed (the intervals are deterministic like everything else).
//!
//! **Upper bounds.** Rows answered by the `oracle` backend read the labels;
//! they bound what interpretation can reach and are marked as such.

use crate::record::RunRecord;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Resamples of the clustered bootstrap.
pub const BOOTSTRAP_RESAMPLES: usize = 1000;
/// Seed of the clustered bootstrap.
pub const BOOTSTRAP_SEED: u64 = 0x626f_6f74;

/// A 95 % confidence interval (fractions).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Interval {
    /// 2.5th percentile.
    pub lo: f64,
    /// 97.5th percentile.
    pub hi: f64,
}

/// The 95 % percentile-bootstrap interval of the mean of `outcome` over
/// `runs`, resampling instructions (clusters) with replacement; `None` when
/// no run has an outcome.
pub fn cluster_ci(
    runs: &[&RunRecord],
    outcome: impl Fn(&RunRecord) -> Option<bool>,
) -> Option<Interval> {
    let mut clusters: BTreeMap<&str, (f64, f64)> = BTreeMap::new();
    for r in runs {
        if let Some(ok) = outcome(r) {
            let c = clusters.entry(r.instruction_id.as_str()).or_default();
            c.0 += f64::from(u8::from(ok));
            c.1 += 1.0;
        }
    }
    let sums: Vec<(f64, f64)> = clusters.into_values().collect();
    if sums.is_empty() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let mut means: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            let (mut hit, mut n) = (0.0, 0.0);
            for _ in 0..sums.len() {
                let (h, k) = sums[rng.random_range(0..sums.len())];
                hit += h;
                n += k;
            }
            hit / n
        })
        .collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * (means.len() - 1) as f64).round() as usize).min(means.len() - 1)];
    Some(Interval {
        lo: at(0.025),
        hi: at(0.975),
    })
}

/// Means over a group of runs.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Aggregate {
    /// Runs in the group.
    pub runs: usize,
    /// Fraction realized.
    pub realization: f64,
    /// Mean no-at-fault-collision score.
    pub collision: f64,
    /// Mean TTC score.
    pub ttc: f64,
    /// Mean drivable-area score.
    pub drivable: f64,
    /// Mean speed-limit score.
    pub speed: f64,
    /// Mean driving-direction score.
    pub direction: f64,
    /// Mean progress score.
    pub progress: f64,
    /// Mean comfort score (nuPlan's definition).
    pub comfort: f64,
    /// Mean comfort score on the felt signals (documented variant).
    #[serde(default)]
    pub comfort_felt: f64,
    /// Mean closed-loop score.
    pub score: f64,
    /// Intent recognition accuracy over runs that predict intents.
    pub intent: Option<f64>,
    /// 95 % interval of `realization`, clustered by instruction.
    #[serde(default)]
    pub realization_ci: Option<Interval>,
    /// 95 % interval of `intent`, clustered by instruction.
    #[serde(default)]
    pub intent_ci: Option<Interval>,
    /// Fraction of runs that fell back to lane keeping.
    pub fallback: f64,
    /// Mean LLM calls per scenario.
    pub llm_calls: f64,
    /// Fraction of runs with an at-fault collision.
    pub at_fault_rate: f64,
    /// Runs that ended with an error.
    pub errors: usize,
    /// Fraction of runs in which the safety layer intervened at least once.
    #[serde(default)]
    pub intervened: f64,
    /// Mean safety-layer interventions (ticks) per run.
    #[serde(default)]
    pub interventions: f64,
}

impl Aggregate {
    /// Aggregates `runs`.
    pub fn of<'a>(runs: impl IntoIterator<Item = &'a RunRecord>) -> Self {
        let runs: Vec<&RunRecord> = runs.into_iter().collect();
        let n = runs.len().max(1) as f64;
        let mean = |f: &dyn Fn(&RunRecord) -> f64| runs.iter().map(|r| f(r)).sum::<f64>() / n;
        let predicted: Vec<bool> = runs.iter().filter_map(|r| r.intent_correct).collect();
        Aggregate {
            runs: runs.len(),
            realization: mean(&|r| r.realization.realized as u8 as f64),
            collision: mean(&|r| r.scores.no_at_fault_collisions),
            ttc: mean(&|r| r.scores.ttc),
            drivable: mean(&|r| r.scores.drivable),
            speed: mean(&|r| r.scores.speed_limit),
            direction: mean(&|r| r.scores.direction),
            progress: mean(&|r| r.scores.progress),
            comfort: mean(&|r| r.scores.comfort),
            comfort_felt: mean(&|r| r.scores.comfort_felt),
            score: mean(&|r| r.scores.score),
            intent: (!predicted.is_empty())
                .then(|| predicted.iter().filter(|&&c| c).count() as f64 / predicted.len() as f64),
            realization_ci: None,
            intent_ci: None,
            fallback: mean(&|r| r.fallback as u8 as f64),
            llm_calls: mean(&|r| r.llm_usage.calls as f64),
            at_fault_rate: mean(&|r| (r.scores.no_at_fault_collisions < 1.0) as u8 as f64),
            errors: runs.iter().filter(|r| r.error.is_some()).count(),
            intervened: mean(&|r| (r.trace.interventions > 0) as u8 as f64),
            interventions: mean(&|r| r.trace.interventions as f64),
        }
    }
}

/// Wall-clock figures of a bench invocation.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TimingBlock {
    /// Runs executed in this invocation (resumed ones excluded).
    pub runs_executed: usize,
    /// Total wall time (s).
    pub wall_s: f64,
    /// Runs per second.
    pub runs_per_s: f64,
    /// Mean wall ms per simulated step over executed runs.
    pub ms_per_step: f64,
    /// Worker threads.
    pub threads: usize,
    /// Distinct pairs among the executed runs.
    #[serde(default)]
    pub pairs: usize,
    /// Pairs per second: distinct pairs over the wall time (each pair run
    /// by every selected method).
    #[serde(default)]
    pub pairs_per_s: f64,
    /// Per method label, over its executed runs.
    #[serde(default)]
    pub by_method: BTreeMap<String, MethodTiming>,
}

/// Wall-clock figures of one method's executed runs. Runs share the
/// cores, so these are CPU-time-like costs, not shares of the total wall.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MethodTiming {
    /// Runs executed.
    pub runs: usize,
    /// Median wall time of one run (ms).
    pub median_run_ms: f64,
    /// Sum of run wall times over simulated steps (ms).
    pub ms_per_step: f64,
}

impl TimingBlock {
    /// The figures of `runs`, executed in `wall_s` seconds on `threads`
    /// workers.
    pub fn of(runs: &[RunRecord], wall_s: f64, threads: usize) -> Self {
        let all: Vec<&RunRecord> = runs.iter().collect();
        let per_step = |rs: &[&RunRecord]| {
            let steps: f64 = rs.iter().map(|r| r.steps as f64).sum();
            let ms: f64 = rs.iter().map(|r| r.timing.wall_ms).sum();
            if steps > 0.0 { ms / steps } else { 0.0 }
        };
        let mut groups: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
        for r in runs {
            groups.entry(label(r)).or_default().push(r);
        }
        let by_method = groups
            .into_iter()
            .map(|(m, rs)| {
                let mut ms: Vec<f64> = rs.iter().map(|r| r.timing.wall_ms).collect();
                ms.sort_by(f64::total_cmp);
                let median = match ms.len() {
                    0 => 0.0,
                    n if n % 2 == 1 => ms[n / 2],
                    n => 0.5 * (ms[n / 2 - 1] + ms[n / 2]),
                };
                let t = MethodTiming {
                    runs: rs.len(),
                    median_run_ms: median,
                    ms_per_step: per_step(&rs),
                };
                (m, t)
            })
            .collect();
        let pairs = runs
            .iter()
            .map(|r| r.pair_id.as_str())
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        let wall = wall_s.max(1e-9);
        TimingBlock {
            runs_executed: runs.len(),
            wall_s,
            runs_per_s: runs.len() as f64 / wall,
            ms_per_step: per_step(&all),
            threads: threads.max(1),
            pairs,
            pairs_per_s: pairs as f64 / wall,
            by_method,
        }
    }
}

/// The whole summary.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Summary {
    /// Per method label (`method` plus `llm` where relevant), Table 1.
    pub methods: BTreeMap<String, Aggregate>,
    /// Method label -> category.
    pub categories: BTreeMap<String, String>,
    /// Per method label, per intent.
    pub by_intent: BTreeMap<String, BTreeMap<String, Aggregate>>,
    /// Per method label, per density.
    pub by_density: BTreeMap<String, BTreeMap<String, Aggregate>>,
    /// Per method label, per instruction split (`tune`, `test`).
    #[serde(default)]
    pub by_split: BTreeMap<String, BTreeMap<String, Aggregate>>,
    /// Per method label, how many unrealized runs failed for each cause
    /// (`error` for runs that ended in an error).
    #[serde(default)]
    pub failures: BTreeMap<String, BTreeMap<String, usize>>,
    /// Per method label, per labelled behaviour: time to realize it (s,
    /// from the step's start to its completion), median and 90th
    /// percentile over completed steps; `run` is the whole label, from the
    /// start of the run, over realized runs.
    #[serde(default)]
    pub time_to_realize: BTreeMap<String, BTreeMap<String, Spread>>,
    /// Per method label, per `--latency` setting (`0.5`, `measured`, ...).
    pub by_latency: BTreeMap<String, BTreeMap<String, Aggregate>>,
    /// Timing of the invocation that wrote this summary.
    pub timing: TimingBlock,
    /// The dataset, prompt version and commit the runs were made with.
    #[serde(default)]
    pub provenance: Option<crate::provenance::Provenance>,
    /// Runs on recorded traffic (the `real` split): Table 1 over the
    /// recorded window alone, and how the runs ended.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recorded: Option<RecordedWindow>,
}

/// The `real` split's extra figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RecordedWindow {
    /// Per method label, Table 1 over the recorded window (the ego's log).
    pub methods: BTreeMap<String, Aggregate>,
    /// Per method label, runs that ended at the map's edge before the horizon.
    pub map_end: BTreeMap<String, usize>,
    /// Per method label, mean agents per run that handed over from their
    /// logs (to IDM, or leaving).
    pub handovers_per_run: BTreeMap<String, f64>,
}

/// The records of recorded-traffic runs with their scores and realization
/// replaced by the recorded window's; others are dropped.
fn window_records(records: &[RunRecord]) -> Vec<RunRecord> {
    records
        .iter()
        .filter_map(|r| {
            let w = &r.real.as_ref()?.window;
            let mut c = r.clone();
            c.scores = w.scores;
            c.realization.realized = w.realized;
            Some(c)
        })
        .collect()
}

/// The recorded-window figures of `records`, when any ran on recorded traffic.
fn recorded_window(records: &[RunRecord]) -> Option<RecordedWindow> {
    let window = window_records(records);
    if window.is_empty() {
        return None;
    }
    let inner = summarize_runs(&window, TimingBlock::default());
    let mut out = RecordedWindow {
        methods: inner.methods,
        ..Default::default()
    };
    let mut groups: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
    for r in records.iter().filter(|r| r.real.is_some()) {
        groups.entry(label(r)).or_default().push(r);
    }
    for (m, runs) in groups {
        let real = || runs.iter().filter_map(|r| r.real.as_ref());
        out.map_end
            .insert(m.clone(), real().filter(|x| x.ended == "map_end").count());
        let handed: usize = real().map(|x| x.handovers.len()).sum();
        out.handovers_per_run
            .insert(m, handed as f64 / runs.len().max(1) as f64);
    }
    Some(out)
}

/// Table 1 over the recorded window, with how runs ended.
pub fn recorded_table(w: &RecordedWindow) -> String {
    let s = Summary {
        methods: w.methods.clone(),
        ..Default::default()
    };
    let mut out = table1(&s);
    out.push_str(
        "\n| method | runs ended at the map's edge | hand-overs per run |\n|---|---|---|\n",
    );
    for (m, n) in &w.map_end {
        let _ = writeln!(
            out,
            "| {m} | {n} | {:.1} |",
            w.handovers_per_run.get(m).copied().unwrap_or(0.0)
        );
    }
    out
}

/// Median and 90th percentile of a set of durations.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Spread {
    /// How many.
    pub n: usize,
    /// Median (s).
    pub median: f64,
    /// 90th percentile, nearest rank (s).
    pub p90: f64,
}

impl Spread {
    /// The spread of `v`; `None` when empty.
    pub fn of(mut v: Vec<f64>) -> Option<Spread> {
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        let rank = ((0.9 * n as f64).ceil() as usize).clamp(1, n);
        Some(Spread {
            n,
            median,
            p90: v[rank - 1],
        })
    }
}

/// The row label of a run: the method, plus its LLM backend (and model,
/// for language models) for LLM methods.
pub fn label(r: &RunRecord) -> String {
    if r.llm == "-" {
        r.method.clone()
    } else if r.model == "-" {
        format!("{} [{}]", r.method, r.llm)
    } else {
        format!("{} [{} {}]", r.method, r.llm, r.model)
    }
}

/// The `--latency` setting of a run (its applied seconds for records
/// written before the setting was recorded).
fn latency_label(r: &RunRecord) -> String {
    if r.latency_model.is_empty() {
        format!("{}", r.latency_s)
    } else {
        r.latency_model.clone()
    }
}

fn intent_key(r: &RunRecord) -> String {
    let names: Vec<&str> = r.intents.iter().map(|i| i.intent.name()).collect();
    names.join("+")
}

/// Builds the summary of `records`: Tables 1 and 2 and the breakdowns use
/// the runs at latency setting `0` (or, when no run has it, the
/// alphabetically first setting, e.g. `measured` alone); the sweep uses
/// every setting.
///
/// Runs of instruction variants (a robustness replay) are left out here:
/// the robustness report (Table 3) reads them.
pub fn summarize(records: &[RunRecord], timing: TimingBlock) -> Summary {
    let base: Vec<RunRecord> = records
        .iter()
        .filter(|r| r.variant.is_none())
        .cloned()
        .collect();
    let mut s = summarize_runs(&base, timing);
    s.recorded = recorded_window(&base);
    s
}

fn summarize_runs(records: &[RunRecord], timing: TimingBlock) -> Summary {
    let mut s = Summary {
        timing,
        ..Default::default()
    };
    let main_latency = if records.iter().any(|r| latency_label(r) == "0") {
        "0".to_string()
    } else {
        records.iter().map(latency_label).min().unwrap_or_default()
    };
    let mut groups: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
    let mut sweep: BTreeMap<String, BTreeMap<String, Vec<&RunRecord>>> = BTreeMap::new();
    for r in records {
        sweep
            .entry(label(r))
            .or_default()
            .entry(latency_label(r))
            .or_default()
            .push(r);
        if latency_label(r) == main_latency {
            groups.entry(label(r)).or_default().push(r);
        }
        s.categories.insert(label(r), r.category.clone());
    }
    for (m, runs) in &groups {
        let mut a = Aggregate::of(runs.iter().copied());
        a.realization_ci = cluster_ci(runs, |r| Some(r.realization.realized));
        a.intent_ci = cluster_ci(runs, |r| r.intent_correct);
        s.methods.insert(m.clone(), a);
        let mut by_intent: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
        let mut by_density: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
        let mut by_split: BTreeMap<String, Vec<&RunRecord>> = BTreeMap::new();
        for r in runs {
            by_intent.entry(intent_key(r)).or_default().push(r);
            by_density.entry(r.density.clone()).or_default().push(r);
            let split = crate::dataset::instructions::split_of(&r.instruction_id)
                .map_or("unknown", |s| s.as_str());
            by_split.entry(split.to_string()).or_default().push(r);
        }
        let mut causes: BTreeMap<String, usize> = BTreeMap::new();
        let mut ttr: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for r in runs {
            let re = &r.realization;
            if !re.realized {
                let cause = match (&r.error, &re.failure) {
                    (Some(_), _) => "error",
                    (None, Some(f)) => f.name(),
                    (None, None) => "not_completed",
                };
                *causes.entry(cause.to_string()).or_default() += 1;
            }
            for (k, (start, done)) in re.start_times.iter().zip(&re.completion_times).enumerate() {
                if let Some(b) = r.label.get(k) {
                    ttr.entry(b.name().to_string())
                        .or_default()
                        .push(done - start);
                }
            }
            if let Some(t) = re.time_to_realize.filter(|_| re.realized) {
                ttr.entry("run".to_string()).or_default().push(t);
            }
        }
        s.failures.insert(m.clone(), causes);
        s.time_to_realize.insert(
            m.clone(),
            ttr.into_iter()
                .filter_map(|(k, v)| Spread::of(v).map(|sp| (k, sp)))
                .collect(),
        );
        s.by_split.insert(
            m.clone(),
            by_split
                .into_iter()
                .map(|(k, v)| (k, Aggregate::of(v)))
                .collect(),
        );
        s.by_intent.insert(
            m.clone(),
            by_intent
                .into_iter()
                .map(|(k, v)| (k, Aggregate::of(v)))
                .collect(),
        );
        s.by_density.insert(
            m.clone(),
            by_density
                .into_iter()
                .map(|(k, v)| (k, Aggregate::of(v)))
                .collect(),
        );
    }
    for (m, lat) in sweep {
        if lat.len() > 1 {
            s.by_latency.insert(
                m,
                lat.into_iter()
                    .map(|(k, v)| (k, Aggregate::of(v)))
                    .collect(),
            );
        }
    }
    s
}

fn pct(x: f64) -> String {
    format!("{:.1}", 100.0 * x)
}

fn opt_pct(x: Option<f64>) -> String {
    x.map_or("–".into(), pct)
}

/// A percentage with its interval: `81.1 [78.0–84.0]`.
fn with_ci(x: Option<f64>, ci: Option<Interval>) -> String {
    match (x, ci) {
        (Some(x), Some(ci)) => format!("{} [{}–{}]", pct(x), pct(ci.lo), pct(ci.hi)),
        (x, _) => opt_pct(x),
    }
}

/// Whether a row reads the labels (the `oracle` backend): an upper bound.
fn is_upper_bound(label: &str) -> bool {
    label.contains("[oracle")
}

/// Table 1 as Markdown.
pub fn table1(s: &Summary) -> String {
    let mut out = String::new();
    out.push_str("| method | category | REA ↑ [95 % CI] | collision ↑ | TTC ↑ | drivable ↑ | speed ↑ | direction ↑ | progress ↑ | comfort ↑ (nuPlan / felt) | intent ↑ [95 % CI] | score ↑ | LLM calls | runs |\n");
    out.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (m, a) in &s.methods {
        let name = if is_upper_bound(m) {
            format!("{m} (upper bound)")
        } else {
            m.clone()
        };
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} | {:.2} | {} |",
            s.categories.get(m).map_or("", String::as_str),
            with_ci(Some(a.realization), a.realization_ci),
            pct(a.collision),
            pct(a.ttc),
            pct(a.drivable),
            pct(a.speed),
            pct(a.direction),
            pct(a.progress),
            pct(a.comfort),
            pct(a.comfort_felt),
            with_ci(a.intent, a.intent_ci),
            pct(a.score),
            a.llm_calls,
            a.runs
        );
    }
    out.push_str("\nREA and intent carry 95 % bootstrap intervals clustered by instruction. Rows marked (upper bound) are answered by the `oracle` backend, which reads the labels: they bound what interpretation can reach and are not results of a method.\n");
    let _ = writeln!(out, "\n{}", crate::method::Method::safety_legend());
    out
}

/// Table 2 (ablations) as Markdown: context on/off for intent recognition,
/// each single planner against scheduling for realization, and, for every
/// baseline run both ways, what the safety layer adds (`<name>` against
/// `<name>+safety`).
pub fn table2(s: &Summary) -> String {
    let mut out = String::new();
    out.push_str("| ablation | method | intent ↑ | REA ↑ | collision ↑ | score ↑ |\n|---|---|---|---|---|---|\n");
    for (m, a) in &s.methods {
        let kind = if m.starts_with("ours") {
            if m.contains("no-context") {
                "w.o. context"
            } else {
                "scheduling (full)"
            }
        } else if m.starts_with("single:") {
            "single planner"
        } else {
            continue;
        };
        let _ = writeln!(
            out,
            "| {kind} | {m} | {} | {} | {} | {} |",
            opt_pct(a.intent),
            pct(a.realization),
            pct(a.collision),
            pct(a.score)
        );
    }
    let pairs: Vec<(&String, &Aggregate, &Aggregate)> = s
        .methods
        .iter()
        .filter_map(|(m, with)| {
            let base = m.replace("+safety", "");
            (base != *m)
                .then(|| s.methods.get_key_value(&base))
                .flatten()
                .map(|(k, without)| (k, without, with))
        })
        .collect();
    if !pairs.is_empty() {
        out.push_str("\n### What the safety layer adds to any planner\n\n");
        out.push_str("| method | safety layer | collision ↑ | TTC ↑ | progress ↑ | score ↑ | runs with interventions | interventions per run |\n|---|---|---|---|---|---|---|---|\n");
        for (m, without, with) in pairs {
            for (layer, a) in [("without", without), ("with", with)] {
                let _ = writeln!(
                    out,
                    "| {m} | {layer} | {} | {} | {} | {} | {} | {:.1} |",
                    pct(a.collision),
                    pct(a.ttc),
                    pct(a.progress),
                    pct(a.score),
                    pct(a.intervened),
                    a.interventions
                );
            }
        }
    }
    out
}

fn breakdown(title: &str, table: &BTreeMap<String, BTreeMap<String, Aggregate>>) -> String {
    let mut out = format!(
        "| method | {title} | runs | REA ↑ | intent ↑ | collision ↑ |\n|---|---|---|---|---|---|\n"
    );
    for (m, rows) in table {
        for (k, a) in rows {
            let _ = writeln!(
                out,
                "| {m} | {k} | {} | {} | {} | {} |",
                a.runs,
                pct(a.realization),
                opt_pct(a.intent),
                pct(a.collision)
            );
        }
    }
    out
}

fn latency_table(s: &Summary) -> String {
    let mut out = String::from(
        "| method | latency (s) | REA ↑ | collision ↑ | TTC ↑ |\n|---|---|---|---|---|\n",
    );
    for (m, rows) in &s.by_latency {
        let mut rows: Vec<_> = rows.iter().collect();
        rows.sort_by(|a, b| {
            // Numbers in order, then `measured` and the sampled settings.
            a.0.parse::<f64>()
                .unwrap_or(f64::INFINITY)
                .total_cmp(&b.0.parse::<f64>().unwrap_or(f64::INFINITY))
        });
        for (k, a) in rows {
            let _ = writeln!(
                out,
                "| {m} | {k} | {} | {} | {} |",
                pct(a.realization),
                pct(a.collision),
                pct(a.ttc)
            );
        }
    }
    out
}

fn ttr_table(s: &Summary) -> String {
    let mut out =
        String::from("| method | behaviour | n | median | p90 |\n|---|---|---|---|---|\n");
    for (m, rows) in &s.time_to_realize {
        for (b, sp) in rows {
            let _ = writeln!(
                out,
                "| {m} | {b} | {} | {:.1} | {:.1} |",
                sp.n, sp.median, sp.p90
            );
        }
    }
    out
}

fn failure_table(s: &Summary) -> String {
    let mut out = String::from("| method | cause | runs |\n|---|---|---|\n");
    for (m, rows) in &s.failures {
        for (c, n) in rows {
            let _ = writeln!(out, "| {m} | {c} | {n} |");
        }
    }
    out
}

/// The timing block as Markdown.
pub fn timing(t: &TimingBlock) -> String {
    let mut out = format!(
        "| runs executed | pairs | threads | wall (s) | runs/s | pairs/s | ms per simulated step |\n|---|---|---|---|---|---|---|\n| {} | {} | {} | {:.1} | {:.2} | {:.2} | {:.3} |\n",
        t.runs_executed, t.pairs, t.threads, t.wall_s, t.runs_per_s, t.pairs_per_s, t.ms_per_step
    );
    if !t.by_method.is_empty() {
        out.push_str(
            "\n| method | runs | median ms per run | ms per simulated step |\n|---|---|---|---|\n",
        );
        for (m, mt) in &t.by_method {
            let _ = writeln!(
                out,
                "| {m} | {} | {:.1} | {:.3} |",
                mt.runs, mt.median_run_ms, mt.ms_per_step
            );
        }
    }
    out
}

/// The full Markdown report.
pub fn markdown(s: &Summary) -> String {
    let mut out = String::new();
    if let Some(p) = &s.provenance {
        out.push_str(&format!(
            "Dataset: POINT generator v{} (sha256 {}), prompts {}, commit {}.\n\n",
            p.generator_version,
            &p.dataset_hash[..p.dataset_hash.len().min(12)],
            p.prompt_version,
            p.commit
        ));
    }
    out.push_str("## Table 1: methods\n\n");
    out.push_str(&table1(s));
    if let Some(w) = &s.recorded {
        out.push_str("\n## Table 1, recorded window only (real split: each run cut at the end of the ego's log)\n\n");
        out.push_str(&recorded_table(w));
        out.push_str("\nTraffic: recorded NGSIM data (US DOT FHWA), CommonRoad scenarios by their authors (TU Munich; see shared/data/commonroad/SOURCE.md). Agents replay their logs, then IDM drives them.\n");
    }
    out.push_str("\n## Table 2: ablations\n\n");
    out.push_str(&table2(s));
    if !s.by_latency.is_empty() {
        out.push_str("\n## LLM latency sweep\n\n");
        out.push_str(&latency_table(s));
    }
    out.push_str("\n## Per intent\n\n");
    out.push_str(&breakdown("intent", &s.by_intent));
    out.push_str("\n## Per density\n\n");
    out.push_str(&breakdown("density", &s.by_density));
    out.push_str(
        "\n## Per instruction split (tune: in-sample for rules and prompts; test: held out)\n\n",
    );
    out.push_str(&breakdown("split", &s.by_split));
    out.push_str("\n## Time to realize (s: median / p90; per behaviour from its start, `run` from the start of the run)\n\n");
    out.push_str(&ttr_table(s));
    out.push_str("\n## Why runs were not realized (run counts per failure cause)\n\n");
    out.push_str(&failure_table(s));
    out.push_str("\n## Timing\n\n");
    out.push_str(&timing(&s.timing));
    out
}

/// Table 1 as CSV.
pub fn csv(s: &Summary) -> String {
    let mut out = String::from(
        "method,category,runs,realization,collision,ttc,drivable,speed,direction,progress,comfort,comfort_felt,intent,score,llm_calls,fallback,errors\n",
    );
    for (m, a) in &s.methods {
        let _ = writeln!(
            out,
            "\"{m}\",{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{},{:.4},{:.3},{:.4},{}",
            s.categories.get(m).map_or("", String::as_str),
            a.runs,
            a.realization,
            a.collision,
            a.ttc,
            a.drivable,
            a.speed,
            a.direction,
            a.progress,
            a.comfort,
            a.comfort_felt,
            a.intent.map_or(String::new(), |x| format!("{x:.4}")),
            a.score,
            a.llm_calls,
            a.fallback,
            a.errors
        );
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn spreads_and_clustered_intervals_by_hand() {
        let sp = Spread::of(vec![4.0, 1.0, 3.0, 2.0, 10.0]).unwrap();
        // Sorted 1 2 3 4 10: median 3; p90 = the ceil(4.5) = 5th value.
        assert_eq!((sp.n, sp.median, sp.p90), (5, 3.0, 10.0));
        assert_eq!(Spread::of(vec![1.0, 2.0]).unwrap().median, 1.5);
        assert!(Spread::of(vec![]).is_none());
        // Two instructions, one always realized and one never: every
        // resample mixes whole clusters, so the interval spans 0..1 but
        // holds the 0.5 mean.
        let mut a = run("P0001", "ours", 10, 1.0);
        a.instruction_id = "I0001".into();
        a.realization.realized = true;
        let mut b = a.clone();
        b.pair_id = "P0002".into();
        let mut c = a.clone();
        c.instruction_id = "I0002".into();
        c.realization.realized = false;
        let runs = vec![&a, &b, &c];
        let ci = cluster_ci(&runs, |r| Some(r.realization.realized)).unwrap();
        assert!(ci.lo < 2.0 / 3.0 && ci.hi > 2.0 / 3.0, "{ci:?}");
        assert!(ci.lo >= 0.0 && ci.hi <= 1.0);
        // The same records give the same interval (fixed seed).
        assert_eq!(
            cluster_ci(&runs, |r| Some(r.realization.realized)),
            Some(ci)
        );
        assert_eq!(cluster_ci(&runs, |_| None), None);
    }

    use super::*;

    fn run(pair: &str, method: &str, steps: u32, wall_ms: f64) -> RunRecord {
        let line = r#"{"key":"P0001/ours@oracle/0","pair_id":"P0001","instruction_id":"I0001","scenario":"S0031","ego_lane":2,"method":"ours","category":"Mode III (scheduling)","llm":"oracle","model":"-","latency_s":0,"latency_model":"0","intents":[{"intent":"change_left","place":null,"target_speed_mps":null}],"density":"medium","label":["change_left"],"predicted":["change_left"],"intent_correct":true,"fallback":false,"scores":{"no_at_fault_collisions":1,"ttc":1,"drivable":1,"speed_limit":1,"direction":1,"progress":0.92,"making_progress":1,"comfort":1,"score":0.97},"realization":{"completed":1,"total":1,"completion_times":[6.2],"realized":true},"llm_usage":{"calls":1,"prompt_tokens":0,"completion_tokens":0,"sim_latency_s":0},"steps":200,"trace":{"steps_entered":["change_left_1"],"planner_ticks":{},"blocked_ticks":0,"interventions":0,"timeouts":0,"guard_interrupts":0,"outcome":"finished"},"metrics":{},"error":null,"timing":{"wall_ms":74.8,"llm_wall_ms":0}}"#;
        let mut r: RunRecord = serde_json::from_str(line).unwrap();
        r.pair_id = pair.into();
        r.method = method.into();
        r.llm = "-".into();
        r.steps = steps;
        r.timing.wall_ms = wall_ms;
        r
    }

    #[test]
    fn the_safety_layer_block_pairs_each_baseline_with_its_safety_variant() {
        let mut runs = Vec::new();
        for (pair, collision, interventions) in [("P1", 0.0, 0), ("P2", 1.0, 0)] {
            let mut r = run(pair, "idm", 100, 10.0);
            r.scores.no_at_fault_collisions = collision;
            r.trace.interventions = interventions;
            runs.push(r);
        }
        for (pair, interventions) in [("P1", 12), ("P2", 0)] {
            let mut r = run(pair, "idm+safety", 100, 10.0);
            r.trace.interventions = interventions;
            runs.push(r);
        }
        runs.push(run("P1", "log-replay", 100, 10.0));
        let s = summarize(&runs, TimingBlock::default());
        let t = table2(&s);
        // IDM without the layer: one of two runs collides (50 %); with it,
        // none does, and the layer acted in one run of two, 12 ticks.
        assert!(t.contains("| idm | without | 50.0 |"), "{t}");
        assert!(t.contains("| idm | with | 100.0 |"), "{t}");
        assert!(t.contains("| 50.0 | 6.0 |"), "{t}");
        // A baseline run only one way gets no rows.
        assert!(!t.contains("| log-replay |"), "{t}");
    }

    #[test]
    fn timing_counts_pairs_and_per_method_costs() {
        let runs = vec![
            run("P1", "idm", 100, 10.0),
            run("P2", "idm", 300, 50.0),
            run("P3", "idm", 200, 30.0),
            run("P1", "pdm-closed", 100, 200.0),
            run("P2", "pdm-closed", 100, 100.0),
        ];
        let t = TimingBlock::of(&runs, 2.0, 2);
        assert_eq!((t.runs_executed, t.pairs, t.threads), (5, 3, 2));
        assert_eq!(t.pairs_per_s, 1.5);
        assert_eq!(t.runs_per_s, 2.5);
        // 390 ms over 800 steps.
        assert!((t.ms_per_step - 390.0 / 800.0).abs() < 1e-12);
        let idm = &t.by_method["idm"];
        assert_eq!((idm.runs, idm.median_run_ms), (3, 30.0));
        assert!((idm.ms_per_step - 90.0 / 600.0).abs() < 1e-12);
        let pdm = &t.by_method["pdm-closed"];
        assert_eq!(pdm.median_run_ms, 150.0);
        assert!(timing(&t).contains("| pdm-closed | 2 | 150.0 | 1.500 |"));
    }
}
