//! The validation pipeline and repair round against a real OpenAI-style server on loopback.

mod support;

use std::sync::Arc;

use point_llm_client::interpreter::{InterpretationRecord, Interpreter, LlmInterpreter};
use point_llm_client::pipeline::{
    CallKind, Extraction, ScheduleTask, Stage, extract_json, validate_reply,
};
use point_llm_client::{LlmBackend, Recording, Replay};
use point_schedule_dsl::{Behaviour, Context, compile};
use support::{Behaviour as Reply, MockServer};

fn complete(content: &str) -> Reply {
    Reply::Complete {
        content: content.into(),
        finish_reason: "stop".into(),
    }
}

/// Two lanes, ego in the rightmost one.
fn rightmost() -> Context {
    Context::road(2, 0, 25.0, 30.0).with_ego_speed(20.0)
}

/// A schedule that is schema-valid (serialized from the AST) but changes right from lane 0.
fn change_right_json() -> String {
    let ctx = Context::road(2, 1, 25.0, 30.0);
    serde_json::to_string(&compile(&[Behaviour::ChangeRight], &ctx)).unwrap()
}

fn change_left_json() -> String {
    serde_json::to_string(&compile(&[Behaviour::ChangeLeft], &rightmost())).unwrap()
}

fn interpreter(server: &MockServer) -> LlmInterpreter {
    LlmInterpreter::new(Arc::new(server.backend(|_| {})))
}

#[test]
fn compiled_schedules_pass_every_stage() {
    let ctx = rightmost();
    for behaviours in [
        vec![Behaviour::KeepLane],
        vec![
            Behaviour::ChangeLeft,
            Behaviour::Accelerate,
            Behaviour::ChangeRight,
        ],
        vec![Behaviour::Decelerate],
    ] {
        let json = serde_json::to_string_pretty(&compile(&behaviours, &ctx)).unwrap();
        let (schedule, warnings) = validate_reply(ScheduleTask::get(), &json, &ctx).unwrap();
        assert_eq!(schedule.behaviours, behaviours);
        assert!(warnings.is_empty(), "{warnings:?}");
        // The same inside a markdown fence.
        let fenced = format!("```json\n{json}\n```\n");
        assert!(validate_reply(ScheduleTask::get(), &fenced, &ctx).is_ok());
    }
}

#[test]
fn each_stage_names_where_it_failed() {
    let ctx = rightmost();
    let task = ScheduleTask::get();
    // Parse: truncated JSON, located on line 2.
    let err =
        validate_reply(task, "{\"version\": 1,\n \"behaviours\": [\"keep_la", &ctx).unwrap_err();
    assert_eq!(err.stage, Stage::Parse);
    assert!(err.message.contains("EOF while parsing"), "{}", err.message);
    assert_eq!(err.findings[0].span.map(|s| s.line), Some(2));
    // Schema: a string where a number belongs, reported at its pointer and position.
    let mut value: serde_json::Value = serde_json::from_str(&change_left_json()).unwrap();
    value["version"] = "one".into();
    value["steps"][0]["timeout"]["after"] = serde_json::json!(true);
    let text = serde_json::to_string(&value).unwrap();
    let err = validate_reply(task, &text, &ctx).unwrap_err();
    assert_eq!(err.stage, Stage::Schema);
    let pointers: Vec<&str> = err.findings.iter().map(|f| f.pointer.as_str()).collect();
    assert!(pointers.contains(&"/version"), "{pointers:?}");
    assert!(pointers.contains(&"/steps/0/timeout/after"), "{pointers:?}");
    let version = err
        .findings
        .iter()
        .find(|f| f.pointer == "/version")
        .unwrap();
    let span = version.span.unwrap();
    assert_eq!(&text[span.offset..span.offset + span.len], "\"one\"");
    // Check: E301, right change from the rightmost lane, with a pointer into the steps.
    let err = validate_reply(task, &change_right_json(), &ctx).unwrap_err();
    assert_eq!(err.stage, Stage::Check);
    assert!(
        err.findings.iter().any(|f| f.code == "E301"),
        "{:?}",
        err.findings
    );
}

