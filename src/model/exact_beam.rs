//! Exact (spectral) dynamic stiffness of a uniform Euler–Bernoulli beam segment: the
//! closed-form solution of EI w'''' − ω² m w = 0 condensed onto the segment's end nodes,
//! in the same scaled DOFs `[z, θ̂]` (θ̂ = l_ref·θ) as the Hermite element of
//! [`track::Element`](super::track::Element). It is the limit of a chain of Hermite
//! elements as the element count grows (docs/model.md, "Track model"), so one segment
//! replaces the whole chain a span or a partial span used to need.
//!
//! With β⁴ = ω² m / EI (complex EI carries the rail loss factor; principal root,
//! Re β > 0) and λ = βL, the stiffness in unscaled DOFs `[w₁, θ₁, w₂, θ₂]` is
//! (Banerjee 1997, "Dynamic stiffness formulation for structural elements")
//!
//! ```text
//! EI/(L³ Δ) · | λ³A   λ²L·B  −λ³P    λ²L·Q |     Δ = 1 − cos λ cosh λ
//!             |       λL²·R  −λ²L·Q  λL²·U |     A = cosh λ sin λ + sinh λ cos λ,  B = sinh λ sin λ
//!             |  sym         λ³A    −λ²L·B |     P = sinh λ + sin λ,  Q = cosh λ − cos λ
//!             |                      λL²·R |     R = cosh λ sin λ − sinh λ cos λ,  U = sinh λ − sin λ
//! ```
//!
//! For small |λ| every ratio is evaluated from its power series in t = λ⁴ (the closed
//! form cancels catastrophically there: Δ ≈ λ⁴/6); for larger |λ| the hyperbolic
//! functions are scaled by 2e^{−λ}, so nothing overflows for long segments or high
//! frequencies. At t = 0 the matrix is exactly the static Hermite stiffness.

use super::lanes::{Cx, Mask, Mat2, Real};
use super::linalg::{C64, TwoPort};

/// |λ| below which the power series are used (both forms agree to ~1e-15 there: the
/// series terms of t = λ⁴ ≈ 5 fall below 1e-17 after 7 terms, and the closed form's
/// largest cancellation, in Δ, loses less than one digit).
const SERIES_MAX_LAMBDA: f64 = 1.5;

/// Most terms of the power series: at |t| = 1.5⁴ ≈ 5.1 the term bound 4ᵏ|t|ᵏ/(4k)!
/// reaches 1e-18 by k = 7.
const SERIES_TERMS: usize = 9;

/// Bending waves of one rail at one frequency (per lane): the complex EI and the
/// wavenumber β = (ω² m / EI)^{1/4}, principal root (Re β > 0).
#[derive(Clone, Copy, Debug)]
pub struct Waves<R: Real> {
    /// Complex bending stiffness EI (N·m²).
    pub ei: Cx<R>,
    /// Bending wavenumber (1/m).
    pub beta: Cx<R>,
    /// 1 / l_ref, the scale of the rotation DOF θ̂ = l_ref·θ (1/m).
    inv_l_ref: f64,
}

/// The six distinct entries of an exact segment's two-port in scaled DOFs:
/// aa = [[k11, k12], [k12, k22]], ab = [[k13, k14], [−k14, k24]], ba = abᵀ,
/// bb = [[k11, −k12], [−k12, k22]] (the mirror image of aa).
#[derive(Clone, Copy, Debug)]
pub struct Segment<R: Real> {
    pub k11: Cx<R>,
    pub k12: Cx<R>,
    pub k13: Cx<R>,
    pub k14: Cx<R>,
    pub k22: Cx<R>,
    pub k24: Cx<R>,
}

impl<R: Real> Segment<R> {
    #[inline(always)]
    pub fn aa(&self) -> Mat2<R> {
        Mat2::new(self.k11, self.k12, self.k12, self.k22)
    }
    #[inline(always)]
    pub fn ab(&self) -> Mat2<R> {
        Mat2::new(self.k13, self.k14, -self.k14, self.k24)
    }
    #[inline(always)]
    pub fn ba(&self) -> Mat2<R> {
        Mat2::new(self.k13, -self.k14, self.k14, self.k24)
    }
    #[inline(always)]
    pub fn bb(&self) -> Mat2<R> {
        Mat2::new(self.k11, -self.k12, -self.k12, self.k22)
    }
    /// Lanes where an entry is not finite (an undamped clamped–clamped resonance).
    #[inline(always)]
    pub fn not_finite(&self) -> R::Mask {
        self.k11
            .is_finite()
            .and(self.k12.is_finite())
            .and(self.k13.is_finite())
            .and(self.k14.is_finite())
            .and(self.k22.is_finite())
            .and(self.k24.is_finite())
            .not()
    }
    /// Lane `i` as a two-port.
    pub fn two_port(&self, i: usize) -> TwoPort {
        TwoPort {
            aa: self.aa().lane(i),
            ab: self.ab().lane(i),
            ba: self.ba().lane(i),
            bb: self.bb().lane(i),
        }
    }
}

