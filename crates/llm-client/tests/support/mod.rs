//! A real OpenAI-style chat server on loopback that misbehaves on demand.
#![allow(dead_code)] // each test binary uses a different subset

pub mod raw;

use std::collections::VecDeque;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use point_llm_client::{OpenAiBackend, OpenAiConfig, RetryPolicy};
use serde_json::{Value, json};

/// What the server does with one request.
#[derive(Clone, Debug)]
pub enum Behaviour {
    /// A normal completion echoing the last message: `"echo: <content>"`, with usage counted in words.
    Echo,
    /// A completion with this content and finish reason.
    Complete {
        content: String,
        finish_reason: String,
    },
    /// An error status with a body and an optional `Retry-After` header.
    Status {
        code: u16,
        body: String,
        retry_after: Option<String>,
    },
    /// Wait this long, then echo.
    Stall(Duration),
    /// 200 with exactly this body.
    Raw(String),
}

/// One request the server received.
#[derive(Clone, Debug)]
pub struct Received {
    pub body: Value,
    pub at: Instant,
}

struct Shared {
    script: Mutex<VecDeque<Behaviour>>,
    default: Behaviour,
    /// `response_format.type` values answered with (status, error body).
    reject: Vec<(String, u16)>,
    received: Mutex<Vec<Received>>,
    in_flight: AtomicUsize,
    max_in_flight: AtomicUsize,
}

/// The running server; it lives as long as the test's runtime.
pub struct MockServer {
    /// Base URL including `/v1`.
    pub url: String,
    shared: Arc<Shared>,
}

impl MockServer {
    /// Serves `script` in order, then `Echo` forever.
    pub async fn start(script: Vec<Behaviour>) -> Self {
        Self::build(script, Behaviour::Echo, vec![]).await
    }

    /// Every request behaves as `behaviour`.
    pub async fn always(behaviour: Behaviour) -> Self {
        Self::build(vec![], behaviour, vec![]).await
    }

    /// Echoes, but answers requests whose `response_format.type` is in `reject` with that status.
    pub async fn rejecting(reject: &[(&str, u16)]) -> Self {
        Self::build(
            vec![],
            Behaviour::Echo,
            reject.iter().map(|(t, s)| (t.to_string(), *s)).collect(),
        )
        .await
    }

    async fn build(script: Vec<Behaviour>, default: Behaviour, reject: Vec<(String, u16)>) -> Self {
        let shared = Arc::new(Shared {
            script: Mutex::new(script.into()),
            default,
            reject,
            received: Mutex::default(),
            in_flight: AtomicUsize::new(0),
            max_in_flight: AtomicUsize::new(0),
        });
        let app = axum::Router::new()
            .route("/v1/chat/completions", axum::routing::post(handle))
            .with_state(Arc::clone(&shared));
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let url = format!("http://{}/v1", listener.local_addr().unwrap());
        tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });
        Self { url, shared }
    }

    /// Requests received so far.
    pub fn received(&self) -> Vec<Received> {
        self.shared.received.lock().unwrap().clone()
    }

    /// `response_format.type` of each received request (`None` when absent).
    pub fn formats(&self) -> Vec<Option<String>> {
        self.received()
            .iter()
            .map(|r| {
                r.body["response_format"]["type"]
                    .as_str()
                    .map(str::to_owned)
            })
            .collect()
    }

    /// Most requests that were ever being handled at the same time.
    pub fn max_in_flight(&self) -> usize {
        self.shared.max_in_flight.load(Ordering::SeqCst)
    }

    /// A backend for this server with fast retries (1 ms base backoff).
    pub fn backend(&self, tweak: impl FnOnce(&mut OpenAiConfig)) -> OpenAiBackend {
        let mut config = OpenAiConfig::new(&self.url, "mock-model");
        config.request_timeout = Duration::from_secs(10);
        config.retry = RetryPolicy {
            max_attempts: 3,
            base_delay: Duration::from_millis(1),
            ..RetryPolicy::default()
        };
        tweak(&mut config);
        OpenAiBackend::new(config).unwrap()
    }
}

async fn handle(State(shared): State<Arc<Shared>>, body: String) -> Response {
    let body: Value = serde_json::from_str(&body).unwrap_or(Value::Null);
    shared.received.lock().unwrap().push(Received {
        body: body.clone(),
        at: Instant::now(),
    });
    let now = shared.in_flight.fetch_add(1, Ordering::SeqCst) + 1;
    shared.max_in_flight.fetch_max(now, Ordering::SeqCst);
    let response = respond(&shared, &body).await;
    shared.in_flight.fetch_sub(1, Ordering::SeqCst);
    response
}

async fn respond(shared: &Shared, body: &Value) -> Response {
    let format = body["response_format"]["type"].as_str().unwrap_or("none");
    if let Some((_, status)) = shared.reject.iter().find(|(t, _)| t == format) {
        let error = json!({"error": {"message": format!("response_format type '{format}' is not supported")}});
        return (StatusCode::from_u16(*status).unwrap(), error.to_string()).into_response();
    }
    let behaviour = shared
        .script
        .lock()
        .unwrap()
        .pop_front()
        .unwrap_or_else(|| shared.default.clone());
    match behaviour {
        Behaviour::Echo => completion(body, &echo(body), "stop"),
        Behaviour::Complete {
            content,
            finish_reason,
        } => completion(body, &content, &finish_reason),
        Behaviour::Stall(d) => {
            tokio::time::sleep(d).await;
            completion(body, &echo(body), "stop")
        }
        Behaviour::Status {
            code,
            body,
            retry_after,
        } => {
            let mut headers = HeaderMap::new();
            if let Some(after) = retry_after {
                headers.insert("retry-after", after.parse().unwrap());
            }
            (StatusCode::from_u16(code).unwrap(), headers, body).into_response()
        }
        Behaviour::Raw(raw) => ([("content-type", "application/json")], raw).into_response(),
    }
}

/// `"echo: " + content of the last message`.
pub fn echo(body: &Value) -> String {
    let last = body["messages"]
        .as_array()
        .and_then(|m| m.last())
        .and_then(|m| m["content"].as_str());
    format!("echo: {}", last.unwrap_or(""))
}

/// Words across all message contents: the mock's notion of a token.
fn words(body: &Value) -> usize {
    let messages = body["messages"]
        .as_array()
        .map(Vec::as_slice)
        .unwrap_or_default();
    messages
        .iter()
        .filter_map(|m| m["content"].as_str())
        .map(|c| c.split_whitespace().count())
        .sum()
}

fn completion(body: &Value, content: &str, finish_reason: &str) -> Response {
    let reply = json!({
        "id": "chatcmpl-1",
        "object": "chat.completion",
        "model": format!("{}-served", body["model"].as_str().unwrap_or("?")),
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": finish_reason}],
        "usage": {
            "prompt_tokens": words(body),
            "completion_tokens": content.split_whitespace().count(),
            "total_tokens": 0,
        },
    });
    axum::Json(reply).into_response()
}
