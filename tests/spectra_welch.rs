//! Welch scaling against independently computed values, Parseval, streaming vs
//! batch, gaps, and bad input.

use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, StandardNormal};
use symtrack::spectra::edof::{hann50_edof, overlap_correlation, welch_edof};
use symtrack::spectra::window::enbw_bins;
use symtrack::spectra::*;

fn noise(seed: u64, len: usize, sigma: f64) -> Vec<f64> {
    let mut rng = SmallRng::seed_from_u64(seed);
    (0..len)
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            sigma * z
        })
        .collect()
}

fn cfg(n: usize, frac: f64, window: WindowKind, detrend: Detrend) -> WelchConfig {
    WelchConfig {
        segment_len: n,
        overlap_fraction: frac,
        window,
        detrend,
    }
}

fn q() -> QualityConfig {
    QualityConfig::default()
}

#[test]
fn bin_centred_sine_amplitude_is_exact() {
    // A·sin at an exact bin frequency: peak bin P_k·Δf·ENBW = A²/2 and the three
    // bins k−1..k+1 hold all the power (Hann leaks only to ±1 bin). Both are
    // identities, so the tolerance is round-off (1e-10 relative).
    let (fs, n, a) = (1000.0, 500, 3.0);
    let k0 = 60;
    let f0 = k0 as f64 * fs / n as f64;
    let x: Vec<f64> = (0..10_000)
        .map(|i| a * (std::f64::consts::TAU * f0 * i as f64 / fs + 0.3).sin())
        .collect();
    for window in [WindowKind::Hann, WindowKind::Rectangular] {
        let est = welch(&x, fs, &cfg(n, 0.5, window, Detrend::Mean), &q()).unwrap();
        let df = est.bin_width_hz();
        let enbw = enbw_bins(&window.samples(n));
        let peak = est.psd[k0] * df * enbw;
        assert!(
            (peak - a * a / 2.0).abs() < 1e-10 * a * a,
            "{window:?}: {peak}"
        );
        let power: f64 = est.psd[k0 - 1..=k0 + 1].iter().sum::<f64>() * df;
        assert!(
            (power - a * a / 2.0).abs() < 1e-10 * a * a,
            "{window:?}: {power}"
        );
    }
}

#[test]
fn off_bin_sine_power_within_0p1_percent() {
    // Sine between bins: Hann sidelobes fall 18 dB/octave, so ±20 bins hold all but
    // ~1e-6 of the power. Tolerance 0.1 % (the brief's accuracy target); a wrong
    // one-sided factor or window normalisation is off by ≥ 33 %.
    let (fs, n, a) = (12_800.0, 2048, 0.7);
    let f0 = 1234.567;
    let x: Vec<f64> = (0..64_000)
        .map(|i| a * (std::f64::consts::TAU * f0 * i as f64 / fs).sin())
        .collect();
    for window in [WindowKind::Hann, WindowKind::Hamming, WindowKind::Blackman] {
        let est = welch(&x, fs, &cfg(n, 0.5, window, Detrend::Mean), &q()).unwrap();
        let df = est.bin_width_hz();
        let k0 = (f0 / df).round() as usize;
        let power: f64 = est.psd[k0 - 20..=k0 + 20].iter().sum::<f64>() * df;
        let rel = (power / (a * a / 2.0) - 1.0).abs();
        assert!(rel < 1e-3, "{window:?}: power {power}, rel err {rel}");
    }
}

