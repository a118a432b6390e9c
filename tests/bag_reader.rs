//! [`BagReader`] and [`Recorder`] behaviour that needs no Python: merging several files in
//! log-time order, topic/time filters on finished and unfinished files, types the crate does
//! not define, refusals (type clashes, bad configs), truncated copies, recovery of a file cut
//! at every kind of place.

#[path = "bag_common.rs"]
mod bag_common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use bag_common::*;
use symtrack::bag::*;
use symtrack::msgs::qos::QosProfile;
use symtrack::msgs::*;

fn info_of(type_name: &str) -> TypeInfo {
    TypeInfo::ros2msg(type_name, schema_text(type_name).unwrap())
}

fn record_all(dir: &Path, prefix: &str, sent: &[Sent], compression: BagCompression) -> PathBuf {
    let mut cfg = RecorderConfig::new(dir, prefix);
    cfg.compression = compression;
    cfg.chunk_size_bytes = 2048;
    let mut rec = Recorder::new(cfg).unwrap();
    for s in sent {
        rec.write(
            &s.topic,
            &info_of(&s.type_name),
            s.log_time,
            s.publish_time,
            &s.cdr,
        )
        .unwrap();
    }
    let summary = rec.finish().unwrap();
    assert_eq!(summary.files.len(), 1);
    summary.files[0].path.clone()
}

#[test]
fn merges_files_in_log_time_order_with_ties_by_file_order() {
    let dir = fresh_dir("reader-merge");
    let (_, sent) = probe_messages(T0, 6);
    // Even rounds into file A, odd rounds into file B (so the files interleave in time), and a
    // third file C that repeats A's log times exactly (ties).
    let a: Vec<Sent> = sent
        .iter()
        .filter(|s| ((s.log_time - T0) / 1_000_000_000).is_multiple_of(2))
        .cloned()
        .collect();
    let b: Vec<Sent> = sent
        .iter()
        .filter(|s| !((s.log_time - T0) / 1_000_000_000).is_multiple_of(2))
        .cloned()
        .collect();
    let fa = record_all(&dir.join("a"), "a", &a, BagCompression::Zstd);
    let fb = record_all(&dir.join("b"), "b", &b, BagCompression::Lz4);
    let fc = record_all(&dir.join("c"), "c", &a, BagCompression::None);
    let r = BagReader::open([&fb, &fa, &fc]).unwrap();
    assert_eq!(r.files(), [fb.clone(), fa.clone(), fc.clone()]);
    let got: Vec<BagMessage> = r.map(Result::unwrap).collect();
    assert_eq!(got.len(), a.len() * 2 + b.len());
    assert!(
        got.windows(2)
            .all(|w| (w[0].log_time_ns, w[0].file_index) <= (w[1].log_time_ns, w[1].file_index))
    );
    // Equal log times: file A (index 1) before file C (index 2).
    for w in got
        .windows(2)
        .filter(|w| w[0].log_time_ns == w[1].log_time_ns)
    {
        assert_eq!((w[0].file_index, w[1].file_index), (1, 2));
        assert_eq!(w[0].data, w[1].data);
    }
    // Directories expand to their .mcap files.
    let n = BagReader::open([dir.join("a"), dir.join("b")])
        .unwrap()
        .count();
    assert_eq!(n, a.len() + b.len());
    assert!(matches!(
        BagReader::open([dir.join("empty-dir-does-not-exist")]),
        Err(BagError::Io { .. })
    ));
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    assert!(matches!(
        BagReader::open([dir.join("empty")]),
        Err(BagError::NoMcapFiles(_))
    ));
}

/// A copy of `src` cut to `len` bytes.
fn truncated_copy(src: &Path, len: u64, dst: &Path) -> PathBuf {
    let mut bytes = std::fs::read(src).unwrap();
    bytes.truncate(len as usize);
    std::fs::write(dst, bytes).unwrap();
    dst.to_path_buf()
}

