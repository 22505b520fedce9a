//! `point-planners`: the five Frenet MPC motion planners (QPs solved by
//! Clarabel), the safety layer beneath them, and the baseline planners.
//! (In progress.)

pub mod command;

pub use command::{PlannerCommand, PlannerKind, PlannerStatus};
