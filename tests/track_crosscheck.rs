//! Independent references for the infinite-track receptance:
//! (1) a long finite-element rail solved directly (banded LU, no periodicity, no
//!     condensation) — with the same mesh for element spans, refined towards the exact
//!     beam for exact spans;
//! (2) the Winkler-beam closed form as the support spacing shrinks;
//! (3) the element-span infinite track as its mesh is refined (the exact span is its
//!     limit).
//! All comparisons are of complex values, |H − H_ref| / |H_ref|.

mod common;

use num_complex::Complex64 as C64;
use symtrack::model::fem::FiniteTrack;
use symtrack::model::pad::{Pad, PadDamping};
use symtrack::model::symplectic::InfiniteTrack;
use symtrack::model::track::{Rail, SpanModel, Track};

fn rail(eta: f64) -> Rail {
    Rail {
        youngs_modulus_pa: 2.059e11,
        second_moment_m4: 3.217e-5,
        mass_per_length_kg_per_m: 60.64,
        loss_factor: eta,
    }
}

/// The paper track with rail damping η_r = 0.01 (see the first test for why).
fn paper_track(l: f64, span_model: SpanModel, elements_per_span: usize) -> Track {
    let mut t = common::paper_track(l, false);
    t.rail.loss_factor = 0.01;
    t.span_model = span_model;
    t.elements_per_span = elements_per_span;
    t
}

