//! PDM-Closed's proposal scoring on hand-made scenes: an offset proposal
//! passes a car that sticks into the lane and wins; a free road goes to
//! the centerline at full speed; offsets off a one-lane road are penalised
//! by the drivable area; an unavoidable obstacle triggers the emergency
//! stop at low speed only.

use point_planners::baselines::{PdmClosed, PdmConfig, PdmEvaluation};
use point_planners::{EgoPlanner, PlanningInput};
use point_sim::lane_graph::straight_road;
use point_sim::{
    AgentKind, EgoState, LaneGraph, Observation, Pose, SceneGraph, TrackedAgent, VehicleParams,
};

const VEH: VehicleParams = VehicleParams::PACIFICA;
const EGO_X: f64 = 100.0;

fn front() -> f64 {
    EGO_X + VEH.rear_axle_to_center + VEH.length / 2.0
}

fn parked(id: u32, x_rear: f64, y: f64) -> TrackedAgent {
    TrackedAgent {
        id,
        kind: AgentKind::Vehicle,
        pose: Pose::new(x_rear + 2.4, y, 0.0),
        v: 0.0,
        length: 4.8,
        width: 2.0,
    }
}

/// Evaluates (and plans) with the ego on `lane` of `map` at speed `v`.
fn evaluate(
    map: &LaneGraph,
    lane_y: f64,
    v: f64,
    agents: Vec<TrackedAgent>,
) -> (PdmEvaluation, point_planners::Plan) {
    let obs = Observation {
        step: 0,
        time: 0.0,
        ego: EgoState::at(Pose::new(EGO_X, lane_y, 0.0), v),
        agents,
    };
    let scene = SceneGraph::build(map, &VEH, &obs, &[]);
    let input = PlanningInput {
        map,
        vehicle: &VEH,
        observation: &obs,
        scene: &scene,
        route: &[],
        expert: None,
    };
    let mut pdm = PdmClosed::new(PdmConfig::default());
    let eval = pdm.evaluate(&input).expect("on the map");
    let plan = pdm.plan(&input);
    (eval, plan)
}

#[test]
fn an_offset_proposal_passes_a_car_sticking_into_the_lane_and_wins() {
    let map = LaneGraph::new(straight_road(3, 3.5, 500.0, 20.0)).unwrap();
    // Ego centred in the middle lane (y = 3.5). A stopped car 40 m ahead,
    // centred at y = 1.9, reaches up to y = 2.9; the ego's right side is at
    // 3.5 − 1.15 = 2.35 on the centerline, 3.35 with the +1 m offset (clear
    // by 0.45 m) and 1.35 with −1 m.
    let (eval, plan) = evaluate(&map, 3.5, 10.0, vec![parked(4, front() + 40.0, 1.9)]);
    assert_eq!(eval.proposals.len(), 15);
    assert!(!eval.emergency);
    let best = &eval.proposals[eval.best];
    assert_eq!(best.offset, 1.0);
    assert_eq!(best.speed_fraction, 1.0);
    let s = &best.score;
    assert_eq!(
        (s.no_collision, s.drivable, s.direction, s.ttc),
        (1.0, 1.0, 1.0, 1.0)
    );
    assert_eq!(s.progress, 1.0);
    // The reference accelerates at 1.5 m/s² from 10 m/s: 40 + 12 = 52 m
    // in 4 s; the tracked ego lags it by the actuator and LQR delay.
    assert!(
        s.progress_m > 48.0 && s.progress_m < 52.0,
        "{}",
        s.progress_m
    );
    for p in &eval.proposals {
        if p.offset == 1.0 {
            continue;
        }
        // On the centerline and to the right the car is a leader (IDM
        // stops behind it) or is hit: less progress or a penalty.
        assert!(
            p.score.total < best.score.total - 0.05,
            "offset {} fraction {}: {:?}",
            p.offset,
            p.speed_fraction,
            p.score
        );
        if p.speed_fraction == 1.0 {
            assert!(p.score.progress_m < 40.0, "{:?}", p.score);
        }
    }
    // The plan is the winner's reference: it ends near y = 3.5 + 1.
    let last = plan.trajectory.points.last().unwrap();
    assert!((last.pose.y - 4.5).abs() < 0.05, "{}", last.pose.y);
    assert!(plan.trajectory.duration() >= 4.0 - 1e-9);
    assert!(plan.info.note.unwrap().contains("offset +1.0 m"));
}

