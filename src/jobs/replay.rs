//! `symtrack replay`: recorded bags through the monitoring pipeline ([`crate::monitor`]) —
//! the same [`Pipeline`] the live node runs, fed by the bags' messages with their log times.
//! The outcome holds the per-passage results, the summary, the damage the reader skipped and
//! (on request) every message for a new bag; the document is `replay --report`'s.

use super::JobError;
use crate::bag::{BagReader, FileDamage, MessagesLost, ReadOptions};
use crate::config::LoadedParams;
use crate::monitor::{Emitted, Monitor, PassageResult, Pipeline, output_cdr};
use crate::msgs::{AccelerationBlock, RosMessage, TypeInfo};
use std::collections::BTreeSet;
use std::path::PathBuf;

/// Schema tag of the replay document.
pub const REPLAY_SCHEMA: &str = "symtrack.replay/1";

/// A message for a new bag: topic, type, log time ns, publish time ns, CDR data.
pub type KeptMessage = (String, TypeInfo, u64, u64, Vec<u8>);

/// How to replay.
#[derive(Clone, Debug, Default)]
pub struct ReplayOptions {
    /// Sensor ids to accept; empty: those of `node.sensors`, else every sensor of the bags'
    /// acceleration blocks (the `node.imu` sensors are always added).
    pub sensors: Vec<String>,
    /// Diagnostics period, s of log time (default `node.pipeline.tick_s`).
    pub tick_s: Option<f64>,
    /// Read chunks whose CRC does not match instead of skipping them.
    pub no_crc: bool,
    /// Keep the input messages (except recorded derived topics) and the replay's outputs in
    /// [`ReplayOutcome::messages`], for a new bag or republishing.
    pub keep_messages: bool,
}

/// What happens during a replay, for a caller's progress display and warnings.
pub enum ReplayEvent<'a> {
    /// A warning to report (e.g. which frame a sensor is judged in).
    Warning(&'a str),
    /// The bags hold this many messages; processing starts.
    Started { messages: u64 },
    /// One more message processed.
    Message,
}

/// Message totals.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counts {
    /// Messages read.
    pub messages: u64,
    /// Of types the pipeline does not consume.
    pub other: u64,
}

/// The finished replay.
pub struct ReplayOutcome {
    pipeline: Pipeline,
    /// The inputs as given.
    pub inputs: Vec<PathBuf>,
    pub counts: Counts,
    /// Damaged parts of the inputs, skipped or repaired by the reader.
    pub damage: Vec<FileDamage>,
    /// (blocks, messages) read without a CRC check.
    pub unverified: (u64, u64),
    /// Why reading stopped before the end, if it did.
    pub read_error: Option<String>,
    /// With [`ReplayOptions::keep_messages`]: inputs and outputs, in processing order.
    pub messages: Vec<KeptMessage>,
    no_crc: bool,
}

/// The checks of the options that need no parameters: tick period and existing inputs.
pub fn validate(inputs: &[PathBuf], opts: &ReplayOptions) -> Result<(), JobError> {
    if let Some(t) = opts.tick_s
        && !(t.is_finite() && t > 0.0)
    {
        return Err(JobError::invalid(format!("--tick-s {t}"), "must be > 0 s"));
    }
    for p in inputs {
        if !p.exists() {
            return Err(JobError::invalid(
                "replay",
                format!("{} does not exist", p.display()),
            ));
        }
    }
    Ok(())
}

