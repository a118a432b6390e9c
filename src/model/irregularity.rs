//! Vertical track irregularity spectra (docs/model.md, "Irregularity spectra") and their
//! conversion to the one-sided temporal PSD S_r(f) (m²/Hz) seen by a wheel running at speed v;
//! optionally a long-wave geometry spectrum joined to a short-wave roughness spectrum and
//! filtered by the contact patch (docs/model.md, "Short-wave roughness").

use std::f64::consts::PI;

use super::contact_filter::ContactFilter;
use super::roughness::{RoughnessError, RoughnessSpectrum};

/// Default crossover wavelength (m) of [`Spectrum::Combined`]: the shortest wavelength of the
/// German geometry spectra's stated range, where the geometry fits stop representing the rail
/// top, and the longest band of the CNOSSOS-EU (2015) roughness tables.
pub const DEFAULT_CROSSOVER_WAVELENGTH_M: f64 = 1.0;

/// AAR/FRA grades: A_v in m²·rad/m for grades 1…6 (grade 6 = best track).
pub const AAR_AV_M2_RAD_PER_M: [f64; 6] = [
    1.2107e-4, 1.0181e-4, 0.6816e-4, 0.5376e-4, 0.2095e-4, 0.0339e-4,
];
const AAR_K: f64 = 0.25;
const AAR_OMEGA_C: f64 = 0.8245;
const GERMAN_OMEGA_C: f64 = 0.8246;
const GERMAN_OMEGA_R: f64 = 0.0206;
/// (n_max 1/m, A mm²/(1/m), k) segments of TB/T 3352-2014, vertical profile.
const CHINESE_SEGMENTS: [(f64, f64, f64); 4] = [
    (0.0187, 1.0544e-5, 3.3891),
    (0.0474, 3.5588e-3, 1.9271),
    (0.1533, 1.9784e-2, 1.3643),
    (0.5, 3.9488e-4, 3.4516),
];

/// A spectrum family.
#[derive(Clone, Debug, PartialEq)]
pub enum Spectrum {
    /// American six-grade spectrum, grade 1…6.
    Aar { grade: u8 },
    /// German high-speed spectrum, low disturbance (A_v = 4.032e-7 m·rad).
    GermanLow,
    /// German high-speed spectrum, high disturbance (A_v = 1.080e-6 m·rad).
    GermanHigh,
    /// Chinese ballastless high-speed spectrum (TB/T 3352-2014), vertical profile.
    ChineseBallastless,
    /// User table: spatial frequency n (1/m, increasing) vs S(n) in m²/(1/m), log–log
    /// interpolated; valid over the table's range.
    Table {
        spatial_frequency_per_m: Vec<f64>,
        psd_m2_per_inv_m: Vec<f64>,
    },
    /// A long-wave geometry spectrum for wavelengths above `crossover_wavelength_m` and a
    /// short-wave roughness spectrum (one-third-octave band levels) at and below it: a sharp
    /// join, each spectrum used only on its own side. Valid from the roughness table's shortest
    /// band edge to the long-wave spectrum's longest wavelength; between the crossover and the
    /// long-wave spectrum's own shortest wavelength its formula is used, between the crossover
    /// and the roughness table's longest band edge the table's end step is continued. Build it
    /// with [`Spectrum::combined`], which checks the crossover.
    Combined {
        long_wave: Box<Spectrum>,
        short_wave: RoughnessSpectrum,
        crossover_wavelength_m: f64,
    },
}

/// What to do outside the spectrum's stated wavelength range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extrapolate {
    /// S_r = 0 outside the valid band.
    None,
    /// Evaluate the formula (tables: extend the end segments' power laws).
    Formula,
}

