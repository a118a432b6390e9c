//! MCAP recording (ROS 2 bag layout), reading and recovery.
//!
//! * [`Recorder`] writes what the node receives and publishes as ROS 2 bags: MCAP profile
//!   `ros2`, `ros2msg` schemas with dependencies, `cdr` messages, `offered_qos_profiles`
//!   channel metadata (integer form), log time = receipt time; zstd/lz4/uncompressed chunks,
//!   summary with chunk indexes and statistics; rotation by size and by (log-time) duration;
//!   files `<prefix>_<YYYYmmddTHHMMSS>_<n>.mcap`.
//! * [`BagReader`] reads one or more files or bag directories (ours, rosbag2's, Python
//!   rosbags', any MCAP) in log-time order. Damaged files (cut short by a crash, flipped
//!   bytes, hostile lengths) are read wherever they are intact: every length is checked
//!   before anything is allocated, every chunk CRC is checked, and each skipped part is
//!   reported in [`BagReader::damage`] with the messages it held.
//! * [`recover`] rewrites such a file as a complete, indexed one with every intact message.
//! * [`BackgroundRecorder`] runs a [`Recorder`] on its own thread.
//! * [`rosbag2`]: bag folders with a `metadata.yaml` (format version 8), as the node records.
//!
//! No `rosbag2` metadata record is written inside the files: the C++ reader then assumes bag
//! version 8, which matches the integer QoS form, and accepts the bare `.mcap` files; folders
//! carry a `metadata.yaml` instead ([`rosbag2`]). No `topic_type_hash` is written (it would
//! have to be the exact RIHS01).

pub mod background;
mod chunk;
pub mod damage;
pub mod error;
pub mod reader;
mod record_guard;
pub mod recover;
pub mod rosbag2;
mod scan;
pub mod time;
mod verify;
pub mod writer;

pub use background::BackgroundRecorder;
pub use damage::{DamagedPart, FileDamage, MessagesLost};
pub use error::BagError;
pub use reader::{BagMessage, BagReader, ChannelInfo, ReadOptions};
pub use recover::{RecoverOptions, RecoverReport, recover, recover_with};
pub use rosbag2::{FolderMetadata, recording_folder, write_folder_metadata};
pub use scan::DEFAULT_MAX_RECORD_BYTES;
pub use time::{now_ns, utc_compact};
pub use writer::{
    BagCompression, FileSummary, ROS2_PROFILE, Recorder, RecorderConfig, RecordingSummary,
};
