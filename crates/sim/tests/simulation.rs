//! Closed-loop behaviour of the simulator: determinism, IDM traffic against
//! hand-integrated values, log replay, hand-over from log to IDM, the
//! traffic modes, lane topology and exits.

use point_sim::geometry::OrientedBox;
use point_sim::lane_graph::{LaneKind, road_from_reference, straight_road};
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, EgoCommand, EgoSpec, EgoState, History, Lane,
    LaneGraph, LaneId, MapSpec, Pose, Recording, Scenario, Simulation, TrafficMode, Vec2,
    VehicleParams,
};
use std::collections::BTreeMap;

const DT: f64 = 0.1;
const EGO: VehicleParams = VehicleParams::PACIFICA;

fn scenario(map: MapSpec, ego: EgoState, agents: Vec<AgentSpec>, duration: f64) -> Scenario {
    Scenario {
        version: FORMAT_VERSION,
        name: "test".into(),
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

fn agent(id: u32, policy: AgentPolicy, start_step: u32, states: Vec<AgentState>) -> AgentSpec {
    AgentSpec {
        id,
        kind: AgentKind::Vehicle,
        length: 4.5,
        width: 2.0,
        policy,
        idm: None,
        recording: Recording { start_step, states },
    }
}

fn st(x: f64, y: f64, heading: f64, v: f64) -> AgentState {
    AgentState {
        pose: Pose::new(x, y, heading),
        v,
    }
}

/// `n` states of a vehicle standing at (x, y).
fn standing(x: f64, y: f64, n: usize) -> Vec<AgentState> {
    vec![st(x, y, 0.0, 0.0); n]
}

fn sim(s: Scenario, mode: TrafficMode) -> Simulation {
    Simulation::from_scenario(s, mode).expect("test scenarios are valid")
}

/// Runs `steps` ticks with a constant command.
fn run(sim: &mut Simulation, steps: usize, cmd: EgoCommand) {
    for _ in 0..steps {
        sim.step(cmd);
    }
}

fn find(h: &History, step: usize, id: u32) -> Option<point_sim::TrackedAgent> {
    h.observations[step]
        .agents
        .iter()
        .find(|a| a.id == id)
        .copied()
}

fn ego_box(e: &EgoState) -> OrientedBox {
    e.bounding_box(&EGO)
}

/// Hand-written IDM (Treiber), nuPlan agent defaults.
fn idm(v: f64, v0: f64, leader: Option<(f64, f64)>) -> f64 {
    let (a_max, b, s0, t): (f64, f64, f64, f64) = (1.0, 2.0, 1.0, 1.5);
    let free = 1.0 - (v / v0).powi(4);
    let inter = leader.map_or(0.0, |(gap, vl)| {
        let s_star = s0 + (v * t + v * (v - vl) / (2.0 * (a_max * b).sqrt())).max(0.0);
        (s_star / gap).powi(2)
    });
    a_max * (free - inter)
}

fn busy_scenario() -> Scenario {
    let reference = Polyline::new(
        (0..=60)
            .map(|k| {
                let t = k as f64 * 0.005;
                Vec2::new(400.0 * t.sin(), 400.0 * (1.0 - t.cos()))
            })
            .collect(),
    )
    .unwrap();
    let map = road_from_reference(&reference, 3, 3.5, 15.0);
    let graph = LaneGraph::new(map.clone()).unwrap();
    let mut agents = Vec::new();
    for k in 0..12u32 {
        let lane = graph.lane(LaneId(k % 3));
        let policy = match k % 3 {
            0 => AgentPolicy::Idm,
            1 => AgentPolicy::LogThenIdm,
            _ => AgentPolicy::LogReplay,
        };
        let states = (0..15)
            .map(|i| {
                let q = lane
                    .centerline
                    .pose_at(15.0 + 9.0 * k as f64 + 0.7 * i as f64);
                st(q.x, q.y, q.heading, 7.0)
            })
            .collect();
        agents.push(agent(k + 1, policy, k % 4, states));
    }
    let ego = graph.lane(LaneId(1)).centerline.pose_at(5.0);
    scenario(map, EgoState::at(ego, 8.0), agents, 12.0)
}

fn wiggly_commands(n: usize) -> Vec<EgoCommand> {
    (0..n)
        .map(|k| EgoCommand {
            accel: 0.8 * (k as f64 * 0.13).sin(),
            steer_rate: 0.05 * (k as f64 * 0.21).cos(),
        })
        .collect()
}

#[test]
fn runs_are_bit_identical() {
    let cmds = wiggly_commands(120);
    let drive = |cmds: &[EgoCommand]| {
        let mut s = sim(busy_scenario(), TrafficMode::AsRecorded);
        for c in cmds {
            s.step(*c);
        }
        serde_json::to_string(&s.into_history()).unwrap()
    };
    let a = drive(&cmds);
    let b = drive(&cmds);
    assert_eq!(a, b);
    // Also from a clone taken mid-run, and from another thread.
    let mut first = sim(busy_scenario(), TrafficMode::AsRecorded);
    for c in &cmds[..40] {
        first.step(*c);
    }
    let mut second = first.clone();
    let rest = cmds[40..].to_vec();
    let handle = std::thread::spawn(move || {
        for c in &rest {
            second.step(*c);
        }
        serde_json::to_string(&second.into_history()).unwrap()
    });
    for c in &cmds[40..] {
        first.step(*c);
    }
    assert_eq!(serde_json::to_string(first.history()).unwrap(), a);
    assert_eq!(handle.join().unwrap(), a);
    // The comparison is not vacuous: a different command changes the run.
    let mut other = cmds.clone();
    other[60].accel += 0.5;
    assert_ne!(drive(&other), a);
    let h: History = serde_json::from_str(&a).unwrap();
    assert_eq!(h.observations.len(), 121);
    assert_eq!(h.commands.len(), 120);
    assert!(h.observations.iter().any(|o| o.agents.len() >= 8));
}

#[test]
fn free_idm_agent_accelerates_per_the_formula() {
    let map = straight_road(1, 3.5, 2000.0, 20.0);
    let a = agent(7, AgentPolicy::Idm, 0, vec![st(100.0, 0.0, 0.0, 5.0)]);
    let ego = EgoState::at(Pose::new(5.0, 0.0, 0.0), 0.0);
    let mut s = sim(scenario(map, ego, vec![a], 70.0), TrafficMode::AsRecorded);
    run(&mut s, 10, EgoCommand::default());
    // Hand integration: v += a(v)·dt, x += (v_old + v_new)/2·dt, with
    // a(v) = 1 − (v/20)⁴ on a free road.
    let (mut v, mut x) = (5.0f64, 100.0f64);
    for _ in 0..10 {
        let nv = v + DT * (1.0 - (v / 20.0).powi(4));
        x += 0.5 * (v + nv) * DT;
        v = nv;
    }
    let got = find(s.history(), 10, 7).unwrap();
    assert!((v - 5.994_403_939_689_588).abs() < 1e-12);
    assert!((got.v - v).abs() < 1e-9, "v(1 s) = {} vs {v}", got.v);
    assert!(
        (got.pose.x - x).abs() < 1e-9,
        "x(1 s) = {} vs {x}",
        got.pose.x
    );
    assert!(got.pose.y.abs() < 1e-12 && got.pose.heading.abs() < 1e-12);
    // It approaches the lane limit from below and never exceeds it.
    run(&mut s, 590, EgoCommand::default());
    let speeds: Vec<f64> = s
        .history()
        .observations
        .iter()
        .map(|o| o.agents[0].v)
        .collect();
    assert!(speeds.windows(2).all(|w| w[1] >= w[0]));
    assert!(speeds.iter().all(|&v| v <= 20.0));
    assert!(*speeds.last().unwrap() > 19.0, "{}", speeds.last().unwrap());
}

#[test]
fn idm_target_speed_overrides_the_lane_limit() {
    let map = straight_road(1, 3.5, 2000.0, 20.0);
    let mut a = agent(7, AgentPolicy::Idm, 0, vec![st(100.0, 0.0, 0.0, 12.0)]);
    a.idm = Some(point_sim::idm::IdmParams {
        target_speed: Some(10.0),
        ..Default::default()
    });
    let ego = EgoState::at(Pose::new(5.0, 0.0, 0.0), 0.0);
    let mut s = sim(scenario(map, ego, vec![a], 30.0), TrafficMode::AsRecorded);
    s.step(EgoCommand::default());
    // Above its own target: a = 1 − 1.2⁴ = −1.0736.
    let v1 = find(s.history(), 1, 7).unwrap().v;
    assert!(
        (v1 - (12.0 + DT * (1.0 - 1.2f64.powi(4)))).abs() < 1e-9,
        "{v1}"
    );
}

fn no_overlap(h: &History, a: u32, b: u32) -> f64 {
    let mut min_gap = f64::INFINITY;
    for o in &h.observations {
        let (Some(p), Some(q)) = (
            o.agents.iter().find(|x| x.id == a),
            o.agents.iter().find(|x| x.id == b),
        ) else {
            continue;
        };
        assert!(
            !p.bounding_box().intersects(&q.bounding_box()),
            "collision at step {}",
            o.step
        );
        min_gap = min_gap.min(p.bounding_box().distance(&q.bounding_box()));
    }
    min_gap
}

#[test]
fn idm_follower_stops_behind_a_stopped_vehicle() {
    let map = straight_road(1, 3.5, 300.0, 15.0);
    let n = 401;
    let stopped = agent(1, AgentPolicy::LogReplay, 0, standing(100.0, 0.0, n));
    let follower = agent(2, AgentPolicy::Idm, 0, vec![st(20.0, 0.0, 0.0, 10.0)]);
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 0.0);
    let mut s = sim(
        scenario(map, ego, vec![stopped, follower], 40.0),
        TrafficMode::AsRecorded,
    );
    run(&mut s, 400, EgoCommand::default());
    let h = s.history();
    let min_gap = no_overlap(h, 1, 2);
    let last = find(h, 400, 2).unwrap();
    let gap = 100.0 - last.pose.x - 4.5;
    assert!((gap - 1.0).abs() <= 0.5, "standstill gap {gap}");
    assert!(last.v < 0.05, "still moving at {}", last.v);
    assert!(min_gap > 0.5, "closest approach {min_gap}");
    // It did brake: from 10 m/s to rest over the 75 m it had.
    assert!(h.observations.iter().any(|o| o.agents[1].v < 5.0));
}

#[test]
fn idm_follower_sees_a_leader_on_the_successor_lane() {
    // Lane 0 from x = 0 to 100, lane 1 continues it to x = 300.
    let mut map = straight_road(1, 3.5, 100.0, 15.0);
    let mut next = straight_road(1, 3.5, 200.0, 15.0).lanes.remove(0);
    next.id = LaneId(1);
    next.centerline = Polyline::straight(Vec2::new(100.0, 0.0), Vec2::new(300.0, 0.0)).unwrap();
    next.predecessors = vec![LaneId(0)];
    map.lanes[0].successors = vec![LaneId(1)];
    map.lanes.push(next);
    let stopped = agent(1, AgentPolicy::LogReplay, 0, standing(103.0, 0.0, 401));
    let follower = agent(2, AgentPolicy::Idm, 0, vec![st(30.0, 0.0, 0.0, 10.0)]);
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 0.0);
    let mut s = sim(
        scenario(map, ego, vec![stopped, follower], 40.0),
        TrafficMode::AsRecorded,
    );
    // First tick: the leader is found across the lane boundary, gap 73 − 4.5.
    s.step(EgoCommand::default());
    let v1 = find(s.history(), 1, 2).unwrap().v;
    let expected = 10.0 + DT * idm(10.0, 15.0, Some((103.0 - 30.0 - 4.5, 0.0)));
    assert!((v1 - expected).abs() < 1e-9, "{v1} vs {expected}");
    run(&mut s, 399, EgoCommand::default());
    no_overlap(s.history(), 1, 2);
    let last = find(s.history(), 400, 2).unwrap();
    let gap = 103.0 - last.pose.x - 4.5;
    assert!((gap - 1.0).abs() <= 0.5, "standstill gap {gap}");
}

