//! A synthetic or measured record judged like the monitor judges a passage: the Welch
//! estimate over the passage interval, then the monitor's own comparison
//! ([`crate::monitor::compare_spectrum`]: model + noise floor, noise-dominated bands untested,
//! the deviation rule).

use serde::Serialize;

use super::passage::PassageInterval;
use super::spectrum::ModelSpectrum;
use super::{SENSOR_CHANNEL, SimulationError};
use crate::monitor::{BandComparison, ComparisonConfig, MonitorError, compare_spectrum};
use crate::predict::EngineInputs;
use crate::spectra::{
    BandSpectrum, PassageReport, SpectraConfig, WelchEstimate, evaluate_passage, welch,
};

/// An acceleration record to be judged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassageRecord<'a> {
    /// Samples (m/s²) at `t = n / sample_rate_hz`.
    pub samples: &'a [f64],
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// The interval (from the record start) when the vehicle is over the sensor; only
    /// these samples are analysed.
    pub passage: PassageInterval,
    /// Vehicle speed during the passage (m/s).
    pub speed_mps: f64,
}

/// Settings of [`compare_passage`] / [`compare_with_model`]: which response is compared and
/// the monitor's comparison settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckConfig {
    /// Engine response compared (default [`SENSOR_CHANNEL`]).
    pub channel: String,
    /// Upper end of the pad law's measured range (Hz), for the prediction's warning only.
    pub pad_valid_max_hz: f64,
    /// Model band and sensor noise floor, exactly as the monitor uses them.
    pub comparison: ComparisonConfig,
}

impl Default for CheckConfig {
    fn default() -> Self {
        CheckConfig {
            channel: SENSOR_CHANNEL.to_string(),
            pad_valid_max_hz: f64::INFINITY,
            comparison: ComparisonConfig::default(),
        }
    }
}

/// The `'static` field name of a comparison setting (for [`SimulationError::Invalid`]).
fn comparison_field(field: &str) -> &'static str {
    match field {
        "model_fmin_hz" => "model_fmin_hz",
        "model_fmax_hz" => "model_fmax_hz",
        "noise_floor_psd" => "noise_floor_psd",
        "max_noise_fraction" => "max_noise_fraction",
        _ => "comparison",
    }
}

/// A comparison setting out of range, as a simulation error.
fn settings_error(e: MonitorError) -> SimulationError {
    match e {
        MonitorError::Spectra(s) => SimulationError::Spectra(s),
        MonitorError::Invalid {
            field,
            value,
            allowed,
        } => SimulationError::Invalid {
            field: comparison_field(&field),
            value,
            allowed,
        },
        e @ MonitorError::NoBands { .. } => SimulationError::Invalid {
            field: "passage",
            value: String::new(),
            allowed: e.to_string(),
        },
    }
}

/// Result of comparing one record with the prediction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Engine output compared (also the channel name of the report).
    pub channel: String,
    /// Speed (m/s).
    pub speed_mps: f64,
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Interval analysed.
    pub passage: PassageInterval,
    /// Samples analysed.
    pub n_samples_analysed: usize,
    /// Noise floor added to the prediction ((m/s²)²/Hz).
    pub noise_floor_psd: f64,
    /// Band range formed (Hz): `[max(min_freq_hz, model_fmin_hz), min(f_s/2, model_fmax_hz)]`.
    pub band_range_hz: (f64, f64),
    /// Welch estimate over the passage interval.
    pub welch: WelchEstimate,
    /// Measured band spectrum.
    pub measured: BandSpectrum,
    /// Prediction detail per band.
    pub bands: Vec<BandComparison>,
    /// The deviation report (one channel).
    pub report: PassageReport,
    /// The model spectrum used (without noise) — not serialised (thousands of points).
    #[serde(skip)]
    pub model: ModelSpectrum,
    /// Prediction warnings.
    pub warnings: Vec<String>,
}

