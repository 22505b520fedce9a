//! `time_to_collision_within_bound`, after nuPlan's
//! `TimeToCollisionStatistics`.
//!
//! At every step the ego's box (at its speed along its heading) and the
//! boxes of the relevant tracks (at their speeds along their headings) are
//! projected forward at constant velocity at t = 0.1, 0.2, …, 2.9 s (nuPlan's
//! `np.arange(0.1, 3.0, 0.1)`); the step's time to collision is the first t
//! at which the ego's box touches a track's. The score is 1 when the TTC
//! exceeds 0.95 s at every step, else 0.
//!
//! As in nuPlan:
//! - relevant tracks are those *ahead* (within 30° of the ego's heading,
//!   seen from the rear axle), plus every track not *behind* (beyond 150°)
//!   while the ego is not in one lane or is in an intersection (the map's
//!   intersection areas);
//! - a track that has collided with the ego, at fault or not, is left out
//!   from the step of the collision on (it is counted by the collision
//!   metric);
//! - a step with an at-fault collision has TTC 0;
//! - a step where the ego is stopped (speed ≤ 0.005 m/s, nuPlan's TTC
//!   threshold, stricter than the 0.05 m/s of the collision metric) has no
//!   TTC.
//!
//! Speeds are used signed, so a reversing ego is projected backwards
//! (nuPlan projects the speed magnitude along the heading).

use super::lane_occupancy::LaneOccupancy;
use super::no_ego_at_fault_collisions::{BEHIND_ANGLE, CollisionReport, relative_angle};
use crate::geometry::{OrientedBox, Pose, Vec2};
use crate::simulation::History;
use serde::{Deserialize, Serialize};

/// Projection step (s).
pub const TIME_STEP: f64 = 0.1;
/// Projection horizon (s), exclusive.
pub const HORIZON: f64 = 3.0;
/// The TTC must exceed this at every step (s).
pub const LEAST_MIN_TTC: f64 = 0.95;
/// Angle from the ego's heading within which a track is ahead (rad): 30°.
pub const AHEAD_ANGLE: f64 = 30.0 * std::f64::consts::PI / 180.0;
/// Ego speed at or below which no TTC is computed (m/s).
pub const EGO_STOPPED_SPEED: f64 = 0.005;

/// The metric's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TtcReport {
    /// 1 when the TTC exceeded [`LEAST_MIN_TTC`] throughout, else 0.
    pub score: f64,
    /// The smallest TTC of the run (s); `None` when no projected collision
    /// was found within the horizon at any step.
    pub min_ttc: Option<f64>,
    /// The step of the smallest TTC.
    pub min_ttc_step: Option<u32>,
    /// Number of steps with a TTC at or below [`LEAST_MIN_TTC`].
    pub steps_below_bound: usize,
}

/// The TTC of every step (`None` where none was found), then the report.
pub fn time_to_collision(
    history: &History,
    occupancy: &LaneOccupancy,
    collisions: &CollisionReport,
) -> (Vec<Option<f64>>, TtcReport) {
    let params = &history.vehicle;
    let mut excluded: Vec<u32> = Vec::new();
    let n_proj = (HORIZON / TIME_STEP).round() as usize;
    let ttc: Vec<Option<f64>> = history
        .observations
        .iter()
        .enumerate()
        .map(|(k, obs)| {
            let mut at_fault_now = false;
            for e in collisions.events.iter().filter(|e| e.step == obs.step) {
                excluded.push(e.track_id);
                at_fault_now |= e.at_fault;
            }
            if at_fault_now {
                return Some(0.0);
            }
            if obs.ego.v.abs() <= EGO_STOPPED_SPEED {
                return None;
            }
            let lateral_too = !occupancy.in_one_lane(k)
                || occupancy.steps.get(k).is_some_and(|s| s.in_intersection);
            let rear_axle = obs.ego.pose;
            let tracks: Vec<_> = obs
                .agents
                .iter()
                .filter(|a| !excluded.contains(&a.id))
                .filter(|a| is_relevant(&rear_axle, a.pose.position(), lateral_too))
                .collect();
            if tracks.is_empty() {
                return None;
            }
            let ego_box = obs.ego.bounding_box(params);
            (1..n_proj).find_map(|i| {
                let t = i as f64 * TIME_STEP;
                let ego_t = moved(&ego_box, obs.ego.v * t);
                tracks
                    .iter()
                    .any(|a| moved(&a.bounding_box(), a.v * t).intersects(&ego_t))
                    .then_some(t)
            })
        })
        .collect();
    let mut report = TtcReport {
        score: 1.0,
        min_ttc: None,
        min_ttc_step: None,
        steps_below_bound: 0,
    };
    for (obs, t) in history.observations.iter().zip(&ttc) {
        if let Some(t) = *t {
            if t <= LEAST_MIN_TTC {
                report.steps_below_bound += 1;
                report.score = 0.0;
            }
            if report.min_ttc.is_none_or(|m| t < m) {
                report.min_ttc = Some(t);
                report.min_ttc_step = Some(obs.step);
            }
        }
    }
    (ttc, report)
}

/// Whether a track at `position` counts for the ego's TTC (module docs):
/// ahead, within [`AHEAD_ANGLE`] of the heading seen from `rear_axle`, or,
/// when `lateral_too` (the ego not in one lane, or in an intersection), not
/// behind.
pub fn is_relevant(rear_axle: &Pose, position: Vec2, lateral_too: bool) -> bool {
    let angle = relative_angle(rear_axle, position);
    angle < AHEAD_ANGLE || (lateral_too && angle <= BEHIND_ANGLE)
}

/// A box moved by `ds` along its heading.
fn moved(b: &OrientedBox, ds: f64) -> OrientedBox {
    let c: Pose = b.center.advanced(ds);
    OrientedBox::new(c, b.length, b.width)
}
