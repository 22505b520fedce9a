//! Test 7 (baselines): the IDM planner and PDM-Closed each drive 30 s of
//! dense traffic on a 3-lane road — 36 reactive IDM vehicles, some of them
//! slow, one slow car ahead in the ego's own lane — without an at-fault
//! collision, judged both by nuPlan's metric (`point_sim::metrics`) and by
//! a direct box check.

use point_controller::{LqrConfig, LqrTracker};
use point_planners::EgoPlanner;
use point_planners::baselines::{IdmPlanner, IdmPlannerConfig, PdmClosed, PdmConfig};
use point_planners::closed_loop::{self, RunLog};
use point_planners::safety::{SafetyConfig, SafetyLayer};
use point_sim::idm::IdmParams;
use point_sim::lane_graph::straight_road;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, EgoSpec, EgoState, History, LaneGraph, Pose,
    Recording, Scenario, Simulation, TrafficMode, VehicleParams, metrics,
};
use std::collections::BTreeMap;
use std::sync::Arc;

const LANE_W: f64 = 3.5;
const LIMIT: f64 = 20.0;
const EGO_X: f64 = 150.0;
const EGO_LANE: usize = 1;
/// The slow car ahead in the ego's lane.
const SLOW_ID: u32 = 100;
const SLOW_V: f64 = 12.0;
/// The crawling car further ahead that the slow car catches up with.
const CRAWL_V: f64 = 5.0;

fn vehicle(id: u32, lane: usize, x: f64, v: f64, target: f64, truck: bool) -> AgentSpec {
    AgentSpec {
        id,
        kind: if truck {
            AgentKind::Truck
        } else {
            AgentKind::Vehicle
        },
        length: if truck { 12.0 } else { 4.7 },
        width: if truck { 2.5 } else { 1.9 },
        policy: AgentPolicy::Idm,
        idm: Some(IdmParams {
            target_speed: Some(target),
            ..IdmParams::NUPLAN_AGENT
        }),
        recording: Recording {
            start_step: 0,
            states: vec![AgentState {
                pose: Pose::new(x, lane as f64 * LANE_W, 0.0),
                v,
            }],
        },
    }
}

/// 37 vehicles: 12 per lane, 32–47 m apart (deterministic jitter), from
/// about 40 m behind to 500 m ahead of the ego; every fourth one is slow
/// (10–13 m/s), lane 0 has two trucks, and the neighbours start up to
/// 0.6 m off their centerline towards the ego's lane. The ego's lane keeps
/// a 25 m gap behind and 30 m ahead to the slow car (12 m/s), which later
/// closes up on a 5 m/s car 150 m ahead of the ego.
fn scenario() -> Scenario {
    let mut agents = Vec::new();
    let mut id = 1;
    for lane in 0..3 {
        let mut x = EGO_X - 40.0 - lane as f64 * 9.0;
        for i in 0..12 {
            let jitter = ((id * 37 + lane as u32 * 11) % 16) as f64;
            let slow = (i + lane) % 4 == 0;
            let target = if slow {
                10.0 + ((id * 7) % 4) as f64
            } else {
                LIMIT - ((id * 5) % 3) as f64
            };
            let truck = lane == 0 && (i == 3 || i == 8);
            // Keep the ego's own neighbourhood clear: 25 m behind, and the
            // slow car 30 m ahead.
            let in_gap = lane == EGO_LANE && (EGO_X - 32.0..EGO_X + 160.0).contains(&x);
            if !in_gap {
                let mut spec = vehicle(id, lane, x, target.min(14.0), target, truck);
                // Drift towards the ego's lane: +y from lane 0, −y from lane 2.
                let towards = EGO_LANE as f64 - lane as f64;
                spec.recording.states[0].pose.y += towards * 0.15 * (id % 5) as f64;
                agents.push(spec);
            }
            id += 1;
            x += 32.0 + jitter;
        }
    }
    let front = EGO_X + VehicleParams::PACIFICA.rear_axle_to_center + 2.588;
    agents.push(vehicle(
        SLOW_ID,
        EGO_LANE,
        front + 30.0 + 2.35,
        SLOW_V,
        SLOW_V,
        false,
    ));
    agents.push(vehicle(
        SLOW_ID + 1,
        EGO_LANE,
        front + 150.0,
        CRAWL_V,
        CRAWL_V,
        false,
    ));
    Scenario {
        version: FORMAT_VERSION,
        name: "dense_3_lanes".into(),
        map: straight_road(3, LANE_W, 2000.0, LIMIT),
        ego: EgoSpec {
            initial: EgoState::at(Pose::new(EGO_X, EGO_LANE as f64 * LANE_W, 0.0), 12.0),
            vehicle: VehicleParams::PACIFICA,
        },
        agents,
        expert: None,
        route: vec![],
        duration: 30.0,
        pois: vec![],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: BTreeMap::new(),
    }
}

fn drive(planner: &mut dyn EgoPlanner) -> (History, RunLog, Arc<LaneGraph>) {
    drive_with(planner, None)
}

fn drive_with(
    planner: &mut dyn EgoPlanner,
    safety: Option<&mut SafetyLayer>,
) -> (History, RunLog, Arc<LaneGraph>) {
    let sc = scenario();
    sc.validate().unwrap();
    assert!(sc.agents.len() >= 30, "{}", sc.agents.len());
    let map = Arc::new(sc.build_map().unwrap());
    let mut sim = Simulation::new(Arc::new(sc), map.clone(), TrafficMode::Reactive);
    let tracker = LqrTracker::new(LqrConfig::nuplan());
    let log = closed_loop::run(&mut sim, planner, safety, &tracker);
    (sim.into_history(), log, map)
}

