//! The interpreter's trace: every executed planner command traces back to
//! a step, the trigger values that led there, and the schedule.

use crate::ast::{GuardAction, OnTimeout};
use crate::eval::{AtomValue, Captured};
use point_sim::behaviour::{PlannerCommand, PlannerStatus};
use serde::Serialize;

/// Which kind of phase emitted a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// A step's holding planner, waiting for its start condition.
    Hold,
    /// A step's own planner.
    Plan,
    /// A guard's switched-to behaviour.
    Switch,
    /// Lane keeping after the schedule ended or aborted.
    Fallback,
}

/// One tick as the runner saw it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TickRecord {
    /// Runner tick number, from 1.
    pub seq: u64,
    /// Simulation step of the snapshot.
    pub step: u32,
    /// Simulation time (s).
    pub time: f64,
    /// The planner status reported for the previous tick's command.
    pub status: Option<PlannerStatus>,
    /// A safety-layer intervention reported this tick.
    pub intervention: Option<String>,
    /// The step that emitted the command.
    pub active: Option<String>,
    /// The phase that emitted it.
    pub phase: Phase,
    /// Whether the command starts a new planner episode (see
    /// [`crate::ScheduleRunner::fresh_command`]).
    pub fresh: bool,
    /// The command.
    pub command: PlannerCommand,
}

/// Why a step was entered.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EnterReason {
    /// The first step, at the start.
    Start,
    /// The `next` of a completed step.
    Next {
        /// That step.
        from: String,
    },
    /// The `next` of a step that timed out with `skip`.
    Skip {
        /// That step.
        from: String,
    },
    /// Another run of a repeated step.
    Repeat,
    /// A timeout's `goto`.
    TimeoutGoto {
        /// The step that timed out.
        from: String,
    },
    /// A guard's `goto`.
    GuardGoto {
        /// The guard.
        guard: String,
    },
}

/// Why a step was left.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LeaveReason {
    /// Its completion predicate fired.
    Completed,
    /// Its timeout expired.
    TimedOut {
        /// The timeout (s).
        after: f64,
        /// What happens next.
        then: OnTimeout,
    },
    /// A guard interrupted it.
    Interrupted {
        /// The guard.
        guard: String,
    },
}

/// Why a repeated step stopped repeating.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopEnd {
    /// Its `until` predicate held before a run.
    UntilHolds,
    /// It ran `max_times` times.
    Bound,
}

/// How a run of the schedule ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    /// The last step completed (or there were no steps).
    Completed,
    /// A timeout or guard aborted it, or the interpreter failed.
    Aborted {
        /// Why.
        reason: String,
    },
    /// A guard switched to a behaviour, which has finished.
    Switched {
        /// The guard.
        guard: String,
    },
}

/// Something that happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum TraceEvent {
    /// A step was entered (its timeout clock starts).
    Entered {
        /// Simulation time (s).
        time: f64,
        /// The step.
        step: String,
        /// Which run (1 unless repeated).
        run: u32,
        /// Why.
        reason: EnterReason,
    },
    /// A step's own planner started, after its start condition (if any).
    Started {
        /// Simulation time (s).
        time: f64,
        /// The step.
        step: String,
        /// The start condition's atom values (empty without one).
        values: Vec<AtomValue>,
        /// The vehicles captured.
        captured: Vec<Captured>,
    },
    /// A step was left.
    Left {
        /// Simulation time (s).
        time: f64,
        /// The step.
        step: String,
        /// Why.
        reason: LeaveReason,
        /// The completion predicate's atom values when it fired.
        values: Vec<AtomValue>,
    },
    /// A repeated step stopped repeating.
    LoopEnded {
        /// Simulation time (s).
        time: f64,
        /// The step.
        step: String,
        /// How many runs it made.
        runs: u32,
        /// Why it stopped.
        reason: LoopEnd,
        /// The `until` atom values.
        values: Vec<AtomValue>,
    },
    /// A guard fired.
    GuardFired {
        /// Simulation time (s).
        time: f64,
        /// The guard.
        guard: String,
        /// Its atom values.
        values: Vec<AtomValue>,
        /// What it does.
        then: GuardAction,
    },
    /// The schedule ended; lane keeping follows.
    Finished {
        /// Simulation time (s).
        time: f64,
        /// How.
        outcome: Outcome,
    },
    /// The safety layer intervened (reported from below).
    Intervention {
        /// Simulation time (s).
        time: f64,
        /// What it did.
        what: String,
    },
    /// The interpreter failed internally and fell back to lane keeping.
    Fault {
        /// Simulation time (s).
        time: f64,
        /// What happened.
        what: String,
    },
}

/// The complete trace of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Trace {
    /// The schedule's rationale.
    pub rationale: String,
    /// Every tick, in order.
    pub ticks: Vec<TickRecord>,
    /// Every event, in order.
    pub events: Vec<TraceEvent>,
}

impl Trace {
    /// Steps entered, in order (a repeated step appears once per run).
    pub fn steps_entered(&self) -> Vec<&str> {
        self.events
            .iter()
            .filter_map(|e| match e {
                TraceEvent::Entered { step, .. } => Some(step.as_str()),
                _ => None,
            })
            .collect()
    }

    /// How the run ended, if it has.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.events.iter().find_map(|e| match e {
            TraceEvent::Finished { outcome, .. } => Some(outcome),
            _ => None,
        })
    }
}
