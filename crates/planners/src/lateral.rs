//! The lateral QP: the offset d(t) from the reference path over the horizon.
//!
//! With N steps of Δt and a piecewise-constant jerk input uₖ, the state
//! xₖ = (dₖ, ḋₖ, d̈ₖ) (time derivatives) evolves exactly as
//!
//! ```text
//! dₖ₊₁ = dₖ + Δt ḋₖ + Δt²/2 d̈ₖ + Δt³/6 uₖ
//! ḋₖ₊₁ =      ḋₖ  + Δt   d̈ₖ  + Δt²/2 uₖ
//! d̈ₖ₊₁ =             d̈ₖ   + Δt   uₖ
//! ```
//!
//! The decision vector is `x = [d₀..d_N | ḋ₀..ḋ_N | d̈₀..d̈_N | u₀..u_{N−1} | σ]`
//! where σ ≥ 0 is one corridor slack. The QP is
//!
//! ```text
//! min  Σₖ₌₁ᴺ [ w_d (dₖ − rₖ)² + w_v ḋₖ² + w_a d̈ₖ² ] + Σₖ₌₀ᴺ⁻¹ w_u (uₖ + eₖ)²
//!      + W_d (d_N − r_N)² + W_v ḋ_N² + W_a d̈_N²              (terminal)
//!      + ρ σ + w_σ σ²                                          (exact penalty)
//! s.t. x₀ = x_init, the dynamics above,
//!      lₖ − σ ≤ dₖ ≤ uₖ + σ          (corridor, shrunk by half the ego width + margin)
//!      |d̈ₖ| ≤ a_lat                  (lateral-acceleration limit)
//!      |ḋₖ| ≤ v̄ₖ                     (lateral speed the heading can give at vₖ)
//!      |uₖ| ≤ j_lat                  (jerk bound)
//! ```
//!
//! The jerk term penalises the *world-frame* lateral jerk: the path's own
//! centripetal acceleration cₖ = vₖ² κ_r(sₖ) adds to d̈, so the total lateral
//! jerk is uₖ + eₖ with eₖ = (cₖ₊₁ − cₖ)/Δt. On a steady curve eₖ = 0; where
//! the reference curvature jumps (a straight meeting an arc, an S-bend) the
//! plan spreads the jump over time by leaving the centerline slightly, so
//! the trajectory handed to the tracker has a continuous curvature.
//!
//! The corridor is soft through σ with an L1 penalty, so a start outside it
//! (after a disturbance) still has a solution that returns as fast as the
//! bounds allow; σ = 0 whenever the corridor can be kept. The ḋ bound
//! v̄ₖ = vₖ tan θ_max + ε couples the lateral motion to the planned speed vₖ:
//! a slow vehicle cannot move sideways fast.

use crate::qp::{InstanceCache, Qp, QpBuilder, QpError, Row, SolverSettings, check_positive};
use crate::row_groups::{ActiveGroups, CallStats};
use serde::{Deserialize, Serialize};

/// Weights and limits of the lateral QP.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LateralConfig {
    /// Weight on (d − d_ref)² per step.
    pub w_offset: f64,
    /// Weight on ḋ² per step.
    pub w_rate: f64,
    /// Weight on d̈² per step.
    pub w_accel: f64,
    /// Weight on jerk² per step.
    pub w_jerk: f64,
    /// Terminal weight on (d_N − d_ref)².
    pub w_terminal_offset: f64,
    /// Terminal weight on ḋ_N².
    pub w_terminal_rate: f64,
    /// Terminal weight on d̈_N².
    pub w_terminal_accel: f64,
    /// Lateral-acceleration limit |d̈| (m/s²).
    pub max_accel: f64,
    /// Lateral jerk limit (m/s³).
    pub max_jerk: f64,
    /// Largest heading error the ḋ bound allows at speed (rad).
    pub max_heading_error: f64,
    /// Lateral speed always allowed, even at standstill (m/s).
    pub min_lateral_speed: f64,
    /// Margin kept to the lane edge beyond half the ego width (m).
    pub margin: f64,
    /// L1 penalty ρ on the corridor slack.
    pub slack_penalty: f64,
}

