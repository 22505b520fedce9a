//! Where the ego is relative to the lanes at every step: the lanes of its
//! four box corners, the lane its box centre drives in, and whether the box
//! lies in one lane. nuPlan computes these in its `ego_lane_change` metric
//! and several metrics read them.
//!
//! **In one lane** follows nuPlan's `extract_common_or_connecting_route_objs`:
//! every corner must be in some lane, and either one lane holds all four
//! corners, or the box spans a lane and its successor (the rear corners in
//! lane A or a successor of A, the front corners in A or a predecessor of
//! the lane the opposite rear corner is in). A box across a lane boundary,
//! or with a corner off the lanes, is not in one lane.
//!
//! **Driven lane** follows nuPlan's `get_route`: the lane of the previous
//! step while it still contains the centre, else one of its successors that
//! does, else the best lane at the centre ([`LaneGraph::lane_at`]). Where
//! lanes and connectors overlap (at an intersection), a lane is preferred
//! over a connector, and a previous connector is kept while the centre is
//! within [`CONNECTOR_STICK`] of its centerline, as nuPlan's route
//! extraction does.
//!
//! **In an intersection** means the rear axle lies in one of the map's
//! intersection areas ([`LaneGraph::in_intersection`]), nuPlan's
//! intersection layer.

use crate::geometry::{OrientedBox, Vec2};
use crate::lane_graph::{LaneGraph, LaneId, LaneKind};
use crate::simulation::History;

/// Lane facts of the ego at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOccupancy {
    /// Lanes containing each box corner, in the order front-left,
    /// rear-left, rear-right, front-right.
    pub corner_lanes: [Vec<LaneId>; 4],
    /// The lane the box centre is driving in; `None` off the lanes.
    pub driven_lane: Option<LaneId>,
    /// Whether the box lies in one lane (or a lane and its successor).
    pub in_one_lane: bool,
    /// Whether the rear axle is in an intersection area of the map.
    pub in_intersection: bool,
}

/// [`StepOccupancy`] for every step of a history.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LaneOccupancy {
    /// One entry per observation.
    pub steps: Vec<StepOccupancy>,
}

impl LaneOccupancy {
    /// Computes the lane facts of every observation of `history` on `map`.
    pub fn compute(history: &History, map: &LaneGraph) -> Self {
        let params = &history.vehicle;
        let mut steps: Vec<StepOccupancy> = Vec::with_capacity(history.observations.len());
        let mut prev: Option<LaneId> = None;
        for obs in &history.observations {
            let bbox = obs.ego.bounding_box(params);
            let corners = bbox.corners();
            let corner_lanes = corners.map(|c| lanes_containing(map, c));
            let center = bbox.center;
            let driven_lane = driven_lane(map, prev, &center);
            prev = driven_lane.or(prev);
            let in_intersection = in_intersection(map, obs.ego.pose.position());
            steps.push(StepOccupancy {
                in_one_lane: in_one_lane(map, &corner_lanes),
                corner_lanes,
                driven_lane,
                in_intersection,
            });
        }
        Self { steps }
    }

    /// Whether the ego lies in one lane at step index `k` (false beyond the
    /// history).
    pub fn in_one_lane(&self, k: usize) -> bool {
        self.steps.get(k).is_some_and(|s| s.in_one_lane)
    }
}

/// Whether the box `bbox` lies in one lane of `map` (or a lane and its
/// successor), by the rule of the module docs: the `in_one_lane` of one
/// state, for planners that score their own predicted states.
pub fn box_in_one_lane(map: &LaneGraph, bbox: &OrientedBox) -> bool {
    in_one_lane(map, &bbox.corners().map(|c| lanes_containing(map, c)))
}

/// Whether `rear_axle` lies in an intersection area of the map (nuPlan's
/// intersection layer).
pub fn in_intersection(map: &LaneGraph, rear_axle: Vec2) -> bool {
    map.in_intersection(rear_axle)
}

