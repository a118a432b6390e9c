//! ROS 2 name rules (node names, namespaces, fully qualified topic names), with the lengths
//! the ROS middleware interface enforces (rmw: node names ≤ 255 characters, topic names ≤ 247,
//! namespaces ≤ 245), so a name accepted here is accepted by every ROS 2 tool, and an absurd
//! name (megabytes of text in a parameter file) is refused before anything is built from it.

use super::error::MsgError;

/// Longest node base name (rmw `RMW_NODE_NAME_MAX_NAME_LENGTH`).
pub const MAX_NODE_NAME_LEN: usize = 255;
/// Longest fully qualified topic name (rmw `RMW_TOPIC_MAX_NAME_LENGTH` = 255 − 8 for prefixes).
pub const MAX_TOPIC_NAME_LEN: usize = 247;
/// Longest namespace (rmw `RMW_NAMESPACE_MAX_LENGTH` = topic limit − 2).
pub const MAX_NAMESPACE_LEN: usize = 245;

fn bad(kind: &'static str, name: &str, rule: impl Into<String>) -> MsgError {
    // Keep the message one line and short even for a hostile name.
    let shown: String = name.chars().take(80).collect();
    let shown = if shown.len() < name.len() {
        format!("{shown}… ({} bytes)", name.len())
    } else {
        shown
    };
    MsgError::Name {
        kind,
        name: shown,
        rule: rule.into(),
    }
}

fn token_ok(t: &str) -> bool {
    !t.is_empty()
        && !t.starts_with(|c: char| c.is_ascii_digit())
        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// A node base name: letters, digits and `_`, not starting with a digit, no `__`, ≤ 255.
pub fn validate_node_name(name: &str) -> Result<(), MsgError> {
    const KIND: &str = "node";
    if name.len() > MAX_NODE_NAME_LEN {
        return Err(bad(
            KIND,
            name,
            format!("at most {MAX_NODE_NAME_LEN} characters"),
        ));
    }
    if !token_ok(name) || name.contains("__") {
        return Err(bad(
            KIND,
            name,
            "letters, digits and '_', not starting with a digit, no '__'",
        ));
    }
    Ok(())
}

fn validate_absolute(kind: &'static str, name: &str, max: usize) -> Result<(), MsgError> {
    if name.len() > max {
        return Err(bad(kind, name, format!("at most {max} characters")));
    }
    let rule = "absolute ROS name: '/' then tokens of letters, digits and '_' separated by \
                single '/', not starting with a digit, no '__', no trailing '/'";
    let Some(rest) = name.strip_prefix('/') else {
        return Err(bad(kind, name, rule));
    };
    if rest.contains("__") || !rest.split('/').all(token_ok) {
        return Err(bad(kind, name, rule));
    }
    Ok(())
}

/// An absolute namespace (`/` or `/a/b`), ≤ 245 characters.
pub fn validate_namespace(name: &str) -> Result<(), MsgError> {
    if name == "/" {
        return Ok(());
    }
    validate_absolute("namespace", name, MAX_NAMESPACE_LEN)
}

/// A fully qualified topic name (`/a/b`), ≤ 247 characters.
pub fn validate_topic(name: &str) -> Result<(), MsgError> {
    validate_absolute("topic", name, MAX_TOPIC_NAME_LEN)
}

/// `namespace` + `/` + `name` as ROS 2 forms the fully qualified node name.
pub fn fully_qualified_node_name(namespace: &str, name: &str) -> String {
    if namespace == "/" {
        format!("/{name}")
    } else {
        format!("{namespace}/{name}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_and_lengths() {
        assert!(validate_node_name("symtrack_1").is_ok());
        for n in ["", "1st", "a-b", "a__b", "a/b"] {
            assert!(validate_node_name(n).is_err(), "{n:?}");
        }
        assert!(validate_node_name(&"a".repeat(255)).is_ok());
        let e = validate_node_name(&"a".repeat(50 << 20))
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most 255") && e.len() < 200, "{e}");
        assert!(validate_namespace("/").is_ok() && validate_namespace("/wayside/a1").is_ok());
        for n in ["wayside", "/a//b", "/a/", "/1a", "//"] {
            assert!(validate_namespace(n).is_err(), "{n:?}");
        }
        assert!(validate_topic("/symtrack/acceleration").is_ok());
        for n in ["/", "x", "/a b", "/a/__b", "/a/"] {
            assert!(validate_topic(n).is_err(), "{n:?}");
        }
        let long = format!("/{}", "t".repeat(246));
        assert!(validate_topic(&long).is_ok());
        assert!(validate_topic(&format!("{long}t")).is_err());
        assert_eq!(fully_qualified_node_name("/", "n"), "/n");
        assert_eq!(fully_qualified_node_name("/w", "n"), "/w/n");
    }
}
