//! The backends of one invocation: one per `--llm` spec, built once, with
//! the tokio runtime the rayon workers `block_on`; each run gets its
//! [`Interpreter`] or [`Paradigm`] here. Their fallbacks always say why
//! ([`Explained`]), and a pair's label reaches only the oracle, sealed
//! ([`SealedLabel`]).
//!
//! HTTP backends (URLs, `local`, and the targets of `record:`) limit each
//! request, from connecting to the last body byte, to the request timeout:
//! [`DEFAULT_REQUEST_TIMEOUT`] (120 s) for URLs and
//! [`DEFAULT_LOCAL_REQUEST_TIMEOUT`] (600 s) for the local server on two
//! busy cores, or what `--request-timeout` says for both
//! ([`BackendOptions`], `RunConfig::request_timeout`). A failed request is retried
//! by the client's default [`point_llm_client::RetryPolicy`] (4 tries, waits
//! capped at 30 s), so one call ends within 4 timeouts plus 90 s of waits
//! at most; the repair round is not sent after a transport failure.

use crate::dataset::Pair;
use crate::llm_spec::{API_KEY_ENV, LlmSpec, LlmTarget};
use point_llm_client::interpreter::{
    InterpretationRecord, Interpreter, LlmInterpreter, OracleInterpreter, RulesInterpreter,
};
use point_llm_client::oracle::Label;
use point_llm_client::paradigms::{
    BehaviourChoice, LlmParadigms, OracleParadigms, Paradigm, ParadigmRecord,
    PlannerConfig as ClientPlannerConfig, RewardTerms, RulesParadigms,
};
use point_llm_client::pipeline::{CallRecord, Finding, RequestOptions, Stage};
use point_llm_client::{
    BackendInfo, CacheEntry, FixedReply, LlmBackend, LlmError, LocalBackend, LocalConfig,
    OpenAiBackend, OpenAiConfig, Recording, Replay,
};
use point_schedule_dsl::{Behaviour, Context};
use point_sim::SceneGraph;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

/// The request timeout of URL backends when none is given: a few thousand
/// tokens from a slow hosted model fit in it.
pub const DEFAULT_REQUEST_TIMEOUT: Duration = Duration::from_secs(120);

/// The request timeout of the `local` llama-server when none is given: the
/// interpretation prompt is ~3k tokens, and on two busy cores one call can
/// take minutes.
pub const DEFAULT_LOCAL_REQUEST_TIMEOUT: Duration = Duration::from_secs(600);

/// The longest request timeout accepted (a day).
pub const MAX_REQUEST_TIMEOUT: Duration = Duration::from_secs(86_400);

/// Parses a `--request-timeout` value: seconds, above 0 and at most
/// [`MAX_REQUEST_TIMEOUT`] (fractions allowed, e.g. `0.5`).
pub fn parse_request_timeout(s: &str) -> Result<Duration, String> {
    let secs: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number of seconds"))?;
    if !(secs > 0.0 && secs <= MAX_REQUEST_TIMEOUT.as_secs_f64()) {
        return Err(format!(
            "{s} s is out of range: the timeout must be above 0 and at most {} s",
            MAX_REQUEST_TIMEOUT.as_secs()
        ));
    }
    Duration::try_from_secs_f64(secs).map_err(|e| format!("{s} s: {e}"))
}

/// How the backends of an invocation are built.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BackendOptions {
    /// The limit on one HTTP request (URLs and `local`); `None`:
    /// [`DEFAULT_REQUEST_TIMEOUT`] for URLs and
    /// [`DEFAULT_LOCAL_REQUEST_TIMEOUT`] for `local`.
    pub request_timeout: Option<Duration>,
}

