//! Passage specification, envelope, and FFT synthesis of the record.

use num_complex::Complex64;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rustfft::FftPlanner;
use serde::Serialize;
use std::cell::RefCell;
use std::f64::consts::PI;
use std::ops::Range;

use super::fault::Fault;
use super::spectrum::ModelSpectrum;
use super::{
    DEFAULT_DURATION_S, DEFAULT_NOISE_FLOOR_PSD, DEFAULT_QUIET_S, DEFAULT_RAMP_S,
    DEFAULT_SAMPLE_RATE_HZ, MAX_SAMPLES, SENSOR_CHANNEL, SYNTHESIS_FMAX_HZ, SYNTHESIS_FMIN_HZ,
    SimulationError,
};
use crate::predict::EngineInputs;

/// A mains-hum sinusoid `A sin(2π f t + φ)` (random phase φ) added to the whole record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MainsHum {
    /// Frequency (Hz), usually 50 or 60.
    pub frequency_hz: f64,
    /// Amplitude A (m/s², peak).
    pub amplitude_mps2: f64,
}

/// Everything that defines one synthetic passage except the model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PassageSpec {
    /// Vehicle speed (m/s); the model spectrum is predicted at this speed.
    pub speed_mps: f64,
    /// Sample rate f_s (Hz), in [100, 200 000].
    pub sample_rate_hz: f64,
    /// Passage interval: time the vehicle is over the sensor, envelope gain 1 (s), > 0.
    pub duration_s: f64,
    /// Approach and departure raised-cosine ramps, each (s), ≥ 0.
    pub ramp_s: f64,
    /// Quiet (noise and hum only) before and after the passage, each (s), ≥ 0.
    pub quiet_s: f64,
    /// White sensor noise floor, one-sided ((m/s²)²/Hz), ≥ 0 (0 = none).
    pub noise_floor_psd: f64,
    /// Optional mains hum.
    pub mains_hum: Option<MainsHum>,
    /// Seed of the random generator ([`rand::rngs::StdRng`]): the same seed and spec give
    /// the identical record (with this crate's locked `rand` version). The model part, the
    /// noise and the hum phase use separate streams derived from it, so changing the noise
    /// level keeps the vibration realisation, and a healthy and a faulty record with the
    /// same seed share their random spectral amplitudes.
    pub seed: u64,
}

impl PassageSpec {
    /// Defaults (see the module docs) at `speed_mps`.
    pub fn new(speed_mps: f64) -> PassageSpec {
        PassageSpec {
            speed_mps,
            sample_rate_hz: DEFAULT_SAMPLE_RATE_HZ,
            duration_s: DEFAULT_DURATION_S,
            ramp_s: DEFAULT_RAMP_S,
            quiet_s: DEFAULT_QUIET_S,
            noise_floor_psd: DEFAULT_NOISE_FLOOR_PSD,
            mains_hum: None,
            seed: 0,
        }
    }

    /// The envelope.
    pub fn envelope(&self) -> PassageEnvelope {
        PassageEnvelope {
            quiet_s: self.quiet_s,
            ramp_s: self.ramp_s,
            duration_s: self.duration_s,
        }
    }

    /// Samples in the record, `round(total_s · f_s)`.
    pub fn n_samples(&self) -> usize {
        (self.envelope().total_s() * self.sample_rate_hz).round() as usize
    }

