//! Equivalent degrees of freedom (EDOF) of Welch estimates (docs/model.md, "Equivalent degrees of freedom").
//!
//! For a locally flat spectrum, a Welch bin averaged over `K` segments of one
//! contiguous run has (Welch 1967)
//! `ν = 2K / (1 + 2 Σ_{j=1}^{K−1} (1 − j/K) ρ²(j))`,
//! where `ρ(j) = Σ_n w[n] w[n + jD] / Σ_n w[n]²` is the correlation of the
//! window with itself shifted by `j` hops `D` (only the overlapping part of the
//! two segments contributes). Hann with 50 % overlap gives `ρ(1) = 1/6`,
//! `ρ(j ≥ 2) = 0`, hence `ν = 36K²/(19K − 1)`.
//!
//! With several contiguous runs (segments never straddle a gap) segments of
//! different runs are independent, and the general form used here is
//! `ν = 2K² / (K + 2 Σ_runs Σ_j (K_r − j)₊ ρ²(j))`, `K = Σ K_r`.
//!
//! Band EDOF ([`BandEdofModel`]) additionally accounts for the correlation of
//! neighbouring bins (power correlation 4/9 between adjacent Hann bins): for a
//! band mean square `P_b = Δf Σ_k c_k Ŝ_k` with bin weights `c_k`,
//! `ν_b = 2 E[P_b]² / Var[P_b]` is computed *exactly for a spectrum that is flat
//! across the band*, from the window's cross-spectral correlation
//! `C_j(d) = |Σ_n w[n] w[n−jD] e^{−2πi d n/N}|² / (Σ w²)²` between bins `d`
//! apart in segments `j` hops apart. The quadratic form `Σ_{k,l} c_k c_l C_j(k−l)`
//! is summed directly for narrow bands and evaluated as a circulant form with
//! FFTs for wide ones. This exact value replaces the rule of thumb
//! `ν_b ≈ ν·n_bins/2` of docs/model.md, "One-third-octave bands" ([`band_edof_rule_of_thumb`]), which
//! for Hann 50 % bands of 5–50 whole bins the rule is conservative by 1–12 %
//! (exact/(ν·n_bins) = 0.561, 0.529, 0.514, 0.506 for 5, 10, 20, 50 bins).
//! Band estimates floor the exact value at the bin EDOF `ν`. The correlation between a bin
//! and its negative-frequency image (relevant only within a few bins of DC or
//! Nyquist) is neglected; those bins have about half the EDOF.

use std::sync::Arc;

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

/// Overlap correlation `ρ(j)`, `j = 1, 2, …` while segments `j` hops apart
/// still overlap (`j·hop_len < N`). Empty when there is no overlap, the
/// window is empty or all zero, or `hop_len == 0`.
pub fn overlap_correlation(window: &[f64], hop_len: usize) -> Vec<f64> {
    let n = window.len();
    let energy: f64 = window.iter().map(|w| w * w).sum();
    if hop_len == 0 || energy <= 0.0 || !energy.is_finite() {
        return Vec::new();
    }
    (1..)
        .map(|j| j * hop_len)
        .take_while(|&lag| lag < n)
        .map(|lag| {
            let s: f64 = window[..n - lag]
                .iter()
                .zip(&window[lag..])
                .map(|(a, b)| a * b)
                .sum();
            s / energy
        })
        .collect()
}

/// Number of ordered segment pairs at lag `j ≥ 1` hops, summed over runs:
/// `2 Σ_r (K_r − j)₊`.
fn pairs_at_lag(segments_per_run: &[usize], j: usize) -> f64 {
    segments_per_run
        .iter()
        .map(|&k| 2.0 * k.saturating_sub(j) as f64)
        .sum()
}

