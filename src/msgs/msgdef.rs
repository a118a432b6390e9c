//! A small parser for ROS 2 `.msg` files (the subset rosidl accepts for messages).
//!
//! Used to build `ros2msg` schema texts with their dependencies (see
//! [`crate::msgs::schema`]) and by the tests that compare the Rust message
//! types with `msg/*.msg`.
//!
//! Line grammar (after removing a `#` comment, except in string constants):
//! `type name` (field), `type name default` (field with a default value) or
//! `type NAME=value` (constant). `type` may carry an array suffix `[]`, `[N]`
//! or `[<=N]` and a string bound `string<=N`. A complex type without a package
//! (`KeyValue`) belongs to the package of the file it appears in.

use super::error::MsgError;
use std::collections::BTreeSet;

/// One field line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MsgField {
    /// Type as written, e.g. `float64[9]`, `std_msgs/Header`, `KeyValue[]`.
    pub ros_type: String,
    /// Field name.
    pub name: String,
    /// Default value as written, if any (not on the wire).
    pub default: Option<String>,
}

/// One constant line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MsgConstant {
    /// Primitive type, e.g. `uint8`.
    pub ros_type: String,
    /// Constant name.
    pub name: String,
    /// Value as written (trimmed).
    pub value: String,
}

/// A parsed `.msg` file.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MsgSpec {
    /// Fields in file order (= wire order).
    pub fields: Vec<MsgField>,
    /// Constants in file order.
    pub constants: Vec<MsgConstant>,
}

/// Primitive type names of ROS 2 `.msg` files (without bounds or array suffixes).
pub const PRIMITIVE_TYPES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string", "wstring",
];

/// Splits `float64[9]` into (`float64`, `[9]`); bounded strings keep their bound in the base
/// (`string<=8`).
pub fn split_array(ros_type: &str) -> (&str, &str) {
    match ros_type.find('[') {
        Some(i) => (&ros_type[..i], &ros_type[i..]),
        None => (ros_type, ""),
    }
}

/// True for primitive base types, including bounded strings (`string<=8`).
pub fn is_primitive(base: &str) -> bool {
    let unbounded = base.split("<=").next().unwrap_or(base);
    PRIMITIVE_TYPES.contains(&unbounded)
}

/// Resolves a complex base type to the 2-part `pkg/Type` form used in `MSG:` lines:
/// `Foo` in package `pkg` → `pkg/Foo`; `pkg/msg/Foo` → `pkg/Foo`; `pkg/Foo` unchanged.
/// Returns `None` for primitives.
pub fn resolve_complex(base: &str, package: &str) -> Option<String> {
    if is_primitive(base) {
        return None;
    }
    let parts: Vec<&str> = base.split('/').collect();
    Some(match parts.as_slice() {
        [name] => format!("{package}/{name}"),
        [pkg, "msg", name] => format!("{pkg}/{name}"),
        _ => base.to_string(),
    })
}

/// Canonical spelling of a field type for comparisons: complex types resolved with
/// [`resolve_complex`], `byte` and `char` (both 8-bit unsigned on the wire and in rosidl's
/// C++/Python mappings) written as `uint8`, array suffix kept.
pub fn normalize_type(ros_type: &str, package: &str) -> String {
    let (base, array) = split_array(ros_type);
    let base = match base {
        "byte" | "char" => "uint8".to_string(),
        b => resolve_complex(b, package).unwrap_or_else(|| b.to_string()),
    };
    format!("{base}{array}")
}

/// Parses a `.msg` text.
pub fn parse_msg(text: &str) -> Result<MsgSpec, MsgError> {
    let mut spec = MsgSpec::default();
    for (i, raw) in text.lines().enumerate() {
        let err = |message: String| MsgError::MsgParse {
            line: i + 1,
            message,
        };
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (ros_type, rest) = match line.split_once(char::is_whitespace) {
            Some((t, r)) => (t, r.trim_start()),
            None => return Err(err(format!("expected `type name`, got {line:?}"))),
        };
        let is_string =
            split_array(ros_type).0.starts_with("string") || ros_type.starts_with("wstring");
        // A constant: `NAME=value` (spaces around `=` allowed). String constants keep `#`.
        let name_end = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let (name, after) = rest.split_at(name_end);
        if name.is_empty() {
            return Err(err(format!("missing field name in {line:?}")));
        }
        let after_trim = after.trim_start();
        if let Some(value) = after_trim.strip_prefix('=') {
            let value = if is_string {
                value.trim()
            } else {
                strip_comment(value).trim()
            };
            if value.is_empty() {
                return Err(err(format!("constant {name} has no value")));
            }
            spec.constants.push(MsgConstant {
                ros_type: ros_type.to_string(),
                name: name.to_string(),
                value: value.to_string(),
            });
            continue;
        }
        let default = strip_comment(after_trim).trim();
        if !after.is_empty() && !after.starts_with(char::is_whitespace) && !after.starts_with('#') {
            return Err(err(format!("bad field name in {line:?}")));
        }
        // A field without a default may still carry a comment: `float64 x  # [m]`.
        spec.fields.push(MsgField {
            ros_type: ros_type.to_string(),
            name: name.to_string(),
            default: (!default.is_empty()).then(|| default.to_string()),
        });
    }
    Ok(spec)
}

