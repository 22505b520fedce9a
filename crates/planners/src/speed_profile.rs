//! Speed references and envelopes for the longitudinal QP: ramps towards a
//! target, the approach to a stop point, curve-speed caps, the fastest
//! jerk-limited braking, and the fallback profile used when a QP fails.

use serde::{Deserialize, Serialize};

/// Slacks of the gap-row groups; 0 when met or absent.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GapSlacks {
    /// Own-lane leader rows (m).
    pub lead: f64,
    /// Target-lane front rows (m).
    pub front: f64,
    /// Target-lane rear rows (m).
    pub rear: f64,
    /// Stop rows (m).
    pub stop: f64,
}

/// A speed plan, N + 1 samples from now.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedPlan {
    /// Displacement from now (m), s₀ = 0.
    pub s: Vec<f64>,
    /// Speed (m/s).
    pub v: Vec<f64>,
    /// Acceleration (m/s²).
    pub a: Vec<f64>,
    /// Gap slacks.
    pub slacks: GapSlacks,
}

/// v_ref,ₖ for k = 1..N: from `v0` towards `target` at `rate` m/s²,
/// `v_ref,ₖ = v0 + sign(target − v0)·min(rate·tₖ, |target − v0|)`.
pub fn ramp(v0: f64, target: f64, rate: f64, steps: usize, dt: f64) -> Vec<f64> {
    let diff = target - v0;
    (1..=steps)
        .map(|k| v0 + diff.signum() * (rate * k as f64 * dt).min(diff.abs()))
        .collect()
}

/// v_ref,ₖ for approaching a stop `dist` metres ahead: the cruise reference,
/// capped by a stopping curve v(r) of the remaining distance r, integrated
/// forward in time from s = 0 (never more than r per step).
///
/// The curve brakes at a constant `decel` b, then, below v_c = b·τ,
/// eases in exponentially with time constant τ (`tau`), v = r/τ, so the
/// deceleration fades out as the speed does — which a speed tracker with
/// first-order behaviour can follow without overshooting the point:
///
/// ```text
/// v(r) = r / τ                       for r ≤ b τ²
/// v(r) = √(2 b (r − b τ²/2))         otherwise
/// ```
///
/// Both branches meet at r = bτ² with v = bτ and deceleration b.
pub fn approach_stop(cruise: &[f64], dist: f64, decel: f64, tau: f64, dt: f64) -> Vec<f64> {
    let mut s = 0.0;
    cruise
        .iter()
        .map(|&vc| {
            let r = (dist - s).max(0.0);
            let v = vc.min(stopping_speed(r, decel, tau)).min(r / dt);
            s += v * dt;
            v
        })
        .collect()
}

/// The stopping curve v(r) of [`approach_stop`].
pub fn stopping_speed(r: f64, decel: f64, tau: f64) -> f64 {
    let r = r.max(0.0);
    if tau <= 0.0 {
        return (2.0 * decel * r).sqrt();
    }
    let knee = decel * tau * tau;
    if r <= knee {
        r / tau
    } else {
        (2.0 * decel * (r - knee / 2.0)).sqrt()
    }
}

/// The start state made consistent with the hard bounds: `v0 ≥ 0`,
/// `a0 ∈ [−brake, a_max]`, and `a0` no more negative than jerk-limited
/// easing can bring to zero before the speed does,
/// `a0 ≥ −0.9·√(2·j_max·v0)`.
pub fn feasible_start(v0: f64, a0: f64, a_max: f64, brake: f64, max_jerk: f64) -> (f64, f64) {
    let v0 = if v0.is_finite() { v0.max(0.0) } else { 0.0 };
    let a0 = if a0.is_finite() { a0 } else { 0.0 };
    let ease = 0.9 * (2.0 * max_jerk * v0).sqrt();
    (v0, a0.clamp(-brake.min(ease), a_max.max(0.0)))
}

/// The fastest jerk-limited braking from (v0, a0): jerk −j_max until
/// a = −brake, then constant; speed and acceleration held at 0 once
/// stopped. Exact for the QP's piecewise-constant-jerk dynamics until the
/// stop.
pub fn braking(v0: f64, a0: f64, brake: f64, max_jerk: f64, steps: usize, dt: f64) -> SpeedPlan {
    let mut s = vec![0.0; steps + 1];
    let mut v = vec![v0; steps + 1];
    let mut a = vec![a0; steps + 1];
    for k in 0..steps {
        let (sk, vk, ak) = (s[k], v[k], a[k]);
        if vk <= 0.0 {
            s[k + 1] = sk;
            v[k + 1] = 0.0;
            a[k + 1] = 0.0;
            continue;
        }
        let j = ((-brake - ak) / dt).clamp(-max_jerk, max_jerk);
        let mut vn = vk + ak * dt + j * dt * dt / 2.0;
        let mut sn = sk + vk * dt + ak * dt * dt / 2.0 + j * dt * dt * dt / 6.0;
        let mut an = ak + j * dt;
        if vn < 0.0 {
            // Stops within the step: end at rest at the stop distance.
            let dec = (-(ak + j * dt / 2.0)).max(1e-6);
            sn = sk + vk * vk / (2.0 * dec);
            vn = 0.0;
            an = 0.0;
        }
        s[k + 1] = sn;
        v[k + 1] = vn;
        a[k + 1] = an;
    }
    SpeedPlan {
        s,
        v,
        a,
        slacks: GapSlacks::default(),
    }
}

