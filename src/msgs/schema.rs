//! `ros2msg` schema texts, built as rosbag2 builds them.
//!
//! rosbag2 (`message_definition_cache.cpp`) stores, as the MCAP schema of a topic, the root
//! type's `.msg` text verbatim, then for every dependency not yet emitted — depth first, each
//! type's dependencies in sorted order — `"\n"`, 80 `=`, `"\n"`, `"MSG: pkg/Type\n"` and that
//! type's `.msg` text. `MSG:` lines use the 2-part `pkg/Type` name; a type without a package
//! belongs to the package of the file that uses it. [`schema_text`] does exactly that over the
//! definitions this crate knows ([`known_definitions`]); [`schema_text_with`] over any lookup.

use std::collections::BTreeSet;

use super::error::MsgError;
use super::message::RosMessage;
use super::msgdef::{package_of, parse_msg, short_name};
use super::types::*;

/// Schema encoding of `.msg`-style schemas.
pub const SCHEMA_ENCODING_ROS2MSG: &str = "ros2msg";
/// Message encoding of ROS 2 bags.
pub const MESSAGE_ENCODING_CDR: &str = "cdr";
/// The separator line between definitions (80 `=`).
pub const SEPARATOR: &str =
    "================================================================================";

/// What a bag channel needs to know about a message type.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct TypeInfo {
    /// Full type name `pkg/msg/Type`.
    pub type_name: String,
    /// Schema encoding, normally [`SCHEMA_ENCODING_ROS2MSG`].
    pub schema_encoding: String,
    /// Schema text (for `ros2msg`: definition plus dependencies, see the module docs).
    pub schema: String,
}

impl TypeInfo {
    /// A `ros2msg` type with the given full name and schema text.
    pub fn ros2msg(type_name: impl Into<String>, schema: impl Into<String>) -> TypeInfo {
        TypeInfo {
            type_name: type_name.into(),
            schema_encoding: SCHEMA_ENCODING_ROS2MSG.into(),
            schema: schema.into(),
        }
    }

    /// The type info of a message type of this crate.
    pub fn of<M: RosMessage>() -> TypeInfo {
        M::type_info().clone()
    }
}

/// `(pkg/msg/Type, .msg text)` of every type in [`crate::msgs::types`].
pub fn known_definitions() -> &'static [(&'static str, &'static str)] {
    macro_rules! defs {
        ($($t:ty),* $(,)?) => { &[$((<$t as RosMessage>::TYPE_NAME, <$t as RosMessage>::DEFINITION)),*] };
    }
    defs!(
        Time,
        Header,
        KeyValue,
        DiagnosticStatus,
        DiagnosticArray,
        Vector3,
        Quaternion,
        Imu,
        Log,
        AccelerationBlock,
        TrainPassage,
        TrackState,
        PsdBands,
        SpectrumDeviation,
        ParameterEstimate,
        TrackStateEstimate,
    )
}

/// The `.msg` text of a known type (`pkg/msg/Type` or `pkg/Type`).
pub fn definition(type_name: &str) -> Option<&'static str> {
    let want = short_name(type_name);
    known_definitions()
        .iter()
        .find(|(n, _)| short_name(n) == want)
        .map(|(_, d)| *d)
}

/// The rosbag2 schema text of a known type.
pub fn schema_text(type_name: &str) -> Result<String, MsgError> {
    schema_text_with(type_name, |t| definition(t).map(str::to_string))
}

