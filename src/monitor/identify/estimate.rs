//! Maximum-likelihood track state of one passage (identification) or of several healthy
//! passages jointly (site calibration): the pad-stiffness scale with its profile-likelihood
//! interval and Fisher standard error, the generator state, and the GLRT.
//!
//! `ℓ(g, u) = Σ_passages Σ_sensors ℓ_s(g, u)`, each sensor's scale `c` profiled out
//! ([`super::likelihood`]), `u = ln(K0 scale)`. Search: every grid node for both generator
//! states, then a golden-section refinement between the best node's neighbours on the
//! interpolated spectra. Interval: `{u : ℓ(ĝ, u) ≥ ℓ_max − χ²₁(conf)/2}` (profile
//! likelihood, by bisection; "open" where it reaches the grid's edge). Fisher:
//! `σ_u = (−∂²ℓ/∂u²)^{−1/2}` at the maximum, a central difference.

use serde::Serialize;

use super::IdentifyError;
use super::glrt::Glrt;
use super::grid::{SpeedSpectra, TrackGrid};
use super::likelihood::MeasuredBins;
use crate::spectra::chi2_quantile;

/// One passage's spectra at its speed and its sensors' measured bins.
#[derive(Clone, Debug)]
pub struct PassageData {
    /// Model spectra at the passage speed.
    pub spectra: SpeedSpectra,
    /// Measured bins per sensor.
    pub sensors: Vec<MeasuredBins>,
}

/// Settings of the estimate and the test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IdentifyConfig {
    /// Confidence of the K0-scale interval (default 0.95).
    pub confidence: f64,
    /// Per-passage false-alarm probability of the GLRT (default 0.01).
    pub false_alarm_probability: f64,
    /// Bins enter where the calibrated model is at least this multiple of the noise floor
    /// (default 1: model ≥ noise).
    pub min_snr: f64,
    /// Whether the flipped generator state is tested (default true).
    pub test_generator: bool,
    /// Whether the test statistics and intervals are corrected for the bins' correlation
    /// (composite likelihood, [`super::glrt`]; default true). Off only for comparison.
    pub composite_correction: bool,
}

impl Default for IdentifyConfig {
    fn default() -> Self {
        IdentifyConfig {
            confidence: 0.95,
            false_alarm_probability: 0.01,
            min_snr: 1.0,
            test_generator: true,
            composite_correction: true,
        }
    }
}

/// The estimate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackStateFit {
    /// Pad K0 relative to the calibrated K0 (maximum likelihood).
    pub k0_scale: f64,
    /// Profile-likelihood interval of the K0 scale at `confidence`.
    pub k0_scale_interval: (f64, f64),
    /// Whether the interval's lower / upper end is the grid's edge (the true end lies beyond).
    pub interval_open: (bool, bool),
    /// Fisher standard error of `ln(K0 scale)` (≈ relative standard error of the scale).
    pub ln_k0_scale_sigma: f64,
    /// Confidence of the interval.
    pub confidence: f64,
    /// Whether the generator is on the rail in the best state.
    pub generator_present: bool,
    /// Whether the best state has the generator flipped relative to the calibration.
    pub generator_changed: bool,
    /// Maximised log-likelihood (up to a constant).
    pub loglik: f64,
    /// Log-likelihood of the calibrated state (K0 scale 1, generator as calibrated).
    pub loglik_calibrated: f64,
    /// Maximised log-likelihood and K0 scale per generator state (0 = as calibrated,
    /// 1 = flipped; NaN when not tested).
    pub per_state: [(f64, f64); 2],
    /// Profiled scales `c` (irregularity level × sensor gain) per passage and sensor.
    pub scales: Vec<Vec<f64>>,
    /// Mean Gamma deviance per bin at the estimate (≈ 1 for a good fit).
    pub deviance_per_bin: f64,
    /// Bins used, all passages and sensors.
    pub n_bins: usize,
    /// The GLRT.
    pub glrt: Glrt,
    /// Composite-likelihood scale `λ = J̃/H̃` (1 when the correction is off): the statistics
    /// are divided by it, the interval's threshold and the Fisher error widened by it.
    pub composite_scale: f64,
}

