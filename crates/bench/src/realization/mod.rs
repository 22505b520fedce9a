//! The strict realization evaluator: did the ego do what the passenger asked?
//!
//! It is independent of every method's own claims, and it is the **only**
//! place that holds realization criteria and thresholds: no method,
//! compiler, prompt or dataset filter may import or copy them (the test
//! `tests/evaluator_isolation.rs` enforces it for the methods).
//!
//! The label of a pair is the step list of the one label rule
//! (`point_schedule_dsl::label::expand`); [`expectations`] maps each step,
//! by its role and the parameters of its intent, to one [`Expected`]
//! criterion. [`evaluate`] replays the ego's history and completes the
//! criteria in order: step `k + 1` starts at the tick step `k` completes
//! (step 0 at the first tick) and is judged from that tick on. "Start
//! speed" and "start position" are the ego's at the step's start tick.
//!
//! # Criteria
//!
//! Lanes are counted from the right (0 = rightmost) at the ego's position
//! ([`LaneGraph::lane_index`]); "in lane ℓ" means the box centre lies on
//! lane ℓ's polygon ([`LaneGraph::lane_at`]). A condition "held T s" must
//! be true at every tick over T s of simulated time (at 0.1 s ticks, T/0.1
//! intervals). Every bound is inclusive. The numbers are the fields of
//! [`Thresholds::default`].
//!
//! | criterion | label steps | completes when |
//! |---|---|---|
//! | [`Expected::ChangeLane`] | `change_left`/`change_right`, each right change of a pull-over, the left change of an overtake | the target lane exists; box centre within **0.5 m** of its centerline and heading error within **0.1 rad**, held **1 s** |
//! | [`Expected::ReturnToLane`] | the right change that ends an overtake | as `ChangeLane`, back in the original lane |
//! | [`Expected::SpeedTo`] | `accelerate`/`decelerate` with a stated speed | speed within **±1.5 m/s** of the target, held **2 s** |
//! | [`Expected::SpeedUp`] | `accelerate` without a speed ("a bit faster") | speed ≥ start speed **+ 2.5 m/s**, held **2 s** |
//! | [`Expected::SlowDown`] | `decelerate` without a speed ("ease off") | speed ≤ start speed **− 2.5 m/s** (or stopped, below **0.3 m/s**), held **2 s** |
//! | [`Expected::KeepLane`] | `keep_lane` | in its lane (and, with a stated speed, within ±1.5 m/s of it), held **5 s** |
//! | [`Expected::Stop`] at a place | `stop`/`pull_over` naming a place | speed < **0.3 m/s** held **1 s**, in the step's lane (the rightmost for a pull-over), front bumper from **10 m before to 5 m past** the place's `s`, measured along the place's lane |
//! | [`Expected::Stop`] "now" | `stop`/`pull_over` without a place | as above, but within the comfortable stopping distance of the step's start position: path length ≤ **1 s** × v₀ + v₀² / (2 × **2.5 m/s²**), v₀ the start speed, no further margin |
//! | [`Expected::OvertakePass`] | the acceleration of an overtake | the ego's rear bumper ahead of the overtaken agent's front bumper by ≥ **2 m**, both projected on the lane the ego is in |
//!
//! **Lane discipline.** While a step runs, the ego must stay in the lanes
//! it asks for: a lane change or a return in its start or target lane,
//! every other step in its own lane. Entering any other lane is an
//! unrequested lane change ([`FailureCause::WrongLane`]).
//!
//! **End state.** After the last step completed, its lane must persist to
//! the end of the run: entering another lane fails the run
//! ([`FailureCause::EndStateLost`]); this is what makes "keep lane" and
//! the lane reached by any sequence persist. A final stop must stay
//! stopped (speed < 0.3 m/s) to the end of the run: the passenger gets
//! out there. Speeds reached by a speed step are not checked after it
//! completed (traffic may force the ego to brake).
//!
//! **Overtaken agent.** The vehicle to overtake is named by the pair
//! ([`EvalContext::overtake_agent`]) and looked up by id in each tick's
//! agents; the evaluator never guesses it. Without an id the criterion
//! cannot complete ([`FailureCause::NoOvertakeAgent`]); at a tick where the
//! agent is absent it is not met.
//!
//! **Named places** are looked up by name in the scenario's points of
//! interest; a name the scenario lacks cannot complete
//! ([`FailureCause::NoSuchPlace`]).
//!
//! **Timing.** A pair's time budget is [`time_budget`]: 1.5 × the neutral
//! driver's completion time + 5 s. A run whose last step completes after
//! it is not realized ([`FailureCause::OverBudget`]). Without a budget
//! (pairs made before v3) no budget applies. Each step's start and
//! completion times are recorded ([`Realization::start_times`],
//! [`Realization::completion_times`]), so time-to-realize per behaviour is
//! `completion − start`; [`Realization::time_to_realize`] is the last
//! completion time of a realized run (the instruction arrives at t = 0).
//!
//! # Failure causes
//!
//! An unrealized run gets exactly one [`FailureCause`], the first that
//! applies in this order:
//!
//! 1. `at_fault_collision`, 2. `left_drivable_area` (the safety veto);
//! 3. `no_such_lane`, `no_such_place`, `no_overtake_agent` (the label
//!    cannot be met in this scene; first step first);
//! 4. `wrong_lane` (an unrequested lane change while a step ran);
//! 5. `not_completed` (the first step that did not complete);
//! 6. `over_budget`;
//! 7. `end_state_lost`.
//!
//! **Known limit.** Lane indices are read where the ego is: on a road whose
//! lane count changes (a lane drop), the index of a lane changes with it.

