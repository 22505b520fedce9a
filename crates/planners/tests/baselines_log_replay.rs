//! Log replay: the ego follows an expert trajectory that accelerates,
//! changes lane and brakes, and reproduces it within tracking error.

use point_controller::{LqrConfig, LqrTracker};
use point_planners::PlannerStatus;
use point_planners::baselines::LogReplay;
use point_planners::closed_loop;
use point_sim::lane_graph::straight_road;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentState, DT, EgoCommand, EgoSpec, EgoState, KinematicBicycle, Pose, Scenario, Simulation,
    TrafficMode, VehicleParams, metrics,
};
use std::collections::BTreeMap;
use std::sync::Arc;

/// The expert: the same bicycle driven open-loop by smooth commands.
fn expert(initial: EgoState, steps: usize) -> Vec<AgentState> {
    let model = KinematicBicycle::new(VehicleParams::PACIFICA);
    let mut s = initial;
    let mut out = vec![AgentState {
        pose: s.pose,
        v: s.v,
    }];
    for k in 0..steps {
        let t = k as f64 * DT;
        let accel = match t {
            t if t < 3.0 => 1.0,
            t if (6.0..8.0).contains(&t) => -1.5,
            _ => 0.0,
        };
        // A left lane change over 2–6 s: steering δ ≈ 0.0265 sin(π(t − 2)/2)
        // turns left and back, about v²·0.0265·(8/π)/L ≈ 3.5 m sideways.
        let steer_rate = if (2.0..6.0).contains(&t) {
            0.0265 * std::f64::consts::FRAC_PI_2 * (std::f64::consts::FRAC_PI_2 * (t - 2.0)).cos()
        } else {
            0.0
        };
        s = model.step(&s, &EgoCommand { accel, steer_rate }, DT);
        out.push(AgentState {
            pose: s.pose,
            v: s.v,
        });
    }
    out
}

#[test]
fn the_ego_reproduces_the_expert() {
    let initial = EgoState::at(Pose::new(20.0, 0.0, 0.0), 10.0);
    let steps = 120;
    let exp = expert(initial, steps);
    let lateral = exp.last().unwrap().pose.y;
    // The manoeuvre moves the expert sideways by a lane-change-like amount.
    assert!(lateral > 2.0 && lateral < 5.0, "{lateral}");
    let sc = Scenario {
        version: FORMAT_VERSION,
        name: "log_replay".into(),
        map: straight_road(3, 3.5, 500.0, 20.0),
        ego: EgoSpec {
            initial,
            vehicle: VehicleParams::PACIFICA,
        },
        agents: vec![],
        expert: Some(exp.clone()),
        route: vec![],
        duration: steps as f64 * DT,
        pois: vec![],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: BTreeMap::new(),
    };
    let map = Arc::new(sc.build_map().unwrap());
    let mut sim = Simulation::new(Arc::new(sc), map.clone(), TrafficMode::AsRecorded);
    let tracker = LqrTracker::new(LqrConfig::nuplan());
    let log = closed_loop::run(&mut sim, &mut LogReplay::default(), None, &tracker);
    assert!(log.ticks.iter().all(|t| t.status == PlannerStatus::Running));
    let h = sim.into_history();
    assert_eq!(h.observations.len(), exp.len());
    // Errors in the expert's frame at equal times.
    let (mut max_along, mut max_lat, mut max_v): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for (o, e) in h.observations.iter().zip(&exp) {
        let diff = o.ego.pose.position() - e.pose.position();
        max_along = max_along.max(diff.dot(&e.pose.forward()).abs());
        max_lat = max_lat.max(diff.dot(&e.pose.left()).abs());
        max_v = max_v.max((o.ego.v - e.v).abs());
    }
    println!(
        "log replay: max along-track error {max_along:.3} m, lateral {max_lat:.3} m, speed {max_v:.3} m/s"
    );
    // nuPlan's LQR tracks speed, not position: while the expert accelerates
    // at 1 m/s² the ego lags by about (1/0.909 − 1)·1 + 0.2 s·1 ≈ 0.3 m/s,
    // which over the 3 s of acceleration adds up to about 0.9 m along the
    // track. Across the track it holds the lane change within 0.2 m.
    assert!(max_v < 0.4, "{max_v}");
    assert!(max_along < 1.0, "{max_along}");
    assert!(max_lat < 0.2, "{max_lat}");
    let report = metrics::evaluate(&h, &map, Some(&exp), &[]);
    let progress = report.progress.as_ref().expect("with an expert");
    assert!(progress.score > 0.98, "{progress:?}");
}
