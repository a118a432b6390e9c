//! ROS 2 interface types (symtrack_msgs) and their CDR encoding.
//!
//! * [`msgs`]: Rust mirrors of `msg/*.msg` (package `symtrack_msgs`) and of the standard types
//!   the node uses (`builtin_interfaces/Time`, `std_msgs/Header`, `diagnostic_msgs/*`,
//!   `sensor_msgs/Imu`, `geometry_msgs/{Quaternion, Vector3}`);
//! * [`RosMessage`]: type name, `.msg` text, fields/constants (checked against `msg/` by
//!   `tests/ros_msgs.rs`), CDR encode/decode, cached [`TypeInfo`];
//! * [`cdr`]: encapsulated CDR (XCDR1) as ROS 2 sends and rosbag2 stores it;
//! * [`schema`]: `ros2msg` schema texts with dependencies, as rosbag2 writes them;
//! * [`qos`]: QoS profiles and the `offered_qos_profiles` channel metadata;
//! * [`msgdef`]: a `.msg` parser;
//! * [`node`]: the live monitoring node (ros2-client + tokio), [`params`]: its ROS parameters,
//!   [`republish`]: recorded messages back to ROS 2 topics (`replay --rate`).

pub mod cdr;
pub mod message;
pub mod msgdef;
pub mod msgs;
pub mod node;
pub mod params;
pub mod qos;
pub mod republish;
pub mod schema;

pub use cdr::{CdrError, from_cdr, to_cdr_le};
pub use message::{ConstInfo, FieldInfo, RosMessage, RosType};
pub use msgs::*;
pub use qos::{QosProfile, offered_qos_yaml, parse_offered_qos_yaml};
pub use schema::{SchemaError, TypeInfo, schema_text};
