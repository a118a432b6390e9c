//! Identification benchmarks (figures in BENCHMARKS.md, "Identification"): one passage,
//! 2 sensors, 8192-sample Hann Welch segments at 5120 Hz (4097-bin spectra; the fitted
//! band 10–1200 Hz holds 1904 bins, every 2nd enters the likelihood), on one core:
//! - `identify/passage`: the per-passage work — speed tail of the prepared grid
//!   (`TrackGrid::spectra_at`), bin selection for both sensors, the fit (both generator
//!   states, K0 search, profile interval, Fisher, GLRT); target ≤ 100 ms;
//! - `identify/spectra_at` and `identify/fit` separately;
//! - `identify/prepare` (once per site, printed from one timed run, not a target).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;
use symtrack::monitor::identify::{
    GridSpec, IdentifyConfig, MeasuredBins, PassageData, TrackGrid, fit,
};
use symtrack::simulation::{
    ModelSpectrum, PAPER_GENERATOR, PassageSpec, SENSOR_CHANNEL, synthesize_passage,
};
use symtrack::spectra::{QualityConfig, WelchConfig, welch};

const FS: f64 = 5120.0;
const SEG: usize = 8192;
const SPEED: f64 = 22.2;

fn bench(c: &mut Criterion) {
    let loaded = symtrack::config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap();
    let inputs = loaded.build(Some(false));
    let mut spec = GridSpec::new(FS, SEG, PAPER_GENERATOR);
    spec.sensor_offsets_m = vec![inputs.sensor_offset_m];
    let t = Instant::now();
    let grid = TrackGrid::prepare(&inputs, &spec).unwrap();
    eprintln!(
        "identify/prepare: {:.2} s ({} nodes x 2 generator states, {} bins, oversample {})",
        t.elapsed().as_secs_f64(),
        grid.node_scales().len(),
        grid.bins().1,
        grid.kernel().oversample
    );
    let mut faulty = inputs.clone();
    faulty.track.pad.k0_n_per_m *= 0.8;
    let m =
        ModelSpectrum::predict_fine(&faulty, SENSOR_CHANNEL, SPEED, 0.5, FS / 2.0, f64::INFINITY)
            .unwrap();
    let wcfg = WelchConfig {
        segment_len: SEG,
        ..Default::default()
    };
    let est: Vec<_> = (0..2)
        .map(|s| {
            let r = synthesize_passage(
                &m,
                &PassageSpec {
                    sample_rate_hz: FS,
                    duration_s: 10.0,
                    seed: 40 + s,
                    ..PassageSpec::new(SPEED)
                },
            )
            .unwrap();
            let a = (r.passage.start_s * FS) as usize;
            let b = (r.passage.end_s * FS) as usize;
            welch(&r.samples[a..b], FS, &wcfg, &QualityConfig::default()).unwrap()
        })
        .collect();
    let cfg = IdentifyConfig::default();
    let noise = symtrack::monitor::DEFAULT_NOISE_FLOOR_PSD;
    let identify = || {
        let spectra = grid.spectra_at(SPEED).unwrap();
        let sensors = est
            .iter()
            .map(|e| MeasuredBins::select(&grid, &spectra, e, 0, noise, 1.0).unwrap())
            .collect();
        fit(&grid, &[PassageData { spectra, sensors }], &cfg).unwrap()
    };
    let r = identify();
    eprintln!(
        "identify: K0 scale {:.4} [{:.4}, {:.4}], Λ {:.1}, bins {}",
        r.k0_scale, r.k0_scale_interval.0, r.k0_scale_interval.1, r.glrt.statistic, r.n_bins
    );
    let mut g = c.benchmark_group("identify");
    g.sample_size(20);
    g.bench_function("passage", |b| b.iter(|| black_box(identify())));
    g.bench_function("spectra_at", |b| {
        b.iter(|| black_box(grid.spectra_at(SPEED).unwrap()))
    });
    let spectra = grid.spectra_at(SPEED).unwrap();
    let sensors: Vec<_> = est
        .iter()
        .map(|e| MeasuredBins::select(&grid, &spectra, e, 0, noise, 1.0).unwrap())
        .collect();
    let data = [PassageData { spectra, sensors }];
    g.bench_function("fit", |b| {
        b.iter(|| black_box(fit(&grid, &data, &cfg).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
