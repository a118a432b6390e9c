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

pub use error::PredictError;
pub use grid::FrequencyGrid;
pub use inputs::EngineInputs;
pub use prepared::{PreparedTrack, predict_prepared};
pub use responses::{RESPONSES, Response, response};
pub use summary::{
    BandTable, Ordered, PEAKS_PER_OUTPUT, PREDICT_SCHEMA, Peak, Prediction, find_peaks, trapezoid,
};

use crate::model::pem::{CoupledModel, PseudoResponse, SolveError};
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
    let responses = pseudo_responses(&model, &freq)?;
    Ok(summarise(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        freq,
        &responses,
    ))
}