#[test]
fn parseval_holds_exactly_per_record() {
    // Σ_k Ŝ_k Δf equals the mean over segments of Σ(w·x_d)²/Σw² (DFT Parseval
    // with the one-sided fold), an identity: tolerance 1e-12 relative.
    let fs = 12_800.0;
    let x = noise(1, 50_000, 2.0);
    for (n, frac, window, detrend) in [
        (1024, 0.5, WindowKind::Hann, Detrend::Mean),
        (1001, 0.5, WindowKind::Hamming, Detrend::Linear),
        (512, 0.0, WindowKind::Rectangular, Detrend::None),
        (777, 0.75, WindowKind::Blackman, Detrend::Mean),
    ] {
        let c = cfg(n, frac, window, detrend);
        let est = welch(&x, fs, &c, &q()).unwrap();
        let w = window.samples(n);
        let energy: f64 = w.iter().map(|v| v * v).sum();
        let hop = c.hop_len();
        let mut total = 0.0;
        let mut k = 0;
        let mut start = 0;
        while start + n <= x.len() {
            let seg = &x[start..start + n];
            let mean = seg.iter().sum::<f64>() / n as f64;
            let nbar = (n as f64 - 1.0) / 2.0;
            let slope = seg
                .iter()
                .enumerate()
                .map(|(i, v)| (i as f64 - nbar) * v)
                .sum::<f64>()
                / (0..n).map(|i| (i as f64 - nbar).powi(2)).sum::<f64>();
            total += seg
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    let d = match detrend {
                        Detrend::None => v,
                        Detrend::Mean => v - mean,
                        Detrend::Linear => v - mean - slope * (i as f64 - nbar),
                    };
                    (d * w[i]).powi(2)
                })
                .sum::<f64>()
                / energy;
            k += 1;
            start += hop;
        }
        let expected = total / k as f64;
        let got = est.mean_square();
        assert_eq!(est.n_segments, k);
        assert!(
            (got / expected - 1.0).abs() < 1e-12,
            "N={n}: {got} vs {expected}"
        );
    }
}

#[test]
fn white_noise_level_is_two_sigma_squared_over_fs() {
    // E[Ŝ_k] = 2σ²/f_s for interior bins (k ≥ 2 so mean removal does not bias).
    // The average over 511 bins and 249 segments of 128 000 samples has a
    // relative standard error ≈ sqrt(1.5/128 000) ≈ 0.34 % (Hann ENBW 1.5
    // bins); tolerance 1.5 % ≈ 4.4 SE. A missing one-sided factor 2 or a
    // wrong window normalisation (×1.5 or more) fails by far.
    let (fs, sigma) = (12_800.0, 0.8);
    let x = noise(7, 128_000, sigma);
    let est = welch(
        &x,
        fs,
        &cfg(1024, 0.5, WindowKind::Hann, Detrend::Mean),
        &q(),
    )
    .unwrap();
    let interior = &est.psd[2..est.psd.len() - 1];
    let mean = interior.iter().sum::<f64>() / interior.len() as f64;
    let expected = 2.0 * sigma * sigma / fs;
    assert!(
        (mean / expected - 1.0).abs() < 0.015,
        "{mean} vs {expected}"
    );
    assert_eq!(est.n_segments, 249);
    assert!((est.edof - hann50_edof(249)).abs() < 1e-9 * est.edof);
}

fn push_in_blocks(
    x: &[f64],
    fs: f64,
    c: &WelchConfig,
    sizes: &mut dyn FnMut() -> usize,
) -> WelchEstimate {
    let mut s = WelchStream::new(fs, c.clone(), q()).unwrap();
    let mut i = 0;
    let mut seq = 100;
    while i < x.len() {
        let len = sizes().min(x.len() - i);
        let meta = BlockMeta {
            seq: Some(seq),
            start_time_s: Some(i as f64 / fs),
        };
        let r = s.push_block(&x[i..i + len], meta).unwrap();
        assert!(r.gaps.is_empty(), "no gap expected at {i}");
        i += len;
        seq += 1;
    }
    s.estimate().unwrap()
}

