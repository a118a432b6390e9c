//! One random spatial realisation of the vertical irregularity, shared by every wheel.
//!
//! Gaussian FFT synthesis on a uniform grid: r(x_m) = Σ_k [A_k cos(2πn_k x_m) +
//! B_k sin(2πn_k x_m)] with n_k = k/L (L = grid period) and independent A_k, B_k ~
//! N(0, S(n_k)·Δn), S the one-sided spatial PSD in m²/(1/m) — the convention of
//! `Irregularity::temporal_psd` (S_r(f) = S(f/v)/v), so E[r²] = Σ_k S(n_k) Δn. The band is
//! n ∈ [1/L, 1/λ_min]: wavelengths from λ_min (set from the highest temporal frequency of
//! interest, λ_min = v/f_max) up to the grid period. Between grid points the profile is
//! interpolated linearly; with the grid spacing λ_min/32 this attenuates the PSD by at most
//! sinc⁴(1/32) = −0.028 dB at λ_min (less at longer wavelengths).

use super::error::TimeDomainError;
use crate::model::irregularity::Irregularity;
use num_complex::Complex64;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use rustfft::FftPlanner;

/// Grid points per shortest wavelength.
pub const POINTS_PER_MIN_WAVELENGTH: f64 = 32.0;
/// Largest synthesis grid (points).
pub const MAX_GRID_POINTS: usize = 1 << 25;

/// A sampled realisation (positive = a dip, m).
#[derive(Clone, Debug, PartialEq)]
pub struct IrregularityRealisation {
    /// Position of sample 0 (m).
    pub start_m: f64,
    /// Grid spacing (m).
    pub spacing_m: f64,
    /// r at start + i·spacing (m).
    pub values_m: Vec<f64>,
    /// Synthesised wavelength band (m): (λ_min, grid period).
    pub wavelength_band_m: (f64, f64),
}

impl IrregularityRealisation {
    /// Realisation of `irregularity` covering [x_lo, x_hi] with wavelengths ≥
    /// `min_wavelength_m`, drawn from `seed`.
    pub fn synthesise(
        irregularity: &Irregularity,
        x_lo_m: f64,
        x_hi_m: f64,
        min_wavelength_m: f64,
        seed: u64,
    ) -> Result<Self, TimeDomainError> {
        if !(min_wavelength_m > 0.0 && min_wavelength_m.is_finite()) {
            return Err(TimeDomainError::InvalidParameter {
                name: "irregularity minimum wavelength",
                value: min_wavelength_m,
                reason: "must be positive",
            });
        }
        let dx = min_wavelength_m / POINTS_PER_MIN_WAVELENGTH;
        let needed = ((x_hi_m - x_lo_m) / dx).ceil() + 2.0;
        if needed.is_nan() || needed > MAX_GRID_POINTS as f64 {
            return Err(TimeDomainError::TooLarge {
                what: "irregularity grid points",
                value: needed,
                limit: MAX_GRID_POINTS as f64,
            });
        }
        let n = (needed as usize).next_power_of_two().max(64);
        let period = n as f64 * dx;
        let dn = 1.0 / period;
        let n_max = 1.0 / min_wavelength_m;
        let mut rng = StdRng::seed_from_u64(seed);
        let mut spec = vec![Complex64::new(0.0, 0.0); n];
        for k in 1..n / 2 {
            let nk = k as f64 * dn;
            // Draw for every bin so the realisation does not shift with the band edge.
            let a: f64 = StandardNormal.sample(&mut rng);
            let b: f64 = StandardNormal.sample(&mut rng);
            if nk > n_max * (1.0 + 1e-12) {
                continue;
            }
            // S(n) one-sided per (1/m): temporal_psd at unit speed.
            let s = irregularity.temporal_psd(nk, 1.0);
            let sigma = (s * dn).sqrt();
            let c = Complex64::new(a, -b) * sigma;
            spec[k] = c * 0.5;
            spec[n - k] = c.conj() * 0.5;
        }
        FftPlanner::new().plan_fft_inverse(n).process(&mut spec);
        Ok(IrregularityRealisation {
            start_m: x_lo_m,
            spacing_m: dx,
            values_m: spec.iter().map(|c| c.re).collect(),
            wavelength_band_m: (min_wavelength_m, period),
        })
    }

    /// r(x) by linear interpolation (m); the profile is periodic over the grid.
    #[inline]
    pub fn at(&self, x_m: f64) -> f64 {
        let (i, s) = self.cell(x_m);
        let n = self.values_m.len();
        self.values_m[i] * (1.0 - s) + self.values_m[(i + 1) % n] * s
    }

    /// dr/dx of the interpolant (per m).
    pub fn slope(&self, x_m: f64) -> f64 {
        let (i, _) = self.cell(x_m);
        let n = self.values_m.len();
        (self.values_m[(i + 1) % n] - self.values_m[i]) / self.spacing_m
    }

