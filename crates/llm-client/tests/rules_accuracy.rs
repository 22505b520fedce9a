//! Intent accuracy of the `rules` baseline on the POINT instructions, measured honestly.
//!
//! Both the labels and the predictions are expanded with the label rule of
//! `data/point/README.md` in a sample road context: 3 lanes with the ego in lane 1, or, for
//! the few labels not allowed there (two lefts, two rights), the first of lane 0 / lane 2 /
//! 4 lanes that allows them.

use std::collections::BTreeMap;

use point_llm_client::oracle::{Intent, RoadContext, expand_intents};
use point_llm_client::rules::{classify, interpret_in_context};
use serde::Deserialize;

#[derive(Deserialize)]
struct Line {
    id: String,
    text: String,
    intents: Vec<Intent>,
}

fn dataset() -> Vec<Line> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/point/instructions.jsonl"
    );
    let text = std::fs::read_to_string(path).expect("data/point/instructions.jsonl is committed");
    text.lines()
        .enumerate()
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

#[test]
fn rules_baseline_is_well_above_chance_on_point_instructions() {
    let lines = dataset();
    assert_eq!(lines.len(), 411, "README counts 411 instructions");
    let mut exact_intents = 0;
    let mut exact_behaviors = 0;
    let mut per_intent: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    let mut majority: BTreeMap<Vec<Intent>, usize> = BTreeMap::new();
    for line in &lines {
        let ctx = context_for(&line.intents);
        let label = expand_intents(&line.intents, ctx).unwrap();
        let predicted = interpret_in_context(&line.text, ctx, None);
        let intents_ok = classify(&line.text).intents == line.intents;
        exact_intents += usize::from(intents_ok);
        exact_behaviors += usize::from(predicted.behaviours == label);
        let first = per_intent.entry(line.intents[0].name()).or_default();
        first.0 += 1;
        first.1 += usize::from(intents_ok);
        *majority.entry(line.intents.clone()).or_default() += 1;
        if std::env::var_os("POINT_RULES_VERBOSE").is_some() && !intents_ok {
            eprintln!(
                "{} {:?} -> {:?}: {}",
                line.id,
                line.intents,
                classify(&line.text).intents,
                line.text
            );
        }
    }
    let n = lines.len() as f64;
    let intent_acc = exact_intents as f64 / n;
    let behavior_acc = exact_behaviors as f64 / n;
    // Chance = always answering the most frequent label.
    let chance = *majority.values().max().unwrap() as f64 / n;
    eprintln!(
        "rules baseline on {} POINT instructions: exact intents {exact_intents} ({:.1} %), \
         behaviour sequence in context {exact_behaviors} ({:.1} %), majority-label chance {:.1} %",
        lines.len(),
        100.0 * intent_acc,
        100.0 * behavior_acc,
        100.0 * chance
    );
    for (intent, (total, ok)) in &per_intent {
        eprintln!("  first intent {intent:>12}: {ok:>3} / {total:>3}");
    }
    assert!(
        (chance - 58.0 / 411.0).abs() < 1e-12,
        "overtake alone is the majority label"
    );
    assert!(
        intent_acc > 3.0 * chance,
        "exact-intent accuracy {intent_acc:.3} is not well above chance {chance:.3}"
    );
    assert!(behavior_acc >= intent_acc - 0.02);
}
