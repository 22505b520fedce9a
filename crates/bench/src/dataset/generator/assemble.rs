//! From a simulated traffic log to the native scenario: world states,
//! recordings, experts and metadata, then the start-lane situation checks
//! the recipe asks for, and the tags read back from a scenario.

use crate::dataset::road::round3;
use crate::dataset::situations::{self, StartFacts};
use crate::dataset::start::{
    META_ALT_EXPERTS, META_EGO_LANE, META_START_LANES, blocking_agent, start_lanes,
};
use crate::dataset::traffic::{Sample, Script, TrafficLog};
use point_sim::lane_graph::road_from_reference;
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentPolicy, AgentSpec, AgentState, EgoSpec, EgoState, OrientedBox, PointOfInterest, Pose,
    Recording, Scenario, VehicleParams,
};
use serde_json::{Value, json};
use std::collections::BTreeMap;

use super::build::Build;
use super::layout::*;
use super::recipe::*;

pub(super) fn to_world(reference: &Polyline, s: &Sample) -> AgentState {
    let p = reference.frenet_to_world(s.s, s.d);
    let heading = reference.heading_at(s.s) + s.d_rate.atan2(s.v.max(0.5));
    let speed = s.v.hypot(s.d_rate);
    AgentState {
        pose: Pose::new(round3(p.x), round3(p.y), round3(heading)),
        v: round3(speed),
    }
}

/// The first step at which two boxes (agents and experts, as stored)
/// overlap, described.
pub(super) fn first_overlap(
    log: &TrafficLog,
    world: &[Vec<AgentState>],
    experts: &BTreeMap<usize, Vec<AgentState>>,
) -> Option<String> {
    let pac = VehicleParams::PACIFICA;
    let steps = world.first().map_or(0, Vec::len);
    for k in 0..steps {
        let mut boxes: Vec<(String, OrientedBox)> = Vec::new();
        for (i, v) in log.vehicles.iter().enumerate() {
            if v.ghost {
                continue;
            }
            boxes.push((
                format!("agent {}", v.id),
                OrientedBox::new(world[i][k].pose, v.length, v.width),
            ));
        }
        for (lane, e) in experts {
            let centre = e[k].pose.advanced(pac.rear_axle_to_center);
            boxes.push((
                format!("expert of lane {lane}"),
                OrientedBox::new(centre, pac.length, pac.width),
            ));
        }
        for a in 0..boxes.len() {
            for c in (a + 1)..boxes.len() {
                if boxes[a].1.intersects(&boxes[c].1) {
                    return Some(format!(
                        "{} and {} collide at step {k}",
                        boxes[a].0, boxes[c].0
                    ));
                }
            }
        }
    }
    None
}

pub(super) fn states_json(states: &[AgentState]) -> Value {
    serde_json::to_value(states).expect("states serialize")
}

