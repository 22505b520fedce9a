//! The closed-loop simulator: `step(command)` advances ego and traffic by
//! one 0.1 s tick, deterministically, and keeps the history the metrics need.
//!
//! Order within a tick: every agent moves first, reacting to the ego's and the
//! other agents' states at the *start* of the tick (so agent order cannot
//! change the result); then the ego integrates the command.

use crate::agent::{AgentPolicy, AgentSpec, AgentState, TrackedAgent};
use crate::ego::{EgoCommand, EgoState, KinematicBicycle, VehicleParams};
use crate::geometry::{Pose, wrap_angle};
use crate::idm::IdmParams;
use crate::lane_graph::LaneGraph;
use crate::scenario::{DT, Scenario, ScenarioError};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How traffic is driven, overriding or keeping the per-agent policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrafficMode {
    /// Each agent follows the policy in the scenario file.
    #[default]
    AsRecorded,
    /// Every agent replays its log (nuPlan CLS-NR).
    NonReactive,
    /// Every vehicle (car or truck) is driven by IDM from its first state,
    /// as in nuPlan CLS-R (parked ones included); static objects and
    /// vulnerable road users replay.
    Reactive,
}

/// The world as seen after a tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Step index (0 at the start).
    pub step: u32,
    /// Simulation time (s).
    pub time: f64,
    /// Ego state.
    pub ego: EgoState,
    /// Agents present at this step, in scenario order.
    pub agents: Vec<TrackedAgent>,
}

/// Everything that happened in a run, one entry per step including step 0.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// Time step (s).
    pub dt: f64,
    /// Ego vehicle parameters.
    pub vehicle: VehicleParams,
    /// Observations, one per step.
    pub observations: Vec<Observation>,
    /// Commands applied, `commands[k]` taking step k to k + 1.
    pub commands: Vec<EgoCommand>,
}

#[derive(Debug, Clone, Copy)]
enum Motion {
    /// Waiting for its recording to start.
    Absent,
    /// Replaying its recording.
    Replay,
    /// Lane-following with IDM; `lane` is the lane's position in
    /// [`LaneGraph::lanes`].
    Idm { lane: usize, s: f64, d: f64 },
    /// Gone: its log ended or it drove off the end of the map.
    Exited,
}

#[derive(Debug, Clone)]
struct AgentRuntime {
    spec_index: usize,
    policy: AgentPolicy,
    idm: IdmParams,
    half_length: f64,
    state: AgentState,
    motion: Motion,
}

/// Something that can lead an IDM agent: its centre's arc length on a lane,
/// half its length and its speed along the lane.
#[derive(Debug, Clone, Copy)]
struct Occupant {
    s: f64,
    half_length: f64,
    v: f64,
    /// Whether it replays its log (then the logs of those behind it were
    /// recorded against it, and they need not react to it).
    logged: bool,
}

/// Where a replaying agent is: its lane's position in the map and its
/// Frenet coordinates on that lane.
#[derive(Debug, Clone, Copy)]
struct ReplayAt {
    lane: usize,
    s: f64,
    d: f64,
    heading_error: f64,
}

/// The nearest object ahead of an agent: bumper-to-bumper gap, speed along
/// the lane, and whether it replays its log.
#[derive(Debug, Clone, Copy)]
struct Leader {
    gap: f64,
    v: f64,
    logged: bool,
}

/// The simulator.
#[derive(Debug, Clone)]
pub struct Simulation {
    map: Arc<LaneGraph>,
    scenario: Arc<Scenario>,
    model: KinematicBicycle,
    step: u32,
    ego: EgoState,
    agents: Vec<AgentRuntime>,
    history: History,
    /// Per lane (by position in the map), the first successor's position.
    first_successor: Vec<Option<usize>>,
    /// Per lane (by position), the occupants sorted by `s`; reused between
    /// ticks so stepping does not allocate a map per tick.
    occupancy: Vec<Vec<Occupant>>,
    /// Per agent, where a replaying agent's centre is this tick, from the
    /// occupancy pass; reused between ticks.
    replay_at: Vec<Option<ReplayAt>>,
    /// Every agent that stopped replaying its log, in order.
    handovers: Vec<Handover>,
    /// Whether the ego has reached the end of the map ([`MAP_END_MARGIN`]).
    at_map_end: bool,
}

