//! Time-domain simulator, rail part: the finite FE rail with Maxwell pads, sleepers and
//! absorbing end zones, integrated by Newmark's average-acceleration rule, against the
//! frequency-domain infinite periodic track (`model::symplectic::InfiniteTrack`) with the
//! identical fitted pad.
//!
//! Evidence: independent. The two sides share the element matrices and the pad impedance
//! only; one is a finite rail with absorbing end zones integrated step by step from rest,
//! the other an infinite periodic chain solved per frequency by the doubling method.
//!
//! Newmark's average-acceleration rule and the trapezoidal update of the pad arms are the
//! trapezoidal rule, whose steady state under a sampled harmonic force e^{iωnΔt} is
//! exactly the continuous system's response at the warped frequency
//! ω̃ = (2/Δt)·tan(ωΔt/2). Comparing at ω̃ isolates the rail model (truncation, end
//! reflections, transient) from the step error; the difference at ω itself is the step
//! error, reported alongside.
mod common;

use common::*;
use num_complex::Complex64 as C64;
use rustfft::FftPlanner;
use std::f64::consts::PI;
use symtrack::model::pad::{MaxwellSeries, Pad, PadDamping, SleeperLayer};
use symtrack::model::symplectic::InfiniteTrack;
use symtrack::model::track::{Generator, Track};
use symtrack::simulation::time_domain::config::default_zone_damping;
use symtrack::simulation::time_domain::integrator::RailIntegrator;
use symtrack::simulation::time_domain::rail::{RailLayout, RailModel};
use symtrack::simulation::time_domain::{PadFitConfig, fit_pad};

const ELEMENTS: usize = 4;
const FS: f64 = 20480.0;

/// `base` with its pad replaced by the 5-arm Maxwell fit of it, meshed like the
/// time-domain rail: the frequency-domain side of every comparison.
fn fitted(base: &Track) -> (Track, MaxwellSeries) {
    let fit = fit_pad(&base.pad, &PadFitConfig::default()).unwrap();
    let mut fd = base.clone();
    fd.pad = Pad::from_maxwell(fit.series);
    fd.elements_per_span = ELEMENTS;
    (fd, fit.series)
}

/// Finite rail of supports −`half_spans` … `half_spans` with `zone_m` graded end zones
/// of `zone_c` (N·s/m², None = default) and nodes at `points`.
fn rail(
    track: &Track,
    series: &MaxwellSeries,
    half_spans: i64,
    zone_m: f64,
    zone_c: Option<f64>,
    points: &[f64],
) -> RailModel {
    let layout = RailLayout {
        first_support: -half_spans,
        last_support: half_spans,
        elements_per_span: ELEMENTS,
        damping_zone_m: zone_m,
        zone_damping_n_s_per_m2: zone_c.unwrap_or(default_zone_damping(track.mass_per_length())),
        extra_nodes_m: points.to_vec(),
    };
    RailModel::new(track, series, &layout, 0.0).unwrap()
}

/// Steady-state phasor (e^{+iωt}) of samples `x` at times `t`: least squares on
/// [cos ωt, sin ωt, 1, t] (constant and trend absorb what is left of the slowest pad arm's
/// transient).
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

fn warped_hz(f: f64) -> f64 {
    let dt = 1.0 / FS;
    (2.0 / dt * (PI * f * dt).tan()) / (2.0 * PI)
}

/// Drives a unit harmonic force at `x_force` for 1 s plus ≥ 0.25 s of whole periods and
/// returns the steady-state phasors at `sensors`.
fn steady_state(model: &RailModel, x_force: f64, sensors: &[f64], f: f64) -> Vec<C64> {
    let dt = 1.0 / FS;
    let dofs: Vec<usize> = sensors
        .iter()
        .map(|x| model.node_z_dof(*x).unwrap())
        .collect();
    let mut integ = RailIntegrator::new(model.clone(), dt).unwrap();
    let b = integ.model().load_vector(x_force, false).unwrap();
    let omega = 2.0 * PI * f;
    let settle = 1.0;
    let steps = ((settle + (0.25 * f).ceil() / f) * FS).round() as usize;
    let mut t = Vec::new();
    let mut rec = vec![Vec::new(); sensors.len()];
    for n in 1..=steps {
        let tn = n as f64 * dt;
        integ.begin_step(&[(b.clone(), (omega * tn).cos())]);
        integ.finish_step(&[]).unwrap();
        if tn > settle {
            t.push(tn);
            for (k, d) in dofs.iter().enumerate() {
                rec[k].push(integ.displacement()[*d]);
            }
        }
    }
    rec.iter().map(|x| phasor(&t, x, omega)).collect()
}

