//! One test per diagnostic code, each checking the code, severity, JSON
//! pointer and (for text input) the span; plus "all findings", rendering
//! and JSON emission.

use point_schedule_dsl::diagnostic::{Code, Diagnostic, Severity, render_text, to_json};
use point_schedule_dsl::{Context, Document, Format, check, json, syntax};

/// A valid base schedule for `ctx()`: change left, then keep lane.
const BASE: &str = r#"
schedule version 1
behaviours [change_left, keep_lane]
rationale "base"

step a {
  plan change_left()
  done when all(in_lane(target), planner_is(done))
  timeout 10 s -> abort
  next b
}

step b {
  plan keep_lane()
  done when elapsed >= 3 s
  timeout 5 s -> skip
  next end
}
"#;

fn ctx() -> Context {
    Context::road(3, 1, 30.0, 15.0).with_ego_speed(20.0)
}

fn doc(text: &str) -> Document {
    Document::parse("test.dsl", text, Format::Text).unwrap_or_else(|e| panic!("{}", e.render()))
}

/// Checks `text` in `ctx` and returns the findings with `code`, asserting
/// there is at least one.
fn findings(text: &str, ctx: &Context, code: Code) -> (Document, Vec<Diagnostic>) {
    let d = doc(text);
    let all = d.check(ctx);
    let hits: Vec<Diagnostic> = all.iter().filter(|x| x.code == code).cloned().collect();
    assert!(
        !hits.is_empty(),
        "expected {code}, got:\n{}",
        d.render(&all)
    );
    for h in &hits {
        assert_eq!(h.severity, code.severity());
        assert!(h.span.is_some(), "text findings carry spans: {h:?}");
    }
    (d, hits)
}

fn spanned<'a>(d: &'a Document, x: &Diagnostic) -> &'a str {
    let s = x.span.unwrap();
    &d.text[s.offset..s.end()]
}

fn replace(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from}");
    BASE.replacen(from, to, 1)
}

#[test]
fn base_is_clean() {
    let d = doc(BASE);
    let all = d.check(&ctx());
    assert!(all.is_empty(), "{}", d.render(&all));
}

#[test]
fn e001_syntax() {
    let text = replace("plan keep_lane()", "plan fly_away()");
    let err = Document::parse("t.dsl", &text, Format::Text).unwrap_err();
    let d = err.diagnostic().unwrap();
    assert_eq!(d.code, Code::Syntax);
    let s = d.span.unwrap();
    assert_eq!(&text[s.offset..s.end()], "fly_away");
    assert!(d.message.contains("unknown planner"), "{}", d.message);
    assert!(d.help.contains("keep_lane"), "{}", d.help);
    assert_eq!(d.pointer, "/steps/1/plan");
    // A missing mandatory clause is reported at the step's closing brace.
    let text = replace("  timeout 5 s -> skip\n", "");
    let err = syntax::parse(&text).unwrap_err();
    assert!(
        err.message.contains("has no `timeout` clause"),
        "{}",
        err.message
    );
}

#[test]
fn e002_json() {
    let text = r#"{"version": 1, "behaviours": ["keep_lane"], "steps": [
        {"id": "a", "plan": {"planner": "keep_lane", "target_speed": null, "headway": null},
         "done": {"op": "is_rightmost"},
         "timeout": {"after": "ten", "then": {"action": "skip"}}}]}"#;
    let d = json::load_json(text).unwrap_err();
    assert_eq!(d.code, Code::Json);
    assert_eq!(d.pointer, "/steps/0/timeout/after");
    let s = d.span.unwrap();
    assert!(
        text[..s.end()].ends_with("\"ten\""),
        "{:?}",
        &text[..s.end()]
    );
    // Unknown fields are refused, with the place.
    let d = json::load_json(r#"{"version": 1, "behaviours": [], "steps": [], "colour": 3}"#)
        .unwrap_err();
    assert_eq!(d.code, Code::Json);
    assert!(
        d.message.contains("unknown field `colour`"),
        "{}",
        d.message
    );
    // Also inside tagged unions (predicates, quantities, planner calls).
    let mut v = serde_json::to_value(syntax::parse(BASE).unwrap().0).unwrap();
    v["steps"][1]["done"]["lhs"]["colour"] = serde_json::json!(3);
    let d = json::load_json(&v.to_string()).unwrap_err();
    assert_eq!(d.code, Code::Json);
    assert!(d.message.contains("colour"), "{}", d.message);
    assert!(d.pointer.starts_with("/steps/1/done"), "{}", d.pointer);
    let mut v = serde_json::to_value(syntax::parse(BASE).unwrap().0).unwrap();
    v["steps"][0]["plan"]["planner"] = serde_json::json!("teleport");
    let d = json::load_json(&v.to_string()).unwrap_err();
    assert!(d.message.contains("teleport"), "{}", d.message);
    assert_eq!(d.pointer, "/steps/0/plan/planner");
    // Not JSON at all.
    let d = json::load_json("steps: []").unwrap_err();
    assert_eq!(d.code, Code::Json);
    assert_eq!(d.span.unwrap().offset, 0);
}

