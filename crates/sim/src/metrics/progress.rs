//! `ego_progress_along_expert_route` and `ego_is_making_progress`, after
//! nuPlan's `EgoProgressAlongExpertRouteStatistics` and
//! `EgoIsMakingProgressStatistics`.
//!
//! Progress is the arc length gained by the box centre along the route's
//! reference line: the centerlines of the route lanes joined end to end, or,
//! with no route, of the lanes the expert drove (nuPlan's expert route: a
//! move to a neighbour lane replaces the last lane, a move on to another
//! lane appends it) followed on through first successors; without either,
//! the ego's starting lane followed through first successors. Lanes side by side share the reference's arc length (nuPlan
//! projects onto one baseline per roadblock), so a lane change keeps its
//! progress. Positions beyond the ends of the reference are projected onto
//! its extension.
//!
//! The expert is compared over the same number of steps as the run. With the
//! threshold `c = 2 m`, the ratio is nuPlan's
//! `min(1, max(ego, c) / max(expert, c))`, and 0 when the ego went more than
//! `c` backwards: it is 1 when the expert progressed less than 2 m, and an
//! ego that barely moved scores `2 m / expert` rather than 0. When no route
//! can be found the ratio is 1, as nuPlan does for an expert off the lanes.
//! `ego_is_making_progress` holds when the ratio is at least 0.2.

use crate::agent::AgentState;
use crate::geometry::{Pose, Vec2};
use crate::lane_graph::{LaneGraph, LaneId};
use crate::polyline::Polyline;
use crate::simulation::History;
use serde::{Deserialize, Serialize};

/// nuPlan's `score_progress_threshold` (m).
pub const PROGRESS_THRESHOLD: f64 = 2.0;
/// nuPlan's `min_progress_threshold` for `ego_is_making_progress`.
pub const MIN_PROGRESS_RATIO: f64 = 0.2;

/// The result of both progress metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressReport {
    /// `ego_progress_along_expert_route`: the progress ratio in [0, 1].
    pub score: f64,
    /// `ego_is_making_progress`: 1 when `score` ≥ 0.2, else 0.
    pub making_progress: f64,
    /// The ego's progress along the route (m).
    pub ego_progress: f64,
    /// The expert's progress along the route over the same steps (m).
    pub expert_progress: f64,
    /// Whether a reference line was found; without one both progresses are
    /// 0 and the ratio is 1.
    pub route_found: bool,
}

/// nuPlan's ratio of ego to expert progress.
pub fn progress_ratio(ego: f64, expert: f64) -> f64 {
    if ego < -PROGRESS_THRESHOLD {
        0.0
    } else {
        (ego.max(PROGRESS_THRESHOLD) / expert.max(PROGRESS_THRESHOLD)).min(1.0)
    }
}

/// The route's reference line: `route`'s lanes joined (unknown ids are
/// skipped), or when `route` is empty the lane at `start` followed through
/// first successors. `None` when no lane is found.
pub fn route_reference(map: &LaneGraph, route: &[LaneId], start: &[Pose]) -> Option<Polyline> {
    let mut lanes: Vec<LaneId> = route
        .iter()
        .copied()
        .filter(|&id| map.get(id).is_some())
        .collect();
    if lanes.is_empty() {
        let first = start
            .iter()
            .find_map(|p| map.lane_at(p).or_else(|| map.nearest_lane(p, 5.0)))?;
        let mut cur = first.lane;
        lanes.push(cur);
        while let Some(&next) = map.lane(cur).successors.first() {
            if lanes.contains(&next) || map.get(next).is_none() {
                break;
            }
            lanes.push(next);
            cur = next;
        }
    }
    let mut points: Vec<Vec2> = Vec::new();
    for id in lanes {
        for &p in map.lane(id).centerline.points() {
            if points.last().is_none_or(|q| (q - p).norm() > 1e-6) {
                points.push(p);
            }
        }
    }
    Polyline::new(points).ok()
}

