//! Identification of the track state (src/monitor/identify) on synthetic passages.
//!
//! Generator: the **model-spectrum synthesis** (`simulation::synthesize_passage`: Gaussian
//! records with the engine's predicted rail-acceleration PSD, passage envelope, white
//! sensor noise floor 1e-6 (m/s²)²/Hz), not the time-domain simulator (≈ 1.7× real time
//! per car, too slow for hundreds of passages). Evidence kind: the records are drawn from
//! the same engine the grid is built from, so these tests are **plumbing** for the model
//! (they show the estimator, the likelihood statistics and the test are right given the
//! model), and independent evidence for the statistics: the synthesis draws FFT amplitudes
//! of the whole record and the crate's Welch estimates them — the Gamma/EDOF likelihood,
//! the kernel smoothing, the bin decimation and the Wilks threshold are all checked against
//! what that independent chain produces.
//!
//! Passages: speed 22.2 m/s (80 km/h), a "6-car" passage = 5.3 s over the sensor (6 × 19.6 m
//! at 22.2 m/s; the model is one car, so a train is a longer stationary interval), two
//! sensors (the two rails: independent records, same model), irregularity level drawn
//! uniformly in ±6 dB per passage and sensor gain in ±2 dB per sensor, unknown to the
//! estimator. Welch: 4096-sample Hann, 50 % overlap, at 5120 Hz. Fixed seeds throughout.

use std::sync::OnceLock;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use symtrack::monitor::identify::{
    GridSpec, IdentifyConfig, MeasuredBins, PassageData, TrackGrid, TrackStateFit, fit,
};
use symtrack::predict::EngineInputs;
use symtrack::simulation::{
    ModelSpectrum, PAPER_GENERATOR, PassageSpec, SENSOR_CHANNEL, synthesize_passage,
};
use symtrack::spectra::{QualityConfig, WelchConfig, WelchEstimate, welch};

const FS: f64 = 5120.0;
const SEG: usize = 4096;
const SPEED: f64 = 22.2;
const TRAIN_S: f64 = 5.3;
const NOISE: f64 = 1e-6;

fn healthy() -> EngineInputs {
    let loaded = symtrack::config::load(std::path::Path::new("config/paper.yaml"), &[]).unwrap();
    loaded.build(Some(false))
}

fn spec() -> GridSpec {
    let mut s = GridSpec::new(FS, SEG, PAPER_GENERATOR);
    s.sensor_offsets_m = vec![healthy().sensor_offset_m];
    s.min_speed_mps = 15.0;
    s
}

/// The grid around the healthy paper model (no generator), K0 × 0.5–2.
fn grid() -> &'static TrackGrid {
    static G: OnceLock<TrackGrid> = OnceLock::new();
    G.get_or_init(|| TrackGrid::prepare(&healthy(), &spec()).unwrap())
}

/// Fine model spectrum of `inputs` at `speed` up to Nyquist (what synthesis draws from).
fn model(inputs: &EngineInputs, speed: f64) -> ModelSpectrum {
    ModelSpectrum::predict_fine(inputs, SENSOR_CHANNEL, speed, 0.5, FS / 2.0, f64::INFINITY)
        .unwrap()
}

fn welch_of(m: &ModelSpectrum, duration_s: f64, seed: u64) -> WelchEstimate {
    let spec = PassageSpec {
        sample_rate_hz: FS,
        duration_s,
        noise_floor_psd: NOISE,
        seed,
        ..PassageSpec::new(m.speed_mps)
    };
    let r = synthesize_passage(m, &spec).unwrap();
    let a = (r.passage.start_s * FS).round() as usize;
    let b = (r.passage.end_s * FS).round() as usize;
    let cfg = WelchConfig {
        segment_len: SEG,
        ..Default::default()
    };
    welch(&r.samples[a..b], FS, &cfg, &QualityConfig::default()).unwrap()
}

/// One passage, two sensors, random level (±6 dB) and gains (±2 dB) from `seed`; identified.
fn passage(grid: &TrackGrid, m: &ModelSpectrum, duration_s: f64, seed: u64) -> TrackStateFit {
    let data = [passage_input(grid, m, duration_s, seed)];
    fit(grid, &data, &IdentifyConfig::default()).unwrap()
}

