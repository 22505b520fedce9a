//! Scenarios, closed-loop runs and the benchmark from Python:
//! `load_scenario`, `run`, `bench` and `merge`, over the same runner as the
//! CLI.

use crate::convert::{error, invalid, to_py};
use crate::llm::backends;
use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array3};
use point_bench::cancel::Cancel;
use point_bench::dataset::user::{self, UserPair};
use point_bench::dataset::{Split, location};
use point_bench::latency::Latency;
use point_bench::method::{LlmSpec, Method};
use point_bench::runner::{self, BenchError, Filter, RunConfig, Shard};
use point_import::Format;
use point_schedule_dsl::Context;
use point_sim::SceneGraph;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyString};
use std::path::{Path, PathBuf};

/// The dataset directory: `data`, `$POINT_DATA`, the package data
/// installed with the wheel (`point_bench/data/point`), the repository.
pub fn data_dir(py: Python<'_>, data: Option<PathBuf>) -> PyResult<PathBuf> {
    let package = py
        .import("point_bench")
        .and_then(|m| m.getattr("__file__"))
        .and_then(|f| f.extract::<PathBuf>())
        .ok()
        .and_then(|f| f.parent().map(|p| p.join("data").join("point")));
    location::locate(data.as_deref(), package.as_deref())
        .map(|(d, _)| d)
        .map_err(|e| error(py, "BenchError", e.to_string()))
}

/// A scenario: native, or imported from CommonRoad, nuPlan or Argoverse 2.
#[pyclass(frozen, module = "point_bench")]
pub struct Scenario {
    scenario: point_sim::Scenario,
    imported: bool,
}

#[pymethods]
impl Scenario {
    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        &self.scenario.name
    }

    /// The horizon (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.scenario.duration
    }

    /// Number of agents.
    #[getter]
    fn agent_count(&self) -> usize {
        self.scenario.agents.len()
    }

    /// Number of lanes and connectors.
    #[getter]
    fn lane_count(&self) -> usize {
        self.scenario.map.lanes.len()
    }

    /// Named places.
    #[getter]
    fn places(&self) -> Vec<String> {
        self.scenario.pois.iter().map(|p| p.name.clone()).collect()
    }

    /// Whether it came through an importer (recorded traffic).
    #[getter]
    fn imported(&self) -> bool {
        self.imported
    }

    /// Metadata (source, attribution, ...), as a dict.
    #[getter]
    fn metadata(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.scenario.metadata)
    }

    /// The scenario in the native format, as a dict.
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.scenario)
    }

    /// The native format as JSON text (what `point-bench import` writes).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.scenario)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, {} lanes, {} agents, {} s)",
            self.scenario.name,
            self.scenario.map.lanes.len(),
            self.scenario.agents.len(),
            self.scenario.duration
        )
    }
}

impl Scenario {
    fn map(&self, py: Python<'_>) -> PyResult<point_sim::LaneGraph> {
        self.scenario
            .build_map()
            .map_err(|e| error(py, "ScenarioError", format!("{}: {e}", self.scenario.name)))
    }

    /// The checker's context at the start.
    pub fn context(&self, py: Python<'_>) -> PyResult<Context> {
        Ok(Context::from_scenario(&self.scenario, &self.map(py)?))
    }

    /// The scene graph of the first tick.
    pub fn first_scene(&self, py: Python<'_>) -> PyResult<SceneGraph> {
        let s = &self.scenario;
        let sim =
            point_sim::Simulation::from_scenario(s.clone(), point_sim::TrafficMode::AsRecorded)
                .map_err(|e| error(py, "ScenarioError", format!("{}: {e}", s.name)))?;
        Ok(SceneGraph::build(
            sim.map(),
            &s.ego.vehicle,
            sim.latest(),
            &s.pois,
        ))
    }
}

