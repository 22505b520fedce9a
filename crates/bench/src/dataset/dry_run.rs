//! The dry run: a nominal ego carries out a label in a context, against the
//! recorded traffic ([`LaneTraffic`]), and either completes every behaviour
//! by the realization evaluator's completion sets within the scenario or
//! says what stops it. The pair builder only forms pairs whose dry run
//! succeeds, so every label is realizable in its context by a competent
//! driver; the benchmark measures whether a method does it.
//!
//! **The nominal ego** starts like the pair's ego (the start lane's expert
//! state) and drives with IDM (time headway 1.5 s, standstill gap 2 m,
//! comfortable braking 2 m/s², like the experts) behind the nearest vehicle
//! ahead in every lane it occupies, towards the speed limit unless a task
//! says otherwise. The traffic is the log: it does not react. The tasks, one
//! per behaviour ([`Task`]):
//!
//! | task | the nominal ego | completes (evaluator) |
//! |---|---|---|
//! | keep lane | drives on for [`KEEP_SECONDS`] | at the end |
//! | lane change | keeps its lane until an acceptable gap ([`LaneTraffic::gap_acceptable`]) has held for [`GAP_HOLD`], waiting at most [`GAP_WAIT`]; then moves over in [`CHANGE_SECONDS`], occupying both lanes for the first [`CHANGE_CROSS`], during which a safe speed plan must go on existing ([`LaneTraffic::plan_ok`]: a planner would abort the change) | [`CHANGE_HOLD`] after moving over |
//! | accelerate | gains speed at [`ACCEL`] (IDM still keeps it behind its leader) towards the goal (the stated speed or the limit) until within 0.5 m/s of it, as the compiled schedules' steps end, at most [`ACCEL_EXTRA`] past completion | at +2 m/s plus [`SPEED_MARGIN`], or 95 % of the goal, within [`ACCEL_MAX`] |
//! | decelerate | brakes at [`DECEL`] to the stated speed, else to half its speed but at least 2 m/s plus [`SPEED_MARGIN`] lower | when it gets there |
//! | stop | brakes at [`DECEL`] to a stop; at a named place, drives on at its speed (no faster) until it can stop with its front bumper there at [`DECEL`], and fails when the place is already too close to stop at [`STOP_MAX_DECEL`] | below 0.3 m/s for 1 s |
//!
//! The run fails when no gap comes in time, a speed-up does not complete,
//! the ego would run into a vehicle ahead (IDM cannot brake hard enough: a
//! cut-in) or a rear vehicle of the target lane would run into it during a
//! change, or the last completion is later than the scenario's end less
//! [`END_MARGIN`].

use super::instructions::Instruction;
use super::lane_traffic::{EgoAt, LaneTraffic};
use super::situations::{Direction, GAP_HOLD, GAP_WAIT, StartFacts};
use super::traffic::Driver;
use point_sim::DT;
use std::collections::BTreeSet;

/// How long keep-lane lasts (s): the evaluator's hold.
pub const KEEP_SECONDS: f64 = 5.0;
/// How long a lane change takes once started (s).
pub const CHANGE_SECONDS: f64 = 5.0;
/// How long a changing ego occupies both lanes (s).
pub const CHANGE_CROSS: f64 = 2.5;
/// The evaluator's hold after a change (s).
pub const CHANGE_HOLD: f64 = 1.0;
/// Speed gained per second in a speed-up (m/s²): the compiled schedules ask
/// for 1.5 m/s², and the planners' speed ramps gain about 1.
pub const ACCEL: f64 = 1.0;
/// Deceleration of a slow-down or stop (m/s²): the compiled schedules' rate.
pub const DECEL: f64 = point_schedule_dsl::compiler::DECEL;
/// Hardest braking for a stop at a named place (m/s²).
pub const STOP_MAX_DECEL: f64 = 3.0;
/// Margin on the evaluator's 2 m/s speed change (m/s).
pub const SPEED_MARGIN: f64 = 0.5;
/// A speed-up must complete within this (s).
pub const ACCEL_MAX: f64 = 6.0;
/// A speed-up goes on towards its goal at most this long after completing
/// (s).
pub const ACCEL_EXTRA: f64 = 10.0;
/// The last behaviour completes at least this long before the end (s).
pub const END_MARGIN: f64 = 2.0;
/// Below this speed the ego counts as stopped (m/s).
pub const STOPPED: f64 = 0.3;
/// How long a stop is held (s).
pub const STOP_HOLD: f64 = 1.0;

