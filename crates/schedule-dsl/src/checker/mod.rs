//! The static checker. It runs before execution and returns every finding,
//! not just the first: structure, types and units, ranges, scene context
//! and consistency with the declared behaviour sequence.

mod consistency;
mod facts;
mod lanes;
mod scene;
mod structure;
mod units;

use crate::ast::{GuardAction, PlannerCall, Predicate, Quantity, Schedule};
use crate::context::Context;
use crate::diagnostic::{Diagnostic, has_errors};
use std::collections::HashMap;

/// Checks a schedule against a context and returns all findings, errors
/// first in document order, then warnings.
pub fn check(schedule: &Schedule, ctx: &Context) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let index = StepIndex::new(schedule);
    structure::check(schedule, &index, &mut out);
    units::check(schedule, ctx, &mut out);
    let flow = lanes::Flow::compute(schedule, ctx, &index);
    scene::check(schedule, ctx, flow.as_ref(), &mut out);
    consistency::behaviours(schedule, &index, &mut out);
    consistency::intents(schedule, ctx, &mut out);
    // Predicate warnings only make sense on a structurally sound schedule.
    if !has_errors(&out) {
        consistency::predicates(schedule, ctx, flow.as_ref(), &mut out);
    }
    out.sort_by_key(|d| std::cmp::Reverse(d.severity));
    out
}

/// A schedule that passed the checker without errors.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedSchedule {
    schedule: Schedule,
    warnings: Vec<Diagnostic>,
}

impl CheckedSchedule {
    /// Checks `schedule` in `ctx`; all findings when any is an error.
    pub fn new(schedule: Schedule, ctx: &Context) -> Result<CheckedSchedule, Vec<Diagnostic>> {
        let findings = check(&schedule, ctx);
        if has_errors(&findings) {
            Err(findings)
        } else {
            Ok(CheckedSchedule {
                schedule,
                warnings: findings,
            })
        }
    }

    /// The schedule.
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    /// The warnings it passed with.
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    /// The schedule, consumed.
    pub fn into_schedule(self) -> Schedule {
        self.schedule
    }
}

/// Step ids to indices (first occurrence wins).
pub(crate) struct StepIndex<'a> {
    by_id: HashMap<&'a str, usize>,
}

impl<'a> StepIndex<'a> {
    fn new(s: &'a Schedule) -> Self {
        let mut by_id = HashMap::new();
        for (i, st) in s.steps.iter().enumerate() {
            by_id.entry(st.id.as_str()).or_insert(i);
        }
        StepIndex { by_id }
    }

    /// The index of step `id`.
    pub(crate) fn get(&self, id: &str) -> Option<usize> {
        self.by_id.get(id).copied()
    }
}

/// Where a top-level predicate sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Role {
    /// A step's start condition.
    Start,
    /// A step's completion predicate.
    Done,
    /// A step's repeat condition.
    Until,
    /// A guard's condition.
    Guard,
}

/// A top-level predicate with its place.
pub(crate) struct Site<'a> {
    /// The step it belongs to (`None` for guards).
    pub step: Option<usize>,
    /// Its role.
    pub role: Role,
    /// Its pointer.
    pub pointer: String,
    /// The predicate.
    pub pred: &'a Predicate,
}

/// Every top-level predicate of a schedule.
pub(crate) fn sites(s: &Schedule) -> Vec<Site<'_>> {
    let mut out = Vec::new();
    for (i, st) in s.steps.iter().enumerate() {
        if let Some(start) = &st.start {
            out.push(Site {
                step: Some(i),
                role: Role::Start,
                pointer: format!("/steps/{i}/start/when"),
                pred: &start.when,
            });
        }
        out.push(Site {
            step: Some(i),
            role: Role::Done,
            pointer: format!("/steps/{i}/done"),
            pred: &st.done,
        });
        if let Some(r) = &st.repeat {
            out.push(Site {
                step: Some(i),
                role: Role::Until,
                pointer: format!("/steps/{i}/repeat/until"),
                pred: &r.until,
            });
        }
    }
    for (g, guard) in s.guards.iter().enumerate() {
        out.push(Site {
            step: None,
            role: Role::Guard,
            pointer: format!("/guards/{g}/when"),
            pred: &guard.when,
        });
    }
    out
}

/// Visits every predicate node below `p` (pre-order) with its pointer.
pub(crate) fn walk<'a>(p: &'a Predicate, pointer: &str, f: &mut impl FnMut(&'a Predicate, &str)) {
    f(p, pointer);
    match p {
        Predicate::All { args } | Predicate::Any { args } => {
            for (i, a) in args.iter().enumerate() {
                walk(a, &format!("{pointer}/args/{i}"), f);
            }
        }
        Predicate::Not { arg } => walk(arg, &format!("{pointer}/arg"), f),
        _ => {}
    }
}

/// Visits every quantity below `p` with its pointer.
pub(crate) fn quantities<'a>(
    p: &'a Predicate,
    pointer: &str,
    f: &mut impl FnMut(&'a Quantity, &str),
) {
    walk(p, pointer, &mut |node, ptr| {
        if let Predicate::Compare { lhs, rhs, .. } = node {
            f(lhs, &format!("{ptr}/lhs"));
            f(rhs, &format!("{ptr}/rhs"));
        }
    });
}

/// Every planner call with its pointer and step.
pub(crate) fn calls(s: &Schedule) -> Vec<(String, &PlannerCall, Option<usize>)> {
    let mut out = Vec::new();
    for (i, st) in s.steps.iter().enumerate() {
        out.push((format!("/steps/{i}/plan"), &st.plan, Some(i)));
        if let Some(start) = &st.start {
            out.push((format!("/steps/{i}/start/hold"), &start.hold, Some(i)));
        }
    }
    for (g, guard) in s.guards.iter().enumerate() {
        if let GuardAction::Switch { plan } = &guard.then {
            out.push((format!("/guards/{g}/then/plan"), plan, None));
        }
    }
    out
}
