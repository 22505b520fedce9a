//! The pretty printer: the canonical text form of a schedule. Numbers use
//! Rust's shortest round-tripping decimal form, so `parse(print(s)) == s`.

use crate::ast::*;
use std::fmt::Write;

/// Prints a schedule in the text syntax.
pub fn print(s: &Schedule) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "schedule version {}", s.version);
    let bs: Vec<&str> = s.behaviours.iter().map(|b| b.name()).collect();
    let _ = writeln!(out, "behaviours [{}]", bs.join(", "));
    if !s.intents.is_empty() {
        let is: Vec<String> = s.intents.iter().map(intent).collect();
        let _ = writeln!(out, "intents [{}]", is.join(", "));
    }
    let _ = writeln!(out, "rationale {}", quote(&s.rationale));
    for step in &s.steps {
        out.push('\n');
        print_step(&mut out, step);
    }
    for g in &s.guards {
        out.push('\n');
        let _ = writeln!(out, "guard {} {{", g.id);
        let _ = writeln!(out, "  when {}", predicate(&g.when));
        if let Some(d) = g.debounce {
            let _ = writeln!(out, "  for {} s", num(d));
        }
        let action = match &g.then {
            GuardAction::Abort => "abort".to_string(),
            GuardAction::Goto { step } => format!("goto {step}"),
            GuardAction::Switch { plan } => format!("switch {}", call(plan)),
        };
        let _ = writeln!(out, "  then {action}");
        out.push_str("}\n");
    }
    out
}

fn intent(spec: &crate::intent::IntentSpec) -> String {
    let mut args = Vec::new();
    if let Some(place) = &spec.place {
        args.push(format!("place = {}", quote(place)));
    }
    if let Some(v) = spec.target_speed_mps {
        args.push(format!("target_speed = {} m/s", num(v)));
    }
    if args.is_empty() {
        spec.intent.name().to_string()
    } else {
        format!("{}({})", spec.intent.name(), args.join(", "))
    }
}

fn print_step(out: &mut String, step: &Step) {
    let _ = writeln!(out, "step {} {{", step.id);
    let _ = writeln!(out, "  plan {}", call(&step.plan));
    for c in &step.capture {
        let _ = writeln!(out, "  capture {} = {}", c.name, c.vehicle.name());
    }
    if let Some(start) = &step.start {
        let _ = writeln!(
            out,
            "  start when {} hold {}",
            predicate(&start.when),
            call(&start.hold)
        );
    }
    let _ = writeln!(out, "  done when {}", predicate(&step.done));
    if let Some(d) = step.debounce {
        let _ = writeln!(out, "  for {} s", num(d));
    }
    if let Some(r) = &step.repeat {
        let _ = writeln!(
            out,
            "  repeat until {} at most {} times",
            predicate(&r.until),
            r.max_times
        );
    }
    let then = match &step.timeout.then {
        OnTimeout::Abort => "abort".to_string(),
        OnTimeout::Skip => "skip".to_string(),
        OnTimeout::Goto { step } => format!("goto {step}"),
    };
    let _ = writeln!(out, "  timeout {} s -> {then}", num(step.timeout.after));
    let _ = writeln!(out, "  next {}", step.next.as_deref().unwrap_or("end"));
    out.push_str("}\n");
}

/// Prints a number in its shortest round-tripping form.
pub fn num(v: f64) -> String {
    format!("{v}")
}

