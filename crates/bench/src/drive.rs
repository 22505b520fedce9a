//! The run context a method's driver receives: the label-free pair, its
//! backend and latency, the simulation and closed loop to tick, and the
//! record to fill. The runner builds one per run and hands it to the
//! method's `drive` ([`crate::scheduled`], [`crate::mode1`],
//! [`crate::mode2`], [`crate::reward_pdm`]); those modules depend on this
//! one, never on the runner.

use crate::backends::{Backends, SealedLabel};
use crate::dataset::PairView;
use crate::latency::Latency;
use crate::method::{LlmSpec, Method};
use crate::record::{LlmUsage, RunRecord, TraceSummary};
use point_planners::closed_loop::ClosedLoop;
use point_schedule_dsl::intent::IntentSpec;
use point_sim::{Behaviour, LaneGraph, Scenario, Simulation};
use std::sync::Arc;

/// What a method's driver gets for one run: the label-free view of the
/// pair, its sealed label (only the oracle backend opens it), its backend
/// and latency, the instantiated scenario and map, the simulation and
/// closed loop to tick, and the record and trace summary to fill in
/// (prediction, fallback, LLM usage, trace). The runner adds the label,
/// intent recognition, metrics, the judged outcome and timing afterwards.
pub(crate) struct Drive<'a> {
    /// The pair being run, without its label.
    pub view: &'a PairView,
    /// The pair's label, sealed: handed to the backends, never read.
    pub label: &'a SealedLabel,
    /// The method being run.
    pub method: Method,
    /// The interpreter backend, for LLM-based methods.
    pub llm: Option<&'a LlmSpec>,
    /// The invocation's backends, to get interpreters and paradigms from.
    pub backends: &'a Backends,
    /// Modelled LLM latency (simulated s) as known before any call: the
    /// fixed or sampled delay, 0 for `measured` (use
    /// [`Drive::applied_latency`] for the delay actually applied).
    pub latency: f64,
    /// The `--latency` setting of this run.
    pub latency_model: Latency,
    /// The invocation's seed (sampled latencies).
    pub seed: u64,
    /// The scenario for the pair's start lane.
    pub scenario: &'a Arc<Scenario>,
    /// Its map.
    pub map: &'a Arc<LaneGraph>,
    /// The simulation, at step 0.
    pub sim: &'a mut Simulation,
    /// Safety layer + tracker around the method's planner.
    pub lp: &'a mut ClosedLoop,
    /// The record being filled.
    pub rec: &'a mut RunRecord,
    /// The trace summary being filled.
    pub trace: &'a mut TraceSummary,
    /// The schedule interpreter's full decision trace, for the methods
    /// that run one (`ours`).
    pub decisions: &'a mut Option<point_schedule_dsl::trace::Trace>,
}

impl Drive<'_> {
    /// The delay applied when the LLM's answer came from `calls`: the fixed
    /// or sampled delay, or, for `measured`, the calls' measured latency
    /// (see [`crate::latency`]). Drivers record it in `rec.latency_s`.
    pub fn applied_latency(&self, calls: &[point_llm_client::pipeline::CallRecord]) -> f64 {
        match self.latency_model {
            Latency::Measured => self.latency_model.applied(self.seed, &self.view.id, calls),
            _ => self.latency,
        }
    }
}

impl Drive<'_> {
    /// Records what an LLM-based method predicted and what its calls cost,
    /// the same way for every method: the planned behaviours, the predicted
    /// intents (scored by the runner afterwards), the fallback flag, the
    /// usage (its `sim_latency_s` is the applied delay) and the calls' wall
    /// time.
    pub fn record_llm(
        &mut self,
        predicted: Vec<Behaviour>,
        intents: Option<Vec<IntentSpec>>,
        fallback: bool,
        usage: LlmUsage,
        llm_wall_ms: f64,
    ) {
        self.rec.predicted = Some(predicted);
        self.rec.predicted_intents = intents;
        self.rec.fallback = fallback;
        self.rec.latency_s = usage.sim_latency_s;
        self.rec.llm_usage = usage;
        self.rec.timing.llm_wall_ms = llm_wall_ms;
    }

    /// [`Drive::record_llm`] for a method that made one paradigm call
    /// (`mode1`, `diffusion-es-style`), answered after `latency` seconds.
    pub fn record_paradigm<T>(
        &mut self,
        predicted: Vec<Behaviour>,
        intents: Vec<IntentSpec>,
        r: &point_llm_client::paradigms::ParadigmRecord<T>,
        latency: f64,
    ) {
        let usage = LlmUsage {
            calls: (r.calls.len() as u32).max(1),
            prompt_tokens: u64::from(r.usage.prompt_tokens),
            completion_tokens: u64::from(r.usage.completion_tokens),
            sim_latency_s: latency,
        };
        self.record_llm(
            predicted,
            Some(intents),
            r.fallback,
            usage,
            r.latency_ms as f64,
        );
    }

    /// The scene graph of the first tick: what an interpreter or paradigm
    /// is shown when the instruction arrives.
    pub fn first_scene(&self) -> point_sim::SceneGraph {
        point_sim::SceneGraph::build(
            self.map,
            &self.scenario.ego.vehicle,
            self.sim.latest(),
            &self.scenario.pois,
        )
    }
}
