//! Short-wave roughness, the combined spectrum and the contact filter through the public API
//! (docs/model.md, "Short-wave roughness").

use std::f64::consts::PI;

use symtrack::model::contact_filter::{ContactFilter, HertzPatch, RAIL_CROWN_RADIUS_M};
use symtrack::model::irregularity::{
    DEFAULT_CROSSOVER_WAVELENGTH_M, Extrapolate, Irregularity, Spectrum,
};
use symtrack::model::roughness::{
    BandAbscissa, RoughnessPreset, RoughnessSpectrum, band_centre_per_m, band_width_per_m,
    mean_square_to_level_db, parse_band_levels_csv,
};

/// ISO 3095:2013 Figure 2 limit as printed (nominal wavelength in cm, level dB re 1 µm), typed
/// from the standard's table as reproduced in EN 15610:2009 Annex B and CNOSSOS-EU Table G-1
/// (both agree), preceded by the CNOSSOS-EU continuation 100 … 50 cm at 17.1 dB.
const ISO_3095_CM_DB: [(f64, f64); 26] = [
    (100.0, 17.1),
    (80.0, 17.1),
    (63.0, 17.1),
    (50.0, 17.1),
    (40.0, 17.1),
    (31.5, 15.0),
    (25.0, 13.0),
    (20.0, 11.0),
    (16.0, 9.0),
    (12.5, 7.0),
    (10.0, 4.9),
    (8.0, 2.9),
    (6.3, 0.9),
    (5.0, -1.1),
    (4.0, -3.2),
    (3.15, -5.0),
    (2.5, -5.6),
    (2.0, -6.2),
    (1.6, -6.8),
    (1.25, -7.4),
    (1.0, -8.0),
    (0.8, -8.6),
    (0.63, -9.2),
    (0.5, -9.8),
    (0.4, -10.4),
    (0.315, -11.0),
];

/// CNOSSOS-EU, Directive (EU) 2015/996, Appendix G, Table G-1, wheel roughness L_r,VEH:
/// (nominal wavelength mm, cast iron, composite, disc brake) as printed (the table labels
/// 125, 12.5, 3.15 and 1.25 mm as 120, 12, 3.2 and 1.2 mm).
const CNOSSOS_WHEEL_MM_DB: [(f64, f64, f64, f64); 32] = [
    (1000.0, 2.2, -4.0, -5.9),
    (800.0, 2.2, -4.0, -5.9),
    (630.0, 2.2, -4.0, -5.9),
    (500.0, 2.2, -4.0, -5.9),
    (400.0, 2.2, -4.0, -5.9),
    (315.0, 2.2, -4.0, -5.9),
    (250.0, 2.2, -4.0, 2.3),
    (200.0, 2.2, -4.0, 2.8),
    (160.0, 2.4, -4.0, 2.6),
    (120.0, 0.6, -4.0, 1.2),
    (100.0, 2.6, -4.0, 2.1),
    (80.0, 5.8, -4.3, 0.9),
    (63.0, 8.8, -4.6, -0.3),
    (50.0, 11.1, -4.9, -1.6),
    (40.0, 11.0, -5.2, -2.9),
    (31.5, 9.8, -6.3, -4.9),
    (25.0, 7.5, -6.8, -7.0),
    (20.0, 5.1, -7.2, -8.6),
    (16.0, 3.0, -7.3, -9.3),
    (12.0, 1.3, -7.3, -9.5),
    (10.0, 0.2, -7.1, -10.1),
    (8.0, -0.7, -6.9, -10.3),
    (6.3, -1.2, -6.7, -10.3),
    (5.0, -1.0, -6.0, -10.8),
    (4.0, 0.3, -3.7, -10.9),
    (3.2, 0.2, -2.4, -9.5),
    (2.5, 1.3, -2.6, -9.5),
    (2.0, 3.1, -2.5, -9.5),
    (1.6, 3.1, -2.5, -9.5),
    (1.2, 3.1, -2.5, -9.5),
    (1.0, 3.1, -2.5, -9.5),
    (0.8, 3.1, -2.5, -9.5),
];

fn aar5() -> Spectrum {
    Spectrum::Aar { grade: 5 }
}

fn iso() -> RoughnessSpectrum {
    RoughnessSpectrum::preset(RoughnessPreset::Iso3095Limit)
}

