//! The comparison pipeline: measured band spectrum over the passage interval vs the
//! predicted band spectrum (model + noise floor), judged by [`crate::spectra::deviation`].

use serde::Serialize;

use super::passage::PassageInterval;
use super::spectrum::ModelSpectrum;
use super::{DEFAULT_NOISE_FLOOR_PSD, SENSOR_CHANNEL, SyntheticError};
use crate::predict::EngineInputs;
use crate::spectra::{
    BandSpectrum, PassageReport, SpectraConfig, WelchEstimate, band_mean_square_from_grid,
    evaluate_channel, evaluate_passage, welch,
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

/// Prediction-side settings of the comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComparisonConfig {
    /// Engine output compared (default [`SENSOR_CHANNEL`]).
    pub channel: String,
    /// Lowest frequency the model is trusted at (Hz); bands reaching below are not formed.
    pub model_fmin_hz: f64,
    /// Highest frequency the model is trusted at (Hz); bands reaching above are not formed.
    /// Default 1200 Hz (the paper set's `analysis.fmax_hz`); the CLI uses the parameter
    /// file's `analysis.fmin_hz`/`fmax_hz`.
    pub model_fmax_hz: f64,
    /// Sensor noise floor added to the prediction ((m/s²)²/Hz, ≥ 0).
    pub noise_floor_psd: f64,
    /// Bands whose predicted mean square is more than this fraction noise are not tested,
    /// in (0, 1]; 1 tests every band. Default 0.5 (noise ≥ model).
    pub max_noise_fraction: f64,
    /// Upper end of the pad law's measured range (Hz), for the prediction's warning only.
    pub pad_valid_max_hz: f64,
}

impl Default for ComparisonConfig {
    fn default() -> Self {
        ComparisonConfig {
            channel: SENSOR_CHANNEL.to_string(),
            model_fmin_hz: 1.0,
            model_fmax_hz: 1200.0,
            noise_floor_psd: DEFAULT_NOISE_FLOOR_PSD,
            max_noise_fraction: 0.5,
            pad_valid_max_hz: f64::INFINITY,
        }
    }
}

impl ComparisonConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), SyntheticError> {
        if !(self.model_fmin_hz.is_finite() && self.model_fmin_hz > 0.0) {
            return Err(SyntheticError::invalid(
                "model_fmin_hz",
                self.model_fmin_hz,
                "must be finite and > 0 (Hz)",
            ));
        }
        if !(self.model_fmax_hz.is_finite() && self.model_fmax_hz > self.model_fmin_hz) {
            return Err(SyntheticError::invalid(
                "model_fmax_hz",
                self.model_fmax_hz,
                format!(
                    "must be finite and > model_fmin_hz = {}",
                    self.model_fmin_hz
                ),
            ));
        }
        if !(self.noise_floor_psd.is_finite() && self.noise_floor_psd >= 0.0) {
            return Err(SyntheticError::invalid(
                "noise_floor_psd",
                self.noise_floor_psd,
                "must be finite and ≥ 0 ((m/s²)²/Hz)",
            ));
        }
        if !(self.max_noise_fraction > 0.0 && self.max_noise_fraction <= 1.0) {
            return Err(SyntheticError::invalid(
                "max_noise_fraction",
                self.max_noise_fraction,
                "must be in (0, 1]",
            ));
        }
        Ok(())
    }
}

/// Prediction-side detail of one band (same order as the report's bands).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BandComparison {
    /// Nominal label.
    pub label: String,
    /// Exact centre (Hz).
    pub center_hz: f64,
    /// Predicted band-averaged model PSD, without noise ((m/s²)²/Hz).
    pub model_psd: Option<f64>,
    /// Noise floor (band average = the floor) ((m/s²)²/Hz).
    pub noise_psd: f64,
    /// `noise / (model + noise)` of the predicted band.
    pub noise_fraction: Option<f64>,
    /// `true` if not tested because `noise_fraction > max_noise_fraction`.
    pub noise_dominated: bool,
}

