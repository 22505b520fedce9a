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
//!    The proposal IDM's output is clipped to [−3, 1.5] m/s² and its gap
//!    floored at 1 m, as tuplan_garage's batch IDM does (not the
//!    simulator's physical [−8, 1.5] and 0.01 m).
//! 2. **Simulation.** Each proposal is tracked 4 s ahead with our
//!    [`LqrTracker`] driving a [`KinematicBicycle`] (ego only; agents move
//!    at constant velocity). Agents are observed within 50 m of the ego
//!    ([`PdmConfig::observation_radius`]); a track the ego has already
//!    touched is left out from then on, as tuplan_garage does.
//! 3. **Scoring**, as tuplan_garage's PDM scorer on the simulated states:
//!    the product of the multiplicative penalties — at-fault collision (0,
//!    or 0.5 for static objects), classified by nuPlan's collision types
//!    (the simulator's metric, [`collision_type`]), drivable area (0 if a
//!    box corner leaves the lanes and drivable areas), driving direction
//!    (0.5 or 0 for more than 2 or 6 m driven backwards along the lane
//!    within 1 s) — times the weighted average of progress (weight 5,
//!    along-lane progress over the best progress among proposals without
//!    penalties), TTC (5; 0 if the ego, projected at constant velocity 0,
//!    0.3, 0.6 or 0.9 s ahead, would touch a track that nuPlan's TTC metric
//!    counts: ahead within 30°, or not behind while the ego is across lanes
//!    or in an intersection, [`is_relevant`]) and comfort (2; nuPlan's
//!    comfort metric on the simulated states, Savitzky–Golay smoothed, with
//!    lateral acceleration 0, [`nuplan_signals_of`]). Like the original it
//!    has no speed-limit term.
//! 4. The best proposal's reference trajectory is the plan (ties go to the
//!    earlier proposal, so the centerline wins a tie), unless the ego is at
//!    most 5 m/s fast and the best predicts an at-fault collision within
//!    2 s: then tuplan_garage's emergency brake, an in-lane stop whose
//!    deceleration follows a proportional law on the speed,
//!    [`PdmConfig::emergency_gain`] × v, capped at 4.05 m/s² (nuPlan's
//!    comfort bound).
//!
//! **Deliberate differences** from tuplan_garage: agents are forecast at
//! 0.1 s (tuplan_garage: 0.2 s; [`PdmConfig::forecast_steps`] = 2 gives
//! its sampling), the path is rebuilt each tick from the
//! current lane and its successors (tuplan_garage fixes a route by
//! Dijkstra at the start and treats the path's end as a stopped leader),
//! the output trajectory is the 4 s proposal (tuplan_garage extends it to
//! 8 s; [`PdmConfig::horizon`] sets both, and the tracker only reads the
//! first second), and
//! driving direction is scored by backward travel (tuplan_garage: distance
//! driven off the route lanes). Our scenarios have no route graph to
//! search, so the first two would change nothing on them.
//!
//! # Score modifiers (Diffusion-ES-style reward shaping)
//!
//! [`ScoreModifiers`] change the proposals and the scorer from outside (the
//! bench's `diffusion-es-style` method fills them from an LLM's reward
//! terms). With every field `None` nothing changes: the same 15 proposals
//! and the same arithmetic, bit for bit. Each field acts as follows.
//!
//! - **Preferred lane** (index counted from the right, as in the scene
//!   graph). Walking `k = preferred − current` neighbours from the current
//!   lane (as far as the road goes) gives a target lane; its centerline
//!   point nearest the ego's box centre, projected onto the path, gives the
//!   target offset `d*` (about ±k lane widths; 0 once in that lane). When
//!   `|d*| > 0.5 m`, `d*` is added as one more lateral option (one more
//!   proposal per speed fraction), blended over
//!   `L = max(v · lane_change_time, 8 m)` (4 s by default, so the peak
//!   lateral acceleration of the quintic blend, `5.77 · |d*| · v² / L²`,
//!   is about 1.3 m/s² for one 3.5 m lane at any speed above 2 m/s). The
//!   weighted average gets one more term, weight [`PdmConfig::lane_weight`]:
//!   `lane = max(0, 1 − |d₁ − d*| / w)`, with `d₁` the proposal's final
//!   reference offset and `w` the current lane's width: a proposal ending
//!   on the target centerline scores 1, one lane off scores 0.
//! - **Speed cap** `c` (m/s): every proposal's IDM target becomes
//!   `min(fraction · limit, c)`; from above the cap the IDM brakes toward
//!   it. No scorer term is needed, since every proposal respects the cap.
//! - **Yield to** a track id: one more weighted term, weight
//!   [`PdmConfig::yield_weight`]: `yield = 1 − b / n`, where `b` counts the
//!   `n` simulated steps in which the ego box is in that vehicle's
//!   corridor (lateral overlap in the path frame) and ahead of it by less
//!   than `min_gap + yield_headway · v_agent` (the agent forecast at
//!   constant velocity). Staying in its way, or cutting in ahead of it,
//!   loses.
//! - **Stop at** a world point, projected onto the path at station `s_p`:
//!   while `s_p` lies ahead of the ego's front bumper by at least the
//!   distance needed to stop at 4 m/s² (`v² / 8`), every proposal's IDM
//!   sees a stationary zero-length leader at `s_p`, so each proposal comes
//!   to rest `min_gap` (1 m) before it. A point too close to stop
//!   comfortably, or already passed, is ignored rather than braked for.

