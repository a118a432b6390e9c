//! The prepared grid of track states: per site, once, the speed-independent transfer from
//! the irregularity at each wheel to the rail acceleration at each sensor, on a fine grid
//! around the fitted Welch bins, for pad-stiffness scales on a log grid and for the
//! generator as calibrated and flipped. Per passage only the speed-dependent tail runs
//! ([`TrackGrid::spectra_at`]); candidates between nodes come from cubic interpolation of
//! the log spectra in `ln K0` ([`SpeedSpectra::model_at`]).
//!
//! The rail acceleration at the sensor is `a(f) = −ω² Σ_j R_j(f) r̃_j`, with `R_j` the
//! sensor row of the condensed coupled solve (docs/model.md, "Coupled pseudo-excitation
//! solve") and `r̃_j = √S_r(f; v) e^{−iω t_j(v)}`; the vehicle stands on the track and
//! the irregularity moves under it, so `R_j` does not depend on the speed, and
//! `S(f) = ω⁴ S_r(f; v) |Σ_j R_j e^{−iω t_j}|²` is the engine's `rail_sensor_accel` PSD.

use num_complex::Complex64 as C64;
use std::f64::consts::PI;

use super::IdentifyError;
use super::kernel::{CovarianceKernel, WelchKernel, covariance_oversample_for, oversample_for};
use crate::model::track::Generator;
use crate::predict::{EngineInputs, PredictError, coupled_model};
use crate::spectra::WindowKind;

/// Which Welch bins are fitted, and how the grid is laid out.
#[derive(Clone, Debug, PartialEq)]
pub struct GridSpec {
    /// Sample rate of the measured records (Hz).
    pub sample_rate_hz: f64,
    /// Welch segment length N (samples) and window of the measured spectra.
    pub segment_len: usize,
    /// Welch window.
    pub window: WindowKind,
    /// Fitted band (Hz): bins with `fmin_hz ≤ f_k ≤ fmax_hz`.
    pub fmin_hz: f64,
    /// Upper end of the fitted band (Hz), at most the model's trusted range.
    pub fmax_hz: f64,
    /// Smallest and largest K0 scale on the grid (relative to the calibrated K0).
    pub k0_scale_min: f64,
    /// Largest K0 scale.
    pub k0_scale_max: f64,
    /// Node spacing in `ln K0` (e.g. `ln 1.04`).
    pub ln_k0_step: f64,
    /// Generator used for the "flipped" state when the calibrated track has none.
    pub alternative_generator: Generator,
    /// Rail output points relative to wheel 1 (m), one prepared model each (sensors at
    /// the same offset, e.g. the two rails, share one).
    pub sensor_offsets_m: Vec<f64>,
    /// Lowest speed the grid serves (m/s): sets the fine-grid oversampling
    /// ([`oversample_for`]).
    pub min_speed_mps: f64,
    /// Kernel half-width (bins).
    pub kernel_half_width_bins: usize,
    /// Half-width (bins) of the complex kernel for the bin covariance of the calibrated
    /// state ([`CovarianceKernel`]); bins up to twice this apart get a covariance.
    pub covariance_half_width_bins: usize,
}

impl GridSpec {
    /// Defaults for records at `sample_rate_hz` analysed with `segment_len`-sample Hann
    /// segments: 10–1200 Hz, K0 × 0.5–2 in steps of 4 %, speeds ≥ 8 m/s, kernel ± 3 bins.
    pub fn new(sample_rate_hz: f64, segment_len: usize, generator: Generator) -> GridSpec {
        GridSpec {
            sample_rate_hz,
            segment_len,
            window: WindowKind::Hann,
            fmin_hz: 10.0,
            fmax_hz: 1200.0,
            k0_scale_min: 0.5,
            k0_scale_max: 2.0,
            ln_k0_step: 1.04f64.ln(),
            alternative_generator: generator,
            sensor_offsets_m: vec![0.0],
            min_speed_mps: 8.0,
            kernel_half_width_bins: 3,
            covariance_half_width_bins: 4,
        }
    }

