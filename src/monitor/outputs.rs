//! What comes out of the monitor, as the ROS 2 messages the node publishes and bags store:
//! predicted bands at passage start, measured bands and the deviation at passage end, and the
//! diagnostics array (per sensor OK/WARN/ERROR/STALE, the input's bad-message counts and,
//! with identification on, the track state of the section), and the identified track state
//! of each passage.

use super::config::topics;
use super::events::BadCause;
use super::identify::{Drift, PassageIdentification};
use crate::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, KeyValue, ParameterEstimate, PsdBands,
    SpectrumDeviation, Time, TrackStateEstimate,
};
use crate::spectra::{Band, DeviationFlag, Severity};
use std::collections::BTreeMap;

/// One output, to be published on [`Output::topic`].
#[derive(Clone, Debug)]
pub enum Output {
    Predicted(PsdBands),
    /// Measured band PSDs (`measured_psd`) beside the prediction and the acceptance interval
    /// of the measurement (`lower_psd` / `upper_psd` = prediction × bounds).
    Measured(PsdBands),
    Deviation(SpectrumDeviation),
    Diagnostics(DiagnosticArray),
    /// The track state identified from one passage (identification on).
    TrackStateEstimate(TrackStateEstimate),
}

impl Output {
    /// Default topic of this output (see [`topics`]).
    pub fn topic(&self) -> &'static str {
        match self {
            Output::Predicted(_) => topics::PREDICTED,
            Output::Measured(_) => topics::MEASURED,
            Output::Deviation(_) => topics::DEVIATION,
            Output::Diagnostics(_) => topics::DIAGNOSTICS,
            Output::TrackStateEstimate(_) => topics::TRACK_STATE_ESTIMATE,
        }
    }
}

/// A header stamped `ns` since the epoch, without frame.
pub(super) fn stamp(ns: u64) -> Header {
    Header {
        stamp: Time::from_nanos(ns as i64),
        frame_id: String::new(),
    }
}

/// `SpectrumDeviation` severity code.
pub(super) fn severity_code(s: Severity) -> u8 {
    match s {
        Severity::Ok => 0,
        Severity::Warn => 1,
        Severity::Error => 2,
    }
}

/// `SpectrumDeviation` flag code.
pub(super) fn flag_code(f: DeviationFlag) -> u8 {
    match f {
        DeviationFlag::Consistent => SpectrumDeviation::FLAG_CONSISTENT,
        DeviationFlag::Low => SpectrumDeviation::FLAG_LOW,
        DeviationFlag::High => SpectrumDeviation::FLAG_HIGH,
        DeviationFlag::Unresolved => SpectrumDeviation::FLAG_UNRESOLVED,
        DeviationFlag::Excluded => SpectrumDeviation::FLAG_EXCLUDED,
    }
}

/// The predicted band PSDs of one sensor at passage start: `band_psd[i]` over `bands[i]`
/// ((m/s²)²/Hz, NaN where the grid does not cover the band), with the model margin
/// (`margin` = 10^(dB/10)) as the provisional interval.
pub(super) fn predicted_bands(
    at_ns: u64,
    passage_id: &str,
    sensor_id: &str,
    bands: &[Band],
    band_psd: &[f64],
    margin: f64,
) -> PsdBands {
    PsdBands {
        header: stamp(at_ns),
        passage_id: passage_id.to_string(),
        channel: sensor_id.to_string(),
        band_centre_hz: bands.iter().map(|b| b.center_hz).collect(),
        band_lower_hz: bands.iter().map(|b| b.lower_hz).collect(),
        band_upper_hz: bands.iter().map(|b| b.upper_hz).collect(),
        predicted_psd: band_psd.to_vec(),
        lower_psd: band_psd.iter().map(|v| v / margin).collect(),
        upper_psd: band_psd.iter().map(|v| v * margin).collect(),
        measured_psd: Vec::new(),
    }
}

/// What one sensor's evaluation contributes to the passage-end messages.
pub(super) struct SensorBands<'a> {
    pub sensor_id: &'a str,
    pub centre_hz: &'a [f64],
    pub lower_hz: &'a [f64],
    pub upper_hz: &'a [f64],
    pub measured_psd: &'a [f64],
    /// Predicted band PSD, NaN where untested.
    pub predicted_psd: Vec<f64>,
    pub ratio_db: Vec<f64>,
    /// Acceptance interval relative to the prediction (dB), NaN where untested.
    pub lower_db: Vec<f64>,
    pub upper_db: Vec<f64>,
    pub flag: &'a [DeviationFlag],
    pub severity: &'a [Severity],
    pub n_tested: usize,
    pub n_flagged: usize,
    pub verdict: Severity,
}

