//! Planar geometry shared by the whole system: points, poses, oriented boxes.
//!
//! Everything is in a right-handed world frame, metres and radians, with the
//! heading measured counter-clockwise from the +x axis.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// A point or vector in the world frame (m).
pub type Vec2 = Vector2<f64>;

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// A 2-D pose: position plus heading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading (rad), counter-clockwise from +x.
    pub heading: f64,
}

impl Pose {
    /// Builds a pose.
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Self { x, y, heading }
    }
    /// The position as a vector.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }
    /// Unit vector along the heading.
    pub fn forward(&self) -> Vec2 {
        Vec2::new(self.heading.cos(), self.heading.sin())
    }
    /// Unit vector to the left of the heading.
    pub fn left(&self) -> Vec2 {
        Vec2::new(-self.heading.sin(), self.heading.cos())
    }
    /// The pose moved by `ds` along its heading.
    pub fn advanced(&self, ds: f64) -> Pose {
        let p = self.position() + self.forward() * ds;
        Pose::new(p.x, p.y, self.heading)
    }
}

/// An oriented rectangle: centre, heading, length (along heading) and width.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrientedBox {
    /// Centre pose of the box.
    pub center: Pose,
    /// Extent along the heading (m).
    pub length: f64,
    /// Extent across the heading (m).
    pub width: f64,
}

impl OrientedBox {
    /// Builds a box from its centre pose and size.
    pub fn new(center: Pose, length: f64, width: f64) -> Self {
        Self {
            center,
            length,
            width,
        }
    }

    /// The four corners, counter-clockwise from front-left:
    /// front-left, rear-left, rear-right, front-right.
    pub fn corners(&self) -> [Vec2; 4] {
        let c = self.center.position();
        let f = self.center.forward() * (self.length / 2.0);
        let l = self.center.left() * (self.width / 2.0);
        [c + f + l, c - f + l, c - f - l, c + f - l]
    }
}

/// A simple polygon given by its vertices in order (either winding).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Polygon {
    /// Vertices, not repeating the first at the end.
    pub points: Vec<Vec2>,
}

impl Polygon {
    /// Whether `p` lies inside or on the boundary (even–odd rule).
    pub fn contains(&self, p: Vec2) -> bool {
        self.contains_over(p, 0..self.points.len())
    }

