//! Validation of a parameter set: every value against its allowed range, with the key path,
//! the value and the range in the message; the calibration record recomputed and compared.

use super::{ConfigError, schema::*};
use std::f64::consts::PI;

struct Check(Vec<ConfigError>);

impl Check {
    fn finite(&mut self, path: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.0
                .push(ConfigError::invalid(path, v, "must be a finite number"));
            false
        }
    }
    fn positive(&mut self, path: &str, v: f64, unit: &str) {
        if self.finite(path, v) && v <= 0.0 {
            self.0.push(ConfigError::invalid(
                path,
                v,
                format!("must be > 0 ({unit})"),
            ));
        }
    }
    fn non_negative(&mut self, path: &str, v: f64, unit: &str) {
        if self.finite(path, v) && v < 0.0 {
            self.0.push(ConfigError::invalid(
                path,
                v,
                format!("must be ≥ 0 ({unit})"),
            ));
        }
    }
    fn range(&mut self, path: &str, v: f64, lo: f64, hi: f64, unit: &str) {
        if self.finite(path, v) && !(lo..=hi).contains(&v) {
            self.0.push(ConfigError::invalid(
                path,
                v,
                format!("must be in [{lo}, {hi}] ({unit})"),
            ));
        }
    }
    fn count(&mut self, path: &str, v: usize, lo: usize, hi: usize) {
        if !(lo..=hi).contains(&v) {
            self.0.push(ConfigError::invalid(
                path,
                v,
                format!("must be an integer in [{lo}, {hi}]"),
            ));
        }
    }
    fn fail(&mut self, path: &str, v: impl std::fmt::Display, allowed: impl Into<String>) {
        self.0.push(ConfigError::invalid(path, v, allowed));
    }
}

impl Params {
    /// Checks every value; returns the first problem found (in file order).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Check(Vec::new());
        let t = &self.track;
        c.positive(
            "track.rail.youngs_modulus_pa",
            t.rail.youngs_modulus_pa,
            "Pa",
        );
        c.positive("track.rail.second_moment_m4", t.rail.second_moment_m4, "m⁴");
        c.positive(
            "track.rail.mass_per_length_kg_per_m",
            t.rail.mass_per_length_kg_per_m,
            "kg/m",
        );
        c.range(
            "track.rail.loss_factor",
            t.rail.loss_factor,
            0.0,
            1.0,
            "dimensionless",
        );
        c.positive("track.support_spacing_m", t.support_spacing_m, "m");
        c.count("track.elements_per_span", t.elements_per_span, 1, 200);
        let p = &t.pad;
        c.positive("track.pad.k0_n_per_m", p.k0_n_per_m, "N/m");
        c.positive("track.pad.f0_hz", p.f0_hz, "Hz");
        c.range(
            "track.pad.exponent",
            p.exponent,
            0.0,
            1.0,
            "dimensionless log–log slope",
        );
        c.non_negative(
            "track.pad.viscous_damping_n_s_per_m",
            p.viscous_damping_n_s_per_m,
            "N·s/m",
        );
        c.range(
            "track.pad.loss_factor",
            p.loss_factor,
            0.0,
            2.0,
            "dimensionless",
        );
        c.positive("track.pad.valid_max_hz", p.valid_max_hz, "Hz");
        if let Some(temp) = &p.temperature
            && temp.enabled
        {
            c.range(
                "track.pad.temperature.temperature_c",
                temp.temperature_c,
                -80.0,
                100.0,
                "°C",
            );
            let n = temp.table_c.len();
            if n < 2 || temp.k0_scale.len() != n || temp.exponent_scale.len() != n {
                c.fail(
                    "track.pad.temperature",
                    format!(
                        "{n}/{}/{} rows",
                        temp.k0_scale.len(),
                        temp.exponent_scale.len()
                    ),
                    "table_c, k0_scale and exponent_scale need the same length ≥ 2",
                );
            } else if temp.table_c.windows(2).any(|w| w[1] <= w[0]) {
                c.fail(
                    "track.pad.temperature.table_c",
                    format!("{:?}", temp.table_c),
                    "must be strictly increasing (°C)",
                );
            }
            for (i, v) in temp.k0_scale.iter().enumerate() {
                c.positive(
                    &format!("track.pad.temperature.k0_scale[{i}]"),
                    *v,
                    "dimensionless",
                );
            }
            for (i, v) in temp.exponent_scale.iter().enumerate() {
                c.non_negative(
                    &format!("track.pad.temperature.exponent_scale[{i}]"),
                    *v,
                    "dimensionless",
                );
            }
        }
        if let Some(s) = &t.sleeper
            && s.enabled
        {
            c.positive("track.sleeper.mass_kg", s.mass_kg, "kg");
            c.positive(
                "track.sleeper.foundation_stiffness_n_per_m",
                s.foundation_stiffness_n_per_m,
                "N/m",
            );
            c.non_negative(
                "track.sleeper.foundation_damping_n_s_per_m",
                s.foundation_damping_n_s_per_m,
                "N·s/m",
            );
        }
        c.non_negative(
            "track.generator.added_mass_kg_per_m",
            t.generator.added_mass_kg_per_m,
            "kg/m",
        );
        c.non_negative(
            "track.generator.added_second_moment_m4",
            t.generator.added_second_moment_m4,
            "m⁴",
        );
        if let Some(cal) = &t.calibration {
            self.check_calibration(cal, &mut c);
        }