/// Keeps the ego braking to a halt without reversing.
fn brake(e: &EgoState, decel: f64) -> EgoCommand {
    EgoCommand {
        accel: (-decel).max(-e.v / 0.3),
        steer_rate: 0.0,
    }
}

#[test]
fn idm_agent_follows_the_ego() {
    let map = straight_road(1, 3.5, 1000.0, 15.0);
    let follower = agent(2, AgentPolicy::Idm, 0, vec![st(20.0, 0.0, 0.0, 10.0)]);
    let ego = EgoState::at(Pose::new(50.0, 0.0, 0.0), 10.0);
    let make = || {
        sim(
            scenario(map.clone(), ego, vec![follower.clone()], 40.0),
            TrafficMode::AsRecorded,
        )
    };
    // First tick: the ego's box is the leader. Ego centre = rear axle +
    // 1.461 m, so the gap is 51.461 − 5.176/2 − 20 − 4.5/2 = 26.623 m and
    // a = 1 − (10/15)⁴ − (16/26.623)² = 0.44129 m/s².
    let mut s = make();
    s.step(EgoCommand::default());
    let gap0: f64 = 50.0 + 1.461 - 5.176 / 2.0 - 20.0 - 2.25;
    assert!((gap0 - 26.623).abs() < 1e-9);
    let a0 = idm(10.0, 15.0, Some((gap0, 10.0)));
    assert!((a0 - 0.441_287).abs() < 1e-6, "{a0}");
    let v1 = find(s.history(), 1, 2).unwrap().v;
    assert!((v1 - (10.0 + a0 * DT)).abs() < 1e-9, "{v1}");

    // The ego cruises for 3 s, then brakes at 3 m/s² to a stop.
    let mut braking = make();
    let mut cruising = make();
    for k in 0..400 {
        let cmd = if k < 30 {
            EgoCommand::default()
        } else {
            brake(braking.ego(), 3.0)
        };
        braking.step(cmd);
        cruising.step(EgoCommand::default());
    }
    let hb = braking.history();
    let hc = cruising.history();
    // Braking made the agent brake, well below what the cruising run shows.
    let vb = find(hb, 80, 2).unwrap().v;
    let vc = find(hc, 80, 2).unwrap().v;
    assert!(vb < vc - 4.0, "braking run {vb} vs cruising run {vc}");
    let min_accel = (1..=400)
        .map(|k| (find(hb, k, 2).unwrap().v - find(hb, k - 1, 2).unwrap().v) / DT)
        .fold(f64::INFINITY, f64::min);
    assert!(min_accel < -1.5, "hardest braking {min_accel}");
    // It never touches the ego and ends about min_gap behind it.
    for o in &hb.observations {
        let a = o.agents[0].bounding_box();
        assert!(!a.intersects(&ego_box(&o.ego)), "collision at {}", o.step);
    }
    let last = &hb.observations[400];
    assert!(last.ego.v.abs() < 1e-3);
    let gap = last.ego.center(&EGO).x - 5.176 / 2.0 - last.agents[0].pose.x - 2.25;
    assert!((gap - 1.0).abs() <= 0.5, "standstill gap to ego {gap}");
}

