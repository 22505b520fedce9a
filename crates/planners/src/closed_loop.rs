//! The closed loop that every method shares: observe → scene graph →
//! plan → safety layer → LQR tracker → simulator step, once per 0.1 s tick.
//!
//! [`run`] drives a whole scenario with one [`EgoPlanner`]; [`ClosedLoop`]
//! exposes the same tick for drivers that decide between ticks (the
//! schedule interpreter), either with an [`EgoPlanner`] or with a closure
//! that sees the tick's [`PlanningInput`]. Both record a [`RunLog`] that
//! holds only simulation facts (no wall-clock times), so equal inputs give
//! bit-identical logs.

use crate::input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
use crate::safety::{Intervention, SafetyLayer};
use point_controller::LqrTracker;
use point_sim::behaviour::PlannerStatus;
use point_sim::{EgoCommand, SceneGraph, Simulation};
use serde::{Deserialize, Serialize};

/// What happened on one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickRecord {
    /// Step index at which the plan was made.
    pub step: u32,
    /// Simulation time (s).
    pub time: f64,
    /// Status the planner reported.
    pub status: PlannerStatus,
    /// The planner's solver figures and note.
    pub info: PlanInfo,
    /// Whether the safety layer replaced the plan.
    pub intervened: bool,
    /// The command sent to the simulator.
    pub command: EgoCommand,
}

/// The record of a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunLog {
    /// The planner's name.
    pub planner: String,
    /// One record per tick, in order.
    pub ticks: Vec<TickRecord>,
    /// Every safety intervention, in order.
    pub interventions: Vec<Intervention>,
}

/// Runs `planner` on `sim` until the scenario's horizon, with the safety
/// layer when given, tracking every plan with `tracker`.
pub fn run(
    sim: &mut Simulation,
    planner: &mut dyn EgoPlanner,
    mut safety: Option<&mut SafetyLayer>,
    tracker: &LqrTracker,
) -> RunLog {
    let mut log = RunLog {
        planner: planner.name(),
        ..RunLog::default()
    };
    while !sim.is_done() {
        let rec = tick_once(
            sim,
            &mut |input| planner.plan(input),
            safety.as_deref_mut(),
            tracker,
        );
        push(&mut log, rec);
    }
    log
}

/// One tick's record and intervention.
struct Tick {
    record: TickRecord,
    intervention: Option<Intervention>,
}

fn push(log: &mut RunLog, tick: Tick) {
    log.ticks.push(tick.record);
    log.interventions.extend(tick.intervention);
}

/// One tick's decision on a given input: what the planner reported, the
/// safety layer's intervention, and the command for the vehicle.
#[derive(Debug, Clone)]
pub struct Decision {
    /// Status the planner reported.
    pub status: PlannerStatus,
    /// The planner's solver figures and note.
    pub info: PlanInfo,
    /// The trajectory that was tracked (the safety layer's when it
    /// intervened).
    pub plan: Plan,
    /// The safety layer's intervention, if any.
    pub intervention: Option<Intervention>,
    /// The tracker's command.
    pub command: EgoCommand,
}