/// Check 1: a harmonic point force at mid-span; steady-state displacement at the driving
/// point, at the neighbouring support and 1.5 m away, at 20, 100 and 500 Hz, for the paper
/// track and for a variant with generator and sleeper layer (sleeper DOFs in the time
/// domain, the series-condensed support of `SleeperLayer::in_series` in the frequency
/// domain).
///
/// Tolerance 3e-5 relative at the warped frequency. Sources: end reflections (the ±26 m
/// rail with 8 m zones and the paper's pad damping: ~1e-6, see the pulse test for a
/// lightly damped pad) and the transient of the slowest pad arm (relaxation at 0.1 Hz,
/// τ = 1.6 s, longer than the 1 s settling; the constant and trend terms of the phasor fit
/// absorb most of it), both largest at the weaker response 1.5 m away; round-off ~1e-10.
/// Measured: ≤ 2.3e-6 (paper track), ≤ 6.4e-6 (generator + sleeper, 1.5 m, 100 Hz). The unwarped difference is the
/// trapezoidal frequency warping, (ωΔt)²/12 = 2e-3 in frequency at 500 Hz: printed, and
/// bounded here only by 1 % (it is the step error, checked by halving elsewhere).
#[test]
fn harmonic_point_force_matches_the_infinite_track_receptance() {
    let l = PAPER_SPACING_M;
    let x_force = 0.5 * l;
    let sensors = [0.5 * l, 0.0, 0.5 * l + 1.5];
    let mut points = vec![x_force];
    points.extend_from_slice(&sensors);
    let mut gen_sleeper = paper_track(l, false);
    gen_sleeper.generator = Some(Generator {
        added_mass_kg_per_m: 15.0,
        added_second_moment_m4: 1.454e-6,
    });
    gen_sleeper.sleeper = Some(SleeperLayer {
        mass_kg: 120.0,
        foundation_stiffness_n_per_m: 6e7,
        foundation_damping_n_s_per_m: 4e4,
    });
    for (name, base) in [
        ("paper", paper_track(l, false)),
        ("generator+sleeper", gen_sleeper),
    ] {
        let (fd, series) = fitted(&base);
        let model = rail(&fd, &series, 60, 8.0, None, &points);
        let inf = InfiniteTrack::new(&fd, &points);
        for f in [20.0, 100.0, 500.0] {
            let got = steady_state(&model, x_force, &sensors, f);
            let h_warp = inf.receptance(warped_hz(f), &[0]).unwrap();
            let h_true = inf.receptance(f, &[0]).unwrap();
            for (k, x) in sensors.iter().enumerate() {
                let (w, u) = (h_warp[(k + 1, 0)], h_true[(k + 1, 0)]);
                let e_warp = (got[k] - w).norm() / w.norm();
                let e_true = (got[k] - u).norm() / u.norm();
                println!(
                    "{name:18} {f:5} Hz at {x:.4} m: |H| {:.5e} m/N, phase {:8.3}° (fd {:8.3}°); rel. error {e_warp:.1e} at f̃ = {:.3} Hz, {e_true:.1e} at f",
                    got[k].norm(),
                    got[k].arg().to_degrees(),
                    w.arg().to_degrees(),
                    warped_hz(f)
                );
                assert!(e_warp < 3e-5, "{name} {f} Hz sensor {x}: {e_warp:e}");
                assert!(e_true < 1e-2, "{name} {f} Hz sensor {x}: {e_true:e}");
            }
        }
    }
}

/// Check 4 (equilibrium sanity): the static deflection of the finite rail under one
/// 70 kN wheel load — at mid-span, over a support and at 0.3 l — equals the load times the
/// 0 Hz receptance of the infinite track, at the load and 0.9 m away. Both are exact for
/// the same discretised beam (Hermite elements are exact for static nodal loads), so the
/// tolerance is round-off: 1e-9 relative (measured ≤ 3e-11; the rail ends, 26 m away,
/// contribute e^{−26·1.1} ≈ 1e-12 of the deflection).
#[test]
fn static_deflection_under_a_wheel_matches_the_zero_hertz_receptance() {
    let l = PAPER_SPACING_M;
    let (fd, series) = fitted(&paper_track(l, false));
    for x_load in [0.5 * l, 0.0, 0.3 * l] {
        let sensors = [x_load, x_load + 0.9];
        let points = [x_load, sensors[0], sensors[1]];
        let model = rail(&fd, &series, 60, 8.0, None, &points);
        let integ = RailIntegrator::new(model, 1.0 / FS).unwrap();
        let b = integ.model().load_vector(x_load, false).unwrap();
        let u = integ.static_response(&[(b, 70e3)]).unwrap();
        let h = InfiniteTrack::new(&fd, &points)
            .receptance(0.0, &[0])
            .unwrap();
        for (k, x) in sensors.iter().enumerate() {
            let got = u[integ.model().node_z_dof(*x).unwrap()];
            let want = 70e3 * h[(k + 1, 0)].re;
            let e = (got / want - 1.0).abs();
            println!(
                "static, load at {x_load:.4} m, at {x:.4} m: {got:.6e} m vs {want:.6e} m ({e:.1e})"
            );
            assert!(e < 1e-9, "{e}");
        }
    }
}