fn strip_comment(s: &str) -> &str {
    match s.find('#') {
        Some(i) => &s[..i],
        None => s,
    }
}

impl MsgSpec {
    /// Complex types this message uses, in the 2-part `pkg/Type` form, sorted and unique (the
    /// order rosbag2 follows when it appends dependency definitions).
    pub fn dependencies(&self, package: &str) -> BTreeSet<String> {
        self.fields
            .iter()
            .filter_map(|f| resolve_complex(split_array(&f.ros_type).0, package))
            .collect()
    }
}

/// Package of a type name in any of the forms `pkg/msg/Type`, `pkg/Type`.
pub fn package_of(type_name: &str) -> &str {
    type_name.split('/').next().unwrap_or("")
}

/// `pkg/msg/Type` or `pkg/Type` → `pkg/Type`.
pub fn short_name(type_name: &str) -> String {
    let parts: Vec<&str> = type_name.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", name] => format!("{pkg}/{name}"),
        _ => type_name.to_string(),
    }
}

/// `pkg/Type` or `pkg/msg/Type` → `pkg/msg/Type` (the form of MCAP schema names and of
/// rosbag2 topic types).
pub fn full_name(type_name: &str) -> String {
    let parts: Vec<&str> = type_name.split('/').collect();
    match parts.as_slice() {
        [pkg, name] => format!("{pkg}/msg/{name}"),
        _ => type_name.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_fields_constants_defaults_and_comments() {
        let spec = parse_msg(
            "# comment\nuint8 A=1  # one\nstring S = \"a#b\"\n\nfloat64 x 0\nfloat64[9] cov # row major\nKeyValue[] values\nstring<=8 short\nint32[<=4] few\n",
        )
        .unwrap();
        assert_eq!(
            spec.constants,
            vec![
                MsgConstant {
                    ros_type: "uint8".into(),
                    name: "A".into(),
                    value: "1".into()
                },
                MsgConstant {
                    ros_type: "string".into(),
                    name: "S".into(),
                    value: "\"a#b\"".into()
                },
            ]
        );
        let f: Vec<(&str, &str, Option<&str>)> = spec
            .fields
            .iter()
            .map(|f| (f.ros_type.as_str(), f.name.as_str(), f.default.as_deref()))
            .collect();
        assert_eq!(
            f,
            vec![
                ("float64", "x", Some("0")),
                ("float64[9]", "cov", None),
                ("KeyValue[]", "values", None),
                ("string<=8", "short", None),
                ("int32[<=4]", "few", None),
            ]
        );
        assert_eq!(
            spec.dependencies("diagnostic_msgs")
                .into_iter()
                .collect::<Vec<_>>(),
            vec!["diagnostic_msgs/KeyValue".to_string()]
        );
    }

    #[test]
    fn normalizes_types() {
        assert_eq!(normalize_type("byte", "x"), "uint8");
        assert_eq!(
            normalize_type("KeyValue[]", "diagnostic_msgs"),
            "diagnostic_msgs/KeyValue[]"
        );
        assert_eq!(
            normalize_type("std_msgs/msg/Header", "p"),
            "std_msgs/Header"
        );
        assert_eq!(normalize_type("float64[9]", "p"), "float64[9]");
        assert_eq!(short_name("a/msg/B"), "a/B");
        assert_eq!(full_name("a/B"), "a/msg/B");
    }

    #[test]
    fn rejects_garbage() {
        assert!(parse_msg("justonetoken\n").is_err());
        assert!(parse_msg("uint8 X=\n").is_err());
    }
}
