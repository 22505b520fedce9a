//! Hand-computed cases for every closed-loop metric, on histories built by
//! hand on straight roads.
//!
//! Geometry used throughout (Pacifica): the box centre is 1.461 m ahead of
//! the rear axle, the front bumper 1.461 + 2.588 = 4.049 m ahead of it, the
//! rear bumper 1.127 m behind it, and the half width is 1.1485 m. Lanes are
//! 3.5 m wide, lane 0 spanning y ∈ [−1.75, 1.75].

use point_sim::agent::{AgentKind, AgentState, TrackedAgent};
use point_sim::ego::{EgoState, VehicleParams};
use point_sim::geometry::{Pose, Vec2};
use point_sim::lane_graph::{Lane, LaneGraph, LaneId, MapSpec, straight_road};
use point_sim::metrics::ComfortDefinition::{Felt, NuPlan};
use point_sim::metrics::{
    self, CollisionType, ComfortSignal, MetricReport, MetricScores, evaluate,
};
use point_sim::polyline::Polyline;
use point_sim::simulation::{History, Observation};

const P: VehicleParams = VehicleParams::PACIFICA;
const FRONT: f64 = 4.049; // rear axle to front bumper
const REAR: f64 = 1.127; // rear axle to rear bumper
const HALF_W: f64 = 1.1485;
const DT: f64 = 0.1;

fn road(lanes: usize) -> LaneGraph {
    LaneGraph::new(straight_road(lanes, 3.5, 400.0, 15.0)).unwrap()
}

fn ego(x: f64, y: f64, heading: f64, v: f64, a: f64) -> EgoState {
    EgoState {
        a,
        ..EgoState::at(Pose::new(x, y, heading), v)
    }
}

fn agent(id: u32, kind: AgentKind, x: f64, y: f64, heading: f64, v: f64) -> TrackedAgent {
    let (length, width) = match kind {
        AgentKind::StaticObject => (1.0, 1.0),
        AgentKind::Pedestrian => (0.6, 0.6),
        _ => (4.8, 2.0),
    };
    TrackedAgent {
        id,
        kind,
        pose: Pose::new(x, y, heading),
        v,
        length,
        width,
    }
}

fn car(id: u32, x: f64, y: f64, v: f64) -> TrackedAgent {
    agent(id, AgentKind::Vehicle, x, y, 0.0, v)
}

/// A history from per-step (ego, agents).
fn history(steps: Vec<(EgoState, Vec<TrackedAgent>)>) -> History {
    History {
        dt: DT,
        vehicle: P,
        observations: steps
            .into_iter()
            .enumerate()
            .map(|(k, (ego, agents))| Observation {
                step: k as u32,
                time: k as f64 * DT,
                ego,
                agents,
            })
            .collect(),
        commands: vec![],
    }
}

/// The ego driving straight along y at constant speed from rear axle `x0`,
/// with agents given per step.
fn cruise(
    n: usize,
    x0: f64,
    y: f64,
    v: f64,
    agents: impl Fn(usize) -> Vec<TrackedAgent>,
) -> History {
    history(
        (0..n)
            .map(|k| (ego(x0 + v * DT * k as f64, y, 0.0, v, 0.0), agents(k)))
            .collect(),
    )
}

fn report(h: &History, map: &LaneGraph) -> MetricReport {
    evaluate(h, map, None, &[])
}

fn assert_close(a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol, "{a} vs {b}");
}

// ---------------------------------------------------------------- collisions

#[test]
fn no_collision_scores_one() {
    let map = road(1);
    // A leader 20 m ahead at the same speed never comes closer.
    let h = cruise(40, 50.0, 0.0, 10.0, |k| {
        vec![car(1, 50.0 + FRONT + 20.0 + 2.4 + k as f64, 0.0, 10.0)]
    });
    let r = report(&h, &map);
    let c = &r.no_ego_at_fault_collisions;
    assert!(c.events.is_empty());
    assert_eq!(c.score, 1.0);
    assert!(r.no_at_fault_collision());
    // Same speed: no projected collision either.
    assert_eq!(r.time_to_collision_within_bound.min_ttc, None);
    assert_eq!(r.time_to_collision_within_bound.score, 1.0);
}

#[test]
fn being_rear_ended_by_a_follower_is_not_at_fault() {
    let map = road(1);
    // Ego at 10 m/s; the follower at 15 m/s starts with its front 3.05 m
    // behind the ego's rear bumper and closes 0.5 m per step: contact at
    // step 7 (gap 3.05 − 3.5 < 0), then the boxes keep overlapping.
    let x0 = 50.0;
    let f0 = x0 - REAR - 3.05 - 2.4;
    let h = cruise(14, x0, 0.0, 10.0, |k| {
        vec![car(7, f0 + 1.5 * k as f64, 0.0, 15.0)]
    });
    let r = report(&h, &map);
    let c = &r.no_ego_at_fault_collisions;
    assert_eq!(c.events.len(), 1, "one track counts once: {:?}", c.events);
    let e = c.events[0];
    assert_eq!((e.step, e.track_id), (7, 7));
    assert_close(e.time, 0.7, 1e-12);
    assert_eq!(e.collision_type, CollisionType::ActiveRear);
    assert!(!e.at_fault);
    assert_eq!(c.score, 1.0);
    // Collision energy: ½·|10 − 15| = 2.5 m/s.
    assert_close(e.ego_delta_v, 2.5, 1e-9);
    // The follower is behind: never part of the TTC.
    assert_eq!(r.time_to_collision_within_bound.score, 1.0);
}

