//! Structure: version, ids, references, reachability, loop bounds, capture
//! scopes, nesting depth, empty combinators and holding planners.

use super::{Role, StepIndex, quantities, sites, walk};
use crate::ast::*;
use crate::diagnostic::{Code, Diagnostic};
use std::collections::{BTreeSet, HashSet};

/// The largest allowed `repeat ... at most N times`.
pub const MAX_REPEAT: u32 = 10;

pub(super) fn check(s: &Schedule, index: &StepIndex<'_>, out: &mut Vec<Diagnostic>) {
    if s.version != VERSION {
        out.push(Diagnostic::new(
            Code::Version,
            "/version",
            format!("unsupported schedule version {}", s.version),
            format!("this build reads version {VERSION}"),
        ));
    }
    if s.steps.is_empty() {
        out.push(Diagnostic::new(
            Code::NoSteps,
            "/steps",
            "the schedule has no steps",
            "add at least one step, e.g. `step keep { plan keep_lane() done when elapsed >= 5 s timeout 6 s -> skip next end }`",
        ));
    }
    ids(s, out);
    references(s, index, out);
    reachability(s, index, out);
    loops(s, index, out);
    for (i, st) in s.steps.iter().enumerate() {
        if let Some(r) = &st.repeat
            && (r.max_times == 0 || r.max_times > MAX_REPEAT)
        {
            out.push(Diagnostic::new(
                Code::RepeatBound,
                format!("/steps/{i}/repeat/max_times"),
                format!(
                    "step `{}` repeats at most {} times; the bound must be 1 to {MAX_REPEAT}",
                    st.id, r.max_times
                ),
                "write e.g. `repeat until is_rightmost at most 3 times`",
            ));
        }
        if let Some(start) = &st.start
            && matches!(
                start.hold.behaviour(),
                Behaviour::ChangeLeft | Behaviour::ChangeRight
            )
        {
            out.push(Diagnostic::new(
                    Code::HoldChangesLane,
                    format!("/steps/{i}/start/hold"),
                    format!(
                        "step `{}` holds with `{}` while it waits; a holding planner must stay in lane",
                        st.id,
                        start.hold.behaviour().name()
                    ),
                    "hold with keep_lane, accelerate or decelerate, and put the lane change in its own step",
                ));
        }
    }
    predicates(s, out);
}

fn ident_error(out: &mut Vec<Diagnostic>, pointer: String, what: &str, id: &str) {
    out.push(Diagnostic::new(
        Code::InvalidIdentifier,
        pointer,
        format!("{what} `{id}` is not an identifier"),
        "use letters, digits and `_`, not starting with a digit, at most 64 characters, and not `end`",
    ));
}

fn ids(s: &Schedule, out: &mut Vec<Diagnostic>) {
    let mut seen = HashSet::new();
    for (i, st) in s.steps.iter().enumerate() {
        if !is_identifier(&st.id) {
            ident_error(out, format!("/steps/{i}/id"), "step id", &st.id);
        }
        if !seen.insert(st.id.as_str()) {
            out.push(Diagnostic::new(
                Code::DuplicateId,
                format!("/steps/{i}/id"),
                format!("step id `{}` is used twice", st.id),
                "give every step its own id",
            ));
        }
        let mut names = HashSet::new();
        for (k, c) in st.capture.iter().enumerate() {
            if !is_identifier(&c.name) {
                ident_error(
                    out,
                    format!("/steps/{i}/capture/{k}/name"),
                    "capture name",
                    &c.name,
                );
            }
            if !names.insert(c.name.as_str()) {
                out.push(Diagnostic::new(
                    Code::DuplicateId,
                    format!("/steps/{i}/capture/{k}/name"),
                    format!("step `{}` captures `{}` twice", st.id, c.name),
                    "give every captured vehicle its own name",
                ));
            }
        }
    }
    let mut seen = HashSet::new();
    for (g, guard) in s.guards.iter().enumerate() {
        if !is_identifier(&guard.id) {
            ident_error(out, format!("/guards/{g}/id"), "guard id", &guard.id);
        }
        if !seen.insert(guard.id.as_str()) {
            out.push(Diagnostic::new(
                Code::DuplicateId,
                format!("/guards/{g}/id"),
                format!("guard id `{}` is used twice", guard.id),
                "give every guard its own id",
            ));
        }
    }
}

