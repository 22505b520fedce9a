//! The planner vocabulary shared with the schedule DSL: which of the five
//! motion planners runs, with which parameters, and what it reports back.

use point_sim::Vec2;
use serde::{Deserialize, Serialize};

/// The five motion planners.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlannerKind {
    /// Follow the current lane.
    LaneKeep,
    /// Change to the left neighbour.
    ChangeLeft,
    /// Change to the right neighbour.
    ChangeRight,
    /// Speed up in lane.
    Accelerate,
    /// Slow down or stop in lane.
    Decelerate,
}

impl PlannerKind {
    /// All five, in a fixed order.
    pub const ALL: [PlannerKind; 5] = [
        PlannerKind::LaneKeep,
        PlannerKind::ChangeLeft,
        PlannerKind::ChangeRight,
        PlannerKind::Accelerate,
        PlannerKind::Decelerate,
    ];

    /// The snake_case name used in the DSL and reports.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::LaneKeep => "keep_lane",
            PlannerKind::ChangeLeft => "change_left",
            PlannerKind::ChangeRight => "change_right",
            PlannerKind::Accelerate => "accelerate",
            PlannerKind::Decelerate => "decelerate",
        }
    }
}

/// A planner call with its parameters. All speeds are capped at the lane's
/// speed limit by the planners themselves, whatever is asked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "planner", rename_all = "snake_case")]
pub enum PlannerCommand {
    /// Keep lane, optionally at a target speed (m/s) and time headway (s).
    LaneKeep {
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
    /// Which planner this command runs.
    pub fn kind(&self) -> PlannerKind {
        match self {
            PlannerCommand::LaneKeep { .. } => PlannerKind::LaneKeep,
            PlannerCommand::ChangeLeft { .. } => PlannerKind::ChangeLeft,
            PlannerCommand::ChangeRight { .. } => PlannerKind::ChangeRight,
            PlannerCommand::Accelerate { .. } => PlannerKind::Accelerate,
            PlannerCommand::Decelerate { .. } => PlannerKind::Decelerate,
        }
    }

    /// Plain lane keeping at the speed limit: the fallback.
    pub const KEEP_LANE: PlannerCommand = PlannerCommand::LaneKeep {
        target_speed: None,
        headway: None,
    };
}

/// What a planner reports each tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlannerStatus {
    /// Executing.
    Running,
    /// Cannot proceed safely now (e.g. no gap for a lane change); it keeps
    /// lane meanwhile.
    Blocked,
    /// Its goal is reached (change completed, target speed reached, stopped).
    Done,
}
