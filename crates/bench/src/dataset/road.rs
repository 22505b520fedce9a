//! Road shapes for the scenario generator: the curvature of the road's
//! reference line (the rightmost lane's centerline) as a piecewise-linear
//! function of arc length, so curves enter and leave along clothoids, and
//! the reference polyline built from it.
//!
//! The traffic model ([`super::traffic`]) reads curvature from this profile
//! with plain arithmetic; only the polyline construction uses trigonometry.

use point_sim::Vec2;
use point_sim::polyline::Polyline;

/// Largest chord-to-arc deviation (sagitta) allowed when sampling a curved
/// reference line into a polyline (m).
pub const MAX_SAGITTA: f64 = 0.02;

/// Rounds to 3 decimals (mm), mapping `-0.0` to `0.0`, as every stored
/// float of the dataset is.
pub fn round3(x: f64) -> f64 {
    let r = (x * 1000.0).round() / 1000.0;
    if r == 0.0 { 0.0 } else { r }
}

/// Signed curvature (1/m, positive turning left) along the reference line,
/// linear between knots `(s, κ)` and constant beyond the last knot; zero
/// everywhere when there are no knots (a straight road).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CurvatureProfile {
    knots: Vec<(f64, f64)>,
}

impl CurvatureProfile {
    /// A straight road.
    pub fn straight() -> Self {
        Self { knots: Vec::new() }
    }

    /// A profile through `knots`, which must have strictly increasing `s`
    /// starting at 0 (knots that violate it are dropped).
    pub fn new(knots: Vec<(f64, f64)>) -> Self {
        let mut clean: Vec<(f64, f64)> = Vec::with_capacity(knots.len());
        for (s, k) in knots {
            if clean.last().is_none_or(|&(ps, _)| s > ps) && s.is_finite() && k.is_finite() {
                clean.push((s, k));
            }
        }
        Self { knots: clean }
    }

    /// The knots `(s, κ)`.
    pub fn knots(&self) -> &[(f64, f64)] {
        &self.knots
    }

    /// Whether the road is straight (zero curvature everywhere).
    pub fn is_straight(&self) -> bool {
        self.knots.iter().all(|&(_, k)| k == 0.0)
    }

    /// Curvature at arc length `s`.
    pub fn kappa_at(&self, s: f64) -> f64 {
        let k = &self.knots;
        if k.is_empty() || s <= k[0].0 {
            return k.first().map_or(0.0, |p| p.1);
        }
        // Index of the first knot beyond s.
        let i = k.partition_point(|&(ks, _)| ks <= s);
        if i >= k.len() {
            return k[k.len() - 1].1;
        }
        let (s0, k0) = k[i - 1];
        let (s1, k1) = k[i];
        k0 + (k1 - k0) * (s - s0) / (s1 - s0)
    }

    /// The largest absolute curvature (1/m).
    pub fn max_abs(&self) -> f64 {
        self.knots.iter().fold(0.0, |m, &(_, k)| m.max(k.abs()))
    }

    /// The smallest radius of the road (m); infinite when straight.
    pub fn min_radius(&self) -> f64 {
        let k = self.max_abs();
        if k > 0.0 { 1.0 / k } else { f64::INFINITY }
    }

    /// The reference line from the origin heading along +x, `length` m
    /// long, with vertices rounded to mm. Straight roads get two vertices;
    /// curved ones a vertex spacing that keeps the sagitta under
    /// [`MAX_SAGITTA`] (4–25 m).
    pub fn reference(&self, length: f64) -> Polyline {
        let straight = || {
            Polyline::straight(Vec2::new(0.0, 0.0), Vec2::new(round3(length), 0.0))
                .expect("a positive length gives a valid line")
        };
        if self.is_straight() || length <= 0.0 {
            return straight();
        }
        let kmax = self.max_abs();
        let spacing = (8.0 * MAX_SAGITTA / kmax).sqrt().clamp(4.0, 25.0).floor();
        // Integrate heading and position with 0.5 m steps (midpoint rule).
        let h = 0.5;
        let sub = (spacing / h).round() as usize;
        let n_steps = (length / h).ceil() as usize;
        let (mut x, mut y, mut theta) = (0.0f64, 0.0f64, 0.0f64);
        let mut pts = vec![Vec2::new(0.0, 0.0)];
        for k in 0..n_steps {
            let s0 = k as f64 * h;
            let step = h.min(length - s0);
            let k0 = self.kappa_at(s0);
            let k1 = self.kappa_at(s0 + step);
            let mid = theta + 0.5 * step * (0.75 * k0 + 0.25 * k1);
            x += step * mid.cos();
            y += step * mid.sin();
            theta += 0.5 * step * (k0 + k1);
            if (k + 1) % sub == 0 || k + 1 == n_steps {
                pts.push(Vec2::new(round3(x), round3(y)));
            }
        }
        pts.dedup_by(|a, b| (*a - *b).norm() < 1e-6);
        Polyline::new(pts).unwrap_or_else(|_| straight())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_is_to_millimetres() {
        assert_eq!(round3(1.23449), 1.234);
        assert_eq!(round3(-0.0004), 0.0);
        assert_eq!(round3(22.2222), 22.222);
    }

    #[test]
    fn curvature_is_piecewise_linear() {
        let p = CurvatureProfile::new(vec![(0.0, 0.0), (100.0, 0.01), (200.0, 0.01)]);
        assert_eq!(p.kappa_at(-5.0), 0.0);
        assert!((p.kappa_at(50.0) - 0.005).abs() < 1e-15);
        assert_eq!(p.kappa_at(150.0), 0.01);
        assert_eq!(p.kappa_at(500.0), 0.01);
        assert_eq!(p.min_radius(), 100.0);
    }

    #[test]
    fn constant_curvature_gives_a_circle() {
        // κ = 1/200 from the start: the line is a circle of radius 200 m
        // around (0, 200); a quarter circle has length 100π.
        let p = CurvatureProfile::new(vec![(0.0, 0.005), (1.0, 0.005)]);
        let line = p.reference(100.0 * std::f64::consts::PI);
        for q in line.points() {
            let r = (q - Vec2::new(0.0, 200.0)).norm();
            assert!((r - 200.0).abs() < 0.01, "{r}");
        }
        let end = *line.points().last().unwrap();
        assert!((end - Vec2::new(200.0, 200.0)).norm() < 0.05, "{end:?}");
        // Chords shorten the arc by less than the sagitta bound allows.
        assert!((line.length() - 100.0 * std::f64::consts::PI).abs() < 0.05);
    }
}
