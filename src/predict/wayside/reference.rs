//! The straightforward forms the fast paths of the pass-by prediction are tested against
//! (tests/wayside_train.rs, benches/wayside.rs): the whole prediction with the strided
//! stencil loop over the interleaved table, the evolutionary weights summed over every grid
//! time, and the exact band statistics with a phase recursion per bin, grid row and segment
//! and the covariance summed term by term. Not for production use: same results, slower.

use super::bounds::band_spread;
use super::passage::Timing;
use super::{
    Numerics, PreparedSensor, PreparedTrain, WaysideError, WaysidePrediction, WaysideSettings,
};
use crate::predict::{EngineInputs, PreparedTrack};
use num_complex::Complex64;
use std::f64::consts::PI;

/// [`super::predict`] in the reference form.
pub fn predict(
    prepared: &PreparedTrack,
    sensor: &PreparedSensor,
    inputs: &EngineInputs,
    speed_mps: f64,
    settings: &WaysideSettings,
) -> Result<WaysidePrediction, WaysideError> {
    super::predict_with(
        prepared,
        sensor,
        inputs,
        speed_mps,
        settings,
        Numerics::Reference,
    )
}

/// [`super::predict_train`] in the reference form.
pub fn predict_train(
    prepared: &PreparedTrain,
    sensor: &PreparedSensor,
    inputs: &EngineInputs,
    speed_mps: f64,
    settings: &WaysideSettings,
) -> Result<WaysidePrediction, WaysideError> {
    super::predict_train_with(
        prepared,
        sensor,
        inputs,
        speed_mps,
        settings,
        Numerics::Reference,
    )
}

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
pub(crate) fn exact_band_reference(
    timing: &Timing,
    freq: &[f64],
    amap: &super::bounds::ComplexMap,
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
    let spread = band_spread(timing, first, nb) as f64;
    let f_lo = (first as f64 - spread - 0.5) * df;
    let f_hi = ((first + nb - 1) as f64 + spread + 0.5) * df;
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
    // G_k(g, i) for g within `spread` bins of bin i: gs[i] = (g_start, per segment values).
    let mut gs: Vec<(usize, Vec<Vec<Complex64>>)> = Vec::with_capacity(nb);
    for i in 0..nb {
        let fi = (first + i) as f64 * df;
        let a = freq.partition_point(|&f| f < fi - (spread + 0.5) * df);
        let b = freq.partition_point(|&f| f <= fi + (spread + 0.5) * df);
        let mut per_seg = vec![vec![Complex64::new(0.0, 0.0); b - a]; k_seg];
        for g in a..b {
            let row = amap.row(g);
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
        let j_hi = (i + 2 * spread as usize + 1).min(nb);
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
