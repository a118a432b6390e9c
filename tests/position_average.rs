//! Position averaging over the support period (`predict_position_averaged`,
//! `analysis.position_average_phases`): the vehicle-frame PSDs averaged over N wheel phases
//! within the span (docs/model.md, "Position averaging over the support period").
use std::path::Path;
use symtrack::predict::*;

fn paper() -> EngineInputs {
    symtrack::config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap()
    .build(Some(false))
}

const GRID: FrequencyGrid = FrequencyGrid {
    fmin_hz: 1.0,
    fmax_hz: 1500.0,
    points: 600,
    log: true,
};

const OUTPUTS: [&str; 4] = [
    "rail_contact1_accel",
    "wheelset1_accel",
    "contact_force1",
    "car_body_bounce_accel",
];

/// Largest relative difference of the 1/3-octave band mean PSDs of [`OUTPUTS`].
fn band_difference(a: &Prediction, b: &Prediction) -> f64 {
    let mut worst: f64 = 0.0;
    for o in OUTPUTS {
        let (x, y) = (
            a.bands.mean_psd.get(o).unwrap(),
            b.bands.mean_psd.get(o).unwrap(),
        );
        for (p, q) in x.iter().zip(y) {
            if p.is_finite() && q.is_finite() && *q > 0.0 {
                worst = worst.max((p / q - 1.0).abs());
            }
        }
    }
    worst
}

fn averaged(inputs: &EngineInputs, n: usize) -> Prediction {
    predict_position_averaged(inputs, inputs.speed_mps, &GRID, 1000.0, n).unwrap()
}

/// N_ξ = 1 is today's prediction at the configured phase, bit for bit (every PSD, band,
/// RMS and peak compared by its bits), and so is the default of the configuration key.
/// Plumbing: it proves the option off changes nothing.
#[test]
fn one_phase_is_todays_prediction_bit_for_bit() {
    let inp = paper();
    let today = predict(&inp, inp.speed_mps, &GRID, 1000.0).unwrap();
    let one = averaged(&inp, 1);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for ((na, pa), (_, pb)) in today.psd.0.iter().zip(&one.psd.0) {
        assert_eq!(bits(pa), bits(pb), "psd {na}");
    }
    for ((na, pa), (_, pb)) in today.bands.mean_psd.0.iter().zip(&one.bands.mean_psd.0) {
        assert_eq!(bits(pa), bits(pb), "band {na}");
    }
    for ((na, ra), (_, rb)) in today.rms.0.iter().zip(&one.rms.0) {
        assert_eq!(ra.to_bits(), rb.to_bits(), "rms {na}");
    }
    assert_eq!(today.peaks, one.peaks);
    let loaded = symtrack::config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap();
    assert_eq!(loaded.params.analysis.position_average_phases, 1);
}

/// The average converges as N_ξ grows, and smoothly: the error against N_ξ = 64 (largest
/// relative band-mean difference over rail, wheel, contact force and car body, 1–1500 Hz)
/// falls with every doubling of N_ξ until it reaches the engine's own round-off floor with
/// respect to the wheel position (measured 6e-7; "falls" is therefore asserted only above
/// 1e-6), and is below 1e-4 from N_ξ = 4 and 1e-5 from N_ξ = 8 on (measured 7.3e-5 and
/// 5.5e-6). The frozen-phase PSD is a smooth periodic function of the phase, so the equally
/// spaced average is the trapezoid rule of a periodic integrand, which converges faster
/// than any power of 1/N_ξ (measured: 5.7e-2, 2.7e-3, 7.3e-5, 5.5e-6, 6.3e-7, 6.0e-7 for
/// N_ξ = 1…32). Evidence: convergence of the quadrature, a property of the integrand the
/// averaging does not share code with. Also the average is not trivially the one-phase
/// value (the support modulation is present at the paper spacing: > 1 %).
#[test]
fn average_converges_smoothly_in_the_phase_count() {
    let inp = paper();
    let reference = averaged(&inp, 64);
    let mut errors = Vec::new();
    for n in [1, 2, 4, 8, 16, 32] {
        let e = band_difference(&averaged(&inp, n), &reference);
        println!("N_xi = {n:2}: largest band difference vs N_xi = 64: {e:.3e}");
        errors.push((n, e));
    }
    assert!(errors[0].1 > 1e-2, "{errors:?}");
    for w in errors.windows(2) {
        assert!(w[1].1 < w[0].1 || w[1].1 < 1e-6, "{errors:?}");
    }
    for &(n, e) in &errors {
        if n >= 4 {
            assert!(e < 1e-4, "{errors:?}");
        }
        if n >= 8 {
            assert!(e < 1e-5, "{errors:?}");
        }
    }
}

/// Winkler limit: with the supports 8× closer (0.0536 m) and each carrying 1/8 of the pad
/// (same stiffness and damping per metre of rail), the rail is effectively continuously
/// supported below 1.5 kHz (pinned–pinned at 181 kHz), so where the wheels stand within
/// the span no longer matters and the 16-phase average equals the single-phase result.
/// Tolerance 1e-3: the residual support modulation at l/8 (measured 2.8e-4, in the top
/// bands) against 6.0e-2 at the paper spacing, where the same comparison must differ by more
/// than 1 % (asserted, so the test can tell a position-dependent track from a
/// position-independent one). Evidence: a limit case of the physics.
#[test]
fn winkler_limit_average_equals_single_phase() {
    let inp = paper();
    let paper_diff = band_difference(&averaged(&inp, 16), &averaged(&inp, 1));
    let mut w = inp.clone();
    let scale = 8.0;
    w.track.spacing_m /= scale;
    w.track.pad.k0_n_per_m /= scale;
    if let symtrack::model::pad::PadDamping::ViscousHysteretic {
        viscous_n_s_per_m,
        loss_factor,
    } = w.track.pad.damping
    {
        w.track.pad.damping = symtrack::model::pad::PadDamping::ViscousHysteretic {
            viscous_n_s_per_m: viscous_n_s_per_m / scale,
            loss_factor,
        };
    } else {
        panic!("paper pad is viscous-hysteretic");
    }
    w.contact_phase_m /= scale;
    let winkler_diff = band_difference(&averaged(&w, 16), &averaged(&w, 1));
    println!(
        "16-phase vs 1-phase, largest band difference: paper spacing {paper_diff:.3e}, l/8 {winkler_diff:.3e}"
    );
    assert!(paper_diff > 1e-2, "{paper_diff}");
    assert!(winkler_diff < 1e-3, "{winkler_diff}");
}
