//! One engine output's predicted PSD on a fine grid, with log–log interpolation.

use serde::Serialize;

use super::{GRID_LINEAR_STEP_HZ, GRID_REL_STEP, SimulationError};
use crate::predict::EngineInputs;
use crate::predict::{FrequencyGrid, predict};

/// A predicted one-sided PSD of one engine output (e.g. `"rail_sensor_accel"`, in
/// (m/s²)²/Hz) on a strictly increasing frequency grid.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelSpectrum {
    /// Engine output name (see [`crate::predict::RESPONSES`]).
    pub channel: String,
    /// Speed of the prediction (m/s).
    pub speed_mps: f64,
    /// Grid (Hz), strictly increasing.
    pub freq_hz: Vec<f64>,
    /// PSD on the grid (output unit, e.g. (m/s²)²/Hz).
    pub psd: Vec<f64>,
    /// Warnings of the prediction (irregularity or pad law extrapolated, …).
    pub warnings: Vec<String>,
}

/// Points of a log grid from `fmin_hz` to `fmax_hz` whose consecutive ratio is at most
/// `1 + rel_step` (at least 2).
pub fn log_grid_points(fmin_hz: f64, fmax_hz: f64, rel_step: f64) -> usize {
    let n = ((fmax_hz / fmin_hz).ln() / rel_step.ln_1p()).ceil();
    if n.is_finite() && n >= 1.0 {
        n as usize + 1
    } else {
        2
    }
}

/// The fine prediction grid from `fmin_hz` to `fmax_hz`: log spaced with relative step
/// [`GRID_REL_STEP`] up to `GRID_LINEAR_STEP_HZ / GRID_REL_STEP` (100 Hz), linear with step
/// [`GRID_LINEAR_STEP_HZ`] above. Returned as one or two [`FrequencyGrid`]s (log, then
/// linear; the linear one starts one step above the log one's end).
pub fn fine_grids(fmin_hz: f64, fmax_hz: f64) -> Vec<FrequencyGrid> {
    let crossover = GRID_LINEAR_STEP_HZ / GRID_REL_STEP;
    let mut grids = Vec::new();
    let log_end = fmax_hz.min(crossover.max(fmin_hz));
    if log_end > fmin_hz {
        grids.push(FrequencyGrid {
            fmin_hz,
            fmax_hz: log_end,
            points: log_grid_points(fmin_hz, log_end, GRID_REL_STEP),
            log: true,
        });
    }
    if fmax_hz > log_end {
        let start = if grids.is_empty() {
            log_end
        } else {
            log_end + GRID_LINEAR_STEP_HZ
        };
        let steps = ((fmax_hz - start) / GRID_LINEAR_STEP_HZ).ceil().max(1.0) as usize;
        grids.push(FrequencyGrid {
            fmin_hz: start.min(fmax_hz),
            fmax_hz,
            points: steps + 1,
            log: false,
        });
    }
    grids
}

impl ModelSpectrum {
    /// Runs the engine ([`crate::predict::predict`]) for `inputs` at `speed_mps` on `grid`
    /// and keeps `channel`. `pad_valid_max_hz` only controls the pad-extrapolation warning
    /// (pass `f64::INFINITY` for none).
    pub fn predict(
        inputs: &EngineInputs,
        channel: &str,
        speed_mps: f64,
        grid: &FrequencyGrid,
        pad_valid_max_hz: f64,
    ) -> Result<ModelSpectrum, SimulationError> {
        if !(grid.fmin_hz.is_finite()
            && grid.fmin_hz > 0.0
            && grid.fmax_hz.is_finite()
            && grid.fmax_hz > grid.fmin_hz)
        {
            return Err(SimulationError::invalid(
                "grid",
                format!("{}–{} Hz", grid.fmin_hz, grid.fmax_hz),
                "need 0 < fmin_hz < fmax_hz, both finite",
            ));
        }
        if !(speed_mps.is_finite() && speed_mps > 0.0) {
            return Err(SimulationError::invalid(
                "speed_mps",
                speed_mps,
                "must be finite and > 0 (m/s)",
            ));
        }
        let pred = predict(inputs, speed_mps, grid, pad_valid_max_hz)?;
        let psd = pred
            .psd_of(channel)
            .ok_or_else(|| {
                SimulationError::invalid(
                    "channel",
                    channel,
                    "must be one of the engine outputs (predict::RESPONSES)",
                )
            })?
            .to_vec();
        Ok(ModelSpectrum {
            channel: channel.to_string(),
            speed_mps,
            freq_hz: pred.frequency_hz,
            psd,
            warnings: pred.warnings,
        })
    }