pub(super) fn assemble(
    recipe: &Recipe,
    attempt: u32,
    lay: &Layout,
    b: &Build,
    log: &TrafficLog,
    world: Vec<Vec<AgentState>>,
    experts: BTreeMap<usize, Vec<AgentState>>,
) -> Result<Scenario, String> {
    let mut map = road_from_reference(&b.reference, lay.lanes, lay.width, lay.limit);
    for lane in &mut map.lanes {
        let pts = lane
            .centerline
            .points()
            .iter()
            .map(|p| point_sim::Vec2::new(round3(p.x), round3(p.y)))
            .collect();
        lane.centerline = Polyline::new(pts).map_err(|e| format!("rounded centerline: {e}"))?;
    }
    if let Some(end) = b.road.lane_end(0) {
        // The rightmost lane follows the reference line; it ends at `end`
        // and merges into its left neighbour.
        let lane = &mut map.lanes[0];
        let mut pts: Vec<point_sim::Vec2> = Vec::new();
        let mut acc = 0.0;
        for w in lane.centerline.points().windows(2) {
            if pts.is_empty() {
                pts.push(w[0]);
            }
            let seg = (w[1] - w[0]).norm();
            if acc + seg >= end {
                let p = b.reference.frenet_to_world(end, 0.0);
                let p = point_sim::Vec2::new(round3(p.x), round3(p.y));
                if pts.last().is_none_or(|q| (p - *q).norm() > 0.01) {
                    pts.push(p);
                }
                break;
            }
            acc += seg;
            pts.push(w[1]);
        }
        lane.centerline = Polyline::new(pts).map_err(|e| format!("ending lane: {e}"))?;
        lane.merges_into = Some(point_sim::LaneId(1));
    }
    let agents: Vec<AgentSpec> = log
        .vehicles
        .iter()
        .zip(world)
        .filter(|(v, _)| !v.ghost)
        .map(|(v, states)| AgentSpec {
            id: v.id,
            kind: v.kind,
            length: v.length,
            width: v.width,
            // A forced cut-in is replayed as logged: under `LogThenIdm`
            // the simulator would abandon a change that makes the ego
            // brake hard, and that is the point of this family.
            policy: if matches!(v.script, Some(Script::CutIn { .. })) {
                AgentPolicy::LogReplay
            } else {
                AgentPolicy::LogThenIdm
            },
            idm: Some(v.driver.idm()),
            recording: Recording {
                start_step: 0,
                states,
            },
        })
        .collect();
    let default = lay.default_lane;
    let expert = experts
        .get(&default)
        .cloned()
        .ok_or_else(|| "no expert for the default lane".to_string())?;
    let first = expert[0];
    let centre = START_S + VehicleParams::PACIFICA.rear_axle_to_center;
    let pois = lay
        .pois
        .iter()
        .map(|(name, ahead)| PointOfInterest {
            name: (*name).to_string(),
            lane: point_sim::LaneId(0),
            s: round3(centre + ahead),
        })
        .collect();
    let starts: Vec<usize> = experts.keys().copied().collect();
    let mut alt: BTreeMap<String, Value> = BTreeMap::new();
    for (lane, states) in &experts {
        if *lane != default {
            alt.insert(lane.to_string(), states_json(states));
        }
    }
    let mut metadata: BTreeMap<String, Value> = BTreeMap::new();
    metadata.insert(
        META_ALT_EXPERTS.into(),
        serde_json::to_value(alt).expect("json"),
    );
    metadata.insert("attempt".into(), json!(attempt));
    metadata.insert(META_EGO_LANE.into(), json!(default));
    metadata.insert("ego_speed".into(), json!(lay.ego_speed));
    metadata.insert("generator".into(), json!(GENERATOR_NAME));
    metadata.insert("generator_version".into(), json!(GENERATOR_VERSION));
    metadata.insert("lane_width".into(), json!(lay.width));
    if let Some(ahead) = lay.lane_end {
        metadata.insert("lane_end_ahead_m".into(), json!(ahead));
    }
    let radius = lay.curvature.min_radius();
    metadata.insert(
        "min_radius_m".into(),
        if radius.is_finite() {
            json!(radius.round())
        } else {
            Value::Null
        },
    );
    metadata.insert("seed".into(), json!(recipe.seed));
    metadata.insert("speed_limit_kmh".into(), json!(lay.limit_kmh));
    metadata.insert(META_START_LANES.into(), json!(starts));
    metadata.insert("start_s".into(), json!(START_S));
    metadata.insert("template".into(), json!(recipe.template.as_str()));
    let scenario = Scenario {
        version: FORMAT_VERSION,
        name: recipe.name.clone(),
        map,
        ego: EgoSpec {
            initial: EgoState::at(first.pose, first.v),
            vehicle: VehicleParams::PACIFICA,
        },
        agents,
        expert: Some(expert),
        route: vec![],
        duration: lay.duration,
        pois,
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata,
    };
    Ok(scenario)
}