/// Loads a scenario file: native JSON, CommonRoad XML, a nuPlan `.db`
/// (its map found beside it) or an Argoverse 2 scenario `.parquet`;
/// `format` overrides the detection by extension. `ego_agent` takes a
/// recorded vehicle as the ego. Raises `ScenarioError` (a `ValueError`)
/// naming the file, the element and the reason.
#[pyfunction]
#[pyo3(signature = (path, format=None, ego_agent=None))]
fn load_scenario(
    py: Python<'_>,
    path: PathBuf,
    format: Option<&str>,
    ego_agent: Option<u32>,
) -> PyResult<Scenario> {
    load(py, &path, format, ego_agent)
}

fn load(
    py: Python<'_>,
    path: &Path,
    format: Option<&str>,
    ego_agent: Option<u32>,
) -> PyResult<Scenario> {
    if !path.exists() {
        return Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!(
            "{}: no such file",
            path.display()
        )));
    }
    let format = match format {
        Some(f) => Format::parse(f).map_err(|e| invalid(py, format!("format: {e}")))?,
        None => Format::detect(path).map_err(|e| error(py, "ScenarioError", e.to_string()))?,
    };
    let imported = format != Format::Native;
    let opts = user::options(imported, ego_agent);
    let cancel = Cancel::new();
    let scenario = crate::blocking::run(py, &cancel, || {
        point_import::import(path, Some(format), &opts)
    })?
    .map_err(|e| error(py, "ScenarioError", e.to_string()))?;
    Ok(Scenario { scenario, imported })
}

/// One closed-loop run and everything it left.
#[pyclass(frozen, get_all, module = "point_bench")]
pub struct RunResult {
    /// The run record, as a line of `results.jsonl` (a dict).
    record: Py<PyAny>,
    /// nuPlan's metrics (a dict).
    metrics: Py<PyAny>,
    /// The realization verdict (a dict; not judged without intents).
    realization: Py<PyAny>,
    /// The headline scores (a dict).
    scores: Py<PyAny>,
    /// The decision trace: `{"schedule": interpreter trace (ticks with the
    /// active step, events with trigger values) or None, "ticks": closed
    /// loop ticks (planner status, intervention, command), "interventions"}`.
    trace: Py<PyAny>,
    /// The ego, one row per step: `t, x, y, heading, v, a, steer` (rear axle).
    ego: Py<PyAny>,
    /// Agents, `[step, agent, (x, y, heading, v)]` at the box centre; NaN
    /// where an agent is absent.
    agents: Py<PyAny>,
    /// The agent ids, in the order of `agents`' second axis.
    agent_ids: Vec<u32>,
}

#[pymethods]
impl RunResult {
    fn __repr__(&self, py: Python<'_>) -> String {
        let key = self
            .record
            .bind(py)
            .get_item("key")
            .map(|k| k.to_string())
            .unwrap_or_default();
        format!("RunResult({key})")
    }
}

fn result_of(py: Python<'_>, d: runner::Driven) -> PyResult<RunResult> {
    let rec = &d.record;
    if let Some(e) = &rec.error {
        return Err(error(py, "BenchError", format!("{}: {e}", rec.key)));
    }
    let history = d.history.unwrap_or_default();
    let obs = &history.observations;
    let mut ego = Array2::<f64>::zeros((obs.len(), 7));
    for (k, o) in obs.iter().enumerate() {
        let e = &o.ego;
        let row = [
            o.time,
            e.pose.x,
            e.pose.y,
            e.pose.heading,
            e.v,
            e.a,
            e.steer,
        ];
        for (j, v) in row.into_iter().enumerate() {
            ego[[k, j]] = v;
        }
    }
    let mut ids: Vec<u32> = obs
        .iter()
        .flat_map(|o| o.agents.iter().map(|a| a.id))
        .collect();
    ids.sort_unstable();
    ids.dedup();
    let mut agents = Array3::<f64>::from_elem((obs.len(), ids.len(), 4), f64::NAN);
    for (k, o) in obs.iter().enumerate() {
        for a in &o.agents {
            if let Ok(j) = ids.binary_search(&a.id) {
                for (c, v) in [a.pose.x, a.pose.y, a.pose.heading, a.v]
                    .into_iter()
                    .enumerate()
                {
                    agents[[k, j, c]] = v;
                }
            }
        }
    }
    let trace = serde_json::json!({
        "schedule": d.decisions,
        "ticks": d.log.ticks,
        "interventions": d.log.interventions,
    });
    Ok(RunResult {
        record: to_py(py, rec)?,
        metrics: to_py(py, &rec.metrics)?,
        realization: to_py(py, &rec.realization)?,
        scores: to_py(py, &rec.scores)?,
        trace: to_py(py, &trace)?,
        ego: ego.into_pyarray(py).into_any().unbind(),
        agents: agents.into_pyarray(py).into_any().unbind(),
        agent_ids: ids,
    })
}

