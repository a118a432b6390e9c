//! Degrees of freedom and bounds of a pass-by Welch band estimate from its non-stationary
//! variance (docs/model.md, "Fixed wayside sensor", "Bounds").
//!
//! With X_k(f_i) the windowed DFT of segment k at bin i and a locally stationary, Gaussian,
//! zero-mean random part whose PSD is flat across the band but varies in time as S_b(t),
//!
//! ```text
//! C_kl(d) = Σ_n w(n − s_k) w(n − s_l) S_b(t_n) e^{−i2π d (n − s_k)/N} / Σ w²
//! E[P_b]  = Δf/K Σ_k Σ_i c_i C_kk(0)
//! Var[P_b] = Δf²/K² Σ_{k,l} Σ_{i,i'} c_i c_{i'} |C_kl(i − i')|²
//! ```
//!
//! (Isserlis: Cov(|X|², |Y|²) = |E[X Y*]|² for circular Gaussian DFTs). Segments of unequal
//! power enter through S_b(t) in C_kk, the bins correlated by the amplitude modulation through
//! C_kl(d ≠ 0). For S_b constant this is exactly the stationary band EDOF of
//! [`crate::spectra::edof::BandEdofModel`]. ν_b = 2 E²/Var.

use super::passage::Timing;
use num_complex::Complex64;
use std::f64::consts::PI;

/// Largest bin lag kept in the quadratic form: |C_kl(d)| has fallen to the window's side
/// lobes beyond the modulation bandwidth (a wheel passing in ≈ 50 ms spreads ≈ 7 bins of a
/// 0.32 s segment).
pub(crate) const MAX_LAG_BINS: usize = 24;
/// Samples per segment used for the correlation sums (the summand is smooth: window ×
/// envelope, band-limited far below this rate).
const CORR_SAMPLES: usize = 128;

/// EDOF of the random part of a band: `envelope[m]` is S_b on the coarse time grid ((m/s²)²/Hz),
/// `weights` the band's bin weights c_i.
pub(crate) fn random_band_edof(timing: &Timing, envelope: &[f64], weights: &[f64]) -> f64 {
    let n = timing.seg_len;
    let r = (n / CORR_SAMPLES).max(1);
    let d_max = MAX_LAG_BINS.min(weights.len().saturating_sub(1));
    // Autocorrelation of the weights A(d) = Σ_i c_i c_{i+d}.
    let a: Vec<f64> = (0..=d_max)
        .map(|d| {
            weights
                .iter()
                .zip(weights.iter().skip(d))
                .map(|(x, y)| x * y)
                .sum()
        })
        .collect();
    let env_at = |sample: usize| -> f64 {
        let g = timing.grid_position(timing.sample_time_s(sample));
        let m = (g.floor().max(0.0) as usize).min(envelope.len() - 2);
        let fr = (g - m as f64).clamp(0.0, 1.0);
        envelope[m] * (1.0 - fr) + envelope[m + 1] * fr
    };
    let twiddle: Vec<Complex64> = (0..n)
        .map(|j| Complex64::from_polar(1.0, -2.0 * PI * j as f64 / n as f64))
        .collect();
    let starts = &timing.seg_starts;
    let mut diag = 0.0;
    let mut den = 0.0;
    let mut c = vec![Complex64::new(0.0, 0.0); d_max + 1];
    for (k, &sk) in starts.iter().enumerate() {
        for (l, &sl) in starts.iter().enumerate().skip(k) {
            if sl >= sk + n {
                break;
            }
            c.iter_mut().for_each(|z| *z = Complex64::new(0.0, 0.0));
            let mut u = sl - sk;
            while u < n {
                let sample = sk + u;
                let p = timing.window[u] * timing.window[sample - sl] * env_at(sample) * r as f64;
                for (d, z) in c.iter_mut().enumerate() {
                    *z += twiddle[(d * u) % n] * p;
                }
                u += r;
            }
            let e = timing.energy;
            let mut q = c[0].norm_sqr() / (e * e) * a[0];
            for d in 1..=d_max {
                q += 2.0 * c[d].norm_sqr() / (e * e) * a[d];
            }
            // Ordered pairs: (k, l) and (l, k) for k ≠ l.
            den += if l == k { q } else { 2.0 * q };
            if l == k {
                diag += c[0].re / e;
            }
        }
    }
    let sum_c: f64 = weights.iter().sum();
    if den > 0.0 {
        2.0 * (diag * sum_c).powi(2) / den
    } else {
        f64::INFINITY
    }
}

/// Bins on either side of a pseudo-excitation frequency over which its windowed DFT is kept
/// (the Hann main lobe is ±2 bins; a wheel passing within a segment spreads ≈ ±3 more).
const SPREAD_BINS: usize = 6;