/// The data of [`passage`], not yet identified.
fn passage_input(grid: &TrackGrid, m: &ModelSpectrum, duration_s: f64, seed: u64) -> PassageData {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
    let level_db: f64 = rng.random_range(-6.0..6.0);
    let spectra = grid.spectra_at(m.speed_mps).unwrap();
    let sensors = (0..2)
        .map(|s| {
            let gain_db: f64 = rng.random_range(-2.0..2.0);
            let g = 10f64.powf((level_db + gain_db) / 10.0);
            let scaled = m.with_power_gain(|_| g);
            let est = welch_of(&scaled, duration_s, seed * 2 + s);
            MeasuredBins::select(grid, &spectra, &est, 0, NOISE, 1.0).unwrap()
        })
        .collect();
    PassageData { spectra, sensors }
}

/// The paper model with the generator on the rail (a site calibrated with it present).
fn healthy_with_generator() -> EngineInputs {
    let mut i = healthy();
    i.track.generator = Some(PAPER_GENERATOR);
    i
}

/// The grid around [`healthy_with_generator`]: its flipped state is "generator removed".
fn grid_with_generator() -> &'static TrackGrid {
    static G: OnceLock<TrackGrid> = OnceLock::new();
    G.get_or_init(|| TrackGrid::prepare(&healthy_with_generator(), &spec()).unwrap())
}

fn scaled_k0(factor: f64) -> EngineInputs {
    let mut i = healthy();
    i.track.pad.k0_n_per_m *= factor;
    i
}

/// Expected Welch bins of the grid (kernel-smoothed model) against the average of 24
/// independent 20-s synthetic records (ν ≈ 93 each, per-bin relative s.d. of the average
/// √(2/(24·93)) ≈ 3 %): the mean ratio over ~950 decimated-free bins must be 1 within
/// ±1 % (≈ 10 σ of the mean over bins, kept wide because neighbouring bins correlate), and
/// the rms relative difference below 4.5 % (1.5 × the sampling s.d.). The unsmoothed model
/// sampled at the bin centres is checked to be *worse* in the 16–40 Hz range where the
/// inter-wheel ripple lives (the smoothing is needed, not decorative). Independent chain:
/// FFT synthesis of a whole record + the crate's Welch vs the grid's kernel sum.
#[test]
fn expected_bins_match_averaged_welch_estimates() {
    let g = grid();
    let m = model(&healthy(), SPEED);
    let sp = g.spectra_at(SPEED).unwrap();
    let (first, n) = g.bins();
    let mut avg = vec![0.0; n];
    let reps = 24;
    for seed in 0..reps {
        let e = welch_of(&m, 20.0, 1000 + seed);
        for b in 0..n {
            avg[b] += e.psd[first + b] / reps as f64;
        }
    }
    let expect: Vec<f64> = sp
        .ln_node(0, sp.calibrated_node(), 0)
        .iter()
        .map(|v| v.exp() + NOISE)
        .collect();
    let ratios: Vec<f64> = (0..n).map(|b| avg[b] / expect[b]).collect();
    let mean = ratios.iter().sum::<f64>() / n as f64;
    let rms = (ratios.iter().map(|r| (r - 1.0).powi(2)).sum::<f64>() / n as f64).sqrt();
    eprintln!("mean ratio {mean:.4}, rms {rms:.4}");
    assert!((mean - 1.0).abs() < 0.01, "{mean}");
    assert!(rms < 0.045, "{rms}");
    let df = g.kernel().bin_width_hz;
    let (mut e_s, mut e_c) = (0.0, 0.0);
    for b in 0..n {
        let f = (first + b) as f64 * df;
        if (16.0..40.0).contains(&f) {
            e_s += (avg[b] / expect[b] - 1.0).powi(2);
            e_c += (avg[b] / (m.psd_at(f) + NOISE) - 1.0).powi(2);
        }
    }
    eprintln!("16-40 Hz: smoothed {e_s:.4}, centre-sampled {e_c:.4}");
    assert!(e_s < e_c);
}

