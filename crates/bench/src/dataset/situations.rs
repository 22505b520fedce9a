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
//! | `dense_left` / `dense_right` | the neighbour lane has at least [`DENSE_MIN_VEHICLES`] vehicles within ±[`DENSE_COUNT_WINDOW`], and no acceptable gap opens beside the expert before [`DENSE_MIN_WAIT`] (the ego has to wait) |
//! | `poi:NAME` | a point of interest called NAME lies [`POI_MIN_AHEAD`]–[`POI_MAX_AHEAD`] ahead of the ego's centre |
//!
//!
//! The v3 families' facts:
//!
//! | fact | holds when |
//! |---|---|
//! | `bus_leader` | one of the two nearest vehicles ahead in the ego lane at step 0 is a bus within [`TRUCK_LEADER_RANGE`] that stays in the lane for [`PERSIST_STEPS`] |
//! | `stopped_vehicle` | one of the two nearest vehicles ahead in the ego lane at step 0 is within [`STOPPED_RANGE`], at most [`STOPPED_SPEED`] fast at step 0 and at [`PERSIST_STEPS`] |
//! | `cut_in` | a vehicle outside the ego lane at step 0 enters it within [`CUT_IN_WINDOW`], its rear at most [`CUT_IN_GAP`] ahead of the expert's front when it does |
//! | `hard_braking_leader` | the nearest vehicle ahead in the ego lane at step 0, within [`HARD_BRAKE_RANGE`], loses at least [`HARD_BRAKE_DECEL`] m/s of speed within one second that starts before [`HARD_BRAKE_WINDOW`] |
//! | `lane_drop` | the ego lane ends (it has no successor and merges into a neighbour) [`LANE_DROP_MIN`]–[`LANE_DROP_MAX`] ahead of the ego's centre |
//! | `merging_vehicle` | a neighbour lane ends by merging into the ego lane, and a vehicle in it at step 0 is in the ego lane within [`MERGE_WINDOW`], ahead of the expert's front by at most [`MERGE_GAP`] |
//! | `stop_and_go` | the nearest vehicle ahead in the ego lane at step 0, within [`STOP_GO_RANGE`], slows to at most [`STOP_GO_LOW`] and speeds up again by [`STOP_GO_RECOVER`] at least twice |
//! | `blind_left` / `blind_right` | a vehicle in the neighbour lane has its front between [`BLIND_REACH`] behind the ego's rear bumper and the ego's centre, at step 0 and (relative to the expert) at [`BLIND_PERSIST_STEPS`] |
//! | `tailgater` | the nearest vehicle behind in the ego lane at step 0 is at most [`TAILGATE_HEADWAY`] × the ego's speed behind its rear bumper (and at most [`FAST_FOLLOWER_RANGE`]), at least as fast as the ego less 1 m/s |
//! | `slow_truck_left` / `slow_truck_right` | a truck in the neighbour lane at step 0 between [`SLOW_TRUCK_BEHIND`] behind the ego's centre and [`SLOW_TRUCK_AHEAD`] ahead of its front, at most [`SLOW_FRACTION`] of the limit and [`SLOW_MARGIN`] − 1 m/s slower than the ego |
//!
//! Two more facts look at the whole recording ([`LaneTraffic`]) rather than
//! at step 0:
//!
//! | fact | holds when |
//! |---|---|
//! | `room_here` / `room_left` / `room_right` | [`StartFacts::room`] in the start lane from 0 s, or in the left / right neighbour lane from [`ROOM_AFTER_CHANGE`] (after a lane change) |
//! | `gap_left` / `gap_right` | an acceptable gap ([`LaneTraffic::gap_acceptable`]) in the neighbour lane, beside the expert, has held for [`GAP_HOLD`] by [`GAP_WAIT`] ([`StartFacts::gap_left`]) |
//!
//! **Room to accelerate** in a lane from time `t0` means: the ego's start
//! speed `v0` is at least [`ROOM_HEADROOM`] below the limit, and an ego
//! projected at `v0` until `t0` and then accelerating at [`ROOM_ACCEL`]
//! towards the limit meets, during [`ROOM_SECONDS`], no vehicle in that lane
//! within [`ROOM_RANGE`] ahead of its front bumper (or beside it) that is not
//! faster than the target: that drives slower than the limit less
//! [`ROOM_SPEED_TOLERANCE`] (the compiled schedules' `accelerate` steps end
//! within that tolerance of the limit). Room for the limit implies room for
//! any lower target speed.

