//! Bags written by [`Recorder`] decode, field by field, with the Python `mcap` +
//! `mcap-ros2-support` reader and with `rosbags` (see scripts/verify_bag.py for every check),
//! and read back with [`BagReader`]. Needs `SYMTRACK_PYTHON` (scripts/test sets it).

#[path = "bag_common.rs"]
mod bag_common;

use bag_common::*;
use symtrack::bag::*;
use symtrack::msgs::*;

fn record(
    compression: BagCompression,
    chunk_size: u64,
) -> (std::path::PathBuf, Vec<Sent>, RecordingSummary) {
    let dir = fresh_dir(&format!("bag-python-{compression}"));
    let (topics, sent) = probe_messages(T0, 4);
    let mut cfg = RecorderConfig::new(&dir, "probe");
    cfg.compression = compression;
    cfg.chunk_size_bytes = chunk_size;
    let mut rec = Recorder::new(cfg).unwrap();
    for (topic, (type_name, qos)) in &topics {
        let info = rec_info(type_name);
        rec.add_topic(topic, &info, qos).unwrap();
    }
    for s in &sent {
        let info = rec_info(&s.type_name);
        rec.write(&s.topic, &info, s.log_time, s.publish_time, &s.cdr)
            .unwrap();
    }
    let summary = rec.finish().unwrap();
    let expect = write_expect(&dir, &sent, &topics, Some(compression.mcap_name()));
    (expect, sent, summary)
}

fn rec_info(type_name: &str) -> TypeInfo {
    symtrack::msgs::schema::known_definitions()
        .iter()
        .find(|(n, _)| *n == type_name)
        .map(|(n, _)| TypeInfo::ros2msg(*n, schema_text(n).unwrap()))
        .unwrap()
}

fn check(compression: BagCompression, chunk_size: u64) {
    let (expect, sent, summary) = record(compression, chunk_size);
    assert_eq!(summary.files.len(), 1, "no rotation configured");
    let file = &summary.files[0];
    assert_eq!(file.message_count, sent.len() as u64);
    let name = file
        .path
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert_eq!(
        name,
        format!("probe_{}_0.mcap", utc_compact(sent[0].log_time))
    );

    // Python: both readers, every field of every message, QoS and compression.
    let report = verify(std::slice::from_ref(&file.path), &expect, false);
    assert_eq!(report["mcap_ros2_messages"], sent.len());
    assert_eq!(report["rosbags_messages"], sent.len());
    assert_eq!(report["rosbags_reencoded_equal"], sent.len());

    // Rust: same bytes and times back, in log-time order, nothing marked damaged.
    let reader = BagReader::open([&file.path]).unwrap();
    assert!(reader.damage().is_empty());
    let got: Vec<BagMessage> = reader.map(Result::unwrap).collect();
    assert_eq!(got.len(), sent.len());
    for (g, s) in got.iter().zip(&sent) {
        assert_eq!(
            (g.topic(), g.type_name(), g.log_time_ns, g.publish_time_ns),
            (
                s.topic.as_str(),
                s.type_name.as_str(),
                s.log_time,
                s.publish_time
            )
        );
        assert_eq!(g.data, s.cdr);
        assert_eq!(g.channel.schema_encoding, "ros2msg");
        assert_eq!(g.channel.message_encoding, "cdr");
    }
    let passage: TrainPassage = got
        .iter()
        .find(|m| m.topic() == "/symtrack/passage")
        .unwrap()
        .decode()
        .unwrap();
    assert_eq!(passage.train_id, "U6 – Süd");
    assert!(
        got[0].decode::<TrackState>().is_err(),
        "type check before decoding"
    );
}

#[test]
fn zstd_bag_decodes_in_mcap_ros2_and_rosbags() {
    check(BagCompression::Zstd, 4096);
}

#[test]
fn lz4_bag_decodes_in_mcap_ros2_and_rosbags() {
    check(BagCompression::Lz4, 4096);
}

#[test]
fn uncompressed_bag_with_one_big_chunk_decodes_in_mcap_ros2_and_rosbags() {
    check(BagCompression::None, 1024 * 1024);
}
