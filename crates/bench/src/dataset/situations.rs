//! Which scene situations (`needs`) a scenario provides at an ego start
//! lane, decided from the scenario file alone: the map, the agents'
//! recordings and the points of interest. The generator stores the result
//! in `metadata.lane_situations`; the pair builder and the dataset test
//! recompute it.
//!
//! All distances are along the ego lane's centerline (every agent is
//! projected onto it); an agent is *in* the lane that
//! [`LaneGraph::lane_at`] finds for its box centre. Gaps are bumper to
//! bumper. The thresholds are the constants below:
//!
//! | fact | holds when, at step 0 |
//! |---|---|
//! | `slow_leader` | the nearest vehicle ahead in the ego lane is within [`SLOW_LEADER_RANGE`], drives at most [`SLOW_FRACTION`] of the limit and at least [`SLOW_MARGIN`] slower than the ego, and stays in the lane for [`PERSIST_STEPS`] |
//! | `truck_leader` | one of the two nearest vehicles ahead in the ego lane is a truck within [`TRUCK_LEADER_RANGE`] that stays in the lane for [`PERSIST_STEPS`] |
//! | `truck_left` / `truck_right` | a truck in the left / right neighbour lane overlaps ±[`TRUCK_ADJACENT_WINDOW`] around the ego's centre |
//! | `fast_follower` | the nearest vehicle behind in the ego lane is within [`FAST_FOLLOWER_RANGE`] and at least [`FAST_MARGIN`] faster than the ego |
//! | `dense_left` / `dense_right` | the neighbour lane has at least [`DENSE_MIN_VEHICLES`] vehicles within ±[`DENSE_COUNT_WINDOW`] and no free gap of [`DENSE_MAX_GAP`] or more touches ±[`DENSE_WINDOW`] around the ego's centre |
//! | `poi:NAME` | a point of interest called NAME lies [`POI_MIN_AHEAD`]–[`POI_MAX_AHEAD`] ahead of the ego's centre |

use super::DatasetError;
use super::instructions::Need;
use super::start::{instantiate, lane_with_index};
use point_sim::lane_graph::{Lane, LaneGraph};
use point_sim::{AgentKind, Pose, Scenario};

/// Farthest gap of a slow leader (m).
pub const SLOW_LEADER_RANGE: f64 = 100.0;
/// A slow leader drives at most this fraction of the speed limit.
pub const SLOW_FRACTION: f64 = 0.8;
/// A slow leader drives at least this much slower than the ego (m/s).
pub const SLOW_MARGIN: f64 = 1.0;
/// Farthest gap of a truck leader (m).
pub const TRUCK_LEADER_RANGE: f64 = 150.0;
/// Steps a leader must stay in the ego lane (3 s).
pub const PERSIST_STEPS: u32 = 30;
/// Half-window around the ego's centre that an adjacent truck overlaps (m).
pub const TRUCK_ADJACENT_WINDOW: f64 = 15.0;
/// Farthest gap of a fast follower (m).
pub const FAST_FOLLOWER_RANGE: f64 = 25.0;
/// A fast follower drives at least this much faster than the ego (m/s).
pub const FAST_MARGIN: f64 = 2.0;
/// Half-window around the ego's centre that must hold no usable gap (m).
pub const DENSE_WINDOW: f64 = 25.0;
/// A gap this long or longer is usable for a lane change (m).
pub const DENSE_MAX_GAP: f64 = 18.0;
/// Half-window in which a dense lane's vehicles are counted (m).
pub const DENSE_COUNT_WINDOW: f64 = 40.0;
/// Vehicles a dense lane has within the counting window.
pub const DENSE_MIN_VEHICLES: usize = 3;
/// Nearest distance of a point of interest ahead (m).
pub const POI_MIN_AHEAD: f64 = 100.0;
/// Farthest distance of a point of interest ahead (m).
pub const POI_MAX_AHEAD: f64 = 300.0;

/// A lateral direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Towards higher lane indices.
    Left,
    /// Towards lane 0.
    Right,
}

