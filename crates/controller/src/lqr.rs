//! Generic discrete-time linear–quadratic regulators.
//!
//! All solvers work on a linear (possibly affine) model
//!
//! ```text
//! x_{k+1} = A x_k + B u_k (+ g)
//! ```
//!
//! with a state cost `xᵀ Q x` (Q ⪰ 0) and an input cost `uᵀ R u` (R ≻ 0).
//! Three forms are provided:
//!
//! * [`one_step_input`]: the single-stage problem nuPlan's tracker solves on a
//!   *lifted* model (the whole lookahead collapsed into one transition under a
//!   constant input): `min (x₁ − x_ref)ᵀ Q (x₁ − x_ref) + uᵀ R u`, solved in
//!   closed form as `u* = −(BᵀQB + R)⁻¹ BᵀQ (A x₀ + g − x_ref)`;
//! * [`riccati_step`] and [`finite_horizon_gains`]: the backward Riccati
//!   recursion of a finite-horizon, possibly time-varying problem;
//! * [`solve_dare`]: the infinite-horizon gain, by iterating the recursion
//!   to the fixed point of the discrete algebraic Riccati equation.
//!
//! The single-stage problem is the Riccati recursion with one stage and
//! terminal weight `P₁ = Q`; the tests check that identity.

use nalgebra::{SMatrix, SVector};

/// Why an LQR problem could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LqrError {
    /// `R + Bᵀ P B` is not positive definite (R must be ≻ 0).
    #[error("R + Bᵀ P B is not positive definite; the input weight R must be positive definite")]
    NotPositiveDefinite,
    /// An input matrix or an intermediate result holds NaN or infinity.
    #[error("non-finite value in the LQR data or solution")]
    NotFinite,
    /// The Riccati iteration did not reach the tolerance.
    #[error(
        "Riccati iteration did not converge in {iterations} iterations (last change {change:e})"
    )]
    NoConvergence {
        /// Iterations performed.
        iterations: usize,
        /// Max-abs change of P in the last iteration.
        change: f64,
    },
}

/// The result of one backward Riccati step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RiccatiStep<const N: usize, const M: usize> {
    /// Feedback gain `K_k`; the optimal input is `u_k = −K_k x_k`.
    pub gain: SMatrix<f64, M, N>,
    /// Cost-to-go matrix `P_k`; the optimal cost from `x_k` is `x_kᵀ P_k x_k`.
    pub cost_to_go: SMatrix<f64, N, N>,
}

/// Solves `(R + Bᵀ P B) X = rhs` by Cholesky, the matrix being symmetric
/// positive definite whenever R ≻ 0 and P ⪰ 0.
fn solve_spd<const N: usize, const M: usize, const C: usize>(
    b: &SMatrix<f64, N, M>,
    p: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    rhs: &SMatrix<f64, M, C>,
) -> Result<SMatrix<f64, M, C>, LqrError> {
    let s = r + b.transpose() * p * b;
    if !s.iter().all(|v| v.is_finite()) || !rhs.iter().all(|v| v.is_finite()) {
        return Err(LqrError::NotFinite);
    }
    let chol = s.cholesky().ok_or(LqrError::NotPositiveDefinite)?;
    let x = chol.solve(rhs);
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(LqrError::NotFinite)
    }
}

/// The optimal input of the single-stage problem, given the *free* error
/// `e = A x₀ + g − x_ref` (the error the model predicts with `u = 0`).
///
/// ```text
/// J(u) = (e + B u)ᵀ Q (e + B u) + uᵀ R u
/// ∂J/∂u = 0  ⇒  u* = −(BᵀQB + R)⁻¹ BᵀQ e
/// ```
///
/// Taking `e` rather than `A`, `x₀`, `g`, `x_ref` lets callers wrap angular
/// components of the error before solving, as nuPlan does.
pub fn one_step_input_from_error<const N: usize, const M: usize>(
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    free_error: &SVector<f64, N>,
) -> Result<SVector<f64, M>, LqrError> {
    let rhs = b.transpose() * q * free_error;
    Ok(-solve_spd(b, q, r, &rhs)?)
}

