//! Time-domain simulator, check 3: an ensemble of random passages against the
//! frequency-domain pseudo-excitation engine. Contact-force PSDs of the four wheels
//! (vehicle frame, Welch over each run) averaged over seeds, per 1/3-octave band, against
//! the PEM contact-force PSD of `model::pem::CoupledModel` for the same (fitted) pad.
//!
//! Evidence: independent. The simulator rolls the wheels over a finite rail on discrete
//! supports through one Gaussian sample path of the spectrum, integrating step by step;
//! PEM holds the vehicle still over an infinite periodic track and propagates the PSD per
//! frequency. Shared: parameter types, element matrices, the pad impedance.
//!
//! Like for like: the PEM side is
//! - averaged over 8 contact phases ξ (wheel 1 at (i + ½)l/8), because the rolling wheels
//!   sample every position within a span (docs/model.md, contact position within a span);
//! - evaluated at the warped frequency f̃ = tan(πfΔt)/(πΔt) of the track and vehicle (the
//!   trapezoidal step's exact frequency map; the irregularity is sampled exactly, so its
//!   pseudo excitation stays at f) — the unwarped comparison is printed too;
//! - integrated over the same Welch bins with the same band weights.
//!
//! The contact law is the linearised one (the PEM's); the ignored long run also reports
//! the non-linear Hertz law against the same reference.
//!
//! Bounds: per band and wheel, ν R ~ χ²_ν under "both engines agree" with R the ratio of
//! the seed-averaged Welch band power to the PEM band power and ν the sum over seeds of
//! the band's equivalent degrees of freedom (`spectra`'s Welch band EDOF model, Hann 50 %).
//! Two-sided 99 % family-wise (Bonferroni over all bands × wheels), widened by 0.05 dB for
//! the simulator's known approximations: the irregularity's linear interpolation
//! (≤ 0.028 dB at the shortest wavelength), the decimation filter's pass-band ripple
//! (≤ 0.01 dB); further differences the PEM neglects — convection O((v/c)²) ≈ 1e-3, mixing
//! between contact phases O(|ΔH/H|²) < 1e-3 — are smaller. The wheels share one profile,
//! so their estimates are correlated; Bonferroni stays conservative.
mod common;

use common::*;
use std::f64::consts::PI;
use symtrack::model::pem::{CoupledModel, TrackMethod};
use symtrack::simulation::time_domain::*;
use symtrack::spectra::welch::bin_weights;
use symtrack::spectra::{
    BandKind, QualityConfig, WelchConfig, bands_between, chi2_quantile, welch,
};

struct Spec {
    speed_mps: f64,
    seeds: u64,
    duration_s: f64,
    settle_s: f64,
    max_freq_hz: f64,
    law: ContactLaw,
    band_hz: (f64, f64),
}

/// Per band and wheel: (centre Hz, wheel, R, lower bound, upper bound, R unwarped).
type Row = (f64, usize, f64, f64, f64, f64);

const SEGMENT: usize = 2560; // 0.5 s at 5120 Hz: 2 Hz bins
const MARGIN_DB: f64 = 0.05;
const FAMILY_CONFIDENCE: f64 = 0.99;

