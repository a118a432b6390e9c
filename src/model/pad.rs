//! Rail pad (fastener) stiffness and damping per rail seat, docs/model.md, "Rail pad".
//!
//! Storage stiffness follows the log–log law `K(f) = K0 · (max(f, f0)/f0)^k`, clamped at
//! `K0` below `f0` so that the static stiffness stays finite. Damping turns it into the
//! complex support stiffness `k*_s(f)` used by every track model.
//!
//! A pad may instead be a generalised Maxwell (Prony) series ([`PadDamping::Maxwell`]):
//! a spring, a dashpot and spring–dashpot arms in parallel. That form has an exact
//! time-domain realisation (one internal variable per arm), so the time-domain simulator
//! fits one to the configured pad and the frequency-domain engine can evaluate the
//! identical impedance.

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
    /// Generalised Maxwell series: `k* = k_∞ + iωc_∞ + Σ_i k_i iωτ_i/(1 + iωτ_i)`. The
    /// power-law fields of [`Pad`] are not used by this variant.
    Maxwell(MaxwellSeries),
}

/// Most arms a [`MaxwellSeries`] holds (fixed so that the series, and `PadDamping`, stay `Copy`).
pub const MAX_MAXWELL_ARMS: usize = 8;

/// One Maxwell arm: a spring `k` in series with a dashpot `k·τ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaxwellArm {
    /// Spring stiffness of the arm k_i (N/m), ≥ 0.
    pub stiffness_n_per_m: f64,
    /// Relaxation time τ_i = c_i/k_i (s), > 0.
    pub relaxation_time_s: f64,
}

/// Invalid generalised Maxwell series.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaxwellError {
    #[error("a Maxwell series holds at most {MAX_MAXWELL_ARMS} arms, got {0}")]
    TooManyArms(usize),
    #[error("Maxwell series {what} must be finite and non-negative, got {value}")]
    Negative { what: &'static str, value: f64 },
    #[error("Maxwell arm relaxation time must be finite and positive, got {0} s")]
    BadRelaxationTime(f64),
}

/// Generalised Maxwell (Prony) series of one rail seat: long-term spring k_∞ and dashpot
/// c_∞ in parallel with up to [`MAX_MAXWELL_ARMS`] spring–dashpot arms. Passive by
/// construction (all coefficients ≥ 0), static stiffness k_∞.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaxwellSeries {
    static_stiffness_n_per_m: f64,
    viscous_n_s_per_m: f64,
    arms: [MaxwellArm; MAX_MAXWELL_ARMS],
    len: usize,
}

