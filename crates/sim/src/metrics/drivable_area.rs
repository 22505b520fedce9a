//! `drivable_area_compliance`, after nuPlan's
//! `DrivableAreaComplianceStatistics`: the score is 0 if at any step any of
//! the ego's four box corners lies 0.3 m or more outside the drivable area
//! (the lane polygons plus the map's extra drivable areas), else 1.

use crate::geometry::Vec2;
use crate::lane_graph::LaneGraph;
use crate::simulation::History;
use serde::{Deserialize, Serialize};

/// A corner this far outside the drivable area or further is a violation (m).
pub const MAX_VIOLATION: f64 = 0.3;

/// The metric's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrivableAreaReport {
    /// 1 or 0.
    pub score: f64,
    /// The largest distance of a corner outside the drivable area over the
    /// run (m), 0 when always inside; `None` only for a map without any
    /// drivable area.
    pub max_distance_outside: Option<f64>,
    /// The first step with a violation.
    pub first_violation_step: Option<u32>,
}

/// How far `p` lies outside the map's drivable area (0 inside). Looks near
/// `p` through the spatial index first, then at the whole map.
pub fn distance_outside(map: &LaneGraph, p: Vec2) -> f64 {
    let d = map.distance_outside_drivable(p);
    if d.is_finite() {
        return d;
    }
    map.lanes()
        .iter()
        .map(|l| map.lane_polygon(l.id).distance_outside(p))
        .chain(map.extra_drivable().iter().map(|a| a.distance_outside(p)))
        .fold(f64::INFINITY, f64::min)
}

/// Computes the metric.
pub fn drivable_area_compliance(history: &History, map: &LaneGraph) -> DrivableAreaReport {
    let mut max_d: f64 = 0.0;
    let mut first_violation_step = None;
    for obs in &history.observations {
        for c in obs.ego.bounding_box(&history.vehicle).corners() {
            let d = distance_outside(map, c);
            max_d = max_d.max(d);
            if d >= MAX_VIOLATION && first_violation_step.is_none() {
                first_violation_step = Some(obs.step);
            }
        }
    }
    DrivableAreaReport {
        score: if first_violation_step.is_some() {
            0.0
        } else {
            1.0
        },
        max_distance_outside: max_d.is_finite().then_some(max_d),
        first_violation_step,
    }
}
