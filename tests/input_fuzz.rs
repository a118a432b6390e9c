//! Fuzzing on stable Rust of the three non-bag inputs of issue 9: CDR bytes → every message
//! decoder, parameter YAML → load and validation, event sequences (stamps, log times,
//! rates, lengths) → `monitor::Pipeline`.
//!
//! Driver: `rand` (already a dependency) seeds each case, so case `i` of seed `s` is always
//! the same input (`SYMTRACK_FUZZ_CASE=i cargo test --release --test input_fuzz
//! fuzz_one_input -- --ignored --nocapture` replays one). Cases run in process under
//! `catch_unwind` (a panic is counted); a watchdog thread ends the run if one case takes
//! longer than 10 s (a hang); a counting global allocator records the peak heap of each case
//! and refuses any single allocation over 1 GiB (an attempted huge allocation aborts the run
//! instead of swapping). Properties checked besides "no panic": a decoded message re-encodes
//! and decodes to itself; an accepted parameter file builds a monitor; the pipeline keeps its
//! buffers within the configured limits and evaluates no more passages than it received.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use symtrack::config;
use symtrack::monitor::{Monitor, Pipeline};
use symtrack::msgs::*;

// ---------------------------------------------------------------------------------------
// Counting allocator.

struct Counting;
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
const CAP: usize = 1 << 30;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if l.size() > CAP {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = CURRENT.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        CURRENT.fetch_sub(l.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

// ---------------------------------------------------------------------------------------
// Targets.

/// Outcome of one case.
enum Verdict {
    Accepted,
    CleanError,
    Violation(String),
}

fn interesting_u32(rng: &mut StdRng, len: usize) -> u32 {
    match rng.random_range(0..8) {
        0 => 0,
        1 => u32::MAX,
        2 => 0x7fff_ffff,
        3 => len as u32,
        4 => len as u32 + 1,
        5 => 1 << rng.random_range(0..32),
        _ => rng.random(),
    }
}

/// A valid message of each type (random contents), encoded.
fn seed_message(rng: &mut StdRng) -> Vec<u8> {
    let stamp = Time::from_nanos(rng.random_range(-1i64 << 60..1i64 << 60));
    let header = Header {
        stamp,
        frame_id: "f".repeat(rng.random_range(0..8)),
    };
    let n = rng.random_range(0..64);
    match rng.random_range(0..9) {
        0 => AccelerationBlock {
            header,
            sensor_id: "rail_z_1".into(),
            axis: 2,
            sample_rate_hz: rng.random(),
            sequence: rng.random(),
            full_scale_mps2: 1.0,
            samples_mps2: (0..n).map(|_| rng.random()).collect(),
        }
        .to_cdr(),
        1 => TrainPassage {
            header,
            passage_id: "p".into(),
            speed_mps: rng.random(),
            passage_start: stamp,
            passage_end: stamp,
            ..Default::default()
        }
        .to_cdr(),
        2 => TrackState {
            header,
            irregularity_class: "aar5".into(),
            ..Default::default()
        }
        .to_cdr(),
        3 => Imu {
            header,
            ..Default::default()
        }
        .to_cdr(),
        4 => PsdBands {
            header,
            band_centre_hz: (0..n).map(|_| rng.random()).collect(),
            ..Default::default()
        }
        .to_cdr(),
        5 => SpectrumDeviation {
            header,
            ..Default::default()
        }
        .to_cdr(),
        6 => DiagnosticArray {
            header,
            status: (0..n % 4)
                .map(|_| DiagnosticStatus {
                    values: vec![KeyValue::default(); n % 3],
                    ..Default::default()
                })
                .collect(),
        }
        .to_cdr(),
        7 => Log {
            msg: "m".repeat(n),
            ..Default::default()
        }
        .to_cdr(),
        _ => header.to_cdr(),
    }
}

fn mutate_bytes(rng: &mut StdRng, b: &mut Vec<u8>) {
    for _ in 0..rng.random_range(1..6) {
        let len = b.len();
        match rng.random_range(0..7) {
            0 if len > 0 => {
                let i = rng.random_range(0..len);
                b[i] ^= 1 << rng.random_range(0..8);
            }
            1 if len >= 8 => {
                // A (length) field: 4 aligned bytes after the header.
                let i = 4 + rng.random_range(0..(len - 4) / 4) * 4;
                let v = interesting_u32(rng, len).to_le_bytes();
                let end = (i + 4).min(len);
                b[i..end].copy_from_slice(&v[..end - i]);
            }
            2 if len > 0 => b.truncate(rng.random_range(0..len)),
            3 => b.extend((0..rng.random_range(0..16)).map(|_| rng.random::<u8>())),
            4 if len > 4 => b[1] = rng.random_range(0..3),
            5 => {
                *b = (0..rng.random_range(0..64))
                    .map(|_| rng.random::<u8>())
                    .collect()
            }
            _ => {}
        }
    }
}

/// Decodes with every decoder; a successful decode must round-trip.
fn cdr_case(rng: &mut StdRng) -> Verdict {
    let mut b = seed_message(rng);
    mutate_bytes(rng, &mut b);
    /// A decoded message re-encodes to bytes that decode and re-encode to the same bytes
    /// (bytes, not values: NaN fields do not compare equal).
    fn check<M: RosMessage>(b: &[u8], ok: &mut bool) -> Option<String> {
        let m = M::from_cdr(b).ok()?;
        *ok = true;
        let once = m.to_cdr();
        let twice = M::from_cdr(&once).map(|x| x.to_cdr());
        (twice.ok().as_ref() != Some(&once))
            .then(|| format!("{} does not round-trip", M::TYPE_NAME))
    }
    let mut ok = false;
    let problems: Vec<String> = [
        check::<AccelerationBlock>(&b, &mut ok),
        check::<TrainPassage>(&b, &mut ok),
        check::<TrackState>(&b, &mut ok),
        check::<Imu>(&b, &mut ok),
        check::<PsdBands>(&b, &mut ok),
        check::<SpectrumDeviation>(&b, &mut ok),
        check::<DiagnosticArray>(&b, &mut ok),
        check::<Log>(&b, &mut ok),
        check::<Header>(&b, &mut ok),
    ]
    .into_iter()
    .flatten()
    .collect();
    if !problems.is_empty() {
        return Verdict::Violation(problems.join("; "));
    }
    if ok {
        Verdict::Accepted
    } else {
        Verdict::CleanError
    }
}

fn paper_text() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")).unwrap()
    })
}

