//! The reference path: a lane's centerline continued through its
//! successors, the Frenet frame every planner QP lives in.
//!
//! The path starts at the start of the reference lane and follows the route
//! where it names a successor, else the first successor, until it is long
//! enough for the horizon. Each stretch remembers its lane, so the corridor
//! width and the speed limit can be looked up at any arc length. Beyond the
//! last lane the polyline's end segment is extended straight.

use point_sim::frenet::{self, Frenet};
use point_sim::polyline::Polyline;
use point_sim::{EgoState, LaneGraph, LaneId, Pose, TrajectoryPoint, Vec2, VehicleParams};
use std::sync::Arc;

/// One lane's stretch of a reference path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stretch {
    /// The lane.
    pub lane: LaneId,
    /// Arc length on the path where the lane starts (m).
    pub s_start: f64,
    /// Arc length on the path where the lane ends (m).
    pub s_end: f64,
    /// Lane width (m).
    pub width: f64,
    /// Speed limit (m/s).
    pub speed_limit: f64,
}

/// A lane centerline with its successors, in one arc-length frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferencePath {
    line: Polyline,
    stretches: Vec<Stretch>,
    /// Whether the chain ended because no lane continues it.
    dead_end: bool,
}

impl ReferencePath {
    /// The path along `lane` and its successors, at least `min_length` m
    /// long where the map allows. Successors named in `route` win; else the
    /// first successor is taken. Lanes are never repeated.
    pub fn build(map: &LaneGraph, lane: LaneId, route: &[LaneId], min_length: f64) -> Self {
        let first = map.lane(lane);
        let mut points: Vec<Vec2> = first.centerline.points().to_vec();
        let mut stretches = vec![Stretch {
            lane,
            s_start: 0.0,
            s_end: first.length(),
            width: first.width,
            speed_limit: first.speed_limit,
        }];
        let mut total = first.length();
        let mut cur = first;
        let mut dead_end = false;
        while total < min_length {
            let next = cur
                .successors
                .iter()
                .find(|s| route.contains(s))
                .or(cur.successors.first())
                .copied();
            let Some(next) = next.filter(|n| stretches.iter().all(|st| st.lane != *n)) else {
                dead_end = true;
                break;
            };
            let lane = map.lane(next);
            let before = points.len();
            for &p in lane.centerline.points() {
                let last = *points.last().expect("non-empty");
                if (p - last).norm() > 1e-6 {
                    points.push(p);
                }
            }
            if points.len() == before {
                dead_end = true;
                break;
            }
            // Arc length actually added (the join may skip a repeated point).
            let added: f64 = points[before - 1..]
                .windows(2)
                .map(|w| (w[1] - w[0]).norm())
                .sum();
            stretches.push(Stretch {
                lane: next,
                s_start: total,
                s_end: total + added,
                width: lane.width,
                speed_limit: lane.speed_limit,
            });
            total += added;
            cur = lane;
        }
        let line = Polyline::new(points).unwrap_or_else(|_| first.centerline.clone());
        if stretches
            .last()
            .is_some_and(|s| s.s_end > line.length() + 1e-6)
        {
            // The joined line was rejected: fall back to the first lane alone.
            stretches.truncate(1);
            dead_end = true;
        }
        Self {
            line,
            stretches,
            dead_end,
        }
    }

    /// The first lane of the path.
    pub fn lane(&self) -> LaneId {
        self.stretches[0].lane
    }

    /// The centerline.
    pub fn line(&self) -> &Polyline {
        &self.line
    }

    /// Path length (m).
    pub fn length(&self) -> f64 {
        self.line.length()
    }

    /// Whether the path ends because no lane continues it.
    pub fn is_dead_end(&self) -> bool {
        self.dead_end
    }

    /// Whether `lane` is one of the path's lanes.
    pub fn contains_lane(&self, lane: LaneId) -> bool {
        self.stretches.iter().any(|s| s.lane == lane)
    }

    /// The lanes' stretches, in order.
    pub fn stretches(&self) -> &[Stretch] {
        &self.stretches
    }

