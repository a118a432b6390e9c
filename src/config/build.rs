//! A validated parameter set → the typed inputs of the layers below: the engine inputs of
//! `predict`, the monitor's track model and settings.

use super::wayside::SensorFrame;
use super::{LoadedParams, schema::*};
use crate::model::contact::{Tread, hertz_stiffness};
use crate::model::irregularity::{Extrapolate, Irregularity, Spectrum};
use crate::model::modes::{Boundary, ModeSettings};
use crate::model::pad::{Pad, PadDamping, PadTemperatureTable, SleeperLayer};
use crate::model::pem::TrackMethod;
use crate::model::track::{Generator, Rail, Track};
use crate::model::vehicle::Vehicle;
use crate::monitor::{ComparisonConfig, MonitorConfig, TrackModel, WaysideSetup};
use crate::predict::EngineInputs;
use crate::predict::wayside::PassageInterval;

impl LoadedParams {
    /// What the monitor predicts with: the engine inputs as configured, and the generator a
    /// track state can install.
    pub fn track_model(&self) -> TrackModel {
        let g = &self.params.track.generator;
        TrackModel {
            inputs: self.build(None),
            installed_generator: Generator {
                added_mass_kg_per_m: g.added_mass_kg_per_m,
                added_second_moment_m4: g.added_second_moment_m4,
            },
        }
    }

    /// How measured spectra are compared with the prediction: the model band of `analysis`,
    /// the sensor noise floor of `node.pipeline`.
    pub fn comparison_config(&self) -> ComparisonConfig {
        let a = &self.params.analysis;
        let p = &self.params.node.pipeline;
        ComparisonConfig {
            model_fmin_hz: a.fmin_hz,
            model_fmax_hz: a.fmax_hz,
            noise_floor_psd: p.noise_floor_psd,
            max_noise_fraction: p.max_noise_fraction,
        }
    }

    /// The monitor's settings from `node.pipeline` for `sensors`. Every sensor of `sensors`
    /// configured under `wayside.sensors` (with the default `frame: wayside`) is judged with
    /// the pass-by prediction of a fixed rail sensor; the others with the vehicle-frame
    /// response `node.pipeline.output` ([`LoadedParams::frame_warnings`] says which).
    pub fn monitor_config(&self, sensors: Vec<String>) -> MonitorConfig {
        let a = &self.params.analysis;
        let w = &self.params.wayside;
        let mut cfg = MonitorConfig::from_pipeline(
            sensors,
            &self.params.node.pipeline,
            self.params.track.pad.valid_max_hz,
            (a.fmin_hz, a.fmax_hz),
        );
        cfg.wayside_table = w.sensor_settings();
        cfg.consist = self.params.consist.consist();
        cfg.identification = self.params.identification.settings();
        cfg.wayside_grid = crate::predict::FrequencyGrid {
            fmin_hz: a.fmin_hz,
            fmax_hz: a.fmax_hz,
            points: a.points,
            log: a.spacing == GridSpacing::Log,
        };
        for id in &cfg.sensors {
            let Some(c) = w
                .sensors
                .get(id)
                .filter(|c| c.frame == SensorFrame::Wayside)
            else {
                continue;
            };
            let Some(sensor) = w.sensor(id) else { continue };
            cfg.wayside.insert(
                id.clone(),
                WaysideSetup {
                    sensor,
                    sample_rate_hz: c.sample_rate_hz,
                    interval: PassageInterval {
                        lead_m: c.lead_m,
                        trail_m: c.trail_m,
                    },
                    time_samples_per_span: w.time_samples_per_span,
                    parametric: w.parametric,
                },
            );
        }
        cfg
    }

    /// One warning per sensor of `sensors` the monitor judges with the vehicle-frame
    /// response rather than as a fixed wayside sensor (not under `wayside.sensors`, or
    /// `frame: vehicle`), saying the rule.
    pub fn frame_warnings(&self, sensors: &[String]) -> Vec<String> {
        let output = &self.params.node.pipeline.output;
        sensors
            .iter()
            .filter_map(|id| self.params.wayside.vehicle_frame_note(id, output))
            .collect()
    }