/// Quotes and escapes a string literal.
pub fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            '\0' => out.push_str("\\0"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{{{:x}}}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Prints a planner call, e.g. `accelerate(target_speed = 25 m/s, accel = 1.5 m/s^2)`.
pub fn call(c: &PlannerCall) -> String {
    let mut params: Vec<String> = Vec::new();
    let speed = |v: f64| format!("{} m/s", num(v));
    match c {
        PlannerCall::KeepLane {
            target_speed,
            headway,
        } => {
            if let Some(v) = target_speed {
                params.push(format!("target_speed = {}", speed(*v)));
            }
            if let Some(h) = headway {
                params.push(format!("headway = {} s", num(*h)));
            }
        }
        PlannerCall::ChangeLeft { target_speed } | PlannerCall::ChangeRight { target_speed } => {
            if let Some(v) = target_speed {
                params.push(format!("target_speed = {}", speed(*v)));
            }
        }
        PlannerCall::Accelerate {
            target_speed,
            accel,
        } => {
            params.push(format!("target_speed = {}", speed(*target_speed)));
            params.push(format!("accel = {} m/s^2", num(*accel)));
        }
        PlannerCall::Decelerate {
            target_speed,
            decel,
            stop_at,
        } => {
            params.push(format!("target_speed = {}", speed(*target_speed)));
            params.push(format!("decel = {} m/s^2", num(*decel)));
            if let Some(p) = stop_at {
                params.push(format!("stop_at = {}", quote(p)));
            }
        }
    }
    format!("{}({})", c.behaviour().name(), params.join(", "))
}

/// Prints a predicate on one line.
pub fn predicate(p: &Predicate) -> String {
    match p {
        Predicate::All { args } | Predicate::Any { args } => {
            let name = if matches!(p, Predicate::All { .. }) {
                "all"
            } else {
                "any"
            };
            let inner: Vec<String> = args.iter().map(predicate).collect();
            format!("{name}({})", inner.join(", "))
        }
        Predicate::Not { arg } => format!("not({})", predicate(arg)),
        Predicate::Compare { cmp, lhs, rhs } => {
            format!("{} {} {}", quantity(lhs), cmp.symbol(), quantity(rhs))
        }
        Predicate::LaneExists { side } => format!(
            "lane_exists({})",
            match side {
                Neighbour::Left => "left",
                Neighbour::Right => "right",
            }
        ),
        Predicate::IsRightmost => "is_rightmost".into(),
        Predicate::IsLeftmost => "is_leftmost".into(),
        Predicate::InLane { lane } => match lane {
            LaneRef::Target => "in_lane(target)".into(),
            LaneRef::Start => "in_lane(start)".into(),
            LaneRef::Index { index } => format!("in_lane({index})"),
        },
        Predicate::PlannerIs { status } => format!(
            "planner_is({})",
            match status {
                PlannerStatus::Running => "running",
                PlannerStatus::Blocked => "blocked",
                PlannerStatus::Done => "done",
            }
        ),
    }
}

fn vehicle(v: &VehicleRef) -> String {
    match v {
        VehicleRef::Captured { name } => format!("captured({name})"),
        other => other.slot().map_or("?", VehicleSlot::name).to_string(),
    }
}

/// Prints a quantity.
pub fn quantity(q: &Quantity) -> String {
    match q {
        Quantity::Speed => "speed".into(),
        Quantity::Accel => "accel".into(),
        Quantity::SpeedLimit => "speed_limit".into(),
        Quantity::Gap { lane, side } => format!(
            "gap({}, {})",
            match lane {
                Lane::Current => "current",
                Lane::Left => "left",
                Lane::Right => "right",
            },
            match side {
                GapSide::Front => "front",
                GapSide::Rear => "rear",
            }
        ),
        Quantity::RelSpeed { vehicle: v } => format!("rel_speed({})", vehicle(v)),
        Quantity::Ttc { vehicle: v } => format!("ttc({})", vehicle(v)),
        Quantity::Headway { vehicle: v } => format!("headway({})", vehicle(v)),
        Quantity::AheadOf { vehicle: v } => format!("ahead_of({})", vehicle(v)),
        Quantity::LaneIndex => "lane_index".into(),
        Quantity::LaneCount => "lane_count".into(),
        Quantity::DistTo { poi } => format!("dist_to({})", quote(poi)),
        Quantity::Elapsed => "elapsed".into(),
        Quantity::Traveled => "traveled".into(),
        Quantity::Const { value, unit } => match unit {
            Unit::Lanes => num(*value),
            u => format!("{} {}", num(*value), u.symbol()),
        },
    }
}
