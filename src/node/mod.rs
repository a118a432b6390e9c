//! The live ROS 2 monitoring node (feature `node`): ros2-client + tokio around the sans-I/O
//! [`crate::monitor::Pipeline`].
//!
//! * [`run`]: subscriptions → pipeline → publications, everything recorded to MCAP, read-only
//!   parameter services, `/rosout`, SIGINT/SIGTERM shutdown;
//! * `worker`: the pipeline on its own thread (track preparations never block the event loop)
//!   and the bounded ingress queue;
//! * [`BoundedRecorder`]: MCAP recording into a rosbag2 folder behind a queue bounded in bytes;
//! * `foxglove` (feature `foxglove`): the live view, the same topics over the Foxglove
//!   WebSocket protocol;
//! * [`params`]: the parameter file as declared ROS parameters;
//! * [`republish`]: recorded messages back onto ROS 2 topics (`symtrack replay --rate`).
//!
//! Nothing below this module depends on the DDS stack: with the feature off the library,
//! `predict`, `check`, `replay` (offline), `simulate` and `bag` build without it.

mod error;
#[cfg(feature = "foxglove")]
mod foxglove;
pub mod params;
mod recorder;
pub mod republish;
pub mod run;
mod worker;

pub use error::NodeError;
pub use recorder::BoundedRecorder;
pub use run::{NodeReport, NodeRunOptions, dds_environment, run};

use crate::msgs::{
    AccelerationBlock, DiagnosticArray, DiagnosticStatus, Header, Imu, KeyValue, Log,
    ParameterEstimate, PsdBands, Quaternion, SpectrumDeviation, Time, TrackState,
    TrackStateEstimate, TrainPassage, Vector3,
};

/// ros2-client publishes and subscribes types carrying its marker trait; the message types
/// themselves stay free of the client (they live in [`crate::msgs`]).
macro_rules! ros2_messages {
    ($($t:ty),* $(,)?) => { $(impl ros2_client::Message for $t {})* };
}
ros2_messages!(
    Time,
    Header,
    Log,
    KeyValue,
    DiagnosticStatus,
    DiagnosticArray,
    Vector3,
    Quaternion,
    Imu,
    AccelerationBlock,
    TrainPassage,
    TrackState,
    PsdBands,
    SpectrumDeviation,
    ParameterEstimate,
    TrackStateEstimate,
);