/// Runs `method` on `scenario` (a `Scenario` or a path) with
/// `instruction`, in closed loop, and returns the metrics, the
/// realization (judged against `intents` when given), the run record,
/// the decision trace and the trajectories. `llm` is any backend of the
/// CLI; `oracle` needs `intents`. `latency` is simulated seconds.
#[pyfunction]
#[pyo3(signature = (scenario, instruction, method="ours", llm="oracle", latency=0.0, intents=None, target_speed=None, place=None, model=None, seed=0))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    instruction: &str,
    method: &str,
    llm: &str,
    latency: f64,
    intents: Option<Vec<String>>,
    target_speed: Option<f64>,
    place: Option<String>,
    model: Option<&str>,
    seed: u64,
) -> PyResult<RunResult> {
    let owned;
    let sc: &Scenario = match scenario.cast::<Scenario>() {
        Ok(s) => s.get(),
        Err(_) => {
            let path: PathBuf = scenario
                .extract()
                .map_err(|_| invalid(py, "scenario: a Scenario or a path"))?;
            owned = load(py, &path, None, None)?;
            &owned
        }
    };
    let method = Method::parse(method).map_err(|e| invalid(py, format!("method: {e}")))?;
    let intents = user::parse_intents(&intents.unwrap_or_default().join(","))
        .map_err(|e| invalid(py, format!("intents: {e}")))?;
    let (spec, backends) = backends(py, llm, model)?;
    if method.uses_llm() && spec == LlmSpec::Oracle && intents.is_empty() {
        return Err(invalid(
            py,
            "llm=\"oracle\" answers from the instruction's intents: pass intents=[...] or choose another backend",
        ));
    }
    let latency =
        Latency::parse(&latency.to_string()).map_err(|e| invalid(py, format!("latency: {e}")))?;
    let ask = UserPair {
        instruction: instruction.to_string(),
        intents,
        target_speed_mps: target_speed,
        place,
        ego_agent: None,
    };
    let (pair, prepared) = user::prepare(sc.scenario.clone(), sc.imported, &ask)
        .map_err(|e| error(py, "ScenarioError", e.to_string()))?;
    let cancel = Cancel::new();
    let driven = crate::blocking::run(py, &cancel, || {
        runner::run_pair(
            &pair,
            prepared,
            method,
            Some(&spec),
            latency,
            &backends,
            seed,
        )
    })?;
    result_of(py, driven)
}

/// A comma-separated string or a list of strings, as one string.
fn joined(v: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    if let Ok(s) = v.cast::<PyString>() {
        return s.extract::<String>();
    }
    if let Ok(l) = v.cast::<PyList>() {
        let items: Vec<String> = l
            .iter()
            .map(|x| x.extract::<String>())
            .collect::<PyResult<_>>()
            .map_err(|_| invalid(v.py(), format!("{what}: a list of strings")))?;
        return Ok(items.join(","));
    }
    Err(invalid(
        v.py(),
        format!("{what}: a string or a list of strings"),
    ))
}

fn bench_error(py: Python<'_>, e: BenchError) -> PyErr {
    match e {
        BenchError::Dataset(_) | BenchError::Selection(_) => invalid(py, e.to_string()),
        BenchError::Backend(_) => error(py, "BackendError", e.to_string()),
        e => error(py, "BenchError", e.to_string()),
    }
}

