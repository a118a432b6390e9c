//! Synthetic passages, test 1: the generator produces what it claims.
//!
//! * A long record (flat envelope, no noise) has the engine's predicted PSD: its Welch
//!   estimate lies within the 99 % chi-square interval of the prediction in ≥ 97 % of the
//!   bins, and the mean log ratio is within 0.1 dB. The reference PSD is computed by
//!   `predict()` directly at the Welch bin frequencies, independent of the synthesiser's
//!   log–log interpolation.
//! * Same seed → identical record; different seed → a different, uncorrelated one.
//! * The envelope, the noise floor and the mains hum have the requested levels.

use std::path::Path;
use symtrack::config;
use symtrack::predict::EngineInputs;
use symtrack::predict::{FrequencyGrid, predict};
use symtrack::simulation::*;
use symtrack::spectra::{QualityConfig, WelchConfig, welch};

fn paper() -> EngineInputs {
    config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap()
    .build(None)
}

fn flat_spec(speed_mps: f64, duration_s: f64, seed: u64) -> PassageSpec {
    PassageSpec {
        ramp_s: 0.0,
        quiet_s: 0.0,
        noise_floor_psd: 0.0,
        duration_s,
        seed,
        ..PassageSpec::new(speed_mps)
    }
}

#[test]
fn long_record_matches_the_predicted_psd_within_its_chi_square_band() {
    let inputs = paper();
    let v = inputs.speed_mps;
    // 120 s at 5120 Hz, Welch Hann 65 536 / 50 %: Δf = 0.078 Hz, K = 17 segments,
    // ν ≈ 32 per bin. The long segment matters: the predicted PSD carries the inter-wheel
    // interference ripple (period 1/(wheel-4 lag) ≈ 1.5 Hz at 22.2 m/s), which a shorter
    // segment's Hann kernel would smooth — a true Welch bias, not a generator error (with
    // 8192 samples, Δf = 0.625 Hz, ≈ 3 % of the bins above 1.3 kHz fall outside).
    let spec = flat_spec(v, 120.0, 11);
    let rec = synthesize(&inputs, &Fault::Healthy, &spec).unwrap();
    assert_eq!(rec.samples.len(), 614_400);
    assert_eq!(
        rec.passage,
        PassageInterval {
            start_s: 0.0,
            end_s: 120.0
        }
    );
    let wc = WelchConfig {
        segment_len: 65_536,
        ..Default::default()
    };
    let est = welch(
        &rec.samples,
        spec.sample_rate_hz,
        &wc,
        &QualityConfig::default(),
    )
    .unwrap();
    let df = est.bin_width_hz();
    // Bins from 10 Hz (the record's interesting band; below, the PSD is steep and tiny) to
    // 0.9 f_s/2 = 2304 Hz: ≈ 29 000 bins.
    let k0 = (10.0 / df).ceil() as usize;
    let k1 = (0.9 * spec.sample_rate_hz / 2.0 / df).floor() as usize;
    let grid = FrequencyGrid {
        fmin_hz: k0 as f64 * df,
        fmax_hz: k1 as f64 * df,
        points: k1 - k0 + 1,
        log: false,
    };
    let pred = predict(&inputs, v, &grid, f64::INFINITY).unwrap();
    let reference = pred.psd_of(SENSOR_CHANNEL).unwrap();
    let mut outside = 0;
    let mut sum_db = 0.0;
    for (i, k) in (k0..=k1).enumerate() {
        assert!((pred.frequency_hz[i] / est.freq_hz[k] - 1.0).abs() < 1e-9);
        let s_hat = est.psd[k];
        let ci = est.bin_confidence_factors(k, 0.99).unwrap();
        // ν Ŝ/S ~ χ²_ν: S lies in [lower·Ŝ, upper·Ŝ] with probability 0.99.
        if !(reference[i] >= ci.lower * s_hat && reference[i] <= ci.upper * s_hat) {
            outside += 1;
        }
        sum_db += 10.0 * (s_hat / reference[i]).log10();
    }
    let n = (k1 - k0 + 1) as f64;
    let frac = outside as f64 / n;
    // E[ln(χ²_ν/ν)] = ψ(ν/2) − ln(ν/2) ≈ −1/ν − 1/(3ν²): −0.137 dB for ν = 32. Remove it.
    let nu = est.edof;
    let mean_db = sum_db / n + 10.0 / std::f64::consts::LN_10 * (1.0 / nu + 1.0 / (3.0 * nu * nu));
    eprintln!(
        "bins {k0}..={k1}: {outside} outside the 99 % band ({:.2} %), mean log ratio {mean_db:+.4} dB, ν = {nu:.1}",
        100.0 * frac
    );
    // Nominal 1 % outside (measured ≈ 0.9 %). 3 % leaves room for the residual smoothing
    // of the ripple by the Hann kernel and the bins' pairwise correlation (which widens the
    // spread of the count), yet catches any shaping error of a few tenths of a dB over
    // a sizeable part of the band (the 8192-sample variant above shows it would).
    assert!(
        frac <= 0.03,
        "{:.2} % of bins outside the 99 % band",
        100.0 * frac
    );
    // Per-bin log-ratio sd ≈ 4.34·√(2/ν) = 1.1 dB; ≈ 29 000 bins, pairwise correlated
    // (≈ 15 000 independent) ⇒ sd of the mean ≈ 0.01 dB. 0.1 dB = 10 sd: anything larger
    // is a scaling error (a factor 2 would be 3 dB; a missing f_s/N factor far more).
    assert!(mean_db.abs() < 0.1, "mean log ratio {mean_db} dB");
}