/// Parameter YAML: the paper file with values replaced by extreme ones, lines deleted or
/// duplicated, tags and junk inserted; plus a node section with random pipeline limits.
fn yaml_case(rng: &mut StdRng) -> Verdict {
    let mut lines: Vec<String> = paper_text().lines().map(str::to_string).collect();
    lines.push("    node:".into());
    lines.push("      pipeline:".into());
    for k in [
        "max_block_s",
        "max_stamp_skew_s",
        "max_passage_s",
        "max_pending_passages",
        "retention_s",
        "tick_s",
        "points",
    ] {
        if rng.random_bool(0.05) {
            lines.push(format!("        {k}: {}", extreme(rng)));
        }
    }
    let values = [
        "nan",
        ".inf",
        "-.inf",
        "0",
        "-1",
        "1e308",
        "-1e-308",
        "18446744073709551616",
        "\"\"",
        "~",
        "[]",
        "{}",
        "!custom 1",
        "!!binary aGk=",
        "&a 1",
        "*a",
        "'x'",
        "true",
        "0x10",
    ];
    for _ in 0..rng.random_range(1..5) {
        let n = lines.len();
        let i = rng.random_range(0..n);
        match rng.random_range(0..5) {
            0 | 1 => {
                if let Some(c) = lines[i].find(": ") {
                    let head = lines[i][..c + 2].to_string();
                    let v = if rng.random_bool(0.5) {
                        values[rng.random_range(0..values.len())].to_string()
                    } else {
                        extreme(rng)
                    };
                    lines[i] = format!("{head}{v}");
                }
            }
            2 => {
                lines.remove(i);
            }
            3 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            _ => {
                let junk: String = (0..rng.random_range(0..20))
                    .map(|_| rng.random_range(b' '..b'~') as char)
                    .collect();
                lines.insert(i, junk);
            }
        }
    }
    let text = lines.join("\n");
    let base = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config"));
    match config::load_str(&text, &[], base) {
        Err(e) => {
            let m = e.to_string();
            if m.contains('\n') || m.len() > 1000 {
                Verdict::Violation(format!("error is not one short line: {} bytes", m.len()))
            } else {
                Verdict::CleanError
            }
        }
        Ok(loaded) => {
            let mut cfg = loaded.monitor_config(vec!["s".into()]);
            cfg.grid.points = cfg.grid.points.min(64);
            match Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), cfg) {
                Ok(_) => Verdict::Accepted,
                Err(e) => Verdict::Violation(format!("validated file builds no monitor: {e}")),
            }
        }
    }
}

