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

/// How much of the manoeuvre the passenger leaves to be inferred (the
/// rubric is in `data/point/README.md`, "Register").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Register {
    /// A command that names the manoeuvre or a number ("change to the left
    /// lane", "set speed to 28 m/s").
    Explicit,
    /// Asks for the manoeuvre by name, softened ("could we move over to the
    /// left?").
    Request,
    /// Names a preference, a goal or a feature of the scene that points at
    /// one manoeuvre without naming it ("the left lane looks empty").
    Hint,
    /// States a feeling, a fact or a need; the manoeuvre must be inferred
    /// ("this truck is scary", "we're late").
    Indirect,
}

impl Register {
    /// Every register, from the most to the least explicit.
    pub const ALL: [Register; 4] = [
        Register::Explicit,
        Register::Request,
        Register::Hint,
        Register::Indirect,
    ];

    /// The snake_case name used in the files.
    pub fn as_str(self) -> &'static str {
        match self {
            Register::Explicit => "explicit",
            Register::Request => "request",
            Register::Hint => "hint",
            Register::Indirect => "indirect",
        }
    }
}

/// The tone a line is written in, independent of its [`Register`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tone {
    /// Plain, unmarked.
    Neutral,
    /// Polite.
    Polite,
    /// Terse.
    Terse,
    /// Anxious.
    Anxious,
    /// Joking.
    Joking,
    /// Non-native phrasing, with deliberate slips.
    NonNative,
}

impl Tone {
    /// Every tone.
    pub const ALL: [Tone; 6] = [
        Tone::Neutral,
        Tone::Polite,
        Tone::Terse,
        Tone::Anxious,
        Tone::Joking,
        Tone::NonNative,
    ];

    /// The snake_case name used in the files.
    pub fn as_str(self) -> &'static str {
        match self {
            Tone::Neutral => "neutral",
            Tone::Polite => "polite",
            Tone::Terse => "terse",
            Tone::Anxious => "anxious",
            Tone::Joking => "joking",
            Tone::NonNative => "non_native",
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
        if super::seed::splitmix64(SPLIT_SEED ^ n) % 100 < TUNE_PERCENT {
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

/// What a line takes for granted about the ego's motion and the road, so
/// that it is only paired with scenes where it is true.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Presumes {
    /// "We're doing 80": the ego's start speed (m/s) the line states.
    pub ego_speed_mps: Option<f64>,
    /// "The limit is 60 here": the road's posted limit (m/s) the line states.
    pub speed_limit_mps: Option<f64>,
}

/// One line of `instructions.jsonl` (format v3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Instruction {
    /// `I0001`, `I0002`, ...
    pub id: String,
    /// `tune` or `test`, fixed by the id ([`split_of`]).
    pub split: InstructionSplit,
    /// The passenger's words.
    pub text: String,
    /// Primitive intents in execution order (1–3).
    pub intents: Vec<Intent>,
    /// Target speed and point of interest.
    pub params: Params,
    /// How much of the manoeuvre is left to be inferred.
    pub register: Register,
    /// The tone of the wording.
    pub tone: Tone,
    /// Scene situations the instruction presupposes.
    pub needs: Vec<Need>,
    /// The ego speed and speed limit the line states, if any.
    pub presumes: Presumes,
}

impl Instruction {
    /// Whether at least one intent is lateral.
    pub fn is_lateral(&self) -> bool {
        self.intents.iter().any(|i| i.is_lateral())
    }
}

/// The keys of a v3 line, in their required order.
pub const KEYS: [&str; 9] = [
    "id", "split", "text", "intents", "params", "register", "tone", "needs", "presumes",
];
/// The keys of `params`, in order.
const PARAMS_KEYS: [&str; 2] = ["target_speed_mps", "poi"];
/// The keys of `presumes`, in order.
const PRESUMES_KEYS: [&str; 2] = ["ego_speed_mps", "speed_limit_mps"];

/// The text as compared for uniqueness: lower case, punctuation removed,
/// whitespace collapsed.
pub fn normalize_text(text: &str) -> String {
    let kept: String = text
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c.is_whitespace() {
                c.to_lowercase().next().unwrap_or(c)
            } else {
                ' '
            }
        })
        .collect();
    kept.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Parses and checks the instruction file's text. `origin` names the file