#[test]
fn rear_ending_a_leader_is_at_fault_and_scores_zero() {
    let map = road(1);
    // Ego 10 m/s, leader 5 m/s with its rear 3.05 m ahead of the ego's
    // front bumper: contact at step 7.
    let x0 = 50.0;
    let l0 = x0 + FRONT + 3.05 + 2.4;
    let h = cruise(12, x0, 0.0, 10.0, |k| {
        vec![car(3, l0 + 0.5 * k as f64, 0.0, 5.0)]
    });
    let r = report(&h, &map);
    let c = &r.no_ego_at_fault_collisions;
    assert_eq!(c.events.len(), 1);
    assert_eq!(c.events[0].step, 7);
    assert_eq!(c.events[0].collision_type, CollisionType::ActiveFront);
    assert!(c.events[0].at_fault);
    assert_eq!(c.at_fault_vehicles, 1);
    assert_eq!(c.score, 0.0);
    assert!(!r.no_at_fault_collision());
    assert_eq!(r.at_fault_collisions().count(), 1);
    // The step of an at-fault collision has TTC 0.
    let ttc = &r.time_to_collision_within_bound;
    assert_eq!(ttc.min_ttc, Some(0.0));
    assert_eq!(ttc.min_ttc_step, Some(7));
    assert_eq!(ttc.score, 0.0);
    assert_eq!(r.score, 0.0);
}

#[test]
fn hitting_a_static_object_scores_half_and_two_score_zero() {
    let map = road(1);
    // Ego at 5 m/s (0.5 m per step); a 1 m cone with its near face 1.2 m
    // ahead of the front bumper: contact at step 3, then the ego drives
    // through it for ten more steps.
    let x0 = 50.0;
    let cone = x0 + FRONT + 1.2 + 0.5;
    let one = cruise(14, x0, 0.0, 5.0, |_| {
        vec![agent(9, AgentKind::StaticObject, cone, 0.0, 0.0, 0.0)]
    });
    let c = report(&one, &map).no_ego_at_fault_collisions;
    assert_eq!(c.events.len(), 1);
    assert_eq!(c.events[0].step, 3);
    assert_eq!(c.events[0].collision_type, CollisionType::StoppedTrack);
    assert!(c.events[0].at_fault);
    assert_eq!(c.at_fault_objects, 1);
    assert_eq!(c.score, 0.5);
    // A second cone 3 m further: 1 − 2/2 = 0.
    let two = cruise(24, x0, 0.0, 5.0, |_| {
        vec![
            agent(9, AgentKind::StaticObject, cone, 0.0, 0.0, 0.0),
            agent(10, AgentKind::StaticObject, cone + 3.0, 0.0, 0.0, 0.0),
        ]
    });
    let c = report(&two, &map).no_ego_at_fault_collisions;
    assert_eq!(c.at_fault_objects, 2);
    assert_eq!(c.score, 0.0);
}

#[test]
fn a_stopped_ego_is_never_at_fault() {
    let map = road(1);
    // A moving car overlapping the front of a standing ego: stopped-ego.
    let h = history(vec![(
        ego(50.0, 0.0, 0.0, 0.0, 0.0),
        vec![car(4, 50.0 + FRONT + 2.3, 0.0, 3.0)],
    )]);
    let c = report(&h, &map).no_ego_at_fault_collisions;
    assert_eq!(c.events[0].collision_type, CollisionType::StoppedEgo);
    assert!(!c.events[0].at_fault);
    assert_eq!(c.score, 1.0);
}

#[test]
fn an_overlap_lasting_many_steps_counts_once_and_vrus_score_zero() {
    let map = road(1);
    // A pedestrian walking ahead at the ego's speed, 0.2 m inside the front
    // bumper for 20 steps.
    let h = cruise(20, 50.0, 0.0, 1.2, |k| {
        vec![agent(
            5,
            AgentKind::Pedestrian,
            50.0 + FRONT + 0.3 - 0.2 + 0.12 * k as f64,
            0.0,
            0.0,
            1.2,
        )]
    });
    let c = report(&h, &map).no_ego_at_fault_collisions;
    assert_eq!(c.events.len(), 1);
    assert_eq!(c.events[0].step, 0);
    assert_eq!(c.events[0].collision_type, CollisionType::ActiveFront);
    assert_eq!(c.at_fault_vulnerable, 1);
    assert_eq!(c.score, 0.0);
}

#[test]
fn a_lateral_collision_is_at_fault_only_between_lanes() {
    let map = road(2);
    // Changing lanes: the ego's centre on the boundary y = 1.75 (corners in
    // both lanes). A car in lane 1, alongside, overlapping 0.1 m sideways.
    // From the rear axle its centre is at 54.5°, not behind; the ego's front
    // bumper (x = 54.049) is beyond the car's front (x = 53.861): lateral.
    let x0 = 50.0;
    let cx = x0 + 1.461;
    let changing = cruise(10, x0, 1.75, 10.0, |k| {
        vec![car(2, cx + k as f64, 1.75 + HALF_W + 1.0 - 0.1, 10.0)]
    });
    let r = report(&changing, &map);
    let e = r.no_ego_at_fault_collisions.events[0];
    assert_eq!(e.collision_type, CollisionType::ActiveLateral);
    assert!(e.at_fault);
    assert_eq!(r.no_ego_at_fault_collisions.score, 0.0);

    // Fully in lane 0, the same car drifting 0.1 m into it: not at fault.
    let in_lane = cruise(10, x0, 0.0, 10.0, |k| {
        vec![car(2, cx + k as f64, HALF_W + 1.0 - 0.1, 10.0)]
    });
    let r = report(&in_lane, &map);
    let e = r.no_ego_at_fault_collisions.events[0];
    assert_eq!(e.collision_type, CollisionType::ActiveLateral);
    assert!(!e.at_fault);
    assert_eq!(r.no_ego_at_fault_collisions.score, 1.0);
    // The collided car is out of the TTC from the collision on.
    assert_eq!(r.time_to_collision_within_bound.score, 1.0);
    assert_eq!(r.time_to_collision_within_bound.min_ttc, None);
}

