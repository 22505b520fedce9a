//! The two-stage tracker: validation, the stopping switch, then the
//! longitudinal LQR followed by the lateral LQR linearised around the speed
//! profile the first one implies.

use crate::config::{ConfigError, LqrConfig};
use crate::lateral::{self, LateralState};
use crate::longitudinal;
use crate::lqr::LqrError;
use point_sim::{EgoCommand, EgoState, Trajectory, TrajectoryPoint, VehicleParams};

/// Why [`LqrTracker::try_track`] found nothing valid to track.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// The tracker's configuration is out of range.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A vehicle parameter the tracker needs is unusable.
    #[error("vehicle parameter {field} = {value} is not usable (needs a finite value > 0)")]
    Vehicle {
        /// The parameter's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The current time is NaN or infinite.
    #[error("current time {0} is not finite")]
    Time(f64),
    /// A field of the ego state is NaN or infinite.
    #[error("ego state field {field} = {value} is not finite")]
    Ego {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The reference has no samples.
    #[error("reference trajectory is empty")]
    EmptyReference,
    /// A reference sample holds NaN or infinity.
    #[error("reference sample {index}: {field} = {value} is not finite")]
    ReferenceNotFinite {
        /// Index of the sample.
        index: usize,
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// Sample times do not strictly increase.
    #[error(
        "reference sample {index} at t = {t} s does not come after the previous one at {previous} s"
    )]
    ReferenceTimeNotIncreasing {
        /// Index of the offending sample.
        index: usize,
        /// Its time (s).
        t: f64,
        /// The previous sample's time (s).
        previous: f64,
    },
    /// The reference ended before `now`.
    #[error("reference ended at t = {end} s, before the current time {now} s")]
    ReferenceExpired {
        /// Time of the last sample (s).
        end: f64,
        /// The current time (s).
        now: f64,
    },
    /// The LQR subproblem could not be solved.
    #[error("LQR subproblem failed: {0}")]
    Lqr(#[from] LqrError),
}

/// nuPlan's two-stage LQR tracker (nuplan-devkit `LQRTracker`).
///
/// Each call:
///
/// 1. samples the reference at `now` (for the error state) and at
///    `now + N·dt` (for the target speed), linearly interpolating and
///    clamping to the ends;
/// 2. if both the ego speed and that target speed are at or below
///    `stopping_velocity`, returns the stopping P law and zero steering rate;
/// 3. otherwise solves the longitudinal LQR for the acceleration, predicts
///    the speed profile `v_k = v₀ + k dt a`, and solves the lateral LQR
///    (linearised around that profile and the reference curvature at
///    `now + k dt`) for the steering rate.
///
/// It reads the reference's `v` and `curvature` fields directly; nuPlan
/// instead re-estimates speed and curvature from the poses by a regularised
/// least-squares fit. Longitudinal position error is not fed back (as in
/// nuPlan): planners replan from the current state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LqrTracker {
    config: LqrConfig,
}

impl LqrTracker {
    /// A tracker with `config`. An out-of-range config is not rejected here
    /// (see [`LqrTracker::try_new`]); it makes every [`LqrTracker::track`]
    /// call brake and every [`LqrTracker::try_track`] call fail.
    pub fn new(config: LqrConfig) -> Self {
        Self { config }
    }