use crate::input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
use crate::lane_path::{LanePath, LateralBlend, ProfilePoint, trajectory_along};
use crate::safety::{emergency_trajectory, forecast_box};
use point_controller::{LqrConfig, LqrTracker};
use point_sim::behaviour::PlannerStatus;
use point_sim::idm::IdmParams;
use point_sim::metrics::comfort::{ComfortDefinition, nuplan_signals_of, report_of};
use point_sim::metrics::lane_occupancy::{box_in_one_lane, in_intersection};
use point_sim::metrics::no_ego_at_fault_collisions::collision_type;
use point_sim::metrics::time_to_collision::{EGO_STOPPED_SPEED as TTC_STOPPED_SPEED, is_relevant};
use point_sim::{
    AgentKind, DT, EgoState, KinematicBicycle, LaneGraph, LaneId, OrientedBox, Pose, TrackedAgent,
    Trajectory, Vec2,
};
use serde::{Deserialize, Serialize};

/// Configuration of [`PdmClosed`]. Fields missing from a serialized
/// configuration take their defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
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
    /// Look-ahead times of the TTC check (s). Default `[0, 0.3, 0.6, 0.9]`
    /// (tuplan_garage's; nuPlan's TTC bound is 0.95 s).
    pub ttc_probes: Vec<f64>,
    /// Emergency stop when the best proposal collides within this (s).
    /// Default 2.0.
    pub emergency_time: f64,
    /// The emergency stop is only considered at or below this ego speed
    /// (m/s). Default 5.0.
    pub emergency_max_speed: f64,
    /// Gain of the emergency stop's proportional law (1/s): the
    /// deceleration is `emergency_gain · v`, at most `emergency_decel`.
    /// Default 1.0.
    pub emergency_gain: f64,
    /// Largest deceleration of the emergency stop (m/s²). Default 4.05.
    pub emergency_decel: f64,
    /// Largest deceleration of a proposal's IDM (m/s², positive). Default 3.
    pub proposal_max_decel: f64,
    /// Smallest gap the proposal IDM divides by (m). Default 1.
    pub gap_floor: f64,
    /// Agents farther than this from the ego are not observed (m).
    /// Default 50.
    pub observation_radius: f64,
    /// Agents' forecast boxes are computed every this many 0.1 s steps and
    /// held in between (tuplan_garage's `observation_sample_res`, which is
    /// 2). Default 1: a forecast at every step costs little here, and a box
    /// held for 0.2 s misses contacts that start between samples.
    pub forecast_steps: usize,
    /// Weight of the preferred-lane term when [`ScoreModifiers`] set a
    /// preferred lane. Default 5.
    pub lane_weight: f64,
    /// Weight of the yield term when [`ScoreModifiers`] name a vehicle to
    /// yield to. Default 5.
    pub yield_weight: f64,
    /// Travel time over which a preferred-lane proposal reaches the target
    /// lane (s); at least 8 m. Default 4.0.
    pub lane_change_time: f64,
    /// Time headway the ego must leave ahead of a vehicle it yields to (s).
    /// Default 2.0.
    pub yield_headway: f64,
}

/// Modifications of the proposals and the scorer (the maths is in the
/// module docs). The default modifies nothing.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ScoreModifiers {
    /// Lane to end in, counted from the right (0 = rightmost), as in the
    /// scene graph.
    pub preferred_lane: Option<usize>,
    /// Highest IDM target speed of any proposal (m/s).
    pub speed_cap: Option<f64>,
    /// Track id of a vehicle to let go first.
    pub yield_to: Option<u32>,
    /// World point to stop at (projected onto the path).
    pub stop_at: Option<Vec2>,
}

impl ScoreModifiers {
    /// Whether nothing is modified.
    pub fn is_empty(&self) -> bool {
        self == &ScoreModifiers::default()
    }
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
            ttc_probes: vec![0.0, 0.3, 0.6, 0.9],
            emergency_time: 2.0,
            emergency_max_speed: 5.0,
            emergency_gain: 1.0,
            emergency_decel: 4.05,
            proposal_max_decel: 3.0,
            gap_floor: 1.0,
            observation_radius: 50.0,
            forecast_steps: 1,
            lane_weight: 5.0,
            yield_weight: 5.0,
            lane_change_time: 4.0,
            yield_headway: 2.0,
        }
    }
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
    /// Preferred-lane term in [0, 1] (1 when no lane is preferred).
    pub lane: f64,
    /// Yield term in [0, 1] (1 when yielding to no one).
    pub yielding: f64,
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
    /// Whether the ego is slow enough and the best predicts an at-fault
    /// collision within the emergency time, so the planner brakes instead.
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
    /// Its speed (m/s).
    speed: f64,
}

