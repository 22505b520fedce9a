//! The other instruction-following paradigms the bench compares with schedules (Mode III).
//!
//! - **Mode II** (DiLu-style): [`Paradigm::select_behaviour`] picks one of the five behaviours
//!   once per decision period, from the scene, the behaviours completed so far and the
//!   instruction (if any). Reply: `{"behavior", "rationale"}` ([`BehaviourChoice`]).
//! - **Mode I**: [`Paradigm::configure`] sets planner parameters once at the start:
//!   target speed, time headway, target lane, stop (at a place). Reply: [`PlannerConfig`].
//! - **Diffusion-ES-style reward terms**: [`Paradigm::reward_terms`] returns modifications of
//!   the PDM-Closed scorer: a preferred lane, a speed cap, a vehicle to yield to, a place to
//!   stop at. Reply: [`RewardTerms`].
//!
//! Each has its own small strict JSON Schema and static check, and the LLM variant
//! ([`LlmParadigms`]) goes through the same backends, validation stages, single repair round,
//! fallback and recording as schedule interpretation ([`crate::pipeline::run_task`]). The
//! offline variants ([`RulesParadigms`], [`OracleParadigms`]) derive the same outputs from the
//! rules classifier or the label, expanded with the label rule.

use std::sync::{Arc, LazyLock};

use point_schedule_dsl::Behaviour;
use point_schedule_dsl::ast::VehicleSlot;
use point_sim::scene_graph::SceneGraph;
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::oracle::{Intent, Label, RoadContext, expand_intents};
use crate::pipeline::{
    CallRecord, Finding, RequestOptions, Task, Validated, compile_validator, run_task,
};
use crate::prompt::{PromptBuilder, PromptVersion};
use crate::rules::interpret_in_context;
use crate::scene_text::describe_scene;
use crate::{BackendInfo, LlmBackend, StructuredSchema, Usage};

/// Mode II reply: the behaviour to run next.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BehaviourChoice {
    /// One of the five behaviours. Its reply key is `behavior`, frozen
    /// with prompt version v2 (the Mode II prompt and schema the LLM sees,
    /// and so the record/replay cache keys).
    #[serde(rename = "behavior")]
    pub behaviour: Behaviour,
    /// Short reason.
    pub rationale: String,
}

/// Mode I reply: planner parameters for the whole drive. All `None`/`false` = plain lane
/// keeping at the speed limit (the fallback).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// Cruise speed (m/s); `None` keeps the limit.
    pub target_speed: Option<f64>,
    /// Time headway to the leader (s); `None` keeps the planner default.
    pub time_headway: Option<f64>,
    /// Lane to drive in, from the right; `None` stays in the current lane.
    pub target_lane: Option<u32>,
    /// Whether to come to a stop.
    pub stop: bool,
    /// Where to stop (point-of-interest name).
    pub stop_at: Option<String>,
    /// Short reason.
    pub rationale: String,
}

/// Diffusion-ES-style modifications of the PDM-Closed scorer. All `None` = the unmodified
/// scorer (the fallback).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardTerms {
    /// Trajectories ending in this lane (from the right) score higher.
    pub preferred_lane: Option<u32>,
    /// Trajectories faster than this (m/s) score lower.
    pub speed_cap: Option<f64>,
    /// A vehicle to let go first.
    pub yield_to: Option<VehicleSlot>,
    /// Stopping at this point of interest scores higher.
    pub stop_at: Option<String>,
    /// Short reason.
    pub rationale: String,
}

/// What the paradigm checks know about the scene.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SceneFacts {
    /// Lanes across the road.
    pub lane_count: Option<usize>,
    /// Ego lane from the right.
    pub ego_lane: Option<usize>,
    /// Speed limit (m/s).
    pub speed_limit: Option<f64>,
    /// Ego speed (m/s).
    pub ego_speed: Option<f64>,
    /// Names of known points of interest (`None` = unknown, names not checked).
    pub pois: Option<Vec<String>>,
    /// Vehicle slots occupied now (`None` = unknown).
    pub vehicles: Option<Vec<VehicleSlot>>,
}