/// Evaluates every start lane, checks the clear regions and the template's
/// situation, and completes the metadata.
pub(super) fn check_situations(
    recipe: &Recipe,
    lay: &Layout,
    mut scenario: Scenario,
) -> Result<Scenario, String> {
    let lanes = start_lanes(&scenario).map_err(|e| e.to_string())?;
    let mut facts: Vec<StartFacts> = Vec::new();
    for &l in &lanes {
        if let Some(id) = blocking_agent(&scenario, l).map_err(|e| e.to_string())? {
            return Err(format!("agent {id} blocks the start region of lane {l}"));
        }
        facts.push(situations::evaluate(&scenario, l).map_err(|e| e.to_string())?);
    }
    let at = |l: usize| facts.iter().find(|f| f.lane == l);
    // Every special role must show up as the situation it was made for.
    for (l, role) in lay.roles.iter().enumerate() {
        let ok = match role {
            Role::Free => true,
            Role::SlowLeader => at(l).is_some_and(|f| f.slow_leader),
            Role::TruckLeader => at(l).is_some_and(|f| f.truck_leader),
            Role::FastFollower => at(l).is_some_and(|f| f.fast_follower),
            Role::Dense => {
                let soon = |g: Option<f64>| g.is_some_and(|t| t <= situations::GAP_WAIT);
                at(l + 1).is_some_and(|f| f.dense_right && soon(f.gap_right))
                    || (l > 0 && at(l - 1).is_some_and(|f| f.dense_left && soon(f.gap_left)))
            }
            Role::Open => {
                if l > 0 && lay.roles[l - 1].is_overtake() {
                    at(l - 1).is_some_and(|f| f.room_left)
                } else {
                    at(l).is_some_and(|f| f.room_here)
                }
            }
            Role::TruckBeside => {
                at(l + 1).is_some_and(|f| f.truck_right)
                    || (l > 0 && at(l - 1).is_some_and(|f| f.truck_left))
            }
            Role::BusLeader => at(l).is_some_and(|f| f.bus_leader),
            Role::Stopped => at(l).is_some_and(|f| f.stopped_vehicle),
            Role::CutInTarget => at(l).is_some_and(|f| f.cut_in),
            Role::CutInSource | Role::Ending => true,
            Role::HardBraking => at(l).is_some_and(|f| f.hard_braking_leader),
            Role::StopAndGo => at(l).is_some_and(|f| f.stop_and_go),
            Role::Tailgater => at(l).is_some_and(|f| f.tailgater),
            Role::MergeTarget => {
                at(l).is_some_and(|f| f.merging_vehicle)
                    && (lay.roles[0] != Role::Ending || at(0).is_none_or(|f| f.lane_drop))
            }
            Role::SlowTruckBeside => {
                at(l + 1).is_some_and(|f| f.slow_truck_right)
                    || (l > 0 && at(l - 1).is_some_and(|f| f.slow_truck_left))
            }
            Role::BlindSpotCar => {
                at(l + 1).is_some_and(|f| f.blind_right)
                    || (l > 0 && at(l - 1).is_some_and(|f| f.blind_left))
            }
        };
        if !ok {
            return Err(format!("lane {l}: the {role:?} situation is not found"));
        }
    }
    if recipe.template.has_pois() && facts.iter().any(|f| f.pois.is_empty()) {
        return Err("a start lane sees no point of interest ahead".into());
    }
    let mut lane_situations: BTreeMap<String, Value> = BTreeMap::new();
    let mut present: Vec<&'static str> = Vec::new();
    for f in &facts {
        lane_situations.insert(f.lane.to_string(), json!(f.labels()));
        for n in f.needs() {
            if !present.contains(&n.as_str()) {
                present.push(n.as_str());
            }
        }
    }
    present.sort();
    let mut tags: BTreeMap<String, Value> = BTreeMap::new();
    tags.insert("density".into(), json!(recipe.density.as_str()));
    tags.insert("lane_count".into(), json!(lay.lanes));
    tags.insert(
        "road".into(),
        json!(if lay.curvature.is_straight() {
            "straight"
        } else {
            "curved"
        }),
    );
    tags.insert("situations".into(), json!(present));
    scenario.metadata.insert(
        "lane_situations".into(),
        serde_json::to_value(lane_situations).expect("json"),
    );
    scenario
        .metadata
        .insert("tags".into(), serde_json::to_value(tags).expect("json"));
    Ok(scenario)
}

/// The density tag of a generated scenario (`metadata.tags.density`).
pub fn density_tag(scenario: &Scenario) -> Option<&str> {
    scenario.metadata.get("tags")?.get("density")?.as_str()
}

/// The road-shape tag of a generated scenario (`metadata.tags.road`).
pub fn road_tag(scenario: &Scenario) -> Option<&str> {
    scenario.metadata.get("tags")?.get("road")?.as_str()
}