/// The graded end zones absorb what reaches them. A 2 ms Hann force pulse (1 kN peak,
/// content up to ≈ 1 kHz) at mid-span of a lightly damped track (constant 16 MN/m pad with
/// only 2 kN·s/m, a 25th of the paper's), and the response over 0.4 s at the driving
/// point and 3 m away, against the infinite track's response to the same sampled pulse
/// (IDFT of H(f̃)·F over a 0.8 s period, in which the response decays). Relative rms
/// error: free ends (no zones) measured 2.7 % / 10.5 %; the default 8 m zones 0.036 % /
/// 0.13 %. Bounds: zones ≤ 0.1 % / 0.3 % (2.5× the measurement; what remains is the
/// reflection of the zone itself), and at least 10× better than free ends.
#[test]
fn end_zones_absorb_a_broadband_pulse() {
    let l = PAPER_SPACING_M;
    let mut light = paper_track(l, false);
    light.pad = Pad::constant(
        1.6e7,
        PadDamping::ViscousHysteretic {
            viscous_n_s_per_m: 2e3,
            loss_factor: 0.0,
        },
    );
    let (fd, series) = fitted(&light);
    // A constant viscous pad is itself a Maxwell series: the fit is exact.
    assert!(series.arms().is_empty());
    assert!((series.viscous_n_s_per_m() / 2e3 - 1.0).abs() < 1e-9);
    let x_force = 0.5 * l;
    let sensors = [0.5 * l, 0.5 * l + 3.0];
    let points = [x_force, sensors[0], sensors[1]];
    let dt = 1.0 / FS;
    let n = 1usize << 14;
    let width = (0.002 * FS) as usize;
    let force: Vec<f64> = (0..n)
        .map(|i| {
            if (1..=width).contains(&i) {
                1e3 * (0.5 - 0.5 * (2.0 * PI * (i - 1) as f64 / width as f64).cos())
            } else {
                0.0
            }
        })
        .collect();
    let mut planner = FftPlanner::new();
    let mut spec: Vec<C64> = force.iter().map(|v| C64::new(*v, 0.0)).collect();
    planner.plan_fft_forward(n).process(&mut spec);
    let inf = InfiniteTrack::new(&fd, &points);
    let mut reference = vec![vec![C64::new(0.0, 0.0); n]; sensors.len()];
    for k in 0..=n / 2 {
        let fw = warped_hz(k as f64 * FS / n as f64);
        // The pulse has no content above 4 kHz (its spectrum there is < 1e-6 of the peak).
        if fw > 4000.0 {
            continue;
        }
        let h = inf.receptance(fw.max(1e-6), &[0]).unwrap();
        for s in 0..sensors.len() {
            reference[s][k] = h[(s + 1, 0)] * spec[k];
            if k > 0 && k < n / 2 {
                reference[s][n - k] = reference[s][k].conj();
            }
        }
    }
    let ifft = planner.plan_fft_inverse(n);
    let reference: Vec<Vec<f64>> = reference
        .into_iter()
        .map(|mut v| {
            ifft.process(&mut v);
            v.iter().map(|c| c.re / n as f64).collect()
        })
        .collect();
    let error = |zone_m: f64| -> Vec<f64> {
        let model = rail(&fd, &series, 60, zone_m, None, &points);
        let dofs: Vec<usize> = sensors
            .iter()
            .map(|x| model.node_z_dof(*x).unwrap())
            .collect();
        let mut integ = RailIntegrator::new(model, dt).unwrap();
        let b = integ.model().load_vector(x_force, false).unwrap();
        let mut acc = vec![(0.0, 0.0); sensors.len()];
        for (i, f) in force.iter().enumerate().take((0.4 * FS) as usize).skip(1) {
            integ.begin_step(&[(b.clone(), *f)]);
            integ.finish_step(&[]).unwrap();
            for s in 0..sensors.len() {
                let d = integ.displacement()[dofs[s]] - reference[s][i];
                acc[s].0 += d * d;
                acc[s].1 += reference[s][i].powi(2);
            }
        }
        acc.iter().map(|(e, r)| (e / r).sqrt()).collect()
    };
    let free = error(0.0);
    let zoned = error(8.0);
    println!("relative rms error, free ends {free:?}, 8 m zones {zoned:?}");
    assert!(zoned[0] < 1e-3 && zoned[1] < 3e-3, "{zoned:?}");
    for s in 0..2 {
        assert!(free[s] > 10.0 * zoned[s], "{free:?} vs {zoned:?}");
    }
}
