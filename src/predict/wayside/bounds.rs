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
/// for a wheel at rest relative to the sensor's waves (the Hann main lobe is ±2 bins; a wheel
/// passing within a segment spreads ≈ ±3 more); [`Timing::spread_bins`] adds the Doppler
/// shift.
pub(crate) const PASSING_SPREAD_BINS: usize = 6;

/// Spread (bins) of the band whose bins are `first..first + nb`: that of its top bin.
pub(crate) fn band_spread(timing: &Timing, first: usize, nb: usize) -> usize {
    let df = timing.fs / timing.seg_len as f64;
    timing.spread_bins((first + nb.max(1) - 1) as f64 * df)
}

/// The grid rows of one band's exact statistics: per bin i of the band, the grid frequencies
/// within ±(spread + ½) bins of it ([`band_spread`]), `[a_i, b_i)`; `None` where the grid does not reach
/// that far beyond the band or is coarser than half a bin there (the quadrature over f_g
/// would alias).
pub(crate) fn band_rows(
    timing: &Timing,
    freq: &[f64],
    first: usize,
    nb: usize,
) -> Option<Vec<(usize, usize)>> {
    let df = timing.fs / timing.seg_len as f64;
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
    Some(
        (0..nb)
            .map(|i| {
                let fi = (first + i) as f64 * df;
                let a = freq.partition_point(|&f| f < fi - (spread + 0.5) * df);
                let b = freq.partition_point(|&f| f <= fi + (spread + 0.5) * df);
                (a, b)
            })
            .collect(),
    )
}

/// Trapezoid weight Δf_g of grid point `g`.
pub(crate) fn trapezoid(freq: &[f64], g: usize) -> f64 {
    let a = if g > 0 { freq[g] - freq[g - 1] } else { 0.0 };
    let b = if g + 1 < freq.len() {
        freq[g + 1] - freq[g]
    } else {
        0.0
    };
    0.5 * (a + b)
}

/// What the exact band statistics of one prediction share: the coarse grid times, each
/// segment's support on the grid and its window amplitudes there.
pub(crate) struct BandContext {
    /// Grid times relative to `t_ref` (s).
    times: Vec<f64>,
    /// Per segment: first grid time of its support and the window amplitudes over it.
    segments: Vec<(usize, Vec<f64>)>,
    /// Union of the supports.
    m_lo: usize,
    m_hi: usize,
}

impl BandContext {
    pub fn new(timing: &Timing) -> BandContext {
        let mc = timing.m_count;
        // A common reference time multiplies G_k(g, i) by e^{−i2π(f_g − f_i)t_ref} for every
        // segment, which cancels in |G|² and, being e^{i2π(f_j − f_i)t_ref} for a pair of
        // bins whatever g, in |Σ_g G_k(g,i) G_l(g,j)*|²; mid-interval keeps the phases small.
        let t_ref = 0.5 * (timing.grid_time_s(0) + timing.grid_time_s(mc - 1));
        let times = (0..mc).map(|m| timing.grid_time_s(m) - t_ref).collect();
        let segments: Vec<(usize, Vec<f64>)> = timing
            .seg_amplitude
            .iter()
            .map(|w| {
                let a = w.iter().position(|x| *x != 0.0).unwrap_or(0);
                let b = w.iter().rposition(|x| *x != 0.0).map_or(a, |b| b + 1);
                (a, w[a..b].to_vec())
            })
            .collect();
        let m_lo = segments.iter().map(|s| s.0).min().unwrap_or(0);
        let m_hi = segments
            .iter()
            .map(|s| s.0 + s.1.len())
            .max()
            .unwrap_or(0)
            .max(m_lo);
        BandContext {
            times,
            segments,
            m_lo,
            m_hi,
        }
    }
}

/// The complex pseudo responses ã(f_g, t_m) (f32) of the grid rows `g_lo..g_hi` that the
/// exact band statistics read, row-major.
pub(crate) struct ComplexMap {
    g_lo: usize,
    g_hi: usize,
    mc: usize,
    data: Vec<num_complex::Complex32>,
}

impl ComplexMap {
    pub fn new(g_lo: usize, g_hi: usize, mc: usize) -> ComplexMap {
        ComplexMap {
            g_lo,
            g_hi,
            mc,
            data: vec![num_complex::Complex32::new(0.0, 0.0); (g_hi - g_lo) * mc],
        }
    }

    /// Row `g` (must lie in `g_lo..g_hi`).
    pub fn row(&self, g: usize) -> &[num_complex::Complex32] {
        &self.data[(g - self.g_lo) * self.mc..(g + 1 - self.g_lo) * self.mc]
    }

    /// Row `g` to fill, if it is kept.
    pub fn row_mut(&mut self, g: usize) -> Option<&mut [num_complex::Complex32]> {
        (self.g_lo..self.g_hi)
            .contains(&g)
            .then(|| &mut self.data[(g - self.g_lo) * self.mc..(g + 1 - self.g_lo) * self.mc])
    }
}

