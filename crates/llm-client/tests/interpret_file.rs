//! `interpret_file`: the JSONL contract of `point-bench interpret`, with every interpreter kind.

mod support;

use std::sync::Arc;

use point_llm_client::interpret_file::{
    InterpretFileError, InterpretOptions, InterpretOutput, interpret_file, interpret_file_with,
};
use point_llm_client::interpreter::{LlmInterpreter, OracleInterpreter, RulesInterpreter};
use point_schedule_dsl::{Behaviour, Context, compile};
use support::{Behaviour as Reply, MockServer};

const INPUT: &str = r#"{"id": "a", "instruction": "Pass him and then let me out at the pharmacy.", "context": {"lane_count": 3, "ego_lane": 1}}
{"id": "b", "instruction": "Stop right here, now!", "context": {"lane_count": 2, "ego_lane": 0}}

{"id": "c", "instruction": "Move over for the tailgater.", "context": {"lane_count": 2, "ego_lane": 1}}
{"id": "d", "instruction": "Move over for the tailgater.", "context": {"lane_count": 2, "ego_lane": 0}}
"#;

fn read(path: &std::path::Path) -> Vec<InterpretOutput> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn dataset() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/point/instructions.jsonl")
}

#[tokio::test]
async fn oracle_and_rules_write_one_line_per_input_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    std::fs::write(&input, INPUT).unwrap();

    let oracle = OracleInterpreter::load(&dataset()).unwrap();
    let out = dir.path().join("oracle.jsonl");
    let summary = interpret_file(&oracle, &input, &out).await.unwrap();
    // "d" asks for a right change from the rightmost lane: the label has no pair there.
    assert_eq!((summary.total, summary.fallback, summary.calls), (4, 1, 0));
    let lines = read(&out);
    let ids: Vec<&str> = lines.iter().map(|l| l.id.as_str()).collect();
    assert_eq!(ids, ["a", "b", "c", "d"]);
    use Behaviour::*;
    assert_eq!(
        lines[0].behaviours,
        [ChangeLeft, Accelerate, ChangeRight, ChangeRight, Decelerate]
    );
    assert_eq!(lines[1].behaviours, [Decelerate]);
    assert_eq!(lines[2].behaviours, [ChangeRight]);
    assert!(lines[3].fallback && lines[3].behaviours == [KeepLane]);

    // The rules baseline drops the impossible right change from lane 0 and keeps lane.
    let out = dir.path().join("rules.jsonl");
    let summary = interpret_file(&RulesInterpreter, &input, &out)
        .await
        .unwrap();
    assert_eq!(summary.fallback, 0);
    let lines = read(&out);
    assert_eq!(lines[1].behaviours, [Decelerate]);
    assert_eq!(lines[2].behaviours, [ChangeRight]);
    assert_eq!(lines[3].behaviours, [KeepLane]);
}

#[tokio::test]
async fn llm_interpreter_runs_concurrently_and_keeps_records() {
    let ctx = Context {
        lane_count: Some(3),
        ego_lane: Some(1),
        ..Context::default()
    };
    let reply = serde_json::to_string(&compile(&[Behaviour::ChangeLeft], &ctx)).unwrap();
    let server = MockServer::always(Reply::Complete {
        content: reply,
        finish_reason: "stop".into(),
    })
    .await;
    let interpreter = LlmInterpreter::new(Arc::new(server.backend(|_| {})));
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    let lines: String = (0..6)
        .map(|i| {
            format!(
                "{{\"id\": \"x{i}\", \"instruction\": \"instruction {i}\", \"context\": {{\"lane_count\": 3, \"ego_lane\": 1}}}}\n"
            )
        })
        .collect();
    std::fs::write(&input, lines).unwrap();
    let out = dir.path().join("pred.jsonl");
    let records = dir.path().join("records.jsonl");
    let options = InterpretOptions {
        concurrency: 3,
        records: Some(records.clone()),
        ..InterpretOptions::default()
    };
    let summary = interpret_file_with(&interpreter, &input, &out, &options)
        .await
        .unwrap();
    assert_eq!(
        (summary.total, summary.accepted_first, summary.calls),
        (6, 6, 6)
    );
    assert!(summary.usage.prompt_tokens > 0);
    let out = read(&out);
    assert!(
        out.iter()
            .all(|l| l.behaviours == [Behaviour::ChangeLeft] && !l.fallback)
    );
    assert_eq!(std::fs::read_to_string(records).unwrap().lines().count(), 6);
}

