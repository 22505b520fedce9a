//! The neutral driver: a method-neutral, careful human-like driver that
//! carries out a label in closed loop, so that the pair builder can keep
//! only pairs that are realizable against the same agent models as the run
//! (reactive `LogThenIdm` traffic, followers included during stops).
//!
//! [`NeutralDriver`] is an [`EgoPlanner`] built only from the simulator's
//! IDM law ([`point_sim::idm`]), the baselines' reference path
//! ([`LanePath`]) and its own documented rules. It uses none of the MPC
//! planners, the schedule interpreter or the safety layer, and nothing
//! from the benchmark's judge: its amounts are chosen from a
//! passenger's point of view, and whether it realized a label is decided by
//! judging the history it leaves ([`neutral_run`], in
//! [`super::admission`]).
//!
//! **Longitudinal.** IDM with human-driver parameters ([`HUMAN_IDM`]:
//! time headway 1.5 s, standstill gap 2 m, acceleration 1.5 m/s²,
//! comfortable braking 2 m/s², exponent 4) behind the nearest vehicle
//! ahead in every lane it occupies (one lane while keeping it, both during a
//! lane change, until its box is wholly inside the target lane), towards its speed goal: the lane's limit, or the goal of
//! the last speed step. On a free road it holds the goal like a driver
//! with cruise control rather than IDM's slow asymptotic approach (whose
//! last metre per second takes ~10 s at δ = 4): the free-road acceleration
//! is [`SPEED_GAIN`] × (goal − v), at most IDM's 1.5 m/s² and at least
//! −[`SLOW_DOWN_DECEL`]; following a leader (IDM's interaction term) may
//! brake harder.
//! Leaders are forecast at constant speed over the 4 s horizon.
//!
//! **The steps**, one per [`LabelStep`] in order:
//!
//! | step | the neutral driver | it moves on when |
//! |---|---|---|
//! | lane change (`Change`, `ToKerb`, `OvertakeOut`, `OvertakeBack`) | keeps its lane until the gap in the target lane is acceptable ([`gap_acceptable`]) for [`GAP_HOLD_S`], waiting at most [`GAP_WAIT_S`]; after [`DROP_BACK_AFTER_S`] of waiting behind a vehicle that blocks the front of the gap and does not pull away (or one alongside at its own speed), it slows to [`DROP_BACK_MPS`] below that vehicle to drop in behind it; then it moves over along a quintic (smoothstep) lateral profile in the target lane's Frenet frame, over [`CHANGE_TIME_S`] at its speed (at least [`CHANGE_MIN_LENGTH_M`]) | its box centre is within [`CENTRED_M`] of the target lane's centre after the profile ends, or [`CHANGE_TIMEOUT_S`] after it started |
//! | speed up (`Speed`, accelerate) | goal = the stated speed, else the step's start speed + [`SPEED_UP_MPS`]; never above the lane's limit | within [`SETTLED_MPS`] of the goal for [`SETTLED_HOLD_S`], or after [`SPEED_TIMEOUT_S`] |
//! | slow down (`Speed`, decelerate) | goal = the stated speed, else the start speed − [`SLOW_DOWN_MPS`] but at least half the start speed | as for a speed-up |
//! | keep lane (`Keep`) | stays in lane; goal = the stated speed (capped at the limit), if any | settled at a stated speed as above; without one, after [`KEEP_HOLD_S`] (it keeps the lane to the end anyway) |
//! | stop (`Stop`, `KerbStop`) | at a named place: drives on until the constant deceleration that puts its front bumper at the place (the point of interest's `s` on its lane) reaches [`BRAKE_ONSET`], then brakes at that rate (at most [`PLACE_MAX_BRAKE`]); with no place ("stop now"): brakes at once at [`PROMPT_STOP_DECEL`]. IDM behind the leader still applies | below [`STOPPED_MPS`]; it then stays stopped to the end |
//! | overtake pass (`OvertakePass`) | drives at the lane's limit in the passing lane | its rear bumper is [`PASS_CLEAR_M`] + [`PASS_CLEAR_S`] × the agent's speed ahead of the overtaken vehicle's front bumper (the pair's agent, else the leader when the overtake began), or that vehicle is gone, or after [`PASS_TIMEOUT_S`] |
//!
//! A pull-over's lane changes already respect its place: while it moves to
//! the kerb the driver brakes for the place as it would in the stop.
//! After the last step it keeps the final lane at its last speed goal (or
//! stays stopped) to the end of the run. A step that cannot be carried out
//! (no lane on that side, no gap in time) ends the label: the driver keeps
//! its lane for the rest of the run, and [`StepOutcome`] says why.
//!
//! Each tick it returns a 4 s trajectory ([`HORIZON_S`]) that the LQR
//! tracker follows, like every planner.

