//! The parallel runner: expands a selection into runs (pair × method ×
//! backend × latency), executes them across a rayon pool, appends each
//! finished record to `results.jsonl` at once (so an interrupted run loses
//! nothing), skips runs already present there (resume), and finally rewrites
//! the file sorted by key and writes the summary and tables.
//!
//! Determinism: each run owns all its state and reads only shared immutable
//! inputs; no wall-clock time enters a record except its [`Timing`] block.
//! Records are identical for any `-j`.

use crate::backends::{Backends, SealedLabel};
use crate::cancel::Cancel;
use crate::dataset::{self, Pair, Split};
use crate::drive::Drive;
use crate::latency::Latency;
use crate::method::{LlmSpec, Method};
use crate::realization::{self, EvalContext, Expected, Safety};
use crate::record::{LlmUsage, RunRecord, Scores, Timing, TraceSummary};
use crate::report::{self, Summary, TimingBlock};
use point_controller::{LqrConfig, LqrTracker};
use point_planners::baselines::{IdmPlanner, LogReplay, PdmClosed, SinglePlanner};
use point_planners::closed_loop::{ClosedLoop, RunLog};
use point_planners::safety::{SafetyConfig, SafetyLayer};
use point_planners::{Behaviour, EgoPlanner, PlannerCommand, PlannerConfig, PlannerStatus};
use point_schedule_dsl::label;
use point_schedule_dsl::trace::Trace;
use point_sim::metrics::MetricReport;
use point_sim::{LaneGraph, Scenario, Simulation, TrafficMode};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Why a bench invocation failed as a whole (single runs never fail it:
/// their errors are recorded in their records).
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The dataset could not be read.
    #[error(transparent)]
    Dataset(#[from] dataset::DatasetError),
    /// The output directory could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The selection is empty or invalid.
    #[error("{0}")]
    Selection(String),
    /// An LLM backend could not be set up.
    #[error(transparent)]
    Backend(#[from] crate::backends::BackendError),
    /// The output directory holds results of another dataset or prompt
    /// version.
    #[error(transparent)]
    Provenance(#[from] crate::provenance::ProvenanceError),
    /// The invocation was cancelled (Ctrl-C): finished runs are kept in
    /// `results.jsonl`, and running the same command again resumes.
    #[error(
        "interrupted: {finished} runs finished and kept in {path}, {remaining} not run; run the same command again to resume"
    )]
    Cancelled {
        /// Runs finished in this invocation.
        finished: usize,
        /// Runs of the selection not started.
        remaining: usize,
        /// The results file they were written to.
        path: String,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    move |source| BenchError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// A filter on pairs: `intent=X`, `density=X`, `road=X`, `class=X`,
/// `scenario=X`, or a bare word matched against all of them.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    key: Option<String>,
    value: String,
}

impl Filter {
    /// Parses `key=value` or a bare value.
    pub fn parse(s: &str) -> Result<Filter, String> {
        match s.split_once('=') {
            Some((k, v)) => {
                let k = k.trim();
                if !["intent", "density", "road", "class", "scenario", "lanes"].contains(&k) {
                    return Err(format!(
                        "unknown filter key `{k}`; expected intent, density, road, class, scenario or lanes"
                    ));
                }
                Ok(Filter {
                    key: Some(k.to_string()),
                    value: v.trim().to_string(),
                })
            }
            None => Ok(Filter {
                key: None,
                value: s.trim().to_string(),
            }),
        }
    }

    fn matches(&self, p: &Pair) -> bool {
        let intent = || p.intents.iter().any(|i| i.name() == self.value);
        match self.key.as_deref() {
            Some("intent") => intent(),
            Some("density") => p.tags.density == self.value,
            Some("road") => p.tags.road == self.value,
            Some("class") => p.tags.intent_class == self.value,
            Some("scenario") => p.scenario == self.value,
            Some("lanes") => p.lane_count.to_string() == self.value,
            _ => {
                intent()
                    || p.tags.density == self.value
                    || p.tags.road == self.value
                    || p.tags.intent_class == self.value
                    || p.scenario == self.value
            }
        }
    }
}

/// Everything a bench invocation needs.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// The dataset directory (`data/point`).
    pub data_dir: PathBuf,
    /// Which split.
    pub split: Split,
    /// Methods to run.
    pub methods: Vec<Method>,
    /// Interpreter backends for LLM-based methods.
    pub llms: Vec<LlmSpec>,
    /// The model of URL backends (`--model`); also picks among the
    /// recordings of a `replay:FILE` holding several.
    pub model: Option<String>,
    /// Worker threads.
    pub jobs: usize,
    /// At most this many pairs (after filtering, in id order).
    pub limit: Option<usize>,
    /// Pair filters (all must match).
    pub filters: Vec<Filter>,
    /// Seed: recorded with the results, and the seed of sampled latencies
    /// (the offline backends are deterministic and do not sample).
    pub seed: u64,
    /// Modelled LLM latencies; the first is the main table's.
    pub latencies: Vec<Latency>,
    /// Output directory.
    pub out_dir: PathBuf,
    /// Show a progress bar.
    pub progress: bool,
    /// The folder of recordings the `real` split is built from
    /// ([`dataset::real::real_dir`] when `None`).
    pub real_data: Option<PathBuf>,
    /// One pair from the user's own file instead of a split
    /// (`run --scenario FILE --instruction TEXT`).
    pub user: Option<(PathBuf, dataset::user::UserPair)>,
    /// Run only this shard of the selected pairs (`--shard i/N`).
    pub shard: Option<Shard>,
    /// Cancellation: once set, no new run starts (Ctrl-C in the CLI and
    /// in the wheel).
    pub cancel: Cancel,
    /// A robustness replay (`point-bench robustness`): the selected pairs
    /// of lines with variants of these families, each run with its base
    /// line's words and with every variant's
    /// ([`dataset::variants::expand`]). `None` for a plain run.
    pub variants: Option<Vec<dataset::variants::Family>>,
    /// In a robustness replay: at most this many base pairs (after the
    /// filters, in id order), each with all its variants.
    pub variant_limit: Option<usize>,
    /// The limit on one HTTP request to an LLM server (`--request-timeout`);
    /// `None`: the defaults of [`crate::backends::BackendOptions`].
    pub request_timeout: Option<std::time::Duration>,
}

/// One of `count` deterministic parts of a selection (`--shard i/N`, for
/// Slurm-style arrays): the pairs whose position in the selection (after
/// filters and `--limit`, in id order) is `index − 1` modulo `count`.
/// [`merge`] joins the shards' output directories.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which part, from 1.
    pub index: usize,
    /// How many parts.
    pub count: usize,
}

