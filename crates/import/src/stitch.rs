//! Lanelet stitching: lanelets that continue one another one to one are
//! joined into one lane, as commonroad-io's `Lanelet.merge_lanelets` and
//! nuPlan's per-lane baseline paths through a roadblock do. Recorded maps
//! cut every lane into 10-90 m pieces; point's planners, scene facts and
//! evaluator measure along one lane's centerline, so the real split drives
//! on stitched maps ([`crate::Options::stitch`]).
//!
//! **Rule.** Lane `a` is joined with `b` when `b` is `a`'s only successor,
//! `a` is `b`'s only predecessor, both are ordinary lanes (not connectors),
//! their ends meet (within [`JOIN_TOLERANCE`]), and their neighbours
//! continue alongside: on each side either neither has a neighbour, or
//! `b`'s is the only successor of `a`'s. So a lane is cut where a lane
//! appears or ends beside it (a turn pocket, an auxiliary lane, a lane
//! drop), and the lane index counted from the right is right on every
//! joined lane, over its whole length. A chain keeps the id of
//! its first lane; centerlines and boundaries are concatenated, the width
//! is the length-weighted mean and the speed limit the lowest along the
//! chain. A chain's neighbour on a side is the chain that holds the
//! neighbours of most of its length on that side (kept only when that
//! chain agrees, else dropped); successors, predecessors, `left_opposite`
//! and `merges_into` are carried to the chains. [`Stitched::locate`] maps
//! a position on an original lane (a light, a stop line, a place) onto its
//! chain.

use point_sim::lane_graph::{Boundaries, LaneKind};
use point_sim::polyline::Polyline;
use point_sim::{Lane, LaneId, MapSpec, Vec2};
use std::collections::{BTreeMap, HashMap};

/// How far apart two lanes' ends may be and still join (m).
pub const JOIN_TOLERANCE: f64 = 0.5;

/// A stitched map and where each original lane went.
#[derive(Debug, Clone, PartialEq)]
pub struct Stitched {
    /// The map with chains as lanes.
    pub map: MapSpec,
    /// Original lane → (chain, arc length where it starts on the chain).
    pub origin: HashMap<LaneId, (LaneId, f64)>,
}

impl Stitched {
    /// Where arc length `s` on original lane `lane` lies on its chain
    /// (clamped to the chain's length, which shared junction points can
    /// make a hair shorter than the sum of its lanes).
    pub fn locate(&self, lane: LaneId, s: f64) -> Option<(LaneId, f64)> {
        let &(c, off) = self.origin.get(&lane)?;
        let len = self.map.lanes.iter().find(|l| l.id == c)?.length();
        Some((c, (off + s).clamp(0.0, len)))
    }
}

fn meets(a: &Lane, b: &Lane) -> bool {
    let end = *a.centerline.points().last().expect("a polyline has points");
    let start = b.centerline.points()[0];
    (end - start).norm() <= JOIN_TOLERANCE
}

fn concat(lines: &[&Polyline]) -> Option<Polyline> {
    let mut pts: Vec<Vec2> = Vec::new();
    for l in lines {
        for &p in l.points() {
            if pts.last().is_none_or(|q: &Vec2| (p - q).norm() > 1e-6) {
                pts.push(p);
            }
        }
    }
    Polyline::new(pts).ok()
}