#[test]
fn a_track_at_or_below_five_cm_per_second_is_stopped() {
    // nuPlan's `is_track_stopped`: speed ≤ 0.05 m/s. The ego fully in lane
    // 0 at 10 m/s, a car alongside in lane 1 overlapping it 0.1 m sideways
    // (the geometry of the lateral test above: not behind, not at the front
    // bumper). Stopped, the car makes a stopped-track collision, at fault;
    // moving, an active lateral one, not at fault in one lane.
    let map = road(2);
    let x0 = 50.0;
    let side = |v: f64| {
        let h = cruise(5, x0, 0.0, 10.0, |_| {
            vec![car(2, x0 + 1.461, HALF_W + 1.0 - 0.1, v)]
        });
        report(&h, &map).no_ego_at_fault_collisions
    };
    for v in [0.03, 0.05] {
        let c = side(v);
        assert_eq!(c.events.len(), 1);
        let e = c.events[0];
        assert_eq!(e.step, 0);
        assert_eq!(e.collision_type, CollisionType::StoppedTrack, "v = {v}");
        assert!(e.at_fault);
        assert_eq!(c.at_fault_vehicles, 1);
        assert_eq!(c.score, 0.0);
        // ½·|10 − v|, both heading along x.
        assert_close(e.ego_delta_v, 0.5 * (10.0 - v), 1e-12);
    }
    let c = side(0.06);
    let e = c.events[0];
    assert_eq!(e.collision_type, CollisionType::ActiveLateral);
    assert!(!e.at_fault);
    assert_eq!(c.score, 1.0);
    assert_close(e.ego_delta_v, 4.97, 1e-12);
}

// ----------------------------------------------------------------------- TTC

/// Ego at 10 m/s behind a leader at 5 m/s whose rear is `gap0` ahead of the
/// ego's front bumper at step 0; eleven steps (the gap shrinks by 0.5 m per
/// step, to `gap0 − 5` at the last one).
fn closing(gap0: f64) -> History {
    let x0 = 50.0;
    let l0 = x0 + FRONT + gap0 + 2.4;
    cruise(11, x0, 0.0, 10.0, |k| {
        vec![car(1, l0 + 0.5 * k as f64, 0.0, 5.0)]
    })
}

#[test]
fn ttc_of_point_nine_seconds_fails_and_one_second_passes() {
    let map = road(1);
    // Last step: gap 4.45 m closing at 5 m/s; the first projection that
    // touches is t = 0.9 s (4.5 m ≥ 4.45 m, 4.0 m < 4.45 m).
    let r = report(&closing(9.45), &map);
    let t = &r.time_to_collision_within_bound;
    assert_close(t.min_ttc.unwrap(), 0.9, 1e-9);
    assert_eq!(t.min_ttc_step, Some(10));
    assert_eq!(t.score, 0.0);
    assert_eq!(t.steps_below_bound, 1);
    // Last step: gap 4.95 m: t = 1.0 s > 0.95 s.
    let r = report(&closing(9.95), &map);
    let t = &r.time_to_collision_within_bound;
    assert_close(t.min_ttc.unwrap(), 1.0, 1e-9);
    assert_eq!(t.score, 1.0);
    assert_eq!(t.steps_below_bound, 0);
    // No collision happened in either run.
    assert!(r.no_ego_at_fault_collisions.events.is_empty());
    // The TTC only counts from the weighted part: 11/16 of the score lost
    // nothing else, so the run with TTC 0.9 s scores (16 − 5)/16.
    let low = report(&closing(9.45), &map);
    assert_close(low.score, 11.0 / 16.0, 1e-12);
}

#[test]
fn ttc_horizon_ends_before_three_seconds() {
    let map = road(1);
    // A standing car 29.5 m ahead of a 10 m/s ego: touched at t = 2.95 s,
    // beyond the last projection (2.9 s); 28.5 m is touched at 2.9 s.
    let one = |gap: f64| {
        history(vec![(
            ego(50.0, 0.0, 0.0, 10.0, 0.0),
            vec![car(1, 50.0 + FRONT + gap + 2.4, 0.0, 0.0)],
        )])
    };
    assert_eq!(
        report(&one(29.5), &map)
            .time_to_collision_within_bound
            .min_ttc,
        None
    );
    let t = report(&one(28.5), &map)
        .time_to_collision_within_bound
        .min_ttc;
    assert_close(t.unwrap(), 2.9, 1e-9);
}

#[test]
fn ttc_ignores_a_stopped_ego() {
    let map = road(1);
    // A standing car 0.15 m ahead: at 1 m/s it is touched at t = 0.2 s, but
    // a stopped ego (≤ 0.005 m/s) has no TTC.
    let at = |v: f64| {
        history(vec![(
            ego(50.0, 0.0, 0.0, v, 0.0),
            vec![car(1, 50.0 + FRONT + 0.15 + 2.4, 0.0, 0.0)],
        )])
    };
    let moving = report(&at(1.0), &map).time_to_collision_within_bound;
    assert_close(moving.min_ttc.unwrap(), 0.2, 1e-9);
    assert_eq!(moving.score, 0.0);
    let stopped = report(&at(0.004), &map).time_to_collision_within_bound;
    assert_eq!(stopped.min_ttc, None);
    assert_eq!(stopped.score, 1.0);
}

#[test]
fn ttc_considers_side_tracks_only_between_lanes() {
    let map = road(2);
    // A pedestrian 2.5 m ahead of the rear axle and 0.14 m beside the ego's
    // left side, walking towards it at 1.5 m/s: touched at t = 0.1 s. Seen
    // from the rear axle it is about 32° off the heading: not "ahead".
    let ped = |ego_y: f64| {
        agent(
            8,
            AgentKind::Pedestrian,
            50.0 + 2.5,
            ego_y + HALF_W + 0.14 + 0.3,
            -std::f64::consts::FRAC_PI_2,
            1.5,
        )
    };
    let between = history(vec![(ego(50.0, 1.75, 0.0, 10.0, 0.0), vec![ped(1.75)])]);
    let t = report(&between, &map).time_to_collision_within_bound;
    assert_close(t.min_ttc.unwrap(), 0.1, 1e-9);
    assert_eq!(t.score, 0.0);
    let in_lane = history(vec![(ego(50.0, 0.0, 0.0, 10.0, 0.0), vec![ped(0.0)])]);
    let t = report(&in_lane, &map).time_to_collision_within_bound;
    assert_eq!(t.min_ttc, None);
    assert_eq!(t.score, 1.0);
}