fn combined() -> Spectrum {
    Spectrum::combined(aar5(), iso(), DEFAULT_CROSSOVER_WAVELENGTH_M).unwrap()
}

/// Independent typing: the built-in presets equal the published tables (typed a second time,
/// by nominal wavelength, from the sources); the nominal labels map to contiguous exact bands.
/// Exact equality.
#[test]
fn presets_equal_the_published_tables() {
    let cm: String = ISO_3095_CM_DB
        .iter()
        .map(|(l, db)| format!("{l}, {db}\n"))
        .collect();
    let typed = parse_band_levels_csv(&cm, BandAbscissa::WavelengthCm).unwrap();
    assert_eq!(typed, iso());
    assert_eq!(iso().first_band(), 0);
    assert_eq!(iso().levels_db().len(), 26);
    for (column, preset) in [
        (1, RoughnessPreset::WheelCastIronBlocks),
        (2, RoughnessPreset::WheelCompositeBlocks),
        (3, RoughnessPreset::WheelDiscBraked),
    ] {
        let pairs: Vec<(f64, f64)> = CNOSSOS_WHEEL_MM_DB
            .iter()
            .map(|r| {
                let db = [r.1, r.2, r.3][column - 1];
                (r.0 * 1e-3, db)
            })
            .collect();
        let typed = RoughnessSpectrum::from_wavelength_levels(&pairs).unwrap();
        assert_eq!(typed, RoughnessSpectrum::preset(preset), "{preset:?}");
    }
}

/// Plumbing (no data from the model): the converted PSD integrated over each band's exact
/// edges by an independent composite Simpson rule (exact for the piecewise constant) returns
/// the band level; through the temporal PSD at 80 km/h the same holds over [v n₁, v n₂] in Hz.
/// Round-off: 1e-9 dB.
#[test]
fn band_levels_round_trip() {
    let s = iso();
    let irr = Irregularity {
        spectrum: combined(),
        extrapolate: Extrapolate::None,
        contact_filter: None,
    };
    let v = 80.0 / 3.6;
    for (i, level) in s.levels_db().iter().enumerate() {
        let x = s.first_band() + i as i32;
        let lo = band_centre_per_m(x) * 10f64.powf(-0.05);
        let hi = band_centre_per_m(x) * 10f64.powf(0.05);
        // Stay off the edges by 1e-12 relative (the staircase is discontinuous there).
        let (a, b) = (lo * (1.0 + 1e-12), hi * (1.0 - 1e-12));
        let simpson = |f: &dyn Fn(f64) -> f64, a: f64, b: f64| {
            let m = 64;
            let h = (b - a) / m as f64;
            (0..=m)
                .map(|k| {
                    let w = if k == 0 || k == m {
                        1.0
                    } else if k % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * f(a + k as f64 * h)
                })
                .sum::<f64>()
                * h
                / 3.0
        };
        let width_fix = (hi - lo) / (b - a);
        let spatial = simpson(&|n| s.spatial_psd_per_cycle(n), a, b) * width_fix;
        assert!(
            (mean_square_to_level_db(spatial) - level).abs() < 1e-9,
            "band {x}"
        );
        if x >= 1 {
            // At and below the 1 m crossover the combined spectrum is the roughness.
            let temporal = simpson(&|f| irr.temporal_psd(f, v), v * a, v * b) * width_fix;
            assert!(
                (mean_square_to_level_db(temporal) - level).abs() < 1e-9,
                "band {x} temporal"
            );
        }
        assert!((band_width_per_m(x) - (hi - lo)).abs() < 1e-12 * hi);
    }
}

