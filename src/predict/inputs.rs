//! What the engine needs, as typed model values (SI units, per rail).

use crate::model::irregularity::Irregularity;
use crate::model::modes::ModeSettings;
use crate::model::pem::TrackMethod;
use crate::model::track::Track;
use crate::model::vehicle::Vehicle;

/// The physics of one prediction: track, vehicle, contact, irregularity, speed and the
/// solver options. Built from a parameter file by the configuration layer, or by hand.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineInputs {
    /// Rail, pads, supports, optional sleeper layer and generator.
    pub track: Track,
    /// The 10-DOF vehicle, per rail.
    pub vehicle: Vehicle,
    /// Linearised Hertz contact stiffness k_h (N/m).
    pub hertz_n_per_m: f64,
    /// Static wheel load P0 the contact is linearised at (N).
    pub static_wheel_load_n: f64,
    /// Vertical profile irregularity spectrum and its extrapolation policy.
    pub irregularity: Irregularity,
    /// Default speed (m/s); every prediction takes its own speed argument.
    pub speed_mps: f64,
    /// How the rail receptance is computed.
    pub track_method: TrackMethod,
    /// Position of wheel 1 within its span, from the left support (m).
    pub contact_phase_m: f64,
    /// Rail output point relative to wheel 1 (m, positive towards the front).
    pub sensor_offset_m: f64,
    /// Natural-frequency analysis settings.
    pub modes: ModeSettings,
}
