//! Natural frequencies of a finite rail on discrete supports with the frequency-dependent
//! pad stiffness, found by fixed-point iteration (docs/model.md, "Natural frequencies with frequency-dependent pads").
//!
//! The undamped eigenproblem (K_FE + K_b + K·P) φ = ω² M φ — rail, the optional sleeper
//! DOFs on their foundation springs K_b, pads P scaled by K — is banded. A Sturm count, the
//! number of negative pivots of the banded LDLᵀ of (A − λM), equals the number of
//! eigenvalues below λ (Sylvester's law of inertia). A mode's first pass isolates its
//! eigenvalue by counts and converges on it by regula falsi on the determinant; every later
//! pass runs shift-invert Rayleigh-quotient iteration from the previous pass's eigenvector
//! (`shift_invert`) and keeps the result only if two Sturm counts certify its index, else
//! falls back to the bracketed root-finder. That costs O(n·b²) per factorisation: three or
//! four factorisations for a certified pass, about twenty for a bracketed one.

use super::pad::storage_law;
use super::track::{Element, Track};
use shift_invert::ShiftInvert;
use std::f64::consts::PI;

mod shift_invert;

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

    /// xᵀ S x for one of the symmetric banded matrices `s` (lower bands).
    fn quadratic_form(&self, s: &[[f64; 5]], x: &[f64]) -> f64 {
        let mut sum = 0.0;
        for i in 0..self.n {
            let mut off = 0.0;
            for d in 1..=self.bw.min(i) {
                off += s[i][d] * x[i - d];
            }
            sum += x[i] * (s[i][0] * x[i] + 2.0 * off);
        }
        sum
    }

    /// out = M x.
    fn mass_times(&self, x: &[f64], out: &mut [f64]) {
        let (n, bw, m) = (self.n, self.bw, &self.m);
        for i in 0..n {
            let mut v = m[i][0] * x[i];
            for d in 1..=bw.min(i) {
                v += m[i][d] * x[i - d];
            }
            for d in 1..=bw.min(n - 1 - i) {
                v += m[i + d][d] * x[i + d];
            }
            out[i] = v;
        }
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
    fn eigenvalue(
        &self,
        kk: f64,
        index: usize,
        lo: f64,
        hi: f64,
        factorisations: &mut usize,
    ) -> f64 {
        let used = std::cell::Cell::new(0usize);
        let pivots = |lambda: f64, det: bool| {
            used.set(used.get() + 1);
            if det {
                self.pivots::<true>(kk, lambda)
            } else {
                self.pivots::<false>(kk, lambda)
            }
        };
        let count = |lambda: f64| pivots(lambda, false).negatives;
        let lambda = bracketed_eigenvalue(index, lo, hi, count, pivots);
        *factorisations += used.get();
        lambda
    }
}

