//! The async side of the interpreter: a driver future that runs one step
//! future at a time; step futures await ticks from a watch channel,
//! observe their triggers on each tick and emit exactly one planner
//! command per tick.
//!
//! A step that ends on a tick does not emit: whatever runs next handles the
//! same tick, so transitions take no simulated time.

use crate::ast::*;
use crate::context::Context;
use crate::eval::{AtomValue, Captured, Env};
use crate::trace::{EnterReason, LeaveReason, LoopEnd, Outcome, Phase, TraceEvent};
use crate::trigger::{Trigger, timed_out};
use point_sim::SceneGraph;
use point_sim::behaviour::{PlannerCommand, PlannerStatus};
use std::collections::HashMap;
use std::future::Future;
use std::panic::AssertUnwindSafe;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context as TaskContext, Poll};
use tokio::sync::{mpsc, watch};

/// More step entries than this within one tick abort the run (checked
/// schedules cannot loop, so this only guards against bugs).
pub const MAX_TRANSITIONS_PER_TICK: u32 = 64;

/// One tick's input, published on the watch channel.
#[derive(Debug)]
pub(crate) struct Tick {
    pub seq: u64,
    pub scene: SceneGraph,
    pub status: Option<PlannerStatus>,
}

/// What tasks send to the runner.
#[derive(Debug)]
pub(crate) enum Msg {
    Event(TraceEvent),
    Emit {
        seq: u64,
        command: PlannerCommand,
        step: Option<String>,
        phase: Phase,
        fresh: bool,
    },
}

pub(crate) type TickRx = watch::Receiver<Option<Arc<Tick>>>;
pub(crate) type MsgTx = mpsc::UnboundedSender<Msg>;

/// The schedule and its context, shared by all tasks.
pub(crate) struct Shared {
    pub schedule: Schedule,
    pub ctx: Context,
    pub index: HashMap<String, usize>,
}

impl Shared {
    pub fn new(schedule: Schedule, ctx: Context) -> Shared {
        let mut index = HashMap::new();
        for (i, st) in schedule.steps.iter().enumerate() {
            index.entry(st.id.clone()).or_insert(i);
        }
        Shared {
            schedule,
            ctx,
            index,
        }
    }

    /// The planner command of a call; `stop_at` resolves to the point of
    /// interest's world point.
    pub fn command(&self, call: &PlannerCall) -> PlannerCommand {
        command(call, &self.ctx)
    }
}

/// The planner command for a call in a context.
pub fn command(call: &PlannerCall, ctx: &Context) -> PlannerCommand {
    match call {
        PlannerCall::KeepLane {
            target_speed,
            headway,
        } => PlannerCommand::KeepLane {
            target_speed: *target_speed,
            headway: *headway,
        },
        PlannerCall::ChangeLeft { target_speed } => PlannerCommand::ChangeLeft {
            target_speed: *target_speed,
        },
        PlannerCall::ChangeRight { target_speed } => PlannerCommand::ChangeRight {
            target_speed: *target_speed,
        },
        PlannerCall::Accelerate {
            target_speed,
            accel,
        } => PlannerCommand::Accelerate {
            target_speed: *target_speed,
            accel: *accel,
        },
        PlannerCall::Decelerate {
            target_speed,
            decel,
            stop_at,
        } => PlannerCommand::Decelerate {
            target_speed: *target_speed,
            decel: *decel,
            stop_at: stop_at
                .as_deref()
                .and_then(|p| ctx.poi(p))
                .and_then(|p| p.world),
        },
    }
}

/// A task's view of the tick stream and the message channel.
pub(crate) struct Io {
    ticks: TickRx,
    out: MsgTx,
    current: Arc<Tick>,
    last_owner: Option<u64>,
    next_owner: u64,
    transitions: u32,
}

impl Io {
    /// Waits for the first tick.
    pub async fn first(mut ticks: TickRx, out: MsgTx) -> Option<Io> {
        loop {
            ticks.changed().await.ok()?;
            let t = ticks.borrow_and_update().clone();
            if let Some(current) = t {
                return Some(Io {
                    ticks,
                    out,
                    current,
                    last_owner: None,
                    next_owner: 0,
                    transitions: 0,
                });
            }
        }
    }

