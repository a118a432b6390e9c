//! The semi-infinite chain of identical spans at one frequency: its boundary stiffness K_R
//! (closed form from the two decaying propagation constants, or doubling), the one-span
//! propagator P_R and its powers (docs/model.md, "Semi-infinite chains", "One-span
//! propagators").

use super::TrackError;
use crate::model::lanes::{Cx, Mask, Mat2, Real, csqrt};
use crate::model::linalg::{M2, TwoPort, inv2, max_abs};

/// Most doubling steps tried (2⁹⁰ spans: beyond any decay length the floor on the
/// loss factor allows).
pub(super) const MAX_DOUBLING_STEPS: usize = 90;

/// K_R of the semi-infinite chain of identical two-ports by doubling (docs/model.md,
/// "Semi-infinite chains"). Returns (K_R, steps) or None if it did not converge in
/// `max_steps`.
///
/// For a reciprocal span (`ba = abᵀ`, symmetric `aa`, `bb`) the coupling blocks stay
/// transposes of each other (B = Aᵀ) and E, Eₛ stay symmetric, which halves the work.
pub fn doubling(span: &TwoPort, max_steps: usize) -> Option<(M2, usize)> {
    doubling_with_powers(span, max_steps, 0, None)
}

/// [`doubling`] that also records the span powers it passes through: after step k the
/// decimated chain consists of identical blocks of 2^k spans, whose two-port is
/// (aa, ab, bb) = (Eₛ, A, E − Eₛ). `powers[k]` receives the 2^k-span two-port for
/// k = 0 … max(steps, `min_powers` − 1), iterating past convergence if needed.
pub fn doubling_with_powers(
    span: &TwoPort,
    max_steps: usize,
    min_powers: usize,
    mut powers: Option<&mut Vec<TwoPort>>,
) -> Option<(M2, usize)> {
    let mut es = span.aa;
    let mut e = span.aa + span.bb;
    let mut a = span.ab;
    if let Some(p) = powers.as_deref_mut() {
        p.clear();
        p.push(*span);
    }
    let mut converged = None;
    for step in 1..=max_steps {
        let g = inv2(&e)?;
        let ag = a * g; // A G
        let ga = g * a; // G A
        let agb = sym_product(&ag, &a); // A G Aᵀ
        let bga = sym_product_t(&a, &ga); // Aᵀ G A
        es -= agb;
        e -= agb + bga;
        a = -(ag * a);
        if let Some(p) = powers.as_deref_mut() {
            p.push(TwoPort {
                aa: es,
                ab: a,
                ba: a.transpose(),
                bb: e - es,
            });
        }
        let tol = 1e-15 * max_abs(&e);
        if converged.is_none() && max_abs(&a) < tol {
            converged = Some((es, step));
        }
        if let Some(done) = converged
            && step + 1 >= min_powers
        {
            return Some(done);
        }
    }
    converged
}

/// X Yᵀ for a product known to be symmetric (upper triangle computed).
#[inline]
fn sym_product(x: &M2, y: &M2) -> M2 {
    let p00 = x[(0, 0)] * y[(0, 0)] + x[(0, 1)] * y[(0, 1)];
    let p01 = x[(0, 0)] * y[(1, 0)] + x[(0, 1)] * y[(1, 1)];
    let p11 = x[(1, 0)] * y[(1, 0)] + x[(1, 1)] * y[(1, 1)];
    M2::new(p00, p01, p01, p11)
}

/// Xᵀ Y for a product known to be symmetric (upper triangle computed).
#[inline]
fn sym_product_t(x: &M2, y: &M2) -> M2 {
    let p00 = x[(0, 0)] * y[(0, 0)] + x[(1, 0)] * y[(1, 0)];
    let p01 = x[(0, 0)] * y[(0, 1)] + x[(1, 0)] * y[(1, 1)];
    let p11 = x[(0, 1)] * y[(0, 1)] + x[(1, 1)] * y[(1, 1)];
    M2::new(p00, p01, p01, p11)
}

/// A two-port per lane (blocks as in [`TwoPort`]).
#[derive(Clone, Copy, Debug)]
pub struct Tp<R: Real> {
    pub aa: Mat2<R>,
    pub ab: Mat2<R>,
    pub ba: Mat2<R>,
    pub bb: Mat2<R>,
}

impl<R: Real> Tp<R> {
    /// Lane `i` as a two-port.
    pub fn lane(&self, i: usize) -> TwoPort {
        TwoPort {
            aa: self.aa.lane(i),
            ab: self.ab.lane(i),
            ba: self.ba.lane(i),
            bb: self.bb.lane(i),
        }
    }

