//! One MPC step shared by the five planners: solve the longitudinal QP,
//! then the lateral QP on the planned speeds, then map both to the world.
//!
//! The planners differ only in what they ask for: the reference path, the
//! target offset and corridor ([`LateralRequest`]), and the speed reference,
//! limits and gap rows ([`SpeedRequest`]). A failed QP is recorded in
//! [`PlanInfo::qp_failures`] and replaced by a fallback — jerk-limited
//! braking for the speed, holding the current offset for the path — so a
//! trajectory is always returned.
//!
//! **Grid.** The QPs use N = 20 steps of Δt = 0.2 s (a 4 s horizon); the
//! trajectory handed to the safety layer and tracker is sampled every 0.1 s
//! from the exact constant-jerk motion between the knots
//! ([`crate::PlannerConfig::substeps`]). Halving the QP size halves the
//! solve time, which is most of a closed-loop tick; with 40 × 0.1 s steps
//! `ours` on the dev split took 109 s wall against 58 s on this grid (2
//! cores), with the same instructions carried out.

use crate::PlanInfo;
use crate::frenet_trajectory;
use crate::lateral::{LateralConfig, LateralInput, LateralPlan, LateralQp};
use crate::longitudinal::{
    Forecast, LongitudinalConfig, LongitudinalInput, LongitudinalQp, SpeedPlan,
};
use crate::qp::{QpError, SolverSettings};
use crate::reference::{FrenetState, ReferencePath};
use crate::speed_profile;
use point_sim::{EgoState, Trajectory, VehicleParams};

/// How far below the speed cap the speed reference stays (m/s).
pub const CAP_MARGIN: f64 = 0.05;

/// Factor on the stop headway τ_s for the stopping reference curve.
pub const STOP_PROFILE_SLACK: f64 = 1.1;

/// How the speed reference approaches the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// v_ref = target at every step; the QP's weights shape the approach.
    Track,
    /// A linear ramp from the current speed at `rate` m/s².
    Ramp {
        /// Ramp rate (m/s², positive).
        rate: f64,
    },
    /// Cruise as [`Profile::Ramp`] would, capped by the stopping curve of
    /// [`speed_profile::approach_stop`] (deceleration `decel`, easing in with
    /// the stop headway τ_s) that stops the rear axle after `dist` metres.
    Stop {
        /// Ramp rate towards the cruise target (m/s², positive).
        rate: f64,
        /// Stopping distance of the rear axle from now (m).
        dist: f64,
        /// Deceleration of the stop curve (m/s², positive).
        decel: f64,
    },
}

/// What the longitudinal QP should do this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedRequest {
    /// Target speed (m/s); further capped per step by the path's speed
    /// limit and the curve speed.
    pub target: f64,
    /// Shape of the speed reference.
    pub profile: Profile,
    /// Acceleration limit (m/s²).
    pub accel: f64,
    /// Braking limit (m/s², positive).
    pub brake: f64,
    /// Own-lane time headway (s).
    pub headway: f64,
    /// Own-lane leader.
    pub lead: Option<Forecast>,
    /// Target-lane front vehicle.
    pub front: Option<Forecast>,
    /// Target-lane rear vehicle.
    pub rear: Option<Forecast>,
    /// Largest rear-axle displacement (m), for a stop point.
    pub stop: Option<f64>,
    /// A further speed cap, e.g. the original lane's limit during a change.
    pub extra_cap: f64,
}

/// What the lateral QP should do this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralRequest {
    /// Target offset from the reference path (m).
    pub d_ref: f64,
    /// A second lane joined to the corridor: (centre offset, width) in the
    /// reference path's frame. The corridor is then the union of both lanes.
    pub extra_lane: Option<(f64, f64)>,
}