#[test]
fn log_replay_reproduces_the_recording_and_then_disappears() {
    let map = straight_road(2, 3.5, 300.0, 15.0);
    // A weaving recording no lane-follower would produce.
    let rec: Vec<AgentState> = (0..20)
        .map(|k| {
            let t = k as f64 * DT;
            st(
                30.0 + 6.0 * t,
                1.5 * (2.0 * t).sin(),
                0.3 * (2.0 * t).cos(),
                6.0 + 0.1 * k as f64,
            )
        })
        .collect();
    let a = agent(3, AgentPolicy::LogReplay, 5, rec.clone());
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 0.0);
    let mut s = sim(scenario(map, ego, vec![a], 5.0), TrafficMode::AsRecorded);
    run(&mut s, 40, EgoCommand::default());
    let h = s.history();
    for k in 0..=40usize {
        let got = find(h, k, 3);
        if (5..25).contains(&k) {
            let got = got.unwrap_or_else(|| panic!("missing at step {k}"));
            let want = rec[k - 5];
            assert_eq!(got.pose, want.pose, "step {k}");
            assert_eq!(got.v, want.v, "step {k}");
            assert_eq!((got.length, got.width), (4.5, 2.0));
        } else {
            assert!(got.is_none(), "present at step {k}");
        }
    }
}

