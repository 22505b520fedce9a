//! Crossing the language boundary: serde values to and from plain Python
//! objects (through the standard `json` module, so dicts, lists, floats
//! and `None` come out), and Rust errors to `point_bench`'s exceptions.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyString;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// `value` as plain Python objects.
pub fn to_py<T: Serialize>(py: Python<'_>, value: &T) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| PyValueError::new_err(format!("cannot convert to Python: {e}")))?;
    json_to_py(py, &text)
}

/// A JSON text as plain Python objects.
pub fn json_to_py(py: Python<'_>, text: &str) -> PyResult<Py<PyAny>> {
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// A plain Python object (dict, list, numbers, strings) as JSON text.
pub fn py_to_json(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(s) = obj.cast::<PyString>() {
        return s.extract::<String>();
    }
    let json = obj.py().import("json")?;
    json.call_method1("dumps", (obj,))?.extract()
}

/// A plain Python object read as `T`; a mismatch is a `ValueError` that
/// names the path of the offending field (`what`: the argument).
pub fn from_py<T: DeserializeOwned>(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<T> {
    let text = obj
        .py()
        .import("json")?
        .call_method1("dumps", (obj,))
        .map_err(|e| PyValueError::new_err(format!("{what}: not a plain dict/list value: {e}")))?
        .extract::<String>()?;
    let de = &mut serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let at = e.path().to_string();
        let at = if at == "." {
            String::new()
        } else {
            format!(".{at}")
        };
        invalid(obj.py(), format!("{what}{at}: {}", e.inner()))
    })
}

/// An exception of `point_bench.errors` named `kind`, with `message`.
pub fn error(py: Python<'_>, kind: &str, message: impl Into<String>) -> PyErr {
    let message = message.into();
    match py
        .import("point_bench.errors")
        .and_then(|m| m.getattr(kind))
    {
        Ok(cls) => match cls.call1((message.clone(),)) {
            Ok(e) => PyErr::from_value(e),
            Err(e) => e,
        },
        // The package is not importable (the module used on its own):
        // still a typed, catchable error.
        Err(_) => PyValueError::new_err(message),
    }
}

/// Bad input: `point_bench.InvalidInput` (a `ValueError`).
pub fn invalid(py: Python<'_>, message: impl Into<String>) -> PyErr {
    error(py, "InvalidInput", message)
}