/// An agent that stopped replaying its log: a `LogThenIdm` agent handing
/// over to IDM, or a replayed agent leaving when its log ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Handover {
    /// The agent's id.
    pub agent: u32,
    /// The first step it is not replayed.
    pub step: u32,
    /// What happened.
    pub kind: HandoverKind,
}

/// How an agent stopped replaying.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandoverKind {
    /// Its log ended and IDM drives on.
    LogEnd,
    /// IDM took over before the log ended, because what is really ahead
    /// (the ego, or an agent already under IDM) differs from the log's world.
    Early,
    /// Its log ended and it left (log replay, or no lane to follow).
    Exit,
}

/// The run ends when the ego's front bumper comes this close to the end of
/// a lane that neither continues nor merges into a neighbour: the edge of
/// the map (m). Recorded maps are 100-200 m long, so a run often meets it
/// before its horizon.
pub const MAP_END_MARGIN: f64 = 5.0;

/// Lateral offset relaxation time constant for IDM agents (s).
const LATERAL_RELAX: f64 = 2.0;
/// How far IDM agents look for a leader along successors (m).
const LEADER_LOOKAHEAD: f64 = 150.0;
/// How far from a centerline an agent may be to be put on that lane (m).
const SNAP_DISTANCE: f64 = 3.0;
/// A `LogThenIdm` agent hands over to IDM before its log ends when the
/// object ahead of it does not replay a log (the ego, or an agent already
/// under IDM) and IDM, reacting to that object, would accelerate at least
/// this much less than the log does (m/s²): its log was recorded against a
/// different world ahead and would drive it into what is really there.
pub const HANDOVER_MARGIN: f64 = 0.3;
/// A replaying `LogThenIdm` agent whose log moves it towards a neighbour
/// lane (lateral speed above [`CHANGE_LATERAL_SPEED`]) abandons that lane
/// change, and hands over to IDM in the lane it is still in, when the
/// nearest object behind it in the neighbour lane does not replay a log and
/// would have to brake harder than this under IDM (m/s²): MOBIL's safety
/// criterion with the dataset traffic model's b_safe.
pub const CUT_IN_SAFE_DECEL: f64 = 3.0;
/// Lateral speed over the lane above which a replaying agent counts as
/// changing lanes (m/s).
pub const CHANGE_LATERAL_SPEED: f64 = 0.2;
/// An IDM agent in a lane that ends (a lane with `merges_into`) looks for a
/// gap in the lane it merges into once it is this close to the end (m); the
/// end itself is a standstill obstacle it stops at when no gap comes.
pub const MERGE_ZONE: f64 = 250.0;
/// Hardest braking a merge may ask of the merging agent behind its new
/// leader, and of its new follower (IDM with nuPlan's agent defaults), as
/// MOBIL's b_safe (m/s², positive): [`CUT_IN_SAFE_DECEL`].
pub const MERGE_SAFE_DECEL: f64 = CUT_IN_SAFE_DECEL;

