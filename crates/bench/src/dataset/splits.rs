//! The splits: `test` (the pairs of held-out `test` instructions: what
//! Table 1 reports, and the default), `tune` (the pairs of `tune`
//! instructions, which rules, prompts and few-shots may draw on), `dev`
//! (every pair: tune and test), `smoke` (about 30 `tune` pairs spanning
//! every intent, for CI; every CI threshold comes from it) and `real` (pairs
//! over recorded CommonRoad traffic, built at run time and never committed).
//!
//! `test`, `tune`, `dev` and `smoke` are files of pair ids, one per line,
//! under `data/point/splits/`. `real` has no file: it will be built from
//! `../shared/data/commonroad` by the real-data importers of a later issue.
//! Until then [`load_split`] answers it with
//! [`DatasetError::NotYetAvailable`], never with an empty set. Adding it
//! means one more arm in [`load_split`] that builds its pairs from the
//! importer's scenarios with the same [`super::pairs::build_pairs`].

use super::pairs::{Pair, intent_class};
use super::{DatasetError, PAIRS_FILE, SPLITS_DIR};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Target size of the smoke split.
pub const SMOKE_SIZE: usize = 30;

/// A split of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Split {
    /// The pairs of held-out `test` instructions (the default).
    Test,
    /// The pairs of `tune` instructions.
    Tune,
    /// Every pair of `pairs.jsonl`.
    Dev,
    /// About 30 pairs spanning every intent, for CI.
    Smoke,
    /// Pairs over recorded CommonRoad traffic, built at run time.
    Real,
}

impl Split {
    /// Every split.
    pub const ALL: [Split; 5] = [
        Split::Test,
        Split::Tune,
        Split::Dev,
        Split::Smoke,
        Split::Real,
    ];

    /// The split's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Test => "test",
            Split::Tune => "tune",
            Split::Dev => "dev",
            Split::Smoke => "smoke",
            Split::Real => "real",
        }
    }

    /// The id file of a committed split, `None` for `real`.
    pub fn file(self, data_dir: &Path) -> Option<PathBuf> {
        match self {
            Split::Test | Split::Tune | Split::Dev | Split::Smoke => Some(
                data_dir
                    .join(SPLITS_DIR)
                    .join(format!("{}.txt", self.as_str())),
            ),
            Split::Real => None,
        }
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Split {
    type Err = DatasetError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Split::ALL
            .into_iter()
            .find(|x| x.as_str() == s)
            .ok_or_else(|| DatasetError::UnknownSplit(s.to_string()))
    }
}

