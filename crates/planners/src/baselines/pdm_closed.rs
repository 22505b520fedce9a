//! PDM-Closed (Dauner et al., "Parting with Misconceptions about
//! Learning-based Vehicle Motion Planning", tuplan_garage), rebuilt on our
//! simulator pieces.
//!
//! Each call:
//! 1. **Proposals.** 15 = 3 lateral offsets {0, −1, +1} m from the current
//!    lane's centerline × 5 IDM target speeds {0.2, 0.4, 0.6, 0.8, 1.0} ×
//!    the speed limit. The offset is reached by a smooth lateral blend over
//!    2 s of travel (at least 8 m). Each proposal's speed comes from an IDM
//!    (min gap 1 m, headway 1.5 s, acceleration 1.5 m/s², deceleration
//!    3 m/s², exponent 10) whose leader is the nearest agent ahead,
//!    forecast at constant velocity, whose lateral extent overlaps the
//!    ego's corridor on that proposal where the ego would pass it.
//! 2. **Simulation.** Each proposal is tracked 4 s ahead with our
//!    [`LqrTracker`] driving a [`KinematicBicycle`] (ego only; agents move
//!    at constant velocity).
//! 3. **Scoring**, as tuplan_garage's PDM scorer on the simulated states:
//!    the product of the multiplicative penalties — at-fault collision (0,
//!    or 0.5 for static objects), drivable area (0 if a box corner leaves
//!    the lanes and drivable areas), driving direction (0.5 or 0 for more
//!    than 2 or 6 m driven backwards along the lane within 1 s) — times the
//!    weighted average of progress (weight 5, along-lane progress over the
//!    best progress among proposals without penalties), TTC (5; 0 if the
//!    ego, projected at constant velocity 0.3, 0.6 or 0.9 s ahead, would
//!    hit an agent ahead) and comfort (2; nuPlan's bounds on longitudinal
//!    and lateral acceleration, jerk, yaw rate and yaw acceleration). The
//!    speed-limit term of the original is left out: no proposal exceeds
//!    the limit.
//! 4. The best proposal's reference trajectory is the plan (ties go to the
//!    earlier proposal, so the centerline wins a tie), unless it predicts
//!    an at-fault collision within 2 s: then an in-lane emergency stop.

use super::lane_path::{LanePath, LateralBlend, ProfilePoint, trajectory_along};
use crate::command::PlannerStatus;
use crate::input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
use crate::safety::{ego_at_fault, emergency_trajectory, forecast_box};
use point_controller::{LqrConfig, LqrTracker};
use point_sim::idm::IdmParams;
use point_sim::{AgentKind, DT, EgoState, KinematicBicycle, OrientedBox, Trajectory};
use serde::{Deserialize, Serialize};

/// Configuration of [`PdmClosed`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PdmConfig {
    /// Lateral offsets from the centerline (m, left positive), in tie-break
    /// order. Default `[0, -1, 1]`.
    pub lateral_offsets: Vec<f64>,
    /// IDM target speeds as fractions of the speed limit. Default
    /// `[0.2, 0.4, 0.6, 0.8, 1.0]`.
    pub speed_fractions: Vec<f64>,
    /// IDM parameters (the target speed is set per proposal).
    pub idm: IdmParams,
    /// Proposal horizon (s). Default 4.0.
    pub horizon: f64,
    /// Travel time over which an offset is reached (s); at least 8 m.
    /// Default 2.0.
    pub lateral_time: f64,
    /// Weight of progress in the weighted average. Default 5.
    pub progress_weight: f64,
    /// Weight of TTC. Default 5.
    pub ttc_weight: f64,
    /// Weight of comfort. Default 2.
    pub comfort_weight: f64,
    /// Look-ahead times of the TTC check (s). Default `[0.3, 0.6, 0.9]`
    /// (nuPlan's TTC bound is 0.95 s).
    pub ttc_probes: Vec<f64>,
    /// Emergency stop when the best proposal collides within this (s).
    /// Default 2.0.
    pub emergency_time: f64,
    /// Deceleration of the emergency stop (m/s²). Default 8.0.
    pub emergency_decel: f64,
}