    /// The stretch at arc length `s` (the first or last beyond the ends).
    pub fn stretch_at(&self, s: f64) -> &Stretch {
        let i = self.stretches.partition_point(|st| st.s_end <= s);
        &self.stretches[i.min(self.stretches.len() - 1)]
    }

    /// Whether the path is long enough to plan `ahead` m beyond `s`.
    pub fn covers(&self, s: f64, ahead: f64) -> bool {
        self.dead_end || self.length() >= s + ahead
    }

    /// Frenet coordinates of a pose.
    pub fn to_frenet(&self, pose: &Pose) -> Frenet {
        frenet::to_frenet(&self.line, pose)
    }

    /// Lateral offset of another lane's centerline at the point of this path
    /// nearest to `near` (m, left positive).
    pub fn offset_of(&self, other: &point_sim::Lane, near: Vec2) -> f64 {
        let on_other = other.centerline.project(near);
        let p = other.centerline.point_at(on_other.s);
        self.line.project(p).d
    }

    /// The Frenet state of the ego's rear axle (see [`FrenetState`]), with
    /// the path curvature κ = tan δ / L of its steering angle.
    pub fn ego_state(&self, ego: &EgoState, vehicle: &VehicleParams) -> FrenetState {
        let kappa = ego.steer.tan() / vehicle.wheelbase;
        self.state_at(&ego.pose, ego.v, ego.a, kappa)
    }

    /// The Frenet state of a trajectory sample (rear-axle pose, speed,
    /// acceleration and curvature).
    pub fn point_state(&self, p: &TrajectoryPoint) -> FrenetState {
        self.state_at(&p.pose, p.v, p.a, p.curvature)
    }

    /// The Frenet state of a rear-axle pose moving at `v` with acceleration
    /// `a` on a path of curvature `kappa`.
    pub fn state_at(&self, pose: &Pose, v: f64, a: f64, kappa: f64) -> FrenetState {
        let f = self.to_frenet(pose);
        let kappa_r = self.line.curvature_at(f.s);
        let one_minus = (1.0 - kappa_r * f.d).max(0.1);
        let (sin, cos) = f.heading_error.sin_cos();
        let v = v.max(0.0);
        let s_dot = v * cos / one_minus;
        // Δθ̇ = v κ − κ_r ṡ; d̈ = a sinΔθ + v cosΔθ · Δθ̇.
        let heading_rate = v * kappa - kappa_r * s_dot;
        FrenetState {
            s: f.s,
            d: f.d,
            heading_error: f.heading_error,
            s_dot,
            s_ddot: a * cos / one_minus,
            d_dot: v * sin,
            d_ddot: a * sin + v * cos * heading_rate,
        }
    }
}

/// The ego's state in a path's Frenet frame, referenced at the rear axle;
/// derivatives are with respect to time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrenetState {
    /// Arc length (m).
    pub s: f64,
    /// Lateral offset (m, left positive).
    pub d: f64,
    /// Heading minus the path heading (rad).
    pub heading_error: f64,
    /// ṡ = v cosΔθ / (1 − κ_r d) (m/s).
    pub s_dot: f64,
    /// s̈ ≈ a cosΔθ / (1 − κ_r d) (m/s²).
    pub s_ddot: f64,
    /// ḋ = v sinΔθ (m/s).
    pub d_dot: f64,
    /// d̈ = a sinΔθ + v cosΔθ (v κ − κ_r ṡ) (m/s²).
    pub d_ddot: f64,
}

/// A few recently used reference paths, so a path is built once per lane
/// rather than once per tick.
#[derive(Debug, Clone, Default)]
pub struct ReferenceCache {
    paths: Vec<Arc<ReferencePath>>,
}

impl ReferenceCache {
    /// How many paths are kept.
    pub const CAPACITY: usize = 6;

