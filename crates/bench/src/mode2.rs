//! Mode II (DiLu-style behaviour selection): `dilu+` and `dilu++`.
//!
//! Once per decision period ([`DECISION_PERIOD`], 1 Hz) the selector sees
//! the scene and the behaviours completed so far and picks one of the five
//! behaviours; its answer arrives after the modelled latency (the ego
//! keeps its lane at the speed limit until the first answer). The next
//! decision is made a period after the previous one, or when its answer
//! arrived if that is later. The chosen behaviour runs on the
//! [`PlannerStack`], above the same safety layer and tracker as every
//! method.
//!
//! - **`dilu++`** passes the instruction: `select_behaviour(scene, history,
//!   Some(instruction))`.
//! - **`dilu+`** is instruction-free: with an LLM backend it calls
//!   `select_behaviour(scene, history, None)`. The offline backends cannot
//!   stand in for that (the oracle follows the label whatever it is told),
//!   so with `oracle` and `rules` `dilu+` uses the **expert-route
//!   selector** [`expert_choice`]: the lane the expert trajectory is in
//!   [`EXPERT_LOOKAHEAD`] s ahead (change toward it, one lane at a time),
//!   else the expert's speed then (accelerate when more than
//!   [`SPEED_DEADBAND`] faster than the ego, decelerate when that much
//!   slower), else keep lane. It never reads the instruction.
//!
//! # From behaviours to planner commands
//!
//! The behaviours are DiLu's meta-actions, parameter-free; the policy keeps
//! a cruise set-point (initially the speed limit):
//!
//! | behaviour | command | completes when |
//! |---|---|---|
//! | `keep_lane` | lane keeping at the set-point (a held stop when stopped) | held [`KEEP_LANE_SECONDS`] s |
//! | `change_left` / `change_right` | one lane change at the set-point (at the limit below [`MIN_CHANGE_SPEED`]) | the planner reports Done, or the box centre is in the target lane |
//! | `accelerate` | accelerate to the limit at [`ACCEL`] | Done (the limit reached), or levelled off ([`LEVELLED_ACCEL`]) at least [`SPEED_STEP`] m/s above its start speed |
//! | `decelerate` | brake toward a stop at [`DECEL`] | Done (stopped) |
//!
//! A behaviour runs until the selector picks another one; choosing the
//! running behaviour again continues it, unless it has completed: then it
//! is a new instance (a new planner episode), except for `keep_lane`,
//! which simply goes on. A lane change completes as soon as the box centre
//! is in the target lane, since from then on the scene shows the new lane
//! and a selector reasons from there; if it keeps choosing the change, the
//! planner finishes centring, and any other behaviour centres in the new
//! lane too; a further lane change waits until the planner reports the
//! centring Done. When a speed behaviour ends, the set-point becomes
//! the speed reached (DiLu's "idle" keeps the current speed), so braking
//! can be stopped at any speed. A behaviour interrupted before it completed
//! still counts as completed when it changed the speed by at least
//! [`SPEED_STEP`] m/s in its direction (accelerate, decelerate); an
//! interrupted lane change or a `keep_lane` shorter than
//! [`KEEP_LANE_SECONDS`] does not. Completed behaviours, oldest first, are
//! the `history` the selector sees.
//!
//! # What is recorded
//!
//! `predicted` is the sequence of behaviour instances executed, in order
//! (repeated choices of a running instance are one entry). `intent_correct`
//! compares it with the label up to a trailing `keep_lane` on either side
//! (the runner's one intent rule, `Drive::record_llm`): a Mode II policy must choose something every
//! second, and the lane keeping after its last manoeuvre is idling, not a
//! prediction. Every selector call counts in `llm_usage.calls` (LLM calls
//! with their repair round; one per decision offline), with its tokens;
//! `fallback` is set when any call fell back to `keep_lane`; the applied
//! latency is the mean over the calls.

use crate::drive::Drive;
use crate::llm_spec::LlmSpec;
use crate::method::Method;
use crate::record::LlmUsage;
use point_planners::{
    EgoPlanner, Plan, PlannerCommand, PlannerConfig, PlannerStack, PlannerStatus, PlanningInput,
};
use point_schedule_dsl::Behaviour;
use point_sim::{AgentState, LaneGraph, Observation, SceneGraph, VehicleParams};
use std::collections::{BTreeMap, VecDeque};