#[test]
fn log_then_idm_hands_over_continuously() {
    let map = straight_road(1, 3.5, 1000.0, 20.0);
    // 20 recorded states at 8 m/s, 0.3 m left of the centreline.
    let rec: Vec<AgentState> = (0..20)
        .map(|k| st(20.0 + 0.8 * k as f64, 0.3, 0.0, 8.0))
        .collect();
    let a = agent(4, AgentPolicy::LogThenIdm, 0, rec.clone());
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 0.0);
    let mut s = sim(scenario(map, ego, vec![a], 12.0), TrafficMode::AsRecorded);
    run(&mut s, 120, EgoCommand::default());
    let h = s.history();
    for (k, want) in rec.iter().enumerate() {
        assert_eq!(find(h, k, 4).unwrap().pose, want.pose);
    }
    // Step 20 is the first IDM step, from the last recorded state:
    // v = 8 + 0.1·(1 − 0.4⁴), x = 35.2 + (8 + v)/2·0.1, y relaxes by e^{−0.05}.
    let at20 = find(h, 20, 4).expect("still present after its log");
    let v20 = 8.0 + DT * (1.0 - 0.4f64.powi(4));
    assert!((at20.v - v20).abs() < 1e-9, "{}", at20.v);
    assert!((at20.pose.x - (35.2 + 0.5 * (8.0 + v20) * DT)).abs() < 1e-9);
    assert!((at20.pose.y - 0.3 * (-0.05f64).exp()).abs() < 1e-9);
    // Position and speed stay continuous: every step moves about v·dt and
    // no step changes the speed by more than a_max·dt.
    for k in 1..=120 {
        let (p, q) = (find(h, k - 1, 4).unwrap(), find(h, k, 4).unwrap());
        let dx = q.pose.x - p.pose.x;
        assert!(
            (dx - 0.5 * (p.v + q.v) * DT).abs() < 1e-6,
            "step {k}: dx {dx}"
        );
        assert!((q.v - p.v).abs() <= DT + 1e-9, "step {k}: dv {}", q.v - p.v);
    }
    // And it keeps driving along the lane towards the limit.
    let end = find(h, 120, 4).unwrap();
    assert!(end.pose.x > 35.2 + 80.0 && end.v > 14.0, "{end:?}");
    // The lateral offset decays as 0.3·e^{−0.05·(k − 19)}.
    assert!((end.pose.y - 0.3 * (-0.05f64 * 101.0).exp()).abs() < 1e-9);
}