/// Interpolation in ln K0: the cubic interpolation at the midpoint between two nodes
/// against a grid whose node lies there (calibrated K0 × e^{h/2}, h = ln 1.04). Tolerance:
/// max |Δ ln S| over the fitted bins ≤ 0.01 (0.04 dB), which for ~950 bins at ν ≈ 23 moves
/// ℓ by at most ≈ (ν/2)·Σ|Δ ln S|·|1 − Ŝ/μ| ≲ 0.3 in the worst case and typically far less;
/// the measured effect on ℓ of one passage is printed and required < 0.25 (0.04 of the
/// 1 % threshold 6.63, so interpolation cannot create or hide a detection).
#[test]
fn interpolation_error_in_ln_k0_is_small() {
    let h = 1.04f64.ln();
    let mut s = spec();
    s.k0_scale_min = 0.9;
    s.k0_scale_max = 1.1;
    let coarse = TrackGrid::prepare(&healthy(), &s).unwrap();
    let mid = TrackGrid::prepare(&scaled_k0((0.5 * h).exp()), &s).unwrap();
    let a = coarse.spectra_at(SPEED).unwrap();
    let b = mid.spectra_at(SPEED).unwrap();
    let mut interp = Vec::new();
    a.model_at(0, 0.5 * h, 0, &mut interp);
    let exact = b.ln_node(0, b.calibrated_node(), 0);
    let max_err = interp
        .iter()
        .zip(exact)
        .map(|(x, y)| (x.ln() - y).abs())
        .fold(0.0f64, f64::max);
    // What the interpolation bridges: the change from the node to the midpoint.
    let node = a.ln_node(0, a.calibrated_node(), 0);
    let change = node
        .iter()
        .zip(exact)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f64, f64::max);
    eprintln!("max |Δ ln S| at mid-node: {max_err:.2e} (node to midpoint: {change:.2e})");
    assert!(change > 100.0 * max_err, "{change} {max_err}");
    assert!(max_err <= 0.01, "{max_err}");
    // Effect on the likelihood of a passage drawn at the mid-node K0.
    let m = model(&scaled_k0((0.5 * h).exp()), SPEED);
    let est = welch_of(&m, TRAIN_S, 77);
    let bins = MeasuredBins::select(&coarse, &a, &est, 0, NOISE, 1.0).unwrap();
    let l_interp = bins.profile(&interp).0;
    let ex: Vec<f64> = exact.iter().map(|v| v.exp()).collect();
    let l_exact = bins.profile(&ex).0;
    eprintln!("Δℓ = {:.3e}", l_interp - l_exact);
    assert!((l_interp - l_exact).abs() < 0.25);
}

/// False alarms on healthy "6-car" passages, bounded version (60 passages): the Wilks
/// threshold at α = 1 % must give ≤ 4 alarms (P(Binomial(60, 0.01) ≥ 5) = 3e-4, so a correct
/// 1 % test fails this with negligible probability while a rate of ≥ 7 % would pass it with
/// probability < 0.1), and the pad statistic Λ_K0 must look χ²₁: mean within 1 ± 0.45
/// (2.5 σ of the mean of 60 χ²₁ draws, √(2/60) = 0.18). Also: the generator is never
/// preferred and the K0 estimate averages 1 within 2 %.
#[test]
fn healthy_false_alarms_and_wilks() {
    let g = grid();
    let m = model(&healthy(), SPEED);
    let fits: Vec<TrackStateFit> = (0..60).map(|i| passage(g, &m, TRAIN_S, 10 + i)).collect();
    let alarms = fits.iter().filter(|f| f.glrt.changed).count();
    let mean_k0: f64 = fits.iter().map(|f| f.glrt.statistic_k0).sum::<f64>() / 60.0;
    let mean_scale: f64 = fits.iter().map(|f| f.k0_scale).sum::<f64>() / 60.0;
    let dev: f64 = fits.iter().map(|f| f.deviance_per_bin).sum::<f64>() / 60.0;
    eprintln!(
        "alarms {alarms}/60, mean Λ_K0 {mean_k0:.3}, mean scale {mean_scale:.4}, deviance/bin {dev:.3}, bins {}",
        fits[0].n_bins
    );
    assert!(alarms <= 4, "{alarms}");
    assert!((mean_k0 - 1.0).abs() < 0.45, "{mean_k0}");
    assert!(fits.iter().all(|f| !f.generator_changed));
    assert!((mean_scale - 1.0).abs() < 0.02, "{mean_scale}");
}

