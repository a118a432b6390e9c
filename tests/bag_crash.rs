//! A recording killed with SIGKILL stays readable up to its last complete chunk, and
//! [`recover`] turns it into a complete bag that the Python readers accept.
//!
//! The writer is a child process: this test binary re-executed to run only the ignored helper
//! test `crash_child_records_until_killed` (env `SYMTRACK_CRASH_DIR` set). The child records
//! continuously with small chunks, calls `flush()` every 40 messages and then prints
//! `CRASHCHILD durable=<n>` (n messages are then on disk). The parent kills it with SIGKILL
//! 8 ms after it has reported at least 400 durable messages, while it keeps writing. Needs
//! `SYMTRACK_PYTHON`.

#[path = "bag_common.rs"]
mod bag_common;

use std::io::{BufRead, BufReader};
use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bag_common::*;
use symtrack::bag::*;
use symtrack::msgs::*;

const MARK: &str = "CRASHCHILD durable=";
const FLUSH_EVERY: u64 = 40;
const KILL_AFTER: u64 = 400;

/// Message `i` of the child's stream: deterministic, so the parent knows what was sent.
fn nth(i: u64) -> Sent {
    let t = T0 + i * 1_000_000; // 1 ms apart
    if i % 5 == 4 {
        let imu = Imu {
            header: Header {
                stamp: Time::from_nanos(t as i64),
                frame_id: "imu".into(),
            },
            linear_acceleration: Vector3 {
                x: 0.0,
                y: 0.0,
                z: i as f64 / 3.0,
            },
            ..Imu::default()
        };
        Sent::of("/symtrack/imu", t, t, &imu)
    } else {
        let acc = AccelerationBlock {
            header: Header {
                stamp: Time::from_nanos(t as i64),
                frame_id: "rail".into(),
            },
            sensor_id: "rail_left_03".into(),
            axis: AccelerationBlock::AXIS_Z,
            sample_rate_hz: 25_600.0,
            sequence: i,
            full_scale_mps2: 490.5,
            samples_mps2: (0..96)
                .map(|k| ((i + k) % 200) as f32 / 16.0 - 6.0)
                .collect(),
        };
        Sent::of("/symtrack/acceleration", t, t, &acc)
    }
}

/// Helper process (not a test of its own): records until killed. Returns at once when run
/// without `SYMTRACK_CRASH_DIR`; stops by itself after 60 s or 100 000 messages.
#[test]
#[ignore = "helper process of sigkill_leaves_a_readable_prefix_and_recover_completes_it"]
fn crash_child_records_until_killed() {
    let Some(dir) = std::env::var_os("SYMTRACK_CRASH_DIR") else {
        return;
    };
    let mut cfg = RecorderConfig::new(PathBuf::from(dir), "crash");
    cfg.chunk_size_bytes = 4096; // several auto-closed chunks between flushes
    cfg.flush_interval = None; // flushes only where the test says
    let mut rec = Recorder::new(cfg).unwrap();
    let start = Instant::now();
    for i in 0..100_000u64 {
        let s = nth(i);
        let info = TypeInfo::ros2msg(s.type_name.as_str(), schema_text(&s.type_name).unwrap());
        rec.write(&s.topic, &info, s.log_time, s.publish_time, &s.cdr)
            .unwrap();
        if (i + 1) % FLUSH_EVERY == 0 {
            rec.flush().unwrap();
            println!("{MARK}{}", i + 1);
        }
        std::thread::sleep(Duration::from_micros(300));
        if start.elapsed() > Duration::from_secs(60) {
            break;
        }
    }
    rec.finish().unwrap();
}

