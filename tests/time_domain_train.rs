//! Time-domain simulator, whole train: quasi-static passage against superposed static
//! receptances, sleeper-passing lines against the first-order (equivalent-irregularity)
//! estimate, convergence under step halving, Hertz contact with loss of contact, and input
//! validation.
//!
//! Evidence: independent except where marked. References come from the frequency-domain
//! infinite track (`InfiniteTrack`) and coupled solve (`CoupledModel`), which share only
//! element matrices and the (fitted) pad impedance with the simulator.
mod common;

use common::*;
use num_complex::Complex64 as C64;
use std::f64::consts::PI;
use symtrack::model::irregularity::{Extrapolate, Irregularity, Spectrum};
use symtrack::model::pad::{Pad, PadDamping};
use symtrack::model::pem::{CoupledModel, TrackMethod};
use symtrack::model::symplectic::InfiniteTrack;
use symtrack::simulation::time_domain::*;

fn hertz() -> HertzSpec {
    HertzSpec::Linearised {
        stiffness_n_per_m: HERTZ_N_PER_M,
        at_load_n: 70e3,
    }
}

fn one_car() -> Train {
    Train::uniform(metro_vehicle(), 1, 19.0, Some(70e3))
}

fn sensor(id: &str, x: f64) -> SensorPoint {
    SensorPoint {
        id: id.into(),
        position_m: x,
    }
}

/// Joint least-squares fit of a constant and the harmonics n·f, n = 1…`count`, to `x`:
/// the amplitude of each harmonic and the rms of what remains. Fitting all lines together
/// keeps the strong fundamental's leakage (the record is not a whole number of periods)
/// out of the weak harmonics.
fn harmonics(x: &[f64], fs: f64, f: f64, count: usize) -> (Vec<f64>, f64) {
    let m = 2 * count + 1;
    let mut ata = nalgebra::DMatrix::<f64>::zeros(m, m);
    let mut atb = nalgebra::DVector::<f64>::zeros(m);
    let row = |i: usize| {
        let mut r = nalgebra::DVector::<f64>::zeros(m);
        r[0] = 1.0;
        for n in 1..=count {
            let w = 2.0 * PI * n as f64 * f * i as f64 / fs;
            r[2 * n - 1] = w.cos();
            r[2 * n] = w.sin();
        }
        r
    };
    for (i, xi) in x.iter().enumerate() {
        let r = row(i);
        ata += &r * r.transpose();
        atb += &r * *xi;
    }
    let c = ata.lu().solve(&atb).unwrap();
    let amps = (1..=count).map(|n| c[2 * n - 1].hypot(c[2 * n])).collect();
    let resid = x
        .iter()
        .enumerate()
        .map(|(i, xi)| (xi - row(i).dot(&c)).powi(2))
        .sum::<f64>()
        / x.len() as f64;
    (amps, resid.sqrt())
}

