//! A parsed CommonRoad file ([`RawFile`]) as a native [`Scenario`].
//!
//! - **Lanes.** Each lanelet becomes the lane with the same id. Its
//!   centerline is commonroad-io's `center_vertices` (the bounds' midpoints,
//!   consecutive duplicates dropped), its boundaries are the bounds, and its
//!   nominal width is the mean distance between paired bound points.
//!   `adjacentLeft`/`adjacentRight` with `drivingDir="same"` become the
//!   `left`/`right` neighbours, an opposite `adjacentLeft` becomes
//!   `left_opposite` (an opposite `adjacentRight` is dropped: point drives
//!   on the right). Links are made symmetric where the file states only one
//!   side; a link that contradicts the other lane's is dropped, and
//!   `metadata.commonroad_dropped_links` counts them. Links to lanelets the
//!   file does not have are dropped too.
//! - **Intersections.** The lanelets inside an intersection (the successors
//!   of its incomings) become connectors, and their polygons the map's
//!   intersection areas.
//! - **Stitching** (with [`crate::Options::stitch`]): lanelets that
//!   continue one another one to one become one lane ([`crate::stitch`]);
//!   lights and stop lines move onto the joined lanes.
//! - **Lane drops.** A lane without successors beside a same-direction
//!   neighbour that goes on (has successors, or runs on more than
//!   [`DROP_RUN_ON`] past its end) merges into it (`merges_into`; the left
//!   neighbour first). Lanes that end together end at the map's edge.
//! - **Speed limits.** 2018b's `<speedLimit>`; in 2020a the lowest
//!   speed-limit sign the lanelet references, else the nearest sign up its
//!   predecessors. A lane with neither gets [`crate::speed_limit`]'s default
//!   for the road type: the scenario tags (`interstate`, `highway`,
//!   `urban`, `rural`) first, then the lanelet types, then
//!   [`crate::Options::road_type`], else unknown (the urban default).
//! - **Traffic lights** are carried as data: one light per (light, lanelet
//!   it controls), at the lanelet's stop line or end, with the cycle
//!   unrolled per 0.1 s step: the state at time step `k` is the cycle
//!   element at `(k − timeOffset) mod cycle length`; `redYellow` counts as
//!   red and an inactive light as unknown.
//! - **Agents.** Dynamic obstacles become agents with their recorded
//!   states resampled to 0.1 s, their shape's box (else the kind's nominal
//!   box) and their kind ([`crate::kinds::commonroad_kind`]). A state
//!   without orientation takes the direction of motion, one without
//!   velocity the finite-difference speed. Static obstacles become
//!   `static_object`s held at their first state for the whole scenario.
//! - **Ego.** The first planning problem's initial state, whose position
//!   CommonRoad gives for the vehicle's centre, moved back to the
//!   Pacifica's rear axle; no expert. Or, with [`EgoChoice::Agent`], a
//!   recorded vehicle present at step 0: it is removed from the agents and
//!   its log (moved to the rear axle) becomes the expert.

use super::parse::{RawFile, RawObstacle, RawState};
use crate::recording::{Sample, resample};
use crate::{EgoChoice, ImportError, Options, kinds, speed_limit};
use point_sim::lane_graph::{Boundaries, LaneKind};
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, DT, EgoSpec, EgoState, Lane, LaneId, MapSpec,
    Pose, Recording, Scenario, SignalState, StopLine, TrafficLight, Vec2, VehicleParams,
};
use std::collections::{BTreeMap, HashMap};

