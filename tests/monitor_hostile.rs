//! Valid bags and messages that used to break the monitoring pipeline (issue 9, "Valid bags
//! and messages that break the pipeline"): one regression test per class, bounded sizes.
//!
//! Evidence: most tests inject one hostile message into the messages of bags/demo.mcap and
//! compare the pipeline's results with those of the untouched bag — the clean run is the
//! reference, it does not depend on the limit under test — and check that the hostile
//! message was counted under its own cause. Exact equality (verdicts and the bits of every
//! measured band PSD): a rejected message must change nothing.

use symtrack::bag::BagReader;
use symtrack::config::{self, LoadedParams};
use symtrack::monitor::imu::{ImuAssembler, ImuSensorConfig, RESYNC_SAMPLES};
use symtrack::monitor::{BadCause, Event, MAX_LOG_TIME_NS, Monitor, Pipeline};
use symtrack::msgs::{
    AccelerationBlock, Header, Imu, RosMessage, Time, TrackState, TrainPassage, Vector3,
};

/// One recorded message.
#[derive(Clone)]
struct Msg {
    topic: String,
    type_name: String,
    data: Vec<u8>,
    log_ns: u64,
}

fn paper() -> LoadedParams {
    config::load(
        concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml").as_ref(),
        &[],
    )
    .unwrap()
}

fn demo() -> Vec<Msg> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/bags/demo.mcap");
    BagReader::open([path])
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            Msg {
                topic: m.topic().to_string(),
                type_name: m.type_name().to_string(),
                data: m.data.clone(),
                log_ns: m.log_time_ns,
            }
        })
        .collect()
}

fn monitor(loaded: &LoadedParams) -> Monitor {
    let cfg = loaded.monitor_config(vec!["rail_z_1".into(), "rail_z_2".into()]);
    Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), cfg).unwrap()
}

/// What a run leaves: per passage its id, verdict and the bits of every measured band PSD,
/// and the bad-input counts.
#[derive(Debug, PartialEq)]
struct Outcome {
    passages: Vec<(String, String, Vec<u64>)>,
    bad: std::collections::BTreeMap<String, u64>,
}

/// The messages through a [`Pipeline`] as `symtrack replay` feeds them (1 s ticks).
fn run(loaded: &LoadedParams, msgs: &[Msg]) -> Outcome {
    let mut p = Pipeline::new(monitor(loaded), 1.0, &[]).unwrap();
    for m in msgs {
        p.message(&m.topic, &m.type_name, &m.data, m.log_ns);
    }
    p.finish(0);
    let m = p.monitor();
    Outcome {
        passages: m
            .results()
            .iter()
            .map(|r| {
                (
                    r.passage_id.clone(),
                    r.verdict.name().to_string(),
                    r.sensors
                        .iter()
                        .flat_map(|s| s.measured_psd.iter().map(|v| v.to_bits()))
                        .collect(),
                )
            })
            .collect(),
        bad: m.summary().bad,
    }
}

fn first_block(msgs: &[Msg]) -> (usize, AccelerationBlock) {
    msgs.iter()
        .enumerate()
        .find(|(_, m)| m.type_name == AccelerationBlock::TYPE_NAME)
        .map(|(i, m)| (i, AccelerationBlock::from_cdr(&m.data).unwrap()))
        .unwrap()
}

fn block_msg(b: &AccelerationBlock, log_ns: u64) -> Msg {
    Msg {
        topic: "/symtrack/acceleration".into(),
        type_name: AccelerationBlock::TYPE_NAME.into(),
        data: b.to_cdr(),
        log_ns,
    }
}

fn only(cause: BadCause, n: u64) -> std::collections::BTreeMap<String, u64> {
    [(cause.name().to_string(), n)].into_iter().collect()
}

/// Clean reference: the demo bag has no bad input and six passages.
fn clean(loaded: &LoadedParams, msgs: &[Msg]) -> Outcome {
    let c = run(loaded, msgs);
    assert_eq!(c.passages.len(), 6);
    assert!(c.bad.is_empty(), "{:?}", c.bad);
    c
}

