//! Why a track-state grid could not be prepared or a passage not identified.

use crate::predict::PredictError;

/// A problem of the identification (the `monitor::identify` module family).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// A setting or input out of range; names the field, its value and what is allowed.
    #[error("{field} = {value}: {allowed}")]
    Invalid {
        field: String,
        value: String,
        allowed: String,
    },
    /// The coupled solve failed while preparing a grid node.
    #[error("preparing the track-state grid: {0}")]
    Predict(#[from] PredictError),
    /// The measured spectrum does not fit the prepared grid (other bin width, too short).
    #[error("measured spectrum does not match the prepared grid: {0}")]
    Mismatch(String),
    /// No bin of the fitted band lies above the sensor noise floor.
    #[error("no usable bin: {0}")]
    NoBins(String),
}

impl IdentifyError {
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> IdentifyError {
        IdentifyError::Invalid {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
