//! The validation pipeline every model reply goes through and the repair round; the
//! interpreters built on it are in [`crate::interpreter`].
//!
//! Every reply is untrusted until the checker accepts it:
//!
//! ```text
//! raw text ─► JSON parse ─► JSON Schema validation ─► typed AST ─► static check in context
//! ```
//!
//! - **Parse** ([`Stage::Parse`]): the reply must hold one JSON value, found by
//!   [`extract_json`]: the whole reply when it starts like JSON, else the one markdown code
//!   block in it, else the one JSON object in the prose around it (several candidates are
//!   refused, not guessed between). The raw text is kept as it came, and the call records how
//!   the JSON was found. Replies over [`MAX_REPLY_BYTES`] are refused unparsed.
//! - **Schema** ([`Stage::Schema`]): validation against the task's JSON Schema with the
//!   `jsonschema` crate, never trusting that the server enforced it; every violation is
//!   reported with its JSON pointer.
//! - **Typed** ([`Stage::Typed`]): deserialization into the typed AST with
//!   `serde_path_to_error`, naming the path that failed.
//! - **Check** ([`Stage::Check`]): the task's static checker against the scene context (for
//!   schedules, the DSL checker; its warnings are kept but do not reject).
//!
//! A reply that fails a stage gets exactly **one** repair message: the findings as JSON plus
//! the short instruction of `prompts/<version>/repair.md`. A transport failure (timeout,
//! HTTP error after retries, cache miss) gets none, since the model said nothing; a reply cut
//! off at `max_tokens` ([`Stage::Truncated`]) does. If the repair reply fails too, the result
//! is the task's fallback (lane keeping) with `fallback = true`.
//!
//! A [`CallRecord`] keeps the raw reply of every call and every stage failure with its
//! findings, token usage and latency, so a user sees exactly what the model said.

use std::sync::LazyLock;

use point_schedule_dsl::diagnostic::{Diagnostic, Severity, line_column, span_for};
use point_schedule_dsl::{Context, Schedule, check};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::prompt::{PromptBuilder, schedule_schema};
use crate::{
    ChatMessage, ChatRequest, LlmBackend, LlmError, StructuredMode, StructuredSchema, Usage,
    cache_key,
};

/// Most schema violations reported for one reply.
const MAX_SCHEMA_FINDINGS: usize = 20;

/// Largest reply the pipeline parses (1 MiB). No reply of a few thousand tokens comes near
/// it; a larger one is refused at [`Stage::Parse`] without being parsed, which bounds the time
/// and memory a hostile reply can take.
pub const MAX_REPLY_BYTES: usize = 1 << 20;

/// Most bytes of a rejected reply repeated back to the model in the repair round (32 KiB);
/// the rest is replaced by a marker saying how much was left out.
pub const MAX_ECHOED_REPLY_BYTES: usize = 32 << 10;

/// A validation stage; the one that rejected a reply is recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// No reply at all: HTTP error, timeout, connection failure, refusal, cache miss.
    Transport,
    /// The reply stopped at `max_tokens` (`finish_reason: "length"`).
    Truncated,
    /// The text is not one JSON value.
    Parse,
    /// The JSON does not match the JSON Schema.
    Schema,
    /// The JSON does not deserialize into the typed AST.
    Typed,
    /// The static checker found errors in the scene context.
    Check,
}

/// Where a finding points in the reply text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FindingSpan {
    /// Byte offset in the raw reply.
    pub offset: usize,
    /// Length in bytes.
    pub len: usize,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (characters).
    pub column: usize,
}

/// One finding about a reply, in the JSON shape sent back in the repair round (the DSL's
/// diagnostic JSON: `code`, `name`, `severity`, `message`, `help`, `pointer`, `span`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// Stable code (`E002`, `E301`, `P303`, ...).
    pub code: String,
    /// Short kebab-case name of the code.
    pub name: String,
    /// `"error"` or `"warning"`.
    pub severity: String,
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub help: String,
    /// JSON pointer into the reply (empty = the whole reply).
    pub pointer: String,
    /// Position in the raw reply, when known.
    pub span: Option<FindingSpan>,
}