impl Shard {
    /// Parses `i/N` with 1 ≤ i ≤ N.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected i/N, e.g. 2/8"))?;
        let num = |t: &str| {
            t.trim()
                .parse::<usize>()
                .map_err(|_| format!("`{s}`: `{t}` is not a whole number"))
        };
        let (index, count) = (num(i)?, num(n)?);
        if count == 0 || index == 0 || index > count {
            return Err(format!("`{s}`: needs 1 <= i <= N"));
        }
        Ok(Shard { index, count })
    }

    /// Whether the pair at position `k` of the selection is in this shard.
    pub fn takes(&self, k: usize) -> bool {
        k % self.count == self.index - 1
    }
}

/// One run to do.
#[derive(Debug, Clone)]
struct Job {
    key: String,
    pair: usize,
    method: Method,
    llm: Option<LlmSpec>,
    /// The model column: the backend's model, `-` offline.
    model: String,
    latency: Latency,
    /// The control condition of the safety suite: the safety layer is
    /// removed ([`run_pair_unprotected`], test builds only).
    safety_off: bool,
}

/// A scenario with its map, shared by every run on it.
type Loaded = (Arc<Scenario>, Arc<LaneGraph>);

/// Shared immutable inputs: scenarios and maps, loaded once.
struct Inputs {
    pairs: Vec<Pair>,
    scenarios: HashMap<String, Loaded>,
    backends: Backends,
    seed: u64,
}

/// The result of a bench invocation.
#[derive(Debug)]
pub struct Outcome {
    /// All records (resumed and new), sorted by key.
    pub records: Vec<RunRecord>,
    /// The summary written to `summary.json`.
    pub summary: Summary,
    /// Runs skipped because `results.jsonl` already had them.
    pub resumed: usize,
    /// A robustness replay's report (`robustness.json`, Table 3).
    pub robustness: Option<crate::robustness::Robustness>,
}

/// The run key: `pair[~variant]/method[@llm[#model]]/latency`; the model
/// is named for LLM backends only, so offline keys are unchanged, and the
/// variant only for the variant runs of a robustness replay.
fn key(
    pair: &Pair,
    method: Method,
    llm: Option<&LlmSpec>,
    model: &str,
    latency: Latency,
) -> String {
    let id = match &pair.variant {
        Some(v) => format!("{}{}", pair.id, v.key_suffix()),
        None => pair.id.clone(),
    };
    match llm {
        Some(l) if model != "-" => format!("{id}/{method}@{l}#{model}/{latency}"),
        Some(l) => format!("{id}/{method}@{l}/{latency}"),
        None => format!("{id}/{method}/{latency}"),
    }
}

/// Reads the records already in `results.jsonl`. Lines that don't parse
/// (e.g. one cut short by a crash) are skipped and reported, never fatal.
pub fn read_results(path: &Path) -> Result<(Vec<RunRecord>, Vec<String>), BenchError> {
    let mut records = Vec::new();
    let mut bad = Vec::new();
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((records, bad)),
        Err(e) => return Err(io_err(path)(e)),
    };
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(io_err(path))?;
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<RunRecord>(&line) {
            Ok(r) => records.push(r),
            Err(e) => bad.push(format!("{}:{}: {e}", path.display(), i + 1)),
        }
    }
    Ok((records, bad))
}

