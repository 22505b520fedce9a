//! Accelerate and Decelerate: in-lane speed changes.
//!
//! Both keep the current lane (same lateral QP as lane keeping) and differ
//! in the speed reference:
//!
//! * **Accelerate{target_speed, accel}**: the goal is `target_speed` capped
//!   at the lane limit (and never below the speed the command started at,
//!   so Accelerate never brakes for its goal); v_ref ramps at `accel`,
//!   which is also the acceleration bound (clamped to the configured one).
//!   *Done* once the speed is within the tolerance (0.3 m/s) of the goal,
//!   and it stays Done while the command lasts, holding the goal speed.
//!   *Blocked* while a slower leader keeps the plan below the goal.
//! * **Decelerate{target_speed, decel, stop_at}**: the goal is
//!   `target_speed` (0 = stop), capped at the limit and never above the
//!   starting speed; v_ref ramps down at `decel`. With `stop_at`, the point
//!   is projected onto the lane and the **front bumper** stops at it: the
//!   rows s_k ≤ s_stop bound the rear axle at the point minus the distance
//!   from the rear axle to the front bumper, and v_ref follows the
//!   constant-deceleration curve √(2·decel·remaining). *Done* when the goal
//!   speed is reached or, for a stop, once stopped (and within the stop
//!   tolerance of the point when one is given). Speeds are never negative:
//!   the QP bounds v ≥ 0.
//!
//! Parameters that are not finite positive numbers fall back to the
//! configured defaults.

use crate::in_lane::{self, Core, speed_or};
use crate::mpc::Profile;
use crate::{Plan, PlanInfo, PlanningInput};
use point_sim::behaviour::PlannerStatus;
use point_sim::{LaneId, Pose, Vec2};

/// Share of the acceleration bound the Accelerate ramp uses.
const RAMP_SHARE: f64 = 0.95;

/// The state of one Accelerate or Decelerate episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpeedChange {
    start_speed: Option<f64>,
    done: bool,
}

fn rate_or(x: f64, default: f64, max: f64) -> f64 {
    if x.is_finite() && x > 0.0 {
        x.clamp(0.1f64.min(max), max)
    } else {
        default.min(max)
    }
}

impl SpeedChange {
    /// Whether the goal was reached in this episode.
    pub fn is_done(&self) -> bool {
        self.done
    }

    fn start(&mut self, input: &PlanningInput<'_>) -> f64 {
        *self
            .start_speed
            .get_or_insert(input.observation.ego.v.max(0.0))
    }

    /// `Accelerate{target_speed, accel}` in `lane`.
    pub(crate) fn accelerate(
        &mut self,
        core: &mut Core,
        input: &PlanningInput<'_>,
        lane: LaneId,
        target_speed: f64,
        accel: f64,
    ) -> Plan {
        let mut info = PlanInfo::default();
        let limit = input.scene.speed_limit;
        let start = self.start(input);
        let goal = speed_or(Some(target_speed), limit)
            .min(limit)
            .max(start.min(limit));
        let lon = *core.mpc.longitudinal_config();
        let accel = rate_or(accel, core.cfg.default_accel, lon.max_accel);
        let mut req = in_lane::keep_request(core, goal, lon.headway);
        // The ramp runs a little under the bound, so the optimum does not sit
        // exactly on the a ≤ a_max rows (which slows the solver down).
        req.profile = Profile::Ramp {
            rate: accel * RAMP_SHARE,
        };
        req.accel = accel;
        let motion = in_lane::plan_in_lane(core, input, lane, req, None, &mut info);
        let tol = core.cfg.speed_tolerance;
        let v = input.observation.ego.v;
        if v >= goal - tol {
            self.done = true;
        }
        let planned_end = motion.speed.v.last().copied().unwrap_or(v);
        let slow_leader = input
            .scene
            .current
            .as_ref()
            .and_then(|c| c.lead.as_ref())
            .is_some_and(|l| l.speed < goal - tol);
        let status = if self.done {
            PlannerStatus::Done
        } else if slow_leader && planned_end < goal - tol {
            info.note
                .get_or_insert_with(|| "a slower leader holds the speed below the goal".into());
            PlannerStatus::Blocked
        } else {
            PlannerStatus::Running
        };
        Plan {
            trajectory: motion.trajectory,
            status,
            info,
        }
    }

    /// `Decelerate{target_speed, decel, stop_at}` in `lane`.
    pub(crate) fn decelerate(
        &mut self,
        core: &mut Core,
        input: &PlanningInput<'_>,
        lane: LaneId,
        target_speed: f64,
        decel: f64,
        stop_at: Option<Vec2>,
    ) -> Plan {
        let mut info = PlanInfo::default();
        let limit = input.scene.speed_limit;
        let start = self.start(input);
        let goal = speed_or(Some(target_speed), 0.0).min(limit).min(start);
        let lon = *core.mpc.longitudinal_config();
        let decel = rate_or(decel, core.cfg.default_decel, lon.max_brake);
        let ego = &input.observation.ego;
        let mut req = in_lane::keep_request(core, goal, lon.headway);
        req.profile = Profile::Ramp { rate: decel };
        let mut remaining = None;
        if let Some(p) = stop_at.filter(|p| p.x.is_finite() && p.y.is_finite()) {
            let path = core.path(input, lane);
            let s_point = path.to_frenet(&Pose::new(p.x, p.y, 0.0)).s;
            let s_rear = path.to_frenet(&ego.pose).s;
            let front = input.vehicle.rear_axle_to_center + input.vehicle.length / 2.0;
            // Distance from the front bumper to the point, and the largest
            // rear-axle displacement that keeps the bumper behind it.
            let dist = s_point - s_rear - front;
            remaining = Some(dist);
            let cruise = if goal > 0.0 { goal } else { start.min(limit) };
            req.target = cruise;
            req.profile = Profile::Stop {
                rate: decel,
                dist: dist.max(0.0),
                decel,
            };
            req.stop = Some(dist);
            if dist < 0.0 {
                info.note = Some(format!("stop point already passed by {:.1} m", -dist));
            }
        }
        let motion = in_lane::plan_in_lane(core, input, lane, req, None, &mut info);
        let cfg = &core.cfg;
        let v = ego.v;
        let reached = match remaining {
            Some(dist) => v < cfg.stopped_speed && dist <= cfg.stop_tolerance,
            None if goal <= 0.0 => v < cfg.stopped_speed,
            None => v <= goal + cfg.speed_tolerance,
        };
        if reached {
            self.done = true;
        }
        Plan {
            trajectory: motion.trajectory,
            status: if self.done {
                PlannerStatus::Done
            } else {
                PlannerStatus::Running
            },
            info,
        }
    }
}