/// An irregularity model: spectrum + extrapolation policy + optional contact filter.
#[derive(Clone, Debug, PartialEq)]
pub struct Irregularity {
    pub spectrum: Spectrum,
    pub extrapolate: Extrapolate,
    /// Averaging by the finite contact patch: the wheel is excited by the filtered
    /// ("effective") profile |H(ka)|² S(n). `None` = point contact.
    pub contact_filter: Option<ContactFilter>,
}

impl Spectrum {
    /// `long_wave` (not itself combined) above `crossover_wavelength_m`, `short_wave` at and
    /// below it. The crossover must lie inside the combined range: longer than the roughness
    /// table's shortest band edge and shorter than the long-wave spectrum's longest wavelength.
    pub fn combined(
        long_wave: Spectrum,
        short_wave: RoughnessSpectrum,
        crossover_wavelength_m: f64,
    ) -> Result<Spectrum, RoughnessError> {
        let c = crossover_wavelength_m;
        if matches!(long_wave, Spectrum::Combined { .. }) {
            return Err(RoughnessError::Table(
                "the long-wave part of a combined spectrum cannot itself be combined".into(),
            ));
        }
        let (rough_min, _) = short_wave.valid_wavelengths_m();
        let (_, long_max) = long_wave.valid_wavelengths_m();
        if !(c.is_finite() && c > rough_min && c < long_max) {
            return Err(RoughnessError::Parameter {
                name: "crossover_wavelength_m",
                value: c,
                reason: format!(
                    "must lie between the roughness table's shortest wavelength {rough_min:.4} m \
                     and the long-wave spectrum's longest {long_max} m"
                ),
            });
        }
        Ok(Spectrum::Combined {
            long_wave: Box::new(long_wave),
            short_wave,
            crossover_wavelength_m: c,
        })
    }

    /// Step of a combined spectrum at its crossover, 10 lg(S_short/S_long) in dB (negative:
    /// the roughness lies below the long-wave formula there); `None` for other spectra.
    pub fn crossover_step_db(&self) -> Option<f64> {
        match self {
            Spectrum::Combined {
                long_wave,
                short_wave,
                crossover_wavelength_m,
            } => {
                let n = 1.0 / crossover_wavelength_m;
                Some(
                    10.0 * (short_wave.spatial_psd_per_cycle(n)
                        / long_wave.spatial_psd_per_cycle(n))
                    .log10(),
                )
            }
            _ => None,
        }
    }

    /// Valid wavelength range (λ_min, λ_max) in m.
    pub fn valid_wavelengths_m(&self) -> (f64, f64) {
        match self {
            Spectrum::Aar { .. } => (1.524, 304.8),
            Spectrum::GermanLow | Spectrum::GermanHigh => (1.0, 80.0),
            Spectrum::ChineseBallastless => (2.0, 200.0),
            Spectrum::Table {
                spatial_frequency_per_m: n,
                ..
            } => (1.0 / n[n.len() - 1], 1.0 / n[0]),
            Spectrum::Combined {
                long_wave,
                short_wave,
                ..
            } => (
                short_wave.valid_wavelengths_m().0,
                long_wave.valid_wavelengths_m().1,
            ),
        }
    }

