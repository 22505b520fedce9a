//! Which interpreter backend (`--llm`) an LLM-based method uses, and how
//! that name is parsed and shown. The backends an invocation builds from
//! these specs are [`crate::backends`].
//!
//! | `--llm` | backend |
//! |---|---|
//! | `oracle` | the labelled behaviours, compiled: the interpretation upper bound (offline) |
//! | `rules` | the keyword/pattern classifier baseline, not an LLM (offline) |
//! | `local` | llama.cpp's `llama-server` with SmolLM2-135M, spawned once per invocation on loopback (`scripts/install-llama.sh`; `POINT_LLAMA_SERVER`, `POINT_LOCAL_MODEL`) |
//! | `http(s)://HOST/v1` | any OpenAI-compatible `/v1/chat/completions` endpoint; needs `--model NAME` |
//! | `record:FILE@TARGET` | answers from `TARGET` (`local` or a URL) and appends every exchange to the JSONL cache `FILE` |
//! | `replay:FILE[@TARGET]` | answers from the cache `FILE` only; a request it does not hold is a cache miss (a fallback run whose diagnostics say so) |
//! | `reply:FILE` | answers every request with the bytes of `FILE` verbatim, as if a model had said them (read once at set-up; model name `reply`; 0 tokens counted): a hand-written schedule, or any text, through the full LLM pipeline, repair round and fallback included |
//!
//! `replay:FILE` without a target replays the one endpoint and model the file
//! holds (with `--model` choosing among several); `replay:FILE@TARGET` names
//! them explicitly, as when recording. An API key, when the endpoint needs
//! one, is read from the environment variable [`API_KEY_ENV`]
//! (`POINT_LLM_API_KEY`) and sent as a bearer token; nothing is sent when it
//! is unset.
//!
//! The [`Display`](fmt::Display) form is the parse form and goes into the run
//! key, so a `record:` run and a `replay:` run of the same model have
//! different keys (and rows).

use serde::{Deserialize, Serialize};
use std::fmt;

/// The environment variable holding the API key of URL backends.
pub const API_KEY_ENV: &str = "POINT_LLM_API_KEY";

/// The model server a `record:` or `replay:` cache belongs to.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum LlmTarget {
    /// The `local` llama-server.
    Local,
    /// An OpenAI-compatible base URL (without trailing `/`).
    Url(String),
}

impl fmt::Display for LlmTarget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LlmTarget::Local => f.write_str("local"),
            LlmTarget::Url(u) => f.write_str(u),
        }
    }
}

/// Which interpreter backend an LLM-based method uses. See the module docs.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum LlmSpec {
    /// The labelled behaviours, compiled: the interpretation upper bound.
    Oracle,
    /// The keyword/pattern classifier baseline (not an LLM).
    Rules,
    /// The embedded llama-server with the bundled model.
    Local,
    /// An OpenAI-compatible endpoint (base URL, without trailing `/`).
    Url(String),
    /// Answers from `target`, recording every exchange to `file`.
    Record {
        /// The JSONL cache file.
        file: String,
        /// Who answers.
        target: LlmTarget,
    },
    /// Answers from the cache `file` only.
    Replay {
        /// The JSONL cache file.
        file: String,
        /// Whose recordings to replay; `None`: the one the file holds.
        target: Option<LlmTarget>,
    },
    /// Answers every request with the bytes of `file`, as if a model had said them.
    Reply {
        /// The reply file.
        file: String,
    },
}

fn is_url(s: &str) -> bool {
    s.starts_with("http://") || s.starts_with("https://")
}

fn normalize_url(s: &str) -> String {
    s.trim_end_matches('/').to_string()
}

/// Splits `FILE@TARGET` at the target (`@local` at the end, or `@http(s)://`).
fn split_target(rest: &str) -> (&str, Option<LlmTarget>) {
    if let Some(file) = rest.strip_suffix("@local") {
        return (file, Some(LlmTarget::Local));
    }
    for scheme in ["@http://", "@https://"] {
        if let Some(at) = rest.find(scheme) {
            return (
                &rest[..at],
                Some(LlmTarget::Url(normalize_url(&rest[at + 1..]))),
            );
        }
    }
    (rest, None)
}

