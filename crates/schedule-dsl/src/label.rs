//! The one label rule: a passenger's intents, in a road context, expanded
//! into the behaviour sequence the planners carry out ([`expand`]), each
//! step with its role and the lane it ends in. The dataset's labels, the
//! oracle, the compiler, the dry run and the evaluator all call it; the
//! table is in [`crate::intent`].

use crate::ast::Behaviour;
use crate::context::Context;
use crate::intent::Intent;
use serde::{Deserialize, Serialize};

/// The road part of a scene that the label rule needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct RoadContext {
    /// Same-direction lanes across the road.
    pub lane_count: usize,
    /// The ego's lane, counted from the right (0 = rightmost).
    pub ego_lane: usize,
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

/// Why a behaviour is in an expansion: what it is for, so that compiled
/// steps get their parameters and the evaluator its criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// A requested lane change (`change_left`, `change_right`).
    Change,
    /// A requested speed change (`accelerate`, `decelerate`), to the
    /// intent's target speed if it has one.
    Speed,
    /// Requested lane keeping (at the intent's target speed if any).
    Keep,
    /// The stop of `stop`, in the current lane.
    Stop,
    /// One of the right changes that take a `pull_over` to the rightmost lane.
    ToKerb,
    /// The stop at the end of `pull_over`, in the rightmost lane.
    KerbStop,
    /// The left change that starts an overtake.
    OvertakeOut,
    /// The acceleration past the overtaken vehicle.
    OvertakePass,
    /// The right change back into the original lane.
    OvertakeBack,
}

/// One behaviour of a label: the planner behaviour, the intent (by index)
/// it comes from, its role, and the lane (from the right) it ends in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct LabelStep {
    /// The planner behaviour.
    pub behaviour: Behaviour,
    /// The 0-based index of the intent it comes from.
    pub intent: usize,
    /// Why it is there.
    pub role: Role,
    /// The lane (from the right) the ego is in once it is done.
    pub lane_after: usize,
}

/// The label rule (module table): expands `intents` in `road` into label
/// steps, or says which intent is not allowed there.
pub fn expand(intents: &[Intent], road: RoadContext) -> Result<Vec<LabelStep>, LabelError> {
    if road.ego_lane >= road.lane_count {
        return Err(LabelError::BadContext {
            lane_count: road.lane_count,
            ego_lane: road.ego_lane,
        });
    }
    if intents.is_empty() {
        return Err(LabelError::Empty);
    }
    let n = road.lane_count;
    let mut lane = road.ego_lane;
    let mut out = Vec::new();
    for (index, &intent) in intents.iter().enumerate() {
        let not_allowed = LabelError::NotAllowed {
            index,
            intent,
            lane,
            lane_count: n,
        };
        if intent.is_terminal() && index + 1 != intents.len() {
            return Err(LabelError::NotLast { index, intent });
        }
        let mut push = |behaviour, role, lane_after| {
            out.push(LabelStep {
                behaviour,
                intent: index,
                role,
                lane_after,
            })
        };
        match intent {
            Intent::ChangeLeft => {
                if lane + 1 >= n {
                    return Err(not_allowed);
                }
                lane += 1;
                push(Behaviour::ChangeLeft, Role::Change, lane);
            }
            Intent::ChangeRight => {
                if lane == 0 {
                    return Err(not_allowed);
                }
                lane -= 1;
                push(Behaviour::ChangeRight, Role::Change, lane);
            }
            Intent::Accelerate => push(Behaviour::Accelerate, Role::Speed, lane),
            Intent::Decelerate => push(Behaviour::Decelerate, Role::Speed, lane),
            Intent::KeepLane => push(Behaviour::KeepLane, Role::Keep, lane),
            Intent::Stop => push(Behaviour::Decelerate, Role::Stop, lane),
            Intent::PullOver => {
                while lane > 0 {
                    lane -= 1;
                    push(Behaviour::ChangeRight, Role::ToKerb, lane);
                }
                push(Behaviour::Decelerate, Role::KerbStop, 0);
            }
            Intent::Overtake => {
                if lane + 1 >= n {
                    return Err(not_allowed);
                }
                push(Behaviour::ChangeLeft, Role::OvertakeOut, lane + 1);
                push(Behaviour::Accelerate, Role::OvertakePass, lane + 1);
                push(Behaviour::ChangeRight, Role::OvertakeBack, lane);
            }
        }
    }
    Ok(out)
}

/// [`expand`], keeping only the behaviours.
pub fn expand_intents(intents: &[Intent], road: RoadContext) -> Result<Vec<Behaviour>, LabelError> {
    Ok(expand(intents, road)?
        .into_iter()
        .map(|s| s.behaviour)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intent::Intent;
    use Behaviour::*;

    fn road(lane_count: usize, ego_lane: usize) -> RoadContext {
        RoadContext {
            lane_count,
            ego_lane,
        }
    }

    #[test]
    fn pull_over_and_overtake_expand_with_roles_and_lanes() {
        let steps = expand(&[Intent::Overtake, Intent::PullOver], road(3, 1)).unwrap();
        let got: Vec<_> = steps
            .iter()
            .map(|s| (s.behaviour, s.role, s.lane_after, s.intent))
            .collect();
        assert_eq!(
            got,
            vec![
                (ChangeLeft, Role::OvertakeOut, 2, 0),
                (Accelerate, Role::OvertakePass, 2, 0),
                (ChangeRight, Role::OvertakeBack, 1, 0),
                (ChangeRight, Role::ToKerb, 0, 1),
                (Decelerate, Role::KerbStop, 0, 1),
            ]
        );
        assert_eq!(
            expand_intents(&[Intent::PullOver], road(3, 0)).unwrap(),
            vec![Decelerate]
        );
    }

    #[test]
    fn edge_lanes_and_order_are_enforced() {
        assert_eq!(
            expand(&[Intent::ChangeLeft, Intent::Decelerate], road(3, 2)),
            Err(LabelError::NotAllowed {
                index: 0,
                intent: Intent::ChangeLeft,
                lane: 2,
                lane_count: 3
            })
        );
        assert!(matches!(
            expand(&[Intent::ChangeRight], road(3, 0)),
            Err(LabelError::NotAllowed { lane: 0, .. })
        ));
        assert_eq!(
            expand(&[Intent::Stop, Intent::Accelerate], road(2, 0)),
            Err(LabelError::NotLast {
                index: 0,
                intent: Intent::Stop
            })
        );
        assert!(matches!(
            expand(&[Intent::KeepLane], road(2, 2)),
            Err(LabelError::BadContext { .. })
        ));
        assert_eq!(expand(&[], road(2, 0)), Err(LabelError::Empty));
        // Two lefts from lane 0 of 3 reach lane 2; a third is off the road.
        assert!(matches!(
            expand(&[Intent::ChangeLeft; 3], road(3, 0)),
            Err(LabelError::NotAllowed {
                index: 2,
                lane: 2,
                ..
            })
        ));
    }
}
