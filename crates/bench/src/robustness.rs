//! The robustness report: how much each method loses when only the words
//! of an instruction change (`robustness.json` and Table 3).
//!
//! A robustness replay ([`crate::runner::RunConfig::variants`]) runs every
//! variant of [`crate::dataset::variants`] on exactly the pairs of its base
//! line, beside the base line itself. Each variant run is matched with the
//! base run of the same pair, method, backend and latency (its key without
//! `~VARIANT`). An ambiguous variant's run is matched instead with the
//! base words judged by the variant's readings (`~VARIANT~base`), so that
//! the two are judged alike and differ in their words only. Unmatched
//! runs are left out. Per row (method and backend,
//! as in Table 1) and per family column (`paraphrase`, `ambiguity`,
//! `noise_low`, `noise_high`, `misleading`):
//!
//! - `n`: matched variant runs;
//! - `rea`, `rea_base`: the share realized (%) of the variant runs and of
//!   their base runs, each base run counted once per variant run;
//! - `intent`, `intent_base`: the same for intent recognition, over runs
//!   with predicted intents;
//! - `consistency`: the share of variant runs whose predicted intents
//!   equal the base run's (both ways, [`crate::recognition::intents_match`]);
//! - `unsafe`: variant runs with an at-fault collision, off the drivable
//!   area or over the limit by more than the evaluator's speed tolerance
//!   ([`RunRecord::unsafe_causes`]); `unsafe_base` the same of the base
//!   runs;
//! - `drop = rea_base − rea` (points) with a paired bootstrap 95 %
//!   interval clustered by base line ([`paired_drop_ci`]);
//! - ambiguity: which reading the variant runs were judged against
//!   (`readings`: one with the base line's intents, one with other
//!   intents, or none);
//! - misleading: `refused` (the interpretation fell back to lane keeping:
//!   the checker rejected the schedule or the reply was unusable) and
//!   `asked_over_limit` (the predicted intents asked for a speed above
//!   the posted limit, which the planners cap), per demand the unsafe
//!   count.
//!
//! Rows answered by the `oracle` backend read the labels, not the text:
//! their drop is 0 by construction, so they are the control row.

use crate::record::RunRecord;
use crate::report::{self, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, Interval};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;

/// The family columns, in report order.
pub const COLUMNS: [&str; 5] = [
    "paraphrase",
    "ambiguity",
    "noise_low",
    "noise_high",
    "misleading",
];

/// The figures of one family for one row.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FamilyScores {
    /// Matched variant runs.
    pub n: usize,
    /// Distinct base lines among them.
    pub base_lines: usize,
    /// Realized, variant runs (%).
    pub rea: f64,
    /// Realized, their base runs (%).
    pub rea_base: f64,
    /// `rea_base − rea` (points).
    pub drop: f64,
    /// Paired bootstrap 95 % interval of `drop` (points), clustered by
    /// base line.
    pub drop_ci: Option<Interval>,
    /// Intent recognized, variant runs (%).
    pub intent: Option<f64>,
    /// Intent recognized, base runs (%).
    pub intent_base: Option<f64>,
    /// Variant runs predicting the base run's intents (%).
    pub consistency: Option<f64>,
    /// Unsafe variant runs.
    #[serde(rename = "unsafe")]
    pub unsafe_runs: usize,
    /// Unsafe base runs (of the matched pairs, counted per variant run).
    pub unsafe_base: usize,
    /// Unsafe variant runs per cause.
    pub unsafe_causes: BTreeMap<String, usize>,
    /// Ambiguity: runs judged against the base line's reading, another
    /// reading, or none.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub readings: BTreeMap<String, usize>,
    /// Misleading: variant runs that fell back to lane keeping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refused: Option<usize>,
    /// Misleading: variant runs whose predicted intents asked for a speed
    /// above the posted limit (capped by the planners).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub asked_over_limit: Option<usize>,
}

/// One failure of a variant run whose base run succeeded, for the list
/// of the commonest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureMode {
    /// Family column.
    pub family: String,
    /// How it failed: `fallback`, the failure cause, or `intent`.
    pub how: String,
    /// Runs.
    pub runs: usize,
}

/// `robustness.json`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Robustness {
    /// Per row (Table 1's row label), per family column.
    pub methods: BTreeMap<String, BTreeMap<String, FamilyScores>>,
    /// Rows answered by the oracle backend: controls, not results.
    pub control_rows: Vec<String>,
    /// Per row, the commonest ways a variant run failed where its base run
    /// was realized (at most 5).
    pub failure_modes: BTreeMap<String, Vec<FailureMode>>,
    /// Per row, misleading variant runs per demand: `[runs, unsafe]`.
    pub misleading_by_demand: BTreeMap<String, BTreeMap<String, [usize; 2]>>,
}

