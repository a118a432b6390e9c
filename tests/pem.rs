//! Coupled pseudo-excitation solve (engine issue, tests 4 and 5): sign and limit cases with
//! closed forms, reciprocity and passivity, and a time-domain Monte Carlo check.
mod common;

use common::*;
use num_complex::Complex64 as C64;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rustfft::FftPlanner;
use std::f64::consts::PI;
use symtrack::model::pad::{Pad, PadDamping};
use symtrack::model::pem::{CoupledModel, TrackMethod};
use symtrack::model::vehicle::{Vehicle, dynamic_stiffness};
use symtrack::spectra::{QualityConfig, WelchConfig, welch};

fn model(vehicle: Vehicle, kh: f64, method: TrackMethod, speed: f64) -> CoupledModel {
    let t = paper_track(PAPER_SPACING_M, false);
    CoupledModel::new(
        vehicle,
        kh,
        &t,
        method,
        aar5(),
        speed,
        PAPER_SPACING_M / 2.0,
        0.0,
    )
    .unwrap()
}

fn unit(j: usize) -> [C64; 4] {
    let mut r = [C64::new(0.0, 0.0); 4];
    r[j] = C64::new(1.0, 0.0);
    r
}

fn rel(a: C64, b: C64) -> f64 {
    (a - b).norm() / b.norm()
}

/// docs/model.md, "Coupling equations" sign checks: immovable wheels on a rigid rail give P = −k_h r (a dip
/// unloads the wheel); an infinitely stiff contact makes the wheel follow the profile.
#[test]
fn sign_checks_on_a_rigid_rail() {
    let mut heavy = metro_vehicle();
    heavy.wheel_mass_kg = 1e15; // G_w → 0
    let m = model(heavy, HERTZ_N_PER_M, TrackMethod::Rigid, SPEED_MPS);
    for f in [3.0, 40.0, 300.0] {
        let r = m.solve(f, unit(1)).unwrap();
        // |G_w| k_h ~ k_h/(ω² m_w) ≤ 1e-5 at 3 Hz.
        assert!(
            rel(r.contact_force[1], C64::new(-HERTZ_N_PER_M, 0.0)) < 1e-4,
            "{f}"
        );
        assert!(r.contact_force[0].norm() < 1e-4 * HERTZ_N_PER_M);
    }
    let stiff = model(metro_vehicle(), 1e18, TrackMethod::Rigid, SPEED_MPS);
    for f in [1.0, 50.0, 500.0] {
        let r = stiff.solve(f, unit(2)).unwrap();
        // Wheel 3 follows r = 1; others stay ≈ still relative to it (1e-6: 1/k_h vs G_w).
        assert!(
            (r.vehicle[8] - C64::new(1.0, 0.0)).norm() < 1e-6,
            "{f}: {}",
            r.vehicle[8]
        );
        assert!(r.vehicle[6].norm() < 1e-6);
    }
}

/// A single wheel on its Hertz spring over a rigid rail, with the primary suspension cut:
/// z_w = k_h r/(k_h − ω²m_w), P = k_h r ω²m_w/(k_h − ω²m_w) (1-DOF closed form).
#[test]
fn single_wheel_on_rigid_rail_is_the_one_dof_oscillator() {
    let mut v = metro_vehicle();
    v.primary_stiffness_n_per_m = 1e-9;
    v.primary_damping_n_s_per_m = 0.0;
    let m = model(v, HERTZ_N_PER_M, TrackMethod::Rigid, SPEED_MPS);
    for f in [5.0, 100.0, 190.0, 400.0, 2000.0] {
        let w2 = (2.0 * PI * f).powi(2);
        let den = HERTZ_N_PER_M - w2 * v.wheel_mass_kg;
        let r = m.solve(f, unit(0)).unwrap();
        assert!(
            rel(r.vehicle[6], C64::new(HERTZ_N_PER_M / den, 0.0)) < 1e-9,
            "{f}"
        );
        assert!(
            rel(
                r.contact_force[0],
                C64::new(HERTZ_N_PER_M * w2 * v.wheel_mass_kg / den, 0.0)
            ) < 1e-9
        );
    }
}