/// Time between two decisions (s): DiLu's 1 Hz.
pub const DECISION_PERIOD: f64 = 1.0;
/// A `keep_lane` completes after this long (s): five decision periods, so
/// that a kept lane enters the history the selector is shown only after
/// it chose (or let run) lane keeping at five consecutive 1 Hz decisions,
/// and one idle second between two manoeuvres is not reported as a
/// behaviour of its own.
pub const KEEP_LANE_SECONDS: f64 = 5.0 * DECISION_PERIOD;
/// Speed change (m/s) that completes an `accelerate`, and that an
/// interrupted `accelerate` or `decelerate` must have reached to count.
pub const SPEED_STEP: f64 = 2.0;
/// An `accelerate` that gained [`SPEED_STEP`] completes once its
/// acceleration falls below this (m/s²): it has levelled off (e.g. behind
/// a leader) short of its target.
pub const LEVELLED_ACCEL: f64 = 0.1;
/// Acceleration of `accelerate` (m/s²), as in compiled schedules.
pub const ACCEL: f64 = 1.5;
/// Deceleration of `decelerate` (m/s²), as in compiled schedules.
pub const DECEL: f64 = 2.0;
/// Below this set-point (m/s) lane changes run at the speed limit.
pub const MIN_CHANGE_SPEED: f64 = 5.0;
/// A set-point below this (m/s) means "stay stopped".
pub const STOPPED_SPEED: f64 = 0.5;
/// How far ahead the expert-route selector looks (s).
pub const EXPERT_LOOKAHEAD: f64 = 3.0;
/// Speed difference to the expert (m/s) that the expert-route selector
/// tolerates before accelerating or decelerating.
pub const SPEED_DEADBAND: f64 = 1.0;

/// The running behaviour instance.
#[derive(Debug, Clone, Copy)]
struct Active {
    behaviour: Behaviour,
    command: PlannerCommand,
    start_speed: f64,
    start_time: f64,
    /// The lane a lane change goes to (index from the right).
    target_lane: Option<usize>,
    complete: bool,
    /// The planner has reported Done.
    settled: bool,
}

impl Active {
    /// A lane change that reached its lane but is still centring.
    fn centring(&self) -> bool {
        is_change(self.behaviour) && self.complete && !self.settled
    }
}

fn is_change(b: Behaviour) -> bool {
    matches!(b, Behaviour::ChangeLeft | Behaviour::ChangeRight)
}

/// The Mode II policy: runs the behaviours a selector chose (see the
/// module docs), as an [`EgoPlanner`].
pub struct Mode2Policy {
    stack: PlannerStack,
    pending: VecDeque<(f64, Behaviour)>,
    active: Option<Active>,
    cruise: Option<f64>,
    history: Vec<Behaviour>,
    executed: Vec<Behaviour>,
    /// Ticks per planner kind.
    pub planner_ticks: BTreeMap<String, u32>,
}

impl Mode2Policy {
    /// A policy over a planner stack with `config`.
    pub fn new(config: PlannerConfig) -> Self {
        Self {
            stack: PlannerStack::new(config),
            pending: VecDeque::new(),
            active: None,
            cruise: None,
            history: Vec::new(),
            executed: Vec::new(),
            planner_ticks: BTreeMap::new(),
        }
    }

    /// Queues a choice that takes effect at simulated time `arrival` (s).
    pub fn push_choice(&mut self, arrival: f64, behaviour: Behaviour) {
        self.pending.push_back((arrival, behaviour));
    }

    /// The behaviours completed so far, oldest first.
    pub fn history(&self) -> &[Behaviour] {
        &self.history
    }

    /// The behaviour instances executed so far, in order.
    pub fn executed(&self) -> &[Behaviour] {
        &self.executed
    }

