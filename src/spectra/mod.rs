//! Measurement statistics for wayside accelerometer records (docs/model.md, "Measurement side").
//!
//! Pure computation: no I/O, no ROS. The pieces, in the order a passage is
//! processed:
//!
//! 1. [`welch`] / [`WelchStream`] — one-sided Welch PSD in (m/s²)²/Hz for an
//!    acceleration record in m/s², with exactly the scaling of
//!    `scipy.signal.welch(..., scaling="density")` (periodic windows, mean or
//!    linear detrend). The streaming form accepts blocks of any size, detects
//!    gaps from sequence numbers, timestamps or non-finite samples, never lets
//!    a segment straddle a gap, keeps bounded memory, and equals the batch
//!    result bit for bit on the same contiguous samples.
//! 2. [`quality`] — NaN/inf, all-zero and clipping checks with explicit reasons.
//! 3. [`edof`] and [`confidence`] — equivalent degrees of freedom of bins and
//!    bands (window-, overlap- and gap-aware) and chi-square intervals.
//! 4. [`bands`] and [`WelchEstimate::band_spectrum`] — IEC 61260-1 one-third-octave
//!    and octave aggregation; bands with fewer than 2 full bins are marked
//!    unresolved rather than silently averaged.
//! 5. [`deviation`] — per-band comparison with a prediction: flags
//!    (Low/High/Consistent/Unresolved/Excluded), severities, a passage verdict
//!    with the most deviating bands, and escalation of persistent deviations.
//! 6. [`SpectraConfig`] — all settings in one `serde` block
//!    (`deny_unknown_fields`, every field defaulted).
//!
//! # Example
//!
//! ```
//! use symtrack::spectra::*;
//!
//! // 4 s of a 0.1 m/s² rms, 12.8 kHz accelerometer record (deterministic
//! // pseudo-noise here; a real record comes from the sensor).
//! let fs_hz = 12_800.0;
//! let mut state = 1u64;
//! let accel_m_s2: Vec<f64> = (0..51_200)
//!     .map(|_| {
//!         state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
//!         0.1 * 12f64.sqrt() * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
//!     })
//!     .collect();
//!
//! // Welch PSD, Hann 4096 with 50 % overlap (the defaults).
//! let config = WelchConfig::default();
//! let est = welch(&accel_m_s2, fs_hz, &config, &QualityConfig::default())?;
//! assert_eq!(est.n_segments, 24);
//! assert!((est.mean_square() / 0.01 - 1.0).abs() < 0.05); // Parseval: ≈ σ² = 0.01 (m/s²)²
//!
//! // The same samples streamed in blocks of 1000 give the identical estimate.
//! let mut stream = WelchStream::new(fs_hz, config, QualityConfig::default())?;
//! for (seq, block) in accel_m_s2.chunks(1000).enumerate() {
//!     stream.push_block(block, BlockMeta { seq: Some(seq as u64), start_time_s: None })?;
//! }
//! assert_eq!(stream.estimate()?.psd, est.psd);
//!
//! // One-third-octave bands and a predicted PSD (here the exact flat one) on a
//! // log grid: band integration needs ≥ 2 model points inside each band.
//! let bands = est.band_spectrum(BandKind::ThirdOctave, 1.0, fs_hz / 2.0);
//! let model_freq_hz: Vec<f64> = (0..2000).map(|i| 0.5 * 12_800f64.powf(i as f64 / 1999.0)).collect();
//! let model_psd = vec![2.0 * 0.01 / fs_hz; 2000]; // (m/s²)²/Hz
//! let predicted = predicted_band_mean_squares(&model_freq_hz, &model_psd, &bands);
//!
//! let cfg = DeviationConfig::default(); // 99 % confidence, 3 dB margin
//! let channel = evaluate_channel("rail_z", &bands, &predicted, fs_hz, &cfg)?;
//! let mut passage = evaluate_passage(vec![channel], &cfg);
//! assert_eq!(passage.severity, Severity::Ok);
//! let b = &passage.channels[0].bands[0];
//! assert_eq!(b.flag, DeviationFlag::Unresolved); // 1.25 Hz band: narrower than a bin
//!
//! // Persistence across passages (default: flagged in 3 of the last 5).
//! let mut tracker = PersistenceTracker::new(cfg.persistence.clone())?;
//! assert!(tracker.update(&mut passage).is_empty());
//! # Ok::<(), SpectraError>(())
//! ```
pub mod bands;
pub mod confidence;
pub mod deviation;
pub mod edof;
pub mod error;
pub mod quality;
pub mod settings;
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
pub use settings::SpectraConfig;
pub use stream::{BlockMeta, BlockReport, Gap, GapReason, WelchStream};
pub use welch::{BandEstimate, BandSpectrum, Detrend, WelchConfig, WelchEstimate, welch};
pub use window::WindowKind;