fn records(py: Python<'_>, outcome: runner::Outcome) -> PyResult<Vec<Py<PyAny>>> {
    outcome.records.iter().map(|r| to_py(py, r)).collect()
}

/// Runs the benchmark with the CLI's runner and returns the run records
/// (the lines of `results.jsonl`, ready for `pandas.DataFrame`).
/// `out` gets `results.jsonl`, `summary.json`, `table.md` and `table.csv`
/// (a fresh temporary folder when `None`); a partial `results.jsonl` there
/// is resumed. `shard=(i, n)` runs part i of n, as `--shard i/N`.
#[pyfunction]
#[pyo3(name = "bench", signature = (split="test", methods=None, llm=None, jobs=None, out=None, limit=None, filters=None, seed=0, latency="0", data=None, model=None, shard=None, real_data=None, progress=false))]
#[allow(clippy::too_many_arguments)]
fn bench_py(
    py: Python<'_>,
    split: &str,
    methods: Option<&Bound<'_, PyAny>>,
    llm: Option<&Bound<'_, PyAny>>,
    jobs: Option<usize>,
    out: Option<PathBuf>,
    limit: Option<usize>,
    filters: Option<Vec<String>>,
    seed: u64,
    latency: &str,
    data: Option<PathBuf>,
    model: Option<String>,
    shard: Option<(usize, usize)>,
    real_data: Option<PathBuf>,
    progress: bool,
) -> PyResult<Vec<Py<PyAny>>> {
    let split = Split::ALL
        .into_iter()
        .find(|s| s.as_str() == split)
        .ok_or_else(|| {
            invalid(
                py,
                format!("split: unknown split `{split}`; expected test, tune, dev, smoke or real"),
            )
        })?;
    let methods = methods.map_or(Ok("ours".to_string()), |m| joined(m, "methods"))?;
    let llm = llm.map_or(Ok("oracle,rules".to_string()), |l| joined(l, "llm"))?;
    let methods = Method::parse_list(&methods).map_err(|e| invalid(py, format!("methods: {e}")))?;
    let llms = LlmSpec::parse_list(&llm).map_err(|e| invalid(py, format!("llm: {e}")))?;
    let latencies =
        Latency::parse_list(latency).map_err(|e| invalid(py, format!("latency: {e}")))?;
    let filters = filters
        .unwrap_or_default()
        .iter()
        .map(|f| Filter::parse(f).map_err(|e| invalid(py, format!("filters: {e}"))))
        .collect::<PyResult<Vec<_>>>()?;
    let shard = shard
        .map(|(i, n)| {
            Shard::parse(&format!("{i}/{n}")).map_err(|e| invalid(py, format!("shard: {e}")))
        })
        .transpose()?;
    let out_dir = match out {
        Some(o) => o,
        None => std::env::temp_dir().join(format!(
            "point-bench-{}-{}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos())
        )),
    };
    let cancel = Cancel::new();
    let cfg = RunConfig {
        data_dir: data_dir(py, data)?,
        split,
        methods,
        llms,
        model,
        jobs: jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        limit,
        filters,
        seed,
        latencies,
        out_dir,
        progress,
        real_data,
        user: None,
        shard,
        cancel: cancel.clone(),
        variants: None,
        variant_limit: None,
        request_timeout: None,
    };
    let outcome =
        crate::blocking::run(py, &cancel, || runner::run(&cfg))?.map_err(|e| bench_error(py, e))?;
    records(py, outcome)
}

/// Joins output directories (shards of one run) into `out`, as
/// `point-bench merge`, and returns the joined records.
#[pyfunction]
fn merge(py: Python<'_>, dirs: Vec<PathBuf>, out: PathBuf) -> PyResult<Vec<Py<PyAny>>> {
    let cancel = Cancel::new();
    let outcome = crate::blocking::run(py, &cancel, || runner::merge(&dirs, &out))?
        .map_err(|e| bench_error(py, e))?;
    records(py, outcome)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<RunResult>()?;
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(bench_py, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    Ok(())
}
