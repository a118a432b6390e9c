//! Rail pad (fastener) stiffness and damping per rail seat, physics.md §2.
//!
//! Storage stiffness follows the log–log law `K(f) = K0 · (max(f, f0)/f0)^k`, clamped at
//! `K0` below `f0` so that the static stiffness stays finite. Damping turns it into the
//! complex support stiffness `k*_s(f)` used by every track model.

use super::linalg::C64;
use std::f64::consts::PI;

/// How the pad dissipates energy. Viscous and loss-factor terms may be combined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PadDamping {
    /// `k* = K(f)(1 + iη) + iωc`: viscous dashpot `c` (N·s/m) plus hysteretic loss factor η.
    ViscousHysteretic {
        viscous_n_s_per_m: f64,
        loss_factor: f64,
    },
    /// `k* = K(f)(1 + i·tan(kπ/2))`: the phase a modulus ∝ (iω)^k carries, i.e. the
    /// Kramers–Kronig-consistent companion of the power law.
    Causal,
}

/// Optional temperature dependence: rows of (temperature °C, K0 scale, exponent scale),
/// linearly interpolated and clamped at the table ends.
#[derive(Clone, Debug, PartialEq)]
pub struct PadTemperatureTable {
    pub rows: Vec<(f64, f64, f64)>,
    pub temperature_c: f64,
}

impl PadTemperatureTable {
    /// (K0 scale, exponent scale) at the configured temperature.
    pub fn scales(&self) -> (f64, f64) {
        let rows = &self.rows;
        let t = self.temperature_c;
        if rows.is_empty() {
            return (1.0, 1.0);
        }
        if t <= rows[0].0 {
            return (rows[0].1, rows[0].2);
        }
        for w in rows.windows(2) {
            let (a, b) = (w[0], w[1]);
            if t <= b.0 {
                let s = (t - a.0) / (b.0 - a.0);
                return (a.1 + s * (b.1 - a.1), a.2 + s * (b.2 - a.2));
            }
        }
        let last = rows[rows.len() - 1];
        (last.1, last.2)
    }
}

/// One rail pad (one rail seat).
#[derive(Clone, Debug, PartialEq)]
pub struct Pad {
    /// Low-frequency stiffness K0 measured at `f0_hz` (N/m).
    pub k0_n_per_m: f64,
    /// Reference frequency of K0 (Hz).
    pub f0_hz: f64,
    /// Log–log slope k of stiffness against frequency (dimensionless).
    pub exponent: f64,
    pub damping: PadDamping,
    pub temperature: Option<PadTemperatureTable>,
}

impl Pad {
    /// Pad with constant stiffness (`k = 0`) and the given damping.
    pub fn constant(k_n_per_m: f64, damping: PadDamping) -> Self {
        Pad {
            k0_n_per_m: k_n_per_m,
            f0_hz: 1.0,
            exponent: 0.0,
            damping,
            temperature: None,
        }
    }

    /// (K0, k) after the optional temperature table.
    pub fn effective_k0_and_exponent(&self) -> (f64, f64) {
        match &self.temperature {
            Some(t) => {
                let (ks, es) = t.scales();
                (self.k0_n_per_m * ks, self.exponent * es)
            }
            None => (self.k0_n_per_m, self.exponent),
        }
    }

    /// Real (storage) stiffness K(f) in N/m.
    pub fn storage_stiffness(&self, freq_hz: f64) -> f64 {
        let (k0, k) = self.effective_k0_and_exponent();
        storage_law(k0, self.f0_hz, k, freq_hz)
    }

    /// Complex support stiffness k*_s(f) in N/m, for harmonic motion e^{+iωt}.
    pub fn complex_stiffness(&self, freq_hz: f64) -> C64 {
        let kf = self.storage_stiffness(freq_hz);
        let omega = 2.0 * PI * freq_hz;
        match self.damping {
            PadDamping::ViscousHysteretic {
                viscous_n_s_per_m,
                loss_factor,
            } => C64::new(kf, kf * loss_factor + omega * viscous_n_s_per_m),
            PadDamping::Causal => {
                let (_, k) = self.effective_k0_and_exponent();
                C64::new(kf, kf * (k * PI / 2.0).tan())
            }
        }
    }

