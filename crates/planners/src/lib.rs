//! `point-planners`: the five Frenet MPC motion planners (QPs solved by
//! Clarabel), the safety layer beneath them, and the baseline planners.

pub mod baselines;
pub mod closed_loop;
pub mod command;
pub mod config;
pub mod fallback;
pub mod frenet_trajectory;
pub mod gap_acceptance;
pub mod gap_seeking;
pub mod input;
pub mod lane_change;
pub mod lane_keep;
pub mod lateral;
pub mod longitudinal;
pub mod mpc;
pub mod qp;
pub mod reference;
pub mod row_groups;
pub mod safety;
pub mod speed_change;
pub mod speed_profile;
pub mod stack;

pub use command::{PlannerCommand, PlannerKind, PlannerStatus};
pub use config::PlannerConfig;
pub use input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
pub use lane_change::ChangePhase;
pub use qp::SolverSettings;
pub use stack::PlannerStack;
