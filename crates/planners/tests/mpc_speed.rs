//! Tests 4 and 6 (speed planners), closed loop through the LQR tracker on a
//! straight road:
//!
//! * Decelerate to a stop with `stop_at` stops with the **front bumper**
//!   within 1.0 m of the point (the point projected onto the lane), never
//!   passes it by more than that, and the speed is never negative; Done is
//!   reported once stopped;
//! * Decelerate to a lower speed reaches it (Done) and holds it;
//! * Accelerate asks for more than the limit: the speed never exceeds the
//!   limit, reaches it, and Done is reported;
//! * a slower leader blocks Accelerate.

mod mpc_common;

use mpc_common::{EGO, cruising_car, drive, scenario};
use point_planners::{PlannerCommand, PlannerStatus};
use point_sim::lane_graph::straight_road;
use point_sim::{EgoState, LaneGraph, LaneId, Pose, Vec2};

fn front_bumper_x(ego: &EgoState) -> f64 {
    ego.pose.x + (EGO.rear_axle_to_center + EGO.length / 2.0) * ego.pose.heading.cos()
}

#[test]
fn decelerate_stops_at_the_point() {
    let spec = straight_road(2, 3.5, 1000.0, 20.0);
    // 15 m/s, front bumper at x ≈ 54; stop point 80 m ahead of it, beside
    // the lane (projected onto it).
    let ego = EgoState::at(Pose::new(50.0, 0.0, 0.0), 15.0);
    let stop = Vec2::new(front_bumper_x(&ego) + 80.0, -1.0);
    let cmd = PlannerCommand::Decelerate {
        target_speed: 0.0,
        decel: 2.0,
        stop_at: Some(stop),
    };
    let (log, sim) = drive(scenario(spec, ego, vec![], 20.0), 200, |_, _, _| cmd);
    let obs = &sim.history().observations;
    let min_v = obs.iter().map(|o| o.ego.v).fold(f64::INFINITY, f64::min);
    let max_front = obs
        .iter()
        .map(|o| front_bumper_x(&o.ego))
        .fold(f64::NEG_INFINITY, f64::max);
    let end = sim.ego();
    let miss = front_bumper_x(end) - stop.x;
    let max_decel = obs.iter().map(|o| -o.ego.a).fold(0.0, f64::max);
    let done_at = log
        .iter()
        .find(|t| t.status() == PlannerStatus::Done)
        .map(|t| t.t);
    eprintln!(
        "stop_at: final front bumper {miss:+.3} m from the point, furthest {:+.3} m, min v {min_v:.4}, max decel {max_decel:.2}, done at {done_at:?}",
        max_front - stop.x
    );
    assert!(min_v >= 0.0, "negative speed {min_v}");
    assert!(end.v < 0.05, "not stopped: {}", end.v);
    assert!(miss.abs() <= 1.0, "stopped {miss} m from the point");
    assert!(
        max_front - stop.x <= 1.0,
        "passed the point by {}",
        max_front - stop.x
    );
    // From 15 m/s over 80 m the average deceleration is only 15²/160 = 1.4.
    assert!(max_decel < 3.0, "braked at {max_decel}");
    let done_at = done_at.expect("Done once stopped");
    assert!(
        log.iter()
            .filter(|t| t.t >= done_at)
            .all(|t| t.status() == PlannerStatus::Done)
    );
    assert!(
        log.iter()
            .filter(|t| t.t < done_at)
            .all(|t| t.status() == PlannerStatus::Running)
    );
}

