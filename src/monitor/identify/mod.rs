//! Model-based identification of the track state from measured narrow-band spectra:
//! pad-stiffness scale and generator state of one passage with confidence intervals and a
//! likelihood-ratio test against the calibrated state, and the joint fit of several
//! healthy passages that calibrates a site. Shared by the node, replay, `symtrack
//! identify`/`calibrate` and `check` (docs/model.md, "Identification").
//!
//! Files, one step each: [`kernel`] (what a Welch bin measures; bin correlation),
//! [`grid`] (the track-state grid prepared once per site; per-passage spectra),
//! [`likelihood`] (the Gamma likelihood with the level and gain profiled out),
//! [`estimate`] (maximum likelihood, intervals), [`glrt`] (the test, composite-likelihood
//! corrected), [`sequential`] (the CUSUM across passages), [`passage`] (a monitor result as
//! input), [`stage`] (the monitor's per-passage stage: settings, the grid kept per declared
//! track state), `error`.
//!
//! What is identified: the pad stiffness K0 (as a scale on the calibrated K0, on a log grid
//! with cubic interpolation) and the generator (as calibrated or flipped). Not identified
//! here: the pad's frequency exponent and damping and the contact stiffness — they are
//! fixed at the calibrated parameter file; a mismatch there shows as a poor deviance per
//! bin. The passage speed is taken as measured (the vehicle's lag ripple makes the model
//! sensitive to it; see docs/model.md, "Identification").

mod error;
pub mod estimate;
pub mod glrt;
pub mod grid;
pub mod kernel;
pub mod likelihood;
pub mod passage;
pub mod sequential;
pub mod stage;

pub use error::IdentifyError;
pub use estimate::{IdentifyConfig, PassageData, TrackStateFit, fit};
pub use glrt::{Glrt, wilks_threshold};
pub use grid::{GridSpec, SpeedSpectra, TrackGrid};
pub use likelihood::{MAX_BIN_CORRELATION, MeasuredBins};
pub use passage::passage_data;
pub use sequential::{Cusum, CusumConfig, CusumState, Drift, passage_score, siegmund_arl};
pub use stage::{
    IdentificationSettings, IdentificationStage, PassageIdentification, SequentialState,
};
