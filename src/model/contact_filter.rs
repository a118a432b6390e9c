//! The contact filter: a wheel touches the rail over a Hertzian patch about a centimetre long,
//! not at a point, so roughness of wavelength comparable with the patch is averaged out
//! before it excites the wheel and rail (docs/model.md, "Short-wave roughness").
//!
//! **Filter.** The roughness r(x, y) is averaged over the contact ellipse with uniform weight
//! (the linearised response of a bed of independent contact springs, as in the distributed
//! point-reacting-spring model of Remington & Webb 1996). For roughness fully correlated across
//! the contact width the weight along the rolling direction is the chord length
//! 2b√(1 − x²/a²), whose Fourier transform gives the classical averaging filter
//!
//! ```text
//! |H(ka)|² = [2 J₁(ka) / (ka)]²,     k = 2π/λ, a = semi-axis in the rolling direction,
//! ```
//!
//! independent of the half-width b (Remington 1987; contact filters in rolling-noise models:
//! Thompson 2009, ch. 5; Ford & Thompson 2006). Limits: 1 − (ka)²/4 for ka → 0;
//! nulls at the zeros of J₁ (ka = 3.83, 7.02 …); envelope 8/(π (ka)³), mean 4/(π (ka)³) for
//! ka ≫ 1, i.e. −30 dB per decade. Roughness only partly correlated across the width is
//! attenuated more (and without nulls); this form is the least attenuating of the family.
//!
//! **Patch.** The semi-axes follow from Hertz theory at the static wheel load (Johnson,
//! *Contact Mechanics*, 1985, §4.2): see [`HertzPatch`].

use std::f64::consts::PI;

use super::roughness::RoughnessError;

/// Young's modulus of wheel and rail steel (Pa).
pub const STEEL_YOUNGS_MODULUS_PA: f64 = 2.1e11;
/// Poisson's ratio of wheel and rail steel.
pub const STEEL_POISSON_RATIO: f64 = 0.3;
/// Transverse (crown) radius of the running surface of the common 60 kg/m rail heads
/// (60E1, CHN60), m.
pub const RAIL_CROWN_RADIUS_M: f64 = 0.3;

/// Largest accepted ratio of the two relative curvatures: beyond it the ellipse is a line
/// contact in practice (b/a < 0.2 %).
const MAX_CURVATURE_RATIO: f64 = 1e4;

/// A Hertzian elliptical contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HertzPatch {
    /// Semi-axis in the rolling direction (m): the filter's a.
    pub half_length_m: f64,
    /// Semi-axis across the rail (m).
    pub half_width_m: f64,
    /// Peak pressure p₀ = 3P/(2πab) (Pa).
    pub max_pressure_pa: f64,
    /// Mutual approach of the two bodies δ (m).
    pub approach_m: f64,
}

