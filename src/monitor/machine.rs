//! The monitoring state machine: track state → predictions at passage start, buffered blocks →
//! measured spectra at passage end, the deviation rule with persistence, diagnostics.

use super::compare::{compare_bands, compare_spectrum, predict_band};
use super::config::{MonitorConfig, TrackModel};
use super::error::MonitorError;
use super::events::{BadCause, Event, MAX_LOG_TIME_NS, MAX_SPEED_MPS};
use super::identify::{IdentificationStage, PassageIdentification};
use super::imu::MAX_BLOCK_SAMPLES;
use super::outputs::{
    Output, SensorBands, SensorHealth, TrackHealth, diagnostics, passage_end_messages,
    predicted_bands, track_state_estimate,
};
use super::results::{MonitorSummary, PassageResult, SensorResult};
use super::track_state::{TrackCondition, parse_class};
use super::wayside::{self as ws, WaysidePending};
use super::window::{SAME_RATE_TOLERANCE, passage_stream};
use crate::model::track::Track;
use crate::msgs::{AccelerationBlock, DiagnosticArray, TrackState, TrainPassage};
use crate::predict::wayside::{Consist, PreparedTrain, WaysideError};
use crate::predict::{
    EngineInputs, PredictError, PreparedTrack, predict, predict_prepared, response,
};
use crate::spectra::{
    ChannelReport, PersistenceTracker, Severity, SpectraConfig, bands_between, evaluate_passage,
};
use std::collections::{BTreeMap, VecDeque};

/// A passage waiting for its end: the message, the track state at its start and the
/// predictions made then (vehicle frame; pass-by per fixed wayside sensor, `None` where it
/// failed).
struct Pending {
    msg: TrainPassage,
    track: TrackCondition,
    /// Section id of the track state at the passage's start.
    section_id: String,
    freq: Vec<f64>,
    psd: Vec<f64>,
    wayside: BTreeMap<String, Option<WaysidePending>>,
    /// Earliest stamp any sensor's interval needs (ns): blocks before it may be pruned.
    first_needed_ns: i64,
    /// Latest stamp any sensor's interval reaches (ns): the passage is due this plus
    /// `finalize_delay_s`.
    last_needed_ns: i64,
}

#[derive(Default)]
struct SensorState {
    blocks: VecDeque<AccelerationBlock>,
    /// End (ns, f64) of the latest-ending buffered block, and whether some block ends before
    /// a block buffered earlier (out-of-order stamps): then pruning scans the whole queue,
    /// not only its front.
    latest_end_ns: f64,
    unordered: bool,
    last_log_ns: Option<u64>,
    last_verdict: Option<Severity>,
    bad: BTreeMap<BadCause, u64>,
    last_rate_hz: Option<f64>,
}

/// The monitoring state machine. Deterministic: outputs depend only on the event sequence and
/// its log times (no wall clock, no hash-map order, no threads).
pub struct Monitor {
    model: TrackModel,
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
    /// Receptance tables of the fixed wayside sensors, each with the track it was built for
    /// (built with `prepared`, once per track state and sensor).
    wayside_prepared: BTreeMap<String, ws::Prepared>,
    /// The track part on the wayside grid (`cfg.wayside_grid`), built with them.
    wayside_track: Option<(Track, Result<PreparedTrack, PredictError>)>,
    /// The contact-force matrices of the trains seen on that track, keyed by the track, the
    /// number of cars and the car spacing (m; 0 for one car): one car is a copy of
    /// `wayside_track`'s rows, more cars the coupled 4N×4N solve. Built from the geometry
    /// alone (the wheel loads are set per passage), each once per track state; at most
    /// [`MAX_CACHED_TRAINS`] entries and [`MAX_TRAIN_BYTES`] of matrices in all, the oldest
    /// dropped first. A failed preparation is kept like the others.
    wayside_trains: Vec<TrainCache>,
    /// The identification stage (`cfg.identification.enabled`), holding the track-state grid
    /// of the declared state; prepared with the first identified passage (its sample rate)
    /// and again in `prepare` when the track state changes.
    identification: Option<IdentificationStage>,
    /// Section id of the latest `TrackState` (`""` before any).
    section_id: String,
    /// The last identified passage (id, identification), for the diagnostics.
    /// Section, passage id and identification of the last identified passage.
    last_identified: Option<(String, String, PassageIdentification)>,
}

