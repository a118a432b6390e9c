//! A sequential test across passages: a two-sided CUSUM on the per-passage signed root of
//! the pad statistic, so a change too small for one passage (a single car, a slow drift of
//! the pad) is found after a few passages with a stated average run length (ARL) between
//! false alarms.
//!
//! **Score.** `z_n = sign(ln K̂0) √Λ_K0` of passage `n` ([`passage_score`]): `Λ_K0` the pad
//! part of the (composite-corrected) GLRT, so under "as calibrated" `z ~ N(0, 1)` (the
//! signed root of a χ²₁ likelihood ratio), and a K0 change shifts its mean by about
//! `ln(K0 scale)/σ_u` (the change in standard errors of one passage).
//!
//! **Test.** `C⁺_n = max(0, C⁺_{n−1} + z_n − κ)`, `C⁻_n = max(0, C⁻_{n−1} − z_n − κ)`; alarm when
//! either exceeds `h`, then both restart at 0. `κ = δ/2` is optimal (Page, Lorden) for a
//! shift of `δ` standard units.
//!
//! **ARL (Siegmund's approximation)** for unit-variance increments of mean `μ` on one side:
//! `ARL(μ) ≈ (e^{−2Δb} + 2Δb − 1)/(2Δ²)`, `Δ = μ − κ`, `b = h + 1.166` (`b²` at `Δ = 0`);
//! the two sides together: `1/ARL = 1/ARL⁺ + 1/ARL⁻` (Siegmund 1985, *Sequential Analysis*,
//! §X.2; Montgomery's *Statistical Quality Control* uses the same form). [`CusumConfig::for_arl`]
//! solves it for `h` (bisection); the approximation is checked by simulation with normal
//! increments (unit test) and on healthy passages (tests/identify.rs).
//!
//! The generator state is not tracked here: a generator change is a step of hundreds in
//! Λ, found by the per-passage test.

use serde::Serialize;

use super::IdentifyError;
use super::estimate::TrackStateFit;

/// The CUSUM's settings (standard units of the per-passage score).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CusumConfig {
    /// Reference value κ (≥ 0): half the shift the test is tuned to.
    pub reference: f64,
    /// Decision threshold h (> 0).
    pub threshold: f64,
}

/// One-sided ARL by Siegmund's approximation for unit-variance increments of mean
/// `mean`, reference `reference` and threshold `threshold` (passages).
pub fn siegmund_arl(mean: f64, reference: f64, threshold: f64) -> f64 {
    let d = mean - reference;
    let b = threshold + 1.166;
    if d.abs() < 1e-9 {
        return b * b;
    }
    ((-2.0 * d * b).exp() + 2.0 * d * b - 1.0) / (2.0 * d * d)
}

impl CusumConfig {
    /// Two-sided ARL at a score mean shift of `mean` standard units.
    pub fn arl(&self, mean: f64) -> f64 {
        let up = siegmund_arl(mean, self.reference, self.threshold);
        let down = siegmund_arl(-mean, self.reference, self.threshold);
        1.0 / (1.0 / up + 1.0 / down)
    }