fn log_grid(f0: f64, f1: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| f0 * (f1 / f0).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// "1.2e-4, 3.4e-6, …" for the logs.
fn sci(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.2e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Complex relative difference |a − b| / |b|.
fn rel(a: C64, b: C64) -> f64 {
    (a - b).norm() / b.norm()
}

/// Wheel 1 at mid-span, wheel 2 one wheelbase (2.2 m, > 3 spans) behind, a sensor.
fn points(l: f64) -> [f64; 3] {
    [l / 2.0, l / 2.0 - 2.2, 0.1 * l]
}

/// Worst complex error of `inf` against the finite rail `fem` over `freqs`, load at
/// point 0, response at every point.
fn worst_error(inf: &InfiniteTrack, fem: &FiniteTrack, freqs: &[f64]) -> f64 {
    let mut worst = 0.0_f64;
    for &f in freqs {
        let h = inf.receptance(f, &[0]).unwrap();
        let g = fem.receptance(f, &[0]).unwrap();
        for p in 0..inf.point_count() {
            worst = worst.max(rel(h[(p, 0)], g[(p, 0)]));
        }
    }
    worst
}

/// Test 1 of the engine issue, element spans. Both solvers discretise the same rail with
/// the same mesh, so they must agree to within the finite rail's end reflections. Rail
/// damping η_r = 0.01 is the requirement for finite models (without it, waves near the
/// pinned–pinned frequency travel hundreds of spans and no finite rail converges).
#[test]
fn element_spans_match_long_finite_element_rail() {
    let freqs = log_grid(1.0, 2000.0, 80);
    for l in [0.4284, 0.6] {
        let track = paper_track(l, SpanModel::Elements, 7);
        let pts = points(l);
        let inf = InfiniteTrack::new(&track, &pts);
        let fem_short = FiniteTrack::new(&track, &pts, 200).unwrap();
        let fem_long = FiniteTrack::new(&track, &pts, 400).unwrap();
        let worst = worst_error(&inf, &fem_long, &freqs);
        let mut worst_length_change = 0.0_f64;
        for &f in &freqs {
            let h_short = fem_short.receptance(f, &[0]).unwrap();
            let h_long = fem_long.receptance(f, &[0]).unwrap();
            for p in 0..3 {
                worst_length_change = worst_length_change.max(rel(h_short[(p, 0)], h_long[(p, 0)]));
            }
        }
        eprintln!(
            "l = {l} m: max |ΔH|/|H| vs 400-span FE {worst:.2e}, 200→400 spans change {worst_length_change:.2e}"
        );
        // Length convergence of the reference itself: doubling it from 200 to 400 spans
        // changes nothing above 1e-3 (reflections decay as |μ_max|^N).
        assert!(
            worst_length_change < 1e-3,
            "l = {l}: FE length change {worst_length_change:e}"
        );
        // The acceptance: ≤ 1 % (complex), driving point and transfer.
        assert!(worst < 1e-2, "l = {l}: symplectic vs FE {worst:e}");
        // In fact both solve the same discrete problem, so the agreement is far tighter
        // than 1 %: what is left is the 400-span rail's end reflection and round-off
        // (measured 1.2e-9 at l = 0.4284 m, 4.4e-10 at 0.6 m, complex); 1e-6 leaves room for
        // platform round-off only.
        assert!(worst < 1e-6, "l = {l}: symplectic vs FE {worst:e}");
    }
}

/// Exact spans against the finite-element rail as its mesh is refined: the FE rail
/// converges to the continuous Euler–Bernoulli beam as O(n_e⁻⁴) (Hermite cubics), so its
/// error against the exact-span track must fall 16× per doubling of n_e while the
/// discretisation dominates (the 400-span rail's own length error is < 1e-6, see the
/// previous test). Measured: l = 0.4284 m 8.5e-5, 5.7e-6, 3.6e-7 and l = 0.6 m 3.1e-4,
/// 2.1e-5, 1.3e-6 for n_e = 7, 14, 28 — ratios 14.8–15.9. Asserted: each ratio in
/// [12, 20] (16 ± the next-order term), so no other error of the exact-span solver shows
/// above the mesh error of a 28-element FE rail.
#[test]
fn exact_spans_match_refined_finite_element_rail() {
    let freqs = log_grid(1.0, 2000.0, 40);
    for l in [0.4284, 0.6] {
        let pts = points(l);
        let inf = InfiniteTrack::new(&paper_track(l, SpanModel::Exact, 7), &pts);
        let mut errors = Vec::new();
        for ne in [7, 14, 28] {
            let fem = FiniteTrack::new(&paper_track(l, SpanModel::Exact, ne), &pts, 400).unwrap();
            errors.push(worst_error(&inf, &fem, &freqs));
        }
        eprintln!(
            "l = {l} m: exact spans vs 400-span FE, n_e = 7, 14, 28: {}",
            sci(&errors)
        );
        for w in errors.windows(2) {
            let ratio = w[0] / w[1];
            assert!((12.0..=20.0).contains(&ratio), "l = {l}: {errors:?}");
        }
    }
}

/// The element-span infinite track converges to the exact-span track as its mesh is
/// refined (both infinite, so no reflection error: what is left is discretisation and
/// round-off). Measured: l = 0.4284 m 6.3e-4, 4.0e-5, 2.5e-6 for n_e = 7, 14, 28 (ratio
/// 15.8); beyond, the element chain's own round-off (it grows ~n_e⁴·ε: short stiff
/// elements cancel when condensed) takes over — 1.8e-5 at n_e = 56. Asserted: ratios in
/// [12, 20] for n_e = 7 → 14 → 28, and the paper's 7 elements within 1e-3 of the exact
/// spans (the size of the change the paper-preset outputs see between the two models).
#[test]
fn element_spans_converge_to_exact_spans() {
    let freqs = log_grid(0.5, 2000.0, 60);
    for l in [0.4284, 0.6] {
        let pts = [
            l / 2.0,
            l / 2.0 - 2.2,
            l / 2.0 - 12.6,
            l / 2.0 - 14.8,
            0.1 * l,
        ];
        let exact = InfiniteTrack::new(&paper_track(l, SpanModel::Exact, 7), &pts);
        let mut errors = Vec::new();
        for ne in [7, 14, 28] {
            let el = InfiniteTrack::new(&paper_track(l, SpanModel::Elements, ne), &pts);
            let mut worst = 0.0_f64;
            for &f in &freqs {
                let a = el.receptance(f, &[0, 1, 2, 3]).unwrap();
                let b = exact.receptance(f, &[0, 1, 2, 3]).unwrap();
                for (x, y) in a.iter().zip(b.iter()) {
                    worst = worst.max(rel(*x, *y));
                }
            }
            errors.push(worst);
        }
        eprintln!(
            "l = {l} m: element vs exact spans, n_e = 7, 14, 28: {}",
            sci(&errors)
        );
        for w in errors.windows(2) {
            let ratio = w[0] / w[1];
            assert!((12.0..=20.0).contains(&ratio), "l = {l}: {errors:?}");
        }
        if l < 0.5 {
            assert!(errors[0] < 1e-3, "l = {l}: {errors:?}");
        }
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
/// continuous Winkler beam as l → 0 at fixed foundation modulus, for both span models.
#[test]
fn discrete_supports_converge_to_winkler_beam() {
    let ei = 2.059e11 * 3.217e-5;
    let m = 60.64;
    let (kf, cf) = (16e6 / 0.6, 5e4 / 0.6);
    let freqs = [20.0, 60.0, 150.0, 300.0, 500.0, 1000.0];
    for span_model in [SpanModel::Elements, SpanModel::Exact] {
        let mut previous = f64::INFINITY;
        for l in [0.6, 0.3, 0.1, 0.05] {
            let track = Track {
                rail: rail(0.0),
                generator: None,
                spacing_m: l,
                // Keep elements ≈ 7.5 cm long so the mesh is not what converges.
                elements_per_span: ((l / 0.075).round() as usize).max(2),
                span_model,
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
                    worst = worst.max(rel(h[(p, 0)], winkler(x, f, ei, m, kf, cf)));
                }
            }
            eprintln!("{span_model:?}, l = {l} m: max relative error vs Winkler {worst:.2e}");
            // The error falls roughly as l⁴; it must fall at every refinement.
            assert!(
                worst < previous,
                "{span_model:?}: no convergence at l = {l}: {worst:e} ≥ {previous:e}"
            );
            previous = worst;
            if l <= 0.1 {
                // Acceptance (issue: ≤ 2 %); the prototype reached ≤ 1.1e-5 at l = 0.1 m.
                assert!(worst < 0.02, "{span_model:?}, l = {l}: {worst:e}");
            }
        }
        assert!(previous < 1e-4, "{span_model:?}: final error {previous:e}");
    }
}
