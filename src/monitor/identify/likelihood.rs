//! The likelihood of a measured Welch spectrum under the model, with the passage's
//! irregularity level and the sensor's gain profiled out.
//!
//! **Statistics of a bin.** A Welch bin of a Gaussian record is a weighted sum of
//! correlated exponentials; it is taken as scaled χ² (Gamma) with the estimate's
//! equivalent degrees of freedom ν (overlap correlation between segments included,
//! docs/model.md "Equivalent degrees of freedom"): `Ŝ_k ~ μ_k χ²_ν/ν`,
//! `ℓ = −(ν/2) Σ_k [ln μ_k + Ŝ_k/μ_k]` + const.
//!
//! **Neighbouring bins** of a windowed FFT are correlated (Hann: power correlation 4/9 at
//! one bin, 1/36 at two). The likelihood treats bins as independent, so only every
//! `d`-th bin enters, `d` the smallest step whose power correlation is ≤ 0.05
//! ([`super::kernel::decimation_step`]; `d = 2` for Hann at 50 % overlap), at the price of
//! the information the skipped bins would add (for Hann about a third more; the skipped
//! bins are nearly copies of their neighbours). The correlation that remains (1/36 at two
//! bins for a flat spectrum, ≈ 0.039 with the model's inter-wheel ripple) makes the
//! likelihood over-confident by a few per cent; [`MeasuredBins::sandwich`] computes by how
//! much from the exact bin covariance, and the test divides by it ([`super::glrt`]).
//!
//! **Mean of a bin.** `μ_k = c M_k + N_0`: `M_k` the model's expected Welch bin (kernel
//! smoothed, [`super::grid`]), `N_0` the white sensor noise floor, `c` a per-passage,
//! per-sensor scale that takes the irregularity level (±6 dB between passages) and the
//! sensor gain together — a common scale factor must never look like a track change. It
//! is profiled out: closed form `c = mean(Ŝ_k/M_k)` without noise; with noise, Newton
//! iterations on `ln c` from the noise-subtracted closed form.
//!
//! **Bins used**: inside the grid's band, every `d`-th, and where the calibrated model at
//! the passage speed and nominal level is at least `min_snr · N_0` (the same bins for every
//! hypothesis, so likelihood ratios compare like with like).

use super::IdentifyError;
use super::grid::{SpeedSpectra, TrackGrid};
use super::kernel::{PairTaps, decimation_step};
use crate::spectra::WelchEstimate;

/// One sensor's measured bins prepared for the likelihood.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasuredBins {
    /// Sensor model index in the grid (its offset).
    pub model: usize,
    /// Indices into the grid's fitted bins.
    pub bin: Vec<usize>,
    /// Measured Welch PSD at those bins ((m/s²)²/Hz).
    pub psd: Vec<f64>,
    /// Equivalent degrees of freedom ν of one bin.
    pub edof: f64,
    /// White noise floor N_0 ((m/s²)²/Hz).
    pub noise_floor_psd: f64,
    /// Bin step used (decimation).
    pub step: usize,
    /// Hop between Welch segments (samples).
    pub hop_len: usize,
    /// Segments per contiguous run of the Welch estimate.
    pub segments_per_run: Vec<usize>,
}

/// Largest power correlation allowed between bins entering the likelihood.
pub const MAX_BIN_CORRELATION: f64 = 0.05;

impl MeasuredBins {
    /// Selects the bins of `est` (one sensor, sensor model `model`) for `grid` and the
    /// passage's `spectra` (see the module docs).
    pub fn select(
        grid: &TrackGrid,
        spectra: &SpeedSpectra,
        est: &WelchEstimate,
        model: usize,
        noise_floor_psd: f64,
        min_snr: f64,
    ) -> Result<MeasuredBins, IdentifyError> {
        let spec = grid.spec();
        if est.config.segment_len != spec.segment_len
            || est.config.window != spec.window
            || (est.sample_rate_hz - spec.sample_rate_hz).abs() > 1e-9 * spec.sample_rate_hz
        {
            return Err(IdentifyError::Mismatch(format!(
                "estimate at {} Hz with {}-sample {:?} segments, grid for {} Hz, {} samples, {:?}",
                est.sample_rate_hz,
                est.config.segment_len,
                est.config.window,
                spec.sample_rate_hz,
                spec.segment_len,
                spec.window
            )));
        }
        Self::from_psd(
            grid,
            spectra,
            &est.psd,
            est.edof,
            est.config.hop_len(),
            &est.segments_per_run,
            model,
            noise_floor_psd,
            min_snr,
        )
    }