impl HertzPatch {
    /// Contact of two bodies pressed together by `load_n` (N), with relative curvatures
    /// A = ½(1/R₁ₓ + 1/R₂ₓ) in the rolling direction and B = ½(1/R₁ᵧ + 1/R₂ᵧ) across it (1/m;
    /// concave radii negative) and contact modulus E* with 1/E* = (1 − ν₁²)/E₁ + (1 − ν₂²)/E₂.
    ///
    /// Johnson (1985) eqs. 4.39: with e² = 1 − (b/a)² for the semi-axis a along the smaller
    /// curvature, B/A = [(a/b)² E(e) − K(e)] / [K(e) − E(e)] fixes e; then
    /// a³ = 3P (K − E) / (2π E* A e²), p₀ = 3P/(2πab), δ = p₀ b K(e)/E*. For A = B this is the
    /// circle a³ = 3PR/(4E*), R = 1/(2A).
    pub fn from_curvatures(
        load_n: f64,
        longitudinal_curvature_per_m: f64,
        lateral_curvature_per_m: f64,
        contact_modulus_pa: f64,
    ) -> Result<HertzPatch, RoughnessError> {
        let (p, ax, by, es) = (
            load_n,
            longitudinal_curvature_per_m,
            lateral_curvature_per_m,
            contact_modulus_pa,
        );
        if !(p.is_finite() && p > 0.0 && p <= 1e7) {
            return Err(RoughnessError::parameter(
                "load_n",
                p,
                "must be in (0, 1e7] N",
            ));
        }
        if !(es.is_finite() && es > 1e6 && es < 1e13) {
            return Err(RoughnessError::parameter(
                "contact_modulus_pa",
                es,
                "must be in (1e6, 1e13) Pa",
            ));
        }
        for (name, c) in [
            ("longitudinal_curvature_per_m", ax),
            ("lateral_curvature_per_m", by),
        ] {
            if !(c.is_finite() && c > 0.0 && c < 1e4) {
                return Err(RoughnessError::parameter(
                    name,
                    c,
                    "relative curvature must be in (0, 1e4) 1/m (a convex contact)",
                ));
            }
        }
        // a (major semi-axis) lies along the smaller curvature.
        let (small, large) = if ax <= by { (ax, by) } else { (by, ax) };
        let ratio = large / small;
        if ratio > MAX_CURVATURE_RATIO {
            return Err(RoughnessError::parameter(
                "curvature ratio",
                ratio,
                format!("above {MAX_CURVATURE_RATIO}: a line contact, not an ellipse"),
            ));
        }
        let (major, minor, k_e) = if ratio - 1.0 < 1e-9 {
            let a = (3.0 * p / (8.0 * es * small)).cbrt();
            (a, a, PI / 2.0)
        } else {
            let m = eccentricity_squared(ratio);
            let (k, e) = complete_elliptic_integrals(m);
            let a = (3.0 * p * (k - e) / (2.0 * PI * es * small * m)).cbrt();
            (a, a * (1.0 - m).sqrt(), k)
        };
        let p0 = 3.0 * p / (2.0 * PI * major * minor);
        let (half_length_m, half_width_m) = if ax <= by {
            (major, minor)
        } else {
            (minor, major)
        };
        Ok(HertzPatch {
            half_length_m,
            half_width_m,
            max_pressure_pa: p0,
            approach_m: p0 * minor * k_e / es,
        })
    }

    /// A steel wheel of rolling radius `wheel_radius_m` with a transversely straight (conical)
    /// tread on a straight steel rail of head crown radius `rail_crown_radius_m`, at
    /// `static_load_n`: A = 1/(2R_w), B = 1/(2R_crown), E* = E/(2(1 − ν²)) with E = 210 GPa,
    /// ν = 0.3. For 70 kN, R_w = 0.42 m, R_crown = 0.3 m: a = 6.08 mm, b = 4.86 mm.
    pub fn wheel_on_rail(
        static_load_n: f64,
        wheel_radius_m: f64,
        rail_crown_radius_m: f64,
    ) -> Result<HertzPatch, RoughnessError> {
        for (name, r) in [
            ("wheel_radius_m", wheel_radius_m),
            ("rail_crown_radius_m", rail_crown_radius_m),
        ] {
            if !(r.is_finite() && r >= 1e-3 && r <= 100.0) {
                return Err(RoughnessError::parameter(
                    name,
                    r,
                    "must be in [1e-3, 100] m",
                ));
            }
        }
        let es = STEEL_YOUNGS_MODULUS_PA / (2.0 * (1.0 - STEEL_POISSON_RATIO.powi(2)));
        HertzPatch::from_curvatures(
            static_load_n,
            0.5 / wheel_radius_m,
            0.5 / rail_crown_radius_m,
            es,
        )
    }
}