/// Rigid-track limit: pads and rail made 1e6× stiffer ⇒ the symplectic track's receptance
/// vanishes and the coupled result tends to the vehicle on a rigid rail.
#[test]
fn very_stiff_track_tends_to_rigid_rail() {
    let mut t = paper_track(PAPER_SPACING_M, false);
    t.pad = Pad::constant(
        1.6e13,
        PadDamping::ViscousHysteretic {
            viscous_n_s_per_m: 5e4,
            loss_factor: 0.0,
        },
    );
    t.rail.youngs_modulus_pa *= 1e6;
    let v = metro_vehicle();
    let stiff = CoupledModel::new(
        v,
        HERTZ_N_PER_M,
        &t,
        TrackMethod::Symplectic,
        aar5(),
        SPEED_MPS,
        0.2,
        0.0,
    )
    .unwrap();
    let rigid = CoupledModel::new(
        v,
        HERTZ_N_PER_M,
        &t,
        TrackMethod::Rigid,
        aar5(),
        SPEED_MPS,
        0.2,
        0.0,
    )
    .unwrap();
    for f in [1.0, 10.0, 60.0, 300.0, 1000.0] {
        let a = stiff.pseudo_response(f).unwrap();
        let b = rigid.pseudo_response(f).unwrap();
        // Track receptance ~1e-15 m/N against 1/k_h = 8e-10 m/N ⇒ ~1e-6 relative.
        for j in 0..4 {
            assert!(
                rel(a.contact_force[j], b.contact_force[j]) < 1e-4,
                "{f} Hz wheel {j}"
            );
            assert!(rel(a.vehicle[6 + j], b.vehicle[6 + j]) < 1e-4);
        }
        assert!(rel(a.vehicle[0], b.vehicle[0]) < 1e-4);
    }
}

/// Vehicle-only limit: rigid rail and rigid contact prescribe the wheel displacements, so
/// the sprung DOFs solve D_ss z_s = −D_sw r, a 6×6 system assembled here independently.
#[test]
fn vehicle_only_limit_matches_base_excited_sprung_system() {
    let v = metro_vehicle();
    let m = model(v, 1e18, TrackMethod::Rigid, SPEED_MPS);
    let (k, c, mm) = v.matrices();
    for f in [0.9, 1.4, 7.5, 9.6, 30.0] {
        let r = m.pseudo_excitation(f);
        let out = m.solve(f, r).unwrap();
        let d = dynamic_stiffness(&k, &c, &mm, 2.0 * PI * f);
        let dss = d.fixed_view::<6, 6>(0, 0).into_owned();
        let dsw = d.fixed_view::<6, 4>(0, 6).into_owned();
        let rv = nalgebra::SVector::<C64, 4>::from_column_slice(&r);
        let zs = dss.lu().solve(&(-(dsw * rv))).unwrap();
        for i in 0..6 {
            assert!(
                (out.vehicle[i] - zs[i]).norm() <= 1e-8 * zs.norm(),
                "{f} Hz dof {i}"
            );
        }
    }
}

