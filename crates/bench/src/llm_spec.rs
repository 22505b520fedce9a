//! Which interpreter backend (`--llm`) an LLM-based method uses, how that
//! name is parsed and shown, and the backends of one invocation.
//!
//! | `--llm` | backend |
//! |---|---|
//! | `oracle` | the labelled behaviours, compiled: the interpretation upper bound (offline) |
//! | `rules` | the keyword/pattern classifier baseline, not an LLM (offline) |
//! | `local` | llama.cpp's `llama-server` with SmolLM2-135M, spawned once per invocation on loopback (`scripts/install-llama.sh`; `POINT_LLAMA_SERVER`, `POINT_LOCAL_MODEL`) |
//! | `http(s)://HOST/v1` | any OpenAI-compatible `/v1/chat/completions` endpoint; needs `--model NAME` |
//! | `record:FILE@TARGET` | answers from `TARGET` (`local` or a URL) and appends every exchange to the JSONL cache `FILE` |
//! | `replay:FILE[@TARGET]` | answers from the cache `FILE` only; a request it does not hold is a cache miss (a fallback run whose diagnostics say so) |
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

use crate::dataset::Pair;
use point_llm_client::oracle::Label;
use point_llm_client::paradigms::{
    BehaviourChoice, LlmParadigms, OracleParadigms, Paradigm, ParadigmRecord,
    PlannerConfig as ClientPlannerConfig, RewardTerms, RulesParadigms,
};
use point_llm_client::pipeline::{
    CallRecord, Finding, InterpretationRecord, Interpreter, LlmInterpreter, OracleInterpreter,
    RequestOptions, RulesInterpreter, Stage,
};
use point_llm_client::{
    BackendInfo, CacheEntry, LlmBackend, LlmError, LocalBackend, LocalConfig, OpenAiBackend,
    OpenAiConfig, Recording, Replay,
};
use point_schedule_dsl::{Behaviour, Context};
use point_sim::SceneGraph;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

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
            "unsupported --llm backend `{s}`; expected oracle, rules, local, an http(s):// base URL, record:FILE@TARGET or replay:FILE[@TARGET] (TARGET: local or a URL)"
        ))
    }

    /// Parses a comma-separated list.
    pub fn parse_list(list: &str) -> Result<Vec<LlmSpec>, String> {
        list.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(LlmSpec::parse)
            .collect()
    }

    /// Whether this is a language model (not `oracle` or `rules`).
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
        }
    }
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
                    // The interpretation prompt is ~3k tokens; on two busy
                    // cores one call can take minutes.
                    request_timeout: Duration::from_secs(600),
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

impl Backends {
    /// Sets up the backends for `specs`; `model` is the `--model` name
    /// (required by URL backends, and choosing among the recordings of a
    /// `replay:FILE` that holds several). Offline specs need nothing.
    pub fn new(specs: &[LlmSpec], model: Option<&str>) -> Result<Self, BackendError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("point-llm")
            .enable_all()
            .build()
            .map_err(BackendError::Runtime)?;
        let llms = runtime.block_on(async {
            let mut builder = Builder {
                model,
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
        let schedule = point_llm_client::pipeline::fallback_schedule(ctx);
        InterpretationRecord {
            instruction: instruction.to_string(),
            method: "llm".into(),
            backend: None,
            prompt_version: None,
            with_context,
            scene_text: None,
            calls: vec![],
            behaviours: schedule.behaviours.clone(),
            schedule,
            diagnostics: vec![self.finding()],
            fallback: true,
            repaired: false,
            usage: Default::default(),
            latency_ms: 0,
            notes: vec![],
        }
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

    async fn select_behavior(
        &self,
        scene: &SceneGraph,
        history: &[Behaviour],
        instruction: Option<&str>,
    ) -> ParadigmRecord<BehaviourChoice> {
        explain(self.0.select_behavior(scene, history, instruction).await)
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
        ParadigmRecord {
            method: "llm".into(),
            backend: None,
            prompt_version: None,
            with_context: true,
            scene_text: None,
            calls: vec![],
            output,
            diagnostics: vec![self.finding()],
            fallback: true,
            repaired: false,
            usage: Default::default(),
            latency_ms: 0,
            notes: vec![],
        }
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

    async fn select_behavior(
        &self,
        _scene: &SceneGraph,
        _history: &[Behaviour],
        _instruction: Option<&str>,
    ) -> ParadigmRecord<BehaviourChoice> {
        self.record(BehaviourChoice {
            behavior: Behaviour::KeepLane,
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
            ("http://", "no host"),
        ] {
            let e = LlmSpec::parse(s).unwrap_err();
            assert!(e.contains(why), "{s}: {e}");
        }
    }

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
    fn offline_specs_need_no_backend_and_have_no_model() {
        let b = Backends::new(&[LlmSpec::Oracle, LlmSpec::Rules], None).unwrap();
        assert_eq!(b.model(&LlmSpec::Oracle), "-");
        assert!(b.backend(&LlmSpec::Rules).is_none());
    }
}
