//! Fixed wayside sensor: the pass-by prediction (`symtrack::predict::wayside`) against
//! independent references — the finite-element rail (static pulses), the vehicle-frame
//! prediction (stationary limit, a different receptance computation), and an ensemble of
//! Gaussian realisations synthesised from the same evolutionary model (plumbing: it checks the
//! Welch expectation and the variance derivation, not the physics of the model).

use symtrack::model::fem::FiniteTrack;
use symtrack::model::linalg::C64;
use symtrack::predict::wayside::{
    self, PreparedSensor, SensorSettings, WaysideSensor, WaysideSettings,
};
use symtrack::predict::{EngineInputs, FrequencyGrid, PreparedTrack, predict};
use symtrack::spectra::{QualityConfig, WelchConfig, welch};

fn paper_inputs() -> EngineInputs {
    let p = symtrack::config::load("config/paper.yaml".as_ref(), &[]).unwrap();
    p.build(None)
}

fn sensor(frac: f64) -> WaysideSensor {
    WaysideSensor {
        id: "rail_z_test".into(),
        chainage_m: 1000.0,
        span_fraction: frac,
    }
}

/// Static pulse: the static influence line H(X_s, X; 0) of the prepared sensor against a
/// 400-span finite-element rail solved directly at 0 Hz (independent solver; its free ends are
/// 86 m away, where the static line has decayed by e^{-90}). On the table's nodes both are the
/// exact static solution of the same Hermite rail; observed agreement 1.6e-6 of the peak for
/// sensors over a support and at mid-span, 1.4e-5 at 0.3 of the span (where the supports are
/// off the table grid; the cause of this small excess is not identified), tolerance 3e-5 —
/// far below any physical effect; off the nodes the table is linear between nodes 6.7 mm apart, whose error is
/// ≤ h²/8·max|H''| ≈ 1e-5 of the peak (tolerance 3e-5). The curvature that drives the pulse
/// acceleration v²Q·H'' is checked against the finite-element line's central difference
/// (h = 1 mm, nodes at the three points) to 2e-3 of its peak (linear interpolation across the
/// one node interval that holds a support kink).
#[test]
fn quasi_static_pulse_matches_the_finite_element_rail() {
    let inputs = paper_inputs();
    let l = inputs.track.spacing_m;
    for frac in [0.0, 0.5, 0.3] {
        let s = sensor(frac);
        let grid = FrequencyGrid {
            fmin_hz: 10.0,
            fmax_hz: 20.0,
            points: 2,
            log: false,
        };
        let ps = PreparedSensor::new(&inputs.track, &s, &grid, &SensorSettings::default()).unwrap();
        let xs = s.position_m(l);
        let dxs = l / 64.0;
        let node_x: Vec<f64> = (-300..=300).step_by(7).map(|i| i as f64 * dxs).collect();
        let off_x: Vec<f64> = (-60..=60).map(|i| i as f64 * 0.0813 + 0.0031).collect();
        let mut pts = vec![xs];
        pts.extend(node_x.iter().chain(&off_x).map(|x| xs + x));
        let fe = FiniteTrack::new(&inputs.track, &pts, 400).unwrap();
        let h = fe.receptance(0.0, &[0]).unwrap();
        let peak = h[(0, 0)].re;
        let worst = node_x
            .iter()
            .enumerate()
            .map(|(i, x)| (ps.static_receptance_at(*x) - h[(1 + i, 0)].re).abs() / peak)
            .fold(0.0, f64::max);
        eprintln!("frac {frac}: static line on the nodes within {worst:.2e} of the peak");
        assert!(worst < 3e-5, "frac {frac}: {worst:e}");
        for (i, x) in off_x.iter().enumerate() {
            let d = (ps.static_receptance_at(*x) - h[(1 + node_x.len() + i, 0)].re).abs() / peak;
            assert!(d < 3e-5, "frac {frac}, x = {x}: {d:e}");
        }
        // Curvature.
        let hh = 1e-3;
        let cx: Vec<f64> = (-40..=40).map(|i| i as f64 * 0.0577 + 0.0011).collect();
        let mut cp = vec![xs];
        for x in &cx {
            cp.extend([xs + x - hh, xs + x, xs + x + hh]);
        }
        let fe = FiniteTrack::new(&inputs.track, &cp, 400).unwrap();
        let h = fe.receptance(0.0, &[0]).unwrap();
        let curv: Vec<f64> = (0..cx.len())
            .map(|i| {
                (h[(1 + 3 * i, 0)].re - 2.0 * h[(2 + 3 * i, 0)].re + h[(3 + 3 * i, 0)].re)
                    / (hh * hh)
            })
            .collect();
        let cpeak = curv.iter().map(|c| c.abs()).fold(0.0, f64::max);
        for (x, c) in cx.iter().zip(&curv) {
            let d = (ps.static_curvature_at(*x) - c).abs() / cpeak;
            assert!(d < 2e-3, "frac {frac}, curvature at x = {x}: {d:e}");
        }
    }
}

