//! Schedules from Python: `Schedule.parse`, `check`, `schema` and
//! `interpret` (instruction + context → checked schedule, with any
//! backend of the CLI).

use crate::convert::{error, from_py, invalid, json_to_py, py_to_json, to_py};
use crate::llm::backends;
use point_bench::backends::SealedLabel;
use point_bench::interpretation;
use point_bench::method::LlmSpec;
use point_llm_client::interpreter::{Interpreter, OracleInterpreter};
use point_schedule_dsl::diagnostic::{self, Diagnostic as DslDiagnostic};
use point_schedule_dsl::document::Format;
use point_schedule_dsl::{Context, Document};
use point_sim::{SceneGraph, Vec2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use serde::Deserialize;
use std::path::PathBuf;

/// One finding of the checker.
#[pyclass(frozen, get_all, module = "point_bench")]
#[derive(Clone)]
pub struct Diagnostic {
    /// Stable code, e.g. `E201`.
    code: String,
    /// The code's name, e.g. `speed_above_limit`.
    name: String,
    /// `error` or `warning`.
    severity: String,
    /// What is wrong.
    message: String,
    /// How to fix it.
    help: String,
    /// JSON pointer of the offending node (`/steps/0/plan/target_speed`).
    pointer: String,
    /// `(offset, length)` in bytes into the source text, when known.
    span: Option<(usize, usize)>,
    /// `(line, column)`, 1-based, when the span is known.
    line_column: Option<(usize, usize)>,
}

#[pymethods]
impl Diagnostic {
    fn __repr__(&self) -> String {
        format!(
            "Diagnostic({} {} at {:?}: {})",
            self.code, self.severity, self.pointer, self.message
        )
    }

    /// The diagnostic as a dict, as `point-bench check --format json` prints it.
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let d = PyDict::new(py);
        d.set_item("code", &self.code)?;
        d.set_item("name", &self.name)?;
        d.set_item("severity", &self.severity)?;
        d.set_item("message", &self.message)?;
        d.set_item("help", &self.help)?;
        d.set_item("pointer", &self.pointer)?;
        d.set_item("span", self.span)?;
        Ok(d.into_any().unbind())
    }
}

/// Converts the checker's findings, locating spans in `text`.
pub fn diagnostics(found: &[DslDiagnostic], text: Option<&str>) -> Vec<Diagnostic> {
    let json = diagnostic::to_json(found, text);
    found
        .iter()
        .zip(json.as_array().into_iter().flatten())
        .map(|(d, j)| Diagnostic {
            code: d.code.as_str().to_string(),
            name: d.code.name().to_string(),
            severity: j["severity"].as_str().unwrap_or("error").to_string(),
            message: d.message.clone(),
            help: d.help.clone(),
            pointer: d.pointer.clone(),
            span: d.span.map(|s| (s.offset, s.len)),
            line_column: match (&j["span"]["line"], &j["span"]["column"]) {
                (serde_json::Value::Number(l), serde_json::Value::Number(c)) => Some((
                    l.as_u64().unwrap_or(0) as usize,
                    c.as_u64().unwrap_or(0) as usize,
                )),
                _ => None,
            },
        })
        .collect()
}

/// A schedule with its source text.
#[pyclass(frozen, module = "point_bench")]
pub struct Schedule {
    doc: Document,
}

/// Reads a schedule from JSON text, DSL text or a dict.
fn document(source: &Bound<'_, PyAny>) -> PyResult<Document> {
    let py = source.py();
    let (text, format) = if let Ok(s) = source.cast::<PyString>() {
        let t = s.extract::<String>()?;
        let f = Format::detect("<schedule>", &t);
        (t, f)
    } else if source.is_instance_of::<PyDict>() {
        (py_to_json(source)?, Format::Json)
    } else if let Ok(s) = source.cast::<Schedule>() {
        return Ok(s.get().doc.clone());
    } else {
        return Err(invalid(
            py,
            "a schedule is JSON text, DSL text, a dict or a Schedule",
        ));
    };
    Document::parse("<schedule>", &text, format).map_err(|e| {
        let found: Vec<DslDiagnostic> = e.diagnostic().cloned().into_iter().collect();
        schedule_error(py, &e.render(), &found, &text)
    })
}

/// `point_bench.ScheduleError` (a `ValueError`) carrying its diagnostics.
fn schedule_error(py: Python<'_>, message: &str, found: &[DslDiagnostic], text: &str) -> PyErr {
    let err = error(py, "ScheduleError", message.trim_end().to_string());
    let list: Vec<Diagnostic> = diagnostics(found, Some(text));
    if let Ok(list) = list
        .into_iter()
        .map(|d| Py::new(py, d))
        .collect::<PyResult<Vec<_>>>()
    {
        let _ = err.value(py).setattr("diagnostics", list);
    }
    err
}