impl Finding {
    /// An error finding without span.
    pub fn error(
        code: &str,
        name: &str,
        pointer: impl Into<String>,
        message: impl Into<String>,
        help: impl Into<String>,
    ) -> Self {
        Self {
            code: code.into(),
            name: name.into(),
            severity: "error".into(),
            message: message.into(),
            help: help.into(),
            pointer: pointer.into(),
            span: None,
        }
    }

    /// Whether this is an error (warnings never reject a reply).
    pub fn is_error(&self) -> bool {
        self.severity == "error"
    }

    /// A DSL checker diagnostic as a finding (span filled in later from its pointer).
    pub fn from_diagnostic(d: &Diagnostic) -> Self {
        Self {
            code: d.code.as_str().into(),
            name: d.code.name().into(),
            severity: match d.severity {
                Severity::Error => "error",
                Severity::Warning => "warning",
            }
            .into(),
            message: d.message.clone(),
            help: d.help.clone(),
            pointer: d.pointer.clone(),
            span: None,
        }
    }
}

/// Why a stage rejected a reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageFailure {
    /// The stage.
    pub stage: Stage,
    /// One-line summary.
    pub message: String,
    /// The findings (empty for transport failures).
    pub findings: Vec<Finding>,
}

/// Whether a call was the first request or the repair round.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CallKind {
    /// The first request.
    Initial,
    /// The one repair request.
    Repair,
}

impl std::fmt::Display for CallKind {
    /// `initial` or `repair`, as serialized.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CallKind::Initial => "initial",
            CallKind::Repair => "repair",
        })
    }
}

/// One model call of a run: what was asked, what came back, what the pipeline made of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CallRecord {
    /// Initial request or repair round.
    pub kind: CallKind,
    /// Cache key of the request (see [`crate::cache_key`]): finds the exchange in a
    /// record/replay cache.
    pub request_key: String,
    /// The last user message sent (instruction and scene, or the repair message).
    pub user_message: String,
    /// The raw reply text, exactly as received (the partial text when truncated; `None`
    /// when no reply came).
    pub reply: Option<String>,
    /// The server's finish reason, when a reply came.
    pub finish_reason: Option<String>,
    /// Token usage of the call, as the server reported it (truncated replies included; zero
    /// after a transport failure, when no accounting came back).
    pub usage: Usage,
    /// Latency of the call (ms), retries included: the backend's measurement (as recorded,
    /// for replays), or the wall time measured here when the call failed.
    pub latency_ms: u64,
    /// HTTP requests the call took.
    pub http_attempts: u32,
    /// Structured-output mode sent, when a reply came.
    pub structured: Option<StructuredMode>,
    /// Whether the reply came from a replay cache.
    pub from_cache: bool,
    /// The stage that rejected the reply; `None` when it was accepted.
    pub failure: Option<StageFailure>,
    /// Non-rejecting findings (checker warnings) of an accepted reply.
    pub warnings: Vec<Finding>,
}

/// Sampling parameters of the requests a task sends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RequestOptions {
    /// Sampling temperature (0 = greedy).
    pub temperature: f64,
    /// Token limit of each reply.
    pub max_tokens: u32,
    /// Sampling seed, for servers that support it.
    pub seed: Option<u64>,
}

impl Default for RequestOptions {
    /// Temperature 0, 2048 tokens (a schedule of several steps needs well over 512), seed 0.
    fn default() -> Self {
        Self {
            temperature: 0.0,
            max_tokens: 2048,
            seed: Some(0),
        }
    }
}

/// A structured-output task: the JSON Schema the reply must match, its typed form, and the
/// static check against the scene context.
pub trait Task: Sync {
    /// The typed reply.
    type Output: Serialize + DeserializeOwned + Send;
    /// What the check needs to know about the scene.
    type Ctx: ?Sized + Sync;
    /// The JSON Schema sent as structured-output constraint.
    fn schema(&self) -> &StructuredSchema;
    /// The compiled validator of that schema.
    fn validator(&self) -> &jsonschema::Validator;
    /// Findings of the static check (errors reject the reply; pointers into the JSON).
    fn check(&self, output: &Self::Output, ctx: &Self::Ctx) -> Vec<Finding>;
}

/// The outcome of [`run_task`]: the accepted output (or none) and every call.
#[derive(Debug, Clone)]
pub struct Validated<T> {
    /// The accepted, checked output; `None` means: use the fallback.
    pub output: Option<T>,
    /// The calls, initial first.
    pub calls: Vec<CallRecord>,
    /// Notes on how the replies came about and were read, each naming its call: the
    /// backend's ([`crate::ChatReply::notes`], e.g. a recording that kept an earlier reply)
    /// and the pipeline's (JSON taken from a code block or from prose).
    pub notes: Vec<String>,
}