fn unknown_step(
    out: &mut Vec<Diagnostic>,
    s: &Schedule,
    pointer: String,
    target: &str,
    from: &str,
) {
    let ids: Vec<&str> = s.steps.iter().map(|st| st.id.as_str()).collect();
    out.push(Diagnostic::new(
        Code::UnknownStep,
        pointer,
        format!("{from} refers to step `{target}`, which does not exist"),
        format!("the steps are: {}", ids.join(", ")),
    ));
}

fn references(s: &Schedule, index: &StepIndex<'_>, out: &mut Vec<Diagnostic>) {
    for (i, st) in s.steps.iter().enumerate() {
        if let Some(n) = &st.next
            && index.get(n).is_none()
        {
            let from = format!("`next` of step `{}`", st.id);
            unknown_step(out, s, format!("/steps/{i}/next"), n, &from);
        }
        if let OnTimeout::Goto { step } = &st.timeout.then
            && index.get(step).is_none()
        {
            let from = format!("the timeout of step `{}`", st.id);
            unknown_step(out, s, format!("/steps/{i}/timeout/then/step"), step, &from);
        }
    }
    for (g, guard) in s.guards.iter().enumerate() {
        if let GuardAction::Goto { step } = &guard.then
            && index.get(step).is_none()
        {
            let from = format!("guard `{}`", guard.id);
            unknown_step(out, s, format!("/guards/{g}/then/step"), step, &from);
        }
    }
}

/// The step transitions that can repeat: `next` and timeout `goto`
/// (guards fire at most once, so their jumps cannot loop forever).
pub(crate) fn edges(st: &Step, index: &StepIndex<'_>) -> Vec<usize> {
    let mut e = Vec::new();
    if let Some(n) = st.next.as_deref().and_then(|n| index.get(n)) {
        e.push(n);
    }
    if let OnTimeout::Goto { step } = &st.timeout.then
        && let Some(t) = index.get(step)
    {
        e.push(t);
    }
    e
}

fn reachability(s: &Schedule, index: &StepIndex<'_>, out: &mut Vec<Diagnostic>) {
    if s.steps.is_empty() {
        return;
    }
    let mut seen = vec![false; s.steps.len()];
    let mut stack = vec![0usize];
    for guard in &s.guards {
        if let GuardAction::Goto { step } = &guard.then {
            stack.extend(index.get(step));
        }
    }
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut seen[i], true) {
            continue;
        }
        stack.extend(edges(&s.steps[i], index));
    }
    for (i, st) in s.steps.iter().enumerate() {
        if !seen[i] {
            out.push(Diagnostic::new(
                Code::UnreachableStep,
                format!("/steps/{i}"),
                format!("step `{}` can never be reached", st.id),
                "execution starts at the first step and follows `next`, timeout `goto` and guard `goto`; link the step or remove it",
            ));
        }
    }
}

