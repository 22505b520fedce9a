//! The planner stack's configuration, with its validation.

use crate::gap_acceptance::GapAcceptanceConfig;
use crate::lateral::LateralConfig;
use crate::longitudinal::LongitudinalConfig;
use crate::mpc::Stitching;
use crate::qp::SolverSettings;
use serde::{Deserialize, Serialize};

/// Everything the five planners can be tuned by.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlannerConfig {
    /// Horizon steps N of the QPs.
    pub steps: usize,
    /// QP step Δt (s).
    pub dt: f64,
    /// Trajectory samples per QP step: the plan is sampled every Δt / M
    /// from the exact piecewise-constant-jerk solution, so the trajectory
    /// has N·M + 1 samples. With Δt = 0.2 s and M = 2 the tracker gets the
    /// simulation's 0.1 s resolution from QPs half the size.
    pub substeps: usize,
    /// Lateral QP.
    pub lateral: LateralConfig,
    /// Longitudinal QP.
    pub longitudinal: LongitudinalConfig,
    /// Gap acceptance for lane changes.
    pub gap: GapAcceptanceConfig,
    /// Clarabel settings.
    pub solver: SolverSettings,
    /// Lateral acceleration that caps the speed in curves, v ≤ √(a/|κ|) (m/s²).
    pub curve_lateral_accel: f64,
    /// Rate of the speed reference ramp when keeping lane (m/s²).
    pub keep_rate: f64,
    /// Acceleration used by Accelerate when its `accel` is not a positive
    /// number (m/s²).
    pub default_accel: f64,
    /// Deceleration used by Decelerate when its `decel` is not a positive
    /// number (m/s²).
    pub default_decel: f64,
    /// Braking of the fallback profile when a QP fails (m/s²).
    pub fallback_decel: f64,
    /// A speed target counts as reached within this tolerance (m/s).
    pub speed_tolerance: f64,
    /// Below this speed the ego counts as stopped (m/s).
    pub stopped_speed: f64,
    /// A stop point counts as reached within this distance (m).
    pub stop_tolerance: f64,
    /// A lane change is done when the box centre is this close to the
    /// target centerline (m)...
    pub change_done_offset: f64,
    /// ... and the heading error is below this (rad).
    pub change_done_heading: f64,
    /// When a plan continues from the last one.
    pub stitching: Stitching,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            steps: 20,
            dt: 0.2,
            substeps: 2,
            lateral: LateralConfig::default(),
            longitudinal: LongitudinalConfig::default(),
            gap: GapAcceptanceConfig::default(),
            solver: SolverSettings::TUNED,
            curve_lateral_accel: 2.0,
            keep_rate: 1.0,
            default_accel: 1.0,
            default_decel: 2.0,
            fallback_decel: 2.0,
            speed_tolerance: 0.3,
            stopped_speed: 0.1,
            stop_tolerance: 1.0,
            change_done_offset: 0.5,
            change_done_heading: 0.05,
            stitching: Stitching::default(),
        }
    }
}

/// Why a configuration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A field is out of its range.
    #[error("planner config: {field} = {value} ({why})")]
    Invalid {
        /// The field, as a path (`lateral.max_accel`).
        field: &'static str,
        /// The value.
        value: f64,
        /// The allowed range.
        why: &'static str,
    },
    /// Clarabel refused to set up a QP.
    #[error("planner config: QP setup failed: {0}")]
    Qp(#[from] crate::qp::QpError),
}

