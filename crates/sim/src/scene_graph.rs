//! The scene graph: the per-tick facts that triggers and prompts read.
//!
//! It is built in one pass over the agents per tick. Agents are placed in
//! the ego's lane or its left or right neighbour by their lateral offset in
//! the Frenet frame of the ego's lane; gaps are bumper-to-bumper along that
//! lane. A vehicle whose extent overlaps the ego's along the lane counts as
//! lead when its centre is ahead, rear otherwise, and then has a *negative*
//! gap: "alongside" is never a usable gap.

use crate::agent::{AgentKind, TrackedAgent};
use crate::ego::VehicleParams;
use crate::frenet::Frenet;
use crate::lane_graph::{LaneGraph, LaneId};
use crate::scenario::PointOfInterest;
use crate::simulation::Observation;
use serde::{Deserialize, Serialize};

/// How far ahead and behind vehicles are considered (m).
pub const RANGE: f64 = 200.0;

/// Which lane relative to the ego.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LaneSlot {
    /// The ego's lane.
    Current,
    /// The left neighbour.
    Left,
    /// The right neighbour.
    Right,
}

/// Ahead of or behind the ego.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Ahead.
    Front,
    /// Behind.
    Rear,
}

/// A vehicle relative to the ego.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleRelation {
    /// Track id.
    pub id: u32,
    /// Kind.
    pub kind: AgentKind,
    /// Bumper-to-bumper gap along the lane (m); negative when overlapping.
    pub gap: f64,
    /// Its speed along the lane (m/s).
    pub speed: f64,
    /// Its speed minus the ego's, along the lane (m/s).
    pub rel_speed: f64,
    /// Time to collision at constant speeds (s); `None` when not closing.
    pub ttc: Option<f64>,
    /// Time headway (s): gap over the follower's speed; `None` when the
    /// follower is stopped.
    pub headway: Option<f64>,
    /// Its box length (m).
    pub length: f64,
}

/// What the ego knows about one lane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneView {
    /// The lane.
    pub lane: LaneId,
    /// Index counted from the right (0 = rightmost).
    pub index: usize,
    /// Nearest vehicle ahead.
    pub lead: Option<VehicleRelation>,
    /// Nearest vehicle behind.
    pub rear: Option<VehicleRelation>,
    /// Speed limit of the lane (m/s).
    pub speed_limit: f64,
}

impl LaneView {
    /// The vehicle on `side`.
    pub fn vehicle(&self, side: Side) -> Option<&VehicleRelation> {
        match side {
            Side::Front => self.lead.as_ref(),
            Side::Rear => self.rear.as_ref(),
        }
    }
    /// The gap on `side`, +∞ when there is no vehicle.
    pub fn gap(&self, side: Side) -> f64 {
        self.vehicle(side).map_or(f64::INFINITY, |v| v.gap)
    }
}

/// A point of interest relative to the ego.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoiView {
    /// Name.
    pub name: String,
    /// Distance along the route from the ego's box centre (m), negative when
    /// already passed.
    pub distance: f64,
    /// Index of the lane it is beside.
    pub lane_index: usize,
}

/// The ego's own facts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EgoFacts {
    /// Speed (m/s).
    pub speed: f64,
    /// Acceleration (m/s²).
    pub accel: f64,
    /// Box-centre Frenet coordinates on the current lane.
    pub frenet: Frenet,
    /// Whether all four box corners are inside the current lane.
    pub fully_in_lane: bool,
}

/// The scene graph at one tick. `None` lanes mean the ego is off the map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneGraph {
    /// Step index.
    pub step: u32,
    /// Time (s).
    pub time: f64,
    /// Ego facts.
    pub ego: EgoFacts,
    /// The ego's lane; `None` off the map.
    pub current: Option<LaneView>,
    /// The left neighbour, if it exists.
    pub left: Option<LaneView>,
    /// The right neighbour, if it exists.
    pub right: Option<LaneView>,
    /// Lanes across the road at the ego (0 off the map).
    pub lane_count: usize,
    /// Speed limit at the ego (m/s); 0 off the map.
    pub speed_limit: f64,
    /// Distance from the ego's box centre to the end of its lane, following
    /// unique successors (m); 0 off the map.
    pub dist_to_lane_end: f64,
    /// Points of interest, nearest first by absolute distance.
    pub pois: Vec<PoiView>,
}

impl SceneGraph {
    /// The view of a lane slot.
    pub fn lane(&self, slot: LaneSlot) -> Option<&LaneView> {
        match slot {
            LaneSlot::Current => self.current.as_ref(),
            LaneSlot::Left => self.left.as_ref(),
            LaneSlot::Right => self.right.as_ref(),
        }
    }
    /// Index of the ego lane counted from the right, if on the map.
    pub fn lane_index(&self) -> Option<usize> {
        self.current.as_ref().map(|l| l.index)
    }
    /// Whether a lane exists on that side.
    pub fn lane_exists(&self, slot: LaneSlot) -> bool {
        self.lane(slot).is_some()
    }
    /// The gap in `slot` on `side`, +∞ when there is no vehicle or no lane.
    pub fn gap(&self, slot: LaneSlot, side: Side) -> f64 {
        self.lane(slot).map_or(f64::INFINITY, |l| l.gap(side))
    }
    /// The vehicle in `slot` on `side`.
    pub fn vehicle(&self, slot: LaneSlot, side: Side) -> Option<&VehicleRelation> {
        self.lane(slot).and_then(|l| l.vehicle(side))
    }
    /// Along-route distance to the named point of interest.
    pub fn dist_to(&self, poi: &str) -> Option<f64> {
        self.pois.iter().find(|p| p.name == poi).map(|p| p.distance)
    }

