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

use point_planners::{
    EgoPlanner, Plan, PlannerCommand, PlannerStack, PlannerStatus, PlanningInput,
};
use point_schedule_dsl::ScheduleRunner;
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
            .entry(cmd.kind().name().to_string())
            .or_default() += 1;
        if scheduled {
            self.last_status = Some(plan.status);
            self.last_command = Some(cmd);
        }
        plan
    }
}
