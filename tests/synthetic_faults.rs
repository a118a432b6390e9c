//! Synthetic passages, test 3: every fault preset is flagged in the bands where the physics
//! says it changes the measured spectrum, and nowhere else.
//!
//! The expectation is derived from the model, independently of the code under test: the
//! faulty system is built through the parameter loader (`--set`-style overrides, not
//! `Fault::apply`), predicted with `predict()` on its own 0.1 Hz grid and band-integrated;
//! the loose sensor's transmissibility is re-implemented here. Per band the expected
//! measured/predicted ratio is `E_b = 10 log10((P_fault + N)/(P_healthy + N))` (N = noise
//! floor × width). A synthetic passage of the faulty system is then judged against the
//! healthy prediction, and for every tested band with bounds `[lo, hi]`:
//!
//! * `E_b > hi + g` ⇒ must be HIGH; `E_b < lo − g` ⇒ must be LOW;
//! * `lo + g < E_b < hi − g` ⇒ must be consistent (not flagged);
//! * otherwise the outcome is a coin toss and not asserted,
//!
//! with the guard `g = 4 σ_b + 0.15 dB`: `σ_b = 4.34 √(2/(0.8 ν_b))` dB is the sd of a band's
//! log ratio allowing the effective EDOF to be 20 % below the flat-spectrum band EDOF
//! (measured in test 2), 0.15 dB covers the Welch smoothing bias at steep slopes (≤ 0.11 dB,
//! test 2). A 4σ guard makes a wrong verdict by chance ≈ 6e-5 per band.
//!
//! This is run with the default rule (99 %, 3 dB margin) and with margin 0 (a perfectly
//! calibrated model); on top, the physics of each fault is checked on the expectation
//! (which bands, which direction) and the detection count is required to be non-zero
//! where the physics gives a detectable effect.

use std::path::Path;
use symtrack::config::{self, LoadedParams};
use symtrack::predict::EngineInputs;
use symtrack::predict::{FrequencyGrid, predict};
use symtrack::simulation::*;
use symtrack::spectra::{Band, DeviationFlag, SpectraConfig, band_mean_square_from_grid};

fn load(overrides: &[&str]) -> LoadedParams {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &o,
    )
    .unwrap()
}

const SPEED: f64 = 22.2;
const NOISE: f64 = DEFAULT_NOISE_FLOOR_PSD;

/// Band mean squares of the sensor output of `inputs` (× `gain(f)`) by `predict()` on a
/// linear 0.1 Hz grid 0.5–1200 Hz (resolves the inter-wheel ripple).
fn band_ms(inputs: &EngineInputs, bands: &[Band], gain: impl Fn(f64) -> f64) -> Vec<f64> {
    let grid = FrequencyGrid {
        fmin_hz: 0.5,
        fmax_hz: 1200.0,
        points: 11_996,
        log: false,
    };
    let p = predict(inputs, SPEED, &grid, f64::INFINITY).unwrap();
    let s: Vec<f64> = p
        .psd_of(SENSOR_CHANNEL)
        .unwrap()
        .iter()
        .zip(&p.frequency_hz)
        .map(|(s, f)| s * gain(*f))
        .collect();
    bands
        .iter()
        .map(|b| band_mean_square_from_grid(&p.frequency_hz, &s, b).unwrap())
        .collect()
}

/// The test's own mount transmissibility |T|² = (1 + (2ζr)²)/((1 − r²)² + (2ζr)²).
fn mount_gain(f: f64, fn_hz: f64, zeta: f64) -> f64 {
    let r = f / fn_hz;
    (1.0 + (2.0 * zeta * r).powi(2)) / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2))
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Expect {
    High,
    Low,
    Consistent,
    Either,
}

struct BandOutcome {
    label: String,
    center_hz: f64,
    upper_hz: f64,
    expected_db: f64,
    expect: Expect,
    flag: DeviationFlag,
    ratio_db: f64,
}

struct Case {
    preset: FaultPreset,
    healthy: Vec<&'static str>,
    faulty: Vec<&'static str>,
    mount: Option<(f64, f64)>,
}

