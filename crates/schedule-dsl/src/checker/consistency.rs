//! Consistency: the steps realize the declared behaviour sequence, and
//! predicates can change value under the planner that runs while they are
//! checked.

use super::StepIndex;
use super::facts::{Facts, Tri};
use super::lanes::Flow;
use crate::ast::*;
use crate::context::Context;
use crate::diagnostic::{Code, Diagnostic};

/// The main path: from the first step along `next`, stopping at the end or
/// at a step already visited.
pub(crate) fn main_path(s: &Schedule, index: &StepIndex<'_>) -> Vec<usize> {
    let mut path = Vec::new();
    let mut cur = (!s.steps.is_empty()).then_some(0);
    while let Some(i) = cur {
        if path.contains(&i) {
            break;
        }
        path.push(i);
        cur = s.steps[i].next.as_deref().and_then(|n| index.get(n));
    }
    path
}

fn names(bs: &[Behaviour]) -> String {
    let v: Vec<&str> = bs.iter().map(|b| b.name()).collect();
    format!("[{}]", v.join(", "))
}

/// The stated intents (when there are any) must expand, by the label rule
/// in this context, to the declared behaviours; a place must be a known
/// point of interest of a `stop` or `pull_over`, and a target speed a
/// finite, non-negative speed of an intent that takes one.
pub(super) fn intents(s: &Schedule, ctx: &Context, out: &mut Vec<Diagnostic>) {
    use crate::label::{RoadContext, expand_intents};
    for (i, spec) in s.intents.iter().enumerate() {
        if let Some(place) = &spec.place {
            if !spec.intent.takes_place() {
                out.push(Diagnostic::new(
                    Code::IntentMismatch,
                    format!("/intents/{i}/place"),
                    format!("`{}` takes no place", spec.intent.name()),
                    "only `stop` and `pull_over` name a place; set it to null",
                ));
            } else if ctx.pois.is_some() && ctx.poi(place).is_none() {
                out.push(Diagnostic::new(
                    Code::UnknownPoi,
                    format!("/intents/{i}/place"),
                    format!("no point of interest named `{place}` in this scene"),
                    "use a place the scene description lists, or null",
                ));
            }
        }
        if let Some(v) = spec.target_speed_mps {
            if !spec.intent.takes_speed() {
                out.push(Diagnostic::new(
                    Code::IntentMismatch,
                    format!("/intents/{i}/target_speed_mps"),
                    format!("`{}` takes no target speed", spec.intent.name()),
                    "only accelerate, decelerate and keep_lane state a target speed; set it to null",
                ));
            } else if !(v.is_finite() && v >= 0.0) {
                out.push(Diagnostic::new(
                    Code::OutOfRange,
                    format!("/intents/{i}/target_speed_mps"),
                    format!("target speed {v} m/s is not a speed"),
                    "give a finite speed in m/s, at least 0",
                ));
            }
        }
    }
    let Some(road) = RoadContext::of(ctx) else {
        return;
    };
    if s.intents.is_empty() {
        return;
    }
    let classes: Vec<_> = s.intents.iter().map(|i| i.intent).collect();
    match expand_intents(&classes, road) {
        Err(e) => out.push(Diagnostic::new(
            Code::IntentMismatch,
            "/intents",
            format!("the stated intents cannot be carried out here: {e}"),
            "state the intents that fit the scene (lanes are counted from the right, 0 = rightmost)",
        )),
        Ok(expected) if !same_behaviours(s, &expected) => out.push(Diagnostic::new(
            Code::IntentMismatch,
            "/behaviours",
            format!(
                "the intents {} expand to the behaviours {} here, but the schedule declares {}",
                {
                    let v: Vec<&str> = classes.iter().map(|i| i.name()).collect();
                    format!("[{}]", v.join(", "))
                },
                names(&expected),
                names(&s.behaviours)
            ),
            "declare the behaviours the intents expand to (pull_over = one change_right per lane to the rightmost, then decelerate; overtake = change_left, accelerate, change_right)",
        )),
        Ok(_) => {}
    }
}

/// Whether the declared behaviours are those the intents expand to. A
/// schedule with a repeating step declares a repeated behaviour once (a
/// `repeat` loop of right changes until the rightmost lane is one
/// `change_right`), so then consecutive repeats are merged on both sides.
fn same_behaviours(s: &Schedule, expected: &[Behaviour]) -> bool {
    if s.steps.iter().any(|st| st.repeat.is_some()) {
        let mut a = expected.to_vec();
        let mut b = s.behaviours.clone();
        a.dedup();
        b.dedup();
        a == b
    } else {
        expected == s.behaviours.as_slice()
    }
}