impl<T> Validated<T> {
    /// Whether the accepted output came from the repair round.
    pub fn repaired(&self) -> bool {
        self.output.is_some() && self.calls.len() > 1
    }

    /// The findings of the last rejected call (empty when none was rejected).
    pub fn last_findings(&self) -> Vec<Finding> {
        self.calls
            .iter()
            .rev()
            .find_map(|c| c.failure.as_ref())
            .map(|f| f.findings.clone())
            .unwrap_or_default()
    }

    /// Token usage summed over the calls.
    pub fn usage(&self) -> Usage {
        sum_usage(&self.calls)
    }

    /// Latency summed over the calls (ms).
    pub fn latency_ms(&self) -> u64 {
        self.calls.iter().map(|c| c.latency_ms).sum()
    }
}

fn sum_usage(calls: &[CallRecord]) -> Usage {
    calls.iter().fold(Usage::default(), |acc, c| Usage {
        prompt_tokens: acc.prompt_tokens.saturating_add(c.usage.prompt_tokens),
        completion_tokens: acc
            .completion_tokens
            .saturating_add(c.usage.completion_tokens),
    })
}

/// Where [`extract_json`] found the JSON text of a reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Extraction {
    /// The reply (trimmed) is JSON, starts like JSON (`{`, `[`) or is empty: it is judged
    /// whole.
    Whole,
    /// The body of the one markdown code block of the reply.
    Fence,
    /// The one JSON object in the prose of the reply.
    Prose,
}

/// The JSON text of a reply, a slice of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Extracted<'a> {
    /// Byte offset of [`Extracted::text`] in the reply.
    pub offset: usize,
    /// The JSON text.
    pub text: &'a str,
    /// How it was found.
    pub how: Extraction,
    /// Bytes of text (trimmed) before and after the JSON that were ignored, the code block's
    /// fence lines not counted.
    pub ignored: (usize, usize),
}

impl Extracted<'_> {
    /// A note for the call record when text around the JSON was ignored.
    pub fn note(&self) -> Option<String> {
        let (before, after) = self.ignored;
        if before == 0 && after == 0 {
            return None;
        }
        let from = match self.how {
            Extraction::Fence => "a markdown code block",
            _ => "the text around it",
        };
        Some(format!(
            "the JSON was taken from {from}; {before} byte(s) before and {after} byte(s) after it were ignored"
        ))
    }
}

/// Finds the one JSON value of a reply, or says why there is none to judge:
///
/// 1. a reply that (trimmed) is one JSON value, starts with `{` or `[`, or is empty, is the
///    JSON text as it is (truncated or broken JSON is not searched further);
/// 2. else a reply with exactly one markdown code block (a line opening with three
///    backticks, up to the closing line or the end) gives that block's body;
/// 3. else, in prose, the one balanced `{...}` span (outside JSON strings) that is valid
///    JSON; with none valid, the first span, or the text from an unclosed `{` (so the parse
///    error says what is wrong with it); with no `{` at all, the whole reply.
///
/// Several code blocks, or several valid JSON objects in prose, are an error: the reply is
/// ambiguous and the pipeline does not guess.
pub fn extract_json(raw: &str) -> Result<Extracted<'_>, String> {
    let at = |text: &str| text.as_ptr() as usize - raw.as_ptr() as usize;
    let trimmed = raw.trim();
    if trimmed.is_empty()
        || trimmed.starts_with('{')
        || trimmed.starts_with('[')
        || serde_json::from_str::<serde::de::IgnoredAny>(trimmed).is_ok()
    {
        return Ok(Extracted {
            offset: at(trimmed),
            text: trimmed,
            how: Extraction::Whole,
            ignored: (0, 0),
        });
    }
    let blocks = fenced_blocks(raw);
    match blocks.as_slice() {
        [] => {}
        [block] => {
            let text = raw[block.body.clone()].trim();
            return Ok(Extracted {
                offset: at(text),
                text,
                how: Extraction::Fence,
                ignored: (
                    raw[..block.outer.start].trim().len(),
                    raw[block.outer.end..].trim().len(),
                ),
            });
        }
        more => {
            return Err(format!(
                "the reply holds {} markdown code blocks; answer with exactly one JSON object",
                more.len()
            ));
        }
    }
    let spans = object_spans(trimmed);
    let valid: Vec<&str> = spans
        .iter()
        .map(|&(a, b)| &trimmed[a..b])
        .filter(|t| serde_json::from_str::<serde::de::IgnoredAny>(t).is_ok())
        .collect();
    let text = match valid.as_slice() {
        [one] => one,
        [] => match (spans.first(), trimmed.find('{')) {
            (Some(&(a, b)), Some(open)) if a <= open => &trimmed[a..b],
            (_, Some(open)) => &trimmed[open..],
            (_, None) => trimmed,
        },
        more => {
            return Err(format!(
                "the reply holds {} JSON objects in its text; answer with exactly one",
                more.len()
            ));
        }
    };
    let offset = at(text);
    let ignored = (
        raw[..offset].trim().len(),
        raw[offset + text.len()..].trim().len(),
    );
    Ok(Extracted {
        offset,
        text,
        how: if ignored == (0, 0) {
            Extraction::Whole
        } else {
            Extraction::Prose
        },
        ignored,
    })
}

