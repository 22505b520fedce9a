//! `point-planners`: the five Frenet MPC motion planners (QPs solved by
//! Clarabel), the safety layer beneath them, and the baseline planners.
//!
//! A [`PlannerCommand`] (keep lane, change left/right, accelerate,
//! decelerate; the vocabulary is `point_sim::behaviour`) goes to the
//! [`PlannerStack`], which plans one tick: the
//! longitudinal QP ([`longitudinal`]) then the lateral QP ([`lateral`]) on a
//! 20 × 0.2 s grid ([`mpc`]), mapped to a world-frame trajectory sampled
//! every 0.1 s ([`frenet_trajectory`]). The [`safety`] layer checks every
//! trajectory against forecast agents and replaces it by emergency braking
//! when needed; no command can switch it off. [`closed_loop`] is the tick
//! loop every method shares (plan, safety, LQR tracking, simulation step),
//! and [`baselines`] holds IDM, PDM-Closed, log replay and the
//! single-planner ablation behind the same [`EgoPlanner`] trait.

pub mod baselines;
pub mod closed_loop;
pub mod config;
pub mod fallback;
pub mod frenet_trajectory;
pub mod gap_acceptance;
pub mod gap_seeking;
pub mod in_lane;
pub mod input;
pub mod keep_lane;
pub mod lane_change;
pub mod lane_path;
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

pub use config::PlannerConfig;
pub use input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
pub use lane_change::ChangePhase;
pub use point_sim::behaviour::{Behaviour, PlannerCommand, PlannerStatus};
pub use qp::SolverSettings;
pub use stack::PlannerStack;
