//! Judging measured band spectra against predicted ones (docs/model.md, "Deviation rule").
//!
//! Per channel and band `b`: `R_b = P_meas / P_pred`, `R_dB = 10 log10 R_b`.
//! If the prediction were exact, `ν_b R_b ~ χ²_{ν_b}`. The band is accepted
//! when
//!
//! ```text
//! −m + 10 log10(χ²_{ν_b; α/2} / ν_b)  ≤  R_dB  ≤  +m + 10 log10(χ²_{ν_b; 1−α/2} / ν_b)
//! ```
//!
//! with `α = 1 − confidence` (default confidence 0.99 per band; with
//! `bonferroni = true`, `α` is divided by the number of bands tested in the
//! channel, giving a family-wise level) and the model-uncertainty margin
//! `m = model_margin_db` (default 3 dB). Equivalently: flag when the measured
//! band's chi-square interval, widened by ±m, excludes the prediction.
//!
//! Outside the bounds the band is `High` or `Low`; severity is `Warn` when the
//! excess beyond the bound is at most `error_extra_db` (default 6 dB), `Error`
//! beyond that. Bands below `min_freq_hz` or above the sensor's usable band
//! `min(f_s/2 · nyquist_fraction, sensor_resonance_hz / resonance_divisor,
//! max_freq_hz)`, and bands without a valid prediction, are `Excluded`; bands
//! with fewer than 2 full Welch bins are `Unresolved`. Neither is tested.
//!
//! [`PersistenceTracker`] escalates a band flagged in this passage and in at least
//! `min_flagged` of the last `window_passages` passages (default 3 of 5, this one included) to
//! `Error` — the band, its channel and the passage. A passage in which the band is not flagged
//! is judged on its own (not escalated); the history still counts it as unflagged.

use std::collections::{BTreeMap, VecDeque};

use serde::{Deserialize, Serialize};

use super::bands::{Band, band_mean_square_from_grid};
use super::confidence::chi2_quantile;
use super::error::SpectraError;
use super::welch::BandSpectrum;

/// Persistence rule: flagged in `min_flagged` of the last `window_passages`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PersistenceConfig {
    /// Passages remembered (M), ≥ 1. Default 5.
    pub window_passages: usize,
    /// Flags needed within the window to escalate (N), `1 ≤ N ≤ M`. Default 3.
    pub min_flagged: usize,
}

impl Default for PersistenceConfig {
    fn default() -> Self {
        PersistenceConfig {
            window_passages: 5,
            min_flagged: 3,
        }
    }
}

/// Deviation-rule parameters. All levels in dB are `10 log10` of power ratios.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeviationConfig {
    /// Two-sided confidence of the chi-square interval, in (0, 1). Default 0.99.
    pub confidence: f64,
    /// Divide `1 − confidence` by the number of tested bands per channel. Default false.
    pub bonferroni: bool,
    /// Model-uncertainty margin `m` (dB, ≥ 0). Default 3 dB [assumed].
    pub model_margin_db: f64,
    /// Excess beyond the bound (dB, ≥ 0) above which a flag is `Error` rather than `Warn`. Default 6 dB.
    pub error_extra_db: f64,
    /// Lowest usable frequency (Hz, ≥ 0): bands with a lower edge below it are
    /// excluded (accelerometer/conditioning high-pass, drift). Default 1 Hz [assumed].
    pub min_freq_hz: f64,
    /// Optional explicit upper limit (Hz).
    pub max_freq_hz: Option<f64>,
    /// Usable fraction of Nyquist (anti-alias filter roll-off), in (0, 1]. Default 0.8.
    pub nyquist_fraction: f64,
    /// Mounted sensor resonance (Hz), if known.
    pub sensor_resonance_hz: Option<f64>,
    /// Usable band ends at `sensor_resonance_hz / resonance_divisor` (> 0). Default 3
    /// (response flat to ≈ ±1 dB up to a third of the resonance for a lightly damped sensor).
    pub resonance_divisor: f64,
    /// Number of most deviating bands listed in the passage verdict. Default 5.
    pub top_n: usize,
    /// Persistence rule.
    pub persistence: PersistenceConfig,
}