    fn command_for(&self, b: Behaviour, scene: &SceneGraph) -> PlannerCommand {
        let limit = if scene.speed_limit > 0.0 {
            scene.speed_limit
        } else {
            70.0
        };
        let change_speed = self.cruise.filter(|&c| c >= MIN_CHANGE_SPEED);
        match b {
            Behaviour::KeepLane => match self.cruise {
                Some(c) if c < STOPPED_SPEED => PlannerCommand::Decelerate {
                    target_speed: 0.0,
                    decel: DECEL,
                    stop_at: None,
                },
                c => PlannerCommand::KeepLane {
                    target_speed: c,
                    headway: None,
                },
            },
            Behaviour::ChangeLeft => PlannerCommand::ChangeLeft {
                target_speed: change_speed,
            },
            Behaviour::ChangeRight => PlannerCommand::ChangeRight {
                target_speed: change_speed,
            },
            Behaviour::Accelerate => PlannerCommand::Accelerate {
                target_speed: limit,
                accel: ACCEL,
            },
            Behaviour::Decelerate => PlannerCommand::Decelerate {
                target_speed: 0.0,
                decel: DECEL,
                stop_at: None,
            },
        }
    }

    /// Applies a choice at this tick.
    fn choose(&mut self, b: Behaviour, input: &PlanningInput<'_>) {
        let v = input.observation.ego.v;
        if let Some(a) = &self.active
            && a.behaviour == b
            && (!a.complete || b == Behaviour::KeepLane)
        {
            return; // the same instance goes on
        }
        if let Some(a) = self.active.take() {
            let moved = match a.behaviour {
                Behaviour::Accelerate => v >= a.start_speed + SPEED_STEP,
                Behaviour::Decelerate => v <= a.start_speed - SPEED_STEP,
                _ => false,
            };
            if !a.complete && moved {
                self.history.push(a.behaviour);
            }
            if matches!(a.behaviour, Behaviour::Accelerate | Behaviour::Decelerate) {
                self.cruise = Some(v.max(0.0));
            }
        }
        let command = self.command_for(b, input.scene);
        let now = input.scene.lane_index();
        let target_lane = match b {
            Behaviour::ChangeLeft => now.map(|l| l + 1),
            Behaviour::ChangeRight => now.and_then(|l| l.checked_sub(1)),
            _ => None,
        };
        self.stack.reset();
        self.executed.push(b);
        self.active = Some(Active {
            behaviour: b,
            command,
            start_speed: v,
            start_time: input.observation.time,
            target_lane,
            complete: false,
            settled: false,
        });
    }

    fn update_completion(&mut self, status: PlannerStatus, input: &PlanningInput<'_>) {
        let obs = input.observation;
        let Some(a) = &mut self.active else { return };
        let done = status == PlannerStatus::Done;
        a.settled |= done;
        if a.complete {
            return;
        }
        a.complete = match a.behaviour {
            Behaviour::ChangeLeft | Behaviour::ChangeRight => {
                done || (a.target_lane.is_some() && input.scene.lane_index() == a.target_lane)
            }
            Behaviour::Decelerate => done,
            Behaviour::Accelerate => {
                done || (obs.ego.v >= a.start_speed + SPEED_STEP && obs.ego.a < LEVELLED_ACCEL)
            }
            Behaviour::KeepLane => obs.time - a.start_time >= KEEP_LANE_SECONDS - 1e-9,
        };
        if a.complete {
            self.history.push(a.behaviour);
        }
    }
}

impl EgoPlanner for Mode2Policy {
    fn name(&self) -> String {
        "mode2".into()
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        let t = input.observation.time;
        while let Some(&(arrival, b)) = self.pending.front() {
            if arrival > t + 1e-9 {
                break;
            }
            // The next lane change waits until this one has centred.
            if is_change(b) && self.active.as_ref().is_some_and(Active::centring) {
                break;
            }
            self.pending.pop_front();
            self.choose(b, input);
        }
        let cmd = self
            .active
            .as_ref()
            .map_or(PlannerCommand::KEEP_LANE, |a| a.command);
        let plan = self.stack.plan(&cmd, input);
        *self
            .planner_ticks
            .entry(cmd.behaviour().name().to_string())
            .or_default() += 1;
        self.update_completion(plan.status, input);
        plan
    }
}