// ------------------------------------------------------------ drivable area

#[test]
fn corner_outside_by_0_29_passes_and_0_31_fails() {
    let map = road(1);
    // Left corners at y = 1.75 + d.
    let at = |d: f64| history(vec![(ego(100.0, 1.75 + d - HALF_W, 0.0, 5.0, 0.0), vec![])]);
    let ok = report(&at(0.29), &map).drivable_area_compliance;
    assert_eq!(ok.score, 1.0);
    assert_close(ok.max_distance_outside.unwrap(), 0.29, 1e-9);
    assert_eq!(ok.first_violation_step, None);
    let bad = report(&at(0.31), &map).drivable_area_compliance;
    assert_eq!(bad.score, 0.0);
    assert_close(bad.max_distance_outside.unwrap(), 0.31, 1e-9);
    assert_eq!(bad.first_violation_step, Some(0));
}

#[test]
fn drifting_off_the_road_fails_at_the_first_far_step_unless_it_is_a_shoulder() {
    // The ego drifts left 0.1 m per step from the lane centre: the left
    // corners are 1.75 − 1.1485 = 0.6015 m inside at step 0 and 0.3 m out
    // at step 9.0 — the first step at or beyond it is 10 (0.3985 m).
    let mut spec = straight_road(1, 3.5, 400.0, 15.0);
    let drift = history(
        (0..15)
            .map(|k| {
                (
                    ego(100.0 + k as f64, 0.1 * k as f64, 0.0, 10.0, 0.0),
                    vec![],
                )
            })
            .collect(),
    );
    let r = report(&drift, &LaneGraph::new(spec.clone()).unwrap()).drivable_area_compliance;
    assert_eq!(r.first_violation_step, Some(10));
    assert_close(r.max_distance_outside.unwrap(), 1.4 - 0.6015, 1e-9);
    // A paved shoulder up to y = 5 makes the same run compliant.
    spec.drivable_areas.push(point_sim::geometry::Polygon {
        points: vec![
            Vec2::new(0.0, 1.75),
            Vec2::new(400.0, 1.75),
            Vec2::new(400.0, 5.0),
            Vec2::new(0.0, 5.0),
        ],
    });
    let r = report(&drift, &LaneGraph::new(spec).unwrap()).drivable_area_compliance;
    assert_eq!(r.score, 1.0);
    assert_eq!(r.max_distance_outside, Some(0.0));
}

// -------------------------------------------------------- driving direction

/// Stands 5 steps, reverses `d` metres in 1 s (10 steps), stands 10 steps.
fn reverse(d: f64) -> History {
    let mut steps = Vec::new();
    let mut x = 100.0;
    for k in 0..25 {
        let v = if (5..15).contains(&k) { -d } else { 0.0 };
        steps.push((ego(x, 0.0, 0.0, v, 0.0), vec![]));
        x += v * DT;
    }
    history(steps)
}

#[test]
fn reversing_1_5_3_and_7_metres_within_a_second() {
    let map = road(1);
    for (d, score) in [(1.5, 1.0), (3.0, 0.5), (7.0, 0.0)] {
        let r = report(&reverse(d), &map).driving_direction_compliance;
        assert_close(r.min_progress_in_window, -d, 1e-9);
        assert_eq!(r.score, score, "reversing {d} m");
    }
    // Driving forwards never goes backwards.
    let fwd = cruise(30, 50.0, 0.0, 10.0, |_| vec![]);
    let r = report(&fwd, &map).driving_direction_compliance;
    assert_eq!((r.score, r.min_progress_in_window), (1.0, 0.0));
}

#[test]
fn the_trailing_window_spans_eleven_steps_as_in_nuplan() {
    // Sustained reversing at 1.9 m/s: nuPlan's window sums eleven per-step
    // movements, 11 · 0.19 = 2.09 m ≥ 2 m, so the score is 0.5 although
    // less than 2 m are driven in any one second.
    let map = road(1);
    let h = history(
        (0..31)
            .map(|k| (ego(100.0 - 0.19 * k as f64, 0.0, 0.0, -1.9, 0.0), vec![]))
            .collect(),
    );
    let r = report(&h, &map).driving_direction_compliance;
    assert_close(r.min_progress_in_window, -2.09, 1e-9);
    assert_eq!(r.score, 0.5);
}

// -------------------------------------------------------------- speed limit

#[test]
fn one_metre_per_second_over_for_half_of_a_ten_second_run() {
    // Limit 15 m/s; 101 observations (10 s); 16 m/s on steps 0..49, 15 m/s
    // after. Σ overspeed·dt = 50 · 1 · 0.1 = 5 m, so the score is
    // 1 − 5 / (2.23 · 10) = 0.7757847...
    let map = road(1);
    let mut x = 10.0;
    let h = history(
        (0..101)
            .map(|k| {
                let v = if k < 50 { 16.0 } else { 15.0 };
                let e = ego(x, 0.0, 0.0, v, 0.0);
                x += v * DT;
                (e, vec![])
            })
            .collect(),
    );
    let r = report(&h, &map).speed_limit_compliance;
    assert_eq!(r.violation_steps, 50);
    assert_close(r.max_overspeed, 1.0, 1e-12);
    assert_close(r.overspeed_integral, 5.0, 1e-9);
    assert_close(r.score, 1.0 - 5.0 / 22.3, 1e-12);
    assert_close(r.score, 0.775_784_753_363_228_7, 1e-12);
}