/// Why the interpreter backends of an invocation could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// The async runtime for backend calls could not start.
    #[error("cannot start the async runtime for LLM calls: {0}")]
    Runtime(#[source] std::io::Error),
    /// A URL backend without a model name.
    #[error("--llm {spec}: an OpenAI-compatible endpoint needs --model NAME")]
    ModelRequired {
        /// The backend as given.
        spec: String,
    },
    /// The file of a `reply:FILE` backend cannot be read.
    #[error("--llm {spec}: cannot read the reply file {path}: {source}")]
    ReplyUnreadable {
        /// The backend as given.
        spec: String,
        /// The reply file.
        path: String,
        /// Why it cannot be read.
        #[source]
        source: std::io::Error,
    },
    /// The replay cache does not exist.
    #[error(
        "--llm {spec}: replay cache {path} does not exist (make it first with record:{path}@TARGET)"
    )]
    ReplayMissing {
        /// The backend as given.
        spec: String,
        /// The cache file.
        path: String,
    },
    /// The replay cache holds no recording to tell whose answers it replays.
    #[error(
        "--llm {spec}: replay cache {path} holds no recording{}; name the recorded backend: replay:{path}@TARGET (with --model for a URL)",
        model.as_ref().map(|m| format!(" of model `{m}`")).unwrap_or_default()
    )]
    ReplayEmpty {
        /// The backend as given.
        spec: String,
        /// The cache file.
        path: String,
        /// The `--model` filter, if any.
        model: Option<String>,
    },
    /// The replay cache holds recordings of several backends.
    #[error("--llm {spec}: replay cache {path} holds recordings of several backends ({}); choose one with --model or replay:{path}@TARGET", found.join(", "))]
    ReplayAmbiguous {
        /// The backend as given.
        spec: String,
        /// The cache file.
        path: String,
        /// `model at endpoint` of each.
        found: Vec<String>,
    },
    /// The backend itself could not be built or started (bad URL, unset
    /// key variable, local server not installed or not starting, unreadable
    /// or corrupt cache, ...).
    #[error("--llm {spec}: {source}")]
    Backend {
        /// The backend as given.
        spec: String,
        /// What failed.
        #[source]
        source: LlmError,
    },
}

/// The interpreter backends of one invocation, built once and shared
/// (read-only) by every run: one [`LlmBackend`] per LLM [`LlmSpec`] (the
/// local llama-server is started once and shared by `local`, `record:…@local`
/// and `replay:…@local`; a URL backend once per URL and model), and a
/// multi-thread tokio runtime that drives the async [`Interpreter`] and
/// [`Paradigm`] calls.
///
/// Rayon workers call [`Backends::block_on`] concurrently: each blocks its
/// own thread while the runtime's two worker threads drive the HTTP I/O, so
/// several runs can wait on an HTTP backend at once (the backend bounds its
/// own concurrency). Nothing sleeps in simulation time: LLM latency is
/// modelled separately ([`crate::latency`]).
pub struct Backends {
    // Declared before the runtime: backends (and the local server) drop first.
    llms: BTreeMap<LlmSpec, Arc<dyn LlmBackend>>,
    runtime: tokio::runtime::Runtime,
    max_tokens: Option<u32>,
}

impl fmt::Debug for Backends {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Backends")
            .field("llms", &self.llms.keys().collect::<Vec<_>>())
            .finish_non_exhaustive()
    }
}

/// Builds backends, sharing the local server and URL clients.
struct Builder<'a> {
    model: Option<&'a str>,
    options: BackendOptions,
    local: Option<Arc<dyn LlmBackend>>,
    urls: BTreeMap<String, Arc<dyn LlmBackend>>,
}