#[test]
fn e003_version() {
    let (d, hits) = findings(&replace("version 1", "version 2"), &ctx(), Code::Version);
    assert_eq!(hits[0].pointer, "/version");
    assert_eq!(spanned(&d, &hits[0]), "2");
}

#[test]
fn e101_duplicate_id() {
    let text = replace("step b {", "step a {").replace("next b", "next a");
    let (d, hits) = findings(&text, &ctx(), Code::DuplicateId);
    assert_eq!(hits[0].pointer, "/steps/1/id");
    assert_eq!(spanned(&d, &hits[0]), "a");
}

#[test]
fn e102_unknown_step() {
    let (d, hits) = findings(&replace("next b", "next c"), &ctx(), Code::UnknownStep);
    assert_eq!(hits[0].pointer, "/steps/0/next");
    assert_eq!(spanned(&d, &hits[0]), "c");
    assert!(hits[0].help.contains("a, b"), "{}", hits[0].help);
    let text = replace("timeout 10 s -> abort", "timeout 10 s -> goto nowhere");
    let (_, hits) = findings(&text, &ctx(), Code::UnknownStep);
    assert_eq!(hits[0].pointer, "/steps/0/timeout/then/step");
}

#[test]
fn e103_unreachable_step() {
    let text = format!(
        "{BASE}\nstep orphan {{\n  plan keep_lane()\n  done when elapsed >= 1 s\n  timeout 2 s -> skip\n  next end\n}}\n"
    );
    let (d, hits) = findings(&text, &ctx(), Code::UnreachableStep);
    assert_eq!(hits[0].pointer, "/steps/2");
    assert!(spanned(&d, &hits[0]).starts_with("step orphan {"));
    // A guard's goto makes a step reachable.
    let guarded = format!("{text}\nguard g {{\n  when speed > 29 m/s\n  then goto orphan\n}}\n");
    let codes: Vec<Code> = doc(&guarded).check(&ctx()).iter().map(|x| x.code).collect();
    assert!(!codes.contains(&Code::UnreachableStep), "{codes:?}");
}

#[test]
fn e104_unbounded_loop() {
    let (_, hits) = findings(&replace("next end", "next a"), &ctx(), Code::UnboundedLoop);
    assert_eq!(hits.len(), 1);
    assert!(hits[0].message.contains("`a`, `b`"), "{}", hits[0].message);
    // A timeout that jumps back to its own step loops too.
    let text = replace("timeout 5 s -> skip", "timeout 5 s -> goto b");
    let (_, hits) = findings(&text, &ctx(), Code::UnboundedLoop);
    assert_eq!(hits[0].pointer, "/steps/1/timeout/then/step");
}

#[test]
fn e105_no_steps() {
    let s = syntax::parse("schedule version 1 behaviours [keep_lane]")
        .unwrap()
        .0;
    let all = check(&s, &ctx());
    let hit = all.iter().find(|x| x.code == Code::NoSteps).expect("E105");
    assert_eq!(hit.pointer, "/steps");
}

#[test]
fn e106_repeat_bound() {
    for bad in ["0", "11"] {
        let text = replace(
            "  timeout 10 s -> abort",
            &format!("  repeat until is_leftmost at most {bad} times\n  timeout 10 s -> abort"),
        );
        let (d, hits) = findings(&text, &ctx(), Code::RepeatBound);
        assert_eq!(hits[0].pointer, "/steps/0/repeat/max_times");
        assert_eq!(spanned(&d, &hits[0]), bad);
    }
}

