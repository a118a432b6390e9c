//! The parameter set as ROS 2 parameters (dotted names, typed values) for the node's
//! standard parameter services (`ros2 param list/get/describe`).

use crate::config::Params;
use ros2_client::ParameterValue;
use serde_json::Value;

/// Every parameter of `params`, flattened to `section.sub.key` names in file order of the
/// schema. Nulls (unset optional values) and empty arrays (no ROS type) are left out; arrays
/// of numbers become `DoubleArray` (integers among them included), arrays of strings
/// `StringArray`.
pub fn ros_parameters(params: &Params) -> Vec<(String, ParameterValue)> {
    let mut out = Vec::new();
    if let Ok(v) = serde_json::to_value(params) {
        flatten("", &v, &mut out);
    }
    out
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, ParameterValue)>) {
    let name = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Object(map) => {
            for (k, v) in map {
                flatten(&name(k), v, out);
            }
        }
        _ => {
            if let Some(pv) = scalar_or_array(v) {
                out.push((prefix.to_string(), pv));
            }
        }
    }
}

fn scalar_or_array(v: &Value) -> Option<ParameterValue> {
    Some(match v {
        Value::Null => return None,
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => ParameterValue::Integer(i),
            _ => ParameterValue::Double(n.as_f64()?),
        },
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Array(items) if items.is_empty() => return None,
        Value::Array(items) => {
            if items.iter().all(Value::is_number) {
                ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else if items.iter().all(Value::is_boolean) {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(Value::is_string) {
                ParameterValue::StringArray(
                    items
                        .iter()
                        .filter_map(|s| s.as_str().map(str::to_string))
                        .collect(),
                )
            } else {
                ParameterValue::StringArray(items.iter().map(Value::to_string).collect())
            }
        }
        Value::Object(_) => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_parameters_flatten_with_types_and_units_in_names() {
        let loaded = crate::config::load(std::path::Path::new("config/paper.yaml"), &[]).unwrap();
        let p = ros_parameters(&loaded.params);
        let get = |n: &str| p.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());
        assert_eq!(
            get("track.pad.k0_n_per_m"),
            Some(ParameterValue::Double(1.6e7))
        );
        assert_eq!(
            get("track.elements_per_span"),
            Some(ParameterValue::Integer(7))
        );
        assert_eq!(
            get("track.generator.enabled"),
            Some(ParameterValue::Boolean(false))
        );
        assert_eq!(
            get("node.name"),
            Some(ParameterValue::String("symtrack".into()))
        );
        assert_eq!(
            get("node.qos.sensor_data.reliability"),
            Some(ParameterValue::String("best_effort".into()))
        );
        // Names are unique and contain no empty token.
        let mut names: Vec<&str> = p.iter().map(|(k, _)| k.as_str()).collect();
        let n = names.len();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
        assert!(names.iter().all(|k| k.split('.').all(|t| !t.is_empty())));
        assert!(n > 60, "{n} parameters");
    }
}
