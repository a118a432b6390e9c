//! Welch PSD estimate (docs/model.md, "Welch estimate"), with exactly the scaling of
//! `scipy.signal.welch(x, fs, window, nperseg, noverlap, detrend, scaling="density")`.
//!
//! Per segment of `N` samples: detrend, multiply by the window `w`, DFT `X_k`,
//! `P_k = c_k |X_k|² / (f_s Σ w²)` with `c_k = 2` for `0 < k < N/2` and `c_k = 1`
//! for `k = 0` and (even `N`) `k = N/2`; the estimate is the mean of `P_k` over
//! segments. The result is one-sided: `Σ_k Ŝ_k Δf ≈` mean square of `x`
//! (Parseval), in (sample unit)²/Hz, e.g. (m/s²)²/Hz for acceleration.
//!
//! Two real segments are transformed with one complex FFT (`x_a + i x_b`):
//! `|A_k|² + |B_k|² = (|Z_k|² + |Z_{N−k}|²)/2`, so only sums of periodograms are
//! kept (bounded memory, half the FFT work).

use std::sync::Arc;

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};

use super::bands::{Band, BandKind, bands_between};
use super::confidence::{ConfidenceFactors, confidence_factors};
use super::edof::{BandEdofModel, overlap_correlation, welch_edof};
use super::error::SpectraError;
use super::quality::{QualityConfig, QualityReport, first_non_finite};
use super::stream::{Gap, WelchStream};
use super::window::WindowKind;

/// Trend removed from each segment before windowing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Detrend {
    /// Keep the segment as is.
    None,
    /// Subtract the segment mean (scipy's default `detrend="constant"`).
    #[default]
    Mean,
    /// Subtract the least-squares straight line (`detrend="linear"`).
    Linear,
}

/// Welch parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WelchConfig {
    /// Segment length `N` (samples), ≥ 2. Default 4096 (Δf = 3.125 Hz at
    /// 12.8 kHz; one-third-octave bands are resolved from ≈ 31.5 Hz up).
    pub segment_len: usize,
    /// Overlap as a fraction of `N` in `[0, 1)`; overlap samples =
    /// `floor(overlap_fraction · N)` (0.5 reproduces scipy's `N // 2`). Default 0.5.
    pub overlap_fraction: f64,
    /// Window. Default Hann (periodic).
    pub window: WindowKind,
    /// Detrending. Default mean removal.
    pub detrend: Detrend,
}

impl Default for WelchConfig {
    fn default() -> Self {
        WelchConfig {
            segment_len: 4096,
            overlap_fraction: 0.5,
            window: WindowKind::Hann,
            detrend: Detrend::Mean,
        }
    }
}

impl WelchConfig {
    /// Overlap in samples, `floor(overlap_fraction · N)`.
    pub fn overlap_len(&self) -> usize {
        (self.overlap_fraction * self.segment_len as f64).floor() as usize
    }

    /// Hop between segment starts, `N − overlap_len` (samples).
    pub fn hop_len(&self) -> usize {
        self.segment_len.saturating_sub(self.overlap_len())
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<(), SpectraError> {
        if self.segment_len < 2 {
            return Err(SpectraError::InvalidConfig {
                field: "segment_len",
                value: self.segment_len.to_string(),
                allowed: "≥ 2 samples",
            });
        }
        if !(self.overlap_fraction >= 0.0 && self.overlap_fraction < 1.0) || self.hop_len() == 0 {
            return Err(SpectraError::InvalidConfig {
                field: "overlap_fraction",
                value: self.overlap_fraction.to_string(),
                allowed: "[0, 1) with at least one sample of hop",
            });
        }
        Ok(())
    }
}

pub(crate) fn check_sample_rate(sample_rate_hz: f64) -> Result<(), SpectraError> {
    if sample_rate_hz.is_finite() && sample_rate_hz > 0.0 {
        Ok(())
    } else {
        Err(SpectraError::InvalidSampleRate {
            value: sample_rate_hz,
        })
    }
}

/// Sum with 8 independent accumulators (lets the compiler vectorise; the
/// rounding differs from a sequential sum only at the 1e-16 level).
fn sum_lanes(x: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let chunks = x.chunks_exact(8);
    let tail: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for (l, v) in lanes.iter_mut().zip(c) {
            *l += v;
        }
    }
    lanes.iter().sum::<f64>() + tail
}