impl Default for LateralConfig {
    fn default() -> Self {
        Self {
            // Stage weights for the default 0.2 s grid: half of what 0.1 s
            // steps used, so the terminal weights keep their pull (the
            // R = 200 m S-curve test tracks within 0.174 m; 0.217 m with
            // the 0.1 s weights on this grid).
            w_offset: 0.5,
            w_rate: 0.5,
            w_accel: 2.5,
            w_jerk: 5.0,
            w_terminal_offset: 10.0,
            w_terminal_rate: 10.0,
            w_terminal_accel: 10.0,
            max_accel: 2.0,
            max_jerk: 3.0,
            max_heading_error: 0.3,
            // A car cannot move sideways in place: a crawl that is allowed
            // 0.1 m/s sideways asks for a heading of atan(0.1/0.5) ≈ 0.2
            // rad, which the tracker steers hard for as it stops.
            min_lateral_speed: 0.01,
            margin: 0.2,
            slack_penalty: 1.0e3,
        }
    }
}

/// What one lateral solve needs. Slices hold one value per step k = 1..N.
#[derive(Debug, Clone, Copy)]
pub struct LateralInput<'a> {
    /// (d, ḋ, d̈) now.
    pub initial: [f64; 3],
    /// Target offset per step.
    pub d_ref: &'a [f64],
    /// Corridor lower bound on d per step (already shrunk).
    pub lower: &'a [f64],
    /// Corridor upper bound on d per step (already shrunk).
    pub upper: &'a [f64],
    /// Planned longitudinal speed per step (m/s), for the ḋ bound.
    pub speed: &'a [f64],
    /// The reference's centripetal acceleration cₖ = vₖ² κ_r(sₖ) for
    /// k = 0..N (N + 1 values; m/s²); zeros on a straight.
    pub ref_accel: &'a [f64],
}

/// A solved lateral motion, N + 1 samples from now.
#[derive(Debug, Clone, PartialEq)]
pub struct LateralPlan {
    /// Offsets (m).
    pub d: Vec<f64>,
    /// Lateral speeds (m/s).
    pub d_dot: Vec<f64>,
    /// Lateral accelerations (m/s²).
    pub d_ddot: Vec<f64>,
    /// Corridor slack σ (m); 0 when the corridor is kept.
    pub corridor_slack: f64,
}

impl LateralPlan {
    /// The fallback when no QP solution exists: hold the current offset.
    pub fn hold(d0: f64, steps: usize) -> Self {
        Self {
            d: vec![d0; steps + 1],
            d_dot: vec![0.0; steps + 1],
            d_ddot: vec![0.0; steps + 1],
            corridor_slack: 0.0,
        }
    }
}

/// Optional row group: the corridor rows.
const CORRIDOR: u32 = 1;
/// Optional row group: the |d̈| ≤ a_lat rows.
const ACCEL: u32 = 2;
/// Optional row group: the |ḋ| ≤ v̄ rows.
const RATE: u32 = 4;
/// Optional row group: the |u| ≤ j_lat rows.
const JERK: u32 = 8;
/// Below this planned speed (m/s) the ḋ rows are always included.
const RATE_ROWS_SPEED: f64 = 3.0;
/// Violation of an omitted row that counts as "needed" (m, m/s, m/s²).
const CHECK_TOL: f64 = 1e-4;

struct Instance {
    qp: Qp,
    init_rows: [Row; 3],
    /// Per step k = 1..N: (d − σ ≤ upper, −d − σ ≤ −lower).
    corridor: Option<Vec<[Row; 2]>>,
    /// Per step k = 1..N: (ḋ ≤ v̄, −ḋ ≤ v̄).
    rate: Option<Vec<[Row; 2]>>,
}

/// The lateral QP, built once per combination of optional row groups (see
/// [`crate::row_groups`]) and re-solved every tick: the corridor, |d̈|, ḋ
/// and jerk rows are each added when the solution needs them.
pub struct LateralQp {
    cfg: LateralConfig,
    steps: usize,
    dt: f64,
    settings: SolverSettings,
    instances: InstanceCache<Instance>,
    active: ActiveGroups,
    stats: CallStats,
}

impl std::fmt::Debug for LateralQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LateralQp")
            .field("steps", &self.steps)
            .field("built", &self.instances.built())
            .field("stats", &self.stats)
            .finish()
    }
}

impl LateralQp {
    /// Sets up for `steps` steps of `dt` seconds; the instance with every
    /// row group is built now, so configuration errors show at once.
    pub fn new(
        cfg: LateralConfig,
        steps: usize,
        dt: f64,
        settings: &SolverSettings,
    ) -> Result<Self, QpError> {
        check_positive(&[
            ("dt", dt),
            ("max_accel", cfg.max_accel),
            ("max_jerk", cfg.max_jerk),
            ("steps", steps as f64),
        ])?;
        let mut me = Self {
            cfg,
            steps,
            dt,
            settings: *settings,
            instances: InstanceCache::new(4),
            active: ActiveGroups::new(4),
            stats: CallStats::default(),
        };
        me.instance(CORRIDOR | ACCEL | RATE | JERK)?;
        Ok(me)
    }