impl Simulation {
    /// Starts a run of `scenario` on `map` (built from the scenario; shared
    /// between runs). The scenario should have passed
    /// [`Scenario::validate`]; agents without recorded states never appear.
    pub fn new(scenario: Arc<Scenario>, map: Arc<LaneGraph>, mode: TrafficMode) -> Self {
        let agents = scenario
            .agents
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let policy = match (mode, a.kind) {
                    (TrafficMode::AsRecorded, _) => a.policy,
                    (TrafficMode::NonReactive, _) => AgentPolicy::LogReplay,
                    (TrafficMode::Reactive, k) if k.is_vehicle() => AgentPolicy::Idm,
                    (TrafficMode::Reactive, _) => AgentPolicy::LogReplay,
                };
                AgentRuntime {
                    spec_index: i,
                    policy,
                    idm: a.idm.unwrap_or_default(),
                    half_length: a.length / 2.0,
                    state: a.recording.states.first().copied().unwrap_or(AgentState {
                        pose: Pose::new(0.0, 0.0, 0.0),
                        v: 0.0,
                    }),
                    motion: Motion::Absent,
                }
            })
            .collect();
        let first_successor = map
            .lanes()
            .iter()
            .map(|l| l.successors.first().and_then(|&n| map.position(n)))
            .collect();
        let occupancy = vec![Vec::new(); map.lanes().len()];
        let replay_at = vec![None; scenario.agents.len()];
        let mut sim = Self {
            model: KinematicBicycle::new(scenario.ego.vehicle),
            ego: scenario.ego.initial,
            history: History {
                dt: DT,
                vehicle: scenario.ego.vehicle,
                observations: vec![],
                commands: vec![],
            },
            map,
            scenario,
            step: 0,
            agents,
            first_successor,
            occupancy,
            replay_at,
            handovers: Vec::new(),
            at_map_end: false,
        };
        sim.activate_agents();
        let obs = sim.observation();
        sim.history.observations.push(obs);
        sim
    }

    /// Validates a scenario, builds its map and starts a run of it.
    pub fn from_scenario(scenario: Scenario, mode: TrafficMode) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        let map = Arc::new(scenario.build_map()?);
        Ok(Self::new(Arc::new(scenario), map, mode))
    }

    /// The map.
    pub fn map(&self) -> &Arc<LaneGraph> {
        &self.map
    }

    /// The scenario.
    pub fn scenario(&self) -> &Arc<Scenario> {
        &self.scenario
    }

    /// Current step index.
    pub fn step_index(&self) -> u32 {
        self.step
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.step as f64 * DT
    }

    /// Whether the run is over: the scenario's horizon has been reached, or
    /// the ego has reached the end of the map ([`Simulation::at_map_end`]).
    pub fn is_done(&self) -> bool {
        self.step >= self.scenario.steps() || self.at_map_end
    }

    /// Whether the ego's front bumper is within [`MAP_END_MARGIN`] of the
    /// end of a lane without successors that does not merge into a
    /// neighbour: the map ends there, and so does the run.
    pub fn at_map_end(&self) -> bool {
        self.at_map_end
    }

    /// The agents that stopped replaying their logs so far, in order.
    pub fn handovers(&self) -> &[Handover] {
        &self.handovers
    }

    fn ego_at_map_end(&self) -> bool {
        let Some(hit) = self.map.lane_at(&self.ego.pose) else {
            return false;
        };
        let lane = self.map.lane(hit.lane);
        if !lane.successors.is_empty() || lane.merges_into.is_some() {
            return false;
        }
        let v = &self.scenario.ego.vehicle;
        let front = hit.frenet.s + v.rear_axle_to_center + v.length / 2.0;
        front >= lane.length() - MAP_END_MARGIN
    }

    /// Current ego state.
    pub fn ego(&self) -> &EgoState {
        &self.ego
    }

    /// The ego's kinematic model.
    pub fn ego_model(&self) -> &KinematicBicycle {
        &self.model
    }

    /// The latest observation.
    pub fn latest(&self) -> &Observation {
        self.history
            .observations
            .last()
            .expect("the history always holds step 0")
    }

    /// The history so far.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// Consumes the simulator, returning its history.
    pub fn into_history(self) -> History {
        self.history
    }

    /// Advances the world by one tick under `cmd`; returns the new
    /// observation. Non-finite command components are replaced by 0.
    pub fn step(&mut self, cmd: EgoCommand) -> &Observation {
        let cmd = EgoCommand {
            accel: if cmd.accel.is_finite() {
                cmd.accel
            } else {
                0.0
            },
            steer_rate: if cmd.steer_rate.is_finite() {
                cmd.steer_rate
            } else {
                0.0
            },
        };
        self.advance_agents();
        self.ego = self.model.step(&self.ego, &cmd, DT);
        self.step += 1;
        self.at_map_end = self.ego_at_map_end();
        self.activate_agents();
        self.history.commands.push(cmd);
        let obs = self.observation();
        self.history.observations.push(obs);
        self.latest()
    }

    fn spec(&self, a: &AgentRuntime) -> &AgentSpec {
        &self.scenario.agents[a.spec_index]
    }

    /// Brings agents whose recording starts at the current step into the
    /// world, and puts IDM agents that were off the lanes onto a lane as
    /// soon as their recording reaches one. Log ends are handled where the
    /// agents move, in [`Simulation::advance_agents`].
    fn activate_agents(&mut self) {
        let step = self.step;
        for i in 0..self.agents.len() {
            let a = &self.agents[i];
            let next = match (a.policy, a.motion) {
                (_, Motion::Exited | Motion::Idm { .. }) => continue,
                (AgentPolicy::Idm, Motion::Absent | Motion::Replay) => {
                    let recorded = self.scenario.agents[a.spec_index].recording.at(step);
                    let Some(&st) = recorded else { continue };
                    self.agents[i].state = st;
                    // Off the lanes there is nothing to follow: replay.
                    self.idm_motion_from(&st).unwrap_or(Motion::Replay)
                }
                (_, Motion::Absent) => {
                    let recorded = self.scenario.agents[a.spec_index].recording.at(step);
                    let Some(&st) = recorded else { continue };
                    self.agents[i].state = st;
                    Motion::Replay
                }
                (_, Motion::Replay) => continue,
            };
            self.agents[i].motion = next;
        }
    }

    /// Puts a state on the lane it drives along: the nearest lane within
    /// [`SNAP_DISTANCE`] whose direction agrees with the heading (within
    /// 90°). `None` when there is none.
    fn idm_motion_from(&self, st: &AgentState) -> Option<Motion> {
        let hit = self.map.nearest_lane(&st.pose, SNAP_DISTANCE)?;
        if hit.frenet.heading_error.abs() > std::f64::consts::FRAC_PI_2 {
            return None;
        }
        Some(Motion::Idm {
            lane: self.map.position(hit.lane)?,
            s: hit.frenet.s,
            d: hit.frenet.d,
        })
    }

    /// Fills `occ` (per lane position) with every object that can lead an
    /// IDM agent, sorted per lane by `s`, and `replay_at` (per agent) with
    /// where each replaying agent is.
    fn fill_occupancy(&self, occ: &mut [Vec<Occupant>], replay_at: &mut [Option<ReplayAt>]) {
        for list in occ.iter_mut() {
            list.clear();
        }
        for (a, at) in self.agents.iter().zip(replay_at.iter_mut()) {
            *at = None;
            match a.motion {
                Motion::Idm { lane, s, .. } => {
                    occ[lane].push(Occupant {
                        s,
                        half_length: a.half_length,
                        v: a.state.v,
                        logged: false,
                    });
                }
                Motion::Replay => {
                    if let Some(hit) = self.map.lane_at(&a.state.pose)
                        && let Some(lane) = self.map.position(hit.lane)
                    {
                        occ[lane].push(Occupant {
                            s: hit.frenet.s,
                            half_length: a.half_length,
                            v: a.state.v * hit.frenet.heading_error.cos(),
                            logged: true,
                        });
                        *at = Some(ReplayAt {
                            lane,
                            s: hit.frenet.s,
                            d: hit.frenet.d,
                            heading_error: hit.frenet.heading_error,
                        });
                    }
                }
                Motion::Absent | Motion::Exited => {}
            }
        }
        // The ego counts in every lane its box centre or front corners are in.
        let params = &self.scenario.ego.vehicle;
        let ego_box = self.ego.bounding_box(params);
        let corners = ego_box.corners();
        let mut ego_lanes: [Option<usize>; 6] = [None; 6];
        let mut n = 0;
        for p in [ego_box.center.position(), corners[0], corners[3]] {
            for hit in self.map.lanes_at(p) {
                let Some(lane) = self.map.position(hit.lane) else {
                    continue;
                };
                if n < ego_lanes.len() && !ego_lanes[..n].contains(&Some(lane)) {
                    ego_lanes[n] = Some(lane);
                    n += 1;
                }
            }
        }
        for lane in ego_lanes[..n].iter().flatten() {
            let f = self.map.lanes()[*lane].to_frenet(&ego_box.center);
            occ[*lane].push(Occupant {
                s: f.s,
                half_length: params.length / 2.0,
                v: self.ego.v * f.heading_error.cos(),
                logged: false,
            });
        }
        for list in occ.iter_mut() {
            if list.len() > 1 {
                list.sort_by(|a, b| a.s.total_cmp(&b.s));
            }
        }
    }

    /// The nearest object ahead of (lane, s) within the lookahead,
    /// following first successors.
    fn leader(&self, occ: &[Vec<Occupant>], lane: usize, s: f64, half_len: f64) -> Option<Leader> {
        let mut offset = 0.0;
        let mut cur = lane;
        for _ in 0..8 {
            let list = &occ[cur];
            let k = list.partition_point(|o| o.s + offset <= s + 1e-6);
            if let Some(o) = list.get(k) {
                return Some(Leader {
                    gap: o.s + offset - s - o.half_length - half_len,
                    v: o.v,
                    logged: o.logged,
                });
            }
            offset += self.map.lanes()[cur].length();
            if offset - s > LEADER_LOOKAHEAD {
                return None;
            }
            cur = self.first_successor[cur]?;
        }
        None
    }

    /// The lane an IDM agent at (lane, s) merges into before its lane
    /// ends, when it is within [`MERGE_ZONE`] of the end and the merge is
    /// safe (MOBIL's criterion): its (lane, s, d) there.
    fn merge_target(
        &self,
        occ: &[Vec<Occupant>],
        a: &AgentRuntime,
        lane: usize,
        s: f64,
    ) -> Option<(usize, f64, f64)> {
        let here = &self.map.lanes()[lane];
        let (end, target) = self.map.lane_end(here.id)?;
        if end - s > MERGE_ZONE {
            return None;
        }
        let t = self.map.position(target)?;
        let f = self.map.lanes()[t].to_frenet(&a.state.pose);
        let v = a.state.v;
        let v0 = a
            .idm
            .target_speed
            .unwrap_or(self.map.lanes()[t].speed_limit);
        if let Some(lead) = self.leader(occ, t, f.s, a.half_length)
            && (lead.gap < 2.0 + 0.3 * v
                || a.idm.accel(v, v0, Some((lead.gap, lead.v))) < -MERGE_SAFE_DECEL)
        {
            return None;
        }
        let list = &occ[t];
        let k = list.partition_point(|o| o.s < f.s);
        if let Some(follower) = k.checked_sub(1).map(|j| list[j]) {
            let gap = f.s - follower.s - follower.half_length - a.half_length;
            let limit = self.map.lanes()[t].speed_limit;
            if gap < 2.0 + 0.5 * follower.v
                || IdmParams::NUPLAN_AGENT.accel(follower.v, limit, Some((gap, v)))
                    < -MERGE_SAFE_DECEL
            {
                return None;
            }
        }
        Some((t, f.s, f.d))
    }

    /// One IDM tick of agent `a` from (lane, s, d). In a lane that ends it
    /// merges into the lane named by `merges_into` when a safe gap comes
    /// ([`Simulation::merge_target`]), and otherwise treats the lane's end
    /// as a standstill obstacle.
    fn idm_step(
        &self,
        occ: &[Vec<Occupant>],
        a: &AgentRuntime,
        (lane, s, d): (usize, f64, f64),
    ) -> (AgentState, Motion) {
        let (lane, s, d) = self.merge_target(occ, a, lane, s).unwrap_or((lane, s, d));
        let lanes = self.map.lanes();
        let v0 = a.idm.target_speed.unwrap_or(lanes[lane].speed_limit);
        let mut leader = self
            .leader(occ, lane, s, a.half_length)
            .map(|l| (l.gap, l.v));
        if let Some((end, _)) = self.map.lane_end(lanes[lane].id) {
            let gap = end - s - a.half_length;
            if leader.is_none_or(|(g, _)| gap < g) {
                leader = Some((gap, 0.0));
            }
        }
        let acc = a.idm.accel(a.state.v, v0, leader);
        let v = (a.state.v + acc * DT).max(0.0);
        let mut s = s + 0.5 * (a.state.v + v) * DT;
        let d = d * (-DT / LATERAL_RELAX).exp();
        let mut lane = lane;
        let mut exited = false;
        loop {
            let len = lanes[lane].length();
            if s <= len {
                break;
            }
            match self.first_successor[lane] {
                Some(n) => {
                    s -= len;
                    lane = n;
                }
                None => {
                    // Gone once the whole box is past the end of the map.
                    exited = s > len + 2.0 * a.half_length;
                    break;
                }
            }
        }
        let line = &lanes[lane].centerline;
        let pose = line.pose_at(s);
        let p = pose.position() + pose.left() * d;
        let st = AgentState {
            pose: Pose::new(p.x, p.y, pose.heading),
            v,
        };
        if exited {
            (st, Motion::Exited)
        } else {
            (st, Motion::Idm { lane, s, d })
        }
    }

    /// Whether the replaying `LogThenIdm` agent `a`, at `at` this tick and
    /// at `next` in its log, should hand over to IDM now, in the lane it is
    /// in: see [`HANDOVER_MARGIN`] and [`CUT_IN_SAFE_DECEL`].
    fn hands_over_early(
        &self,
        occ: &[Vec<Occupant>],
        a: &AgentRuntime,
        at: ReplayAt,
        next: &AgentState,
    ) -> bool {
        at.heading_error.abs() < std::f64::consts::FRAC_PI_2
            && (self.cuts_in(occ, a, at) || self.runs_into_leader(occ, a, at, next))
    }

    /// Whether IDM, reacting to a leader that does not replay a log, would
    /// accelerate [`HANDOVER_MARGIN`] less than the log does.
    fn runs_into_leader(
        &self,
        occ: &[Vec<Occupant>],
        a: &AgentRuntime,
        at: ReplayAt,
        next: &AgentState,
    ) -> bool {
        let Some(lead) = self.leader(occ, at.lane, at.s, a.half_length) else {
            return false;
        };
        if lead.logged {
            return false;
        }
        let v0 = a
            .idm
            .target_speed
            .unwrap_or(self.map.lanes()[at.lane].speed_limit);
        let reacting = a.idm.accel(a.state.v, v0, Some((lead.gap, lead.v)));
        let logged = (next.v - a.state.v) / DT;
        reacting < logged - HANDOVER_MARGIN
    }

    /// Whether the log moves the agent into a neighbour lane in front of
    /// an object that does not replay a log and would have to brake harder
    /// than [`CUT_IN_SAFE_DECEL`] (IDM with nuPlan's agent defaults).
    fn cuts_in(&self, occ: &[Vec<Occupant>], a: &AgentRuntime, at: ReplayAt) -> bool {
        let lateral = a.state.v * at.heading_error.sin();
        let lane = &self.map.lanes()[at.lane];
        let side = if lateral > CHANGE_LATERAL_SPEED {
            lane.left
        } else if lateral < -CHANGE_LATERAL_SPEED {
            lane.right
        } else {
            None
        };
        let Some(nb) = side.and_then(|id| self.map.position(id)) else {
            return false;
        };
        let neighbour = &self.map.lanes()[nb];
        let f = neighbour.to_frenet(&a.state.pose);
        let list = &occ[nb];
        let k = list.partition_point(|o| o.s < f.s);
        let Some(follower) = k.checked_sub(1).map(|j| list[j]) else {
            return false;
        };
        if follower.logged {
            return false;
        }
        let gap = f.s - follower.s - follower.half_length - a.half_length;
        let v_along = a.state.v * f.heading_error.cos();
        let braking =
            IdmParams::NUPLAN_AGENT.accel(follower.v, neighbour.speed_limit, Some((gap, v_along)));
        braking < -CUT_IN_SAFE_DECEL
    }

    fn advance_agents(&mut self) {
        let next_step = self.step + 1;
        let mut occ = std::mem::take(&mut self.occupancy);
        let mut replay_at = std::mem::take(&mut self.replay_at);
        self.fill_occupancy(&mut occ, &mut replay_at);
        for (i, &at) in replay_at.iter().enumerate() {
            let a = &self.agents[i];
            let upd = match a.motion {
                Motion::Idm { lane, s, d } => self.idm_step(&occ, a, (lane, s, d)),
                Motion::Replay => {
                    let spec = self.spec(a);
                    match spec.recording.at(next_step) {
                        // Something that does not follow the log is in the
                        // way: hand over to IDM in this tick, from the
                        // current state, so the motion stays continuous.
                        Some(next)
                            if a.policy == AgentPolicy::LogThenIdm
                                && let Some(at) = at
                                && self.hands_over_early(&occ, a, at, next) =>
                        {
                            self.idm_step(&occ, a, (at.lane, at.s, at.d))
                        }
                        Some(&st) => (st, Motion::Replay),
                        // The log has ended: LogThenIdm hands over to IDM in
                        // this very tick, so the motion stays continuous;
                        // every other replayed agent disappears.
                        None => match (a.policy, self.idm_motion_from(&a.state)) {
                            (AgentPolicy::LogThenIdm, Some(Motion::Idm { lane, s, d })) => {
                                self.idm_step(&occ, a, (lane, s, d))
                            }
                            _ => (a.state, Motion::Exited),
                        },
                    }
                }
                m @ (Motion::Absent | Motion::Exited) => (a.state, m),
            };
            let a = &self.agents[i];
            if matches!(a.motion, Motion::Replay) && !matches!(upd.1, Motion::Replay) {
                let logged = self.spec(a).recording.at(next_step).is_some();
                let kind = match (upd.1, logged) {
                    (Motion::Idm { .. }, true) => HandoverKind::Early,
                    (Motion::Idm { .. }, false) => HandoverKind::LogEnd,
                    _ => HandoverKind::Exit,
                };
                self.handovers.push(Handover {
                    agent: self.spec(a).id,
                    step: next_step,
                    kind,
                });
            }
            let a = &mut self.agents[i];
            a.state = upd.0;
            a.motion = upd.1;
        }
        self.occupancy = occ;
        self.replay_at = replay_at;
    }

    fn observation(&self) -> Observation {
        Observation {
            step: self.step,
            time: self.time(),
            ego: self.ego,
            agents: self
                .agents
                .iter()
                .filter(|a| matches!(a.motion, Motion::Replay | Motion::Idm { .. }))
                .map(|a| {
                    let spec = self.spec(a);
                    TrackedAgent {
                        id: spec.id,
                        kind: spec.kind,
                        pose: Pose::new(
                            a.state.pose.x,
                            a.state.pose.y,
                            exact_wrap(a.state.pose.heading),
                        ),
                        v: a.state.v,
                        length: spec.length,
                        width: spec.width,
                    }
                })
                .collect(),
        }
    }
}

/// Wraps a heading to (−π, π], leaving headings already in range
/// bit-for-bit unchanged (so replayed logs are reproduced exactly;
/// `wrap_angle` goes through `rem_euclid` and can change the last bits).
fn exact_wrap(h: f64) -> f64 {
    if h > -std::f64::consts::PI && h <= std::f64::consts::PI {
        h
    } else {
        wrap_angle(h)
    }
}