use point_controller::{LqrConfig, LqrTracker};
use point_planners::baselines::{IdmPlanner, LogReplay};
use point_planners::closed_loop::ClosedLoop;
use point_planners::lane_path::{LanePath, LateralBlend, ProfilePoint, trajectory_along};
use point_planners::{EgoPlanner, Plan, PlanInfo, PlannerStatus, PlanningInput};
use point_schedule_dsl::ast::Behaviour;
use point_schedule_dsl::intent::IntentSpec;
use point_schedule_dsl::label::{LabelStep, Role};
use point_sim::frenet::Frenet;
use point_sim::idm::IdmParams;
use point_sim::scene_graph::LaneView;
use point_sim::{
    DT, History, LaneGraph, LaneId, PointOfInterest, Pose, Scenario, Simulation, TrafficMode,
    Trajectory, TrajectoryPoint,
};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The neutral driver's IDM: a careful human driver (Treiber's
/// highway values with a longer standstill gap): target = the speed goal,
/// s₀ = 2 m, T = 1.5 s, a = 1.5 m/s², b = 2 m/s², δ = 4.
pub const HUMAN_IDM: IdmParams = IdmParams {
    target_speed: None,
    min_gap: 2.0,
    headway: 1.5,
    max_accel: 1.5,
    comfortable_decel: 2.0,
    exponent: 4.0,
};
/// Length of every trajectory it returns (s).
pub const HORIZON_S: f64 = 4.0;
/// How long moving over one lane takes, at the speed when it starts (s).
pub const CHANGE_TIME_S: f64 = 4.5;
/// The shortest lateral profile of a lane change (m), for low speeds.
pub const CHANGE_MIN_LENGTH_M: f64 = 15.0;
/// A change is complete once the box centre is this close to the target
/// lane's centre (m).
pub const CENTRED_M: f64 = 0.3;
/// A change counts as done this long after it started even if not centred
/// (s).
pub const CHANGE_TIMEOUT_S: f64 = 10.0;
/// The longest wait for an acceptable gap before the change is given up (s).
pub const GAP_WAIT_S: f64 = 12.0;
/// How long a gap must stay acceptable before the driver moves (s): a look
/// in the mirror.
pub const GAP_HOLD_S: f64 = 0.5;
/// The largest braking a lane change may ask of the new follower, or of the
/// ego behind its new leader, under IDM (m/s²): MOBIL's safety criterion
/// with a careful driver's bound (MOBIL's usual `b_safe` is 4 m/s²).
pub const SAFE_BRAKE: f64 = 3.0;
/// The smallest bumper gap ahead and behind in the target lane (m).
pub const MIN_GAP_M: f64 = 5.0;
/// The smallest time gap ahead (at the ego's speed) and behind (at the
/// follower's) in the target lane (s).
pub const MIN_GAP_S: f64 = 0.5;
/// After this long waiting behind a blocking vehicle in the target lane, the
/// driver drops back behind it (s).
pub const DROP_BACK_AFTER_S: f64 = 3.0;
/// How much slower than the blocking vehicle it drives to drop back (m/s).
pub const DROP_BACK_MPS: f64 = 2.0;
/// "A bit faster" without a stated speed (m/s over the step's start speed).
pub const SPEED_UP_MPS: f64 = 4.0;
/// "Slow down" without a stated speed (m/s under the step's start speed).
pub const SLOW_DOWN_MPS: f64 = 5.0;
/// Gain of the free-road speed keeping (1/s): a 2 s time constant.
pub const SPEED_GAIN: f64 = 0.5;
/// Free-road deceleration towards a lower speed goal (m/s², positive).
pub const SLOW_DOWN_DECEL: f64 = 1.5;
/// A speed step is settled within this of its goal (m/s).
pub const SETTLED_MPS: f64 = 0.3;
/// ... held this long (s).
pub const SETTLED_HOLD_S: f64 = 3.0;
/// A speed step moves on after this long even if not settled (s).
pub const SPEED_TIMEOUT_S: f64 = 15.0;
/// A keep-lane step without a stated speed lasts this long when more steps
/// follow (s).
pub const KEEP_HOLD_S: f64 = 5.0;
/// Deceleration of a stop without a place, "stop now" (m/s², positive): a
/// firm but ordinary stop, below what passengers feel as harsh (4 m/s²).
pub const PROMPT_STOP_DECEL: f64 = 3.0;
/// A stop at a place starts braking once the constant deceleration that
/// ends at the place reaches this (m/s², positive).
pub const BRAKE_ONSET: f64 = 1.5;
/// The hardest braking for a place (m/s², positive); a place closer than
/// that allows is overshot.
pub const PLACE_MAX_BRAKE: f64 = 4.0;
/// Below this speed the car is stopped (m/s).
pub const STOPPED_MPS: f64 = 0.1;
/// A stop at a place counts as reached within this distance short of it
/// (m); further short (held up behind a leader) the driver creeps on.
pub const STOP_REACHED_M: f64 = 0.5;
/// Clearance of the ego's rear bumper ahead of the overtaken vehicle's
/// front bumper before it turns back (m) ...
pub const PASS_CLEAR_M: f64 = 5.0;
/// ... plus this many seconds at the overtaken vehicle's speed (s).
pub const PASS_CLEAR_S: f64 = 0.5;
/// An overtake's pass moves on after this long (s).
pub const PASS_TIMEOUT_S: f64 = 20.0;
/// Re-centring time of lane keeping: an offset from the centre is removed
/// over this many seconds at the current speed, over at least 10 m (s).
pub const RECENTRE_S: f64 = 3.0;

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepEnd {
    /// Carried out by the driver's own criterion.
    Done,
    /// Its time limit passed first; the driver moved on to the next step.
    TimedOut,
    /// No lane on that side: the label ends here.
    NoLane,
    /// No acceptable gap within [`GAP_WAIT_S`]: the label ends here.
    NoGap,
    /// The run ended before the step did.
    Unfinished,
}

/// What the driver did with one label step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepOutcome {
    /// 0-based index of the step in the label.
    pub step: usize,
    /// The step's behaviour.
    pub behaviour: Behaviour,
    /// The step's role.
    pub role: Role,
    /// When the step began (s).
    pub started_s: f64,
    /// When it acted: a lane change's move-over start, a stop's braking
    /// onset; `None` for other steps or when it never acted (s).
    pub acted_s: Option<f64>,
    /// When it ended (s); `None` while unfinished.
    pub ended_s: Option<f64>,
    /// How it ended.
    pub end: StepEnd,
}

/// What the driver is doing in the current step.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// The step has not been set up yet.
    Begin,
    /// A lane change waits for a gap.
    Waiting {
        target: usize,
        since: f64,
        ok_since: Option<f64>,
    },
    /// A lane change moves over; the lateral profile is anchored at the
    /// target centerline point `anchor` where it began.
    Changing {
        target: usize,
        since: f64,
        anchor: Pose,
        d0: f64,
        length: f64,
    },
    /// A speed or keep step towards the speed goal.
    Speed {
        since: f64,
        settled_since: Option<f64>,
        stated: bool,
    },
    /// Braking for a stop at a rear-axle stop point.
    Stopping { since: f64 },
    /// The pass of an overtake.
    Passing { since: f64 },
    /// Every step is done or the label was abandoned: keep the lane.
    Cruise,
}

/// The neutral driver (module docs).
#[derive(Debug, Clone)]
pub struct NeutralDriver {
    steps: Vec<LabelStep>,
    intents: Vec<IntentSpec>,
    pois: Vec<PointOfInterest>,
    /// Index of the current step (== steps.len() when all are done).
    index: usize,
    phase: Phase,
    /// The lane index (from the right) it drives in; `None` before the first tick.
    home: Option<usize>,
    /// The speed goal of the last speed step; `None` = the lane's limit.
    cruise: Option<f64>,
    /// The rear-axle stop point of the current stop intent, as a pose on
    /// a centerline.
    stop_at: Option<Pose>,
    /// The intent whose place `stop_at` belongs to.
    stop_intent: Option<usize>,
    /// Stopped for good.
    stopped: bool,
    /// The overtaken vehicle, once known.
    pass_agent: Option<u32>,
    outcomes: Vec<StepOutcome>,
}

impl NeutralDriver {
    /// A driver for the label `steps` (from [`point_schedule_dsl::intent::expand`])
    /// of `intents`, with the scenario's points of interest and, for an
    /// overtake, the agent to pass.
    pub fn new(
        steps: &[LabelStep],
        intents: &[IntentSpec],
        pois: &[PointOfInterest],
        overtake_agent: Option<u32>,
    ) -> Self {
        Self {
            steps: steps.to_vec(),
            intents: intents.to_vec(),
            pois: pois.to_vec(),
            index: 0,
            phase: Phase::Begin,
            home: None,
            cruise: None,
            stop_at: None,
            stop_intent: None,
            stopped: false,
            pass_agent: overtake_agent,
            outcomes: Vec::new(),
        }
    }