/// Contacts in which the ego's front half meets a track (the track's
/// centre ahead of the ego's box centre) while the ego moves: the
/// at-fault kind. Returns (step, track).
fn front_contacts(h: &History) -> Vec<(usize, u32)> {
    let mut out = Vec::new();
    for (k, obs) in h.observations.iter().enumerate() {
        let ego = obs.ego.bounding_box(&h.vehicle);
        for a in &obs.agents {
            let b = a.bounding_box();
            let ahead =
                (b.center.position() - ego.center.position()).dot(&ego.center.forward()) > 0.0;
            if ego.intersects(&b) && ahead && obs.ego.v > 0.05 {
                out.push((k, a.id));
            }
        }
    }
    out
}

/// Smallest bumper gap to any vehicle ahead in the ego's lane band
/// (|Δy| < 2 m), over the run.
fn min_gap_ahead(h: &History) -> f64 {
    let veh = &h.vehicle;
    h.observations
        .iter()
        .flat_map(|o| {
            let front = o.ego.pose.x + veh.rear_axle_to_center + veh.length / 2.0;
            let y = o.ego.pose.y;
            o.agents
                .iter()
                .filter(move |a| (a.pose.y - y).abs() < 2.0 && a.pose.x > front)
                .map(move |a| a.pose.x - a.length / 2.0 - front)
        })
        .fold(f64::INFINITY, f64::min)
}

fn check(name: &str, h: &History, map: &LaneGraph) -> (f64, f64) {
    let report = metrics::evaluate(h, map, None, &[]);
    let at_fault: Vec<_> = report.at_fault_collisions().collect();
    assert!(
        at_fault.is_empty(),
        "{name}: at-fault collisions {at_fault:?}"
    );
    assert!(report.no_at_fault_collision());
    let contacts = front_contacts(h);
    assert!(contacts.is_empty(), "{name}: front contacts {contacts:?}");
    assert_eq!(report.scores.drivable_area_compliance, 1.0, "{name}");
    let first = h.observations.first().unwrap().ego.pose.x;
    let last = h.observations.last().unwrap();
    let progress = last.ego.pose.x - first;
    let gap = min_gap_ahead(h);
    println!(
        "{name}: progress {progress:.1} m, final speed {:.2} m/s, final y {:.2}, min gap ahead {gap:.2} m, score {:.3}",
        last.ego.v, last.ego.pose.y, report.score
    );
    (progress, gap)
}

#[test]
fn idm_planner_drives_dense_traffic_without_at_fault_collision() {
    let mut planner = IdmPlanner::new(IdmPlannerConfig::default());
    let (h, log, map) = drive(&mut planner);
    assert_eq!(log.ticks.len(), 300);
    let (progress, gap) = check("idm", &h, &map);
    // Behind the 12 m/s car, which closes up on the 5 m/s car 150 m ahead:
    // the ego ends at 5 m/s, IDM's equilibrium gap there being
    // (s0 + vT)/√(1 − (v/v0)⁴) = 8.5 m, and its progress is bounded by
    // the crawler's 150 + 5·30 = 300 m minus two gaps and a car length.
    assert!(progress > 250.0 && progress < 300.0, "{progress}");
    assert!(gap > 6.0, "{gap}");
    let last = h.observations.last().unwrap();
    assert!((last.ego.v - CRAWL_V).abs() < 0.5, "{}", last.ego.v);
    // It stays in its lane.
    assert!(
        h.observations
            .iter()
            .all(|o| (o.ego.pose.y - LANE_W).abs() < 0.3)
    );
}

#[test]
fn pdm_closed_drives_dense_traffic_without_at_fault_collision() {
    let mut planner = PdmClosed::new(PdmConfig::default());
    let (h, log, map) = drive(&mut planner);
    assert_eq!(log.ticks.len(), 300);
    let (progress, gap) = check("pdm_closed", &h, &map);
    assert!(progress > 250.0 && progress < 300.0, "{progress}");
    assert!(gap > 5.0, "{gap}");
    // Offsets of at most 1 m from the lane centre (plus tracking error).
    let max_dev = h
        .observations
        .iter()
        .map(|o| (o.ego.pose.y - LANE_W).abs())
        .fold(0.0, f64::max);
    println!("pdm_closed: max lateral deviation {max_dev:.2} m");
    assert!(max_dev < 1.3, "{max_dev}");
    let emergencies = log
        .ticks
        .iter()
        .filter(|t| {
            t.info
                .note
                .as_deref()
                .is_some_and(|n| n.contains("emergency"))
        })
        .count();
    println!("pdm_closed: {emergencies} emergency ticks");
}

#[test]
fn the_safety_layer_stays_quiet_in_ordinary_dense_traffic() {
    // IDM keeps 1.5 s headway and the traffic brakes at IDM rates (the slow
    // car closing up on the crawler included): no intervention is due, and
    // with none the run is bit-identical to the run without the layer.
    let mut layer = SafetyLayer::new(SafetyConfig::default());
    let (h_on, log_on, _) = drive_with(&mut IdmPlanner::default(), Some(&mut layer));
    assert!(
        log_on.interventions.is_empty(),
        "{:?}",
        log_on.interventions
    );
    let (h_off, log_off, _) = drive(&mut IdmPlanner::default());
    assert_eq!(h_on, h_off);
    assert_eq!(log_on, log_off);
}
