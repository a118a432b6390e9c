//! Simulated passages as a wayside recording (`symtrack simulate --time-domain`): one
//! continuous AccelerationBlock stream per sensor holding the passages one after another
//! with quiet gaps, a TrainPassage per passage (its window from the first and last axle's
//! times at the sensors) and a TrackState at the start — the messages the node records, so
//! `replay` reads the bag like a recorded one.

use super::output::TimeDomainResult;
use super::wayside::PassWindow;
use crate::bag::{BagCompression, RecordingSummary};
use crate::monitor::topics;
use crate::msgs::{AccelerationBlock, Header, RosMessage, Time, TrackState, TrainPassage};
use crate::simulation::SimulationError;
use crate::simulation::demo::{DemoMessage, write_bag_with};
use crate::simulation::synthesize_gaussian;
use rand::SeedableRng;
use rand::rngs::StdRng;
use std::path::Path;

/// How the passages are laid out in the recording.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordingSpec {
    /// Log time of the first message (ns since the Unix epoch).
    pub t0_ns: i64,
    /// Samples per AccelerationBlock.
    pub block_len: usize,
    /// Quiet time before the first passage, between passages and after the last (s).
    pub gap_s: f64,
    /// White sensor noise added throughout, one-sided ((m/s²)²/Hz; 0 = none).
    pub floor_psd: f64,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
    /// TrainPassage window around the axles' times at the sensors.
    pub window: PassWindow,
    pub vehicle_type: String,
    pub section_id: String,
    pub generator_installed: bool,
}

impl RecordingSpec {
    /// Blocks of 512, 2 s gaps, the demo's noise floor 1e-8 (m/s²)²/Hz, window = axles.
    pub fn new(vehicle_type: impl Into<String>, generator_installed: bool) -> RecordingSpec {
        RecordingSpec {
            t0_ns: 1_780_000_000_000_000_000,
            block_len: 512,
            gap_s: 2.0,
            floor_psd: 1e-8,
            noise_seed: 0,
            window: PassWindow::AXLES,
            vehicle_type: vehicle_type.into(),
            section_id: "time-domain".into(),
            generator_installed,
        }
    }
}

fn stamp(ns: f64) -> Time {
    Time::from_nanos(ns.round() as i64)
}