/// What the [`ScoreModifiers`] amount to on this call's path.
#[derive(Debug, Clone, Copy, Default)]
struct Resolved {
    /// Target offset `d*` of the preferred lane and the current lane width.
    lane: Option<(f64, f64)>,
    /// Speed cap (m/s).
    cap: Option<f64>,
    /// Station of the stop point on the path, when it is to be stopped at.
    stop_s: Option<f64>,
    /// Index into the near agents of the vehicle to yield to.
    yield_to: Option<usize>,
}

/// The PDM-Closed planner.
#[derive(Debug, Clone)]
pub struct PdmClosed {
    config: PdmConfig,
    tracker: LqrTracker,
    modifiers: ScoreModifiers,
    /// Tracks the ego has touched: no longer observed.
    collided: Vec<u32>,
}

impl PdmClosed {
    /// A planner with `config`, simulating proposals with nuPlan's LQR.
    pub fn new(config: PdmConfig) -> Self {
        Self {
            config,
            tracker: LqrTracker::new(LqrConfig::nuplan()),
            modifiers: ScoreModifiers::default(),
            collided: Vec::new(),
        }
    }

    /// A planner with `config` whose proposals and scorer are changed by
    /// `modifiers`.
    pub fn with_modifiers(config: PdmConfig, modifiers: ScoreModifiers) -> Self {
        Self {
            modifiers,
            ..Self::new(config)
        }
    }

    /// The score modifiers in effect.
    pub fn modifiers(&self) -> &ScoreModifiers {
        &self.modifiers
    }