/// One behaviour of a label, with what the dry run needs to carry it out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Task {
    /// Stay in lane.
    KeepLane,
    /// Change one lane.
    Change(Direction),
    /// Speed up to `goal` (m/s).
    Accelerate {
        /// The stated speed (capped at the limit) or the limit.
        goal: f64,
    },
    /// Slow down, to a stated speed if any (m/s).
    Decelerate {
        /// The stated speed.
        target: Option<f64>,
    },
    /// Stop in lane, at a named place `at` m ahead of the ego's start
    /// centre if any.
    Stop {
        /// Distance of the place ahead of the ego's start centre (m).
        at: Option<f64>,
    },
}

/// The tasks of `ins` in context `ctx`, one per behaviour of its label (the
/// same expansion as [`super::behaviours_for`]); `None` when the label rule
/// does not allow it there.
pub fn tasks_for(ins: &Instruction, ctx: &StartFacts) -> Option<Vec<Task>> {
    let limit = ctx.speed_limit;
    let speed = ins.params.target_speed_mps;
    let at = ins.params.poi.as_ref().and_then(|name| {
        ctx.poi_ahead
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, d)| *d)
    });
    use point_schedule_dsl::Behaviour as B;
    use point_schedule_dsl::label::{RoadContext, Role, expand};
    let road = RoadContext {
        lane_count: ctx.lane_count,
        ego_lane: ctx.lane,
    };
    let steps = expand(&ins.intents, road).ok()?;
    Some(
        steps
            .iter()
            .map(|s| match (s.role, s.behaviour) {
                (Role::Keep, _) => Task::KeepLane,
                (Role::Stop | Role::KerbStop, _) => Task::Stop { at },
                (Role::OvertakePass, _) => Task::Accelerate { goal: limit },
                (_, B::ChangeLeft) => Task::Change(Direction::Left),
                (_, B::ChangeRight) => Task::Change(Direction::Right),
                (_, B::Accelerate) => Task::Accelerate {
                    goal: speed.map_or(limit, |v| v.min(limit)),
                },
                (_, B::Decelerate) => Task::Decelerate { target: speed },
                (_, B::KeepLane) => Task::KeepLane,
            })
            .collect(),
    )
}

/// A successful dry run.
#[derive(Debug, Clone, PartialEq)]
pub struct DryRun {
    /// When each behaviour completed (s), in order.
    pub completions: Vec<f64>,
    /// When each behaviour started (s).
    pub starts: Vec<f64>,
}

impl DryRun {
    /// When the last behaviour completed (s).
    pub fn end(&self) -> f64 {
        self.completions.last().copied().unwrap_or(0.0)
    }
}

struct Ego<'a> {
    traffic: &'a LaneTraffic,
    k: usize,
    s: f64,
    v: f64,
    lane: usize,
    /// The lane a change comes from while the ego still occupies it.
    from: Option<usize>,
    /// Agents that came from behind in the ego's lanes.
    behind: BTreeSet<u16>,
}

impl Ego<'_> {
    fn time(&self) -> f64 {
        self.k as f64 * DT
    }

    fn lanes(&self) -> Vec<usize> {
        let mut v = vec![self.lane];
        v.extend(self.from);
        v
    }

    fn driver(desired: f64, max_accel: f64) -> Driver {
        Driver {
            desired_speed: desired,
            headway: 1.5,
            min_gap: 2.0,
            max_accel,
            comfortable_decel: 2.0,
            ..Driver::car(desired)
        }
    }

    /// IDM acceleration towards `desired` behind the current leader.
    fn idm(&mut self, desired: f64, max_accel: f64) -> Result<f64, String> {
        let lanes = self.lanes();
        self.traffic
            .update_behind(self.k, &lanes, self.s, &mut self.behind);
        let leader = self.traffic.leader(self.k, &lanes, self.s, &self.behind);
        if let Some((gap, _)) = leader
            && gap < 0.0
        {
            return Err(format!(
                "at {:.1} s a vehicle cuts in too close ahead in lane {}",
                self.time(),
                self.lane
            ));
        }
        Ok(Self::driver(desired, max_accel).idm_accel(self.v, leader))
    }

    /// Integrates one step with acceleration `a`.
    fn advance(&mut self, a: f64) -> Result<(), String> {
        if self.k + 1 >= self.traffic.len() {
            return Err(format!(
                "the scenario ends ({:.1} s) before the label is done",
                self.time()
            ));
        }
        let v = (self.v + a * DT).max(0.0);
        self.s += 0.5 * (self.v + v) * DT;
        self.v = v;
        self.k += 1;
        Ok(())
    }

    fn keep(&mut self) -> Result<(), String> {
        let a = self.idm(self.traffic.speed_limit, ACCEL)?;
        self.advance(a)
    }

    /// Braking towards `target` at `decel`, never faster than IDM allows.
    fn brake_to(&mut self, target: f64, decel: f64) -> Result<(), String> {
        let idm = self.idm(self.traffic.speed_limit, ACCEL)?;
        let brake = if self.v > target {
            (-decel).max((target - self.v) / DT)
        } else {
            0.0
        };
        self.advance(idm.min(brake))
    }
}