/// Predicts `cfg.channel` for `inputs` at the record's speed on the
/// [`fine_grids`](super::fine_grids) over the comparison's model band (0.1 %
/// log steps below 100 Hz, 0.1 Hz above: ≥ 200 points in every band, and the
/// inter-wheel interference ripple resolved) and compares (see [`compare_with_model`]).
pub fn compare_passage(
    inputs: &EngineInputs,
    spectra: &SpectraConfig,
    record: &PassageRecord<'_>,
    cfg: &CheckConfig,
) -> Result<Comparison, SimulationError> {
    cfg.comparison.validate().map_err(settings_error)?;
    let model = ModelSpectrum::predict_fine(
        inputs,
        &cfg.channel,
        record.speed_mps,
        cfg.comparison.model_fmin_hz,
        cfg.comparison.model_fmax_hz,
        cfg.pad_valid_max_hz,
    )?;
    compare_with_model(&model, spectra, record, cfg)
}

/// Compares `record` with an already computed `model` spectrum (at the record's speed),
/// e.g. to judge many passages against one prediction:
///
/// 1. Welch PSD (`spectra.welch`, `spectra.quality`) of the passage-interval samples only;
/// 2. the monitor's comparison, [`compare_spectrum`] (the node and replay run the same);
/// 3. [`evaluate_passage`] with `spectra.deviation`.
pub fn compare_with_model(
    model: &ModelSpectrum,
    spectra: &SpectraConfig,
    record: &PassageRecord<'_>,
    cfg: &CheckConfig,
) -> Result<Comparison, SimulationError> {
    cfg.comparison.validate().map_err(settings_error)?;
    spectra.validate()?;
    let fs = record.sample_rate_hz;
    if !(fs.is_finite() && fs > 0.0) {
        return Err(SimulationError::invalid(
            "sample_rate_hz",
            fs,
            "must be finite and > 0 (Hz)",
        ));
    }
    if !(record.speed_mps.is_finite() && record.speed_mps > 0.0) {
        return Err(SimulationError::invalid(
            "speed_mps",
            record.speed_mps,
            "must be finite and > 0 (m/s)",
        ));
    }
    if (model.speed_mps / record.speed_mps - 1.0).abs() > 1e-9 {
        return Err(SimulationError::invalid(
            "speed_mps",
            record.speed_mps,
            format!(
                "the model spectrum was predicted at {} m/s",
                model.speed_mps
            ),
        ));
    }
    let record_s = record.samples.len() as f64 / fs;
    let p = record.passage;
    if !(p.start_s.is_finite()
        && p.end_s.is_finite()
        && p.start_s >= 0.0
        && p.end_s > p.start_s
        && p.end_s <= record_s * (1.0 + 1e-12))
    {
        return Err(SimulationError::invalid(
            "passage",
            format!("{}–{} s", p.start_s, p.end_s),
            format!("must satisfy 0 ≤ start < end ≤ record length {record_s} s"),
        ));
    }
    let range = p.sample_range(fs, record.samples.len());
    let samples = &record.samples[range];
    let est = welch(samples, fs, &spectra.welch, &spectra.quality)?;
    let c = compare_spectrum(
        &cfg.channel,
        &est,
        fs,
        &model.freq_hz,
        &model.psd,
        spectra,
        &cfg.comparison,
    )
    .map_err(settings_error)?;
    let report = evaluate_passage(vec![c.channel], &spectra.deviation);
    Ok(Comparison {
        channel: cfg.channel.clone(),
        speed_mps: record.speed_mps,
        sample_rate_hz: fs,
        passage: p,
        n_samples_analysed: samples.len(),
        noise_floor_psd: cfg.comparison.noise_floor_psd,
        band_range_hz: c.band_range_hz,
        welch: est,
        measured: c.measured,
        bands: c.bands,
        report,
        model: model.clone(),
        warnings: model.warnings.clone(),
    })
}

impl Comparison {
    /// Predicted PSD (model + noise floor) on the model grid, for plotting.
    pub fn predicted_psd_with_noise(&self) -> Vec<f64> {
        self.model
            .psd
            .iter()
            .map(|s| s + self.noise_floor_psd)
            .collect()
    }
}