/// Converts `raw` (read from `path`) with `opts`.
pub fn convert(raw: &RawFile, path: &str, opts: &Options) -> Result<Scenario, ImportError> {
    let (lanes, dropped_links) = lanes(raw, path)?;
    // The lanelets as lanes, before any stitching: lights and stop lines
    // are placed on them first.
    let lanelets = lanes.clone();
    let limits = speed_limits(raw);
    let road_type = road_type(raw, opts);
    let mut defaulted = 0;
    let mut lanes = lanes;
    for lane in &mut lanes {
        match limits.get(&u64::from(lane.id.0)) {
            Some(&v) => lane.speed_limit = v,
            None => {
                lane.speed_limit = speed_limit::default_for(&road_type);
                defaulted += 1;
            }
        }
    }
    let inside: Vec<u64> = raw
        .intersections
        .iter()
        .flat_map(|i| i.inside.iter().copied())
        .collect();
    for lane in &mut lanes {
        if inside.contains(&u64::from(lane.id.0)) {
            lane.kind = LaneKind::Connector;
        }
    }
    let intersections: Vec<point_sim::Polygon> = lanes
        .iter()
        .filter(|l| l.kind == LaneKind::Connector)
        .map(Lane::polygon)
        .collect();
    let lanelet_count = lanes.len();
    let mut spec = MapSpec {
        lanes,
        drivable_areas: vec![],
        intersections,
    };
    let stitched = opts.stitch.then(|| crate::stitch::stitch(&spec));
    if let Some(st) = &stitched {
        spec = st.map.clone();
    }
    mark_lane_drops(&mut spec.lanes);
    // Where a position on a lanelet lies on the map's lanes.
    let locate = |lane: LaneId, s: f64| match &stitched {
        Some(st) => st.locate(lane, s),
        None => Some((lane, s)),
    };

    // The recorded window: the last state of any obstacle.
    let last_step = raw
        .obstacles
        .iter()
        .filter_map(|o| o.states.last())
        .map(|s| s.time_step)
        .max()
        .unwrap_or(0)
        .max(1);
    let recorded_duration = (last_step as f64 * raw.dt * 1e6).round() / 1e6;
    let duration = opts.duration.unwrap_or(recorded_duration);
    let steps = (duration / DT).round().max(1.0) as u32;

    let params = VehicleParams::PACIFICA;
    let mut agents = Vec::new();
    let mut ego = None;
    let mut expert = None;
    let mut ego_source = String::new();
    for o in &raw.obstacles {
        let is_ego = matches!(opts.ego, EgoChoice::Agent(id) if u64::from(id) == o.id);
        let agent = agent(o, raw.dt, steps, path, opts.agent_policy)?;
        if is_ego {
            let Some(agent) = agent.filter(|a| a.recording.start_step == 0) else {
                return Err(ImportError::invalid(
                    path,
                    format!("obstacle {}", o.id),
                    "the chosen ego is not recorded at step 0",
                ));
            };
            if o.role != "dynamic" || !agent.kind.is_vehicle() {
                return Err(ImportError::invalid(
                    path,
                    format!("obstacle {}", o.id),
                    format!("the chosen ego is a {} {}, not a vehicle", o.role, o.kind),
                ));
            }
            let log: Vec<AgentState> = agent
                .recording
                .states
                .iter()
                .map(|s| rear_axle(s, &params))
                .collect();
            ego = Some(EgoState::at(log[0].pose, log[0].v));
            expert = Some(log);
            ego_source = format!("agent {}", o.id);
        } else if let Some(a) = agent {
            agents.push(a);
        }
    }
    let ego = match (opts.ego, ego) {
        (_, Some(e)) => e,
        (EgoChoice::Agent(id), None) => {
            return Err(ImportError::invalid(
                path,
                format!("obstacle {id}"),
                "no such obstacle to take as the ego",
            ));
        }
        (EgoChoice::Native, None) => {
            let pp = raw.planning_problems.first().ok_or_else(|| {
                ImportError::invalid(
                    path,
                    "<planningProblem>",
                    "the file has no planning problem; choose a recorded vehicle as the ego",
                )
            })?;
            ego_source = format!("planning problem {}", pp.id);
            let centre = pose_of(&pp.initial, None);
            let rear = rear_axle(
                &AgentState {
                    pose: centre,
                    v: pp.initial.velocity.unwrap_or(0.0),
                },
                &params,
            );
            EgoState::at(rear.pose, rear.v)
        }
    };

    let traffic_lights = traffic_lights(raw, &lanelets, steps, &locate);
    let stop_lines = raw
        .lanelets
        .iter()
        .zip(&lanelets)
        .filter_map(|(l, lane)| {
            let pts = l.stop_line.as_ref()?;
            let (lane, s) = locate(lane.id, stop_s(lane, pts))?;
            Some(StopLine { lane, s })
        })
        .collect();

    let mut metadata = BTreeMap::new();
    let mut meta = |k: &str, v: serde_json::Value| {
        metadata.insert(k.to_string(), v);
    };
    meta(
        crate::META_SOURCE,
        format!("commonroad {}", raw.version).into(),
    );
    meta(crate::META_SOURCE_FILE, path.into());
    meta(crate::META_SOURCE_DT, raw.dt.into());
    meta(crate::META_EGO_SOURCE, ego_source.into());
    meta(
        crate::META_SPEED_LIMIT_SOURCE,
        if defaulted == 0 {
            "file".into()
        } else {
            format!(
                "default for road type `{road_type}` ({:.2} m/s) on {defaulted} of {lanelet_count} lanelets",
                speed_limit::default_for(&road_type),
            )
            .into()
        },
    );
    meta(crate::META_ATTRIBUTION, raw.attribution.clone().into());
    meta(crate::META_RECORDED_DURATION, recorded_duration.into());
    meta("benchmark_id", raw.benchmark_id.clone().into());
    meta("commonroad_dropped_links", dropped_links.into());
    meta("road_type", road_type.into());
    if stitched.is_some() {
        meta(
            "stitched",
            format!("{lanelet_count} lanelets into {} lanes", spec.lanes.len()).into(),
        );
    }

    let scenario = Scenario {
        version: FORMAT_VERSION,
        name: if raw.benchmark_id.is_empty() {
            "commonroad".into()
        } else {
            raw.benchmark_id.clone()
        },
        map: spec,
        ego: EgoSpec {
            initial: ego,
            vehicle: params,
        },
        agents,
        expert,
        route: vec![],
        duration,
        pois: vec![],
        traffic_lights,
        stop_lines,
        metadata,
    };
    scenario
        .validate()
        .map_err(|source| ImportError::Validation {
            path: path.to_string(),
            source,
        })?;
    Ok(scenario)
}