    /// Checks every field; the messages name the field, the value and the allowed range.
    pub fn validate(&self) -> Result<(), SimulationError> {
        if !(self.speed_mps.is_finite() && self.speed_mps > 0.0 && self.speed_mps <= 150.0) {
            return Err(SimulationError::invalid(
                "speed_mps",
                self.speed_mps,
                "must be > 0 and ≤ 150 (m/s)",
            ));
        }
        if !(self.sample_rate_hz.is_finite() && (100.0..=200_000.0).contains(&self.sample_rate_hz))
        {
            return Err(SimulationError::invalid(
                "sample_rate_hz",
                self.sample_rate_hz,
                "must be in [100, 200000] (Hz)",
            ));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return Err(SimulationError::invalid(
                "duration_s",
                self.duration_s,
                "must be > 0 and ≤ 3600 (s)",
            ));
        }
        for (field, v) in [("ramp_s", self.ramp_s), ("quiet_s", self.quiet_s)] {
            if !(v.is_finite() && (0.0..=600.0).contains(&v)) {
                return Err(SimulationError::invalid(
                    field,
                    v,
                    "must be in [0, 600] (s)",
                ));
            }
        }
        if !(self.noise_floor_psd.is_finite() && self.noise_floor_psd >= 0.0) {
            return Err(SimulationError::invalid(
                "noise_floor_psd",
                self.noise_floor_psd,
                "must be finite and ≥ 0 ((m/s²)²/Hz)",
            ));
        }
        if let Some(h) = &self.mains_hum {
            let nyquist = self.sample_rate_hz / 2.0;
            if !(h.frequency_hz.is_finite() && h.frequency_hz > 0.0 && h.frequency_hz < nyquist) {
                return Err(SimulationError::invalid(
                    "hum_frequency_hz",
                    h.frequency_hz,
                    format!("must be > 0 and < f_s/2 = {nyquist} (Hz)"),
                ));
            }
            if !(h.amplitude_mps2.is_finite() && h.amplitude_mps2 >= 0.0) {
                return Err(SimulationError::invalid(
                    "hum_amplitude_mps2",
                    h.amplitude_mps2,
                    "must be finite and ≥ 0 (m/s²)",
                ));
            }
        }
        let n = self.envelope().total_s() * self.sample_rate_hz;
        if n > MAX_SAMPLES as f64 {
            return Err(SimulationError::invalid(
                "duration_s",
                self.duration_s,
                format!(
                    "the record (passage + 2 × (ramp + quiet) = {:.1} s at {} Hz) would hold {n:.0} samples, more than {MAX_SAMPLES}",
                    self.envelope().total_s(),
                    self.sample_rate_hz
                ),
            ));
        }
        if self.duration_s * self.sample_rate_hz < 2.0 {
            return Err(SimulationError::invalid(
                "duration_s",
                self.duration_s,
                "the passage interval must hold at least 2 samples",
            ));
        }
        Ok(())
    }
}

/// Amplitude envelope of a passage: `quiet_s` of 0, a raised-cosine ramp 0 → 1 over
/// `ramp_s`, the passage interval of `duration_s` at 1, the mirror image.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PassageEnvelope {
    /// Quiet time before and after (s).
    pub quiet_s: f64,
    /// Ramp time, each side (s).
    pub ramp_s: f64,
    /// Passage interval (plateau) duration (s).
    pub duration_s: f64,
}

impl PassageEnvelope {
    /// Record duration `duration_s + 2 (ramp_s + quiet_s)` (s).
    pub fn total_s(&self) -> f64 {
        self.duration_s + 2.0 * (self.ramp_s + self.quiet_s)
    }

    /// The passage interval (gain exactly 1).
    pub fn interval(&self) -> PassageInterval {
        let start_s = self.quiet_s + self.ramp_s;
        PassageInterval {
            start_s,
            end_s: start_s + self.duration_s,
        }
    }

    /// Amplitude gain at time `t_s` from the record start.
    pub fn gain(&self, t_s: f64) -> f64 {
        let PassageInterval { start_s, end_s } = self.interval();
        let ramp = |x: f64| 0.5 * (1.0 - (PI * x).cos());
        if t_s >= start_s && t_s <= end_s {
            1.0
        } else if t_s < start_s && t_s > self.quiet_s {
            ramp((t_s - self.quiet_s) / self.ramp_s)
        } else if t_s > end_s && t_s < end_s + self.ramp_s {
            ramp((end_s + self.ramp_s - t_s) / self.ramp_s)
        } else {
            0.0
        }
    }
}

/// The interval of a record that is compared with the prediction (s from the record start).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PassageInterval {
    /// Start (s).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
}

impl PassageInterval {
    /// Duration (s).
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }

    /// Sample indices `n` with `start_s ≤ n/f_s < end_s`, clipped to `0..len`.
    pub fn sample_range(&self, sample_rate_hz: f64, len: usize) -> Range<usize> {
        // 1e-6 samples of slack so that interval ends computed as k/f_s (or with a sample
        // rate inferred from rounded time stamps) select sample k.
        let a = (self.start_s * sample_rate_hz - 1e-6).ceil().max(0.0) as usize;
        let b = (self.end_s * sample_rate_hz - 1e-6).ceil().max(0.0) as usize;
        a.min(len)..b.min(len).max(a.min(len))
    }
}

