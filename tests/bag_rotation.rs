//! Rotation by size and by log-time duration: several files, named
//! `<prefix>_<YYYYmmddTHHMMSS of the first message>_<n>.mcap`, each a complete bag with every
//! topic's schema and channel, together holding every message exactly once — checked with
//! [`BagReader`] and with the Python readers (scripts/verify_bag.py). Needs `SYMTRACK_PYTHON`.

#[path = "bag_common.rs"]
mod bag_common;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use bag_common::*;
use symtrack::bag::*;
use symtrack::msgs::qos::QosProfile;
use symtrack::msgs::*;

fn record(
    cfg: RecorderConfig,
    topics: &BTreeMap<String, (String, Vec<QosProfile>)>,
    sent: &[Sent],
) -> RecordingSummary {
    let mut rec = Recorder::new(cfg).unwrap();
    for (topic, (ty, qos)) in topics {
        rec.add_topic(
            topic,
            &TypeInfo::ros2msg(ty.as_str(), schema_text(ty).unwrap()),
            qos,
        )
        .unwrap();
    }
    for s in sent {
        rec.write(
            &s.topic,
            &TypeInfo::ros2msg(s.type_name.as_str(), schema_text(&s.type_name).unwrap()),
            s.log_time,
            s.publish_time,
            &s.cdr,
        )
        .unwrap();
    }
    rec.finish().unwrap()
}

