//! Linear-phase anti-alias decimation from the integration rate to the output rate.
//!
//! Kaiser-windowed sinc low-pass (J.F. Kaiser's design formulas, as in Oppenheim &
//! Schafer, Discrete-Time Signal Processing, §7.5): pass band up to 0.8 × the output
//! Nyquist frequency with ±0.01 dB ripple, stop band from the output Nyquist frequency on
//! with ≥ 60 dB attenuation (designed for 65 dB, which also keeps the pass-band ripple within ±0.01 dB), unit gain at 0 Hz. The kernel is centred on each output
//! instant (no delay); samples before the start repeat the first value (the simulation
//! starts from static equilibrium) and after the end the last one.

use std::collections::VecDeque;
use std::f64::consts::PI;

/// Stop-band attenuation (dB).
const ATTENUATION_DB: f64 = 65.0;
/// Pass-band edge as a fraction of the output Nyquist frequency.
pub const PASSBAND_FRACTION: f64 = 0.8;

/// FIR kernel for decimation by `factor` (odd length, unit DC gain). Factor 1: identity.
pub fn kernel(factor: usize) -> Vec<f64> {
    if factor <= 1 {
        return vec![1.0];
    }
    let q = factor as f64;
    // Normalised to the input rate: stop band at 0.5/q, pass band at 0.4/q.
    let (fp, fs) = (PASSBAND_FRACTION * 0.5 / q, 0.5 / q);
    let dw = 2.0 * PI * (fs - fp);
    let m = ((ATTENUATION_DB - 8.0) / (2.285 * dw)).ceil() as usize;
    let m = m + (m % 2); // even order ⇒ odd length, symmetric about the centre
    let beta = 0.1102 * (ATTENUATION_DB - 8.7);
    let fc = 0.5 * (fp + fs);
    let half = m as f64 / 2.0;
    let mut h: Vec<f64> = (0..=m)
        .map(|n| {
            let t = n as f64 - half;
            let sinc = if t == 0.0 {
                2.0 * fc
            } else {
                (2.0 * PI * fc * t).sin() / (PI * t)
            };
            let r = t / half;
            sinc * bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / bessel_i0(beta)
        })
        .collect();
    let sum: f64 = h.iter().sum();
    h.iter_mut().for_each(|v| *v /= sum);
    h
}

/// Modified Bessel function I₀ by its power series (converges for all arguments used here).
fn bessel_i0(x: f64) -> f64 {
    let (mut sum, mut term, mut k) = (1.0, 1.0, 1.0);
    let y = x * x / 4.0;
    while term > 1e-17 * sum {
        term *= y / (k * k);
        sum += term;
        k += 1.0;
    }
    sum
}

/// Streaming decimator of several channels: push one sample of every channel per input
/// step; outputs appear once the kernel's right half has been seen.
#[derive(Clone, Debug)]
pub struct Decimator {
    factor: usize,
    h: Vec<f64>,
    half: usize,
    /// Last `h.len()` input frames, oldest first.
    history: VecDeque<Vec<f64>>,
    channels: usize,
    /// Input samples pushed so far.
    pushed: usize,
    /// Output samples emitted so far.
    emitted: usize,
    pub outputs: Vec<Vec<f64>>,
}

impl Decimator {
    pub fn new(channels: usize, factor: usize) -> Self {
        let h = kernel(factor);
        let half = h.len() / 2;
        Decimator {
            factor: factor.max(1),
            half,
            h,
            history: VecDeque::new(),
            channels,
            pushed: 0,
            emitted: 0,
            outputs: vec![Vec::new(); channels],
        }
    }

    /// Kernel length (input samples).
    pub fn taps(&self) -> usize {
        self.h.len()
    }

    /// Appends input sample `pushed` (all channels).
    pub fn push(&mut self, frame: &[f64]) {
        if self.history.is_empty() {
            // Constant extension before the start: the first frame fills the left half.
            for _ in 0..self.half {
                self.history.push_back(frame.to_vec());
            }
        }
        if self.history.len() == self.h.len() {
            let mut old = self.history.pop_front().unwrap_or_default();
            old.clear();
            old.extend_from_slice(frame);
            self.history.push_back(old);
        } else {
            self.history.push_back(frame.to_vec());
        }
        self.pushed += 1;
        self.emit_ready();
    }

    /// Emits outputs whose window is complete.
    fn emit_ready(&mut self) {
        // Output m is centred on input m·factor and needs inputs up to m·factor + half.
        while self.emitted * self.factor + self.half < self.pushed {
            let centre = self.emitted * self.factor; // input index
            // history holds inputs [pushed − len, pushed) with the padding counted as
            // negative indices; the window is [centre − half, centre + half].
            let first = self.pushed as isize - self.history.len() as isize;
            let lo = centre as isize - self.half as isize - first;
            for c in 0..self.channels {
                let mut s = 0.0;
                for (k, hk) in self.h.iter().enumerate() {
                    s += hk * self.history[(lo + k as isize) as usize][c];
                }
                self.outputs[c].push(s);
            }
            self.emitted += 1;
        }
    }

    /// Emits outputs until there are `outputs_wanted`, repeating the last input frame past
    /// the end, and returns the channel series.
    pub fn finish(mut self, outputs_wanted: usize) -> Vec<Vec<f64>> {
        if let Some(last) = self.history.back().cloned() {
            while self.emitted < outputs_wanted {
                self.push(&last);
            }
        }
        for o in &mut self.outputs {
            o.truncate(outputs_wanted);
        }
        self.outputs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn response(h: &[f64], f_over_fs: f64) -> f64 {
        let (mut re, mut im) = (0.0, 0.0);
        for (n, v) in h.iter().enumerate() {
            re += v * (2.0 * PI * f_over_fs * n as f64).cos();
            im += v * (2.0 * PI * f_over_fs * n as f64).sin();
        }
        (re * re + im * im).sqrt()
    }

    #[test]
    fn kernel_meets_its_pass_and_stop_band() {
        for q in [2usize, 4, 8] {
            let h = kernel(q);
            assert_eq!(h.len() % 2, 1);
            let qf = q as f64;
            for i in 0..=200 {
                let f = i as f64 / 200.0 * PASSBAND_FRACTION * 0.5 / qf;
                let g = response(&h, f);
                assert!((20.0 * g.log10()).abs() < 0.01, "q {q} pass {f}: {g}");
            }
            for i in 0..=400 {
                let f = 0.5 / qf + i as f64 / 400.0 * (0.5 - 0.5 / qf);
                let g = response(&h, f);
                assert!(20.0 * g.log10() < -59.0, "q {q} stop {f}: {g}");
            }
        }
    }

    #[test]
    fn streaming_output_is_the_centred_convolution() {
        let q = 4;
        let n_in = 1001;
        let x: Vec<f64> = (0..n_in).map(|i| (i as f64 * 0.01).sin() + 0.1).collect();
        let mut d = Decimator::new(1, q);
        for v in &x {
            d.push(&[*v]);
        }
        let want = (n_in - 1) / q + 1;
        let out = d.finish(want);
        assert_eq!(out[0].len(), want);
        let h = kernel(q);
        let half = h.len() / 2;
        for (m, y) in out[0].iter().enumerate() {
            let mut s = 0.0;
            for (k, hk) in h.iter().enumerate() {
                let i = (m * q + k) as isize - half as isize;
                s += hk * x[i.clamp(0, n_in as isize - 1) as usize];
            }
            assert!((s - y).abs() < 1e-12, "{m}");
        }
    }
}
