//! Mode I (planner configuration): `mode1`.
//!
//! One `configure(instruction, scene)` call on the first tick's scene sets
//! the planner parameters for the whole drive; they take effect after the
//! modelled latency (the ego keeps its lane at the speed limit until then).
//! The configuration ([`point_llm_client::paradigms::PlannerConfig`]) is
//! run as a fixed policy over the [`PlannerStack`]:
//!
//! 1. **Target lane.** One lane change at a time toward `target_lane`
//!    (`|target − start lane|` changes, each a new planner episode, started
//!    when the previous one reports Done), at `target_speed` if given.
//! 2. **Then the speed.** `stop`: decelerate to 0 at [`DECEL`], at the
//!    `stop_at` point of interest when it names one (its world point,
//!    projected by the planner onto the lane), and stay stopped.
//!    Otherwise, with a `target_speed` more than [`SPEED_MARGIN`] above the
//!    speed when the configuration arrived: accelerate to it at [`ACCEL`];
//!    that much below: decelerate to it; then keep lane at it. Without a
//!    target speed: keep lane at the limit.
//! 3. **Time headway.** `time_headway` is the lane keeper's headway
//!    (`PlannerCommand::KeepLane::headway`) in the keep-lane phase. The
//!    lane-change and speed-change commands have no headway parameter:
//!    there it is ignored (their own defaults apply).
//!
//! `predicted` is the behaviour sequence the configuration implies: the
//! lane changes, then `accelerate` / `decelerate` for the speed phase
//! (`decelerate` for a stop), or `keep_lane` when it implies nothing else.
//! This is Mode I's known limit: a configuration has no order, so
//! sequences that leave a lane and come back (an overtake: change_left,
//! accelerate, change_right) cannot be expressed: the target lane is where
//! the drive ends.

use crate::drive::Drive;
use crate::llm_spec::LlmSpec;
use point_llm_client::paradigms::PlannerConfig as ModeConfig;
use point_planners::{
    EgoPlanner, Plan, PlannerCommand, PlannerConfig, PlannerStack, PlannerStatus, PlanningInput,
};
use point_schedule_dsl::{Behaviour, Context};
use point_sim::Vec2;
use std::collections::BTreeMap;

/// Acceleration of the speed phase (m/s²), as in compiled schedules.
pub const ACCEL: f64 = 1.5;
/// Deceleration of the speed phase and of a stop (m/s²).
pub const DECEL: f64 = 2.0;
/// A target speed this close (m/s) to the speed at arrival needs no
/// speed change, only lane keeping at it.
pub const SPEED_MARGIN: f64 = 0.5;

/// The speed phase of a configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
enum SpeedPhase {
    /// Keep lane at the speed (`None`: the limit).
    Keep(Option<f64>),
    /// Accelerate to the speed, then keep it.
    Accelerate(f64),
    /// Decelerate to the speed, then keep it.
    Decelerate(f64),
    /// Stop, optionally at a world point, and stay stopped.
    Stop(Option<Vec2>),
}

/// A configuration turned into its phases: lane changes (positive: to the
/// left), then the speed phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode1Plan {
    changes: i64,
    speed: SpeedPhase,
    target_speed: Option<f64>,
    headway: Option<f64>,
}

impl Mode1Plan {
    /// The phases of `config` for an ego in lane `ego_lane` at `speed`,
    /// with `stop_at` resolved to a world point by the caller.
    pub fn new(config: &ModeConfig, ego_lane: usize, speed: f64, stop_at: Option<Vec2>) -> Self {
        let changes = config.target_lane.map_or(0, |t| t as i64 - ego_lane as i64);
        let target_speed = config.target_speed.filter(|v| v.is_finite() && *v >= 0.0);
        let phase = if config.stop {
            SpeedPhase::Stop(stop_at)
        } else {
            match target_speed {
                Some(v) if v > speed + SPEED_MARGIN => SpeedPhase::Accelerate(v),
                Some(v) if v < speed - SPEED_MARGIN => SpeedPhase::Decelerate(v),
                v => SpeedPhase::Keep(v),
            }
        };
        Self {
            changes,
            speed: phase,
            target_speed: if config.stop { None } else { target_speed },
            headway: config.time_headway,
        }
    }

    /// The behaviour sequence the plan implies (see the module docs).
    pub fn behaviours(&self) -> Vec<Behaviour> {
        let change = if self.changes > 0 {
            Behaviour::ChangeLeft
        } else {
            Behaviour::ChangeRight
        };
        let mut out: Vec<Behaviour> =
            std::iter::repeat_n(change, self.changes.unsigned_abs() as usize).collect();
        match self.speed {
            SpeedPhase::Accelerate(_) => out.push(Behaviour::Accelerate),
            SpeedPhase::Decelerate(_) | SpeedPhase::Stop(_) => out.push(Behaviour::Decelerate),
            SpeedPhase::Keep(_) => {}
        }
        if out.is_empty() {
            out.push(Behaviour::KeepLane);
        }
        out
    }
}

/// The Mode I policy: a [`Mode1Plan`] arriving at a simulated time, run
/// over a planner stack.
pub struct Mode1Policy {
    stack: PlannerStack,
    arrival: f64,
    plan: Mode1Plan,
    changes_done: u64,
    speed_done: bool,
    /// Ticks per planner kind.
    pub planner_ticks: BTreeMap<String, u32>,
}

impl Mode1Policy {
    /// A policy running `plan` from simulated time `arrival` (s).
    pub fn new(config: PlannerConfig, plan: Mode1Plan, arrival: f64) -> Self {
        Self {
            stack: PlannerStack::new(config),
            arrival,
            plan,
            changes_done: 0,
            speed_done: false,
            planner_ticks: BTreeMap::new(),
        }
    }