    fn validate(&self) -> Result<(), IdentifyError> {
        let bad = |f: &str, v: String, a: &str| Err(IdentifyError::invalid(f, v, a));
        if !(self.sample_rate_hz.is_finite() && self.sample_rate_hz >= 100.0) {
            return bad(
                "sample_rate_hz",
                self.sample_rate_hz.to_string(),
                "≥ 100 Hz",
            );
        }
        if !(16..=1 << 20).contains(&self.segment_len) {
            return bad("segment_len", self.segment_len.to_string(), "16..=1048576");
        }
        if !(self.fmin_hz > 0.0 && self.fmax_hz > self.fmin_hz && self.fmax_hz.is_finite()) {
            return bad(
                "band",
                format!("{}–{} Hz", self.fmin_hz, self.fmax_hz),
                "need 0 < fmin_hz < fmax_hz",
            );
        }
        if !(self.k0_scale_min > 0.0
            && self.k0_scale_max > self.k0_scale_min
            && self.k0_scale_max <= 10.0
            && self.k0_scale_min <= 1.0
            && self.k0_scale_max >= 1.0)
        {
            return bad(
                "k0_scale",
                format!("{}–{}", self.k0_scale_min, self.k0_scale_max),
                "need 0 < min ≤ 1 ≤ max ≤ 10",
            );
        }
        if !(self.ln_k0_step > 1e-3 && self.ln_k0_step <= 0.5) {
            return bad("ln_k0_step", self.ln_k0_step.to_string(), "in (0.001, 0.5]");
        }
        if self.sensor_offsets_m.is_empty()
            || self.sensor_offsets_m.len() > 16
            || self.sensor_offsets_m.iter().any(|x| !x.is_finite())
        {
            return bad(
                "sensor_offsets_m",
                format!("{:?}", self.sensor_offsets_m),
                "1 to 16 finite offsets",
            );
        }
        if !(1..=8).contains(&self.covariance_half_width_bins) {
            return bad(
                "covariance_half_width_bins",
                self.covariance_half_width_bins.to_string(),
                "1..=8",
            );
        }
        if !(self.min_speed_mps.is_finite() && self.min_speed_mps > 0.5) {
            return bad("min_speed_mps", self.min_speed_mps.to_string(), "> 0.5 m/s");
        }
        Ok(())
    }
}

/// The prepared grid (see the module docs).
#[derive(Clone, Debug)]
pub struct TrackGrid {
    spec: GridSpec,
    base: EngineInputs,
    kernel: WelchKernel,
    /// First fitted bin index k (f = k Δf) and number of bins.
    first_bin: usize,
    n_bins: usize,
    /// Node indices: `u_i = (i_min + i)·h`, `i = 0..n_nodes`; node `-i_min` is u = 0.
    i_min: i64,
    n_nodes: usize,
    /// Fine-grid frequencies (Hz).
    fine_hz: Vec<f64>,
    /// `rows[g][node][sensor model][fine j]`: sensor row R_j (m per m of irregularity).
    rows: Vec<Vec<Vec<Vec<[C64; 4]>>>>,
    /// Generator of state g = 0 (as calibrated) and g = 1 (flipped).
    generators: [Option<Generator>; 2],
    /// Complex kernel for the bin covariance of the calibrated state.
    cov_kernel: CovarianceKernel,
    /// Its fine-grid frequencies (Hz).
    cov_fine_hz: Vec<f64>,
    /// `cov_rows[sensor model][fine j]`: sensor row R_j of the calibrated state.
    cov_rows: Vec<Vec<[C64; 4]>>,
}

/// Per-passage spectra: for each generator state, node and sensor model, the expected
/// Welch bin PSD of the model part ((m/s²)²/Hz) at the passage speed, and its log.
#[derive(Clone, Debug)]
pub struct SpeedSpectra {
    /// Speed (m/s).
    pub speed_mps: f64,
    ln_model: Vec<Vec<Vec<Vec<f64>>>>,
    h: f64,
    i_min: i64,
    /// Calibrated-state model PSD on the covariance kernel's fine grid, per sensor model.
    null_fine: Vec<Vec<f64>>,
    /// Largest wheel-to-wheel time lag at this speed (s).
    tau_max_s: f64,
}

