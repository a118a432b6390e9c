//! The `irregularity.roughness` and `irregularity.contact_filter` keys of a parameter file
//! reach the engine as configured. Expected values are the hand figures of docs/model.md
//! ("Short-wave roughness"), not values produced by the code: the ISO 3095 limit at 1 m is
//! 17.1 dB re 1 µm, i.e. S = (1 µm)²·10^1.71 / (0.2308 · 1 /m) = 2.22e-10 m²/(1/m); AAR grade
//! 5 at 1 m is 1.41e-8 m²/(1/m); a 70 kN load on an 0.42 m wheel and a 0.3 m crown gives a
//! Hertz semi-axis of 6.08 mm.

use std::path::Path;
use symtrack::config::{ConfigError, LoadedParams, load};
use symtrack::model::irregularity::Spectrum;

fn with(overrides: &[&str]) -> Result<LoadedParams, ConfigError> {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    load(Path::new("config/paper.yaml"), &o)
}

/// Tolerance 1 %: the hand values are given to three significant figures.
fn close(a: f64, b: f64) -> bool {
    (a / b - 1.0).abs() < 0.01
}

#[test]
fn paper_set_keeps_its_extrapolated_aar_spectrum() {
    let p = with(&[]).unwrap().build(None);
    assert!(matches!(
        p.irregularity.spectrum,
        Spectrum::Aar { grade: 5 }
    ));
    assert!(p.irregularity.contact_filter.is_none());
}

#[test]
fn rail_roughness_replaces_the_formula_below_the_crossover() {
    let p = with(&["irregularity.roughness={rail: iso3095_limit}"])
        .unwrap()
        .build(None);
    let s = &p.irregularity.spectrum;
    assert!(matches!(s, Spectrum::Combined { .. }), "{s:?}");
    // Just either side of λ = 1 m (n = 1 /m).
    let short = s.spatial_psd_per_cycle(1.001);
    let long = s.spatial_psd_per_cycle(0.999);
    assert!(close(short, 2.22e-10), "ISO 3095 at 1 m: {short:e}");
    assert!(close(long, 1.41e-8), "AAR 5 at 1 m: {long:e}");
    // The step reported at the join is the hand figure, −18.0 dB (±0.1 dB: rounding).
    let step = s.crossover_step_db().unwrap();
    assert!((step + 18.0).abs() < 0.1, "{step} dB");
}

#[test]
fn wheel_roughness_adds_incoherently() {
    let rail = with(&["irregularity.roughness={rail: iso3095_limit}"])
        .unwrap()
        .build(None);
    let both = with(&["irregularity.roughness={rail: iso3095_limit, wheel: disc_braked}"])
        .unwrap()
        .build(None);
    // docs/model.md: the disc-braked wheel adds 3.2 dB at 40 mm (n = 25 /m) and < 0.4 dB at
    // 0.25 m and longer (n = 4 /m); ±0.15 dB for the doc's one-decimal figures.
    let gain = |n: f64| {
        10.0 * (both.irregularity.spectrum.spatial_psd_per_cycle(n)
            / rail.irregularity.spectrum.spatial_psd_per_cycle(n))
        .log10()
    };
    assert!((gain(25.0) - 3.2).abs() < 0.15, "{} dB", gain(25.0));
    assert!(gain(4.0) >= 0.0 && gain(4.0) < 0.4, "{} dB", gain(4.0));
}

#[test]
fn contact_filter_from_hertz_or_given() {
    let p = with(&[
        "irregularity.contact_filter={enabled: true}",
        "contact.static_wheel_load_n=70000",
        "contact.wheel_radius_m=0.42",
    ])
    .unwrap()
    .build(None);
    let a = p.irregularity.contact_filter.unwrap().patch_half_length_m();
    assert!(close(a, 6.08e-3), "{a} m");
    let given = with(&["irregularity.contact_filter={enabled: true, patch_half_length_m: 0.005}"])
        .unwrap()
        .build(None);
    assert_eq!(
        given
            .irregularity
            .contact_filter
            .unwrap()
            .patch_half_length_m(),
        0.005
    );
    let off = with(&["irregularity.contact_filter={enabled: false}"])
        .unwrap()
        .build(None);
    assert!(off.irregularity.contact_filter.is_none());
}

#[test]
fn bundled_roughness_preset_loads() {
    let p = load(Path::new("config/roughness.yaml"), &[])
        .unwrap()
        .build(None);
    assert!(matches!(p.irregularity.spectrum, Spectrum::Combined { .. }));
    assert!(p.irregularity.contact_filter.is_some());
}

#[test]
fn bad_roughness_settings_name_the_key() {
    let cases: [(&[&str], &str); 5] = [
        (
            &["irregularity.roughness={rail: table}"],
            "irregularity.roughness.rail_table",
        ),
        (
            &[
                "irregularity.roughness={rail: table, rail_table: {file: nope.csv, abscissa: wavelength_cm}}",
            ],
            "irregularity.roughness.rail_table.file",
        ),
        (
            &["irregularity.roughness={rail: iso3095_limit, crossover_wavelength_m: 0.001}"],
            "irregularity.roughness.crossover_wavelength_m",
        ),
        (
            &["irregularity.contact_filter={enabled: true, patch_half_length_m: 1.0}"],
            "irregularity.contact_filter.patch_half_length_m",
        ),
        (
            &["irregularity.roughness={rail: granite}"],
            "irregularity.roughness.rail",
        ),
    ];
    for (o, key) in cases {
        let e = with(o).unwrap_err().to_string();
        assert!(e.contains(key), "{o:?}: {e}");
    }
}

#[test]
fn measured_rail_table_is_read_relative_to_the_parameter_file() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("rough-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A flat 0 dB rail from 1 m to 10 cm (bands 0..=10), wavelengths in cm.
    let rows: String = (0..=10)
        .map(|x| format!("{},0.0\n", 100.0 / 10f64.powf(x as f64 / 10.0)))
        .collect();
    std::fs::write(
        dir.join("rail.csv"),
        format!("wavelength_cm,level_db\n{rows}"),
    )
    .unwrap();
    let yaml = std::fs::read_to_string("config/paper.yaml").unwrap();
    std::fs::write(dir.join("p.yaml"), yaml).unwrap();
    let p = load(
        &dir.join("p.yaml"),
        &["irregularity.roughness={rail: table, rail_table: {file: rail.csv, abscissa: wavelength_cm}, crossover_wavelength_m: 0.9}".into()],
    )
    .unwrap()
    .build(None);
    // 0 dB in the 0.5 m band (n = 2 /m, x = 3): S = (1 µm)² / (0.2308 · 1.995 /m).
    let s = p.irregularity.spectrum.spatial_psd_per_cycle(2.0);
    assert!(close(s, 1e-12 / (0.2308 * 1.995)), "{s:e}");
    let _ = std::fs::remove_dir_all(&dir);
}
