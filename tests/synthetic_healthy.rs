//! Synthetic passages, test 2: healthy passages are judged healthy, and the false-alarm
//! rate of the deviation rule is what its confidence says.
//!
//! At 12, 18 and 22.2 m/s, 200 seeds each (default passage: 20 s at 5120 Hz, noise floor
//! 1e-6 (m/s²)²/Hz), every healthy passage is compared with the healthy prediction:
//!
//! * with the parameter file's monitoring settings (99 % per band, 3 dB margin) no band is
//!   ever ERROR and the WARN rate per band is ≤ (1 − confidence) + 3 binomial sd — in fact
//!   it is ≈ 0, because a false alarm then needs a 3 dB excursion beyond the 99 % bound;
//! * with the margin set to 0 the rule is a pure 99 % chi-square test, so its pooled
//!   false-alarm rate must be ≈ 1 %: this checks the synthesis, the band EDOF and the
//!   noise-floor handling together, in both directions (too many flags = bounds too tight
//!   or a biased record; too few = bounds too wide).

use std::collections::BTreeMap;
use std::path::Path;
use symtrack::config;
use symtrack::simulation::*;
use symtrack::spectra::{DeviationFlag, Severity, SpectraConfig, evaluate_channel};

#[derive(Default, Debug)]
struct Count {
    tested: usize,
    warn: usize,
    error: usize,
    high: usize,
    low: usize,
}

