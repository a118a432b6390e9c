//! The frequency grid a prediction is evaluated on.

/// Frequency grid of a prediction: `points` frequencies from `fmin_hz` to `fmax_hz` (Hz),
/// log- or linearly spaced, both ends included.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FrequencyGrid {
    pub fmin_hz: f64,
    pub fmax_hz: f64,
    pub points: usize,
    pub log: bool,
}

impl FrequencyGrid {
    pub fn frequencies(&self) -> Vec<f64> {
        let n = self.points.max(2);
        (0..n)
            .map(|i| {
                let s = i as f64 / (n - 1) as f64;
                if self.log {
                    self.fmin_hz * (self.fmax_hz / self.fmin_hz).powf(s)
                } else {
                    self.fmin_hz + s * (self.fmax_hz - self.fmin_hz)
                }
            })
            .collect()
    }
}