fn lane_id(id: u64, path: &str) -> Result<LaneId, ImportError> {
    u32::try_from(id)
        .map(LaneId)
        .map_err(|_| ImportError::invalid(path, format!("lanelet {id}"), "id does not fit 32 bits"))
}

fn dedup(points: &[[f64; 2]]) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::with_capacity(points.len());
    for p in points {
        let v = Vec2::new(p[0], p[1]);
        if out.last().is_none_or(|q| (v - q).norm() > 1e-9) {
            out.push(v);
        }
    }
    out
}

fn polyline(points: &[[f64; 2]], path: &str, at: String) -> Result<Polyline, ImportError> {
    Polyline::new(dedup(points)).map_err(|e| ImportError::invalid(path, at, e.to_string()))
}

/// The lanes with their links (speed limits filled in later), and how many
/// links were dropped.
fn lanes(raw: &RawFile, path: &str) -> Result<(Vec<Lane>, usize), ImportError> {
    let ids: std::collections::HashSet<u64> = raw.lanelets.iter().map(|l| l.id).collect();
    let mut dropped = 0;
    let mut lanes = Vec::with_capacity(raw.lanelets.len());
    let known = |id: u64, dropped: &mut usize| -> Option<LaneId> {
        if ids.contains(&id) {
            u32::try_from(id).ok().map(LaneId)
        } else {
            *dropped += 1;
            None
        }
    };
    for l in &raw.lanelets {
        let id = lane_id(l.id, path)?;
        let centerline = polyline(&l.center, path, format!("lanelet {}: centre", l.id))?;
        let left = polyline(&l.left, path, format!("lanelet {}: leftBound", l.id))?;
        let right = polyline(&l.right, path, format!("lanelet {}: rightBound", l.id))?;
        let width = l
            .left
            .iter()
            .zip(&l.right)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .sum::<f64>()
            / l.left.len() as f64;
        if !(width.is_finite() && width > 0.05) {
            return Err(ImportError::invalid(
                path,
                format!("lanelet {}", l.id),
                format!("its bounds are {width:.3} m apart"),
            ));
        }
        let same = |adj: Option<(u64, bool)>, want_same: bool, dropped: &mut usize| {
            adj.filter(|&(_, s)| s == want_same)
                .and_then(|(r, _)| known(r, dropped))
        };
        lanes.push(Lane {
            id,
            kind: LaneKind::Lane,
            centerline,
            width,
            boundaries: Some(Boundaries { left, right }),
            speed_limit: speed_limit::URBAN,
            left: same(l.adjacent_left, true, &mut dropped),
            right: same(l.adjacent_right, true, &mut dropped),
            successors: l
                .successors
                .iter()
                .filter_map(|&s| known(s, &mut dropped))
                .collect(),
            predecessors: l
                .predecessors
                .iter()
                .filter_map(|&s| known(s, &mut dropped))
                .collect(),
            left_opposite: same(l.adjacent_left, false, &mut dropped),
            merges_into: None,
        });
    }
    let index: HashMap<LaneId, usize> = lanes.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    // Neighbours: symmetric, or dropped where they contradict.
    for i in 0..lanes.len() {
        for leftwards in [true, false] {
            let me = lanes[i].id;
            let link = if leftwards {
                lanes[i].left
            } else {
                lanes[i].right
            };
            let Some(other) = link else { continue };
            let j = index[&other];
            let back = if leftwards {
                &mut lanes[j].right
            } else {
                &mut lanes[j].left
            };
            match *back {
                None => *back = Some(me),
                Some(b) if b == me => {}
                Some(_) => {
                    dropped += 1;
                    if leftwards {
                        lanes[i].left = None;
                    } else {
                        lanes[i].right = None;
                    }
                }
            }
        }
    }
    // Successors and predecessors: each side implies the other.
    for i in 0..lanes.len() {
        let me = lanes[i].id;
        for s in lanes[i].successors.clone() {
            let p = &mut lanes[index[&s]].predecessors;
            if !p.contains(&me) {
                p.push(me);
            }
        }
        for s in lanes[i].predecessors.clone() {
            let p = &mut lanes[index[&s]].successors;
            if !p.contains(&me) {
                p.push(me);
            }
        }
    }
    Ok((lanes, dropped))
}

