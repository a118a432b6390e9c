//! The monitor's own settings: which sensors, which predicted response they are compared
//! with, on which grid, the timing of evaluation and staleness, topic names, and the Imu
//! inputs ([`super::imu::ImuSensorConfig`]). The configuration layer fills them from the
//! parameter file (`node.sensors`, `node.pipeline`, `node.topics`, `node.imu`); tests and
//! embedders build them directly.

use super::compare::{ComparisonConfig, DEFAULT_NOISE_FLOOR_PSD};
use super::error::MonitorError;
use super::identify::IdentificationSettings;
use super::outputs::Output;
use crate::model::track::Generator;
use crate::msgs::names::validate_topic;
use crate::predict::wayside::{Consist, PassageInterval, SensorSettings, WaysideSensor};
use crate::predict::{EngineInputs, FrequencyGrid};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Default topic names of the monitoring node (inputs and derived outputs).
pub mod topics {
    /// Input: [`crate::msgs::AccelerationBlock`].
    pub const ACCELERATION: &str = "/symtrack/acceleration";
    /// Input: [`crate::msgs::TrainPassage`].
    pub const PASSAGE: &str = "/symtrack/train_passage";
    /// Input: [`crate::msgs::TrackState`].
    pub const TRACK_STATE: &str = "/symtrack/track_state";
    /// Output: predicted [`crate::msgs::PsdBands`] (at passage start).
    pub const PREDICTED: &str = "/symtrack/predicted_bands";
    /// Output: measured [`crate::msgs::PsdBands`] (at passage end).
    pub const MEASURED: &str = "/symtrack/measured_bands";
    /// Output: [`crate::msgs::SpectrumDeviation`].
    pub const DEVIATION: &str = "/symtrack/spectrum_deviation";
    /// Output: [`crate::msgs::DiagnosticArray`].
    pub const DIAGNOSTICS: &str = "/diagnostics";
    /// Output: [`crate::msgs::TrackStateEstimate`] (at passage end, with identification on).
    pub const TRACK_STATE_ESTIMATE: &str = "/symtrack/track_state_estimate";
}

/// The physics the monitor predicts with: the configured engine inputs, and the harvester
/// that a `TrackState` with `generator_installed = true` puts on the rail (its mass and
/// second moment are known even while the configured state has it removed).
#[derive(Clone, Debug, PartialEq)]
pub struct TrackModel {
    /// Engine inputs in the configured track state.
    pub inputs: EngineInputs,
    /// The generator's properties, used whenever a track state says it is installed.
    pub installed_generator: Generator,
}

/// Settings of the monitoring state machine besides the measurement statistics
/// ([`crate::spectra::SpectraConfig`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MonitorConfig {
    /// Accepted sensor ids; blocks from others are counted as
    /// [`BadCause::UnknownSensor`](super::BadCause::UnknownSensor).
    pub sensors: Vec<String>,
    /// Predicted response compared with every sensor (a name of [`crate::predict::RESPONSES`]).
    pub output: String,
    /// Prediction grid (should be log-spaced and reach the usable band of the sensors).
    pub grid: FrequencyGrid,
    /// Upper validity of the pad stiffness law (Hz), for the prediction's warning.
    pub pad_valid_max_hz: f64,
    /// A sensor is STALE when no block arrived for longer than this (s, log time).
    pub stale_timeout_s: f64,
    /// A passage is evaluated at the first event with log time ≥ `passage_end` + this (s).
    pub finalize_delay_s: f64,
    /// Blocks older than this (s, log time) and not needed by a pending passage are dropped.
    pub retention_s: f64,
    /// Input limits: what counts as an implausible block or passage, and how many passages
    /// may wait.
    pub limits: InputLimits,
    /// How measured spectra are compared with the prediction (model band, noise floor).
    pub comparison: ComparisonConfig,
    /// How many evaluated passages [`Monitor::results`](super::Monitor::results) keeps, the
    /// oldest dropped first; `None` keeps all (replay, which reports them all). Each result
    /// holds the measured and predicted spectra of every sensor (≈ 0.4 MiB for 8 sensors at
    /// 25.6 kHz), so a long-running consumer such as the live node bounds it.
    pub max_retained_results: Option<usize>,
    /// Fixed rail sensors judged with the pass-by prediction
    /// ([`crate::predict::wayside`]), by sensor id; every other sensor of `sensors` is judged
    /// with the vehicle-frame response `output` (on-board data). Empty by default.
    pub wayside: BTreeMap<String, WaysideSetup>,
    /// Numerical settings of the wayside sensors' receptance tables.
    pub wayside_table: SensorSettings,
    /// Prediction grid of the wayside sensors (the parameter file's `analysis` grid): the
    /// pass-by statistics are exact where its spacing is at most half a Welch bin, so it is
    /// usually finer than `grid` (2048 log points reach 1.5 Hz spacing only below 400 Hz).
    pub wayside_grid: FrequencyGrid,
    /// The train a fixed sensor's prediction assumes when a `TrainPassage` carries no axle
    /// loads (with them, their number sets the cars and their values the static loads,
    /// [`Consist::from_passage`]). Default: one car.
    pub consist: Consist,
    /// Per-passage identification of the track state ([`super::identify::stage`]); off by
    /// default.
    pub identification: IdentificationSettings,
}

