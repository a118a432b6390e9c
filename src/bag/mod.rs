//! MCAP recording (ROS 2 bag layout), reading and recovery.
//!
//! * [`Recorder`] writes what the node receives and publishes as ROS 2 bags: MCAP profile
//!   `ros2`, `ros2msg` schemas with dependencies, `cdr` messages, `offered_qos_profiles`
//!   channel metadata (integer form), log time = receipt time; zstd/lz4/uncompressed chunks,
//!   summary with chunk indexes and statistics; rotation by size and by (log-time) duration;
//!   files `<prefix>_<YYYYmmddTHHMMSS>_<n>.mcap`.
//! * [`BagReader`] reads one or more files or bag directories (ours, rosbag2's, Python
//!   rosbags', any MCAP) in log-time order; files cut short by a crash are read up to their
//!   last complete chunk and reported in [`BagReader::damage`].
//! * [`recover`] rewrites such a file with a full index.
//! * [`BackgroundRecorder`] runs a [`Recorder`] on its own thread (the live node).
//!
//! No `rosbag2` metadata record and no `metadata.yaml` are written: the C++ reader then
//! assumes bag version 8, which matches the integer QoS form; `ros2 bag play/info` accept the
//! bare `.mcap` files. No `topic_type_hash` is written (it would have to be the exact RIHS01).

pub mod background;
pub mod error;
pub mod reader;
pub mod recover;
pub mod time;
pub mod writer;

pub use background::BackgroundRecorder;
pub use error::BagError;
pub use reader::{BagMessage, BagReader, ChannelInfo, FileDamage, ReadOptions};
pub use recover::{RecoverOptions, RecoverReport, recover, recover_with};
pub use time::{now_ns, utc_compact};
pub use writer::{
    BagCompression, FileSummary, ROS2_PROFILE, Recorder, RecorderConfig, RecordingSummary,
};