#[test]
fn json_is_found_in_fences_and_prose_and_findings_point_into_the_raw_reply() {
    // Braces inside JSON strings do not end the object.
    let text = r#"Plan: {"rationale": "braces } { inside", "version": 2} - done"#;
    let e = extract_json(text).unwrap();
    assert_eq!(e.how, Extraction::Prose);
    assert_eq!(
        e.text,
        r#"{"rationale": "braces } { inside", "version": 2}"#
    );
    assert_eq!((e.offset, e.ignored), (6, (5, 6)));
    assert!(
        e.note()
            .unwrap()
            .contains("5 byte(s) before and 6 byte(s) after")
    );

    let fenced = "Sure:\n```json\n{\"a\": 1}\n```\nBye.";
    let e = extract_json(fenced).unwrap();
    assert_eq!(
        (e.how, e.text, e.offset),
        (Extraction::Fence, "{\"a\": 1}", 14)
    );
    assert_eq!(e.ignored, (5, 4));
    // A fence that is the whole reply, and a reply that is JSON, ignore nothing.
    let e = extract_json("```json\n[1, 2]\n```\n").unwrap();
    assert_eq!(
        (e.how, e.text, e.note()),
        (Extraction::Fence, "[1, 2]", None)
    );
    let e = extract_json("  \"just a string\" ").unwrap();
    assert_eq!((e.how, e.text), (Extraction::Whole, "\"just a string\""));
    // Prose with broken JSON: the first span is judged, so the parse error says why.
    let e = extract_json("I think {\"a\": } works").unwrap();
    assert_eq!(e.text, "{\"a\": }");
    // Two candidates are refused.
    let err = extract_json("either {\"a\": 1} or {\"b\": 2}").unwrap_err();
    assert!(err.contains("2 JSON objects"), "{err}");

    // A schema failure in prose-wrapped JSON is located in the raw reply.
    let mut value: serde_json::Value = serde_json::from_str(&change_left_json()).unwrap();
    value["version"] = "one".into();
    let raw = format!("Here you go:\n{value}\nThanks!");
    let err = validate_reply(ScheduleTask::get(), &raw, &rightmost()).unwrap_err();
    assert_eq!(err.stage, Stage::Schema);
    let span = err
        .findings
        .iter()
        .find(|f| f.pointer == "/version")
        .and_then(|f| f.span)
        .unwrap();
    assert_eq!(&raw[span.offset..span.offset + span.len], "\"one\"");
    assert_eq!(
        (span.line, span.column),
        (2, raw.lines().nth(1).unwrap().find("\"one").unwrap() + 1)
    );
}

#[tokio::test]
async fn checker_invalid_schedule_is_repaired_then_accepted() {
    let server = MockServer::start(vec![
        complete(&change_right_json()),
        complete(&change_left_json()),
    ])
    .await;
    let record = interpreter(&server)
        .interpret("Let the car behind pass.", None, &rightmost(), true)
        .await;

    assert!(!record.fallback && record.repaired, "{record:#?}");
    assert_eq!(record.behaviours, vec![Behaviour::ChangeLeft]);
    assert_eq!(record.calls.len(), 2);
    let first = &record.calls[0];
    assert_eq!(first.kind, CallKind::Initial);
    assert_eq!(first.reply.as_deref(), Some(change_right_json().as_str()));
    let failure = first.failure.as_ref().unwrap();
    assert_eq!(failure.stage, Stage::Check);
    assert!(failure.findings.iter().any(|f| f.code == "E301"));
    assert_eq!(record.calls[1].kind, CallKind::Repair);
    assert!(record.calls[1].failure.is_none());

    // The repair request: the original conversation, the rejected reply, one repair message.
    let received = server.received();
    assert_eq!(received.len(), 2);
    let messages = received[1].body["messages"].as_array().unwrap();
    assert_eq!(messages.len(), 4);
    assert_eq!(
        messages[..2],
        received[0].body["messages"].as_array().unwrap()[..]
    );
    assert_eq!(messages[2]["role"], "assistant");
    assert_eq!(messages[2]["content"], change_right_json());
    let repair = messages[3]["content"].as_str().unwrap();
    assert!(
        repair.contains("\"code\":\"E301\"") && repair.contains("Fix every error"),
        "{repair}"
    );
    assert_eq!(record.calls[1].user_message, repair);
    // The scene description went with the first request.
    let user = messages[1]["content"].as_str().unwrap();
    assert!(
        user.contains("you are in lane 0 (rightmost)") && user.contains("Let the car behind pass.")
    );
    assert_eq!(
        received[0].body["response_format"]["json_schema"]["name"],
        "schedule"
    );

    // Usage is the mock's word count, summed over both calls.
    let words = |s: &str| s.split_whitespace().count() as u32;
    assert_eq!(
        record.calls[0].usage.completion_tokens,
        words(&change_right_json())
    );
    assert_eq!(
        record.usage.completion_tokens,
        words(&change_right_json()) + words(&change_left_json())
    );
    assert_eq!(
        record.latency_ms,
        record.calls[0].latency_ms + record.calls[1].latency_ms
    );
}

