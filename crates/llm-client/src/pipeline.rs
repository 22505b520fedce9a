//! The validation pipeline every model reply goes through, the repair round, the run record,
//! and the [`Interpreter`] abstraction the bench uses.
//!
//! Every reply is untrusted until the checker accepts it:
//!
//! ```text
//! raw text ─► JSON parse ─► JSON Schema validation ─► typed AST ─► static check in context
//! ```
//!
//! - **Parse** ([`Stage::Parse`]): the reply must be one JSON value. A single surrounding
//!   markdown code fence is tolerated (and the raw text is kept as it came).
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
//! An [`InterpretationRecord`] keeps the raw reply of every call, every stage failure with its
//! findings, token usage and latency per call, so a user sees exactly what the model said.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, LazyLock};

use point_schedule_dsl::diagnostic::{Diagnostic, Severity, line_column, span_for};
use point_schedule_dsl::{Behaviour, Context, Schedule, check, compile};
use point_sim::scene_graph::SceneGraph;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::oracle::{Label, RoadContext, label_schedule};
use crate::prompt::{PromptBuilder, PromptVersion, schedule_schema};
use crate::rules::interpret_in_context;
use crate::scene_text::{describe_context, describe_scene};
use crate::{
    BackendInfo, ChatMessage, ChatRequest, LlmBackend, LlmError, StructuredMode, StructuredSchema,
    Usage, cache_key,
};

/// Most schema violations reported for one reply.
const MAX_SCHEMA_FINDINGS: usize = 20;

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
    /// Token usage of the call (zero when the server's accounting was lost with the reply:
    /// transport failures and truncated replies).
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

/// The JSON text of a reply: trimmed, and without one surrounding markdown code fence.
/// Returns the byte offset of the JSON text in `raw` and the text.
pub fn json_text(raw: &str) -> (usize, &str) {
    let start = raw.len() - raw.trim_start().len();
    let trimmed = raw.trim();
    if let Some(after) = trimmed.strip_prefix("```")
        && let Some(body_start) = after.find('\n')
    {
        let body = &after[body_start + 1..];
        if let Some(end) = body.trim_end().strip_suffix("```") {
            let offset = start + 3 + body_start + 1;
            let inner = end.trim_end();
            let lead = inner.len() - inner.trim_start().len();
            return (offset + lead, inner.trim_start());
        }
    }
    (start, trimmed)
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
    let (offset, text) = json_text(raw);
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
                reply.text
            }
            Err(e) => {
                // No reply accounting: the latency is measured here, usage is unknown (0).
                call.latency_ms = started.elapsed().as_millis().try_into().unwrap_or(u64::MAX);
                let failure = match e {
                    // The model said something, cut off: worth one repair.
                    LlmError::Truncated {
                        max_tokens,
                        partial,
                    } => {
                        call.reply = Some(partial);
                        call.finish_reason = Some("length".into());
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
                conversation = prompts.repair(&conversation, &partial, &json);
                continue;
            }
        };
        match validate_reply(task, &raw, ctx) {
            Ok((output, warnings)) => {
                call.warnings = warnings;
                calls.push(call);
                return Validated {
                    output: Some(output),
                    calls,
                };
            }
            Err(failure) => {
                let json = findings_json(&failure.findings);
                call.failure = Some(failure);
                calls.push(call);
                conversation = prompts.repair(&conversation, &raw, &json);
            }
        }
    }
    Validated {
        output: None,
        calls,
    }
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

/// What happened to one instruction: the schedule that runs, and how it came about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InterpretationRecord {
    /// The passenger's words.
    pub instruction: String,
    /// `"llm"`, `"rules"` or `"oracle"`.
    pub method: String,
    /// The backend that answered, for LLM interpreters.
    pub backend: Option<BackendInfo>,
    /// Prompt template version, for LLM interpreters.
    pub prompt_version: Option<String>,
    /// Whether the scene description was given (`false` = "w.o. Context" ablation).
    pub with_context: bool,
    /// The scene description the interpreter was shown (`None` without context).
    pub scene_text: Option<String>,
    /// Every model call, initial first (empty for offline interpreters).
    pub calls: Vec<CallRecord>,
    /// The behaviour sequence of the schedule that runs.
    pub behaviours: Vec<Behaviour>,
    /// The schedule that runs: the accepted one, or lane keeping after a fallback.
    pub schedule: Schedule,
    /// Findings: the warnings of an accepted schedule, or the last rejection's findings
    /// after a fallback.
    pub diagnostics: Vec<Finding>,
    /// Whether every attempt failed and lane keeping runs instead.
    pub fallback: bool,
    /// Whether the schedule was accepted in the repair round.
    pub repaired: bool,
    /// Token usage summed over the calls.
    pub usage: Usage,
    /// Latency summed over the calls (ms); the bench models it in simulation time.
    pub latency_ms: u64,
    /// Free-form notes of offline interpreters (dropped steps, missing label, ...).
    pub notes: Vec<String>,
}

