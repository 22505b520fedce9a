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
use crate::lane_graph::{LaneGraph, LaneId};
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
    /// Every moving vehicle is driven by IDM from its first state (CLS-R);
    /// static objects and vulnerable road users replay.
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

#[derive(Debug, Clone)]
enum Motion {
    /// Waiting for its recording to start, or gone.
    Absent,
    Replay,
    /// Lane-following with IDM.
    Idm {
        lane: LaneId,
        s: f64,
        d: f64,
    },
    /// Left the map.
    Exited,
}

#[derive(Debug, Clone)]
struct AgentRuntime {
    spec_index: usize,
    policy: AgentPolicy,
    idm: IdmParams,
    state: AgentState,
    motion: Motion,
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
}

/// Lateral offset relaxation time constant for IDM agents (s).
const LATERAL_RELAX: f64 = 2.0;
/// How far IDM agents look for a leader along successors (m).
const LEADER_LOOKAHEAD: f64 = 150.0;

impl Simulation {
    /// Starts a run of `scenario` on `map` (built from the scenario; shared
    /// between runs).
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
                    state: a.recording.states[0],
                    motion: Motion::Absent,
                }
            })
            .collect();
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
        };
        sim.activate_agents();
        let obs = sim.observation();
        sim.history.observations.push(obs);
        sim
    }

    /// Loads a scenario file and starts a run of it.
    pub fn from_scenario(scenario: Scenario, mode: TrafficMode) -> Result<Self, ScenarioError> {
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

    /// Whether the scenario's horizon has been reached.
    pub fn is_done(&self) -> bool {
        self.step >= self.scenario.steps()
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

    /// Advances the world by one tick under `cmd`; returns the new observation.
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
        self.activate_agents();
        self.history.commands.push(cmd);
        let obs = self.observation();
        self.history.observations.push(obs);
        self.latest()
    }

    fn spec(&self, a: &AgentRuntime) -> &AgentSpec {
        &self.scenario.agents[a.spec_index]
    }

    /// Brings agents whose recording covers the current step into the world,
    /// and hands replayed agents over or removes them when their log ends.
    fn activate_agents(&mut self) {
        let step = self.step;
        for i in 0..self.agents.len() {
            let spec = &self.scenario.agents[self.agents[i].spec_index];
            let recorded = spec.recording.at(step).copied();
            let policy = self.agents[i].policy;
            let motion = self.agents[i].motion.clone();
            let next = match (policy, motion, recorded) {
                (_, Motion::Exited, _) => Motion::Exited,
                (AgentPolicy::Idm, Motion::Idm { .. }, _) => continue,
                (AgentPolicy::Idm, _, Some(st)) => {
                    self.agents[i].state = st;
                    self.idm_motion_from(&st)
                }
                (AgentPolicy::Idm, m, None) => m,
                (_, Motion::Idm { .. }, _) => continue,
                (_, _, Some(st)) => {
                    self.agents[i].state = st;
                    Motion::Replay
                }
                (AgentPolicy::LogThenIdm, Motion::Replay, None) => {
                    let st = self.agents[i].state;
                    self.idm_motion_from(&st)
                }
                (_, Motion::Replay, None) if step >= spec.recording.end_step() => Motion::Exited,
                (_, m, None) => m,
            };
            self.agents[i].motion = next;
        }
    }

    fn idm_motion_from(&self, st: &AgentState) -> Motion {
        match self.map.nearest_lane(&st.pose, 3.0) {
            Some(hit) => Motion::Idm {
                lane: hit.lane,
                s: hit.frenet.s,
                d: hit.frenet.d,
            },
            // Off the lanes: nothing to follow, keep replaying what we have.
            None => Motion::Replay,
        }
    }

    /// (lane, s, half length, speed) of every object that can lead an IDM
    /// agent, sorted per lane by s.
    fn occupancy(&self) -> std::collections::HashMap<LaneId, Vec<(f64, f64, f64)>> {
        let mut occ: std::collections::HashMap<LaneId, Vec<(f64, f64, f64)>> =
            std::collections::HashMap::new();
        for a in &self.agents {
            let spec = self.spec(a);
            match a.motion {
                Motion::Idm { lane, s, .. } => {
                    occ.entry(lane)
                        .or_default()
                        .push((s, spec.length / 2.0, a.state.v));
                }
                Motion::Replay => {
                    if let Some(hit) = self.map.lane_at(&a.state.pose) {
                        occ.entry(hit.lane).or_default().push((
                            hit.frenet.s,
                            spec.length / 2.0,
                            a.state.v * hit.frenet.heading_error.cos(),
                        ));
                    }
                }
                _ => {}
            }
        }
        // The ego counts in every lane its box centre or front corners are in.
        let params = &self.scenario.ego.vehicle;
        let ego_box = self.ego.bounding_box(params);
        let corners = ego_box.corners();
        let mut ego_lanes: Vec<LaneId> = Vec::new();
        for p in [ego_box.center.position(), corners[0], corners[3]] {
            for hit in self.map.lanes_at(p) {
                if !ego_lanes.contains(&hit.lane) {
                    ego_lanes.push(hit.lane);
                }
            }
        }
        for lane in ego_lanes {
            let f = self.map.lane(lane).to_frenet(&ego_box.center);
            occ.entry(lane).or_default().push((
                f.s,
                params.length / 2.0,
                self.ego.v * f.heading_error.cos(),
            ));
        }
        for v in occ.values_mut() {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        occ
    }

    /// Gap and speed of the nearest object ahead of (lane, s) within the
    /// lookahead, following first successors.
    fn leader(
        &self,
        occ: &std::collections::HashMap<LaneId, Vec<(f64, f64, f64)>>,
        lane: LaneId,
        s: f64,
        half_len: f64,
    ) -> Option<(f64, f64)> {
        let mut offset = 0.0;
        let mut cur = lane;
        for _ in 0..8 {
            if let Some(list) = occ.get(&cur) {
                let found = list.iter().find(|(os, _, _)| *os + offset > s + 1e-6);
                if let Some(&(os, oh, ov)) = found {
                    return Some((os + offset - s - oh - half_len, ov));
                }
            }
            let l = self.map.lane(cur);
            offset += l.length();
            if offset - s > LEADER_LOOKAHEAD {
                return None;
            }
            cur = *l.successors.first()?;
        }
        None
    }

    fn advance_agents(&mut self) {
        let next_step = self.step + 1;
        let occ = self.occupancy();
        let mut updates: Vec<(AgentState, Motion)> = Vec::with_capacity(self.agents.len());
        for a in &self.agents {
            let spec = self.spec(a);
            let upd = match &a.motion {
                Motion::Idm { lane, s, d } => {
                    let (lane, s, d) = (*lane, *s, *d);
                    let l = self.map.lane(lane);
                    let v0 = a.idm.target_speed.unwrap_or(l.speed_limit);
                    let leader = self.leader(&occ, lane, s, spec.length / 2.0);
                    let acc = a.idm.accel(a.state.v, v0, leader);
                    let v = (a.state.v + acc * DT).max(0.0);
                    let mut s = s + 0.5 * (a.state.v + v) * DT;
                    let d = d * (-DT / LATERAL_RELAX).exp();
                    let mut lane = lane;
                    let mut exited = false;
                    loop {
                        let len = self.map.lane(lane).length();
                        if s <= len {
                            break;
                        }
                        match self.map.lane(lane).successors.first() {
                            Some(&n) => {
                                s -= len;
                                lane = n;
                            }
                            None => {
                                exited = s > len + spec.length;
                                break;
                            }
                        }
                    }
                    let l = self.map.lane(lane);
                    let p = l.centerline.frenet_to_world(s, d);
                    let st = AgentState {
                        pose: Pose::new(p.x, p.y, l.centerline.heading_at(s)),
                        v,
                    };
                    if exited {
                        (st, Motion::Exited)
                    } else {
                        (st, Motion::Idm { lane, s, d })
                    }
                }
                Motion::Replay => {
                    let st = spec.recording.at(next_step).copied().unwrap_or(a.state);
                    (st, Motion::Replay)
                }
                m => (a.state, m.clone()),
            };
            updates.push(upd);
        }
        for (a, (st, m)) in self.agents.iter_mut().zip(updates) {
            a.state = st;
            a.motion = m;
        }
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
                            wrap_angle(a.state.pose.heading),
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
