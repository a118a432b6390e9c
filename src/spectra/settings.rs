//! One serde-loadable block gathering every measurement-side setting, for
//! embedding in a project config file (e.g. under a `spectra:` key).

use serde::{Deserialize, Serialize};

use super::bands::BandKind;
use super::deviation::DeviationConfig;
use super::error::SpectraError;
use super::quality::QualityConfig;
use super::welch::WelchConfig;

/// All measurement-statistics settings; every field has a default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpectraConfig {
    /// Welch parameters.
    pub welch: WelchConfig,
    /// Input-quality policy.
    pub quality: QualityConfig,
    /// Band family used for judging. Default one-third octave.
    pub band_kind: BandKind,
    /// Deviation rule.
    pub deviation: DeviationConfig,
}

impl Default for SpectraConfig {
    fn default() -> Self {
        SpectraConfig {
            welch: WelchConfig::default(),
            quality: QualityConfig::default(),
            band_kind: BandKind::ThirdOctave,
            deviation: DeviationConfig::default(),
        }
    }
}

impl SpectraConfig {
    /// Validate every part.
    pub fn validate(&self) -> Result<(), SpectraError> {
        self.welch.validate()?;
        self.quality.validate()?;
        self.deviation.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectra::{Detrend, WindowKind};

    #[test]
    fn partial_config_fills_defaults_and_rejects_typos() {
        let c: SpectraConfig = serde_json::from_str(
            r#"{"welch": {"segment_len": 2048, "window": "blackman", "detrend": "linear"},
                "band_kind": "octave", "deviation": {"model_margin_db": 2.0}}"#,
        )
        .unwrap();
        assert_eq!(c.welch.segment_len, 2048);
        assert_eq!(c.welch.window, WindowKind::Blackman);
        assert_eq!(c.welch.detrend, Detrend::Linear);
        assert_eq!(c.welch.overlap_fraction, 0.5);
        assert_eq!(c.band_kind, BandKind::Octave);
        assert_eq!(c.deviation.model_margin_db, 2.0);
        assert_eq!(c.quality, QualityConfig::default());
        assert!(c.validate().is_ok());
        for bad in [
            r#"{"welsh": {}}"#,
            r#"{"welch": {"segment_length": 10}}"#,
            r#"{"quality": {"clip_len": 3}}"#,
            r#"{"welch": {"window": "hanning"}}"#,
            r#"{"welch": {"detrend": "constant"}}"#,
        ] {
            assert!(serde_json::from_str::<SpectraConfig>(bad).is_err(), "{bad}");
        }
        let c: SpectraConfig =
            serde_json::from_str(r#"{"welch": {"overlap_fraction": 1.0}}"#).unwrap();
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("overlap_fraction")
        );
        // Round trip.
        let d = SpectraConfig::default();
        let back: SpectraConfig =
            serde_json::from_str(&serde_json::to_string(&d).unwrap()).unwrap();
        assert_eq!(back, d);
    }
}
