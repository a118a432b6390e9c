//! Welch PSD benchmarks: batch estimate of a 10 s record at 12.8 kHz
//! (targets ≤ 2 ms), streaming ingest rate (target ≥ 50 Msamples/s) and band
//! aggregation with exact band EDOF.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use symtrack::spectra::{BandKind, BlockMeta, QualityConfig, WelchConfig, WelchStream, welch};

const FS_HZ: f64 = 12_800.0;
const RECORD_LEN: usize = 128_000; // 10 s

/// Deterministic broadband test record (LCG noise + a tone), no RNG crate cost.
fn record() -> Vec<f64> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..RECORD_LEN)
        .map(|i| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            u + 0.3 * (std::f64::consts::TAU * 437.0 * i as f64 / FS_HZ).sin()
        })
        .collect()
}

fn bench_batch(c: &mut Criterion) {
    let x = record();
    let q = QualityConfig::default();
    let mut g = c.benchmark_group("welch_batch_10s_12k8");
    g.throughput(Throughput::Elements(RECORD_LEN as u64));
    for n in [2048usize, 4096] {
        let cfg = WelchConfig {
            segment_len: n,
            ..Default::default()
        };
        g.bench_with_input(BenchmarkId::new("hann50", n), &cfg, |b, cfg| {
            b.iter(|| welch(black_box(&x), FS_HZ, cfg, &q).unwrap())
        });
    }
    g.finish();
}

fn bench_stream(c: &mut Criterion) {
    let x = record();
    let mut g = c.benchmark_group("welch_stream_ingest");
    g.throughput(Throughput::Elements(RECORD_LEN as u64));
    for block in [64usize, 1024] {
        let cfg = WelchConfig::default(); // 4096 Hann 50 %
        let mut s = WelchStream::new(FS_HZ, cfg, QualityConfig::default()).unwrap();
        let mut seq = 0u64;
        g.bench_function(BenchmarkId::new("push_block_4096_hann50", block), |b| {
            b.iter(|| {
                for chunk in x.chunks(block) {
                    seq += 1;
                    let meta = BlockMeta {
                        seq: Some(seq),
                        start_time_s: None,
                    };
                    black_box(s.push_block(black_box(chunk), meta).unwrap());
                }
            })
        });
    }
    g.finish();
}

fn bench_bands(c: &mut Criterion) {
    let x = record();
    let est = welch(
        &x,
        FS_HZ,
        &WelchConfig::default(),
        &QualityConfig::default(),
    )
    .unwrap();
    let model = est.band_edof_model().unwrap();
    let mut g = c.benchmark_group("band_spectrum_third_octave_4096");
    g.bench_function("with_cached_model", |b| {
        b.iter(|| {
            est.band_spectrum_with_model(BandKind::ThirdOctave, 1.0, FS_HZ / 2.0, Some(&model))
        })
    });
    g.bench_function("building_model", |b| {
        b.iter(|| est.band_spectrum(BandKind::ThirdOctave, 1.0, FS_HZ / 2.0))
    });
    g.finish();
}

criterion_group!(benches, bench_batch, bench_stream, bench_bands);
criterion_main!(benches);