#[test]
fn speed_limit_score_saturates_and_ignores_off_map_steps() {
    let map = road(1);
    // 10 m/s over the whole run: 101 · 10 · 0.1 / 22.3 > 1, so 0.
    let fast = cruise(101, 10.0, 0.0, 25.0, |_| vec![]);
    assert_eq!(report(&fast, &map).speed_limit_compliance.score, 0.0);
    // Off the map (beyond x = 400) there is no limit.
    let off = cruise(20, 500.0, 0.0, 25.0, |_| vec![]);
    let r = report(&off, &map).speed_limit_compliance;
    assert_eq!((r.score, r.violation_steps), (1.0, 0));
}

// ----------------------------------------------------------------- progress

/// Rear-axle states driving straight along y = 0 from `x0` at `v`.
fn straight_states(n: usize, x0: f64, v: f64) -> Vec<AgentState> {
    (0..n)
        .map(|k| AgentState {
            pose: Pose::new(x0 + v * DT * k as f64, 0.0, 0.0),
            v,
        })
        .collect()
}

#[test]
fn progress_ratio_against_the_expert() {
    let map = road(2);
    // The expert drives 50 m in 10 s (101 states).
    let expert = straight_states(101, 20.0, 5.0);
    let half = cruise(101, 20.0, 0.0, 2.5, |_| vec![]);
    let r = evaluate(&half, &map, Some(&expert[..]), &[]);
    let p = r.progress.as_ref().unwrap();
    assert_close(p.ego_progress, 25.0, 1e-9);
    assert_close(p.expert_progress, 50.0, 1e-9);
    assert_close(p.score, 0.5, 1e-12);
    assert_eq!(p.making_progress, 1.0);
    // Weighted part: (5·0.5 + 5 + 4 + 2) / 16.
    assert_close(r.score, 13.5 / 16.0, 1e-12);

    // 9 m of 50: ratio 0.18 < 0.2: not making progress, the score is 0.
    let slow = cruise(101, 20.0, 0.0, 0.9, |_| vec![]);
    let r = evaluate(&slow, &map, Some(&expert[..]), &[]);
    let p = r.progress.as_ref().unwrap();
    assert_close(p.score, 0.18, 1e-9);
    assert_eq!(p.making_progress, 0.0);
    assert_eq!(r.score, 0.0);

    // An expert that moves less than 2 m: the ratio is 1 even for a
    // standing ego.
    let creeping = straight_states(101, 20.0, 0.15);
    let standing = cruise(101, 20.0, 0.0, 0.0, |_| vec![]);
    let r = evaluate(&standing, &map, Some(&creeping[..]), &[]);
    let p = r.progress.as_ref().unwrap();
    assert_close(p.expert_progress, 1.5, 1e-9);
    assert_eq!(p.score, 1.0);

    // Without an expert both progress metrics are unknown.
    let r = evaluate(&half, &map, None, &[]);
    assert!(r.progress.is_none());
    assert_eq!(r.scores.ego_progress_along_expert_route, None);
    assert_eq!(r.score, 1.0);
}

#[test]
fn progress_is_kept_through_a_lane_change() {
    // The ego moves 3.5 m left while covering 30 m; the expert stays in
    // lane 0 and covers 40 m. Progress is measured along lane 0: 30 / 40.
    let map = road(2);
    let expert = straight_states(51, 20.0, 8.0);
    let h = history(
        (0..51)
            .map(|k| {
                let t = k as f64 / 50.0;
                let y = 3.5 * (3.0 * t * t - 2.0 * t * t * t);
                (ego(20.0 + 30.0 * t, y, 0.0, 6.0, 0.0), vec![])
            })
            .collect(),
    );
    let p = evaluate(&h, &map, Some(&expert[..]), &[]).progress.unwrap();
    assert_close(p.ego_progress, 30.0, 1e-9);
    assert_close(p.expert_progress, 40.0, 1e-9);
    assert_close(p.score, 0.75, 1e-12);
}

#[test]
fn progress_follows_the_route_lanes() {
    // Two lanes end to end, the second turning 90° left: lane 0 from
    // (0, 0) to (50, 0), lane 1 from (50, 0) to (50, 50).
    let lane = |id: u32, a: Vec2, b: Vec2, succ: Vec<LaneId>, pred: Vec<LaneId>| Lane {
        id: LaneId(id),
        kind: Default::default(),
        centerline: Polyline::straight(a, b).unwrap(),
        width: 3.5,
        boundaries: None,
        speed_limit: 15.0,
        left: None,
        right: None,
        successors: succ,
        predecessors: pred,
        left_opposite: None,
        merges_into: None,
    };
    let map = LaneGraph::new(MapSpec {
        lanes: vec![
            lane(
                0,
                Vec2::new(0.0, 0.0),
                Vec2::new(50.0, 0.0),
                vec![LaneId(1)],
                vec![],
            ),
            lane(
                1,
                Vec2::new(50.0, 0.0),
                Vec2::new(50.0, 50.0),
                vec![],
                vec![LaneId(0)],
            ),
        ],
        drivable_areas: vec![],
        intersections: vec![],
    })
    .unwrap();
    // The ego's box centre goes from (30, 0) to (50, 20): 20 m on lane 0
    // plus 20 m on lane 1.
    let c = 1.461;
    let h = history(vec![
        (ego(30.0 - c, 0.0, 0.0, 5.0, 0.0), vec![]),
        (
            ego(50.0, 20.0 - c, std::f64::consts::FRAC_PI_2, 5.0, 0.0),
            vec![],
        ),
    ]);
    let expert = [
        AgentState {
            pose: Pose::new(30.0 - c, 0.0, 0.0),
            v: 5.0,
        },
        AgentState {
            pose: Pose::new(50.0, 40.0 - c, std::f64::consts::FRAC_PI_2),
            v: 5.0,
        },
    ];
    for route in [vec![LaneId(0), LaneId(1)], vec![]] {
        let p = evaluate(&h, &map, Some(&expert[..]), &route)
            .progress
            .unwrap();
        assert!(p.route_found);
        assert_close(p.ego_progress, 40.0, 1e-9);
        assert_close(p.expert_progress, 60.0, 1e-9);
        assert_close(p.score, 40.0 / 60.0, 1e-12);
    }
}

