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
//! compiler: the upper bound of interpretation.

use serde::{Deserialize, Serialize};

/// TEMPORARY until point-schedule-dsl lands: the five planner behaviours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Behavior {
    /// Keep lane.
    KeepLane,
    /// Change left.
    ChangeLeft,
    /// Change right.
    ChangeRight,
    /// Accelerate.
    Accelerate,
    /// Decelerate.
    Decelerate,
}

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
}

/// The label rule of `data/point/README.md`: expands `intents` in `ctx` into behaviours,
/// or says which step is not allowed.
pub fn expand_intents(intents: &[Intent], ctx: RoadContext) -> Result<Vec<Behavior>, LabelError> {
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
                out.push(Behavior::ChangeLeft);
                lane += 1;
            }
            Intent::ChangeRight => {
                if lane == 0 {
                    return Err(not_allowed());
                }
                out.push(Behavior::ChangeRight);
                lane -= 1;
            }
            Intent::Accelerate => out.push(Behavior::Accelerate),
            Intent::Decelerate | Intent::Stop => out.push(Behavior::Decelerate),
            Intent::KeepLane => out.push(Behavior::KeepLane),
            Intent::PullOver => {
                out.extend(std::iter::repeat_n(Behavior::ChangeRight, lane));
                out.push(Behavior::Decelerate);
                lane = 0;
            }
            Intent::Overtake => {
                if lane + 1 >= n {
                    return Err(not_allowed());
                }
                out.extend([
                    Behavior::ChangeLeft,
                    Behavior::Accelerate,
                    Behavior::ChangeRight,
                ]);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use Behavior::*;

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