fn extreme(rng: &mut StdRng) -> String {
    match rng.random_range(0..6) {
        0 => format!(
            "{}",
            rng.random::<f64>() * 10f64.powi(rng.random_range(-300..300))
        ),
        1 => format!("{}", -(rng.random_range(0..1000) as f64)),
        2 => format!("{}", rng.random::<u64>()),
        3 => format!("{}", rng.random_range(0..100)),
        4 => "n".repeat(rng.random_range(0..600)),
        _ => format!("{}", rng.random::<i64>()),
    }
}

/// `n` samples in (−1, 1) m/s²: the first 256 drawn, the rest repeating them (a long block
/// tests lengths and limits, not values; drawing each of up to 200 000 samples was a tenth
/// of the run).
fn samples(rng: &mut StdRng, n: usize) -> Vec<f32> {
    let head: Vec<f32> = (0..n.min(256))
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    (0..n).map(|j| head[j % 256]).collect()
}

/// The CDR of `head` with `samples` as its `samples_mps2` — the bytes `to_cdr` gives (checked
/// by `block_cdr_is_to_cdr`), built by appending to the encoding of the sample-less block
/// (the sequence is the last field): serde's per-element encoding of blocks of up to 200 000
/// samples, and decoding them back, was half of an event-sequence case.
fn block_cdr(head: &AccelerationBlock, samples: &[f32]) -> Vec<u8> {
    assert!(head.samples_mps2.is_empty());
    let mut out = head.to_cdr();
    let n = out.len();
    out[n - 4..].copy_from_slice(&(samples.len() as u32).to_le_bytes());
    out.reserve(samples.len() * 4);
    for x in samples {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

#[test]
fn block_cdr_is_to_cdr() {
    let mut rng = StdRng::seed_from_u64(3);
    for n in [0, 1, 2, 3, 7, 256, 1001, 30_000] {
        for id in ["", "a", "abc", "sensor-12"] {
            let head = AccelerationBlock {
                header: Header {
                    stamp: Time::from_nanos(rng.random()),
                    frame_id: "f".repeat(n % 5),
                },
                sensor_id: id.into(),
                axis: rng.random(),
                sample_rate_hz: rng.random(),
                sequence: rng.random(),
                full_scale_mps2: rng.random(),
                samples_mps2: Vec::new(),
            };
            let s = samples(&mut rng, n);
            let full = AccelerationBlock {
                samples_mps2: s.clone(),
                ..head.clone()
            };
            assert_eq!(block_cdr(&head, &s), full.to_cdr(), "n {n}, id {id:?}");
        }
    }
}

/// A shared monitor setup (loading and validating the paper file per case would dominate).
fn loaded() -> &'static config::LoadedParams {
    static L: std::sync::OnceLock<config::LoadedParams> = std::sync::OnceLock::new();
    L.get_or_init(|| {
        config::load(
            concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml").as_ref(),
            &[],
        )
        .unwrap()
    })
}

/// Event sequences: blocks, passages, track states and Imu samples with stamps, log times,
/// rates and lengths drawn from plausible and hostile ranges, through a 2-sensor pipeline
/// (one sensor on Imu) with a coarse prediction grid (64 points: the physics is not under
/// test, the bookkeeping is).
fn pipeline_case(rng: &mut StdRng) -> Verdict {
    let l = loaded();
    let mut cfg = l.monitor_config(vec!["a".into(), "b".into()]);
    cfg.grid.points = 64;
    cfg.limits.max_pending_passages = 8;
    let limits = cfg.limits.clone();
    let m = Monitor::new(l.track_model(), l.params.monitoring.clone(), cfg).unwrap();
    let imu = symtrack::monitor::imu::ImuSensorConfig {
        block_samples: 16,
        ..symtrack::monitor::imu::ImuSensorConfig::new("/imu", "b", 1000.0)
    };
    let mut p = Pipeline::new(m, rng.random_range(0.05..5.0), &[imu]).unwrap();
    let t0: i64 = 1_780_000_000_000_000_000;
    let mut log: u64 = t0 as u64;
    let mut stamp = t0;
    let mut seq = 0u64;
    let events = rng.random_range(1..400);
    for _ in 0..events {
        // Log time: mostly forward in small steps, sometimes hostile.
        log = match rng.random_range(0..100) {
            0 => u64::MAX,
            1 => 1 << 63,
            2 => (1 << 63) - 1,
            3 => 0,
            4 => log.saturating_sub(rng.random_range(0..10_000_000_000)),
            5 => log.saturating_add(rng.random_range(0..1u64 << 50)),
            _ => log.saturating_add(rng.random_range(0..50_000_000)),
        };
        let st = match rng.random_range(0..40) {
            0 => 0,
            1 => i64::MAX,
            2 => i64::MIN,
            3 => stamp + rng.random_range(-1i64 << 45..1i64 << 45),
            _ => {
                stamp += rng.random_range(0..60_000_000);
                stamp
            }
        };
        let time = Time::from_nanos(st);
        let header = Header {
            stamp: time,
            frame_id: String::new(),
        };
        let (topic, type_name, data) = match rng.random_range(0..10) {
            0..5 => {
                let rate = match rng.random_range(0..10) {
                    0 => f64::NAN,
                    1 => rng.random::<f64>() * 1e-300,
                    2 => 1e300,
                    3 => -1.0,
                    _ => 2560.0 * (1.0 + rng.random_range(-0.01..0.01)),
                };
                let n = match rng.random_range(0..20) {
                    0 => 0,
                    1 => rng.random_range(0..200_000),
                    _ => 256,
                };
                seq = match rng.random_range(0..10) {
                    0 => rng.random(),
                    1 => seq,
                    _ => seq.wrapping_add(1),
                };
                let b = AccelerationBlock {
                    header,
                    sensor_id: if rng.random_bool(0.95) { "a" } else { "zz" }.into(),
                    axis: 2,
                    sample_rate_hz: rate,
                    sequence: seq,
                    full_scale_mps2: 0.0,
                    samples_mps2: Vec::new(),
                };
                (
                    "/a",
                    AccelerationBlock::TYPE_NAME,
                    block_cdr(&b, &samples(rng, n)),
                )
            }
            5 => {
                let dur = match rng.random_range(0..6) {
                    0 => -1_000_000_000,
                    1 => rng.random_range(0..i64::MAX / 4),
                    _ => rng.random_range(0..20_000_000_000),
                };
                let speed = match rng.random_range(0..8) {
                    0 => f64::NAN,
                    1 => -3.0,
                    2 => 1e9,
                    _ => rng.random_range(5.0..40.0),
                };
                let msg = TrainPassage {
                    header,
                    passage_id: "p".into(),
                    speed_mps: speed,
                    passage_start: time,
                    passage_end: Time::from_nanos(st.saturating_add(dur)),
                    ..Default::default()
                };
                ("/p", TrainPassage::TYPE_NAME, msg.to_cdr())
            }
            6 => {
                let msg = TrackState {
                    header,
                    generator_installed: rng.random(),
                    irregularity_class: ["", "aar5", "bogus"][rng.random_range(0..3)].into(),
                    pad_temperature_c: rng.random_range(-50.0..80.0),
                    ..Default::default()
                };
                ("/t", TrackState::TYPE_NAME, msg.to_cdr())
            }
            7 => {
                let mut b = seed_message(rng);
                mutate_bytes(rng, &mut b);
                ("/a", AccelerationBlock::TYPE_NAME, b)
            }
            _ => {
                let msg = Imu {
                    header,
                    linear_acceleration: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: if rng.random_bool(0.02) {
                            f64::INFINITY
                        } else {
                            rng.random()
                        },
                    },
                    ..Default::default()
                };
                ("/imu", Imu::TYPE_NAME, msg.to_cdr())
            }
        };
        p.message(topic, type_name, &data, log);
        if rng.random_bool(0.05) {
            p.advance(log.saturating_add(rng.random_range(0..5_000_000_000)));
        }
        let m = p.monitor();
        if m.pending_passages() > limits.max_pending_passages {
            return Verdict::Violation(format!("{} pending passages", m.pending_passages()));
        }
    }
    p.finish(0);
    let s = p.monitor().summary();
    if s.passages_evaluated > s.passages_received || p.monitor().pending_passages() != 0 {
        return Verdict::Violation(format!("passages: {s:?}"));
    }
    if s.bad.is_empty() {
        Verdict::Accepted
    } else {
        Verdict::CleanError
    }
}

