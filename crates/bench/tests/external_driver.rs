//! The external-simulator driver: it drives point's own simulator as any
//! outside simulator would (observations in, acceleration and steering
//! out), and it must then do what point's closed loop does.

use point_bench::external::{Driver, DriverConfig, DriverError, ExternalObservation};
use point_bench::method::{LlmSpec, Method};
use point_bench::scheduled::ScheduledPolicy;
use point_controller::{LqrConfig, LqrTracker};
use point_planners::closed_loop::ClosedLoop;
use point_planners::safety::{SafetyConfig, SafetyLayer};
use point_planners::{PlannerConfig, PlannerStack};
use point_schedule_dsl::checker::CheckedSchedule;
use point_schedule_dsl::{Context, Document, ScheduleRunner};
use point_sim::lane_graph::straight_road;
use point_sim::scenario::FORMAT_VERSION;
use point_sim::{
    AgentKind, EgoCommand, EgoSpec, EgoState, Pose, Scenario, Simulation, TrafficMode,
    VehicleParams,
};
use serde_json::json;

/// Three 3.5 m lanes, 20 m/s, the ego in the middle one at 15 m/s.
fn scenario(duration: f64) -> Scenario {
    road(3, 20.0, 3.5, 15.0, duration)
}

/// `lanes` 3.5 m lanes at `limit`, the ego at `y` and `v`.
fn road(lanes: usize, limit: f64, y: f64, v: f64, duration: f64) -> Scenario {
    Scenario {
        version: FORMAT_VERSION,
        name: "external".into(),
        map: straight_road(lanes, 3.5, 800.0, limit),
        ego: EgoSpec {
            initial: EgoState::at(Pose::new(20.0, y, 0.0), v),
            vehicle: VehicleParams::PACIFICA,
        },
        agents: vec![],
        expert: None,
        route: vec![],
        duration,
        pois: vec![],
        traffic_lights: vec![],
        stop_lines: vec![],
        metadata: Default::default(),
    }
}

/// The simulator's state as an outside simulator would describe it.
fn describe(sim: &Simulation, lanes: bool) -> ExternalObservation {
    let obs = sim.latest();
    let e = &obs.ego;
    let v = VehicleParams::PACIFICA;
    let lanes: Vec<serde_json::Value> = if lanes {
        sim.scenario()
            .map
            .lanes
            .iter()
            .map(|l| {
                json!({
                    "id": l.id.0,
                    "centerline": l.centerline.points().iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
                    "width": l.width,
                    "speed_limit": l.speed_limit,
                    "left": l.left.map(|i| i.0),
                    "right": l.right.map(|i| i.0),
                })
            })
            .collect()
    } else {
        vec![]
    };
    let vehicles: Vec<serde_json::Value> = obs
        .agents
        .iter()
        .map(|a| {
            json!({"id": a.id, "x": a.pose.x, "y": a.pose.y, "heading": a.pose.heading,
                        "speed": a.v, "length": a.length, "width": a.width})
        })
        .collect();
    serde_json::from_value(json!({
        "time": obs.time,
        "ego": {"x": e.pose.x, "y": e.pose.y, "heading": e.pose.heading, "speed": e.v,
                "yaw_rate": e.v * e.steer.tan() / v.wheelbase, "reference": "rear_axle"},
        "lanes": lanes,
        "vehicles": vehicles,
    }))
    .expect("a well-formed observation")
}

fn drive(driver: &mut Driver, sim: &mut Simulation) -> Vec<EgoCommand> {
    driver.reset(&describe(sim, true)).expect("reset");
    let mut commands = Vec::new();
    while !sim.is_done() {
        let first = commands.is_empty();
        let c = driver.step(&describe(sim, first)).expect("step");
        let cmd = EgoCommand {
            accel: c.acceleration,
            steer_rate: c.steering_rate,
        };
        commands.push(cmd);
        sim.step(cmd);
    }
    commands
}

fn sim_of(s: Scenario) -> Simulation {
    Simulation::from_scenario(s, TrafficMode::AsRecorded).expect("valid scenario")
}

#[test]
fn a_rules_lane_change_reaches_the_left_lane_and_traces_its_steps() {
    let mut sim = sim_of(scenario(10.0));
    let mut driver = Driver::new(DriverConfig {
        instruction: Some("Please change to the left lane.".into()),
        llm: LlmSpec::Rules,
        ..DriverConfig::default()
    })
    .unwrap();
    drive(&mut driver, &mut sim);
    let interp = driver.interpretation().expect("interpreted");
    assert!(!interp.fallback);
    assert_eq!(interp.behaviours.len(), 1);
    assert_eq!(interp.behaviours[0].name(), "change_left");
    // The middle lane's centre is y = 3.5, the left lane's y = 7.0: the
    // ego ends there, straight, with no safety intervention.
    let end = sim.latest().ego;
    assert!((end.pose.y - 7.0).abs() < 0.3, "y = {}", end.pose.y);
    assert!(
        end.pose.heading.abs() < 0.02,
        "heading = {}",
        end.pose.heading
    );
    let trace = driver.trace();
    assert_eq!(trace.len(), 100);
    assert!(trace.iter().all(|t| !t.intervened));
    assert!(trace.iter().any(|t| t.planner == "change_left"));
    // Every tick of the change names the schedule step that emitted it,
    // and the step was entered with a recorded reason.
    let change: Vec<_> = trace
        .iter()
        .filter(|t| t.planner == "change_left")
        .collect();
    assert!(
        change
            .iter()
            .all(|t| t.active_step.as_deref() == Some("change_left_1"))
    );
    let entered = trace
        .iter()
        .flat_map(|t| &t.events)
        .filter(|e| format!("{e:?}").contains("Entered"))
        .count();
    assert!(entered >= 1);
}