/// A synthetic record and how it was made.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SyntheticRecord {
    /// Acceleration samples (m/s²), `samples[n]` at `t = n/f_s`.
    #[serde(skip)]
    pub samples: Vec<f64>,
    /// The spec it was made from.
    pub spec: PassageSpec,
    /// Passage interval to analyse.
    pub passage: PassageInterval,
    /// Fault applied (`Fault::Healthy` for [`synthesize_passage`] called directly).
    pub fault: Fault,
    /// Target PSD of the model part (fault and sensor mount included, noise excluded).
    #[serde(skip)]
    pub target: ModelSpectrum,
}

impl SyntheticRecord {
    /// The record as input to [`super::compare_passage`].
    pub fn as_record(&self) -> super::PassageRecord<'_> {
        super::PassageRecord {
            samples: &self.samples,
            sample_rate_hz: self.spec.sample_rate_hz,
            passage: self.passage,
            speed_mps: self.spec.speed_mps,
        }
    }
}

/// A zero-mean stationary Gaussian sequence of `n_samples` at `sample_rate_hz` with
/// one-sided PSD `psd_at(f)` (unit²/Hz; called once per bin, in increasing frequency), by
/// FFT synthesis on `N` = next power of two ≥
/// `n_samples` (the first `n_samples` of the periodic sequence are returned; any window
/// of a stationary sequence is stationary). For `0 < k < N/2`:
/// `X_k = √(S(kf_s/N) f_s N/4) (a_k + i b_k)`, `a_k, b_k ~ N(0, 1)` drawn in this order,
/// `X_{N−k} = X̄_k`, `X_0 = X_{N/2} = 0`, `x[n] = (1/N) Σ_k X_k e^{2πikn/N}`; then
/// `Var x = Σ_k S(f_k) Δf` and the periodogram's expectation is `S(f_k)`.
pub fn synthesize_gaussian<R: Rng + ?Sized>(
    mut psd_at: impl FnMut(f64) -> f64,
    sample_rate_hz: f64,
    n_samples: usize,
    rng: &mut R,
) -> Vec<f64> {
    let n = n_samples.max(2).next_power_of_two();
    let nf = n as f64;
    let mut buf = vec![Complex64::new(0.0, 0.0); n];
    for k in 1..n / 2 {
        let s = psd_at(k as f64 * sample_rate_hz / nf);
        let sigma = if s.is_finite() && s > 0.0 {
            (s * sample_rate_hz * nf / 4.0).sqrt()
        } else {
            0.0
        };
        let a: f64 = rng.sample(StandardNormal);
        let b: f64 = rng.sample(StandardNormal);
        buf[k] = Complex64::new(sigma * a, sigma * b);
        buf[n - k] = buf[k].conj();
    }
    thread_local! {
        static PLANNER: RefCell<FftPlanner<f64>> = RefCell::new(FftPlanner::new());
    }
    PLANNER
        .with(|p| p.borrow_mut().plan_fft_inverse(n))
        .process(&mut buf);
    buf.truncate(n_samples);
    buf.into_iter().map(|z| z.re / nf).collect()
}

/// Synthesises a passage whose model part has the PSD `model` (already including any
/// fault and sensor mount), per `spec`. The grid of `model` should reach `f_s/2`; the
/// record has no model content outside it.
pub fn synthesize_passage(
    model: &ModelSpectrum,
    spec: &PassageSpec,
) -> Result<SyntheticRecord, SimulationError> {
    spec.validate()?;
    let fs = spec.sample_rate_hz;
    let n = spec.n_samples();
    let env = spec.envelope();
    let mut master = StdRng::seed_from_u64(spec.seed);
    let mut signal_rng = StdRng::seed_from_u64(master.random());
    let mut noise_rng = StdRng::seed_from_u64(master.random());
    let mut hum_rng = StdRng::seed_from_u64(master.random());
    let mut x = synthesize_gaussian(model.psd_cursor(), fs, n, &mut signal_rng);
    let noise_sigma = (spec.noise_floor_psd * fs / 2.0).sqrt();
    let hum = spec
        .mains_hum
        .map(|h| (h, hum_rng.random::<f64>() * 2.0 * PI));
    for (i, v) in x.iter_mut().enumerate() {
        let t = i as f64 / fs;
        *v *= env.gain(t);
        if noise_sigma > 0.0 {
            let e: f64 = noise_rng.sample(StandardNormal);
            *v += noise_sigma * e;
        }
        if let Some((h, phase)) = hum {
            *v += h.amplitude_mps2 * (2.0 * PI * h.frequency_hz * t + phase).sin();
        }
    }
    Ok(SyntheticRecord {
        samples: x,
        spec: spec.clone(),
        passage: env.interval(),
        fault: Fault::Healthy,
        target: model.clone(),
    })
}