#[test]
fn e107_unknown_capture() {
    let text = replace("elapsed >= 3 s", "ahead_of(captured(truck)) >= 10 m");
    let (d, hits) = findings(&text, &ctx(), Code::UnknownCapture);
    assert_eq!(hits[0].pointer, "/steps/1/done/lhs/vehicle/name");
    assert_eq!(spanned(&d, &hits[0]), "truck");
    // With the capture it is fine.
    let ok = text.replace(
        "plan keep_lane()",
        "plan keep_lane()\n  capture truck = right_lead",
    );
    let codes: Vec<Code> = doc(&ok).check(&ctx()).iter().map(|x| x.code).collect();
    assert!(!codes.contains(&Code::UnknownCapture), "{codes:?}");
}

#[test]
fn e108_nesting_too_deep() {
    let deep = "all(any(not(all(not(is_rightmost)))))";
    let (_, hits) = findings(
        &replace("elapsed >= 3 s", deep),
        &ctx(),
        Code::NestingTooDeep,
    );
    assert_eq!(hits[0].pointer, "/steps/1/done");
    // Depth 4 is allowed.
    let ok = replace("elapsed >= 3 s", "all(any(not(elapsed < 3 s)))");
    let codes: Vec<Code> = doc(&ok).check(&ctx()).iter().map(|x| x.code).collect();
    assert!(!codes.contains(&Code::NestingTooDeep), "{codes:?}");
    // The parser refuses absurd nesting instead of overflowing its stack.
    let absurd = "not(".repeat(10_000) + "is_rightmost" + &")".repeat(10_000);
    let err = syntax::parse(&replace("elapsed >= 3 s", &absurd)).unwrap_err();
    assert_eq!(err.code, Code::NestingTooDeep);
}

#[test]
fn e109_empty_combinator() {
    let text = replace("elapsed >= 3 s", "any(elapsed >= 3 s, all())");
    let (d, hits) = findings(&text, &ctx(), Code::EmptyCombinator);
    assert_eq!(hits[0].pointer, "/steps/1/done/args/1");
    assert_eq!(spanned(&d, &hits[0]), "all()");
}

#[test]
fn e110_invalid_identifier() {
    let mut s = syntax::parse(BASE).unwrap().0;
    s.steps[1].id = "step two".into();
    s.steps[0].next = Some("step two".into());
    let all = check(&s, &ctx());
    let hit = all
        .iter()
        .find(|x| x.code == Code::InvalidIdentifier)
        .expect("E110");
    assert_eq!(hit.pointer, "/steps/1/id");
    s.steps[1].id = "end".into();
    s.steps[0].next = Some("end".into());
    assert!(
        check(&s, &ctx())
            .iter()
            .any(|x| x.code == Code::InvalidIdentifier)
    );
}

#[test]
fn e111_hold_changes_lane() {
    let text = replace(
        "plan keep_lane()",
        "plan keep_lane()\n  start when gap(right, front) > 20 m hold change_right()",
    );
    let (d, hits) = findings(&text, &ctx(), Code::HoldChangesLane);
    assert_eq!(hits[0].pointer, "/steps/1/start/hold");
    assert_eq!(spanned(&d, &hits[0]), "change_right()");
}

#[test]
fn e201_unit_mismatch() {
    let (d, hits) = findings(
        &replace("elapsed >= 3 s", "speed > 20 m"),
        &ctx(),
        Code::UnitMismatch,
    );
    assert_eq!(hits[0].pointer, "/steps/1/done");
    assert_eq!(spanned(&d, &hits[0]), "speed > 20 m");
    assert!(
        hits[0].message.contains("a speed (m/s)") && hits[0].message.contains("a distance (m)")
    );
    // Quantity against quantity too.
    let (_, hits) = findings(
        &replace("elapsed >= 3 s", "gap(current, front) > speed"),
        &ctx(),
        Code::UnitMismatch,
    );
    assert_eq!(hits.len(), 1);
    // Planner parameters with the wrong unit are refused by the parser
    // with the same code.
    let err = syntax::parse(&replace(
        "plan keep_lane()",
        "plan keep_lane(target_speed = 20 m)",
    ))
    .unwrap_err();
    assert_eq!(err.code, Code::UnitMismatch);
}

