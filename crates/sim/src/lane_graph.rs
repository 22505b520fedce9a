//! The map: lanes, their topology, the drivable area and a spatial index.
//!
//! **Lane-index convention.** Across a road, lanes are counted from the
//! *right*: index 0 is the rightmost lane in the travel direction, and the
//! index grows by one with every `left` neighbour. "Pull over" is therefore
//! "go to lane 0". The convention is used everywhere in point: the scene
//! graph, the DSL, the prompts and the datasets.
//!
//! **Travel direction.** A lane is travelled in the direction of increasing
//! arc length along its centerline. `left` and `right` link same-direction
//! neighbours only; lanes of the opposite direction are not neighbours, but
//! a lane may name the opposite-direction lane on its left
//! (`left_opposite`, the other carriageway of an undivided road).
//!
//! **Ending lanes.** A lane without successors ends where its centerline
//! ends. When it ends beside a lane that goes on (a lane drop, the end of an
//! on-ramp's acceleration lane) it names that lane in `merges_into`: traffic
//! in it must merge there before the end, or stop.

use crate::frenet::{self, Frenet};
use crate::geometry::{BandedPolygon, Polygon, Pose, Vec2, wrap_angle};
use crate::polyline::Polyline;
use rstar::primitives::{GeomWithData, Rectangle};
use rstar::{AABB, RTree};
use serde::{Deserialize, Serialize};

/// A lane identifier, unique within a map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct LaneId(pub u32);

impl std::fmt::Display for LaneId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "lane {}", self.0)
    }
}

/// Whether a lane is a road lane or a connector (through an intersection
/// or a merge), as in nuPlan's lanes and lane connectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LaneKind {
    /// An ordinary lane along a road segment.
    #[default]
    Lane,
    /// A connector joining the end of one lane to the start of another.
    Connector,
}

/// Left and right lane boundaries, for lanes whose width varies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Boundaries {
    /// Left boundary, in the travel direction.
    pub left: Polyline,
    /// Right boundary, in the travel direction.
    pub right: Polyline,
}

/// One lane of the map, as stored in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lane {
    /// Identifier, unique within the map.
    pub id: LaneId,
    /// Lane or connector.
    #[serde(default)]
    pub kind: LaneKind,
    /// Centerline in the travel direction.
    pub centerline: Polyline,
    /// Nominal width (m). When `boundaries` is given it is only used for
    /// corridor planning; the lane polygon follows the boundaries.
    pub width: f64,
    /// Optional explicit boundaries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundaries: Option<Boundaries>,
    /// Speed limit (m/s).
    pub speed_limit: f64,
    /// Same-direction neighbour to the left.
    #[serde(default)]
    pub left: Option<LaneId>,
    /// Same-direction neighbour to the right.
    #[serde(default)]
    pub right: Option<LaneId>,
    /// Lanes that continue this one.
    #[serde(default)]
    pub successors: Vec<LaneId>,
    /// Lanes this one continues.
    #[serde(default)]
    pub predecessors: Vec<LaneId>,
    /// The opposite-direction lane on this lane's left, if any (format
    /// version 2). Not a neighbour: no lane change leads into it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left_opposite: Option<LaneId>,
    /// For a lane that ends (no successors): the same-direction neighbour
    /// its traffic merges into before the end (format version 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merges_into: Option<LaneId>,
}

impl Lane {
    /// Length of the centerline (m).
    pub fn length(&self) -> f64 {
        self.centerline.length()
    }

    /// Frenet coordinates of `pose` relative to this lane's centerline.
    pub fn to_frenet(&self, pose: &Pose) -> Frenet {
        frenet::to_frenet(&self.centerline, pose)
    }

    /// World pose of the Frenet coordinates `f` on this lane.
    pub fn from_frenet(&self, f: &Frenet) -> Pose {
        frenet::from_frenet(&self.centerline, f)
    }

    /// The lane's area as a polygon: the boundaries if present, else the
    /// centerline offset by half the width on each side.
    pub fn polygon(&self) -> Polygon {
        let (left, right): (Vec<Vec2>, Vec<Vec2>) = match &self.boundaries {
            Some(b) => (b.left.points().to_vec(), b.right.points().to_vec()),
            None => {
                let half = self.width / 2.0;
                let ss = vertex_arc_lengths(&self.centerline);
                (
                    ss.iter()
                        .map(|&s| self.centerline.frenet_to_world(s, half))
                        .collect(),
                    ss.iter()
                        .map(|&s| self.centerline.frenet_to_world(s, -half))
                        .collect(),
                )
            }
        };
        let mut points = right;
        points.extend(left.into_iter().rev());
        Polygon { points }
    }
}

