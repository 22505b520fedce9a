//! The single-planner ablation: one MPC planner with a fixed command for
//! the whole scenario.

use point_controller::{LqrConfig, LqrTracker};
use point_planners::baselines::SinglePlanner;
use point_planners::closed_loop;
use point_planners::{EgoPlanner, PlannerCommand, PlannerConfig, PlannerStatus};
use point_sim::lane_graph::straight_road;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    EgoSpec, EgoState, History, Pose, Scenario, Simulation, TrafficMode, VehicleParams,
};
use std::collections::BTreeMap;
use std::sync::Arc;

fn drive(command: PlannerCommand) -> (History, closed_loop::RunLog) {
    let sc = Scenario {
        version: FORMAT_VERSION,
        name: "single".into(),
        map: straight_road(3, 3.5, 800.0, 15.0),
        ego: EgoSpec {
            initial: EgoState::at(Pose::new(20.0, 0.0, 0.0), 12.0),
            vehicle: VehicleParams::PACIFICA,
        },
        agents: vec![],
        expert: None,
        route: vec![],
        duration: 15.0,
        pois: vec![],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: BTreeMap::new(),
    };
    let map = Arc::new(sc.build_map().unwrap());
    let mut sim = Simulation::new(Arc::new(sc), map, TrafficMode::AsRecorded);
    let tracker = LqrTracker::new(LqrConfig::nuplan());
    let mut planner = SinglePlanner::new(command, PlannerConfig::default());
    let log = closed_loop::run(&mut sim, &mut planner, None, &tracker);
    assert_eq!(log.planner, planner.name());
    (sim.into_history(), log)
}

#[test]
fn always_change_left_ends_one_lane_to_the_left() {
    let (h, log) = drive(PlannerCommand::ChangeLeft { target_speed: None });
    assert_eq!(log.planner, "single_change_left");
    let last = h.observations.last().unwrap();
    // Lane 1's centerline is at y = 3.5; the command repeats, but there is
    // only one change per episode.
    assert!((last.ego.pose.y - 3.5).abs() < 0.3, "{}", last.ego.pose.y);
    assert_eq!(log.ticks.last().unwrap().status, PlannerStatus::Done);
    // The speed limit of 15 m/s holds throughout.
    assert!(h.observations.iter().all(|o| o.ego.v <= 15.0 + 0.1));
}

#[test]
fn always_keep_lane_stays_on_the_centerline() {
    let (h, log) = drive(PlannerCommand::KEEP_LANE);
    assert_eq!(log.planner, "single_keep_lane");
    assert!(h.observations.iter().all(|o| o.ego.pose.y.abs() < 0.1));
    let last = h.observations.last().unwrap();
    assert!((last.ego.v - 15.0).abs() < 0.5, "{}", last.ego.v);
}
