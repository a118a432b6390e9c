//! The catalogue of responses a prediction reports (car body, bogies, wheelsets, rail at the
//! contacts and at the sensor point, contact forces): JSON name, PSD unit, and where each is read
//! from the pseudo response.

use crate::model::pem::PseudoResponse;
use std::f64::consts::PI;

/// A response the engine reports: JSON name, unit, and how it is read from the pseudo
/// response (accelerations are −ω² × displacement).
#[derive(Clone, Copy, Debug)]
pub struct Response {
    pub name: &'static str,
    pub unit: &'static str,
    source: Source,
}

#[derive(Clone, Copy, Debug)]
enum Source {
    Vehicle(usize),
    RailContact(usize),
    RailSensor,
    Force(usize),
}

const ACC: &str = "(m/s^2)^2/Hz";
const ANG: &str = "(rad/s^2)^2/Hz";
const FORCE: &str = "N^2/Hz";

/// Every response, in the order of the `predict --json` schema.
pub const RESPONSES: [Response; 19] = [
    Response {
        name: "car_body_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(0),
    },
    Response {
        name: "car_body_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(1),
    },
    Response {
        name: "bogie1_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(2),
    },
    Response {
        name: "bogie1_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(3),
    },
    Response {
        name: "bogie2_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(4),
    },
    Response {
        name: "bogie2_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(5),
    },
    Response {
        name: "wheelset1_accel",
        unit: ACC,
        source: Source::Vehicle(6),
    },
    Response {
        name: "wheelset2_accel",
        unit: ACC,
        source: Source::Vehicle(7),
    },
    Response {
        name: "wheelset3_accel",
        unit: ACC,
        source: Source::Vehicle(8),
    },
    Response {
        name: "wheelset4_accel",
        unit: ACC,
        source: Source::Vehicle(9),
    },
    Response {
        name: "rail_contact1_accel",
        unit: ACC,
        source: Source::RailContact(0),
    },
    Response {
        name: "rail_contact2_accel",
        unit: ACC,
        source: Source::RailContact(1),
    },
    Response {
        name: "rail_contact3_accel",
        unit: ACC,
        source: Source::RailContact(2),
    },
    Response {
        name: "rail_contact4_accel",
        unit: ACC,
        source: Source::RailContact(3),
    },
    Response {
        name: "rail_sensor_accel",
        unit: ACC,
        source: Source::RailSensor,
    },
    Response {
        name: "contact_force1",
        unit: FORCE,
        source: Source::Force(0),
    },
    Response {
        name: "contact_force2",
        unit: FORCE,
        source: Source::Force(1),
    },
    Response {
        name: "contact_force3",
        unit: FORCE,
        source: Source::Force(2),
    },
    Response {
        name: "contact_force4",
        unit: FORCE,
        source: Source::Force(3),
    },
];

impl Response {
    /// PSD value of this response from one pseudo response.
    pub(super) fn psd(&self, r: &PseudoResponse) -> f64 {
        let w2 = (2.0 * PI * r.freq_hz).powi(2);
        let acc = |z: num_complex::Complex64| w2 * w2 * z.norm_sqr();
        match self.source {
            Source::Vehicle(i) => acc(r.vehicle[i]),
            Source::RailContact(i) => acc(r.rail_contact[i]),
            Source::RailSensor => acc(r.rail_sensor),
            Source::Force(i) => r.contact_force[i].norm_sqr(),
        }
    }
}

/// Looks a response up by its JSON name.
pub fn response(name: &str) -> Option<&'static Response> {
    RESPONSES.iter().find(|o| o.name == name)
}
