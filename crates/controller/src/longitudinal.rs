//! The longitudinal channel: speed tracking by a one-state LQR over the
//! lookahead, and the P controller that takes over when stopping.
//!
//! **Model.** nuPlan holds the acceleration constant over the lookahead
//! `T = N·dt`, so the speed at its end is
//!
//! ```text
//! v_N = v₀ + T a          (A = 1, B = T)
//! ```
//!
//! and the one-step LQR `min q (v_N − v_ref)² + r a²` gives
//!
//! ```text
//! a* = −(T q T + r)⁻¹ T q (v₀ − v_ref) = q T (v_ref − v₀) / (q T² + r).
//! ```
//!
//! With nuPlan's q = 10, r = 1 and T = 1 s that is `a* = 10/11 (v_ref − v₀)`,
//! where `v_ref` is the reference speed at `now + T`.
//!
//! **Stopping.** When both the ego and the reference (at the lookahead) are
//! at or below the stopping speed, `a = −k (v₀ − v_ref)` with k = 0.5.

use crate::config::LqrConfig;
use crate::lqr::{self, LqrError};
use nalgebra::{Matrix1, Vector1};

/// The LQR acceleration (m/s²) that brings the speed from `v0` towards
/// `v_ref` at the end of the lookahead.
pub fn lqr_accel(v0: f64, v_ref: f64, config: &LqrConfig) -> Result<f64, LqrError> {
    let a = Matrix1::new(1.0);
    let b = Matrix1::new(config.lookahead());
    let u = lqr::one_step_input(
        &a,
        &b,
        &Vector1::zeros(),
        &Matrix1::new(config.q_longitudinal),
        &Matrix1::new(config.r_longitudinal),
        &Vector1::new(v0),
        &Vector1::new(v_ref),
    )?;
    Ok(u[0])
}

/// The stopping controller, `a = −k (v₀ − v_ref)` (m/s²).
pub fn stopping_accel(v0: f64, v_ref: f64, gain: f64) -> f64 {
    -gain * (v0 - v_ref)
}

/// Whether the stopping controller takes over: both speeds at or below
/// `stopping_velocity` (nuPlan compares with `<=`).
pub fn should_stop(v0: f64, v_ref: f64, stopping_velocity: f64) -> bool {
    v0 <= stopping_velocity && v_ref <= stopping_velocity
}

/// The speeds the ego is predicted to have at the N model steps of the
/// lookahead under a constant acceleration: `v_k = v₀ + k·dt·a`, k = 0 … N−1.
/// The lateral model is linearised around them.
pub fn velocity_profile(v0: f64, accel: f64, config: &LqrConfig) -> Vec<f64> {
    (0..config.tracking_horizon)
        .map(|k| v0 + k as f64 * config.discretization_time * accel)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nuplan_gain_is_ten_elevenths() {
        let c = LqrConfig::nuplan();
        let a = lqr_accel(10.0, 12.0, &c).unwrap();
        assert!((a - 20.0 / 11.0).abs() < 1e-14);
        assert_eq!(lqr_accel(7.0, 7.0, &c).unwrap(), 0.0);
    }

    #[test]
    fn gain_formula_for_another_lookahead() {
        // T = 0.5 s, q = 4, r = 2: a = 4·0.5·Δv/(4·0.25 + 2) = 2/3 Δv.
        let c = LqrConfig {
            tracking_horizon: 5,
            q_longitudinal: 4.0,
            r_longitudinal: 2.0,
            ..LqrConfig::nuplan()
        };
        assert!((lqr_accel(3.0, 0.0, &c).unwrap() + 2.0).abs() < 1e-14);
    }

    #[test]
    fn stopping_law_and_switch() {
        assert!((stopping_accel(0.2, 0.0, 0.5) + 0.1).abs() < 1e-15);
        assert!(should_stop(0.2, 0.1, 0.2));
        assert!(!should_stop(0.21, 0.0, 0.2));
        assert!(!should_stop(0.0, 0.3, 0.2));
    }

    #[test]
    fn velocity_profile_is_the_constant_acceleration_ramp() {
        let p = velocity_profile(5.0, 2.0, &LqrConfig::nuplan());
        assert_eq!(p.len(), 10);
        assert!((p[0] - 5.0).abs() < 1e-15 && (p[9] - 6.8).abs() < 1e-12);
    }
}
