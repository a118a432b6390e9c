//! The generalised Maxwell (Prony) fit of the pad, magnitude and phase error against the
//! configured pad over 1–1000 Hz, and the frequency-domain use of the identical series.
//!
//! Evidence: the error table is computed against the configured pad law of
//! `model::pad` (independent of the fit); the bounds below are the measured errors with a
//! small allowance, justified as the limit of the model class where it is one.
mod common;

use common::*;
use symtrack::model::pad::{Pad, PadDamping};
use symtrack::simulation::time_domain::{PadFit, PadFitConfig, fit_pad};

fn print(name: &str, fit: &PadFit) {
    println!(
        "{name}: k∞ = {:.4e} N/m, c∞ = {:.4e} N·s/m, arms (k N/m, relaxation Hz):",
        fit.series.static_stiffness_n_per_m(),
        fit.series.viscous_n_s_per_m()
    );
    for a in fit.series.arms() {
        println!(
            "    {:.4e}  {:.2}",
            a.stiffness_n_per_m,
            1.0 / (2.0 * std::f64::consts::PI * a.relaxation_time_s)
        );
    }
    println!("     f Hz   |k| error   phase error");
    for (i, f) in fit.freq_hz.iter().enumerate().step_by(10) {
        println!(
            "  {f:8.2}   {:+7.2} %   {:+6.2}°",
            100.0 * fit.magnitude_error[i],
            fit.phase_error_deg[i]
        );
    }
    println!(
        "  max        {:6.2} %   {:6.2}°",
        100.0 * fit.max_magnitude_error(),
        fit.max_phase_error_deg()
    );
}

/// The paper's pad: storage K0 (f/f0)^0.131 above f0 = 4 Hz, clamped below, with a
/// 50 kN·s/m viscous dashpot. That pairing is not causal — a storage stiffness rising
/// with frequency brings, in any passive causal material, a loss of about (π/2)·0.131·K
/// that the viscous model does not have — so no passive Maxwell series can follow it
/// exactly. The first fit stage is the global optimum of the convex problem over 8
/// relaxation times per decade (1 to 10 000 Hz); it uses 4 arms, and allowing up to 8 arms
/// does not improve the fit by more than 1 % of its error: the residual error is the
/// limit of the passive class, not of the optimiser. Measured: 6.6 % in magnitude (at
/// 3 Hz, where the law's clamp sits), 5.4° in phase (near 18 Hz). Bounds 7 % and 5.7°.
/// The static stiffness is the pad's K0 exactly (the fit holds it).
#[test]
fn paper_pad_fit_error_is_the_passive_limit() {
    let pad = paper_track(PAPER_SPACING_M, false).pad;
    let fit = fit_pad(&pad, &PadFitConfig::default()).unwrap();
    print("paper pad (viscous), 5 arms", &fit);
    assert!(fit.max_magnitude_error() < 0.07);
    assert!(fit.max_phase_error_deg() < 5.7);
    assert_eq!(fit.series.static_stiffness_n_per_m(), 1.6e7);
    let wide = fit_pad(
        &pad,
        &PadFitConfig {
            arms: 8,
            ..PadFitConfig::default()
        },
    )
    .unwrap();
    assert!(wide.max_magnitude_error() > 0.99 * fit.max_magnitude_error());
    assert!(wide.max_phase_error_deg() > 0.99 * fit.max_phase_error_deg());
}

/// The causal power-law pad (loss factor tan(0.131π/2) = 0.21 at every frequency, the
/// storage law clamped below 4 Hz). A constant phase is what Maxwell arms on a log grid
/// reproduce well, except at the bottom of the band: with the static stiffness held at
/// K0 the series cannot have the law's loss down to 1 Hz. Measured: 4.2 % in magnitude,
/// 9.5° in phase at 1 Hz, 3.5° at 5 Hz, ≤ 1.9° above 10 Hz and ≤ 0.5° above 100 Hz.
/// Bounds 4.5 %, 10°, 3.8° above 5 Hz, 2.2° above 10 Hz, 0.6° above 100 Hz.
#[test]
fn causal_pad_fit_error() {
    let pad = Pad {
        damping: PadDamping::Causal,
        ..paper_track(PAPER_SPACING_M, false).pad
    };
    let fit = fit_pad(&pad, &PadFitConfig::default()).unwrap();
    print("causal pad, 5 arms", &fit);
    assert!(fit.max_magnitude_error() < 0.045);
    assert!(fit.max_phase_error_deg() < 10.0);
    for (f, p) in fit.freq_hz.iter().zip(&fit.phase_error_deg) {
        if *f > 5.0 {
            assert!(p.abs() < 3.8, "{f} Hz: {p}°");
        }
        if *f >= 10.0 {
            assert!(p.abs() < 2.2, "{f} Hz: {p}°");
        }
        if *f > 100.0 {
            assert!(p.abs() < 0.6, "{f} Hz: {p}°");
        }
    }
}

/// The frequency-domain engine evaluates the identical impedance: `Pad::from_maxwell`
/// returns the series' complex stiffness bit for bit, and a track built on it gives the
/// same support stiffness (plumbing: both sides are the same function).
#[test]
fn the_fitted_pad_is_the_frequency_domain_pad() {
    let mut track = paper_track(PAPER_SPACING_M, false);
    let fit = fit_pad(&track.pad, &PadFitConfig::default()).unwrap();
    track.pad = Pad::from_maxwell(fit.series);
    for f in [0.0, 1.0, 37.0, 500.0, 2000.0] {
        assert_eq!(track.support_stiffness(f), fit.series.complex_stiffness(f));
    }
    assert_eq!(track.pad.storage_stiffness(0.0), 1.6e7);
}
