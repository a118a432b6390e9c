//! The monitor's fixed wayside sensors: their receptance tables (prepared once per track
//! state and sensor), the pass-by prediction of one passage, and the interval the measured
//! estimate is cut from (docs/model.md, "Monitoring fixed sensors").
//!
//! Interval rule: `TrainPassage.passage_start` is the first axle over the *first* sensor in
//! the direction of travel (the smallest chainage of the configured wayside sensors for
//! `DIRECTION_UP` or unknown, the largest for `DIRECTION_DOWN`). The first axle reaches
//! sensor `s` `|c_s − c_first| / v` later, and the sensor's estimate covers the prediction's
//! own interval around that time (wheel 1 `lead_m` before the sensor to the last wheel
//! `trail_m` past it), so measured and predicted are the same statistic.

use super::compare::{ComparisonConfig, PredictedBand};
use super::config::WaysideSetup;
use crate::model::track::Track;
use crate::msgs::TrainPassage;
use crate::predict::wayside::{self, PreparedSensor, PreparedTrain, WaysideError, WaysideSettings};
use crate::predict::{EngineInputs, FrequencyGrid};
use crate::spectra::SpectraConfig;

/// The pass-by prediction of one sensor for one passage.
#[derive(Clone, Debug)]
pub(super) struct WaysidePending {
    /// The sensor's evaluated interval (stamps, ns since the epoch).
    pub t0_ns: i64,
    pub t1_ns: i64,
    /// Sample rate the prediction was made for (Hz).
    pub sample_rate_hz: f64,
    /// Predicted band statistics in the monitor's layout.
    pub bands: Vec<PredictedBand>,
}

/// A sensor's receptance table, kept with the track it was built for (a failed
/// preparation is kept too: every passage on that track would fail the same way).
pub(super) type Prepared = (Track, Result<PreparedSensor, WaysideError>);

/// Builds the receptance table of `setup` on `grid` for `track`.
pub(super) fn prepare(
    track: &Track,
    setup: &WaysideSetup,
    grid: &FrequencyGrid,
    table: &wayside::SensorSettings,
) -> Prepared {
    (
        track.clone(),
        PreparedSensor::new(track, &setup.sensor, grid, table),
    )
}

/// The pass-by settings of `setup` at `sample_rate_hz`: Welch, bands, confidence and noise
/// floor are the monitor's, so the prediction is the expectation of the estimate it judges.
pub(super) fn settings(
    setup: &WaysideSetup,
    sample_rate_hz: f64,
    spectra: &SpectraConfig,
    cmp: &ComparisonConfig,
) -> WaysideSettings {
    let dev = &spectra.deviation;
    WaysideSettings {
        sample_rate_hz,
        welch: spectra.welch.clone(),
        interval: setup.interval,
        band_kind: spectra.band_kind,
        band_range_hz: (
            dev.min_freq_hz.max(cmp.model_fmin_hz),
            (sample_rate_hz / 2.0).min(cmp.model_fmax_hz),
        ),
        confidence: dev.confidence,
        noise_floor_psd: cmp.noise_floor_psd,
        time_samples_per_span: setup.time_samples_per_span,
        parametric: setup.parametric,
    }
}

/// Chainage of the first sensor the train reaches (m): the smallest of `chainages` unless
/// the passage runs down the line.
pub(super) fn first_chainage_m(chainages: impl Iterator<Item = f64>, direction: u8) -> f64 {
    let (lo, hi) = chainages.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
        (lo.min(c), hi.max(c))
    });
    if direction == TrainPassage::DIRECTION_DOWN {
        hi
    } else {
        lo
    }
}

/// Everything one prediction needs.
pub(super) struct Request<'a> {
    /// The passage's train on the current track (its wheel loads set for the passage).
    pub train: &'a PreparedTrain,
    pub sensor: &'a PreparedSensor,
    pub setup: &'a WaysideSetup,
    pub inputs: &'a EngineInputs,
    pub passage: &'a TrainPassage,
    pub first_chainage_m: f64,
    pub sample_rate_hz: f64,
    /// Longest accepted offset of the sensor's interval from the passage start (s).
    pub max_offset_s: f64,
}

/// The pass-by prediction of one sensor for one passage and its interval; `None` when the
/// prediction fails (too short an interval for one Welch segment, grid mismatch) or the
/// interval would lie absurdly far from the passage (tiny speed, far-apart chainages).
pub(super) fn predict(
    r: &Request,
    spectra: &SpectraConfig,
    cmp: &ComparisonConfig,
) -> Option<WaysidePending> {
    let v = r.passage.speed_mps;
    let s = settings(r.setup, r.sample_rate_hz, spectra, cmp);
    let pred = wayside::predict_train(r.train, r.sensor, r.inputs, v, &s).ok()?;
    let delay_s = (r.setup.sensor.chainage_m - r.first_chainage_m).abs() / v;
    let (a, b) = (
        delay_s + pred.interval.start_s,
        delay_s + pred.interval.end_s,
    );
    if !(a.is_finite() && b.is_finite() && a.abs() <= r.max_offset_s && b.abs() <= r.max_offset_s) {
        return None;
    }
    let start = r.passage.passage_start.to_nanos();
    let bands = pred
        .bands
        .iter()
        .map(|b| PredictedBand {
            center_hz: b.center_hz,
            mean_square: (b.covered && b.mean_square.is_finite() && b.mean_square > 0.0)
                .then_some(b.mean_square),
            noise_mean_square: b.noise_mean_square,
            edof: b.edof,
        })
        .collect();
    Some(WaysidePending {
        // |offsets| ≤ max_offset_s (≤ 3.15e8 s) and the start is within the stamp limits:
        // no overflow.
        t0_ns: start.saturating_add((a * 1e9).round() as i64),
        t1_ns: start.saturating_add((b * 1e9).round() as i64),
        sample_rate_hz: r.sample_rate_hz,
        bands,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first sensor a train reaches: the smallest chainage going up the line (or in an
    /// unknown direction), the largest going down.
    #[test]
    fn first_sensor_follows_the_direction_of_travel() {
        let c = [1234.9, 1234.5, 1300.0];
        assert_eq!(
            first_chainage_m(c.into_iter(), TrainPassage::DIRECTION_UP),
            1234.5
        );
        assert_eq!(
            first_chainage_m(c.into_iter(), TrainPassage::DIRECTION_UNKNOWN),
            1234.5
        );
        assert_eq!(
            first_chainage_m(c.into_iter(), TrainPassage::DIRECTION_DOWN),
            1300.0
        );
    }
}