impl Default for DeviationConfig {
    fn default() -> Self {
        DeviationConfig {
            confidence: 0.99,
            bonferroni: false,
            model_margin_db: 3.0,
            error_extra_db: 6.0,
            min_freq_hz: 1.0,
            max_freq_hz: None,
            nyquist_fraction: 0.8,
            sensor_resonance_hz: None,
            resonance_divisor: 3.0,
            top_n: 5,
            persistence: PersistenceConfig::default(),
        }
    }
}

fn invalid(field: &'static str, value: impl ToString, allowed: &'static str) -> SpectraError {
    SpectraError::InvalidConfig {
        field,
        value: value.to_string(),
        allowed,
    }
}

impl DeviationConfig {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), SpectraError> {
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(invalid("confidence", self.confidence, "(0, 1) exclusive"));
        }
        if !(self.model_margin_db.is_finite() && self.model_margin_db >= 0.0) {
            return Err(invalid(
                "model_margin_db",
                self.model_margin_db,
                "finite and ≥ 0 dB",
            ));
        }
        if !(self.error_extra_db.is_finite() && self.error_extra_db >= 0.0) {
            return Err(invalid(
                "error_extra_db",
                self.error_extra_db,
                "finite and ≥ 0 dB",
            ));
        }
        if !(self.min_freq_hz.is_finite() && self.min_freq_hz >= 0.0) {
            return Err(invalid(
                "min_freq_hz",
                self.min_freq_hz,
                "finite and ≥ 0 Hz",
            ));
        }
        if let Some(f) = self.max_freq_hz.filter(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(invalid("max_freq_hz", f, "finite and > 0 Hz (or absent)"));
        }
        if !(self.nyquist_fraction > 0.0 && self.nyquist_fraction <= 1.0) {
            return Err(invalid("nyquist_fraction", self.nyquist_fraction, "(0, 1]"));
        }
        if let Some(f) = self
            .sensor_resonance_hz
            .filter(|f| !(f.is_finite() && *f > 0.0))
        {
            return Err(invalid(
                "sensor_resonance_hz",
                f,
                "finite and > 0 Hz (or absent)",
            ));
        }
        if !(self.resonance_divisor.is_finite() && self.resonance_divisor > 0.0) {
            return Err(invalid(
                "resonance_divisor",
                self.resonance_divisor,
                "finite and > 0",
            ));
        }
        let p = &self.persistence;
        if p.window_passages == 0 {
            return Err(invalid(
                "persistence.window_passages",
                p.window_passages,
                "≥ 1",
            ));
        }
        if p.min_flagged == 0 || p.min_flagged > p.window_passages {
            return Err(invalid(
                "persistence.min_flagged",
                p.min_flagged,
                "1 ≤ min_flagged ≤ window_passages",
            ));
        }
        Ok(())
    }

    /// Upper end of the usable band (Hz) at `sample_rate_hz`.
    pub fn usable_max_hz(&self, sample_rate_hz: f64) -> f64 {
        let mut f = sample_rate_hz / 2.0 * self.nyquist_fraction;
        if let Some(r) = self.sensor_resonance_hz {
            f = f.min(r / self.resonance_divisor);
        }
        if let Some(m) = self.max_freq_hz {
            f = f.min(m);
        }
        f
    }
}

/// Outcome of one band's test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeviationFlag {
    /// Measured significantly below prediction.
    Low,
    /// Measured significantly above prediction.
    High,
    /// Within the bounds.
    Consistent,
    /// Fewer than 2 full bins: not tested.
    Unresolved,
    /// Outside the usable band or without prediction: not tested.
    Excluded,
}

/// Why a band was excluded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExclusionReason {
    /// Lower edge below `min_freq_hz`.
    BelowFloor,
    /// Upper edge above the usable band.
    AboveUsableBand,
    /// Prediction missing, non-finite or ≤ 0.
    NoPrediction,
}

/// Severity, ordered `Ok < Warn < Error`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// Nothing to report.
    Ok,
    /// Just outside the bounds (excess ≤ `error_extra_db`).
    Warn,
    /// Far outside the bounds, or persistent.
    Error,
}

