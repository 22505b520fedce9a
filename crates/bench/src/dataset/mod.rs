//! The POINT dataset: instruction × scenario × ego start lane pairs.
//!
//! - [`instructions`] reads the hand-written `instructions.jsonl`.
//! - [`road`] and [`traffic`] are the road shapes and the IDM + MOBIL
//!   traffic model the generator pre-simulates the "logged" traffic with.
//! - [`generator`] makes the seeded, versioned scenarios
//!   (`data/point/scenarios/*.json`).
//! - [`start`] places the ego in a chosen start lane ([`instantiate`]) and
//!   checks that its start region is clear.
//! - [`lane_traffic`] is a scenario's recorded traffic as seen from one start
//!   lane, with the gap acceptance of lane changes.
//! - [`situations`] decides, from a scenario file alone, which `needs` a
//!   start lane provides (slow leader, truck beside, dense target lane, room
//!   to accelerate, ...).
//! - [`neutral`] is the method-neutral driver that carries out a label in
//!   closed loop against the run's agent models ([`neutral::neutral_run`]),
//!   plus the instruction-blind baseline runs for the non-trivial filter.
//! - [`admission`] admits a candidate pair only if the neutral driver
//!   realizes it under the strict evaluator and neither log replay nor IDM
//!   does; it sets the pair's time budget.
//! - [`aggression`] measures how hard a scenario family is for a naive
//!   IDM driver (collisions, TTC).
//! - [`pairs`] applies the label rule ([`behaviours_for`]) and builds the pairs
//!   (`data/point/pairs.jsonl`).
//! - [`real`] builds the run-time `real` split from recorded NGSIM traffic
//!   (CommonRoad files, through `point-import`).
//! - [`user`] makes one pair from a user's own file (`run --scenario`).
//! - [`variants`] reads the instruction variants (`variants.jsonl`,
//!   `noise.jsonl`) and expands a split into a robustness replay's pairs.
//! - [`splits`] names the splits (`test`, `tune`, `dev`, `smoke`, and the run-time `real`)
//!   and loads them ([`load_split`]).
//! - [`regen`] rewrites every generated file byte for byte ([`regenerate`])
//!   or checks the committed ones against a fresh generation ([`verify`]).
//!
//! The data directory (`data/point` in the repository) holds
//! `instructions.jsonl` (input), `scenarios/`, `pairs.jsonl` and `splits/`
//! (all generated), and the variants `variants.jsonl` (input) and
//! `noise.jsonl` (generated from it).

pub mod admission;
pub mod aggression;
pub mod generator;
pub mod instructions;
pub mod lane_traffic;
pub mod location;
pub mod neutral;
pub mod pairs;
pub mod real;
pub mod regen;
pub mod road;
pub mod seed;
pub mod situations;
pub mod splits;
pub mod start;
#[cfg(test)]
pub(crate) mod test_scenes;
pub mod traffic;
pub mod user;
pub mod variants;

pub use generator::GENERATOR_VERSION;
pub use instructions::{
    Instruction, InstructionSplit, Intent, Need, Params, Presumes, Register, Tone,
};
pub use pairs::{Behaviour, Pair, PairTags, PairView, behaviours_for};
pub use regen::{RegenReport, regenerate, verify};
pub use splits::{Split, load_pairs, load_split};
pub use start::instantiate;

use point_sim::{Scenario, ScenarioError};
use std::path::{Path, PathBuf};

/// Name of the instruction file in the data directory.
pub const INSTRUCTIONS_FILE: &str = "instructions.jsonl";
/// Name of the pair file in the data directory.
pub const PAIRS_FILE: &str = "pairs.jsonl";
/// Name of the scenario directory in the data directory.
pub const SCENARIOS_DIR: &str = "scenarios";
/// Name of the split directory in the data directory.
pub const SPLITS_DIR: &str = "splits";

/// Everything that can go wrong reading, generating or checking the
/// dataset. Every variant names the file, line, scenario or pair concerned.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A line of a JSON Lines or split file is malformed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// 1-based line number (0 for the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A scenario file does not load or validate.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// A scenario lacks what the dataset relies on (start lanes, experts,
    /// metadata).
    #[error("scenario {scenario}: {message}")]
    BadScenario {
        /// The scenario name.
        scenario: String,
        /// What is missing or wrong.
        message: String,
    },
    /// The requested ego start lane is not a start lane of the scenario.
    #[error(
        "scenario {scenario}: lane {lane} is not a start lane (start lanes: {start_lanes:?}, lanes counted from the right, 0 = rightmost)"
    )]
    NotAStartLane {
        /// The scenario name.
        scenario: String,
        /// The requested lane.
        lane: usize,
        /// The lanes the scenario offers.
        start_lanes: Vec<usize>,
    },
    /// The generator could not produce a scenario that meets its checks.
    #[error("generating {scenario} (seed {seed}): {message}")]
    Generation {
        /// The scenario name.
        scenario: String,
        /// Its seed.
        seed: u64,
        /// Why the last attempt was rejected.
        message: String,
    },
    /// The pair builder could not pair an instruction often enough.
    #[error("pairing {instruction}: {message}")]
    Pairing {
        /// The instruction id.
        instruction: String,
        /// What is wrong.
        message: String,
    },
    /// A split names a pair that is not in `pairs.jsonl`.
    #[error("{path}:{line}: unknown pair id {id}")]
    UnknownPair {
        /// The split file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The id.
        id: String,
    },
    /// The split exists by design but is not built yet.
    #[error("split `{split}` is not available yet: {reason}")]
    NotYetAvailable {
        /// The split name.
        split: String,
        /// What is missing and where it will come from.
        reason: String,
    },
    /// An unknown split name.
    #[error("unknown split `{0}` (expected test, tune, dev, smoke or real)")]
    UnknownSplit(String),
    /// No dataset directory was found (see [`location`]).
    #[error(
        "no POINT dataset found: pass --data DIR (data= in Python) or set POINT_DATA; looked for instructions.jsonl in {tried}"
    )]
    NotFound {
        /// The folders tried, in order.
        tried: String,
    },
    /// A committed file differs from what the generator produces.
    #[error("{path}: {message}; run `point-bench dataset regenerate`")]
    Mismatch {
        /// The file.
        path: String,
        /// Where it differs.
        message: String,
    },
}

/// The path of scenario `name` in `data_dir`.
pub fn scenario_path(data_dir: &Path, name: &str) -> PathBuf {
    data_dir.join(SCENARIOS_DIR).join(format!("{name}.json"))
}

/// Loads and validates scenario `name` from `data_dir`.
pub fn load_scenario(data_dir: &Path, name: &str) -> Result<Scenario, DatasetError> {
    Ok(Scenario::load(scenario_path(data_dir, name))?)
}
