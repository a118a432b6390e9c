//! ROS-free monitoring pipeline: a deterministic state machine driven by decoded
//! `symtrack_msgs` messages (the live node and `symtrack replay` both feed it).
//!
//! * [`Event::Track`] updates the track state used for later predictions (generator on/off,
//!   pad temperature when a temperature table is configured, AAR grade / German spectrum).
//! * [`Event::Passage`] runs the full prediction for the passage speed and emits one predicted
//!   [`PsdBands`] per sensor ([`Output::Predicted`]); the passage is evaluated once the log
//!   time passes `passage_end + finalize_delay_s` (or on [`Monitor::finish`]).
//! * [`Event::Block`] samples are buffered per sensor; at evaluation the samples inside
//!   `[passage_start, passage_end]` go through a [`WelchStream`] (gaps from sequence numbers
//!   and stamps), are aggregated into bands and judged with the deviation rule of
//!   [`SpectraConfig`], with persistence across passages ([`PersistenceTracker`]). Outputs:
//!   [`Output::Measured`] and [`Output::Deviation`] per sensor, then [`Output::Diagnostics`].
//! * [`Event::Tick`] emits [`Output::Diagnostics`]: per sensor OK/WARN/ERROR from the last
//!   verdict, STALE when the sensor has been silent longer than `stale_timeout_s`.
//!
//! Bad input is counted per [`BadCause`], reported in diagnostics and [`Monitor::summary`],
//! and never panics. Outputs depend only on the event sequence and log times (no wall clock,
//! no hash-map order, no threads), so identical input gives bit-identical output.

use crate::config::LoadedParams;
use crate::model::irregularity::Spectrum;
use crate::model::track::Track;
use crate::msgs::{
    AccelerationBlock, DiagnosticArray, DiagnosticStatus, Header, KeyValue, PsdBands,
    SpectrumDeviation, Time, TrackState, TrainPassage,
};
use crate::predict::EngineInputs;
use crate::predict::PredictError;
use crate::predict::{FrequencyGrid, PreparedTrack, predict, predict_prepared};
use crate::spectra::{
    BlockMeta, DeviationFlag, PassageReport, PersistenceTracker, Severity, SpectraConfig,
    WelchStream, band_mean_square_from_grid, bands_between, evaluate_channel, evaluate_passage,
    predicted_band_mean_squares,
};
use serde::Serialize;
use std::collections::{BTreeMap, VecDeque};

pub mod demo;
pub mod imu;

/// Topic names of the monitoring node (inputs and derived outputs).
pub mod topics {
    /// Input: [`crate::msgs::AccelerationBlock`].
    pub const ACCELERATION: &str = "/symtrack/acceleration";
    /// Input: [`crate::msgs::TrainPassage`].
    pub const PASSAGE: &str = "/symtrack/train_passage";
    /// Input: [`crate::msgs::TrackState`].
    pub const TRACK_STATE: &str = "/symtrack/track_state";
    /// Output: predicted [`crate::msgs::PsdBands`] (at passage start).
    pub const PREDICTED: &str = "/symtrack/predicted_bands";
    /// Output: measured [`crate::msgs::PsdBands`] (at passage end).
    pub const MEASURED: &str = "/symtrack/measured_bands";
    /// Output: [`crate::msgs::SpectrumDeviation`].
    pub const DEVIATION: &str = "/symtrack/spectrum_deviation";
    /// Output: [`crate::msgs::DiagnosticArray`].
    pub const DIAGNOSTICS: &str = "/diagnostics";
}

pub mod driver;
pub use driver::{Emitted, MessageKind, Pipeline, output_cdr};

/// Settings of the pipeline besides [`SpectraConfig`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MonitorConfig {
    /// Accepted sensor ids; blocks from others are counted as [`BadCause::UnknownSensor`].
    pub sensors: Vec<String>,
    /// Prediction output compared with every sensor (a name of [`crate::predict::RESPONSES`]).
    pub output: String,
    /// Prediction grid (should be log-spaced and reach the usable band of the sensors).
    #[serde(serialize_with = "ser_grid")]
    pub grid: FrequencyGrid,
    /// Upper validity of the pad stiffness law (Hz), passed to [`predict`].
    pub pad_valid_max_hz: f64,
    /// A sensor is STALE when no block arrived for longer than this (s, log time).
    pub stale_timeout_s: f64,
    /// A passage is evaluated at the first event with log time ≥ `passage_end` + this (s).
    pub finalize_delay_s: f64,
    /// Blocks older than this (s, log time) and not needed by a pending passage are dropped.
    pub retention_s: f64,
}