    /// Builds the scene graph for `obs` on `map`, in one pass over agents.
    pub fn build(
        map: &LaneGraph,
        vehicle: &VehicleParams,
        obs: &Observation,
        pois: &[PointOfInterest],
    ) -> SceneGraph {
        let center = obs.ego.center(vehicle);
        let hit = map
            .lane_at(&center)
            .or_else(|| map.nearest_lane(&center, 5.0));
        let ego_speed = obs.ego.v;
        let Some(hit) = hit else {
            return SceneGraph {
                step: obs.step,
                time: obs.time,
                ego: EgoFacts {
                    speed: ego_speed,
                    accel: obs.ego.a,
                    frenet: Frenet {
                        s: 0.0,
                        d: 0.0,
                        heading_error: 0.0,
                    },
                    fully_in_lane: false,
                },
                current: None,
                left: None,
                right: None,
                lane_count: 0,
                speed_limit: 0.0,
                dist_to_lane_end: 0.0,
                pois: vec![],
            };
        };
        let lane = map.lane(hit.lane);
        let ego_f = lane.to_frenet(&center);
        let ego_s = ego_f.s;
        let ego_along = ego_speed * ego_f.heading_error.cos();
        let view = |id: LaneId| LaneView {
            lane: id,
            index: map.lane_index(id),
            lead: None,
            rear: None,
            speed_limit: map.lane(id).speed_limit,
        };
        let mut slots = [
            Some(view(lane.id)),
            lane.left.map(view),
            lane.right.map(view),
        ];
        let half_w = lane.width / 2.0;
        let left_w = lane.left.map_or(0.0, |l| map.lane(l).width);
        let right_w = lane.right.map_or(0.0, |l| map.lane(l).width);
        let ego_half_len = vehicle.length / 2.0;

        for agent in &obs.agents {
            if let Some((slot, rel, side)) = relate(
                lane,
                agent,
                ego_s,
                ego_along,
                ego_half_len,
                half_w,
                left_w,
                right_w,
            ) && let Some(v) = slots[slot].as_mut()
            {
                let entry = match side {
                    Side::Front => &mut v.lead,
                    Side::Rear => &mut v.rear,
                };
                let closer = entry.as_ref().is_none_or(|e| rel.gap < e.gap);
                if closer {
                    *entry = Some(rel);
                }
            }
        }

        let corners = obs.ego.bounding_box(vehicle).corners();
        let polygon = map.lane_polygon(lane.id);
        let fully_in_lane = corners.iter().all(|c| polygon.contains(*c));

        let mut dist_to_lane_end = lane.length() - ego_s;
        let mut cur = lane;
        for _ in 0..32 {
            match cur.successors.as_slice() {
                [only] => {
                    cur = map.lane(*only);
                    dist_to_lane_end += cur.length();
                }
                _ => break,
            }
        }

        let mut poi_views: Vec<PoiView> = pois
            .iter()
            .filter_map(|p| {
                Some(PoiView {
                    name: p.name.clone(),
                    distance: poi_distance(map, lane, ego_s, center.position(), p)?,
                    lane_index: map.lane_index(p.lane),
                })
            })
            .collect();
        poi_views.sort_by(|a, b| a.distance.abs().total_cmp(&b.distance.abs()));

        let [current, left, right] = slots;
        SceneGraph {
            step: obs.step,
            time: obs.time,
            ego: EgoFacts {
                speed: ego_speed,
                accel: obs.ego.a,
                frenet: ego_f,
                fully_in_lane,
            },
            current,
            left,
            right,
            lane_count: map.lane_count(lane.id),
            speed_limit: lane.speed_limit,
            dist_to_lane_end,
            pois: poi_views,
        }
    }
}

/// How many lanes deep, and how far (m), the POI search walks the topology.
const POI_SEARCH_DEPTH: usize = 16;
const POI_SEARCH_RANGE: f64 = 5000.0;

/// Whether `target` is `lane` or one of its same-direction neighbours.
fn on_same_road(map: &LaneGraph, lane: LaneId, target: LaneId) -> bool {
    lane == target
        || map.chain(lane, true).any(|n| n == target)
        || map.chain(lane, false).any(|n| n == target)
}

