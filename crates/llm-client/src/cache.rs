//! Content-addressed record/replay cache in JSONL.
//!
//! [`Recording`] appends every successful exchange as one [`CacheEntry`] line; [`Replay`]
//! answers from such a file only, so recorded runs re-run deterministically and for free.
//!
//! A file holds one reply per request: when a request is recorded a second time (a server
//! that answers the same request differently, or a second `record:` run into the same file),
//! the first reply stays, answers the recording run as it would answer a replay, and the reply
//! carries a note saying so ([`ChatReply::notes`]).

use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};

use crate::{BackendInfo, ChatReply, ChatRequest, LlmBackend, LlmError};

/// The cache key of `req` sent to `backend`: the SHA-256 (lowercase hex) of the canonical JSON
/// (object keys sorted, no whitespace) of `{endpoint, model, messages, temperature, max_tokens,
/// seed, schema}`. The backend `kind` is not part of it, so a recording made through a wrapper
/// replays for the plain backend and vice versa.
pub fn cache_key(backend: &BackendInfo, req: &ChatRequest) -> String {
    let doc = json!({
        "endpoint": backend.endpoint,
        "model": backend.model,
        "messages": req.messages,
        "temperature": req.temperature,
        "max_tokens": req.max_tokens,
        "seed": req.seed,
        "schema": req.schema,
    });
    let mut canonical = String::new();
    write_canonical(&doc, &mut canonical);
    format!("{:x}", Sha256::digest(canonical.as_bytes()))
}

fn write_canonical(value: &Value, out: &mut String) {
    match value {
        Value::Object(map) => {
            let mut fields: Vec<_> = map.iter().collect();
            fields.sort_unstable_by(|a, b| a.0.cmp(b.0));
            out.push('{');
            for (i, (key, value)) in fields.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::from(key.as_str()).to_string());
                out.push(':');
                write_canonical(value, out);
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(item, out);
            }
            out.push(']');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

/// One line of a cache file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CacheEntry {
    /// [`cache_key`] of `backend` and `request`.
    pub key: String,
    /// The backend that answered.
    pub backend: BackendInfo,
    /// The request as sent.
    pub request: ChatRequest,
    /// The reply as received.
    pub reply: ChatReply,
}

/// Wraps a backend and appends every successful exchange to a JSONL cache file.
///
/// The file is opened in append mode (earlier lines are never touched); each line is written
/// with a single write under a lock and flushed, so concurrent calls from several tasks never
/// interleave. Failed calls are not recorded.
///
/// The live backend is asked every time, but the file keeps one reply per request key: for a
/// key the file (or this recording) already holds, nothing is appended and the **first**
/// reply answers, exactly as [`Replay`] will (so a recording run and its replay agree); when
/// the live reply differed from it, the answer carries a note naming the key.
pub struct Recording<B> {
    inner: B,
    path: PathBuf,
    state: Mutex<RecordingState>,
}

struct RecordingState {
    file: File,
    /// The first reply recorded for each key.
    recorded: HashMap<String, ChatReply>,
}

impl<B: LlmBackend> Recording<B> {
    /// Records `inner`'s exchanges to `path`, creating the file if needed. An existing file
    /// is read first (its lines are checked as [`Replay::open`] checks them), so requests it
    /// already holds keep their first reply.
    pub fn new(inner: B, path: impl Into<PathBuf>) -> Result<Self, LlmError> {
        let path = path.into();
        let recorded = if path.exists() {
            load(&path)?
        } else {
            HashMap::new()
        };
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|source| LlmError::Io {
                path: path.clone(),
                source,
            })?;
        Ok(Self {
            inner,
            path,
            state: Mutex::new(RecordingState { file, recorded }),
        })
    }

    /// The wrapped backend.
    pub fn inner(&self) -> &B {
        &self.inner
    }

    /// The cache file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[async_trait::async_trait]
impl<B: LlmBackend> LlmBackend for Recording<B> {
    fn describe(&self) -> BackendInfo {
        let inner = self.inner.describe();
        BackendInfo {
            kind: format!("record+{}", inner.kind),
            ..inner
        }
    }

    async fn chat(&self, req: &ChatRequest) -> Result<ChatReply, LlmError> {
        let reply = self.inner.chat(req).await?;
        let backend = self.inner.describe();
        let key = cache_key(&backend, req);
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(first) = state.recorded.get(&key) {
            let mut kept = ChatReply {
                from_cache: true,
                ..first.clone()
            };
            if first.text != reply.text || first.finish_reason != reply.finish_reason {
                kept.notes.push(format!(
                    "record cache {} already holds a reply to this request (key {key}); kept the \
                     first one, which answers here as it will under replay; the server's new, \
                     different reply ({} characters, finish_reason {:?}) was not recorded",
                    self.path.display(),
                    reply.text.chars().count(),
                    reply.finish_reason,
                ));
            }
            return Ok(kept);
        }
        let entry = CacheEntry {
            key: key.clone(),
            backend,
            request: req.clone(),
            reply,
        };
        let mut line = serde_json::to_string(&entry).expect("cache entries always serialize");
        line.push('\n');
        state
            .file
            .write_all(line.as_bytes())
            .and_then(|()| state.file.flush())
            .map_err(|source| LlmError::Io {
                path: self.path.clone(),
                source,
            })?;
        state.recorded.insert(key, entry.reply.clone());
        Ok(entry.reply)
    }
}

