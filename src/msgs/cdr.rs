//! CDR (XCDR1) encoding as ROS 2 uses it: a 4-byte encapsulation header (`00 01 00 00` =
//! CDR little-endian, options 0) followed by the serde-encoded body. The codec is the `cdr-encoding` crate, the one RustDDS
//! (and so ros2-client) serialises with, so the bytes equal what the live node publishes.

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;

use super::error::MsgError;

/// Encapsulation header of CDR little-endian data, options 0.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encodes `value` as CDR_LE with the encapsulation header, no trailing padding.
pub fn to_cdr_le<T: Serialize>(value: &T) -> Result<Vec<u8>, MsgError> {
    let mut out = CDR_LE_HEADER.to_vec();
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value)
        .map_err(|e| MsgError::CdrCodec(e.to_string()))?;
    Ok(out)
}

/// Decodes CDR_LE or CDR_BE data that starts with the encapsulation header. Bytes after the
/// body (senders may pad to a multiple of 4) are ignored.
pub fn from_cdr<T: DeserializeOwned>(data: &[u8]) -> Result<T, MsgError> {
    if data.len() < 4 {
        return Err(MsgError::CdrTooShort(data.len()));
    }
    let body = &data[4..];
    let r = match (data[0], data[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => return Err(MsgError::CdrRepresentation([a, b])),
    };
    r.map(|(v, _)| v)
        .map_err(|e| MsgError::CdrCodec(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_matches_ros_wire_bytes() {
        // std_msgs/String "hello" as rosbag2 stores it.
        let b = to_cdr_le(&"hello".to_string()).unwrap();
        assert_eq!(b, [0, 1, 0, 0, 6, 0, 0, 0, b'h', b'e', b'l', b'l', b'o', 0]);
        assert_eq!(from_cdr::<String>(&b).unwrap(), "hello");
        let mut padded = b.clone();
        padded.extend([0, 0]);
        assert_eq!(from_cdr::<String>(&padded).unwrap(), "hello");
        let be = [0, 0, 0, 0, 0, 0, 0, 3, b'h', b'i', 0];
        assert_eq!(from_cdr::<String>(&be).unwrap(), "hi");
        assert!(matches!(
            from_cdr::<String>(&[0, 1]),
            Err(MsgError::CdrTooShort(2))
        ));
        assert!(matches!(
            from_cdr::<String>(&[0, 7, 0, 0, 1]),
            Err(MsgError::CdrRepresentation(_))
        ));
        assert!(matches!(
            from_cdr::<String>(&[0, 1, 0, 0, 9, 0]),
            Err(MsgError::CdrCodec(_))
        ));
    }
}