    /// As [`select`](Self::select) from the parts of a Welch estimate on the grid's bins
    /// (`psd[k]` at `k·Δf`, bin EDOF `edof`, segments `hop_len` apart in runs
    /// `segments_per_run`), e.g. a monitor's passage result.
    #[allow(clippy::too_many_arguments)]
    pub fn from_psd(
        grid: &TrackGrid,
        spectra: &SpeedSpectra,
        measured_psd: &[f64],
        edof: f64,
        hop_len: usize,
        segments_per_run: &[usize],
        model: usize,
        noise_floor_psd: f64,
        min_snr: f64,
    ) -> Result<MeasuredBins, IdentifyError> {
        let spec = grid.spec();
        if model >= grid.n_sensor_models() {
            return Err(IdentifyError::invalid(
                "sensor model",
                model,
                format!("grid has {} sensor models", grid.n_sensor_models()),
            ));
        }
        if !(noise_floor_psd.is_finite() && noise_floor_psd >= 0.0) {
            return Err(IdentifyError::invalid(
                "noise_floor_psd",
                noise_floor_psd,
                "must be finite and ≥ 0",
            ));
        }
        if !(edof.is_finite() && edof >= 1.0) {
            return Err(IdentifyError::NoBins(format!(
                "bin EDOF {edof} (fewer than one segment)"
            )));
        }
        let (first, n) = grid.bins();
        if measured_psd.len() < first + n {
            return Err(IdentifyError::Mismatch(format!(
                "{} bins, the grid needs {}",
                measured_psd.len(),
                first + n
            )));
        }
        let window = spec.window.samples(spec.segment_len);
        let step = decimation_step(&window, hop_len, segments_per_run, MAX_BIN_CORRELATION);
        let nominal = spectra.ln_node(0, spectra.calibrated_node(), model);
        let floor = min_snr * noise_floor_psd;
        let mut bin = Vec::new();
        let mut psd = Vec::new();
        for b in (0..n).step_by(step) {
            let s = measured_psd[first + b];
            if nominal[b].exp() >= floor && s.is_finite() && s >= 0.0 {
                bin.push(b);
                psd.push(s.max(1e-300));
            }
        }
        if bin.len() < 8 {
            return Err(IdentifyError::NoBins(format!(
                "{} bins above {min_snr} × the noise floor in {}–{} Hz",
                bin.len(),
                spec.fmin_hz,
                spec.fmax_hz
            )));
        }
        Ok(MeasuredBins {
            model,
            bin,
            psd,
            edof,
            noise_floor_psd,
            step,
            hop_len,
            segments_per_run: segments_per_run.to_vec(),
        })
    }

    /// Profile log-likelihood and the scale `c` for the model bins `model_psd` (indexed by
    /// fitted bin, as [`SpeedSpectra::model_at`] gives them).
    pub fn profile(&self, model_psd: &[f64]) -> (f64, f64) {
        let n0 = self.noise_floor_psd;
        let half_nu = 0.5 * self.edof;
        let (mut sum_s, mut sum_m) = (0.0, 0.0);
        for (&b, &s) in self.bin.iter().zip(&self.psd) {
            sum_s += s - n0;
            sum_m += model_psd[b];
        }
        if n0 == 0.0 {
            let c = self
                .bin
                .iter()
                .zip(&self.psd)
                .map(|(&b, &s)| s / model_psd[b])
                .sum::<f64>()
                / self.bin.len() as f64;
            return (self.loglik(model_psd, c) * half_nu, c);
        }
        let mut t = (sum_s / sum_m)
            .max(1e-3 * self.psd.iter().sum::<f64>() / sum_m)
            .max(1e-300)
            .ln();
        for _ in 0..30 {
            let c = t.exp();
            let (mut g, mut h) = (0.0, 0.0);
            for (&b, &s) in self.bin.iter().zip(&self.psd) {
                let cm = c * model_psd[b];
                let mu = cm + n0;
                let a = cm / mu;
                let r = s / mu;
                g += a * (1.0 - r);
                h += a * (1.0 - a) * (1.0 - r) + a * a * r;
            }
            let step = if h > 0.0 {
                (g / h).clamp(-2.0, 2.0)
            } else {
                g.signum() * 0.5
            };
            t -= step;
            if step.abs() < 1e-10 {
                break;
            }
        }
        let c = t.exp();
        (self.loglik(model_psd, c) * half_nu, c)
    }

    /// `−Σ [ln μ + Ŝ/μ]` at scale `c` (times ν/2 is ℓ).
    fn loglik(&self, model_psd: &[f64], c: f64) -> f64 {
        let n0 = self.noise_floor_psd;
        -self
            .bin
            .iter()
            .zip(&self.psd)
            .map(|(&b, &s)| {
                let mu = c * model_psd[b] + n0;
                mu.ln() + s / mu
            })
            .sum::<f64>()
    }