/// See [`Monitor::wayside_trains`](Monitor).
type TrainCache = (Track, usize, f64, Result<PreparedTrain, WaysideError>);

/// The predicted response identification requires (the grid's sensor row is the rail at the
/// sensor).
const IDENTIFIED_OUTPUT: &str = "rail_sensor_accel";

/// Most train preparations kept at once (distinct consists on one track state).
const MAX_CACHED_TRAINS: usize = 4;

/// Largest contact-force matrix store of one train, and of all kept trains together (bytes):
/// 16 B per complex entry, (4N)² per grid frequency — 512 MiB is a 29-car train on 2400
/// frequencies. A passage whose train would need more is counted `prediction_failed`.
const MAX_TRAIN_BYTES: usize = 512 << 20;

impl Monitor {
    /// A monitor predicting with `model`, judging with `spectra`.
    pub fn new(
        model: TrackModel,
        spectra: SpectraConfig,
        cfg: MonitorConfig,
    ) -> Result<Monitor, MonitorError> {
        spectra.validate()?;
        if cfg.sensors.is_empty() {
            return Err(MonitorError::invalid(
                "sensors",
                "[]",
                "at least one sensor id",
            ));
        }
        if response(&cfg.output).is_none() {
            return Err(MonitorError::invalid(
                "output",
                &cfg.output,
                "a prediction output (see `symtrack predict --help`)",
            ));
        }
        cfg.wayside_table
            .validate()
            .map_err(|e| MonitorError::invalid("wayside", e, "valid receptance-table settings"))?;
        for (id, w) in &cfg.wayside {
            let bad = |e: &dyn std::fmt::Display| {
                MonitorError::invalid(format!("wayside.{id}"), e, "a valid fixed-sensor setup")
            };
            w.sensor.validate().map_err(|e| bad(&e))?;
            w.interval.validate().map_err(|e| bad(&e))?;
            ws::settings(w, w.sample_rate_hz, &spectra, &cfg.comparison)
                .validate()
                .map_err(|e| bad(&e))?;
            if !cfg
                .wayside_table
                .points_per_span
                .is_multiple_of(w.time_samples_per_span)
            {
                return Err(MonitorError::invalid(
                    format!("wayside.{id}.time_samples_per_span"),
                    w.time_samples_per_span,
                    format!(
                        "must divide points_per_span = {}",
                        cfg.wayside_table.points_per_span
                    ),
                ));
            }
        }
        if cfg.identification.enabled {
            cfg.identification
                .validate()
                .map_err(|e| e.within("identification"))?;
            if cfg.output != IDENTIFIED_OUTPUT {
                return Err(MonitorError::invalid(
                    "output",
                    &cfg.output,
                    format!(
                        "must be {IDENTIFIED_OUTPUT} with identification enabled (the track-state grid models the rail at the sensor)"
                    ),
                ));
            }
        }
        let identification = cfg
            .identification
            .enabled
            .then(|| IdentificationStage::new(cfg.identification.clone()));
        let tracker = PersistenceTracker::new(spectra.deviation.persistence.clone())?;
        let track = TrackCondition {
            generator: model.inputs.track.generator.is_some(),
            pad_temperature_c: None,
            irregularity_class: String::new(),
        };
        let sensors = cfg
            .sensors
            .iter()
            .map(|s| (s.clone(), SensorState::default()))
            .collect();
        Ok(Monitor {
            model,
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
            wayside_prepared: BTreeMap::new(),
            wayside_track: None,
            wayside_trains: Vec::new(),
            identification,
            section_id: String::new(),
            last_identified: None,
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
    ///
    /// A log time ≥ [`MAX_LOG_TIME_NS`] (2^63 ns) is counted as [`BadCause::BadLogTime`] and
    /// the event dropped: every time below is then < 2^63 and fits the signed stamps.
    pub fn handle(&mut self, event: Event, log_time_ns: u64) -> Vec<Output> {
        if log_time_ns >= MAX_LOG_TIME_NS {
            let sensor = match &event {
                Event::Block(b) => Some(b.sensor_id.clone()),
                _ => None,
            };
            self.count_bad(BadCause::BadLogTime, sensor.as_deref());
            return Vec::new();
        }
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

    /// Blocks buffered over all sensors (bounded by `retention_s`, the pending passages and
    /// the stamp limits).
    pub fn buffered_blocks(&self) -> usize {
        self.sensors.values().map(|s| s.blocks.len()).sum()
    }

    /// Passages waiting for evaluation (at most `limits.max_pending_passages`).
    pub fn pending_passages(&self) -> usize {
        self.pending.len()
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
        self.section_id = t.section_id;
        let has_table = self.model.inputs.track.pad.temperature.is_some();
        self.track.pad_temperature_c =
            (has_table && t.pad_temperature_c.is_finite()).then_some(t.pad_temperature_c);
        // Re-prepare now (track-state messages are rare) so the next passage only pays the
        // per-speed part.
        self.prepare();
    }

    /// Computes the speed-independent part of the prediction (track receptances, vehicle
    /// condensation, and the receptance table of every fixed wayside sensor monitored) for
    /// the current track state unless it is already there. Passages call it lazily; the live
    /// node calls it at start-up and on a track change on its pipeline thread, so passages
    /// only pay the per-speed part. Outputs do not depend on when it runs.
    pub fn prepare(&mut self) {
        let inputs = self.inputs();
        if self
            .prepared
            .as_ref()
            .is_none_or(|(t, _)| *t != inputs.track)
        {
            let prepared = PreparedTrack::new(&inputs, &self.cfg.grid);
            self.prepared = Some((inputs.track.clone(), prepared));
        }
        let monitored = self
            .cfg
            .wayside
            .keys()
            .any(|id| self.sensors.contains_key(id));
        if monitored
            && self
                .wayside_track
                .as_ref()
                .is_none_or(|(t, _)| *t != inputs.track)
        {
            let prepared = PreparedTrack::new(&inputs, &self.cfg.wayside_grid);
            self.wayside_track = Some((inputs.track.clone(), prepared));
        }
        if monitored {
            let consist = self.cfg.consist.clone();
            self.ensure_train(&inputs, &consist);
        }
        if let Some(stage) = self.identification.as_mut()
            && let Some(fs) = stage.prepared_rate_hz()
        {
            let spec = stage.settings().grid_spec(
                fs,
                &self.spectra.welch,
                inputs.sensor_offset_m,
                self.model.installed_generator,
                &self.cfg.comparison,
            );
            stage.prepare(&inputs, &spec);
        }
        for (id, setup) in &self.cfg.wayside {
            if !self.sensors.contains_key(id) {
                continue;
            }
            if self
                .wayside_prepared
                .get(id)
                .is_none_or(|(t, _)| *t != inputs.track)
            {
                let p = ws::prepare(
                    &inputs.track,
                    setup,
                    &self.cfg.wayside_grid,
                    &self.cfg.wayside_table,
                );
                self.wayside_prepared.insert(id.clone(), p);
            }
        }
    }

    /// Whether sensor `id` is judged as a fixed wayside sensor (pass-by prediction) rather
    /// than with the vehicle-frame response.
    pub fn is_wayside(&self, id: &str) -> bool {
        self.cfg.wayside.contains_key(id)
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
        } else if b.samples_mps2.len() > MAX_BLOCK_SAMPLES
            || b.samples_mps2.len() as f64 / b.sample_rate_hz > self.cfg.limits.max_block_s
        {
            Some(BadCause::BlockTooLong)
        } else if !within_skew(
            b.header.stamp.to_nanos(),
            b.header.stamp.to_nanos(),
            self.now_ns,
            self.cfg.limits.max_stamp_skew_s,
        ) {
            Some(BadCause::StampOutOfRange)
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
        let end = block_end_ns(&b);
        if end < state.latest_end_ns {
            state.unordered = true;
        }
        state.latest_end_ns = state.latest_end_ns.max(end);
        state.blocks.push_back(b);
    }

    /// The engine inputs of the current track state: the configured model with the
    /// generator as the track state says, the pad at the reported temperature (when a table
    /// is configured) and the reported irregularity class.
    fn inputs(&self) -> EngineInputs {
        self.inputs_for(&self.track)
    }

    /// The engine inputs of track state `track` (see [`Monitor::inputs`]).
    fn inputs_for(&self, track: &TrackCondition) -> EngineInputs {
        let mut inputs = self.model.inputs.clone();
        inputs.track.generator = track.generator.then_some(self.model.installed_generator);
        if let (Some(t), Some(table)) = (
            track.pad_temperature_c,
            inputs.track.pad.temperature.as_mut(),
        ) {
            table.temperature_c = t;
        }
        if let Some(s) = parse_class(&track.irregularity_class) {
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
        let (start, end) = (p.passage_start.to_nanos(), p.passage_end.to_nanos());
        if end < start {
            self.count_bad(BadCause::EndBeforeStart, None);
            return;
        }
        let lim = &self.cfg.limits;
        if !within_skew(start, end, self.now_ns, lim.max_stamp_skew_s) {
            self.count_bad(BadCause::StampOutOfRange, None);
            return;
        }
        if (end - start) as f64 > lim.max_passage_s * 1e9 {
            self.count_bad(BadCause::PassageTooLong, None);
            return;
        }
        if self.pending.len() >= lim.max_pending_passages {
            self.count_bad(BadCause::TooManyPendingPassages, None);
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
        let wayside = self.predict_wayside(&p, &inputs);
        let dev = &self.spectra.deviation;
        let cmp = &self.cfg.comparison;
        let margin = 10f64.powf(dev.model_margin_db / 10.0);
        for (id, st) in &self.sensors {
            if let Some(w) = wayside.get(id) {
                // The pass-by prediction's own bands (none where it failed).
                let bands: Vec<_> = w.as_ref().map_or(Vec::new(), |w| {
                    bands_between(
                        self.spectra.band_kind,
                        dev.min_freq_hz.max(cmp.model_fmin_hz),
                        (w.sample_rate_hz / 2.0).min(cmp.model_fmax_hz),
                    )
                });
                let band_psd: Vec<f64> = bands
                    .iter()
                    .map(|b| {
                        w.as_ref()
                            .and_then(|w| {
                                w.bands.iter().find(|x| {
                                    (x.center_hz - b.center_hz).abs() <= 1e-9 * b.center_hz
                                })
                            })
                            .and_then(|x| x.mean_square)
                            .map_or(f64::NAN, |ms| ms / b.width_hz())
                    })
                    .collect();
                out.push(Output::Predicted(predicted_bands(
                    self.now_ns,
                    &p.passage_id,
                    id,
                    &bands,
                    &band_psd,
                    margin,
                )));
                continue;
            }
            // The bands the comparison will form for this sensor (its last sample rate; the
            // grid's upper end before any block arrived).
            let fmax = st.last_rate_hz.map_or(self.cfg.grid.fmax_hz, |r| r / 2.0);
            let bands = bands_between(
                self.spectra.band_kind,
                dev.min_freq_hz.max(cmp.model_fmin_hz),
                fmax.min(cmp.model_fmax_hz),
            );
            let band_psd: Vec<f64> = bands
                .iter()
                .map(|b| {
                    predict_band(&freq, &psd, b, cmp)
                        .0
                        .map_or(f64::NAN, |ms| ms / b.width_hz())
                })
                .collect();
            out.push(Output::Predicted(predicted_bands(
                self.now_ns,
                &p.passage_id,
                id,
                &bands,
                &band_psd,
                margin,
            )));
        }
        let (mut first, mut last) = (start, end);
        for w in wayside.values().flatten() {
            first = first.min(w.t0_ns);
            last = last.max(w.t1_ns);
        }
        self.pending.push(Pending {
            msg: p,
            track: self.track.clone(),
            section_id: self.section_id.clone(),
            freq,
            psd,
            wayside,
            first_needed_ns: first,
            last_needed_ns: last,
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
                    all || p.last_needed_ns.saturating_add(delay) <= self.now_ns as i64
                })
                .min_by_key(|(i, p)| (p.last_needed_ns, *i))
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
        let at = p
            .last_needed_ns
            .saturating_add((self.cfg.finalize_delay_s * 1e9) as i64)
            .max(0) as u64;
        let dev = self.spectra.deviation.clone();
        let mut channels = Vec::new();
        let mut sensors = Vec::new();
        let mut missing = Vec::new();
        let ids: Vec<String> = self.sensors.keys().cloned().collect();
        for id in ids {
            let (evaluated, refused) = match p.wayside.get(&id) {
                Some(w) => self.evaluate_wayside(&id, w.as_ref()),
                None => self.evaluate_sensor(&id, t0, t1, &p.freq, &p.psd),
            };
            for _ in 0..refused {
                self.count_bad(BadCause::BlockOutOfOrder, Some(&id));
            }
            match evaluated {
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
            let channel = report.channels.iter().find(|c| c.channel == sr.sensor_id);
            let bound = |pick: fn(&crate::spectra::BandDeviation) -> Option<f64>| -> Vec<f64> {
                channel
                    .map(|c| {
                        c.bands
                            .iter()
                            .map(|b| pick(b).unwrap_or(f64::NAN))
                            .collect()
                    })
                    .unwrap_or_default()
            };
            out.extend(passage_end_messages(
                at,
                &p.msg.passage_id,
                SensorBands {
                    sensor_id: &sr.sensor_id,
                    centre_hz: &sr.band_centre_hz,
                    lower_hz: &sr.band_lower_hz,
                    upper_hz: &sr.band_upper_hz,
                    measured_psd: &sr.measured_psd,
                    predicted_psd: sr
                        .predicted_psd
                        .iter()
                        .map(|v| v.unwrap_or(f64::NAN))
                        .collect(),
                    ratio_db: sr.ratio_db.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
                    lower_db: bound(|b| b.lower_db),
                    upper_db: bound(|b| b.upper_db),
                    flag: &sr.flag,
                    severity: &sr.severity,
                    n_tested: sr.n_tested,
                    n_flagged: sr.n_flagged,
                    verdict: sr.verdict,
                },
            ));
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
            .entry(verdict.name().to_string())
            .or_default() += 1;
        let mut result = PassageResult {
            passage_id: p.msg.passage_id.clone(),
            train_id: p.msg.train_id.clone(),
            speed_mps: p.msg.speed_mps,
            direction: p.msg.direction,
            start_ns: t0,
            end_ns: t1,
            evaluated_at_ns: at,
            track: p.track,
            verdict,
            sensors,
            missing_sensors: missing,
            report,
            identification: None,
            predicted_freq_hz: p.freq,
            predicted_psd: p.psd,
        };
        let base = self
            .identification
            .is_some()
            .then(|| self.inputs_for(&result.track));
        if let (Some(stage), Some(base)) = (self.identification.as_mut(), base) {
            let wayside = &self.cfg.wayside;
            let excluded = |id: &str| {
                wayside.contains_key(id).then(|| {
                    "fixed wayside sensor (the track-state grid models the vehicle-frame response)"
                        .to_string()
                })
            };
            let id = stage.identify(
                &base,
                self.model.installed_generator,
                &result,
                &self.spectra.welch,
                &self.cfg.comparison,
                &excluded,
            );
            out.push(Output::TrackStateEstimate(track_state_estimate(
                at,
                &p.section_id,
                &result.passage_id,
                &id,
            )));
            self.last_identified =
                Some((p.section_id.clone(), result.passage_id.clone(), id.clone()));
            result.identification = Some(id);
        }
        self.results.push(result);
        if let Some(max) = self.cfg.max_retained_results {
            let excess = self.results.len().saturating_sub(max);
            self.results.drain(..excess);
        }
        out.push(Output::Diagnostics(self.diagnostics()));
    }

    fn evaluate_sensor(
        &self,
        id: &str,
        t0: i64,
        t1: i64,
        freq: &[f64],
        psd: &[f64],
    ) -> (Option<(ChannelReport, SensorResult)>, u64) {
        let Some((s, fs, refused)) =
            passage_stream(&self.sensors[id].blocks, t0, t1, &self.spectra)
        else {
            return (None, 0);
        };
        let result = s.estimate().ok().and_then(|est| {
            let c = compare_spectrum(id, &est, fs, freq, psd, &self.spectra, &self.cfg.comparison)
                .ok()?;
            Some(sensor_result(id, &s, &est, fs, c))
        });
        (result, refused)
    }

    /// A fixed wayside sensor over its own interval against its pass-by prediction (`None`:
    /// the prediction failed). A passage whose blocks have another rate than the prediction
    /// was made for is counted [`BadCause::SampleRateMismatch`] and not judged.
    fn evaluate_wayside(
        &mut self,
        id: &str,
        w: Option<&WaysidePending>,
    ) -> (Option<(ChannelReport, SensorResult)>, u64) {
        let Some(w) = w else { return (None, 0) };
        let Some((s, fs, refused)) =
            passage_stream(&self.sensors[id].blocks, w.t0_ns, w.t1_ns, &self.spectra)
        else {
            return (None, 0);
        };
        if (fs / w.sample_rate_hz - 1.0).abs() > SAME_RATE_TOLERANCE {
            self.count_bad(BadCause::SampleRateMismatch, Some(id));
            return (None, refused);
        }
        let result = s.estimate().ok().and_then(|est| {
            let c =
                compare_bands(id, &est, fs, &w.bands, &self.spectra, &self.cfg.comparison).ok()?;
            Some(sensor_result(id, &s, &est, fs, c))
        });
        (result, refused)
    }

    /// The index in `wayside_trains` of the preparation of `consist`'s cars and spacing on
    /// the current track, built (without wheel loads) unless it is there; `None` when the
    /// train's matrices would exceed [`MAX_TRAIN_BYTES`].
    fn ensure_train(&mut self, inputs: &EngineInputs, consist: &Consist) -> Option<usize> {
        let spacing = if consist.cars == 1 {
            0.0
        } else {
            consist.car_spacing_m
        };
        self.wayside_trains.retain(|(t, ..)| *t == inputs.track);
        if let Some(i) = self
            .wayside_trains
            .iter()
            .position(|(_, cars, sp, _)| *cars == consist.cars && *sp == spacing)
        {
            return Some(i);
        }
        let n = consist.wheel_count();
        let bytes = |points: usize| points.max(2).saturating_mul(n * n).saturating_mul(16);
        if bytes(self.cfg.wayside_grid.points) > MAX_TRAIN_BYTES {
            return None;
        }
        let geometry = Consist {
            wheel_loads_n: None,
            ..consist.clone()
        };
        let train = match &self.wayside_track {
            Some((t, Ok(track))) if *t == inputs.track && consist.cars == 1 => {
                PreparedTrain::from_track(track, inputs, &geometry)
            }
            Some((t, Err(e))) if *t == inputs.track => Err(WaysideError::Predict(e.clone())),
            _ => PreparedTrain::new(inputs, &geometry, &self.cfg.wayside_grid),
        };
        self.wayside_trains
            .push((inputs.track.clone(), consist.cars, spacing, train));
        let stored = |c: &TrainCache| c.3.as_ref().map_or(0, |t| t.t.len() * 16);
        while self.wayside_trains.len() > 1
            && (self.wayside_trains.len() > MAX_CACHED_TRAINS
                || self.wayside_trains.iter().map(stored).sum::<usize>() > MAX_TRAIN_BYTES)
        {
            let _ = self.wayside_trains.remove(0);
        }
        Some(self.wayside_trains.len() - 1)
    }

    /// The pass-by prediction of every monitored fixed wayside sensor for passage `p`, at the
    /// sensor's last seen sample rate (its configured one before any block), for the
    /// passage's train: the cars and static loads of its axle loads when it has them
    /// ([`Consist::from_passage`]), else the configured consist. A failure (also a train the
    /// parameter file cannot describe) is counted [`BadCause::PredictionFailed`] per sensor
    /// and the sensor left unjudged in that passage.
    fn predict_wayside(
        &mut self,
        p: &TrainPassage,
        inputs: &EngineInputs,
    ) -> BTreeMap<String, Option<WaysidePending>> {
        let mut out = BTreeMap::new();
        if self.cfg.wayside.is_empty() {
            return out;
        }
        // The passage's train: its geometry prepared (or found), its wheel loads set; any
        // failure leaves `train` None and every sensor unjudged.
        let mut train_at = None;
        if let Ok(c) = Consist::from_passage(p, &self.cfg.consist)
            && let Some(i) = self.ensure_train(inputs, &c)
            && let (_, _, _, Ok(t)) = &mut self.wayside_trains[i]
            && t.set_wheel_loads(c.wheel_loads_n.clone()).is_ok()
        {
            train_at = Some(i);
        }
        let train = train_at.and_then(|i| self.wayside_trains[i].3.as_ref().ok());
        let first = ws::first_chainage_m(
            self.cfg
                .wayside
                .iter()
                .filter(|(id, _)| self.sensors.contains_key(*id))
                .map(|(_, w)| w.sensor.chainage_m),
            p.direction,
        );
        let mut failed = 0;
        for (id, setup) in &self.cfg.wayside {
            let Some(st) = self.sensors.get(id) else {
                continue;
            };
            let pending = match (train, self.wayside_prepared.get(id)) {
                (Some(train), Some((_, Ok(sensor)))) => ws::predict(
                    &ws::Request {
                        train,
                        sensor,
                        setup,
                        inputs,
                        passage: p,
                        first_chainage_m: first,
                        sample_rate_hz: st.last_rate_hz.unwrap_or(setup.sample_rate_hz),
                        max_offset_s: self.cfg.limits.max_passage_s,
                    },
                    &self.spectra,
                    &self.cfg.comparison,
                ),
                _ => None,
            };
            failed += usize::from(pending.is_none());
            out.insert(id.clone(), pending);
        }
        for _ in 0..failed {
            self.count_bad(BadCause::PredictionFailed, None);
        }
        out
    }
}

/// The report of one judged sensor.
fn sensor_result(
    id: &str,
    s: &crate::spectra::WelchStream,
    est: &crate::spectra::WelchEstimate,
    fs: f64,
    c: crate::monitor::SpectrumComparison,
) -> (ChannelReport, SensorResult) {
    {
        let (bs, ch) = (c.measured, c.channel);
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
        (ch, sr)
    }
}

impl Monitor {
    /// Drops the blocks that end before the horizon: `retention_s` before now, or the start
    /// of the earliest pending passage if that is earlier. Blocks arrive roughly in stamp
    /// order, so normally only the queue's front is looked at; once a block ended before one
    /// buffered earlier (a future stamp, a reordered sensor) the whole queue is scanned until
    /// it is in order again, so one odd stamp cannot stop pruning.
    fn prune(&mut self) {
        let keep_ns = (self.cfg.retention_s * 1e9) as i64;
        // now_ns < 2^63 and keep_ns ≥ 0: no overflow; pending starts are within the stamp
        // limits of now.
        let mut horizon = (self.now_ns as i64).saturating_sub(keep_ns);
        for p in &self.pending {
            horizon = horizon.min(p.first_needed_ns);
        }
        let horizon = horizon as f64;
        for st in self.sensors.values_mut() {
            while st.blocks.front().is_some_and(|b| block_end_ns(b) < horizon) {
                st.blocks.pop_front();
            }
            if st.unordered {
                st.blocks.retain(|b| block_end_ns(b) >= horizon);
                let mut latest = f64::NEG_INFINITY;
                st.unordered = false;
                for b in &st.blocks {
                    let end = block_end_ns(b);
                    st.unordered |= end < latest;
                    latest = latest.max(end);
                }
                st.latest_end_ns = latest;
            }
            if st.blocks.is_empty() {
                st.latest_end_ns = f64::NEG_INFINITY;
            }
        }
    }

    /// Current diagnostics: one status per sensor, one for the input.
    pub fn diagnostics(&self) -> DiagnosticArray {
        let timeout = (self.cfg.stale_timeout_s * 1e9) as u64;
        diagnostics(
            self.now_ns,
            self.cfg.stale_timeout_s,
            self.sensors.iter().map(|(id, st)| SensorHealth {
                sensor_id: id,
                silent: st
                    .last_log_ns
                    .is_none_or(|t| self.now_ns.saturating_sub(t) > timeout),
                last_verdict: st.last_verdict,
                bad: &st.bad,
            }),
            &self.bad,
            // Named after the section of the passage it reports (a later TrackState may
            // have moved to a section not identified yet).
            self.identification.as_ref().map(|_| TrackHealth {
                section_id: self
                    .last_identified
                    .as_ref()
                    .map_or(&self.section_id, |(section, _, _)| section),
                last: self
                    .last_identified
                    .as_ref()
                    .map(|(_, pid, id)| (pid.as_str(), id)),
            }),
        )
    }
}

/// End of a block's time base (ns since the epoch, f64): first stamp + samples / rate.
fn block_end_ns(b: &AccelerationBlock) -> f64 {
    b.header.stamp.to_nanos() as f64 + b.samples_mps2.len() as f64 * 1e9 / b.sample_rate_hz
}

/// The stamp interval `[start_ns, end_ns]` comes within `skew_s` of the log time `now_ns`
/// (start ≤ now + skew and end ≥ now − skew). i128: no overflow whatever the stamps.
fn within_skew(start_ns: i64, end_ns: i64, now_ns: u64, skew_s: f64) -> bool {
    let skew = (skew_s * 1e9) as i128;
    let now = now_ns as i128;
    start_ns as i128 <= now + skew && end_ns as i128 >= now - skew
}
