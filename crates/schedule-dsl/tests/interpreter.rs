//! Interpreter tests on scripted scene-graph sequences: triggers fire on
//! exactly the right tick (with and without `for` debounce), timeouts take
//! their path, guards interrupt, bounded loops end, planner status is
//! visible, and identical inputs give identical traces.

mod common;

use common::{example_context, scene, schedules_dir, vehicle};
use point_schedule_dsl::trace::{EnterReason, LeaveReason, LoopEnd, Outcome, Phase, TraceEvent};
use point_schedule_dsl::{CheckedSchedule, Context, Document, ScheduleRunner, Trace, syntax};
use point_sim::SceneGraph;
use point_sim::behaviour::{PlannerCommand, PlannerStatus};

fn runner(text: &str, ctx: &Context) -> ScheduleRunner {
    let s = syntax::parse(text).unwrap_or_else(|e| panic!("{e}")).0;
    let checked = CheckedSchedule::new(s, ctx).unwrap_or_else(|d| panic!("{d:?}"));
    ScheduleRunner::new(&checked, ctx)
}

fn ctx() -> Context {
    Context::road(3, 1, 30.0, 15.0)
}

/// Feeds `scenes` with a constant reported status; returns the commands.
fn feed(
    r: &mut ScheduleRunner,
    scenes: &[SceneGraph],
    status: PlannerStatus,
) -> Vec<PlannerCommand> {
    scenes
        .iter()
        .enumerate()
        .map(|(k, s)| r.tick(s, (k > 0).then_some(status), None))
        .collect()
}

fn left_at<'a>(trace: &'a Trace, step: &str) -> Option<(f64, &'a LeaveReason)> {
    trace.events.iter().find_map(|e| match e {
        TraceEvent::Left {
            time,
            step: s,
            reason,
            ..
        } if s == step => Some((*time, reason)),
        _ => None,
    })
}

const SPEED_UP: &str = r#"
schedule version 1
behaviours [keep_lane]
step a {
  plan keep_lane(target_speed = 25 m/s)
  done when speed >= 25 m/s
  timeout 10 s -> abort
  next end
}
"#;

const A_CMD: PlannerCommand = PlannerCommand::KeepLane {
    target_speed: Some(25.0),
    headway: None,
};

#[test]
fn trigger_fires_on_exactly_the_right_tick() {
    let mut r = runner(SPEED_UP, &ctx());
    // Speed 20 m/s for ticks 0..=4, 25 m/s from tick 5 on.
    let scenes: Vec<SceneGraph> = (0..10)
        .map(|k| scene(k, 1, 3, if k < 5 { 20.0 } else { 25.0 }))
        .collect();
    let cmds = feed(&mut r, &scenes, PlannerStatus::Running);
    assert_eq!(&cmds[..5], &[A_CMD; 5]);
    // On tick 5 the step completes; the schedule ends on the same tick and
    // lane keeping at the limit takes over.
    assert_eq!(&cmds[5..], &[PlannerCommand::KEEP_LANE; 5]);
    let t = r.trace();
    let (time, reason) = left_at(t, "a").unwrap();
    assert!((time - 0.5).abs() < 1e-9, "left at {time}");
    assert_eq!(*reason, LeaveReason::Completed);
    assert_eq!(t.ticks[4].phase, Phase::Plan);
    assert_eq!(t.ticks[5].phase, Phase::Fallback);
    assert!(r.finished());
    assert_eq!(t.outcome(), Some(&Outcome::Completed));
    // The firing records the predicate's values.
    let values = t.events.iter().find_map(|e| match e {
        TraceEvent::Left { values, .. } => Some(values.clone()),
        _ => None,
    });
    let v = &values.unwrap()[0];
    assert_eq!(v.atom, "speed >= 25 m/s");
    assert_eq!((v.lhs, v.rhs, v.value), (Some(25.0), Some(25.0), true));
}