    /// One-sided spatial PSD S(n) in m²/(1/m) at spatial frequency n (1/m), n > 0, by the
    /// formula (no validity clipping).
    pub fn spatial_psd_per_cycle(&self, n_per_m: f64) -> f64 {
        let omega = 2.0 * PI * n_per_m;
        match self {
            Spectrum::Aar { grade } => {
                // S_v(Ω) in m²/(rad/m); S(n) = 2π S(Ω).
                let av = AAR_AV_M2_RAD_PER_M[(*grade as usize).clamp(1, 6) - 1];
                let s = AAR_K * av * AAR_OMEGA_C.powi(2)
                    / (omega.powi(2) * (omega.powi(2) + AAR_OMEGA_C.powi(2)));
                2.0 * PI * s
            }
            Spectrum::GermanLow | Spectrum::GermanHigh => {
                let av = if matches!(self, Spectrum::GermanLow) {
                    4.032e-7
                } else {
                    1.080e-6
                };
                let s = av * GERMAN_OMEGA_C.powi(2)
                    / ((omega.powi(2) + GERMAN_OMEGA_R.powi(2))
                        * (omega.powi(2) + GERMAN_OMEGA_C.powi(2)));
                2.0 * PI * s
            }
            Spectrum::ChineseBallastless => {
                let seg = CHINESE_SEGMENTS
                    .iter()
                    .find(|s| n_per_m <= s.0)
                    .unwrap_or(&CHINESE_SEGMENTS[3]);
                1e-6 * seg.1 / n_per_m.powf(seg.2)
            }
            Spectrum::Table {
                spatial_frequency_per_m: n,
                psd_m2_per_inv_m: s,
            } => log_log(n, s, n_per_m),
            Spectrum::Combined {
                long_wave,
                short_wave,
                crossover_wavelength_m,
            } => {
                if n_per_m * crossover_wavelength_m < 1.0 {
                    long_wave.spatial_psd_per_cycle(n_per_m)
                } else {
                    short_wave.spatial_psd_per_cycle(n_per_m)
                }
            }
        }
    }
}

/// Log–log interpolation in a table (extends the end segments' power laws).
fn log_log(x: &[f64], y: &[f64], at: f64) -> f64 {
    let i = match x.iter().position(|v| *v >= at) {
        Some(0) => 0,
        Some(i) => i - 1,
        None => x.len() - 2,
    };
    let (x0, x1, y0, y1) = (x[i].ln(), x[i + 1].ln(), y[i].ln(), y[i + 1].ln());
    (y0 + (at.ln() - x0) * (y1 - y0) / (x1 - x0)).exp()
}

impl Irregularity {
    /// Whether temporal frequency `freq_hz` at `speed_mps` lies in the valid wavelength band.
    pub fn in_valid_band(&self, freq_hz: f64, speed_mps: f64) -> bool {
        let (lmin, lmax) = self.spectrum.valid_wavelengths_m();
        let lambda = speed_mps / freq_hz;
        lambda >= lmin * (1.0 - 1e-12) && lambda <= lmax * (1.0 + 1e-12)
    }

    /// Valid temporal band [v/λ_max, v/λ_min] in Hz.
    pub fn valid_band_hz(&self, speed_mps: f64) -> (f64, f64) {
        let (lmin, lmax) = self.spectrum.valid_wavelengths_m();
        (speed_mps / lmax, speed_mps / lmin)
    }

