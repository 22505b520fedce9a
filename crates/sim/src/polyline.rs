//! Polylines parametrised by arc length: the centerlines of lanes.

use crate::geometry::{Pose, Vec2, wrap_angle};
use serde::{Deserialize, Serialize};

/// A polyline with cumulative arc length at each vertex.
///
/// Headings are per segment; curvature at a vertex is the heading change
/// over the mean length of the adjacent segments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "Vec<[f64; 2]>", try_from = "Vec<[f64; 2]>")]
pub struct Polyline {
    points: Vec<Vec2>,
    /// Arc length at each vertex; `s[0] = 0`.
    s: Vec<f64>,
    /// Axis-aligned bounds of each run of [`CHUNK`] segments: a lower bound
    /// on the distance to any segment of the run, so [`Polyline::project`]
    /// skips runs that cannot hold the closest point. Derived from `points`.
    chunks: Vec<(Vec2, Vec2)>,
}

/// Segments per bounding box in [`Polyline::project`]'s pruning.
const CHUNK: usize = 8;

/// Why a list of points is not a usable polyline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolylineError {
    /// Fewer than two distinct points.
    #[error("needs at least 2 points, got {0}")]
    TooFewPoints(usize),
    /// A coordinate is NaN or infinite.
    #[error("point {0} is not finite")]
    NotFinite(usize),
    /// Two consecutive points coincide.
    #[error("points {0} and {next} coincide", next = .0 + 1)]
    Degenerate(usize),
}

/// The closest point of a polyline to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Arc length of the closest point (m), clamped to `[0, length]`
    /// unless the query lies beyond an end, where it is extrapolated.
    pub s: f64,
    /// Signed lateral offset, positive to the left of the travel direction (m).
    pub d: f64,
    /// Index of the segment that holds the closest point.
    pub segment: usize,
}

impl Polyline {
    /// Builds a polyline from at least two points with no repeated neighbours.
    pub fn new(points: Vec<Vec2>) -> Result<Self, PolylineError> {
        if points.len() < 2 {
            return Err(PolylineError::TooFewPoints(points.len()));
        }
        if let Some(i) = points
            .iter()
            .position(|p| !p.x.is_finite() || !p.y.is_finite())
        {
            return Err(PolylineError::NotFinite(i));
        }
        let mut s = Vec::with_capacity(points.len());
        s.push(0.0);
        for i in 1..points.len() {
            let l = (points[i] - points[i - 1]).norm();
            if l < 1e-9 {
                return Err(PolylineError::Degenerate(i - 1));
            }
            s.push(s[i - 1] + l);
        }
        let chunks = (0..points.len() - 1)
            .step_by(CHUNK)
            .map(|start| {
                let end = (start + CHUNK).min(points.len() - 1);
                let mut lo = points[start];
                let mut hi = lo;
                for p in &points[start + 1..=end] {
                    lo = lo.inf(p);
                    hi = hi.sup(p);
                }
                (lo, hi)
            })
            .collect();
        Ok(Self { points, s, chunks })
    }

    /// A straight line from `a` to `b`.
    pub fn straight(a: Vec2, b: Vec2) -> Result<Self, PolylineError> {
        Self::new(vec![a, b])
    }

    /// The vertices.
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Total arc length (m).
    pub fn length(&self) -> f64 {
        *self.s.last().expect("a polyline has at least 2 points")
    }

    /// Index of the segment holding arc length `s` (clamped).
    fn segment_at(&self, s: f64) -> usize {
        let n = self.points.len() - 1;
        match self.s.binary_search_by(|v| v.total_cmp(&s)) {
            Ok(i) => i.min(n - 1),
            Err(i) => i.saturating_sub(1).min(n - 1),
        }
    }

    fn segment_heading(&self, i: usize) -> f64 {
        let d = self.points[i + 1] - self.points[i];
        d.y.atan2(d.x)
    }

    /// The point at arc length `s`; beyond the ends the end segments are
    /// extended straight.
    pub fn point_at(&self, s: f64) -> Vec2 {
        let i = self.segment_at(s);
        let a = self.points[i];
        let b = self.points[i + 1];
        let t = (s - self.s[i]) / (self.s[i + 1] - self.s[i]);
        a + (b - a) * t
    }

    /// Travel heading at arc length `s`, linearly blended between segment
    /// headings around each interior vertex so it is continuous.
    pub fn heading_at(&self, s: f64) -> f64 {
        let i = self.segment_at(s);
        let h = self.segment_heading(i);
        let seg_len = self.s[i + 1] - self.s[i];
        let local = s - self.s[i];
        // Blend over half of each adjacent segment.
        if local < 0.5 * seg_len && i > 0 {
            let prev = self.segment_heading(i - 1);
            let prev_len = self.s[i] - self.s[i - 1];
            let half = 0.5 * (seg_len.min(prev_len));
            if local < half {
                let t = 0.5 + 0.5 * local / half;
                return wrap_angle(prev + wrap_angle(h - prev) * t);
            }
        }
        if local > 0.5 * seg_len && i + 2 < self.points.len() {
            let next = self.segment_heading(i + 1);
            let next_len = self.s[i + 2] - self.s[i + 1];
            let half = 0.5 * (seg_len.min(next_len));
            let to_end = seg_len - local;
            if to_end < half {
                let t = 0.5 * (1.0 - to_end / half);
                return wrap_angle(h + wrap_angle(next - h) * t);
            }
        }
        h
    }

