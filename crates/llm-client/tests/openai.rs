//! The OpenAI-compatible backend against a misbehaving loopback server.

mod support;

use std::time::Duration;

use point_llm_client::{
    ChatMessage, ChatRequest, LlmBackend, LlmError, Role, StructuredMode, Usage,
};
use serde_json::{Value, json};
use support::{Behaviour, MockServer};

fn request() -> ChatRequest {
    ChatRequest::new(vec![
        ChatMessage::system("You are terse."),
        ChatMessage::user("hello there"),
    ])
    .with_max_tokens(16)
    .with_seed(7)
}

fn schema() -> Value {
    json!({
        "type": "object",
        "properties": {"behavior": {"type": "string"}},
        "required": ["behavior"],
        "additionalProperties": false,
    })
}

fn status(code: u16, body: &str) -> Behaviour {
    Behaviour::Status {
        code,
        body: body.into(),
        retry_after: None,
    }
}

#[tokio::test]
async fn success_returns_text_usage_and_sends_the_request_verbatim() {
    let server = MockServer::start(vec![]).await;
    let backend = server.backend(|_| {});
    let reply = backend.chat(&request()).await.unwrap();

    assert_eq!(reply.text, "echo: hello there");
    assert_eq!(reply.finish_reason, "stop");
    // 3 + 2 words in, 3 words out (the mock counts words as tokens).
    assert_eq!(
        reply.usage,
        Usage {
            prompt_tokens: 5,
            completion_tokens: 3
        }
    );
    assert_eq!(reply.model, "mock-model-served");
    assert_eq!(reply.structured, StructuredMode::Unconstrained);
    assert_eq!((reply.attempts, reply.from_cache), (1, false));

    let sent = &server.received()[0].body;
    assert_eq!(sent["model"], "mock-model");
    assert_eq!(
        sent["messages"],
        json!([
            {"role": "system", "content": "You are terse."},
            {"role": "user", "content": "hello there"},
        ])
    );
    assert_eq!(
        (
            sent["temperature"].as_f64(),
            sent["max_tokens"].as_u64(),
            sent["seed"].as_u64()
        ),
        (Some(0.0), Some(16), Some(7))
    );
    assert!(sent.get("response_format").is_none());
    assert_eq!(backend.describe().endpoint, server.url);
}

#[tokio::test]
async fn structured_request_sends_strict_json_schema_when_accepted() {
    let server = MockServer::start(vec![]).await;
    let backend = server.backend(|_| {});
    let reply = backend
        .chat(&request().with_schema("intent", schema()))
        .await
        .unwrap();
    assert_eq!(
        (reply.structured, reply.attempts),
        (StructuredMode::JsonSchema, 1)
    );
    assert_eq!(
        server.received()[0].body["response_format"],
        json!({"type": "json_schema", "json_schema": {"name": "intent", "strict": true, "schema": schema()}})
    );
    assert_eq!(backend.structured_mode(), Some(StructuredMode::JsonSchema));
}

#[tokio::test]
async fn rate_limit_waits_for_retry_after_then_succeeds() {
    let limited = Behaviour::Status {
        code: 429,
        body: "slow down".into(),
        retry_after: Some("1".into()),
    };
    let server = MockServer::start(vec![limited]).await;
    // A 1 ms base backoff: only the header can explain a wait of a second.
    let reply = server.backend(|_| {}).chat(&request()).await.unwrap();
    assert_eq!(
        (reply.text.as_str(), reply.attempts),
        ("echo: hello there", 2)
    );
    let received = server.received();
    assert_eq!(received.len(), 2);
    let gap = received[1].at - received[0].at;
    assert!(
        gap >= Duration::from_secs(1),
        "retried after {gap:?}, Retry-After said 1 s"
    );
}

#[tokio::test]
async fn server_error_then_success_is_retried() {
    let server = MockServer::start(vec![status(500, "internal error")]).await;
    let reply = server.backend(|_| {}).chat(&request()).await.unwrap();
    assert_eq!(
        (reply.text.as_str(), reply.attempts),
        ("echo: hello there", 2)
    );
    assert_eq!(server.received().len(), 2);
}

#[tokio::test]
async fn persistent_server_errors_stop_at_max_attempts() {
    let server = MockServer::always(status(503, "overloaded")).await;
    let err = server
        .backend(|c| c.retry.max_attempts = 3)
        .chat(&request())
        .await
        .unwrap_err();
    assert!(
        matches!(&err, LlmError::Http { status: 503, body, .. } if body == "overloaded"),
        "{err:?}"
    );
    assert_eq!(server.received().len(), 3);
    assert!(
        err.to_string()
            .contains(&format!("HTTP 503 from {}/chat/completions", server.url)),
        "{err}"
    );
}