fn ser_grid<S: serde::Serializer>(g: &FrequencyGrid, s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeStruct;
    let mut st = s.serialize_struct("FrequencyGrid", 4)?;
    st.serialize_field("fmin_hz", &g.fmin_hz)?;
    st.serialize_field("fmax_hz", &g.fmax_hz)?;
    st.serialize_field("points", &g.points)?;
    st.serialize_field("log", &g.log)?;
    st.end()
}

impl MonitorConfig {
    /// Defaults: output `rail_sensor_accel`, 2048 log-spaced frequencies 1–2500 Hz, pad law
    /// valid to 2000 Hz, stale after 5 s, evaluate 1 s after the passage end, keep 60 s.
    pub fn new(sensors: Vec<String>) -> MonitorConfig {
        MonitorConfig {
            sensors,
            output: "rail_sensor_accel".into(),
            grid: FrequencyGrid {
                fmin_hz: 1.0,
                fmax_hz: 2500.0,
                points: 2048,
                log: true,
            },
            pad_valid_max_hz: 2000.0,
            stale_timeout_s: 5.0,
            finalize_delay_s: 1.0,
            retention_s: 60.0,
        }
    }

    /// The pipeline of the parameter file (`node.pipeline`, `track.pad.valid_max_hz`).
    pub fn from_params(loaded: &LoadedParams, sensors: Vec<String>) -> MonitorConfig {
        let p = &loaded.params.node.pipeline;
        MonitorConfig {
            sensors,
            output: p.output.clone(),
            grid: FrequencyGrid {
                fmin_hz: p.fmin_hz,
                fmax_hz: p.fmax_hz,
                points: p.points,
                log: true,
            },
            pad_valid_max_hz: loaded.params.track.pad.valid_max_hz,
            stale_timeout_s: p.stale_timeout_s,
            finalize_delay_s: p.finalize_delay_s,
            retention_s: p.retention_s,
        }
    }
}

/// One input of the state machine.
#[derive(Clone, Debug)]
pub enum Event {
    Block(AccelerationBlock),
    Passage(TrainPassage),
    Track(TrackState),
    /// Periodic timer: emits diagnostics (staleness).
    Tick,
}

/// One output, to be published on [`Output::topic`].
#[derive(Clone, Debug)]
pub enum Output {
    Predicted(PsdBands),
    /// Measured band PSDs (`measured_psd`) beside the prediction and the acceptance interval
    /// of the measurement (`lower_psd` / `upper_psd` = prediction × bounds).
    Measured(PsdBands),
    Deviation(SpectrumDeviation),
    Diagnostics(DiagnosticArray),
}

impl Output {
    /// Topic of this output (see [`topics`]).
    pub fn topic(&self) -> &'static str {
        match self {
            Output::Predicted(_) => topics::PREDICTED,
            Output::Measured(_) => topics::MEASURED,
            Output::Deviation(_) => topics::DEVIATION,
            Output::Diagnostics(_) => topics::DIAGNOSTICS,
        }
    }
}

/// Why an input was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BadCause {
    /// Block with NaN or infinite samples.
    NonFiniteSamples,
    /// Block with sample rate ≤ 0 or not finite.
    BadSampleRate,
    /// Block without samples.
    EmptyBlock,
    /// Block from a sensor not in the configuration.
    UnknownSensor,
    /// Passage speed ≤ 0, > 150 m/s or not finite.
    BadSpeed,
    /// Passage end before its start.
    EndBeforeStart,
    /// Message that could not be decoded (counted by the caller via [`Monitor::count_bad`]).
    Undecodable,
    /// The prediction failed for this passage.
    PredictionFailed,
    /// Track state with an unknown irregularity class.
    UnknownIrregularityClass,
    /// A sensor without usable samples in a passage, or its evaluation failed.
    NoUsableData,
    /// Sample (e.g. `sensor_msgs/Imu`) whose stamp is not later than the previous one.
    NonIncreasingStamp,
}

impl BadCause {
    pub fn name(self) -> &'static str {
        match self {
            BadCause::NonFiniteSamples => "non_finite_samples",
            BadCause::BadSampleRate => "bad_sample_rate",
            BadCause::EmptyBlock => "empty_block",
            BadCause::UnknownSensor => "unknown_sensor",
            BadCause::BadSpeed => "bad_speed",
            BadCause::EndBeforeStart => "end_before_start",
            BadCause::Undecodable => "undecodable",
            BadCause::PredictionFailed => "prediction_failed",
            BadCause::UnknownIrregularityClass => "unknown_irregularity_class",
            BadCause::NoUsableData => "no_usable_data",
            BadCause::NonIncreasingStamp => "non_increasing_stamp",
        }
    }
}

