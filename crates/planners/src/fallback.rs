//! The plan of last resort, used when no reference lane exists (the ego is
//! off the map) or the planner could not be set up: brake along the current
//! heading with jerk-limited deceleration to a stop. It needs no QP.

use crate::speed_profile;
use point_sim::{EgoState, Pose, Trajectory, TrajectoryPoint};

/// Brakes straight ahead from `ego` at `decel` m/s² (jerk `jerk` m/s³),
/// `steps` samples of `dt` from `t0`.
pub fn brake_straight(
    ego: &EgoState,
    t0: f64,
    steps: usize,
    dt: f64,
    decel: f64,
    jerk: f64,
) -> Trajectory {
    let (v0, a0) = speed_profile::feasible_start(ego.v, ego.a, decel, decel, jerk);
    let plan = speed_profile::braking(v0, a0, decel, jerk, steps, dt);
    let (sin, cos) = ego.pose.heading.sin_cos();
    let points = (0..=steps)
        .map(|k| TrajectoryPoint {
            t: t0 + k as f64 * dt,
            pose: Pose::new(
                ego.pose.x + plan.s[k] * cos,
                ego.pose.y + plan.s[k] * sin,
                ego.pose.heading,
            ),
            v: plan.v[k],
            a: plan.a[k],
            curvature: 0.0,
        })
        .collect();
    Trajectory::new(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brakes_to_a_stop_along_the_heading() {
        let ego = EgoState::at(Pose::new(1.0, 2.0, std::f64::consts::FRAC_PI_2), 5.0);
        let tr = brake_straight(&ego, 10.0, 40, 0.1, 2.0, 4.0);
        assert_eq!(tr.points.len(), 41);
        assert_eq!(tr.points[0].t, 10.0);
        let last = tr.points.last().unwrap();
        assert_eq!(last.v, 0.0);
        assert!((last.pose.x - 1.0).abs() < 1e-9 && last.pose.y > 2.0 + 5.0);
        assert!(tr.points.windows(2).all(|w| w[1].v <= w[0].v));
    }
}
