//! Savitzky–Golay smoothing and differentiation, matching
//! `scipy.signal.savgol_filter(y, window, poly, deriv, delta)` in its default
//! `mode="interp"`, which nuPlan's comfort metrics use.
//!
//! Each output sample is the `deriv`-th derivative of the degree-`poly`
//! least-squares polynomial through a window of `window` samples:
//!
//! - interior samples use the window centred on them; for an *even* window
//!   scipy's window is `[i − w/2 + 1, i + w/2]` and the polynomial is
//!   evaluated at its centre, half a sample *after* `i` (a scipy quirk that
//!   nuPlan inherits with its window of 8, reproduced here);
//! - the first and last `w/2` samples use the polynomial through the first
//!   or last `w` samples, evaluated at the sample itself.
//!
//! As nuPlan does, a window longer than the signal is shortened to its
//! length; the degree is then lowered to fit, and a derivative above the
//! degree is zero.

use nalgebra::{DMatrix, DVector};
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

/// Applies the filter to `y`, sampled every `delta` seconds.
pub fn savgol(y: &[f64], window: usize, poly: usize, deriv: usize, delta: f64) -> Vec<f64> {
    let n = y.len();
    if n == 0 {
        return Vec::new();
    }
    let w = window.clamp(1, n);
    let p = poly.min(w - 1);
    if deriv > p || delta <= 0.0 {
        return vec![0.0; n];
    }
    let half = w / 2;
    let scale = factorial(deriv) / delta.powi(deriv as i32);
    // The fit is linear in the samples, so each output is a dot product of
    // a window with weights that depend only on where in the window the
    // polynomial is evaluated: at sample t0 = 0..w near the ends, or at the
    // interior point. Each set is solved once per call, when first needed.
    let interior = if w % 2 == 1 {
        half as f64
    } else {
        half as f64 - 0.5
    };
    let mut edge: Vec<Option<Rc<[f64]>>> = vec![None; w];
    let mut centre: Option<Rc<[f64]>> = None;
    (0..n)
        .map(|i| {
            // (first sample of the window, position of the evaluation point)
            let (start, at) = if i < half {
                (0, Some(i))
            } else if i >= n - half {
                (n - w, Some(i - (n - w)))
            } else if w % 2 == 1 {
                (i - half, None)
            } else {
                (i + 1 - half, None)
            };
            let weights = match at {
                Some(t0) => edge[t0].get_or_insert_with(|| cached_weights(w, t0 as f64, p, deriv)),
                None => centre.get_or_insert_with(|| cached_weights(w, interior, p, deriv)),
            };
            let c: f64 = weights
                .iter()
                .zip(&y[start..start + w])
                .map(|(c, y)| c * y)
                .sum();
            c * scale
        })
        .collect()
}

/// [`weights`], remembered per thread: the filters in use are a handful
/// of fixed (window, degree, derivative) triples.
fn cached_weights(w: usize, t0: f64, p: usize, deriv: usize) -> Rc<[f64]> {
    type Key = (usize, u64, usize, usize);
    thread_local! {
        static CACHE: RefCell<HashMap<Key, Rc<[f64]>>> = RefCell::new(HashMap::new());
    }
    CACHE.with(|cache| {
        cache
            .borrow_mut()
            .entry((w, t0.to_bits(), p, deriv))
            .or_insert_with(|| weights(w, t0, p, deriv).into())
            .clone()
    })
}

/// The weights `c` with `c · y` = the coefficient of `t^deriv` of the
/// least-squares polynomial of degree `p` through `y` at `t = 0, 1, ...,
/// w − 1`, with `t` measured from `t0`: row `deriv` of `(AᵀA)⁻¹Aᵀ`, where
/// `A[j][k] = (j − t0)^k`. All zero if `AᵀA` is singular (it is not when
/// the window holds more points than the degree).
fn weights(w: usize, t0: f64, p: usize, deriv: usize) -> Vec<f64> {
    let a = DMatrix::from_fn(w, p + 1, |j, k| (j as f64 - t0).powi(k as i32));
    let ata = a.transpose() * &a;
    let Some(ch) = ata.cholesky() else {
        return vec![0.0; w];
    };
    let mut e = DVector::zeros(p + 1);
    e[deriv] = 1.0;
    // (AᵀA) is symmetric, so row `deriv` of (AᵀA)⁻¹Aᵀ is (A (AᵀA)⁻¹ e)ᵀ.
    (a * ch.solve(&e)).iter().copied().collect()
}

