//! Intent accuracy of the `rules` baseline on the POINT instructions, on `tune` (in-sample:
//! the only lines its vocabulary may draw on) and `test` (held out) side by side.
//!
//! The split is the benchmark's: the line's `split` field when the file has one, else
//! `point_bench::dataset::instructions::split_of(id)`. Only the `tune` figures are asserted,
//! with thresholds set from `tune`; the `test` figures are printed (run with `--nocapture`)
//! and never used to change a rule.
//!
//! "Exact intents" compares the classifier's intent list with the label's. "Exact with
//! parameters" also requires the stated target speed (within 0.5 m/s) and the named place
//! to match. Both behaviour sequences are expanded with the label rule in a sample road
//! context: 3 lanes with the ego in lane 1, or, for the few labels not allowed there, the
//! first of lane 0 / lane 2 / 4 lanes that allows them.

use std::collections::BTreeMap;

use point_bench::dataset::instructions::{InstructionSplit, split_of};
use point_bench::dataset::seed::splitmix64;
use point_bench::perturb::{SEVERITY_HIGH, SEVERITY_LOW, perturb};
use point_llm_client::oracle::{Intent, RoadContext, expand_intents};
use point_llm_client::rules::{
    classify, classify_without_repair, interpret_in_context, normalized,
};
use serde::Deserialize;

#[derive(Deserialize)]
struct Params {
    target_speed_mps: Option<f64>,
    poi: Option<String>,
}

#[derive(Deserialize)]
struct Line {
    id: String,
    #[serde(default)]
    split: Option<InstructionSplit>,
    text: String,
    intents: Vec<Intent>,
    params: Params,
}

fn dataset() -> Vec<Line> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/point/instructions.jsonl"
    );
    let text = std::fs::read_to_string(path).expect("data/point/instructions.jsonl is committed");
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).unwrap_or_else(|e| panic!("{path}:{}: {e}", i + 1)))
        .collect()
}

/// The sample context for a label: 3 lanes / lane 1 where allowed.
fn context_for(intents: &[Intent]) -> RoadContext {
    let candidates = [(3, 1), (3, 0), (3, 2), (4, 1), (4, 0), (4, 2), (4, 3)];
    candidates
        .into_iter()
        .map(|(lane_count, ego_lane)| RoadContext {
            lane_count,
            ego_lane,
        })
        .find(|ctx| expand_intents(intents, *ctx).is_ok())
        .expect("every POINT label is allowed in some 3- or 4-lane context")
}

/// The accuracy figures of one split.
#[derive(Default)]
struct Score {
    lines: usize,
    exact_intents: usize,
    exact_with_params: usize,
    exact_behaviours: usize,
    /// Per first label intent: (lines, exact intents).
    per_intent: BTreeMap<&'static str, (usize, usize)>,
    /// Label frequencies, for the majority-label chance.
    labels: BTreeMap<Vec<Intent>, usize>,
}

impl Score {
    fn add(&mut self, line: &Line) {
        let ctx = context_for(&line.intents);
        let label = expand_intents(&line.intents, ctx).expect("context_for allows the label");
        let c = classify(&line.text);
        let intents_ok = c.intents == line.intents;
        let speed_ok = |got: Option<f64>| match (got, line.params.target_speed_mps) {
            (None, None) => true,
            (Some(a), Some(b)) => (a - b).abs() <= 0.5,
            _ => false,
        };
        let params_ok = intents_ok
            && c.specs.iter().all(|s| {
                (!s.intent.takes_speed() || speed_ok(s.target_speed_mps))
                    && (!s.intent.takes_place() || s.place == line.params.poi)
            });
        let predicted = interpret_in_context(&line.text, ctx, None);
        self.lines += 1;
        self.exact_intents += usize::from(intents_ok);
        self.exact_with_params += usize::from(params_ok);
        self.exact_behaviours += usize::from(predicted.behaviours == label);
        let first = self.per_intent.entry(line.intents[0].name()).or_default();
        first.0 += 1;
        first.1 += usize::from(intents_ok);
        *self.labels.entry(line.intents.clone()).or_default() += 1;
    }

