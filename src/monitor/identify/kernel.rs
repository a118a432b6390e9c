//! What a Welch bin measures: the window's spectral kernel (expected bin value of a
//! non-flat spectrum) and the correlation between neighbouring bins, which decides how
//! far apart bins must be to enter the likelihood as independent.
//!
//! A Welch bin at `f_k` estimates `E[Ŝ_k] = ∫ S(f) K(f − f_k) df` with
//! `K(f) = |Σ_n w[n] e^{−2πi f n/f_s}|² / (f_s Σ_n w[n]²)`, `∫K = 1` (Parseval). The
//! model's fine inter-wheel ripple (period `v/Δx` ≈ 1.5 Hz between wheels 1 and 4 at
//! 22 m/s) is narrower than the kernel, so the prediction must be smoothed by `K`, not
//! sampled at `f_k`. The integral is evaluated as a sum over a fine grid of step
//! `δ = Δf / oversample`: the integrand `K·S` is, in the lag domain, the window's
//! autocorrelation (support `|τ| < T`, `T = N/f_s`) convolved with the spectrum's lag
//! content (support `|τ| ≤ τ_max`, the largest wheel-to-wheel time lag; the smooth track
//! and irregularity factors add little), so by Poisson summation the sum is exact when
//! `1/δ > T + τ_max`, i.e. `oversample ≥ 1 + τ_max/T` ([`oversample_for`]). The kernel is
//! truncated at `± half_width_bins` and renormalised to unit sum (white noise is then
//! unbiased); [`WelchKernel::captured_fraction`] states what the truncation drops.

use std::f64::consts::PI;

use super::IdentifyError;

/// The sampled Welch kernel.
#[derive(Clone, Debug, PartialEq)]
pub struct WelchKernel {
    /// Bin width Δf = f_s/N (Hz).
    pub bin_width_hz: f64,
    /// Fine-grid points per bin.
    pub oversample: usize,
    /// Kernel half-width in bins.
    pub half_width_bins: usize,
    /// Weights `K(iδ)·δ / Σ` for `i = −half_width_bins·oversample ..= +…`, summing to 1.
    pub taps: Vec<f64>,
    /// `Σ_i K(iδ)·δ` before renormalisation: the fraction of the kernel's unit integral
    /// inside the truncation.
    pub captured_fraction: f64,
}

/// Smallest oversampling that makes the fine-grid sum exact for a spectrum whose largest
/// wheel-to-wheel time lag is `tau_max_s`, with segments of `segment_s` (at least 2).
pub fn oversample_for(tau_max_s: f64, segment_s: f64) -> usize {
    let ov = (1.0 + tau_max_s / segment_s).floor() as usize + 1;
    ov.clamp(2, 64)
}

impl WelchKernel {
    /// Kernel of `window` at `sample_rate_hz`.
    pub fn new(
        window: &[f64],
        sample_rate_hz: f64,
        oversample: usize,
        half_width_bins: usize,
    ) -> Result<WelchKernel, IdentifyError> {
        let n = window.len();
        let energy: f64 = window.iter().map(|w| w * w).sum();
        if n < 4 || !(energy.is_finite() && energy > 0.0) {
            return Err(IdentifyError::invalid(
                "window",
                format!("{n} samples"),
                "need ≥ 4 finite samples, not all zero",
            ));
        }
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(IdentifyError::invalid(
                "sample_rate_hz",
                sample_rate_hz,
                "must be finite and > 0 (Hz)",
            ));
        }
        if !(1..=64).contains(&oversample) || !(1..=16).contains(&half_width_bins) {
            return Err(IdentifyError::invalid(
                "kernel",
                format!("oversample {oversample}, half width {half_width_bins} bins"),
                "oversample in 1..=64, half width in 1..=16 bins",
            ));
        }
        let df = sample_rate_hz / n as f64;
        let delta = df / oversample as f64;
        let m = (half_width_bins * oversample) as isize;
        let raw: Vec<f64> = (-m..=m)
            .map(|i| {
                let f = i as f64 * delta;
                let (mut re, mut im) = (0.0, 0.0);
                for (k, w) in window.iter().enumerate() {
                    let ph = -2.0 * PI * f * k as f64 / sample_rate_hz;
                    re += w * ph.cos();
                    im += w * ph.sin();
                }
                (re * re + im * im) / (sample_rate_hz * energy) * delta
            })
            .collect();
        let captured: f64 = raw.iter().sum();
        Ok(WelchKernel {
            bin_width_hz: df,
            oversample,
            half_width_bins,
            taps: raw.iter().map(|t| t / captured).collect(),
            captured_fraction: captured,
        })
    }

    /// Expected bin values from a PSD sampled on the fine grid: `fine[j]` at
    /// `(first_bin·oversample − half_width_bins·oversample + j)·δ`; bin `b` of the output is
    /// bin `first_bin + b`. `fine` must hold `(n_bins − 1 + 2·half_width_bins)·oversample + 1`
    /// values.
    pub fn smooth(&self, fine: &[f64], n_bins: usize, out: &mut Vec<f64>) {
        out.clear();
        let ov = self.oversample;
        for b in 0..n_bins {
            let s = &fine[b * ov..b * ov + self.taps.len()];
            out.push(s.iter().zip(&self.taps).map(|(a, t)| a * t).sum());
        }
    }

    /// Fine-grid points needed for `n_bins` bins.
    pub fn fine_len(&self, n_bins: usize) -> usize {
        (n_bins.saturating_sub(1) + 2 * self.half_width_bins) * self.oversample + 1
    }
}