/// in errors.
///
/// Checks: one JSON object per line with exactly the documented keys in the
/// documented order (also inside `params` and `presumes`), ids `I0001…` in
/// sequence, `split` equal to [`split_of`] of the id, texts unique after
/// [`normalize_text`], 1–3 intents, `pull_over`/`stop` only last, a known
/// point-of-interest name, the README's invariant that `params.poi` is set
/// exactly when `needs` holds `poi` and an intent is `pull_over` or `stop`,
/// positive finite speeds, and lane presumptions consistent with the
/// intents ([`check_lane_presumptions`]).
pub fn parse_instructions(text: &str, origin: &str) -> Result<Vec<Instruction>, DatasetError> {
    let mut out: Vec<Instruction> = Vec::new();
    let mut seen: std::collections::HashMap<String, String> = std::collections::HashMap::new();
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
        check_key_order(line).map_err(bad)?;
        let de = &mut serde_json::Deserializer::from_str(line);
        let ins: Instruction = serde_path_to_error_free(de).map_err(bad)?;
        let expected = format!("I{:04}", out.len() + 1);
        if ins.id != expected {
            return Err(bad(format!("id: expected {expected}, got {}", ins.id)));
        }
        if let Some(split) = split_of(&ins.id)
            && split != ins.split
        {
            return Err(bad(format!(
                "split: {} is a {} line, got {}",
                ins.id,
                split.as_str(),
                ins.split.as_str()
            )));
        }
        let norm = normalize_text(&ins.text);
        if norm.is_empty() {
            return Err(bad("text: empty".into()));
        }
        if let Some(first) = seen.get(&norm) {
            return Err(bad(format!("text: same as {first} after normalization")));
        }
        seen.insert(norm, ins.id.clone());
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
        let speeds = [
            ("params.target_speed_mps", ins.params.target_speed_mps),
            ("presumes.ego_speed_mps", ins.presumes.ego_speed_mps),
            ("presumes.speed_limit_mps", ins.presumes.speed_limit_mps),
        ];
        for (field, v) in speeds {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(bad(format!("{field}: must be a positive number, got {v}")));
            }
        }
        check_lane_presumptions(&ins.intents, &ins.needs)
            .map_err(|m| bad(format!("needs: {m}")))?;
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

/// Checks that the lane presumptions among `needs` agree with each other,
/// with the lane-exists needs and with the lane changes of `intents`.
///
/// At most one of `in_rightmost_lane`, `in_leftmost_lane` and
/// `in_middle_lane`; `right_lane_is_rightmost` (the ego is in lane 1) not
/// with `in_rightmost_lane`. From the rightmost lane no right change and no
/// `right_lane_exists`; from the leftmost no left change or overtake and no
/// `left_lane_exists`. `right_lane_is_rightmost` needs a right change as the
/// first lane change and allows only one right change below the start lane.
/// Lane changes are followed through the sequence, so "left, then right"
/// from the rightmost lane is consistent; a `pull_over` ends in the
/// rightmost lane by however many changes it takes, so it never conflicts.
pub fn check_lane_presumptions(intents: &[Intent], needs: &[Need]) -> Result<(), String> {
    let has = |n: Need| needs.contains(&n);
    let edges = [
        Need::InRightmostLane,
        Need::InLeftmostLane,
        Need::InMiddleLane,
    ];
    let named: Vec<&str> = edges
        .iter()
        .filter(|&&n| has(n))
        .map(|n| n.as_str())
        .collect();
    if named.len() > 1 {
        return Err(format!("{} contradict each other", named.join(" and ")));
    }
    if has(Need::RightLaneIsRightmost) && has(Need::InRightmostLane) {
        return Err("right_lane_is_rightmost contradicts in_rightmost_lane".into());
    }
    if has(Need::InRightmostLane) && has(Need::RightLaneExists) {
        return Err("right_lane_exists contradicts in_rightmost_lane".into());
    }
    if has(Need::InLeftmostLane) && has(Need::LeftLaneExists) {
        return Err("left_lane_exists contradicts in_leftmost_lane".into());
    }
    // The lowest lane offset (relative to the start) a sequence may reach,
    // and the highest.
    let lowest = if has(Need::InRightmostLane) {
        Some(0)
    } else if has(Need::RightLaneIsRightmost) {
        Some(-1)
    } else {
        None
    };
    let highest = has(Need::InLeftmostLane).then_some(0);
    if has(Need::RightLaneIsRightmost) {
        let first = intents.iter().find(|i| {
            matches!(
                i,
                Intent::ChangeLeft | Intent::ChangeRight | Intent::Overtake | Intent::PullOver
            )
        });
        if first != Some(&Intent::ChangeRight) {
            return Err(
                "right_lane_is_rightmost needs a change_right as the first lane change".into(),
            );
        }
    }
    let mut lane: i64 = 0;
    for (k, intent) in intents.iter().enumerate() {
        let reached = match intent {
            Intent::ChangeLeft | Intent::Overtake => lane + 1,
            Intent::ChangeRight => lane - 1,
            _ => continue,
        };
        if let Some(low) = lowest
            && reached < low
        {
            return Err(format!(
                "intents[{k}]: {intent} leaves the lanes the needs presume"
            ));
        }
        if let Some(high) = highest
            && reached > high
        {
            return Err(format!(
                "intents[{k}]: {intent} leaves the lanes the needs presume"
            ));
        }
        if *intent != Intent::Overtake {
            lane = reached;
        }
    }
    Ok(())
}

