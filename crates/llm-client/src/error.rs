//! Typed errors of every backend; each message says which endpoint, file or field failed.

use std::path::PathBuf;

use crate::Usage;

/// Everything that can go wrong between a [`crate::ChatRequest`] and a [`crate::ChatReply`].
#[derive(Debug, thiserror::Error)]
pub enum LlmError {
    /// The server answered with a non-success HTTP status.
    #[error("HTTP {status} from {url}: {body}")]
    Http {
        /// Requested URL.
        url: String,
        /// HTTP status code.
        status: u16,
        /// Response body (truncated to a few hundred characters).
        body: String,
    },
    /// The request did not complete within the configured timeout.
    #[error("request to {url} timed out after {after_ms} ms")]
    Timeout {
        /// Requested URL.
        url: String,
        /// The timeout that elapsed, in milliseconds.
        after_ms: u64,
    },
    /// The server could not be reached (refused, reset, DNS failure, ...).
    #[error("cannot connect to {url}: {why}")]
    Connect {
        /// Requested URL.
        url: String,
        /// Underlying cause.
        why: String,
    },
    /// The server started answering, then the connection broke before the body was complete
    /// (closed or reset mid-body).
    #[error("connection to {url} lost while reading the response: {why}")]
    Interrupted {
        /// Requested URL.
        url: String,
        /// Underlying cause.
        why: String,
    },
    /// The server answered 200 but the body is not a valid chat completion.
    #[error("bad response from {url}: {why}")]
    BadResponse {
        /// Requested URL.
        url: String,
        /// What is wrong, with the JSON path where known.
        why: String,
    },
    /// The model declined to answer (`message.refusal` or `finish_reason: "content_filter"`).
    #[error("model refused to answer: {message}")]
    Refusal {
        /// The refusal text given by the server.
        message: String,
    },
    /// Generation stopped at `max_tokens` (`finish_reason: "length"`); the text is incomplete.
    #[error("reply truncated at max_tokens = {max_tokens} (finish_reason \"length\", {} characters received)", partial.len())]
    Truncated {
        /// The `max_tokens` of the request.
        max_tokens: u32,
        /// The incomplete text, kept for run records.
        partial: String,
        /// The tokens the server reports for the truncated reply: they were spent (and
        /// billed) even though the text is unusable.
        usage: Usage,
    },
    /// A replay cache has no entry for the request.
    #[error("replay cache {} has no entry for key {key} (record this request first)", path.display())]
    CacheMiss {
        /// The cache file.
        path: PathBuf,
        /// The request's content key, see [`crate::cache_key`].
        key: String,
    },
    /// A cache file line cannot be used.
    #[error("replay cache {}:{line}: {why}", path.display())]
    CacheCorrupt {
        /// The cache file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        why: String,
    },
    /// Reading or writing a file failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The file involved.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file the `local` backend needs is missing.
    #[error("{what} not found at {}: run scripts/install-llama.sh (or set {env})", path.display())]
    NotInstalled {
        /// What is missing (`llama-server` binary or GGUF model).
        what: &'static str,
        /// Where it was looked for.
        path: PathBuf,
        /// The environment variable that overrides the path.
        env: &'static str,
    },
    /// The local llama-server failed to start or died.
    #[error("local llama-server: {why}")]
    LocalServer {
        /// What happened, with the tail of the server log.
        why: String,
    },
    /// The backend configuration is unusable.
    #[error("invalid LLM backend configuration: {why}")]
    Config {
        /// What is wrong.
        why: String,
    },
}

impl LlmError {
    /// Whether retrying the same request may succeed: 408, 429 and 5xx statuses,
    /// timeouts, connection failures and connections lost mid-body.
    pub fn is_transient(&self) -> bool {
        match self {
            Self::Http { status, .. } => matches!(status, 408 | 429 | 500..=599),
            Self::Timeout { .. } | Self::Connect { .. } | Self::Interrupted { .. } => true,
            _ => false,
        }
    }
}
