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

mod analysis;
mod build;
mod consist;
pub mod csv;
mod error;
mod identification;
mod node;
mod overrides;
mod roughness;
pub mod schema;
mod validate;
mod wayside;

pub use consist::ConsistConfig;
pub use error::ConfigError;
pub use identification::IdentificationConfig;
pub use node::*;
pub use overrides::apply_override;
pub use schema::*;
pub use wayside::{SensorFrame, WaysideConfig, WaysideSensorConfig};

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
    /// The long-wave spectrum joined to `irregularity.roughness`, if configured.
    pub(crate) combined_spectrum: Option<crate::model::irregularity::Spectrum>,
    /// `irregularity.contact_filter`, if enabled.
    pub(crate) contact_filter: Option<crate::model::contact_filter::ContactFilter>,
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

/// Several parameter files layered in order: each later file overrides the earlier ones key
/// by key (YAML mappings are merged recursively; scalars and sequences are replaced whole),
/// e.g. `paper.yaml` then a `site.yaml` overlay written by `symtrack calibrate`. Then
/// `overrides` apply and the result is validated once. Relative table paths resolve against
/// the first file's directory. One path is [`load`].
pub fn load_layered(paths: &[PathBuf], overrides: &[String]) -> Result<LoadedParams, ConfigError> {
    let Some(first) = paths.first() else {
        return Err(ConfigError::Parse {
            path: "(file)".into(),
            message: "no parameter file given".into(),
        });
    };
    if paths.len() == 1 {
        return load(first, overrides);
    }
    let mut root: Option<Value> = None;
    for path in paths {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        let v = parse_root(&text)?;
        root = Some(match root {
            None => v,
            Some(mut base) => {
                node::merge(&mut base, v);
                base
            }
        });
    }
    let base_dir = first.parent().map(Path::to_path_buf).unwrap_or_default();
    load_value(root.unwrap_or(Value::Null), overrides, &base_dir)
}

fn parse_root(text: &str) -> Result<Value, ConfigError> {
    let root: Value = serde_norway::from_str(text).map_err(|e| ConfigError::Parse {
        path: "(file)".into(),
        message: e.to_string(),
    })?;
    reject_tags(&root, "")?;
    Ok(root)
}

/// As [`load`] from YAML text; relative paths in it resolve against `base_dir`.
pub fn load_str(
    text: &str,
    overrides: &[String],
    base_dir: &Path,
) -> Result<LoadedParams, ConfigError> {
    load_value(parse_root(text)?, overrides, base_dir)
}

fn load_value(
    root: Value,
    overrides: &[String],
    base_dir: &Path,
) -> Result<LoadedParams, ConfigError> {
    let mut root = node::select_node_sections(root, overrides)?;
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
    params.validate().map_err(shorten_value)?;
    let table = match &params.irregularity.table {
        Some(t) if params.irregularity.spectrum == SpectrumKind::Table => {
            Some(read_irregularity_table(t, base_dir)?)
        }
        _ => None,
    };
    let mut loaded = LoadedParams {
        params,
        base_dir: base_dir.to_path_buf(),
        table,
        combined_spectrum: None,
        contact_filter: None,
    };
    let long_wave = loaded.build(None);
    loaded.combined_spectrum =
        roughness::combined_spectrum(&loaded.params, long_wave.irregularity.spectrum, base_dir)?;
    loaded.contact_filter =
        roughness::contact_filter(&loaded.params, long_wave.static_wheel_load_n)?;
    // The car spacing against the vehicle's wheel extent needs the built vehicle.
    loaded.consist()?;
    Ok(loaded)
}

/// Refuses YAML tags (`!custom 5`, `!!binary …`): a ROS 2 parameter file has none, and
/// serde would otherwise read the tagged value as if the tag were not there. The error names
/// the key path (relative to `ros__parameters` when inside it) and the tag (at most 64
/// characters of it).
fn reject_tags(v: &Value, path: &str) -> Result<(), ConfigError> {
    let child = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match v {
        Value::Tagged(t) => {
            let shown = path
                .strip_prefix(&format!("{NODE_KEY}.ros__parameters."))
                .unwrap_or(path);
            let tag: String = t.tag.to_string().chars().take(64).collect();
            Err(ConfigError::Parse {
                path: if shown.is_empty() {
                    "(file)".into()
                } else {
                    shown.into()
                },
                message: format!("YAML tag {tag} is not allowed in a parameter file"),
            })
        }
        Value::Sequence(items) => items
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| reject_tags(x, &child(&i.to_string()))),
        Value::Mapping(m) => m.iter().try_for_each(|(k, x)| {
            reject_tags(k, path)?;
            let key: String = match k {
                Value::String(s) => s.chars().take(64).collect(),
                _ => "?".into(),
            };
            reject_tags(x, &child(&key))
        }),
        _ => Ok(()),
    }
}

/// Longest value an error message quotes (characters); longer ones are cut and their size
/// given, so a hostile value (a 50 MiB `node.name`) still gives a one-line error.
const MAX_SHOWN_VALUE_CHARS: usize = 80;

fn shorten_value(e: ConfigError) -> ConfigError {
    match e {
        ConfigError::Invalid {
            path,
            value,
            allowed,
        } if value.chars().nth(MAX_SHOWN_VALUE_CHARS).is_some() => ConfigError::Invalid {
            path,
            value: format!(
                "{}… ({} bytes)",
                value
                    .chars()
                    .take(MAX_SHOWN_VALUE_CHARS)
                    .collect::<String>(),
                value.len()
            ),
            allowed,
        },
        other => other,
    }
}

fn clean_serde_message(m: &str) -> String {
    // serde_norway appends " at line L column C"; keep it — it helps users find the key.
    m.to_string()
}

#[cfg(test)]
mod tests;