#[test]
fn e202_out_of_range() {
    let text = replace("elapsed >= 3 s", "gap(left, front) > 600 m")
        .replace("plan keep_lane()", "plan keep_lane(target_speed = 80 m/s)");
    let (d, hits) = findings(&text, &ctx(), Code::OutOfRange);
    let pointers: Vec<&str> = hits.iter().map(|h| h.pointer.as_str()).collect();
    assert!(
        pointers.contains(&"/steps/1/done/rhs/value"),
        "{pointers:?}"
    );
    assert!(
        pointers.contains(&"/steps/1/plan/target_speed"),
        "{pointers:?}"
    );
    let gap = hits
        .iter()
        .find(|h| h.pointer.ends_with("/rhs/value"))
        .unwrap();
    assert_eq!(spanned(&d, gap), "600");
    // Lane values must be whole numbers.
    let (_, hits) = findings(
        &replace("elapsed >= 3 s", "lane_index >= 1.5"),
        &ctx(),
        Code::OutOfRange,
    );
    assert!(hits[0].message.contains("whole numbers"));
}

#[test]
fn e203_duration_out_of_range() {
    let (d, hits) = findings(
        &replace("timeout 5 s -> skip", "timeout 100 s -> skip"),
        &ctx(),
        Code::DurationOutOfRange,
    );
    assert_eq!(hits[0].pointer, "/steps/1/timeout/after");
    assert_eq!(spanned(&d, &hits[0]), "100 s");
    let (_, hits) = findings(
        &replace("timeout 5 s -> skip", "for 6 s\n  timeout 5 s -> skip"),
        &ctx(),
        Code::DurationOutOfRange,
    );
    assert_eq!(hits[0].pointer, "/steps/1/for");
    // Elapsed compared beyond the horizon.
    let (_, hits) = findings(
        &replace("elapsed >= 3 s", "elapsed >= 30 s"),
        &ctx(),
        Code::DurationOutOfRange,
    );
    assert_eq!(hits[0].pointer, "/steps/1/done/rhs/value");
}

#[test]
fn e301_change_right_from_rightmost() {
    let text = replace(
        "behaviours [change_left, keep_lane]",
        "behaviours [change_right, keep_lane]",
    )
    .replace("plan change_left()", "plan change_right()");
    let rightmost = Context::road(3, 0, 30.0, 15.0);
    let (d, hits) = findings(&text, &rightmost, Code::ChangeRightFromRightmost);
    assert_eq!(hits[0].pointer, "/steps/0/plan");
    assert_eq!(spanned(&d, &hits[0]), "change_right()");
    // From lane 1 it is fine.
    assert!(doc(&text).check(&ctx()).is_empty());
    // A repeat that runs more often than there are lanes to the right.
    let rep = text.replace(
        "  timeout 10 s -> abort",
        "  repeat until lane_index <= 0 at most 3 times\n  timeout 10 s -> abort",
    );
    assert!(
        doc(&rep).check(&ctx()).is_empty(),
        "until stops it at lane 0"
    );
    let rep = text.replace(
        "  timeout 10 s -> abort",
        "  repeat until gap(right, rear) > 100 m at most 3 times\n  timeout 10 s -> abort",
    );
    let (_, hits) = findings(&rep, &ctx(), Code::ChangeRightFromRightmost);
    assert!(
        hits[0].message.contains("second run"),
        "{}",
        hits[0].message
    );
}

#[test]
fn e302_change_left_from_leftmost() {
    let text = replace(
        "behaviours [change_left, keep_lane]",
        "behaviours [change_left, change_left]",
    )
    .replace("plan keep_lane()", "plan change_left()")
    .replace("elapsed >= 3 s", "in_lane(target)");
    let (d, hits) = findings(&text, &ctx(), Code::ChangeLeftFromLeftmost);
    assert_eq!(hits.len(), 1);
    assert_eq!(hits[0].pointer, "/steps/1/plan");
    assert_eq!(spanned(&d, &hits[0]), "change_left()");
    // If the first change might not have happened (its completion does not
    // imply it), the second is still flagged: it may start in lane 2.
    let vague = text.replacen(
        "all(in_lane(target), planner_is(done))",
        "elapsed >= 8 s",
        1,
    );
    findings(&vague, &ctx(), Code::ChangeLeftFromLeftmost);
}

#[test]
fn e303_speed_above_limit() {
    let text = replace("plan keep_lane()", "plan keep_lane(target_speed = 35 m/s)");
    let (d, hits) = findings(&text, &ctx(), Code::SpeedAboveLimit);
    assert_eq!(hits[0].pointer, "/steps/1/plan/target_speed");
    assert_eq!(spanned(&d, &hits[0]), "35 m/s");
    // Unknown limit: no finding.
    assert!(doc(&text).check(&Context::unknown()).is_empty());
}