    /// What happened to each step begun so far, in order.
    pub fn outcomes(&self) -> &[StepOutcome] {
        &self.outcomes
    }

    /// Whether every step ended by [`StepEnd::Done`] or [`StepEnd::TimedOut`].
    pub fn finished(&self) -> bool {
        self.index >= self.steps.len()
            && self.outcomes.len() == self.steps.len()
            && self
                .outcomes
                .iter()
                .all(|o| matches!(o.end, StepEnd::Done | StepEnd::TimedOut))
    }

    fn intent_of(&self, step: &LabelStep) -> Option<&IntentSpec> {
        self.intents.get(step.intent)
    }

    /// Ends the current step and moves to the next (or gives up the label).
    fn end_step(&mut self, time: f64, end: StepEnd) {
        if let Some(o) = self.outcomes.last_mut()
            && o.step == self.index
        {
            o.ended_s = Some(time);
            o.end = end;
        }
        if matches!(end, StepEnd::Done | StepEnd::TimedOut) {
            self.index += 1;
            self.phase = Phase::Begin;
        } else {
            self.index = self.steps.len();
            self.phase = Phase::Cruise;
        }
    }

    fn mark_acted(&mut self, time: f64) {
        if let Some(o) = self.outcomes.last_mut()
            && o.step == self.index
            && o.acted_s.is_none()
        {
            o.acted_s = Some(time);
        }
    }

    /// Sets up the stop point of intent `intent` (its place, else a prompt
    /// stop from here) unless already set for it.
    fn arm_stop(&mut self, intent: usize, ctx: &Tick<'_>) {
        if self.stop_intent == Some(intent) {
            return;
        }
        let place = self
            .intents
            .get(intent)
            .and_then(|i| i.place.as_deref())
            .and_then(|name| self.pois.iter().find(|p| p.name == name))
            .and_then(|poi| ctx.map.get(poi.lane).map(|l| (l, poi.s)));
        let front = ctx.vehicle_front();
        let s_rear = ctx.path.project(&ctx.ego_pose()).s;
        let target = place
            .map(|(lane, s)| {
                let p = lane.from_frenet(&Frenet {
                    s,
                    d: 0.0,
                    heading_error: 0.0,
                });
                ctx.path.project(&p).s - front
            })
            // A place already passed: stop promptly instead.
            .filter(|&s| s > s_rear)
            .unwrap_or_else(|| {
                let v = ctx.input.observation.ego.v.max(0.0);
                s_rear + v * v / (2.0 * PROMPT_STOP_DECEL)
            });
        self.stop_at = Some(ctx.path.pose_at(target, 0.0, 0.0));
        self.stop_intent = Some(intent);
    }

    /// Whether the stop of the current intent should already constrain the
    /// speed: during a stop step, and during the lane changes of a
    /// pull-over whose stop has a place.
    fn stop_applies(&self) -> Option<usize> {
        let step = self.steps.get(self.index)?;
        let stop_step =
            self.steps.iter().skip(self.index).find(|s| {
                s.intent == step.intent && matches!(s.role, Role::Stop | Role::KerbStop)
            })?;
        let has_place = self.intent_of(stop_step).is_some_and(|i| i.place.is_some());
        let here = matches!(step.role, Role::Stop | Role::KerbStop);
        (here || (has_place && step.role == Role::ToKerb)).then_some(step.intent)
    }

    /// Advances the step machine on this tick. Returns the lanes (by index)
    /// the ego occupies and the lateral target.
    fn advance(&mut self, ctx: &mut Tick<'_>) {
        let time = ctx.time;
        // A few transitions per tick at most (a step may end at once).
        for _ in 0..4 {
            if self.index >= self.steps.len() {
                if !matches!(self.phase, Phase::Cruise) {
                    self.phase = Phase::Cruise;
                }
                return;
            }
            let step = self.steps[self.index];
            if matches!(self.phase, Phase::Begin) {
                self.outcomes.push(StepOutcome {
                    step: self.index,
                    behaviour: step.behaviour,
                    role: step.role,
                    started_s: time,
                    acted_s: None,
                    ended_s: None,
                    end: StepEnd::Unfinished,
                });
                let home = ctx.home;
                self.phase = match step.role {
                    Role::Change | Role::ToKerb | Role::OvertakeOut | Role::OvertakeBack => {
                        let target = match step.behaviour {
                            Behaviour::ChangeLeft => Some(home + 1),
                            Behaviour::ChangeRight => home.checked_sub(1),
                            _ => None,
                        };
                        if step.role == Role::OvertakeOut && self.pass_agent.is_none() {
                            self.pass_agent =
                                ctx.lane_view(home).and_then(|v| v.lead).map(|l| l.id);
                        }
                        match target {
                            Some(target) if ctx.lane_view(target).is_some() => Phase::Waiting {
                                target,
                                since: time,
                                ok_since: None,
                            },
                            _ => {
                                self.end_step(time, StepEnd::NoLane);
                                return;
                            }
                        }
                    }
                    Role::Speed | Role::Keep => {
                        let v0 = ctx.input.observation.ego.v;
                        let limit = ctx.limit();
                        let stated = self.intent_of(&step).and_then(|i| i.target_speed_mps);
                        let goal = match (step.role, step.behaviour, stated) {
                            (_, _, Some(t)) => Some(t.min(limit)),
                            (Role::Speed, Behaviour::Accelerate, None) => {
                                Some((v0 + SPEED_UP_MPS).min(limit))
                            }
                            (Role::Speed, _, None) => Some((v0 - SLOW_DOWN_MPS).max(0.5 * v0)),
                            _ => self.cruise,
                        };
                        self.cruise = goal;
                        Phase::Speed {
                            since: time,
                            settled_since: None,
                            stated: stated.is_some() || step.role == Role::Speed,
                        }
                    }
                    Role::Stop | Role::KerbStop => Phase::Stopping { since: time },
                    Role::OvertakePass => {
                        self.cruise = None;
                        Phase::Passing { since: time }
                    }
                };
            }
            if let Some(intent) = self.stop_applies() {
                self.arm_stop(intent, ctx);
            }
            match self.phase {
                Phase::Begin | Phase::Cruise => return,
                Phase::Waiting {
                    target,
                    since,
                    ok_since,
                } => {
                    if gap_acceptable(ctx, target, self.goal(ctx)) {
                        let from = ok_since.unwrap_or(time);
                        if time - from + 1e-9 >= GAP_HOLD_S {
                            let (anchor, d0, length) = ctx.change_anchor(target);
                            self.mark_acted(time);
                            self.phase = Phase::Changing {
                                target,
                                since: time,
                                anchor,
                                d0,
                                length,
                            };
                        } else {
                            self.phase = Phase::Waiting {
                                target,
                                since,
                                ok_since: Some(from),
                            };
                        }
                        return;
                    }
                    if time - since >= GAP_WAIT_S {
                        self.end_step(time, StepEnd::NoGap);
                        return;
                    }
                    self.phase = Phase::Waiting {
                        target,
                        since,
                        ok_since: None,
                    };
                    return;
                }
                Phase::Changing {
                    target,
                    since,
                    anchor,
                    length,
                    ..
                } => {
                    let centred = ctx.input.scene.lane_index() == Some(target)
                        && ctx.input.scene.ego.frenet.d.abs() < CENTRED_M
                        && ctx.path_s_of(&anchor, target) + length <= ctx.rear_axle_s(target);
                    if centred || time - since >= CHANGE_TIMEOUT_S {
                        self.home = Some(target);
                        ctx.home = target;
                        let end = if centred {
                            StepEnd::Done
                        } else {
                            StepEnd::TimedOut
                        };
                        self.end_step(time, end);
                        continue;
                    }
                    return;
                }
                Phase::Speed {
                    since,
                    settled_since,
                    stated,
                } => {
                    let v = ctx.input.observation.ego.v;
                    if !stated {
                        if time - since >= KEEP_HOLD_S {
                            self.end_step(time, StepEnd::Done);
                            continue;
                        }
                        return;
                    }
                    let goal = self.goal(ctx);
                    let settled = (v - goal).abs() <= SETTLED_MPS;
                    let from = if settled {
                        Some(settled_since.unwrap_or(time))
                    } else {
                        None
                    };
                    if let Some(f) = from
                        && time - f + 1e-9 >= SETTLED_HOLD_S
                    {
                        self.end_step(time, StepEnd::Done);
                        continue;
                    }
                    if time - since >= SPEED_TIMEOUT_S {
                        self.end_step(time, StepEnd::TimedOut);
                        continue;
                    }
                    self.phase = Phase::Speed {
                        since,
                        settled_since: from,
                        stated,
                    };
                    return;
                }
                Phase::Stopping { .. } => {
                    let v = ctx.input.observation.ego.v;
                    let left = self
                        .stop_at
                        .map_or(0.0, |p| ctx.path.project(&p).s - ctx.rear_s);
                    if v.abs() < STOPPED_MPS && left < STOP_REACHED_M {
                        self.stopped = true;
                        self.end_step(time, StepEnd::Done);
                        continue;
                    }
                    if ctx.input.observation.ego.a < -0.5 || v < 1.0 {
                        self.mark_acted(time);
                    }
                    return;
                }
                Phase::Passing { since } => {
                    if ctx.passed(self.pass_agent) {
                        self.end_step(time, StepEnd::Done);
                        continue;
                    }
                    if time - since >= PASS_TIMEOUT_S {
                        self.end_step(time, StepEnd::TimedOut);
                        continue;
                    }
                    return;
                }
            }
        }
    }