/// e² solving B/A = [E(e)/(1 − e²) − K(e)] / [K(e) − E(e)] for `ratio` = B/A > 1, by bisection
/// (the right side rises monotonically from 1 at e = 0 to ∞ at e = 1).
fn eccentricity_squared(ratio: f64) -> f64 {
    let g = |m: f64| {
        let (k, e) = complete_elliptic_integrals(m);
        (e / (1.0 - m) - k) / (k - e)
    };
    let (mut lo, mut hi) = (0.0_f64, 1.0 - 1e-15);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < ratio {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-16 {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Complete elliptic integrals K(m), E(m) of parameter m = e² ∈ [0, 1), by the
/// arithmetic–geometric mean (Abramowitz & Stegun 17.6): K = π/(2 a_N),
/// E = K (1 − Σ_n 2^{n−1} c_n²), c₀² = m.
fn complete_elliptic_integrals(m: f64) -> (f64, f64) {
    let (mut a, mut b) = (1.0_f64, (1.0 - m).sqrt());
    let mut weight = 0.5;
    let mut sum = weight * m;
    for _ in 0..60 {
        let c = 0.5 * (a - b);
        (a, b) = (0.5 * (a + b), (a * b).sqrt());
        weight *= 2.0;
        sum += weight * c * c;
        if c.abs() < 1e-17 * a {
            break;
        }
    }
    let k = PI / (2.0 * a);
    (k, k * (1.0 - sum))
}

/// Bessel function of the first kind of order one.
///
/// |x| ≤ 25: J₁(x) = (1/2π)∫₀^{2π} cos(τ − x sin τ) dτ by the trapezoid rule on 64 points,
/// exact to round-off because the integrand is periodic and analytic (the aliasing error is
/// of order J₆₃(25) ≈ 1e-18). |x| > 25: Hankel's asymptotic expansion (Abramowitz & Stegun
/// 9.2.5), terms down to 1e-17.
pub fn bessel_j1(x: f64) -> f64 {
    let ax = x.abs();
    let v = if ax <= 25.0 {
        const N: usize = 64;
        let mut s = 0.0;
        for j in 0..N {
            let t = 2.0 * PI * j as f64 / N as f64;
            s += (t - ax * t.sin()).cos();
        }
        s / N as f64
    } else {
        // a_k = a_{k−1} (μ − (2k − 1)²) / (k · 8x), μ = 4; P = Σ_{k even} (−1)^{k/2} a_k,
        // Q = Σ_{k odd} (−1)^{(k−1)/2} a_k.
        let (mut p, mut q, mut term) = (1.0, 0.0, 1.0);
        for k in 1..40 {
            term *= (4.0 - ((2 * k - 1) as f64).powi(2)) / (k as f64 * 8.0 * ax);
            let sign = if (k / 2) % 2 == 0 { 1.0 } else { -1.0 };
            if k % 2 == 0 {
                p += sign * term;
            } else {
                q += sign * term;
            }
            if term.abs() < 1e-17 {
                break;
            }
        }
        let chi = ax - 0.75 * PI;
        (2.0 / (PI * ax)).sqrt() * (p * chi.cos() - q * chi.sin())
    };
    if x < 0.0 { -v } else { v }
}

/// The contact filter of a patch of semi-axis a in the rolling direction (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactFilter {
    patch_half_length_m: f64,
}

impl ContactFilter {
    /// Filter of a patch of semi-axis `patch_half_length_m` (m, in (0, 0.1]).
    pub fn new(patch_half_length_m: f64) -> Result<ContactFilter, RoughnessError> {
        let a = patch_half_length_m;
        if !(a.is_finite() && a > 0.0 && a <= 0.1) {
            return Err(RoughnessError::parameter(
                "patch_half_length_m",
                a,
                "must be in (0, 0.1] m (wheel–rail patches are a few mm)",
            ));
        }
        Ok(ContactFilter {
            patch_half_length_m: a,
        })
    }

    /// Filter of the Hertzian patch of [`HertzPatch::wheel_on_rail`].
    pub fn hertz(
        static_load_n: f64,
        wheel_radius_m: f64,
        rail_crown_radius_m: f64,
    ) -> Result<ContactFilter, RoughnessError> {
        let patch = HertzPatch::wheel_on_rail(static_load_n, wheel_radius_m, rail_crown_radius_m)?;
        ContactFilter::new(patch.half_length_m)
    }

    /// Semi-axis a of the patch in the rolling direction (m).
    pub fn patch_half_length_m(&self) -> f64 {
        self.patch_half_length_m
    }

    /// Power gain |H(ka)|² = [2J₁(ka)/(ka)]² at wavenumber `wavenumber_rad_per_m` = 2π/λ.
    pub fn power_gain(&self, wavenumber_rad_per_m: f64) -> f64 {
        let u = (wavenumber_rad_per_m * self.patch_half_length_m).abs();
        let h = if u < 1e-4 {
            1.0 - u * u / 8.0
        } else {
            2.0 * bessel_j1(u) / u
        };
        h * h
    }

    /// Power gain at spatial frequency `n_per_m` (k = 2πn).
    pub fn power_gain_at_spatial_frequency(&self, n_per_m: f64) -> f64 {
        self.power_gain(2.0 * PI * n_per_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent: J₁ against arbitrary-precision values (mpmath `besselj(1, x)`, 30 digits),
    /// on both sides of the method switch at 25. Absolute 2e-15.
    #[test]
    fn bessel_j1_against_reference_values() {
        for (x, j) in [
            (0.5, 0.242268457674873886383954576142),
            (1.0, 0.440050585744933515959682203719),
            (2.0, 0.576724807756873387202448242269),
            (3.8317059702075125, -6.14980735699490609138845518872e-17),
            (5.0, -0.32757913759146522203773432191),
            (10.0, 0.0434727461688614366697487680259),
            (12.6, -0.148742343421960128250174868674),
            (24.9, -0.134855699531408743337885784128),
            (25.0, -0.125350249580289904651809271057),
            (25.1, -0.114634784134422727817992029319),
            (30.0, -0.11875106261662293652023426924),
            (100.0, -0.0771453520141121580326854949272),
        ] {
            assert!(
                (bessel_j1(x) - j).abs() < 2e-15,
                "J1({x}) = {}",
                bessel_j1(x)
            );
            assert!((bessel_j1(-x) + j).abs() < 2e-15);
        }
    }

    /// Independent: K(m), E(m) against mpmath `ellipk`, `ellipe` (25 digits). Relative 1e-14.
    #[test]
    fn elliptic_integrals_against_reference_values() {
        for (m, k, e) in [
            (0.1, 1.612441348720219398229916, 1.530757636897763202469069),
            (0.5, 1.85407467730137191843385, 1.350643881047675502520175),
            (0.9, 2.578092113348173188202571, 1.104774732704073326090399),
            (0.99, 3.695637362989874677809954, 1.015993545025223935639448),
        ] {
            let (kc, ec) = complete_elliptic_integrals(m);
            assert!((kc / k - 1.0).abs() < 1e-14, "K({m}) = {kc}");
            assert!((ec / e - 1.0).abs() < 1e-14, "E({m}) = {ec}");
        }
        assert_eq!(complete_elliptic_integrals(0.0), (PI / 2.0, PI / 2.0));
    }

    /// Closed form: equal curvatures give the Hertz circle a³ = 3PR/(4E*), δ = a²/R; nearly
    /// equal ones converge to it (the ellipse branch). Relative 1e-12 and 1e-6.
    #[test]
    fn hertz_circle_limit() {
        let (p, r, es) = (70e3, 0.35, 1.15e11);
        let c = HertzPatch::from_curvatures(p, 0.5 / r, 0.5 / r, es).unwrap();
        let a = (3.0 * p * r / (4.0 * es)).cbrt();
        assert!((c.half_length_m / a - 1.0).abs() < 1e-12);
        assert_eq!(c.half_length_m, c.half_width_m);
        assert!((c.approach_m / (a * a / r) - 1.0).abs() < 1e-12);
        let e = HertzPatch::from_curvatures(p, 0.5 / r, 0.5 / r * (1.0 + 1e-6), es).unwrap();
        assert!((e.half_length_m / a - 1.0).abs() < 1e-6);
        assert!((e.half_width_m / a - 1.0).abs() < 1e-6);
    }

    /// Independent: the coefficients m, n of a = m·[(3π/4) P (k₁ + k₂)/(A + B)]^{1/3},
    /// b = n·[…]^{1/3}, k = (1 − ν²)/(πE), tabulated against cos θ = (B − A)/(B + A) by
    /// Timoshenko & Goodier (Theory of Elasticity, Hertz contact table): θ = 60°: 1.486, 0.717;
    /// 80°: 1.128, 0.893. Printed to 3 decimals: ±0.0005, so 0.1 %.
    #[test]
    fn hertz_ellipse_against_timoshenko_table() {
        let (p, es) = (1e5, 1.1e11);
        let k1_plus_k2 = 1.0 / (PI * es);
        for (theta_deg, m_tab, n_tab) in [(60.0_f64, 1.486, 0.717), (80.0, 1.128, 0.893)] {
            let c = theta_deg.to_radians().cos();
            let (a_curv, b_curv) = (0.5 * (1.0 - c), 0.5 * (1.0 + c));
            let h = HertzPatch::from_curvatures(p, a_curv, b_curv, es).unwrap();
            let scale = (0.75 * PI * p * k1_plus_k2 / (a_curv + b_curv)).cbrt();
            assert!(
                (h.half_length_m / scale / m_tab - 1.0).abs() < 1e-3,
                "{theta_deg}°"
            );
            assert!(
                (h.half_width_m / scale / n_tab - 1.0).abs() < 1e-3,
                "{theta_deg}°"
            );
            // Swapping the curvatures swaps the axes.
            let s = HertzPatch::from_curvatures(p, b_curv, a_curv, es).unwrap();
            assert_eq!(s.half_length_m, h.half_width_m);
        }
    }

    /// Regression and independent check: the paper's wheel (R = 0.42 m, 70 kN) on a 0.3 m
    /// crown: a = 6.0823 mm, b = 4.8607 mm, δ = 8.342e-5 m (mpmath evaluation of the same
    /// Johnson formulas, 1e-6 relative). The approach agrees with Zhai's empirical
    /// δ₀ = G P^{2/3} = 8.83e-5 m (conical tread) to 5.6 %: tolerance 10 %, the accuracy one
    /// can expect of a power-law fit of G(R) against a single profile pair.
    #[test]
    fn paper_wheel_patch() {
        let h = HertzPatch::wheel_on_rail(70e3, 0.42, RAIL_CROWN_RADIUS_M).unwrap();
        assert!(
            (h.half_length_m / 6.08231260750e-3 - 1.0).abs() < 1e-6,
            "{h:?}"
        );
        assert!((h.half_width_m / 4.86072295288e-3 - 1.0).abs() < 1e-6);
        assert!((h.approach_m / 8.34188158689e-5 - 1.0).abs() < 1e-6);
        let zhai =
            super::super::contact::hertz_constant(super::super::contact::Tread::Conical, 0.42)
                * 70e3_f64.powf(2.0 / 3.0);
        assert!(
            (h.approach_m / zhai - 1.0).abs() < 0.1,
            "{} vs {zhai}",
            h.approach_m
        );
    }

    /// Closed-form limits of [2J₁(u)/u]²: 1 − u²/4 + 5u⁴/192 for u → 0 (relative 1e-10 at
    /// u ≤ 0.01, where the next term is 1e-11); zero at the first zero of J₁; for u ≫ 1 the
    /// mean over a period of u³|H|² is 4/π (1 % at u ≈ 200, the O(1/u) correction is 0.2 %),
    /// so the mean slope is −3 in log–log (−30 dB/decade; ±0.01 between u = 100 and 1000).
    #[test]
    fn filter_limits() {
        let f = ContactFilter::new(0.006).unwrap();
        for u in [1e-6, 1e-4, 1e-3, 1e-2] {
            let g = f.power_gain(u / 0.006);
            let series = 1.0 - u * u / 4.0 + 5.0 * u.powi(4) / 192.0;
            assert!((g / series - 1.0).abs() < 1e-10, "u = {u}: {g}");
        }
        assert!(f.power_gain(3.8317059702075125 / 0.006) < 1e-30);
        let mean_u3 = |u0: f64| {
            let m = 4000;
            let mut s = 0.0;
            for i in 0..m {
                let u = u0 + 2.0 * PI * (i as f64 + 0.5) / m as f64;
                s += u.powi(3) * f.power_gain(u / 0.006);
            }
            s / m as f64
        };
        assert!((mean_u3(200.0) / (4.0 / PI) - 1.0).abs() < 1e-2);
        let mean = |u0: f64| mean_u3(u0) / (u0 + PI).powi(3);
        let slope = (mean(1000.0) / mean(100.0)).log10() / (1003.14159 / 103.14159f64).log10();
        assert!((slope + 3.0).abs() < 0.01, "slope {slope}");
    }

    /// Bad input gives errors, not NaN.
    #[test]
    fn rejects_absurd_input() {
        assert!(ContactFilter::new(0.0).is_err());
        assert!(ContactFilter::new(f64::NAN).is_err());
        assert!(ContactFilter::new(0.5).is_err());
        assert!(HertzPatch::wheel_on_rail(-1.0, 0.42, 0.3).is_err());
        assert!(HertzPatch::wheel_on_rail(70e3, 0.0, 0.3).is_err());
        assert!(HertzPatch::wheel_on_rail(70e3, 0.42, f64::INFINITY).is_err());
        assert!(HertzPatch::from_curvatures(70e3, 1.0, 2e4, 1e11).is_err());
        assert!(HertzPatch::from_curvatures(70e3, 1e-3, 100.0, 1e11).is_err());
        let e = ContactFilter::new(-1.0).unwrap_err().to_string();
        assert!(
            e.contains("patch_half_length_m") && !e.contains('\n'),
            "{e}"
        );
    }
}