fn ensemble(spec: &Spec) -> Vec<Row> {
    let t = paper_track(PAPER_SPACING_M, false);
    let train = Train::uniform(metro_vehicle(), 1, 19.0, Some(70e3));
    let wc = WelchConfig {
        segment_len: SEGMENT,
        ..WelchConfig::default()
    };
    let run = |seed: u64| {
        let mut cfg = TimeDomainConfig::new(
            spec.speed_mps,
            HertzSpec::Linearised {
                stiffness_n_per_m: HERTZ_N_PER_M,
                at_load_n: 70e3,
            },
        );
        cfg.irregularity = Some(aar5());
        cfg.seed = seed;
        cfg.duration_s = spec.duration_s;
        cfg.max_freq_hz = spec.max_freq_hz;
        cfg.contact_law = spec.law;
        let r = simulate(&t, &train, &cfg).unwrap();
        let skip = (spec.settle_s * r.sample_rate_hz) as usize;
        let bands: Vec<_> = (0..4)
            .map(|j| {
                welch(
                    &r.wheels[j].contact_force_n[skip..],
                    r.sample_rate_hz,
                    &wc,
                    &QualityConfig::default(),
                )
                .unwrap()
                .band_spectrum(
                    BandKind::ThirdOctave,
                    spec.band_hz.0,
                    spec.band_hz.1,
                )
            })
            .collect();
        (r, bands)
    };
    let seeds: Vec<u64> = (0..spec.seeds).collect();
    let runs: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(seeds.len().div_ceil(2))
            .map(|chunk| s.spawn(move || chunk.iter().map(|&sd| run(sd)).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let r0 = &runs[0].0;
    let (fs, dt) = (r0.sample_rate_hz, r0.dt_s);
    let df = fs / SEGMENT as f64;
    let nb = SEGMENT / 2 + 1;
    let mut fd = r0.track.clone();
    fd.elements_per_span = r0.rail.elements_per_span;
    let models: Vec<CoupledModel> = (0..8)
        .map(|i| {
            CoupledModel::new(
                metro_vehicle(),
                HERTZ_N_PER_M,
                &fd,
                TrackMethod::Symplectic,
                aar5(),
                spec.speed_mps,
                (i as f64 + 0.5) / 8.0 * PAPER_SPACING_M,
                0.0,
            )
            .unwrap()
        })
        .collect();
    let bands = bands_between(BandKind::ThirdOctave, spec.band_hz.0, spec.band_hz.1);
    let k_top = ((bands.last().unwrap().upper_hz / df).ceil() as usize + 1).min(nb - 1);
    let mut warped = vec![[0.0f64; 4]; nb];
    let mut plain = vec![[0.0f64; 4]; nb];
    for k in 1..=k_top {
        let f = k as f64 * df;
        let fw = (PI * f * dt).tan() / (PI * dt);
        for m in &models {
            let r = m.pseudo_excitation(f);
            let a = m.solve(fw, r).unwrap();
            let b = m.solve(f, r).unwrap();
            for j in 0..4 {
                warped[k][j] += a.contact_force[j].norm_sqr() / models.len() as f64;
                plain[k][j] += b.contact_force[j].norm_sqr() / models.len() as f64;
            }
        }
    }
    let tests = (bands.len() * 4) as f64;
    let alpha = (1.0 - FAMILY_CONFIDENCE) / tests;
    let margin = 10f64.powf(MARGIN_DB / 10.0);
    let mut rows = Vec::new();
    for (bi, band) in bands.iter().enumerate() {
        let (first, w) = bin_weights(band, df, nb);
        for j in 0..4 {
            let model_power = |psd: &[[f64; 4]]| -> f64 {
                w.iter()
                    .enumerate()
                    .map(|(i, wi)| wi * psd[first + i][j] * df)
                    .sum()
            };
            let est: Vec<_> = runs.iter().map(|(_, b)| &b[j].bands[bi]).collect();
            assert!(
                est.iter().all(|e| e.resolved),
                "band {} unresolved",
                band.center_hz
            );
            let mean = est.iter().map(|e| e.mean_square).sum::<f64>() / est.len() as f64;
            let nu: f64 = est.iter().map(|e| e.edof).sum();
            let lo = chi2_quantile(nu, alpha / 2.0).unwrap() / nu / margin;
            let hi = chi2_quantile(nu, 1.0 - alpha / 2.0).unwrap() / nu * margin;
            rows.push((
                band.center_hz,
                j,
                mean / model_power(&warped),
                lo,
                hi,
                mean / model_power(&plain),
            ));
        }
    }
    let db = |x: f64| 10.0 * x.log10();
    println!(
        "{:.2} m/s, {} seeds × {} s ({} s settling), f_max {} Hz, {:?} contact, Δt = {:.2} µs",
        spec.speed_mps,
        spec.seeds,
        spec.duration_s,
        spec.settle_s,
        spec.max_freq_hz,
        spec.law,
        dt * 1e6
    );
    println!("band Hz   wheel  TD/PEM dB   bounds dB          unwarped dB");
    for (c, j, r, lo, hi, u) in &rows {
        println!(
            "{c:8.1}  {}      {:+.3}     [{:+.3}, {:+.3}]   {:+.3}",
            j + 1,
            db(*r),
            db(*lo),
            db(*hi),
            db(*u)
        );
    }
    rows
}

fn assert_within(rows: &[Row]) {
    let outside: Vec<_> = rows
        .iter()
        .filter(|(_, _, r, lo, hi, _)| r < lo || r > hi)
        .collect();
    assert!(
        outside.is_empty(),
        "bands outside their χ² bounds: {outside:?}"
    );
}

/// CI size: 24 seeds × 2.5 s (0.5 s discarded for the start), 500 Hz of interest
/// (Δt = 97.7 µs), 1/3-octave bands 20–400 Hz, linearised contact.
#[test]
fn contact_force_psd_ensemble_matches_pem() {
    let rows = ensemble(&Spec {
        speed_mps: SPEED_MPS,
        seeds: 24,
        duration_s: 2.5,
        settle_s: 0.5,
        max_freq_hz: 500.0,
        law: ContactLaw::Linearised,
        band_hz: (18.0, 450.0),
    });
    assert_within(&rows);
}

/// Long run (≈ 10 min on two free cores; `cargo test --release --test
/// time_domain_ensemble -- --ignored`): 50 seeds × 3 s at two speeds, 80 and 120 km/h,
/// 1 kHz of interest (Δt = 48.8 µs), bands 20–800 Hz; linearised contact asserted within
/// the bounds, non-linear Hertz contact (80 km/h) reported against the same reference
/// (its difference is the contact non-linearity, not an error).
#[test]
#[ignore]
fn contact_force_psd_ensemble_matches_pem_long() {
    let spec = |speed_mps, law| Spec {
        speed_mps,
        seeds: 50,
        duration_s: 3.0,
        settle_s: 0.5,
        max_freq_hz: 1000.0,
        law,
        band_hz: (18.0, 900.0),
    };
    for v in [80.0 / 3.6, 120.0 / 3.6] {
        assert_within(&ensemble(&spec(v, ContactLaw::Linearised)));
    }
    let hertz = ensemble(&spec(SPEED_MPS, ContactLaw::Hertz));
    let worst = hertz
        .iter()
        .map(|(_, _, r, _, _, _)| (10.0 * r.log10()).abs())
        .fold(0.0, f64::max);
    println!("Hertz contact: largest band difference from the linear PEM {worst:.3} dB");
}
