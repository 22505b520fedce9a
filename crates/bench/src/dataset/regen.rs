//! Regeneration and verification of the committed dataset files.
//!
//! [`generate_all`] produces, in memory, every generated file of the data
//! directory from `instructions.jsonl` and the generator's recipes:
//! `scenarios/S*.json`, `pairs.jsonl`, `splits/dev.txt` and
//! `splits/smoke.txt`. [`regenerate`] writes them (and removes stale
//! scenario files); [`verify`] compares them byte for byte with what is on
//! disk. Scenarios are generated in parallel; the result does not depend on
//! the thread count.

use super::admission::{self, Scene};
use super::generator::{self, Recipe, density_tag, road_tag};
use super::instructions::InstructionSplit;
use super::instructions::load_instructions;
use super::pairs::{Context, build_pairs, overtake_agent_for, pairs_to_jsonl};
use super::splits::{Split, smoke_ids, split_text};
use super::start::start_lanes;
use super::{DatasetError, INSTRUCTIONS_FILE, PAIRS_FILE, SCENARIOS_DIR, SPLITS_DIR, situations};

/// The list of instructions that got no pair, and why (in `splits/`).
pub const UNPAIRED_FILE: &str = "unpaired.txt";
use point_sim::Scenario;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// What a regeneration wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct RegenReport {
    /// Scenario files written.
    pub scenarios: usize,
    /// Pairs written.
    pub pairs: usize,
    /// Pairs in the smoke split.
    pub smoke: usize,
    /// Total size of the scenario files (bytes).
    pub scenario_bytes: u64,
    /// Total size of all generated files (bytes).
    pub total_bytes: u64,
    /// Stale scenario files removed.
    pub removed: Vec<PathBuf>,
}

/// Every generated file: path relative to the data directory, and content.
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// The files, scenarios first, in name order.
    pub files: Vec<(PathBuf, String)>,
    /// Number of scenarios among them.
    pub scenarios: usize,
    /// Number of pairs.
    pub pairs: usize,
    /// Number of smoke pairs.
    pub smoke: usize,
}

/// Generates the scenarios of `recipes`, in parallel, in recipe order.
pub fn generate_scenarios(recipes: &[Recipe]) -> Result<Vec<Scenario>, DatasetError> {
    recipes.par_iter().map(generator::generate).collect()
}

/// The pairing contexts of generated scenarios: one per start lane.
pub fn contexts(scenarios: &[Scenario]) -> Result<Vec<Context>, DatasetError> {
    let per: Vec<Vec<Context>> = scenarios
        .par_iter()
        .map(|s| {
            let density = density_tag(s).unwrap_or("unknown").to_string();
            let road = road_tag(s).unwrap_or("unknown").to_string();
            start_lanes(s)?
                .into_iter()
                .map(|l| {
                    Ok(Context {
                        facts: situations::evaluate(s, l)?,
                        density: density.clone(),
                        road: road.clone(),
                    })
                })
                .collect::<Result<Vec<_>, DatasetError>>()
        })
        .collect::<Result<_, _>>()?;
    Ok(per.into_iter().flatten().collect())
}

/// The closed-loop scenes of `contexts` (one per context, in order).
pub fn scenes(scenarios: &[Scenario], contexts: &[Context]) -> Result<Vec<Scene>, DatasetError> {
    contexts
        .par_iter()
        .map(|c| {
            let base = scenarios
                .iter()
                .find(|s| s.name == c.facts.scenario)
                .ok_or_else(|| DatasetError::Generation {
                    scenario: c.facts.scenario.clone(),
                    seed: 0,
                    message: "a context names a scenario that was not generated".into(),
                })?;
            Scene::new(base, c.facts.lane, c.facts.lane_count)
        })
        .collect()
}

