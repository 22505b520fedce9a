//! Test 1 (lane keeping): on an S-curve of radius 200 m (left, then right)
//! at the 15 m/s limit, closed loop through the LQR tracker, the lateral
//! error stays ≤ 0.2 m and the speed limit is never exceeded.

mod mpc_common;

use mpc_common::{EGO, arc, centre_offset, drive, scenario};
use point_planners::{PlannerCommand, PlannerStatus};
use point_sim::lane_graph::road_from_reference;
use point_sim::polyline::Polyline;
use point_sim::{EgoState, LaneGraph, LaneId, Pose, Vec2};

const R: f64 = 200.0;
const LIMIT: f64 = 15.0;

fn s_curve() -> Polyline {
    // 40 m straight, 250 m left arc, 250 m right arc, 100 m straight.
    let mut pts = vec![Vec2::new(0.0, 0.0)];
    pts.extend(arc(Vec2::new(40.0, 0.0), 0.0, R, 250.0));
    let h1 = 250.0 / R;
    let end1 = *pts.last().unwrap();
    pts.extend(arc(end1, h1, -R, 250.0).into_iter().skip(1));
    let end2 = *pts.last().unwrap();
    // After the right arc the heading is back to 0.
    pts.push(end2 + Vec2::new(100.0, 0.0));
    Polyline::new(pts).unwrap()
}

#[test]
fn lane_keeping_on_a_curve_at_15_mps() {
    let line = s_curve();
    let spec = road_from_reference(&line, 2, 3.5, LIMIT);
    let map = LaneGraph::new(spec.clone()).unwrap();
    // Start on lane 0 at s = 10 m, on the centerline, at the limit.
    let p = line.pose_at(10.0);
    let ego = EgoState::at(Pose::new(p.x, p.y, p.heading), LIMIT);
    let steps = 380; // 38 s: 570 m, through both arcs
    let (log, sim) = drive(scenario(spec, ego, vec![], 40.0), steps, |_, _, _| {
        PlannerCommand::KEEP_LANE
    });
    let mut max_centre = 0.0f64;
    let mut max_rear = 0.0f64;
    let mut max_v = 0.0f64;
    let mut on_curve = 0;
    for o in &sim.history().observations {
        let f_rear = map.lane(LaneId(0)).to_frenet(&o.ego.pose);
        if f_rear.s > line.length() - 60.0 {
            break;
        }
        if (40.0..540.0).contains(&f_rear.s) {
            on_curve += 1;
        }
        max_centre = max_centre.max(centre_offset(&map, LaneId(0), &o.ego).abs());
        max_rear = max_rear.max(f_rear.d.abs());
        max_v = max_v.max(o.ego.v);
    }
    eprintln!(
        "lane keep R={R}: max |d| centre {max_centre:.3} m, rear axle {max_rear:.3} m, max v {max_v:.4} m/s, {on_curve} ticks on the arcs"
    );
    assert!(on_curve > 300, "drove through the arcs ({on_curve} ticks)");
    assert!(max_centre <= 0.2, "centre lateral error {max_centre}");
    assert!(max_rear <= 0.2, "rear-axle lateral error {max_rear}");
    assert!(max_v <= LIMIT, "speed {max_v} over the limit {LIMIT}");
    // It kept moving at close to the limit (curve cap √(2·200) = 20 > 15).
    let mean_v: f64 = sim
        .history()
        .observations
        .iter()
        .map(|o| o.ego.v)
        .sum::<f64>()
        / sim.history().observations.len() as f64;
    assert!(mean_v > LIMIT - 0.5, "mean speed {mean_v}");
    assert!(log.iter().all(|t| t.status() == PlannerStatus::Running));
}

#[test]
fn lane_keeping_follows_a_slower_leader_at_the_headway() {
    use point_sim::lane_graph::straight_road;
    let spec = straight_road(1, 3.5, 1500.0, 20.0);
    let map = LaneGraph::new(spec.clone()).unwrap();
    // Leader 60 m ahead (centre) at 10 m/s; ego at 18 m/s.
    let lead = mpc_common::cruising_car(1, &map, LaneId(0), 110.0, 10.0, 400);
    let ego = EgoState::at(Pose::new(50.0 - EGO.rear_axle_to_center, 0.0, 0.0), 18.0);
    let (log, sim) = drive(scenario(spec, ego, vec![lead], 40.0), 400, |_, _, _| {
        PlannerCommand::KeepLane {
            target_speed: None,
            headway: Some(1.5),
        }
    });
    let last = log.last().unwrap();
    let gap = last
        .scene
        .gap(point_sim::LaneSlot::Current, point_sim::Side::Front);
    let v = last.obs.ego.v;
    eprintln!(
        "following: gap {gap:.2} m at {v:.2} m/s (desired {:.2} m)",
        2.0 + 1.5 * v
    );
    // Settled at the leader's speed and the desired gap g_min + τ v = 17 m.
    assert!((v - 10.0).abs() < 0.2, "speed {v}");
    assert!((gap - 17.0).abs() < 1.0, "gap {gap}");
    assert!(mpc_common::min_clearance(&sim) > 10.0);
}
