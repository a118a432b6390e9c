//! 10-DOF vertical vehicle per rail (docs/model.md, "Vehicle"): car body bounce/pitch, two bogies
//! bounce/pitch, four wheels. z positive down, pitch positive nose down.

use super::lanes::{Cx, Mask, Mat2, Real};
use super::linalg::C64;
use nalgebra::{SMatrix, SVector};

/// Real 10×10 matrix over the vehicle DOFs.
pub type Mat10 = SMatrix<f64, 10, 10>;
/// Complex 10×10 dynamic stiffness.
pub type CMat10 = SMatrix<C64, 10, 10>;

/// DOF indices of `z_v = [z_c, φ_c, z_t1, φ_t1, z_t2, φ_t2, z_w1..z_w4]`.
pub mod dof {
    pub const CAR_BOUNCE: usize = 0;
    pub const CAR_PITCH: usize = 1;
    pub const BOGIE1_BOUNCE: usize = 2;
    pub const BOGIE1_PITCH: usize = 3;
    pub const BOGIE2_BOUNCE: usize = 4;
    pub const BOGIE2_PITCH: usize = 5;
    pub const WHEEL1: usize = 6;
}

/// Vehicle parameters for ONE rail (half of a symmetric vehicle; see [`Vehicle::from_full`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle {
    pub car_body_mass_kg: f64,
    pub car_body_pitch_inertia_kg_m2: f64,
    pub bogie_mass_kg: f64,
    pub bogie_pitch_inertia_kg_m2: f64,
    pub wheel_mass_kg: f64,
    /// Primary vertical stiffness per axle box = per wheel (N/m).
    pub primary_stiffness_n_per_m: f64,
    pub primary_damping_n_s_per_m: f64,
    /// Secondary vertical stiffness per bogie side (N/m).
    pub secondary_stiffness_n_per_m: f64,
    pub secondary_damping_n_s_per_m: f64,
    /// Half the distance between bogie centres l_c (m).
    pub half_bogie_distance_m: f64,
    /// Half the bogie wheelbase l_t (m).
    pub half_wheelbase_m: f64,
}

impl Vehicle {
    /// Per-rail model from full-vehicle masses and inertias (halved); suspension elements
    /// are already per side (one air spring per bogie side, one primary set per axle box).
    pub fn from_full(full: &Vehicle) -> Vehicle {
        Vehicle {
            car_body_mass_kg: full.car_body_mass_kg / 2.0,
            car_body_pitch_inertia_kg_m2: full.car_body_pitch_inertia_kg_m2 / 2.0,
            bogie_mass_kg: full.bogie_mass_kg / 2.0,
            bogie_pitch_inertia_kg_m2: full.bogie_pitch_inertia_kg_m2 / 2.0,
            wheel_mass_kg: full.wheel_mass_kg / 2.0,
            ..*full
        }
    }

    /// Longitudinal wheel offsets from the car centre, positive forward, wheel 1 first (m).
    pub fn wheel_offsets_m(&self) -> [f64; 4] {
        let (lc, lt) = (self.half_bogie_distance_m, self.half_wheelbase_m);
        [lc + lt, lc - lt, -lc + lt, -lc - lt]
    }

    /// Time by which wheel j lags wheel 1 over the same irregularity, t_j = (x₁ − x_j)/v (s).
    pub fn time_lags_s(&self, speed_mps: f64) -> [f64; 4] {
        let x = self.wheel_offsets_m();
        x.map(|xj| (x[0] - xj) / speed_mps)
    }