    /// A fresh view at the latest tick, for recovery after a task failed.
    fn recover(ticks: TickRx, out: MsgTx, fallback: Arc<Tick>) -> Io {
        let current = ticks.borrow().clone().unwrap_or(fallback);
        Io {
            ticks,
            out,
            current,
            last_owner: None,
            next_owner: 1 << 32,
            transitions: 0,
        }
    }

    /// Awaits the next tick; false when the runner is gone.
    async fn advance(&mut self) -> bool {
        loop {
            if self.ticks.changed().await.is_err() {
                return false;
            }
            let t = self.ticks.borrow_and_update().clone();
            if let Some(t) = t
                && t.seq > self.current.seq
            {
                self.current = t;
                self.transitions = 0;
                return true;
            }
        }
    }

    fn time(&self) -> f64 {
        self.current.scene.time
    }

    fn owner(&mut self) -> u64 {
        self.next_owner += 1;
        self.next_owner
    }

    /// The status reported for `owner`'s command, if the previous tick's
    /// command was its.
    fn status_for(&self, owner: u64) -> Option<PlannerStatus> {
        if self.last_owner == Some(owner) {
            self.current.status
        } else {
            None
        }
    }

    fn emit(&mut self, command: PlannerCommand, owner: u64, step: Option<&str>, phase: Phase) {
        let _ = self.out.send(Msg::Emit {
            seq: self.current.seq,
            command,
            step: step.map(str::to_string),
            phase,
            fresh: self.last_owner != Some(owner),
        });
        self.last_owner = Some(owner);
    }

    fn event(&self, e: TraceEvent) {
        let _ = self.out.send(Msg::Event(e));
    }
}

/// Elapsed time and distance since a phase started, integrated over ticks
/// with the trapezoid rule.
#[derive(Debug, Clone)]
struct Clock {
    t0: f64,
    traveled: f64,
    last: (u64, f64, f64),
}

impl Clock {
    fn new(t: &Tick) -> Clock {
        Clock {
            t0: t.scene.time,
            traveled: 0.0,
            last: (t.seq, t.scene.time, t.scene.ego.speed),
        }
    }

    fn update(&mut self, t: &Tick) {
        if t.seq != self.last.0 {
            let (_, t_prev, v_prev) = self.last;
            let dt = (t.scene.time - t_prev).max(0.0);
            self.traveled += 0.5 * (v_prev + t.scene.ego.speed) * dt;
            self.last = (t.seq, t.scene.time, t.scene.ego.speed);
        }
    }

    fn elapsed(&self, t: &Tick) -> f64 {
        t.scene.time - self.t0
    }
}

/// The global guards with their debounce state; each fires at most once.
pub(crate) struct GuardSet {
    guards: Vec<(Guard, Trigger, bool)>,
    clock: Option<Clock>,
    last_seq: u64,
}

impl GuardSet {
    fn new(guards: &[Guard]) -> GuardSet {
        GuardSet {
            guards: guards
                .iter()
                .map(|g| (g.clone(), Trigger::new(g.when.clone(), g.debounce), false))
                .collect(),
            clock: None,
            last_seq: 0,
        }
    }

    /// Observes the current tick once; the first guard that fires.
    fn observe(&mut self, io: &Io) -> Option<(Guard, Vec<AtomValue>)> {
        let tick = &io.current;
        if tick.seq == self.last_seq || self.guards.is_empty() {
            return None;
        }
        self.last_seq = tick.seq;
        let clock = self.clock.get_or_insert_with(|| Clock::new(tick));
        clock.update(tick);
        let env = Env {
            scene: &tick.scene,
            elapsed: clock.elapsed(tick),
            traveled: clock.traveled,
            start_lane: tick.scene.lane_index(),
            lane_delta: 0,
            captures: &[],
            status: tick.status,
        };
        let mut fired = None;
        for (g, trig, done) in self.guards.iter_mut() {
            if *done {
                continue;
            }
            if let Some(f) = trig.observe(&env, tick.scene.time)
                && fired.is_none()
            {
                *done = true;
                fired = Some((g.clone(), f.values));
            }
        }
        fired
    }
}