/// The rosbag2 schema text of `type_name`, looking definitions up with `lookup` (called with
/// 2-part `pkg/Type` names for dependencies and with `type_name` as given for the root).
pub fn schema_text_with(
    type_name: &str,
    lookup: impl Fn(&str) -> Option<String>,
) -> Result<String, MsgError> {
    fn append(
        type_name: &str,
        lookup: &dyn Fn(&str) -> Option<String>,
        seen: &mut BTreeSet<String>,
    ) -> Result<String, MsgError> {
        let text = lookup(type_name).ok_or_else(|| MsgError::UnknownType(short_name(type_name)))?;
        let spec = parse_msg(&text).map_err(|e| match e {
            MsgError::MsgParse { line, message } => MsgError::Definition {
                type_name: short_name(type_name),
                line,
                message,
            },
            other => other,
        })?;
        let mut out = text;
        for dep in spec.dependencies(package_of(type_name)) {
            if !seen.insert(dep.clone()) {
                continue;
            }
            out.push('\n');
            out.push_str(SEPARATOR);
            out.push_str("\nMSG: ");
            out.push_str(&dep);
            out.push('\n');
            out.push_str(&append(&dep, lookup, seen)?);
        }
        Ok(out)
    }
    append(type_name, &lookup, &mut BTreeSet::new())
}

/// Splits a `ros2msg` schema text into `(type name, definition)` blocks: the first block is
/// the root (name `None`), the others carry their `MSG:` name. Accepts separators of 3 or more
/// `=` as the Python decoders do.
pub fn split_schema_text(schema: &str) -> Vec<(Option<String>, String)> {
    let mut blocks: Vec<(Option<String>, String)> = vec![(None, String::new())];
    let mut expect_name = false;
    for line in schema.split_inclusive('\n') {
        let t = line.trim();
        if t.len() >= 3 && t.chars().all(|c| c == '=') {
            expect_name = true;
            continue;
        }
        if expect_name {
            if let Some(name) = t.strip_prefix("MSG:") {
                blocks.push((Some(name.trim().to_string()), String::new()));
                expect_name = false;
                continue;
            }
            expect_name = false;
        }
        blocks.last_mut().expect("never empty").1.push_str(line);
    }
    blocks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_schema_is_rosbag2_layout() {
        let s = schema_text("std_msgs/msg/Header").unwrap();
        let expect = format!(
            "{}\n{SEPARATOR}\nMSG: builtin_interfaces/Time\n{}",
            Header::DEFINITION,
            Time::DEFINITION
        );
        assert_eq!(s, expect);
    }

    #[test]
    fn dependencies_once_depth_first_sorted() {
        // DiagnosticArray -> {diagnostic_msgs/DiagnosticStatus, std_msgs/Header};
        // DiagnosticStatus -> {diagnostic_msgs/KeyValue}; Header -> {builtin_interfaces/Time}.
        let s = schema_text("diagnostic_msgs/msg/DiagnosticArray").unwrap();
        let names: Vec<Option<String>> = split_schema_text(&s).into_iter().map(|b| b.0).collect();
        assert_eq!(
            names,
            vec![
                None,
                Some("diagnostic_msgs/DiagnosticStatus".into()),
                Some("diagnostic_msgs/KeyValue".into()),
                Some("std_msgs/Header".into()),
                Some("builtin_interfaces/Time".into()),
            ]
        );
        let s = schema_text("sensor_msgs/msg/Imu").unwrap();
        let names: Vec<Option<String>> = split_schema_text(&s).into_iter().map(|b| b.0).collect();
        assert_eq!(
            names,
            vec![
                None,
                Some("geometry_msgs/Quaternion".into()),
                Some("geometry_msgs/Vector3".into()),
                Some("std_msgs/Header".into()),
                Some("builtin_interfaces/Time".into()),
            ]
        );
        // TrainPassage uses Time directly and through Header: emitted once.
        let s = schema_text("symtrack_msgs/msg/TrainPassage").unwrap();
        assert_eq!(s.matches("MSG: builtin_interfaces/Time\n").count(), 1);
    }

    #[test]
    fn unknown_dependency_is_an_error() {
        let e = schema_text_with("p/msg/A", |t| (t == "p/msg/A").then(|| "B b\n".to_string()))
            .unwrap_err();
        assert_eq!(e, MsgError::UnknownType("p/B".into()));
    }
}
