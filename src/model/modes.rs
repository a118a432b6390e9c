//! Natural frequencies of a finite rail on discrete supports with the frequency-dependent
//! pad stiffness, found by fixed-point iteration (docs/model.md, "Natural frequencies with frequency-dependent pads").
//!
//! The undamped eigenproblem (K_FE + K_b + K·P) φ = ω² M φ — rail, the optional sleeper
//! DOFs on their foundation springs K_b, pads P scaled by K — is banded, so eigenvalue i is
//! found from Sturm counts: the number of negative pivots of the banded LDLᵀ of (A − λM)
//! equals the number of eigenvalues below λ (Sylvester's law of inertia). Counts isolate the
//! eigenvalue, regula falsi on the determinant (from the same factorisation) converges on
//! it, and each fixed-point pass starts from a bracket predicted from the mode's previous
//! passes. That costs O(n·b²) per factorisation and a few factorisations per pass.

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

/// The finite rail's banded matrices: K_FE plus the constant foundation springs (`k`), the
/// pattern of the frequency-dependent pad springs (`p`, so that the stiffness is k + K·p for
/// pad stiffness K) and the mass (`m`). With a sleeper layer every support adds one sleeper
/// DOF (mass M_s on the foundation spring k_b, joined to the rail node by the pad), numbered
/// right after the rotation of its rail node, which keeps the half-bandwidth at 4 (3 without
/// sleepers).
#[derive(Clone, Debug)]
pub struct FiniteRail {
    n: usize,
    /// Half-bandwidth (3 rail only, 4 with sleeper DOFs).
    bw: usize,
    /// Lower bands (offsets 0..=4): entry (i, i−d) at [i][d].
    k: Vec<[f64; 5]>,
    p: Vec<[f64; 5]>,
    m: Vec<[f64; 5]>,
    /// Sleeper DOF of every support (empty without a sleeper layer).
    sleepers: Vec<usize>,
}

/// Half-bandwidth of the rail-only matrices.
const BW: usize = 3;

/// Inertia and determinant of the banded LDLᵀ of A(K) − λM.
#[derive(Clone, Copy, Debug)]
struct Pivots {
    /// Negative pivots = eigenvalues below λ (Sylvester's law of inertia).
    negatives: usize,
    /// ln |det(A − λM)|.
    log_abs_det: f64,
}

impl FiniteRail {
    pub fn new(track: &Track, s: &ModeSettings) -> Self {
        let l = track.spacing_m;
        let ne = s.elements_per_span.max(1);
        let elements = s.spans * ne;
        let le = l / ne as f64;
        let nodes = elements + 1;
        let support_nodes: Vec<usize> = match s.boundary {
            // Supports at (i + ½) l: node i·ne + ne/2 (ne even) — use the nearest node.
            Boundary::FreeOverhang => (0..s.spans).map(|i| i * ne + ne / 2).collect(),
            Boundary::SupportedEnds => (0..=s.spans).map(|i| i * ne).collect(),
        };
        let sleeper = track.sleeper;
        // First DOF of every node: [z, θ̂] and, at a support with a sleeper layer, the sleeper.
        let mut first = Vec::with_capacity(nodes + 1);
        let mut next = 0;
        let mut is_support = vec![false; nodes];
        for &sn in &support_nodes {
            is_support[sn] = true;
        }
        for supported in &is_support {
            first.push(next);
            next += 2 + usize::from(sleeper.is_some() && *supported);
        }
        let n = next;
        let el = Element::new(le, track.mass_per_length(), l);
        let ei = track.bending_stiffness();
        let (ke, me) = (el.unit_stiffness(), el.mass());
        let mut k = vec![[0.0; 5]; n];
        let mut p = vec![[0.0; 5]; n];
        let mut m = vec![[0.0; 5]; n];
        let dof = |e: usize, r: usize| first[e + r / 2] + r % 2;
        for e in 0..elements {
            for r in 0..4 {
                for c in 0..=r {
                    let (i, j) = (dof(e, r), dof(e, c));
                    k[i][i - j] += ei * ke[r][c];
                    m[i][i - j] += me[r][c];
                }
            }
        }
        let supports: Vec<usize> = support_nodes.iter().map(|&sn| first[sn]).collect();
        let mut sleepers = Vec::new();
        for &z in &supports {
            p[z][0] += 1.0;
            if let Some(sl) = sleeper {
                let s_dof = z + 2;
                sleepers.push(s_dof);
                p[s_dof][0] += 1.0;
                p[s_dof][2] -= 1.0;
                k[s_dof][0] += sl.foundation_stiffness_n_per_m;
                m[s_dof][0] += sl.mass_kg;
            }
        }
        FiniteRail {
            n,
            bw: if sleeper.is_some() { 4 } else { BW },
            k,
            p,
            m,
            sleepers,
        }
    }

