//! `symtrack modes`: the natural frequencies of a finite rail, constant vs
//! frequency-dependent pad stiffness (docs/model.md, "Natural frequencies with frequency-dependent pads").

use super::JobError;
use crate::config::LoadedParams;
use crate::model::modes::{ModesResult, natural_frequencies};
use crate::predict::EngineInputs;

/// Schema tag of the modes document.
pub const MODES_SCHEMA: &str = "symtrack.modes/1";

/// The natural frequencies with the inputs they were computed from.
pub struct Modes {
    /// The engine inputs of the parameter set (its generator state).
    pub inputs: EngineInputs,
    /// Frequencies in Hz, constant and frequency-dependent pad stiffness.
    pub result: ModesResult,
}

/// The finite-rail natural frequencies of the parameter set (`modes:` section, generator as
/// configured).
pub fn compute(loaded: &LoadedParams) -> Result<Modes, JobError> {
    let inputs = loaded.build(None);
    let result = natural_frequencies(&inputs.track, &inputs.modes)?;
    Ok(Modes { inputs, result })
}

impl Modes {
    /// The document `symtrack modes --json` prints (schema `symtrack.modes/1`, Hz).
    pub fn document(&self) -> serde_json::Value {
        let r = &self.result;
        serde_json::json!({
            "schema": MODES_SCHEMA,
            "generator": self.inputs.track.generator.is_some(),
            "sleepers": self.inputs.track.sleeper.is_some(),
            "constant_hz": r.constant_hz,
            "frequency_dependent_hz": r.frequency_dependent_hz,
            "iterations": r.iterations,
            "uniform_mode_hz": r.uniform_mode_hz,
            "uniform_mode_fixed_point_hz": r.uniform_mode_fixed_point_hz,
            "pinned_pinned_hz": r.pinned_pinned_hz,
        })
    }
}