#[test]
fn a_free_road_goes_to_the_centerline_at_full_speed() {
    let map = LaneGraph::new(straight_road(3, 3.5, 500.0, 20.0)).unwrap();
    let (eval, plan) = evaluate(&map, 3.5, 10.0, vec![]);
    let best = &eval.proposals[eval.best];
    assert_eq!((best.offset, best.speed_fraction), (0.0, 1.0));
    assert_eq!(best.score.total, 1.0);
    // Lower targets lose progress: 0.2 × 20 = 4 m/s is below the current
    // 10 m/s, so that proposal slows down.
    let slowest = eval
        .proposals
        .iter()
        .find(|p| p.offset == 0.0 && p.speed_fraction == 0.2)
        .unwrap();
    assert!(slowest.score.progress < 0.8, "{:?}", slowest.score);
    assert!(
        plan.trajectory
            .points
            .iter()
            .all(|p| (p.pose.y - 3.5).abs() < 1e-9)
    );
}

#[test]
fn offsets_off_a_one_lane_road_fail_the_drivable_area() {
    // One 3.5 m lane: a 1 m offset puts a corner 1 + 1.15 = 2.15 m from
    // the centerline, 0.4 m off the road.
    let map = LaneGraph::new(straight_road(1, 3.5, 500.0, 20.0)).unwrap();
    let (eval, _) = evaluate(&map, 0.0, 10.0, vec![]);
    for p in &eval.proposals {
        let expected = if p.offset == 0.0 { 1.0 } else { 0.0 };
        assert_eq!(p.score.drivable, expected, "offset {}", p.offset);
        if p.offset != 0.0 {
            assert_eq!(p.score.total, 0.0);
        }
    }
    assert_eq!(eval.proposals[eval.best].offset, 0.0);
}

#[test]
fn an_unavoidable_obstacle_triggers_the_emergency_stop_only_when_slow() {
    // A stopped car centred in the lane 8 m ahead at 15 m/s: even at the
    // proposals' 3 m/s² the ego needs 37.5 m, and no 1 m offset clears a
    // 2 m wide car. Every proposal collides, but above 5 m/s
    // tuplan_garage's emergency brake does not act: the best proposal is
    // the plan.
    let map = LaneGraph::new(straight_road(3, 3.5, 500.0, 20.0)).unwrap();
    let (eval, plan) = evaluate(&map, 3.5, 15.0, vec![parked(8, front() + 8.0, 3.5)]);
    assert!(!eval.emergency);
    assert!(eval.proposals.iter().all(|p| p.score.no_collision == 0.0));
    let best = &eval.proposals[eval.best];
    assert_eq!(best.score.collided_track, Some(8));
    assert!(best.score.collision_time.unwrap() <= 2.0);
    assert!(!plan.info.note.unwrap().contains("emergency"));
    // At 4.5 m/s, 1.5 m short of it: the stop needs 4.5² / 6 = 3.4 m at
    // 3 m/s², so it collides within 2 s and the emergency brake acts, at
    // min(1/s × 4.5 m/s, 4.05) = 4.05 m/s², in lane.
    let (eval, plan) = evaluate(&map, 3.5, 4.5, vec![parked(8, front() + 1.5, 3.5)]);
    assert!(eval.emergency);
    assert!(plan.info.note.unwrap().contains("emergency"));
    let p = &plan.trajectory.points;
    assert!((p[10].v - (4.5 - 4.05)).abs() < 1e-9, "{}", p[10].v);
    assert!(p.iter().all(|q| (q.pose.y - 3.5).abs() < 1e-9));
}

#[test]
fn an_empty_configuration_stops_instead_of_panicking() {
    let map = LaneGraph::new(straight_road(3, 3.5, 500.0, 20.0)).unwrap();
    let obs = Observation {
        step: 0,
        time: 0.0,
        ego: EgoState::at(Pose::new(EGO_X, 3.5, 0.0), 10.0),
        agents: vec![],
    };
    let scene = SceneGraph::build(&map, &VEH, &obs, &[]);
    let input = PlanningInput {
        map: &map,
        vehicle: &VEH,
        observation: &obs,
        scene: &scene,
        route: &[],
        expert: None,
    };
    let mut pdm = PdmClosed::new(PdmConfig {
        lateral_offsets: vec![],
        ..PdmConfig::default()
    });
    assert!(pdm.evaluate(&input).is_none());
    let plan = pdm.plan(&input);
    assert_eq!(plan.status, point_planners::PlannerStatus::Blocked);
    assert!(plan.info.note.unwrap().contains("no proposals"));
    // 3 m/s² from 10 m/s: stopped after 3.33 s.
    assert_eq!(plan.trajectory.points.last().unwrap().v, 0.0);
    assert!((plan.trajectory.points[10].v - 7.0).abs() < 1e-9);
}