/// How far from a connector's centerline the ego may be and still be
/// driving in it, when a lane overlaps it (m): nuPlan's 5 m.
pub const CONNECTOR_STICK: f64 = 5.0;

fn lanes_containing(map: &LaneGraph, p: Vec2) -> Vec<LaneId> {
    map.lanes_at(p).into_iter().map(|h| h.lane).collect()
}

fn driven_lane(
    map: &LaneGraph,
    prev: Option<LaneId>,
    center: &crate::geometry::Pose,
) -> Option<LaneId> {
    let p = center.position();
    if let Some(prev) = prev.and_then(|id| map.get(id)) {
        if map.lane_polygon(prev.id).contains(p) {
            return Some(prev.id);
        }
        if let Some(&next) = prev
            .successors
            .iter()
            .find(|&&n| map.get(n).is_some() && map.lane_polygon(n).contains(p))
        {
            return Some(next);
        }
    }
    let hits = map.lanes_at(p);
    if hits.iter().all(|h| map.lane(h.lane).kind == LaneKind::Lane) {
        return map.lane_at(center).map(|h| h.lane);
    }
    // Lanes and connectors overlap: a lane first, else the previous
    // connector while within reach, else the best connector.
    let best = |kind: LaneKind| {
        hits.iter()
            .filter(|h| map.lane(h.lane).kind == kind)
            .min_by(|a, b| {
                (a.frenet.d.abs(), a.lane)
                    .partial_cmp(&(b.frenet.d.abs(), b.lane))
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .map(|h| h.lane)
    };
    if let Some(l) = best(LaneKind::Lane) {
        return Some(l);
    }
    if let Some(prev) = prev.and_then(|id| map.get(id))
        && prev.kind == LaneKind::Connector
        && prev.to_frenet(center).d.abs() <= CONNECTOR_STICK
    {
        return Some(prev.id);
    }
    best(LaneKind::Connector)
}

/// Lanes that `set` continues into: successors, and lanes naming a member
/// as predecessor.
fn outgoing(map: &LaneGraph, set: &[LaneId]) -> Vec<LaneId> {
    let mut out: Vec<LaneId> = Vec::new();
    for &id in set {
        if let Some(l) = map.get(id) {
            out.extend(l.successors.iter().copied());
        }
    }
    for l in map.lanes() {
        if l.predecessors.iter().any(|p| set.contains(p)) {
            out.push(l.id);
        }
    }
    out
}

/// Lanes that continue into `set`: predecessors, and lanes naming a member
/// as successor.
fn incoming(map: &LaneGraph, set: &[LaneId]) -> Vec<LaneId> {
    let mut out: Vec<LaneId> = Vec::new();
    for &id in set {
        if let Some(l) = map.get(id) {
            out.extend(l.predecessors.iter().copied());
        }
    }
    for l in map.lanes() {
        if l.successors.iter().any(|s| set.contains(s)) {
            out.push(l.id);
        }
    }
    out
}

fn union(a: &[LaneId], b: &[LaneId]) -> Vec<LaneId> {
    let mut u: Vec<LaneId> = a.iter().chain(b).copied().collect();
    u.sort();
    u.dedup();
    u
}

fn intersection(a: &[LaneId], b: &[LaneId]) -> Vec<LaneId> {
    let mut i: Vec<LaneId> = a.iter().filter(|x| b.contains(x)).copied().collect();
    i.sort();
    i.dedup();
    i
}

/// nuPlan's "common or connected route objects of the corners" test.
fn in_one_lane(map: &LaneGraph, corners: &[Vec<LaneId>; 4]) -> bool {
    if corners.iter().any(|c| c.is_empty()) {
        return false;
    }
    let [fl, rl, rr, fr] = corners;
    let common = intersection(&intersection(fl, rl), &intersection(rr, fr));
    if !common.is_empty() {
        return true;
    }
    let rr_or_out = union(rr, &outgoing(map, rr));
    let rl_or_out = union(rl, &outgoing(map, rl));
    let rear = union(&intersection(rl, &rr_or_out), &intersection(rr, &rl_or_out));
    if rear.is_empty() {
        return false;
    }
    let fl_or_in = union(fl, &incoming(map, fl));
    let fr_or_in = union(fr, &incoming(map, fr));
    let a = intersection(&fl_or_in, &rr_or_out);
    let b = intersection(&fr_or_in, &rl_or_out);
    !intersection(&a, &b).is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ego::{EgoState, VehicleParams};
    use crate::geometry::Pose;
    use crate::lane_graph::{Lane, MapSpec, straight_road};
    use crate::polyline::Polyline;
    use crate::simulation::Observation;

    fn history_at(poses: &[Pose]) -> History {
        History {
            dt: 0.1,
            vehicle: VehicleParams::PACIFICA,
            observations: poses
                .iter()
                .enumerate()
                .map(|(k, p)| Observation {
                    step: k as u32,
                    time: k as f64 * 0.1,
                    ego: EgoState::at(*p, 5.0),
                    agents: vec![],
                })
                .collect(),
            commands: vec![],
        }
    }

    #[test]
    fn straddling_a_lane_boundary_is_not_in_one_lane() {
        let map = LaneGraph::new(straight_road(2, 3.5, 100.0, 15.0)).unwrap();
        // Centred in lane 0: corners at y = ±1.1485 inside [-1.75, 1.75].
        // On the boundary y = 1.75: left corners in lane 1, right in lane 0.
        let occ = LaneOccupancy::compute(
            &history_at(&[Pose::new(20.0, 0.0, 0.0), Pose::new(30.0, 1.75, 0.0)]),
            &map,
        );
        assert!(occ.in_one_lane(0));
        assert_eq!(occ.steps[0].driven_lane, Some(LaneId(0)));
        assert!(!occ.in_one_lane(1));
        assert_eq!(occ.steps[1].corner_lanes[0], vec![LaneId(1)]);
        assert_eq!(occ.steps[1].corner_lanes[2], vec![LaneId(0)]);
        // The centre at y = 1.75 lies on both polygons; the previous lane wins.
        assert_eq!(occ.steps[1].driven_lane, Some(LaneId(0)));
        assert!(!occ.in_one_lane(2));
    }

    #[test]
    fn a_box_across_a_lane_and_its_successor_is_in_one_lane() {
        let lane = |id: u32, x0: f64, x1: f64, succ: Vec<LaneId>, pred: Vec<LaneId>| Lane {
            id: LaneId(id),
            kind: Default::default(),
            centerline: Polyline::straight(Vec2::new(x0, 0.0), Vec2::new(x1, 0.0)).unwrap(),
            width: 3.5,
            boundaries: None,
            speed_limit: 15.0,
            left: None,
            right: None,
            successors: succ,
            predecessors: pred,
            left_opposite: None,
            merges_into: None,
        };
        let map = LaneGraph::new(MapSpec {
            lanes: vec![
                lane(0, 0.0, 50.0, vec![LaneId(1)], vec![]),
                lane(1, 50.0, 100.0, vec![], vec![LaneId(0)]),
            ],
            drivable_areas: vec![],
            intersections: vec![],
        })
        .unwrap();
        // Box centre at x = 50 (rear axle 1.461 m behind): rear corners in
        // lane 0, front corners in lane 1.
        let occ = LaneOccupancy::compute(&history_at(&[Pose::new(48.539, 0.0, 0.0)]), &map);
        assert_eq!(occ.steps[0].corner_lanes[1], vec![LaneId(0)]);
        assert_eq!(occ.steps[0].corner_lanes[0], vec![LaneId(1)]);
        assert!(occ.in_one_lane(0));
        // Without the link the same box is between two lanes.
        let mut spec = map.spec();
        spec.lanes[0].successors.clear();
        spec.lanes[1].predecessors.clear();
        let unlinked = LaneGraph::new(spec).unwrap();
        let occ = LaneOccupancy::compute(&history_at(&[Pose::new(48.539, 0.0, 0.0)]), &unlinked);
        assert!(!occ.in_one_lane(0));
    }
}
