mod mpc_common;
use mpc_common::*;
use point_planners::PlannerCommand;
use point_sim::lane_graph::straight_road;
use point_sim::{EgoState, Pose, Vec2};

#[test]
fn debug_decel() {
    let spec = straight_road(2, 3.5, 1000.0, 20.0);
    let ego = EgoState::at(Pose::new(50.0, 0.0, 0.0), 15.0);
    let stop = Vec2::new(50.0 + 4.049 + 80.0, -1.0);
    let cmd = PlannerCommand::Decelerate { target_speed: 0.0, decel: 2.0, stop_at: Some(stop) };
    let (log, sim) = drive(scenario(spec, ego, vec![], 20.0), 150, |_, _, _| cmd);
    for (i, t) in log.iter().enumerate().skip(40).step_by(2) {
        let p = &t.plan.trajectory.points;
        let front = t.obs.ego.pose.x + 4.049 - stop.x;
        let pf = p[40].pose.x + 4.049 - stop.x;
        eprintln!("t {:.1} front {:+.3} v {:.3} a {:+.3} cmd {:+.3} | plan v0 {:.3} v10 {:.3} end {:+.3} a0 {:+.3} {:?}", t.t, front, t.obs.ego.v, t.obs.ego.a, sim.history().commands[i].accel, p[0].v, p[10].v, pf, p[0].a, t.status());
    }
}