    pub fn dof_count(&self) -> usize {
        self.n
    }

    /// Whether the sleeper layer's DOFs are part of the model.
    pub fn has_sleepers(&self) -> bool {
        !self.sleepers.is_empty()
    }

    /// Number of eigenvalues ω² < `lambda` with every pad stiffness `support_n_per_m`.
    pub fn count_below(&self, support_n_per_m: f64, lambda: f64) -> usize {
        self.pivots::<false>(support_n_per_m, lambda).negatives
    }

    /// Banded LDLᵀ of k + K·p − λm, row by row, keeping only the last `bw` rows of L;
    /// with `DET` also ln |det|. Zero pivots are replaced by the smallest positive number.
    fn pivots<const DET: bool>(&self, pad_n_per_m: f64, lambda: f64) -> Pivots {
        match self.bw {
            3 => self.pivots_banded::<3, DET>(pad_n_per_m, lambda),
            _ => self.pivots_banded::<4, DET>(pad_n_per_m, lambda),
        }
    }

    #[inline(always)]
    fn pivots_banded<const B: usize, const DET: bool>(&self, kk: f64, lambda: f64) -> Pivots {
        // Ring of the last B+1 rows: lr[i % R][d] = L[i][i−d], dv[i % R] = d_i.
        const R: usize = 5;
        let mut lr = [[0.0f64; 5]; R];
        let mut dv = [0.0f64; R];
        let mut negatives = 0;
        let mut log_abs_det = 0.0;
        let mut prod = 1.0f64;
        for i in 0..self.n {
            let (ki, pi, mi) = (&self.k[i], &self.p[i], &self.m[i]);
            let top = B.min(i);
            let mut li = [0.0f64; 5];
            let mut di = ki[0] + kk * pi[0] - lambda * mi[0];
            // Columns j = i − d in increasing order (d decreasing).
            for d in (1..=top).rev() {
                let j = i - d;
                let mut u = ki[d] + kk * pi[d] - lambda * mi[d];
                let lj = &lr[j % R];
                for dk in d + 1..=top {
                    u -= li[dk] * dv[(i - dk) % R] * lj[dk - d];
                }
                let l = u / dv[j % R];
                li[d] = l;
                di -= l * u;
            }
            if di == 0.0 {
                di = f64::MIN_POSITIVE;
            }
            if di < 0.0 {
                negatives += 1;
            }
            if DET {
                prod *= di.abs();
                if !(1e-150..=1e150).contains(&prod) {
                    log_abs_det += prod.ln();
                    prod = 1.0;
                }
            }
            lr[i % R] = li;
            dv[i % R] = di;
        }
        if DET {
            log_abs_det += prod.ln();
        }
        Pivots {
            negatives,
            log_abs_det,
        }
    }

    /// The `index`-th (0-based) natural frequency in Hz with pad stiffness K, by plain
    /// bisection on Sturm counts to 1e-12 relative in ω² (the reference the fast path of
    /// [`natural_frequencies`] is tested against).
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

