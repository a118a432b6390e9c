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

/// The fast per-passage path (phase factors from the polynomial `lanes::sin_cos` on four
/// frequencies at a time, all responses side by side, the one-pass summary) against the
/// straightforward one (`predict_prepared_reference`: libm's `sin_cos` per wheel, each
/// response and each summary on its own with the public functions), paper set, element and
/// exact spans, speeds over the monitor's range (0.5 m/s gives phases up to ≈ 5e5 rad).
/// The phase factors differ by ≤ 2 ulps (tests/pem.rs), so a response y = Σ R_j r̃_j
/// differs by ≤ 2ε Σ|R_j r̃_j| and its PSD by ≤ 4ε (Σ_j |R_j r̃_j|)² (× ω⁴) plus the rounding
/// of the sums and the square: checked to 2e-15 of that cancellation-free scale (measured
/// worst 7.5e-16) and to 1e-12 relative to the PSD itself (measured worst 8e-14, where the
/// wheels' contributions cancel most); peaks (same frequencies), RMS and bands are sums of
/// non-negative terms, checked to 1e-12 relative.
#[test]
fn fast_per_passage_path_matches_the_libm_reference() {
    use symtrack::model::pem::pseudo_excitation;
    for span_model in [SpanModel::Elements, SpanModel::Exact] {
        let mut inputs = paper(true);
        inputs.track.span_model = span_model;
        let prepared = PreparedTrack::new(&inputs, &GRID).unwrap();
        for v in [0.5, 13.9, 41.7, 150.0] {
            let a = predict_prepared(&prepared, &inputs, v, &GRID, 1000.0).unwrap();
            let b = predict_prepared_reference(&prepared, &inputs, v, &GRID, 1000.0).unwrap();
            let what = format!("{span_model:?} spans, {v} m/s");
            let mut worst_scaled: f64 = 0.0;
            let mut worst_rel: f64 = 0.0;
            for (i, c) in prepared.condensed().iter().enumerate() {
                let r = pseudo_excitation(&inputs.vehicle, &inputs.irregularity, v, c.freq_hz);
                let m = c.response_matrix();
                let w4 = (2.0 * PI * c.freq_hz).powi(4);
                for (o, ((name, pa), (_, pb))) in a.psd.0.iter().zip(&b.psd.0).enumerate() {
                    let scale: f64 = m[o].iter().zip(&r).map(|(x, y)| (x * y).norm()).sum();
                    let scale = scale * scale * if o < 15 { w4 } else { 1.0 };
                    let d = (pa[i] - pb[i]).abs();
                    worst_scaled = worst_scaled.max(d / scale);
                    worst_rel = worst_rel.max(d / pb[i]);
                    assert!(
                        d <= 2e-15 * scale && d <= 1e-12 * pb[i],
                        "{what}: psd {name} at {} Hz",
                        c.freq_hz
                    );
                }
            }
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.abs();
            for ((name, ra), (_, rb)) in a.rms.0.iter().zip(&b.rms.0) {
                assert!(close(*ra, *rb), "{what}: rms {name}");
            }
            for ((name, pa), (_, pb)) in a.bands.rms.0.iter().zip(&b.bands.rms.0) {
                for (x, y) in pa.iter().zip(pb) {
                    assert!(close(*x, *y), "{what}: band rms {name}");
                }
            }
            for ((name, pa), (_, pb)) in a.peaks.0.iter().zip(&b.peaks.0) {
                assert_eq!(pa.len(), pb.len(), "{what}: peaks {name}");
                for (x, y) in pa.iter().zip(pb) {
                    assert_eq!(x.frequency_hz, y.frequency_hz, "{what}: peaks {name}");
                    assert!(close(x.psd, y.psd), "{what}: peaks {name}");
                }
            }
            eprintln!(
                "{what}: worst PSD difference {worst_scaled:.1e} of the scale, {worst_rel:.1e} relative"
            );
        }
    }
}

/// The one-pass summary (all responses side by side) equals the straightforward summary
/// of the PSDs it reports bit for bit: peaks by `find_peaks`, RMS by `trapezoid`, band mean
/// squares by `band_mean_square_on_increasing_grid` per response — same terms in the same
/// order, so any difference at all is a wrong index, order or band edge.
#[test]
fn fast_summary_equals_the_reference_bit_for_bit() {
    use symtrack::spectra::bands::band_mean_square_on_increasing_grid;
    use symtrack::spectra::{BandKind, bands_between};
    let mut inputs = paper(true);
    inputs.track.span_model = SpanModel::Exact;
    let prepared = PreparedTrack::new(&inputs, &GRID).unwrap();
    for v in [13.9, 83.3] {
        let p = predict_prepared(&prepared, &inputs, v, &GRID, 1000.0).unwrap();
        let f = &p.frequency_hz;
        let bands: Vec<_> = bands_between(BandKind::ThirdOctave, f[0], f[f.len() - 1])
            .into_iter()
            .filter(|b| {
                f.iter()
                    .filter(|x| **x >= b.lower_hz && **x <= b.upper_hz)
                    .count()
                    >= 2
            })
            .collect();
        assert_eq!(
            p.bands.label,
            bands.iter().map(|b| b.label.clone()).collect::<Vec<_>>()
        );
        for (o, (name, psd)) in p.psd.0.iter().enumerate() {
            let peaks = find_peaks(f, psd, PEAKS_PER_OUTPUT);
            let bits = |v: &[Peak]| {
                v.iter()
                    .map(|q| (q.frequency_hz.to_bits(), q.psd.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&p.peaks.0[o].1), bits(&peaks), "peaks {name}");
            assert_eq!(
                p.rms.0[o].1.to_bits(),
                trapezoid(f, psd).sqrt().to_bits(),
                "rms {name}"
            );
            for (k, b) in bands.iter().enumerate() {
                let ms = band_mean_square_on_increasing_grid(f, psd, b).unwrap_or(f64::NAN);
                assert_eq!(
                    p.bands.rms.0[o].1[k].to_bits(),
                    ms.sqrt().to_bits(),
                    "band {} {name}",
                    b.label
                );
                let mean = ms / (b.upper_hz - b.lower_hz);
                assert_eq!(
                    p.bands.mean_psd.0[o].1[k].to_bits(),
                    mean.to_bits(),
                    "band {} {name}",
                    b.label
                );
            }
        }
    }
}
