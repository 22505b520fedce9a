//! Cost of one simulation tick, `Simulation::step`, with 50 IDM agents on a
//! gently curved three-lane road. Planning is excluded: the ego gets a
//! constant command. Goal: ≤ 50 µs per step.
//!
//! Run with `cargo bench -p point-sim --bench step`.

use criterion::{Criterion, criterion_group, criterion_main};
use point_sim::lane_graph::road_from_reference;
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, EgoCommand, EgoSpec, EgoState, LaneGraph,
    LaneId, Recording, Scenario, Simulation, TrafficMode, Vec2, VehicleParams,
};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Ticks before a fresh copy of the start state is taken, so the agents stay
/// on the 2 km road and the history stays small.
const RESET_EVERY: u32 = 200;

fn scenario() -> Scenario {
    // A 2 km reference line with a radius of 2 km, sampled every 20 m.
    let reference = Polyline::new(
        (0..=100)
            .map(|k| {
                let t = k as f64 * 0.01;
                Vec2::new(2000.0 * t.sin(), 2000.0 * (1.0 - t.cos()))
            })
            .collect(),
    )
    .expect("a valid arc");
    let map = road_from_reference(&reference, 3, 3.5, 15.0);
    let graph = LaneGraph::new(map.clone()).expect("a valid road");
    let agents = (0..50u32)
        .map(|k| {
            let lane = graph.lane(LaneId(k % 3));
            let s = 40.0 + 12.0 * k as f64 + 3.0 * (k % 3) as f64;
            let p = lane.centerline.pose_at(s);
            AgentSpec {
                id: k + 1,
                kind: AgentKind::Vehicle,
                length: 4.6,
                width: 1.9,
                policy: AgentPolicy::Idm,
                idm: None,
                recording: Recording {
                    start_step: 0,
                    states: vec![AgentState {
                        pose: p,
                        v: 8.0 + (k % 5) as f64,
                    }],
                },
            }
        })
        .collect();
    let ego = graph.lane(LaneId(1)).centerline.pose_at(20.0);
    Scenario {
        version: FORMAT_VERSION,
        name: "bench-50-idm".into(),
        map,
        ego: EgoSpec {
            initial: EgoState::at(ego, 10.0),
            vehicle: VehicleParams::PACIFICA,
        },
        agents,
        expert: None,
        route: vec![],
        duration: 60.0,
        pois: vec![],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: Default::default(),
    }
}

fn bench_step(c: &mut Criterion) {
    let mut base = Simulation::from_scenario(scenario(), TrafficMode::AsRecorded)
        .expect("the bench scenario is valid");
    let cmd = EgoCommand {
        accel: 0.2,
        steer_rate: 0.0,
    };
    // Let the traffic settle into car-following first.
    for _ in 0..20 {
        base.step(cmd);
    }
    assert_eq!(base.latest().agents.len(), 50);
    c.bench_function("step_50_idm_agents", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut sim = base.clone();
            let mut since = 0;
            for _ in 0..iters {
                if since == RESET_EVERY {
                    sim = base.clone();
                    since = 0;
                }
                let t = Instant::now();
                black_box(sim.step(black_box(cmd)));
                total += t.elapsed();
                since += 1;
            }
            total
        })
    });
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