/// How a step task ended.
pub(crate) enum Exit {
    To(usize, EnterReason),
    End,
    Abort(String),
    Switch(PlannerCall, String),
    Closed,
}

fn next_exit(shared: &Shared, st: &Step, reason: EnterReason) -> Exit {
    match st.next.as_deref() {
        None => Exit::End,
        Some(id) => match shared.index.get(id) {
            Some(&j) => Exit::To(j, reason),
            None => Exit::Abort(format!("step `{}` names unknown next step `{id}`", st.id)),
        },
    }
}

fn timeout_exit(shared: &Shared, st: &Step) -> Exit {
    match &st.timeout.then {
        OnTimeout::Abort => Exit::Abort(format!("step `{}` timed out", st.id)),
        OnTimeout::Skip => next_exit(
            shared,
            st,
            EnterReason::Skip {
                from: st.id.clone(),
            },
        ),
        OnTimeout::Goto { step } => match shared.index.get(step) {
            Some(&j) => Exit::To(
                j,
                EnterReason::TimeoutGoto {
                    from: st.id.clone(),
                },
            ),
            None => Exit::Abort(format!(
                "step `{}` times out to unknown step `{step}`",
                st.id
            )),
        },
    }
}

fn guard_exit(shared: &Shared, io: &Io, st: &Step, guard: Guard, values: Vec<AtomValue>) -> Exit {
    let time = io.time();
    io.event(TraceEvent::GuardFired {
        time,
        guard: guard.id.clone(),
        values,
        then: guard.then.clone(),
    });
    io.event(TraceEvent::Left {
        time,
        step: st.id.clone(),
        reason: LeaveReason::Interrupted {
            guard: guard.id.clone(),
        },
        values: Vec::new(),
    });
    match guard.then {
        GuardAction::Abort => Exit::Abort(format!("guard `{}` fired", guard.id)),
        GuardAction::Goto { step } => match shared.index.get(&step) {
            Some(&j) => Exit::To(j, EnterReason::GuardGoto { guard: guard.id }),
            None => Exit::Abort(format!("guard `{}` names unknown step `{step}`", guard.id)),
        },
        GuardAction::Switch { plan } => Exit::Switch(plan, guard.id),
    }
}