impl<R: Real> Waves<R> {
    /// Waves of a beam with bending stiffness `ei`, mass `mass_kg_per_m` at `omega` (rad/s).
    #[inline(always)]
    pub fn new(ei: Cx<R>, mass_kg_per_m: f64, omega: R, l_ref_m: f64) -> Self {
        let beta4 = Cx::new(omega * omega * mass_kg_per_m, R::splat(0.0)) / ei;
        // Principal fourth root via two principal square roots (Re β > 0 for Re EI > 0).
        let beta = super::lanes::csqrt(super::lanes::csqrt(beta4));
        Waves {
            ei,
            beta,
            inv_l_ref: 1.0 / l_ref_m,
        }
    }

    /// The segment of length `len_m` (> 0), scaled DOFs. Entries are non-finite only at a
    /// clamped–clamped resonance of an undamped segment (Δ = 0).
    #[inline(always)]
    pub fn segment(&self, len_m: f64) -> Segment<R> {
        let l = len_m;
        let x = self.beta.scale(R::splat(l));
        let series = x
            .norm_sqr()
            .lt(R::splat(SERIES_MAX_LAMBDA * SERIES_MAX_LAMBDA));
        // Entries per EI/L³ of: k11 (= k33), k12 (= −k34), k13, k14 (= −k23), k22 (= k44), k24.
        let k = if series.all() {
            series_entries(x * x * x * x)
        } else if !series.any() {
            closed_entries(x)
        } else {
            let (s, c) = (series_entries(x * x * x * x), closed_entries(x));
            std::array::from_fn(|i| Cx::select(series, s[i], c[i]))
        };
        let s = self.ei * (1.0 / (l * l * l));
        let r = l * self.inv_l_ref;
        // Unscaled (k12, k14 ∝ L; k22, k24 ∝ L²) then θ̂ scaling: rotations divide by l_ref.
        Segment {
            k11: s * k[0],
            k12: s * k[1] * r,
            k13: s * k[2],
            k14: s * k[3] * r,
            k22: s * k[4] * (r * r),
            k24: s * k[5] * (r * r),
        }
    }
}

/// One frequency's bending waves with num-complex values (diagnostics and tests).
#[derive(Clone, Copy, Debug)]
pub struct BeamWaves {
    waves: Waves<f64>,
    /// Bending wavenumber β (1/m).
    pub beta: C64,
}

impl BeamWaves {
    /// Waves of a beam with bending stiffness `ei`, mass `mass_kg_per_m` at `omega` (rad/s).
    pub fn new(ei: C64, mass_kg_per_m: f64, omega: f64, l_ref_m: f64) -> Self {
        let waves = Waves::new(Cx::splat(ei), mass_kg_per_m, omega, l_ref_m);
        BeamWaves {
            beta: waves.beta.lane(0),
            waves,
        }
    }

    /// The segment of length `len_m` (> 0) as a two-port in scaled DOFs.
    pub fn segment(&self, len_m: f64) -> TwoPort {
        self.waves.segment(len_m).two_port(0)
    }
}

/// Dimensionless entries (per EI/L³, the L factors removed) from the closed form.
#[inline(always)]
fn closed_entries<R: Real>(x: Cx<R>) -> [Cx<R>; 6] {
    // Scaled hyperbolics: cosh λ = chs/g, sinh λ = shs/g with g = 2e^{−λ}; every entry is
    // a ratio of two quantities scaled alike, so the common 1/g cancels.
    let Trig {
        sin: s,
        cos: c,
        exp_neg: e,
    } = trig(x);
    let e2 = e * e;
    let g = e * 2.0;
    let chs = e2 + 1.0;
    let shs = Cx::real(1.0) - e2;
    let delta = g - c * chs;
    let a = chs * s + shs * c;
    let b = shs * s;
    let p = shs + g * s;
    let q = chs - g * c;
    let r = chs * s - shs * c;
    let u = shs - g * s;
    let inv = delta.inv();
    let x2 = x * x;
    let x3 = x2 * x;
    [
        x3 * a * inv,
        x2 * b * inv,
        -(x3 * p * inv),
        x2 * q * inv,
        x * r * inv,
        x * u * inv,
    ]
}

