//! Fault presets: changes to the physics model (or to the sensor) applied before a
//! passage is synthesised, so the record deviates from the healthy prediction the way
//! the physics says it should.

use serde::Serialize;

use super::SimulationError;
use crate::model::irregularity::Spectrum;
use crate::model::track::Generator;
use crate::predict::EngineInputs;

/// The paper's rail-borne generator (Δm = 15 kg/m, ΔI = 145.4 cm⁴, docs/model.md, "Rail-borne generator"), used
/// by [`FaultPreset::GeneratorAdded`] when no configured generator is given.
pub const PAPER_GENERATOR: Generator = Generator {
    added_mass_kg_per_m: 15.0,
    added_second_moment_m4: 1.454e-6,
};

/// Named fault scenarios, each with a kebab-case name for the command line
/// (`symtrack check --synthetic NAME`). [`FaultPreset::fault`] gives the parameterised
/// [`Fault`] with the default severity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultPreset {
    /// `healthy`: the configured model itself (false-alarm check).
    Healthy,
    /// `pad-softening`: every rail pad's stiffness K0 × 0.6 (aged, cracked or missing pads,
    /// loosened clips). Softer supports lower the track stiffness (the wheel-on-track P2
    /// resonance, peak A, scales ≈ K^{3/8}; the rail-on-pad modes ≈ √K) and raise the
    /// quasi-static rail deflection: bands below peak A rise, bands just above it fall.
    PadSoftening,
    /// `pad-hardening`: K0 × 1.5 (pads hardened by cold or age, wrong pad type): the mirror
    /// image of softening.
    PadHardening,
    /// `generator-missing`: the track is configured with the rail-borne generator but the
    /// record comes from rail without it (dismounted or detached harvester). Less added
    /// mass moves the high-frequency rail peak B up (≈ 780 → 860 Hz at 22.2 m/s, paper set).
    GeneratorMissing,
    /// `generator-added`: the reverse — a generator on a track configured without one.
    GeneratorAdded,
    /// `rough-track`: irregularity two AAR grades rougher (e.g. 5 → 3; German low → high
    /// disturbance). The response is linear in the irregularity PSD, so every band rises by
    /// the A_v ratio (grade 5 → 3: 0.6816/0.2095 = 3.25, +5.1 dB).
    RoughTrack,
    /// `loose-sensor`: the accelerometer's mount has become compliant, adding a
    /// single-DOF mount resonance (default f_n = 500 Hz, ζ = 0.1) to the measured
    /// spectrum; the track itself is healthy.
    LooseSensor,
}

impl FaultPreset {
    /// Every preset, in CLI order.
    pub const ALL: [FaultPreset; 7] = [
        FaultPreset::Healthy,
        FaultPreset::PadSoftening,
        FaultPreset::PadHardening,
        FaultPreset::GeneratorMissing,
        FaultPreset::GeneratorAdded,
        FaultPreset::RoughTrack,
        FaultPreset::LooseSensor,
    ];

    /// Kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            FaultPreset::Healthy => "healthy",
            FaultPreset::PadSoftening => "pad-softening",
            FaultPreset::PadHardening => "pad-hardening",
            FaultPreset::GeneratorMissing => "generator-missing",
            FaultPreset::GeneratorAdded => "generator-added",
            FaultPreset::RoughTrack => "rough-track",
            FaultPreset::LooseSensor => "loose-sensor",
        }
    }

    /// Looks a preset up by its kebab-case name.
    pub fn from_name(name: &str) -> Option<FaultPreset> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// All names, comma-separated (for messages).
    pub fn names() -> String {
        Self::ALL.map(|p| p.name()).join(", ")
    }

    /// The fault with the preset's default severity. `generator` is the generator added by
    /// [`FaultPreset::GeneratorAdded`] (pass the configured one, e.g.
    /// `loaded.build(Some(true)).track.generator`; `None` = [`PAPER_GENERATOR`]).
    pub fn fault(self, generator: Option<Generator>) -> Fault {
        match self {
            FaultPreset::Healthy => Fault::Healthy,
            FaultPreset::PadSoftening => Fault::PadStiffness { factor: 0.6 },
            FaultPreset::PadHardening => Fault::PadStiffness { factor: 1.5 },
            FaultPreset::GeneratorMissing => Fault::RemoveGenerator,
            FaultPreset::GeneratorAdded => {
                let g = generator.unwrap_or(PAPER_GENERATOR);
                Fault::AddGenerator {
                    added_mass_kg_per_m: g.added_mass_kg_per_m,
                    added_second_moment_m4: g.added_second_moment_m4,
                }
            }
            FaultPreset::RoughTrack => Fault::Rougher { grades: 2 },
            FaultPreset::LooseSensor => Fault::LooseSensor(SensorMount {
                natural_hz: 500.0,
                damping_ratio: 0.1,
            }),
        }
    }
}