#[test]
fn decelerate_to_a_lower_speed_and_hold_it() {
    let spec = straight_road(1, 3.5, 1000.0, 20.0);
    let ego = EgoState::at(Pose::new(50.0, 0.0, 0.0), 15.0);
    let cmd = PlannerCommand::Decelerate {
        target_speed: 8.0,
        decel: 1.5,
        stop_at: None,
    };
    let (log, sim) = drive(scenario(spec, ego, vec![], 20.0), 150, |_, _, _| cmd);
    let done_at = log
        .iter()
        .find(|t| t.status() == PlannerStatus::Done)
        .unwrap()
        .t;
    let v_end = sim.ego().v;
    let min_v = sim
        .history()
        .observations
        .iter()
        .map(|o| o.ego.v)
        .fold(f64::INFINITY, f64::min);
    eprintln!("decelerate 15 → 8 at 1.5: done at {done_at:.1} s, end {v_end:.3}, min {min_v:.3}");
    // 7 m/s at 1.5 m/s² takes 4.7 s, plus the tracker's lag.
    assert!((4.0..7.0).contains(&done_at), "done at {done_at}");
    // Held a hair under the target (the reference keeps 0.05 m/s below the
    // cap); the tracker, following the speed 1 s ahead, undershoots the end
    // of the ramp by a few tenths at most.
    assert!((v_end - 8.0).abs() < 0.15, "holds {v_end}");
    assert!(min_v > 7.6, "undershot to {min_v}");
}

#[test]
fn accelerate_never_exceeds_the_limit() {
    let limit = 15.0;
    let spec = straight_road(1, 3.5, 1500.0, limit);
    let ego = EgoState::at(Pose::new(50.0, 0.0, 0.0), 8.0);
    let cmd = PlannerCommand::Accelerate {
        target_speed: 25.0,
        accel: 2.0,
    };
    let (log, sim) = drive(scenario(spec, ego, vec![], 30.0), 250, |_, _, _| cmd);
    let max_v = sim
        .history()
        .observations
        .iter()
        .map(|o| o.ego.v)
        .fold(0.0, f64::max);
    let max_a = sim
        .history()
        .observations
        .iter()
        .map(|o| o.ego.a)
        .fold(0.0, f64::max);
    let max_planned = log
        .iter()
        .flat_map(|t| t.plan.trajectory.points.iter().map(|p| p.v))
        .fold(0.0, f64::max);
    let done_at = log
        .iter()
        .find(|t| t.status() == PlannerStatus::Done)
        .map(|t| t.t);
    eprintln!(
        "accelerate 8 → 25 (limit {limit}): max v {max_v:.4}, max planned {max_planned:.4}, max a {max_a:.2}, done at {done_at:?}"
    );
    assert!(max_v <= limit, "speed {max_v} over the limit");
    assert!(max_planned <= limit + 1e-6, "planned {max_planned}");
    assert!(max_a <= 2.0 + 1e-6, "accelerated at {max_a}");
    assert!(sim.ego().v > limit - 0.3);
    // 6.7 m/s (to the limit less the 0.3 m/s tolerance) at 2 m/s² takes
    // 3.35 s; the tracker follows the speed about 1 s late and approaches
    // the cap exponentially, so allow up to 8 s.
    let done_at = done_at.expect("Done at the limit");
    assert!((3.35..8.0).contains(&done_at), "done at {done_at}");
}

#[test]
fn slower_leader_blocks_accelerate() {
    let spec = straight_road(1, 3.5, 1500.0, 20.0);
    let map = LaneGraph::new(spec.clone()).unwrap();
    let lead = cruising_car(3, &map, LaneId(0), 90.0, 10.0, 300);
    let ego = EgoState::at(Pose::new(50.0, 0.0, 0.0), 10.0);
    let cmd = PlannerCommand::Accelerate {
        target_speed: 18.0,
        accel: 1.5,
    };
    let (log, sim) = drive(scenario(spec, ego, vec![lead], 30.0), 200, |_, _, _| cmd);
    let last = log.last().unwrap();
    eprintln!(
        "behind a 10 m/s leader: status {:?}, v {:.2}, note {:?}",
        last.status(),
        sim.ego().v,
        last.plan.info.note
    );
    assert_eq!(last.status(), PlannerStatus::Blocked);
    assert!(sim.ego().v < 10.5);
    assert!(mpc_common::min_clearance(&sim) > 5.0);
}
