//! Types, units and ranges: only like quantities are compared, constants
//! and planner parameters lie in sane ranges, durations within the horizon.

use super::{calls, sites, walk};
use crate::ast::*;
use crate::context::Context;
use crate::diagnostic::{Code, Diagnostic};
use crate::syntax::printer;

/// Used as the horizon when the context does not give one (s).
pub const DEFAULT_HORIZON: f64 = 3600.0;

/// The sane range of constants compared with `q`, and the code for
/// violations.
fn range(q: &Quantity, horizon: f64) -> Option<(f64, f64, Code)> {
    use Quantity::*;
    Some(match q {
        Speed | SpeedLimit => (0.0, 70.0, Code::OutOfRange),
        RelSpeed { .. } => (-70.0, 70.0, Code::OutOfRange),
        Accel => (-10.0, 10.0, Code::OutOfRange),
        Gap { .. } => (0.0, 500.0, Code::OutOfRange),
        AheadOf { .. } => (-500.0, 500.0, Code::OutOfRange),
        Ttc { .. } | Headway { .. } => (0.0, 60.0, Code::OutOfRange),
        LaneIndex | LaneCount => (0.0, 16.0, Code::OutOfRange),
        DistTo { .. } => (-1000.0, 10000.0, Code::OutOfRange),
        Elapsed => (0.0, horizon, Code::DurationOutOfRange),
        Traveled => (0.0, 70.0 * horizon, Code::OutOfRange),
        Const { .. } => return None,
    })
}

fn describe(q: &Quantity) -> String {
    printer::quantity(q)
}

pub(super) fn check(s: &Schedule, ctx: &Context, out: &mut Vec<Diagnostic>) {
    let horizon = ctx.horizon.unwrap_or(DEFAULT_HORIZON);
    for site in sites(s) {
        walk(site.pred, &site.pointer, &mut |node, ptr| {
            let Predicate::Compare { cmp, lhs, rhs } = node else {
                return;
            };
            if lhs.unit() != rhs.unit() {
                let example = match lhs {
                    Quantity::Const { .. } => describe(rhs),
                    _ => describe(lhs),
                };
                out.push(Diagnostic::new(
                    Code::UnitMismatch,
                    ptr,
                    format!(
                        "`{} {} {}` compares {} with {}",
                        describe(lhs),
                        cmp.symbol(),
                        describe(rhs),
                        lhs.unit().dimension(),
                        rhs.unit().dimension()
                    ),
                    format!(
                        "compare like with like: `{example}` is {}",
                        if matches!(lhs, Quantity::Const { .. }) {
                            rhs.unit().dimension()
                        } else {
                            lhs.unit().dimension()
                        }
                    ),
                ));
                return;
            }
            for (konst, other, side) in [(rhs, lhs, "rhs"), (lhs, rhs, "lhs")] {
                let Quantity::Const { value, unit } = konst else {
                    continue;
                };
                let Some((lo, hi, code)) = range(other, horizon) else {
                    continue;
                };
                let integral = *unit != Unit::Lanes || value.fract() == 0.0;
                if !(value.is_finite() && *value >= lo && *value <= hi && integral) {
                    let shown = if *unit == Unit::Lanes {
                        String::new()
                    } else {
                        format!(" {}", unit.symbol())
                    };
                    out.push(Diagnostic::new(
                        code,
                        format!("{ptr}/{side}/value"),
                        format!(
                            "{value}{shown} is outside the sane range of `{}`: {lo} to {hi}{shown}{}",
                            describe(other),
                            if integral { "" } else { " (whole numbers)" }
                        ),
                        if code == Code::DurationOutOfRange {
                            "durations must lie within the scenario horizon".to_string()
                        } else {
                            format!("use a value from {lo} to {hi}{shown}")
                        },
                    ));
                }
            }
        });
    }
    for (ptr, call, _) in calls(s) {
        params(&ptr, call, out);
    }
    for (i, st) in s.steps.iter().enumerate() {
        let after = st.timeout.after;
        if !(after.is_finite() && after > 0.0 && after <= horizon) {
            out.push(Diagnostic::new(
                Code::DurationOutOfRange,
                format!("/steps/{i}/timeout/after"),
                format!(
                    "the timeout of step `{}` is {after} s; it must be above 0 and at most the horizon, {horizon} s",
                    st.id
                ),
                "every step needs a positive timeout within the scenario",
            ));
        }
        if let Some(d) = st.debounce
            && !(d.is_finite() && d > 0.0 && d < after)
        {
            out.push(Diagnostic::new(
                    Code::DurationOutOfRange,
                    format!("/steps/{i}/for"),
                    format!(
                        "step `{}` debounces for {d} s, but it must be above 0 and shorter than its timeout ({after} s)",
                        st.id
                    ),
                    "shorten the `for` duration or lengthen the timeout",
                ));
        }
    }
    for (g, guard) in s.guards.iter().enumerate() {
        if let Some(d) = guard.debounce
            && !(d.is_finite() && d > 0.0 && d <= horizon)
        {
            out.push(Diagnostic::new(
                    Code::DurationOutOfRange,
                    format!("/guards/{g}/for"),
                    format!(
                        "guard `{}` debounces for {d} s; it must be above 0 and at most the horizon, {horizon} s",
                        guard.id
                    ),
                    "use a short debounce such as `for 0.5 s`",
                ));
        }
    }
}

fn param(
    out: &mut Vec<Diagnostic>,
    ptr: &str,
    name: &str,
    value: f64,
    (lo, lo_open): (f64, bool),
    hi: f64,
    unit: &str,
) {
    let above_lo = if lo_open { value > lo } else { value >= lo };
    if !(value.is_finite() && above_lo && value <= hi) {
        let lo_text = if lo_open {
            format!("above {lo}")
        } else {
            format!("from {lo}")
        };
        out.push(Diagnostic::new(
            Code::OutOfRange,
            format!("{ptr}/{name}"),
            format!("`{name}` = {value} {unit} is out of range: {lo_text} to {hi} {unit}"),
            format!("use a value {lo_text} to {hi} {unit}"),
        ));
    }
}

fn params(ptr: &str, call: &PlannerCall, out: &mut Vec<Diagnostic>) {
    if let Some(v) = call.target_speed() {
        param(out, ptr, "target_speed", v, (0.0, false), 70.0, "m/s");
    }
    match call {
        PlannerCall::KeepLane {
            headway: Some(h), ..
        } => param(out, ptr, "headway", *h, (0.0, true), 10.0, "s"),
        PlannerCall::Accelerate { accel, .. } => {
            param(out, ptr, "accel", *accel, (0.0, true), 6.0, "m/s^2")
        }
        PlannerCall::Decelerate { decel, .. } => {
            param(out, ptr, "decel", *decel, (0.0, true), 10.0, "m/s^2")
        }
        _ => {}
    }
}