/// Carries out `tasks` in context `facts` (module documentation). `Err`
/// says why the label cannot be carried out there.
pub fn dry_run(tasks: &[Task], facts: &StartFacts) -> Result<DryRun, String> {
    let traffic = &*facts.traffic;
    let Some(&(s0, _)) = traffic.expert.first() else {
        return Err("no expert".into());
    };
    let mut ego = Ego {
        traffic,
        k: 0,
        s: s0,
        v: facts.ego_speed,
        lane: facts.lane,
        from: None,
        behind: BTreeSet::new(),
    };
    let steps = |t: f64| (t / DT).round() as usize;
    let mut completions: Vec<f64> = Vec::new();
    let mut starts: Vec<f64> = Vec::new();
    for task in tasks {
        let start = ego.k;
        starts.push(ego.time());
        let done = match *task {
            Task::KeepLane => {
                while ego.k < start + steps(KEEP_SECONDS) {
                    ego.keep()?;
                }
                ego.time()
            }
            Task::Change(side) => {
                let target = match side {
                    Direction::Left => ego.lane + 1,
                    Direction::Right => ego.lane.checked_sub(1).ok_or("no lane to the right")?,
                };
                if target >= traffic.lane_count {
                    return Err("no lane to the left".into());
                }
                let mut run = 0usize;
                loop {
                    let here = EgoAt { s: ego.s, v: ego.v };
                    if traffic.gap_acceptable(ego.k, ego.lane, target, here, &ego.behind) {
                        run += 1;
                    } else {
                        run = 0;
                    }
                    if run > steps(GAP_HOLD) {
                        break;
                    }
                    if ego.k >= start + steps(GAP_WAIT) + steps(GAP_HOLD) {
                        return Err(format!(
                            "no acceptable gap in lane {target} within {GAP_WAIT} s after {:.1} s",
                            start as f64 * DT
                        ));
                    }
                    ego.keep()?;
                }
                let from = ego.lane;
                ego.from = Some(from);
                ego.lane = target;
                let begin = ego.k;
                while ego.k < begin + steps(CHANGE_SECONDS) {
                    if ego.k == begin + steps(CHANGE_CROSS) {
                        ego.from = None;
                    }
                    if ego.from.is_some() {
                        let here = EgoAt { s: ego.s, v: ego.v };
                        if !traffic.plan_ok(ego.k, from, target, here, &ego.behind) {
                            return Err(format!(
                                "at {:.1} s the change into lane {target} would be aborted: no safe speed plan",
                                ego.time()
                            ));
                        }
                    }
                    let (_, rear) = traffic.neighbours(ego.k, target, ego.s);
                    if let Some(r) = rear
                        && f64::from(r.front) > ego.s - traffic.ego_length / 2.0
                    {
                        return Err(format!(
                            "at {:.1} s the rear vehicle in lane {target} runs into the changing ego",
                            ego.time()
                        ));
                    }
                    ego.keep()?;
                }
                ego.from = None;
                ego.time() + CHANGE_HOLD
            }
            Task::Accelerate { goal } => {
                let v_start = ego.v;
                let mut done_at: Option<usize> = None;
                loop {
                    if done_at.is_none()
                        && (ego.v >= v_start + 2.0 + SPEED_MARGIN || ego.v >= 0.95 * goal)
                    {
                        done_at = Some(ego.k);
                    }
                    if ego.v >= goal - 0.5 {
                        break;
                    }
                    match done_at {
                        Some(d) if ego.k >= d + steps(ACCEL_EXTRA) => break,
                        None if ego.k >= start + steps(ACCEL_MAX) => {
                            return Err(format!(
                                "cannot speed up from {v_start:.1} m/s in lane {} within {ACCEL_MAX} s after {:.1} s",
                                ego.lane,
                                start as f64 * DT
                            ));
                        }
                        _ => {}
                    }
                    // A ramp at ACCEL (no free-road fade: the planner ramps),
                    // held back by IDM's interaction with the leader.
                    let a = ego.idm(1e9, ACCEL)?.min((goal - ego.v) / DT);
                    ego.advance(a)?;
                }
                done_at.map_or(ego.time(), |d| d as f64 * DT)
            }
            Task::Decelerate { target } => {
                let v_start = ego.v;
                let goal = target
                    .unwrap_or_else(|| (0.5 * v_start).min(v_start - 2.0 - SPEED_MARGIN))
                    .max(0.0);
                while ego.v > goal + 1e-9 {
                    ego.brake_to(goal, DECEL)?;
                }
                ego.time()
            }
            Task::Stop { at } => {
                if let Some(d) = at {
                    // The front bumper stops at the place.
                    let stop_centre = s0 + d - traffic.ego_length / 2.0;
                    let remaining = stop_centre - ego.s;
                    if remaining < ego.v * ego.v / (2.0 * STOP_MAX_DECEL) {
                        return Err(format!(
                            "at {:.1} s the named place is {remaining:.0} m ahead, too close to stop",
                            ego.time()
                        ));
                    }
                    loop {
                        let remaining = stop_centre - ego.s;
                        if remaining <= ego.v * ego.v / (2.0 * DECEL) + ego.v * DT {
                            break;
                        }
                        // Cruise at the current speed, braking for a leader.
                        let a = ego.idm(traffic.speed_limit, ACCEL)?.min(0.0);
                        ego.advance(a)?;
                    }
                    while ego.v > 0.0 {
                        let remaining = (stop_centre - ego.s).max(0.01);
                        let need = (ego.v * ego.v / (2.0 * remaining)).clamp(0.5, STOP_MAX_DECEL);
                        ego.brake_to(0.0, need)?;
                    }
                } else {
                    while ego.v > 0.0 {
                        ego.brake_to(0.0, DECEL)?;
                    }
                }
                // The speed fell below STOPPED at most STOPPED / DECEL before
                // it reached 0; the stop then holds for STOP_HOLD.
                let held = ego.time() + STOP_HOLD;
                while ego.time() < held - 1e-9 {
                    ego.advance(0.0)?;
                }
                held
            }
        };
        let done = completions.last().map_or(done, |&p: &f64| done.max(p + DT));
        completions.push(done);
    }
    let end = completions.last().copied().unwrap_or(0.0);
    let duration = facts.duration;
    if end > duration - END_MARGIN + 1e-9 {
        return Err(format!(
            "completes at {end:.1} s, later than {:.1} s",
            duration - END_MARGIN
        ));
    }
    Ok(DryRun {
        completions,
        starts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::lane_traffic::Occupant;
    use std::sync::Arc;

    const LIMIT: f64 = 20.0;

    /// A car of length 5 m in `lane`, centre at `s0 + v t`, for `steps`.
    fn car(lane: u8, s0: f64, v: f64, steps: usize, agent: u16) -> Vec<Occupant> {
        (0..steps)
            .map(|k| {
                let s = s0 + v * k as f64 * DT;
                Occupant {
                    agent,
                    lane_lo: lane,
                    lane_hi: lane,
                    rear: (s - 2.5) as f32,
                    front: (s + 2.5) as f32,
                    v: v as f32,
                }
            })
            .collect()
    }

    /// A two-lane context: ego in lane 0 at s = 0 and `v0`, the given cars.
    fn context(v0: f64, duration: f64, cars: Vec<Vec<Occupant>>) -> StartFacts {
        let steps = (duration / DT).round() as usize + 1;
        let rows = (0..steps)
            .map(|k| cars.iter().filter_map(|c| c.get(k).copied()).collect())
            .collect();
        let traffic = LaneTraffic {
            lane: 0,
            lane_count: 2,
            speed_limit: LIMIT,
            ego_length: 5.0,
            expert: (0..steps).map(|k| (v0 * k as f64 * DT, v0)).collect(),
            steps: rows,
        };
        StartFacts {
            leader: None,
            scenario: "T".into(),
            lane: 0,
            lane_count: 2,
            speed_limit: LIMIT,
            ego_speed: v0,
            duration,
            slow_leader: false,
            truck_leader: false,
            truck_left: false,
            truck_right: false,
            fast_follower: false,
            bus_leader: false,
            stopped_vehicle: false,
            cut_in: false,
            hard_braking_leader: false,
            lane_drop: false,
            merging_vehicle: false,
            stop_and_go: false,
            blind_left: false,
            blind_right: false,
            tailgater: false,
            slow_truck_left: false,
            slow_truck_right: false,
            dense_left: false,
            dense_right: false,
            pois: vec![],
            poi_ahead: vec![],
            room_here: true,
            room_left: true,
            room_right: false,
            gap_left: Some(0.0),
            gap_right: None,
            traffic: Arc::new(traffic),
        }
    }

    #[test]
    fn a_change_on_an_empty_road_takes_hold_move_and_evaluator_hold() {
        let ctx = context(15.0, 20.0, vec![]);
        let r = dry_run(&[Task::Change(Direction::Left)], &ctx).unwrap();
        // The gap holds from step 0; the change starts after 6 steps of
        // acceptance (0.5 s held), moves over in 5 s, and completes 1 s later.
        assert!((r.completions[0] - 6.5).abs() < 1e-9, "{:?}", r);
        // There is no lane to the right of lane 0.
        let e = dry_run(&[Task::Change(Direction::Right)], &ctx).unwrap_err();
        assert!(e.contains("no lane to the right"), "{e}");
    }

    #[test]
    fn a_car_alongside_blocks_the_change() {
        // A car beside the ego at its speed the whole time.
        let ctx = context(15.0, 20.0, vec![car(1, 0.0, 15.0, 201, 1)]);
        let e = dry_run(&[Task::Change(Direction::Left)], &ctx).unwrap_err();
        assert!(e.contains("no acceptable gap in lane 1 within 6 s"), "{e}");
        // The same car 60 m behind and slower is no obstacle.
        let ctx = context(15.0, 20.0, vec![car(1, -60.0, 12.0, 201, 1)]);
        assert!(dry_run(&[Task::Change(Direction::Left)], &ctx).is_ok());
    }

    #[test]
    fn speeding_up_needs_room() {
        // Free road: +2.5 m/s at 1 m/s² takes 2.5 s (0.1 m/s per step).
        let ctx = context(14.0, 20.0, vec![]);
        let r = dry_run(&[Task::Accelerate { goal: LIMIT }], &ctx).unwrap();
        assert!((r.completions[0] - 2.5).abs() < 1e-9, "{:?}", r);
        // A leader 15 m ahead at the ego's speed: IDM holds the ego back.
        let ctx = context(14.0, 20.0, vec![car(0, 22.5, 14.0, 201, 1)]);
        let e = dry_run(&[Task::Accelerate { goal: LIMIT }], &ctx).unwrap_err();
        assert!(e.contains("cannot speed up from 14.0 m/s"), "{e}");
    }

    #[test]
    fn stops_at_a_named_place_or_says_it_is_too_close() {
        // 10 m/s, the place 200 m ahead: the ego drives on, then stops.
        let mut ctx = context(10.0, 30.0, vec![]);
        let r = dry_run(&[Task::Stop { at: Some(200.0) }], &ctx).unwrap();
        assert!(r.end() > 10.0 && r.end() < 29.0, "{:?}", r);
        // 15 m/s and the place 20 m ahead: stopping needs 37.5 m at 3 m/s².
        ctx = context(15.0, 30.0, vec![]);
        let e = dry_run(&[Task::Stop { at: Some(20.0) }], &ctx).unwrap_err();
        assert!(e.contains("too close to stop"), "{e}");
        // A plain stop from 15 m/s at 2 m/s²: 7.5 s, held 1 s.
        let r = dry_run(&[Task::Stop { at: None }], &ctx).unwrap();
        assert!((r.end() - 8.5).abs() < 0.15, "{:?}", r);
    }

    #[test]
    fn a_label_must_finish_before_the_end() {
        // Three changes back and forth take about 3 × 6 s: not in 15 s.
        let ctx = context(15.0, 15.0, vec![]);
        let tasks = [
            Task::Change(Direction::Left),
            Task::Change(Direction::Right),
            Task::Change(Direction::Left),
        ];
        let e = dry_run(&tasks, &ctx).unwrap_err();
        assert!(
            e.contains("before the label is done") || e.contains("later than"),
            "{e}"
        );
        let ctx = context(15.0, 30.0, vec![]);
        let r = dry_run(&tasks, &ctx).unwrap();
        assert_eq!(r.completions.len(), 3);
        assert!(r.completions.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn a_follower_running_into_a_stopped_ego_is_not_a_cut_in() {
        // A log-replay follower 20 m behind at 15 m/s does not react.
        let ctx = context(15.0, 20.0, vec![car(0, -25.0, 15.0, 201, 1)]);
        assert!(dry_run(&[Task::Stop { at: None }], &ctx).is_ok());
        // A car that appears overlapping the ego's front is a cut-in.
        let ctx = context(15.0, 20.0, vec![car(0, 4.0, 15.0, 201, 1)]);
        let e = dry_run(&[Task::KeepLane], &ctx).unwrap_err();
        assert!(e.contains("cuts in"), "{e}");
    }
}
