//! The safety layer: the last check between any planner and the tracker.
//!
//! Every tick, [`SafetyLayer::filter`] vets the planned trajectory before the
//! LQR tracker sees it, whichever planner (one of the five, a baseline, or a
//! schedule) produced it:
//!
//! 1. **Predicted collision.** The ego's box along the plan (rear-axle pose
//!    offset by 1.461 m to the box centre) is tested with parry2d against
//!    every agent's forecast box at the same time, 0.1 s apart over
//!    [`SafetyConfig::collision_horizon`] (2 s). Agents are forecast at
//!    constant velocity; a track that the layer has seen *braking*
//!    (speed drop of more than [`SafetyConfig::braking_threshold`] m/s²
//!    between two ticks) is forecast at that constant deceleration until it
//!    stops. A constant-velocity forecast alone notices a leader braking at
//!    6 m/s² from a 15 m gap only about 1 s after it starts, which leaves no
//!    margin for the ego to stop; the braking-aware forecast notices it
//!    within a few tenths of a second.
//! 2. **Low time to collision.** The scene graph's lead vehicle in the ego's
//!    lane has a TTC (gap over closing speed, current speeds) under
//!    [`SafetyConfig::ttc_threshold`] (1.5 s) while closing at more than
//!    [`SafetyConfig::ttc_min_closing`].
//! 3. **Stopping distance.** The lead vehicle in the ego's lane is closer
//!    than the ego needs to stop behind it: the bumper gap is below
//!    `v·t_r + v²/(2·a) − v_l²/(2·a_l) + margin`, with the ego's speed `v`,
//!    [`SafetyConfig::stopping_reaction`] `t_r` (0.4 s: a tick, the 0.2 s
//!    acceleration lag and the tracker's response), the deceleration an
//!    emergency stop achieves [`SafetyConfig::stopping_decel`] `a` (7 m/s²,
//!    below the commanded 8 m/s² as the tracker executes it), the lead's
//!    speed `v_l`, its deceleration `a_l` (the one seen, for a track seen
//!    braking, else `a`: it can brake as hard as we can) and
//!    [`SafetyConfig::stopping_margin`] (2 m), while the ego moves faster
//!    than 1 m/s. The TTC rule alone fires
//!    too late at speed: closing on a stopped queue at 25 m/s, TTC 1.5 s is
//!    37.5 m, and stopping takes 10 + 45 = 55 m.
//! 4. **Invalid plan.** An empty trajectory or one with non-finite values.
//!
//! Only collisions that would be the ego's fault count: at a track's first
//! predicted contact the ego must be moving and the other box's centre must
//! lie ahead of the ego's box centre. Vehicles behind are never braked for:
//! a rear-end collision is not the ego's fault and braking makes it worse.
//!
//! On danger the plan is replaced by an in-lane emergency stop: constant
//! deceleration [`SafetyConfig::emergency_decel`] (8 m/s², the braking
//! limit the simulator's IDM also uses) along the current lane's
//! centerline. nuPlan's LQR tracks it with `a = 10/11 (v_ref(t+1 s) − v)`,
//! so the executed deceleration is about 7.3 m/s² above 8 m/s and decays
//! in proportion to the speed below it. The layer stays engaged until the
//! planner's own plan has been judged safe for
//! [`SafetyConfig::release_ticks`] consecutive ticks. Every tick on which
//! it replaces a plan is recorded as an [`Intervention`] with its reason.

