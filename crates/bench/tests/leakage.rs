//! No leakage: no `test` instruction appears in what methods, prompts and docs are built from.
//!
//! Only `tune` lines may inform rules, prompts, few-shots and docs (issue 11, section 3).
//! This test fails when a `test` line of `data/point/instructions.jsonl` (its `split` field,
//! or [`split_of`] of its id when the file has no such field) appears in:
//! - every file under `crates/llm-client/prompts/`,
//! - the sources of `crates/llm-client/src/` (the rules baseline and the prompts live there),
//! - `README.md`, `ARCHITECTURE.md` and `data/point/README.md`,
//! - the doc comments (`//!` and `///` lines) of every `crates/*/src/**/*.rs` and
//!   `py-bindings/src/**/*.rs`,
//! - the Python package `py-bindings/python/` (the wheel's docstrings, the
//!   highway-env adapter) and the highway-env command set `data/highway_env/`.
//!
//! The `test` lines include the instruction variants of `data/point/variants.jsonl` and
//! `data/point/noise.jsonl` whose split is `test` (all of them: they vary `test` lines).
//!
//! The data files themselves (`data/point/*.jsonl`, scenarios) are exempt.
//!
//! Matching: both texts are normalised (lower case, apostrophes dropped, every other
//! non-alphanumeric character a space, whitespace collapsed) and split into words. A hit is
//! 6 consecutive words of a test line found in the target text or, for a line shorter than
//! 6 words, the whole line as a word sequence, unless that short line is one of the generic
//! phrases of [`STOP_LIST`].

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use point_bench::dataset::instructions::{InstructionSplit, split_of};

/// The run length that makes a hit.
const RUN: usize = 6;

/// Short generic driving phrases and idioms that may appear anywhere even when a `test`
/// line consists of nothing else (normalised form): plain commands and the dictionary
/// idioms of driving ("step on it", "easy", "freeze").
const STOP_LIST: &[&str] = &[
    "stop",
    "stop now",
    "stop here",
    "stop the car",
    "stop please",
    "please stop",
    "pull over",
    "pull over please",
    "please pull over",
    "slow down",
    "slow down please",
    "please slow down",
    "speed up",
    "speed up please",
    "please speed up",
    "go faster",
    "overtake",
    "overtake him",
    "pass him",
    "move left",
    "move right",
    "keep left",
    "keep right",
    "stay in lane",
    "stay in this lane",
    "keep this lane",
    "change lanes",
    "one left",
    "one right",
    "step on it",
    "pick it up",
    "easy",
    "freeze",
];

/// Lower case, apostrophes dropped, other punctuation a space, split into words.
fn normalise(text: &str) -> Vec<String> {
    let mut cleaned = String::with_capacity(text.len());
    for c in text.chars() {
        if matches!(c, '\'' | '’' | '‘' | '`') {
            continue;
        }
        if c.is_alphanumeric() {
            cleaned.extend(c.to_lowercase());
        } else {
            cleaned.push(' ');
        }
    }
    cleaned.split_whitespace().map(str::to_owned).collect()
}

/// A text searched for leaked lines.
struct Target {
    /// Where it comes from, for the failure message.
    name: String,
    /// Its normalised words, joined by single spaces and padded with one space each side.
    joined: String,
    /// Every run of [`RUN`] consecutive words, joined by spaces.
    runs: HashSet<String>,
}

impl Target {
    fn new(name: String, text: &str) -> Target {
        let words = normalise(text);
        let runs = words.windows(RUN).map(|w| w.join(" ")).collect();
        Target {
            name,
            joined: format!(" {} ", words.join(" ")),
            runs,
        }
    }