    /// A tracker with `config`, rejecting an out-of-range config.
    pub fn try_new(config: LqrConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &LqrConfig {
        &self.config
    }

    /// The command that tracks `reference` from `ego` at time `now`.
    ///
    /// Never panics. When there is nothing valid to track — an invalid
    /// config, unusable vehicle parameters, a non-finite time or ego state,
    /// or a reference that is empty, holds NaN/infinity, has
    /// non-increasing times or ended before `now` — it returns
    /// [`LqrTracker::braking_command`]. Use [`LqrTracker::try_track`] to
    /// learn why.
    pub fn track(
        &self,
        ego: &EgoState,
        now: f64,
        reference: &Trajectory,
        vehicle: &VehicleParams,
    ) -> EgoCommand {
        self.try_track(ego, now, reference, vehicle)
            .unwrap_or_else(|_| self.braking_command(ego))
    }

    /// As [`LqrTracker::track`], but reports why the inputs cannot be
    /// tracked instead of braking.
    pub fn try_track(
        &self,
        ego: &EgoState,
        now: f64,
        reference: &Trajectory,
        vehicle: &VehicleParams,
    ) -> Result<EgoCommand, TrackError> {
        let c = &self.config;
        c.validate()?;
        validate_vehicle(vehicle)?;
        validate_ego(ego)?;
        if !now.is_finite() {
            return Err(TrackError::Time(now));
        }
        validate_reference(reference, now)?;
        let sample = |t: f64| reference.sample(t).ok_or(TrackError::EmptyReference);

        let current = sample(now)?;
        let target_speed = sample(now + c.lookahead())?.v;
        let v0 = ego.v;

        if longitudinal::should_stop(v0, target_speed, c.stopping_velocity) {
            return Ok(EgoCommand {
                accel: longitudinal::stopping_accel(v0, target_speed, c.stopping_gain),
                steer_rate: 0.0,
            });
        }

        let accel = longitudinal::lqr_accel(v0, target_speed, c)?;
        let velocities = longitudinal::velocity_profile(v0, accel, c);
        let curvatures = (0..c.tracking_horizon)
            .map(|k| sample(now + k as f64 * c.discretization_time).map(|p| p.curvature))
            .collect::<Result<Vec<_>, _>>()?;
        let steps = lateral::lookahead_steps(&velocities, &curvatures, vehicle.wheelbase, c);
        let x0 = LateralState::new(ego, &current.pose);
        let steer_rate = lateral::steering_rate(&x0, &steps, c)?;

        if accel.is_finite() && steer_rate.is_finite() {
            Ok(EgoCommand { accel, steer_rate })
        } else {
            Err(LqrError::NotFinite.into())
        }
    }

    /// The command used when there is nothing valid to track: hold the
    /// steering wheel (zero steering rate) and brake at `fallback_decel`;
    /// at or below `stopping_velocity` (in magnitude) the stopping P law
    /// `a = −k v` brings the ego to rest without reversing. A non-finite
    /// ego speed gets the full `fallback_decel`; an invalid config falls
    /// back to nuPlan's values.
    pub fn braking_command(&self, ego: &EgoState) -> EgoCommand {
        let c = if self.config.validate().is_ok() {
            self.config
        } else {
            LqrConfig::nuplan()
        };
        let accel = if ego.v.is_finite() && ego.v.abs() <= c.stopping_velocity {
            longitudinal::stopping_accel(ego.v, 0.0, c.stopping_gain)
        } else if ego.v.is_finite() && ego.v < 0.0 {
            c.fallback_decel
        } else {
            -c.fallback_decel
        };
        EgoCommand {
            accel,
            steer_rate: 0.0,
        }
    }
}

fn validate_vehicle(vehicle: &VehicleParams) -> Result<(), TrackError> {
    let wheelbase = vehicle.wheelbase;
    if wheelbase.is_finite() && wheelbase > 0.0 {
        Ok(())
    } else {
        Err(TrackError::Vehicle {
            field: "wheelbase",
            value: wheelbase,
        })
    }
}

fn validate_ego(ego: &EgoState) -> Result<(), TrackError> {
    let fields = [
        ("pose.x", ego.pose.x),
        ("pose.y", ego.pose.y),
        ("pose.heading", ego.pose.heading),
        ("v", ego.v),
        ("a", ego.a),
        ("steer", ego.steer),
        ("steer_rate", ego.steer_rate),
    ];
    match fields.into_iter().find(|(_, v)| !v.is_finite()) {
        Some((field, value)) => Err(TrackError::Ego { field, value }),
        None => Ok(()),
    }
}

fn point_fields(p: &TrajectoryPoint) -> [(&'static str, f64); 7] {
    [
        ("t", p.t),
        ("pose.x", p.pose.x),
        ("pose.y", p.pose.y),
        ("pose.heading", p.pose.heading),
        ("v", p.v),
        ("a", p.a),
        ("curvature", p.curvature),
    ]
}

fn validate_reference(reference: &Trajectory, now: f64) -> Result<(), TrackError> {
    let last = reference.points.last().ok_or(TrackError::EmptyReference)?;
    for (index, p) in reference.points.iter().enumerate() {
        if let Some((field, value)) = point_fields(p).into_iter().find(|(_, v)| !v.is_finite()) {
            return Err(TrackError::ReferenceNotFinite {
                index,
                field,
                value,
            });
        }
        if index > 0 {
            let previous = reference.points[index - 1].t;
            if p.t <= previous {
                return Err(TrackError::ReferenceTimeNotIncreasing {
                    index,
                    t: p.t,
                    previous,
                });
            }
        }
    }
    // A small tolerance absorbs rounding in accumulated simulation times.
    if now > last.t + 1e-6 {
        return Err(TrackError::ReferenceExpired { end: last.t, now });
    }
    Ok(())
}