/// Checks that a line's keys, and those of its `params` and `presumes`,
/// are exactly the documented ones in the documented order.
fn check_key_order(line: &str) -> Result<(), String> {
    let top: TopKeys = serde_json::from_str(line).map_err(|e| e.to_string())?;
    let names: Vec<&str> = top.0.iter().map(|(k, _)| k.as_str()).collect();
    if names != KEYS {
        return Err(format!(
            "keys: expected {}, got {}",
            KEYS.join(", "),
            names.join(", ")
        ));
    }
    for (key, want) in [("params", PARAMS_KEYS), ("presumes", PRESUMES_KEYS)] {
        let inner = top
            .0
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| v.0.as_ref());
        let Some(inner) = inner else {
            return Err(format!("{key}: must be an object"));
        };
        if inner.iter().map(String::as_str).ne(want) {
            return Err(format!(
                "{key}: keys expected {}, got {}",
                want.join(", "),
                inner.join(", ")
            ));
        }
    }
    Ok(())
}

/// The keys of a JSON object in file order, each with the keys of its
/// value when that is an object.
struct TopKeys(Vec<(String, InnerKeys)>);

/// The keys of a JSON value in file order when it is an object, else `None`.
struct InnerKeys(Option<Vec<String>>);

impl<'de> Deserialize<'de> for TopKeys {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = TopKeys;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<TopKeys, A::Error> {
                let mut keys = Vec::new();
                while let Some((k, v)) = m.next_entry::<String, InnerKeys>()? {
                    keys.push((k, v));
                }
                Ok(TopKeys(keys))
            }
        }
        d.deserialize_map(V)
    }
}

