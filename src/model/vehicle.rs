//! 10-DOF vertical vehicle per rail (physics.md §7): car body bounce/pitch, two bogies
//! bounce/pitch, four wheels. z positive down, pitch positive nose down.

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
        // Deflections (positive = compression), physics.md §7.3; bool = secondary.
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
    fn stiffness_matrix_matches_the_typed_table_of_physics_md_7_3() {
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
    fn clamped_wheel_frequencies_match_physics_md_7_4() {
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
        // Stated to 2 significant figures in physics.md, so ±0.01 / ±0.1 Hz.
        assert!(
            (f[0] - 0.91).abs() < 0.01 && (f[1] - 0.95).abs() < 0.01,
            "{f:?}"
        );
        assert!(
            f.iter().any(|x| (x - 7.5).abs() < 0.1) && f.iter().any(|x| (x - 9.6).abs() < 0.1),
            "{f:?}"
        );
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
        // Full vehicle 38 t + 2×3 t + 4×1.5 t = 50 t ⇒ 61.3 kN per wheel (physics.md §12.2).
        assert!((Vehicle::from_full(&v).static_wheel_load_n() - 61.3e3).abs() < 50.0);
    }
}
