//! The reference path the baselines and the safety layer drive along: the
//! ego's current lane continued through its successors (preferring the
//! route), joined into one polyline, plus helpers that turn a longitudinal
//! profile and a lateral offset into a time-stamped [`Trajectory`].

use crate::input::PlanningInput;
use point_sim::frenet::Frenet;
use point_sim::geometry::wrap_angle;
use point_sim::polyline::Polyline;
use point_sim::{LaneGraph, LaneId, Pose, Trajectory, TrajectoryPoint, Vec2};

/// Vertices closer than this (m) are merged when lanes are joined.
const JOIN_TOLERANCE: f64 = 0.05;
/// At most this many lanes are chained ahead.
const MAX_LANES: usize = 32;

/// A lane sequence joined into one centerline polyline.
#[derive(Debug, Clone)]
pub struct LanePath {
    line: Polyline,
    /// `(s where the lane starts on the path, lane, its speed limit)`.
    lanes: Vec<(f64, LaneId, f64)>,
}

impl LanePath {
    /// Joins `start` and its successors until at least `ahead` metres of
    /// path lie beyond arc length `from_s` of `start`. At each lane end the
    /// next lane is the successor that the route lists (the one right after
    /// the current lane in `route` if possible), else the first successor.
    /// One predecessor is prepended when `from_s` is within 10 m of the
    /// lane start, so that projections just behind the start stay smooth.
    ///
    /// # Panics
    /// If `start` is not in `map`.
    pub fn from_lane(
        map: &LaneGraph,
        start: LaneId,
        route: &[LaneId],
        from_s: f64,
        ahead: f64,
    ) -> LanePath {
        let mut seq: Vec<LaneId> = Vec::new();
        let first = map.lane(start);
        if from_s < 10.0 {
            let pred = first
                .predecessors
                .iter()
                .find(|p| route.contains(p))
                .or(first.predecessors.first());
            if let Some(&p) = pred {
                seq.push(p);
            }
        }
        seq.push(start);
        let mut remaining = ahead - (first.length() - from_s);
        let mut cur = start;
        while remaining > 0.0 && seq.len() < MAX_LANES {
            let lane = map.lane(cur);
            let pos = route.iter().position(|&r| r == cur);
            let preferred = pos
                .and_then(|i| route.get(i + 1))
                .filter(|n| lane.successors.contains(n))
                .or_else(|| lane.successors.iter().find(|s| route.contains(s)))
                .or(lane.successors.first());
            let Some(&next) = preferred else { break };
            if seq.contains(&next) {
                break; // a loop in the map: stop rather than repeat lanes.
            }
            seq.push(next);
            remaining -= map.lane(next).length();
            cur = next;
        }
        let mut points: Vec<Vec2> = Vec::new();
        let mut lanes = Vec::with_capacity(seq.len());
        let mut acc = 0.0;
        for id in seq {
            let lane = map.lane(id);
            // Arc length at which this lane starts on the joined line.
            let start_s = match (points.last(), lane.centerline.points().first()) {
                (Some(&last), Some(&p0)) if (p0 - last).norm() >= JOIN_TOLERANCE => {
                    acc + (p0 - last).norm()
                }
                _ => acc,
            };
            lanes.push((start_s, id, lane.speed_limit));
            for &p in lane.centerline.points() {
                if let Some(&last) = points.last() {
                    let step = (p - last).norm();
                    if step < JOIN_TOLERANCE {
                        continue;
                    }
                    acc += step;
                }
                points.push(p);
            }
        }
        match Polyline::new(points) {
            Ok(line) => LanePath { line, lanes },
            // Joined lanes of a valid map always form a valid line; fall
            // back to the start lane alone rather than panic.
            Err(_) => LanePath {
                line: first.centerline.clone(),
                lanes: vec![(0.0, start, first.speed_limit)],
            },
        }
    }

    /// The path for the ego in `input`: the scene graph's current lane, or
    /// the nearest lane within 5 m of the box centre, continued `ahead` m.
    /// `None` when the ego is off the map.
    pub fn for_ego(input: &PlanningInput<'_>, ahead: f64) -> Option<LanePath> {
        let center = input.observation.ego.center(input.vehicle);
        let lane = match &input.scene.current {
            Some(view) => view.lane,
            None => input.map.nearest_lane(&center, 5.0)?.lane,
        };
        let from_s = input.map.lane(lane).to_frenet(&center).s;
        Some(LanePath::from_lane(
            input.map,
            lane,
            input.route,
            from_s,
            ahead,
        ))
    }

    /// The joined centerline.
    pub fn line(&self) -> &Polyline {
        &self.line
    }

