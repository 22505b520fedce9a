//! Structured-output capability of an endpoint: which `response_format` shape it accepts.
//!
//! Servers differ (see the "LLM servers" notes): OpenAI, vLLM and llama.cpp's `llama-server`
//! accept `{"type":"json_schema",...}`, llama-cpp-python's server only
//! `{"type":"json_object","schema":...}`, some neither. The first structured request to an
//! endpoint probes from the strictest shape downwards and the accepted mode is remembered.
//! Acceptance never implies enforcement: callers must validate every reply.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::StructuredSchema;

/// How the schema of a request was sent to the server.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StructuredMode {
    /// `response_format: {"type":"json_schema","json_schema":{"name","strict":true,"schema"}}`.
    JsonSchema,
    /// `response_format: {"type":"json_object","schema":...}`.
    JsonObject,
    /// No `response_format` at all (also used for requests without a schema).
    Unconstrained,
}

impl StructuredMode {
    /// The `response_format` value for `schema` in this mode, or `None` for [`Self::Unconstrained`].
    pub fn response_format(self, schema: &StructuredSchema) -> Option<Value> {
        match self {
            Self::JsonSchema => Some(json!({
                "type": "json_schema",
                "json_schema": {"name": schema.name, "strict": true, "schema": schema.schema},
            })),
            Self::JsonObject => Some(json!({"type": "json_object", "schema": schema.schema})),
            Self::Unconstrained => None,
        }
    }

    /// The next weaker mode to try after the server rejected this one.
    pub fn fallback(self) -> Option<Self> {
        match self {
            Self::JsonSchema => Some(Self::JsonObject),
            Self::JsonObject => Some(Self::Unconstrained),
            Self::Unconstrained => None,
        }
    }
}

/// Whether an HTTP error answer means "this `response_format` shape is not supported"
/// rather than a transient failure: a 4xx (other than 408/429) or a 500 whose body
/// mentions `response_format`, `json_schema` or `json_object`.
pub fn rejects_response_format(status: u16, body: &str) -> bool {
    let status_fits =
        matches!(status, 400..=499 if status != 408 && status != 429) || status == 500;
    let body = body.to_ascii_lowercase();
    status_fits
        && ["response_format", "json_schema", "json_object"]
            .iter()
            .any(|k| body.contains(k))
}