// ---------------------------------------------------------------------------------------
// Driver.

/// Totals of a run of one target.
#[derive(Default, Debug)]
struct Totals {
    tried: u64,
    accepted: u64,
    clean_error: u64,
    violation: u64,
    panic: u64,
    peak: usize,
    max_ms: f64,
    examples: Vec<(u64, String)>,
    /// Stopped at the deadline before all cases ran.
    stopped: bool,
}

const TARGETS: [(&str, fn(&mut StdRng) -> Verdict); 3] = [
    ("cdr", cdr_case),
    ("yaml", yaml_case),
    ("pipeline", pipeline_case),
];

/// Case seed: target, run seed and case index mixed (splitmix64-like).
fn case_rng(target: usize, seed: u64, i: u64) -> StdRng {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(i)
        .wrapping_add((target as u64) << 56);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    StdRng::seed_from_u64(z ^ (z >> 31))
}

static STARTED_MS: AtomicU64 = AtomicU64::new(0);
static CASE: AtomicU64 = AtomicU64::new(u64::MAX);

/// The clock of the watchdog and of `STARTED_MS` (one for the whole process).
fn epoch() -> Instant {
    static E: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    *E.get_or_init(Instant::now)
}

/// Starts (once per process) a thread that ends the process when one case runs longer than
/// 10 s (a hang), naming it.
fn watchdog() {
    static STARTED: std::sync::Once = std::sync::Once::new();
    STARTED.call_once(|| {
        let start = epoch();
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_millis(500));
                let case = CASE.load(Ordering::Relaxed);
                let since = (start.elapsed().as_millis() as u64)
                    .saturating_sub(STARTED_MS.load(Ordering::Relaxed));
                if case != u64::MAX && since > 10_000 {
                    eprintln!("HANG: case {case} has run for {since} ms");
                    std::process::exit(101);
                }
            }
        });
    });
}