// ------------------------------------------------------------------ comfort

/// Straight driving with a given acceleration per step, integrating v and x.
fn accel_profile(accels: &[f64], v0: f64) -> History {
    let (mut x, mut v) = (10.0, v0);
    history(
        accels
            .iter()
            .map(|&a| {
                let e = ego(x, 0.0, 0.0, v, a);
                x += v * DT;
                v += a * DT;
                (e, vec![])
            })
            .collect(),
    )
}

#[test]
fn constant_acceleration_two_passes_and_three_fails() {
    let map = road(1);
    let ok = report(&accel_profile(&[2.0; 60], 5.0), &map).ego_is_comfortable;
    assert_close(ok.min_lon_accel, 2.0, 1e-9);
    assert_close(ok.max_lon_accel, 2.0, 1e-9);
    assert_close(ok.max_abs_lon_jerk, 0.0, 1e-9);
    assert_close(ok.max_abs_jerk, 0.0, 1e-9);
    assert_close(ok.max_abs_yaw_rate, 0.0, 1e-12);
    assert_eq!(ok.score, 1.0);
    let bad = report(&accel_profile(&[3.0; 60], 5.0), &map).ego_is_comfortable;
    assert_close(bad.max_lon_accel, 3.0, 1e-9);
    assert_eq!(bad.violated, vec![ComfortSignal::LonAccel]);
    assert_eq!(bad.score, 0.0);
    // Hard braking at −4.0 m/s² is still within (−4.05, 2.40).
    let brake = report(&accel_profile(&[-4.0; 30], 15.0), &map).ego_is_comfortable;
    assert_eq!(brake.score, 1.0);
}

#[test]
fn a_jerk_spike_fails_on_longitudinal_jerk_alone() {
    // The acceleration steps from −3.6 to +0.6 m/s² (4.2 m/s² at once).
    // Smoothed (window 8) it overshoots by 3/32 of the step on each side,
    // to −3.99375 and 0.99375 m/s², both in bounds; its derivative (window
    // 15, weights k/280) peaks at 4.2 · 1.0044643 = 4.21875 m/s³ > 4.13,
    // the figure scipy's savgol_filter gives for the same signal. The
    // magnitude |a| only falls by 3 m/s², a jerk of 3.0133928571 < 8.37,
    // which nuPlan rounds to 8 decimals.
    let map = road(1);
    let mut a = vec![-3.6; 30];
    a.extend([0.6; 30]);
    let c = report(&accel_profile(&a, 15.0), &map).ego_is_comfortable;
    assert_close(c.min_lon_accel, -3.99375, 1e-9);
    assert_close(c.max_lon_accel, 0.99375, 1e-9);
    assert_close(c.max_abs_lon_jerk, 4.21875, 1e-9);
    assert_close(c.max_abs_jerk, 3.013_392_86, 1e-12);
    assert_eq!(c.violated, vec![ComfortSignal::LonJerk]);
    assert_eq!(c.score, 0.0);
    // Straight, the felt variant reads the same, unrounded.
    let felt = metrics::ego_is_comfortable_as(&accel_profile(&a, 15.0), DT, Felt);
    assert_close(felt.max_abs_lon_jerk, 4.21875, 1e-9);
    assert_close(felt.max_abs_jerk, 3.013_392_857_142_857, 1e-9);
    assert_eq!(felt.violated, vec![ComfortSignal::LonJerk]);
    // Half the step (2.1 m/s²) stays within every bound.
    let mut a = vec![-1.5; 30];
    a.extend([0.6; 30]);
    let c = report(&accel_profile(&a, 15.0), &map).ego_is_comfortable;
    assert_close(c.max_abs_lon_jerk, 2.109_375, 1e-9);
    assert_eq!(c.score, 1.0);
}

#[test]
fn straight_braking_at_three_reads_the_same_in_both_definitions() {
    // 40 steps at −3 m/s² from 15 m/s, no steering: ω = α = 0, so nuPlan's
    // x acceleration is a = −3 and its magnitude |a| = 3, constant, jerks 0;
    // the felt variant's a − r·ω² and |(a_x, a_y)| are the same numbers.
    let h = accel_profile(&[-3.0; 40], 15.0);
    for definition in [NuPlan, Felt] {
        let s = metrics::comfort::comfort_signals(&h, DT, definition);
        assert_eq!(s.lon_accel.len(), 40);
        for k in 0..40 {
            assert_close(s.lon_accel[k], -3.0, 1e-9);
            assert_close(s.lat_accel[k], 0.0, 1e-12);
            assert_close(s.lon_jerk[k], 0.0, 1e-9);
            assert_close(s.jerk[k], 0.0, 1e-9);
            assert_close(s.yaw_rate[k], 0.0, 1e-12);
        }
        let c = metrics::ego_is_comfortable_as(&h, DT, definition);
        assert_eq!(c.definition, definition);
        assert_close(c.min_lon_accel, -3.0, 1e-9);
        assert_eq!(c.score, 1.0);
    }
    // −4.1 m/s² is beyond −4.05 in both.
    let h = accel_profile(&[-4.1; 40], 20.0);
    for definition in [NuPlan, Felt] {
        let c = metrics::ego_is_comfortable_as(&h, DT, definition);
        assert_eq!(c.violated, vec![ComfortSignal::LonAccel]);
    }
}

/// Constant speed `v` on a circle at yaw rate `w` for `n` steps, with the
/// steering angle the bicycle needs for it, `tan δ = w·L / v`.
fn circle(n: usize, v: f64, w: f64) -> History {
    let r = v / w;
    let steer = (w * P.wheelbase / v).atan();
    history(
        (0..n)
            .map(|k| {
                let t = k as f64 * DT;
                let h = point_sim::geometry::wrap_angle(w * t);
                let mut e = ego(r * (w * t).sin(), r * (1.0 - (w * t).cos()), h, v, 0.0);
                e.steer = steer;
                (e, vec![])
            })
            .collect(),
    )
}