#[tokio::test]
async fn garbage_twice_falls_back_to_lane_keeping_and_keeps_both_replies() {
    let server = MockServer::start(vec![
        complete("Sure! I will overtake the truck."),
        complete("{\"schedule\": overtake}"),
    ])
    .await;
    let record = interpreter(&server)
        .interpret("This truck is crawling.", None, &rightmost(), true)
        .await;
    assert!(record.fallback && !record.repaired);
    assert_eq!(record.behaviours, vec![Behaviour::KeepLane]);
    assert_eq!(
        record.schedule,
        compile(&[Behaviour::KeepLane], &rightmost())
    );
    let replies: Vec<_> = record
        .calls
        .iter()
        .map(|c| c.reply.clone().unwrap())
        .collect();
    assert_eq!(
        replies,
        [
            "Sure! I will overtake the truck.",
            "{\"schedule\": overtake}"
        ]
    );
    for call in &record.calls {
        assert_eq!(call.failure.as_ref().unwrap().stage, Stage::Parse);
    }
    assert_eq!(server.received().len(), 2, "exactly one repair round");
    // The last rejection's findings are the record's diagnostics.
    assert_eq!(record.diagnostics[0].code, "E002");
    // The record is plain JSON and reads back identically.
    let json = serde_json::to_string(&record).unwrap();
    assert_eq!(
        serde_json::from_str::<InterpretationRecord>(&json).unwrap(),
        record
    );
}

