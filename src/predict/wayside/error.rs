//! Why a wayside prediction failed.

use crate::model::pem::SolveError;
use crate::model::symplectic::TrackError;
use crate::spectra::SpectraError;

/// A wayside-prediction failure: an invalid setting (named, with its value and the allowed
/// range), a track or coupled solve that failed at some frequency, or a Welch setting the
/// measured estimate would reject too.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaysideError {
    #[error("{field} = {value}: {allowed}")]
    Invalid {
        field: &'static str,
        value: String,
        allowed: String,
    },
    #[error("the prepared track and the prepared sensor were built on different frequency grids")]
    GridMismatch,
    #[error("the evaluated interval holds {got} samples, fewer than one Welch segment of {needed}")]
    TooShort { needed: usize, got: usize },
    #[error(transparent)]
    Track(#[from] TrackError),
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    Predict(#[from] super::super::PredictError),
    #[error(transparent)]
    Spectra(#[from] SpectraError),
}

impl WaysideError {
    pub(crate) fn invalid(
        field: &'static str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        WaysideError::Invalid {
            field,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
