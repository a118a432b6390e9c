//! `--set KEY=VALUE` overrides applied to the parameter tree before validation.

use super::{ConfigError, NODE_KEY};
use serde_norway::Value;

/// Sets `a.b.c=value` under `symtrack.ros__parameters` (value parsed as YAML).
pub fn apply_override(root: &mut Value, spec: &str) -> Result<(), ConfigError> {
    let (key, raw) = spec.split_once('=').ok_or_else(|| {
        ConfigError::invalid(
            "--set",
            spec,
            "expected KEY=VALUE, e.g. vehicle.speed_mps=22.2",
        )
    })?;
    let value: Value = serde_norway::from_str(raw)
        .map_err(|e| ConfigError::invalid(key, raw, format!("not a YAML value: {e}")))?;
    let mut node = root;
    let mut path: Vec<&str> = vec![NODE_KEY, "ros__parameters"];
    path.extend(key.split('.'));
    for (i, part) in path.iter().enumerate() {
        let Value::Mapping(map) = node else {
            return Err(ConfigError::invalid(
                key,
                raw,
                format!("'{}' is not a section", path[..i].join(".")),
            ));
        };
        let k = Value::String(part.to_string());
        if i == path.len() - 1 {
            map.insert(k, value);
            return Ok(());
        }
        if !map.contains_key(&k) {
            map.insert(k.clone(), Value::Mapping(Default::default()));
        }
        node = map.get_mut(&k).expect("just inserted");
    }
    Ok(())
}
