//! The longitudinal QP: progress s(t) along the reference path.
//!
//! Same triple integrator as the lateral QP, xₖ = (sₖ, vₖ, aₖ) with a
//! piecewise-constant jerk jₖ, and s measured from the ego's rear axle now
//! (s₀ = 0). Decision vector `x = [s₀..s_N | v₀..v_N | a₀..a_N | j₀..j_{N−1} | σ…]`
//! with one slack σ_g ≥ 0 per gap-row group g present.
//!
//! ```text
//! min  Σₖ₌₁ᴺ [ w_v (vₖ − v_ref,ₖ)² + w_a aₖ² ] + Σₖ₌₀ᴺ⁻¹ w_j jₖ² + Σ_g (ρ σ_g + σ_g²)
//! s.t. x₀ = x_init, the dynamics,
//!      0 ≤ vₖ ≤ v̄ₖ                         (v̄ = target capped at the limit)
//!      a_min ≤ aₖ ≤ a_max,  |jₖ| ≤ j_max
//!      lead:   sₖ + τₖ vₖ − σ ≤ g₀ + v_L tₖ − g_min        (own-lane leader)
//!      front:  sₖ + τ_c vₖ − σ ≤ g₀ + v_F tₖ − g_min       (target-lane front)
//!      rear:       −sₖ    − σ ≤ g₀ − v_R tₖ − g_min − τ_c v_R   (target-lane rear)
//!      stop:   sₖ + τ_s vₖ − σ ≤ s_stop
//! ```
//!
//! The gap rows are `s_ego ≤ s_lead,k − (g_min + τ v_k)` written in terms of
//! today's bumper-to-bumper gap g₀ and a constant-velocity forecast of the
//! other vehicle; the rear rows mirror them with the rear vehicle's headway.
//! The own-lane headway is ramped in, τₖ = τ·min(1, tₖ/T_ramp), so a gap that
//! is short now has to be restored over T_ramp rather than at once. The
//! target-lane rows are not ramped: they decide gap acceptance.
//!
//! Each group's slack has an exact L1 penalty ρ, so σ_g = 0 whenever the
//! rows can be met and σ_g is the smallest violation otherwise: σ_g > 0 is
//! "infeasible", i.e. *not safe now*, and the plan that comes with it is the
//! least-violating one (the hardest braking the bounds allow). The groups
//! present vary (no leader, no stop point...), and rows that would be
//! unbounded are left out, so one Clarabel solver is kept per combination
//! of groups, each built on first use and then reused.

use crate::qp::{InstanceCache, Qp, QpBuilder, QpError, Row, SolverSettings, check_positive};
use crate::row_groups::{ActiveGroups, CallStats};
use crate::speed_profile;
pub use crate::speed_profile::{GapSlacks, SpeedPlan};
use serde::{Deserialize, Serialize};

/// Weights and limits of the longitudinal QP.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LongitudinalConfig {
    /// Weight on (v − v_ref)² per step.
    pub w_speed: f64,
    /// Weight on a² per step.
    pub w_accel: f64,
    /// Weight on jerk² per step.
    pub w_jerk: f64,
    /// Acceleration limit (m/s²).
    pub max_accel: f64,
    /// Braking limit (m/s², positive).
    pub max_brake: f64,
    /// Jerk limit (m/s³).
    pub max_jerk: f64,
    /// Minimum bumper-to-bumper gap g_min (m).
    pub min_gap: f64,
    /// Own-lane time headway τ when the command gives none (s).
    pub headway: f64,
    /// Time over which the own-lane headway is ramped in (s).
    pub headway_ramp: f64,
    /// Time headway τ_c of the target-lane gap rows (s).
    pub change_headway: f64,
    /// Time headway τ_s to a stop point (s): the stop rows read
    /// sₖ + τ_s vₖ ≤ s_stop, so the speed vanishes at the point, and the
    /// stopping reference eases in with this time constant.
    pub stop_headway: f64,
    /// L1 penalty ρ on the gap slacks.
    pub slack_penalty: f64,
}

impl Default for LongitudinalConfig {
    fn default() -> Self {
        Self {
            w_speed: 1.0,
            w_accel: 1.0,
            w_jerk: 1.0,
            max_accel: 2.0,
            max_brake: 4.0,
            max_jerk: 5.0,
            min_gap: 2.0,
            headway: 1.5,
            headway_ramp: 3.0,
            change_headway: 0.6,
            stop_headway: 1.2,
            slack_penalty: 1.0e4,
        }
    }
}

