//! The interpretation step of Mode III: instruction + first-tick scene →
//! checked schedule, through the LLM client's [`Interpreter`] for the
//! selected backend (oracle, rules or an LLM).
//!
//! Every backend goes through the same validation: what runs is always a
//! schedule the static checker accepted in this run's context. The
//! interpreter's own fallback (lane keeping, `fallback = true`) is kept; a
//! schedule that still fails the check here (it cannot, unless the
//! interpreter's context differed) falls back the same way.

use crate::backends::{Backends, SealedLabel};
use crate::llm_spec::LlmSpec;
use point_llm_client::interpreter::InterpretationRecord;
use point_schedule_dsl::Behaviour;
use point_schedule_dsl::Context;
use point_schedule_dsl::checker::CheckedSchedule;
use point_schedule_dsl::intent::IntentSpec;
use point_sim::SceneGraph;
use serde::{Deserialize, Serialize};

/// What an interpreter backend produced for one run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Interpretation {
    /// The predicted behaviour sequence.
    pub behaviours: Vec<Behaviour>,
    /// The intents the schedule states it understood (none after a
    /// fallback: lane keeping is not an interpretation).
    pub intents: Vec<IntentSpec>,
    /// The schedule, as run (JSON).
    pub schedule: Option<serde_json::Value>,
    /// Findings (JSON): warnings of an accepted schedule, or what caused
    /// the fallback.
    pub diagnostics: Vec<serde_json::Value>,
    /// No schedule was accepted and lane keeping runs instead.
    pub fallback: bool,
    /// Interpreter calls made (offline backends count one; LLM backends
    /// count their HTTP-level chat calls, repair included).
    pub calls: u32,
    /// The full interpretation record (raw replies, stage failures, usage).
    pub record: InterpretationRecord,
}

/// Interprets `instruction` in the first tick's scene with `llm` (the
/// oracle opens `label`); `with_context = false` is the "w.o. Context"
/// ablation.
pub fn interpret(
    instruction: &str,
    label: &SealedLabel,
    llm: &LlmSpec,
    backends: &Backends,
    scene: &SceneGraph,
    ctx: &Context,
    with_context: bool,
) -> (Option<CheckedSchedule>, Interpretation) {
    interpret_in(
        instruction,
        label,
        llm,
        backends,
        Some(scene),
        ctx,
        with_context,
    )
}

/// [`interpret`] where the scene may be unknown (only the context's facts
/// are described: `point_bench.interpret` with a context dict).
pub fn interpret_in(
    instruction: &str,
    label: &SealedLabel,
    llm: &LlmSpec,
    backends: &Backends,
    scene: Option<&SceneGraph>,
    ctx: &Context,
    with_context: bool,
) -> (Option<CheckedSchedule>, Interpretation) {
    let interpreter = backends.interpreter(llm, instruction, label);
    let record = backends.block_on(interpreter.interpret(instruction, scene, ctx, with_context));
    Interpretation::from_record(record, ctx)
}

impl Interpretation {
    /// The interpretation an interpreter's `record` amounts to in `ctx`,
    /// with the schedule that runs (checked again here).
    pub fn from_record(
        record: InterpretationRecord,
        ctx: &Context,
    ) -> (Option<CheckedSchedule>, Interpretation) {
        let calls = (record.calls.len() as u32).max(1);
        let behaviours = record.behaviours.clone();
        let schedule = serde_json::to_value(&record.schedule).ok();
        let diagnostics = record
            .diagnostics
            .iter()
            .filter_map(|d| serde_json::to_value(d).ok())
            .collect();
        let (checked, fallback) = if record.fallback {
            (None, true)
        } else {
            match CheckedSchedule::new(record.schedule.clone(), ctx) {
                Ok(c) => (Some(c), false),
                Err(_) => (None, true),
            }
        };
        let intents = if fallback {
            Vec::new()
        } else {
            record.schedule.intents.clone()
        };
        (
            checked,
            Interpretation {
                behaviours,
                intents,
                schedule,
                diagnostics,
                fallback,
                calls,
                record,
            },
        )
    }
}
