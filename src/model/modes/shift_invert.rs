//! Shift-invert Rayleigh-quotient iteration on the finite rail's banded pencil
//! (K_FE + K_b + K·P, M), every result certified by two Sturm counts (docs/model.md,
//! "Natural frequencies with frequency-dependent pads").
//!
//! A fixed-point pass changes the pad stiffness only a little, so the previous pass's
//! eigenvector is a good start: its Rayleigh quotient at the new stiffness is already close,
//! and RQI converges cubically — one or two banded LDLᵀ factorisations and solves per pass.
//! RQI converges to *some* eigenvalue near its start, not necessarily the wanted one, so the
//! result is accepted only if the Sturm counts at ρ(1 ∓ δ) show that eigenvalue `index` lies
//! in that bracket; otherwise the caller falls back to the Sturm-isolated regula falsi.

use super::FiniteRail;

/// Relative half-width δ of the Sturm certificate: eigenvalue `index` must lie in
/// [ρ(1 − δ), ρ(1 + δ)), a bracket of 1e-12 relative width, the width at which the plain
/// bisection stops.
pub(super) const CERTIFICATE_REL: f64 = 0.5e-12;
/// RQI stops once the residual bound η = ‖(A − σM)x‖_{M⁻¹} (x M-normalised) is below this
/// times ρ. Some eigenvalue lies within η of ρ and, by the Kato–Temple bound, within η²/gap:
/// 1e-9 gives ≤ 2e-15 relative for a relative gap of 5e-4 (the tightest cluster of the
/// test sets, the in-phase sleeper band), well inside the certificate.
const RESIDUAL_REL: f64 = 1e-9;
/// RQI steps before giving up on a start vector (a warm start needs one or two).
const MAX_STEPS: usize = 5;

/// Work vectors of the iteration (allocated once per analysis) and its factorisation count.
pub(super) struct ShiftInvert {
    /// Rows of the unit lower factor L (entry (i, i−d) at [i][d]) and the pivots D.
    l: Vec<[f64; 5]>,
    d: Vec<f64>,
    /// M·x, the solution y and M·y.
    b: Vec<f64>,
    y: Vec<f64>,
    my: Vec<f64>,
    /// Banded factorisations done (kept ones and Sturm counts alike).
    pub factorisations: usize,
}

impl ShiftInvert {
    pub fn new(rail: &FiniteRail) -> Self {
        let n = rail.n;
        ShiftInvert {
            l: vec![[0.0; 5]; n],
            d: vec![0.0; n],
            b: vec![0.0; n],
            y: vec![0.0; n],
            my: vec![0.0; n],
            factorisations: 0,
        }
    }

    /// Eigenvalue `index` (ω², rad²/s²) of the pencil at pad stiffness `kk` by RQI from the
    /// M-normalised vector `x` (overwritten with the new eigenvector estimate), or `None`
    /// if RQI did not converge or its eigenvalue failed the Sturm certificate.
    pub fn rayleigh(
        &mut self,
        rail: &FiniteRail,
        kk: f64,
        index: usize,
        x: &mut [f64],
    ) -> Option<f64> {
        let mut rho = rail.quadratic_form(&rail.k, x) + kk * rail.quadratic_form(&rail.p, x);
        let mut converged = false;
        for _ in 0..MAX_STEPS {
            if !(rho.is_finite() && rho > 0.0) {
                return None;
            }
            self.factor(rail, kk, rho);
            rail.mass_times(x, &mut self.b);
            self.solve(rail);
            rail.mass_times(&self.y, &mut self.my);
            let yy = dot(&self.y, &self.my);
            if !yy.is_finite() {
                // A−ρM is singular to working precision: ρ is an eigenvalue.
                converged = true;
                break;
            }
            if yy <= 0.0 {
                return None;
            }
            let norm = yy.sqrt();
            rho += dot(&self.y, &self.b) / yy;
            for (xi, yi) in x.iter_mut().zip(&self.y) {
                *xi = yi / norm;
            }
            if 1.0 / norm <= RESIDUAL_REL * rho {
                converged = true;
                break;
            }
        }
        if !converged || !(rho.is_finite() && rho > 0.0) {
            return None;
        }
        self.certify(rail, kk, index, rho).then_some(rho)
    }