/// Detection per "6-car" passage of K0 × 0.8, K0 × 1.25, an added generator (site
/// calibrated without) and a removed generator (site calibrated with it; the paper model
/// without it as data) (20 passages each, bounded): every passage must be detected (the target is ≥ 95 %;
/// 20/20 is what a power ≥ 99.5 % gives with probability ≥ 0.9), the right state chosen,
/// and the K0 estimate within 2 % bias and 5 % spread of the truth (issue targets).
#[test]
fn detects_pad_and_generator_changes() {
    for (label, g, inputs, truth) in [
        ("K0 x 0.8", grid(), scaled_k0(0.8), Some(0.8)),
        ("K0 x 1.25", grid(), scaled_k0(1.25), Some(1.25)),
        ("generator added", grid(), healthy_with_generator(), None),
        ("generator removed", grid_with_generator(), healthy(), None),
    ] {
        let m = model(&inputs, SPEED);
        let fits: Vec<TrackStateFit> = (0..20).map(|i| passage(g, &m, TRAIN_S, 500 + i)).collect();
        let detected = fits.iter().filter(|f| f.glrt.changed).count();
        let scales: Vec<f64> = fits.iter().map(|f| f.k0_scale).collect();
        let mean = scales.iter().sum::<f64>() / 20.0;
        let sd = (scales.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / 19.0).sqrt();
        let min_stat = fits
            .iter()
            .map(|f| f.glrt.statistic)
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "{label}: detected {detected}/20, K0 scale {mean:.4} ± {sd:.4}, min Λ {min_stat:.1}"
        );
        assert_eq!(detected, 20, "{label}");
        match truth {
            Some(t) => {
                assert!(fits.iter().all(|f| !f.generator_changed), "{label}");
                assert!((mean / t - 1.0).abs() <= 0.02, "{label}: {mean}");
                assert!(sd / t <= 0.05, "{label}: {sd}");
                let covered = fits
                    .iter()
                    .filter(|f| f.k0_scale_interval.0 <= t && t <= f.k0_scale_interval.1)
                    .count();
                eprintln!("{label}: 95 % interval covers the truth {covered}/20");
            }
            None => {
                let present = label == "generator added";
                assert!(
                    fits.iter()
                        .all(|f| f.generator_changed && f.generator_present == present),
                    "{label}"
                );
                assert!((mean - 1.0).abs() <= 0.02, "{label}: {mean}");
            }
        }
    }
}

/// Several passages identified jointly (the fixed-sample counterpart of a sequential test):
/// `n` passages from `seed`, each with its own level and gains.
fn joint(grid: &TrackGrid, m: &ModelSpectrum, duration_s: f64, seed: u64, n: u64) -> TrackStateFit {
    let spectra = grid.spectra_at(m.speed_mps).unwrap();
    let data: Vec<PassageData> = (0..n)
        .map(|p| {
            let mut rng = StdRng::seed_from_u64((seed + p) ^ 0x5eed);
            let level_db: f64 = rng.random_range(-6.0..6.0);
            let sensors = (0..2)
                .map(|s| {
                    let gain_db: f64 = rng.random_range(-2.0..2.0);
                    let g = 10f64.powf((level_db + gain_db) / 10.0);
                    let est = welch_of(&m.with_power_gain(|_| g), duration_s, (seed + p) * 2 + s);
                    MeasuredBins::select(grid, &spectra, &est, 0, NOISE, 1.0).unwrap()
                })
                .collect();
            PassageData {
                spectra: spectra.clone(),
                sensors,
            }
        })
        .collect();
    fit(grid, &data, &IdentifyConfig::default()).unwrap()
}