/// Deadline of a long run (`SYMTRACK_FUZZ_DEADLINE_UNIX`, seconds since the epoch): no case
/// starts after it, and the counts written are those of the cases that ran.
fn deadline() -> Option<std::time::SystemTime> {
    std::env::var("SYMTRACK_FUZZ_DEADLINE_UNIX")
        .ok()?
        .parse()
        .ok()
        .map(|s| std::time::UNIX_EPOCH + Duration::from_secs(s))
}

/// Runs cases `0..cases` of `target` (until `stop_at` if given).
fn fuzz(target: usize, seed: u64, cases: u64, stop_at: Option<std::time::SystemTime>) -> Totals {
    let start = epoch();
    watchdog();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut t = Totals::default();
    let f = TARGETS[target].1;
    for i in 0..cases {
        if i % 64 == 0 && stop_at.is_some_and(|d| std::time::SystemTime::now() >= d) {
            t.stopped = true;
            break;
        }
        let mut rng = case_rng(target, seed, i);
        let base = CURRENT.load(Ordering::Relaxed);
        PEAK.store(base, Ordering::Relaxed);
        STARTED_MS.store(start.elapsed().as_millis() as u64, Ordering::Relaxed);
        CASE.store(i, Ordering::Relaxed);
        let c0 = Instant::now();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(&mut rng)));
        CASE.store(u64::MAX, Ordering::Relaxed);
        t.max_ms = t.max_ms.max(c0.elapsed().as_secs_f64() * 1e3);
        t.peak = t
            .peak
            .max(PEAK.load(Ordering::Relaxed).saturating_sub(base));
        t.tried += 1;
        match r {
            Ok(Verdict::Accepted) => t.accepted += 1,
            Ok(Verdict::CleanError) => t.clean_error += 1,
            Ok(Verdict::Violation(m)) => {
                t.violation += 1;
                if t.examples.len() < 5 {
                    t.examples.push((i, m));
                }
            }
            Err(p) => {
                t.panic += 1;
                if t.examples.len() < 5 {
                    let m = p
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default();
                    t.examples.push((i, format!("panic: {m}")));
                }
            }
        }
    }
    std::panic::set_hook(hook);
    t
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn assert_clean(name: &str, t: &Totals) {
    assert_eq!(
        (t.violation, t.panic),
        (0, 0),
        "{name}: failures (reproduce with SYMTRACK_FUZZ_TARGET={name} SYMTRACK_FUZZ_CASE=<i>): {:?}",
        t.examples
    );
    // A case holds at most one 200 000-sample block (0.8 MB), 60 s of 256-sample blocks and
    // a 64-point prediction per passage: 64 MiB is far above that, far below a runaway.
    assert!(t.peak < 64 << 20, "{name}: peak heap {} bytes", t.peak);
}

