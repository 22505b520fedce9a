//! `speed_limit_compliance`, after nuPlan's `SpeedLimitComplianceStatistics`.
//!
//! Each step's overspeed is `max(0, |v| − limit)` with the speed limit of
//! the lane the ego's box centre drives in (none off the lanes); on a lane
//! connector, the larger of its incoming and outgoing lanes' limits, as
//! nuPlan does (its own when it has no links). The score is
//! `max(0, 1 − Σ overspeed·dt / (2.23 m/s · duration))`, the sum running
//! over every observation and the duration being the time from the first to
//! the last one; it is 1 without any overspeed or for a run of no duration.

use super::lane_occupancy::LaneOccupancy;
use crate::lane_graph::LaneGraph;
use crate::simulation::History;
use serde::{Deserialize, Serialize};

/// nuPlan's `max_overspeed_value_threshold` (m/s).
pub const MAX_OVERSPEED: f64 = 2.23;

/// The metric's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedLimitReport {
    /// Score in [0, 1].
    pub score: f64,
    /// The largest overspeed (m/s), 0 when never over the limit.
    pub max_overspeed: f64,
    /// Σ overspeed·dt (m): the distance driven beyond what the limit allows.
    pub overspeed_integral: f64,
    /// Number of steps over the limit.
    pub violation_steps: usize,
}

/// Computes the metric; `dt` is the observation spacing (s).
pub fn speed_limit_compliance(
    history: &History,
    map: &LaneGraph,
    occupancy: &LaneOccupancy,
    dt: f64,
) -> SpeedLimitReport {
    let mut max_overspeed: f64 = 0.0;
    let mut sum = 0.0;
    let mut violation_steps = 0;
    for (obs, occ) in history.observations.iter().zip(&occupancy.steps) {
        let Some(lane) = occ.driven_lane.and_then(|id| map.get(id)) else {
            continue;
        };
        let over = obs.ego.v.abs() - limit_of(map, lane);
        if over > 0.0 {
            max_overspeed = max_overspeed.max(over);
            sum += over;
            violation_steps += 1;
        }
    }
    let duration = match (history.observations.first(), history.observations.last()) {
        (Some(a), Some(b)) => b.time - a.time,
        _ => 0.0,
    };
    let overspeed_integral = sum * dt;
    let score = if violation_steps == 0 || duration <= 0.0 {
        1.0
    } else {
        (1.0 - overspeed_integral / (MAX_OVERSPEED * duration)).max(0.0)
    };
    SpeedLimitReport {
        score,
        max_overspeed,
        overspeed_integral,
        violation_steps,
    }
}

/// The speed limit that holds on `lane`: its own, or on a connector the
/// larger of its incoming and outgoing lanes' limits.
pub fn limit_of(map: &LaneGraph, lane: &crate::lane_graph::Lane) -> f64 {
    if lane.kind != crate::lane_graph::LaneKind::Connector {
        return lane.speed_limit;
    }
    lane.predecessors
        .iter()
        .chain(&lane.successors)
        .filter_map(|id| map.get(*id))
        .map(|l| l.speed_limit)
        .reduce(f64::max)
        .unwrap_or(lane.speed_limit)
}
