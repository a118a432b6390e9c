use super::*;

fn paper() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")).unwrap()
}

fn err(overrides: &[&str]) -> ConfigError {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    load_str(&paper(), &o, Path::new(".")).unwrap_err()
}

#[test]
fn paper_file_loads_and_builds() {
    let p = load_str(&paper(), &[], Path::new(".")).unwrap();
    let e = p.build(None);
    assert!(e.track.generator.is_none());
    assert!(p.build(Some(true)).track.generator.is_some());
    assert!((e.hertz_n_per_m / 1.189e9 - 1.0).abs() < 5e-4);
    assert_eq!(
        e.vehicle.car_body_mass_kg, 19000.0,
        "full vehicle halved per rail"
    );
    assert!((e.contact_phase_m - 0.2142).abs() < 1e-12);
}

#[test]
fn errors_name_key_value_and_range() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["track.pad.k0_n_per_m=-1"],
            "track.pad.k0_n_per_m = -1: must be > 0 (N/m)",
        ),
        (&["vehicle.speed_mps=0"], "vehicle.speed_mps = 0"),
        (&["track.pad.f0_hz=0"], "track.pad.f0_hz = 0: must be > 0"),
        (
            &["irregularity.grade=7"],
            "irregularity.grade = 7: AAR grade must be an integer in [1, 6]",
        ),
        (
            &["analysis.fmin_hz=2000"],
            "analysis.fmin_hz = 2000: must be < analysis.fmax_hz",
        ),
        (
            &["vehicle.bogie_mass_kg=.nan"],
            "vehicle.bogie_mass_kg = NaN: must be a finite number",
        ),
        (
            &["track.support_spacing_m=.inf"],
            "track.support_spacing_m = inf: must be a finite number",
        ),
        (
            &["vehicle.wheelset_mass_kg=0"],
            "vehicle.wheelset_mass_kg = 0: must be > 0 (kg)",
        ),
        (
            &["track.calibration.derived_spacing_m=0.5"],
            "track.calibration.derived_spacing_m = 0.5",
        ),
        (
            &["track.pad.bogus=1"],
            "track.pad.bogus: unknown field `bogus`, expected one of `k0_n_per_m`",
        ),
        (
            &["vehicle.speed_mps=fast"],
            "vehicle.speed_mps: invalid type",
        ),
    ];
    for (o, expected) in cases {
        let msg = err(o).to_string();
        assert!(
            msg.starts_with(expected),
            "{o:?}: got '{msg}', expected '{expected}…'"
        );
    }
}

#[test]
fn missing_key_is_reported_with_its_section() {
    let text = paper().replace(
        "      wheelset_mass_kg: 1500.0               # kg; assumed: same data\n",
        "",
    );
    let msg = load_str(&text, &[], Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with("vehicle: missing field `wheelset_mass_kg`"),
        "{msg}"
    );
}

#[test]
fn calibration_recomputes_the_spacing() {
    // Changing K0 without re-deriving the spacing is refused.
    let msg = err(&["track.pad.k0_n_per_m=2.0e7"]).to_string();
    assert!(
        msg.starts_with("track.calibration.derived_spacing_m = 0.4284: disagrees"),
        "{msg}"
    );
    // Switching the calibration off allows it.
    let o = [
        "track.pad.k0_n_per_m=2.0e7".to_string(),
        "track.calibration.method=none".to_string(),
    ];
    assert!(load_str(&paper(), &o, Path::new(".")).is_ok());
}

#[test]
fn override_of_a_valid_value_is_applied() {
    let o = ["vehicle.speed_mps=30".to_string()];
    let p = load_str(&paper(), &o, Path::new(".")).unwrap();
    assert_eq!(p.params.vehicle.speed_mps, 30.0);
}

