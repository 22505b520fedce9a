//! Tuning of the tracker: nuPlan's weights, horizon and stopping law.

use serde::{Deserialize, Serialize};

/// How the lateral subproblem is solved over the lookahead.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LateralSolver {
    /// nuPlan's "one-step" LQR: the steering rate is held constant over the
    /// whole lookahead, the N Euler steps are lifted into one transition
    /// `x_N = Ā x₀ + B̄ u + ḡ`, and only the error at the end of the lookahead
    /// is penalised: `min x_Nᵀ Q x_N + u R u`.
    #[default]
    OneStep,
    /// A time-varying Riccati recursion over the same N steps, with a free
    /// input at every step and the stage cost `x_kᵀ Q x_k + u_k R u_k` at
    /// k = 1 … N. Only the first input is applied. Stiffer than `OneStep`.
    Riccati,
}

/// Tracker parameters. [`LqrConfig::nuplan`] (also the `Default`) holds the
/// values of nuplan-devkit's `LQRTracker` configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LqrConfig {
    /// Weight on the squared speed error at the end of the lookahead.
    pub q_longitudinal: f64,
    /// Weight on the squared acceleration input.
    pub r_longitudinal: f64,
    /// Weights on the squared (lateral error, heading error, steering angle).
    pub q_lateral: [f64; 3],
    /// Weight on the squared steering-rate input.
    pub r_lateral: f64,
    /// Step of the prediction model (s).
    pub discretization_time: f64,
    /// Number of prediction steps; the lookahead is
    /// `tracking_horizon · discretization_time`. Must be at least 2: with
    /// Euler steps a steering rate needs two steps to move the heading.
    pub tracking_horizon: usize,
    /// Below this speed (m/s), for both the reference at the lookahead and
    /// the ego, the stopping controller replaces the LQR.
    pub stopping_velocity: f64,
    /// Gain of the stopping P controller, `a = −k (v − v_ref)` (1/s).
    pub stopping_gain: f64,
    /// Deceleration (m/s², positive) commanded when there is nothing valid
    /// to track (empty, non-finite or expired reference, bad state).
    pub fallback_decel: f64,
    /// How the lateral subproblem is solved.
    pub lateral_solver: LateralSolver,
    /// Adds the chord term `−v² κ dt²/2` to the lateral-error step (see
    /// [`crate::lateral`]). The bicycle integrates positions by forward
    /// Euler, so over a step the ego moves along a chord at its initial
    /// heading while the reference tangent turns by `v κ dt`; without the
    /// term the ego settles outside a curve (≈ 0.24 m RMS at 25 m/s on a
    /// 100 m radius). nuPlan has no such term: set `false` to reproduce it
    /// exactly.
    pub chord_correction: bool,
}

impl LqrConfig {
    /// nuPlan's values: longitudinal Q = 10, R = 1; lateral
    /// Q = diag(1, 10, 0), R = 1; 10 steps of 0.1 s; stopping below 0.2 m/s
    /// with gain 0.5; the one-step lateral solver. Two settings are ours:
    /// the fallback deceleration (3 m/s², nuPlan's comfortable IDM
    /// deceleration; nuPlan raises an exception instead) and the chord
    /// correction (on; nuPlan has none).
    pub fn nuplan() -> Self {
        Self {
            q_longitudinal: 10.0,
            r_longitudinal: 1.0,
            q_lateral: [1.0, 10.0, 0.0],
            r_lateral: 1.0,
            discretization_time: 0.1,
            tracking_horizon: 10,
            stopping_velocity: 0.2,
            stopping_gain: 0.5,
            fallback_decel: 3.0,
            lateral_solver: LateralSolver::OneStep,
            chord_correction: true,
        }
    }

    /// The lookahead time `N · dt` (s).
    pub fn lookahead(&self) -> f64 {
        self.tracking_horizon as f64 * self.discretization_time
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let check = |field: &'static str, value: f64, ok: bool, needs: &'static str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(ConfigError {
                    field,
                    value,
                    needs,
                })
            }
        };
        check(
            "q_longitudinal",
            self.q_longitudinal,
            self.q_longitudinal >= 0.0,
            ">= 0",
        )?;
        check(
            "r_longitudinal",
            self.r_longitudinal,
            self.r_longitudinal > 0.0,
            "> 0",
        )?;
        for (i, q) in self.q_lateral.iter().enumerate() {
            let field = ["q_lateral[0]", "q_lateral[1]", "q_lateral[2]"][i];
            check(field, *q, *q >= 0.0, ">= 0")?;
        }
        check("r_lateral", self.r_lateral, self.r_lateral > 0.0, "> 0")?;
        check(
            "discretization_time",
            self.discretization_time,
            self.discretization_time > 0.0,
            "> 0",
        )?;
        let n = self.tracking_horizon;
        check(
            "tracking_horizon",
            n as f64,
            (2..=MAX_HORIZON).contains(&n),
            "between 2 and 1000",
        )?;
        check(
            "stopping_velocity",
            self.stopping_velocity,
            self.stopping_velocity >= 0.0,
            ">= 0",
        )?;
        check(
            "stopping_gain",
            self.stopping_gain,
            self.stopping_gain > 0.0,
            "> 0",
        )?;
        check(
            "fallback_decel",
            self.fallback_decel,
            self.fallback_decel > 0.0,
            "> 0",
        )?;
        Ok(())
    }
}

/// Upper bound on [`LqrConfig::tracking_horizon`], to keep one call cheap.
const MAX_HORIZON: usize = 1000;

impl Default for LqrConfig {
    fn default() -> Self {
        Self::nuplan()
    }
}

/// A configuration field out of its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid tracker config: {field} = {value} (needs {needs})")]
pub struct ConfigError {
    /// The field's name.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must satisfy.
    pub needs: &'static str,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nuplan_values_are_valid_and_default() {
        let c = LqrConfig::default();
        assert_eq!(c, LqrConfig::nuplan());
        assert_eq!(c.validate(), Ok(()));
        assert!((c.lookahead() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut c = LqrConfig::nuplan();
        c.r_lateral = 0.0;
        assert_eq!(c.validate().unwrap_err().field, "r_lateral");
        let mut c = LqrConfig::nuplan();
        c.q_lateral[1] = f64::NAN;
        assert_eq!(c.validate().unwrap_err().field, "q_lateral[1]");
        let mut c = LqrConfig::nuplan();
        c.tracking_horizon = 1;
        assert_eq!(c.validate().unwrap_err().field, "tracking_horizon");
    }

    #[test]
    fn deserialises_partial_config_over_nuplan_defaults() {
        let c: LqrConfig =
            serde_json::from_str(r#"{"r_lateral": 2.0, "lateral_solver": "riccati"}"#).unwrap();
        assert_eq!(c.r_lateral, 2.0);
        assert_eq!(c.lateral_solver, LateralSolver::Riccati);
        assert_eq!(c.q_lateral, [1.0, 10.0, 0.0]);
        assert!(serde_json::from_str::<LqrConfig>(r#"{"bogus": 1}"#).is_err());
    }
}