/// Along-route distance from the ego's box centre (arc length `ego_s` on
/// `lane`, world position `center`) to `poi`.
///
/// A POI beside the ego's road section (its lane or a neighbour) is
/// projected onto the ego's lane. Otherwise the lane graph is walked
/// breadth-first, forward through successors and then backward through
/// predecessors, first from the ego's own lane and only then from its
/// neighbours; the first road section found that holds the POI's lane gives
/// the distance: the arc length driven to that section's start plus the
/// POI's position projected onto the lane reached. Curves after the ego's
/// lane are thus measured along the road, not as the crow flies. A POI that
/// cannot be reached either way falls back to the projection.
fn poi_distance(
    map: &LaneGraph,
    lane: &crate::lane_graph::Lane,
    ego_s: f64,
    center: crate::geometry::Vec2,
    poi: &PointOfInterest,
) -> Option<f64> {
    let poi_lane = map.get(poi.lane)?;
    let at = poi_lane.centerline.point_at(poi.s);
    if on_same_road(map, lane.id, poi.lane) {
        return Some(lane.centerline.project(at).s - ego_s);
    }
    let section: Vec<LaneId> = std::iter::once(lane.id)
        .chain(map.chain(lane.id, true))
        .chain(map.chain(lane.id, false))
        .collect();
    for starts in [&section[..1], &section[..]] {
        for forward in [true, false] {
            if let Some(d) = search_poi(
                map, &section, starts, lane.id, ego_s, center, at, poi.lane, forward,
            ) {
                return Some(d);
            }
        }
    }
    Some(lane.centerline.project(at).s - ego_s)
}

/// One breadth-first walk of [`poi_distance`] from the lanes `starts`.
#[allow(clippy::too_many_arguments)]
fn search_poi(
    map: &LaneGraph,
    section: &[LaneId],
    starts: &[LaneId],
    ego_lane: LaneId,
    ego_s: f64,
    center: crate::geometry::Vec2,
    at: crate::geometry::Vec2,
    target: LaneId,
    forward: bool,
) -> Option<f64> {
    // (lane, signed distance from the ego to that lane's start).
    let mut frontier: Vec<(LaneId, f64)> = Vec::new();
    for &id in starts {
        let l = map.lane(id);
        let s = if id == ego_lane {
            ego_s
        } else {
            l.centerline.project(center).s
        };
        if forward {
            frontier.extend(l.successors.iter().map(|&n| (n, l.length() - s)));
        } else {
            frontier.extend(l.predecessors.iter().map(|&n| (n, -s)));
        }
    }
    let mut visited: Vec<LaneId> = section.to_vec();
    for _ in 0..POI_SEARCH_DEPTH {
        let mut next = Vec::new();
        for (id, offset) in frontier {
            if visited.contains(&id) || offset.abs() > POI_SEARCH_RANGE {
                continue;
            }
            visited.push(id);
            let l = map.lane(id);
            if on_same_road(map, id, target) {
                let s = l.centerline.project(at).s;
                return Some(if forward {
                    offset + s
                } else {
                    offset - l.length() + s
                });
            }
            if forward {
                next.extend(l.successors.iter().map(|&n| (n, offset + l.length())));
            } else {
                next.extend(l.predecessors.iter().map(|&n| (n, offset - l.length())));
            }
        }
        if next.is_empty() {
            break;
        }
        frontier = next;
    }
    None
}

/// Places one agent relative to the ego: (slot index, relation, side).
#[allow(clippy::too_many_arguments)]
fn relate(
    lane: &crate::lane_graph::Lane,
    agent: &TrackedAgent,
    ego_s: f64,
    ego_along: f64,
    ego_half_len: f64,
    half_w: f64,
    left_w: f64,
    right_w: f64,
) -> Option<(usize, VehicleRelation, Side)> {
    let f = lane.to_frenet(&agent.pose);
    if f.heading_error.abs() > std::f64::consts::FRAC_PI_2 {
        return None; // oncoming or crossing traffic is not a lead/rear.
    }
    let ds = f.s - ego_s;
    if ds.abs() > RANGE {
        return None;
    }
    let slot = if f.d.abs() <= half_w {
        0
    } else if f.d > half_w && f.d <= half_w + left_w {
        1
    } else if f.d < -half_w && f.d >= -(half_w + right_w) {
        2
    } else {
        return None;
    };
    let speed = agent.v * f.heading_error.cos();
    let side = if ds >= 0.0 { Side::Front } else { Side::Rear };
    let gap = ds.abs() - ego_half_len - agent.length / 2.0;
    let (closing, follower_speed) = match side {
        Side::Front => (ego_along - speed, ego_along),
        Side::Rear => (speed - ego_along, speed),
    };
    let ttc = if closing > 1e-6 {
        Some((gap.max(0.0)) / closing)
    } else {
        None
    };
    let headway = if follower_speed > 0.1 {
        Some(gap.max(0.0) / follower_speed)
    } else {
        None
    };
    Some((
        slot,
        VehicleRelation {
            id: agent.id,
            kind: agent.kind,
            gap,
            speed,
            rel_speed: speed - ego_along,
            ttc,
            headway,
            length: agent.length,
        },
        side,
    ))
}