/// Log times 2^64 − 1, 2^63 and 2^63 + 1 (a message that made replay hang, its tick
/// arithmetic wrapping) are rejected before they move the clock: counted as `bad_log_time`,
/// results identical to the clean bag. A message at 2^63 − 1 at the very end (valid log time,
/// absurd stamp) finishes without overflow and is counted as `stamp_out_of_range`.
#[test]
fn log_times_at_or_above_2_pow_63_are_counted_and_change_nothing() {
    let loaded = paper();
    let msgs = demo();
    let reference = clean(&loaded, &msgs);
    let (i, b) = first_block(&msgs);
    let mut hostile = msgs.clone();
    for (k, t) in [u64::MAX, MAX_LOG_TIME_NS, MAX_LOG_TIME_NS + 1]
        .into_iter()
        .enumerate()
    {
        hostile.insert(i + 1 + k, block_msg(&b, t));
    }
    let track = TrackState::default().to_cdr();
    hostile.insert(
        i + 4,
        Msg {
            topic: "/symtrack/track_state".into(),
            type_name: TrackState::TYPE_NAME.into(),
            data: track,
            log_ns: u64::MAX,
        },
    );
    let out = run(&loaded, &hostile);
    assert_eq!(out.passages, reference.passages);
    assert_eq!(out.bad, only(BadCause::BadLogTime, 4));

    let mut late = msgs.clone();
    late.push(block_msg(&b, MAX_LOG_TIME_NS - 1));
    let out = run(&loaded, &late);
    assert_eq!(out.passages, reference.passages);
    assert_eq!(out.bad, only(BadCause::StampOutOfRange, 1));

    // The monitor itself refuses such log times too (embedders call it directly).
    let mut m = monitor(&loaded);
    assert!(m.handle(Event::Tick, u64::MAX).is_empty());
    assert_eq!(m.summary().bad, only(BadCause::BadLogTime, 1));
}

/// A 1e6-sample block (200 s at the demo's rate) used to be accepted and then silently
/// displace the sensor's real blocks for 200 s. Now it is `block_too_long` (limit
/// `max_block_s` = 10 s), as is a block of more than 2^20 samples whatever its rate, and the
/// results equal the clean bag's. A long block within the limit (5 s) still displaces real
/// blocks, but every real block it displaces is counted (`block_out_of_order`): bounded and
/// reported, not silent.
#[test]
fn an_absurdly_long_block_is_rejected_and_a_long_one_is_counted() {
    let loaded = paper();
    let msgs = demo();
    let reference = clean(&loaded, &msgs);
    let (i, b) = first_block(&msgs);
    let fs = b.sample_rate_hz;
    let mut long = b.clone();
    long.samples_mps2 = vec![0.0; (200.0 * fs) as usize];
    let mut many = b.clone();
    many.sample_rate_hz = 1.0e6;
    many.samples_mps2 = vec![0.0; (1 << 20) + 1];
    let mut hostile = msgs.clone();
    hostile.insert(i + 1, block_msg(&long, msgs[i].log_ns));
    hostile.insert(i + 2, block_msg(&many, msgs[i].log_ns));
    let out = run(&loaded, &hostile);
    assert_eq!(out.passages, reference.passages);
    assert_eq!(out.bad, only(BadCause::BlockTooLong, 2));

    // 5 s of zeros at the start of the first passage's data: within the limit.
    let mut five = b.clone();
    five.samples_mps2 = vec![0.0; (5.0 * fs) as usize];
    let mut hostile = msgs.clone();
    hostile.insert(i, block_msg(&five, msgs[i].log_ns));
    let out = run(&loaded, &hostile);
    let displaced = out.bad.get("block_out_of_order").copied().unwrap_or(0);
    assert!(displaced > 0, "{:?}", out.bad);
}

/// Blocks stamped at the epoch (1970) or a year ahead of their log time, and passages
/// stamped so, are `stamp_out_of_range` (rule: the stamps must come within
/// `max_stamp_skew_s` = 600 s of the message's log time); results identical to the clean bag.
#[test]
fn blocks_and_passages_stamped_1970_or_a_year_ahead_are_counted() {
    let loaded = paper();
    let msgs = demo();
    let reference = clean(&loaded, &msgs);
    let (i, b) = first_block(&msgs);
    let year_ns = 365 * 86_400 * 1_000_000_000i64;
    let mut epoch = b.clone();
    epoch.header.stamp = Time::from_nanos(0);
    let mut ahead = b.clone();
    ahead.header.stamp = Time::from_nanos(b.header.stamp.to_nanos() + year_ns);
    let passage = |start: i64| TrainPassage {
        passage_id: "hostile".into(),
        speed_mps: 20.0,
        passage_start: Time::from_nanos(start),
        passage_end: Time::from_nanos(start + 10_000_000_000),
        ..Default::default()
    };
    let log = msgs[i].log_ns;
    let mut hostile = msgs.clone();
    hostile.insert(i + 1, block_msg(&epoch, log));
    hostile.insert(i + 2, block_msg(&ahead, log));
    for (k, start) in [0, log as i64 + year_ns].into_iter().enumerate() {
        hostile.insert(
            i + 3 + k,
            Msg {
                topic: "/symtrack/train_passage".into(),
                type_name: TrainPassage::TYPE_NAME.into(),
                data: passage(start).to_cdr(),
                log_ns: log,
            },
        );
    }
    let out = run(&loaded, &hostile);
    assert_eq!(out.passages, reference.passages);
    assert_eq!(out.bad, only(BadCause::StampOutOfRange, 4));
}

