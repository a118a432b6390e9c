//! Monitoring-pipeline benchmarks (figures in BENCHMARKS.md):
//! - passage-to-prediction latency: `Monitor::handle(Event::Passage)` with a 4096-point grid on
//!   a warmed monitor (track already prepared), target ≤ 20 ms; median from criterion, p99 from
//!   a separate loop of timed passages (printed); the cold cases (track-state change, first
//!   passage of a fresh monitor); and, in the same run, `predict()` on the same grid — what
//!   `on_passage` ran per passage before the prepared track;
//! - replay throughput of `bags/demo.mcap` through BagReader + `monitor::Pipeline` (the loop
//!   of `symtrack replay` minus output writing), in multiples of real time, target ≥ 100×;
//! - recording throughput of `bag::Recorder` writing AccelerationBlock messages (256 samples,
//!   4 sensors) with zstd (default), lz4 and no compression, in MB/s of message payload (each
//!   run into a fresh directory prepared outside the timed part).

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use std::collections::BTreeSet;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use symtrack::bag::{BagCompression, BagReader, Recorder, RecorderConfig};
use symtrack::config::{self, LoadedParams};
use symtrack::monitor::{Event, Monitor, MonitorConfig, Pipeline};
use symtrack::msgs::{AccelerationBlock, Header, RosMessage, Time, TrackState, TrainPassage};
use symtrack::predict::{PreparedTrack, predict, predict_prepared};

const SENSORS: [&str; 2] = ["rail_a", "rail_b"];
const T0: u64 = 1_700_000_000_000_000_000;

fn loaded() -> LoadedParams {
    config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap()
}

/// MonitorConfig defaults (1–2500 Hz log grid) with 4096 points, the product target.
fn config_4096(l: &LoadedParams) -> MonitorConfig {
    let mut cfg = l.monitor_config(SENSORS.iter().map(|s| s.to_string()).collect());
    cfg.grid.points = 4096;
    cfg
}

fn monitor(l: &LoadedParams, cfg: &MonitorConfig) -> Monitor {
    Monitor::new(l.track_model(), l.params.monitoring.clone(), cfg.clone()).unwrap()
}

fn time(ns: u64) -> Time {
    Time::from_nanos(ns as i64)
}

/// A passage that stays pending (ends an hour after `at_ns`), so timed handle() calls only
/// run the prediction and never evaluate an earlier passage.
fn passage(i: u64, at_ns: u64) -> TrainPassage {
    TrainPassage {
        header: Header {
            stamp: time(at_ns),
            frame_id: String::new(),
        },
        passage_id: format!("bench-{i}"),
        train_id: "bench".into(),
        speed_mps: 10.0 + (i % 15) as f64 * 5.0,
        passage_start: time(at_ns),
        passage_end: time(at_ns + 3_600_000_000_000),
        ..Default::default()
    }
}

fn track_state(generator: bool, at_ns: u64) -> TrackState {
    TrackState {
        header: Header {
            stamp: time(at_ns),
            frame_id: String::new(),
        },
        generator_installed: generator,
        pad_temperature_c: f64::NAN,
        irregularity_class: String::new(),
        ..Default::default()
    }
}

/// A monitor whose track is prepared (one track-state message and one passage handled).
fn warm_monitor(l: &LoadedParams, cfg: &MonitorConfig) -> Monitor {
    let mut m = monitor(l, cfg);
    m.handle(Event::Track(track_state(true, T0)), T0);
    m.handle(Event::Passage(passage(0, T0)), T0);
    m
}

/// `cargo bench` passes `--bench`; `cargo test --all-targets` (scripts/test) runs this binary
/// without it, and criterion then runs each benchmark once — keep the extra loops short too.
fn bench_mode() -> bool {
    std::env::args().any(|a| a == "--bench")
}