    fn rate(&self, n: usize) -> f64 {
        n as f64 / self.lines.max(1) as f64
    }

    fn chance(&self) -> f64 {
        self.rate(self.labels.values().copied().max().unwrap_or(0))
    }
}

#[test]
fn rules_baseline_accuracy_on_tune_and_test() {
    let lines = dataset();
    let mut tune = Score::default();
    let mut test = Score::default();
    for line in &lines {
        let by_id = split_of(&line.id).unwrap_or_else(|| panic!("bad id {}", line.id));
        if let Some(field) = line.split {
            assert_eq!(
                field, by_id,
                "{}: split field disagrees with split_of",
                line.id
            );
        }
        match by_id {
            InstructionSplit::Tune => tune.add(line),
            InstructionSplit::Test => test.add(line),
        }
        if by_id == InstructionSplit::Tune
            && std::env::var_os("POINT_RULES_VERBOSE").is_some()
            && classify(&line.text).intents != line.intents
        {
            // Misses are listed for tune lines only: test lines must not inform the rules.
            eprintln!(
                "{} {:?} -> {:?}: {}",
                line.id,
                line.intents,
                classify(&line.text).intents,
                line.text
            );
        }
    }
    eprintln!("rules baseline, exact-intent accuracy (tune = in-sample, test = held out):");
    eprintln!(
        "  {:<22} {:>16} {:>16}",
        "",
        format!("tune (n={})", tune.lines),
        format!("test (n={})", test.lines)
    );
    let row = |name: &str, a: usize, b: usize| {
        eprintln!(
            "  {name:<22} {:>9} {:>5.1} % {:>9} {:>5.1} %",
            a,
            100.0 * tune.rate(a),
            b,
            100.0 * test.rate(b)
        );
    };
    row("exact intents", tune.exact_intents, test.exact_intents);
    row(
        "exact with parameters",
        tune.exact_with_params,
        test.exact_with_params,
    );
    row(
        "behaviours in context",
        tune.exact_behaviours,
        test.exact_behaviours,
    );
    eprintln!(
        "  majority-label chance  {:>15.1} % {:>15.1} %",
        100.0 * tune.chance(),
        100.0 * test.chance()
    );
    for (intent, (total, ok)) in &tune.per_intent {
        let (t_total, t_ok) = test.per_intent.get(intent).copied().unwrap_or_default();
        eprintln!(
            "  first intent {intent:>12}: tune {ok:>3} / {total:>3}   test {t_ok:>3} / {t_total:>3}"
        );
    }

    // Thresholds from tune only: 122 of the 130 v2 tune lines (93.8 %) were exact when the
    // rules were written; the v3 file rewords some of them and adds 46 new tune lines, on
    // which the rules reach 134 / 176 (76.1 %). The floor sits below that, so a rewording
    // does not fail it, but a broken vocabulary does.
    assert!(tune.lines >= 100, "the tune split has {} lines", tune.lines);
    let intent_acc = tune.rate(tune.exact_intents);
    assert!(
        intent_acc >= 0.70,
        "tune exact-intent accuracy {intent_acc:.3} is below 0.70"
    );
    assert!(
        intent_acc > 3.0 * tune.chance(),
        "tune exact-intent accuracy {intent_acc:.3} is not well above chance {:.3}",
        tune.chance()
    );
    assert!(tune.rate(tune.exact_with_params) >= intent_acc - 0.10);
    assert!(tune.rate(tune.exact_behaviours) >= intent_acc - 0.02);
}

/// The seed of the noisy tune lines, "tune": copy `d` of tune line `k` (the k-th tune line
/// of the file) at severity level `level` (0 low, 1 high) is perturbed with seed
/// `splitmix64(TUNE_NOISE_SEED ^ k << 8 ^ level << 4 ^ d)`. It has nothing to do with the
/// seeds of `data/point/noise.jsonl`, the held-out noisy copies of test lines.
const TUNE_NOISE_SEED: u64 = 0x7475_6e65;
/// Perturbed copies of every tune line per severity.
const NOISE_DRAWS: u64 = 8;