use crate::input::{Plan, PlanningInput};
use crate::lane_path::{LanePath, LateralBlend, braking_profile, trajectory_along};
use point_sim::behaviour::PlannerStatus;
use point_sim::{DT, OrientedBox, Pose, TrackedAgent, Trajectory, TrajectoryPoint};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Tunables of the safety layer. Defaults are documented on each field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SafetyConfig {
    /// How far ahead the plan is checked for collisions (s). Default 2.0.
    pub collision_horizon: f64,
    /// TTC to the lead vehicle under which the layer intervenes (s).
    /// Default 1.5: closing at 15 m/s that is a 22.5 m gap, which needs
    /// 5 m/s² of braking to avoid contact.
    pub ttc_threshold: f64,
    /// The TTC rule applies only while closing faster than this (m/s), so
    /// that creeping up in a queue does not trigger it. Default 1.0.
    pub ttc_min_closing: f64,
    /// Deceleration of the emergency stop (m/s², positive). Default 8.0.
    pub emergency_decel: f64,
    /// Consecutive clear ticks after which the planner's plan passes again.
    /// Default 5 (0.5 s).
    pub release_ticks: u32,
    /// Whether tracks seen braking are forecast at their deceleration
    /// rather than at constant velocity. Default true.
    pub braking_forecast: bool,
    /// Speed drop rate above which a track counts as braking (m/s²).
    /// Default 1.0.
    pub braking_threshold: f64,
    /// Extra length added to the front and back of the ego's box in the
    /// collision check (m). Default 0.3.
    pub longitudinal_margin: f64,
    /// Length of the emergency trajectory (s). Default 6.0.
    pub trajectory_horizon: f64,
    /// Whether the stopping-distance rule (3 in the module docs) applies.
    /// Default true.
    pub stopping_distance: bool,
    /// Reaction time of the stopping-distance rule (s): a tick, the
    /// acceleration lag and the tracker's response. Default 0.4.
    pub stopping_reaction: f64,
    /// Deceleration an emergency stop achieves, as the tracker executes it
    /// (m/s², positive). Default 7.0.
    pub stopping_decel: f64,
    /// Gap left at a standstill by the stopping-distance rule (m). Default 2.0.
    pub stopping_margin: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            collision_horizon: 2.0,
            ttc_threshold: 1.5,
            ttc_min_closing: 1.0,
            emergency_decel: 8.0,
            release_ticks: 5,
            braking_forecast: true,
            braking_threshold: 1.0,
            longitudinal_margin: 0.3,
            trajectory_horizon: 6.0,
            stopping_distance: true,
            stopping_reaction: 0.4,
            stopping_decel: 7.0,
            stopping_margin: 2.0,
        }
    }
}

/// Why the safety layer replaced a plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum InterventionReason {
    /// The plan hits `track` (at the ego's fault) `in_s` seconds from now.
    PredictedCollision {
        /// Track id of the other agent.
        track: u32,
        /// Time until the predicted contact (s).
        in_s: f64,
    },
    /// The lead vehicle `track` is closer than the TTC threshold.
    LowTtc {
        /// Track id of the lead vehicle.
        track: u32,
        /// Its time to collision (s).
        ttc: f64,
    },
    /// The lead vehicle `track` is closer than the ego needs to stop
    /// behind it.
    StoppingDistance {
        /// Track id of the lead vehicle.
        track: u32,
        /// Its bumper gap (m).
        gap: f64,
        /// The gap the ego needs (m).
        needed: f64,
    },
    /// The plan had no samples or non-finite values.
    InvalidPlan,
    /// The danger has cleared for `clear_ticks` ticks; braking continues
    /// until it has been clear for `release_ticks`.
    Holding {
        /// Consecutive clear ticks so far.
        clear_ticks: u32,
    },
}

impl std::fmt::Display for InterventionReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InterventionReason::PredictedCollision { track, in_s } => {
                write!(f, "predicted collision with track {track} in {in_s:.1} s")
            }
            InterventionReason::LowTtc { track, ttc } => {
                write!(f, "ttc {ttc:.2} s to lead track {track}")
            }
            InterventionReason::StoppingDistance { track, gap, needed } => write!(
                f,
                "gap {gap:.1} m to lead track {track}, {needed:.1} m needed to stop"
            ),
            InterventionReason::InvalidPlan => write!(f, "invalid plan"),
            InterventionReason::Holding { clear_ticks } => {
                write!(f, "holding, clear for {clear_ticks} ticks")
            }
        }
    }
}