/// Runs one step (all its runs, when repeated) from the current tick.
pub(crate) async fn run_step(
    shared: Arc<Shared>,
    idx: usize,
    mut reason: EnterReason,
    mut io: Io,
    mut guards: GuardSet,
) -> (Io, GuardSet, Exit) {
    let st = &shared.schedule.steps[idx];
    let delta = st.plan.behaviour().lane_delta();
    let mut run = 0u32;
    loop {
        if let Some(rep) = &st.repeat {
            let env = Env {
                lane_delta: delta,
                ..Env::at(&io.current.scene)
            };
            if env.holds(&rep.until) {
                io.event(TraceEvent::LoopEnded {
                    time: io.time(),
                    step: st.id.clone(),
                    runs: run,
                    reason: LoopEnd::UntilHolds,
                    values: env.explain(&rep.until),
                });
                let exit = next_exit(
                    &shared,
                    st,
                    EnterReason::Next {
                        from: st.id.clone(),
                    },
                );
                return (io, guards, exit);
            }
        }
        run += 1;
        io.transitions += 1;
        if io.transitions > MAX_TRANSITIONS_PER_TICK {
            let why = format!("more than {MAX_TRANSITIONS_PER_TICK} step transitions in one tick");
            return (io, guards, Exit::Abort(why));
        }
        io.event(TraceEvent::Entered {
            time: io.time(),
            step: st.id.clone(),
            run,
            reason: reason.clone(),
        });
        let entered = io.time();

        // Waiting for the start condition while the holding planner runs.
        let mut start_values = Vec::new();
        if let Some(start) = &st.start {
            let owner = io.owner();
            let cmd = shared.command(&start.hold);
            let mut clock = Clock::new(&io.current);
            let start_lane = io.current.scene.lane_index();
            let mut trig = Trigger::new(start.when.clone(), None);
            loop {
                if let Some((g, values)) = guards.observe(&io) {
                    let exit = guard_exit(&shared, &io, st, g, values);
                    return (io, guards, exit);
                }
                clock.update(&io.current);
                let env = Env {
                    scene: &io.current.scene,
                    elapsed: clock.elapsed(&io.current),
                    traveled: clock.traveled,
                    start_lane,
                    lane_delta: 0,
                    captures: &[],
                    status: io.status_for(owner),
                };
                if let Some(f) = trig.observe(&env, io.time()) {
                    start_values = f.values;
                    break;
                }
                if timed_out(entered, io.time(), st.timeout.after) {
                    io.event(timed_out_event(&io, st));
                    let exit = timeout_exit(&shared, st);
                    return (io, guards, exit);
                }
                io.emit(cmd, owner, Some(&st.id), Phase::Hold);
                if !io.advance().await {
                    return (io, guards, Exit::Closed);
                }
            }
        }

        // The step starts: capture vehicles, restart the clocks.
        let captures: Vec<Captured> = st
            .capture
            .iter()
            .map(|c| {
                let (lane, side) = c.vehicle.place();
                Captured {
                    name: c.name.clone(),
                    slot: c.vehicle,
                    id: io.current.scene.vehicle(lane, side).map(|v| v.id),
                }
            })
            .collect();
        io.event(TraceEvent::Started {
            time: io.time(),
            step: st.id.clone(),
            values: start_values,
            captured: captures.clone(),
        });
        let owner = io.owner();
        let cmd = shared.command(&st.plan);
        let mut clock = Clock::new(&io.current);
        let start_lane = io.current.scene.lane_index();
        let mut done = Trigger::new(st.done.clone(), st.debounce);
        loop {
            if let Some((g, values)) = guards.observe(&io) {
                let exit = guard_exit(&shared, &io, st, g, values);
                return (io, guards, exit);
            }
            clock.update(&io.current);
            let env = Env {
                scene: &io.current.scene,
                elapsed: clock.elapsed(&io.current),
                traveled: clock.traveled,
                start_lane,
                lane_delta: delta,
                captures: &captures,
                status: io.status_for(owner),
            };
            if let Some(f) = done.observe(&env, io.time()) {
                io.event(TraceEvent::Left {
                    time: io.time(),
                    step: st.id.clone(),
                    reason: LeaveReason::Completed,
                    values: f.values,
                });
                break;
            }
            if timed_out(entered, io.time(), st.timeout.after) {
                io.event(timed_out_event(&io, st));
                let exit = timeout_exit(&shared, st);
                return (io, guards, exit);
            }
            io.emit(cmd, owner, Some(&st.id), Phase::Plan);
            if !io.advance().await {
                return (io, guards, Exit::Closed);
            }
        }

        if let Some(rep) = &st.repeat {
            if run < rep.max_times {
                reason = EnterReason::Repeat;
                continue;
            }
            io.event(TraceEvent::LoopEnded {
                time: io.time(),
                step: st.id.clone(),
                runs: run,
                reason: LoopEnd::Bound,
                values: Vec::new(),
            });
        }
        let exit = next_exit(
            &shared,
            st,
            EnterReason::Next {
                from: st.id.clone(),
            },
        );
        return (io, guards, exit);
    }
}

fn timed_out_event(io: &Io, st: &Step) -> TraceEvent {
    TraceEvent::Left {
        time: io.time(),
        step: st.id.clone(),
        reason: LeaveReason::TimedOut {
            after: st.timeout.after,
            then: st.timeout.then.clone(),
        },
        values: Vec::new(),
    }
}

/// A future whose panic becomes an error: a step's task that panics ends
/// the schedule with a fault instead of taking the run down.
struct CatchUnwind<F>(Pin<Box<F>>);

impl<F: Future> Future for CatchUnwind<F> {
    type Output = Result<F::Output, String>;