/// EDOF of an interior Welch bin averaged over segments from independent
/// contiguous runs (`segments_per_run[r]` = `K_r`), given the overlap
/// correlation `rho` from [`overlap_correlation`]. Returns 0 when there is no
/// segment.
pub fn welch_edof(rho: &[f64], segments_per_run: &[usize]) -> f64 {
    let k: f64 = segments_per_run.iter().sum::<usize>() as f64;
    if k == 0.0 {
        return 0.0;
    }
    let corr: f64 = rho
        .iter()
        .enumerate()
        .map(|(i, r)| pairs_at_lag(segments_per_run, i + 1) * r * r)
        .sum();
    2.0 * k * k / (k + corr)
}

/// Closed form for Hann, 50 % overlap, one run of `k` segments: `36k²/(19k − 1)`.
pub fn hann50_edof(k: usize) -> f64 {
    let k = k as f64;
    36.0 * k * k / (19.0 * k - 1.0)
}

/// Rule-of-thumb band EDOF for Hann with 50 % overlap (docs/model.md, "One-third-octave bands"):
/// `max(ν · n_bins / 2, ν)`. Kept for reference and comparison;
/// [`BandEdofModel`] gives the exact value for a flat spectrum.
pub fn band_edof_rule_of_thumb(bin_edof: f64, n_bins: f64) -> f64 {
    (bin_edof * n_bins / 2.0).max(bin_edof)
}

/// Precomputed window cross-spectral correlations for exact band EDOF.
///
/// Construction costs `(L + 1)` pairs of length-`N` FFTs (`L` = number of
/// overlapping lags), each band evaluation one FFT.
pub struct BandEdofModel {
    n: usize,
    /// `C_j(d)`, `d = 0..N`, for lags `j = 0..=L`.
    corr: Vec<Vec<f64>>,
    /// Real DFT of `C_j(·)` for lags `j = 0..=L`.
    corr_spectra: Vec<Vec<f64>>,
    fft: Arc<dyn Fft<f64>>,
}

/// Bands with at most this many bins use the direct `O(n²)` quadratic form,
/// wider ones the `O(N log N)` circulant form (same value up to round-off).
const DIRECT_MAX_BINS: usize = 48;

impl std::fmt::Debug for BandEdofModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BandEdofModel")
            .field("n", &self.n)
            .field("lags", &self.corr_spectra.len())
            .finish()
    }
}

impl BandEdofModel {
    /// Model for `window` (length `N`) with hop `hop_len`. `None` if the window
    /// is empty, not finite, all zero or `hop_len == 0`.
    pub fn new(window: &[f64], hop_len: usize) -> Option<BandEdofModel> {
        let n = window.len();
        let energy: f64 = window.iter().map(|w| w * w).sum();
        if n == 0 || hop_len == 0 || !(energy.is_finite() && energy > 0.0) {
            return None;
        }
        let fft = FftPlanner::new().plan_fft_forward(n);
        let mut corr = Vec::new();
        let mut corr_spectra = Vec::new();
        let mut lag = 0;
        while lag < n {
            // p_j[n] = w[n] w[n − lag] on the overlap, zero elsewhere.
            let mut buf: Vec<Complex64> = (0..n)
                .map(|i| {
                    if i >= lag {
                        Complex64::new(window[i] * window[i - lag], 0.0)
                    } else {
                        Complex64::new(0.0, 0.0)
                    }
                })
                .collect();
            fft.process(&mut buf);
            // C_j(d) = |P̂_j(d)|² / energy², then its DFT (real: C_j is even).
            for z in buf.iter_mut() {
                *z = Complex64::new(z.norm_sqr() / (energy * energy), 0.0);
            }
            corr.push(buf.iter().map(|z| z.re).collect());
            fft.process(&mut buf);
            corr_spectra.push(buf.iter().map(|z| z.re).collect());
            lag += hop_len;
        }
        Some(BandEdofModel {
            n,
            corr,
            corr_spectra,
            fft,
        })
    }