/// Buffers of [`exact_band`], reused from band to band (no fresh pages per band).
#[derive(Default)]
pub(crate) struct BandScratch {
    w_at: Vec<usize>,
    w_re: Vec<f64>,
    w_im: Vec<f64>,
    g_re: Vec<f64>,
    g_im: Vec<f64>,
    gw_re: Vec<f64>,
    gw_im: Vec<f64>,
    c_re: Vec<f64>,
    c_im: Vec<f64>,
}

/// [`exact_band_reference`](super::reference::exact_band_reference) reorganised (docs/model.md,
/// "Wayside numerics"): with c_g(t_m) = ã(f_g, t_m) e^{i2πf_g t_m} formed once per grid row
/// and W_{k,i}(t_m) = w_k(t_m) e^{−i2πf_i t_m} once per bin and segment, every G_k(g, i) is a
/// plain complex dot product over the segment's support, and every covariance term
/// Σ_g G_k(g,i) G_l(g,i')* Δf_g a dot product over the rows two bins share, both on
/// contiguous re/im arrays with four partial sums (vectorised; AVX2 where available). Same
/// quantity, different rounding: within 1e-12 relative of the reference (tests/wayside_train.rs).
pub(crate) fn exact_band(
    ctx: &BandContext,
    scratch: &mut BandScratch,
    timing: &Timing,
    freq: &[f64],
    amap: &ComplexMap,
    first: usize,
    weights: &[f64],
) -> Option<(f64, f64)> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe { exact_band_avx2(ctx, scratch, timing, freq, amap, first, weights) };
    }
    exact_band_generic(ctx, scratch, timing, freq, amap, first, weights)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn exact_band_avx2(
    ctx: &BandContext,
    scratch: &mut BandScratch,
    timing: &Timing,
    freq: &[f64],
    amap: &ComplexMap,
    first: usize,
    weights: &[f64],
) -> Option<(f64, f64)> {
    exact_band_generic(ctx, scratch, timing, freq, amap, first, weights)
}

/// e^{iω t_m} for m = start, start + 1, …: exact every [`RESEED`] steps, by the constant
/// rotation of the uniform grid in between (rounding ≲ RESEED · 1e-16 in phase).
struct Phasor<'a> {
    omega: f64,
    times: &'a [f64],
    m: usize,
    since: usize,
    z: Complex64,
    step: Complex64,
}

/// Steps between exact evaluations of a [`Phasor`].
const RESEED: usize = 32;

