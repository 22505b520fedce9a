//! Backend for any OpenAI-compatible `/v1/chat/completions` endpoint
//! (OpenAI, DeepSeek, vLLM, llama.cpp's `llama-server`, Ollama, ...).

use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use serde::Deserialize;
use serde_json::{Value, json};
use tokio::sync::Semaphore;

use crate::capability::rejects_response_format;
use crate::retry::parse_retry_after;
use crate::{
    BackendInfo, ChatReply, ChatRequest, LlmBackend, LlmError, RetryPolicy, StructuredMode, Usage,
};

/// Longest error-response body kept in [`LlmError::Http`].
const MAX_ERROR_BODY: usize = 2000;

/// Largest response body read (16 MiB, far above any chat completion); a server sending more
/// gets [`LlmError::BadResponse`] instead of filling memory.
pub const MAX_BODY_BYTES: usize = 16 << 20;

/// Configuration of an [`OpenAiBackend`].
#[derive(Debug, Clone)]
pub struct OpenAiConfig {
    /// Base URL up to and including the API version, e.g. `https://api.openai.com/v1`;
    /// `/chat/completions` is appended.
    pub base_url: String,
    /// Model name sent with every request.
    pub model: String,
    /// Name of the environment variable that holds the API key (sent as bearer token);
    /// `None` sends no key.
    pub api_key_env: Option<String>,
    /// Limit on one HTTP request, from connecting to the last body byte (a server that
    /// trickles its body is cut off here too). Each retry gets its own.
    pub request_timeout: Duration,
    /// Limit on establishing the connection.
    pub connect_timeout: Duration,
    /// Most HTTP requests in flight at once across all tasks sharing the backend.
    pub max_concurrency: usize,
    /// Retries of transient failures.
    pub retry: RetryPolicy,
    /// Structured-output mode known to work; `None` probes on the first structured request.
    pub structured_mode: Option<StructuredMode>,
}

impl OpenAiConfig {
    /// A configuration with no API key, 120 s request and 10 s connect timeouts,
    /// 4 concurrent requests, the default [`RetryPolicy`] and capability probing.
    pub fn new(base_url: impl Into<String>, model: impl Into<String>) -> Self {
        Self {
            base_url: base_url.into(),
            model: model.into(),
            api_key_env: None,
            request_timeout: Duration::from_secs(120),
            connect_timeout: Duration::from_secs(10),
            max_concurrency: 4,
            retry: RetryPolicy::default(),
            structured_mode: None,
        }
    }
}

/// An OpenAI-compatible chat backend with retries, bounded concurrency and a remembered
/// structured-output capability (see [`crate::capability`]).
pub struct OpenAiBackend {
    config: OpenAiConfig,
    api_key: Option<String>,
    chat_url: String,
    client: reqwest::Client,
    permits: Semaphore,
    mode: Mutex<Option<StructuredMode>>,
    probe_gate: tokio::sync::Mutex<()>,
}

impl std::fmt::Debug for OpenAiBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OpenAiBackend")
            .field("config", &self.config)
            .field("api_key", &self.api_key.as_ref().map(|_| "<redacted>"))
            .field("structured_mode", &self.structured_mode())
            .finish_non_exhaustive()
    }
}

impl OpenAiBackend {
    /// Builds the backend, reading the API key from `config.api_key_env` if set.
    ///
    /// Fails with [`LlmError::Config`] on an unparsable base URL, a named but unset key
    /// variable, or zero `max_concurrency` / `retry.max_attempts`.
    pub fn new(mut config: OpenAiConfig) -> Result<Self, LlmError> {
        let config_err = |why: String| LlmError::Config { why };
        config.base_url = config.base_url.trim_end_matches('/').to_owned();
        let url = reqwest::Url::parse(&config.base_url)
            .map_err(|e| config_err(format!("base URL {:?}: {e}", config.base_url)))?;
        if config.max_concurrency == 0 || config.retry.max_attempts == 0 {
            return Err(config_err(
                "max_concurrency and retry.max_attempts must be at least 1".into(),
            ));
        }
        let api_key = match &config.api_key_env {
            Some(var) => Some(std::env::var(var).map_err(|_| {
                config_err(format!(
                    "environment variable {var} (API key for {}) is not set",
                    config.base_url
                ))
            })?),
            None => None,
        };
        let mut builder = reqwest::Client::builder()
            .timeout(config.request_timeout)
            .connect_timeout(config.connect_timeout);
        if matches!(url.host_str(), Some("127.0.0.1" | "localhost" | "[::1]")) {
            builder = builder.no_proxy();
        }
        let client = builder
            .build()
            .map_err(|e| config_err(format!("HTTP client: {}", error_chain(&e))))?;
        Ok(Self {
            chat_url: format!("{}/chat/completions", config.base_url),
            api_key,
            client,
            permits: Semaphore::new(config.max_concurrency),
            mode: Mutex::new(config.structured_mode),
            probe_gate: tokio::sync::Mutex::new(()),
            config,
        })
    }

