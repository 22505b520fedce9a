//! Demo rollout: a simple lane-following ego drives 20 s through a gently
//! curved three-lane road with 20 IDM agents, then the run is scored with
//! nuPlan's closed-loop metrics.
//!
//! Run with `cargo run -p point-sim --example rollout`.
//!
//! The ego's controller is written here on purpose, to show the interface a
//! planner stack uses: every tick it reads the [`SceneGraph`], steers by
//! pure pursuit along its lane's centerline and sets its speed with a
//! proportional controller towards the speed limit, capped by a
//! time-headway rule behind the lead vehicle. The output is an
//! [`EgoCommand`] (acceleration, steering rate).

use point_sim::lane_graph::road_from_reference;
use point_sim::metrics::evaluate;
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, EgoCommand, EgoSpec, EgoState, LaneGraph,
    LaneId, LaneSlot, PointOfInterest, Recording, Scenario, ScenarioError, SceneGraph, Side,
    Simulation, TrafficMode, Vec2, VehicleParams,
};
use std::collections::BTreeMap;

/// Lanes across the road, their width (m) and speed limit (m/s).
const LANES: usize = 3;
const LANE_WIDTH: f64 = 3.7;
const SPEED_LIMIT: f64 = 15.0;
/// Length of the road (m) and of the run (s).
const ROAD_LENGTH: f64 = 900.0;
const DURATION: f64 = 20.0;
/// Where the ego starts along the middle lane (m) and how fast (m/s).
const EGO_START_S: f64 = 80.0;
const EGO_START_V: f64 = 10.0;

/// The rightmost lane's centerline: an S-bend whose heading swings by
/// ±0.2 rad (curvature at most 0.2·2π/600 ≈ 1/477 m⁻¹), sampled every 5 m.
fn reference_line() -> Polyline {
    let ds = 5.0;
    let n = (ROAD_LENGTH / ds) as usize;
    let mut p = Vec2::new(0.0, 0.0);
    let mut points = vec![p];
    for k in 0..n {
        let s = (k as f64 + 0.5) * ds;
        let heading = 0.2 * (std::f64::consts::TAU * s / 600.0).sin();
        p += Vec2::new(heading.cos(), heading.sin()) * ds;
        points.push(p);
    }
    Polyline::new(points).expect("distinct samples")
}

/// The demo scenario: the road, 20 IDM agents in all three lanes (a few of
/// them slow, with their own target speed), an expert that cruises the
/// middle lane at 12 m/s, the middle lane as route and a pharmacy.
fn build_scenario() -> Scenario {
    let map = road_from_reference(&reference_line(), LANES, LANE_WIDTH, SPEED_LIMIT);
    let graph = LaneGraph::new(map.clone()).expect("a valid road");
    let mut agents = Vec::new();
    for k in 0..20u32 {
        let lane = k % LANES as u32;
        let mut s = 20.0 + 17.0 * k as f64 + 4.0 * lane as f64;
        if lane == 1 && (s - EGO_START_S).abs() < 15.0 {
            s += 25.0; // keep the ego's spot free
        }
        let pose = graph.lane(LaneId(lane)).centerline.pose_at(s);
        let slow = k % 7 == 3;
        let truck = k % 5 == 4;
        agents.push(AgentSpec {
            id: 100 + k,
            kind: if truck {
                AgentKind::Truck
            } else {
                AgentKind::Vehicle
            },
            length: if truck { 9.0 } else { 4.7 },
            width: if truck { 2.5 } else { 1.9 },
            policy: AgentPolicy::Idm,
            idm: slow.then_some(point_sim::idm::IdmParams {
                target_speed: Some(9.0),
                ..point_sim::idm::IdmParams::NUPLAN_AGENT
            }),
            recording: Recording {
                start_step: 0,
                states: vec![AgentState {
                    pose,
                    v: 8.0 + (k % 4) as f64,
                }],
            },
        });
    }
    let middle = graph.lane(LaneId(1));
    let ego_pose = middle.centerline.pose_at(EGO_START_S);
    let steps = (DURATION / point_sim::DT).round() as usize;
    let expert = (0..=steps)
        .map(|k| AgentState {
            pose: middle
                .centerline
                .pose_at(EGO_START_S + 12.0 * k as f64 * point_sim::DT),
            v: 12.0,
        })
        .collect();
    let mut metadata = BTreeMap::new();
    metadata.insert("source".into(), "examples/rollout.rs".into());
    Scenario {
        version: FORMAT_VERSION,
        name: "demo-three-lane-s-bend".into(),
        map,
        ego: EgoSpec {
            initial: EgoState::at(ego_pose, EGO_START_V),
            vehicle: VehicleParams::PACIFICA,
        },
        agents,
        expert: Some(expert),
        route: vec![LaneId(1)],
        duration: DURATION,
        pois: vec![PointOfInterest {
            name: "pharmacy".into(),
            lane: LaneId(0),
            s: 320.0,
        }],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata,
    }
}