/// Exact second-order statistics of the random part of one band, from the pseudo responses
/// ã(f_g, t_m) on the coarse time grid (`amap`, frequency-major): with
/// G_k(g, i) = Σ_n w(n − s_k) ã(f_g, t_n) e^{i2π(f_g − f_i) t_n},
///
/// ```text
/// E[P_{k,i}]               = Σ_g |G_k(g,i)|² Δf_g / (f_s Σw²)
/// Cov(P_{k,i}, P_{l,i'})   = |Σ_g G_k(g,i) G_l(g,i')* Δf_g|² / (f_s Σw²)²
/// ```
///
/// (windowed DFTs of a Gaussian process driven by the same pseudo excitation, Isserlis). This
/// keeps what the envelope form cannot: the coherence between segments far apart in time —
/// every wheel rolls over the same rail patch at the sensor, so the passages of the four wheels
/// are strongly correlated — and the spreading of a passing wheel's power over bins.
/// Returns (E[P_b], Var[P_b]) of the band mean square P_b = Δf/K Σ_k Σ_i c_i P_{k,i}, or
/// `None` where the grid is coarser than half a bin (the quadrature over f_g would alias).
pub(crate) fn exact_band(
    timing: &Timing,
    freq: &[f64],
    amap: &[num_complex::Complex32],
    first: usize,
    weights: &[f64],
) -> Option<(f64, f64)> {
    let n = timing.seg_len;
    let df = timing.fs / n as f64;
    let mc = timing.m_count;
    let k_seg = timing.seg_starts.len();
    let nb = weights.len();
    if nb == 0 {
        return None;
    }
    let f_lo = (first as f64 - SPREAD_BINS as f64 - 0.5) * df;
    let f_hi = ((first + nb - 1) as f64 + SPREAD_BINS as f64 + 0.5) * df;
    if f_lo < freq[0] || f_hi > freq[freq.len() - 1] {
        return None;
    }
    let g0 = freq.partition_point(|&f| f < f_lo);
    let g1 = freq.partition_point(|&f| f <= f_hi);
    if g1 < g0 + 2
        || freq[g0.saturating_sub(1)..g1.min(freq.len() - 1) + 1]
            .windows(2)
            .any(|w| w[1] - w[0] > 0.5 * df)
    {
        return None;
    }
    // Trapezoid weights of the grid points.
    let dfg = |g: usize| -> f64 {
        let a = if g > 0 { freq[g] - freq[g - 1] } else { 0.0 };
        let b = if g + 1 < freq.len() {
            freq[g + 1] - freq[g]
        } else {
            0.0
        };
        0.5 * (a + b)
    };
    let scale = 1.0 / (timing.fs * timing.energy);
    let times: Vec<f64> = (0..mc).map(|m| timing.grid_time_s(m)).collect();
    // Support of each segment's amplitude weights on the grid.
    let supp: Vec<(usize, usize)> = timing
        .seg_amplitude
        .iter()
        .map(|w| {
            let a = w.iter().position(|x| *x != 0.0).unwrap_or(0);
            let b = w.iter().rposition(|x| *x != 0.0).map_or(0, |b| b + 1);
            (a, b)
        })
        .collect();
    // G_k(g, i) for g within SPREAD_BINS of bin i: gs[i] = (g_start, per segment values).
    let mut gs: Vec<(usize, Vec<Vec<Complex64>>)> = Vec::with_capacity(nb);
    for i in 0..nb {
        let fi = (first + i) as f64 * df;
        let a = freq.partition_point(|&f| f < fi - (SPREAD_BINS as f64 + 0.5) * df);
        let b = freq.partition_point(|&f| f <= fi + (SPREAD_BINS as f64 + 0.5) * df);
        let mut per_seg = vec![vec![Complex64::new(0.0, 0.0); b - a]; k_seg];
        for g in a..b {
            let row = &amap[g * mc..(g + 1) * mc];
            let dw = 2.0 * PI * (freq[g] - fi);
            for (k, (lo, hi)) in supp.iter().enumerate() {
                let wa = &timing.seg_amplitude[k];
                let mut ph = Complex64::from_polar(1.0, dw * times[*lo]);
                let step =
                    Complex64::from_polar(1.0, dw * (times[(*lo + 1).min(mc - 1)] - times[*lo]));
                let mut acc = Complex64::new(0.0, 0.0);
                for m in *lo..*hi {
                    let z = row[m];
                    acc += Complex64::new(z.re as f64, z.im as f64) * ph * wa[m];
                    ph *= step;
                }
                per_seg[k][g - a] = acc;
            }
        }
        gs.push((a, per_seg));
    }
    let mut mean = 0.0;
    for (i, (a, per_seg)) in gs.iter().enumerate() {
        for seg in per_seg {
            let e: f64 = seg
                .iter()
                .enumerate()
                .map(|(q, z)| z.norm_sqr() * dfg(a + q))
                .sum();
            mean += weights[i] * e * scale;
        }
    }
    let mut var = 0.0;
    for i in 0..nb {
        let (ai, si) = &gs[i];
        let j_hi = (i + 2 * SPREAD_BINS + 1).min(nb);
        for (j, (aj, sj)) in gs.iter().enumerate().take(j_hi).skip(i) {
            let lo = (*ai).max(*aj);
            let hi = (ai + si[0].len()).min(aj + sj[0].len());
            if hi <= lo {
                continue;
            }
            let mult = if i == j { 1.0 } else { 2.0 };
            for k in 0..k_seg {
                for l in 0..k_seg {
                    let mut c = Complex64::new(0.0, 0.0);
                    for g in lo..hi {
                        c += si[k][g - ai] * sj[l][g - aj].conj() * dfg(g);
                    }
                    var += mult * weights[i] * weights[j] * c.norm_sqr() * scale * scale;
                }
            }
        }
    }
    let kk = k_seg as f64;
    Some((df * mean / kk, df * df * var / (kk * kk)))
}
