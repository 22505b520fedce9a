//! The LLM client of point: the only place where a probabilistic model touches the system.
//!
//! Two layers. The **transport** (below) sends chat requests to language models and returns
//! their raw replies with the accounting a run record needs (token usage, measured latency,
//! attempts, the structured-output mode actually used); it knows nothing about schedules.
//! On top of it, the **interpretation** layer turns a passenger instruction into a checked
//! schedule and treats every [`ChatReply::text`] as untrusted until the DSL checker accepts it:
//! - [`scene_text`]: the deterministic text scene description generated from the scene graph;
//! - [`prompt`]: versioned prompt templates (`prompts/v2/*.md`) and the [`prompt::PromptBuilder`],
//!   with few-shot examples compiled by the DSL compiler and the "w.o. Context" switch;
//! - [`pipeline`]: raw text → JSON → JSON Schema → typed AST → checker, one repair round,
//!   lane-keeping fallback, [`interpreter::InterpretationRecord`]s, the
//!   [`interpreter::Interpreter`] trait (LLM, rules, oracle) and
//!   [`interpret_file::interpret_file`] for `point-bench interpret`;
//! - [`rules`]: the keyword/pattern intent classifier baseline (not an LLM);
//! - [`oracle`]: the POINT intents, the label rule and labelled schedules (the upper bound);
//! - [`paradigms`]: Mode II (DiLu-style behaviour selection), Mode I (planner configuration)
//!   and Diffusion-ES-style reward terms, through the same validation and recording.
//!
//! All backends implement one dyn-compatible trait, [`LlmBackend`]:
//! - [`OpenAiBackend`] talks to any OpenAI-compatible `/v1/chat/completions` endpoint
//!   (OpenAI, DeepSeek, vLLM, llama.cpp's `llama-server`, Ollama), with per-request timeouts
//!   on the whole request (a trickling body included), a cap on the body size, retries with
//!   exponential backoff and jitter on 429/5xx/connection errors (honouring `Retry-After` up
//!   to the policy's cap), bounded concurrency, and a structured-output capability probe
//!   (`json_schema` → `json_object` → unconstrained) decided once per endpoint
//!   (see [`capability`]). Acceptance of a schema is never taken as enforcement.
//! - [`Recording`] wraps any backend and appends every exchange to a content-addressed JSONL
//!   cache; [`Replay`] answers from that cache only, so recorded runs re-run for free.
//! - [`FixedReply`] answers every request with one fixed text (a file's bytes), as if a model
//!   had said it: hand-written schedules in closed loop, and hostile replies in tests.
//! - [`LocalBackend`] spawns llama.cpp's `llama-server` with the bundled SmolLM2-135M model: a
//!   real, offline LLM path. Install it with `scripts/install-llama.sh` (builds into
//!   `~/.cache/point`, about 8-10 minutes on 2 cores; later runs skip it).
//!
//! Latency is measured for accounting only; simulations model it in simulation time and
//! nothing here sleeps except the retry backoff of network backends (and the readiness poll
//! while a local server loads).
//!
//! ```no_run
//! use point_llm_client::{ChatMessage, ChatRequest, LlmBackend, OpenAiBackend, OpenAiConfig};
//! # async fn demo() -> Result<(), point_llm_client::LlmError> {
//! let backend = OpenAiBackend::new(OpenAiConfig {
//!     api_key_env: Some("OPENAI_API_KEY".into()),
//!     ..OpenAiConfig::new("https://api.openai.com/v1", "gpt-4o-mini")
//! })?;
//! let req = ChatRequest::new(vec![ChatMessage::user("Say hi as JSON")]).with_schema(
//!     "greeting",
//!     serde_json::json!({"type": "object", "properties": {"hi": {"type": "string"}},
//!                        "required": ["hi"], "additionalProperties": false}),
//! );
//! let reply = backend.chat(&req).await?;
//! println!("{} ({} ms, {:?})", reply.text, reply.latency_ms, reply.structured);
//! # Ok(()) }
//! ```
//!
//! # Tests
//!
//! `cargo test -p point-llm-client` runs the unit tests and the integration tests against a
//! misbehaving OpenAI-style server on loopback. The end-to-end test of the real local model is
//! ignored by default; after `scripts/install-llama.sh` run it with
//!
//! ```text
//! POINT_LOCAL_LLM=1 cargo test -p point-llm-client -- --ignored local
//! ```
//!
//! (`POINT_LLAMA_SERVER` and `POINT_LOCAL_MODEL` override the binary and model paths.)

pub mod backend;
pub mod cache;
pub mod capability;
pub mod error;
pub mod fixed;
pub mod interpret_file;
pub mod interpreter;
pub mod local;
pub mod message;
pub mod openai;
pub mod oracle;
pub mod paradigms;
pub mod pipeline;
pub mod prompt;
pub mod retry;
pub mod rules;
pub mod scene_text;

pub use backend::{BackendInfo, LlmBackend};
pub use cache::{CacheEntry, Recording, Replay, cache_key};
pub use capability::StructuredMode;
pub use error::LlmError;
pub use fixed::FixedReply;
pub use local::{LocalBackend, LocalConfig};
pub use message::{ChatMessage, ChatReply, ChatRequest, Role, StructuredSchema, Usage};
pub use openai::{OpenAiBackend, OpenAiConfig};
pub use retry::RetryPolicy;