/// Answers from a cache file only; a request that was never recorded is a
/// [`LlmError::CacheMiss`] naming the file and key.
///
/// Replies come back exactly as recorded (latency and attempts included) except that
/// [`ChatReply::from_cache`] is `true`. When a key was recorded several times, the first
/// recording answers.
#[derive(Debug)]
pub struct Replay {
    path: PathBuf,
    recorded: BackendInfo,
    replies: HashMap<String, ChatReply>,
}

impl Replay {
    /// Loads `path`, replaying as the backend `recorded` (its endpoint and model form the key;
    /// its kind is ignored). Every line is checked: unparsable lines and lines whose key does
    /// not match their content are [`LlmError::CacheCorrupt`].
    pub fn open(path: impl Into<PathBuf>, recorded: BackendInfo) -> Result<Self, LlmError> {
        let path = path.into();
        let replies = load(&path)?;
        Ok(Self {
            path,
            recorded,
            replies,
        })
    }

    /// Number of distinct recorded requests.
    pub fn len(&self) -> usize {
        self.replies.len()
    }

    /// Whether the file holds no entries.
    pub fn is_empty(&self) -> bool {
        self.replies.is_empty()
    }
}

/// The first reply of each key in a cache file; every line is checked (unparsable lines and
/// lines whose key does not match their content are [`LlmError::CacheCorrupt`]).
fn load(path: &Path) -> Result<HashMap<String, ChatReply>, LlmError> {
    let io = |source| LlmError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut replies = HashMap::new();
    for (i, line) in BufReader::new(File::open(path).map_err(io)?)
        .lines()
        .enumerate()
    {
        let line = line.map_err(io)?;
        if line.trim().is_empty() {
            continue;
        }
        let corrupt = |why: String| LlmError::CacheCorrupt {
            path: path.to_path_buf(),
            line: i + 1,
            why,
        };
        let entry: CacheEntry = serde_json::from_str(&line).map_err(|e| corrupt(e.to_string()))?;
        let key = cache_key(&entry.backend, &entry.request);
        if key != entry.key {
            return Err(corrupt(format!(
                "stored key {} does not match the content's key {key}",
                entry.key
            )));
        }
        replies.entry(key).or_insert(entry.reply);
    }
    Ok(replies)
}

#[async_trait::async_trait]
impl LlmBackend for Replay {
    fn describe(&self) -> BackendInfo {
        BackendInfo {
            kind: "replay".into(),
            ..self.recorded.clone()
        }
    }

    async fn chat(&self, req: &ChatRequest) -> Result<ChatReply, LlmError> {
        let key = cache_key(&self.recorded, req);
        match self.replies.get(&key) {
            Some(reply) => Ok(ChatReply {
                from_cache: true,
                ..reply.clone()
            }),
            None => Err(LlmError::CacheMiss {
                path: self.path.clone(),
                key,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ChatMessage;

    fn info() -> BackendInfo {
        BackendInfo {
            kind: "openai".into(),
            endpoint: "http://x/v1".into(),
            model: "m".into(),
        }
    }

    #[test]
    fn canonical_json_sorts_keys_recursively() {
        let mut out = String::new();
        write_canonical(&json!({"b": [{"z": 1, "a": "\"q\""}], "a": null}), &mut out);
        assert_eq!(out, r#"{"a":null,"b":[{"a":"\"q\"","z":1}]}"#);
    }

    #[test]
    fn key_is_sha256_hex_and_depends_on_every_field() {
        let req = ChatRequest::new(vec![ChatMessage::user("hi")]);
        let key = cache_key(&info(), &req);
        assert_eq!(key.len(), 64);
        assert!(
            key.bytes()
                .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
        );
        assert_eq!(
            key,
            cache_key(
                &BackendInfo {
                    kind: "replay".into(),
                    ..info()
                },
                &req
            )
        );
        let variants = [
            cache_key(
                &BackendInfo {
                    model: "n".into(),
                    ..info()
                },
                &req,
            ),
            cache_key(
                &BackendInfo {
                    endpoint: "http://y/v1".into(),
                    ..info()
                },
                &req,
            ),
            cache_key(&info(), &req.clone().with_temperature(0.5)),
            cache_key(&info(), &req.clone().with_max_tokens(7)),
            cache_key(&info(), &req.clone().with_seed(1)),
            cache_key(
                &info(),
                &req.clone().with_schema("s", json!({"type": "object"})),
            ),
            cache_key(&info(), &ChatRequest::new(vec![ChatMessage::system("hi")])),
        ];
        for v in variants {
            assert_ne!(v, key);
        }
    }
}
