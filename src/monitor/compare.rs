//! The one comparison of a measured spectrum with the prediction, used by the monitor (node
//! and replay) and by `symtrack check`: the Welch estimate's bands over the model's trusted
//! range, the predicted band mean squares plus the sensor noise floor, bands dominated by that
//! noise left untested, and the deviation rule.
//!
//! Sensor noise is additive and independent of the vibration, so the expected measured band
//! mean square is `P_model + N₀·(f₂ − f₁)` for a white floor `N₀`. Where the noise would be more
//! than `max_noise_fraction` of the predicted band, a track fault would be masked by the sensor
//! and an inaccurate floor setting would itself raise flags: such bands get no prediction and
//! are reported `excluded` (reason `no_prediction`) and `noise_dominated`.

use super::error::MonitorError;
use crate::spectra::{
    Band, BandSpectrum, ChannelReport, SpectraConfig, WelchEstimate, band_mean_square_from_grid,
    evaluate_channel,
};
use serde::{Deserialize, Serialize};

/// Prediction-side settings of the comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ComparisonConfig {
    /// Lowest frequency the model is trusted at (Hz); bands reaching below are not formed.
    pub model_fmin_hz: f64,
    /// Highest frequency the model is trusted at (Hz); bands reaching above are not formed.
    pub model_fmax_hz: f64,
    /// Sensor noise floor added to the prediction ((m/s²)²/Hz, ≥ 0). Default 1e-6 (1 mm/s²/√Hz
    /// ≈ 100 µg/√Hz, a high-range IEPE rail accelerometer).
    pub noise_floor_psd: f64,
    /// Bands whose predicted mean square is more than this fraction noise are not tested, in
    /// (0, 1]; 1 tests every band. Default 0.5 (noise ≥ model).
    pub max_noise_fraction: f64,
}

/// Default sensor noise floor ((m/s²)²/Hz).
pub const DEFAULT_NOISE_FLOOR_PSD: f64 = 1e-6;

impl Default for ComparisonConfig {
    fn default() -> Self {
        ComparisonConfig {
            model_fmin_hz: 1.0,
            model_fmax_hz: 1200.0,
            noise_floor_psd: DEFAULT_NOISE_FLOOR_PSD,
            max_noise_fraction: 0.5,
        }
    }
}