/// Evaluates ℓ over passages, reusing one buffer.
struct Objective<'a> {
    passages: &'a [PassageData],
    buf: Vec<f64>,
}

impl Objective<'_> {
    fn eval(&mut self, g: usize, u: f64) -> f64 {
        let mut total = 0.0;
        for p in self.passages {
            for s in &p.sensors {
                p.spectra.model_at(g, u, s.model, &mut self.buf);
                total += s.profile(&self.buf).0;
            }
        }
        total
    }

    fn scales_and_deviance(&mut self, g: usize, u: f64) -> (Vec<Vec<f64>>, f64, usize) {
        let mut scales = Vec::new();
        let (mut dev, mut n) = (0.0, 0usize);
        for p in self.passages {
            let mut row = Vec::new();
            for s in &p.sensors {
                p.spectra.model_at(g, u, s.model, &mut self.buf);
                let c = s.profile(&self.buf).1;
                dev += s.deviance_per_bin(&self.buf, c) * s.bin.len() as f64;
                n += s.bin.len();
                row.push(c);
            }
            scales.push(row);
        }
        (scales, if n > 0 { dev / n as f64 } else { f64::NAN }, n)
    }
}

/// Maximises over `u` in `[lo, hi]` (golden section, 40 steps: interval × 0.618⁴⁰).
fn golden(mut f: impl FnMut(f64) -> f64, mut lo: f64, mut hi: f64) -> (f64, f64) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut a = hi - r * (hi - lo);
    let mut b = lo + r * (hi - lo);
    let (mut fa, mut fb) = (f(a), f(b));
    for _ in 0..40 {
        if fa > fb {
            hi = b;
            b = a;
            fb = fa;
            a = hi - r * (hi - lo);
            fa = f(a);
        } else {
            lo = a;
            a = b;
            fa = fb;
            b = lo + r * (hi - lo);
            fb = f(b);
        }
    }
    if fa > fb { (a, fa) } else { (b, fb) }
}

/// Where `f` crosses `target` between `inside` (f ≥ target) and `outside` (f < target).
fn crossing(mut f: impl FnMut(f64) -> f64, mut inside: f64, mut outside: f64, target: f64) -> f64 {
    for _ in 0..40 {
        let m = 0.5 * (inside + outside);
        if f(m) >= target {
            inside = m;
        } else {
            outside = m;
        }
    }
    0.5 * (inside + outside)
}

/// `λ = Σ J̃ / Σ H̃` over all passages and sensors at the calibrated state
/// ([`MeasuredBins::sandwich`]), segment shifts up to `(T + τ_max)/hop` (beyond, the
/// integrand's lag support ends).
fn composite_scale(
    grid: &TrackGrid,
    passages: &[PassageData],
    buf: &mut Vec<f64>,
) -> Result<f64, IdentifyError> {
    let kernel = grid.covariance_kernel();
    let (mut h, mut j) = (0.0, 0.0);
    for p in passages {
        let lag_samples = p.spectra.tau_max_s() * kernel.sample_rate_hz;
        for s in &p.sensors {
            p.spectra.model_at(0, 0.0, s.model, buf);
            let c = s.profile(buf).1;
            let dln = p.spectra.dln_du_calibrated(s.model);
            let max_shift = if s.hop_len > 0 {
                ((kernel.segment_len as f64 + lag_samples) / s.hop_len as f64).ceil() as usize
            } else {
                0
            };
            let taps = kernel.pair_taps(s.hop_len, &s.segments_per_run, max_shift);
            let (hs, js) = s.sandwich(buf, &dln, c, p.spectra.null_fine(s.model), &taps);
            h += hs;
            j += js;
        }
    }
    let lambda = j / h;
    if lambda.is_finite() && lambda > 0.0 {
        Ok(lambda)
    } else {
        Err(IdentifyError::NoBins(format!(
            "composite-likelihood scale J/H = {j}/{h}: the calibrated model has no K0 sensitivity in the bins used"
        )))
    }
}