    /// The speed goal now: the drop-back speed while waiting behind a
    /// blocking vehicle, else the cruise goal or the limit.
    fn goal(&self, ctx: &Tick<'_>) -> f64 {
        let limit = ctx.limit();
        let base = self.cruise.unwrap_or(limit).min(limit).max(0.0);
        if let Phase::Waiting { target, since, .. } = self.phase
            && ctx.time - since >= DROP_BACK_AFTER_S
            && let Some(lead) = ctx.lane_view(target).and_then(|v| v.lead)
            && !front_gap_ok(ctx, lead.gap, lead.speed, base)
            && lead.speed <= ctx.input.observation.ego.v + 1.0
        {
            return base.min((lead.speed - DROP_BACK_MPS).max(0.0));
        }
        if let Phase::Waiting { target, since, .. } = self.phase
            && ctx.time - since >= DROP_BACK_AFTER_S
            && let Some(rear) = ctx.lane_view(target).and_then(|v| v.rear)
            && rear.gap < 0.0
            && (rear.speed - ctx.input.observation.ego.v).abs() <= 1.0
        {
            return base.min((rear.speed - DROP_BACK_MPS).max(0.0));
        }
        base
    }

    fn plan_tick(&mut self, input: &PlanningInput<'_>) -> Plan {
        let n = (HORIZON_S / DT).round() as usize;
        let ego = &input.observation.ego;
        let Some(current) = input.scene.current.as_ref() else {
            return Plan {
                trajectory: straight_brake(input, PROMPT_STOP_DECEL, n),
                status: PlannerStatus::Blocked,
                info: note("neutral: off the map, stopping"),
            };
        };
        let home = *self.home.get_or_insert(current.index);
        if self.stopped {
            return Plan {
                trajectory: hold(input, n),
                status: PlannerStatus::Done,
                info: PlanInfo::default(),
            };
        }
        // The lane the trajectory is laid in: the target while changing.
        let lane_index = match self.phase {
            Phase::Changing { target, .. } => target,
            _ => home,
        };
        let Some(mut ctx) = Tick::new(input, home, lane_index) else {
            return Plan {
                trajectory: straight_brake(input, PROMPT_STOP_DECEL, n),
                status: PlannerStatus::Blocked,
                info: note("neutral: lane not found, stopping"),
            };
        };
        self.advance(&mut ctx);
        if self.stopped {
            return Plan {
                trajectory: hold(input, n),
                status: PlannerStatus::Done,
                info: PlanInfo::default(),
            };
        }
        // The phase may have switched lanes (a change began or ended).
        let lane_index = match self.phase {
            Phase::Changing { target, .. } => target,
            _ => ctx.home,
        };
        if lane_index != ctx.lane_index
            && let Some(c) = Tick::new(input, ctx.home, lane_index)
        {
            ctx = c;
        }
        // The lanes it occupies: while changing, the origin lane until the
        // box is wholly inside the target lane.
        let occupied: Vec<usize> = match self.phase {
            Phase::Changing { target, .. }
                if input.scene.lane_index() == Some(target) && input.scene.ego.fully_in_lane =>
            {
                vec![target]
            }
            Phase::Changing { target, .. } => vec![ctx.home, target],
            _ => vec![ctx.home],
        };
        let leaders: Vec<(f64, f64)> = occupied
            .iter()
            .filter_map(|&i| ctx.lane_view(i))
            .filter_map(|v| v.lead)
            .map(|l| (l.gap, l.speed))
            .collect();
        let stop = self
            .stop_applies()
            .and(self.stop_at)
            .map(|p| ctx.path.project(&p).s);
        let goal = self.goal(&ctx);
        let profile = speed_profile(
            input.observation.time,
            ctx.rear_s,
            ego.v,
            goal,
            &leaders,
            stop,
            n,
        );
        let lat = match self.phase {
            Phase::Changing {
                anchor, d0, length, ..
            } => LateralBlend {
                s0: ctx.path.project(&anchor).s,
                d0,
                d1: 0.0,
                length,
            },
            _ => LateralBlend {
                s0: ctx.rear_s,
                d0: ctx.rear_d,
                d1: 0.0,
                length: (ego.v * RECENTRE_S).max(10.0),
            },
        };
        let status = match self.phase {
            Phase::Waiting { .. } => PlannerStatus::Blocked,
            Phase::Cruise => PlannerStatus::Done,
            _ => PlannerStatus::Running,
        };
        Plan {
            trajectory: trajectory_along(&ctx.path, &profile, &lat),
            status,
            info: PlanInfo::default(),
        }
    }
}

