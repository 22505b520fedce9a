//! `point-planners`: the five Frenet MPC motion planners (QPs solved by
//! Clarabel), the safety layer beneath them, and the baseline planners.

pub mod command;
pub mod input;

pub use command::{PlannerCommand, PlannerKind, PlannerStatus};
pub use input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