/// Blocks of one passage whose sample rates differ by at most this (relative) are one
/// stream at the first block's rate. Rates estimated from jittery stamps (Imu input: 100 µs
/// jitter on 256 samples at 1 kHz moves the estimate by ~5e-4) still agree; a frequency
/// scale error of 1e-3 is far below a 1/3-octave band's width (23 %).
pub const SAME_RATE_TOLERANCE: f64 = 1e-3;

/// Maximum accepted passage speed (m/s).
pub const MAX_SPEED_MPS: f64 = 150.0;

/// Track state the predictions use.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackCondition {
    pub generator: bool,
    /// Pad temperature (°C) if a temperature table is configured and a value was received.
    pub pad_temperature_c: Option<f64>,
    /// Irregularity class as received (`""` = configured default).
    pub irregularity_class: String,
}

/// Per-band values of one sensor in one passage (for reports and plots).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorResult {
    pub sensor_id: String,
    pub sample_rate_hz: f64,
    pub samples: u64,
    pub segments: usize,
    pub gaps: u64,
    pub verdict: Severity,
    pub n_tested: usize,
    pub n_flagged: usize,
    pub band_label: Vec<String>,
    pub band_centre_hz: Vec<f64>,
    pub band_lower_hz: Vec<f64>,
    pub band_upper_hz: Vec<f64>,
    pub measured_psd: Vec<f64>,
    pub predicted_psd: Vec<Option<f64>>,
    pub ratio_db: Vec<Option<f64>>,
    pub flag: Vec<DeviationFlag>,
    pub severity: Vec<Severity>,
    /// Welch PSD (for plots): bin frequencies and values.
    #[serde(skip)]
    pub welch_freq_hz: Vec<f64>,
    #[serde(skip)]
    pub welch_psd: Vec<f64>,
}

/// Result of one evaluated passage.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PassageResult {
    pub passage_id: String,
    pub train_id: String,
    pub speed_mps: f64,
    pub start_ns: i64,
    pub end_ns: i64,
    /// Due time of the evaluation: `passage_end + finalize_delay_s` (ns since the epoch).
    pub evaluated_at_ns: u64,
    pub track: TrackCondition,
    pub verdict: Severity,
    pub sensors: Vec<SensorResult>,
    /// Sensors without usable data in the passage.
    pub missing_sensors: Vec<String>,
    pub report: PassageReport,
    /// Prediction (for plots).
    #[serde(skip)]
    pub predicted_freq_hz: Vec<f64>,
    #[serde(skip)]
    pub predicted_psd: Vec<f64>,
}

/// Totals over the run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MonitorSummary {
    pub events: u64,
    pub blocks: u64,
    pub passages_received: u64,
    pub passages_evaluated: u64,
    pub verdicts: BTreeMap<String, u64>,
    pub bad: BTreeMap<String, u64>,
}

struct Pending {
    msg: TrainPassage,
    track: TrackCondition,
    freq: Vec<f64>,
    psd: Vec<f64>,
}

#[derive(Default)]
struct SensorState {
    blocks: VecDeque<AccelerationBlock>,
    last_log_ns: Option<u64>,
    last_verdict: Option<Severity>,
    bad: BTreeMap<BadCause, u64>,
    last_rate_hz: Option<f64>,
}

/// The monitoring state machine.
pub struct Monitor {
    loaded: LoadedParams,
    spectra: SpectraConfig,
    cfg: MonitorConfig,
    track: TrackCondition,
    pending: Vec<Pending>,
    sensors: BTreeMap<String, SensorState>,
    tracker: PersistenceTracker,
    bad: BTreeMap<BadCause, u64>,
    summary: MonitorSummary,
    results: Vec<PassageResult>,
    now_ns: u64,
    /// Speed-independent part of the prediction for the current track state, keyed by the
    /// track it was built for (the only part of the engine inputs a track-state message
    /// changes; vehicle, contact law, positions and grid come from the fixed configuration).
    /// Built in `on_track` when the track changes, or lazily by the first passage; a failed
    /// preparation is kept too (every passage on that track would fail the same way).
    prepared: Option<(Track, Result<PreparedTrack, PredictError>)>,
}

