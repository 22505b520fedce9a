//! The compiler produces checker-clean schedules for every behaviour
//! sequence that stays on the road in its context.

use point_schedule_dsl::ast::*;
use point_schedule_dsl::compiler::{GAP_FRONT, GAP_REAR, SLOW_FLOOR, SLOW_HOLD, is_legal};
use point_schedule_dsl::{Context, check, compile, syntax};
use proptest::prelude::*;

fn context() -> impl Strategy<Value = Context> {
    (
        1usize..=5,
        0usize..5,
        8.0f64..35.0,
        4.0f64..30.0,
        prop::option::of(0.0f64..35.0),
    )
        .prop_map(|(lanes, ego, limit, horizon, speed)| {
            let mut ctx = Context::road(lanes, ego % lanes, limit, horizon);
            ctx.ego_speed = speed.map(|v| v.min(limit));
            ctx
        })
}

fn behaviours() -> impl Strategy<Value = Vec<Behaviour>> {
    prop::collection::vec(prop::sample::select(Behaviour::ALL.to_vec()), 0..7)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn compiled_schedules_pass_the_checker((ctx, bs) in (context(), behaviours())
        .prop_filter("legal in context", |(ctx, bs)| is_legal(bs, ctx)))
    {
        let s = compile(&bs, &ctx);
        let findings = check(&s, &ctx);
        prop_assert!(findings.is_empty(), "{:?}\n{}", findings, syntax::print(&s));
        if !bs.is_empty() {
            prop_assert_eq!(&s.behaviours, &bs);
        }
        // Without any scene knowledge they pass too.
        let unknown = check(&s, &Context::unknown());
        prop_assert!(unknown.is_empty(), "{:?}", unknown);
    }

    #[test]
    fn illegal_sequences_are_caught((ctx, bs) in (context(), behaviours())
        .prop_filter("illegal in context", |(ctx, bs)| !is_legal(bs, ctx)))
    {
        let s = compile(&bs, &ctx);
        let codes: Vec<&str> = check(&s, &ctx).iter().map(|d| d.code.as_str()).collect();
        prop_assert!(codes.contains(&"E301") || codes.contains(&"E302"), "{:?}", codes);
    }
}

#[test]
fn lane_changes_wait_for_an_accepted_gap() {
    let ctx = Context::road(3, 1, 25.0, 15.0);
    let s = compile(&[Behaviour::ChangeLeft, Behaviour::ChangeRight], &ctx);
    let start = s.steps[0].start.as_ref().expect("gap acceptance");
    let text = syntax::printer::predicate(&start.when);
    assert_eq!(
        text,
        format!(
            "all(gap(left, front) >= {GAP_FRONT} m, gap(left, rear) >= {GAP_REAR} m, ttc(left_rear) > 4 s)"
        )
    );
    assert_eq!(start.hold, PlannerCall::keep_lane());
    assert_eq!(
        syntax::printer::predicate(&s.steps[1].done),
        "all(in_lane(target), planner_is(done))"
    );
    assert_eq!(s.steps[0].timeout.then, OnTimeout::Abort);
    assert_eq!(s.steps[0].next.as_deref(), Some("change_right_2"));
    assert_eq!(s.steps[1].next, None);
}

#[test]
fn speed_targets_respect_the_limit_and_the_start_speed() {
    let ctx = Context::road(2, 0, 20.0, 15.0).with_ego_speed(12.0);
    let s = compile(&[Behaviour::Accelerate, Behaviour::Decelerate], &ctx);
    assert_eq!(
        s.steps[0].plan,
        PlannerCall::Accelerate {
            target_speed: 20.0,
            accel: 1.5
        }
    );
    // (20 - 12) / 1.5 + 3 s
    assert!((s.steps[0].timeout.after - (8.0 / 1.5 + 3.0)).abs() < 1e-12);
    // Later steps do not know the speed, and no fixed target is sure to be
    // below it: brake towards 1 m/s for 2.5/2 + 1.5 = 2.75 s.
    assert_eq!(
        s.steps[1].plan,
        PlannerCall::Decelerate {
            target_speed: SLOW_FLOOR,
            decel: 2.0,
            stop_at: None
        }
    );
    assert_eq!(SLOW_FLOOR, 1.0);
    assert!((SLOW_HOLD - 2.75).abs() < 1e-12);
    assert_eq!(
        syntax::printer::predicate(&s.steps[1].done),
        "any(planner_is(done), elapsed >= 2.75 s)"
    );
    assert!((s.steps[1].timeout.after - 5.75).abs() < 1e-12);
    // Already at the limit: done when the planner says so, not "speed >= ..."
    // (which would hold at once).
    let fast = Context::road(2, 0, 20.0, 15.0).with_ego_speed(20.0);
    let s = compile(&[Behaviour::Accelerate], &fast);
    assert_eq!(
        syntax::printer::predicate(&s.steps[0].done),
        "planner_is(done)"
    );
}

#[test]
fn a_known_speed_decelerate_takes_off_half_but_at_least_the_drop() {
    let decel = |v: f64| {
        let ctx = Context::road(2, 0, 20.0, 15.0).with_ego_speed(v);
        let s = compile(&[Behaviour::Decelerate], &ctx);
        let PlannerCall::Decelerate { target_speed, .. } = s.steps[0].plan else {
            panic!("{:?}", s.steps[0].plan)
        };
        (target_speed, syntax::printer::predicate(&s.steps[0].done))
    };
    // Fast: half the speed (12.3 / 2 = 6.15, to the nearest 0.5), done at
    // the target plus the 0.5 m/s tolerance.
    assert_eq!(
        decel(12.3),
        (6.0, "any(planner_is(done), speed <= 6.5 m/s)".into())
    );
    // Above the limit: half the limit.
    assert_eq!(decel(25.0).0, 10.0);
    // Slow: half of 5 m/s would be done at 3 m/s, only 2 m/s lower; the
    // target is 5 − 2.5 − 0.5 = 2 m/s, done at 2.5 m/s, 2.5 m/s lower.
    assert_eq!(
        decel(5.0),
        (2.0, "any(planner_is(done), speed <= 2.5 m/s)".into())
    );
    assert_eq!(decel(5.2).0, 2.0);
    // Under 3 m/s only a stop takes 2 m/s off.
    assert_eq!(decel(2.5).0, 0.0);
}

#[test]
fn empty_sequence_keeps_lane() {
    let s = compile(&[], &Context::unknown());
    assert_eq!(s.behaviours, vec![Behaviour::KeepLane]);
    assert_eq!(s.steps.len(), 1);
    assert!(check(&s, &Context::unknown()).is_empty());
}
