//! Node recordings are rosbag2 folders: `rosbags.rosbag2.Reader(DIR)` (the metadata.yaml
//! route `ros2 bag info/play DIR` take; `ros2` itself is not installed here, so that claim is
//! shown through rosbags only) opens a recording made by the node's own recorder
//! ([`BoundedRecorder`], no DDS needed), a rotated one, one recovered after a cut, and a plain
//! folder described by `symtrack bag metadata`. Evidence: an independent reader (rosbags,
//! tests/python/check_rosbag2_folder.py) against the messages the test sent, decoded field by
//! field; counts and times also against our own [`BagReader`]. Needs `SYMTRACK_PYTHON`
//! (scripts/test sets it).

#[path = "bag_common.rs"]
mod bag_common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bag_common::*;
use serde_json::Value;
use symtrack::bag::*;
use symtrack::msgs::*;
use symtrack::node::BoundedRecorder;

fn rec_info(type_name: &str) -> TypeInfo {
    symtrack::msgs::schema::known_definitions()
        .iter()
        .find(|(n, _)| *n == type_name)
        .map(|(n, _)| TypeInfo::ros2msg(*n, schema_text(n).unwrap()))
        .unwrap()
}

/// Records `rounds` rounds of probe messages (7 topics, rounds 1 s of log time apart) through
/// the node's recorder into a new folder under a fresh directory; `configure` sets rotation.
/// Calls `before_finish` with the folder once every message is queued. Returns the folder, the
/// topics, the messages sent and the recorder's summary.
fn record_node_style(
    name: &str,
    rounds: usize,
    configure: impl FnOnce(&mut RecorderConfig),
    before_finish: impl FnOnce(&Path),
) -> (PathBuf, Topics, Vec<Sent>, RecordingSummary) {
    let parent = fresh_dir(name);
    let (topics, sent) = probe_messages(T0, rounds);
    let mut cfg = RecorderConfig::new(&parent, "symtrack");
    configure(&mut cfg);
    let mut rec = BoundedRecorder::start(cfg, 1 << 30).unwrap();
    for (topic, (type_name, qos)) in &topics {
        rec.add_topic(topic, &rec_info(type_name), qos);
    }
    for s in &sent {
        assert!(rec.write(
            &s.topic,
            &rec_info(&s.type_name),
            s.log_time,
            s.publish_time,
            s.cdr.clone()
        ));
    }
    let folder = rec.folder().to_path_buf();
    before_finish(&folder);
    let summary = rec.finish().unwrap();
    (folder, topics, sent, summary)
}

/// Runs check_rosbag2_folder.py on `folder` with `sent` as the expected content.
fn rosbags(folder: &Path, sent: &[Sent], topics: &Topics) -> Value {
    let expect = write_expect(folder.parent().unwrap(), sent, topics, None);
    let out = Command::new(python())
        .arg(repo().join("tests/python/check_rosbag2_folder.py"))
        .arg("--expect")
        .arg(&expect)
        .arg("--msg-dir")
        .arg(repo().join("msg/msg"))
        .arg(folder)
        .stdin(Stdio::null())
        .output()
        .expect("run check_rosbag2_folder.py");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "check_rosbag2_folder.py failed ({}):\nstdout: {stdout}\nstderr: {stderr}",
        out.status
    );
    let report: Value = serde_json::from_str(stdout.lines().last().unwrap_or("")).unwrap();
    assert_eq!(report["ok"], true, "{report}");
    report
}

/// Messages per topic.
fn counts(sent: &[Sent]) -> BTreeMap<String, u64> {
    let mut c = BTreeMap::new();
    for s in sent {
        *c.entry(s.topic.clone()).or_insert(0) += 1;
    }
    c
}

/// What rosbags reports must equal what was sent: every message (decoded and compared field
/// by field in the script), per-topic counts and types, start time, and the end time rosbags
/// derives (last log time + 1 ns, its convention for `start + duration + 1`).
fn assert_rosbags_matches(report: &Value, sent: &[Sent], topics: &Topics) {
    assert_eq!(report["version"], 8);
    assert_eq!(report["storage_identifier"], "mcap");
    assert_eq!(report["messages"], sent.len());
    assert_eq!(report["reencoded_equal"], sent.len());
    assert_eq!(report["message_count"], sent.len());
    let first = sent.iter().map(|s| s.log_time).min().unwrap();
    let last = sent.iter().map(|s| s.log_time).max().unwrap();
    assert_eq!(report["start_time"], first);
    assert_eq!(report["end_time"], last + 1);
    let c = counts(sent);
    let got = report["topics"].as_object().unwrap();
    assert_eq!(got.len(), topics.len(), "{report}");
    for (t, (type_name, _)) in topics {
        assert_eq!(got[t]["type"], type_name.as_str(), "{t}");
        assert_eq!(got[t]["count"], c.get(t).copied().unwrap_or(0), "{t}");
    }
}