/// Produces every generated file of `data_dir` in memory.
pub fn generate_all(data_dir: &Path) -> Result<Generated, DatasetError> {
    let instructions = load_instructions(&data_dir.join(INSTRUCTIONS_FILE))?;
    let scenarios = generate_scenarios(&generator::recipes())?;
    let ctx = contexts(&scenarios)?;
    let scenes = scenes(&scenarios, &ctx)?;
    let admit = |ins: &super::instructions::Instruction, c: usize| {
        admission::admit(&scenes[c], ins, overtake_agent_for(ins, &ctx[c].facts))
    };
    let pairing = build_pairs(&instructions, &ctx, &admit)?;
    let pairs = pairing.pairs;
    let ids = |split: Option<InstructionSplit>| -> Vec<String> {
        pairs
            .iter()
            .filter(|p| split.is_none_or(|s| p.split == s))
            .map(|p| p.id.clone())
            .collect()
    };
    let dev = ids(None);
    let test = ids(Some(InstructionSplit::Test));
    let tune = ids(Some(InstructionSplit::Tune));
    let smoke = smoke_ids(&pairs);
    let mut files: Vec<(PathBuf, String)> = scenarios
        .iter()
        .map(|s| {
            (
                Path::new(SCENARIOS_DIR).join(format!("{}.json", s.name)),
                s.to_json_string(),
            )
        })
        .collect();
    files.push((PathBuf::from(PAIRS_FILE), pairs_to_jsonl(&pairs)));
    for (split, ids) in [
        (Split::Test, &test),
        (Split::Tune, &tune),
        (Split::Dev, &dev),
        (Split::Smoke, &smoke),
    ] {
        let path = split
            .file(Path::new(""))
            .expect("committed splits have files");
        files.push((path, split_text(ids)));
    }
    let mut unpaired = String::new();
    for u in &pairing.unpaired {
        unpaired.push_str(&format!("{}\t{}\n", u.instruction, u.reason));
    }
    files.push((Path::new(SPLITS_DIR).join(UNPAIRED_FILE), unpaired));
    Ok(Generated {
        files,
        scenarios: scenarios.len(),
        pairs: pairs.len(),
        smoke: smoke.len(),
    })
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Scenario files present in `data_dir/scenarios`, relative to `data_dir`.
fn scenario_files_on_disk(data_dir: &Path) -> Result<Vec<PathBuf>, DatasetError> {
    let dir = data_dir.join(SCENARIOS_DIR);
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(io(&dir))? {
        let entry = entry.map_err(io(&dir))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.ends_with(".json") {
            out.push(Path::new(SCENARIOS_DIR).join(name.as_ref()));
        }
    }
    out.sort();
    Ok(out)
}

/// Rewrites every generated file of `data_dir` (scenarios, pairs, splits)
/// and removes scenario files the generator no longer makes.
pub fn regenerate(data_dir: &Path) -> Result<RegenReport, DatasetError> {
    let generated = generate_all(data_dir)?;
    let mut report = RegenReport {
        scenarios: generated.scenarios,
        pairs: generated.pairs,
        smoke: generated.smoke,
        scenario_bytes: 0,
        total_bytes: 0,
        removed: Vec::new(),
    };
    for old in scenario_files_on_disk(data_dir)? {
        if !generated.files.iter().any(|(p, _)| *p == old) {
            let full = data_dir.join(&old);
            std::fs::remove_file(&full).map_err(io(&full))?;
            report.removed.push(old);
        }
    }
    for (rel, text) in &generated.files {
        let full = data_dir.join(rel);
        if let Some(parent) = full.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        std::fs::write(&full, text).map_err(io(&full))?;
        report.total_bytes += text.len() as u64;
        if rel.starts_with(SCENARIOS_DIR) {
            report.scenario_bytes += text.len() as u64;
        }
    }
    Ok(report)
}

/// Where two texts first differ, as "line L, byte B" (1-based line).
pub fn first_difference(a: &str, b: &str) -> Option<String> {
    let (x, y) = (a.as_bytes(), b.as_bytes());
    let at = x
        .iter()
        .zip(y)
        .position(|(p, q)| p != q)
        .or_else(|| (x.len() != y.len()).then(|| x.len().min(y.len())))?;
    let line = x[..at].iter().filter(|&&c| c == b'\n').count() + 1;
    Some(format!(
        "differs from the generator's output at line {line}, byte {at} (committed {} bytes, generated {} bytes)",
        x.len(),
        y.len()
    ))
}

/// Checks that `expected` (relative path, content) matches the file in
/// `data_dir` byte for byte.
pub fn compare_file(data_dir: &Path, rel: &Path, expected: &str) -> Result<(), DatasetError> {
    let full = data_dir.join(rel);
    let on_disk = std::fs::read_to_string(&full).map_err(io(&full))?;
    match first_difference(&on_disk, expected) {
        None => Ok(()),
        Some(message) => Err(DatasetError::Mismatch {
            path: full.display().to_string(),
            message,
        }),
    }
}

/// Regenerates everything in memory and compares it with the committed
/// files byte for byte; also fails on scenario files the generator does not
/// make. The error names the first differing file and where it differs.
pub fn verify(data_dir: &Path) -> Result<(), DatasetError> {
    let generated = generate_all(data_dir)?;
    for (rel, text) in &generated.files {
        compare_file(data_dir, rel, text)?;
    }
    for old in scenario_files_on_disk(data_dir)? {
        if !generated.files.iter().any(|(p, _)| *p == old) {
            return Err(DatasetError::Mismatch {
                path: data_dir.join(old).display().to_string(),
                message: "is not produced by the generator".into(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_are_located() {
        assert_eq!(first_difference("ab\ncd", "ab\ncd"), None);
        let m = first_difference("ab\ncd", "ab\nce").unwrap();
        assert!(
            m.starts_with("differs from the generator's output at line 2, byte 4"),
            "{m}"
        );
        let m = first_difference("ab", "abc").unwrap();
        assert!(m.contains("byte 2"), "{m}");
    }
}