#[test]
fn traffic_modes_switch_between_log_and_idm() {
    let map = straight_road(1, 3.5, 300.0, 15.0);
    // A car whose log drives straight through the stopped ego, and a
    // pedestrian walking on the verge.
    let car: Vec<AgentState> = (0..150).map(|k| st(k as f64, 0.0, 0.0, 10.0)).collect();
    let walker: Vec<AgentState> = (0..150)
        .map(|k| st(40.0 + 0.14 * k as f64, -4.0, 0.0, 1.4))
        .collect();
    let mut ped = agent(9, AgentPolicy::LogReplay, 0, walker.clone());
    ped.kind = AgentKind::Pedestrian;
    ped.length = 0.5;
    ped.width = 0.5;
    let ego = EgoState::at(Pose::new(60.0, 0.0, 0.0), 0.0);
    let make = |policy, mode| {
        let agents = vec![agent(1, policy, 0, car.clone()), ped.clone()];
        let mut s = sim(scenario(map.clone(), ego, agents, 15.0), mode);
        run(&mut s, 149, EgoCommand::default());
        s.into_history()
    };
    let collides = |h: &History| {
        h.observations.iter().any(|o| {
            o.agents
                .iter()
                .any(|a| a.id == 1 && a.bounding_box().intersects(&ego_box(&o.ego)))
        })
    };
    let pedestrian_replays =
        |h: &History| (0..150).all(|k| find(h, k, 9).is_some_and(|p| p.pose == walker[k].pose));
    // Non-reactive: the log is replayed, into the ego.
    let nr = make(AgentPolicy::Idm, TrafficMode::NonReactive);
    assert!((0..150).all(|k| find(&nr, k, 1).unwrap().pose == car[k].pose));
    assert!(collides(&nr));
    assert!(pedestrian_replays(&nr));
    // Reactive: the car is IDM-driven and stops behind the ego; the
    // pedestrian still replays.
    let r = make(AgentPolicy::LogReplay, TrafficMode::Reactive);
    assert!(!collides(&r));
    let stop = find(&r, 149, 1).unwrap();
    let rear_bumper = 60.0 + 1.461 - 5.176 / 2.0;
    let gap = rear_bumper - stop.pose.x - 2.25;
    assert!((gap - 1.0).abs() <= 0.5 && stop.v < 0.1, "{gap} {}", stop.v);
    assert!(pedestrian_replays(&r));
    // As recorded: each agent keeps its own policy.
    assert_eq!(make(AgentPolicy::LogReplay, TrafficMode::AsRecorded), nr);
    assert_eq!(make(AgentPolicy::Idm, TrafficMode::AsRecorded), r);
}

/// Lane 0: straight from (0, 0) to (100, 0); lane 1: a left quarter circle
/// of radius 50 from (100, 0) to (150, 50), with its own speed limit.
fn straight_then_curve(curve_limit: f64) -> MapSpec {
    let mut map = straight_road(1, 3.5, 100.0, 15.0);
    let arc = Polyline::new(
        (0..=90)
            .map(|k| {
                let t = std::f64::consts::FRAC_PI_2 * k as f64 / 90.0;
                Vec2::new(100.0 + 50.0 * t.sin(), 50.0 * (1.0 - t.cos()))
            })
            .collect(),
    )
    .unwrap();
    map.lanes[0].successors = vec![LaneId(1)];
    map.lanes.push(Lane {
        id: LaneId(1),
        kind: LaneKind::Lane,
        centerline: arc,
        width: 3.5,
        boundaries: None,
        speed_limit: curve_limit,
        left: None,
        right: None,
        successors: vec![],
        predecessors: vec![LaneId(0)],
        left_opposite: None,
        merges_into: None,
    });
    map
}

#[test]
fn idm_agents_move_onto_successor_lanes() {
    let map = straight_then_curve(6.0);
    let graph = LaneGraph::new(map.clone()).unwrap();
    let a = agent(5, AgentPolicy::Idm, 0, vec![st(80.0, 0.0, 0.0, 10.0)]);
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 0.0);
    let mut s = sim(scenario(map, ego, vec![a], 10.0), TrafficMode::AsRecorded);
    run(&mut s, 60, EgoCommand::default());
    let h = s.history();
    // Hand integration: limit 15 m/s on lane 0, then 6 m/s on lane 1.
    let (mut v, mut s_total) = (10.0f64, 80.0f64);
    let mut entered = None;
    for k in 1..=60 {
        let limit = if s_total <= 100.0 { 15.0 } else { 6.0 };
        let nv = (v + DT * (1.0 - (v / limit).powi(4))).max(0.0);
        let nv = nv.max(v - 8.0 * DT);
        s_total += 0.5 * (v + nv) * DT;
        v = nv;
        let got = find(h, k, 5).unwrap();
        assert!((got.v - v).abs() < 1e-9, "step {k}: v {} vs {v}", got.v);
        if s_total > 100.0 {
            entered.get_or_insert(k);
            let want = graph.lane(LaneId(1)).centerline.pose_at(s_total - 100.0);
            assert!(
                (got.pose.position() - want.position()).norm() < 1e-9,
                "step {k}"
            );
            assert!((got.pose.heading - want.heading).abs() < 1e-9);
        } else {
            assert!((got.pose.x - s_total).abs() < 1e-9 && got.pose.y.abs() < 1e-12);
        }
    }
    let k = entered.expect("it reached the curve");
    // On the curve it slows towards the curve's limit and turns left.
    let end = find(h, 60, 5).unwrap();
    assert!(end.v < find(h, k, 5).unwrap().v - 2.0, "{}", end.v);
    assert!(end.pose.y > 5.0 && end.pose.heading > 0.3, "{end:?}");
    assert_eq!(
        graph.lane_at(&end.pose).map(|hit| hit.lane),
        Some(LaneId(1))
    );
}