/// What a start lane of a scenario provides.
#[derive(Debug, Clone, PartialEq)]
pub struct StartFacts {
    /// The scenario name.
    pub scenario: String,
    /// The ego start lane (from the right).
    pub lane: usize,
    /// Lanes across the road.
    pub lane_count: usize,
    /// Speed limit of the start lane (m/s).
    pub speed_limit: f64,
    /// The ego's start speed (m/s).
    pub ego_speed: f64,
    /// Scenario duration (s).
    pub duration: f64,
    /// A slow vehicle ahead in the lane.
    pub slow_leader: bool,
    /// A truck ahead in the lane.
    pub truck_leader: bool,
    /// A truck beside the ego in the left neighbour lane.
    pub truck_left: bool,
    /// A truck beside the ego in the right neighbour lane.
    pub truck_right: bool,
    /// A faster car close behind.
    pub fast_follower: bool,
    /// The left neighbour lane is dense.
    pub dense_left: bool,
    /// The right neighbour lane is dense.
    pub dense_right: bool,
    /// Names of the points of interest ahead, sorted.
    pub pois: Vec<String>,
}

impl StartFacts {
    /// Whether a lane exists on that side.
    pub fn has_lane(&self, side: Direction) -> bool {
        match side {
            Direction::Left => self.lane + 1 < self.lane_count,
            Direction::Right => self.lane > 0,
        }
    }

    /// Whether the context provides `need`. `side` is the direction the
    /// instruction moves first (`None` for no lane change), or for
    /// `keep_lane` lines the side their `left/right_lane_exists` names:
    /// `dense_target_lane` is the lane on that side; `truck_adjacent` is a
    /// truck on the *other* side (the change goes away from it). With no
    /// side, either side will do.
    pub fn provides(&self, need: Need, side: Option<Direction>) -> bool {
        match need {
            Need::SlowLeader => self.slow_leader,
            Need::TruckLeader => self.truck_leader,
            Need::FastFollower => self.fast_follower,
            Need::Poi => !self.pois.is_empty(),
            Need::LeftLaneExists => self.has_lane(Direction::Left),
            Need::RightLaneExists => self.has_lane(Direction::Right),
            Need::TruckAdjacent => match side {
                Some(Direction::Left) => self.truck_right,
                Some(Direction::Right) => self.truck_left,
                None => self.truck_left || self.truck_right,
            },
            Need::DenseTargetLane => match side {
                Some(Direction::Left) => self.dense_left,
                Some(Direction::Right) => self.dense_right,
                None => self.dense_left || self.dense_right,
            },
        }
    }

    /// The facts as labels, for `metadata.lane_situations`.
    pub fn labels(&self) -> Vec<String> {
        let mut out: Vec<String> = [
            (self.slow_leader, "slow_leader"),
            (self.truck_leader, "truck_leader"),
            (self.truck_left, "truck_left"),
            (self.truck_right, "truck_right"),
            (self.fast_follower, "fast_follower"),
            (self.dense_left, "dense_left"),
            (self.dense_right, "dense_right"),
            (self.has_lane(Direction::Left), "left_lane_exists"),
            (self.has_lane(Direction::Right), "right_lane_exists"),
        ]
        .into_iter()
        .filter(|(b, _)| *b)
        .map(|(_, s)| s.to_string())
        .collect();
        out.extend(self.pois.iter().map(|p| format!("poi:{p}")));
        out
    }

    /// The needs of the README vocabulary this context provides on some
    /// side.
    pub fn needs(&self) -> Vec<Need> {
        Need::ALL
            .into_iter()
            .filter(|&n| self.provides(n, None))
            .collect()
    }
}

/// An agent projected onto the ego lane at one step.
#[derive(Debug, Clone, Copy)]
struct Seen {
    index: usize,
    lane: Option<usize>,
    s: f64,
    v: f64,
    length: f64,
    kind: AgentKind,
}

fn seen_at(scenario: &Scenario, map: &LaneGraph, ego_lane: &Lane, step: u32) -> Vec<Seen> {
    scenario
        .agents
        .iter()
        .enumerate()
        .filter_map(|(index, a)| {
            let st = a.recording.at(step)?;
            let pose = Pose::new(st.pose.x, st.pose.y, st.pose.heading);
            let lane = map.lane_at(&pose).map(|h| map.lane_index(h.lane));
            Some(Seen {
                index,
                lane,
                s: ego_lane.to_frenet(&pose).s,
                v: st.v,
                length: a.length,
                kind: a.kind,
            })
        })
        .collect()
}