    /// The lanes along the path with the arc length where each starts.
    pub fn lanes(&self) -> impl Iterator<Item = (f64, LaneId)> + '_ {
        self.lanes.iter().map(|&(s, id, _)| (s, id))
    }

    /// Speed limit of the lane holding arc length `s` (m/s).
    pub fn speed_limit_at(&self, s: f64) -> f64 {
        let i = self.lanes.partition_point(|&(s0, _, _)| s0 <= s);
        self.lanes[i.saturating_sub(1)].2
    }

    /// Frenet coordinates of a pose on the path.
    pub fn project(&self, pose: &Pose) -> Frenet {
        point_sim::frenet::to_frenet(&self.line, pose)
    }

    /// The world pose at arc length `s`, lateral offset `d` (left positive)
    /// and lateral slope `dd_ds`.
    pub fn pose_at(&self, s: f64, d: f64, dd_ds: f64) -> Pose {
        let p = self.line.frenet_to_world(s, d);
        Pose::new(p.x, p.y, wrap_angle(self.line.heading_at(s) + dd_ds.atan()))
    }
}

/// A smooth lateral transition as a function of arc length: from offset
/// `d0` at `s0` to `d1` at `s0 + length`, by a quintic smoothstep (zero
/// slope and curvature at both ends), constant beyond.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateralBlend {
    /// Arc length where the transition starts (m).
    pub s0: f64,
    /// Offset at the start (m).
    pub d0: f64,
    /// Offset at the end and beyond (m).
    pub d1: f64,
    /// Transition length (m), positive.
    pub length: f64,
}

impl LateralBlend {
    /// A constant offset `d`.
    pub fn constant(d: f64) -> Self {
        Self {
            s0: 0.0,
            d0: d,
            d1: d,
            length: 1.0,
        }
    }

    /// Offset, slope `dd/ds` and second derivative at arc length `s`.
    pub fn eval(&self, s: f64) -> (f64, f64, f64) {
        let u = ((s - self.s0) / self.length).clamp(0.0, 1.0);
        let delta = self.d1 - self.d0;
        let h = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        if u <= 0.0 || u >= 1.0 {
            return (self.d0 + delta * h, 0.0, 0.0);
        }
        let dh = 30.0 * u * u * (1.0 - u) * (1.0 - u);
        let ddh = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u);
        (
            self.d0 + delta * h,
            delta * dh / self.length,
            delta * ddh / (self.length * self.length),
        )
    }
}

/// One sample of a longitudinal profile along a path: time, arc length,
/// speed and acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfilePoint {
    /// Absolute time (s).
    pub t: f64,
    /// Arc length of the rear axle on the path (m).
    pub s: f64,
    /// Speed (m/s).
    pub v: f64,
    /// Acceleration (m/s²).
    pub a: f64,
}

/// Turns a longitudinal profile and a lateral offset into a rear-axle
/// trajectory in the world frame. Headings follow the path plus the slope
/// of the offset; curvatures are the path's (scaled for the offset) plus
/// the offset's second derivative.
pub fn trajectory_along(
    path: &LanePath,
    profile: &[ProfilePoint],
    lat: &LateralBlend,
) -> Trajectory {
    let line = path.line();
    Trajectory::new(
        profile
            .iter()
            .map(|p| {
                let (d, dd, ddd) = lat.eval(p.s);
                let kappa_ref = line.curvature_at(p.s);
                let denom = (1.0 - kappa_ref * d).max(0.2);
                TrajectoryPoint {
                    t: p.t,
                    pose: path.pose_at(p.s, d, dd / denom),
                    v: p.v,
                    a: p.a,
                    curvature: kappa_ref / denom + ddd,
                }
            })
            .collect(),
    )
}