    /// Signed curvature at arc length `s` (1/m, positive turning left).
    pub fn curvature_at(&self, s: f64) -> f64 {
        let i = self.segment_at(s);
        let seg_len = self.s[i + 1] - self.s[i];
        let local = s - self.s[i];
        // Curvature of the vertex nearest to `s`, spread over the segments it joins.
        let vertex = if local < 0.5 * seg_len { i } else { i + 1 };
        if vertex == 0 || vertex + 1 >= self.points.len() {
            return 0.0;
        }
        let dh = wrap_angle(self.segment_heading(vertex) - self.segment_heading(vertex - 1));
        let l = 0.5 * (self.s[vertex + 1] - self.s[vertex - 1]);
        dh / l
    }

    /// The pose (point and travel heading) at arc length `s`.
    pub fn pose_at(&self, s: f64) -> Pose {
        let p = self.point_at(s);
        Pose::new(p.x, p.y, self.heading_at(s))
    }

    /// The point at arc length `s` and lateral offset `d` (left positive).
    pub fn frenet_to_world(&self, s: f64, d: f64) -> Vec2 {
        let pose = self.pose_at(s);
        pose.position() + pose.left() * d
    }

    /// Projects `p` onto the polyline. Points beyond either end project onto
    /// the extension of the end segment, so `s` can be negative or exceed the
    /// length; that keeps the Frenet map invertible near lane ends.
    ///
    /// The closest segment is the first one (lowest index) at the smallest
    /// distance. Runs of segments whose bounding box lies farther than the
    /// best distance so far are skipped, which never changes the answer.
    pub fn project(&self, p: Vec2) -> Projection {
        let n = self.points.len() - 1;
        // (squared distance, segment, parameter); ties go to the lower index.
        let mut best = (f64::INFINITY, usize::MAX, 0.0f64);
        let consider = |i: usize, best: &mut (f64, usize, f64)| {
            let a = self.points[i];
            let ab = self.points[i + 1] - a;
            let len2 = ab.norm_squared();
            let mut t = (p - a).dot(&ab) / len2;
            if !((i == 0 && t < 0.0) || (i == n - 1 && t > 1.0)) {
                t = t.clamp(0.0, 1.0);
            }
            let q = a + ab * t;
            let dist2 = (p - q).norm_squared();
            if dist2 < best.0 || (dist2 == best.0 && i < best.1) {
                *best = (dist2, i, t);
            }
        };
        // The end segments extrapolate, so box bounds do not hold for them.
        consider(0, &mut best);
        consider(n - 1, &mut best);
        let lower_bound = |(lo, hi): &(Vec2, Vec2)| {
            let dx = (lo.x - p.x).max(p.x - hi.x).max(0.0);
            let dy = (lo.y - p.y).max(p.y - hi.y).max(0.0);
            // Shrunk a little so rounding in `consider` cannot undercut it.
            (dx * dx + dy * dy) * (1.0 - 1e-9)
        };
        // Visit the nearest run first, so the bound prunes most of the rest.
        let nearest = self
            .chunks
            .iter()
            .map(lower_bound)
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(k, _)| k);
        let order =
            std::iter::once(nearest).chain((0..self.chunks.len()).filter(|&k| k != nearest));
        for k in order {
            if lower_bound(&self.chunks[k]) > best.0 {
                continue;
            }
            for i in k * CHUNK..((k + 1) * CHUNK).min(n) {
                consider(i, &mut best);
            }
        }
        if best.1 == usize::MAX {
            // Only for a non-finite query: fall back to the start.
            best = (f64::INFINITY, 0, 0.0);
        }
        let (_, i, t) = best;
        let a = self.points[i];
        let ab = self.points[i + 1] - a;
        let s = self.s[i] + t * ab.norm();
        let q = a + ab * t;
        let cross = ab.x * (p.y - a.y) - ab.y * (p.x - a.x);
        let d = (p - q).norm() * cross.signum();
        Projection { s, d, segment: i }
    }

    /// Resamples the polyline at spacing `ds` (the last point is kept).
    pub fn resampled(&self, ds: f64) -> Polyline {
        let len = self.length();
        let n = (len / ds).ceil().max(1.0) as usize;
        let pts = (0..=n)
            .map(|k| self.point_at(len * k as f64 / n as f64))
            .collect();
        Polyline::new(pts).expect("resampling a valid polyline stays valid")
    }
}

