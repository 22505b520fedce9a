//! Ego start lanes: which lanes a scenario offers, the expert of each, and
//! [`instantiate`], which places the ego in one of them.
//!
//! **Scheme.** A generated scenario is stored once for all its start lanes.
//! `metadata.start_lanes` lists them (indices from the right, 0 =
//! rightmost) and `metadata.ego_lane` names the default one: the file's own
//! `ego` and `expert` are those of the default lane. The experts of the
//! other start lanes are in `metadata.alt_experts`, keyed by the lane index
//! as a string (`"0"`, `"2"`, ...), each a list of rear-axle states
//! `[x, y, heading, v]` at 0.1 s from step 0. An expert's first state is
//! the ego's start in that lane (at rest acceleration and steering).
//!
//! **Clear start.** In every start lane no agent box overlaps the stretch
//! from [`CLEAR_BEHIND`] m behind the ego's rear bumper to [`CLEAR_AHEAD`] m
//! ahead of its front bumper at step 0 ([`blocking_agent`] checks it).

use super::DatasetError;
use point_sim::lane_graph::LaneGraph;
use point_sim::{AgentState, EgoState, LaneId, Pose, Scenario};

/// Metadata key: the start lanes, a list of lane indices.
pub const META_START_LANES: &str = "start_lanes";
/// Metadata key: the lane the scenario's own `ego` and `expert` start in.
pub const META_EGO_LANE: &str = "ego_lane";
/// Metadata key: the experts of the other start lanes.
pub const META_ALT_EXPERTS: &str = "alt_experts";
/// Free distance required behind the ego's rear bumper at step 0 (m).
pub const CLEAR_BEHIND: f64 = 8.0;
/// Free distance required ahead of the ego's front bumper at step 0 (m).
pub const CLEAR_AHEAD: f64 = 15.0;

fn bad(scenario: &Scenario, message: impl Into<String>) -> DatasetError {
    DatasetError::BadScenario {
        scenario: scenario.name.clone(),
        message: message.into(),
    }
}

/// The scenario's start lanes, from `metadata.start_lanes`.
pub fn start_lanes(scenario: &Scenario) -> Result<Vec<usize>, DatasetError> {
    let v = scenario
        .metadata
        .get(META_START_LANES)
        .and_then(|v| v.as_array())
        .ok_or_else(|| bad(scenario, "metadata.start_lanes: missing or not a list"))?;
    v.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_u64().map(|l| l as usize).ok_or_else(|| {
                bad(
                    scenario,
                    format!("metadata.start_lanes[{i}]: not a lane index"),
                )
            })
        })
        .collect()
}

/// The lane the scenario's own ego starts in, from `metadata.ego_lane`.
pub fn default_lane(scenario: &Scenario) -> Result<usize, DatasetError> {
    scenario
        .metadata
        .get(META_EGO_LANE)
        .and_then(|v| v.as_u64())
        .map(|l| l as usize)
        .ok_or_else(|| bad(scenario, "metadata.ego_lane: missing or not a lane index"))
}

/// The expert trajectory of start lane `lane`.
pub fn expert_for(scenario: &Scenario, lane: usize) -> Result<Vec<AgentState>, DatasetError> {
    let lanes = start_lanes(scenario)?;
    if !lanes.contains(&lane) {
        return Err(DatasetError::NotAStartLane {
            scenario: scenario.name.clone(),
            lane,
            start_lanes: lanes,
        });
    }
    if default_lane(scenario)? == lane {
        return scenario
            .expert
            .clone()
            .ok_or_else(|| bad(scenario, "expert: missing"));
    }
    let key = lane.to_string();
    let value = scenario
        .metadata
        .get(META_ALT_EXPERTS)
        .and_then(|m| m.get(&key))
        .ok_or_else(|| bad(scenario, format!("metadata.alt_experts.{key}: missing")))?;
    let states: Vec<AgentState> = serde_json::from_value(value.clone())
        .map_err(|e| bad(scenario, format!("metadata.alt_experts.{key}: {e}")))?;
    if states.is_empty() {
        return Err(bad(scenario, format!("metadata.alt_experts.{key}: empty")));
    }
    Ok(states)
}