/// False-alarm report (ignored: ~2 min): 200 healthy "6-car" passages at each of 3 speeds
/// (60, 80, 100 km/h), figures recorded in docs/model.md, "Identification". Asserts the
/// issue's target, ≤ 1.5 % (3/200) per speed at the nominal 1 %. Measured 11:48 UTC with the
/// composite-likelihood correction (λ ≈ 1.07): 1/200, 2/200, 3/200 (mean Λ 0.98, 1.06, 1.11);
/// without it (06:20 UTC) 3/200, 3/200 and 5/200 (mean Λ 1.06, 1.14, 1.19).
#[test]
#[ignore]
fn false_alarm_report() {
    let g = grid();
    for (kmh, speed) in [(60, 16.67), (80, SPEED), (100, 27.78)] {
        let m = model(&healthy(), speed);
        let fits: Vec<TrackStateFit> = (0..200)
            .map(|i| passage(g, &m, 6.0 * 19.6 / speed, 20_000 + i))
            .collect();
        let alarms = fits.iter().filter(|f| f.glrt.changed).count();
        let mean: f64 = fits.iter().map(|f| f.glrt.statistic).sum::<f64>() / 200.0;
        let k0: f64 = fits.iter().map(|f| f.glrt.statistic_k0).sum::<f64>() / 200.0;
        eprintln!(
            "healthy {kmh} km/h: {alarms}/200 alarms ({:.1} %), mean Λ {mean:.2}, mean Λ_K0 {k0:.2}",
            alarms as f64 / 2.0
        );
        assert!(alarms <= 3, "{kmh} km/h: {alarms}/200");
    }
}

/// Detection report (ignored: ~10 min): at 80 km/h for K0 × 0.8, × 1.25, a generator
/// added and a generator removed (site calibrated with it), 100 "6-car" passages each (detection, K0 bias/spread, interval coverage); for a
/// single car (one Welch segment over the sensor) the power per passage and how many
/// passages a joint test needs (20 repetitions per count: "needed" = first count detected
/// ≥ 19/20), and the joint test's false alarms on 100 healthy 5-passage sets. Asserts the
/// issue's 6-car detection target (≥ 95/100). Measured 06:26 UTC and, with the composite
/// correction and the generator removed, 12:15–12:25 UTC: see docs/model.md, "Identification".
#[test]
#[ignore]
fn detection_report() {
    let cases = [
        ("K0 x 0.8", grid(), scaled_k0(0.8), 0.8),
        ("K0 x 1.25", grid(), scaled_k0(1.25), 1.25),
        ("generator added", grid(), healthy_with_generator(), 1.0),
        ("generator removed", grid_with_generator(), healthy(), 1.0),
    ];
    for (label, g, inputs, truth) in &cases {
        let m = model(inputs, SPEED);
        let fits: Vec<TrackStateFit> = (0..100)
            .map(|i| passage(g, &m, TRAIN_S, 30_000 + i))
            .collect();
        let detected = fits.iter().filter(|f| f.glrt.changed).count();
        let s: Vec<f64> = fits.iter().map(|f| f.k0_scale / truth).collect();
        let mean = s.iter().sum::<f64>() / 100.0;
        let sd = (s.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 99.0).sqrt();
        let cover = fits
            .iter()
            .filter(|f| f.k0_scale_interval.0 <= *truth && *truth <= f.k0_scale_interval.1)
            .count();
        eprintln!(
            "6-car 80 km/h {label}: detected {detected}/100, K0 estimate/truth {mean:.4} ± {sd:.4}, 95 % interval covers {cover}/100"
        );
        assert!(detected >= 95, "{label}: {detected}/100");
    }
    let car_s = 19.6 / SPEED;
    let car_s = car_s.max(SEG as f64 / FS + 1e-3);
    for (label, g, inputs, _) in &cases {
        let m = model(inputs, SPEED);
        let per = (0..100)
            .filter(|&i| passage(g, &m, car_s, 40_000 + i).glrt.changed)
            .count();
        let mut needed = None;
        for n in [2u64, 3, 5, 8, 12] {
            let det = (0..20)
                .filter(|&r| joint(g, &m, car_s, 50_000 + 100 * r, n).glrt.changed)
                .count();
            eprintln!("single car {label}: {n} passages jointly: detected {det}/20");
            if det >= 19 && needed.is_none() {
                needed = Some(n);
            }
        }
        eprintln!(
            "single car ({car_s:.2} s) {label}: power per passage {per}/100; passages for ≥ 95 %: {needed:?}"
        );
    }
    let m = model(&healthy(), SPEED);
    let g = grid();
    let fa = (0..100)
        .filter(|&r| joint(g, &m, car_s, 60_000 + 100 * r, 5).glrt.changed)
        .count();
    eprintln!("single car, healthy, 5 passages jointly: {fa}/100 alarms");
}