/// A markdown code block: its body, and its extent with the fence lines.
struct Fenced {
    body: std::ops::Range<usize>,
    outer: std::ops::Range<usize>,
}

/// The markdown code blocks of `raw`: after a line opening with three backticks, up to the
/// next such line (or the end).
fn fenced_blocks(raw: &str) -> Vec<Fenced> {
    let mut blocks = Vec::new();
    let mut open: Option<(usize, usize)> = None;
    let mut pos = 0;
    for line in raw.split_inclusive('\n') {
        let fence = line.trim_start().starts_with("```");
        match (fence, open) {
            (true, None) => open = Some((pos, pos + line.len())),
            (true, Some((outer, body))) => {
                blocks.push(Fenced {
                    body: body..pos,
                    outer: outer..pos + line.len(),
                });
                open = None;
            }
            _ => {}
        }
        pos += line.len();
    }
    if let Some((outer, body)) = open {
        blocks.push(Fenced {
            body: body..raw.len(),
            outer: outer..raw.len(),
        });
    }
    blocks
}

/// The top-level balanced `{...}` spans of `text` (byte ranges), braces inside JSON strings
/// not counted. Iterative: any nesting depth is fine.
fn object_spans(text: &str) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let (mut depth, mut start) = (0usize, 0usize);
    let (mut in_string, mut escaped) = (false, false);
    for (i, b) in text.bytes().enumerate() {
        if depth > 0 && in_string {
            match (escaped, b) {
                (true, _) => escaped = false,
                (false, b'\\') => escaped = true,
                (false, b'"') => in_string = false,
                _ => {}
            }
            continue;
        }
        match b {
            b'{' => {
                if depth == 0 {
                    start = i;
                }
                depth += 1;
            }
            b'}' if depth > 0 => {
                depth -= 1;
                if depth == 0 {
                    spans.push((start, i + 1));
                }
            }
            b'"' if depth > 0 => in_string = true,
            _ => {}
        }
    }
    spans
}

fn span_at(raw: &str, offset: usize, len: usize) -> FindingSpan {
    let (line, column) = line_column(raw, offset);
    FindingSpan {
        offset,
        len,
        line,
        column,
    }
}

/// Runs one reply through parse, schema, typed and check; findings carry spans into `raw`.
pub fn validate_reply<T: Task>(
    task: &T,
    raw: &str,
    ctx: &T::Ctx,
) -> Result<(T::Output, Vec<Finding>), StageFailure> {
    validate(task, raw, ctx).1
}

/// A [`Stage::Parse`] failure with one `E002` finding.
fn parse_failure(name: &str, message: String, help: &str) -> StageFailure {
    StageFailure {
        stage: Stage::Parse,
        message: message.clone(),
        findings: vec![Finding::error("E002", name, "", message, help)],
    }
}

/// What [`validate_reply`] returns: the accepted output and its warnings, or the failure.
type Verdict<O> = Result<(O, Vec<Finding>), StageFailure>;

