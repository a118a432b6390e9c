//! What the monitor keeps of each evaluated passage (reports, plots) and its run totals.

use super::identify::PassageIdentification;
use super::track_state::TrackCondition;
use crate::spectra::{DeviationFlag, PassageReport, Severity};
use serde::Serialize;
use std::collections::BTreeMap;

/// Per-band values of one sensor in one passage (for reports and plots).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorResult {
    pub sensor_id: String,
    pub sample_rate_hz: f64,
    pub samples: u64,
    pub segments: usize,
    pub gaps: u64,
    pub verdict: Severity,
    pub n_tested: usize,
    pub n_flagged: usize,
    pub band_label: Vec<String>,
    pub band_centre_hz: Vec<f64>,
    pub band_lower_hz: Vec<f64>,
    pub band_upper_hz: Vec<f64>,
    pub measured_psd: Vec<f64>,
    pub predicted_psd: Vec<Option<f64>>,
    pub ratio_db: Vec<Option<f64>>,
    pub flag: Vec<DeviationFlag>,
    pub severity: Vec<Severity>,
    /// Welch PSD (for plots): bin frequencies and values.
    #[serde(skip)]
    pub welch_freq_hz: Vec<f64>,
    #[serde(skip)]
    pub welch_psd: Vec<f64>,
}

/// Result of one evaluated passage.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PassageResult {
    pub passage_id: String,
    pub train_id: String,
    pub speed_mps: f64,
    /// Direction of travel as received (`TrainPassage::DIRECTION_*`: 0 unknown, 1 up =
    /// increasing chainage, 2 down).
    pub direction: u8,
    pub start_ns: i64,
    pub end_ns: i64,
    /// Due time of the evaluation: `passage_end + finalize_delay_s` (ns since the epoch).
    pub evaluated_at_ns: u64,
    pub track: TrackCondition,
    pub verdict: Severity,
    pub sensors: Vec<SensorResult>,
    /// Sensors without usable data in the passage.
    pub missing_sensors: Vec<String>,
    pub report: PassageReport,
    /// The track state identified from the passage (identification on; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identification: Option<PassageIdentification>,
    /// Prediction (for plots).
    #[serde(skip)]
    pub predicted_freq_hz: Vec<f64>,
    #[serde(skip)]
    pub predicted_psd: Vec<f64>,
}

/// Totals over the run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MonitorSummary {
    pub events: u64,
    pub blocks: u64,
    pub passages_received: u64,
    pub passages_evaluated: u64,
    pub verdicts: BTreeMap<String, u64>,
    pub bad: BTreeMap<String, u64>,
}
