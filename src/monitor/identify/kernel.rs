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

use num_complex::Complex64 as C64;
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

/// The complex Welch kernel, for the covariance of Welch bins of a non-flat spectrum.
///
/// With `W(f) = Σ_n w[n] e^{−2πi f n/f_s}` and the two-sided spectral representation of a
/// stationary Gaussian record, the windowed DFTs of two segments `Δ` samples apart have
/// `Γ(k, l, Δ) = E[X_k X_l*]/E-norm = Σ_j S(f_j) a*(f_j − f_k) a(f_j − f_l) e^{2πi f_j Δ/f_s}`
/// (sum on the fine grid of step `δ`, `a = W/‖W‖` so that `Γ(k, k, 0)` is the expected bin),
/// and for circular complex Gaussian bins `Cov(P_k, P_l) = |Γ(k, l, Δ)|²` (the non-conjugate
/// term `|E[X_k X_l]|²` is negligible away from 0 Hz and Nyquist). Averaged over the segments
/// of the Welch estimate: `Cov(Ŝ_k, Ŝ_l) = Σ_m c_m |Γ(k, l, mD)|²`, `c_m = Σ_runs (K_r −
/// |m|)₊ / (Σ K_r)²`, `D` the hop. For a flat spectrum this is the window's overlap
/// correlation (the Welch EDOF) and the Hann bin correlations 4/9, 1/36; a spectrum with
/// lag content (the inter-wheel ripple: lags `t_j − t_i` up to the train's wheel span)
/// correlates bins further apart and segments more than one hop apart.
///
/// The fine-grid sum is exact (Poisson summation) when `1/δ` exceeds the lag support of the
/// integrand, `T + τ_max + |Δ|/f_s` (`T` the segment, `τ_max` the spectrum's largest lag);
/// with `|Δ| ≤ T + τ_max` that is `oversample ≥ 2(1 + τ_max/T)` ([`covariance_oversample_for`]).
/// The kernel is truncated at `± half_width_bins` (bins further apart than twice that have
/// zero computed covariance) and renormalised; `captured_fraction` states what is dropped.
#[derive(Clone, Debug, PartialEq)]
pub struct CovarianceKernel {
    /// Bin width Δf = f_s/N (Hz).
    pub bin_width_hz: f64,
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Segment length N (samples).
    pub segment_len: usize,
    /// Fine-grid points per bin.
    pub oversample: usize,
    /// Kernel half-width in bins.
    pub half_width_bins: usize,
    /// `a(t) = W((t − half_width·oversample)·δ)/‖W‖`, `Σ|a|² = 1`.
    amp: Vec<C64>,
    /// `Σ|W|²δ/(f_s Σw²)` before renormalisation.
    pub captured_fraction: f64,
}

/// Smallest fine-grid oversampling for [`CovarianceKernel`] at the largest wheel-to-wheel lag
/// `tau_max_s` and segment `segment_s` (at least 2).
pub fn covariance_oversample_for(tau_max_s: f64, segment_s: f64) -> usize {
    let ov = (2.0 * (1.0 + tau_max_s / segment_s)).floor() as usize + 1;
    ov.clamp(2, 64)
}

/// The per-passage tables of [`CovarianceKernel::pair_taps`]: `b_{d,m}(t) = a*(t) a(t − d·ov)
/// e^{2πi (t − hw·ov) δ m D/f_s}` for bin distances `d = 0..=max_d` and segment shifts
/// `m = −max_shift..=max_shift`, with the segment-pair weights `c_m`.
#[derive(Clone, Debug)]
pub struct PairTaps {
    oversample: usize,
    len: usize,
    max_d: usize,
    max_shift: usize,
    taps: Vec<C64>,
    weights: Vec<f64>,
}

impl CovarianceKernel {
    /// Kernel of `window` at `sample_rate_hz`.
    pub fn new(
        window: &[f64],
        sample_rate_hz: f64,
        oversample: usize,
        half_width_bins: usize,
    ) -> Result<CovarianceKernel, IdentifyError> {
        let k = WelchKernel::new(window, sample_rate_hz, oversample, half_width_bins)?;
        let n = window.len();
        let delta = k.bin_width_hz / oversample as f64;
        let m = (half_width_bins * oversample) as isize;
        let raw: Vec<C64> = (-m..=m)
            .map(|i| {
                let f = i as f64 * delta;
                let mut z = C64::new(0.0, 0.0);
                for (j, w) in window.iter().enumerate() {
                    z += C64::from_polar(*w, -2.0 * PI * f * j as f64 / sample_rate_hz);
                }
                z
            })
            .collect();
        let norm = raw.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        Ok(CovarianceKernel {
            bin_width_hz: k.bin_width_hz,
            sample_rate_hz,
            segment_len: n,
            oversample,
            half_width_bins,
            amp: raw.iter().map(|z| z / norm).collect(),
            captured_fraction: k.captured_fraction,
        })
    }

    /// Fine-grid points needed for `n_bins` bins (layout as [`WelchKernel::smooth`]).
    pub fn fine_len(&self, n_bins: usize) -> usize {
        (n_bins.saturating_sub(1) + 2 * self.half_width_bins) * self.oversample + 1
    }

    /// Largest bin distance with a non-zero computed covariance.
    pub fn max_bin_distance(&self) -> usize {
        2 * self.half_width_bins
    }