/// Plans with `plan_fn` on `input`, filters the plan through the safety
/// layer when given, and tracks it: the part of a tick that does not
/// depend on who simulates the world (this loop's [`Simulation`], or an
/// external simulator driven through `point_bench`'s driver).
pub fn decide(
    input: &PlanningInput<'_>,
    plan_fn: &mut dyn FnMut(&PlanningInput<'_>) -> Plan,
    safety: Option<&mut SafetyLayer>,
    tracker: &LqrTracker,
) -> Decision {
    let plan = plan_fn(input);
    let status = plan.status;
    let info = plan.info.clone();
    let (plan, intervention) = match safety {
        Some(layer) => {
            let out = layer.filter(plan, input);
            (out.plan, out.intervention)
        }
        None => (plan, None),
    };
    let obs = input.observation;
    let command = tracker.track(&obs.ego, obs.time, &plan.trajectory, input.vehicle);
    Decision {
        status,
        info,
        plan,
        intervention,
        command,
    }
}

/// Builds the tick's input, decides ([`decide`]) and steps the simulator.
fn tick_once(
    sim: &mut Simulation,
    plan_fn: &mut dyn FnMut(&PlanningInput<'_>) -> Plan,
    safety: Option<&mut SafetyLayer>,
    tracker: &LqrTracker,
) -> Tick {
    let map = sim.map().clone();
    let scenario = sim.scenario().clone();
    let vehicle = scenario.ego.vehicle;
    let obs = sim.latest().clone();
    let scene = SceneGraph::build(&map, &vehicle, &obs, &scenario.pois);
    let input = PlanningInput {
        map: &map,
        vehicle: &vehicle,
        observation: &obs,
        scene: &scene,
        route: &scenario.route,
        expert: scenario.expert.as_deref(),
    };
    let d = decide(&input, plan_fn, safety, tracker);
    sim.step(d.command);
    Tick {
        record: TickRecord {
            step: obs.step,
            time: obs.time,
            status: d.status,
            info: d.info,
            intervened: d.intervention.is_some(),
            command: d.command,
        },
        intervention: d.intervention,
    }
}

/// The closed loop driven one tick at a time. It owns the safety layer
/// (when used) and the tracker, and accumulates the [`RunLog`].
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    safety: Option<SafetyLayer>,
    tracker: LqrTracker,
    log: RunLog,
}

impl ClosedLoop {
    /// A loop with an optional safety layer and a tracker; `planner_name`
    /// labels the log.
    pub fn new(
        safety: Option<SafetyLayer>,
        tracker: LqrTracker,
        planner_name: impl Into<String>,
    ) -> Self {
        Self {
            safety,
            tracker,
            log: RunLog {
                planner: planner_name.into(),
                ..RunLog::default()
            },
        }
    }

    /// Runs one tick with `planner`. Returns the tick's record, or `None`
    /// when the scenario is already over (nothing is stepped then).
    pub fn tick(
        &mut self,
        sim: &mut Simulation,
        planner: &mut dyn EgoPlanner,
    ) -> Option<&TickRecord> {
        self.tick_with(sim, |input| planner.plan(input))
    }

    /// Runs one tick, planning with `plan_fn`, which sees this tick's
    /// input (scene graph included) and may decide what to run. Returns
    /// the tick's record, or `None` when the scenario is already over.
    pub fn tick_with(
        &mut self,
        sim: &mut Simulation,
        mut plan_fn: impl FnMut(&PlanningInput<'_>) -> Plan,
    ) -> Option<&TickRecord> {
        if sim.is_done() {
            return None;
        }
        let tick = tick_once(sim, &mut plan_fn, self.safety.as_mut(), &self.tracker);
        push(&mut self.log, tick);
        self.log.ticks.last()
    }

    /// The safety layer, if any.
    pub fn safety(&self) -> Option<&SafetyLayer> {
        self.safety.as_ref()
    }

    /// The log so far.
    pub fn log(&self) -> &RunLog {
        &self.log
    }

    /// Consumes the loop, returning its log.
    pub fn into_log(self) -> RunLog {
        self.log
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::IdmPlanner;
    use crate::safety::SafetyConfig;
    use point_controller::LqrConfig;
    use point_sim::lane_graph::straight_road;
    use point_sim::scenario::FORMAT_VERSION;
    use point_sim::{EgoSpec, EgoState, Pose, Scenario, TrafficMode, VehicleParams};
    use std::sync::Arc;

    fn sim() -> Simulation {
        let sc = Scenario {
            version: FORMAT_VERSION,
            name: "loop".into(),
            map: straight_road(2, 3.5, 400.0, 15.0),
            ego: EgoSpec {
                initial: EgoState::at(Pose::new(10.0, 0.4, 0.0), 5.0),
                vehicle: VehicleParams::PACIFICA,
            },
            agents: vec![],
            expert: None,
            route: vec![],
            duration: 3.0,
            pois: vec![],
            traffic_lights: vec![],
            stop_lines: vec![],
            metadata: Default::default(),
        };
        let map = Arc::new(sc.build_map().unwrap());
        Simulation::new(Arc::new(sc), map, TrafficMode::AsRecorded)
    }

    #[test]
    fn ticking_by_hand_equals_run() {
        let tracker = LqrTracker::new(LqrConfig::nuplan());
        let mut a = sim();
        let mut layer = SafetyLayer::new(SafetyConfig::default());
        let log_a = run(
            &mut a,
            &mut IdmPlanner::default(),
            Some(&mut layer),
            &tracker,
        );
        let mut b = sim();
        let mut lp = ClosedLoop::new(
            Some(SafetyLayer::new(SafetyConfig::default())),
            tracker,
            "idm",
        );
        let mut planner = IdmPlanner::default();
        let mut n = 0;
        while lp.tick(&mut b, &mut planner).is_some() {
            n += 1;
        }
        assert_eq!(n, 30);
        assert!(lp.tick(&mut b, &mut planner).is_none());
        assert_eq!(a.history(), b.history());
        assert_eq!(&log_a, lp.log());
        // One record per tick, stamped with the step it planned at, and
        // each command is the one the simulator applied.
        for (k, t) in log_a.ticks.iter().enumerate() {
            assert_eq!(t.step as usize, k);
            assert_eq!(t.command, a.history().commands[k]);
        }
        // The ego speeds up towards the 15 m/s limit and eases onto the
        // centerline from 0.4 m off.
        let last = a.latest();
        assert!(last.ego.v > 6.5 && last.ego.v <= 15.0, "{}", last.ego.v);
        assert!(last.ego.pose.y.abs() < 0.3, "{}", last.ego.pose.y);
    }

    #[test]
    fn tick_with_sees_the_scene_graph() {
        let tracker = LqrTracker::new(LqrConfig::nuplan());
        let mut s = sim();
        let mut lp = ClosedLoop::new(None, tracker, "closure");
        let mut planner = IdmPlanner::default();
        let mut lanes = Vec::new();
        lp.tick_with(&mut s, |input| {
            lanes.push(input.scene.lane_index());
            planner.plan(input)
        })
        .expect("not done");
        assert_eq!(lanes, vec![Some(0)]);
        assert_eq!(lp.log().ticks.len(), 1);
        assert!(lp.safety().is_none());
    }
}
