//! The sans-I/O monitoring pipeline shared by the live node and `symtrack replay`: decoded
//! `symtrack_msgs` messages in, ROS 2 messages out, deterministic.
//!
//! * [`Event::Track`] updates the track state used for later predictions (generator on/off,
//!   pad temperature when a temperature table is configured, AAR grade / German spectrum).
//! * [`Event::Passage`] runs the prediction for the passage speed and emits one predicted
//!   [`PsdBands`](crate::msgs::PsdBands) per sensor ([`Output::Predicted`]); the passage is
//!   evaluated once the log time passes the end of its last interval + `finalize_delay_s`
//!   (or on [`Monitor::finish`]).
//! * Which prediction a sensor is judged with: a sensor in [`MonitorConfig::wayside`] is a
//!   fixed rail sensor and gets the pass-by prediction ([`crate::predict::wayside`]): the
//!   expected value of its Welch estimate over its own interval (from the passage's speed and
//!   the axles' times at the sensor), with the χ² bounds of the pass-by estimate's
//!   non-stationary EDOF. Every other sensor is compared with the vehicle-frame response
//!   [`MonitorConfig::output`] over `[passage_start, passage_end]` with the stationary EDOF
//!   (on-board data). Both go through the one deviation rule of [`compare`].
//! * [`Event::Block`] samples are buffered per sensor; at evaluation the samples inside
//!   `[passage_start, passage_end]` go through a streaming Welch estimate, are aggregated into
//!   bands and judged with the deviation rule, with persistence across passages. Outputs:
//!   [`Output::Measured`] and [`Output::Deviation`] per sensor, then [`Output::Diagnostics`].
//! * [`Event::Tick`] emits [`Output::Diagnostics`]: per sensor OK/WARN/ERROR from the last
//!   verdict, STALE when the sensor has been silent longer than `stale_timeout_s`.
//! * [`Pipeline`] is the driver both front ends use: raw CDR messages with their log times →
//!   events (with `sensor_msgs/Imu` assembled into blocks by [`imu`]) → [`Monitor`], and
//!   diagnostics ticks on a fixed log-time grid.
//!
//! Bad input is counted per [`BadCause`], reported in diagnostics and [`Monitor::summary`],
//! and never panics. Valid-looking input with absurd times or sizes is bounded by
//! [`InputLimits`] (stamps within `max_stamp_skew_s` of the log time, blocks ≤ `max_block_s`,
//! passages ≤ `max_passage_s`, ≤ `max_pending_passages` waiting; log times < 2^63 ns), so one
//! hostile message can neither hang the pipeline nor pin its memory nor silently displace
//! real data. Outputs depend only on the event sequence and log times (no wall clock,
//! no hash-map order, no threads), so identical input gives bit-identical output.
//!
//! Files: [`compare`] (the one comparison of a measured spectrum with the prediction, also
//! used by `symtrack check`), [`config`] (the monitor's settings), [`events`] (inputs, bad causes), `machine`
//! (the state machine), `window` (blocks → Welch over a passage), [`outputs`] (the ROS
//! messages), [`results`] (reports), [`imu`], [`pipeline`], [`track_state`], `wayside` (fixed
//! sensors: receptance tables, pass-by prediction, interval), `error`.

pub mod compare;
pub mod config;
mod error;
pub mod events;
pub mod identify;
pub mod imu;
mod machine;
pub mod outputs;
pub mod pipeline;
pub mod results;
pub mod track_state;
mod wayside;
mod window;

pub use compare::{
    BandComparison, ComparisonConfig, DEFAULT_NOISE_FLOOR_PSD, PredictedBand, SpectrumComparison,
    compare_bands, compare_spectrum, predict_band,
};
pub use config::{
    InputLimits, MonitorConfig, PipelineConfig, TopicsConfig, TrackModel, WaysideSetup, topics,
};
pub use error::MonitorError;
pub use events::{BadCause, Event, MAX_LOG_TIME_NS, MAX_SPEED_MPS, decode_event};
pub use machine::Monitor;
pub use outputs::Output;
pub use pipeline::{Emitted, MessageKind, Pipeline, output_cdr};
pub use results::{MonitorSummary, PassageResult, SensorResult};
pub use track_state::{TrackCondition, parse_class};
pub use window::SAME_RATE_TOLERANCE;