fn vertex_arc_lengths(line: &Polyline) -> Vec<f64> {
    let mut acc = 0.0;
    let mut out = vec![0.0];
    for w in line.points().windows(2) {
        acc += (w[1] - w[0]).norm();
        out.push(acc);
    }
    out
}

/// Why a set of lanes does not form a valid map.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    /// Two lanes share an id.
    #[error("lanes[{index}].id: duplicate lane id {id}")]
    DuplicateId {
        /// Position of the second occurrence.
        index: usize,
        /// The repeated id.
        id: u32,
    },
    /// A link names a lane that does not exist.
    #[error("lanes[{index}].{field}: unknown lane id {id}")]
    UnknownLink {
        /// Position of the lane holding the link.
        index: usize,
        /// The link field (`left`, `right`, `successors[i]`, ...).
        field: String,
        /// The missing id.
        id: u32,
    },
    /// A width or speed limit is not a positive finite number.
    #[error("lanes[{index}].{field}: must be a positive finite number, got {value}")]
    BadValue {
        /// Position of the lane.
        index: usize,
        /// The field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// Neighbour links are not symmetric or form a cycle.
    #[error("lanes[{index}].{field}: {why}")]
    BadNeighbour {
        /// Position of the lane.
        index: usize,
        /// `left` or `right`.
        field: &'static str,
        /// What is wrong.
        why: String,
    },
}

/// Where a point lies relative to a lane it is in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneHit {
    /// The lane.
    pub lane: LaneId,
    /// Frenet coordinates on that lane.
    pub frenet: Frenet,
}

type IndexEntry = GeomWithData<Rectangle<[f64; 2]>, usize>;

/// The lane graph: lanes, extra drivable areas and a spatial index over
/// centerline segments.
#[derive(Debug, Clone)]
pub struct LaneGraph {
    lanes: Vec<Lane>,
    polygons: Vec<BandedPolygon>,
    extra_drivable: Vec<Polygon>,
    intersections: Vec<Polygon>,
    by_id: std::collections::HashMap<LaneId, usize>,
    index: RTree<IndexEntry>,
}

/// The serialized form of a map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// Lanes and connectors.
    pub lanes: Vec<Lane>,
    /// Drivable areas beyond the lanes (shoulders, parking, intersections).
    #[serde(default)]
    pub drivable_areas: Vec<Polygon>,
    /// Intersection areas (nuPlan's `intersections` layer, CommonRoad's
    /// intersections as the union of their lanelets): where nuPlan's TTC
    /// ignores agents behind the ego. Not drivable by themselves: the lanes
    /// or `drivable_areas` inside them are.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub intersections: Vec<Polygon>,
}

