//! Engine benchmarks (figures in BENCHMARKS.md, Engine section), paper parameter set:
//! - full prediction, 4096 log-spaced frequencies 0.5–2000 Hz, all outputs, peaks and
//!   bands (target ≤ 2 ms on one core); the same from a prepared track (per-speed part
//!   only, target ≤ 0.5 ms), and the preparation itself — for exact spans and for the
//!   paper's 7-element spans (what config/paper.yaml builds); the prepared part also the
//!   straightforward way (`predict_prepared_reference`, the same-run reference);
//! - receptance of the 4 contacts + sensor over the same grid, symplectic vs a
//!   finite-element rail just long enough for ≤ 1 % agreement (target ratio ≥ 100×);
//! - natural frequencies, 20 modes with the fixed-point iteration (target ≤ 5 ms), rail
//!   alone and with the sleeper DOFs, against the plain-bisection fixed point it replaced;
//! - the coupled solve over the grid on 1 and 2 threads (`condense_grid_threads`, what
//!   the `parallel` feature uses; bit for bit the same values, tests/pem.rs);
//! - peak heap memory of one full prediction, from a counting global allocator (printed
//!   to stderr before the timings).

use criterion::{Criterion, criterion_group, criterion_main};
use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use symtrack::config;
use symtrack::model::fem::FiniteTrack;
use symtrack::model::modes::{FiniteRail, ModeSettings, natural_frequencies};
use symtrack::model::pad::{SleeperLayer, storage_law};
use symtrack::model::symplectic::InfiniteTrack;
use symtrack::model::track::SpanModel;
use symtrack::predict::{
    EngineInputs, FrequencyGrid, PreparedTrack, coupled_model, predict, predict_prepared,
    predict_prepared_reference,
};

/// The system allocator, counting live and peak heap bytes (for the peak-memory figure).
struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded to `System` unchanged; only counters are added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = LIVE.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            if new >= l.size() {
                let now = LIVE.fetch_add(new - l.size(), Ordering::Relaxed) + new - l.size();
                PEAK.fetch_max(now, Ordering::Relaxed);
            } else {
                LIVE.fetch_sub(l.size() - new, Ordering::Relaxed);
            }
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Heap bytes `f` needs above what is live when it starts (peak) and what it leaves (the
/// result it returns is dropped inside, so that is 0 for a leak-free call).
fn peak_heap_bytes(f: impl FnOnce()) -> usize {
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    f();
    PEAK.load(Ordering::Relaxed) - base
}

const GRID: FrequencyGrid = FrequencyGrid {
    fmin_hz: 0.5,
    fmax_hz: 2000.0,
    points: 4096,
    log: true,
};

fn inputs(span_model: SpanModel) -> EngineInputs {
    let p = config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap();
    let mut inp = p.build(None);
    inp.track.span_model = span_model;
    inp
}

fn label(span_model: SpanModel) -> &'static str {
    match span_model {
        SpanModel::Exact => "exact",
        SpanModel::Elements => "elements7",
    }
}

fn bench_predict(c: &mut Criterion) {
    let mut g = c.benchmark_group("predict");
    g.sample_size(30);
    for sm in [SpanModel::Exact, SpanModel::Elements] {
        let inp = inputs(sm);
        let name = label(sm);
        let peak = peak_heap_bytes(|| {
            black_box(predict(&inp, inp.speed_mps, &GRID, 1000.0).unwrap());
        });
        let prepared_bytes = peak_heap_bytes(|| {
            let p = PreparedTrack::new(&inp, &GRID).unwrap();
            let r = predict_prepared(&p, &inp, inp.speed_mps, &GRID, 1000.0).unwrap();
            black_box((p, r));
        });
        eprintln!(
            "peak heap of one full prediction ({name}): {:.2} MiB; preparing + one prepared prediction: {:.2} MiB",
            peak as f64 / 1048576.0,
            prepared_bytes as f64 / 1048576.0
        );
        g.bench_function(format!("full_4096_log_0.5-2000Hz/{name}"), |b| {
            b.iter(|| black_box(predict(&inp, inp.speed_mps, &GRID, 1000.0).unwrap()))
        });
        // The per-speed part only: receptances and vehicle condensation prepared once per
        // track state (bit-identical result, see predict::PreparedTrack).
        let prepared = PreparedTrack::new(&inp, &GRID).unwrap();
        g.bench_function(format!("prepared_4096_log_0.5-2000Hz/{name}"), |b| {
            b.iter(|| {
                black_box(predict_prepared(&prepared, &inp, inp.speed_mps, &GRID, 1000.0).unwrap())
            })
        });
        // The same per-speed part the straightforward way (libm phase factors, one response
        // and one summary at a time): the same-run reference of the prepared row.
        g.bench_function(
            format!("prepared_reference_4096_log_0.5-2000Hz/{name}"),
            |b| {
                b.iter(|| {
                    black_box(
                        predict_prepared_reference(&prepared, &inp, inp.speed_mps, &GRID, 1000.0)
                            .unwrap(),
                    )
                })
            },
        );
        g.bench_function(format!("prepare_track_4096_log_0.5-2000Hz/{name}"), |b| {
            b.iter(|| black_box(PreparedTrack::new(&inp, &GRID).unwrap()))
        });
    }
    g.finish();
}