/// The result of one MPC step.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The world-frame rear-axle trajectory.
    pub trajectory: Trajectory,
    /// The speed plan (fallback when the QP failed).
    pub speed: SpeedPlan,
    /// The lateral plan (fallback when the QP failed).
    pub lateral: LateralPlan,
    /// Whether the speed plan came from the QP.
    pub speed_solved: bool,
}

/// The horizon: N steps of Δt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Horizon {
    /// Number of steps N.
    pub steps: usize,
    /// Step Δt (s).
    pub dt: f64,
    /// Trajectory samples per step (see [`crate::PlannerConfig::substeps`]).
    pub substeps: usize,
}

/// When a new plan continues from the last one rather than from the
/// measured state.
///
/// Re-planning from the measured state every tick feeds the tracker's lag
/// back into the plan (the plan starts where the ego already is, so the
/// tracker sees no error and the plan drifts with it). Instead, while the
/// ego stays close to the last plan, the new plan starts from the last
/// plan's state at the current time — lateral offset, rate and
/// acceleration, and longitudinal acceleration — and the tracker closes the
/// loop. Arc length and speed come from the measurement: the tracker does
/// not feed back the position along the path (as in nuPlan), so planning
/// speed and stop distances from the true state keeps stops on the point.
/// When the ego is further off than these bounds the plan restarts from the
/// measurement altogether.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stitching {
    /// Largest lateral distance from the last plan (m).
    pub max_offset: f64,
    /// Largest arc-length distance from the last plan (m).
    pub max_along: f64,
    /// Largest speed difference from the last plan (m/s).
    pub max_speed: f64,
}

impl Default for Stitching {
    fn default() -> Self {
        Self {
            max_offset: 0.5,
            max_along: 2.0,
            max_speed: 1.0,
        }
    }
}

/// The persistent QPs and their bookkeeping.
#[derive(Debug)]
pub struct Mpc {
    horizon: Horizon,
    lateral: LateralQp,
    longitudinal: LongitudinalQp,
    curve_accel: f64,
    fallback_decel: f64,
    stitching: Stitching,
    last: Option<Trajectory>,
    solve_seconds: f64,
}

impl Mpc {
    /// Builds the QPs.
    pub fn new(
        horizon: Horizon,
        lateral: LateralConfig,
        longitudinal: LongitudinalConfig,
        settings: &SolverSettings,
        curve_accel: f64,
        fallback_decel: f64,
        stitching: Stitching,
    ) -> Result<Self, QpError> {
        Ok(Self {
            horizon,
            lateral: LateralQp::new(lateral, horizon.steps, horizon.dt, settings)?,
            longitudinal: LongitudinalQp::new(longitudinal, horizon.steps, horizon.dt, settings)?,
            curve_accel,
            fallback_decel,
            stitching,
            last: None,
            solve_seconds: 0.0,
        })
    }

    /// Remembers the trajectory that was executed this tick (`None`
    /// forgets), for [`Mpc::initial_state`].
    pub fn remember(&mut self, trajectory: Option<&Trajectory>) {
        self.last = trajectory.cloned();
    }

    /// The state a plan on `path` starts from at time `t0`: the last plan's
    /// state where the ego is close to it, else the measured one (see
    /// [`Stitching`]).
    pub fn initial_state(
        &self,
        path: &ReferencePath,
        ego: &EgoState,
        vehicle: &VehicleParams,
        t0: f64,
    ) -> FrenetState {
        let measured = path.ego_state(ego, vehicle);
        let Some(prev) = self.last.as_ref() else {
            return measured;
        };
        let (Some(first), Some(last)) = (prev.points.first(), prev.points.last()) else {
            return measured;
        };
        if t0 < first.t - 1e-9 || t0 > last.t + 1e-9 {
            return measured;
        }
        let Some(p) = prev.sample(t0) else {
            return measured;
        };
        let ps = path.point_state(&p);
        let st = &self.stitching;
        let close = (ps.d - measured.d).abs() <= st.max_offset
            && (ps.s - measured.s).abs() <= st.max_along
            && (ps.s_dot - measured.s_dot).abs() <= st.max_speed;
        if !close {
            return measured;
        }
        FrenetState {
            s: measured.s,
            s_dot: measured.s_dot,
            ..ps
        }
    }