#[test]
fn filters_apply_to_indexed_and_linear_reads() {
    let dir = fresh_dir("reader-filter");
    let (_, sent) = probe_messages(T0, 8);
    let full = record_all(&dir, "f", &sent, BagCompression::Zstd);
    // Summary section starts after the data section; cutting two thirds off removes the summary,
    // the footer and some chunks: that copy goes through the linear path.
    let size = std::fs::metadata(&full).unwrap().len();
    let cut = truncated_copy(&full, size / 3, &dir.join("cut.mcap"));
    let topics: BTreeSet<String> =
        ["/symtrack/imu".to_string(), "/symtrack/passage".to_string()].into();
    let (start, end) = (T0 + 2_000_000_000, T0 + 5_000_000_000);
    let opts = ReadOptions {
        topics: Some(topics.clone()),
        start_ns: Some(start),
        end_ns: Some(end),
        strict: false,
        ..Default::default()
    };
    let want: Vec<&Sent> = sent
        .iter()
        .filter(|s| topics.contains(&s.topic) && s.log_time >= start && s.log_time < end)
        .collect();
    assert_eq!(want.len(), 6);

    let got: Vec<BagMessage> = BagReader::open_with([&full], &opts)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(
        got.iter().map(|m| m.log_time_ns).collect::<Vec<_>>(),
        want.iter().map(|s| s.log_time).collect::<Vec<_>>()
    );

    let r = BagReader::open_with([&cut], &opts).unwrap();
    assert_eq!(r.damage().len(), 1);
    let read = r.damage()[0].messages_read as usize;
    assert!(
        read > 0 && read < sent.len(),
        "cut copy: {read} of {} messages before the damage",
        sent.len()
    );
    let got: Vec<BagMessage> = r.map(Result::unwrap).collect();
    let want_cut: Vec<u64> = sent[..read]
        .iter()
        .filter(|s| topics.contains(&s.topic) && s.log_time >= start && s.log_time < end)
        .map(|s| s.log_time)
        .collect();
    assert_eq!(
        got.iter().map(|m| m.log_time_ns).collect::<Vec<_>>(),
        want_cut
    );
    let strict = BagReader::open_with(
        [&cut],
        &ReadOptions {
            strict: true,
            ..opts.clone()
        },
    );
    assert!(
        matches!(strict, Err(BagError::Truncated { messages, .. }) if messages as usize == read)
    );
}