/// The fallback schedule: lane keeping, compiled for `ctx`.
pub fn fallback_schedule(ctx: &Context) -> Schedule {
    compile(&[Behaviour::KeepLane], ctx)
}

/// The scene text shown to an interpreter: the full description from the scene graph, or
/// what the context knows (lanes, speeds, points of interest) when there is none.
pub fn scene_description(scene: Option<&SceneGraph>, ctx: &Context) -> String {
    match scene {
        Some(scene) => describe_scene(scene),
        None => describe_context(ctx),
    }
}

/// Turns instructions into checked schedules. The bench drives every method through this
/// trait: LLM-backed ([`LlmInterpreter`]), [`RulesInterpreter`] and [`OracleInterpreter`].
#[async_trait::async_trait]
pub trait Interpreter: Send + Sync {
    /// Short method name: `"llm"`, `"rules"`, `"oracle"`.
    fn method(&self) -> &str;

    /// Interprets `instruction` in the scene. `scene` is the scene graph of the first tick
    /// when there is one; without it (e.g. `point-bench interpret`) the description comes
    /// from what `ctx` knows. `ctx` is the DSL check context. `with_context = false` is the
    /// "w.o. Context" ablation. Never fails: problems are in the record, and the schedule is
    /// then lane keeping with `fallback = true`.
    async fn interpret(
        &self,
        instruction: &str,
        scene: Option<&SceneGraph>,
        ctx: &Context,
        with_context: bool,
    ) -> InterpretationRecord;
}

/// The LLM interpreter: prompt, one call, validation, at most one repair, fallback.
pub struct LlmInterpreter {
    backend: Arc<dyn LlmBackend>,
    prompts: PromptBuilder,
    options: RequestOptions,
}

impl LlmInterpreter {
    /// An interpreter on `backend` with the default prompts and [`RequestOptions`].
    pub fn new(backend: Arc<dyn LlmBackend>) -> Self {
        Self {
            backend,
            prompts: PromptBuilder::new(PromptVersion::default()),
            options: RequestOptions::default(),
        }
    }

    /// Replaces the prompt builder.
    pub fn with_prompts(mut self, prompts: PromptBuilder) -> Self {
        self.prompts = prompts;
        self
    }

    /// Replaces the request options.
    pub fn with_options(mut self, options: RequestOptions) -> Self {
        self.options = options;
        self
    }

    /// The backend.
    pub fn backend(&self) -> &Arc<dyn LlmBackend> {
        &self.backend
    }
}

#[async_trait::async_trait]
impl Interpreter for LlmInterpreter {
    fn method(&self) -> &str {
        "llm"
    }

    async fn interpret(
        &self,
        instruction: &str,
        scene: Option<&SceneGraph>,
        ctx: &Context,
        with_context: bool,
    ) -> InterpretationRecord {
        let scene_text = with_context.then(|| scene_description(scene, ctx));
        let messages = self
            .prompts
            .interpretation(instruction, scene_text.as_deref());
        let validated = run_task(
            self.backend.as_ref(),
            ScheduleTask::get(),
            ctx,
            messages,
            &self.prompts,
            &self.options,
        )
        .await;
        let repaired = validated.repaired();
        let usage = validated.usage();
        let latency_ms = validated.latency_ms();
        let (schedule, diagnostics, fallback) = match validated.output {
            Some(schedule) => {
                let warnings = validated
                    .calls
                    .last()
                    .map(|c| c.warnings.clone())
                    .unwrap_or_default();
                (schedule, warnings, false)
            }
            None => (fallback_schedule(ctx), validated.last_findings(), true),
        };
        InterpretationRecord {
            instruction: instruction.to_string(),
            method: self.method().into(),
            backend: Some(self.backend.describe()),
            prompt_version: Some(self.prompts.version().name().into()),
            with_context,
            scene_text,
            calls: validated.calls,
            behaviours: schedule.behaviours.clone(),
            schedule,
            diagnostics,
            fallback,
            repaired,
            usage,
            latency_ms,
            notes: Vec::new(),
        }
    }
}