impl Severity {
    /// Lower-case name, as serialised (`ok`, `warn`, `error`).
    pub fn name(self) -> &'static str {
        match self {
            Severity::Ok => "ok",
            Severity::Warn => "warn",
            Severity::Error => "error",
        }
    }
}

/// One band's verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BandDeviation {
    /// The band.
    pub band: Band,
    /// Measured band-averaged PSD (unit²/Hz, e.g. (m/s²)²/Hz).
    pub measured_psd: f64,
    /// Predicted band-averaged PSD (unit²/Hz), if any.
    pub predicted_psd: Option<f64>,
    /// `10 log10(measured / predicted)` (dB).
    pub ratio_db: Option<f64>,
    /// Lower acceptance bound on `ratio_db` (dB).
    pub lower_db: Option<f64>,
    /// Upper acceptance bound on `ratio_db` (dB).
    pub upper_db: Option<f64>,
    /// Band EDOF used.
    pub edof: f64,
    /// Test outcome.
    pub flag: DeviationFlag,
    /// Set when `flag == Excluded`.
    pub excluded_reason: Option<ExclusionReason>,
    /// Severity.
    pub severity: Severity,
    /// dB beyond the violated bound (0 when not flagged).
    pub excess_db: f64,
}

/// Verdict for one channel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChannelReport {
    /// Channel name.
    pub channel: String,
    /// Per-band verdicts, in band order.
    pub bands: Vec<BandDeviation>,
    /// Bands tested (not excluded, not unresolved).
    pub n_tested: usize,
    /// Bands flagged Low or High.
    pub n_flagged: usize,
    /// Worst band severity.
    pub severity: Severity,
}

/// Entry of the passage's most-deviating list.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopDeviation {
    /// Channel name.
    pub channel: String,
    /// Band index (see [`Band::index`]).
    pub band_index: i32,
    /// Nominal band label.
    pub label: String,
    /// Low or High.
    pub flag: DeviationFlag,
    /// Measured/predicted (dB).
    pub ratio_db: f64,
    /// dB beyond the bound.
    pub excess_db: f64,
    /// Severity.
    pub severity: Severity,
}

/// A band escalated by the persistence rule.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PersistentDeviation {
    /// Channel name.
    pub channel: String,
    /// Band index.
    pub band_index: i32,
    /// Nominal band label.
    pub label: String,
    /// Passages (within the window) in which the band was flagged.
    pub flagged_in: usize,
    /// Passages remembered (≤ `window_passages`).
    pub window: usize,
}

/// Verdict for one passage (all channels).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PassageReport {
    /// Per-channel verdicts.
    pub channels: Vec<ChannelReport>,
    /// Bands tested over all channels.
    pub n_tested: usize,
    /// Bands flagged over all channels.
    pub n_flagged: usize,
    /// Worst severity (raised to `Error` by persistent deviations).
    pub severity: Severity,
    /// Up to `top_n` flagged bands by decreasing excess.
    pub top: Vec<TopDeviation>,
    /// Bands escalated by [`PersistenceTracker::update`] (empty until then).
    pub persistent: Vec<PersistentDeviation>,
}

/// Predicted band mean squares for the bands of `measured`, integrating a
/// model PSD given on any increasing grid (see [`band_mean_square_from_grid`]).
pub fn predicted_band_mean_squares(
    freq_hz: &[f64],
    psd: &[f64],
    measured: &BandSpectrum,
) -> Vec<Option<f64>> {
    measured
        .bands
        .iter()
        .map(|b| band_mean_square_from_grid(freq_hz, psd, &b.band))
        .collect()
}