#[test]
fn agents_exit_at_a_lane_end_without_successor() {
    let map = straight_road(1, 3.5, 100.0, 15.0);
    let a = agent(6, AgentPolicy::Idm, 0, vec![st(90.0, 0.0, 0.0, 10.0)]);
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 0.0);
    let mut s = sim(scenario(map, ego, vec![a], 5.0), TrafficMode::AsRecorded);
    run(&mut s, 40, EgoCommand::default());
    let h = s.history();
    let present: Vec<usize> = (0..=40).filter(|&k| find(h, k, 6).is_some()).collect();
    let last = *present.last().unwrap();
    // Present without gaps from the start, then gone for good.
    assert_eq!(present, (0..=last).collect::<Vec<_>>());
    assert!(last < 40);
    // It is kept until its whole box (4.5 m) has passed the end at x = 100:
    // at the last step its centre is at most 4.5 m beyond, and the next
    // integrated step would have carried it further.
    let x = find(h, last, 6).unwrap().pose.x;
    assert!(x > 100.0 && x <= 104.5, "{x}");
    // Its next step, s + (v + v')/2·dt with v' ≤ v + a_max·dt, passes 104.5.
    let v = find(h, last, 6).unwrap().v;
    assert!(x + (v + 0.5 * DT) * DT > 104.5, "{x} {v}");
}

#[test]
fn idm_agent_against_the_lane_direction_replays_its_log() {
    // The map has one lane towards +x; this car drives towards −x. IDM must
    // not snap it onto the lane and turn it around.
    let map = straight_road(1, 3.5, 300.0, 15.0);
    let rec: Vec<AgentState> = (0..30)
        .map(|k| st(200.0 - 0.5 * k as f64, 0.0, std::f64::consts::PI, 5.0))
        .collect();
    let a = agent(8, AgentPolicy::Idm, 0, rec.clone());
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 0.0);
    let mut s = sim(scenario(map, ego, vec![a], 5.0), TrafficMode::AsRecorded);
    run(&mut s, 35, EgoCommand::default());
    let h = s.history();
    for (k, want) in rec.iter().enumerate() {
        assert_eq!(find(h, k, 8).unwrap().pose, want.pose, "step {k}");
    }
    assert!(find(h, 30, 8).is_none());
}

#[test]
fn invalid_scenarios_are_errors_not_panics() {
    let map = straight_road(1, 3.5, 300.0, 15.0);
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 0.0);
    let a = agent(1, AgentPolicy::Idm, 0, vec![]);
    let err = Simulation::from_scenario(scenario(map, ego, vec![a], 5.0), TrafficMode::Reactive)
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "agents[0].recording.states: needs at least 1 state"
    );
}

#[test]
fn non_finite_commands_are_neutralised() {
    let map = straight_road(1, 3.5, 300.0, 15.0);
    let ego = EgoState::at(Pose::new(2.0, 0.0, 0.0), 5.0);
    let mut s = sim(scenario(map, ego, vec![], 5.0), TrafficMode::AsRecorded);
    s.step(EgoCommand {
        accel: f64::NAN,
        steer_rate: f64::INFINITY,
    });
    assert_eq!(s.history().commands[0], EgoCommand::default());
    assert!((s.ego().pose.x - 2.5).abs() < 1e-12 && s.ego().v == 5.0);
    assert_eq!(s.step_index(), 1);
    assert!((s.time() - 0.1).abs() < 1e-12);
}

