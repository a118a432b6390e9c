//! Whole requests, as the command line and the Python package make them: the natural
//! frequencies (`modes`), the pass-by prediction of one fixed sensor (`wayside`), the check of
//! one passage against the healthy configured model (`check`) and the replay of bags through
//! the monitoring pipeline (`replay`). Each takes the validated parameters
//! ([`LoadedParams`](crate::config::LoadedParams)) and returns the result with the JSON
//! document the command line prints or writes for it, so `symtrack` and `import symtrack`
//! run the same code and give the same numbers. Printing, progress bars and files stay with
//! the callers.

pub mod check;
pub mod modes;
pub mod replay;
pub mod wayside;

mod error;

pub use error::JobError;