    /// The base URL (without trailing slash).
    pub fn base_url(&self) -> &str {
        &self.config.base_url
    }

    /// The structured-output mode this endpoint accepted, once known (configured or probed).
    pub fn structured_mode(&self) -> Option<StructuredMode> {
        *self.mode.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// First structured request: try the strictest shape, fall back on rejection, and
    /// remember the mode once the server answered 200 with it. The gate makes concurrent
    /// first requests wait, so an endpoint is probed once.
    async fn chat_structured(
        &self,
        req: &ChatRequest,
        attempts: &mut u32,
    ) -> Result<ChatReply, LlmError> {
        if let Some(mode) = self.structured_mode() {
            return self.send(req, mode, attempts).await;
        }
        let _gate = self.probe_gate.lock().await;
        if let Some(mode) = self.structured_mode() {
            return self.send(req, mode, attempts).await;
        }
        let mut mode = StructuredMode::JsonSchema;
        loop {
            let result = self.send(req, mode, attempts).await;
            match &result {
                Err(LlmError::Http { status, body, .. })
                    if rejects_response_format(*status, body) =>
                {
                    if let Some(next) = mode.fallback() {
                        mode = next;
                        continue;
                    }
                }
                // Unknown whether the format would have been accepted: probe again next time.
                Err(
                    LlmError::Http { .. }
                    | LlmError::Timeout { .. }
                    | LlmError::Connect { .. }
                    | LlmError::Interrupted { .. },
                ) => {}
                // The server answered 200, so it accepted this shape.
                _ => *self.mode.lock().unwrap_or_else(PoisonError::into_inner) = Some(mode),
            }
            return result;
        }
    }

    /// Sends `req` in `mode`, retrying transient failures per the [`RetryPolicy`].
    async fn send(
        &self,
        req: &ChatRequest,
        mode: StructuredMode,
        attempts: &mut u32,
    ) -> Result<ChatReply, LlmError> {
        let body = self.wire_request(req, mode);
        let policy = &self.config.retry;
        let mut retry = 0;
        loop {
            retry += 1;
            *attempts += 1;
            let (result, retry_after) = self.send_once(&body, req.max_tokens, mode).await;
            match result {
                Err(e)
                    if e.is_transient()
                        && !is_format_rejection(&e, mode)
                        && retry < policy.max_attempts =>
                {
                    tokio::time::sleep(policy.delay(retry, retry_after)).await;
                }
                result => return result,
            }
        }
    }

    fn wire_request(&self, req: &ChatRequest, mode: StructuredMode) -> Value {
        let mut body = json!({
            "model": self.config.model,
            "messages": req.messages,
            "temperature": req.temperature,
            "max_tokens": req.max_tokens,
            "stream": false,
        });
        if let Some(seed) = req.seed {
            body["seed"] = seed.into();
        }
        if let Some(format) = req.schema.as_ref().and_then(|s| mode.response_format(s)) {
            body["response_format"] = format;
        }
        body
    }

    /// One HTTP request; also returns the server's `Retry-After`, if any.
    async fn send_once(
        &self,
        body: &Value,
        max_tokens: u32,
        mode: StructuredMode,
    ) -> (Result<ChatReply, LlmError>, Option<Duration>) {
        let _permit = self
            .permits
            .acquire()
            .await
            .expect("the semaphore is never closed");
        let mut request = self.client.post(&self.chat_url).json(body);
        if let Some(key) = &self.api_key {
            request = request.bearer_auth(key);
        }
        let response = match request.send().await {
            Ok(response) => response,
            Err(e) => return (Err(self.transport_error(&e)), None),
        };
        let status = response.status();
        let retry_after = response
            .headers()
            .get(reqwest::header::RETRY_AFTER)
            .and_then(|v| v.to_str().ok())
            .and_then(parse_retry_after);
        let text = match self.read_body(response).await {
            Ok(text) => text,
            Err(e) => return (Err(e), retry_after),
        };
        if !status.is_success() {
            let body = text.chars().take(MAX_ERROR_BODY).collect();
            return (
                Err(LlmError::Http {
                    url: self.chat_url.clone(),
                    status: status.as_u16(),
                    body,
                }),
                retry_after,
            );
        }
        (self.parse_reply(&text, max_tokens, mode), None)
    }

    /// The body, decoded as UTF-8 (invalid sequences replaced, as `Response::text` does), at
    /// most [`MAX_BODY_BYTES`].
    async fn read_body(&self, mut response: reqwest::Response) -> Result<String, LlmError> {
        let mut body = Vec::new();
        loop {
            match response.chunk().await {
                Ok(Some(chunk)) => {
                    if body.len() + chunk.len() > MAX_BODY_BYTES {
                        return Err(LlmError::BadResponse {
                            url: self.chat_url.clone(),
                            why: format!("the response body exceeds {MAX_BODY_BYTES} bytes"),
                        });
                    }
                    body.extend_from_slice(&chunk);
                }
                Ok(None) => return Ok(String::from_utf8_lossy(&body).into_owned()),
                Err(e) if e.is_timeout() => return Err(self.timeout_error()),
                Err(e) => {
                    return Err(LlmError::Interrupted {
                        url: self.chat_url.clone(),
                        why: format!("after {} body bytes: {}", body.len(), error_chain(&e)),
                    });
                }
            }
        }
    }

    fn timeout_error(&self) -> LlmError {
        let after_ms = self
            .config
            .request_timeout
            .as_millis()
            .try_into()
            .unwrap_or(u64::MAX);
        LlmError::Timeout {
            url: self.chat_url.clone(),
            after_ms,
        }
    }

    fn transport_error(&self, e: &reqwest::Error) -> LlmError {
        if e.is_timeout() {
            self.timeout_error()
        } else {
            LlmError::Connect {
                url: self.chat_url.clone(),
                why: error_chain(e),
            }
        }
    }

    fn parse_reply(
        &self,
        text: &str,
        max_tokens: u32,
        mode: StructuredMode,
    ) -> Result<ChatReply, LlmError> {
        let bad = |why: String| LlmError::BadResponse {
            url: self.chat_url.clone(),
            why,
        };
        let wire: WireReply =
            serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(text))
                .map_err(|e| bad(format!("{e} (body: {})", snippet(text))))?;
        let choice = wire
            .choices
            .into_iter()
            .next()
            .ok_or_else(|| bad("`choices` is empty".into()))?;
        if let Some(message) = choice.message.refusal.filter(|r| !r.is_empty()) {
            return Err(LlmError::Refusal { message });
        }
        let finish_reason = choice.finish_reason.unwrap_or_else(|| "unknown".into());
        let content = choice.message.content;
        let usage = wire.usage.unwrap_or_default();
        match finish_reason.as_str() {
            "length" => {
                return Err(LlmError::Truncated {
                    max_tokens,
                    partial: content.unwrap_or_default(),
                    usage,
                });
            }
            "content_filter" => {
                return Err(LlmError::Refusal {
                    message: "finish_reason \"content_filter\"".into(),
                });
            }
            _ => {}
        }
        let text = content.ok_or_else(|| bad("`choices[0].message.content` is null".into()))?;
        Ok(ChatReply {
            text,
            finish_reason,
            usage,
            latency_ms: 0,
            model: wire.model.unwrap_or_else(|| self.config.model.clone()),
            structured: mode,
            attempts: 0,
            from_cache: false,
            notes: Vec::new(),
        })
    }
}