/// Stationary limit (limit case, different receptance computation): at a grid time where
/// wheel 1 sits at the frozen support phase, the evolutionary PSD |ã(f, t)|² must equal the
/// vehicle-frame rail PSD `rail_sensor_accel` with the sensor offset X_s − X_1(t) — the same
/// contact forces, but the receptances come from the 5-point vehicle chain there and from the
/// sensor's influence-line table (f32 storage, 4-point Lagrange for the off-grid wheels 2–4)
/// here. Tolerance 2 % of the PSD up to 1 kHz: the Lagrange error at 16 points per span is
/// ≤ (k·dx)⁴/24 ≈ 0.5 % in amplitude at 1 kHz (k the bending wavenumber, k·dx ≈ 0.6).
#[test]
fn stationary_limit_matches_the_vehicle_frame_rail_psd() {
    let inputs = paper_inputs();
    let l = inputs.track.spacing_m;
    let grid = FrequencyGrid {
        fmin_hz: 5.0,
        fmax_hz: 1000.0,
        points: 40,
        log: true,
    };
    let s = sensor(0.5);
    let ps = PreparedSensor::new(&inputs.track, &s, &grid, &SensorSettings::default()).unwrap();
    let pt = PreparedTrack::new(&inputs, &grid).unwrap();
    let v = 80.0 / 3.6;
    let mut set = WaysideSettings::new(12_800.0);
    set.time_samples_per_span = 16;
    set.parametric = false;
    let pred = wayside::predict(&pt, &ps, &inputs, v, &set).unwrap();
    let xs = s.position_m(l);
    let map = &pred.evolutionary;
    let mut checked = 0;
    for (m, t) in map.time_s.iter().enumerate() {
        let x1 = xs + v * t; // wheel 1 absolute position
        let phase = x1.rem_euclid(l);
        if (phase - inputs.contact_phase_m).abs() > 1e-6 * l
            && (phase - inputs.contact_phase_m).abs() < l * (1.0 - 1e-6)
        {
            continue;
        }
        let offset = xs - x1;
        if !(-20.0..=6.0).contains(&offset) {
            continue;
        }
        let mut vf = inputs.clone();
        vf.sensor_offset_m = offset;
        let p = predict(&vf, v, &grid, 1000.0).unwrap();
        let reference = p.psd_of("rail_sensor_accel").unwrap();
        for (fi, r) in reference.iter().enumerate() {
            let got = map.at_frequency(fi)[m];
            assert!(
                (got / r - 1.0).abs() < 0.02,
                "offset {offset:.3} m, {:.1} Hz: {got:e} vs {r:e}",
                grid.frequencies()[fi]
            );
        }
        checked += 1;
    }
    assert!(checked >= 40, "only {checked} matching times");
}