impl MaxwellSeries {
    /// Series of the long-term spring k_∞ (N/m), parallel dashpot c_∞ (N·s/m) and `arms`.
    pub fn new(
        static_stiffness_n_per_m: f64,
        viscous_n_s_per_m: f64,
        arms: &[MaxwellArm],
    ) -> Result<Self, MaxwellError> {
        if arms.len() > MAX_MAXWELL_ARMS {
            return Err(MaxwellError::TooManyArms(arms.len()));
        }
        let check = |what, value: f64| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(MaxwellError::Negative { what, value })
            }
        };
        check("static stiffness", static_stiffness_n_per_m)?;
        check("viscous damping", viscous_n_s_per_m)?;
        let mut stored = [MaxwellArm {
            stiffness_n_per_m: 0.0,
            relaxation_time_s: 1.0,
        }; MAX_MAXWELL_ARMS];
        for (slot, arm) in stored.iter_mut().zip(arms) {
            check("arm stiffness", arm.stiffness_n_per_m)?;
            if !(arm.relaxation_time_s.is_finite() && arm.relaxation_time_s > 0.0) {
                return Err(MaxwellError::BadRelaxationTime(arm.relaxation_time_s));
            }
            *slot = *arm;
        }
        Ok(MaxwellSeries {
            static_stiffness_n_per_m,
            viscous_n_s_per_m,
            arms: stored,
            len: arms.len(),
        })
    }

    /// Long-term (static) spring k_∞ (N/m): the series' stiffness at f = 0.
    pub fn static_stiffness_n_per_m(&self) -> f64 {
        self.static_stiffness_n_per_m
    }

    /// Parallel dashpot c_∞ (N·s/m).
    pub fn viscous_n_s_per_m(&self) -> f64 {
        self.viscous_n_s_per_m
    }

    /// The arms, in the order given.
    pub fn arms(&self) -> &[MaxwellArm] {
        &self.arms[..self.len]
    }

    /// Complex stiffness `k_∞ + iωc_∞ + Σ k_i iωτ_i/(1 + iωτ_i)` (N/m) for e^{+iωt}.
    pub fn complex_stiffness(&self, freq_hz: f64) -> C64 {
        let omega = 2.0 * PI * freq_hz;
        let mut k = C64::new(
            self.static_stiffness_n_per_m,
            omega * self.viscous_n_s_per_m,
        );
        for arm in self.arms() {
            let wt = omega * arm.relaxation_time_s;
            let den = 1.0 + wt * wt;
            k += C64::new(wt * wt / den, wt / den) * arm.stiffness_n_per_m;
        }
        k
    }

    /// True if any dashpot carries force at f > 0.
    pub fn is_damped(&self) -> bool {
        self.viscous_n_s_per_m > 0.0 || self.arms().iter().any(|a| a.stiffness_n_per_m > 0.0)
    }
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

    /// Pad whose complex stiffness is exactly `series`. The power-law fields are set to a
    /// constant law at the series' static stiffness (f0 = 1 Hz, k = 0) and no temperature
    /// table: consumers that read the law directly (the natural-frequency analysis) see a
    /// constant pad.
    pub fn from_maxwell(series: MaxwellSeries) -> Self {
        Pad {
            k0_n_per_m: series.static_stiffness_n_per_m(),
            f0_hz: 1.0,
            exponent: 0.0,
            damping: PadDamping::Maxwell(series),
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

    /// Real (storage) stiffness K(f) in N/m (the series' real part for a Maxwell pad).
    pub fn storage_stiffness(&self, freq_hz: f64) -> f64 {
        if let PadDamping::Maxwell(series) = &self.damping {
            return series.complex_stiffness(freq_hz).re;
        }
        let (k0, k) = self.effective_k0_and_exponent();
        storage_law(k0, self.f0_hz, k, freq_hz)
    }

    /// Complex support stiffness k*_s(f) in N/m, for harmonic motion e^{+iωt}.
    pub fn complex_stiffness(&self, freq_hz: f64) -> C64 {
        let omega = 2.0 * PI * freq_hz;
        match self.damping {
            PadDamping::ViscousHysteretic {
                viscous_n_s_per_m,
                loss_factor,
            } => {
                let kf = self.storage_stiffness(freq_hz);
                C64::new(kf, kf * loss_factor + omega * viscous_n_s_per_m)
            }
            PadDamping::Causal => {
                let kf = self.storage_stiffness(freq_hz);
                let (_, k) = self.effective_k0_and_exponent();
                C64::new(kf, kf * (k * PI / 2.0).tan())
            }
            PadDamping::Maxwell(series) => series.complex_stiffness(freq_hz),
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
            PadDamping::Maxwell(series) => series.is_damped(),
        }
    }
}

/// `K0 · (max(f, f0)/f0)^k` — the clamped log–log law (N/m).
pub fn storage_law(k0_n_per_m: f64, f0_hz: f64, exponent: f64, freq_hz: f64) -> f64 {
    k0_n_per_m * (freq_hz.max(f0_hz) / f0_hz).powf(exponent)
}

/// Sleeper (mass per rail seat) on a foundation spring–dashpot, condensed in series with
/// the pad: `k_eff = k_s (k_b − ω²M_s) / (k_s + k_b − ω²M_s)` (docs/model.md, "Sleeper layer").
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
    fn power_law_checks() {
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
        // tan(0.131π/2) = 0.2087 (docs/model.md, "Pad damping models").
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
    fn maxwell_series_limits_and_validation() {
        let arm = |k, f: f64| MaxwellArm {
            stiffness_n_per_m: k,
            relaxation_time_s: 1.0 / (2.0 * PI * f),
        };
        let s = MaxwellSeries::new(1e7, 2e3, &[arm(4e6, 10.0), arm(6e6, 300.0)]).unwrap();
        // f = 0: the long-term spring alone; an arm at its relaxation frequency carries
        // k/2 + i k/2; far above every relaxation frequency all springs act in parallel.
        assert_eq!(s.complex_stiffness(0.0), C64::new(1e7, 0.0));
        let single = MaxwellSeries::new(0.0, 0.0, &[arm(4e6, 10.0)]).unwrap();
        let k = single.complex_stiffness(10.0);
        assert!((k - C64::new(2e6, 2e6)).norm() < 1e-6);
        let hi = s.complex_stiffness(1e6);
        assert!((hi.re / 2e7 - 1.0).abs() < 1e-3);
        // Passive: Im k ≥ 0 at every frequency.
        for f in [0.1, 1.0, 10.0, 100.0, 1e3, 1e4] {
            assert!(s.complex_stiffness(f).im >= 0.0);
        }
        let pad = Pad::from_maxwell(s);
        assert_eq!(pad.complex_stiffness(123.0), s.complex_stiffness(123.0));
        assert_eq!(pad.storage_stiffness(123.0), s.complex_stiffness(123.0).re);
        assert!(pad.is_damped());
        assert!(!Pad::from_maxwell(MaxwellSeries::new(1e7, 0.0, &[]).unwrap()).is_damped());
        assert!(MaxwellSeries::new(-1.0, 0.0, &[]).is_err());
        assert!(MaxwellSeries::new(1.0, f64::NAN, &[]).is_err());
        assert!(MaxwellSeries::new(1.0, 0.0, &[arm(1.0, 10.0); 9]).is_err());
        let bad_tau = MaxwellArm {
            stiffness_n_per_m: 1.0,
            relaxation_time_s: 0.0,
        };
        assert!(MaxwellSeries::new(1.0, 0.0, &[bad_tau]).is_err());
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