/// Windows kept per thread (the FFT planner caches its plans itself).
const WINDOW_CACHE_LEN: usize = 8;

type WindowCache = Vec<((WindowKind, usize), Arc<[f64]>)>;

thread_local! {
    static PLAN_CACHE: std::cell::RefCell<(FftPlanner<f64>, WindowCache)> =
        std::cell::RefCell::new((FftPlanner::new(), Vec::new()));
}

/// FFT plan and window of length `n`, reused across estimators on this thread
/// (planning and evaluating `n` cosines would otherwise dominate short records).
fn cached_plan_and_window(kind: WindowKind, n: usize) -> (Arc<dyn Fft<f64>>, Arc<[f64]>) {
    PLAN_CACHE.with(|cache| {
        let mut cache = cache.borrow_mut();
        let (planner, windows) = &mut *cache;
        let fft = planner.plan_fft_forward(n);
        let window = match windows.iter().find(|(key, _)| *key == (kind, n)) {
            Some((_, w)) => Arc::clone(w),
            None => {
                let w: Arc<[f64]> = kind.samples(n).into();
                if windows.len() == WINDOW_CACHE_LEN {
                    windows.remove(0);
                }
                windows.push(((kind, n), Arc::clone(&w)));
                w
            }
        };
        (fft, window)
    })
}

/// Windowed-FFT engine accumulating periodogram sums (internal).
pub(crate) struct SegmentAccumulator {
    n: usize,
    window: Arc<[f64]>,
    detrend: Detrend,
    /// Σ (n − n̄)² for linear detrending.
    lin_denominator: f64,
    fft: Arc<dyn Fft<f64>>,
    buf: Vec<Complex64>,
    scratch: Vec<Complex64>,
    /// `buf` holds one windowed segment in its real part, awaiting a partner.
    pending: bool,
    /// Σ over segments of |X_k|², k = 0..=N/2.
    acc: Vec<f64>,
    n_segments: usize,
}

impl Clone for SegmentAccumulator {
    fn clone(&self) -> Self {
        SegmentAccumulator {
            n: self.n,
            window: Arc::clone(&self.window),
            detrend: self.detrend,
            lin_denominator: self.lin_denominator,
            fft: Arc::clone(&self.fft),
            buf: self.buf.clone(),
            scratch: self.scratch.clone(),
            pending: self.pending,
            acc: self.acc.clone(),
            n_segments: self.n_segments,
        }
    }
}

impl SegmentAccumulator {
    /// `cfg` must be valid.
    pub(crate) fn new(cfg: &WelchConfig) -> Self {
        let n = cfg.segment_len;
        let (fft, window) = cached_plan_and_window(cfg.window, n);
        let scratch = vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        let nbar = (n as f64 - 1.0) / 2.0;
        SegmentAccumulator {
            n,
            window,
            detrend: cfg.detrend,
            lin_denominator: (0..n).map(|i| (i as f64 - nbar).powi(2)).sum(),
            fft,
            buf: vec![Complex64::new(0.0, 0.0); n],
            scratch,
            pending: false,
            acc: vec![0.0; n / 2 + 1],
            n_segments: 0,
        }
    }

    pub(crate) fn window(&self) -> &[f64] {
        &self.window
    }

    pub(crate) fn n_segments(&self) -> usize {
        self.n_segments
    }

