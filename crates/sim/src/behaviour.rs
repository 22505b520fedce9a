//! The behaviour vocabulary shared by the schedule DSL and the motion
//! planners: the five behaviours, the resolved planner command that runs
//! one of them, and the status a planner reports back.
//!
//! It lives here, below both, so that the DSL (and the LLM client above
//! it) can name planners without depending on the planners' solvers. The
//! DSL's own `PlannerCall` names a place of interest where [`PlannerCommand`] holds a world point;
//! the DSL's interpreter is the one place that resolves the first into the
//! second.

use crate::geometry::Vec2;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One of the five behaviours, each realized by one planner.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Behaviour {
    /// Follow the current lane.
    KeepLane,
    /// Change one lane to the left.
    ChangeLeft,
    /// Change one lane to the right.
    ChangeRight,
    /// Speed up in lane.
    Accelerate,
    /// Slow down or stop in lane.
    Decelerate,
}

impl Behaviour {
    /// All five, in a fixed order.
    pub const ALL: [Behaviour; 5] = [
        Behaviour::KeepLane,
        Behaviour::ChangeLeft,
        Behaviour::ChangeRight,
        Behaviour::Accelerate,
        Behaviour::Decelerate,
    ];

    /// The snake_case name used in JSON, the DSL text and reports.
    pub fn name(self) -> &'static str {
        match self {
            Behaviour::KeepLane => "keep_lane",
            Behaviour::ChangeLeft => "change_left",
            Behaviour::ChangeRight => "change_right",
            Behaviour::Accelerate => "accelerate",
            Behaviour::Decelerate => "decelerate",
        }
    }

    /// Parses a snake_case name.
    pub fn from_name(name: &str) -> Option<Behaviour> {
        Behaviour::ALL.into_iter().find(|b| b.name() == name)
    }

    /// Lane-index change of a completed behaviour: +1 left, -1 right.
    pub fn lane_delta(self) -> i64 {
        match self {
            Behaviour::ChangeLeft => 1,
            Behaviour::ChangeRight => -1,
            _ => 0,
        }
    }
}

/// A planner call with its parameters, resolved to the world: the command
/// one of the five planners executes. All speeds are capped at the lane's
/// speed limit by the planners themselves, whatever is asked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "planner", rename_all = "snake_case")]
pub enum PlannerCommand {
    /// Keep lane, optionally at a target speed (m/s) and time headway (s).
    KeepLane {
        /// Target speed (m/s); the speed limit when `None`.
        target_speed: Option<f64>,
        /// Time headway to the leader (s); the default when `None`.
        headway: Option<f64>,
    },
    /// Change one lane to the left, waiting (Blocked) while the gap is unsafe.
    ChangeLeft {
        /// Target speed during and after the change (m/s).
        target_speed: Option<f64>,
    },
    /// Change one lane to the right, waiting (Blocked) while the gap is unsafe.
    ChangeRight {
        /// Target speed during and after the change (m/s).
        target_speed: Option<f64>,
    },
    /// Accelerate in lane to `target_speed` (m/s) at up to `accel` (m/s²).
    Accelerate {
        /// Target speed (m/s).
        target_speed: f64,
        /// Acceleration limit (m/s², positive).
        accel: f64,
    },
    /// Decelerate in lane to `target_speed` (m/s, 0 = stop) at up to
    /// `decel` (m/s², positive), optionally stopping at a world point
    /// projected onto the lane.
    Decelerate {
        /// Target speed (m/s).
        target_speed: f64,
        /// Deceleration limit (m/s², positive).
        decel: f64,
        /// Where to stop (world point, projected onto the reference lane).
        stop_at: Option<Vec2>,
    },
}

impl PlannerCommand {
    /// The behaviour this command realizes (which planner runs it).
    pub fn behaviour(&self) -> Behaviour {
        match self {
            PlannerCommand::KeepLane { .. } => Behaviour::KeepLane,
            PlannerCommand::ChangeLeft { .. } => Behaviour::ChangeLeft,
            PlannerCommand::ChangeRight { .. } => Behaviour::ChangeRight,
            PlannerCommand::Accelerate { .. } => Behaviour::Accelerate,
            PlannerCommand::Decelerate { .. } => Behaviour::Decelerate,
        }
    }

    /// Plain lane keeping at the speed limit: the fallback.
    pub const KEEP_LANE: PlannerCommand = PlannerCommand::KeepLane {
        target_speed: None,
        headway: None,
    };
}

/// A planner status, as seen by triggers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
#[schemars(rename = "Status")]
pub enum PlannerStatus {
    /// Executing.
    Running,
    /// Cannot proceed safely now (e.g. no gap); keeps lane meanwhile.
    Blocked,
    /// Goal reached.
    Done,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_match_serde() {
        for b in Behaviour::ALL {
            assert_eq!(Behaviour::from_name(b.name()), Some(b));
            assert_eq!(
                serde_json::to_string(&b).unwrap(),
                format!("\"{}\"", b.name())
            );
        }
        assert_eq!(Behaviour::from_name("lane_keep"), None);
    }

    #[test]
    fn commands_name_their_behaviour_in_the_same_words() {
        let stop = PlannerCommand::Decelerate {
            target_speed: 0.0,
            decel: 2.0,
            stop_at: None,
        };
        assert_eq!(stop.behaviour(), Behaviour::Decelerate);
        assert_eq!(PlannerCommand::KEEP_LANE.behaviour(), Behaviour::KeepLane);
        let json = serde_json::to_value(PlannerCommand::KEEP_LANE).unwrap();
        assert_eq!(json["planner"], "keep_lane");
    }
}
