//! `point-schedule-dsl` is the typed contract between a probabilistic LLM
//! and the vehicle. An LLM answers a passenger's instruction with a
//! *schedule*: the behaviour sequence it intends (keep lane, change left or
//! right, accelerate, decelerate), then planner steps with trigger
//! predicates over the scene graph, bounded loops, global guards and a
//! rationale. This crate holds the AST ([`ast`]), its two concrete forms
//! (serde JSON, the LLM wire format, with a strict JSON Schema
//! ([`schema`]); and a text syntax for people with a parser and pretty
//! printer ([`syntax`])), the static checker that returns every finding
//! with stable codes, JSON pointers and spans ([`checker`],
//! [`diagnostic`]), the compiler from behaviour sequences to default
//! schedules ([`compiler`]), and the interpreter that runs a checked
//! schedule as async code (tokio's channels, no runtime), stepped by the simulation clock, with
//! a full trace ([`interpreter`], [`trace`]).
//!
//! # The text syntax
//!
//! ```
//! let text = r#"
//! schedule version 1
//! behaviours [change_left, accelerate, change_right]
//! rationale "Overtake the slow truck, then return to the right lane."
//!
//! step go_left {
//!   plan change_left()
//!   start when all(gap(left, front) >= 20 m, gap(left, rear) >= 15 m) hold keep_lane()
//!   done when all(in_lane(target), planner_is(done))
//!   timeout 10 s -> abort
//!   next pass
//! }
//!
//! step pass {
//!   plan accelerate(target_speed = 28 m/s, accel = 1.5 m/s^2)
//!   capture truck = right_lead          # the truck, now beside us
//!   done when ahead_of(captured(truck)) >= 10 m
//!   for 0.5 s                            # debounce
//!   timeout 12 s -> skip
//!   next back
//! }
//!
//! step back {
//!   plan change_right()
//!   done when all(in_lane(target), planner_is(done))
//!   repeat until is_rightmost at most 1 times
//!   timeout 10 s -> abort
//!   next end
//! }
//!
//! guard too_close {
//!   when ttc(lead) < 1.5 s
//!   then switch decelerate(target_speed = 0 m/s, decel = 4 m/s^2)
//! }
//! "#;
//! let (schedule, _spans) = point_schedule_dsl::syntax::parse(text).unwrap();
//! let ctx = point_schedule_dsl::Context::road(2, 0, 30.0, 15.0);
//! let findings = point_schedule_dsl::check(&schedule, &ctx);
//! assert!(findings.is_empty(), "{findings:?}");
//! // Print and parse again: the same AST.
//! let printed = point_schedule_dsl::syntax::print(&schedule);
//! assert_eq!(point_schedule_dsl::syntax::parse(&printed).unwrap().0, schedule);
//! ```
//!
//! Predicates: `all(..)`, `any(..)`, `not(..)`, comparisons `<  <=  >  >=`
//! (or `lt le gt ge`) of like quantities, `lane_exists(left|right)`,
//! `is_rightmost`, `is_leftmost`, `in_lane(target|start|N)`,
//! `planner_is(running|blocked|done)`; nesting at most 4 deep. Quantities:
//! `speed`, `accel`, `speed_limit`, `gap(current|left|right, front|rear)`,
//! `rel_speed(v)`, `ttc(v)`, `headway(v)`, `ahead_of(v)` with `v` one of
//! `lead rear left_lead left_rear right_lead right_rear captured(name)`,
//! `lane_index`, `lane_count`, `dist_to("poi")`, `elapsed`, `traveled`, and
//! constants with units `m`, `m/s`, `m/s^2`, `s` (bare numbers count
//! lanes). Lanes count from the right: index 0 is the rightmost.

pub mod ast;
pub mod checker;
pub mod compiler;
pub mod context;
pub mod diagnostic;
pub mod document;
pub mod eval;
pub mod fuzzing;
pub mod intent;
pub mod interpreter;
pub mod json;
pub mod label;
pub mod schema;
pub mod syntax;
pub mod trace;
pub mod trigger;

pub use ast::{Behaviour, PlannerCall, Predicate, Quantity, Schedule, Step};
pub use checker::{CheckedSchedule, check};
pub use compiler::compile;
pub use context::{Context, PoiInfo};
pub use diagnostic::{Code, Diagnostic, Severity, Span};
pub use document::{Document, Format, LoadError};
pub use intent::{Intent, IntentSpec, Side};
pub use interpreter::ScheduleRunner;
pub use label::{LabelStep, RoadContext};
pub use schema::json_schema;
pub use trace::{Trace, TraceEvent};