    /// Add one segment of exactly `N` samples.
    pub(crate) fn add_segment(&mut self, seg: &[f64]) {
        debug_assert_eq!(seg.len(), self.n);
        let n = self.n as f64;
        let window = &self.window[..];
        let pending = self.pending;
        // Write the windowed value into the real part (first of a pair) or the
        // imaginary part (second of a pair) of the FFT buffer.
        let mut put = |i: usize, v: f64| {
            let z = &mut self.buf[i];
            if pending {
                z.im = v * window[i];
            } else {
                *z = Complex64::new(v * window[i], 0.0);
            }
        };
        match self.detrend {
            Detrend::None => seg.iter().enumerate().for_each(|(i, &v)| put(i, v)),
            Detrend::Mean => {
                let mean = sum_lanes(seg) / n;
                seg.iter().enumerate().for_each(|(i, &v)| put(i, v - mean));
            }
            Detrend::Linear => {
                let nbar = (n - 1.0) / 2.0;
                let mean = sum_lanes(seg) / n;
                let sxy: f64 = seg
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| (i as f64 - nbar) * v)
                    .sum();
                let slope = if self.lin_denominator > 0.0 {
                    sxy / self.lin_denominator
                } else {
                    0.0
                };
                seg.iter()
                    .enumerate()
                    .for_each(|(i, &v)| put(i, v - mean - slope * (i as f64 - nbar)));
            }
        }
        if pending {
            self.transform_and_accumulate();
        }
        self.pending = !pending;
        self.n_segments += 1;
    }

    fn transform_and_accumulate(&mut self) {
        self.fft
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        let n = self.n;
        let buf = &self.buf;
        self.acc[0] += buf[0].norm_sqr();
        for (k, a) in self.acc.iter_mut().enumerate().skip(1) {
            *a += 0.5 * (buf[k].norm_sqr() + buf[n - k].norm_sqr());
        }
    }

    /// One-sided PSD (unit²/Hz) of the segments so far; `None` if no segment.
    /// Does not change the state (a pending half-pair is transformed on a copy).
    pub(crate) fn psd(&self, sample_rate_hz: f64) -> Option<Vec<f64>> {
        if self.n_segments == 0 {
            return None;
        }
        let acc = if self.pending {
            let mut tmp = self.clone();
            tmp.transform_and_accumulate();
            tmp.acc
        } else {
            self.acc.clone()
        };
        let energy: f64 = self.window.iter().map(|w| w * w).sum();
        let scale = 1.0 / (sample_rate_hz * energy * self.n_segments as f64);
        let even = self.n.is_multiple_of(2);
        let last = acc.len() - 1;
        Some(
            acc.iter()
                .enumerate()
                .map(|(k, &a)| {
                    let one_sided = if k == 0 || (even && k == last) {
                        1.0
                    } else {
                        2.0
                    };
                    a * scale * one_sided
                })
                .collect(),
        )
    }
}

/// A Welch PSD estimate with what is needed to judge it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WelchEstimate {
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Parameters used.
    pub config: WelchConfig,
    /// Bin frequencies `k f_s / N`, `k = 0 … ⌊N/2⌋` (Hz).
    pub freq_hz: Vec<f64>,
    /// One-sided PSD per bin, (sample unit)²/Hz — (m/s²)²/Hz for acceleration.
    pub psd: Vec<f64>,
    /// Segments averaged.
    pub n_segments: usize,
    /// Segments contributed by each contiguous run (runs with none omitted).
    pub segments_per_run: Vec<usize>,
    /// EDOF of interior bins (`0 < k < N/2`), window-, overlap- and gap-aware.
    pub edof: f64,
    /// Input quality summary.
    pub quality: QualityReport,
    /// Gaps detected while ingesting (empty for a batch record).
    pub gaps: Vec<Gap>,
}

/// Band value aggregated from Welch bins.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BandEstimate {
    /// The band.
    pub band: Band,
    /// Mean square in the band `P_b = Σ_k Ŝ_k Δf w_k` (unit², e.g. (m/s²)²),
    /// `w_k` = fraction of bin `[f_k − Δf/2, f_k + Δf/2]` inside the band.
    pub mean_square: f64,
    /// Band-averaged PSD `P_b / (f_2 − f_1)` (unit²/Hz).
    pub psd: f64,
    /// Bins lying wholly inside the band.
    pub n_full_bins: usize,
    /// Σ w_k (bins, fractional).
    pub bin_weight_sum: f64,
    /// Exact flat-spectrum band EDOF, floored at the bin EDOF
    /// (see [`BandEdofModel`]).
    pub edof: f64,
    /// `false` when fewer than 2 full bins lie in the band: the value is
    /// dominated by one or two bins and by window leakage; do not judge it.
    pub resolved: bool,
}

impl BandEstimate {
    /// Two-sided interval on the true band mean square at `confidence`.
    pub fn confidence_interval(&self, confidence: f64) -> Result<(f64, f64), SpectraError> {
        let f = confidence_factors(self.edof, confidence)?;
        Ok((f.lower * self.mean_square, f.upper * self.mean_square))
    }
}