/// Check 2: static loads only. Two cars 19 m apart (70 kN per wheel) roll at 1 m/s over a
/// smooth rail past two sensors (mid-span and over a support); a constant 16 MN/m pad with
/// a light 2 kN·s/m dashpot. The rail displacement at the sensors must follow
/// Σ_j Q H(X_s, X_j(t); 0) — the infinite track's static receptance superposed over the
/// eight axles at their current positions — including the kinks where axles cross
/// supports; the deflection under the leading wheel must follow Σ_k Q H(X_1, X_k; 0)
/// including its support-passing ripple.
///
/// Tolerances. Sensors: 3e-4 of the peak deflection; the dynamic terms at 1 m/s are of
/// order c·v/(K·L) with L ≈ 1 m the basin's decay length, ≈ 1.3e-4 (measured 5.6e-5; one
/// car at 5 m/s gave 3e-4). Under the wheel: 1e-4 of the peak (measured 5.1e-5, also
/// proportional to speed); the ripple peak-to-peak (≈ 1.1 µm, 0.1 % of the deflection)
/// within 5 % (measured 0.5 %).
/// Sample times with a wheel within 2 mm of a node of the reference's mesh are skipped: the
/// reference then contains a sub-millimetre element (stiffness ∝ 1/L³) and loses its own
/// precision (errors up to 5e-7 m were traced to it).
#[test]
fn quasi_static_passage_matches_superposed_static_receptances() {
    let mut t = paper_track(PAPER_SPACING_M, false);
    t.pad = Pad::constant(
        1.6e7,
        PadDamping::ViscousHysteretic {
            viscous_n_s_per_m: 2e3,
            loss_factor: 0.0,
        },
    );
    let train = Train::uniform(metro_vehicle(), 2, 19.0, Some(70e3));
    let nw = train.wheel_count();
    let mut cfg = TimeDomainConfig::new(1.0, hertz());
    cfg.sensors = vec![sensor("mid", 0.5 * PAPER_SPACING_M), sensor("support", 0.0)];
    cfg.sample_rate_hz = 1024.0;
    cfg.max_freq_hz = 100.0;
    let cfg = cfg.passing(&train, 6.0, 6.0);
    let r = simulate(&t, &train, &cfg).unwrap();
    let mut fd = r.track.clone();
    fd.elements_per_span = r.rail.elements_per_span;
    let elem = PAPER_SPACING_M / r.rail.elements_per_span as f64;
    let near_node = |x: f64| {
        let q = x / elem;
        (q - q.round()).abs() * elem < 2e-3
            || cfg.sensors.iter().any(|s| (s.position_m - x).abs() < 2e-3)
    };
    let (mut err_s, mut peak_s) = ([0.0f64; 2], [0.0f64; 2]);
    let (mut err_w, mut peak_w) = (0.0f64, 0.0f64);
    let (mut lo_td, mut hi_td, mut lo_fd, mut hi_fd) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let mut compared = 0;
    for m in (0..r.samples()).step_by(10) {
        let time = r.time_s(m);
        let xs: Vec<f64> = (0..nw).map(|j| r.wheel_position_m(j, time)).collect();
        if xs.iter().any(|x| near_node(*x)) {
            continue;
        }
        compared += 1;
        let mut pts = vec![cfg.sensors[0].position_m, cfg.sensors[1].position_m];
        pts.extend_from_slice(&xs);
        let sources: Vec<usize> = (2..2 + nw).collect();
        let h = InfiniteTrack::new(&fd, &pts)
            .receptance(0.0, &sources)
            .unwrap();
        let fd_at = |p: usize| (0..nw).map(|j| 70e3 * h[(p, j)].re).sum::<f64>();
        for s in 0..2 {
            let want = fd_at(s);
            err_s[s] = err_s[s].max((r.sensors[s].displacement_m[m] - want).abs());
            peak_s[s] = peak_s[s].max(want.abs());
        }
        let (got, want) = (r.wheels[0].rail_displacement_m[m], fd_at(2));
        err_w = err_w.max((got - want).abs());
        peak_w = peak_w.max(want.abs());
        (lo_td, hi_td) = (lo_td.min(got), hi_td.max(got));
        (lo_fd, hi_fd) = (lo_fd.min(want), hi_fd.max(want));
    }
    let (ripple_td, ripple_fd) = (hi_td - lo_td, hi_fd - lo_fd);
    println!(
        "{compared} samples: sensor errors {:.2e}, {:.2e} of peak; under wheel {:.2e} of peak; ripple {ripple_td:.4e} m vs {ripple_fd:.4e} m",
        err_s[0] / peak_s[0],
        err_s[1] / peak_s[1],
        err_w / peak_w
    );
    assert!(compared > 2000);
    for s in 0..2 {
        assert!(err_s[s] < 3e-4 * peak_s[s], "sensor {s}");
    }
    assert!(err_w < 1e-4 * peak_w);
    assert!((ripple_td / ripple_fd - 1.0).abs() < 0.05);
}

