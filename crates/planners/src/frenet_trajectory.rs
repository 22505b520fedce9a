//! From Frenet plans to a world-frame rear-axle trajectory.
//!
//! The longitudinal plan gives s(t), ṡ(t), s̈(t) and the lateral plan d(t),
//! ḋ(t), d̈(t). With the path's heading θ_r(s) and curvature κ_r(s), the
//! spatial derivatives are `d' = ḋ/ṡ` and `d'' = (d̈ − d' s̈)/ṡ²`, and the
//! standard Frenet-to-Cartesian relations (κ_r' ≈ 0) give
//!
//! ```text
//! p      = p_r(s) + d·n_r(s)
//! Δθ     = atan(d' / (1 − κ_r d))
//! θ      = θ_r + Δθ
//! v      = ṡ (1 − κ_r d) / cos Δθ
//! κ      = [ (d'' + κ_r d' tan Δθ) cos²Δθ / (1 − κ_r d) + κ_r ] · cos Δθ / (1 − κ_r d)
//! ```
//!
//! Below a crawl speed ṡ is floored when dividing, so a standing vehicle
//! gets a finite heading and curvature (the lateral QP keeps ḋ near zero
//! there anyway); the curvature is clipped to what the steering allows.

use crate::lateral::LateralPlan;
use crate::longitudinal::SpeedPlan;
use crate::reference::ReferencePath;
use point_sim::{Pose, Trajectory, TrajectoryPoint};

/// Speed floor for dividing by ṡ (m/s).
pub const CRAWL_SPEED: f64 = 0.5;

/// Maps the plans to a trajectory: `substeps` samples per plan step, at
/// `t0 + (k + m/M)·dt`, arc length `s0 + s(t)` and offset `d(t)`.
///
/// Both plans are triple integrators driven by a jerk held constant over
/// each step (`j = (aₖ₊₁ − aₖ)/Δt`), so the samples between knots are the
/// plans' own motion, not an interpolation:
/// `x(τ) = xₖ + ẋₖ τ + ẍₖ τ²/2 + j τ³/6`.
#[allow(clippy::too_many_arguments)]
pub fn to_trajectory(
    path: &ReferencePath,
    t0: f64,
    s0: f64,
    dt: f64,
    substeps: usize,
    speed: &SpeedPlan,
    lateral: &LateralPlan,
    max_curvature: f64,
) -> Trajectory {
    let line = path.line();
    let n = speed.s.len().min(lateral.d.len());
    let m = substeps.max(1);
    let along = (&speed.s[..n], &speed.v[..n], &speed.a[..n]);
    let across = (&lateral.d[..n], &lateral.d_dot[..n], &lateral.d_ddot[..n]);
    let points = (0..n.saturating_sub(1) * m + 1)
        .map(|i| {
            let (k, tau) = ((i / m).min(n - 1), (i % m) as f64 * dt / m as f64);
            let (s, s_dot, s_ddot) = at(along, k, tau, dt);
            let s = s0 + s;
            let s_dot = s_dot.max(0.0);
            let (d, d_dot, d_ddot) = at(across, k, tau, dt);
            let ref_pose = line.pose_at(s);
            let kappa_r = line.curvature_at(s);
            let one_minus = (1.0 - kappa_r * d).max(0.1);
            let sd = s_dot.max(CRAWL_SPEED);
            // Below the crawl speed ṡ is held at the floor, so its rate is
            // zero there too: braking into a stop must not turn a small ḋ
            // into a large d'' (a sharp turn the tracker would steer for).
            let sd_rate = if s_dot < CRAWL_SPEED { 0.0 } else { s_ddot };
            let d1 = d_dot / sd;
            let d2 = (d_ddot - d1 * sd_rate) / (sd * sd);
            let tan_dt = d1 / one_minus;
            let dtheta = tan_dt.atan();
            let cos_dt = dtheta.cos();
            let kappa = ((d2 + kappa_r * d1 * tan_dt) * cos_dt * cos_dt / one_minus + kappa_r)
                * cos_dt
                / one_minus;
            let p = ref_pose.position() + ref_pose.left() * d;
            TrajectoryPoint {
                t: t0 + k as f64 * dt + tau,
                pose: Pose::new(
                    p.x,
                    p.y,
                    point_sim::geometry::wrap_angle(ref_pose.heading + dtheta),
                ),
                v: s_dot * one_minus / cos_dt,
                a: s_ddot,
                curvature: kappa.clamp(-max_curvature, max_curvature),
            }
        })
        .collect();
    Trajectory::new(points)
}