use super::DatasetError;
use super::instructions::Need;
use super::lane_traffic::{EgoAt, LaneTraffic};
use super::start::{instantiate, start_lane};
use point_sim::lane_graph::{Lane, LaneGraph};
use point_sim::{AgentKind, DT, Pose, Scenario};
use std::collections::BTreeSet;
use std::sync::Arc;

/// Farthest gap of a slow leader (m).
pub const SLOW_LEADER_RANGE: f64 = 100.0;
/// A slow leader drives at most this fraction of the speed limit.
pub const SLOW_FRACTION: f64 = 0.7;
/// A slow leader drives at least this much slower than the ego (m/s).
pub const SLOW_MARGIN: f64 = 2.5;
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
/// No acceptable gap opens beside the expert in a dense lane before this
/// (s).
pub const DENSE_MIN_WAIT: f64 = 1.5;
/// Half-window in which a dense lane's vehicles are counted (m).
pub const DENSE_COUNT_WINDOW: f64 = 40.0;
/// Vehicles a dense lane has within the counting window.
pub const DENSE_MIN_VEHICLES: usize = 3;
/// Nearest distance of a point of interest ahead (m).
pub const POI_MIN_AHEAD: f64 = 100.0;
/// Farthest distance of a point of interest ahead (m).
pub const POI_MAX_AHEAD: f64 = 750.0;
/// The start speed is at least this far below the limit for room to
/// accelerate (m/s).
pub const ROOM_HEADROOM: f64 = 3.0;
/// Acceleration of the projected ego in the room test (m/s²); the compiled
/// schedules' `accelerate` rate.
pub const ROOM_ACCEL: f64 = point_schedule_dsl::compiler::ACCEL;
/// How long the room test looks (s).
pub const ROOM_SECONDS: f64 = 6.0;
/// How far ahead of the projected ego a slower vehicle blocks (m).
pub const ROOM_RANGE: f64 = 60.0;
/// A vehicle blocks unless it drives at least at the limit less this (m/s).
pub const ROOM_SPEED_TOLERANCE: f64 = 0.5;
/// When the room test starts in a neighbour lane: after a lane change (s).
pub const ROOM_AFTER_CHANGE: f64 = 5.0;
/// An acceptable gap must hold this long before a change starts (s).
pub const GAP_HOLD: f64 = 0.5;
/// Longest wait for an acceptable gap (s): the compiled schedules give a
/// lane change 12 s; it takes about 5 s, and 1 s is margin.
pub const GAP_WAIT: f64 = 6.0;

