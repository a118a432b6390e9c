//! The deterministic part of the sensor signal: the quasi-static deflection pulses of the
//! static wheel loads moving over the discretely supported rail, and the sleeper-passing lines
//! of the parametric excitation (docs/model.md, "Fixed wayside sensor").
//!
//! Both are synthesised as a sampled acceleration record over the evaluated interval and
//! passed through the same Welch estimator as the measurement, so their contribution to the
//! expected estimate (a zero-mean random part adds no cross term) is exact for the signal.

use super::Numerics;
use super::error::WaysideError;
use super::passage::Timing;
use super::receptance::{PreparedSensor, RIPPLE_POINTS, lagrange};
use crate::model::linalg::C64;
use crate::model::pem::{CoupledModel, CoupledTrain};
use crate::spectra::{QualityConfig, WelchConfig, welch};
use num_complex::Complex32;
use std::f64::consts::PI;

/// Samples between exact evaluations of a line's phase in the fast form.
const LINE_RESEED: usize = 64;

/// One sleeper-passing line: harmonic n of v/l.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ParametricLine {
    /// Harmonic number n.
    pub harmonic: usize,
    /// Line frequency n·v/l (Hz).
    pub freq_hz: f64,
    /// Amplitude of the equivalent irregularity (m, peak).
    pub equivalent_irregularity_m: f64,
    /// Peak dynamic contact force at wheel 1 (N).
    pub contact_force_n: f64,
    /// Largest acceleration amplitude of the line at the sensor during the interval (m/s², peak).
    pub sensor_peak_accel_mps2: f64,
}

/// The deterministic record and what went into it.
pub(crate) struct Deterministic {
    /// Acceleration samples over the interval (m/s²): quasi-static pulses + lines.
    pub signal: Vec<f64>,
    /// Quasi-static part alone (m/s²).
    pub quasi_static: Vec<f64>,
    pub lines: Vec<ParametricLine>,
}

/// How the sleeper-passing lines reach the contact forces.
pub(crate) enum LineSolver<'a> {
    /// No lines.
    None,
    /// The single vehicle's coupled model (4 wheels).
    Single(&'a CoupledModel),
    /// The whole train, all wheels coupled through the rail.
    Train(&'a CoupledTrain),
}

impl LineSolver<'_> {
    /// Contact forces for the irregularity amplitudes `r` at `freq_hz`.
    fn contact_forces(&self, freq_hz: f64, r: &[C64]) -> Result<Vec<C64>, WaysideError> {
        match self {
            LineSolver::None => Ok(vec![C64::new(0.0, 0.0); r.len()]),
            LineSolver::Single(m) => Ok(m
                .solve(freq_hz, [r[0], r[1], r[2], r[3]])?
                .contact_force
                .to_vec()),
            LineSolver::Train(m) => {
                let t = m.contact_force_matrix(freq_hz)?;
                let flat: Vec<C64> = (0..r.len() * r.len())
                    .map(|k| t[(k / r.len(), k % r.len())])
                    .collect();
                let mut p = vec![C64::new(0.0, 0.0); r.len()];
                super::train::apply(&flat, r, &mut p);
                Ok(p)
            }
        }
    }
}

/// The record at the sensor. `wheel_m[j]` = distance of wheel j behind wheel 1 (m),
/// `loads_n[j]` its static load (N).
pub(crate) fn synthesise(
    sensor: &PreparedSensor,
    lines_from: LineSolver,
    timing: &Timing,
    wheel_m: &[f64],
    loads_n: &[f64],
    numerics: Numerics,
) -> Result<Deterministic, WaysideError> {
    let v = timing.speed_mps;
    let n = timing.n_samples;
    let mut qs = vec![0.0; n];
    // Only wheels within the static line's reach add to a sample.
    let reach = sensor.static_half as f64 * sensor.static_dx_m;
    for (i, a) in qs.iter_mut().enumerate() {
        let x1 = v * timing.sample_time_s(i);
        *a = wheel_m
            .iter()
            .zip(loads_n)
            .map(|(d, q)| {
                if (x1 - d).abs() > reach + sensor.static_dx_m {
                    0.0
                } else {
                    q * v * v * sensor.static_curvature_at(x1 - d)
                }
            })
            .sum();
    }
    let mut signal = qs.clone();
    let mut lines = Vec::new();
    if !matches!(lines_from, LineSolver::None) {
        parametric(
            sensor,
            &lines_from,
            timing,
            wheel_m,
            loads_n,
            &mut signal,
            &mut lines,
            numerics,
        )?;
    }
    Ok(Deterministic {
        signal,
        quasi_static: qs,
        lines,
    })
}