fn percentile(sorted: &[Duration], q: f64) -> Duration {
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn summary(what: &str, mut t: Vec<Duration>) {
    t.sort();
    let n = t.len();
    eprintln!(
        "{what}, {n} runs: median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        ms(percentile(&t, 0.5)),
        ms(percentile(&t, 0.99)),
        ms(t[n - 1])
    );
}

/// Timed passages outside criterion, for the p99: `n` warm handle() calls (a fresh warmed
/// monitor every 64, as in the criterion loop, set-up untimed), then — same run, for the
/// before/after comparison — `n / 2` calls of `predict()` on the same grid, which is what
/// `on_passage` computed per passage before the prepared track.
fn passage_percentiles(l: &LoadedParams, cfg: &MonitorConfig, n: usize) {
    let mut m = warm_monitor(l, cfg);
    let mut t = Vec::with_capacity(n);
    for i in 0..n as u64 {
        if i % 64 == 63 {
            m = warm_monitor(l, cfg);
        }
        let p = passage(i + 1, T0);
        let s = Instant::now();
        black_box(m.handle(Event::Passage(p), T0));
        t.push(s.elapsed());
    }
    summary("passage latency, warm monitor, 4096 frequencies", t);
    let inputs = l.build(Some(true));
    let t = (0..n / 2)
        .map(|i| {
            let s = Instant::now();
            black_box(predict(&inputs, 10.0 + (i % 15) as f64 * 5.0, &cfg.grid, 1000.0).unwrap());
            s.elapsed()
        })
        .collect();
    summary(
        "full predict() on the same grid (the old per-passage work)",
        t,
    );
}

fn bench_passage(c: &mut Criterion) {
    let l = loaded();
    let cfg = config_4096(&l);
    passage_percentiles(&l, &cfg, if bench_mode() { 200 } else { 4 });

    let mut g = c.benchmark_group("passage_4096");
    g.sample_size(50);
    g.bench_function("warm_handle_passage", |b| {
        // Fresh warmed monitors every 64 passages keep the pending list short.
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut m = warm_monitor(&l, &cfg);
            for i in 0..iters {
                if i % 64 == 63 {
                    m = warm_monitor(&l, &cfg);
                }
                let p = passage(i + 1, T0);
                let s = Instant::now();
                black_box(m.handle(Event::Passage(p), T0));
                total += s.elapsed();
            }
            total
        })
    });
    g.sample_size(10);
    // Cold 1: the track-state change itself (on_track re-prepares the track).
    g.bench_function("cold_track_change", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut m = warm_monitor(&l, &cfg);
            for i in 0..iters {
                let s = Instant::now();
                black_box(m.handle(Event::Track(track_state(i % 2 == 0, T0)), T0));
                total += s.elapsed();
            }
            total
        })
    });
    // Cold 2: the first passage of a fresh monitor (no track state yet: lazy preparation).
    g.bench_function("cold_first_passage", |b| {
        b.iter_batched(
            || monitor(&l, &cfg),
            |mut m| black_box(m.handle(Event::Passage(passage(1, T0)), T0)),
            BatchSize::PerIteration,
        )
    });
    // Same run, for the ratio: the full prediction on_passage ran before (receptances and
    // vehicle condensation at every frequency), and the prepared prediction alone.
    let inputs = l.build(Some(true));
    g.bench_function("predict_full_same_grid", |b| {
        b.iter(|| black_box(predict(&inputs, 42.0, &cfg.grid, cfg.pad_valid_max_hz).unwrap()))
    });
    let prepared = PreparedTrack::new(&inputs, &cfg.grid).unwrap();
    g.sample_size(50);
    g.bench_function("predict_prepared_same_grid", |b| {
        b.iter(|| {
            black_box(
                predict_prepared(&prepared, &inputs, 42.0, &cfg.grid, cfg.pad_valid_max_hz)
                    .unwrap(),
            )
        })
    });
    g.finish();
}

fn demo_bag() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/bags/demo.mcap")).to_path_buf()
}

/// What `symtrack replay` runs per bag, without output writing: the monitor built as replay
/// builds it (sensors found in the bag, `LoadedParams::monitor_config`, the parameter file's
/// Imu sensors and tick period) inside the same [`Pipeline`] (decode, Imu assembly,
/// diagnostics ticks), fed every message of the bag with its log time.
fn replay_once(l: &LoadedParams, sensors: &[String], bag: &Path) -> usize {
    let cfg = l.monitor_config(sensors.to_vec());
    let monitor = Monitor::new(l.track_model(), l.params.monitoring.clone(), cfg).unwrap();
    let node = &l.params.node;
    let mut p = Pipeline::new(monitor, node.pipeline.tick_s, &node.imu_sensors()).unwrap();
    let mut outputs = 0;
    for m in BagReader::open([bag]).unwrap() {
        let Ok(m) = m else { break };
        outputs += p
            .message(m.topic(), m.type_name(), &m.data, m.log_time_ns)
            .1
            .len();
    }
    outputs + p.finish(0).len()
}