impl SceneFacts {
    /// The facts of a scene graph.
    pub fn from_scene(scene: &SceneGraph) -> Self {
        let vehicles = VehicleSlot::ALL
            .into_iter()
            .filter(|slot| {
                let (lane, side) = slot.place();
                scene.vehicle(lane, side).is_some()
            })
            .collect();
        Self {
            lane_count: (scene.lane_count > 0).then_some(scene.lane_count),
            ego_lane: scene.lane_index(),
            speed_limit: (scene.speed_limit > 0.0).then_some(scene.speed_limit),
            ego_speed: Some(scene.ego.speed),
            pois: Some(scene.pois.iter().map(|p| p.name.clone()).collect()),
            vehicles: Some(vehicles),
        }
    }

    fn road(&self) -> Option<RoadContext> {
        Some(RoadContext {
            lane_count: self.lane_count?,
            ego_lane: self.ego_lane?,
        })
    }
}

fn err(code: &str, name: &str, pointer: &str, message: String, help: &str) -> Finding {
    Finding::error(code, name, pointer, message, help)
}

fn check_speed(value: Option<f64>, pointer: &str, facts: &SceneFacts, out: &mut Vec<Finding>) {
    let Some(v) = value else { return };
    if !v.is_finite() || v < 0.0 {
        out.push(err(
            "P202",
            "out-of-range",
            pointer,
            format!("speed {v} m/s is not a non-negative number"),
            "use a speed in m/s between 0 and the speed limit",
        ));
    } else if let Some(limit) = facts.speed_limit
        && v > limit + 1e-9
    {
        out.push(err(
            "P303",
            "speed-above-limit",
            pointer,
            format!("speed {v} m/s is above the speed limit {limit} m/s"),
            "stay within the speed limit",
        ));
    }
}

fn check_lane(lane: Option<u32>, pointer: &str, facts: &SceneFacts, out: &mut Vec<Finding>) {
    if let (Some(lane), Some(n)) = (lane, facts.lane_count)
        && lane as usize >= n
    {
        out.push(err(
            "P305",
            "lane-out-of-road",
            pointer,
            format!("lane {lane} does not exist on a road with {n} lanes (0 = rightmost)"),
            "use a lane index from 0 (rightmost) to lane count - 1",
        ));
    }
}

fn check_poi(poi: Option<&str>, pointer: &str, facts: &SceneFacts, out: &mut Vec<Finding>) {
    if let (Some(name), Some(known)) = (poi, &facts.pois)
        && !known.iter().any(|k| k == name)
    {
        out.push(err(
            "P304",
            "unknown-poi",
            pointer,
            format!("there is no point of interest named {name:?}"),
            &format!("use one of {known:?} or null"),
        ));
    }
}

fn strict_object(properties: serde_json::Value) -> serde_json::Value {
    let required: Vec<String> = properties
        .as_object()
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    json!({
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": false,
    })
}

fn behaviour_names() -> Vec<&'static str> {
    Behaviour::ALL.iter().map(|b| b.name()).collect()
}

/// A paradigm task: schema, validator and check of one reply type.
pub struct ParadigmTask<T> {
    schema: StructuredSchema,
    validator: jsonschema::Validator,
    check: fn(&T, &SceneFacts) -> Vec<Finding>,
}

impl<T> ParadigmTask<T> {
    fn new(
        name: &str,
        schema: serde_json::Value,
        check: fn(&T, &SceneFacts) -> Vec<Finding>,
    ) -> Self {
        let validator = compile_validator(&schema);
        Self {
            schema: StructuredSchema {
                name: name.into(),
                schema,
            },
            validator,
            check,
        }
    }
}

impl<T: Serialize + serde::de::DeserializeOwned + Send> Task for ParadigmTask<T> {
    type Output = T;
    type Ctx = SceneFacts;

