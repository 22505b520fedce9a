//! The ego vehicle: Chrysler Pacifica parameters and nuPlan's kinematic
//! bicycle model with first-order actuator lags.
//!
//! **Command type.** [`EgoCommand`] holds a desired longitudinal
//! acceleration (m/s²) and a desired steering *rate* (rad/s), the output of
//! nuPlan's LQR tracker. Each step:
//!
//! 1. the acceleration passes a first-order lag, `a' = a + dt/(dt+τₐ)·(a* − a)`;
//! 2. the ideal steering angle `δ* = δ + δ̇*·dt` passes a lag with τ_δ, and the
//!    applied steering rate is `(δ' − δ)/dt`;
//! 3. the state is integrated by forward Euler, `x += v cosθ dt`,
//!    `y += v sinθ dt`, `θ += v tanδ / L dt`, `v += a' dt`, `δ = clamp(δ', ±δmax)`.
//!
//! The reference point is the rear axle, as in nuPlan.

use crate::geometry::{OrientedBox, Pose, wrap_angle};
use serde::{Deserialize, Serialize};

/// Geometry and actuator parameters of a vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleParams {
    /// Distance between the axles (m).
    pub wheelbase: f64,
    /// Box length (m).
    pub length: f64,
    /// Box width (m).
    pub width: f64,
    /// Distance from the rear axle forward to the box centre (m).
    pub rear_axle_to_center: f64,
    /// Time constant of the acceleration lag (s).
    pub accel_time_constant: f64,
    /// Time constant of the steering lag (s).
    pub steer_time_constant: f64,
    /// Steering angle limit (rad), symmetric.
    pub max_steer: f64,
}

impl VehicleParams {
    /// The Chrysler Pacifica used by nuPlan.
    pub const PACIFICA: VehicleParams = VehicleParams {
        wheelbase: 3.089,
        length: 5.176,
        width: 2.297,
        rear_axle_to_center: 1.461,
        accel_time_constant: 0.2,
        steer_time_constant: 0.05,
        max_steer: std::f64::consts::FRAC_PI_3,
    };

    /// Distance from the box centre back to the rear bumper (m).
    pub fn rear_overhang_from_axle(&self) -> f64 {
        self.length / 2.0 - self.rear_axle_to_center
    }
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self::PACIFICA
    }
}

/// The ego's dynamic state, referenced at the rear axle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EgoState {
    /// Rear-axle pose.
    pub pose: Pose,
    /// Longitudinal speed (m/s).
    pub v: f64,
    /// Longitudinal acceleration actually applied (m/s²).
    pub a: f64,
    /// Steering angle (rad).
    pub steer: f64,
    /// Steering rate actually applied (rad/s).
    pub steer_rate: f64,
}

impl EgoState {
    /// A state at `pose` moving at `v` with no acceleration or steering.
    pub fn at(pose: Pose, v: f64) -> Self {
        Self {
            pose,
            v,
            a: 0.0,
            steer: 0.0,
            steer_rate: 0.0,
        }
    }

    /// The centre of the vehicle box.
    pub fn center(&self, params: &VehicleParams) -> Pose {
        self.pose.advanced(params.rear_axle_to_center)
    }

    /// The vehicle's box.
    pub fn bounding_box(&self, params: &VehicleParams) -> OrientedBox {
        OrientedBox::new(self.center(params), params.length, params.width)
    }

    /// Yaw rate from the bicycle relation `v tanδ / L` (rad/s).
    pub fn yaw_rate(&self, params: &VehicleParams) -> f64 {
        self.v * self.steer.tan() / params.wheelbase
    }
}

/// A control command for the ego: desired acceleration and steering rate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EgoCommand {
    /// Desired longitudinal acceleration (m/s²).
    pub accel: f64,
    /// Desired steering rate (rad/s).
    pub steer_rate: f64,
}

/// nuPlan's kinematic bicycle with first-order actuator lags.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct KinematicBicycle {
    /// Vehicle parameters.
    pub params: VehicleParams,
}

impl KinematicBicycle {
    /// A model for the given vehicle.
    pub fn new(params: VehicleParams) -> Self {
        Self { params }
    }

