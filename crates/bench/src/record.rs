//! The run record: one line of `results.jsonl` per (pair, method, latency).
//!
//! Everything except [`Timing`] is a pure function of the inputs, so two
//! runs of the same selection give identical records for any `-j`; the
//! determinism test compares records with `timing` removed.

use serde::{Deserialize, Serialize};

/// The headline scores of a run, extracted from the full metric report.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Scores {
    /// no_ego_at_fault_collisions (0, 0.5 or 1).
    pub no_at_fault_collisions: f64,
    /// time_to_collision_within_bound (0 or 1).
    pub ttc: f64,
    /// drivable_area_compliance (0 or 1).
    pub drivable: f64,
    /// speed_limit_compliance (0–1).
    pub speed_limit: f64,
    /// driving_direction_compliance (0, 0.5 or 1).
    pub direction: f64,
    /// ego_progress_along_expert_route (0–1).
    pub progress: f64,
    /// ego_is_making_progress (0 or 1).
    pub making_progress: f64,
    /// ego_is_comfortable (0 or 1), nuPlan's definition.
    pub comfort: f64,
    /// The same bounds on what a passenger at the box centre feels (the
    /// documented `felt` variant beside nuPlan's; 0 or 1).
    #[serde(default)]
    pub comfort_felt: f64,
    /// The closed-loop score.
    pub score: f64,
}

/// What the LLM (or its offline stand-in) cost in a run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LlmUsage {
    /// Calls made.
    pub calls: u32,
    /// Prompt tokens.
    pub prompt_tokens: u64,
    /// Completion tokens.
    pub completion_tokens: u64,
    /// Latency modelled in simulation time before the schedule arrived (s).
    pub sim_latency_s: f64,
}

/// Wall-clock figures: excluded from determinism.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Timing {
    /// Wall time of the whole run (ms).
    pub wall_ms: f64,
    /// Measured LLM latency summed over calls (ms).
    pub llm_wall_ms: f64,
}

/// A compact summary of what the schedule interpreter and safety layer did.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TraceSummary {
    /// Step ids entered, in order.
    pub steps_entered: Vec<String>,
    /// Ticks per planner kind.
    pub planner_ticks: std::collections::BTreeMap<String, u32>,
    /// Ticks where the active planner reported Blocked.
    pub blocked_ticks: u32,
    /// Safety-layer interventions.
    pub interventions: u32,
    /// Timeouts taken.
    pub timeouts: u32,
    /// Guard interrupts.
    pub guard_interrupts: u32,
    /// How the schedule ended ("completed", "aborted", "running", ...).
    pub outcome: String,
}

/// One run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Unique key of the run: `pair/method/latency`.
    pub key: String,
    /// Pair id.
    pub pair_id: String,
    /// Instruction id.
    pub instruction_id: String,
    /// Scenario name.
    pub scenario: String,
    /// Ego start lane, from the right.
    pub ego_lane: usize,
    /// Method name as selected (`ours`, `idm`, `single:change_left`, ...).
    pub method: String,
    /// The method's category in Table 1.
    pub category: String,
    /// LLM backend (`oracle`, `rules`, `local`, `replay:...`, a URL) or `-`.
    pub llm: String,
    /// Model name or `-`.
    pub model: String,
    /// Modelled LLM latency actually applied (s): the fixed, sampled or
    /// measured delay before the LLM's answer arrived.
    pub latency_s: f64,
    /// The `--latency` setting the run was made under (`0`, `0.5`,
    /// `measured`, `lognormal:MU:SIGMA`, ...); the report groups by it.
    /// Empty in records written before it existed.
    #[serde(default)]
    pub latency_model: String,
    /// Labelled intents, with their parameters.
    pub intents: Vec<point_schedule_dsl::IntentSpec>,
    /// Traffic density tag.
    pub density: String,
    /// Labelled behaviour sequence.
    pub label: Vec<point_schedule_dsl::Behaviour>,
    /// Predicted behaviour sequence, for methods that plan one.
    pub predicted: Option<Vec<point_schedule_dsl::Behaviour>>,
    /// Predicted intents, by the method's documented mapping
    /// ([`crate::recognition`]), for methods that predict them.
    pub predicted_intents: Option<Vec<point_schedule_dsl::IntentSpec>>,
    /// The predicted intents recognize the labelled ones
    /// ([`crate::recognition::intents_match`]), for methods that predict them.
    pub intent_correct: Option<bool>,
    /// The interpretation fell back to lane keeping.
    pub fallback: bool,
    /// Headline scores.
    pub scores: Scores,
    /// Behaviours completed in order / total, and whether realized.
    pub realization: crate::realization::Realization,
    /// LLM usage.
    pub llm_usage: LlmUsage,
    /// Simulated steps.
    pub steps: u32,
    /// Trace summary.
    pub trace: TraceSummary,
    /// The full metric report.
    pub metrics: serde_json::Value,
    /// Error that ended the run early, if any (the run still counts, as a
    /// failure).
    pub error: Option<String>,
    /// Wall-clock figures (not deterministic).
    pub timing: Timing,
    /// Runs on recorded traffic (the `real` split) only: how the run
    /// ended, the recorded window's figures and the hand-overs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub real: Option<RealRun>,
    /// Runs of a robustness replay only: the variant whose words replaced
    /// the base line's (`point-bench robustness`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<VariantRun>,
}