/// Finds loops made of `next` and timeout `goto` edges (Tarjan's strongly
/// connected components).
fn loops(s: &Schedule, index: &StepIndex<'_>, out: &mut Vec<Diagnostic>) {
    let n = s.steps.len();
    let adj: Vec<Vec<usize>> = s.steps.iter().map(|st| edges(st, index)).collect();
    let mut t = Tarjan {
        adj: &adj,
        index: vec![None; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        components: Vec::new(),
    };
    for v in 0..n {
        if t.index[v].is_none() {
            t.visit(v);
        }
    }
    let mut components = t.components;
    components.sort();
    for comp in components {
        let cyclic = comp.len() > 1 || adj[comp[0]].contains(&comp[0]);
        if !cyclic {
            continue;
        }
        let first = comp[0];
        let names: Vec<&str> = comp.iter().map(|&i| s.steps[i].id.as_str()).collect();
        let st = &s.steps[first];
        let pointer = match st.next.as_deref().and_then(|n| index.get(n)) {
            Some(j) if comp.contains(&j) => format!("/steps/{first}/next"),
            _ => format!("/steps/{first}/timeout/then/step"),
        };
        out.push(Diagnostic::new(
            Code::UnboundedLoop,
            pointer,
            format!(
                "steps {} form a loop with no bound",
                names
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            "loops must be bounded: use `repeat until <predicate> at most N times` on a step instead of jumping back",
        ));
    }
}

struct Tarjan<'a> {
    adj: &'a [Vec<usize>],
    index: Vec<Option<usize>>,
    low: Vec<usize>,
    on_stack: Vec<bool>,
    stack: Vec<usize>,
    next: usize,
    components: Vec<Vec<usize>>,
}

impl Tarjan<'_> {
    fn visit(&mut self, v: usize) {
        self.index[v] = Some(self.next);
        self.low[v] = self.next;
        self.next += 1;
        self.stack.push(v);
        self.on_stack[v] = true;
        for &w in &self.adj[v] {
            match self.index[w] {
                None => {
                    self.visit(w);
                    self.low[v] = self.low[v].min(self.low[w]);
                }
                Some(iw) if self.on_stack[w] => self.low[v] = self.low[v].min(iw),
                _ => {}
            }
        }
        if Some(self.low[v]) == self.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = self.stack.pop() {
                self.on_stack[w] = false;
                comp.push(w);
                if w == v {
                    break;
                }
            }
            comp.sort();
            self.components.push(comp);
        }
    }
}

fn predicates(s: &Schedule, out: &mut Vec<Diagnostic>) {
    for site in sites(s) {
        let depth = site.pred.depth();
        if depth > MAX_PREDICATE_DEPTH {
            out.push(Diagnostic::new(
                Code::NestingTooDeep,
                site.pointer.clone(),
                format!("this predicate nests {depth} deep; at most {MAX_PREDICATE_DEPTH} levels are allowed"),
                "flatten it: all(all(a, b), c) is all(a, b, c), and not(any(a, b)) is all(not(a), not(b))",
            ));
        }
        walk(site.pred, &site.pointer, &mut |node, ptr| {
            if let Predicate::All { args } | Predicate::Any { args } = node
                && args.is_empty()
            {
                let name = if matches!(node, Predicate::All { .. }) {
                    "all"
                } else {
                    "any"
                };
                out.push(Diagnostic::new(
                    Code::EmptyCombinator,
                    ptr,
                    format!("`{name}()` has no operands"),
                    "give it at least one predicate, or remove it",
                ));
            }
        });
        // Captured vehicles are in scope only in the `done` of the step
        // that captures them.
        let captures: BTreeSet<&str> = match (site.role, site.step) {
            (Role::Done, Some(i)) => s.steps[i].capture.iter().map(|c| c.name.as_str()).collect(),
            _ => BTreeSet::new(),
        };
        quantities(site.pred, &site.pointer, &mut |q, ptr| {
            if let Some(VehicleRef::Captured { name }) = q.vehicle()
                && !captures.contains(name.as_str())
            {
                let help = match site.role {
                        Role::Done => {
                            let step = site.step.map_or("", |i| s.steps[i].id.as_str());
                            format!("add `capture {name} = lead` (or another slot) to step `{step}`")
                        }
                        Role::Start => "vehicles are captured when the step starts, after its start condition; refer to a slot such as `lead` here".to_string(),
                        Role::Until => "captures are made anew each run of a repeated step; refer to a slot such as `lead` here".to_string(),
                        Role::Guard => "guards cannot see captured vehicles; refer to a slot such as `lead`".to_string(),
                    };
                out.push(Diagnostic::new(
                    Code::UnknownCapture,
                    format!("{ptr}/vehicle/name"),
                    format!("no vehicle named `{name}` is captured here"),
                    help,
                ));
            }
        });
    }
}