#[test]
fn yaw_rate_and_lateral_acceleration_on_circles() {
    // 10 s at 0.5 rad/s and 5 m/s: the heading wraps past π, the yaw rate
    // stays 0.5 and the yaw acceleration 0 in both definitions.
    //
    // nuPlan: the recorded ω = v·tanδ/L = 0.5, α = 0; `get_acceleration_
    // shifted` puts +r·ω² = 1.461 · 0.25 = 0.36525 m/s² on x and nothing on
    // y, so the lateral acceleration reads 0. The magnitude |a| is 0.
    //
    // Felt: a_x = a − r·ω² = −0.36525, a_y = v·ω = 2.5 m/s², magnitude
    // hypot(0.36525, 2.5), constant, so no jerk.
    let h = circle(101, 5.0, 0.5);
    let c = metrics::ego_is_comfortable(&h, DT);
    assert_eq!(c.definition, NuPlan);
    assert_close(c.max_abs_yaw_rate, 0.5, 1e-9);
    assert_close(c.max_abs_yaw_accel, 0.0, 1e-9);
    assert_eq!(c.max_abs_lat_accel, 0.0);
    assert_close(c.min_lon_accel, 0.36525, 1e-12);
    assert_close(c.max_lon_accel, 0.36525, 1e-12);
    assert_close(c.max_abs_jerk, 0.0, 1e-12);
    assert_eq!(c.score, 1.0);
    let f = metrics::ego_is_comfortable_as(&h, DT, Felt);
    assert_close(f.max_abs_yaw_rate, 0.5, 1e-9);
    assert_close(f.max_abs_lat_accel, 2.5, 1e-9);
    assert_close(f.min_lon_accel, -0.36525, 1e-9);
    assert_close(f.max_abs_jerk, 0.0, 1e-9);
    assert_eq!(f.score, 1.0);
    // 1 rad/s at 2 m/s: the yaw rate alone is too high, in both; nuPlan's
    // x acceleration is r·ω² = 1.461.
    let h = circle(60, 2.0, 1.0);
    let c = metrics::ego_is_comfortable(&h, DT);
    assert_close(c.max_abs_yaw_rate, 1.0, 1e-9);
    assert_close(c.max_lon_accel, 1.461, 1e-12);
    assert_eq!(c.violated, vec![ComfortSignal::YawRate]);
    let f = metrics::ego_is_comfortable_as(&h, DT, Felt);
    assert_eq!(f.violated, vec![ComfortSignal::YawRate]);
    // 0.5 rad/s at 10 m/s: 5 m/s² sideways. nuPlan never sees it (lateral
    // 0): comfortable. Felt: beyond 4.89; at 0.45 rad/s (4.5 m/s²) fine.
    let h = circle(60, 10.0, 0.5);
    let c = metrics::ego_is_comfortable(&h, DT);
    assert_eq!(c.max_abs_lat_accel, 0.0);
    assert_eq!(c.score, 1.0);
    let f = metrics::ego_is_comfortable_as(&h, DT, Felt);
    assert_close(f.max_abs_lat_accel, 5.0, 1e-9);
    assert_eq!(f.violated, vec![ComfortSignal::LatAccel]);
    let f = metrics::ego_is_comfortable_as(&circle(60, 10.0, 0.45), DT, Felt);
    assert_eq!(f.score, 1.0);
    // The report carries both; the score follows nuPlan's.
    let r = report(&circle(60, 10.0, 0.5), &road(1));
    assert_eq!(r.ego_is_comfortable.score, 1.0);
    assert_eq!(r.ego_is_comfortable_felt.score, 0.0);
    assert_eq!(r.scores.ego_is_comfortable, 1.0);
}

#[test]
fn nuplan_puts_the_angular_acceleration_term_on_the_longitudinal_axis() {
    // 10 m/s straight along x, then from step 20 on the steering angle for
    // ω = 0.2 rad/s (tan δ = 0.2·L/10), headings integrated as the bicycle
    // does. nuPlan's raw x acceleration: 0 before step 20; at step 20
    // r·ω² + r·α with α = 0.2 / 0.1 = 2 rad/s², i.e. 0.05844 + 2.922; after
    // it r·ω² = 0.05844. Smoothed (window 8, weights [−3, 3, 7, 9, 9, 7, 3,
    // −3]/32 on samples i−3..i+4), it peaks at i = 20:
    // 2.922·9/32 + 0.05844·(9+9+7+3−3)/32 = 0.8218125 + 0.04565625
    // = 0.86746875 m/s². Lateral: 0.
    let v = 10.0;
    let steer = (0.2 * P.wheelbase / v).atan();
    let mut heading = 0.0;
    let mut steps = Vec::new();
    for k in 0..40 {
        let mut e = ego(10.0 + v * DT * k as f64, 0.0, heading, v, 0.0);
        if k >= 20 {
            e.steer = steer;
        }
        heading += v * e.steer.tan() / P.wheelbase * DT;
        steps.push((e, vec![]));
    }
    let h = history(steps);
    let s = metrics::comfort::comfort_signals(&h, DT, NuPlan);
    let (k_max, max) = s
        .lon_accel
        .iter()
        .copied()
        .enumerate()
        .fold((0, f64::MIN), |m, (k, x)| if x > m.1 { (k, x) } else { m });
    assert_eq!(k_max, 20);
    assert_close(max, 0.867_468_75, 1e-8);
    assert!(s.lat_accel.iter().all(|&y| y == 0.0));
    // Long after the step, the steady r·ω² (the positions are straight,
    // only the recorded state turns: nuPlan reads the state).
    assert_close(s.lon_accel[32], 0.05844, 1e-8);
}

// ------------------------------------------------------------- whole report