impl std::str::FromStr for FaultPreset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s)
            .ok_or_else(|| format!("unknown preset '{s}'; allowed: {}", Self::names()))
    }
}

impl std::fmt::Display for FaultPreset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A single-DOF sensor mount (sensor mass on a compliant, damped mount excited by the
/// rail): absolute-acceleration transmissibility
/// `T(f) = (1 + 2iζr) / (1 − r² + 2iζr)`, `r = f/f_n`. `|T|² ≈ 1` well below `f_n`,
/// `≈ 1/(4ζ²)` at `f_n` (+14 dB for ζ = 0.1), `= 1` at `r = √2` and falls ∝ `(2ζ/r)²`
/// (then `1/r⁴`) above: a loose sensor reads high around its resonance and low above ≈ 1.6 f_n.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SensorMount {
    /// Mount natural frequency f_n (Hz).
    pub natural_hz: f64,
    /// Damping ratio ζ.
    pub damping_ratio: f64,
}

impl SensorMount {
    /// `|T(f)|²`.
    pub fn power_gain(&self, freq_hz: f64) -> f64 {
        let r = freq_hz / self.natural_hz;
        let c = 2.0 * self.damping_ratio * r;
        (1.0 + c * c) / ((1.0 - r * r).powi(2) + c * c)
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), SimulationError> {
        if !(self.natural_hz.is_finite() && self.natural_hz > 0.0 && self.natural_hz <= 1e6) {
            return Err(SimulationError::invalid(
                "mount_natural_hz",
                self.natural_hz,
                "must be > 0 and ≤ 1e6 (Hz)",
            ));
        }
        if !(self.damping_ratio.is_finite()
            && self.damping_ratio > 0.0
            && self.damping_ratio <= 1.0)
        {
            return Err(SimulationError::invalid(
                "mount_damping_ratio",
                self.damping_ratio,
                "must be in (0, 1]",
            ));
        }
        Ok(())
    }
}

/// A fault with its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Fault {
    /// No change.
    Healthy,
    /// Pad stiffness K0 (every rail seat) multiplied by `factor`; pad damping, the
    /// frequency exponent and any temperature table are kept.
    PadStiffness {
        /// K0 multiplier, in (0, 10].
        factor: f64,
    },
    /// The generator is removed (the track must be configured with one).
    RemoveGenerator,
    /// A generator with these properties is added (the track must be configured without one).
    AddGenerator {
        /// Δm (kg/m).
        added_mass_kg_per_m: f64,
        /// ΔI (m⁴).
        added_second_moment_m4: f64,
    },
    /// The irregularity is `grades` AAR grades rougher (German low → high disturbance for
    /// any `grades ≥ 1`).
    Rougher {
        /// Grades, ≥ 1.
        grades: u8,
    },
    /// A sensor-mount resonance shapes the measured spectrum (the model is unchanged).
    LooseSensor(SensorMount),
}

/// A fault applied: the model that produces the record, and the sensor mount (if any)
/// whose `|T|²` multiplies its spectrum.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultedModel {
    /// Physics inputs of the faulty system.
    pub inputs: EngineInputs,
    /// Loose-sensor mount, if any.
    pub sensor_mount: Option<SensorMount>,
}

impl Fault {
    /// Short human description, e.g. "pad K0 × 0.60".
    pub fn describe(&self) -> String {
        match self {
            Fault::Healthy => "no fault".into(),
            Fault::PadStiffness { factor } => format!("pad stiffness K0 × {factor:.2}"),
            Fault::RemoveGenerator => "generator removed".into(),
            Fault::AddGenerator {
                added_mass_kg_per_m,
                added_second_moment_m4,
            } => {
                format!(
                    "generator added (Δm = {added_mass_kg_per_m} kg/m, ΔI = {added_second_moment_m4:.4e} m⁴)"
                )
            }
            Fault::Rougher { grades } => format!("irregularity {grades} grade(s) rougher"),
            Fault::LooseSensor(m) => format!(
                "loose sensor: mount resonance f_n = {} Hz, ζ = {}",
                m.natural_hz, m.damping_ratio
            ),
        }
    }

