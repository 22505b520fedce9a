//! nuPlan's IDM planner: follow the current lane's centerline (through the
//! route or the successors) at the speed the Intelligent Driver Model
//! gives behind the scene graph's lead vehicle in the ego's lane.
//!
//! nuPlan's defaults: minimum gap 1 m, time headway 1.5 s, acceleration
//! 1.0 m/s², deceleration 3.0 m/s², exponent 4; the target speed is the
//! lane's speed limit (nuPlan's planner config uses a fixed 10 m/s; the
//! benchmark asks for the limit). The leader is forecast at constant speed
//! over the horizon, and the IDM is integrated at 0.1 s over 8 s.

use crate::input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
use crate::lane_path::{LanePath, LateralBlend, ProfilePoint, trajectory_along};
use crate::safety::emergency_trajectory;
use point_sim::DT;
use point_sim::behaviour::PlannerStatus;
use point_sim::idm::IdmParams;
use serde::{Deserialize, Serialize};

/// Configuration of the [`IdmPlanner`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IdmPlannerConfig {
    /// IDM parameters; `target_speed: None` means the lane's limit.
    pub idm: IdmParams,
    /// Trajectory length (s). Default 8.0.
    pub horizon: f64,
    /// Time over which a lateral offset from the centerline is removed (s),
    /// at the current speed, over at least 10 m. Default 3.0.
    pub lateral_time: f64,
}

impl IdmPlannerConfig {
    /// nuPlan's IDM planner parameters with the target at the lane limit.
    pub const NUPLAN: IdmParams = IdmParams {
        target_speed: None,
        min_gap: 1.0,
        headway: 1.5,
        max_accel: 1.0,
        comfortable_decel: 3.0,
        exponent: 4.0,
    };
}

impl Default for IdmPlannerConfig {
    fn default() -> Self {
        Self {
            idm: Self::NUPLAN,
            horizon: 8.0,
            lateral_time: 3.0,
        }
    }
}

/// The IDM lane-following planner.
#[derive(Debug, Clone, Default)]
pub struct IdmPlanner {
    config: IdmPlannerConfig,
}

impl IdmPlanner {
    /// A planner with `config`.
    pub fn new(config: IdmPlannerConfig) -> Self {
        Self { config }
    }

    /// Its configuration.
    pub fn config(&self) -> &IdmPlannerConfig {
        &self.config
    }
}

impl EgoPlanner for IdmPlanner {
    fn name(&self) -> String {
        "idm".into()
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        let cfg = &self.config;
        let ego = &input.observation.ego;
        let n = (cfg.horizon / DT).round().max(40.0) as usize;
        let v_max = input.scene.speed_limit.max(ego.v);
        let Some(path) = LanePath::for_ego(input, v_max * cfg.horizon + 50.0) else {
            return Plan {
                trajectory: emergency_trajectory(input, cfg.idm.comfortable_decel, n as f64 * DT),
                status: PlannerStatus::Blocked,
                info: PlanInfo {
                    note: Some("idm: off the map, stopping".into()),
                    ..PlanInfo::default()
                },
            };
        };
        let f = path.project(&ego.pose);
        let lead = input
            .scene
            .current
            .as_ref()
            .and_then(|l| l.lead.as_ref())
            .map(|l| (l.gap, l.speed));
        let profile = idm_profile(&cfg.idm, &path, input.observation.time, f.s, ego.v, lead, n);
        let lat = LateralBlend {
            s0: f.s,
            d0: f.d,
            d1: 0.0,
            length: (ego.v * cfg.lateral_time).max(10.0),
        };
        Plan {
            trajectory: trajectory_along(&path, &profile, &lat),
            status: PlannerStatus::Running,
            info: PlanInfo::default(),
        }
    }
}

/// Integrates the IDM along `path` from arc length `s0` and speed `v0` at
/// time `t0` for `n` steps of 0.1 s. `lead` is the leader's bumper gap and
/// speed now, forecast at constant speed; the target speed is the IDM's or
/// the path's limit at the current arc length.
pub fn idm_profile(
    idm: &IdmParams,
    path: &LanePath,
    t0: f64,
    s0: f64,
    v0: f64,
    lead: Option<(f64, f64)>,
    n: usize,
) -> Vec<ProfilePoint> {
    let mut out = Vec::with_capacity(n + 1);
    let (mut s, mut v) = (s0, v0.max(0.0));
    for k in 0..=n {
        let tau = k as f64 * DT;
        let target = idm.target_speed.unwrap_or_else(|| path.speed_limit_at(s));
        let leader = lead.map(|(gap, vl)| (gap + vl.max(0.0) * tau - (s - s0), vl));
        let a = idm.accel(v, target, leader);
        out.push(ProfilePoint {
            t: t0 + tau,
            s,
            v,
            a,
        });
        let v_next = (v + a * DT).max(0.0);
        s += 0.5 * (v + v_next) * DT;
        v = v_next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_sim::lane_graph::straight_road;
    use point_sim::{LaneGraph, LaneId};

    #[test]
    fn free_road_accelerates_towards_the_limit_and_leader_slows_it() {
        let g = LaneGraph::new(straight_road(1, 3.5, 1000.0, 20.0)).unwrap();
        let path = LanePath::from_lane(&g, LaneId(0), &[], 0.0, 500.0);
        let idm = IdmPlannerConfig::NUPLAN;
        let p = idm_profile(&idm, &path, 0.0, 0.0, 10.0, None, 80);
        // a = 1 · (1 − (10/20)^4) = 0.9375 at the start.
        assert!((p[0].a - 0.9375).abs() < 1e-12);
        assert!(p[80].v > 16.0 && p[80].v < 20.0, "{}", p[80].v);
        // A stopped car 30 m ahead: the ego brakes and stays behind it.
        let p = idm_profile(&idm, &path, 0.0, 0.0, 10.0, Some((30.0, 0.0)), 200);
        assert!(p[0].a < -1.0);
        let last = p.last().unwrap();
        assert!(last.s < 30.0 && last.s > 25.0, "{}", last.s);
        assert!(last.v < 0.1);
    }
}