#[test]
fn streaming_equals_batch_bit_for_bit() {
    // Same samples, any block partition → the same segments in the same order →
    // identical floating-point operations: exact equality is required.
    let fs = 12_800.0;
    let x = noise(3, 40_000, 1.0);
    for c in [
        cfg(1024, 0.5, WindowKind::Hann, Detrend::Mean),
        cfg(1000, 0.75, WindowKind::Blackman, Detrend::Linear),
        cfg(333, 0.0, WindowKind::Rectangular, Detrend::None),
    ] {
        let batch = welch(&x, fs, &c, &q()).unwrap();
        let mut rng = SmallRng::seed_from_u64(11);
        let sizes: [&mut dyn FnMut() -> usize; 5] = [
            &mut || 1,
            &mut || 7,
            &mut || 1024,
            &mut || 100_000,
            &mut || rand::Rng::random_range(&mut rng, 0..3000),
        ];
        for size in sizes {
            let streamed = push_in_blocks(&x, fs, &c, size);
            assert_eq!(streamed.psd, batch.psd);
            assert_eq!(streamed.n_segments, batch.n_segments);
            assert_eq!(streamed.edof, batch.edof);
            assert_eq!(streamed.freq_hz, batch.freq_hz);
        }
    }
}

#[test]
fn intermediate_estimates_do_not_disturb_the_stream() {
    let fs = 1000.0;
    let x = noise(4, 10_000, 1.0);
    let c = cfg(256, 0.5, WindowKind::Hann, Detrend::Mean);
    let mut s = WelchStream::new(fs, c.clone(), q()).unwrap();
    for chunk in x.chunks(300) {
        s.push(chunk);
        let _ = s.estimate(); // must not change the state
    }
    assert_eq!(
        s.estimate().unwrap().psd,
        welch(&x, fs, &c, &q()).unwrap().psd
    );
}

/// Expected estimate when segments come from independent runs: weighted mean of
/// the per-run batch estimates.
fn combine(runs: &[&[f64]], fs: f64, c: &WelchConfig) -> (Vec<f64>, Vec<usize>) {
    let ests: Vec<WelchEstimate> = runs
        .iter()
        .map(|r| welch(r, fs, c, &q()).unwrap())
        .collect();
    let k: usize = ests.iter().map(|e| e.n_segments).sum();
    let psd = (0..ests[0].psd.len())
        .map(|i| {
            ests.iter()
                .map(|e| e.psd[i] * e.n_segments as f64)
                .sum::<f64>()
                / k as f64
        })
        .collect();
    (psd, ests.iter().map(|e| e.n_segments).collect())
}

fn assert_close(a: &[f64], b: &[f64], rel: f64) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= rel * y.abs().max(1e-300),
            "bin {i}: {x} vs {y}"
        );
    }
}

