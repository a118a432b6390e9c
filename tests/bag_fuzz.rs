//! Fuzzing MCAP bytes → [`BagReader`] (opened and read to the end, as `replay` uses it) and
//! → [`recover_with`], on stable Rust.
//!
//! Driver: no fuzzing crate. `rand` (already a dependency) seeds a structure-aware mutator
//! that knows where the base bags' length and size fields are (record lengths, chunk header
//! sizes and CRCs, string lengths, records inside an uncompressed chunk with the chunk CRC
//! recomputed so the hostile value gets past it) and mixes that with plain byte flips,
//! truncations, insertions and deletions. `arbitrary`/`proptest` would add a dependency and
//! generate unstructured bytes that rarely hit an MCAP length field; their shrinking is
//! replaced by reproducibility: case `i` of seed `s` is always the same mutation list
//! (`SYMTRACK_FUZZ_CASE=i` replays one case in process and prints it).
//!
//! Cases run in a worker process (this test binary re-executed), so an abort, a stack
//! overflow or a hang is counted instead of ending the run: the parent restarts the worker
//! after the failing case, and kills it when a case takes longer than 10 s. The worker's
//! global allocator counts heap bytes (peak per case, above the level at its start) and
//! refuses any single allocation over 1 GiB (which aborts the worker and is counted).
//!
//! Each case is checked, not only for crashes (a wrong result is a "violation"): an error is
//! a one-line "not an MCAP file"/"unreadable MCAP file"; messages read come from the
//! original (when everything read was CRC-verified); every chunk the mutations did not touch
//! is read; read + reported lost ≤ original (= when all counts are exact); recover saves
//! exactly what the reader read, into a file that reads clean.

#[path = "bag_common.rs"]
mod bag_common;
#[path = "bag_damage_corpus.rs"]
mod bag_damage_corpus;

use std::alloc::{GlobalAlloc, Layout, System};
use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use bag_damage_corpus::*;
use mcap::records::op;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use symtrack::bag::*;

// ---------------------------------------------------------------------------------------
// Counting allocator.

struct Counting;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
/// Largest single allocation granted (bytes); `usize::MAX` outside the worker.
static CAP: AtomicUsize = AtomicUsize::new(usize::MAX);

