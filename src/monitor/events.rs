//! What goes into the monitor: decoded messages and timer ticks, and why an input can be
//! rejected.

use crate::msgs::{AccelerationBlock, MsgError, RosMessage, TrackState, TrainPassage};
use serde::Serialize;

/// One input of the state machine.
#[derive(Clone, Debug)]
pub enum Event {
    Block(AccelerationBlock),
    Passage(TrainPassage),
    Track(TrackState),
    /// Periodic timer: emits diagnostics (staleness).
    Tick,
}

/// Why an input was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BadCause {
    /// Block with NaN or infinite samples.
    NonFiniteSamples,
    /// Block with sample rate ≤ 0 or not finite.
    BadSampleRate,
    /// Block without samples.
    EmptyBlock,
    /// Block from a sensor not in the configuration.
    UnknownSensor,
    /// Passage speed ≤ 0, > 150 m/s or not finite.
    BadSpeed,
    /// Passage end before its start.
    EndBeforeStart,
    /// Message that could not be decoded (counted by the caller via
    /// [`Monitor::count_bad`](super::Monitor::count_bad)).
    Undecodable,
    /// The prediction failed for this passage.
    PredictionFailed,
    /// Track state with an unknown irregularity class.
    UnknownIrregularityClass,
    /// A sensor without usable samples in a passage, or its evaluation failed.
    NoUsableData,
    /// Sample (e.g. `sensor_msgs/Imu`) whose stamp is not later than the previous one.
    NonIncreasingStamp,
    /// Message whose log time is ≥ 2^63 ns (past year 2262): outside the signed stamp range
    /// every comparison uses; dropped before it can move the pipeline's clock.
    BadLogTime,
    /// Block or passage stamped more than `max_stamp_skew_s` away from its log time (a clock
    /// at 1970, a year in the future).
    StampOutOfRange,
    /// Block spanning more than `max_block_s` (samples / rate) or holding more than
    /// [`MAX_BLOCK_SAMPLES`](super::imu::MAX_BLOCK_SAMPLES) samples (2^20, 4 MiB of `f32`).
    BlockTooLong,
    /// Passage lasting longer than `max_passage_s`.
    PassageTooLong,
    /// Passage dropped because `max_pending_passages` passages were already waiting.
    TooManyPendingPassages,
    /// Buffered block the passage's Welch stream refused (it starts before the previous one
    /// ends, or repeats / goes back in sequence number): counted once per passage evaluation
    /// that meets it.
    BlockOutOfOrder,
    /// A fixed wayside sensor whose blocks in a passage have another sample rate than the one
    /// its pass-by prediction was made for (its last rate before the passage message, or the
    /// configured one): the sensor is not judged in that passage.
    SampleRateMismatch,
}

impl BadCause {
    pub fn name(self) -> &'static str {
        match self {
            BadCause::NonFiniteSamples => "non_finite_samples",
            BadCause::BadSampleRate => "bad_sample_rate",
            BadCause::EmptyBlock => "empty_block",
            BadCause::UnknownSensor => "unknown_sensor",
            BadCause::BadSpeed => "bad_speed",
            BadCause::EndBeforeStart => "end_before_start",
            BadCause::Undecodable => "undecodable",
            BadCause::PredictionFailed => "prediction_failed",
            BadCause::UnknownIrregularityClass => "unknown_irregularity_class",
            BadCause::NoUsableData => "no_usable_data",
            BadCause::NonIncreasingStamp => "non_increasing_stamp",
            BadCause::BadLogTime => "bad_log_time",
            BadCause::StampOutOfRange => "stamp_out_of_range",
            BadCause::BlockTooLong => "block_too_long",
            BadCause::PassageTooLong => "passage_too_long",
            BadCause::TooManyPendingPassages => "too_many_pending_passages",
            BadCause::BlockOutOfOrder => "block_out_of_order",
            BadCause::SampleRateMismatch => "sample_rate_mismatch",
        }
    }
}

/// Maximum accepted passage speed (m/s).
pub const MAX_SPEED_MPS: f64 = 150.0;

/// Log times at or above this (2^63 ns, year 2262) are rejected ([`BadCause::BadLogTime`]).
pub const MAX_LOG_TIME_NS: u64 = 1 << 63;

/// Decodes a bag message on a known type into an [`Event`]; `Ok(None)` for other types.
pub fn decode_event(type_name: &str, data: &[u8]) -> Result<Option<Event>, MsgError> {
    Ok(Some(match type_name {
        AccelerationBlock::TYPE_NAME => Event::Block(AccelerationBlock::from_cdr(data)?),
        TrainPassage::TYPE_NAME => Event::Passage(TrainPassage::from_cdr(data)?),
        TrackState::TYPE_NAME => Event::Track(TrackState::from_cdr(data)?),
        _ => return Ok(None),
    }))
}