    /// Tables for segments `hop_len` apart in runs `segments_per_run`, shifts up to
    /// `max_shift` hops (fewer if no run is that long).
    pub fn pair_taps(
        &self,
        hop_len: usize,
        segments_per_run: &[usize],
        max_shift: usize,
    ) -> PairTaps {
        let ov = self.oversample;
        let len = self.amp.len();
        let max_d = self.max_bin_distance();
        let longest = segments_per_run.iter().copied().max().unwrap_or(1).max(1);
        let max_shift = if hop_len == 0 {
            0
        } else {
            max_shift.min(longest - 1)
        };
        let total: usize = segments_per_run.iter().sum::<usize>().max(1);
        let weights: Vec<f64> = (0..=max_shift)
            .map(|m| {
                segments_per_run
                    .iter()
                    .map(|&k| k.saturating_sub(m) as f64)
                    .sum::<f64>()
                    / (total * total) as f64
            })
            .collect();
        let delta = self.bin_width_hz / ov as f64;
        let centre = (self.half_width_bins * ov) as f64;
        let mut taps = Vec::with_capacity((max_d + 1) * (2 * max_shift + 1) * len);
        for d in 0..=max_d {
            for m in -(max_shift as i64)..=(max_shift as i64) {
                let shift_s = (m * hop_len as i64) as f64 / self.sample_rate_hz;
                for t in 0..len {
                    if t < d * ov {
                        taps.push(C64::new(0.0, 0.0));
                        continue;
                    }
                    let ph = 2.0 * PI * (t as f64 - centre) * delta * shift_s;
                    taps.push(self.amp[t].conj() * self.amp[t - d * ov] * C64::from_polar(1.0, ph));
                }
            }
        }
        PairTaps {
            oversample: ov,
            len,
            max_d,
            max_shift,
            taps,
            weights,
        }
    }
}

impl PairTaps {
    /// Largest bin distance with a non-zero covariance.
    pub fn max_bin_distance(&self) -> usize {
        self.max_d
    }

    /// `Cov(Ŝ_b, Ŝ_{b+d})` of the Welch estimate for a spectrum sampled on the fine grid
    /// (`fine` laid out as for [`WelchKernel::smooth`], bin `b` relative to its first bin);
    /// 0 for `d` beyond [`max_bin_distance`](Self::max_bin_distance).
    pub fn covariance(&self, fine: &[f64], b: usize, d: usize) -> f64 {
        if d > self.max_d {
            return 0.0;
        }
        let s = &fine[b * self.oversample..b * self.oversample + self.len];
        let n_m = 2 * self.max_shift + 1;
        let mut total = 0.0;
        for (mi, m) in (-(self.max_shift as i64)..=(self.max_shift as i64)).enumerate() {
            let taps = &self.taps[(d * n_m + mi) * self.len..(d * n_m + mi + 1) * self.len];
            let (mut re, mut im) = (0.0, 0.0);
            for (x, t) in s[d * self.oversample..]
                .iter()
                .zip(&taps[d * self.oversample..])
            {
                re += x * t.re;
                im += x * t.im;
            }
            total += self.weights[m.unsigned_abs() as usize] * (re * re + im * im);
        }
        total
    }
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

    /// Limit case with closed forms independent of the fine-grid sums: for a flat spectrum the
    /// covariance kernel gives `Var(Ŝ) = S²·2/ν` with ν the Welch EDOF of the runs
    /// (`spectra::edof::welch_edof`, Hann 50 %: `36K²/(19K − 1)`) and the bin correlations
    /// of [`bin_power_correlation`] (one segment: 4/9, 1/36, 0). Tolerance 2e-3 relative on
    /// the variance and 1e-4 absolute on the correlations: the truncation at ±4 bins drops
    /// < 1e-4 of |W|² but also the far sidelobe products that make up the tiny (≈ 1e-3)
    /// correlations at 3 bins (measured error 4e-5); the fine-grid sum of the shifted
    /// products is otherwise exact (Poisson) at this oversampling.
    #[test]
    fn covariance_kernel_flat_spectrum_closed_forms() {
        let n = 256;
        let w = WindowKind::Hann.samples(n);
        let k = CovarianceKernel::new(&w, 1000.0, 5, 4).unwrap();
        let fine = vec![2.0; k.fine_len(20)];
        for runs in [vec![1usize], vec![7], vec![4, 3]] {
            let taps = k.pair_taps(n / 2, &runs, 3);
            let rho = crate::spectra::edof::overlap_correlation(&w, n / 2);
            let nu = crate::spectra::edof::welch_edof(&rho, &runs);
            let v = taps.covariance(&fine, 5, 0);
            assert!(
                (v / (4.0 * 2.0 / nu) - 1.0).abs() < 2e-3,
                "{runs:?}: {v} {nu}"
            );
            for d in 1..=3 {
                let c = taps.covariance(&fine, 5, d) / v;
                let expect = bin_power_correlation(&w, n / 2, &runs, d);
                assert!((c - expect).abs() < 1e-4, "{runs:?} d {d}: {c} {expect}");
            }
        }
        let one = k.pair_taps(n / 2, &[1], 3);
        assert!(
            (one.covariance(&fine, 5, 1) / one.covariance(&fine, 5, 0) - 4.0 / 9.0).abs() < 1e-3
        );
        assert!(
            (one.covariance(&fine, 5, 2) / one.covariance(&fine, 5, 0) - 1.0 / 36.0).abs() < 1e-3
        );
        assert_eq!(one.covariance(&fine, 5, 9), 0.0);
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