    /// Advances `state` by `dt` under `cmd`.
    pub fn step(&self, state: &EgoState, cmd: &EgoCommand, dt: f64) -> EgoState {
        let p = &self.params;
        let accel = state.a + dt / (dt + p.accel_time_constant) * (cmd.accel - state.a);
        let ideal_steer = state.steer + cmd.steer_rate * dt;
        let lagged_steer =
            state.steer + dt / (dt + p.steer_time_constant) * (ideal_steer - state.steer);
        let steer = lagged_steer.clamp(-p.max_steer, p.max_steer);
        let steer_rate = (steer - state.steer) / dt;
        let (sin, cos) = state.pose.heading.sin_cos();
        let yaw_rate = state.v * state.steer.tan() / p.wheelbase;
        EgoState {
            pose: Pose::new(
                state.pose.x + state.v * cos * dt,
                state.pose.y + state.v * sin * dt,
                wrap_angle(state.pose.heading + yaw_rate * dt),
            ),
            v: state.v + accel * dt,
            a: accel,
            steer,
            steer_rate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_constant_speed() {
        let m = KinematicBicycle::default();
        let mut s = EgoState::at(Pose::new(0.0, 0.0, 0.0), 10.0);
        for _ in 0..10 {
            s = m.step(&s, &EgoCommand::default(), 0.1);
        }
        assert!((s.pose.x - 10.0).abs() < 1e-12);
        assert_eq!(s.pose.y, 0.0);
    }

    #[test]
    fn acceleration_lag_is_first_order() {
        // After one step of 0.1 s towards 3 m/s² with τ = 0.2 s: 3·0.1/0.3 = 1.
        let m = KinematicBicycle::default();
        let s0 = EgoState::at(Pose::new(0.0, 0.0, 0.0), 5.0);
        let s1 = m.step(
            &s0,
            &EgoCommand {
                accel: 3.0,
                steer_rate: 0.0,
            },
            0.1,
        );
        assert!((s1.a - 1.0).abs() < 1e-12);
        assert!((s1.v - 5.1).abs() < 1e-12);
        // Converges to the command.
        let mut s = s1;
        for _ in 0..50 {
            s = m.step(
                &s,
                &EgoCommand {
                    accel: 3.0,
                    steer_rate: 0.0,
                },
                0.1,
            );
        }
        assert!((s.a - 3.0).abs() < 1e-6);
    }

    #[test]
    fn steering_is_lagged_and_limited() {
        let m = KinematicBicycle::default();
        let s0 = EgoState::at(Pose::new(0.0, 0.0, 0.0), 5.0);
        // Ideal steer 0.1 rad, lag factor 0.1/0.15 = 2/3.
        let s1 = m.step(
            &s0,
            &EgoCommand {
                accel: 0.0,
                steer_rate: 1.0,
            },
            0.1,
        );
        assert!((s1.steer - 0.1 * 2.0 / 3.0).abs() < 1e-12);
        assert!((s1.steer_rate - 2.0 / 3.0).abs() < 1e-12);
        let mut s = s1;
        for _ in 0..100 {
            s = m.step(
                &s,
                &EgoCommand {
                    accel: 0.0,
                    steer_rate: 5.0,
                },
                0.1,
            );
        }
        assert!((s.steer - std::f64::consts::FRAC_PI_3).abs() < 1e-12);
    }

    #[test]
    fn steady_turn_matches_bicycle_radius() {
        // With δ fixed, the yaw rate is v tanδ / L.
        let m = KinematicBicycle::default();
        let mut s = EgoState::at(Pose::new(0.0, 0.0, 0.0), 10.0);
        s.steer = 0.05;
        let s1 = m.step(&s, &EgoCommand::default(), 0.1);
        let expected = 10.0 * 0.05f64.tan() / 3.089 * 0.1;
        assert!((s1.pose.heading - expected).abs() < 1e-12);
    }

    #[test]
    fn box_centre_is_ahead_of_the_rear_axle() {
        let s = EgoState::at(Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2), 0.0);
        let c = s.center(&VehicleParams::PACIFICA);
        assert!(c.x.abs() < 1e-12 && (c.y - 1.461).abs() < 1e-12);
    }
}
