//! Natural frequencies (engine issue, test 3): closed forms and the paper's Table 2 numbers.
mod common;

use common::*;
use nalgebra::DMatrix;
use symtrack::model::modes::{
    Boundary, FiniteRail, ModeSettings, natural_frequencies, uniform_fixed_point_hz,
};

#[test]
fn uniform_mode_closed_form_and_fixed_point() {
    // f_c = √(K/(m l))/2π for K0 = 16 MN/m, m = 60.64 kg/m, l = 0.4284 m is 124.9 Hz.
    let t = paper_track(PAPER_SPACING_M, false);
    let fc = t.uniform_mode_hz(1.6e7);
    assert!(
        (fc - (1.6e7_f64 / (60.64 * 0.4284)).sqrt() / (2.0 * std::f64::consts::PI)).abs() < 1e-12
    );
    assert!((fc - 124.9).abs() < 0.05, "{fc}");
    // The acceptance: f_const = 124.9 Hz, f0 = 4 Hz, k = 0.131 ⇒ 159 ± 1 Hz
    // (docs/model.md, "The uniform mode in closed form" hand arithmetic gives 158.97 Hz).
    let fstar = uniform_fixed_point_hz(124.9, 4.0, 0.131);
    assert!((fstar - 159.0).abs() < 1.0, "{fstar}");
    assert!((fstar - 158.97).abs() < 0.01, "{fstar}");
    // Adding 15 kg/m to 60.64 kg/m lowers it by 10–12 % (closed form: ×0.88846).
    let fg = uniform_fixed_point_hz(
        t.uniform_mode_hz(1.6e7) * (60.64_f64 / 75.64).sqrt(),
        4.0,
        0.131,
    );
    let drop = 1.0 - fg / fstar;
    assert!((0.10..=0.12).contains(&drop), "{drop}");
}

#[test]
fn finite_rail_fixed_point_reproduces_table_2() {
    let s = ModeSettings::default();
    let normal = natural_frequencies(&paper_track(PAPER_SPACING_M, false), &s).unwrap();
    let gen_ = natural_frequencies(&paper_track(PAPER_SPACING_M, true), &s).unwrap();
    // FE first mode is ≈0.1 % below the Rayleigh value (rail bends between supports);
    // acceptance 0.2 %, twice that expected gap.
    assert!((normal.constant_hz[0] / normal.uniform_mode_hz - 1.0).abs() < 2e-3);
    assert!(normal.constant_hz[0] < normal.uniform_mode_hz);
    // Paper Table 2: 158.7 Hz with K(f); prototype FE 158.66 (±0.1 Hz: the iteration's own
    // tolerance is 0.1 Hz).
    assert!(
        (normal.frequency_dependent_hz[0] - 158.66).abs() < 0.1,
        "{:?}",
        normal.frequency_dependent_hz
    );
    assert!((normal.frequency_dependent_hz[0] - 158.7).abs() < 1.0);
    // With the generator: prototype 141.0–141.3 Hz (paper 142.1 Hz).
    let g1 = gen_.frequency_dependent_hz[0];
    assert!((141.0 - 0.1..=141.3 + 0.1).contains(&g1), "{g1}");
    // 4–5 iterations reach 0.1 Hz (contraction factor ≲ k/2).
    assert!(
        normal.iterations.iter().all(|&n| (2..=6).contains(&n)),
        "{:?}",
        normal.iterations
    );
    // Fig. 7b: the generator-induced difference grows with mode order (17.7 → 54.4 Hz).
    let diff: Vec<f64> = (0..20)
        .map(|i| normal.frequency_dependent_hz[i] - gen_.frequency_dependent_hz[i])
        .collect();
    assert!(
        (diff[0] - 17.7).abs() < 0.3 && (diff[19] - 54.4).abs() < 1.0,
        "{diff:?}"
    );
    // It grows: never falls from one mode to the next by more than the two frequencies'
    // combined fixed-point tolerance (2 × 0.1 Hz; the computed sequence is monotone), and
    // triples over the 20 modes (17.7 → 54.4 Hz).
    for (i, w) in diff.windows(2).enumerate() {
        assert!(
            w[1] >= w[0] - 0.2,
            "difference falls from mode {} to {}: {diff:?}",
            i + 1,
            i + 2
        );
    }
    assert!(diff[19] > 3.0 * diff[0], "{diff:?}");
    // Prototype regression values for modes 10, 15, 20 (0.5 % — their rounding plus the
    // 0.1 Hz iteration tolerance).
    for (i, f) in [(9, 205.3), (14, 362.5), (19, 628.9)] {
        assert!(
            (normal.frequency_dependent_hz[i] / f - 1.0).abs() < 5e-3,
            "mode {} {}",
            i + 1,
            normal.frequency_dependent_hz[i]
        );
    }
}