/// A record for an offline interpreter's schedule: checked like an LLM's, fallback on errors.
fn offline_record(
    method: &str,
    instruction: &str,
    scene_text: Option<String>,
    with_context: bool,
    schedule: Schedule,
    ctx: &Context,
    mut notes: Vec<String>,
) -> InterpretationRecord {
    let findings: Vec<Finding> = check(&schedule, ctx)
        .iter()
        .map(Finding::from_diagnostic)
        .collect();
    let fallback = findings.iter().any(Finding::is_error);
    let schedule = if fallback {
        notes.push("the compiled schedule failed the checker; lane keeping runs".into());
        fallback_schedule(ctx)
    } else {
        schedule
    };
    InterpretationRecord {
        instruction: instruction.to_string(),
        method: method.into(),
        backend: None,
        prompt_version: None,
        with_context,
        scene_text,
        calls: Vec::new(),
        behaviours: schedule.behaviours.clone(),
        schedule,
        diagnostics: findings,
        fallback,
        repaired: false,
        usage: Usage::default(),
        latency_ms: 0,
        notes,
    }
}

/// The road facts an offline interpreter works with: the context's, else the scene's, else
/// the benchmark's sample road (3 lanes, ego in lane 1), noted in the record.
fn road_of(scene: Option<&SceneGraph>, ctx: &Context, notes: &mut Vec<String>) -> RoadContext {
    if let Some(road) = RoadContext::of(ctx) {
        return road;
    }
    if let Some(scene) = scene
        && let Some(ego_lane) = scene.lane_index()
    {
        return RoadContext {
            lane_count: scene.lane_count,
            ego_lane,
        };
    }
    notes.push("no lane facts known: assumed 3 lanes with the ego in lane 1".into());
    RoadContext {
        lane_count: 3,
        ego_lane: 1,
    }
}

/// The `rules` baseline as an interpreter: keyword classifier ([`crate::rules`]), label rule,
/// DSL compiler with the classifier's parameters, checker. Not an LLM.
#[derive(Debug, Clone, Copy, Default)]
pub struct RulesInterpreter;

#[async_trait::async_trait]
impl Interpreter for RulesInterpreter {
    fn method(&self) -> &str {
        "rules"
    }

    async fn interpret(
        &self,
        instruction: &str,
        scene: Option<&SceneGraph>,
        ctx: &Context,
        with_context: bool,
    ) -> InterpretationRecord {
        let mut notes = Vec::new();
        let road = road_of(scene, ctx, &mut notes);
        // Without context the classifier sees no scene (truck sides, ego speed).
        let outcome = interpret_in_context(instruction, road, scene.filter(|_| with_context));
        notes.extend(outcome.dropped.iter().map(|d| format!("dropped {d}")));
        notes.push(format!(
            "intents: {}",
            outcome
                .intents
                .iter()
                .map(|i| i.name())
                .collect::<Vec<_>>()
                .join(", ")
        ));
        let label = Label {
            intents: outcome.intents.clone(),
            target_speed_mps: outcome.classification.target_speed_mps,
            poi: outcome.classification.poi.clone(),
        };
        let mut road_ctx = ctx.clone();
        road_ctx.lane_count = Some(road.lane_count);
        road_ctx.ego_lane = Some(road.ego_lane);
        let schedule = match label_schedule(&label, &road_ctx) {
            Ok((_, schedule)) => schedule,
            Err(e) => {
                notes.push(format!("label rule: {e}"));
                fallback_schedule(ctx)
            }
        };
        let scene_text = with_context.then(|| scene_description(scene, ctx));
        offline_record(
            self.method(),
            instruction,
            scene_text,
            with_context,
            schedule,
            ctx,
            notes,
        )
    }
}

/// The `oracle`: the labelled behaviour sequence compiled into a schedule, the upper bound of
/// interpretation. It needs the labels: they are looked up by instruction text.
#[derive(Debug, Clone, Default)]
pub struct OracleInterpreter {
    labels: HashMap<String, Label>,
}

/// Why the labels of an [`OracleInterpreter`] could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LabelsError {
    /// The file could not be read.
    #[error("cannot read labels {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A line is not a labelled instruction.
    #[error("{}:{line}: {why}", path.display())]
    BadLine {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong, with the JSON path.
        why: String,
    },
}

#[derive(Deserialize)]
struct LabelLine {
    text: String,
    intents: Vec<crate::oracle::Intent>,
    #[serde(default)]
    params: LabelParams,
}

#[derive(Deserialize, Default)]
struct LabelParams {
    #[serde(default)]
    target_speed_mps: Option<f64>,
    #[serde(default)]
    poi: Option<String>,
}

