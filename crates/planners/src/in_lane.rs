//! What the five planners share: the [`Core`] (the QPs, the
//! reference-path cache and the configuration) and planning in one lane
//! (the leader's forecast, the lane-keeping speed request, one MPC solve
//! along a lane). The dispatcher ([`crate::stack`]) owns the core; each
//! planner ([`crate::keep_lane`], [`crate::lane_change`],
//! [`crate::speed_change`]) borrows it through here.

use crate::config::{ConfigError, PlannerConfig};
use crate::longitudinal::Forecast;
use crate::mpc::{Horizon, LateralRequest, Motion, Mpc, Profile, SpeedRequest};
use crate::reference::{ReferenceCache, ReferencePath};
use crate::{PlanInfo, PlanningInput};
use point_sim::LaneId;
use point_sim::scene_graph::{LaneView, VehicleRelation};
use std::sync::Arc;

/// The QPs, the reference-path cache and the configuration, shared by the
/// five planners.
#[derive(Debug)]
pub(crate) struct Core {
    pub(crate) mpc: Mpc,
    pub(crate) refs: ReferenceCache,
    pub(crate) cfg: PlannerConfig,
}

impl Core {
    pub(crate) fn new(cfg: PlannerConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let mpc = Mpc::new(
            Horizon {
                steps: cfg.steps,
                dt: cfg.dt,
                substeps: cfg.substeps,
            },
            cfg.lateral,
            cfg.longitudinal,
            &cfg.solver,
            cfg.curve_lateral_accel,
            cfg.fallback_decel,
            cfg.stitching,
        )?;
        Ok(Self {
            mpc,
            refs: ReferenceCache::default(),
            cfg,
        })
    }

    /// How far ahead a reference path must reach (m): the horizon at a
    /// generous 40 m/s, plus a margin.
    fn lookahead(&self) -> f64 {
        40.0 * self.cfg.horizon_seconds() + 30.0
    }

    /// The reference path of `lane` (cached).
    pub(crate) fn path(&mut self, input: &PlanningInput<'_>, lane: LaneId) -> Arc<ReferencePath> {
        let s_hint = input.scene.ego.frenet.s;
        let ahead = self.lookahead();
        self.refs.get(input.map, lane, input.route, s_hint, ahead)
    }
}

/// The constant-velocity forecast of a scene-graph vehicle.
pub(crate) fn forecast(v: &VehicleRelation) -> Forecast {
    Forecast {
        gap: v.gap,
        speed: v.speed,
    }
}

/// The scene graph's view of the first lane on `path_has` (current, left,
/// right in that order).
pub(crate) fn view_of<'a>(
    input: &'a PlanningInput<'_>,
    path_has: impl Fn(LaneId) -> bool,
) -> Option<&'a LaneView> {
    let sc = input.scene;
    [sc.current.as_ref(), sc.left.as_ref(), sc.right.as_ref()]
        .into_iter()
        .flatten()
        .find(|v| path_has(v.lane))
}

/// A finite, non-negative speed or the default.
pub(crate) fn speed_or(v: Option<f64>, default: f64) -> f64 {
    match v {
        Some(x) if x.is_finite() => x.max(0.0),
        _ => default,
    }
}

/// The plain lane-keeping speed request: ramp to `target`, default limits.
pub(crate) fn keep_request(core: &Core, target: f64, headway: f64) -> SpeedRequest {
    let lon = core.mpc.longitudinal_config();
    SpeedRequest {
        target,
        profile: Profile::Ramp {
            rate: core.cfg.keep_rate,
        },
        accel: lon.max_accel,
        brake: lon.max_brake,
        headway,
        lead: None,
        front: None,
        rear: None,
        stop: None,
        extra_cap: f64::INFINITY,
    }
}

/// Plans in `lane` with `speed` (whose `lead` is filled here from the
/// lane's leader), optionally joining a second lane to the corridor.
pub(crate) fn plan_in_lane(
    core: &mut Core,
    input: &PlanningInput<'_>,
    lane: LaneId,
    mut speed: SpeedRequest,
    extra_lane: Option<LaneId>,
    info: &mut PlanInfo,
) -> Motion {
    let path = core.path(input, lane);
    let fs = core.mpc.initial_state(
        &path,
        &input.observation.ego,
        input.vehicle,
        input.observation.time,
    );
    speed.lead = view_of(input, |l| path.contains_lane(l))
        .and_then(|v| v.lead.as_ref())
        .map(forecast);
    let extra_lane = extra_lane.map(|id| {
        let other = input.map.lane(id);
        (
            path.offset_of(other, input.observation.ego.pose.position()),
            other.width,
        )
    });
    let motion = core.mpc.plan(
        &path,
        &fs,
        input.observation.time,
        &speed,
        &LateralRequest {
            d_ref: 0.0,
            extra_lane,
        },
        input.vehicle,
        info,
    );
    if motion.speed.slacks.lead > core.cfg.gap.slack_tolerance && info.note.is_none() {
        info.note = Some(format!(
            "leader closer than the headway allows (slack {:.1} m)",
            motion.speed.slacks.lead
        ));
    }
    motion
}
