//! Why a prediction failed.

use crate::model::pem::SolveError;

/// A prediction failure: the coupled solve at some frequency (the first failing one, in grid
/// order, receptance before vehicle).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PredictError {
    #[error(transparent)]
    Solve(#[from] SolveError),
}