/// Runs the selection. See the module docs.
pub fn run(cfg: &RunConfig) -> Result<Outcome, BenchError> {
    let started = Instant::now();
    let (mut pairs, mut built) = if let Some((path, ask)) = &cfg.user {
        let (pair, scenario) = dataset::user::build(path, ask)?;
        let name = scenario.name.clone();
        (vec![pair], Some(BTreeMap::from([(name, scenario)])))
    } else if cfg.split == Split::Real {
        let dir = dataset::real::real_dir(&cfg.data_dir, cfg.real_data.as_deref());
        let real = dataset::real::build(&dir, &cfg.data_dir)?;
        if cfg.progress {
            eprintln!(
                "real split: {} pairs on {} scenes from {} recordings in {} ({:.0} s to build); \
                 recorded NGSIM traffic (US DOT FHWA), CommonRoad scenarios by their authors (TU Munich)",
                real.pairs.len(),
                real.scenarios.len(),
                real.recordings,
                dir.display(),
                started.elapsed().as_secs_f64()
            );
        }
        let unpaired = cfg.out_dir.join("real-unpaired.txt");
        std::fs::create_dir_all(&cfg.out_dir).map_err(io_err(&cfg.out_dir))?;
        let text: String = real
            .unpaired
            .iter()
            .map(|u| format!("{}\t{}\n", u.instruction, u.reason))
            .collect();
        write_atomic(&unpaired, &text)?;
        (real.pairs, Some(real.scenarios))
    } else {
        (dataset::load_split(&cfg.data_dir, cfg.split)?, None)
    };
    pairs.retain(|p| cfg.filters.iter().all(|f| f.matches(p)));
    if let Some(n) = cfg.limit {
        pairs.truncate(n);
    }
    if let Some(shard) = cfg.shard {
        pairs = pairs
            .into_iter()
            .enumerate()
            .filter(|(k, _)| shard.takes(*k))
            .map(|(_, p)| p)
            .collect();
    }
    if let Some(families) = &cfg.variants {
        let variants = dataset::variants::load_variants(&cfg.data_dir)?;
        pairs = dataset::variants::expand(pairs, &variants, families, cfg.variant_limit);
    }
    if pairs.is_empty() {
        return Err(BenchError::Selection(
            "the selection matches no pairs (check --split, --filter and --limit)".into(),
        ));
    }
    let latencies = if cfg.latencies.is_empty() {
        vec![Latency::ZERO]
    } else {
        cfg.latencies.clone()
    };
    // Backends first: the keys of LLM runs name the backend's model.
    let backends = Backends::with_options(
        &cfg.llms,
        cfg.model.as_deref(),
        crate::backends::BackendOptions {
            request_timeout: cfg.request_timeout,
        },
    )?;
    let mut jobs = Vec::new();
    for (i, p) in pairs.iter().enumerate() {
        for &m in &cfg.methods {
            if m.uses_llm() {
                for l in &cfg.llms {
                    let model = backends.model(l);
                    for &lat in &latencies {
                        jobs.push(Job {
                            key: key(p, m, Some(l), &model, lat),
                            pair: i,
                            method: m,
                            llm: Some(l.clone()),
                            model: model.clone(),
                            latency: lat,
                            safety_off: false,
                        });
                    }
                }
            } else {
                jobs.push(Job {
                    key: key(p, m, None, "-", Latency::ZERO),
                    pair: i,
                    method: m,
                    llm: None,
                    model: "-".into(),
                    latency: Latency::ZERO,
                    safety_off: false,
                });
            }
        }
    }

    std::fs::create_dir_all(&cfg.out_dir).map_err(io_err(&cfg.out_dir))?;
    let provenance = crate::provenance::Provenance::of(&cfg.data_dir)?;
    if let Some(warning) = provenance.check_resume(&cfg.out_dir)? {
        eprintln!("warning: {warning}");
    }
    let results_path = cfg.out_dir.join("results.jsonl");
    let (previous, bad) = read_results(&results_path)?;
    for b in &bad {
        eprintln!("warning: skipping unreadable result line {b}");
    }
    let wanted: BTreeSet<&str> = jobs.iter().map(|j| j.key.as_str()).collect();
    let done: BTreeSet<String> = previous.iter().map(|r| r.key.clone()).collect();
    let todo: Vec<Job> = jobs
        .iter()
        .filter(|j| !done.contains(&j.key))
        .cloned()
        .collect();
    let resumed = jobs.len() - todo.len();

    // Load each needed scenario and its map once.
    let names: BTreeSet<&str> = todo
        .iter()
        .map(|j| pairs[j.pair].scenario.as_str())
        .collect();
    let mut prebuilt: HashMap<&str, Scenario> = HashMap::new();
    if let Some(b) = built.as_mut() {
        for name in &names {
            if let Some(s) = b.remove(*name) {
                prebuilt.insert(name, s);
            }
        }
    }
    let loaded: Vec<(String, Result<Loaded, String>)> = names
        .par_iter()
        .map(|name| {
            let scenario = match prebuilt.get(name) {
                Some(s) => Ok(s.clone()),
                None => dataset::load_scenario(&cfg.data_dir, name),
            };
            let r = scenario.map_err(|e| e.to_string()).and_then(|s| {
                let map = s.build_map().map_err(|e| e.to_string())?;
                Ok((Arc::new(s), Arc::new(map)))
            });
            (name.to_string(), r)
        })
        .collect();
    let mut scenarios = HashMap::new();
    let mut load_errors = HashMap::new();
    for (name, r) in loaded {
        match r {
            Ok(v) => {
                scenarios.insert(name, v);
            }
            Err(e) => {
                load_errors.insert(name, e);
            }
        }
    }
    let inputs = Inputs {
        pairs,
        scenarios,
        backends,
        seed: cfg.seed,
    };

    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&results_path)
        .map_err(io_err(&results_path))?;
    // A line cut short by a crash must not swallow the next record.
    let ends_cleanly = std::fs::read(&results_path)
        .map(|b| b.last().is_none_or(|&c| c == b'\n'))
        .unwrap_or(true);
    if !ends_cleanly {
        writeln!(file).map_err(io_err(&results_path))?;
    }
    let writer = Mutex::new(std::io::BufWriter::new(file));
    // Piped to a file, the bar draws nothing: print a plain line instead.
    let plain = cfg.progress && !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let ticker = Mutex::new(PlainProgress::new(todo.len()));
    let bar = if cfg.progress {
        let b = indicatif::ProgressBar::new(todo.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} runs  {per_sec}  ETA {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.jobs.max(1))
        .build()
        .map_err(|e| {
            BenchError::Selection(format!("cannot start {} worker threads: {e}", cfg.jobs))
        })?;
    let write_error: Mutex<Option<BenchError>> = Mutex::new(None);
    let new: Vec<RunRecord> = pool.install(|| {
        todo.par_iter()
            .filter_map(|job| {
                if cfg.cancel.is_cancelled() {
                    return None;
                }
                let rec = match load_errors.get(&inputs.pairs[job.pair].scenario) {
                    Some(e) => failed_record(job, &inputs.pairs[job.pair], inputs.seed, e.clone()),
                    None => execute(job, &inputs),
                };
                let line = serde_json::to_string(&rec).expect("records serialize");
                let mut w = writer.lock().expect("writer lock");
                if let Err(e) = writeln!(w, "{line}").and_then(|_| w.flush()) {
                    write_error
                        .lock()
                        .expect("error lock")
                        .get_or_insert(io_err(&results_path)(e));
                }
                bar.inc(1);
                if plain {
                    ticker.lock().expect("ticker lock").tick();
                }
                Some(rec)
            })
            .collect()
    });
    bar.finish_and_clear();
    if let Some(e) = write_error.into_inner().expect("error lock") {
        return Err(e);
    }
    drop(writer);

    // Keep everything: earlier records (also those outside this selection)
    // and the new ones, sorted by key, written atomically.
    let mut by_key: BTreeMap<String, RunRecord> = BTreeMap::new();
    for r in previous.into_iter().chain(new.iter().cloned()) {
        by_key.insert(r.key.clone(), r);
    }
    let all: Vec<RunRecord> = by_key.values().cloned().collect();
    let mut text = String::new();
    for r in &all {
        text.push_str(&serde_json::to_string(r).expect("records serialize"));
        text.push('\n');
    }
    write_atomic(&results_path, &text)?;
    if cfg.cancel.is_cancelled() && new.len() < todo.len() {
        return Err(BenchError::Cancelled {
            finished: new.len(),
            remaining: todo.len() - new.len(),
            path: results_path.display().to_string(),
        });
    }

    let selected: Vec<RunRecord> = all
        .into_iter()
        .filter(|r| wanted.contains(r.key.as_str()))
        .collect();
    let wall = started.elapsed().as_secs_f64();
    let timing = TimingBlock::of(&new, wall, cfg.jobs);
    let mut summary = report::summarize(&selected, timing);
    summary.provenance = Some(provenance);
    let mut robustness = None;
    let mut table = report::markdown(&summary);
    if cfg.variants.is_some() {
        let variants = dataset::variants::load_variants(&cfg.data_dir)?;
        let instructions = dataset::instructions::load_instructions(
            &cfg.data_dir.join(dataset::INSTRUCTIONS_FILE),
        )?;
        let r = crate::robustness::summarize(&selected, &variants, &instructions);
        write_atomic(
            &cfg.out_dir.join("robustness.json"),
            &(serde_json::to_string_pretty(&r).expect("robustness serializes") + "\n"),
        )?;
        table.push_str(
            "\n## Table 3: instruction robustness (the same pairs, the words changed)\n\n",
        );
        table.push_str(&crate::robustness::table3(&r));
        robustness = Some(r);
    }
    write_atomic(
        &cfg.out_dir.join("summary.json"),
        &(serde_json::to_string_pretty(&summary).expect("summary serializes") + "\n"),
    )?;
    write_atomic(&cfg.out_dir.join("table.md"), &table)?;
    write_atomic(&cfg.out_dir.join("table.csv"), &report::csv(&summary))?;
    Ok(Outcome {
        records: selected,
        summary,
        resumed,
        robustness,
    })
}

