//! Error type of the measurement-statistics library.

use thiserror::Error;

/// Everything that can go wrong when estimating or judging a spectrum.
///
/// Messages name the offending field or value and the allowed range, so they
/// can be shown to an operator unchanged.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum SpectraError {
    /// The sample rate is not a positive finite number.
    #[error("sample_rate_hz = {value} is invalid: must be finite and > 0")]
    InvalidSampleRate {
        /// Value given.
        value: f64,
    },
    /// A configuration field is out of range.
    #[error("config field `{field}` = {value} is invalid: allowed {allowed}")]
    InvalidConfig {
        /// Field name as spelled in the config file.
        field: &'static str,
        /// Value given, formatted.
        value: String,
        /// Allowed range, in words.
        allowed: &'static str,
    },
    /// A batch record is shorter than one segment.
    #[error(
        "record has {got} samples but segment_len = {needed}: need at least one full segment \
         (shorten segment_len or record longer)"
    )]
    NotEnoughSamples {
        /// Segment length (samples).
        needed: usize,
        /// Samples available.
        got: usize,
    },
    /// A streaming estimate was requested before any segment completed.
    #[error(
        "no complete segment yet: longest contiguous run is {longest_run} samples, \
         segment_len = {segment_len}"
    )]
    NoCompleteSegment {
        /// Longest contiguous run of valid samples seen (samples).
        longest_run: u64,
        /// Segment length (samples).
        segment_len: usize,
    },
    /// A batch record contains NaN or ±inf.
    #[error("sample {index} is {value}: samples must be finite")]
    NonFiniteSample {
        /// Index of the first bad sample.
        index: usize,
        /// Its value (NaN, inf or -inf).
        value: f64,
    },
    /// Every valid sample is exactly zero (dead or disconnected sensor).
    #[error("all {len} valid samples are exactly zero: sensor dead or disconnected")]
    AllZero {
        /// Number of samples.
        len: u64,
    },
    /// Clipping was detected and the quality config asks to reject clipped records.
    #[error(
        "clipped record: {run_len} consecutive samples equal to {value} (|x| at full scale) \
         starting at sample {start_sample}; reject_clipped = true"
    )]
    Clipped {
        /// The constant value.
        value: f64,
        /// Length of the longest such run (samples).
        run_len: u64,
        /// Index (in received samples) where it starts.
        start_sample: u64,
    },
    /// A block's sequence number does not increase.
    #[error("block seq = {got} is not after the previous block seq = {previous}: block ignored")]
    SequenceNotIncreasing {
        /// Sequence number of the previous accepted block.
        previous: u64,
        /// Sequence number given.
        got: u64,
    },
    /// A block's start time is before the end of the previous block.
    #[error(
        "block start_time_s = {got_s} is {} s before the expected {expected_s} s \
         (more than half a sample): overlapping data, block ignored",
        expected_s - got_s
    )]
    TimeWentBackwards {
        /// Expected start time (end of the previous block), s.
        expected_s: f64,
        /// Start time given, s.
        got_s: f64,
    },
    /// A block's start time is NaN or infinite.
    #[error("block start_time_s = {value} is invalid: must be finite")]
    NonFiniteTimestamp {
        /// Value given.
        value: f64,
    },
    /// Confidence level outside (0, 1).
    #[error("confidence = {value} is invalid: allowed range (0, 1) exclusive")]
    InvalidConfidence {
        /// Value given.
        value: f64,
    },
    /// Degrees of freedom not a positive finite number.
    #[error("edof = {value} is invalid: must be finite and > 0")]
    InvalidEdof {
        /// Value given.
        value: f64,
    },
    /// Two inputs that must have equal lengths do not.
    #[error("`{what}` has length {got}, expected {expected}")]
    LengthMismatch {
        /// Name of the input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
}