#[tokio::test]
async fn client_errors_are_not_retried() {
    let server = MockServer::always(status(401, "bad key")).await;
    let err = server.backend(|_| {}).chat(&request()).await.unwrap_err();
    assert!(matches!(err, LlmError::Http { status: 401, .. }), "{err:?}");
    assert_eq!(server.received().len(), 1);
}

#[tokio::test]
async fn stalled_server_times_out_with_typed_error() {
    let server = MockServer::always(Behaviour::Stall(Duration::from_secs(5))).await;
    let backend = server.backend(|c| {
        c.request_timeout = Duration::from_millis(200);
        c.retry.max_attempts = 2;
    });
    let err = backend.chat(&request()).await.unwrap_err();
    assert!(
        matches!(&err, LlmError::Timeout { after_ms: 200, url } if url.starts_with(&server.url)),
        "{err:?}"
    );
    assert_eq!(server.received().len(), 2, "a timeout is retried");
    assert!(err.to_string().contains("timed out after 200 ms"), "{err}");
}

#[tokio::test]
async fn truncated_json_body_is_a_bad_response() {
    let server = MockServer::always(Behaviour::Raw(
        r#"{"choices":[{"message":{"content":"hi"#.into(),
    ))
    .await;
    let err = server.backend(|_| {}).chat(&request()).await.unwrap_err();
    let LlmError::BadResponse { why, .. } = &err else {
        panic!("{err:?}")
    };
    assert!(why.contains("EOF while parsing"), "{why}");
    assert_eq!(server.received().len(), 1, "a malformed 200 is not retried");
}

#[tokio::test]
async fn wrong_types_name_the_offending_field() {
    let body = json!({"choices": [{"message": {"content": 5}, "finish_reason": "stop"}]});
    let server = MockServer::always(Behaviour::Raw(body.to_string())).await;
    let err = server.backend(|_| {}).chat(&request()).await.unwrap_err();
    let LlmError::BadResponse { why, .. } = &err else {
        panic!("{err:?}")
    };
    assert!(
        why.contains("choices[0].message.content") && why.contains("invalid type: integer `5`"),
        "{why}"
    );
}

#[tokio::test]
async fn empty_choices_and_null_content_are_bad_responses() {
    for body in [
        json!({"choices": []}),
        json!({"choices": [{"message": {"content": null}, "finish_reason": "stop"}]}),
    ] {
        let server = MockServer::always(Behaviour::Raw(body.to_string())).await;
        let err = server.backend(|_| {}).chat(&request()).await.unwrap_err();
        assert!(
            matches!(err, LlmError::BadResponse { .. }),
            "{body}: {err:?}"
        );
    }
}

#[tokio::test]
async fn finish_reason_length_is_truncated() {
    let partial = Behaviour::Complete {
        content: "{\"behav".into(),
        finish_reason: "length".into(),
    };
    let server = MockServer::always(partial).await;
    let err = server.backend(|_| {}).chat(&request()).await.unwrap_err();
    // The mock counts words: 3 + 2 in the prompt, 1 in the cut-off reply. They were spent,
    // so they are reported with the truncation.
    assert!(
        matches!(&err, LlmError::Truncated { max_tokens: 16, partial, usage }
            if partial == "{\"behav" && *usage == Usage { prompt_tokens: 5, completion_tokens: 1 }),
        "{err:?}"
    );
}

#[tokio::test]
async fn refusal_is_reported() {
    let body = json!({"choices": [{"message": {"content": null, "refusal": "I can't help with that."}, "finish_reason": "stop"}]});
    let server = MockServer::always(Behaviour::Raw(body.to_string())).await;
    let err = server.backend(|_| {}).chat(&request()).await.unwrap_err();
    assert!(
        matches!(&err, LlmError::Refusal { message } if message == "I can't help with that."),
        "{err:?}"
    );
}

#[tokio::test]
async fn server_down_is_a_connect_error_naming_the_url() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("http://127.0.0.1:{port}/v1");
    let backend = point_llm_client::OpenAiBackend::new(point_llm_client::OpenAiConfig {
        retry: point_llm_client::RetryPolicy {
            max_attempts: 2,
            base_delay: Duration::from_millis(1),
            ..Default::default()
        },
        ..point_llm_client::OpenAiConfig::new(&url, "m")
    })
    .unwrap();
    let err = backend.chat(&request()).await.unwrap_err();
    assert!(matches!(err, LlmError::Connect { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!("cannot connect to {url}/chat/completions")),
        "{msg}"
    );
}