#[async_trait::async_trait]
impl LlmBackend for OpenAiBackend {
    fn describe(&self) -> BackendInfo {
        BackendInfo {
            kind: "openai".into(),
            endpoint: self.config.base_url.clone(),
            model: self.config.model.clone(),
        }
    }

    async fn chat(&self, req: &ChatRequest) -> Result<ChatReply, LlmError> {
        let start = Instant::now();
        let mut attempts = 0;
        let result = match req.schema {
            Some(_) => self.chat_structured(req, &mut attempts).await,
            None => {
                self.send(req, StructuredMode::Unconstrained, &mut attempts)
                    .await
            }
        };
        result.map(|reply| ChatReply {
            latency_ms: start.elapsed().as_millis().try_into().unwrap_or(u64::MAX),
            attempts,
            ..reply
        })
    }
}

fn is_format_rejection(e: &LlmError, mode: StructuredMode) -> bool {
    matches!(e, LlmError::Http { status, body, .. }
        if mode != StructuredMode::Unconstrained && rejects_response_format(*status, body))
}

/// An error and its sources, joined by ": ".
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        out.push_str(": ");
        out.push_str(&s.to_string());
        source = s.source();
    }
    out
}

fn snippet(text: &str) -> String {
    const MAX: usize = 200;
    match text.char_indices().nth(MAX) {
        Some((i, _)) => format!("{:?}...", &text[..i]),
        None => format!("{text:?}"),
    }
}

#[derive(Deserialize)]
struct WireReply {
    model: Option<String>,
    choices: Vec<WireChoice>,
    usage: Option<Usage>,
}

#[derive(Deserialize)]
struct WireChoice {
    message: WireMessage,
    finish_reason: Option<String>,
}

#[derive(Deserialize)]
struct WireMessage {
    content: Option<String>,
    refusal: Option<String>,
}
