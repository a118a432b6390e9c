//! Data windows (tapers) for Welch segments.
//!
//! All windows are the *periodic* ("DFT-even") forms, i.e. what
//! `scipy.signal.get_window(name, n)` returns with its default `fftbins=True`:
//! `w[n] = Σ_m (−1)^m a_m cos(2π m n / N)`, `n = 0 … N−1`.

use serde::{Deserialize, Serialize};

/// Window family applied to each Welch segment before the DFT.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowKind {
    /// Hann: `0.5 − 0.5 cos(2πn/N)`. Equivalent noise bandwidth 1.5 bins.
    #[default]
    Hann,
    /// Hamming: `0.54 − 0.46 cos(2πn/N)`.
    Hamming,
    /// Blackman: `0.42 − 0.5 cos(2πn/N) + 0.08 cos(4πn/N)`.
    Blackman,
    /// Rectangular (boxcar): `1`.
    Rectangular,
}

impl WindowKind {
    /// Cosine-sum coefficients `a_m` (see the module docs).
    fn coefficients(self) -> &'static [f64] {
        match self {
            WindowKind::Hann => &[0.5, 0.5],
            WindowKind::Hamming => &[0.54, 0.46],
            WindowKind::Blackman => &[0.42, 0.5, 0.08],
            WindowKind::Rectangular => &[1.0],
        }
    }

    /// The periodic window of length `len` (empty for `len == 0`).
    pub fn samples(self, len: usize) -> Vec<f64> {
        let a = self.coefficients();
        (0..len)
            .map(|n| {
                let phase = std::f64::consts::TAU * n as f64 / len as f64;
                a.iter()
                    .enumerate()
                    .map(|(m, &am)| {
                        let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
                        sign * am * (m as f64 * phase).cos()
                    })
                    .sum()
            })
            .collect()
    }
}

/// Equivalent noise bandwidth of `window`, in bins: `N Σw² / (Σw)²`.
/// (1.5 for Hann, 1.0 for rectangular.) Returns NaN for an empty or all-zero window.
pub fn enbw_bins(window: &[f64]) -> f64 {
    let s1: f64 = window.iter().sum();
    let s2: f64 = window.iter().map(|w| w * w).sum();
    window.len() as f64 * s2 / (s1 * s1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periodic_forms() {
        let n = 8;
        let h = WindowKind::Hann.samples(n);
        // Periodic Hann of length 8: 0, 0.1464, 0.5, 0.8536, 1, 0.8536, 0.5, 0.1464.
        let expect = [
            0.0,
            0.146_446_609_4,
            0.5,
            0.853_553_390_6,
            1.0,
            0.853_553_390_6,
            0.5,
            0.146_446_609_4,
        ];
        for (a, b) in h.iter().zip(expect) {
            assert!((a - b).abs() < 1e-10);
        }
        assert!((WindowKind::Hamming.samples(n)[0] - 0.08).abs() < 1e-15);
        assert!(WindowKind::Blackman.samples(n)[0].abs() < 1e-15);
        assert!((WindowKind::Blackman.samples(n)[4] - 1.0).abs() < 1e-15);
        assert!(WindowKind::Rectangular.samples(n).iter().all(|&w| w == 1.0));
        assert!(WindowKind::Hann.samples(0).is_empty());
    }

    #[test]
    fn enbw_known_values() {
        // Textbook ENBW: Hann 1.5, Hamming 1.3628, Blackman 1.7268, boxcar 1 (exact
        // for the periodic forms at any N ≥ 5 up to rounding; 1e-4 covers the
        // 4-digit table values).
        assert!((enbw_bins(&WindowKind::Hann.samples(1024)) - 1.5).abs() < 1e-12);
        assert!((enbw_bins(&WindowKind::Hamming.samples(1024)) - 1.3628).abs() < 1e-4);
        assert!((enbw_bins(&WindowKind::Blackman.samples(1024)) - 1.7268).abs() < 1e-4);
        assert!((enbw_bins(&WindowKind::Rectangular.samples(1024)) - 1.0).abs() < 1e-15);
    }
}