#[test]
fn log_then_idm_hands_over_early_when_the_ego_is_in_the_way() {
    let map = straight_road(1, 3.5, 300.0, 15.0);
    // Two cars whose logs drive at 10 m/s straight through the standing
    // ego (rear axle at x = 60): the first from x = 0, the second 20 m
    // behind it.
    let first: Vec<AgentState> = (0..150).map(|k| st(k as f64, 0.0, 0.0, 10.0)).collect();
    let second: Vec<AgentState> = (0..150)
        .map(|k| st(k as f64 - 20.0, 0.0, 0.0, 10.0))
        .collect();
    let ego = EgoState::at(Pose::new(60.0, 0.0, 0.0), 0.0);
    let agents = vec![
        agent(1, AgentPolicy::LogThenIdm, 0, first.clone()),
        agent(2, AgentPolicy::LogThenIdm, 0, second.clone()),
    ];
    let mut s = sim(scenario(map, ego, agents, 15.0), TrafficMode::AsRecorded);
    run(&mut s, 149, EgoCommand::default());
    let h = s.history();
    // Gap from car 1 (centre x, half length 2.25) to the ego's rear bumper
    // at 60 + 1.461 − 5.176/2 = 58.873.
    let gap = |x: f64| 58.873 - x - 2.25;
    // The log accelerates at 0; IDM towards the 15 m/s limit, with the
    // standing ego ahead, gives 0.8025 − (51.355/gap)² (s* = 1 + 15 + 100/√8).
    // At step 7 (gap 49.62 m) that is −0.27 m/s², within the 0.3 m/s²
    // margin; at step 8 (gap 48.62 m) −0.31 m/s²: car 1 hands over in the
    // tick from step 8.
    assert!(idm(10.0, 15.0, Some((gap(7.0), 0.0))) > -0.3);
    assert!(idm(10.0, 15.0, Some((gap(8.0), 0.0))) < -0.3);
    for (k, want) in first.iter().enumerate().take(9) {
        assert_eq!(find(h, k, 1).unwrap().pose, want.pose, "step {k}");
    }
    let v9 = 10.0 + DT * idm(10.0, 15.0, Some((gap(8.0), 0.0)));
    let at9 = find(h, 9, 1).unwrap();
    assert!((at9.v - v9).abs() < 1e-9, "{} vs {v9}", at9.v);
    assert!((at9.pose.x - (8.0 + 0.5 * (10.0 + v9) * DT)).abs() < 1e-9);
    // Car 2 replays while its leader (car 1) replays, then reacts to car 1
    // once car 1 is under IDM; neither runs into what is ahead.
    for (k, want) in second.iter().enumerate().take(10) {
        assert_eq!(find(h, k, 2).unwrap().pose, want.pose, "step {k}");
    }
    assert!((0..150).any(|k| find(h, k, 2).unwrap().pose != second[k].pose));
    for o in &h.observations {
        let c1 = o.agents.iter().find(|a| a.id == 1).unwrap();
        let c2 = o.agents.iter().find(|a| a.id == 2).unwrap();
        assert!(
            !c1.bounding_box().intersects(&ego_box(&o.ego)),
            "step {}",
            o.step
        );
        assert!(
            !c2.bounding_box().intersects(&c1.bounding_box()),
            "step {}",
            o.step
        );
    }
    // Car 1 comes to a stop about IDM's 1 m standstill gap behind the ego.
    let stop = find(h, 149, 1).unwrap();
    assert!(
        (gap(stop.pose.x) - 1.0).abs() <= 0.5 && stop.v < 0.1,
        "{stop:?}"
    );
    // Car 2 stops behind car 1 with at least that gap.
    let stop2 = find(h, 149, 2).unwrap();
    let gap21 = stop.pose.x - stop2.pose.x - 4.5;
    assert!(gap21 >= 0.5 && stop2.v < 0.1, "{gap21} {stop2:?}");
}

#[test]
fn log_then_idm_keeps_its_log_behind_a_faster_ego() {
    let map = straight_road(1, 3.5, 600.0, 15.0);
    // The ego drives away at about 12 m/s, 40 m ahead of a car logged at
    // 10 m/s: IDM would not brake harder than the log, so the log replays.
    let car: Vec<AgentState> = (0..100).map(|k| st(k as f64, 0.0, 0.0, 10.0)).collect();
    let ego = EgoState::at(Pose::new(45.0, 0.0, 0.0), 12.0);
    let agents = vec![agent(1, AgentPolicy::LogThenIdm, 0, car.clone())];
    let mut s = sim(scenario(map, ego, agents, 10.0), TrafficMode::AsRecorded);
    run(&mut s, 99, EgoCommand::default());
    let h = s.history();
    for (k, want) in car.iter().enumerate() {
        assert_eq!(find(h, k, 1).unwrap().pose, want.pose, "step {k}");
    }
}