    /// Eigenvalue `index` (ω², rad²/s²) with pad stiffness `kk`, searched from the bracket
    /// `[lo, hi]` (count(lo) ≤ index < count(hi) is checked and repaired by growing).
    /// Bisection on Sturm counts until the bracket holds this eigenvalue alone, then the
    /// Illinois variant of regula falsi on det(A − λM), whose side is decided by the count
    /// (never by the sign of a rounded determinant), to the same 1e-12 relative bracket
    /// as [`frequency_hz`](Self::frequency_hz). A (near-)multiple eigenvalue that never
    /// separates ends as plain bisection.
    fn eigenvalue(&self, kk: f64, index: usize, mut lo: f64, mut hi: f64) -> f64 {
        let mut c_lo = self.count_below(kk, lo);
        while c_lo > index && lo > 0.0 {
            hi = lo;
            lo = if lo < 1.0 { 0.0 } else { 0.5 * lo };
            c_lo = self.count_below(kk, lo);
        }
        let mut c_hi = self.count_below(kk, hi);
        while c_hi <= index {
            lo = hi;
            c_lo = c_hi;
            hi = if hi <= 0.0 {
                (2.0 * PI * 100.0_f64).powi(2)
            } else {
                2.0 * hi
            };
            c_hi = self.count_below(kk, hi);
        }
        // Isolate.
        while (c_lo != index || c_hi != index + 1) && hi - lo > 1e-12 * hi {
            let mid = 0.5 * (lo + hi);
            let c = self.count_below(kk, mid);
            if c > index {
                hi = mid;
                c_hi = c;
            } else {
                lo = mid;
                c_lo = c;
            }
        }
        if hi - lo <= 1e-12 * hi {
            return 0.5 * (lo + hi);
        }
        // Regula falsi on g(λ) = det(A − λM), g(lo) and g(hi) of opposite sign.
        let mut l_lo = self.pivots::<true>(kk, lo).log_abs_det;
        let mut l_hi = self.pivots::<true>(kk, hi).log_abs_det;
        let mut kept_lo = 0u8;
        let mut kept_hi = 0u8;
        while hi - lo > 1e-12 * hi {
            // Root of the chord: lo + (hi − lo)·|g_lo|/(|g_lo| + |g_hi|).
            let t = 1.0 / (1.0 + (l_hi - l_lo).exp());
            let tol = 0.3e-12 * hi;
            let x = (lo + (hi - lo) * t).clamp(lo + tol, hi - tol);
            let pv = self.pivots::<true>(kk, x);
            if pv.negatives > index {
                hi = x;
                l_hi = pv.log_abs_det;
                kept_hi = 0;
                kept_lo += 1;
                if kept_lo >= 2 {
                    l_lo -= std::f64::consts::LN_2;
                }
            } else {
                lo = x;
                l_lo = pv.log_abs_det;
                kept_lo = 0;
                kept_hi += 1;
                if kept_hi >= 2 {
                    l_hi -= std::f64::consts::LN_2;
                }
            }
        }
        0.5 * (lo + hi)
    }
}

/// ω² (rad²/s²) of `f_hz`.
fn omega_sq(f_hz: f64) -> f64 {
    (2.0 * PI * f_hz).powi(2)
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
    // ω² of the previous mode with K0: a lower bound of this mode's (count ≤ index there).
    let mut previous_constant = 0.0;
    for i in 0..s.count {
        let mut f = f0;
        let mut it = 0;
        // (K, ω²) of this mode's last two passes, for the warm bracket of the next one.
        let mut last: Option<(f64, f64)> = None;
        let mut before: Option<(f64, f64)> = None;
        loop {
            it += 1;
            let kk = stiffness(f);
            let (lo, hi) = warm_bracket(kk, last, before, previous_constant);
            let lambda = rail.eigenvalue(kk, i, lo, hi);
            let f_new = lambda.sqrt() / (2.0 * PI);
            if it == 1 {
                constant_hz.push(f_new);
                previous_constant = lambda;
            }
            before = last;
            last = Some((kk, lambda));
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

/// Bracket [lo, hi] of ω² for the next pass of one mode at pad stiffness `kk`, from that
/// mode's last two passes (K, ω²). A(K) = B + K·P with B, P ⪰ 0, so A(cK) lies between
/// min(1, c)·A(K) and max(1, c)·A(K) and every eigenvalue between the same multiples of its
/// value at K: a rigorous bracket from one pass. From two passes the eigenvalue is
/// extrapolated linearly in K and bracketed by the size of its last change times the ratio
/// of the stiffness steps (the iteration contracts, so the curvature term is far smaller);
/// [`FiniteRail::eigenvalue`] widens any bracket that misses.
fn warm_bracket(
    kk: f64,
    last: Option<(f64, f64)>,
    before: Option<(f64, f64)>,
    lower_bound: f64,
) -> (f64, f64) {
    match (last, before) {
        (Some((k1, l1)), Some((k0, l0))) if k1 != k0 => {
            let slope = (l1 - l0) / (k1 - k0);
            let guess = l1 + slope * (kk - k1);
            let ratio = ((kk - k1) / (k1 - k0)).abs();
            let w = ((l1 - l0).abs() * ratio).max(1e-10 * guess);
            ((guess - w).max(0.0), guess + w)
        }
        (Some((k1, l1)), _) => {
            let c = kk / k1;
            (
                l1 * c.min(1.0) * (1.0 - 1e-12),
                l1 * c.max(1.0) * (1.0 + 1e-12),
            )
        }
        _ => (lower_bound, 1.5 * lower_bound.max(omega_sq(50.0))),
    }
}

/// Closed-form fixed point of f = f_c (f/f0)^{k/2}: f* = (f_c f0^{−k/2})^{1/(1−k/2)} (Hz).
/// Valid when f* ≥ f0 (the law is clamped below f0).
pub fn uniform_fixed_point_hz(f_const_hz: f64, f0_hz: f64, exponent: f64) -> f64 {
    let h = exponent / 2.0;
    let f = (f_const_hz * f0_hz.powf(-h)).powf(1.0 / (1.0 - h));
    if f < f0_hz { f_const_hz } else { f }
}
