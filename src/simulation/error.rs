//! Why a simulation, synthesis or comparison failed.

use crate::bag::BagError;
use crate::predict::PredictError;
use crate::spectra::SpectraError;

/// What can go wrong when simulating, synthesising or comparing. Display gives a one-line message
/// naming the field (or preset), the value and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    /// A setting is out of range.
    #[error("{field} = {value}: {allowed}")]
    Invalid {
        /// Field name (as in [`PassageSpec`], [`ComparisonConfig`] or a [`Fault`]).
        field: &'static str,
        /// Value given, formatted.
        value: String,
        /// What is allowed, in words.
        allowed: String,
    },
    /// The fault preset cannot be applied to this parameter set.
    #[error("{preset}: {reason}")]
    NotApplicable {
        /// Kebab-case preset name.
        preset: &'static str,
        /// Why, and what to do instead.
        reason: String,
    },
    /// The prediction could not be computed.
    #[error("prediction failed: {0}")]
    Solve(#[from] PredictError),
    /// The record could not be analysed (too short, non-finite samples, …).
    #[error(transparent)]
    Spectra(#[from] SpectraError),
    /// A simulated bag could not be written.
    #[error("writing {path}: {source}")]
    Bag {
        path: String,
        #[source]
        source: BagError,
    },
}

impl SimulationError {
    pub(crate) fn invalid(
        field: &'static str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        SimulationError::Invalid {
            field,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