#[test]
fn e304_unknown_poi() {
    let text = replace("elapsed >= 3 s", "dist_to(\"bakery\") < 10 m");
    let ctx = ctx().with_poi("pharmacy", 0, None);
    let (d, hits) = findings(&text, &ctx, Code::UnknownPoi);
    assert_eq!(hits[0].pointer, "/steps/1/done/lhs/poi");
    assert_eq!(spanned(&d, &hits[0]), "\"bakery\"");
    assert!(hits[0].help.contains("pharmacy"));
    let stop = replace(
        "plan keep_lane()",
        "plan decelerate(target_speed = 0 m/s, decel = 2 m/s^2, stop_at = \"bakery\")",
    )
    .replace("[change_left, keep_lane]", "[change_left, decelerate]")
    .replace("elapsed >= 3 s", "speed <= 0.5 m/s");
    let (_, hits) = findings(&stop, &ctx, Code::UnknownPoi);
    assert_eq!(hits[0].pointer, "/steps/1/plan/stop_at");
}

#[test]
fn e305_lane_out_of_road() {
    let (d, hits) = findings(
        &replace("elapsed >= 3 s", "in_lane(5)"),
        &ctx(),
        Code::LaneOutOfRoad,
    );
    assert_eq!(hits[0].pointer, "/steps/1/done/lane/index");
    assert_eq!(spanned(&d, &hits[0]), "5");
}

#[test]
fn e401_behaviour_mismatch() {
    let text = replace(
        "behaviours [change_left, keep_lane]",
        "behaviours [change_left, accelerate]",
    );
    let (_, hits) = findings(&text, &ctx(), Code::BehaviourMismatch);
    assert_eq!(hits[0].pointer, "/steps/1/plan");
    assert!(
        hits[0].message.contains("`accelerate`"),
        "{}",
        hits[0].message
    );
    let text = replace(
        "behaviours [change_left, keep_lane]",
        "behaviours [change_left]",
    );
    let (_, hits) = findings(&text, &ctx(), Code::BehaviourMismatch);
    assert!(hits[0].message.contains("after the declared sequence ends"));
    let text = replace("behaviours [change_left, keep_lane]", "behaviours []");
    let (_, hits) = findings(&text, &ctx(), Code::BehaviourMismatch);
    assert_eq!(hits[0].pointer, "/behaviours");
}

#[test]
fn w402_constant_predicate() {
    let (d, hits) = findings(
        &replace("elapsed >= 3 s", "elapsed >= 0 s"),
        &ctx(),
        Code::ConstantPredicate,
    );
    assert_eq!(hits[0].severity, Severity::Warning);
    assert_eq!(spanned(&d, &hits[0]), "elapsed >= 0 s");
    // Constant facts of the road.
    findings(
        &replace("elapsed >= 3 s", "lane_count >= 2"),
        &ctx(),
        Code::ConstantPredicate,
    );
    // Waiting for the lane we are already in.
    let (_, hits) = findings(
        &replace("elapsed >= 3 s", "in_lane(2)"),
        &ctx(),
        Code::ConstantPredicate,
    );
    assert!(hits[0].message.contains("already holds"));
    // A guard that holds at the start interrupts at once.
    let g = format!("{BASE}\nguard g {{\n  when speed > 10 m/s\n  then abort\n}}\n");
    let (_, hits) = findings(&g, &ctx(), Code::ConstantPredicate);
    assert_eq!(hits[0].pointer, "/guards/0/when");
    // Warnings alone do not stop a schedule.
    let checked = point_schedule_dsl::CheckedSchedule::new(doc(&g).schedule, &ctx()).unwrap();
    assert_eq!(checked.warnings().len(), 1);
}

