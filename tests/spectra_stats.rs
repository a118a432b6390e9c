//! Statistical calibration of the estimators (seeded Monte Carlo): EDOF,
//! confidence-interval coverage, and the false-alarm rate of the deviation rule.
//!
//! Tolerances are derived from the Monte Carlo standard error (SE) stated in
//! each test; every check is at about 4 SE or wider, so a correct
//! implementation fails with probability ≲ 1e-4 per check, and the seeds are
//! fixed, so the outcome is reproducible.

use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, StandardNormal};
use symtrack::spectra::edof::{BandEdofModel, hann50_edof, overlap_correlation, welch_edof};
use symtrack::spectra::welch::bin_weights;
use symtrack::spectra::*;

fn noise(seed: u64, len: usize) -> Vec<f64> {
    let mut rng = SmallRng::seed_from_u64(seed);
    (0..len)
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            z
        })
        .collect()
}

fn q() -> QualityConfig {
    QualityConfig::default()
}

/// Pooled Monte Carlo EDOF from normalised bin values `y = Ŝ/S` (E y = 1 known):
/// `ν = 2 / mean((y − 1)²)`. Returns (ν, relative SE of ν).
fn pooled_edof(sq_dev: &[f64]) -> (f64, f64) {
    let m = sq_dev.len() as f64;
    let mean = sq_dev.iter().sum::<f64>() / m;
    let var = sq_dev.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0);
    (2.0 / mean, var.sqrt() / m.sqrt() / mean)
}

/// Interior bins spaced 3 apart (Hann bins 3 apart are uncorrelated within a
/// segment), away from DC where mean removal matters.
fn probe_bins(n: usize) -> Vec<usize> {
    (4..n / 2 - 3).step_by(3).collect()
}

struct McResult {
    nu: f64,
    rel_se: f64,
}

/// `realisations` records of unit white noise through `make_estimate`.
fn mc_bins(
    realisations: u64,
    seed0: u64,
    len: usize,
    fs: f64,
    make_estimate: &dyn Fn(&[f64]) -> WelchEstimate,
) -> (McResult, Vec<(f64, usize)>) {
    let s_true = 2.0 / fs; // σ = 1
    let mut sq = Vec::new();
    let mut values = Vec::new();
    for r in 0..realisations {
        let x = noise(seed0 + r, len);
        let est = make_estimate(&x);
        for k in probe_bins(est.config.segment_len) {
            let y = est.psd[k] / s_true;
            sq.push((y - 1.0).powi(2));
            values.push((y, k));
        }
    }
    let (nu, rel_se) = pooled_edof(&sq);
    (McResult { nu, rel_se }, values)
}

fn welch_of(c: &WelchConfig, fs: f64) -> impl Fn(&[f64]) -> WelchEstimate + '_ {
    move |x: &[f64]| welch(x, fs, c, &q()).unwrap()
}

#[test]
fn bin_edof_matches_monte_carlo() {
    // 2000 realisations × ≈19 probe bins ≈ 38 000 nearly independent values:
    // relative SE of the variance-based ν ≈ sqrt((2 + 12/ν)/38 000) ≈ 0.75 %
    // (computed from the data below). Tolerance: 4 SE + 0.5 % for the
    // chi-square/Gaussian-noise idealisation. For Hann 50 % the formula
    // (75.9 at K = 40) is 5.4 % below the naive 2K = 80; the test also checks
    // that 2K is rejected, so it can tell the two apart.
    let fs = 1000.0;
    let cases: Vec<(&str, WelchConfig, usize, f64)> = vec![
        (
            "hann50 K=40",
            WelchConfig {
                segment_len: 128,
                overlap_fraction: 0.5,
                ..Default::default()
            },
            64 * 41,
            hann50_edof(40),
        ),
        (
            "hann75 K=40",
            WelchConfig {
                segment_len: 128,
                overlap_fraction: 0.75,
                ..Default::default()
            },
            128 + 39 * 32,
            {
                let rho = overlap_correlation(&WindowKind::Hann.samples(128), 32);
                welch_edof(&rho, &[40])
            },
        ),
        (
            "rect0 K=20",
            WelchConfig {
                segment_len: 64,
                overlap_fraction: 0.0,
                window: WindowKind::Rectangular,
                detrend: Detrend::Mean,
            },
            64 * 20,
            40.0,
        ),
    ];
    for (name, c, len, nu_formula) in cases {
        let est0 = welch(&noise(0, len), fs, &c, &q()).unwrap();
        assert!(
            (est0.edof - nu_formula).abs() < 1e-9 * nu_formula,
            "{name}: estimate edof {}",
            est0.edof
        );
        let (mc, _) = mc_bins(2000, 1000, len, fs, &welch_of(&c, fs));
        let tol = 4.0 * mc.rel_se + 0.005;
        eprintln!(
            "{name}: formula {nu_formula:.2}, MC {:.2} (rel SE {:.4}, tol {:.4})",
            mc.nu, mc.rel_se, tol
        );
        assert!(
            (mc.nu / nu_formula - 1.0).abs() < tol,
            "{name}: MC {} vs formula {nu_formula}",
            mc.nu
        );
        if name.starts_with("hann50") {
            assert!(
                (mc.nu / 80.0 - 1.0).abs() > tol,
                "MC cannot tell 2K from the formula"
            );
        }
    }
}