#[test]
fn the_driver_issues_the_closed_loop_s_commands() {
    let text = std::fs::read_to_string(
        point_bench::dataset::location::repository_data_dir().join("../schedules/overtake.dsl"),
    )
    .expect("the shipped overtake schedule");
    let doc = Document::parse(
        "overtake.dsl",
        &text,
        point_schedule_dsl::document::Format::Text,
    )
    .expect("parses");
    // The schedule's own context: two lanes, the ego in the right one at
    // 20 m/s, a 30 m/s limit.
    let mut s = road(2, 30.0, 0.0, 20.0, 20.0);
    // A slow car 40 m ahead in the ego's lane, to overtake.
    s.agents = vec![point_sim::AgentSpec {
        id: 7,
        kind: AgentKind::Vehicle,
        length: 4.5,
        width: 1.9,
        policy: point_sim::AgentPolicy::LogReplay,
        recording: point_sim::Recording {
            start_step: 0,
            states: (0..=200)
                .map(|k| point_sim::AgentState {
                    pose: Pose::new(62.0 + 1.2 * k as f64, 0.0, 0.0),
                    v: 12.0,
                })
                .collect(),
        },
        idm: None,
    }];
    // The reference: point's own closed loop with the scheduled policy.
    let mut a = sim_of(s.clone());
    let ctx = Context::from_scenario(a.scenario(), a.map());
    let checked = CheckedSchedule::new(doc.schedule.clone(), &ctx).expect("checks");
    let mut lp = ClosedLoop::new(
        Some(SafetyLayer::new(SafetyConfig::default())),
        LqrTracker::new(LqrConfig::nuplan()),
        "ours",
    );
    let mut policy = ScheduledPolicy::new(
        ScheduleRunner::new(&checked, &ctx),
        PlannerStack::new(PlannerConfig::default()),
        0.0,
    );
    while let Some(tick) = lp.tick(&mut a, &mut policy) {
        policy.pending_intervention = tick
            .intervened
            .then(|| "safety layer: emergency deceleration".to_string());
    }
    // The same world, driven from outside.
    let mut b = sim_of(s);
    let mut driver = Driver::new(DriverConfig {
        schedule: Some(doc.schedule),
        method: Method::Ours { context: true },
        horizon: 20.0,
        ..DriverConfig::default()
    })
    .unwrap();
    let commands = drive(&mut driver, &mut b);
    let reference = &a.history().commands;
    assert_eq!(commands.len(), reference.len());
    for (k, (c, r)) in commands.iter().zip(reference).enumerate() {
        // The steering angle comes back through the yaw rate (atan of
        // tan): equal to rounding.
        assert!(
            (c.accel - r.accel).abs() < 1e-6 && (c.steer_rate - r.steer_rate).abs() < 1e-6,
            "tick {k}: {c:?} vs {r:?}"
        );
    }
    // And the overtake happened: the ego ends ahead of the slow car.
    let end = b.latest();
    let car = end.agents.iter().find(|x| x.id == 7).unwrap();
    assert!(
        end.ego.pose.x > car.pose.x + 5.0,
        "{} vs {}",
        end.ego.pose.x,
        car.pose.x
    );
}

#[test]
fn bad_observations_and_configurations_are_errors_that_say_where() {
    let sim = sim_of(scenario(5.0));
    let good = describe(&sim, true);
    let mut d = Driver::new(DriverConfig::default()).unwrap();
    assert!(matches!(d.step(&good), Err(DriverError::NotReset)));

    let mut nan = good.clone();
    nan.ego.x = f64::NAN;
    let e = d.reset(&nan).unwrap_err();
    assert!(e.to_string().contains("ego.x"), "{e}");

    let mut short = good.clone();
    short.lanes[1].centerline.truncate(1);
    let e = d.reset(&short).unwrap_err();
    assert!(e.to_string().contains("lanes[1].centerline"), "{e}");

    let mut dangling = good.clone();
    dangling.lanes[0].left = Some(99);
    let e = d.reset(&dangling).unwrap_err();
    assert!(e.to_string().starts_with("observation: lanes:"), "{e}");

    let mut no_lanes = good.clone();
    no_lanes.lanes.clear();
    assert!(
        d.reset(&no_lanes)
            .unwrap_err()
            .to_string()
            .contains("at least one lane")
    );

    let e = Driver::new(DriverConfig {
        method: Method::DiluPlusPlus,
        ..DriverConfig::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("needs point's own simulator"), "{e}");
    let e = Driver::new(DriverConfig {
        instruction: Some("overtake".into()),
        llm: LlmSpec::Oracle,
        ..DriverConfig::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("intents"), "{e}");
    // A good observation still works after the bad ones.
    d.reset(&good).unwrap();
    assert!(d.step(&good).is_ok());
}