impl<'de> Deserialize<'de> for InnerKeys {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = InnerKeys;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("any JSON value")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<InnerKeys, A::Error> {
                let mut keys = Vec::new();
                while let Some((k, _)) = m.next_entry::<String, serde::de::IgnoredAny>()? {
                    keys.push(k);
                }
                Ok(InnerKeys(Some(keys)))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut s: A,
            ) -> Result<InnerKeys, A::Error> {
                while s.next_element::<serde::de::IgnoredAny>()?.is_some() {}
                Ok(InnerKeys(None))
            }
            fn visit_bool<E>(self, _: bool) -> Result<InnerKeys, E> {
                Ok(InnerKeys(None))
            }
            fn visit_i64<E>(self, _: i64) -> Result<InnerKeys, E> {
                Ok(InnerKeys(None))
            }
            fn visit_u64<E>(self, _: u64) -> Result<InnerKeys, E> {
                Ok(InnerKeys(None))
            }
            fn visit_f64<E>(self, _: f64) -> Result<InnerKeys, E> {
                Ok(InnerKeys(None))
            }
            fn visit_str<E>(self, _: &str) -> Result<InnerKeys, E> {
                Ok(InnerKeys(None))
            }
            fn visit_unit<E>(self) -> Result<InnerKeys, E> {
                Ok(InnerKeys(None))
            }
        }
        d.deserialize_any(V)
    }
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

    const LINE: &str = r#"{"id": "I0001", "split": "test", "text": "This truck is crawling.", "intents": ["overtake"], "params": {"target_speed_mps": null, "poi": null}, "register": "indirect", "tone": "neutral", "needs": ["truck_leader", "left_lane_exists"], "presumes": {"ego_speed_mps": null, "speed_limit_mps": null}}"#;

    /// `LINE` with its intents and needs replaced.
    fn with(intents: &str, needs: &str) -> String {
        LINE.replace(r#"["overtake"]"#, intents)
            .replace(r#"["truck_leader", "left_lane_exists"]"#, needs)
    }

    fn err(text: &str) -> String {
        parse_instructions(text, "f.jsonl").unwrap_err().to_string()
    }

    #[test]
    fn parses_a_valid_line() {
        let v = parse_instructions(LINE, "x").unwrap();
        assert_eq!(v[0].split, InstructionSplit::Test);
        assert_eq!(v[0].intents, vec![Intent::Overtake]);
        assert_eq!(v[0].register, Register::Indirect);
        assert_eq!(v[0].tone, Tone::Neutral);
        assert_eq!(v[0].needs, vec![Need::TruckLeader, Need::LeftLaneExists]);
        assert_eq!(v[0].presumes.ego_speed_mps, None);
        assert!(v[0].is_lateral());
    }

    #[test]
    fn errors_name_the_line_and_field() {
        let second = LINE.replace("I0001", "I0003").replace("crawling", "slow");
        let two = format!("{LINE}\n{second}");
        assert_eq!(err(&two), "f.jsonl:2: id: expected I0002, got I0003");
        let bad = LINE.replace("\"overtake\"", "\"fly\"");
        assert!(
            err(&bad).starts_with("f.jsonl:1: unknown variant `fly`"),
            "{}",
            err(&bad)
        );
        let bad = LINE.replace("[\"overtake\"]", "[\"stop\", \"accelerate\"]");
        assert_eq!(
            err(&bad),
            "f.jsonl:1: intents[0]: stop must be the last intent"
        );
        let bad = LINE.replace("\"poi\": null", "\"poi\": \"pharmacy\"");
        assert!(parse_instructions(&bad, "f").is_err());
        // The old register values are tones now.
        let bad = LINE.replace("\"register\": \"indirect\"", "\"register\": \"polite\"");
        assert!(
            err(&bad).starts_with("f.jsonl:1: unknown variant `polite`"),
            "{}",
            err(&bad)
        );
    }

    #[test]
    fn keys_must_come_in_the_documented_order() {
        let swapped = LINE.replace(
            r#""register": "indirect", "tone": "neutral""#,
            r#""tone": "neutral", "register": "indirect""#,
        );
        assert_eq!(
            err(&swapped),
            "f.jsonl:1: keys: expected id, split, text, intents, params, register, tone, needs, presumes, got id, split, text, intents, params, tone, register, needs, presumes"
        );
        let missing = LINE.replace(r#", "tone": "neutral""#, "");
        assert!(err(&missing).starts_with("f.jsonl:1: keys: expected"));
        let inner = LINE.replace(
            r#"{"ego_speed_mps": null, "speed_limit_mps": null}"#,
            r#"{"speed_limit_mps": null, "ego_speed_mps": null}"#,
        );
        assert_eq!(
            err(&inner),
            "f.jsonl:1: presumes: keys expected ego_speed_mps, speed_limit_mps, got speed_limit_mps, ego_speed_mps"
        );
    }

    #[test]
    fn the_split_follows_the_id() {
        // splitmix64(0x73706c6974 ^ n) % 100: I0001 → test, I0002 → tune.
        assert_eq!(split_of("I0001"), Some(InstructionSplit::Test));
        assert_eq!(split_of("I0002"), Some(InstructionSplit::Tune));
        let bad = LINE.replace(r#""split": "test""#, r#""split": "tune""#);
        assert_eq!(
            err(&bad),
            "f.jsonl:1: split: I0001 is a test line, got tune"
        );
        let second = LINE
            .replace("I0001", "I0002")
            .replace("crawling", "slow")
            .replace(r#""split": "test""#, r#""split": "tune""#);
        assert_eq!(
            parse_instructions(&format!("{LINE}\n{second}"), "f")
                .unwrap()
                .len(),
            2
        );
    }

    #[test]
    fn texts_are_unique_after_normalization() {
        assert_eq!(
            normalize_text("  This TRUCK, is... crawling!"),
            "this truck is crawling"
        );
        let second = LINE
            .replace("I0001", "I0002")
            .replace(r#""split": "test""#, r#""split": "tune""#)
            .replace("This truck is crawling.", "this truck   is crawling!");
        assert_eq!(
            err(&format!("{LINE}\n{second}")),
            "f.jsonl:2: text: same as I0001 after normalization"
        );
    }

    #[test]
    fn presumed_speeds_are_positive_and_finite() {
        let ok = LINE.replace(r#""ego_speed_mps": null"#, r#""ego_speed_mps": 22.22"#);
        let v = parse_instructions(&ok, "f").unwrap();
        assert_eq!(v[0].presumes.ego_speed_mps, Some(22.22));
        let bad = LINE.replace(r#""ego_speed_mps": null"#, r#""ego_speed_mps": 0.0"#);
        assert_eq!(
            err(&bad),
            "f.jsonl:1: presumes.ego_speed_mps: must be a positive number, got 0"
        );
        let bad = LINE.replace(r#""speed_limit_mps": null"#, r#""speed_limit_mps": -16.67"#);
        assert_eq!(
            err(&bad),
            "f.jsonl:1: presumes.speed_limit_mps: must be a positive number, got -16.67"
        );
    }

    #[test]
    fn the_rightmost_lane_allows_no_right_change() {
        let bad = with(r#"["change_right"]"#, r#"["in_rightmost_lane"]"#);
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: intents[0]: change_right leaves the lanes the needs presume"
        );
        // Left then back right stays within the road; a pull-over from the
        // rightmost lane is a stop in it.
        let ok = with(
            r#"["change_left", "change_right"]"#,
            r#"["in_rightmost_lane", "left_lane_exists"]"#,
        );
        assert!(parse_instructions(&ok, "f").is_ok());
        let ok = with(r#"["pull_over"]"#, r#"["in_rightmost_lane"]"#);
        assert!(parse_instructions(&ok, "f").is_ok());
        let bad = with(
            r#"["change_left", "change_right", "change_right"]"#,
            r#"["in_rightmost_lane", "left_lane_exists"]"#,
        );
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: intents[2]: change_right leaves the lanes the needs presume"
        );
        let bad = with(
            r#"["decelerate"]"#,
            r#"["in_rightmost_lane", "right_lane_exists"]"#,
        );
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: right_lane_exists contradicts in_rightmost_lane"
        );
    }

    #[test]
    fn the_leftmost_lane_allows_no_left_change_or_overtake() {
        let bad = with(r#"["overtake"]"#, r#"["in_leftmost_lane"]"#);
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: intents[0]: overtake leaves the lanes the needs presume"
        );
        let bad = with(
            r#"["keep_lane"]"#,
            r#"["in_leftmost_lane", "left_lane_exists"]"#,
        );
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: left_lane_exists contradicts in_leftmost_lane"
        );
        let ok = with(
            r#"["change_right", "overtake"]"#,
            r#"["in_leftmost_lane", "right_lane_exists"]"#,
        );
        assert!(parse_instructions(&ok, "f").is_ok());
    }

    #[test]
    fn lane_presumptions_exclude_each_other() {
        let bad = with(
            r#"["keep_lane"]"#,
            r#"["in_middle_lane", "in_leftmost_lane"]"#,
        );
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: in_leftmost_lane and in_middle_lane contradict each other"
        );
        let bad = with(
            r#"["change_right"]"#,
            r#"["in_rightmost_lane", "right_lane_is_rightmost"]"#,
        );
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: right_lane_is_rightmost contradicts in_rightmost_lane"
        );
    }

    #[test]
    fn the_slow_lane_is_one_right_change_first() {
        let ok = with(
            r#"["change_right", "decelerate"]"#,
            r#"["right_lane_is_rightmost", "right_lane_exists"]"#,
        );
        assert!(parse_instructions(&ok, "f").is_ok());
        let bad = with(r#"["decelerate"]"#, r#"["right_lane_is_rightmost"]"#);
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: right_lane_is_rightmost needs a change_right as the first lane change"
        );
        let bad = with(
            r#"["change_left", "change_right"]"#,
            r#"["right_lane_is_rightmost", "left_lane_exists"]"#,
        );
        assert!(err(&bad).contains("needs a change_right as the first lane change"));
        let bad = with(
            r#"["change_right", "change_right"]"#,
            r#"["right_lane_is_rightmost", "right_lane_exists"]"#,
        );
        assert_eq!(
            err(&bad),
            "f.jsonl:1: needs: intents[1]: change_right leaves the lanes the needs presume"
        );
    }
}