fn stamp(ns: u64) -> Header {
    Header {
        stamp: Time::from_nanos(ns as i64),
        frame_id: String::new(),
    }
}

fn sev_u8(s: Severity) -> u8 {
    match s {
        Severity::Ok => 0,
        Severity::Warn => 1,
        Severity::Error => 2,
    }
}

fn flag_u8(f: DeviationFlag) -> u8 {
    match f {
        DeviationFlag::Consistent => SpectrumDeviation::FLAG_CONSISTENT,
        DeviationFlag::Low => SpectrumDeviation::FLAG_LOW,
        DeviationFlag::High => SpectrumDeviation::FLAG_HIGH,
        DeviationFlag::Unresolved => SpectrumDeviation::FLAG_UNRESOLVED,
        DeviationFlag::Excluded => SpectrumDeviation::FLAG_EXCLUDED,
    }
}

/// Lower-case severity name.
pub fn severity_name(s: Severity) -> &'static str {
    match s {
        Severity::Ok => "ok",
        Severity::Warn => "warn",
        Severity::Error => "error",
    }
}

impl Monitor {
    /// A monitor for the parameter set `loaded`, judging with `spectra`.
    pub fn new(
        loaded: LoadedParams,
        spectra: SpectraConfig,
        cfg: MonitorConfig,
    ) -> Result<Monitor, String> {
        spectra
            .validate()
            .map_err(|e| format!("monitoring settings: {e}"))?;
        if cfg.sensors.is_empty() {
            return Err("monitor: no sensors configured".into());
        }
        if crate::predict::response(&cfg.output).is_none() {
            return Err(format!(
                "monitor: unknown prediction output {:?}",
                cfg.output
            ));
        }
        let tracker = PersistenceTracker::new(spectra.deviation.persistence.clone())
            .map_err(|e| e.to_string())?;
        let track = TrackCondition {
            generator: loaded.params.track.generator.enabled,
            pad_temperature_c: None,
            irregularity_class: String::new(),
        };
        let sensors = cfg
            .sensors
            .iter()
            .map(|s| (s.clone(), SensorState::default()))
            .collect();
        Ok(Monitor {
            loaded,
            spectra,
            cfg,
            track,
            pending: Vec::new(),
            sensors,
            tracker,
            bad: BTreeMap::new(),
            summary: MonitorSummary::default(),
            results: Vec::new(),
            now_ns: 0,
            prepared: None,
        })
    }

    /// Settings.
    pub fn config(&self) -> &MonitorConfig {
        &self.cfg
    }

    /// Counts a bad input the caller detected (e.g. [`BadCause::Undecodable`]).
    pub fn count_bad(&mut self, cause: BadCause, sensor: Option<&str>) {
        *self.bad.entry(cause).or_default() += 1;
        if let Some(s) = sensor.and_then(|s| self.sensors.get_mut(s)) {
            *s.bad.entry(cause).or_default() += 1;
        }
    }

    /// Processes one event received at `log_time_ns` (ns since the Unix epoch; should not
    /// decrease — a decreasing log time is treated as the previous one).
    pub fn handle(&mut self, event: Event, log_time_ns: u64) -> Vec<Output> {
        self.now_ns = self.now_ns.max(log_time_ns);
        self.summary.events += 1;
        let mut out = Vec::new();
        self.finalize_due(false, &mut out);
        match event {
            Event::Block(b) => self.on_block(b),
            Event::Passage(p) => self.on_passage(p, &mut out),
            Event::Track(t) => self.on_track(t),
            Event::Tick => out.push(Output::Diagnostics(self.diagnostics())),
        }
        self.prune();
        out
    }

    /// Evaluates all pending passages (end of input) and emits final diagnostics.
    pub fn finish(&mut self) -> Vec<Output> {
        let mut out = Vec::new();
        self.finalize_due(true, &mut out);
        out.push(Output::Diagnostics(self.diagnostics()));
        out
    }

    /// Evaluated passages so far.
    pub fn results(&self) -> &[PassageResult] {
        &self.results
    }

    /// Totals so far.
    pub fn summary(&self) -> MonitorSummary {
        let mut s = self.summary.clone();
        s.bad = self
            .bad
            .iter()
            .map(|(k, v)| (k.name().to_string(), *v))
            .collect();
        s
    }