/// The expert-route selector of offline `dilu+` (see the module docs):
/// instruction-free, from the scene, the ego's observation and the
/// expert's rear-axle trajectory (0.1 s steps from step 0). Without an
/// expert it keeps lane.
pub fn expert_choice(
    map: &LaneGraph,
    vehicle: &VehicleParams,
    obs: &Observation,
    scene: &SceneGraph,
    expert: Option<&[AgentState]>,
) -> Behaviour {
    let Some(expert) = expert.filter(|e| !e.is_empty()) else {
        return Behaviour::KeepLane;
    };
    let ahead = (EXPERT_LOOKAHEAD / point_sim::DT).round() as usize;
    let target = &expert[(obs.step as usize + ahead).min(expert.len() - 1)];
    let centre = target.pose.advanced(vehicle.rear_axle_to_center);
    let expert_lane = map
        .lane_at(&centre)
        .or_else(|| map.nearest_lane(&centre, 5.0))
        .map(|h| map.lane_index(h.lane));
    if let (Some(want), Some(now)) = (expert_lane, scene.lane_index()) {
        if want > now && scene.left.is_some() {
            return Behaviour::ChangeLeft;
        }
        if want < now && scene.right.is_some() {
            return Behaviour::ChangeRight;
        }
    }
    let dv = target.v - obs.ego.v;
    if dv > SPEED_DEADBAND {
        Behaviour::Accelerate
    } else if dv < -SPEED_DEADBAND {
        Behaviour::Decelerate
    } else {
        Behaviour::KeepLane
    }
}

/// Runs `dilu+` or `dilu++` for one pair (see the module docs).
pub(crate) fn drive(d: &mut Drive<'_>) -> Result<(), String> {
    let llm = d.llm.cloned().unwrap_or(LlmSpec::Oracle);
    let with_instruction = d.method == Method::DiluPlusPlus;
    let expert_route = !with_instruction && matches!(llm, LlmSpec::Oracle | LlmSpec::Rules);
    let paradigm = (!expert_route).then(|| d.backends.paradigm(&llm, d.label));
    let scenario = d.scenario.clone();
    let map = d.map.clone();
    let vehicle = scenario.ego.vehicle;
    let mut policy = Mode2Policy::new(PlannerConfig::default());
    let mut usage = LlmUsage::default();
    let mut latencies: Vec<f64> = Vec::new();
    let mut fallback = false;
    let mut wall_ms = 0.0;
    let mut next_decision = 0.0;
    while !d.sim.is_done() {
        let obs = d.sim.latest().clone();
        if obs.time + 1e-9 >= next_decision {
            let scene = SceneGraph::build(&map, &vehicle, &obs, &scenario.pois);
            let (choice, latency) = match &paradigm {
                None => {
                    usage.calls += 1;
                    let b = expert_choice(&map, &vehicle, &obs, &scene, scenario.expert.as_deref());
                    (b, d.applied_latency(&[]))
                }
                Some(p) => {
                    let instruction = with_instruction.then_some(d.view.instruction.as_str());
                    let r = d.backends.block_on(p.select_behaviour(
                        &scene,
                        policy.history(),
                        instruction,
                    ));
                    usage.calls += (r.calls.len() as u32).max(1);
                    usage.prompt_tokens += u64::from(r.usage.prompt_tokens);
                    usage.completion_tokens += u64::from(r.usage.completion_tokens);
                    fallback |= r.fallback;
                    wall_ms += r.latency_ms as f64;
                    (r.output.behaviour, d.applied_latency(&r.calls))
                }
            };
            latencies.push(latency);
            policy.push_choice(obs.time + latency, choice);
            next_decision = obs.time + DECISION_PERIOD.max(latency);
        }
        if d.lp.tick(d.sim, &mut policy).is_none() {
            break;
        }
    }
    let mean_latency = if latencies.is_empty() {
        0.0
    } else {
        latencies.iter().sum::<f64>() / latencies.len() as f64
    };
    let executed = policy.executed().to_vec();
    let intents = crate::recognition::intents_of_behaviours(&executed);
    usage.sim_latency_s = mean_latency;
    d.record_llm(executed, Some(intents), fallback, usage, wall_ms);
    d.trace.steps_entered = policy
        .history()
        .iter()
        .enumerate()
        .map(|(i, b)| format!("{}_{}", b.name(), i + 1))
        .collect();
    d.trace.outcome = if expert_route {
        "expert-route".into()
    } else {
        "horizon".into()
    };
    d.trace.planner_ticks = policy.planner_ticks.clone();
    Ok(())
}