/// Our reader over the folder (metadata.yaml and `.damaged` originals beside the `.mcap`
/// files must be ignored): every message with no damage.
fn read_folder(folder: &Path) -> Vec<BagMessage> {
    let r = BagReader::open([folder]).unwrap();
    assert!(r.damage().is_empty(), "{:?}", r.damage());
    r.map(Result::unwrap).collect()
}

fn metadata(folder: &Path) -> Value {
    let text = std::fs::read_to_string(folder.join("metadata.yaml")).unwrap();
    let v: Value = serde_norway::from_str(&text).unwrap();
    v["rosbag2_bagfile_information"].clone()
}

fn file_names(folder: &Path) -> Vec<String> {
    metadata(folder)["relative_file_paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}

/// A node recording without rotation: its own folder `<prefix>_<UTC stamp>` holding
/// `<folder>_0.mcap` and a metadata.yaml that rosbags opens, with everything that was sent.
#[test]
fn node_recording_is_a_rosbag2_folder_rosbags_opens() {
    let (folder, topics, sent, summary) = record_node_style("rosbag2-node", 3, |_| {}, |_| {});
    let name = folder.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        name.starts_with("symtrack_") && name.len() == "symtrack_YYYYmmddTHHMMSS".len(),
        "{name}"
    );
    assert_eq!(summary.files.len(), 1);
    assert_eq!(file_names(&folder), [format!("{name}_0.mcap")]);
    assert_eq!(read_folder(&folder).len(), sent.len());
    let report = rosbags(&folder, &sent, &topics);
    assert_rosbags_matches(&report, &sent, &topics);
}

/// Rotation by log time (2 s per file, 8 rounds 1 s apart → 4 files): while the last file is
/// open, metadata.yaml already lists the 3 closed ones (it is rewritten on rotation, polled
/// for up to 30 s as the recorder thread writes it); after finish it lists all 4 with each
/// file's count and times equal to what the recorder wrote, and rosbags reads every message.
#[test]
fn rotated_node_recording_lists_every_file_and_is_updated_on_rotation() {
    let (folder, topics, sent, summary) = record_node_style(
        "rosbag2-rotated",
        8,
        |c| c.max_file_duration = Some(Duration::from_secs(2)),
        |folder| {
            let t = Instant::now();
            loop {
                if folder.join("metadata.yaml").is_file() && file_names(folder).len() == 3 {
                    break;
                }
                assert!(
                    t.elapsed() < Duration::from_secs(30),
                    "metadata.yaml does not list the 3 closed files"
                );
                std::thread::sleep(Duration::from_millis(20));
            }
        },
    );
    assert_eq!(summary.files.len(), 4);
    let m = metadata(&folder);
    let files = m["files"].as_array().unwrap();
    assert_eq!(files.len(), 4);
    for (entry, f) in files.iter().zip(&summary.files) {
        let (a, b) = f.log_time_range.unwrap();
        assert_eq!(
            entry["path"],
            f.path.file_name().unwrap().to_string_lossy().as_ref()
        );
        assert_eq!(entry["message_count"], f.message_count);
        assert_eq!(entry["starting_time"]["nanoseconds_since_epoch"], a);
        assert_eq!(entry["duration"]["nanoseconds"], b - a);
    }
    assert_eq!(read_folder(&folder).len(), sent.len());
    let report = rosbags(&folder, &sent, &topics);
    assert_rosbags_matches(&report, &sent, &topics);
    assert_eq!(report["files"].as_array().unwrap().len(), 4);
}

fn symtrack(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run symtrack")
}

/// A rotated recording whose last file is cut inside its middle chunk (a crash mid-file;
/// 512-byte chunks so part of it survives): `symtrack bag recover DIR` rewrites that file in place
/// (the original kept as `.damaged`), metadata.yaml then lists the recovered file with its
/// new count, and rosbags opens the folder and reads exactly the messages our reader saves.
#[test]
fn recover_rewrites_metadata_of_a_cut_recording() {
    let (folder, topics, sent, summary) = record_node_style(
        "rosbag2-recover",
        8,
        |c| {
            c.max_file_duration = Some(Duration::from_secs(2));
            c.chunk_size_bytes = 512;
        },
        |_| {},
    );
    assert_eq!(summary.files.len(), 4);
    let last = &summary.files[3].path;
    // Cut in the middle of the file's middle chunk (located by the mcap crate's summary
    // reader, not ours): the chunks before it survive, the rest is lost.
    let bytes = std::fs::read(last).unwrap();
    let mut chunks = mcap::Summary::read(&bytes).unwrap().unwrap().chunk_indexes;
    chunks.sort_by_key(|c| c.chunk_start_offset);
    assert!(chunks.len() >= 2, "{} chunks", chunks.len());
    let mid = &chunks[chunks.len() / 2];
    let f = std::fs::OpenOptions::new().write(true).open(last).unwrap();
    f.set_len(mid.chunk_start_offset + mid.chunk_length / 2)
        .unwrap();
    drop(f);
    assert!(!BagReader::open([&folder]).unwrap().damage().is_empty());

    let o = symtrack(&["bag".as_ref(), "recover".as_ref(), folder.as_os_str()]);
    assert!(
        o.status.success(),
        "bag recover failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let mut damaged = last.as_os_str().to_owned();
    damaged.push(".damaged");
    assert!(Path::new(&damaged).is_file(), "original not kept");

    let got = read_folder(&folder);
    let kept: std::collections::BTreeSet<(String, u64)> = got
        .iter()
        .map(|m| (m.topic().to_string(), m.log_time_ns))
        .collect();
    let closed: u64 = summary.files[..3].iter().map(|f| f.message_count).sum();
    assert!(
        (got.len() as u64) > closed && got.len() < sent.len(),
        "recovered {} messages of {} (the first 3 files hold {closed})",
        got.len(),
        sent.len()
    );
    let m = metadata(&folder);
    assert_eq!(m["message_count"], got.len());
    assert_eq!(m["files"].as_array().unwrap().len(), 4);
    assert_eq!(
        m["files"][3]["message_count"],
        got.len() as u64 - closed,
        "{m}"
    );
    let saved: Vec<Sent> = sent
        .iter()
        .filter(|s| kept.contains(&(s.topic.clone(), s.log_time)))
        .cloned()
        .collect();
    assert_eq!(saved.len(), got.len());
    let report = rosbags(&folder, &saved, &topics);
    assert_rosbags_matches(&report, &saved, &topics);
}

/// `symtrack bag metadata DIR` on a folder written by a plain [`Recorder`] (stamped file
/// names, as `simulate`/`replay --out` write) plus an unfinished copy of one file: the
/// unfinished file is left out with a warning naming it, and rosbags opens the folder with
/// every message of the complete files.
#[test]
fn bag_metadata_describes_a_plain_folder_and_leaves_out_unfinished_files() {
    let dir = fresh_dir("rosbag2-metadata").join("bag");
    let (topics, sent) = probe_messages(T0, 6);
    let mut cfg = RecorderConfig::new(&dir, "sim");
    cfg.max_file_duration = Some(Duration::from_secs(3));
    let mut rec = Recorder::new(cfg).unwrap();
    for (topic, (type_name, qos)) in &topics {
        rec.add_topic(topic, &rec_info(type_name), qos).unwrap();
    }
    for s in &sent {
        rec.write(
            &s.topic,
            &rec_info(&s.type_name),
            s.log_time,
            s.publish_time,
            &s.cdr,
        )
        .unwrap();
    }
    let summary = rec.finish().unwrap();
    assert_eq!(summary.files.len(), 2);
    let bytes = std::fs::read(&summary.files[0].path).unwrap();
    let cut = dir.join("zz_unfinished.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();

    let o = symtrack(&["bag".as_ref(), "metadata".as_ref(), dir.as_os_str()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "bag metadata failed: {stderr}");
    assert!(
        stderr.contains("zz_unfinished.mcap") && stderr.contains("left out"),
        "{stderr}"
    );
    assert_eq!(file_names(&dir).len(), 2);
    // Hide the unfinished file from the comparison with everything sent: rosbags reads only
    // the listed files, our reader every .mcap.
    std::fs::rename(&cut, dir.join("zz_unfinished.mcap.cut")).unwrap();
    assert_eq!(read_folder(&dir).len(), sent.len());
    let report = rosbags(&dir, &sent, &topics);
    assert_rosbags_matches(&report, &sent, &topics);
}

/// [`BackgroundRecorder::start_folder`] (the library's unbounded recorder) makes the same
/// folder as the node, rotating by size here (2 KiB: about a file per message, ≥ 3 files);
/// rosbags reads every message.
#[test]
fn background_recorder_folder_rotated_by_size_opens_in_rosbags() {
    let parent = fresh_dir("rosbag2-background");
    let (topics, sent) = probe_messages(T0, 2);
    let mut cfg = RecorderConfig::new(&parent, "bg");
    cfg.chunk_size_bytes = 512;
    cfg.max_file_bytes = Some(2048);
    let mut rec = BackgroundRecorder::start_folder(cfg).unwrap();
    let folder = rec.folder().unwrap().to_path_buf();
    for (topic, (type_name, qos)) in &topics {
        rec.add_topic(topic, &rec_info(type_name), qos);
    }
    for s in &sent {
        rec.write(
            &s.topic,
            &rec_info(&s.type_name),
            s.log_time,
            s.publish_time,
            s.cdr.clone(),
        );
    }
    let summary = rec.finish().unwrap();
    assert!(summary.files.len() >= 3, "{} files", summary.files.len());
    assert_eq!(file_names(&folder).len(), summary.files.len());
    let report = rosbags(&folder, &sent, &topics);
    assert_rosbags_matches(&report, &sent, &topics);
}
