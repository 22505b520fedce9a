//! The interpreter: runs a checked schedule as async code (one future per
//! step, awaited by a driver future), stepped by the simulation clock.
//!
//! Each [`ScheduleRunner::tick`] publishes the scene-graph snapshot and the
//! previous tick's planner status on a watch channel, polls the driver
//! future until the active step has emitted its command for this tick, and
//! returns that command. No runtime is involved: the futures only wait on
//! the tick channel, so polling them on the caller's thread is all the
//! executor they need, and a run owns nothing but its own state. There is no wall clock anywhere: elapsed times come from
//! the snapshots' simulation times, so a run is deterministic and takes as
//! long as the computation, not as the scenario.
//!
//! A planner that keeps state across ticks must restart its episode when
//! [`ScheduleRunner::fresh_command`] is true: a repeated step or two
//! consecutive steps can emit the same command for two different runs.

mod tasks;

use crate::checker::CheckedSchedule;
use crate::context::Context;
use crate::trace::{Phase, TickRecord, Trace, TraceEvent};
use point_sim::SceneGraph;
use point_sim::behaviour::{PlannerCommand, PlannerStatus};
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context as TaskContext, Waker};
use tasks::{Msg, Shared, Tick};
use tokio::sync::{mpsc, watch};

pub use tasks::{MAX_TRANSITIONS_PER_TICK, command};

/// How many times the runner polls the driver without a command before it
/// declares the interpreter stuck (one poll answers a tick unless a bug
/// makes a step wait on something other than the next tick).
const MAX_IDLE_POLLS: usize = 64;

/// The schedule's futures: the driver and, inside it, the active step.
type Driver = Pin<Box<dyn Future<Output = ()> + Send>>;

/// The synchronous facade for the simulation loop: owns the schedule's
/// futures and polls them on each tick. It is `Send`, so a bench worker
/// thread can own one per scenario.
pub struct ScheduleRunner {
    driver: Option<Driver>,
    ticks: watch::Sender<Option<Arc<Tick>>>,
    msgs: mpsc::UnboundedReceiver<Msg>,
    trace: Trace,
    seq: u64,
    finished: bool,
    active: Option<String>,
    fresh: bool,
}

impl std::fmt::Debug for ScheduleRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScheduleRunner")
            .field("seq", &self.seq)
            .field("finished", &self.finished)
            .field("active", &self.active)
            .finish_non_exhaustive()
    }
}

impl ScheduleRunner {
    /// Starts the tasks for a checked schedule. `ctx` resolves
    /// `stop_at` points of interest to world points.
    pub fn new(schedule: &CheckedSchedule, ctx: &Context) -> ScheduleRunner {
        Self::start(Shared::new(schedule.schedule().clone(), ctx.clone()))
    }

    /// A runner without steps: plain lane keeping, e.g. when a schedule
    /// was rejected.
    pub fn keep_lane() -> ScheduleRunner {
        let empty = crate::ast::Schedule {
            version: crate::ast::VERSION,
            behaviours: Vec::new(),
            intents: Vec::new(),
            steps: Vec::new(),
            guards: Vec::new(),
            rationale: "fallback: lane keeping".into(),
        };
        Self::start(Shared::new(empty, Context::unknown()))
    }

    fn start(shared: Shared) -> ScheduleRunner {
        let (tick_tx, tick_rx) = watch::channel(None);
        let (msg_tx, msg_rx) = mpsc::unbounded_channel();
        let rationale = shared.schedule.rationale.clone();
        ScheduleRunner {
            driver: Some(Box::pin(tasks::drive(Arc::new(shared), tick_rx, msg_tx))),
            ticks: tick_tx,
            msgs: msg_rx,
            trace: Trace {
                rationale,
                ..Trace::default()
            },
            seq: 0,
            finished: false,
            active: None,
            fresh: false,
        }
    }

    /// Feeds one tick: the snapshot, the planner status reported for the
    /// previous tick's command (`None` on the first tick) and any
    /// safety-layer intervention. Returns the one planner command for this
    /// tick; lane keeping once the schedule has ended.
    pub fn tick(
        &mut self,
        scene: &SceneGraph,
        status: Option<PlannerStatus>,
        intervention: Option<String>,
    ) -> PlannerCommand {
        self.seq += 1;
        let seq = self.seq;
        if let Some(what) = &intervention {
            self.trace.events.push(TraceEvent::Intervention {
                time: scene.time,
                what: what.clone(),
            });
        }
        let tick = Arc::new(Tick {
            seq,
            scene: scene.clone(),
            status,
        });
        // A failed send means the driver task is gone: no command comes.
        let mut emitted = None;
        let sent = self.ticks.send(Some(tick)).is_ok();
        let mut idle = 0;
        while sent && emitted.is_none() && idle < MAX_IDLE_POLLS {
            let Some(msg) = self.next_message() else {
                idle += 1;
                continue;
            };
            match msg {
                Msg::Event(e) => {
                    if matches!(e, TraceEvent::Finished { .. }) {
                        self.finished = true;
                    }
                    self.trace.events.push(e);
                }
                Msg::Emit {
                    seq: s,
                    command,
                    step,
                    phase,
                    fresh,
                } if s == seq => emitted = Some((command, step, phase, fresh)),
                Msg::Emit { .. } => {}
            }
        }
        let fallback_fresh = self
            .trace
            .ticks
            .last()
            .is_none_or(|t| t.phase != Phase::Fallback);
        let (command, step, phase, fresh) = emitted.unwrap_or_else(|| {
            if !self.finished {
                self.finished = true;
                self.trace.events.push(TraceEvent::Fault {
                    time: scene.time,
                    what: "the interpreter stopped answering; lane keeping".into(),
                });
            }
            (
                PlannerCommand::KEEP_LANE,
                None,
                Phase::Fallback,
                fallback_fresh,
            )
        });
        self.active = step.clone();
        self.fresh = fresh;
        self.trace.ticks.push(TickRecord {
            seq,
            step: scene.step,
            time: scene.time,
            status,
            intervention,
            active: step,
            phase,
            fresh,
            command,
        });
        command
    }

    /// The next message of the futures: one already sent, or what one poll
    /// of the driver sends. `None` when a poll sent nothing (or the driver
    /// has ended and everything it sent was read).
    fn next_message(&mut self) -> Option<Msg> {
        if let Ok(m) = self.msgs.try_recv() {
            return Some(m);
        }
        let driver = self.driver.as_mut()?;
        let mut cx = TaskContext::from_waker(Waker::noop());
        if driver.as_mut().poll(&mut cx).is_ready() {
            self.driver = None;
        }
        self.msgs.try_recv().ok()
    }

    /// Whether the last tick's command starts a new planner episode: the
    /// first tick of a step's holding or own planner, of a new run of a
    /// repeated step, of a guard's switch, or of the fallback. A planner
    /// that keeps state across ticks (a lane change in progress) must
    /// restart when this is true, even if the command equals the previous
    /// tick's: two consecutive `change_right` runs are two changes.
    pub fn fresh_command(&self) -> bool {
        self.fresh
    }

    /// The trace so far.
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// The trace, consuming the runner.
    pub fn into_trace(self) -> Trace {
        self.trace
    }

    /// Whether the schedule has ended (completed, aborted or switched);
    /// the runner then emits lane keeping.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// The step (or, after a guard switch, the guard) whose command was
    /// emitted on the last tick.
    pub fn active_step(&self) -> Option<&str> {
        self.active.as_deref()
    }
}
