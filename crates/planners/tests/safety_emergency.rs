//! Test 5 (emergency): a leader brakes at 6 m/s² from a 15 m gap, both at
//! 15 m/s. A naive planner that holds 15 m/s regardless hits it without the
//! safety layer; with the layer the ego stops behind it, and the
//! intervention is recorded with its reason.

use point_controller::{LqrConfig, LqrTracker};
use point_planners::closed_loop::{self, RunLog};
use point_planners::lane_path::{LanePath, LateralBlend, ProfilePoint, trajectory_along};
use point_planners::safety::{InterventionReason, SafetyConfig, SafetyLayer};
use point_planners::{EgoPlanner, Plan, PlanInfo, PlannerStatus, PlanningInput};
use point_sim::lane_graph::straight_road;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, DT, EgoSpec, EgoState, History, Pose, Recording,
    Scenario, Simulation, TrafficMode, VehicleParams,
};
use std::collections::BTreeMap;
use std::sync::Arc;

const V0: f64 = 15.0;
const GAP: f64 = 15.0;
const LEADER_DECEL: f64 = 6.0;
/// The leader cruises this long before braking (s).
const BRAKE_AT: f64 = 1.0;
const LEADER_ID: u32 = 7;
const LEADER_LEN: f64 = 4.8;
const EGO_X: f64 = 50.0;

/// Holds a fixed speed along the lane, blind to everything.
struct ConstantSpeed(f64);

impl EgoPlanner for ConstantSpeed {
    fn name(&self) -> String {
        "constant_speed".into()
    }
    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        let path = LanePath::for_ego(input, 200.0).expect("on the map");
        let f = path.project(&input.observation.ego.pose);
        let profile: Vec<ProfilePoint> = (0..=60)
            .map(|k| ProfilePoint {
                t: input.observation.time + k as f64 * DT,
                s: f.s + self.0 * k as f64 * DT,
                v: self.0,
                a: 0.0,
            })
            .collect();
        Plan {
            trajectory: trajectory_along(&path, &profile, &LateralBlend::constant(0.0)),
            status: PlannerStatus::Running,
            info: PlanInfo::default(),
        }
    }
}

fn leader_x0() -> f64 {
    let v = VehicleParams::PACIFICA;
    EGO_X + v.rear_axle_to_center + v.length / 2.0 + GAP + LEADER_LEN / 2.0
}

/// Leader centre x at time t: cruise, then brake at 6 m/s² to a stop.
fn leader_state(t: f64) -> (f64, f64) {
    let x0 = leader_x0();
    if t <= BRAKE_AT {
        return (x0 + V0 * t, V0);
    }
    let tb = (t - BRAKE_AT).min(V0 / LEADER_DECEL);
    (
        x0 + V0 * BRAKE_AT + V0 * tb - 0.5 * LEADER_DECEL * tb * tb,
        V0 - LEADER_DECEL * tb,
    )
}