/// One block stamped 500 s ahead (within the stamp limit) sits at the front of its sensor's
/// queue; the old front-only pruning then kept every later block. 400 s of 0.1 s blocks at 10
/// per second: what stays buffered is the retention (60 s = 600 blocks) plus that one block
/// and the few blocks of the current second, not 4001.
#[test]
fn pruning_works_past_a_future_stamp() {
    let loaded = paper();
    let mut m = monitor(&loaded);
    let t0: i64 = 1_780_000_000_000_000_000;
    let block = |stamp: i64, seq: u64| AccelerationBlock {
        header: Header {
            stamp: Time::from_nanos(stamp),
            frame_id: String::new(),
        },
        sensor_id: "rail_z_1".into(),
        axis: 2,
        sample_rate_hz: 2560.0,
        sequence: seq,
        full_scale_mps2: 0.0,
        samples_mps2: vec![0.1; 256],
    };
    m.handle(Event::Block(block(t0 + 500_000_000_000, 0)), t0 as u64);
    for k in 0..4000u64 {
        let t = t0 + k as i64 * 100_000_000;
        m.handle(Event::Block(block(t, k + 1)), t as u64);
    }
    assert!(m.summary().bad.is_empty(), "{:?}", m.summary().bad);
    let n = m.buffered_blocks();
    assert!((600..=603).contains(&n), "{n} blocks buffered");
}

/// Pending passages and a passage's duration are bounded (`max_pending_passages` = 64,
/// `max_passage_s` = 1800 s) and each excess is counted; a passage ending a day ahead of its
/// log time is out of range (600 s), one lasting two hours too long.
#[test]
fn pending_passages_and_passage_duration_are_bounded() {
    let loaded = paper();
    let mut cfg = loaded.monitor_config(vec!["rail_z_1".into()]);
    cfg.grid.points = 64;
    let mut m = Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), cfg).unwrap();
    let t0: i64 = 1_780_000_000_000_000_000;
    let passage = |id: usize, start: i64, end: i64| TrainPassage {
        passage_id: format!("p{id}"),
        speed_mps: 20.0,
        passage_start: Time::from_nanos(start),
        passage_end: Time::from_nanos(end),
        ..Default::default()
    };
    for id in 0..100 {
        m.handle(
            Event::Passage(passage(id, t0, t0 + 300_000_000_000)),
            t0 as u64,
        );
    }
    assert_eq!(m.pending_passages(), 64);
    assert_eq!(m.summary().bad, only(BadCause::TooManyPendingPassages, 36));
    let hours2 = 7_200_000_000_000i64;
    m.handle(Event::Passage(passage(100, t0, t0 + hours2)), t0 as u64);
    let day = 86_400_000_000_000i64;
    m.handle(
        Event::Passage(passage(101, t0 + day, t0 + day + 1)),
        t0 as u64,
    );
    let bad = m.summary().bad;
    assert_eq!(bad.get("passage_too_long"), Some(&1));
    assert_eq!(bad.get("stamp_out_of_range"), Some(&1));
    assert_eq!(m.pending_passages(), 64);
}