impl Builder<'_> {
    async fn target(
        &mut self,
        spec: &LlmSpec,
        target: &LlmTarget,
    ) -> Result<Arc<dyn LlmBackend>, BackendError> {
        let backend_err = |source| BackendError::Backend {
            spec: spec.to_string(),
            source,
        };
        match target {
            LlmTarget::Local => {
                if let Some(b) = &self.local {
                    return Ok(b.clone());
                }
                let config = LocalConfig {
                    request_timeout: self
                        .options
                        .request_timeout
                        .unwrap_or(DEFAULT_LOCAL_REQUEST_TIMEOUT),
                    ..LocalConfig::from_env()
                };
                let b: Arc<dyn LlmBackend> =
                    Arc::new(LocalBackend::start(config).await.map_err(backend_err)?);
                self.local = Some(b.clone());
                Ok(b)
            }
            LlmTarget::Url(url) => {
                let model = self.model.ok_or_else(|| BackendError::ModelRequired {
                    spec: spec.to_string(),
                })?;
                if let Some(b) = self.urls.get(url) {
                    return Ok(b.clone());
                }
                let config = OpenAiConfig {
                    api_key_env: std::env::var_os(API_KEY_ENV).map(|_| API_KEY_ENV.to_string()),
                    request_timeout: self
                        .options
                        .request_timeout
                        .unwrap_or(DEFAULT_REQUEST_TIMEOUT),
                    ..OpenAiConfig::new(url.clone(), model)
                };
                let b: Arc<dyn LlmBackend> =
                    Arc::new(OpenAiBackend::new(config).map_err(backend_err)?);
                self.urls.insert(url.clone(), b.clone());
                Ok(b)
            }
        }
    }

    /// Whose recordings a `replay:` of `file` answers as.
    fn replayed(
        &self,
        spec: &LlmSpec,
        file: &str,
        target: Option<&LlmTarget>,
    ) -> Result<BackendInfo, BackendError> {
        match target {
            Some(LlmTarget::Local) => {
                let model = LocalConfig::from_env()
                    .model
                    .file_name()
                    .map_or_else(|| "model".into(), |n| n.to_string_lossy().into_owned());
                Ok(BackendInfo {
                    kind: "local".into(),
                    endpoint: "llama-server".into(),
                    model,
                })
            }
            Some(LlmTarget::Url(url)) => Ok(BackendInfo {
                kind: "openai".into(),
                endpoint: url.clone(),
                model: self
                    .model
                    .ok_or_else(|| BackendError::ModelRequired {
                        spec: spec.to_string(),
                    })?
                    .to_string(),
            }),
            None => {
                let text =
                    std::fs::read_to_string(file).map_err(|source| BackendError::Backend {
                        spec: spec.to_string(),
                        source: LlmError::Io {
                            path: file.into(),
                            source,
                        },
                    })?;
                let mut found: BTreeSet<(String, String)> = BTreeSet::new();
                for (i, line) in text.lines().enumerate() {
                    if line.trim().is_empty() {
                        continue;
                    }
                    let entry: CacheEntry =
                        serde_json::from_str(line).map_err(|e| BackendError::Backend {
                            spec: spec.to_string(),
                            source: LlmError::CacheCorrupt {
                                path: file.into(),
                                line: i + 1,
                                why: e.to_string(),
                            },
                        })?;
                    if self.model.is_none_or(|m| m == entry.backend.model) {
                        found.insert((entry.backend.endpoint, entry.backend.model));
                    }
                }
                let mut found = found.into_iter();
                match (found.next(), found.next()) {
                    (Some((endpoint, model)), None) => Ok(BackendInfo {
                        kind: "replay".into(),
                        endpoint,
                        model,
                    }),
                    (None, _) => Err(BackendError::ReplayEmpty {
                        spec: spec.to_string(),
                        path: file.to_string(),
                        model: self.model.map(str::to_string),
                    }),
                    (Some(a), Some(b)) => Err(BackendError::ReplayAmbiguous {
                        spec: spec.to_string(),
                        path: file.to_string(),
                        found: [a, b]
                            .into_iter()
                            .chain(found)
                            .map(|(e, m)| format!("`{m}` at {e}"))
                            .collect(),
                    }),
                }
            }
        }
    }

    async fn build(&mut self, spec: &LlmSpec) -> Result<Arc<dyn LlmBackend>, BackendError> {
        match spec {
            LlmSpec::Oracle | LlmSpec::Rules => unreachable!("offline specs have no backend"),
            LlmSpec::Local => self.target(spec, &LlmTarget::Local).await,
            LlmSpec::Url(url) => self.target(spec, &LlmTarget::Url(url.clone())).await,
            LlmSpec::Record { file, target } => {
                let inner = self.target(spec, target).await?;
                let rec = Recording::new(inner, file.as_str()).map_err(|source| {
                    BackendError::Backend {
                        spec: spec.to_string(),
                        source,
                    }
                })?;
                Ok(Arc::new(rec))
            }
            LlmSpec::Reply { file } => {
                let reply = FixedReply::from_file(file).map_err(|e| match e {
                    LlmError::Io { source, .. } => BackendError::ReplyUnreadable {
                        spec: spec.to_string(),
                        path: file.clone(),
                        source,
                    },
                    source => BackendError::Backend {
                        spec: spec.to_string(),
                        source,
                    },
                })?;
                Ok(Arc::new(dsl_as_json(file, reply)))
            }
            LlmSpec::Replay { file, target } => {
                if !Path::new(file).is_file() {
                    return Err(BackendError::ReplayMissing {
                        spec: spec.to_string(),
                        path: file.clone(),
                    });
                }
                let info = self.replayed(spec, file, target.as_ref())?;
                let replay =
                    Replay::open(file.as_str(), info).map_err(|source| BackendError::Backend {
                        spec: spec.to_string(),
                        source,
                    })?;
                Ok(Arc::new(replay))
            }
        }
    }
}

