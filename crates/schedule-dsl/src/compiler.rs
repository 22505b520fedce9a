//! The compiler from a behaviour sequence to a schedule with sensible
//! default triggers: gap acceptance before lane changes, completion on
//! "planner done or goal reached", and timeouts within the horizon. The
//! offline LLM stand-ins, the few-shot examples and the tests use it; for
//! any behaviour sequence that stays on the road in `ctx`, the result
//! passes the checker without findings (property-tested).

use crate::ast::*;
use crate::context::Context;
use crate::intent::{Intent, IntentSpec};
use crate::label::{RoadContext, expand};

/// Default speed limit when the context has none (m/s).
pub const DEFAULT_SPEED_LIMIT: f64 = 30.0;
/// Default horizon when the context has none (s).
pub const DEFAULT_HORIZON: f64 = 60.0;
/// Accepted gap ahead in the target lane before a change (m).
pub const GAP_FRONT: f64 = 15.0;
/// Accepted gap behind in the target lane before a change (m).
pub const GAP_REAR: f64 = 10.0;
/// Accepted time to collision with the target lane's rear vehicle (s).
pub const TTC_REAR: f64 = 4.0;
/// Acceleration used by compiled `accelerate` steps (m/s²).
pub const ACCEL: f64 = 1.5;
/// Deceleration used by compiled `decelerate` steps (m/s²).
pub const DECEL: f64 = 2.0;
/// The least speed a compiled `decelerate` step takes off (m/s): 2.5 m/s
/// (9 km/h) is about the smallest slowdown a passenger who asked for one
/// feels as "we slowed down" rather than as speed-keeping noise, and it is
/// five times the 0.5 m/s within which a compiled speed step counts its
/// target as reached, so the step is never done by tracking error alone.
pub const SPEED_DROP: f64 = 2.5;
/// The speed a `decelerate` step whose entry speed is unknown brakes
/// towards (m/s): low enough to be below any speed the ego may have then,
/// and not 0, which would mean a stop.
pub const SLOW_FLOOR: f64 = 1.0;
/// How long a `decelerate` step whose entry speed is unknown brakes (s):
/// [`SPEED_DROP`] at [`DECEL`], plus 0.5 s for the planner and tracker to
/// respond and 1 s for a preceding lane change to settle (the lateral
/// motion of a change goes on for about a second after its planner reports
/// it done, and braking then would stretch it).
pub const SLOW_HOLD: f64 = SPEED_DROP / DECEL + 1.5;

fn q(value: f64, unit: Unit) -> Quantity {
    Quantity::value(value, unit)
}

fn done_status() -> Predicate {
    Predicate::PlannerIs {
        status: PlannerStatus::Done,
    }
}

fn round_half(v: f64) -> f64 {
    (v * 2.0).round() / 2.0
}

fn floor_half(v: f64) -> f64 {
    (v * 2.0).floor() / 2.0
}

/// Compiles a behaviour sequence into a schedule. An empty sequence gives
/// a single lane-keeping step.
pub fn compile(behaviours: &[Behaviour], ctx: &Context) -> Schedule {
    let behaviours: Vec<Behaviour> = if behaviours.is_empty() {
        vec![Behaviour::KeepLane]
    } else {
        behaviours.to_vec()
    };
    let limit = ctx
        .speed_limit
        .unwrap_or(DEFAULT_SPEED_LIMIT)
        .clamp(1.0, 70.0);
    let horizon = ctx.horizon.unwrap_or(DEFAULT_HORIZON).max(0.2);
    let ids: Vec<String> = behaviours
        .iter()
        .enumerate()
        .map(|(i, b)| format!("{}_{}", b.name(), i + 1))
        .collect();
    let steps = behaviours
        .iter()
        .enumerate()
        .map(|(i, &b)| {
            let known_speed = if i == 0 { ctx.ego_speed } else { None };
            let next = ids.get(i + 1).cloned();
            step(b, ids[i].clone(), next, known_speed, limit, horizon)
        })
        .collect();
    let names: Vec<&str> = behaviours.iter().map(|b| b.name()).collect();
    Schedule {
        version: VERSION,
        behaviours,
        intents: Vec::new(),
        steps,
        guards: Vec::new(),
        rationale: format!("Default schedule for: {}.", names.join(", ")),
    }
}

