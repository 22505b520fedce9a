//! Which interpreter backend (`--llm`) an LLM-based method uses, and how
//! that name is parsed and shown.
//!
//! The offline backends are `oracle` (the labelled behaviours, compiled:
//! the interpretation upper bound) and `rules` (the keyword classifier
//! baseline, not an LLM).

use crate::dataset::{Intent, Pair};
use point_llm_client::oracle::{Intent as ClientIntent, Label};
use point_llm_client::paradigms::{OracleParadigms, Paradigm, RulesParadigms};
use point_llm_client::pipeline::{Interpreter, OracleInterpreter, RulesInterpreter};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Which interpreter backend an LLM-based method uses.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum LlmSpec {
    /// The labelled behaviours, compiled: the interpretation upper bound.
    Oracle,
    /// The keyword/pattern classifier baseline (not an LLM).
    Rules,
}

impl LlmSpec {
    /// Parses a backend name.
    pub fn parse(s: &str) -> Result<LlmSpec, String> {
        match s.trim() {
            "oracle" => Ok(LlmSpec::Oracle),
            "rules" => Ok(LlmSpec::Rules),
            other => Err(format!(
                "unsupported --llm backend `{other}`: this build wires `oracle` and `rules` into the benchmark; LLM backends (local, replay:FILE, record:FILE, URL) are available through `point-bench interpret`"
            )),
        }
    }

    /// Parses a comma-separated list.
    pub fn parse_list(list: &str) -> Result<Vec<LlmSpec>, String> {
        list.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(LlmSpec::parse)
            .collect()
    }
}

impl fmt::Display for LlmSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LlmSpec::Oracle => f.write_str("oracle"),
            LlmSpec::Rules => f.write_str("rules"),
        }
    }
}
/// Why the interpreter backends of a bench invocation could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// The async runtime for backend calls could not start.
    #[error("cannot start the async runtime for LLM calls: {0}")]
    Runtime(#[source] std::io::Error),
}

/// The interpreter backends of one bench invocation, built once and shared
/// (read-only) by every run: a tokio runtime to drive the async
/// [`Interpreter`] and [`Paradigm`] calls from the rayon workers, and one
/// backend per selected [`LlmSpec`].
///
/// Runs call [`Backends::block_on`] on the worker thread: nothing sleeps in
/// simulation time; LLM latency is modelled separately.
pub struct Backends {
    runtime: tokio::runtime::Runtime,
}

impl Backends {
    /// Sets up the backends for `specs`.
    pub fn new(_specs: &[LlmSpec]) -> Result<Self, BackendError> {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(BackendError::Runtime)?;
        Ok(Self { runtime })
    }

    /// Runs a future (a backend call) to completion on the calling thread.
    pub fn block_on<F: std::future::Future>(&self, fut: F) -> F::Output {
        self.runtime.block_on(fut)
    }

    /// The schedule interpreter `spec` stands for, for `pair` (the oracle
    /// knows the pair's label).
    pub fn interpreter(&self, spec: &LlmSpec, pair: &Pair) -> Box<dyn Interpreter> {
        match spec {
            LlmSpec::Oracle => Box::new(OracleInterpreter::from_labels([(
                pair.instruction.clone(),
                label_of(pair),
            )])),
            LlmSpec::Rules => Box::new(RulesInterpreter),
        }
    }

    /// The Mode I / Mode II / reward-term paradigms `spec` stands for, for
    /// `pair`.
    pub fn paradigm(&self, spec: &LlmSpec, pair: &Pair) -> Box<dyn Paradigm> {
        match spec {
            LlmSpec::Oracle => Box::new(OracleParadigms::new(label_of(pair))),
            LlmSpec::Rules => Box::new(RulesParadigms),
        }
    }
}

/// The pair's label in the LLM client's vocabulary.
pub fn label_of(pair: &Pair) -> Label {
    Label {
        intents: pair.intents.iter().map(|i| client_intent(*i)).collect(),
        target_speed_mps: pair.params.target_speed_mps,
        poi: pair.params.poi.clone(),
    }
}

fn client_intent(i: Intent) -> ClientIntent {
    match i {
        Intent::ChangeLeft => ClientIntent::ChangeLeft,
        Intent::ChangeRight => ClientIntent::ChangeRight,
        Intent::PullOver => ClientIntent::PullOver,
        Intent::Accelerate => ClientIntent::Accelerate,
        Intent::Decelerate => ClientIntent::Decelerate,
        Intent::Stop => ClientIntent::Stop,
        Intent::Overtake => ClientIntent::Overtake,
        Intent::KeepLane => ClientIntent::KeepLane,
    }
}