    fn springs(&self) -> [(SVector<f64, 10>, bool); 6] {
        let (lc, lt) = (self.half_bogie_distance_m, self.half_wheelbase_m);
        let d = |terms: &[(usize, f64)]| {
            let mut v = SVector::<f64, 10>::zeros();
            for &(i, c) in terms {
                v[i] += c;
            }
            v
        };
        use dof::*;
        // Deflections (positive = compression), docs/model.md, "Mass, stiffness and damping matrices"; bool = secondary.
        [
            (
                d(&[(CAR_BOUNCE, 1.0), (CAR_PITCH, lc), (BOGIE1_BOUNCE, -1.0)]),
                true,
            ),
            (
                d(&[(CAR_BOUNCE, 1.0), (CAR_PITCH, -lc), (BOGIE2_BOUNCE, -1.0)]),
                true,
            ),
            (
                d(&[(BOGIE1_BOUNCE, 1.0), (BOGIE1_PITCH, lt), (WHEEL1, -1.0)]),
                false,
            ),
            (
                d(&[
                    (BOGIE1_BOUNCE, 1.0),
                    (BOGIE1_PITCH, -lt),
                    (WHEEL1 + 1, -1.0),
                ]),
                false,
            ),
            (
                d(&[(BOGIE2_BOUNCE, 1.0), (BOGIE2_PITCH, lt), (WHEEL1 + 2, -1.0)]),
                false,
            ),
            (
                d(&[
                    (BOGIE2_BOUNCE, 1.0),
                    (BOGIE2_PITCH, -lt),
                    (WHEEL1 + 3, -1.0),
                ]),
                false,
            ),
        ]
    }

    /// (K, C, M) assembled as Σ k·d dᵀ over the suspension elements.
    pub fn matrices(&self) -> (Mat10, Mat10, Mat10) {
        let mut k = Mat10::zeros();
        let mut c = Mat10::zeros();
        for (d, secondary) in self.springs() {
            let (ks, cs) = if secondary {
                (
                    self.secondary_stiffness_n_per_m,
                    self.secondary_damping_n_s_per_m,
                )
            } else {
                (
                    self.primary_stiffness_n_per_m,
                    self.primary_damping_n_s_per_m,
                )
            };
            let ddt = d * d.transpose();
            k += ddt * ks;
            c += ddt * cs;
        }
        let m = Mat10::from_diagonal(&SVector::<f64, 10>::from_column_slice(&[
            self.car_body_mass_kg,
            self.car_body_pitch_inertia_kg_m2,
            self.bogie_mass_kg,
            self.bogie_pitch_inertia_kg_m2,
            self.bogie_mass_kg,
            self.bogie_pitch_inertia_kg_m2,
            self.wheel_mass_kg,
            self.wheel_mass_kg,
            self.wheel_mass_kg,
            self.wheel_mass_kg,
        ]));
        (k, c, m)
    }

    /// Total static wheel load for a full vehicle of these per-rail masses: each rail carries
    /// half the vehicle on 4 wheels, so P0 = (m_c + 2m_t + 4m_w)·g/4 with per-rail masses (N).
    pub fn static_wheel_load_n(&self) -> f64 {
        (self.car_body_mass_kg + 2.0 * self.bogie_mass_kg + 4.0 * self.wheel_mass_kg)
            * STANDARD_GRAVITY
            / 4.0
    }
}

/// Standard gravity (m/s²).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The vehicle condensed onto its wheels at one frequency (see [`condense_onto_wheels`]).
#[derive(Clone, Copy, Debug)]
pub struct WheelCondensation {
    /// Dynamic stiffness at the wheels K_w = D_ww − D_ws D_ss⁻¹ D_sw (N/m).
    pub kw: SMatrix<C64, 4, 4>,
    /// D_ss⁻¹ D_sw: sprung DOFs per unit wheel displacement (z_s = −X z_w).
    pub x: SMatrix<C64, 6, 4>,
}

/// Whether (K, C, M) couple the DOFs only as the suspension of [`Vehicle::matrices`] does:
/// car body ↔ bogie bounces, bogie ↔ its own two wheels, diagonal wheel block. Then
/// [`condense_onto_wheels`] may eliminate car body and bogies in turn.
pub fn has_suspension_pattern(k: &Mat10, c: &Mat10, m: &Mat10) -> bool {
    // The couplings condense_onto_wheels handles: car block; car ↔ bogie bounces; the
    // bogie block (both bogies, any coupling); bogie 1 ↔ wheels 1, 2; bogie 2 ↔ wheels
    // 3, 4; the wheel block.
    let allowed = |i: usize, j: usize| {
        let (i, j) = (i.min(j), i.max(j));
        matches!(
            (i, j),
            (0..=1, 0..=1)
                | (0..=1, 2 | 4)
                | (2..=5, 2..=5)
                | (2..=3, 6..=7)
                | (4..=5, 8..=9)
                | (6..=9, 6..=9)
        )
    };
    (0..10).all(|i| {
        (0..10).all(|j| allowed(i, j) || (k[(i, j)] == 0.0 && c[(i, j)] == 0.0 && m[(i, j)] == 0.0))
    })
}

