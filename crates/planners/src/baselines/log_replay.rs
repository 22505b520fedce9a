//! Log replay: the ego follows the expert's trajectory from the current
//! time (nuPlan's `LogFuturePlanner`). The tracker closes the loop, so the
//! ego reproduces the expert up to tracking error.

use crate::command::PlannerStatus;
use crate::input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
use crate::safety::emergency_trajectory;
use point_sim::geometry::wrap_angle;
use point_sim::{DT, Trajectory, TrajectoryPoint};

/// The log-replay planner.
#[derive(Debug, Clone)]
pub struct LogReplay {
    horizon: f64,
}

impl LogReplay {
    /// Replays `horizon` seconds of the expert each tick (at least 4 s).
    pub fn new(horizon: f64) -> Self {
        Self {
            horizon: horizon.max(4.0),
        }
    }
}

impl Default for LogReplay {
    /// An 8 s horizon.
    fn default() -> Self {
        Self::new(8.0)
    }
}

impl EgoPlanner for LogReplay {
    fn name(&self) -> String {
        "log_replay".into()
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        let obs = input.observation;
        let n = (self.horizon / DT).round() as usize;
        let expert = match input.expert {
            Some(e) if !e.is_empty() => e,
            _ => {
                return Plan {
                    trajectory: emergency_trajectory(input, 3.0, n as f64 * DT),
                    status: PlannerStatus::Blocked,
                    info: PlanInfo {
                        note: Some("log_replay: no expert trajectory, stopping".into()),
                        ..PlanInfo::default()
                    },
                };
            }
        };
        let last = expert.len() - 1;
        let k0 = obs.step as usize;
        let points = (0..=n)
            .map(|i| {
                let k = k0 + i;
                let idx = k.min(last);
                let st = &expert[idx];
                // Past the end of the log the expert stands at its last pose.
                let beyond = k >= last;
                let (a, curvature) = if beyond {
                    (0.0, 0.0)
                } else {
                    let nx = &expert[idx + 1];
                    let ds = (nx.pose.position() - st.pose.position()).norm();
                    let kappa = if ds > 1e-3 {
                        wrap_angle(nx.pose.heading - st.pose.heading) / ds
                    } else {
                        0.0
                    };
                    ((nx.v - st.v) / DT, kappa)
                };
                TrajectoryPoint {
                    t: obs.time + i as f64 * DT,
                    pose: st.pose,
                    v: if k > last { 0.0 } else { st.v },
                    a,
                    curvature,
                }
            })
            .collect();
        Plan {
            trajectory: Trajectory::new(points),
            status: if k0 >= last {
                PlannerStatus::Done
            } else {
                PlannerStatus::Running
            },
            info: PlanInfo::default(),
        }
    }
}