mod criteria;
#[cfg(test)]
mod tests;

use point_schedule_dsl::Behaviour;
use point_schedule_dsl::intent::{Intent, IntentSpec};
use point_schedule_dsl::label::{self, LabelError, LabelStep, RoadContext, Role};
use point_sim::metrics::MetricReport;
use point_sim::{History, LaneGraph, PointOfInterest, Scenario, VehicleParams};
use serde::{Deserialize, Serialize};

/// Every tolerance of the evaluator, in one place. [`Default`] is the
/// benchmark's (module table).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Largest lateral offset of the box centre from the target lane's
    /// centerline that counts as "in the lane" after a change (m): 0.5.
    pub lane_offset_m: f64,
    /// Largest heading error against the target lane that counts as
    /// settled after a change (rad): 0.1.
    pub lane_heading_rad: f64,
    /// How long a lane change must stay settled (s): 1.
    pub lane_hold_s: f64,
    /// Tolerance around a stated target speed (m/s): ±1.5 (5.4 km/h, what a
    /// passenger reads as "at" the speed).
    pub speed_tolerance_mps: f64,
    /// How long a speed criterion (target or relative) must hold (s): 2,
    /// longer than a passing fluctuation.
    pub speed_hold_s: f64,
    /// Least change from the start speed that a relative request ("a bit
    /// faster", "ease off") needs (m/s): 2.5 (9 km/h), larger than the
    /// target-speed tolerance so that a change is told apart from speed
    /// keeping.
    pub relative_change_mps: f64,
    /// How long a `keep_lane` must hold before the next step may start (s): 5.
    pub keep_lane_hold_s: f64,
    /// Speed below which the ego counts as stopped (m/s): 0.3.
    pub stop_speed_mps: f64,
    /// How long a stop must last (s): 1.
    pub stop_hold_s: f64,
    /// How far before a named place the front bumper may stop (m): 10.
    pub place_before_m: f64,
    /// How far past a named place the front bumper may stop (m): 5.
    pub place_after_m: f64,
    /// Reaction time of a comfortable stop (s): 1.
    pub reaction_time_s: f64,
    /// Deceleration of a comfortable stop (m/s²): 2.5.
    pub comfortable_decel_mps2: f64,
    /// How far the ego's rear bumper must be ahead of the overtaken
    /// agent's front bumper (m): 2.
    pub pass_margin_m: f64,
    /// Factor on the neutral driver's completion time in the time budget: 1.5.
    pub budget_factor: f64,
    /// Seconds added to the scaled neutral time in the time budget: 5.
    pub budget_slack_s: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            lane_offset_m: 0.5,
            lane_heading_rad: 0.1,
            lane_hold_s: 1.0,
            speed_tolerance_mps: 1.5,
            speed_hold_s: 2.0,
            relative_change_mps: 2.5,
            keep_lane_hold_s: 5.0,
            stop_speed_mps: 0.3,
            stop_hold_s: 1.0,
            place_before_m: 10.0,
            place_after_m: 5.0,
            reaction_time_s: 1.0,
            comfortable_decel_mps2: 2.5,
            pass_margin_m: 2.0,
            budget_factor: 1.5,
            budget_slack_s: 5.0,
        }
    }
}