/// The expected Welch estimate against a brute-force ensemble (plumbing: the realisations are
/// drawn from the same evolutionary model, a(t) = Σ_g Re(ã(f_g, t) Z_g e^{iω_g t}) with
/// complex Gaussian Z_g, E|Z_g|² = 2Δf, plus the predicted quasi-static record). It checks the
/// window-weighted expectation, the absence of a cross term and the non-stationary variance.
///
/// 200 passages at 80 km/h, f_s = 2560 Hz, Hann 1024 with 50 % overlap (Δf = 2.5 Hz), random
/// part synthesised on 80–450 Hz at 0.25 Hz, bands 125–315 Hz (≥ 30 Hz inside the synthesised
/// range, so leakage and modulation spreading at its edges stay outside). Tolerances:
/// * band means within 3 standard errors of the ensemble mean plus 0.25 dB (the window-weighted
///   form neglects the modulation spreading, ≤ 0.2 dB above 40 Hz in the literature check);
/// * the ensemble EDOF 2·mean²/var within [0.7, 1.45] of the predicted EDOF (a variance from 200
///   draws of a χ²-like variable with ν ≈ 5–30 has a relative standard error of ≈ 12 %; 3σ);
/// * at 90 % confidence the fraction of passages outside the bounds, pooled over the bands, in
///   [5 %, 16 %] (binomial standard error 0.95 % for 1000 draws, widened for the correlation
///   of neighbouring bands).
#[test]
fn expected_welch_matches_an_ensemble_of_gaussian_realisations() {
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;
    let inputs = paper_inputs();
    let grid = FrequencyGrid {
        fmin_hz: 80.0,
        fmax_hz: 450.0,
        points: 1481,
        log: false,
    };
    let df_g: f64 = 0.25;
    let s = sensor(0.5);
    let ps = PreparedSensor::new(&inputs.track, &s, &grid, &SensorSettings::default()).unwrap();
    let pt = PreparedTrack::new(&inputs, &grid).unwrap();
    let v = 80.0 / 3.6;
    let fs = 2560.0;
    let mut set = WaysideSettings::new(fs);
    set.welch = WelchConfig {
        segment_len: 1024,
        ..WelchConfig::default()
    };
    set.band_range_hz = (110.0, 360.0);
    set.confidence = 0.9;
    set.parametric = false;
    let pred = wayside::predict(&pt, &ps, &inputs, v, &set).unwrap();
    assert_eq!(pred.bands.len(), 5, "bands 125 … 315 Hz");
    // Complex pseudo responses ã(f_g, t_n) at every sample.
    let offsets = inputs.vehicle.wheel_offsets_m();
    let freq = grid.frequencies();
    let n = pred.interval.samples;
    let t0 = pred.interval.start_s;
    let mut amp: Vec<Vec<C64>> = Vec::with_capacity(freq.len());
    for (fi, c) in pt.condensed().iter().enumerate() {
        let f = freq[fi];
        let r =
            symtrack::model::pem::pseudo_excitation(&inputs.vehicle, &inputs.irregularity, v, f);
        let p = c.solve(r).unwrap().contact_force;
        let w = 2.0 * std::f64::consts::PI * f;
        amp.push(
            (0..n)
                .map(|i| {
                    let t = t0 + i as f64 / fs;
                    let a: C64 = (0..4)
                        .map(|j| ps.receptance_at(fi, v * t - (offsets[0] - offsets[j])) * p[j])
                        .sum();
                    -a * (w * w) * C64::from_polar(1.0, w * t)
                })
                .collect(),
        );
    }
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let passages = 200;
    let nb = pred.bands.len();
    let mut values = vec![Vec::with_capacity(passages); nb];
    let bands: Vec<_> = pred
        .bands
        .iter()
        .map(|b| symtrack::spectra::Band {
            index: 0,
            center_hz: b.center_hz,
            lower_hz: b.lower_hz,
            upper_hz: b.upper_hz,
            label: b.label.clone(),
        })
        .collect();
    for _ in 0..passages {
        let mut x = pred.quasi_static_accel_mps2.clone();
        for a in &amp {
            let z = C64::new(rng.sample(StandardNormal), rng.sample(StandardNormal)) * df_g.sqrt();
            for (xi, ai) in x.iter_mut().zip(a) {
                *xi += (ai * z).re;
            }
        }
        let est = welch(&x, fs, &set.welch, &QualityConfig::default()).unwrap();
        for (b, band) in bands.iter().enumerate() {
            values[b].push(est.band_estimate_for(band.clone()).mean_square);
        }
    }
    let mut outside = 0usize;
    for (b, band) in pred.bands.iter().enumerate() {
        let vals = &values[b];
        let mean = vals.iter().sum::<f64>() / passages as f64;
        let var = vals.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (passages - 1) as f64;
        let se = (var / passages as f64).sqrt();
        let tol = 3.0 * se + mean * (10f64.powf(0.025) - 1.0);
        assert!(
            (mean - band.mean_square).abs() < tol,
            "{} Hz: ensemble {mean:e} ± {se:e}, predicted {:e}",
            band.label,
            band.mean_square
        );
        let nu_ens = 2.0 * mean * mean / var;
        eprintln!(
            "{} Hz: ensemble {mean:.4e} ± {se:.2e}, predicted {:.4e} ({:+.2} dB); EDOF ensemble {nu_ens:.1}, predicted {:.1}, stationary {:.1}",
            band.label,
            band.mean_square,
            10.0 * (band.mean_square / mean).log10(),
            band.edof,
            band.stationary_edof
        );
        let ratio = nu_ens / band.edof;
        assert!(
            (0.7..=1.45).contains(&ratio),
            "{} Hz: ensemble EDOF {nu_ens:.1}, predicted {:.1} (stationary {:.1})",
            band.label,
            band.edof,
            band.stationary_edof
        );
        outside += vals
            .iter()
            .filter(|x| **x < band.lower_mean_square || **x > band.upper_mean_square)
            .count();
    }
    let frac = outside as f64 / (passages * nb) as f64;
    assert!(
        (0.05..=0.16).contains(&frac),
        "outside the 90 % bounds: {frac}"
    );
}