#[pymethods]
impl Schedule {
    /// Parses JSON text, DSL text or a dict. Raises `ScheduleError` (a
    /// `ValueError`) with `.diagnostics` when the source is malformed.
    #[staticmethod]
    fn parse(source: &Bound<'_, PyAny>) -> PyResult<Schedule> {
        Ok(Schedule {
            doc: document(source)?,
        })
    }

    /// The JSON wire format, indented.
    fn to_json(&self) -> String {
        point_schedule_dsl::json::to_json_pretty(&self.doc.schedule)
    }

    /// The text syntax.
    fn to_text(&self) -> String {
        point_schedule_dsl::syntax::print(&self.doc.schedule)
    }

    /// The schedule as a dict (the JSON wire format).
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        json_to_py(py, &self.to_json())
    }

    /// The declared behaviour sequence.
    #[getter]
    fn behaviours(&self) -> Vec<String> {
        self.doc
            .schedule
            .behaviours
            .iter()
            .map(|b| b.name().to_string())
            .collect()
    }

    /// The intents the schedule states it realizes (dicts).
    #[getter]
    fn intents(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.doc.schedule.intents)
    }

    /// The step ids, in order.
    #[getter]
    fn steps(&self) -> Vec<String> {
        self.doc
            .schedule
            .steps
            .iter()
            .map(|s| s.id.clone())
            .collect()
    }

    /// Checks the schedule in `context` (see `check`).
    #[pyo3(signature = (context=None))]
    fn check(&self, context: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Diagnostic>> {
        let ctx = context_of(context)?;
        Ok(diagnostics(&self.doc.check(&ctx), Some(&self.doc.text)))
    }

    fn __repr__(&self) -> String {
        format!("Schedule(behaviours={:?})", self.behaviours())
    }
}

impl Schedule {
    /// The AST.
    pub fn ast(&self) -> &point_schedule_dsl::ast::Schedule {
        &self.doc.schedule
    }
}

/// A schedule argument (text, dict or `Schedule`) as its AST.
pub fn schedule_arg(source: &Bound<'_, PyAny>) -> PyResult<point_schedule_dsl::ast::Schedule> {
    Ok(document(source)?.schedule)
}

/// The context dict of `check` and `interpret`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ContextArgs {
    lane_count: Option<usize>,
    ego_lane: Option<usize>,
    speed_limit: Option<f64>,
    ego_speed: Option<f64>,
    horizon: Option<f64>,
    pois: Option<Vec<PoiArg>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoiArg {
    name: String,
    lane_index: Option<usize>,
    x: Option<f64>,
    y: Option<f64>,
}

/// A context from `None` (nothing known), a dict, or a `Scenario`.
pub fn context_of(context: Option<&Bound<'_, PyAny>>) -> PyResult<Context> {
    let Some(c) = context.filter(|c| !c.is_none()) else {
        return Ok(Context::unknown());
    };
    if let Ok(s) = c.cast::<crate::runs::Scenario>() {
        return s.get().context(c.py());
    }
    let a: ContextArgs = from_py(c, "context")?;
    Ok(Context {
        lane_count: a.lane_count,
        ego_lane: a.ego_lane,
        speed_limit: a.speed_limit,
        ego_speed: a.ego_speed,
        horizon: a.horizon,
        pois: a.pois.map(|ps| {
            ps.into_iter()
                .map(|p| point_schedule_dsl::context::PoiInfo {
                    name: p.name,
                    lane_index: p.lane_index,
                    world: p.x.zip(p.y).map(|(x, y)| Vec2::new(x, y)),
                })
                .collect()
        }),
    })
}

