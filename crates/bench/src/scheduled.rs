//! Mode III as an [`EgoPlanner`]: a checked schedule run by the interpreter
//! over the five planners.
//!
//! The schedule arrives `latency` simulated seconds after the instruction;
//! until then the ego keeps its lane. Each tick the interpreter sees the
//! scene graph, the planner status of the previous tick and any safety
//! intervention, and emits the one planner command that the
//! [`PlannerStack`] then plans. When a schedule has ended, a commanded stop
//! (a decelerate to 0 m/s) is held, since "stop" means staying stopped;
//! anything else hands over to plain lane keeping.

use crate::drive::Drive;
use crate::interpretation::{self, Interpretation};
use crate::method::LlmSpec;
use crate::record::LlmUsage;
use point_planners::{
    EgoPlanner, Plan, PlannerCommand, PlannerConfig, PlannerStack, PlannerStatus, PlanningInput,
};
use point_schedule_dsl::trace::{LeaveReason, TraceEvent};
use point_schedule_dsl::{Context, ScheduleRunner};
use std::collections::BTreeMap;

/// The scheduled policy of one run.
pub struct ScheduledPolicy {
    runner: ScheduleRunner,
    stack: PlannerStack,
    arrival: f64,
    last_status: Option<PlannerStatus>,
    /// Intervention of the previous tick, fed to the interpreter's trace.
    pub pending_intervention: Option<String>,
    held_stop: Option<PlannerCommand>,
    last_command: Option<PlannerCommand>,
    /// Ticks per planner kind.
    pub planner_ticks: BTreeMap<String, u32>,
}

impl ScheduledPolicy {
    /// A policy running `runner`, whose schedule arrives at `arrival` (s).
    pub fn new(runner: ScheduleRunner, stack: PlannerStack, arrival: f64) -> Self {
        Self {
            runner,
            stack,
            arrival,
            last_status: None,
            pending_intervention: None,
            held_stop: None,
            last_command: None,
            planner_ticks: BTreeMap::new(),
        }
    }

    /// The interpreter, for its trace.
    pub fn runner(&self) -> &ScheduleRunner {
        &self.runner
    }

    /// The planner command of the last scheduled tick (`None` before the
    /// schedule arrived: lane keeping).
    pub fn last_planner_command(&self) -> Option<PlannerCommand> {
        self.last_command
    }

    fn command(&mut self, input: &PlanningInput<'_>) -> PlannerCommand {
        if input.observation.time + 1e-9 < self.arrival {
            return PlannerCommand::KEEP_LANE;
        }
        if let Some(stop) = self.held_stop {
            return stop;
        }
        let cmd = self.runner.tick(
            input.scene,
            self.last_status,
            self.pending_intervention.take(),
        );
        if let Some(last @ PlannerCommand::Decelerate { target_speed, .. }) = self.last_command
            && self.runner.finished()
            && target_speed == 0.0
        {
            self.held_stop = Some(last);
            return last;
        }
        cmd
    }
}

impl EgoPlanner for ScheduledPolicy {
    fn name(&self) -> String {
        "ours".into()
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        let scheduled = input.observation.time + 1e-9 >= self.arrival;
        let cmd = self.command(input);
        // Two consecutive runs of the same command (e.g. change_right twice)
        // are two planner episodes: restart the stack's episode state.
        if scheduled && self.held_stop.is_none() && self.runner.fresh_command() {
            self.stack.reset();
        }
        let plan = self.stack.plan(&cmd, input);
        *self
            .planner_ticks
            .entry(cmd.behaviour().name().to_string())
            .or_default() += 1;
        if scheduled {
            self.last_status = Some(plan.status);
            self.last_command = Some(cmd);
        }
        plan
    }
}

/// Runs `ours` (Mode III) for one pair: interpret the instruction in the
/// first tick's scene, check the schedule, then tick the closed loop with
/// the scheduled policy to the horizon, feeding safety interventions back
/// to the interpreter's trace.
pub(crate) fn drive(d: &mut Drive<'_>) -> Result<(), String> {
    let llm = d.llm.cloned().unwrap_or(LlmSpec::Oracle);
    let scene0 = d.first_scene();
    let ctx = Context::from_scenario(d.scenario, d.map);
    let (checked, interp): (_, Interpretation) = interpretation::interpret(
        &d.view.instruction,
        d.label,
        &llm,
        d.backends,
        &scene0,
        &ctx,
        d.method.context(),
    );
    let runner = match checked.as_ref() {
        Some(c) => ScheduleRunner::new(c, &ctx),
        None => ScheduleRunner::keep_lane(),
    };
    // The schedule arrives after the modelled delay: fixed, sampled or
    // measured (the recorded latency under replay).
    let latency = d.applied_latency(&interp.record.calls);
    d.record_llm(
        interp.behaviours.clone(),
        Some(interp.intents.clone()),
        interp.fallback,
        LlmUsage {
            calls: interp.calls,
            prompt_tokens: interp.record.usage.prompt_tokens.into(),
            completion_tokens: interp.record.usage.completion_tokens.into(),
            sim_latency_s: latency,
        },
        interp.record.latency_ms as f64,
    );
    let mut policy =
        ScheduledPolicy::new(runner, PlannerStack::new(PlannerConfig::default()), latency);
    while let Some(tick) = d.lp.tick(d.sim, &mut policy) {
        policy.pending_intervention = tick
            .intervened
            .then(|| "safety layer: emergency deceleration".to_string());
    }
    let t = policy.runner().trace();
    d.trace.steps_entered = t.steps_entered().iter().map(|s| s.to_string()).collect();
    for e in &t.events {
        match e {
            TraceEvent::Left {
                reason: LeaveReason::TimedOut { .. },
                ..
            } => d.trace.timeouts += 1,
            TraceEvent::GuardFired { .. } => d.trace.guard_interrupts += 1,
            _ => {}
        }
    }
    d.trace.outcome = if policy.runner().finished() {
        "finished".into()
    } else {
        "running".into()
    };
    d.trace.planner_ticks = policy.planner_ticks.clone();
    *d.decisions = Some(t.clone());
    Ok(())
}