/// How one fixed wayside sensor is predicted. The measured estimate's Welch settings, band
/// layout, confidence and noise floor are the monitor's own (`spectra`, `comparison`), so
/// the prediction is always the expected value of the estimate the monitor computes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WaysideSetup {
    /// Where the sensor is (chainage, position within the span).
    pub sensor: WaysideSensor,
    /// Sample rate assumed until the sensor's first block tells the real one (Hz).
    pub sample_rate_hz: f64,
    /// The evaluated interval around the axles' times at the sensor.
    pub interval: PassageInterval,
    /// Evolutionary-PSD time samples per span (divides `wayside_table.points_per_span`).
    pub time_samples_per_span: usize,
    /// Include the sleeper-passing lines.
    pub parametric: bool,
}

impl MonitorConfig {
    /// Defaults of [`PipelineConfig`] for `sensors`, pad law valid to 2000 Hz, model trusted
    /// over 1–1200 Hz.
    pub fn new(sensors: Vec<String>) -> MonitorConfig {
        MonitorConfig::from_pipeline(sensors, &PipelineConfig::default(), 2000.0, (1.0, 1200.0))
    }

    /// The state-machine part of `pipeline` for `sensors`; `model_band_hz` is the frequency
    /// range the model is trusted over (the parameter file's `analysis.fmin_hz`/`fmax_hz`).
    pub fn from_pipeline(
        sensors: Vec<String>,
        pipeline: &PipelineConfig,
        pad_valid_max_hz: f64,
        model_band_hz: (f64, f64),
    ) -> MonitorConfig {
        MonitorConfig {
            sensors,
            output: pipeline.output.clone(),
            grid: FrequencyGrid {
                fmin_hz: pipeline.fmin_hz,
                fmax_hz: pipeline.fmax_hz,
                points: pipeline.points,
                log: true,
            },
            pad_valid_max_hz,
            stale_timeout_s: pipeline.stale_timeout_s,
            finalize_delay_s: pipeline.finalize_delay_s,
            retention_s: pipeline.retention_s,
            limits: InputLimits {
                max_stamp_skew_s: pipeline.max_stamp_skew_s,
                max_block_s: pipeline.max_block_s,
                max_passage_s: pipeline.max_passage_s,
                max_pending_passages: pipeline.max_pending_passages,
            },
            comparison: ComparisonConfig {
                model_fmin_hz: model_band_hz.0,
                model_fmax_hz: model_band_hz.1,
                noise_floor_psd: pipeline.noise_floor_psd,
                max_noise_fraction: pipeline.max_noise_fraction,
            },
            max_retained_results: None,
            wayside: BTreeMap::new(),
            wayside_table: SensorSettings::default(),
            wayside_grid: FrequencyGrid {
                fmin_hz: model_band_hz.0,
                fmax_hz: model_band_hz.1,
                points: 2400,
                log: false,
            },
            consist: Consist::single(),
            identification: IdentificationSettings::default(),
        }
    }
}