/// Condenses D_v(ω) = K + iωC − ω²M onto the wheels by eliminating the car body (2 DOFs)
/// and then the two bogies (4 DOFs), using the suspension's coupling pattern
/// ([`has_suspension_pattern`] must hold): the car couples only to the bogie bounces and
/// each bogie only to its own wheels. About a quarter of the work of a dense 6×6 LU with
/// four right-hand sides. `None` if a block to be eliminated is singular (D_ss is regular
/// at every ω for a suspension with positive stiffness, damping or mass).
pub fn condense_onto_wheels(
    k: &Mat10,
    c: &Mat10,
    m: &Mat10,
    omega: f64,
) -> Option<WheelCondensation> {
    let (kw, x, bad) = condense_onto_wheels_lanes::<f64>(k, c, m, omega);
    (!bad).then(|| WheelCondensation {
        kw: SMatrix::from_fn(|i, j| kw[i][j].lane(0)),
        x: SMatrix::from_fn(|i, j| x[i][j].lane(0)),
    })
}

/// [`condense_onto_wheels`] per lane: (K_w, D_ss⁻¹ D_sw, singular lanes).
#[inline(always)]
#[allow(clippy::type_complexity)]
pub fn condense_onto_wheels_lanes<R: Real>(
    k: &Mat10,
    c: &Mat10,
    m: &Mat10,
    omega: R,
) -> ([[Cx<R>; 4]; 4], [[Cx<R>; 4]; 6], R::Mask) {
    let w2 = omega * omega;
    let d = |i: usize, j: usize| Cx::new(-(w2 * m[(i, j)]) + k[(i, j)], omega * c[(i, j)]);
    // Car body: D_cc and its coupling B_c to the bogie bounces (z_t1, z_t2).
    let (gc, bad_c) = Mat2::new(d(0, 0), d(0, 1), d(1, 0), d(1, 1)).inv();
    let bc = Mat2::new(d(0, 2), d(0, 4), d(1, 2), d(1, 4));
    let gcb = gc.mul(&bc); // D_cc⁻¹ B_c
    let upd = bc.transpose().mul(&gcb); // B_cᵀ D_cc⁻¹ B_c over (z_t1, z_t2)
    // Bogie block after the car's elimination, as 2×2 blocks over (z_t, φ_t) per bogie.
    let b1 = Mat2::new(d(2, 2) - upd.a, d(2, 3), d(3, 2), d(3, 3));
    let b2 = Mat2::new(d(4, 4) - upd.d, d(4, 5), d(5, 4), d(5, 5));
    let c12 = Mat2::new(d(2, 4) - upd.b, d(2, 5), d(3, 4), d(3, 5));
    let c21 = Mat2::new(d(4, 2) - upd.c, d(4, 3), d(5, 2), d(5, 3));
    // Block inverse of [[b1, c12], [c21, b2]].
    let (g1, bad_1) = b1.inv();
    let g1c12 = g1.mul(&c12);
    let c21g1 = c21.mul(&g1);
    let (g22, bad_2) = b2.sub(&c21.mul(&g1c12)).inv();
    let g12 = g1c12.mul(&g22).neg();
    let g21 = g22.mul(&c21g1).neg();
    let g11 = g1.sub(&g12.mul(&c21g1));
    // Bogie–wheel couplings: bogie 1 ↔ wheels 1, 2; bogie 2 ↔ wheels 3, 4.
    let wb1 = Mat2::new(d(2, 6), d(2, 7), d(3, 6), d(3, 7));
    let wb2 = Mat2::new(d(4, 8), d(4, 9), d(5, 8), d(5, 9));
    let y = [
        [g11.mul(&wb1), g12.mul(&wb2)],
        [g21.mul(&wb1), g22.mul(&wb2)],
    ];
    let wbt = [wb1.transpose(), wb2.transpose()];
    let mut kw = [[Cx::zero(); 4]; 4];
    let mut x = [[Cx::zero(); 4]; 6];
    for bi in 0..2 {
        for bj in 0..2 {
            let kb = wbt[bi].mul(&y[bi][bj]);
            let (yb, kb) = (
                [y[bi][bj].a, y[bi][bj].b, y[bi][bj].c, y[bi][bj].d],
                [kb.a, kb.b, kb.c, kb.d],
            );
            for r in 0..2 {
                for cc in 0..2 {
                    let (i, j) = (2 * bi + r, 2 * bj + cc);
                    kw[i][j] = d(6 + i, 6 + j) - kb[2 * r + cc];
                    x[2 + i][j] = yb[2 * r + cc];
                }
            }
        }
    }
    // Car rows: D_cc x_c + B_c x_bounce = 0.
    for j in 0..4 {
        let (xb1, xb2) = (x[2][j], x[4][j]);
        x[0][j] = -(gcb.a * xb1 + gcb.b * xb2);
        x[1][j] = -(gcb.c * xb1 + gcb.d * xb2);
    }
    (kw, x, bad_c.or(bad_1).or(bad_2))
}