#[test]
fn table_spectrum_loads_wavelength_csv_and_rejects_bad_rows() {
    let dir = std::env::temp_dir().join(format!("symtrack-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("rough.csv");
    // Wavelength (m) vs PSD in mm²/(1/m): converted to n = 1/λ and m²/(1/m), sorted by n.
    std::fs::write(
        &csv,
        "wavelength_m,psd_mm2_per_inv_m\n100,1000\n10,10\n1,0.1\n",
    )
    .unwrap();
    let o = |f: &str| {
        vec![
            "irregularity.spectrum=table".to_string(),
            format!(
                "irregularity.table={{file: {f}, abscissa: wavelength_m, psd_unit: mm2_per_inv_m}}"
            ),
        ]
    };
    let p = load_str(&paper(), &o(csv.to_str().unwrap()), Path::new(".")).unwrap();
    let (n, s) = p.table.clone().unwrap();
    assert_eq!(n, vec![0.01, 0.1, 1.0]);
    assert!((s[0] - 1e-3).abs() < 1e-15 && (s[2] - 1e-7).abs() < 1e-19);
    let e = p.build(None);
    // Inside the table: S_r(f) = S(f/v)/v exactly at a node (n = 0.1 ⇒ f = 0.1 v).
    let v = e.speed_mps;
    assert!((e.irregularity.temporal_psd(0.1 * v, v) - 1e-5 / v).abs() < 1e-18);
    std::fs::write(&csv, "wavelength_m,psd\n100,1000\n10,-5\n").unwrap();
    let err = load_str(&paper(), &o(csv.to_str().unwrap()), Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("rough.csv:3 = 10,-5: both columns must be finite and > 0"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `track.span_model` selects the rail representation within a span (default: the paper's
/// element chain), and the exact span agrees with the 7-element chain on the paper set: every
/// PSD within 1e-3 relative over 1–1200 Hz. The two are independent discretisations of the
/// same beam (closed-form dynamic stiffness vs Hermite elements); the element chain's error
/// at 1.2 kHz with 61 mm elements is expected below 1e-3 (measured worst 5.3e-4, car body
/// bounce; rail 4.3e-5).
#[test]
fn span_model_is_selectable_and_exact_spans_agree_with_the_element_chain() {
    use crate::model::track::SpanModel;
    use crate::predict::{FrequencyGrid, predict};
    let el = load_str(&paper(), &[], Path::new(".")).unwrap().build(None);
    let o = vec!["track.span_model=exact".to_string()];
    let ex = load_str(&paper(), &o, Path::new(".")).unwrap().build(None);
    assert_eq!(el.track.span_model, SpanModel::Elements);
    assert_eq!(ex.track.span_model, SpanModel::Exact);
    let grid = FrequencyGrid {
        fmin_hz: 1.0,
        fmax_hz: 1200.0,
        points: 400,
        log: true,
    };
    let a = predict(&el, el.speed_mps, &grid, 2000.0).unwrap();
    let b = predict(&ex, ex.speed_mps, &grid, 2000.0).unwrap();
    for (name, x) in &a.psd.0 {
        let y = b.psd.get(name).unwrap();
        let worst = x
            .iter()
            .zip(y)
            .map(|(u, v)| (u / v - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "{name}: {worst:e}");
    }
    assert!(
        err(&["track.span_model=spectral"])
            .to_string()
            .contains("track.span_model")
    );
}

fn loaded(overrides: &[&str]) -> LoadedParams {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    load_str(&paper(), &o, Path::new(".")).unwrap()
}

/// A sensor under `wayside.sensors` is a fixed sensor for the monitor (pass-by prediction on
/// the analysis grid, its interval and rate); one that is not, or has `frame: vehicle`, keeps
/// the vehicle-frame path, and the warning says which rule applied.
#[test]
fn monitor_judges_configured_wayside_sensors_with_the_pass_by_prediction() {
    let sensors = vec!["rail_z_1".to_string(), "rail_z_2".to_string()];
    let p =
        loaded(&["wayside.sensors.rail_z_1={chainage_m: 10.0, span_fraction: 0.5, lead_m: 3.0}"]);
    let cfg = p.monitor_config(sensors.clone());
    assert_eq!(cfg.wayside.keys().collect::<Vec<_>>(), ["rail_z_1"]);
    let w = &cfg.wayside["rail_z_1"];
    assert_eq!(
        (
            w.sensor.span_fraction,
            w.interval.lead_m,
            w.interval.trail_m,
            w.sample_rate_hz
        ),
        (0.5, 3.0, 4.0, 12_800.0)
    );
    assert_eq!(
        (cfg.wayside_grid.points, cfg.wayside_grid.log),
        (2400, false),
        "analysis grid"
    );
    let notes = p.frame_warnings(&sensors);
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].starts_with("sensor rail_z_2: not under wayside.sensors")
            && notes[0].contains("vehicle-frame prediction rail_sensor_accel"),
        "{}",
        notes[0]
    );

    let v = loaded(&[
        "wayside.sensors.rail_z_1={chainage_m: 10.0, span_fraction: 0.5}",
        "wayside.sensors.rail_z_1.frame=vehicle",
    ]);
    assert!(v.monitor_config(sensors.clone()).wayside.is_empty());
    assert!(v.frame_warnings(&sensors)[0].contains("frame = vehicle"));
}

#[test]
fn wayside_frame_must_be_wayside_or_vehicle() {
    let e = err(&[
        "wayside.sensors.rail_z_1={chainage_m: 10.0, span_fraction: 0.5}",
        "wayside.sensors.rail_z_1.frame=train",
    ])
    .to_string();
    assert!(
        e.contains("frame") && e.contains("wayside") && e.contains("vehicle") && !e.contains('\n'),
        "{e}"
    );
}

/// `load_layered`: a later file overrides the earlier key by key (only the keys it names),
/// a third file overrides the second, `--set` overrides all files, and a bad value in an
/// overlay is reported with its key path like any other.
#[test]
fn later_parameter_files_override_earlier_ones() {
    let dir = std::env::temp_dir().join(format!("symtrack_layered_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let paper = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml"));
    let site = dir.join("site.yaml");
    std::fs::write(
        &site,
        "symtrack:\n  ros__parameters:\n    track:\n      calibration:\n        method: none\n      pad:\n        k0_n_per_m: 1.3e7\n      generator:\n        enabled: true\n",
    )
    .unwrap();
    let later = dir.join("later.yaml");
    std::fs::write(
        &later,
        "symtrack:\n  ros__parameters:\n    track:\n      pad:\n        k0_n_per_m: 1.2e7\n",
    )
    .unwrap();
    let base = load(&paper, &[]).unwrap();
    let l = load_layered(&[paper.clone(), site.clone()], &[]).unwrap();
    assert_eq!(l.params.track.pad.k0_n_per_m, 1.3e7);
    assert!(l.params.track.generator.enabled);
    assert_eq!(l.params.track.pad.exponent, base.params.track.pad.exponent);
    assert_eq!(
        l.params.track.support_spacing_m,
        base.params.track.support_spacing_m
    );
    assert_eq!(l.params.vehicle, base.params.vehicle);
    let l = load_layered(&[paper.clone(), site.clone(), later.clone()], &[]).unwrap();
    assert_eq!(l.params.track.pad.k0_n_per_m, 1.2e7);
    assert!(l.params.track.generator.enabled);
    let l = load_layered(
        &[paper.clone(), site.clone()],
        &["track.pad.k0_n_per_m=1.1e7".to_string()],
    )
    .unwrap();
    assert_eq!(l.params.track.pad.k0_n_per_m, 1.1e7);
    std::fs::write(
        &later,
        "symtrack:\n  ros__parameters:\n    track:\n      pad:\n        k0_n_per_m: -1.0\n",
    )
    .unwrap();
    let e = load_layered(&[paper, later], &[]).unwrap_err().to_string();
    assert!(e.contains("track.pad.k0_n_per_m"), "{e}");
    assert!(load_layered(&[], &[]).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The simulator places configured fixed sensors where their chainage and span fraction say
/// (hand-computed positions on a 0.6 m support grid: the lowest chainage at 0.5·0.6 = 0.3 m,
/// one 0.3 m further over the next support at 0.6 m, one 1.5 spans on at 1.2 m after snapping a
/// 4 cm disagreement to its fraction, with a note), and a rate they share becomes the
/// simulator's default.
#[test]
fn simulation_points_follow_chainage_and_span_fraction() {
    let p = loaded(&[
        "wayside.sensors.b={chainage_m: 100.3, span_fraction: 0.0, sample_rate_hz: 5120.0}",
        "wayside.sensors.a={chainage_m: 100.0, span_fraction: 0.5, sample_rate_hz: 5120.0}",
        "wayside.sensors.c={chainage_m: 100.94, span_fraction: 0.0, sample_rate_hz: 5120.0}",
    ]);
    let (points, notes) = p.params.wayside.simulation_points(0.6);
    let got: Vec<(&str, f64)> = points
        .iter()
        .map(|s| (s.id.as_str(), s.position_m))
        .collect();
    assert_eq!(got.len(), 3);
    for ((id, x), (want_id, want_x)) in got.iter().zip([("a", 0.3), ("b", 0.6), ("c", 1.2)]) {
        assert_eq!(*id, want_id);
        assert!((x - want_x).abs() < 1e-9, "{id}: {x} m, want {want_x} m");
    }
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].starts_with("sensor c:") && notes[0].contains("+0.040 m"),
        "{}",
        notes[0]
    );
    assert_eq!(p.params.wayside.common_sample_rate_hz(), Some(5120.0));
    let mixed = loaded(&[
        "wayside.sensors.a={chainage_m: 1.0, span_fraction: 0.5, sample_rate_hz: 5120.0}",
        "wayside.sensors.b={chainage_m: 2.0, span_fraction: 0.5}",
    ]);
    assert_eq!(mixed.params.wayside.common_sample_rate_hz(), None);
}