#[tokio::test]
async fn rejected_json_schema_falls_back_to_json_object_once() {
    let server = MockServer::rejecting(&[("json_schema", 400)]).await;
    let backend = server.backend(|_| {});
    let req = request().with_schema("intent", schema());
    // Concurrent first requests: only one of them may probe.
    let (a, b, c) = tokio::join!(backend.chat(&req), backend.chat(&req), backend.chat(&req));
    let replies = [a.unwrap(), b.unwrap(), c.unwrap()];
    assert!(
        replies
            .iter()
            .all(|r| r.structured == StructuredMode::JsonObject)
    );
    assert_eq!(
        replies.iter().map(|r| r.attempts).sum::<u32>(),
        4,
        "one probe (2 requests) + 2 direct"
    );
    assert_eq!(backend.structured_mode(), Some(StructuredMode::JsonObject));

    let formats = server.formats();
    assert_eq!(
        formats
            .iter()
            .filter(|f| f.as_deref() == Some("json_schema"))
            .count(),
        1,
        "{formats:?}"
    );
    assert_eq!(formats.len(), 4);
    assert_eq!(
        server.received()[1].body["response_format"],
        json!({"type": "json_object", "schema": schema()})
    );

    // Unstructured requests are unaffected.
    let plain = backend.chat(&request()).await.unwrap();
    assert_eq!(plain.structured, StructuredMode::Unconstrained);
    assert_eq!(server.formats().last(), Some(&None));
}

#[tokio::test]
async fn server_rejecting_both_shapes_gets_unconstrained_requests() {
    // llama-cpp-python-like 500s naming the format: not retried, but downgraded.
    let server = MockServer::rejecting(&[("json_schema", 500), ("json_object", 422)]).await;
    let backend = server.backend(|_| {});
    let req = request().with_schema("intent", schema());
    let first = backend.chat(&req).await.unwrap();
    assert_eq!(
        (first.structured, first.attempts),
        (StructuredMode::Unconstrained, 3)
    );
    let second = backend.chat(&req).await.unwrap();
    assert_eq!(
        (second.structured, second.attempts),
        (StructuredMode::Unconstrained, 1)
    );
    assert_eq!(
        server.formats(),
        vec![
            Some("json_schema".into()),
            Some("json_object".into()),
            None,
            None
        ]
    );
}

#[tokio::test]
async fn failed_probe_is_not_remembered() {
    let server = MockServer::start(vec![status(503, "warming up")]).await;
    let backend = server.backend(|c| c.retry.max_attempts = 1);
    let req = request().with_schema("intent", schema());
    assert!(backend.chat(&req).await.is_err());
    assert_eq!(backend.structured_mode(), None);
    assert_eq!(
        backend.chat(&req).await.unwrap().structured,
        StructuredMode::JsonSchema
    );
}

#[tokio::test]
async fn concurrency_is_bounded() {
    let server = MockServer::always(Behaviour::Stall(Duration::from_millis(200))).await;
    let backend = server.backend(|c| c.max_concurrency = 2);
    let req = request();
    let (a, b, c, d, e) = tokio::join!(
        backend.chat(&req),
        backend.chat(&req),
        backend.chat(&req),
        backend.chat(&req),
        backend.chat(&req)
    );
    for reply in [a, b, c, d, e] {
        assert_eq!(reply.unwrap().text, "echo: hello there");
    }
    assert_eq!(server.received().len(), 5);
    assert_eq!(server.max_in_flight(), 2);
}

#[test]
fn roles_serialize_lowercase() {
    assert_eq!(
        serde_json::to_value(Role::Assistant).unwrap(),
        json!("assistant")
    );
}

#[test]
fn unset_api_key_variable_is_a_config_error() {
    let config = point_llm_client::OpenAiConfig {
        api_key_env: Some("POINT_TEST_SURELY_UNSET_KEY".into()),
        ..point_llm_client::OpenAiConfig::new("http://127.0.0.1:1/v1", "m")
    };
    let err = point_llm_client::OpenAiBackend::new(config).unwrap_err();
    assert!(
        err.to_string().contains("POINT_TEST_SURELY_UNSET_KEY"),
        "{err}"
    );
}
