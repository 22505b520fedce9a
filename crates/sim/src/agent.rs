//! Traffic agents: their kinds, boxes, recordings and policies.

use crate::geometry::{OrientedBox, Pose};
use crate::idm::IdmParams;
use serde::{Deserialize, Serialize};

/// What an agent is. Trucks, buses and motorcycles are vehicles for every
/// metric (nuPlan's `VEHICLE` category covers them); the kind only matters
/// for descriptions ("this truck", "the bus") and for vulnerable road users.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentKind {
    /// A passenger car, van or similar.
    Vehicle,
    /// A truck (lorry, articulated or rigid).
    Truck,
    /// A bus or coach.
    Bus,
    /// A motorcycle or scooter with its rider.
    Motorcycle,
    /// A bicycle with its rider.
    Cyclist,
    /// A pedestrian.
    Pedestrian,
    /// A static object: cone, barrier, parked obstacle.
    StaticObject,
}

impl AgentKind {
    /// Cars, trucks, buses and motorcycles: what IDM can drive.
    pub fn is_vehicle(self) -> bool {
        matches!(
            self,
            AgentKind::Vehicle | AgentKind::Truck | AgentKind::Bus | AgentKind::Motorcycle
        )
    }
    /// Pedestrians and cyclists (nuPlan's vulnerable road users:
    /// `PEDESTRIAN` and `BICYCLE`; motorcycles count as vehicles there).
    pub fn is_vulnerable(self) -> bool {
        matches!(self, AgentKind::Cyclist | AgentKind::Pedestrian)
    }
}

/// An agent's state at one step: box-centre pose and speed along its heading.
///
/// Serialized compactly as `[x, y, heading, v]`, since recordings dominate
/// scenario files.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 4]", into = "[f64; 4]")]
pub struct AgentState {
    /// Box-centre pose.
    pub pose: Pose,
    /// Speed along the heading (m/s).
    pub v: f64,
}

impl From<[f64; 4]> for AgentState {
    fn from([x, y, heading, v]: [f64; 4]) -> Self {
        Self {
            pose: Pose::new(x, y, heading),
            v,
        }
    }
}

impl From<AgentState> for [f64; 4] {
    fn from(s: AgentState) -> Self {
        [s.pose.x, s.pose.y, s.pose.heading, s.v]
    }
}

/// A time-indexed recording: `states[k]` is the state at step
/// `start_step + k`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recording {
    /// First step with a state.
    #[serde(default)]
    pub start_step: u32,
    /// Consecutive states, one per 0.1 s step.
    pub states: Vec<AgentState>,
}

impl Recording {
    /// The recorded state at `step`, if any.
    pub fn at(&self, step: u32) -> Option<&AgentState> {
        step.checked_sub(self.start_step)
            .and_then(|k| self.states.get(k as usize))
    }
    /// One past the last recorded step (saturating at `u32::MAX`, so a
    /// hostile `start_step` cannot overflow).
    pub fn end_step(&self) -> u32 {
        let len = u32::try_from(self.states.len()).unwrap_or(u32::MAX);
        self.start_step.saturating_add(len)
    }
}

/// How an agent moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentPolicy {
    /// Replays its recording and disappears after it (nuPlan CLS-NR).
    #[default]
    LogReplay,
    /// Replays its recording, then hands over to IDM from the last state.
    LogThenIdm,
    /// Starts from the first recorded state and follows its lane with IDM
    /// (nuPlan CLS-R).
    Idm,
}

/// One agent of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentSpec {
    /// Track id, unique within the scenario.
    pub id: u32,
    /// Kind of agent.
    pub kind: AgentKind,
    /// Box length (m).
    pub length: f64,
    /// Box width (m).
    pub width: f64,
    /// Policy.
    #[serde(default)]
    pub policy: AgentPolicy,
    /// IDM parameters when IDM drives it; nuPlan's defaults otherwise.
    #[serde(default)]
    pub idm: Option<IdmParams>,
    /// Recorded states.
    pub recording: Recording,
}

/// An agent as observed at one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackedAgent {
    /// Track id.
    pub id: u32,
    /// Kind.
    pub kind: AgentKind,
    /// Box-centre pose.
    pub pose: Pose,
    /// Speed along the heading (m/s).
    pub v: f64,
    /// Box length (m).
    pub length: f64,
    /// Box width (m).
    pub width: f64,
}

impl TrackedAgent {
    /// The agent's box.
    pub fn bounding_box(&self) -> OrientedBox {
        OrientedBox::new(self.pose, self.length, self.width)
    }
    /// Velocity vector.
    pub fn velocity(&self) -> crate::geometry::Vec2 {
        self.pose.forward() * self.v
    }
}