/// Result of comparing one record with the prediction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Engine output compared.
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
    /// Band range formed (Hz): `[max(min_freq_hz, model_fmin_hz), min(usable max, model_fmax_hz)]`.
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
/// [`fine_grids`](super::fine_grids) over `[cfg.model_fmin_hz, cfg.model_fmax_hz]` (0.1 %
/// log steps below 100 Hz, 0.1 Hz above: ≥ 200 points in every band, and the
/// inter-wheel interference ripple resolved) and compares (see [`compare_with_model`]).
pub fn compare_passage(
    inputs: &EngineInputs,
    spectra: &SpectraConfig,
    record: &PassageRecord<'_>,
    cfg: &ComparisonConfig,
) -> Result<Comparison, SyntheticError> {
    cfg.validate()?;
    let model = ModelSpectrum::predict_fine(
        inputs,
        &cfg.channel,
        record.speed_mps,
        cfg.model_fmin_hz,
        cfg.model_fmax_hz,
        cfg.pad_valid_max_hz,
    )?;
    compare_with_model(&model, spectra, record, cfg)
}

/// Compares `record` with an already computed `model` spectrum (at the record's speed),
/// e.g. to judge many passages against one prediction:
///
/// 1. Welch PSD (`spectra.welch`, `spectra.quality`) of the passage-interval samples only;
/// 2. bands of `spectra.band_kind` lying wholly in
///    `[max(deviation.min_freq_hz, model_fmin_hz), min(deviation.usable_max_hz(f_s), model_fmax_hz)]`;
/// 3. predicted band mean square = `∫ model` over the band (trapezoid on the model grid)
///    `+ noise_floor_psd × width`; bands more than `max_noise_fraction` noise get no
///    prediction (not tested);
/// 4. [`evaluate_channel`] and [`evaluate_passage`] with `spectra.deviation`.
pub fn compare_with_model(
    model: &ModelSpectrum,
    spectra: &SpectraConfig,
    record: &PassageRecord<'_>,
    cfg: &ComparisonConfig,
) -> Result<Comparison, SyntheticError> {
    cfg.validate()?;
    spectra.validate()?;
    let fs = record.sample_rate_hz;
    if !(fs.is_finite() && fs > 0.0) {
        return Err(SyntheticError::invalid(
            "sample_rate_hz",
            fs,
            "must be finite and > 0 (Hz)",
        ));
    }
    if !(record.speed_mps.is_finite() && record.speed_mps > 0.0) {
        return Err(SyntheticError::invalid(
            "speed_mps",
            record.speed_mps,
            "must be finite and > 0 (m/s)",
        ));
    }
    if (model.speed_mps / record.speed_mps - 1.0).abs() > 1e-9 {
        return Err(SyntheticError::invalid(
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
        return Err(SyntheticError::invalid(
            "passage",
            format!("{}–{} s", p.start_s, p.end_s),
            format!("must satisfy 0 ≤ start < end ≤ record length {record_s} s"),
        ));
    }
    let range = p.sample_range(fs, record.samples.len());
    let samples = &record.samples[range];
    let est = welch(samples, fs, &spectra.welch, &spectra.quality)?;
    let dev = &spectra.deviation;
    let band_lo = dev.min_freq_hz.max(cfg.model_fmin_hz);
    let band_hi = dev.usable_max_hz(fs).min(cfg.model_fmax_hz);
    let measured = est.band_spectrum(spectra.band_kind, band_lo, band_hi);
    let mut predicted = Vec::with_capacity(measured.bands.len());
    let mut bands = Vec::with_capacity(measured.bands.len());
    for b in &measured.bands {
        let width = b.band.width_hz();
        let model_ms = band_mean_square_from_grid(&model.freq_hz, &model.psd, &b.band);
        let noise_ms = cfg.noise_floor_psd * width;
        let total = model_ms.map(|m| m + noise_ms);
        let noise_fraction = total.map(|t| if t > 0.0 { noise_ms / t } else { 1.0 });
        let noise_dominated = noise_fraction.is_some_and(|q| q > cfg.max_noise_fraction);
        predicted.push(if noise_dominated { None } else { total });
        bands.push(BandComparison {
            label: b.band.label.clone(),
            center_hz: b.band.center_hz,
            model_psd: model_ms.map(|m| m / width),
            noise_psd: cfg.noise_floor_psd,
            noise_fraction,
            noise_dominated,
        });
    }
    let channel = evaluate_channel(&cfg.channel, &measured, &predicted, fs, dev)?;
    let report = evaluate_passage(vec![channel], dev);
    Ok(Comparison {
        channel: cfg.channel.clone(),
        speed_mps: record.speed_mps,
        sample_rate_hz: fs,
        passage: p,
        n_samples_analysed: samples.len(),
        noise_floor_psd: cfg.noise_floor_psd,
        band_range_hz: (band_lo, band_hi),
        welch: est,
        measured,
        bands,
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