impl EgoPlanner for NeutralDriver {
    fn name(&self) -> String {
        "neutral".into()
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        self.plan_tick(input)
    }
}

/// One tick's view: the input, the lane the trajectory is laid in and the
/// ego's coordinates on its path.
struct Tick<'a> {
    input: &'a PlanningInput<'a>,
    map: &'a LaneGraph,
    time: f64,
    /// The lane index it drives in.
    home: usize,
    /// The lane index the path follows.
    lane_index: usize,
    path: LanePath,
    /// Rear-axle arc length and offset on the path.
    rear_s: f64,
    rear_d: f64,
}

impl<'a> Tick<'a> {
    fn new(input: &'a PlanningInput<'a>, home: usize, lane_index: usize) -> Option<Tick<'a>> {
        let lane = lane_with_index(input, lane_index)?;
        let ego = &input.observation.ego;
        let center = ego.center(input.vehicle);
        let from_s = input.map.lane(lane).to_frenet(&center).s;
        let v_max = input.scene.speed_limit.max(ego.v);
        let path = LanePath::from_lane(
            input.map,
            lane,
            input.route,
            from_s,
            v_max * HORIZON_S + 60.0,
        );
        let f = path.project(&ego.pose);
        Some(Tick {
            input,
            map: input.map,
            time: input.observation.time,
            home,
            lane_index,
            path,
            rear_s: f.s,
            rear_d: f.d,
        })
    }

    fn limit(&self) -> f64 {
        self.path.speed_limit_at(self.rear_s)
    }

    fn ego_pose(&self) -> Pose {
        self.input.observation.ego.pose
    }

    /// Rear axle to front bumper (m).
    fn vehicle_front(&self) -> f64 {
        self.input.vehicle.rear_axle_to_center + 0.5 * self.input.vehicle.length
    }

    /// The scene's view of the lane with index `index`, if it is the ego's
    /// lane or a neighbour.
    fn lane_view(&self, index: usize) -> Option<&'a LaneView> {
        let scene = self.input.scene;
        [&scene.current, &scene.left, &scene.right]
            .into_iter()
            .filter_map(|v| v.as_ref())
            .find(|v| v.index == index)
    }

    /// Where a lane change to `target` starts: the target centerline point
    /// beside the rear axle, the rear axle's offset from it and the profile
    /// length.
    fn change_anchor(&self, target: usize) -> (Pose, f64, f64) {
        let v = self.input.observation.ego.v.max(0.0);
        let length = (v * CHANGE_TIME_S).max(CHANGE_MIN_LENGTH_M);
        match Tick::new(self.input, self.home, target) {
            Some(t) => (t.path.pose_at(t.rear_s, 0.0, 0.0), t.rear_d, length),
            None => (self.path.pose_at(self.rear_s, 0.0, 0.0), 0.0, length),
        }
    }

    /// Arc length of `pose` on this tick's path when it follows lane
    /// `index` (else on a fresh path along it).
    fn path_s_of(&self, pose: &Pose, index: usize) -> f64 {
        if index == self.lane_index {
            return self.path.project(pose).s;
        }
        Tick::new(self.input, self.home, index).map_or(f64::INFINITY, |t| t.path.project(pose).s)
    }

    /// The rear axle's arc length on the path along lane `index`.
    fn rear_axle_s(&self, index: usize) -> f64 {
        if index == self.lane_index {
            return self.rear_s;
        }
        Tick::new(self.input, self.home, index).map_or(f64::NEG_INFINITY, |t| t.rear_s)
    }

    /// Whether the ego's rear bumper is clear ahead of `agent`'s front
    /// bumper (or the agent is gone).
    fn passed(&self, agent: Option<u32>) -> bool {
        let Some(id) = agent else { return true };
        let Some(a) = self.input.observation.agents.iter().find(|a| a.id == id) else {
            return true;
        };
        let veh = self.input.vehicle;
        let ego_rear = self.rear_s - (0.5 * veh.length - veh.rear_axle_to_center);
        let agent_front = self.path.project(&a.pose).s + 0.5 * a.length;
        ego_rear >= agent_front + PASS_CLEAR_M + PASS_CLEAR_S * a.v.max(0.0)
    }
}

/// The lane with index `index` (from the right) across the road at the
/// ego's current lane.
fn lane_with_index(input: &PlanningInput<'_>, index: usize) -> Option<LaneId> {
    let cur = input.scene.current.as_ref()?;
    input.map.lane_across(cur.lane, index)
}

/// The front half of the gap test: bumper gap at least [`MIN_GAP_M`] and
/// [`MIN_GAP_S`] at the ego's speed, and the ego's IDM braking behind the
/// new leader (speed `lead_v`) at most [`SAFE_BRAKE`].
fn front_gap_ok(ctx: &Tick<'_>, gap: f64, lead_v: f64, goal: f64) -> bool {
    let v = ctx.input.observation.ego.v.max(0.0);
    gap >= MIN_GAP_M.max(MIN_GAP_S * v)
        && HUMAN_IDM.accel(v, goal.max(v), Some((gap, lead_v))) >= -SAFE_BRAKE
}

/// The gap test of a lane change into lane `target` (MOBIL's safety
/// criterion plus minimum gaps): the front half ([`MIN_GAP_M`],
/// [`MIN_GAP_S`], the ego's braking behind its new leader ≤ [`SAFE_BRAKE`])
/// and the rear half: the gap to the new follower at least [`MIN_GAP_M`] and
/// [`MIN_GAP_S`] at its speed, and the braking [`HUMAN_IDM`] would ask of it
/// behind the ego (at its own speed or the limit, whichever is higher, as
/// its desired speed) at most [`SAFE_BRAKE`]. A vehicle alongside has a
/// negative gap and always fails.
fn gap_acceptable(ctx: &Tick<'_>, target: usize, goal: f64) -> bool {
    let Some(view) = ctx.lane_view(target) else {
        return false;
    };
    let v = ctx.input.observation.ego.v.max(0.0);
    let front = view
        .lead
        .is_none_or(|l| front_gap_ok(ctx, l.gap, l.speed, goal));
    let rear = view.rear.is_none_or(|r| {
        let vr = r.speed.max(0.0);
        r.gap >= MIN_GAP_M.max(MIN_GAP_S * vr)
            && HUMAN_IDM.accel(vr, vr.max(view.speed_limit), Some((r.gap, v))) >= -SAFE_BRAKE
    });
    front && rear
}