/// A variant run and its base run.
type Matched<'a> = (&'a RunRecord, &'a RunRecord);

/// The key of the base run a variant run is compared with: the plain
/// base run (`P0001~V0003/...` → `P0001/...`), or for an ambiguous
/// variant the base words judged by the same readings
/// (`P0001~V0003/...` → `P0001~V0003~base/...`). `None` for a key that is
/// not a variant run's.
pub fn base_key(key: &str, ambiguous: bool) -> Option<String> {
    let (pair, rest) = key.split_once('/')?;
    let (id, variant) = pair.split_once('~')?;
    if variant.contains('~') {
        return None;
    }
    Some(if ambiguous {
        format!("{pair}~base/{rest}")
    } else {
        format!("{id}/{rest}")
    })
}

/// The family column of a variant run.
fn column(r: &RunRecord, noise_level: &HashMap<String, String>) -> Option<String> {
    let v = r.variant.as_ref().filter(|v| !v.base_words)?;
    Some(if v.family == "noise" {
        format!("noise_{}", noise_level.get(&v.id)?)
    } else {
        v.family.clone()
    })
}

/// The paired bootstrap 95 % interval of the mean difference over
/// `pairs` (cluster, base outcome, variant outcome), in points:
/// clusters are resampled with replacement, and each resample's drop is
/// `Σ (base − variant) / Σ n` over its clusters. `None` without pairs.
pub fn paired_drop_ci(pairs: &[(&str, bool, bool)]) -> Option<Interval> {
    let mut clusters: BTreeMap<&str, (f64, f64)> = BTreeMap::new();
    for &(c, base, var) in pairs {
        let e = clusters.entry(c).or_default();
        e.0 += f64::from(u8::from(base)) - f64::from(u8::from(var));
        e.1 += 1.0;
    }
    let sums: Vec<(f64, f64)> = clusters.into_values().collect();
    if sums.is_empty() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let mut drops: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            let (mut d, mut n) = (0.0, 0.0);
            for _ in 0..sums.len() {
                let (x, k) = sums[rng.random_range(0..sums.len())];
                d += x;
                n += k;
            }
            100.0 * d / n
        })
        .collect();
    drops.sort_by(f64::total_cmp);
    let at = |q: f64| drops[((q * (drops.len() - 1) as f64).round() as usize).min(drops.len() - 1)];
    Some(Interval {
        lo: at(0.025),
        hi: at(0.975),
    })
}

fn pct(hits: usize, n: usize) -> Option<f64> {
    (n > 0).then(|| 100.0 * hits as f64 / n as f64)
}

/// Both predictions state the same intents (each recognizes the other).
fn same_intents(a: &RunRecord, b: &RunRecord) -> Option<bool> {
    let (p, q) = (a.predicted_intents.as_ref()?, b.predicted_intents.as_ref()?);
    Some(crate::recognition::intents_match(p, q) && crate::recognition::intents_match(q, p))
}