        let v = &self.vehicle;
        for (k, val, unit) in [
            ("vehicle.car_body_mass_kg", v.car_body_mass_kg, "kg"),
            (
                "vehicle.car_body_pitch_inertia_kg_m2",
                v.car_body_pitch_inertia_kg_m2,
                "kg·m²",
            ),
            ("vehicle.bogie_mass_kg", v.bogie_mass_kg, "kg"),
            (
                "vehicle.bogie_pitch_inertia_kg_m2",
                v.bogie_pitch_inertia_kg_m2,
                "kg·m²",
            ),
            ("vehicle.wheelset_mass_kg", v.wheelset_mass_kg, "kg"),
            (
                "vehicle.primary_stiffness_n_per_m",
                v.primary_stiffness_n_per_m,
                "N/m",
            ),
            (
                "vehicle.secondary_stiffness_n_per_m",
                v.secondary_stiffness_n_per_m,
                "N/m",
            ),
            (
                "vehicle.half_bogie_distance_m",
                v.half_bogie_distance_m,
                "m",
            ),
            ("vehicle.half_wheelbase_m", v.half_wheelbase_m, "m"),
        ] {
            c.positive(k, val, unit);
        }
        c.non_negative(
            "vehicle.primary_damping_n_s_per_m",
            v.primary_damping_n_s_per_m,
            "N·s/m",
        );
        c.non_negative(
            "vehicle.secondary_damping_n_s_per_m",
            v.secondary_damping_n_s_per_m,
            "N·s/m",
        );
        if c.finite("vehicle.speed_mps", v.speed_mps)
            && !(v.speed_mps > 0.0 && v.speed_mps <= 150.0)
        {
            c.fail(
                "vehicle.speed_mps",
                v.speed_mps,
                "must be > 0 and ≤ 150 (m/s)",
            );
        }
        if v.half_wheelbase_m.is_finite()
            && v.half_bogie_distance_m.is_finite()
            && v.half_wheelbase_m >= v.half_bogie_distance_m
        {
            c.fail(
                "vehicle.half_wheelbase_m",
                v.half_wheelbase_m,
                format!(
                    "must be < vehicle.half_bogie_distance_m = {} (m)",
                    v.half_bogie_distance_m
                ),
            );
        }

        let ct = &self.contact;
        match ct.stiffness {
            ContactStiffness::Given => match ct.stiffness_n_per_m {
                Some(k) => c.positive("contact.stiffness_n_per_m", k, "N/m"),
                None => c.fail(
                    "contact.stiffness_n_per_m",
                    "missing",
                    "required when contact.stiffness = given (N/m)",
                ),
            },
            ContactStiffness::Hertz => {
                c.positive("contact.wheel_radius_m", ct.wheel_radius_m, "m");
                if let Some(p0) = ct.static_wheel_load_n {
                    c.positive("contact.static_wheel_load_n", p0, "N");
                }
            }
        }

        let irr = &self.irregularity;
        match irr.spectrum {
            SpectrumKind::Aar => match irr.grade {
                Some(g) if (1..=6).contains(&g) => {}
                Some(g) => c.fail(
                    "irregularity.grade",
                    g,
                    "AAR grade must be an integer in [1, 6]",
                ),
                None => c.fail(
                    "irregularity.grade",
                    "missing",
                    "required for spectrum = aar (integer in [1, 6])",
                ),
            },
            SpectrumKind::Table if irr.table.is_none() => c.fail(
                "irregularity.table",
                "missing",
                "required for spectrum = table (file, abscissa, psd_unit)",
            ),
            _ => {}
        }