#[test]
fn edof_with_gaps_matches_monte_carlo() {
    // Ten independent runs of 4 Hann-75 % segments (blocks dropped in between):
    // the gap-aware formula 2K²/(K + 2 Σ_r Σ_j (K_r − j)₊ ρ²(j)) vs Monte Carlo,
    // same tolerance reasoning as above (2000 realisations). Treating the 40
    // segments as one run would understate ν by ≈ 12 %, beyond the tolerance.
    let fs = 1000.0;
    let c = WelchConfig {
        segment_len: 128,
        overlap_fraction: 0.75,
        ..Default::default()
    };
    let run = 128 + 3 * 32;
    let runs = 10;
    let make = |x: &[f64]| {
        let mut s = WelchStream::new(fs, c.clone(), q()).unwrap();
        for r in 0..runs {
            let start = r * (run + 50);
            let meta = BlockMeta {
                seq: Some(2 * r as u64),
                start_time_s: None,
            };
            s.push_block(&x[start..start + run], meta).unwrap();
        }
        s.estimate().unwrap()
    };
    let len = runs * (run + 50);
    let est0 = make(&noise(0, len));
    assert_eq!(est0.segments_per_run, vec![4; runs]);
    assert_eq!(est0.gaps.len(), runs - 1);
    let rho = overlap_correlation(&WindowKind::Hann.samples(128), 32);
    let nu = welch_edof(&rho, &[4; 10]);
    let nu_one_run = welch_edof(&rho, &[40]);
    assert!((est0.edof - nu).abs() < 1e-12 * nu);
    let (mc, _) = mc_bins(2000, 5000, len, fs, &make);
    let tol = 4.0 * mc.rel_se + 0.005;
    eprintln!(
        "gaps: formula {nu:.2} (as one run {nu_one_run:.2}), MC {:.2} ± {:.4}",
        mc.nu, mc.rel_se
    );
    assert!((mc.nu / nu - 1.0).abs() < tol);
    assert!((mc.nu / nu_one_run - 1.0).abs() > tol);
}