    fn schema(&self) -> &StructuredSchema {
        &self.schema
    }

    fn validator(&self) -> &jsonschema::Validator {
        &self.validator
    }

    fn check(&self, output: &T, ctx: &SceneFacts) -> Vec<Finding> {
        (self.check)(output, ctx)
    }
}

fn check_choice(choice: &BehaviourChoice, facts: &SceneFacts) -> Vec<Finding> {
    let mut out = Vec::new();
    if let Some(road) = facts.road() {
        let off = match choice.behaviour {
            Behaviour::ChangeLeft => road.ego_lane + 1 >= road.lane_count,
            Behaviour::ChangeRight => road.ego_lane == 0,
            _ => false,
        };
        if off {
            out.push(err(
                "P301",
                "change-off-road",
                "/behavior",
                format!(
                    "{} from lane {} of {} leaves the road",
                    choice.behaviour.name(),
                    road.ego_lane,
                    road.lane_count
                ),
                "choose a behaviour that stays on the road",
            ));
        }
    }
    out
}

fn check_config(config: &PlannerConfig, facts: &SceneFacts) -> Vec<Finding> {
    let mut out = Vec::new();
    check_speed(config.target_speed, "/target_speed", facts, &mut out);
    if let Some(h) = config.time_headway
        && !(0.5..=5.0).contains(&h)
    {
        out.push(err(
            "P202",
            "out-of-range",
            "/time_headway",
            format!("time headway {h} s is outside 0.5 to 5 s"),
            "use a headway between 0.5 and 5 s, or null",
        ));
    }
    check_lane(config.target_lane, "/target_lane", facts, &mut out);
    check_poi(config.stop_at.as_deref(), "/stop_at", facts, &mut out);
    if config.stop_at.is_some() && !config.stop {
        out.push(err(
            "P202",
            "out-of-range",
            "/stop_at",
            "stop_at is set but stop is false".into(),
            "set stop to true, or stop_at to null",
        ));
    }
    out
}

fn check_reward(terms: &RewardTerms, facts: &SceneFacts) -> Vec<Finding> {
    let mut out = Vec::new();
    check_lane(terms.preferred_lane, "/preferred_lane", facts, &mut out);
    check_speed(terms.speed_cap, "/speed_cap", facts, &mut out);
    check_poi(terms.stop_at.as_deref(), "/stop_at", facts, &mut out);
    if let (Some(slot), Some(present)) = (terms.yield_to, &facts.vehicles)
        && !present.contains(&slot)
    {
        out.push(Finding {
            severity: "warning".into(),
            ..err(
                "P306",
                "no-such-vehicle",
                "/yield_to",
                format!("there is no {} vehicle now", slot.name()),
                "yield to a vehicle that is there, or null",
            )
        });
    }
    out
}

static MODE2: LazyLock<ParadigmTask<BehaviourChoice>> = LazyLock::new(|| {
    ParadigmTask::new(
        "behavior_choice",
        strict_object(json!({
            "behavior": {"type": "string", "enum": behaviour_names()},
            "rationale": {"type": "string"},
        })),
        check_choice,
    )
});

static MODE1: LazyLock<ParadigmTask<PlannerConfig>> = LazyLock::new(|| {
    ParadigmTask::new(
        "planner_config",
        strict_object(json!({
            "target_speed": {"type": ["number", "null"]},
            "time_headway": {"type": ["number", "null"]},
            "target_lane": {"type": ["integer", "null"]},
            "stop": {"type": "boolean"},
            "stop_at": {"type": ["string", "null"]},
            "rationale": {"type": "string"},
        })),
        check_config,
    )
});

static REWARD: LazyLock<ParadigmTask<RewardTerms>> = LazyLock::new(|| {
    let mut slots: Vec<serde_json::Value> =
        VehicleSlot::ALL.iter().map(|s| json!(s.name())).collect();
    slots.push(serde_json::Value::Null);
    ParadigmTask::new(
        "reward_terms",
        strict_object(json!({
            "preferred_lane": {"type": ["integer", "null"]},
            "speed_cap": {"type": ["number", "null"]},
            "yield_to": {"enum": slots},
            "stop_at": {"type": ["string", "null"]},
            "rationale": {"type": "string"},
        })),
        check_reward,
    )
});