    /// Physics inputs; `generator` overrides `track.generator.enabled` when given.
    pub fn build(&self, generator: Option<bool>) -> EngineInputs {
        let p = &self.params;
        let t = &p.track;
        let damping = match t.pad.damping_model {
            DampingModel::Causal => PadDamping::Causal,
            DampingModel::Viscous => PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: t.pad.viscous_damping_n_s_per_m,
                loss_factor: 0.0,
            },
            DampingModel::Hysteretic => PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: 0.0,
                loss_factor: t.pad.loss_factor,
            },
            DampingModel::ViscousHysteretic => PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: t.pad.viscous_damping_n_s_per_m,
                loss_factor: t.pad.loss_factor,
            },
        };
        let temperature =
            t.pad
                .temperature
                .as_ref()
                .filter(|x| x.enabled)
                .map(|x| PadTemperatureTable {
                    rows: x
                        .table_c
                        .iter()
                        .zip(&x.k0_scale)
                        .zip(&x.exponent_scale)
                        .map(|((a, b), c)| (*a, *b, *c))
                        .collect(),
                    temperature_c: x.temperature_c,
                });
        let gen_on = generator.unwrap_or(t.generator.enabled);
        let track = Track {
            rail: Rail {
                youngs_modulus_pa: t.rail.youngs_modulus_pa,
                second_moment_m4: t.rail.second_moment_m4,
                mass_per_length_kg_per_m: t.rail.mass_per_length_kg_per_m,
                loss_factor: t.rail.loss_factor,
            },
            generator: gen_on.then_some(Generator {
                added_mass_kg_per_m: t.generator.added_mass_kg_per_m,
                added_second_moment_m4: t.generator.added_second_moment_m4,
            }),
            spacing_m: t.support_spacing_m,
            elements_per_span: t.elements_per_span,
            span_model: match t.span_model {
                SpanModelKind::Elements => crate::model::track::SpanModel::Elements,
                SpanModelKind::Exact => crate::model::track::SpanModel::Exact,
            },
            pad: Pad {
                k0_n_per_m: t.pad.k0_n_per_m,
                f0_hz: t.pad.f0_hz,
                exponent: t.pad.exponent,
                damping,
                temperature,
            },
            sleeper: t
                .sleeper
                .as_ref()
                .filter(|s| s.enabled)
                .map(|s| SleeperLayer {
                    mass_kg: s.mass_kg,
                    foundation_stiffness_n_per_m: s.foundation_stiffness_n_per_m,
                    foundation_damping_n_s_per_m: s.foundation_damping_n_s_per_m,
                }),
        };
        let v = &p.vehicle;
        let given = Vehicle {
            car_body_mass_kg: v.car_body_mass_kg,
            car_body_pitch_inertia_kg_m2: v.car_body_pitch_inertia_kg_m2,
            bogie_mass_kg: v.bogie_mass_kg,
            bogie_pitch_inertia_kg_m2: v.bogie_pitch_inertia_kg_m2,
            wheel_mass_kg: v.wheelset_mass_kg,
            primary_stiffness_n_per_m: v.primary_stiffness_n_per_m,
            primary_damping_n_s_per_m: v.primary_damping_n_s_per_m,
            secondary_stiffness_n_per_m: v.secondary_stiffness_n_per_m,
            secondary_damping_n_s_per_m: v.secondary_damping_n_s_per_m,
            half_bogie_distance_m: v.half_bogie_distance_m,
            half_wheelbase_m: v.half_wheelbase_m,
        };
        let vehicle = match v.convention {
            VehicleConvention::FullVehicle => Vehicle::from_full(&given),
            VehicleConvention::PerRail => given,
        };
        let static_wheel_load_n = p
            .contact
            .static_wheel_load_n
            .unwrap_or_else(|| vehicle.static_wheel_load_n());
        let hertz_n_per_m = match p.contact.stiffness {
            ContactStiffness::Given => p.contact.stiffness_n_per_m.unwrap_or(f64::NAN),
            ContactStiffness::Hertz => {
                let tread = match p.contact.tread {
                    TreadKind::Conical => Tread::Conical,
                    TreadKind::Worn => Tread::Worn,
                };
                hertz_stiffness(tread, p.contact.wheel_radius_m, static_wheel_load_n)
            }
        };
        let spectrum = match p.irregularity.spectrum {
            SpectrumKind::Aar => Spectrum::Aar {
                grade: p.irregularity.grade.unwrap_or(5),
            },
            SpectrumKind::GermanLow => Spectrum::GermanLow,
            SpectrumKind::GermanHigh => Spectrum::GermanHigh,
            SpectrumKind::ChineseBallastless => Spectrum::ChineseBallastless,
            SpectrumKind::Table => {
                let (n, s) = self.table.clone().unwrap_or_default();
                Spectrum::Table {
                    spatial_frequency_per_m: n,
                    psd_m2_per_inv_m: s,
                }
            }
        };
        let extrapolate = match p.irregularity.extrapolate {
            ExtrapolateKind::None => Extrapolate::None,
            ExtrapolateKind::Formula => Extrapolate::Formula,
        };
        let a = &p.analysis;
        let m = &p.modes;
        EngineInputs {
            track,
            vehicle,
            hertz_n_per_m,
            static_wheel_load_n,
            irregularity: Irregularity {
                spectrum: self.combined_spectrum.clone().unwrap_or(spectrum),
                extrapolate,
                contact_filter: self.contact_filter,
            },
            speed_mps: v.speed_mps,
            track_method: match a.track_method {
                TrackMethodKind::Symplectic => TrackMethod::Symplectic,
                TrackMethodKind::Fem => TrackMethod::Fem { spans: a.fem_spans },
            },
            contact_phase_m: a.contact_phase_fraction * t.support_spacing_m,
            sensor_offset_m: a.sensor_offset_m,
            modes: ModeSettings {
                spans: m.spans,
                elements_per_span: m.elements_per_span,
                boundary: match m.boundary {
                    BoundaryKind::FreeOverhang => Boundary::FreeOverhang,
                    BoundaryKind::SupportedEnds => Boundary::SupportedEnds,
                },
                count: m.count,
                tolerance_hz: m.tolerance_hz,
                max_iterations: m.max_iterations,
            },
        }
    }
}
