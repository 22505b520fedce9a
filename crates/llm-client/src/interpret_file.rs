//! The JSONL contract of `point-bench interpret`: [`InterpretInput`] lines
//! in, [`InterpretOutput`] lines out (in input order), run by
//! [`interpret_file`] with any [`crate::interpreter::Interpreter`].

use std::path::{Path, PathBuf};

use point_schedule_dsl::{Behaviour, Context, Schedule};
use serde::{Deserialize, Serialize};

use crate::Usage;
use crate::interpreter::{InterpretationRecord, Interpreter};
use crate::oracle::RoadContext;
use crate::pipeline::Finding;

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
    /// The behaviour sequence of the schedule that runs. Files written
    /// before format 2 spell the key `behaviors`; it is still read.
    #[serde(alias = "behaviors")]
    pub behaviours: Vec<Behaviour>,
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
            behaviours: record.behaviours.clone(),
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
/// `{"id","behaviours","schedule","diagnostics","fallback"}` lines to `out`, in input order.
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