    fn on_track(&mut self, t: TrackState) {
        let class = t.irregularity_class.trim().to_ascii_lowercase();
        if !class.is_empty() && parse_class(&class).is_none() {
            self.count_bad(BadCause::UnknownIrregularityClass, None);
        } else {
            self.track.irregularity_class = class;
        }
        self.track.generator = t.generator_installed;
        let has_table = self
            .loaded
            .params
            .track
            .pad
            .temperature
            .as_ref()
            .is_some_and(|x| x.enabled);
        self.track.pad_temperature_c =
            (has_table && t.pad_temperature_c.is_finite()).then_some(t.pad_temperature_c);
        // Re-prepare now (track-state messages are rare) so the next passage only pays the
        // per-speed part.
        self.prepare();
    }

    /// Computes the speed-independent part of the prediction (track receptances, vehicle
    /// condensation) for the current track state unless it is already there. Passages call
    /// it lazily; the live node calls it at start-up so that the first passage is fast too.
    /// Outputs do not depend on when it runs.
    pub fn prepare(&mut self) {
        let inputs = self.inputs();
        if self
            .prepared
            .as_ref()
            .is_none_or(|(t, _)| *t != inputs.track)
        {
            let prepared = PreparedTrack::new(&inputs, &self.cfg.grid);
            self.prepared = Some((inputs.track, prepared));
        }
    }

    fn on_block(&mut self, b: AccelerationBlock) {
        let Some(state) = self.sensors.get_mut(&b.sensor_id) else {
            self.count_bad(BadCause::UnknownSensor, None);
            return;
        };
        state.last_log_ns = Some(self.now_ns);
        let cause = if !(b.sample_rate_hz.is_finite() && b.sample_rate_hz > 0.0) {
            Some(BadCause::BadSampleRate)
        } else if b.samples_mps2.is_empty() {
            Some(BadCause::EmptyBlock)
        } else if b.samples_mps2.iter().any(|x| !x.is_finite()) {
            Some(BadCause::NonFiniteSamples)
        } else {
            None
        };
        if let Some(c) = cause {
            let id = b.sensor_id.clone();
            self.count_bad(c, Some(&id));
            return;
        }
        self.summary.blocks += 1;
        state.last_rate_hz = Some(b.sample_rate_hz);
        state.blocks.push_back(b);
    }

    fn inputs(&self) -> EngineInputs {
        let mut inputs = self.loaded.build(Some(self.track.generator));
        if let (Some(t), Some(table)) = (
            self.track.pad_temperature_c,
            inputs.track.pad.temperature.as_mut(),
        ) {
            table.temperature_c = t;
        }
        if let Some(s) = parse_class(&self.track.irregularity_class) {
            inputs.irregularity.spectrum = s;
        }
        inputs
    }

    fn on_passage(&mut self, p: TrainPassage, out: &mut Vec<Output>) {
        self.summary.passages_received += 1;
        if !(p.speed_mps.is_finite() && p.speed_mps > 0.0 && p.speed_mps <= MAX_SPEED_MPS) {
            self.count_bad(BadCause::BadSpeed, None);
            return;
        }
        if p.passage_end.to_nanos() < p.passage_start.to_nanos() {
            self.count_bad(BadCause::EndBeforeStart, None);
            return;
        }
        self.prepare();
        let inputs = self.inputs();
        // Bit-identical to `predict(&inputs, speed, grid, pad_valid_max_hz)` (and falls back
        // to it should the preparation not match the inputs).
        let pred = match &self.prepared {
            Some((_, Ok(prepared))) => predict_prepared(
                prepared,
                &inputs,
                p.speed_mps,
                &self.cfg.grid,
                self.cfg.pad_valid_max_hz,
            ),
            Some((_, Err(e))) => Err(e.clone()),
            None => predict(
                &inputs,
                p.speed_mps,
                &self.cfg.grid,
                self.cfg.pad_valid_max_hz,
            ),
        };
        let pred = match pred {
            Ok(pr) => pr,
            Err(_) => {
                self.count_bad(BadCause::PredictionFailed, None);
                return;
            }
        };
        let Some(psd) = pred.psd_of(&self.cfg.output).map(<[f64]>::to_vec) else {
            self.count_bad(BadCause::PredictionFailed, None);
            return;
        };
        let freq = pred.frequency_hz.clone();
        let dev = &self.spectra.deviation;
        let margin = 10f64.powf(dev.model_margin_db / 10.0);
        for (id, st) in &self.sensors {
            let fmax = st
                .last_rate_hz
                .map_or(self.cfg.grid.fmax_hz, |r| dev.usable_max_hz(r));
            let bands = bands_between(
                self.spectra.band_kind,
                dev.min_freq_hz.max(self.cfg.grid.fmin_hz),
                fmax,
            );
            let mut m = PsdBands {
                header: stamp(self.now_ns),
                passage_id: p.passage_id.clone(),
                channel: id.clone(),
                ..Default::default()
            };
            for b in &bands {
                let v = band_mean_square_from_grid(&freq, &psd, b)
                    .map_or(f64::NAN, |ms| ms / b.width_hz());
                m.band_centre_hz.push(b.center_hz);
                m.band_lower_hz.push(b.lower_hz);
                m.band_upper_hz.push(b.upper_hz);
                m.predicted_psd.push(v);
                m.lower_psd.push(v / margin);
                m.upper_psd.push(v * margin);
            }
            out.push(Output::Predicted(m));
        }
        self.pending.push(Pending {
            msg: p,
            track: self.track.clone(),
            freq,
            psd,
        });
    }

