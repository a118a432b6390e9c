//! The `identification:` section of the parameter file: per-passage identification of the
//! track state in the monitor (pad K0 scale with its interval, generator state, the
//! likelihood-ratio test against the declared state), docs/model.md, "Identification".
//! Off by default; the node, `symtrack replay` and `symtrack identify` read it alike.

use super::ConfigError;
use crate::monitor::MonitorError;
use crate::monitor::identify::{IdentificationSettings, IdentifyConfig};
use serde::{Deserialize, Serialize};

/// `identification:` — every field has a default (identification off).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentificationConfig {
    /// Identify every evaluated passage and publish `TrackStateEstimate` (default false).
    pub enabled: bool,
    /// Per-passage false-alarm probability of the test (default 0.01).
    pub false_alarm_probability: f64,
    /// Confidence of the K0-scale interval (default 0.95).
    pub confidence: f64,
    /// Welch bins enter where the declared model is at least this multiple of the sensor
    /// noise floor (default 1).
    pub min_snr: f64,
    /// Test the generator flipped (removed, or added when declared absent; default true).
    pub test_generator: bool,
    /// Smallest K0 scale identified, relative to the declared K0 (default 0.5).
    pub k0_scale_min: f64,
    /// Largest K0 scale identified (default 2).
    pub k0_scale_max: f64,
    /// Relative K0 step of the prepared grid (default 0.04; interpolated between nodes).
    pub k0_step: f64,
    /// Lower end of the fitted band (Hz, default 10; the upper end is `analysis.fmax_hz`).
    pub fmin_hz: f64,
    /// Slowest passage identified (m/s, default 8); lower values cost time per passage.
    pub min_speed_mps: f64,
    /// Average run length between false alarms of the across-passage CUSUM on the pad
    /// statistic (passages, default 100).
    pub cusum_arl_passages: f64,
    /// Shift of the per-passage pad score the CUSUM is tuned to (standard units, default 2).
    pub cusum_shift: f64,
}

impl Default for IdentificationConfig {
    fn default() -> Self {
        IdentificationConfig::from_settings(&IdentificationSettings::default())
    }
}

impl IdentificationConfig {
    fn from_settings(s: &IdentificationSettings) -> IdentificationConfig {
        IdentificationConfig {
            enabled: s.enabled,
            false_alarm_probability: s.estimate.false_alarm_probability,
            confidence: s.estimate.confidence,
            min_snr: s.estimate.min_snr,
            test_generator: s.estimate.test_generator,
            k0_scale_min: s.k0_scale_min,
            k0_scale_max: s.k0_scale_max,
            k0_step: s.k0_step,
            fmin_hz: s.fmin_hz,
            min_speed_mps: s.min_speed_mps,
            cusum_arl_passages: s.cusum_arl_passages,
            cusum_shift: s.cusum_shift,
        }
    }

    /// The monitor's typed settings.
    pub fn settings(&self) -> IdentificationSettings {
        IdentificationSettings {
            enabled: self.enabled,
            estimate: IdentifyConfig {
                confidence: self.confidence,
                false_alarm_probability: self.false_alarm_probability,
                min_snr: self.min_snr,
                test_generator: self.test_generator,
                ..IdentifyConfig::default()
            },
            k0_scale_min: self.k0_scale_min,
            k0_scale_max: self.k0_scale_max,
            k0_step: self.k0_step,
            fmin_hz: self.fmin_hz,
            min_speed_mps: self.min_speed_mps,
            cusum_arl_passages: self.cusum_arl_passages,
            cusum_shift: self.cusum_shift,
        }
    }

    /// Checks every field (also when disabled, so a file is valid or not whatever the
    /// switch); the error names `identification.<key>`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.settings().validate().map_err(|e| match e {
            MonitorError::Invalid {
                field,
                value,
                allowed,
            } => ConfigError::Invalid {
                path: format!("identification.{field}"),
                value,
                allowed,
            },
            other => ConfigError::Parse {
                path: "identification".into(),
                message: other.to_string(),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The defaults are the monitor's, and every bad value names its key.
    #[test]
    fn defaults_round_trip_and_bad_values_name_the_key() {
        let d = IdentificationConfig::default();
        assert_eq!(d.settings(), IdentificationSettings::default());
        assert!(d.validate().is_ok());
        for (cfg, key) in [
            (
                IdentificationConfig {
                    false_alarm_probability: 0.0,
                    ..d.clone()
                },
                "identification.false_alarm_probability",
            ),
            (
                IdentificationConfig {
                    k0_scale_max: 0.9,
                    ..d.clone()
                },
                "identification.k0_scale_max",
            ),
            (
                IdentificationConfig {
                    min_speed_mps: f64::NAN,
                    ..d.clone()
                },
                "identification.min_speed_mps",
            ),
            (
                IdentificationConfig {
                    cusum_arl_passages: 1.0,
                    ..d.clone()
                },
                "identification.cusum_arl_passages",
            ),
            (
                IdentificationConfig {
                    cusum_shift: -1.0,
                    ..d.clone()
                },
                "identification.cusum_shift",
            ),
        ] {
            match cfg.validate() {
                Err(ConfigError::Invalid { path, .. }) => assert_eq!(path, key),
                other => panic!("{key}: {other:?}"),
            }
        }
    }
}