/// Farthest gap of a stopped vehicle ahead (m).
pub const STOPPED_RANGE: f64 = 250.0;
/// A stopped vehicle is at most this fast (m/s).
pub const STOPPED_SPEED: f64 = 0.1;
/// A cut-in enters the ego lane within this time (s).
pub const CUT_IN_WINDOW: f64 = 8.0;
/// A cut-in's rear is at most this far ahead of the expert's front when it
/// enters the ego lane (m).
pub const CUT_IN_GAP: f64 = 15.0;
/// Farthest gap of a hard-braking leader (m).
pub const HARD_BRAKE_RANGE: f64 = 80.0;
/// Speed a hard-braking leader loses within one second (m/s).
pub const HARD_BRAKE_DECEL: f64 = 4.0;
/// The hard braking starts before this time (s).
pub const HARD_BRAKE_WINDOW: f64 = 6.0;
/// Nearest end of an ending ego lane ahead of the ego's centre (m).
pub const LANE_DROP_MIN: f64 = 60.0;
/// Farthest end of an ending ego lane ahead of the ego's centre (m).
pub const LANE_DROP_MAX: f64 = 600.0;
/// A merging vehicle is in the ego lane within this time (s).
pub const MERGE_WINDOW: f64 = 15.0;
/// ... at most this far ahead of the expert's front (m).
pub const MERGE_GAP: f64 = 60.0;
/// Farthest gap of a stop-and-go leader (m).
pub const STOP_GO_RANGE: f64 = 100.0;
/// A stop-and-go leader slows to at most this (m/s) ...
pub const STOP_GO_LOW: f64 = 4.0;
/// ... and speeds up again by at least this (m/s), twice.
pub const STOP_GO_RECOVER: f64 = 3.0;
/// How far behind the ego's rear bumper a blind-spot vehicle's front may
/// be (m).
pub const BLIND_REACH: f64 = 6.0;
/// A blind-spot vehicle is still there after this many steps (2 s).
pub const BLIND_PERSIST_STEPS: u32 = 20;
/// A tailgater's gap is at most this many seconds at the ego's speed (s).
pub const TAILGATE_HEADWAY: f64 = 0.6;
/// A slow truck in the target lane may be this far behind the ego's centre
/// (its front, m) ...
pub const SLOW_TRUCK_BEHIND: f64 = 5.0;
/// ... or this far ahead of the ego's front (its rear, m).
pub const SLOW_TRUCK_AHEAD: f64 = 50.0;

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
    /// The agent id of the vehicle an overtake would pass: the truck of
    /// `truck_leader`, else the nearest vehicle ahead in the lane within
    /// [`TRUCK_LEADER_RANGE`] that stays in it for [`PERSIST_STEPS`].
    pub leader: Option<u32>,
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
    /// A bus ahead in the lane.
    pub bus_leader: bool,
    /// A stopped vehicle ahead in the lane.
    pub stopped_vehicle: bool,
    /// A vehicle cuts in ahead early in the run.
    pub cut_in: bool,
    /// The leader brakes hard early in the run.
    pub hard_braking_leader: bool,
    /// The lane ends ahead.
    pub lane_drop: bool,
    /// A vehicle merges in from an ending neighbour lane.
    pub merging_vehicle: bool,
    /// A stop-and-go wave ahead.
    pub stop_and_go: bool,
    /// A vehicle in the blind spot on the left.
    pub blind_left: bool,
    /// A vehicle in the blind spot on the right.
    pub blind_right: bool,
    /// A vehicle follows very closely.
    pub tailgater: bool,
    /// A slow truck just ahead in the left lane.
    pub slow_truck_left: bool,
    /// A slow truck just ahead in the right lane.
    pub slow_truck_right: bool,
    /// Names of the points of interest ahead, sorted.
    pub pois: Vec<String>,
    /// The points of interest ahead and their distance from the ego's
    /// centre along their lane (m), sorted by name.
    pub poi_ahead: Vec<(String, f64)>,
    /// Room to accelerate in the start lane from 0 s.
    pub room_here: bool,
    /// Room to accelerate in the left lane after a change.
    pub room_left: bool,
    /// Room to accelerate in the right lane after a change.
    pub room_right: bool,
    /// When an acceptable gap in the left lane has held for [`GAP_HOLD`]
    /// beside the expert (s; `None`: not within the scenario).
    pub gap_left: Option<f64>,
    /// The same for the right lane.
    pub gap_right: Option<f64>,
    /// The recorded traffic around the start lane.
    pub traffic: Arc<LaneTraffic>,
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
            Need::InRightmostLane => self.lane == 0,
            Need::InLeftmostLane => self.lane + 1 == self.lane_count,
            Need::InMiddleLane => self.lane > 0 && self.lane + 1 < self.lane_count,
            Need::RightLaneIsRightmost => self.lane == 1,
            Need::BusLeader => self.bus_leader,
            Need::StoppedVehicle => self.stopped_vehicle,
            Need::CutIn => self.cut_in,
            Need::HardBrakingLeader => self.hard_braking_leader,
            Need::LaneDrop => self.lane_drop,
            Need::MergingVehicle => self.merging_vehicle,
            Need::StopAndGo => self.stop_and_go,
            Need::Tailgater => self.tailgater,
            // On the side of the first change; either side without one.
            Need::BlindSpot => match side {
                Some(Direction::Left) => self.blind_left,
                Some(Direction::Right) => self.blind_right,
                None => self.blind_left || self.blind_right,
            },
            Need::SlowTruckTargetLane => match side {
                Some(Direction::Left) => self.slow_truck_left,
                Some(Direction::Right) => self.slow_truck_right,
                None => self.slow_truck_left || self.slow_truck_right,
            },
        }
    }

    /// Whether `lane` (from the right) has room to accelerate from `t0` (s)
    /// on; see the module documentation.
    pub fn room(&self, lane: usize, t0: f64) -> bool {
        room(&self.traffic, self.ego_speed, lane, t0)
    }

    /// The first time at or after `t0` (s) at which an acceptable gap in
    /// `lane` beside the expert has held for [`GAP_HOLD`]; the time the
    /// hold began.
    pub fn first_gap(&self, lane: usize, t0: f64) -> Option<f64> {
        first_gap(&self.traffic, lane, t0)
    }

    /// The facts as labels, for `metadata.lane_situations`.
    pub fn labels(&self) -> Vec<String> {
        let soon = |g: Option<f64>| g.is_some_and(|t| t <= GAP_WAIT);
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
            (self.room_here, "room_here"),
            (self.room_left, "room_left"),
            (self.room_right, "room_right"),
            (soon(self.gap_left), "gap_left"),
            (soon(self.gap_right), "gap_right"),
            (self.bus_leader, "bus_leader"),
            (self.stopped_vehicle, "stopped_vehicle"),
            (self.cut_in, "cut_in"),
            (self.hard_braking_leader, "hard_braking_leader"),
            (self.lane_drop, "lane_drop"),
            (self.merging_vehicle, "merging_vehicle"),
            (self.stop_and_go, "stop_and_go"),
            (self.blind_left, "blind_left"),
            (self.blind_right, "blind_right"),
            (self.tailgater, "tailgater"),
            (self.slow_truck_left, "slow_truck_left"),
            (self.slow_truck_right, "slow_truck_right"),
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
    let id = start_lane(&inst, &map, lane).ok_or_else(|| DatasetError::BadScenario {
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
    let truck = ahead.iter().take(2).find(|a| {
        a.kind == AgentKind::Truck && gap_ahead(a) <= TRUCK_LEADER_RANGE && stays(a.index)
    });
    let nearest = ahead
        .first()
        .filter(|a| a.kind.is_vehicle() && gap_ahead(a) <= TRUCK_LEADER_RANGE && stays(a.index));
    let leader = truck.or(nearest).map(|a| inst.agents[a.index].id);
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
    let bus_leader = ahead
        .iter()
        .take(2)
        .any(|a| a.kind == AgentKind::Bus && gap_ahead(a) <= TRUCK_LEADER_RANGE && stays(a.index));
    let stopped_vehicle = ahead.iter().take(2).any(|a| {
        gap_ahead(a) <= STOPPED_RANGE
            && a.v <= STOPPED_SPEED
            && persist
                .iter()
                .any(|p| p.index == a.index && p.lane == Some(lane) && p.v <= STOPPED_SPEED)
    });
    let vehicle_ahead = ahead.first().copied().copied();
    let hard_braking_leader = vehicle_ahead
        .is_some_and(|a| gap_ahead(&a) <= HARD_BRAKE_RANGE && hard_braking(&inst, a.index));
    let stop_and_go = vehicle_ahead
        .is_some_and(|a| gap_ahead(&a) <= STOP_GO_RANGE && stop_go_waves(&inst, a.index) >= 2);
    let tailgater = behind.is_some_and(|a| {
        let gap = rear - (a.s + a.length / 2.0);
        v_e > 0.0 && gap <= (TAILGATE_HEADWAY * v_e).min(FAST_FOLLOWER_RANGE) && a.v >= v_e - 1.0
    });
    // Where the expert's centre is along the ego lane at a step.
    let expert_s = |k: u32| -> Option<f64> {
        let e = inst.expert.as_ref()?.get(k as usize)?;
        Some(
            ego_lane
                .to_frenet(&e.pose.advanced(params.rear_axle_to_center))
                .s,
        )
    };
    let entering = |from: &dyn Fn(&Seen) -> bool, window: f64, max_gap: f64| -> bool {
        let starters: Vec<usize> = now.iter().filter(|a| from(a)).map(|a| a.index).collect();
        if starters.is_empty() {
            return false;
        }
        let mut entered: Vec<usize> = Vec::new();
        let last = ((window / DT).round() as u32).min(inst.steps());
        for k in 1..=last {
            let Some(se) = expert_s(k) else { break };
            for a in seen_at(&inst, &map, ego_lane, k) {
                if a.lane == Some(lane)
                    && starters.contains(&a.index)
                    && !entered.contains(&a.index)
                {
                    entered.push(a.index);
                    let gap = a.s - a.length / 2.0 - (se + params.length / 2.0);
                    if (0.0..=max_gap).contains(&gap) {
                        return true;
                    }
                }
            }
        }
        false
    };
    let cut_in = entering(
        &|a: &Seen| a.lane != Some(lane) && a.lane.is_some(),
        CUT_IN_WINDOW,
        CUT_IN_GAP,
    );
    let feeder = map
        .lanes()
        .iter()
        .find(|l| l.merges_into == Some(id) && l.successors.is_empty())
        .map(|l| map.lane_index(l.id));
    let merging_vehicle =
        feeder.is_some_and(|f| entering(&|a: &Seen| a.lane == Some(f), MERGE_WINDOW, MERGE_GAP));
    let lane_drop = map
        .lane_end(id)
        .is_some_and(|(end, _)| (LANE_DROP_MIN..=LANE_DROP_MAX).contains(&(end - s_e)));
    let later = seen_at(&inst, &map, ego_lane, BLIND_PERSIST_STEPS.min(inst.steps()));
    let se_later = expert_s(BLIND_PERSIST_STEPS.min(inst.steps())).unwrap_or(s_e);
    let in_blind = |a: &Seen, centre: f64| {
        let f = a.s + a.length / 2.0;
        f >= centre - params.length / 2.0 - BLIND_REACH && f <= centre
    };
    let blind = |l: usize| {
        now.iter().any(|a| {
            a.lane == Some(l)
                && in_blind(a, s_e)
                && later
                    .iter()
                    .any(|b| b.index == a.index && b.lane == Some(l) && in_blind(b, se_later))
        })
    };
    let slow_truck = |l: usize| {
        now.iter().any(|a| {
            a.lane == Some(l)
                && a.kind == AgentKind::Truck
                && a.s + a.length / 2.0 >= s_e - SLOW_TRUCK_BEHIND
                && a.s - a.length / 2.0 <= front + SLOW_TRUCK_AHEAD
                && a.v <= SLOW_FRACTION * ego_lane.speed_limit
                && a.v <= v_e - (SLOW_MARGIN - 1.0)
        })
    };
    let traffic = LaneTraffic::extract(scenario, lane)?;
    let dense = |l: usize| {
        let counted = now
            .iter()
            .filter(|a| a.lane == Some(l) && (a.s - s_e).abs() <= DENSE_COUNT_WINDOW)
            .count();
        counted >= DENSE_MIN_VEHICLES
            && first_gap(&traffic, l, 0.0).is_none_or(|t| t >= DENSE_MIN_WAIT)
    };
    let left = lane + 1 < lane_count;
    let right = lane > 0;
    let mut poi_ahead: Vec<(String, f64)> = inst
        .pois
        .iter()
        .filter_map(|p| {
            let pl = map.get(p.lane)?;
            let ahead = p.s - pl.to_frenet(&centre).s;
            (POI_MIN_AHEAD..=POI_MAX_AHEAD)
                .contains(&ahead)
                .then(|| (p.name.clone(), ahead))
        })
        .collect();
    poi_ahead.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    poi_ahead.dedup_by(|a, b| a.0 == b.0);
    let pois: Vec<String> = poi_ahead.iter().map(|p| p.0.clone()).collect();
    Ok(StartFacts {
        scenario: scenario.name.clone(),
        lane,
        lane_count,
        speed_limit: ego_lane.speed_limit,
        ego_speed: v_e,
        duration: inst.duration,
        leader,
        slow_leader,
        truck_leader,
        truck_left: left && truck_beside(lane + 1),
        truck_right: right && truck_beside(lane - 1),
        fast_follower,
        bus_leader,
        stopped_vehicle,
        cut_in,
        hard_braking_leader,
        lane_drop,
        merging_vehicle,
        stop_and_go,
        blind_left: left && blind(lane + 1),
        blind_right: right && blind(lane - 1),
        tailgater,
        slow_truck_left: left && slow_truck(lane + 1),
        slow_truck_right: right && slow_truck(lane - 1),
        dense_left: left && dense(lane + 1),
        dense_right: right && dense(lane - 1),
        pois,
        poi_ahead,
        room_here: room(&traffic, v_e, lane, 0.0),
        room_left: left && room(&traffic, v_e, lane + 1, ROOM_AFTER_CHANGE),
        room_right: right && room(&traffic, v_e, lane - 1, ROOM_AFTER_CHANGE),
        gap_left: if left {
            first_gap(&traffic, lane + 1, 0.0)
        } else {
            None
        },
        gap_right: if right {
            first_gap(&traffic, lane - 1, 0.0)
        } else {
            None
        },
        traffic,
    })
}

/// Whether agent `index` loses [`HARD_BRAKE_DECEL`] m/s of speed within one
/// second starting before [`HARD_BRAKE_WINDOW`].
fn hard_braking(scenario: &Scenario, index: usize) -> bool {
    let Some(a) = scenario.agents.get(index) else {
        return false;
    };
    let second = (1.0 / DT).round() as u32;
    let last = (HARD_BRAKE_WINDOW / DT).round() as u32;
    (0..last).any(|k| match (a.recording.at(k), a.recording.at(k + second)) {
        (Some(x), Some(y)) => x.v - y.v >= HARD_BRAKE_DECEL,
        _ => false,
    })
}

/// How many times agent `index` slows to [`STOP_GO_LOW`] and then speeds up
/// by [`STOP_GO_RECOVER`] from its lowest speed since.
fn stop_go_waves(scenario: &Scenario, index: usize) -> usize {
    let Some(a) = scenario.agents.get(index) else {
        return 0;
    };
    let mut waves = 0;
    let mut low: Option<f64> = None;
    for st in &a.recording.states {
        match low {
            None if st.v <= STOP_GO_LOW => low = Some(st.v),
            Some(m) if st.v < m => low = Some(st.v),
            Some(m) if st.v >= m + STOP_GO_RECOVER => {
                waves += 1;
                low = None;
            }
            _ => {}
        }
    }
    waves
}

/// Room to accelerate in `lane` from `t0` for an ego starting at `v0`
/// (module documentation).
pub fn room(traffic: &LaneTraffic, v0: f64, lane: usize, t0: f64) -> bool {
    let limit = traffic.speed_limit;
    if lane >= traffic.lane_count || v0 > limit - ROOM_HEADROOM || traffic.is_empty() {
        return false;
    }
    let Some(&(s0, _)) = traffic.expert.first() else {
        return false;
    };
    let k0 = (t0 / DT).round() as usize;
    let window = (ROOM_SECONDS / DT).round() as usize;
    let half = traffic.ego_length / 2.0;
    // Time to reach the limit from v0 at ROOM_ACCEL, and the distance then.
    let t_up = (limit - v0) / ROOM_ACCEL;
    for k in k0..=(k0 + window).min(traffic.len() - 1) {
        let t = (k - k0) as f64 * DT;
        let ds = if t <= t_up {
            v0 * t + 0.5 * ROOM_ACCEL * t * t
        } else {
            v0 * t_up + 0.5 * ROOM_ACCEL * t_up * t_up + limit * (t - t_up)
        };
        let s = s0 + v0 * k0 as f64 * DT + ds;
        let blocked = traffic.at(k).iter().any(|o| {
            o.occupies(lane)
                && f64::from(o.front) > s - half
                && f64::from(o.rear) - (s + half) <= ROOM_RANGE
                && f64::from(o.v) < limit - ROOM_SPEED_TOLERANCE
        });
        if blocked {
            return false;
        }
    }
    true
}

/// The first time at or after `t0` at which an acceptable gap in `lane`
/// beside the expert has held for [`GAP_HOLD`]: the time (s from the
/// start) the hold began.
pub fn first_gap(traffic: &LaneTraffic, lane: usize, t0: f64) -> Option<f64> {
    let k0 = (t0 / DT).round() as usize;
    let need = (GAP_HOLD / DT).round() as usize;
    let none = BTreeSet::new();
    let mut run = 0usize;
    for k in k0..traffic.len() {
        let (s, v) = traffic.expert[k];
        if traffic.gap_acceptable(k, traffic.lane, lane, EgoAt { s, v }, &none) {
            run += 1;
            if run > need {
                return Some((k - need) as f64 * DT);
            }
        } else {
            run = 0;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::lane_traffic::Occupant;

    /// One lane, limit 20 m/s, ego centre at 0; a 5 m car whose centre is
    /// at `s0 + v t`.
    fn traffic(s0: f64, v: f64) -> LaneTraffic {
        let steps = 201;
        LaneTraffic {
            lane: 0,
            lane_count: 1,
            speed_limit: 20.0,
            ego_length: 5.0,
            expert: vec![(0.0, 14.0); steps],
            steps: (0..steps)
                .map(|k| {
                    let s = s0 + v * k as f64 * DT;
                    vec![Occupant {
                        agent: 0,
                        lane_lo: 0,
                        lane_hi: 0,
                        rear: (s - 2.5) as f32,
                        front: (s + 2.5) as f32,
                        v: v as f32,
                    }]
                })
                .collect(),
        }
    }

    #[test]
    fn room_to_accelerate_by_hand() {
        // The projected ego goes from 14 m/s to the limit in 4 s (68 m),
        // then 2 s at 20 m/s: 108 m in 6 s.
        // A car 50 m ahead (bumper gap 45 m) at 15 m/s is slower than the
        // limit less 0.5 m/s, within 60 m: no room.
        assert!(!room(&traffic(50.0, 15.0), 14.0, 0, 0.0));
        // One at 19.5 m/s does not block, however close.
        assert!(room(&traffic(50.0, 19.5), 14.0, 0, 0.0));
        // One 90 m ahead at 18 m/s: at 6 s it is at 198 m, the ego at 108 m,
        // a bumper gap of 85 m: room.
        assert!(room(&traffic(90.0, 18.0), 14.0, 0, 0.0));
        // ... but only 16 m/s: at 6 s it is at 186 m; a gap of 73 m. Still
        // room; at 12 m/s the gap shrinks to 49 m: none.
        assert!(room(&traffic(90.0, 16.0), 14.0, 0, 0.0));
        assert!(!room(&traffic(90.0, 12.0), 14.0, 0, 0.0));
        // Starting 2 m/s below the limit leaves no room at all.
        assert!(!room(&traffic(500.0, 20.0), 18.0, 0, 0.0));
        // No such lane.
        assert!(!room(&traffic(500.0, 20.0), 14.0, 1, 0.0));
    }

    #[test]
    fn first_gap_waits_for_the_car_alongside_to_drop_back() {
        // A car beside the ego (lane 1 of 2) that falls back at 5 m/s
        // relative: the rear gap reaches 10 m when its front is 12.5 m
        // behind the ego's centre (centre at -15 m), i.e. after 3 s; held
        // 0.5 s from there.
        let mut t = traffic(0.0, 9.0);
        t.lane_count = 2;
        for (k, row) in t.steps.iter_mut().enumerate() {
            t.expert[k] = (14.0 * k as f64 * DT, 14.0);
            for o in row.iter_mut() {
                o.lane_lo = 1;
                o.lane_hi = 1;
            }
        }
        let g = first_gap(&t, 1, 0.0).unwrap();
        assert!((g - 3.0).abs() < 0.11, "{g}");
        assert!(first_gap(&t, 1, 5.0).is_some_and(|x| (x - 5.0).abs() < 1e-9));
    }
}