fn tune_noise_seed(k: usize, level: u64, draw: u64) -> u64 {
    splitmix64(TUNE_NOISE_SEED ^ ((k as u64) << 8) ^ (level << 4) ^ draw)
}

/// Exact-intent accuracy of the rules baseline on noisy copies of the tune lines
/// (`point_bench::perturb` at both severities), with and without the noise repair of
/// `rules::normalized`. Tune lines only: the floors below were measured on them.
#[test]
fn rules_accuracy_on_noisy_tune_lines() {
    let tune: Vec<Line> = dataset()
        .into_iter()
        .filter(|l| split_of(&l.id) == Some(InstructionSplit::Tune))
        .collect();
    let verbose = std::env::var_os("POINT_RULES_VERBOSE").is_some();
    let before = |t: &str| classify_without_repair(t).intents;
    let after = |t: &str| classify(t).intents;
    let n = tune.len();
    let rate = |ok: usize, total: usize| ok as f64 / total.max(1) as f64;
    let clean_before = tune.iter().filter(|l| before(&l.text) == l.intents).count();
    let clean_after = tune.iter().filter(|l| after(&l.text) == l.intents).count();
    if verbose {
        for line in &tune {
            let plain = classify_without_repair(&line.text).votes;
            let fixed = normalized(&line.text);
            if classify(&line.text).votes != plain {
                eprintln!("  repair changed the reading of clean {}: {fixed}", line.id);
            }
        }
    }
    eprintln!("rules baseline on tune lines, exact intents, without / with the noise repair:");
    eprintln!(
        "  clean        n={n:>5}  {:>5.1} %  {:>5.1} %",
        100.0 * rate(clean_before, n),
        100.0 * rate(clean_after, n)
    );
    let mut noisy = Vec::new();
    for (level, name, severity) in [(0, "low", SEVERITY_LOW), (1, "high", SEVERITY_HIGH)] {
        let (mut total, mut ok_before, mut ok_after) = (0usize, 0usize, 0usize);
        for (k, line) in tune.iter().enumerate() {
            for draw in 0..NOISE_DRAWS {
                let text = perturb(&line.text, tune_noise_seed(k, level, draw), severity);
                let got = after(&text);
                total += 1;
                ok_before += usize::from(before(&text) == line.intents);
                ok_after += usize::from(got == line.intents);
                if verbose && got != line.intents && after(&line.text) == line.intents {
                    eprintln!(
                        "  noisy miss {} {name} {:?} -> {got:?}: {text}",
                        line.id, line.intents
                    );
                }
            }
        }
        let (b, a) = (rate(ok_before, total), rate(ok_after, total));
        eprintln!(
            "  noisy {name:<5}  n={total:>5}  {:>5.1} %  {:>5.1} %",
            100.0 * b,
            100.0 * a
        );
        noisy.push((name, b, a));
    }

    // The repair must not cost a clean tune line.
    assert!(
        clean_after >= clean_before,
        "the repair lowers clean tune accuracy: {clean_after} < {clean_before} of {n}"
    );
    // Floors measured on these noisy tune lines when the repair was written (8 copies per
    // line and severity): without it 60.1 % (low) and 46.5 % (high), with it 72.7 % and
    // 67.0 %; each floor sits about 4 points below, so a rewording passes and a broken
    // repair does not.
    for ((name, b, a), floor) in noisy.into_iter().zip([0.69, 0.63]) {
        assert!(
            a >= floor,
            "noisy {name} tune accuracy {a:.3} is below {floor}"
        );
        assert!(
            a >= b + 0.08,
            "the repair gains too little on noisy {name} tune lines: {b:.3} -> {a:.3}"
        );
    }
}