/// Pure pursuit along the current lane plus a P speed controller.
struct LaneFollower {
    /// Look-ahead time (s) and minimum look-ahead distance (m).
    lookahead_time: f64,
    min_lookahead: f64,
    /// Steering-rate gain (1/s) and limit (rad/s).
    steer_gain: f64,
    max_steer_rate: f64,
    /// Speed gain (1/s) and acceleration limits (m/s²).
    speed_gain: f64,
    max_accel: f64,
    max_brake: f64,
    /// Time headway (s) and standstill gap (m) behind the lead.
    headway: f64,
    standstill_gap: f64,
}

impl LaneFollower {
    fn command(
        &self,
        map: &LaneGraph,
        vehicle: &VehicleParams,
        ego: &EgoState,
        scene: &SceneGraph,
    ) -> EgoCommand {
        let Some(lane) = scene.current.as_ref() else {
            // Off the map: stop straight.
            return EgoCommand {
                accel: -self.max_brake.min(ego.v / 0.5),
                steer_rate: -ego.steer / 0.3,
            };
        };
        let line = &map.lane(lane.lane).centerline;
        // Pure pursuit from the rear axle to a point `ld` further along.
        let ld = (self.lookahead_time * ego.v).max(self.min_lookahead);
        let s = line.project(ego.pose.position()).s;
        let target = line.point_at(s + ld);
        let to_target = target - ego.pose.position();
        let alpha = to_target.y.atan2(to_target.x) - ego.pose.heading;
        let desired_steer = (2.0 * vehicle.wheelbase * alpha.sin() / to_target.norm()).atan();
        let steer_rate = (self.steer_gain * (desired_steer - ego.steer))
            .clamp(-self.max_steer_rate, self.max_steer_rate);
        // Speed: the limit, or less when closing up on the lead.
        let mut v_ref = scene.speed_limit;
        if let Some(lead) = scene.vehicle(LaneSlot::Current, Side::Front) {
            v_ref = v_ref.min(((lead.gap - self.standstill_gap) / self.headway).max(0.0));
        }
        let accel = (self.speed_gain * (v_ref - ego.v)).clamp(-self.max_brake, self.max_accel);
        EgoCommand { accel, steer_rate }
    }
}