#[test]
fn for_debounce_fires_after_the_predicate_held_long_enough() {
    let text = SPEED_UP.replace("  timeout 10 s", "  for 1 s\n  timeout 10 s");
    let mut r = runner(&text, &ctx());
    // Fast at ticks 5..=8, slow at 9 (the debounce restarts), fast from 10:
    // it must hold from t = 1.0 to t = 2.0, so it fires on tick 20.
    let scenes: Vec<SceneGraph> = (0..30)
        .map(|k| {
            let fast = (5..=8).contains(&k) || k >= 10;
            scene(k, 1, 3, if fast { 25.0 } else { 20.0 })
        })
        .collect();
    let cmds = feed(&mut r, &scenes, PlannerStatus::Running);
    let first_fallback = cmds.iter().position(|c| *c != A_CMD).unwrap();
    assert_eq!(first_fallback, 20);
    let (time, _) = left_at(r.trace(), "a").unwrap();
    assert!((time - 2.0).abs() < 1e-9, "{time}");
}

#[test]
fn timeout_path_is_taken() {
    let text = r#"
schedule version 1
behaviours [keep_lane, decelerate]
step a {
  plan keep_lane()
  done when gap(current, front) < 10 m
  timeout 2 s -> skip
  next b
}
step b {
  plan decelerate(target_speed = 10 m/s, decel = 2 m/s^2)
  done when speed <= 10.5 m/s
  timeout 5 s -> abort
  next end
}
"#;
    let mut r = runner(text, &ctx());
    let scenes: Vec<SceneGraph> = (0..80).map(|k| scene(k, 1, 3, 20.0)).collect();
    let cmds = feed(&mut r, &scenes, PlannerStatus::Running);
    // Ticks 0..=19 run a; at t = 2.0 (tick 20) a times out and b starts.
    assert!(cmds[..20].iter().all(|c| *c == PlannerCommand::KEEP_LANE));
    let decel = PlannerCommand::Decelerate {
        target_speed: 10.0,
        decel: 2.0,
        stop_at: None,
    };
    assert_eq!(cmds[20], decel);
    let t = r.trace();
    let (time, reason) = left_at(t, "a").unwrap();
    assert!((time - 2.0).abs() < 1e-9);
    assert!(matches!(reason, LeaveReason::TimedOut { after, .. } if *after == 2.0));
    assert!(t.events.iter().any(|e| matches!(e,
        TraceEvent::Entered { step, reason: EnterReason::Skip { from }, .. } if step == "b" && from == "a")));
    // b never slows (the scene is scripted at 20 m/s) and aborts at its
    // own timeout, 5 s after it was entered: tick 70.
    assert_eq!(cmds[69], decel);
    assert_eq!(cmds[70], PlannerCommand::KEEP_LANE);
    assert_eq!(
        t.outcome(),
        Some(&Outcome::Aborted {
            reason: "step `b` timed out".into()
        })
    );
}

#[test]
fn guard_interrupts_and_switches_behaviour() {
    let text = r#"
schedule version 1
behaviours [keep_lane]
step cruise {
  plan keep_lane(target_speed = 25 m/s)
  done when elapsed >= 10 s
  timeout 12 s -> skip
  next end
}
guard brake {
  when ttc(lead) < 2 s
  for 0.2 s
  then switch decelerate(target_speed = 0 m/s, decel = 4 m/s^2)
}
"#;
    let mut r = runner(text, &ctx());
    // A leader at 15 m/s, 50 m ahead, closing at 5 m/s: the gap shrinks by
    // 0.5 m per tick, so ttc = gap / 5 < 2 s once gap < 10 m, i.e. from
    // tick 81 (gap 9.5 m); held for 0.2 s it fires on tick 83.
    let mut cmds = Vec::new();
    let mut status = None;
    for k in 0..100u32 {
        let mut s = scene(k, 1, 3, 20.0);
        let gap = 50.0 - 0.5 * k as f64;
        s.current.as_mut().unwrap().lead = Some(vehicle(7, gap, 15.0, 20.0, true));
        let cmd = r.tick(&s, status, None);
        cmds.push(cmd);
        // The decelerate planner reports done after its third tick.
        let switched_for = cmds
            .iter()
            .filter(|c| matches!(c, PlannerCommand::Decelerate { .. }))
            .count();
        status = Some(if switched_for >= 3 {
            PlannerStatus::Done
        } else {
            PlannerStatus::Running
        });
    }
    let brake = PlannerCommand::Decelerate {
        target_speed: 0.0,
        decel: 4.0,
        stop_at: None,
    };
    let first = cmds.iter().position(|c| *c == brake).unwrap();
    assert_eq!(first, 83);
    let t = r.trace();
    let fired = t.events.iter().find_map(|e| match e {
        TraceEvent::GuardFired {
            time,
            guard,
            values,
            ..
        } => Some((*time, guard.clone(), values.clone())),
        _ => None,
    });
    let (time, guard, values) = fired.unwrap();
    assert!((time - 8.3).abs() < 1e-9);
    assert_eq!(guard, "brake");
    assert!(values[0].lhs.unwrap() < 2.0);
    assert!(
        matches!(left_at(t, "cruise"), Some((_, LeaveReason::Interrupted { guard })) if guard == "brake")
    );
    assert_eq!(t.ticks[83].phase, Phase::Switch);
    // The switched planner runs until it reports done (after ticks 83, 84,
    // 85, reported on tick 86), then lane keeping.
    assert!(cmds[83..86].iter().all(|c| *c == brake));
    assert_eq!(cmds[86], PlannerCommand::KEEP_LANE);
    assert_eq!(
        t.outcome(),
        Some(&Outcome::Switched {
            guard: "brake".into()
        })
    );
}

