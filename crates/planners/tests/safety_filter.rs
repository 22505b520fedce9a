//! The safety layer's rules on hand-made single ticks: it ignores vehicles
//! behind, catches a low TTC and invalid plans, and releases only after the
//! danger has been clear for `release_ticks` ticks.

use point_planners::lane_path::{
    LanePath, LateralBlend, ProfilePoint, braking_profile, trajectory_along,
};
use point_planners::safety::{InterventionReason, SafetyConfig, SafetyLayer};
use point_planners::{Plan, PlanInfo, PlannerStatus, PlanningInput};
use point_sim::lane_graph::straight_road;
use point_sim::{
    AgentKind, DT, EgoState, LaneGraph, Observation, Pose, SceneGraph, TrackedAgent, Trajectory,
    VehicleParams,
};

const VEH: VehicleParams = VehicleParams::PACIFICA;

fn map() -> LaneGraph {
    LaneGraph::new(straight_road(2, 3.5, 500.0, 20.0)).unwrap()
}

fn car(id: u32, x: f64, v: f64) -> TrackedAgent {
    TrackedAgent {
        id,
        kind: AgentKind::Vehicle,
        pose: Pose::new(x, 0.0, 0.0),
        v,
        length: 4.8,
        width: 2.0,
    }
}

/// Ego rear axle at x = 100 on lane 0.
fn obs(step: u32, v: f64, agents: Vec<TrackedAgent>) -> Observation {
    Observation {
        step,
        time: step as f64 * DT,
        ego: EgoState::at(Pose::new(100.0, 0.0, 0.0), v),
        agents,
    }
}

/// Front bumper of the ego at x = 100.
fn ego_front() -> f64 {
    100.0 + VEH.rear_axle_to_center + VEH.length / 2.0
}

/// A plan along the lane: constant speed, or braking at `decel`.
fn plan(map: &LaneGraph, o: &Observation, decel: Option<f64>) -> Plan {
    let scene = SceneGraph::build(map, &VEH, o, &[]);
    let input = input(map, o, &scene);
    let path = LanePath::for_ego(&input, 200.0).unwrap();
    let s0 = path.project(&o.ego.pose).s;
    let profile: Vec<ProfilePoint> = match decel {
        Some(b) => braking_profile(o.time, s0, o.ego.v, b, DT, 50),
        None => (0..=50)
            .map(|k| ProfilePoint {
                t: o.time + k as f64 * DT,
                s: s0 + o.ego.v * k as f64 * DT,
                v: o.ego.v,
                a: 0.0,
            })
            .collect(),
    };
    Plan {
        trajectory: trajectory_along(&path, &profile, &LateralBlend::constant(0.0)),
        status: PlannerStatus::Running,
        info: PlanInfo::default(),
    }
}

fn input<'a>(map: &'a LaneGraph, o: &'a Observation, scene: &'a SceneGraph) -> PlanningInput<'a> {
    PlanningInput {
        map,
        vehicle: &VEH,
        observation: o,
        scene,
        route: &[],
        expert: None,
    }
}

fn filter(
    layer: &mut SafetyLayer,
    map: &LaneGraph,
    o: &Observation,
    p: Plan,
) -> Option<InterventionReason> {
    let scene = SceneGraph::build(map, &VEH, o, &[]);
    let out = layer.filter(p, &input(map, o, &scene));
    out.intervention.map(|i| i.reason)
}

