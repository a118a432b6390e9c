//! Why a job could not run.

use crate::bag::BagError;
use crate::config::ConfigError;
use crate::model::modes::ModesError;
use crate::monitor::MonitorError;
use crate::predict::wayside::WaysideError;
use crate::simulation::SimulationError;
use crate::spectra::SpectraError;

/// What can go wrong in a job. Display gives the command line's one-line message (options are
/// named as the command line spells them, e.g. `--duration-s`); [`JobError::is_input`] tells
/// bad input (exit status 2) from a failed computation (exit status 1).
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The parameter set (file, overrides, a derived section such as `consist:`) is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A request value cannot be used.
    #[error("{subject}: {reason}")]
    Invalid {
        /// The option and the value given, e.g. `--duration-s 0.1`.
        subject: String,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// An option given for a fault preset it does not apply to.
    #[error("{option} only applies to --synthetic {presets}")]
    NotApplicable {
        option: &'static str,
        /// The presets it applies to, in words.
        presets: &'static str,
    },
    /// A record file whose rows are not `time_s,accel_mps2`.
    #[error(transparent)]
    RecordFormat(ConfigError),
    /// The monitor cannot be built from the parameter set.
    #[error("replay: {0}")]
    Monitor(#[from] MonitorError),
    /// The finite-rail natural frequencies could not be computed.
    #[error("natural frequencies: {0}")]
    Modes(#[from] ModesError),
    /// A pass-by prediction step failed.
    #[error("{what}: {source}")]
    Wayside {
        /// The step, e.g. `wayside prediction failed`.
        what: &'static str,
        #[source]
        source: WaysideError,
    },
    /// A synthesis or comparison failed for a reason other than its input.
    #[error(transparent)]
    Simulation(SimulationError),
    /// The record could not be analysed for a reason other than its samples or settings.
    #[error(transparent)]
    Spectra(SpectraError),
    /// The bags could not be opened.
    #[error("opening the bags: {0}")]
    Bag(#[from] BagError),
    /// Nothing in the bags or the parameters names a sensor to monitor.
    #[error(
        "replay: no AccelerationBlock messages in the bags and no sensors in node.sensors / node.imu{damage}"
    )]
    NoSensors {
        /// `; FILE is damaged: WHY` for each damaged input, or empty.
        damage: String,
    },
}

impl JobError {
    /// Bad input (parameters, request values, a record or monitor set-up): exit status 2 on
    /// the command line; everything else is a failure (exit status 1).
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            JobError::Config(_)
                | JobError::Invalid { .. }
                | JobError::NotApplicable { .. }
                | JobError::RecordFormat(_)
                | JobError::Monitor(_)
        )
    }

    pub(crate) fn invalid(subject: impl Into<String>, reason: impl Into<String>) -> JobError {
        JobError::Invalid {
            subject: subject.into(),
            reason: reason.into(),
        }
    }
}