/// Judge one channel: `predicted_mean_square[i]` is the predicted mean square
/// (unit²) of `measured.bands[i]`, `None` where the prediction is not valid.
pub fn evaluate_channel(
    channel: &str,
    measured: &BandSpectrum,
    predicted_mean_square: &[Option<f64>],
    sample_rate_hz: f64,
    cfg: &DeviationConfig,
) -> Result<ChannelReport, SpectraError> {
    cfg.validate()?;
    super::welch::check_sample_rate(sample_rate_hz)?;
    if predicted_mean_square.len() != measured.bands.len() {
        return Err(SpectraError::LengthMismatch {
            what: "predicted_mean_square",
            expected: measured.bands.len(),
            got: predicted_mean_square.len(),
        });
    }
    let f_max = cfg.usable_max_hz(sample_rate_hz);
    // Pass 1: classify.
    let status: Vec<Result<(), DeviationFlag>> = measured
        .bands
        .iter()
        .zip(predicted_mean_square)
        .map(|(m, p)| {
            if m.band.lower_hz < cfg.min_freq_hz || m.band.upper_hz > f_max || !valid_prediction(*p)
            {
                Err(DeviationFlag::Excluded)
            } else if !m.resolved || m.edof.is_nan() || m.edof <= 0.0 {
                Err(DeviationFlag::Unresolved)
            } else {
                Ok(())
            }
        })
        .collect();
    let n_tested = status.iter().filter(|s| s.is_ok()).count();
    let mut alpha = 1.0 - cfg.confidence;
    if cfg.bonferroni && n_tested > 0 {
        alpha /= n_tested as f64;
    }
    // Pass 2: test.
    let mut bands = Vec::with_capacity(measured.bands.len());
    for ((m, p), st) in measured
        .bands
        .iter()
        .zip(predicted_mean_square)
        .zip(&status)
    {
        let width = m.band.width_hz();
        let predicted_psd = p.filter(|v| valid_prediction(Some(*v))).map(|v| v / width);
        let ratio_db = predicted_psd.map(|pp| 10.0 * (m.psd / pp).log10());
        let mut d = BandDeviation {
            band: m.band.clone(),
            measured_psd: m.psd,
            predicted_psd,
            ratio_db,
            lower_db: None,
            upper_db: None,
            edof: m.edof,
            flag: DeviationFlag::Consistent,
            excluded_reason: None,
            severity: Severity::Ok,
            excess_db: 0.0,
        };
        match st {
            Err(flag) => {
                d.flag = *flag;
                if *flag == DeviationFlag::Excluded {
                    d.excluded_reason = Some(if m.band.lower_hz < cfg.min_freq_hz {
                        ExclusionReason::BelowFloor
                    } else if m.band.upper_hz > f_max {
                        ExclusionReason::AboveUsableBand
                    } else {
                        ExclusionReason::NoPrediction
                    });
                }
            }
            Ok(()) => {
                let nu = m.edof;
                let lower =
                    -cfg.model_margin_db + 10.0 * (chi2_quantile(nu, alpha / 2.0)? / nu).log10();
                let upper = cfg.model_margin_db
                    + 10.0 * (chi2_quantile(nu, 1.0 - alpha / 2.0)? / nu).log10();
                let r = ratio_db.expect("tested bands have a prediction");
                d.lower_db = Some(lower);
                d.upper_db = Some(upper);
                // A NaN ratio (0/0 cannot occur: prediction > 0) counts as Low.
                if r > upper {
                    d.flag = DeviationFlag::High;
                    d.excess_db = r - upper;
                } else if r < lower || r.is_nan() {
                    d.flag = DeviationFlag::Low;
                    d.excess_db = lower - r;
                }
                if d.flag != DeviationFlag::Consistent {
                    d.severity = if d.excess_db > cfg.error_extra_db {
                        Severity::Error
                    } else {
                        Severity::Warn
                    };
                }
            }
        }
        bands.push(d);
    }
    let n_flagged = bands.iter().filter(|d| is_flagged(d.flag)).count();
    let severity = bands
        .iter()
        .map(|d| d.severity)
        .max()
        .unwrap_or(Severity::Ok);
    Ok(ChannelReport {
        channel: channel.to_string(),
        bands,
        n_tested,
        n_flagged,
        severity,
    })
}

fn valid_prediction(p: Option<f64>) -> bool {
    p.is_some_and(|v| v.is_finite() && v > 0.0)
}

fn is_flagged(flag: DeviationFlag) -> bool {
    matches!(flag, DeviationFlag::Low | DeviationFlag::High)
}

