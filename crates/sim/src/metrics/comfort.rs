//! `ego_is_comfortable`, after nuPlan's `EgoIsComfortableStatistics`: the
//! score is 1 when six signals stay strictly within nuPlan's bounds at every
//! step, else 0.
//!
//! | signal | bound |
//! |---|---|
//! | longitudinal acceleration | (−4.05, 2.40) m/s² |
//! | lateral acceleration | \|·\| < 4.89 m/s² |
//! | yaw rate | \|·\| < 0.95 rad/s |
//! | yaw acceleration | \|·\| < 1.93 rad/s² |
//! | longitudinal jerk | \|·\| < 4.13 m/s³ |
//! | jerk (of the acceleration magnitude) | \|·\| < 8.37 m/s³ |
//!
//! The signals are computed as nuPlan's `state_extractors` do, with the
//! Savitzky–Golay filter of [`savgol`](super::savgol):
//!
//! - yaw rate and yaw acceleration: first and second derivatives of the
//!   unwrapped rear-axle heading (window 5, degree 2 and 3);
//! - accelerations at the box centre, `a_x = a − r·ω²` and
//!   `a_y = v·ω + r·α` (`a` the recorded longitudinal acceleration, `r` the
//!   rear-axle-to-centre distance), each smoothed with window 8, degree 2;
//! - jerks: first derivatives (window 15, degree 2) of the smoothed `a_x`
//!   and of the smoothed magnitude `|(a_x, a_y)|`.
//!
//! One deliberate difference: nuPlan's kinematic bicycle records the
//! rear-axle acceleration as `(a, 0)`, so its lateral acceleration is only
//! `r·α`; here the centripetal `v·ω` is included, which is what a passenger
//! feels and what the 4.89 m/s² bound was drawn from.

use super::savgol::{savgol, unwrap_angles};
use crate::simulation::History;
use serde::{Deserialize, Serialize};

/// Lower bound of the longitudinal acceleration (m/s²).
pub const MIN_LON_ACCEL: f64 = -4.05;
/// Upper bound of the longitudinal acceleration (m/s²).
pub const MAX_LON_ACCEL: f64 = 2.40;
/// Bound of the absolute lateral acceleration (m/s²).
pub const MAX_ABS_LAT_ACCEL: f64 = 4.89;
/// Bound of the absolute yaw rate (rad/s).
pub const MAX_ABS_YAW_RATE: f64 = 0.95;
/// Bound of the absolute yaw acceleration (rad/s²).
pub const MAX_ABS_YAW_ACCEL: f64 = 1.93;
/// Bound of the absolute longitudinal jerk (m/s³).
pub const MAX_ABS_LON_JERK: f64 = 4.13;
/// Bound of the absolute jerk of the acceleration magnitude (m/s³).
pub const MAX_ABS_JERK: f64 = 8.37;

/// One of the six comfort signals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComfortSignal {
    /// Longitudinal acceleration.
    LonAccel,
    /// Lateral acceleration.
    LatAccel,
    /// Yaw rate.
    YawRate,
    /// Yaw acceleration.
    YawAccel,
    /// Longitudinal jerk.
    LonJerk,
    /// Jerk of the acceleration magnitude.
    Jerk,
}

/// The signals, one value per observation.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ComfortSignals {
    /// Longitudinal acceleration at the box centre (m/s²).
    pub lon_accel: Vec<f64>,
    /// Lateral acceleration at the box centre (m/s²).
    pub lat_accel: Vec<f64>,
    /// Yaw rate (rad/s).
    pub yaw_rate: Vec<f64>,
    /// Yaw acceleration (rad/s²).
    pub yaw_accel: Vec<f64>,
    /// Longitudinal jerk (m/s³).
    pub lon_jerk: Vec<f64>,
    /// Jerk of the acceleration magnitude (m/s³).
    pub jerk: Vec<f64>,
}

