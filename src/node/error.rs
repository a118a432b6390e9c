//! Why the live node could not start (once it runs, bad input and publish or recording
//! failures are counted and logged, never fatal).

use crate::bag::BagError;
use crate::monitor::MonitorError;

/// A start-up failure of the node or of `replay --rate`.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A setting is unusable (environment variable, option, configuration).
    #[error("{key} = {value}: {allowed}")]
    Invalid {
        key: String,
        value: String,
        allowed: String,
    },
    /// ros2-client / RustDDS refused an operation; `detail` is its error, formatted.
    #[error("{what}: {detail}")]
    Dds { what: String, detail: String },
    /// An operating-system facility (signal handlers) could not be set up.
    #[error("{what}: {source}")]
    Os {
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The Foxglove live view (`node.foxglove`) could not set up a channel.
    #[error("foxglove live view: {what}: {detail}")]
    LiveView { what: String, detail: String },
    #[error(transparent)]
    Monitor(#[from] MonitorError),
    #[error("recording: {0}")]
    Recording(#[from] BagError),
}

impl NodeError {
    pub(crate) fn dds(what: impl std::fmt::Display, e: impl std::fmt::Debug) -> NodeError {
        NodeError::Dds {
            what: what.to_string(),
            detail: format!("{e:?}"),
        }
    }

    pub(crate) fn invalid(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> NodeError {
        NodeError::Invalid {
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
