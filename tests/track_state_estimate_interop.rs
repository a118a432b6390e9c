//! `symtrack_msgs/TrackStateEstimate` (with its nested `ParameterEstimate[]`) in a bag written
//! by [`Recorder`] decodes field by field with the Python `mcap` + `mcap-ros2-support` reader
//! and with `rosbags` (scripts/verify_bag.py, as tests/bag_python.rs does for the other
//! types), and rosbags re-encodes it to our exact bytes. Needs `SYMTRACK_PYTHON`.

#[path = "bag_common.rs"]
mod bag_common;

use bag_common::*;
use std::collections::BTreeMap;
use symtrack::bag::*;
use symtrack::msgs::*;

/// Two estimates: one identified (two parameters, float64 values not representable as
/// float32 so a width mix-up shows), one not identified (no parameters, a message).
fn estimates() -> Vec<TrackStateEstimate> {
    let header = |s: i32| Header {
        stamp: Time { sec: s, nanosec: 7 },
        frame_id: String::new(),
    };
    vec![
        TrackStateEstimate {
            header: header(1_700_000_010),
            section_id: "S12".into(),
            passage_id: "P-1".into(),
            sensor_ids: vec!["rail_z_1".into(), "rail_z_2".into()],
            estimates: vec![
                ParameterEstimate {
                    name: "k0_scale".into(),
                    value: 0.1 + 0.5,
                    lower: 1.0 / 3.0,
                    upper: 0.7,
                    unit: "1".into(),
                },
                ParameterEstimate {
                    name: "pad_k0".into(),
                    value: 1.7e8 / 3.0,
                    lower: 5.1e7,
                    upper: 6.9e7,
                    unit: "N/m".into(),
                },
            ],
            interval_confidence: 0.95,
            declared_generator: true,
            generator_present: false,
            glrt_statistic: 123.456,
            glrt_threshold: 6.634896601021214,
            false_alarm_probability: 0.01,
            p_value: 1.0e-27,
            decision: TrackStateEstimate::DECISION_CHANGED,
            sequential_statistic: 2.5,
            deviance_per_bin: 1.07,
            n_bins: 1234,
            message: String::new(),
        },
        TrackStateEstimate {
            header: header(1_700_000_020),
            section_id: "S12".into(),
            passage_id: "P-2 – Süd".into(),
            decision: TrackStateEstimate::DECISION_NOT_IDENTIFIED,
            message: "speed_mps = 3: must be in [8, 150] m/s".into(),
            ..Default::default()
        },
    ]
}

#[test]
fn track_state_estimate_decodes_in_mcap_ros2_and_rosbags() {
    let dir = fresh_dir("tse-interop");
    let topic = "/symtrack/track_state_estimate";
    let info = TrackStateEstimate::type_info().clone();
    let sent: Vec<Sent> = estimates()
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let t = T0 + 1_000_000 * i as u64;
            Sent::of(topic, t, t, m)
        })
        .collect();
    let mut topics = BTreeMap::new();
    topics.insert(
        topic.to_string(),
        (
            TrackStateEstimate::TYPE_NAME.to_string(),
            vec![QosProfile::default_reliable()],
        ),
    );
    let mut rec = Recorder::new(RecorderConfig::new(&dir, "tse")).unwrap();
    rec.add_topic(topic, &info, &[QosProfile::default_reliable()])
        .unwrap();
    for s in &sent {
        rec.write(&s.topic, &info, s.log_time, s.publish_time, &s.cdr)
            .unwrap();
    }
    let summary = rec.finish().unwrap();
    let expect = write_expect(&dir, &sent, &topics, Some("zstd"));
    let report = verify(std::slice::from_ref(&summary.files[0].path), &expect, false);
    assert_eq!(report["mcap_ros2_messages"], sent.len());
    assert_eq!(report["rosbags_messages"], sent.len());
    assert_eq!(report["rosbags_reencoded_equal"], sent.len());
    // Our own reader and decoder give the messages back.
    let got: Vec<TrackStateEstimate> = BagReader::open([&summary.files[0].path])
        .unwrap()
        .map(|m| m.unwrap().decode().unwrap())
        .collect();
    assert_eq!(got, estimates());
}