fn grew(n: usize) {
    let now = CURRENT.fetch_add(n, Ordering::Relaxed) + n;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if l.size() > CAP.load(Ordering::Relaxed) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        if l.size() > CAP.load(Ordering::Relaxed) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc_zeroed(l) };
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        CURRENT.fetch_sub(l.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        if new > CAP.load(Ordering::Relaxed) {
            return std::ptr::null_mut();
        }
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            if new >= l.size() {
                grew(new - l.size());
            } else {
                CURRENT.fetch_sub(l.size() - new, Ordering::Relaxed);
            }
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

// ---------------------------------------------------------------------------------------
// Bases and mutations.

/// Fuzz bases: the first 40 demo messages with 8 KiB chunks (zstd, lz4, none), without
/// chunks, and the zstd one cut inside its last chunk with the writer's placeholder header.
fn fuzz_bases() -> Vec<RawBag> {
    let demo = std::fs::read(demo_path()).unwrap();
    let z = rewrite(
        &demo,
        Some(mcap::Compression::Zstd),
        Some(8 << 10),
        true,
        40,
    );
    let zstd = RawBag::parse("fz-zstd", z.clone());
    let lz4 = RawBag::parse(
        "fz-lz4",
        rewrite(&demo, Some(mcap::Compression::Lz4), Some(8 << 10), true, 40),
    );
    let none = RawBag::parse("fz-none", rewrite(&demo, None, Some(8 << 10), true, 40));
    let loose = RawBag::parse("fz-unchunked", rewrite(&demo, None, None, false, 40));
    let cut = {
        let c = zstd.chunks.last().unwrap();
        let mut b = z[..c.data_offset + c.compressed_size as usize / 2].to_vec();
        b[c.offset + 1..c.offset + 9].copy_from_slice(&u64::MAX.to_le_bytes());
        let mut raw = zstd.clone();
        raw.name = "fz-unfinished";
        raw.chunks.pop();
        raw.summary_start = 0;
        raw.footer = 0;
        raw.summary_schemas.clear();
        raw.bytes = std::mem::take(&mut b);
        raw.records
            .retain(|r| r.offset + 9 + r.len as usize <= raw.bytes.len());
        raw
    };
    vec![zstd, lz4, none, loose, cut]
}

/// Values a size or length field is set to.
fn interesting(rng: &mut StdRng, file_len: usize) -> u64 {
    const V: [u64; 12] = [
        0,
        1,
        8,
        u32::MAX as u64,
        1 << 32,
        1 << 33,
        1 << 40,
        1 << 62,
        1 << 63,
        u64::MAX - 9,
        u64::MAX - 8,
        u64::MAX,
    ];
    match rng.random_range(0..4) {
        0 => file_len as u64 + rng.random_range(0..64),
        1 => rng.random(),
        _ => V[rng.random_range(0..V.len())],
    }
}

/// Case `i` of `seed`: a base and 1–4 mutations.
fn fuzz_case(bases: &[RawBag], seed: u64, i: u64) -> CaseSpec {
    let mut rng = StdRng::seed_from_u64(seed ^ i.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let b = rng.random_range(0..bases.len());
    let base = &bases[b];
    let len = base.bytes.len();
    let mut muts = Vec::new();
    let mut fix_summary = false;
    let mut fix_chunk = None;
    for _ in 0..rng.random_range(1..=4) {
        use Mutation::*;
        let m = match rng.random_range(0..12) {
            0 | 1 => Xor {
                at: rng.random_range(0..len),
                mask: 1 << rng.random_range(0..8),
            },
            2 => Xor {
                at: rng.random_range(0..len),
                mask: rng.random_range(1..=255),
            },
            3 | 4 => {
                // A record's length field.
                let r = &base.records[rng.random_range(0..base.records.len())];
                SetU64 {
                    at: r.offset + 1,
                    value: interesting(&mut rng, len),
                }
            }
            5 | 6 if !base.chunks.is_empty() => {
                // A chunk header field: start, end, uncompressed size, CRC, compression
                // length, compressed size.
                let c = &base.chunks[rng.random_range(0..base.chunks.len())];
                let h = c.offset + 9;
                match rng.random_range(0..6) {
                    0 => SetU64 {
                        at: h,
                        value: interesting(&mut rng, len),
                    },
                    1 => SetU64 {
                        at: h + 8,
                        value: interesting(&mut rng, len),
                    },
                    2 => SetU64 {
                        at: h + 16,
                        value: interesting(&mut rng, len),
                    },
                    3 => SetU32 {
                        at: h + 24,
                        value: rng.random(),
                    },
                    4 => SetU32 {
                        at: h + 28,
                        value: interesting(&mut rng, len) as u32,
                    },
                    _ => SetU64 {
                        at: c.data_offset - 8,
                        value: interesting(&mut rng, len),
                    },
                }
            }
            7 => {
                // A 32-bit length somewhere inside a record body (strings, maps, arrays).
                let r = &base.records[rng.random_range(0..base.records.len())];
                let span = (r.len as usize).saturating_sub(4).max(1);
                let at = (r.offset + 9 + rng.random_range(0..span)).min(len - 4);
                SetU32 {
                    at,
                    value: interesting(&mut rng, len) as u32,
                }
            }
            8 if base.name == "fz-none" => {
                // A record inside an uncompressed chunk, the chunk CRC recomputed: hostile.
                let ci = rng.random_range(0..base.chunks.len());
                let c = &base.chunks[ci];
                let mut p = c.data_offset;
                let end = c.data_offset + c.compressed_size as usize;
                let skip = rng.random_range(0..8);
                for _ in 0..skip {
                    let l = u64::from_le_bytes(base.bytes[p + 1..p + 9].try_into().unwrap());
                    if p + 9 + l as usize >= end {
                        break;
                    }
                    p += 9 + l as usize;
                }
                fix_chunk = Some(ci);
                if rng.random_bool(0.5) {
                    SetU64 {
                        at: p + 1,
                        value: interesting(&mut rng, len),
                    }
                } else {
                    SetU32 {
                        at: (p + 9 + rng.random_range(0..8)).min(end - 4),
                        value: interesting(&mut rng, len) as u32,
                    }
                }
            }
            9 => Truncate {
                len: rng.random_range(0..len),
            },
            10 if base.summary_start != 0 => {
                fix_summary = true;
                let at =
                    rng.random_range(base.summary_start..base.footer.max(base.summary_start + 1));
                SetU64 {
                    at: at.min(len - 8),
                    value: interesting(&mut rng, len),
                }
            }
            _ => {
                // Insert or delete bytes (shifts everything after).
                let at = rng.random_range(0..len);
                let mut b = base.bytes.clone();
                if rng.random_bool(0.5) {
                    let n = rng.random_range(1..64);
                    let ins: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                    b.splice(at..at, ins);
                } else {
                    let n = rng.random_range(1..256).min(len - at);
                    b.drain(at..at + n);
                }
                // Earlier mutations are dropped (offsets shift): this one is the case.
                muts.clear();
                muts.push(Whole(b));
                fix_chunk = None;
                fix_summary = false;
                break;
            }
        };
        muts.push(m);
    }
    // Truncations last (mutations of a cut-off part would index past the end).
    muts.sort_by_key(|m| matches!(m, Mutation::Truncate { .. }));
    if let Some(ci) = fix_chunk {
        muts.insert(
            muts.len()
                - muts
                    .iter()
                    .filter(|m| matches!(m, Mutation::Truncate { .. }))
                    .count(),
            Mutation::FixChunkCrc(ci),
        );
    }
    if fix_summary && !muts.iter().any(|m| matches!(m, Mutation::Whole(_))) && rng.random_bool(0.5)
    {
        let at = muts.len()
            - muts
                .iter()
                .filter(|m| matches!(m, Mutation::Truncate { .. }))
                .count();
        muts.insert(at, Mutation::FixSummaryCrc);
    }
    CaseSpec {
        name: format!("seed{seed}-case{i}"),
        class: "fuzz",
        base: b,
        muts,
        expect: Expect::Read,
    }
}

/// The mutated bytes (an insertion/deletion is a `Whole` replacement; a `Truncate` past the
/// end keeps everything).
fn case_bytes(spec: &CaseSpec, bases: &[RawBag]) -> Vec<u8> {
    let mut muts = spec.muts.clone();
    let mut keep = usize::MAX;
    muts.retain(|m| match m {
        Mutation::Truncate { len } => {
            keep = keep.min(*len);
            false
        }
        _ => true,
    });
    let mut b = CaseSpec {
        muts,
        ..spec.clone()
    }
    .bytes(bases);
    b.truncate(keep);
    b
}

// ---------------------------------------------------------------------------------------
// One case.

/// How a case ended.
#[derive(Debug, PartialEq, Eq)]
enum Verdict {
    /// Read (maybe with damage reported), all properties hold.
    Read,
    /// A clear error (not MCAP / unreadable), the same from reader and recover.
    CleanError,
    /// A property failed.
    Violation(String),
}

type Id = MsgId;

fn ids(r: BagReader) -> Result<Vec<Id>, BagError> {
    r.map(|m| {
        m.map(|m| {
            (
                m.topic().to_string(),
                m.log_time_ns,
                m.publish_time_ns,
                m.sequence,
                m.data,
            )
        })
    })
    .collect()
}

fn missing(a: &[Id], b: &[Id]) -> usize {
    let mut cb: HashMap<&Id, usize> = HashMap::new();
    for x in b {
        *cb.entry(x).or_default() += 1;
    }
    let mut n = 0;
    for x in a {
        match cb.get_mut(x) {
            Some(k) if *k > 0 => *k -= 1,
            _ => n += 1,
        }
    }
    n
}

/// Record limit used by the fuzz runs (bytes): a claim above it is refused; below it, a
/// hostile claim can make the reader buffer up to this much.
const FUZZ_LIMIT: u64 = 16 << 20;

fn run_case(spec: &CaseSpec, bases: &[RawBag], dir: &Path) -> Verdict {
    use Verdict::*;
    let bytes = case_bytes(spec, bases);
    let path = dir.join("case.mcap");
    let out = dir.join("case.rec.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let _ = std::fs::remove_file(&out);
    let base = &bases[spec.base];
    let all = base.messages();
    let must = if spec.muts.iter().any(|m| matches!(m, Mutation::Whole(_))) {
        Vec::new()
    } else {
        spec.must_read(bases)
    };
    let opts = ReadOptions {
        max_record_bytes: Some(FUZZ_LIMIT),
        ..Default::default()
    };
    let ropts = RecoverOptions {
        sync: false,
        max_record_bytes: FUZZ_LIMIT,
        ..Default::default()
    };
    let clear = |e: &BagError| {
        matches!(e, BagError::NotMcap { .. } | BagError::Unreadable { .. })
            && !e.to_string().contains('\n')
    };
    let r = match BagReader::open_with([&path], &opts) {
        Ok(r) => r,
        Err(e) => {
            if !clear(&e) {
                return Violation(format!("open: unclear error: {e}"));
            }
            if !must.is_empty() {
                return Violation(format!(
                    "open failed with {} intact messages: {e}",
                    must.len()
                ));
            }
            return match recover_with(&path, &out, &ropts) {
                Err(e2) if clear(&e2) => CleanError,
                other => Violation(format!("reader: {e}; recover: {other:?}")),
            };
        }
    };
    let damage: Vec<FileDamage> = r.damage().to_vec();
    let unverified = r.unverified().1;
    // As replay uses it: the messages of the types it reads are decoded too (a payload is
    // altered only in unverified or hostile cases; decoding must not panic either).
    let r: Vec<Result<BagMessage, BagError>> = r.collect();
    for m in r.iter().flatten() {
        let _ = m.decode::<symtrack::msgs::AccelerationBlock>();
        let _ = m.decode::<symtrack::msgs::TrainPassage>();
        let _ = m.decode::<symtrack::msgs::TrackState>();
    }
    let read = match r
        .into_iter()
        .map(|m| {
            m.map(|m| {
                (
                    m.topic().to_string(),
                    m.log_time_ns,
                    m.publish_time_ns,
                    m.sequence,
                    m.data,
                )
            })
        })
        .collect::<Result<Vec<Id>, BagError>>()
    {
        Ok(v) => v,
        Err(e) => return Violation(format!("read error: {e}")),
    };
    let lost: MessagesLost = damage.iter().map(|d| d.messages_lost()).sum();
    // A chunk or summary whose CRC the mutation recomputed is hostile but consistent: its
    // altered messages (or channel topics) are indistinguishable from real ones. Messages on a channel defined only in a
    // damaged place are unverified (their topic may be the altered bytes).
    let hostile = spec
        .muts
        .iter()
        .any(|m| matches!(m, Mutation::FixChunkCrc(_) | Mutation::FixSummaryCrc));
    let trusted = unverified == 0 && !hostile;
    // Lost counts come from message index records (not CRC-protected): exact accounting is
    // checked only when no mutation touched one (nor shifted the file).
    let index_intact = !spec.muts.iter().any(|m| matches!(m, Mutation::Whole(_)))
        && spec.touched(bases).iter().all(|(a, b)| {
            !base.records.iter().any(|r| {
                r.opcode == op::MESSAGE_INDEX && r.offset < *b && *a < r.offset + 9 + r.len as usize
            })
        });
    if trusted {
        let foreign = missing(&read, &all);
        if foreign > 0 {
            return Violation(format!(
                "{foreign} messages read that are not in the original"
            ));
        }
    }
    if trusted && index_intact {
        let accounted = read.len() as u64 + lost.at_least;
        if accounted > all.len() as u64 || (lost.exact && accounted != all.len() as u64) {
            return Violation(format!(
                "{} read + {lost} vs {} in the original",
                read.len(),
                all.len()
            ));
        }
    }
    // Messages of intact chunks may be lost only when no definition of their channel
    // survives anywhere, and then they are reported as such. Without trust in the topics,
    // messages are compared without them.
    let untopic = |v: &[Id]| -> Vec<Id> {
        v.iter()
            .map(|(_, a, b, c, d)| (String::new(), *a, *b, *c, d.clone()))
            .collect()
    };
    let m = if trusted {
        missing(&must, &read)
    } else {
        missing(&untopic(&must), &untopic(&read))
    } as u64;
    let orphaned: u64 = damage
        .iter()
        .flat_map(|d| &d.parts)
        .filter(|p| p.what.contains("channel record is missing"))
        .map(|p| p.lost.at_least)
        .sum();
    if m > orphaned {
        return Violation(format!(
            "{m} messages of intact chunks not read, {orphaned} reported without channel"
        ));
    }
    if read.len() < all.len() && !lost.any() && trusted {
        return Violation(format!(
            "{} of {} read, no loss reported",
            read.len(),
            all.len()
        ));
    }
    let rep = match recover_with(&path, &out, &ropts) {
        Ok(r) => r,
        Err(e) => return Violation(format!("recover failed where the reader did not: {e}")),
    };
    if rep.messages != read.len() as u64 {
        return Violation(format!(
            "recover saved {}, reader read {}",
            rep.messages,
            read.len()
        ));
    }
    let again = BagReader::open_with(
        [&out],
        &ReadOptions {
            strict: true,
            ..opts.clone()
        },
    )
    .map_err(|e| e.to_string())
    .and_then(|r| ids(r).map_err(|e| e.to_string()));
    match again {
        Ok(v) if v.len() == read.len() && missing(&v, &read) == 0 => Read,
        Ok(v) => Violation(format!(
            "recovered file holds {} messages, {} were read",
            v.len(),
            read.len()
        )),
        Err(e) => Violation(format!("recovered file not clean: {e}")),
    }
}

// ---------------------------------------------------------------------------------------
// Worker process and driver.

const WORKER_ENV: &str = "SYMTRACK_FUZZ_WORKER";

/// Worker process (not a test of its own): runs cases `start..end` of `seed` given in
/// `SYMTRACK_FUZZ_WORKER=seed:start:end:dir`, one line per case on stdout. Returns at once
/// without that variable.
#[test]
#[ignore = "worker process of the fuzz drivers"]
fn fuzz_worker() {
    let Some(arg) = std::env::var_os(WORKER_ENV) else {
        return;
    };
    let arg = arg.to_string_lossy().into_owned();
    let v: Vec<&str> = arg.splitn(4, ':').collect();
    let (seed, start, end): (u64, u64, u64) = (
        v[0].parse().unwrap(),
        v[1].parse().unwrap(),
        v[2].parse().unwrap(),
    );
    let dir = PathBuf::from(v[3]);
    std::fs::create_dir_all(&dir).unwrap();
    let bases = fuzz_bases();
    std::panic::set_hook(Box::new(|_| {})); // panics are reported by the result line
    CAP.store(1 << 30, Ordering::Relaxed);
    for i in start..end {
        let spec = fuzz_case(&bases, seed, i);
        println!("START {i}");
        let base_level = CURRENT.load(Ordering::Relaxed);
        PEAK.store(base_level, Ordering::Relaxed);
        let t = Instant::now();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_case(&spec, &bases, &dir)
        }));
        let peak = PEAK.load(Ordering::Relaxed).saturating_sub(base_level);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let what = match r {
            Ok(Verdict::Read) => "read".to_string(),
            Ok(Verdict::CleanError) => "error".to_string(),
            Ok(Verdict::Violation(m)) => format!("violation {}", m.replace('\n', " ")),
            Err(p) => format!(
                "panic {}",
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
                    .replace('\n', " ")
            ),
        };
        println!("DONE {i} peak={peak} ms={ms:.2} {what}");
    }
}

