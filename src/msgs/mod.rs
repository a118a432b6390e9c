//! ROS 2 message types and their wire format, without any ROS client: what the monitor
//! consumes and publishes, what bags store.
//!
//! * [`types`]: Rust mirrors of `msg/*.msg` (package `symtrack_msgs`: [`AccelerationBlock`],
//!   [`TrainPassage`], [`TrackState`], [`PsdBands`], [`SpectrumDeviation`],
//!   [`TrackStateEstimate`], [`ParameterEstimate`]) and of the
//!   standard types reused (`builtin_interfaces/Time`, `std_msgs/Header`, `diagnostic_msgs/*`,
//!   `sensor_msgs/Imu`, `geometry_msgs/{Quaternion, Vector3}`, `rcl_interfaces/Log`);
//! * [`RosMessage`]: type name, `.msg` text, fields and constants (checked against `msg/` by
//!   `tests/ros_msgs.rs`), CDR encode/decode, cached [`TypeInfo`];
//! * [`cdr`]: encapsulated CDR (XCDR1) as ROS 2 sends it and rosbag2 stores it;
//! * [`schema`]: `ros2msg` schema texts with their dependencies, as rosbag2 writes them;
//! * [`qos`]: QoS profiles as plain data and rosbag2's `offered_qos_profiles` metadata;
//! * [`msgdef`]: a `.msg` parser;
//! * [`dynamic`]: decoding by type name at run time into JSON (generic bag readers).

pub mod cdr;
pub mod dynamic;
mod error;
pub mod message;
pub mod msgdef;
pub mod names;
pub mod qos;
pub mod schema;
pub mod types;

pub use cdr::{from_cdr, to_cdr_le};
pub use dynamic::decode_json;
pub use error::MsgError;
pub use message::{ConstInfo, FieldInfo, RosMessage, RosType};
pub use qos::{QosProfile, offered_qos_yaml, parse_offered_qos_yaml};
pub use schema::{TypeInfo, schema_text};
pub use types::*;
