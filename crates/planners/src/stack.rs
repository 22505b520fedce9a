//! The planner stack: dispatches a [`PlannerCommand`] to one of the five
//! planners and keeps their state across ticks.
//!
//! The stack is stateful. It remembers the command it ran last tick; while
//! the same command keeps coming it continues that command's episode (the
//! lane change's original and target lanes and phase, the speed at which an
//! Accelerate or Decelerate started, whether its goal was reached). A
//! different command — any parameter differing — starts a new episode.
//!
//! Every call returns a trajectory: when a QP fails its fallback is used and
//! the failure is listed in [`PlanInfo::qp_failures`]; when the ego is off
//! the map, or the configuration was rejected, the plan is a straight
//! jerk-limited stop with status Blocked and the reason in the note.

use crate::config::{ConfigError, PlannerConfig};
use crate::in_lane::Core;
use crate::lane_change::{ChangePhase, LaneChange};
use crate::speed_change::SpeedChange;
use crate::{Plan, PlanInfo, PlanningInput, fallback, keep_lane};
use point_sim::behaviour::{PlannerCommand, PlannerStatus};
use point_sim::{LaneId, LaneSlot};

#[derive(Debug, Clone)]
enum Episode {
    KeepLane,
    Change(LaneChange),
    Speed(SpeedChange),
}

/// The five MPC planners behind one call.
///
/// ```no_run
/// # use point_planners::{PlannerStack, PlannerConfig, PlannerCommand, PlanningInput};
/// # fn tick(input: &PlanningInput<'_>) {
/// let mut stack = PlannerStack::new(PlannerConfig::default());
/// let plan = stack.plan(&PlannerCommand::ChangeLeft { target_speed: None }, input);
/// // plan.trajectory: rear-axle, 0.1 s apart over 4 s from input.observation.time
/// // plan.status: Blocked while the gap is unsafe, Running, then Done
/// # }
/// ```
#[derive(Debug)]
pub struct PlannerStack {
    core: Result<Core, ConfigError>,
    config: PlannerConfig,
    active: Option<(PlannerCommand, Episode)>,
}

impl PlannerStack {
    /// A stack with `config`. An invalid configuration does not panic: every
    /// plan is then the fallback stop, with the error in the note (use
    /// [`PlannerStack::try_new`] to get the error at once).
    pub fn new(config: PlannerConfig) -> Self {
        Self {
            core: Core::new(config),
            config,
            active: None,
        }
    }