/// Reciprocity of the rail receptance between the four contacts, passivity of the
/// driving-point mobilities (track and free-vehicle wheels), over 0.5 Hz – 2 kHz.
#[test]
fn reciprocity_and_passivity_of_coupled_receptances() {
    let v = metro_vehicle();
    let m = model(v, HERTZ_N_PER_M, TrackMethod::Symplectic, SPEED_MPS);
    let (k, c, mm) = v.matrices();
    let mut f = 0.5;
    while f < 2000.0 {
        let (h, _) = m.track_receptance(f).unwrap();
        let scale = h.iter().map(|x| x.norm()).fold(0.0, f64::max);
        for i in 0..4 {
            // Mobility Y = iωH; passive ⇔ Re Y ≥ 0 ⇔ Im H ≤ 0.
            let y = C64::new(0.0, 2.0 * PI * f) * h[(i, i)];
            assert!(
                y.re >= -1e-12 * y.norm(),
                "track mobility {f} Hz contact {i}"
            );
            for j in 0..4 {
                assert!(
                    (h[(i, j)] - h[(j, i)]).norm() <= 1e-10 * scale,
                    "reciprocity {f} Hz"
                );
            }
        }
        // Free-vehicle wheel receptance G_w = B D_v⁻¹ Bᵀ (singular at 0 Hz only).
        let d = dynamic_stiffness(&k, &c, &mm, 2.0 * PI * f);
        let g = d.lu().try_inverse().unwrap();
        for i in 0..4 {
            let gw = g[(6 + i, 6 + i)];
            assert!(
                gw.im <= 1e-12 * gw.norm(),
                "wheel mobility {f} Hz wheel {i}"
            );
            for j in 0..4 {
                assert!(
                    (g[(6 + i, 6 + j)] - g[(6 + j, 6 + i)]).norm()
                        <= 1e-10 * gw.norm().max(g[(6 + i, 6 + j)].norm())
                );
            }
        }
        f *= 1.25;
    }
}

