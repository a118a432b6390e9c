//! What a run returns: sensor series at the output rate, per-wheel series for checks, and
//! the inputs actually used (fitted pad, Hertz coefficient, irregularity realisation).

use super::error::TimeDomainWarning;
use super::irregularity::IrregularityRealisation;
use super::pad_fit::PadFit;
use crate::model::track::Track;
use std::io::Write;

/// Series of one rail sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorRecord {
    pub id: String,
    pub position_m: f64,
    /// Vertical rail acceleration, positive downward (m/s²).
    pub acceleration_m_s2: Vec<f64>,
    /// Vertical rail displacement, positive downward (m).
    pub displacement_m: Vec<f64>,
}

/// Series of one wheel.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelRecord {
    pub car: usize,
    /// Wheel index within the car (0 = front).
    pub wheel: usize,
    /// Position at t = 0 (m); the wheel runs at the train speed.
    pub start_position_m: f64,
    /// Static load (N).
    pub static_load_n: f64,
    /// Smallest and largest contact force over all integration steps (N); the decimated
    /// series can ring around lift-offs and impacts, these cannot.
    pub min_contact_force_n: f64,
    pub max_contact_force_n: f64,
    /// Contact force, positive in compression, total (static + dynamic) (N).
    pub contact_force_n: Vec<f64>,
    /// Rail displacement under the wheel (m).
    pub rail_displacement_m: Vec<f64>,
    /// Wheel displacement (m).
    pub wheel_displacement_m: Vec<f64>,
    /// Wheel acceleration (m/s²).
    pub wheel_acceleration_m_s2: Vec<f64>,
    /// Irregularity under the wheel (m, positive = dip), sampled exactly (not filtered).
    pub irregularity_m: Vec<f64>,
}

/// Loss-of-contact statistics over the integration steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LossOfContact {
    /// Wheel·steps with zero contact force.
    pub wheel_steps: u64,
    /// Separate losses (a wheel going from contact to no contact).
    pub events: u64,
}

/// Finite-rail summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RailSummary {
    pub range_m: (f64, f64),
    pub undamped_range_m: (f64, f64),
    pub elements_per_span: usize,
    pub dofs: usize,
}

/// The result of [`simulate`](super::simulate).
#[derive(Clone, Debug)]
pub struct TimeDomainResult {
    /// Output sample rate (Hz); sample m is at t = m / rate.
    pub sample_rate_hz: f64,
    /// Integration step (s) and steps per output sample.
    pub dt_s: f64,
    pub substeps: usize,
    pub speed_mps: f64,
    pub sensors: Vec<SensorRecord>,
    pub wheels: Vec<WheelRecord>,
    /// The fitted pad and its error against the configured one.
    pub pad_fit: PadFit,
    /// The track as simulated: the configured one with the fitted Maxwell pad, for
    /// frequency-domain checks on the identical pad.
    pub track: Track,
    /// Hertz coefficient C_H (N/m^{3/2}).
    pub hertz_coefficient: f64,
    pub irregularity: Option<IrregularityRealisation>,
    pub loss_of_contact: LossOfContact,
    pub rail: RailSummary,
    pub warnings: Vec<TimeDomainWarning>,
}

impl TimeDomainResult {
    pub fn samples(&self) -> usize {
        self.sensors
            .first()
            .map(|s| s.acceleration_m_s2.len())
            .or_else(|| self.wheels.first().map(|w| w.contact_force_n.len()))
            .unwrap_or(0)
    }

    /// Time of output sample `m` (s).
    pub fn time_s(&self, m: usize) -> f64 {
        m as f64 / self.sample_rate_hz
    }

    /// Position of wheel record `w` at time `t_s` (m).
    pub fn wheel_position_m(&self, w: usize, t_s: f64) -> f64 {
        self.wheels[w].start_position_m + self.speed_mps * t_s
    }

    /// Writes the sensor accelerations as CSV: `time_s,<id>,…` one row per sample.
    pub fn write_sensor_csv<W: Write>(&self, mut out: W) -> std::io::Result<()> {
        write!(out, "time_s")?;
        for s in &self.sensors {
            write!(out, ",{}", s.id.replace([',', '\n', '"'], "_"))?;
        }
        writeln!(out)?;
        for m in 0..self.samples() {
            write!(out, "{:.9}", self.time_s(m))?;
            for s in &self.sensors {
                write!(out, ",{:.9e}", s.acceleration_m_s2[m])?;
            }
            writeln!(out)?;
        }
        Ok(())
    }

    /// Writes the wheel series as CSV: `time_s, then per wheel position_m, force_n,
    /// rail_m, wheel_m, irregularity_m`.
    pub fn write_wheel_csv<W: Write>(&self, mut out: W) -> std::io::Result<()> {
        write!(out, "time_s")?;
        for w in &self.wheels {
            let p = format!("car{}_wheel{}", w.car + 1, w.wheel + 1);
            write!(
                out,
                ",{p}_position_m,{p}_force_n,{p}_rail_m,{p}_wheel_m,{p}_irregularity_m"
            )?;
        }
        writeln!(out)?;
        for m in 0..self.samples() {
            let t = self.time_s(m);
            write!(out, "{t:.9}")?;
            for (i, w) in self.wheels.iter().enumerate() {
                write!(
                    out,
                    ",{:.6},{:.6e},{:.9e},{:.9e},{:.9e}",
                    self.wheel_position_m(i, t),
                    w.contact_force_n[m],
                    w.rail_displacement_m[m],
                    w.wheel_displacement_m[m],
                    w.irregularity_m[m]
                )?;
            }
            writeln!(out)?;
        }
        Ok(())
    }
}
