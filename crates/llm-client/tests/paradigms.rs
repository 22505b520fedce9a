//! Mode II, Mode I and reward terms: LLM variants against the loopback server, offline
//! variants against hand-built scenes.

mod support;

use std::sync::Arc;

use point_llm_client::oracle::{Intent, Label};
use point_llm_client::paradigms::{
    LlmParadigms, OracleParadigms, Paradigm, PlannerConfig, RewardTerms, RulesParadigms,
};
use point_llm_client::pipeline::Stage;
use point_schedule_dsl::Behaviour;
use point_schedule_dsl::ast::VehicleSlot;
use point_sim::AgentKind;
use point_sim::frenet::Frenet;
use point_sim::lane_graph::LaneId;
use point_sim::scene_graph::{EgoFacts, LaneView, PoiView, SceneGraph, VehicleRelation};
use support::{Behaviour as Reply, MockServer};

fn lane(index: usize) -> LaneView {
    LaneView {
        lane: LaneId(index as u32),
        index,
        lead: None,
        rear: None,
        speed_limit: 25.0,
    }
}

/// `lane_count` lanes at 25 m/s, ego at 20 m/s in `ego_lane`, a car 8 m behind it and a
/// pharmacy 150 m ahead beside lane 0.
fn scene(lane_count: usize, ego_lane: usize) -> SceneGraph {
    let mut current = lane(ego_lane);
    current.rear = Some(VehicleRelation {
        id: 3,
        kind: AgentKind::Vehicle,
        gap: 8.0,
        speed: 24.0,
        rel_speed: 4.0,
        ttc: Some(2.0),
        headway: Some(0.33),
        length: 4.6,
    });
    SceneGraph {
        step: 0,
        time: 0.0,
        ego: EgoFacts {
            speed: 20.0,
            accel: 0.0,
            frenet: Frenet {
                s: 0.0,
                d: 0.0,
                heading_error: 0.0,
            },
            fully_in_lane: true,
        },
        current: Some(current),
        left: (ego_lane + 1 < lane_count).then(|| lane(ego_lane + 1)),
        right: (ego_lane > 0).then(|| lane(ego_lane - 1)),
        lane_count,
        speed_limit: 25.0,
        dist_to_lane_end: 1000.0,
        pois: vec![PoiView {
            name: "pharmacy".into(),
            distance: 150.0,
            lane_index: 0,
        }],
    }
}

fn complete(content: &str) -> Reply {
    Reply::Complete {
        content: content.into(),
        finish_reason: "stop".into(),
    }
}

fn llm(server: &MockServer) -> LlmParadigms {
    LlmParadigms::new(Arc::new(server.backend(|_| {})))
}

