//! The one trait every LLM backend implements, so callers never care which one answers.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::{ChatReply, ChatRequest, LlmError};

/// Identity of a backend, recorded in run records and hashed into cache keys.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct BackendInfo {
    /// Backend kind, e.g. `"openai"`, `"local"`, `"record+openai"`, `"replay"`.
    pub kind: String,
    /// Stable endpoint identity (base URL for HTTP backends).
    pub endpoint: String,
    /// Model name sent to the endpoint.
    pub model: String,
}

/// A chat-completion backend. Dyn-compatible: use it as `Box<dyn LlmBackend>` or `Arc<dyn LlmBackend>`.
#[async_trait::async_trait]
pub trait LlmBackend: Send + Sync {
    /// Who answers: kind, endpoint and model.
    fn describe(&self) -> BackendInfo;

    /// Sends one request and returns the model's reply or a typed error.
    async fn chat(&self, req: &ChatRequest) -> Result<ChatReply, LlmError>;
}

#[async_trait::async_trait]
impl<T: LlmBackend + ?Sized> LlmBackend for Box<T> {
    fn describe(&self) -> BackendInfo {
        (**self).describe()
    }

    async fn chat(&self, req: &ChatRequest) -> Result<ChatReply, LlmError> {
        (**self).chat(req).await
    }
}

#[async_trait::async_trait]
impl<T: LlmBackend + ?Sized> LlmBackend for Arc<T> {
    fn describe(&self) -> BackendInfo {
        (**self).describe()
    }

    async fn chat(&self, req: &ChatRequest) -> Result<ChatReply, LlmError> {
        (**self).chat(req).await
    }
}