/// Test 4: a time-domain Monte Carlo realisation. A Gaussian profile r[n] with the AAR-5
/// temporal PSD is synthesised, each wheel gets it delayed by an integer number of samples
/// (speed chosen so the lags t_j·f_s are integers), every delayed input is filtered by its
/// own transfer function (unit excitation at that wheel alone), the outputs are summed and
/// Welch-estimated. That estimate must lie within its chi-square band around the PEM PSD.
#[test]
fn pem_matches_time_domain_monte_carlo() {
    let fs = 512.0;
    let n = 1usize << 18; // 512 s of record
    // Lags (x1 − xj)/v·fs = {0, 2.2, 12.6, 14.8} m ·fs/v: v = 20.48 m/s ⇒ {0, 55, 315, 370}.
    let speed = 20.48;
    let lags = [0usize, 55, 315, 370];
    let m = model(
        metro_vehicle(),
        HERTZ_N_PER_M,
        TrackMethod::Symplectic,
        speed,
    );
    for (t, d) in m.vehicle.time_lags_s(speed).iter().zip(lags) {
        assert!((t * fs - d as f64).abs() < 1e-9);
    }
    let df = fs / n as f64;
    let f_top = 230.0; // transfer functions evaluated up to here; compared up to 200 Hz
    let k_top = (f_top / df) as usize;

    // Random profile with E|R_k|² = S_r(f_k)·f_s·N/2 (one-sided PSD convention).
    let mut rng = rand::rngs::StdRng::seed_from_u64(20261213);
    let mut spec = vec![C64::new(0.0, 0.0); n];
    for k in 1..n / 2 {
        let s = m.irregularity.temporal_psd(k as f64 * df, speed);
        let sigma = (s * fs * n as f64 / 2.0).sqrt() / 2f64.sqrt();
        let a: f64 = StandardNormal.sample(&mut rng);
        let b: f64 = StandardNormal.sample(&mut rng);
        spec[k] = C64::new(a, b) * sigma;
        spec[n - k] = spec[k].conj();
    }
    let mut planner = FftPlanner::new();
    let ifft = planner.plan_fft_inverse(n);
    let fft = planner.plan_fft_forward(n);
    let mut r = spec;
    ifft.process(&mut r);
    let r: Vec<f64> = r.iter().map(|c| c.re / n as f64).collect();

    // Delayed inputs in the time domain, then into the frequency domain.
    let inputs: Vec<Vec<C64>> = lags
        .iter()
        .map(|&d| {
            let mut x: Vec<C64> = (0..n).map(|i| C64::new(r[(i + n - d) % n], 0.0)).collect();
            fft.process(&mut x);
            x
        })
        .collect();
    // Outputs: wheelset 1, rail at contact 1, rail at contact 4 (accelerations).
    let mut out = vec![vec![C64::new(0.0, 0.0); n]; 3];
    for k in 1..=k_top {
        let f = k as f64 * df;
        let w2 = (2.0 * PI * f).powi(2);
        let (h, hs) = m.track_receptance(f).unwrap();
        for (j, input) in inputs.iter().enumerate() {
            let resp = m.solve_with(f, &h, &hs, unit(j)).unwrap();
            let y = [resp.vehicle[6], resp.rail_contact[0], resp.rail_contact[3]];
            for (o, yo) in out.iter_mut().zip(y) {
                o[k] += -w2 * yo * input[k];
            }
        }
        for o in out.iter_mut() {
            o[n - k] = o[k].conj();
        }
    }
    let cfg = WelchConfig {
        segment_len: 1024,
        ..WelchConfig::default()
    };
    for (name, o) in ["wheelset1", "rail_contact1", "rail_contact4"]
        .iter()
        .zip(out)
    {
        let mut y = o;
        ifft.process(&mut y);
        let y: Vec<f64> = y.iter().map(|c| c.re / n as f64).collect();
        let est = welch(&y, fs, &cfg, &QualityConfig::default()).unwrap();
        // 99 % two-sided chi-square band for ν ≈ 1.89·K (K = 511 segments ⇒ ν ≈ 966).
        let ci = symtrack::spectra::confidence_factors(est.edof, 0.99).unwrap();
        let (mut outside, mut total, mut log_ratio_sum) = (0, 0, 0.0);
        for (f, s) in est.freq_hz.iter().zip(&est.psd) {
            // Below ~5 Hz (10 bins) Hann leakage from the steep f⁻⁴ irregularity band biases
            // Welch itself upwards (seen as +1.5 dB at 2–3.5 Hz), which is not what is tested.
            if *f < 5.0 || *f > 200.0 {
                continue;
            }
            let resp = m.pseudo_response(*f).unwrap();
            let yv = [resp.vehicle[6], resp.rail_contact[0], resp.rail_contact[3]];
            let idx = ["wheelset1", "rail_contact1", "rail_contact4"]
                .iter()
                .position(|x| x == name)
                .unwrap();
            let pem = (2.0 * PI * f).powi(4) * yv[idx].norm_sqr();
            let ratio = s / pem;
            total += 1;
            log_ratio_sum += ratio.ln();
            if ratio < ci.lower || ratio > ci.upper {
                outside += 1;
            }
        }
        let frac = outside as f64 / total as f64;
        let mean_db = 10.0 * (log_ratio_sum / total as f64).exp().log10();
        eprintln!(
            "{name}: {outside}/{total} bins outside the 99 % band, mean ratio {mean_db:+.3} dB"
        );
        // At most 1 % of bins fall outside a 99 % band when the PSDs agree; adjacent Hann
        // bins are correlated, so allow 3 % (a factor-2 PSD error puts ~100 % outside).
        assert!(frac < 0.03, "{name}: {frac}");
        // Mean log-ratio over ~390 bins: standard error ≈ 0.06 dB; Welch's Hann smoothing
        // of the curved PSD adds a small bias. 0.25 dB = 6 % catches any scaling error.
        assert!(mean_db.abs() < 0.25, "{name}: {mean_db} dB");
    }
}