    fn finalize_due(&mut self, all: bool, out: &mut Vec<Output>) {
        let delay = (self.cfg.finalize_delay_s * 1e9) as i64;
        loop {
            // Earliest-ending due passage first (ties: arrival order).
            let due = self
                .pending
                .iter()
                .enumerate()
                .filter(|(_, p)| {
                    all || p.msg.passage_end.to_nanos().saturating_add(delay) <= self.now_ns as i64
                })
                .min_by_key(|(i, p)| (p.msg.passage_end.to_nanos(), *i))
                .map(|(i, _)| i);
            let Some(i) = due else { break };
            let p = self.pending.remove(i);
            self.evaluate(p, out);
        }
    }

    fn evaluate(&mut self, p: Pending, out: &mut Vec<Output>) {
        let t0 = p.msg.passage_start.to_nanos();
        let t1 = p.msg.passage_end.to_nanos();
        // Outputs are stamped with the due time, not with the log time of whichever event
        // triggered the evaluation, so a live run and its replay stamp them identically.
        let at = t1
            .saturating_add((self.cfg.finalize_delay_s * 1e9) as i64)
            .max(0) as u64;
        let dev = self.spectra.deviation.clone();
        let mut channels = Vec::new();
        let mut sensors = Vec::new();
        let mut missing = Vec::new();
        let ids: Vec<String> = self.sensors.keys().cloned().collect();
        for id in ids {
            match self.evaluate_sensor(&id, t0, t1, &p.freq, &p.psd) {
                Some((ch, sr)) => {
                    channels.push(ch);
                    sensors.push(sr);
                }
                None => {
                    self.count_bad(BadCause::NoUsableData, Some(&id));
                    missing.push(id);
                }
            }
        }
        let mut report = evaluate_passage(channels, &dev);
        self.tracker.update(&mut report);
        // Persistence may escalate channel severities: copy them back.
        for (sr, ch) in sensors.iter_mut().zip(&report.channels) {
            sr.verdict = ch.severity;
            sr.severity = ch.bands.iter().map(|b| b.severity).collect();
        }
        for sr in &sensors {
            if let Some(st) = self.sensors.get_mut(&sr.sensor_id) {
                st.last_verdict = Some(sr.verdict);
            }
            let lower: Vec<f64> = report
                .channels
                .iter()
                .find(|c| c.channel == sr.sensor_id)
                .map(|c| {
                    c.bands
                        .iter()
                        .map(|b| b.lower_db.unwrap_or(f64::NAN))
                        .collect()
                })
                .unwrap_or_default();
            let upper: Vec<f64> = report
                .channels
                .iter()
                .find(|c| c.channel == sr.sensor_id)
                .map(|c| {
                    c.bands
                        .iter()
                        .map(|b| b.upper_db.unwrap_or(f64::NAN))
                        .collect()
                })
                .unwrap_or_default();
            let pred: Vec<f64> = sr
                .predicted_psd
                .iter()
                .map(|v| v.unwrap_or(f64::NAN))
                .collect();
            out.push(Output::Measured(PsdBands {
                header: stamp(at),
                passage_id: p.msg.passage_id.clone(),
                channel: sr.sensor_id.clone(),
                band_centre_hz: sr.band_centre_hz.clone(),
                band_lower_hz: sr.band_lower_hz.clone(),
                band_upper_hz: sr.band_upper_hz.clone(),
                predicted_psd: pred.clone(),
                lower_psd: pred
                    .iter()
                    .zip(&lower)
                    .map(|(p, l)| p * 10f64.powf(l / 10.0))
                    .collect(),
                upper_psd: pred
                    .iter()
                    .zip(&upper)
                    .map(|(p, u)| p * 10f64.powf(u / 10.0))
                    .collect(),
                measured_psd: sr.measured_psd.clone(),
            }));
            out.push(Output::Deviation(SpectrumDeviation {
                header: stamp(at),
                passage_id: p.msg.passage_id.clone(),
                sensor_id: sr.sensor_id.clone(),
                band_centre_hz: sr.band_centre_hz.clone(),
                band_lower_hz: sr.band_lower_hz.clone(),
                band_upper_hz: sr.band_upper_hz.clone(),
                measured_psd: sr.measured_psd.clone(),
                predicted_psd: pred,
                ratio_db: sr.ratio_db.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
                lower_bound_db: lower,
                upper_bound_db: upper,
                flag: sr.flag.iter().map(|f| flag_u8(*f)).collect(),
                severity: sr.severity.iter().map(|s| sev_u8(*s)).collect(),
                n_tested: sr.n_tested as u32,
                n_flagged: sr.n_flagged as u32,
                verdict: sev_u8(sr.verdict),
            }));
        }
        let verdict = if sensors.is_empty() {
            Severity::Warn
        } else {
            report.severity
        };
        self.summary.passages_evaluated += 1;
        *self
            .summary
            .verdicts
            .entry(severity_name(verdict).to_string())
            .or_default() += 1;
        self.results.push(PassageResult {
            passage_id: p.msg.passage_id.clone(),
            train_id: p.msg.train_id.clone(),
            speed_mps: p.msg.speed_mps,
            start_ns: t0,
            end_ns: t1,
            evaluated_at_ns: at,
            track: p.track,
            verdict,
            sensors,
            missing_sensors: missing,
            report,
            predicted_freq_hz: p.freq,
            predicted_psd: p.psd,
        });
        out.push(Output::Diagnostics(self.diagnostics()));
    }

