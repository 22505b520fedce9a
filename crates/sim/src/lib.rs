//! `point-sim` is the closed-loop world that every other crate of point
//! drives and measures: the lane graph with Frenet projection and a spatial
//! index, traffic agents (log replay and IDM), the ego's kinematic bicycle,
//! the deterministic 10 Hz simulation loop, the per-tick scene graph that
//! triggers and prompts read, nuPlan's closed-loop metrics, the native
//! scenario format, and the behaviour vocabulary (five behaviours, planner
//! commands and statuses) that the DSL and the planners share.
//!
//! Conventions: SI units (m, s, m/s, rad); lanes are counted from the right
//! (index 0 = rightmost); the ego is referenced at its rear axle, agents at
//! their box centre.

pub mod agent;
pub mod behaviour;
pub mod collision;
pub mod ego;
pub mod frenet;
pub mod geometry;
pub mod idm;
pub mod lane_graph;
pub mod metrics;
pub mod polyline;
pub mod scenario;
pub mod scene_graph;
pub mod simulation;
pub mod trajectory;

pub use agent::{AgentKind, AgentPolicy, AgentSpec, AgentState, Recording, TrackedAgent};
pub use behaviour::{Behaviour, PlannerCommand, PlannerStatus};
pub use ego::{EgoCommand, EgoState, KinematicBicycle, VehicleParams};
pub use geometry::{OrientedBox, Polygon, Pose, Vec2};
pub use lane_graph::{Lane, LaneGraph, LaneId, MapSpec};
pub use scenario::{
    DT, EgoSpec, PointOfInterest, Scenario, ScenarioError, SignalState, StopLine, TrafficLight,
};
pub use scene_graph::{LaneSlot, SceneGraph, Side};
pub use simulation::{Handover, HandoverKind, History, Observation, Simulation, TrafficMode};
pub use trajectory::{Trajectory, TrajectoryPoint};
