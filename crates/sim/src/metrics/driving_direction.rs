//! `driving_direction_compliance`, after nuPlan's
//! `DrivingDirectionComplianceStatistics`.
//!
//! Each step's progress is the change of the box centre's arc length along
//! the centerline of the lane it drives in (projected and clamped to the
//! lane, like shapely's `project`); it is 0 on the first step in a new lane
//! and off the lanes (nuPlan also drops the step after entering a lane; here
//! that step counts). The progress over a trailing window is summed exactly
//! as nuPlan does, `sum(progress[max(0, k − 10) ..= k])` with 10 = 1 s /
//! 0.1 s, which spans eleven per-step movements (1.1 s). With the worst
//! backward movement `b = max(0, −min over k)`, the score is 1 for b < 2 m,
//! 0.5 for b < 6 m and 0 otherwise.

use super::lane_occupancy::LaneOccupancy;
use crate::lane_graph::{LaneGraph, LaneId};
use crate::simulation::History;
use serde::{Deserialize, Serialize};

/// Backward movement below which the score is 1 (m).
pub const COMPLIANCE_THRESHOLD: f64 = 2.0;
/// Backward movement below which the score is 0.5 (m).
pub const VIOLATION_THRESHOLD: f64 = 6.0;
/// The trailing window (s).
pub const TIME_HORIZON: f64 = 1.0;

/// The metric's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrivingDirectionReport {
    /// 1, 0.5 or 0.
    pub score: f64,
    /// The worst (most negative, at most 0) progress along the driving
    /// direction over a trailing window (m).
    pub min_progress_in_window: f64,
    /// The step ending that window.
    pub worst_step: Option<u32>,
}

/// Per-step progress of the box centre along its driven lane (m).
pub fn progress_along_lanes(
    history: &History,
    map: &LaneGraph,
    occupancy: &LaneOccupancy,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(history.observations.len());
    let mut prev_lane: Option<LaneId> = None;
    let mut prev_s: Option<f64> = None;
    for (obs, occ) in history.observations.iter().zip(&occupancy.steps) {
        let Some(lane) = occ.driven_lane.and_then(|id| map.get(id)) else {
            out.push(0.0);
            continue;
        };
        let p = obs.ego.center(&history.vehicle).position();
        let s = lane.centerline.project(p).s.clamp(0.0, lane.length());
        if prev_lane == Some(lane.id) {
            out.push(prev_s.map_or(0.0, |ps| s - ps));
        } else {
            out.push(0.0);
            prev_lane = Some(lane.id);
        }
        prev_s = Some(s);
    }
    out
}

/// The score for a worst backward movement `b` (m).
pub fn direction_score(backward: f64) -> f64 {
    if backward < COMPLIANCE_THRESHOLD {
        1.0
    } else if backward < VIOLATION_THRESHOLD {
        0.5
    } else {
        0.0
    }
}

/// Computes the metric.
pub fn driving_direction_compliance(
    history: &History,
    map: &LaneGraph,
    occupancy: &LaneOccupancy,
    dt: f64,
) -> DrivingDirectionReport {
    let progress = progress_along_lanes(history, map, occupancy);
    let n_horizon = (TIME_HORIZON / dt).round().max(1.0) as usize;
    let mut min_progress: f64 = 0.0;
    let mut worst_step = None;
    for k in 0..progress.len() {
        let sum: f64 = progress[k.saturating_sub(n_horizon)..=k].iter().sum();
        if sum < min_progress {
            min_progress = sum;
            worst_step = Some(history.observations[k].step);
        }
    }
    DrivingDirectionReport {
        score: direction_score(-min_progress),
        min_progress_in_window: min_progress,
        worst_step,
    }
}