    fn poll(mut self: Pin<&mut Self>, cx: &mut TaskContext<'_>) -> Poll<Self::Output> {
        let inner = self.0.as_mut();
        match std::panic::catch_unwind(AssertUnwindSafe(|| inner.poll(cx))) {
            Ok(Poll::Ready(v)) => Poll::Ready(Ok(v)),
            Ok(Poll::Pending) => Poll::Pending,
            Err(payload) => Poll::Ready(Err(payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "panic".into()))),
        }
    }
}

/// The driver: runs the steps one task at a time, then a guard's switched
/// behaviour if any, then lane keeping until the runner goes away.
pub(crate) async fn drive(shared: Arc<Shared>, ticks: TickRx, out: MsgTx) {
    let Some(mut io) = Io::first(ticks.clone(), out.clone()).await else {
        return;
    };
    let mut guards = GuardSet::new(&shared.schedule.guards);
    let mut cursor = (!shared.schedule.steps.is_empty()).then_some((0, EnterReason::Start));
    let mut switch: Option<(PlannerCall, String)> = None;
    let outcome = loop {
        let Some((idx, reason)) = cursor.take() else {
            break Outcome::Completed;
        };
        let last = io.current.clone();
        let task = CatchUnwind(Box::pin(run_step(shared.clone(), idx, reason, io, guards)));
        let (io2, guards2, exit) = match task.await {
            Ok(v) => v,
            Err(panic) => {
                io = Io::recover(ticks.clone(), out.clone(), last);
                io.event(TraceEvent::Fault {
                    time: io.time(),
                    what: format!("step task failed: {panic}"),
                });
                break Outcome::Aborted {
                    reason: "interpreter fault".into(),
                };
            }
        };
        io = io2;
        guards = guards2;
        match exit {
            Exit::To(j, r) => cursor = Some((j, r)),
            Exit::End => break Outcome::Completed,
            Exit::Abort(reason) => break Outcome::Aborted { reason },
            Exit::Switch(plan, guard) => {
                switch = Some((plan, guard.clone()));
                break Outcome::Switched { guard };
            }
            Exit::Closed => return,
        }
    };
    if let Some((plan, guard)) = switch {
        let owner = io.owner();
        let cmd = shared.command(&plan);
        loop {
            if io.status_for(owner) == Some(PlannerStatus::Done) {
                break;
            }
            io.emit(cmd, owner, Some(&guard), Phase::Switch);
            if !io.advance().await {
                return;
            }
        }
    }
    io.event(TraceEvent::Finished {
        time: io.time(),
        outcome,
    });
    let owner = io.owner();
    loop {
        io.emit(PlannerCommand::KEEP_LANE, owner, None, Phase::Fallback);
        if !io.advance().await {
            return;
        }
    }
}

#[cfg(test)]
mod catch_unwind_tests {
    use super::*;
    use std::task::Waker;

    fn poll_once<F: Future>(f: F) -> Poll<F::Output> {
        let mut f = Box::pin(f);
        f.as_mut().poll(&mut TaskContext::from_waker(Waker::noop()))
    }

    #[test]
    fn a_panicking_step_becomes_an_error_with_its_message() {
        let ok = poll_once(CatchUnwind(Box::pin(async { 7 })));
        assert_eq!(ok, Poll::Ready(Ok(7)));
        let hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let str_panic = poll_once(CatchUnwind(Box::pin(async { panic!("boom") })));
        let n = 3;
        let string_panic = poll_once(CatchUnwind(Box::pin(async move {
            if n > 2 {
                panic!("step {n} broke");
            }
        })));
        std::panic::set_hook(hook);
        assert_eq!(str_panic, Poll::Ready(Err::<(), _>("boom".to_string())));
        assert_eq!(string_panic, Poll::Ready(Err("step 3 broke".to_string())));
    }

    #[test]
    fn a_pending_step_stays_pending() {
        let (_tx, mut rx) = watch::channel(0u8);
        let waiting = poll_once(CatchUnwind(Box::pin(async move {
            rx.changed().await.ok();
        })));
        assert!(waiting.is_pending());
    }
}