    /// Same on the [`fine_grids`] from `fmin_hz` to `fmax_hz`: fine enough to resolve the
    /// model's inter-wheel interference ripple (period `1/t_lag`, ≈ 1.5 Hz for the paper's
    /// 14.8 m between wheels 1 and 4 at 22.2 m/s: ≥ 8 points per period for speeds
    /// ≥ 12 m/s), and far more than the ≥ 2 points per band the band integration needs.
    pub fn predict_fine(
        inputs: &EngineInputs,
        channel: &str,
        speed_mps: f64,
        fmin_hz: f64,
        fmax_hz: f64,
        pad_valid_max_hz: f64,
    ) -> Result<ModelSpectrum, SimulationError> {
        if !(fmin_hz.is_finite() && fmin_hz > 0.0 && fmax_hz.is_finite() && fmax_hz > fmin_hz) {
            return Err(SimulationError::invalid(
                "grid",
                format!("{fmin_hz}–{fmax_hz} Hz"),
                "need 0 < fmin_hz < fmax_hz, both finite",
            ));
        }
        let mut out: Option<ModelSpectrum> = None;
        for grid in fine_grids(fmin_hz, fmax_hz) {
            let part = Self::predict(inputs, channel, speed_mps, &grid, pad_valid_max_hz)?;
            match &mut out {
                None => out = Some(part),
                Some(m) => {
                    m.freq_hz.extend(part.freq_hz);
                    m.psd.extend(part.psd);
                    for w in part.warnings {
                        // Same warning with the other grid's range: keep the first only.
                        let head = |s: &str| s.split("; the grid").next().unwrap_or(s).to_string();
                        if !m.warnings.iter().any(|x| head(x) == head(&w)) {
                            m.warnings.push(w);
                        }
                    }
                }
            }
        }
        let mut out = out.ok_or_else(|| {
            SimulationError::invalid("grid", format!("{fmin_hz}–{fmax_hz} Hz"), "empty grid")
        })?;
        // The kept warning quotes its own sub-grid; quote the whole grid instead.
        const SPAN: &str = "the grid spans ";
        for w in &mut out.warnings {
            if let Some(i) = w.find(SPAN)
                && let Some(j) = w[i + SPAN.len()..].find(" Hz")
            {
                w.replace_range(
                    i + SPAN.len()..i + SPAN.len() + j,
                    &format!("{fmin_hz:.3}–{fmax_hz:.1}"),
                );
            }
        }
        Ok(out)
    }

    /// PSD at `freq_hz`: log–log interpolation between the neighbouring grid points (linear
    /// where either value is ≤ 0); 0 outside the grid.
    pub fn psd_at(&self, freq_hz: f64) -> f64 {
        let f = &self.freq_hz;
        let n = f.len();
        if n == 0 || !(freq_hz >= f[0] && freq_hz <= f[n - 1]) {
            return 0.0;
        }
        let i = f.partition_point(|&x| x <= freq_hz).clamp(1, n - 1) - 1;
        self.interpolate(i, freq_hz)
    }

