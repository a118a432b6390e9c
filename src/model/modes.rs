//! Natural frequencies of a finite rail on discrete supports with the frequency-dependent
//! pad stiffness, found by fixed-point iteration (docs/model.md, "Natural frequencies with frequency-dependent pads").
//!
//! The undamped eigenproblem (K_FE + K·S) φ = ω² M φ is banded, so eigenvalue i is found
//! by bisection on Sturm counts: the number of negative pivots of the banded LDLᵀ of
//! (A − λM) equals the number of eigenvalues below λ (Sylvester's law of inertia). That
//! costs O(n·b²) per count, far less than a dense eigen-decomposition per iteration.

use super::pad::storage_law;
use super::track::{Element, Track};
use std::f64::consts::PI;

/// How the finite rail ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// Free ends, half a span of rail beyond the first and last support (every support
    /// then owns exactly one span, so uniform translation is exactly √(K/(m l))/2π).
    FreeOverhang,
    /// Free ends with a support at each end.
    SupportedEnds,
}

/// Settings of the natural-frequency analysis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeSettings {
    pub spans: usize,
    pub elements_per_span: usize,
    pub boundary: Boundary,
    pub count: usize,
    /// Fixed-point convergence tolerance (Hz).
    pub tolerance_hz: f64,
    pub max_iterations: usize,
}

impl Default for ModeSettings {
    fn default() -> Self {
        ModeSettings {
            spans: 40,
            elements_per_span: 4,
            boundary: Boundary::FreeOverhang,
            count: 20,
            tolerance_hz: 0.1,
            max_iterations: 50,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModesError {
    #[error(
        "mode {mode}: fixed-point iteration did not converge in {iterations} iterations (last change {change_hz} Hz)"
    )]
    NotConverged {
        mode: usize,
        iterations: usize,
        change_hz: f64,
    },
    #[error("the finite rail has {dofs} DOFs, fewer than the {count} modes asked for")]
    TooFewDofs { dofs: usize, count: usize },
}

/// Natural frequencies with constant and with frequency-dependent pad stiffness.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ModesResult {
    /// Modes with K = K0 (Hz).
    pub constant_hz: Vec<f64>,
    /// Modes at the fixed point f = f_i(K(f)) (Hz).
    pub frequency_dependent_hz: Vec<f64>,
    /// Fixed-point iterations per mode (iteration 1 is the constant-stiffness solve).
    pub iterations: Vec<usize>,
    /// Closed-form uniform (rail bounce) mode √(K0/(m l))/2π (Hz).
    pub uniform_mode_hz: f64,
    /// Closed-form fixed point of the uniform mode (f_c f0^{−k/2})^{1/(1−k/2)} (Hz).
    pub uniform_mode_fixed_point_hz: f64,
    /// Euler–Bernoulli pinned–pinned frequency (Hz).
    pub pinned_pinned_hz: f64,
}

/// The finite rail's banded stiffness (without supports), mass and support DOFs.
#[derive(Clone, Debug)]
pub struct FiniteRail {
    n: usize,
    /// Lower band (offsets 0..=3) of K and M, row-major: entry (i, i−d) at [i][d].
    k: Vec<[f64; 4]>,
    m: Vec<[f64; 4]>,
    supports: Vec<usize>,
}

const BW: usize = 3;

impl FiniteRail {
    pub fn new(track: &Track, s: &ModeSettings) -> Self {
        let l = track.spacing_m;
        let ne = s.elements_per_span.max(1);
        let elements = s.spans * ne;
        let le = l / ne as f64;
        let nodes = elements + 1;
        let n = 2 * nodes;
        let el = Element::new(le, track.mass_per_length(), l);
        let ei = track.bending_stiffness();
        let (ke, me) = (el.unit_stiffness(), el.mass());
        let mut k = vec![[0.0; 4]; n];
        let mut m = vec![[0.0; 4]; n];
        for e in 0..elements {
            for r in 0..4 {
                for c in 0..=r {
                    let (i, j) = (2 * e + r, 2 * e + c);
                    k[i][i - j] += ei * ke[r][c];
                    m[i][i - j] += me[r][c];
                }
            }
        }
        let supports = match s.boundary {
            // Supports at (i + ½) l: node i·ne + ne/2 (ne even) — use the nearest node.
            Boundary::FreeOverhang => (0..s.spans).map(|i| 2 * (i * ne + ne / 2)).collect(),
            Boundary::SupportedEnds => (0..=s.spans).map(|i| 2 * i * ne).collect(),
        };
        FiniteRail { n, k, m, supports }
    }

    pub fn dof_count(&self) -> usize {
        self.n
    }