/// Another vehicle's state along the lane now, forecast at constant speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Forecast {
    /// Bumper-to-bumper gap now (m); negative when overlapping.
    pub gap: f64,
    /// Speed along the lane (m/s).
    pub speed: f64,
}

/// The optional row groups of the longitudinal QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Group {
    /// Own-lane leader.
    Lead = 0,
    /// Target-lane front vehicle.
    Front = 1,
    /// Target-lane rear vehicle.
    Rear = 2,
    /// Stop point.
    Stop = 3,
}

impl Group {
    const ALL: [Group; 4] = [Group::Lead, Group::Front, Group::Rear, Group::Stop];
}

/// What one longitudinal solve needs. Slices hold one value per step
/// k = 1..N.
#[derive(Debug, Clone, Copy)]
pub struct LongitudinalInput<'a> {
    /// Speed ṡ now (m/s).
    pub v0: f64,
    /// Acceleration now (m/s²).
    pub a0: f64,
    /// Speed reference per step.
    pub v_ref: &'a [f64],
    /// Speed cap per step (target, speed limit, curve speed).
    pub v_max: &'a [f64],
    /// Acceleration limit (≤ the configured one).
    pub a_max: f64,
    /// Braking limit, positive (≤ the configured one).
    pub brake: f64,
    /// Own-lane time headway τ (s).
    pub headway: f64,
    /// Own-lane leader.
    pub lead: Option<Forecast>,
    /// Target-lane front vehicle (lane changes).
    pub front: Option<Forecast>,
    /// Target-lane rear vehicle (lane changes).
    pub rear: Option<Forecast>,
    /// Largest allowed displacement of the rear axle (m), for stopping.
    pub stop: Option<f64>,
}

/// Optional row group (bit above the gap groups): v ≥ 0.
const VMIN: usize = 1 << 4;
/// Optional row group: a ≥ −brake.
const AMIN: usize = 1 << 5;
/// Optional row group: a ≤ a_max.
const AMAX: usize = 1 << 6;
/// Optional row group: |j| ≤ j_max.
const JERK: usize = 1 << 7;
/// Violation of an omitted row that counts as "needed" (m/s, m/s²).
const CHECK_TOL: f64 = 1e-4;

struct Instance {
    qp: Qp,
    init_rows: [Row; 3],
    /// Per step k = 1..N: the v̄ row.
    vmax_rows: Vec<Row>,
    /// Per step: the a ≤ a_max row, when present.
    amax_rows: Option<Vec<Row>>,
    /// Per step: the −a ≤ brake row, when present.
    amin_rows: Option<Vec<Row>>,
    /// Per group present: its rows k = 1..N and its slack index.
    groups: [Option<(Vec<Row>, usize)>; 4],
    /// The own-lane headway the lead rows carry now.
    headway: f64,
}

/// The longitudinal QPs, one per combination of row groups — the gap-row
/// groups of the vehicles present and the bound groups v ≥ 0, a ≥ −brake,
/// a ≤ a_max and |j| ≤ j_max — each added when the solution needs it (see
/// [`crate::row_groups`]), built lazily. The speed cap v ≤ v̄ is always in.
/// A gap group left out because its rows hold has zero slack: feasible.
pub struct LongitudinalQp {
    cfg: LongitudinalConfig,
    steps: usize,
    dt: f64,
    settings: SolverSettings,
    instances: InstanceCache<Instance>,
    active: ActiveGroups,
    stats: CallStats,
}

impl std::fmt::Debug for LongitudinalQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LongitudinalQp")
            .field("steps", &self.steps)
            .field("built", &self.instances.built())
            .field("stats", &self.stats)
            .finish()
    }
}

impl LongitudinalQp {
    /// An empty cache for `steps` steps of `dt` seconds; the instance
    /// with the bounds but no gap rows is built now, so configuration errors
    /// show at once.
    pub fn new(
        cfg: LongitudinalConfig,
        steps: usize,
        dt: f64,
        settings: &SolverSettings,
    ) -> Result<Self, QpError> {
        check_positive(&[
            ("dt", dt),
            ("max_accel", cfg.max_accel),
            ("max_brake", cfg.max_brake),
            ("max_jerk", cfg.max_jerk),
            ("steps", steps as f64),
        ])?;
        let mut me = Self {
            cfg,
            steps,
            dt,
            settings: *settings,
            instances: InstanceCache::new(8),
            active: ActiveGroups::new(8),
            stats: CallStats::default(),
        };
        me.instance(VMIN | AMIN | AMAX | JERK)?;
        Ok(me)
    }

