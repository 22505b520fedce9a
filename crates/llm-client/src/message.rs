//! Chat messages, requests and replies: the schedule-agnostic vocabulary of every backend.

use serde::{Deserialize, Serialize};

use crate::capability::StructuredMode;

/// Who speaks a [`ChatMessage`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Instructions that frame the conversation (DSL reference, rules, few-shot examples).
    System,
    /// The caller's turn (instruction, scene description, repair diagnostics).
    User,
    /// A previous model turn, e.g. the reply that a repair message refers to.
    Assistant,
}

/// One turn of a chat conversation.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ChatMessage {
    /// Speaker of this turn.
    pub role: Role,
    /// Plain-text content.
    pub content: String,
}

impl ChatMessage {
    /// A system message.
    pub fn system(content: impl Into<String>) -> Self {
        Self {
            role: Role::System,
            content: content.into(),
        }
    }

    /// A user message.
    pub fn user(content: impl Into<String>) -> Self {
        Self {
            role: Role::User,
            content: content.into(),
        }
    }

    /// An assistant message.
    pub fn assistant(content: impl Into<String>) -> Self {
        Self {
            role: Role::Assistant,
            content: content.into(),
        }
    }
}

/// A JSON Schema the reply should conform to, sent as structured-output constraint
/// where the server supports it. Servers may ignore it: always validate the reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StructuredSchema {
    /// Schema name (`json_schema.name` in the OpenAI API; `[a-zA-Z0-9_-]`, at most 64 chars).
    pub name: String,
    /// The JSON Schema document itself.
    pub schema: serde_json::Value,
}

/// One chat-completion request, independent of the backend that answers it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChatRequest {
    /// The conversation so far, oldest first.
    pub messages: Vec<ChatMessage>,
    /// Sampling temperature; 0 asks for greedy decoding.
    pub temperature: f64,
    /// Upper bound on generated tokens; hitting it is reported as [`crate::LlmError::Truncated`]
    /// (with the usage the server reported).
    pub max_tokens: u32,
    /// Sampling seed, for servers that support reproducible sampling.
    pub seed: Option<u64>,
    /// Optional structured-output constraint.
    pub schema: Option<StructuredSchema>,
}

impl ChatRequest {
    /// Default `max_tokens` of [`ChatRequest::new`].
    pub const DEFAULT_MAX_TOKENS: u32 = 512;

    /// A request with temperature 0, [`Self::DEFAULT_MAX_TOKENS`], no seed and no schema.
    pub fn new(messages: Vec<ChatMessage>) -> Self {
        Self {
            messages,
            temperature: 0.0,
            max_tokens: Self::DEFAULT_MAX_TOKENS,
            seed: None,
            schema: None,
        }
    }

    /// Sets the structured-output schema.
    pub fn with_schema(mut self, name: impl Into<String>, schema: serde_json::Value) -> Self {
        self.schema = Some(StructuredSchema {
            name: name.into(),
            schema,
        });
        self
    }

    /// Sets `max_tokens`.
    pub fn with_max_tokens(mut self, max_tokens: u32) -> Self {
        self.max_tokens = max_tokens;
        self
    }

    /// Sets the sampling temperature.
    pub fn with_temperature(mut self, temperature: f64) -> Self {
        self.temperature = temperature;
        self
    }

    /// Sets the sampling seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = Some(seed);
        self
    }
}

/// Token accounting of one call, as reported by the server (zero where it reports none).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Usage {
    /// Tokens in the prompt.
    pub prompt_tokens: u32,
    /// Tokens generated.
    pub completion_tokens: u32,
}

/// A successful model reply plus the accounting that run records keep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChatReply {
    /// Raw text of the reply, untrusted until validated.
    pub text: String,
    /// The server's `finish_reason` (`"stop"` for a complete reply).
    pub finish_reason: String,
    /// Token usage reported by the server.
    pub usage: Usage,
    /// Measured wall time of the call in milliseconds, retries included.
    /// For accounting only: simulation never waits on it.
    pub latency_ms: u64,
    /// The model that answered, as the server names it.
    pub model: String,
    /// Structured-output mode actually sent (not a promise that the server enforced it).
    pub structured: StructuredMode,
    /// HTTP requests this call took (retries and capability fallbacks included).
    pub attempts: u32,
    /// Whether the reply came from a replay cache rather than a live model.
    pub from_cache: bool,
    /// What the backend wants the run record to say about how this reply came about
    /// (e.g. a recording that kept an earlier, different reply to the same request, or a
    /// reply file that was not valid UTF-8); empty for an ordinary reply.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}