/// Checks a schedule (JSON text, DSL text, a dict or a `Schedule`) in
/// `context` (a dict with lane_count, ego_lane, speed_limit, ego_speed,
/// horizon and pois, or a `Scenario`, or `None` for the scene-independent
/// checks). A malformed source gives its one parse diagnostic.
#[pyfunction]
#[pyo3(signature = (schedule, context=None))]
fn check(
    schedule: &Bound<'_, PyAny>,
    context: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Py<Diagnostic>>> {
    let ctx = context_of(context)?;
    let py = schedule.py();
    match document(schedule) {
        Ok(doc) => diagnostics(&doc.check(&ctx), Some(&doc.text))
            .into_iter()
            .map(|d| Py::new(py, d))
            .collect(),
        Err(e) => {
            // A parse failure is a finding, as `point-bench check` reports it.
            match e.value(py).getattr("diagnostics") {
                Ok(d) => d.extract(),
                Err(_) => Err(e),
            }
        }
    }
}

/// The schedule JSON Schema (strict dialect, for structured output), as a dict.
#[pyfunction]
fn schema(py: Python<'_>) -> PyResult<Py<PyAny>> {
    json_to_py(py, &point_schedule_dsl::schema::json_schema_string())
}

/// What an interpreter made of an instruction.
#[pyclass(frozen, get_all, module = "point_bench")]
pub struct Interpretation {
    /// The planned behaviour sequence.
    behaviours: Vec<String>,
    /// The intents the schedule states (dicts); empty after a fallback.
    intents: Py<PyAny>,
    /// The schedule that runs (a dict), lane keeping after a fallback.
    schedule: Py<PyAny>,
    /// Findings: warnings of an accepted schedule, or why it fell back.
    diagnostics: Py<PyAny>,
    /// No schedule was accepted; lane keeping runs instead.
    fallback: bool,
    /// Whether the repair round was needed and succeeded.
    repaired: bool,
    /// `{"calls", "prompt_tokens", "completion_tokens", "latency_ms"}`.
    usage: Py<PyAny>,
    /// The full interpretation record: prompt version, scene text, every
    /// raw reply and stage failure.
    record: Py<PyAny>,
}

#[pymethods]
impl Interpretation {
    fn __repr__(&self) -> String {
        format!(
            "Interpretation(behaviours={:?}, fallback={})",
            self.behaviours, self.fallback
        )
    }
}

impl Interpretation {
    /// From the bench's interpretation.
    pub fn of(py: Python<'_>, i: &interpretation::Interpretation) -> PyResult<Interpretation> {
        let r = &i.record;
        Ok(Interpretation {
            behaviours: i.behaviours.iter().map(|b| b.name().to_string()).collect(),
            intents: to_py(py, &i.intents)?,
            schedule: to_py(py, &i.schedule)?,
            diagnostics: to_py(py, &i.diagnostics)?,
            fallback: i.fallback,
            repaired: r.repaired,
            usage: to_py(
                py,
                &serde_json::json!({
                    "calls": i.calls,
                    "prompt_tokens": r.usage.prompt_tokens,
                    "completion_tokens": r.usage.completion_tokens,
                    "latency_ms": r.latency_ms,
                }),
            )?,
            record: to_py(py, r)?,
        })
    }
}

/// Interprets `instruction` in `context` (a dict as for `check`, or a
/// `Scenario`, whose first tick's scene is described to the model) with
/// `llm`: `rules`, `oracle` (labels of the dataset's instructions), `local`,
/// an http(s):// URL (with `model`), `record:FILE@TARGET` or
/// `replay:FILE[@TARGET]`.
#[pyfunction]
#[pyo3(signature = (instruction, context=None, llm="rules", model=None, data=None, with_context=true))]
fn interpret(
    py: Python<'_>,
    instruction: &str,
    context: Option<&Bound<'_, PyAny>>,
    llm: &str,
    model: Option<&str>,
    data: Option<PathBuf>,
    with_context: bool,
) -> PyResult<Interpretation> {
    let ctx = context_of(context)?;
    let scene: Option<SceneGraph> = match context {
        Some(c) => match c.cast::<crate::runs::Scenario>() {
            Ok(s) => Some(s.get().first_scene(py)?),
            Err(_) => None,
        },
        None => None,
    };
    let (spec, backends) = backends(py, llm, model)?;
    let cancel = point_bench::cancel::Cancel::new();
    let interp = match &spec {
        LlmSpec::Oracle => {
            let dir = crate::runs::data_dir(py, data)?;
            let labels = dir.join("instructions.jsonl");
            let oracle = OracleInterpreter::load(&labels)
                .map_err(|e| error(py, "BenchError", format!("oracle labels: {e}")))?;
            let record = crate::blocking::run(py, &cancel, || {
                backends.block_on(oracle.interpret(instruction, scene.as_ref(), &ctx, with_context))
            })?;
            interpretation::Interpretation::from_record(record, &ctx).1
        }
        _ => {
            let label = SealedLabel::stated(Vec::new(), None, None);
            crate::blocking::run(py, &cancel, || {
                interpretation::interpret_in(
                    instruction,
                    &label,
                    &spec,
                    &backends,
                    scene.as_ref(),
                    &ctx,
                    with_context,
                )
                .1
            })?
        }
    };
    Interpretation::of(py, &interp)
}

/// Where the shipped dataset is found: `data`, then `$POINT_DATA`, then
/// the package data installed with the wheel, then the repository.
#[pyfunction]
#[pyo3(signature = (data=None))]
fn data_dir(py: Python<'_>, data: Option<PathBuf>) -> PyResult<PathBuf> {
    crate::runs::data_dir(py, data)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Diagnostic>()?;
    m.add_class::<Schedule>()?;
    m.add_class::<Interpretation>()?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(schema, m)?)?;
    m.add_function(wrap_pyfunction!(interpret, m)?)?;
    m.add_function(wrap_pyfunction!(data_dir, m)?)?;
    Ok(())
}
