//! Settings of a time-domain run.

use super::contact::{ContactLaw, HertzSpec};
use super::pad_fit::PadFitConfig;
use super::train::Train;
use crate::model::irregularity::Irregularity;

/// A rail accelerometer bolted at a fixed rail point.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorPoint {
    pub id: String,
    /// Position along the track (m); supports at multiples of the spacing.
    pub position_m: f64,
}

/// Finite-rail options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RailOptions {
    /// Hermite elements per span; `None`: the smallest n ≥ 4 giving ≥ 8 elements per
    /// bending wavelength at `max_freq_hz`.
    pub elements_per_span: Option<usize>,
    /// Clear, undamped rail kept between any wheel or sensor and a damping zone (m).
    pub margin_m: f64,
    /// Length of the graded damping zone at each rail end (m).
    pub damping_zone_m: f64,
    /// Dashpot to ground per rail length at the rail ends (N·s/m²); `None`:
    /// [`default_zone_damping`].
    pub zone_damping_n_s_per_m2: Option<f64>,
    /// Frequency at which a rail loss factor η_r > 0 is matched by stiffness-proportional
    /// damping (Hz).
    pub rail_loss_reference_hz: f64,
}

impl Default for RailOptions {
    fn default() -> Self {
        RailOptions {
            elements_per_span: None,
            margin_m: 8.0,
            damping_zone_m: 8.0,
            zone_damping_n_s_per_m2: None,
            rail_loss_reference_hz: 500.0,
        }
    }
}

/// Default end-zone dashpot per rail length: 2·m·ω₀ with ω₀ = 2π·250 Hz (m = rail mass
/// per length incl. generator), i.e. a wave at 250 Hz deep in the zone is critically
/// damped; the quadratic grading keeps the impedance step at the zone entrance small.
pub fn default_zone_damping(mass_per_length_kg_per_m: f64) -> f64 {
    2.0 * mass_per_length_kg_per_m * 2.0 * std::f64::consts::PI * 250.0
}

/// A harmonic force F·sin(2πft) pushing one wheel down, on top of its static load: with
/// the train at rest (speed 0, smooth rail) the frozen-wheel receptance check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelForce {
    /// Wheel index in the train (car-major, 4 per car).
    pub wheel: usize,
    pub amplitude_n: f64,
    pub freq_hz: f64,
}

/// A time-domain run: a train at constant speed over a finite rail, from static
/// equilibrium at t = 0 for `duration_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeDomainConfig {
    pub speed_mps: f64,
    /// Position of the leading wheel at t = 0 (m).
    pub lead_wheel_start_m: f64,
    pub duration_s: f64,
    /// Output sample rate of every recorded series (Hz).
    pub sample_rate_hz: f64,
    /// Highest frequency of interest (Hz): the step is ≤ 1/(20 f_max) and the irregularity
    /// realisation reaches it (unless `irregularity_max_freq_hz` says otherwise).
    pub max_freq_hz: f64,
    /// Integration steps per output sample; `None`: ⌈20 f_max / f_s⌉.
    pub substeps: Option<usize>,
    pub sensors: Vec<SensorPoint>,
    /// Seed of the irregularity realisation.
    pub seed: u64,
    /// Irregularity spectrum; `None`: a perfectly smooth rail.
    pub irregularity: Option<Irregularity>,
    /// Highest temporal frequency in the irregularity realisation (Hz): shortest wavelength
    /// v/f. `None`: `max_freq_hz`.
    pub irregularity_max_freq_hz: Option<f64>,
    pub contact_law: ContactLaw,
    pub hertz: HertzSpec,
    pub pad_fit: PadFitConfig,
    pub rail: RailOptions,
    /// Optional external harmonic wheel force (checks); `None` in service runs.
    pub wheel_force: Option<WheelForce>,
}

impl TimeDomainConfig {
    /// A run at `speed_mps` with Hertz coefficient `hertz`, no sensors, a smooth rail,
    /// 5120 Hz output, 1000 Hz of interest, 1 s from x = 0.
    pub fn new(speed_mps: f64, hertz: HertzSpec) -> Self {
        TimeDomainConfig {
            speed_mps,
            lead_wheel_start_m: 0.0,
            duration_s: 1.0,
            sample_rate_hz: 5120.0,
            max_freq_hz: 1000.0,
            substeps: None,
            sensors: Vec::new(),
            seed: 0,
            irregularity: None,
            irregularity_max_freq_hz: None,
            contact_law: ContactLaw::Hertz,
            hertz,
            pad_fit: PadFitConfig::default(),
            rail: RailOptions::default(),
            wheel_force: None,
        }
    }

    /// Sets start and duration so that the train passes all sensors: the leading wheel
    /// starts `before_m` ahead of (i.e. before reaching) the first sensor and the run ends
    /// when the last wheel is `after_m` past the last sensor.
    pub fn passing(mut self, train: &Train, before_m: f64, after_m: f64) -> Self {
        let lo = self
            .sensors
            .iter()
            .map(|s| s.position_m)
            .fold(f64::INFINITY, f64::min);
        let hi = self
            .sensors
            .iter()
            .map(|s| s.position_m)
            .fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 0.0) };
        let tail = train.wheel_lags_m().into_iter().fold(0.0, f64::max);
        self.lead_wheel_start_m = lo - before_m;
        self.duration_s = (hi + after_m + tail - self.lead_wheel_start_m) / self.speed_mps;
        self
    }

    /// Integration steps per output sample.
    pub fn substeps(&self) -> usize {
        self.substeps.unwrap_or_else(|| {
            ((20.0 * self.max_freq_hz / self.sample_rate_hz).ceil() as usize).max(1)
        })
    }

    /// Integration step (s).
    pub fn dt_s(&self) -> f64 {
        1.0 / (self.sample_rate_hz * self.substeps() as f64)
    }
}