impl LaneGraph {
    /// Builds and validates the graph, and indexes it.
    pub fn new(spec: MapSpec) -> Result<Self, MapError> {
        let MapSpec {
            lanes,
            drivable_areas,
            intersections,
        } = spec;
        let mut by_id = std::collections::HashMap::new();
        for (index, lane) in lanes.iter().enumerate() {
            if by_id.insert(lane.id, index).is_some() {
                return Err(MapError::DuplicateId {
                    index,
                    id: lane.id.0,
                });
            }
        }
        for (index, lane) in lanes.iter().enumerate() {
            for (field, value) in [("width", lane.width), ("speed_limit", lane.speed_limit)] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(MapError::BadValue {
                        index,
                        field,
                        value,
                    });
                }
            }
            let mut links: Vec<(String, LaneId)> = Vec::new();
            links.extend(lane.left.map(|l| ("left".to_string(), l)));
            links.extend(lane.right.map(|l| ("right".to_string(), l)));
            links.extend(lane.left_opposite.map(|l| ("left_opposite".to_string(), l)));
            links.extend(lane.merges_into.map(|l| ("merges_into".to_string(), l)));
            links.extend(
                lane.successors
                    .iter()
                    .enumerate()
                    .map(|(i, &l)| (format!("successors[{i}]"), l)),
            );
            links.extend(
                lane.predecessors
                    .iter()
                    .enumerate()
                    .map(|(i, &l)| (format!("predecessors[{i}]"), l)),
            );
            for (field, id) in links {
                if !by_id.contains_key(&id) {
                    return Err(MapError::UnknownLink {
                        index,
                        field,
                        id: id.0,
                    });
                }
            }
            if let (Some(l), Some(r)) = (lane.left, lane.right)
                && l == r
            {
                return Err(MapError::BadNeighbour {
                    index,
                    field: "right",
                    why: format!("{r} is both the left and the right neighbour"),
                });
            }
            if let Some(m) = lane.merges_into {
                if !lane.successors.is_empty() {
                    return Err(MapError::BadNeighbour {
                        index,
                        field: "merges_into",
                        why: format!("{} has successors, so it does not end", lane.id),
                    });
                }
                if lane.left != Some(m) && lane.right != Some(m) {
                    return Err(MapError::BadNeighbour {
                        index,
                        field: "merges_into",
                        why: format!("{m} is not a same-direction neighbour of {}", lane.id),
                    });
                }
            }
            if let Some(o) = lane.left_opposite
                && (o == lane.id || lane.left == Some(o) || lane.right == Some(o))
            {
                return Err(MapError::BadNeighbour {
                    index,
                    field: "left_opposite",
                    why: format!("{o} cannot be both opposite and a same-direction lane"),
                });
            }
            if lane.left == Some(lane.id) || lane.right == Some(lane.id) {
                return Err(MapError::BadNeighbour {
                    index,
                    field: if lane.left == Some(lane.id) {
                        "left"
                    } else {
                        "right"
                    },
                    why: "a lane cannot be its own neighbour".into(),
                });
            }
        }
        // Neighbour links must be symmetric: `a.left = b` exactly when
        // `b.right = a`, or lane indices would depend on where one starts.
        for (index, lane) in lanes.iter().enumerate() {
            for (field, other, back) in
                [("left", lane.left, "right"), ("right", lane.right, "left")]
            {
                let Some(other) = other else { continue };
                let o = &lanes[by_id[&other]];
                let back_link = if back == "right" { o.right } else { o.left };
                if back_link != Some(lane.id) {
                    return Err(MapError::BadNeighbour {
                        index,
                        field,
                        why: format!(
                            "{} has {other} as {field} neighbour, but {other}.{back} is {}",
                            lane.id,
                            back_link.map_or("none".to_string(), |b| b.0.to_string()),
                        ),
                    });
                }
            }
        }
        let polygons: Vec<BandedPolygon> = lanes
            .iter()
            .map(|l| BandedPolygon::new(l.polygon()))
            .collect();
        let mut entries = Vec::new();
        for (i, lane) in lanes.iter().enumerate() {
            let margin = lane.width;
            let pts = lane.centerline.points();
            for w in pts.windows(2) {
                let lo = [w[0].x.min(w[1].x) - margin, w[0].y.min(w[1].y) - margin];
                let hi = [w[0].x.max(w[1].x) + margin, w[0].y.max(w[1].y) + margin];
                entries.push(GeomWithData::new(Rectangle::from_corners(lo, hi), i));
            }
        }
        let graph = Self {
            lanes,
            polygons,
            extra_drivable: drivable_areas,
            intersections,
            by_id,
            index: RTree::bulk_load(entries),
        };
        // Neighbour chains must end: walking left or right may not cycle.
        for (index, lane) in graph.lanes.iter().enumerate() {
            for (field, step) in [("left", true), ("right", false)] {
                let mut cur = lane.id;
                for _ in 0..=graph.lanes.len() {
                    let next = if step {
                        graph.lane(cur).left
                    } else {
                        graph.lane(cur).right
                    };
                    match next {
                        Some(n) if n == lane.id => {
                            return Err(MapError::BadNeighbour {
                                index,
                                field,
                                why: "neighbour links form a cycle".into(),
                            });
                        }
                        Some(n) => cur = n,
                        None => break,
                    }
                }
            }
        }
        Ok(graph)
    }

    /// The serializable form of this map.
    pub fn spec(&self) -> MapSpec {
        MapSpec {
            lanes: self.lanes.clone(),
            drivable_areas: self.extra_drivable.clone(),
            intersections: self.intersections.clone(),
        }
    }

    /// All lanes, in file order.
    pub fn lanes(&self) -> &[Lane] {
        &self.lanes
    }

    /// The lane with id `id`.
    ///
    /// # Panics
    /// If the id is not in the map; ids from this graph's own links and
    /// lookups are always valid.
    pub fn lane(&self, id: LaneId) -> &Lane {
        &self.lanes[self.by_id[&id]]
    }

    /// Where lane `id` sits in [`LaneGraph::lanes`] (its storage position,
    /// not its lane index across the road), if it exists. Lets hot loops
    /// keep per-lane data in a `Vec` instead of a map keyed by id.
    pub fn position(&self, id: LaneId) -> Option<usize> {
        self.by_id.get(&id).copied()
    }

    /// The lane with id `id`, if it exists.
    pub fn get(&self, id: LaneId) -> Option<&Lane> {
        self.by_id.get(&id).map(|&i| &self.lanes[i])
    }

    /// The polygon of lane `id`.
    pub fn lane_polygon(&self, id: LaneId) -> &Polygon {
        self.polygons[self.by_id[&id]].polygon()
    }

    /// Extra drivable areas beyond the lanes.
    pub fn extra_drivable(&self) -> &[Polygon] {
        &self.extra_drivable
    }

    /// The map's intersection areas.
    pub fn intersections(&self) -> &[Polygon] {
        &self.intersections
    }

    /// Whether `p` lies in one of the map's intersection areas.
    pub fn in_intersection(&self, p: Vec2) -> bool {
        self.intersections.iter().any(|a| a.contains(p))
    }

    /// Where lane `id` ends and what it merges into: `Some((length,
    /// target))` for a lane without successors that has a `merges_into`
    /// neighbour, `None` for a lane that goes on (or ends at the map's
    /// edge).
    pub fn lane_end(&self, id: LaneId) -> Option<(f64, LaneId)> {
        let lane = self.get(id)?;
        if !lane.successors.is_empty() {
            return None;
        }
        lane.merges_into.map(|m| (lane.length(), m))
    }

    /// Lane index counted from the right (0 = rightmost).
    pub fn lane_index(&self, id: LaneId) -> usize {
        self.chain(id, false).count()
    }

    /// Number of same-direction lanes across the road at lane `id`.
    pub fn lane_count(&self, id: LaneId) -> usize {
        self.chain(id, false).count() + 1 + self.chain(id, true).count()
    }

    /// The lane with index `index` (from the right) across the road at
    /// lane `from`: `from` itself, or its neighbour that many lanes left or
    /// right. `None` when the road there has no such lane.
    pub fn lane_across(&self, from: LaneId, index: usize) -> Option<LaneId> {
        let here = self.lane_index(from);
        match index.cmp(&here) {
            std::cmp::Ordering::Equal => Some(from),
            std::cmp::Ordering::Greater => self.chain(from, true).nth(index - here - 1),
            std::cmp::Ordering::Less => self.chain(from, false).nth(here - index - 1),
        }
    }

    /// The neighbours of `id` walking left (`true`) or right (`false`),
    /// nearest first.
    pub fn chain(&self, id: LaneId, leftwards: bool) -> impl Iterator<Item = LaneId> + '_ {
        let mut cur = id;
        let mut steps = 0;
        std::iter::from_fn(move || {
            let lane = self.lane(cur);
            let next = if leftwards { lane.left } else { lane.right };
            steps += 1;
            if steps > self.lanes.len() {
                return None;
            }
            next.inspect(|&n| cur = n)
        })
    }

    /// Every lane whose area contains `p`, with Frenet coordinates. Uses the
    /// spatial index, then an exact polygon test.
    pub fn lanes_at(&self, p: Vec2) -> Vec<LaneHit> {
        let mut hits: Vec<LaneHit> = self
            .containing(p)
            .map(|i| {
                let lane = &self.lanes[i];
                let pr = lane.centerline.project(p);
                LaneHit {
                    lane: lane.id,
                    frenet: Frenet {
                        s: pr.s,
                        d: pr.d,
                        heading_error: 0.0,
                    },
                }
            })
            .collect();
        hits.sort_by_key(|h| h.lane);
        hits
    }

    /// Indices (into `lanes`) of the lanes whose polygon contains `p`, each
    /// once: index candidates, then the exact polygon test.
    fn containing(&self, p: Vec2) -> impl Iterator<Item = usize> + '_ {
        let env = AABB::from_point([p.x, p.y]);
        let mut seen: Vec<usize> = Vec::new();
        self.index
            .locate_in_envelope_intersecting(&env)
            .map(|e| e.data)
            .filter(move |&i| {
                if seen.contains(&i) {
                    return false;
                }
                seen.push(i);
                true
            })
            .filter(move |&i| self.polygons[i].contains(p))
    }

    /// The lane that best explains a pose: among the lanes containing its
    /// position, the one with the smallest heading error, ties broken by
    /// lateral offset, then id. `None` off the lanes.
    pub fn lane_at(&self, pose: &Pose) -> Option<LaneHit> {
        self.lanes_at(pose.position())
            .into_iter()
            .map(|mut h| {
                let lane = self.lane(h.lane);
                h.frenet.heading_error =
                    wrap_angle(pose.heading - lane.centerline.heading_at(h.frenet.s));
                h
            })
            .min_by(|a, b| {
                let ka = (a.frenet.heading_error.abs() > 1.2, a.frenet.d.abs());
                let kb = (b.frenet.heading_error.abs() > 1.2, b.frenet.d.abs());
                ka.0.cmp(&kb.0)
                    .then(ka.1.total_cmp(&kb.1))
                    .then(a.lane.cmp(&b.lane))
            })
    }

    /// The lane nearest to a pose, also off the lanes: the closest
    /// centerline within `max_dist`, preferring agreeing headings.
    pub fn nearest_lane(&self, pose: &Pose, max_dist: f64) -> Option<LaneHit> {
        if let Some(hit) = self.lane_at(pose) {
            return Some(hit);
        }
        let env = AABB::from_corners(
            [pose.x - max_dist, pose.y - max_dist],
            [pose.x + max_dist, pose.y + max_dist],
        );
        let mut best: Option<(f64, LaneHit)> = None;
        for e in self.index.locate_in_envelope_intersecting(&env) {
            let lane = &self.lanes[e.data];
            let f = lane.to_frenet(pose);
            let cost = f.d.abs()
                + if f.heading_error.abs() > 1.2 {
                    1e3
                } else {
                    0.0
                };
            if f.d.abs() <= max_dist && best.as_ref().is_none_or(|(c, _)| cost < *c) {
                best = Some((
                    cost,
                    LaneHit {
                        lane: lane.id,
                        frenet: f,
                    },
                ));
            }
        }
        best.map(|(_, h)| h)
    }

    /// Whether `p` is inside some lane or extra drivable area.
    pub fn is_drivable(&self, p: Vec2) -> bool {
        self.containing(p).next().is_some() || self.extra_drivable.iter().any(|a| a.contains(p))
    }

    /// How far `p` lies outside the drivable area (0 inside).
    pub fn distance_outside_drivable(&self, p: Vec2) -> f64 {
        if self.is_drivable(p) {
            return 0.0;
        }
        let r = 10.0;
        let env = AABB::from_corners([p.x - r, p.y - r], [p.x + r, p.y + r]);
        let mut best = f64::INFINITY;
        for e in self.index.locate_in_envelope_intersecting(&env) {
            best = best.min(self.polygons[e.data].polygon().distance_outside(p));
        }
        for a in &self.extra_drivable {
            best = best.min(a.distance_outside(p));
        }
        best
    }
}