impl From<Polyline> for Vec<[f64; 2]> {
    fn from(p: Polyline) -> Self {
        p.points.iter().map(|v| [v.x, v.y]).collect()
    }
}

impl TryFrom<Vec<[f64; 2]>> for Polyline {
    type Error = PolylineError;
    fn try_from(v: Vec<[f64; 2]>) -> Result<Self, Self::Error> {
        Polyline::new(v.into_iter().map(|[x, y]| Vec2::new(x, y)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arc(radius: f64, angle: f64, n: usize) -> Polyline {
        Polyline::new(
            (0..=n)
                .map(|k| {
                    let t = angle * k as f64 / n as f64;
                    Vec2::new(radius * t.sin(), radius * (1.0 - t.cos()))
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn rejects_bad_point_lists() {
        assert_eq!(
            Polyline::new(vec![Vec2::zeros()]),
            Err(PolylineError::TooFewPoints(1))
        );
        assert_eq!(
            Polyline::new(vec![Vec2::zeros(), Vec2::zeros()]),
            Err(PolylineError::Degenerate(0))
        );
        assert_eq!(
            Polyline::new(vec![Vec2::zeros(), Vec2::new(f64::NAN, 0.0)]),
            Err(PolylineError::NotFinite(1))
        );
    }

    #[test]
    fn straight_line_projection() {
        let l = Polyline::straight(Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0)).unwrap();
        let pr = l.project(Vec2::new(3.0, 2.0));
        assert!((pr.s - 3.0).abs() < 1e-12 && (pr.d - 2.0).abs() < 1e-12);
        let pr = l.project(Vec2::new(12.0, -1.0));
        assert!((pr.s - 12.0).abs() < 1e-12 && (pr.d + 1.0).abs() < 1e-12);
        assert_eq!(l.length(), 10.0);
    }

    #[test]
    fn arc_length_and_curvature_of_a_circle() {
        // Quarter circle of radius 100 m: length ≈ 157.08 m, curvature 0.01.
        let c = arc(100.0, std::f64::consts::FRAC_PI_2, 90);
        assert!((c.length() - 157.08).abs() < 0.05, "{}", c.length());
        assert!((c.curvature_at(80.0) - 0.01).abs() < 1e-4);
        assert!((c.heading_at(c.length() / 2.0) - std::f64::consts::FRAC_PI_4).abs() < 0.01);
    }

    /// The unpruned definition: the first segment at the smallest distance.
    fn project_brute(l: &Polyline, p: Vec2) -> (usize, f64) {
        let pts = l.points();
        let n = pts.len() - 1;
        let mut best = (f64::INFINITY, 0usize);
        for i in 0..n {
            let (a, ab) = (pts[i], pts[i + 1] - pts[i]);
            let mut t = (p - a).dot(&ab) / ab.norm_squared();
            if !((i == 0 && t < 0.0) || (i == n - 1 && t > 1.0)) {
                t = t.clamp(0.0, 1.0);
            }
            let d2 = (p - (a + ab * t)).norm_squared();
            if d2 < best.0 {
                best = (d2, i);
            }
        }
        (best.1, best.0.sqrt())
    }

    #[test]
    fn pruned_projection_on_a_hairpin_picks_the_near_leg() {
        // Out 100 m along y = 0, back along y = 4: a point at y = 1.5 is
        // nearer the outbound leg, one at y = 2.5 the return leg.
        let mut pts: Vec<Vec2> = (0..=100).map(|k| Vec2::new(k as f64, 0.0)).collect();
        pts.extend((0..=100).rev().map(|k| Vec2::new(k as f64, 4.0)));
        pts.remove(101);
        pts.insert(101, Vec2::new(101.0, 2.0));
        let l = Polyline::new(pts).unwrap();
        let near = l.project(Vec2::new(30.5, 1.5));
        assert_eq!(near.segment, 30);
        assert!((near.d - 1.5).abs() < 1e-12 && (near.s - 30.5).abs() < 1e-12);
        let far = l.project(Vec2::new(30.5, 2.5));
        assert!(far.segment > 101, "{far:?}");
        assert!((far.d.abs() - 1.5).abs() < 1e-12);
    }

    proptest::proptest! {
        #[test]
        fn pruned_projection_equals_the_exhaustive_scan(
            radius in 20.0f64..400.0,
            angle in 0.1f64..6.0,
            n in 2usize..200,
            x in -300.0f64..300.0,
            y in -300.0f64..500.0,
        ) {
            let l = arc(radius, angle, n);
            let p = Vec2::new(x, y);
            let pr = l.project(p);
            let (segment, dist) = project_brute(&l, p);
            proptest::prop_assert_eq!(pr.segment, segment);
            proptest::prop_assert_eq!(pr.d.abs(), dist);
        }
    }
}
