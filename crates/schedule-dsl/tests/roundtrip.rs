//! Property tests: `parse(print(s)) == s` for arbitrary schedules with
//! valid identifiers, and JSON serialization round-trips too.

use point_schedule_dsl::ast::*;
use point_schedule_dsl::intent::{Intent, IntentSpec};
use point_schedule_dsl::{json, syntax};
use proptest::prelude::*;

fn ident() -> impl Strategy<Value = String> {
    "[a-z_][a-z0-9_]{0,8}".prop_filter("`end` is reserved", |s| s != "end")
}

fn text() -> impl Strategy<Value = String> {
    "[ -~äöü→\"\\\\\n\t]{0,16}"
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1000.0..1000.0f64,
        (0u32..200).prop_map(|v| v as f64 / 10.0),
        Just(0.0),
        Just(-0.5),
        Just(1e-7),
        Just(123456789.125),
        Just(1e21),
    ]
}

fn opt_number() -> impl Strategy<Value = Option<f64>> {
    prop::option::of(number())
}

fn unit() -> impl Strategy<Value = Unit> {
    prop_oneof![
        Just(Unit::M),
        Just(Unit::MPerS),
        Just(Unit::MPerS2),
        Just(Unit::S),
        Just(Unit::Lanes),
    ]
}

fn slot() -> impl Strategy<Value = VehicleSlot> {
    prop::sample::select(VehicleSlot::ALL.to_vec())
}

fn vehicle() -> impl Strategy<Value = VehicleRef> {
    prop_oneof![
        slot().prop_map(VehicleRef::of_slot),
        ident().prop_map(|name| VehicleRef::Captured { name }),
    ]
}

fn quantity() -> impl Strategy<Value = Quantity> {
    let lane = prop_oneof![Just(Lane::Current), Just(Lane::Left), Just(Lane::Right)];
    let side = prop_oneof![Just(GapSide::Front), Just(GapSide::Rear)];
    prop_oneof![
        Just(Quantity::Speed),
        Just(Quantity::Accel),
        Just(Quantity::SpeedLimit),
        (lane, side).prop_map(|(lane, side)| Quantity::Gap { lane, side }),
        vehicle().prop_map(|vehicle| Quantity::RelSpeed { vehicle }),
        vehicle().prop_map(|vehicle| Quantity::Ttc { vehicle }),
        vehicle().prop_map(|vehicle| Quantity::Headway { vehicle }),
        vehicle().prop_map(|vehicle| Quantity::AheadOf { vehicle }),
        Just(Quantity::LaneIndex),
        Just(Quantity::LaneCount),
        text().prop_map(|poi| Quantity::DistTo { poi }),
        Just(Quantity::Elapsed),
        Just(Quantity::Traveled),
        (number(), unit()).prop_map(|(value, unit)| Quantity::Const { value, unit }),
    ]
}

fn atom() -> impl Strategy<Value = Predicate> {
    let cmp = prop_oneof![
        Just(CmpOp::Lt),
        Just(CmpOp::Le),
        Just(CmpOp::Gt),
        Just(CmpOp::Ge)
    ];
    let status = prop_oneof![
        Just(PlannerStatus::Running),
        Just(PlannerStatus::Blocked),
        Just(PlannerStatus::Done)
    ];
    let lane_ref = prop_oneof![
        Just(LaneRef::Target),
        Just(LaneRef::Start),
        (0u32..8).prop_map(|index| LaneRef::Index { index }),
    ];
    prop_oneof![
        (quantity(), cmp, quantity()).prop_map(|(lhs, cmp, rhs)| Predicate::Compare {
            cmp,
            lhs,
            rhs
        }),
        prop_oneof![Just(Neighbour::Left), Just(Neighbour::Right)]
            .prop_map(|side| Predicate::LaneExists { side }),
        Just(Predicate::IsRightmost),
        Just(Predicate::IsLeftmost),
        lane_ref.prop_map(|lane| Predicate::InLane { lane }),
        status.prop_map(|status| Predicate::PlannerIs { status }),
    ]
}