/// Power correlation `Corr(Ŝ_k, Ŝ_{k+d})` of two Welch bins `d` apart for a locally flat
/// spectrum of a Gaussian process, averaged over the segments of `segments_per_run`
/// (hop `hop_len`): `Σ_pairs C_j(d) / Σ_pairs C_j(0)`, `C_j(d) = |Σ_n w[n] w[n−jD]
/// e^{−2πi d n/N}|² / (Σ w²)²` for segments `j` hops apart (for circular complex Gaussian
/// bins, `Cov(|X|², |Y|²) = |E[X Y*]|²`). Hann: `4/9` at `d = 1`, `1/36` at `d = 2` for one
/// segment.
pub fn bin_power_correlation(
    window: &[f64],
    hop_len: usize,
    segments_per_run: &[usize],
    d: usize,
) -> f64 {
    let n = window.len();
    let energy: f64 = window.iter().map(|w| w * w).sum();
    if n == 0 || energy <= 0.0 {
        return 0.0;
    }
    let c = |lag: usize, d: usize| -> f64 {
        if lag >= n {
            return 0.0;
        }
        let (mut re, mut im) = (0.0, 0.0);
        for k in lag..n {
            let a = window[k] * window[k - lag];
            let ph = -2.0 * PI * (d * k) as f64 / n as f64;
            re += a * ph.cos();
            im += a * ph.sin();
        }
        (re * re + im * im) / (energy * energy)
    };
    let k_total: usize = segments_per_run.iter().sum();
    let mut num = k_total as f64 * c(0, d);
    let mut den = k_total as f64 * c(0, 0);
    if hop_len > 0 {
        let mut j = 1;
        while j * hop_len < n {
            let pairs: f64 = segments_per_run
                .iter()
                .map(|&k| 2.0 * k.saturating_sub(j) as f64)
                .sum();
            if pairs > 0.0 {
                num += pairs * c(j * hop_len, d);
                den += pairs * c(j * hop_len, 0);
            }
            j += 1;
        }
    }
    if den > 0.0 { num / den } else { 0.0 }
}

/// Smallest bin step `d ≥ 1` whose power correlation ([`bin_power_correlation`]) is at
/// most `max_correlation` (at most 8).
pub fn decimation_step(
    window: &[f64],
    hop_len: usize,
    segments_per_run: &[usize],
    max_correlation: f64,
) -> usize {
    (1..=8)
        .find(|&d| bin_power_correlation(window, hop_len, segments_per_run, d) <= max_correlation)
        .unwrap_or(8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectra::WindowKind;

    /// Closed form (independent of the sums above): the Hann window's squared spectrum at
    /// integer bin offsets gives power correlations 4/9 (d = 1) and 1/36 (d = 2), 0 beyond,
    /// for one segment; to 1e-9 (periodic Hann is exact on the DFT grid; round-off only).
    #[test]
    fn hann_bin_correlation_closed_form() {
        let w = WindowKind::Hann.samples(256);
        assert!((bin_power_correlation(&w, 128, &[1], 1) - 4.0 / 9.0).abs() < 1e-9);
        assert!((bin_power_correlation(&w, 128, &[1], 2) - 1.0 / 36.0).abs() < 1e-9);
        assert!(bin_power_correlation(&w, 128, &[1], 3).abs() < 1e-9);
        assert_eq!(decimation_step(&w, 128, &[10], 0.05), 2);
    }

    /// The kernel integrates white noise to its level (renormalised to 1 exactly) and the
    /// Hann truncation at ±3 bins keeps > 99.9 % of the unit integral (Hann sidelobes fall
    /// 18 dB/octave from −31 dB). The taps are symmetric (real window) to 1e-12.
    #[test]
    fn kernel_is_normalised_and_captures_the_main_lobe() {
        let w = WindowKind::Hann.samples(512);
        let k = WelchKernel::new(&w, 1000.0, 3, 3).unwrap();
        assert!((k.taps.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(k.captured_fraction > 0.999 && k.captured_fraction <= 1.0 + 1e-9);
        let n = k.taps.len();
        for i in 0..n {
            assert!((k.taps[i] - k.taps[n - 1 - i]).abs() < 1e-12);
        }
        assert!(WelchKernel::new(&[0.0; 8], 1000.0, 2, 3).is_err());
    }
}
