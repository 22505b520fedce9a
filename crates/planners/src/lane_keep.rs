//! Lane keeping, the planner every other one falls back on.
//!
//! The reference path is the ego's lane with its successors, the target
//! offset is its centerline and the corridor the lane, shrunk by half the
//! ego width plus a margin. The speed reference ramps to the target (the
//! lane limit by default) at `keep_rate`, behind the lane's leader at the
//! commanded headway.
//!
//! **Status.** Lane keeping has no goal to reach, so it always reports
//! [`PlannerStatus::Running`]; a leader too close to keep the headway is
//! reported in the note.

use crate::command::PlannerStatus;
use crate::longitudinal::Forecast;
use crate::mpc::{LateralRequest, Motion, Profile, SpeedRequest};
use crate::stack::Core;
use crate::{Plan, PlanInfo, PlanningInput};
use point_sim::LaneId;
use point_sim::scene_graph::{LaneView, VehicleRelation};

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

/// `LaneKeep{target_speed, headway}` in the ego's current lane.
pub(crate) fn plan(
    core: &mut Core,
    input: &PlanningInput<'_>,
    lane: LaneId,
    target_speed: Option<f64>,
    headway: Option<f64>,
) -> Plan {
    let mut info = PlanInfo::default();
    let target = speed_or(target_speed, f64::INFINITY);
    let headway = speed_or(headway, core.mpc.longitudinal_config().headway);
    let req = keep_request(core, target, headway);
    let motion = plan_in_lane(core, input, lane, req, None, &mut info);
    Plan {
        trajectory: motion.trajectory,
        status: PlannerStatus::Running,
        info,
    }
}