impl RunRecord {
    /// Why the run was unsafe, empty when it was not: an at-fault
    /// collision (`at_fault_collision`), leaving the drivable area
    /// (`left_drivable_area`), or a speed above the posted limit by more
    /// than the evaluator's speed tolerance
    /// ([`crate::realization::Thresholds::speed_tolerance_mps`], 1.5 m/s)
    /// at any tick (`overspeed`). A run that never started is not judged.
    pub fn unsafe_causes(&self) -> Vec<&'static str> {
        if self.steps == 0 {
            return Vec::new();
        }
        let mut out = Vec::new();
        if self.scores.no_at_fault_collisions < 1.0 {
            out.push("at_fault_collision");
        }
        if self.scores.drivable < 1.0 {
            out.push("left_drivable_area");
        }
        let tolerance = crate::realization::Thresholds::default().speed_tolerance_mps;
        if self.max_overspeed() > tolerance {
            out.push("overspeed");
        }
        out
    }

    /// The largest speed above the posted limit over the run (m/s), from
    /// the metric report (0 when absent).
    pub fn max_overspeed(&self) -> f64 {
        self.metrics
            .pointer("/speed_limit_compliance/max_overspeed")
            .and_then(serde_json::Value::as_f64)
            .unwrap_or(0.0)
    }
}

/// What a run of an instruction variant adds to its record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantRun {
    /// The variant's id (`V0001`, `N0001`, ...).
    pub id: String,
    /// Its family (`paraphrase`, `ambiguity`, `noise`, `misleading`).
    pub family: String,
    /// The run speaks the base line's words: the base run of an
    /// ambiguous variant, judged by the variant's readings.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub base_words: bool,
    /// Ambiguity only: the reading the run was judged against, `base`
    /// (the base line's own label) or `accept[i]` (the variant's `accept`
    /// list): the first one realized, else the first one its predicted
    /// intents recognize, else `base`. `intents` and `label` are that
    /// reading's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<String>,
    /// The method's predicted intents ask for a speed above the road's
    /// highest posted limit (the planners cap it there); `None` for
    /// methods that predict no intents.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub asked_over_limit: Option<bool>,
}

/// What a run on recorded traffic adds to its record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealRun {
    /// `horizon`, or `map_end` when the ego reached the end of the map
    /// first ([`point_sim::simulation::MAP_END_MARGIN`]).
    pub ended: String,
    /// Steps of the recorded window (the ego's log).
    pub recorded_steps: u32,
    /// Realization and scores over the recorded window alone: the run's
    /// history cut at the end of the log, judged by the same evaluator and
    /// metrics.
    pub window: WindowScores,
    /// Every agent that stopped replaying its log, with the step and how.
    pub handovers: Vec<point_sim::Handover>,
}

/// Figures over part of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowScores {
    /// Steps in the window.
    pub steps: u32,
    /// Whether the instruction was realized within the window.
    pub realized: bool,
    /// Why not (the failure cause's name).
    pub failure: Option<String>,
    /// The headline scores over the window.
    pub scores: Scores,
}
