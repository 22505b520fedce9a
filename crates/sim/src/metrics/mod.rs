//! nuPlan's closed-loop metrics over a finished run, following the
//! definitions and default thresholds of nuplan-devkit
//! (`nuplan/planning/metrics/evaluation_metrics/common/*.py` and the
//! `simulation_closed_loop_*` metric configs of motional/nuplan-devkit).
//! Four metrics multiply the score: `no_ego_at_fault_collisions` (each
//! collided track counted once, classified as stopped-ego, stopped-track,
//! rear, front or lateral, at fault for front, stopped-track and
//! between-lanes lateral collisions), `drivable_area_compliance` (no box
//! corner 0.3 m or more off the drivable area), `driving_direction_compliance`
//! (backward movement against the lane direction over a trailing 1 s
//! window) and `ego_is_making_progress` (progress ratio ≥ 0.2). Four are
//! averaged with weights 5, 5, 4 and 2: `ego_progress_along_expert_route`
//! (ego over expert progress along the route), `time_to_collision_within_bound`
//! (constant-velocity TTC above 0.95 s throughout),
//! `speed_limit_compliance` (overspeed integral against 2.23 m/s over the
//! run) and `ego_is_comfortable` (accelerations, jerks and yaw rates within
//! nuPlan's bounds, Savitzky–Golay differentiated, from the recorded state
//! as nuPlan reads it; the acceleration felt at the box centre is reported
//! beside it as a documented variant that does not enter the score). Each
//! metric has its own
//! module whose documentation states its definition and any deviation from
//! nuPlan; [`evaluate`] runs them all into a [`MetricReport`].
//!
//! Inputs are a [`History`] (one observation per 0.1 s step including step
//! 0; the ego at its rear axle, agents at their box centres), the
//! [`LaneGraph`], and optionally the expert's rear-axle states and the
//! route. Every number in a report is finite; what can be missing or
//! unbounded (a TTC never found, progress without an expert) is an
//! `Option`.

pub mod comfort;
pub mod drivable_area;
pub mod driving_direction;
pub mod lane_occupancy;
pub mod no_ego_at_fault_collisions;
pub mod progress;
pub mod savgol;
pub mod score;
pub mod speed_limit;
pub mod time_to_collision;

pub use comfort::{
    ComfortDefinition, ComfortReport, ComfortSignal, ego_is_comfortable, ego_is_comfortable_as,
};
pub use drivable_area::{DrivableAreaReport, drivable_area_compliance};
pub use driving_direction::{DrivingDirectionReport, driving_direction_compliance};
pub use lane_occupancy::{LaneOccupancy, StepOccupancy};
pub use no_ego_at_fault_collisions::{
    CollisionEvent, CollisionReport, CollisionType, TrackCategory, no_ego_at_fault_collisions,
};
pub use progress::{ProgressReport, ego_progress_along_expert_route};
pub use score::MetricScores;
pub use speed_limit::{SpeedLimitReport, speed_limit_compliance};
pub use time_to_collision::{TtcReport, time_to_collision};

use crate::agent::AgentState;
use crate::lane_graph::{LaneGraph, LaneId};
use crate::scenario::DT;
use crate::simulation::History;
use serde::{Deserialize, Serialize};

/// Every metric of a run, with its supporting figures and the closed-loop
/// score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricReport {
    /// The closed-loop score in [0, 1] ([`MetricScores::closed_loop_score`]).
    pub score: f64,
    /// Each metric's score.
    pub scores: MetricScores,
    /// Number of observations evaluated.
    pub steps: usize,
    /// Time from the first to the last observation (s).
    pub duration: f64,
    /// Collisions and their classification.
    pub no_ego_at_fault_collisions: CollisionReport,
    /// Time to collision.
    pub time_to_collision_within_bound: TtcReport,
    /// Drivable-area compliance.
    pub drivable_area_compliance: DrivableAreaReport,
    /// Driving-direction compliance.
    pub driving_direction_compliance: DrivingDirectionReport,
    /// Speed-limit compliance.
    pub speed_limit_compliance: SpeedLimitReport,
    /// Both progress metrics; `None` without an expert.
    pub progress: Option<ProgressReport>,
    /// Comfort under nuPlan's definition (the one in the score).
    pub ego_is_comfortable: ComfortReport,
    /// Comfort under [`ComfortDefinition::Felt`], the acceleration felt at
    /// the box centre; reported only, not part of the score.
    pub ego_is_comfortable_felt: ComfortReport,
}

