//! Timing of one pass-by: the evaluated interval, the Welch segments the measured estimate
//! uses on it, and the coarse time grid the evolutionary PSD is evaluated on, with the weight
//! every segment gives to each grid time.

use super::error::WaysideError;
use crate::spectra::WelchConfig;

/// The evaluated interval of a passage, in distances: it opens when the first wheel is
/// `lead_m` before the sensor and closes when the last wheel is `trail_m` past it. With
/// `lead_m = trail_m = 0` it is the `TrainPassage` interval (first axle over the sensor to
/// last axle past it).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PassageInterval {
    /// Distance of wheel 1 before the sensor when the interval opens (m, ≥ 0).
    pub lead_m: f64,
    /// Distance of the last wheel past the sensor when the interval closes (m, ≥ 0).
    pub trail_m: f64,
}

impl PassageInterval {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), WaysideError> {
        for (field, v) in [("lead_m", self.lead_m), ("trail_m", self.trail_m)] {
            if !(v.is_finite() && (0.0..=1000.0).contains(&v)) {
                return Err(WaysideError::invalid(field, v, "must be in [0, 1000] m"));
            }
        }
        Ok(())
    }
}

/// Sample and segment timing of one passage (times relative to wheel 1 over the sensor).
#[derive(Clone, Debug)]
pub(crate) struct Timing {
    pub speed_mps: f64,
    pub fs: f64,
    /// Time of sample 0 (s).
    pub t0_s: f64,
    /// Samples in the interval.
    pub n_samples: usize,
    /// Segment length, hop, start samples.
    pub seg_len: usize,
    pub seg_starts: Vec<usize>,
    /// The Welch window and Σw².
    pub window: Vec<f64>,
    pub energy: f64,
    /// Coarse grid: wheel 1 at table index `i1_first + m·stride`, m = 0..m_count.
    pub i1_first: i64,
    pub stride: usize,
    pub m_count: usize,
    pub dx_m: f64,
    /// Per segment: weight of every grid time (sums to 1 per segment).
    pub seg_weights: Vec<Vec<f64>>,
    /// Per segment: the window amplitude w(n − s_k) of every sample spread onto the grid
    /// (the same linear hat functions), for windowed DFTs evaluated on the grid.
    pub seg_amplitude: Vec<Vec<f64>>,
    /// (m/EI)^{1/4} of the rail (s^{1/2}/m): the free bending wavenumber at ω is
    /// √ω·(m/EI)^{1/4}, an upper bound on the propagating wavenumber on a foundation; it
    /// sets the Doppler spread of [`Timing::spread_bins`]. 0 ignores the Doppler shift.
    pub bending_coeff: f64,
}

impl Timing {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        speed_mps: f64,
        fs: f64,
        welch: &WelchConfig,
        interval: &PassageInterval,
        last_wheel_m: f64,
        dx_m: f64,
        stride: usize,
    ) -> Result<Timing, WaysideError> {
        let t0 = -interval.lead_m / speed_mps;
        let t1 = (last_wheel_m + interval.trail_m) / speed_mps;
        let n_samples = ((t1 - t0) * fs).floor() as usize + 1;
        if n_samples > 50_000_000 {
            return Err(WaysideError::invalid(
                "interval",
                format!("{n_samples} samples"),
                "at most 5e7 samples (shorten the interval or lower the rate)",
            ));
        }
        let n = welch.segment_len;
        let hop = welch.hop_len();
        if n_samples < n {
            return Err(WaysideError::TooShort {
                needed: n,
                got: n_samples,
            });
        }
        let k = (n_samples - n) / hop + 1;
        let seg_starts: Vec<usize> = (0..k).map(|s| s * hop).collect();
        let window = welch.window.samples(n);
        let energy: f64 = window.iter().map(|w| w * w).sum();
        let step_m = stride as f64 * dx_m;
        let i1_first = (speed_mps * t0 / dx_m).floor() as i64 - stride as i64;
        let m_count =
            ((speed_mps * t1 / dx_m - i1_first as f64) / stride as f64).ceil() as usize + 2;
        let mut seg_weights = vec![vec![0.0; m_count]; k];
        let mut seg_amplitude = vec![vec![0.0; m_count]; k];
        for (s, &start) in seg_starts.iter().enumerate() {
            let wa = &mut seg_amplitude[s];
            let ws = &mut seg_weights[s];
            for (i, w) in window.iter().enumerate() {
                let t = t0 + (start + i) as f64 / fs;
                let g = (speed_mps * t - i1_first as f64 * dx_m) / step_m;
                let m = g.floor() as usize;
                let fr = g - m as f64;
                let wt = w * w / energy;
                ws[m] += wt * (1.0 - fr);
                ws[m + 1] += wt * fr;
                wa[m] += w * (1.0 - fr);
                wa[m + 1] += w * fr;
            }
        }
        Ok(Timing {
            speed_mps,
            fs,
            t0_s: t0,
            n_samples,
            seg_len: n,
            seg_starts,
            window,
            energy,
            i1_first,
            stride,
            m_count,
            dx_m,
            seg_weights,
            seg_amplitude,
            bending_coeff: 0.0,
        })
    }

    /// Welch bins on either side of a pseudo-excitation frequency up to `f_hz` over which its
    /// windowed DFT is kept: [`PASSING_SPREAD_BINS`](super::bounds::PASSING_SPREAD_BINS) (the
    /// Hann main lobe and a wheel passing within a segment) plus the Doppler shift v·k(f)/2π
    /// of the waves a moving wheel sends to the fixed sensor (its pseudo response turns its
    /// phase at that rate): 4.9 bins at 1 kHz and 80 km/h, 10 bins at 160 km/h for the paper
    /// rail and 3.125 Hz bins. Power shifted beyond the kept bins would be lost from the
    /// expected estimate.
    pub fn spread_bins(&self, f_hz: f64) -> usize {
        let df = self.fs / self.seg_len as f64;
        let k = (2.0 * std::f64::consts::PI * f_hz.max(0.0)).sqrt() * self.bending_coeff;
        let doppler = self.speed_mps * k / (2.0 * std::f64::consts::PI * df);
        super::bounds::PASSING_SPREAD_BINS + doppler.ceil().clamp(0.0, 4096.0) as usize
    }

    /// Time of coarse grid point `m` (s).
    pub fn grid_time_s(&self, m: usize) -> f64 {
        (self.i1_first + (m * self.stride) as i64) as f64 * self.dx_m / self.speed_mps
    }

    /// Time of sample `n` (s).
    pub fn sample_time_s(&self, n: usize) -> f64 {
        self.t0_s + n as f64 / self.fs
    }

    /// Fractional coarse-grid index of time `t` (s).
    pub fn grid_position(&self, t: f64) -> f64 {
        (self.speed_mps * t / self.dx_m - self.i1_first as f64) / self.stride as f64
    }
}
