//! Parameter files: ROS 2 parameter-file YAML
//! (`symtrack: { ros__parameters: { track: …, vehicle: …, … } }`), validated on load — the top
//! adapter of the library: nothing below imports it.
//!
//! Every problem is reported as one [`ConfigError`] naming the key path, the value and the
//! allowed range; the same validation runs on command-line overrides (`--set a.b=v`).
//! [`LoadedParams::build`] turns a valid parameter set into [`EngineInputs`](crate::predict::EngineInputs),
//! [`LoadedParams::track_model`] and [`LoadedParams::monitor_config`] into the monitor's inputs.
//!
//! Files: [`schema`] (the keys and defaults), `validate`, `overrides`, [`csv`] (table files),
//! `build`, `node` (the `node:` section), `error`.

mod build;
pub mod csv;
mod error;
mod node;
mod overrides;
pub mod schema;
mod validate;

pub use error::ConfigError;
pub use node::*;
pub use overrides::apply_override;
pub use schema::*;

use csv::read_irregularity_table;
use serde_norway::Value;
use std::path::{Path, PathBuf};

/// Node name under which the parameters live in the YAML file.
pub const NODE_KEY: &str = "symtrack";

/// A validated parameter set plus where it came from (for relative table paths).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedParams {
    pub params: Params,
    pub base_dir: PathBuf,
    /// Irregularity table rows (n in 1/m, S in m²/(1/m)) if the spectrum is a table.
    pub table: Option<(Vec<f64>, Vec<f64>)>,
}

/// Reads, applies `overrides` (`key.path=value`, relative to `ros__parameters`) and validates.
pub fn load(path: &Path, overrides: &[String]) -> Result<LoadedParams, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_str(&text, overrides, &base_dir)
}

/// As [`load`] from YAML text; relative paths in it resolve against `base_dir`.
pub fn load_str(
    text: &str,
    overrides: &[String],
    base_dir: &Path,
) -> Result<LoadedParams, ConfigError> {
    let mut root: Value = serde_norway::from_str(text).map_err(|e| ConfigError::Parse {
        path: "(file)".into(),
        message: e.to_string(),
    })?;
    for o in overrides {
        apply_override(&mut root, o)?;
    }
    let file: ParamFile = serde_path_to_error::deserialize(root).map_err(|e| {
        let path = e.path().to_string();
        let path = path
            .strip_prefix(&format!("{NODE_KEY}.ros__parameters."))
            .unwrap_or(&path)
            .to_string();
        ConfigError::Parse {
            path,
            message: clean_serde_message(&e.inner().to_string()),
        }
    })?;
    let params = file.symtrack.ros__parameters;
    params.validate()?;
    let table = match &params.irregularity.table {
        Some(t) if params.irregularity.spectrum == SpectrumKind::Table => {
            Some(read_irregularity_table(t, base_dir)?)
        }
        _ => None,
    };
    Ok(LoadedParams {
        params,
        base_dir: base_dir.to_path_buf(),
        table,
    })
}

fn clean_serde_message(m: &str) -> String {
    // serde_norway appends " at line L column C"; keep it — it helps users find the key.
    m.to_string()
}

#[cfg(test)]
mod tests;