fn scenario() -> Scenario {
    let duration = 8.0;
    let states = (0..=(duration / DT).round() as usize)
        .map(|k| {
            let (x, v) = leader_state(k as f64 * DT);
            AgentState {
                pose: Pose::new(x, 0.0, 0.0),
                v,
            }
        })
        .collect();
    Scenario {
        version: FORMAT_VERSION,
        name: "emergency".into(),
        map: straight_road(2, 3.5, 400.0, 20.0),
        ego: EgoSpec {
            initial: EgoState::at(Pose::new(EGO_X, 0.0, 0.0), V0),
            vehicle: VehicleParams::PACIFICA,
        },
        agents: vec![AgentSpec {
            id: LEADER_ID,
            kind: AgentKind::Vehicle,
            length: LEADER_LEN,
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
    }
}

fn drive(safety: Option<&mut SafetyLayer>) -> (History, RunLog) {
    let sc = scenario();
    let map = Arc::new(sc.build_map().unwrap());
    let mut sim = Simulation::new(Arc::new(sc), map, TrafficMode::AsRecorded);
    let tracker = LqrTracker::new(LqrConfig::nuplan());
    let log = closed_loop::run(&mut sim, &mut ConstantSpeed(V0), safety, &tracker);
    (sim.into_history(), log)
}

/// Minimum box distance to the leader over the run and the first step
/// with an overlap.
fn contact(h: &History) -> (f64, Option<usize>) {
    let mut min_gap = f64::INFINITY;
    let mut first = None;
    for (k, obs) in h.observations.iter().enumerate() {
        let ego = obs.ego.bounding_box(&h.vehicle);
        for a in &obs.agents {
            let b = a.bounding_box();
            if ego.intersects(&b) && first.is_none() {
                first = Some(k);
            }
            min_gap = min_gap.min(ego.distance(&b));
        }
    }
    (min_gap, first)
}

#[test]
fn without_the_safety_layer_the_naive_planner_hits_the_leader() {
    let (h, log) = drive(None);
    let (min_gap, first) = contact(&h);
    assert_eq!(min_gap, 0.0);
    let k = first.expect("a collision");
    // The leader stops 18.75 m after braking, 33.75 m ahead of the ego's
    // bumper at the start; at 15 m/s the ego closes that in 2.25 s, i.e.
    // 3.25 s in. Contact comes when the leader has nearly stopped.
    let t = k as f64 * DT;
    assert!((3.0..=3.4).contains(&t), "contact at {t} s");
    assert!(log.interventions.is_empty());
    assert_eq!(log.ticks.len(), 80);
}

#[test]
fn with_the_safety_layer_the_ego_stops_behind_the_braking_leader() {
    let mut layer = SafetyLayer::new(SafetyConfig::default());
    let (h, log) = drive(Some(&mut layer));
    let (min_gap, first) = contact(&h);
    assert_eq!(first, None, "collision at step {first:?}");
    // The leader is seen braking one tick after it starts (t = 1.1 s), and
    // the braking-aware forecast predicts the contact about 2.1 s ahead, so
    // the layer engages by about 1.4 s. Stopping from 15 m/s at the executed ~7.3 m/s²
    // with the 0.2 s actuator lag takes about 16 + 4.5 m, against the
    // leader's 33.75 m from the start minus 15 m/s × 0.4 s: several metres
    // to spare.
    assert!(min_gap > 3.0, "minimum gap {min_gap:.2} m");
    println!("minimum gap with the safety layer: {min_gap:.2} m");
    let first_iv = &log.interventions[0];
    assert!(first_iv.onset);
    assert!(
        (BRAKE_AT..=BRAKE_AT + 0.5).contains(&first_iv.time),
        "first intervention at {} s",
        first_iv.time
    );
    match first_iv.reason {
        InterventionReason::PredictedCollision { track, in_s } => {
            assert_eq!(track, LEADER_ID);
            assert!(in_s <= 2.0 && in_s > 1.0, "{in_s}");
        }
        other => panic!("unexpected first reason {other:?}"),
    }
    println!("first intervention: {first_iv:?}");
    // Nothing before the leader brakes; the layer's own record matches the log.
    assert!(log.interventions.iter().all(|i| i.time >= BRAKE_AT));
    assert_eq!(layer.interventions(), log.interventions.as_slice());
    assert_eq!(
        log.ticks.iter().filter(|t| t.intervened).count(),
        log.interventions.len()
    );
    // The ego ends stopped behind the stopped leader, still braked (the
    // naive plan keeps asking for 15 m/s into it).
    let last = h.observations.last().unwrap();
    assert!(last.ego.v < 0.2, "final speed {}", last.ego.v);
    assert!(layer.is_engaged());
    // The log serializes with the reason tagged.
    let json = serde_json::to_string(&log).unwrap();
    assert!(json.contains("\"kind\":\"predicted_collision\""));
    let back: RunLog = serde_json::from_str(&json).unwrap();
    assert_eq!(back, log);
}

#[test]
fn a_constant_velocity_forecast_alone_reacts_later() {
    // The same run with the braking-aware forecast off: the layer still
    // engages, but about 0.7 s later, which leaves no margin: stopping
    // takes 15 m/s × 0.3 s of lag plus 15²/(2·7.3) ≈ 20 m, while the
    // leader's rear comes to rest 15 + 15 + 18.75 = 48.75 m ahead of the
    // ego's starting bumper, which is at 30 m by then: 18.75 m. This is why
    // the default forecast is braking-aware. Both layers compared here work
    // from their forecasts alone (the stopping-distance rule off).
    let forecasts_only = SafetyConfig {
        stopping_distance: false,
        ..SafetyConfig::default()
    };
    let mut aware = SafetyLayer::new(forecasts_only);
    let (h_aware, _) = drive(Some(&mut aware));
    let mut cv = SafetyLayer::new(SafetyConfig {
        braking_forecast: false,
        ..forecasts_only
    });
    let (h_cv, log_cv) = drive(Some(&mut cv));
    let t_aware = aware.interventions()[0].time;
    let t_cv = log_cv.interventions[0].time;
    // The CV collision check fires when the closing gap is covered within
    // 2 s: 15 − 3τ² = 2·6τ → τ = 1 s after braking starts.
    assert!(t_cv >= t_aware + 0.4, "cv {t_cv} vs aware {t_aware}");
    assert!((1.8..=2.2).contains(&t_cv), "{t_cv}");
    let (gap_aware, _) = contact(&h_aware);
    let (gap_cv, _) = contact(&h_cv);
    println!("minimum gap: braking-aware {gap_aware:.2} m, constant velocity {gap_cv:.2} m");
    assert!(gap_cv < 1.0 && gap_aware > 5.0);
}