/// [`validate_reply`], plus the note on how the JSON was found (see [`Extracted::note`]).
fn validate<T: Task>(task: &T, raw: &str, ctx: &T::Ctx) -> (Option<String>, Verdict<T::Output>) {
    if raw.len() > MAX_REPLY_BYTES {
        return (
            None,
            Err(parse_failure(
                "too-large",
                format!(
                    "the reply is {} bytes, more than the {MAX_REPLY_BYTES}-byte limit; it was not parsed",
                    raw.len()
                ),
                "answer with one short JSON object and nothing else",
            )),
        );
    }
    let extracted = match extract_json(raw) {
        Ok(e) => e,
        Err(why) => {
            return (
                None,
                Err(parse_failure(
                    "ambiguous",
                    why,
                    "answer with exactly one JSON object and nothing else",
                )),
            );
        }
    };
    (extracted.note(), validate_json(task, raw, extracted, ctx))
}

fn validate_json<T: Task>(
    task: &T,
    raw: &str,
    extracted: Extracted<'_>,
    ctx: &T::Ctx,
) -> Result<(T::Output, Vec<Finding>), StageFailure> {
    let (offset, text) = (extracted.offset, extracted.text);
    let value: Value = serde_json::from_str(text).map_err(|e| {
        let at = if e.line() > 0 {
            let (line, col) = (e.line(), e.column());
            let mut off = 0;
            for (i, l) in text.split_inclusive('\n').enumerate() {
                if i + 1 == line {
                    off += col.saturating_sub(1).min(l.len());
                    break;
                }
                off += l.len();
            }
            Some(span_at(raw, offset + off.min(text.len()), 1))
        } else {
            None
        };
        let mut f = Finding::error(
            "E002",
            "json",
            "",
            format!("the reply is not valid JSON: {e}"),
            "answer with one complete JSON object and nothing else",
        );
        f.span = at;
        StageFailure {
            stage: Stage::Parse,
            message: format!("not valid JSON: {e}"),
            findings: vec![f],
        }
    })?;
    let spans = point_schedule_dsl::json::locate(text);
    let locate =
        |pointer: &str| span_for(&spans, pointer).map(|s| span_at(raw, offset + s.offset, s.len));
    if let Some((pointer, key)) = duplicate_key(text) {
        let message = format!(
            "key `{key}` appears more than once in one object (at {pointer:?}); which one counts would be a guess"
        );
        let mut f = Finding::error(
            "E002",
            "duplicate-key",
            pointer.clone(),
            message.clone(),
            "give every key once per object",
        );
        f.span = locate(&pointer);
        return Err(StageFailure {
            stage: Stage::Parse,
            message,
            findings: vec![f],
        });
    }
    let violations: Vec<Finding> = task
        .validator()
        .iter_errors(&value)
        .take(MAX_SCHEMA_FINDINGS)
        .map(|e| {
            let pointer = e.instance_path().as_str().to_string();
            let mut f = Finding::error(
                "E002",
                "schema",
                pointer.clone(),
                e.to_string(),
                format!(
                    "the reply must match the JSON Schema `{}`",
                    task.schema().name
                ),
            );
            f.span = locate(&pointer);
            f
        })
        .collect();
    if !violations.is_empty() {
        return Err(StageFailure {
            stage: Stage::Schema,
            message: format!(
                "{} JSON Schema violation(s), first at {:?}: {}",
                violations.len(),
                violations[0].pointer,
                violations[0].message
            ),
            findings: violations,
        });
    }
    let output: T::Output = serde_path_to_error::deserialize(&value).map_err(|e| {
        let pointer = pointer_of(e.path());
        let message = e.inner().to_string();
        let mut f = Finding::error(
            "E002",
            "json",
            pointer.clone(),
            message.clone(),
            "fix the value's type",
        );
        f.span = locate(&pointer);
        StageFailure {
            stage: Stage::Typed,
            message: format!("wrong shape at {pointer:?}: {message}"),
            findings: vec![f],
        }
    })?;
    let mut findings = task.check(&output, ctx);
    for f in &mut findings {
        if f.span.is_none() {
            f.span = locate(&f.pointer);
        }
    }
    let errors = findings.iter().filter(|f| f.is_error()).count();
    if errors > 0 {
        let first = findings.iter().find(|f| f.is_error()).expect("errors > 0");
        return Err(StageFailure {
            stage: Stage::Check,
            message: format!(
                "{errors} checker error(s), first {} at {:?}: {}",
                first.code, first.pointer, first.message
            ),
            findings,
        });
    }
    Ok((output, findings))
}