/// sin x, cos x and e^{−x} of a complex argument.
struct Trig<R: Real> {
    sin: Cx<R>,
    cos: Cx<R>,
    exp_neg: Cx<R>,
}

/// sin, cos and e^{−x} from one real sin/cos pair and one real exp of Re x, plus the
/// hyperbolic and circular functions of Im x — by their Taylor series when |Im x| < 1e-4
/// (the usual case: Im x ≈ −η Re x/4 for a loss factor η; the first neglected terms are
/// y⁵/120 < 1e-22 relative), by libm otherwise.
#[inline(always)]
fn trig<R: Real>(x: Cx<R>) -> Trig<R> {
    let (sr, cr) = (x.re.map(f64::sin), x.re.map(f64::cos));
    let y = x.im;
    let y2 = y * y;
    let small = y.abs().lt(R::splat(1e-4));
    let mut shy = y * (y2 * (1.0 / 6.0) + 1.0);
    let mut chy = y2 * (y2 * (1.0 / 24.0) + 0.5) + 1.0;
    let mut sy = y * (-(y2 * (1.0 / 6.0)) + 1.0);
    let mut cy = -(y2 * (-(y2 * (1.0 / 24.0)) + 0.5)) + 1.0;
    if !small.all() {
        let pick = |t: R, f: fn(f64) -> f64| {
            R::from_fn(|i| {
                if small.lane(i) {
                    t.lane(i)
                } else {
                    f(y.lane(i))
                }
            })
        };
        shy = pick(shy, f64::sinh);
        chy = pick(chy, f64::cosh);
        sy = pick(sy, f64::sin);
        cy = pick(cy, f64::cos);
    }
    let er = (-x.re).map(f64::exp);
    Trig {
        sin: Cx::new(sr * chy, cr * shy),
        cos: Cx::new(cr * chy, -(sr * shy)),
        exp_neg: Cx::new(er * cy, -(er * sy)),
    }
}

/// Coefficients of the series in t = λ⁴, indexed [k][function] (k = 0…SERIES_TERMS−1):
/// δ = Δ/λ⁴ = Σ −(−4)^{k+1} t^k/(4k+4)!, a = A/(2λ) = Σ (−4)^k t^k/(4k+1)!,
/// b = B/λ² = Σ 2(−4)^k t^k/(4k+2)!, p = P/(2λ) = Σ t^k/(4k+1)!, q = Q/(2λ²) = Σ t^k/(4k+2)!,
/// r = R/(4λ³) = Σ (−4)^k t^k/(4k+3)!, u = U/(2λ³) = Σ t^k/(4k+3)!.
const SERIES: [[f64; 7]; SERIES_TERMS] = series_coefficients();

/// 4^k/(4k)!: bound on the relative size of term k of every series (|t| ≤ 1 scale).
const TERM_BOUND: [f64; SERIES_TERMS] = term_bounds();

const fn factorial(n: usize) -> f64 {
    let mut f = 1.0;
    let mut i = 2;
    while i <= n {
        f *= i as f64;
        i += 1;
    }
    f
}

const fn series_coefficients() -> [[f64; 7]; SERIES_TERMS] {
    let mut c = [[0.0; 7]; SERIES_TERMS];
    let mut k = 0;
    let mut m4 = 1.0; // (−4)^k
    while k < SERIES_TERMS {
        c[k][0] = 4.0 * m4 / factorial(4 * k + 4);
        c[k][1] = m4 / factorial(4 * k + 1);
        c[k][2] = 2.0 * m4 / factorial(4 * k + 2);
        c[k][3] = 1.0 / factorial(4 * k + 1);
        c[k][4] = 1.0 / factorial(4 * k + 2);
        c[k][5] = m4 / factorial(4 * k + 3);
        c[k][6] = 1.0 / factorial(4 * k + 3);
        m4 *= -4.0;
        k += 1;
    }
    c
}

const fn term_bounds() -> [f64; SERIES_TERMS] {
    let mut b = [0.0; SERIES_TERMS];
    let mut k = 0;
    let mut p4 = 1.0;
    while k < SERIES_TERMS {
        b[k] = p4 / factorial(4 * k);
        p4 *= 4.0;
        k += 1;
    }
    b
}