    /// The configuration.
    pub fn config(&self) -> &LongitudinalConfig {
        &self.cfg
    }

    /// Number of steps N.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Solver figures of the last [`LongitudinalQp::solve`] call.
    pub fn call_stats(&self) -> CallStats {
        self.stats
    }

    fn instance(&mut self, mask: usize) -> Result<&mut Instance, QpError> {
        if !self.instances.contains(mask) {
            let inst = self.build(mask)?;
            return Ok(self.instances.insert(mask, inst));
        }
        Ok(self.instances.get_mut(mask).expect("built"))
    }

    fn build(&self, mask: usize) -> Result<Instance, QpError> {
        let cfg = &self.cfg;
        let (n, dt) = (self.steps, self.dt);
        let s = |k: usize| k;
        let v = |k: usize| n + 1 + k;
        let a = |k: usize| 2 * (n + 1) + k;
        let j = |k: usize| 3 * (n + 1) + k;
        let present: Vec<Group> = Group::ALL
            .into_iter()
            .filter(|g| mask & (1 << *g as usize) != 0)
            .collect();
        let base = 3 * (n + 1) + n;
        let mut b = QpBuilder::new(base + present.len());

        // Cost.
        for k in 1..=n {
            b.add_tracking(v(k), cfg.w_speed, 0.0); // −2 w_v v_ref,k set per tick
            b.add_square(a(k), cfg.w_accel);
        }
        for k in 0..n {
            b.add_square(j(k), cfg.w_jerk);
        }
        for (i, _) in present.iter().enumerate() {
            b.add_square(base + i, 1.0);
            b.add_q(base + i, cfg.slack_penalty);
        }
        // Initial state (s₀ = 0 always) and dynamics.
        let init_rows = [
            b.add_eq(&[(s(0), 1.0)], 0.0),
            b.add_eq(&[(v(0), 1.0)], 0.0),
            b.add_eq(&[(a(0), 1.0)], 0.0),
        ];
        let (dt2, dt3) = (dt * dt / 2.0, dt * dt * dt / 6.0);
        for k in 0..n {
            b.add_eq(
                &[
                    (s(k + 1), 1.0),
                    (s(k), -1.0),
                    (v(k), -dt),
                    (a(k), -dt2),
                    (j(k), -dt3),
                ],
                0.0,
            );
            b.add_eq(
                &[(v(k + 1), 1.0), (v(k), -1.0), (a(k), -dt), (j(k), -dt2)],
                0.0,
            );
            b.add_eq(&[(a(k + 1), 1.0), (a(k), -1.0), (j(k), -dt)], 0.0);
        }
        // Bounds.
        let mut vmax_rows = Vec::with_capacity(n);
        let mut amax_rows = (mask & AMAX != 0).then(|| Vec::with_capacity(n));
        let mut amin_rows = (mask & AMIN != 0).then(|| Vec::with_capacity(n));
        for k in 1..=n {
            vmax_rows.push(b.add_le(&[(v(k), 1.0)], 1.0)); // v ≤ v̄
            if mask & VMIN != 0 {
                b.add_le(&[(v(k), -1.0)], 0.0); // v ≥ 0
            }
            if let Some(rows) = amax_rows.as_mut() {
                rows.push(b.add_le(&[(a(k), 1.0)], cfg.max_accel)); // a ≤ a_max
            }
            if let Some(rows) = amin_rows.as_mut() {
                rows.push(b.add_le(&[(a(k), -1.0)], cfg.max_brake)); // −a ≤ brake
            }
        }
        if mask & JERK != 0 {
            for k in 0..n {
                b.add_le(&[(j(k), 1.0)], cfg.max_jerk);
                b.add_le(&[(j(k), -1.0)], cfg.max_jerk);
            }
        }
        // Gap-row groups.
        let mut groups: [Option<(Vec<Row>, usize)>; 4] = [None, None, None, None];
        for (i, g) in present.iter().enumerate() {
            let sigma = base + i;
            let rows = (1..=n)
                .map(|k| {
                    let t = k as f64 * dt;
                    match g {
                        Group::Lead => b.add_le(
                            &[
                                (s(k), 1.0),
                                (v(k), self.ramped_headway(cfg.headway, t)),
                                (sigma, -1.0),
                            ],
                            1.0,
                        ),
                        Group::Front => b.add_le(
                            &[(s(k), 1.0), (v(k), cfg.change_headway), (sigma, -1.0)],
                            1.0,
                        ),
                        Group::Rear => b.add_le(&[(s(k), -1.0), (sigma, -1.0)], 1.0),
                        Group::Stop => {
                            b.add_le(&[(s(k), 1.0), (v(k), cfg.stop_headway), (sigma, -1.0)], 1.0)
                        }
                    }
                })
                .collect();
            b.add_le(&[(sigma, -1.0)], 0.0); // σ ≥ 0
            groups[*g as usize] = Some((rows, sigma));
        }
        let qp = b.build(&self.settings)?;
        Ok(Instance {
            qp,
            init_rows,
            vmax_rows,
            amax_rows,
            amin_rows,
            groups,
            headway: cfg.headway,
        })
    }