    /// Whether the Sturm counts put eigenvalue `index` in [λ(1 − δ), λ(1 + δ)):
    /// count(lower) ≤ index < count(upper). A multiple eigenvalue passes for each of its
    /// indices; an eigenvalue of another index does not.
    pub fn certify(&mut self, rail: &FiniteRail, kk: f64, index: usize, lambda: f64) -> bool {
        self.factorisations += 2;
        rail.count_below(kk, lambda * (1.0 - CERTIFICATE_REL)) <= index
            && rail.count_below(kk, lambda * (1.0 + CERTIFICATE_REL)) > index
    }

    /// One step of inverse iteration at the shift `lambda` (an eigenvalue already found to
    /// 1e-12 relative) from a fixed pseudo-random start: `x` becomes the M-normalised
    /// eigenvector estimate, the other eigenvectors suppressed by ≈ 1e-12·λ/gap.
    pub fn inverse_iteration(&mut self, rail: &FiniteRail, kk: f64, lambda: f64, x: &mut [f64]) {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for xi in x.iter_mut() {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            *xi = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        // A shift on the eigenvalue to working precision overflows the solve: step off it.
        for shift in [lambda, lambda * (1.0 - 1e-10)] {
            self.factor(rail, kk, shift);
            rail.mass_times(x, &mut self.b);
            self.solve(rail);
            rail.mass_times(&self.y, &mut self.my);
            let yy = dot(&self.y, &self.my);
            if yy.is_finite() && yy > 0.0 {
                let norm = yy.sqrt();
                for (xi, yi) in x.iter_mut().zip(&self.y) {
                    *xi = yi / norm;
                }
                return;
            }
        }
        // Both shifts singular (cannot happen for a positive-definite M); keep the start,
        // M-normalised, and let the next pass's certificate decide.
        rail.mass_times(x, &mut self.b);
        let norm = dot(x, &self.b).sqrt();
        if norm.is_finite() && norm > 0.0 {
            x.iter_mut().for_each(|v| *v /= norm);
        }
    }

    /// Banded LDLᵀ of k + K·p − σm, stored for [`solve`](Self::solve). The same arithmetic,
    /// in the same order, as the Sturm count (zero pivots replaced by the smallest positive
    /// number).
    fn factor(&mut self, rail: &FiniteRail, kk: f64, sigma: f64) {
        self.factorisations += 1;
        match rail.bw {
            3 => self.factor_banded::<3>(rail, kk, sigma),
            _ => self.factor_banded::<4>(rail, kk, sigma),
        }
    }

    #[inline(always)]
    fn factor_banded<const B: usize>(&mut self, rail: &FiniteRail, kk: f64, sigma: f64) {
        let (l, d) = (&mut self.l, &mut self.d);
        for i in 0..rail.n {
            let (ki, pi, mi) = (&rail.k[i], &rail.p[i], &rail.m[i]);
            let top = B.min(i);
            let mut li = [0.0f64; 5];
            let mut di = ki[0] + kk * pi[0] - sigma * mi[0];
            for dd in (1..=top).rev() {
                let j = i - dd;
                let mut u = ki[dd] + kk * pi[dd] - sigma * mi[dd];
                let lj = &l[j];
                for dk in dd + 1..=top {
                    u -= li[dk] * d[i - dk] * lj[dk - dd];
                }
                let lv = u / d[j];
                li[dd] = lv;
                di -= lv * u;
            }
            if di == 0.0 {
                di = f64::MIN_POSITIVE;
            }
            l[i] = li;
            d[i] = di;
        }
    }

    /// y = (LDLᵀ)⁻¹ b with the stored factor.
    fn solve(&mut self, rail: &FiniteRail) {
        match rail.bw {
            3 => self.solve_banded::<3>(rail.n),
            _ => self.solve_banded::<4>(rail.n),
        }
    }

    #[inline(always)]
    fn solve_banded<const B: usize>(&mut self, n: usize) {
        let (l, d, b, y) = (&self.l, &self.d, &self.b, &mut self.y);
        for i in 0..n {
            let mut z = b[i];
            for dd in 1..=B.min(i) {
                z -= l[i][dd] * y[i - dd];
            }
            y[i] = z;
        }
        for i in 0..n {
            y[i] /= d[i];
        }
        for i in (0..n).rev() {
            let mut z = y[i];
            for dd in 1..=B.min(n - 1 - i) {
                z -= l[i + dd][dd] * y[i + dd];
            }
            y[i] = z;
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
