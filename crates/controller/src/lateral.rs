//! The lateral channel: a steering-rate LQR on the linearised error
//! dynamics of the kinematic bicycle, with curvature feedforward.
//!
//! **Error state** (at the rear axle, in the frame of the reference pose at
//! the current time):
//!
//! ```text
//! x = [e, ψ, δ]:  e = −Δx sin θ_ref + Δy cos θ_ref   lateral error (left +)
//!                 ψ = θ − θ_ref                      heading error (wrapped)
//!                 δ                                  steering angle
//! ```
//!
//! **Dynamics.** The rear-axle bicycle gives `ė = v sin ψ`,
//! `ψ̇ = v (tan δ / L − κ)`, `δ̇ = u` (u the steering rate). We linearise
//! around the reference — ψ = 0 and the *feedforward* steering
//! `δ_ff = atan(L κ)` that makes `tan δ / L = κ` — so
//! `tan δ ≈ L κ + sec²δ_ff (δ − δ_ff)`, `sec²δ_ff = 1 + (Lκ)²`, and an Euler
//! step of `dt` at step k reads
//!
//! ```text
//! e_{k+1} = e_k + v_k dt ψ_k
//! ψ_{k+1} = ψ_k + (v_k dt σ_k / L) (δ_k − δ_ff,k),   σ_k = 1 + (L κ_k)²
//! δ_{k+1} = δ_k + dt u_k
//! ```
//!
//! i.e. `x_{k+1} = A_k x_k + B u_k + g_k` with the affine term
//! `g_k = [0, −v_k dt σ_k δ_ff,k / L, 0]`. This affine term *is* the curvature
//! feedforward: holding `δ = δ_ff` keeps ψ at zero, so on a steady arc the
//! optimal feedback input is zero. For small `Lκ` it reduces to nuPlan's
//! `−v κ dt` (nuPlan uses `tan δ ≈ δ`, whose steady state is `δ = Lκ`
//! rather than the exact `atan(Lκ)`).
//!
//! **Chord correction** (ours, [`LqrConfig::chord_correction`]). The plant
//! (point-sim's and nuPlan's bicycle) integrates positions by forward Euler:
//! within a step the ego moves a chord `v dt` along its heading at the
//! start of the step, while the reference point moves along its arc, whose
//! lateral offset from the start tangent is `v² κ dt²/2`. So, exactly to
//! second order in `dt`,
//!
//! ```text
//! e_{k+1} = e_k + v_k dt ψ_k − v_k² κ_k dt²/2,    g_k[0] = −v_k² κ_k dt²/2.
//! ```
//!
//! With it the equilibrium on an arc is `ψ = v κ dt/2` (the chord bisects
//! the arc) and `e = 0`; without it the controller holds `ψ ≈ 0` and the ego
//! settles outside the curve.
//!
//! `v_k` is the speed the ego is predicted to have under the longitudinal
//! command and `κ_k` the reference curvature at `now + k dt`, as in nuPlan.
//!
//! **Solving.** [`LateralSolver::OneStep`] reproduces nuPlan: the input is
//! held constant over the N steps, the steps are lifted into one transition
//! `x_N = Ā x₀ + B̄ u + ḡ` (`Ā = A_{N−1}⋯A_0`, `B̄ = Σ_k A_{N−1}⋯A_{k+1} B`,
//! `ḡ = Σ_k A_{N−1}⋯A_{k+1} g_k`), and `min x_Nᵀ Q x_N + u R u` is solved in
//! closed form. [`LateralSolver::Riccati`] instead runs a time-varying
//! Riccati recursion over the N steps on the state augmented with a
//! constant 1 (to carry `g_k`) and applies the first input.

use crate::config::{LateralSolver, LqrConfig};
use crate::lqr::{self, LqrError};
use nalgebra::{Matrix1, Matrix3, Matrix4, SMatrix, Vector3, Vector4};
use point_sim::geometry::wrap_angle;
use point_sim::{EgoState, Pose};

/// The lateral error state `[e, ψ, δ]` of the ego relative to a reference
/// pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralState {
    /// Lateral offset of the rear axle from the reference pose, measured
    /// along the reference's left normal (m, positive = ego to the left).
    pub lateral_error: f64,
    /// `θ − θ_ref`, wrapped to (−π, π] (rad).
    pub heading_error: f64,
    /// The ego's steering angle (rad).
    pub steer: f64,
}