/// All messages of `runs` (same sensors and output rate) laid out by `spec`, in log-time
/// order.
pub fn recording_messages(
    runs: &[TimeDomainResult],
    spec: &RecordingSpec,
) -> Result<Vec<DemoMessage>, SimulationError> {
    let first = runs
        .first()
        .ok_or_else(|| SimulationError::invalid("runs", 0, "at least one passage"))?;
    let fs = first.sample_rate_hz;
    let ids: Vec<&str> = first.sensors.iter().map(|s| s.id.as_str()).collect();
    if ids.is_empty() {
        return Err(SimulationError::invalid(
            "sensors",
            0,
            "at least one sensor",
        ));
    }
    if spec.block_len == 0 {
        return Err(SimulationError::invalid("block_len", 0, "≥ 1"));
    }
    if !(spec.gap_s >= 0.0 && spec.gap_s.is_finite() && spec.floor_psd >= 0.0) {
        return Err(SimulationError::invalid(
            "gap_s / floor_psd",
            format!("{} / {}", spec.gap_s, spec.floor_psd),
            "finite and ≥ 0",
        ));
    }
    for r in runs {
        let same = r.sample_rate_hz == fs
            && r.sensors.len() == ids.len()
            && r.sensors.iter().zip(&ids).all(|(s, id)| s.id == *id);
        if !same {
            return Err(SimulationError::invalid(
                "runs",
                runs.len(),
                "passages with the same sensors and output rate",
            ));
        }
    }
    let gap = (spec.gap_s * fs).round() as usize;
    let total = gap + runs.iter().map(|r| r.samples() + gap).sum::<usize>();
    let mut records: Vec<Vec<f64>> = (0..ids.len())
        .map(|s| {
            if spec.floor_psd > 0.0 {
                let mut rng = StdRng::seed_from_u64(spec.noise_seed ^ (0x5EED + s as u64));
                synthesize_gaussian(|_| spec.floor_psd, fs, total, &mut rng)
            } else {
                vec![0.0; total]
            }
        })
        .collect();
    let t0 = spec.t0_ns as f64;
    let mut msgs = Vec::new();
    msgs.push(DemoMessage {
        topic: topics::TRACK_STATE,
        info: TrackState::type_info().clone(),
        log_time_ns: t0 as u64,
        data: TrackState {
            header: Header {
                stamp: stamp(t0),
                frame_id: "track".into(),
            },
            section_id: spec.section_id.clone(),
            pad_temperature_c: f64::NAN,
            generator_installed: spec.generator_installed,
            irregularity_class: String::new(),
        }
        .to_cdr(),
    });
    let mut k0 = gap;
    for (i, r) in runs.iter().enumerate() {
        for (s, rec) in records.iter_mut().enumerate() {
            for (k, a) in r.sensors[s].acceleration_m_s2.iter().enumerate() {
                rec[k0 + k] += a;
            }
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in 0..ids.len() {
            let w = r.pass_window_samples(s, spec.window)?;
            lo = lo.min(w.start as f64 / fs);
            hi = hi.max(w.end as f64 / fs);
        }
        let start = t0 + (k0 as f64 / fs + lo) * 1e9;
        let end = t0 + (k0 as f64 / fs + hi) * 1e9;
        let log = end + 0.2e9;
        msgs.push(DemoMessage {
            topic: topics::PASSAGE,
            info: TrainPassage::type_info().clone(),
            log_time_ns: log.round() as u64,
            data: TrainPassage {
                header: Header {
                    stamp: stamp(log),
                    frame_id: "track".into(),
                },
                passage_id: format!("td-{:03}", i + 1),
                train_id: format!("T{}", 100 + i),
                vehicle_type: spec.vehicle_type.clone(),
                speed_mps: r.speed_mps,
                direction: TrainPassage::DIRECTION_UP,
                passage_start: stamp(start),
                passage_end: stamp(end),
                // The simulated rail carries one wheel of each axle; the message holds
                // the axle's load, both wheels.
                axle_loads_n: r.wheels.iter().map(|w| 2.0 * w.static_load_n).collect(),
            }
            .to_cdr(),
        });
        k0 += r.samples() + gap;
    }
    for (s, rec) in records.iter().enumerate() {
        for (j, chunk) in rec.chunks(spec.block_len).enumerate() {
            let at = t0 + (j * spec.block_len) as f64 / fs * 1e9;
            let block = AccelerationBlock {
                header: Header {
                    stamp: stamp(at),
                    frame_id: ids[s].to_string(),
                },
                sensor_id: ids[s].to_string(),
                axis: AccelerationBlock::AXIS_Z,
                sample_rate_hz: fs,
                sequence: j as u64,
                full_scale_mps2: 0.0,
                samples_mps2: chunk.iter().map(|&v| v as f32).collect(),
            };
            msgs.push(DemoMessage {
                topic: topics::ACCELERATION,
                info: AccelerationBlock::type_info().clone(),
                log_time_ns: (at + chunk.len() as f64 / fs * 1e9).round() as u64,
                data: block.to_cdr(),
            });
        }
    }
    msgs.sort_by_key(|m| m.log_time_ns);
    Ok(msgs)
}

/// Writes [`recording_messages`] of `runs` to `path` (replaced) with `compression`.
pub fn write_recording(
    runs: &[TimeDomainResult],
    spec: &RecordingSpec,
    path: &Path,
    compression: BagCompression,
) -> Result<RecordingSummary, SimulationError> {
    let msgs = recording_messages(runs, spec)?;
    write_bag_with(
        path,
        compression,
        msgs.into_iter().map(|m| {
            (
                m.topic.to_string(),
                m.info,
                m.log_time_ns,
                m.log_time_ns,
                m.data,
            )
        }),
    )
    .map_err(|source| SimulationError::Bag {
        path: path.display().to_string(),
        source,
    })
}