/// Replays `inputs` (bag files or folders, merged in log-time order) through the monitor
/// configured by `loaded`; `events` sees the warnings and the progress.
pub fn run(
    inputs: &[PathBuf],
    loaded: &LoadedParams,
    opts: &ReplayOptions,
    events: &mut dyn FnMut(ReplayEvent),
) -> Result<ReplayOutcome, JobError> {
    validate(inputs, opts)?;
    let read_opts = ReadOptions {
        no_crc: opts.no_crc,
        ..Default::default()
    };
    let open = || BagReader::open_with(inputs, &read_opts);

    // Pass 1: message count (progress) and sensor ids.
    let mut total = 0u64;
    let mut found = BTreeSet::new();
    for m in open()? {
        let Ok(m) = m else { break };
        total += 1;
        if opts.sensors.is_empty()
            && m.type_name() == AccelerationBlock::TYPE_NAME
            && let Ok(b) = m.decode::<AccelerationBlock>()
            && !b.sensor_id.is_empty()
        {
            found.insert(b.sensor_id);
        }
    }
    // Sensors: the requested ones, else those of the parameter file, else every block sensor
    // in the bags; Imu sensors of the parameter file are always added.
    let node_cfg = &loaded.params.node;
    let mut sensors: Vec<String> = if !opts.sensors.is_empty() {
        opts.sensors.clone()
    } else if !node_cfg.sensors.is_empty() {
        node_cfg.sensors.clone()
    } else {
        found.into_iter().collect()
    };
    for id in node_cfg.imu.keys() {
        if !sensors.contains(id) {
            sensors.push(id.clone());
        }
    }
    if sensors.is_empty() {
        let damage = open()?
            .damage()
            .iter()
            .map(|d| format!("; {} is damaged: {}", d.path.display(), d.error))
            .collect();
        return Err(JobError::NoSensors { damage });
    }
    let spectra = loaded.params.monitoring.clone();
    let node = loaded.params.node.clone();
    let cfg = loaded.monitor_config(sensors);
    // Which prediction each sensor is judged with: fixed wayside sensors (wayside.sensors)
    // get the pass-by prediction, the others the vehicle-frame one; say so for the latter.
    for w in loaded.frame_warnings(&cfg.sensors) {
        events(ReplayEvent::Warning(&w));
    }
    let monitor = Monitor::new(loaded.track_model(), spectra, cfg)?;
    let tick_s = opts.tick_s.unwrap_or(node.pipeline.tick_s);
    let mut pipeline = Pipeline::new(monitor, tick_s, &node.imu_sensors())?;

    events(ReplayEvent::Started { messages: total });
    let mut messages: Vec<KeptMessage> = Vec::new();
    let keep = opts.keep_messages;
    let topics = &node.topics;
    // A bag recorded by the node already holds derived topics: the kept messages carry the
    // replay's own outputs instead of the recorded ones (identical up to the last input).
    let derived_topics: BTreeSet<&str> = [
        topics.predicted_bands.as_str(),
        topics.measured_bands.as_str(),
        topics.spectrum_deviation.as_str(),
        topics.diagnostics.as_str(),
        topics.track_state_estimate.as_str(),
    ]
    .into();
    let emit = |outs: Vec<Emitted>, messages: &mut Vec<KeptMessage>| {
        if keep {
            for e in outs {
                let (info, data) = output_cdr(&e.output);
                messages.push((
                    topics.of(&e.output).to_string(),
                    info,
                    e.log_time_ns,
                    e.log_time_ns,
                    data,
                ));
            }
        }
    };
    let mut counts = Counts::default();
    let mut read_error = None;
    let reader = open()?;
    let damage: Vec<FileDamage> = reader.damage().to_vec();
    let unverified = reader.unverified();
    for m in reader {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                read_error = Some(e.to_string());
                break;
            }
        };
        events(ReplayEvent::Message);
        counts.messages += 1;
        let (_, outs) = pipeline.message(m.topic(), m.type_name(), &m.data, m.log_time_ns);
        if keep && !derived_topics.contains(m.topic()) {
            messages.push((
                m.topic().to_string(),
                m.channel.type_info(),
                m.log_time_ns,
                m.publish_time_ns,
                m.data.clone(),
            ));
        }
        emit(outs, &mut messages);
    }
    counts.other = pipeline.other_messages();
    let outs = pipeline.finish(0);
    emit(outs, &mut messages);
    Ok(ReplayOutcome {
        pipeline,
        inputs: inputs.to_vec(),
        counts,
        damage,
        unverified,
        read_error,
        messages,
        no_crc: opts.no_crc,
    })
}

impl ReplayOutcome {
    /// The monitor after the last message (configuration, results, summary).
    pub fn monitor(&self) -> &Monitor {
        self.pipeline.monitor()
    }

    /// One result per evaluated passage.
    pub fn results(&self) -> &[PassageResult] {
        self.monitor().results()
    }

    /// The inputs as the document names them.
    pub fn input_names(&self) -> Vec<String> {
        self.inputs
            .iter()
            .map(|p| p.display().to_string())
            .collect()
    }

    /// The document `replay --report` writes (schema `symtrack.replay/1`).
    pub fn report(&self) -> serde_json::Value {
        let monitor = self.monitor();
        serde_json::json!({
            "schema": REPLAY_SCHEMA,
            "inputs": self.input_names(),
            "config": monitor.config(),
            "summary": monitor.summary(),
            "passages": monitor.results(),
            "damage": self.damage_json(),
        })
    }

    /// Each damaged part as JSON.
    fn damage_json(&self) -> serde_json::Value {
        self.damage
            .iter()
            .flat_map(|d| {
                d.parts.iter().map(|p| {
                    serde_json::json!({
                        "file": d.path.display().to_string(),
                        "offset": p.offset,
                        "length": p.length,
                        "what": p.what,
                        "messages_lost": p.lost.at_least,
                        "messages_lost_exact": p.lost.exact,
                        "log_time_ns": p.log_time_ns,
                    })
                })
            })
            .collect()
    }

    /// The counted warnings about damaged input, naming the passages evaluated after the
    /// first lost message (their verdicts may differ from the undamaged bag's: lost blocks,
    /// lost track state), and about data read without a CRC check.
    pub fn damage_warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let damage = &self.damage;
        let parts: usize = damage.iter().map(|d| d.parts.len()).sum();
        if parts > 0 {
            let lost: MessagesLost = damage.iter().map(|d| d.messages_lost()).sum();
            let first_lost = damage
                .iter()
                .filter_map(|d| d.first_lost_log_time_ns())
                .min();
            let after: Vec<&str> = self
                .results()
                .iter()
                .filter(|r| first_lost.is_some_and(|t| (t as i128) <= r.end_ns as i128))
                .map(|r| r.passage_id.as_str())
                .collect();
            let s = |n: usize| if n == 1 { "" } else { "s" };
            out.push(format!(
                "damaged input: {parts} damaged part{} in {} file{} skipped or repaired, {lost}{}",
                s(parts),
                damage.len(),
                s(damage.len()),
                if after.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; {} passages evaluated after lost data (verdicts may differ): {}",
                        after.len(),
                        after.join(", ")
                    )
                }
            ));
        }
        let unverified = self.unverified;
        if unverified.1 > 0 && (self.no_crc || parts > 0) {
            out.push(format!(
                "{} messages in {} blocks read without a CRC check{}",
                unverified.1,
                unverified.0,
                if self.no_crc { " (--no-crc)" } else { "" }
            ));
        }
        out
    }
}
