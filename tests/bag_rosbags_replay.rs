//! Offline replay input from another tool: a bag written by the Python `rosbags` writer
//! (scripts/write_rosbags_bag.py, symtrack_msgs from msg/msg plus Jazzy's standard types) is
//! read by [`BagReader`] — as a bag directory and as the bare `.mcap` file — and every message
//! decodes into the Rust types with the values rosbags wrote. Needs `SYMTRACK_PYTHON`.

#[path = "bag_common.rs"]
mod bag_common;

use std::process::{Command, Stdio};

use bag_common::*;
use serde_json::Value;
use symtrack::bag::*;
use symtrack::msgs::*;

fn write_foreign(zstd: bool) -> (std::path::PathBuf, Value) {
    let dir = fresh_dir(if zstd {
        "rosbags-zstd"
    } else {
        "rosbags-plain"
    });
    let bag = dir.join("foreign_bag");
    let expect = dir.join("expect.json");
    let mut cmd = Command::new(python());
    cmd.arg(repo().join("scripts/write_rosbags_bag.py"))
        .arg(&bag)
        .arg(&expect)
        .args(["--count", "6"]);
    if zstd {
        cmd.arg("--zstd");
    }
    let out = cmd
        .stdin(Stdio::null())
        .output()
        .expect("run write_rosbags_bag.py");
    assert!(
        out.status.success(),
        "write_rosbags_bag.py failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let expect: Value = serde_json::from_str(&std::fs::read_to_string(expect).unwrap()).unwrap();
    (bag, expect)
}

fn check(zstd: bool) {
    let (bag, expect) = write_foreign(zstd);
    let want = expect["messages"].as_array().unwrap();
    assert_eq!(want.len(), 6 * 7);
    let mcap_file = bag.join("foreign_bag.mcap");
    assert!(
        mcap_file.is_file() && bag.join("metadata.yaml").is_file(),
        "rosbags writes a bag directory"
    );

    for source in [bag.clone(), mcap_file.clone()] {
        let reader = BagReader::open([&source]).unwrap();
        assert_eq!(
            reader.files(),
            std::slice::from_ref(&mcap_file),
            "the directory resolves to its .mcap file"
        );
        assert!(reader.damage().is_empty());

        // QoS: rosbags writes the string ("version 9") form; our parser must give its values.
        for (topic, t) in expect["topics"].as_object().unwrap() {
            let ch = reader
                .channels()
                .iter()
                .find(|c| &c.topic == topic)
                .unwrap_or_else(|| panic!("{topic}"));
            assert_eq!(ch.type_name, t["type"].as_str().unwrap());
            assert_eq!(
                (ch.schema_encoding.as_str(), ch.message_encoding.as_str()),
                ("ros2msg", "cdr")
            );
            let got: Vec<Value> = ch.offered_qos().unwrap().iter().map(qos_json).collect();
            json_eq(&t["qos"], &Value::Array(got), topic).unwrap();
        }

        let got: Vec<BagMessage> = reader.map(Result::unwrap).collect();
        assert_eq!(got.len(), want.len());
        // The script's log times strictly increase, so log-time order = write order.
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            let at = format!("message {i} {}", g.topic());
            assert_eq!(g.topic(), w["topic"].as_str().unwrap(), "{at}");
            assert_eq!(g.type_name(), w["type"].as_str().unwrap(), "{at}");
            assert_eq!(g.log_time_ns, w["log_time"].as_u64().unwrap(), "{at}");
            assert_eq!(
                g.publish_time_ns, g.log_time_ns,
                "{at}: rosbags writes publish = log time"
            );
            // Values: exact (float32 compared as their float64 widening on both sides).
            let value = decode_json(g.type_name(), &g.data).unwrap_or_else(|e| panic!("{at}: {e}"));
            json_eq(&w["msg"], &value, &at).unwrap();
            // Our encoder reproduces rosbags' bytes (no trailing padding from rosbags).
            assert_eq!(
                reencode(g.type_name(), &g.data),
                g.data,
                "{at}: re-encoded bytes"
            );
        }
        let acc: AccelerationBlock = got[0].decode().unwrap();
        assert_eq!(acc.sequence, u64::MAX);
        assert_eq!(acc.axis, AccelerationBlock::AXIS_Y);
    }

    // A topic filter and a time window on the foreign bag (indexed read path).
    let t0 = want[0]["log_time"].as_u64().unwrap();
    let opts = ReadOptions {
        topics: Some(["/rosbags/passage".to_string(), "/diagnostics".to_string()].into()),
        start_ns: Some(t0 + 100_000_000),
        end_ns: Some(t0 + 400_000_000),
        strict: true,
        ..Default::default()
    };
    let got: Vec<BagMessage> = BagReader::open_with([&bag], &opts)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(got.len(), 2 * 3, "rounds 1, 2, 3 of two topics");
    assert!(
        got.iter()
            .all(|m| ["/rosbags/passage", "/diagnostics"].contains(&m.topic()))
    );
    assert!(got.windows(2).all(|w| w[0].log_time_ns < w[1].log_time_ns));
}

#[test]
fn reads_uncompressed_bag_written_by_rosbags() {
    check(false);
}

#[test]
fn reads_zstd_bag_written_by_rosbags() {
    check(true);
}