/// Sleeper-passing lines. One car at 80 km/h on a perfectly smooth rail (paper track,
/// l = 0.4284 m, fitted pad): the contact force of wheel 1 is periodic with the
/// support-passing frequency v/l = 51.87 Hz. Harmonics n = 1…6 are compared with the
/// first-order estimate of docs/model.md (fixed-sensor pass-by, parametric lines): the static deflection under the wheels as a
/// function of position (all four axles, 0 Hz receptance of the infinite track) acts as an
/// equivalent irregularity, passed through the coupled frequency-domain solve at n·v/l.
/// That estimate neglects the dynamic variation of the receptance with position, so
/// ±3 dB is allowed (measured +0.6 … +2.2 dB, amplitudes from a joint least-squares fit of
/// the harmonics). Each line must stand ≥ 40 dB above the median of the Hann spectrum
/// between it and the next one (measured 102–114 dB), and the element-passing frequency
/// n_e·v/l must not carry more than its physical harmonic (the clamped-element contact
/// correction removes the mesh artefact; before it the 4th line was 6 N instead of 0.4 N).
#[test]
fn sleeper_passing_lines_match_the_first_order_estimate() {
    let t = paper_track(PAPER_SPACING_M, false);
    let train = one_car();
    let mut cfg = TimeDomainConfig::new(SPEED_MPS, hertz());
    cfg.duration_s = 2.5;
    cfg.contact_law = ContactLaw::Linearised;
    let r = simulate(&t, &train, &cfg).unwrap();
    let fs = r.sample_rate_hz;
    let x = &r.wheels[0].contact_force_n[(0.5 * fs) as usize..];
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let x: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let l = PAPER_SPACING_M;
    let f_sp = SPEED_MPS / l;
    // First-order estimate.
    let mut fd = r.track.clone();
    fd.elements_per_span = r.rail.elements_per_span;
    let offs = metro_vehicle().wheel_offsets_m();
    let nxi = 64;
    let mut u = vec![vec![0.0; nxi]; 4];
    for i in 0..nxi {
        let xi = i as f64 / nxi as f64 * l;
        let xs: Vec<f64> = offs.iter().map(|o| xi - (offs[0] - o)).collect();
        let h = InfiniteTrack::new(&fd, &xs)
            .receptance(0.0, &[0, 1, 2, 3])
            .unwrap();
        for j in 0..4 {
            u[j][i] = (0..4).map(|k| 70e3 * h[(j, k)].re).sum();
        }
    }
    let model = CoupledModel::new(
        metro_vehicle(),
        HERTZ_N_PER_M,
        &fd,
        TrackMethod::Symplectic,
        aar5(),
        SPEED_MPS,
        0.5 * l,
        0.0,
    )
    .unwrap();
    let (amps, _) = harmonics(&x, fs, f_sp, 12);
    let n = x.len();
    let mut spec: Vec<C64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| {
            C64::new(
                v * (0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos()),
                0.0,
            )
        })
        .collect();
    rustfft::FftPlanner::new()
        .plan_fft_forward(n)
        .process(&mut spec);
    let df = fs / n as f64;
    let bin = |f: f64| (f / df).round() as usize;
    for h in 1..=6usize {
        let (n, f) = (h, h as f64 * f_sp);
        // r_eq,j(t) = Σ_n c_n,j e^{i2πn f_sp t} + c.c. with wheel 1's phase ξ = v t mod l.
        let c: Vec<C64> = (0..4)
            .map(|j| {
                (0..nxi)
                    .map(|i| C64::from_polar(u[j][i], -2.0 * PI * (n * i) as f64 / nxi as f64))
                    .sum::<C64>()
                    / nxi as f64
            })
            .collect();
        let first_order = 2.0
            * model
                .solve(f, [c[0], c[1], c[2], c[3]])
                .unwrap()
                .contact_force[0]
                .norm();
        let td = amps[n - 1];
        let db = 20.0 * (td / first_order).log10();
        let peak = (bin(f) - 2..=bin(f) + 2)
            .map(|k| spec[k].norm())
            .fold(0.0, f64::max);
        let mut between: Vec<f64> = (bin(f + 5.0)..bin(f + f_sp - 5.0))
            .map(|k| spec[k].norm())
            .collect();
        between.sort_by(f64::total_cmp);
        let above = 20.0 * (peak / between[between.len() / 2]).log10();
        println!(
            "line {n}: {f:.2} Hz, time domain {td:.4e} N, first order {first_order:.4e} N ({db:+.2} dB), {above:.0} dB above the background"
        );
        assert!(db.abs() < 3.0, "line {n}: {db} dB");
        assert!(above > 40.0, "line {n}: {above} dB");
    }
}