/// A scripted world for lane changes: a change takes `ticks` ticks, then
/// the planner reports done for as long as the same command is repeated.
struct LaneWorld {
    lane: usize,
    lanes: usize,
    progress: u32,
    ticks: u32,
    last: Option<PlannerCommand>,
}

impl LaneWorld {
    fn step(&mut self, cmd: PlannerCommand, fresh: bool) -> PlannerStatus {
        if fresh || self.last != Some(cmd) {
            self.progress = 0;
        }
        self.last = Some(cmd);
        let delta: i64 = match cmd {
            PlannerCommand::ChangeLeft { .. } => 1,
            PlannerCommand::ChangeRight { .. } => -1,
            _ => return PlannerStatus::Running,
        };
        if self.progress == u32::MAX {
            return PlannerStatus::Done;
        }
        self.progress += 1;
        if self.progress == self.ticks {
            self.lane = (self.lane as i64 + delta) as usize;
            self.progress = u32::MAX;
            return PlannerStatus::Done;
        }
        PlannerStatus::Running
    }
}

fn run_lane_world(text: &str, start: usize, lanes: usize, n: u32) -> (ScheduleRunner, LaneWorld) {
    let ctx = Context::road(lanes, start, 30.0, 30.0);
    let mut r = runner(text, &ctx);
    let mut w = LaneWorld {
        lane: start,
        lanes,
        progress: 0,
        ticks: 5,
        last: None,
    };
    let mut status = None;
    for k in 0..n {
        let cmd = r.tick(&scene(k, w.lane, w.lanes, 20.0), status, None);
        status = Some(w.step(cmd, r.fresh_command()));
    }
    (r, w)
}

const TO_RIGHT: &str = r#"
schedule version 1
behaviours [change_right]
step right {
  plan change_right()
  done when all(in_lane(target), planner_is(done))
  repeat until is_rightmost at most MAX times
  timeout 5 s -> abort
  next end
}
"#;

#[test]
fn bounded_loop_ends_at_its_bound() {
    let (r, w) = run_lane_world(&TO_RIGHT.replace("MAX", "2"), 3, 4, 60);
    let t = r.trace();
    assert_eq!(w.lane, 1, "two changes right from lane 3");
    assert_eq!(t.steps_entered(), vec!["right", "right"]);
    let ended = t.events.iter().find_map(|e| match e {
        TraceEvent::LoopEnded { runs, reason, .. } => Some((*runs, *reason)),
        _ => None,
    });
    assert_eq!(ended, Some((2, LoopEnd::Bound)));
    assert_eq!(t.outcome(), Some(&Outcome::Completed));
    // Both runs emit the same command, but each starts a fresh episode, so
    // the planner knows the second run is a second change.
    let fresh: Vec<&point_schedule_dsl::trace::TickRecord> = t
        .ticks
        .iter()
        .filter(|k| k.fresh && k.phase == Phase::Plan)
        .collect();
    assert_eq!(fresh.len(), 2);
    assert_eq!(fresh[0].command, fresh[1].command);
    assert_eq!(fresh[0].seq, 1);
    assert_eq!(fresh[1].seq, 6);
    assert!(r.finished());
}

