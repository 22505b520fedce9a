//! Shared closed-loop harness of the MPC planner tests: scenes built in
//! code, then planner → LQR tracker → `Simulation::step`, re-planning every
//! tick with a fresh scene graph. Every plan is checked for the contract
//! (N·M + 1 = 41 samples 0.1 s apart from the current time, finite, v ≥ 0) as it is
//! produced.

#![allow(dead_code)]

use point_controller::{LqrConfig, LqrTracker};
use point_planners::{
    Plan, PlannerCommand, PlannerConfig, PlannerStack, PlannerStatus, PlanningInput,
};
use point_sim::lane_graph::MapSpec;
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, DT, EgoSpec, EgoState, LaneGraph, LaneId,
    Observation, Pose, Recording, Scenario, SceneGraph, Simulation, TrafficMode, Vec2,
    VehicleParams,
};
use std::collections::BTreeMap;
use std::sync::Arc;

/// The Pacifica.
pub const EGO: VehicleParams = VehicleParams::PACIFICA;

/// A scenario on `map` with the ego at `ego` and the given agents.
pub fn scenario(map: MapSpec, ego: EgoState, agents: Vec<AgentSpec>, duration: f64) -> Scenario {
    Scenario {
        version: FORMAT_VERSION,
        name: "mpc_test".into(),
        map,
        ego: EgoSpec {
            initial: ego,
            vehicle: EGO,
        },
        agents,
        expert: None,
        route: vec![],
        duration,
        pois: vec![],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: BTreeMap::new(),
    }
}

/// An arc polyline of radius `r` (positive = left turn) and length `len`
/// from `start` heading `heading`, 1 m segments.
pub fn arc(start: Vec2, heading: f64, r: f64, len: f64) -> Vec<Vec2> {
    let n = len.round() as usize;
    (0..=n)
        .map(|k| {
            let s = k as f64 * len / n as f64;
            let phi = s / r;
            // Centre of the circle is to the left (r > 0) of the start.
            let left = Vec2::new(-heading.sin(), heading.cos());
            let fwd = Vec2::new(heading.cos(), heading.sin());
            start + fwd * (r * phi.sin()) + left * (r * (1.0 - phi.cos()))
        })
        .collect()
}

/// A car replaying constant speed `v` along the centerline of `lane` from
/// arc length `s0` (box centre), for `steps` + 1 states.
pub fn cruising_car(
    id: u32,
    map: &LaneGraph,
    lane: LaneId,
    s0: f64,
    v: f64,
    steps: usize,
) -> AgentSpec {
    scripted_car(id, map, lane, steps, |t| (s0 + v * t, v))
}

/// A car replaying `(s(t), v(t))` along the centerline of `lane`.
pub fn scripted_car(
    id: u32,
    map: &LaneGraph,
    lane: LaneId,
    steps: usize,
    motion: impl Fn(f64) -> (f64, f64),
) -> AgentSpec {
    let line: &Polyline = &map.lane(lane).centerline;
    let states = (0..=steps)
        .map(|k| {
            let (s, v) = motion(k as f64 * DT);
            let pose = line.pose_at(s);
            AgentState {
                pose: Pose::new(pose.x, pose.y, pose.heading),
                v,
            }
        })
        .collect();
    AgentSpec {
        id,
        kind: AgentKind::Vehicle,
        length: 4.8,
        width: 1.9,
        policy: AgentPolicy::LogReplay,
        idm: None,
        recording: Recording {
            start_step: 0,
            states,
        },
    }
}

/// One closed-loop tick as logged.
#[derive(Debug, Clone)]
pub struct Tick {
    /// Time of the observation the plan was made from (s).
    pub t: f64,
    /// The observation.
    pub obs: Observation,
    /// The scene graph.
    pub scene: SceneGraph,
    /// The plan.
    pub plan: Plan,
}

impl Tick {
    /// The status.
    pub fn status(&self) -> PlannerStatus {
        self.plan.status
    }
}

/// The ego's lateral acceleration v²·tanδ/L (m/s²).
pub fn lateral_accel(ego: &EgoState) -> f64 {
    ego.v * ego.v * ego.steer.tan() / EGO.wheelbase
}