    /// The horizon.
    pub fn horizon(&self) -> Horizon {
        self.horizon
    }

    /// The longitudinal configuration.
    pub fn longitudinal_config(&self) -> &LongitudinalConfig {
        self.longitudinal.config()
    }

    /// The lateral configuration.
    pub fn lateral_config(&self) -> &LateralConfig {
        self.lateral.config()
    }

    /// Clarabel solve time accumulated since the last
    /// [`Mpc::take_solve_seconds`] (s). For benchmarks only.
    pub fn take_solve_seconds(&mut self) -> f64 {
        std::mem::take(&mut self.solve_seconds)
    }

    /// Solves the longitudinal QP from the ego's Frenet state `fs` on
    /// `path`; on failure returns the fallback braking profile.
    pub fn solve_speed(
        &mut self,
        path: &ReferencePath,
        fs: &FrenetState,
        req: &SpeedRequest,
        info: &mut PlanInfo,
    ) -> (SpeedPlan, bool) {
        let Horizon { steps: n, dt, .. } = self.horizon;
        let v0 = fs.s_dot.max(0.0);
        let cruise = |rate: f64| speed_profile::ramp(v0, req.target, rate, n, dt);
        let v_ref = match req.profile {
            Profile::Track => vec![req.target; n],
            Profile::Ramp { rate } => cruise(rate),
            Profile::Stop { rate, dist, decel } => speed_profile::approach_stop(
                &cruise(rate),
                dist,
                decel,
                // Slightly slower than the stop rows sₖ + τ_s vₖ ≤ s_stop
                // allow, so the optimum does not lie exactly on them.
                self.longitudinal.config().stop_headway * STOP_PROFILE_SLACK,
                dt,
            ),
        };
        let s_nom = speed_profile::nominal_positions(v0, &v_ref, dt);
        // v̄ₖ = min(limit, curve speed, extra cap, max(target, v_ref,ₖ)): the
        // target caps the speed, except that a reference ramping down from
        // above it may be followed.
        let v_max: Vec<f64> = s_nom
            .iter()
            .zip(&v_ref)
            .map(|(&ds, &r)| {
                let s = fs.s + ds;
                let limit = path.stretch_at(s).speed_limit;
                let curve =
                    speed_profile::curve_speed(path.line().curvature_at(s), self.curve_accel);
                req.target.max(r).min(limit).min(curve).min(req.extra_cap)
            })
            .collect();
        // The reference stays a little below the cap: an optimum lying
        // exactly on the v ≤ v̄ rows (degenerate, zero multipliers) costs the
        // interior-point method several extra iterations.
        let v_ref: Vec<f64> = v_ref
            .iter()
            .zip(&v_max)
            .map(|(r, m)| r.min(*m - CAP_MARGIN).max(0.0))
            .collect();
        let input = LongitudinalInput {
            v0,
            a0: fs.s_ddot,
            v_ref: &v_ref,
            v_max: &v_max,
            a_max: req.accel,
            brake: req.brake,
            headway: req.headway,
            lead: req.lead,
            front: req.front,
            rear: req.rear,
            stop: req.stop,
        };
        let result = self.longitudinal.solve(&input);
        let st = self.longitudinal.call_stats();
        info.qp_solves += st.solves;
        info.qp_iterations += st.iterations;
        self.solve_seconds += st.seconds;
        match result {
            Ok(plan) => (plan, true),
            Err(e) => {
                info.qp_failures
                    .push(format!("longitudinal: {}", e.short_name()));
                let cfg = self.longitudinal.config();
                let brake = self.fallback_decel.min(cfg.max_brake);
                let (v0, a0) = speed_profile::feasible_start(
                    v0,
                    fs.s_ddot,
                    cfg.max_accel,
                    brake,
                    cfg.max_jerk,
                );
                (
                    speed_profile::braking(v0, a0, brake, cfg.max_jerk, n, dt),
                    false,
                )
            }
        }
    }