/// The longitudinal profile over `n` steps of 0.1 s from rear-axle arc
/// length `s0` and speed `v0` at time `t0`: speed keeping towards `goal`
/// ([`SPEED_GAIN`], limited to [`SLOW_DOWN_DECEL`] and IDM's acceleration)
/// less [`HUMAN_IDM`]'s interaction term behind every leader
/// in `leaders` (bumper gap now, speed; forecast at constant speed), and, with
/// a rear-axle stop point `stop`, the stop rule of the module docs.
fn speed_profile(
    t0: f64,
    s0: f64,
    v0: f64,
    goal: f64,
    leaders: &[(f64, f64)],
    stop: Option<f64>,
    n: usize,
) -> Vec<ProfilePoint> {
    let idm = HUMAN_IDM;
    let mut out = Vec::with_capacity(n + 1);
    let (mut s, mut v) = (s0, v0.max(0.0));
    for k in 0..=n {
        let tau = k as f64 * DT;
        let free = (SPEED_GAIN * (goal - v)).clamp(-SLOW_DOWN_DECEL, idm.max_accel);
        let mut a = leaders.iter().fold(free, |a, &(gap, vl)| {
            let gap_now = gap + vl.max(0.0) * tau - (s - s0);
            // IDM's interaction term on top of the free-road speed keeping.
            let v0 = goal.max(v);
            let interaction = idm.accel(v, v0, None) - idm.accel(v, v0, Some((gap_now, vl)));
            a.min(free - interaction)
        });
        if let Some(s_stop) = stop {
            a = a.min(stop_accel(s_stop - s, v));
        }
        if v <= 0.0 && a < 0.0 {
            a = 0.0;
        }
        out.push(ProfilePoint {
            t: t0 + tau,
            s,
            v,
            a,
        });
        let v_next = (v + a * DT).max(0.0);
        s += 0.5 * (v + v_next) * DT;
        v = v_next;
    }
    out
}

/// The acceleration the stop rule allows `left` metres short of the stop
/// point at speed `v`: free (+∞) until the constant deceleration that ends
/// there, v²/(2·left), reaches [`BRAKE_ONSET`], then that deceleration, at
/// most [`PLACE_MAX_BRAKE`]; at or past the point, the hardest stop braking
/// (or standstill).
fn stop_accel(left: f64, v: f64) -> f64 {
    if left <= 0.05 {
        return if v > 0.0 { -PLACE_MAX_BRAKE } else { 0.0 };
    }
    let need = v * v / (2.0 * left);
    if need >= BRAKE_ONSET {
        -need.min(PLACE_MAX_BRAKE)
    } else {
        f64::INFINITY
    }
}

/// A trajectory that stays at the current pose at standstill.
fn hold(input: &PlanningInput<'_>, n: usize) -> Trajectory {
    let t0 = input.observation.time;
    let pose = input.observation.ego.pose;
    Trajectory::new(
        (0..=n)
            .map(|k| TrajectoryPoint {
                t: t0 + k as f64 * DT,
                pose,
                v: 0.0,
                a: 0.0,
                curvature: 0.0,
            })
            .collect(),
    )
}

/// Braking to a stop along the current heading (off the map).
fn straight_brake(input: &PlanningInput<'_>, decel: f64, n: usize) -> Trajectory {
    let t0 = input.observation.time;
    let ego = &input.observation.ego;
    let (mut s, mut v) = (0.0, ego.v.max(0.0));
    Trajectory::new(
        (0..=n)
            .map(|k| {
                let a = if v > 0.0 { -decel } else { 0.0 };
                let p = TrajectoryPoint {
                    t: t0 + k as f64 * DT,
                    pose: ego.pose.advanced(s),
                    v,
                    a,
                    curvature: 0.0,
                };
                let v_next = (v + a * DT).max(0.0);
                s += 0.5 * (v + v_next) * DT;
                v = v_next;
                p
            })
            .collect(),
    )
}

fn note(text: &str) -> PlanInfo {
    PlanInfo {
        note: Some(text.into()),
        ..PlanInfo::default()
    }
}

/// A closed-loop run of the neutral driver: its history and what it did
/// with each step.
#[derive(Debug, Clone)]
pub struct NeutralRun {
    /// The run's history, to be judged.
    pub history: History,
    /// One entry per step begun, in order.
    pub steps: Vec<StepOutcome>,
}

/// Runs `planner` in closed loop on `scenario` to its horizon: agents as
/// recorded (`LogThenIdm`: reactive), the LQR tracker, no safety layer.
fn drive(scenario: &Arc<Scenario>, map: &Arc<LaneGraph>, planner: &mut dyn EgoPlanner) -> History {
    let mut sim = Simulation::new(scenario.clone(), map.clone(), TrafficMode::AsRecorded);
    let mut lp = ClosedLoop::new(None, LqrTracker::new(LqrConfig::nuplan()), planner.name());
    while lp.tick(&mut sim, planner).is_some() {}
    sim.into_history()
}

/// Drives the label `steps` of `intents` with the [`NeutralDriver`] in
/// closed loop on `scenario` (already instantiated for the pair's start
/// lane) and returns the history and the per-step outcomes.
pub fn neutral_drive(
    scenario: &Arc<Scenario>,
    map: &Arc<LaneGraph>,
    steps: &[LabelStep],
    intents: &[IntentSpec],
    overtake_agent: Option<u32>,
) -> NeutralRun {
    let mut driver = NeutralDriver::new(steps, intents, &scenario.pois, overtake_agent);
    let history = drive(scenario, map, &mut driver);
    NeutralRun {
        history,
        steps: driver.outcomes().to_vec(),
    }
}

/// [`neutral_drive`], keeping only the history: what is judged.
pub fn neutral_run(
    scenario: &Arc<Scenario>,
    map: &Arc<LaneGraph>,
    steps: &[LabelStep],
    intents: &[IntentSpec],
    overtake_agent: Option<u32>,
) -> History {
    neutral_drive(scenario, map, steps, intents, overtake_agent).history
}

/// The histories of the two instruction-blind baselines on a pair's
/// scenario, for the non-trivial filter.
#[derive(Debug, Clone)]
pub struct BaselineRuns {
    /// Log replay (the expert's trajectory, tracked).
    pub log_replay: History,
    /// nuPlan's IDM planner towards the lane's limit.
    pub idm: History,
}