#[test]
fn recover_salvages_every_complete_chunk_wherever_the_file_was_cut() {
    let dir = fresh_dir("reader-cut");
    let (_, sent) = probe_messages(T0, 6);
    let full = record_all(&dir, "f", &sent, BagCompression::Zstd);
    let size = std::fs::metadata(&full).unwrap().len();
    let mut last = 0;
    // Cut at many offsets; what is read never decreases with the cut position, is always an
    // exact prefix of what was written, and recover() writes exactly that into a finished file.
    for (k, len) in (0..=40).map(|k| (k, size * k / 40)).filter(|(_, l)| *l > 8) {
        let cut = truncated_copy(&full, len, &dir.join(format!("cut{k}.mcap")));
        let got: Vec<BagMessage> = BagReader::open([&cut])
            .unwrap()
            .map(Result::unwrap)
            .collect();
        assert!(got.len() >= last, "cut at {len}: {} < {last}", got.len());
        last = got.len();
        for (g, s) in got.iter().zip(&sent) {
            assert_eq!((g.log_time_ns, &g.data), (s.log_time, &s.cdr));
        }
        let out = dir.join(format!("rec{k}.mcap"));
        let rep = recover(&cut, &out).unwrap();
        assert_eq!(rep.messages as usize, got.len(), "cut at {len}");
        assert_eq!(rep.input_was_finished, len == size);
        let again = BagReader::open_with(
            [&out],
            &ReadOptions {
                strict: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(
            again
                .map(Result::unwrap)
                .map(|m| m.data)
                .collect::<Vec<_>>(),
            got.iter().map(|m| m.data.clone()).collect::<Vec<_>>()
        );
    }
    assert_eq!(last, sent.len(), "the uncut file reads completely");
}

#[test]
fn unknown_types_record_and_read_raw() {
    let dir = fresh_dir("reader-raw");
    let string_type = TypeInfo::ros2msg("std_msgs/msg/String", "string data\n");
    let mut rec = Recorder::new(RecorderConfig::new(&dir, "raw")).unwrap();
    rec.add_topic(
        "/chatter",
        &string_type,
        &[QosProfile::sensor_data(), QosProfile::latched()],
    )
    .unwrap();
    for i in 0..5u64 {
        let cdr = to_cdr_le(&format!("hello {i}")).unwrap();
        rec.write("/chatter", &string_type, T0 + i, T0 + i - 1, &cdr)
            .unwrap();
    }
    // Same topic, other type: refused; same type, other QoS: accepted (later files).
    let clash = rec.write(
        "/chatter",
        &TypeInfo::of::<Header>(),
        T0 + 9,
        T0 + 9,
        &[0, 1, 0, 0],
    );
    assert!(
        matches!(clash, Err(BagError::TopicTypeMismatch { .. })),
        "{clash:?}"
    );
    rec.add_topic("/chatter", &string_type, &[QosProfile::default_reliable()])
        .unwrap();
    let summary = rec.finish().unwrap();
    let r = BagReader::open([&summary.files[0].path]).unwrap();
    let ch = r.channels()[0].clone();
    assert_eq!(
        ch.offered_qos().unwrap(),
        [QosProfile::sensor_data(), QosProfile::latched()]
    );
    assert_eq!(ch.type_info(), string_type);
    let got: Vec<BagMessage> = r.map(Result::unwrap).collect();
    assert_eq!(got.len(), 5);
    assert_eq!(from_cdr::<String>(&got[3].data).unwrap(), "hello 3");
    assert_eq!(got[3].publish_time_ns, T0 + 2);
    assert_eq!(
        got.iter().map(|m| m.sequence).collect::<Vec<_>>(),
        [1, 2, 3, 4, 5]
    );
    assert!(matches!(
        got[0].decode::<Header>(),
        Err(BagError::WrongType { .. })
    ));
}

#[test]
fn bad_configs_are_refused() {
    let dir = fresh_dir("reader-config");
    let base = RecorderConfig::new(&dir, "ok");
    for (what, cfg) in [
        (
            "empty prefix",
            RecorderConfig {
                prefix: String::new(),
                ..base.clone()
            },
        ),
        (
            "prefix with a slash",
            RecorderConfig {
                prefix: "a/b".into(),
                ..base.clone()
            },
        ),
        (
            "zero chunk",
            RecorderConfig {
                chunk_size_bytes: 0,
                ..base.clone()
            },
        ),
        (
            "zero max bytes",
            RecorderConfig {
                max_file_bytes: Some(0),
                ..base.clone()
            },
        ),
        (
            "zero duration",
            RecorderConfig {
                max_file_duration: Some(std::time::Duration::ZERO),
                ..base.clone()
            },
        ),
    ] {
        assert!(
            matches!(Recorder::new(cfg), Err(BagError::InvalidConfig(_))),
            "{what}"
        );
    }
    assert_eq!(
        "LZ4".parse::<BagCompression>().unwrap(),
        BagCompression::Lz4
    );
    assert_eq!(
        "none".parse::<BagCompression>().unwrap(),
        BagCompression::None
    );
    assert!("brotli".parse::<BagCompression>().is_err());
    // No message, no file.
    let summary = Recorder::new(base).unwrap().finish().unwrap();
    assert!(summary.files.is_empty());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

#[test]
fn dropping_a_recorder_finishes_its_file_and_flush_makes_data_durable() {
    let dir = fresh_dir("reader-drop");
    let (_, sent) = probe_messages(T0, 2);
    let path = {
        let mut rec = Recorder::new(RecorderConfig::new(&dir, "d")).unwrap();
        for s in &sent {
            rec.write(
                &s.topic,
                &info_of(&s.type_name),
                s.log_time,
                s.publish_time,
                &s.cdr,
            )
            .unwrap();
        }
        rec.current_file().unwrap().to_path_buf()
    };
    let r = BagReader::open_with(
        [&path],
        &ReadOptions {
            strict: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.count(), sent.len());

    // flush() then a simulated crash (the recorder is leaked: no destructor runs): everything
    // written before the flush is readable; what came after may be lost.
    let dir = fresh_dir("reader-leak");
    let mut rec = Recorder::new(RecorderConfig::new(&dir, "l")).unwrap();
    for s in &sent[..7] {
        rec.write(
            &s.topic,
            &info_of(&s.type_name),
            s.log_time,
            s.publish_time,
            &s.cdr,
        )
        .unwrap();
    }
    rec.flush().unwrap();
    for s in &sent[7..9] {
        rec.write(
            &s.topic,
            &info_of(&s.type_name),
            s.log_time,
            s.publish_time,
            &s.cdr,
        )
        .unwrap();
    }
    let path = rec.current_file().unwrap().to_path_buf();
    std::mem::forget(rec);
    let r = BagReader::open([&path]).unwrap();
    assert_eq!(r.damage().len(), 1);
    let got: Vec<BagMessage> = r.map(Result::unwrap).collect();
    assert!((7..=9).contains(&got.len()), "{}", got.len());
    for (g, s) in got.iter().zip(&sent) {
        assert_eq!(g.data, s.cdr);
    }
}

#[test]
fn recorder_and_reader_can_move_to_other_threads() {
    fn send<T: Send>() {}
    send::<Recorder>();
    send::<BagReader>();
    send::<BagMessage>();
}