/// The Mode II task (schema name `behavior_choice`).
pub fn mode2_task() -> &'static ParadigmTask<BehaviourChoice> {
    &MODE2
}

/// The Mode I task (schema name `planner_config`).
pub fn mode1_task() -> &'static ParadigmTask<PlannerConfig> {
    &MODE1
}

/// The reward-terms task (schema name `reward_terms`).
pub fn reward_task() -> &'static ParadigmTask<RewardTerms> {
    &REWARD
}

/// The result of one paradigm call, with the same accounting as an
/// [`crate::interpreter::InterpretationRecord`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParadigmRecord<T> {
    /// `"llm"`, `"rules"` or `"oracle"`.
    pub method: String,
    /// The backend, for LLM variants.
    pub backend: Option<BackendInfo>,
    /// Prompt version, for LLM variants.
    pub prompt_version: Option<String>,
    /// Whether the scene description was sent.
    pub with_context: bool,
    /// The scene text sent, if any.
    pub scene_text: Option<String>,
    /// Every model call (empty offline).
    pub calls: Vec<CallRecord>,
    /// The output in effect: the accepted reply or the fallback.
    pub output: T,
    /// Warnings of the accepted reply, or the last rejection's findings after a fallback.
    pub diagnostics: Vec<Finding>,
    /// Whether the fallback is in effect.
    pub fallback: bool,
    /// Whether the reply was accepted in the repair round.
    pub repaired: bool,
    /// Token usage summed over the calls.
    pub usage: Usage,
    /// Latency summed over the calls (ms).
    pub latency_ms: u64,
    /// Notes of offline variants.
    pub notes: Vec<String>,
}

impl<T> ParadigmRecord<T> {
    /// The record of a paradigm that could not answer at all: `output` (the
    /// caller's fallback), no calls, and `why` as its one diagnostic.
    pub fn unanswered(method: &str, output: T, why: Finding) -> Self {
        let mut record = Self::offline(method, output, Vec::new());
        record.fallback = true;
        record.diagnostics = vec![why];
        record
    }

    fn offline(method: &str, output: T, notes: Vec<String>) -> Self {
        Self {
            method: method.into(),
            backend: None,
            prompt_version: None,
            with_context: true,
            scene_text: None,
            calls: Vec::new(),
            output,
            diagnostics: Vec::new(),
            fallback: false,
            repaired: false,
            usage: Usage::default(),
            latency_ms: 0,
            notes,
        }
    }
}

/// The three paradigms, implemented by an LLM, by the rules baseline or by the oracle.
#[async_trait::async_trait]
pub trait Paradigm: Send + Sync {
    /// `"llm"`, `"rules"` or `"oracle"`.
    fn method(&self) -> &str;

    /// Mode II: the behaviour to run next, given the behaviours completed so far (oldest
    /// first). Fallback: `keep_lane`.
    async fn select_behaviour(
        &self,
        scene: &SceneGraph,
        history: &[Behaviour],
        instruction: Option<&str>,
    ) -> ParadigmRecord<BehaviourChoice>;

