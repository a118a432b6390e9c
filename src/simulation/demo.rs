//! Synthetic wayside recordings for demos and tests (`symtrack simulate`): Gaussian records
//! with the predicted one-sided PSD ([`synthesize_gaussian`]), written as a ROS 2 bag with
//! [`TrackState`], [`TrainPassage`] and [`AccelerationBlock`] messages, like the live node
//! would record its inputs.

use super::error::SimulationError;
use super::passage::synthesize_gaussian;
use crate::bag::{BagError, Recorder, RecorderConfig, RecordingSummary};
use crate::monitor::{TrackModel, topics};
use crate::msgs::{
    AccelerationBlock, Header, QosProfile, RosMessage, Time, TrackState, TrainPassage, TypeInfo,
};
use crate::predict::{FrequencyGrid, predict};
use rand::SeedableRng;
use rand::rngs::StdRng;
use std::path::{Path, PathBuf};

/// A multiplicative PSD fault: the PSD is multiplied by `gain` in `[lower_hz, upper_hz]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandFault {
    pub lower_hz: f64,
    pub upper_hz: f64,
    pub gain: f64,
}

impl BandFault {
    /// A strong fault: +13 dB (×20) between 200 and 500 Hz (e.g. a loose or failed rail
    /// pad): above the default 3 dB margin plus 6 dB error step plus the band's chi-square
    /// bound, so its fully covered 1/3-octave bands are judged ERROR.
    pub fn strong() -> BandFault {
        BandFault {
            lower_hz: 200.0,
            upper_hz: 500.0,
            gain: 20.0,
        }
    }
}

/// `n` samples at `fs_hz` of a zero-mean Gaussian record whose one-sided PSD is `psd`
/// ((m/s²)²/Hz, linearly interpolated on the increasing grid `freq_hz`, 0 outside), times
/// `fault` where given, plus white noise of PSD `floor_psd`; deterministic in `seed`.
fn gaussian_record(
    freq_hz: &[f64],
    psd: &[f64],
    fault: Option<BandFault>,
    floor_psd: f64,
    fs_hz: f64,
    n: usize,
    seed: u64,
) -> Vec<f64> {
    let psd_at = |f: f64| {
        let mut s = interp(freq_hz, psd, f) + floor_psd;
        if let Some(fl) = fault
            && f >= fl.lower_hz
            && f <= fl.upper_hz
        {
            s *= fl.gain;
        }
        s
    };
    synthesize_gaussian(psd_at, fs_hz, n, &mut StdRng::seed_from_u64(seed))
}

fn interp(x: &[f64], y: &[f64], f: f64) -> f64 {
    if x.is_empty() || f < x[0] || f > x[x.len() - 1] {
        return 0.0;
    }
    let i = x.partition_point(|&v| v <= f).clamp(1, x.len() - 1);
    let (x0, x1, y0, y1) = (x[i - 1], x[i], y[i - 1], y[i]);
    if x1 == x0 {
        y0
    } else {
        y0 + (y1 - y0) * (f - x0) / (x1 - x0)
    }
}

/// One simulated passage.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoPassage {
    pub speed_mps: f64,
    pub generator: bool,
    pub fault: Option<BandFault>,
}

/// What to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoSpec {
    pub sensors: Vec<String>,
    pub sample_rate_hz: f64,
    pub block_len: usize,
    pub passage_s: f64,
    /// Quiet time between passages (s); the sensors keep streaming ambient noise.
    pub gap_s: f64,
    /// Ambient white-noise PSD ((m/s²)²/Hz) between and under passages.
    pub floor_psd: f64,
    pub passages: Vec<DemoPassage>,
    pub seed: u64,
    /// Log time of the first message (ns since the Unix epoch).
    pub t0_ns: i64,
}

impl DemoSpec {
    /// The demo: sensors `rail_z_1`, `rail_z_2` at 5 kHz, blocks of 512, 8 s passages 3 s
    /// apart at 12/18/22 m/s: three healthy with the configured generator, one healthy with
    /// the generator switched (announced by a TrackState), two with [`BandFault::strong`].
    pub fn demo(model: &TrackModel, seed: u64) -> DemoSpec {
        let g = model.inputs.track.generator.is_some();
        let p = |v, generator, fault| DemoPassage {
            speed_mps: v,
            generator,
            fault,
        };
        DemoSpec {
            sensors: vec!["rail_z_1".into(), "rail_z_2".into()],
            sample_rate_hz: 5000.0,
            block_len: 512,
            passage_s: 8.0,
            gap_s: 3.0,
            floor_psd: 1e-8,
            passages: vec![
                p(12.0, g, None),
                p(18.0, g, None),
                p(22.0, g, None),
                p(18.0, !g, None),
                p(12.0, !g, Some(BandFault::strong())),
                p(22.0, !g, Some(BandFault::strong())),
            ],
            seed,
            t0_ns: 1_780_000_000_000_000_000,
        }
    }
}

/// The grid the demo synthesis uses for the model PSD.
pub fn demo_grid() -> FrequencyGrid {
    FrequencyGrid {
        fmin_hz: 1.0,
        fmax_hz: 2500.0,
        points: 2048,
        log: true,
    }
}