impl PlannerConfig {
    /// The horizon duration N·Δt (s).
    pub fn horizon_seconds(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// Checks every field; the first bad one is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let lat = &self.lateral;
        let lon = &self.longitudinal;
        let gap = &self.gap;
        let positive: &[(&'static str, f64)] = &[
            ("dt", self.dt),
            ("lateral.max_accel", lat.max_accel),
            ("lateral.max_jerk", lat.max_jerk),
            ("lateral.max_heading_error", lat.max_heading_error),
            ("lateral.min_lateral_speed", lat.min_lateral_speed),
            ("lateral.slack_penalty", lat.slack_penalty),
            ("longitudinal.w_speed", lon.w_speed),
            ("longitudinal.max_accel", lon.max_accel),
            ("longitudinal.max_brake", lon.max_brake),
            ("longitudinal.max_jerk", lon.max_jerk),
            ("longitudinal.slack_penalty", lon.slack_penalty),
            ("gap.slack_tolerance", gap.slack_tolerance),
            ("gap.abort_factor", gap.abort_factor),
            ("gap.abort_slack", gap.abort_slack),
            ("solver.tol", self.solver.tol),
            ("curve_lateral_accel", self.curve_lateral_accel),
            ("keep_rate", self.keep_rate),
            ("default_accel", self.default_accel),
            ("default_decel", self.default_decel),
            ("fallback_decel", self.fallback_decel),
            ("speed_tolerance", self.speed_tolerance),
            ("stopped_speed", self.stopped_speed),
            ("stop_tolerance", self.stop_tolerance),
            ("change_done_offset", self.change_done_offset),
            ("change_done_heading", self.change_done_heading),
            ("stitching.max_offset", self.stitching.max_offset),
            ("stitching.max_along", self.stitching.max_along),
            ("stitching.max_speed", self.stitching.max_speed),
            ("lateral.w_offset", lat.w_offset),
            ("solver.max_iter", self.solver.max_iter as f64),
        ];
        for &(field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError::Invalid {
                    field,
                    value,
                    why: "must be a positive finite number",
                });
            }
        }
        let non_negative: &[(&'static str, f64)] = &[
            ("lateral.w_rate", lat.w_rate),
            ("lateral.w_accel", lat.w_accel),
            ("lateral.w_jerk", lat.w_jerk),
            ("lateral.w_terminal_offset", lat.w_terminal_offset),
            ("lateral.w_terminal_rate", lat.w_terminal_rate),
            ("lateral.w_terminal_accel", lat.w_terminal_accel),
            ("lateral.margin", lat.margin),
            ("longitudinal.w_accel", lon.w_accel),
            ("longitudinal.w_jerk", lon.w_jerk),
            ("longitudinal.min_gap", lon.min_gap),
            ("longitudinal.headway", lon.headway),
            ("longitudinal.headway_ramp", lon.headway_ramp),
            ("longitudinal.change_headway", lon.change_headway),
            ("longitudinal.stop_headway", lon.stop_headway),
            ("gap.min_front_gap", gap.min_front_gap),
            ("gap.min_rear_gap", gap.min_rear_gap),
            ("gap.min_front_ttc", gap.min_front_ttc),
            ("gap.min_rear_ttc", gap.min_rear_ttc),
        ];
        for &(field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ConfigError::Invalid {
                    field,
                    value,
                    why: "must be a non-negative finite number",
                });
            }
        }
        if !(1..=20).contains(&self.substeps) {
            return Err(ConfigError::Invalid {
                field: "substeps",
                value: self.substeps as f64,
                why: "must be within 1..=20",
            });
        }
        if !(10..=400).contains(&self.steps) {
            return Err(ConfigError::Invalid {
                field: "steps",
                value: self.steps as f64,
                why: "must be within 10..=400",
            });
        }
        if self.dt > 1.0 {
            return Err(ConfigError::Invalid {
                field: "dt",
                value: self.dt,
                why: "must be at most 1 s",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_errors_name_the_field() {
        assert!(PlannerConfig::default().validate().is_ok());
        assert!(PlannerConfig::default().horizon_seconds() >= 4.0);
        let mut c = PlannerConfig::default();
        c.lateral.max_accel = f64::NAN;
        let e = c.validate().unwrap_err();
        assert!(e.to_string().contains("lateral.max_accel"), "{e}");
        let c = PlannerConfig {
            steps: 3,
            ..PlannerConfig::default()
        };
        assert!(c.validate().unwrap_err().to_string().contains("steps"));
    }
}
