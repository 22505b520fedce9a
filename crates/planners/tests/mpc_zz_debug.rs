mod mpc_common;
use mpc_common::*;
use point_planners::PlannerCommand;
use point_sim::lane_graph::road_from_reference;
use point_sim::polyline::Polyline;
use point_sim::{EgoState, LaneGraph, LaneId, Pose, Vec2};

#[test]
fn debug_curve() {
    let mut pts = vec![Vec2::new(0.0, 0.0)];
    pts.extend(arc(Vec2::new(40.0, 0.0), 0.0, 200.0, 250.0));
    let line = Polyline::new(pts).unwrap();
    let spec = road_from_reference(&line, 2, 3.5, 15.0);
    let map = LaneGraph::new(spec.clone()).unwrap();
    let p = line.pose_at(10.0);
    let ego = EgoState::at(Pose::new(p.x, p.y, p.heading), 15.0);
    let (log, _sim) = drive(scenario(spec, ego, vec![], 20.0), 150, |_, _, _| PlannerCommand::KEEP_LANE);
    for t in log.iter().step_by(3) {
        let f = map.lane(LaneId(0)).to_frenet(&t.obs.ego.pose);
        let tr = &t.plan.trajectory.points;
        let f5 = map.lane(LaneId(0)).to_frenet(&tr[5].pose);
        let f20 = map.lane(LaneId(0)).to_frenet(&tr[20].pose);
        eprintln!("t {:.1} s {:.1} d {:+.3} he {:+.4} steer {:+.4} v {:.2} | plan d5 {:+.3} d20 {:+.3} k0 {:+.5} k5 {:+.5} he0 {:+.4}", t.t, f.s, f.d, f.heading_error, t.obs.ego.steer, t.obs.ego.v, f5.d, f20.d, tr[0].curvature, tr[5].curvature, map.lane(LaneId(0)).to_frenet(&tr[0].pose).heading_error);
    }
}