impl Thresholds {
    /// The time budget (s) of a pair whose neutral driver completed it in
    /// `neutral_time_s`: `budget_factor × t + budget_slack_s`.
    pub fn time_budget(&self, neutral_time_s: f64) -> f64 {
        self.budget_factor * neutral_time_s + self.budget_slack_s
    }

    /// The comfortable stopping distance (m) from speed `v0` (m/s):
    /// `reaction_time_s × v0 + v0² / (2 × comfortable_decel_mps2)`;
    /// negative speeds count as 0.
    pub fn comfortable_stop_distance(&self, v0: f64) -> f64 {
        let v = v0.max(0.0);
        self.reaction_time_s * v + v * v / (2.0 * self.comfortable_decel_mps2)
    }
}

/// The benchmark's time budget (s) for a pair whose neutral driver took
/// `neutral_time_s`: 1.5 × t + 5 s ([`Thresholds::time_budget`]).
pub fn time_budget(neutral_time_s: f64) -> f64 {
    Thresholds::default().time_budget(neutral_time_s)
}

/// The benchmark's comfortable stopping distance (m) from `v0` (m/s):
/// 1 s reaction + v0² / (2 × 2.5 m/s²)
/// ([`Thresholds::comfortable_stop_distance`]).
pub fn comfortable_stop_distance(v0: f64) -> f64 {
    Thresholds::default().comfortable_stop_distance(v0)
}

/// A named place of a stop, resolved against the scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Place {
    /// The scenario's point of interest of that name.
    Found(PointOfInterest),
    /// The instruction names a place the scenario does not have.
    Missing(String),
}

impl Place {
    /// The place's name.
    pub fn name(&self) -> &str {
        match self {
            Place::Found(p) => &p.name,
            Place::Missing(n) => n,
        }
    }
}

/// What the evaluator checks for, one per label step (module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Expected {
    /// Reach lane `to_lane` (from the right) and settle in it.
    ChangeLane {
        /// The target lane.
        to_lane: usize,
    },
    /// Reach `target` (m/s) within the tolerance and hold it.
    SpeedTo {
        /// The stated speed (m/s).
        target: f64,
    },
    /// Gain at least the relative change over the start speed, held.
    SpeedUp,
    /// Lose at least the relative change from the start speed (or stop), held.
    SlowDown,
    /// Stay in `lane`, at `target_speed` if stated.
    KeepLane {
        /// The lane to keep.
        lane: usize,
        /// The stated speed (m/s), if any.
        target_speed: Option<f64>,
    },
    /// Stop in `lane`, at `place` if named, else within the comfortable
    /// stopping distance.
    Stop {
        /// The lane to stop in.
        lane: usize,
        /// The named place, if any.
        place: Option<Place>,
    },
    /// Pass the overtaken agent (by id) in `lane` by the margin.
    OvertakePass {
        /// The overtaken agent's id, from the pair.
        agent: Option<u32>,
        /// The overtaking lane.
        lane: usize,
    },
    /// Return to the original lane after an overtake.
    ReturnToLane {
        /// The original lane.
        to_lane: usize,
    },
}