/// Sleeper-passing lines, first-order form: the static deflection under a moving wheel,
/// Q·H(ξ, ξ; 0) with ξ = X mod l, acts as an equivalent periodic irregularity; each of its
/// Fourier lines n·v/l goes through the coupled solve (support phase frozen) and reaches the
/// sensor through the moving-load receptance at the line frequency.
fn parametric(
    sensor: &PreparedSensor,
    model: &LineSolver,
    timing: &Timing,
    wheel_m: &[f64],
    loads_n: &[f64],
    signal: &mut [f64],
    lines: &mut Vec<ParametricLine>,
    numerics: Numerics,
) -> Result<(), WaysideError> {
    let l = sensor.track.spacing_m;
    let v = timing.speed_mps;
    let xs = sensor.sensor.position_m(l);
    let freq = &sensor.freq;
    let fmax = freq[freq.len() - 1].min(timing.fs / 2.0);
    let dx = sensor.dx_m;
    // Fine time grid: wheel 1 on every table point.
    let i_first = timing.i1_first;
    let m_count = timing.m_count * timing.stride + 1;
    let mean = sensor.ripple.iter().sum::<f64>() / RIPPLE_POINTS as f64;
    for h in 1..RIPPLE_POINTS / 2 {
        let f_h = h as f64 * v / l;
        if f_h > fmax {
            break;
        }
        if f_h < freq[0] {
            continue;
        }
        // Fourier coefficient of r_eq(ξ) = Q_j (H(ξ,ξ;0) − mean), e^{+i2πnξ/l} convention.
        let coefficient = |q_n: f64| -> C64 {
            sensor
                .ripple
                .iter()
                .enumerate()
                .map(|(q, r)| {
                    C64::from_polar(
                        q_n * (r - mean) / RIPPLE_POINTS as f64,
                        -2.0 * PI * (h * q) as f64 / RIPPLE_POINTS as f64,
                    )
                })
                .sum()
        };
        let c0 = coefficient(loads_n[0]);
        // Wheel j is at X_s + v t − d_j: r_j(t) = Re(2c_j e^{i2πh(X_s − d_j)/l} e^{iω_h t}).
        let r: Vec<C64> = wheel_m
            .iter()
            .zip(loads_n)
            .map(|(d, &q)| {
                let c = if q == loads_n[0] { c0 } else { coefficient(q) };
                c * 2.0 * C64::from_polar(1.0, 2.0 * PI * h as f64 * (xs - d) / l)
            })
            .collect();
        let p = model.contact_forces(f_h, &r)?;
        let c = c0;
        // Table rows bracketing f_h.
        let k = freq.partition_point(|&f| f < f_h).clamp(1, freq.len() - 1);
        let t = (f_h - freq[k - 1]) / (freq[k] - freq[k - 1]);
        let (ra, rb) = (sensor.row(k - 1), sensor.row(k));
        let hrow = |i: usize| -> C64 {
            let (a, b): (Complex32, Complex32) = (ra[i], rb[i]);
            C64::new(a.re as f64, a.im as f64) * (1.0 - t) + C64::new(b.re as f64, b.im as f64) * t
        };
        let omega = 2.0 * PI * f_h;
        let n_tab = ra.len() as i64;
        let mut env = vec![C64::new(0.0, 0.0); m_count];
        for (j, d) in wheel_m.iter().enumerate() {
            let (base0, w) = lagrange(i_first as f64 - d / dx + sensor.half as f64);
            let g: [C64; 4] = std::array::from_fn(|q| -p[j] * (omega * omega * w[q]));
            // Grid times whose stencil lies inside the table (the others add nothing).
            let lo = (1 - base0).clamp(0, m_count as i64) as usize;
            let hi = (n_tab - 2 - base0).clamp(0, m_count as i64) as usize;
            for (k, e) in env[lo..hi.max(lo)].iter_mut().enumerate() {
                let b = (base0 + (lo + k) as i64 - 1) as usize;
                *e += g[0] * hrow(b) + g[1] * hrow(b + 1) + g[2] * hrow(b + 2) + g[3] * hrow(b + 3);
            }
        }
        let mut peak = 0.0f64;
        // e^{iωt_i}: exact every LINE_RESEED samples, by the rotation e^{iω/f_s} in between
        // (fast form; rounding ≲ LINE_RESEED · 1e-16 relative), or exact at every sample.
        let rotation = C64::from_polar(1.0, omega / timing.fs);
        let mut phasor = C64::new(1.0, 0.0);
        for (i, s) in signal.iter_mut().enumerate() {
            let ti = timing.sample_time_s(i);
            phasor = if numerics == Numerics::Reference || i % LINE_RESEED == 0 {
                C64::from_polar(1.0, omega * ti)
            } else {
                phasor * rotation
            };
            let gpos = v * ti / dx - i_first as f64;
            let m = gpos.floor().max(0.0) as usize;
            if m + 1 >= m_count {
                continue;
            }
            let fr = gpos - m as f64;
            let a = env[m] * (1.0 - fr) + env[m + 1] * fr;
            // The fast form compares squared magnitudes (one square root at the end).
            peak = peak.max(match numerics {
                Numerics::Reference => a.norm(),
                Numerics::Fast => a.norm_sqr(),
            });
            *s += (a * phasor).re;
        }
        if numerics == Numerics::Fast {
            peak = peak.sqrt();
        }
        lines.push(ParametricLine {
            harmonic: h,
            freq_hz: f_h,
            equivalent_irregularity_m: 2.0 * c.norm(),
            contact_force_n: p[0].norm(),
            sensor_peak_accel_mps2: peak,
        });
    }
    Ok(())
}

/// Per-segment one-sided periodograms of `signal` with the measured estimate's settings
/// ((m/s²)²/Hz per bin), by the crate's Welch estimator on each segment alone.
pub(crate) fn segment_periodograms(
    signal: &[f64],
    timing: &Timing,
    welch_cfg: &WelchConfig,
) -> Result<Vec<Vec<f64>>, WaysideError> {
    let n = timing.seg_len;
    let bins = n / 2 + 1;
    let quality = QualityConfig::default();
    timing
        .seg_starts
        .iter()
        .map(|&s| {
            let seg = &signal[s..s + n];
            if seg.iter().all(|x| *x == 0.0) {
                return Ok(vec![0.0; bins]);
            }
            Ok(welch(seg, timing.fs, welch_cfg, &quality)?.psd)
        })
        .collect()
}
