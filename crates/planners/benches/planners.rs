//! Time per planning call of each of the five MPC planners, and the bare
//! Clarabel solve time inside it, so the overhead ratio is visible.
//!
//! For every scene two criterion benchmarks run: `plan/<scene>` times the
//! whole `PlannerStack::plan` call, `solve/<scene>` reports only the time
//! Clarabel spent in `solve()` during those calls (its own timer, summed
//! over the call's QPs). A summary table with medians over 2000 calls,
//! the overhead ratio plan/solve, and the cost of Clarabel's default
//! settings against the tuned ones is printed first.

use criterion::{Criterion, criterion_group, criterion_main};
use point_planners::{
    PlannerCommand, PlannerConfig, PlannerStack, PlanningInput, SolverSettings,
};
use point_sim::lane_graph::{road_from_reference, straight_road};
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, EgoSpec, EgoState, LaneGraph, LaneId,
    MapSpec, Observation, Pose, Recording, Scenario, SceneGraph, Simulation, TrafficMode, Vec2,
    VehicleParams,
};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

const EGO: VehicleParams = VehicleParams::PACIFICA;

/// One planning situation: map, observation, scene graph, command, and
/// whether the stack is reset before each call (to time a first tick).
struct Scene {
    name: &'static str,
    map: Arc<LaneGraph>,
    obs: Observation,
    scene: SceneGraph,
    cmd: PlannerCommand,
    reset: bool,
}

fn car(id: u32, map: &LaneGraph, lane: u32, s: f64, v: f64) -> AgentSpec {
    let p = map.lane(LaneId(lane)).centerline.pose_at(s);
    AgentSpec {
        id,
        kind: AgentKind::Vehicle,
        length: 4.8,
        width: 1.9,
        policy: AgentPolicy::LogReplay,
        idm: None,
        recording: Recording {
            start_step: 0,
            states: vec![AgentState { pose: p, v }],
        },
    }
}

fn scene(
    name: &'static str,
    spec: MapSpec,
    ego: EgoState,
    agents: impl Fn(&LaneGraph) -> Vec<AgentSpec>,
    cmd: PlannerCommand,
    reset: bool,
) -> Scene {
    let map = Arc::new(LaneGraph::new(spec.clone()).expect("valid map"));
    let scenario = Arc::new(Scenario {
        version: FORMAT_VERSION,
        name: name.into(),
        map: spec,
        ego: EgoSpec {
            initial: ego,
            vehicle: EGO,
        },
        agents: agents(&map),
        expert: None,
        route: vec![],
        duration: 10.0,
        pois: vec![],
        metadata: BTreeMap::new(),
    });
    let sim = Simulation::new(scenario, Arc::clone(&map), TrafficMode::AsRecorded);
    let obs = sim.latest().clone();
    let scene = SceneGraph::build(&map, &EGO, &obs, &[]);
    Scene {
        name,
        map,
        obs,
        scene,
        cmd,
        reset,
    }
}

fn curve() -> MapSpec {
    let r = 200.0;
    let pts: Vec<Vec2> = (0..=400)
        .map(|k| {
            let phi = k as f64 / r;
            Vec2::new(r * phi.sin(), r * (1.0 - phi.cos()))
        })
        .collect();
    road_from_reference(&Polyline::new(pts).expect("arc"), 2, 3.5, 15.0)
}