impl TrackGrid {
    /// Prepares the grid around the calibrated `base` model.
    pub fn prepare(base: &EngineInputs, spec: &GridSpec) -> Result<TrackGrid, IdentifyError> {
        spec.validate()?;
        let window = spec.window.samples(spec.segment_len);
        let segment_s = spec.segment_len as f64 / spec.sample_rate_hz;
        let offsets = base.vehicle.time_lags_s(1.0);
        let span_m = offsets.iter().fold(0.0f64, |a, t| a.max(t.abs()));
        let ov = oversample_for(span_m / spec.min_speed_mps, segment_s);
        let kernel = WelchKernel::new(
            &window,
            spec.sample_rate_hz,
            ov,
            spec.kernel_half_width_bins,
        )?;
        let df = kernel.bin_width_hz;
        // Both kernels' fine grids start at or above 0 Hz below the first fitted bin (the
        // covariance grid may start at 0 Hz; no underflow for any validated layout).
        let first_bin = ((spec.fmin_hz / df).ceil() as usize)
            .max(spec.kernel_half_width_bins + 1)
            .max(spec.covariance_half_width_bins);
        let last_bin = ((spec.fmax_hz / df).floor() as usize)
            .min(spec.segment_len / 2 - 1 - spec.kernel_half_width_bins);
        if last_bin <= first_bin + 4 {
            return Err(IdentifyError::invalid(
                "band",
                format!("{}–{} Hz", spec.fmin_hz, spec.fmax_hz),
                "holds fewer than 5 resolved bins",
            ));
        }
        let n_bins = last_bin - first_bin + 1;
        let delta = df / ov as f64;
        let start = (first_bin * ov - spec.kernel_half_width_bins * ov) as f64;
        let fine_hz: Vec<f64> = (0..kernel.fine_len(n_bins))
            .map(|j| (start + j as f64) * delta)
            .collect();
        let h = spec.ln_k0_step;
        let i_min = (spec.k0_scale_min.ln() / h).floor() as i64;
        let i_max = (spec.k0_scale_max.ln() / h).ceil() as i64;
        let n_nodes = (i_max - i_min + 1) as usize;
        let generators = [
            base.track.generator,
            match base.track.generator {
                Some(_) => None,
                None => Some(spec.alternative_generator),
            },
        ];
        let mut rows = Vec::with_capacity(2);
        for g in generators {
            let mut per_node = Vec::with_capacity(n_nodes);
            for i in 0..n_nodes {
                let scale = (((i_min + i as i64) as f64) * h).exp();
                let mut inputs = base.clone();
                inputs.track.generator = g;
                inputs.track.pad.k0_n_per_m *= scale;
                let mut per_sensor = Vec::with_capacity(spec.sensor_offsets_m.len());
                for &x in &spec.sensor_offsets_m {
                    inputs.sensor_offset_m = x;
                    let model =
                        coupled_model(&inputs, inputs.speed_mps).map_err(PredictError::from)?;
                    let mut row = Vec::with_capacity(fine_hz.len());
                    model
                        .condense_grid(&fine_hz, |c| row.push(c.response_matrix()[SENSOR_ROW]))
                        .map_err(PredictError::from)?;
                    per_sensor.push(row);
                }
                per_node.push(per_sensor);
            }
            rows.push(per_node);
        }
        let cov_ov = covariance_oversample_for(span_m / spec.min_speed_mps, segment_s);
        let cov_kernel = CovarianceKernel::new(
            &window,
            spec.sample_rate_hz,
            cov_ov,
            spec.covariance_half_width_bins,
        )?;
        let cov_start = (first_bin * cov_ov - spec.covariance_half_width_bins * cov_ov) as f64;
        let cov_delta = df / cov_ov as f64;
        let cov_fine_hz: Vec<f64> = (0..cov_kernel.fine_len(n_bins))
            .map(|j| (cov_start + j as f64) * cov_delta)
            .collect();
        let mut cov_rows = Vec::with_capacity(spec.sensor_offsets_m.len());
        {
            let mut inputs = base.clone();
            for &x in &spec.sensor_offsets_m {
                inputs.sensor_offset_m = x;
                let model = coupled_model(&inputs, inputs.speed_mps).map_err(PredictError::from)?;
                let mut row = Vec::with_capacity(cov_fine_hz.len());
                model
                    .condense_grid(&cov_fine_hz, |c| row.push(c.response_matrix()[SENSOR_ROW]))
                    .map_err(PredictError::from)?;
                cov_rows.push(row);
            }
        }
        Ok(TrackGrid {
            spec: spec.clone(),
            base: base.clone(),
            kernel,
            first_bin,
            n_bins,
            i_min,
            n_nodes,
            fine_hz,
            rows,
            generators,
            cov_kernel,
            cov_fine_hz,
            cov_rows,
        })
    }