impl LateralState {
    /// The error of `ego` relative to `reference` (both rear-axle poses).
    pub fn new(ego: &EgoState, reference: &Pose) -> Self {
        let dx = ego.pose.x - reference.x;
        let dy = ego.pose.y - reference.y;
        let (sin, cos) = reference.heading.sin_cos();
        Self {
            lateral_error: -dx * sin + dy * cos,
            heading_error: wrap_angle(ego.pose.heading - reference.heading),
            steer: ego.steer,
        }
    }

    /// As the vector `[e, ψ, δ]`.
    pub fn to_vector(self) -> Vector3<f64> {
        Vector3::new(self.lateral_error, self.heading_error, self.steer)
    }
}

/// One Euler step of the linearised error dynamics, `x_{k+1} = A x_k + B u + g`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralStep {
    /// State matrix `A_k`.
    pub a: Matrix3<f64>,
    /// Input matrix `B = [0, 0, dt]ᵀ`.
    pub b: Vector3<f64>,
    /// Affine (feedforward) term `g_k`.
    pub g: Vector3<f64>,
}

impl LateralStep {
    /// The step at speed `v` and reference curvature `kappa`, for step `dt`
    /// and wheelbase `wheelbase`, with or without the chord term (see the
    /// module docs for the equations).
    pub fn new(v: f64, kappa: f64, dt: f64, wheelbase: f64, chord_correction: bool) -> Self {
        let l_kappa = wheelbase * kappa;
        let steer_ff = l_kappa.atan(); // δ_ff = atan(L κ)
        let sec2 = 1.0 + l_kappa * l_kappa; // sec²δ_ff
        let heading_gain = v * dt * sec2 / wheelbase; // ∂ψ_{k+1}/∂δ_k
        #[rustfmt::skip]
        let a = Matrix3::new(
            1.0, v * dt, 0.0,
            0.0, 1.0,    heading_gain,
            0.0, 0.0,    1.0,
        );
        // Chord term: the reference arc's offset from its tangent over a step.
        let chord = if chord_correction {
            -0.5 * v * v * kappa * dt * dt
        } else {
            0.0
        };
        Self {
            a,
            b: Vector3::new(0.0, 0.0, dt),
            g: Vector3::new(chord, -heading_gain * steer_ff, 0.0),
        }
    }
}

/// The N steps lifted into one transition under a constant input:
/// `x_N = Ā x₀ + B̄ u + ḡ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiftedModel {
    /// `Ā = A_{N−1} ⋯ A_0`.
    pub a: Matrix3<f64>,
    /// `B̄ = Σ_k A_{N−1} ⋯ A_{k+1} B`.
    pub b: Vector3<f64>,
    /// `ḡ = Σ_k A_{N−1} ⋯ A_{k+1} g_k`.
    pub g: Vector3<f64>,
}

impl LiftedModel {
    /// Lifts `steps` by the recursion `Ā ← A_k Ā`, `B̄ ← A_k B̄ + B`,
    /// `ḡ ← A_k ḡ + g_k` (nuPlan's loop). No steps give the identity.
    pub fn lift(steps: &[LateralStep]) -> Self {
        steps.iter().fold(
            Self {
                a: Matrix3::identity(),
                b: Vector3::zeros(),
                g: Vector3::zeros(),
            },
            |m, s| Self {
                a: s.a * m.a,
                b: s.a * m.b + s.b,
                g: s.a * m.g + s.g,
            },
        )
    }
}

/// The steps of the lookahead, one per `(v_k, κ_k)` pair, with the step
/// length and chord setting of `config`.
pub fn lookahead_steps(
    velocities: &[f64],
    curvatures: &[f64],
    wheelbase: f64,
    config: &LqrConfig,
) -> Vec<LateralStep> {
    velocities
        .iter()
        .zip(curvatures)
        .map(|(&v, &k)| {
            LateralStep::new(
                v,
                k,
                config.discretization_time,
                wheelbase,
                config.chord_correction,
            )
        })
        .collect()
}