/// CI: 100 000 CDR, 5000 YAML and 1000 event-sequence cases of seed `SYMTRACK_FUZZ_SEED`
/// (default 1); about 15 s in release on 2 shared cores.
#[test]
fn fuzz_inputs_bounded() {
    let seed = env_u64("SYMTRACK_FUZZ_SEED", 1);
    for (k, cases) in [(0, 100_000), (1, 5000), (2, 1000)] {
        let t0 = Instant::now();
        let t = fuzz(k, seed, cases, None);
        eprintln!(
            "{}: {cases} cases in {:.1} s: {t:?}",
            TARGETS[k].0,
            t0.elapsed().as_secs_f64()
        );
        assert_eq!(t.tried, cases);
        assert_clean(TARGETS[k].0, &t);
    }
}

/// One case, printed: `SYMTRACK_FUZZ_TARGET` (cdr, yaml, pipeline), `SYMTRACK_FUZZ_CASE`,
/// `SYMTRACK_FUZZ_SEED`.
#[test]
#[ignore = "reproduces one case"]
fn fuzz_one_input() {
    let name = std::env::var("SYMTRACK_FUZZ_TARGET").unwrap_or_else(|_| "cdr".into());
    let k = TARGETS.iter().position(|t| t.0 == name).unwrap();
    let mut rng = case_rng(
        k,
        env_u64("SYMTRACK_FUZZ_SEED", 1),
        env_u64("SYMTRACK_FUZZ_CASE", 0),
    );
    match (TARGETS[k].1)(&mut rng) {
        Verdict::Violation(m) => panic!("{m}"),
        Verdict::Accepted => eprintln!("accepted"),
        Verdict::CleanError => eprintln!("clean error"),
    }
}