    /// The layout it was prepared with.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// The calibrated model the grid is built around.
    pub fn base(&self) -> &EngineInputs {
        &self.base
    }

    /// The Welch kernel used.
    pub fn kernel(&self) -> &WelchKernel {
        &self.kernel
    }

    /// First fitted bin index and number of fitted bins.
    pub fn bins(&self) -> (usize, usize) {
        (self.first_bin, self.n_bins)
    }

    /// K0 scales of the nodes.
    pub fn node_scales(&self) -> Vec<f64> {
        (0..self.n_nodes)
            .map(|i| (((self.i_min + i as i64) as f64) * self.spec.ln_k0_step).exp())
            .collect()
    }

    /// The complex kernel of the bin covariance.
    pub fn covariance_kernel(&self) -> &CovarianceKernel {
        &self.cov_kernel
    }

    /// Generator of state `g` (0 = as calibrated, 1 = flipped).
    pub fn generator(&self, g: usize) -> Option<Generator> {
        self.generators[g]
    }

    /// Number of prepared sensor models.
    pub fn n_sensor_models(&self) -> usize {
        self.spec.sensor_offsets_m.len()
    }

    /// Range of `u = ln(K0 scale)` covered by the nodes.
    pub fn u_range(&self) -> (f64, f64) {
        let h = self.spec.ln_k0_step;
        (
            self.i_min as f64 * h,
            (self.i_min + self.n_nodes as i64 - 1) as f64 * h,
        )
    }

