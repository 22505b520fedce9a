//! The benchmark's label rule and the `oracle` interpreter built on it.
//!
//! An instruction's label is a list of primitive [`Intent`]s in execution order
//! (`data/point/README.md`). In a road context (lane count, ego lane counted from the right)
//! the label rule [`expand_intents`] turns them into the behaviour sequence that realization
//! and intent recognition are scored against:
//!
//! | intent | behaviours | lane afterwards | allowed when |
//! |---|---|---|---|
//! | `change_left` | `change_left` | ℓ + 1 | ℓ < n − 1 |
//! | `change_right` | `change_right` | ℓ − 1 | ℓ > 0 |
//! | `accelerate`, `decelerate`, `keep_lane` | itself | ℓ | always |
//! | `stop` | `decelerate` (to a stop) | ℓ | last intent only |
//! | `pull_over` | `change_right` × ℓ, `decelerate` (to a stop) | 0 | last intent only |
//! | `overtake` | `change_left`, `accelerate`, `change_right` | ℓ | ℓ < n − 1 |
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

/// One primitive intent of the POINT labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Intent {
    /// Move one lane to the left.
    ChangeLeft,
    /// Move one lane to the right (also "let the car behind pass").
    ChangeRight,
    /// Move to the rightmost lane, then stop.
    PullOver,
    /// Speed up.
    Accelerate,
    /// Slow down.
    Decelerate,
    /// Stop in the current lane.
    Stop,
    /// Pass the leader: change left, accelerate, change right.
    Overtake,
    /// Stay in the current lane.
    KeepLane,
}

impl Intent {
    /// All eight intents.
    pub const ALL: [Intent; 8] = [
        Intent::ChangeLeft,
        Intent::ChangeRight,
        Intent::PullOver,
        Intent::Accelerate,
        Intent::Decelerate,
        Intent::Stop,
        Intent::Overtake,
        Intent::KeepLane,
    ];

    /// The snake_case name used in the dataset.
    pub fn name(self) -> &'static str {
        match self {
            Intent::ChangeLeft => "change_left",
            Intent::ChangeRight => "change_right",
            Intent::PullOver => "pull_over",
            Intent::Accelerate => "accelerate",
            Intent::Decelerate => "decelerate",
            Intent::Stop => "stop",
            Intent::Overtake => "overtake",
            Intent::KeepLane => "keep_lane",
        }
    }

    /// Whether the intent ends in a stop (`stop`, `pull_over`): it must come last.
    pub fn is_terminal(self) -> bool {
        matches!(self, Intent::Stop | Intent::PullOver)
    }

    /// Whether the intent is a lateral manoeuvre (`change_left`, `change_right`,
    /// `pull_over`, `overtake`).
    pub fn is_lateral(self) -> bool {
        matches!(
            self,
            Intent::ChangeLeft | Intent::ChangeRight | Intent::PullOver | Intent::Overtake
        )
    }
}

impl std::fmt::Display for Intent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The road part of a scene that the label rule needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct RoadContext {
    /// Same-direction lanes across the road.
    pub lane_count: usize,
    /// The ego's lane, counted from the right (0 = rightmost).
    pub ego_lane: usize,
}