    fn cell(&self, x_m: f64) -> (usize, f64) {
        let n = self.values_m.len();
        let q = ((x_m - self.start_m) / self.spacing_m).rem_euclid(n as f64);
        let i = (q.floor() as usize).min(n - 1);
        (i, q - i as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::irregularity::{Extrapolate, Spectrum};

    #[test]
    fn variance_matches_the_integrated_spectrum() {
        // Band 1/L … 1/λ_min of AAR 6; the sample variance of a long realisation must match
        // Σ S Δn. Long waves dominate the variance, so few of them are independent: average
        // over 40 seeds and allow 4 standard errors (computed from the seeds).
        let irr = Irregularity {
            spectrum: Spectrum::Aar { grade: 6 },
            extrapolate: Extrapolate::Formula,
            contact_filter: None,
        };
        let (lmin, len) = (0.5, 200.0);
        let mut vars = Vec::new();
        let mut expected = 0.0;
        for seed in 0..40 {
            let r = IrregularityRealisation::synthesise(&irr, 0.0, len, lmin, seed).unwrap();
            let n = r.values_m.len();
            let mean = r.values_m.iter().sum::<f64>() / n as f64;
            vars.push(r.values_m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64);
            let period = r.wavelength_band_m.1;
            expected = (1..n / 2)
                .map(|k| k as f64 / period)
                .filter(|nk| *nk <= 1.0 / lmin)
                .map(|nk| irr.temporal_psd(nk, 1.0) / period)
                .sum();
        }
        let m = vars.iter().sum::<f64>() / vars.len() as f64;
        let sd = (vars.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (vars.len() - 1) as f64)
            .sqrt()
            / (vars.len() as f64).sqrt();
        assert!((m - expected).abs() < 4.0 * sd, "{m} vs {expected} ± {sd}");
        let r = IrregularityRealisation::synthesise(&irr, 0.0, len, lmin, 1).unwrap();
        assert_eq!(r.at(r.start_m + 3.0 * r.spacing_m), r.values_m[3]);
    }

    /// The profile as a wheel sees it: r(v t) sampled at 2048 Hz at 20 m/s, Welch PSD
    /// against `Irregularity::temporal_psd` (one-sided, m²/Hz) in 1/3-octave bands from 10 to
    /// 400 Hz (inside the synthesised band v/L … v/λ_min = 0.04 … 500 Hz; below 10 Hz the
    /// bands hold fewer than two 1 Hz bins and the Hann leakage of the steep spectrum,
    /// −24 dB/octave, biases them). Averaged over 8
    /// seeds of a 200 m profile (10 s each); bound: the 99.9 % χ² interval of the pooled
    /// band EDOF, Bonferroni over the bands, widened by the interpolation attenuation
    /// (≤ 0.028 dB). Evidence: the spectrum formula and the Welch estimator are independent
    /// of the synthesis.
    #[test]
    fn sampled_along_a_wheel_path_it_has_the_temporal_psd() {
        use crate::spectra::{BandKind, QualityConfig, WelchConfig, chi2_quantile, welch};
        let irr = Irregularity {
            spectrum: Spectrum::Aar { grade: 5 },
            extrapolate: Extrapolate::Formula,
            contact_filter: None,
        };
        let (v, fs) = (20.0, 2048.0);
        let cfg = WelchConfig {
            segment_len: 2048,
            ..WelchConfig::default()
        };
        let mut sums: Vec<(f64, f64, f64, f64)> = Vec::new(); // (centre, Σ ms, Σ edof, predicted)
        let seeds = 8;
        for seed in 0..seeds {
            let r = IrregularityRealisation::synthesise(&irr, 0.0, 200.0, v / 500.0, seed).unwrap();
            let x: Vec<f64> = (0..(10.0 * fs) as usize)
                .map(|i| r.at(v * i as f64 / fs))
                .collect();
            let est = welch(&x, fs, &cfg, &QualityConfig::default()).unwrap();
            let bands = est.band_spectrum(BandKind::ThirdOctave, 10.0, 400.0);
            for (k, b) in bands.bands.iter().enumerate() {
                assert!(b.resolved, "{}", b.band.center_hz);
                if seed == 0 {
                    // Predicted band power on the same bins.
                    let (first, w) =
                        crate::spectra::welch::bin_weights(&b.band, fs / 2048.0, est.psd.len());
                    let df = fs / 2048.0;
                    let p: f64 = w
                        .iter()
                        .enumerate()
                        .map(|(i, wi)| wi * irr.temporal_psd((first + i) as f64 * df, v) * df)
                        .sum();
                    sums.push((b.band.center_hz, 0.0, 0.0, p));
                }
                sums[k].1 += b.mean_square;
                sums[k].2 += b.edof;
            }
        }
        let alpha = 1e-3 / sums.len() as f64;
        let margin = 10f64.powf(0.028 / 10.0);
        for (c, ms, nu, p) in sums {
            let ratio = ms / seeds as f64 / p;
            let lo = chi2_quantile(nu, alpha / 2.0).unwrap() / nu / margin;
            let hi = chi2_quantile(nu, 1.0 - alpha / 2.0).unwrap() / nu * margin;
            assert!(
                ratio > lo && ratio < hi,
                "{c} Hz: {ratio} not in [{lo}, {hi}]"
            );
        }
    }
}