        let a = &self.analysis;
        c.positive("analysis.fmin_hz", a.fmin_hz, "Hz");
        c.positive("analysis.fmax_hz", a.fmax_hz, "Hz");
        if a.fmin_hz.is_finite() && a.fmax_hz.is_finite() && a.fmin_hz >= a.fmax_hz {
            c.fail(
                "analysis.fmin_hz",
                a.fmin_hz,
                format!("must be < analysis.fmax_hz = {} (Hz)", a.fmax_hz),
            );
        }
        c.range("analysis.fmax_hz", a.fmax_hz, 0.0, 20000.0, "Hz");
        c.count("analysis.points", a.points, 2, 1_000_000);
        c.count("analysis.fem_spans", a.fem_spans, 10, 100_000);
        c.count(
            "analysis.position_average_phases",
            a.position_average_phases,
            1,
            1024,
        );
        c.range(
            "analysis.contact_phase_fraction",
            a.contact_phase_fraction,
            0.0,
            0.999999,
            "fraction of the spacing, [0, 1)",
        );
        c.range(
            "analysis.sensor_offset_m",
            a.sensor_offset_m,
            -1000.0,
            1000.0,
            "m",
        );

        let m = &self.modes;
        c.count("modes.spans", m.spans, 2, 10_000);
        c.count("modes.elements_per_span", m.elements_per_span, 2, 100);
        c.count("modes.count", m.count, 1, 500);
        c.positive("modes.tolerance_hz", m.tolerance_hz, "Hz");
        c.count("modes.max_iterations", m.max_iterations, 1, 10_000);
        if m.boundary == BoundaryKind::FreeOverhang && m.elements_per_span % 2 == 1 {
            c.fail(
                "modes.elements_per_span",
                m.elements_per_span,
                "must be even for boundary = free_overhang (a node at every mid-span support)",
            );
        }
        if m.count > 2 * (m.spans * m.elements_per_span + 1) {
            c.fail(
                "modes.count",
                m.count,
                "must not exceed the finite rail's DOF count",
            );
        }
        if let Err(e) = self.monitoring.validate() {
            c.fail(
                "monitoring",
                e.to_string(),
                "see the monitoring settings in README",
            );
        }
        if let Err(e) = self.node.validate() {
            c.0.push(e);
        }
        if let Err(e) = self.wayside.validate() {
            c.0.push(e);
        }
        if let Err(e) = self.consist.validate() {
            c.0.push(e);
        }
        if let Err(e) = self.identification.validate() {
            c.0.push(e);
        }
        match c.0.into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn check_calibration(&self, cal: &Calibration, c: &mut Check) {
        let t = &self.track;
        c.positive(
            "track.calibration.target_value_hz",
            cal.target_value_hz,
            "Hz",
        );
        let w2 = (2.0 * PI * cal.target_value_hz).powi(2);
        let m = t.rail.mass_per_length_kg_per_m;
        let close = |a: f64, b: f64| (a / b - 1.0).abs() <= 1e-3;
        match cal.method {
            CalibrationMethod::Spacing => {
                let derived = t.pad.k0_n_per_m / (w2 * m);
                match cal.derived_spacing_m {
                    Some(s) if close(s, derived) => {
                        if !close(t.support_spacing_m, derived) {
                            c.fail("track.support_spacing_m", t.support_spacing_m, format!("calibration method = spacing requires the derived spacing {derived:.4} m (±0.1 %)"));
                        }
                    }
                    Some(s) => c.fail(
                        "track.calibration.derived_spacing_m",
                        s,
                        format!(
                            "disagrees with K0/((2π f)² m) = {derived:.5} m by more than 0.1 %"
                        ),
                    ),
                    None => c.fail(
                        "track.calibration.derived_spacing_m",
                        "missing",
                        format!("required for method = spacing (computed: {derived:.5} m)"),
                    ),
                }
            }
            CalibrationMethod::PadStiffness => {
                let derived = w2 * m * t.support_spacing_m;
                match cal.derived_k0_n_per_m {
                    Some(k) if close(k, derived) => {
                        if !close(t.pad.k0_n_per_m, derived) {
                            c.fail("track.pad.k0_n_per_m", t.pad.k0_n_per_m, format!("calibration method = pad_stiffness requires the derived K0 {derived:.4e} N/m (±0.1 %)"));
                        }
                    }
                    Some(k) => c.fail(
                        "track.calibration.derived_k0_n_per_m",
                        k,
                        format!(
                            "disagrees with (2π f)² m l = {derived:.5e} N/m by more than 0.1 %"
                        ),
                    ),
                    None => c.fail(
                        "track.calibration.derived_k0_n_per_m",
                        "missing",
                        format!(
                            "required for method = pad_stiffness (computed: {derived:.5e} N/m)"
                        ),
                    ),
                }
            }
            CalibrationMethod::None => {}
        }
    }
}
