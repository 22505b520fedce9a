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

/// Six 4.8 m cars in lane 2, box centres 10 m apart (5.2 m bumper gaps:
/// no gap a change could take), the middle of the platoon at `mid` from
/// the ego's box centre, all at `v`.
fn platoon(map: &LaneGraph, mid: f64, v: f64) -> Vec<point_sim::AgentSpec> {
    let centre_s = EGO_X + EGO.rear_axle_to_center;
    (0..6)
        .map(|i| {
            let s0 = centre_s + mid - 25.0 + 10.0 * i as f64;
            cruising_car(20 + i, &map.clone(), LaneId(2), s0, v, 400)
        })
        .collect()
}

/// Smallest box distance to any agent from tick `from` on (m).
fn clearance_from(log: &[mpc_common::Tick], from: usize) -> f64 {
    log[from..]
        .iter()
        .flat_map(|t| {
            let ego = t.obs.ego.bounding_box(&EGO);
            t.obs
                .agents
                .iter()
                .map(move |a| ego.distance(&a.bounding_box()))
                .collect::<Vec<_>>()
        })
        .fold(f64::INFINITY, f64::min)
}

/// First tick that is not Blocked, and the ego's speed range while Blocked.
fn blocked_phase(log: &[mpc_common::Tick]) -> (usize, f64, f64) {
    let first = log
        .iter()
        .position(|t| t.status() != PlannerStatus::Blocked)
        .expect("the change starts");
    let speeds = log[..first].iter().map(|t| t.obs.ego.v);
    let lo = speeds.clone().fold(f64::INFINITY, f64::min);
    let hi = speeds.fold(0.0, f64::max);
    (first, lo, hi)
}

#[test]
fn blocked_change_drops_back_to_the_gap_behind_a_platoon() {
    let (spec, map) = road();
    // The platoon alongside at the ego's (and the command's) 15 m/s: at a
    // constant speed no gap would ever come. The open gap behind it is
    // the only one: the last car's rear bumper is 25 + 2.4 m behind the
    // ego's centre, the rear-row clearance 2 + 0.6·15 + 1 = 12 m, so the
    // ego's centre aims 25 + 2.4 + 12 + 2.588 = 42 m back, dropping back
    // at up to 5 m/s (10 m/s absolute).
    let cars = platoon(&map, 0.0, V);
    let cmd = PlannerCommand::ChangeLeft {
        target_speed: Some(V),
    };
    let (log, sim) = drive(scenario(spec, ego_in(1), cars, 40.0), 380, |_, _, _| cmd);
    let (first, lo, hi) = blocked_phase(&log);
    let (done, peak) = summary(&log, &sim);
    let clearance = min_clearance(&sim);
    let change_clearance = clearance_from(&log, first);
    eprintln!(
        "blocked {:.1} s, speed {lo:.2}..{hi:.2} m/s, clearance {clearance:.2} m, from the change on {change_clearance:.2} m, done at {done:?}, peak {peak:.2}",
        first as f64 * 0.1
    );
    // It slowed down towards 10 m/s, but not below it (5 m/s under the
    // platoon) nor above the command's 15 m/s.
    assert!(lo < 11.0, "did not drop back (min speed {lo})");
    assert!(lo > 9.5, "slowed down too far ({lo} m/s)");
    assert!(hi < V + 0.1, "sped up to {hi} m/s");
    // The notes say so.
    // After SEEK_AFTER = 2 s of waiting at the normal speed.
    assert!(log[20..first].iter().all(|t| {
        t.plan
            .info
            .note
            .as_deref()
            .is_some_and(|n| n.contains("lining up with the gap behind"))
    }));
    // 2 s of waiting, then 42 m at ≤ 5 m/s with 5 s of ramping: the
    // change starts after 10.4..22 s and completes within 7 s more.
    let start = first as f64 * 0.1;
    assert!(
        (10.4..=22.0).contains(&start),
        "change started at {start} s"
    );
    let done = done.expect("the change completes");
    assert!(done - start <= 7.0, "done {done} s, started {start} s");
    assert_eq!(sim_lane(&map, sim.ego()), LaneId(2));
    // Behind the whole platoon, and never near it.
    let ego_s = map.lane(LaneId(2)).to_frenet(&sim.ego().center(&EGO)).s;
    let last_s = map
        .lane(LaneId(2))
        .to_frenet(
            &sim.latest()
                .agents
                .iter()
                .find(|a| a.id == 20)
                .unwrap()
                .pose,
        )
        .s;
    assert!(ego_s < last_s - 2.4 - 2.588 - 3.0, "not behind the platoon");
    assert!(peak <= 2.5);
    // Side by side in the next lane while waiting: 3.5 - (2.0 + 1.9) / 2
    // ≈ 1.5 m; from the change on the platoon is ahead or behind.
    assert!(clearance > 1.2, "came within {clearance} m of the platoon");
    assert!(
        change_clearance > 5.0,
        "came within {change_clearance} m of the platoon during the change"
    );
}