impl OracleInterpreter {
    /// An oracle knowing these (instruction text, label) pairs.
    pub fn from_labels(labels: impl IntoIterator<Item = (String, Label)>) -> Self {
        Self {
            labels: labels.into_iter().collect(),
        }
    }

    /// Loads the labels of a POINT instructions file (`data/point/instructions.jsonl`:
    /// `text`, `intents`, `params`).
    pub fn load(path: &Path) -> Result<Self, LabelsError> {
        let text = std::fs::read_to_string(path).map_err(|source| LabelsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut labels = HashMap::new();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let parsed: LabelLine =
                serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(line))
                    .map_err(|e| LabelsError::BadLine {
                        path: path.to_path_buf(),
                        line: i + 1,
                        why: e.to_string(),
                    })?;
            labels.insert(
                parsed.text,
                Label {
                    intents: parsed.intents,
                    target_speed_mps: parsed.params.target_speed_mps,
                    poi: parsed.params.poi,
                },
            );
        }
        Ok(Self { labels })
    }

    /// Number of labelled instructions.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// Whether no labels are known.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// The record for a known label (no lookup): what the bench uses when it has the pair's
    /// label at hand.
    pub fn interpret_label(
        label: &Label,
        instruction: &str,
        scene: Option<&SceneGraph>,
        ctx: &Context,
    ) -> InterpretationRecord {
        let mut notes = Vec::new();
        let road = road_of(scene, ctx, &mut notes);
        let mut road_ctx = ctx.clone();
        road_ctx.lane_count = Some(road.lane_count);
        road_ctx.ego_lane = Some(road.ego_lane);
        match label_schedule(label, &road_ctx) {
            Ok((_, schedule)) => {
                offline_record("oracle", instruction, None, true, schedule, ctx, notes)
            }
            Err(e) => {
                notes.push(format!("label not allowed here: {e}"));
                let mut record = offline_record(
                    "oracle",
                    instruction,
                    None,
                    true,
                    fallback_schedule(ctx),
                    ctx,
                    notes,
                );
                record.fallback = true;
                record
            }
        }
    }
}

#[async_trait::async_trait]
impl Interpreter for OracleInterpreter {
    fn method(&self) -> &str {
        "oracle"
    }

    async fn interpret(
        &self,
        instruction: &str,
        scene: Option<&SceneGraph>,
        ctx: &Context,
        with_context: bool,
    ) -> InterpretationRecord {
        let mut record = match self.labels.get(instruction) {
            Some(label) => Self::interpret_label(label, instruction, scene, ctx),
            None => {
                let mut record = offline_record(
                    "oracle",
                    instruction,
                    None,
                    with_context,
                    fallback_schedule(ctx),
                    ctx,
                    vec!["no label for this instruction".into()],
                );
                record.fallback = true;
                record
            }
        };
        record.with_context = with_context;
        record
    }
}

/// One line of a `point-bench interpret` input file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterpretInput {
    /// Caller's id, copied to the output.
    pub id: String,
    /// The passenger's words.
    pub instruction: String,
    /// The road: lane count and ego lane (from the right).
    pub context: RoadContext,
}

/// One line of a `point-bench interpret` output file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InterpretOutput {
    /// The input's id.
    pub id: String,
    /// The behaviour sequence of the schedule that runs.
    pub behaviors: Vec<Behaviour>,
    /// The schedule that runs.
    pub schedule: Schedule,
    /// Warnings of an accepted schedule, or the findings that caused the fallback.
    pub diagnostics: Vec<Finding>,
    /// Whether lane keeping runs because no schedule was accepted.
    pub fallback: bool,
}

impl InterpretOutput {
    /// The output line of `record` under `id`.
    pub fn from_record(id: impl Into<String>, record: &InterpretationRecord) -> Self {
        Self {
            id: id.into(),
            behaviors: record.behaviours.clone(),
            schedule: record.schedule.clone(),
            diagnostics: record.diagnostics.clone(),
            fallback: record.fallback,
        }
    }
}

/// Options of [`interpret_file_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct InterpretOptions {
    /// Instructions interpreted at once (output order is the input order regardless).
    pub concurrency: usize,
    /// Send the scene description (`false` = "w.o. Context" ablation).
    pub with_context: bool,
    /// Also write every full [`InterpretationRecord`] to this JSONL file.
    pub records: Option<PathBuf>,
}