fn run_case(
    case: &Case,
    seeds: &[u64],
    rules: &[(&str, SpectraConfig)],
) -> Vec<Vec<Vec<BandOutcome>>> {
    let hl = load(&case.healthy);
    let healthy = hl.build(None);
    let faulty = load(&case.faulty).build(None);
    let generator = load(&["track.generator.enabled=true"])
        .build(None)
        .track
        .generator;
    let fault = case.preset.fault(generator);
    let cmp_cfg = CheckConfig {
        comparison: hl.comparison_config(),
        ..Default::default()
    };
    let pred = ModelSpectrum::predict_fine(
        &healthy,
        SENSOR_CHANNEL,
        SPEED,
        cmp_cfg.comparison.model_fmin_hz,
        cmp_cfg.comparison.model_fmax_hz,
        f64::INFINITY,
    )
    .unwrap();
    let mut out = Vec::new();
    for &seed in seeds {
        let spec = PassageSpec {
            seed,
            ..PassageSpec::new(SPEED)
        };
        let rec = synthesize(&healthy, &fault, &spec).unwrap();
        let mut per_rule = Vec::new();
        for (_, rule) in rules {
            let cmp = compare_with_model(&pred, rule, &rec.as_record(), &cmp_cfg).unwrap();
            let tested: Vec<_> = cmp.report.channels[0]
                .bands
                .iter()
                .filter(|d| d.lower_db.is_some())
                .collect();
            let bands: Vec<Band> = tested.iter().map(|d| d.band.clone()).collect();
            let p_h = band_ms(&healthy, &bands, |_| 1.0);
            let p_f = match case.mount {
                Some((fn_hz, zeta)) => band_ms(&faulty, &bands, |f| mount_gain(f, fn_hz, zeta)),
                None => band_ms(&faulty, &bands, |_| 1.0),
            };
            let mut v = Vec::new();
            for ((d, ph), pf) in tested.iter().zip(&p_h).zip(&p_f) {
                let n = NOISE * d.band.width_hz();
                let e = 10.0 * ((pf + n) / (ph + n)).log10();
                let (lo, hi) = (d.lower_db.unwrap(), d.upper_db.unwrap());
                let sigma = 10.0 / std::f64::consts::LN_10 * (2.0 / (0.8 * d.edof)).sqrt();
                let g = 4.0 * sigma + 0.15;
                let expect = if e > hi + g {
                    Expect::High
                } else if e < lo - g {
                    Expect::Low
                } else if e > lo + g && e < hi - g {
                    Expect::Consistent
                } else {
                    Expect::Either
                };
                v.push(BandOutcome {
                    label: d.band.label.clone(),
                    center_hz: d.band.center_hz,
                    upper_hz: d.band.upper_hz,
                    expected_db: e,
                    expect,
                    flag: d.flag,
                    ratio_db: d.ratio_db.unwrap(),
                });
            }
            per_rule.push(v);
        }
        out.push(per_rule);
    }
    out
}

/// Frequency of the largest predicted sensor PSD value in [lo, hi] Hz.
fn peak_hz(inputs: &EngineInputs, lo: f64, hi: f64) -> f64 {
    let grid = FrequencyGrid {
        fmin_hz: lo,
        fmax_hz: hi,
        points: ((hi - lo) / 0.1) as usize + 1,
        log: false,
    };
    let p = predict(inputs, SPEED, &grid, f64::INFINITY).unwrap();
    p.max_in(SENSOR_CHANNEL, lo, hi).unwrap().frequency_hz
}

fn labels(bands: &[BandOutcome], e: Expect) -> Vec<&str> {
    bands
        .iter()
        .filter(|b| b.expect == e)
        .map(|b| b.label.as_str())
        .collect()
}

