//! What a fixed rail sensor records during a simulated pass-by, as the wayside monitor
//! estimates it: the pass window from the first and last axle's times at the sensor, and
//! the Welch estimates of an ensemble of simulated passages over that window (the data a
//! fixed-sensor χ² check against the wayside prediction compares with; docs/model.md,
//! 'Time-domain simulator').

use super::config::TimeDomainConfig;
use super::output::TimeDomainResult;
use super::simulate::simulate;
use super::train::Train;
use crate::model::track::Track;
use crate::simulation::SimulationError;
use crate::spectra::{QualityConfig, WelchConfig, WelchEstimate, welch};

/// The evaluated interval of a fixed-sensor estimate: from `before_s` before the first axle
/// reaches the sensor until `after_s` after the last axle has passed it (s, ≥ 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassWindow {
    pub before_s: f64,
    pub after_s: f64,
}

impl PassWindow {
    /// The axles' own interval: first axle over the sensor to last axle over the sensor.
    pub const AXLES: PassWindow = PassWindow {
        before_s: 0.0,
        after_s: 0.0,
    };
}

impl TimeDomainResult {
    /// Times (s) at which the first and the last wheel are over rail point `position_m`;
    /// `None` at zero speed or without wheels.
    pub fn axle_times_s(&self, position_m: f64) -> Option<(f64, f64)> {
        if self.speed_mps <= 0.0 || self.wheels.is_empty() {
            return None;
        }
        let t = |x0: f64| (position_m - x0) / self.speed_mps;
        let first = self
            .wheels
            .iter()
            .map(|w| t(w.start_position_m))
            .fold(f64::INFINITY, f64::min);
        let last = self
            .wheels
            .iter()
            .map(|w| t(w.start_position_m))
            .fold(f64::NEG_INFINITY, f64::max);
        Some((first, last))
    }

    /// Output samples `[first, end)` of sensor `sensor` inside `window`; errors if the
    /// window does not lie inside the simulated run (extend the run with
    /// [`TimeDomainConfig::passing`]).
    pub fn pass_window_samples(
        &self,
        sensor: usize,
        window: PassWindow,
    ) -> Result<std::ops::Range<usize>, SimulationError> {
        let s = self.sensors.get(sensor).ok_or_else(|| {
            SimulationError::invalid("sensor", sensor, "an index of the run's sensors")
        })?;
        if !(window.before_s >= 0.0 && window.after_s >= 0.0)
            || !window.before_s.is_finite()
            || !window.after_s.is_finite()
        {
            return Err(SimulationError::invalid(
                "window",
                format!("{window:?}"),
                "before_s and after_s finite and ≥ 0",
            ));
        }
        let (first, last) = self.axle_times_s(s.position_m).ok_or_else(|| {
            SimulationError::invalid("speed_mps", self.speed_mps, "> 0 for a pass-by")
        })?;
        let (t0, t1) = (first - window.before_s, last + window.after_s);
        let run_s = self.samples() as f64 / self.sample_rate_hz;
        if t0 < 0.0 || t1 > run_s {
            return Err(SimulationError::invalid(
                "window",
                format!("{t0:.3} … {t1:.3} s"),
                format!(
                    "inside the simulated run 0 … {run_s:.3} s of sensor {}",
                    s.id
                ),
            ));
        }
        let a = (t0 * self.sample_rate_hz).ceil() as usize;
        let b = ((t1 * self.sample_rate_hz).floor() as usize + 1).min(self.samples());
        Ok(a..b)
    }
}

/// Welch estimates of sensor `sensor_id`'s acceleration over `window`, one per seed: each
/// seed is one passage of `train` over `track` with `base` (its `seed` replaced), run on
/// up to `threads` threads. These are the fixed-sensor estimates an ensemble check
/// compares with the wayside (pass-by) prediction band by band; `base` must cover the
/// window (e.g. from [`TimeDomainConfig::passing`]).
#[allow(clippy::too_many_arguments)]
pub fn sensor_welch_ensemble(
    track: &Track,
    train: &Train,
    base: &TimeDomainConfig,
    seeds: &[u64],
    sensor_id: &str,
    window: PassWindow,
    welch_config: &WelchConfig,
    quality: &QualityConfig,
    threads: usize,
) -> Result<Vec<WelchEstimate>, SimulationError> {
    let sensor = base
        .sensors
        .iter()
        .position(|s| s.id == sensor_id)
        .ok_or_else(|| {
            SimulationError::invalid("sensor_id", sensor_id, "one of the configured sensors")
        })?;
    let one = |seed: u64| -> Result<WelchEstimate, SimulationError> {
        let cfg = TimeDomainConfig {
            seed,
            ..base.clone()
        };
        let r = simulate(track, train, &cfg)?;
        let range = r.pass_window_samples(sensor, window)?;
        Ok(welch(
            &r.sensors[sensor].acceleration_m_s2[range],
            r.sample_rate_hz,
            welch_config,
            quality,
        )?)
    };
    let threads = threads.clamp(1, seeds.len().max(1));
    let chunk = seeds.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(chunk)
            .map(|c| s.spawn(move || c.iter().map(|&sd| one(sd)).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a simulation thread panicked"))
            .collect()
    })
}
