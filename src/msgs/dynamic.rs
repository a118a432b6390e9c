//! Decoding a message known only by its ROS type name at run time, into a JSON value with
//! the `.msg` field names: what tools that read a bag's topics generically (the Python
//! package's `read_bag`) need. Every type this crate records is listed; anything else is
//! [`MsgError::UnknownType`].

use super::{
    AccelerationBlock, DiagnosticArray, Imu, Log, MsgError, PsdBands, RosMessage,
    SpectrumDeviation, TrackState, TrackStateEstimate, TrainPassage,
};

/// Decodes the CDR payload `data` (with its 4-byte encapsulation header) of a message of
/// type `type_name` (`pkg/msg/Type`) into its JSON form.
pub fn decode_json(type_name: &str, data: &[u8]) -> Result<serde_json::Value, MsgError> {
    fn json<M: RosMessage + serde::Serialize>(data: &[u8]) -> Result<serde_json::Value, MsgError> {
        let m = M::from_cdr(data)?;
        serde_json::to_value(m).map_err(|e| MsgError::CdrCodec(e.to_string()))
    }
    match type_name {
        AccelerationBlock::TYPE_NAME => json::<AccelerationBlock>(data),
        TrainPassage::TYPE_NAME => json::<TrainPassage>(data),
        TrackState::TYPE_NAME => json::<TrackState>(data),
        PsdBands::TYPE_NAME => json::<PsdBands>(data),
        SpectrumDeviation::TYPE_NAME => json::<SpectrumDeviation>(data),
        TrackStateEstimate::TYPE_NAME => json::<TrackStateEstimate>(data),
        DiagnosticArray::TYPE_NAME => json::<DiagnosticArray>(data),
        Imu::TYPE_NAME => json::<Imu>(data),
        Log::TYPE_NAME => json::<Log>(data),
        other => Err(MsgError::UnknownType(other.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Time};

    /// Round trip through CDR: the JSON carries the field values that were encoded, under
    /// their `.msg` names.
    #[test]
    fn decodes_a_known_type_by_name() {
        let m = TrackState {
            header: Header {
                stamp: Time { sec: 7, nanosec: 9 },
                frame_id: "track".into(),
            },
            section_id: "S1".into(),
            ..TrackState::default()
        };
        let v = decode_json(TrackState::TYPE_NAME, &m.to_cdr()).unwrap();
        assert_eq!(v["header"]["stamp"]["sec"], 7);
        assert_eq!(v["section_id"], "S1");
    }

    #[test]
    fn unknown_type_is_an_error() {
        let e = decode_json("foo_msgs/msg/Bar", &[0, 1, 0, 0]).unwrap_err();
        assert_eq!(e, MsgError::UnknownType("foo_msgs/msg/Bar".into()));
    }
}