#[test]
fn a_fast_follower_about_to_rear_end_the_ego_is_not_braked_for() {
    let m = map();
    let mut layer = SafetyLayer::new(SafetyConfig::default());
    // Follower 3 m behind the rear bumper, closing at 10 m/s: contact in
    // 0.3 s, but from behind.
    let rear_bumper = 100.0 - VEH.rear_overhang_from_axle();
    let o = obs(0, 15.0, vec![car(3, rear_bumper - 3.0 - 2.4, 25.0)]);
    let p = plan(&m, &o, None);
    assert_eq!(filter(&mut layer, &m, &o, p), None);
    assert!(layer.interventions().is_empty());
    // The same car parked 3 m ahead of the front bumper is braked for:
    // with the 0.3 m margin contact comes after 2.7 m / 15 m/s = 0.18 s,
    // i.e. at the 0.2 s sample.
    let o = obs(1, 15.0, vec![car(3, ego_front() + 3.0 + 2.4, 0.0)]);
    let p = plan(&m, &o, None);
    match filter(&mut layer, &m, &o, p) {
        Some(InterventionReason::PredictedCollision { track: 3, in_s }) => {
            assert!((in_s - 0.2).abs() < 1e-9, "{in_s}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn low_ttc_triggers_even_when_the_plan_brakes_just_enough() {
    let m = map();
    // The TTC rule alone (the stopping-distance rule, which fires first
    // here, is tested below).
    let ttc_only = SafetyConfig {
        stopping_distance: false,
        ..SafetyConfig::default()
    };
    let mut layer = SafetyLayer::new(ttc_only);
    // A stopped car 15 m ahead at 15 m/s: TTC = 1.0 s. A plan braking at
    // 8 m/s² stops in 14.06 m, clear of the car (also with the 0.3 m
    // margin), so no collision is predicted, but the TTC rule fires.
    let o = obs(0, 15.0, vec![car(9, ego_front() + 15.0 + 2.4, 0.0)]);
    let p = plan(&m, &o, Some(8.0));
    match filter(&mut layer, &m, &o, p) {
        Some(InterventionReason::LowTtc { track, ttc }) => {
            assert_eq!(track, 9);
            assert!((ttc - 1.0).abs() < 1e-9, "{ttc}");
        }
        other => panic!("{other:?}"),
    }
    // At 25 m the TTC is 1.67 s and the braking plan passes.
    let mut layer = SafetyLayer::new(ttc_only);
    let o = obs(0, 15.0, vec![car(9, ego_front() + 25.0 + 2.4, 0.0)]);
    let p = plan(&m, &o, Some(8.0));
    assert_eq!(filter(&mut layer, &m, &o, p), None);
}

#[test]
fn the_stopping_distance_rule_fires_before_the_ttc_rule_at_speed() {
    let m = map();
    // Stopping from 15 m/s behind a stopped car needs 15·0.4 + 15²/(2·7)
    // + 2 = 24.07 m: at a 15 m gap the rule fires, at 25 m it does not.
    let mut layer = SafetyLayer::new(SafetyConfig::default());
    let o = obs(0, 15.0, vec![car(9, ego_front() + 15.0 + 2.4, 0.0)]);
    let p = plan(&m, &o, Some(8.0));
    match filter(&mut layer, &m, &o, p) {
        Some(InterventionReason::StoppingDistance { track, gap, needed }) => {
            assert_eq!(track, 9);
            assert!((gap - 15.0).abs() < 1e-6, "{gap}");
            assert!((needed - 24.071_428).abs() < 1e-5, "{needed}");
        }
        other => panic!("{other:?}"),
    }
    let mut layer = SafetyLayer::new(SafetyConfig::default());
    let o = obs(0, 15.0, vec![car(9, ego_front() + 25.0 + 2.4, 0.0)]);
    let p = plan(&m, &o, Some(8.0));
    assert_eq!(filter(&mut layer, &m, &o, p), None);
    // At 25 m/s a stopped car 40 m ahead has a TTC of 1.6 s, above the
    // TTC threshold, yet stopping needs 56.6 m: only this rule sees it.
    let mut layer = SafetyLayer::new(SafetyConfig::default());
    let o = obs(0, 25.0, vec![car(9, ego_front() + 40.0 + 2.4, 0.0)]);
    let p = plan(&m, &o, Some(8.0));
    assert!(matches!(
        filter(&mut layer, &m, &o, p),
        Some(InterventionReason::StoppingDistance { track: 9, .. })
    ));
    let mut ttc_only = SafetyLayer::new(SafetyConfig {
        stopping_distance: false,
        ..SafetyConfig::default()
    });
    let p = plan(&m, &o, Some(8.0));
    assert_eq!(filter(&mut ttc_only, &m, &o, p), None);
}

#[test]
fn an_empty_plan_is_replaced_by_an_emergency_stop_in_lane() {
    let m = map();
    let mut layer = SafetyLayer::new(SafetyConfig::default());
    let mut o = obs(4, 12.0, vec![]);
    o.ego.pose.y = 0.5;
    let scene = SceneGraph::build(&m, &VEH, &o, &[]);
    let out = layer.filter(
        Plan {
            trajectory: Trajectory::default(),
            status: PlannerStatus::Blocked,
            info: PlanInfo::default(),
        },
        &input(&m, &o, &scene),
    );
    let iv = out.intervention.expect("intervenes");
    assert_eq!(iv.reason, InterventionReason::InvalidPlan);
    assert_eq!((iv.step, iv.planner_status), (4, PlannerStatus::Blocked));
    let tr = &out.plan.trajectory;
    // 6 s at 0.1 s from now, braking at 8 m/s²: stops after 1.5 s and
    // 12²/16 = 9 m, easing back to the centerline.
    assert_eq!(tr.points.len(), 61);
    assert!((tr.points[0].t - 0.4).abs() < 1e-12);
    assert!((tr.points[10].v - 4.0).abs() < 1e-9);
    let last = tr.points.last().unwrap();
    assert_eq!(last.v, 0.0);
    assert!((last.pose.x - 109.0).abs() < 1e-9, "{}", last.pose.x);
    assert!(last.pose.y.abs() < 0.5 && last.pose.y >= 0.0);
    assert!(out.plan.info.note.unwrap().contains("invalid plan"));
}

#[test]
fn releases_after_the_danger_has_been_clear_for_release_ticks() {
    let m = map();
    let mut layer = SafetyLayer::new(SafetyConfig::default());
    let blocker = vec![car(5, ego_front() + 8.0 + 2.4, 0.0)];
    let o = obs(0, 10.0, blocker);
    let p = plan(&m, &o, None);
    assert!(matches!(
        filter(&mut layer, &m, &o, p),
        Some(InterventionReason::PredictedCollision { track: 5, .. })
    ));
    assert!(layer.is_engaged());
    // The blocker vanishes: four holding ticks, then the plan passes.
    for step in 1..=4 {
        let o = obs(step, 10.0, vec![]);
        let p = plan(&m, &o, None);
        assert_eq!(
            filter(&mut layer, &m, &o, p),
            Some(InterventionReason::Holding { clear_ticks: step })
        );
    }
    let o = obs(5, 10.0, vec![]);
    let p = plan(&m, &o, None);
    assert_eq!(filter(&mut layer, &m, &o, p), None);
    assert!(!layer.is_engaged());
    let ivs = layer.interventions();
    assert_eq!(ivs.len(), 5);
    assert!(ivs[0].onset && ivs[1..].iter().all(|i| !i.onset));
}