/// Misspecification (ignored: prepares grids): the data come from a model with pad damping
/// × 1.5 or contact stiffness × 1.3 relative to the configured one. Prints the false alarms
/// of 100 healthy "6-car" passages before calibration, the K0 scale calibration finds on 10
/// healthy passages, and the false alarms after calibrating (grid rebuilt around the
/// calibrated K0) — what docs/model.md, "Identification" records — and asserts the issue's
/// "no alarm after calibration" at the nominal rate.
#[test]
#[ignore]
fn misspecification_report() {
    let mut damped = healthy();
    if let symtrack::model::pad::PadDamping::ViscousHysteretic {
        viscous_n_s_per_m, ..
    } = &mut damped.track.pad.damping
    {
        *viscous_n_s_per_m *= 1.5;
    }
    let mut stiff = healthy();
    stiff.hertz_n_per_m *= 1.3;
    for (label, truth) in [
        ("pad damping x 1.5", damped),
        ("contact stiffness x 1.3", stiff),
    ] {
        let m = model(&truth, SPEED);
        let before = (0..100)
            .filter(|&i| passage(grid(), &m, TRAIN_S, 70_000 + i).glrt.changed)
            .count();
        let cal = joint(grid(), &m, TRAIN_S, 80_000, 10);
        let calibrated = scaled_k0(cal.k0_scale);
        let g2 = TrackGrid::prepare(&calibrated, &spec()).unwrap();
        let fits: Vec<TrackStateFit> = (0..100)
            .map(|i| passage(&g2, &m, TRAIN_S, 90_000 + i))
            .collect();
        let after = fits.iter().filter(|f| f.glrt.changed).count();
        let dev: f64 = fits.iter().map(|f| f.deviance_per_bin).sum::<f64>() / 100.0;
        eprintln!(
            "{label}: alarms before calibration {before}/100; calibrated K0 x {:.4} [{:.4}, {:.4}] (deviance/bin {:.3}); alarms after {after}/100, deviance/bin {dev:.3}",
            cal.k0_scale, cal.k0_scale_interval.0, cal.k0_scale_interval.1, cal.deviance_per_bin
        );
        // Issue target: no alarm after calibration beyond the nominal 1 % (≤ 4/100: a correct
        // 1 % test exceeds it with probability 0.003). Measured: 2/100 and 2/100.
        assert!(after <= 4, "{label}: {after}/100 after calibration");
    }
}

/// Speed-dependent setup for the bin-statistics tests: the healthy model at `speed` and a
/// "6-car" duration.
fn six_car_s(speed: f64) -> f64 {
    6.0 * 19.6 / speed
}