/// The maximum-likelihood track state over `passages` (one passage: identification;
/// several healthy ones: calibration).
pub fn fit(
    grid: &TrackGrid,
    passages: &[PassageData],
    cfg: &IdentifyConfig,
) -> Result<TrackStateFit, IdentifyError> {
    if passages.is_empty() || passages.iter().any(|p| p.sensors.is_empty()) {
        return Err(IdentifyError::NoBins("no passage or no sensor".into()));
    }
    if !(cfg.confidence > 0.0 && cfg.confidence < 1.0) {
        return Err(IdentifyError::invalid(
            "confidence",
            cfg.confidence,
            "must be in (0, 1)",
        ));
    }
    let q = chi2_quantile(1.0, cfg.confidence)
        .map_err(|e| IdentifyError::invalid("confidence", cfg.confidence, e.to_string()))?;
    let mut obj = Objective {
        passages,
        buf: Vec::new(),
    };
    let sp = &passages[0].spectra;
    let n_nodes = sp.n_nodes();
    let (u_lo, u_hi) = grid.u_range();
    let states = if cfg.test_generator { 2 } else { 1 };
    let mut per_state = [(f64::NAN, f64::NAN); 2];
    let mut best_u = [0.0; 2];
    for (g, slot) in per_state.iter_mut().enumerate().take(states) {
        let node_ll: Vec<f64> = (0..n_nodes).map(|i| obj.eval(g, sp.node_u(i))).collect();
        let i_best = (0..n_nodes)
            .max_by(|&a, &b| node_ll[a].total_cmp(&node_ll[b]))
            .unwrap_or(0);
        let lo = sp.node_u(i_best.saturating_sub(1));
        let hi = sp.node_u((i_best + 1).min(n_nodes - 1));
        let (u, ll) = golden(|u| obj.eval(g, u), lo, hi);
        let (u, ll) = if ll >= node_ll[i_best] {
            (u, ll)
        } else {
            (sp.node_u(i_best), node_ll[i_best])
        };
        best_u[g] = u;
        *slot = (ll, u.exp());
    }
    let g_best = if states == 2 && per_state[1].0 > per_state[0].0 {
        1
    } else {
        0
    };
    let (ll_max, _) = per_state[g_best];
    let u_hat = best_u[g_best];
    let ll0 = obj.eval(0, 0.0);
    let lambda = if cfg.composite_correction {
        composite_scale(grid, passages, &mut obj.buf)?
    } else {
        1.0
    };
    let target = ll_max - 0.5 * q * lambda;
    let (lo, lo_open) = if obj.eval(g_best, u_lo) >= target {
        (u_lo, true)
    } else {
        (
            crossing(|u| obj.eval(g_best, u), u_hat, u_lo, target),
            false,
        )
    };
    let (hi, hi_open) = if obj.eval(g_best, u_hi) >= target {
        (u_hi, true)
    } else {
        (
            crossing(|u| obj.eval(g_best, u), u_hat, u_hi, target),
            false,
        )
    };
    let e = 0.01;
    let (a, b) = ((u_hat - e).max(u_lo), (u_hat + e).min(u_hi));
    let m = 0.5 * (a + b);
    let hd = 0.5 * (b - a);
    let curv = (obj.eval(g_best, b) - 2.0 * obj.eval(g_best, m) + obj.eval(g_best, a)) / (hd * hd);
    let sigma = if curv < 0.0 {
        (lambda / -curv).sqrt()
    } else {
        f64::INFINITY
    };
    let (scales, deviance_per_bin, n_bins) = obj.scales_and_deviance(g_best, u_hat);
    let glrt = Glrt::with_scale(
        ll0,
        per_state[0].0,
        if states == 2 {
            per_state[1].0
        } else {
            f64::NEG_INFINITY
        },
        cfg.false_alarm_probability,
        lambda,
    )?;
    let gen_present = grid.generator(g_best).is_some();
    Ok(TrackStateFit {
        k0_scale: u_hat.exp(),
        k0_scale_interval: (lo.exp(), hi.exp()),
        interval_open: (lo_open, hi_open),
        ln_k0_scale_sigma: sigma,
        confidence: cfg.confidence,
        generator_present: gen_present,
        generator_changed: g_best == 1,
        loglik: ll_max,
        loglik_calibrated: ll0,
        per_state,
        scales,
        deviance_per_bin,
        n_bins,
        glrt,
        composite_scale: lambda,
    })
}