impl PdmConfig {
    /// tuplan_garage's IDM for PDM-Closed.
    pub const IDM: IdmParams = IdmParams {
        target_speed: None,
        min_gap: 1.0,
        headway: 1.5,
        max_accel: 1.5,
        comfortable_decel: 3.0,
        exponent: 10.0,
    };
}

impl Default for PdmConfig {
    fn default() -> Self {
        Self {
            lateral_offsets: vec![0.0, -1.0, 1.0],
            speed_fractions: vec![0.2, 0.4, 0.6, 0.8, 1.0],
            idm: Self::IDM,
            horizon: 4.0,
            lateral_time: 2.0,
            progress_weight: 5.0,
            ttc_weight: 5.0,
            comfort_weight: 2.0,
            ttc_probes: vec![0.3, 0.6, 0.9],
            emergency_time: 2.0,
            emergency_decel: 8.0,
        }
    }
}

/// nuPlan's comfort bounds.
mod comfort {
    pub const MAX_LON_ACCEL: f64 = 2.40;
    pub const MIN_LON_ACCEL: f64 = -4.05;
    pub const MAX_LAT_ACCEL: f64 = 4.89;
    pub const MAX_LON_JERK: f64 = 4.13;
    pub const MAX_YAW_RATE: f64 = 0.95;
    pub const MAX_YAW_ACCEL: f64 = 1.93;
}

/// The sub-scores of one proposal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProposalScore {
    /// At-fault collision multiplier: 1, 0.5 (static object) or 0.
    pub no_collision: f64,
    /// Time of the first at-fault collision (s from now).
    pub collision_time: Option<f64>,
    /// Track hit first.
    pub collided_track: Option<u32>,
    /// Drivable-area multiplier: 1 or 0.
    pub drivable: f64,
    /// Driving-direction multiplier: 1, 0.5 or 0.
    pub direction: f64,
    /// Along-lane progress of the simulated ego (m).
    pub progress_m: f64,
    /// Normalised progress in [0, 1].
    pub progress: f64,
    /// TTC score: 1 or 0.
    pub ttc: f64,
    /// Comfort score: 1 or 0.
    pub comfort: f64,
    /// The final score.
    pub total: f64,
}

/// One proposal with its reference trajectory and score.
#[derive(Debug, Clone, PartialEq)]
pub struct Proposal {
    /// Lateral offset (m).
    pub offset: f64,
    /// Target speed as a fraction of the limit.
    pub speed_fraction: f64,
    /// The reference trajectory (what the plan would be).
    pub trajectory: Trajectory,
    /// Its score.
    pub score: ProposalScore,
}

/// The outcome of scoring all proposals.
#[derive(Debug, Clone, PartialEq)]
pub struct PdmEvaluation {
    /// All proposals, offsets outer, speeds inner.
    pub proposals: Vec<Proposal>,
    /// Index of the best.
    pub best: usize,
    /// Whether the best predicts an at-fault collision within the
    /// emergency time, so the planner brakes instead.
    pub emergency: bool,
}

/// An agent near the ego, prepared for the proposal loop.
struct Near {
    id: u32,
    kind: AgentKind,
    /// Constant-velocity boxes at steps 0..=n + probe steps.
    boxes: Vec<OrientedBox>,
    /// Frenet start and rates on the path.
    s0: f64,
    d0: f64,
    vs: f64,
    vd: f64,
    half_len: f64,
    half_width: f64,
}

/// The PDM-Closed planner.
#[derive(Debug, Clone)]
pub struct PdmClosed {
    config: PdmConfig,
    tracker: LqrTracker,
}

impl PdmClosed {
    /// A planner with `config`, simulating proposals with nuPlan's LQR.
    pub fn new(config: PdmConfig) -> Self {
        Self {
            config,
            tracker: LqrTracker::new(LqrConfig::nuplan()),
        }
    }