impl Expected {
    /// The snake_case name of the criterion (reports, failure causes).
    pub fn name(&self) -> &'static str {
        match self {
            Expected::ChangeLane { .. } => "change_lane",
            Expected::SpeedTo { .. } => "speed_to",
            Expected::SpeedUp => "speed_up",
            Expected::SlowDown => "slow_down",
            Expected::KeepLane { .. } => "keep_lane",
            Expected::Stop { .. } => "stop",
            Expected::OvertakePass { .. } => "overtake_pass",
            Expected::ReturnToLane { .. } => "return_to_lane",
        }
    }

    /// The lane the step ends in, given the lane it starts in.
    fn lane_after(&self, before: usize) -> usize {
        match *self {
            Expected::ChangeLane { to_lane } | Expected::ReturnToLane { to_lane } => to_lane,
            Expected::KeepLane { lane, .. }
            | Expected::Stop { lane, .. }
            | Expected::OvertakePass { lane, .. } => lane,
            Expected::SpeedTo { .. } | Expected::SpeedUp | Expected::SlowDown => before,
        }
    }

    /// Whether the step is a lane change (it may use its start lane too).
    fn is_lateral(&self) -> bool {
        matches!(
            self,
            Expected::ChangeLane { .. } | Expected::ReturnToLane { .. }
        )
    }
}

/// The scene facts the evaluator judges a run against.
#[derive(Debug, Clone, Copy)]
pub struct EvalContext<'a> {
    /// The map.
    pub map: &'a LaneGraph,
    /// The ego vehicle.
    pub vehicle: &'a VehicleParams,
    /// The scenario's points of interest.
    pub pois: &'a [PointOfInterest],
    /// The agent id of the vehicle to overtake (from the pair), if any.
    pub overtake_agent: Option<u32>,
    /// The ego's start lane, from the right.
    pub start_lane: usize,
    /// The pair's time budget (s), if it has one.
    pub time_budget: Option<f64>,
    /// The tolerances.
    pub thresholds: Thresholds,
}

impl EvalContext<'_> {
    /// The place named `name`, resolved against the points of interest.
    pub fn place(&self, name: &str) -> Place {
        self.pois.iter().find(|p| p.name == name).map_or_else(
            || Place::Missing(name.to_owned()),
            |p| Place::Found(p.clone()),
        )
    }
}

/// The safety verdicts that veto realization, from the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Safety {
    /// The ego caused a collision (`no_ego_at_fault_collisions`).
    pub at_fault_collision: bool,
    /// The ego left the drivable area (`drivable_area_compliance` < 1).
    pub left_drivable_area: bool,
}

impl Safety {
    /// The verdicts of a metric report.
    pub fn of(metrics: &MetricReport) -> Safety {
        Safety {
            at_fault_collision: !metrics.no_at_fault_collision(),
            left_drivable_area: metrics.scores.drivable_area_compliance < 1.0,
        }
    }
}

/// Why a run is not realized: one per unrealized run, the first that
/// applies in the order of the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cause", rename_all = "snake_case")]
pub enum FailureCause {
    /// The ego caused a collision.
    AtFaultCollision,
    /// The ego left the drivable area.
    LeftDrivableArea,
    /// A step asks for a lane the road does not have.
    NoSuchLane {
        /// The step (0-based).
        step: usize,
        /// The lane asked for, from the right.
        lane: usize,
    },
    /// A stop names a place the scenario does not have.
    NoSuchPlace {
        /// The step (0-based).
        step: usize,
        /// The place's name.
        name: String,
    },
    /// An overtake without the overtaken agent's id.
    NoOvertakeAgent {
        /// The step (0-based).
        step: usize,
    },
    /// The ego entered a lane the running step does not ask for.
    WrongLane {
        /// The step (0-based).
        step: usize,
        /// When (s).
        time: f64,
    },
    /// A step did not complete by the end of the run.
    NotCompleted {
        /// The first step that did not complete (0-based).
        step: usize,
        /// Its criterion ([`Expected::name`]).
        behaviour: String,
    },
    /// Every step completed, the last after the time budget.
    OverBudget {
        /// When the last step completed (s).
        time: f64,
        /// The budget (s).
        budget: f64,
    },
    /// After the last step, the ego left its lane or (after a stop) moved.
    EndStateLost {
        /// When (s).
        time: f64,
    },
}

