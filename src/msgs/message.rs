//! The [`RosMessage`] trait implemented by every message type of [`crate::msgs::types`].

use std::fmt::Debug;

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::cdr;
use super::error::MsgError;
use super::schema::TypeInfo;

/// ROS type of a Rust field type, as it appears in a `.msg` file (normalized: `uint8` rather
/// than `byte`/`char`, complex types as `pkg/Type`). Derived from the Rust type itself, so the
/// structural test (`tests/ros_msgs.rs`) compares the real struct layout with `msg/*.msg`.
pub trait RosType {
    /// E.g. `float32[]`, `float64[9]`, `std_msgs/Header`.
    fn ros_type() -> String;
}

macro_rules! primitive {
    ($($t:ty => $n:literal),* $(,)?) => {
        $(impl RosType for $t { fn ros_type() -> String { $n.to_string() } })*
    };
}
primitive!(
    bool => "bool", u8 => "uint8", i8 => "int8", u16 => "uint16", i16 => "int16",
    u32 => "uint32", i32 => "int32", u64 => "uint64", i64 => "int64",
    f32 => "float32", f64 => "float64", String => "string",
);

impl<T: RosType> RosType for Vec<T> {
    fn ros_type() -> String {
        format!("{}[]", T::ros_type())
    }
}

impl<T: RosType, const N: usize> RosType for [T; N] {
    fn ros_type() -> String {
        format!("{}[{N}]", T::ros_type())
    }
}

/// A field of a Rust message struct: name and [`RosType`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldInfo {
    /// Field name (= `.msg` field name).
    pub name: &'static str,
    /// ROS type, see [`RosType`].
    pub ros_type: String,
}

/// An associated constant of a Rust message struct.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConstInfo {
    /// Constant name (= `.msg` constant name).
    pub name: &'static str,
    /// ROS type, see [`RosType`].
    pub ros_type: String,
    /// Value, formatted with `Display`.
    pub value: String,
}

/// A ROS 2 message type: serde mirror of a `.msg` file whose CDR encoding (via
/// [`crate::msgs::cdr`]) is the ROS 2 wire format.
pub trait RosMessage:
    Serialize + DeserializeOwned + Clone + Debug + PartialEq + Send + Sync + 'static
{
    /// Full type name `pkg/msg/Type` (MCAP schema name, rosbag2 topic type).
    const TYPE_NAME: &'static str;
    /// The `.msg` text (verbatim file content).
    const DEFINITION: &'static str;
    /// Fields in wire order, with types derived from the Rust field types.
    fn fields() -> Vec<FieldInfo>;
    /// Constants (not on the wire).
    fn constants() -> Vec<ConstInfo>;
    /// Type name, schema encoding and `ros2msg` schema text with dependencies (cached).
    fn type_info() -> &'static TypeInfo;

    /// Encodes as rosbag2 stores a message: 4-byte CDR_LE encapsulation header + CDR body.
    fn to_cdr(&self) -> Vec<u8> {
        // Message structs hold only primitives, strings, Vec and [T; N] (≤ 32) of those and
        // nested messages, which the CDR serializer always encodes into a Vec.
        cdr::to_cdr_le(self).expect("CDR encoding of a message struct cannot fail")
    }

    /// Decodes CDR_LE or CDR_BE data with its 4-byte encapsulation header (trailing padding
    /// after the body is ignored).
    fn from_cdr(data: &[u8]) -> Result<Self, MsgError> {
        cdr::from_cdr(data)
    }
}