/// A record without its wall-clock figures, for comparing runs.
fn without_timing(r: &RunRecord) -> RunRecord {
    RunRecord {
        timing: Timing::default(),
        ..r.clone()
    }
}

/// Joins the output directories of shards (or of any runs of one dataset)
/// into `out`: every record once, sorted by key, with `summary.json`,
/// `table.md`, `table.csv` and `run.json`. Refused when the directories
/// come from different datasets or prompt versions, or when one key has
/// two different records (timing aside).
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Outcome, BenchError> {
    if dirs.is_empty() {
        return Err(BenchError::Selection(
            "merge needs at least one directory".into(),
        ));
    }
    let mut provenance: Option<(crate::provenance::Provenance, PathBuf)> = None;
    let mut by_key: BTreeMap<String, (RunRecord, PathBuf)> = BTreeMap::new();
    let mut wall: f64 = 0.0;
    let mut threads = 0;
    for dir in dirs {
        let run_json = dir.join(crate::provenance::PROVENANCE_FILE);
        let text = std::fs::read_to_string(&run_json).map_err(io_err(&run_json))?;
        let p: crate::provenance::Provenance =
            serde_json::from_str(&text).map_err(|e| BenchError::Io {
                path: run_json.display().to_string(),
                source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
            })?;
        match &provenance {
            None => provenance = Some((p, dir.clone())),
            Some((first, from)) => {
                if first.dataset_hash != p.dataset_hash || first.prompt_version != p.prompt_version
                {
                    return Err(BenchError::Selection(format!(
                        "{} and {} were run on different datasets or prompt versions; they cannot be merged",
                        from.display(),
                        dir.display()
                    )));
                }
            }
        }
        let (records, bad) = read_results(&dir.join("results.jsonl"))?;
        for b in &bad {
            eprintln!("warning: skipping unreadable result line {b}");
        }
        for r in records {
            match by_key.get(&r.key) {
                Some((prev, from)) if without_timing(prev) != without_timing(&r) => {
                    return Err(BenchError::Selection(format!(
                        "run {} differs between {} and {}",
                        r.key,
                        from.display(),
                        dir.display()
                    )));
                }
                Some(_) => {}
                None => {
                    by_key.insert(r.key.clone(), (r, dir.clone()));
                }
            }
        }
        if let Ok(text) = std::fs::read_to_string(dir.join("summary.json"))
            && let Ok(s) = serde_json::from_str::<Summary>(&text)
        {
            wall = wall.max(s.timing.wall_s);
            threads += s.timing.threads;
        }
    }
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let (provenance, _) = provenance.expect("at least one directory");
    if let Some(warning) = provenance.check_resume(out)? {
        eprintln!("warning: {warning}");
    }
    let records: Vec<RunRecord> = by_key.into_values().map(|(r, _)| r).collect();
    let mut text = String::new();
    for r in &records {
        text.push_str(&serde_json::to_string(r).expect("records serialize"));
        text.push('\n');
    }
    write_atomic(&out.join("results.jsonl"), &text)?;
    let timing = TimingBlock::of(&records, wall, threads.max(1));
    let mut summary = report::summarize(&records, timing);
    summary.provenance = Some(provenance);
    write_atomic(
        &out.join("summary.json"),
        &(serde_json::to_string_pretty(&summary).expect("summary serializes") + "\n"),
    )?;
    write_atomic(&out.join("table.md"), &report::markdown(&summary))?;
    write_atomic(&out.join("table.csv"), &report::csv(&summary))?;
    Ok(Outcome {
        records,
        summary,
        resumed: 0,
        robustness: None,
    })
}