/// Diagnosis of the false-alarm excess and check of the computed Welch bin covariance
/// ([`symtrack::monitor::identify::kernel::CovarianceKernel`]) against a Monte Carlo of
/// 300 synthesized healthy "6-car" passages at 100 km/h (level fixed, so `c = 1`; ~9
/// segments, ν ≈ 17): per bin of the fitted band the empirical variance of Ŝ_b against
/// the computed one, and the empirical correlation of bins two apart (the decimated
/// likelihood's neighbours) against the computed one. Independent chain: FFT synthesis of
/// whole records + the crate's Welch vs the fine-grid kernel sum.
/// Tolerances: the per-bin variance estimate from 300 draws has relative s.d. ≈ √(2/300)
/// ≈ 8 % (more with the Gamma's kurtosis); averaged over ~950 bins (neighbours
/// correlated, ≈ 300 effective) the mean ratio has s.d. ≲ 0.6 %: required within ±4 %.
/// Mean correlation at distance 2: s.d. per pair ≈ 1/√300, mean over bins ≲ 0.005:
/// required within ±0.01 of the computed value (≈ 3 s.d.). Diagnosis (measured 11:45 UTC):
/// the variance is as the flat-spectrum Gamma says (ratio 1.003), but bins two apart
/// correlate 0.039 (computed 0.0386) instead of the flat 1/36 = 0.028 — the ripple's share;
/// required: computed > 1/36 + 0.005. Together with the neighbours' 1/36 this makes the
/// likelihood over-confident by λ ≈ 1.07 (glrt module docs), not the 19 % once suspected.
#[test]
fn bin_covariance_matches_monte_carlo() {
    let g = grid();
    let speed = 27.78;
    let m = model(&healthy(), speed);
    let sp = g.spectra_at(speed).unwrap();
    let (first, n) = g.bins();
    let reps = 300;
    let ests: Vec<WelchEstimate> = (0..reps)
        .map(|r| welch_of(&m, six_car_s(speed), 3_000 + r))
        .collect();
    let e0 = &ests[0];
    let kernel = g.covariance_kernel();
    let lag = sp.tau_max_s() * FS;
    let hop = e0.config.hop_len();
    let max_shift = ((SEG as f64 + lag) / hop as f64).ceil() as usize;
    let taps = kernel.pair_taps(hop, &e0.segments_per_run, max_shift);
    let fine: Vec<f64> = sp.null_fine(0).iter().map(|x| x + NOISE).collect();
    let mu: Vec<f64> = sp
        .ln_node(0, sp.calibrated_node(), 0)
        .iter()
        .map(|v| v.exp() + NOISE)
        .collect();
    let col = |b: usize| -> Vec<f64> { ests.iter().map(|e| e.psd[first + b]).collect() };
    let mean_of = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let cols: Vec<Vec<f64>> = (0..n).map(col).collect();
    let means: Vec<f64> = cols.iter().map(|c| mean_of(c)).collect();
    let var = |b: usize| -> f64 {
        cols[b].iter().map(|x| (x - means[b]).powi(2)).sum::<f64>() / (reps - 1) as f64
    };
    let cov = |b: usize, d: usize| -> f64 {
        cols[b]
            .iter()
            .zip(&cols[b + d])
            .map(|(x, y)| (x - means[b]) * (y - means[b + d]))
            .sum::<f64>()
            / (reps - 1) as f64
    };
    let (mut r_exact, mut r_flat, mut c_emp, mut c_exact, mut c_far_emp, mut c_far) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let nb = n - 6;
    for b in 0..nb {
        let v = var(b);
        let v_exact = taps.covariance(&fine, b, 0);
        r_exact += v / v_exact / nb as f64;
        r_flat += v / (2.0 * mu[b] * mu[b] / e0.edof) / nb as f64;
        let den = (var(b) * var(b + 2)).sqrt();
        c_emp += cov(b, 2) / den / nb as f64;
        let den_x = (v_exact * taps.covariance(&fine, b + 2, 0)).sqrt();
        c_exact += taps.covariance(&fine, b, 2) / den_x / nb as f64;
        c_far_emp += cov(b, 4) / (var(b) * var(b + 4)).sqrt() / nb as f64;
        c_far += taps.covariance(&fine, b, 4)
            / (v_exact * taps.covariance(&fine, b + 4, 0)).sqrt()
            / nb as f64;
    }
    eprintln!(
        "100 km/h, ν = {:.1}: Var(Ŝ)/computed {r_exact:.4}, Var(Ŝ)/(2μ²/ν) {r_flat:.4}; corr at 2 bins: empirical {c_emp:.4}, computed {c_exact:.4} (flat 1/36 = 0.0278); at 4 bins: {c_far_emp:.4} vs {c_far:.4}",
        e0.edof
    );
    assert!((r_exact - 1.0).abs() < 0.04, "{r_exact}");
    assert!((c_emp - c_exact).abs() < 0.01, "{c_emp} {c_exact}");
    assert!(c_exact > 1.0 / 36.0 + 0.005, "{c_exact}");
}