fn scenes() -> Vec<Scene> {
    let straight = || straight_road(3, 3.5, 1000.0, 20.0);
    let mid = EgoState::at(Pose::new(100.0, 3.5, 0.0), 15.0);
    let on_curve = {
        let map = LaneGraph::new(curve()).expect("valid");
        let p = map.lane(LaneId(0)).centerline.pose_at(100.0);
        EgoState::at(p, 15.0)
    };
    let centre = 100.0 + EGO.rear_axle_to_center;
    vec![
        scene(
            "lane_keep",
            curve(),
            on_curve,
            |m| vec![car(1, m, 0, 150.0, 12.0)],
            PlannerCommand::KEEP_LANE,
            false,
        ),
        scene(
            "change_left",
            straight(),
            mid,
            move |m| vec![car(1, m, 2, centre + 40.0, 15.0), car(2, m, 2, centre - 40.0, 15.0)],
            PlannerCommand::ChangeLeft { target_speed: None },
            true,
        ),
        scene(
            "change_left_blocked",
            straight(),
            mid,
            move |m| vec![car(1, m, 2, centre, 18.0)],
            PlannerCommand::ChangeLeft { target_speed: None },
            true,
        ),
        scene(
            "change_right",
            straight(),
            mid,
            move |m| vec![car(1, m, 0, centre + 40.0, 15.0)],
            PlannerCommand::ChangeRight { target_speed: None },
            true,
        ),
        scene(
            "accelerate",
            straight(),
            EgoState::at(Pose::new(100.0, 3.5, 0.0), 8.0),
            move |m| vec![car(1, m, 1, centre + 60.0, 15.0)],
            PlannerCommand::Accelerate {
                target_speed: 18.0,
                accel: 1.5,
            },
            false,
        ),
        scene(
            "decelerate_stop_at",
            straight(),
            mid,
            |_| vec![],
            PlannerCommand::Decelerate {
                target_speed: 0.0,
                decel: 2.0,
                stop_at: Some(Vec2::new(160.0, 3.5)),
            },
            false,
        ),
    ]
}

fn input(s: &Scene) -> PlanningInput<'_> {
    PlanningInput {
        map: &s.map,
        vehicle: &EGO,
        observation: &s.obs,
        scene: &s.scene,
        route: &[],
        expert: None,
    }
}