#[test]
fn sigkill_leaves_a_readable_prefix_and_recover_completes_it() {
    let dir = fresh_dir("crash");
    let child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "crash_child_records_until_killed",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("SYMTRACK_CRASH_DIR", &dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut guard = ChildGuard(Some(child));
    // Keep reading the child's stdout on a thread until it closes, so the pipe never breaks
    // under the child; report the durable counts over a channel.
    let stdout = guard.child().stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<u64>();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Some(pos) = line.find(MARK) {
                let _ = tx.send(line[pos + MARK.len()..].trim().parse().unwrap());
            }
        }
    });
    let mut durable = 0u64;
    while durable < KILL_AFTER {
        match rx.recv_timeout(Duration::from_secs(30)) {
            Ok(d) => durable = d,
            Err(e) => panic!("child stopped reporting at {durable}: {e}"),
        }
    }
    // Let it write on for a while (~20 more messages: auto-closed chunks, a partial one).
    std::thread::sleep(Duration::from_millis(8));
    // Messages it reported as flushed meanwhile are durable too.
    durable = rx.try_iter().last().unwrap_or(durable).max(durable);
    guard.child().kill().unwrap(); // SIGKILL: no destructor, no finish()
    let status = guard.child().wait().unwrap();
    assert_eq!(
        status.signal(),
        Some(9),
        "child died of SIGKILL, not by exiting ({status})"
    );
    drop(guard);
    reader.join().unwrap();

    let files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let crashed = files[0].clone();

    // Strict reading refuses the unfinished file.
    let strict = BagReader::open_with(
        [&crashed],
        &ReadOptions {
            strict: true,
            ..Default::default()
        },
    );
    assert!(
        matches!(strict, Err(BagError::Truncated { .. })),
        "{:?}",
        strict.err()
    );

    // Tolerant reading: an exact prefix of what was sent, at least everything flushed before
    // the last report the parent saw (the child may have flushed or closed chunks since).
    let reader = BagReader::open([&crashed]).unwrap();
    assert_eq!(reader.damage().len(), 1);
    let got: Vec<BagMessage> = reader.map(Result::unwrap).collect();
    let n = got.len() as u64;
    assert!(n >= durable, "read {n} < {durable} flushed messages");
    for (i, g) in got.iter().enumerate() {
        let s = nth(i as u64);
        assert_eq!(
            (g.topic(), g.log_time_ns, &g.data),
            (s.topic.as_str(), s.log_time, &s.cdr),
            "message {i}"
        );
    }
    let damage = reader_damage(&crashed);
    eprintln!("killed after {durable} durable messages; read {n}; reader stopped: {damage}");
    let sent: Vec<Sent> = (0..n).map(nth).collect();
    let topics = [
        (
            "/symtrack/acceleration".to_string(),
            (
                AccelerationBlock::TYPE_NAME.to_string(),
                vec![qos::QosProfile::default_reliable()],
            ),
        ),
        (
            "/symtrack/imu".to_string(),
            (
                Imu::TYPE_NAME.to_string(),
                vec![qos::QosProfile::default_reliable()],
            ),
        ),
    ]
    .into();
    let expect = write_expect(&dir, &sent, &topics, Some("zstd"));

    // Python's streaming reader salvages exactly the same messages (same values) before it
    // stops at the damaged end; make_reader and rosbags refuse unfinished files.
    let partial = verify(std::slice::from_ref(&crashed), &expect, true);
    assert_eq!(partial["mcap_ros2_messages"], n);
    assert!(
        partial["stopped"].is_string(),
        "the Python reader hit the damaged end: {partial}"
    );
    eprintln!("Python streaming reader: {partial}");

    // Recovery: a complete bag with the same messages, accepted by both Python readers.
    let recovered = dir.join("recovered.mcap");
    let report = recover(&crashed, &recovered).unwrap();
    let text = report.to_string();
    eprintln!("{text}");
    assert!(
        text.contains("unfinished") && text.contains(&format!("{n} messages")),
        "{text}"
    );
    assert!(!report.input_was_finished);
    assert!(report.stopped_at.is_some());
    assert_eq!(
        (
            report.messages,
            report.schemas,
            report.channels,
            report.profile.as_str()
        ),
        (n, 2, 2, "ros2")
    );
    assert_eq!(
        report.log_time_range,
        Some((sent[0].log_time, sent[n as usize - 1].log_time))
    );
    let full = verify(std::slice::from_ref(&recovered), &expect, false);
    assert_eq!(full["rosbags_messages"], n);
    let again: Vec<BagMessage> = BagReader::open_with(
        [&recovered],
        &ReadOptions {
            strict: true,
            ..Default::default()
        },
    )
    .unwrap()
    .map(Result::unwrap)
    .collect();
    assert_eq!(
        again,
        got.iter()
            .map(|m| BagMessage {
                file_index: 0,
                ..m.clone()
            })
            .collect::<Vec<_>>()
    );

    // Recovering a finished file re-indexes it unchanged; outputs are never clobbered.
    assert!(matches!(
        recover(&crashed, &recovered),
        Err(BagError::Refused(..))
    ));
    assert!(matches!(
        recover(&recovered, &recovered),
        Err(BagError::Refused(..))
    ));
    let twice = recover(&recovered, dir.join("twice.mcap")).unwrap();
    assert!(twice.input_was_finished);
    assert_eq!((twice.messages, twice.stopped_at), (n, None));
}

fn reader_damage(path: &std::path::Path) -> String {
    BagReader::open([path]).unwrap().damage()[0].error.clone()
}