/// Evaluates start lane `lane` of `scenario` (which must list it in
/// `metadata.start_lanes`).
pub fn evaluate(scenario: &Scenario, lane: usize) -> Result<StartFacts, DatasetError> {
    let inst = instantiate(scenario, lane)?;
    let map = inst.build_map()?;
    let id = lane_with_index(&map, lane).ok_or_else(|| DatasetError::BadScenario {
        scenario: scenario.name.clone(),
        message: format!("map: no lane with index {lane}"),
    })?;
    let ego_lane = map.lane(id);
    let lane_count = map.lane_count(id);
    let params = inst.ego.vehicle;
    let centre = inst.ego.initial.center(&params);
    let s_e = ego_lane.to_frenet(&centre).s;
    let v_e = inst.ego.initial.v;
    let front = s_e + params.length / 2.0;
    let rear = s_e - params.length / 2.0;
    let now = seen_at(&inst, &map, ego_lane, 0);
    let persist = seen_at(&inst, &map, ego_lane, PERSIST_STEPS.min(inst.steps()));
    let stays = |index: usize| {
        persist
            .iter()
            .any(|p| p.index == index && p.lane == Some(lane) && p.s > s_e)
    };
    let mut ahead: Vec<&Seen> = now
        .iter()
        .filter(|a| a.lane == Some(lane) && a.s > s_e)
        .collect();
    ahead.sort_by(|a, b| a.s.total_cmp(&b.s));
    let gap_ahead = |a: &Seen| a.s - a.length / 2.0 - front;
    let slow_leader = ahead.first().is_some_and(|a| {
        gap_ahead(a) <= SLOW_LEADER_RANGE
            && a.v <= SLOW_FRACTION * ego_lane.speed_limit
            && a.v <= v_e - SLOW_MARGIN
            && stays(a.index)
    });
    let truck_leader = ahead.iter().take(2).any(|a| {
        a.kind == AgentKind::Truck && gap_ahead(a) <= TRUCK_LEADER_RANGE && stays(a.index)
    });
    let behind = now
        .iter()
        .filter(|a| a.lane == Some(lane) && a.s <= s_e)
        .max_by(|a, b| a.s.total_cmp(&b.s));
    let fast_follower = behind.is_some_and(|a| {
        rear - (a.s + a.length / 2.0) <= FAST_FOLLOWER_RANGE && a.v >= v_e + FAST_MARGIN
    });
    let truck_beside = |l: usize| {
        now.iter().any(|a| {
            a.lane == Some(l)
                && a.kind == AgentKind::Truck
                && a.s + a.length / 2.0 > s_e - TRUCK_ADJACENT_WINDOW
                && a.s - a.length / 2.0 < s_e + TRUCK_ADJACENT_WINDOW
        })
    };
    let dense = |l: usize| {
        let mut in_lane: Vec<&Seen> = now.iter().filter(|a| a.lane == Some(l)).collect();
        in_lane.sort_by(|a, b| a.s.total_cmp(&b.s));
        let counted = in_lane
            .iter()
            .filter(|a| (a.s - s_e).abs() <= DENSE_COUNT_WINDOW)
            .count();
        if counted < DENSE_MIN_VEHICLES {
            return false;
        }
        // Free stretches between consecutive boxes, open at both ends.
        let mut free: Vec<(f64, f64)> = Vec::new();
        let mut last_front = f64::NEG_INFINITY;
        for a in &in_lane {
            free.push((last_front, a.s - a.length / 2.0));
            last_front = last_front.max(a.s + a.length / 2.0);
        }
        free.push((last_front, f64::INFINITY));
        let (lo, hi) = (s_e - DENSE_WINDOW, s_e + DENSE_WINDOW);
        !free
            .iter()
            .any(|&(a, b)| b - a >= DENSE_MAX_GAP && b > lo && a < hi)
    };
    let left = lane + 1 < lane_count;
    let right = lane > 0;
    let mut pois: Vec<String> = inst
        .pois
        .iter()
        .filter(|p| {
            let Some(pl) = map.get(p.lane) else {
                return false;
            };
            let here = pl.to_frenet(&centre).s;
            let ahead = p.s - here;
            (POI_MIN_AHEAD..=POI_MAX_AHEAD).contains(&ahead)
        })
        .map(|p| p.name.clone())
        .collect();
    pois.sort();
    pois.dedup();
    Ok(StartFacts {
        scenario: scenario.name.clone(),
        lane,
        lane_count,
        speed_limit: ego_lane.speed_limit,
        ego_speed: v_e,
        duration: inst.duration,
        slow_leader,
        truck_leader,
        truck_left: left && truck_beside(lane + 1),
        truck_right: right && truck_beside(lane - 1),
        fast_follower,
        dense_left: left && dense(lane + 1),
        dense_right: right && dense(lane - 1),
        pois,
    })
}
