//! The passenger instructions of `data/point/instructions.jsonl`: their
//! intents, parameters, registers and the scene situations they presuppose
//! (`needs`). The file is hand-written; this module only reads and checks it.
//! Its format is documented in `data/point/README.md`.

use super::DatasetError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The names of the points of interest an instruction may name.
pub const POI_NAMES: [&str; 8] = [
    "pharmacy",
    "bus stop",
    "gas station",
    "coffee shop",
    "hospital",
    "school",
    "hotel",
    "parking lot",
];

/// A primitive intent of an instruction: the LLM client's vocabulary, so
/// labels, oracle and interpreters share one definition.
pub use point_llm_client::oracle::Intent;

/// A scene situation an instruction presupposes (README, "`needs`
/// vocabulary").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Need {
    /// A slow vehicle ahead in the ego lane.
    SlowLeader,
    /// A truck ahead in the ego lane.
    TruckLeader,
    /// A truck in a neighbouring lane.
    TruckAdjacent,
    /// A faster car close behind in the ego lane.
    FastFollower,
    /// The lane to change into (or the lane referred to) is dense.
    DenseTargetLane,
    /// The named place is ahead on the road.
    Poi,
    /// A lane to the ego's left.
    LeftLaneExists,
    /// A lane to the ego's right.
    RightLaneExists,
    /// A bus ahead in the ego lane.
    BusLeader,
    /// A stopped or broken-down vehicle ahead in the ego lane.
    StoppedVehicle,
    /// A vehicle cuts in ahead of the ego from a neighbour lane early in the run.
    CutIn,
    /// The vehicle ahead brakes hard early in the run.
    HardBrakingLeader,
    /// The ego lane ends ahead (a lane drop or the end of an on-ramp).
    LaneDrop,
    /// A vehicle merges into the ego lane from an ending lane.
    MergingVehicle,
    /// A stop-and-go wave ahead in the ego lane.
    StopAndGo,
    /// A vehicle alongside-behind in the neighbour lane on the side of the first lane change.
    BlindSpot,
    /// A vehicle following the ego very closely.
    Tailgater,
    /// A slow truck in the lane of the first lane change.
    SlowTruckTargetLane,
    /// The ego starts in the rightmost lane.
    InRightmostLane,
    /// The ego starts in the leftmost lane.
    InLeftmostLane,
    /// The ego starts in neither edge lane.
    InMiddleLane,
    /// The lane to the ego's right is the rightmost lane ("the slow lane" is one change away).
    RightLaneIsRightmost,
}

impl Need {
    /// Every need, in the README's order.
    pub const ALL: [Need; 22] = [
        Need::SlowLeader,
        Need::TruckLeader,
        Need::TruckAdjacent,
        Need::FastFollower,
        Need::DenseTargetLane,
        Need::Poi,
        Need::LeftLaneExists,
        Need::RightLaneExists,
        Need::BusLeader,
        Need::StoppedVehicle,
        Need::CutIn,
        Need::HardBrakingLeader,
        Need::LaneDrop,
        Need::MergingVehicle,
        Need::StopAndGo,
        Need::BlindSpot,
        Need::Tailgater,
        Need::SlowTruckTargetLane,
        Need::InRightmostLane,
        Need::InLeftmostLane,
        Need::InMiddleLane,
        Need::RightLaneIsRightmost,
    ];

    /// The snake_case name used in the files.
    pub fn as_str(self) -> &'static str {
        match self {
            Need::SlowLeader => "slow_leader",
            Need::TruckLeader => "truck_leader",
            Need::TruckAdjacent => "truck_adjacent",
            Need::FastFollower => "fast_follower",
            Need::DenseTargetLane => "dense_target_lane",
            Need::Poi => "poi",
            Need::LeftLaneExists => "left_lane_exists",
            Need::RightLaneExists => "right_lane_exists",
            Need::BusLeader => "bus_leader",
            Need::StoppedVehicle => "stopped_vehicle",
            Need::CutIn => "cut_in",
            Need::HardBrakingLeader => "hard_braking_leader",
            Need::LaneDrop => "lane_drop",
            Need::MergingVehicle => "merging_vehicle",
            Need::StopAndGo => "stop_and_go",
            Need::BlindSpot => "blind_spot",
            Need::Tailgater => "tailgater",
            Need::SlowTruckTargetLane => "slow_truck_target_lane",
            Need::InRightmostLane => "in_rightmost_lane",
            Need::InLeftmostLane => "in_leftmost_lane",
            Need::InMiddleLane => "in_middle_lane",
            Need::RightLaneIsRightmost => "right_lane_is_rightmost",
        }
    }
}