/// A `reply:FILE.dsl` in the DSL's text syntax answers with the schedule's
/// JSON wire form (what a model is asked for), noted in every reply; any
/// other file, or a `.dsl` that does not parse, answers verbatim.
fn dsl_as_json(file: &str, reply: FixedReply) -> FixedReply {
    if !file.ends_with(".dsl") {
        return reply;
    }
    match point_schedule_dsl::syntax::parse(reply.text()) {
        Ok((schedule, _)) => {
            let json = point_schedule_dsl::json::to_json_pretty(&schedule);
            let mut converted = FixedReply::new(json, file).with_note(format!(
                "{file}: the text syntax was converted to the JSON wire format at set-up"
            ));
            for note in reply.notes() {
                converted = converted.with_note(note.clone());
            }
            converted
        }
        Err(e) => reply.with_note(format!(
            "{file}: not the DSL text syntax ({}); sent as it is",
            e.message
        )),
    }
}

impl Backends {
    /// Sets up the backends for `specs`; `model` is the `--model` name
    /// (required by URL backends, and choosing among the recordings of a
    /// `replay:FILE` that holds several). Offline specs need nothing. The
    /// request timeouts are the defaults; see [`Backends::with_options`].
    pub fn new(specs: &[LlmSpec], model: Option<&str>) -> Result<Self, BackendError> {
        Self::with_options(specs, model, BackendOptions::default())
    }