    /// τₖ = τ·min(1, tₖ/T_ramp).
    fn ramped_headway(&self, tau: f64, t: f64) -> f64 {
        if self.cfg.headway_ramp <= 0.0 {
            tau
        } else {
            tau * (t / self.cfg.headway_ramp).min(1.0)
        }
    }

    /// Solves for the given tick. The initial state is made consistent with
    /// the hard bounds first (see [`speed_profile::feasible_start`]).
    pub fn solve(&mut self, input: &LongitudinalInput<'_>) -> Result<SpeedPlan, QpError> {
        self.stats = CallStats::default();
        let result = self.solve_groups(input);
        self.active.end_call();
        result
    }

    fn solve_groups(&mut self, input: &LongitudinalInput<'_>) -> Result<SpeedPlan, QpError> {
        let (n, dt) = (self.steps, self.dt);
        if input.v_ref.len() != n || input.v_max.len() != n {
            return Err(QpError::Input(format!(
                "longitudinal input needs {n} values per step slice"
            )));
        }
        let cfg = self.cfg;
        // NaN limits fall back to the configured ones.
        let a_max = if input.a_max.is_nan() {
            cfg.max_accel
        } else {
            input.a_max
        };
        let a_max = a_max.clamp(0.0, cfg.max_accel);
        let brake = if input.brake.is_nan() {
            cfg.max_brake
        } else {
            input.brake
        };
        let brake = brake.clamp(cfg.max_brake.min(0.1), cfg.max_brake);
        let (v0, a0) =
            speed_profile::feasible_start(input.v0, input.a0, a_max, brake, cfg.max_jerk);
        // Fastest jerk-limited braking from (v0, a0): the speed cap must not
        // be tighter than what braking can reach, or the QP has no solution.
        let envelope = speed_profile::braking(v0, a0, brake, cfg.max_jerk, n, dt);
        let caps: Vec<f64> = (1..=n)
            .map(|k| input.v_max[k - 1].max(0.0).max(envelope.v[k] + 1e-3))
            .collect();
        let ramp: Vec<f64> = (1..=n)
            .map(|k| self.ramped_headway(input.headway, k as f64 * dt))
            .collect();
        // Right-hand sides of the gap rows present, per group, k = 1..N, and
        // each row's coefficient on vₖ.
        let g_min = cfg.min_gap;
        let mut rhs: [Option<Vec<f64>>; 4] = [None, None, None, None];
        for (g, fc) in [
            (Group::Lead, input.lead),
            (Group::Front, input.front),
            (Group::Rear, input.rear),
        ] {
            rhs[g as usize] = fc.map(|fc| {
                (1..=n)
                    .map(|k| {
                        let t = k as f64 * dt;
                        match g {
                            Group::Rear => {
                                fc.gap - fc.speed * t - g_min - cfg.change_headway * fc.speed
                            }
                            _ => fc.gap + fc.speed.max(0.0) * t - g_min,
                        }
                    })
                    .collect()
            });
        }
        rhs[Group::Stop as usize] = input.stop.map(|stop| vec![stop; n]);
        let present = Group::ALL
            .into_iter()
            .filter(|g| rhs[*g as usize].is_some())
            .fold(0usize, |m, g| m | (1 << g as usize));
        // Every group is optional: gap groups (bits 0..3, only when present)
        // and the bound groups VMIN, AMIN, AMAX, JERK (bits 4..7).
        let mut mask = self.active.start_mask(0) as usize & (present | 0xF0);
        loop {
            let inst = self.instance(mask)?;
            let qp = &mut inst.qp;
            qp.set_b(inst.init_rows[0], 0.0);
            qp.set_b(inst.init_rows[1], v0);
            qp.set_b(inst.init_rows[2], a0);
            for k in 1..=n {
                let i = k - 1;
                qp.q_mut()[n + 1 + k] = -2.0 * cfg.w_speed * input.v_ref[i];
                qp.set_b(inst.vmax_rows[i], caps[i]);
                if let Some(rows) = &inst.amax_rows {
                    qp.set_b(rows[i], a_max);
                }
                if let Some(rows) = &inst.amin_rows {
                    qp.set_b(rows[i], brake);
                }
            }
            if let Some((rows, _)) = &inst.groups[Group::Lead as usize]
                && inst.headway != input.headway
            {
                for (i, r) in rows.iter().enumerate() {
                    qp.set_a(*r, n + 1 + i + 1, ramp[i])?;
                }
                inst.headway = input.headway;
            }
            for g in Group::ALL {
                if let (Some(values), Some((rows, _))) =
                    (&rhs[g as usize], &inst.groups[g as usize])
                {
                    for (r, b) in rows.iter().zip(values) {
                        qp.set_b(*r, *b);
                    }
                }
            }
            let result = qp.solve().map(|x| x.to_vec());
            let st = *qp.stats();
            let slack_index: Vec<Option<usize>> = inst
                .groups
                .iter()
                .map(|g| g.as_ref().map(|(_, i)| *i))
                .collect();
            self.stats.add(&st);
            let x = result?;
            // Rows left out that the solution violates.
            let mut violated = 0usize;
            for k in 1..=n {
                let i = k - 1;
                let (sk, vk, ak) = (x[k], x[n + 1 + k], x[2 * (n + 1) + k]);
                let lhs = |g: Group| match g {
                    Group::Lead => sk + ramp[i] * vk,
                    Group::Front => sk + cfg.change_headway * vk,
                    Group::Rear => -sk,
                    Group::Stop => sk + cfg.stop_headway * vk,
                };
                for g in Group::ALL {
                    let bit = 1 << g as usize;
                    if mask & bit == 0
                        && let Some(values) = &rhs[g as usize]
                        && lhs(g) > values[i] + CHECK_TOL
                    {
                        violated |= bit;
                    }
                }
                if mask & VMIN == 0 && vk < -CHECK_TOL {
                    violated |= VMIN;
                }
                if mask & AMIN == 0 && ak < -brake - CHECK_TOL {
                    violated |= AMIN;
                }
                if mask & AMAX == 0 && ak > a_max + CHECK_TOL {
                    violated |= AMAX;
                }
                if mask & JERK == 0 && x[3 * (n + 1) + i].abs() > cfg.max_jerk + CHECK_TOL {
                    violated |= JERK;
                }
            }
            if violated != 0 {
                self.active.needed(violated as u32);
                mask |= violated;
                continue;
            }
            let slack = |g: Group| slack_index[g as usize].map_or(0.0, |i| x[i].max(0.0));
            return Ok(SpeedPlan {
                s: x[0..=n].to_vec(),
                v: x[n + 1..2 * (n + 1)].iter().map(|v| v.max(0.0)).collect(),
                a: x[2 * (n + 1)..3 * (n + 1)].to_vec(),
                slacks: GapSlacks {
                    lead: slack(Group::Lead),
                    front: slack(Group::Front),
                    rear: slack(Group::Rear),
                    stop: slack(Group::Stop),
                },
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 40;

    fn qp() -> LongitudinalQp {
        LongitudinalQp::new(
            LongitudinalConfig::default(),
            N,
            0.1,
            &SolverSettings::TUNED,
        )
        .unwrap()
    }

    fn input<'a>(v_ref: &'a [f64], v_max: &'a [f64]) -> LongitudinalInput<'a> {
        LongitudinalInput {
            v0: 10.0,
            a0: 0.0,
            v_ref,
            v_max,
            a_max: 2.0,
            brake: 4.0,
            headway: 1.5,
            lead: None,
            front: None,
            rear: None,
            stop: None,
        }
    }

    #[test]
    fn free_road_accelerates_to_the_cap_and_not_beyond() {
        let mut qp = qp();
        let plan = qp.solve(&input(&[20.0; N], &[15.0; N])).unwrap();
        assert!(plan.v.iter().all(|v| *v <= 15.0 + 1e-4));
        assert!(plan.a.iter().all(|a| *a <= 2.0 + 1e-4));
        assert!(plan.v[N] > 14.0, "{:?}", plan.v);
        // s is the integral of v: trapezoid-ish check on the last step.
        let ds = plan.s[N] - plan.s[N - 1];
        assert!((ds - 0.1 * 0.5 * (plan.v[N] + plan.v[N - 1])).abs() < 0.01);
    }

    #[test]
    fn follows_a_leader_at_the_headway() {
        let mut qp = qp();
        // Leader 40 m ahead at 10 m/s; desired gap 2 + 1.5·10 = 17 m.
        let mut inp = input(&[15.0; N], &[15.0; N]);
        inp.lead = Some(Forecast {
            gap: 40.0,
            speed: 10.0,
        });
        let plan = qp.solve(&inp).unwrap();
        assert!(plan.slacks.lead < 1e-6);
        for k in 1..=N {
            let t = k as f64 * 0.1;
            let gap = 40.0 + 10.0 * t - plan.s[k];
            let tau = 1.5 * (t / 3.0).min(1.0);
            assert!(gap >= 2.0 + tau * plan.v[k] - 1e-3, "k {k}: gap {gap}");
        }
        // A leader too close to keep the gap leaves a positive slack, and
        // the plan brakes as hard as allowed.
        inp.lead = Some(Forecast {
            gap: 3.0,
            speed: 0.0,
        });
        let plan = qp.solve(&inp).unwrap();
        assert!(plan.slacks.lead > 1.0, "{:?}", plan.slacks);
        // Jerk-limited onset (5 m/s³ reaches −4 m/s² after 0.8 s), then full braking.
        assert!(plan.a[5] < -2.4 && plan.a[12] < -3.9, "{:?}", plan.a);
    }

    #[test]
    fn car_alongside_in_the_target_lane_is_infeasible() {
        let mut qp = qp();
        let mut inp = input(&[10.0; N], &[15.0; N]);
        inp.front = Some(Forecast {
            gap: -3.0,
            speed: 10.0,
        });
        let plan = qp.solve(&inp).unwrap();
        assert!(plan.slacks.front > 0.5, "{:?}", plan.slacks);
        // A free gap is feasible: 30 m ahead at the same speed, 30 m behind.
        inp.front = Some(Forecast {
            gap: 30.0,
            speed: 10.0,
        });
        inp.rear = Some(Forecast {
            gap: 30.0,
            speed: 10.0,
        });
        let plan = qp.solve(&inp).unwrap();
        assert!(plan.slacks.front < 1e-6 && plan.slacks.rear < 1e-6);
        // A fast car closing from behind is not: 8 m behind at 20 m/s.
        inp.rear = Some(Forecast {
            gap: 8.0,
            speed: 20.0,
        });
        let plan = qp.solve(&inp).unwrap();
        assert!(plan.slacks.rear > 0.5, "{:?}", plan.slacks);
    }

    #[test]
    fn stops_before_the_stop_point() {
        let mut qp = qp();
        let mut inp = input(&[0.0; N], &[15.0; N]);
        inp.stop = Some(20.0);
        let plan = qp.solve(&inp).unwrap();
        assert!(plan.slacks.stop < 1e-6);
        for k in 0..=N {
            assert!(plan.s[k] + 1.2 * plan.v[k] <= 20.0 + 1e-3, "k {k}");
            assert!(plan.v[k] >= 0.0);
        }
        // Too close to stop: the slack measures the overshoot, braking is
        // as hard as allowed.
        inp.stop = Some(5.0);
        let plan = qp.solve(&inp).unwrap();
        assert!(plan.slacks.stop > 1.0, "{:?}", plan.slacks);
        assert!(plan.a[12] < -3.9, "{:?}", plan.a);
    }

    #[test]
    fn headway_change_updates_the_matrix() {
        let mut qp = qp();
        let mut inp = input(&[15.0; N], &[15.0; N]);
        inp.lead = Some(Forecast {
            gap: 25.0,
            speed: 10.0,
        });
        let short = qp.solve(&inp).unwrap();
        inp.headway = 2.5;
        let long = qp.solve(&inp).unwrap();
        // A longer headway keeps the ego further back.
        assert!(
            long.s[N] < short.s[N] - 1.0,
            "{} vs {}",
            long.s[N],
            short.s[N]
        );
    }
}