    /// The matched words if `line` leaks into this target.
    fn hit(&self, line: &[String]) -> Option<String> {
        if line.is_empty() {
            return None;
        }
        if line.len() < RUN {
            let phrase = line.join(" ");
            if STOP_LIST.contains(&phrase.as_str()) {
                return None;
            }
            return self
                .joined
                .contains(&format!(" {phrase} "))
                .then_some(phrase);
        }
        line.windows(RUN)
            .map(|w| w.join(" "))
            .find(|run| self.runs.contains(run))
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every file under `dir` (recursively), sorted.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
        for entry in entries {
            let path = entry.expect("directory entry").path();
            if path.is_dir() {
                stack.push(path);
            } else {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// The `//!` and `///` lines of a Rust source, comment markers removed.
fn doc_comments(source: &str) -> String {
    source
        .lines()
        .map(str::trim_start)
        .filter_map(|l| l.strip_prefix("//!").or_else(|| l.strip_prefix("///")))
        .collect::<Vec<_>>()
        .join("\n")
}

fn relative(path: &Path) -> String {
    let root = root().canonicalize().expect("workspace root");
    let path = path.canonicalize().expect("file exists");
    path.strip_prefix(&root)
        .unwrap_or(&path)
        .display()
        .to_string()
}

/// Every text the test searches (see the module docs).
fn targets() -> Vec<Target> {
    let root = root();
    let mut out = Vec::new();
    for path in files_under(&root.join("crates/llm-client/prompts")) {
        out.push(Target::new(relative(&path), &read(&path)));
    }
    let client_src = root.join("crates/llm-client/src");
    for path in files_under(&client_src) {
        out.push(Target::new(relative(&path), &read(&path)));
    }
    for doc in ["README.md", "ARCHITECTURE.md", "data/point/README.md"] {
        let path = root.join(doc);
        out.push(Target::new(doc.to_string(), &read(&path)));
    }
    for dir in ["py-bindings/python", "data/highway_env"] {
        for path in files_under(&root.join(dir)) {
            let text = path
                .extension()
                .is_some_and(|e| ["py", "pyi", "md", "json"].iter().any(|x| e == *x));
            if text {
                out.push(Target::new(relative(&path), &read(&path)));
            }
        }
    }
    let crates = std::fs::read_dir(root.join("crates")).expect("crates/ exists");
    let mut crate_dirs: Vec<PathBuf> = crates
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.join("src").is_dir())
        .collect();
    crate_dirs.push(root.join("py-bindings"));
    crate_dirs.sort();
    for dir in crate_dirs {
        for path in files_under(&dir.join("src")) {
            if path.extension().is_some_and(|e| e == "rs") && !path.starts_with(&client_src) {
                let docs = doc_comments(&read(&path));
                out.push(Target::new(
                    format!("{} (doc comments)", relative(&path)),
                    &docs,
                ));
            }
        }
    }
    out
}

/// The `test` lines: (id, normalised words).
fn test_lines() -> Vec<(String, Vec<String>)> {
    let path = root().join("data/point/instructions.jsonl");
    let mut out = Vec::new();
    for (i, line) in read(&path).lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let value: serde_json::Value = serde_json::from_str(line)
            .unwrap_or_else(|e| panic!("{}:{}: {e}", path.display(), i + 1));
        let id = value["id"]
            .as_str()
            .expect("every line has an id")
            .to_string();
        let split = match value.get("split").and_then(|s| s.as_str()) {
            Some("tune") => InstructionSplit::Tune,
            Some("test") => InstructionSplit::Test,
            Some(other) => panic!("{id}: unknown split {other:?}"),
            None => split_of(&id).unwrap_or_else(|| panic!("{id}: not an instruction id")),
        };
        if split == InstructionSplit::Test {
            let text = value["text"].as_str().expect("every line has a text");
            out.push((id, normalise(text)));
        }
    }
    for file in ["data/point/variants.jsonl", "data/point/noise.jsonl"] {
        let path = root().join(file);
        for (i, line) in read(&path).lines().enumerate() {
            let value: serde_json::Value = serde_json::from_str(line)
                .unwrap_or_else(|e| panic!("{}:{}: {e}", path.display(), i + 1));
            if value["split"] == "test" {
                let id = value["id"].as_str().expect("every variant has an id");
                let text = value["text"].as_str().expect("every variant has a text");
                out.push((id.to_string(), normalise(text)));
            }
        }
    }
    out
}

#[test]
fn no_test_instruction_leaks_into_prompts_rules_or_docs() {
    let lines = test_lines();
    assert!(lines.len() > 100, "only {} test lines found", lines.len());
    let targets = targets();
    let mut hits = Vec::new();
    for target in &targets {
        for (id, words) in &lines {
            if let Some(matched) = target.hit(words) {
                hits.push(format!("{id} in {}: \"{matched}\"", target.name));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "{} test instruction(s) leak into {} searched texts:\n  {}",
        hits.len(),
        targets.len(),
        hits.join("\n  ")
    );
}

#[test]
fn matcher_finds_six_words_and_ignores_five() {
    let target = Target::new(
        "planted".into(),
        "Docs say: the Purple Giraffe drives very slowly, today. Then a blue heron flies by.",
    );
    // Six consecutive words (punctuation and case ignored) are a hit.
    let six = normalise("Honestly, the purple giraffe drives VERY slowly here!");
    assert_eq!(
        target.hit(&six).as_deref(),
        Some("the purple giraffe drives very slowly")
    );
    // Only five consecutive words in common: no hit.
    assert_eq!(
        target.hit(&normalise("our purple giraffe drives very slowly")),
        None
    );
    assert_eq!(
        target.hit(&normalise(
            "purple giraffe drives very slowly, sadly, today"
        )),
        None
    );
    // A short line is a hit when it appears whole, and a stop-listed one never is.
    assert_eq!(
        target.hit(&normalise("A blue heron!")).as_deref(),
        Some("a blue heron")
    );
    assert_eq!(target.hit(&normalise("A blue whale")), None);
    let generic = Target::new("generic".into(), "Please slow down.");
    assert_eq!(generic.hit(&normalise("Slow down!")), None);
    // Apostrophes are dropped, not split: "don't" is one word.
    assert_eq!(normalise("Don't go"), vec!["dont", "go"]);
}