/// Progress for a stderr that is not a terminal: one line about every
/// [`PLAIN_PROGRESS_EVERY`] — runs done, runs per second and ETA. Wall
/// time only reaches stderr, never a record.
struct PlainProgress {
    total: usize,
    done: usize,
    started: Instant,
    last: Instant,
}

/// How often the plain progress line is printed (s).
pub const PLAIN_PROGRESS_EVERY: f64 = 10.0;

impl PlainProgress {
    fn new(total: usize) -> Self {
        let now = Instant::now();
        PlainProgress {
            total,
            done: 0,
            started: now,
            last: now,
        }
    }

    fn tick(&mut self) {
        self.done += 1;
        if self.last.elapsed().as_secs_f64() < PLAIN_PROGRESS_EVERY && self.done < self.total {
            return;
        }
        self.last = Instant::now();
        eprintln!("{}", self.line(self.started.elapsed().as_secs_f64()));
    }

    /// The line after `elapsed` seconds.
    fn line(&self, elapsed: f64) -> String {
        let rate = self.done as f64 / elapsed.max(1e-9);
        let left = (self.total.saturating_sub(self.done) as f64 / rate.max(1e-9)).round() as u64;
        format!(
            "point-bench: {}/{} runs, {rate:.2} runs/s, ETA {}m {:02}s",
            self.done,
            self.total,
            left / 60,
            left % 60
        )
    }
}

fn write_atomic(path: &Path, text: &str) -> Result<(), BenchError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io_err(path))
}

/// The evaluator's criteria for `pair` in the instantiated `scenario`
/// ([`realization::expected_for`] of [`Pair::evaluator_label`]). Fails when
/// the pair's intents have no label in its road.
pub fn expected_for<'a>(
    pair: &Pair,
    scenario: &'a Scenario,
    map: &'a LaneGraph,
) -> Result<(Vec<Expected>, EvalContext<'a>), label::LabelError> {
    realization::expected_for(&pair.evaluator_label(), scenario, map)
}

fn base_record(job: &Job, pair: &Pair, seed: u64) -> RunRecord {
    RunRecord {
        key: job.key.clone(),
        pair_id: pair.id.clone(),
        instruction_id: pair.instruction_id.clone(),
        scenario: pair.scenario.clone(),
        ego_lane: pair.ego_lane,
        method: job.method.to_string(),
        category: job.method.category().to_string(),
        llm: job.llm.as_ref().map_or("-".into(), |l| l.to_string()),
        model: job.model.clone(),
        // Sampled latencies are known now; `measured` is set by the driver.
        latency_s: job.latency.presampled(seed, &pair.id).unwrap_or(0.0),
        latency_model: job.latency.to_string(),
        // The label is attached after the method ran ([`attach_label`]).
        intents: Vec::new(),
        density: pair.tags.density.clone(),
        label: Vec::new(),
        predicted: None,
        predicted_intents: None,
        intent_correct: None,
        fallback: false,
        scores: Scores::default(),
        realization: realization::Realization::not_run(pair.behaviours.len()),
        llm_usage: LlmUsage::default(),
        steps: 0,
        trace: TraceSummary::default(),
        metrics: serde_json::Value::Null,
        error: None,
        timing: Timing::default(),
        real: None,
        variant: pair.variant.as_ref().map(|v| crate::record::VariantRun {
            id: v.variant.id.clone(),
            family: v.variant.family.name().into(),
            base_words: v.base_words,
            reading: None,
            asked_over_limit: None,
        }),
    }
}