#[test]
fn seeds_reproduce_and_differ() {
    let inputs = paper();
    let spec = flat_spec(inputs.speed_mps, 4.0, 5);
    let a = synthesize(&inputs, &Fault::Healthy, &spec).unwrap();
    let b = synthesize(&inputs, &Fault::Healthy, &spec).unwrap();
    assert_eq!(a.samples, b.samples, "same seed, same record");
    let c = synthesize(
        &inputs,
        &Fault::Healthy,
        &PassageSpec {
            seed: 6,
            ..spec.clone()
        },
    )
    .unwrap();
    assert_eq!(a.samples.len(), c.samples.len());
    assert_ne!(a.samples, c.samples);
    // Independent realisations are uncorrelated: with ≈ 20 000 samples and a spectrum a
    // few hundred Hz wide (≳ 2000 independent values) the sample correlation has sd
    // ≲ 0.02, so 0.1 is > 4 sd.
    let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    let rho = dot(&a.samples, &c.samples)
        / (dot(&a.samples, &a.samples) * dot(&c.samples, &c.samples)).sqrt();
    assert!(rho.abs() < 0.1, "correlation between seeds 5 and 6: {rho}");
    // The noise has its own stream: adding noise keeps the vibration realisation
    // (difference = noise only, whose variance is N0 f_s/2).
    let noisy = synthesize(
        &inputs,
        &Fault::Healthy,
        &PassageSpec {
            noise_floor_psd: 1e-3,
            ..spec.clone()
        },
    )
    .unwrap();
    let diff: Vec<f64> = noisy
        .samples
        .iter()
        .zip(&a.samples)
        .map(|(p, q)| p - q)
        .collect();
    let var = dot(&diff, &diff) / diff.len() as f64;
    // Expected 1e-3 · 2560 = 2.56 (m/s²)²; 20 480 samples ⇒ relative sd 1 %, 5 % bound.
    assert!((var / 2.56 - 1.0).abs() < 0.05, "noise variance {var}");
}