#[tokio::test]
async fn truncated_replies_are_repaired() {
    let cut = &change_left_json()[..60];
    let server = MockServer::start(vec![
        Reply::Complete {
            content: cut.into(),
            finish_reason: "length".into(),
        },
        complete(cut),
    ])
    .await;
    let record = interpreter(&server)
        .interpret("Go left.", None, &rightmost(), true)
        .await;
    assert!(record.fallback);
    let stages: Vec<Stage> = record
        .calls
        .iter()
        .map(|c| c.failure.as_ref().unwrap().stage)
        .collect();
    assert_eq!(stages, [Stage::Truncated, Stage::Parse]);
    assert_eq!(record.calls[0].reply.as_deref(), Some(cut));
    assert_eq!(record.calls[0].finish_reason.as_deref(), Some("length"));
    // The truncated call's tokens were spent and are recorded (the mock counts words).
    let words = |i: usize| -> u32 {
        server.received()[i].body["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["content"].as_str().unwrap().split_whitespace().count() as u32)
            .sum()
    };
    let spent = |i: usize| point_llm_client::Usage {
        prompt_tokens: words(i),
        completion_tokens: cut.split_whitespace().count() as u32,
    };
    assert!(words(0) > 100, "the prompt has {} words", words(0));
    assert_eq!(record.calls[0].usage, spent(0));
    assert_eq!(record.calls[1].usage, spent(1));
    assert_eq!(
        record.usage.prompt_tokens,
        words(0) + words(1),
        "the record sums both calls"
    );
    let repair = server.received()[1].body["messages"][3]["content"]
        .as_str()
        .unwrap()
        .to_owned();
    assert!(repair.contains("cut off at max_tokens"), "{repair}");
}

#[tokio::test]
async fn wrong_types_are_schema_failures_with_pointers() {
    let mut value: serde_json::Value = serde_json::from_str(&change_left_json()).unwrap();
    value["behaviours"] = serde_json::json!("change_left");
    let server = MockServer::start(vec![
        complete(&value.to_string()),
        complete(&change_left_json()),
    ])
    .await;
    let record = interpreter(&server)
        .interpret("Go left.", None, &rightmost(), true)
        .await;
    assert!(record.repaired && !record.fallback);
    let failure = record.calls[0].failure.as_ref().unwrap();
    assert_eq!(failure.stage, Stage::Schema);
    assert_eq!(failure.findings[0].pointer, "/behaviours");
}

#[tokio::test]
async fn server_down_is_a_transport_failure_without_repair() {
    let server = MockServer::always(Reply::Status {
        code: 503,
        body: "overloaded".into(),
        retry_after: None,
    })
    .await;
    let record = interpreter(&server)
        .interpret("Go left.", None, &rightmost(), true)
        .await;
    assert!(record.fallback);
    assert_eq!(record.calls.len(), 1);
    let failure = record.calls[0].failure.as_ref().unwrap();
    assert_eq!(failure.stage, Stage::Transport);
    assert!(failure.message.contains("HTTP 503"), "{}", failure.message);
    assert_eq!(
        server.received().len(),
        3,
        "the backend retried, the pipeline did not repair"
    );
}

#[tokio::test]
async fn without_context_no_scene_is_sent() {
    let server = MockServer::start(vec![complete(&change_left_json())]).await;
    let record = interpreter(&server)
        .interpret("Go left.", None, &rightmost(), false)
        .await;
    assert!(!record.fallback && !record.with_context && record.scene_text.is_none());
    let body = &server.received()[0].body;
    let user = body["messages"][1]["content"].as_str().unwrap();
    assert!(
        !user.contains("Road:") && user.contains("Go left."),
        "{user}"
    );
    let system = body["messages"][0]["content"].as_str().unwrap();
    assert!(!system.contains("Scene:"), "examples carry no scene either");
}

#[tokio::test]
async fn record_then_replay_gives_an_identical_interpretation() {
    let server = MockServer::start(vec![
        complete(&change_right_json()),
        complete(&change_left_json()),
    ])
    .await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm.jsonl");
    let live = server.backend(|_| {});
    let info = live.describe();
    let recording: Arc<dyn LlmBackend> = Arc::new(Recording::new(live, &path).unwrap());
    let recorded = LlmInterpreter::new(recording)
        .interpret("Let the car behind pass.", None, &rightmost(), true)
        .await;
    assert!(recorded.repaired);

    let replay: Arc<dyn LlmBackend> = Arc::new(Replay::open(&path, info).unwrap());
    let mut replayed = LlmInterpreter::new(replay)
        .interpret("Let the car behind pass.", None, &rightmost(), true)
        .await;
    assert_eq!(server.received().len(), 2, "the replay made no request");
    assert!(replayed.calls.iter().all(|c| c.from_cache));
    // Identical except for who answered: the backend kind and the cache flag.
    assert_eq!(replayed.backend.as_ref().unwrap().kind, "replay");
    replayed.backend = recorded.backend.clone();
    for c in &mut replayed.calls {
        c.from_cache = false;
    }
    assert_eq!(replayed, recorded);

    // A different instruction is a clear cache miss, recorded as a transport failure.
    let replay: Arc<dyn LlmBackend> =
        Arc::new(Replay::open(&path, recorded.backend.clone().unwrap()).unwrap());
    let missed = LlmInterpreter::new(replay)
        .interpret("Something never recorded.", None, &rightmost(), true)
        .await;
    assert!(missed.fallback);
    let message = &missed.calls[0].failure.as_ref().unwrap().message;
    assert!(message.contains("has no entry for key"), "{message}");
}