/// Sturm-count bisection against a dense symmetric-definite eigen-decomposition of the
/// same matrices (an independent algorithm): first 20 modes, both boundary conditions.
#[test]
fn sturm_bisection_matches_dense_eigensolver() {
    let track = paper_track(0.6, false);
    for boundary in [Boundary::FreeOverhang, Boundary::SupportedEnds] {
        let s = ModeSettings {
            spans: 12,
            boundary,
            ..ModeSettings::default()
        };
        let rail = FiniteRail::new(&track, &s);
        let n = rail.dof_count();
        let kk = 2.3e7;
        // Recover the dense K + K_sup and M from the count function's inputs by probing is
        // impractical, so assemble them independently here from the element formulas.
        let (k, m) = dense_rail(&track, &s, kk);
        assert_eq!(k.nrows(), n);
        let chol = m.clone().cholesky().unwrap();
        let linv = chol.l().try_inverse().unwrap();
        let a = &linv * k * linv.transpose();
        let mut ev: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
        ev.sort_by(f64::total_cmp);
        for i in 0..20 {
            let dense = ev[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI);
            let bis = rail.frequency_hz(kk, i);
            // Dense eigen-solver accuracy ~1e-12·‖A‖ in λ; 1e-7 relative in f is ample.
            assert!(
                (bis / dense - 1.0).abs() < 1e-7,
                "{boundary:?} mode {i}: {bis} vs {dense}"
            );
        }
    }
}

/// Dense stiffness (with supports K) and mass of the finite rail, from the textbook
/// Hermite matrices in unscaled DOFs [z, θ] (the solver uses scaled θ̂; eigenvalues are
/// invariant under that congruence).
fn dense_rail(
    track: &symtrack::model::track::Track,
    s: &ModeSettings,
    k_sup: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let l = track.spacing_m;
    let ne = s.elements_per_span;
    let le = l / ne as f64;
    let nel = s.spans * ne;
    let n = 2 * (nel + 1);
    let ei = track.bending_stiffness();
    let m = track.mass_per_length();
    let ke = DMatrix::from_row_slice(
        4,
        4,
        &[
            12.0,
            6.0 * le,
            -12.0,
            6.0 * le,
            6.0 * le,
            4.0 * le * le,
            -6.0 * le,
            2.0 * le * le,
            -12.0,
            -6.0 * le,
            12.0,
            -6.0 * le,
            6.0 * le,
            2.0 * le * le,
            -6.0 * le,
            4.0 * le * le,
        ],
    ) * (ei / le.powi(3));
    let me = DMatrix::from_row_slice(
        4,
        4,
        &[
            156.0,
            22.0 * le,
            54.0,
            -13.0 * le,
            22.0 * le,
            4.0 * le * le,
            13.0 * le,
            -3.0 * le * le,
            54.0,
            13.0 * le,
            156.0,
            -22.0 * le,
            -13.0 * le,
            -3.0 * le * le,
            -22.0 * le,
            4.0 * le * le,
        ],
    ) * (m * le / 420.0);
    let mut kg = DMatrix::zeros(n, n);
    let mut mg = DMatrix::zeros(n, n);
    for e in 0..nel {
        for r in 0..4 {
            for c in 0..4 {
                kg[(2 * e + r, 2 * e + c)] += ke[(r, c)];
                mg[(2 * e + r, 2 * e + c)] += me[(r, c)];
            }
        }
    }
    let support_x: Vec<f64> = match s.boundary {
        Boundary::FreeOverhang => (0..s.spans).map(|i| (i as f64 + 0.5) * l).collect(),
        Boundary::SupportedEnds => (0..=s.spans).map(|i| i as f64 * l).collect(),
    };
    for x in support_x {
        let node = (x / le).round() as usize;
        kg[(2 * node, 2 * node)] += k_sup;
    }
    // Scale rotations by 1/le so the dense solver works on O(1)-balanced matrices
    // (a congruence: eigenvalues unchanged).
    let t = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(n, |i, _| {
        if i % 2 == 1 { 1.0 / le } else { 1.0 }
    }));
    (&t * kg * &t, &t * mg * &t)
}