/// Position, rate and acceleration `tau` into step `k` of a constant-jerk
/// triple integrator given at its knots; exactly the knot at `tau = 0`.
fn at((x, v, a): (&[f64], &[f64], &[f64]), k: usize, tau: f64, dt: f64) -> (f64, f64, f64) {
    if tau == 0.0 || k + 1 >= x.len() {
        return (x[k], v[k], a[k]);
    }
    let j = (a[k + 1] - a[k]) / dt;
    (
        x[k] + v[k] * tau + a[k] * tau * tau / 2.0 + j * tau * tau * tau / 6.0,
        v[k] + a[k] * tau + j * tau * tau / 2.0,
        a[k] + j * tau,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_sim::lane_graph::road_from_reference;
    use point_sim::polyline::Polyline;
    use point_sim::{LaneGraph, LaneId, Vec2};

    fn arc_map(r: f64) -> LaneGraph {
        let line = Polyline::new(
            (0..=200)
                .map(|k| {
                    let t = k as f64 * 0.005;
                    Vec2::new(r * t.sin(), r * (1.0 - t.cos()))
                })
                .collect(),
        )
        .unwrap();
        LaneGraph::new(road_from_reference(&line, 1, 3.5, 20.0)).unwrap()
    }

    #[test]
    fn on_the_centerline_it_reproduces_the_lane() {
        let map = arc_map(200.0);
        let path = ReferencePath::build(&map, LaneId(0), &[], 100.0);
        let speed = SpeedPlan {
            s: (0..=40).map(|k| k as f64).collect(),
            v: vec![10.0; 41],
            a: vec![0.0; 41],
            slacks: Default::default(),
        };
        let lat = LateralPlan::hold(0.0, 40);
        let tr = to_trajectory(&path, 3.0, 10.0, 0.1, 1, &speed, &lat, 0.5);
        assert_eq!(tr.points.len(), 41);
        assert!((tr.points[40].t - 7.0).abs() < 1e-12);
        for p in &tr.points {
            assert!((p.curvature - 1.0 / 200.0).abs() < 1e-4, "{}", p.curvature);
            assert!((p.v - 10.0).abs() < 1e-9);
            let f = path.to_frenet(&p.pose);
            assert!(f.d.abs() < 1e-6 && f.heading_error.abs() < 1e-3);
        }
    }

    #[test]
    fn a_constant_offset_on_a_curve_has_the_offset_curvature() {
        // d = 1 m left of a left turn of radius 200: radius 199, and the
        // speed along the offset path is ṡ(1 − κd).
        let map = arc_map(200.0);
        let path = ReferencePath::build(&map, LaneId(0), &[], 100.0);
        let speed = SpeedPlan {
            s: (0..=40).map(|k| k as f64).collect(),
            v: vec![10.0; 41],
            a: vec![0.0; 41],
            slacks: Default::default(),
        };
        let lat = LateralPlan::hold(1.0, 40);
        let tr = to_trajectory(&path, 0.0, 10.0, 0.1, 1, &speed, &lat, 0.5);
        let p = tr.points[20];
        assert!((p.curvature - 1.0 / 199.0).abs() < 1e-4, "{}", p.curvature);
        assert!((p.v - 10.0 * (1.0 - 1.0 / 200.0)).abs() < 1e-3);
    }

    #[test]
    fn lateral_motion_tilts_the_heading() {
        let map = arc_map(1e6);
        let path = ReferencePath::build(&map, LaneId(0), &[], 100.0);
        let speed = SpeedPlan {
            s: (0..=40).map(|k| k as f64).collect(),
            v: vec![10.0; 41],
            a: vec![0.0; 41],
            slacks: Default::default(),
        };
        let mut lat = LateralPlan::hold(0.0, 40);
        lat.d_dot = vec![1.0; 41];
        let tr = to_trajectory(&path, 0.0, 10.0, 0.1, 1, &speed, &lat, 0.5);
        let he = path.to_frenet(&tr.points[3].pose).heading_error;
        assert!((he - (0.1f64).atan()).abs() < 1e-6, "{he}");
    }

    #[test]
    fn substeps_follow_the_constant_jerk_motion_between_knots() {
        // Knots 0.2 s apart of s(t) = t³ (jerk 6 m/s³, from rest) and a
        // straight path: the sample 0.1 s into the step from t = 0.4 s is
        // at s = 0.5³ = 0.125 m, speed 3·0.5² = 0.75, acceleration 3.
        let map = arc_map(1e6);
        let path = ReferencePath::build(&map, LaneId(0), &[], 100.0);
        let t = |k: usize| k as f64 * 0.2;
        let speed = SpeedPlan {
            s: (0..=10).map(|k| t(k).powi(3)).collect(),
            v: (0..=10).map(|k| 3.0 * t(k).powi(2)).collect(),
            a: (0..=10).map(|k| 6.0 * t(k)).collect(),
            slacks: Default::default(),
        };
        let lat = LateralPlan::hold(0.5, 10);
        let tr = to_trajectory(&path, 1.0, 10.0, 0.2, 2, &speed, &lat, 0.5);
        assert_eq!(tr.points.len(), 21);
        let p = tr.points[5];
        assert!((p.t - 1.5).abs() < 1e-12);
        let f = path.to_frenet(&p.pose);
        assert!((f.s - (10.0 + 0.125)).abs() < 1e-6, "{}", f.s);
        assert!((f.d - 0.5).abs() < 1e-9);
        assert!((p.v - 0.75).abs() < 1e-9 && (p.a - 3.0).abs() < 1e-12);
        // Knots are reproduced exactly.
        assert_eq!(tr.points[4].a, speed.a[2]);
        assert!((tr.points[20].t - 3.0).abs() < 1e-12);
    }

    #[test]
    fn braking_below_the_crawl_speed_does_not_bend_the_path() {
        // 0.3 m/s and braking at 2 m/s², drifting sideways at 0.05 m/s with
        // no lateral acceleration, on a straight: d' = 0.05/0.5 = 0.1 (the
        // floored speed) and d'' = 0, so the curvature is 0. Taking s̈ into
        // d'' would give (0 − 0.1·(−2))/0.25 = 0.8 1/m, a full lock.
        let map = arc_map(1e6);
        let path = ReferencePath::build(&map, LaneId(0), &[], 100.0);
        let speed = SpeedPlan {
            s: vec![0.0; 3],
            v: vec![0.3; 3],
            a: vec![-2.0; 3],
            slacks: Default::default(),
        };
        let mut lat = LateralPlan::hold(0.0, 2);
        lat.d_dot = vec![0.05; 3];
        let tr = to_trajectory(&path, 0.0, 10.0, 0.1, 1, &speed, &lat, 0.5);
        assert!(
            tr.points[0].curvature.abs() < 1e-5,
            "{}",
            tr.points[0].curvature
        );
        let he = path.to_frenet(&tr.points[0].pose).heading_error;
        assert!((he - 0.1f64.atan()).abs() < 1e-6, "{he}");
    }
}