/// Band spectrum of one channel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BandSpectrum {
    /// Band family.
    pub kind: BandKind,
    /// Bands in increasing frequency.
    pub bands: Vec<BandEstimate>,
}

impl WelchEstimate {
    /// Bin spacing `f_s / N` (Hz).
    pub fn bin_width_hz(&self) -> f64 {
        self.sample_rate_hz / self.config.segment_len as f64
    }

    /// EDOF of bin `k`: [`WelchEstimate::edof`] for interior bins, half of it for
    /// the real-valued DC and (even `N`) Nyquist bins; 0 beyond the last bin.
    pub fn bin_edof(&self, k: usize) -> f64 {
        let last = self.psd.len().saturating_sub(1);
        if k > last {
            0.0
        } else if k == 0 || (self.config.segment_len.is_multiple_of(2) && k == last) {
            self.edof / 2.0
        } else {
            self.edof
        }
    }

    /// Interval factors for bin `k` at `confidence` (multiply `psd[k]`).
    pub fn bin_confidence_factors(
        &self,
        k: usize,
        confidence: f64,
    ) -> Result<ConfidenceFactors, SpectraError> {
        confidence_factors(self.bin_edof(k), confidence)
    }

    /// `Σ_k Ŝ_k Δf` — mean square of the detrended, windowed data (unit²).
    pub fn mean_square(&self) -> f64 {
        self.psd.iter().sum::<f64>() * self.bin_width_hz()
    }

    /// Aggregate bins into the whole bands of `kind` lying in
    /// `[fmin_hz, min(fmax_hz, f_s/2)]`.
    pub fn band_spectrum(&self, kind: BandKind, fmin_hz: f64, fmax_hz: f64) -> BandSpectrum {
        self.band_spectrum_with_model(kind, fmin_hz, fmax_hz, self.band_edof_model().as_ref())
    }

    /// The band-EDOF model for this estimate's window and hop (`None` only for
    /// a degenerate window). Build it once and pass it to
    /// [`WelchEstimate::band_spectrum_with_model`] when aggregating many
    /// estimates with the same configuration.
    pub fn band_edof_model(&self) -> Option<BandEdofModel> {
        BandEdofModel::new(
            &self.config.window.samples(self.config.segment_len),
            self.config.hop_len(),
        )
    }

    /// As [`WelchEstimate::band_spectrum`], reusing `model` (which must come from
    /// an estimate with the same window, segment length and hop; with `None`
    /// the band EDOF falls back to the bin EDOF).
    pub fn band_spectrum_with_model(
        &self,
        kind: BandKind,
        fmin_hz: f64,
        fmax_hz: f64,
        model: Option<&BandEdofModel>,
    ) -> BandSpectrum {
        let fmax = fmax_hz.min(self.sample_rate_hz / 2.0);
        let bands = bands_between(kind, fmin_hz, fmax)
            .into_iter()
            .map(|band| self.band_estimate(band, model))
            .collect();
        BandSpectrum { kind, bands }
    }

    /// Aggregate bins into an arbitrary band (see [`BandEstimate`]).
    pub fn band_estimate_for(&self, band: Band) -> BandEstimate {
        self.band_estimate(band, self.band_edof_model().as_ref())
    }

    fn band_estimate(&self, band: Band, model: Option<&BandEdofModel>) -> BandEstimate {
        let df = self.bin_width_hz();
        let (first, weights) = bin_weights(&band, df, self.psd.len());
        let mean_square: f64 = weights
            .iter()
            .zip(&self.psd[first..])
            .map(|(w, s)| w * s * df)
            .sum();
        let n_full_bins = weights.iter().filter(|&&w| w >= 1.0).count();
        let bin_weight_sum: f64 = weights.iter().sum();
        let exact = model.map_or(0.0, |m| {
            m.band_edof(first, &weights, &self.segments_per_run)
        });
        BandEstimate {
            psd: mean_square / band.width_hz(),
            band,
            mean_square,
            n_full_bins,
            bin_weight_sum,
            edof: exact.max(self.edof),
            resolved: n_full_bins >= 2,
        }
    }
}