/// The condensed 4×4 solve used in production equals the 14×14 block system of
/// docs/model.md, "Coupling equations" solved directly (round-off level, 0.5 Hz – 2 kHz).
#[test]
fn condensed_solve_equals_block_system() {
    let m = model(
        metro_vehicle(),
        HERTZ_N_PER_M,
        TrackMethod::Symplectic,
        SPEED_MPS,
    );
    let mut f = 0.5;
    while f < 2000.0 {
        let (h, hs) = m.track_receptance(f).unwrap();
        let r = m.pseudo_excitation(f);
        let a = m.solve_with(f, &h, &hs, r).unwrap();
        let b = m.solve_block(f, &h, &hs, r).unwrap();
        let close = |x: C64, y: C64| (x - y).norm() <= 1e-9 * y.norm().max(1e-300);
        for j in 0..4 {
            assert!(close(a.contact_force[j], b.contact_force[j]), "{f} Hz P{j}");
            assert!(close(a.rail_contact[j], b.rail_contact[j]));
        }
        for i in 0..10 {
            assert!(
                close(a.vehicle[i], b.vehicle[i]),
                "{f} Hz dof {i}: {} vs {}",
                a.vehicle[i],
                b.vehicle[i]
            );
        }
        f *= 1.19;
    }
}

/// The batched grid solve (4 frequencies side by side, SIMD where available) gives bit
/// for bit the one-frequency solve — every lane runs the same IEEE operations — for the
/// exact-span track, a grid whose length is not a multiple of 4, with and without the
/// generator. Plumbing (same kernels both ways), but it pins the lane arithmetic: any
/// fused or reordered operation would show as a one-ulp difference.
#[test]
fn batched_grid_equals_one_frequency_solve_bit_for_bit() {
    for generator in [false, true] {
        let mut t = paper_track(PAPER_SPACING_M, generator);
        t.span_model = symtrack::model::track::SpanModel::Exact;
        let m = CoupledModel::new(
            metro_vehicle(),
            HERTZ_N_PER_M,
            &t,
            TrackMethod::Symplectic,
            aar5(),
            SPEED_MPS,
            PAPER_SPACING_M / 2.0,
            0.3,
        )
        .unwrap();
        let freq: Vec<f64> = (0..1027)
            .map(|i| 0.5 * (4000.0_f64).powf(i as f64 / 1026.0))
            .collect();
        let mut batched = Vec::new();
        m.condense_grid(&freq, |c| batched.push(c.clone())).unwrap();
        assert_eq!(batched.len(), freq.len());
        let bits = |z: &C64| (z.re.to_bits(), z.im.to_bits());
        for (f, b) in freq.iter().zip(&batched) {
            let a = m.condense_at(*f).unwrap();
            assert_eq!(a.freq_hz.to_bits(), b.freq_hz.to_bits());
            for (ra, rb) in a.response_matrix().iter().zip(b.response_matrix()) {
                assert_eq!(ra.map(|z| bits(&z)), rb.map(|z| bits(&z)), "{f} Hz");
            }
            assert_eq!(a.hs.map(|z| bits(&z)), b.hs.map(|z| bits(&z)), "{f} Hz");
        }
    }
}

/// The grid split over threads (`condense_grid_threads`, what the `parallel` feature uses)
/// gives bit for bit the one-thread values, in grid order, for the exact-span (batched)
/// and the element-span (one frequency at a time) tracks; 2051 frequencies so that 2 and
/// 3 threads both get parts of unequal length that are not multiples of 4 at the end.
/// Plumbing (same kernels), but it pins the ordering and the split: a lost, duplicated or
/// reordered frequency, or any cross-thread shared state, would show here.
#[test]
fn threaded_grid_equals_one_thread_bit_for_bit() {
    use symtrack::model::track::SpanModel;
    let freq: Vec<f64> = (0..2051)
        .map(|i| 0.5 * (4000.0_f64).powf(i as f64 / 2050.0))
        .collect();
    let bits = |z: &C64| (z.re.to_bits(), z.im.to_bits());
    for span_model in [SpanModel::Exact, SpanModel::Elements] {
        let mut t = paper_track(PAPER_SPACING_M, true);
        t.span_model = span_model;
        let m = CoupledModel::new(
            metro_vehicle(),
            HERTZ_N_PER_M,
            &t,
            TrackMethod::Symplectic,
            aar5(),
            SPEED_MPS,
            PAPER_SPACING_M / 2.0,
            0.3,
        )
        .unwrap();
        let mut one = Vec::new();
        m.condense_grid_threads(&freq, 1, |c| one.push(c.clone()))
            .unwrap();
        for threads in [2, 3] {
            let mut many = Vec::new();
            m.condense_grid_threads(&freq, threads, |c| many.push(c.clone()))
                .unwrap();
            assert_eq!(many.len(), freq.len());
            for (a, b) in one.iter().zip(&many) {
                assert_eq!(a.freq_hz.to_bits(), b.freq_hz.to_bits());
                for (ra, rb) in a.response_matrix().iter().zip(b.response_matrix()) {
                    assert_eq!(
                        ra.map(|z| bits(&z)),
                        rb.map(|z| bits(&z)),
                        "{threads} threads"
                    );
                }
            }
        }
    }
}