#[test]
fn w403_impossible_predicate() {
    // The issue's example: waiting for speed > 20 m/s while decelerating.
    let text = replace(
        "plan keep_lane()",
        "plan decelerate(target_speed = 5 m/s, decel = 2 m/s^2)",
    )
    .replace("[change_left, keep_lane]", "[change_left, decelerate]")
    .replace("elapsed >= 3 s", "speed > 20 m/s");
    let (d, hits) = findings(&text, &ctx(), Code::ImpossiblePredicate);
    assert_eq!(hits[0].pointer, "/steps/1/done");
    assert_eq!(spanned(&d, &hits[0]), "speed > 20 m/s");
    assert!(
        hits[0].message.contains("does not rise while decelerating"),
        "{}",
        hits[0].message
    );
    // Accelerating towards 25 m/s never gets below the start speed of 20.
    let acc = BASE
        .replace("[change_left, keep_lane]", "[accelerate, keep_lane]")
        .replace(
            "plan change_left()",
            "plan accelerate(target_speed = 25 m/s, accel = 1 m/s^2)",
        )
        .replace("all(in_lane(target), planner_is(done))", "speed < 15 m/s");
    findings(&acc, &ctx(), Code::ImpossiblePredicate);
    // Waiting longer than the timeout.
    findings(
        &replace("elapsed >= 3 s", "elapsed >= 6 s"),
        &ctx(),
        Code::ImpossiblePredicate,
    );
    // A lane change to the left never reaches the rightmost lane.
    let (_, hits) = findings(
        &replace("all(in_lane(target), planner_is(done))", "is_rightmost"),
        &ctx(),
        Code::ImpossiblePredicate,
    );
    assert_eq!(hits[0].pointer, "/steps/0/done");
}

#[test]
fn every_code_has_a_stable_distinct_string() {
    let mut seen = std::collections::HashSet::new();
    for c in Code::ALL {
        assert!(seen.insert(c.as_str()), "{c} twice");
        assert_eq!(c.as_str().len(), 4);
        let expect = if c.as_str().starts_with('W') {
            Severity::Warning
        } else {
            Severity::Error
        };
        assert_eq!(c.severity(), expect);
    }
}

#[test]
fn all_findings_are_returned_not_just_the_first() {
    let text = replace("next b", "next c")
        .replace("elapsed >= 3 s", "speed > 20 m")
        .replace("timeout 5 s -> skip", "timeout 99 s -> skip")
        .replace("plan keep_lane()", "plan keep_lane(target_speed = 40 m/s)");
    let all = doc(&text).check(&ctx());
    let codes: Vec<&str> = all.iter().map(|x| x.code.as_str()).collect();
    for code in ["E102", "E103", "E201", "E203", "E303", "E401"] {
        assert!(codes.contains(&code), "{code} missing from {codes:?}");
    }
    // Errors come before warnings.
    let first_warning = all.iter().position(|x| !x.is_error()).unwrap_or(all.len());
    assert!(all[first_warning..].iter().all(|x| !x.is_error()));
}

#[test]
fn miette_rendering_shows_code_message_help_and_source() {
    let d = doc(&replace("elapsed >= 3 s", "speed > 20 m"));
    let all = d.check(&ctx());
    let out = render_text(&all, "test.dsl", &d.text);
    assert!(out.contains("E201"), "{out}");
    assert!(out.contains("unit-mismatch"), "{out}");
    assert!(
        out.contains("compares a speed (m/s) with a distance (m)"),
        "{out}"
    );
    assert!(out.contains("compare like with like"), "{out}");
    assert!(
        out.contains("done when speed > 20 m"),
        "the source line is shown:\n{out}"
    );
    assert!(out.contains("test.dsl"), "{out}");
}

#[test]
fn json_emission_has_code_pointer_and_line_column() {
    let d = doc(&replace("elapsed >= 3 s", "speed > 20 m"));
    let all = d.check(&ctx());
    let v = to_json(&all, Some(&d.text));
    let first = &v.as_array().unwrap()[0];
    assert_eq!(first["code"], "E201");
    assert_eq!(first["name"], "unit-mismatch");
    assert_eq!(first["severity"], "error");
    assert_eq!(first["pointer"], "/steps/1/done");
    let line = d
        .text
        .lines()
        .position(|l| l.contains("speed > 20 m"))
        .unwrap()
        + 1;
    assert_eq!(first["span"]["line"], line);
    assert_eq!(first["span"]["column"], 13, "after `  done when `");
}

#[test]
fn json_input_findings_carry_pointers_and_spans() {
    let mut s = syntax::parse(BASE).unwrap().0;
    s.steps[1].timeout.after = 99.0;
    let text = json::to_json_pretty(&s);
    let d = Document::parse("t.json", &text, Format::Json).unwrap();
    let all = d.check(&ctx());
    let hit = all
        .iter()
        .find(|x| x.code == Code::DurationOutOfRange)
        .unwrap();
    assert_eq!(hit.pointer, "/steps/1/timeout/after");
    let sp = hit.span.unwrap();
    assert_eq!(&text[sp.offset..sp.end()], "99.0");
}
