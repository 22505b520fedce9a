//! The stated intents of a schedule: compiled from intents, checked against
//! the declared behaviours, and carried through both concrete syntaxes.

use point_schedule_dsl::ast::{Behaviour, PlannerCall};
use point_schedule_dsl::compiler::compile_intents;
use point_schedule_dsl::intent::{Intent, IntentSpec};
use point_schedule_dsl::label::LabelError;
use point_schedule_dsl::{Code, Context, PoiInfo, check, json, syntax};

fn ctx(lane_count: usize, ego_lane: usize) -> Context {
    let mut c = Context::road(lane_count, ego_lane, 25.0, 40.0);
    c.pois = Some(vec![PoiInfo {
        name: "pharmacy".into(),
        lane_index: Some(0),
        world: None,
    }]);
    c
}

fn codes(s: &point_schedule_dsl::Schedule, c: &Context) -> Vec<Code> {
    check(s, c).into_iter().map(|d| d.code).collect()
}

#[test]
fn a_pull_over_at_a_place_compiles_to_two_changes_and_a_stop_there() {
    let intents = vec![IntentSpec {
        intent: Intent::PullOver,
        place: Some("pharmacy".into()),
        target_speed_mps: None,
    }];
    let s = compile_intents(&intents, &ctx(3, 2)).unwrap();
    assert_eq!(
        s.behaviours,
        vec![
            Behaviour::ChangeRight,
            Behaviour::ChangeRight,
            Behaviour::Decelerate
        ]
    );
    assert_eq!(s.intents, intents);
    match &s.steps[2].plan {
        PlannerCall::Decelerate {
            target_speed,
            stop_at,
            ..
        } => {
            assert_eq!(*target_speed, 0.0);
            assert_eq!(stop_at.as_deref(), Some("pharmacy"));
        }
        other => panic!("expected a stop, got {other:?}"),
    }
    assert!(
        codes(&s, &ctx(3, 2)).is_empty(),
        "{:?}",
        check(&s, &ctx(3, 2))
    );
}

#[test]
fn a_stated_speed_becomes_the_step_target_capped_at_the_limit() {
    let s = compile_intents(
        &[IntentSpec {
            intent: Intent::Decelerate,
            place: None,
            target_speed_mps: Some(13.89),
        }],
        &ctx(2, 0),
    )
    .unwrap();
    assert!(matches!(
        s.steps[0].plan,
        PlannerCall::Decelerate { target_speed, .. } if target_speed == 13.89
    ));
    let fast = compile_intents(
        &[IntentSpec {
            intent: Intent::Accelerate,
            place: None,
            target_speed_mps: Some(40.0),
        }],
        &ctx(2, 0),
    )
    .unwrap();
    // The context's limit is 25 m/s.
    assert!(matches!(
        fast.steps[0].plan,
        PlannerCall::Accelerate { target_speed, .. } if target_speed == 25.0
    ));
    assert_eq!(
        compile_intents(&[IntentSpec::plain(Intent::ChangeLeft)], &ctx(2, 1)),
        Err(LabelError::NotAllowed {
            index: 0,
            intent: Intent::ChangeLeft,
            lane: 1,
            lane_count: 2
        })
    );
}

#[test]
fn intents_that_disagree_with_the_behaviours_are_an_error() {
    // "Pull over" from lane 2 needs two right changes first; a schedule that
    // only decelerates misunderstood (or misplanned) it.
    let mut s = compile_intents(&[IntentSpec::plain(Intent::Stop)], &ctx(3, 2)).unwrap();
    assert!(codes(&s, &ctx(3, 2)).is_empty());
    s.intents = vec![IntentSpec::plain(Intent::PullOver)];
    assert!(codes(&s, &ctx(3, 2)).contains(&Code::IntentMismatch));
    // From lane 0 the two expand alike, so the pull-over claim is consistent.
    let s0 = compile_intents(&[IntentSpec::plain(Intent::PullOver)], &ctx(3, 0)).unwrap();
    assert!(codes(&s0, &ctx(3, 0)).is_empty());
    // A left change claimed in the leftmost lane cannot be carried out.
    let mut k = compile_intents(&[IntentSpec::plain(Intent::KeepLane)], &ctx(3, 2)).unwrap();
    k.intents = vec![IntentSpec::plain(Intent::ChangeLeft)];
    assert!(codes(&k, &ctx(3, 2)).contains(&Code::IntentMismatch));
    // Without lane facts only the parameters are checked.
    assert!(!codes(&s, &Context::unknown()).contains(&Code::IntentMismatch));
}

#[test]
fn intent_parameters_are_checked() {
    let mut s = compile_intents(&[IntentSpec::plain(Intent::Accelerate)], &ctx(2, 0)).unwrap();
    s.intents[0].place = Some("pharmacy".into());
    assert!(codes(&s, &ctx(2, 0)).contains(&Code::IntentMismatch));
    let mut stop = compile_intents(&[IntentSpec::plain(Intent::Stop)], &ctx(2, 0)).unwrap();
    stop.intents[0].place = Some("bakery".into());
    assert!(codes(&stop, &ctx(2, 0)).contains(&Code::UnknownPoi));
    stop.intents[0].place = None;
    stop.intents[0].target_speed_mps = Some(3.0);
    assert!(codes(&stop, &ctx(2, 0)).contains(&Code::IntentMismatch));
    s.intents[0].place = None;
    s.intents[0].target_speed_mps = Some(f64::NAN);
    assert!(codes(&s, &ctx(2, 0)).contains(&Code::OutOfRange));
}

#[test]
fn intents_round_trip_through_text_and_json() {
    let intents = vec![
        IntentSpec::plain(Intent::Overtake),
        IntentSpec {
            intent: Intent::PullOver,
            place: Some("pharmacy".into()),
            target_speed_mps: None,
        },
    ];
    let s = compile_intents(&intents, &ctx(3, 1)).unwrap();
    let text = syntax::print(&s);
    assert!(
        text.contains("intents [overtake, pull_over(place = \"pharmacy\")]"),
        "{text}"
    );
    let (back, _) = syntax::parse(&text).unwrap();
    assert_eq!(back, s);
    let (from_json, _) = json::load_json(&json::to_json_pretty(&s)).unwrap();
    assert_eq!(from_json, s);
    // A speed needs its unit in the text syntax.
    let bad = text.replace(
        "intents [overtake, pull_over(place = \"pharmacy\")]",
        "intents [decelerate(target_speed = 12)]",
    );
    assert_eq!(syntax::parse(&bad).unwrap_err().code, Code::Syntax);
    let unknown = text.replace("intents [overtake", "intents [park");
    assert!(
        syntax::parse(&unknown)
            .unwrap_err()
            .message
            .contains("unknown intent `park`")
    );
}