impl<'a> Phasor<'a> {
    fn new(omega: f64, times: &'a [f64], start: usize) -> Phasor<'a> {
        let dt = if times.len() > 1 {
            times[1] - times[0]
        } else {
            0.0
        };
        Phasor {
            omega,
            times,
            m: start,
            since: 0,
            z: Complex64::new(1.0, 0.0),
            step: Complex64::from_polar(1.0, omega * dt),
        }
    }

    #[inline(always)]
    fn next(&mut self) -> Complex64 {
        self.z = if self.since == 0 {
            Complex64::from_polar(1.0, self.omega * self.times[self.m])
        } else {
            self.z * self.step
        };
        self.since = (self.since + 1) % RESEED;
        self.m += 1;
        self.z
    }
}

/// Σ a_n b_n (`conj` false) or Σ a_n b_n* (`conj` true) over split re/im arrays of equal
/// length, four partial sums.
#[inline(always)]
fn dot(ar: &[f64], ai: &[f64], br: &[f64], bi: &[f64], conj: bool) -> (f64, f64) {
    let n = ar.len();
    let (ai, br, bi) = (&ai[..n], &br[..n], &bi[..n]);
    let s = if conj { -1.0 } else { 1.0 };
    let mut re = [0.0f64; 4];
    let mut im = [0.0f64; 4];
    let n4 = n / 4 * 4;
    for c in (0..n4).step_by(4) {
        for l in 0..4 {
            let (xr, xi, yr, yi) = (ar[c + l], ai[c + l], br[c + l], s * bi[c + l]);
            re[l] += xr * yr - xi * yi;
            im[l] += xr * yi + xi * yr;
        }
    }
    for c in n4..n {
        let (xr, xi, yr, yi) = (ar[c], ai[c], br[c], s * bi[c]);
        re[0] += xr * yr - xi * yi;
        im[0] += xr * yi + xi * yr;
    }
    (
        (re[0] + re[1]) + (re[2] + re[3]),
        (im[0] + im[1]) + (im[2] + im[3]),
    )
}

#[inline(always)]
fn exact_band_generic(
    ctx: &BandContext,
    scratch: &mut BandScratch,
    timing: &Timing,
    freq: &[f64],
    amap: &ComplexMap,
    first: usize,
    weights: &[f64],
) -> Option<(f64, f64)> {
    let nb = weights.len();
    let rows = band_rows(timing, freq, first, nb)?;
    let df = timing.fs / timing.seg_len as f64;
    let k_seg = ctx.segments.len();
    let scale = 1.0 / (timing.fs * timing.energy);
    let (m_lo, m_hi) = (ctx.m_lo, ctx.m_hi);
    let span = m_hi - m_lo;
    // W_{k,i} per bin and segment, split re/im, at offsets `w_at[i·K + k]`.
    let BandScratch {
        w_at,
        w_re,
        w_im,
        g_re,
        g_im,
        gw_re,
        gw_im,
        c_re,
        c_im,
    } = scratch;
    w_at.clear();
    w_re.clear();
    w_im.clear();
    for i in 0..nb {
        let fi = (first + i) as f64 * df;
        for (lo, amp) in &ctx.segments {
            w_at.push(w_re.len());
            let mut ph = Phasor::new(-2.0 * PI * fi, &ctx.times, *lo);
            for a in amp {
                let z = ph.next() * *a;
                w_re.push(z.re);
                w_im.push(z.im);
            }
        }
    }
    // G_k(g, i) and Δf_g·G_k(g, i) per bin: K rows of b_i − a_i values from `at[i]`.
    let len: Vec<usize> = rows.iter().map(|(a, b)| b - a).collect();
    let mut at = Vec::with_capacity(nb + 1);
    at.push(0usize);
    for n in &len {
        at.push(at.last().unwrap() + n * k_seg);
    }
    let total = at[nb];
    for v in [&mut *g_re, &mut *g_im, &mut *gw_re, &mut *gw_im] {
        v.clear();
        v.resize(total, 0.0);
    }
    let (ga, gb) = (rows[0].0, rows[nb - 1].1);
    c_re.clear();
    c_re.resize(span, 0.0);
    c_im.clear();
    c_im.resize(span, 0.0);
    let mut i_first = 0usize;
    for g in ga..gb {
        while i_first < nb && rows[i_first].1 <= g {
            i_first += 1;
        }
        let row = amap.row(g);
        let mut ph = Phasor::new(2.0 * PI * freq[g], &ctx.times, m_lo);
        for (q, m) in (m_lo..m_hi).enumerate() {
            let z = row[m];
            let c = Complex64::new(z.re as f64, z.im as f64) * ph.next();
            c_re[q] = c.re;
            c_im[q] = c.im;
        }
        for i in i_first..nb {
            let (a, b) = rows[i];
            if a > g {
                break;
            }
            if g >= b {
                continue;
            }
            let n = len[i];
            for (k, (lo, amp)) in ctx.segments.iter().enumerate() {
                let o = w_at[i * k_seg + k];
                let s = lo - m_lo;
                let (re, im) = dot(
                    &c_re[s..s + amp.len()],
                    &c_im[s..s + amp.len()],
                    &w_re[o..o + amp.len()],
                    &w_im[o..o + amp.len()],
                    false,
                );
                g_re[at[i] + k * n + g - a] = re;
                g_im[at[i] + k * n + g - a] = im;
            }
        }
    }
    let dfg: Vec<f64> = (ga..gb).map(|g| trapezoid(freq, g)).collect();
    let mut mean = 0.0;
    for i in 0..nb {
        let (a, _) = rows[i];
        let n = len[i];
        let mut e = 0.0;
        for k in 0..k_seg {
            for q in 0..n {
                let x = at[i] + k * n + q;
                let (re, im) = (g_re[x], g_im[x]);
                let w = dfg[a + q - ga];
                e += (re * re + im * im) * w;
                // Δf_g-weighted copies for the covariance sums.
                gw_re[x] = re * w;
                gw_im[x] = im * w;
            }
        }
        mean += weights[i] * e * scale;
    }
    let mut var = 0.0;
    for i in 0..nb {
        let (ai, bi) = rows[i];
        let ni = len[i];
        let j_hi = (i + 2 * band_spread(timing, first, nb) + 1).min(nb);
        for j in i..j_hi {
            let (aj, bj) = rows[j];
            let nj = len[j];
            let lo = ai.max(aj);
            let hi = bi.min(bj);
            if hi <= lo {
                continue;
            }
            let mult = if i == j { 1.0 } else { 2.0 };
            let mut s = 0.0;
            for k in 0..k_seg {
                let xo = at[i] + k * ni + lo - ai;
                let (xr, xi) = (&gw_re[xo..xo + hi - lo], &gw_im[xo..xo + hi - lo]);
                for l in 0..k_seg {
                    let yo = at[j] + l * nj + lo - aj;
                    let (re, im) = dot(
                        xr,
                        xi,
                        &g_re[yo..yo + hi - lo],
                        &g_im[yo..yo + hi - lo],
                        true,
                    );
                    s += re * re + im * im;
                }
            }
            var += mult * weights[i] * weights[j] * s * scale * scale;
        }
    }
    let kk = k_seg as f64;
    Some((df * mean / kk, df * df * var / (kk * kk)))
}
