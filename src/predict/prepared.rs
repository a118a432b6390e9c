//! The speed-independent part of a prediction, prepared once per track state.

use super::error::PredictError;
use super::grid::FrequencyGrid;
use super::inputs::EngineInputs;
use super::responses::{PsdTable, excitation_grid, psd_reference};
use super::summary::{Prediction, summarise, summarise_reference};
use super::{coupled_model, predict};
use crate::model::pem::{CondensedFrequency, TrackMethod};
use crate::model::track::Track;
use crate::model::vehicle::Vehicle;

/// The speed-independent part of [`predict`] for one track state on one grid: per grid
/// frequency the rail receptances at the four contacts and the sensor, the condensed vehicle
/// and the factorised coupled 4×4 matrix ([`CondensedFrequency`]).
///
/// The vehicle stands on the track and the irregularity moves under it (docs/model.md,
/// "Coupled pseudo-excitation solve"), so
/// none of this depends on the speed; the speed (and the irregularity spectrum) enter only
/// through the pseudo excitation r̃ = √S_r(f; v) e^{−iωt_j(v)}. Prepare once per track state
/// (generator, pad temperature, configuration) and call [`predict_prepared`] per passage.
///
/// Valid for the inputs it was built from, except `speed_mps` and `irregularity`:
/// [`matches`](Self::matches) tells. Every track method is supported (finite-element
/// receptances are speed-independent too).
#[derive(Clone, Debug)]
pub struct PreparedTrack {
    track: Track,
    vehicle: Vehicle,
    hertz_n_per_m: f64,
    track_method: TrackMethod,
    contact_phase_m: f64,
    sensor_offset_m: f64,
    grid: FrequencyGrid,
    freq: Vec<f64>,
    condensed: Vec<CondensedFrequency>,
}

impl PreparedTrack {
    /// Evaluates the receptances and the vehicle condensation on every frequency of `grid`
    /// (the cost of a full prediction minus the per-speed tail). Fails with the error
    /// [`predict`] would give for these inputs at any speed: the first failing frequency,
    /// in grid order, receptance before vehicle.
    pub fn new(inputs: &EngineInputs, grid: &FrequencyGrid) -> Result<PreparedTrack, PredictError> {
        let freq = grid.frequencies();
        // The speed only sets `CoupledModel::speed_mps`, which the track and vehicle parts
        // never read.
        let model = coupled_model(inputs, inputs.speed_mps)?;
        let mut condensed = Vec::with_capacity(freq.len());
        model.condense_grid(&freq, |c| condensed.push(c.clone()))?;
        Ok(PreparedTrack {
            track: inputs.track.clone(),
            vehicle: inputs.vehicle,
            hertz_n_per_m: inputs.hertz_n_per_m,
            track_method: inputs.track_method,
            contact_phase_m: inputs.contact_phase_m,
            sensor_offset_m: inputs.sensor_offset_m,
            grid: *grid,
            freq,
            condensed,
        })
    }

    /// Whether this preparation holds for `inputs` on `grid` (everything that determines
    /// it compares equal; speed and irregularity are free).
    pub fn matches(&self, inputs: &EngineInputs, grid: &FrequencyGrid) -> bool {
        self.grid == *grid
            && self.track == inputs.track
            && self.vehicle == inputs.vehicle
            && self.hertz_n_per_m == inputs.hertz_n_per_m
            && self.track_method == inputs.track_method
            && self.contact_phase_m == inputs.contact_phase_m
            && self.sensor_offset_m == inputs.sensor_offset_m
    }

    /// The grid this preparation was built on.
    pub fn grid(&self) -> FrequencyGrid {
        self.grid
    }

    /// The grid frequencies (Hz).
    pub fn frequencies(&self) -> &[f64] {
        &self.freq
    }

    /// Per-frequency condensed quantities, in grid order.
    pub fn condensed(&self) -> &[CondensedFrequency] {
        &self.condensed
    }
}

/// [`predict`] from a [`PreparedTrack`]: only the per-speed work (pseudo excitation, the
/// response matrix applied to it, PSDs, peaks, bands). Bit-identical to `predict(inputs,
/// speed_mps, grid, pad_valid_max_hz)`: the prepared quantities are the operands `predict`
/// computes on its way (same functions, same arguments), and the per-speed tail runs the
/// same operations in the same order. If `prepared` does not [match](PreparedTrack::matches)
/// `inputs` and `grid`, falls back to [`predict`].
pub fn predict_prepared(
    prepared: &PreparedTrack,
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
) -> Result<Prediction, PredictError> {
    if !prepared.matches(inputs, grid) {
        return predict(inputs, speed_mps, grid, pad_valid_max_hz);
    }
    let r = excitation_grid(inputs, speed_mps, &prepared.freq);
    let mut table = PsdTable::with_capacity(prepared.freq.len());
    table.extend(&prepared.condensed, &r);
    Ok(summarise(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        prepared.freq.clone(),
        &table,
    ))
}

/// [`predict_prepared`] the straightforward way: per frequency libm's phase factors
/// ([`pseudo_excitation`](crate::model::pem::pseudo_excitation)), the responses and their
/// PSDs one at a time, then peaks, RMS and bands per response with [`find_peaks`],
/// [`trapezoid`] and the band integral. The reference the fast per-passage path is tested
/// and benchmarked against: its phase factors differ from libm's by a few ulps, everything
/// else is the same operations (tests/predict_prepared.rs).
///
/// [`find_peaks`]: super::find_peaks
/// [`trapezoid`]: super::trapezoid
pub fn predict_prepared_reference(
    prepared: &PreparedTrack,
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
) -> Result<Prediction, PredictError> {
    if !prepared.matches(inputs, grid) {
        return predict(inputs, speed_mps, grid, pad_valid_max_hz);
    }
    Ok(summarise_reference(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        prepared.freq.clone(),
        psd_reference(&prepared.condensed, inputs, speed_mps),
    ))
}