impl ComparisonConfig {
    /// Checks ranges; the error names the field, its value and the allowed range.
    pub fn validate(&self) -> Result<(), MonitorError> {
        if !(self.model_fmin_hz.is_finite() && self.model_fmin_hz > 0.0) {
            return Err(MonitorError::invalid(
                "model_fmin_hz",
                self.model_fmin_hz,
                "must be finite and > 0 (Hz)",
            ));
        }
        if !(self.model_fmax_hz.is_finite() && self.model_fmax_hz > self.model_fmin_hz) {
            return Err(MonitorError::invalid(
                "model_fmax_hz",
                self.model_fmax_hz,
                format!(
                    "must be finite and > model_fmin_hz = {}",
                    self.model_fmin_hz
                ),
            ));
        }
        if !(self.noise_floor_psd.is_finite() && self.noise_floor_psd >= 0.0) {
            return Err(MonitorError::invalid(
                "noise_floor_psd",
                self.noise_floor_psd,
                "must be finite and ≥ 0 ((m/s²)²/Hz)",
            ));
        }
        if !(self.max_noise_fraction > 0.0 && self.max_noise_fraction <= 1.0) {
            return Err(MonitorError::invalid(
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

/// One sensor's measured spectrum judged against the prediction.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectrumComparison {
    /// Band range formed (Hz): `[max(min_freq_hz, model_fmin_hz), min(f_s/2, model_fmax_hz)]`.
    pub band_range_hz: (f64, f64),
    /// Measured band spectrum.
    pub measured: BandSpectrum,
    /// Predicted mean square per band (model + noise; `None` where untested).
    pub predicted_mean_square: Vec<Option<f64>>,
    /// Prediction detail per band.
    pub bands: Vec<BandComparison>,
    /// The deviation rule's verdict.
    pub channel: ChannelReport,
}

/// The predicted mean square of `band` (model integrated on its grid + noise floor; `None`
/// when the grid does not cover the band or the noise dominates) and its detail.
pub fn predict_band(
    model_freq_hz: &[f64],
    model_psd: &[f64],
    band: &Band,
    cfg: &ComparisonConfig,
) -> (Option<f64>, BandComparison) {
    let width = band.width_hz();
    let model_ms = band_mean_square_from_grid(model_freq_hz, model_psd, band);
    let noise_ms = cfg.noise_floor_psd * width;
    let total = model_ms.map(|m| m + noise_ms);
    let noise_fraction = total.map(|t| if t > 0.0 { noise_ms / t } else { 1.0 });
    let noise_dominated = noise_fraction.is_some_and(|q| q > cfg.max_noise_fraction);
    (
        if noise_dominated { None } else { total },
        BandComparison {
            label: band.label.clone(),
            center_hz: band.center_hz,
            model_psd: model_ms.map(|m| m / width),
            noise_psd: cfg.noise_floor_psd,
            noise_fraction,
            noise_dominated,
        },
    )
}

/// Compares the Welch estimate `est` of sensor `channel` (sample rate `sample_rate_hz`) with
/// the predicted one-sided PSD `model_psd` on the increasing grid `model_freq_hz`:
///
/// 1. bands of `spectra.band_kind` lying wholly in
///    `[max(deviation.min_freq_hz, model_fmin_hz), min(f_s/2, model_fmax_hz)]`;
/// 2. predicted band mean square = `∫ model` over the band (trapezoid on the model grid)
///    `+ noise_floor_psd × width`; bands more than `max_noise_fraction` noise, or outside the
///    model grid, get no prediction (not tested);
/// 3. [`evaluate_channel`] with `spectra.deviation` (which also excludes bands above the
///    usable band of the sensor and unresolved bands).
///
/// Fails when the settings or the sample rate are invalid or when no band can be formed.
pub fn compare_spectrum(
    channel: &str,
    est: &WelchEstimate,
    sample_rate_hz: f64,
    model_freq_hz: &[f64],
    model_psd: &[f64],
    spectra: &SpectraConfig,
    cfg: &ComparisonConfig,
) -> Result<SpectrumComparison, MonitorError> {
    let measured = measured_bands(est, sample_rate_hz, spectra, cfg)?;
    let (predicted, bands): (Vec<_>, Vec<_>) = measured
        .1
        .bands
        .iter()
        .map(|b| predict_band(model_freq_hz, model_psd, &b.band, cfg))
        .unzip();
    judge(
        channel,
        measured,
        predicted,
        bands,
        None,
        sample_rate_hz,
        spectra,
    )
}

/// The band statistics of a fixed wayside sensor's pass-by estimate, as the pass-by
/// prediction gives them ([`crate::predict::wayside::WaysideBand`]): the expected band mean
/// square of the measured estimate (random and deterministic parts plus the sensor noise)
/// and the effective degrees of freedom of its non-stationary scatter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PredictedBand {
    /// Exact band centre (Hz): matched to the measured band of the same centre.
    pub center_hz: f64,
    /// Expected band mean square, noise included ((m/s²)²); `None` where not predicted.
    pub mean_square: Option<f64>,
    /// Its noise part ((m/s²)²).
    pub noise_mean_square: f64,
    /// Effective degrees of freedom of the band estimate.
    pub edof: f64,
}

/// Like [`compare_spectrum`], for a prediction made band by band (a fixed wayside sensor):
/// each measured band takes the predicted mean square of the band with its centre and is
/// judged with the predicted EDOF instead of the stationary one, so the χ² bounds are those
/// of the pass-by estimate. The noise rule and the deviation rule are the same as for
/// [`compare_spectrum`]; bands without a predicted band are not tested.
pub fn compare_bands(
    channel: &str,
    est: &WelchEstimate,
    sample_rate_hz: f64,
    predicted: &[PredictedBand],
    spectra: &SpectraConfig,
    cfg: &ComparisonConfig,
) -> Result<SpectrumComparison, MonitorError> {
    let measured = measured_bands(est, sample_rate_hz, spectra, cfg)?;
    let mut edof = Vec::with_capacity(measured.1.bands.len());
    let (ms, bands): (Vec<_>, Vec<_>) = measured
        .1
        .bands
        .iter()
        .map(|b| {
            let c = b.band.center_hz;
            let p = predicted
                .iter()
                .find(|p| (p.center_hz - c).abs() <= 1e-9 * c)
                .filter(|p| p.edof.is_finite() && p.edof > 0.0);
            edof.push(p.map_or(b.edof, |p| p.edof));
            let width = b.band.width_hz();
            let total = p.and_then(|p| p.mean_square);
            let noise_ms = p.map_or(0.0, |p| p.noise_mean_square);
            let noise_fraction = total.map(|t| if t > 0.0 { noise_ms / t } else { 1.0 });
            let noise_dominated = noise_fraction.is_some_and(|q| q > cfg.max_noise_fraction);
            (
                if noise_dominated { None } else { total },
                BandComparison {
                    label: b.band.label.clone(),
                    center_hz: c,
                    model_psd: total.map(|t| (t - noise_ms) / width),
                    noise_psd: noise_ms / width,
                    noise_fraction,
                    noise_dominated,
                },
            )
        })
        .unzip();
    judge(
        channel,
        measured,
        ms,
        bands,
        Some(edof),
        sample_rate_hz,
        spectra,
    )
}

/// The measured bands the comparison forms, with their range.
fn measured_bands(
    est: &WelchEstimate,
    sample_rate_hz: f64,
    spectra: &SpectraConfig,
    cfg: &ComparisonConfig,
) -> Result<((f64, f64), BandSpectrum), MonitorError> {
    cfg.validate()?;
    let dev = &spectra.deviation;
    let lo = dev.min_freq_hz.max(cfg.model_fmin_hz);
    let hi = (sample_rate_hz / 2.0).min(cfg.model_fmax_hz);
    let measured = est.band_spectrum(spectra.band_kind, lo, hi);
    if measured.bands.is_empty() {
        return Err(MonitorError::NoBands {
            lo_hz: lo,
            hi_hz: hi,
        });
    }
    Ok(((lo, hi), measured))
}

/// The deviation rule on the measured bands with their predictions; `edof` replaces the
/// measured bands' stationary EDOF in the χ² bounds when given.
fn judge(
    channel: &str,
    ((lo, hi), measured): ((f64, f64), BandSpectrum),
    predicted: Vec<Option<f64>>,
    bands: Vec<BandComparison>,
    edof: Option<Vec<f64>>,
    sample_rate_hz: f64,
    spectra: &SpectraConfig,
) -> Result<SpectrumComparison, MonitorError> {
    let dev = &spectra.deviation;
    let channel = match edof {
        None => evaluate_channel(channel, &measured, &predicted, sample_rate_hz, dev)?,
        Some(nu) => {
            let mut judged = measured.clone();
            for (b, nu) in judged.bands.iter_mut().zip(nu) {
                b.edof = nu;
            }
            evaluate_channel(channel, &judged, &predicted, sample_rate_hz, dev)?
        }
    };
    Ok(SpectrumComparison {
        band_range_hz: (lo, hi),
        measured,
        predicted_mean_square: predicted,
        bands,
        channel,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectra::{QualityConfig, welch};

    /// A band-by-band prediction is judged with its own EDOF: the same measured spectrum and
    /// the same predicted mean squares, with ν = 2 instead of the stationary EDOF, give wider
    /// bounds (χ²₂ at 99 %: −23 dB … +7.2 dB before the margin), and every band takes the
    /// predicted mean square of the band with its centre.
    #[test]
    fn band_prediction_replaces_the_mean_square_and_the_edof() {
        let fs = 2048.0;
        let x: Vec<f64> = (0..16384)
            .map(|n| ((n as f64 * 0.618_034).fract() - 0.5) * 2.0)
            .collect();
        let spectra = SpectraConfig::default();
        let cfg = ComparisonConfig {
            noise_floor_psd: 0.0,
            ..ComparisonConfig::default()
        };
        let est = welch(&x, fs, &spectra.welch, &QualityConfig::default()).unwrap();
        let stationary = est.band_spectrum(spectra.band_kind, 1.0, 1024.0);
        let predicted: Vec<PredictedBand> = stationary
            .bands
            .iter()
            .map(|b| PredictedBand {
                center_hz: b.band.center_hz,
                mean_square: Some(b.mean_square * 2.0),
                noise_mean_square: 0.0,
                edof: 2.0,
            })
            .collect();
        let c = compare_bands("s", &est, fs, &predicted, &spectra, &cfg).unwrap();
        let tested: Vec<_> = c
            .channel
            .bands
            .iter()
            .filter(|b| b.lower_db.is_some())
            .collect();
        assert!(tested.len() >= 5, "{} bands tested", tested.len());
        for b in tested {
            assert_eq!(b.edof, 2.0);
            assert!(
                (b.ratio_db.unwrap() + 3.0103).abs() < 1e-3,
                "{:?}",
                b.ratio_db
            );
            assert!(b.lower_db.unwrap() < -25.0 && b.upper_db.unwrap() > 10.0);
        }
    }
}