/// Bounds on what the monitor accepts and keeps; each violation is counted as a
/// [`BadCause`](super::BadCause) and the input dropped, so one hostile message can neither pin
/// memory nor silently displace real data.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InputLimits {
    /// A block whose first stamp, or a passage whose start or end, lies more than this from
    /// the message's log time is [`StampOutOfRange`](super::BadCause::StampOutOfRange)
    /// (s). The log time is the recorder's clock, so the rule holds for live input and for
    /// any bag; a sensor clock at 1970 or a year ahead fails it, a few seconds of transport
    /// delay or clock offset do not.
    pub max_stamp_skew_s: f64,
    /// A block spanning more than this (samples / rate, s) is
    /// [`BlockTooLong`](super::BadCause::BlockTooLong).
    pub max_block_s: f64,
    /// A passage lasting longer than this (end − start, s) is
    /// [`PassageTooLong`](super::BadCause::PassageTooLong).
    pub max_passage_s: f64,
    /// At most this many passages wait for evaluation; a further one is
    /// [`TooManyPendingPassages`](super::BadCause::TooManyPendingPassages).
    pub max_pending_passages: usize,
}

/// The monitoring pipeline's settings as the parameter file holds them (`node.pipeline`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Predicted response compared with every sensor (default `rail_sensor_accel`).
    pub output: String,
    /// Prediction grid, log-spaced: lowest frequency (Hz, default 1).
    pub fmin_hz: f64,
    /// Highest frequency (Hz, default 2500).
    pub fmax_hz: f64,
    /// Frequencies (default 2048).
    pub points: usize,
    /// Diagnostics period (s, default 1).
    pub tick_s: f64,
    /// A sensor silent for longer than this is STALE (s, default 5).
    pub stale_timeout_s: f64,
    /// Evaluate a passage this long after its end (s, default 1).
    pub finalize_delay_s: f64,
    /// Keep unused blocks this long (s, default 60).
    pub retention_s: f64,
    /// Largest accepted |stamp − log time| of a block or passage (s, default 600: ten
    /// minutes of clock offset or delay; see [`InputLimits::max_stamp_skew_s`]).
    pub max_stamp_skew_s: f64,
    /// Longest accepted block (s, default 10; sensors send blocks of milliseconds).
    pub max_block_s: f64,
    /// Longest accepted passage (s, default 1800: a 1.5 km freight train at 1 m/s lasts
    /// 1500 s).
    pub max_passage_s: f64,
    /// Most passages waiting for evaluation (default 64; a passage waits its own duration
    /// plus `finalize_delay_s`).
    pub max_pending_passages: usize,
    /// White noise floor of the sensors ((m/s²)²/Hz, default 1e-6), added to every predicted
    /// band (see [`super::compare`]).
    pub noise_floor_psd: f64,
    /// Bands whose prediction is more than this fraction sensor noise are not tested (in
    /// (0, 1], default 0.5).
    pub max_noise_fraction: f64,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            output: "rail_sensor_accel".into(),
            fmin_hz: 1.0,
            fmax_hz: 2500.0,
            points: 2048,
            tick_s: 1.0,
            stale_timeout_s: 5.0,
            finalize_delay_s: 1.0,
            retention_s: 60.0,
            max_stamp_skew_s: 600.0,
            max_block_s: 10.0,
            max_passage_s: 1800.0,
            max_pending_passages: 64,
            noise_floor_psd: DEFAULT_NOISE_FLOOR_PSD,
            max_noise_fraction: 0.5,
        }
    }
}

/// Longest duration setting accepted (s): ten years.
const MAX_DURATION_S: f64 = 3.15e8;

