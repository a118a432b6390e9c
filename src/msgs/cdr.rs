//! CDR (XCDR1) encoding as ROS 2 uses it: a 4-byte encapsulation header (`00 01 00 00` =
//! CDR little-endian, options 0) followed by the serde-encoded body. The codec is the `cdr-encoding` crate, the one RustDDS
//! (and so ros2-client) serialises with, so the bytes equal what the live node publishes.

use std::fmt;

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Encapsulation header of CDR little-endian data, options 0.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encoding or decoding failure.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CdrError {
    /// Fewer than 4 bytes: no encapsulation header.
    TooShort(usize),
    /// Representation identifier other than CDR_BE (`00 00`) or CDR_LE (`00 01`).
    UnsupportedRepresentation([u8; 2]),
    /// The serde codec failed (truncated body, invalid UTF-8, bad bool, ...).
    Codec(String),
}

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CdrError::TooShort(n) => {
                write!(f, "{n} bytes: shorter than the 4-byte encapsulation header")
            }
            CdrError::UnsupportedRepresentation(r) => {
                write!(
                    f,
                    "representation {:02x} {:02x} is not plain CDR (00 00 / 00 01)",
                    r[0], r[1]
                )
            }
            CdrError::Codec(e) => write!(f, "CDR: {e}"),
        }
    }
}

impl std::error::Error for CdrError {}

/// Encodes `value` as CDR_LE with the encapsulation header, no trailing padding.
pub fn to_cdr_le<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    let mut out = CDR_LE_HEADER.to_vec();
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value)
        .map_err(|e| CdrError::Codec(e.to_string()))?;
    Ok(out)
}

/// Decodes CDR_LE or CDR_BE data that starts with the encapsulation header. Bytes after the
/// body (senders may pad to a multiple of 4) are ignored.
pub fn from_cdr<T: DeserializeOwned>(data: &[u8]) -> Result<T, CdrError> {
    if data.len() < 4 {
        return Err(CdrError::TooShort(data.len()));
    }
    let body = &data[4..];
    let r = match (data[0], data[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => return Err(CdrError::UnsupportedRepresentation([a, b])),
    };
    r.map(|(v, _)| v)
        .map_err(|e| CdrError::Codec(e.to_string()))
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
            Err(CdrError::TooShort(2))
        ));
        assert!(matches!(
            from_cdr::<String>(&[0, 7, 0, 0, 1]),
            Err(CdrError::UnsupportedRepresentation(_))
        ));
        assert!(matches!(
            from_cdr::<String>(&[0, 1, 0, 0, 9, 0]),
            Err(CdrError::Codec(_))
        ));
    }
}
