//! No constants leak from the evaluator into the methods.
//!
//! The benchmark measures methods; it must never be what they are tuned
//! to. This test fails when the sources of the planners, the schedule DSL,
//! the LLM client (code and prompts), or the method drivers of the bench
//! (`scheduled.rs`, `mode1.rs`, `mode2.rs`, `reward_pdm.rs`,
//! `interpretation.rs`, `llm_spec.rs`) and the dataset's neutral driver
//! (`dataset/neutral.rs`)
//!
//! - name the evaluator's module (`realization`, in code or in docs) or one
//!   of its distinctive items, or
//! - describe something as derived from the evaluator: "the evaluator's …",
//!   "the realization criterion", "completion set", or a comment that
//!   mentions the evaluator right above a `const` or `static`.

use std::path::{Path, PathBuf};

/// Items of `point_bench::realization` whose names say where they come from.
const ITEMS: [&str; 4] = [
    "EvalContext",
    "FailureCause",
    "comfortable_stop_distance",
    "time_budget",
];

/// Phrases that describe a value as the evaluator's.
const PHRASES: [&str; 4] = [
    "evaluator's",
    "realization criterion",
    "realization criteria",
    "completion set",
];

/// The offences in one file's text, as `line: reason`.
fn offences(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        let lower = line.to_lowercase();
        let n = i + 1;
        if lower.contains("realization") {
            out.push(format!("{n}: names `realization`: {}", line.trim()));
        }
        for item in ITEMS {
            if line.contains(item) {
                out.push(format!(
                    "{n}: names the evaluator's `{item}`: {}",
                    line.trim()
                ));
            }
        }
        for p in PHRASES {
            if lower.contains(p) {
                out.push(format!("{n}: \"{p}\": {}", line.trim()));
            }
        }
        // A comment mentioning the evaluator, attached to a constant: walk
        // down over the rest of the comment and attributes to the item.
        let comment = lower.trim_start();
        if (comment.starts_with("//") || lower.contains("//")) && lower.contains("evaluator") {
            let item = lines[i..]
                .iter()
                .map(|l| l.trim_start())
                .find(|l| !l.starts_with("//") && !l.starts_with("#[") && !l.is_empty());
            let is_const = item.is_some_and(|l| {
                let l = l
                    .strip_prefix("pub(crate) ")
                    .or_else(|| l.strip_prefix("pub "))
                    .unwrap_or(l);
                l.starts_with("const ") || l.starts_with("static ")
            });
            if is_const
                || (!comment.starts_with("//")
                    && (line.contains("const ") || line.contains("static ")))
            {
                out.push(format!(
                    "{n}: a constant described by the evaluator: {}",
                    line.trim()
                ));
            }
        }
    }
    out
}

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        panic!("cannot read {}", dir.display());
    };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files_under(&p, out);
        } else if std::fs::read_to_string(&p).is_ok() {
            out.push(p);
        }
    }
}

/// Every checked file.
fn checked_files() -> Vec<PathBuf> {
    let bench = Path::new(env!("CARGO_MANIFEST_DIR"));
    let crates = bench.parent().expect("crates/");
    let mut files = Vec::new();
    for dir in [
        "planners/src",
        "schedule-dsl/src",
        "llm-client/src",
        "llm-client/prompts",
    ] {
        files_under(&crates.join(dir), &mut files);
    }
    for f in [
        "scheduled.rs",
        "mode1.rs",
        "mode2.rs",
        "reward_pdm.rs",
        "interpretation.rs",
        "llm_spec.rs",
        "backends.rs",
        "drive.rs",
        // The dataset's neutral driver: the pair filter judges its runs
        // with the evaluator, so the driver itself must not aim at it.
        "dataset/neutral.rs",
    ] {
        let p = bench.join("src").join(f);
        assert!(p.is_file(), "{} is gone: update this test", p.display());
        files.push(p);
    }
    files
}

#[test]
fn no_method_names_or_copies_the_evaluator() {
    let files = checked_files();
    // The walk found the crates (and not an empty directory).
    assert!(files.len() > 20, "only {} files found", files.len());
    let mut report = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("read above");
        for o in offences(&text) {
            report.push(format!("{}:{o}", f.display()));
        }
    }
    assert!(report.is_empty(), "evaluator leaks:\n{}", report.join("\n"));
}

#[test]
fn the_detector_catches_each_kind_of_leak() {
    // The two offences fixed when this test was written, as they were.
    let compiler = "/// The least speed a compiled `decelerate` step takes off (m/s): the\n\
                    /// realization criterion's 2 m/s plus a 0.5 m/s margin.\n\
                    pub const SPEED_DROP: f64 = 2.5;\n";
    assert_eq!(offences(compiler).len(), 2, "{:?}", offences(compiler));
    let mode2 = "/// A `keep_lane` completes after this long (s), the evaluator's rule.\n\
                 pub const KEEP_LANE_SECONDS: f64 = 5.0;\n";
    assert_eq!(offences(mode2).len(), 2, "{:?}", offences(mode2));
    // Code and items.
    assert_eq!(
        offences("use point_bench::realization::Thresholds;").len(),
        1
    );
    assert_eq!(offences("let d = comfortable_stop_distance(v);").len(), 1);
    // The evaluator mentioned above a constant, without a possessive.
    let attached =
        "/// Chosen so that the evaluator passes.\n#[allow(dead_code)]\nconst X: f64 = 1.0;\n";
    assert_eq!(offences(attached).len(), 1, "{:?}", offences(attached));
    // Mentioning the evaluator elsewhere is fine: the label rule's docs say
    // who calls it.
    let fine = "//! the dataset, the oracle and the evaluator all call it.\npub fn expand() {}\n";
    assert!(offences(fine).is_empty(), "{:?}", offences(fine));
    assert!(offences("/// One of the five behaviours, each realized by one planner.").is_empty());
}
