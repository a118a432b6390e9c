//! Parameter sets shared by the integration tests (docs/model.md, "Paper-reconstruction parameter set" reconstruction set).
#![allow(dead_code)]

use symtrack::model::irregularity::{Extrapolate, Irregularity, Spectrum};
use symtrack::model::pad::{Pad, PadDamping};
use symtrack::model::track::{Generator, Rail, Track};
use symtrack::model::vehicle::Vehicle;

pub fn paper_track(spacing_m: f64, generator: bool) -> Track {
    Track {
        rail: Rail {
            youngs_modulus_pa: 2.059e11,
            second_moment_m4: 3.217e-5,
            mass_per_length_kg_per_m: 60.64,
            loss_factor: 0.0,
        },
        generator: generator.then_some(Generator {
            added_mass_kg_per_m: 15.0,
            added_second_moment_m4: 1.454e-6,
        }),
        spacing_m,
        elements_per_span: 7,
        span_model: symtrack::model::track::SpanModel::Elements,
        pad: Pad {
            k0_n_per_m: 1.6e7,
            f0_hz: 4.0,
            exponent: 0.131,
            damping: PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: 5e4,
                loss_factor: 0.0,
            },
            temperature: None,
        },
        sleeper: None,
    }
}

pub fn metro_vehicle() -> Vehicle {
    Vehicle::from_full(&Vehicle {
        car_body_mass_kg: 38000.0,
        car_body_pitch_inertia_kg_m2: 1.4e6,
        bogie_mass_kg: 3000.0,
        bogie_pitch_inertia_kg_m2: 2.0e3,
        wheel_mass_kg: 1500.0,
        primary_stiffness_n_per_m: 1.5e6,
        primary_damping_n_s_per_m: 1.5e4,
        secondary_stiffness_n_per_m: 0.35e6,
        secondary_damping_n_s_per_m: 3.0e4,
        half_bogie_distance_m: 6.3,
        half_wheelbase_m: 1.1,
    })
}

pub fn aar5() -> Irregularity {
    Irregularity {
        spectrum: Spectrum::Aar { grade: 5 },
        extrapolate: Extrapolate::Formula,
        contact_filter: None,
    }
}

pub const PAPER_SPACING_M: f64 = 0.4284;
pub const HERTZ_N_PER_M: f64 = 1.189e9;
pub const SPEED_MPS: f64 = 80.0 / 3.6;
