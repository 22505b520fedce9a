//! Record/replay through the JSONL cache, against a loopback server.

mod support;

use std::sync::Arc;

use point_llm_client::{
    BackendInfo, CacheEntry, ChatMessage, ChatRequest, LlmBackend, LlmError, Recording, Replay,
    cache_key,
};
use serde_json::json;
use support::MockServer;

fn ask(text: &str) -> ChatRequest {
    ChatRequest::new(vec![ChatMessage::system("sys"), ChatMessage::user(text)]).with_max_tokens(32)
}

fn lines(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect()
}

#[tokio::test]
async fn record_then_replay_gives_identical_replies() {
    let server = MockServer::start(vec![]).await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm.jsonl");
    let live = server.backend(|_| {});
    let info = live.describe();
    let recording = Arc::new(Recording::new(live, &path).unwrap());
    assert_eq!(recording.describe().kind, "record+openai");

    // Twenty concurrent calls from separate tasks, some structured.
    let requests: Vec<ChatRequest> = (0..20)
        .map(|i| {
            let req = ask(&format!("instruction {i}"));
            if i % 2 == 0 {
                req.with_schema("intent", json!({"type": "object"}))
            } else {
                req.with_seed(i)
            }
        })
        .collect();
    let tasks: Vec<_> = requests
        .iter()
        .cloned()
        .map(|req| {
            let recording = Arc::clone(&recording);
            tokio::spawn(async move { recording.chat(&req).await })
        })
        .collect();
    let mut recorded = Vec::new();
    for task in tasks {
        recorded.push(task.await.unwrap().unwrap());
    }

    let file = lines(&path);
    assert_eq!(file.len(), 20);
    for line in &file {
        let entry: CacheEntry = serde_json::from_str(line).unwrap();
        assert_eq!(entry.key, cache_key(&info, &entry.request));
        assert_eq!(entry.backend, info);
    }

    let replay = Replay::open(&path, info.clone()).unwrap();
    assert_eq!(replay.len(), 20);
    assert_eq!(
        replay.describe(),
        BackendInfo {
            kind: "replay".into(),
            ..info
        }
    );
    let served = server.received().len();
    for (req, original) in requests.iter().zip(&recorded) {
        let replayed = replay.chat(req).await.unwrap();
        assert!(replayed.from_cache && !original.from_cache);
        assert_eq!(
            replayed,
            point_llm_client::ChatReply {
                from_cache: true,
                ..original.clone()
            }
        );
        assert_eq!(replayed.text, format!("echo: {}", req.messages[1].content));
    }
    assert_eq!(
        server.received().len(),
        served,
        "replay never contacts the server"
    );
}

#[tokio::test]
async fn reopening_a_recording_appends_and_keeps_earlier_lines() {
    let server = MockServer::start(vec![]).await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm.jsonl");
    Recording::new(server.backend(|_| {}), &path)
        .unwrap()
        .chat(&ask("first"))
        .await
        .unwrap();
    let before = lines(&path);
    Recording::new(server.backend(|_| {}), &path)
        .unwrap()
        .chat(&ask("second"))
        .await
        .unwrap();
    let after = lines(&path);
    assert_eq!(after.len(), 2);
    assert_eq!(after[0], before[0]);
}

#[tokio::test]
async fn failed_calls_are_not_recorded() {
    let server = MockServer::always(support::Behaviour::Raw("not json".into())).await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm.jsonl");
    let recording = Recording::new(server.backend(|_| {}), &path).unwrap();
    assert!(matches!(
        recording.chat(&ask("x")).await,
        Err(LlmError::BadResponse { .. })
    ));
    assert!(lines(&path).is_empty());
}

#[tokio::test]
async fn replay_miss_names_file_and_key() {
    let server = MockServer::start(vec![]).await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm.jsonl");
    let live = server.backend(|_| {});
    let info = live.describe();
    Recording::new(live, &path)
        .unwrap()
        .chat(&ask("recorded"))
        .await
        .unwrap();

    let replay = Replay::open(&path, info.clone()).unwrap();
    let missing = ask("never recorded");
    let err = replay.chat(&missing).await.unwrap_err();
    let key = cache_key(&info, &missing);
    assert!(
        matches!(&err, LlmError::CacheMiss { key: k, path: p } if *k == key && *p == path),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains(&path.display().to_string()) && msg.contains(&key) && msg.contains("no entry"),
        "{msg}"
    );

    // Same request, other model: also a miss.
    let other = Replay::open(
        &path,
        BackendInfo {
            model: "other".into(),
            ..info
        },
    )
    .unwrap();
    assert!(matches!(
        other.chat(&ask("recorded")).await,
        Err(LlmError::CacheMiss { .. })
    ));
}

#[tokio::test]
async fn corrupt_or_tampered_cache_lines_are_reported_with_line_numbers() {
    let server = MockServer::start(vec![]).await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm.jsonl");
    let live = server.backend(|_| {});
    let info = live.describe();
    Recording::new(live, &path)
        .unwrap()
        .chat(&ask("a"))
        .await
        .unwrap();
    let good = lines(&path).remove(0);

    std::fs::write(&path, format!("{good}\n{{\"key\": 3\n")).unwrap();
    let err = Replay::open(&path, info.clone()).unwrap_err();
    assert!(
        matches!(err, LlmError::CacheCorrupt { line: 2, .. }),
        "{err:?}"
    );
    // A recording reads the file it appends to, and refuses it the same way.
    let err = Recording::new(server.backend(|_| {}), &path)
        .err()
        .expect("a corrupt cache is refused");
    assert!(
        matches!(err, LlmError::CacheCorrupt { line: 2, .. }),
        "{err:?}"
    );

    std::fs::write(
        &path,
        good.replace("echo: a", "echo: b").replace("\"a\"", "\"b\"") + "\n",
    )
    .unwrap();
    let err = Replay::open(&path, info.clone()).unwrap_err();
    assert!(
        matches!(&err, LlmError::CacheCorrupt { line: 1, why, .. } if why.contains("does not match")),
        "{err:?}"
    );

    let err = Replay::open(dir.path().join("absent.jsonl"), info).unwrap_err();
    assert!(
        matches!(err, LlmError::Io { .. }) && err.to_string().contains("absent.jsonl"),
        "{err}"
    );
}

#[tokio::test]
async fn recording_a_request_twice_keeps_one_line_and_notes_only_a_changed_answer() {
    let changed = support::Behaviour::Complete {
        content: "something else".into(),
        finish_reason: "stop".into(),
    };
    // Echo, echo (same answer), then a different answer to the same request.
    let server = MockServer::start(vec![
        support::Behaviour::Echo,
        support::Behaviour::Echo,
        changed,
    ])
    .await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("llm.jsonl");
    let recording = Recording::new(server.backend(|_| {}), &path).unwrap();
    let first = recording.chat(&ask("same")).await.unwrap();
    assert!(!first.from_cache && first.notes.is_empty());
    let again = recording.chat(&ask("same")).await.unwrap();
    assert_eq!(again.text, "echo: same");
    assert!(again.from_cache && again.notes.is_empty(), "{again:?}");
    let changed = recording.chat(&ask("same")).await.unwrap();
    assert_eq!(changed.text, "echo: same", "the first reply answers");
    assert_eq!(changed.notes.len(), 1);
    assert!(
        changed.notes[0].contains("(14 characters"),
        "{:?}",
        changed.notes
    );
    assert_eq!(server.received().len(), 3, "the server is asked every time");
    assert_eq!(lines(&path).len(), 1);
}
