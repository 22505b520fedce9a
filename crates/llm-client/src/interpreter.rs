//! The [`Interpreter`] abstraction the bench uses, the record of one
//! interpretation ([`InterpretationRecord`]: every raw reply, stage failure,
//! token count and latency, so a user sees exactly what the model said),
//! and the three interpreters: [`LlmInterpreter`] (a model through the
//! validation [`crate::pipeline`]), [`RulesInterpreter`] (the keyword
//! baseline) and [`OracleInterpreter`] (labels compiled, the upper bound).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use point_schedule_dsl::{Behaviour, Context, Schedule, check, compile};
use point_sim::scene_graph::SceneGraph;
use serde::{Deserialize, Serialize};

use crate::oracle::{Label, RoadContext, label_schedule};
use crate::pipeline::{CallRecord, Finding, RequestOptions, ScheduleTask, run_task};
use crate::prompt::{PromptBuilder, PromptVersion};
use crate::rules::interpret_in_context;
use crate::scene_text::{describe_context, describe_scene};
use crate::{BackendInfo, LlmBackend, Usage};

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
    /// Free-form notes: of offline interpreters (dropped steps, missing label, ...), and of
    /// the LLM pipeline on how its replies came about and were read (a recording that kept an
    /// earlier reply, JSON taken from prose; see [`crate::pipeline::Validated::notes`]).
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
        let notes = validated.notes.clone();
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
            notes,
        }
    }
}

impl InterpretationRecord {
    /// The record of an interpreter that could not answer at all (no
    /// backend, no label): lane keeping by [`fallback_schedule`], no calls,
    /// and `why` as its one diagnostic.
    pub fn unanswered(
        method: &str,
        instruction: &str,
        ctx: &Context,
        with_context: bool,
        why: Finding,
    ) -> Self {
        let schedule = fallback_schedule(ctx);
        InterpretationRecord {
            instruction: instruction.to_string(),
            method: method.into(),
            backend: None,
            prompt_version: None,
            with_context,
            scene_text: None,
            calls: vec![],
            behaviours: schedule.behaviours.clone(),
            schedule,
            diagnostics: vec![why],
            fallback: true,
            repaired: false,
            usage: Default::default(),
            latency_ms: 0,
            notes: vec![],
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