/// Convergence by halving the step: a 0.6 s run of one car over AAR 5 (extrapolated to
/// 1 kHz) with 2, 4, 8 and 16 steps per 5120 Hz output sample; spectra of the contact force
/// of wheel 1 and of the rail acceleration at a mid-span sensor, compared with the finest
/// run up to 1 kHz. Second-order convergence makes the successive error ratios
/// (1 − 1/64)/(1/4 − 1/64) = 4.2 and (1/4 − 1/64)/(1/16 − 1/64) = 5.0 (Richardson with
/// the finest run as reference); allowed 3.5–6.5. At the default step (4 per sample,
/// Δt = 48.8 µs = 1/(20.5 f_max)) the error must be < 0.5 % for the force and < 3 % for
/// the acceleration, whose spectrum weights the top of the band where the step error
/// (ωΔt)²/12 is largest (measured 0.16 % and 1.7 %).
#[test]
fn halving_the_step_converges_at_second_order() {
    let t = paper_track(PAPER_SPACING_M, false);
    let train = one_car();
    let runs: Vec<(Vec<f64>, Vec<f64>)> = [2usize, 4, 8, 16]
        .iter()
        .map(|&sub| {
            let mut cfg = TimeDomainConfig::new(SPEED_MPS, hertz());
            cfg.sensors = vec![sensor("mid", 0.5 * PAPER_SPACING_M)];
            cfg.irregularity = Some(aar5());
            cfg.substeps = Some(sub);
            cfg.seed = 3;
            cfg.lead_wheel_start_m = -6.0;
            cfg.duration_s = 0.6;
            let r = simulate(&t, &train, &cfg).unwrap();
            (
                r.wheels[0].contact_force_n.clone(),
                r.sensors[0].acceleration_m_s2.clone(),
            )
        })
        .collect();
    let spectrum = |x: &[f64]| {
        let mut v: Vec<C64> = x.iter().map(|a| C64::new(*a, 0.0)).collect();
        rustfft::FftPlanner::new()
            .plan_fft_forward(v.len())
            .process(&mut v);
        v
    };
    let n = runs[0].0.len();
    let kmax = (1000.0 / 5120.0 * n as f64) as usize;
    let rel = |x: &[C64], y: &[C64]| {
        let num: f64 = (1..kmax).map(|k| (x[k] - y[k]).norm_sqr()).sum();
        let den: f64 = (1..kmax).map(|k| y[k].norm_sqr()).sum();
        (num / den).sqrt()
    };
    let (ref_p, ref_a) = (spectrum(&runs[3].0), spectrum(&runs[3].1));
    let errs: Vec<(f64, f64)> = runs[..3]
        .iter()
        .map(|(p, a)| (rel(&spectrum(p), &ref_p), rel(&spectrum(a), &ref_a)))
        .collect();
    println!("errors vs 16 steps/sample (force, accel): {errs:?}");
    for w in errs.windows(2) {
        for (e1, e2) in [(w[0].0, w[1].0), (w[0].1, w[1].1)] {
            let ratio = e1 / e2;
            assert!((3.5..6.5).contains(&ratio), "{ratio}");
        }
    }
    assert!(errs[1].0 < 5e-3 && errs[1].1 < 3e-2, "{:?}", errs[1]);
}