/// The road type that picks default speed limits.
fn road_type(raw: &RawFile, opts: &Options) -> String {
    for t in &raw.tags {
        match t.as_str() {
            "interstate" | "highway" => return "highway".into(),
            "urban" => return "urban".into(),
            "rural" => return "country".into(),
            _ => {}
        }
    }
    if let Some(t) = raw.lanelets.iter().flat_map(|l| l.types.first()).next() {
        return t.clone();
    }
    opts.road_type.clone().unwrap_or_else(|| "unknown".into())
}

/// Speed limits stated by the file, per lanelet id.
fn speed_limits(raw: &RawFile) -> HashMap<u64, f64> {
    let signs: HashMap<u64, f64> = raw.speed_signs.iter().copied().collect();
    let mut limits: HashMap<u64, f64> = HashMap::new();
    for l in &raw.lanelets {
        let from_signs = l
            .traffic_signs
            .iter()
            .filter_map(|s| signs.get(s).copied())
            .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.min(v))));
        if let Some(v) = l.speed_limit.or(from_signs).filter(|v| *v > 0.0) {
            limits.insert(l.id, v);
        }
    }
    // A sign holds down the road: inherit from predecessors, in file order,
    // until nothing changes.
    if !signs.is_empty() {
        loop {
            let mut changed = false;
            for l in &raw.lanelets {
                if limits.contains_key(&l.id) {
                    continue;
                }
                if let Some(v) = l.predecessors.iter().find_map(|p| limits.get(p).copied()) {
                    limits.insert(l.id, v);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
    }
    limits
}

/// The pose of a state; without orientation, the direction to `next`.
fn pose_of(s: &RawState, next: Option<&RawState>) -> Pose {
    let heading = s.orientation.unwrap_or_else(|| match next {
        Some(n) if (n.x - s.x).hypot(n.y - s.y) > 1e-6 => (n.y - s.y).atan2(n.x - s.x),
        _ => 0.0,
    });
    Pose::new(s.x, s.y, heading)
}

fn rear_axle(s: &AgentState, params: &VehicleParams) -> AgentState {
    AgentState {
        pose: s.pose.advanced(-params.rear_axle_to_center),
        v: s.v,
    }
}

/// The agent of obstacle `o`; `None` when none of its states falls on the
/// 0.1 s grid from step 0.
fn agent(
    o: &RawObstacle,
    dt: f64,
    steps: u32,
    path: &str,
    policy: AgentPolicy,
) -> Result<Option<AgentSpec>, ImportError> {
    let at = || format!("obstacle {}", o.id);
    let id = u32::try_from(o.id)
        .map_err(|_| ImportError::invalid(path, at(), "id does not fit 32 bits"))?;
    let is_static = o.role == "static";
    let kind = if is_static {
        AgentKind::StaticObject
    } else {
        kinds::commonroad_kind(&o.kind).ok_or_else(|| {
            ImportError::invalid(path, at(), format!("unknown obstacle type `{}`", o.kind))
        })?
    };
    let (nl, nw) = kinds::nominal_box(kind);
    let length = o.length.filter(|v| *v > 0.0).unwrap_or(nl);
    let width = o.width.filter(|v| *v > 0.0).unwrap_or(nw);
    let samples: Vec<Sample> = o
        .states
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let prev = k.checked_sub(1).map(|j| &o.states[j]);
            let next = o.states.get(k + 1);
            let v = s
                .velocity
                .unwrap_or_else(|| finite_difference(prev, s, next, dt));
            Sample {
                t: s.time_step as f64 * dt,
                state: AgentState {
                    pose: pose_of(s, next),
                    v,
                },
            }
        })
        .collect();
    let recording = if is_static {
        let first = samples[0].state;
        Some(Recording {
            start_step: 0,
            states: vec![AgentState { v: 0.0, ..first }; steps as usize + 1],
        })
    } else {
        resample(&samples, 0.0)
    };
    Ok(recording.map(|recording| AgentSpec {
        id,
        kind,
        length,
        width,
        policy: if is_static {
            AgentPolicy::LogReplay
        } else {
            policy
        },
        idm: None,
        recording,
    }))
}