#[test]
fn bounded_loop_ends_when_its_condition_holds() {
    let (r, w) = run_lane_world(&TO_RIGHT.replace("MAX", "3"), 2, 4, 60);
    let t = r.trace();
    assert_eq!(w.lane, 0);
    assert_eq!(t.steps_entered(), vec!["right", "right"]);
    let ended = t.events.iter().find_map(|e| match e {
        TraceEvent::LoopEnded {
            runs,
            reason,
            values,
            ..
        } => Some((*runs, *reason, values[0].atom.clone())),
        _ => None,
    });
    assert_eq!(
        ended,
        Some((2, LoopEnd::UntilHolds, "is_rightmost".to_string()))
    );
    // Each run's completion waits for the planner's done, which is only
    // visible the tick after it was reported: run 1 emits on ticks 0..=4,
    // the lane and status change after tick 4, so it completes on tick 5,
    // where run 2 starts at once.
    let entered: Vec<f64> = t
        .events
        .iter()
        .filter_map(|e| match e {
            TraceEvent::Entered { time, .. } => Some(*time),
            _ => None,
        })
        .collect();
    assert!((entered[1] - 0.5).abs() < 1e-9, "{entered:?}");
}

#[test]
fn planner_status_is_visible_but_not_stale() {
    let text = r#"
schedule version 1
behaviours [keep_lane, keep_lane]
step a {
  plan keep_lane(target_speed = 20 m/s)
  done when planner_is(done)
  timeout 5 s -> abort
  next b
}
step b {
  plan keep_lane(target_speed = 10 m/s)
  done when planner_is(blocked)
  for 0.3 s
  timeout 5 s -> abort
  next end
}
"#;
    let mut r = runner(text, &ctx());
    let statuses = [
        None,
        Some(PlannerStatus::Running),
        Some(PlannerStatus::Done), // a completes on tick 2; b starts there
        Some(PlannerStatus::Blocked), // b's first own status arrives on tick 3
        Some(PlannerStatus::Blocked),
        Some(PlannerStatus::Blocked),
        Some(PlannerStatus::Blocked), // held 0.3 s on tick 6
        Some(PlannerStatus::Blocked),
    ];
    let cmds: Vec<PlannerCommand> = statuses
        .iter()
        .enumerate()
        .map(|(k, st)| r.tick(&scene(k as u32, 1, 3, 15.0), *st, None))
        .collect();
    let b = PlannerCommand::KeepLane {
        target_speed: Some(10.0),
        headway: None,
    };
    assert_eq!(
        cmds[1],
        PlannerCommand::KeepLane {
            target_speed: Some(20.0),
            headway: None
        }
    );
    // On tick 2 b starts; a's stale `done` status is not b's.
    assert_eq!(&cmds[2..6], &[b; 4]);
    assert_eq!(cmds[6], PlannerCommand::KEEP_LANE);
    let (time, _) = left_at(r.trace(), "b").unwrap();
    assert!((time - 0.6).abs() < 1e-9, "{time}");
    // The status of every tick is in the trace.
    let seen: Vec<Option<PlannerStatus>> = r.trace().ticks.iter().map(|t| t.status).collect();
    assert_eq!(seen, statuses.to_vec());
}

#[test]
fn start_condition_holds_then_captures() {
    let text = r#"
schedule version 1
behaviours [change_left]
step go {
  plan change_left(target_speed = 22 m/s)
  capture front = lead
  start when gap(left, rear) >= 20 m hold decelerate(target_speed = 18 m/s, decel = 1 m/s^2)
  done when all(in_lane(target), planner_is(done))
  timeout 10 s -> abort
  next end
}
"#;
    let mut r = runner(text, &ctx());
    let hold = PlannerCommand::Decelerate {
        target_speed: 18.0,
        decel: 1.0,
        stop_at: None,
    };
    let mut cmds = Vec::new();
    for k in 0..10u32 {
        let mut s = scene(k, 1, 3, 20.0);
        // A car behind on the left falls back 2 m per tick from 10 m.
        s.left.as_mut().unwrap().rear = Some(vehicle(3, 10.0 + 2.0 * k as f64, 18.0, 20.0, false));
        s.current.as_mut().unwrap().lead = Some(vehicle(9, 40.0, 20.0, 20.0, true));
        cmds.push(r.tick(&s, None, None));
    }
    // The gap reaches 20 m on tick 5: hold until then.
    assert_eq!(&cmds[..5], &[hold; 5]);
    assert_eq!(
        cmds[5],
        PlannerCommand::ChangeLeft {
            target_speed: Some(22.0)
        }
    );
    let started = r.trace().events.iter().find_map(|e| match e {
        TraceEvent::Started {
            time,
            captured,
            values,
            ..
        } => Some((*time, captured.clone(), values.clone())),
        _ => None,
    });
    let (time, captured, values) = started.unwrap();
    assert!((time - 0.5).abs() < 1e-9);
    assert_eq!(captured[0].id, Some(9));
    assert_eq!(values[0].lhs, Some(20.0));
    assert_eq!(r.trace().ticks[0].phase, Phase::Hold);
}