/// Measured bands (with the interval as PSDs) and the deviation message of one sensor.
pub(super) fn passage_end_messages(
    at_ns: u64,
    passage_id: &str,
    s: SensorBands<'_>,
) -> [Output; 2] {
    let scaled = |db: &[f64]| -> Vec<f64> {
        s.predicted_psd
            .iter()
            .zip(db)
            .map(|(p, d)| p * 10f64.powf(d / 10.0))
            .collect()
    };
    let measured = PsdBands {
        header: stamp(at_ns),
        passage_id: passage_id.to_string(),
        channel: s.sensor_id.to_string(),
        band_centre_hz: s.centre_hz.to_vec(),
        band_lower_hz: s.lower_hz.to_vec(),
        band_upper_hz: s.upper_hz.to_vec(),
        predicted_psd: s.predicted_psd.clone(),
        lower_psd: scaled(&s.lower_db),
        upper_psd: scaled(&s.upper_db),
        measured_psd: s.measured_psd.to_vec(),
    };
    let deviation = SpectrumDeviation {
        header: stamp(at_ns),
        passage_id: passage_id.to_string(),
        sensor_id: s.sensor_id.to_string(),
        band_centre_hz: s.centre_hz.to_vec(),
        band_lower_hz: s.lower_hz.to_vec(),
        band_upper_hz: s.upper_hz.to_vec(),
        measured_psd: s.measured_psd.to_vec(),
        predicted_psd: s.predicted_psd,
        ratio_db: s.ratio_db,
        lower_bound_db: s.lower_db,
        upper_bound_db: s.upper_db,
        flag: s.flag.iter().map(|f| flag_code(*f)).collect(),
        severity: s.severity.iter().map(|v| severity_code(*v)).collect(),
        n_tested: s.n_tested as u32,
        n_flagged: s.n_flagged as u32,
        verdict: severity_code(s.verdict),
    };
    [Output::Measured(measured), Output::Deviation(deviation)]
}

/// The [`TrackStateEstimate`] of one identified passage: the K0 scale (dimensionless) and
/// the pad K0 (N/m) with their intervals (±∞ where the interval is open at the grid's edge),
/// the generator state, the test and its χ²₁ p-value (Wilks, as the threshold).
pub(super) fn track_state_estimate(
    at_ns: u64,
    section_id: &str,
    passage_id: &str,
    id: &PassageIdentification,
) -> TrackStateEstimate {
    let mut m = TrackStateEstimate {
        header: stamp(at_ns),
        section_id: section_id.to_string(),
        passage_id: passage_id.to_string(),
        sensor_ids: id.sensors.clone(),
        declared_generator: id.declared_generator,
        generator_present: id.declared_generator,
        interval_confidence: f64::NAN,
        glrt_statistic: f64::NAN,
        glrt_threshold: f64::NAN,
        false_alarm_probability: f64::NAN,
        p_value: f64::NAN,
        decision: TrackStateEstimate::DECISION_NOT_IDENTIFIED,
        sequential_statistic: id.sequential_statistic.unwrap_or(f64::NAN),
        deviance_per_bin: f64::NAN,
        message: id.error.clone().unwrap_or_default(),
        ..Default::default()
    };
    let Some(f) = &id.fit else { return m };
    let (lo, hi) = f.k0_scale_interval;
    let lo = if f.interval_open.0 {
        f64::NEG_INFINITY
    } else {
        lo
    };
    let hi = if f.interval_open.1 { f64::INFINITY } else { hi };
    let k0 = id.declared_k0_n_per_m;
    m.estimates = vec![
        ParameterEstimate {
            name: "k0_scale".into(),
            value: f.k0_scale,
            lower: lo,
            upper: hi,
            unit: "1".into(),
        },
        ParameterEstimate {
            name: "pad_k0".into(),
            value: f.k0_scale * k0,
            lower: lo * k0,
            upper: hi * k0,
            unit: "N/m".into(),
        },
    ];
    m.interval_confidence = f.confidence;
    m.generator_present = f.generator_present;
    m.glrt_statistic = f.glrt.statistic;
    m.glrt_threshold = f.glrt.threshold;
    m.false_alarm_probability = f.glrt.false_alarm_probability;
    m.p_value = chi2_1_tail(f.glrt.statistic);
    m.decision = if f.glrt.changed {
        TrackStateEstimate::DECISION_CHANGED
    } else {
        TrackStateEstimate::DECISION_AS_DECLARED
    };
    m.deviance_per_bin = f.deviance_per_bin;
    m.n_bins = u32::try_from(f.n_bins).unwrap_or(u32::MAX);
    m
}

/// `P(χ²₁ > x) = erfc(√(x/2))`, accurate in the far tail (no `1 − cdf` cancellation).
fn chi2_1_tail(x: f64) -> f64 {
    statrs::function::erf::erfc((x.max(0.0) / 2.0).sqrt())
}

/// The section's track state as the diagnostics report it (identification on).
pub(super) struct TrackHealth<'a> {
    pub section_id: &'a str,
    /// Passage id and identification of the last identified passage.
    pub last: Option<(&'a str, &'a PassageIdentification)>,
}