    /// Solves the lateral QP on the speeds of `speed`; on failure holds the
    /// current offset.
    pub fn solve_lateral(
        &mut self,
        path: &ReferencePath,
        fs: &FrenetState,
        speed: &SpeedPlan,
        req: &LateralRequest,
        vehicle: &VehicleParams,
        info: &mut PlanInfo,
    ) -> LateralPlan {
        let n = self.horizon.steps;
        let shrink = vehicle.width / 2.0 + self.lateral.config().margin;
        let mut lower = Vec::with_capacity(n);
        let mut upper = Vec::with_capacity(n);
        for k in 1..=n {
            let half = path.stretch_at(fs.s + speed.s[k]).width / 2.0;
            let (mut lo, mut up) = (-half, half);
            if let Some((off, w)) = req.extra_lane {
                lo = lo.min(off - w / 2.0);
                up = up.max(off + w / 2.0);
            }
            lower.push(lo + shrink);
            upper.push(up - shrink);
        }
        let d_ref = vec![req.d_ref; n];
        let ref_accel: Vec<f64> = (0..=n)
            .map(|k| speed.v[k] * speed.v[k] * path.line().curvature_at(fs.s + speed.s[k]))
            .collect();
        let input = LateralInput {
            initial: [fs.d, fs.d_dot, fs.d_ddot],
            d_ref: &d_ref,
            lower: &lower,
            upper: &upper,
            speed: &speed.v[1..],
            ref_accel: &ref_accel,
        };
        let result = self.lateral.solve(&input);
        let st = self.lateral.call_stats();
        info.qp_solves += st.solves;
        info.qp_iterations += st.iterations;
        self.solve_seconds += st.seconds;
        match result {
            Ok(plan) => plan,
            Err(e) => {
                info.qp_failures
                    .push(format!("lateral: {}", e.short_name()));
                LateralPlan::hold(fs.d, n)
            }
        }
    }

    /// The full step: speed, then path, then the world-frame trajectory
    /// starting at time `t0`.
    #[allow(clippy::too_many_arguments)]
    pub fn plan(
        &mut self,
        path: &ReferencePath,
        fs: &FrenetState,
        t0: f64,
        speed_req: &SpeedRequest,
        lateral_req: &LateralRequest,
        vehicle: &VehicleParams,
        info: &mut PlanInfo,
    ) -> Motion {
        let (speed, speed_solved) = self.solve_speed(path, fs, speed_req, info);
        self.finish(
            path,
            fs,
            t0,
            speed,
            speed_solved,
            lateral_req,
            vehicle,
            info,
        )
    }

    /// Completes a step whose speed plan is already known (e.g. from a gap
    /// check): the lateral QP and the mapping to the world.
    #[allow(clippy::too_many_arguments)]
    pub fn finish(
        &mut self,
        path: &ReferencePath,
        fs: &FrenetState,
        t0: f64,
        speed: SpeedPlan,
        speed_solved: bool,
        lateral_req: &LateralRequest,
        vehicle: &VehicleParams,
        info: &mut PlanInfo,
    ) -> Motion {
        let lateral = self.solve_lateral(path, fs, &speed, lateral_req, vehicle, info);
        let max_curvature = vehicle.max_steer.tan() / vehicle.wheelbase;
        let trajectory = frenet_trajectory::to_trajectory(
            path,
            t0,
            fs.s,
            self.horizon.dt,
            self.horizon.substeps,
            &speed,
            &lateral,
            max_curvature,
        );
        Motion {
            trajectory,
            speed,
            lateral,
            speed_solved,
        }
    }
}
