//! Tests 2 and 3 (lane changes), closed loop through the LQR tracker on a
//! straight 3-lane road (lanes 3.5 m wide, limit 20 m/s, ego in the middle
//! lane 1 at 15 m/s):
//!
//! * a free change to the left completes (status Done) within 3–7 s, with a
//!   peak lateral acceleration v²·tanδ/L ≤ 2.5 m/s², ending within 0.3 m of
//!   the target centerline; the same to the right;
//! * with a faster car alongside in the target lane the planner reports
//!   Blocked and stays in its lane; once the car has passed, the change
//!   completes, without coming near it;
//! * a gap that closes before the ego crosses the lane line (a car from
//!   behind accelerating hard) aborts the change back to the original lane,
//!   and the change is made once that car has gone by;
//! * without a lane on that side the planner keeps lane, Blocked.

mod mpc_common;

use mpc_common::{
    EGO, centre_offset, cruising_car, drive, lateral_accel, min_clearance, scenario, scripted_car,
};
use point_planners::{PlannerCommand, PlannerStatus};
use point_sim::lane_graph::straight_road;
use point_sim::{EgoState, LaneGraph, LaneId, Pose};

const W: f64 = 3.5;
const V: f64 = 15.0;
const EGO_X: f64 = 50.0;

fn road() -> (point_sim::MapSpec, LaneGraph) {
    let spec = straight_road(3, W, 2000.0, 20.0);
    let map = LaneGraph::new(spec.clone()).unwrap();
    (spec, map)
}

fn ego_in(lane: usize) -> EgoState {
    EgoState::at(Pose::new(EGO_X, lane as f64 * W, 0.0), V)
}

/// Time of the first Done, and the run's peak |lateral acceleration|.
fn summary(log: &[mpc_common::Tick], sim: &point_sim::Simulation) -> (Option<f64>, f64) {
    let done = log
        .iter()
        .find(|t| t.status() == PlannerStatus::Done)
        .map(|t| t.t);
    let peak = sim
        .history()
        .observations
        .iter()
        .map(|o| lateral_accel(&o.ego).abs())
        .fold(0.0, f64::max);
    (done, peak)
}

fn free_change(cmd: PlannerCommand, target: LaneId) {
    let (spec, map) = road();
    let (log, sim) = drive(scenario(spec, ego_in(1), vec![], 20.0), 150, |_, _, _| cmd);
    let (done, peak) = summary(&log, &sim);
    let end = sim.ego();
    let offset = centre_offset(&map, target, end);
    eprintln!(
        "{cmd:?}: done at {done:?} s, peak lateral accel {peak:.2} m/s², final offset {offset:+.3} m, final v {:.2}",
        end.v
    );
    let done = done.expect("the change completes");
    assert!((3.0..=7.0).contains(&done), "done after {done} s");
    assert!(peak <= 2.5, "peak lateral acceleration {peak}");
    assert!(offset.abs() <= 0.3, "final offset {offset}");
    // Done is kept, and the ego stays in the target lane afterwards.
    let after: Vec<_> = log.iter().filter(|t| t.t >= done).collect();
    assert!(after.iter().all(|t| t.status() == PlannerStatus::Done));
    assert!(
        after
            .iter()
            .all(|t| t.scene.current.as_ref().unwrap().lane == target)
    );
    // Never Blocked on a free road.
    assert!(log.iter().all(|t| t.status() != PlannerStatus::Blocked));
}

#[test]
fn free_left_change_completes_smoothly() {
    free_change(
        PlannerCommand::ChangeLeft {
            target_speed: Some(V),
        },
        LaneId(2),
    );
}

#[test]
fn free_right_change_completes_smoothly() {
    free_change(
        PlannerCommand::ChangeRight {
            target_speed: Some(V),
        },
        LaneId(0),
    );
}