    /// Replaces the score modifiers (from the next call on).
    pub fn set_modifiers(&mut self, modifiers: ScoreModifiers) {
        self.modifiers = modifiers;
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
        let sample = cfg.forecast_steps.max(1);
        let v_max = input.scene.speed_limit.max(ego.v);
        let path = LanePath::for_ego(input, v_max * cfg.horizon + 60.0)?;
        let f = path.project(&ego.pose);
        let ego_pos = ego.pose.position();
        let near: Vec<Near> = obs
            .agents
            .iter()
            .filter(|a| !self.collided.contains(&a.id))
            .filter(|a| (a.pose.position() - ego_pos).norm() <= cfg.observation_radius)
            .map(|a| {
                let fa = path.project(&a.pose);
                Near {
                    id: a.id,
                    kind: a.kind,
                    boxes: forecast_boxes(a, n_boxes, sample),
                    s0: fa.s,
                    d0: fa.d,
                    vs: a.v * fa.heading_error.cos(),
                    vd: a.v * fa.heading_error.sin(),
                    half_len: a.length / 2.0,
                    half_width: a.width / 2.0,
                    speed: a.v,
                }
            })
            .collect();
        let model = KinematicBicycle::new(*veh);
        let resolved = self.resolve(input, &path, f.s, &near);
        let mut laterals: Vec<(f64, f64)> = cfg
            .lateral_offsets
            .iter()
            .map(|&d| (d, (ego.v * cfg.lateral_time).max(8.0)))
            .collect();
        if let Some((d_star, _)) = resolved.lane
            && d_star.abs() > 0.5
        {
            laterals.push((d_star, (ego.v * cfg.lane_change_time).max(8.0)));
        }
        let mut proposals = Vec::with_capacity(laterals.len() * cfg.speed_fractions.len());
        for &(offset, length) in &laterals {
            let lat = LateralBlend {
                s0: f.s,
                d0: f.d,
                d1: offset,
                length,
            };
            for &fraction in &cfg.speed_fractions {
                let profile =
                    self.idm_profile(input, &path, &lat, f.s, fraction, &near, n, &resolved);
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
                let mut score = self.score(input, &path, &profile, &states, &near, &probe_steps);
                if let Some((d_star, width)) = resolved.lane {
                    score.lane = (1.0 - (offset - d_star).abs() / width.max(0.1)).max(0.0);
                }
                if let Some(i) = resolved.yield_to {
                    score.yielding = self.yield_score(input, &path, &states, &near[i]);
                }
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
            let mut sum = cfg.progress_weight * s.progress
                + cfg.ttc_weight * s.ttc
                + cfg.comfort_weight * s.comfort;
            let mut weights = weight_sum;
            if resolved.lane.is_some() {
                sum += cfg.lane_weight * s.lane;
                weights += cfg.lane_weight;
            }
            if resolved.yield_to.is_some() {
                sum += cfg.yield_weight * s.yielding;
                weights += cfg.yield_weight;
            }
            s.total = mult(s) * sum / weights;
        }
        for (i, p) in proposals.iter().enumerate() {
            if p.score.total > proposals[best].score.total + 1e-9 {
                best = i;
            }
        }
        let emergency = ego.v <= cfg.emergency_max_speed
            && proposals[best]
                .score
                .collision_time
                .is_some_and(|t| t <= cfg.emergency_time);
        Some(PdmEvaluation {
            proposals,
            best,
            emergency,
        })
    }

    /// What the modifiers mean on `path` for the ego at station `s_ego`.
    fn resolve(
        &self,
        input: &PlanningInput<'_>,
        path: &LanePath,
        s_ego: f64,
        near: &[Near],
    ) -> Resolved {
        let m = &self.modifiers;
        let veh = input.vehicle;
        let ego = &input.observation.ego;
        let lane = m.preferred_lane.and_then(|want| {
            let current = input.scene.current.as_ref()?;
            let target = walk_lanes(input.map, current.lane, want as i64 - current.index as i64);
            let center = ego.center(veh);
            let target_lane = input.map.lane(target);
            let s_on = target_lane.to_frenet(&center).s;
            let p = target_lane.centerline.point_at(s_on);
            let d_star = path.project(&Pose::new(p.x, p.y, center.heading)).d;
            Some((d_star, input.map.lane(current.lane).width))
        });
        let cap = m.speed_cap.filter(|c| c.is_finite()).map(|c| c.max(0.0));
        let stop_s = m.stop_at.and_then(|p| {
            let sp = path.project(&Pose::new(p.x, p.y, 0.0)).s;
            let front = s_ego + veh.rear_axle_to_center + veh.length / 2.0;
            let v = ego.v.max(0.0);
            (sp - front >= v * v / 8.0).then_some(sp)
        });
        let yield_to = m
            .yield_to
            .and_then(|id| near.iter().position(|a| a.id == id));
        Resolved {
            lane,
            cap,
            stop_s,
            yield_to,
        }
    }

    /// The yield term of one simulated proposal: the share of steps in
    /// which the ego is not in `agent`'s way (see the module docs).
    fn yield_score(
        &self,
        input: &PlanningInput<'_>,
        path: &LanePath,
        states: &[EgoState],
        agent: &Near,
    ) -> f64 {
        let veh = input.vehicle;
        let steps = states.len().saturating_sub(1);
        if steps == 0 {
            return 1.0;
        }
        let needed = self.config.idm.min_gap + self.config.yield_headway * agent.vs.max(0.0);
        let blocking = (1..=steps)
            .filter(|&k| {
                let tau = k as f64 * DT;
                let fe = path.project(&states[k].center(veh));
                let sa = agent.s0 + agent.vs * tau;
                let da = agent.d0 + agent.vd * tau;
                let overlap = (fe.d - da).abs() < veh.width / 2.0 + agent.half_width;
                let gap = fe.s - veh.length / 2.0 - (sa + agent.half_len);
                overlap && fe.s > sa && gap < needed
            })
            .count();
        1.0 - blocking as f64 / steps as f64
    }

    /// IDM speed profile of one proposal, with the leader searched per step
    /// in the proposal's corridor (and the stop point as a stationary
    /// leader when the modifiers ask for a stop).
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
        resolved: &Resolved,
    ) -> Vec<ProfilePoint> {
        let veh = input.vehicle;
        let t0 = input.observation.time;
        let half_w = veh.width / 2.0;
        let mut out = Vec::with_capacity(n + 1);
        let (mut s, mut v) = (s0, input.observation.ego.v.max(0.0));
        for k in 0..=n {
            let tau = k as f64 * DT;
            let centre = s + veh.rear_axle_to_center;
            let stop = resolved
                .stop_s
                .map(|sp| (sp - centre - veh.length / 2.0, 0.0));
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
                .chain(stop)
                .min_by(|x, y| x.0.total_cmp(&y.0))
                .map(|(gap, vl)| (gap.max(self.config.gap_floor), vl));
            let mut target = fraction * path.speed_limit_at(s);
            if let Some(cap) = resolved.cap {
                target = target.min(cap);
            }
            let a = self
                .config
                .idm
                .accel(v, target, leader)
                .max(-self.config.proposal_max_decel);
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
        // Each track counts once, classified at its first contact, and is
        // left out of the TTC from then on.
        let mut touched = vec![false; near.len()];
        let mut relevant = vec![false; near.len()];
        for (k, st) in states.iter().enumerate() {
            let ego_box = st.bounding_box(veh);
            let one_lane = box_in_one_lane(map, &ego_box);
            if k > 0 {
                for (i, a) in near.iter().enumerate() {
                    if touched[i] || !ego_box.intersects(&a.boxes[k]) {
                        continue;
                    }
                    touched[i] = true;
                    let kind = collision_type(st, &ego_box, a.kind, a.speed, &a.boxes[k]);
                    if kind.at_fault(one_lane) {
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
            if ttc > 0.0 && st.v > TTC_STOPPED_SPEED {
                let lateral_too = !one_lane || in_intersection(map, st.pose.position());
                // Relevance depends on the step, not on the probe.
                for (i, a) in near.iter().enumerate() {
                    relevant[i] = !touched[i]
                        && is_relevant(&st.pose, a.boxes[k].center.position(), lateral_too);
                }
                'probe: for &j in probe_steps {
                    let ahead = OrientedBox::new(
                        ego_box.center.advanced(st.v * j as f64 * DT),
                        ego_box.length,
                        ego_box.width,
                    );
                    for (i, a) in near.iter().enumerate() {
                        if !relevant[i] {
                            continue;
                        }
                        let other = &a.boxes[(k + j).min(a.boxes.len() - 1)];
                        if ahead.intersects(other) {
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
            comfort: report_of(
                &nuplan_signals_of(states, veh, DT),
                ComfortDefinition::NuPlan,
            )
            .score,
            lane: 1.0,
            yielding: 1.0,
            total: 0.0,
        }
    }
}

/// An agent's constant-velocity boxes at steps `0..=n`, computed every
/// `sample` steps and held in between (the box at step `k` is the one at
/// `k − k mod sample`).
fn forecast_boxes(agent: &TrackedAgent, n: usize, sample: usize) -> Vec<OrientedBox> {
    (0..=n)
        .map(|k| forecast_box(agent, 0.0, (k - k % sample) as f64 * DT))
        .collect()
}

/// The lane `k` neighbours to the left (`k > 0`) or right (`k < 0`) of
/// `from`, or the last one that exists on the way.
fn walk_lanes(map: &LaneGraph, from: LaneId, k: i64) -> LaneId {
    let mut cur = from;
    for _ in 0..k.unsigned_abs() {
        let lane = map.lane(cur);
        let next = if k > 0 { lane.left } else { lane.right };
        match next {
            Some(n) => cur = n,
            None => break,
        }
    }
    cur
}

impl Default for PdmClosed {
    fn default() -> Self {
        Self::new(PdmConfig::default())
    }
}

impl EgoPlanner for PdmClosed {
    fn name(&self) -> String {
        "pdm_closed".into()
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        let horizon = self.config.horizon.max(4.0);
        // Tracks the ego touches now are no longer observed.
        let ego_box = input.observation.ego.bounding_box(input.vehicle);
        for a in &input.observation.agents {
            if !self.collided.contains(&a.id) && ego_box.intersects(&a.bounding_box()) {
                self.collided.push(a.id);
            }
        }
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
                trajectory: emergency_trajectory(
                    input,
                    (self.config.emergency_gain * input.observation.ego.v)
                        .clamp(0.1, self.config.emergency_decel),
                    horizon,
                ),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop;
    use point_sim::lane_graph::straight_road;
    use point_sim::scenario::FORMAT_VERSION;
    use point_sim::{
        EgoSpec, History, Observation, Scenario, SceneGraph, Simulation, TrafficMode, VehicleParams,
    };
    use std::collections::BTreeMap;
    use std::sync::Arc;

    const VEH: VehicleParams = VehicleParams::PACIFICA;
    const LANE_W: f64 = 3.5;
    const LIMIT: f64 = 20.0;

    /// Evaluates once with the ego's rear axle at (100, `y`) moving at `v`.
    fn evaluate(
        pdm: &PdmClosed,
        lanes: usize,
        y: f64,
        v: f64,
        agents: Vec<TrackedAgent>,
    ) -> PdmEvaluation {
        let map = LaneGraph::new(straight_road(lanes, LANE_W, 600.0, LIMIT)).unwrap();
        let obs = Observation {
            step: 0,
            time: 0.0,
            ego: EgoState::at(Pose::new(100.0, y, 0.0), v),
            agents,
        };
        let scene = SceneGraph::build(&map, &VEH, &obs, &[]);
        let input = PlanningInput {
            map: &map,
            vehicle: &VEH,
            observation: &obs,
            scene: &scene,
            route: &[],
            expert: None,
        };
        pdm.evaluate(&input).expect("on the map")
    }

    /// Drives `pdm` for `duration` s on an empty straight road of `lanes`
    /// lanes, from lane 0 at `v`.
    fn drive(mut pdm: PdmClosed, lanes: usize, v: f64, duration: f64) -> History {
        let scenario = Scenario {
            version: FORMAT_VERSION,
            name: "pdm_modifiers".into(),
            map: straight_road(lanes, LANE_W, 1000.0, LIMIT),
            ego: EgoSpec {
                initial: EgoState::at(Pose::new(50.0, 0.0, 0.0), v),
                vehicle: VEH,
            },
            agents: vec![],
            expert: None,
            route: vec![],
            duration,
            pois: vec![],
            traffic_lights: vec![],
            stop_lines: vec![],
            metadata: BTreeMap::new(),
        };
        let map = Arc::new(scenario.build_map().unwrap());
        let mut sim = Simulation::new(Arc::new(scenario), map, TrafficMode::AsRecorded);
        let tracker = LqrTracker::new(LqrConfig::nuplan());
        closed_loop::run(&mut sim, &mut pdm, None, &tracker);
        sim.into_history()
    }

    /// A car of 4.8 m × 2.0 m in lane 0 whose rear bumper is `gap` ahead of
    /// the ego's front bumper (ego rear axle at x = 100), at speed `v`.
    fn car_ahead(id: u32, gap: f64, v: f64) -> TrackedAgent {
        let front = 100.0 + VEH.rear_axle_to_center + VEH.length / 2.0;
        TrackedAgent {
            id,
            kind: AgentKind::Vehicle,
            pose: Pose::new(front + gap + 2.4, 0.0, 0.0),
            v,
            length: 4.8,
            width: 2.0,
        }
    }

    #[test]
    fn proposal_idm_is_clipped_at_3_m_s2_and_its_gap_floored_at_1_m() {
        let pdm = PdmClosed::default();
        // 10 m/s behind a stopped car 20 m ahead: IDM's s* = 1 + 10 · 1.5 +
        // 10 · 10 / (2 √(1.5 · 3)) = 39.57 m, so a = 1.5 (1 − (10/20)¹⁰ −
        // (39.57/20)²) = −4.37 m/s²; PDM clips it to −3 (the simulator's
        // IDM would give −4.37).
        let e = evaluate(&pdm, 2, 0.0, 10.0, vec![car_ahead(1, 20.0, 0.0)]);
        for p in e.proposals.iter().filter(|p| p.offset == 0.0) {
            assert_eq!(p.trajectory.points[0].a, -3.0, "{}", p.speed_fraction);
        }
        // At a standstill 0.5 m behind a stopped car: s* = 1 m; with the gap
        // floored at 1 m, a = 1.5 (1 − 0 − (1/1)²) = 0, not
        // 1.5 (1 − (1/0.5)²) = −4.5.
        let e = evaluate(&pdm, 2, 0.0, 0.0, vec![car_ahead(1, 0.5, 0.0)]);
        for p in e.proposals.iter().filter(|p| p.offset == 0.0) {
            assert_eq!(p.trajectory.points[0].a, 0.0, "{}", p.speed_fraction);
        }
    }

    #[test]
    fn the_emergency_brake_acts_only_at_or_below_5_m_s() {
        let pdm = PdmClosed::default();
        // 4 m/s, a stopped car 2 m ahead: even at −3 m/s² the ego needs
        // 4² / 6 = 2.7 m, so every proposal hits it within 2 s: emergency.
        let slow = evaluate(&pdm, 2, 0.0, 4.0, vec![car_ahead(1, 2.0, 0.0)]);
        let best = &slow.proposals[slow.best].score;
        assert!(best.collision_time.is_some_and(|t| t <= 2.0), "{best:?}");
        assert_eq!(best.no_collision, 0.0);
        assert!(slow.emergency);
        // 10 m/s, a stopped car 5 m ahead: a collision within 2 s too, but
        // above 5 m/s tuplan_garage's emergency brake does not act.
        let fast = evaluate(&pdm, 2, 0.0, 10.0, vec![car_ahead(1, 5.0, 0.0)]);
        let best = &fast.proposals[fast.best].score;
        assert!(best.collision_time.is_some_and(|t| t <= 2.0), "{best:?}");
        assert!(!fast.emergency);
    }

    #[test]
    fn ttc_counts_a_track_ahead_but_not_one_behind() {
        let pdm = PdmClosed::default();
        // A stopped car 8 m ahead at 10 m/s: the ego projected 0.9 s ahead
        // (9 m) touches it, so every proposal's TTC term is 0.
        let e = evaluate(&pdm, 2, 0.0, 10.0, vec![car_ahead(1, 8.0, 0.0)]);
        assert!(e.proposals.iter().all(|p| p.score.ttc == 0.0));
        // A faster car 1 m behind the ego's rear bumper: behind (beyond
        // 150°), so it counts neither for the TTC nor as an at-fault
        // collision when it runs into the ego.
        let rear = 100.0 - (VEH.length / 2.0 - VEH.rear_axle_to_center);
        let follower = TrackedAgent {
            id: 2,
            kind: AgentKind::Vehicle,
            pose: Pose::new(rear - 1.0 - 2.4, 0.0, 0.0),
            v: 16.0,
            length: 4.8,
            width: 2.0,
        };
        let e = evaluate(&pdm, 2, 0.0, 10.0, vec![follower]);
        let centre = e.proposals.iter().find(|p| p.offset == 0.0).unwrap();
        assert_eq!(centre.score.ttc, 1.0);
        assert_eq!(centre.score.no_collision, 1.0);
    }

    #[test]
    fn progress_is_normalised_by_the_best_unpenalised_proposal() {
        let pdm = PdmClosed::default();
        // An empty road at 10 m/s, limit 20: the 1.0 × limit proposals
        // accelerate at about 1.5 m/s² and drive ~52 m in 4 s; the 0.2 ×
        // limit ones brake at 3 m/s² to 4 m/s (14 m in 2 s) and go on at
        // 4 m/s (8 m): ~22 m, about 0.42 of the best.
        let e = evaluate(&pdm, 2, 0.0, 10.0, vec![]);
        let max = e
            .proposals
            .iter()
            .map(|p| p.score.progress_m)
            .fold(0.0, f64::max);
        assert!((45.0..58.0).contains(&max), "{max}");
        for p in &e.proposals {
            assert!((p.score.progress - p.score.progress_m / max).abs() < 1e-12);
        }
        let slow = e
            .proposals
            .iter()
            .find(|p| p.offset == 0.0 && p.speed_fraction == 0.2)
            .unwrap();
        assert!(
            (0.3..0.55).contains(&slow.score.progress),
            "{:?}",
            slow.score
        );
        let best = &e.proposals[e.best];
        assert_eq!((best.offset, best.speed_fraction), (0.0, 1.0));
    }

    #[test]
    fn comfort_is_nuplans_smoothed_metric_on_the_simulated_states() {
        let pdm = PdmClosed::default();
        // Cruising at the limit on an empty road is comfortable; braking
        // from 20 m/s at the 3 m/s² clip towards 4 m/s starts with a jerk
        // the tracker takes up within about half a second (3 / 0.5 =
        // 6 m/s³ > 4.13).
        let e = evaluate(&pdm, 2, 0.0, LIMIT, vec![]);
        let at = |f: f64| {
            e.proposals
                .iter()
                .find(|p| p.offset == 0.0 && p.speed_fraction == f)
                .unwrap()
                .score
                .comfort
        };
        assert_eq!(at(1.0), 1.0);
        assert_eq!(at(0.2), 0.0);
    }

    #[test]
    fn no_modifiers_change_nothing() {
        let plain = PdmClosed::default();
        let modified = PdmClosed::with_modifiers(PdmConfig::default(), ScoreModifiers::default());
        assert!(modified.modifiers().is_empty());
        let car = TrackedAgent {
            id: 3,
            kind: AgentKind::Vehicle,
            pose: Pose::new(130.0, 0.0, 0.0),
            v: 6.0,
            length: 4.8,
            width: 2.0,
        };
        let a = evaluate(&plain, 2, 0.0, 12.0, vec![car]);
        let b = evaluate(&modified, 2, 0.0, 12.0, vec![car]);
        assert_eq!(a.proposals.len(), 15);
        assert_eq!(a, b);
        assert!(
            a.proposals
                .iter()
                .all(|p| p.score.lane == 1.0 && p.score.yielding == 1.0)
        );
    }

    #[test]
    fn a_preferred_left_lane_is_reached_and_held() {
        let pdm = PdmClosed::with_modifiers(
            PdmConfig::default(),
            ScoreModifiers {
                preferred_lane: Some(1),
                ..ScoreModifiers::default()
            },
        );
        // In lane 0 (y = 0) of two: the left centerline is 3.5 m to the left.
        let eval = evaluate(&pdm, 2, 0.0, 12.0, vec![]);
        assert_eq!(eval.proposals.len(), 20);
        let best = &eval.proposals[eval.best];
        assert!((best.offset - LANE_W).abs() < 1e-6, "{}", best.offset);
        assert_eq!(best.speed_fraction, 1.0);
        assert!((best.score.lane - 1.0).abs() < 1e-6);
        // The centerline proposals are one lane off the target: lane term 0,
        // so their total is at most (5 + 5 + 2) / 17.
        let centre = eval
            .proposals
            .iter()
            .find(|p| p.offset == 0.0 && p.speed_fraction == 1.0)
            .unwrap();
        assert!(centre.score.lane.abs() < 1e-6);
        assert!(centre.score.total <= 12.0 / 17.0 + 1e-9);
        // Closed loop: the ego ends on the left centerline and stays there.
        let h = drive(pdm, 2, 12.0, 15.0);
        let last = h.observations.last().unwrap();
        let y = last.ego.center(&VEH).y;
        assert!((y - LANE_W).abs() < 0.5, "final centre y {y}");
        assert!(last.ego.pose.heading.abs() < 0.05);
        // The change is comfortable: never more than 0.3 m beyond it.
        let max_y = h
            .observations
            .iter()
            .map(|o| o.ego.center(&VEH).y)
            .fold(f64::MIN, f64::max);
        assert!(max_y < LANE_W + 0.3, "overshoot to {max_y}");
    }

    #[test]
    fn a_speed_cap_holds_after_settling() {
        let capped = PdmClosed::with_modifiers(
            PdmConfig::default(),
            ScoreModifiers {
                speed_cap: Some(10.0),
                ..ScoreModifiers::default()
            },
        );
        let h = drive(capped, 2, 14.0, 15.0);
        // Settled after 6 s (IDM with exponent 10 brakes from 14 to 10 m/s
        // within about 3 s).
        let late: Vec<f64> = h
            .observations
            .iter()
            .filter(|o| o.time >= 6.0)
            .map(|o| o.ego.v)
            .collect();
        let v_max = late.iter().copied().fold(f64::MIN, f64::max);
        assert!(v_max <= 10.0 + 0.3, "max speed after settling {v_max}");
        // ... and does not crawl either: the cap is the IDM target.
        let v_end = *late.last().unwrap();
        assert!(v_end > 9.0, "final speed {v_end}");
        // Without the cap it drives on to the limit.
        let free = drive(PdmClosed::default(), 2, 14.0, 15.0);
        assert!(free.observations.last().unwrap().ego.v > 18.0);
    }

    #[test]
    fn a_stop_point_ahead_is_stopped_at() {
        let stop = Vec2::new(150.0, 0.0);
        let pdm = PdmClosed::with_modifiers(
            PdmConfig::default(),
            ScoreModifiers {
                stop_at: Some(stop),
                ..ScoreModifiers::default()
            },
        );
        // From x = 50 at 10 m/s: the front bumper is 50 + 1.461 + 2.588 =
        // 54.05 m, 96 m before the point (more than 10² / 8 = 12.5 m).
        let h = drive(pdm, 1, 10.0, 25.0);
        let last = h.observations.last().unwrap();
        assert!(last.ego.v < 0.3, "final speed {}", last.ego.v);
        let front = last.ego.pose.x + VEH.rear_axle_to_center + VEH.length / 2.0;
        // IDM rests min_gap = 1 m before the stationary leader.
        assert!(
            front < stop.x && front > stop.x - 3.0,
            "front bumper at {front}"
        );
    }

    #[test]
    fn yielding_prefers_getting_out_of_the_way() {
        // A faster car 8 m behind the ego in its lane: staying in lane
        // blocks it; the preferred-lane proposal leaves its corridor.
        let follower = TrackedAgent {
            id: 9,
            kind: AgentKind::Vehicle,
            pose: Pose::new(100.0 - 8.0 - 2.4 - 1.1, 0.0, 0.0),
            v: 16.0,
            length: 4.8,
            width: 2.0,
        };
        let pdm = PdmClosed::with_modifiers(
            PdmConfig::default(),
            ScoreModifiers {
                preferred_lane: Some(1),
                yield_to: Some(9),
                ..ScoreModifiers::default()
            },
        );
        let eval = evaluate(&pdm, 2, 0.0, 12.0, vec![follower]);
        let centre = eval
            .proposals
            .iter()
            .find(|p| p.offset == 0.0 && p.speed_fraction == 1.0)
            .unwrap();
        let change = eval
            .proposals
            .iter()
            .find(|p| (p.offset - LANE_W).abs() < 1e-6 && p.speed_fraction == 1.0)
            .unwrap();
        // Needed gap 1 + 2 · 16 = 33 m: in lane the ego blocks every step.
        assert_eq!(centre.score.yielding, 0.0);
        assert!(
            change.score.yielding > 0.3,
            "lane change yield {}",
            change.score.yielding
        );
        assert!((eval.proposals[eval.best].offset - LANE_W).abs() < 1e-6);
    }

    #[test]
    fn forecasts_are_sampled_every_forecast_steps_and_held_between() {
        // A car at 10 m/s moves 1 m per 0.1 s step. Sampled every step, the
        // box at step k is k m ahead; sampled every 2 steps (tuplan_garage's
        // resolution), steps 2j and 2j + 1 share the box 2j m ahead.
        let car = car_ahead(1, 20.0, 10.0);
        let x0 = car.pose.x;
        let every = forecast_boxes(&car, 5, 1);
        let pairs = forecast_boxes(&car, 5, 2);
        assert_eq!(every.len(), 6);
        for (k, b) in every.iter().enumerate() {
            assert!((b.center.x - (x0 + k as f64)).abs() < 1e-9, "step {k}");
        }
        let held: Vec<f64> = pairs.iter().map(|b| b.center.x - x0).collect();
        for (got, want) in held.iter().zip([0.0, 0.0, 2.0, 2.0, 4.0, 4.0]) {
            assert!((got - want).abs() < 1e-9, "{held:?}");
        }
    }
}