    fn evaluate_sensor(
        &self,
        id: &str,
        t0: i64,
        t1: i64,
        freq: &[f64],
        psd: &[f64],
    ) -> Option<(crate::spectra::ChannelReport, SensorResult)> {
        let st = &self.sensors[id];
        let mut stream: Option<(WelchStream, f64)> = None;
        for b in &st.blocks {
            let fs = b.sample_rate_hz;
            let b0 = b.header.stamp.to_nanos();
            let n = b.samples_mps2.len();
            let dt_ns = 1e9 / fs;
            let b_end = b0 as f64 + n as f64 * dt_ns;
            if b_end <= t0 as f64 || b0 > t1 {
                continue;
            }
            // Samples k with t0 ≤ b0 + k dt ≤ t1.
            let k0 = (((t0 - b0) as f64 / dt_ns).ceil().max(0.0)) as usize;
            let k1 = ((((t1 - b0) as f64 / dt_ns).floor() + 1.0).max(0.0) as usize).min(n);
            if k0 >= k1 {
                continue;
            }
            if stream
                .as_ref()
                .is_some_and(|(_, r)| (fs / *r - 1.0).abs() > SAME_RATE_TOLERANCE)
            {
                // Rate change inside a passage: keep the first rate only.
                continue;
            }
            if stream.is_none() {
                let s =
                    WelchStream::new(fs, self.spectra.welch.clone(), self.spectra.quality.clone())
                        .ok()?;
                stream = Some((s, fs));
            }
            let (s, _) = stream.as_mut()?;
            let samples: Vec<f64> = b.samples_mps2[k0..k1].iter().map(|&x| x as f64).collect();
            let start_s = ((b0 - t0) as f64 + k0 as f64 * dt_ns) * 1e-9;
            // Sequence numbers are only consistent for whole blocks: pass them only then.
            let seq = (k0 == 0).then_some(b.sequence);
            let _ = s.push_block(
                &samples,
                BlockMeta {
                    seq,
                    start_time_s: Some(start_s),
                },
            );
        }
        let (s, fs) = stream?;
        let est = s.estimate().ok()?;
        let dev = &self.spectra.deviation;
        let bs = est.band_spectrum(
            self.spectra.band_kind,
            dev.min_freq_hz.max(self.cfg.grid.fmin_hz),
            fs / 2.0,
        );
        if bs.bands.is_empty() {
            return None;
        }
        let pred = predicted_band_mean_squares(freq, psd, &bs);
        let ch = evaluate_channel(id, &bs, &pred, fs, dev).ok()?;
        let sr = SensorResult {
            sensor_id: id.to_string(),
            sample_rate_hz: fs,
            samples: s.samples_received(),
            segments: est.n_segments,
            gaps: s.n_gaps(),
            verdict: ch.severity,
            n_tested: ch.n_tested,
            n_flagged: ch.n_flagged,
            band_label: bs.bands.iter().map(|b| b.band.label.clone()).collect(),
            band_centre_hz: bs.bands.iter().map(|b| b.band.center_hz).collect(),
            band_lower_hz: bs.bands.iter().map(|b| b.band.lower_hz).collect(),
            band_upper_hz: bs.bands.iter().map(|b| b.band.upper_hz).collect(),
            measured_psd: bs.bands.iter().map(|b| b.psd).collect(),
            predicted_psd: ch.bands.iter().map(|b| b.predicted_psd).collect(),
            ratio_db: ch.bands.iter().map(|b| b.ratio_db).collect(),
            flag: ch.bands.iter().map(|b| b.flag).collect(),
            severity: ch.bands.iter().map(|b| b.severity).collect(),
            welch_freq_hz: est.freq_hz.clone(),
            welch_psd: est.psd.clone(),
        };
        Some((ch, sr))
    }