/// Stitches `map`. Maps without joinable lanes come back unchanged.
pub fn stitch(map: &MapSpec) -> Stitched {
    let lanes = &map.lanes;
    let index: HashMap<LaneId, usize> = lanes.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    // next[i]: the lane `i` joins with.
    let next: Vec<Option<usize>> = lanes
        .iter()
        .map(|a| {
            let [b] = a.successors.as_slice() else {
                return None;
            };
            let j = *index.get(b)?;
            let b = &lanes[j];
            let alongside = |na: Option<LaneId>, nb: Option<LaneId>| match (na, nb) {
                (None, None) => true,
                (Some(na), Some(nb)) => index
                    .get(&na)
                    .is_some_and(|&k| lanes[k].successors.as_slice() == [nb]),
                _ => false,
            };
            (b.predecessors.as_slice() == [a.id]
                && a.kind == LaneKind::Lane
                && b.kind == LaneKind::Lane
                && b.id != a.id
                && meets(a, b)
                && alongside(a.left, b.left)
                && alongside(a.right, b.right))
            .then_some(j)
        })
        .collect();
    let mut is_target = vec![false; lanes.len()];
    for j in next.iter().flatten() {
        is_target[*j] = true;
    }
    // Chains in file order of their first lane; a cycle of joins (a ring
    // road) is cut at its first lane in file order.
    let mut chain_of: Vec<Option<usize>> = vec![None; lanes.len()];
    let mut chains: Vec<Vec<usize>> = Vec::new();
    let mut starts: Vec<usize> = (0..lanes.len()).filter(|&i| !is_target[i]).collect();
    starts.extend((0..lanes.len()).filter(|&i| is_target[i]));
    for i in starts {
        if chain_of[i].is_some() {
            continue;
        }
        let mut members = vec![i];
        chain_of[i] = Some(chains.len());
        let mut cur = i;
        while let Some(j) = next[cur] {
            if chain_of[j].is_some() {
                break;
            }
            chain_of[j] = Some(chains.len());
            members.push(j);
            cur = j;
        }
        chains.push(members);
    }
    let chain_id = |c: usize| lanes[chains[c][0]].id;
    let chain_of_id = |id: &LaneId| index.get(id).and_then(|&i| chain_of[i]);

    let mut origin = HashMap::new();
    let mut out: Vec<Lane> = Vec::with_capacity(chains.len());
    for (c, members) in chains.iter().enumerate() {
        let first = &lanes[members[0]];
        let last = &lanes[*members.last().expect("a chain has a lane")];
        let mut offset = 0.0;
        for &m in members {
            origin.insert(lanes[m].id, (chain_id(c), offset));
            offset += lanes[m].length();
        }
        let centerline = if members.len() == 1 {
            first.centerline.clone()
        } else {
            match concat(
                &members
                    .iter()
                    .map(|&m| &lanes[m].centerline)
                    .collect::<Vec<_>>(),
            ) {
                Some(l) => l,
                None => first.centerline.clone(),
            }
        };
        let boundaries = if members.iter().all(|&m| lanes[m].boundaries.is_some()) {
            let side = |left: bool| {
                let v: Vec<&Polyline> = members
                    .iter()
                    .filter_map(|&m| lanes[m].boundaries.as_ref())
                    .map(|b| if left { &b.left } else { &b.right })
                    .collect();
                concat(&v)
            };
            match (side(true), side(false)) {
                (Some(left), Some(right)) => Some(Boundaries { left, right }),
                _ => None,
            }
        } else {
            None
        };
        let total: f64 = members.iter().map(|&m| lanes[m].length()).sum();
        let width = members
            .iter()
            .map(|&m| lanes[m].width * lanes[m].length())
            .sum::<f64>()
            / total.max(1e-9);
        let speed_limit = members
            .iter()
            .map(|&m| lanes[m].speed_limit)
            .fold(f64::INFINITY, f64::min);
        // The neighbour chain that covers most of the length on a side.
        let side = |pick: fn(&Lane) -> Option<LaneId>| -> Option<LaneId> {
            let mut cover: BTreeMap<usize, f64> = BTreeMap::new();
            for &m in members {
                if let Some(n) = pick(&lanes[m]).and_then(|n| chain_of_id(&n)) {
                    *cover.entry(n).or_default() += lanes[m].length();
                }
            }
            cover
                .into_iter()
                .filter(|&(n, _)| n != c)
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .map(|(n, _)| chain_id(n))
        };
        let map_links = |ids: &[LaneId]| -> Vec<LaneId> {
            let mut v: Vec<LaneId> = Vec::new();
            for id in ids {
                if let Some(n) = chain_of_id(id).map(chain_id)
                    && !v.contains(&n)
                {
                    v.push(n);
                }
            }
            v
        };
        out.push(Lane {
            id: chain_id(c),
            kind: first.kind,
            centerline,
            width,
            boundaries,
            speed_limit,
            left: side(|l| l.left),
            right: side(|l| l.right),
            successors: map_links(&last.successors),
            predecessors: map_links(&first.predecessors),
            left_opposite: side(|l| l.left_opposite),
            merges_into: last.merges_into.and_then(|n| chain_of_id(&n)).map(chain_id),
        });
    }
    // Neighbours must agree both ways: keep a link only when the other
    // chain points back (or points nowhere, and then it does now).
    let pos: HashMap<LaneId, usize> = out.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    for i in 0..out.len() {
        for leftwards in [true, false] {
            let me = out[i].id;
            let link = if leftwards { out[i].left } else { out[i].right };
            let Some(other) = link else { continue };
            let j = pos[&other];
            let back = if leftwards { out[j].right } else { out[j].left };
            match back {
                Some(b) if b == me => {}
                None if j != i => {
                    if leftwards {
                        out[j].right = Some(me);
                    } else {
                        out[j].left = Some(me);
                    }
                }
                _ => {
                    if leftwards {
                        out[i].left = None;
                    } else {
                        out[i].right = None;
                    }
                }
            }
        }
    }
    Stitched {
        map: MapSpec {
            lanes: out,
            drivable_areas: map.drivable_areas.clone(),
            intersections: map.intersections.clone(),
        },
        origin,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_sim::lane_graph::straight_road;

    /// Two sections of a 2-lane road, 100 m each, ids 0-1 then 10-11.
    fn sections() -> MapSpec {
        let a = straight_road(2, 3.5, 100.0, 20.0);
        let mut b = straight_road(2, 3.5, 100.0, 15.0);
        for l in &mut b.lanes {
            l.id = LaneId(l.id.0 + 10);
            l.left = l.left.map(|n| LaneId(n.0 + 10));
            l.right = l.right.map(|n| LaneId(n.0 + 10));
            let pts: Vec<Vec2> = l
                .centerline
                .points()
                .iter()
                .map(|p| p + Vec2::new(100.0, 0.0))
                .collect();
            l.centerline = Polyline::new(pts).unwrap();
        }
        let mut lanes = a.lanes;
        for (k, l) in lanes.iter_mut().enumerate() {
            l.successors = vec![LaneId(10 + k as u32)];
        }
        for (k, l) in b.lanes.iter_mut().enumerate() {
            l.predecessors = vec![LaneId(k as u32)];
        }
        lanes.extend(b.lanes);
        MapSpec {
            lanes,
            ..MapSpec::default()
        }
    }

    #[test]
    fn two_sections_become_two_long_lanes_with_their_neighbours() {
        let s = stitch(&sections());
        assert_eq!(s.map.lanes.len(), 2);
        let l0 = &s.map.lanes[0];
        assert!((l0.length() - 200.0).abs() < 1e-9);
        assert_eq!(l0.left, Some(LaneId(1)));
        assert_eq!(s.map.lanes[1].right, Some(LaneId(0)));
        // The lowest limit along the chain.
        assert_eq!(l0.speed_limit, 15.0);
        assert!(l0.successors.is_empty() && l0.predecessors.is_empty());
        assert_eq!(s.locate(LaneId(10), 5.0), Some((LaneId(0), 105.0)));
        assert!(point_sim::LaneGraph::new(s.map).is_ok());
    }

    #[test]
    fn a_fork_is_not_joined() {
        let mut m = sections();
        // Lane 0 forks into 10 and 11.
        m.lanes[0].successors = vec![LaneId(10), LaneId(11)];
        m.lanes[3].predecessors = vec![LaneId(1), LaneId(0)];
        let s = stitch(&m);
        // Lane 0 alone, lane 1 alone (11 has two predecessors), 10, 11.
        assert_eq!(s.map.lanes.len(), 4);
        let l0 = s.map.lanes.iter().find(|l| l.id == LaneId(0)).unwrap();
        assert_eq!(l0.successors, vec![LaneId(10), LaneId(11)]);
    }

    #[test]
    fn a_lane_appearing_beside_cuts_the_lane_so_indices_hold() {
        let mut m = sections();
        // A third lane (id 20) appears on the right of lane 10 only.
        let mut aux = m.lanes[2].clone();
        aux.id = LaneId(20);
        aux.left = Some(LaneId(10));
        aux.right = None;
        aux.predecessors = vec![];
        let pts: Vec<Vec2> = aux
            .centerline
            .points()
            .iter()
            .map(|p| p - Vec2::new(0.0, 3.5))
            .collect();
        aux.centerline = Polyline::new(pts).unwrap();
        m.lanes[2].right = Some(LaneId(20));
        m.lanes.push(aux);
        let s = stitch(&m);
        // Lanes 0 and 10 stay apart: 10 has a right neighbour, 0 has none.
        let ids: Vec<u32> = s.map.lanes.iter().map(|l| l.id.0).collect();
        assert!(ids.contains(&0) && ids.contains(&10), "{ids:?}");
        let g = point_sim::LaneGraph::new(s.map).unwrap();
        assert_eq!(g.lane_index(LaneId(0)), 0);
        assert_eq!(g.lane_index(LaneId(10)), 1);
        assert_eq!(g.lane_index(LaneId(20)), 0);
    }

    #[test]
    fn ends_that_do_not_meet_are_not_joined() {
        let mut m = sections();
        let pts: Vec<Vec2> = m.lanes[2]
            .centerline
            .points()
            .iter()
            .map(|p| p + Vec2::new(2.0, 0.0))
            .collect();
        m.lanes[2].centerline = Polyline::new(pts).unwrap();
        let s = stitch(&m);
        assert_eq!(s.map.lanes.len(), 3);
    }
}
