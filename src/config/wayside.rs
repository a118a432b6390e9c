//! The `wayside:` section of the parameter file: fixed rail sensors by id (position along the
//! line and within the span, sample rate, evaluated interval) and the numerical settings of
//! the pass-by prediction (docs/model.md, "Fixed wayside sensor"). Per-sensor settings are a
//! map keyed by sensor id, as ROS 2 parameters require.

use super::ConfigError;
use crate::predict::wayside::{PassageInterval, SensorSettings, WaysideSensor, WaysideSettings};
use crate::simulation::time_domain::SensorPoint;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One fixed rail sensor (`wayside.sensors.<id>`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaysideSensorConfig {
    /// Chainage of the sensor (m).
    pub chainage_m: f64,
    /// Position within the span as a fraction of the support spacing, [0, 1):
    /// 0 = over a rail seat, 0.5 = mid-span.
    pub span_fraction: f64,
    /// Sample rate of the sensor (Hz, default 12800).
    #[serde(default = "default_rate")]
    pub sample_rate_hz: f64,
    /// The evaluated interval opens with wheel 1 this far before the sensor (m, default 4).
    #[serde(default = "default_margin")]
    pub lead_m: f64,
    /// … and closes with the last wheel this far past it (m, default 4).
    #[serde(default = "default_margin")]
    pub trail_m: f64,
    /// Which prediction the monitor (node, replay) judges this sensor with: `wayside`
    /// (default: the pass-by prediction of a fixed rail sensor) or `vehicle` (the
    /// vehicle-frame response `node.pipeline.output`, for data recorded on board or drawn
    /// from the vehicle-frame spectrum).
    #[serde(default)]
    pub frame: SensorFrame,
}

/// The frame a sensor's prediction is made in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorFrame {
    /// Fixed on the rail: the train rolls past (pass-by prediction).
    #[default]
    Wayside,
    /// Moving with the vehicle (vehicle-frame prediction).
    Vehicle,
}

fn default_rate() -> f64 {
    12_800.0
}

fn default_margin() -> f64 {
    4.0
}

/// `wayside:` — sensors and numerical settings; every field has a default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WaysideConfig {
    /// Fixed rail sensors by id (default: none).
    pub sensors: BTreeMap<String, WaysideSensorConfig>,
    /// Cut the influence line where |H| has decayed this much (dB, default 60).
    pub truncation_db: f64,
    /// Receptance table points per span (default 16).
    pub points_per_span: usize,
    /// Evolutionary-PSD time samples per span passed (default 4; divides points_per_span).
    pub time_samples_per_span: usize,
    /// Longest influence line, in spans each side (default 120).
    pub max_spans: usize,
    /// Include the sleeper-passing lines (default true).
    pub parametric: bool,
}

impl Default for WaysideConfig {
    fn default() -> Self {
        let s = SensorSettings::default();
        WaysideConfig {
            sensors: BTreeMap::new(),
            truncation_db: s.truncation_db,
            points_per_span: s.points_per_span,
            time_samples_per_span: 4,
            max_spans: s.max_spans,
            parametric: true,
        }
    }
}

