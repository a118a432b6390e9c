//! Errors and warnings of the time-domain simulator.

use crate::model::pad::MaxwellError;
use crate::model::symplectic::TrackError;

/// Why a time-domain simulation could not be set up or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeDomainError {
    #[error("time-domain parameter {name} = {value} is invalid: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error(
        "sensor {id:?} at {position_m} m lies outside the rail's undamped part [{lo_m}, {hi_m}] m"
    )]
    SensorOutsideRail {
        id: String,
        position_m: f64,
        lo_m: f64,
        hi_m: f64,
    },
    #[error("the train needs at least one car")]
    NoCars,
    #[error(
        "the simulation is too large: {what} = {value} exceeds the limit {limit} (shorten the run or coarsen the step)"
    )]
    TooLarge {
        what: &'static str,
        value: f64,
        limit: f64,
    },
    #[error("pad fit failed: {0}")]
    PadFit(#[from] MaxwellError),
    #[error("pad fit failed: the target stiffness is not finite at {freq_hz} Hz")]
    PadTargetNotFinite { freq_hz: f64 },
    #[error("track matrix is not positive definite (pivot {row}); check the track parameters")]
    NotPositiveDefinite { row: usize },
    #[error("internal assembly error: entry ({row}, {col}) outside the band")]
    Assembly { row: usize, col: usize },
    #[error("vehicle matrix of car {car} is singular")]
    SingularVehicle { car: usize },
    #[error("wheel–rail contact did not converge at t = {time_s} s (wheel {wheel})")]
    ContactNotConverged { time_s: f64, wheel: usize },
    #[error("the simulation became non-finite at t = {time_s} s")]
    NonFinite { time_s: f64 },
    #[error("frequency-domain reference failed: {0}")]
    Track(#[from] TrackError),
}

/// A condition the simulation ran through but the caller should know about.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeDomainWarning {
    /// The rail's hysteretic loss factor η_r has no exact time-domain form; it was replaced
    /// by stiffness-proportional damping equal to it at `reference_hz`.
    RailLossAsStiffnessDamping { loss_factor: f64, reference_hz: f64 },
    /// Wheels lost contact: number of wheel·steps with zero force and of separate events.
    LossOfContact { wheel_steps: u64, events: u64 },
    /// The fitted pad deviates from the configured one by more than 5 % in magnitude or
    /// 5° in phase somewhere in the fit band.
    PadFitError {
        max_magnitude_error: f64,
        max_phase_error_deg: f64,
    },
}

impl std::fmt::Display for TimeDomainWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TimeDomainWarning::RailLossAsStiffnessDamping {
                loss_factor,
                reference_hz,
            } => write!(
                f,
                "rail loss factor {loss_factor} modelled as stiffness-proportional damping, exact at {reference_hz} Hz only"
            ),
            TimeDomainWarning::LossOfContact {
                wheel_steps,
                events,
            } => write!(
                f,
                "loss of wheel–rail contact: {events} events, {wheel_steps} wheel·steps"
            ),
            TimeDomainWarning::PadFitError {
                max_magnitude_error,
                max_phase_error_deg,
            } => write!(
                f,
                "fitted pad deviates from the configured pad by up to {:.1} % in magnitude and {max_phase_error_deg:.1}° in phase",
                100.0 * max_magnitude_error
            ),
        }
    }
}