fn main() -> Result<(), ScenarioError> {
    let scenario = build_scenario();
    let pois = scenario.pois.clone();
    let expert = scenario.expert.clone();
    let route = scenario.route.clone();
    let vehicle = scenario.ego.vehicle;
    let mut sim = Simulation::from_scenario(scenario, TrafficMode::AsRecorded)?;
    let map = sim.map().clone();
    let controller = LaneFollower {
        lookahead_time: 1.0,
        min_lookahead: 8.0,
        steer_gain: 5.0,
        max_steer_rate: 0.5,
        speed_gain: 0.8,
        max_accel: 1.5,
        max_brake: 4.0,
        headway: 1.5,
        standstill_gap: 4.0,
    };

    println!(
        "point-sim demo: {} lanes × {ROAD_LENGTH} m S-bend, {} IDM agents, {DURATION} s",
        LANES,
        sim.latest().agents.len()
    );
    let start_pharmacy = SceneGraph::build(&map, &vehicle, sim.latest(), &pois)
        .dist_to("pharmacy")
        .unwrap_or(f64::NAN);
    let mut distance = 0.0;
    let mut min_lead_gap = f64::INFINITY;
    let mut lanes_seen = Vec::new();
    while !sim.is_done() {
        let scene = SceneGraph::build(&map, &vehicle, sim.latest(), &pois);
        if let Some(i) = scene.lane_index()
            && lanes_seen.last() != Some(&i)
        {
            lanes_seen.push(i);
        }
        min_lead_gap = min_lead_gap.min(scene.gap(LaneSlot::Current, Side::Front));
        let before = sim.ego().pose.position();
        let cmd = controller.command(&map, &vehicle, sim.ego(), &scene);
        sim.step(cmd);
        distance += (sim.ego().pose.position() - before).norm();
        if sim.step_index() % 50 == 0 {
            let e = sim.ego();
            println!(
                "  t = {:4.1} s  x = {:6.1} m  y = {:5.1} m  v = {:5.2} m/s  d = {:+.2} m  lead gap = {:6.1} m",
                sim.time(),
                e.pose.x,
                e.pose.y,
                e.v,
                scene.ego.frenet.d,
                scene.gap(LaneSlot::Current, Side::Front),
            );
        }
    }
    let last = SceneGraph::build(&map, &vehicle, sim.latest(), &pois);
    let history = sim.into_history();
    let speeds: Vec<f64> = history.observations.iter().map(|o| o.ego.v).collect();
    let mean_speed = speeds.iter().sum::<f64>() / speeds.len() as f64;
    println!("rollout summary");
    println!("  distance driven     {distance:8.1} m");
    println!("  mean speed          {mean_speed:8.2} m/s");
    println!(
        "  final speed         {:8.2} m/s",
        speeds.last().copied().unwrap_or(0.0)
    );
    println!(
        "  lane (0 = right)    {} of {} (lanes visited: {lanes_seen:?})",
        last.lane_index()
            .map_or("off map".to_string(), |i| i.to_string()),
        last.lane_count
    );
    println!("  final lateral off.  {:+8.2} m", last.ego.frenet.d);
    println!("  closest lead gap    {min_lead_gap:8.1} m");
    println!(
        "  pharmacy            {start_pharmacy:8.1} m ahead at the start, {:.1} m now",
        last.dist_to("pharmacy").unwrap_or(f64::NAN)
    );

    let report = evaluate(&history, &map, expert.as_deref(), &route);
    let s = &report.scores;
    let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3}"));
    println!(
        "nuPlan closed-loop metrics ({} steps, {:.1} s)",
        report.steps, report.duration
    );
    println!(
        "  no_ego_at_fault_collisions      {:.3}",
        s.no_ego_at_fault_collisions
    );
    println!(
        "  drivable_area_compliance        {:.3}",
        s.drivable_area_compliance
    );
    println!(
        "  driving_direction_compliance    {:.3}",
        s.driving_direction_compliance
    );
    println!(
        "  ego_is_making_progress          {}",
        opt(s.ego_is_making_progress)
    );
    println!(
        "  ego_progress_along_expert_route {}",
        opt(s.ego_progress_along_expert_route)
    );
    println!(
        "  time_to_collision_within_bound  {:.3}",
        s.time_to_collision_within_bound
    );
    println!(
        "  speed_limit_compliance          {:.3}",
        s.speed_limit_compliance
    );
    println!(
        "  ego_is_comfortable              {:.3}",
        s.ego_is_comfortable
    );
    if let Some(p) = &report.progress {
        println!(
            "  progress: ego {:.1} m vs expert {:.1} m",
            p.ego_progress, p.expert_progress
        );
    }
    println!(
        "  collisions: {} ({} at fault)",
        report.no_ego_at_fault_collisions.events.len(),
        report.at_fault_collisions().count()
    );
    println!("  closed-loop score               {:.3}", report.score);
    Ok(())
}