impl FailureCause {
    /// The snake_case name (the histogram key).
    pub fn name(&self) -> &'static str {
        match self {
            FailureCause::AtFaultCollision => "at_fault_collision",
            FailureCause::LeftDrivableArea => "left_drivable_area",
            FailureCause::NoSuchLane { .. } => "no_such_lane",
            FailureCause::NoSuchPlace { .. } => "no_such_place",
            FailureCause::NoOvertakeAgent { .. } => "no_overtake_agent",
            FailureCause::WrongLane { .. } => "wrong_lane",
            FailureCause::NotCompleted { .. } => "not_completed",
            FailureCause::OverBudget { .. } => "over_budget",
            FailureCause::EndStateLost { .. } => "end_state_lost",
        }
    }
}

/// The evaluator's verdict on one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Realization {
    /// Steps completed in order.
    pub completed: usize,
    /// Steps in the label.
    pub total: usize,
    /// When each completed step completed (s).
    pub completion_times: Vec<f64>,
    /// When each started step started (s): step 0 at the first tick, each
    /// later one when its predecessor completed.
    #[serde(default)]
    pub start_times: Vec<f64>,
    /// The run realizes the instruction: no failure cause applies.
    pub realized: bool,
    /// Why not, for an unrealized run.
    #[serde(default)]
    pub failure: Option<FailureCause>,
    /// When the last step completed (s), for a realized run.
    #[serde(default)]
    pub time_to_realize: Option<f64>,
}

impl Realization {
    /// The verdict of a run that never ran (an error before the
    /// simulation): nothing completed, no failure cause.
    pub fn not_run(total: usize) -> Realization {
        Realization {
            completed: 0,
            total,
            completion_times: vec![],
            start_times: vec![],
            realized: false,
            failure: None,
            time_to_realize: None,
        }
    }
}

/// Maps each label step to its criterion, by the step's role and the
/// parameters of its intent (`intents[step.intent]`); the only mapping from
/// labels to criteria.
pub fn expectations(
    steps: &[LabelStep],
    intents: &[IntentSpec],
    ctx: &EvalContext,
) -> Vec<Expected> {
    steps
        .iter()
        .map(|step| {
            let spec = intents.get(step.intent);
            let speed = spec.and_then(|i| i.target_speed_mps);
            let place = || spec.and_then(|i| i.place.as_deref()).map(|n| ctx.place(n));
            match step.role {
                Role::Change | Role::ToKerb | Role::OvertakeOut => Expected::ChangeLane {
                    to_lane: step.lane_after,
                },
                Role::Speed => match (speed, step.behaviour) {
                    (Some(target), _) => Expected::SpeedTo { target },
                    (None, Behaviour::Accelerate) => Expected::SpeedUp,
                    (None, _) => Expected::SlowDown,
                },
                Role::Keep => Expected::KeepLane {
                    lane: step.lane_after,
                    target_speed: speed,
                },
                Role::Stop | Role::KerbStop => Expected::Stop {
                    lane: step.lane_after,
                    place: place(),
                },
                Role::OvertakePass => Expected::OvertakePass {
                    agent: ctx.overtake_agent,
                    lane: step.lane_after,
                },
                Role::OvertakeBack => Expected::ReturnToLane {
                    to_lane: step.lane_after,
                },
            }
        })
        .collect()
}