    fn preset_name(&self) -> &'static str {
        match self {
            Fault::Healthy => "healthy",
            Fault::PadStiffness { factor } if *factor < 1.0 => "pad-softening",
            Fault::PadStiffness { .. } => "pad-hardening",
            Fault::RemoveGenerator => "generator-missing",
            Fault::AddGenerator { .. } => "generator-added",
            Fault::Rougher { .. } => "rough-track",
            Fault::LooseSensor(_) => "loose-sensor",
        }
    }

    /// The faulty system for `healthy`. Errors if the parameters are out of range or the
    /// fault does not apply (generator-missing on a track without generator, rough-track
    /// with no rougher grade, a non-AAR/German spectrum, …).
    pub fn apply(&self, healthy: &EngineInputs) -> Result<FaultedModel, SimulationError> {
        let mut inputs = healthy.clone();
        let mut sensor_mount = None;
        let not_applicable = |reason: String| SimulationError::NotApplicable {
            preset: self.preset_name(),
            reason,
        };
        match *self {
            Fault::Healthy => {}
            Fault::PadStiffness { factor } => {
                if !(factor.is_finite() && factor > 0.0 && factor <= 10.0) {
                    return Err(SimulationError::invalid(
                        "pad_factor",
                        factor,
                        "must be > 0 and ≤ 10",
                    ));
                }
                inputs.track.pad.k0_n_per_m *= factor;
            }
            Fault::RemoveGenerator => {
                if inputs.track.generator.is_none() {
                    return Err(not_applicable(
                        "the configured track has no generator (track.generator.enabled = false); \
                         use --set track.generator.enabled=true, or the preset generator-added"
                            .into(),
                    ));
                }
                inputs.track.generator = None;
            }
            Fault::AddGenerator {
                added_mass_kg_per_m,
                added_second_moment_m4,
            } => {
                let g = Generator {
                    added_mass_kg_per_m,
                    added_second_moment_m4,
                };
                if inputs.track.generator.is_some() {
                    return Err(not_applicable(
                        "the configured track already has a generator (track.generator.enabled = true); \
                         use the preset generator-missing"
                            .into(),
                    ));
                }
                if !(g.added_mass_kg_per_m.is_finite()
                    && g.added_mass_kg_per_m >= 0.0
                    && g.added_second_moment_m4.is_finite()
                    && g.added_second_moment_m4 >= 0.0)
                {
                    return Err(SimulationError::invalid(
                        "generator",
                        format!("{g:?}"),
                        "added mass and second moment must be finite and ≥ 0",
                    ));
                }
                inputs.track.generator = Some(g);
            }
            Fault::Rougher { grades } => {
                if grades == 0 {
                    return Err(SimulationError::invalid("grades", grades, "must be ≥ 1"));
                }
                inputs.irregularity.spectrum = match &inputs.irregularity.spectrum {
                    Spectrum::Aar { grade } if *grade > grades => Spectrum::Aar {
                        grade: grade - grades,
                    },
                    Spectrum::Aar { grade } => {
                        return Err(not_applicable(format!(
                            "AAR grade {grade} has no grade {grades} step(s) rougher (grade 1 is the roughest)"
                        )));
                    }
                    Spectrum::GermanLow => Spectrum::GermanHigh,
                    other => {
                        return Err(not_applicable(format!(
                            "defined for the AAR grades and the German low-disturbance spectrum, not {}",
                            spectrum_name(other)
                        )));
                    }
                };
            }
            Fault::LooseSensor(m) => {
                m.validate()?;
                sensor_mount = Some(m);
            }
        }
        Ok(FaultedModel {
            inputs,
            sensor_mount,
        })
    }
}

fn spectrum_name(s: &Spectrum) -> &'static str {
    match s {
        Spectrum::Aar { .. } => "aar",
        Spectrum::GermanLow => "german_low",
        Spectrum::GermanHigh => "german_high",
        Spectrum::ChineseBallastless => "chinese_ballastless",
        Spectrum::Table { .. } => "table",
        Spectrum::Combined { .. } => "combined",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_kebab_case() {
        for p in FaultPreset::ALL {
            assert_eq!(FaultPreset::from_name(p.name()), Some(p));
            assert_eq!(p.name().parse::<FaultPreset>(), Ok(p));
            assert_eq!(
                serde_json::to_value(p).unwrap(),
                serde_json::Value::String(p.name().into())
            );
        }
        let e = "pad-soft".parse::<FaultPreset>().unwrap_err();
        assert!(e.contains("pad-soft") && e.contains("loose-sensor"), "{e}");
    }

    #[test]
    fn mount_transmissibility_limits() {
        let m = SensorMount {
            natural_hz: 500.0,
            damping_ratio: 0.1,
        };
        // Exact values of (1 + (2ζr)²)/((1 − r²)² + (2ζr)²): r → 0 → 1; r = 1 → 1 + 1/(4ζ²) = 26;
        // r = √2 → 1.
        assert!((m.power_gain(1e-6) - 1.0).abs() < 1e-12);
        assert!((m.power_gain(500.0) - 26.0).abs() < 1e-12);
        assert!((m.power_gain(500.0 * 2f64.sqrt()) - 1.0).abs() < 1e-12);
        assert!(m.power_gain(1000.0) < 0.2);
        assert!(
            SensorMount {
                natural_hz: 0.0,
                damping_ratio: 0.1
            }
            .validate()
            .is_err()
        );
        assert!(
            SensorMount {
                natural_hz: 10.0,
                damping_ratio: 0.0
            }
            .validate()
            .is_err()
        );
    }
}
