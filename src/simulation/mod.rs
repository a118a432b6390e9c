//! Synthetic wayside passages, the measured-vs-predicted comparison pipeline, and the
//! independent time-domain vehicle–track simulator ([`time_domain`]).
//!
//! Pure computation: no I/O. Three pieces:
//!
//! 1. **Synthesis** ([`synthesize`], [`synthesize_passage`], [`synthesize_gaussian`]):
//!    a Gaussian random acceleration record (m/s²) whose PSD is the engine's predicted
//!    rail acceleration PSD at the sensor (`"rail_sensor_accel"`), shaped by a passage
//!    envelope, plus a white sensor noise floor and optional mains hum.
//! 2. **Fault presets** ([`FaultPreset`], [`Fault`]): change the physics model
//!    ([`EngineInputs`](crate::predict::EngineInputs)) — pad stiffness, generator,
//!    irregularity grade — or the sensor (a loose mount's resonance) before synthesising.
//! 3. **Comparison** ([`compare_passage`], [`compare_with_model`]): Welch band spectrum of
//!    the record over the passage interval only, predicted band mean squares (model +
//!    noise floor), and the deviation report of [`crate::spectra::deviation`].
//!
//! # What a synthetic record is — and is not
//!
//! The record is **synthesised from the model spectrum**, not simulated in the time
//! domain. On the FFT grid of the record (`N` = next power of two ≥ record length,
//! `Δf = f_s/N`) every bin `0 < k < N/2` gets a complex Gaussian amplitude (Rayleigh
//! magnitude, uniform phase) with `E|X_k|² = S(f_k) f_s N / 2`, where `S` is the predicted
//! one-sided PSD interpolated log–log from a fine prediction grid ([`ModelSpectrum`]); the
//! inverse FFT gives a stationary Gaussian process with exactly that PSD (DC and Nyquist
//! bins are zero). Consequently the record contains nothing the frequency-domain model does
//! not (docs/model.md, "The fixed-vehicle, moving-irregularity model"): no sleeper-passing lines `v/l` and harmonics (parametric
//! excitation), no moving-load/Doppler effects, no contact non-linearity or loss of
//! contact, no wheel-by-wheel pass-by transient, no wheel flats or rail defects. Content
//! below [`SYNTHESIS_FMIN_HZ`] is omitted (AC-coupled accelerometers; the predicted rail
//! acceleration there is negligible), and so is content above [`SYNTHESIS_FMAX_HZ`].
//! The prediction grid ([`fine_grids`]: 0.1 % log steps up to 100 Hz, 0.1 Hz linear steps
//! above) resolves the model's fine inter-wheel interference ripple, whose period is the
//! inverse of the time lag between wheels (≈ 1.5 Hz between wheels 1 and 4 at 22.2 m/s;
//! ≥ 8 grid points per period down to 12 m/s). The engine costs ≈ 15 µs per frequency, so
//! the ≈ 30 000-point grid up to 2560 Hz takes ≈ 0.45 s.
//!
//! # The passage envelope and the passage interval
//!
//! A trackside accelerometer at a fixed position sees a non-stationary pass-by: quiet
//! (noise only), the train approaching, the vehicles over the sensor, the train leaving,
//! quiet. The model's output is the stationary response under the vehicle, so the
//! comparison must use only the interval when the vehicle is over the sensor
//! (docs/model.md, "The fixed-vehicle, moving-irregularity model" item 4). [`PassageEnvelope`] makes that explicit: amplitude gain 0 for
//! `quiet_s`, a raised-cosine ramp 0 → 1 over `ramp_s`, a plateau of 1 for `duration_s` —
//! the **passage interval** [`PassageInterval`] — then the mirror image. The model part of
//! the record is `gain(t) · s(t)`; the noise floor and the hum are present throughout (they
//! are the sensor's and the cabling's, not the train's). [`compare_passage`] estimates the
//! Welch PSD over the passage interval only; analysing the ramps as well would bias every
//! band low.
//!
//! # Defaults a wayside engineer can reason about
//!
//! * Sample rate 5120 Hz ([`DEFAULT_SAMPLE_RATE_HZ`], a standard DAQ rate = 2.56 × 2 kHz):
//!   the usable band `0.8 · f_s/2 = 2048 Hz` covers the model's trusted band (the
//!   parameter file's `analysis.fmax_hz`, 1200 Hz for the paper set, holding peak B at
//!   ≈ 780–860 Hz) with room to spare. With the default Welch segment of 4096 samples
//!   `Δf = 1.25 Hz`, so one-third-octave bands are resolved (≥ 2 full bins) from 16 Hz up;
//!   at 12.8 kHz the same segment gives `Δf = 3.1 Hz` and bands only from 31.5 Hz (use
//!   `monitoring.welch.segment_len = 16384` there).
//! * Passage interval 20 s ([`DEFAULT_DURATION_S`]): 49 Welch segments, bin EDOF ≈ 93, so
//!   the chi-square part of the bounds is below ±1.5 dB from the 16 Hz band up and the
//!   3 dB model margin dominates. A real metro train is shorter (6 B-type cars ≈ 118 m →
//!   5.3 s at 80 km/h); shorten `duration_s` to the real train to see realistic bounds.
//! * Ramps 2 s, quiet 1 s before and after ([`DEFAULT_RAMP_S`], [`DEFAULT_QUIET_S`]).
//! * Noise floor 1e-6 (m/s²)²/Hz ([`DEFAULT_NOISE_FLOOR_PSD`], 1 mm/s²/√Hz ≈ 100 µg/√Hz,
//!   typical of a high-range IEPE rail accelerometer): below the predicted rail PSD above
//!   ≈ 5 Hz at 12–22 m/s.
//!
//! # How the noise floor enters the prediction
//!
//! The sensor noise is additive and independent of the vibration, so the expected
//! measured band mean square is `P_model + N_0 · (f_2 − f_1)`. The comparison therefore
//! adds the configured noise floor `N_0` ([`ComparisonConfig::noise_floor_psd`](crate::monitor::ComparisonConfig::noise_floor_psd)) to every
//! predicted band, and additionally **does not test** bands where the noise would be more
//! than [`ComparisonConfig::max_noise_fraction`](crate::monitor::ComparisonConfig::max_noise_fraction) (default ½, i.e. noise ≥ model) of the
//! predicted band: there a track fault would be masked by the sensor, and an inaccurate
//! noise-floor setting would itself raise flags. Such bands are passed to the deviation
//! rule without a prediction (reported `excluded`, reason `no_prediction`) and marked
//! `noise_dominated` in [`BandComparison`](crate::monitor::BandComparison). Mains hum is *not* part of the prediction: a
//! hum strong enough to matter is a measurement problem the check should expose.
//!
//! # Example
//!
//! ```no_run
//! use symtrack::simulation::*;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let loaded = symtrack::config::load(std::path::Path::new("config/paper.yaml"), &[])?;
//! let healthy = loaded.build(None);
//! let spec = PassageSpec { seed: 7, ..PassageSpec::new(healthy.speed_mps) };
//! let record = synthesize(&healthy, &FaultPreset::PadSoftening.fault(None), &spec)?;
//! let cfg = CheckConfig { comparison: loaded.comparison_config(), ..Default::default() };
//! let cmp = compare_passage(&healthy, &loaded.params.monitoring, &record.as_record(), &cfg)?;
//! println!("{:?}: {} of {} bands flagged", cmp.report.severity, cmp.report.n_flagged, cmp.report.n_tested);
//! # Ok(()) }
//! ```

