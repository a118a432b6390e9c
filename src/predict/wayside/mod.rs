//! What a fixed wayside rail accelerometer records while one vehicle rolls past it, as the
//! expected value of the very Welch estimate the monitor computes from the sensor
//! (docs/model.md, "Fixed wayside sensor").
//!
//! * Random part — pseudo-excitation method for an evolutionary process: with the coupled
//!   model's contact forces P̃_j(ω) (support phase frozen), the sensor's pseudo response is
//!   ã(ω, t) = −ω² Σ_j H(X_s, X_j(t); ω) P̃_j(ω), the evolutionary PSD |ã|², and a Welch segment
//!   with window w expects Σ_n w²(n) |ã(f, t_n)|² / Σ w² ([`PreparedSensor`] holds H for every
//!   relative position, truncated where it has decayed by `truncation_db`).
//! * Deterministic part — the static wheel loads moving over the supports (quasi-static pulses
//!   with the support ripple) and the sleeper-passing lines at n·v/l, synthesised and passed
//!   through the crate's Welch estimator.
//! * Bounds — from the non-stationary variance of the band estimate (`bounds`), not the
//!   stationary EDOF.
//!
//! [`predict`] returns a [`WaysidePrediction`]: expected Welch bins, bands in the monitor's
//! layout (the bands `monitor::compare_spectrum` forms) with their bounds, the evolutionary
//! PSD map and the sleeper-passing lines.

mod bounds;
mod consist;
mod deterministic;
mod error;
mod passage;
mod receptance;
#[doc(hidden)]
pub mod reference;
mod stencil;
mod train;

pub use consist::{Consist, MAX_CARS};
pub use deterministic::ParametricLine;
pub use error::WaysideError;
pub use passage::PassageInterval;
pub use receptance::{PreparedSensor, SensorSettings, WaysideSensor};
pub use train::PreparedTrain;

use super::{EngineInputs, PreparedTrack, coupled_model};
use crate::model::linalg::C64;
use crate::model::pem::{CondensedFrequency, CoupledTrain};
use crate::spectra::edof::{BandEdofModel, overlap_correlation, welch_edof};
use crate::spectra::welch::bin_weights;
use crate::spectra::{BandKind, WelchConfig, bands_between, chi2_quantile};
use passage::Timing;
use serde::Serialize;
use std::f64::consts::PI;

/// Schema tag of [`WaysidePrediction`] in JSON.
pub const WAYSIDE_SCHEMA: &str = "symtrack.wayside/1";

/// How the measured estimate is formed and judged: sample rate, Welch settings, evaluated
/// interval, band layout, confidence, noise floor, and the evolutionary map's time step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WaysideSettings {
    /// Sensor sample rate (Hz).
    pub sample_rate_hz: f64,
    /// The measured estimate's Welch parameters (window, segment length, overlap, detrend).
    pub welch: WelchConfig,
    /// The evaluated interval.
    pub interval: PassageInterval,
    /// Band family and the range bands are formed in (Hz): the monitor forms the bands lying
    /// wholly in `[max(min_freq_hz, model_fmin_hz), min(f_s/2, model_fmax_hz)]`.
    pub band_kind: BandKind,
    pub band_range_hz: (f64, f64),
    /// Two-sided probability of the bounds (e.g. 0.99).
    pub confidence: f64,
    /// White sensor noise floor added to the expectation and the variance ((m/s²)²/Hz, ≥ 0).
    pub noise_floor_psd: f64,
    /// Time samples of the evolutionary PSD per span passed (default 4; must divide the
    /// table's points per span).
    pub time_samples_per_span: usize,
    /// Include the sleeper-passing lines of the parametric excitation (default true).
    pub parametric: bool,
}

