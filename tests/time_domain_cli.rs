//! `symtrack simulate --time-domain` end to end: bag + CSV, read back by `replay`.
//!
//! Evidence: plumbing (the bag must hold what the simulator produced, in the layout the
//! monitor reads); the physics of the runs is checked in tests/time_domain_*.rs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use symtrack::bag::BagReader;
use symtrack::monitor::topics;
use symtrack::msgs::{AccelerationBlock, TrainPassage};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run symtrack")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("td-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Two passages of the paper vehicle at 20 m/s past two sensors (500 Hz of interest, 2560
/// Hz output, uncompressed chunks from `node.recording.compression=none`): the command
/// prints the pad fit error; the bag holds one TrackState, two TrainPassages whose windows
/// are the axles' times at the sensors widened by `--window-s 1` (4 wheels over a 14.8 m
/// extent at 20 m/s: 0.740 s from first to last axle over one sensor, plus the 0.3 m sensor
/// separation, 0.015 s, plus 2 × 1 s), contiguous AccelerationBlocks per sensor at 2560 Hz, chunks
/// uncompressed; the CSV has one row per sample; `replay` reads the bag with no bad
/// message and evaluates both passages.
#[test]
fn time_domain_bag_and_csv_are_read_by_replay() {
    let dir = tmp("round");
    let (bag, csv) = (dir.join("td.mcap"), dir.join("csv"));
    let out = ok(&run(&[
        "simulate",
        "--time-domain",
        "--passages",
        "2",
        "--speed-mps",
        "20",
        "--fmax-hz",
        "500",
        "--sample-rate-hz",
        "2560",
        "--contact",
        "linear",
        "--window-s",
        "1",
        "--sensor",
        "a=0.2142",
        "--sensor",
        "b=0.5142",
        "--set",
        "node.recording.compression=none",
        "--out",
        s(&bag),
        "--csv",
        s(&csv),
    ]));
    assert!(
        out.contains("fit error against the configured pad"),
        "{out}"
    );
    assert!(out.contains("2 passage(s) at 20.00 m/s"), "{out}");

    let bytes = std::fs::read(&bag).unwrap();
    let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression.is_empty())
    );

    let (mut states, mut passages, mut blocks) = (0, Vec::new(), Vec::new());
    for m in BagReader::open([&bag]).unwrap() {
        let m = m.unwrap();
        match m.topic() {
            topics::TRACK_STATE => states += 1,
            topics::PASSAGE => passages.push(m.decode::<TrainPassage>().unwrap()),
            topics::ACCELERATION => blocks.push(m.decode::<AccelerationBlock>().unwrap()),
            other => panic!("unexpected topic {other}"),
        }
    }
    assert_eq!(states, 1);
    assert_eq!(passages.len(), 2);
    for p in &passages {
        assert_eq!(p.axle_loads_n.len(), 4);
        assert_eq!(p.speed_mps, 20.0);
        let len_s = (p.passage_end.to_nanos() - p.passage_start.to_nanos()) as f64 * 1e-9;
        // Window from sample indices: ±1 sample (1/2560 s) on either end.
        assert!(
            (len_s - (14.8 + 0.3) / 20.0 - 2.0).abs() < 2.0 / 2560.0,
            "{len_s}"
        );
    }
    for id in ["a", "b"] {
        let mine: Vec<_> = blocks.iter().filter(|b| b.sensor_id == id).collect();
        assert!(!mine.is_empty());
        for (k, b) in mine.iter().enumerate() {
            assert_eq!(b.sequence, k as u64);
            assert_eq!(b.sample_rate_hz, 2560.0);
        }
    }

    let files: Vec<_> = std::fs::read_dir(&csv)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(files.len(), 4, "{files:?}");
    let text = std::fs::read_to_string(csv.join("passage_001_sensors.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time_s,a,b"));
    let rows = lines.count();
    // The run: leading wheel 8 m + 1 s before sensor a until the last wheel is as far
    // past b.
    let expect = ((28.0 + 0.3 + 14.8 + 28.0) / 20.0 * 2560.0) as usize;
    assert!(rows.abs_diff(expect) <= 2, "{rows} vs {expect}");

    let text = ok(&run(&["replay", s(&bag)]));
    assert!(text.contains("passages: 2 received, 2 evaluated"), "{text}");
    assert!(text.contains("bad messages: none"), "{text}");
}

/// Bad input gives a one-line usage error (exit 2), not a panic.
#[test]
fn time_domain_bad_arguments_are_usage_errors() {
    let dir = tmp("bad");
    let bag = dir.join("x.mcap");
    for args in [
        &["--sensor", "nonsense"][..],
        &["--cars", "0"],
        &["--passages", "0"],
        &["--speed-mps=-3"],
        &["--cars", "2", "--car-spacing-m", "5"],
        &["--window-s=-1"],
    ] {
        let mut all = vec!["simulate", "--time-domain", "--out", s(&bag)];
        all.extend_from_slice(args);
        let o = run(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {o:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}

/// Without `--sensor`, `--sample-rate-hz` and `--window-s`, the sensors of
/// `config/site.yaml`'s `wayside.sensors` are simulated where the file puts them (rail_z_1
/// mid-span at chainage 1234.5 → 0.5 l = 0.2142 m, rail_z_2 over the next rail seat 0.2142 m
/// further → 0.4284 m), at their configured 12 800 Hz, and — both being fixed sensors — the
/// TrainPassage opens at the first axle over rail_z_1 and closes at the last axle over
/// rail_z_2: (14.8 m wheel extent + 0.2142 m) / 20 m/s, ±1 sample each end.
#[test]
fn time_domain_defaults_follow_the_configured_wayside_sensors() {
    let dir = tmp("site");
    let bag = dir.join("site.mcap");
    let out = ok(&run(&[
        "simulate",
        "--time-domain",
        "--params",
        "config/site.yaml",
        "--speed-mps",
        "20",
        "--fmax-hz",
        "500",
        "--contact",
        "linear",
        "--out",
        s(&bag),
    ]));
    assert!(
        out.contains("sensors rail_z_1@0.2142 m, rail_z_2@0.4284 m, 12800 Hz"),
        "{out}"
    );
    let mut passages = Vec::new();
    let mut rates = Vec::new();
    for m in BagReader::open([&bag]).unwrap() {
        let m = m.unwrap();
        match m.topic() {
            topics::PASSAGE => passages.push(m.decode::<TrainPassage>().unwrap()),
            topics::ACCELERATION => {
                rates.push(m.decode::<AccelerationBlock>().unwrap().sample_rate_hz)
            }
            _ => {}
        }
    }
    assert_eq!(passages.len(), 1);
    assert!(!rates.is_empty() && rates.iter().all(|&r| r == 12_800.0));
    let p = &passages[0];
    let len_s = (p.passage_end.to_nanos() - p.passage_start.to_nanos()) as f64 * 1e-9;
    assert!(
        (len_s - (14.8 + 0.2142) / 20.0).abs() < 2.0 / 12_800.0,
        "{len_s}"
    );
}