/// Every file: name pattern, complete (summary), all topics declared; all files together:
/// every message once, in order, same bytes.
fn check_files(
    summary: &RecordingSummary,
    dir: &PathBuf,
    prefix: &str,
    topics: usize,
    sent: &[Sent],
) {
    let mut on_disk: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<PathBuf> = summary.files.iter().map(|f| f.path.clone()).collect();
    listed.sort();
    assert_eq!(
        on_disk, listed,
        "the summary lists exactly the files written"
    );
    assert_eq!(summary.message_count(), sent.len() as u64);

    let mut first = 0usize;
    for (n, f) in summary.files.iter().enumerate() {
        let (start, end) = f.log_time_range.expect("no empty files");
        assert_eq!(
            start, sent[first].log_time,
            "file {n} starts where the previous one ended"
        );
        let name = f.path.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(name, format!("{prefix}_{}_{n}.mcap", utc_compact(start)));
        let r = BagReader::open_with(
            [&f.path],
            &ReadOptions {
                strict: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(
            r.channels().len(),
            topics,
            "{name}: every topic's channel in every file"
        );
        let msgs: Vec<BagMessage> = r.map(Result::unwrap).collect();
        assert_eq!(msgs.len() as u64, f.message_count);
        assert_eq!(msgs.last().unwrap().log_time_ns, end);
        first += msgs.len();
    }

    // The directory as one bag: all messages in log-time order, each exactly once.
    let all: Vec<BagMessage> = BagReader::open([dir])
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(all.len(), sent.len(), "nothing lost or duplicated");
    for (g, s) in all.iter().zip(sent) {
        assert_eq!(
            (g.topic(), g.log_time_ns, &g.data),
            (s.topic.as_str(), s.log_time, &s.cdr)
        );
    }
    assert!(all.windows(2).all(|w| w[0].file_index <= w[1].file_index));
}

#[test]
fn rotates_by_size() {
    const LIMIT: u64 = 48 * 1024;
    let dir = fresh_dir("rotate-size");
    let (topics, sent) = probe_messages(T0, 50);
    let mut cfg = RecorderConfig::new(&dir, "size");
    cfg.compression = BagCompression::None; // sizes on disk = what we wrote
    cfg.chunk_size_bytes = 2048;
    cfg.max_file_bytes = Some(LIMIT);
    let summary = record(cfg, &topics, &sent);
    assert!(summary.files.len() >= 5, "{} files", summary.files.len());
    for f in &summary.files[..summary.files.len() - 1] {
        // Rotation happens at the first write after the size reached the limit; the file then
        // gets the rest of the open chunk (≤ chunk size + one message ≤ 8 KiB here) and its
        // summary (the 7 schemas repeated, ~10 KiB, plus indexes). Stated bound: limit + 28 KiB.
        assert!(
            f.bytes >= LIMIT,
            "{:?}: {} bytes, rotated too early",
            f.path,
            f.bytes
        );
        assert!(
            f.bytes < LIMIT + 28 * 1024,
            "{:?}: {} bytes",
            f.path,
            f.bytes
        );
    }
    check_files(&summary, &dir, "size", topics.len(), &sent);
    let files: Vec<PathBuf> = summary.files.iter().map(|f| f.path.clone()).collect();
    let expect = write_expect(&dir, &sent, &topics, Some(""));
    let report = verify(&files, &expect, false);
    assert_eq!(report["files"], files.len());
    assert_eq!(report["rosbags_messages"], sent.len());
}

#[test]
fn rotates_by_log_time_duration() {
    let dir = fresh_dir("rotate-duration");
    // 25 rounds 1 s apart (7 messages each, within 7 µs): with a 10 s limit the files hold
    // rounds 0–9, 10–19 and 20–24.
    let (topics, sent) = probe_messages(T0, 25);
    let mut cfg = RecorderConfig::new(&dir, "dur");
    cfg.max_file_duration = Some(Duration::from_secs(10));
    cfg.chunk_size_bytes = 8192;
    let summary = record(cfg, &topics, &sent);
    assert_eq!(summary.files.len(), 3);
    assert_eq!(
        summary
            .files
            .iter()
            .map(|f| f.message_count)
            .collect::<Vec<_>>(),
        [70, 70, 35]
    );
    for f in &summary.files {
        let (a, b) = f.log_time_range.unwrap();
        assert!(b - a < 10_000_000_000, "{:?} spans {} ns", f.path, b - a);
    }
    check_files(&summary, &dir, "dur", topics.len(), &sent);
    let files: Vec<PathBuf> = summary.files.iter().map(|f| f.path.clone()).collect();
    let expect = write_expect(&dir, &sent, &topics, Some("zstd"));
    let report = verify(&files, &expect, false);
    assert_eq!(report["mcap_ros2_messages"], sent.len());
    assert_eq!(report["rosbags_messages"], sent.len());
}

#[test]
fn manual_rotation_and_no_overwrite() {
    let dir = fresh_dir("rotate-manual");
    let (_, sent) = probe_messages(T0, 2);
    let mut rec = Recorder::new(RecorderConfig::new(&dir, "m")).unwrap();
    for s in &sent[..7] {
        rec.write(
            &s.topic,
            &TypeInfo::ros2msg(s.type_name.as_str(), schema_text(&s.type_name).unwrap()),
            s.log_time,
            s.publish_time,
            &s.cdr,
        )
        .unwrap();
    }
    rec.rotate().unwrap();
    // A file that already has the next name is skipped, never overwritten.
    let stamp = utc_compact(sent[7].log_time);
    let squatter = dir.join(format!("m_{stamp}_1.mcap"));
    std::fs::write(&squatter, b"not ours").unwrap();
    for s in &sent[7..] {
        rec.write(
            &s.topic,
            &TypeInfo::ros2msg(s.type_name.as_str(), schema_text(&s.type_name).unwrap()),
            s.log_time,
            s.publish_time,
            &s.cdr,
        )
        .unwrap();
    }
    let summary = rec.finish().unwrap();
    assert_eq!(summary.files.len(), 2);
    assert_eq!(summary.files[1].path, dir.join(format!("m_{stamp}_2.mcap")));
    assert_eq!(std::fs::read(&squatter).unwrap(), b"not ours");
    let r = BagReader::open(summary.files.iter().map(|f| &f.path)).unwrap();
    assert_eq!(r.count(), sent.len());
}