/// A message of the simulated bag.
#[derive(Clone, Debug)]
pub struct DemoMessage {
    pub topic: &'static str,
    pub info: TypeInfo,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

fn time(ns: f64) -> Time {
    Time::from_nanos(ns.round() as i64)
}

/// All messages of the simulation in log-time order.
pub fn demo_messages(
    model: &TrackModel,
    spec: &DemoSpec,
) -> Result<Vec<DemoMessage>, SimulationError> {
    let fs = spec.sample_rate_hz;
    let t0 = spec.t0_ns as f64;
    let mut msgs = Vec::new();
    let mut push = |topic, info: &TypeInfo, log: f64, data: Vec<u8>| {
        msgs.push(DemoMessage {
            topic,
            info: info.clone(),
            log_time_ns: log.round() as u64,
            data,
        })
    };
    let period = spec.passage_s + spec.gap_s;
    let total_s = spec.gap_s + period * spec.passages.len() as f64;
    let n_total = (total_s * fs).floor() as usize;
    // Per sensor: ambient record for the whole run, passage samples added on top.
    let mut records: Vec<Vec<f64>> = (0..spec.sensors.len())
        .map(|s| {
            gaussian_record(
                &[],
                &[],
                None,
                spec.floor_psd,
                fs,
                n_total,
                spec.seed ^ (0xA5A5 + s as u64),
            )
        })
        .collect();
    let mut generator = model.inputs.track.generator.is_some();
    let track = |g: bool, at: f64| TrackState {
        header: Header {
            stamp: time(at),
            frame_id: "track".into(),
        },
        section_id: "demo".into(),
        pad_temperature_c: f64::NAN,
        generator_installed: g,
        irregularity_class: String::new(),
    };
    push(
        topics::TRACK_STATE,
        TrackState::type_info(),
        t0,
        track(generator, t0).to_cdr(),
    );
    for (i, p) in spec.passages.iter().enumerate() {
        let start_s = spec.gap_s + period * i as f64;
        let start = t0 + start_s * 1e9;
        let end = start + spec.passage_s * 1e9;
        if p.generator != generator {
            generator = p.generator;
            let at = start - 1e9;
            push(
                topics::TRACK_STATE,
                TrackState::type_info(),
                at,
                track(generator, at).to_cdr(),
            );
        }
        let mut inputs = model.inputs.clone();
        inputs.track.generator = p.generator.then_some(model.installed_generator);
        // The pad-law validity only words a warning, which a bag does not carry.
        let pred = predict(&inputs, p.speed_mps, &demo_grid(), f64::INFINITY)?;
        let psd = pred
            .psd_of(super::SENSOR_CHANNEL)
            .expect("the rail sensor response is always predicted");
        let k0 = (start_s * fs).round() as usize;
        let n = (spec.passage_s * fs).round() as usize;
        for (s, rec) in records.iter_mut().enumerate() {
            let seed = spec
                .seed
                .wrapping_mul(1000)
                .wrapping_add(10 * i as u64 + s as u64);
            let x = gaussian_record(&pred.frequency_hz, psd, p.fault, 0.0, fs, n, seed);
            for (k, v) in x.into_iter().enumerate() {
                if let Some(r) = rec.get_mut(k0 + k) {
                    *r += v;
                }
            }
        }
        let msg = TrainPassage {
            header: Header {
                stamp: time(end + 0.2e9),
                frame_id: "track".into(),
            },
            passage_id: format!("demo-{:03}", i + 1),
            train_id: format!("T{}", 100 + i),
            vehicle_type: "paper".into(),
            speed_mps: p.speed_mps,
            direction: TrainPassage::DIRECTION_UP,
            passage_start: time(start),
            passage_end: time(end),
            axle_loads_n: vec![],
        };
        push(
            topics::PASSAGE,
            TrainPassage::type_info(),
            end + 0.2e9,
            msg.to_cdr(),
        );
    }
    for (s, rec) in records.iter().enumerate() {
        for (j, chunk) in rec.chunks(spec.block_len).enumerate() {
            let stamp = t0 + (j * spec.block_len) as f64 / fs * 1e9;
            let block = AccelerationBlock {
                header: Header {
                    stamp: time(stamp),
                    frame_id: spec.sensors[s].clone(),
                },
                sensor_id: spec.sensors[s].clone(),
                axis: AccelerationBlock::AXIS_Z,
                sample_rate_hz: fs,
                sequence: j as u64,
                full_scale_mps2: 0.0,
                samples_mps2: chunk.iter().map(|&v| v as f32).collect(),
            };
            let log = stamp + chunk.len() as f64 / fs * 1e9;
            push(
                topics::ACCELERATION,
                AccelerationBlock::type_info(),
                log,
                block.to_cdr(),
            );
        }
    }
    msgs.sort_by_key(|m| m.log_time_ns);
    Ok(msgs)
}

/// Writes `msgs` as one bag file at `path` with [`Recorder`] (zstd, no wall-clock flushes).
pub fn write_bag(
    path: &Path,
    msgs: impl IntoIterator<Item = (String, TypeInfo, u64, u64, Vec<u8>)>,
) -> Result<RecordingSummary, BagError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or(PathBuf::from("."), Path::to_path_buf);
    let mut cfg = RecorderConfig::new(&dir, format!(".tmp-{}", std::process::id()));
    cfg.flush_interval = None;
    let mut rec = Recorder::new(cfg)?;
    rec.add_topic(
        topics::ACCELERATION,
        AccelerationBlock::type_info(),
        &[QosProfile::sensor_data()],
    )?;
    for (topic, info, log, publish, data) in msgs {
        rec.write(&topic, &info, log, publish, &data)?;
    }
    let mut summary = rec.finish()?;
    if let Some(f) = summary.files.first_mut() {
        std::fs::rename(&f.path, path).map_err(|source| BagError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        f.path = path.to_path_buf();
    }
    Ok(summary)
}

/// Simulates `spec` and writes it to `path`.
pub fn write_demo_bag(
    model: &TrackModel,
    spec: &DemoSpec,
    path: &Path,
) -> Result<RecordingSummary, SimulationError> {
    let msgs = demo_messages(model, spec)?;
    write_bag(
        path,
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