/// Bad settings give a clear error naming the field, never a panic.
#[test]
fn bad_settings_are_rejected_with_the_field_named() {
    let inputs = paper_inputs();
    let grid = FrequencyGrid {
        fmin_hz: 10.0,
        fmax_hz: 100.0,
        points: 8,
        log: true,
    };
    for (frac, want) in [
        (1.0, "span_fraction"),
        (-0.1, "span_fraction"),
        (f64::NAN, "span_fraction"),
    ] {
        let e = PreparedSensor::new(
            &inputs.track,
            &sensor(frac),
            &grid,
            &SensorSettings::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains(want), "{e}");
    }
    let bad = SensorSettings {
        points_per_span: 2,
        ..SensorSettings::default()
    };
    let e = PreparedSensor::new(&inputs.track, &sensor(0.5), &grid, &bad).unwrap_err();
    assert!(e.to_string().contains("points_per_span"), "{e}");
    let ps = PreparedSensor::new(
        &inputs.track,
        &sensor(0.5),
        &grid,
        &SensorSettings::default(),
    )
    .unwrap();
    let pt = PreparedTrack::new(&inputs, &grid).unwrap();
    for (v, set, want) in [
        (-1.0, WaysideSettings::new(12_800.0), "speed_mps"),
        (20.0, WaysideSettings::new(1.0), "sample_rate_hz"),
        (
            20.0,
            {
                let mut s = WaysideSettings::new(12_800.0);
                s.time_samples_per_span = 3;
                s
            },
            "time_samples_per_span",
        ),
        (
            20.0,
            {
                let mut s = WaysideSettings::new(12_800.0);
                s.interval.lead_m = f64::INFINITY;
                s
            },
            "lead_m",
        ),
    ] {
        let e = wayside::predict(&pt, &ps, &inputs, v, &set).unwrap_err();
        assert!(e.to_string().contains(want), "{e}");
    }
    // A record shorter than one segment.
    let mut s = WaysideSettings::new(12_800.0);
    s.welch.segment_len = 1 << 20;
    let e = wayside::predict(&pt, &ps, &inputs, 20.0, &s).unwrap_err();
    assert!(
        e.to_string().contains("fewer than one Welch segment"),
        "{e}"
    );
    // A prepared track on another grid.
    let other = PreparedTrack::new(&inputs, &FrequencyGrid { points: 9, ..grid }).unwrap();
    assert!(matches!(
        wayside::predict(&other, &ps, &inputs, 20.0, &WaysideSettings::new(12_800.0)),
        Err(wayside::WaysideError::GridMismatch)
    ));
}

/// The wayside section of the parameter file: keys validated with the key path named.
#[test]
fn wayside_config_keys_are_validated() {
    let base = ["wayside.sensors={rail_z_1: {chainage_m: 100.0, span_fraction: 0.5}}".to_string()];
    let p = symtrack::config::load("config/paper.yaml".as_ref(), &base).unwrap();
    let s = p.params.wayside.sensor("rail_z_1").unwrap();
    assert_eq!(s.span_fraction, 0.5);
    let set = p.wayside_settings("rail_z_1").unwrap();
    assert_eq!(set.sample_rate_hz, 12_800.0);
    assert_eq!(set.welch, p.params.monitoring.welch);
    for (o, want) in [
        (
            "wayside.sensors={rail_z_1: {chainage_m: 100.0, span_fraction: 1.5}}",
            "wayside.sensors.rail_z_1.span_fraction = 1.5",
        ),
        (
            "wayside.sensors={rail_z_1: {chainage_m: 100.0, span_fraction: 0.2, sample_rate_hz: 5}}",
            "wayside.sensors.rail_z_1.sample_rate_hz = 5",
        ),
        (
            "wayside.sensors={rail_z_1: {chainage_m: 100.0, span_fraction: 0.2, lead_m: -1}}",
            "wayside.sensors.rail_z_1.lead_m = -1",
        ),
        ("wayside.truncation_db=5", "wayside.truncation_db = 5"),
        (
            "wayside.time_samples_per_span=5",
            "wayside.time_samples_per_span = 5",
        ),
    ] {
        let e = symtrack::config::load("config/paper.yaml".as_ref(), &[o.to_string()]).unwrap_err();
        assert!(e.to_string().contains(want), "{o}: {e}");
    }
    let e = symtrack::config::load(
        "config/paper.yaml".as_ref(),
        &["wayside.sensors={rail_z_1: {chainage_m: 1, span_fraction: 0.5, typo: 1}}".to_string()],
    )
    .unwrap_err();
    assert!(e.to_string().contains("typo"), "{e}");
}
