//! Baseline planners, each an [`EgoPlanner`](crate::EgoPlanner) that can
//! drive the ego for a whole scenario on its own:
//!
//! - [`IdmPlanner`]: nuPlan's IDM planner (lane following, IDM speed);
//! - [`PdmClosed`]: PDM-Closed from tuplan_garage (15 IDM proposals,
//!   simulated with the LQR tracker and the bicycle model, scored);
//! - [`LogReplay`]: replays the expert trajectory;
//! - [`SinglePlanner`]: one of the five MPC planners with a fixed command
//!   for the whole scenario (the paper's ablations).
//!
//! [`crate::lane_path`] holds the reference path and trajectory helpers they share
//! with the safety layer.

pub mod idm;
pub mod log_replay;
pub mod pdm_closed;
pub mod single;

pub use crate::lane_path::LanePath;
pub use idm::{IdmPlanner, IdmPlannerConfig};
pub use log_replay::LogReplay;
pub use pdm_closed::{PdmClosed, PdmConfig, PdmEvaluation, Proposal, ProposalScore};
pub use single::SinglePlanner;
