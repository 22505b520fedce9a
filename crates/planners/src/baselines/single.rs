//! One of the five MPC planners with a fixed command for the whole
//! scenario, through [`PlannerStack`]: the paper's ablations (e.g. "always
//! keep lane", "always change left").

use crate::config::PlannerConfig;
use crate::input::{EgoPlanner, Plan, PlanningInput};
use crate::stack::PlannerStack;
use point_sim::behaviour::PlannerCommand;

/// A fixed-command planner.
#[derive(Debug)]
pub struct SinglePlanner {
    command: PlannerCommand,
    stack: PlannerStack,
}

impl SinglePlanner {
    /// Runs `command` every tick on a stack built with `config`.
    pub fn new(command: PlannerCommand, config: PlannerConfig) -> Self {
        Self {
            command,
            stack: PlannerStack::new(config),
        }
    }

    /// The fixed command.
    pub fn command(&self) -> &PlannerCommand {
        &self.command
    }

    /// The underlying stack (e.g. for the lane-change phase).
    pub fn stack(&self) -> &PlannerStack {
        &self.stack
    }
}

impl EgoPlanner for SinglePlanner {
    /// `single_<planner>`, e.g. `single_change_left`.
    fn name(&self) -> String {
        format!("single_{}", self.command.behaviour().name())
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        self.stack.plan(&self.command, input)
    }
}