/// Fractions of Welch bins (width `df`, centres `k·df`, `k < n_bins`) inside
/// `band`: returns the first bin index and the weights of consecutive bins.
pub fn bin_weights(band: &Band, df: f64, n_bins: usize) -> (usize, Vec<f64>) {
    if df.is_nan() || df <= 0.0 || n_bins == 0 {
        return (0, Vec::new());
    }
    let first = (((band.lower_hz / df) + 0.5).floor().max(0.0) as usize).min(n_bins);
    let mut weights = Vec::new();
    for k in first..n_bins {
        let lo = (k as f64 - 0.5) * df;
        let hi = (k as f64 + 0.5) * df;
        if lo >= band.upper_hz {
            break;
        }
        let overlap = hi.min(band.upper_hz) - lo.max(band.lower_hz);
        weights.push((overlap / df).clamp(0.0, 1.0));
    }
    (first, weights)
}

/// Welch PSD of a contiguous batch record `samples` taken at `sample_rate_hz`.
///
/// Segments start at `0, hop, 2·hop, …`; trailing samples that do not fill a
/// segment are unused (as in scipy). Rejects non-finite samples, all-zero
/// records and records shorter than one segment; clipping is flagged in
/// [`WelchEstimate::quality`] (or rejected per `quality`).
pub fn welch(
    samples: &[f64],
    sample_rate_hz: f64,
    config: &WelchConfig,
    quality: &QualityConfig,
) -> Result<WelchEstimate, SpectraError> {
    check_sample_rate(sample_rate_hz)?;
    config.validate()?;
    quality.validate()?;
    if let Some(index) = first_non_finite(samples) {
        return Err(SpectraError::NonFiniteSample {
            index,
            value: samples[index],
        });
    }
    if samples.len() < config.segment_len {
        return Err(SpectraError::NotEnoughSamples {
            needed: config.segment_len,
            got: samples.len(),
        });
    }
    let mut stream = WelchStream::new(sample_rate_hz, config.clone(), quality.clone())?;
    stream.push(samples);
    stream.estimate()
}