#[test]
fn blocked_change_catches_up_with_the_gap_ahead_within_the_limit() {
    let (spec, map) = road();
    // A 12 m/s platoon alongside, its middle 15 m behind the ego's
    // centre (cars from 40 m behind to 10 m ahead): the open gap ahead of
    // its first car (aim 10 + 2.4 + 2 + 0.6·12 + 1 + 2.588 = 25.2 m ahead)
    // is lined up far sooner (≈ 6.8 s at up to 8 m/s faster) than the one
    // behind (55.2 m back, ≈ 13 s at 5 m/s slower): the ego speeds up, to
    // the 20 m/s limit at most.
    let cars = platoon(&map, -15.0, 12.0);
    let mut ego = ego_in(1);
    ego.v = 12.0;
    let cmd = PlannerCommand::ChangeLeft { target_speed: None };
    let (log, sim) = drive(scenario(spec, ego, cars, 40.0), 300, |_, _, _| cmd);
    let (first, lo, hi) = blocked_phase(&log);
    let (done, peak) = summary(&log, &sim);
    let clearance = min_clearance(&sim);
    let change_clearance = clearance_from(&log, first);
    let vmax = sim
        .history()
        .observations
        .iter()
        .map(|o| o.ego.v)
        .fold(0.0, f64::max);
    eprintln!(
        "blocked {:.1} s, speed {lo:.2}..{hi:.2} m/s, max {vmax:.2}, clearance {clearance:.2} m, from the change on {change_clearance:.2} m, done at {done:?}, peak {peak:.2}",
        first as f64 * 0.1
    );
    // After SEEK_AFTER = 2 s of waiting at the normal speed.
    assert!(log[20..first].iter().all(|t| {
        t.plan
            .info
            .note
            .as_deref()
            .is_some_and(|n| n.contains("lining up with the gap ahead"))
    }));
    assert!(lo > 11.9, "slowed down to {lo} m/s");
    assert!(vmax <= 20.0 + 0.05, "over the limit: {vmax} m/s");
    let start = first as f64 * 0.1;
    // 25.2 m (less the 1 m margin) at most 8 m/s faster, ramping at
    // 1 m/s²: 0.04·n(n+1)/2 ≥ 24.2 m takes n = 34 steps of 0.2 s; the
    // change may start a little earlier, once the rear rows allow it
    // (the first 2 s at the normal speed ramp up alike).
    assert!((4.0..=10.0).contains(&start), "change started at {start} s");
    let done = done.expect("the change completes");
    assert!(done - start <= 7.0);
    assert_eq!(sim_lane(&map, sim.ego()), LaneId(2));
    // Ahead of the whole platoon.
    let ego_s = map.lane(LaneId(2)).to_frenet(&sim.ego().center(&EGO)).s;
    let first_s = map
        .lane(LaneId(2))
        .to_frenet(
            &sim.latest()
                .agents
                .iter()
                .find(|a| a.id == 25)
                .unwrap()
                .pose,
        )
        .s;
    assert!(
        ego_s > first_s + 2.4 + 2.588 + 3.0,
        "not ahead of the platoon"
    );
    assert!(peak <= 2.5);
    // Side by side in the next lane while waiting: 3.5 - (2.0 + 1.9) / 2
    // ≈ 1.5 m; from the change on the platoon is ahead or behind.
    assert!(clearance > 1.2, "came within {clearance} m of the platoon");
    assert!(
        change_clearance > 5.0,
        "came within {change_clearance} m of the platoon during the change"
    );
}
