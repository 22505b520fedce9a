//! The interpreter: runs a checked schedule as async tasks on a
//! current-thread tokio runtime, stepped by the simulation clock.
//!
//! Each [`ScheduleRunner::tick`] publishes the scene-graph snapshot and the
//! previous tick's planner status on a watch channel, lets the tasks run
//! until the active one has emitted its command for this tick, and returns
//! that command. There is no wall clock anywhere: elapsed times come from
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
use std::sync::Arc;
use tasks::{Msg, Shared, Tick};
use tokio::sync::{mpsc, watch};

pub use tasks::{MAX_TRANSITIONS_PER_TICK, command};

/// How many times the runner yields to the tasks waiting for a command
/// before it declares them stuck.
const MAX_IDLE_POLLS: usize = 10_000;

/// Why a runner could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// The tokio runtime could not be created.
    #[error("cannot create the interpreter's runtime: {0}")]
    Runtime(#[from] std::io::Error),
}

/// The synchronous facade for the simulation loop: owns a current-thread
/// runtime with the schedule's tasks. It is `Send`, so a bench worker
/// thread can own one per scenario.
#[derive(Debug)]
pub struct ScheduleRunner {
    rt: tokio::runtime::Runtime,
    ticks: watch::Sender<Option<Arc<Tick>>>,
    msgs: mpsc::UnboundedReceiver<Msg>,
    trace: Trace,
    seq: u64,
    finished: bool,
    active: Option<String>,
    fresh: bool,
}

impl ScheduleRunner {
    /// Starts the tasks for a checked schedule. `ctx` resolves
    /// `stop_at` points of interest to world points.
    pub fn new(schedule: &CheckedSchedule, ctx: &Context) -> Result<ScheduleRunner, RunnerError> {
        Self::start(Shared::new(schedule.schedule().clone(), ctx.clone()))
    }

    /// A runner without steps: plain lane keeping, e.g. when a schedule
    /// was rejected.
    pub fn keep_lane() -> Result<ScheduleRunner, RunnerError> {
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

    fn start(shared: Shared) -> Result<ScheduleRunner, RunnerError> {
        let rt = tokio::runtime::Builder::new_current_thread().build()?;
        let (tick_tx, tick_rx) = watch::channel(None);
        let (msg_tx, msg_rx) = mpsc::unbounded_channel();
        let rationale = shared.schedule.rationale.clone();
        rt.spawn(tasks::drive(Arc::new(shared), tick_rx, msg_tx));
        Ok(ScheduleRunner {
            rt,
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
        })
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
        while sent && emitted.is_none() {
            let msgs = &mut self.msgs;
            let msg = self.rt.block_on(async {
                for _ in 0..MAX_IDLE_POLLS {
                    match msgs.try_recv() {
                        Ok(m) => return Some(m),
                        Err(mpsc::error::TryRecvError::Empty) => tokio::task::yield_now().await,
                        Err(mpsc::error::TryRecvError::Disconnected) => return None,
                    }
                }
                None
            });
            match msg {
                Some(Msg::Event(e)) => {
                    if matches!(e, TraceEvent::Finished { .. }) {
                        self.finished = true;
                    }
                    self.trace.events.push(e);
                }
                Some(Msg::Emit {
                    seq: s,
                    command,
                    step,
                    phase,
                    fresh,
                }) if s == seq => emitted = Some((command, step, phase, fresh)),
                Some(Msg::Emit { .. }) => {}
                None => break,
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
