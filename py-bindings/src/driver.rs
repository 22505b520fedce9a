//! `point_bench.Driver`: point's stack driving an external simulator
//! (`point_bench::external`), one observation dict per 0.1 s tick.

use crate::convert::{error, from_py, invalid, to_py};
use crate::schedule::{Interpretation, schedule_arg};
use point_bench::dataset::user::parse_intents;
use point_bench::external::{self, DriverConfig, DriverError, ExternalObservation};
use point_bench::method::{LlmSpec, Method};
use pyo3::prelude::*;

/// Drives any simulator that can describe its state: `reset(observation)`
/// at the start of an episode, then `step(observation)` every 0.1 s of
/// simulated time, which returns `(acceleration m/s², steering angle rad)`.
/// The observation dict is documented in the README and in the module
/// `point_bench.adapters`; frames are right-handed, SI units.
#[pyclass(unsendable, module = "point_bench")]
pub struct Driver {
    inner: external::Driver,
}

fn driver_error(py: Python<'_>, e: DriverError) -> PyErr {
    match e {
        DriverError::Observation(_) | DriverError::Map(_) | DriverError::Config(_) => {
            invalid(py, e.to_string())
        }
        DriverError::Schedule(_) => error(py, "ScheduleError", e.to_string()),
        DriverError::Backend(_) => error(py, "BackendError", e.to_string()),
        DriverError::NotReset => error(py, "Error", e.to_string()),
    }
}

#[pymethods]
impl Driver {
    /// A driver for `instruction` (interpreted on `reset` with `llm`), or
    /// for a ready `schedule` (JSON text, DSL text, a dict or a
    /// `Schedule`), with `method` `ours` (default), `ours:no-context`,
    /// `single:<planner>`, `idm` or `pdm-closed`. `latency` (simulated s)
    /// delays the schedule; `intents` (with `target_speed`, `place`) are
    /// what the `oracle` backend answers; `horizon` bounds the schedule's
    /// timeouts.
    #[new]
    #[pyo3(signature = (instruction=None, schedule=None, llm="rules", model=None, method="ours", latency=0.0, intents=None, target_speed=None, place=None, horizon=60.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        instruction: Option<String>,
        schedule: Option<&Bound<'_, PyAny>>,
        llm: &str,
        model: Option<String>,
        method: &str,
        latency: f64,
        intents: Option<Vec<String>>,
        target_speed: Option<f64>,
        place: Option<String>,
        horizon: f64,
    ) -> PyResult<Driver> {
        let llm = LlmSpec::parse(llm).map_err(|e| invalid(py, format!("llm: {e}")))?;
        let method = Method::parse(method).map_err(|e| invalid(py, format!("method: {e}")))?;
        let schedule = schedule
            .filter(|s| !s.is_none())
            .map(schedule_arg)
            .transpose()?;
        let label = match intents {
            Some(list) => Some((
                parse_intents(&list.join(",")).map_err(|e| invalid(py, format!("intents: {e}")))?,
                target_speed,
                place,
            )),
            None => None,
        };
        let inner = external::Driver::new(DriverConfig {
            instruction,
            schedule,
            llm,
            model,
            method,
            latency,
            label,
            horizon,
        })
        .map_err(|e| driver_error(py, e))?;
        Ok(Driver { inner })
    }

    /// Starts an episode on its first observation (lanes required):
    /// interprets the instruction in this scene. Returns the
    /// `Interpretation`, or `None` for a given schedule or a baseline.
    fn reset(
        &mut self,
        py: Python<'_>,
        observation: &Bound<'_, PyAny>,
    ) -> PyResult<Option<Interpretation>> {
        let obs: ExternalObservation = from_py(observation, "observation")?;
        let interp = self.inner.reset(&obs).map_err(|e| driver_error(py, e))?;
        interp.map(|i| Interpretation::of(py, i)).transpose()
    }

    /// One tick: `(acceleration, steering)` in m/s² and rad (positive
    /// steers left), to apply for the next 0.1 s.
    fn step(&mut self, py: Python<'_>, observation: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let obs: ExternalObservation = from_py(observation, "observation")?;
        let c = self.inner.step(&obs).map_err(|e| driver_error(py, e))?;
        Ok((c.acceleration, c.steering))
    }

    /// The decision trace so far: one dict per tick with the planner, its
    /// command and status, the schedule step that emitted it, the
    /// interpreter's events of that tick (trigger values, timeouts,
    /// guards), safety interventions and the control.
    fn trace(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.inner.trace())
    }

    /// The interpretation made at the last reset, if any.
    #[getter]
    fn interpretation(&self, py: Python<'_>) -> PyResult<Option<Interpretation>> {
        self.inner
            .interpretation()
            .map(|i| Interpretation::of(py, i))
            .transpose()
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Driver(method={:?}, llm={:?}, instruction={:?})",
            c.method.to_string(),
            c.llm.to_string(),
            c.instruction
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Driver>()
}