#[test]
fn band_edof_matches_monte_carlo() {
    // Bands of 2, 5 and 10.5 bins (fractional edges) of a Hann-50 % K = 40
    // estimate; ν_b exact (flat spectrum) vs variance-based Monte Carlo over
    // 1500 realisations × several disjoint band positions. Tolerance 4 SE + 1 %
    // (band sums are closer to Gaussian than single bins but bins at both
    // edges of a band correlate with bins outside: positions are ≥ 4 bins apart).
    let fs = 256.0; // Δf = 1 Hz with N = 256
    let c = WelchConfig {
        segment_len: 256,
        overlap_fraction: 0.5,
        ..Default::default()
    };
    let len = 128 * 41;
    let model = BandEdofModel::new(&WindowKind::Hann.samples(256), 128).unwrap();
    let s_true = 2.0 / fs;
    let widths = [2.0f64, 5.0, 10.5];
    // Disjoint band positions per width, as (first bin, bin weights).
    let positions: Vec<Vec<(usize, Vec<f64>)>> = widths
        .iter()
        .map(|&width| {
            (0..)
                .map(|i| 8.5 + i as f64 * (width + 4.0).ceil())
                .take_while(|lo| lo + width < 120.0)
                .map(|lo| {
                    let band = Band {
                        index: 0,
                        center_hz: lo + width / 2.0,
                        lower_hz: lo,
                        upper_hz: lo + width,
                        label: String::new(),
                    };
                    bin_weights(&band, 1.0, 129)
                })
                .collect()
        })
        .collect();
    let mut sq: Vec<Vec<f64>> = vec![Vec::new(); widths.len()];
    for r in 0..1500 {
        let est = welch(&noise(20_000 + r, len), fs, &c, &q()).unwrap();
        for (i, width) in widths.iter().enumerate() {
            for (first, w) in &positions[i] {
                let ms: f64 = w.iter().zip(&est.psd[*first..]).map(|(a, s)| a * s).sum();
                let y = ms / (s_true * width);
                sq[i].push((y - 1.0).powi(2));
            }
        }
    }
    for (i, &width_bins) in widths.iter().enumerate() {
        let (first, w) = &positions[i][0];
        let nu_exact = model.band_edof(*first, w, &[40]);
        let (nu_mc, rel_se) = pooled_edof(&sq[i]);
        let tol = 4.0 * rel_se + 0.01;
        let thumb = symtrack::spectra::edof::band_edof_rule_of_thumb(hann50_edof(40), width_bins);
        eprintln!(
            "band {width_bins} bins: exact {nu_exact:.1}, rule of thumb {thumb:.1}, MC {nu_mc:.1} ± {rel_se:.4}"
        );
        assert!(
            (nu_mc / nu_exact - 1.0).abs() < tol,
            "{width_bins} bins: MC {nu_mc} vs {nu_exact}"
        );
        // Ignoring bin correlation (ν·n_bins) would be optimistic by far more than the tolerance.
        assert!(hann50_edof(40) * width_bins > nu_exact * (1.0 + 3.0 * tol));
    }
}

#[test]
fn bin_confidence_interval_coverage_is_nominal() {
    // Fraction of (realisation, probe bin) pairs whose interval contains the
    // true S. With 1000 × 19 = 19 000 nearly independent trials the binomial SE
    // is 0.22 % at 90 % and 0.07 % at 99 %. The χ²_ν law with matched variance
    // is itself an approximation for a sum of correlated segments; tolerance
    // 1.2 % (90 %) and 0.5 % (99 %) covers 4 SE plus that.
    let fs = 1000.0;
    let c = WelchConfig {
        segment_len: 128,
        overlap_fraction: 0.5,
        ..Default::default()
    };
    let len = 64 * 41;
    let (_, values) = mc_bins(1000, 40_000, len, fs, &welch_of(&c, fs));
    let nu = hann50_edof(40);
    for (conf, tol) in [(0.9, 0.012), (0.99, 0.005)] {
        let f = confidence_factors(nu, conf).unwrap();
        let covered = values
            .iter()
            .filter(|(y, _)| f.lower * y <= 1.0 && 1.0 <= f.upper * y)
            .count();
        let rate = covered as f64 / values.len() as f64;
        eprintln!("bin coverage at {conf}: {rate:.4} over {}", values.len());
        assert!((rate - conf).abs() < tol, "coverage {rate} at {conf}");
    }
}

#[test]
fn band_confidence_interval_coverage_is_nominal() {
    // One-third-octave bands of white noise (f_s = 12.8 kHz, N = 1024, 2 s):
    // fraction of resolved bands whose 90 % interval contains the true band
    // mean square. 400 records × 15 bands = 6000 trials: SE 0.39 %;
    // tolerance 2 % (4 SE + 0.4 % for the Satterthwaite χ² approximation).
    let fs = 12_800.0;
    let c = WelchConfig {
        segment_len: 1024,
        ..Default::default()
    };
    let mut hit = 0;
    let mut total = 0;
    let mut model = None;
    for r in 0..400 {
        let est = welch(&noise(60_000 + r, 25_600), fs, &c, &q()).unwrap();
        let model = model.get_or_insert_with(|| est.band_edof_model().unwrap());
        let spectrum =
            est.band_spectrum_with_model(BandKind::ThirdOctave, 20.0, 5000.0, Some(model));
        for b in spectrum.bands.iter().filter(|b| b.resolved) {
            let truth = 2.0 / fs * b.bin_weight_sum * est.bin_width_hz();
            let (lo, hi) = b.confidence_interval(0.9).unwrap();
            hit += usize::from(lo <= truth && truth <= hi);
            total += 1;
        }
    }
    let rate = hit as f64 / total as f64;
    eprintln!("band coverage at 0.9: {rate:.4} over {total}");
    assert!((rate - 0.9).abs() < 0.02, "{rate}");
}