    fn instance(&mut self, mask: u32) -> Result<&mut Instance, QpError> {
        let i = mask as usize;
        if !self.instances.contains(i) {
            let inst = self.build(mask)?;
            return Ok(self.instances.insert(i, inst));
        }
        Ok(self.instances.get_mut(i).expect("built"))
    }

    fn build(&self, mask: u32) -> Result<Instance, QpError> {
        let cfg = &self.cfg;
        let (n, dt) = (self.steps, self.dt);
        let d = |k: usize| k;
        let dv = |k: usize| n + 1 + k;
        let da = |k: usize| 2 * (n + 1) + k;
        let u = |k: usize| 3 * (n + 1) + k;
        let sigma = 3 * (n + 1) + n;
        let mut b = QpBuilder::new(sigma + 1);

        // Cost. Stage terms for k = 1..N, terminal terms added at k = N.
        for k in 1..=n {
            let term = k == n;
            let wd = cfg.w_offset + if term { cfg.w_terminal_offset } else { 0.0 };
            let wv = cfg.w_rate + if term { cfg.w_terminal_rate } else { 0.0 };
            let wa = cfg.w_accel + if term { cfg.w_terminal_accel } else { 0.0 };
            b.add_tracking(d(k), wd, 0.0); // −2 w_d r_k goes into q each tick
            b.add_square(dv(k), wv);
            b.add_square(da(k), wa);
        }
        for k in 0..n {
            b.add_square(u(k), cfg.w_jerk); // 2 w_u e_k goes into q each tick
        }
        b.add_square(sigma, 1.0);
        b.add_q(sigma, cfg.slack_penalty);

        // Initial state: x₀ = x_init (b set each tick).
        let init_rows = [
            b.add_eq(&[(d(0), 1.0)], 0.0),
            b.add_eq(&[(dv(0), 1.0)], 0.0),
            b.add_eq(&[(da(0), 1.0)], 0.0),
        ];
        // Dynamics: xₖ₊₁ − A xₖ − B uₖ = 0.
        let (dt2, dt3) = (dt * dt / 2.0, dt * dt * dt / 6.0);
        for k in 0..n {
            b.add_eq(
                &[
                    (d(k + 1), 1.0),
                    (d(k), -1.0),
                    (dv(k), -dt),
                    (da(k), -dt2),
                    (u(k), -dt3),
                ],
                0.0,
            );
            b.add_eq(
                &[(dv(k + 1), 1.0), (dv(k), -1.0), (da(k), -dt), (u(k), -dt2)],
                0.0,
            );
            b.add_eq(&[(da(k + 1), 1.0), (da(k), -1.0), (u(k), -dt)], 0.0);
        }
        // Inequalities.
        let mut corridor = (mask & CORRIDOR != 0).then(|| Vec::with_capacity(n));
        let mut rate = (mask & RATE != 0).then(|| Vec::with_capacity(n));
        for k in 1..=n {
            if let Some(rows) = corridor.as_mut() {
                rows.push([
                    b.add_le(&[(d(k), 1.0), (sigma, -1.0)], 1.0), // d − σ ≤ upper
                    b.add_le(&[(d(k), -1.0), (sigma, -1.0)], 1.0), // −d − σ ≤ −lower
                ]);
            }
            if let Some(rows) = rate.as_mut() {
                rows.push([
                    b.add_le(&[(dv(k), 1.0)], 1.0),  // ḋ ≤ v̄
                    b.add_le(&[(dv(k), -1.0)], 1.0), // −ḋ ≤ v̄
                ]);
            }
            if mask & ACCEL != 0 {
                b.add_le(&[(da(k), 1.0)], cfg.max_accel); // d̈ ≤ a_lat
                b.add_le(&[(da(k), -1.0)], cfg.max_accel); // −d̈ ≤ a_lat
            }
        }
        if mask & JERK != 0 {
            for k in 0..n {
                b.add_le(&[(u(k), 1.0)], cfg.max_jerk); // u ≤ j_lat
                b.add_le(&[(u(k), -1.0)], cfg.max_jerk); // −u ≤ j_lat
            }
        }
        b.add_le(&[(sigma, -1.0)], 0.0); // σ ≥ 0
        Ok(Instance {
            qp: b.build(&self.settings)?,
            init_rows,
            corridor,
            rate,
        })
    }

    /// Number of steps N.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The configuration.
    pub fn config(&self) -> &LateralConfig {
        &self.cfg
    }