/// The register an instruction is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Register {
    /// Polite.
    Polite,
    /// Terse.
    Terse,
    /// Anxious.
    Anxious,
    /// Joking.
    Joking,
    /// Indirect.
    Indirect,
    /// Non-native phrasing, with deliberate slips.
    NonNative,
}

impl Register {
    /// The snake_case name used in the files.
    pub fn as_str(self) -> &'static str {
        match self {
            Register::Polite => "polite",
            Register::Terse => "terse",
            Register::Anxious => "anxious",
            Register::Joking => "joking",
            Register::Indirect => "indirect",
            Register::NonNative => "non_native",
        }
    }
}

/// Which half of the instructions a line belongs to. `tune` lines (about
/// 30 %) may inform rules, prompts, few-shots, docs and any choice made while
/// developing; `test` lines are held out and only ever evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InstructionSplit {
    /// Development lines.
    Tune,
    /// Held-out lines.
    Test,
}

impl InstructionSplit {
    /// The snake_case name used in the files.
    pub fn as_str(self) -> &'static str {
        match self {
            InstructionSplit::Tune => "tune",
            InstructionSplit::Test => "test",
        }
    }
}

/// Seed of the tune/test split.
pub const SPLIT_SEED: u64 = 0x73_706c_6974;
/// Percentage of instructions in `tune`.
pub const TUNE_PERCENT: u64 = 30;

/// The split of instruction `id` (`I0042`), fixed once by its number:
/// `tune` iff `splitmix64(SPLIT_SEED ^ n) % 100 < TUNE_PERCENT`. `None` when
/// the id is not `I` followed by a number.
pub fn split_of(id: &str) -> Option<InstructionSplit> {
    let n: u64 = id.strip_prefix('I')?.parse().ok()?;
    Some(
        if super::generator::splitmix64(SPLIT_SEED ^ n) % 100 < TUNE_PERCENT {
            InstructionSplit::Tune
        } else {
            InstructionSplit::Test
        },
    )
}

/// The parameters of an instruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The stated or clearly implied speed (m/s), if any.
    pub target_speed_mps: Option<f64>,
    /// The named place of a `pull_over` or `stop`, if any.
    pub poi: Option<String>,
}

/// One line of `instructions.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Instruction {
    /// `I0001`, `I0002`, ...
    pub id: String,
    /// The passenger's words.
    pub text: String,
    /// Primitive intents in execution order (1–3).
    pub intents: Vec<Intent>,
    /// Target speed and point of interest.
    pub params: Params,
    /// The register.
    pub register: Register,
    /// Scene situations the instruction presupposes.
    pub needs: Vec<Need>,
}

impl Instruction {
    /// Whether at least one intent is lateral.
    pub fn is_lateral(&self) -> bool {
        self.intents.iter().any(|i| i.is_lateral())
    }
}

