//! The [`Driver`]: one episode of an external simulator, reset on its
//! first observation and stepped once per 0.1 s tick.

use super::observation::{self, ExternalObservation, LaneObservation, ObservationError};
use crate::backends::{BackendError, Backends, SealedLabel};
use crate::interpretation::{self, Interpretation};
use crate::method::{LlmSpec, Method};
use crate::scheduled::ScheduledPolicy;
use point_controller::{LqrConfig, LqrTracker};
use point_planners::baselines::{IdmPlanner, PdmClosed, SinglePlanner};
use point_planners::closed_loop::decide;
use point_planners::safety::{SafetyConfig, SafetyLayer};
use point_planners::{EgoPlanner, PlannerConfig, PlannerStack, PlannerStatus, PlanningInput};
use point_schedule_dsl::ast::Schedule;
use point_schedule_dsl::checker::CheckedSchedule;
use point_schedule_dsl::diagnostic::{Diagnostic, Severity};
use point_schedule_dsl::intent::Intent;
use point_schedule_dsl::trace::TraceEvent;
use point_schedule_dsl::{Context, ScheduleRunner};
use point_sim::scenario::DT;
use point_sim::{
    EgoCommand, LaneGraph, Observation, PlannerCommand, Scenario, SceneGraph, VehicleParams,
};
use serde::Serialize;
use std::sync::Arc;

/// How a [`Driver`] decides.
#[derive(Debug, Clone)]
pub struct DriverConfig {
    /// The passenger's instruction (interpreted on `reset`).
    pub instruction: Option<String>,
    /// A schedule to run instead of interpreting an instruction.
    pub schedule: Option<Schedule>,
    /// The interpreter backend (`rules`, an LLM, or `oracle` with `label`).
    pub llm: LlmSpec,
    /// The model of URL backends.
    pub model: Option<String>,
    /// The method: `ours` (and `ours:no-context`), `single:<planner>`,
    /// `idm`, `pdm-closed` (baselines also as `<name>+safety`).
    pub method: Method,
    /// Modelled LLM latency (simulated s): the ego keeps its lane until
    /// the schedule arrives.
    pub latency: f64,
    /// What the instruction means, for the `oracle` backend: intents, a
    /// target speed (m/s) and a place.
    pub label: Option<(Vec<Intent>, Option<f64>, Option<String>)>,
    /// The episode's horizon (s), the checker's bound on timeouts.
    pub horizon: f64,
}

impl Default for DriverConfig {
    fn default() -> Self {
        Self {
            instruction: None,
            schedule: None,
            llm: LlmSpec::Rules,
            model: None,
            method: Method::Ours { context: true },
            latency: 0.0,
            label: None,
            horizon: 60.0,
        }
    }
}

/// Why the driver cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    /// The observation is malformed.
    #[error(transparent)]
    Observation(#[from] ObservationError),
    /// Its lanes do not form a map.
    #[error("observation: lanes: {0}")]
    Map(String),
    /// The configuration is not usable.
    #[error("{0}")]
    Config(String),
    /// The given schedule does not pass the checker in this scene.
    #[error("the schedule does not pass the checker: {}", summary(.0))]
    Schedule(Vec<Diagnostic>),
    /// The LLM backend could not be set up.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// `step` before `reset`.
    #[error("step() before reset(): reset the driver with the episode's first observation")]
    NotReset,
}

fn summary(d: &[Diagnostic]) -> String {
    d.iter()
        .filter(|d| d.severity == Severity::Error)
        .map(|d| format!("{} {}", d.code, d.message))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The driver's answer for one tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Control {
    /// Acceleration (m/s²).
    pub acceleration: f64,
    /// Steering angle to apply now (rad, positive turns left): the
    /// current angle advanced by one tick of the commanded rate.
    pub steering: f64,
    /// The commanded steering rate (rad/s), for simulators that take it.
    pub steering_rate: f64,
}

/// One tick, as the driver decided it: what traces the command back to
/// the schedule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DriverTick {
    /// Tick number, from 0.
    pub step: u32,
    /// Time since reset (s).
    pub time: f64,
    /// The planner that ran.
    pub planner: String,
    /// The planner command it ran.
    pub command: Option<PlannerCommand>,
    /// The schedule step that emitted it (`ours`).
    pub active_step: Option<String>,
    /// The planner's status.
    pub status: PlannerStatus,
    /// Whether the safety layer replaced the plan.
    pub intervened: bool,
    /// Why it did.
    pub intervention: Option<String>,
    /// The interpreter's events of this tick (steps entered and left with
    /// their trigger values, guards, timeouts).
    pub events: Vec<TraceEvent>,
    /// The answer.
    pub control: Control,
}

