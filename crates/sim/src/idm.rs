//! The Intelligent Driver Model (Treiber et al.), with nuPlan's defaults for
//! reactive agents.
//!
//! `a = a_max · [1 − (v/v₀)^δ − (s*/s)²]`, with the desired gap
//! `s* = s₀ + max(0, v·T + v·Δv / (2·√(a_max·b)))`, where `s` is the
//! bumper-to-bumper gap to the leader and `Δv = v − v_leader` the closing speed.
//!
//! This is the one IDM of point: the simulator's reactive agents, the IDM
//! planner and the dataset generator's traffic model all call
//! [`IdmParams::accel`]. An integer exponent δ (nuPlan's 4) is evaluated by
//! repeated multiplication ([`IdmParams::free_road_term`]), so the law is
//! bit-reproducible on every IEEE-754 machine (no `pow` from the platform's
//! maths library); other exponents use `powf`.

use serde::{Deserialize, Serialize};

/// IDM parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdmParams {
    /// Desired speed v₀ (m/s); `None` means "the lane's speed limit".
    #[serde(default)]
    pub target_speed: Option<f64>,
    /// Minimum standstill gap s₀ (m).
    pub min_gap: f64,
    /// Desired time headway T (s).
    pub headway: f64,
    /// Maximum acceleration a_max (m/s²).
    pub max_accel: f64,
    /// Comfortable deceleration b (m/s², positive).
    pub comfortable_decel: f64,
    /// Acceleration exponent δ.
    pub exponent: f64,
}

impl IdmParams {
    /// nuPlan's reactive-agent defaults: target = lane limit, s₀ = 1 m,
    /// T = 1.5 s, a_max = 1 m/s², b = 2 m/s², δ = 4.
    pub const NUPLAN_AGENT: IdmParams = IdmParams {
        target_speed: None,
        min_gap: 1.0,
        headway: 1.5,
        max_accel: 1.0,
        comfortable_decel: 2.0,
        exponent: 4.0,
    };

    /// The physical braking limit applied to IDM output (m/s², positive).
    pub const MAX_BRAKE: f64 = 8.0;

    /// The free-road term `1 − (v/v₀)^δ` at speed `v` (negative speeds
    /// count as 0) towards `v0` (at least 0.1 m/s). An integer δ in 1–16
    /// is raised by squaring, `r⁴ = (r²)²`, exactly the same way on every
    /// machine.
    pub fn free_road_term(&self, v: f64, v0: f64) -> f64 {
        let r = v.max(0.0) / v0.max(0.1);
        let d = self.exponent;
        let pow = if d.fract() == 0.0 && (1.0..=16.0).contains(&d) {
            let mut n = d as u32;
            let (mut base, mut acc) = (r, 1.0);
            while n > 0 {
                if n & 1 == 1 {
                    acc *= base;
                }
                base *= base;
                n >>= 1;
            }
            acc
        } else {
            r.powf(d)
        };
        1.0 - pow
    }

    /// IDM acceleration at speed `v` towards desired speed `v0`, given the
    /// leader's gap and speed (`None` on a free road). Clamped to
    /// `[-MAX_BRAKE, max_accel]`.
    pub fn accel(&self, v: f64, v0: f64, leader: Option<(f64, f64)>) -> f64 {
        let free = self.free_road_term(v, v0);
        let interaction = match leader {
            None => 0.0,
            Some((gap, v_lead)) => {
                let dv = v - v_lead;
                let s_star = self.min_gap
                    + (v * self.headway
                        + v * dv / (2.0 * (self.max_accel * self.comfortable_decel).sqrt()))
                    .max(0.0);
                let gap = gap.max(0.01);
                (s_star / gap).powi(2)
            }
        };
        (self.max_accel * (free - interaction)).clamp(-Self::MAX_BRAKE, self.max_accel)
    }
}

impl Default for IdmParams {
    fn default() -> Self {
        Self::NUPLAN_AGENT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn free_road_acceleration() {
        let p = IdmParams::NUPLAN_AGENT;
        // At rest on a free road: a_max.
        assert!((p.accel(0.0, 20.0, None) - 1.0).abs() < 1e-12);
        // At half the desired speed: 1 − 0.5⁴ = 0.9375.
        assert!((p.accel(10.0, 20.0, None) - 0.9375).abs() < 1e-12);
        // At the desired speed: 0.
        assert!(p.accel(20.0, 20.0, None).abs() < 1e-12);
    }

    #[test]
    fn equilibrium_gap_behind_a_leader() {
        // Same speed 10 m/s, desired speed far above: s* = 1 + 15 = 16 m.
        // At gap 16 m the interaction term is 1, so a ≈ −(10/1000)^4 ≈ 0.
        let p = IdmParams::NUPLAN_AGENT;
        let a = p.accel(10.0, 1000.0, Some((16.0, 10.0)));
        assert!(a.abs() < 1e-6, "{a}");
        // Closer than that it brakes, further it accelerates.
        assert!(p.accel(10.0, 1000.0, Some((8.0, 10.0))) < -2.0);
        assert!(p.accel(10.0, 1000.0, Some((40.0, 10.0))) > 0.5);
    }

    #[test]
    fn integer_exponents_are_repeated_products() {
        let p = IdmParams::NUPLAN_AGENT;
        // δ = 4 is (r²)², bit for bit: r = 0.7 → 1 − 0.2401.
        let r: f64 = 14.0 / 20.0;
        let r2 = r * r;
        assert_eq!(p.free_road_term(14.0, 20.0), 1.0 - r2 * r2);
        // δ = 3: r·r² (binary 11).
        let p3 = IdmParams { exponent: 3.0, ..p };
        assert_eq!(p3.free_road_term(14.0, 20.0), 1.0 - r * r2);
        // A fractional exponent: 1 − 0.5^0.5.
        let ph = IdmParams { exponent: 0.5, ..p };
        assert!((ph.free_road_term(10.0, 20.0) - (1.0 - 0.5f64.sqrt())).abs() < 1e-15);
        // Reversing counts as standing; v0 is at least 0.1 m/s.
        assert_eq!(p.free_road_term(-3.0, 20.0), 1.0);
        assert_eq!(p.free_road_term(0.1, 0.0), 0.0);
    }

    #[test]
    fn closing_fast_brakes_hard_but_bounded() {
        let p = IdmParams::NUPLAN_AGENT;
        let a = p.accel(20.0, 20.0, Some((5.0, 0.0)));
        assert_eq!(a, -IdmParams::MAX_BRAKE);
    }
}