/// One tick on which the safety layer replaced the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Intervention {
    /// Simulation step.
    pub step: u32,
    /// Simulation time (s).
    pub time: f64,
    /// Why.
    pub reason: InterventionReason,
    /// Whether this tick started an engagement (the previous tick passed
    /// the plan).
    pub onset: bool,
    /// Ego speed at that tick (m/s).
    pub ego_speed: f64,
    /// Status the replaced plan reported.
    pub planner_status: PlannerStatus,
}

/// What [`SafetyLayer::filter`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyOutcome {
    /// The plan to track: the planner's, or the emergency stop.
    pub plan: Plan,
    /// The intervention of this tick, if the plan was replaced.
    pub intervention: Option<Intervention>,
}

/// The safety layer. Keep one per run: it remembers track speeds (to
/// notice braking) and whether it is engaged.
#[derive(Debug, Clone)]
pub struct SafetyLayer {
    config: SafetyConfig,
    engaged: bool,
    clear_ticks: u32,
    interventions: Vec<Intervention>,
    /// Last seen `(step, speed)` per track.
    last_speed: BTreeMap<u32, (u32, f64)>,
}

impl SafetyLayer {
    /// A fresh layer.
    pub fn new(config: SafetyConfig) -> Self {
        Self {
            config,
            engaged: false,
            clear_ticks: 0,
            interventions: Vec::new(),
            last_speed: BTreeMap::new(),
        }
    }

    /// Its configuration.
    pub fn config(&self) -> &SafetyConfig {
        &self.config
    }

    /// Every intervention so far, in tick order.
    pub fn interventions(&self) -> &[Intervention] {
        &self.interventions
    }

    /// Whether the layer is currently braking.
    pub fn is_engaged(&self) -> bool {
        self.engaged
    }

    /// Vets `plan` for this tick; call exactly once per tick, in order.
    pub fn filter(&mut self, plan: Plan, input: &PlanningInput<'_>) -> SafetyOutcome {
        let accels = self.update_accelerations(input);
        let danger = self.assess(&plan, input, &accels);
        let reason = match danger {
            Some(reason) => {
                self.clear_ticks = 0;
                Some(reason)
            }
            None if self.engaged => {
                self.clear_ticks += 1;
                (self.clear_ticks < self.config.release_ticks).then_some(
                    InterventionReason::Holding {
                        clear_ticks: self.clear_ticks,
                    },
                )
            }
            None => None,
        };
        let Some(reason) = reason else {
            self.engaged = false;
            self.clear_ticks = 0;
            return SafetyOutcome {
                plan,
                intervention: None,
            };
        };
        let onset = !self.engaged;
        self.engaged = true;
        let obs = input.observation;
        let intervention = Intervention {
            step: obs.step,
            time: obs.time,
            reason,
            onset,
            ego_speed: obs.ego.v,
            planner_status: plan.status,
        };
        self.interventions.push(intervention.clone());
        let mut info = plan.info;
        info.note = Some(match info.note {
            Some(n) => format!("safety: emergency stop ({reason}); planner: {n}"),
            None => format!("safety: emergency stop ({reason})"),
        });
        SafetyOutcome {
            plan: Plan {
                trajectory: emergency_trajectory(
                    input,
                    self.config.emergency_decel,
                    self.config.trajectory_horizon,
                ),
                status: plan.status,
                info,
            },
            intervention: Some(intervention),
        }
    }

    /// Estimated accelerations of the tracks seen braking this tick, and
    /// the speed memory updated.
    fn update_accelerations(&mut self, input: &PlanningInput<'_>) -> BTreeMap<u32, f64> {
        let obs = input.observation;
        let mut accels = BTreeMap::new();
        for a in &obs.agents {
            if let Some(&(step, v)) = self.last_speed.get(&a.id) {
                let ticks = obs.step.saturating_sub(step);
                if (1..=3).contains(&ticks) {
                    let acc = (a.v - v) / (ticks as f64 * DT);
                    if acc < -self.config.braking_threshold {
                        accels.insert(a.id, acc.max(-12.0));
                    }
                }
            }
        }
        self.last_speed = obs.agents.iter().map(|a| (a.id, (obs.step, a.v))).collect();
        accels
    }

