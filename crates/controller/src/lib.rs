//! `point-controller` turns the planners' time-stamped reference
//! trajectories into the ego's actuator commands. It reproduces nuPlan's
//! two-stage LQR tracker (nuplan-devkit `LQRTracker`): a one-state
//! longitudinal LQR on the speed error over a 1 s lookahead (Q = 10, R = 1),
//! then a lateral LQR on the error state (lateral error, heading error,
//! steering angle) with Q = diag(1, 10, 0) and R = 1 on the steering rate,
//! linearised around the predicted speed and the reference curvature with
//! curvature feedforward (plus a chord term for the Euler-integrated plant,
//! see [`lateral`]), and a P controller (gain 0.5) below 0.2 m/s. Its
//! output, [`point_sim::EgoCommand`], drives [`point_sim::KinematicBicycle`].
//! It sits below the safety layer in the control stack, and PDM-Closed uses
//! it to roll proposals forward.
//!
//! Modules: [`lqr`] holds the generic discrete LQR solvers (single-stage,
//! finite-horizon Riccati recursion, DARE); [`longitudinal`] and [`lateral`]
//! the two subproblems; [`tracker`] the [`LqrTracker`] that ties them
//! together; [`config`] the tuning ([`LqrConfig`]).

pub mod config;
pub mod lateral;
pub mod longitudinal;
pub mod lqr;
pub mod tracker;

pub use config::{ConfigError, LateralSolver, LqrConfig};
pub use lqr::LqrError;
pub use tracker::{LqrTracker, TrackError};