impl MetricReport {
    /// Whether the ego caused no collision (what instruction realization
    /// requires).
    pub fn no_at_fault_collision(&self) -> bool {
        self.no_ego_at_fault_collisions.no_at_fault_collision()
    }

    /// The at-fault collisions, in step order.
    pub fn at_fault_collisions(&self) -> impl Iterator<Item = &CollisionEvent> {
        self.no_ego_at_fault_collisions
            .events
            .iter()
            .filter(|e| e.at_fault)
    }
}

/// The spacing of the observations (s): their mean time step, else the
/// history's `dt`, else 0.1 s.
pub fn observation_dt(history: &History) -> f64 {
    let obs = &history.observations;
    if let (Some(a), Some(b)) = (obs.first(), obs.last())
        && obs.len() >= 2
    {
        let d = (b.time - a.time) / (obs.len() - 1) as f64;
        if d.is_finite() && d > 0.0 {
            return d;
        }
    }
    if history.dt.is_finite() && history.dt > 0.0 {
        history.dt
    } else {
        DT
    }
}

/// Evaluates every metric of a finished run.
///
/// `expert` holds the expert's rear-axle states 0.1 s apart from step 0
/// (compared over as many steps as the run has); without it both progress
/// metrics are `None` and count as 1 in the score. `route` is the lane
/// sequence progress is measured along; empty means the ego's starting
/// lane followed through first successors.
pub fn evaluate(
    history: &History,
    map: &LaneGraph,
    expert: Option<&[AgentState]>,
    route: &[LaneId],
) -> MetricReport {
    let dt = observation_dt(history);
    let occupancy = LaneOccupancy::compute(history, map);
    let collisions = no_ego_at_fault_collisions(history, &occupancy);
    let (_, ttc) = time_to_collision(history, &occupancy, &collisions);
    let drivable = drivable_area_compliance(history, map);
    let direction = driving_direction_compliance(history, map, &occupancy, dt);
    let speed = speed_limit_compliance(history, map, &occupancy, dt);
    let progress = expert.map(|e| ego_progress_along_expert_route(history, map, e, route));
    let comfort = ego_is_comfortable(history, dt);
    let comfort_felt = ego_is_comfortable_as(history, dt, ComfortDefinition::Felt);
    let scores = MetricScores {
        no_ego_at_fault_collisions: collisions.score,
        drivable_area_compliance: drivable.score,
        ego_is_making_progress: progress.as_ref().map(|p| p.making_progress),
        driving_direction_compliance: direction.score,
        ego_progress_along_expert_route: progress.as_ref().map(|p| p.score),
        time_to_collision_within_bound: ttc.score,
        speed_limit_compliance: speed.score,
        ego_is_comfortable: comfort.score,
    };
    let duration = match (history.observations.first(), history.observations.last()) {
        (Some(a), Some(b)) => b.time - a.time,
        _ => 0.0,
    };
    MetricReport {
        score: scores.closed_loop_score(),
        scores,
        steps: history.observations.len(),
        duration,
        no_ego_at_fault_collisions: collisions,
        time_to_collision_within_bound: ttc,
        drivable_area_compliance: drivable,
        driving_direction_compliance: direction,
        speed_limit_compliance: speed,
        progress,
        ego_is_comfortable: comfort,
        ego_is_comfortable_felt: comfort_felt,
    }
}