/// Sequential test report (ignored: ~3 min): the two-sided CUSUM of
/// `monitor::identify::sequential` on single-car passages at 80 km/h (one 4096-sample
/// segment over the sensor), tuned to a score shift of 2 standard units (κ = 1) with an
/// in-control ARL of 100 passages by Siegmund's approximation (the per-passage test's 1 %
/// spread over passages). Prints the in-control run length measured on 1500 healthy
/// passages (alarms restart the sums; ARL ≈ passages/alarms), the score's mean and s.d.
/// under the null (N(0, 1) if the composite-corrected Λ_K0 is χ²₁), and for K0 × 0.8 the
/// passages to alarm in 40 sequences. Asserts the goal (median ≤ 5 passages) and that
/// the healthy alarms are consistent with ARL0 = 100 (at most 30 in 1500: Poisson mean 15,
/// P(≥ 31) ≈ 1e-4). Measured: see docs/model.md, "Identification".
#[test]
#[ignore]
fn sequential_report() {
    use symtrack::monitor::identify::{Cusum, CusumConfig, passage_score};
    let g = grid();
    let car_s = (19.6 / SPEED).max(SEG as f64 / FS + 1e-3);
    let cfg = CusumConfig::for_arl(100.0, 2.0).unwrap();
    let m = model(&healthy(), SPEED);
    let mut c = Cusum::new(cfg).unwrap();
    let (mut alarms, mut sum, mut sum2) = (0, 0.0, 0.0);
    let n = 1500;
    for i in 0..n {
        let f = passage(g, &m, car_s, 100_000 + i);
        let z = passage_score(&f);
        sum += z;
        sum2 += z * z;
        if c.update(&f).alarm.is_some() {
            alarms += 1;
        }
    }
    let mean = sum / n as f64;
    let sd = (sum2 / n as f64 - mean * mean).sqrt();
    eprintln!(
        "CUSUM κ = {:.2}, h = {:.3}: healthy single-car {alarms} alarms in {n} passages (ARL ≈ {:.0}; Siegmund 100); score mean {mean:.3}, s.d. {sd:.3}",
        cfg.reference,
        cfg.threshold,
        n as f64 / alarms.max(1) as f64
    );
    let m = model(&scaled_k0(0.8), SPEED);
    let mut lengths = Vec::new();
    for r in 0..40u64 {
        let mut c = Cusum::new(cfg).unwrap();
        let mut k = 0u64;
        loop {
            k += 1;
            let f = passage(g, &m, car_s, 200_000 + 100 * r + k);
            if c.update(&f).alarm.is_some() || k >= 50 {
                break;
            }
        }
        lengths.push(k);
    }
    lengths.sort();
    let mean_len = lengths.iter().sum::<u64>() as f64 / lengths.len() as f64;
    let within5 = lengths.iter().filter(|&&k| k <= 5).count();
    eprintln!(
        "CUSUM single car K0 x 0.8: passages to alarm median {}, mean {mean_len:.2}, max {}, ≤ 5 in {within5}/40 (Siegmund at δ = 2: {:.2})",
        lengths[20],
        lengths[39],
        cfg.arl(2.0)
    );
    assert!(lengths[20] <= 5, "{lengths:?}");
    assert!(alarms <= 30, "{alarms}");
}

/// The composite-likelihood correction at 100 km/h on 40 healthy "6-car" passages: every
/// passage's λ must lie in [1.03, 1.12] — the band around the ≈ 1.07 that the Monte-Carlo
/// check of the bin covariance (`bin_covariance_matches_monte_carlo`) supports: bins two
/// apart correlate 0.039, and `λ − 1 ≈ 2 Σ_d ρ(d)·(score smoothness)` ≈ 0.07; a λ of 1
/// (correction removed) fails — and the corrected statistics must be the uncorrected ones
/// divided by λ (to 1e-9 relative, round-off), the alarms a subset of the uncorrected ones.
#[test]
fn composite_correction_at_100_kmh() {
    let g = grid();
    let speed = 27.78;
    let m = model(&healthy(), speed);
    let off = IdentifyConfig {
        composite_correction: false,
        ..IdentifyConfig::default()
    };
    let (mut lo, mut hi, mut mean_on, mut mean_off) = (f64::INFINITY, 0.0f64, 0.0, 0.0);
    for i in 0..40 {
        let data = [passage_input(g, &m, six_car_s(speed), 20_000 + i)];
        let a = fit(g, &data, &IdentifyConfig::default()).unwrap();
        let b = fit(g, &data, &off).unwrap();
        let lam = a.composite_scale;
        lo = lo.min(lam);
        hi = hi.max(lam);
        assert_eq!(b.composite_scale, 1.0);
        assert!(
            (a.glrt.statistic * lam - b.glrt.statistic).abs() <= 1e-9 * b.glrt.statistic.max(1.0)
        );
        assert!(!a.glrt.changed || b.glrt.changed);
        mean_on += a.glrt.statistic_k0 / 40.0;
        mean_off += b.glrt.statistic_k0 / 40.0;
    }
    eprintln!(
        "100 km/h: λ in [{lo:.4}, {hi:.4}]; mean Λ_K0 corrected {mean_on:.3}, uncorrected {mean_off:.3}"
    );
    assert!(lo >= 1.03 && hi <= 1.12, "{lo} {hi}");
}