/// Combine channel verdicts into a passage verdict with the `top_n` most
/// deviating bands (largest `excess_db` first).
pub fn evaluate_passage(channels: Vec<ChannelReport>, cfg: &DeviationConfig) -> PassageReport {
    let mut top: Vec<TopDeviation> = channels
        .iter()
        .flat_map(|c| {
            c.bands
                .iter()
                .filter(|d| is_flagged(d.flag))
                .map(move |d| TopDeviation {
                    channel: c.channel.clone(),
                    band_index: d.band.index,
                    label: d.band.label.clone(),
                    flag: d.flag,
                    ratio_db: d.ratio_db.unwrap_or(f64::NAN),
                    excess_db: d.excess_db,
                    severity: d.severity,
                })
        })
        .collect();
    top.sort_by(|a, b| b.excess_db.total_cmp(&a.excess_db));
    top.truncate(cfg.top_n);
    PassageReport {
        n_tested: channels.iter().map(|c| c.n_tested).sum(),
        n_flagged: channels.iter().map(|c| c.n_flagged).sum(),
        severity: channels
            .iter()
            .map(|c| c.severity)
            .max()
            .unwrap_or(Severity::Ok),
        channels,
        top,
        persistent: Vec::new(),
    }
}

/// Remembers which (channel, band) were flagged in the last passages.
///
/// Memory: one bit-deque of length ≤ `window_passages` per (channel, band) seen.
#[derive(Clone, Debug)]
pub struct PersistenceTracker {
    cfg: PersistenceConfig,
    history: BTreeMap<(String, i32), (String, VecDeque<bool>)>,
}

impl PersistenceTracker {
    /// New tracker (validates the rule).
    pub fn new(cfg: PersistenceConfig) -> Result<Self, SpectraError> {
        DeviationConfig {
            persistence: cfg.clone(),
            ..Default::default()
        }
        .validate()?;
        Ok(PersistenceTracker {
            cfg,
            history: BTreeMap::new(),
        })
    }

