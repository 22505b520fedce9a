//! Log replay: the ego follows the expert's trajectory from the current
//! time (nuPlan's `LogFuturePlanner`). The tracker closes the loop, so the
//! ego reproduces the expert up to tracking error. Past the end of the log
//! the last expert state is extrapolated at constant velocity, and the
//! status turns `Done`.

use crate::input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
use crate::safety::emergency_trajectory;
use point_sim::behaviour::PlannerStatus;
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
                let t = obs.time + i as f64 * DT;
                if k >= last {
                    // Past the end of the log the expert's last state is
                    // extrapolated at constant velocity.
                    let st = &expert[last];
                    let ds = st.v * (k - last) as f64 * DT;
                    return TrajectoryPoint {
                        t,
                        pose: st.pose.advanced(ds),
                        v: st.v,
                        a: 0.0,
                        curvature: 0.0,
                    };
                }
                let (st, nx) = (&expert[k], &expert[k + 1]);
                let ds = (nx.pose.position() - st.pose.position()).norm();
                let curvature = if ds > 1e-3 {
                    wrap_angle(nx.pose.heading - st.pose.heading) / ds
                } else {
                    0.0
                };
                TrajectoryPoint {
                    t,
                    pose: st.pose,
                    v: st.v,
                    a: (nx.v - st.v) / DT,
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