/// The lanes the expert's box centres drove, in order, as one line of
/// lanes: lanes side by side are one roadblock, so a move to a neighbour
/// keeps the line's lane, and a move on into a lane beside a successor of
/// the line's last lane continues with that successor; any other move
/// appends the new lane. Then the last lane's first successors. Empty when
/// the expert is on no lane.
pub fn expert_route(map: &LaneGraph, expert: &[Pose]) -> Vec<LaneId> {
    let beside = |a: LaneId, b: LaneId| {
        map.chain(a, true)
            .chain(map.chain(a, false))
            .any(|n| n == b)
    };
    let mut lanes: Vec<LaneId> = Vec::new();
    for p in expert {
        let Some(hit) = map.lane_at(p) else { continue };
        let Some(&last) = lanes.last() else {
            lanes.push(hit.lane);
            continue;
        };
        if hit.lane == last || lanes.contains(&hit.lane) || beside(last, hit.lane) {
            continue;
        }
        let successors = &map.lane(last).successors;
        let next = successors
            .iter()
            .copied()
            .find(|&s| s == hit.lane || beside(s, hit.lane))
            .unwrap_or(hit.lane);
        if !lanes.contains(&next) {
            lanes.push(next);
        }
    }
    while let Some(&last) = lanes.last() {
        match map.lane(last).successors.first() {
            Some(&next) if !lanes.contains(&next) && map.get(next).is_some() => lanes.push(next),
            _ => break,
        }
    }
    lanes
}

/// Arc length gained along `reference` from the first to the last point.
fn progress_of(reference: &Polyline, points: &[Vec2]) -> f64 {
    match (points.first(), points.last()) {
        (Some(&a), Some(&b)) => reference.project(b).s - reference.project(a).s,
        _ => 0.0,
    }
}

/// Computes both progress metrics against the expert's rear-axle states
/// (0.1 s apart from step 0).
pub fn ego_progress_along_expert_route(
    history: &History,
    map: &LaneGraph,
    expert: &[AgentState],
    route: &[LaneId],
) -> ProgressReport {
    let params = &history.vehicle;
    let n = history.observations.len();
    let ego: Vec<Pose> = history
        .observations
        .iter()
        .map(|o| o.ego.center(params))
        .collect();
    let expert: Vec<Pose> = expert
        .iter()
        .take(n)
        .map(|s| s.pose.advanced(params.rear_axle_to_center))
        .collect();
    let starts: Vec<Pose> = ego
        .first()
        .into_iter()
        .chain(expert.first())
        .copied()
        .collect();
    let driven;
    let route = if route.is_empty() && !expert.is_empty() {
        driven = expert_route(map, &expert);
        driven.as_slice()
    } else {
        route
    };
    let Some(reference) = route_reference(map, route, &starts) else {
        return ProgressReport {
            score: 1.0,
            making_progress: 1.0,
            ego_progress: 0.0,
            expert_progress: 0.0,
            route_found: false,
        };
    };
    let positions = |poses: &[Pose]| poses.iter().map(Pose::position).collect::<Vec<_>>();
    let ego_progress = progress_of(&reference, &positions(&ego));
    let expert_progress = progress_of(&reference, &positions(&expert));
    let score = progress_ratio(ego_progress, expert_progress);
    ProgressReport {
        score,
        making_progress: if score >= MIN_PROGRESS_RATIO {
            1.0
        } else {
            0.0
        },
        ego_progress,
        expert_progress,
        route_found: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_follows_nuplan() {
        assert_eq!(progress_ratio(25.0, 50.0), 0.5);
        assert_eq!(progress_ratio(60.0, 50.0), 1.0);
        // An expert that barely moved: 1 whatever the ego did.
        assert_eq!(progress_ratio(0.0, 1.5), 1.0);
        // The ego's progress is floored at the threshold ...
        assert!((progress_ratio(0.5, 50.0) - 0.04).abs() < 1e-12);
        // ... unless it went backwards by more than it.
        assert_eq!(progress_ratio(-2.5, 50.0), 0.0);
    }
}
