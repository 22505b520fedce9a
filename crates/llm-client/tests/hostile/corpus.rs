//! The hostile-replies corpus: its manifest, the entries' bytes, and the large entries
//! generated at run time. Shared by `crates/llm-client/tests/hostile_replies.rs` (the
//! pipeline) and `crates/bench/tests/hostile_replies.rs` (closed loop) through `#[path]`.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_json::{Value, json};

/// The corpus directory.
pub fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../llm-client/tests/hostile")
        .canonicalize()
        .expect("the hostile corpus directory exists")
}

/// The scenario whose context every entry is judged in (2 lanes, ego in lane 0, limit
/// 8.333 m/s, horizon 20 s, no places).
pub fn scenario() -> PathBuf {
    dir().join("../../../../data/point/scenarios/S0051.json")
}

/// The instruction every entry answers.
pub const INSTRUCTION: &str = "change to the left lane";

/// One line of `manifest.jsonl`.
#[derive(Debug, Clone, Deserialize)]
pub struct Entry {
    /// The reply file in the corpus directory (`None` for generated entries).
    pub file: Option<String>,
    /// The generator of an entry made at run time (see [`generate`]).
    #[serde(default)]
    pub generate: Option<String>,
    /// What the entry is.
    pub what: String,
    /// `"accepted"` or `"fallback"`.
    pub expect: String,
    /// For fallbacks: the stage that rejects both calls (`parse`, `schema`, `check`).
    #[serde(default)]
    pub stage: Option<String>,
    /// For fallbacks: a diagnostic code among the record's diagnostics.
    #[serde(default)]
    pub code: Option<String>,
    /// For fallbacks: the name of the first diagnostic, where it tells the cases apart.
    #[serde(default)]
    pub finding: Option<String>,
    /// A text the record's notes must contain.
    #[serde(default)]
    pub note: Option<String>,
}

impl Entry {
    /// A short name: the file, or `generated:NAME`.
    pub fn name(&self) -> String {
        match (&self.file, &self.generate) {
            (Some(f), _) => f.clone(),
            (None, Some(g)) => format!("generated:{g}"),
            (None, None) => "?".into(),
        }
    }

    /// Whether the schedule is expected to be accepted.
    pub fn accepted(&self) -> bool {
        self.expect == "accepted"
    }

    /// The reply's bytes, read or generated.
    pub fn bytes(&self) -> Vec<u8> {
        match (&self.file, &self.generate) {
            (Some(f), _) => std::fs::read(dir().join(f)).unwrap_or_else(|e| panic!("{f}: {e}")),
            (None, Some(g)) => generate(g),
            (None, None) => panic!("manifest entry without file or generator: {self:?}"),
        }
    }
}

/// Every manifest entry, in order.
pub fn entries() -> Vec<Entry> {
    let text = std::fs::read_to_string(dir().join("manifest.jsonl")).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l).unwrap_or_else(|e| panic!("manifest line {}: {e}", i + 1))
        })
        .collect()
}

/// The valid schedule of the corpus (`valid.json`).
pub fn valid() -> Value {
    serde_json::from_slice(&std::fs::read(dir().join("valid.json")).unwrap()).unwrap()
}

/// A keep-lane step `id` that ends after 0.5 s, then goes to `next`.
fn keep_step(id: &str, next: Option<&str>) -> Value {
    json!({
        "id": id,
        "plan": {"planner": "keep_lane", "target_speed": null, "headway": null},
        "capture": [],
        "start": null,
        "done": {"op": "compare", "cmp": "ge", "lhs": {"q": "elapsed"},
                 "rhs": {"q": "const", "value": 0.5, "unit": "s"}},
        "for": null,
        "repeat": null,
        "timeout": {"after": 1.0, "then": {"action": "skip"}},
        "next": next,
    })
}

/// The change-left step of the valid schedule followed by `n - 1` chained keep-lane steps.
fn many_steps(n: usize) -> Vec<u8> {
    let mut schedule = valid();
    let first = schedule["steps"][0].clone();
    let mut steps = vec![first];
    steps[0]["next"] = json!("k1");
    for i in 1..n {
        let next = (i + 1 < n).then(|| format!("k{}", i + 1));
        steps.push(keep_step(&format!("k{i}"), next.as_deref()));
    }
    schedule["steps"] = Value::Array(steps);
    serde_json::to_vec(&schedule).unwrap()
}

/// The entries made at run time (too large or too repetitive to commit).
pub fn generate(name: &str) -> Vec<u8> {
    match name {
        "deep_nesting_10000" => {
            let mut s = "{\"x\":".repeat(10_000);
            s.push_str("null");
            s.push_str(&"}".repeat(10_000));
            s.into_bytes()
        }
        "deep_nesting_in_prose" => {
            format!("My schedule: {}", "{\"steps\": ".repeat(10_000)).into_bytes()
        }
        "reply_10mb" => {
            let mut schedule = valid();
            schedule["rationale"] = json!("left ".repeat(2_000_000));
            serde_json::to_vec(&schedule).unwrap()
        }
        "steps_100000" => many_steps(100_000),
        "steps_2000" => many_steps(2_000),
        other => panic!("unknown generator `{other}`"),
    }
}
