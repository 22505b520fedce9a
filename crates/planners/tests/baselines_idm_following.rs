//! The IDM planner on a single lane behind a car at 8 m/s: it settles at
//! IDM's equilibrium gap, (s0 + vT)/√(1 − (v/v0)^δ).

use point_controller::{LqrConfig, LqrTracker};
use point_planners::baselines::{IdmPlanner, IdmPlannerConfig};
use point_planners::closed_loop;
use point_sim::lane_graph::straight_road;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, DT, EgoSpec, EgoState, Pose, Recording,
    Scenario, Simulation, TrafficMode, VehicleParams,
};
use std::collections::BTreeMap;
use std::sync::Arc;

#[test]
fn idm_planner_settles_at_the_equilibrium_gap() {
    let veh = VehicleParams::PACIFICA;
    let (v_lead, limit, duration) = (8.0, 20.0, 60.0);
    let front = 20.0 + veh.rear_axle_to_center + veh.length / 2.0;
    let x0 = front + 40.0 + 2.4;
    let n = (duration / DT) as usize;
    let states = (0..=n)
        .map(|k| AgentState {
            pose: Pose::new(x0 + v_lead * k as f64 * DT, 0.0, 0.0),
            v: v_lead,
        })
        .collect();
    let sc = Scenario {
        version: FORMAT_VERSION,
        name: "follow".into(),
        map: straight_road(1, 3.5, 1200.0, limit),
        ego: EgoSpec {
            initial: EgoState::at(Pose::new(20.0, 0.0, 0.0), 15.0),
            vehicle: veh,
        },
        agents: vec![AgentSpec {
            id: 1,
            kind: AgentKind::Vehicle,
            length: 4.8,
            width: 2.0,
            policy: AgentPolicy::LogReplay,
            idm: None,
            recording: Recording {
                start_step: 0,
                states,
            },
        }],
        expert: None,
        route: vec![],
        duration,
        pois: vec![],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: BTreeMap::new(),
    };
    let map = Arc::new(sc.build_map().unwrap());
    let mut sim = Simulation::new(Arc::new(sc), map, TrafficMode::AsRecorded);
    let tracker = LqrTracker::new(LqrConfig::nuplan());
    let mut planner = IdmPlanner::new(IdmPlannerConfig::default());
    closed_loop::run(&mut sim, &mut planner, None, &tracker);
    let h = sim.into_history();
    let last = h.observations.last().unwrap();
    let lead = &last.agents[0];
    let gap = lead.pose.x
        - lead.length / 2.0
        - (last.ego.pose.x + veh.rear_axle_to_center + veh.length / 2.0);
    // s* = 1 + 1.5 · 8 = 13 m; with δ = 4 and v0 = 20: 13/√(1 − 0.4⁴) = 13.17 m.
    let expected = 13.0 / (1.0 - (v_lead / limit).powi(4)).sqrt();
    println!(
        "idm following: gap {gap:.3} m (expected {expected:.3}), speed {:.3}",
        last.ego.v
    );
    assert!((gap - expected).abs() < 0.3, "gap {gap} vs {expected}");
    assert!((last.ego.v - v_lead).abs() < 0.05, "{}", last.ego.v);
    // It never gets closer than the standstill gap.
    let min_gap = h
        .observations
        .iter()
        .map(|o| {
            let a = &o.agents[0];
            a.pose.x - a.length / 2.0 - (o.ego.pose.x + veh.rear_axle_to_center + veh.length / 2.0)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(min_gap > 1.0, "{min_gap}");
}