#[test]
fn blocked_change_waits_for_the_car_alongside_to_pass() {
    let (spec, map) = road();
    // A car in lane 2 level with the ego's box centre, 3 m/s faster.
    let centre_s = EGO_X + EGO.rear_axle_to_center;
    let car = cruising_car(9, &map, LaneId(2), centre_s, V + 3.0, 300);
    let cmd = PlannerCommand::ChangeLeft {
        target_speed: Some(V),
    };
    let (log, sim) = drive(
        scenario(spec, ego_in(1), vec![car], 30.0),
        250,
        |_, _, _| cmd,
    );
    let blocked: Vec<_> = log
        .iter()
        .take_while(|t| t.status() == PlannerStatus::Blocked)
        .collect();
    let first_move = log
        .iter()
        .position(|t| t.status() != PlannerStatus::Blocked)
        .expect("the change starts eventually");
    let (done, peak) = summary(&log, &sim);
    // The car's gap when the change started (front bumper to its rear).
    let start_gap = log[first_move]
        .scene
        .gap(point_sim::LaneSlot::Left, point_sim::Side::Front);
    let max_drift = blocked
        .iter()
        .map(|t| centre_offset(&map, LaneId(1), &t.obs.ego).abs())
        .fold(0.0, f64::max);
    let clearance = min_clearance(&sim);
    eprintln!(
        "blocked for {:.1} s (drift {max_drift:.3} m), started with front gap {start_gap:.1} m, done at {done:?}, peak {peak:.2}, min clearance {clearance:.2} m",
        blocked.len() as f64 * 0.1
    );
    // Alongside: the gap is negative, the planner waits in lane. The car
    // needs (5.176/2 + 4.8/2 + 3 m) / 3 m/s ≈ 2.7 s to clear a 3 m gap.
    assert!(blocked.len() >= 25, "blocked only {} ticks", blocked.len());
    assert!(
        blocked
            .iter()
            .all(|t| t.scene.current.as_ref().unwrap().lane == LaneId(1))
    );
    assert!(max_drift < 0.1, "drifted {max_drift} m while blocked");
    assert!(blocked.iter().all(|t| {
        t.plan
            .info
            .note
            .as_deref()
            .is_some_and(|n| n.contains("gap unsafe"))
    }));
    assert!(start_gap >= 3.0, "started with a gap of {start_gap} m");
    let done = done.expect("the change completes after the car passed");
    assert!(done - first_move as f64 * 0.1 <= 7.0);
    assert_eq!(sim_lane(&map, sim.ego()), LaneId(2));
    assert!(peak <= 2.5);
    assert!(clearance > 1.0, "came within {clearance} m of the car");
}

fn sim_lane(map: &LaneGraph, ego: &EgoState) -> LaneId {
    map.lane_at(&ego.center(&EGO)).unwrap().lane
}

#[test]
fn change_aborts_when_the_gap_closes_before_crossing() {
    let (spec, map) = road();
    // A car 40 m behind in lane 2 at the ego's speed (gap accepted), which
    // after 0.5 s accelerates at 6 m/s² up to 30 m/s.
    let s0 = EGO_X + EGO.rear_axle_to_center - 40.0;
    let car = scripted_car(5, &map, LaneId(2), 300, |t| {
        let t1 = (t - 0.5).max(0.0);
        let tb = t1.min((30.0 - V) / 6.0);
        let s = s0 + V * t + 0.5 * 6.0 * tb * tb + 6.0 * tb * (t1 - tb);
        (s, V + 6.0 * tb)
    });
    let cmd = PlannerCommand::ChangeLeft {
        target_speed: Some(V),
    };
    let (log, sim) = drive(
        scenario(spec, ego_in(1), vec![car], 20.0),
        150,
        |_, _, _| cmd,
    );
    assert_eq!(
        log[0].status(),
        PlannerStatus::Running,
        "gap accepted at first"
    );
    let abort = log
        .iter()
        .position(|t| {
            t.plan
                .info
                .note
                .as_deref()
                .is_some_and(|n| n.starts_with("aborting"))
        })
        .expect("the change is aborted");
    // The car overtakes the ego at about 4.1 s; until then (4.5 s) the ego
    // stays in lane 1, and the centre never crosses the lane line (1.75 m).
    let before: Vec<_> = log.iter().filter(|t| t.t < 4.5).collect();
    let max_left = before
        .iter()
        .map(|t| centre_offset(&map, LaneId(1), &t.obs.ego))
        .fold(f64::NEG_INFINITY, f64::max);
    let back = centre_offset(&map, LaneId(1), &log[45].obs.ego);
    eprintln!(
        "abort at {:.1} s: {:?}; max offset toward lane 2 {max_left:.2} m, at 4.5 s {back:+.3} m, clearance {:.2}",
        log[abort].t,
        log[abort].plan.info.note,
        min_clearance(&sim)
    );
    assert!(log[abort].t < 2.0);
    assert!(
        before[abort..]
            .iter()
            .all(|t| t.status() == PlannerStatus::Blocked)
    );
    assert!(max_left < W / 2.0, "crossed: {max_left}");
    assert!(back.abs() < 0.3, "not back in lane: {back}");
    assert!(min_clearance(&sim) > 0.5);
    // The command still stands: once the car is ahead and far enough, the
    // change is made after all.
    assert!(log.iter().any(|t| t.status() == PlannerStatus::Done));
    assert_eq!(sim_lane(&map, sim.ego()), LaneId(2));
}

#[test]
fn no_lane_on_that_side_keeps_lane_blocked() {
    let (spec, map) = road();
    let cmd = PlannerCommand::ChangeLeft { target_speed: None };
    let (log, sim) = drive(scenario(spec, ego_in(2), vec![], 10.0), 30, |_, _, _| cmd);
    assert!(log.iter().all(|t| t.status() == PlannerStatus::Blocked
        && t.plan.info.note.as_deref() == Some("no left lane")));
    assert!(centre_offset(&map, LaneId(2), sim.ego()).abs() < 0.05);
}
