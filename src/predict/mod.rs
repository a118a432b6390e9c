//! The prediction pipeline shared by the CLI, the monitor and the simulations: build the
//! coupled model for one speed, evaluate the pseudo responses on a frequency grid, and summarise
//! them as PSDs, peaks and 1/3-octave bands.
//!
//! * [`EngineInputs`] — the typed physics (track, vehicle, contact, irregularity);
//! * [`FrequencyGrid`] — where to evaluate;
//! * [`predict`] — one speed, from scratch; [`PreparedTrack`] + [`predict_prepared`] — the same,
//!   bit for bit, with the speed-independent part computed once per track state;
//! * [`RESPONSES`] — what is reported; [`Prediction`] — the result (`symtrack.predict/1`).

mod error;
mod grid;
mod inputs;
mod prepared;
mod responses;
mod summary;
pub mod wayside;

pub use error::PredictError;
pub use grid::FrequencyGrid;
pub use inputs::EngineInputs;
pub use prepared::{PreparedTrack, predict_prepared, predict_prepared_reference};
pub use responses::{RESPONSES, Response, response};
pub use summary::{
    BandTable, Ordered, PEAKS_PER_OUTPUT, PREDICT_SCHEMA, Peak, Prediction, find_peaks, trapezoid,
};

use crate::model::pem::{CoupledModel, PseudoResponse, SolveError};
use responses::{PsdTable, excitation_grid};
use summary::summarise;

/// Pseudo responses on a grid.
pub fn pseudo_responses(
    model: &CoupledModel,
    freq_hz: &[f64],
) -> Result<Vec<PseudoResponse>, SolveError> {
    freq_hz.iter().map(|&f| model.pseudo_response(f)).collect()
}

/// Builds the coupled model for `inputs` at `speed_mps`.
pub fn coupled_model(inputs: &EngineInputs, speed_mps: f64) -> Result<CoupledModel, SolveError> {
    CoupledModel::new(
        inputs.vehicle,
        inputs.hertz_n_per_m,
        &inputs.track,
        inputs.track_method,
        inputs.irregularity.clone(),
        speed_mps,
        inputs.contact_phase_m,
        inputs.sensor_offset_m,
    )
}

/// [`predict`] with the vehicle-frame PSDs averaged over `phases` positions of the vehicle
/// within the support period (docs/model.md, "Position averaging over the support period"):
/// wheel 1 at ξ_j = contact_phase_m + j·l/phases (wrapped into the span), j = 0…phases−1,
/// the wheels keeping their spacings and the sensor its offset; every PSD is the mean of the
/// frozen-phase PSDs, then peaks, bands and RMS are taken of the mean. `phases ≤ 1` is
/// [`predict`] itself, bit for bit.
pub fn predict_position_averaged(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
    phases: usize,
) -> Result<Prediction, PredictError> {
    if phases <= 1 {
        return predict(inputs, speed_mps, grid, pad_valid_max_hz);
    }
    let freq = grid.frequencies();
    let l = inputs.track.spacing_m;
    // The excitation does not depend on where the vehicle stands in the span.
    let r = excitation_grid(inputs, speed_mps, &freq);
    let mut sum = PsdTable::with_capacity(freq.len());
    for j in 0..phases {
        let mut at = inputs.clone();
        let xi = inputs.contact_phase_m + j as f64 * l / phases as f64;
        at.contact_phase_m = if xi >= l { xi - l } else { xi };
        let model = coupled_model(&at, speed_mps)?;
        let table = psd_table(&model, &freq, &r)?;
        if j == 0 {
            sum = table;
        } else {
            sum.accumulate(&table);
        }
    }
    sum.scale(1.0 / phases as f64);
    Ok(summarise(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        freq,
        &sum,
    ))
}

/// The PSD rows of `model` on `freq_hz` for the excitation `r` (one per frequency).
fn psd_table(
    model: &CoupledModel,
    freq_hz: &[f64],
    r: &[[crate::model::linalg::C64; 4]],
) -> Result<PsdTable, SolveError> {
    let mut table = PsdTable::with_capacity(freq_hz.len());
    let mut next = r.iter();
    model.condense_grid(freq_hz, |c| {
        // condense_grid hands one condensation per frequency, in grid order.
        if let Some(r) = next.next() {
            table.push(c, r);
        }
    })?;
    Ok(table)
}

/// Runs the prediction at `speed_mps` on `grid`; `pad_valid_max_hz` is the upper end of the
/// pad law's measured range (only for the warning).
pub fn predict(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
) -> Result<Prediction, PredictError> {
    let freq = grid.frequencies();
    let model = coupled_model(inputs, speed_mps)?;
    let r = excitation_grid(inputs, speed_mps, &freq);
    let table = psd_table(&model, &freq, &r)?;
    Ok(summarise(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        freq,
        &table,
    ))
}
