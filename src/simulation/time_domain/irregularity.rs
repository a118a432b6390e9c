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
}