    /// Its configuration.
    pub fn config(&self) -> &PdmConfig {
        &self.config
    }

    /// Generates, simulates and scores the proposals. `None` when the ego is
    /// off the map or the configuration lists no offsets or no speeds.
    pub fn evaluate(&self, input: &PlanningInput<'_>) -> Option<PdmEvaluation> {
        let cfg = &self.config;
        if cfg.lateral_offsets.is_empty() || cfg.speed_fractions.is_empty() {
            return None;
        }
        let obs = input.observation;
        let veh = input.vehicle;
        let ego = &obs.ego;
        let n = (cfg.horizon / DT).round().max(1.0) as usize;
        let probe_steps: Vec<usize> = cfg
            .ttc_probes
            .iter()
            .map(|p| (p / DT).round().max(0.0) as usize)
            .collect();
        let n_boxes = n + probe_steps.iter().copied().max().unwrap_or(0);
        let v_max = input.scene.speed_limit.max(ego.v);
        let path = LanePath::for_ego(input, v_max * cfg.horizon + 60.0)?;
        let f = path.project(&ego.pose);
        let ego_pos = ego.pose.position();
        let reach = (v_max + 40.0) * (n_boxes as f64 * DT) + veh.length;
        let near: Vec<Near> = obs
            .agents
            .iter()
            .filter(|a| (a.pose.position() - ego_pos).norm() < reach + a.length)
            .map(|a| {
                let fa = path.project(&a.pose);
                Near {
                    id: a.id,
                    kind: a.kind,
                    boxes: (0..=n_boxes)
                        .map(|k| forecast_box(a, 0.0, k as f64 * DT))
                        .collect(),
                    s0: fa.s,
                    d0: fa.d,
                    vs: a.v * fa.heading_error.cos(),
                    vd: a.v * fa.heading_error.sin(),
                    half_len: a.length / 2.0,
                    half_width: a.width / 2.0,
                }
            })
            .collect();
        let model = KinematicBicycle::new(*veh);
        let mut proposals =
            Vec::with_capacity(cfg.lateral_offsets.len() * cfg.speed_fractions.len());
        for &offset in &cfg.lateral_offsets {
            let lat = LateralBlend {
                s0: f.s,
                d0: f.d,
                d1: offset,
                length: (ego.v * cfg.lateral_time).max(8.0),
            };
            for &fraction in &cfg.speed_fractions {
                let profile = self.idm_profile(input, &path, &lat, f.s, fraction, &near, n);
                let trajectory = trajectory_along(&path, &profile, &lat);
                let mut states = Vec::with_capacity(n + 1);
                states.push(*ego);
                let mut st = *ego;
                for k in 0..n {
                    let cmd = self
                        .tracker
                        .track(&st, obs.time + k as f64 * DT, &trajectory, veh);
                    st = model.step(&st, &cmd, DT);
                    states.push(st);
                }
                let score = self.score(input, &path, &profile, &states, &near, &probe_steps);
                proposals.push(Proposal {
                    offset,
                    speed_fraction: fraction,
                    trajectory,
                    score,
                });
            }
        }
        // Normalise progress by the best progress among unpenalised ones.
        let mult = |s: &ProposalScore| s.no_collision * s.drivable * s.direction;
        let max_progress = proposals
            .iter()
            .filter(|p| mult(&p.score) > 0.0)
            .map(|p| p.score.progress_m)
            .fold(0.0, f64::max);
        let weight_sum = cfg.progress_weight + cfg.ttc_weight + cfg.comfort_weight;
        let mut best = 0;
        for p in proposals.iter_mut() {
            let s = &mut p.score;
            s.progress = if max_progress > 0.1 {
                (s.progress_m / max_progress).clamp(0.0, 1.0)
            } else {
                1.0
            };
            s.total = mult(s)
                * (cfg.progress_weight * s.progress
                    + cfg.ttc_weight * s.ttc
                    + cfg.comfort_weight * s.comfort)
                / weight_sum;
        }
        for (i, p) in proposals.iter().enumerate() {
            if p.score.total > proposals[best].score.total + 1e-9 {
                best = i;
            }
        }
        let emergency = proposals[best]
            .score
            .collision_time
            .is_some_and(|t| t <= cfg.emergency_time);
        Some(PdmEvaluation {
            proposals,
            best,
            emergency,
        })
    }