mod compare;
pub mod demo;
mod error;
mod fault;
mod passage;
mod spectrum;
pub mod time_domain;

pub use error::SimulationError;

pub use compare::{CheckConfig, Comparison, PassageRecord, compare_passage, compare_with_model};
pub use fault::{Fault, FaultPreset, FaultedModel, PAPER_GENERATOR, SensorMount};
pub use passage::{
    MainsHum, PassageEnvelope, PassageInterval, PassageSpec, SyntheticRecord, synthesize,
    synthesize_gaussian, synthesize_passage,
};
pub use spectrum::{ModelSpectrum, fine_grids, log_grid_points};

/// The engine output synthesised and compared: rail acceleration at the sensor position.
pub const SENSOR_CHANNEL: &str = "rail_sensor_accel";
/// Default sample rate (Hz).
pub const DEFAULT_SAMPLE_RATE_HZ: f64 = 5120.0;
/// Default passage interval (plateau) duration (s).
pub const DEFAULT_DURATION_S: f64 = 20.0;
/// Default approach and departure ramp duration (s), each.
pub const DEFAULT_RAMP_S: f64 = 2.0;
/// Default quiet (noise-only) time before and after the passage (s), each.
pub const DEFAULT_QUIET_S: f64 = 1.0;
/// Default white sensor noise floor, one-sided ((m/s²)²/Hz): the monitor's.
pub use crate::monitor::DEFAULT_NOISE_FLOOR_PSD;
/// Lowest frequency synthesised (Hz); the record has no content below it except noise.
pub const SYNTHESIS_FMIN_HZ: f64 = 0.5;
/// Highest frequency synthesised from the model (Hz): above, the Euler–Bernoulli rail model
/// is meaningless and the record holds noise (and hum) only.
pub const SYNTHESIS_FMAX_HZ: f64 = 10_000.0;
/// Relative step of the log part of the prediction grids ([`fine_grids`]).
pub const GRID_REL_STEP: f64 = 1e-3;
/// Step of the linear part of the prediction grids (Hz), used above
/// `GRID_LINEAR_STEP_HZ / GRID_REL_STEP` = 100 Hz ([`fine_grids`]).
pub const GRID_LINEAR_STEP_HZ: f64 = 0.1;
/// Largest record synthesised (samples): 2²⁴ ≈ 16.8 M (e.g. 655 s at 25.6 kHz); the FFT
/// buffer then takes 256 MB.
pub const MAX_SAMPLES: usize = 1 << 24;