    /// A stack with `config`, or why it cannot be built.
    pub fn try_new(config: PlannerConfig) -> Result<Self, ConfigError> {
        Ok(Self {
            core: Ok(Core::new(config)?),
            config,
            active: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// Forgets the running episode; the next call starts afresh.
    pub fn reset(&mut self) {
        self.active = None;
    }

    /// The phase of the running lane change, if one is running.
    pub fn lane_change_phase(&self) -> Option<ChangePhase> {
        match &self.active {
            Some((_, Episode::Change(c))) => Some(c.phase()),
            _ => None,
        }
    }

    /// The original and target lanes of the running lane change.
    pub fn lane_change_lanes(&self) -> Option<(Option<LaneId>, Option<LaneId>)> {
        match &self.active {
            Some((_, Episode::Change(c))) => Some((c.original(), c.target())),
            _ => None,
        }
    }

    /// Clarabel's own solve time summed over the calls since the last call
    /// of this method (s). Benchmarks use it to separate the bare solves
    /// from the planning overhead; it never enters a plan.
    pub fn take_solve_seconds(&mut self) -> f64 {
        self.core
            .as_mut()
            .map_or(0.0, |c| c.mpc.take_solve_seconds())
    }

    /// Plans one tick for `cmd`. The returned trajectory is remembered: the
    /// next call continues from it while the ego follows it (see
    /// [`crate::mpc::Stitching`]).
    pub fn plan(&mut self, cmd: &PlannerCommand, input: &PlanningInput<'_>) -> Plan {
        let plan = self.dispatch(cmd, input);
        if let Ok(core) = &mut self.core {
            let planned = plan
                .info
                .note
                .as_deref()
                .is_none_or(|n| !n.starts_with(STOP_NOTE));
            core.mpc.remember(planned.then_some(&plan.trajectory));
        }
        plan
    }

    fn dispatch(&mut self, cmd: &PlannerCommand, input: &PlanningInput<'_>) -> Plan {
        let same = self
            .active
            .as_ref()
            .is_some_and(|(c, _)| same_command(c, cmd));
        if !same {
            let episode = match cmd {
                PlannerCommand::KeepLane { .. } => Episode::KeepLane,
                PlannerCommand::ChangeLeft { .. } => {
                    Episode::Change(LaneChange::new(LaneSlot::Left))
                }
                PlannerCommand::ChangeRight { .. } => {
                    Episode::Change(LaneChange::new(LaneSlot::Right))
                }
                PlannerCommand::Accelerate { .. } | PlannerCommand::Decelerate { .. } => {
                    Episode::Speed(SpeedChange::default())
                }
            };
            self.active = Some((*cmd, episode));
        }
        let core = match &mut self.core {
            Ok(core) => core,
            Err(e) => return stop_plan(&self.config, input, format!("{STOP_NOTE}{e}")),
        };
        let ego = &input.observation.ego;
        let finite = [
            ego.pose.x,
            ego.pose.y,
            ego.pose.heading,
            ego.v,
            ego.a,
            ego.steer,
            input.observation.time,
        ]
        .iter()
        .all(|x| x.is_finite());
        if !finite {
            return stop_plan(
                &self.config,
                input,
                format!("{STOP_NOTE}ego state or time not finite"),
            );
        }
        let Some(lane) = input.scene.current.as_ref().map(|v| v.lane) else {
            return stop_plan(
                &self.config,
                input,
                format!("{STOP_NOTE}off the map: no reference lane"),
            );
        };
        let (_, episode) = self.active.as_mut().expect("set above");
        match (cmd, episode) {
            (
                PlannerCommand::KeepLane {
                    target_speed,
                    headway,
                },
                _,
            ) => keep_lane::plan(core, input, lane, *target_speed, *headway),
            (
                PlannerCommand::ChangeLeft { target_speed }
                | PlannerCommand::ChangeRight { target_speed },
                Episode::Change(change),
            ) => change.plan(core, input, lane, *target_speed),
            (
                PlannerCommand::Accelerate {
                    target_speed,
                    accel,
                },
                Episode::Speed(sc),
            ) => sc.accelerate(core, input, lane, *target_speed, *accel),
            (
                PlannerCommand::Decelerate {
                    target_speed,
                    decel,
                    stop_at,
                },
                Episode::Speed(sc),
            ) => sc.decelerate(core, input, lane, *target_speed, *decel, *stop_at),
            // The episode always matches the command (set together above).
            _ => stop_plan(
                &self.config,
                input,
                format!("{STOP_NOTE}internal: episode mismatch"),
            ),
        }
    }
}

/// Commands compared bit for bit, so a NaN parameter still counts as "the
/// same command" on the next tick.
fn same_command(a: &PlannerCommand, b: &PlannerCommand) -> bool {
    fn bits(x: f64) -> u64 {
        x.to_bits()
    }
    fn obits(x: Option<f64>) -> Option<u64> {
        x.map(bits)
    }
    use PlannerCommand as C;
    match (a, b) {
        (
            C::KeepLane {
                target_speed: t1,
                headway: h1,
            },
            C::KeepLane {
                target_speed: t2,
                headway: h2,
            },
        ) => obits(*t1) == obits(*t2) && obits(*h1) == obits(*h2),
        (C::ChangeLeft { target_speed: t1 }, C::ChangeLeft { target_speed: t2 })
        | (C::ChangeRight { target_speed: t1 }, C::ChangeRight { target_speed: t2 }) => {
            obits(*t1) == obits(*t2)
        }
        (
            C::Accelerate {
                target_speed: t1,
                accel: a1,
            },
            C::Accelerate {
                target_speed: t2,
                accel: a2,
            },
        ) => bits(*t1) == bits(*t2) && bits(*a1) == bits(*a2),
        (
            C::Decelerate {
                target_speed: t1,
                decel: d1,
                stop_at: p1,
            },
            C::Decelerate {
                target_speed: t2,
                decel: d2,
                stop_at: p2,
            },
        ) => {
            bits(*t1) == bits(*t2)
                && bits(*d1) == bits(*d2)
                && p1.map(|p| (bits(p.x), bits(p.y))) == p2.map(|p| (bits(p.x), bits(p.y)))
        }
        _ => false,
    }
}

/// How the note of a fallback stop begins.
const STOP_NOTE: &str = "fallback stop: ";

/// The straight fallback stop, status Blocked, with `why` in the note.
fn stop_plan(cfg: &PlannerConfig, input: &PlanningInput<'_>, why: String) -> Plan {
    let (steps, dt) = if cfg.validate().is_ok() {
        // Sampled as finely as the planners' own trajectories.
        (cfg.steps * cfg.substeps, cfg.dt / cfg.substeps as f64)
    } else {
        (40, 0.1)
    };
    let decel = if cfg.fallback_decel.is_finite() && cfg.fallback_decel > 0.0 {
        cfg.fallback_decel
    } else {
        2.0
    };
    Plan {
        trajectory: fallback::brake_straight(
            &input.observation.ego,
            input.observation.time,
            steps,
            dt,
            decel,
            4.0,
        ),
        status: PlannerStatus::Blocked,
        info: PlanInfo {
            note: Some(why),
            ..PlanInfo::default()
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use point_sim::Vec2;

    #[test]
    fn commands_compare_by_bits() {
        let a = PlannerCommand::Accelerate {
            target_speed: f64::NAN,
            accel: 1.0,
        };
        assert!(same_command(&a, &a));
        let d1 = PlannerCommand::Decelerate {
            target_speed: 0.0,
            decel: 2.0,
            stop_at: Some(Vec2::new(1.0, 2.0)),
        };
        let d2 = PlannerCommand::Decelerate {
            target_speed: 0.0,
            decel: 2.0,
            stop_at: Some(Vec2::new(1.0, 2.5)),
        };
        assert!(same_command(&d1, &d1) && !same_command(&d1, &d2));
        assert!(!same_command(
            &PlannerCommand::ChangeLeft { target_speed: None },
            &PlannerCommand::ChangeRight { target_speed: None }
        ));
    }

    fn world(ego: point_sim::EgoState) -> (point_sim::LaneGraph, point_sim::Observation) {
        let map =
            point_sim::LaneGraph::new(point_sim::lane_graph::straight_road(2, 3.5, 300.0, 20.0))
                .unwrap();
        let obs = point_sim::Observation {
            step: 0,
            time: 0.0,
            ego,
            agents: vec![],
        };
        (map, obs)
    }

    fn plan_once(cmd: PlannerCommand, ego: point_sim::EgoState) -> Plan {
        let (map, obs) = world(ego);
        let vehicle = point_sim::VehicleParams::PACIFICA;
        let scene = point_sim::SceneGraph::build(&map, &vehicle, &obs, &[]);
        let input = PlanningInput {
            map: &map,
            vehicle: &vehicle,
            observation: &obs,
            scene: &scene,
            route: &[],
            expert: None,
        };
        PlannerStack::new(PlannerConfig::default()).plan(&cmd, &input)
    }

    #[test]
    fn off_the_map_and_non_finite_states_stop_without_panicking() {
        use point_sim::{EgoState, Pose};
        let off = plan_once(
            PlannerCommand::KEEP_LANE,
            EgoState::at(Pose::new(50.0, 40.0, 0.0), 10.0),
        );
        assert_eq!(off.status, PlannerStatus::Blocked);
        assert!(off.info.note.as_deref().unwrap().contains("off the map"));
        assert_eq!(off.trajectory.points.len(), 41);
        // Braking at 2 m/s² (after a 0.5 s jerk ramp) from 10 m/s: 2.5 m/s
        // is left after 4 s.
        let v_end = off.trajectory.points.last().unwrap().v;
        assert!((v_end - 2.5).abs() < 1e-6, "{v_end}");
        let mut ego = EgoState::at(Pose::new(50.0, 0.0, 0.0), 10.0);
        ego.v = f64::NAN;
        let nan = plan_once(PlannerCommand::KEEP_LANE, ego);
        assert_eq!(nan.status, PlannerStatus::Blocked);
        assert!(nan.info.note.as_deref().unwrap().contains("not finite"));
        // Nonsense parameters are sanitized, not trusted.
        let odd = plan_once(
            PlannerCommand::Accelerate {
                target_speed: f64::NAN,
                accel: -3.0,
            },
            EgoState::at(Pose::new(50.0, 0.0, 0.0), 10.0),
        );
        assert!(odd.info.qp_failures.is_empty());
        assert!(
            odd.trajectory
                .points
                .iter()
                .all(|p| p.v <= 20.0 && p.v >= 0.0)
        );
        assert!(odd.trajectory.points.iter().all(|p| p.pose.x.is_finite()));
    }

    /// The stack can drive an [`crate::EgoPlanner`], which must be `Send`.
    #[test]
    fn planner_stack_is_send() {
        fn assert_send<T: Send>() {}
        assert_send::<PlannerStack>();
    }

    #[test]
    fn invalid_config_is_reported_not_panicked() {
        let mut cfg = PlannerConfig::default();
        cfg.longitudinal.max_brake = -1.0;
        let err = PlannerStack::try_new(cfg).unwrap_err();
        assert!(err.to_string().contains("longitudinal.max_brake"), "{err}");
    }
}