/// Non-linear Hertz contact with loss of contact: a very rough rail (flat spatial PSD of
/// 1e-7 m²/(1/m) for wavelengths 2 cm – 2 m, ≈ 2 mm rms of short-wave roughness) at
/// 80 km/h lifts wheels off. Over all integration steps the force is never negative and
/// reaches exactly zero; losses are counted and reported as a warning; impacts after a
/// lift-off exceed the static load several times. Plumbing-level evidence (bookkeeping of
/// the contact law), no reference model.
#[test]
fn hertz_contact_loses_contact_on_a_rough_rail_and_reports_it() {
    let t = paper_track(PAPER_SPACING_M, false);
    let train = one_car();
    let mut cfg = TimeDomainConfig::new(SPEED_MPS, hertz());
    cfg.irregularity = Some(Irregularity {
        spectrum: Spectrum::Table {
            spatial_frequency_per_m: vec![0.5, 50.0],
            psd_m2_per_inv_m: vec![1e-7, 1e-7],
        },
        extrapolate: Extrapolate::None,
        contact_filter: None,
    });
    cfg.duration_s = 1.0;
    cfg.seed = 11;
    let r = simulate(&t, &train, &cfg).unwrap();
    println!("{:?}; warnings {:?}", r.loss_of_contact, r.warnings);
    assert!(
        r.loss_of_contact.events > 0 && r.loss_of_contact.wheel_steps >= r.loss_of_contact.events
    );
    assert!(
        r.warnings
            .iter()
            .any(|w| matches!(w, TimeDomainWarning::LossOfContact { .. }))
    );
    for w in &r.wheels {
        let mean = w.contact_force_n.iter().sum::<f64>() / w.contact_force_n.len() as f64;
        println!(
            "wheel {}: min {:.1} N, max {:.3e} N, mean {mean:.4e} N",
            w.wheel + 1,
            w.min_contact_force_n,
            w.max_contact_force_n
        );
        assert!(w.min_contact_force_n == 0.0);
        assert!(w.max_contact_force_n > 2.0 * w.static_load_n);
    }
}

/// Bad input gives a clear error, never a panic or an unbounded run.
#[test]
fn invalid_input_is_rejected() {
    let t = paper_track(PAPER_SPACING_M, false);
    let train = one_car();
    let base = TimeDomainConfig::new(SPEED_MPS, hertz());
    let run = |cfg: &TimeDomainConfig, train: &Train| simulate(&t, train, cfg).map(|_| ());
    let mut c = base.clone();
    c.speed_mps = -1.0;
    assert!(matches!(
        run(&c, &train),
        Err(TimeDomainError::InvalidParameter { .. })
    ));
    let mut c = base.clone();
    c.duration_s = f64::NAN;
    assert!(run(&c, &train).is_err());
    let mut c = base.clone();
    c.duration_s = 1e9;
    assert!(matches!(
        run(&c, &train),
        Err(TimeDomainError::TooLarge { .. })
    ));
    let mut c = base.clone();
    c.sensors = vec![sensor("far", f64::INFINITY)];
    assert!(run(&c, &train).is_err());
    let mut c = base.clone();
    c.substeps = Some(0);
    assert!(run(&c, &train).is_err());
    assert!(matches!(
        run(
            &base,
            &Train {
                cars: vec![],
                car_spacing_m: 19.0
            }
        ),
        Err(TimeDomainError::NoCars)
    ));
    let mut bad = one_car();
    bad.cars[0].vehicle.wheel_mass_kg = 0.0;
    assert!(run(&base, &bad).is_err());
    let msg = run(&c, &train).unwrap_err().to_string();
    assert!(!msg.contains('\n') && msg.contains("substeps"), "{msg}");
}