    /// [`Polygon::contains`] over a subset of the edges: those that can
    /// cross the horizontal through `p` or pass within the boundary
    /// tolerance of it must all be listed. Edge `i` joins vertex `i` and its
    /// predecessor. Parity and "on an edge" do not depend on edge order.
    fn contains_over(&self, p: Vec2, edges: impl Iterator<Item = usize>) -> bool {
        let n = self.points.len();
        if n < 3 {
            return false;
        }
        let mut inside = false;
        let mut on_boundary = false;
        for i in edges {
            let (a, b) = (self.points[i], self.points[(i + n - 1) % n]);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if p.x < x {
                    inside = !inside;
                }
            }
            // Only edges whose bounds, padded well beyond the 1e-9
            // tolerance, hold `p` can pass within 1e-9 of it.
            if !on_boundary
                && p.x >= a.x.min(b.x) - BOUNDARY_PAD
                && p.x <= a.x.max(b.x) + BOUNDARY_PAD
                && p.y >= a.y.min(b.y) - BOUNDARY_PAD
                && p.y <= a.y.max(b.y) + BOUNDARY_PAD
            {
                on_boundary = segment_distance(p, a, b) < 1e-9;
            }
        }
        inside || on_boundary
    }

    /// Distance from `p` to the polygon's boundary.
    pub fn distance_to_boundary(&self, p: Vec2) -> f64 {
        let n = self.points.len();
        (0..n)
            .map(|i| segment_distance(p, self.points[i], self.points[(i + 1) % n]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Signed distance outside the polygon: 0 inside, else the distance to
    /// the boundary.
    pub fn distance_outside(&self, p: Vec2) -> f64 {
        if self.contains(p) {
            0.0
        } else {
            self.distance_to_boundary(p)
        }
    }

    /// Axis-aligned bounds `(min, max)`.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for p in &self.points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }
}

/// Padding of edge bounds in the polygon tests, far above the 1e-9
/// on-boundary tolerance and the rounding of the tests themselves.
const BOUNDARY_PAD: f64 = 1e-6;

/// A polygon with its edges bucketed into horizontal bands, so a point test
/// looks only at the edges spanning the point's height instead of all of
/// them. Answers exactly as [`Polygon::contains`]: every edge that can
/// change the answer spans the query height (padded), and such edges are
/// all in the query's band.
#[derive(Debug, Clone, PartialEq)]
pub struct BandedPolygon {
    polygon: Polygon,
    /// Lower edge of band 0 and the band height (m).
    y0: f64,
    dy: f64,
    /// Edge indices per band, ascending.
    bands: Vec<Vec<u32>>,
}

impl BandedPolygon {
    /// Buckets `polygon`'s edges, about four edges' height per band.
    pub fn new(polygon: Polygon) -> Self {
        let n = polygon.points.len();
        let (lo, hi) = polygon.bounds();
        let count = (n / 4).clamp(1, 4096);
        let y0 = lo.y - BOUNDARY_PAD;
        let dy = ((hi.y + BOUNDARY_PAD - y0) / count as f64).max(f64::MIN_POSITIVE);
        let mut bands = vec![Vec::new(); count];
        for i in 0..n {
            let (a, b) = (polygon.points[i], polygon.points[(i + n - 1) % n]);
            let first = band_of(a.y.min(b.y) - BOUNDARY_PAD, y0, dy, count);
            let last = band_of(a.y.max(b.y) + BOUNDARY_PAD, y0, dy, count);
            for band in &mut bands[first..=last] {
                band.push(i as u32);
            }
        }
        Self {
            polygon,
            y0,
            dy,
            bands,
        }
    }

    /// The polygon.
    pub fn polygon(&self) -> &Polygon {
        &self.polygon
    }

    /// Whether `p` lies inside or on the boundary; equals
    /// [`Polygon::contains`].
    pub fn contains(&self, p: Vec2) -> bool {
        if self.bands.is_empty() || !p.y.is_finite() {
            return self.polygon.contains(p);
        }
        let band = band_of(p.y, self.y0, self.dy, self.bands.len());
        self.polygon
            .contains_over(p, self.bands[band].iter().map(|&i| i as usize))
    }
}

/// Band holding height `y`, clamped to the bands (monotone in `y`).
fn band_of(y: f64, y0: f64, dy: f64, count: usize) -> usize {
    (((y - y0) / dy).floor().max(0.0) as usize).min(count - 1)
}

/// Distance from `p` to the segment `a`–`b`.
pub fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    #[test]
    fn box_corners_of_rotated_box() {
        let b = OrientedBox::new(Pose::new(1.0, 2.0, std::f64::consts::FRAC_PI_2), 4.0, 2.0);
        let c = b.corners();
        // Facing +y: front-left is at (1-1, 2+2).
        assert!((c[0] - Vec2::new(0.0, 4.0)).norm() < 1e-12);
        assert!((c[2] - Vec2::new(2.0, 0.0)).norm() < 1e-12);
    }

    /// A wavy ring: a closed polygon with many edges at all slopes, some
    /// horizontal.
    fn ring(n: usize, wobble: f64) -> Polygon {
        Polygon {
            points: (0..n)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / n as f64;
                    let r = 50.0 + wobble * (7.0 * t).sin();
                    let y = (r * t.sin() * 4.0).round() / 4.0;
                    Vec2::new(r * t.cos(), y)
                })
                .collect(),
        }
    }

    #[test]
    fn banded_polygon_agrees_on_vertices_edges_and_outside() {
        let poly = ring(300, 6.0);
        let banded = BandedPolygon::new(poly.clone());
        let pts = &poly.points;
        for (k, a) in pts.iter().enumerate() {
            let b = pts[(k + 1) % pts.len()];
            for p in [
                *a,
                (a + b) / 2.0,
                a + Vec2::new(0.0, 1e-3),
                Vec2::new(a.x, 200.0),
            ] {
                assert_eq!(banded.contains(p), poly.contains(p), "{p:?}");
            }
            assert!(banded.contains(*a) && banded.contains((a + b) / 2.0));
        }
        assert!(banded.contains(Vec2::new(0.0, 0.0)) == poly.contains(Vec2::new(0.0, 0.0)));
        assert!(!banded.contains(Vec2::new(0.0, -80.0)));
        assert!(!banded.contains(Vec2::new(f64::NAN, 0.0)));
    }

    proptest::proptest! {
        #[test]
        fn banded_polygon_equals_the_full_edge_scan(
            n in 3usize..400,
            wobble in 0.0f64..20.0,
            x in -80.0f64..80.0,
            y in -80.0f64..80.0,
        ) {
            let poly = ring(n, wobble);
            let p = Vec2::new(x, y);
            proptest::prop_assert_eq!(BandedPolygon::new(poly.clone()).contains(p), poly.contains(p));
        }
    }

    #[test]
    fn polygon_contains_and_distance() {
        let sq = Polygon {
            points: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(2.0, 0.0),
                Vec2::new(2.0, 2.0),
                Vec2::new(0.0, 2.0),
            ],
        };
        assert!(sq.contains(Vec2::new(1.0, 1.0)));
        assert!(sq.contains(Vec2::new(2.0, 1.0)));
        assert!(!sq.contains(Vec2::new(3.0, 1.0)));
        assert!((sq.distance_outside(Vec2::new(3.0, 1.0)) - 1.0).abs() < 1e-12);
        assert_eq!(sq.distance_outside(Vec2::new(0.5, 0.5)), 0.0);
    }
}
