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
//! Two definitions of the signals are computed, both with the
//! Savitzky–Golay filter of [`savgol`](super::savgol) (window 8, degree 2
//! to smooth an acceleration; window 15, degree 2 for a jerk; window 5,
//! degree 2 and 3 for the yaw rate and yaw acceleration of the unwrapped
//! rear-axle heading).
//!
//! **[`ComfortDefinition::NuPlan`], the metric's score.** nuPlan's
//! `state_extractors` read the recorded ego state. Its closed-loop state
//! comes from the kinematic bicycle, which records the rear-axle
//! acceleration as `(a, 0)`, the angular velocity `ω = v·tanδ / L` and the
//! angular acceleration `α = (ω_k − ω_{k−1}) / dt`; `DynamicCarState.
//! center_acceleration_2d` moves that acceleration to the box centre with
//! `get_acceleration_shifted`, which adds `r·ω²` and `r·α` (`r` the
//! rear-axle-to-centre distance) both to the *x* component (rigid-body
//! kinematics would put `−r·ω²` on x and `r·α` on y; nuPlan's formula is
//! reproduced as it is). So, per step:
//!
//! - longitudinal acceleration (`acceleration_coordinate = "x"`):
//!   `a + r·ω² + r·α`, smoothed;
//! - lateral acceleration (`"y"`): the recorded lateral component, 0 in
//!   closed loop, so this bound never binds;
//! - the magnitude behind the jerk (`"magnitude"`): `DynamicCarState.
//!   acceleration`, the norm of the *rear-axle* acceleration, `|a|`,
//!   smoothed;
//! - longitudinal jerk and jerk: derivatives of the smoothed x and
//!   magnitude series;
//! - yaw rate and yaw acceleration: derivatives of the heading.
//!
//! Every series is rounded to 8 decimals as nuPlan's `np.round` does. For
//! the first observation, which has no predecessor, `α = 0`. A history
//! whose states carry no steering angle (hand-built ones) reads `ω = 0`
//! here whatever its headings do, exactly as nuPlan would.
//!
//! **[`ComfortDefinition::Felt`], reported beside it.** What a passenger at
//! the box centre feels: `ω` and `α` are the filtered derivatives of the
//! heading (as for the yaw signals), and the rear-axle acceleration
//! `(a, 0)` is moved to the centre by rigid-body kinematics,
//! `a_x = a − r·ω²` and `a_y = v·ω + r·α`, the centripetal `v·ω` included;
//! the jerk is that of the smoothed `|(a_x, a_y)|`. Unlike nuPlan's, its
//! lateral bound binds in curves and lane changes (a 10 m/s, 0.5 rad/s turn
//! fails it). No rounding.

use super::savgol::{savgol, unwrap_angles};
use crate::ego::{EgoState, VehicleParams};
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
/// Decimals nuPlan rounds every comfort series to (`np.round(.., 8)`).
pub const NUPLAN_DECIMALS: i32 = 8;

/// How the comfort signals are built from the ego states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComfortDefinition {
    /// nuPlan's: the recorded state's rear-axle acceleration, angular
    /// velocity and angular acceleration, shifted to the centre as
    /// `get_acceleration_shifted` does; lateral acceleration 0 in closed
    /// loop. The metric's score.
    #[default]
    NuPlan,
    /// The acceleration felt at the box centre: heading-derived yaw rate and
    /// yaw acceleration, rigid-body transport including the centripetal
    /// `v·ω`.
    Felt,
}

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
    /// The definition the signals were built with.
    pub definition: ComfortDefinition,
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

/// Computes the six signals from the ego states under `definition`; `dt`
/// is the observation spacing (s). Every series has one value per
/// observation (none for an empty history).
pub fn comfort_signals(
    history: &History,
    dt: f64,
    definition: ComfortDefinition,
) -> ComfortSignals {
    match definition {
        ComfortDefinition::NuPlan => nuplan_signals(history, dt),
        ComfortDefinition::Felt => felt_signals(history, dt),
    }
}