/// The curve-speed cap √(a_lat / |κ|) (m/s), unbounded on straights.
pub fn curve_speed(kappa: f64, max_lateral_accel: f64) -> f64 {
    if kappa.abs() < 1e-6 {
        f64::INFINITY
    } else {
        (max_lateral_accel / kappa.abs()).sqrt()
    }
}

/// Positions reached by following `v_ref` from s = 0 (trapezoidal), used to
/// look up per-step limits before the QP has run.
pub fn nominal_positions(v0: f64, v_ref: &[f64], dt: f64) -> Vec<f64> {
    let mut s = 0.0;
    let mut prev = v0;
    v_ref
        .iter()
        .map(|&v| {
            s += 0.5 * (prev + v) * dt;
            prev = v;
            s
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramps_reach_and_hold_the_target() {
        let r = ramp(10.0, 12.0, 1.0, 40, 0.1);
        assert!((r[0] - 10.1).abs() < 1e-12);
        assert!((r[19] - 12.0).abs() < 1e-12 && (r[39] - 12.0).abs() < 1e-12);
        let down = ramp(10.0, 0.0, 2.0, 40, 0.1);
        assert!((down[9] - 8.0).abs() < 1e-12 && down[39] == 2.0);
    }

    #[test]
    fn stop_approach_brakes_then_eases_in() {
        // b = 2, τ = 1: the knee is at r = 2 m, v = 2 m/s.
        assert!((stopping_speed(2.0, 2.0, 1.0) - 2.0).abs() < 1e-12);
        assert!((stopping_speed(1.0, 2.0, 1.0) - 1.0).abs() < 1e-12);
        // Above the knee: √(2·2·(10 − 1)) = 6.
        assert!((stopping_speed(10.0, 2.0, 1.0) - 6.0).abs() < 1e-12);
        // Continuous at the knee.
        assert!((stopping_speed(2.0 + 1e-9, 2.0, 1.0) - 2.0).abs() < 1e-6);
        let v = approach_stop(&[10.0; 100], 30.0, 2.0, 1.0, 0.1);
        // √(2·2·29) = 10.77 > 10: cruise first.
        assert_eq!(v[0], 10.0);
        let travelled: f64 = v.iter().map(|v| v * 0.1).sum();
        assert!(travelled <= 30.0 + 1e-9, "{travelled}");
        assert!(v[99] < 0.1 && v.windows(2).all(|w| w[1] <= w[0] + 1e-12));
    }

    #[test]
    fn braking_envelope_matches_kinematics() {
        // From 10 m/s at a = 0 with j = 5, brake 4: a reaches −4 after 0.8 s,
        // v(0.8) = 10 − ½·5·0.8² = 8.4; stop after 0.8 + 8.4/4 = 2.9 s.
        let p = braking(10.0, 0.0, 4.0, 5.0, 40, 0.1);
        assert!((p.a[8] + 4.0).abs() < 1e-9);
        assert!((p.v[8] - 8.4).abs() < 1e-9);
        assert!(p.v[28] > 0.0 && p.v[30] == 0.0);
        // Distance: 10·0.8 − 5·0.8³/6 = 7.5733, plus 8.4²/8 = 8.82.
        assert!((p.s[40] - (7.573333 + 8.82)).abs() < 0.01, "{}", p.s[40]);
    }

    #[test]
    fn start_state_is_clamped_to_what_the_bounds_allow() {
        assert_eq!(feasible_start(-1.0, 0.0, 2.0, 4.0, 5.0), (0.0, 0.0));
        let (_, a) = feasible_start(0.1, -3.0, 2.0, 4.0, 5.0);
        assert!((a + 0.9).abs() < 1e-12, "{a}");
        assert_eq!(feasible_start(10.0, 3.0, 2.0, 4.0, 5.0).1, 2.0);
        assert_eq!(
            feasible_start(f64::NAN, f64::NAN, 2.0, 4.0, 5.0),
            (0.0, 0.0)
        );
    }

    #[test]
    fn curve_cap() {
        assert!((curve_speed(1.0 / 200.0, 2.0) - 20.0).abs() < 1e-9);
        assert!(curve_speed(0.0, 2.0).is_infinite());
    }
}