/// The root-finder of [`FiniteRail::eigenvalue`] on its count and pivot functions.
fn bracketed_eigenvalue(
    index: usize,
    mut lo: f64,
    mut hi: f64,
    count: impl Fn(f64) -> usize,
    pivots: impl Fn(f64, bool) -> Pivots,
) -> f64 {
    let mut c_lo = count(lo);
    while c_lo > index && lo > 0.0 {
        hi = lo;
        lo = if lo < 1.0 { 0.0 } else { 0.5 * lo };
        c_lo = count(lo);
    }
    let mut c_hi = count(hi);
    while c_hi <= index {
        lo = hi;
        c_lo = c_hi;
        hi = if hi <= 0.0 {
            (2.0 * PI * 100.0_f64).powi(2)
        } else {
            2.0 * hi
        };
        c_hi = count(hi);
    }
    // Isolate.
    while (c_lo != index || c_hi != index + 1) && hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        let c = count(mid);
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
    let mut l_lo = pivots(lo, true).log_abs_det;
    let mut l_hi = pivots(hi, true).log_abs_det;
    let mut kept_lo = 0u8;
    let mut kept_hi = 0u8;
    while hi - lo > 1e-12 * hi {
        // Root of the chord: lo + (hi − lo)·|g_lo|/(|g_lo| + |g_hi|).
        let t = 1.0 / (1.0 + (l_hi - l_lo).exp());
        let tol = 0.3e-12 * hi;
        let x = (lo + (hi - lo) * t).clamp(lo + tol, hi - tol);
        let pv = pivots(x, true);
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

/// ω² (rad²/s²) of `f_hz`.
fn omega_sq(f_hz: f64) -> f64 {
    (2.0 * PI * f_hz).powi(2)
}

/// Natural frequencies with constant K0 and with the K(f) fixed point (docs/model.md, "Natural frequencies with frequency-dependent pads").
pub fn natural_frequencies(track: &Track, s: &ModeSettings) -> Result<ModesResult, ModesError> {
    natural_frequencies_with_stats(track, s).map(|(result, _)| result)
}

/// How the passes of a natural-frequency analysis were solved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolverStats {
    /// Passes solved by shift-invert Rayleigh-quotient iteration from the previous pass's
    /// eigenvector and accepted by their Sturm certificate.
    pub certified_passes: usize,
    /// Passes solved by the Sturm-isolated regula falsi: every mode's first pass (no
    /// eigenvector yet) and every pass whose Rayleigh-quotient result failed the certificate.
    pub bracketed_passes: usize,
    /// Banded LDLᵀ factorisations in all (Sturm counts included).
    pub factorisations: usize,
}

/// [`natural_frequencies`] and how its passes were solved.
pub fn natural_frequencies_with_stats(
    track: &Track,
    s: &ModeSettings,
) -> Result<(ModesResult, SolverStats), ModesError> {
    let rail = FiniteRail::new(track, s);
    if rail.dof_count() < s.count {
        return Err(ModesError::TooFewDofs {
            dofs: rail.dof_count(),
            count: s.count,
        });
    }
    let (k0, k) = track.pad.effective_k0_and_exponent();
    let f0 = track.pad.f0_hz;
    let (passes, stats) = fixed_points(&rail, |f| storage_law(k0, f0, k, f), f0, s)?;
    let uniform_mode_hz = track.uniform_mode_hz(k0);
    Ok((
        ModesResult {
            constant_hz: passes.constant_hz,
            frequency_dependent_hz: passes.frequency_dependent_hz,
            iterations: passes.iterations,
            uniform_mode_hz,
            uniform_mode_fixed_point_hz: uniform_fixed_point_hz(uniform_mode_hz, f0, k),
            pinned_pinned_hz: track.pinned_pinned_hz(),
        },
        stats,
    ))
}

/// Per-mode results of the fixed-point iteration.
struct FixedPoints {
    constant_hz: Vec<f64>,
    frequency_dependent_hz: Vec<f64>,
    iterations: Vec<usize>,
}

/// The fixed point f = f_i(K(f)) of the first `s.count` modes, starting at f = `f0_hz`
/// (whose stiffness is the constant K0). Each pass after a mode's first starts RQI from the
/// previous pass's eigenvector and keeps its result only with a passing Sturm certificate;
/// the first pass and any rejected one use the Sturm-isolated regula falsi from the warm
/// bracket, then one inverse-iteration step for the eigenvector of the next pass.
fn fixed_points(
    rail: &FiniteRail,
    stiffness: impl Fn(f64) -> f64,
    f0_hz: f64,
    s: &ModeSettings,
) -> Result<(FixedPoints, SolverStats), ModesError> {
    let mut out = FixedPoints {
        constant_hz: Vec::with_capacity(s.count),
        frequency_dependent_hz: Vec::with_capacity(s.count),
        iterations: Vec::with_capacity(s.count),
    };
    let mut stats = SolverStats::default();
    let mut solver = ShiftInvert::new(rail);
    let mut x = vec![0.0; rail.dof_count()];
    // ω² of the previous mode with K0: a lower bound of this mode's (count ≤ index there).
    let mut previous_constant = 0.0;
    for i in 0..s.count {
        let mut f = f0_hz;
        let mut it = 0;
        let mut have_vector = false;
        // (K, ω²) of this mode's last two passes, for the warm bracket of a bracketed pass.
        let mut last: Option<(f64, f64)> = None;
        let mut before: Option<(f64, f64)> = None;
        loop {
            it += 1;
            let kk = stiffness(f);
            let certified = if have_vector {
                solver.rayleigh(rail, kk, i, &mut x)
            } else {
                None
            };
            let lambda = match certified {
                Some(lambda) => {
                    stats.certified_passes += 1;
                    lambda
                }
                None => {
                    stats.bracketed_passes += 1;
                    let (lo, hi) = warm_bracket(kk, last, before, previous_constant);
                    let lambda = rail.eigenvalue(kk, i, lo, hi, &mut stats.factorisations);
                    solver.inverse_iteration(rail, kk, lambda, &mut x);
                    have_vector = true;
                    lambda
                }
            };
            let f_new = lambda.sqrt() / (2.0 * PI);
            if it == 1 {
                out.constant_hz.push(f_new);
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
        out.frequency_dependent_hz.push(f);
        out.iterations.push(it);
    }
    stats.factorisations += solver.factorisations;
    Ok((out, stats))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pad::{Pad, PadDamping};
    use crate::model::track::{Rail, Track};

    /// The paper rail (l = 0.4284 m, K0 = 16 MN/m, k = 0.131 from f0 = 4 Hz).
    fn paper_track() -> Track {
        Track {
            rail: Rail {
                youngs_modulus_pa: 2.059e11,
                second_moment_m4: 3.217e-5,
                mass_per_length_kg_per_m: 60.64,
                loss_factor: 0.0,
            },
            generator: None,
            pad: Pad {
                k0_n_per_m: 1.6e7,
                f0_hz: 4.0,
                exponent: 0.131,
                damping: PadDamping::ViscousHysteretic {
                    viscous_n_s_per_m: 0.0,
                    loss_factor: 0.0,
                },
                temperature: None,
            },
            spacing_m: 0.4284,
            elements_per_span: 4,
            span_model: crate::model::track::SpanModel::Elements,
            sleeper: None,
        }
    }

    /// Two identical, uncoupled rails in one banded matrix: every eigenvalue is exactly
    /// double. The fast fixed point must return each one twice, equal to the plain
    /// bisection of that index within 1e-10 (both bracket ω² to 1e-12 relative).
    #[test]
    fn exactly_double_modes_are_each_found_twice() {
        let s = ModeSettings::default();
        let one = FiniteRail::new(&paper_track(), &s);
        let mut two = one.clone();
        two.n = 2 * one.n;
        for v in [&mut two.k, &mut two.p, &mut two.m] {
            let copy = v.clone();
            v.extend(copy);
        }
        let law = |f: f64| storage_law(1.6e7, 4.0, 0.131, f);
        let (fast, stats) = fixed_points(&two, law, 4.0, &s).unwrap();
        assert!(stats.certified_passes > 0, "{stats:?}");
        for i in 0..s.count {
            let mut f = 4.0;
            loop {
                let f_new = two.frequency_hz(law(f), i);
                let change = (f_new - f).abs();
                f = f_new;
                if change < s.tolerance_hz {
                    break;
                }
            }
            let got = fast.frequency_dependent_hz[i];
            assert!((got / f - 1.0).abs() < 1e-10, "mode {i}: {got} vs {f}");
            if i % 2 == 1 {
                let pair = fast.frequency_dependent_hz[i - 1];
                assert!(
                    (got / pair - 1.0).abs() < 1e-10,
                    "pair {i}: {got} vs {pair}"
                );
            }
        }
    }
}