/// Judges a run: completes `expected` in order over `history` (module
/// docs), applies the safety veto, the time budget and the end state, and
/// gives the first failure cause.
pub fn evaluate(
    history: &History,
    ctx: &EvalContext,
    expected: &[Expected],
    safety: Safety,
) -> Realization {
    let walk = criteria::walk(history, ctx, expected);
    let completed = walk.completion_times.len();
    let last = walk.completion_times.last().copied();
    let failure = if safety.at_fault_collision {
        Some(FailureCause::AtFaultCollision)
    } else if safety.left_drivable_area {
        Some(FailureCause::LeftDrivableArea)
    } else if let Some(c) = criteria::label_problem(history, ctx, expected) {
        Some(c)
    } else if let Some((step, time)) = walk.wrong_lane {
        Some(FailureCause::WrongLane { step, time })
    } else if completed < expected.len() {
        Some(FailureCause::NotCompleted {
            step: completed,
            behaviour: expected[completed].name().to_owned(),
        })
    } else if let (Some(time), Some(budget)) = (last, ctx.time_budget)
        && time > budget
    {
        Some(FailureCause::OverBudget { time, budget })
    } else {
        walk.end_state_lost
            .map(|time| FailureCause::EndStateLost { time })
    };
    let realized = failure.is_none();
    Realization {
        completed,
        total: expected.len(),
        completion_times: walk.completion_times,
        start_times: walk.start_times,
        realized,
        failure,
        time_to_realize: if realized { last } else { None },
    }
}

/// What the evaluator reads of a pair: its intents with their parameters,
/// where the ego starts, the vehicle to overtake and the time budget. The
/// dataset's pairs and the pair builder's candidates both give one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairLabel<'a> {
    /// The labelled intents, in order.
    pub intents: &'a [Intent],
    /// The instruction's stated target speed (m/s), if any.
    pub target_speed_mps: Option<f64>,
    /// The named place, if any.
    pub place: Option<&'a str>,
    /// The road at the start: lanes across and the ego's start lane.
    pub road: RoadContext,
    /// The agent id of the vehicle to overtake, if any.
    pub overtake_agent: Option<u32>,
    /// The time budget (s), if any.
    pub time_budget_s: Option<f64>,
}

/// The criteria of `label` in the instantiated `scenario`: the label
/// rule's steps ([`label::expand`]) mapped by [`expectations`], with the
/// context they are judged in. Fails when the intents have no label on
/// this road.
pub fn expected_for<'a>(
    label: &PairLabel<'_>,
    scenario: &'a Scenario,
    map: &'a LaneGraph,
) -> Result<(Vec<Expected>, EvalContext<'a>), LabelError> {
    // No intents (a user's pair run without `--intent`): nothing to
    // expect, and the run is reported as not judged.
    let steps = if label.intents.is_empty() {
        Vec::new()
    } else {
        label::expand(label.intents, label.road)?
    };
    let specs = IntentSpec::with_params(label.intents, label.target_speed_mps, label.place);
    let ctx = EvalContext {
        map,
        vehicle: &scenario.ego.vehicle,
        pois: &scenario.pois,
        overtake_agent: label.overtake_agent,
        start_lane: label.road.ego_lane,
        time_budget: label.time_budget_s,
        thresholds: Thresholds::default(),
    };
    Ok((expectations(&steps, &specs, &ctx), ctx))
}

/// Judges a finished run of `label` in `scenario`: its nuPlan metrics give
/// the safety veto, then [`evaluate`].
pub fn judge(
    history: &History,
    label: &PairLabel<'_>,
    scenario: &Scenario,
    map: &LaneGraph,
) -> Result<Realization, LabelError> {
    let (expected, ctx) = expected_for(label, scenario, map)?;
    let metrics =
        point_sim::metrics::evaluate(history, map, scenario.expert.as_deref(), &scenario.route);
    Ok(evaluate(history, &ctx, &expected, Safety::of(&metrics)))
}