    /// The per-passage spectra at `speed_mps`: the speed-dependent tail (pseudo excitation,
    /// |Σ R_j r̃_j|² ω⁴, kernel smoothing) for every node.
    pub fn spectra_at(&self, speed_mps: f64) -> Result<SpeedSpectra, IdentifyError> {
        if !(speed_mps.is_finite() && speed_mps >= self.spec.min_speed_mps && speed_mps <= 150.0) {
            return Err(IdentifyError::invalid(
                "speed_mps",
                speed_mps,
                format!(
                    "must be in [{}, 150] m/s (the grid's min_speed_mps sets its oversampling)",
                    self.spec.min_speed_mps
                ),
            ));
        }
        let lags = self.base.vehicle.time_lags_s(speed_mps);
        let nf = self.fine_hz.len();
        let mut phasor = Vec::with_capacity(nf);
        let mut weight = Vec::with_capacity(nf);
        for &f in &self.fine_hz {
            let w = 2.0 * PI * f;
            phasor.push(lags.map(|t| C64::from_polar(1.0, -w * t)));
            weight.push(w.powi(4) * self.base.irregularity.temporal_psd(f, speed_mps));
        }
        let mut fine = vec![0.0; nf];
        let mut smooth = Vec::with_capacity(self.n_bins);
        let ln_model = self
            .rows
            .iter()
            .map(|per_node| {
                per_node
                    .iter()
                    .map(|per_sensor| {
                        per_sensor
                            .iter()
                            .map(|row| {
                                for j in 0..nf {
                                    let r = &row[j];
                                    let p = &phasor[j];
                                    let y = r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + r[3] * p[3];
                                    fine[j] = weight[j] * y.norm_sqr();
                                }
                                self.kernel.smooth(&fine, self.n_bins, &mut smooth);
                                smooth.iter().map(|s| s.max(1e-300).ln()).collect()
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let null_fine = self
            .cov_rows
            .iter()
            .map(|row| {
                self.cov_fine_hz
                    .iter()
                    .zip(row)
                    .map(|(&f, r)| {
                        let w = 2.0 * PI * f;
                        let y: C64 = (0..4)
                            .map(|j| r[j] * C64::from_polar(1.0, -w * lags[j]))
                            .sum();
                        w.powi(4) * self.base.irregularity.temporal_psd(f, speed_mps) * y.norm_sqr()
                    })
                    .collect()
            })
            .collect();
        let tau_max_s = lags.iter().fold(0.0f64, |a, t| a.max(t.abs()));
        Ok(SpeedSpectra {
            speed_mps,
            ln_model,
            h: self.spec.ln_k0_step,
            i_min: self.i_min,
            null_fine,
            tau_max_s,
        })
    }
}

/// Row of the rail at the sensor in the condensed response matrix.
const SENSOR_ROW: usize = 14;

impl SpeedSpectra {
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.ln_model[0].len()
    }

    /// `u = ln(K0 scale)` of node `i`.
    pub fn node_u(&self, i: usize) -> f64 {
        (self.i_min + i as i64) as f64 * self.h
    }

    /// Index of the node at u = 0 (the calibrated K0).
    pub fn calibrated_node(&self) -> usize {
        (-self.i_min) as usize
    }

    /// Calibrated-state model PSD of sensor model `s` on the covariance kernel's fine grid
    /// ([`TrackGrid::covariance_kernel`]; layout as [`WelchKernel::smooth`]).
    pub fn null_fine(&self, s: usize) -> &[f64] {
        &self.null_fine[s]
    }

    /// Largest wheel-to-wheel time lag at this speed (s).
    pub fn tau_max_s(&self) -> f64 {
        self.tau_max_s
    }

    /// `∂ ln M_b/∂u` of the calibrated state (generator as calibrated, `u = 0`) by central
    /// difference of the neighbouring nodes (one-sided at the grid's edge).
    pub fn dln_du_calibrated(&self, s: usize) -> Vec<f64> {
        let i = self.calibrated_node();
        let n = self.n_nodes();
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let span = (b - a) as f64 * self.h;
        self.ln_model[0][a][s]
            .iter()
            .zip(&self.ln_model[0][b][s])
            .map(|(x, y)| (y - x) / span)
            .collect()
    }

    /// Log expected bin PSDs of node `i`, generator state `g`, sensor model `s`.
    pub fn ln_node(&self, g: usize, i: usize, s: usize) -> &[f64] {
        &self.ln_model[g][i][s]
    }

    /// Expected bin PSDs (linear) at `u = ln(K0 scale)` by cubic Lagrange interpolation of
    /// the log spectra through the four nearest nodes (clamped to the grid), into `out`
    /// (indexed by fitted bin). Exact at the nodes.
    pub fn model_at(&self, g: usize, u: f64, s: usize, out: &mut Vec<f64>) {
        let n = self.n_nodes();
        let x = (u / self.h - self.i_min as f64).clamp(0.0, (n - 1) as f64);
        let i0 = (x.floor() as usize).min(n - 2);
        let t = x - i0 as f64;
        out.clear();
        if t == 0.0 {
            out.extend(self.ln_model[g][i0][s].iter().map(|v| v.exp()));
            return;
        }
        // Four nodes a..a+3 around [i0, i0 + 1], shifted inwards at the ends.
        let a = i0.saturating_sub(1).min(n.saturating_sub(4));
        let xs = x - a as f64;
        let m = n.min(4);
        let mut w = [0.0; 4];
        for (k, wk) in w.iter_mut().enumerate().take(m) {
            let mut p = 1.0;
            for j in 0..m {
                if j != k {
                    p *= (xs - j as f64) / (k as f64 - j as f64);
                }
            }
            *wk = p;
        }
        let rows: Vec<&[f64]> = (0..m).map(|k| &self.ln_model[g][a + k][s][..]).collect();
        let nb = rows[0].len();
        for b in 0..nb {
            let mut v = 0.0;
            for k in 0..m {
                v += w[k] * rows[k][b];
            }
            out.push(v.exp());
        }
    }
}