/// Two cars at a fixed sensor: the ensemble of simulated pass-bys against the
/// frequency-domain whole-train prediction (`predict::wayside::predict_train`). Independent
/// evidence: the simulator shares only element matrices and the fitted pad impedance with
/// the frequency-domain engine; it moves the wheels over the supports (no frozen phase), draws
/// irregularity realisations and integrates in time.
///
/// Two paper cars 19 m apart at 80 km/h (70 kN per wheel, linearised contact, AAR 5), sensor
/// at mid-span, f_s = 2560 Hz, Hann 1024 with 50 % overlap over the interval from the leading
/// wheel 4 m before the sensor to the last wheel 4 m past it (`PassWindow` of 4 m / v either
/// side of the first and last axle times). 8 seeds. Per resolved 1/3-octave band 40–315 Hz
/// the ensemble mean band level must lie within 10·log10(1 + 3·√(2/(M·ν))) + 1.5 dB of the
/// predicted expectation (random + deterministic): the first term is 3 standard errors of a
/// mean of M independent passages with the predicted pass-by EDOF ν, the 1.5 dB the stated
/// size of the model's approximations (frozen support phase, fitted pad, f32 tables) — fixed
/// before the run, not adjusted to it.
#[test]
fn two_car_pass_by_bands_match_the_wayside_train_prediction() {
    use symtrack::predict::FrequencyGrid;
    use symtrack::predict::wayside::{
        Consist, PreparedSensor, PreparedTrain, SensorSettings, WaysideSensor, WaysideSettings,
        predict_train,
    };
    use symtrack::spectra::{Band, QualityConfig, WelchConfig};
    let t = paper_track(PAPER_SPACING_M, false);
    let train = Train::uniform(metro_vehicle(), 2, 19.0, Some(70e3));
    let v = SPEED_MPS;
    let l = PAPER_SPACING_M;
    let mut cfg = TimeDomainConfig::new(v, hertz());
    cfg.sensors = vec![sensor("mid", 0.5 * l)];
    cfg.irregularity = Some(aar5());
    cfg.max_freq_hz = 500.0;
    cfg.sample_rate_hz = 2560.0;
    cfg.contact_law = ContactLaw::Linearised;
    let cfg = cfg.passing(&train, 12.0, 5.0);
    let lead_m = 4.0;
    let window = PassWindow {
        before_s: lead_m / v,
        after_s: lead_m / v,
    };
    let wc = WelchConfig {
        segment_len: 1024,
        ..WelchConfig::default()
    };
    let seeds: Vec<u64> = (1..=8).collect();
    let est = sensor_welch_ensemble(
        &t,
        &train,
        &cfg,
        &seeds,
        "mid",
        window,
        &wc,
        &QualityConfig::default(),
        2,
    )
    .unwrap();
    // The frequency-domain inputs on the simulator's rail mesh and pad fit.
    let short = TimeDomainConfig {
        duration_s: 0.01,
        ..cfg.clone()
    };
    let r = simulate(&t, &train, &short).unwrap();
    let mut fd = r.track.clone();
    fd.elements_per_span = r.rail.elements_per_span;
    let mut inputs = symtrack::config::load("config/paper.yaml".as_ref(), &[])
        .unwrap()
        .build(None);
    inputs.track = fd;
    inputs.vehicle = metro_vehicle();
    inputs.hertz_n_per_m = HERTZ_N_PER_M;
    inputs.static_wheel_load_n = 70e3;
    inputs.irregularity = aar5();
    inputs.track_method = TrackMethod::Symplectic;
    let grid = FrequencyGrid {
        fmin_hz: 5.0,
        fmax_hz: 600.0,
        points: 1191,
        log: false,
    };
    let ws = WaysideSensor {
        id: "mid".into(),
        chainage_m: 0.0,
        span_fraction: 0.5,
    };
    let ps = PreparedSensor::new(&inputs.track, &ws, &grid, &SensorSettings::default()).unwrap();
    let pt = PreparedTrain::new(&inputs, &Consist::uniform(2, 19.0), &grid).unwrap();
    let mut set = WaysideSettings::new(2560.0);
    set.welch = wc.clone();
    set.interval.lead_m = lead_m;
    set.interval.trail_m = lead_m;
    set.band_range_hz = (35.0, 355.0);
    let pred = predict_train(&pt, &ps, &inputs, v, &set).unwrap();
    let m = seeds.len() as f64;
    let mut checked = 0;
    for b in pred.bands.iter().filter(|b| b.resolved && b.covered) {
        let band = Band {
            index: 0,
            center_hz: b.center_hz,
            lower_hz: b.lower_hz,
            upper_hz: b.upper_hz,
            label: b.label.clone(),
        };
        let mean = est
            .iter()
            .map(|e| e.band_estimate_for(band.clone()).mean_square)
            .sum::<f64>()
            / m;
        let db = 10.0 * (mean / b.mean_square).log10();
        let tol = 10.0 * (1.0 + 3.0 * (2.0 / (m * b.edof)).sqrt()).log10() + 1.5;
        println!(
            "{} Hz: simulated {mean:.3e}, predicted {:.3e} ({db:+.2} dB, tolerance ±{tol:.2} dB, ν = {:.1})",
            b.label, b.mean_square, b.edof
        );
        assert!(db.abs() < tol, "{} Hz: {db:+.2} dB", b.label);
        checked += 1;
    }
    assert!(checked >= 8, "{checked} bands");
}
