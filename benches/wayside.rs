//! Wayside pass-by benchmarks (figures in BENCHMARKS.md, "Wayside pass-by prediction"):
//! - one sensor, one vehicle, 4096 log-spaced frequencies 0.5–2000 Hz, from a prepared track
//!   and a prepared sensor (target ≤ 20 ms on one core): random part, quasi-static pulses,
//!   sleeper-passing lines, expected Welch bins, bands and their non-stationary bounds;
//! - the same without the bounds' band loop is not separable, so the band count is stated;
//! - preparing a new sensor position (influence-line table on the 4096 frequencies).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use symtrack::config;
use symtrack::predict::wayside::{
    self, PreparedSensor, SensorSettings, WaysideSensor, WaysideSettings,
};
use symtrack::predict::{FrequencyGrid, PreparedTrack};

const GRID: FrequencyGrid = FrequencyGrid {
    fmin_hz: 0.5,
    fmax_hz: 2000.0,
    points: 4096,
    log: true,
};

fn inputs() -> symtrack::predict::EngineInputs {
    let p = config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap();
    p.build(None)
}

fn bench_wayside(c: &mut Criterion) {
    let inp = inputs();
    let sensor = WaysideSensor {
        id: "rail_z_1".into(),
        chainage_m: 0.0,
        span_fraction: 0.5,
    };
    let pt = PreparedTrack::new(&inp, &GRID).unwrap();
    let ps = PreparedSensor::new(&inp.track, &sensor, &GRID, &SensorSettings::default()).unwrap();
    let settings = WaysideSettings::new(12_800.0);
    let p = wayside::predict(&pt, &ps, &inp, inp.speed_mps, &settings).unwrap();
    eprintln!(
        "wayside: {} bands, {} segments, {} samples, {} time points, influence line ±{:.1} m, table {:.1} MB",
        p.bands.len(),
        p.interval.segments,
        p.interval.samples,
        p.evolutionary.time_s.len(),
        ps.half_length_m(),
        ps.table_bytes() as f64 / 1e6
    );
    let mut g = c.benchmark_group("wayside");
    g.sample_size(20);
    g.bench_function("predict_4096_log_0.5-2000Hz_80kmh", |b| {
        b.iter(|| black_box(wayside::predict(&pt, &ps, &inp, inp.speed_mps, &settings).unwrap()))
    });
    let fast = inp.speed_mps * 2.0;
    g.bench_function("predict_4096_log_0.5-2000Hz_160kmh", |b| {
        b.iter(|| black_box(wayside::predict(&pt, &ps, &inp, fast, &settings).unwrap()))
    });
    g.finish();
    let mut g = c.benchmark_group("wayside_prepare");
    g.sample_size(10);
    g.bench_function("prepare_sensor_4096_log_0.5-2000Hz", |b| {
        b.iter(|| {
            black_box(
                PreparedSensor::new(&inp.track, &sensor, &GRID, &SensorSettings::default())
                    .unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench_wayside);
criterion_main!(benches);