    /// One-sided temporal PSD S_r(f) = |H(2πn a)|² S(n)/v at n = f/v, in m²/Hz (|H|² = 1
    /// without a contact filter).
    pub fn temporal_psd(&self, freq_hz: f64, speed_mps: f64) -> f64 {
        if freq_hz <= 0.0 {
            return 0.0;
        }
        if self.extrapolate == Extrapolate::None && !self.in_valid_band(freq_hz, speed_mps) {
            return 0.0;
        }
        let n_per_m = freq_hz / speed_mps;
        let s = self.spectrum.spatial_psd_per_cycle(n_per_m) / speed_mps;
        match &self.contact_filter {
            None => s,
            Some(filter) => s * filter.power_gain_at_spatial_frequency(n_per_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a / b - 1.0).abs()
    }

    #[test]
    fn aar_grade5_test_values() {
        let irr = Irregularity {
            spectrum: Spectrum::Aar { grade: 5 },
            extrapolate: Extrapolate::Formula,
            contact_filter: None,
        };
        let v = 80.0 / 3.6;
        // Values printed to 5 significant figures ⇒ ±1e-4 relative.
        assert!(rel(irr.temporal_psd(1.0, v), 1.6575e-5) < 1e-4);
        assert!(rel(irr.temporal_psd(10.0, v), 1.4517e-8) < 1e-4);
        assert!(rel(irr.temporal_psd(100.0, v), 1.5738e-12) < 1e-4);
        // Flat acceleration asymptote ω⁴S_r → 0.2455 (m/s²)²/Hz.
        let f = 2000.0;
        let w4 = (2.0 * PI * f).powi(4);
        assert!(rel(w4 * irr.temporal_psd(f, v), 0.2455) < 1e-3);
        let none = Irregularity {
            extrapolate: Extrapolate::None,
            ..irr.clone()
        };
        assert_eq!(none.temporal_psd(100.0, v), 0.0);
        assert!(none.temporal_psd(10.0, v) > 0.0);
        let (lo, hi) = none.valid_band_hz(v);
        assert!((lo - 0.0729).abs() < 1e-3 && (hi - 14.58).abs() < 0.01);
    }

    #[test]
    fn aar_rms_over_valid_band() {
        // docs/model.md: grade 1 37.6 mm, grade 5 15.6 mm, grade 6 6.3 mm (to 0.1 mm).
        for (grade, rms_mm) in [(1u8, 37.6), (5, 15.6), (6, 6.3)] {
            let s = Spectrum::Aar { grade };
            let (n0, n1): (f64, f64) = (1.0 / 304.8, 1.0 / 1.524);
            let steps = 20000;
            let mut var = 0.0;
            for i in 0..steps {
                let a = n0 * (n1 / n0).powf(i as f64 / steps as f64);
                let b = n0 * (n1 / n0).powf((i + 1) as f64 / steps as f64);
                var += 0.5 * (s.spatial_psd_per_cycle(a) + s.spatial_psd_per_cycle(b)) * (b - a);
            }
            assert!(
                (var.sqrt() * 1e3 - rms_mm).abs() < 0.06,
                "grade {grade}: {}",
                var.sqrt() * 1e3
            );
        }
    }

    #[test]
    fn german_and_chinese_test_values() {
        let at_omega =
            |s: &Spectrum, om: f64| s.spatial_psd_per_cycle(om / (2.0 * PI)) / (2.0 * PI);
        assert!(rel(at_omega(&Spectrum::GermanLow, 1.0), 1.6313e-7) < 1e-4);
        assert!(rel(at_omega(&Spectrum::GermanHigh, 1.0), 4.3694e-7) < 1e-4);
        for (n, mm2) in [
            (0.01, 63.271),
            (0.03, 3.0623),
            (0.1, 0.45773),
            (0.3, 0.025190),
        ] {
            assert!(
                rel(
                    Spectrum::ChineseBallastless.spatial_psd_per_cycle(n) * 1e6,
                    mm2
                ) < 1e-4,
                "{n}"
            );
        }
        // Segments continuous to ≈0.4 % at the breakpoints (stated in docs/model.md; 0.5 % bound).
        for (nb, _, _) in CHINESE_SEGMENTS.iter().take(3) {
            let lo = Spectrum::ChineseBallastless.spatial_psd_per_cycle(nb * (1.0 - 1e-9));
            let hi = Spectrum::ChineseBallastless.spatial_psd_per_cycle(nb * (1.0 + 1e-9));
            assert!(rel(lo, hi) < 5e-3, "break {nb}");
        }
    }

    #[test]
    fn table_is_log_log() {
        let t = Spectrum::Table {
            spatial_frequency_per_m: vec![0.01, 0.1, 1.0],
            psd_m2_per_inv_m: vec![1e-2, 1e-5, 1e-7],
        };
        // Exact power laws between the nodes: slope −3 then −2.
        assert!(
            rel(
                t.spatial_psd_per_cycle(0.031622776601683794),
                10f64.powf(-3.5)
            ) < 1e-12
        );
        assert!(
            rel(t.spatial_psd_per_cycle(10.0), 1e-9) < 1e-12,
            "extends the last segment"
        );
        assert_eq!(t.valid_wavelengths_m(), (1.0, 100.0));
    }
}