    /// True if the pad dissipates energy at f > 0.
    pub fn is_damped(&self) -> bool {
        match self.damping {
            PadDamping::ViscousHysteretic {
                viscous_n_s_per_m,
                loss_factor,
            } => viscous_n_s_per_m > 0.0 || loss_factor > 0.0,
            PadDamping::Causal => self.effective_k0_and_exponent().1 > 0.0,
        }
    }
}

/// `K0 · (max(f, f0)/f0)^k` — the clamped log–log law (N/m).
pub fn storage_law(k0_n_per_m: f64, f0_hz: f64, exponent: f64, freq_hz: f64) -> f64 {
    k0_n_per_m * (freq_hz.max(f0_hz) / f0_hz).powf(exponent)
}

/// Sleeper (mass per rail seat) on a foundation spring–dashpot, condensed in series with
/// the pad: `k_eff = k_s (k_b − ω²M_s) / (k_s + k_b − ω²M_s)` (physics.md §2.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SleeperLayer {
    /// Sleeper mass carried by one rail seat (kg).
    pub mass_kg: f64,
    /// Foundation (ballast) stiffness under one rail seat (N/m).
    pub foundation_stiffness_n_per_m: f64,
    /// Foundation damping under one rail seat (N·s/m).
    pub foundation_damping_n_s_per_m: f64,
}

impl SleeperLayer {
    /// Effective support stiffness of pad `k_pad` in series with this layer at `freq_hz`.
    pub fn in_series(&self, k_pad: C64, freq_hz: f64) -> C64 {
        let omega = 2.0 * PI * freq_hz;
        let kb = C64::new(
            self.foundation_stiffness_n_per_m - omega * omega * self.mass_kg,
            omega * self.foundation_damping_n_s_per_m,
        );
        k_pad * kb / (k_pad + kb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gj3() -> Pad {
        Pad {
            k0_n_per_m: 1.6e7,
            f0_hz: 4.0,
            exponent: 0.131,
            damping: PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: 5e4,
                loss_factor: 0.0,
            },
            temperature: None,
        }
    }

    #[test]
    fn power_law_checks_of_physics_md_14() {
        let p = gj3();
        assert_eq!(p.storage_stiffness(2.0), 1.6e7, "clamped below f0");
        assert_eq!(p.storage_stiffness(4.0), 1.6e7);
        assert_eq!(p.storage_stiffness(0.0), 1.6e7, "finite static stiffness");
        // (159/4)^0.131 = 1.6197 (hand arithmetic: ln 39.75 = 3.68261, ×0.131 = 0.482422).
        let r = p.storage_stiffness(159.0) / 1.6e7;
        assert!((r - 0.482422_f64.exp()).abs() < 1e-5, "{r}");
        assert!((r - 1.620).abs() < 5e-4);
    }

    #[test]
    fn damping_models() {
        let p = gj3();
        let k = p.complex_stiffness(100.0);
        assert!((k.im - 2.0 * PI * 100.0 * 5e4).abs() < 1e-6);
        let causal = Pad {
            damping: PadDamping::Causal,
            ..gj3()
        };
        let kc = causal.complex_stiffness(100.0);
        // tan(0.131π/2) = 0.2087 (physics.md §2.2).
        assert!((kc.im / kc.re - 0.2087).abs() < 1e-4);
    }

    #[test]
    fn sleeper_limits() {
        let kp = C64::new(1.6e7, 3e5);
        let stiff = SleeperLayer {
            mass_kg: 100.0,
            foundation_stiffness_n_per_m: 1e18,
            foundation_damping_n_s_per_m: 0.0,
        };
        assert!((stiff.in_series(kp, 50.0) - kp).norm() < 1e-6 * kp.norm());
        let massless = SleeperLayer {
            mass_kg: 0.0,
            foundation_stiffness_n_per_m: 4e7,
            foundation_damping_n_s_per_m: 0.0,
        };
        let series = kp * 4e7 / (kp + 4e7);
        assert!((massless.in_series(kp, 50.0) - series).norm() < 1e-9 * series.norm());
    }

    #[test]
    fn temperature_table_interpolates_and_clamps() {
        let t = |temp| PadTemperatureTable {
            rows: vec![(-20.0, 2.0, 1.5), (20.0, 1.0, 1.0)],
            temperature_c: temp,
        };
        assert_eq!(t(0.0).scales(), (1.5, 1.25));
        assert_eq!(t(-40.0).scales(), (2.0, 1.5));
        assert_eq!(t(40.0).scales(), (1.0, 1.0));
    }
}