    fn prune(&mut self) {
        let keep_ns = (self.cfg.retention_s * 1e9) as i64;
        let mut horizon = self.now_ns as i64 - keep_ns;
        for p in &self.pending {
            horizon = horizon.min(p.msg.passage_start.to_nanos());
        }
        for st in self.sensors.values_mut() {
            while let Some(b) = st.blocks.front() {
                let end = b.header.stamp.to_nanos() as f64
                    + b.samples_mps2.len() as f64 * 1e9 / b.sample_rate_hz;
                if end < horizon as f64 {
                    st.blocks.pop_front();
                } else {
                    break;
                }
            }
        }
    }

    /// Current diagnostics: one status per sensor, one for the input.
    pub fn diagnostics(&self) -> DiagnosticArray {
        let timeout = (self.cfg.stale_timeout_s * 1e9) as u64;
        let mut status = Vec::new();
        for (id, st) in &self.sensors {
            let silent = st
                .last_log_ns
                .is_none_or(|t| self.now_ns.saturating_sub(t) > timeout);
            let (level, message) = if silent {
                (
                    DiagnosticStatus::STALE,
                    format!("no data for more than {} s", self.cfg.stale_timeout_s),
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
                    Some(Severity::Ok) => {
                        (DiagnosticStatus::OK, "last passage consistent".to_string())
                    }
                    None => (DiagnosticStatus::OK, "receiving".to_string()),
                }
            };
            let mut values = vec![KeyValue {
                key: "last_verdict".into(),
                value: st.last_verdict.map_or("none", severity_name).into(),
            }];
            values.extend(st.bad.iter().map(|(k, v)| KeyValue {
                key: format!("bad.{}", k.name()),
                value: v.to_string(),
            }));
            status.push(DiagnosticStatus {
                level,
                name: format!("symtrack_monitor: {id}"),
                message,
                hardware_id: id.clone(),
                values,
            });
        }
        let n_bad: u64 = self.bad.values().sum();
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
            values: self
                .bad
                .iter()
                .map(|(k, v)| KeyValue {
                    key: k.name().into(),
                    value: v.to_string(),
                })
                .collect(),
        });
        DiagnosticArray {
            header: stamp(self.now_ns),
            status,
        }
    }
}

/// Parses an irregularity class (`aar1`…`aar6`, `german_low`, `german_high`).
pub fn parse_class(class: &str) -> Option<Spectrum> {
    match class {
        "german_low" => Some(Spectrum::GermanLow),
        "german_high" => Some(Spectrum::GermanHigh),
        c => {
            let g: u8 = c.strip_prefix("aar")?.parse().ok()?;
            (1..=6)
                .contains(&g)
                .then_some(Spectrum::Aar { grade: g as _ })
        }
    }
}

/// Decodes a bag message on a known type into an [`Event`]; `Ok(None)` for other types.
pub fn decode_event(type_name: &str, data: &[u8]) -> Result<Option<Event>, crate::msgs::CdrError> {
    use crate::msgs::RosMessage;
    Ok(Some(match type_name {
        AccelerationBlock::TYPE_NAME => Event::Block(AccelerationBlock::from_cdr(data)?),
        TrainPassage::TYPE_NAME => Event::Passage(TrainPassage::from_cdr(data)?),
        TrackState::TYPE_NAME => Event::Track(TrackState::from_cdr(data)?),
        _ => return Ok(None),
    }))
}