#[test]
fn interventions_are_traced() {
    let mut r = runner(SPEED_UP, &ctx());
    r.tick(&scene(0, 1, 3, 20.0), None, None);
    r.tick(
        &scene(1, 1, 3, 20.0),
        Some(PlannerStatus::Running),
        Some("emergency brake".into()),
    );
    let t = r.trace();
    assert_eq!(t.ticks[1].intervention.as_deref(), Some("emergency brake"));
    assert!(t.events.iter().any(|e| matches!(e,
        TraceEvent::Intervention { what, time } if what == "emergency brake" && (*time - 0.1).abs() < 1e-9)));
}

#[test]
fn lane_keeping_runner_emits_the_fallback() {
    let mut r = ScheduleRunner::keep_lane();
    for k in 0..3 {
        assert_eq!(
            r.tick(&scene(k, 0, 1, 10.0), None, None),
            PlannerCommand::KEEP_LANE
        );
    }
    assert!(r.finished());
    assert_eq!(r.trace().outcome(), Some(&Outcome::Completed));
}

/// A 1-D two-lane world for the overtake example: the ego and one slow car;
/// lane changes take 2 s, the speed follows the command at its rate.
struct Road {
    step: u32,
    ego_s: f64,
    ego_v: f64,
    lane: usize,
    car_s: f64,
    car_v: f64,
    world: LaneWorld,
}

impl Road {
    fn scene(&self) -> SceneGraph {
        let mut s = scene(self.step, self.lane, 2, self.ego_v);
        let ds = self.car_s - self.ego_s;
        let gap = ds.abs() - 5.0;
        let rel = vehicle(7, gap, self.car_v, self.ego_v, ds >= 0.0);
        let view = if self.lane == 0 {
            s.current.as_mut()
        } else {
            s.right.as_mut()
        }
        .unwrap();
        if ds >= 0.0 {
            view.lead = Some(rel);
        } else {
            view.rear = Some(rel);
        }
        s
    }

    fn step(&mut self, cmd: PlannerCommand, fresh: bool) -> PlannerStatus {
        let dt = 0.1;
        let mut status = self.world.step(cmd, fresh);
        self.lane = self.world.lane;
        let (target, rate) = match cmd {
            PlannerCommand::Accelerate {
                target_speed,
                accel,
            } => (target_speed, accel),
            PlannerCommand::Decelerate {
                target_speed,
                decel,
                ..
            } => (target_speed, decel),
            PlannerCommand::KeepLane { target_speed, .. } => (target_speed.unwrap_or(30.0), 1.0),
            PlannerCommand::ChangeLeft { target_speed }
            | PlannerCommand::ChangeRight { target_speed } => {
                (target_speed.unwrap_or(self.ego_v), 1.0)
            }
        };
        let dv = (target - self.ego_v).clamp(-rate * dt, rate * dt);
        self.ego_v += dv;
        if matches!(cmd, PlannerCommand::Accelerate { .. }) && (self.ego_v - target).abs() < 1e-9 {
            status = PlannerStatus::Done;
        }
        self.ego_s += self.ego_v * dt;
        self.car_s += self.car_v * dt;
        self.step += 1;
        status
    }
}