    /// Mode I: planner parameters for the drive. Fallback: the default configuration.
    async fn configure(
        &self,
        instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<PlannerConfig>;

    /// Diffusion-ES-style scorer modifications. Fallback: no modification.
    async fn reward_terms(
        &self,
        instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<RewardTerms>;
}

/// The paradigms answered by an LLM backend.
pub struct LlmParadigms {
    backend: Arc<dyn LlmBackend>,
    prompts: PromptBuilder,
    options: RequestOptions,
    with_context: bool,
}

impl LlmParadigms {
    /// Paradigms on `backend` with default prompts and options, with scene context.
    pub fn new(backend: Arc<dyn LlmBackend>) -> Self {
        Self {
            backend,
            prompts: PromptBuilder::new(PromptVersion::default()),
            options: RequestOptions {
                max_tokens: 256,
                ..RequestOptions::default()
            },
            with_context: true,
        }
    }

    /// Sets the "w.o. Context" ablation for Mode I and reward terms (Mode II always needs
    /// the scene).
    pub fn with_context(mut self, with_context: bool) -> Self {
        self.with_context = with_context;
        self
    }

    /// Replaces the request options.
    pub fn with_options(mut self, options: RequestOptions) -> Self {
        self.options = options;
        self
    }

    /// The request options in use.
    pub fn options(&self) -> RequestOptions {
        self.options
    }

    fn record<T>(
        &self,
        validated: Validated<T>,
        fallback: T,
        with_context: bool,
        scene_text: Option<String>,
    ) -> ParadigmRecord<T> {
        let repaired = validated.repaired();
        let usage = validated.usage();
        let latency_ms = validated.latency_ms();
        let (output, diagnostics, is_fallback) = match validated.output {
            Some(output) => (
                output,
                validated
                    .calls
                    .last()
                    .map(|c| c.warnings.clone())
                    .unwrap_or_default(),
                false,
            ),
            None => (fallback, validated.last_findings(), true),
        };
        ParadigmRecord {
            method: "llm".into(),
            backend: Some(self.backend.describe()),
            prompt_version: Some(self.prompts.version().name().into()),
            with_context,
            scene_text,
            calls: validated.calls,
            output,
            diagnostics,
            fallback: is_fallback,
            repaired,
            usage,
            latency_ms,
            notes: validated.notes,
        }
    }
}

#[async_trait::async_trait]
impl Paradigm for LlmParadigms {
    fn method(&self) -> &str {
        "llm"
    }

    async fn select_behaviour(
        &self,
        scene: &SceneGraph,
        history: &[Behaviour],
        instruction: Option<&str>,
    ) -> ParadigmRecord<BehaviourChoice> {
        let text = describe_scene(scene);
        let messages = self.prompts.mode2(&text, history, instruction);
        let facts = SceneFacts::from_scene(scene);
        let validated = run_task(
            self.backend.as_ref(),
            mode2_task(),
            &facts,
            messages,
            &self.prompts,
            &self.options,
        )
        .await;
        let fallback = BehaviourChoice {
            behaviour: Behaviour::KeepLane,
            rationale: "fallback".into(),
        };
        self.record(validated, fallback, true, Some(text))
    }

    async fn configure(
        &self,
        instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<PlannerConfig> {
        let text = self.with_context.then(|| describe_scene(scene));
        let messages = self.prompts.mode1(instruction, text.as_deref());
        let facts = SceneFacts::from_scene(scene);
        let validated = run_task(
            self.backend.as_ref(),
            mode1_task(),
            &facts,
            messages,
            &self.prompts,
            &self.options,
        )
        .await;
        self.record(validated, PlannerConfig::default(), self.with_context, text)
    }

    async fn reward_terms(
        &self,
        instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<RewardTerms> {
        let text = self.with_context.then(|| describe_scene(scene));
        let messages = self.prompts.reward(instruction, text.as_deref());
        let facts = SceneFacts::from_scene(scene);
        let validated = run_task(
            self.backend.as_ref(),
            reward_task(),
            &facts,
            messages,
            &self.prompts,
            &self.options,
        )
        .await;
        self.record(validated, RewardTerms::default(), self.with_context, text)
    }
}

/// What an offline paradigm read from the instruction.
struct Plan {
    intents: Vec<Intent>,
    target_speed: Option<f64>,
    poi: Option<String>,
    behaviours: Vec<Behaviour>,
    notes: Vec<String>,
}

fn road_or_default(facts: &SceneFacts, notes: &mut Vec<String>) -> RoadContext {
    facts.road().unwrap_or_else(|| {
        notes.push("no lane facts: assumed 3 lanes with the ego in lane 1".into());
        RoadContext {
            lane_count: 3,
            ego_lane: 1,
        }
    })
}

/// Mode II from a plan: the next planned behaviour, or keep lane when the plan is done or
/// the behaviour leaves the road now.
fn next_behaviour(plan: &Plan, history: &[Behaviour], facts: &SceneFacts) -> BehaviourChoice {
    let Some(&next) = plan.behaviours.get(history.len()) else {
        return BehaviourChoice {
            behaviour: Behaviour::KeepLane,
            rationale: "the requested behaviours are done".into(),
        };
    };
    let choice = BehaviourChoice {
        behaviour: next,
        rationale: format!("step {} of the plan", history.len() + 1),
    };
    if check_choice(&choice, facts).is_empty() {
        choice
    } else {
        BehaviourChoice {
            behaviour: Behaviour::KeepLane,
            rationale: format!("{} is not possible from this lane", next.name()),
        }
    }
}

fn final_lane(road: RoadContext, behaviours: &[Behaviour]) -> usize {
    behaviours
        .iter()
        .fold(road.ego_lane as i64, |l, b| l + b.lane_delta())
        .max(0) as usize
}

fn plan_config(plan: &Plan, facts: &SceneFacts, road: RoadContext) -> PlannerConfig {
    let limit = facts.speed_limit;
    let stop = plan.intents.iter().any(|i| i.is_terminal());
    let cap = |v: f64| limit.map_or(v, |l| v.min(l)).max(0.0);
    let target_speed = if stop {
        None
    } else if let Some(t) = plan.target_speed {
        Some(cap(t))
    } else if plan.intents.contains(&Intent::Decelerate) {
        facts.ego_speed.map(|v| cap(0.5 * v))
    } else if plan.intents.contains(&Intent::Accelerate) {
        limit
    } else {
        None
    };
    let last = final_lane(road, &plan.behaviours);
    PlannerConfig {
        target_speed,
        time_headway: None,
        target_lane: (last != road.ego_lane).then_some(last as u32),
        stop,
        stop_at: plan.poi.clone().filter(|_| stop),
        rationale: format!(
            "intents: {}",
            plan.intents
                .iter()
                .map(|i| i.name())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn plan_reward(plan: &Plan, facts: &SceneFacts, road: RoadContext) -> RewardTerms {
    let config = plan_config(plan, facts, road);
    let wants_right = plan.intents.contains(&Intent::ChangeRight);
    let yield_to = facts
        .vehicles
        .as_ref()
        .filter(|v| wants_right && v.contains(&VehicleSlot::Rear))
        .map(|_| VehicleSlot::Rear);
    let speed_cap = match config.target_speed {
        Some(v) if !plan.intents.contains(&Intent::Accelerate) => Some(v),
        _ => None,
    };
    // A pull-over prefers lane 0 even when the ego is already there.
    let pull_over = plan.intents.contains(&Intent::PullOver);
    RewardTerms {
        preferred_lane: config.target_lane.or(pull_over.then_some(0)),
        speed_cap,
        yield_to,
        stop_at: config.stop_at,
        rationale: config.rationale,
    }
}

/// The paradigms derived from the `rules` keyword classifier (a baseline, not an LLM).
#[derive(Debug, Clone, Copy, Default)]
pub struct RulesParadigms;

impl RulesParadigms {
    fn plan(instruction: &str, scene: &SceneGraph, facts: &SceneFacts) -> (Plan, RoadContext) {
        let mut notes = Vec::new();
        let road = road_or_default(facts, &mut notes);
        let out = interpret_in_context(instruction, road, Some(scene));
        notes.extend(out.dropped.iter().map(|d| format!("dropped {d}")));
        (
            Plan {
                intents: out.intents,
                target_speed: out.classification.target_speed_mps,
                poi: out.classification.poi,
                behaviours: out.behaviours,
                notes,
            },
            road,
        )
    }
}

#[async_trait::async_trait]
impl Paradigm for RulesParadigms {
    fn method(&self) -> &str {
        "rules"
    }

    async fn select_behaviour(
        &self,
        scene: &SceneGraph,
        history: &[Behaviour],
        instruction: Option<&str>,
    ) -> ParadigmRecord<BehaviourChoice> {
        let facts = SceneFacts::from_scene(scene);
        // The plan is made from the start lane: undo the lane changes already completed.
        let start = start_facts(&facts, history);
        let (plan, _) = Self::plan(instruction.unwrap_or(""), scene, &start);
        let choice = next_behaviour(&plan, history, &facts);
        ParadigmRecord::offline("rules", choice, plan.notes)
    }

    async fn configure(
        &self,
        instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<PlannerConfig> {
        let facts = SceneFacts::from_scene(scene);
        let (plan, road) = Self::plan(instruction, scene, &facts);
        let config = plan_config(&plan, &facts, road);
        ParadigmRecord::offline("rules", config, plan.notes)
    }

    async fn reward_terms(
        &self,
        instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<RewardTerms> {
        let facts = SceneFacts::from_scene(scene);
        let (plan, road) = Self::plan(instruction, scene, &facts);
        let terms = plan_reward(&plan, &facts, road);
        ParadigmRecord::offline("rules", terms, plan.notes)
    }
}

/// The facts at the start of the drive: the current ego lane minus completed changes.
fn start_facts(facts: &SceneFacts, history: &[Behaviour]) -> SceneFacts {
    let moved: i64 = history.iter().map(|b| b.lane_delta()).sum();
    SceneFacts {
        ego_lane: facts.ego_lane.map(|l| (l as i64 - moved).max(0) as usize),
        ..facts.clone()
    }
}

/// The paradigms derived from a known label: the upper bound of each paradigm.
#[derive(Debug, Clone)]
pub struct OracleParadigms {
    label: Label,
}

impl OracleParadigms {
    /// The oracle for one labelled instruction.
    pub fn new(label: Label) -> Self {
        Self { label }
    }

    fn plan(&self, facts: &SceneFacts) -> (Plan, RoadContext) {
        let mut notes = Vec::new();
        let road = road_or_default(facts, &mut notes);
        let behaviours = expand_intents(&self.label.intents, road).unwrap_or_else(|e| {
            notes.push(format!("label not allowed here: {e}"));
            vec![Behaviour::KeepLane]
        });
        (
            Plan {
                intents: self.label.intents.clone(),
                target_speed: self.label.target_speed_mps,
                poi: self.label.poi.clone(),
                behaviours,
                notes,
            },
            road,
        )
    }
}

#[async_trait::async_trait]
impl Paradigm for OracleParadigms {
    fn method(&self) -> &str {
        "oracle"
    }

    async fn select_behaviour(
        &self,
        scene: &SceneGraph,
        history: &[Behaviour],
        _instruction: Option<&str>,
    ) -> ParadigmRecord<BehaviourChoice> {
        let facts = SceneFacts::from_scene(scene);
        let (plan, _) = self.plan(&start_facts(&facts, history));
        let choice = next_behaviour(&plan, history, &facts);
        ParadigmRecord::offline("oracle", choice, plan.notes)
    }

    async fn configure(
        &self,
        _instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<PlannerConfig> {
        let facts = SceneFacts::from_scene(scene);
        let (plan, road) = self.plan(&facts);
        ParadigmRecord::offline("oracle", plan_config(&plan, &facts, road), plan.notes)
    }

    async fn reward_terms(
        &self,
        _instruction: &str,
        scene: &SceneGraph,
    ) -> ParadigmRecord<RewardTerms> {
        let facts = SceneFacts::from_scene(scene);
        let (plan, road) = self.plan(&facts);
        ParadigmRecord::offline("oracle", plan_reward(&plan, &facts, road), plan.notes)
    }
}