/// The optimal input of the single-stage affine problem
/// `min (x₁ − x_ref)ᵀ Q (x₁ − x_ref) + uᵀ R u` with `x₁ = A x₀ + B u + g`:
/// `u* = −(BᵀQB + R)⁻¹ BᵀQ (A x₀ + g − x_ref)`.
pub fn one_step_input<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    g: &SVector<f64, N>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    x0: &SVector<f64, N>,
    x_ref: &SVector<f64, N>,
) -> Result<SVector<f64, M>, LqrError> {
    one_step_input_from_error(b, q, r, &(a * x0 + g - x_ref))
}

/// One backward step of the Riccati recursion, from `P_{k+1}` to `P_k`:
///
/// ```text
/// K_k = (R + Bᵀ P_{k+1} B)⁻¹ Bᵀ P_{k+1} A
/// P_k = Q + Aᵀ P_{k+1} (A − B K_k)
/// ```
///
/// `P_k` is symmetrised to keep rounding from breaking symmetry.
pub fn riccati_step<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    p_next: &SMatrix<f64, N, N>,
) -> Result<RiccatiStep<N, M>, LqrError> {
    if !a.iter().chain(q.iter()).all(|v| v.is_finite()) {
        return Err(LqrError::NotFinite);
    }
    let rhs = b.transpose() * p_next * a;
    let gain = solve_spd(b, p_next, r, &rhs)?;
    let p = q + a.transpose() * p_next * (a - b * gain);
    let cost_to_go = (p + p.transpose()) * 0.5;
    Ok(RiccatiStep { gain, cost_to_go })
}

/// Gains `K_0 … K_{T−1}` of the finite-horizon problem
///
/// ```text
/// min  x_Tᵀ Q_f x_T + Σ_{k<T} (x_kᵀ Q x_k + u_kᵀ R u_k)
/// s.t. x_{k+1} = A_k x_k + B_k u_k,   k = 0 … T−1
/// ```
///
/// `models[k] = (A_k, B_k)`; the recursion starts from `P_T = Q_f` and runs
/// backwards. An empty `models` gives no gains.
pub fn finite_horizon_gains<const N: usize, const M: usize>(
    models: &[(SMatrix<f64, N, N>, SMatrix<f64, N, M>)],
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    q_terminal: &SMatrix<f64, N, N>,
) -> Result<Vec<SMatrix<f64, M, N>>, LqrError> {
    let mut gains = vec![SMatrix::<f64, M, N>::zeros(); models.len()];
    let mut p = *q_terminal;
    for (k, (a, b)) in models.iter().enumerate().rev() {
        let step = riccati_step(a, b, q, r, &p)?;
        gains[k] = step.gain;
        p = step.cost_to_go;
    }
    Ok(gains)
}