    /// Record `report` as the newest passage. Bands of earlier passages absent
    /// from (or not flagged in) this one count as not flagged. A band flagged now and in at
    /// least `min_flagged` of the remembered passages persists: it is listed in
    /// `report.persistent`, and its severity, its channel's and the passage's are raised to
    /// `Error`. Returns the persistent bands too.
    pub fn update(&mut self, report: &mut PassageReport) -> Vec<PersistentDeviation> {
        let m = self.cfg.window_passages;
        let mut flagged_now = BTreeMap::new();
        for c in &report.channels {
            for d in &c.bands {
                flagged_now.insert(
                    (c.channel.clone(), d.band.index),
                    (d.band.label.clone(), is_flagged(d.flag)),
                );
            }
        }
        for (key, (label, _)) in flagged_now.iter().filter(|(_, (_, f))| *f) {
            self.history
                .entry(key.clone())
                .or_insert_with(|| (label.clone(), VecDeque::with_capacity(m)));
        }
        let mut persistent = Vec::new();
        self.history.retain(|key, (label, h)| {
            let f = flagged_now.get(key).is_some_and(|(_, f)| *f);
            if h.len() == m {
                h.pop_front();
            }
            h.push_back(f);
            let count = h.iter().filter(|&&b| b).count();
            if f && count >= self.cfg.min_flagged {
                persistent.push(PersistentDeviation {
                    channel: key.0.clone(),
                    band_index: key.1,
                    label: label.clone(),
                    flagged_in: count,
                    window: h.len(),
                });
            }
            // Forget keys with no flag left in the window.
            count > 0
        });
        for p in &persistent {
            if let Some(c) = report.channels.iter_mut().find(|c| c.channel == p.channel) {
                c.severity = Severity::Error;
                if let Some(b) = c.bands.iter_mut().find(|b| b.band.index == p.band_index) {
                    b.severity = Severity::Error;
                }
            }
        }
        if !persistent.is_empty() {
            report.severity = Severity::Error;
        }
        report.persistent = persistent.clone();
        persistent
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectra::bands::{BandKind, bands_between};
    use crate::spectra::welch::BandEstimate;

    fn spectrum(psd: f64, edof: f64) -> BandSpectrum {
        let bands = bands_between(BandKind::ThirdOctave, 0.5, 3000.0)
            .into_iter()
            .map(|band| BandEstimate {
                mean_square: psd * band.width_hz(),
                psd,
                n_full_bins: if band.center_hz > 20.0 { 10 } else { 1 },
                bin_weight_sum: 10.0,
                edof,
                resolved: band.center_hz > 20.0,
                band,
            })
            .collect();
        BandSpectrum {
            kind: BandKind::ThirdOctave,
            bands,
        }
    }

    fn flat_prediction(s: &BandSpectrum, psd: f64) -> Vec<Option<f64>> {
        s.bands
            .iter()
            .map(|b| Some(psd * b.band.width_hz()))
            .collect()
    }

    #[test]
    fn bounds_follow_the_chi_square_rule() {
        let s = spectrum(1.0, 50.0);
        let cfg = DeviationConfig::default();
        let r = evaluate_channel("z", &s, &flat_prediction(&s, 1.0), 6400.0, &cfg).unwrap();
        let d = r
            .bands
            .iter()
            .find(|d| d.flag == DeviationFlag::Consistent)
            .unwrap();
        // ν = 50, 99 %: χ²_{0.005} = 27.991, χ²_{0.995} = 79.490 (tables, 3 decimals).
        let lo = -3.0 + 10.0 * (27.991f64 / 50.0).log10();
        let hi = 3.0 + 10.0 * (79.490f64 / 50.0).log10();
        assert!((d.lower_db.unwrap() - lo).abs() < 1e-3);
        assert!((d.upper_db.unwrap() - hi).abs() < 1e-3);
        assert_eq!(d.ratio_db, Some(0.0));
        assert_eq!(r.n_flagged, 0);
        assert_eq!(r.severity, Severity::Ok);
    }

    #[test]
    fn exclusion_unresolved_and_severity() {
        let s = spectrum(1.0, 50.0);
        let cfg = DeviationConfig {
            sensor_resonance_hz: Some(3000.0),
            ..Default::default()
        };
        // Usable up to min(0.8·3200, 1000) = 1000 Hz.
        assert_eq!(cfg.usable_max_hz(6400.0), 1000.0);
        let mut pred = flat_prediction(&s, 1.0);
        // 100 Hz band: predicted 6 dB too high → measured ratio −6 dB: just below −3 − 1.5.
        let i100 = s.bands.iter().position(|b| b.band.label == "100").unwrap();
        pred[i100] = pred[i100].map(|p| p * 10f64.powf(0.6));
        // 200 Hz band: predicted 20 dB too low → High, Error.
        let i200 = s.bands.iter().position(|b| b.band.label == "200").unwrap();
        pred[i200] = pred[i200].map(|p| p * 0.01);
        // 400 Hz band: no prediction.
        let i400 = s.bands.iter().position(|b| b.band.label == "400").unwrap();
        pred[i400] = None;
        let r = evaluate_channel("z", &s, &pred, 6400.0, &cfg).unwrap();
        let by_label = |l: &str| r.bands.iter().find(|d| d.band.label == l).unwrap();
        assert_eq!(by_label("100").flag, DeviationFlag::Low);
        assert_eq!(by_label("100").severity, Severity::Warn);
        assert_eq!(by_label("200").flag, DeviationFlag::High);
        assert_eq!(by_label("200").severity, Severity::Error);
        assert!((by_label("200").ratio_db.unwrap() - 20.0).abs() < 1e-9);
        assert_eq!(
            by_label("400").excluded_reason,
            Some(ExclusionReason::NoPrediction)
        );
        assert_eq!(
            by_label("1.25k").excluded_reason,
            Some(ExclusionReason::AboveUsableBand)
        );
        assert_eq!(
            by_label("0.8").excluded_reason,
            Some(ExclusionReason::BelowFloor)
        );
        assert_eq!(by_label("10").flag, DeviationFlag::Unresolved);
        assert_eq!(r.n_flagged, 2);
        assert_eq!(r.severity, Severity::Error);
        let p = evaluate_passage(vec![r], &DeviationConfig { top_n: 1, ..cfg });
        assert_eq!(p.top.len(), 1);
        assert_eq!(p.top[0].label, "200");
        assert_eq!(p.severity, Severity::Error);
    }

    #[test]
    fn bonferroni_widens_bounds() {
        let s = spectrum(1.0, 50.0);
        let pred = flat_prediction(&s, 1.0);
        let plain = evaluate_channel("z", &s, &pred, 6400.0, &DeviationConfig::default()).unwrap();
        let bonf = evaluate_channel(
            "z",
            &s,
            &pred,
            6400.0,
            &DeviationConfig {
                bonferroni: true,
                ..Default::default()
            },
        )
        .unwrap();
        let i = plain
            .bands
            .iter()
            .position(|d| d.flag == DeviationFlag::Consistent)
            .unwrap();
        assert!(bonf.bands[i].upper_db.unwrap() > plain.bands[i].upper_db.unwrap());
        assert!(bonf.bands[i].lower_db.unwrap() < plain.bands[i].lower_db.unwrap());
    }

    #[test]
    fn persistence_escalates_three_of_five() {
        let s = spectrum(1.0, 50.0);
        let cfg = DeviationConfig::default();
        let good = flat_prediction(&s, 1.0);
        let bad = flat_prediction(&s, 0.1); // +10 dB everywhere tested
        let mut t = PersistenceTracker::new(cfg.persistence.clone()).unwrap();
        let mut run = |pred: &Vec<Option<f64>>| {
            let c = evaluate_channel("z", &s, pred, 6400.0, &cfg).unwrap();
            let mut p = evaluate_passage(vec![c], &cfg);
            t.update(&mut p);
            p
        };
        assert!(run(&bad).persistent.is_empty()); // 1 of 1
        assert!(run(&good).persistent.is_empty()); // 1 of 2
        assert!(run(&bad).persistent.is_empty()); // 2 of 3
        let p = run(&bad); // 3 of 4 → escalate
        assert!(!p.persistent.is_empty());
        assert!(
            p.persistent
                .iter()
                .all(|d| d.flagged_in == 3 && d.window == 4)
        );
        assert_eq!(p.severity, Severity::Error);
        // The escalation reaches the channel and every persistent band.
        assert_eq!(p.channels[0].severity, Severity::Error);
        for d in &p.persistent {
            let b = p.channels[0]
                .bands
                .iter()
                .find(|b| b.band.index == d.band_index)
                .unwrap();
            assert_eq!(b.severity, Severity::Error);
        }
        // A healthy passage is judged on its own (window [b g b b g]: 3 flagged, not now)…
        let h = run(&good);
        assert!(h.persistent.is_empty());
        assert_eq!(h.severity, Severity::Ok);
        // …and the history still counts: flagged again, [g b b g b] → 3 of 5, escalated.
        assert!(!run(&bad).persistent.is_empty());
        // Three healthy passages, then a flag: [b g g g b] → 2 of 5, not persistent.
        run(&good);
        run(&good);
        run(&good);
        assert!(run(&bad).persistent.is_empty());
    }

    #[test]
    fn config_validation_and_mismatch() {
        assert!(DeviationConfig::default().validate().is_ok());
        let e = DeviationConfig {
            confidence: 1.0,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("confidence"));
        let e = DeviationConfig {
            persistence: PersistenceConfig {
                window_passages: 2,
                min_flagged: 3,
            },
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("min_flagged"));
        let s = spectrum(1.0, 50.0);
        let e = evaluate_channel("z", &s, &[], 6400.0, &DeviationConfig::default()).unwrap_err();
        assert!(matches!(e, SpectraError::LengthMismatch { .. }));
        let e = evaluate_channel(
            "z",
            &s,
            &flat_prediction(&s, 1.0),
            f64::NAN,
            &DeviationConfig::default(),
        )
        .unwrap_err();
        assert!(matches!(e, SpectraError::InvalidSampleRate { .. }));
    }

    #[test]
    fn config_serde_rejects_unknown_fields() {
        let cfg: DeviationConfig =
            serde_json::from_str(r#"{"confidence": 0.95, "persistence": {"min_flagged": 2}}"#)
                .unwrap();
        assert_eq!(cfg.confidence, 0.95);
        assert_eq!(cfg.persistence.min_flagged, 2);
        assert_eq!(cfg.persistence.window_passages, 5);
        assert!(serde_json::from_str::<DeviationConfig>(r#"{"confidance": 0.95}"#).is_err());
    }
}
