//! The oracle compiles every POINT label into a schedule the DSL checker accepts.

use point_llm_client::interpreter::{Interpreter, OracleInterpreter};
use point_llm_client::oracle::{
    Behaviour, Intent, Label, RoadContext, expand_intents, label_schedule,
};
use point_schedule_dsl::ast::PlannerCall;
use point_schedule_dsl::{Context, check};
use point_sim::Vec2;

const POIS: [&str; 8] = [
    "pharmacy",
    "bus stop",
    "gas station",
    "coffee shop",
    "hospital",
    "school",
    "hotel",
    "parking lot",
];

fn dataset_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/point/instructions.jsonl")
}

fn context(lane_count: usize, ego_lane: usize) -> Context {
    let mut ctx = Context::road(lane_count, ego_lane, 27.78, 40.0).with_ego_speed(20.0);
    for (i, name) in POIS.iter().enumerate() {
        ctx = ctx.with_poi(name, 0, Some(Vec2::new(100.0 + 20.0 * i as f64, 0.0)));
    }
    ctx
}

#[test]
fn every_point_label_compiles_to_a_clean_schedule() {
    let text = std::fs::read_to_string(dataset_path()).unwrap();
    let mut checked = 0;
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let label = Label {
            intents: serde_json::from_value(v["intents"].clone()).unwrap(),
            target_speed_mps: v["params"]["target_speed_mps"].as_f64(),
            poi: v["params"]["poi"].as_str().map(str::to_owned),
        };
        for (n, e) in [(3, 1), (3, 0), (3, 2), (2, 0), (2, 1), (4, 1)] {
            let road = RoadContext {
                lane_count: n,
                ego_lane: e,
            };
            let Ok(expected) = expand_intents(&label.intents, road) else {
                continue;
            };
            let ctx = context(n, e);
            let (behaviours, schedule) = label_schedule(&label, &ctx).unwrap();
            assert_eq!(behaviours, expected);
            assert_eq!(schedule.behaviours, expected);
            let findings = check(&schedule, &ctx);
            let errors: Vec<_> = findings.iter().filter(|d| d.is_error()).collect();
            assert!(errors.is_empty(), "{} in ({n},{e}): {errors:?}", v["id"]);
            checked += 1;
        }
    }
    assert!(checked > 1500, "checked {checked} label/context pairs");
}

#[test]
fn stops_and_target_speeds_are_applied() {
    let ctx = context(3, 2);
    let label = Label {
        poi: Some("hotel".into()),
        ..Label::new(vec![Intent::PullOver])
    };
    let (behaviours, schedule) = label_schedule(&label, &ctx).unwrap();
    assert_eq!(
        behaviours,
        vec![
            Behaviour::ChangeRight,
            Behaviour::ChangeRight,
            Behaviour::Decelerate
        ]
    );
    assert_eq!(
        schedule.steps[2].plan,
        PlannerCall::Decelerate {
            target_speed: 0.0,
            decel: point_schedule_dsl::compiler::DECEL,
            stop_at: Some("hotel".into())
        }
    );
    // An unknown place is not referenced: the stop happens in lane 0 anyway.
    let label = Label {
        poi: Some("opera".into()),
        ..Label::new(vec![Intent::Stop])
    };
    let (_, schedule) = label_schedule(&label, &ctx).unwrap();
    assert!(matches!(
        schedule.steps[0].plan,
        PlannerCall::Decelerate {
            target_speed: 0.0,
            stop_at: None,
            ..
        }
    ));
    // 100 km/h = 27.78 m/s is the limit; 120 km/h is capped to it.
    let label = Label {
        target_speed_mps: Some(33.33),
        ..Label::new(vec![Intent::Accelerate])
    };
    let (_, schedule) = label_schedule(&label, &ctx).unwrap();
    assert!(matches!(
        schedule.steps[0].plan,
        PlannerCall::Accelerate { target_speed, .. } if target_speed == 27.78
    ));
}

#[tokio::test]
async fn oracle_interpreter_looks_labels_up_by_text() {
    let oracle = OracleInterpreter::load(&dataset_path()).unwrap();
    // One label per line of the file (texts are unique).
    let lines = std::fs::read_to_string(dataset_path())
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .count();
    assert_eq!(oracle.len(), lines);
    let ctx = context(3, 1);
    let record = oracle
        .interpret(
            "Pass him and then let me out at the pharmacy.",
            None,
            &ctx,
            true,
        )
        .await;
    assert!(!record.fallback, "{record:?}");
    assert_eq!(
        record.behaviours,
        vec![
            Behaviour::ChangeLeft,
            Behaviour::Accelerate,
            Behaviour::ChangeRight,
            Behaviour::ChangeRight,
            Behaviour::Decelerate
        ]
    );
    let unknown = oracle.interpret("Sing me a song.", None, &ctx, true).await;
    assert!(unknown.fallback);
    assert_eq!(unknown.behaviours, vec![Behaviour::KeepLane]);
    assert_eq!(unknown.notes, vec!["no label for this instruction"]);
}