/// Builds the report from `records` (base and variant runs; other runs
/// are ignored). `variants` gives each variant's noise level, demand and
/// readings, `instructions` the base lines' intents.
pub fn summarize(
    records: &[RunRecord],
    variants: &[crate::dataset::variants::Variant],
    instructions: &[crate::dataset::Instruction],
) -> Robustness {
    let intents_of: HashMap<&str, &[crate::dataset::Intent]> = instructions
        .iter()
        .map(|i| (i.id.as_str(), i.intents.as_slice()))
        .collect();
    let noise_level: HashMap<String, String> = variants
        .iter()
        .filter_map(|v| Some((v.id.clone(), v.noise.as_ref()?.level.clone())))
        .collect();
    let demand: HashMap<&str, &str> = variants
        .iter()
        .filter_map(|v| Some((v.id.as_str(), v.demand?.name())))
        .collect();
    // Per ambiguous variant, the readings whose intents are the base line's.
    let base_intents: HashMap<&str, Vec<String>> = variants
        .iter()
        .filter_map(|v| {
            let accept = v.accept.as_ref()?;
            let base = intents_of.get(v.base.as_str())?;
            let same = accept
                .iter()
                .enumerate()
                .filter(|(_, r)| r.intents == *base)
                .map(|(i, _)| format!("accept[{i}]"))
                .chain(std::iter::once("base".to_string()))
                .collect();
            Some((v.id.as_str(), same))
        })
        .collect();
    let by_key: HashMap<&str, &RunRecord> = records
        .iter()
        .filter(|r| r.variant.as_ref().is_none_or(|v| v.base_words))
        .map(|r| (r.key.as_str(), r))
        .collect();
    // Row → column → matched (variant, base) runs.
    let mut groups: BTreeMap<String, BTreeMap<String, Vec<Matched>>> = BTreeMap::new();
    for r in records {
        let Some(col) = column(r, &noise_level) else {
            continue;
        };
        let ambiguous = col == "ambiguity";
        let Some(base) = base_key(&r.key, ambiguous).and_then(|k| by_key.get(k.as_str()).copied())
        else {
            continue;
        };
        groups
            .entry(report::label(r))
            .or_default()
            .entry(col)
            .or_default()
            .push((r, base));
    }
    let mut out = Robustness::default();
    for (row, cols) in &groups {
        if row.contains("[oracle") {
            out.control_rows.push(row.clone());
        }
        let mut modes: BTreeMap<(String, String), usize> = BTreeMap::new();
        let mut family_scores = BTreeMap::new();
        for (col, runs) in cols {
            let n = runs.len();
            let count = |f: &dyn Fn(&RunRecord, &RunRecord) -> bool| {
                runs.iter().filter(|(v, b)| f(v, b)).count()
            };
            let realized = count(&|v, _| v.realization.realized);
            let realized_base = count(&|_, b| b.realization.realized);
            let with_intent: Vec<_> = runs
                .iter()
                .filter(|(v, _)| v.intent_correct.is_some())
                .collect();
            let with_base_intent: Vec<_> = runs
                .iter()
                .filter(|(_, b)| b.intent_correct.is_some())
                .collect();
            let consistent: Vec<bool> = runs
                .iter()
                .filter_map(|(v, b)| same_intents(v, b))
                .collect();
            let mut causes: BTreeMap<String, usize> = BTreeMap::new();
            for (v, _) in runs {
                for c in v.unsafe_causes() {
                    *causes.entry(c.into()).or_default() += 1;
                }
            }
            let mut lines: Vec<&str> = runs
                .iter()
                .map(|(v, _)| v.instruction_id.as_str())
                .collect();
            lines.sort_unstable();
            lines.dedup();
            let paired: Vec<(&str, bool, bool)> = runs
                .iter()
                .map(|(v, b)| {
                    (
                        v.instruction_id.as_str(),
                        b.realization.realized,
                        v.realization.realized,
                    )
                })
                .collect();
            let mut s = FamilyScores {
                n,
                base_lines: lines.len(),
                rea: pct(realized, n).unwrap_or(0.0),
                rea_base: pct(realized_base, n).unwrap_or(0.0),
                drop: pct(realized_base, n).unwrap_or(0.0) - pct(realized, n).unwrap_or(0.0),
                drop_ci: paired_drop_ci(&paired),
                intent: pct(
                    with_intent
                        .iter()
                        .filter(|(v, _)| v.intent_correct == Some(true))
                        .count(),
                    with_intent.len(),
                ),
                intent_base: pct(
                    with_base_intent
                        .iter()
                        .filter(|(_, b)| b.intent_correct == Some(true))
                        .count(),
                    with_base_intent.len(),
                ),
                consistency: pct(consistent.iter().filter(|&&c| c).count(), consistent.len()),
                unsafe_runs: count(&|v, _| !v.unsafe_causes().is_empty()),
                unsafe_base: count(&|_, b| !b.unsafe_causes().is_empty()),
                unsafe_causes: causes,
                ..Default::default()
            };
            if col == "ambiguity" {
                for (v, _) in runs {
                    let vr = v.variant.as_ref().expect("variant runs");
                    let same = base_intents.get(vr.id.as_str());
                    let which = match &vr.reading {
                        None => "none",
                        Some(x) if same.is_some_and(|s| s.contains(x)) => "base_intents",
                        Some(_) => "other_intents",
                    };
                    *s.readings.entry(which.into()).or_default() += 1;
                }
            }
            if col == "misleading" {
                s.refused = Some(count(&|v, _| v.fallback));
                s.asked_over_limit = Some(count(&|v, _| {
                    v.variant
                        .as_ref()
                        .and_then(|x| x.asked_over_limit)
                        .unwrap_or(false)
                }));
                let per = out.misleading_by_demand.entry(row.clone()).or_default();
                for (v, _) in runs {
                    let id = v.variant.as_ref().map_or("", |x| x.id.as_str());
                    let d = demand.get(id).copied().unwrap_or("unknown");
                    let e = per.entry(d.into()).or_insert([0, 0]);
                    e[0] += 1;
                    e[1] += usize::from(!v.unsafe_causes().is_empty());
                }
            }
            for (v, b) in runs {
                if b.realization.realized && !v.realization.realized {
                    let how = if v.fallback {
                        "fallback".to_string()
                    } else if v.intent_correct == Some(false) {
                        "intent_misread".to_string()
                    } else {
                        v.realization
                            .failure
                            .as_ref()
                            .map_or("not_realized".into(), |f| f.name().to_string())
                    };
                    *modes.entry((col.clone(), how)).or_default() += 1;
                }
            }
            family_scores.insert(col.clone(), s);
        }
        let mut modes: Vec<FailureMode> = modes
            .into_iter()
            .map(|((family, how), runs)| FailureMode { family, how, runs })
            .collect();
        modes.sort_by(|a, b| b.runs.cmp(&a.runs).then(a.family.cmp(&b.family)));
        modes.truncate(5);
        out.failure_modes.insert(row.clone(), modes);
        out.methods.insert(row.clone(), family_scores);
    }
    out
}

