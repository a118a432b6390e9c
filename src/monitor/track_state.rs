//! The track state predictions are made for, as the latest `TrackState` message set it.

use crate::model::irregularity::Spectrum;
use serde::Serialize;

/// Track state the predictions use.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackCondition {
    pub generator: bool,
    /// Pad temperature (°C) if a temperature table is configured and a value was received.
    pub pad_temperature_c: Option<f64>,
    /// Irregularity class as received (`""` = configured default).
    pub irregularity_class: String,
}

/// Parses an irregularity class (`aar1`…`aar6`, `german_low`, `german_high`).
pub fn parse_class(class: &str) -> Option<Spectrum> {
    match class {
        "german_low" => Some(Spectrum::GermanLow),
        "german_high" => Some(Spectrum::GermanHigh),
        c => {
            let g: u8 = c.strip_prefix("aar")?.parse().ok()?;
            (1..=6)
                .contains(&g)
                .then_some(Spectrum::Aar { grade: g as _ })
        }
    }
}