/// The steering-rate command (rad/s) for the error state `x0` over the
/// lookahead `steps`, by the configured solver.
pub fn steering_rate(
    x0: &LateralState,
    steps: &[LateralStep],
    config: &LqrConfig,
) -> Result<f64, LqrError> {
    match config.lateral_solver {
        LateralSolver::OneStep => one_step_steering_rate(x0, steps, config),
        LateralSolver::Riccati => riccati_steering_rate(x0, steps, config),
    }
}

fn one_step_steering_rate(
    x0: &LateralState,
    steps: &[LateralStep],
    config: &LqrConfig,
) -> Result<f64, LqrError> {
    let lifted = LiftedModel::lift(steps);
    // Free error at the end of the lookahead, e = Ā x₀ + ḡ − 0, with the
    // angular components wrapped (nuPlan's angle_diff).
    let mut free = lifted.a * x0.to_vector() + lifted.g;
    free[1] = wrap_angle(free[1]);
    free[2] = wrap_angle(free[2]);
    let q = Matrix3::from_diagonal(&Vector3::from(config.q_lateral));
    let u = lqr::one_step_input_from_error(&lifted.b, &q, &Matrix1::new(config.r_lateral), &free)?;
    Ok(u[0])
}

fn riccati_steering_rate(
    x0: &LateralState,
    steps: &[LateralStep],
    config: &LqrConfig,
) -> Result<f64, LqrError> {
    // Augmented state z = [e, ψ, δ, 1]: z_{k+1} = [A_k g_k; 0 1] z_k + [B; 0] u_k.
    let models: Vec<(Matrix4<f64>, SMatrix<f64, 4, 1>)> = steps
        .iter()
        .map(|s| {
            let mut a = Matrix4::identity();
            a.fixed_view_mut::<3, 3>(0, 0).copy_from(&s.a);
            a.fixed_view_mut::<3, 1>(0, 3).copy_from(&s.g);
            let b = SMatrix::<f64, 4, 1>::new(s.b[0], s.b[1], s.b[2], 0.0);
            (a, b)
        })
        .collect();
    let [qe, qpsi, qdelta] = config.q_lateral;
    let q = Matrix4::from_diagonal(&Vector4::new(qe, qpsi, qdelta, 0.0));
    let gains = lqr::finite_horizon_gains(&models, &q, &Matrix1::new(config.r_lateral), &q)?;
    let x = x0.to_vector();
    let z0 = Vector4::new(x[0], x[1], x[2], 1.0);
    Ok(gains.first().map_or(0.0, |k| -(k * z0)[0]))
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 3.089;

    fn config(solver: LateralSolver) -> LqrConfig {
        LqrConfig {
            lateral_solver: solver,
            ..LqrConfig::nuplan()
        }
    }

    #[test]
    fn error_state_in_the_reference_frame() {
        // Reference heading +y; an ego 1 m at −x is 1 m to the *left*.
        let r = Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let mut ego = EgoState::at(Pose::new(-1.0, 0.5, 3.0), 10.0);
        ego.steer = 0.1;
        let s = LateralState::new(&ego, &r);
        assert!((s.lateral_error - 1.0).abs() < 1e-12);
        assert!((s.heading_error - (3.0 - std::f64::consts::FRAC_PI_2)).abs() < 1e-12);
        assert_eq!(s.steer, 0.1);
        // Heading error wraps across ±π.
        let r = Pose::new(0.0, 0.0, 3.1);
        let ego = EgoState::at(Pose::new(0.0, 0.0, -3.1), 1.0);
        assert!(
            (LateralState::new(&ego, &r).heading_error - (std::f64::consts::TAU - 6.2)).abs()
                < 1e-12
        );
    }

    #[test]
    fn step_matrices_match_the_equations() {
        let s = LateralStep::new(10.0, 0.01, 0.1, L, false);
        let sec2 = 1.0 + (L * 0.01f64).powi(2);
        assert!((s.a[(0, 1)] - 1.0).abs() < 1e-15);
        assert!((s.a[(1, 2)] - 10.0 * 0.1 * sec2 / L).abs() < 1e-15);
        assert_eq!(s.b, Vector3::new(0.0, 0.0, 0.1));
        let g = -10.0 * 0.1 * sec2 / L * (L * 0.01f64).atan();
        assert!((s.g[1] - g).abs() < 1e-15);
        // Small-curvature limit: g ≈ −v κ dt (nuPlan's term), to a relative
        // O((Lκ)²): σ·atan(Lκ)/(Lκ) ≈ 1 + 2(Lκ)²/3 ≈ 1 + 6.4e-4 here.
        assert!((s.g[1] / (-10.0 * 0.01 * 0.1) - 1.0).abs() < 1e-3);
        assert_eq!(s.g[0], 0.0);
        // The chord term: −v²κdt²/2 = −100·0.01·0.01/2 = −0.005 m.
        let c = LateralStep::new(10.0, 0.01, 0.1, L, true);
        assert!((c.g[0] + 0.005).abs() < 1e-15);
        assert_eq!((c.a, c.b, c.g[1]), (s.a, s.b, s.g[1]));
    }

    #[test]
    fn lifting_two_steps_by_hand() {
        // Two steps at v = 10, κ = 0, dt = 0.1: with c = v dt / L,
        // e₂ = e₀ + 2 ψ₀ + c δ₀, the input enters as B̄ = [0, c dt, 2 dt].
        let s = LateralStep::new(10.0, 0.0, 0.1, L, true);
        let m = LiftedModel::lift(&[s, s]);
        let c = 1.0 / L;
        assert!((m.a[(0, 1)] - 2.0).abs() < 1e-14);
        assert!((m.a[(0, 2)] - c).abs() < 1e-14);
        assert!((m.a[(1, 2)] - 2.0 * c).abs() < 1e-14);
        assert!((m.b - Vector3::new(0.0, c * 0.1, 0.2)).norm() < 1e-14);
        assert_eq!(m.g, Vector3::zeros());
    }

    #[test]
    fn feedforward_steering_on_an_arc_needs_no_correction() {
        // On the reference with δ = atan(Lκ), and without the chord term:
        // the error stays zero, so no feedback, for both solvers.
        let kappa = 0.01;
        let x0 = LateralState {
            lateral_error: 0.0,
            heading_error: 0.0,
            steer: (L * kappa).atan(),
        };
        for solver in [LateralSolver::OneStep, LateralSolver::Riccati] {
            let c = LqrConfig {
                chord_correction: false,
                ..config(solver)
            };
            let steps = lookahead_steps(&[15.0; 10], &[kappa; 10], L, &c);
            let u = steering_rate(&x0, &steps, &c).unwrap();
            assert!(u.abs() < 1e-12, "{solver:?}: {u}");
            // With the wheel straight it steers into the curve (left, +).
            let straight_wheel = LateralState { steer: 0.0, ..x0 };
            assert!(steering_rate(&straight_wheel, &steps, &c).unwrap() > 0.0);
        }
    }

    #[test]
    fn chord_equilibrium_is_half_the_step_turn_inwards() {
        // With the chord term, e = 0, ψ = v κ dt/2, δ = δ_ff is an
        // equilibrium of the one-step model: e_{k+1} = e_k + v dt ψ − v²κdt²/2 = e_k.
        let (v, kappa) = (25.0, 0.01);
        let c = config(LateralSolver::OneStep);
        let steps = lookahead_steps(&[v; 10], &[kappa; 10], L, &c);
        let x0 = LateralState {
            lateral_error: 0.0,
            heading_error: v * kappa * 0.1 / 2.0,
            steer: (L * kappa).atan(),
        };
        let m = LiftedModel::lift(&steps);
        let x_n = m.a * x0.to_vector() + m.g;
        assert!((x_n - x0.to_vector()).norm() < 1e-12);
    }

    #[test]
    fn one_step_command_matches_the_closed_form() {
        // Straight road, ego 0.5 m left: u = −B̄ᵀQ e / (B̄ᵀQB̄ + R).
        let c = config(LateralSolver::OneStep);
        let steps = lookahead_steps(&[10.0; 10], &[0.0; 10], L, &c);
        let x0 = LateralState {
            lateral_error: 0.5,
            heading_error: 0.0,
            steer: 0.0,
        };
        let m = LiftedModel::lift(&steps);
        let q = Matrix3::from_diagonal(&Vector3::new(1.0, 10.0, 0.0));
        let e = m.a * x0.to_vector() + m.g;
        let expected = -(m.b.transpose() * q * e)[0] / ((m.b.transpose() * q * m.b)[0] + 1.0);
        let u = steering_rate(&x0, &steps, &c).unwrap();
        assert!((u - expected).abs() < 1e-14);
        assert!(u < 0.0, "steers right, back towards the path");
    }
}