enum Policy {
    Scheduled(Box<ScheduledPolicy>),
    Planner(Box<dyn EgoPlanner>),
}

struct Episode {
    map: Arc<LaneGraph>,
    lanes: Vec<LaneObservation>,
    scenario: Scenario,
    vehicle: VehicleParams,
    policy: Policy,
    safety: Option<SafetyLayer>,
    tracker: LqrTracker,
    t0: f64,
    step: u32,
    last: EgoCommand,
    last_steer: f64,
    events_seen: usize,
    ticks: Vec<DriverTick>,
}

/// point's stack driving an external simulator. See the module docs.
pub struct Driver {
    config: DriverConfig,
    backends: Backends,
    episode: Option<Episode>,
    interpretation: Option<Interpretation>,
}

impl std::fmt::Debug for Driver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Driver")
            .field("config", &self.config)
            .field("reset", &self.episode.is_some())
            .finish()
    }
}

/// The methods that can drive an external simulator: those that plan from
/// the current observation alone.
fn supported(method: Method) -> Result<(), DriverError> {
    match method {
        Method::Ours { .. } | Method::Single(_) | Method::Idm { .. } | Method::PdmClosed { .. } => {
            Ok(())
        }
        m => Err(DriverError::Config(format!(
            "method `{m}` needs point's own simulator (a logged expert or the LLM inside the loop); the driver runs ours, ours:no-context, single:<planner>, idm and pdm-closed (also +safety)"
        ))),
    }
}

impl Driver {
    /// A driver; LLM backends are set up now (a `local` one starts its
    /// server).
    pub fn new(config: DriverConfig) -> Result<Driver, DriverError> {
        supported(config.method)?;
        if config.instruction.is_some() && config.schedule.is_some() {
            return Err(DriverError::Config(
                "give an instruction or a schedule, not both".into(),
            ));
        }
        if config.llm == LlmSpec::Oracle && config.label.is_none() && config.instruction.is_some() {
            return Err(DriverError::Config(
                "the oracle backend needs the instruction's intents (intents=...)".into(),
            ));
        }
        if !(config.latency.is_finite() && config.latency >= 0.0) {
            return Err(DriverError::Config(format!(
                "latency must be a non-negative number of seconds, got {}",
                config.latency
            )));
        }
        let backends = Backends::new(std::slice::from_ref(&config.llm), config.model.as_deref())?;
        Ok(Driver {
            config,
            backends,
            episode: None,
            interpretation: None,
        })
    }

    /// Starts an episode on its first observation: builds the map,
    /// interprets the instruction (or checks the given schedule) in this
    /// scene, and resets the planners. Returns the interpretation (`None`
    /// for a given schedule or a method that reads no text).
    pub fn reset(
        &mut self,
        obs: &ExternalObservation,
    ) -> Result<Option<&Interpretation>, DriverError> {
        self.episode = None;
        self.interpretation = None;
        let vehicle = obs.ego.vehicle()?;
        let ego = obs.ego.state(&vehicle, 0.0, 0.0, 0.0)?;
        let spec = observation::map_spec(&obs.lanes)?;
        let map = LaneGraph::new(spec.clone()).map_err(|e| DriverError::Map(e.to_string()))?;
        let pois = observation::places(&obs.places, &map)?;
        let scenario = observation::scenario(spec, ego, vehicle, pois, self.config.horizon);
        let agents = observation::agents(&obs.vehicles)?;
        let first = Observation {
            step: 0,
            time: 0.0,
            ego,
            agents,
        };
        let scene = SceneGraph::build(&map, &vehicle, &first, &scenario.pois);
        let ctx = Context::from_scenario(&scenario, &map);
        let method = self.config.method;
        let policy = match method {
            Method::Ours { context } => {
                let runner = match (&self.config.schedule, &self.config.instruction) {
                    (Some(schedule), _) => {
                        let checked = CheckedSchedule::new(schedule.clone(), &ctx)
                            .map_err(DriverError::Schedule)?;
                        ScheduleRunner::new(&checked, &ctx)
                    }
                    (None, Some(text)) => {
                        let label = match &self.config.label {
                            Some((intents, speed, place)) => {
                                SealedLabel::stated(intents.clone(), *speed, place.clone())
                            }
                            None => SealedLabel::stated(Vec::new(), None, None),
                        };
                        let (checked, interp) = interpretation::interpret(
                            text,
                            &label,
                            &self.config.llm,
                            &self.backends,
                            &scene,
                            &ctx,
                            context,
                        );
                        self.interpretation = Some(interp);
                        match checked.as_ref() {
                            Some(c) => ScheduleRunner::new(c, &ctx),
                            None => ScheduleRunner::keep_lane(),
                        }
                    }
                    (None, None) => ScheduleRunner::keep_lane(),
                };
                Policy::Scheduled(Box::new(ScheduledPolicy::new(
                    runner,
                    PlannerStack::new(PlannerConfig::default()),
                    self.config.latency,
                )))
            }
            Method::Single(kind) => Policy::Planner(Box::new(SinglePlanner::new(
                crate::runner::single_command(kind),
                PlannerConfig::default(),
            ))),
            Method::Idm { .. } => Policy::Planner(Box::new(IdmPlanner::new(Default::default()))),
            _ => Policy::Planner(Box::new(PdmClosed::default())),
        };
        self.episode = Some(Episode {
            map: Arc::new(map),
            lanes: obs.lanes.clone(),
            scenario,
            vehicle,
            policy,
            safety: method
                .safety_layer()
                .then(|| SafetyLayer::new(SafetyConfig::default())),
            tracker: LqrTracker::new(LqrConfig::nuplan()),
            t0: obs.time,
            step: 0,
            last: EgoCommand::default(),
            last_steer: 0.0,
            events_seen: 0,
            ticks: Vec::new(),
        });
        Ok(self.interpretation.as_ref())
    }