    /// [`ModelSpectrum::psd_at`] as a closure that remembers where it is on the grid:
    /// the same values, but O(1) per call for increasing frequencies (as in FFT synthesis).
    pub fn psd_cursor(&self) -> impl FnMut(f64) -> f64 + '_ {
        let mut i = 0usize;
        move |freq_hz| {
            let f = &self.freq_hz;
            let n = f.len();
            if n < 2 || !(freq_hz >= f[0] && freq_hz <= f[n - 1]) {
                return self.psd_at(freq_hz);
            }
            if freq_hz < f[i] {
                i = 0;
            }
            while i + 2 < n && f[i + 1] <= freq_hz {
                i += 1;
            }
            self.interpolate(i, freq_hz)
        }
    }

    /// Interpolates in grid interval `[i, i + 1]`.
    fn interpolate(&self, i: usize, freq_hz: f64) -> f64 {
        let f = &self.freq_hz;
        let (f0, f1, s0, s1) = (f[i], f[i + 1], self.psd[i], self.psd[i + 1]);
        if freq_hz == f0 {
            return s0;
        }
        if s0 > 0.0 && s1 > 0.0 {
            let t = (freq_hz / f0).ln() / (f1 / f0).ln();
            (s0.ln() + t * (s1 / s0).ln()).exp()
        } else {
            s0 + (freq_hz - f0) / (f1 - f0) * (s1 - s0)
        }
    }

    /// The same spectrum multiplied by a power gain `gain(f)` (e.g. a sensor-mount
    /// resonance `|T(f)|²`).
    pub fn with_power_gain(&self, gain: impl Fn(f64) -> f64) -> ModelSpectrum {
        ModelSpectrum {
            psd: self
                .freq_hz
                .iter()
                .zip(&self.psd)
                .map(|(f, s)| s * gain(*f))
                .collect(),
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spectrum(freq_hz: Vec<f64>, psd: Vec<f64>) -> ModelSpectrum {
        ModelSpectrum {
            channel: "x".into(),
            speed_mps: 1.0,
            freq_hz,
            psd,
            warnings: vec![],
        }
    }

    #[test]
    fn log_log_interpolation_is_exact_for_power_laws() {
        // S = f² sampled at 1, 10, 100 Hz: log–log interpolation reproduces f² exactly
        // (to round-off, 1e-12 relative).
        let s = spectrum(vec![1.0, 10.0, 100.0], vec![1.0, 100.0, 1e4]);
        for f in [1.0, 2.0, 3.7, 10.0, 55.0, 100.0] {
            assert!((s.psd_at(f) / (f * f) - 1.0).abs() < 1e-12, "{f}");
        }
        let mut cursor = s.psd_cursor();
        for f in [1.0, 2.0, 3.7, 10.0, 55.0, 100.0, 3.0, 100.5, 0.2] {
            assert_eq!(cursor(f), s.psd_at(f), "{f}");
        }
        assert_eq!(s.psd_at(0.5), 0.0);
        assert_eq!(s.psd_at(100.5), 0.0);
        assert_eq!(s.psd_at(f64::NAN), 0.0);
        // A zero end falls back to linear interpolation (no NaN from ln 0).
        let z = spectrum(vec![1.0, 2.0], vec![0.0, 4.0]);
        assert_eq!(z.psd_at(1.5), 2.0);
    }

    #[test]
    fn fine_grid_is_increasing_and_meets_both_steps() {
        let f: Vec<f64> = fine_grids(0.5, 2560.0)
            .iter()
            .flat_map(|g| g.frequencies())
            .collect();
        assert_eq!(f[0], 0.5);
        assert_eq!(*f.last().unwrap(), 2560.0);
        for w in f.windows(2) {
            let step = w[1] - w[0];
            assert!(step > 0.0, "{w:?}");
            // Log part: ratio ≤ 1.001; linear part: ≤ 0.1 Hz (1e-9 for round-off).
            assert!(w[1] / w[0] <= 1.001 + 1e-9 || step <= 0.1 + 1e-9, "{w:?}");
        }
        let g = fine_grids(200.0, 201.0);
        assert_eq!(g.len(), 1);
        assert!(!g[0].log);
        assert_eq!(fine_grids(1.0, 20.0).len(), 1);
    }

    #[test]
    fn grid_points_meet_the_step() {
        let n = log_grid_points(1.0, 1200.0, 1e-3);
        let ratio = 1200f64.powf(1.0 / (n - 1) as f64);
        assert!(ratio <= 1.001 && ratio > 1.000_99, "{n} {ratio}");
        assert_eq!(log_grid_points(1.0, 1.0, 1e-3), 2);
    }
}