    /// Exact EDOF (flat spectrum) of `Σ_k weights[k] · Ŝ[first_bin + k]`
    /// averaged over the segments of `segments_per_run`. Returns 0 for no
    /// segment, no positive weight, or bins beyond `N`.
    pub fn band_edof(&self, first_bin: usize, weights: &[f64], segments_per_run: &[usize]) -> f64 {
        let k_total = segments_per_run.iter().sum::<usize>() as f64;
        let w_sum: f64 = weights.iter().sum();
        if k_total == 0.0 || w_sum.is_nan() || w_sum <= 0.0 || first_bin + weights.len() > self.n {
            return 0.0;
        }
        let q = self.quadratic_forms(first_bin, weights);
        let mut var = k_total * q[0];
        for (j, qj) in q.iter().enumerate().skip(1) {
            var += pairs_at_lag(segments_per_run, j) * qj;
        }
        2.0 * w_sum * w_sum * k_total * k_total / var
    }

    /// `Q_j = Σ_{k,l} c_k c_l C_j(k − l)` for every lag `j`.
    fn quadratic_forms(&self, first_bin: usize, weights: &[f64]) -> Vec<f64> {
        if weights.len() <= DIRECT_MAX_BINS {
            self.quadratic_forms_direct(weights)
        } else {
            self.quadratic_forms_fft(first_bin, weights)
        }
    }

    fn quadratic_forms_direct(&self, weights: &[f64]) -> Vec<f64> {
        // C_j depends on k − l only (mod N; C_j(−d) = C_j(N − d) = C_j(d)).
        self.corr
            .iter()
            .map(|cj| {
                let mut q = 0.0;
                for (k, &ck) in weights.iter().enumerate() {
                    q += ck * ck * cj[0];
                    for (d, &cl) in weights[k + 1..].iter().enumerate() {
                        q += 2.0 * ck * cl * cj[d + 1];
                    }
                }
                q
            })
            .collect()
    }