/// A straight multi-lane road, for tests, examples and generators.
///
/// `lanes` lanes of `width` m along +x from x = 0 to `length`, lane 0 (the
/// rightmost) centred at y = 0 and each further lane `width` m to the left.
/// Lane ids are the lane indices.
pub fn straight_road(lanes: usize, width: f64, length: f64, speed_limit: f64) -> MapSpec {
    road_from_reference(
        &Polyline::straight(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0))
            .expect("a positive length gives a valid line"),
        lanes,
        width,
        speed_limit,
    )
}

/// A multi-lane road whose rightmost lane follows `reference`, with the other
/// lanes offset to the left by multiples of `width`. Lane ids are the indices.
pub fn road_from_reference(
    reference: &Polyline,
    lanes: usize,
    width: f64,
    speed_limit: f64,
) -> MapSpec {
    let ss: Vec<f64> = vertex_arc_lengths(reference);
    let lanes = (0..lanes)
        .map(|i| {
            let d = i as f64 * width;
            let pts = ss
                .iter()
                .map(|&s| reference.frenet_to_world(s, d))
                .collect();
            Lane {
                id: LaneId(i as u32),
                kind: LaneKind::Lane,
                centerline: Polyline::new(pts).expect("offset of a valid line"),
                width,
                boundaries: None,
                speed_limit,
                left: (i + 1 < lanes).then(|| LaneId(i as u32 + 1)),
                right: (i > 0).then(|| LaneId(i as u32 - 1)),
                successors: vec![],
                predecessors: vec![],
                left_opposite: None,
                merges_into: None,
            }
        })
        .collect();
    MapSpec {
        lanes,
        drivable_areas: vec![],
        intersections: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn lane_index_counts_from_the_right() {
        let g = LaneGraph::new(straight_road(3, 3.5, 100.0, 20.0)).unwrap();
        assert_eq!(g.lane_index(LaneId(0)), 0);
        assert_eq!(g.lane_index(LaneId(2)), 2);
        assert_eq!(g.lane_count(LaneId(1)), 3);
        let hit = g.lane_at(&Pose::new(50.0, 3.6, 0.0)).unwrap();
        assert_eq!(hit.lane, LaneId(1));
        assert!((hit.frenet.d - 0.1).abs() < 1e-9);
        assert!(g.lane_at(&Pose::new(50.0, 9.0, 0.0)).is_none());
        assert!(g.lane_at(&Pose::new(-1.0, 0.0, 0.0)).is_none());
    }

    #[test]
    fn validation_names_the_field() {
        let mut spec = straight_road(2, 3.5, 100.0, 20.0);
        spec.lanes[1].successors.push(LaneId(9));
        let err = LaneGraph::new(spec).unwrap_err();
        assert_eq!(err.to_string(), "lanes[1].successors[0]: unknown lane id 9");
        let mut spec = straight_road(2, 3.5, 100.0, 20.0);
        spec.lanes[0].width = -1.0;
        assert!(
            LaneGraph::new(spec)
                .unwrap_err()
                .to_string()
                .starts_with("lanes[0].width")
        );
        let mut spec = straight_road(2, 3.5, 100.0, 20.0);
        spec.lanes[0].right = Some(LaneId(1));
        spec.lanes[1].left = Some(LaneId(0));
        assert!(matches!(
            LaneGraph::new(spec),
            Err(MapError::BadNeighbour { .. })
        ));
    }

    #[test]
    fn drivable_area_includes_extra_polygons() {
        let mut spec = straight_road(1, 3.5, 100.0, 20.0);
        spec.drivable_areas.push(Polygon {
            points: vec![
                Vec2::new(0.0, -1.75),
                Vec2::new(100.0, -1.75),
                Vec2::new(100.0, -4.75),
                Vec2::new(0.0, -4.75),
            ],
        });
        let g = LaneGraph::new(spec).unwrap();
        assert!(g.is_drivable(Vec2::new(10.0, -3.0)));
        assert!(!g.is_drivable(Vec2::new(10.0, -5.0)));
        assert!((g.distance_outside_drivable(Vec2::new(10.0, -5.25)) - 0.5).abs() < 1e-9);
        assert!((g.distance_outside_drivable(Vec2::new(10.0, 2.75)) - 1.0).abs() < 1e-9);
    }

    proptest! {
        /// The spatial index answers exactly what a linear scan answers.
        #[test]
        fn lookup_matches_linear_scan(x in -20.0f64..420.0, y in -10.0f64..25.0) {
            let reference = Polyline::new(
                (0..=40).map(|k| {
                    let t = k as f64 * 0.01;
                    Vec2::new(200.0 * t.sin(), 200.0 * (1.0 - t.cos()))
                }).collect(),
            ).unwrap();
            let g = LaneGraph::new(road_from_reference(&reference, 4, 3.5, 20.0)).unwrap();
            let p = Vec2::new(x, y);
            let fast: Vec<LaneId> = g.lanes_at(p).into_iter().map(|h| h.lane).collect();
            let slow: Vec<LaneId> = g
                .lanes()
                .iter()
                .enumerate()
                .filter(|(i, _)| g.polygons[*i].polygon().contains(p))
                .map(|(_, l)| l.id)
                .collect();
            prop_assert_eq!(fast, slow);
        }
    }
}