#[test]
fn dropped_block_is_reported_and_segments_never_straddle_it() {
    // Blocks of 500 samples, block seq 10 dropped. The estimate must equal the
    // combination of the two contiguous parts (only the FFT pairing differs,
    // so 1e-12 relative), with the EDOF of two independent runs.
    let fs = 2000.0;
    let c = cfg(1024, 0.5, WindowKind::Hann, Detrend::Mean);
    let x = noise(5, 20_000, 1.0);
    let mut s = WelchStream::new(fs, c.clone(), q()).unwrap();
    let mut gaps = Vec::new();
    for (seq, block) in x.chunks(500).enumerate() {
        if seq == 10 {
            continue;
        }
        let r = s
            .push_block(
                block,
                BlockMeta {
                    seq: Some(seq as u64),
                    start_time_s: None,
                },
            )
            .unwrap();
        gaps.extend(r.gaps);
    }
    assert_eq!(gaps.len(), 1);
    assert_eq!(
        gaps[0].reason,
        GapReason::MissingBlocks {
            expected_seq: 10,
            got_seq: 11
        }
    );
    assert_eq!(gaps[0].at_sample, 5000);
    let est = s.estimate().unwrap();
    let (psd, runs) = combine(&[&x[..5000], &x[5500..]], fs, &c);
    assert_eq!(est.segments_per_run, runs);
    assert_close(&est.psd, &psd, 1e-12);
    assert_eq!(est.gaps, gaps);
    // Estimates serialise (e.g. for reports); the gap reason is tagged.
    let json = serde_json::to_string(&est).unwrap();
    assert!(
        json.contains(r#""reason":{"kind":"missing_blocks","expected_seq":10,"got_seq":11}"#),
        "{}",
        &json[..200]
    );
    let rho = overlap_correlation(&WindowKind::Hann.samples(1024), 512);
    assert!((est.edof - welch_edof(&rho, &runs)).abs() < 1e-12 * est.edof);
    assert!(est.edof > hann50_edof(est.n_segments)); // runs are independent
}

#[test]
fn timestamp_jump_is_a_gap_but_jitter_is_not() {
    let fs = 1000.0;
    let c = cfg(256, 0.5, WindowKind::Hann, Detrend::Mean);
    let x = noise(6, 6000, 1.0);
    let mut s = WelchStream::new(fs, c.clone(), q()).unwrap();
    let mut gaps = Vec::new();
    // ±0.2-sample jitter on every block start: consecutive starts differ from
    // the expectation by 0.4 sample, below the half-sample threshold.
    for (i, block) in x[..3000].chunks(100).enumerate() {
        let jitter = if i % 2 == 0 { 0.2 } else { -0.2 } / fs;
        gaps.extend(
            s.push_block(
                block,
                BlockMeta {
                    seq: None,
                    start_time_s: Some(i as f64 * 0.1 + jitter),
                },
            )
            .unwrap()
            .gaps,
        );
    }
    assert!(gaps.is_empty(), "{gaps:?}");
    // Next block starts 37 samples late.
    let t = 3.0 + 37.0 / fs;
    let r = s
        .push_block(
            &x[3000..],
            BlockMeta {
                seq: None,
                start_time_s: Some(t),
            },
        )
        .unwrap();
    assert_eq!(r.gaps.len(), 1);
    match r.gaps[0].reason {
        GapReason::TimeJump {
            missing_samples, ..
        } => assert_eq!(missing_samples, 37),
        other => panic!("unexpected {other:?}"),
    }
    let est = s.estimate().unwrap();
    let (psd, runs) = combine(&[&x[..3000], &x[3000..]], fs, &c);
    assert_eq!(est.segments_per_run, runs);
    assert_close(&est.psd, &psd, 1e-12);
    // Time going backwards by more than half a sample: rejected, state unchanged.
    let before = s.samples_received();
    let e = s
        .push_block(
            &x[..10],
            BlockMeta {
                seq: None,
                start_time_s: Some(5.0),
            },
        )
        .unwrap_err();
    assert!(matches!(e, SpectraError::TimeWentBackwards { .. }), "{e}");
    assert_eq!(s.samples_received(), before);
    let e = s
        .push_block(
            &x[..10],
            BlockMeta {
                seq: None,
                start_time_s: Some(f64::NAN),
            },
        )
        .unwrap_err();
    assert!(matches!(e, SpectraError::NonFiniteTimestamp { .. }));
}

#[test]
fn sequence_going_backwards_is_rejected() {
    let mut s =
        WelchStream::new(100.0, cfg(16, 0.5, WindowKind::Hann, Detrend::Mean), q()).unwrap();
    s.push_block(
        &[1.0; 4],
        BlockMeta {
            seq: Some(5),
            start_time_s: None,
        },
    )
    .unwrap();
    for seq in [5, 4, 0] {
        let e = s
            .push_block(
                &[1.0; 4],
                BlockMeta {
                    seq: Some(seq),
                    start_time_s: None,
                },
            )
            .unwrap_err();
        assert_eq!(
            e,
            SpectraError::SequenceNotIncreasing {
                previous: 5,
                got: seq
            }
        );
        assert!(e.to_string().contains("seq"));
    }
    assert_eq!(s.samples_received(), 4);
}

#[test]
fn non_finite_samples_split_the_stream() {
    // NaN/inf inside a block: dropped, reported as a gap, the rest used.
    let fs = 1000.0;
    let c = cfg(128, 0.5, WindowKind::Hann, Detrend::Mean);
    let mut x = noise(8, 4000, 1.0);
    x[1500] = f64::NAN;
    x[1501] = f64::INFINITY;
    x[2999] = f64::NEG_INFINITY;
    let mut s = WelchStream::new(fs, c.clone(), q()).unwrap();
    let mut gaps = Vec::new();
    for block in x.chunks(700) {
        gaps.extend(s.push(block).gaps);
    }
    assert_eq!(gaps.len(), 2);
    assert_eq!(
        gaps[0],
        Gap {
            at_sample: 1500,
            reason: GapReason::NonFiniteSamples { count: 2 }
        }
    );
    assert_eq!(
        gaps[1],
        Gap {
            at_sample: 2999,
            reason: GapReason::NonFiniteSamples { count: 1 }
        }
    );
    let est = s.estimate().unwrap();
    assert_eq!(est.quality.n_non_finite_samples, 3);
    assert_eq!(est.quality.n_valid_samples, 3997);
    let (psd, runs) = combine(&[&x[..1500], &x[1502..2999], &x[3000..]], fs, &c);
    assert_eq!(est.segments_per_run, runs);
    assert_close(&est.psd, &psd, 1e-12);
    // The batch API refuses instead, naming the index.
    let e = welch(&x, fs, &c, &q()).unwrap_err();
    assert_eq!(e.to_string(), "sample 1500 is NaN: samples must be finite");
}

#[test]
fn bad_inputs_are_errors_with_reasons() {
    let c = cfg(64, 0.5, WindowKind::Hann, Detrend::Mean);
    let x = noise(9, 1000, 1.0);
    for fs in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = welch(&x, fs, &c, &q()).unwrap_err();
        assert!(matches!(e, SpectraError::InvalidSampleRate { .. }));
        assert!(e.to_string().contains("sample_rate_hz"), "{e}");
        assert!(WelchStream::new(fs, c.clone(), q()).is_err());
    }
    assert_eq!(
        welch(&[], 100.0, &c, &q()).unwrap_err(),
        SpectraError::NotEnoughSamples { needed: 64, got: 0 }
    );
    assert_eq!(
        welch(&[1.0], 100.0, &c, &q()).unwrap_err(),
        SpectraError::NotEnoughSamples { needed: 64, got: 1 }
    );
    assert_eq!(
        welch(&x[..63], 100.0, &c, &q()).unwrap_err(),
        SpectraError::NotEnoughSamples {
            needed: 64,
            got: 63
        }
    );
    let e = welch(&[0.0; 1000], 100.0, &c, &q()).unwrap_err();
    assert_eq!(e, SpectraError::AllZero { len: 1000 });
    let mut y = x.clone();
    y[10] = f64::INFINITY;
    assert!(matches!(
        welch(&y, 100.0, &c, &q()).unwrap_err(),
        SpectraError::NonFiniteSample { index: 10, .. }
    ));
    for (n, frac) in [(0, 0.5), (1, 0.5), (64, 1.0), (64, -0.5), (64, f64::NAN)] {
        let e = welch(
            &x,
            100.0,
            &cfg(n, frac, WindowKind::Hann, Detrend::Mean),
            &q(),
        )
        .unwrap_err();
        assert!(matches!(e, SpectraError::InvalidConfig { .. }), "{e}");
    }
    let bad_q = QualityConfig {
        clip_run_len: 0,
        ..q()
    };
    assert!(matches!(
        welch(&x, 100.0, &c, &bad_q).unwrap_err(),
        SpectraError::InvalidConfig {
            field: "clip_run_len",
            ..
        }
    ));
    // Stream: nothing yet, or only short runs.
    let mut s = WelchStream::new(100.0, c.clone(), q()).unwrap();
    assert_eq!(
        s.estimate().unwrap_err(),
        SpectraError::NoCompleteSegment {
            longest_run: 0,
            segment_len: 64
        }
    );
    s.push(&[]);
    s.push(&x[..40]);
    s.push(&[f64::NAN]);
    s.push(&x[..40]);
    assert_eq!(
        s.estimate().unwrap_err(),
        SpectraError::NoCompleteSegment {
            longest_run: 40,
            segment_len: 64
        }
    );
}