    fn quadratic_forms_fft(&self, first_bin: usize, weights: &[f64]) -> Vec<f64> {
        let mut c = vec![Complex64::new(0.0, 0.0); self.n];
        for (i, &w) in weights.iter().enumerate() {
            c[first_bin + i] = Complex64::new(w, 0.0);
        }
        self.fft.process(&mut c);
        let power: Vec<f64> = c.iter().map(|z| z.norm_sqr()).collect();
        // c^T C_j c = (1/N) Σ_m Ĉ_j(m) |ĉ(m)|² (circulant quadratic form).
        self.corr_spectra
            .iter()
            .map(|spec| spec.iter().zip(&power).map(|(a, b)| a * b).sum::<f64>() / self.n as f64)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectra::window::WindowKind;

    #[test]
    fn hann_50_overlap_correlation_is_one_sixth() {
        // Periodic Hann at even N: ρ(1) = 1/6 exactly (up to rounding), no lag 2.
        let w = WindowKind::Hann.samples(256);
        let rho = overlap_correlation(&w, 128);
        assert_eq!(rho.len(), 1);
        assert!((rho[0] - 1.0 / 6.0).abs() < 1e-14);
        // Formula vs closed form for several K (rounding only: 1e-12 relative).
        for k in [1, 2, 5, 40, 1000] {
            let nu = welch_edof(&rho, &[k]);
            assert!((nu - hann50_edof(k)).abs() < 1e-12 * nu, "K={k}");
        }
        // docs/model.md, "Equivalent degrees of freedom" check value: K = 40 → 75.9.
        assert!((hann50_edof(40) - 75.9).abs() < 0.05);
        // No overlap: ν = 2K for any window.
        assert!(overlap_correlation(&w, 256).is_empty());
        assert_eq!(welch_edof(&[], &[7]), 14.0);
        assert_eq!(welch_edof(&rho, &[]), 0.0);
    }

    #[test]
    fn independent_runs_add_less_correlation() {
        let w = WindowKind::Hann.samples(64);
        let rho = overlap_correlation(&w, 32);
        // Two runs of 10 have fewer correlated pairs than one run of 20.
        let split = welch_edof(&rho, &[10, 10]);
        let joined = welch_edof(&rho, &[20]);
        assert!(split > joined);
        // Runs of single segments are fully independent: 2K.
        assert!((welch_edof(&rho, &[1, 1, 1]) - 6.0).abs() < 1e-12);
    }

    #[test]
    fn band_model_single_bin_equals_welch_formula() {
        for (kind, n, hop) in [
            (WindowKind::Hann, 128, 64),
            (WindowKind::Hann, 128, 32),
            (WindowKind::Blackman, 100, 33),
            (WindowKind::Rectangular, 64, 64),
        ] {
            let w = kind.samples(n);
            let model = BandEdofModel::new(&w, hop).unwrap();
            let rho = overlap_correlation(&w, hop);
            let runs = [12, 3];
            let nu_bin = welch_edof(&rho, &runs);
            let nu_band = model.band_edof(10, &[1.0], &runs);
            // FFT round-off only: 1e-10 relative.
            assert!(
                (nu_band - nu_bin).abs() < 1e-10 * nu_bin,
                "{kind:?}: {nu_band} vs {nu_bin}"
            );
        }
    }

    #[test]
    fn band_model_adjacent_hann_bins() {
        // Two adjacent Hann bins, one segment: Var ∝ 1 + 1 + 2·(4/9) → ν = 2·4/(2 + 8/9) = 36/13.
        let w = WindowKind::Hann.samples(128);
        let model = BandEdofModel::new(&w, 64).unwrap();
        let nu = model.band_edof(20, &[1.0, 1.0], &[1]);
        assert!((nu - 36.0 / 13.0).abs() < 1e-10, "{nu}");
        // Rectangular bins are uncorrelated: n bins of one segment → 2n.
        let r = WindowKind::Rectangular.samples(128);
        let model = BandEdofModel::new(&r, 128).unwrap();
        assert!((model.band_edof(5, &[1.0; 7], &[1]) - 14.0).abs() < 1e-10);
        // Degenerate inputs give 0, not NaN or a panic.
        assert_eq!(model.band_edof(5, &[], &[1]), 0.0);
        assert_eq!(model.band_edof(5, &[1.0], &[]), 0.0);
        assert_eq!(model.band_edof(127, &[1.0, 1.0], &[1]), 0.0);
        assert!(BandEdofModel::new(&[], 1).is_none());
        assert!(BandEdofModel::new(&[0.0; 4], 2).is_none());
    }

    #[test]
    fn rule_of_thumb_brackets_exact_hann50() {
        // docs/model.md, "One-third-octave bands": exact/(ν·n_bins) is 0.46–0.57 for n_bins = 5–50 in
        // the prototype; here 0.561 … 0.506 (printed), so [0.50, 0.57] must hold.
        let w = WindowKind::Hann.samples(512);
        let model = BandEdofModel::new(&w, 256).unwrap();
        let nu = hann50_edof(40);
        for n_bins in [5usize, 10, 20, 50] {
            let exact = model.band_edof(30, &vec![1.0; n_bins], &[40]);
            let ratio = exact / (nu * n_bins as f64);
            eprintln!("n_bins={n_bins}: exact/(nu n) = {ratio:.3}");
            assert!(
                (0.50..=0.57).contains(&ratio),
                "n_bins={n_bins}: ratio {ratio}"
            );
            assert!(exact >= nu);
        }
    }

    #[test]
    fn direct_and_fft_quadratic_forms_agree() {
        let w = WindowKind::Hann.samples(256);
        let model = BandEdofModel::new(&w, 128).unwrap();
        for n_bins in [1usize, 2, 7, 47, 48, 49, 100] {
            let mut weights = vec![1.0; n_bins];
            weights[0] = 0.3;
            if n_bins > 1 {
                weights[n_bins - 1] = 0.8;
            }
            let direct = model.quadratic_forms_direct(&weights);
            let fft = model.quadratic_forms_fft(10, &weights);
            for (a, b) in direct.iter().zip(&fft) {
                // Round-off of length-256 FFTs: 1e-12 relative.
                assert!(
                    (a - b).abs() < 1e-12 * b.abs().max(1e-300),
                    "n={n_bins}: {a} vs {b}"
                );
            }
        }
    }
}