/// Runs log replay and the IDM planner in closed loop on `scenario`, like
/// [`neutral_run`] (agents as recorded, LQR tracker, no safety layer).
pub fn baseline_runs(scenario: &Arc<Scenario>, map: &Arc<LaneGraph>) -> BaselineRuns {
    BaselineRuns {
        log_replay: drive(scenario, map, &mut LogReplay::default()),
        idm: drive(scenario, map, &mut IdmPlanner::default()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::test_scenes::{WIDTH, car, scenario};
    use point_schedule_dsl::intent::Intent;
    use point_schedule_dsl::label::{RoadContext, expand};
    use point_sim::{AgentState, VehicleParams};
    use std::collections::BTreeMap;

    fn label(intents: &[IntentSpec], lane: usize) -> Vec<LabelStep> {
        let kinds: Vec<Intent> = intents.iter().map(|i| i.intent).collect();
        expand(
            &kinds,
            RoadContext {
                lane_count: 3,
                ego_lane: lane,
            },
        )
        .unwrap()
    }

    /// The ego's box centre at step `k`.
    fn centre(h: &History, k: usize) -> Pose {
        h.observations[k].ego.center(&h.vehicle)
    }

    fn assert_no_collision(h: &History) {
        for o in &h.observations {
            let ego = o.ego.bounding_box(&h.vehicle);
            for a in &o.agents {
                assert!(
                    !ego.intersects(&a.bounding_box()),
                    "collision with agent {} at t = {:.1}",
                    a.id,
                    o.time
                );
            }
        }
    }

    fn step_at(h: &History, t: f64) -> usize {
        (t / h.dt).round() as usize
    }

    #[test]
    fn stop_rule_brakes_only_when_needed_and_bounded() {
        // 10 m/s, 100 m short: v²/(2·100) = 0.5 < 1.5, no constraint.
        assert_eq!(stop_accel(100.0, 10.0), f64::INFINITY);
        // 20 m short: 100/40 = 2.5 m/s².
        assert!((stop_accel(20.0, 10.0) + 2.5).abs() < 1e-12);
        // 10 m short: 5 m/s² needed, capped at 4.
        assert_eq!(stop_accel(10.0, 10.0), -PLACE_MAX_BRAKE);
        // Past the point at standstill: stays.
        assert_eq!(stop_accel(-1.0, 0.0), 0.0);
    }

    #[test]
    fn speed_profile_follows_the_human_idm() {
        // Free road at 10 m/s towards 20: 0.5 · 10 = 5, capped at 1.5.
        let p = speed_profile(0.0, 0.0, 10.0, 20.0, &[], None, 40);
        assert!((p[0].a - 1.5).abs() < 1e-12);
        assert_eq!(p.len(), 41);
        assert!((p[40].t - HORIZON_S).abs() < 1e-9);
        // 1 m/s short of the goal: 0.5 m/s², not IDM's
        // 1.5 · (1 − (19/20)⁴) = 0.278 m/s².
        let p = speed_profile(0.0, 0.0, 19.0, 20.0, &[], None, 40);
        assert!((p[0].a - 0.5).abs() < 1e-12);
        // 30 m/s towards 15: 0.5 · (−15) = −7.5, limited to −1.5.
        let p = speed_profile(0.0, 0.0, 30.0, 15.0, &[], None, 40);
        assert!((p[0].a + SLOW_DOWN_DECEL).abs() < 1e-12);
        assert!((p[40].v - (30.0 - 1.5 * 4.0)).abs() < 1e-9);
        // Behind a leader at 10 m/s, 22 m ahead, at 10 m/s:
        // s* = 2 + 15 = 17, interaction 1.5 · (17/22)², so
        // a = 1.5 − 1.5 · (17/22)² = 0.6043...
        let p = speed_profile(0.0, 0.0, 10.0, 20.0, &[(22.0, 10.0)], None, 40);
        let expect = 1.5 - 1.5 * (17.0f64 / 22.0).powi(2);
        assert!((p[0].a - expect).abs() < 1e-12, "{}", p[0].a);
        // A stop point 25 m ahead at 10 m/s: 100/50 = 2 m/s² from the start,
        // and it ends at standstill just short of the point.
        let p = speed_profile(0.0, 0.0, 10.0, 20.0, &[], Some(25.0), 60);
        assert!((p[0].a + 2.0).abs() < 1e-12);
        let last = p.last().unwrap();
        assert!(last.v < 0.05 && last.s <= 25.0 && last.s > 24.0, "{last:?}");
    }

    #[test]
    fn empty_road_left_change_ends_centred_in_lane_1() {
        let (sc, map) = scenario(20.0, 0, 20.0, vec![], vec![], 20.0);
        let intents = [IntentSpec::plain(Intent::ChangeLeft)];
        let run = neutral_drive(&sc, &map, &label(&intents, 0), &intents, None);
        let h = &run.history;
        assert_eq!(h.observations.len(), 201);
        let o = &run.steps[0];
        assert_eq!(o.end, StepEnd::Done, "{o:?}");
        // The gap is free from the start: it moves after the 0.5 s look.
        assert!((o.acted_s.unwrap() - GAP_HOLD_S).abs() < 1e-9, "{o:?}");
        // Centred within the profile's 4.5 s plus 2 s of tracking lag.
        let took = o.ended_s.unwrap() - o.acted_s.unwrap();
        assert!(took <= CHANGE_TIME_S + 2.0, "took {took} s");
        for k in step_at(h, o.ended_s.unwrap())..h.observations.len() {
            assert!(
                (centre(h, k).y - WIDTH).abs() < 0.35,
                "t = {}",
                k as f64 * DT
            );
        }
        assert!(run.steps.len() == 1);
        assert_no_collision(h);
    }

    #[test]
    fn a_car_alongside_delays_the_change_until_it_has_passed() {
        // Ego at 20 m/s (the limit) in lane 0; a car in lane 1 alongside
        // (centres level) at 24 m/s.
        let ego_centre = 50.0 + VehicleParams::default().rear_axle_to_center;
        let (sc, map) = scenario(
            20.0,
            0,
            20.0,
            vec![car(7, 1, ego_centre, 24.0, 20.0)],
            vec![],
            20.0,
        );
        let intents = [IntentSpec::plain(Intent::ChangeLeft)];
        let run = neutral_drive(&sc, &map, &label(&intents, 0), &intents, None);
        let h = &run.history;
        let o = &run.steps[0];
        assert_eq!(o.end, StepEnd::Done, "{o:?}");
        let start = o.acted_s.unwrap();
        assert!(start > 1.0, "moved at {start} s with the car alongside");
        // At the moment it starts moving, the car is ahead by a real gap.
        let k = step_at(h, start);
        let obs = &h.observations[k];
        let ego_front = centre(h, k).x + 0.5 * h.vehicle.length;
        let other = obs.agents.iter().find(|a| a.id == 7).unwrap();
        let gap = other.pose.x - 0.5 * other.length - ego_front;
        assert!(gap >= MIN_GAP_M, "gap {gap} m at t = {start}");
        // And the ego ends centred in lane 1.
        assert!((centre(h, h.observations.len() - 1).y - WIDTH).abs() < 0.35);
        assert_no_collision(h);
    }

    #[test]
    fn a_stop_at_a_named_place_ends_at_the_place_with_a_follower_behind() {
        // Ego at 15 m/s; the pharmacy at s = 250 m on lane 0; a follower
        // 30 m behind whose log would drive on at 15 m/s (it reacts).
        let pois = vec![PointOfInterest {
            name: "pharmacy".into(),
            lane: LaneId(0),
            s: 250.0,
        }];
        let follower = car(3, 0, 50.0 - 30.0, 15.0, 25.0);
        let (sc, map) = scenario(15.0, 0, 15.0, vec![follower], pois, 25.0);
        let intents = [IntentSpec {
            intent: Intent::Stop,
            place: Some("pharmacy".into()),
            target_speed_mps: None,
        }];
        let run = neutral_drive(&sc, &map, &label(&intents, 0), &intents, None);
        let h = &run.history;
        let o = &run.steps[0];
        assert_eq!(o.end, StepEnd::Done, "{o:?}");
        // It drove on at the limit before braking: at 15 m/s the onset
        // (1.5 m/s²) is 15²/3 = 75 m before the place; the front bumper
        // starts at 50 + 1.461 + 2.588 = 54.05 m, so braking begins after
        // (250 − 54.05 − 75) / 15 ≈ 8.1 s (seen in the measured
        // acceleration a little later).
        let onset = o.acted_s.unwrap();
        assert!((7.5..9.0).contains(&onset), "braked at {onset} s");
        let last = h.observations.len() - 1;
        let front = centre(h, last).x + 0.5 * h.vehicle.length;
        // Within 1.5 m: the 0.2 s acceleration lag lets the car run on a
        // little once braking starts.
        assert!((front - 250.0).abs() < 1.5, "front bumper at {front}");
        // Stopped from then on.
        for k in step_at(h, o.ended_s.unwrap())..=last {
            assert!(
                h.observations[k].ego.v < 0.15,
                "moving at t = {}",
                k as f64 * DT
            );
        }
        assert_no_collision(h);
    }

    #[test]
    fn a_stated_target_speed_is_reached_and_held() {
        let (sc, map) = scenario(27.0, 1, 18.0, vec![], vec![], 20.0);
        let intents = [IntentSpec {
            intent: Intent::Accelerate,
            place: None,
            target_speed_mps: Some(24.0),
        }];
        let run = neutral_drive(&sc, &map, &label(&intents, 1), &intents, None);
        let h = &run.history;
        let o = &run.steps[0];
        assert_eq!(o.end, StepEnd::Done, "{o:?}");
        for k in step_at(h, o.ended_s.unwrap())..h.observations.len() {
            let v = h.observations[k].ego.v;
            assert!((v - 24.0).abs() < 0.5, "v = {v} at t = {}", k as f64 * DT);
        }
        // Still in lane 1.
        assert!((centre(h, h.observations.len() - 1).y - WIDTH).abs() < 0.3);
    }

    #[test]
    fn an_overtake_passes_the_slow_car_and_returns_to_the_lane() {
        // Ego at 14 m/s in lane 0, a slow car at 10 m/s 30 m ahead
        // (bumper to bumper), limit 25 m/s.
        let veh = VehicleParams::default();
        let ego_front = 50.0 + veh.rear_axle_to_center + 0.5 * veh.length;
        let slow = car(5, 0, ego_front + 30.0 + 2.25, 10.0, 30.0);
        let (sc, map) = scenario(25.0, 0, 14.0, vec![slow], vec![], 30.0);
        let intents = [IntentSpec::plain(Intent::Overtake)];
        let steps = label(&intents, 0);
        assert_eq!(steps.len(), 3);
        let run = neutral_drive(&sc, &map, &steps, &intents, Some(5));
        let h = &run.history;
        assert_eq!(run.steps.len(), 3, "{:?}", run.steps);
        for o in &run.steps {
            assert_eq!(o.end, StepEnd::Done, "{o:?}");
        }
        let last = h.observations.len() - 1;
        let c = centre(h, last);
        assert!(c.y.abs() < 0.35, "ends at y = {}", c.y);
        let other = h.observations[last]
            .agents
            .iter()
            .find(|a| a.id == 5)
            .unwrap();
        let ego_rear = c.x - 0.5 * veh.length;
        assert!(ego_rear > other.pose.x + 0.5 * other.length, "not ahead");
        assert_no_collision(h);
    }

    #[test]
    fn baselines_run_to_the_horizon() {
        let (sc, map) = scenario(20.0, 0, 20.0, vec![], vec![], 5.0);
        let mut s = (*sc).clone();
        s.expert = Some(
            (0..=50)
                .map(|k| AgentState {
                    pose: Pose::new(50.0 + 20.0 * k as f64 * DT, 0.0, 0.0),
                    v: 20.0,
                })
                .collect(),
        );
        let runs = baseline_runs(&Arc::new(s), &map);
        assert_eq!(runs.log_replay.observations.len(), 51);
        assert_eq!(runs.idm.observations.len(), 51);
        // Log replay follows the expert: 100 m in 5 s.
        let x = runs.log_replay.observations[50].ego.pose.x;
        assert!((x - 150.0).abs() < 1.0, "{x}");
    }

    /// Runs the neutral driver over real dataset pairs and prints the
    /// median wall time per run. `cargo test --release -p point-bench --lib
    /// neutral_real_pairs -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn neutral_real_pairs_timing() {
        use crate::dataset::location::repository_data_dir;
        use crate::dataset::{instantiate, load_pairs, load_scenario};
        let dir = repository_data_dir();
        let pairs = load_pairs(&dir).unwrap();
        let mut times = Vec::new();
        let mut by_class: BTreeMap<String, usize> = BTreeMap::new();
        for pair in pairs.iter().step_by(pairs.len() / 24) {
            let base = load_scenario(&dir, &pair.scenario).unwrap();
            let sc = Arc::new(instantiate(&base, pair.ego_lane).unwrap());
            let map = Arc::new(sc.build_map().unwrap());
            let intents = IntentSpec::with_params(
                &pair.intents,
                pair.params.target_speed_mps,
                pair.params.poi.as_deref(),
            );
            let steps = expand(
                &pair.intents,
                RoadContext {
                    lane_count: pair.lane_count,
                    ego_lane: pair.ego_lane,
                },
            )
            .unwrap();
            let t0 = std::time::Instant::now();
            let run = neutral_drive(&sc, &map, &steps, &intents, pair.overtake_agent);
            times.push(t0.elapsed().as_secs_f64());
            assert_eq!(run.history.observations.len() as u32, sc.steps() + 1);
            let ends: Vec<_> = run.steps.iter().map(|o| o.end).collect();
            println!(
                "{} {} {:?}: {:?}",
                pair.id, pair.scenario, pair.intents, ends
            );
            let done = run.steps.len() == steps.len()
                && ends
                    .iter()
                    .all(|e| matches!(e, StepEnd::Done | StepEnd::TimedOut));
            *by_class
                .entry(if done { "done" } else { "not done" }.into())
                .or_default() += 1;
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{} runs, median {:.1} ms, max {:.1} ms, {by_class:?}",
            times.len(),
            times[times.len() / 2] * 1e3,
            times[times.len() - 1] * 1e3
        );
    }
}
