//! Time per planning call of each of the five MPC planners, and the bare
//! Clarabel solve time inside it, so the overhead ratio is visible.
//!
//! For every scene two criterion benchmarks run: `plan/<scene>` times the
//! whole `PlannerStack::plan` call, `solve/<scene>` reports only the time
//! Clarabel spent in `solve()` during those calls (its own timer, summed
//! over the call's QPs). A summary table is printed first: medians over
//! 2000 calls of the wall time, the thread CPU time (which the 2 shared
//! cores' other load does not inflate), the Clarabel solve time and the
//! overhead ratio wall/solve, and the same call with Clarabel's default
//! settings, for the cost of the tuning.

use criterion::{Criterion, criterion_group, criterion_main};
use point_planners::{PlannerCommand, PlannerConfig, PlannerStack, PlanningInput, SolverSettings};
use point_sim::lane_graph::{road_from_reference, straight_road};
use point_sim::polyline::Polyline;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, AgentPolicy, AgentSpec, AgentState, EgoSpec, EgoState, LaneGraph, LaneId, MapSpec,
    Observation, Pose, Recording, Scenario, SceneGraph, Simulation, TrafficMode, Vec2,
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
        traffic_lights: vec![],
        stop_lines: vec![],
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
        let mut ego = EgoState::at(p, 15.0);
        // Steering for the 200 m radius, as when driving it.
        ego.steer = (EGO.wheelbase / 200.0f64).atan();
        ego
    };
    let centre = 100.0 + EGO.rear_axle_to_center;
    vec![
        scene(
            "keep_lane",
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
            move |m| {
                vec![
                    car(1, m, 2, centre + 40.0, 15.0),
                    car(2, m, 2, centre - 40.0, 15.0),
                ]
            },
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

/// CPU time of the calling thread (s): unlike wall time it does not count
/// the time other processes hold the core.
fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Medians over `calls` planning calls.
struct Figures {
    /// Wall time per call (µs).
    wall: f64,
    /// Thread CPU time per call (µs).
    cpu: f64,
    /// Clarabel `solve()` wall time per call (µs).
    solve: f64,
    /// QPs and interior-point iterations per call.
    qps: u32,
    iterations: u32,
}

fn measure(settings: SolverSettings, s: &Scene, calls: usize) -> Figures {
    let mut stack = PlannerStack::new(PlannerConfig {
        solver: settings,
        ..PlannerConfig::default()
    });
    for _ in 0..50 {
        call(&mut stack, s);
    }
    stack.take_solve_seconds();
    let mut wall = Vec::with_capacity(calls);
    let mut cpu = Vec::with_capacity(calls);
    let mut solve = Vec::with_capacity(calls);
    let (mut qps, mut iterations) = (0, 0);
    for _ in 0..calls {
        let c0 = thread_cpu_seconds();
        let t = Instant::now();
        let plan = black_box(call(&mut stack, s));
        wall.push(t.elapsed().as_secs_f64() * 1e6);
        cpu.push((thread_cpu_seconds() - c0) * 1e6);
        solve.push(stack.take_solve_seconds() * 1e6);
        qps = plan.info.qp_solves;
        iterations = plan.info.qp_iterations;
        assert!(
            plan.info.qp_failures.is_empty(),
            "{}: {:?}",
            s.name,
            plan.info.qp_failures
        );
    }
    Figures {
        wall: median(&mut wall),
        cpu: median(&mut cpu),
        solve: median(&mut solve),
        qps,
        iterations,
    }
}

fn summary(scenes: &[Scene]) {
    println!(
        "\n{:<22} {:>4} {:>5} {:>9} {:>9} {:>9} {:>10} | {:>17}",
        "planner call",
        "QPs",
        "iters",
        "wall µs",
        "cpu µs",
        "solve µs",
        "wall/solve",
        "Clarabel defaults"
    );
    for s in scenes {
        let t = measure(SolverSettings::TUNED, s, 2000);
        let d = measure(SolverSettings::CLARABEL_DEFAULT, s, 500);
        println!(
            "{:<22} {:>4} {:>5} {:>9.1} {:>9.1} {:>9.1} {:>9.2}x | {:>7.1} µs {:>3} it",
            s.name,
            t.qps,
            t.iterations,
            t.wall,
            t.cpu,
            t.solve,
            t.wall / t.solve,
            d.wall,
            d.iterations
        );
    }
    println!();
}

fn bench(c: &mut Criterion) {
    let scenes = scenes();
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