/// Passage-level check of white noise against its exact flat prediction.
fn false_alarm_rate(cfg: &DeviationConfig, seeds: u64, gain: f64) -> (f64, usize, usize) {
    let fs = 12_800.0;
    let sigma = 0.3; // m/s²
    let c = WelchConfig {
        segment_len: 1024,
        ..Default::default()
    };
    let s_true = 2.0 * sigma * sigma / fs;
    let (mut flagged, mut tested, mut high) = (0, 0, 0);
    let mut model = None;
    for r in 0..seeds {
        let x: Vec<f64> = noise(90_000 + r, 25_600)
            .into_iter()
            .map(|v| v * sigma)
            .collect();
        let est = welch(&x, fs, &c, &q()).unwrap();
        let model = model.get_or_insert_with(|| est.band_edof_model().unwrap());
        let bands = est.band_spectrum_with_model(BandKind::ThirdOctave, 1.0, fs / 2.0, Some(model));
        let pred: Vec<Option<f64>> = bands
            .bands
            .iter()
            .map(|b| Some(gain * s_true * b.band.width_hz()))
            .collect();
        let ch = evaluate_channel("z", &bands, &pred, fs, cfg).unwrap();
        let passage = evaluate_passage(vec![ch], cfg);
        flagged += passage.n_flagged;
        tested += passage.n_tested;
        high += passage.channels[0]
            .bands
            .iter()
            .filter(|d| d.flag == DeviationFlag::High)
            .count();
    }
    (flagged as f64 / tested as f64, tested, high)
}

#[test]
fn deviation_false_alarm_rate_matches_confidence() {
    // No model margin: the rule is then a pure two-sided χ² test at 1 − 0.99, so
    // the per-band false-alarm rate must be ≈ 1 %. 300 passages × ≈15 tested
    // bands ≈ 4500 trials: expected 45 alarms, Poisson SE ≈ 6.7 (0.15 %);
    // tolerance ±0.6 % (4 SE). A rule ignoring bin correlation (ν·n_bins) or
    // using 2K would give several times more alarms.
    let strict = DeviationConfig {
        model_margin_db: 0.0,
        ..Default::default()
    };
    let (rate, tested, _) = false_alarm_rate(&strict, 300, 1.0);
    eprintln!("false-alarm rate (0 dB margin, 99 %): {rate:.4} over {tested} band tests");
    assert!(tested >= 300 * 10);
    assert!((rate - 0.01).abs() < 0.006, "{rate}");
    // Default 3 dB margin: alarms on a correct model must be (essentially) absent;
    // the bound is the configured 1 − confidence.
    let (rate, tested, _) = false_alarm_rate(&DeviationConfig::default(), 100, 1.0);
    eprintln!("false-alarm rate (3 dB margin): {rate:.5} over {tested}");
    assert!(rate <= 1.0 - DeviationConfig::default().confidence);
}

#[test]
fn deviation_rule_detects_a_6_db_excess() {
    // Power check so the false-alarm tests cannot pass by never flagging: the
    // prediction is 6 dB below the truth; with the 3 dB margin and ν_b ≥ 90 the
    // upper bound is < 4.5 dB, so essentially every tested band is High.
    let (rate, tested, high) = false_alarm_rate(&DeviationConfig::default(), 20, 10f64.powf(-0.6));
    eprintln!("detection rate at +6 dB: {rate:.4} over {tested}");
    assert!(rate > 0.99, "{rate}");
    assert_eq!(high as f64 / tested as f64, rate);
}