/// The metric's result: the score and each signal's extreme.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComfortReport {
    /// 1 or 0.
    pub score: f64,
    /// Smallest longitudinal acceleration (m/s²).
    pub min_lon_accel: f64,
    /// Largest longitudinal acceleration (m/s²).
    pub max_lon_accel: f64,
    /// Largest absolute lateral acceleration (m/s²).
    pub max_abs_lat_accel: f64,
    /// Largest absolute yaw rate (rad/s).
    pub max_abs_yaw_rate: f64,
    /// Largest absolute yaw acceleration (rad/s²).
    pub max_abs_yaw_accel: f64,
    /// Largest absolute longitudinal jerk (m/s³).
    pub max_abs_lon_jerk: f64,
    /// Largest absolute jerk of the acceleration magnitude (m/s³).
    pub max_abs_jerk: f64,
    /// The signals that left their bounds.
    pub violated: Vec<ComfortSignal>,
}

/// Computes the six signals from the ego states; `dt` is the observation
/// spacing (s).
pub fn comfort_signals(history: &History, dt: f64) -> ComfortSignals {
    let r = history.vehicle.rear_axle_to_center;
    let egos: Vec<_> = history.observations.iter().map(|o| o.ego).collect();
    let headings = unwrap_angles(&egos.iter().map(|e| e.pose.heading).collect::<Vec<_>>());
    let yaw_rate = savgol(&headings, 5, 2, 1, dt);
    let yaw_accel = savgol(&headings, 5, 3, 2, dt);
    let (mut ax, mut ay) = (Vec::new(), Vec::new());
    for (k, e) in egos.iter().enumerate() {
        ax.push(e.a - r * yaw_rate[k] * yaw_rate[k]);
        ay.push(e.v * yaw_rate[k] + r * yaw_accel[k]);
    }
    let mag: Vec<f64> = ax.iter().zip(&ay).map(|(x, y)| x.hypot(*y)).collect();
    let lon_accel = savgol(&ax, 8, 2, 0, dt);
    let lat_accel = savgol(&ay, 8, 2, 0, dt);
    let mag = savgol(&mag, 8, 2, 0, dt);
    ComfortSignals {
        lon_jerk: savgol(&lon_accel, 15, 2, 1, dt),
        jerk: savgol(&mag, 15, 2, 1, dt),
        lon_accel,
        lat_accel,
        yaw_rate,
        yaw_accel,
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Computes the metric; `dt` is the observation spacing (s).
pub fn ego_is_comfortable(history: &History, dt: f64) -> ComfortReport {
    let s = comfort_signals(history, dt);
    let (min_lon_accel, max_lon_accel) = if s.lon_accel.is_empty() {
        (0.0, 0.0)
    } else {
        (
            s.lon_accel.iter().copied().fold(f64::INFINITY, f64::min),
            s.lon_accel
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let report_max = [
        (
            ComfortSignal::LatAccel,
            max_abs(&s.lat_accel),
            MAX_ABS_LAT_ACCEL,
        ),
        (
            ComfortSignal::YawRate,
            max_abs(&s.yaw_rate),
            MAX_ABS_YAW_RATE,
        ),
        (
            ComfortSignal::YawAccel,
            max_abs(&s.yaw_accel),
            MAX_ABS_YAW_ACCEL,
        ),
        (
            ComfortSignal::LonJerk,
            max_abs(&s.lon_jerk),
            MAX_ABS_LON_JERK,
        ),
        (ComfortSignal::Jerk, max_abs(&s.jerk), MAX_ABS_JERK),
    ];
    let mut violated = Vec::new();
    let lon_ok = min_lon_accel > MIN_LON_ACCEL && max_lon_accel < MAX_LON_ACCEL;
    if !lon_ok {
        violated.push(ComfortSignal::LonAccel);
    }
    for (signal, value, bound) in report_max {
        if value.is_nan() || value >= bound {
            violated.push(signal);
        }
    }
    ComfortReport {
        score: if violated.is_empty() { 1.0 } else { 0.0 },
        min_lon_accel,
        max_lon_accel,
        max_abs_lat_accel: report_max[0].1,
        max_abs_yaw_rate: report_max[1].1,
        max_abs_yaw_accel: report_max[2].1,
        max_abs_lon_jerk: report_max[3].1,
        max_abs_jerk: report_max[4].1,
        violated,
    }
}
