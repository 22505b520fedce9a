//! The `oracle` interpreter: the benchmark's labels compiled into schedules.
//!
//! An instruction's label is a list of primitive [`Intent`]s in execution order
//! (`data/point/README.md`) with its parameters. The one label rule that expands intents in a
//! road context into behaviours is [`point_schedule_dsl::intent::expand`], re-exported here.
//!
//! The oracle returns the labelled behaviour sequence compiled into a schedule by the DSL
//! compiler ([`label_schedule`]): the upper bound of interpretation. The compiled default
//! schedule is then given the label's parameters: `stop` and `pull_over` end in a
//! decelerate-to-0 step (at the named point of interest when the context knows it), and a
//! labelled target speed sets the target of `accelerate`, `decelerate` and `keep_lane`
//! steps (capped at the speed limit).

use point_schedule_dsl::ast::{CmpOp, PlannerCall, Predicate, Quantity, Status, Step, Unit};
use point_schedule_dsl::compiler::{DECEL, DEFAULT_HORIZON, DEFAULT_SPEED_LIMIT};
use point_schedule_dsl::{Context, Schedule, compile};
use serde::{Deserialize, Serialize};

pub use point_schedule_dsl::Behaviour;

pub use point_schedule_dsl::intent::{
    Intent, LabelError, RoadContext, Role, Side, expand, expand_intents,
};

/// An instruction's label: intents in execution order and their parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Label {
    /// The primitive intents, in execution order.
    pub intents: Vec<Intent>,
    /// The stated target speed (m/s), if any.
    #[serde(default)]
    pub target_speed_mps: Option<f64>,
    /// The named point of interest of a `pull_over` or `stop`, if any.
    #[serde(default)]
    pub poi: Option<String>,
}

impl Label {
    /// A label without parameters.
    pub fn new(intents: Vec<Intent>) -> Self {
        Self {
            intents,
            target_speed_mps: None,
            poi: None,
        }
    }
}

/// The label's behaviour sequence in `ctx` and its schedule: compiled with
/// [`point_schedule_dsl::compile`], then parameterized (see the module docs).
pub fn label_schedule(
    label: &Label,
    ctx: &Context,
) -> Result<(Vec<Behaviour>, Schedule), LabelError> {
    let road = RoadContext::of(ctx).ok_or(LabelError::UnknownRoad)?;
    let steps = expand(&label.intents, road)?;
    let behaviours: Vec<Behaviour> = steps.iter().map(|s| s.behaviour).collect();
    let mut schedule = compile(&behaviours, ctx);
    let limit = ctx
        .speed_limit
        .unwrap_or(DEFAULT_SPEED_LIMIT)
        .clamp(1.0, 70.0);
    let horizon = ctx.horizon.unwrap_or(DEFAULT_HORIZON).max(0.2);
    let poi = label
        .poi
        .as_deref()
        .filter(|name| ctx.poi(name).is_some())
        .map(str::to_owned);
    for (i, (step, label_step)) in schedule.steps.iter_mut().zip(&steps).enumerate() {
        let known_speed = if i == 0 { ctx.ego_speed } else { None };
        match label_step.role {
            Role::Stop | Role::KerbStop => {
                make_stop(step, poi.clone(), known_speed, limit, horizon)
            }
            Role::Speed | Role::Keep => {
                if let Some(target) = label.target_speed_mps {
                    set_target(step, target.clamp(0.0, limit), known_speed, limit, horizon);
                }
            }
            Role::Change
            | Role::ToKerb
            | Role::OvertakeOut
            | Role::OvertakePass
            | Role::OvertakeBack => {}
        }
    }
    Ok((behaviours, schedule))
}

fn speed_cmp(cmp: CmpOp, value: f64) -> Predicate {
    Predicate::compare(Quantity::Speed, cmp, Quantity::value(value, Unit::MPerS))
}

fn planner_done() -> Predicate {
    Predicate::PlannerIs {
        status: Status::Done,
    }
}

/// Turns a compiled decelerate step into a stop, at `poi` if given.
fn make_stop(
    step: &mut Step,
    poi: Option<String>,
    known_speed: Option<f64>,
    limit: f64,
    horizon: f64,
) {
    const STOPPED: f64 = 0.3;
    let reference = known_speed.unwrap_or(limit).min(limit);
    let after = if poi.is_some() {
        horizon
    } else {
        (reference / DECEL + 5.0).min(horizon)
    };
    step.plan = PlannerCall::Decelerate {
        target_speed: 0.0,
        decel: DECEL,
        stop_at: poi,
    };
    step.done = match known_speed {
        Some(v) if v <= STOPPED => planner_done(),
        _ => Predicate::any(vec![planner_done(), speed_cmp(CmpOp::Le, STOPPED)]),
    };
    step.debounce = Some((0.5 * after).min(1.0));
    step.timeout.after = after;
}

/// Gives a compiled accelerate, decelerate or keep-lane step the target speed `target`.
fn set_target(step: &mut Step, target: f64, known_speed: Option<f64>, limit: f64, horizon: f64) {
    const TOLERANCE: f64 = 0.5;
    match &mut step.plan {
        PlannerCall::KeepLane { target_speed, .. } => *target_speed = Some(target),
        PlannerCall::Accelerate {
            target_speed,
            accel,
        } => {
            *target_speed = target;
            let reached = (target - TOLERANCE).max(0.0);
            step.done = match known_speed {
                Some(v) if v >= reached => planner_done(),
                _ => Predicate::any(vec![planner_done(), speed_cmp(CmpOp::Ge, reached)]),
            };
            let dv = target - known_speed.unwrap_or(0.0);
            step.timeout.after = (dv.max(0.0) / *accel + 3.0).max(3.0).min(horizon);
        }
        PlannerCall::Decelerate {
            target_speed,
            decel,
            ..
        } => {
            *target_speed = target;
            let reached = target + TOLERANCE;
            step.done = match known_speed {
                Some(v) if v <= reached => planner_done(),
                _ => Predicate::any(vec![planner_done(), speed_cmp(CmpOp::Le, reached)]),
            };
            let dv = known_speed.unwrap_or(limit) - target;
            step.timeout.after = (dv.max(0.0) / *decel + 3.0).max(3.0).min(horizon);
        }
        PlannerCall::ChangeLeft { .. } | PlannerCall::ChangeRight { .. } => {}
    }
}
