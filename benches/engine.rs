//! Engine benchmarks (figures in BENCHMARKS.md):
//! - full prediction, 4096 log-spaced frequencies 0.5–2000 Hz, all outputs (target ≤ 10 ms);
//!   the same from a prepared track (per-speed part only), and the preparation itself;
//! - receptance of the 4 contacts + sensor over the same grid, symplectic vs a finite-element
//!   rail just long enough for ≤ 1 % agreement (target ratio ≥ 30×);
//! - natural frequencies, 20 modes with the fixed-point iteration.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use symtrack::config;
use symtrack::model::fem::FiniteTrack;
use symtrack::model::modes::natural_frequencies;
use symtrack::model::symplectic::InfiniteTrack;
use symtrack::predict::{FrequencyGrid, PreparedTrack, coupled_model, predict, predict_prepared};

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

fn bench_predict(c: &mut Criterion) {
    let inp = inputs();
    let mut g = c.benchmark_group("predict");
    g.sample_size(30);
    g.bench_function("full_4096_log_0.5-2000Hz", |b| {
        b.iter(|| black_box(predict(&inp, inp.speed_mps, &GRID, 1000.0).unwrap()))
    });
    // The per-speed part only: receptances and vehicle condensation prepared once per
    // track state (bit-identical result, see predict::PreparedTrack).
    let prepared = PreparedTrack::new(&inp, &GRID).unwrap();
    g.bench_function("prepared_4096_log_0.5-2000Hz", |b| {
        b.iter(|| {
            black_box(predict_prepared(&prepared, &inp, inp.speed_mps, &GRID, 1000.0).unwrap())
        })
    });
    g.bench_function("prepare_track_4096_log_0.5-2000Hz", |b| {
        b.iter(|| black_box(PreparedTrack::new(&inp, &GRID).unwrap()))
    });
    g.finish();
}

fn bench_receptance(c: &mut Criterion) {
    let inp = inputs();
    let model = coupled_model(&inp, inp.speed_mps).unwrap();
    let mut points = model.contact_positions_m.to_vec();
    points.push(model.sensor_position_m);
    let freq = GRID.frequencies();
    let inf = InfiniteTrack::new(&inp.track, &points);
    let sources = [0, 1, 2, 3];
    let reference: Vec<_> = freq
        .iter()
        .map(|f| inf.receptance(*f, &sources).unwrap())
        .collect();
    // Shortest finite rail (doubling the span count) whose receptances agree with the
    // infinite track to ≤ 1 % in magnitude at every frequency of the grid.
    let mut spans = 50;
    let fem = loop {
        let fem = FiniteTrack::new(&inp.track, &points, spans).unwrap();
        let worst = freq
            .iter()
            .zip(&reference)
            .map(|(f, h)| {
                let g = fem.receptance(*f, &sources).unwrap();
                h.iter()
                    .zip(g.iter())
                    .map(|(a, b)| (a.norm() - b.norm()).abs() / a.norm())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        eprintln!("finite-element rail of {spans} spans: worst magnitude error {worst:.2e}");
        if worst <= 0.01 || spans >= 6400 {
            break fem;
        }
        spans *= 2;
    };
    eprintln!(
        "matched-accuracy finite rail: {spans} spans, {} DOFs",
        fem.dof_count()
    );
    let mut g = c.benchmark_group("receptance_4096");
    g.sample_size(10);
    g.bench_function("symplectic", |b| {
        b.iter(|| {
            for f in &freq {
                black_box(inf.receptance(*f, &sources).unwrap());
            }
        })
    });
    g.bench_function(format!("fem_{spans}_spans"), |b| {
        b.iter(|| {
            for f in &freq {
                black_box(fem.receptance(*f, &sources).unwrap());
            }
        })
    });
    g.finish();
}

fn bench_modes(c: &mut Criterion) {
    let inp = inputs();
    let mut g = c.benchmark_group("modes");
    g.sample_size(20);
    g.bench_function("20_modes_fixed_point", |b| {
        b.iter(|| black_box(natural_frequencies(&inp.track, &inp.modes).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench_predict, bench_receptance, bench_modes);
criterion_main!(benches);
