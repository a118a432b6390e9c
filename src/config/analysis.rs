//! The `analysis:` section → what a prediction runs on: the frequency grid, and the one
//! prediction of the configured vehicle-frame outputs that `predict --json` and the Python
//! package return.

use super::{GridSpacing, LoadedParams};
use crate::predict::{FrequencyGrid, PredictError, Prediction, predict_position_averaged};

impl LoadedParams {
    /// `analysis.points` frequencies over `[analysis.fmin_hz, analysis.fmax_hz]` (Hz),
    /// spaced as `analysis.spacing`.
    pub fn frequency_grid(&self) -> FrequencyGrid {
        let a = &self.params.analysis;
        FrequencyGrid {
            fmin_hz: a.fmin_hz,
            fmax_hz: a.fmax_hz,
            points: a.points,
            log: a.spacing == GridSpacing::Log,
        }
    }

    /// The vehicle-frame prediction at the configured speed on the configured grid, with the
    /// pad's frequency-dependent law valid up to `track.pad.valid_max_hz`, averaged over
    /// `analysis.position_average_phases` wheel phases in the span (1: the single frozen
    /// phase, bit for bit `predict::predict`).
    pub fn predict(&self) -> Result<Prediction, PredictError> {
        let inputs = self.build(None);
        predict_position_averaged(
            &inputs,
            inputs.speed_mps,
            &self.frequency_grid(),
            self.params.track.pad.valid_max_hz,
            self.params.analysis.position_average_phases,
        )
    }
}