#[test]
fn healthy_passages_raise_no_error_and_the_false_alarm_rate_matches_the_confidence() {
    let loaded = config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap();
    let healthy = loaded.build(None);
    // The library defaults (which config/paper.yaml uses): Hann 4096 / 50 %, one-third
    // octaves, 99 % per band, 3 dB margin, ERROR 6 dB beyond the bound.
    let default_cfg = SpectraConfig::default();
    let confidence = default_cfg.deviation.confidence;
    let mut zero_margin = default_cfg.clone();
    zero_margin.deviation.model_margin_db = 0.0;
    let cmp_cfg = CheckConfig {
        comparison: loaded.comparison_config(),
        ..Default::default()
    };
    let seeds = 200u64;
    let mut counts: [BTreeMap<(i32, String), Count>; 2] = Default::default();
    for speed in [12.0, 18.0, 22.2] {
        let spec0 = PassageSpec::new(speed);
        let synth = ModelSpectrum::predict_fine(
            &healthy,
            SENSOR_CHANNEL,
            speed,
            SYNTHESIS_FMIN_HZ,
            spec0.sample_rate_hz / 2.0,
            f64::INFINITY,
        )
        .unwrap();
        let pred = ModelSpectrum::predict_fine(
            &healthy,
            SENSOR_CHANNEL,
            speed,
            cmp_cfg.comparison.model_fmin_hz,
            cmp_cfg.comparison.model_fmax_hz,
            f64::INFINITY,
        )
        .unwrap();
        for seed in 0..seeds {
            let rec = synthesize_passage(
                &synth,
                &PassageSpec {
                    seed: 1000 + seed,
                    ..spec0.clone()
                },
            )
            .unwrap();
            let cmp = compare_with_model(&pred, &default_cfg, &rec.as_record(), &cmp_cfg).unwrap();
            // The same measured bands and predictions judged with margin 0.
            let predicted: Vec<Option<f64>> = cmp.report.channels[0]
                .bands
                .iter()
                .map(|d| d.predicted_psd.map(|p| p * d.band.width_hz()))
                .collect();
            let zero = evaluate_channel(
                SENSOR_CHANNEL,
                &cmp.measured,
                &predicted,
                cmp.sample_rate_hz,
                &zero_margin.deviation,
            )
            .unwrap();
            for (i, report) in [&cmp.report.channels[0], &zero].into_iter().enumerate() {
                for d in &report.bands {
                    if d.lower_db.is_none() {
                        continue; // not tested (unresolved, excluded, noise-dominated)
                    }
                    let c = counts[i]
                        .entry((d.band.index, d.band.label.clone()))
                        .or_default();
                    c.tested += 1;
                    match d.severity {
                        Severity::Warn => c.warn += 1,
                        Severity::Error => c.error += 1,
                        Severity::Ok => {}
                    }
                    match d.flag {
                        DeviationFlag::High => c.high += 1,
                        DeviationFlag::Low => c.low += 1,
                        _ => {}
                    }
                }
            }
        }
    }
    let alpha = 1.0 - confidence;
    let mut pooled = [0.0; 2];
    for (i, name) in ["default (3 dB margin)", "margin 0 dB"].iter().enumerate() {
        eprintln!("{name}: band  tested  warn  error  high  low  rate");
        for ((_, label), c) in &counts[i] {
            eprintln!(
                "{:>8} {:6} {:5} {:5} {:5} {:5}  {:.2} %",
                label,
                c.tested,
                c.warn,
                c.error,
                c.high,
                c.low,
                100.0 * (c.warn + c.error) as f64 / c.tested as f64
            );
        }
        let tested: usize = counts[i].values().map(|c| c.tested).sum();
        let flagged: usize = counts[i].values().map(|c| c.warn + c.error).sum();
        pooled[i] = flagged as f64 / tested as f64;
        eprintln!(
            "{name}: pooled false-alarm rate {flagged}/{tested} = {:.3} %",
            100.0 * pooled[i]
        );
        // Every resolved band from 16 Hz to 1 kHz is tested in every passage (19 bands).
        assert_eq!(counts[i].len(), 19, "{name}");
        assert!(
            counts[i].values().all(|c| c.tested == 3 * seeds as usize),
            "{name}"
        );
    }
    // Default rule: never ERROR, and per band WARN rate ≤ α + 3 binomial sd
    // (α = 1 %, n = 600 per band: sd = 0.41 %, bound 2.2 %). Measured: 0 of 11 400 —
    // a false WARN needs a 3 dB excursion beyond the 99 % bound; for the smallest band
    // EDOF here (≈ 180, 16 Hz band) that is beyond 9 sd of the band's log ratio.
    let n_band = (3 * seeds) as f64;
    let allowance = alpha + 3.0 * (alpha * (1.0 - alpha) / n_band).sqrt();
    for ((_, label), c) in &counts[0] {
        assert_eq!(c.error, 0, "healthy passage with an ERROR band {label}");
        assert!(
            (c.warn as f64) / n_band <= allowance,
            "band {label}: WARN rate {} > {allowance}",
            c.warn as f64 / n_band
        );
    }
    assert!(
        pooled[0] <= 1e-3,
        "default-margin pooled false-alarm rate {} should be ≈ 0",
        pooled[0]
    );
    // Margin 0: a plain 99 % two-sided chi-square test per band. Nominal rate α = 1 %.
    // Measured 1.47 % pooled, up to 2.8 % in single bands: the spectra library's band EDOF
    // is the exact one for a spectrum flat within the band; the rail PSD carries the
    // inter-wheel ripple and steep slopes, which lower the effective EDOF by up to ≈ 20 %
    // (Monte Carlo over 300 passages: ν_eff/ν_b = 0.79–1.08 at 22.2 m/s), and the Hann
    // kernel's curvature bias is +0.1 dB in the steep 20 Hz band. A 20 % EDOF excess
    // narrows a 99 % interval to ≈ 98 %, so: pooled rate within [0.5 %, 2.0 %] (binomial
    // sd of the pool, n = 11 400: 0.11 %), per band ≤ 2.1 % + 3 sd (n = 600: 0.59 %) = 4 %.
    // The lower limit fails if the bounds were too wide (e.g. an EDOF too small by 2× gives
    // ≈ 0.03 %), the upper one if the record were biased by ≳ 0.3 dB or the bounds 2× tight.
    assert!(
        (0.005..=0.02).contains(&pooled[1]),
        "margin-0 pooled false-alarm rate {}",
        pooled[1]
    );
    for ((_, label), c) in &counts[1] {
        let rate = (c.warn + c.error) as f64 / n_band;
        assert!(
            rate <= 0.04,
            "band {label}: margin-0 false-alarm rate {rate}"
        );
        // A pure chi-square excursion of a healthy band is small: never 6 dB beyond the bound.
        assert_eq!(c.error, 0, "band {label}");
    }
}