#[test]
fn clipping_is_flagged_or_rejected() {
    let fs = 1000.0;
    let c = cfg(256, 0.5, WindowKind::Hann, Detrend::Mean);
    let mut x: Vec<f64> = noise(10, 5000, 1.0)
        .into_iter()
        .map(|v| v.clamp(-2.5, 2.5))
        .collect();
    // Noise clamped at ±2.5 only rarely holds 8 samples in a row; force one such run.
    for v in &mut x[1000..1012] {
        *v = 2.5;
    }
    let est = welch(&x, fs, &c, &q()).unwrap();
    let clip = est.quality.clipping.expect("12 samples held at max |x|");
    assert_eq!(clip.value, 2.5);
    assert!(clip.run_len >= 12);
    let reject = QualityConfig {
        reject_clipped: true,
        ..q()
    };
    let e = welch(&x, fs, &c, &reject).unwrap_err();
    assert!(matches!(e, SpectraError::Clipped { value: 2.5, .. }), "{e}");
    assert!(e.to_string().contains("clipped"));
    // Unclipped noise is not flagged.
    assert_eq!(
        welch(&noise(10, 5000, 1.0), fs, &c, &q())
            .unwrap()
            .quality
            .clipping,
        None
    );
}

#[test]
fn nothing_panics_on_odd_inputs() {
    // Every combination must return Ok or Err, never panic (a panic fails the test).
    let inputs: Vec<Vec<f64>> = vec![
        vec![],
        vec![1.0],
        vec![1.0, -1.0],
        vec![f64::MAX, -f64::MAX, f64::MAX],
        vec![f64::MIN_POSITIVE; 10],
        vec![1e300; 100],
        noise(12, 257, 1.0),
        vec![f64::NAN; 50],
    ];
    for x in &inputs {
        for n in [0, 1, 2, 3, 4, 7, 64, 256, 1000] {
            for frac in [0.0, 0.5, 0.99] {
                for window in [
                    WindowKind::Hann,
                    WindowKind::Hamming,
                    WindowKind::Blackman,
                    WindowKind::Rectangular,
                ] {
                    for detrend in [Detrend::None, Detrend::Mean, Detrend::Linear] {
                        let c = cfg(n, frac, window, detrend);
                        for fs in [1.0, 12_800.0, 0.0] {
                            if let Ok(e) = welch(x, fs, &c, &q()) {
                                let _ = e.band_spectrum(BandKind::ThirdOctave, 0.1, 1e5);
                                let _ = e.bin_confidence_factors(0, 0.9);
                                let _ = e.bin_confidence_factors(10_000, 0.9);
                            }
                            if let Ok(mut s) = WelchStream::new(fs, c.clone(), q()) {
                                s.push(x);
                                let _ = s.push_block(
                                    x,
                                    BlockMeta {
                                        seq: Some(0),
                                        start_time_s: Some(0.0),
                                    },
                                );
                                let _ = s.estimate();
                            }
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn bin_confidence_interval_uses_half_edof_at_dc_and_nyquist() {
    let x = noise(13, 8192, 1.0);
    let est = welch(
        &x,
        1000.0,
        &cfg(256, 0.5, WindowKind::Hann, Detrend::Mean),
        &q(),
    )
    .unwrap();
    assert_eq!(est.bin_edof(1), est.edof);
    assert_eq!(est.bin_edof(0), est.edof / 2.0);
    assert_eq!(est.bin_edof(128), est.edof / 2.0);
    assert_eq!(est.bin_edof(129), 0.0);
    let f = est.bin_confidence_factors(5, 0.9).unwrap();
    assert!(f.lower < 1.0 && f.upper > 1.0);
    assert!(est.bin_confidence_factors(129, 0.9).is_err());
}
