//! Wayside pass-by benchmarks (figures in BENCHMARKS.md, "Wayside"):
//! - one sensor, one vehicle, 4096 log-spaced frequencies 0.5–2000 Hz, from a prepared track
//!   and a prepared sensor: random part, quasi-static pulses, sleeper-passing lines,
//!   expected Welch bins, bands and their non-stationary bounds;
//! - the same for a 4-car train (19 m car spacing, 16 wheels coupled through the rail) from a
//!   prepared train (target ≤ 20 ms on one core);
//! - the same two in the reference forms of `wayside::reference` (same-run ratios);
//! - preparing a new sensor position (influence-line table on the 4096 frequencies) and
//!   preparing the 4-car train (the 16×16 coupled solve per frequency).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use symtrack::config;
use symtrack::predict::wayside::{
    self, Consist, PreparedSensor, PreparedTrain, SensorSettings, WaysideSensor, WaysideSettings,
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
    let four = Consist::uniform(4, 19.0);
    let ptr = PreparedTrain::new(&inp, &four, &GRID).unwrap();
    let settings = WaysideSettings::new(12_800.0);
    for (name, p) in [
        (
            "1 car",
            wayside::predict(&pt, &ps, &inp, inp.speed_mps, &settings).unwrap(),
        ),
        (
            "4 cars",
            wayside::predict_train(&ptr, &ps, &inp, inp.speed_mps, &settings).unwrap(),
        ),
    ] {
        eprintln!(
            "wayside {name}: {} bands, {} segments, {} samples, {} time points, influence line ±{:.1} m, table {:.1} MB",
            p.bands.len(),
            p.interval.segments,
            p.interval.samples,
            p.evolutionary.time_s.len(),
            ps.half_length_m(),
            ps.table_bytes() as f64 / 1e6
        );
    }
    let mut g = c.benchmark_group("wayside");
    g.sample_size(10);
    g.bench_function("predict_1car_4096_log_0.5-2000Hz_80kmh", |b| {
        b.iter(|| black_box(wayside::predict(&pt, &ps, &inp, inp.speed_mps, &settings).unwrap()))
    });
    g.bench_function("predict_4cars_4096_log_0.5-2000Hz_80kmh", |b| {
        b.iter(|| {
            black_box(wayside::predict_train(&ptr, &ps, &inp, inp.speed_mps, &settings).unwrap())
        })
    });
    // The straightforward forms the fast paths are tested against, for same-run ratios.
    g.bench_function("reference_predict_1car_4096_log_0.5-2000Hz_80kmh", |b| {
        b.iter(|| {
            black_box(
                wayside::reference::predict(&pt, &ps, &inp, inp.speed_mps, &settings).unwrap(),
            )
        })
    });
    g.bench_function("reference_predict_4cars_4096_log_0.5-2000Hz_80kmh", |b| {
        b.iter(|| {
            black_box(
                wayside::reference::predict_train(&ptr, &ps, &inp, inp.speed_mps, &settings)
                    .unwrap(),
            )
        })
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
    g.bench_function("prepare_train_4cars_4096_log_0.5-2000Hz", |b| {
        b.iter(|| black_box(PreparedTrain::new(&inp, &four, &GRID).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench_wayside);
criterion_main!(benches);
