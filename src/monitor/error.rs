//! Why a monitor, pipeline or Imu assembler could not be built, or a spectrum not compared.

use crate::spectra::SpectraError;

/// A configuration problem of the monitoring layer. `field` names the setting relative to
/// its section (e.g. `sample_rate_hz` of one Imu sensor, `fmax_hz` of the pipeline); the
/// configuration layer prefixes the section's key path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MonitorError {
    #[error("{field} = {value}: {allowed}")]
    Invalid {
        field: String,
        value: String,
        allowed: String,
    },
    #[error(transparent)]
    Spectra(#[from] SpectraError),
    /// No band of the measured spectrum lies in the range compared.
    #[error("no band lies wholly in {lo_hz}–{hi_hz} Hz")]
    NoBands { lo_hz: f64, hi_hz: f64 },
}

impl MonitorError {
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> MonitorError {
        MonitorError::Invalid {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// The same problem with `prefix.` in front of the field (a setting nested in a section).
    pub fn within(self, prefix: &str) -> MonitorError {
        match self {
            MonitorError::Invalid {
                field,
                value,
                allowed,
            } => MonitorError::Invalid {
                field: format!("{prefix}.{field}"),
                value,
                allowed,
            },
            other => other,
        }
    }
}
