//! Generalised Maxwell (Prony) fit of a pad's complex stiffness, so that the
//! frequency-dependent pad has an exact time-domain form (one internal variable per arm).
//!
//! Model: `k(ω) = k_∞ + iωc_∞ + Σ_i k_i iωτ_i/(1 + iωτ_i)` with all coefficients ≥ 0
//! (passive, hence unconditionally stable in the trapezoidal/Newmark integration).
//! For fixed relaxation times the coefficients follow from a non-negative linear least
//! squares on the relative complex error `(k(ω_m) − k*(ω_m))/|k*(ω_m)|` over log-spaced
//! frequencies of the fit band; the relaxation times are then refined by a pattern search
//! in log τ (variable projection). The result is the [`MaxwellSeries`] both engines use:
//! the frequency-domain engine evaluates it through [`Pad::from_maxwell`].

use super::error::TimeDomainError;
use super::nnls::nnls;
use crate::model::linalg::C64;
use crate::model::pad::{MAX_MAXWELL_ARMS, MaxwellArm, MaxwellSeries, Pad, PadDamping};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// Settings of the pad fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PadFitConfig {
    /// Number of Maxwell arms (1 … [`MAX_MAXWELL_ARMS`]; 4–6 is enough for a power law
    /// over three decades).
    pub arms: usize,
    /// Fit band (Hz): the pad's valid band.
    pub fmin_hz: f64,
    pub fmax_hz: f64,
    /// Log-spaced fit frequencies.
    pub points: usize,
}

impl Default for PadFitConfig {
    fn default() -> Self {
        PadFitConfig {
            arms: 5,
            fmin_hz: 1.0,
            fmax_hz: 1000.0,
            points: 121,
        }
    }
}

/// A fitted series and its error against the configured pad on the fit frequencies.
#[derive(Clone, Debug, PartialEq)]
pub struct PadFit {
    pub series: MaxwellSeries,
    pub freq_hz: Vec<f64>,
    /// |k_fit| / |k_target| − 1 per fit frequency.
    pub magnitude_error: Vec<f64>,
    /// arg k_fit − arg k_target per fit frequency (degrees).
    pub phase_error_deg: Vec<f64>,
}

impl PadFit {
    /// Largest |magnitude error| over the fit band (fraction).
    pub fn max_magnitude_error(&self) -> f64 {
        self.magnitude_error.iter().fold(0.0, |m, e| m.max(e.abs()))
    }

    /// Largest |phase error| over the fit band (degrees).
    pub fn max_phase_error_deg(&self) -> f64 {
        self.phase_error_deg.iter().fold(0.0, |m, e| m.max(e.abs()))
    }
}

