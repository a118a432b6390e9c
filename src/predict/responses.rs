//! The catalogue of responses a prediction reports (car body, bogies, wheelsets, rail at the
//! contacts and at the sensor point, contact forces): JSON name, PSD unit, and where each is read
//! from the pseudo response.

use super::inputs::EngineInputs;
use crate::model::pem::{CondensedFrequency, RESPONSE_COUNT, pseudo_excitation};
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
    /// Row of this response in [`CondensedFrequency::response_matrix`].
    fn row(&self) -> usize {
        match self.source {
            Source::Vehicle(i) => i,
            Source::RailContact(i) => 10 + i,
            Source::RailSensor => 14,
            Source::Force(i) => 15 + i,
        }
    }

    /// Whether the PSD is of the acceleration (ω⁴ × displacement PSD) rather than the
    /// response itself (forces).
    fn is_acceleration(&self) -> bool {
        !matches!(self.source, Source::Force(_))
    }
}

/// Looks a response up by its JSON name.
pub fn response(name: &str) -> Option<&'static Response> {
    RESPONSES.iter().find(|o| o.name == name)
}

/// The PSDs of every response on a grid, filled frequency by frequency (in grid order) from
/// the condensed coupled solve. `predict` and `predict_prepared` both fill it through
/// [`push`](Self::push), so their PSDs are the same operations on the same operands.
pub(super) struct PsdTable {
    psd: Vec<Vec<f64>>,
}

impl PsdTable {
    pub fn with_capacity(n: usize) -> Self {
        PsdTable {
            psd: (0..RESPONSES.len())
                .map(|_| Vec::with_capacity(n))
                .collect(),
        }
    }

    /// Appends the PSDs at `c.freq_hz` for the pseudo excitation of `inputs` at
    /// `speed_mps`: S_y = |R r̃|² (× ω⁴ for accelerations).
    #[inline]
    pub fn push(&mut self, c: &CondensedFrequency, inputs: &EngineInputs, speed_mps: f64) {
        let r = pseudo_excitation(&inputs.vehicle, &inputs.irregularity, speed_mps, c.freq_hz);
        let y: [_; RESPONSE_COUNT] = c.responses(&r);
        let w2 = (2.0 * PI * c.freq_hz).powi(2);
        let w4 = w2 * w2;
        for (o, psd) in RESPONSES.iter().zip(self.psd.iter_mut()) {
            let s = y[o.row()].norm_sqr();
            psd.push(if o.is_acceleration() { w4 * s } else { s });
        }
    }

    /// Adds `other` into this table, frequency by frequency (both on the same grid).
    pub fn accumulate(&mut self, other: &PsdTable) {
        for (a, b) in self.psd.iter_mut().zip(&other.psd) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }

    /// Multiplies every PSD by `factor` (1/N of an N-term sum).
    pub fn scale(&mut self, factor: f64) {
        for a in &mut self.psd {
            for x in a.iter_mut() {
                *x *= factor;
            }
        }
    }

    /// The PSD arrays named after their responses, in [`RESPONSES`] order.
    pub fn into_named(self) -> Vec<(String, Vec<f64>)> {
        RESPONSES
            .iter()
            .zip(self.psd)
            .map(|(o, p)| (o.name.to_string(), p))
            .collect()
    }
}