pub(super) fn behaviours(s: &Schedule, index: &StepIndex<'_>, out: &mut Vec<Diagnostic>) {
    if s.steps.is_empty() {
        return;
    }
    let path = main_path(s, index);
    let realized: Vec<Behaviour> = path.iter().map(|&i| s.steps[i].plan.behaviour()).collect();
    if s.behaviours.is_empty() {
        out.push(Diagnostic::new(
            Code::BehaviourMismatch,
            "/behaviours",
            "the behaviour sequence is empty",
            format!(
                "declare the behaviours the steps realize, in order: `behaviours {}`",
                names(&realized)
            ),
        ));
        return;
    }
    if realized == s.behaviours {
        return;
    }
    let k = realized
        .iter()
        .zip(&s.behaviours)
        .take_while(|(a, b)| a == b)
        .count();
    let pointer = match path.get(k) {
        Some(&i) if k < s.behaviours.len() => format!("/steps/{i}/plan"),
        Some(&i) => format!("/steps/{i}"),
        None => format!("/behaviours/{}", k.min(s.behaviours.len() - 1)),
    };
    let detail = match (realized.get(k), s.behaviours.get(k)) {
        (Some(r), Some(d)) => format!(
            "behaviour {} is declared as `{}`, but the step there runs `{}`",
            k + 1,
            d.name(),
            r.name()
        ),
        (None, Some(d)) => format!("the steps end before behaviour {} (`{}`)", k + 1, d.name()),
        (Some(r), None) => format!(
            "the steps go on with `{}` after the declared sequence ends",
            r.name()
        ),
        (None, None) => String::new(),
    };
    out.push(Diagnostic::new(
        Code::BehaviourMismatch,
        pointer,
        format!(
            "the steps realize {} but the declared behaviour sequence is {}: {detail}",
            names(&realized),
            names(&s.behaviours)
        ),
        "the steps reached from the first one by `next` must run the declared behaviours in order (a repeated step counts once; holding planners do not count)",
    ));
}

fn lanes_of(flow: Option<&Flow>, i: usize) -> Option<Vec<usize>> {
    flow.map(|f| f.entry[i].iter().copied().collect())
}

pub(super) fn predicates(
    s: &Schedule,
    ctx: &Context,
    flow: Option<&Flow>,
    out: &mut Vec<Diagnostic>,
) {
    let reachable: Vec<bool> = match flow {
        Some(f) => f.entry.iter().map(|e| !e.is_empty()).collect(),
        None => vec![true; s.steps.len()],
    };
    for (i, st) in s.steps.iter().enumerate() {
        if !reachable[i] {
            continue;
        }
        let first = i == 0;
        if let Some(start) = &st.start {
            let facts = Facts {
                lanes: lanes_of(flow, i),
                lane_count: ctx.lane_count,
                speed_limit: ctx.speed_limit,
                speed: if first { ctx.ego_speed } else { None },
                planner: Some(&start.hold),
                max_elapsed: st.timeout.after,
            };
            judge(
                &facts,
                &start.when,
                format!("/steps/{i}/start/when"),
                &format!("the start condition of step `{}`", st.id),
                "when the step is entered, so the wait ends at once",
                out,
            );
        }
        let facts = Facts {
            lanes: lanes_of(flow, i),
            lane_count: ctx.lane_count,
            speed_limit: ctx.speed_limit,
            speed: if first && st.start.is_none() {
                ctx.ego_speed
            } else {
                None
            },
            planner: Some(&st.plan),
            max_elapsed: st.timeout.after,
        };
        judge(
            &facts,
            &st.done,
            format!("/steps/{i}/done"),
            &format!("the completion predicate of step `{}`", st.id),
            "when the step starts, so it completes at once",
            out,
        );
    }
    for (g, guard) in s.guards.iter().enumerate() {
        let facts = Facts {
            lanes: lanes_of(flow, 0),
            lane_count: ctx.lane_count,
            speed_limit: ctx.speed_limit,
            speed: ctx.ego_speed,
            planner: s.steps.first().map(|st| &st.plan),
            max_elapsed: f64::INFINITY,
        };
        if facts.at_start(&guard.when) == Tri::True {
            out.push(Diagnostic::new(
                Code::ConstantPredicate,
                format!("/guards/{g}/when"),
                format!(
                    "guard `{}` already holds when the schedule starts, so it interrupts at once",
                    guard.id
                ),
                "a guard should watch for something that is not yet the case",
            ));
        }
    }
}

fn judge(
    facts: &Facts<'_>,
    p: &Predicate,
    pointer: String,
    what: &str,
    at_once: &str,
    out: &mut Vec<Diagnostic>,
) {
    let planner = facts.planner.map_or("?", |c| c.behaviour().name());
    let reach = facts.during(p);
    if facts.at_start(p) == Tri::True {
        out.push(Diagnostic::new(
            Code::ConstantPredicate,
            pointer,
            format!("{what} already holds {at_once}"),
            "check for something that becomes true later, e.g. a gap opening or a lane reached",
        ));
    } else if !reach.may_false {
        out.push(Diagnostic::new(
            Code::ConstantPredicate,
            pointer,
            format!("{what} always holds while `{planner}` runs"),
            "a predicate that is always true does not wait for anything",
        ));
    } else if !reach.may_true {
        out.push(Diagnostic::new(
            Code::ImpossiblePredicate,
            pointer,
            format!(
                "{what} cannot become true while `{planner}` runs: {}",
                reach.why_never.unwrap_or_default()
            ),
            "wait for something the step's planner can bring about, or change the planner; as it is, only the timeout ends the step",
        ));
    }
}