impl Default for InterpretOptions {
    /// Four at once, with context, no record file.
    fn default() -> Self {
        Self {
            concurrency: 4,
            with_context: true,
            records: None,
        }
    }
}

/// Totals of an [`interpret_file`] run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct InterpretSummary {
    /// Instructions interpreted.
    pub total: usize,
    /// Accepted on the first reply.
    pub accepted_first: usize,
    /// Accepted in the repair round.
    pub repaired: usize,
    /// Fell back to lane keeping.
    pub fallback: usize,
    /// Model calls made.
    pub calls: usize,
    /// Token usage over all calls.
    pub usage: Usage,
    /// Latency summed over all calls (ms).
    pub latency_ms: u64,
}

/// Why an [`interpret_file`] run could not be done.
#[derive(Debug, thiserror::Error)]
pub enum InterpretFileError {
    /// Reading the input or writing an output failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An input line is malformed.
    #[error("{}:{line}: {why}", path.display())]
    BadLine {
        /// The input file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong, with the JSON path where known.
        why: String,
    },
}

/// [`interpret_file_with`] with the default [`InterpretOptions`].
pub async fn interpret_file(
    interpreter: &dyn Interpreter,
    input: &Path,
    out: &Path,
) -> Result<InterpretSummary, InterpretFileError> {
    interpret_file_with(interpreter, input, out, &InterpretOptions::default()).await
}

/// Reads `{"id","instruction","context":{"lane_count","ego_lane"}}` lines from `input`,
/// interprets each in a scene-graph-free context (lane count and ego lane only) and writes
/// `{"id","behaviors","schedule","diagnostics","fallback"}` lines to `out`, in input order.
/// The whole input is validated before the first instruction is interpreted; each output
/// line is written and flushed as soon as it (and every line before it) is done.
pub async fn interpret_file_with(
    interpreter: &dyn Interpreter,
    input: &Path,
    out: &Path,
    options: &InterpretOptions,
) -> Result<InterpretSummary, InterpretFileError> {
    use futures_util::stream::{self, StreamExt};
    use std::io::Write;
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| InterpretFileError::Io { path, source }
    };
    let text = std::fs::read_to_string(input).map_err(io(input))?;
    let mut lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |why: String| InterpretFileError::BadLine {
            path: input.to_path_buf(),
            line: i + 1,
            why,
        };
        let parsed: InterpretInput =
            serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(line))
                .map_err(|e| bad(e.to_string()))?;
        let road = parsed.context;
        if road.ego_lane >= road.lane_count {
            return Err(bad(format!(
                "context.ego_lane {} is not a lane of a {}-lane road (lanes count from 0 = rightmost)",
                road.ego_lane, road.lane_count
            )));
        }
        lines.push(parsed);
    }
    // Outputs are written (and flushed) line by line as they complete, in input order, so an
    // interrupted run keeps every prediction already made.
    let create = |path: &Path| {
        std::fs::File::create(path)
            .map(std::io::BufWriter::new)
            .map_err(io(path))
    };
    let mut predictions = create(out)?;
    let mut full = match &options.records {
        Some(path) => Some((path.as_path(), create(path)?)),
        None => None,
    };
    let mut results = stream::iter(lines.iter())
        .map(|line| async move {
            let ctx = Context {
                lane_count: Some(line.context.lane_count),
                ego_lane: Some(line.context.ego_lane),
                ..Context::default()
            };
            let record = interpreter
                .interpret(&line.instruction, None, &ctx, options.with_context)
                .await;
            (line.id.clone(), record)
        })
        .buffered(options.concurrency.max(1));
    let mut summary = InterpretSummary::default();
    while let Some((id, record)) = results.next().await {
        summary.total += 1;
        summary.calls += record.calls.len();
        summary.usage.prompt_tokens += record.usage.prompt_tokens;
        summary.usage.completion_tokens += record.usage.completion_tokens;
        summary.latency_ms += record.latency_ms;
        if record.fallback {
            summary.fallback += 1;
        } else if record.repaired {
            summary.repaired += 1;
        } else {
            summary.accepted_first += 1;
        }
        let output = InterpretOutput::from_record(id, &record);
        let line = serde_json::to_string(&output).expect("outputs serialize");
        writeln!(predictions, "{line}")
            .and_then(|()| predictions.flush())
            .map_err(io(out))?;
        if let Some((path, file)) = full.as_mut() {
            let line = serde_json::to_string(&record).expect("records serialize");
            writeln!(file, "{line}")
                .and_then(|()| file.flush())
                .map_err(io(path))?;
        }
    }
    Ok(summary)
}