impl LlmSpec {
    /// Parses a backend name. See the module docs for the forms.
    pub fn parse(s: &str) -> Result<LlmSpec, String> {
        let s = s.trim();
        match s {
            "oracle" => return Ok(LlmSpec::Oracle),
            "rules" => return Ok(LlmSpec::Rules),
            "local" => return Ok(LlmSpec::Local),
            _ => {}
        }
        if is_url(s) {
            if s.len() <= "https://".len() || s.ends_with("://") {
                return Err(format!("`{s}`: the URL has no host"));
            }
            return Ok(LlmSpec::Url(normalize_url(s)));
        }
        if let Some(rest) = s.strip_prefix("record:") {
            let (file, target) = split_target(rest);
            let Some(target) = target else {
                return Err(format!(
                    "`{s}`: record needs the backend it records: record:FILE@local or record:FILE@http(s)://HOST/v1"
                ));
            };
            if file.is_empty() {
                return Err(format!("`{s}`: no cache file named before `@`"));
            }
            return Ok(LlmSpec::Record {
                file: file.to_string(),
                target,
            });
        }
        if let Some(file) = s.strip_prefix("reply:") {
            if file.is_empty() {
                return Err(format!("`{s}`: no reply file named after `reply:`"));
            }
            return Ok(LlmSpec::Reply {
                file: file.to_string(),
            });
        }
        if let Some(rest) = s.strip_prefix("replay:") {
            let (file, target) = split_target(rest);
            if file.is_empty() {
                return Err(format!("`{s}`: no cache file named after `replay:`"));
            }
            return Ok(LlmSpec::Replay {
                file: file.to_string(),
                target,
            });
        }
        Err(format!(
            "unsupported --llm backend `{s}`; expected oracle, rules, local, an http(s):// base URL, record:FILE@TARGET, replay:FILE[@TARGET] (TARGET: local or a URL) or reply:FILE"
        ))
    }

    /// Parses a comma-separated list.
    pub fn parse_list(list: &str) -> Result<Vec<LlmSpec>, String> {
        list.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(LlmSpec::parse)
            .collect()
    }

    /// Whether this is a language model (not `oracle` or `rules`): `reply:FILE` counts, as its
    /// text goes through the LLM pipeline.
    pub fn is_llm(&self) -> bool {
        !matches!(self, LlmSpec::Oracle | LlmSpec::Rules)
    }
}

impl fmt::Display for LlmSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LlmSpec::Oracle => f.write_str("oracle"),
            LlmSpec::Rules => f.write_str("rules"),
            LlmSpec::Local => f.write_str("local"),
            LlmSpec::Url(u) => f.write_str(u),
            LlmSpec::Record { file, target } => write!(f, "record:{file}@{target}"),
            LlmSpec::Replay { file, target } => match target {
                Some(t) => write!(f, "replay:{file}@{t}"),
                None => write!(f, "replay:{file}"),
            },
            LlmSpec::Reply { file } => write!(f, "reply:{file}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_form_round_trips() {
        for s in [
            "oracle",
            "rules",
            "local",
            "http://127.0.0.1:8080/v1",
            "https://api.example.com/v1",
            "record:/tmp/c.jsonl@local",
            "record:/tmp/c.jsonl@http://127.0.0.1:8080/v1",
            "replay:/tmp/c.jsonl",
            "replay:/tmp/c.jsonl@local",
            "replay:cache@2024.jsonl@https://h/v1",
            "reply:my.dsl",
            "reply:/tmp/with@at:colon.json",
        ] {
            let spec = LlmSpec::parse(s).unwrap_or_else(|e| panic!("{s}: {e}"));
            assert_eq!(spec.to_string(), s);
            assert_eq!(LlmSpec::parse(&spec.to_string()).unwrap(), spec);
        }
        assert_eq!(
            LlmSpec::parse("replay:cache@2024.jsonl@https://h/v1/").unwrap(),
            LlmSpec::Replay {
                file: "cache@2024.jsonl".into(),
                target: Some(LlmTarget::Url("https://h/v1".into()))
            }
        );
        assert_eq!(
            LlmSpec::parse("http://h:1/v1/").unwrap(),
            LlmSpec::Url("http://h:1/v1".into())
        );
        assert!(!LlmSpec::Oracle.is_llm() && !LlmSpec::Rules.is_llm());
        assert!(LlmSpec::Local.is_llm());
        assert_eq!(
            LlmSpec::parse("reply:a.json").unwrap(),
            LlmSpec::Reply {
                file: "a.json".into()
            }
        );
        assert!(LlmSpec::parse("reply:a.json").unwrap().is_llm());
    }

    #[test]
    fn record_and_replay_of_one_model_have_distinct_keys() {
        let rec = LlmSpec::parse("record:c.jsonl@http://h/v1").unwrap();
        let rep = LlmSpec::parse("replay:c.jsonl@http://h/v1").unwrap();
        assert_ne!(rec.to_string(), rep.to_string());
        assert_ne!(rec, rep);
    }

    #[test]
    fn bad_forms_say_what_is_expected() {
        for (s, why) in [
            ("gpt", "unsupported --llm backend `gpt`"),
            ("record:c.jsonl", "record:FILE@local"),
            ("record:@local", "no cache file"),
            ("replay:", "no cache file"),
            ("reply:", "no reply file"),
            ("http://", "no host"),
        ] {
            let e = LlmSpec::parse(s).unwrap_err();
            assert!(e.contains(why), "{s}: {e}");
        }
    }
}
