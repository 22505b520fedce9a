//! The passenger-intent vocabulary and the one label rule.
//!
//! An instruction means a short list of primitive [`Intent`]s in execution
//! order ("overtake, then pull over at the pharmacy"), each with its
//! parameters ([`IntentSpec`]: a named place, a target speed; the side is
//! the intent's). A schedule states the intents it understood in its
//! `intents` field; the benchmark labels each instruction with the same
//! type. The one rule that turns intents into the behaviour sequence the
//! planners carry out is [`crate::label::expand`]:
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
//! Lanes are counted from the right: 0 is the rightmost of `n`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One primitive intent of a passenger instruction.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Intent {
    /// Move one lane to the left.
    ChangeLeft,
    /// Move one lane to the right (also "let the car behind pass").
    ChangeRight,
    /// Move to the rightmost lane, then stop there.
    PullOver,
    /// Speed up, to a target speed if one is stated.
    Accelerate,
    /// Slow down, to a target speed if one is stated.
    Decelerate,
    /// Stop in the current lane.
    Stop,
    /// Pass the vehicle ahead and return to the lane: change left,
    /// accelerate past it, change right.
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

    /// The snake_case name used in JSON, the dataset and reports.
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

    /// The intent with snake_case name `name`.
    pub fn from_name(name: &str) -> Option<Intent> {
        Intent::ALL.into_iter().find(|i| i.name() == name)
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

    /// Whether a target speed is a parameter of this intent (`accelerate`,
    /// `decelerate`, `keep_lane`).
    pub fn takes_speed(self) -> bool {
        matches!(
            self,
            Intent::Accelerate | Intent::Decelerate | Intent::KeepLane
        )
    }

    /// Whether a named place is a parameter of this intent (`stop`, `pull_over`).
    pub fn takes_place(self) -> bool {
        self.is_terminal()
    }

    /// The side of a lane change intent.
    pub fn side(self) -> Option<Side> {
        match self {
            Intent::ChangeLeft | Intent::Overtake => Some(Side::Left),
            Intent::ChangeRight | Intent::PullOver => Some(Side::Right),
            _ => None,
        }
    }
}

impl std::fmt::Display for Intent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A side of the road, seen in the direction of travel.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Towards higher lane indices.
    Left,
    /// Towards lane 0.
    Right,
}

/// One intent with its parameters: what a schedule says it understood, and
/// what the benchmark labels an instruction with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct IntentSpec {
    /// The intent class.
    pub intent: Intent,
    /// The named place of a `stop` or `pull_over` ("pharmacy"), if any.
    #[serde(default)]
    pub place: Option<String>,
    /// The stated target speed of `accelerate`, `decelerate` or `keep_lane`
    /// (m/s), if any.
    #[serde(default)]
    pub target_speed_mps: Option<f64>,
}

impl IntentSpec {
    /// An intent without parameters.
    pub fn plain(intent: Intent) -> IntentSpec {
        IntentSpec {
            intent,
            place: None,
            target_speed_mps: None,
        }
    }

    /// The intents of a label stated as a list plus the instruction-wide
    /// parameters: the target speed goes to every intent that takes a speed,
    /// the place to the terminal intent.
    pub fn with_params(
        intents: &[Intent],
        target_speed_mps: Option<f64>,
        place: Option<&str>,
    ) -> Vec<IntentSpec> {
        intents
            .iter()
            .map(|&intent| IntentSpec {
                intent,
                place: place.filter(|_| intent.takes_place()).map(str::to_owned),
                target_speed_mps: target_speed_mps.filter(|_| intent.takes_speed()),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instruction_parameters_go_to_the_intents_that_take_them() {
        let specs = IntentSpec::with_params(
            &[Intent::Decelerate, Intent::PullOver],
            Some(13.89),
            Some("pharmacy"),
        );
        assert_eq!(specs[0].target_speed_mps, Some(13.89));
        assert_eq!(specs[0].place, None);
        assert_eq!(specs[1].target_speed_mps, None);
        assert_eq!(specs[1].place.as_deref(), Some("pharmacy"));
        assert_eq!(Intent::from_name("pull_over"), Some(Intent::PullOver));
        assert_eq!(Intent::from_name("park"), None);
    }
}