    /// From a two-port (every lane alike; tests and the scalar API).
    pub fn splat(t: &TwoPort) -> Self {
        Tp {
            aa: Mat2::from_fn(|_| t.aa),
            ab: Mat2::from_fn(|_| t.ab),
            ba: Mat2::from_fn(|_| t.ba),
            bb: Mat2::from_fn(|_| t.bb),
        }
    }
}

/// K_R from the two right-decaying propagation constants, without iteration.
///
/// Waves u_n = μⁿφ of the chain satisfy (K_ba + μE + μ²K_ab)φ = 0, E = K_aa + K_bb; its
/// determinant is palindromic (c₀ = c₄, c₁ = c₃), so ν = μ + 1/μ solves the quadratic
/// c₀ν² + c₁ν + c₂ − 2c₀ = 0 and each ν gives the pair μ, 1/μ, of which |μ| < 1 decays
/// to the right. The propagator P_R has exactly these eigenvalues, so by Cayley–Hamilton
/// P² = sP − pI (s = μ₁ + μ₂, p = μ₁μ₂), which turns the quadratic matrix equation
/// K_ba + E P + K_ab P² = 0 into the linear one (E + sK_ab) P = pK_ab − K_ba; then
/// K_R = K_aa + K_ab P. Only s and p enter, so a degenerate pair μ₁ ≈ μ₂ is harmless.
///
/// Returns K_R and the lanes where the linear system is singular or K_R not finite.
#[inline(always)]
pub fn closed_form_lanes<R: Real>(span: &Tp<R>) -> (Mat2<R>, R::Mask) {
    let a = &span.ab;
    let e = span.aa.add(&span.bb);
    let c0 = a.a * a.d - a.b * a.c;
    let c1 = a.a * e.d + e.a * a.d - e.b * (a.c + a.b);
    let c2 = a.a * a.d * 2.0 + e.a * e.d - a.c * a.c - e.b * e.b - a.b * a.b;
    // Stable roots of c0 ν² + c1 ν + (c2 − 2c0) = 0.
    let cc = c2 - c0 * 2.0;
    let disc = csqrt(c1 * c1 - c0 * cc * 4.0);
    let (plus, minus) = (c1 + disc, c1 - disc);
    let q = Cx::select(plus.l1_norm().ge(minus.l1_norm()), plus, minus) * -0.5;
    // Decaying root of μ² − νμ + 1 = 0: the other root is the larger, computed stably.
    let decaying = |nu: Cx<R>| {
        let d = csqrt(nu * nu - 4.0);
        let (plus, minus) = (nu + d, nu - d);
        (Cx::select(plus.l1_norm().ge(minus.l1_norm()), plus, minus) * 0.5).inv()
    };
    let (mu1, mu2) = (decaying(q / c0), decaying(cc / q));
    let s = mu1 + mu2;
    let p = mu1 * mu2;
    let m = e.add(&a.scale(s));
    let n = a.scale(p).sub(&span.ba);
    let (g, singular) = m.inv();
    let k = span.aa.add(&a.mul(&g.mul(&n)));
    let off = (k.b + k.c) * 0.5;
    let k = Mat2::new(k.a, off, off, k.d);
    (k, singular.or(k.is_finite().not()))
}

/// Riccati residual accepted from the closed form, relative to ‖K_R‖ (its round-off is
/// ~1e-14; the invariant tests ask 1e-10).
const CLOSED_FORM_RESIDUAL: f64 = 1e-11;

/// K_R and P_R of the semi-infinite chain of `span`s by the closed form, and the lanes
/// where it is not accepted. Accepted if it is a fixed point of the Riccati map
/// K ↦ K_aa + K_ab P(K), P(K) = −(K_bb + K)⁻¹K_ba, to [`CLOSED_FORM_RESIDUAL`], and
/// passive (Im K_R positive semidefinite to 1e-9 relative: a growing wave picked by
/// mistake where |μ| ≈ 1 radiates power *out* of the chain, an O(1) violation).
#[inline(always)]
pub fn semi_infinite_lanes<R: Real>(span: &Tp<R>) -> (Mat2<R>, Mat2<R>, R::Mask) {
    let (k, bad) = closed_form_lanes(span);
    let (g, singular) = span.bb.add(&k).inv();
    let p = g.mul(&span.ba).neg();
    let res = span.aa.add(&span.ab.mul(&p)).sub(&k);
    let scale = k.max_abs();
    let tol = scale * 1e-9;
    let (i00, i01, i11) = (k.a.im, k.b.im, k.d.im);
    let passive = i00
        .ge(-tol)
        .and(i11.ge(-tol))
        .and((i00 * i11 - i01 * i01).ge(-(tol * scale)));
    let accepted = res.max_abs().le(scale * CLOSED_FORM_RESIDUAL).and(passive);
    (k, p, accepted.not().or(bad).or(singular))
}