impl WaysideSettings {
    /// Defaults for `sample_rate_hz`: Welch defaults, the `TrainPassage` interval widened by
    /// 4 m on both sides, one-third octaves over 1–1200 Hz, 99 %, no noise.
    pub fn new(sample_rate_hz: f64) -> WaysideSettings {
        WaysideSettings {
            sample_rate_hz,
            welch: WelchConfig::default(),
            interval: PassageInterval {
                lead_m: 4.0,
                trail_m: 4.0,
            },
            band_kind: BandKind::ThirdOctave,
            band_range_hz: (1.0, 1200.0),
            confidence: 0.99,
            noise_floor_psd: 0.0,
            time_samples_per_span: 4,
            parametric: true,
        }
    }

    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), WaysideError> {
        if !(self.sample_rate_hz.is_finite() && (100.0..=200_000.0).contains(&self.sample_rate_hz))
        {
            return Err(WaysideError::invalid(
                "sample_rate_hz",
                self.sample_rate_hz,
                "must be in [100, 200000] Hz",
            ));
        }
        self.welch.validate()?;
        self.interval.validate()?;
        let (lo, hi) = self.band_range_hz;
        if !(lo.is_finite() && lo > 0.0 && hi.is_finite() && hi > lo) {
            return Err(WaysideError::invalid(
                "band_range_hz",
                format!("({lo}, {hi})"),
                "need 0 < low < high (Hz)",
            ));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(WaysideError::invalid(
                "confidence",
                self.confidence,
                "must be in (0, 1)",
            ));
        }
        if !(self.noise_floor_psd.is_finite() && self.noise_floor_psd >= 0.0) {
            return Err(WaysideError::invalid(
                "noise_floor_psd",
                self.noise_floor_psd,
                "must be finite and ≥ 0 ((m/s²)²/Hz)",
            ));
        }
        if !(1..=64).contains(&self.time_samples_per_span) {
            return Err(WaysideError::invalid(
                "time_samples_per_span",
                self.time_samples_per_span,
                "must be in 1..=64",
            ));
        }
        Ok(())
    }
}

/// The evaluated interval as it was cut.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IntervalInfo {
    pub lead_m: f64,
    pub trail_m: f64,
    /// Start and end relative to wheel 1 over the sensor (s).
    pub start_s: f64,
    pub end_s: f64,
    pub samples: usize,
    pub segments: usize,
    /// Segment start times relative to wheel 1 over the sensor (s).
    pub segment_start_s: Vec<f64>,
}

/// Expected Welch estimate per bin ((m/s²)²/Hz; NaN where the grid does not cover the bin).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExpectedBins {
    pub freq_hz: Vec<f64>,
    /// Random part (pseudo-excitation, evolutionary).
    pub random_psd: Vec<f64>,
    /// Quasi-static pulses and sleeper-passing lines.
    pub deterministic_psd: Vec<f64>,
    /// Random + deterministic + noise floor.
    pub total_psd: Vec<f64>,
}

/// One band of the prediction, in the monitor's layout.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WaysideBand {
    pub label: String,
    pub center_hz: f64,
    pub lower_hz: f64,
    pub upper_hz: f64,
    /// Expected band mean squares ((m/s²)²): Σ_k w_k Δf E[Ŝ_k] over the band's Welch bins.
    pub random_mean_square: f64,
    pub deterministic_mean_square: f64,
    pub noise_mean_square: f64,
    pub mean_square: f64,
    /// `mean_square / width` ((m/s²)²/Hz).
    pub psd: f64,
    /// Effective degrees of freedom of the pass-by band estimate (non-stationary variance).
    pub edof: f64,
    /// The stationary band EDOF the monitor's χ² bounds use today, for comparison.
    pub stationary_edof: f64,
    /// The measured band mean square lies in [lower, upper] with probability `confidence`.
    pub lower_mean_square: f64,
    pub upper_mean_square: f64,
    /// ≥ 2 whole bins in the band (the monitor judges only those).
    pub resolved: bool,
    /// The prediction grid covers every bin of the band.
    pub covered: bool,
}

/// The evolutionary PSD |ã(f, t)|² of the random part ((m/s²)²/Hz), frequency-major.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvolutionaryMap {
    /// Times relative to wheel 1 over the sensor (s).
    pub time_s: Vec<f64>,
    pub freq_hz: Vec<f64>,
    /// `psd[f · time_s.len() + m]`.
    pub psd: Vec<f64>,
}

impl EvolutionaryMap {
    /// Row of frequency index `f`.
    pub fn at_frequency(&self, f: usize) -> &[f64] {
        let m = self.time_s.len();
        &self.psd[f * m..(f + 1) * m]
    }
}