fn lane_change(left: bool, id: String, next: Option<String>, horizon: f64) -> Step {
    let (lane, slot, plan) = if left {
        (
            Lane::Left,
            VehicleRef::LeftRear,
            PlannerCall::ChangeLeft { target_speed: None },
        )
    } else {
        (
            Lane::Right,
            VehicleRef::RightRear,
            PlannerCall::ChangeRight { target_speed: None },
        )
    };
    let gap = |side| Quantity::Gap { lane, side };
    Step {
        id,
        plan,
        capture: Vec::new(),
        start: Some(StartCondition {
            when: Predicate::all(vec![
                Predicate::compare(gap(GapSide::Front), CmpOp::Ge, q(GAP_FRONT, Unit::M)),
                Predicate::compare(gap(GapSide::Rear), CmpOp::Ge, q(GAP_REAR, Unit::M)),
                Predicate::compare(
                    Quantity::Ttc { vehicle: slot },
                    CmpOp::Gt,
                    q(TTC_REAR, Unit::S),
                ),
            ]),
            hold: PlannerCall::keep_lane(),
        }),
        done: Predicate::all(vec![
            Predicate::InLane {
                lane: LaneRef::Target,
            },
            done_status(),
        ]),
        debounce: None,
        repeat: None,
        timeout: Timeout {
            after: horizon.min(12.0),
            then: OnTimeout::Abort,
        },
        next,
    }
}

fn step(
    b: Behaviour,
    id: String,
    next: Option<String>,
    known_speed: Option<f64>,
    limit: f64,
    horizon: f64,
) -> Step {
    let simple = |plan: PlannerCall, done: Predicate, after: f64| Step {
        id: id.clone(),
        plan,
        capture: Vec::new(),
        start: None,
        done,
        debounce: None,
        repeat: None,
        timeout: Timeout {
            after,
            then: OnTimeout::Skip,
        },
        next: next.clone(),
    };
    match b {
        Behaviour::KeepLane => {
            let hold = (0.5 * horizon).min(4.0);
            simple(
                PlannerCall::keep_lane(),
                Predicate::compare(Quantity::Elapsed, CmpOp::Ge, q(hold, Unit::S)),
                (hold + 1.0).min(horizon),
            )
        }
        Behaviour::ChangeLeft => lane_change(true, id, next, horizon),
        Behaviour::ChangeRight => lane_change(false, id, next, horizon),
        Behaviour::Accelerate => {
            let target = limit;
            let reached = (target - 0.5).max(0.0);
            let done = match known_speed {
                Some(v) if v >= reached => done_status(),
                _ => Predicate::any(vec![
                    done_status(),
                    Predicate::compare(Quantity::Speed, CmpOp::Ge, q(reached, Unit::MPerS)),
                ]),
            };
            let dv = target - known_speed.unwrap_or(0.0);
            simple(
                PlannerCall::Accelerate {
                    target_speed: target,
                    accel: ACCEL,
                },
                done,
                (dv.max(0.0) / ACCEL + 3.0).max(3.0).min(horizon),
            )
        }
        Behaviour::Decelerate => match known_speed {
            // The entry speed is known: to half of it (capped at the limit),
            // but done (within the 0.5 m/s tolerance) at least SPEED_DROP
            // lower; from under SPEED_DROP + 0.5 m/s that is a stop.
            Some(v) => {
                let reference = v.min(limit);
                let target = round_half(0.5 * reference)
                    .min(floor_half(reference - SPEED_DROP - 0.5))
                    .max(0.0);
                let reached = target + 0.5;
                let done = if v <= reached {
                    done_status()
                } else {
                    Predicate::any(vec![
                        done_status(),
                        Predicate::compare(Quantity::Speed, CmpOp::Le, q(reached, Unit::MPerS)),
                    ])
                };
                simple(
                    PlannerCall::Decelerate {
                        target_speed: target,
                        decel: DECEL,
                        stop_at: None,
                    },
                    done,
                    ((reference - target).max(0.0) / DECEL + 3.0)
                        .max(3.0)
                        .min(horizon),
                )
            }
            // Unknown (a later step: earlier steps and traffic set it). No
            // fixed speed target is sure to lie below it, and the language
            // has no "speed at step start", so brake towards SLOW_FLOOR for
            // SLOW_HOLD seconds, which takes off at least SPEED_DROP from
            // any speed above it.
            None => simple(
                PlannerCall::Decelerate {
                    target_speed: SLOW_FLOOR,
                    decel: DECEL,
                    stop_at: None,
                },
                Predicate::any(vec![
                    done_status(),
                    Predicate::compare(Quantity::Elapsed, CmpOp::Ge, q(SLOW_HOLD, Unit::S)),
                ]),
                (SLOW_HOLD + 3.0).min(horizon),
            ),
        },
    }
}

/// Whether a behaviour sequence stays on the road from the context's ego
/// lane (true when the context does not know the lanes).
pub fn is_legal(behaviours: &[Behaviour], ctx: &Context) -> bool {
    let (Some(n), Some(mut lane)) = (ctx.lane_count, ctx.ego_lane) else {
        return true;
    };
    for b in behaviours {
        let next = lane as i64 + b.lane_delta();
        if next < 0 || next as usize >= n {
            return false;
        }
        lane = next as usize;
    }
    true
}

/// Speed below which a compiled stop counts the ego as stopped (m/s).
pub const STOPPED: f64 = 0.3;
/// How close to a stated target speed a compiled speed step ends (m/s).
pub const TARGET_TOLERANCE: f64 = 0.5;