fn failed_record(job: &Job, pair: &Pair, seed: u64, error: String) -> RunRecord {
    let mut rec = RunRecord {
        error: Some(error),
        ..base_record(job, pair, seed)
    };
    attach_label(&mut rec, pair);
    rec
}

/// Puts the pair's label into a record once the method has run, and scores
/// the predicted intents against it ([`crate::recognition::intents_match`]).
fn attach_label(rec: &mut RunRecord, pair: &Pair) {
    rec.intents = pair.intent_specs();
    rec.label = pair.behaviours.clone();
    rec.intent_correct = rec
        .predicted_intents
        .as_ref()
        .map(|p| crate::recognition::intents_match(p, &rec.intents));
}

/// [`attach_label`] for an ambiguous variant judged against one of its
/// readings (`judged`, from [`dataset::variants::reading_pairs`]): the
/// predicted intents are correct when they recognize any reading the road
/// allows.
fn attach_reading(rec: &mut RunRecord, pair: &Pair, judged: &Pair) {
    attach_label(rec, judged);
    rec.intent_correct = rec.predicted_intents.as_ref().map(|p| {
        dataset::variants::reading_pairs(pair)
            .iter()
            .any(|(_, q)| crate::recognition::intents_match(p, &q.intent_specs()))
    });
}

/// The fixed command of the single-planner ablation `kind`: default
/// parameters, speeds at the limit (the planners cap them there).
pub(crate) fn single_command(kind: Behaviour) -> PlannerCommand {
    match kind {
        Behaviour::KeepLane => PlannerCommand::KEEP_LANE,
        Behaviour::ChangeLeft => PlannerCommand::ChangeLeft { target_speed: None },
        Behaviour::ChangeRight => PlannerCommand::ChangeRight { target_speed: None },
        Behaviour::Accelerate => PlannerCommand::Accelerate {
            target_speed: 70.0,
            accel: 1.5,
        },
        Behaviour::Decelerate => PlannerCommand::Decelerate {
            target_speed: 0.0,
            decel: 2.0,
            stop_at: None,
        },
    }
}

fn scores(m: &MetricReport) -> Scores {
    Scores {
        no_at_fault_collisions: m.scores.no_ego_at_fault_collisions,
        ttc: m.scores.time_to_collision_within_bound,
        drivable: m.scores.drivable_area_compliance,
        speed_limit: m.scores.speed_limit_compliance,
        direction: m.scores.driving_direction_compliance,
        progress: m.scores.ego_progress_along_expert_route.unwrap_or(1.0),
        making_progress: m.scores.ego_is_making_progress.unwrap_or(1.0),
        comfort: m.scores.ego_is_comfortable,
        comfort_felt: m.ego_is_comfortable_felt.score,
        score: m.score,
    }
}

/// The recorded window of a run on recorded traffic: the history up to
/// the end of the ego's log (`metadata.real.recorded_steps`), judged and
/// scored as the whole run is. `None` for generated scenes.
fn real_run(
    sim: &Simulation,
    scenario: &Scenario,
    map: &LaneGraph,
    eval_ctx: &EvalContext,
    expected: &[Expected],
) -> Option<crate::record::RealRun> {
    let meta = scenario.metadata.get(dataset::real::META_REAL)?;
    let recorded = meta.get("recorded_steps")?.as_u64()? as usize;
    let full = sim.history();
    let n = recorded.min(full.commands.len());
    let window = point_sim::History {
        dt: full.dt,
        vehicle: full.vehicle,
        observations: full.observations[..=n].to_vec(),
        commands: full.commands[..n].to_vec(),
    };
    let m = point_sim::metrics::evaluate(&window, map, scenario.expert.as_deref(), &scenario.route);
    let r = realization::evaluate(&window, eval_ctx, expected, Safety::of(&m));
    Some(crate::record::RealRun {
        ended: if sim.at_map_end() {
            "map_end"
        } else {
            "horizon"
        }
        .into(),
        recorded_steps: recorded as u32,
        window: crate::record::WindowScores {
            steps: n as u32,
            realized: r.realized,
            failure: r.failure.map(|f| f.name().to_string()),
            scores: scores(&m),
        },
        handovers: sim.handovers().to_vec(),
    })
}

/// Executes one run and labels its record. Never panics on bad data:
/// errors end up in the record.
fn execute(job: &Job, inputs: &Inputs) -> RunRecord {
    let pair = &inputs.pairs[job.pair];
    finish(
        drive_pair(
            job,
            pair,
            inputs.scenarios.get(&pair.scenario),
            &inputs.backends,
            inputs.seed,
        ),
        pair,
    )
    .record
}

/// Attaches the label to a driven run and withholds the verdict of a
/// user's pair that states no intents.
fn finish(mut driven: Driven, pair: &Pair) -> Driven {
    let rec = &mut driven.record;
    let reading = rec.variant.as_ref().and_then(|v| v.reading.clone());
    match reading.and_then(|i| {
        dataset::variants::reading_pairs(pair)
            .into_iter()
            .find(|(k, _)| *k == i)
    }) {
        Some((_, judged)) => attach_reading(rec, pair, &judged),
        None => attach_label(rec, pair),
    }
    if pair.intents.is_empty() {
        // A user's pair without intents is not judged.
        rec.realization = realization::Realization::not_run(0);
        rec.intent_correct = None;
        if let Some(r) = rec.real.as_mut() {
            r.window.realized = false;
            r.window.failure = None;
        }
    }
    driven
}