/// Dimensionless entries from the power series (|λ| < SERIES_MAX_LAMBDA). Every series
/// has real coefficients, so with the powers tᵏ formed once each one is two real dot
/// products; a lane stops adding terms once 4ᵏ|t|ᵏ/(4k)! < 1e-18 (each series' k-th
/// coefficient is at most this bound times its leading one's scale).
#[inline(always)]
fn series_entries<R: Real>(t: Cx<R>) -> [Cx<R>; 6] {
    let at = t.norm_sqr().sqrt();
    let zero = R::splat(0.0);
    let mut re = [zero; 7];
    let mut im = [zero; 7];
    let mut tk = Cx::<R>::real(1.0);
    let mut atk = R::splat(1.0);
    let mut active = R::Mask::splat(true);
    for k in 0..SERIES_TERMS {
        let c = &SERIES[k];
        for f in 0..7 {
            re[f] = R::select(active, re[f] + tk.re * c[f], re[f]);
            im[f] = R::select(active, im[f] + tk.im * c[f], im[f]);
        }
        active = active.and((atk * TERM_BOUND[k]).lt(R::splat(1e-18)).not());
        if !active.any() {
            break;
        }
        tk = tk * t;
        atk = atk * at;
    }
    let v = |f: usize| Cx::new(re[f], im[f]);
    let inv = v(0).inv();
    [
        v(1) * inv * 2.0,
        v(2) * inv,
        -(v(3) * inv * 2.0),
        v(4) * inv * 2.0,
        v(5) * inv * 4.0,
        v(6) * inv * 2.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::M2;
    use crate::model::track::Element;
    use std::f64::consts::PI;

    const EI: f64 = 2.059e11 * 3.217e-5;
    const M: f64 = 60.64;

    fn rel(a: &TwoPort, b: &TwoPort) -> f64 {
        let blocks = |t: &TwoPort| [t.aa, t.ab, t.ba, t.bb];
        let scale = blocks(b)
            .iter()
            .flat_map(|m| m.iter().map(|v| v.norm()).collect::<Vec<_>>())
            .fold(0.0, f64::max);
        blocks(a)
            .iter()
            .zip(blocks(b).iter())
            .flat_map(|(x, y)| (x - y).iter().map(|v| v.norm()).collect::<Vec<_>>())
            .fold(0.0, f64::max)
            / scale
    }

    /// At ω = 0 the exact segment is the static Hermite stiffness (Hermite cubics are the
    /// exact static solution): closed-form identity, to round-off.
    #[test]
    fn static_limit_is_the_hermite_stiffness() {
        for len in [0.05, 0.2142, 0.4284, 3.0] {
            let ex = BeamWaves::new(C64::new(EI, 0.0), M, 0.0, 0.4284).segment(len);
            let he = Element::new(len, M, 0.4284).two_port(C64::new(EI, 0.0), 0.0);
            assert!(rel(&ex, &he) < 1e-14, "{len}: {:e}", rel(&ex, &he));
        }
    }

    /// The series and the closed form are two independent evaluations of the same
    /// functions; on either side of the switch (and well inside the closed form's good
    /// range) they must agree to ~1e-14 (round-off of a few operations; the closed form
    /// loses ≤ 1 digit in Δ at |λ| = 1.5).
    #[test]
    fn series_and_closed_form_agree_near_the_switch() {
        for lam in [0.9, 1.2, 1.5, 1.8, 2.2] {
            for eta in [0.0, 0.01, 0.3] {
                let x = C64::new(lam, 0.0) * C64::new(1.0, eta).powf(-0.25);
                let xl = Cx::<f64>::splat(x);
                let s = series_entries(xl * xl * xl * xl).map(|z| z.lane(0));
                let c = closed_entries(xl).map(|z| z.lane(0));
                for (a, b) in s.iter().zip(&c) {
                    assert!(
                        (a - b).norm() <= 2e-14 * b.norm().max(1.0),
                        "λ = {lam}, η = {eta}: {a} vs {b}"
                    );
                }
            }
        }
    }

    /// Convergence of the Hermite element chain to the exact segment (an independent
    /// discretisation of the same beam): the chain of n elements condensed onto its ends
    /// differs from the exact two-port by O(n⁻⁴) (cubic elements, consistent mass).
    /// Measured (l = 0.4284 m, η = 0.01, error relative to the largest entry): 2000 Hz
    /// 2.8e-4, 1.7e-5, 1.1e-6, 6.8e-8, 4.2e-9 for n = 4…64 — a factor 16.0 per doubling —
    /// until the chain's own round-off (it grows ~n⁴ε: eliminating short, stiff elements
    /// cancels) takes over at ≈1e-9…1e-8. So: the ratio per doubling must lie in
    /// [14, 18] while the error is above 1e-7 (the asymptotic 16 ± the next-order term),
    /// and the best chain must come within 1e-8 of the exact segment at every frequency.
    #[test]
    fn hermite_chain_converges_to_the_exact_segment() {
        let len = 0.4284;
        for f in [50.0, 700.0, 2000.0, 5000.0] {
            let omega = 2.0 * PI * f;
            let ei = C64::new(EI, EI * 0.01);
            let exact = BeamWaves::new(ei, M, omega, len).segment(len);
            let mut errors = Vec::new();
            for n in [4usize, 8, 16, 32, 64, 128] {
                let e = Element::new(len / n as f64, M, len).two_port(ei, omega);
                let mut chain = e;
                for _ in 1..n {
                    chain = chain.then(&e, None).unwrap();
                }
                errors.push(rel(&chain, &exact));
            }
            for w in errors.windows(2) {
                if w[1] > 1e-7 {
                    let ratio = w[0] / w[1];
                    assert!((14.0..=18.0).contains(&ratio), "{f} Hz: {errors:?}");
                }
            }
            let best = errors.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(best < 1e-8, "{f} Hz: {errors:?}");
        }
    }

    /// The real-arithmetic sin/cos/exp of a complex argument against num-complex's
    /// (independent formulas), on both sides of the |Im x| = 1e-4 switch: 4 ulps.
    #[test]
    fn complex_trig_matches_num_complex() {
        for re in [0.3, 1.5, 4.73, 20.0, 300.0] {
            for im in [0.0, -1e-12, -3e-5, -9.9e-5, -1.01e-4, -0.02, -1.5, 2.0] {
                let x = C64::new(re, im);
                let t = trig(Cx::<f64>::splat(x));
                let (ts, tc, te) = (t.sin.lane(0), t.cos.lane(0), t.exp_neg.lane(0));
                for (a, b) in [(ts, x.sin()), (tc, x.cos()), (te, (-x).exp())] {
                    assert!(
                        (a - b).norm() <= 4.0 * f64::EPSILON * b.norm().max(1e-300),
                        "{x}: {a} vs {b}"
                    );
                }
            }
        }
    }

    /// Joining two exact segments gives the exact segment of the summed length (the
    /// closed form composes exactly; checks the sign of every coupling entry).
    #[test]
    fn segments_compose() {
        let w = BeamWaves::new(C64::new(EI, EI * 0.02), M, 2.0 * PI * 900.0, 0.6);
        for (a, b) in [(0.1, 0.5), (0.3, 0.3), (0.05, 2.0), (1.4, 1.7)] {
            let joined = w.segment(a).then(&w.segment(b), None).unwrap();
            let direct = w.segment(a + b);
            assert!(
                rel(&joined, &direct) < 1e-11,
                "{a}+{b}: {:e}",
                rel(&joined, &direct)
            );
        }
    }

    /// Long segments and high frequencies neither overflow nor lose the decaying waves: a
    /// long damped segment decouples its ends and each end tends to the semi-infinite
    /// beam's driving stiffness (closed form, independent of the segment formula): with
    /// w = a e^{−βx} + b e^{−iβx}, F = EI w'''(0), M = −EI w''(0),
    /// K∞ = EI [[β³(i − 1), iβ²], [iβ², β(1 + i)]] (unscaled). The neglected terms are
    /// e^{2 Im λ} ≈ e^{−76} here, so round-off (1e-12) is the tolerance.
    #[test]
    fn long_segments_tend_to_the_semi_infinite_beam() {
        let l_ref = 0.6;
        let ei = C64::new(EI, EI * 0.05);
        let w = BeamWaves::new(ei, M, 2.0 * PI * 3000.0, l_ref);
        let s = w.segment(400.0);
        let b = w.beta;
        let i = C64::new(0.0, 1.0);
        let k_inf = M2::new(
            ei * b * b * b * (i - 1.0),
            ei * i * b * b / l_ref,
            ei * i * b * b / l_ref,
            ei * b * (i + 1.0) / (l_ref * l_ref),
        );
        let scale = k_inf[(0, 0)].norm();
        let small = |m: M2| m.iter().all(|v| v.norm() < 1e-12 * scale);
        assert!(small(s.ab), "{}", s.ab);
        assert!(small(s.aa - k_inf), "{} vs {}", s.aa, k_inf);
        // The far end is the mirror image (θ̂ → −θ̂).
        let t = M2::new(
            C64::new(1.0, 0.0),
            C64::new(0.0, 0.0),
            C64::new(0.0, 0.0),
            C64::new(-1.0, 0.0),
        );
        assert!(small(s.bb - t * k_inf * t));
    }
}