/// Why an intent sequence has no label in a road context.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LabelError {
    /// The context itself is impossible.
    #[error("ego lane {ego_lane} does not exist on a road with {lane_count} lanes")]
    BadContext {
        /// Lanes across the road.
        lane_count: usize,
        /// The ego lane.
        ego_lane: usize,
    },
    /// A step would leave the road.
    #[error("intent {index} ({}) is not allowed from lane {lane} of {lane_count}", intent.name())]
    NotAllowed {
        /// 0-based position of the intent.
        index: usize,
        /// The intent.
        intent: Intent,
        /// The lane it would start from.
        lane: usize,
        /// Lanes across the road.
        lane_count: usize,
    },
    /// `stop` or `pull_over` is followed by another intent.
    #[error("intent {index} ({}) must be the last one", intent.name())]
    NotLast {
        /// 0-based position of the intent.
        index: usize,
        /// The intent.
        intent: Intent,
    },
    /// No intents at all.
    #[error("the intent list is empty")]
    Empty,
    /// The context does not say how many lanes there are or which one the ego is in.
    #[error("the context has no lane count or ego lane, so the label cannot be expanded")]
    UnknownRoad,
}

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
    let roles = expand_with_roles(&label.intents, road)?;
    let behaviours: Vec<Behaviour> = roles.iter().map(|(b, _)| *b).collect();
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
    for (i, (step, (_, role))) in schedule.steps.iter_mut().zip(&roles).enumerate() {
        let known_speed = if i == 0 { ctx.ego_speed } else { None };
        match role {
            Role::Stop => make_stop(step, poi.clone(), known_speed, limit, horizon),
            Role::Speed => {
                if let Some(target) = label.target_speed_mps {
                    set_target(step, target.clamp(0.0, limit), known_speed, limit, horizon);
                }
            }
            Role::Plain => {}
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

impl RoadContext {
    /// The lane facts of a DSL context, when it has both.
    pub fn of(ctx: &Context) -> Option<RoadContext> {
        Some(RoadContext {
            lane_count: ctx.lane_count?,
            ego_lane: ctx.ego_lane?,
        })
    }
}

/// The label rule of `data/point/README.md`: expands `intents` in `ctx` into behaviours,
/// or says which step is not allowed.
pub fn expand_intents(intents: &[Intent], ctx: RoadContext) -> Result<Vec<Behaviour>, LabelError> {
    Ok(expand_with_roles(intents, ctx)?
        .into_iter()
        .map(|(b, _)| b)
        .collect())
}

/// Why a behaviour is in an expansion, for giving compiled steps their parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// From `accelerate`, `decelerate` or `keep_lane`: takes the label's target speed.
    Speed,
    /// The final decelerate of `stop` or `pull_over`: to a stop.
    Stop,
    /// Anything else (lane changes, the acceleration of an overtake).
    Plain,
}

fn expand_with_roles(
    intents: &[Intent],
    ctx: RoadContext,
) -> Result<Vec<(Behaviour, Role)>, LabelError> {
    if ctx.ego_lane >= ctx.lane_count {
        return Err(LabelError::BadContext {
            lane_count: ctx.lane_count,
            ego_lane: ctx.ego_lane,
        });
    }
    if intents.is_empty() {
        return Err(LabelError::Empty);
    }
    let n = ctx.lane_count;
    let mut lane = ctx.ego_lane;
    let mut out = Vec::new();
    for (index, &intent) in intents.iter().enumerate() {
        let not_allowed = || LabelError::NotAllowed {
            index,
            intent,
            lane,
            lane_count: n,
        };
        if intent.is_terminal() && index + 1 != intents.len() {
            return Err(LabelError::NotLast { index, intent });
        }
        match intent {
            Intent::ChangeLeft => {
                if lane + 1 >= n {
                    return Err(not_allowed());
                }
                out.push((Behaviour::ChangeLeft, Role::Plain));
                lane += 1;
            }
            Intent::ChangeRight => {
                if lane == 0 {
                    return Err(not_allowed());
                }
                out.push((Behaviour::ChangeRight, Role::Plain));
                lane -= 1;
            }
            Intent::Accelerate => out.push((Behaviour::Accelerate, Role::Speed)),
            Intent::Decelerate => out.push((Behaviour::Decelerate, Role::Speed)),
            Intent::Stop => out.push((Behaviour::Decelerate, Role::Stop)),
            Intent::KeepLane => out.push((Behaviour::KeepLane, Role::Speed)),
            Intent::PullOver => {
                out.extend(std::iter::repeat_n(
                    (Behaviour::ChangeRight, Role::Plain),
                    lane,
                ));
                out.push((Behaviour::Decelerate, Role::Stop));
                lane = 0;
            }
            Intent::Overtake => {
                if lane + 1 >= n {
                    return Err(not_allowed());
                }
                out.extend([
                    (Behaviour::ChangeLeft, Role::Plain),
                    (Behaviour::Accelerate, Role::Plain),
                    (Behaviour::ChangeRight, Role::Plain),
                ]);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use Behaviour::*;

    fn ctx(lane_count: usize, ego_lane: usize) -> RoadContext {
        RoadContext {
            lane_count,
            ego_lane,
        }
    }

    #[test]
    fn readme_examples() {
        assert_eq!(
            expand_intents(&[Intent::PullOver], ctx(3, 2)).unwrap(),
            vec![ChangeRight, ChangeRight, Decelerate]
        );
        assert_eq!(
            expand_intents(&[Intent::PullOver], ctx(3, 0)).unwrap(),
            vec![Decelerate]
        );
        assert_eq!(
            expand_intents(&[Intent::Overtake, Intent::PullOver], ctx(3, 1)).unwrap(),
            vec![ChangeLeft, Accelerate, ChangeRight, ChangeRight, Decelerate]
        );
        assert_eq!(
            expand_intents(&[Intent::ChangeLeft, Intent::Decelerate], ctx(3, 2)),
            Err(LabelError::NotAllowed {
                index: 0,
                intent: Intent::ChangeLeft,
                lane: 2,
                lane_count: 3
            })
        );
        for e in 0..3 {
            assert_eq!(
                expand_intents(&[Intent::Stop], ctx(3, e)).unwrap(),
                vec![Decelerate]
            );
        }
    }

    #[test]
    fn lane_is_tracked_across_a_composition() {
        // Two lefts from lane 0 of 3 reach lane 2; a third is off the road.
        let two = [Intent::ChangeLeft, Intent::ChangeLeft];
        assert_eq!(
            expand_intents(&two, ctx(3, 0)).unwrap(),
            vec![ChangeLeft, ChangeLeft]
        );
        let three = [Intent::ChangeLeft; 3];
        assert!(matches!(
            expand_intents(&three, ctx(3, 0)),
            Err(LabelError::NotAllowed {
                index: 2,
                lane: 2,
                ..
            })
        ));
        // After a left change, pull-over needs one more right change than before.
        assert_eq!(
            expand_intents(&[Intent::ChangeLeft, Intent::PullOver], ctx(3, 1)).unwrap(),
            vec![ChangeLeft, ChangeRight, ChangeRight, Decelerate]
        );
    }

    #[test]
    fn terminal_intents_must_be_last_and_contexts_must_exist() {
        assert_eq!(
            expand_intents(&[Intent::Stop, Intent::Accelerate], ctx(2, 0)),
            Err(LabelError::NotLast {
                index: 0,
                intent: Intent::Stop
            })
        );
        assert!(matches!(
            expand_intents(&[Intent::KeepLane], ctx(2, 2)),
            Err(LabelError::BadContext { .. })
        ));
        assert_eq!(expand_intents(&[], ctx(2, 0)), Err(LabelError::Empty));
    }
}