/// Totals of a run.
#[derive(Default, Debug)]
struct Totals {
    tried: u64,
    read: u64,
    clean_error: u64,
    violation: u64,
    panic: u64,
    crash: u64,
    hang: u64,
    peak: usize,
    peak_case: u64,
    max_ms: f64,
    examples: BTreeMap<String, Vec<u64>>,
}

impl Totals {
    fn note(&mut self, kind: &str, i: u64) {
        let e = self.examples.entry(kind.to_string()).or_default();
        if e.len() < 5 {
            e.push(i);
        }
    }
}

/// Runs cases `start..end` of `seed` in worker processes (restarted after a crash or hang).
fn drive(seed: u64, start: u64, end: u64, dir: &Path, t: &mut Totals) {
    let mut next = start;
    while next < end {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "fuzz_worker",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(WORKER_ENV, format!("{seed}:{next}:{end}:{}", dir.display()))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel::<String>();
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut current: Option<u64> = None;
        loop {
            match rx.recv_timeout(Duration::from_secs(10)) {
                Ok(line) => {
                    if let Some(i) = line.strip_prefix("START ") {
                        current = i.trim().parse().ok();
                    } else if let Some(rest) = line.strip_prefix("DONE ") {
                        let mut it = rest.splitn(4, ' ');
                        let i: u64 = it.next().unwrap().parse().unwrap();
                        let peak: usize = it.next().unwrap()[5..].parse().unwrap();
                        let ms: f64 = it.next().unwrap()[3..].parse().unwrap();
                        let what = it.next().unwrap_or("");
                        t.tried += 1;
                        if peak > t.peak {
                            t.peak = peak;
                            t.peak_case = i;
                        }
                        t.max_ms = t.max_ms.max(ms);
                        match what.split(' ').next().unwrap() {
                            "read" => t.read += 1,
                            "error" => t.clean_error += 1,
                            "violation" => {
                                t.violation += 1;
                                t.note(what, i);
                            }
                            _ => {
                                t.panic += 1;
                                t.note(what, i);
                            }
                        }
                        current = None;
                        next = i + 1;
                        if (i + 1 - start) % 100_000 == 0 {
                            eprintln!(
                                "fuzz: cases {start}..{} of this worker done, {} failures so far",
                                i + 1,
                                t.violation + t.panic + t.crash + t.hang
                            );
                        }
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    // A case running for 10 s: a hang.
                    let _ = child.kill();
                    let i = current.unwrap_or(next);
                    t.tried += 1;
                    t.hang += 1;
                    t.note("hang", i);
                    next = i + 1;
                    break;
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    // The worker ended: done, or died inside a case (abort, crash).
                    if let Some(i) = current {
                        t.tried += 1;
                        t.crash += 1;
                        t.note("abort/crash", i);
                        next = i + 1;
                    } else if next < end {
                        // Died between cases: count the next one as the culprit.
                        t.tried += 1;
                        t.crash += 1;
                        t.note("abort/crash", next);
                        next += 1;
                    }
                    break;
                }
            }
        }
        let _ = child.wait();
        let _ = reader.join();
    }
}

/// Runs `cases` cases of `seed` on `jobs` workers in parallel.
fn fuzz(seed: u64, cases: u64, jobs: u64) -> (Totals, Duration) {
    let dir = bag_common::fresh_dir("bag-fuzz");
    let t0 = Instant::now();
    let per = cases.div_ceil(jobs.max(1));
    let totals: Vec<Totals> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..jobs)
            .map(|j| {
                let dir = dir.join(format!("w{j}"));
                s.spawn(move || {
                    let mut t = Totals::default();
                    let (a, b) = (j * per, ((j + 1) * per).min(cases));
                    if a < b {
                        drive(seed, a, b, &dir, &mut t);
                    }
                    t
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut t = Totals::default();
    for x in totals {
        t.tried += x.tried;
        t.read += x.read;
        t.clean_error += x.clean_error;
        t.violation += x.violation;
        t.panic += x.panic;
        t.crash += x.crash;
        t.hang += x.hang;
        if x.peak > t.peak {
            t.peak = x.peak;
            t.peak_case = x.peak_case;
        }
        t.max_ms = t.max_ms.max(x.max_ms);
        for (k, v) in x.examples {
            t.examples.entry(k).or_default().extend(v);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    (t, t0.elapsed())
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn assert_clean(t: &Totals, cases: u64) {
    assert_eq!(t.tried, cases, "{t:?}");
    assert_eq!(
        (t.violation, t.panic, t.crash, t.hang),
        (0, 0, 0, 0),
        "failures (reproduce one with SYMTRACK_FUZZ_CASE=<i> SYMTRACK_FUZZ_SEED=<seed>): {:#?}",
        t.examples
    );
    // 16 MiB record limit, 1 GiB allocation cap: a case may buffer up to about the limit
    // twice (the record and its copy), plus the bases and output buffers.
    assert!(
        t.peak < 64 << 20,
        "peak heap {} bytes in case {}",
        t.peak,
        t.peak_case
    );
}

/// CI run: `SYMTRACK_FUZZ_CASES` cases (default 3000) of seed `SYMTRACK_FUZZ_SEED` (default
/// 1) on 2 workers: no panic, abort, hang or property violation; peak heap per case under
/// 64 MiB. Bounded at about a minute on 2 shared cores.
#[test]
fn fuzz_bags_bounded() {
    let (seed, cases) = (
        env_u64("SYMTRACK_FUZZ_SEED", 1),
        env_u64("SYMTRACK_FUZZ_CASES", 3000),
    );
    let (t, wall) = fuzz(seed, cases, 2);
    eprintln!(
        "fuzz seed {seed}: {cases} cases in {:.1} s: {t:?}",
        wall.as_secs_f64()
    );
    assert_clean(&t, cases);
}

/// One case in process, printed (`SYMTRACK_FUZZ_CASE=i`, `SYMTRACK_FUZZ_SEED=s`).
#[test]
#[ignore = "reproduces one fuzz case: SYMTRACK_FUZZ_CASE=<i>"]
fn fuzz_one_case() {
    let i = env_u64("SYMTRACK_FUZZ_CASE", 0);
    let seed = env_u64("SYMTRACK_FUZZ_SEED", 1);
    let bases = fuzz_bases();
    let spec = fuzz_case(&bases, seed, i);
    let shown: Vec<String> = spec
        .muts
        .iter()
        .map(|m| match m {
            Mutation::Whole(b) => format!("Whole({} bytes)", b.len()),
            m => format!("{m:?}"),
        })
        .collect();
    eprintln!(
        "case {i} of seed {seed}: base {} {shown:?}",
        bases[spec.base].name
    );
    let dir = bag_common::fresh_dir("bag-fuzz-one");
    let v = run_case(&spec, &bases, &dir);
    eprintln!("{v:?}");
    let bytes = case_bytes(&spec, &bases);
    std::fs::write(dir.join("case.mcap"), bytes).unwrap();
    eprintln!("file: {}", dir.join("case.mcap").display());
    assert!(!matches!(v, Verdict::Violation(_)));
}

/// The long run behind docs/robustness.md ("MCAP bags"): `SYMTRACK_FUZZ_CASES` cases
/// (default 10^6) on `SYMTRACK_FUZZ_JOBS` workers (default 2); writes the counts into
/// docs/robustness.md between the `fuzz-bags` markers. Run through scripts/fuzz_bags.sh.
#[test]
#[ignore = "long fuzz run: scripts/fuzz_bags.sh"]
fn fuzz_bags_many() {
    let seed = env_u64("SYMTRACK_FUZZ_SEED", 1);
    let cases = env_u64("SYMTRACK_FUZZ_CASES", 1_000_000);
    let jobs = env_u64("SYMTRACK_FUZZ_JOBS", 2);
    let (t, wall) = fuzz(seed, cases, jobs);
    eprintln!(
        "fuzz seed {seed}: {cases} cases in {:.1} s: {t:?}",
        wall.as_secs_f64()
    );
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/robustness.md");
    let text = std::fs::read_to_string(&doc).unwrap_or_default();
    let (begin, end) = ("<!-- fuzz-bags:begin -->", "<!-- fuzz-bags:end -->");
    let examples: Vec<String> = t
        .examples
        .iter()
        .map(|(k, v)| format!("  - {k}: cases {v:?}"))
        .collect();
    let block = format!(
        "{begin}\n\
         | | |\n|---|---|\n\
         | cases tried | {} |\n\
         | read (damage, if any, reported) | {} |\n\
         | clean error (not MCAP / unreadable) | {} |\n\
         | property violations | {} |\n\
         | panics | {} |\n\
         | aborts / crashes | {} |\n\
         | hangs (> 10 s) | {} |\n\
         | peak heap in one case | {:.1} MiB (case {}) |\n\
         | slowest case | {:.0} ms |\n\n\
         Seed {seed}, {jobs} workers, {:.0} s wall ({:.2} ms per case per worker); `cargo test \
         --release --test bag_fuzz fuzz_bags_many -- --ignored` via scripts/fuzz_bags.sh, {}.\n{}{end}",
        t.tried,
        t.read,
        t.clean_error,
        t.violation,
        t.panic,
        t.crash,
        t.hang,
        t.peak as f64 / (1 << 20) as f64,
        t.peak_case,
        t.max_ms,
        wall.as_secs_f64(),
        wall.as_secs_f64() * 1e3 * jobs as f64 / cases.max(1) as f64,
        std::env::var("SYMTRACK_FUZZ_CONDITIONS")
            .unwrap_or_else(|_| "conditions not stated".into()),
        if examples.is_empty() {
            String::new()
        } else {
            format!(
                "\nFailing cases (reproduce with SYMTRACK_FUZZ_CASE):\n{}\n",
                examples.join("\n")
            )
        }
    );
    let new = match (text.find(begin), text.find(end)) {
        (Some(a), Some(b)) if a < b => format!("{}{block}{}", &text[..a], &text[b + end.len()..]),
        _ => format!("{text}\n{block}\n"),
    };
    std::fs::write(&doc, new).unwrap();
    assert_clean(&t, cases);
}

#[test]
fn fuzz_cases_are_reproducible_and_varied() {
    let bases = fuzz_bases();
    let a: Vec<String> = (0..200)
        .map(|i| format!("{:?}", fuzz_case(&bases, 5, i).muts))
        .collect();
    let b: Vec<String> = (0..200)
        .map(|i| format!("{:?}", fuzz_case(&bases, 5, i).muts))
        .collect();
    assert_eq!(a, b);
    let kinds: std::collections::BTreeSet<String> = (0..500)
        .flat_map(|i| fuzz_case(&bases, 5, i).muts)
        .map(|m| {
            format!("{m:?}")
                .split([' ', '(', '{'])
                .next()
                .unwrap()
                .to_string()
        })
        .collect();
    assert!(kinds.len() >= 7, "{kinds:?}");
    for base in &bases[..4] {
        assert!(
            base.bytes.len() < 200_000,
            "{}: {} bytes",
            base.name,
            base.bytes.len()
        );
    }
    assert!(op::CHUNK == 6);
}