fn predicate() -> impl Strategy<Value = Predicate> {
    atom().prop_recursive(4, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|args| Predicate::All { args }),
            prop::collection::vec(inner.clone(), 0..4).prop_map(|args| Predicate::Any { args }),
            inner.prop_map(|p| Predicate::Not { arg: Box::new(p) }),
        ]
    })
}

fn call() -> impl Strategy<Value = PlannerCall> {
    prop_oneof![
        (opt_number(), opt_number()).prop_map(|(target_speed, headway)| PlannerCall::KeepLane {
            target_speed,
            headway
        }),
        opt_number().prop_map(|target_speed| PlannerCall::ChangeLeft { target_speed }),
        opt_number().prop_map(|target_speed| PlannerCall::ChangeRight { target_speed }),
        (number(), number()).prop_map(|(target_speed, accel)| PlannerCall::Accelerate {
            target_speed,
            accel
        }),
        (number(), number(), prop::option::of(text())).prop_map(
            |(target_speed, decel, stop_at)| {
                PlannerCall::Decelerate {
                    target_speed,
                    decel,
                    stop_at,
                }
            }
        ),
    ]
}

fn on_timeout() -> impl Strategy<Value = OnTimeout> {
    prop_oneof![
        Just(OnTimeout::Abort),
        Just(OnTimeout::Skip),
        ident().prop_map(|step| OnTimeout::Goto { step }),
    ]
}

fn step() -> impl Strategy<Value = Step> {
    (
        ident(),
        call(),
        prop::collection::vec((ident(), slot()), 0..3),
        prop::option::of((predicate(), call())),
        predicate(),
        opt_number(),
        prop::option::of((predicate(), 0u32..20)),
        (number(), on_timeout()),
        prop::option::of(ident()),
    )
        .prop_map(
            |(id, plan, caps, start, done, debounce, repeat, (after, then), next)| Step {
                id,
                plan,
                capture: caps
                    .into_iter()
                    .map(|(name, vehicle)| Capture { name, vehicle })
                    .collect(),
                start: start.map(|(when, hold)| StartCondition { when, hold }),
                done,
                debounce,
                repeat: repeat.map(|(until, max_times)| Repeat { until, max_times }),
                timeout: Timeout { after, then },
                next,
            },
        )
}

fn guard() -> impl Strategy<Value = Guard> {
    let action = prop_oneof![
        Just(GuardAction::Abort),
        ident().prop_map(|step| GuardAction::Goto { step }),
        call().prop_map(|plan| GuardAction::Switch { plan }),
    ];
    (ident(), predicate(), opt_number(), action).prop_map(|(id, when, debounce, then)| Guard {
        id,
        when,
        debounce,
        then,
    })
}

fn intent_spec() -> impl Strategy<Value = IntentSpec> {
    (
        prop::sample::select(Intent::ALL.to_vec()),
        prop::option::of(text()),
        prop::option::of(0.0f64..70.0),
    )
        .prop_map(|(intent, place, target_speed_mps)| IntentSpec {
            intent,
            place,
            target_speed_mps,
        })
}

fn schedule() -> impl Strategy<Value = Schedule> {
    (
        0u32..4,
        prop::collection::vec(prop::sample::select(Behaviour::ALL.to_vec()), 0..5),
        prop::collection::vec(intent_spec(), 0..3),
        prop::collection::vec(step(), 0..4),
        prop::collection::vec(guard(), 0..3),
        text(),
    )
        .prop_map(
            |(version, behaviours, intents, steps, guards, rationale)| Schedule {
                version,
                behaviours,
                intents,
                steps,
                guards,
                rationale,
            },
        )
}

