//! Chi-square confidence intervals for PSD estimates (docs/model.md, "Chi-square bounds").
//!
//! A PSD estimate `Ŝ` with `ν` equivalent degrees of freedom satisfies
//! `ν Ŝ / S ~ χ²_ν` (approximately; `ν` need not be an integer). The two-sided
//! `(1 − α)` interval on the true `S` is
//! `ν Ŝ / χ²_{ν;1−α/2} ≤ S ≤ ν Ŝ / χ²_{ν;α/2}`.

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::error::SpectraError;

/// Multiplicative factors turning an estimate into interval bounds on the true
/// value: `[lower·Ŝ, upper·Ŝ]`. Dimensionless.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ConfidenceFactors {
    /// `ν / χ²_{ν;1−α/2}` (< 1).
    pub lower: f64,
    /// `ν / χ²_{ν;α/2}` (> 1).
    pub upper: f64,
}

impl ConfidenceFactors {
    /// Lower factor in dB (`10 log10 lower`, negative).
    pub fn lower_db(&self) -> f64 {
        10.0 * self.lower.log10()
    }
    /// Upper factor in dB (`10 log10 upper`, positive).
    pub fn upper_db(&self) -> f64 {
        10.0 * self.upper.log10()
    }
}

fn check_edof(edof: f64) -> Result<ChiSquared, SpectraError> {
    if !(edof.is_finite() && edof > 0.0) {
        return Err(SpectraError::InvalidEdof { value: edof });
    }
    ChiSquared::new(edof).map_err(|_| SpectraError::InvalidEdof { value: edof })
}

fn check_probability(p: f64) -> Result<(), SpectraError> {
    if p > 0.0 && p < 1.0 {
        Ok(())
    } else {
        Err(SpectraError::InvalidConfidence { value: p })
    }
}

/// `p`-quantile of the chi-square distribution with `edof` (non-integer allowed)
/// degrees of freedom. `p` must lie in (0, 1).
pub fn chi2_quantile(edof: f64, p: f64) -> Result<f64, SpectraError> {
    let dist = check_edof(edof)?;
    check_probability(p)?;
    Ok(dist.inverse_cdf(p))
}

/// Cumulative probability `P(χ²_edof ≤ x)`.
pub fn chi2_cdf(edof: f64, x: f64) -> Result<f64, SpectraError> {
    Ok(check_edof(edof)?.cdf(x))
}

/// Two-sided interval factors at `confidence` (e.g. 0.9) for an estimate with
/// `edof` degrees of freedom.
pub fn confidence_factors(edof: f64, confidence: f64) -> Result<ConfidenceFactors, SpectraError> {
    let dist = check_edof(edof)?;
    check_probability(confidence)?;
    let alpha = 1.0 - confidence;
    let q_hi = dist.inverse_cdf(1.0 - alpha / 2.0);
    let q_lo = dist.inverse_cdf(alpha / 2.0);
    Ok(ConfidenceFactors {
        lower: edof / q_hi,
        upper: edof / q_lo,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn physics_table_90_percent() {
        // docs/model.md, "Chi-square bounds" gives the factors to 3 decimals: tolerance 6e-4.
        let cases = [
            (10.0, 0.546, 2.538),
            (20.0, 0.637, 1.843),
            (50.0, 0.741, 1.438),
            (100.0, 0.804, 1.283),
        ];
        for (nu, lo, hi) in cases {
            let f = confidence_factors(nu, 0.9).unwrap();
            assert!((f.lower - lo).abs() < 6e-4, "nu={nu} lower {}", f.lower);
            assert!((f.upper - hi).abs() < 6e-4, "nu={nu} upper {}", f.upper);
        }
        // dB forms quoted for ν = 10: −2.63 / +4.04 dB (2 decimals → 6e-3).
        let f = confidence_factors(10.0, 0.9).unwrap();
        assert!((f.lower_db() + 2.63).abs() < 6e-3);
        assert!((f.upper_db() - 4.04).abs() < 6e-3);
    }

    #[test]
    fn quantiles_of_non_integer_edof_are_consistent() {
        for nu in [0.7, 2.0, 3.3, 75.9, 1234.5] {
            for p in [0.005, 0.05, 0.5, 0.95, 0.995] {
                let q = chi2_quantile(nu, p).unwrap();
                let back = chi2_cdf(nu, q).unwrap();
                // The statrs root finder converges to ~1e-12 in probability.
                assert!((back - p).abs() < 1e-9, "nu={nu} p={p} q={q} back={back}");
            }
        }
        // χ²_2 is exponential with mean 2: q(p) = −2 ln(1 − p).
        let q = chi2_quantile(2.0, 0.9).unwrap();
        assert!((q + 2.0 * (0.1f64).ln()).abs() < 1e-9);
    }

    #[test]
    fn invalid_inputs_are_errors_not_panics() {
        for nu in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                confidence_factors(nu, 0.9),
                Err(SpectraError::InvalidEdof { .. })
            ));
        }
        for c in [0.0, 1.0, -0.1, 1.5, f64::NAN] {
            assert!(matches!(
                confidence_factors(10.0, c),
                Err(SpectraError::InvalidConfidence { .. })
            ));
            assert!(chi2_quantile(10.0, c).is_err());
        }
    }
}
