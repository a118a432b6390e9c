//! The semi-infinite chain of identical spans at one frequency: its boundary stiffness K_R
//! (closed form from the two decaying propagation constants, or doubling), the one-span
//! propagator P_R and its powers (docs/model.md, "Semi-infinite chains", "One-span
//! propagators").

use super::TrackError;
use crate::model::linalg::{C64, M2, TwoPort, csqrt, inv2, max_abs};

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
/// None where the linear system is singular or the result is not finite.
pub fn closed_form_k_right(span: &TwoPort) -> Option<M2> {
    let a = &span.ab;
    let e = span.aa + span.bb;
    let (a00, a01, a10, a11) = (a[(0, 0)], a[(0, 1)], a[(1, 0)], a[(1, 1)]);
    let (e00, e01, e11) = (e[(0, 0)], e[(0, 1)], e[(1, 1)]);
    let c0 = a00 * a11 - a01 * a10;
    let c1 = a00 * e11 + e00 * a11 - e01 * (a10 + a01);
    let c2 = 2.0 * a00 * a11 + e00 * e11 - a10 * a10 - e01 * e01 - a01 * a01;
    // Stable roots of c0 ν² + c1 ν + (c2 − 2c0) = 0.
    let cc = c2 - 2.0 * c0;
    let disc = csqrt(c1 * c1 - 4.0 * c0 * cc);
    let q = if (c1 + disc).l1_norm() >= (c1 - disc).l1_norm() {
        -(c1 + disc) * 0.5
    } else {
        -(c1 - disc) * 0.5
    };
    let nu = [q / c0, cc / q];
    // Decaying root of μ² − νμ + 1 = 0: the other root is the larger, computed stably.
    let decaying = |nu: C64| {
        let d = csqrt(nu * nu - 4.0);
        let big = if (nu + d).l1_norm() >= (nu - d).l1_norm() {
            (nu + d) * 0.5
        } else {
            (nu - d) * 0.5
        };
        1.0 / big
    };
    let (mu1, mu2) = (decaying(nu[0]), decaying(nu[1]));
    let s = mu1 + mu2;
    let p = mu1 * mu2;
    let m = e + a * s;
    let n = a * p - span.ba;
    let prop = inv2(&m)? * n;
    let k = span.aa + a * prop;
    let off = (k[(0, 1)] + k[(1, 0)]) * 0.5;
    let k = M2::new(k[(0, 0)], off, off, k[(1, 1)]);
    k.iter().all(|v| v.is_finite()).then_some(k)
}

/// Riccati residual accepted from the closed form, relative to ‖K_R‖ (its round-off is
/// ~1e-14; the invariant tests ask 1e-10).
const CLOSED_FORM_RESIDUAL: f64 = 1e-11;

/// K_R and P_R of the semi-infinite chain of `span`s. The closed form is accepted if it is
/// a fixed point of the Riccati map K ↦ K_aa + K_ab P(K), P(K) = −(K_bb + K)⁻¹K_ba, to
/// [`CLOSED_FORM_RESIDUAL`], and passive (Im K_R positive semidefinite to 1e-9 relative:
/// a growing wave picked by mistake where |μ| ≈ 1 radiates power *out* of the chain, an
/// O(1) violation); otherwise doubling decides. Returns (K_R, P_R, doubling steps, 0 if
/// the closed form was accepted).
pub fn semi_infinite(span: &TwoPort, freq_hz: f64) -> Result<(M2, M2, usize), TrackError> {
    if let Some(k) = closed_form_k_right(span)
        && let Some(g) = inv2(&(span.bb + k))
    {
        let p = -(g * span.ba);
        let res = span.aa + span.ab * p - k;
        let scale = max_abs(&k);
        let tol = 1e-9 * scale;
        let (i00, i01, i11) = (k[(0, 0)].im, k[(0, 1)].im, k[(1, 1)].im);
        let passive = i00 >= -tol && i11 >= -tol && i00 * i11 - i01 * i01 >= -tol * scale;
        if max_abs(&res) <= CLOSED_FORM_RESIDUAL * scale && passive {
            return Ok((k, p, 0));
        }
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
pub fn matrix_power(p: &M2, n: u64) -> M2 {
    match n {
        0 => M2::identity(),
        1 => *p,
        _ => {
            let s = p[(0, 0)] + p[(1, 1)];
            let d = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)];
            let one = C64::new(1.0, 0.0);
            let zero = C64::new(0.0, 0.0);
            // (a P + b I)(c P + e I) = (a c s + a e + b c) P + (b e − a c d) I.
            let mul = |(a, b): (C64, C64), (c, e): (C64, C64)| {
                let ac = a * c;
                (ac * s + a * e + b * c, b * e - ac * d)
            };
            let mut result = (zero, one);
            let mut base = (one, zero);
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
            p * result.0 + M2::identity() * result.1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