fn validator() -> &'static jsonschema::Validator {
    static V: std::sync::OnceLock<jsonschema::Validator> = std::sync::OnceLock::new();
    V.get_or_init(|| jsonschema::validator_for(&point_schedule_dsl::json_schema()).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn text_round_trip(s in schedule()) {
        let printed = syntax::print(&s);
        let parsed = syntax::parse(&printed).map(|(p, _)| p);
        prop_assert_eq!(parsed, Ok(s), "printed:\n{}", printed);
    }

    #[test]
    fn json_round_trip(s in schedule()) {
        let text = json::to_json_pretty(&s);
        let loaded = json::load_json(&text).map(|(l, _)| l);
        prop_assert_eq!(loaded, Ok(s));
    }

    #[test]
    fn serialized_schedules_satisfy_the_strict_schema(s in schedule()) {
        let value = serde_json::to_value(&s).unwrap();
        let errors: Vec<String> = validator().iter_errors(&value).map(|e| e.to_string()).collect();
        prop_assert!(errors.is_empty(), "{:?}", errors);
    }

    #[test]
    fn printing_is_canonical(s in schedule()) {
        let once = syntax::print(&s);
        let twice = syntax::print(&syntax::parse(&once).unwrap().0);
        prop_assert_eq!(once, twice);
    }
}

#[test]
fn comments_whitespace_and_keyword_operators_parse_to_the_same_ast() {
    let a = "schedule version 1 behaviours [keep_lane] step s { plan keep_lane() done when speed gt 3 m/s timeout 2 s -> skip next end }";
    let b = "# a comment\nschedule   version 1\nbehaviours [ keep_lane ]\nstep s {\n  # inside\n  next end\n  timeout 2 s -> skip\n  done when speed > 3 m/s\n  plan keep_lane()\n}\n";
    assert_eq!(syntax::parse(a).unwrap().0, syntax::parse(b).unwrap().0);
    let c = b.replace("m/s\n", "m/s  # unit\n");
    assert_eq!(syntax::parse(&c).unwrap().0, syntax::parse(a).unwrap().0);
    // m/s², m/s2 and m/s^2 are the same unit.
    let u = |unit: &str| {
        syntax::parse(&format!(
            "schedule version 1 behaviours [accelerate] step s {{ plan accelerate(target_speed = 20 m/s, accel = 1 {unit}) done when accel > 0.5 {unit} timeout 2 s -> skip next end }}"
        ))
        .unwrap()
        .0
    };
    assert_eq!(u("m/s²"), u("m/s^2"));
    assert_eq!(u("m/s2"), u("m/s^2"));
}

#[test]
fn spans_point_at_nodes() {
    let text = "schedule version 1\nbehaviours [keep_lane]\nstep s {\n  plan keep_lane(target_speed = 20 m/s)\n  done when all(speed > 3 m/s, is_rightmost)\n  timeout 2 s -> goto s\n  next end\n}\n";
    let (_, spans) = syntax::parse(text).unwrap();
    let at = |p: &str| {
        let s = spans[p];
        &text[s.offset..s.end()]
    };
    assert_eq!(at("/steps/0/id"), "s");
    assert_eq!(at("/steps/0/plan"), "keep_lane(target_speed = 20 m/s)");
    assert_eq!(at("/steps/0/plan/target_speed"), "20 m/s");
    assert_eq!(at("/steps/0/done"), "all(speed > 3 m/s, is_rightmost)");
    assert_eq!(at("/steps/0/done/args/0/rhs/value"), "3");
    assert_eq!(at("/steps/0/done/args/1"), "is_rightmost");
    assert_eq!(at("/steps/0/timeout/then/step"), "s");
    assert_eq!(at("/behaviours/0"), "keep_lane");
    // The same pointers exist in the JSON form.
    let s = syntax::parse(text).unwrap().0;
    let json_text = json::to_json_pretty(&s);
    let json_spans = json::locate(&json_text);
    for p in spans.keys() {
        assert!(json_spans.contains_key(p), "{p} has no JSON counterpart");
    }
}