    /// [`Backends::new`] with explicit [`BackendOptions`].
    pub fn with_options(
        specs: &[LlmSpec],
        model: Option<&str>,
        options: BackendOptions,
    ) -> Result<Self, BackendError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("point-llm")
            .enable_all()
            .build()
            .map_err(BackendError::Runtime)?;
        let llms = runtime.block_on(async {
            let mut builder = Builder {
                model,
                options,
                local: None,
                urls: BTreeMap::new(),
            };
            let mut llms = BTreeMap::new();
            for spec in specs.iter().filter(|s| s.is_llm()) {
                if !llms.contains_key(spec) {
                    let backend = builder.build(spec).await?;
                    llms.insert(spec.clone(), backend);
                }
            }
            Ok::<_, BackendError>(llms)
        })?;
        Ok(Self {
            llms,
            runtime,
            max_tokens: None,
        })
    }

    /// Caps each LLM reply at `max_tokens` (default: the client's
    /// [`RequestOptions`] default for schedules, its paradigm default for
    /// the other paradigms).
    pub fn with_max_tokens(mut self, max_tokens: Option<u32>) -> Self {
        self.max_tokens = max_tokens;
        self
    }

    fn options(&self, default: RequestOptions) -> RequestOptions {
        RequestOptions {
            max_tokens: self.max_tokens.unwrap_or(default.max_tokens),
            ..default
        }
    }

    /// Runs a future (a backend call) to completion, blocking the calling
    /// thread; safe to call from several threads at once (not from inside
    /// an async context).
    pub fn block_on<F: std::future::Future>(&self, fut: F) -> F::Output {
        self.runtime.block_on(fut)
    }

    /// The LLM backend of `spec`, for LLM specs set up by [`Backends::new`].
    pub fn backend(&self, spec: &LlmSpec) -> Option<&Arc<dyn LlmBackend>> {
        self.llms.get(spec)
    }

    /// The model name for the record's `model` column: the backend's model
    /// for LLM specs, `-` for the offline ones.
    pub fn model(&self, spec: &LlmSpec) -> String {
        self.llms
            .get(spec)
            .map_or_else(|| "-".to_string(), |b| b.describe().model)
    }

    /// The schedule interpreter `spec` stands for, for one pair: the oracle
    /// opens the pair's sealed label, every other backend ignores it.
    pub fn interpreter(
        &self,
        spec: &LlmSpec,
        instruction: &str,
        label: &SealedLabel,
    ) -> Box<dyn Interpreter> {
        match spec {
            LlmSpec::Oracle => Box::new(OracleInterpreter::from_labels([(
                instruction.to_string(),
                label.0.clone(),
            )])),
            LlmSpec::Rules => Box::new(RulesInterpreter),
            _ => self.llm_interpreter(spec),
        }
    }

    /// The LLM interpreter of an LLM `spec`, with transport failures (a
    /// replay cache miss, an unreachable server) turned into diagnostics; a
    /// spec that was not set up falls back with a diagnostic saying so.
    pub fn llm_interpreter(&self, spec: &LlmSpec) -> Box<dyn Interpreter> {
        match self.llms.get(spec) {
            Some(b) => Box::new(Explained(
                LlmInterpreter::new(b.clone())
                    .with_options(self.options(RequestOptions::default())),
            )),
            None => Box::new(NotSetUp(spec.to_string())),
        }
    }

    /// The Mode I / Mode II / reward-term paradigms `spec` stands for, for
    /// one pair (the oracle opens its sealed label). LLM paradigms carry a diagnostic after transport failures (as
    /// [`Backends::llm_interpreter`]); a spec that was not set up falls back
    /// on every call with a diagnostic saying so.
    pub fn paradigm(&self, spec: &LlmSpec, label: &SealedLabel) -> Box<dyn Paradigm> {
        match spec {
            LlmSpec::Oracle => Box::new(OracleParadigms::new(label.0.clone())),
            LlmSpec::Rules => Box::new(RulesParadigms),
            _ => match self.llms.get(spec) {
                Some(b) => {
                    let paradigms = LlmParadigms::new(b.clone());
                    let options = self.options(paradigms.options());
                    Box::new(Explained(paradigms.with_options(options)))
                }
                None => Box::new(NotSetUp(spec.to_string())),
            },
        }
    }
}

/// The finding that explains a call that got no answer.
fn transport_finding(message: &str) -> Finding {
    let miss = message.contains("has no entry for key");
    Finding::error(
        "T001",
        if miss { "cache-miss" } else { "transport" },
        "",
        message,
        if miss {
            "this request was never recorded: run once with record:FILE@TARGET to add it"
        } else {
            "the backend gave no answer; lane keeping runs"
        },
    )
}

/// One finding per call that failed at the transport stage.
fn transport_findings(calls: &[CallRecord]) -> Vec<Finding> {
    calls
        .iter()
        .filter_map(|c| c.failure.as_ref())
        .filter(|f| f.stage == Stage::Transport)
        .map(|f| transport_finding(&f.message))
        .collect()
}

/// An interpreter (or LLM paradigm set) whose fallbacks always say why:
/// when a fallback record has no diagnostics, the transport failures of its
/// calls (a replay cache miss, an unreachable server) and the offline
/// interpreters' notes (e.g. the oracle's "no label for this instruction")
/// become error findings; the LLM client keeps those only in the calls and
/// notes.
pub struct Explained<T>(pub T);

#[async_trait::async_trait]
impl<I: Interpreter> Interpreter for Explained<I> {
    fn method(&self) -> &str {
        self.0.method()
    }