/// Parses and checks the instruction file's text. `origin` names the file
/// in errors.
///
/// Checks: one JSON object per line with exactly the documented keys, ids
/// `I0001…` in sequence, 1–3 intents, `pull_over`/`stop` only last, a known
/// point-of-interest name, and the README's invariant that `params.poi` is
/// set exactly when `needs` holds `poi` and an intent is `pull_over` or
/// `stop`.
pub fn parse_instructions(text: &str, origin: &str) -> Result<Vec<Instruction>, DatasetError> {
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let lineno = k + 1;
        let bad = |message: String| DatasetError::Parse {
            path: origin.to_string(),
            line: lineno,
            message,
        };
        if line.trim().is_empty() {
            return Err(bad("blank line".into()));
        }
        let de = &mut serde_json::Deserializer::from_str(line);
        let ins: Instruction = serde_path_to_error_free(de).map_err(bad)?;
        let expected = format!("I{:04}", out.len() + 1);
        if ins.id != expected {
            return Err(bad(format!("id: expected {expected}, got {}", ins.id)));
        }
        if ins.intents.is_empty() || ins.intents.len() > 3 {
            return Err(bad(format!(
                "intents: needs 1 to 3 entries, got {}",
                ins.intents.len()
            )));
        }
        if let Some(pos) = ins
            .intents
            .iter()
            .position(|i| matches!(i, Intent::PullOver | Intent::Stop))
            && pos + 1 != ins.intents.len()
        {
            return Err(bad(format!(
                "intents[{pos}]: {} must be the last intent",
                ins.intents[pos]
            )));
        }
        if let Some(poi) = &ins.params.poi
            && !POI_NAMES.contains(&poi.as_str())
        {
            return Err(bad(format!(
                "params.poi: unknown point of interest {poi:?}"
            )));
        }
        let stops = ins
            .intents
            .iter()
            .any(|i| matches!(i, Intent::PullOver | Intent::Stop));
        let wants_poi = ins.needs.contains(&Need::Poi) && stops;
        if ins.params.poi.is_some() != wants_poi {
            return Err(bad(
                "params.poi: must be set exactly when needs has poi and an intent is pull_over or stop"
                    .into(),
            ));
        }
        if let Some(v) = ins.params.target_speed_mps
            && !(v.is_finite() && v > 0.0)
        {
            return Err(bad(format!(
                "params.target_speed_mps: must be a positive number, got {v}"
            )));
        }
        out.push(ins);
    }
    if out.is_empty() {
        return Err(DatasetError::Parse {
            path: origin.to_string(),
            line: 0,
            message: "no instructions".into(),
        });
    }
    Ok(out)
}

/// Deserializes one value, turning the error into a message.
fn serde_path_to_error_free<'de, T: Deserialize<'de>>(
    de: &mut serde_json::Deserializer<serde_json::de::StrRead<'de>>,
) -> Result<T, String> {
    let v = T::deserialize(&mut *de).map_err(|e| e.to_string())?;
    de.end().map_err(|e| e.to_string())?;
    Ok(v)
}

/// Reads and checks `instructions.jsonl`.
pub fn load_instructions(path: &Path) -> Result<Vec<Instruction>, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(|source| DatasetError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_instructions(&text, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    const LINE: &str = r#"{"id": "I0001", "text": "This truck is crawling.", "intents": ["overtake"], "params": {"target_speed_mps": null, "poi": null}, "register": "indirect", "needs": ["truck_leader", "left_lane_exists"]}"#;

    #[test]
    fn parses_a_valid_line() {
        let v = parse_instructions(LINE, "x").unwrap();
        assert_eq!(v[0].intents, vec![Intent::Overtake]);
        assert_eq!(v[0].needs, vec![Need::TruckLeader, Need::LeftLaneExists]);
        assert!(v[0].is_lateral());
    }

    #[test]
    fn errors_name_the_line_and_field() {
        let two = format!("{LINE}\n{}", LINE.replace("I0001", "I0003"));
        let err = parse_instructions(&two, "f.jsonl").unwrap_err().to_string();
        assert_eq!(err, "f.jsonl:2: id: expected I0002, got I0003");
        let bad = LINE.replace("\"overtake\"", "\"fly\"");
        let err = parse_instructions(&bad, "f.jsonl").unwrap_err().to_string();
        assert!(err.starts_with("f.jsonl:1: unknown variant `fly`"), "{err}");
        let bad = LINE.replace("[\"overtake\"]", "[\"stop\", \"accelerate\"]");
        let err = parse_instructions(&bad, "f.jsonl").unwrap_err().to_string();
        assert_eq!(err, "f.jsonl:1: intents[0]: stop must be the last intent");
        let bad = LINE.replace("\"poi\": null", "\"poi\": \"pharmacy\"");
        assert!(parse_instructions(&bad, "f").is_err());
    }
}