/// One Imu sample stamped a year ahead used to make the assembler reject every later sample
/// until the clock caught up. Now, after [`RESYNC_SAMPLES`] rejected samples that form a
/// contiguous stream, it resynchronises: 63 samples are lost (counted), the rest of the
/// 2000 samples are assembled into blocks again.
#[test]
fn imu_resynchronises_after_a_future_stamp() {
    let mut a = ImuAssembler::new(ImuSensorConfig {
        block_samples: 64,
        ..ImuSensorConfig::new("/imu", "rail_z_1", 1000.0)
    })
    .unwrap();
    let t0: i64 = 1_780_000_000_000_000_000;
    let imu = |t: i64| Imu {
        header: Header {
            stamp: Time::from_nanos(t),
            frame_id: String::new(),
        },
        linear_acceleration: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 1.0,
        },
        ..Default::default()
    };
    let mut emitted = 0usize;
    let mut rejected = 0usize;
    for k in 0..2000i64 {
        let t = if k == 1000 {
            t0 + 365 * 86_400_000_000_000
        } else {
            t0 + k * 1_000_000
        };
        let p = a.push(&imu(t));
        rejected += p.rejected as usize;
        emitted += p.blocks.iter().map(|b| b.samples_mps2.len()).sum::<usize>();
    }
    emitted += a.flush().map_or(0, |b| b.samples_mps2.len());
    assert_eq!(rejected, RESYNC_SAMPLES - 1);
    // Lost: the rejected samples and the one future sample (a block of 1, dropped).
    assert_eq!(emitted, 2000 - (RESYNC_SAMPLES - 1) - 1);
}

/// A block the passage's Welch stream refuses (here an exact duplicate of a recorded block:
/// same stamp and sequence number) used to be dropped with `let _ =`; now each refusal is
/// counted as `block_out_of_order`, and the results stay those of the clean bag.
#[test]
fn refused_blocks_are_counted() {
    let loaded = paper();
    let msgs = demo();
    let reference = clean(&loaded, &msgs);
    // A block inside the first passage: the middle block of the bag's first 40 % (the demo's
    // passages are spread over the bag).
    let blocks: Vec<usize> = msgs
        .iter()
        .enumerate()
        .filter(|(_, m)| m.type_name == AccelerationBlock::TYPE_NAME)
        .map(|(i, _)| i)
        .collect();
    let mut found = false;
    for &i in blocks.iter().step_by(37) {
        let mut hostile = msgs.clone();
        let dup = hostile[i].clone();
        hostile.insert(i + 1, dup);
        let out = run(&loaded, &hostile);
        if out.bad.is_empty() {
            continue; // the block lies outside every passage
        }
        assert_eq!(out.passages, reference.passages);
        assert!(
            out.bad.keys().all(|k| k == "block_out_of_order"),
            "{:?}",
            out.bad
        );
        found = true;
        break;
    }
    assert!(found, "no duplicated block fell inside a passage");
}

/// `!custom` (and any other) YAML tag in a parameter file is refused with one line naming the
/// key; a 50 MiB `node.name` is refused by the ROS name rules (≤ 255 characters) with a
/// one-line error that quotes at most 80 characters of it; the new pipeline limits are
/// validated like every other setting.
#[test]
fn parameter_files_with_tags_or_absurd_names_are_refused() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")).unwrap();
    let base = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config"));
    let tagged = text.replacen(
        "youngs_modulus_pa: 2.059e11",
        "youngs_modulus_pa: !custom 2.059e11",
        1,
    );
    assert_ne!(tagged, text);
    let e = config::load_str(&tagged, &[], base)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("track.rail.youngs_modulus_pa") && e.contains("!custom"),
        "{e}"
    );
    assert!(!e.contains('\n'));
    let e = config::load_str("!custom {}", &[], base)
        .unwrap_err()
        .to_string();
    assert!(e.contains("tag"), "{e}");

    let name = "n".repeat(50 << 20);
    let big = format!("{text}\n    node:\n      name: {name}\n");
    let e = config::load_str(&big, &[], base).unwrap_err().to_string();
    assert!(
        e.starts_with("node.name = nnn"),
        "{}",
        &e[..e.len().min(200)]
    );
    assert!(e.len() < 300 && !e.contains('\n'), "{} bytes", e.len());
    assert!(e.contains("255"), "{e}");

    for (set, key) in [
        (
            "node.pipeline.max_pending_passages=0",
            "max_pending_passages",
        ),
        ("node.pipeline.max_block_s=nan", "max_block_s"),
        ("node.pipeline.max_stamp_skew_s=-1", "max_stamp_skew_s"),
        ("node.pipeline.max_passage_s=1e300", "max_passage_s"),
    ] {
        let e = config::load_str(&text, &[set.to_string()], base)
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{set}: {e}");
    }
}