impl PipelineConfig {
    /// Checks every field; the error names it, its value and the allowed range.
    pub fn validate(&self) -> Result<(), MonitorError> {
        if crate::predict::response(&self.output).is_none() {
            return Err(MonitorError::invalid(
                "output",
                &self.output,
                "a prediction output (see `symtrack predict --help`)",
            ));
        }
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(MonitorError::invalid(k, v, "> 0"))
            }
        };
        pos("fmin_hz", self.fmin_hz)?;
        pos("tick_s", self.tick_s)?;
        pos("stale_timeout_s", self.stale_timeout_s)?;
        pos("retention_s", self.retention_s)?;
        pos("max_stamp_skew_s", self.max_stamp_skew_s)?;
        pos("max_block_s", self.max_block_s)?;
        pos("max_passage_s", self.max_passage_s)?;
        // Bounds that keep the ns arithmetic far from i64 overflow (2^63 ns ≈ 292 years).
        for (k, v) in [
            ("max_stamp_skew_s", self.max_stamp_skew_s),
            ("max_block_s", self.max_block_s),
            ("max_passage_s", self.max_passage_s),
            ("retention_s", self.retention_s),
            ("finalize_delay_s", self.finalize_delay_s),
        ] {
            if v > MAX_DURATION_S {
                return Err(MonitorError::invalid(k, v, "≤ 3.15e8 s (10 years)"));
            }
        }
        if !(1..=100_000).contains(&self.max_pending_passages) {
            return Err(MonitorError::invalid(
                "max_pending_passages",
                self.max_pending_passages,
                "1..=100000",
            ));
        }
        if !(self.fmax_hz.is_finite() && self.fmax_hz > self.fmin_hz) {
            return Err(MonitorError::invalid(
                "fmax_hz",
                self.fmax_hz,
                "> node.pipeline.fmin_hz",
            ));
        }
        if !(16..=65_536).contains(&self.points) {
            return Err(MonitorError::invalid("points", self.points, "16..=65536"));
        }
        if !(self.finalize_delay_s.is_finite() && self.finalize_delay_s >= 0.0) {
            return Err(MonitorError::invalid(
                "finalize_delay_s",
                self.finalize_delay_s,
                "≥ 0 s",
            ));
        }
        if !(self.noise_floor_psd.is_finite() && self.noise_floor_psd >= 0.0) {
            return Err(MonitorError::invalid(
                "noise_floor_psd",
                self.noise_floor_psd,
                "≥ 0 ((m/s²)²/Hz)",
            ));
        }
        if !(self.max_noise_fraction > 0.0 && self.max_noise_fraction <= 1.0) {
            return Err(MonitorError::invalid(
                "max_noise_fraction",
                self.max_noise_fraction,
                "in (0, 1]",
            ));
        }
        Ok(())
    }
}

/// Topic names of the node's inputs and outputs (`node.topics`; defaults in [`topics`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TopicsConfig {
    pub acceleration: String,
    pub train_passage: String,
    pub track_state: String,
    pub predicted_bands: String,
    pub measured_bands: String,
    pub spectrum_deviation: String,
    pub diagnostics: String,
    /// Output of the identification stage (published only with identification on).
    pub track_state_estimate: String,
}

impl Default for TopicsConfig {
    fn default() -> Self {
        TopicsConfig {
            acceleration: topics::ACCELERATION.into(),
            train_passage: topics::PASSAGE.into(),
            track_state: topics::TRACK_STATE.into(),
            predicted_bands: topics::PREDICTED.into(),
            measured_bands: topics::MEASURED.into(),
            spectrum_deviation: topics::DEVIATION.into(),
            diagnostics: topics::DIAGNOSTICS.into(),
            track_state_estimate: topics::TRACK_STATE_ESTIMATE.into(),
        }
    }
}

impl TopicsConfig {
    /// Topic of a pipeline output.
    pub fn of(&self, o: &Output) -> &str {
        match o {
            Output::Predicted(_) => &self.predicted_bands,
            Output::Measured(_) => &self.measured_bands,
            Output::Deviation(_) => &self.spectrum_deviation,
            Output::Diagnostics(_) => &self.diagnostics,
            Output::TrackStateEstimate(_) => &self.track_state_estimate,
        }
    }

    /// Every topic by its field name, inputs first.
    pub fn named(&self) -> [(&'static str, &str); 8] {
        [
            ("acceleration", &self.acceleration),
            ("train_passage", &self.train_passage),
            ("track_state", &self.track_state),
            ("predicted_bands", &self.predicted_bands),
            ("measured_bands", &self.measured_bands),
            ("spectrum_deviation", &self.spectrum_deviation),
            ("diagnostics", &self.diagnostics),
            ("track_state_estimate", &self.track_state_estimate),
        ]
    }

    /// Every name is a valid fully qualified ROS topic.
    pub fn validate(&self) -> Result<(), MonitorError> {
        for (k, v) in self.named() {
            validate_topic(v).map_err(|e| MonitorError::invalid(k, v, e.rule()))?;
        }
        Ok(())
    }
}