/// [`closed_form_lanes`] for one two-port.
pub fn closed_form_k_right(span: &TwoPort) -> Option<M2> {
    let (k, bad) = closed_form_lanes::<f64>(&Tp::splat(span));
    (!bad).then(|| k.lane(0))
}

/// K_R and P_R of the semi-infinite chain of `span`s: the closed form
/// ([`semi_infinite_lanes`]) where it is accepted, doubling otherwise. Returns (K_R, P_R,
/// doubling steps, 0 if the closed form was accepted).
pub fn semi_infinite(span: &TwoPort, freq_hz: f64) -> Result<(M2, M2, usize), TrackError> {
    let (k, p, rejected) = semi_infinite_lanes::<f64>(&Tp::splat(span));
    if !rejected {
        return Ok((k.lane(0), p.lane(0), 0));
    }
    let (k, steps) =
        doubling(span, MAX_DOUBLING_STEPS).ok_or(TrackError::NotConverged { freq_hz })?;
    let g = inv2(&(span.bb + k)).ok_or(TrackError::Singular {
        freq_hz,
        what: "semi-infinite chain",
    })?;
    Ok((k, -(g * span.ba), steps))
}

/// Mirror image T M T, T = diag(1, −1) (θ̂ changes sign under x → −x).
#[inline]
pub fn mirror(m: &M2) -> M2 {
    M2::new(m[(0, 0)], -m[(0, 1)], -m[(1, 0)], m[(1, 1)])
}

/// Pⁿ for a 2×2 propagator, as αP + βI (Cayley–Hamilton: P² = sP − dI, s = tr P,
/// d = det P) with (α, β) found by binary powering of such pairs: O(log n) scalar
/// operations. With |eig P| < 1 every intermediate decays, so nothing grows that could
/// swamp the result.
#[inline(always)]
pub fn matrix_power_lanes<R: Real>(p: &Mat2<R>, n: u64) -> Mat2<R> {
    match n {
        0 => Mat2::identity(),
        1 => *p,
        _ => {
            let s = p.a + p.d;
            let d = p.a * p.d - p.b * p.c;
            // (a P + b I)(c P + e I) = (a c s + a e + b c) P + (b e − a c d) I.
            let mul = |(a, b): (Cx<R>, Cx<R>), (c, e): (Cx<R>, Cx<R>)| {
                let ac = a * c;
                (ac * s + a * e + b * c, b * e - ac * d)
            };
            let mut result = (Cx::zero(), Cx::real(1.0));
            let mut base = (Cx::real(1.0), Cx::zero());
            let mut k = n;
            while k > 0 {
                if k & 1 == 1 {
                    result = mul(result, base);
                }
                k >>= 1;
                if k > 0 {
                    base = mul(base, base);
                }
            }
            let (alpha, beta) = result;
            let pa = p.scale(alpha);
            Mat2::new(pa.a + beta, pa.b, pa.c, pa.d + beta)
        }
    }
}

/// [`matrix_power_lanes`] for one matrix.
pub fn matrix_power(p: &M2, n: u64) -> M2 {
    matrix_power_lanes::<f64>(&Mat2::from_fn(|_| *p), n).lane(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::C64;

    /// Cayley–Hamilton powers against plain repeated multiplication (independent
    /// arithmetic), for a non-normal propagator with eigenvalues 0.9 and 0.2i: agree to
    /// round-off (1e-13 relative to ‖P‖ⁿ-scale entries over 1…40 steps).
    #[test]
    fn matrix_power_matches_repeated_products() {
        let c = |re, im| C64::new(re, im);
        let x = M2::new(c(1.0, 0.2), c(3.0, 0.0), c(-0.5, 0.1), c(2.0, -1.0));
        let d = M2::new(c(0.9, 0.0), c(0.0, 0.0), c(0.0, 0.0), c(0.0, 0.2));
        let p = x * d * inv2(&x).unwrap();
        let mut direct = M2::identity();
        for n in 0..=40u64 {
            let cayley = matrix_power(&p, n);
            let err = max_abs(&(cayley - direct));
            assert!(
                err <= 1e-13 * max_abs(&direct).max(1e-3),
                "n = {n}: {err:e}"
            );
            direct *= p;
        }
    }
}