fn run_overtake() -> (Trace, Road) {
    let path = schedules_dir().join("overtake.dsl");
    let doc = Document::load(&path).unwrap();
    let ctx = example_context("overtake");
    let checked = CheckedSchedule::new(doc.schedule, &ctx).unwrap();
    let mut r = ScheduleRunner::new(&checked, &ctx);
    let mut road = Road {
        step: 0,
        ego_s: 0.0,
        ego_v: 20.0,
        lane: 0,
        car_s: 40.0,
        car_v: 15.0,
        world: LaneWorld {
            lane: 0,
            lanes: 2,
            progress: 0,
            ticks: 20,
            last: None,
        },
    };
    let mut status = None;
    for _ in 0..150 {
        let cmd = r.tick(&road.scene(), status, None);
        status = Some(road.step(cmd, r.fresh_command()));
    }
    (r.into_trace(), road)
}

#[test]
fn overtake_example_runs_to_completion_in_a_scripted_world() {
    let (t, road) = run_overtake();
    assert_eq!(t.steps_entered(), vec!["go_left", "pass", "back"]);
    assert_eq!(t.outcome(), Some(&Outcome::Completed));
    assert_eq!(road.lane, 0, "back in the right lane");
    assert!(road.ego_s > road.car_s + 10.0, "ahead of the slow car");
    // The pass step captured car 7 and completed 10 m ahead of it.
    let captured = t.events.iter().find_map(|e| match e {
        TraceEvent::Started { step, captured, .. } if step == "pass" => Some(captured.clone()),
        _ => None,
    });
    assert_eq!(captured.unwrap()[0].id, Some(7));
    let values = t.events.iter().find_map(|e| match e {
        TraceEvent::Left {
            step,
            reason: LeaveReason::Completed,
            values,
            ..
        } if step == "pass" => Some(values.clone()),
        _ => None,
    });
    assert!(values.unwrap()[0].lhs.unwrap() >= 10.0);
    // Every tick's command traces back to a step or the fallback.
    assert_eq!(t.ticks.len(), 150);
    assert!(
        t.ticks
            .iter()
            .all(|k| k.active.is_some() || k.phase == Phase::Fallback)
    );
}

#[test]
fn identical_inputs_give_identical_traces() {
    let (a, _) = run_overtake();
    let (b, _) = run_overtake();
    assert_eq!(a, b);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

#[test]
fn runner_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<ScheduleRunner>();
}

#[test]
fn compiled_consecutive_changes_each_start_a_fresh_episode() {
    let ctx = Context::road(3, 2, 30.0, 30.0);
    let s = point_schedule_dsl::compile(
        &[
            point_schedule_dsl::Behaviour::ChangeRight,
            point_schedule_dsl::Behaviour::ChangeRight,
        ],
        &ctx,
    );
    let checked = CheckedSchedule::new(s, &ctx).unwrap();
    let mut r = ScheduleRunner::new(&checked, &ctx);
    let mut w = LaneWorld {
        lane: 2,
        lanes: 3,
        progress: 0,
        ticks: 5,
        last: None,
    };
    let mut status = None;
    for k in 0..40 {
        let cmd = r.tick(&scene(k, w.lane, w.lanes, 20.0), status, None);
        status = Some(w.step(cmd, r.fresh_command()));
    }
    assert_eq!(w.lane, 0);
    assert_eq!(
        r.trace().steps_entered(),
        vec!["change_right_1", "change_right_2"]
    );
    assert_eq!(r.trace().outcome(), Some(&Outcome::Completed));
}

#[test]
fn stop_at_resolves_the_point_of_interest() {
    let doc = Document::load(&schedules_dir().join("pull_over.dsl")).unwrap();
    let ctx = example_context("pull_over");
    let checked = CheckedSchedule::new(doc.schedule, &ctx).unwrap();
    let mut r = ScheduleRunner::new(&checked, &ctx);
    // Already in the rightmost lane: the repeat ends before its first run
    // and the stop step starts on the same tick.
    let cmd = r.tick(&scene(0, 0, 3, 15.0), None, None);
    assert_eq!(
        cmd,
        PlannerCommand::Decelerate {
            target_speed: 0.0,
            decel: 2.0,
            stop_at: Some(point_sim::Vec2::new(120.0, 0.0)),
        }
    );
    let t = r.trace();
    assert!(t.events.iter().any(|e| matches!(
        e,
        TraceEvent::LoopEnded {
            runs: 0,
            reason: LoopEnd::UntilHolds,
            ..
        }
    )));
    assert_eq!(t.steps_entered(), vec!["stop"]);
}