/// Parses `pairs.jsonl` text; `origin` names the file in errors.
///
/// The label's key is `behaviours`; the older spelling `behaviors` is
/// still read, with one warning per file on stderr (a line holding both
/// spellings is an error, never a silent choice).
pub fn parse_pairs(text: &str, origin: &str) -> Result<Vec<Pair>, DatasetError> {
    let pairs = text
        .lines()
        .enumerate()
        .map(|(k, line)| {
            serde_json::from_str::<Pair>(line).map_err(|e| DatasetError::Parse {
                path: origin.to_string(),
                line: k + 1,
                message: e.to_string(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(k) = legacy_label_key_line(text) {
        eprintln!(
            "warning: {origin}:{k}: the key `behaviors` is the old spelling of `behaviours`; it is read for now, rewrite the file with `behaviours`"
        );
    }
    Ok(pairs)
}

/// The first line (1-based) whose pair spells its label key `behaviors`.
pub fn legacy_label_key_line(text: &str) -> Option<usize> {
    text.lines()
        // The key can only be there if its quoted name is: parse just those.
        .position(|line| {
            line.contains("\"behaviors\"")
                && serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(line)
                    .is_ok_and(|m| m.contains_key("behaviors"))
        })
        .map(|k| k + 1)
}

fn read(path: &Path) -> Result<String, DatasetError> {
    std::fs::read_to_string(path).map_err(|source| DatasetError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Loads every pair of `data_dir/pairs.jsonl`.
pub fn load_pairs(data_dir: &Path) -> Result<Vec<Pair>, DatasetError> {
    let path = data_dir.join(PAIRS_FILE);
    parse_pairs(&read(&path)?, &path.display().to_string())
}

/// Loads the pairs of `split`, in the split file's order. Errors name the
/// file and line of an unknown id; `real` is
/// [`DatasetError::NotYetAvailable`].
pub fn load_split(data_dir: &Path, split: Split) -> Result<Vec<Pair>, DatasetError> {
    let Some(file) = split.file(data_dir) else {
        return Err(DatasetError::NotYetAvailable {
            split: split.as_str().to_string(),
            reason: format!(
                "it is built at run time from the recorded traffic in {} by the real-data importers (a later issue); use dev or smoke",
                data_dir.join("../../../shared/data/commonroad").display()
            ),
        });
    };
    let pairs = load_pairs(data_dir)?;
    let by_id: HashMap<&str, &Pair> = pairs.iter().map(|p| (p.id.as_str(), p)).collect();
    let text = read(&file)?;
    text.lines()
        .enumerate()
        .map(|(k, id)| {
            by_id
                .get(id.trim())
                .map(|p| (*p).clone())
                .ok_or_else(|| DatasetError::UnknownPair {
                    path: file.display().to_string(),
                    line: k + 1,
                    id: id.to_string(),
                })
        })
        .collect()
}

/// Picks the smoke split from the `tune` pairs: [`SMOKE_SIZE`] pairs, three of
/// each single intent and six compositional ones, each group spread over
/// the densities (low, medium, high in turn) and, within a density, spread
/// over instructions by a fixed stride. Deterministic; ids in pair order.
pub fn smoke_ids(pairs: &[Pair]) -> Vec<String> {
    let groups: [(&str, usize); 9] = [
        ("change_left", 3),
        ("change_right", 3),
        ("pull_over", 3),
        ("overtake", 3),
        ("accelerate", 3),
        ("decelerate", 3),
        ("stop", 3),
        ("keep_lane", 3),
        ("compositional", 6),
    ];
    let densities = ["low", "medium", "high"];
    let mut picked: Vec<&Pair> = Vec::new();
    for (class, count) in groups {
        let mut used_instructions: Vec<&str> = Vec::new();
        for k in 0..count {
            let density = densities[k % 3];
            let candidates: Vec<&Pair> = pairs
                .iter()
                .filter(|p| p.split == super::instructions::InstructionSplit::Tune)
                .filter(|p| intent_class(&p.intents) == class && p.tags.density == density)
                .filter(|p| !used_instructions.contains(&p.instruction_id.as_str()))
                .collect();
            if candidates.is_empty() {
                continue;
            }
            // A fixed stride spreads the picks over the instruction list.
            let p = candidates[(k * 7919 + 13) % candidates.len()];
            used_instructions.push(&p.instruction_id);
            picked.push(p);
        }
    }
    let mut ids: Vec<String> = picked.into_iter().map(|p| p.id.clone()).collect();
    ids.sort();
    ids
}

/// The text of a split file: one id per line.
pub fn split_text(ids: &[String]) -> String {
    let mut out = String::new();
    for id in ids {
        out.push_str(id);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first committed pair line.
    fn first_line() -> &'static str {
        include_str!("../../../../data/point/pairs.jsonl")
            .lines()
            .next()
            .unwrap()
    }

    #[test]
    fn the_old_label_key_is_read_and_reported_and_both_keys_are_an_error() {
        let line = first_line();
        assert!(line.contains("\"behaviours\":"));
        let new = parse_pairs(line, "pairs.jsonl").unwrap();
        assert_eq!(legacy_label_key_line(line), None);

        let old_line = line.replace("\"behaviours\":", "\"behaviors\":");
        let old = parse_pairs(&format!("{line}\n{old_line}"), "pairs.jsonl").unwrap();
        assert_eq!(old[1].behaviours, new[0].behaviours);
        assert_eq!(old[1], new[0]);
        assert_eq!(
            legacy_label_key_line(&format!("{line}\n{old_line}")),
            Some(2)
        );

        // Both spellings on one line: an error naming the line, not a choice.
        let labels = &line[line.find("\"behaviours\":").unwrap()..];
        let value = &labels[..labels.find(']').unwrap() + 1];
        let both = line.replacen(
            value,
            &format!("{value},{}", value.replace("behaviours", "behaviors")),
            1,
        );
        match parse_pairs(&both, "pairs.jsonl") {
            Err(DatasetError::Parse { line, message, .. }) => {
                assert_eq!(line, 1);
                assert!(message.contains("duplicate field"), "{message}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }
}
