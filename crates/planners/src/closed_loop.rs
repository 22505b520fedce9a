//! The closed loop that every method shares: observe → scene graph →
//! plan → safety layer → LQR tracker → simulator step, once per 0.1 s tick.
//!
//! [`run`] drives a whole scenario with one [`EgoPlanner`]; [`ClosedLoop`]
//! exposes the same tick for drivers that decide between ticks (the
//! schedule interpreter), either with an [`EgoPlanner`] or with a closure
//! that sees the tick's [`PlanningInput`]. Both record a [`RunLog`] that
//! holds only simulation facts (no wall-clock times), so equal inputs give
//! bit-identical logs.

use crate::command::PlannerStatus;
use crate::input::{EgoPlanner, Plan, PlanInfo, PlanningInput};
use crate::safety::{Intervention, SafetyLayer};
use point_controller::LqrTracker;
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
        let rec = tick_once(sim, &mut |input| planner.plan(input), safety.as_deref_mut(), tracker);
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

/// Builds the tick's input, plans with `plan_fn`, filters, tracks and
/// steps the simulator.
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
    let plan = plan_fn(&input);
    let status = plan.status;
    let info = plan.info.clone();
    let (plan, intervention) = match safety {
        Some(layer) => {
            let out = layer.filter(plan, &input);
            (out.plan, out.intervention)
        }
        None => (plan, None),
    };
    let command = tracker.track(&obs.ego, obs.time, &plan.trajectory, &vehicle);
    sim.step(command);
    Tick {
        record: TickRecord {
            step: obs.step,
            time: obs.time,
            status,
            info,
            intervened: intervention.is_some(),
            command,
        },
        intervention,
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
    pub fn new(safety: Option<SafetyLayer>, tracker: LqrTracker, planner_name: impl Into<String>) -> Self {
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
    pub fn tick(&mut self, sim: &mut Simulation, planner: &mut dyn EgoPlanner) -> Option<&TickRecord> {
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