/// D_v(ω) = K + iωC − ω²M from precomputed matrices.
pub fn dynamic_stiffness(k: &Mat10, c: &Mat10, m: &Mat10, omega: f64) -> CMat10 {
    CMat10::from_fn(|i, j| C64::new(k[(i, j)] - omega * omega * m[(i, j)], omega * c[(i, j)]))
}

#[cfg(test)]
mod tests {
    use super::*;

    pub fn metro_full() -> Vehicle {
        Vehicle {
            car_body_mass_kg: 38000.0,
            car_body_pitch_inertia_kg_m2: 1.4e6,
            bogie_mass_kg: 3000.0,
            bogie_pitch_inertia_kg_m2: 2.0e3,
            wheel_mass_kg: 1500.0,
            primary_stiffness_n_per_m: 1.5e6,
            primary_damping_n_s_per_m: 1.5e4,
            secondary_stiffness_n_per_m: 0.35e6,
            secondary_damping_n_s_per_m: 3.0e4,
            half_bogie_distance_m: 6.3,
            half_wheelbase_m: 1.1,
        }
    }

    #[test]
    fn stiffness_matrix_matches_the_typed_table() {
        let v = Vehicle::from_full(&metro_full());
        let (k, _, _) = v.matrices();
        let (ks, kp, lc, lt) = (0.35e6, 1.5e6, 6.3, 1.1);
        let mut t = Mat10::zeros();
        let mut set = |i: usize, j: usize, val: f64| {
            t[(i, j)] = val;
            t[(j, i)] = val;
        };
        set(0, 0, 2.0 * ks);
        set(0, 2, -ks);
        set(0, 4, -ks);
        set(1, 1, 2.0 * ks * lc * lc);
        set(1, 2, -ks * lc);
        set(1, 4, ks * lc);
        set(2, 2, ks + 2.0 * kp);
        set(2, 6, -kp);
        set(2, 7, -kp);
        set(3, 3, 2.0 * kp * lt * lt);
        set(3, 6, -kp * lt);
        set(3, 7, kp * lt);
        set(4, 4, ks + 2.0 * kp);
        set(4, 8, -kp);
        set(4, 9, -kp);
        set(5, 5, 2.0 * kp * lt * lt);
        set(5, 8, -kp * lt);
        set(5, 9, kp * lt);
        for w in 6..10 {
            set(w, w, kp);
        }
        assert!((k - t).abs().max() < 1e-6, "{}", k - t);
    }