/// Rounds to [`NUPLAN_DECIMALS`] decimals, half to even, as `np.round`.
fn round_nuplan(v: Vec<f64>) -> Vec<f64> {
    let scale = 10f64.powi(NUPLAN_DECIMALS);
    v.into_iter()
        .map(|x| (x * scale).round_ties_even() / scale)
        .collect()
}

/// The unwrapped rear-axle headings.
fn headings(states: &[EgoState]) -> Vec<f64> {
    unwrap_angles(&states.iter().map(|e| e.pose.heading).collect::<Vec<_>>())
}

fn ego_states(history: &History) -> Vec<EgoState> {
    history.observations.iter().map(|o| o.ego).collect()
}

fn nuplan_signals(history: &History, dt: f64) -> ComfortSignals {
    nuplan_signals_of(&ego_states(history), &history.vehicle, dt)
}

/// nuPlan's comfort signals ([`ComfortDefinition::NuPlan`]) of a sequence
/// of ego states `dt` apart: what the metric reads of a history, and what
/// PDM-Closed's scorer reads of a simulated proposal.
pub fn nuplan_signals_of(states: &[EgoState], params: &VehicleParams, dt: f64) -> ComfortSignals {
    let r = params.rear_axle_to_center;
    let omega: Vec<f64> = states.iter().map(|e| e.yaw_rate(params)).collect();
    let alpha: Vec<f64> = (0..omega.len())
        .map(|k| {
            if k == 0 || dt <= 0.0 {
                0.0
            } else {
                (omega[k] - omega[k - 1]) / dt
            }
        })
        .collect();
    let (mut ax, mut mag) = (Vec::new(), Vec::new());
    for (k, e) in states.iter().enumerate() {
        ax.push(e.a + r * omega[k] * omega[k] + r * alpha[k]);
        mag.push(e.a.abs());
    }
    let ay = vec![0.0; ax.len()];
    let lon_accel = round_nuplan(savgol(&ax, 8, 2, 0, dt));
    let lat_accel = round_nuplan(savgol(&ay, 8, 2, 0, dt));
    let mag = round_nuplan(savgol(&mag, 8, 2, 0, dt));
    let h = headings(states);
    ComfortSignals {
        lon_jerk: round_nuplan(savgol(&lon_accel, 15, 2, 1, dt)),
        jerk: round_nuplan(savgol(&mag, 15, 2, 1, dt)),
        yaw_rate: round_nuplan(savgol(&h, 5, 2, 1, dt)),
        yaw_accel: round_nuplan(savgol(&h, 5, 3, 2, dt)),
        lon_accel,
        lat_accel,
    }
}

fn felt_signals(history: &History, dt: f64) -> ComfortSignals {
    let r = history.vehicle.rear_axle_to_center;
    let h = headings(&ego_states(history));
    let yaw_rate = savgol(&h, 5, 2, 1, dt);
    let yaw_accel = savgol(&h, 5, 3, 2, dt);
    let (mut ax, mut ay) = (Vec::new(), Vec::new());
    for (k, o) in history.observations.iter().enumerate() {
        let e = &o.ego;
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

/// Computes the metric under nuPlan's definition (the one the closed-loop
/// score uses); `dt` is the observation spacing (s).
pub fn ego_is_comfortable(history: &History, dt: f64) -> ComfortReport {
    ego_is_comfortable_as(history, dt, ComfortDefinition::NuPlan)
}

/// Computes the metric under the given definition; `dt` is the
/// observation spacing (s).
pub fn ego_is_comfortable_as(
    history: &History,
    dt: f64,
    definition: ComfortDefinition,
) -> ComfortReport {
    report_of(&comfort_signals(history, dt, definition), definition)
}

/// The comfort verdict on `s`: every signal within nuPlan's bounds.
pub fn report_of(s: &ComfortSignals, definition: ComfortDefinition) -> ComfortReport {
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
        definition,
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