/// The pointer and key of the first key that appears twice in one object of `text` (valid
/// JSON: serde_json keeps the last of duplicate keys silently, so they are looked for here).
fn duplicate_key(text: &str) -> Option<(String, String)> {
    let mut found = None;
    let mut de = serde_json::Deserializer::from_str(text);
    // The text parsed as a `Value` already; an error here cannot happen, and would only mean
    // no duplicate was found.
    let _ = serde::de::DeserializeSeed::deserialize(
        KeyWalk {
            pointer: String::new(),
            found: &mut found,
        },
        &mut de,
    );
    found
}

/// Walks a JSON document, remembering the first duplicate key (see [`duplicate_key`]).
struct KeyWalk<'a> {
    pointer: String,
    found: &'a mut Option<(String, String)>,
}

impl<'de> serde::de::DeserializeSeed<'de> for KeyWalk<'_> {
    type Value = ();

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for KeyWalk<'_> {
    type Value = ();

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E>(self, _: bool) -> Result<(), E> {
        Ok(())
    }

    fn visit_i64<E>(self, _: i64) -> Result<(), E> {
        Ok(())
    }

    fn visit_u64<E>(self, _: u64) -> Result<(), E> {
        Ok(())
    }

    fn visit_f64<E>(self, _: f64) -> Result<(), E> {
        Ok(())
    }

    fn visit_str<E>(self, _: &str) -> Result<(), E> {
        Ok(())
    }

    fn visit_unit<E>(self) -> Result<(), E> {
        Ok(())
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let found = self.found;
        let mut i = 0usize;
        while seq
            .next_element_seed(KeyWalk {
                pointer: format!("{}/{i}", self.pointer),
                found: &mut *found,
            })?
            .is_some()
        {
            i += 1;
        }
        Ok(())
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let found = self.found;
        let mut seen = std::collections::HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            let here = format!(
                "{}/{}",
                self.pointer,
                point_schedule_dsl::json::escape(&key)
            );
            if found.is_none() && !seen.insert(key.clone()) {
                *found = Some((here.clone(), key));
            }
            map.next_value_seed(KeyWalk {
                pointer: here,
                found: &mut *found,
            })?;
        }
        Ok(())
    }
}

fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("/{index}")),
            Segment::Map { key } => {
                out.push('/');
                out.push_str(&point_schedule_dsl::json::escape(key));
            }
            Segment::Enum { .. } | Segment::Unknown => {}
        }
    }
    out
}

fn truncation_failure(max_tokens: u32) -> StageFailure {
    StageFailure {
        stage: Stage::Truncated,
        message: format!("reply truncated at max_tokens = {max_tokens}"),
        findings: vec![Finding::error(
            "E002",
            "truncated",
            "",
            format!("the reply was cut off at max_tokens = {max_tokens}"),
            "answer with a shorter, complete JSON object",
        )],
    }
}

fn transport_failure(e: &LlmError) -> StageFailure {
    StageFailure {
        stage: Stage::Transport,
        message: e.to_string(),
        findings: Vec::new(),
    }
}