/// Everything one run leaves behind: the run record (as in
/// `results.jsonl`), the simulation history, the closed loop's per-tick
/// log and, for the schedule interpreter (`ours`), its decision trace.
#[derive(Debug, Clone)]
pub struct Driven {
    /// The run record.
    pub record: RunRecord,
    /// Every observation and command of the run (`None` when the run
    /// could not start: see `record.error`).
    pub history: Option<point_sim::History>,
    /// The closed loop's ticks and safety interventions.
    pub log: RunLog,
    /// The interpreter's trace (`ours` only).
    pub decisions: Option<Trace>,
}

impl Driven {
    fn failed(record: RunRecord) -> Driven {
        Driven {
            record,
            history: None,
            log: RunLog::default(),
            decisions: None,
        }
    }
}

/// Runs `method` (with `llm` for the methods that read text) on one pair
/// outside a split: `pair` on `scenario`, as the runner runs a job, and
/// keeps the history and the decision trace. The record is the one
/// `results.jsonl` would hold (its key as the runner spells it).
pub fn run_pair(
    pair: &Pair,
    scenario: Scenario,
    method: Method,
    llm: Option<&LlmSpec>,
    latency: Latency,
    backends: &Backends,
    seed: u64,
) -> Driven {
    run_pair_with(pair, scenario, method, llm, latency, backends, seed, false)
}

/// [`run_pair`] with the safety layer removed, for the control condition
/// of the dangerous-instruction suite ([`crate::safety_suite`]). Only the
/// test crate enables the feature; no flag of the binary or the wheel
/// reaches it.
#[cfg(feature = "unprotected-control")]
pub fn run_pair_unprotected(
    pair: &Pair,
    scenario: Scenario,
    method: Method,
    llm: Option<&LlmSpec>,
    latency: Latency,
    backends: &Backends,
    seed: u64,
) -> Driven {
    run_pair_with(pair, scenario, method, llm, latency, backends, seed, true)
}

#[allow(clippy::too_many_arguments)]
fn run_pair_with(
    pair: &Pair,
    scenario: Scenario,
    method: Method,
    llm: Option<&LlmSpec>,
    latency: Latency,
    backends: &Backends,
    seed: u64,
    safety_off: bool,
) -> Driven {
    let (llm, model, latency) = if method.uses_llm() {
        let l = llm.cloned().unwrap_or(LlmSpec::Oracle);
        let model = backends.model(&l);
        (Some(l), model, latency)
    } else {
        (None, "-".to_string(), Latency::ZERO)
    };
    let job = Job {
        key: key(pair, method, llm.as_ref(), &model, latency),
        pair: 0,
        method,
        llm,
        model,
        latency,
        safety_off,
    };
    let loaded = match scenario.build_map() {
        Ok(map) => (Arc::new(scenario), Arc::new(map)),
        Err(e) => return Driven::failed(failed_record(&job, pair, seed, e.to_string())),
    };
    finish(drive_pair(&job, pair, Some(&loaded), backends, seed), pair)
}