    /// Tuned to a shift of `shift` standard units (`κ = shift/2`) with an in-control
    /// two-sided ARL of `arl0_passages` (Siegmund), `h` by bisection.
    pub fn for_arl(arl0_passages: f64, shift: f64) -> Result<CusumConfig, IdentifyError> {
        if !(arl0_passages.is_finite() && arl0_passages >= 2.0 && arl0_passages <= 1e9) {
            return Err(IdentifyError::invalid(
                "arl0_passages",
                arl0_passages,
                "must be in [2, 1e9] passages",
            ));
        }
        if !(shift.is_finite() && shift > 0.0 && shift <= 20.0) {
            return Err(IdentifyError::invalid(
                "shift",
                shift,
                "must be in (0, 20] standard units",
            ));
        }
        let reference = 0.5 * shift;
        let arl = |h: f64| {
            CusumConfig {
                reference,
                threshold: h,
            }
            .arl(0.0)
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        while arl(hi) < arl0_passages {
            hi *= 2.0;
            if hi > 1e6 {
                return Err(IdentifyError::invalid(
                    "arl0_passages",
                    arl0_passages,
                    "not reachable",
                ));
            }
        }
        if arl(lo) >= arl0_passages {
            return Err(IdentifyError::invalid(
                "arl0_passages",
                arl0_passages,
                format!("below the ARL of h = 0 ({:.2} passages)", arl(lo)),
            ));
        }
        for _ in 0..100 {
            let m = 0.5 * (lo + hi);
            if arl(m) < arl0_passages {
                lo = m;
            } else {
                hi = m;
            }
        }
        Ok(CusumConfig {
            reference,
            threshold: hi,
        })
    }

    fn validate(&self) -> Result<(), IdentifyError> {
        if !(self.reference.is_finite() && self.reference >= 0.0) {
            return Err(IdentifyError::invalid(
                "reference",
                self.reference,
                "must be finite and ≥ 0",
            ));
        }
        if !(self.threshold.is_finite() && self.threshold > 0.0) {
            return Err(IdentifyError::invalid(
                "threshold",
                self.threshold,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

/// The per-passage score `sign(ln K̂0) √Λ_K0` (see the module docs), with K̂0 the estimate
/// under the declared generator state (the state `Λ_K0` is computed in; `k0_scale` is the
/// best state's and differs when the generator is flipped).
pub fn passage_score(fit: &TrackStateFit) -> f64 {
    let r = fit.glrt.statistic_k0.max(0.0).sqrt();
    if fit.per_state[0].1 < 1.0 { -r } else { r }
}

/// Direction of a CUSUM alarm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Drift {
    /// K0 above the calibrated value (hardened pads).
    Stiffer,
    /// K0 below the calibrated value (softened pads).
    Softer,
}

/// The CUSUM after one passage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CusumState {
    /// Score of this passage.
    pub score: f64,
    /// Upper sum C⁺ (after the update, before any restart).
    pub upper: f64,
    /// Lower sum C⁻.
    pub lower: f64,
    /// Passages since the last restart, this one included.
    pub passages: usize,
    /// The alarm, if this passage raised one (the sums then restart).
    pub alarm: Option<Drift>,
}

/// The two-sided CUSUM (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Cusum {
    cfg: CusumConfig,
    upper: f64,
    lower: f64,
    passages: usize,
}

impl Cusum {
    /// A CUSUM at rest.
    pub fn new(cfg: CusumConfig) -> Result<Cusum, IdentifyError> {
        cfg.validate()?;
        Ok(Cusum {
            cfg,
            upper: 0.0,
            lower: 0.0,
            passages: 0,
        })
    }

    /// Its settings.
    pub fn config(&self) -> &CusumConfig {
        &self.cfg
    }

    /// Adds one identified passage.
    pub fn update(&mut self, fit: &TrackStateFit) -> CusumState {
        self.update_score(passage_score(fit))
    }

    /// Adds one passage's score; a non-finite score is ignored (state unchanged, no alarm).
    pub fn update_score(&mut self, score: f64) -> CusumState {
        if !score.is_finite() {
            return CusumState {
                score,
                upper: self.upper,
                lower: self.lower,
                passages: self.passages,
                alarm: None,
            };
        }
        let k = self.cfg.reference;
        self.upper = (self.upper + score - k).max(0.0);
        self.lower = (self.lower - score - k).max(0.0);
        self.passages += 1;
        let alarm = if self.upper > self.cfg.threshold {
            Some(Drift::Stiffer)
        } else if self.lower > self.cfg.threshold {
            Some(Drift::Softer)
        } else {
            None
        };
        let state = CusumState {
            score,
            upper: self.upper,
            lower: self.lower,
            passages: self.passages,
            alarm,
        };
        if alarm.is_some() {
            self.reset();
        }
        state
    }

    /// Restarts both sums (e.g. after maintenance or a new calibration).
    pub fn reset(&mut self) {
        self.upper = 0.0;
        self.lower = 0.0;
        self.passages = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    /// Run lengths of the CUSUM on N(mean, 1) increments, `runs` runs (fixed seed).
    fn mean_run_length(cfg: CusumConfig, mean: f64, runs: usize, seed: u64) -> f64 {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut total = 0usize;
        for _ in 0..runs {
            let mut c = Cusum::new(cfg).unwrap();
            let mut n = 0;
            loop {
                n += 1;
                let z: f64 = rng.sample(StandardNormal);
                if c.update_score(mean + z).alarm.is_some() || n >= 100_000 {
                    break;
                }
            }
            total += n;
        }
        total as f64 / runs as f64
    }

    /// Siegmund's approximation against simulation with normal increments (independent of
    /// the formula): in control (ARL0 = 100 by construction) and at the design shift δ = 2.
    /// Tolerance: run lengths are roughly geometric, so the mean of 2000 runs has relative
    /// s.d. ≈ 1/√2000 = 2.2 %; Siegmund's approximation is quoted accurate to a few per cent
    /// for h ≳ 2: required within ±12 % in control and ±15 % (≈ 0.4 passage) out of control.
    #[test]
    fn siegmund_arl_matches_simulation() {
        let cfg = CusumConfig::for_arl(100.0, 2.0).unwrap();
        assert!((cfg.arl(0.0) / 100.0 - 1.0).abs() < 1e-9);
        let arl0 = mean_run_length(cfg, 0.0, 2000, 1);
        let arl1 = mean_run_length(cfg, 2.0, 2000, 2);
        eprintln!(
            "h = {:.3}: ARL0 simulated {arl0:.1} (Siegmund 100), ARL at δ = 2: {arl1:.2} (Siegmund {:.2})",
            cfg.threshold,
            cfg.arl(2.0)
        );
        assert!((arl0 / 100.0 - 1.0).abs() < 0.12, "{arl0}");
        assert!((arl1 / cfg.arl(2.0) - 1.0).abs() < 0.15, "{arl1}");
    }

    /// Closed form at Δ = 0: ARL = (h + 1.166)²; limits of the one-sided formula for
    /// large positive drift: ≈ (h + 1.166)/Δ (relative difference 1/(2Δb) = 1e-3 at Δb = 500;
    /// required to 1e-2).
    #[test]
    fn siegmund_limits() {
        assert!((siegmund_arl(1.0, 1.0, 3.0) - 4.166f64.powi(2)).abs() < 1e-9);
        let a = siegmund_arl(101.0, 1.0, 3.834);
        assert!((a / (5.0 / 100.0) - 1.0).abs() < 1e-2, "{a}");
    }

    /// The recursion by hand: scores 1, 2, −4 with κ = 0.5, h = 2.
    #[test]
    fn recursion_and_alarm() {
        let mut c = Cusum::new(CusumConfig {
            reference: 0.5,
            threshold: 2.0,
        })
        .unwrap();
        let s = c.update_score(1.0);
        assert_eq!((s.upper, s.lower, s.alarm), (0.5, 0.0, None));
        let s = c.update_score(2.0);
        assert_eq!((s.upper, s.lower, s.alarm), (2.0, 0.0, None));
        let s = c.update_score(f64::NAN);
        assert_eq!((s.upper, s.passages, s.alarm), (2.0, 2, None));
        let s = c.update_score(-4.0);
        assert_eq!((s.upper, s.lower, s.alarm), (0.0, 3.5, Some(Drift::Softer)));
        let s = c.update_score(0.0);
        assert_eq!((s.upper, s.lower, s.passages), (0.0, 0.0, 1));
        assert!(
            Cusum::new(CusumConfig {
                reference: 0.5,
                threshold: 0.0
            })
            .is_err()
        );
        assert!(CusumConfig::for_arl(1.0, 2.0).is_err());
        assert!(CusumConfig::for_arl(100.0, f64::NAN).is_err());
    }
}