/// The pass-by prediction for one sensor and one train (`symtrack.wayside/1`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WaysidePrediction {
    pub schema: &'static str,
    pub sensor: WaysideSensor,
    /// The train: cars, spacing, per-wheel loads (`None` = the engine's static load).
    pub consist: Consist,
    /// Distance of every wheel behind the leading wheel (m), car-major.
    pub wheel_lags_m: Vec<f64>,
    pub speed_mps: f64,
    pub sample_rate_hz: f64,
    pub welch: WelchConfig,
    pub interval: IntervalInfo,
    pub confidence: f64,
    /// Half-length of the influence line kept (m) and the decay reached at its ends (dB).
    pub truncation_half_length_m: f64,
    pub truncation_decay_db: f64,
    pub bins: ExpectedBins,
    pub bands: Vec<WaysideBand>,
    pub lines: Vec<ParametricLine>,
    /// Quasi-static sensor acceleration over the interval (m/s²), at the sample rate.
    #[serde(skip)]
    pub quasi_static_accel_mps2: Vec<f64>,
    /// The random part's evolutionary PSD (for plots; not in JSON).
    #[serde(skip)]
    pub evolutionary: EvolutionaryMap,
    /// The window-weighted random PSD on the prediction grid, averaged over segments.
    pub grid_freq_hz: Vec<f64>,
    pub grid_random_psd: Vec<f64>,
    pub warnings: Vec<String>,
}

/// The pass-by prediction of `sensor` for the single vehicle of `inputs` at `speed_mps`
/// (one car carrying the engine's static wheel load, [`Consist::single`]).
///
/// `prepared` must be the [`PreparedTrack`] of `inputs` on the sensor's grid (its contact
/// forces are those of the frozen support phase `inputs.contact_phase_m`).
pub fn predict(
    prepared: &PreparedTrack,
    sensor: &PreparedSensor,
    inputs: &EngineInputs,
    speed_mps: f64,
    settings: &WaysideSettings,
) -> Result<WaysidePrediction, WaysideError> {
    predict_with(
        prepared,
        sensor,
        inputs,
        speed_mps,
        settings,
        Numerics::Fast,
    )
}

fn predict_with(
    prepared: &PreparedTrack,
    sensor: &PreparedSensor,
    inputs: &EngineInputs,
    speed_mps: f64,
    settings: &WaysideSettings,
    numerics: Numerics,
) -> Result<WaysidePrediction, WaysideError> {
    if !prepared.matches(inputs, &sensor.grid) {
        return Err(WaysideError::GridMismatch);
    }
    let consist = Consist::single();
    let lags = consist.wheel_lags_m(&inputs.vehicle);
    predict_wheels(
        Wheels {
            consist: &consist,
            lags_m: &lags,
            forces: Forces::Condensed(prepared.condensed()),
            line_model: None,
        },
        sensor,
        inputs,
        speed_mps,
        settings,
        numerics,
    )
}

/// The pass-by prediction of `sensor` for the train of `prepared` at `speed_mps`: all 4N
/// wheels coupled through the rail, each with its time lag and static load; the evaluated
/// interval runs from the leading wheel `lead_m` before the sensor to the last wheel
/// `trail_m` past it. A one-car train gives bit for bit [`predict`].
pub fn predict_train(
    prepared: &PreparedTrain,
    sensor: &PreparedSensor,
    inputs: &EngineInputs,
    speed_mps: f64,
    settings: &WaysideSettings,
) -> Result<WaysidePrediction, WaysideError> {
    predict_train_with(
        prepared,
        sensor,
        inputs,
        speed_mps,
        settings,
        Numerics::Fast,
    )
}

fn predict_train_with(
    prepared: &PreparedTrain,
    sensor: &PreparedSensor,
    inputs: &EngineInputs,
    speed_mps: f64,
    settings: &WaysideSettings,
    numerics: Numerics,
) -> Result<WaysidePrediction, WaysideError> {
    if !prepared.matches(inputs, &sensor.grid) {
        return Err(WaysideError::GridMismatch);
    }
    predict_wheels(
        Wheels {
            consist: &prepared.consist,
            lags_m: &prepared.wheel_lags_m,
            forces: Forces::Matrix(&prepared.t),
            line_model: prepared.model.as_ref(),
        },
        sensor,
        inputs,
        speed_mps,
        settings,
        numerics,
    )
}

/// Which form of the numerics runs: the fast paths, or the straightforward forms they are
/// tested against ([`reference`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Numerics {
    Fast,
    Reference,
}

