//! Frenet coordinates: a pose expressed as arc length `s`, lateral offset
//! `d` (left positive) and heading error relative to a reference lane.

use crate::geometry::{Pose, wrap_angle};
use crate::polyline::Polyline;
use serde::{Deserialize, Serialize};

/// A pose in the Frenet frame of a reference line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Frenet {
    /// Arc length along the reference (m).
    pub s: f64,
    /// Lateral offset, positive to the left (m).
    pub d: f64,
    /// Pose heading minus the reference heading at `s`, wrapped (rad).
    pub heading_error: f64,
}

/// Projects a world pose onto `line`.
pub fn to_frenet(line: &Polyline, pose: &Pose) -> Frenet {
    let pr = line.project(pose.position());
    Frenet {
        s: pr.s,
        d: pr.d,
        heading_error: wrap_angle(pose.heading - line.heading_at(pr.s)),
    }
}

/// Maps a Frenet pose back to the world frame.
pub fn from_frenet(line: &Polyline, f: &Frenet) -> Pose {
    let ref_pose = line.pose_at(f.s);
    let p = ref_pose.position() + ref_pose.left() * f.d;
    Pose::new(p.x, p.y, wrap_angle(ref_pose.heading + f.heading_error))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec2;
    use proptest::prelude::*;

    fn gentle_curve() -> Polyline {
        // 200 m arc of radius 150 m.
        let r = 150.0;
        Polyline::new(
            (0..=100)
                .map(|k| {
                    let t = (200.0 / r) * k as f64 / 100.0;
                    Vec2::new(r * t.sin(), r * (1.0 - t.cos()))
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn offset_point_on_straight_line() {
        let l = Polyline::straight(Vec2::new(0.0, 0.0), Vec2::new(0.0, 50.0)).unwrap();
        // Heading +y; a point at x = -1 is 1 m to the left.
        let f = to_frenet(
            &l,
            &Pose::new(-1.0, 10.0, std::f64::consts::FRAC_PI_2 + 0.1),
        );
        assert!((f.s - 10.0).abs() < 1e-12);
        assert!((f.d - 1.0).abs() < 1e-12);
        assert!((f.heading_error - 0.1).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn frenet_round_trip(s in 1.0f64..199.0, d in -3.0f64..3.0, he in -1.0f64..1.0) {
            let line = gentle_curve();
            let f = Frenet { s, d, heading_error: he };
            let pose = from_frenet(&line, &f);
            let back = to_frenet(&line, &pose);
            prop_assert!((back.s - s).abs() < 0.05, "s {} -> {}", s, back.s);
            prop_assert!((back.d - d).abs() < 0.01, "d {} -> {}", d, back.d);
            prop_assert!((back.heading_error - he).abs() < 0.01);
            // And the world position is reproduced.
            let again = from_frenet(&line, &back);
            prop_assert!((again.position() - pose.position()).norm() < 0.05);
        }
    }
}