/// Build the estimate from accumulated state (shared by batch and stream).
pub(crate) fn assemble(
    acc: &SegmentAccumulator,
    sample_rate_hz: f64,
    config: &WelchConfig,
    segments_per_run: Vec<usize>,
    quality: QualityReport,
    gaps: Vec<Gap>,
) -> Option<WelchEstimate> {
    let psd = acc.psd(sample_rate_hz)?;
    let n = config.segment_len;
    let freq_hz = (0..psd.len())
        .map(|k| k as f64 * sample_rate_hz / n as f64)
        .collect();
    let rho = overlap_correlation(acc.window(), config.hop_len());
    Some(WelchEstimate {
        sample_rate_hz,
        config: config.clone(),
        freq_hz,
        psd,
        n_segments: acc.n_segments(),
        edof: welch_edof(&rho, &segments_per_run),
        segments_per_run,
        quality,
        gaps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct O(N²) DFT periodogram, independent of rustfft and of the pairing trick.
    fn naive_welch(
        x: &[f64],
        fs: f64,
        n: usize,
        hop: usize,
        w: &[f64],
        detrend: Detrend,
    ) -> Vec<f64> {
        let mut acc = vec![0.0; n / 2 + 1];
        let mut k_seg = 0;
        let mut start = 0;
        while start + n <= x.len() {
            let seg = &x[start..start + n];
            let mean = seg.iter().sum::<f64>() / n as f64;
            let nbar = (n as f64 - 1.0) / 2.0;
            let slope = seg
                .iter()
                .enumerate()
                .map(|(i, v)| (i as f64 - nbar) * v)
                .sum::<f64>()
                / (0..n).map(|i| (i as f64 - nbar).powi(2)).sum::<f64>();
            let y: Vec<f64> = seg
                .iter()
                .enumerate()
                .map(|(i, &v)| match detrend {
                    Detrend::None => v,
                    Detrend::Mean => v - mean,
                    Detrend::Linear => v - mean - slope * (i as f64 - nbar),
                } * w[i])
                .collect();
            for (k, a) in acc.iter_mut().enumerate() {
                let (mut re, mut im) = (0.0, 0.0);
                for (i, &v) in y.iter().enumerate() {
                    let ph = -std::f64::consts::TAU * (k * i) as f64 / n as f64;
                    re += v * ph.cos();
                    im += v * ph.sin();
                }
                *a += re * re + im * im;
            }
            k_seg += 1;
            start += hop;
        }
        let energy: f64 = w.iter().map(|v| v * v).sum();
        acc.iter()
            .enumerate()
            .map(|(k, a)| {
                let c = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                    1.0
                } else {
                    2.0
                };
                c * a / (fs * energy * k_seg as f64)
            })
            .collect()
    }

    fn test_signal(len: usize) -> Vec<f64> {
        // Deterministic, broadband, with a trend and an offset.
        (0..len)
            .map(|i| {
                let t = i as f64;
                0.3 + 1e-3 * t
                    + (0.37 * t).sin()
                    + 0.5 * (1.91 * t + 0.2).cos()
                    + ((t * t * 0.0137).sin())
            })
            .collect()
    }

    #[test]
    fn matches_naive_dft_for_all_windows_detrends_and_parities() {
        let x = test_signal(300);
        for window in [
            WindowKind::Hann,
            WindowKind::Hamming,
            WindowKind::Blackman,
            WindowKind::Rectangular,
        ] {
            for detrend in [Detrend::None, Detrend::Mean, Detrend::Linear] {
                // Even and odd N, odd number of segments (exercises the unpaired flush).
                for (n, frac) in [(64, 0.5), (63, 0.5), (50, 0.0), (40, 0.75)] {
                    let cfg = WelchConfig {
                        segment_len: n,
                        overlap_fraction: frac,
                        window,
                        detrend,
                    };
                    let est = welch(&x, 100.0, &cfg, &QualityConfig::default()).unwrap();
                    let reference =
                        naive_welch(&x, 100.0, n, cfg.hop_len(), &window.samples(n), detrend);
                    let peak = reference.iter().cloned().fold(0.0, f64::max);
                    for (k, (a, b)) in est.psd.iter().zip(&reference).enumerate() {
                        // Both are double-precision DFTs of O(N) terms: agreement to
                        // 1e-10 of the spectral peak is far above round-off (~1e-14).
                        assert!(
                            (a - b).abs() <= 1e-10 * peak,
                            "{window:?} {detrend:?} N={n} k={k}: {a} vs {b}"
                        );
                    }
                    assert_eq!(est.psd.len(), n / 2 + 1);
                    assert_eq!(est.n_segments, (300 - n) / cfg.hop_len() + 1);
                }
            }
        }
    }

    #[test]
    fn config_validation_messages() {
        let bad = WelchConfig {
            segment_len: 1,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("segment_len")
        );
        for f in [1.0, -0.1, f64::NAN] {
            let bad = WelchConfig {
                overlap_fraction: f,
                ..Default::default()
            };
            assert!(
                bad.validate()
                    .unwrap_err()
                    .to_string()
                    .contains("overlap_fraction")
            );
        }
        let bad = WelchConfig {
            segment_len: 2,
            overlap_fraction: 0.9,
            ..Default::default()
        };
        assert!(bad.validate().is_ok()); // floor(1.8) = 1 overlap, hop 1
        assert_eq!(WelchConfig::default().hop_len(), 2048);
        assert_eq!(
            WelchConfig {
                segment_len: 63,
                ..Default::default()
            }
            .overlap_len(),
            31
        );
    }

    #[test]
    fn bin_weights_split_bins_at_edges() {
        let band = Band {
            index: 0,
            center_hz: 0.0,
            lower_hz: 10.25,
            upper_hz: 13.5,
            label: String::new(),
        };
        let (first, w) = bin_weights(&band, 1.0, 100);
        // Bins 10 [9.5,10.5]: 0.25; 11, 12: 1; 13 [12.5,13.5]: 1.
        assert_eq!(first, 10);
        assert_eq!(w, vec![0.25, 1.0, 1.0, 1.0]);
        let total: f64 = w.iter().sum();
        assert!((total - (13.5 - 10.25)).abs() < 1e-12);
        // Beyond the last bin: truncated, no panic.
        let (first, w) = bin_weights(&band, 1.0, 12);
        assert_eq!((first, w.len()), (10, 2));
        assert_eq!(bin_weights(&band, 1.0, 5), (5, vec![]));
        assert_eq!(bin_weights(&band, 0.0, 5), (0, vec![]));
    }
}
