//! Time-domain simulator, frozen wheel: the whole simulator (train, contact solve, moving
//! load vectors, rail, fitted pads, decimation) with the train at rest (v = 0) on a smooth
//! rail and a harmonic force on wheel 1. In steady state the rail displacement under each
//! wheel must equal Σ_k H(x_j, x_k; f̃)·P_k, H the frequency-domain receptance of the
//! infinite periodic track (`model::symplectic::InfiniteTrack`, identical fitted pad and
//! mesh) at the warped frequency f̃ = tan(πfΔt)/(πΔt) of the trapezoidal step, P_k the
//! simulated contact-force phasors.
//!
//! Evidence: independent (finite rail integrated step by step through the simulator's
//! wheel interface vs the infinite periodic chain solved per frequency; shared: element
//! matrices and the pad impedance).
mod common;

use common::*;
use num_complex::Complex64 as C64;
use std::f64::consts::PI;
use symtrack::model::symplectic::InfiniteTrack;
use symtrack::simulation::time_domain::*;

/// Least-squares phasor (e^{+iωt}) with constant and trend terms.
fn phasor(t: &[f64], x: &[f64], omega: f64) -> C64 {
    let mut ata = nalgebra::Matrix4::<f64>::zeros();
    let mut atb = nalgebra::Vector4::<f64>::zeros();
    for (ti, xi) in t.iter().zip(x) {
        let r = nalgebra::Vector4::new((omega * ti).cos(), (omega * ti).sin(), 1.0, ti - t[0]);
        ata += r * r.transpose();
        atb += r * *xi;
    }
    let c = ata.lu().solve(&atb).unwrap();
    C64::new(c[0], -c[1])
}

/// Paper track (fitted pad), the metro car at rest with wheel 1 at mid-span, linearised
/// contact, 1 kN on wheel 1 at 20, 100 and 300 Hz; steady state from 1.0 to 1.5 s at the
/// 5120 Hz output (Δt = 48.8 µs). Tolerance 2e-4 relative on wheel 1's rail displacement:
/// the decimation filter acts identically on u and P and cancels; end reflections and the
/// slowest pad arm's transient are ≤ 1e-5 (the rail-alone check in
/// tests/time_domain_receptance.rs); what may remain is leakage of the car's
/// low-frequency start transient (body modes near 1 Hz, excited when the force starts)
/// into the 0.5 s phasor fit, which the constant and trend terms absorb only in part.
/// Measured 4.6e-7 (20 Hz), 6.5e-6 (100 Hz), 2.6e-5 (300 Hz, the weakest response).
#[test]
fn frozen_wheel_harmonic_load_matches_the_receptance() {
    let t = paper_track(PAPER_SPACING_M, false);
    let train = Train::uniform(metro_vehicle(), 1, 19.0, Some(70e3));
    let mut worst = 0.0f64;
    for f in [20.0, 100.0, 300.0] {
        let mut cfg = TimeDomainConfig::new(
            0.0,
            HertzSpec::Linearised {
                stiffness_n_per_m: HERTZ_N_PER_M,
                at_load_n: 70e3,
            },
        );
        cfg.contact_law = ContactLaw::Linearised;
        cfg.lead_wheel_start_m = 0.5 * PAPER_SPACING_M;
        cfg.duration_s = 1.5;
        cfg.wheel_force = Some(WheelForce {
            wheel: 0,
            amplitude_n: 1e3,
            freq_hz: f,
        });
        let r = simulate(&t, &train, &cfg).unwrap();
        let omega = 2.0 * PI * f;
        let first = (1.0 * r.sample_rate_hz) as usize;
        let times: Vec<f64> = (first..r.samples()).map(|m| r.time_s(m)).collect();
        let ph = |x: &[f64]| phasor(&times, &x[first..], omega);
        let p: Vec<C64> = r.wheels.iter().map(|w| ph(&w.contact_force_n)).collect();
        let u: Vec<C64> = r
            .wheels
            .iter()
            .map(|w| ph(&w.rail_displacement_m))
            .collect();
        let xs: Vec<f64> = (0..4).map(|j| r.wheel_position_m(j, 0.0)).collect();
        let mut fd = r.track.clone();
        fd.elements_per_span = r.rail.elements_per_span;
        let fw = (PI * f * r.dt_s).tan() / (PI * r.dt_s);
        let h = InfiniteTrack::new(&fd, &xs)
            .receptance(fw, &[0, 1, 2, 3])
            .unwrap();
        let want: C64 = (0..4).map(|k| h[(0, k)] * p[k]).sum();
        let err = (u[0] - want).norm() / want.norm();
        println!(
            "{f} Hz: |u1| = {:.4e} m, |P1| = {:.2} N, relative error {err:.2e}",
            u[0].norm(),
            p[0].norm()
        );
        // The force did load the rail: a contact-force response of the order of the load.
        assert!(p[0].norm() > 10.0, "{f} Hz: |P1| = {}", p[0].norm());
        worst = worst.max(err);
    }
    assert!(worst < 2e-4, "worst {worst:.2e}");
}