    /// Solver figures of the last [`LateralQp::solve`] call.
    pub fn call_stats(&self) -> CallStats {
        self.stats
    }

    /// Solves for the given tick.
    ///
    /// The initial lateral acceleration is clamped to ±a_lat and the ḋ bound
    /// is never tighter than the current lateral speed can be braked to, so
    /// the hard rows are feasible from any start.
    pub fn solve(&mut self, input: &LateralInput<'_>) -> Result<LateralPlan, QpError> {
        self.stats = CallStats::default();
        let result = self.solve_groups(input);
        self.active.end_call();
        result
    }

    fn solve_groups(&mut self, input: &LateralInput<'_>) -> Result<LateralPlan, QpError> {
        let n = self.steps;
        let cfg = self.cfg;
        if !(input.d_ref.len() == n
            && input.lower.len() == n
            && input.upper.len() == n
            && input.speed.len() == n
            && input.ref_accel.len() == n + 1)
        {
            return Err(QpError::Input(format!(
                "lateral input needs {n} values per step slice and {} reference accelerations",
                n + 1
            )));
        }
        let [d0, v0, a0] = input.initial;
        let a0 = a0.clamp(-cfg.max_accel, cfg.max_accel);
        // Lateral speed reachable before d̈ can be brought to zero.
        let v_floor = v0.abs() + a0 * a0 / (2.0 * cfg.max_jerk) + 0.05;
        let bounds: Vec<(f64, f64, f64)> = (0..n)
            .map(|i| {
                let (lo, up) = if input.lower[i] <= input.upper[i] {
                    (input.lower[i], input.upper[i])
                } else {
                    let mid = 0.5 * (input.lower[i] + input.upper[i]);
                    (mid, mid)
                };
                let vbar = (input.speed[i].max(0.0) * cfg.max_heading_error.tan()
                    + cfg.min_lateral_speed)
                    .max(v_floor);
                (lo, up, vbar)
            })
            .collect();
        let slow = input.speed.iter().any(|v| *v < RATE_ROWS_SPEED);
        let mut mask = self.active.start_mask(if slow { RATE } else { 0 });
        let dt = self.dt;
        loop {
            let inst = self.instance(mask)?;
            let qp = &mut inst.qp;
            qp.set_b(inst.init_rows[0], d0);
            qp.set_b(inst.init_rows[1], v0);
            qp.set_b(inst.init_rows[2], a0);
            let w_term = cfg.w_offset + cfg.w_terminal_offset;
            for k in 1..=n {
                let i = k - 1;
                let wd = if k == n { w_term } else { cfg.w_offset };
                qp.q_mut()[k] = -2.0 * wd * input.d_ref[i];
                let (lo, up, vbar) = bounds[i];
                if let Some(rows) = &inst.corridor {
                    qp.set_b(rows[i][0], up);
                    qp.set_b(rows[i][1], -lo);
                }
                if let Some(rows) = &inst.rate {
                    qp.set_b(rows[i][0], vbar);
                    qp.set_b(rows[i][1], vbar);
                }
            }
            // w_u (uₖ + eₖ)² = w_u uₖ² + 2 w_u eₖ uₖ + const.
            for k in 0..n {
                let e = (input.ref_accel[k + 1] - input.ref_accel[k]) / dt;
                qp.q_mut()[3 * (n + 1) + k] = 2.0 * cfg.w_jerk * e;
            }
            let result = qp.solve().map(|x| x.to_vec());
            let st = *qp.stats();
            self.stats.add(&st);
            let x = result?;
            // Rows left out that the solution violates.
            let mut violated = 0;
            for k in 1..=n {
                let (lo, up, vbar) = bounds[k - 1];
                let (d, v, a) = (x[k], x[n + 1 + k], x[2 * (n + 1) + k]);
                if mask & CORRIDOR == 0 && (d > up + CHECK_TOL || d < lo - CHECK_TOL) {
                    violated |= CORRIDOR;
                }
                if mask & ACCEL == 0 && a.abs() > cfg.max_accel + CHECK_TOL {
                    violated |= ACCEL;
                }
                if mask & RATE == 0 && v.abs() > vbar + CHECK_TOL {
                    violated |= RATE;
                }
                if mask & JERK == 0 && x[3 * (n + 1) + k - 1].abs() > cfg.max_jerk + CHECK_TOL {
                    violated |= JERK;
                }
            }
            if violated != 0 {
                self.active.needed(violated);
                mask |= violated;
                continue;
            }
            return Ok(LateralPlan {
                d: x[0..=n].to_vec(),
                d_dot: x[n + 1..2 * (n + 1)].to_vec(),
                d_ddot: x[2 * (n + 1)..3 * (n + 1)].to_vec(),
                corridor_slack: x[3 * (n + 1) + n].max(0.0),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn qp() -> LateralQp {
        LateralQp::new(LateralConfig::default(), 40, 0.1, &SolverSettings::TUNED).unwrap()
    }

    #[test]
    fn centred_start_stays_centred() {
        let mut qp = qp();
        let z = vec![0.0; 40];
        let plan = qp
            .solve(&LateralInput {
                initial: [0.0; 3],
                d_ref: &z,
                lower: &[-0.4; 40],
                upper: &[0.4; 40],
                speed: &[15.0; 40],
                ref_accel: &[0.0; 41],
            })
            .unwrap();
        assert!(plan.d.iter().all(|d| d.abs() < 1e-5));
        assert!(plan.corridor_slack < 1e-6);
    }

    #[test]
    fn lane_change_respects_bounds_and_converges() {
        let mut qp = qp();
        let plan = qp
            .solve(&LateralInput {
                initial: [-3.5, 0.0, 0.0],
                d_ref: &[0.0; 40],
                lower: &[-3.9; 40],
                upper: &[0.4; 40],
                speed: &[15.0; 40],
                ref_accel: &[0.0; 41],
            })
            .unwrap();
        let cfg = LateralConfig::default();
        assert!(plan.d_ddot.iter().all(|a| a.abs() <= cfg.max_accel + 1e-4));
        // Monotone approach without overshooting the corridor.
        assert!(plan.d.windows(2).all(|w| w[1] >= w[0] - 1e-4));
        // Most of the way over in the 4 s horizon (the terminal weight pulls
        // it in; the closed loop finishes the change on later ticks).
        let end = *plan.d.last().unwrap();
        assert!(end > -1.0 && end <= 0.4 + 1e-4, "{end}");
        // Jerk bound: successive accelerations differ by at most j Δt.
        assert!(
            plan.d_ddot
                .windows(2)
                .all(|w| (w[1] - w[0]).abs() <= cfg.max_jerk * 0.1 + 1e-4)
        );
    }

    #[test]
    fn start_outside_the_corridor_uses_the_slack_instead_of_failing() {
        let mut qp = qp();
        let plan = qp
            .solve(&LateralInput {
                initial: [1.5, 0.8, 0.0],
                d_ref: &[0.0; 40],
                lower: &[-0.4; 40],
                upper: &[0.4; 40],
                speed: &[10.0; 40],
                ref_accel: &[0.0; 41],
            })
            .unwrap();
        assert!(plan.corridor_slack > 1.0, "{}", plan.corridor_slack);
        assert!(*plan.d.last().unwrap() < 0.4 + plan.corridor_slack);
    }

    #[test]
    fn bad_configuration_and_input_are_errors() {
        let cfg = LateralConfig {
            max_accel: f64::NAN,
            ..LateralConfig::default()
        };
        assert!(matches!(
            LateralQp::new(cfg, 40, 0.1, &SolverSettings::TUNED),
            Err(QpError::Input(_))
        ));
        let err = qp()
            .solve(&LateralInput {
                initial: [0.0; 3],
                d_ref: &[0.0; 10],
                lower: &[-0.4; 40],
                upper: &[0.4; 40],
                speed: &[15.0; 40],
                ref_accel: &[0.0; 41],
            })
            .unwrap_err();
        assert!(matches!(err, QpError::Input(_)), "{err}");
        // NaN data never reaches Clarabel.
        let err = qp()
            .solve(&LateralInput {
                initial: [f64::NAN, 0.0, 0.0],
                d_ref: &[0.0; 40],
                lower: &[-0.4; 40],
                upper: &[0.4; 40],
                speed: &[15.0; 40],
                ref_accel: &[0.0; 41],
            })
            .unwrap_err();
        assert_eq!(err.short_name(), "NonFiniteData");
    }

    #[test]
    fn standstill_limits_lateral_speed() {
        let mut qp = qp();
        let plan = qp
            .solve(&LateralInput {
                initial: [-1.0, 0.0, 0.0],
                d_ref: &[0.0; 40],
                lower: &[-3.9; 40],
                upper: &[0.4; 40],
                speed: &[0.0; 40],
                ref_accel: &[0.0; 41],
            })
            .unwrap();
        let cfg = LateralConfig::default();
        let bound = cfg.min_lateral_speed.max(0.05);
        assert!(plan.d_dot.iter().all(|v| v.abs() <= bound + 1e-4));
    }
}