#[test]
fn fault_presets_are_flagged_where_the_physics_says() {
    // The library's default rule (config/paper.yaml uses it): 99 % per band, 3 dB margin.
    let default_rule = SpectraConfig::default();
    let mut zero = default_rule.clone();
    zero.deviation.model_margin_db = 0.0;
    let rules = [("default", default_rule), ("margin 0", zero)];
    let case = |preset, healthy: &[&'static str], faulty: &[&'static str], mount| Case {
        preset,
        healthy: healthy.to_vec(),
        faulty: faulty.to_vec(),
        mount,
    };
    let soft = [
        "track.pad.k0_n_per_m=9.6e6",
        "track.calibration.method=none",
    ];
    let hard = [
        "track.pad.k0_n_per_m=2.4e7",
        "track.calibration.method=none",
    ];
    let gen_on = ["track.generator.enabled=true"];
    let cases = [
        case(FaultPreset::Healthy, &[], &[], None),
        case(FaultPreset::PadSoftening, &[], &soft, None),
        case(FaultPreset::PadHardening, &[], &hard, None),
        case(FaultPreset::GeneratorMissing, &gen_on, &[], None),
        case(FaultPreset::GeneratorAdded, &[], &gen_on, None),
        case(
            FaultPreset::RoughTrack,
            &[],
            &["irregularity.grade=3"],
            None,
        ),
        case(FaultPreset::LooseSensor, &[], &[], Some((500.0, 0.1))),
    ];
    let paper = load(&[]).build(None);
    // Peak A of the healthy rail (the wheel-on-track resonance, ≈ 55 Hz).
    let f_a = peak_hz(&paper, 30.0, 100.0);
    assert!((45.0..65.0).contains(&f_a), "peak A at {f_a} Hz");
    for case in &cases {
        let res = run_case(case, &[21, 22], &rules);
        for (s, per_rule) in res.iter().enumerate() {
            for ((rname, _), bands) in rules.iter().zip(per_rule) {
                let what = format!("{} seed {s} rule {rname}", case.preset);
                eprintln!(
                    "== {what}: expected HIGH {:?}, LOW {:?}",
                    labels(bands, Expect::High),
                    labels(bands, Expect::Low)
                );
                // 1. Where the expectation is clear, the verdict must follow it.
                for b in bands {
                    let ok = match b.expect {
                        Expect::High => b.flag == DeviationFlag::High,
                        Expect::Low => b.flag == DeviationFlag::Low,
                        Expect::Consistent => b.flag == DeviationFlag::Consistent,
                        Expect::Either => true,
                    };
                    assert!(
                        ok,
                        "{what}, band {}: expected {:?} (E = {:+.2} dB), measured {:+.2} dB → {:?}",
                        b.label, b.expect, b.expected_db, b.ratio_db, b.flag
                    );
                }
            }
            let (default, zero) = (&per_rule[0], &per_rule[1]);
            let high0 = || zero.iter().filter(|b| b.expect == Expect::High);
            let low0 = || zero.iter().filter(|b| b.expect == Expect::Low);
            // 2. The physics of each fault, on the expectation (the verdicts follow by 1).
            match case.preset {
                FaultPreset::Healthy => {
                    assert!(
                        default.iter().all(|b| b.expect == Expect::Consistent
                            && b.flag == DeviationFlag::Consistent)
                    );
                }
                FaultPreset::PadSoftening | FaultPreset::PadHardening => {
                    // Softer pads: less track stiffness ⇒ more quasi-static rail deflection
                    // below peak A (+3 dB for K × 0.6: receptance ∝ K^(−3/4) ⇒ 0.6^(−1.5)
                    // = +3.3 dB) and peak A moves down, so the bands at and above it lose
                    // level. Harder pads: the mirror image.
                    let (below, above): (Vec<_>, Vec<_>) =
                        if case.preset == FaultPreset::PadSoftening {
                            (high0().collect(), low0().collect())
                        } else {
                            (low0().collect(), high0().collect())
                        };
                    assert!(
                        below.len() >= 2 && !above.is_empty(),
                        "{}: {below:?} {above:?}",
                        case.preset,
                        below = below.iter().map(|b| &b.label).collect::<Vec<_>>(),
                        above = above.iter().map(|b| &b.label).collect::<Vec<_>>()
                    );
                    assert!(
                        below.iter().all(|b| b.upper_hz < f_a),
                        "{}: bands below peak A {f_a} Hz",
                        case.preset
                    );
                    assert!(
                        above
                            .iter()
                            .all(|b| b.upper_hz > f_a && b.center_hz < 200.0),
                        "{}: bands above peak A",
                        case.preset
                    );
                    // Quasi-static level change below peak A: 10 log10(factor^(−3/2)), to
                    // 0.5 dB (the Winkler exponent −3/4 is an approximation for discrete
                    // supports and the wheel-on-rail coupling).
                    let factor: f64 = if case.preset == FaultPreset::PadSoftening {
                        0.6
                    } else {
                        1.5
                    };
                    let qs = -15.0 * factor.log10();
                    let b20 = zero.iter().find(|b| b.label == "20").unwrap();
                    assert!(
                        (b20.expected_db - qs).abs() < 0.5,
                        "{}: 20 Hz band {:+.2} dB vs {qs:+.2}",
                        case.preset,
                        b20.expected_db
                    );
                    // With the default 3 dB margin these ±3 dB changes are at the bound:
                    // nothing is *required* to be flagged there, and nothing above 160 Hz may be.
                    assert!(
                        default
                            .iter()
                            .filter(|b| b.center_hz > 160.0)
                            .all(|b| b.flag == DeviationFlag::Consistent)
                    );
                }
                FaultPreset::GeneratorMissing | FaultPreset::GeneratorAdded => {
                    // Peak B (wheel–rail contact resonance against the rail's local mass)
                    // is ≈ 780 Hz with the generator's added mass and ≈ 860 Hz without.
                    let with = load(&gen_on).build(None);
                    let shift = peak_hz(&paper, 500.0, 1200.0) - peak_hz(&with, 500.0, 1200.0);
                    assert!((50.0..120.0).contains(&shift), "peak B shift {shift} Hz");
                    // The largest expected change is in the 630–1000 Hz bands, and every
                    // band required to flag at margin 0 is one of them.
                    let in_b = |b: &BandOutcome| ["630", "800", "1k"].contains(&b.label.as_str());
                    let max = zero
                        .iter()
                        .max_by(|a, b| a.expected_db.abs().total_cmp(&b.expected_db.abs()))
                        .unwrap();
                    assert!(in_b(max), "largest change in band {}", max.label);
                    assert!(high0().chain(low0()).count() >= 1 && high0().chain(low0()).all(in_b));
                    // Direction: without the generator the 1 kHz band (above peak B) rises.
                    let k = zero.iter().find(|b| b.label == "1k").unwrap();
                    let up = case.preset == FaultPreset::GeneratorMissing;
                    assert!(if up {
                        k.expected_db > 0.5
                    } else {
                        k.expected_db < -0.5
                    });
                    // The generator changes no band by ≥ 1.5 dB: invisible with a 3 dB margin.
                    assert!(
                        default.iter().all(|b| b.expect == Expect::Consistent
                            && b.flag == DeviationFlag::Consistent)
                    );
                }
                FaultPreset::RoughTrack => {
                    // Linear system: every PSD scales by the ratio of the published AAR
                    // roughness constants A_v of grades 3 and 5 (0.6816 and 0.2095 cm²·rad/m,
                    // FRA/AAR six-grade table), +5.12 dB.
                    let db = 10.0 * (0.6816f64 / 0.2095).log10();
                    for b in zero {
                        // Noise is ≤ 0.05 % of the predicted bands here: ≤ 0.002 dB.
                        assert!(
                            (b.expected_db - db).abs() < 0.01,
                            "band {}: {}",
                            b.label,
                            b.expected_db
                        );
                    }
                    // Broadband HIGH even with the 3 dB margin (from the 63 Hz band up the
                    // band EDOF makes it certain), never LOW.
                    assert!(default.iter().filter(|b| b.expect == Expect::High).count() >= 12);
                    assert!(default.iter().all(|b| b.flag != DeviationFlag::Low));
                }
                FaultPreset::LooseSensor => {
                    // |T|² ≈ 1 well below f_n, 26 (+14 dB) at f_n, 1 at √2 f_n, < 1 above.
                    let fn_hz = 500.0;
                    assert!(
                        zero.iter()
                            .filter(|b| b.center_hz < 0.2 * fn_hz)
                            .all(|b| b.expected_db.abs() < 0.5)
                    );
                    for b in high0() {
                        assert!(
                            b.center_hz > 0.35 * fn_hz && b.center_hz < 1.4 * fn_hz,
                            "HIGH band {}",
                            b.label
                        );
                    }
                    for b in low0() {
                        assert!(b.center_hz > 1.4 * fn_hz, "LOW band {}", b.label);
                    }
                    // With the default rule: the f_n band far out (ERROR), bands below
                    // 0.5 f_n clean.
                    let b500 = default.iter().find(|b| b.label == "500").unwrap();
                    assert!(b500.expect == Expect::High && b500.expected_db > 10.0);
                    assert!(
                        default
                            .iter()
                            .filter(|b| b.center_hz < 0.5 * fn_hz)
                            .all(|b| b.flag == DeviationFlag::Consistent)
                    );
                }
            }
        }
    }
}