    /// The reason to intervene this tick, if any.
    fn assess(
        &self,
        plan: &Plan,
        input: &PlanningInput<'_>,
        accels: &BTreeMap<u32, f64>,
    ) -> Option<InterventionReason> {
        let traj = &plan.trajectory;
        let finite = |p: &TrajectoryPoint| {
            p.t.is_finite()
                && p.pose.x.is_finite()
                && p.pose.y.is_finite()
                && p.pose.heading.is_finite()
                && p.v.is_finite()
        };
        if traj.is_empty() || !traj.points.iter().all(finite) {
            return Some(InterventionReason::InvalidPlan);
        }
        let obs = input.observation;
        let veh = input.vehicle;
        let n = (self.config.collision_horizon / DT).round() as usize;
        let ego_len = veh.length + 2.0 * self.config.longitudinal_margin;
        // Only agents that could be reached within the horizon (agents
        // faster than 40 m/s are not expected).
        let max_v = traj
            .points
            .iter()
            .map(|p| p.v.abs())
            .fold(obs.ego.v.abs(), f64::max);
        let reach = (max_v + 40.0) * self.config.collision_horizon + veh.length;
        let ego_pos = obs.ego.pose.position();
        let near: Vec<(&TrackedAgent, f64)> = obs
            .agents
            .iter()
            .filter(|a| (a.pose.position() - ego_pos).norm() < reach + a.length)
            .map(|a| {
                let acc = if self.config.braking_forecast {
                    accels.get(&a.id).copied().unwrap_or(0.0)
                } else {
                    0.0
                };
                (a, acc)
            })
            .collect();
        // A track's first contact decides whether it is the ego's fault;
        // later overlaps with the same track are the same collision.
        let mut dismissed = vec![false; near.len()];
        for k in 0..=n {
            let tau = k as f64 * DT;
            let (ego_pose, ego_v) = if k == 0 {
                (obs.ego.pose, obs.ego.v)
            } else {
                let p = traj.sample(obs.time + tau).expect("non-empty");
                (p.pose, p.v)
            };
            let ego_box = OrientedBox::new(
                ego_pose.advanced(veh.rear_axle_to_center),
                ego_len,
                veh.width,
            );
            for (i, &(agent, acc)) in near.iter().enumerate() {
                if dismissed[i] {
                    continue;
                }
                let other = forecast_box(agent, acc, tau);
                if ego_box.intersects(&other) {
                    if ego_at_fault(&ego_box, ego_v, &other) {
                        return Some(InterventionReason::PredictedCollision {
                            track: agent.id,
                            in_s: tau,
                        });
                    }
                    dismissed[i] = true;
                }
            }
        }
        let lead = input.scene.current.as_ref().and_then(|l| l.lead.as_ref())?;
        let needed = self.stopping_gap(obs.ego.v, lead.speed, accels.get(&lead.id).copied());
        // Standing or creeping in a queue is not a danger this rule sees.
        if self.config.stopping_distance && obs.ego.v > 1.0 && lead.gap < needed {
            return Some(InterventionReason::StoppingDistance {
                track: lead.id,
                gap: lead.gap,
                needed,
            });
        }
        let ttc = lead.ttc?;
        (ttc < self.config.ttc_threshold && -lead.rel_speed > self.config.ttc_min_closing)
            .then_some(InterventionReason::LowTtc {
                track: lead.id,
                ttc,
            })
    }
}

impl SafetyLayer {
    /// The bumper gap the ego at speed `v` needs to stop behind a lead at
    /// speed `v_lead` that may brake (at `lead_accel`, when it is seen
    /// braking; else as hard as the ego can): rule 3 of the module docs.
    pub fn stopping_gap(&self, v: f64, v_lead: f64, lead_accel: Option<f64>) -> f64 {
        let c = &self.config;
        let v = v.max(0.0);
        let v_lead = v_lead.max(0.0);
        let a = c.stopping_decel.max(1e-3);
        let a_lead = lead_accel.map_or(a, |x| (-x).max(1e-3));
        v * c.stopping_reaction + v * v / (2.0 * a) - v_lead * v_lead / (2.0 * a_lead)
            + c.stopping_margin
    }
}