fn bench_receptance(c: &mut Criterion) {
    let inp = inputs(SpanModel::Exact);
    let model = coupled_model(&inp, inp.speed_mps).unwrap();
    let mut points = model.contact_positions_m.to_vec();
    points.push(model.sensor_position_m);
    let freq = GRID.frequencies();
    let exact = InfiniteTrack::new(&inp.track, &points);
    let mut el_track = inp.track.clone();
    el_track.span_model = SpanModel::Elements;
    let elements = InfiniteTrack::new(&el_track, &points);
    let sources = [0, 1, 2, 3];
    let reference: Vec<_> = freq
        .iter()
        .map(|f| exact.receptance(*f, &sources).unwrap())
        .collect();
    // Shortest finite rail (doubling the span count) whose receptances agree with the
    // exact infinite track to ≤ 1 % (complex) at every frequency of the grid; its mesh is
    // the paper's 7 elements per span (their own error is < 1e-3).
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
                    .map(|(a, b)| (a - b).norm() / a.norm())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        eprintln!("finite-element rail of {spans} spans: worst complex error {worst:.2e}");
        if worst <= 0.01 || spans >= 6400 {
            break fem;
        }
        spans *= 2;
    };
    eprintln!(
        "matched-accuracy finite rail: {spans} spans, {} DOFs",
        fem.dof_count()
    );
    let mut out = vec![num_complex::Complex64::new(0.0, 0.0); points.len() * sources.len()];
    let mut g = c.benchmark_group("receptance_4096");
    g.sample_size(10);
    g.bench_function("symplectic_exact", |b| {
        b.iter(|| {
            for f in &freq {
                exact.receptance_into(*f, &sources, &mut out).unwrap();
                black_box(&out);
            }
        })
    });
    g.bench_function("symplectic_elements7", |b| {
        b.iter(|| {
            for f in &freq {
                elements.receptance_into(*f, &sources, &mut out).unwrap();
                black_box(&out);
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

/// The fixed point as it was before the fast path (every pass a plain Sturm bisection,
/// `FiniteRail::frequency_hz`): the same-run reference of the modes ratio.
fn bisection_fixed_point(track: &symtrack::model::track::Track, s: &ModeSettings) -> Vec<f64> {
    let rail = FiniteRail::new(track, s);
    let (k0, k) = track.pad.effective_k0_and_exponent();
    let f0 = track.pad.f0_hz;
    (0..s.count)
        .map(|i| {
            let mut f = f0;
            loop {
                let f_new = rail.frequency_hz(storage_law(k0, f0, k, f), i);
                let change = (f_new - f).abs();
                f = f_new;
                if change < s.tolerance_hz {
                    return f;
                }
            }
        })
        .collect()
}

fn bench_modes(c: &mut Criterion) {
    let inp = inputs(SpanModel::Exact);
    let mut sleepers = inp.track.clone();
    sleepers.sleeper = Some(SleeperLayer {
        mass_kg: 120.0,
        foundation_stiffness_n_per_m: 6e7,
        foundation_damping_n_s_per_m: 0.0,
    });
    let mut g = c.benchmark_group("modes");
    g.sample_size(20);
    g.bench_function("20_modes_fixed_point", |b| {
        b.iter(|| black_box(natural_frequencies(&inp.track, &inp.modes).unwrap()))
    });
    g.bench_function("20_modes_fixed_point_sleepers", |b| {
        b.iter(|| black_box(natural_frequencies(&sleepers, &inp.modes).unwrap()))
    });
    g.bench_function("20_modes_plain_bisection", |b| {
        b.iter(|| black_box(bisection_fixed_point(&inp.track, &inp.modes)))
    });
    g.bench_function("20_modes_plain_bisection_sleepers", |b| {
        b.iter(|| black_box(bisection_fixed_point(&sleepers, &inp.modes)))
    });
    g.finish();
}

fn bench_threads(c: &mut Criterion) {
    let freq = GRID.frequencies();
    let mut g = c.benchmark_group("condense_grid_4096");
    g.sample_size(30);
    for sm in [SpanModel::Exact, SpanModel::Elements] {
        let inp = inputs(sm);
        let model = coupled_model(&inp, inp.speed_mps).unwrap();
        for threads in [1, 2] {
            g.bench_function(format!("{}/threads_{threads}", label(sm)), |b| {
                b.iter(|| {
                    let mut n = 0;
                    model
                        .condense_grid_threads(&freq, threads, |c| {
                            black_box(&c);
                            n += 1;
                        })
                        .unwrap();
                    n
                })
            });
        }
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_predict,
    bench_threads,
    bench_receptance,
    bench_modes
);
criterion_main!(benches);