impl PadFitConfig {
    fn validate(&self) -> Result<(), TimeDomainError> {
        let bad = |name, value: f64, reason| {
            Err(TimeDomainError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if self.arms == 0 || self.arms > MAX_MAXWELL_ARMS {
            return bad("pad_fit.arms", self.arms as f64, "must be 1 to 8");
        }
        if !(self.fmin_hz > 0.0 && self.fmin_hz.is_finite()) {
            return bad("pad_fit.fmin_hz", self.fmin_hz, "must be positive");
        }
        if !(self.fmax_hz > self.fmin_hz * 1.01 && self.fmax_hz.is_finite()) {
            return bad("pad_fit.fmax_hz", self.fmax_hz, "must exceed fmin_hz");
        }
        if self.points < 2 * (self.arms + 2) || self.points > 100_000 {
            return bad(
                "pad_fit.points",
                self.points as f64,
                "must be at least 2·(arms + 2) and at most 100000",
            );
        }
        Ok(())
    }

    /// The log-spaced fit frequencies (Hz).
    pub fn frequencies(&self) -> Vec<f64> {
        let n = self.points;
        (0..n)
            .map(|i| self.fmin_hz * (self.fmax_hz / self.fmin_hz).powf(i as f64 / (n - 1) as f64))
            .collect()
    }
}

/// Fits a Maxwell series to `pad` over the band of `cfg`. A pad that already is a Maxwell
/// series is returned unchanged (zero error).
pub fn fit_pad(pad: &Pad, cfg: &PadFitConfig) -> Result<PadFit, TimeDomainError> {
    cfg.validate()?;
    let freq = cfg.frequencies();
    let target: Vec<C64> = freq.iter().map(|&f| pad.complex_stiffness(f)).collect();
    if let Some(i) = target
        .iter()
        .position(|k| !(k.is_finite() && k.norm() > 0.0))
    {
        return Err(TimeDomainError::PadTargetNotFinite { freq_hz: freq[i] });
    }
    let series = match pad.damping {
        PadDamping::Maxwell(s) => s,
        _ => fit_series(&freq, &target, pad.complex_stiffness(0.0).re, cfg)?,
    };
    let mut magnitude_error = Vec::with_capacity(freq.len());
    let mut phase_error_deg = Vec::with_capacity(freq.len());
    for (f, t) in freq.iter().zip(&target) {
        let k = series.complex_stiffness(*f);
        magnitude_error.push(k.norm() / t.norm() - 1.0);
        phase_error_deg.push((k / t).arg().to_degrees());
    }
    Ok(PadFit {
        series,
        freq_hz: freq,
        magnitude_error,
        phase_error_deg,
    })
}

/// Weighted design matrix for relaxation times `tau` with the long-term spring fixed at
/// `k_static`: columns c_∞, k_1 … k_N; rows (Re, Im) of each frequency divided by |k*|,
/// right-hand side k* − k_static; each column scaled to unit norm (returned scales undo
/// it).
fn design(
    freq: &[f64],
    target: &[C64],
    k_static: f64,
    tau: &[f64],
) -> (DMatrix<f64>, DVector<f64>, Vec<f64>) {
    let m = freq.len();
    let ncol = 1 + tau.len();
    let mut a = DMatrix::<f64>::zeros(2 * m, ncol);
    let mut b = DVector::<f64>::zeros(2 * m);
    for (r, (&f, t)) in freq.iter().zip(target).enumerate() {
        let w = 1.0 / t.norm();
        let omega = 2.0 * PI * f;
        a[(2 * r + 1, 0)] = omega * w;
        for (i, &ti) in tau.iter().enumerate() {
            let wt = omega * ti;
            let den = 1.0 + wt * wt;
            a[(2 * r, 1 + i)] = wt * wt / den * w;
            a[(2 * r + 1, 1 + i)] = wt / den * w;
        }
        b[2 * r] = (t.re - k_static) * w;
        b[2 * r + 1] = t.im * w;
    }
    let mut scales = Vec::with_capacity(ncol);
    for j in 0..ncol {
        let s = a.column(j).norm().max(1e-300);
        a.column_mut(j).scale_mut(1.0 / s);
        scales.push(1.0 / s);
    }
    (a, b, scales)
}

/// NNLS coefficients (c_∞, k_1 … k_N) and residual for fixed relaxation times.
fn solve_for(freq: &[f64], target: &[C64], k_static: f64, tau: &[f64]) -> Option<(Vec<f64>, f64)> {
    let (a, b, scales) = design(freq, target, k_static, tau);
    let (x, r) = nnls(&a, &b)?;
    Some((x.iter().zip(&scales).map(|(v, s)| v * s).collect(), r))
}

/// Candidate relaxation frequencies per decade in the first (dictionary) stage.
const DICTIONARY_PER_DECADE: f64 = 8.0;

/// Fit with the static stiffness held at `k_static` (the configured pad's stiffness at
/// 0 Hz, so that static deflections are the pad's). Stage 1: NNLS over a dictionary of
/// relaxation frequencies from a decade below to a decade above the band (the convex
/// problem's optimum picks a sparse set). Stage 2: greedy removal of the least useful arm
/// down to `cfg.arms`. Stage 3: pattern search on log τ of the survivors.
fn fit_series(
    freq: &[f64],
    target: &[C64],
    k_static: f64,
    cfg: &PadFitConfig,
) -> Result<MaxwellSeries, TimeDomainError> {
    let degenerate = TimeDomainError::InvalidParameter {
        name: "pad",
        value: f64::NAN,
        reason: "the Maxwell least-squares problem is degenerate",
    };
    let (lo, hi) = (
        (1.0 / (2.0 * PI * cfg.fmax_hz * 10.0)).log10(),
        (1.0 / (2.0 * PI * cfg.fmin_hz / 10.0)).log10(),
    );
    let count = ((hi - lo) * DICTIONARY_PER_DECADE).ceil() as usize + 1;
    let dictionary: Vec<f64> = (0..count)
        .map(|i| lo + (hi - lo) * i as f64 / (count - 1) as f64)
        .collect();
    let tau_of = |lt: &[f64]| -> Vec<f64> { lt.iter().map(|v| 10f64.powf(*v)).collect() };
    let (coef, _) =
        solve_for(freq, target, k_static, &tau_of(&dictionary)).ok_or(degenerate.clone())?;
    let mut log_tau: Vec<f64> = dictionary
        .iter()
        .zip(&coef[1..])
        .filter(|(_, k)| **k > 0.0)
        .map(|(t, _)| *t)
        .collect();
    let cost = |lt: &[f64]| -> f64 {
        solve_for(freq, target, k_static, &tau_of(lt)).map_or(f64::INFINITY, |(_, r)| r)
    };
    while log_tau.len() > cfg.arms {
        let drop = (0..log_tau.len())
            .map(|i| {
                let mut t = log_tau.clone();
                t.remove(i);
                (i, cost(&t))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(i, _)| i);
        log_tau.remove(drop);
    }
    // Unused arm slots (the dictionary optimum needed fewer) start mid-band.
    while log_tau.len() < cfg.arms {
        log_tau.push((1.0 / (2.0 * PI * (cfg.fmin_hz * cfg.fmax_hz).sqrt())).log10());
    }
    let mut best = cost(&log_tau);
    let mut step = 0.125; // decades
    while step > 1e-4 {
        let mut improved = false;
        for i in 0..log_tau.len() {
            for dir in [1.0, -1.0] {
                let mut trial = log_tau.clone();
                trial[i] = (trial[i] + dir * step).clamp(lo, hi);
                let c = cost(&trial);
                if c < best * (1.0 - 1e-12) {
                    best = c;
                    log_tau = trial;
                    improved = true;
                }
            }
        }
        if !improved {
            step /= 2.0;
        }
    }
    let tau = tau_of(&log_tau);
    let (coef, _) = solve_for(freq, target, k_static, &tau).ok_or(degenerate)?;
    let mut arms: Vec<MaxwellArm> = tau
        .iter()
        .zip(&coef[1..])
        .filter(|(_, k)| **k > 0.0)
        .map(|(t, k)| MaxwellArm {
            stiffness_n_per_m: *k,
            relaxation_time_s: *t,
        })
        .collect();
    arms.sort_by(|a, b| b.relaxation_time_s.total_cmp(&a.relaxation_time_s));
    Ok(MaxwellSeries::new(k_static, coef[0], &arms)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_maxwell_target_is_recovered() {
        // Target built from a known two-arm series inside the band: the fit must
        // reproduce it to near round-off (its class contains the target).
        let truth = MaxwellSeries::new(
            1.0e7,
            2.0e4,
            &[
                MaxwellArm {
                    stiffness_n_per_m: 5e6,
                    relaxation_time_s: 1.0 / (2.0 * PI * 30.0),
                },
                MaxwellArm {
                    stiffness_n_per_m: 8e6,
                    relaxation_time_s: 1.0 / (2.0 * PI * 300.0),
                },
            ],
        )
        .unwrap();
        let pad = Pad::from_maxwell(truth);
        // Same pad through the generic fitter (pretend it is not Maxwell).
        let cfg = PadFitConfig {
            arms: 2,
            ..PadFitConfig::default()
        };
        let freq = cfg.frequencies();
        let target: Vec<C64> = freq.iter().map(|&f| pad.complex_stiffness(f)).collect();
        let s = fit_series(&freq, &target, truth.static_stiffness_n_per_m(), &cfg).unwrap();
        for f in &freq {
            let e = (s.complex_stiffness(*f) - truth.complex_stiffness(*f)).norm()
                / truth.complex_stiffness(*f).norm();
            assert!(e < 1e-4, "{f} Hz: {e}");
        }
        // A Maxwell pad passes through unchanged.
        let fit = fit_pad(&pad, &cfg).unwrap();
        assert_eq!(fit.series, truth);
        assert_eq!(fit.max_magnitude_error(), 0.0);
    }

    #[test]
    fn bad_settings_are_rejected() {
        let pad = Pad::constant(
            1e7,
            PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: 1e4,
                loss_factor: 0.0,
            },
        );
        for cfg in [
            PadFitConfig {
                arms: 0,
                ..Default::default()
            },
            PadFitConfig {
                arms: 9,
                ..Default::default()
            },
            PadFitConfig {
                fmin_hz: -1.0,
                ..Default::default()
            },
            PadFitConfig {
                fmax_hz: 0.5,
                ..Default::default()
            },
            PadFitConfig {
                points: 3,
                ..Default::default()
            },
        ] {
            assert!(fit_pad(&pad, &cfg).is_err(), "{cfg:?}");
        }
    }
}