/// One sensor's state as the diagnostics report it.
pub(super) struct SensorHealth<'a> {
    pub sensor_id: &'a str,
    /// No block for longer than the stale timeout (or never).
    pub silent: bool,
    pub last_verdict: Option<Severity>,
    pub bad: &'a BTreeMap<BadCause, u64>,
}

/// The diagnostics array: one status per sensor, then one for the input.
pub(super) fn diagnostics<'a>(
    now_ns: u64,
    stale_timeout_s: f64,
    sensors: impl Iterator<Item = SensorHealth<'a>>,
    bad: &BTreeMap<BadCause, u64>,
    track: Option<TrackHealth<'_>>,
) -> DiagnosticArray {
    let mut status = Vec::new();
    for st in sensors {
        let (level, message) = if st.silent {
            (
                DiagnosticStatus::STALE,
                format!("no data for more than {stale_timeout_s} s"),
            )
        } else {
            match st.last_verdict {
                Some(Severity::Error) => (
                    DiagnosticStatus::ERROR,
                    "last passage deviates (error)".to_string(),
                ),
                Some(Severity::Warn) => (
                    DiagnosticStatus::WARN,
                    "last passage deviates (warn)".to_string(),
                ),
                _ if !st.bad.is_empty() => {
                    (DiagnosticStatus::WARN, "bad messages received".to_string())
                }
                Some(Severity::Ok) => (DiagnosticStatus::OK, "last passage consistent".to_string()),
                None => (DiagnosticStatus::OK, "receiving".to_string()),
            }
        };
        let mut values = vec![KeyValue {
            key: "last_verdict".into(),
            value: st.last_verdict.map_or("none", Severity::name).into(),
        }];
        values.extend(st.bad.iter().map(|(k, v)| KeyValue {
            key: format!("bad.{}", k.name()),
            value: v.to_string(),
        }));
        status.push(DiagnosticStatus {
            level,
            name: format!("symtrack_monitor: {}", st.sensor_id),
            message,
            hardware_id: st.sensor_id.to_string(),
            values,
        });
    }
    let n_bad: u64 = bad.values().sum();
    status.push(DiagnosticStatus {
        level: if n_bad > 0 {
            DiagnosticStatus::WARN
        } else {
            DiagnosticStatus::OK
        },
        name: "symtrack_monitor: input".into(),
        message: if n_bad > 0 {
            format!("{n_bad} bad messages")
        } else {
            "all messages valid".into()
        },
        hardware_id: String::new(),
        values: bad
            .iter()
            .map(|(k, v)| KeyValue {
                key: k.name().into(),
                value: v.to_string(),
            })
            .collect(),
    });
    if let Some(t) = track {
        status.push(track_status(&t));
    }
    DiagnosticArray {
        header: stamp(now_ns),
        status,
    }
}

/// WARN "track changed" when the last identified passage's test rejected the declared state;
/// OK otherwise (also before any passage, and when the last one could not be identified,
/// which says nothing about the track).
fn track_status(t: &TrackHealth<'_>) -> DiagnosticStatus {
    let section = if t.section_id.is_empty() {
        "section"
    } else {
        t.section_id
    };
    let mut values = Vec::new();
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    let (level, message) = match t.last {
        None => (
            DiagnosticStatus::OK,
            "no passage identified yet".to_string(),
        ),
        Some((pid, id)) => {
            values.push(kv("last_passage", pid.to_string()));
            match &id.fit {
                Some(f) => {
                    values.push(kv("k0_scale", format!("{:.4}", f.k0_scale)));
                    values.push(kv("generator_present", f.generator_present.to_string()));
                    values.push(kv("glrt_statistic", format!("{:.3}", f.glrt.statistic)));
                    values.push(kv("glrt_threshold", format!("{:.3}", f.glrt.threshold)));
                    if let Some(seq) = &id.sequential {
                        let sum = seq.state.upper.max(seq.state.lower);
                        values.push(kv("cusum_statistic", format!("{sum:.3}")));
                        values.push(kv("cusum_threshold", format!("{:.3}", seq.threshold)));
                    }
                    match (f.glrt.changed, id.drift()) {
                        (true, _) => (DiagnosticStatus::WARN, "track changed".to_string()),
                        (false, Some(Drift::Softer)) => {
                            (DiagnosticStatus::WARN, "pad drift (softer)".to_string())
                        }
                        (false, Some(Drift::Stiffer)) => {
                            (DiagnosticStatus::WARN, "pad drift (stiffer)".to_string())
                        }
                        (false, None) => (DiagnosticStatus::OK, "track as declared".to_string()),
                    }
                }
                None => (
                    DiagnosticStatus::OK,
                    format!(
                        "last passage not identified: {}",
                        id.error.as_deref().unwrap_or("no estimate")
                    ),
                ),
            }
        }
    };
    DiagnosticStatus {
        level,
        name: format!("symtrack_monitor: track {section}"),
        message,
        hardware_id: String::new(),
        values,
    }
}