/// Each malformed table gives one error naming the line and the offending value, on one line.
#[test]
fn csv_errors_name_line_and_value() {
    let cases: [(&str, &str, &[&str]); 9] = [
        (
            "lambda_cm, level_db\n3.15, -5.0\n2.5, x\n",
            "line 3",
            &["2.5, x", "two numeric columns"],
        ),
        (
            "3.15, -5.0\n2.83, -5.6\n",
            "line 2",
            &["2.83", "not a one-third-octave"],
        ),
        ("3.15, -5.0\n3.15, -5.6\n", "line 2", &["repeats line 1"]),
        (
            "3.15, -5.0\n2.0, -6.2\n",
            "line 2",
            &["contiguous", "misses 1 band"],
        ),
        ("3.15, -5.0\n-2.5, -5.6\n", "line 2", &["-2.5", "> 0"]),
        ("3.15, -5.0\n2.5, NaN\n", "line 2", &["NaN", "finite"]),
        ("3.15, -5.0\n2.5, 200\n", "line 2", &["200", "unit or sign"]),
        (
            "# one band only\n3.15, -5.0\n",
            "roughness table",
            &["at least 2 bands"],
        ),
        ("", "roughness table", &["no data rows"]),
    ];
    for (text, head, parts) in cases {
        let e = parse_band_levels_csv(text, BandAbscissa::WavelengthCm)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(head), "{text:?}: {e}");
        for p in parts {
            assert!(e.contains(p), "{text:?}: {e} lacks {p}");
        }
        assert!(!e.contains('\n'), "{e}");
    }
    // Separators, comments, headers, any order, other units.
    let ok = "# EN 15610 export\nwavelength;level\n0.025;-5.6\n\n0.0315\t-5.0\n0.02 -6.2\n";
    let s = parse_band_levels_csv(ok, BandAbscissa::WavelengthM).unwrap();
    assert_eq!(
        (s.first_band(), s.levels_db()),
        (15, &[-5.0, -5.6, -6.2][..])
    );
    let mm = parse_band_levels_csv("31.5,-5\n25,-5.6\n", BandAbscissa::WavelengthMm).unwrap();
    let per_m =
        parse_band_levels_csv("31.6,-5\n39.8,-5.6\n", BandAbscissa::SpatialFrequencyPerM).unwrap();
    assert_eq!(mm, per_m);
}

/// Closed form at the join: for n below 1/λ_c the combined spectrum is the AAR formula, at and
/// above it the ISO band PSD, and the step equals the hand value
/// 10 lg[(1 µm)² 10^{1.71} / (0.2308 · 1 m⁻¹)] − 10 lg[2π k A_v Ω_c² / (Ω²(Ω² + Ω_c²))] at
/// Ω = 2π rad/m (AAR 5: k = 0.25, A_v = 0.2095e-4, Ω_c = 0.8245): −18.0 dB. 1e-9 dB.
#[test]
fn crossover_join_and_step() {
    let c = combined();
    let (k, av, wc, w) = (0.25, 0.2095e-4, 0.8245_f64, 2.0 * PI);
    let aar_at_1 = 2.0 * PI * k * av * wc * wc / (w * w * (w * w + wc * wc));
    let iso_at_1 = 1e-12 * 10f64.powf(1.71) / (10f64.powf(0.05) - 10f64.powf(-0.05));
    let hand = 10.0 * (iso_at_1 / aar_at_1).log10();
    let step = c.crossover_step_db().unwrap();
    assert!((step - hand).abs() < 1e-9, "{step} vs {hand}");
    assert!((step + 18.0).abs() < 0.05, "{step}");
    assert_eq!(aar5().crossover_step_db(), None);
    for n in [0.01, 0.3, 0.999_999] {
        assert_eq!(c.spatial_psd_per_cycle(n), aar5().spatial_psd_per_cycle(n));
    }
    for n in [1.0, 1.01, 30.0, 317.0, 1e3] {
        assert_eq!(c.spatial_psd_per_cycle(n), iso().spatial_psd_per_cycle(n));
    }
    let (lmin, lmax) = c.valid_wavelengths_m();
    assert!((lmin - 1.0 / (band_centre_per_m(25) * 10f64.powf(0.05))).abs() < 1e-15);
    assert_eq!(lmax, 304.8);
    // A crossover outside the combined range, or nesting, is refused with one line.
    for bad in [0.002, 400.0, f64::NAN, -1.0] {
        let e = Spectrum::combined(aar5(), iso(), bad)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("crossover_wavelength_m") && !e.contains('\n'),
            "{e}"
        );
    }
    assert!(Spectrum::combined(c.clone(), iso(), 0.5).is_err());
}