/// The distance an agent covers in `tau` seconds from speed `v` at
/// constant acceleration `acc` (≤ 0 stops it, then it stays).
pub fn forecast_distance(v: f64, acc: f64, tau: f64) -> f64 {
    if acc < 0.0 {
        let t_stop = v.max(0.0) / -acc;
        let t = tau.min(t_stop);
        v * t + 0.5 * acc * t * t
    } else {
        v * tau + 0.5 * acc * tau * tau
    }
}

/// An agent's box `tau` seconds ahead, moving straight along its heading
/// at constant acceleration `acc` (0 = constant velocity).
pub fn forecast_box(agent: &TrackedAgent, acc: f64, tau: f64) -> OrientedBox {
    OrientedBox::new(
        agent.pose.advanced(forecast_distance(agent.v, acc, tau)),
        agent.length,
        agent.width,
    )
}

/// Whether a contact between the ego's box and `other` would be the ego's
/// fault: the ego is moving (faster than 0.05 m/s) and the other box's
/// centre lies ahead of the ego's box centre along the ego's heading.
/// Contacts from behind, and contacts while the ego stands still, are not.
pub fn ego_at_fault(ego_box: &OrientedBox, ego_speed: f64, other: &OrientedBox) -> bool {
    if ego_speed <= 0.05 {
        return false;
    }
    let rel = other.center.position() - ego_box.center.position();
    rel.dot(&ego_box.center.forward()) >= 0.0
}

/// An in-lane emergency stop from the current state: constant deceleration
/// `decel` (m/s², positive) along the current lane's centerline, the
/// lateral offset easing to the centerline over the stopping distance (at
/// least 10 m); `horizon` seconds long at 0.1 s. Off the map it brakes
/// straight ahead.
pub fn emergency_trajectory(input: &PlanningInput<'_>, decel: f64, horizon: f64) -> Trajectory {
    let ego = &input.observation.ego;
    let t0 = input.observation.time;
    let n = (horizon / DT).round().max(1.0) as usize;
    let v0 = ego.v.max(0.0);
    let stop = v0 * v0 / (2.0 * decel.max(0.1));
    match LanePath::for_ego(input, stop + 30.0) {
        Some(path) => {
            let f = path.project(&ego.pose);
            let profile = braking_profile(t0, f.s, v0, decel, DT, n);
            let lat = LateralBlend {
                s0: f.s,
                d0: f.d,
                d1: 0.0,
                length: stop.max(10.0),
            };
            trajectory_along(&path, &profile, &lat)
        }
        None => Trajectory::new(
            braking_profile(t0, 0.0, v0, decel, DT, n)
                .into_iter()
                .map(|p| TrajectoryPoint {
                    t: p.t,
                    pose: Pose::new(
                        ego.pose.x + p.s * ego.pose.heading.cos(),
                        ego.pose.y + p.s * ego.pose.heading.sin(),
                        ego.pose.heading,
                    ),
                    v: p.v,
                    a: p.a,
                    curvature: 0.0,
                })
                .collect(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stopping_gap_is_reaction_plus_braking_minus_the_leads_braking() {
        let layer = SafetyLayer::new(SafetyConfig::default());
        // A stopped lead at 25 m/s: 25·0.4 + 25²/(2·7) + 2 = 10 + 44.64 + 2.
        assert!((layer.stopping_gap(25.0, 0.0, None) - 56.642_857).abs() < 1e-5);
        // A lead at the same speed, not seen braking, brakes as hard as we
        // can: only the reaction distance and the margin remain.
        assert!((layer.stopping_gap(25.0, 25.0, None) - 12.0).abs() < 1e-9);
        // A lead seen braking at 8 m/s² from 20 m/s stops in 25 m.
        let g = layer.stopping_gap(25.0, 20.0, Some(-8.0));
        assert!((g - (10.0 + 625.0 / 14.0 - 25.0 + 2.0)).abs() < 1e-9, "{g}");
        // Standing still needs only the margin.
        assert!((layer.stopping_gap(0.0, 0.0, None) - 2.0).abs() < 1e-12);
    }
}