fn call(stack: &mut PlannerStack, s: &Scene) -> point_planners::Plan {
    if s.reset {
        stack.reset();
    }
    stack.plan(&s.cmd, &input(s))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median wall time per call and median Clarabel time per call (µs), and
/// the QPs per call.
fn measure(settings: SolverSettings, s: &Scene, calls: usize) -> (f64, f64, u32, u32) {
    let mut stack = PlannerStack::new(PlannerConfig {
        solver: settings,
        ..PlannerConfig::default()
    });
    for _ in 0..50 {
        call(&mut stack, s);
    }
    stack.take_solve_seconds();
    let mut wall = Vec::with_capacity(calls);
    let mut solve = Vec::with_capacity(calls);
    let mut qps = 0;
    let mut iters = 0;
    for _ in 0..calls {
        let t = Instant::now();
        let plan = black_box(call(&mut stack, s));
        wall.push(t.elapsed().as_secs_f64() * 1e6);
        solve.push(stack.take_solve_seconds() * 1e6);
        qps = plan.info.qp_solves;
        iters = plan.info.qp_iterations;
        assert!(plan.info.qp_failures.is_empty(), "{}: {:?}", s.name, plan.info.qp_failures);
    }
    (median(&mut wall), median(&mut solve), qps, iters)
}

fn summary(scenes: &[Scene]) {
    println!(
        "\n{:<22} {:>4} {:>6} {:>9} {:>9} {:>10} {:>15}",
        "planner call", "QPs", "iters", "plan µs", "solve µs", "plan/solve", "default plan µs"
    );
    for s in scenes {
        let (wall, solve, qps, iters) = measure(SolverSettings::TUNED, s, 2000);
        let (wall_d, _, _, iters_d) = measure(SolverSettings::CLARABEL_DEFAULT, s, 500);
        println!(
            "{:<22} {:>4} {:>6} {:>9.1} {:>9.1} {:>9.2}x {:>9.1} ({} it)",
            s.name,
            qps,
            iters,
            wall,
            solve,
            wall / solve,
            wall_d,
            iters_d
        );
    }
    println!();
}

fn bench(c: &mut Criterion) {
    let scenes = scenes();
    if std::env::var("MICRO").is_ok() {
        use point_planners::lateral::{LateralConfig, LateralInput, LateralQp};
        use point_planners::longitudinal::{LongitudinalConfig, LongitudinalInput, LongitudinalQp};
        let mut lat = LateralQp::new(LateralConfig::default(), 40, 0.1, &SolverSettings::TUNED).unwrap();
        let mut lon = LongitudinalQp::new(LongitudinalConfig::default(), 40, 0.1, &SolverSettings::TUNED).unwrap();
        for (name, d0) in [("centred", 0.0), ("change", -3.5)] {
            let mut t = Vec::new();
            let mut it = 0;
            for _ in 0..2000 {
                let inp = LateralInput { initial: [d0, 0.0, 0.0], d_ref: &[0.0; 40], lower: &[-3.9; 40], upper: &[0.4; 40], speed: &[15.0; 40], ref_accel: &[0.0; 41] };
                let st = Instant::now();
                black_box(lat.solve(&inp).unwrap());
                t.push(st.elapsed().as_secs_f64() * 1e6);
                it = lat.call_stats().iterations;
            }
            println!("lateral {name}: {:.1} µs, {} solves, {it} it", median(&mut t), lat.call_stats().solves);
        }
        for (rho, lead) in [(1e4, true), (1e3, true), (1e2, true), (1e4, false)] {
            let mut lon = LongitudinalQp::new(LongitudinalConfig { slack_penalty: rho, ..LongitudinalConfig::default() }, 40, 0.1, &SolverSettings::TUNED).unwrap();
            let mut t = Vec::new();
            let mut it = 0;
            for _ in 0..2000 {
                let inp = LongitudinalInput { v0: 15.0, a0: 0.0, v_ref: &[15.0; 40], v_max: &[15.0; 40], a_max: 2.0, brake: 4.0, headway: 1.5, lead: lead.then_some(point_planners::longitudinal::Forecast { gap: 30.0, speed: 12.0 }), front: None, rear: None, stop: None };
                let st = Instant::now();
                black_box(lon.solve(&inp).unwrap());
                t.push(st.elapsed().as_secs_f64() * 1e6);
                it = lon.call_stats().iterations;
            }
            println!("longitudinal rho {rho} lead {lead}: {:.1} µs, {} solves, {it} it", median(&mut t), lon.call_stats().solves);
        }
        let _ = &mut lon;
        return;
    }
    if std::env::var("VARIANTS").is_ok() {
        let variants = [
            ("tuned", SolverSettings::TUNED),
            ("tol1e-5", SolverSettings { tol: 1e-5, ..SolverSettings::TUNED }),
            ("noequil", SolverSettings { equilibrate: false, ..SolverSettings::TUNED }),
            ("noequil+1e-5", SolverSettings { equilibrate: false, tol: 1e-5, ..SolverSettings::TUNED }),
            ("ir-on", SolverSettings { iterative_refinement: true, ..SolverSettings::TUNED }),
        ];
        for s in &scenes {
            let mut line = format!("{:<22}", s.name);
            for (n, v) in variants {
                let (w, _, _, it) = measure(v, s, 600);
                line += &format!(" {n}: {w:7.1} ({it:2})");
            }
            println!("{line}");
        }
        return;
    }
    summary(&scenes);
    for s in &scenes {
        let mut stack = PlannerStack::new(PlannerConfig::default());
        c.bench_function(&format!("plan/{}", s.name), |b| {
            b.iter(|| black_box(call(&mut stack, s)))
        });
        let mut stack = PlannerStack::new(PlannerConfig::default());
        c.bench_function(&format!("solve/{}", s.name), |b| {
            b.iter_custom(|iters| {
                stack.take_solve_seconds();
                for _ in 0..iters {
                    black_box(call(&mut stack, s));
                }
                Duration::from_secs_f64(stack.take_solve_seconds())
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
