//! The generalised likelihood-ratio test of "track state as calibrated" against "changed".
//!
//! `Λ = 2 [max_{g, K0} ℓ − ℓ(calibrated)]`, the maximum over the pad-stiffness scale (the
//! passage's level and the sensor gains profiled under both hypotheses) and over the
//! generator as calibrated or flipped. Under "as calibrated" the K0 part is one free
//! parameter nested in the null, so by Wilks' theorem `Λ ~ χ²₁` and the threshold for a
//! per-passage false-alarm probability α is the χ²₁ quantile at `1 − α` (6.63 at 1 %). The
//! generator state is discrete and not nested, so Wilks does not cover it; the flipped
//! state moves the high-frequency rail peak by tens of hertz and, under the null, its
//! likelihood lies far below the calibrated one, so it adds little to the false alarms —
//! this is checked empirically (tests/identify.rs), not assumed.
//!
//! **Composite-likelihood correction.** The likelihood treats the (decimated) bins as
//! independent Gamma variables; the model's inter-wheel ripple correlates bins further apart
//! and segments more than one hop apart ([`super::kernel::CovarianceKernel`]), so the score's
//! actual variance `J̃` exceeds the curvature `H̃` the likelihood assumes, and under the null
//! `Λ ≈ λ χ²₁` with `λ = J̃/H̃` (Kent 1982; Varin, Reid & Firth 2011, composite likelihood).
//! The statistics are divided by `λ`, computed per passage at the calibrated state from the
//! exact bin covariance of the model spectrum ([`super::likelihood::MeasuredBins::sandwich`]).
//! The same `λ` scales the discrete generator alternative (an approximation: its own score
//! direction differs, but under the null that statistic lies far below the threshold).

use serde::Serialize;

use super::IdentifyError;
use crate::spectra::chi2_quantile;

/// The test's statistics and decision.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Glrt {
    /// `Λ` (see the module docs).
    pub statistic: f64,
    /// `2 [max_{K0} ℓ(generator as calibrated) − ℓ(calibrated)]`: the pad part.
    pub statistic_k0: f64,
    /// `2 [max_{K0} ℓ(generator flipped) − max_{K0} ℓ(as calibrated)]`: > 0 favours a
    /// changed generator.
    pub statistic_generator: f64,
    /// Threshold for the stated false-alarm probability.
    pub threshold: f64,
    /// Per-passage false-alarm probability the threshold is set for.
    pub false_alarm_probability: f64,
    /// `statistic > threshold`.
    pub changed: bool,
    /// Composite-likelihood scale `λ = J̃/H̃` the statistics were divided by (1: none).
    pub composite_scale: f64,
}

/// Wilks threshold: χ²₁ quantile at `1 − α`.
pub fn wilks_threshold(false_alarm_probability: f64) -> Result<f64, IdentifyError> {
    if !(false_alarm_probability > 0.0 && false_alarm_probability < 0.5) {
        return Err(IdentifyError::invalid(
            "false_alarm_probability",
            false_alarm_probability,
            "must be in (0, 0.5)",
        ));
    }
    chi2_quantile(1.0, 1.0 - false_alarm_probability).map_err(|e| {
        IdentifyError::invalid(
            "false_alarm_probability",
            false_alarm_probability,
            e.to_string(),
        )
    })
}

impl Glrt {
    /// The test from the maximised log-likelihoods, without composite correction.
    pub fn new(
        loglik_calibrated: f64,
        loglik_max_as_calibrated: f64,
        loglik_max_flipped: f64,
        false_alarm_probability: f64,
    ) -> Result<Glrt, IdentifyError> {
        Self::with_scale(
            loglik_calibrated,
            loglik_max_as_calibrated,
            loglik_max_flipped,
            false_alarm_probability,
            1.0,
        )
    }

    /// The test with every statistic divided by the composite-likelihood scale
    /// `composite_scale` (λ, see the module docs), which must be finite and > 0.
    pub fn with_scale(
        loglik_calibrated: f64,
        loglik_max_as_calibrated: f64,
        loglik_max_flipped: f64,
        false_alarm_probability: f64,
        composite_scale: f64,
    ) -> Result<Glrt, IdentifyError> {
        let threshold = wilks_threshold(false_alarm_probability)?;
        if !(composite_scale.is_finite() && composite_scale > 0.0) {
            return Err(IdentifyError::invalid(
                "composite_scale",
                composite_scale,
                "must be finite and > 0",
            ));
        }
        let best = loglik_max_as_calibrated.max(loglik_max_flipped);
        let statistic = (2.0 * (best - loglik_calibrated)).max(0.0) / composite_scale;
        Ok(Glrt {
            statistic,
            statistic_k0: (2.0 * (loglik_max_as_calibrated - loglik_calibrated)).max(0.0)
                / composite_scale,
            statistic_generator: 2.0 * (loglik_max_flipped - loglik_max_as_calibrated)
                / composite_scale,
            threshold,
            false_alarm_probability,
            changed: statistic > threshold,
            composite_scale,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tabulated χ²₁ quantiles (Abramowitz & Stegun 26.8): 6.635 at 99 %, 3.841 at 95 %.
    #[test]
    fn threshold_is_the_chi2_quantile() {
        assert!((wilks_threshold(0.01).unwrap() - 6.6349).abs() < 1e-3);
        assert!((wilks_threshold(0.05).unwrap() - 3.8415).abs() < 1e-3);
        assert!(wilks_threshold(0.0).is_err() && wilks_threshold(0.7).is_err());
        let t = Glrt::new(-100.0, -99.0, -120.0, 0.01).unwrap();
        assert!((t.statistic - 2.0).abs() < 1e-12 && !t.changed);
        let t = Glrt::new(-100.0, -99.0, -90.0, 0.01).unwrap();
        assert!(t.changed && t.statistic_generator > 0.0);
    }
}