#[test]
fn presets_change_exactly_what_the_parameter_file_would() {
    let paper = load(&[]).build(None);
    let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-12;
    // Pad presets = the parameter file with K0 scaled (everything else identical).
    for (preset, k0) in [
        (FaultPreset::PadSoftening, 9.6e6),
        (FaultPreset::PadHardening, 2.4e7),
    ] {
        let f = preset.fault(None).apply(&paper).unwrap();
        let mut expected = load(&[
            &format!("track.pad.k0_n_per_m={k0}"),
            "track.calibration.method=none",
        ])
        .build(None);
        assert!(close(f.inputs.track.pad.k0_n_per_m, k0));
        expected.track.pad.k0_n_per_m = f.inputs.track.pad.k0_n_per_m;
        assert_eq!(f.inputs, expected);
        assert_eq!(f.sensor_mount, None);
    }
    let with = load(&["track.generator.enabled=true"]).build(None);
    let generator = with.track.generator;
    assert_eq!(
        FaultPreset::GeneratorMissing
            .fault(generator)
            .apply(&with)
            .unwrap()
            .inputs,
        paper
    );
    assert_eq!(
        FaultPreset::GeneratorAdded
            .fault(generator)
            .apply(&paper)
            .unwrap()
            .inputs,
        with
    );
    assert_eq!(
        FaultPreset::RoughTrack
            .fault(None)
            .apply(&paper)
            .unwrap()
            .inputs,
        load(&["irregularity.grade=3"]).build(None)
    );
    let loose = FaultPreset::LooseSensor.fault(None).apply(&paper).unwrap();
    assert_eq!(loose.inputs, paper);
    assert_eq!(
        loose.sensor_mount,
        Some(SensorMount {
            natural_hz: 500.0,
            damping_ratio: 0.1
        })
    );
    assert_eq!(
        FaultPreset::Healthy
            .fault(None)
            .apply(&paper)
            .unwrap()
            .inputs,
        paper
    );
    // German low disturbance → high.
    let german = load(&["irregularity.spectrum=german_low"]).build(None);
    assert_eq!(
        FaultPreset::RoughTrack
            .fault(None)
            .apply(&german)
            .unwrap()
            .inputs,
        load(&["irregularity.spectrum=german_high"]).build(None)
    );

    // Not applicable: clear messages naming the preset and the way out.
    let msg = |r: Result<FaultedModel, SimulationError>| r.unwrap_err().to_string();
    let m = msg(FaultPreset::GeneratorMissing.fault(None).apply(&paper));
    assert!(
        m.starts_with("generator-missing: ") && m.contains("track.generator.enabled=true"),
        "{m}"
    );
    let m = msg(FaultPreset::GeneratorAdded.fault(None).apply(&with));
    assert!(
        m.starts_with("generator-added: ") && m.contains("generator-missing"),
        "{m}"
    );
    let m = msg(FaultPreset::RoughTrack
        .fault(None)
        .apply(&load(&["irregularity.grade=2"]).build(None)));
    assert!(m.starts_with("rough-track: AAR grade 2"), "{m}");
    let m = msg(FaultPreset::RoughTrack
        .fault(None)
        .apply(&load(&["irregularity.spectrum=chinese_ballastless"]).build(None)));
    assert!(m.contains("chinese_ballastless"), "{m}");
    let m = msg(Fault::PadStiffness { factor: 0.0 }.apply(&paper));
    assert!(m.starts_with("pad_factor = 0: must be > 0"), "{m}");
    let m = msg(Fault::LooseSensor(SensorMount {
        natural_hz: -5.0,
        damping_ratio: 0.1,
    })
    .apply(&paper));
    assert!(m.starts_with("mount_natural_hz = -5"), "{m}");
}