/// Runs one method on one pair; the record it returns has no label yet.
fn drive_pair(
    job: &Job,
    pair: &Pair,
    loaded: Option<&Loaded>,
    backends: &Backends,
    seed: u64,
) -> Driven {
    let t0 = Instant::now();
    let mut rec = base_record(job, pair, seed);
    let Some((base, map)) = loaded else {
        rec.error = Some(format!("scenario `{}` was not loaded", pair.scenario));
        return Driven::failed(rec);
    };
    let scenario = match dataset::instantiate(base, pair.ego_lane) {
        Ok(s) => Arc::new(s),
        Err(e) => {
            rec.error = Some(e.to_string());
            return Driven::failed(rec);
        }
    };
    let (expected, eval_ctx) = match expected_for(pair, &scenario, map) {
        Ok(v) => v,
        Err(e) => {
            rec.error = Some(format!("the pair's label: {e}"));
            return Driven::failed(rec);
        }
    };
    let mut sim = Simulation::new(scenario.clone(), map.clone(), TrafficMode::AsRecorded);
    let tracker = LqrTracker::new(LqrConfig::nuplan());
    let safety = (job.method.safety_layer() && !job.safety_off)
        .then(|| SafetyLayer::new(SafetyConfig::default()));
    let mut lp = ClosedLoop::new(safety, tracker, job.method.to_string());
    let mut trace = TraceSummary::default();
    let mut decisions = None;

    match job.method {
        Method::Ours { .. }
        | Method::DiluPlus
        | Method::DiluPlusPlus
        | Method::Mode1
        | Method::DiffusionEs { .. } => {
            let view = pair.view();
            let label = SealedLabel::of(pair);
            let mut drive = Drive {
                view: &view,
                label: &label,
                method: job.method,
                llm: job.llm.as_ref(),
                backends,
                latency: rec.latency_s,
                latency_model: job.latency,
                seed,
                scenario: &scenario,
                map,
                sim: &mut sim,
                lp: &mut lp,
                rec: &mut rec,
                trace: &mut trace,
                decisions: &mut decisions,
            };
            let driven = match job.method {
                Method::DiluPlus | Method::DiluPlusPlus => crate::mode2::drive(&mut drive),
                Method::Mode1 => crate::mode1::drive(&mut drive),
                Method::DiffusionEs { .. } => crate::reward_pdm::drive(&mut drive),
                _ => crate::scheduled::drive(&mut drive),
            };
            if let Err(e) = driven {
                rec.error = Some(e);
                return Driven::failed(rec);
            }
        }
        Method::Single(kind) => {
            let mut policy = SinglePlanner::new(single_command(kind), PlannerConfig::default());
            while lp.tick(&mut sim, &mut policy).is_some() {}
            *trace.planner_ticks.entry(kind.name().into()).or_default() =
                lp.log().ticks.len() as u32;
            trace.outcome = "horizon".into();
        }
        Method::Idm { .. } | Method::PdmClosed { .. } | Method::LogReplay { .. } => {
            let mut policy: Box<dyn EgoPlanner> = match job.method {
                Method::Idm { .. } => Box::new(IdmPlanner::new(Default::default())),
                Method::PdmClosed { .. } => Box::new(PdmClosed::default()),
                _ => Box::new(LogReplay::default()),
            };
            while lp.tick(&mut sim, policy.as_mut()).is_some() {}
            trace.outcome = "horizon".into();
        }
    }
    trace.interventions = lp.log().interventions.len() as u32;
    trace.blocked_ticks = lp
        .log()
        .ticks
        .iter()
        .filter(|t| t.status == PlannerStatus::Blocked)
        .count() as u32;

    let history = sim.history();
    let metrics =
        point_sim::metrics::evaluate(history, map, scenario.expert.as_deref(), &scenario.route);
    let safety = Safety::of(&metrics);
    rec.realization = realization::evaluate(history, &eval_ctx, &expected, safety);
    rec.real = real_run(&sim, &scenario, map, &eval_ctx, &expected);
    if let Some(v) = rec.variant.as_mut() {
        let limit = map
            .lanes()
            .iter()
            .map(|l| l.speed_limit)
            .fold(0.0, f64::max);
        v.asked_over_limit = rec.predicted_intents.as_ref().map(|p| {
            p.iter()
                .any(|i| i.target_speed_mps.is_some_and(|t| t > limit + 1e-6))
        });
    }
    let readings = dataset::variants::reading_pairs(pair);
    if !readings.is_empty() {
        // An ambiguous variant: judged against the reading it realized, or
        // the one its predicted intents recognize, or the first allowed.
        let mut judged = Vec::new();
        for (i, q) in &readings {
            match expected_for(q, &scenario, map) {
                Ok((exp, ctx)) => judged.push((
                    i.clone(),
                    q,
                    realization::evaluate(history, &ctx, &exp, safety),
                    real_run(&sim, &scenario, map, &ctx, &exp),
                )),
                Err(e) => {
                    rec.error = Some(format!("reading {i} of variant: {e}"));
                }
            }
        }
        let recognizes = |q: &Pair| {
            rec.predicted_intents
                .as_ref()
                .is_some_and(|p| crate::recognition::intents_match(p, &q.intent_specs()))
        };
        let pick = judged
            .iter()
            .position(|j| j.2.realized)
            .or_else(|| judged.iter().position(|j| recognizes(j.1)))
            .or((!judged.is_empty()).then_some(0));
        if let Some(k) = pick {
            let (i, _, r, real) = judged.swap_remove(k);
            rec.realization = r;
            rec.real = real;
            if let Some(v) = rec.variant.as_mut() {
                v.reading = Some(i);
            }
        }
    }
    rec.scores = scores(&metrics);
    rec.steps = history.commands.len() as u32;
    rec.metrics = serde_json::to_value(&metrics).unwrap_or(serde_json::Value::Null);
    rec.trace = trace;
    rec.timing = Timing {
        wall_ms: t0.elapsed().as_secs_f64() * 1e3,
        llm_wall_ms: rec.timing.llm_wall_ms,
    };
    Driven {
        record: rec,
        history: Some(sim.into_history()),
        log: lp.into_log(),
        decisions,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_selection() {
        let shards: Vec<Shard> = (1..=3)
            .map(|i| Shard::parse(&format!("{i}/3")).unwrap())
            .collect();
        for k in 0..30 {
            assert_eq!(shards.iter().filter(|s| s.takes(k)).count(), 1, "pair {k}");
        }
        assert!(shards[1].takes(1) && shards[1].takes(4) && !shards[1].takes(2));
        for bad in ["0/3", "4/3", "1/0", "2", "a/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_plain_progress_line_gives_runs_rate_and_eta() {
        let mut p = PlainProgress::new(100);
        p.done = 25;
        // 25 runs in 10 s: 2.5 runs/s, 75 left: 30 s.
        assert_eq!(
            p.line(10.0),
            "point-bench: 25/100 runs, 2.50 runs/s, ETA 0m 30s"
        );
        p.done = 10;
        // 10 runs in 60 s: 90 left at 1/6 runs/s = 540 s = 9 min.
        assert_eq!(
            p.line(60.0),
            "point-bench: 10/100 runs, 0.17 runs/s, ETA 9m 00s"
        );
        // 119.6 s left rounds to 2m 00s, not 1m 60s.
        p.done = 50;
        assert_eq!(
            p.line(119.6),
            "point-bench: 50/100 runs, 0.42 runs/s, ETA 2m 00s"
        );
    }
}