/// Sends `messages` for `task`, validates the reply, and on failure sends exactly one repair
/// message. Never fails: every problem ends up in the returned calls.
pub async fn run_task<T: Task>(
    backend: &dyn LlmBackend,
    task: &T,
    ctx: &T::Ctx,
    messages: Vec<ChatMessage>,
    prompts: &PromptBuilder,
    options: &RequestOptions,
) -> Validated<T::Output> {
    let info = backend.describe();
    let mut calls = Vec::new();
    let mut notes = Vec::new();
    let mut conversation = messages;
    for kind in [CallKind::Initial, CallKind::Repair] {
        let mut request = ChatRequest::new(conversation.clone())
            .with_max_tokens(options.max_tokens)
            .with_temperature(options.temperature);
        request.seed = options.seed;
        request.schema = Some(task.schema().clone());
        let user_message = conversation
            .last()
            .map(|m| m.content.clone())
            .unwrap_or_default();
        let mut call = CallRecord {
            kind,
            request_key: cache_key(&info, &request),
            user_message,
            reply: None,
            finish_reason: None,
            usage: Usage::default(),
            latency_ms: 0,
            http_attempts: 0,
            structured: None,
            from_cache: false,
            failure: None,
            warnings: Vec::new(),
        };
        let started = std::time::Instant::now();
        let raw = match backend.chat(&request).await {
            Ok(reply) => {
                call.reply = Some(reply.text.clone());
                call.finish_reason = Some(reply.finish_reason);
                call.usage = reply.usage;
                call.latency_ms = reply.latency_ms;
                call.http_attempts = reply.attempts;
                call.structured = Some(reply.structured);
                call.from_cache = reply.from_cache;
                notes.extend(reply.notes.iter().map(|n| format!("{kind} call: {n}")));
                reply.text
            }
            Err(e) => {
                // No reply accounting: the latency is measured here.
                call.latency_ms = started.elapsed().as_millis().try_into().unwrap_or(u64::MAX);
                let failure = match e {
                    // The model said something, cut off: worth one repair. The tokens were
                    // spent all the same.
                    LlmError::Truncated {
                        max_tokens,
                        partial,
                        usage,
                    } => {
                        call.reply = Some(partial);
                        call.finish_reason = Some("length".into());
                        call.usage = usage;
                        truncation_failure(max_tokens)
                    }
                    // The model said nothing: no repair.
                    e => {
                        call.failure = Some(transport_failure(&e));
                        calls.push(call);
                        break;
                    }
                };
                let partial = call.reply.clone().unwrap_or_default();
                let json = findings_json(&failure.findings);
                call.failure = Some(failure);
                calls.push(call);
                conversation = prompts.repair(&conversation, echoed(&partial).as_ref(), &json);
                continue;
            }
        };
        let (note, validated) = validate(task, &raw, ctx);
        notes.extend(note.map(|n| format!("{kind} call: {n}")));
        match validated {
            Ok((output, warnings)) => {
                call.warnings = warnings;
                calls.push(call);
                return Validated {
                    output: Some(output),
                    calls,
                    notes,
                };
            }
            Err(failure) => {
                let json = findings_json(&failure.findings);
                call.failure = Some(failure);
                calls.push(call);
                conversation = prompts.repair(&conversation, echoed(&raw).as_ref(), &json);
            }
        }
    }
    Validated {
        output: None,
        calls,
        notes,
    }
}

/// A rejected reply as repeated in the repair round: whole up to
/// [`MAX_ECHOED_REPLY_BYTES`], else its start and a marker saying how much was left out.
fn echoed(reply: &str) -> std::borrow::Cow<'_, str> {
    if reply.len() <= MAX_ECHOED_REPLY_BYTES {
        return reply.into();
    }
    let mut end = MAX_ECHOED_REPLY_BYTES;
    while !reply.is_char_boundary(end) {
        end -= 1;
    }
    format!(
        "{}\n[... {} more bytes of this reply not repeated]",
        &reply[..end],
        reply.len() - end
    )
    .into()
}

/// The findings as the compact JSON array of the repair message.
pub fn findings_json(findings: &[Finding]) -> String {
    serde_json::to_string(findings).expect("findings always serialize")
}

/// Builds a validator for a schema this crate generated itself.
pub(crate) fn compile_validator(schema: &Value) -> jsonschema::Validator {
    jsonschema::validator_for(schema).expect("the crate's own JSON Schemas are valid")
}

/// The schedule interpretation task: the DSL's strict JSON Schema, the typed [`Schedule`]
/// AST and the DSL checker.
pub struct ScheduleTask {
    schema: StructuredSchema,
    validator: jsonschema::Validator,
}

static SCHEDULE_TASK: LazyLock<ScheduleTask> = LazyLock::new(|| {
    let schema = schedule_schema();
    let validator = compile_validator(&schema.schema);
    ScheduleTask { schema, validator }
});

impl ScheduleTask {
    /// The shared instance (the validator is compiled once).
    pub fn get() -> &'static ScheduleTask {
        &SCHEDULE_TASK
    }
}

impl Task for ScheduleTask {
    type Output = Schedule;
    type Ctx = Context;

    fn schema(&self) -> &StructuredSchema {
        &self.schema
    }

    fn validator(&self) -> &jsonschema::Validator {
        &self.validator
    }

    fn check(&self, output: &Schedule, ctx: &Context) -> Vec<Finding> {
        check(output, ctx)
            .iter()
            .map(Finding::from_diagnostic)
            .collect()
    }
}
