//! The interpretation step of Mode III: instruction + scene → checked
//! schedule, through one of the offline interpreter backends.
//!
//! Both backends go through the same compile → check path, so what runs is
//! always a schedule the static checker accepted; a rejected schedule falls
//! back to lane keeping and flags the run.

use crate::dataset::{Intent, Pair};
use crate::method::LlmSpec;
use point_schedule_dsl::ast::{Behaviour, PlannerCall, Schedule};
use point_schedule_dsl::checker::CheckedSchedule;
use point_schedule_dsl::{Context, compile};
use point_sim::SceneGraph;
use serde::{Deserialize, Serialize};

/// What an interpreter backend produced for one run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Interpretation {
    /// The predicted behaviour sequence.
    pub behaviours: Vec<String>,
    /// The schedule, as run (JSON), or `None` after a fallback.
    pub schedule: Option<serde_json::Value>,
    /// Checker diagnostics (JSON), empty when clean.
    pub diagnostics: Vec<serde_json::Value>,
    /// The schedule was rejected and lane keeping runs instead.
    pub fallback: bool,
    /// Interpreter calls made (the offline backends count one).
    pub calls: u32,
}

/// The intents, target speed and place an interpreter read from the
/// instruction.
struct Reading {
    intents: Vec<Intent>,
    target_speed: Option<f64>,
    poi: Option<String>,
    behaviours: Vec<Behaviour>,
}

fn dsl_behaviour(name: &str) -> Option<Behaviour> {
    Behaviour::ALL.into_iter().find(|b| b.name() == name)
}

fn read(pair: &Pair, llm: &LlmSpec, scene: &SceneGraph) -> Reading {
    match llm {
        LlmSpec::Oracle => Reading {
            intents: pair.intents.clone(),
            target_speed: pair.params.target_speed_mps,
            poi: pair.params.poi.clone(),
            behaviours: pair
                .behaviours
                .iter()
                .filter_map(|b| dsl_behaviour(b.as_str()))
                .collect(),
        },
        LlmSpec::Rules => {
            let ctx = point_llm_client::oracle::RoadContext {
                lane_count: pair.lane_count,
                ego_lane: pair.ego_lane,
            };
            let out =
                point_llm_client::rules::interpret_in_context(&pair.instruction, ctx, Some(scene));
            Reading {
                intents: out
                    .intents
                    .iter()
                    .filter_map(|i| serde_json::to_value(i).ok())
                    .filter_map(|v| serde_json::from_value(v).ok())
                    .collect(),
                target_speed: out.classification.target_speed_mps,
                poi: out.classification.poi.clone(),
                behaviours: out
                    .behaviours
                    .iter()
                    .filter_map(|b| serde_json::to_value(b).ok())
                    .filter_map(|v| v.as_str().and_then(dsl_behaviour))
                    .collect(),
            }
        }
    }
}

/// Applies the reading's parameters to the compiled schedule: a requested
/// speed for accelerate/decelerate, and a stop (target 0, at the named place
/// when it exists) for the decelerate that ends a `stop` or `pull_over`.
fn apply_parameters(schedule: &mut Schedule, r: &Reading, ctx: &Context) {
    let terminal_stop = r
        .intents
        .last()
        .is_some_and(|i| matches!(i, Intent::Stop | Intent::PullOver));
    let limit = ctx.speed_limit.unwrap_or(f64::INFINITY);
    let known_poi = r.poi.as_ref().filter(|p| {
        ctx.pois
            .as_ref()
            .is_some_and(|ps| ps.iter().any(|x| &x.name == *p && x.world.is_some()))
    });
    let last_decel = schedule
        .steps
        .iter()
        .rposition(|s| matches!(s.plan, PlannerCall::Decelerate { .. }));
    for (i, step) in schedule.steps.iter_mut().enumerate() {
        match &mut step.plan {
            PlannerCall::Accelerate { target_speed, .. } => {
                if let Some(t) = r.target_speed {
                    *target_speed = t.min(limit);
                }
            }
            PlannerCall::Decelerate {
                target_speed,
                stop_at,
                ..
            } => {
                if terminal_stop && Some(i) == last_decel {
                    *target_speed = 0.0;
                    *stop_at = known_poi.cloned();
                    step.done = point_schedule_dsl::ast::Predicate::compare(
                        point_schedule_dsl::ast::Quantity::Speed,
                        point_schedule_dsl::ast::CmpOp::Le,
                        point_schedule_dsl::ast::Quantity::value(
                            0.1,
                            point_schedule_dsl::ast::Unit::MPerS,
                        ),
                    );
                    step.debounce = Some(1.0);
                } else if let Some(t) = r.target_speed {
                    *target_speed = t.min(limit);
                }
            }
            _ => {}
        }
    }
}

/// Interprets `pair`'s instruction in the first tick's scene.
pub fn interpret(
    pair: &Pair,
    llm: &LlmSpec,
    scene: &SceneGraph,
    ctx: &Context,
) -> (Option<CheckedSchedule>, Interpretation) {
    let reading = read(pair, llm, scene);
    let mut schedule = compile(&reading.behaviours, ctx);
    apply_parameters(&mut schedule, &reading, ctx);
    let behaviours = schedule
        .behaviours
        .iter()
        .map(|b| b.name().to_string())
        .collect();
    let json = serde_json::to_value(&schedule).ok();
    match CheckedSchedule::new(schedule, ctx) {
        Ok(checked) => (
            Some(checked),
            Interpretation {
                behaviours,
                schedule: json,
                diagnostics: vec![],
                fallback: false,
                calls: 1,
            },
        ),
        Err(diags) => (
            None,
            Interpretation {
                behaviours,
                schedule: None,
                diagnostics: diags
                    .iter()
                    .filter_map(|d| serde_json::to_value(d).ok())
                    .collect(),
                fallback: true,
                calls: 1,
            },
        ),
    }
}