/// Applies `fault` to `healthy`, predicts the sensor channel ([`SENSOR_CHANNEL`]) of the
/// faulty system at `spec.speed_mps` on the [`fine_grids`](super::fine_grids) from
/// [`SYNTHESIS_FMIN_HZ`] to `min(f_s/2, SYNTHESIS_FMAX_HZ)`, applies the sensor mount if
/// any, and synthesises the passage.
pub fn synthesize(
    healthy: &EngineInputs,
    fault: &Fault,
    spec: &PassageSpec,
) -> Result<SyntheticRecord, SimulationError> {
    spec.validate()?;
    let faulted = fault.apply(healthy)?;
    let mut model = ModelSpectrum::predict_fine(
        &faulted.inputs,
        SENSOR_CHANNEL,
        spec.speed_mps,
        SYNTHESIS_FMIN_HZ,
        (spec.sample_rate_hz / 2.0).min(SYNTHESIS_FMAX_HZ),
        f64::INFINITY,
    )?;
    if let Some(m) = faulted.sensor_mount {
        model = model.with_power_gain(|f| m.power_gain(f));
    }
    let mut record = synthesize_passage(&model, spec)?;
    record.fault = *fault;
    Ok(record)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_is_continuous_and_exposes_its_interval() {
        let env = PassageEnvelope {
            quiet_s: 1.0,
            ramp_s: 2.0,
            duration_s: 5.0,
        };
        assert_eq!(env.total_s(), 11.0);
        assert_eq!(
            env.interval(),
            PassageInterval {
                start_s: 3.0,
                end_s: 8.0
            }
        );
        for (t, g) in [
            (0.5, 0.0),
            (1.0, 0.0),
            (2.0, 0.5),
            (3.0, 1.0),
            (8.0, 1.0),
            (9.0, 0.5),
            (10.0, 0.0),
            (10.5, 0.0),
        ] {
            assert!((env.gain(t) - g).abs() < 1e-12, "t = {t}: {}", env.gain(t));
        }
        // Zero ramps: a rectangular window.
        let flat = PassageEnvelope {
            quiet_s: 0.0,
            ramp_s: 0.0,
            duration_s: 4.0,
        };
        assert!((0..=40).all(|i| flat.gain(i as f64 * 0.1) == 1.0));
        let r = env.interval().sample_range(100.0, 1100);
        assert_eq!(r, 300..800);
        assert_eq!(env.interval().sample_range(100.0, 500), 300..500);
    }

    #[test]
    fn white_synthesis_has_the_requested_variance() {
        // White one-sided PSD S over (0, f_s/2) ⇒ variance ≈ S f_s/2 (minus the two empty
        // bins, 2/N relative). 2^16 samples: the sample variance of a Gaussian sequence has
        // relative sd √(2/n) = 0.55 %, so 3 % is > 5 sd.
        let mut rng = StdRng::seed_from_u64(3);
        let x = synthesize_gaussian(|_| 2e-3, 1000.0, 1 << 16, &mut rng);
        let var = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
        assert!((var / 1.0 - 1.0).abs() < 0.03, "{var}");
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        assert!(mean.abs() < 1e-12, "no DC: {mean}");
    }

    #[test]
    fn spec_validation_names_the_field() {
        let ok = PassageSpec::new(20.0);
        assert!(ok.validate().is_ok());
        for (spec, field) in [
            (
                PassageSpec {
                    sample_rate_hz: 0.0,
                    ..ok.clone()
                },
                "sample_rate_hz",
            ),
            (
                PassageSpec {
                    duration_s: -1.0,
                    ..ok.clone()
                },
                "duration_s",
            ),
            (
                PassageSpec {
                    speed_mps: f64::NAN,
                    ..ok.clone()
                },
                "speed_mps",
            ),
            (
                PassageSpec {
                    noise_floor_psd: -1.0,
                    ..ok.clone()
                },
                "noise_floor_psd",
            ),
            (
                PassageSpec {
                    duration_s: 3000.0,
                    sample_rate_hz: 200_000.0,
                    ..ok.clone()
                },
                "duration_s",
            ),
            (
                PassageSpec {
                    mains_hum: Some(MainsHum {
                        frequency_hz: 5000.0,
                        amplitude_mps2: 1.0,
                    }),
                    ..ok.clone()
                },
                "hum_frequency_hz",
            ),
        ] {
            match spec.validate() {
                Err(SimulationError::Invalid { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