    /// Number of eigenvalues ω² < `lambda` with every support stiffness `support_n_per_m`.
    pub fn count_below(&self, support_n_per_m: f64, lambda: f64) -> usize {
        let n = self.n;
        // Banded LDLᵀ of A = K + K_sup − λM in place on a lower-band copy.
        let mut a: Vec<[f64; 4]> = (0..n)
            .map(|i| {
                let mut row = [0.0; 4];
                for d in 0..=BW {
                    row[d] = self.k[i][d] - lambda * self.m[i][d];
                }
                row
            })
            .collect();
        for &s in &self.supports {
            a[s][0] += support_n_per_m;
        }
        let mut negatives = 0;
        let mut dvec = vec![0.0; n];
        for j in 0..n {
            // L[i][j] = a[i][i−j] / d_j after updating row i with the previous pivots.
            let mut dj = a[j][0];
            for k in j.saturating_sub(BW)..j {
                let ljk = a[j][j - k];
                dj -= ljk * ljk * dvec[k];
            }
            if dj == 0.0 {
                dj = f64::MIN_POSITIVE;
            }
            dvec[j] = dj;
            if dj < 0.0 {
                negatives += 1;
            }
            for i in j + 1..(j + BW + 1).min(n) {
                let mut v = a[i][i - j];
                for k in i.saturating_sub(BW)..j {
                    v -= a[i][i - k] * a[j][j - k] * dvec[k];
                }
                a[i][i - j] = v / dj;
            }
            // Store L[j][k] for k < j already in a[j][j−k]; diagonal holds d_j.
            a[j][0] = dj;
        }
        negatives
    }

    /// The `index`-th (0-based) natural frequency in Hz with support stiffness K.
    pub fn frequency_hz(&self, support_n_per_m: f64, index: usize) -> f64 {
        // Bracket ω²: grow the upper bound until it holds more than `index` eigenvalues.
        let mut lo = 0.0;
        let mut hi = (2.0 * PI * 100.0_f64).powi(2);
        while self.count_below(support_n_per_m, hi) <= index {
            lo = hi;
            hi *= 4.0;
        }
        // Bisection to 1e-12 relative in ω² (≈ 5e-13 in f).
        while hi - lo > 1e-12 * hi {
            let mid = 0.5 * (lo + hi);
            if self.count_below(support_n_per_m, mid) > index {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        (0.5 * (lo + hi)).sqrt() / (2.0 * PI)
    }
}

/// Natural frequencies with constant K0 and with the K(f) fixed point (docs/model.md, "Natural frequencies with frequency-dependent pads").
pub fn natural_frequencies(track: &Track, s: &ModeSettings) -> Result<ModesResult, ModesError> {
    let rail = FiniteRail::new(track, s);
    if rail.dof_count() < s.count {
        return Err(ModesError::TooFewDofs {
            dofs: rail.dof_count(),
            count: s.count,
        });
    }
    let (k0, k) = track.pad.effective_k0_and_exponent();
    let f0 = track.pad.f0_hz;
    let stiffness = |f: f64| storage_law(k0, f0, k, f);
    let mut constant_hz = Vec::with_capacity(s.count);
    let mut frequency_dependent_hz = Vec::with_capacity(s.count);
    let mut iterations = Vec::with_capacity(s.count);
    for i in 0..s.count {
        let mut f = f0;
        let mut it = 0;
        loop {
            it += 1;
            let f_new = rail.frequency_hz(stiffness(f), i);
            if it == 1 {
                constant_hz.push(f_new);
            }
            let change = (f_new - f).abs();
            f = f_new;
            if change < s.tolerance_hz {
                break;
            }
            if it >= s.max_iterations {
                return Err(ModesError::NotConverged {
                    mode: i + 1,
                    iterations: it,
                    change_hz: change,
                });
            }
        }
        frequency_dependent_hz.push(f);
        iterations.push(it);
    }
    let uniform_mode_hz = track.uniform_mode_hz(k0);
    Ok(ModesResult {
        constant_hz,
        frequency_dependent_hz,
        iterations,
        uniform_mode_hz,
        uniform_mode_fixed_point_hz: uniform_fixed_point_hz(uniform_mode_hz, f0, k),
        pinned_pinned_hz: track.pinned_pinned_hz(),
    })
}

/// Closed-form fixed point of f = f_c (f/f0)^{k/2}: f* = (f_c f0^{−k/2})^{1/(1−k/2)} (Hz).
/// Valid when f* ≥ f0 (the law is clamped below f0).
pub fn uniform_fixed_point_hz(f_const_hz: f64, f0_hz: f64, exponent: f64) -> f64 {
    let h = exponent / 2.0;
    let f = (f_const_hz * f0_hz.powf(-h)).powf(1.0 / (1.0 - h));
    if f < f0_hz { f_const_hz } else { f }
}