/// Where the contact forces per unit irregularity come from.
enum Forces<'a> {
    /// The single vehicle's condensed 4×4 solve.
    Condensed(&'a [CondensedFrequency]),
    /// T(f) per frequency, row-major n×n.
    Matrix(&'a [C64]),
}

/// The wheels of the prediction.
struct Wheels<'a> {
    consist: &'a Consist,
    lags_m: &'a [f64],
    forces: Forces<'a>,
    /// The coupled train for the sleeper-passing lines (None: the single vehicle's model).
    line_model: Option<&'a CoupledTrain>,
}

fn predict_wheels(
    wheels: Wheels,
    sensor: &PreparedSensor,
    inputs: &EngineInputs,
    speed_mps: f64,
    settings: &WaysideSettings,
    numerics: Numerics,
) -> Result<WaysidePrediction, WaysideError> {
    settings.validate()?;
    if !(speed_mps.is_finite() && speed_mps > 0.0 && speed_mps <= 150.0) {
        return Err(WaysideError::invalid(
            "speed_mps",
            speed_mps,
            "must be > 0 and ≤ 150 m/s",
        ));
    }
    if !sensor.matches(&inputs.track, &sensor.grid) {
        return Err(WaysideError::GridMismatch);
    }
    let pps = sensor.settings.points_per_span;
    if !pps.is_multiple_of(settings.time_samples_per_span) {
        return Err(WaysideError::invalid(
            "time_samples_per_span",
            settings.time_samples_per_span,
            format!("must divide the table's points_per_span = {pps}"),
        ));
    }
    let stride = pps / settings.time_samples_per_span;
    let wheel_m = wheels.lags_m;
    let nw = wheel_m.len();
    let loads = wheels.consist.wheel_loads(inputs.static_wheel_load_n);
    let fs = settings.sample_rate_hz;
    let mut timing = Timing::new(
        speed_mps,
        fs,
        &settings.welch,
        &settings.interval,
        wheel_m[nw - 1],
        sensor.dx_m,
        stride,
    )?;
    timing.bending_coeff =
        (inputs.track.mass_per_length() / inputs.track.bending_stiffness()).powf(0.25);
    let mut warnings = Vec::new();
    if sensor.achieved_decay_db < sensor.settings.truncation_db {
        warnings.push(format!(
            "influence line truncated at {:.1} m where it has decayed only {:.1} dB (asked {:.0} dB)",
            sensor.half_length_m(),
            sensor.achieved_decay_db,
            sensor.settings.truncation_db
        ));
    }

    // Random part on the grid.
    let freq = &sensor.freq;
    let mc = timing.m_count;
    let k_seg = timing.seg_starts.len();
    let mut map = vec![0.0; freq.len() * mc];
    // The bands, their Welch bins and the grid rows their exact statistics read: only those
    // rows of the complex pseudo responses are kept.
    let n_bins = settings.welch.segment_len / 2 + 1;
    let df = fs / settings.welch.segment_len as f64;
    let (band_lo, band_hi) = settings.band_range_hz;
    let band_list: Vec<_> = bands_between(settings.band_kind, band_lo, band_hi.min(fs / 2.0))
        .into_iter()
        .map(|band| {
            let (first, w) = bin_weights(&band, df, n_bins);
            (band, first, w)
        })
        .collect();
    let (g_lo, g_hi) = band_list
        .iter()
        .filter_map(|(_, first, w)| bounds::band_rows(&timing, freq, *first, w.len()))
        .fold((usize::MAX, 0), |(a, b), rows| {
            (a.min(rows[0].0), b.max(rows[rows.len() - 1].1))
        });
    let mut amap = bounds::ComplexMap::new(g_lo.min(g_hi), g_hi, mc);
    let mut spare_row = vec![num_complex::Complex32::new(0.0, 0.0); mc];
    let mut seg_grid = vec![vec![0.0; freq.len()]; k_seg];
    let n_tab = (2 * sensor.half + 1) as i64;
    let stencils: Vec<(i64, [f64; 4])> = wheel_m
        .iter()
        .map(|d| {
            receptance::lagrange(timing.i1_first as f64 - d / sensor.dx_m + sensor.half as f64)
        })
        .collect();
    // Per wheel, the grid times whose stencil lies inside the table (the others add nothing).
    let ranges: Vec<(usize, usize)> = stencils
        .iter()
        .map(|(base0, _)| {
            let s = stride as i64;
            let lo = (-(-(1 - base0)).div_euclid(s)).max(0);
            let hi = ((n_tab - 3 - base0).div_euclid(s) + 1).min(mc as i64);
            (lo as usize, hi.max(lo) as usize)
        })
        .collect();
    let mut r = vec![C64::new(0.0, 0.0); nw];
    let mut p = vec![C64::new(0.0, 0.0); nw];
    let mut wheel_stencils: Vec<stencil::WheelStencil> = Vec::with_capacity(nw);
    let mut scratch = stencil::StencilScratch::default();
    // Support of every segment's weights on the grid (the other grid times add exact zeros).
    let seg_support: Vec<(usize, usize)> = timing
        .seg_weights
        .iter()
        .map(|w| {
            let a = w.iter().position(|x| *x != 0.0).unwrap_or(0);
            let b = w.iter().rposition(|x| *x != 0.0).map_or(a, |b| b + 1);
            (a, b)
        })
        .collect();
    for fi in 0..freq.len() {
        let f = freq[fi];
        // Pseudo excitation r̃_j = √S_r e^{−iωt_j}, t_j = lag_j / v.
        let amp = inputs.irregularity.temporal_psd(f, speed_mps).sqrt();
        let omega = 2.0 * PI * f;
        for (rj, d) in r.iter_mut().zip(wheel_m) {
            *rj = C64::from_polar(amp, -omega * (d / speed_mps));
        }
        match wheels.forces {
            Forces::Condensed(c) => {
                let rows = c[fi].response_matrix();
                for (i, pi) in p.iter_mut().enumerate() {
                    let row = &rows[15 + i];
                    *pi = row[0] * r[0] + row[1] * r[1] + row[2] * r[2] + row[3] * r[3];
                }
            }
            Forces::Matrix(t) => train::apply(&t[fi * nw * nw..(fi + 1) * nw * nw], &r, &mut p),
        }
        let w2 = (2.0 * PI * f).powi(2);
        wheel_stencils.clear();
        for (j, ((base0, w), &(lo, hi))) in stencils.iter().zip(&ranges).enumerate() {
            let g: [num_complex::Complex32; 4] = std::array::from_fn(|q| {
                let z = -p[j] * (w2 * w[q]);
                num_complex::Complex32::new(z.re as f32, z.im as f32)
            });
            wheel_stencils.push(stencil::WheelStencil {
                b0: (base0 - 1 + (lo * stride) as i64) as usize,
                lo,
                hi,
                g,
            });
        }
        let row = sensor.row(fi);
        let acc = match amap.row_mut(fi) {
            Some(r) => r,
            None => {
                spare_row.fill(num_complex::Complex32::new(0.0, 0.0));
                &mut spare_row
            }
        };
        // Complex pseudo response per grid time, wheel by wheel (4-point stencils).
        match numerics {
            Numerics::Reference => {
                stencil::stencil_sums_reference(row, stride, &wheel_stencils, acc)
            }
            Numerics::Fast => {
                scratch.sums(row, stride, &wheel_stencils, mc);
                for ((a, re), im) in acc.iter_mut().zip(&scratch.acc_re).zip(&scratch.acc_im) {
                    *a = num_complex::Complex32::new(*re, *im);
                }
            }
        }
        let out = &mut map[fi * mc..(fi + 1) * mc];
        for (o, a) in out.iter_mut().zip(acc.iter()) {
            *o = a.norm_sqr() as f64;
        }
        for (s, wts) in timing.seg_weights.iter().enumerate() {
            seg_grid[s][fi] = match numerics {
                Numerics::Reference => wts.iter().zip(out.iter()).map(|(w, v)| w * v).sum(),
                Numerics::Fast => {
                    let (a, b) = seg_support[s];
                    wts[a..b].iter().zip(&out[a..b]).map(|(w, v)| w * v).sum()
                }
            };
        }
    }
    let grid_random_psd: Vec<f64> = (0..freq.len())
        .map(|fi| seg_grid.iter().map(|s| s[fi]).sum::<f64>() / k_seg as f64)
        .collect();

    // Deterministic part.
    let single = if settings.parametric && wheels.line_model.is_none() {
        Some(coupled_model(inputs, speed_mps)?)
    } else {
        None
    };
    let lines = match (settings.parametric, wheels.line_model, single.as_ref()) {
        (true, Some(m), _) => deterministic::LineSolver::Train(m),
        (true, None, Some(m)) => deterministic::LineSolver::Single(m),
        _ => deterministic::LineSolver::None,
    };
    let det = deterministic::synthesise(sensor, lines, &timing, wheel_m, &loads, numerics)?;
    let seg_det = deterministic::segment_periodograms(&det.signal, &timing, &settings.welch)?;

    // Expected Welch bins.
    let n = settings.welch.segment_len;
    let n_bins = n / 2 + 1;
    let df = fs / n as f64;
    let bin_f: Vec<f64> = (0..n_bins).map(|k| k as f64 * df).collect();
    let seg_rand: Vec<Vec<f64>> = seg_grid
        .iter()
        .map(|s| bin_f.iter().map(|&f| interp_grid(freq, s, f)).collect())
        .collect();
    let mean = |v: &[Vec<f64>], k: usize| v.iter().map(|s| s[k]).sum::<f64>() / k_seg as f64;
    let random_psd: Vec<f64> = (0..n_bins).map(|k| mean(&seg_rand, k)).collect();
    let deterministic_psd: Vec<f64> = (0..n_bins).map(|k| mean(&seg_det, k)).collect();
    let noise = settings.noise_floor_psd;
    let total_psd: Vec<f64> = (0..n_bins)
        .map(|k| random_psd[k] + deterministic_psd[k] + noise)
        .collect();

    // Bands in the monitor's layout, with the non-stationary bounds.
    let stationary = BandEdofModel::new(&timing.window, settings.welch.hop_len());
    let rho = overlap_correlation(&timing.window, settings.welch.hop_len());
    let bin_edof = welch_edof(&rho, &[k_seg]);
    let alpha = 1.0 - settings.confidence;
    let mut bands = Vec::new();
    let mut exact_bands_missing = 0usize;
    let band_ctx = bounds::BandContext::new(&timing);
    let mut band_scratch = bounds::BandScratch::default();
    for (band, first, w) in band_list {
        let covered = !w.is_empty() && (first..first + w.len()).all(|k| random_psd[k].is_finite());
        let sum = |v: &[f64]| -> f64 {
            w.iter()
                .zip(&v[first..])
                .map(|(c, s)| c * if s.is_finite() { *s } else { 0.0 } * df)
                .sum()
        };
        let e_det = sum(&deterministic_psd);
        let e_noise: f64 = w.iter().map(|c| c * noise * df).sum();
        // Exact second-order statistics where the grid resolves the bins; else the
        // window-weighted mean and the envelope form of the variance.
        let exact = match numerics {
            Numerics::Fast => bounds::exact_band(
                &band_ctx,
                &mut band_scratch,
                &timing,
                freq,
                &amap,
                first,
                &w,
            ),
            Numerics::Reference => reference::exact_band_reference(&timing, freq, &amap, first, &w),
        };
        let (e_rand, nu_rand) = match exact {
            Some((m, v)) if v > 0.0 => (m, 2.0 * m * m / v),
            _ => {
                exact_bands_missing += 1;
                let envelope = band_envelope(freq, &map, mc, band.lower_hz, band.upper_hz, noise);
                (
                    sum(&random_psd),
                    bounds::random_band_edof(&timing, &envelope, &w),
                )
            }
        };
        let e = e_rand + e_det + e_noise;
        let var_rand = if nu_rand.is_finite() && nu_rand > 0.0 {
            2.0 * (e_rand + e_noise).powi(2) / nu_rand
        } else {
            0.0
        };
        // Random × deterministic cross term, diagonal in segments and bins.
        let mut var_cross = 0.0;
        for s in 0..k_seg {
            for (i, c) in w.iter().enumerate() {
                let k = first + i;
                let rr = seg_rand[s][k];
                let rr = if rr.is_finite() { rr } else { 0.0 } + noise;
                var_cross += 2.0 * c * c * seg_det[s][k] * rr * df * df;
            }
        }
        var_cross /= (k_seg * k_seg) as f64;
        let var = var_rand + var_cross;
        let edof = if var > 0.0 {
            (2.0 * e * e / var).min(1e6)
        } else {
            1e6
        };
        let stationary_edof = stationary
            .as_ref()
            .map_or(bin_edof, |m| m.band_edof(first, &w, &[k_seg]))
            .max(bin_edof);
        let (lower, upper) = if e > 0.0 {
            (
                e * chi2_quantile(edof, alpha / 2.0)? / edof,
                e * chi2_quantile(edof, 1.0 - alpha / 2.0)? / edof,
            )
        } else {
            (0.0, 0.0)
        };
        let n_full = w.iter().filter(|&&c| c >= 1.0).count();
        bands.push(WaysideBand {
            label: band.label.clone(),
            center_hz: band.center_hz,
            lower_hz: band.lower_hz,
            upper_hz: band.upper_hz,
            random_mean_square: e_rand,
            deterministic_mean_square: e_det,
            noise_mean_square: e_noise,
            mean_square: e,
            psd: e / band.width_hz(),
            edof,
            stationary_edof,
            lower_mean_square: lower,
            upper_mean_square: upper,
            resolved: n_full >= 2,
            covered,
        });
    }

    if exact_bands_missing > 0 {
        warnings.push(format!(
            "{exact_bands_missing} band(s) where the prediction grid is coarser than half a Welch bin \
             (or does not reach {SPREAD} bins beyond the band): window-weighted mean and envelope \
             variance used there (they miss the coherence of the wheels over the sensor and read \
             the EDOF high)",
            SPREAD = 6
        ));
    }
    let time_s: Vec<f64> = (0..mc).map(|m| timing.grid_time_s(m)).collect();
    Ok(WaysidePrediction {
        schema: WAYSIDE_SCHEMA,
        sensor: sensor.sensor.clone(),
        consist: wheels.consist.clone(),
        wheel_lags_m: wheel_m.to_vec(),
        speed_mps,
        sample_rate_hz: fs,
        welch: settings.welch.clone(),
        interval: IntervalInfo {
            lead_m: settings.interval.lead_m,
            trail_m: settings.interval.trail_m,
            start_s: timing.t0_s,
            end_s: timing.sample_time_s(timing.n_samples - 1),
            samples: timing.n_samples,
            segments: k_seg,
            segment_start_s: timing
                .seg_starts
                .iter()
                .map(|&s| timing.sample_time_s(s))
                .collect(),
        },
        confidence: settings.confidence,
        truncation_half_length_m: sensor.half_length_m(),
        truncation_decay_db: sensor.achieved_decay_db,
        bins: ExpectedBins {
            freq_hz: bin_f,
            random_psd,
            deterministic_psd,
            total_psd,
        },
        bands,
        lines: det.lines,
        quasi_static_accel_mps2: det.quasi_static,
        evolutionary: EvolutionaryMap {
            time_s,
            freq_hz: freq.clone(),
            psd: map,
        },
        grid_freq_hz: freq.clone(),
        grid_random_psd,
        warnings,
    })
}