/// The infinite-horizon LQR of a time-invariant model: iterates
/// [`riccati_step`] from `P = Q` until `max |P_{i+1} − P_i| ≤ tol`, i.e. to the
/// stabilising solution of the discrete algebraic Riccati equation
///
/// ```text
/// P = Q + Aᵀ P A − Aᵀ P B (R + Bᵀ P B)⁻¹ Bᵀ P A.
/// ```
pub fn solve_dare<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    tol: f64,
    max_iterations: usize,
) -> Result<RiccatiStep<N, M>, LqrError> {
    let mut p = *q;
    let mut change = f64::INFINITY;
    for _ in 0..max_iterations {
        let step = riccati_step(a, b, q, r, &p)?;
        change = (step.cost_to_go - p).abs().max();
        p = step.cost_to_go;
        if change <= tol {
            return Ok(step);
        }
    }
    Err(LqrError::NoConvergence {
        iterations: max_iterations,
        change,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Matrix2, Vector1, Vector2};

    const GOLDEN: f64 = 1.618_033_988_749_895;

    #[test]
    fn scalar_dare_is_the_golden_ratio() {
        // A = B = Q = R = 1: P = 1 + P − P²/(1 + P) ⇒ P² − P − 1 = 0 ⇒ P = φ,
        // K = P/(1 + P) = φ/φ² = 1/φ.
        let one = Matrix1::new(1.0);
        let s = solve_dare(&one, &one, &one, &one, 1e-14, 200).unwrap();
        assert!((s.cost_to_go[0] - GOLDEN).abs() < 1e-12);
        assert!((s.gain[0] - 1.0 / GOLDEN).abs() < 1e-12);
    }

    #[test]
    fn scalar_dare_with_general_coefficients() {
        // A = 2 (unstable), B = 1, Q = 1, R = 1:
        // P = 1 + 4P − 4P²/(1 + P) ⇒ P² − 4P − 1 = 0 ⇒ P = 2 + √5,
        // K = 2P/(1 + P); the closed loop A − BK = 2/(1 + P) is stable.
        let s = solve_dare(
            &Matrix1::new(2.0),
            &Matrix1::new(1.0),
            &Matrix1::new(1.0),
            &Matrix1::new(1.0),
            1e-13,
            500,
        )
        .unwrap();
        let p = 2.0 + 5f64.sqrt();
        assert!((s.cost_to_go[0] - p).abs() < 1e-10);
        assert!((s.gain[0] - 2.0 * p / (1.0 + p)).abs() < 1e-10);
        assert!((2.0 - s.gain[0]).abs() < 1.0);
    }

    #[test]
    fn finite_horizon_recursion_follows_fibonacci_ratios() {
        // With A = B = Q = R = Q_f = 1 the recursion P ← 1 + P − P²/(1 + P)
        // = (1 + 2P)/(1 + P) runs 1, 3/2, 8/5, 21/13, 55/34, and the gain is
        // K = P_{k+1}/(1 + P_{k+1}): 1/2, 3/5, 8/13, 21/34 from the end.
        let one = Matrix1::new(1.0);
        let models = vec![(one, one); 4];
        let gains = finite_horizon_gains(&models, &one, &one, &one).unwrap();
        let expected = [21.0 / 34.0, 8.0 / 13.0, 3.0 / 5.0, 1.0 / 2.0];
        for (k, e) in gains.iter().zip(expected) {
            assert!((k[0] - e).abs() < 1e-14, "{} vs {e}", k[0]);
        }
    }

    #[test]
    fn one_step_scalar_closed_form() {
        // nuPlan's longitudinal problem: v₁ = v₀ + T a, T = 10·0.1 s = 1 s,
        // Q = 10, R = 1: a* = T Q (v_ref − v₀)/(T² Q + R) = 10/11 (v_ref − v₀).
        let u = one_step_input(
            &Matrix1::new(1.0),
            &Matrix1::new(1.0),
            &Vector1::new(0.0),
            &Matrix1::new(10.0),
            &Matrix1::new(1.0),
            &Vector1::new(10.0),
            &Vector1::new(12.0),
        )
        .unwrap();
        assert!((u[0] - 20.0 / 11.0).abs() < 1e-14);
    }

    #[test]
    fn one_step_equals_a_single_riccati_stage_with_terminal_weight_q() {
        let a = Matrix2::new(1.0, 0.3, 0.0, 0.9);
        let b = nalgebra::Matrix2x1::new(0.05, 0.2);
        let q = Matrix2::new(2.0, 0.0, 0.0, 5.0);
        let r = Matrix1::new(0.7);
        let x0 = Vector2::new(0.4, -1.3);
        let u = one_step_input(&a, &b, &Vector2::zeros(), &q, &r, &x0, &Vector2::zeros()).unwrap();
        let gains = finite_horizon_gains(&[(a, b)], &Matrix2::zeros(), &r, &q).unwrap();
        assert!((u[0] + (gains[0] * x0)[0]).abs() < 1e-14);
    }

    #[test]
    fn rejects_singular_or_non_finite_problems() {
        let one = Matrix1::new(1.0);
        let zero = Matrix1::new(0.0);
        // R = 0 and B = 0 make R + BᵀPB singular.
        assert_eq!(
            riccati_step(&one, &zero, &one, &zero, &one),
            Err(LqrError::NotPositiveDefinite)
        );
        assert_eq!(
            riccati_step(&Matrix1::new(f64::NAN), &one, &one, &one, &one),
            Err(LqrError::NotFinite)
        );
        assert_eq!(
            one_step_input_from_error(&one, &one, &one, &Vector1::new(f64::INFINITY)),
            Err(LqrError::NotFinite)
        );
        // An uncontrollable unstable mode has no finite DARE solution.
        assert!(matches!(
            solve_dare(&Matrix1::new(2.0), &zero, &one, &one, 1e-12, 50),
            Err(LqrError::NoConvergence { .. }) | Err(LqrError::NotFinite)
        ));
    }
}