#[test]
fn log_then_idm_abandons_a_cut_in_in_front_of_the_ego() {
    let map = straight_road(2, 3.5, 400.0, 15.0);
    // The ego drives at 10 m/s in lane 0 (y = 0). A car beside it in lane 1
    // (y = 3.5), 1.7 m ahead bumper to bumper, also at 10 m/s, has a log
    // that moves it into lane 0 between steps 10 and 40.
    let vy = 3.5 / 3.0;
    let heading = -(vy / 10.0f64).atan();
    let car: Vec<AgentState> = (0..150)
        .map(|k| {
            let x = 58.0 + k as f64;
            match k {
                0..10 => st(x, 3.5, 0.0, 10.0),
                10..40 => st(x, 3.5 - vy * 0.1 * (k - 10) as f64, heading, 10.0),
                _ => st(x, 0.0, 0.0, 10.0),
            }
        })
        .collect();
    let ego = EgoState::at(Pose::new(50.0, 0.0, 0.0), 10.0);
    let make = |policy| {
        let agents = vec![agent(1, policy, 0, car.clone())];
        let mut s = sim(
            scenario(map.clone(), ego, agents, 15.0),
            TrafficMode::AsRecorded,
        );
        run(&mut s, 149, EgoCommand::default());
        s.into_history()
    };
    // At step 10 the ego's centre is at 61.461, the car's at 68: the gap is
    // 68 − 61.461 − 2.588 − 2.25 = 1.70 m, and an IDM follower at 10 m/s
    // behind a 10 m/s leader at 1.70 m would brake at the 8 m/s² limit,
    // past the 3 m/s² MOBIL safety bound.
    let gap10 = 68.0 - 61.461 - 5.176 / 2.0 - 2.25;
    assert!(idm(10.0, 15.0, Some((gap10, 10.0))) < -3.0);
    // Replayed, the car completes its change in front of the ego.
    let replayed = make(AgentPolicy::LogReplay);
    assert_eq!(find(&replayed, 60, 1).unwrap().pose, car[60].pose);
    // Reactive, it abandons the change at step 10 and drives on in lane 1
    // under IDM (free road, towards the 15 m/s limit).
    let h = make(AgentPolicy::LogThenIdm);
    for (k, want) in car.iter().enumerate().take(11) {
        assert_eq!(find(&h, k, 1).unwrap().pose, want.pose, "step {k}");
    }
    let at11 = find(&h, 11, 1).unwrap();
    let v11 = 10.0 + DT * (1.0 - (10.0f64 / 15.0).powi(4));
    assert!((at11.v - v11).abs() < 1e-9, "{}", at11.v);
    assert!((at11.pose.x - (68.0 + 0.5 * (10.0 + v11) * DT)).abs() < 1e-9);
    assert!((at11.pose.y - 3.5).abs() < 1e-9 && at11.pose.heading.abs() < 1e-12);
    for o in &h.observations {
        let c = o.agents.iter().find(|a| a.id == 1).unwrap();
        assert!(
            (c.pose.y - 3.5).abs() < 1e-9,
            "step {}: y {}",
            o.step,
            c.pose.y
        );
        assert!(!c.bounding_box().intersects(&ego_box(&o.ego)));
    }
}

/// Two lanes along +x; lane 0 ends at x = 150 and merges into lane 1.
fn lane_drop_map() -> MapSpec {
    let mut map = straight_road(2, 3.5, 400.0, 15.0);
    map.lanes[0].centerline =
        Polyline::straight(Vec2::new(0.0, 0.0), Vec2::new(150.0, 0.0)).unwrap();
    map.lanes[0].merges_into = Some(LaneId(1));
    map
}

fn idm_agent_at(x: f64, v: f64) -> AgentSpec {
    let mut a = agent(1, AgentPolicy::Idm, 0, vec![st(x, 0.0, 0.0, v)]);
    a.idm = Some(point_sim::idm::IdmParams {
        target_speed: Some(10.0),
        ..point_sim::idm::IdmParams::NUPLAN_AGENT
    });
    a
}

#[test]
fn idm_agent_merges_before_its_lane_ends() {
    // The ego stands far behind in lane 1: the merge is safe at once (the
    // end is 90 m away, inside the merge zone), and the agent's lateral
    // offset then relaxes onto lane 1 with the 2 s time constant.
    let s = scenario(
        lane_drop_map(),
        EgoState::at(Pose::new(5.0, 3.5, 0.0), 0.0),
        vec![idm_agent_at(60.0, 10.0)],
        20.0,
    );
    let mut sim = sim(s, TrafficMode::AsRecorded);
    run(&mut sim, 200, EgoCommand::default());
    let h = sim.history();
    // After one step it is still at y = 0 but on lane 1 (d = −3.5 · e^−0.05).
    let a1 = find(h, 1, 1).unwrap();
    assert!(
        (a1.pose.y - (3.5 - 3.5 * (-0.05f64).exp())).abs() < 1e-9,
        "{}",
        a1.pose.y
    );
    let last = find(h, 200, 1).unwrap();
    assert!((last.pose.y - 3.5).abs() < 1e-3, "{}", last.pose.y);
    assert!(last.pose.x > 200.0);
}

#[test]
fn idm_agent_stops_at_the_end_of_its_lane_without_a_gap() {
    // A 130 m standing object fills lane 1 beside the whole end of lane 0:
    // no merge is ever safe, so the agent stops before the end (the end is
    // a standstill obstacle: its front stays behind x = 150).
    let mut wall = agent(2, AgentPolicy::LogReplay, 0, standing(95.0, 3.5, 400));
    wall.kind = AgentKind::StaticObject;
    wall.length = 130.0;
    let s = scenario(
        lane_drop_map(),
        EgoState::at(Pose::new(5.0, 3.5, 0.0), 0.0),
        vec![idm_agent_at(60.0, 10.0), wall],
        40.0,
    );
    let mut sim = sim(s, TrafficMode::AsRecorded);
    run(&mut sim, 400, EgoCommand::default());
    let h = sim.history();
    for k in 0..=400 {
        let a = find(h, k, 1).unwrap();
        assert!(a.pose.x + 2.25 <= 150.0 + 1e-6, "step {k}: {}", a.pose.x);
        assert!(a.pose.y.abs() < 1e-9);
    }
    let last = find(h, 400, 1).unwrap();
    assert!(last.v < 0.05, "{}", last.v);
    assert!(last.pose.x > 140.0, "{}", last.pose.x);
}