#[test]
fn closed_loop_score_of_a_hand_made_report() {
    // no_ego_at_fault_collisions 0.5 (one cone), making progress,
    // direction 1, drivable 1; progress 0.6, TTC 1, speed 0.9, comfort 0:
    // 0.5 · (5·0.6 + 5 + 4·0.9 + 0) / 16 = 0.5 · 11.6 / 16 = 0.3625.
    let s = MetricScores {
        no_ego_at_fault_collisions: 0.5,
        drivable_area_compliance: 1.0,
        ego_is_making_progress: Some(1.0),
        driving_direction_compliance: 1.0,
        ego_progress_along_expert_route: Some(0.6),
        time_to_collision_within_bound: 1.0,
        speed_limit_compliance: 0.9,
        ego_is_comfortable: 0.0,
    };
    assert_close(s.closed_loop_score(), 0.3625, 1e-12);
}

#[test]
fn reports_serialize_without_non_finite_numbers_and_round_trip() {
    let map = road(1);
    let expert = straight_states(11, 50.0, 10.0);
    let r = evaluate(&closing(9.45), &map, Some(&expert[..]), &[]);
    let json = serde_json::to_string(&r).unwrap();
    assert!(!json.contains("NaN") && !json.contains("inf"));
    let back: MetricReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back, r);
    assert_eq!(r.steps, 11);
    assert_close(r.duration, 1.0, 1e-12);
}

#[test]
fn an_empty_history_evaluates_without_panicking() {
    let map = road(1);
    let r = evaluate(&History::default(), &map, Some(&[][..]), &[]);
    assert_eq!(r.steps, 0);
    assert_eq!(r.score, 1.0);
    // Unknown route lanes are skipped, not looked up.
    let r = evaluate(&closing(20.0), &map, Some(&[][..]), &[LaneId(99)]);
    assert!(r.progress.unwrap().route_found);
}

// ------------------------------------------------- through the simulator

/// A 2-lane road, the ego at 10 m/s from rear axle x = 20 with no command,
/// the expert doing the same, plus `agents`; runs 8 s non-reactively.
fn simulate(agents: Vec<point_sim::agent::AgentSpec>) -> (History, LaneGraph, Vec<AgentState>) {
    use point_sim::scenario::{EgoSpec, FORMAT_VERSION, Scenario};
    use point_sim::simulation::{Simulation, TrafficMode};
    let expert = straight_states(81, 20.0, 10.0);
    let scenario = Scenario {
        version: FORMAT_VERSION,
        name: "metrics".into(),
        map: straight_road(2, 3.5, 400.0, 15.0),
        ego: EgoSpec {
            initial: ego(20.0, 0.0, 0.0, 10.0, 0.0),
            vehicle: P,
        },
        agents,
        expert: Some(expert.clone()),
        route: vec![LaneId(0)],
        duration: 8.0,
        pois: vec![],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: Default::default(),
    };
    let map = scenario.build_map().unwrap();
    let mut sim = Simulation::from_scenario(scenario, TrafficMode::NonReactive).unwrap();
    while !sim.is_done() {
        sim.step(Default::default());
    }
    (sim.into_history(), map, expert)
}

fn recorded(
    id: u32,
    kind: AgentKind,
    size: (f64, f64),
    states: Vec<AgentState>,
) -> point_sim::agent::AgentSpec {
    point_sim::agent::AgentSpec {
        id,
        kind,
        length: size.0,
        width: size.1,
        policy: Default::default(),
        idm: None,
        recording: point_sim::agent::Recording {
            start_step: 0,
            states,
        },
    }
}

#[test]
fn a_clean_simulated_run_scores_one() {
    // A leader 30 m ahead at the same speed in the ego's lane, and a car
    // in lane 1: nothing happens, every metric is perfect.
    let (h, map, expert) = simulate(vec![
        recorded(
            1,
            AgentKind::Vehicle,
            (4.8, 2.0),
            straight_states(81, 60.0, 10.0),
        ),
        recorded(
            2,
            AgentKind::Truck,
            (10.0, 2.5),
            (0..81)
                .map(|k| AgentState {
                    pose: Pose::new(30.0 + 1.2 * k as f64, 3.5, 0.0),
                    v: 12.0,
                })
                .collect(),
        ),
    ]);
    assert_eq!(h.observations.len(), 81);
    let r = evaluate(&h, &map, Some(&expert[..]), &[LaneId(0)]);
    assert!(r.no_ego_at_fault_collisions.events.is_empty());
    let p = r.progress.as_ref().unwrap();
    assert_close(p.ego_progress, 80.0, 1e-9);
    assert_close(p.expert_progress, 80.0, 1e-9);
    assert_eq!(r.scores.ego_is_making_progress, Some(1.0));
    assert_eq!(r.ego_is_comfortable.violated, vec![]);
    assert_eq!(r.score, 1.0);
}

#[test]
fn a_simulated_ego_driving_into_a_cone_is_at_fault() {
    // A cone at x = 60 (near face 59.5); the ego's front bumper is at
    // 24.049 + k m at step k, so it first touches at step 36.
    let cone = vec![
        AgentState {
            pose: Pose::new(60.0, 0.0, 0.0),
            v: 0.0,
        };
        81
    ];
    let (h, map, expert) = simulate(vec![recorded(5, AgentKind::StaticObject, (1.0, 1.0), cone)]);
    let r = evaluate(&h, &map, Some(&expert[..]), &[]);
    let c = &r.no_ego_at_fault_collisions;
    assert_eq!(c.events.len(), 1);
    assert_eq!((c.events[0].step, c.events[0].track_id), (36, 5));
    assert_eq!(c.events[0].collision_type, CollisionType::StoppedTrack);
    assert_eq!(c.score, 0.5);
    // TTC 0 at the collision; before it, 0.1 s at step 35 (0.451 m left).
    let t = &r.time_to_collision_within_bound;
    assert_eq!((t.min_ttc, t.min_ttc_step), (Some(0.0), Some(36)));
    assert_eq!(t.steps_below_bound, 10);
    // 0.5 · (5 + 0 + 4 + 2) / 16.
    assert_close(r.score, 0.5 * 11.0 / 16.0, 1e-12);
}