fn invalid(path: String, value: impl std::fmt::Display, allowed: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        path,
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

impl WaysideConfig {
    /// Checks every key; the first problem names it (`wayside.sensors.<id>.<key>`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let s = self.sensor_settings();
        s.validate().map_err(|e| rename(e, "wayside"))?;
        if !(1..=64).contains(&self.time_samples_per_span)
            || !self
                .points_per_span
                .is_multiple_of(self.time_samples_per_span)
        {
            return Err(invalid(
                "wayside.time_samples_per_span".into(),
                self.time_samples_per_span,
                format!(
                    "must be in 1..=64 and divide wayside.points_per_span = {}",
                    self.points_per_span
                ),
            ));
        }
        for (id, c) in &self.sensors {
            if id.is_empty() {
                return Err(invalid(
                    "wayside.sensors".into(),
                    "\"\"",
                    "non-empty sensor ids",
                ));
            }
            let p = |k: &str| format!("wayside.sensors.{id}.{k}");
            WaysideSensor {
                id: id.clone(),
                chainage_m: c.chainage_m,
                span_fraction: c.span_fraction,
            }
            .validate()
            .map_err(|e| rename(e, &format!("wayside.sensors.{id}")))?;
            if !(c.sample_rate_hz.is_finite() && (100.0..=200_000.0).contains(&c.sample_rate_hz)) {
                return Err(invalid(
                    p("sample_rate_hz"),
                    c.sample_rate_hz,
                    "must be in [100, 200000] Hz",
                ));
            }
            PassageInterval {
                lead_m: c.lead_m,
                trail_m: c.trail_m,
            }
            .validate()
            .map_err(|e| rename(e, &format!("wayside.sensors.{id}")))?;
        }
        Ok(())
    }

    /// The receptance-table settings.
    pub fn sensor_settings(&self) -> SensorSettings {
        SensorSettings {
            truncation_db: self.truncation_db,
            points_per_span: self.points_per_span,
            max_spans: self.max_spans,
            ..SensorSettings::default()
        }
    }

    /// The rule the monitor applies to sensor `id` when it is judged with the vehicle-frame
    /// response: `None` for a fixed wayside sensor, else the one-line warning that says
    /// why and how to change it.
    pub fn vehicle_frame_note(&self, id: &str, output: &str) -> Option<String> {
        match self.sensors.get(id).map(|c| c.frame) {
            Some(SensorFrame::Wayside) => None,
            Some(SensorFrame::Vehicle) => Some(format!(
                "sensor {id}: wayside.sensors.{id}.frame = vehicle: judged with the \
                 vehicle-frame prediction {output} (on-board data), not the pass-by prediction"
            )),
            None => Some(format!(
                "sensor {id}: not under wayside.sensors, so judged with the vehicle-frame \
                 prediction {output} (meant for on-board data); a fixed rail sensor needs \
                 wayside.sensors.{id} (chainage_m, span_fraction) for the pass-by prediction"
            )),
        }
    }

    /// The configured sensors as points of the time-domain simulator's rail (supports at
    /// multiples of `spacing_m`, travel towards increasing chainage), lowest chainage first:
    /// that sensor at `span_fraction · l`, each other one its chainage difference further on,
    /// moved to the nearest point with its own `span_fraction` (the receptance of the
    /// prediction follows the fraction). A move of more than 1 cm means the two keys of that
    /// sensor disagree; each such sensor comes with a one-line note saying by how much.
    pub fn simulation_points(&self, spacing_m: f64) -> (Vec<SensorPoint>, Vec<String>) {
        let mut sensors: Vec<(&String, &WaysideSensorConfig)> = self.sensors.iter().collect();
        sensors.sort_by(|a, b| a.1.chainage_m.total_cmp(&b.1.chainage_m));
        let Some(first) = sensors.first().map(|(_, c)| (*c).clone()) else {
            return (Vec::new(), Vec::new());
        };
        let x0 = first.span_fraction * spacing_m;
        let mut notes = Vec::new();
        let points = sensors
            .into_iter()
            .map(|(id, c)| {
                let x = x0 + (c.chainage_m - first.chainage_m);
                let k = (x / spacing_m - c.span_fraction).round();
                let snapped = (k + c.span_fraction) * spacing_m;
                if (snapped - x).abs() > 0.01 {
                    notes.push(format!(
                        "sensor {id}: chainage_m {} is {:+.3} m from a point with \
                         span_fraction {} (support spacing {spacing_m} m, counted from the \
                         first sensor); simulated at the span fraction",
                        c.chainage_m,
                        x - snapped,
                        c.span_fraction
                    ));
                }
                SensorPoint {
                    id: id.clone(),
                    position_m: snapped,
                }
            })
            .collect();
        (points, notes)
    }

    /// The sample rate every configured sensor shares (Hz); `None` without sensors or when
    /// they differ.
    pub fn common_sample_rate_hz(&self) -> Option<f64> {
        let mut rates = self.sensors.values().map(|c| c.sample_rate_hz);
        let first = rates.next()?;
        rates.all(|r| r == first).then_some(first)
    }

    /// Sensor `id`, if configured.
    pub fn sensor(&self, id: &str) -> Option<WaysideSensor> {
        self.sensors.get(id).map(|c| WaysideSensor {
            id: id.to_string(),
            chainage_m: c.chainage_m,
            span_fraction: c.span_fraction,
        })
    }
}

/// A predict-layer setting error as a configuration error under `prefix`.
fn rename(e: crate::predict::wayside::WaysideError, prefix: &str) -> ConfigError {
    match e {
        crate::predict::wayside::WaysideError::Invalid {
            field,
            value,
            allowed,
        } => invalid(format!("{prefix}.{field}"), value, allowed),
        other => ConfigError::Parse {
            path: prefix.to_string(),
            message: other.to_string(),
        },
    }
}

impl super::LoadedParams {
    /// The pass-by settings of wayside sensor `id`: its sample rate and interval, the
    /// measured estimate's Welch settings and band layout (`monitoring`), the model band
    /// (`analysis`), the noise floor (`node.pipeline`) and the deviation rule's confidence.
    /// `None` if the sensor is not configured.
    pub fn wayside_settings(&self, id: &str) -> Option<WaysideSettings> {
        let p = &self.params;
        let c = p.wayside.sensors.get(id)?;
        let m = &p.monitoring;
        let lo = m.deviation.min_freq_hz.max(p.analysis.fmin_hz);
        let hi = (c.sample_rate_hz / 2.0).min(p.analysis.fmax_hz);
        Some(WaysideSettings {
            sample_rate_hz: c.sample_rate_hz,
            welch: m.welch.clone(),
            interval: PassageInterval {
                lead_m: c.lead_m,
                trail_m: c.trail_m,
            },
            band_kind: m.band_kind,
            band_range_hz: (lo, hi),
            confidence: m.deviation.confidence,
            noise_floor_psd: p.node.pipeline.noise_floor_psd,
            time_samples_per_span: p.wayside.time_samples_per_span,
            parametric: p.wayside.parametric,
        })
    }
}