fn bench_replay(c: &mut Criterion) {
    let l = loaded();
    let bag = demo_bag();
    let mut sensors = BTreeSet::new();
    let (mut first, mut last, mut n) = (u64::MAX, 0u64, 0u64);
    for m in BagReader::open([&bag]).unwrap() {
        let m = m.unwrap();
        n += 1;
        first = first.min(m.log_time_ns);
        last = last.max(m.log_time_ns);
        if m.type_name() == AccelerationBlock::TYPE_NAME {
            sensors.insert(m.decode::<AccelerationBlock>().unwrap().sensor_id);
        }
    }
    let sensors: Vec<String> = sensors.into_iter().collect();
    let recorded_s = (last - first) as f64 * 1e-9;
    let runs = if bench_mode() { 5 } else { 1 };
    let mut t = Vec::new();
    for _ in 0..runs {
        let s = Instant::now();
        black_box(replay_once(&l, &sensors, &bag));
        t.push(s.elapsed());
    }
    t.sort();
    let med = percentile(&t, 0.5);
    eprintln!(
        "replay of bags/demo.mcap: {n} messages, {recorded_s:.1} s recorded, sensors {sensors:?}; \
         median of {runs} runs {:.1} ms = {:.0}x real time",
        ms(med),
        recorded_s / med.as_secs_f64()
    );
    let mut g = c.benchmark_group("replay_demo_bag");
    g.sample_size(10);
    g.bench_function("bag_decode_monitor_ticks", |b| {
        b.iter(|| black_box(replay_once(&l, &sensors, &bag)))
    });
    g.finish();
}

/// 4 sensors × `per_sensor` AccelerationBlocks of 256 samples at 12.8 kHz (band-limited-ish
/// noise, so compression sees realistic entropy), CDR-encoded.
fn blocks(per_sensor: u64) -> Vec<(u64, Vec<u8>)> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let fs = 12_800.0;
    let mut out = Vec::new();
    let mut state = [0f32; 4];
    for k in 0..per_sensor {
        for (s, st) in state.iter_mut().enumerate() {
            let t_ns = T0 + (k as f64 * 256.0 / fs * 1e9) as u64;
            let samples = (0..256)
                .map(|_| {
                    *st = 0.9 * *st + rng.random_range(-1.0f32..1.0);
                    *st
                })
                .collect();
            let b = AccelerationBlock {
                header: Header {
                    stamp: time(t_ns),
                    frame_id: format!("sensor_{s}"),
                },
                sensor_id: format!("rail_{s}"),
                axis: 0,
                sample_rate_hz: fs,
                sequence: k,
                full_scale_mps2: 500.0,
                samples_mps2: samples,
            };
            out.push((t_ns, b.to_cdr()));
        }
    }
    out
}

fn bench_record(c: &mut Criterion) {
    let msgs = blocks(2000); // 8000 messages ≈ 8.4 MB of payload
    let bytes: u64 = msgs.iter().map(|(_, d)| d.len() as u64).sum();
    let dir = std::env::temp_dir().join(format!("symtrack-bench-record-{}", std::process::id()));
    let mut g = c.benchmark_group("record_acceleration_blocks");
    g.sample_size(10);
    g.throughput(Throughput::Bytes(bytes));
    for comp in [
        BagCompression::Zstd,
        BagCompression::Lz4,
        BagCompression::None,
    ] {
        // A fresh, empty directory per run, made outside the timed part.
        let fresh = || {
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            dir.clone()
        };
        let run = |dir: PathBuf| {
            let mut cfg = RecorderConfig::new(&dir, "bench");
            cfg.compression = comp;
            let mut r = Recorder::new(cfg).unwrap();
            let info = AccelerationBlock::type_info();
            for (t, d) in &msgs {
                r.write("/symtrack/acceleration", info, *t, *t, d).unwrap();
            }
            let s = r.finish().unwrap();
            s.files.iter().map(|f| f.bytes).sum::<u64>()
        };
        let d = fresh();
        let s = Instant::now();
        let file_bytes = run(d);
        let once = s.elapsed();
        eprintln!(
            "record {comp}: {bytes} payload bytes ({} messages) -> {file_bytes} file bytes (ratio {:.2}); one run {:.1} MB/s",
            msgs.len(),
            bytes as f64 / file_bytes as f64,
            bytes as f64 / once.as_secs_f64() / 1e6
        );
        g.bench_function(format!("{comp}"), |b| {
            b.iter_batched(fresh, |d| black_box(run(d)), BatchSize::PerIteration)
        });
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench_passage, bench_replay, bench_record);
criterion_main!(benches);