/// Closed form: S_r(f; v) = S(f/v)/v at two speeds (20 and 80 km/h), the valid band
/// [v/λ_max, v/λ_min], and `Extrapolate::None` zeroing beyond the shortest band. Exact.
#[test]
fn temporal_psd_at_two_speeds() {
    for (extrapolate, beyond_zero) in [(Extrapolate::None, true), (Extrapolate::Formula, false)] {
        let irr = Irregularity {
            spectrum: combined(),
            extrapolate,
            contact_filter: None,
        };
        let (lmin, lmax) = irr.spectrum.valid_wavelengths_m();
        for kmh in [20.0, 80.0] {
            let v: f64 = kmh / 3.6;
            for f in [0.5, 7.0, 22.0, 23.0, 150.0, 730.0, 2000.0] {
                let n = f / v;
                let inside = v / f >= lmin && v / f <= lmax;
                let expect = if inside || extrapolate == Extrapolate::Formula {
                    irr.spectrum.spatial_psd_per_cycle(n) / v
                } else {
                    0.0
                };
                assert_eq!(irr.temporal_psd(f, v), expect, "{kmh} km/h, {f} Hz");
            }
            let (lo, hi) = irr.valid_band_hz(v);
            assert_eq!((lo, hi), (v / lmax, v / lmin));
            let past = 1.01 * hi;
            assert_eq!(irr.temporal_psd(past, v) == 0.0, beyond_zero);
        }
    }
}

/// Closed-form limits of the filter as applied: the filtered temporal PSD equals the
/// unfiltered one times |H|² with |H|² → 1 at long wavelengths (1 − (ka)²/4 + 5(ka)⁴/192,
/// 2.5e-4 below 1 at λ = 1.2 m; the next term is 2e-12, tolerance 1e-10) and zero at ka = 3.8317 (the first zero of J₁); the Hertz patch of the paper's
/// wheel is a ≈ 6.1 mm (5–7 mm expected for a metro wheel at 70 kN).
#[test]
fn contact_filter_in_the_temporal_psd() {
    let patch = HertzPatch::wheel_on_rail(70e3, 0.42, RAIL_CROWN_RADIUS_M).unwrap();
    assert!((5e-3..7e-3).contains(&patch.half_length_m), "{patch:?}");
    let filter = ContactFilter::hertz(70e3, 0.42, RAIL_CROWN_RADIUS_M).unwrap();
    assert_eq!(filter.patch_half_length_m(), patch.half_length_m);
    let a = filter.patch_half_length_m();
    let plain = Irregularity {
        spectrum: combined(),
        extrapolate: Extrapolate::Formula,
        contact_filter: None,
    };
    let filtered = Irregularity {
        contact_filter: Some(filter),
        ..plain.clone()
    };
    let v = 80.0 / 3.6;
    let f_long = v / 1.2;
    let ka = 2.0 * PI / 1.2 * a;
    let r = filtered.temporal_psd(f_long, v) / plain.temporal_psd(f_long, v);
    let series = 1.0 - ka * ka / 4.0 + 5.0 * ka.powi(4) / 192.0;
    assert!((r - series).abs() < 1e-10, "{r} vs {series}");
    let f_null = v * 3.8317059702075125 / (2.0 * PI * a);
    assert!(filtered.temporal_psd(f_null, v) < 1e-30 * plain.temporal_psd(f_null, v));
}

/// The paper preset (AAR 5, formula extrapolation, no filter) evaluates exactly the
/// expression it evaluated before the roughness work: S_r = 2π·(k A_v Ω_c²/(Ω²(Ω² + Ω_c²)))/v
/// at Ω = 2π f/v, bit for bit, over 1–2000 Hz at 80 km/h.
#[test]
fn paper_preset_unchanged_bit_for_bit() {
    let irr = Irregularity {
        spectrum: aar5(),
        extrapolate: Extrapolate::Formula,
        contact_filter: None,
    };
    let v = 22.2222;
    let (k, av, wc) = (0.25_f64, 0.2095e-4_f64, 0.8245_f64);
    for i in 0..4000 {
        let f = 1.0 + 0.5 * i as f64;
        let omega = 2.0 * PI * (f / v);
        let s = k * av * wc.powi(2) / (omega.powi(2) * (omega.powi(2) + wc.powi(2)));
        let old = 2.0 * PI * s / v;
        assert_eq!(irr.temporal_psd(f, v).to_bits(), old.to_bits(), "{f} Hz");
    }
}