    /// The two sides of the sandwich (composite-likelihood) correction for `u = ln K0` at the
    /// calibrated state: `(H̃, J̃)`, `H̃ = (ν/2) Σ g̃_b²` the curvature the independence
    /// likelihood assumes and `J̃ = (ν/2)² Σ_{b,b'} g̃_b g̃_{b'} Cov(Ŝ_b, Ŝ_{b'})/(μ_b μ_{b'})` the
    /// actual variance of its score, with `g_b = (c M_b/μ_b) ∂ln M_b/∂u` projected orthogonal
    /// to the profiled scale's direction `a_b = c M_b/μ_b` (`g̃ = g − a Σga/Σa²`), `μ_b = c M_b +
    /// N_0`. `model_psd` and `dln_du` are indexed by fitted bin; `fine` is the calibrated
    /// model on the covariance kernel's grid (without level and noise: `c·fine + N_0` is used).
    pub fn sandwich(
        &self,
        model_psd: &[f64],
        dln_du: &[f64],
        c: f64,
        fine: &[f64],
        taps: &PairTaps,
    ) -> (f64, f64) {
        let n0 = self.noise_floor_psd;
        let n = self.bin.len();
        let mut mu = Vec::with_capacity(n);
        let mut a = Vec::with_capacity(n);
        let mut g = Vec::with_capacity(n);
        for &b in &self.bin {
            let cm = c * model_psd[b];
            let m = cm + n0;
            mu.push(m);
            a.push(cm / m);
            g.push(cm / m * dln_du[b]);
        }
        let ga: f64 = g.iter().zip(&a).map(|(x, y)| x * y).sum();
        let aa: f64 = a.iter().map(|x| x * x).sum();
        let p = if aa > 0.0 { ga / aa } else { 0.0 };
        let gt: Vec<f64> = g.iter().zip(&a).map(|(x, y)| x - p * y).collect();
        let half_nu = 0.5 * self.edof;
        let h = half_nu * gt.iter().map(|x| x * x).sum::<f64>();
        let spectrum: Vec<f64> = fine.iter().map(|x| c * x + n0).collect();
        let wt: Vec<f64> = gt.iter().zip(&mu).map(|(x, m)| x / m).collect();
        let max_d = taps.max_bin_distance();
        let mut j = 0.0;
        for i in 0..n {
            let bi = self.bin[i];
            j += wt[i] * wt[i] * taps.covariance(&spectrum, bi, 0);
            for k in i + 1..n {
                let d = self.bin[k] - bi;
                if d > max_d {
                    break;
                }
                j += 2.0 * wt[i] * wt[k] * taps.covariance(&spectrum, bi, d);
            }
        }
        (h, half_nu * half_nu * j)
    }

    /// Mean Gamma deviance per bin at scale `c`: `(ν/n) Σ [Ŝ/μ − 1 − ln(Ŝ/μ)]`, ≈ 1 when
    /// the model fits (its expectation is `≈ 1 + 1/(3ν)`).
    pub fn deviance_per_bin(&self, model_psd: &[f64], c: f64) -> f64 {
        let n0 = self.noise_floor_psd;
        let d: f64 = self
            .bin
            .iter()
            .zip(&self.psd)
            .map(|(&b, &s)| {
                let r = s / (c * model_psd[b] + n0);
                r - 1.0 - r.ln()
            })
            .sum();
        self.edof * d / self.bin.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bins(psd: Vec<f64>, n0: f64) -> MeasuredBins {
        MeasuredBins {
            model: 0,
            bin: (0..psd.len()).collect(),
            psd,
            edof: 10.0,
            noise_floor_psd: n0,
            step: 1,
            hop_len: 0,
            segments_per_run: vec![1],
        }
    }

    /// Closed form: without noise the profiled scale is mean(Ŝ/M); with noise the Newton
    /// solution is the stationary point of ℓ(c) — checked against a brute-force scan of
    /// ℓ over c (independent of the Newton iteration) to 1e-3 relative (the scan step).
    #[test]
    fn profiled_scale_is_the_maximum() {
        let m: Vec<f64> = (0..50)
            .map(|k| 1.0 + (k as f64 * 0.37).sin().abs())
            .collect();
        let s: Vec<f64> = m
            .iter()
            .enumerate()
            .map(|(k, x)| 3.0 * x * (1.0 + 0.3 * ((k * 7) as f64).cos()))
            .collect();
        let b = bins(s.clone(), 0.0);
        let (_, c) = b.profile(&m);
        let expect: f64 = s.iter().zip(&m).map(|(a, x)| a / x).sum::<f64>() / 50.0;
        assert!((c / expect - 1.0).abs() < 1e-12);
        let b = bins(s, 0.8);
        let (l, c) = b.profile(&m);
        let (mut best, mut best_c) = (f64::NEG_INFINITY, 0.0);
        for i in 0..20000 {
            let ci = 0.5 + i as f64 * 2.5e-4;
            let li = 5.0 * b.loglik(&m, ci);
            if li > best {
                best = li;
                best_c = ci;
            }
        }
        assert!((c / best_c - 1.0).abs() < 1e-3, "{c} {best_c}");
        assert!(l >= best - 1e-9);
    }
}
