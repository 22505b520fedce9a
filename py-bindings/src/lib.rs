//! The Python wheel of point, `import point_bench`: pyo3 bindings over the
//! bench crate's public API, so that schedules, interpretation, scenarios,
//! closed-loop runs, the benchmark and the external-simulator driver are
//! usable from Python with plain objects (dicts, lists, NumPy arrays).
//!
//! This crate is the compiled module `point_bench._native`; the Python
//! package around it (`python/point_bench`) re-exports it, defines the
//! exception hierarchy, the highway-env adapter and the Ray runner. Long
//! calls release the GIL and stop on Ctrl-C through the same cancellation
//! token the CLI's signal handler sets ([`blocking`]).

use pyo3::prelude::*;

mod blocking;
mod convert;
mod driver;
mod llm;
mod runs;
mod schedule;

/// The compiled half of `point_bench`.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    schedule::register(m)?;
    runs::register(m)?;
    driver::register(m)?;
    Ok(())
}
