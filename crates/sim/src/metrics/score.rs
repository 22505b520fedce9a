//! The closed-loop score that combines the metrics, as nuPlan's CLS:
//!
//! ```text
//! score = collisions · drivable · making_progress · direction
//!       · (5·progress + 5·ttc + 4·speed_limit + 2·comfort) / 16
//! ```
//!
//! Without an expert the two progress metrics are unknown; they then count
//! as 1, the convention nuPlan applies when the expert's route cannot be
//! found ("the planner gets the score").

use serde::{Deserialize, Serialize};

/// Weight of `ego_progress_along_expert_route`.
pub const W_PROGRESS: f64 = 5.0;
/// Weight of `time_to_collision_within_bound`.
pub const W_TTC: f64 = 5.0;
/// Weight of `speed_limit_compliance`.
pub const W_SPEED_LIMIT: f64 = 4.0;
/// Weight of `ego_is_comfortable`.
pub const W_COMFORT: f64 = 2.0;

/// The score of every metric, each in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MetricScores {
    /// `no_ego_at_fault_collisions` (multiplier).
    pub no_ego_at_fault_collisions: f64,
    /// `drivable_area_compliance` (multiplier).
    pub drivable_area_compliance: f64,
    /// `ego_is_making_progress` (multiplier); `None` without an expert.
    pub ego_is_making_progress: Option<f64>,
    /// `driving_direction_compliance` (multiplier).
    pub driving_direction_compliance: f64,
    /// `ego_progress_along_expert_route` (weight 5); `None` without an expert.
    pub ego_progress_along_expert_route: Option<f64>,
    /// `time_to_collision_within_bound` (weight 5).
    pub time_to_collision_within_bound: f64,
    /// `speed_limit_compliance` (weight 4).
    pub speed_limit_compliance: f64,
    /// `ego_is_comfortable` (weight 2).
    pub ego_is_comfortable: f64,
}

impl MetricScores {
    /// The product of the multiplier metrics.
    pub fn multiplier(&self) -> f64 {
        self.no_ego_at_fault_collisions
            * self.drivable_area_compliance
            * self.ego_is_making_progress.unwrap_or(1.0)
            * self.driving_direction_compliance
    }

    /// The weighted average of the weighted metrics.
    pub fn weighted_average(&self) -> f64 {
        (W_PROGRESS * self.ego_progress_along_expert_route.unwrap_or(1.0)
            + W_TTC * self.time_to_collision_within_bound
            + W_SPEED_LIMIT * self.speed_limit_compliance
            + W_COMFORT * self.ego_is_comfortable)
            / (W_PROGRESS + W_TTC + W_SPEED_LIMIT + W_COMFORT)
    }

    /// The closed-loop score in [0, 1].
    pub fn closed_loop_score(&self) -> f64 {
        self.multiplier() * self.weighted_average()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn perfect() -> MetricScores {
        MetricScores {
            no_ego_at_fault_collisions: 1.0,
            drivable_area_compliance: 1.0,
            ego_is_making_progress: Some(1.0),
            driving_direction_compliance: 1.0,
            ego_progress_along_expert_route: Some(1.0),
            time_to_collision_within_bound: 1.0,
            speed_limit_compliance: 1.0,
            ego_is_comfortable: 1.0,
        }
    }

    #[test]
    fn hand_made_scores() {
        assert_eq!(perfect().closed_loop_score(), 1.0);
        // 0.5 · 1 · 1 · 0.5 · (5·0.8 + 5·0 + 4·0.75 + 2·1) / 16
        //   = 0.25 · 9 / 16 = 0.140625.
        let s = MetricScores {
            no_ego_at_fault_collisions: 0.5,
            driving_direction_compliance: 0.5,
            ego_progress_along_expert_route: Some(0.8),
            time_to_collision_within_bound: 0.0,
            speed_limit_compliance: 0.75,
            ..perfect()
        };
        assert!((s.closed_loop_score() - 0.140625).abs() < 1e-12);
        // A failed multiplier zeroes everything.
        let s = MetricScores {
            ego_is_making_progress: Some(0.0),
            ..perfect()
        };
        assert_eq!(s.closed_loop_score(), 0.0);
        // Without an expert both progress metrics count as 1:
        // (5 + 5·1 + 4·0.5 + 2·0) / 16 = 0.75.
        let s = MetricScores {
            ego_is_making_progress: None,
            ego_progress_along_expert_route: None,
            speed_limit_compliance: 0.5,
            ego_is_comfortable: 0.0,
            ..perfect()
        };
        assert!((s.closed_loop_score() - 0.75).abs() < 1e-12);
    }
}
