//! Natural frequencies (engine issue, test 3): closed forms and the paper's Table 2 numbers.
mod common;

use common::*;
use nalgebra::DMatrix;
use symtrack::model::modes::{
    Boundary, FiniteRail, ModeSettings, natural_frequencies, natural_frequencies_with_stats,
    uniform_fixed_point_hz,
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

/// A track with a sleeper layer (sleeper mass and ballast per rail seat of a metro track),
/// undamped foundation.
fn sleeper_track(generator: bool) -> symtrack::model::track::Track {
    let mut t = paper_track(PAPER_SPACING_M, generator);
    t.sleeper = Some(symtrack::model::pad::SleeperLayer {
        mass_kg: 120.0,
        foundation_stiffness_n_per_m: 6e7,
        foundation_damping_n_s_per_m: 0.0,
    });
    t
}

/// Today's fixed point (K(f) re-substituted until the change is below the tolerance) with
/// every eigenvalue by plain Sturm bisection (`FiniteRail::frequency_hz`), written out here.
fn bisection_fixed_point(
    track: &symtrack::model::track::Track,
    s: &ModeSettings,
) -> (Vec<f64>, Vec<f64>, Vec<usize>) {
    let rail = FiniteRail::new(track, s);
    let (k0, k) = track.pad.effective_k0_and_exponent();
    let f0 = track.pad.f0_hz;
    let (mut fc, mut fd, mut its) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..s.count {
        let mut f = f0;
        let mut it = 0;
        loop {
            it += 1;
            let f_new = rail.frequency_hz(symtrack::model::pad::storage_law(k0, f0, k, f), i);
            if it == 1 {
                fc.push(f_new);
            }
            let change = (f_new - f).abs();
            f = f_new;
            if change < s.tolerance_hz {
                break;
            }
        }
        fd.push(f);
        its.push(it);
    }
    (fc, fd, its)
}

/// A test set (not a physical track) whose first 20 modes crowd together: very heavy
/// sleepers (2 t per rail seat) on stiff ballast (750 MN/m) under the soft paper pads, so
/// the sleepers barely couple through the rail: their bounce band runs (estimate) from ≈ 96.8 Hz
/// (wavenumber 0, rail and sleepers together, √(k_b/(M_s + m l))/2π) to ≈ 98.5 Hz (π/l,
/// rail still, √((k_b + K)/M_s)/2π) and holds 40 modes; the closest two of the first 20 are
/// 3.3e-6 apart (measured).
fn crowded_track() -> symtrack::model::track::Track {
    let mut t = paper_track(PAPER_SPACING_M, false);
    t.sleeper = Some(symtrack::model::pad::SleeperLayer {
        mass_kg: 2000.0,
        foundation_stiffness_n_per_m: 7.5e8,
        foundation_damping_n_s_per_m: 0.0,
    });
    t
}

/// The fast path (RQI from the previous pass's eigenvector with a Sturm certificate, else
/// isolating counts and regula falsi) against the plain bisection, on the paper set with
/// and without generator, with the sleeper layer (modes 1–3 within 0.03 Hz) and on the
/// crowded set: same iterations, every mode's frequencies within 1e-10 relative (both
/// bracket ω² to 1e-12 relative, so they differ by ≤ 1e-12 in ω²; 1e-10 leaves room for the
/// fixed-point re-substitution amplifying it by ≤ 1/(1 − k/2)). A skipped or duplicated
/// mode shifts every later index by one and fails here at the first such index (neighbours
/// are ≥ 1e-6 apart in every set, checked). It also checks that the RQI path is exercised
/// (some passes certified; the counts are printed).
#[test]
fn fast_fixed_point_equals_plain_bisection() {
    let s = ModeSettings::default();
    for (name, track) in [
        ("paper", paper_track(PAPER_SPACING_M, false)),
        ("generator", paper_track(PAPER_SPACING_M, true)),
        ("sleepers", sleeper_track(false)),
        ("sleepers+generator", sleeper_track(true)),
        ("crowded", crowded_track()),
    ] {
        let (fast, stats) = natural_frequencies_with_stats(&track, &s).unwrap();
        let (fc, fd, its) = bisection_fixed_point(&track, &s);
        let passes: usize = its.iter().sum();
        println!(
            "{name}: {stats:?}, {passes} passes, closest neighbours {:.2e} relative",
            fc.windows(2)
                .map(|w| w[1] / w[0] - 1.0)
                .fold(f64::INFINITY, f64::min)
        );
        assert_eq!(fast.iterations, its, "{name}");
        for w in fc.windows(2) {
            assert!(w[1] / w[0] - 1.0 > 1e-6, "{name}: {fc:?}");
        }
        for i in 0..s.count {
            for (a, b) in [
                (fast.constant_hz[i], fc[i]),
                (fast.frequency_dependent_hz[i], fd[i]),
            ] {
                assert!(
                    (a / b - 1.0).abs() < 1e-10,
                    "{name} mode {}: {a} vs {b}",
                    i + 1
                );
            }
        }
        assert_eq!(stats.certified_passes + stats.bracketed_passes, passes);
        assert!(stats.certified_passes > 0, "{name}: {stats:?}");
    }
    // The crowded set is what its name says: its 20 constant-stiffness modes span < 3 %
    // (the whole band is ≈ 1.7 % wide).
    let (fc, _, _) = bisection_fixed_point(&crowded_track(), &s);
    assert!(fc[s.count - 1] / fc[0] - 1.0 < 0.03, "{fc:?}");
}

/// Sleeper DOFs against a dense symmetric-definite eigen-decomposition of independently
/// assembled matrices (rail from the textbook Hermite matrices, the sleepers appended as
/// extra DOFs — a different numbering from the solver's banded one): first 30 modes with
/// constant pad stiffness, both boundary conditions; 1e-7 relative as for the rail alone.
#[test]
fn sleeper_dofs_match_dense_eigensolver() {
    let mut track = sleeper_track(false);
    track.spacing_m = 0.6;
    let sl = track.sleeper.unwrap();
    for boundary in [Boundary::FreeOverhang, Boundary::SupportedEnds] {
        let s = ModeSettings {
            spans: 12,
            boundary,
            ..ModeSettings::default()
        };
        let rail = FiniteRail::new(&track, &s);
        assert!(rail.has_sleepers());
        let kk = 2.3e7;
        let (kr, mr) = dense_rail(&track, &s, 0.0);
        let nr = kr.nrows();
        let le = track.spacing_m / s.elements_per_span as f64;
        let support_x: Vec<f64> = match boundary {
            Boundary::FreeOverhang => (0..s.spans)
                .map(|i| (i as f64 + 0.5) * track.spacing_m)
                .collect(),
            Boundary::SupportedEnds => (0..=s.spans).map(|i| i as f64 * track.spacing_m).collect(),
        };
        let n = nr + support_x.len();
        assert_eq!(rail.dof_count(), n);
        let mut k = DMatrix::zeros(n, n);
        let mut m = DMatrix::zeros(n, n);
        k.view_mut((0, 0), (nr, nr)).copy_from(&kr);
        m.view_mut((0, 0), (nr, nr)).copy_from(&mr);
        for (j, x) in support_x.iter().enumerate() {
            let z = 2 * (x / le).round() as usize;
            let sd = nr + j;
            k[(z, z)] += kk;
            k[(sd, sd)] += kk + sl.foundation_stiffness_n_per_m;
            k[(z, sd)] -= kk;
            k[(sd, z)] -= kk;
            m[(sd, sd)] += sl.mass_kg;
        }
        let chol = m.clone().cholesky().unwrap();
        let linv = chol.l().try_inverse().unwrap();
        let a = &linv * k * linv.transpose();
        let mut ev: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
        ev.sort_by(f64::total_cmp);
        for i in 0..30 {
            let dense = ev[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI);
            let bis = rail.frequency_hz(kk, i);
            assert!(
                (bis / dense - 1.0).abs() < 1e-7,
                "{boundary:?} mode {i}: {bis} vs {dense}"
            );
        }
    }
}

/// Local maxima of |H(0, 0)| (rail over a support) of the infinite track between `lo_hz`
/// and `hi_hz`: a 0.05 Hz scan, each maximum refined by golden section to 1e-6 Hz.
fn receptance_peaks(track: &symtrack::model::track::Track, lo_hz: f64, hi_hz: f64) -> Vec<f64> {
    let inf = symtrack::model::symplectic::InfiniteTrack::new(track, &[0.0]);
    let h = |f: f64| inf.receptance(f, &[0]).unwrap()[(0, 0)].norm();
    let step = 0.05;
    let n = ((hi_hz - lo_hz) / step) as usize;
    let v: Vec<f64> = (0..=n).map(|i| h(lo_hz + i as f64 * step)).collect();
    let mut peaks = Vec::new();
    for i in 1..n {
        if v[i] > v[i - 1] && v[i] >= v[i + 1] {
            let (mut a, mut b) = (lo_hz + (i - 1) as f64 * step, lo_hz + (i + 1) as f64 * step);
            let g = (5f64.sqrt() - 1.0) / 2.0;
            while b - a > 1e-6 {
                let (c, d) = (b - g * (b - a), a + g * (b - a));
                if h(c) > h(d) {
                    b = d;
                } else {
                    a = c;
                }
            }
            peaks.push(0.5 * (a + b));
        }
    }
    peaks
}

/// Independent check of the sleeper DOFs and of the K(f) fixed point: the infinite periodic
/// track of the frequency-domain engine (symplectic transfer, the sleeper condensed into the
/// support stiffness k_s k_f/(k_s + k_f), the pad law evaluated at every frequency) peaks at
/// the edges of its pass bands, the waves of wavenumber 0 and π/l. Those are symmetric about
/// mid-span, hence also exact modes of the free-overhang finite rail (its ends are at
/// mid-span). With sleepers there are three edges below 200 Hz: rail and sleepers in phase
/// on the ballast (the lowest mode), the top of that band, and the cut-on of rail against
/// sleepers. Each peak must sit on one of the finite rail's fixed-point frequencies, the
/// lowest on mode 1. Tolerance 0.03 Hz (3e-4 relative): the fixed point is run to 1e-6 Hz;
/// what remains is the shift of a band-edge peak by the 1e-3 pad loss factor the peak
/// needs and the Hermite mesh (4 elements per span): measured 0.021 Hz on the very flat
/// in-phase band (modes 1–3 lie within 0.03 Hz of each other), < 0.01 Hz on the others
/// (printed); that the 0.021 Hz is the damping shift is an attribution, not measured here. Also checks that the sleeper layer matters: the
/// rail-only finite rail misses the lowest peak by > 10 Hz.
#[test]
fn sleeper_modes_sit_on_the_infinite_track_receptance_peaks() {
    let mut track = sleeper_track(false);
    track.pad.damping = symtrack::model::pad::PadDamping::ViscousHysteretic {
        viscous_n_s_per_m: 0.0,
        loss_factor: 1e-3,
    };
    let s = ModeSettings {
        count: 60,
        tolerance_hz: 1e-6,
        ..ModeSettings::default()
    };
    let modes = natural_frequencies(&track, &s).unwrap();
    let fd = &modes.frequency_dependent_hz;
    let peaks = receptance_peaks(&track, 40.0, fd[s.count - 1]);
    assert_eq!(peaks.len(), 3, "{peaks:?}");
    println!(
        "lowest peak {:.5} Hz, mode 1 {:.5} Hz, diff {:.2e} Hz",
        peaks[0],
        fd[0],
        peaks[0] - fd[0]
    );
    assert!((peaks[0] - fd[0]).abs() < 0.03, "{peaks:?} vs {}", fd[0]);
    for p in &peaks {
        let nearest = fd
            .iter()
            .copied()
            .min_by(|a, b| (a - p).abs().total_cmp(&(b - p).abs()))
            .unwrap();
        println!(
            "peak {p:.5} Hz, nearest mode {nearest:.5} Hz, diff {:.2e} Hz",
            p - nearest
        );
        assert!(
            (p - nearest).abs() < 0.03,
            "peak {p} Hz vs mode {nearest} Hz"
        );
    }
    let mut rail_only = track.clone();
    rail_only.sleeper = None;
    let r = natural_frequencies(&rail_only, &s).unwrap();
    assert!((r.frequency_dependent_hz[0] - peaks[0]).abs() > 10.0);
}