    /// Lane changes completed so far.
    pub fn changes_done(&self) -> u64 {
        self.changes_done
    }

    fn command(&self) -> PlannerCommand {
        let p = &self.plan;
        if self.changes_done < p.changes.unsigned_abs() {
            return if p.changes > 0 {
                PlannerCommand::ChangeLeft {
                    target_speed: p.target_speed,
                }
            } else {
                PlannerCommand::ChangeRight {
                    target_speed: p.target_speed,
                }
            };
        }
        let keep = |v: Option<f64>| PlannerCommand::KeepLane {
            target_speed: v,
            headway: p.headway,
        };
        match p.speed {
            SpeedPhase::Stop(at) => PlannerCommand::Decelerate {
                target_speed: 0.0,
                decel: DECEL,
                stop_at: at,
            },
            SpeedPhase::Keep(v) => keep(v),
            SpeedPhase::Accelerate(v) if !self.speed_done => PlannerCommand::Accelerate {
                target_speed: v,
                accel: ACCEL,
            },
            SpeedPhase::Decelerate(v) if !self.speed_done => PlannerCommand::Decelerate {
                target_speed: v,
                decel: DECEL,
                stop_at: None,
            },
            SpeedPhase::Accelerate(v) | SpeedPhase::Decelerate(v) => keep(Some(v)),
        }
    }
}

impl EgoPlanner for Mode1Policy {
    fn name(&self) -> String {
        "mode1".into()
    }

    fn plan(&mut self, input: &PlanningInput<'_>) -> Plan {
        let configured = input.observation.time + 1e-9 >= self.arrival;
        let cmd = if configured {
            self.command()
        } else {
            PlannerCommand::KEEP_LANE
        };
        let plan = self.stack.plan(&cmd, input);
        *self
            .planner_ticks
            .entry(cmd.behaviour().name().to_string())
            .or_default() += 1;
        if configured && plan.status == PlannerStatus::Done {
            match cmd {
                PlannerCommand::ChangeLeft { .. } | PlannerCommand::ChangeRight { .. } => {
                    self.changes_done += 1;
                    // The next change (same command) is a new episode.
                    self.stack.reset();
                }
                PlannerCommand::Accelerate { .. } => self.speed_done = true,
                PlannerCommand::Decelerate { target_speed, .. } if target_speed > 0.0 => {
                    self.speed_done = true
                }
                _ => {}
            }
        }
        plan
    }
}

/// Runs `mode1` for one pair (see the module docs).
pub(crate) fn drive(d: &mut Drive<'_>) -> Result<(), String> {
    let llm = d.llm.cloned().unwrap_or(LlmSpec::Oracle);
    let scene0 = d.first_scene();
    let paradigm = d.backends.paradigm(&llm, d.label);
    let r = d
        .backends
        .block_on(paradigm.configure(&d.view.instruction, &scene0));
    let ctx = Context::from_scenario(d.scenario, d.map);
    let stop_at = r
        .output
        .stop_at
        .as_deref()
        .and_then(|name| ctx.poi(name))
        .and_then(|p| p.world);
    let ego_lane = scene0.lane_index().unwrap_or(d.view.ego_lane);
    let plan = Mode1Plan::new(&r.output, ego_lane, scene0.ego.speed, stop_at);
    let latency = d.applied_latency(&r.calls);
    let intents = crate::recognition::intents_of_config(&r.output, ego_lane, scene0.ego.speed);
    d.record_paradigm(plan.behaviours(), intents, &r, latency);
    let mut policy = Mode1Policy::new(PlannerConfig::default(), plan, latency);
    while d.lp.tick(d.sim, &mut policy).is_some() {}
    d.trace.steps_entered = (0..policy.changes_done())
        .map(|i| format!("lane_change_{}", i + 1))
        .collect();
    d.trace.outcome = if policy.changes_done() < plan.changes.unsigned_abs() {
        "lane changes pending".into()
    } else {
        "configured".into()
    };
    d.trace.planner_ticks = policy.planner_ticks.clone();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(lane: Option<u32>, speed: Option<f64>, stop: bool) -> ModeConfig {
        ModeConfig {
            target_speed: speed,
            time_headway: None,
            target_lane: lane,
            stop,
            stop_at: None,
            rationale: String::new(),
        }
    }

    #[test]
    fn implied_behaviours() {
        use Behaviour as B;
        // Pull over from lane 2: two changes right, then a stop.
        let p = Mode1Plan::new(&config(Some(0), None, true), 2, 15.0, None);
        assert_eq!(
            p.behaviours(),
            [B::ChangeRight, B::ChangeRight, B::Decelerate]
        );
        // Faster than now by more than the margin: accelerate.
        let p = Mode1Plan::new(&config(Some(2), Some(20.0), false), 1, 15.0, None);
        assert_eq!(p.behaviours(), [B::ChangeLeft, B::Accelerate]);
        // Within the margin: nothing but lane keeping.
        let p = Mode1Plan::new(&config(None, Some(15.3), false), 1, 15.0, None);
        assert_eq!(p.behaviours(), [B::KeepLane]);
        let p = Mode1Plan::new(&config(None, Some(8.0), false), 1, 15.0, None);
        assert_eq!(p.behaviours(), [B::Decelerate]);
        // An overtake's configuration ends in the start lane: inexpressible.
        let p = Mode1Plan::new(&config(Some(1), None, false), 1, 15.0, None);
        assert_eq!(p.behaviours(), [B::KeepLane]);
    }
}