fn finite_difference(
    prev: Option<&RawState>,
    s: &RawState,
    next: Option<&RawState>,
    dt: f64,
) -> f64 {
    let (a, b) = match (prev, next) {
        (Some(p), Some(n)) => (p, n),
        (None, Some(n)) => (s, n),
        (Some(p), None) => (p, s),
        (None, None) => return 0.0,
    };
    let steps = (b.time_step - a.time_step) as f64;
    (b.x - a.x).hypot(b.y - a.y) / (steps * dt)
}

/// Arc length on `lane` of the midpoint of a stop line (its end without
/// points).
fn stop_s(lane: &Lane, points: &[[f64; 2]]) -> f64 {
    if points.is_empty() {
        return lane.length();
    }
    let n = points.len() as f64;
    let mid = points
        .iter()
        .fold(Vec2::zeros(), |acc, p| acc + Vec2::new(p[0], p[1]))
        / n;
    lane.centerline.project(mid).s
}

fn traffic_lights(
    raw: &RawFile,
    lanelets: &[Lane],
    steps: u32,
    locate: &dyn Fn(LaneId, f64) -> Option<(LaneId, f64)>,
) -> Vec<TrafficLight> {
    let lights: HashMap<u64, &super::parse::RawTrafficLight> =
        raw.traffic_lights.iter().map(|l| (l.id, l)).collect();
    let mut out = Vec::new();
    for (l, lane) in raw.lanelets.iter().zip(lanelets) {
        for r in &l.traffic_lights {
            let Some(light) = lights.get(r) else { continue };
            let s = l
                .stop_line
                .as_deref()
                .map_or(lane.length(), |p| stop_s(lane, p));
            let Some((lane, s)) = locate(lane.id, s) else {
                continue;
            };
            let states = (0..=steps)
                .map(|k| signal_at(light, f64::from(k) * DT / raw.dt))
                .collect();
            out.push(TrafficLight {
                id: out.len() as u32,
                lane,
                s,
                states,
            });
        }
    }
    out
}

/// A lane without successors merges into a same-direction neighbour (the
/// left one first) that goes on: one with successors, or whose centerline
/// runs on more than [`DROP_RUN_ON`] past the lane's end. Lanes that all
/// end together (the edge of the map) merge into nothing.
fn mark_lane_drops(lanes: &mut [Lane]) {
    let index: HashMap<LaneId, usize> = lanes.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    for i in 0..lanes.len() {
        if !lanes[i].successors.is_empty() || lanes[i].kind == LaneKind::Connector {
            continue;
        }
        let end = *lanes[i]
            .centerline
            .points()
            .last()
            .expect("a polyline has points");
        let goes_on = |n: Option<LaneId>| {
            n.filter(|n| {
                let nl = &lanes[index[n]];
                !nl.successors.is_empty()
                    || nl.length() - nl.centerline.project(end).s > DROP_RUN_ON
            })
        };
        lanes[i].merges_into = goes_on(lanes[i].left).or(goes_on(lanes[i].right));
    }
}

/// How far a neighbour must run on past a lane's end for the lane to count
/// as dropped rather than ending at the map's edge (m).
pub const DROP_RUN_ON: f64 = 20.0;

/// The light's state at source time step `t` (fractional steps round down).
pub fn signal_at(light: &super::parse::RawTrafficLight, t: f64) -> SignalState {
    let total: u64 = light.cycle.iter().map(|c| c.1).sum();
    if !light.active || total == 0 {
        return SignalState::Unknown;
    }
    let mut m = (t.floor() as i64 - light.time_offset).rem_euclid(total as i64) as u64;
    for (colour, d) in &light.cycle {
        if m < *d {
            return match colour.as_str() {
                "green" => SignalState::Green,
                "yellow" => SignalState::Yellow,
                "red" | "redYellow" | "red_yellow" => SignalState::Red,
                _ => SignalState::Unknown,
            };
        }
        m -= d;
    }
    SignalState::Unknown
}