/// The polynomial phase factors of the per-passage path (`lanes::sin_cos`) against libm's
/// `sin_cos`, on the arguments the engine produces (|ωt| up to 2π·2500 Hz·40 s ≈ 6e5 rad:
/// the rear wheel's lag at 0.5 m/s) up to the reduction limit: log-spaced magnitudes of both
/// signs and the neighbours of multiples of π/2 (where the reduced argument cancels).
/// Tolerance 2 ulps of 1 (4.4e-16, absolute): the reduced argument is within about 1 ulp of
/// π/4 of the exact one (the head products are exact), fdlibm's kernels and libm are each
/// within 1 ulp. Beyond the limit and for non-finite arguments the lanes are libm's own,
/// and a 4-lane batch is the one-argument call bit for bit.
#[test]
fn polynomial_sin_cos_is_within_a_few_ulps_of_libm() {
    use symtrack::model::lanes::{F4, Real, SIN_COS_REDUCED_MAX, sin_cos};
    let mut args = vec![0.0, -0.0, 1e-300, 0.3, 0.785, 0.786, 1.0, 2.0, 3.0];
    for e in 0..=600 {
        let x = 1e-6 * 10f64.powf(e as f64 / 50.0);
        if x <= SIN_COS_REDUCED_MAX {
            args.extend([x, -x, x * 1.000_000_1]);
        }
    }
    for k in [1.0, 2.0, 3.0, 4.0, 5.0, 1e3, 12345.0, 4e5, 636_000.0] {
        let x = k * std::f64::consts::FRAC_PI_2;
        let mut y = x;
        for _ in 0..3 {
            y = f64::from_bits(y.to_bits() - 1);
        }
        for _ in 0..7 {
            args.extend([y, -y]);
            y = f64::from_bits(y.to_bits() + 1);
        }
    }
    let tol = 2.0 * f64::EPSILON;
    let mut worst: f64 = 0.0;
    for &x in &args {
        let (s, c) = sin_cos(x);
        let (ls, lc) = x.sin_cos();
        let err = (s - ls).abs().max((c - lc).abs());
        worst = worst.max(err);
        assert!(err <= tol, "{x}: ({s}, {c}) vs libm ({ls}, {lc})");
    }
    eprintln!(
        "worst |sin_cos − libm| over {} arguments: {worst:.2e}",
        args.len()
    );
    for &x in &[
        1.0e6 + 1.0,
        -3.0e7,
        1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ] {
        let (s, c) = sin_cos(x);
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        assert!(same(s, x.sin()) && same(c, x.cos()), "{x}");
    }
    for ch in args.chunks_exact(4) {
        for mix in [[ch[0], ch[1], ch[2], ch[3]], [ch[0], 2e6, ch[2], f64::NAN]] {
            let (s4, c4) = sin_cos(F4(mix));
            for (l, &x) in mix.iter().enumerate() {
                let (s, c) = sin_cos(x);
                let same =
                    |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
                assert!(same(s4.lane(l), s) && same(c4.lane(l), c), "{x}");
            }
        }
    }
}