/// Box-centre lateral offset from the centerline of `lane` (m).
pub fn centre_offset(map: &LaneGraph, lane: LaneId, ego: &EgoState) -> f64 {
    map.lane(lane).to_frenet(&ego.center(&EGO)).d
}

/// Checks the planner contract on one plan.
pub fn check_plan(plan: &Plan, now: f64, limit: f64) {
    let pts = &plan.trajectory.points;
    let cfg = PlannerConfig::default();
    let horizon = cfg.steps * cfg.substeps;
    assert_eq!(pts.len(), horizon + 1, "trajectory length at t = {now}");
    assert!(
        (pts[0].t - now).abs() < 1e-9,
        "starts at {} not {now}",
        pts[0].t
    );
    assert!(plan.trajectory.duration() >= 4.0 - 1e-9);
    for w in pts.windows(2) {
        assert!((w[1].t - w[0].t - DT).abs() < 1e-9, "0.1 s spacing");
    }
    for p in pts {
        assert!(
            p.pose.x.is_finite() && p.pose.y.is_finite() && p.pose.heading.is_finite(),
            "finite pose"
        );
        assert!(p.curvature.is_finite() && p.a.is_finite());
        assert!(p.v >= 0.0, "planned speed {} < 0 at t = {now}", p.v);
        assert!(
            p.v <= limit + 0.05,
            "planned speed {} over the limit {limit}",
            p.v
        );
    }
}

/// Runs `steps` ticks: plan with `command(tick index, obs, scene)`, track,
/// step. Returns the log and the simulator.
pub fn drive(
    scenario: Scenario,
    steps: usize,
    command: impl FnMut(usize, &Observation, &SceneGraph) -> PlannerCommand,
) -> (Vec<Tick>, Simulation) {
    drive_with(PlannerConfig::default(), scenario, steps, command)
}

/// [`drive`] with a given planner configuration.
pub fn drive_with(
    config: PlannerConfig,
    scenario: Scenario,
    steps: usize,
    mut command: impl FnMut(usize, &Observation, &SceneGraph) -> PlannerCommand,
) -> (Vec<Tick>, Simulation) {
    let scenario = Arc::new(scenario);
    let map = Arc::new(scenario.build_map().expect("valid test map"));
    let limit = map
        .lanes()
        .iter()
        .map(|l| l.speed_limit)
        .fold(0.0, f64::max);
    let mut sim = Simulation::new(
        Arc::clone(&scenario),
        Arc::clone(&map),
        TrafficMode::AsRecorded,
    );
    let mut stack = PlannerStack::try_new(config).expect("valid config");
    let tracker = LqrTracker::new(LqrConfig::nuplan());
    let mut log = Vec::with_capacity(steps);
    for i in 0..steps {
        let obs = sim.latest().clone();
        let scene = SceneGraph::build(&map, &EGO, &obs, &scenario.pois);
        let cmd = command(i, &obs, &scene);
        let input = PlanningInput {
            map: &map,
            vehicle: &EGO,
            observation: &obs,
            scene: &scene,
            route: &scenario.route,
            expert: None,
        };
        let plan = stack.plan(&cmd, &input);
        check_plan(&plan, obs.time, limit);
        assert!(
            plan.info.qp_failures.is_empty(),
            "QP failures at t = {}: {:?}",
            obs.time,
            plan.info.qp_failures
        );
        let u = tracker.track(&obs.ego, obs.time, &plan.trajectory, &EGO);
        sim.step(u);
        log.push(Tick {
            t: obs.time,
            obs,
            scene,
            plan,
        });
    }
    (log, sim)
}

/// Smallest distance between the ego's box and any agent's box over the
/// simulator's history (m; 0 on overlap).
pub fn min_clearance(sim: &Simulation) -> f64 {
    sim.history()
        .observations
        .iter()
        .flat_map(|o| {
            let ego = o.ego.bounding_box(&EGO);
            o.agents
                .iter()
                .map(move |a| ego.distance(&a.bounding_box()))
                .collect::<Vec<_>>()
        })
        .fold(f64::INFINITY, f64::min)
}
