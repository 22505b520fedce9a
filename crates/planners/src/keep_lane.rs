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

use crate::in_lane::{Core, keep_request, plan_in_lane, speed_or};
use crate::{Plan, PlanInfo, PlanningInput};
use point_sim::LaneId;
use point_sim::behaviour::PlannerStatus;

/// `KeepLane { target_speed, headway }` in the ego's current lane.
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