    #[test]
    fn clamped_wheel_frequencies_match() {
        // Sanity values with wheels clamped: body 0.91/0.95 Hz, bogies 7.5 and 9.6 Hz.
        let v = Vehicle::from_full(&metro_full());
        let (k, _, m) = v.matrices();
        let k6 = k.fixed_view::<6, 6>(0, 0).into_owned();
        let m6 = m.fixed_view::<6, 6>(0, 0).into_owned();
        let minv_sqrt = m6.map(|x| if x > 0.0 { 1.0 / x.sqrt() } else { 0.0 });
        let a = minv_sqrt * k6 * minv_sqrt;
        let mut f: Vec<f64> = a
            .symmetric_eigen()
            .eigenvalues
            .iter()
            .map(|l| l.sqrt() / (2.0 * std::f64::consts::PI))
            .collect();
        f.sort_by(f64::total_cmp);
        // Stated to 2 significant figures in docs/model.md, so ±0.01 / ±0.1 Hz.
        assert!(
            (f[0] - 0.91).abs() < 0.01 && (f[1] - 0.95).abs() < 0.01,
            "{f:?}"
        );
        assert!(
            f.iter().any(|x| (x - 7.5).abs() < 0.1) && f.iter().any(|x| (x - 9.6).abs() < 0.1),
            "{f:?}"
        );
    }

    /// The structured condensation (car body, then bogies) against a dense 6×6 LU of
    /// D_ss with four right-hand sides (nalgebra, partial pivoting: independent
    /// elimination order), for the metro car and an asymmetric variant, 0.1 Hz – 5 kHz.
    /// Round-off of both: 1e-10 relative to the largest entry.
    #[test]
    fn structured_wheel_condensation_equals_dense_lu() {
        let mut odd = Vehicle::from_full(&metro_full());
        odd.half_wheelbase_m = 1.3;
        odd.bogie_pitch_inertia_kg_m2 = 750.0;
        odd.secondary_damping_n_s_per_m = 1.0;
        for v in [Vehicle::from_full(&metro_full()), odd] {
            let (k, c, m) = v.matrices();
            assert!(has_suspension_pattern(&k, &c, &m));
            let mut f = 0.1;
            while f < 5000.0 {
                let omega = 2.0 * std::f64::consts::PI * f;
                let s = condense_onto_wheels(&k, &c, &m, omega).unwrap();
                let dv = dynamic_stiffness(&k, &c, &m, omega);
                let dss = dv.fixed_view::<6, 6>(0, 0).into_owned();
                let dsw = dv.fixed_view::<6, 4>(0, 6).into_owned();
                let x = dss.lu().solve(&dsw).unwrap();
                let kw = dv.fixed_view::<4, 4>(6, 6).into_owned() - dsw.transpose() * x;
                let kscale = kw.iter().map(|z| z.norm()).fold(0.0, f64::max);
                let xscale = x.iter().map(|z| z.norm()).fold(0.0, f64::max);
                assert!(
                    (s.kw - kw).iter().all(|z| z.norm() <= 1e-10 * kscale),
                    "{f} Hz K_w"
                );
                assert!(
                    (s.x - x).iter().all(|z| z.norm() <= 1e-10 * xscale),
                    "{f} Hz X"
                );
                f *= 1.3;
            }
        }
        // A coupling the structured path does not handle is detected.
        let (mut k, c, m) = Vehicle::from_full(&metro_full()).matrices();
        k[(0, 6)] = 1.0;
        k[(6, 0)] = 1.0;
        assert!(!has_suspension_pattern(&k, &c, &m));
    }

    #[test]
    fn time_lags() {
        let v = metro_full();
        let t = v.time_lags_s(20.0);
        assert_eq!(t[0], 0.0);
        assert!(
            (t[1] - 2.2 / 20.0).abs() < 1e-12
                && (t[2] - 12.6 / 20.0).abs() < 1e-12
                && (t[3] - 14.8 / 20.0).abs() < 1e-12
        );
        // Full vehicle 38 t + 2×3 t + 4×1.5 t = 50 t ⇒ 61.3 kN per wheel (docs/model.md, "Vehicle and operating parameters").
        assert!((Vehicle::from_full(&v).static_wheel_load_n() - 61.3e3).abs() < 50.0);
    }
}