    /// The path of `lane`, long enough to plan `ahead` m beyond arc length
    /// `s_hint` (rebuilt when a cached one is too short).
    pub fn get(
        &mut self,
        map: &LaneGraph,
        lane: LaneId,
        route: &[LaneId],
        s_hint: f64,
        ahead: f64,
    ) -> Arc<ReferencePath> {
        let pos = self
            .paths
            .iter()
            .position(|p| p.lane() == lane && p.covers(s_hint, ahead));
        let path = match pos {
            Some(i) => self.paths.remove(i),
            None => Arc::new(ReferencePath::build(
                map,
                lane,
                route,
                s_hint.max(0.0) + 2.0 * ahead,
            )),
        };
        self.paths.retain(|p| p.lane() != lane);
        self.paths.insert(0, path);
        self.paths.truncate(Self::CAPACITY);
        Arc::clone(&self.paths[0])
    }

    /// Forgets every path (e.g. when the map changes).
    pub fn clear(&mut self) {
        self.paths.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_sim::lane_graph::straight_road;

    fn chained_map() -> LaneGraph {
        // Two 100 m lanes end to end (ids 0 → 1), plus a parallel left lane 2.
        let mut spec = straight_road(2, 3.5, 100.0, 20.0);
        let mut next = spec.lanes[0].clone();
        next.id = LaneId(7);
        next.centerline = Polyline::straight(Vec2::new(100.0, 0.0), Vec2::new(200.0, 0.0)).unwrap();
        next.left = None;
        next.right = None;
        next.speed_limit = 10.0;
        next.width = 3.0;
        next.predecessors = vec![LaneId(0)];
        spec.lanes[0].successors = vec![LaneId(7)];
        spec.lanes.push(next);
        LaneGraph::new(spec).unwrap()
    }

    #[test]
    fn follows_successors_and_looks_up_stretches() {
        let map = chained_map();
        let path = ReferencePath::build(&map, LaneId(0), &[], 150.0);
        assert!((path.length() - 200.0).abs() < 1e-9);
        assert!(path.contains_lane(LaneId(7)) && !path.is_dead_end());
        assert_eq!(path.stretch_at(50.0).lane, LaneId(0));
        assert_eq!(path.stretch_at(150.0).speed_limit, 10.0);
        assert_eq!(path.stretch_at(500.0).width, 3.0);
        // Asking for more than the map has marks a dead end.
        let long = ReferencePath::build(&map, LaneId(0), &[], 1000.0);
        assert!(long.is_dead_end() && long.covers(900.0, 500.0));
        // Lane 2 is 3.5 m to the left of lane 0.
        let off = path.offset_of(map.lane(LaneId(1)), Vec2::new(40.0, 0.3));
        assert!((off - 3.5).abs() < 1e-9);
    }

    #[test]
    fn frenet_state_of_a_drifting_ego() {
        let map = chained_map();
        let path = ReferencePath::build(&map, LaneId(0), &[], 100.0);
        let mut ego = EgoState::at(Pose::new(20.0, 0.5, 0.1), 10.0);
        ego.a = 1.0;
        let f = path.ego_state(&ego, &VehicleParams::PACIFICA);
        assert!((f.s - 20.0).abs() < 1e-12 && (f.d - 0.5).abs() < 1e-12);
        assert!((f.d_dot - 10.0 * 0.1f64.sin()).abs() < 1e-12);
        assert!((f.s_dot - 10.0 * 0.1f64.cos()).abs() < 1e-12);
        // Straight path, no steering: d̈ = a sinΔθ.
        assert!((f.d_ddot - 0.1f64.sin()).abs() < 1e-12);
    }

    #[test]
    fn cache_reuses_and_rebuilds() {
        let map = chained_map();
        let mut cache = ReferenceCache::default();
        let len = cache.get(&map, LaneId(0), &[], 0.0, 60.0).length();
        assert!((len - 200.0).abs() < 1e-9, "{len}");
        assert_eq!(cache.get(&map, LaneId(1), &[], 0.0, 60.0).lane(), LaneId(1));
        assert_eq!(cache.paths.len(), 2);
        assert_eq!(
            cache.get(&map, LaneId(0), &[], 10.0, 60.0).lane(),
            LaneId(0)
        );
        assert_eq!(cache.paths.len(), 2);
    }
}