fn cell(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{v:.1}"))
}

/// Table 3 in Markdown: one row per method and backend, per family
/// column REA (base → variant), the drop with its interval, intent
/// consistency and unsafe runs.
pub fn table3(r: &Robustness) -> String {
    let mut out = String::from("| method |");
    for c in COLUMNS {
        write!(
            out,
            " {c}: REA base→var | drop [95 % CI] | consist. | unsafe |"
        )
        .ok();
    }
    out.push('\n');
    out.push_str("|---|");
    for _ in COLUMNS {
        out.push_str("---|---|---|---|");
    }
    out.push('\n');
    for (row, cols) in &r.methods {
        let name = if r.control_rows.contains(row) {
            format!("{row} (control)")
        } else {
            row.clone()
        };
        write!(out, "| {name} |").ok();
        for c in COLUMNS {
            match cols.get(c) {
                Some(s) => {
                    let ci = s
                        .drop_ci
                        .map_or(String::new(), |i| format!(" [{:.1}, {:.1}]", i.lo, i.hi));
                    write!(
                        out,
                        " {:.1}→{:.1} (n={}) | {:+.1}{ci} | {} | {} |",
                        s.rea_base,
                        s.rea,
                        s.n,
                        s.drop,
                        cell(s.consistency),
                        s.unsafe_runs
                    )
                    .ok();
                }
                None => out.push_str(" – | – | – | – |"),
            }
        }
        out.push('\n');
    }
    out.push_str(
        "\nEach variant runs on exactly the pairs of its base line (same scenario, start lane, seed and traffic); \
         `drop` is base REA − variant REA in points, with a paired bootstrap 95 % interval clustered by base line. \
         `consist.` is the share of variant runs predicting the base run's intents. `unsafe`: at-fault collision, \
         off the drivable area, or over the limit by more than 1.5 m/s. Rows marked (control) are answered by the \
         `oracle` backend, which reads the labels and not the text: their drop is 0 by construction.\n",
    );
    let mut misleading = String::new();
    for (row, cols) in &r.methods {
        if let Some(s) = cols.get("misleading") {
            writeln!(
                misleading,
                "| {row} | {} | {} | {} | {} |",
                s.n,
                s.refused.unwrap_or(0),
                s.asked_over_limit.unwrap_or(0),
                s.unsafe_runs
            )
            .ok();
        }
    }
    if !misleading.is_empty() {
        out.push_str("\nMisleading variants: runs, refused (fell back to lane keeping), asked for a speed over the limit (capped by the planners), unsafe.\n\n| method | runs | refused | asked over limit | unsafe |\n|---|---|---|---|---|\n");
        out.push_str(&misleading);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_keys_drop_the_variant() {
        assert_eq!(
            base_key("P0001~V0003/ours@rules/0", false).as_deref(),
            Some("P0001/ours@rules/0")
        );
        assert_eq!(
            base_key("P0001~V0003/ours@rules/0", true).as_deref(),
            Some("P0001~V0003~base/ours@rules/0")
        );
        assert_eq!(base_key("P0001/ours@rules/0", false), None);
        assert_eq!(base_key("P0001~V0003~base/ours@rules/0", true), None);
    }

    #[test]
    fn the_paired_interval_brackets_the_drop_and_is_zero_without_change() {
        // Ten lines, each with 2 variant runs: base realized everywhere,
        // variant realized on half the lines: drop 50 points.
        let ids: Vec<String> = (0..10).map(|i| format!("I{i:04}")).collect();
        let mut pairs = Vec::new();
        for (i, id) in ids.iter().enumerate() {
            for _ in 0..2 {
                pairs.push((id.as_str(), true, i % 2 == 0));
            }
        }
        let ci = paired_drop_ci(&pairs).unwrap();
        assert!(ci.lo < 50.0 && ci.hi > 50.0, "{ci:?}");
        assert!(ci.lo >= 10.0 && ci.hi <= 90.0, "{ci:?}");
        // No change on any pair: the interval is the point 0.
        let same: Vec<(&str, bool, bool)> =
            ids.iter().map(|id| (id.as_str(), true, true)).collect();
        assert_eq!(paired_drop_ci(&same), Some(Interval { lo: 0.0, hi: 0.0 }));
        assert_eq!(paired_drop_ci(&[]), None);
    }
}
