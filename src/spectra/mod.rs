//! Measurement statistics for wayside accelerometer records.
pub mod bands;
pub mod confidence;
pub mod deviation;
pub mod edof;
pub mod error;
pub mod quality;
pub mod stream;
pub mod welch;
pub mod window;

pub use bands::{Band, BandKind, band_mean_square_from_grid, bands_between};
pub use confidence::{ConfidenceFactors, chi2_quantile, confidence_factors};
pub use deviation::{
    BandDeviation, ChannelReport, DeviationConfig, DeviationFlag, ExclusionReason, PassageReport,
    PersistenceConfig, PersistenceTracker, PersistentDeviation, Severity, TopDeviation,
    evaluate_channel, evaluate_passage, predicted_band_mean_squares,
};
pub use error::SpectraError;
pub use quality::{ClipEvent, QualityConfig, QualityReport};
pub use stream::{BlockMeta, BlockReport, Gap, GapReason, WelchStream};
pub use welch::{BandEstimate, BandSpectrum, Detrend, WelchConfig, WelchEstimate, welch};
pub use window::WindowKind;
