//! A backend that answers every request with one fixed text, as if a model had said it.
//!
//! [`FixedReply`] is how a person runs a hand-written schedule in closed loop
//! (`point-bench run ... --llm reply:my.json`) and how the tests drive hostile replies
//! through the real pipeline: the text is untrusted like any model's and goes through
//! extraction, JSON Schema, typed AST, checker, the one repair round (which gets the same text
//! again) and the lane-keeping fallback.
//!
//! Accounting: `finish_reason` is `"stop"`, latency 0 ms, one attempt, not from a cache. No
//! tokenizer is involved anywhere in this crate, so usage is **0 prompt and 0 completion
//! tokens**, as for the offline interpreters.

use std::path::{Path, PathBuf};

use crate::{BackendInfo, ChatReply, ChatRequest, LlmBackend, LlmError, StructuredMode, Usage};

/// The `kind` and `model` of a [`FixedReply`] in [`BackendInfo`] (and so in cache keys and
/// run records).
pub const FIXED_REPLY_MODEL: &str = "reply";

/// Answers every chat request with the same text. See the module docs.
#[derive(Debug, Clone)]
pub struct FixedReply {
    text: String,
    source: String,
    notes: Vec<String>,
}

impl FixedReply {
    /// Answers with `text`; `source` names where it came from (the backend's endpoint).
    pub fn new(text: impl Into<String>, source: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            source: source.into(),
            notes: Vec::new(),
        }
    }

    /// Answers with the bytes of `path`, read once now. Bytes that are not UTF-8 are replaced
    /// by U+FFFD (as an HTTP backend decodes a body), and every reply then carries a note
    /// saying how many; only a file that cannot be read is an error ([`LlmError::Io`], naming
    /// the path).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, LlmError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| LlmError::Io {
            path: PathBuf::from(path),
            source,
        })?;
        let mut reply = Self::from_bytes(&bytes, path.display().to_string());
        if let Some(note) = reply.notes.first_mut() {
            *note = format!("{}: {note}", path.display());
        }
        Ok(reply)
    }

    /// Answers with `bytes`, decoded as [`FixedReply::from_file`] decodes a file.
    pub fn from_bytes(bytes: &[u8], source: impl Into<String>) -> Self {
        let text = String::from_utf8_lossy(bytes);
        let mut reply = Self::new(text.as_ref(), source);
        if std::str::from_utf8(bytes).is_err() {
            let replaced = invalid_sequences(bytes);
            reply.notes.push(format!(
                "the reply is not valid UTF-8: {replaced} invalid byte sequence(s) replaced by U+FFFD"
            ));
        }
        reply
    }

    /// Adds a note every reply carries ([`ChatReply::notes`]), e.g. how the text was made.
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }

    /// The text every request gets.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The notes every reply carries.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }
}

/// The number of maximal invalid UTF-8 sequences in `bytes` (each becomes one U+FFFD).
fn invalid_sequences(mut bytes: &[u8]) -> usize {
    let mut count = 0;
    loop {
        match std::str::from_utf8(bytes) {
            Ok(_) => return count,
            Err(e) => {
                count += 1;
                let skip = e.valid_up_to() + e.error_len().unwrap_or(bytes.len() - e.valid_up_to());
                bytes = &bytes[skip..];
            }
        }
    }
}

#[async_trait::async_trait]
impl LlmBackend for FixedReply {
    fn describe(&self) -> BackendInfo {
        BackendInfo {
            kind: FIXED_REPLY_MODEL.into(),
            endpoint: self.source.clone(),
            model: FIXED_REPLY_MODEL.into(),
        }
    }

    async fn chat(&self, req: &ChatRequest) -> Result<ChatReply, LlmError> {
        Ok(ChatReply {
            text: self.text.clone(),
            finish_reason: "stop".into(),
            usage: Usage::default(),
            latency_ms: 0,
            model: FIXED_REPLY_MODEL.into(),
            structured: if req.schema.is_some() {
                StructuredMode::JsonSchema
            } else {
                StructuredMode::Unconstrained
            },
            attempts: 1,
            from_cache: false,
            notes: self.notes.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ChatMessage;

    #[test]
    fn invalid_utf8_is_replaced_and_noted() {
        let r = FixedReply::from_bytes(b"{\"a\": \"\xff\xfe\"}\xc3", "mem");
        assert_eq!(r.text(), "{\"a\": \"\u{fffd}\u{fffd}\"}\u{fffd}");
        assert_eq!(r.notes.len(), 1);
        assert!(r.notes[0].contains("3 invalid byte sequence(s)"), "{r:?}");
        assert!(FixedReply::from_bytes(b"plain", "mem").notes.is_empty());
    }

    #[tokio::test]
    async fn every_request_gets_the_same_text() {
        let r = FixedReply::new("hello", "mem");
        let a = r
            .chat(&ChatRequest::new(vec![ChatMessage::user("x")]))
            .await
            .unwrap();
        let b = r
            .chat(&ChatRequest::new(vec![ChatMessage::user("y")]))
            .await
            .unwrap();
        assert_eq!((a.text.as_str(), b.text.as_str()), ("hello", "hello"));
        assert_eq!((a.finish_reason.as_str(), a.attempts), ("stop", 1));
        assert_eq!(a.usage, Usage::default());
        assert_eq!(r.describe().model, "reply");
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let e = FixedReply::from_file("/nonexistent/point/reply.json").unwrap_err();
        assert!(matches!(e, LlmError::Io { .. }), "{e:?}");
        assert!(
            e.to_string().contains("/nonexistent/point/reply.json"),
            "{e}"
        );
    }
}