#[tokio::test]
async fn mode2_off_road_choice_is_repaired() {
    let server = MockServer::start(vec![
        complete(r#"{"behavior": "change_right", "rationale": "let him pass"}"#),
        complete(r#"{"behavior": "keep_lane", "rationale": "no lane to the right"}"#),
    ])
    .await;
    let record = llm(&server)
        .select_behaviour(&scene(2, 0), &[], Some("Let the car behind pass."))
        .await;
    assert!(record.repaired && !record.fallback);
    assert_eq!(record.output.behaviour, Behaviour::KeepLane);
    let failure = record.calls[0].failure.as_ref().unwrap();
    assert_eq!(
        (failure.stage, failure.findings[0].code.as_str()),
        (Stage::Check, "P301")
    );
    let sent = &server.received()[0].body;
    assert_eq!(
        sent["response_format"]["json_schema"]["name"],
        "behavior_choice"
    );
    let user = sent["messages"][1]["content"].as_str().unwrap();
    assert!(user.contains("Behaviours completed so far: none"), "{user}");
    assert!(user.contains("\"Let the car behind pass.\""), "{user}");
}

#[tokio::test]
async fn mode2_unknown_behaviour_fails_the_schema_and_falls_back() {
    let server = MockServer::always(complete(r#"{"behavior": "fly", "rationale": ""}"#)).await;
    let record = llm(&server).select_behaviour(&scene(3, 1), &[], None).await;
    assert!(record.fallback);
    assert_eq!(record.output.behaviour, Behaviour::KeepLane);
    assert_eq!(record.calls.len(), 2);
    for call in &record.calls {
        let failure = call.failure.as_ref().unwrap();
        assert_eq!(failure.stage, Stage::Schema);
        assert_eq!(failure.findings[0].pointer, "/behavior");
    }
}

#[tokio::test]
async fn mode1_speed_above_limit_then_garbage_gives_default_config() {
    let server = MockServer::start(vec![
        complete(
            r#"{"target_speed": 40, "time_headway": null, "target_lane": null, "stop": false, "stop_at": null, "rationale": "late"}"#,
        ),
        complete("faster!"),
    ])
    .await;
    let record = llm(&server).configure("We're late!", &scene(3, 1)).await;
    assert!(record.fallback);
    assert_eq!(record.output, PlannerConfig::default());
    let first = record.calls[0].failure.as_ref().unwrap();
    assert_eq!(first.findings[0].code, "P303");
    assert_eq!(first.findings[0].pointer, "/target_speed");
    assert_eq!(
        record.calls[1].failure.as_ref().unwrap().stage,
        Stage::Parse
    );
}

#[tokio::test]
async fn reward_terms_accept_with_warning_for_absent_vehicle() {
    let server = MockServer::start(vec![complete(
        r#"{"preferred_lane": 0, "speed_cap": 15.5, "yield_to": "left_rear", "stop_at": null, "rationale": "calm"}"#,
    )])
    .await;
    let record = llm(&server)
        .reward_terms("Take it easy.", &scene(3, 1))
        .await;
    assert!(!record.fallback && !record.repaired);
    assert_eq!(
        record.output,
        RewardTerms {
            preferred_lane: Some(0),
            speed_cap: Some(15.5),
            yield_to: Some(VehicleSlot::LeftRear),
            stop_at: None,
            rationale: "calm".into()
        }
    );
    assert_eq!(record.diagnostics.len(), 1);
    assert_eq!(
        (
            record.diagnostics[0].code.as_str(),
            record.diagnostics[0].severity.as_str()
        ),
        ("P306", "warning")
    );
}

#[tokio::test]
async fn rules_pull_over_from_the_leftmost_lane() {
    let rules = RulesParadigms;
    let text = "Please drop me at the pharmacy.";
    let config = rules.configure(text, &scene(3, 2)).await.output;
    assert_eq!(
        (config.stop, config.stop_at.as_deref(), config.target_lane),
        (true, Some("pharmacy"), Some(0))
    );
    let terms = rules.reward_terms(text, &scene(3, 2)).await.output;
    assert_eq!(
        (terms.preferred_lane, terms.stop_at.as_deref()),
        (Some(0), Some("pharmacy"))
    );
    // Mode II walks the plan as behaviours complete and the ego moves right.
    let mut history = Vec::new();
    let mut chosen = Vec::new();
    for ego_lane in [2, 1, 0, 0] {
        let choice = rules
            .select_behaviour(&scene(3, ego_lane), &history, Some(text))
            .await
            .output
            .behaviour;
        chosen.push(choice);
        history.push(choice);
    }
    assert_eq!(
        chosen,
        [
            Behaviour::ChangeRight,
            Behaviour::ChangeRight,
            Behaviour::Decelerate,
            Behaviour::KeepLane
        ]
    );
}

#[tokio::test]
async fn oracle_overtake_and_let_pass() {
    let oracle = OracleParadigms::new(Label::new(vec![Intent::Overtake]));
    let first = oracle
        .select_behaviour(&scene(2, 0), &[], None)
        .await
        .output;
    assert_eq!(first.behaviour, Behaviour::ChangeLeft);
    let second = oracle
        .select_behaviour(&scene(2, 1), &[Behaviour::ChangeLeft], None)
        .await
        .output;
    assert_eq!(second.behaviour, Behaviour::Accelerate);
    // From the leftmost lane the label is not allowed: keep lane, with a note.
    let record = oracle.select_behaviour(&scene(2, 1), &[], None).await;
    assert_eq!(record.output.behaviour, Behaviour::KeepLane);
    assert!(
        record.notes[0].contains("not allowed"),
        "{:?}",
        record.notes
    );

    // "Let the car behind pass" yields to the rear vehicle and prefers the right lane.
    let let_pass = OracleParadigms::new(Label::new(vec![Intent::ChangeRight]));
    let terms = let_pass.reward_terms("", &scene(3, 1)).await.output;
    assert_eq!(
        (terms.preferred_lane, terms.yield_to),
        (Some(0), Some(VehicleSlot::Rear))
    );
    // Slowing down to 50 km/h = 13.89 m/s caps the speed there.
    let slow = OracleParadigms::new(Label {
        target_speed_mps: Some(13.89),
        ..Label::new(vec![Intent::Decelerate])
    });
    assert_eq!(
        slow.configure("", &scene(3, 1)).await.output.target_speed,
        Some(13.89)
    );
    assert_eq!(
        slow.reward_terms("", &scene(3, 1)).await.output.speed_cap,
        Some(13.89)
    );
}