/// `v` (on the increasing grid `freq`) at `f`: log-log interpolation where both neighbours
/// are positive, linear otherwise; NaN outside the grid.
fn interp_grid(freq: &[f64], v: &[f64], f: f64) -> f64 {
    let n = freq.len();
    if !(f >= freq[0] && f <= freq[n - 1]) {
        return f64::NAN;
    }
    let k = freq.partition_point(|&x| x < f).clamp(1, n - 1);
    let (f0, f1, v0, v1) = (freq[k - 1], freq[k], v[k - 1], v[k]);
    if v0 > 0.0 && v1 > 0.0 && f0 > 0.0 {
        let t = (f / f0).ln() / (f1 / f0).ln();
        (v0.ln() + t * (v1 / v0).ln()).exp()
    } else {
        let t = (f - f0) / (f1 - f0);
        v0 + t * (v1 - v0)
    }
}

/// Band-averaged evolutionary PSD per grid time (trapezoid over the grid frequencies in the
/// band; the nearest grid row when fewer than two lie in it), plus `noise`.
fn band_envelope(freq: &[f64], map: &[f64], mc: usize, lo: f64, hi: f64, noise: f64) -> Vec<f64> {
    let i0 = freq.partition_point(|&f| f < lo);
    let i1 = freq.partition_point(|&f| f <= hi);
    let mut env = vec![0.0; mc];
    if i1 >= i0 + 2 {
        let width = freq[i1 - 1] - freq[i0];
        for i in i0..i1 - 1 {
            let h = 0.5 * (freq[i + 1] - freq[i]) / width;
            for (m, e) in env.iter_mut().enumerate() {
                *e += h * (map[i * mc + m] + map[(i + 1) * mc + m]);
            }
        }
    } else {
        let c = (lo * hi).sqrt();
        let i = freq.partition_point(|&f| f < c).min(freq.len() - 1);
        env.copy_from_slice(&map[i * mc..(i + 1) * mc]);
    }
    env.iter_mut().for_each(|e| *e += noise);
    env
}
