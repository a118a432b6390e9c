//! The compiled half of the `symtrack` Python package (`symtrack._symtrack`).
//!
//! Every function runs the Rust library in-process and returns the JSON document the CLI
//! prints for the same request (`predict --json` is `predict_json`), so Python and the CLI
//! give the same numbers bit for bit; the Python half (`symtrack/__init__.py`) turns number
//! arrays into NumPy arrays. Parameters come as a file path or as YAML/JSON text (a Python
//! dict is passed as JSON, which is YAML), with `key.path=value` overrides as `--set` takes
//! them. Every failure is a `ValueError` carrying the CLI's one-line message; the GIL is
//! released while the engine runs.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use serde_json::json;
use std::path::PathBuf;
use symtrack::bag::BagReader;
use symtrack::config::{self, LoadedParams};
use symtrack::msgs::decode_json;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Loads and validates the parameters: exactly one of `path` and `text`; relative table
/// paths in `text` resolve against `base_dir` (default: the working directory).
fn load(
    path: Option<PathBuf>,
    text: Option<String>,
    base_dir: Option<PathBuf>,
    overrides: &[String],
) -> PyResult<LoadedParams> {
    match (path, text) {
        (Some(p), None) => config::load(&p, overrides).map_err(value_error),
        (None, Some(t)) => {
            let base = base_dir.unwrap_or_else(|| PathBuf::from("."));
            config::load_str(&t, overrides, &base).map_err(value_error)
        }
        _ => Err(PyValueError::new_err(
            "parameters: give either a file path or the parameter text, not both",
        )),
    }
}

fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(value_error)
}

/// `predict --json`: the vehicle-frame prediction (schema `symtrack.predict/1`).
#[pyfunction]
#[pyo3(signature = (path=None, text=None, base_dir=None, overrides=Vec::new()))]
fn predict_json(
    py: Python<'_>,
    path: Option<PathBuf>,
    text: Option<String>,
    base_dir: Option<PathBuf>,
    overrides: Vec<String>,
) -> PyResult<String> {
    py.detach(|| {
        let loaded = load(path, text, base_dir, &overrides)?;
        let pred = loaded.predict().map_err(value_error)?;
        to_json(&pred)
    })
}

/// Every message of the bags (files or folders of `.mcap` files, merged in log-time order)
/// on `topics` (all topics when empty), decoded: `{"messages": [{topic, type, log_time_ns,
/// publish_time_ns, message}], "warnings": [...]}`. Damage the reader skips and messages of
/// types this crate does not know become warnings, not errors.
#[pyfunction]
#[pyo3(signature = (paths, topics=Vec::new()))]
fn read_bag_json(py: Python<'_>, paths: Vec<PathBuf>, topics: Vec<String>) -> PyResult<String> {
    py.detach(|| {
        let mut reader = BagReader::open(&paths).map_err(value_error)?;
        let mut messages = Vec::new();
        let mut warnings = Vec::new();
        for item in reader.by_ref() {
            let m = match item {
                Ok(m) => m,
                Err(e) => {
                    warnings.push(e.to_string());
                    continue;
                }
            };
            if !topics.is_empty() && !topics.iter().any(|t| t == m.topic()) {
                continue;
            }
            match decode_json(m.type_name(), &m.data) {
                Ok(message) => messages.push(json!({
                    "topic": m.topic(),
                    "type": m.type_name(),
                    "log_time_ns": m.log_time_ns,
                    "publish_time_ns": m.publish_time_ns,
                    "message": message,
                })),
                Err(e) => warnings.push(format!(
                    "{} at log time {} ns: {e}",
                    m.topic(),
                    m.log_time_ns
                )),
            }
        }
        for d in reader.damage() {
            warnings.push(format!("{}: {}", d.path.display(), d.error));
        }
        to_json(&json!({ "messages": messages, "warnings": warnings }))
    })
}

/// The version of the Rust crate the package was built from.
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _symtrack(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(predict_json, m)?)?;
    m.add_function(wrap_pyfunction!(read_bag_json, m)?)?;
    m.add("__version__", version())?;
    Ok(())
}
