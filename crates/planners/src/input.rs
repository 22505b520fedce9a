//! What every ego planner sees each tick, and what it returns.

use point_sim::behaviour::PlannerStatus;
use point_sim::{
    AgentState, LaneGraph, LaneId, Observation, SceneGraph, Trajectory, VehicleParams,
};
use serde::{Deserialize, Serialize};

/// The inputs of one planning call (nuPlan's `PlannerInput` plus the
/// scene graph).
#[derive(Debug, Clone, Copy)]
pub struct PlanningInput<'a> {
    /// The map.
    pub map: &'a LaneGraph,
    /// Ego vehicle parameters.
    pub vehicle: &'a VehicleParams,
    /// The current observation (ego state and agents).
    pub observation: &'a Observation,
    /// The scene graph of this tick.
    pub scene: &'a SceneGraph,
    /// The route as a lane sequence (may be empty: follow successors).
    pub route: &'a [LaneId],
    /// The expert's rear-axle trajectory, for log replay.
    pub expert: Option<&'a [AgentState]>,
}

/// Solver figures of one planning call. Counts only: wall times are
/// measured by benchmarks, never stored in results, so runs stay
/// bit-identical.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanInfo {
    /// QPs solved in this call.
    pub qp_solves: u32,
    /// Interior-point iterations summed over those solves.
    pub qp_iterations: u32,
    /// Solves that did not reach Solved/AlmostSolved, with the status name.
    pub qp_failures: Vec<String>,
    /// Free-form note (e.g. "gap unsafe: left rear ttc 1.2 s").
    pub note: Option<String>,
}

/// A planner's output: a trajectory starting at the current time, 0.1 s
/// apart over at least 4 s, and a status.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The planned rear-axle trajectory in the world frame.
    pub trajectory: Trajectory,
    /// Running, Blocked or Done.
    pub status: PlannerStatus,
    /// Solver figures.
    pub info: PlanInfo,
}

/// Anything that can drive the ego for a whole scenario: the schedule
/// interpreter over the five planners, or a baseline.
pub trait EgoPlanner: Send {
    /// Short name for reports.
    fn name(&self) -> String;
    /// Plans from the current tick.
    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan;
}
