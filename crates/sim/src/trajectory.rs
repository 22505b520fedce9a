//! Time-stamped reference trajectories: what planners output, the safety
//! layer vets and the tracker follows.

use crate::geometry::Pose;
use crate::geometry::wrap_angle;
use serde::{Deserialize, Serialize};

/// One sample of a trajectory, referenced at the rear axle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPoint {
    /// Absolute simulation time (s).
    pub t: f64,
    /// Rear-axle pose.
    pub pose: Pose,
    /// Speed (m/s).
    pub v: f64,
    /// Longitudinal acceleration (m/s²).
    pub a: f64,
    /// Path curvature (1/m, positive turning left).
    pub curvature: f64,
}

/// A trajectory: samples in strictly increasing time, normally 0.1 s apart.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// The samples.
    pub points: Vec<TrajectoryPoint>,
}

impl Trajectory {
    /// Wraps samples.
    pub fn new(points: Vec<TrajectoryPoint>) -> Self {
        Self { points }
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Time span covered (s).
    pub fn duration(&self) -> f64 {
        match (self.points.first(), self.points.last()) {
            (Some(a), Some(b)) => b.t - a.t,
            _ => 0.0,
        }
    }

    /// The state at time `t`, linearly interpolated and clamped to the ends.
    pub fn sample(&self, t: f64) -> Option<TrajectoryPoint> {
        let first = self.points.first()?;
        let last = self.points.last()?;
        if t <= first.t {
            return Some(*first);
        }
        if t >= last.t {
            return Some(*last);
        }
        let i = self.points.partition_point(|p| p.t <= t);
        let (a, b) = (&self.points[i - 1], &self.points[i]);
        let w = (t - a.t) / (b.t - a.t);
        let lerp = |x: f64, y: f64| x + (y - x) * w;
        Some(TrajectoryPoint {
            t,
            pose: Pose::new(
                lerp(a.pose.x, b.pose.x),
                lerp(a.pose.y, b.pose.y),
                wrap_angle(a.pose.heading + wrap_angle(b.pose.heading - a.pose.heading) * w),
            ),
            v: lerp(a.v, b.v),
            a: lerp(a.a, b.a),
            curvature: lerp(a.curvature, b.curvature),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampling_interpolates_and_clamps() {
        let p = |t: f64, x: f64, v: f64| TrajectoryPoint {
            t,
            pose: Pose::new(x, 0.0, 0.0),
            v,
            a: 0.0,
            curvature: 0.0,
        };
        let tr = Trajectory::new(vec![p(1.0, 0.0, 10.0), p(1.1, 1.0, 12.0)]);
        let s = tr.sample(1.05).unwrap();
        assert!((s.pose.x - 0.5).abs() < 1e-12 && (s.v - 11.0).abs() < 1e-12);
        assert_eq!(tr.sample(0.0).unwrap().pose.x, 0.0);
        assert_eq!(tr.sample(5.0).unwrap().pose.x, 1.0);
        assert!((tr.duration() - 0.1).abs() < 1e-12);
        assert!(Trajectory::default().sample(0.0).is_none());
    }
}