    /// Decides one tick on `obs`: the acceleration and steering to apply
    /// for the next 0.1 s.
    pub fn step(&mut self, obs: &ExternalObservation) -> Result<Control, DriverError> {
        let ep = self.episode.as_mut().ok_or(DriverError::NotReset)?;
        if !obs.lanes.is_empty() && obs.lanes != ep.lanes {
            let spec = observation::map_spec(&obs.lanes)?;
            let map = LaneGraph::new(spec.clone()).map_err(|e| DriverError::Map(e.to_string()))?;
            ep.scenario.pois = observation::places(&obs.places, &map)?;
            ep.scenario.map = spec;
            ep.map = Arc::new(map);
            ep.lanes = obs.lanes.clone();
        }
        let ego = obs.ego.state(
            &ep.vehicle,
            ep.last_steer,
            ep.last.accel,
            ep.last.steer_rate,
        )?;
        let now = Observation {
            step: ep.step,
            time: obs.time - ep.t0,
            ego,
            agents: observation::agents(&obs.vehicles)?,
        };
        let scene = SceneGraph::build(&ep.map, &ep.vehicle, &now, &ep.scenario.pois);
        let input = PlanningInput {
            map: &ep.map,
            vehicle: &ep.vehicle,
            observation: &now,
            scene: &scene,
            route: &ep.scenario.route,
            expert: None,
        };
        let decision = match &mut ep.policy {
            Policy::Scheduled(p) => {
                decide(&input, &mut |i| p.plan(i), ep.safety.as_mut(), &ep.tracker)
            }
            Policy::Planner(p) => {
                decide(&input, &mut |i| p.plan(i), ep.safety.as_mut(), &ep.tracker)
            }
        };
        let intervention = decision
            .intervention
            .as_ref()
            .map(|i| format!("{:?}", i.reason));
        let (planner, command, active_step, events) = match &mut ep.policy {
            Policy::Scheduled(p) => {
                p.pending_intervention = intervention
                    .as_ref()
                    .map(|_| "safety layer: emergency deceleration".to_string());
                let trace = p.runner().trace();
                let events = trace.events[ep.events_seen..].to_vec();
                ep.events_seen = trace.events.len();
                let last = p.last_planner_command();
                (
                    last.map_or("keep_lane", |c| c.behaviour().name())
                        .to_string(),
                    last,
                    trace.ticks.last().and_then(|t| t.active.clone()),
                    events,
                )
            }
            Policy::Planner(p) => (p.name(), None, None, Vec::new()),
        };
        let cmd = decision.command;
        let steering =
            (ego.steer + cmd.steer_rate * DT).clamp(-ep.vehicle.max_steer, ep.vehicle.max_steer);
        let control = Control {
            acceleration: cmd.accel,
            steering,
            steering_rate: cmd.steer_rate,
        };
        ep.ticks.push(DriverTick {
            step: ep.step,
            time: now.time,
            planner,
            command,
            active_step,
            status: decision.status,
            intervened: decision.intervention.is_some(),
            intervention,
            events,
            control,
        });
        ep.last = cmd;
        ep.last_steer = steering;
        ep.step += 1;
        Ok(control)
    }

    /// The episode's ticks so far.
    pub fn trace(&self) -> &[DriverTick] {
        self.episode.as_ref().map_or(&[], |e| &e.ticks)
    }

    /// The interpretation of the instruction at reset.
    pub fn interpretation(&self) -> Option<&Interpretation> {
        self.interpretation.as_ref()
    }

    /// The configuration.
    pub fn config(&self) -> &DriverConfig {
        &self.config
    }
}
