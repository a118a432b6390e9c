//! The prepared prediction path (`PreparedTrack` + `predict_prepared`, what the monitor runs per
//! passage) against the full `predict` (bit for bit) and against the 14×14 block system of the
//! coupled solve (an independent formulation, ≤ 1e-8).
use std::f64::consts::PI;
use std::path::Path;
use symtrack::model::pad::PadDamping;
use symtrack::model::pem::TrackMethod;
use symtrack::model::track::SpanModel;
use symtrack::predict::*;

fn paper(generator: bool) -> EngineInputs {
    symtrack::config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap()
    .build(Some(generator))
}

/// Bit-for-bit equality of two predictions: every f64 compared by its bits (NaN bands
/// included), strings and labels by value.
fn assert_bit_identical(a: &Prediction, b: &Prediction, what: &str) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.frequency_hz), bits(&b.frequency_hz), "{what}: grid");
    assert_eq!(a.psd.0.len(), b.psd.0.len());
    for ((na, pa), (nb, pb)) in a.psd.0.iter().zip(&b.psd.0) {
        assert_eq!(na, nb);
        assert_eq!(bits(pa), bits(pb), "{what}: psd {na}");
    }
    for ((na, pa), (_, pb)) in a.bands.mean_psd.0.iter().zip(&b.bands.mean_psd.0) {
        assert_eq!(bits(pa), bits(pb), "{what}: band mean {na}");
    }
    for ((na, pa), (_, pb)) in a.bands.rms.0.iter().zip(&b.bands.rms.0) {
        assert_eq!(bits(pa), bits(pb), "{what}: band rms {na}");
    }
    for ((na, ra), (_, rb)) in a.rms.0.iter().zip(&b.rms.0) {
        assert_eq!(ra.to_bits(), rb.to_bits(), "{what}: rms {na}");
    }
    for ((na, pa), (_, pb)) in a.peaks.0.iter().zip(&b.peaks.0) {
        let pk = |v: &[Peak]| {
            v.iter()
                .map(|p| (p.frequency_hz.to_bits(), p.psd.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(pk(pa), pk(pb), "{what}: peaks {na}");
    }
    assert_eq!(a.bands.label, b.bands.label);
    assert_eq!(bits(&a.bands.center_hz), bits(&b.bands.center_hz));
    assert_eq!(a.warnings, b.warnings, "{what}: warnings");
    assert_eq!(
        (
            a.schema,
            a.speed_mps.to_bits(),
            a.generator,
            &a.track_method
        ),
        (
            b.schema,
            b.speed_mps.to_bits(),
            b.generator,
            &b.track_method
        )
    );
    assert_eq!(
        a.hertz_stiffness_n_per_m.to_bits(),
        b.hertz_stiffness_n_per_m.to_bits()
    );
}

const GRID: FrequencyGrid = FrequencyGrid {
    fmin_hz: 0.5,
    fmax_hz: 2500.0,
    points: 512,
    log: true,
};

/// The prepared path must reproduce `predict` exactly (element and exact spans, the
/// latter through the batched 4-lane solve): it evaluates the same functions
/// on the same operands (receptances and condensation are speed-independent), so any
/// difference at all, even one ulp, would mean a speed-dependent quantity was cached or
/// frequencies were mismatched. Speeds span the monitor's accepted range.
#[test]
fn prepared_prediction_is_bit_identical_to_predict() {
    let speeds = [0.5, 13.9, 22.2, 41.7, 83.3, 150.0];
    for (generator, span_model) in [
        (false, SpanModel::Elements),
        (true, SpanModel::Elements),
        (false, SpanModel::Exact),
        (true, SpanModel::Exact),
    ] {
        let mut inputs = paper(generator);
        inputs.track.span_model = span_model;
        let prepared = PreparedTrack::new(&inputs, &GRID).unwrap();
        assert!(prepared.matches(&inputs, &GRID));
        for v in speeds {
            let a = predict(&inputs, v, &GRID, 1000.0).unwrap();
            let b = predict_prepared(&prepared, &inputs, v, &GRID, 1000.0).unwrap();
            assert_bit_identical(
                &a,
                &b,
                &format!("generator {generator}, {span_model:?} spans, {v} m/s"),
            );
        }
        // The irregularity is free too (the monitor switches class per track state).
        let mut other = inputs.clone();
        other.irregularity.spectrum = symtrack::model::irregularity::Spectrum::GermanHigh;
        assert!(prepared.matches(&other, &GRID));
        let a = predict(&other, 30.0, &GRID, 1000.0).unwrap();
        let b = predict_prepared(&prepared, &other, 30.0, &GRID, 1000.0).unwrap();
        assert_bit_identical(&a, &b, "German high irregularity");
    }
}

/// Same, over pad damping models (viscous is the paper's; undamped pads take the
/// limiting-absorption branch of the symplectic solver; causal) and the other track
/// methods: the finite-element rail (small grid, 50 spans — its cost) and the rigid rail.
/// A failing preparation gives the error `predict` gives.
#[test]
fn prepared_prediction_is_bit_identical_for_damping_models_and_track_methods() {
    let base = paper(true);
    let mut cases = Vec::new();
    for damping in [
        PadDamping::ViscousHysteretic {
            viscous_n_s_per_m: 0.0,
            loss_factor: 0.0,
        },
        PadDamping::ViscousHysteretic {
            viscous_n_s_per_m: 0.0,
            loss_factor: 0.25,
        },
        PadDamping::Causal,
    ] {
        let mut i = base.clone();
        i.track.pad.damping = damping;
        cases.push((format!("{damping:?}"), i, GRID));
    }
    let small = FrequencyGrid {
        fmin_hz: 1.0,
        fmax_hz: 2000.0,
        points: 48,
        log: true,
    };
    let mut fem = base.clone();
    fem.track_method = TrackMethod::Fem { spans: 30 };
    assert_eq!(
        PreparedTrack::new(&fem, &small).unwrap_err(),
        predict(&fem, 20.0, &small, 1000.0).unwrap_err(),
        "30 spans are shorter than the vehicle"
    );
    fem.track_method = TrackMethod::Fem { spans: 50 };
    cases.push(("fem".into(), fem, small));
    let mut rigid = base.clone();
    rigid.track_method = TrackMethod::Rigid;
    cases.push(("rigid".into(), rigid, GRID));
    for (name, inputs, grid) in cases {
        let prepared = PreparedTrack::new(&inputs, &grid).unwrap();
        for v in [8.0, 55.0, 120.0] {
            let a = predict(&inputs, v, &grid, 1000.0).unwrap();
            let b = predict_prepared(&prepared, &inputs, v, &grid, 1000.0).unwrap();
            assert_bit_identical(&a, &b, &format!("{name}, {v} m/s"));
        }
    }
}

/// A preparation for another track state (generator off), grid or method is detected
/// and `predict_prepared` falls back to the full prediction instead of mixing states.
#[test]
fn mismatched_preparation_falls_back_to_predict() {
    let off = paper(false);
    let on = paper(true);
    let prepared = PreparedTrack::new(&off, &GRID).unwrap();
    assert!(!prepared.matches(&on, &GRID));
    let other_grid = FrequencyGrid {
        points: 300,
        ..GRID
    };
    assert!(!prepared.matches(&off, &other_grid));
    let mut warm = on.clone();
    warm.track.pad.k0_n_per_m *= 0.8;
    assert!(!prepared.matches(&warm, &GRID));
    let a = predict(&on, 40.0, &GRID, 1000.0).unwrap();
    let b = predict_prepared(&prepared, &on, 40.0, &GRID, 1000.0).unwrap();
    assert_bit_identical(&a, &b, "fallback");
    let c = predict_prepared(&prepared, &on, 40.0, &other_grid, 1000.0).unwrap();
    assert_eq!(c.frequency_hz.len(), 300);
}

/// Independent reference for the prepared path: the rail-sensor and wheelset PSDs at a
/// few grid frequencies recomputed from the full 14×14 block system of docs/model.md, "Coupling equations"
/// ([`CoupledModel::solve_block`], no condensation, no caching) with receptances from a
/// model built at the passage speed. Tolerance 1e-8 relative on the PSD: the two solves
/// differ only by round-off (tests/pem.rs bounds the amplitudes at 1e-9, PSD ≈ 2×).
#[test]
fn prepared_prediction_matches_the_block_system() {
    let inputs = paper(true);
    let prepared = PreparedTrack::new(&inputs, &GRID).unwrap();
    for v in [15.0, 60.0, 110.0] {
        let pred = predict_prepared(&prepared, &inputs, v, &GRID, 1000.0).unwrap();
        let model = coupled_model(&inputs, v).unwrap();
        for i in (0..GRID.points).step_by(37) {
            let f = pred.frequency_hz[i];
            let (h, hs) = model.track_receptance(f).unwrap();
            let r = model.pseudo_excitation(f);
            let b = model.solve_block(f, &h, &hs, r).unwrap();
            let w4 = (2.0 * PI * f).powi(4);
            for (name, reference) in [
                ("rail_sensor_accel", w4 * b.rail_sensor.norm_sqr()),
                ("wheelset1_accel", w4 * b.vehicle[6].norm_sqr()),
                ("contact_force3", b.contact_force[2].norm_sqr()),
                ("car_body_bounce_accel", w4 * b.vehicle[0].norm_sqr()),
            ] {
                let got = pred.psd_of(name).unwrap()[i];
                let rel = (got - reference).abs() / reference;
                assert!(
                    rel <= 1e-8,
                    "{name} at {f} Hz, {v} m/s: {got} vs {reference}"
                );
            }
        }
    }
}
