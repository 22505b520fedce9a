//! One pair from a user's own file: `point-bench run --scenario FILE
//! --instruction TEXT`. The file may be in any format `point-import` reads
//! (native JSON, CommonRoad XML, a nuPlan DB, an Argoverse 2 Parquet).
//!
//! An imported recording is prepared as the `real` split prepares its
//! scenes ([`super::real`]): lanelets stitched, agents replaying their logs
//! and then driven by IDM, a horizon of [`super::real::HORIZON_S`] (or the
//! map's edge), and a recorded ego's log continued as the expert. With
//! `--intent` the run is judged by the strict evaluator against the label
//! those intents give on this road; without it only the metrics and the
//! method's interpretation are reported, and the record says "not judged".

use super::DatasetError;
use super::instructions::{InstructionSplit, Intent, Params};
use super::pairs::{Pair, PairTags, behaviours_for, intent_class};
use super::real::{HORIZON_S, META_REAL, extend_expert};
use super::start::{META_EGO_LANE, META_START_LANES};
use point_import::{EgoChoice, Format, Options};
use point_sim::{AgentPolicy, Scenario};
use std::path::Path;

/// What the user asks for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UserPair {
    /// The instruction.
    pub instruction: String,
    /// The intents to judge against; empty: not judged.
    pub intents: Vec<Intent>,
    /// A stated target speed (m/s).
    pub target_speed_mps: Option<f64>,
    /// A named place (a point of interest of the scenario).
    pub place: Option<String>,
    /// A recorded vehicle to take as the ego.
    pub ego_agent: Option<u32>,
}

/// Parses a comma-separated intent list (`change_left,accelerate`).
pub fn parse_intents(text: &str) -> Result<Vec<Intent>, String> {
    text.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            Intent::from_name(s).ok_or_else(|| {
                let all: Vec<&str> = Intent::ALL.iter().map(|i| i.name()).collect();
                format!("unknown intent `{s}`; expected one of {}", all.join(", "))
            })
        })
        .collect()
}

fn bad(path: &Path, message: impl Into<String>) -> DatasetError {
    DatasetError::BadScenario {
        scenario: path.display().to_string(),
        message: message.into(),
    }
}

/// How a user's file is imported: recorded traffic (anything but the
/// native format) replays its log and hands over to IDM, runs for the
/// real split's horizon, and gets stitched lanes; `ego_agent` takes a
/// recorded vehicle as the ego.
pub fn options(imported: bool, ego_agent: Option<u32>) -> Options {
    Options {
        ego: ego_agent.map_or(EgoChoice::Native, EgoChoice::Agent),
        agent_policy: if imported {
            AgentPolicy::LogThenIdm
        } else {
            AgentPolicy::LogReplay
        },
        duration: imported.then_some(HORIZON_S),
        stitch: true,
        ..Options::default()
    }
}

/// The pair and its prepared scenario.
pub fn build(path: &Path, ask: &UserPair) -> Result<(Pair, Scenario), DatasetError> {
    let format = Format::detect(path).map_err(|e| bad(path, e.to_string()))?;
    let imported = format != Format::Native;
    let opts = options(imported, ask.ego_agent);
    let s =
        point_import::import(path, Some(format), &opts).map_err(|e| bad(path, e.to_string()))?;
    prepare(s, imported, ask).map_err(|e| match e {
        DatasetError::BadScenario { message, .. } => bad(path, message),
        e => e,
    })
}

/// The pair of `ask` on a scenario already loaded (the wheel's
/// `run(scenario, ...)`): `imported` scenarios get the recorded-traffic
/// treatment of [`build`] (a continued expert and the recorded window).
pub fn prepare(
    mut s: Scenario,
    imported: bool,
    ask: &UserPair,
) -> Result<(Pair, Scenario), DatasetError> {
    let name = s.name.clone();
    let path = Path::new(&name);
    let map = s.build_map()?;
    let centre = s.ego.initial.center(&s.ego.vehicle);
    let hit = map
        .lane_at(&centre)
        .or_else(|| map.nearest_lane(&centre, 3.0))
        .ok_or_else(|| bad(path, "the ego starts on no lane"))?;
    let lane = map.lane_index(hit.lane);
    let lane_count = map.lane_count(hit.lane);
    if imported {
        let log = s.expert.clone().unwrap_or_default();
        if !log.is_empty() {
            let recorded = log.len() - 1;
            s.expert = Some(extend_expert(&map, &log, s.steps()));
            s.metadata.insert(
                META_REAL.into(),
                serde_json::json!({"recording": s.name, "recorded_steps": recorded}),
            );
        }
    }
    s.metadata
        .insert(META_START_LANES.into(), serde_json::json!([lane]));
    s.metadata
        .insert(META_EGO_LANE.into(), serde_json::json!(lane));
    if !s.metadata.contains_key("alt_experts") && s.expert.is_none() {
        // instantiate() takes the ego's start from the expert: a file
        // without one gets a standing expert at the ego's start.
        let e = s.ego.initial;
        s.expert = Some(vec![point_sim::AgentState {
            pose: e.pose,
            v: e.v,
        }]);
    }
    if let Some(place) = &ask.place
        && !s.pois.iter().any(|p| &p.name == place)
    {
        return Err(bad(
            path,
            format!("the scenario has no place called `{place}`"),
        ));
    }
    let behaviours = if ask.intents.is_empty() {
        Vec::new()
    } else {
        behaviours_for(&ask.intents, lane, lane_count).ok_or_else(|| {
            bad(
                path,
                format!(
                    "the intents have no label from lane {lane} of a {lane_count}-lane road (lanes count from the right)"
                ),
            )
        })?
    };
    s.validate()?;
    let pair = Pair {
        id: "U0001".into(),
        instruction_id: "user".into(),
        split: InstructionSplit::Test,
        instruction: ask.instruction.clone(),
        scenario: s.name.clone(),
        ego_lane: lane,
        lane_count,
        intents: ask.intents.clone(),
        params: Params {
            target_speed_mps: ask.target_speed_mps,
            poi: ask.place.clone(),
        },
        behaviours,
        tags: PairTags {
            density: "unknown".into(),
            intent_class: if ask.intents.is_empty() {
                "not_judged".into()
            } else {
                intent_class(&ask.intents)
            },
            road: "user".into(),
        },
        overtake_agent: None,
        variant: None,
        time_budget_s: None,
    };
    Ok((pair, s))
}
