//! The LLM backends of a call, from the CLI's `--llm` spelling.

use crate::convert::{error, invalid};
use point_bench::backends::Backends;
use point_bench::method::LlmSpec;
use pyo3::prelude::*;

/// A backend spec and its backends, or the `ValueError` of a bad spec.
pub fn backends(py: Python<'_>, llm: &str, model: Option<&str>) -> PyResult<(LlmSpec, Backends)> {
    let spec = LlmSpec::parse(llm).map_err(|e| invalid(py, format!("llm: {e}")))?;
    let b = Backends::new(std::slice::from_ref(&spec), model)
        .map_err(|e| error(py, "BackendError", e.to_string()))?;
    Ok((spec, b))
}