#[tokio::test]
async fn concurrency_is_bounded() {
    // Every reply is slow (and an echo, so each instruction ends in the fallback).
    let server = MockServer::always(Reply::Stall(std::time::Duration::from_millis(150))).await;
    let interpreter = LlmInterpreter::new(Arc::new(server.backend(|c| c.max_concurrency = 16)));
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    let lines: String = (0..8)
        .map(|i| {
            format!(
                "{{\"id\": \"x{i}\", \"instruction\": \"go {i}\", \"context\": {{\"lane_count\": 2, \"ego_lane\": 0}}}}\n"
            )
        })
        .collect();
    std::fs::write(&input, lines).unwrap();
    let options = InterpretOptions {
        concurrency: 3,
        ..InterpretOptions::default()
    };
    let out = dir.path().join("pred.jsonl");
    let summary = interpret_file_with(&interpreter, &input, &out, &options)
        .await
        .unwrap();
    assert_eq!((summary.total, summary.fallback, summary.calls), (8, 8, 16));
    let max = server.max_in_flight();
    assert!((2..=3).contains(&max), "max in flight {max}, bound 3");
}

#[tokio::test]
async fn bad_input_lines_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    let out = dir.path().join("out.jsonl");
    std::fs::write(
        &input,
        "{\"id\": \"a\", \"instruction\": \"hi\", \"context\": {\"lane_count\": 2, \"ego_lane\": 0}}\n\
         {\"id\": \"b\", \"instruction\": \"hi\", \"context\": {\"lane_count\": \"two\", \"ego_lane\": 0}}\n",
    )
    .unwrap();
    let err = interpret_file(&RulesInterpreter, &input, &out)
        .await
        .unwrap_err();
    assert!(
        matches!(err, InterpretFileError::BadLine { line: 2, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("context.lane_count"), "{err}");
    assert!(!out.exists(), "nothing is written for a bad input");

    std::fs::write(
        &input,
        "{\"id\": \"a\", \"instruction\": \"hi\", \"context\": {\"lane_count\": 2, \"ego_lane\": 2}}\n",
    )
    .unwrap();
    let err = interpret_file(&RulesInterpreter, &input, &out)
        .await
        .unwrap_err();
    assert!(err.to_string().contains(":1: context.ego_lane 2"), "{err}");

    let missing = dir.path().join("missing.jsonl");
    let err = interpret_file(&RulesInterpreter, &missing, &out)
        .await
        .unwrap_err();
    assert!(matches!(err, InterpretFileError::Io { .. }), "{err:?}");
}

/// Answers like the rules baseline, except that it never answers "Stop right here, now!".
struct HangsOnStop;

#[async_trait::async_trait]
impl point_llm_client::interpreter::Interpreter for HangsOnStop {
    fn method(&self) -> &str {
        "hangs"
    }

    async fn interpret(
        &self,
        instruction: &str,
        scene: Option<&point_sim::scene_graph::SceneGraph>,
        ctx: &Context,
        with_context: bool,
    ) -> point_llm_client::interpreter::InterpretationRecord {
        if instruction.starts_with("Stop right here") {
            std::future::pending::<()>().await;
        }
        RulesInterpreter
            .interpret(instruction, scene, ctx, with_context)
            .await
    }
}

#[tokio::test]
async fn finished_predictions_are_on_disk_before_the_run_ends() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.jsonl");
    std::fs::write(&input, INPUT).unwrap();
    let out = dir.path().join("out.jsonl");
    let options = InterpretOptions {
        concurrency: 1,
        ..InterpretOptions::default()
    };
    // The second instruction never gets an answer; the run is abandoned after a while.
    let run = interpret_file_with(&HangsOnStop, &input, &out, &options);
    let abandoned = tokio::time::timeout(std::time::Duration::from_millis(500), run).await;
    assert!(abandoned.is_err(), "the run cannot finish");
    // The first prediction survived the interruption.
    let lines = read(&out);
    assert_eq!(lines.len(), 1);
    assert_eq!(lines[0].id, "a");
    assert_eq!(
        lines[0].behaviours,
        [
            Behaviour::ChangeLeft,
            Behaviour::Accelerate,
            Behaviour::ChangeRight,
            Behaviour::ChangeRight,
            Behaviour::Decelerate
        ]
    );
}
