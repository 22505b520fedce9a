//! Hand-built scenes for the dataset's closed-loop unit tests: a straight
//! 3-lane road with constant-speed cars.

use point_sim::lane_graph::straight_road;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, DT, EgoSpec, EgoState, LaneGraph, MapSpec,
    PointOfInterest, Pose, Recording, Scenario, VehicleParams,
};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Lane width (m).
pub(crate) const WIDTH: f64 = 3.5;

/// A car of 4.5 m × 1.8 m in lane `lane` (centre y = lane · 3.5 m),
/// box centre at `x`, driving at constant `v` for its whole log.
pub(crate) fn car(id: u32, lane: usize, x: f64, v: f64, duration: f64) -> AgentSpec {
    let n = (duration / DT).round() as usize + 1;
    AgentSpec {
        id,
        kind: AgentKind::Vehicle,
        length: 4.5,
        width: 1.8,
        policy: AgentPolicy::LogThenIdm,
        idm: None,
        recording: Recording {
            start_step: 0,
            states: (0..n)
                .map(|k| AgentState {
                    pose: Pose::new(x + v * k as f64 * DT, lane as f64 * WIDTH, 0.0),
                    v,
                })
                .collect(),
        },
    }
}

/// A straight 3-lane road 3 km long with limit `limit`, the ego's rear
/// axle at x = 50 m in lane `lane` at speed `v`.
pub(crate) fn scenario(
    limit: f64,
    lane: usize,
    v: f64,
    agents: Vec<AgentSpec>,
    pois: Vec<PointOfInterest>,
    duration: f64,
) -> (Arc<Scenario>, Arc<LaneGraph>) {
    let map: MapSpec = straight_road(3, WIDTH, 3000.0, limit);
    let s = Scenario {
        version: FORMAT_VERSION,
        name: "neutral-test".into(),
        map: map.clone(),
        ego: EgoSpec {
            initial: EgoState::at(Pose::new(50.0, lane as f64 * WIDTH, 0.0), v),
            vehicle: VehicleParams::default(),
        },
        agents,
        expert: None,
        route: vec![],
        duration,
        pois,
        stop_lines: vec![],
        traffic_lights: vec![],
        metadata: BTreeMap::new(),
    };
    s.validate().unwrap();
    (Arc::new(s), Arc::new(LaneGraph::new(map).unwrap()))
}

/// An expert log for the ego of `scenario`: its lane at constant speed.
pub(crate) fn constant_expert(scenario: &Scenario) -> Vec<AgentState> {
    let e = scenario.ego.initial;
    let n = (scenario.duration / DT).round() as usize;
    (0..=n)
        .map(|k| AgentState {
            pose: e.pose.advanced(e.v * k as f64 * DT),
            v: e.v,
        })
        .collect()
}