/// A constant-deceleration stop profile from speed `v0` at arc length `s0`
/// and time `t0`: `n + 1` samples `dt` apart, decelerating at `decel`
/// (m/s², positive) until standstill, then holding.
pub fn braking_profile(
    t0: f64,
    s0: f64,
    v0: f64,
    decel: f64,
    dt: f64,
    n: usize,
) -> Vec<ProfilePoint> {
    let v0 = v0.max(0.0);
    let t_stop = if decel > 0.0 {
        v0 / decel
    } else {
        f64::INFINITY
    };
    (0..=n)
        .map(|k| {
            let tau = k as f64 * dt;
            let (s, v, a) = if tau < t_stop {
                (v0 * tau - 0.5 * decel * tau * tau, v0 - decel * tau, -decel)
            } else {
                (0.5 * v0 * t_stop, 0.0, 0.0)
            };
            ProfilePoint {
                t: t0 + tau,
                s: s0 + s,
                v,
                a,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_sim::lane_graph::straight_road;
    use point_sim::{Lane, MapSpec};

    fn chained() -> LaneGraph {
        // Three 50 m lanes in a row along +x, plus a branch off lane 1.
        let mk = |id: u32, x0: f64, y1: f64, limit: f64| Lane {
            id: LaneId(id),
            kind: Default::default(),
            centerline: Polyline::straight(Vec2::new(x0, 0.0), Vec2::new(x0 + 50.0, y1)).unwrap(),
            width: 3.5,
            boundaries: None,
            speed_limit: limit,
            left: None,
            right: None,
            successors: vec![],
            predecessors: vec![],
            left_opposite: None,
            merges_into: None,
        };
        let mut a = mk(0, 0.0, 0.0, 10.0);
        let mut b = mk(1, 50.0, 0.0, 20.0);
        let mut c = mk(2, 100.0, 0.0, 30.0);
        let mut d = mk(3, 100.0, 20.0, 5.0);
        a.successors = vec![LaneId(1)];
        b.predecessors = vec![LaneId(0)];
        b.successors = vec![LaneId(3), LaneId(2)];
        c.predecessors = vec![LaneId(1)];
        d.predecessors = vec![LaneId(1)];
        LaneGraph::new(MapSpec {
            lanes: vec![a, b, c, d],
            drivable_areas: vec![],
            intersections: vec![],
        })
        .unwrap()
    }

    #[test]
    fn joins_successors_and_prefers_the_route() {
        let g = chained();
        // Without a route the first successor (the branch, lane 3) is taken.
        let p = LanePath::from_lane(&g, LaneId(1), &[], 20.0, 200.0);
        let ids: Vec<LaneId> = p.lanes().map(|(_, id)| id).collect();
        assert_eq!(ids, vec![LaneId(1), LaneId(3)]);
        // With the route through lane 2 the straight continuation is taken.
        let p = LanePath::from_lane(&g, LaneId(1), &[LaneId(1), LaneId(2)], 20.0, 200.0);
        let ids: Vec<LaneId> = p.lanes().map(|(_, id)| id).collect();
        assert_eq!(ids, vec![LaneId(1), LaneId(2)]);
        assert!((p.line().length() - 100.0).abs() < 1e-9);
        assert_eq!(p.speed_limit_at(10.0), 20.0);
        assert_eq!(p.speed_limit_at(60.0), 30.0);
        // Near the lane start the predecessor is prepended.
        let p = LanePath::from_lane(&g, LaneId(1), &[], 3.0, 60.0);
        let ids: Vec<(f64, LaneId)> = p.lanes().collect();
        assert_eq!(ids[0], (0.0, LaneId(0)));
        assert_eq!(ids[1], (50.0, LaneId(1)));
        let f = p.project(&Pose::new(55.0, 1.0, 0.1));
        assert!((f.s - 55.0).abs() < 1e-9 && (f.d - 1.0).abs() < 1e-9);
    }

    #[test]
    fn lateral_blend_is_smooth_and_reaches_the_target() {
        let b = LateralBlend {
            s0: 10.0,
            d0: 0.0,
            d1: 2.0,
            length: 20.0,
        };
        assert_eq!(b.eval(5.0), (0.0, 0.0, 0.0));
        let (d, dd, _) = b.eval(20.0);
        // Midpoint: half the offset, peak slope 15/8 · 2 / 20.
        assert!((d - 1.0).abs() < 1e-12 && (dd - 0.1875).abs() < 1e-12);
        assert_eq!(b.eval(40.0).0, 2.0);
    }

    #[test]
    fn braking_profile_stops_at_v_squared_over_2b() {
        let p = braking_profile(1.0, 5.0, 10.0, 5.0, 0.1, 40);
        let last = p.last().unwrap();
        assert!((last.s - 5.0 - 10.0).abs() < 1e-12, "{}", last.s);
        assert_eq!(last.v, 0.0);
        assert!((p[10].v - 5.0).abs() < 1e-12 && (p[10].t - 2.0).abs() < 1e-12);
        let g = LaneGraph::new(straight_road(1, 3.5, 100.0, 10.0)).unwrap();
        let path = LanePath::from_lane(&g, LaneId(0), &[], 0.0, 50.0);
        let tr = trajectory_along(&path, &p, &LateralBlend::constant(0.5));
        assert!((tr.points[40].pose.x - 15.0).abs() < 1e-9);
        assert!((tr.points[40].pose.y - 0.5).abs() < 1e-9);
    }
}