#[test]
fn envelope_noise_floor_and_hum_levels() {
    let inputs = paper();
    let fs = 5120.0;
    let (n0, hum_a) = (1e-4, 0.5);
    let spec = PassageSpec {
        duration_s: 8.0,
        ramp_s: 1.0,
        quiet_s: 8.0,
        noise_floor_psd: n0,
        mains_hum: Some(MainsHum {
            frequency_hz: 50.0,
            amplitude_mps2: hum_a,
        }),
        seed: 3,
        ..PassageSpec::new(inputs.speed_mps)
    };
    let rec = synthesize(&inputs, &Fault::Healthy, &spec).unwrap();
    assert_eq!(
        rec.passage,
        PassageInterval {
            start_s: 9.0,
            end_s: 17.0
        }
    );
    let ms = |r: std::ops::Range<usize>| {
        rec.samples[r.clone()].iter().map(|v| v * v).sum::<f64>() / r.len() as f64
    };
    // Quiet part: noise + hum only, mean square N0 f_s/2 + A²/2 = 0.256 + 0.125.
    let quiet = ms(0..(8.0 * fs) as usize);
    // 40 960 white samples: relative sd of the noise part ≈ 0.7 %; 3 % bound.
    assert!(
        (quiet / (n0 * fs / 2.0 + hum_a * hum_a / 2.0) - 1.0).abs() < 0.03,
        "quiet mean square {quiet}"
    );
    // Quiet-part Welch PSD: flat at N0 away from 50 Hz (median of the bins 100–2000 Hz;
    // ν ≈ 37 per bin, the median of ≈ 1500 bins is within 1 %, 5 % bound), and the hum's
    // line at 50 Hz holds A²/2 (the Hann line spreads over ≈ 4 bins; sum of bins ±4).
    let wc = WelchConfig::default();
    let est = welch(
        &rec.samples[..(8.0 * fs) as usize],
        fs,
        &wc,
        &QualityConfig::default(),
    )
    .unwrap();
    let df = est.bin_width_hz();
    let mut flat: Vec<f64> = est
        .freq_hz
        .iter()
        .zip(&est.psd)
        .filter(|(f, _)| **f > 100.0 && **f < 2000.0)
        .map(|(_, p)| *p)
        .collect();
    flat.sort_by(f64::total_cmp);
    // The median of χ²_ν/ν is ≈ 1 − 2/(3ν) = 0.982 for ν = 37.
    let median = flat[flat.len() / 2] / (1.0 - 2.0 / (3.0 * est.edof));
    assert!((median / n0 - 1.0).abs() < 0.05, "noise floor {median}");
    let k50 = (50.0 / df).round() as usize;
    let line: f64 = (k50 - 4..=k50 + 4).map(|k| (est.psd[k] - n0) * df).sum();
    assert!(
        (line / (hum_a * hum_a / 2.0) - 1.0).abs() < 0.05,
        "hum power {line}"
    );
    // Passage interval vs ramps: the interval holds the full model level (∫S df over
    // 0.5 Hz – f_s/2 plus noise and hum); the mean square over the whole record is lower
    // because of the quiet parts and ramps (here by far).
    let model_ms: f64 = {
        let f = &rec.target.freq_hz;
        let s = &rec.target.psd;
        f.windows(2)
            .zip(s.windows(2))
            .map(|(fw, sw)| 0.5 * (sw[0] + sw[1]) * (fw[1] - fw[0]))
            .sum()
    };
    let r = rec.passage.sample_range(fs, rec.samples.len());
    let inside = ms(r);
    // The rail signal is narrow-ish (most power 50–2000 Hz): ≈ 8 s × 2 kHz = 16 000
    // independent values ⇒ relative sd ≈ 1 %; 5 % bound.
    let expected = model_ms + n0 * fs / 2.0 + hum_a * hum_a / 2.0;
    assert!(
        (inside / expected - 1.0).abs() < 0.05,
        "passage mean square {inside} vs {expected}"
    );
    assert!(ms(0..rec.samples.len()) < 0.6 * inside);
}
