//! The compiled half of the `symtrack` Python package (`symtrack._symtrack`).
//!
//! Every function runs the Rust library in-process and returns the JSON document the CLI
//! prints for the same request (`predict --json` is `predict_json`; `modes_json`,
//! `wayside_json`, `check_json` and `replay_json` call the same [`symtrack::jobs`] as the
//! CLI), so Python and the CLI give the same numbers bit for bit; the Python half (`symtrack/__init__.py`) turns number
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
use symtrack::jobs::check::{CheckRequest, RecordRequest, SyntheticRequest};
use symtrack::jobs::replay::{ReplayEvent, ReplayOptions};
use symtrack::jobs::{self, JobError};
use symtrack::msgs::decode_json;
use symtrack::simulation::MainsHum;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The parameters of a request, as the Python half passes them: `(path, text, base_dir,
/// overrides)` — exactly one of the file `path` and the YAML/JSON `text`; relative table
/// paths in `text` resolve against `base_dir` (default: the working directory); `key=value`
/// overrides as `--set` takes them.
#[derive(FromPyObject)]
struct Params(
    Option<PathBuf>,
    Option<String>,
    Option<PathBuf>,
    Vec<String>,
);

impl Params {
    /// Loads and validates the parameters.
    fn load(self) -> PyResult<LoadedParams> {
        let Params(path, text, base_dir, overrides) = self;
        match (path, text) {
            (Some(p), None) => config::load(&p, &overrides).map_err(value_error),
            (None, Some(t)) => {
                let base = base_dir.unwrap_or_else(|| PathBuf::from("."));
                config::load_str(&t, &overrides, &base).map_err(value_error)
            }
            _ => Err(PyValueError::new_err(
                "parameters: give either a file path or the parameter text, not both",
            )),
        }
    }
}

/// A job's failure with the command line's message (parameter errors without its
/// `invalid parameter:` prefix, as `load` gives them).
fn job_error(e: JobError) -> PyErr {
    value_error(e)
}

fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(value_error)
}

/// `predict --json`: the vehicle-frame prediction (schema `symtrack.predict/1`).
#[pyfunction]
fn predict_json(py: Python<'_>, params: Params) -> PyResult<String> {
    py.detach(|| {
        let loaded = params.load()?;
        let pred = loaded.predict().map_err(value_error)?;
        to_json(&pred)
    })
}

/// `modes --json`: the finite-rail natural frequencies (schema `symtrack.modes/1`).
#[pyfunction]
fn modes_json(py: Python<'_>, params: Params) -> PyResult<String> {
    py.detach(|| {
        let loaded = params.load()?;
        let modes = jobs::modes::compute(&loaded).map_err(job_error)?;
        to_json(&modes.document())
    })
}

/// `predict --wayside SENSOR --json`: the pass-by prediction of a fixed rail sensor
/// (schema `symtrack.wayside/1`).
#[pyfunction]
fn wayside_json(py: Python<'_>, params: Params, sensor: String) -> PyResult<String> {
    py.detach(|| {
        let loaded = params.load()?;
        let pred = jobs::wayside::predict(&loaded, &sensor).map_err(job_error)?;
        to_json(&pred)
    })
}

/// `check --json`: one passage (synthetic for `synthetic`, else the CSV `record`) against the
/// healthy configured model (schema `symtrack.check/1`). Numbers as the command line's
/// options (`hum` = (frequency Hz, amplitude m/s²)); `passage_s` is `START:END`.
#[pyfunction]
#[pyo3(signature = (
    params, synthetic=None, record=None, passage_s=None, seed=1, duration_s=None, sample_rate_hz=None, noise_floor=None, hum=None,
    pad_factor=None, mount_hz=None, mount_damping=None
))]
#[allow(clippy::too_many_arguments)]
fn check_json(
    py: Python<'_>,
    params: Params,
    synthetic: Option<String>,
    record: Option<PathBuf>,
    passage_s: Option<String>,
    seed: u64,
    duration_s: Option<f64>,
    sample_rate_hz: Option<f64>,
    noise_floor: Option<f64>,
    hum: Option<(f64, f64)>,
    pad_factor: Option<f64>,
    mount_hz: Option<f64>,
    mount_damping: Option<f64>,
) -> PyResult<String> {
    py.detach(|| {
        let preset = synthetic
            .as_deref()
            .map(jobs::check::preset)
            .transpose()
            .map_err(job_error)?;
        let loaded = params.load()?;
        let record = match (preset, record) {
            (Some(preset), None) => RecordRequest::Synthetic(SyntheticRequest {
                preset,
                seed,
                duration_s,
                sample_rate_hz,
                mains_hum: hum.map(|(frequency_hz, amplitude_mps2)| MainsHum {
                    frequency_hz,
                    amplitude_mps2,
                }),
                pad_factor,
                mount_hz,
                mount_damping,
            }),
            (None, Some(path)) => RecordRequest::File { path, passage_s },
            _ => {
                return Err(value_error(format!(
                    "check: give synthetic=PRESET (one of {}) or record=FILE.csv, not both",
                    symtrack::simulation::FaultPreset::names()
                )));
            }
        };
        let request = CheckRequest {
            record,
            noise_floor_psd: noise_floor,
        };
        let outcome = jobs::check::run(&loaded, &request).map_err(job_error)?;
        to_json(&outcome.report())
    })
}

/// `replay --report`: the bags through the monitoring pipeline: `{"report": <schema
/// symtrack.replay/1>, "warnings": [...]}` (the lines the command line prints as warnings:
/// sensors judged in the vehicle frame, damaged input).
#[pyfunction]
#[pyo3(signature = (
    inputs, params, sensors=Vec::new(), tick_s=None, no_crc=false
))]
fn replay_json(
    py: Python<'_>,
    inputs: Vec<PathBuf>,
    params: Params,
    sensors: Vec<String>,
    tick_s: Option<f64>,
    no_crc: bool,
) -> PyResult<String> {
    py.detach(|| {
        let opts = ReplayOptions {
            sensors,
            tick_s,
            no_crc,
            keep_messages: false,
        };
        jobs::replay::validate(&inputs, &opts).map_err(job_error)?;
        let loaded = params.load()?;
        let mut warnings = Vec::new();
        let outcome = jobs::replay::run(&inputs, &loaded, &opts, &mut |event| {
            if let ReplayEvent::Warning(w) = event {
                warnings.push(w.to_string());
            }
        })
        .map_err(job_error)?;
        warnings.extend(outcome.damage_warnings());
        to_json(&json!({ "report": outcome.report(), "warnings": warnings }))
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
    m.add_function(wrap_pyfunction!(modes_json, m)?)?;
    m.add_function(wrap_pyfunction!(wayside_json, m)?)?;
    m.add_function(wrap_pyfunction!(check_json, m)?)?;
    m.add_function(wrap_pyfunction!(replay_json, m)?)?;
    m.add_function(wrap_pyfunction!(read_bag_json, m)?)?;
    m.add("__version__", version())?;
    Ok(())
}
