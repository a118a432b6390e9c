//! Independent references for the infinite-track receptance:
//! (1) a long finite-element rail solved directly (physics.md §5.2),
//! (2) the Winkler-beam closed form as the support spacing shrinks (§5.1).

mod common;

use num_complex::Complex64 as C64;
use symtrack::model::fem::FiniteTrack;
use symtrack::model::pad::{Pad, PadDamping};
use symtrack::model::symplectic::InfiniteTrack;
use symtrack::model::track::{Rail, Track};

fn rail(eta: f64) -> Rail {
    Rail {
        youngs_modulus_pa: 2.059e11,
        second_moment_m4: 3.217e-5,
        mass_per_length_kg_per_m: 60.64,
        loss_factor: eta,
    }
}

/// The paper track with rail damping η_r = 0.01 (see the first test for why).
fn paper_track(l: f64) -> Track {
    let mut t = common::paper_track(l, false);
    t.rail.loss_factor = 0.01;
    t
}

fn log_grid(f0: f64, f1: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| f0 * (f1 / f0).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// Relative error of the complex receptance (magnitude and phase together).
fn rel(a: C64, b: C64) -> f64 {
    (a - b).norm() / b.norm()
}

/// Test 1 of the engine issue. Both solvers discretise the same rail with the same mesh,
/// so they must agree to within the finite rail's end reflections. Rail damping
/// η_r = 0.01 is the physics.md §5.2 requirement for finite models (without it, waves near
/// the pinned–pinned frequency travel hundreds of spans and no finite rail converges).
#[test]
fn symplectic_matches_long_finite_element_rail() {
    for l in [0.4284, 0.6] {
        let track = paper_track(l);
        // Wheel 1 at mid-span, wheel 2 one wheelbase (2.2 m, > 3 spans) behind, a sensor.
        let points = [l / 2.0, l / 2.0 - 2.2, 0.1 * l];
        let inf = InfiniteTrack::new(&track, &points);
        let fem_short = FiniteTrack::new(&track, &points, 200).unwrap();
        let fem_long = FiniteTrack::new(&track, &points, 400).unwrap();
        let mut worst = 0.0_f64;
        let mut worst_length_change = 0.0_f64;
        for f in log_grid(1.0, 2000.0, 80) {
            let hs = inf.receptance(f, &[0]).unwrap();
            let h_short = fem_short.receptance(f, &[0]).unwrap();
            let h_long = fem_long.receptance(f, &[0]).unwrap();
            for p in 0..3 {
                worst = worst.max(rel(hs[(p, 0)], h_long[(p, 0)]));
                worst_length_change = worst_length_change.max(rel(h_short[(p, 0)], h_long[(p, 0)]));
            }
        }
        eprintln!(
            "l = {l} m: max |H| error vs 400-span FE {worst:.2e}, 200→400 spans change {worst_length_change:.2e}"
        );
        // Length convergence of the reference itself: doubling it from 200 to 400 spans
        // changes nothing above 1e-3 (reflections decay as |μ_max|^N).
        assert!(
            worst_length_change < 1e-3,
            "l = {l}: FE length change {worst_length_change:e}"
        );
        // The acceptance: ≤ 1 % magnitude error, driving point and transfer.
        assert!(worst < 1e-2, "l = {l}: symplectic vs FE {worst:e}");
        // In fact both solve the same discrete problem, so the agreement is far tighter
        // than 1 %: what is left is the 400-span rail's end reflection and round-off
        // (measured 7e-10); 1e-6 leaves room for platform round-off only.
        assert!(worst < 1e-6, "l = {l}: symplectic vs FE {worst:e}");
    }
}

/// Winkler closed form H_W(x) = e^{−β|x|}(cos β|x| + sin β|x|)/(8EIβ³),
/// β = ((k_f + iωc_f − ω²m)/(4EI))^{1/4} (principal root).
fn winkler(x: f64, f: f64, ei: f64, m: f64, kf: f64, cf: f64) -> C64 {
    let w = 2.0 * std::f64::consts::PI * f;
    let s = C64::new(kf - w * w * m, w * cf);
    let beta = (s / (4.0 * ei)).powf(0.25);
    let bx = beta * x.abs();
    (-bx).exp() * (bx.cos() + bx.sin()) / (8.0 * ei * beta.powi(3))
}

/// Test 2 of the engine issue: discrete supports k*_s = (k_f + iωc_f)·l converge to the
/// continuous Winkler beam as l → 0 at fixed foundation modulus.
#[test]
fn discrete_supports_converge_to_winkler_beam() {
    let ei = 2.059e11 * 3.217e-5;
    let m = 60.64;
    let (kf, cf) = (16e6 / 0.6, 5e4 / 0.6);
    let freqs = [20.0, 60.0, 150.0, 300.0, 500.0, 1000.0];
    let mut previous = f64::INFINITY;
    for l in [0.6, 0.3, 0.1, 0.05] {
        let track = Track {
            rail: rail(0.0),
            generator: None,
            spacing_m: l,
            // Keep elements ≈ 7.5 cm long so the mesh is not what converges.
            elements_per_span: ((l / 0.075).round() as usize).max(2),
            pad: Pad::constant(
                kf * l,
                PadDamping::ViscousHysteretic {
                    viscous_n_s_per_m: cf * l,
                    loss_factor: 0.0,
                },
            ),
            sleeper: None,
        };
        // Load and response at a support, and a transfer point 0.6 m away.
        let inf = InfiniteTrack::new(&track, &[0.0, 0.6]);
        let mut worst = 0.0_f64;
        for f in freqs {
            let h = inf.receptance(f, &[0]).unwrap();
            for (p, x) in [(0usize, 0.0), (1, 0.6)] {
                let hw = winkler(x, f, ei, m, kf, cf);
                worst = worst.max((h[(p, 0)] - hw).norm() / hw.norm());
            }
        }
        eprintln!("l = {l} m: max relative error vs Winkler {worst:.2e}");
        // physics.md §5.1: error falls roughly as l⁴; it must fall at every refinement.
        assert!(
            worst < previous,
            "no convergence at l = {l}: {worst:e} ≥ {previous:e}"
        );
        previous = worst;
        if l <= 0.1 {
            // Acceptance (issue: ≤ 2 %); the prototype reached ≤ 1.1e-5 at l = 0.1 m.
            assert!(worst < 0.02, "l = {l}: {worst:e}");
        }
    }
    assert!(previous < 1e-4, "final error {previous:e}");
}
