//! Why a parameter file or override was refused.

/// A configuration problem. Display gives the one-line message users see.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read parameter file {path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{path} = {value}: {allowed}")]
    Invalid {
        path: String,
        value: String,
        allowed: String,
    },
}

impl ConfigError {
    pub(crate) fn invalid(
        path: &str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        ConfigError::Invalid {
            path: path.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