fn factorial(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

/// Unwraps headings so successive values differ by at most π, as nuPlan's
/// `phase_unwrap` does before differentiating them.
pub fn unwrap_angles(headings: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(headings.len());
    for (k, &h) in headings.iter().enumerate() {
        if k == 0 {
            out.push(h);
        } else {
            let prev = out[k - 1];
            out.push(prev + crate::geometry::wrap_angle(h - headings[k - 1]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64], tol: f64) {
        assert_eq!(a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() < tol, "index {i}: {x} vs {y}");
        }
    }

    #[test]
    fn even_window_smoothing_of_a_step_matches_scipy() {
        // scipy.signal.savgol_filter(step, 8, 2) with the step at index 10 of
        // 20; the interior weights are savgol_coeffs(8, 2) =
        // [-3, 3, 7, 9, 9, 7, 3, -3] / 32.
        let mut y = vec![0.0; 20];
        for v in &mut y[10..] {
            *v = 1.0;
        }
        let expected = [
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.09375, 0.0, 0.21875, 0.5, 0.78125, 1.0, 1.09375, 1.0,
            1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
        ];
        close(&savgol(&y, 8, 2, 0, 0.1), &expected, 1e-12);
    }

    #[test]
    fn even_window_evaluates_half_a_sample_late_in_the_interior() {
        // For y = k², scipy returns (k + 0.5)² in the interior and the exact
        // values at the edges, where the quadratic fits the data exactly.
        let y: Vec<f64> = (0..20).map(|k| (k * k) as f64).collect();
        let s = savgol(&y, 8, 2, 0, 1.0);
        for (k, v) in s.iter().enumerate() {
            let expected = if (4..16).contains(&k) {
                (k as f64 + 0.5).powi(2)
            } else {
                (k * k) as f64
            };
            assert!((v - expected).abs() < 1e-9, "k = {k}: {v} vs {expected}");
        }
    }

    #[test]
    fn odd_window_derivative_uses_the_textbook_weights() {
        // Window 15, degree 2, first derivative: weights k / 280 for
        // k = -7..7 (sum of k² is 280), divided by the step.
        let y: Vec<f64> = (0..30).map(|k| ((k as f64) * 0.37).sin()).collect();
        let d = savgol(&y, 15, 2, 1, 0.1);
        for (i, v) in d.iter().enumerate().take(23).skip(7) {
            let expected: f64 = (-7i32..=7)
                .map(|k| k as f64 * y[(i as i32 + k) as usize])
                .sum::<f64>()
                / 280.0
                / 0.1;
            assert!((v - expected).abs() < 1e-9, "i = {i}");
        }
        // Window 5, degree 2: weights [-2, -1, 0, 1, 2] / 10.
        let d5 = savgol(&y, 5, 2, 1, 0.1);
        let i = 12;
        let expected = (-2.0 * y[10] - y[11] + y[13] + 2.0 * y[14]) / 10.0 / 0.1;
        assert!((d5[i] - expected).abs() < 1e-9);
    }

    #[test]
    fn polynomials_of_the_filter_degree_are_reproduced_exactly() {
        // y = 3 t³ - t sampled at 0.1 s; degree 3, window 5: the second
        // derivative is exact everywhere, edges included: 18 t.
        let dt = 0.1;
        let y: Vec<f64> = (0..12)
            .map(|k| {
                let t = k as f64 * dt;
                3.0 * t * t * t - t
            })
            .collect();
        let d2 = savgol(&y, 5, 3, 2, dt);
        for (k, v) in d2.iter().enumerate() {
            assert!((v - 18.0 * k as f64 * dt).abs() < 1e-8, "k = {k}: {v}");
        }
    }

    #[test]
    fn short_signals_shrink_the_window_and_the_degree() {
        assert!(savgol(&[], 15, 2, 1, 0.1).is_empty());
        assert_eq!(savgol(&[4.0], 15, 2, 1, 0.1), vec![0.0]);
        // Two samples: a line through them, slope 10 per second.
        close(&savgol(&[1.0, 2.0], 15, 2, 1, 0.1), &[10.0, 10.0], 1e-9);
        close(&savgol(&[1.0, 2.0], 8, 2, 0, 0.1), &[1.0, 2.0], 1e-12);
    }

    #[test]
    fn unwrapping_removes_two_pi_jumps() {
        let h = [3.0, -3.0, -2.9];
        let u = unwrap_angles(&h);
        assert!((u[1] - (2.0 * std::f64::consts::PI - 3.0)).abs() < 1e-12);
        assert!((u[2] - u[1] - 0.1).abs() < 1e-12);
    }
}