/// The long run behind docs/robustness.md ("Messages, parameters and event sequences"):
/// `SYMTRACK_FUZZ_CASES` cases (default 10^6 in total, split 60/20/20 between cdr, yaml and
/// pipeline; `SYMTRACK_FUZZ_CASES_CDR` / `_YAML` / `_PIPELINE` set one target's count); writes
/// the counts between the `fuzz-inputs` markers; with `SYMTRACK_FUZZ_DEADLINE_UNIX` no case
/// starts after that time and a row says how many of its planned cases ran. Run through
/// scripts/fuzz_inputs.sh.
#[test]
#[ignore = "long fuzz run: scripts/fuzz_inputs.sh"]
fn fuzz_inputs_many() {
    let seed = env_u64("SYMTRACK_FUZZ_SEED", 1);
    let total = env_u64("SYMTRACK_FUZZ_CASES", 1_000_000);
    let split = [
        env_u64("SYMTRACK_FUZZ_CASES_CDR", total * 6 / 10),
        env_u64("SYMTRACK_FUZZ_CASES_YAML", total * 2 / 10),
        env_u64(
            "SYMTRACK_FUZZ_CASES_PIPELINE",
            total - total * 6 / 10 - total * 2 / 10,
        ),
    ];
    let doc = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/robustness.md");
    let text = std::fs::read_to_string(&doc).unwrap_or_default();
    let (begin, end) = ("<!-- fuzz-inputs:begin -->", "<!-- fuzz-inputs:end -->");
    let mut rows = Vec::new();
    let mut kept = Vec::new();
    let mut all = Vec::new();
    for (k, &cases) in split.iter().enumerate() {
        // A target this run does not try keeps its row from the document.
        if cases == 0 {
            let prefix = format!("| {} |", TARGETS[k].0);
            if let Some(row) = text.lines().find(|l| l.starts_with(&prefix)) {
                rows.push(row.to_string());
                kept.push(TARGETS[k].0);
            }
            continue;
        }
        let t0 = Instant::now();
        let t = fuzz(k, seed, cases, deadline());
        let wall = t0.elapsed().as_secs_f64();
        eprintln!("{}: {cases} cases in {wall:.0} s: {t:?}", TARGETS[k].0);
        rows.push(format!(
            "| {} | {}{} | {} | {} | {} | {} | 0 | {:.1} MiB | {:.0} ms | {:.0} s |",
            TARGETS[k].0,
            t.tried,
            if t.stopped {
                format!(" of {cases} planned (partial: stopped at the deadline)")
            } else {
                String::new()
            },
            t.accepted,
            t.clean_error,
            t.violation,
            t.panic,
            t.peak as f64 / (1 << 20) as f64,
            t.max_ms,
            wall
        ));
        all.push((TARGETS[k].0, t));
    }
    let earlier = if kept.is_empty() {
        String::new()
    } else {
        format!(
            " Rows kept from an earlier run (not tried in this one): {}.",
            kept.join(", ")
        )
    };
    let block = format!(
        "{begin}\n\
         | target | tried | accepted | clean error / counted | property violations | panics | hangs (> 10 s) | peak heap in one case | slowest case | wall |\n\
         |---|---|---|---|---|---|---|---|---|---|\n\
         {}\n\n\
         Seed {seed}; `cargo test --release --test input_fuzz fuzz_inputs_many -- --ignored` via \
         scripts/fuzz_inputs.sh, {}. A hang or an abort would have ended the run (in-process \
         driver), so a completed table has none.{earlier}\n{end}",
        rows.join("\n"),
        std::env::var("SYMTRACK_FUZZ_CONDITIONS")
            .unwrap_or_else(|_| "conditions not stated".into()),
    );
    let new = match (text.find(begin), text.find(end)) {
        (Some(a), Some(b)) if a < b => format!("{}{block}{}", &text[..a], &text[b + end.len()..]),
        _ => format!("{text}\n{block}\n"),
    };
    std::fs::write(&doc, new).unwrap();
    for (name, t) in &all {
        assert_clean(name, t);
    }
}