    async fn interpret(
        &self,
        instruction: &str,
        scene: Option<&SceneGraph>,
        ctx: &Context,
        with_context: bool,
    ) -> InterpretationRecord {
        let mut record = self
            .0
            .interpret(instruction, scene, ctx, with_context)
            .await;
        if record.fallback && record.diagnostics.is_empty() {
            record.diagnostics = transport_findings(&record.calls);
            if record.diagnostics.is_empty() {
                record.diagnostics = record
                    .notes
                    .iter()
                    .map(|n| {
                        Finding::error(
                            "T002",
                            "interpreter-note",
                            "",
                            n.as_str(),
                            "lane keeping runs instead",
                        )
                    })
                    .collect();
            }
        }
        record
    }
}

/// The interpreter of a spec that has no backend: lane keeping, explained.
struct NotSetUp(String);

#[async_trait::async_trait]
impl Interpreter for NotSetUp {
    fn method(&self) -> &str {
        "llm"
    }

    async fn interpret(
        &self,
        instruction: &str,
        _scene: Option<&SceneGraph>,
        ctx: &Context,
        with_context: bool,
    ) -> InterpretationRecord {
        InterpretationRecord::unanswered("llm", instruction, ctx, with_context, self.finding())
    }
}

/// Adds transport diagnostics to a fallback paradigm record.
fn explain<T>(mut record: ParadigmRecord<T>) -> ParadigmRecord<T> {
    if record.fallback && record.diagnostics.is_empty() {
        record.diagnostics = transport_findings(&record.calls);
    }
    record
}

#[async_trait::async_trait]
impl Paradigm for Explained<LlmParadigms> {
    fn method(&self) -> &str {
        self.0.method()
    }

    async fn select_behaviour(
        &self,
        scene: &SceneGraph,
        history: &[Behaviour],
        instruction: Option<&str>,
    ) -> ParadigmRecord<BehaviourChoice> {
        explain(self.0.select_behaviour(scene, history, instruction).await)
    }