/// The scenario with the ego in start lane `ego_lane` (index from the
/// right, 0 = rightmost) at the scenario's start position, with that
/// lane's expert. `metadata.ego_lane` becomes `ego_lane`; the other
/// lanes' experts are dropped from the copy.
pub fn instantiate(scenario: &Scenario, ego_lane: usize) -> Result<Scenario, DatasetError> {
    let expert = expert_for(scenario, ego_lane)?;
    let first = expert[0];
    let mut out = scenario.clone();
    out.ego.initial = EgoState::at(first.pose, first.v);
    out.expert = Some(expert);
    out.metadata.remove(META_ALT_EXPERTS);
    out.metadata
        .insert(META_EGO_LANE.to_string(), serde_json::json!(ego_lane));
    Ok(out)
}

/// The id of the lane with index `index` (from the right) in `map`: the
/// first lane in file order whose index is `index` and that is not a
/// connector.
pub fn lane_with_index(map: &LaneGraph, index: usize) -> Option<LaneId> {
    map.lanes()
        .iter()
        .filter(|l| l.kind == point_sim::lane_graph::LaneKind::Lane)
        .map(|l| l.id)
        .find(|&id| map.lane_index(id) == index)
}

/// The lane with index `index` (from the right) beside the ego's start in
/// `scenario`: the lane its box centre lies on, walked left or right to
/// `index`. On maps with several lanes of one index (road sections,
/// recorded maps) this is the one the ego is in; it falls back to
/// [`lane_with_index`] when the ego is on no lane.
pub fn start_lane(scenario: &Scenario, map: &LaneGraph, index: usize) -> Option<LaneId> {
    let centre = scenario.ego.initial.center(&scenario.ego.vehicle);
    let Some(hit) = map.lane_at(&centre) else {
        return lane_with_index(map, index);
    };
    map.lane_across(hit.lane, index)
        .or_else(|| lane_with_index(map, index))
}

/// The first agent (by id) whose box overlaps the clear start region of
/// start lane `lane` at step 0, if any. The region spans the lane's width
/// and, along the lane, from [`CLEAR_BEHIND`] m behind the ego's rear
/// bumper to [`CLEAR_AHEAD`] m ahead of its front bumper; an agent blocks
/// it when its box reaches into the lane laterally and overlaps it
/// longitudinally (both measured in the lane's Frenet frame).
pub fn blocking_agent(scenario: &Scenario, lane: usize) -> Result<Option<u32>, DatasetError> {
    let map = scenario.build_map()?;
    let id = lane_with_index(&map, lane)
        .ok_or_else(|| bad(scenario, format!("map: no lane with index {lane}")))?;
    let l = map.lane(id);
    let expert = expert_for(scenario, lane)?;
    let params = scenario.ego.vehicle;
    let rear_axle = expert[0].pose;
    let centre = rear_axle.advanced(params.rear_axle_to_center);
    let sc = l.to_frenet(&centre).s;
    let lo = sc - params.length / 2.0 - CLEAR_BEHIND;
    let hi = sc + params.length / 2.0 + CLEAR_AHEAD;
    let mut hits: Vec<u32> = Vec::new();
    for a in &scenario.agents {
        let Some(st) = a.recording.at(0) else {
            continue;
        };
        let f = l.to_frenet(&Pose::new(st.pose.x, st.pose.y, st.pose.heading));
        let lateral = f.d.abs() < 0.5 * (l.width + a.width);
        let longitudinal = f.s + a.length / 2.0 > lo && f.s - a.length / 2.0 < hi;
        if lateral && longitudinal {
            hits.push(a.id);
        }
    }
    Ok(hits.into_iter().min())
}