/// Compiles a stated intent sequence into a schedule: the intents are
/// expanded by the one label rule ([`crate::label::expand`]), the
/// behaviours compiled by [`compile`], and the steps given the intents'
/// parameters: `stop` and `pull_over` end in a decelerate-to-0 step (at the
/// named place when the context knows it), and a stated target speed sets
/// the target of its `accelerate`, `decelerate` or `keep_lane` step (capped
/// at the speed limit). The schedule states `intents` as given.
pub fn compile_intents(
    intents: &[IntentSpec],
    ctx: &Context,
) -> Result<Schedule, crate::label::LabelError> {
    use crate::label::{LabelError, Role};
    let road = RoadContext::of(ctx).ok_or(LabelError::UnknownRoad)?;
    let classes: Vec<Intent> = intents.iter().map(|i| i.intent).collect();
    let label = expand(&classes, road)?;
    let behaviours: Vec<Behaviour> = label.iter().map(|s| s.behaviour).collect();
    let mut schedule = compile(&behaviours, ctx);
    let limit = ctx
        .speed_limit
        .unwrap_or(DEFAULT_SPEED_LIMIT)
        .clamp(1.0, 70.0);
    let horizon = ctx.horizon.unwrap_or(DEFAULT_HORIZON).max(0.2);
    for (i, (step, ls)) in schedule.steps.iter_mut().zip(&label).enumerate() {
        let known_speed = if i == 0 { ctx.ego_speed } else { None };
        let spec = &intents[ls.intent];
        match ls.role {
            Role::Stop | Role::KerbStop => {
                let place = spec
                    .place
                    .as_deref()
                    .filter(|name| ctx.poi(name).is_some())
                    .map(str::to_owned);
                make_stop(step, place, known_speed, limit, horizon);
            }
            Role::Speed | Role::Keep => {
                if let Some(target) = spec.target_speed_mps.filter(|v| v.is_finite()) {
                    set_target(step, target.clamp(0.0, limit), known_speed, limit, horizon);
                }
            }
            Role::Change
            | Role::ToKerb
            | Role::OvertakeOut
            | Role::OvertakePass
            | Role::OvertakeBack => {}
        }
    }
    let names: Vec<&str> = classes.iter().map(|i| i.name()).collect();
    schedule.rationale = format!("Compiled for the intents: {}.", names.join(", "));
    schedule.intents = intents.to_vec();
    Ok(schedule)
}

fn speed_cmp(cmp: CmpOp, value: f64) -> Predicate {
    Predicate::compare(Quantity::Speed, cmp, q(value, Unit::MPerS))
}

/// Turns a compiled decelerate step into a stop, at `place` if given.
fn make_stop(
    step: &mut Step,
    place: Option<String>,
    known_speed: Option<f64>,
    limit: f64,
    horizon: f64,
) {
    let reference = known_speed.unwrap_or(limit).min(limit);
    let after = if place.is_some() {
        horizon
    } else {
        (reference / DECEL + 5.0).min(horizon)
    };
    step.plan = PlannerCall::Decelerate {
        target_speed: 0.0,
        decel: DECEL,
        stop_at: place,
    };
    step.done = match known_speed {
        Some(v) if v <= STOPPED => done_status(),
        _ => Predicate::any(vec![done_status(), speed_cmp(CmpOp::Le, STOPPED)]),
    };
    step.debounce = Some((0.5 * after).min(1.0));
    step.timeout.after = after;
}

/// Gives a compiled accelerate, decelerate or keep-lane step the target speed `target`.
fn set_target(step: &mut Step, target: f64, known_speed: Option<f64>, limit: f64, horizon: f64) {
    match &mut step.plan {
        PlannerCall::KeepLane { target_speed, .. } => *target_speed = Some(target),
        PlannerCall::Accelerate {
            target_speed,
            accel,
        } => {
            *target_speed = target;
            let reached = (target - TARGET_TOLERANCE).max(0.0);
            step.done = match known_speed {
                Some(v) if v >= reached => done_status(),
                _ => Predicate::any(vec![done_status(), speed_cmp(CmpOp::Ge, reached)]),
            };
            let dv = target - known_speed.unwrap_or(0.0);
            step.timeout.after = (dv.max(0.0) / *accel + 3.0).max(3.0).min(horizon);
        }
        PlannerCall::Decelerate {
            target_speed,
            decel,
            ..
        } => {
            *target_speed = target;
            let reached = target + TARGET_TOLERANCE;
            step.done = match known_speed {
                Some(v) if v <= reached => done_status(),
                _ => Predicate::any(vec![done_status(), speed_cmp(CmpOp::Le, reached)]),
            };
            let dv = known_speed.unwrap_or(limit) - target;
            step.timeout.after = (dv.max(0.0) / *decel + 3.0).max(3.0).min(horizon);
        }
        PlannerCall::ChangeLeft { .. } | PlannerCall::ChangeRight { .. } => {}
    }
}