    async fn configure(
        &self,
        instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<ClientPlannerConfig> {
        explain(self.0.configure(instruction, scene).await)
    }

    async fn reward_terms(
        &self,
        instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<RewardTerms> {
        explain(self.0.reward_terms(instruction, scene).await)
    }
}

impl NotSetUp {
    fn record<T>(&self, output: T) -> ParadigmRecord<T> {
        ParadigmRecord::unanswered("llm", output, self.finding())
    }

    fn finding(&self) -> Finding {
        transport_finding(&format!(
            "backend `{}` was not set up for this invocation",
            self.0
        ))
    }
}

#[async_trait::async_trait]
impl Paradigm for NotSetUp {
    fn method(&self) -> &str {
        "llm"
    }

    async fn select_behaviour(
        &self,
        _scene: &SceneGraph,
        _history: &[Behaviour],
        _instruction: Option<&str>,
    ) -> ParadigmRecord<BehaviourChoice> {
        self.record(BehaviourChoice {
            behaviour: Behaviour::KeepLane,
            rationale: "fallback".into(),
        })
    }

    async fn configure(
        &self,
        _instruction: &str,
        _scene: &SceneGraph,
    ) -> ParadigmRecord<ClientPlannerConfig> {
        self.record(ClientPlannerConfig::default())
    }

    async fn reward_terms(
        &self,
        _instruction: &str,
        _scene: &SceneGraph,
    ) -> ParadigmRecord<RewardTerms> {
        self.record(RewardTerms::default())
    }
}

/// A pair's label, sealed: a method's driver holds it only to hand it to
/// [`Backends::interpreter`] and [`Backends::paradigm`], where the oracle
/// backend opens it. Its field is private to this module, so no method can
/// read the label it is being scored against.
#[derive(Debug, Clone)]
pub struct SealedLabel(Label);

impl SealedLabel {
    /// Seals `pair`'s label (the runner does this; methods only get the
    /// [`crate::dataset::PairView`]).
    pub fn of(pair: &Pair) -> SealedLabel {
        SealedLabel(Label {
            intents: pair.intents.clone(),
            target_speed_mps: pair.params.target_speed_mps,
            poi: pair.params.poi.clone(),
        })
    }

    /// A label stated by whoever runs the method, not taken from a pair:
    /// the intents an external simulator's user gives the oracle backend
    /// (`Driver(intents=...)`).
    pub fn stated(
        intents: Vec<point_schedule_dsl::intent::Intent>,
        target_speed_mps: Option<f64>,
        poi: Option<String>,
    ) -> SealedLabel {
        SealedLabel(Label {
            intents,
            target_speed_mps,
            poi,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setup_errors_are_typed_and_name_the_backend() {
        let e =
            Backends::new(&[LlmSpec::parse("http://127.0.0.1:9/v1").unwrap()], None).unwrap_err();
        assert!(matches!(e, BackendError::ModelRequired { .. }), "{e}");
        assert!(e.to_string().contains("--model NAME"), "{e}");

        let missing = std::env::temp_dir().join("point-no-such-cache.jsonl");
        let spec = LlmSpec::parse(&format!("replay:{}", missing.display())).unwrap();
        let e = Backends::new(&[spec], None).unwrap_err();
        assert!(matches!(e, BackendError::ReplayMissing { .. }), "{e}");
        assert!(e.to_string().contains("does not exist"), "{e}");

        let dir = std::env::temp_dir().join(format!("point-llm-spec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let empty = dir.join("empty.jsonl");
        std::fs::write(&empty, "").unwrap();
        let spec = LlmSpec::parse(&format!("replay:{}", empty.display())).unwrap();
        let e = Backends::new(&[spec], None).unwrap_err();
        assert!(matches!(e, BackendError::ReplayEmpty { .. }), "{e}");

        let bad = dir.join("bad.jsonl");
        std::fs::write(&bad, "{}\nnot json\n").unwrap();
        let spec = LlmSpec::parse(&format!("replay:{}", bad.display())).unwrap();
        let e = Backends::new(&[spec], None).unwrap_err();
        assert!(e.to_string().contains(":1:"), "{e}");

        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn reply_files_are_read_once_and_a_missing_one_is_named() {
        let missing = std::env::temp_dir().join("point-no-such-reply.json");
        let spec = LlmSpec::parse(&format!("reply:{}", missing.display())).unwrap();
        let e = Backends::new(std::slice::from_ref(&spec), None).unwrap_err();
        assert!(matches!(e, BackendError::ReplyUnreadable { .. }), "{e}");
        assert!(
            e.to_string().contains(&missing.display().to_string()),
            "{e}"
        );

        let dir = std::env::temp_dir().join(format!("point-reply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("reply.txt");
        // Not UTF-8: still a backend, the bytes go to the pipeline (lossily).
        std::fs::write(&file, b"not \xff json").unwrap();
        let spec = LlmSpec::parse(&format!("reply:{}", file.display())).unwrap();
        let b = Backends::new(std::slice::from_ref(&spec), None).unwrap();
        assert_eq!(b.model(&spec), "reply");
        std::fs::remove_file(&file).unwrap();
        // Read at set-up: the file is gone, the reply stays.
        let reply = b
            .block_on(
                b.backend(&spec)
                    .unwrap()
                    .chat(&point_llm_client::ChatRequest::new(vec![])),
            )
            .unwrap();
        assert_eq!(reply.text, "not \u{fffd} json");
        assert_eq!(reply.finish_reason, "stop");
        assert!(
            reply.notes[0].contains("not valid UTF-8"),
            "{:?}",
            reply.notes
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn request_timeouts_parse_as_bounded_seconds() {
        assert_eq!(parse_request_timeout("2"), Ok(Duration::from_secs(2)));
        assert_eq!(
            parse_request_timeout(" 0.25 "),
            Ok(Duration::from_millis(250))
        );
        assert_eq!(parse_request_timeout("86400"), Ok(MAX_REQUEST_TIMEOUT));
        for bad in ["0", "-1", "NaN", "inf", "1e300", "86401", "soon", ""] {
            assert!(parse_request_timeout(bad).is_err(), "{bad}");
        }
        assert_eq!(BackendOptions::default().request_timeout, None);
    }

    #[test]
    fn offline_specs_need_no_backend_and_have_no_model() {
        let b = Backends::new(&[LlmSpec::Oracle, LlmSpec::Rules], None).unwrap();
        assert_eq!(b.model(&LlmSpec::Oracle), "-");
        assert!(b.backend(&LlmSpec::Rules).is_none());
    }
}