    /// IDM speed profile of one proposal, with the leader searched per step
    /// in the proposal's corridor.
    #[allow(clippy::too_many_arguments)]
    fn idm_profile(
        &self,
        input: &PlanningInput<'_>,
        path: &LanePath,
        lat: &LateralBlend,
        s0: f64,
        fraction: f64,
        near: &[Near],
        n: usize,
    ) -> Vec<ProfilePoint> {
        let veh = input.vehicle;
        let t0 = input.observation.time;
        let half_w = veh.width / 2.0;
        let mut out = Vec::with_capacity(n + 1);
        let (mut s, mut v) = (s0, input.observation.ego.v.max(0.0));
        for k in 0..=n {
            let tau = k as f64 * DT;
            let centre = s + veh.rear_axle_to_center;
            let leader = near
                .iter()
                .filter_map(|a| {
                    let sa = a.s0 + a.vs * tau;
                    let da = a.d0 + a.vd * tau;
                    // The proposal's offset where the ego will pass the agent.
                    let d = lat.eval(sa - veh.rear_axle_to_center).0;
                    ((da - d).abs() < a.half_width + half_w && sa > centre)
                        .then(|| (sa - a.half_len - centre - veh.length / 2.0, a.vs))
                })
                .min_by(|x, y| x.0.total_cmp(&y.0));
            let target = fraction * path.speed_limit_at(s);
            let a = self.config.idm.accel(v, target, leader);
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

    /// Scores one simulated proposal (progress not yet normalised).
    fn score(
        &self,
        input: &PlanningInput<'_>,
        path: &LanePath,
        profile: &[ProfilePoint],
        states: &[EgoState],
        near: &[Near],
        probe_steps: &[usize],
    ) -> ProposalScore {
        let veh = input.vehicle;
        let map = input.map;
        let mut no_collision = 1.0f64;
        let mut collision_time = None;
        let mut collided_track = None;
        let mut drivable = 1.0;
        let mut ttc = 1.0;
        // Each track counts once, classified at its first contact.
        let mut touched = vec![false; near.len()];
        for (k, st) in states.iter().enumerate() {
            let ego_box = st.bounding_box(veh);
            if k > 0 {
                for (i, a) in near.iter().enumerate() {
                    if touched[i] || !ego_box.intersects(&a.boxes[k]) {
                        continue;
                    }
                    touched[i] = true;
                    if ego_at_fault(&ego_box, st.v, &a.boxes[k]) {
                        let m = if a.kind == AgentKind::StaticObject {
                            0.5
                        } else {
                            0.0
                        };
                        if collision_time.is_none() {
                            collision_time = Some(k as f64 * DT);
                            collided_track = Some(a.id);
                        }
                        no_collision = no_collision.min(m);
                    }
                }
            }
            if drivable > 0.0 && k > 0 && !ego_box.corners().iter().all(|c| map.is_drivable(*c)) {
                drivable = 0.0;
            }
            if ttc > 0.0 && st.v > 0.05 {
                'probe: for &j in probe_steps {
                    let ahead = OrientedBox::new(
                        ego_box.center.advanced(st.v * j as f64 * DT),
                        ego_box.length,
                        ego_box.width,
                    );
                    for a in near {
                        let other = &a.boxes[(k + j).min(a.boxes.len() - 1)];
                        if ahead.intersects(other) && ego_at_fault(&ahead, st.v, other) {
                            ttc = 0.0;
                            break 'probe;
                        }
                    }
                }
            }
        }
        // Along-lane progress and backward motion, per step.
        let mut progress_m = 0.0;
        let mut backward: Vec<f64> = Vec::with_capacity(states.len());
        for k in 1..states.len() {
            let tangent = path.line().pose_at(profile[k - 1].s).forward();
            let inc = (states[k].pose.position() - states[k - 1].pose.position()).dot(&tangent);
            progress_m += inc;
            backward.push((-inc).max(0.0));
        }
        let window = (1.0 / DT).round() as usize;
        let worst_back = backward
            .windows(window.min(backward.len()).max(1))
            .map(|w| w.iter().sum::<f64>())
            .fold(0.0, f64::max);
        let direction = if worst_back > 6.0 {
            0.0
        } else if worst_back > 2.0 {
            0.5
        } else {
            1.0
        };
        ProposalScore {
            no_collision,
            collision_time,
            collided_track,
            drivable,
            direction,
            progress_m,
            progress: 0.0,
            ttc,
            comfort: comfort_score(states, veh.wheelbase),
            total: 0.0,
        }
    }
}

impl Default for PdmClosed {
    fn default() -> Self {
        Self::new(PdmConfig::default())
    }
}

/// 1 when the simulated states stay within nuPlan's comfort bounds, else 0.
/// Jerk and yaw acceleration are central differences over ±0.2 s.
fn comfort_score(states: &[EgoState], wheelbase: f64) -> f64 {
    let yaw_rate: Vec<f64> = states
        .iter()
        .map(|s| s.v * s.steer.tan() / wheelbase)
        .collect();
    let ok_point = states.iter().zip(&yaw_rate).all(|(s, &w)| {
        s.a <= comfort::MAX_LON_ACCEL
            && s.a >= comfort::MIN_LON_ACCEL
            && (s.v * w).abs() <= comfort::MAX_LAT_ACCEL
            && w.abs() <= comfort::MAX_YAW_RATE
    });
    let h = 2;
    let ok_rates = (h..states.len().saturating_sub(h)).all(|k| {
        let jerk = (states[k + h].a - states[k - h].a) / (2.0 * h as f64 * DT);
        let yaw_acc = (yaw_rate[k + h] - yaw_rate[k - h]) / (2.0 * h as f64 * DT);
        jerk.abs() <= comfort::MAX_LON_JERK && yaw_acc.abs() <= comfort::MAX_YAW_ACCEL
    });
    if ok_point && ok_rates { 1.0 } else { 0.0 }
}

impl EgoPlanner for PdmClosed {
    fn name(&self) -> String {
        "pdm_closed".into()
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        let horizon = self.config.horizon.max(4.0);
        let Some(mut eval) = self.evaluate(input) else {
            return Plan {
                trajectory: emergency_trajectory(input, 3.0, horizon),
                status: PlannerStatus::Blocked,
                info: PlanInfo {
                    note: Some(
                        "pdm_closed: no proposals (off the map or none configured), stopping"
                            .into(),
                    ),
                    ..PlanInfo::default()
                },
            };
        };
        let best = &eval.proposals[eval.best];
        let note = format!(
            "pdm_closed: offset {:+.1} m, speed {:.1} x limit, score {:.3}",
            best.offset, best.speed_fraction, best.score.total
        );
        if eval.emergency {
            return Plan {
                trajectory: emergency_trajectory(input, self.config.emergency_decel, horizon),
                status: PlannerStatus::Running,
                info: PlanInfo {
                    note: Some(format!(
                        "pdm_closed: emergency stop, collision with track {} predicted in {:.1} s",
                        best.score.collided_track.unwrap_or(0),
                        best.score.collision_time.unwrap_or(0.0)
                    )),
                    ..PlanInfo::default()
                },
            };
        }
        let best = eval.best;
        Plan {
            trajectory: eval.proposals.swap_remove(best).trajectory,
            status: PlannerStatus::Running,
            info: PlanInfo {
                note: Some(note),
                ..PlanInfo::default()
            },
        }
    }
}
