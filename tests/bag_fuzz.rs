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
use std::hash::{BuildHasherDefault, Hasher};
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

/// A small recording written by the crate's own [`Recorder`] (the writer behind the node and
/// `simulate`): a track state, a passage and 12 acceleration blocks of 16 samples on two
/// sensors, in chunks of about `chunk_bytes` (uncompressed) — 2 to 4 KiB, 3 to 5 chunks. Small
/// bases make a case cheap (every case opens, reads, recovers and re-reads its file) while
/// keeping every record kind of a real bag (schemas, channels with QoS metadata, chunks,
/// message indexes, summary).
fn small_recording(dir: &Path, compression: BagCompression, chunk_bytes: u64) -> Vec<u8> {
    use symtrack::monitor::topics;
    use symtrack::msgs::qos::QosProfile;
    use symtrack::msgs::{AccelerationBlock, Header, RosMessage, Time, TrackState, TrainPassage};
    let mut cfg = RecorderConfig::new(dir, format!("base-{}", compression.mcap_name()));
    cfg.compression = compression;
    cfg.chunk_size_bytes = chunk_bytes;
    cfg.flush_interval = None;
    cfg.fsync_on_close = false;
    let mut rec = Recorder::new(cfg).unwrap();
    rec.add_topic(
        topics::ACCELERATION,
        AccelerationBlock::type_info(),
        &[QosProfile::sensor_data()],
    )
    .unwrap();
    let t0: u64 = 1_780_000_000_000_000_000;
    let header = |t: u64| Header {
        stamp: Time::from_nanos(t as i64),
        frame_id: "rail".into(),
    };
    let state = TrackState {
        header: header(t0),
        generator_installed: true,
        irregularity_class: "aar5".into(),
        pad_temperature_c: 12.5,
        ..Default::default()
    };
    rec.write_msg(topics::TRACK_STATE, t0, t0, &state).unwrap();
    let passage = TrainPassage {
        header: header(t0 + 1_000),
        passage_id: "p1".into(),
        speed_mps: 22.0,
        passage_start: Time::from_nanos(t0 as i64),
        passage_end: Time::from_nanos(t0 as i64 + 60_000_000),
        ..Default::default()
    };
    rec.write_msg(topics::PASSAGE, t0 + 1_000, t0 + 1_000, &passage)
        .unwrap();
    for k in 0..12u64 {
        let t = t0 + 2_000 + k * 6_250_000;
        let b = AccelerationBlock {
            header: header(t),
            sensor_id: ["a", "b"][(k % 2) as usize].into(),
            axis: 2,
            sample_rate_hz: 2560.0,
            sequence: k / 2,
            full_scale_mps2: 0.0,
            samples_mps2: (0..32)
                .map(|j| ((k * 32 + j) as f32 * 0.37).sin())
                .collect(),
        };
        rec.write_msg(topics::ACCELERATION, t, t, &b).unwrap();
    }
    let summary = rec.finish().unwrap();
    let path = &summary.files[0].path;
    let bytes = std::fs::read(path).unwrap();
    std::fs::remove_file(path).unwrap();
    bytes
}

/// `src` (read by the mcap crate) written again without summary records: a finished file
/// whose footer points to no summary (readers must rebuild everything from the data section).
fn without_summary(src: &[u8]) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(1024))
        .emit_summary_records(false)
        .emit_summary_offsets(false)
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    for m in mcap::MessageStream::new(src).unwrap() {
        w.write(&m.unwrap()).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// Fuzz bases (all a few KB but one): small recordings of the crate's [`Recorder`] with
/// zstd, lz4 and no compression (3–5 chunks each), the zstd one without chunks, without
/// summary, and cut inside its last chunk with the writer's placeholder header (a crash),
/// plus the first 40 demo messages in 8 KiB zstd chunks (full-size 256-sample blocks).
fn fuzz_bases() -> Vec<RawBag> {
    let dir = scratch_dir("bag-fuzz-bases");
    let z = small_recording(&dir, BagCompression::Zstd, 512);
    let zstd = RawBag::parse("fz-zstd", z.clone());
    let lz4 = RawBag::parse("fz-lz4", small_recording(&dir, BagCompression::Lz4, 768));
    let none = RawBag::parse("fz-none", small_recording(&dir, BagCompression::None, 1024));
    let loose = RawBag::parse("fz-unchunked", rewrite(&z, None, None, false, usize::MAX));
    let nosummary = RawBag::parse("fz-nosummary", without_summary(&z));
    let _ = std::fs::remove_dir_all(&dir);
    let demo = std::fs::read(demo_path()).unwrap();
    let big = RawBag::parse(
        "fz-demo-zstd",
        rewrite(
            &demo,
            Some(mcap::Compression::Zstd),
            Some(8 << 10),
            true,
            40,
        ),
    );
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
    vec![zstd, lz4, none, loose, nosummary, cut, big]
}

/// A fresh scratch directory for case files: in /dev/shm (tmpfs) when there is one — the
/// run writes and reads two small files per case, 10^6 times — else under cargo's temp dir.
fn scratch_dir(name: &str) -> PathBuf {
    let shm = Path::new("/dev/shm");
    if shm.is_dir() {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos();
        let d = shm.join(format!("symtrack-{name}-{}-{nanos}", std::process::id()));
        if std::fs::create_dir_all(&d).is_ok() {
            return d;
        }
    }
    bag_common::fresh_dir(name)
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

/// A multiply-rotate hasher (FxHash's step) for the message multisets of [`missing`]: std's
/// SipHash over every payload was a tenth of a case's time. Collisions cost only speed
/// (equality still decides).
#[derive(Default)]
struct FastHash(u64);

impl Hasher for FastHash {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        let mut it = bytes.chunks_exact(8);
        for w in &mut it {
            self.write_u64(u64::from_le_bytes(w.try_into().unwrap()));
        }
        for &b in it.remainder() {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

/// How many of `a` are not in `b` (multisets).
fn missing(a: &[Id], b: &[Id]) -> usize {
    let mut cb: HashMap<&Id, usize, BuildHasherDefault<FastHash>> = HashMap::default();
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

/// Output compression of `recover` in case `i`: the three kinds in turn (the output is
/// re-read strictly, so each of the writer's paths is checked too).
fn out_compression(i: u64) -> BagCompression {
    [
        BagCompression::Zstd,
        BagCompression::Lz4,
        BagCompression::None,
    ][(i % 3) as usize]
}

/// Runs one case: `all[b]` is every message of base `b` (computed once per run).
fn run_case(
    spec: &CaseSpec,
    bases: &[RawBag],
    all: &[Vec<Id>],
    dir: &Path,
    compression: BagCompression,
) -> Verdict {
    use Verdict::*;
    let bytes = case_bytes(spec, bases);
    let path = dir.join("case.mcap");
    let out = dir.join("case.rec.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let _ = std::fs::remove_file(&out);
    let base = &bases[spec.base];
    let all = &all[spec.base];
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
        compression,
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
        let foreign = missing(&read, all);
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
    let all: Vec<Vec<Id>> = bases.iter().map(|b| b.messages()).collect();
    std::panic::set_hook(Box::new(|_| {})); // panics are reported by the result line
    CAP.store(1 << 30, Ordering::Relaxed);
    for i in start..end {
        let spec = fuzz_case(&bases, seed, i);
        println!("START {i}");
        let base_level = CURRENT.load(Ordering::Relaxed);
        PEAK.store(base_level, Ordering::Relaxed);
        let t = Instant::now();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_case(&spec, &bases, &all, &dir, out_compression(i))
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
    /// Stopped at the deadline before all cases ran.
    stopped: bool,
}

impl Totals {
    fn note(&mut self, kind: &str, i: u64) {
        let e = self.examples.entry(kind.to_string()).or_default();
        if e.len() < 5 {
            e.push(i);
        }
    }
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

/// Runs cases `start..end` of `seed` in worker processes (restarted after a crash or hang),
/// until `stop_at` if given.
fn drive(
    seed: u64,
    start: u64,
    end: u64,
    dir: &Path,
    t: &mut Totals,
    stop_at: Option<std::time::SystemTime>,
) {
    let mut next = start;
    while next < end {
        if stop_at.is_some_and(|d| std::time::SystemTime::now() >= d) {
            t.stopped = true;
            return;
        }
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
                        if next < end && stop_at.is_some_and(|d| std::time::SystemTime::now() >= d)
                        {
                            // The worker may be inside case `next`: it is not counted.
                            let _ = child.kill();
                            t.stopped = true;
                            break;
                        }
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
        if t.stopped {
            return;
        }
    }
}

/// Runs `cases` cases of `seed` on `jobs` workers in parallel (until `stop_at` if given).
fn fuzz(
    seed: u64,
    cases: u64,
    jobs: u64,
    stop_at: Option<std::time::SystemTime>,
) -> (Totals, Duration) {
    let dir = scratch_dir("bag-fuzz");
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
                        drive(seed, a, b, &dir, &mut t, stop_at);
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
        t.stopped |= x.stopped;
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
    if t.stopped {
        assert!(t.tried <= cases, "{t:?}");
    } else {
        assert_eq!(t.tried, cases, "{t:?}");
    }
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

/// CI run: `SYMTRACK_FUZZ_CASES` cases (default 6000) of seed `SYMTRACK_FUZZ_SEED` (default
/// 1) on 2 workers: no panic, abort, hang or property violation; peak heap per case under
/// 64 MiB. About 5 s on 2 shared cores (load 4).
#[test]
fn fuzz_bags_bounded() {
    let (seed, cases) = (
        env_u64("SYMTRACK_FUZZ_SEED", 1),
        env_u64("SYMTRACK_FUZZ_CASES", 6000),
    );
    let (t, wall) = fuzz(seed, cases, 2, None);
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
    let all: Vec<Vec<Id>> = bases.iter().map(|b| b.messages()).collect();
    let v = run_case(&spec, &bases, &all, &dir, out_compression(i));
    eprintln!("{v:?}");
    let bytes = case_bytes(&spec, &bases);
    std::fs::write(dir.join("case.mcap"), bytes).unwrap();
    let base = &bases[spec.base];
    eprintln!(
        "base records: {:?}",
        base.records
            .iter()
            .map(|r| (r.offset, r.opcode, r.len))
            .collect::<Vec<_>>()
    );
    eprintln!(
        "base chunks (offset, data offset, messages): {:?}",
        base.chunks
            .iter()
            .map(|c| (c.offset, c.data_offset, c.messages.len()))
            .collect::<Vec<_>>()
    );
    match BagReader::open_with(
        [dir.join("case.mcap")],
        &ReadOptions {
            max_record_bytes: Some(FUZZ_LIMIT),
            ..Default::default()
        },
    ) {
        Ok(r) => {
            eprintln!("unverified {:?}", r.unverified());
            for d in r.damage() {
                for p in &d.parts {
                    eprintln!("damage: {p:?}");
                }
            }
            eprintln!("read {}", r.count());
        }
        Err(e) => eprintln!("open: {e}"),
    }
    eprintln!("file: {}", dir.join("case.mcap").display());
    assert!(!matches!(v, Verdict::Violation(_)));
}

/// The long run behind docs/robustness.md ("MCAP bags"): `SYMTRACK_FUZZ_CASES` cases
/// (default 10^6) on `SYMTRACK_FUZZ_JOBS` workers (default 2), stopping early at
/// `SYMTRACK_FUZZ_DEADLINE_UNIX` if set (the table then says how many of the planned cases
/// ran); writes the counts into docs/robustness.md between the `fuzz-bags` markers. Run
/// through scripts/fuzz_bags.sh.
#[test]
#[ignore = "long fuzz run: scripts/fuzz_bags.sh"]
fn fuzz_bags_many() {
    let seed = env_u64("SYMTRACK_FUZZ_SEED", 1);
    let cases = env_u64("SYMTRACK_FUZZ_CASES", 1_000_000);
    let jobs = env_u64("SYMTRACK_FUZZ_JOBS", 2);
    let (t, wall) = fuzz(seed, cases, jobs, deadline());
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
         | cases tried | {}{} |\n\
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
        if t.stopped {
            format!(" of {cases} planned (partial run: stopped at the deadline)")
        } else {
            String::new()
        },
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
        wall.as_secs_f64() * 1e3 * jobs as f64 / t.tried.max(1) as f64,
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
    for base in &bases {
        eprintln!(
            "{}: {} bytes, {} chunks ({:?} messages), {} messages, summary {}",
            base.name,
            base.bytes.len(),
            base.chunks.len(),
            base.chunks
                .iter()
                .map(|c| c.messages.len())
                .collect::<Vec<_>>(),
            base.messages().len(),
            base.summary_start != 0
        );
    }
    // The small bases: a few KB, several chunks (chunked ones), every message kind.
    for base in &bases[..6] {
        assert!(
            base.bytes.len() < 16_000,
            "{}: {} bytes",
            base.name,
            base.bytes.len()
        );
    }
    for base in &bases[..3] {
        assert!(
            base.chunks.len() >= 3,
            "{}: {} chunks",
            base.name,
            base.chunks.len()
        );
    }
    assert!(bases[3].chunks.is_empty() && bases[3].loose.len() == 14);
    assert!(bases[4].summary_start == 0 && bases[4].footer != 0);
    assert!(op::CHUNK == 6);
}

/// Cases the long runs found, with their mutations written out (so they stay the same case
/// when the bases or the mutator change); each must now pass every check of a fuzz case.
/// Evidence: regression (the expected outcome is the property, not a recorded output).
#[test]
fn fuzz_found_regressions() {
    let bases = fuzz_bases();
    let all: Vec<Vec<Id>> = bases.iter().map(|b| b.messages()).collect();
    let base = |name: &str| bases.iter().position(|b| b.name == name).unwrap();
    let unfinished = base("fz-unfinished");
    let cases: Vec<(&str, usize, Vec<Mutation>)> = vec![(
        // Seed 1 case 101227 (first small-base run): one start-magic byte and the header
        // length (past the end) damaged in a crash-cut file: refused as "not an MCAP
        // file" although its chunks were intact.
        "magic and header length damaged",
        unfinished,
        vec![
            Mutation::Xor { at: 0, mask: 0xc3 },
            Mutation::SetU64 {
                at: 9,
                value: bases[unfinished].bytes.len() as u64 + 1,
            },
        ],
    )];
    let nosummary = base("fz-nosummary");
    let none = base("fz-none");
    let demo = base("fz-demo-zstd");
    let ns = &bases[nosummary];
    // The chunk defining the acceleration channel in the base without summary (the mcap
    // crate's writer puts a channel in the chunk of its first message).
    let accel_chunk = ns
        .chunks
        .iter()
        .position(|c| c.messages.len() == 1 && c.offset > ns.chunks[1].offset)
        .unwrap();
    let mut cases = cases;
    cases.extend([
        (
            // Seed 1 case 37191: a chunk's opcode byte damaged into a private opcode (0xe7,
            // a valid record the walk skips) and another chunk corrupted: its message
            // count went unreported while the loss was claimed exact (13 of 14).
            "chunk opcode damaged into a private one, without summary",
            nosummary,
            vec![
                Mutation::Xor {
                    at: ns.chunks[accel_chunk].offset,
                    mask: 0xe1,
                },
                Mutation::Xor {
                    at: ns.chunks[1].data_offset + ns.chunks[1].compressed_size as usize / 2,
                    mask: 0x14,
                },
            ],
        ),
        (
            // Seed 1 case 16824 (reduced): the same, 6 -> 0x8c, with an intact summary.
            "chunk opcode damaged into a private one, with summary",
            none,
            vec![Mutation::Xor {
                at: bases[none].chunks[3].offset,
                mask: 0x8a,
            }],
        ),
        (
            // Seed 1 case 20174: a message index opcode damaged into data end (7 -> 0x0f)
            // in a file cut inside its summary: the walk stopped there and the 12
            // messages of the 3 intact chunks after it were lost unreported.
            "message index opcode damaged into data end, no footer",
            demo,
            vec![
                Mutation::Xor {
                    at: bases[demo]
                        .records
                        .iter()
                        .find(|r| {
                            r.opcode == op::MESSAGE_INDEX && r.offset > bases[demo].chunks[6].offset
                        })
                        .unwrap()
                        .offset,
                    mask: 0x08,
                },
                Mutation::Truncate {
                    len: bases[demo].summary_start + 2000,
                },
            ],
        ),
    ]);
    let zstd = base("fz-zstd");
    let z = &bases[zstd];
    let n = &bases[none];
    cases.extend([
        (
            // Seed 1 case 501593 (after the fixes above): a message index opcode damaged
            // into data end, followed by another message index, with the summary unusable
            // (CRC): the walk stopped there, the 10 messages after it lost unreported.
            "message index opcode damaged into data end, summary unusable",
            zstd,
            vec![
                Mutation::Xor {
                    at: z
                        .records
                        .iter()
                        .find(|r| r.opcode == op::MESSAGE_INDEX && r.offset > z.chunks[2].offset)
                        .unwrap()
                        .offset,
                    mask: 0x08,
                },
                Mutation::Xor {
                    at: z.summary_start + 10,
                    mask: 0x01,
                },
            ],
        ),
        (
            // Seed 1 case 529185 (after the fixes above): an uncompressed chunk's record
            // length and compressed size damaged, the chunk read with the summary's sizes,
            // while the walk went on through its records; its message indexes then counted
            // as "without their chunk": 5 lost reported for messages that were read.
            "uncompressed chunk sizes damaged, records walked, indexes not orphans",
            none,
            vec![
                Mutation::SetU64 {
                    at: n.chunks[3].offset + 1,
                    value: 17_252_937_264_191_522_000,
                },
                Mutation::SetU32 {
                    at: n.chunks[1].offset + 9 + 24,
                    value: 1_411_505_235,
                },
                Mutation::SetU64 {
                    at: n.chunks[3].data_offset - 8,
                    value: 0,
                },
            ],
        ),
    ]);
    // Found by the 10^6-case campaign of seed 1 (partial, 678 502 cases, reader of commit
    // 13d7985), still failing at commit 9bf6fb0 (`fuzz_one_case` with these case numbers:
    // over- or under-reported lost counts, messages skipped unreported, an intact chunk's
    // message not read). Each is the campaign's case with its mutations written out,
    // grouped by the defect it showed.
    let lz4 = base("fz-lz4");
    let l = &bases[lz4];
    let nth = |b: &RawBag, opcode: u8, k: usize| {
        b.records
            .iter()
            .filter(|r| r.opcode == opcode)
            .nth(k)
            .unwrap()
            .offset
    };
    // The message index record right after chunk `i` of `b`.
    let index_after = |b: &RawBag, i: usize| {
        b.records
            .iter()
            .find(|r| r.opcode == op::MESSAGE_INDEX && r.offset >= b.chunks[i].end())
            .unwrap()
            .offset
    };
    let deleted = {
        // Case 309699: 236 bytes deleted from the end of chunk 2 of the uncompressed base
        // on: the bytes there now read as a footer record of 0 bytes.
        let mut b = n.bytes.clone();
        let at = n.chunks[2].end();
        b.drain(at..at + 236);
        b
    };
    let unknown_count: &[&str] = &[
        "message index entry count damaged (702531)",
        "deletion leaves a 0-byte footer (309699)",
    ];
    cases.extend([
        // Defect: a chunk whose opcode byte is damaged was not read (a consistent chunk
        // record is now recognised whatever its opcode byte; its CRC decides).
        (
            "chunk opcode damaged into a footer's (591892)",
            nosummary,
            vec![Mutation::Xor {
                at: ns.chunks[3].offset,
                mask: 0x04,
            }],
        ),
        (
            "chunk opcode damaged into a footer's, summary unusable (244643)",
            none,
            vec![
                Mutation::SetU64 {
                    at: nth(n, op::STATISTICS, 0) + 1,
                    value: 1 << 62,
                },
                Mutation::Xor {
                    at: n.chunks[1].offset,
                    mask: 0x04,
                },
                Mutation::Xor {
                    at: n.summary_start + 390,
                    mask: 0x02,
                },
            ],
        ),
        (
            "chunk opcode damaged into a message index's (815472)",
            lz4,
            vec![
                Mutation::Xor {
                    at: l.chunks[3].offset,
                    mask: 0x01,
                },
                Mutation::SetU64 {
                    at: nth(l, op::SUMMARY_OFFSET, 1) + 1,
                    value: 12262,
                },
            ],
        ),
        (
            "chunk opcode damaged into a message index's, another chunk's CRC fails (600827)",
            zstd,
            vec![
                Mutation::SetU64 {
                    at: nth(z, op::SCHEMA, 1) + 818,
                    value: 0,
                },
                Mutation::SetU32 {
                    at: nth(z, op::CHUNK_INDEX, 5) + 80,
                    value: 8,
                },
                Mutation::Xor {
                    at: z.chunks[4].offset,
                    mask: 0x01,
                },
                Mutation::Xor {
                    at: z.chunks[6].data_offset + 90,
                    mask: 0x08,
                },
            ],
        ),
        (
            // Nothing was read and nothing reported: the walk stopped at the "footer".
            "first chunk's opcode damaged into a footer's, next chunks damaged (737110)",
            nosummary,
            vec![
                Mutation::Xor {
                    at: ns.chunks[0].offset,
                    mask: 0x04,
                },
                Mutation::SetU64 {
                    at: ns.chunks[1].data_offset - 8,
                    value: 1 << 62,
                },
                Mutation::Xor {
                    at: ns.chunks[1].data_offset + 73,
                    mask: 0x01,
                },
                Mutation::SetU64 {
                    at: ns.chunks[2].offset + 9 + 16,
                    value: 1 << 33,
                },
            ],
        ),
        // Defect: a header whose opcode byte became a message's read as a message on a
        // channel that does not exist, reported lost (it is now read as the header).
        (
            "header opcode damaged into a message's (127162)",
            none,
            vec![
                Mutation::SetU64 {
                    at: n.chunks[0].offset + 9,
                    value: 5_646_301_421_274_535_387,
                },
                Mutation::Xor { at: 8, mask: 0x04 },
            ],
        ),
        (
            "header opcode damaged into a message's, summary unusable (538991)",
            zstd,
            vec![
                Mutation::SetU32 {
                    at: nth(z, op::SCHEMA, 1) + 205,
                    value: 11445,
                },
                Mutation::SetU64 {
                    at: z.chunks[4].offset + 9,
                    value: 1 << 62,
                },
                Mutation::Xor { at: 8, mask: 0x04 },
            ],
        ),
        (
            "header opcode damaged into a message's, crash-cut file (549781)",
            unfinished,
            vec![
                Mutation::Xor {
                    at: 488,
                    mask: 0x10,
                },
                Mutation::Xor {
                    at: 140,
                    mask: 0x10,
                },
                Mutation::Xor { at: 8, mask: 0x04 },
            ],
        ),
        // Defect: bytes reading as a data end or footer too short to be one stopped the
        // walk silently (they are now damage, and the walk searches on).
        (
            "deletion leaves a 0-byte footer (309699)",
            none,
            vec![Mutation::Whole(deleted)],
        ),
        // Defect: a record length too long by 2 ended inside the next chunk on a plausible
        // record; the CRC still matched (zstd ignores trailing bytes) and the next chunk,
        // inside the range read, was lost (the sizes ending on a message index, a chunk,
        // the data end or the end now win).
        (
            "chunk record length 2 bytes long (588012)",
            zstd,
            vec![Mutation::Xor {
                at: z.chunks[0].offset + 1,
                mask: 0x02,
            }],
        ),
        // Defect: a chunk whose compression-name length became 0, or whose uncompressed
        // size exceeds the record limit, was passed over by the search after a chunk that
        // claimed to run past the end of the file but decoded completely; its messages were
        // lost unreported.
        (
            "compression-name length damaged to 0 after an over-long chunk (270219)",
            nosummary,
            vec![
                Mutation::SetU32 {
                    at: ns.chunks[4].offset + 9 + 28,
                    value: 0,
                },
                Mutation::SetU64 {
                    at: ns.chunks[3].data_offset - 8,
                    value: 1,
                },
                Mutation::SetU64 {
                    at: ns.chunks[3].offset + 1,
                    value: 5446,
                },
                Mutation::SetU64 {
                    at: index_after(ns, 3) + 1,
                    value: 1,
                },
            ],
        ),
        (
            "uncompressed size over the limit after an over-long chunk (794379)",
            nosummary,
            vec![
                Mutation::SetU64 {
                    at: index_after(ns, 3) + 1,
                    value: u64::MAX - 8,
                },
                Mutation::SetU64 {
                    at: ns.chunks[3].offset + 1,
                    value: 6_569_398_339_184_986_544,
                },
                Mutation::SetU32 {
                    at: index_after(ns, 2) + 9,
                    value: 2_349_688_267,
                },
                Mutation::Xor {
                    at: ns.chunks[4].offset + 9 + 19,
                    mask: 0x08,
                },
            ],
        ),
        // Defect: lost counts claimed from what cannot give them: a message index whose
        // entry array no longer fills it ("exactly 0 lost" for a 1-message chunk), and
        // the messages a decode of altered data saw ("at least 1 lost" from a chunk of
        // schemas and channels, a channel record's opcode having become a message's).
        (
            "message index entry count damaged (702531)",
            lz4,
            vec![
                Mutation::SetU64 {
                    at: l.chunks[4].offset + 1,
                    value: 1 << 33,
                },
                Mutation::SetU64 {
                    at: l.chunks[5].offset + 9 + 16,
                    value: u64::MAX,
                },
                Mutation::SetU32 {
                    at: index_after(l, 5) + 10,
                    value: 8,
                },
                Mutation::Xor {
                    at: nth(l, op::CHANNEL, 2) + 190,
                    mask: 0x02,
                },
            ],
        ),
        (
            "altered chunk without messages: its decode is no count (310925)",
            none,
            vec![
                Mutation::Xor {
                    at: n.chunks[0].data_offset + 3150,
                    mask: 0x01,
                },
                Mutation::SetU32 {
                    at: n.chunks[0].offset + 9 + 24,
                    value: 2_909_240_748,
                },
                Mutation::Xor {
                    at: n.chunks[0].data_offset + 3119,
                    mask: 0x01,
                },
            ],
        ),
    ]);
    let dir = scratch_dir("bag-fuzz-regressions");
    let mut failed = Vec::new();
    for (what, b, muts) in cases {
        let spec = CaseSpec {
            name: what.into(),
            class: "fuzz regression",
            base: b,
            muts,
            expect: Expect::Read,
        };

        for i in 0..3 {
            let v = run_case(&spec, &bases, &all, &dir, out_compression(i));
            if v != Verdict::Read {
                failed.push(format!("{what}: {v:?}"));
            }
        }
        // Where the file still says how many messages each lost part held (the message
        // indexes are intact), read + reported lost is the original's count exactly (a
        // stronger check than a fuzz case's, which allows unknown losses).
        if !what.starts_with("magic") && !unknown_count.contains(&what) {
            let path = dir.join("regression.mcap");
            std::fs::write(&path, case_bytes(&spec, &bases)).unwrap();
            let r = BagReader::open(&[&path]).unwrap();
            let lost: MessagesLost = r.damage().iter().map(|d| d.messages_lost()).sum();
            let read = r.count() as u64;
            if read + lost.at_least != all[b].len() as u64 {
                failed.push(format!("{what}: {read} read, {lost} (of {})", all[b].len()));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(failed.is_empty(), "{failed:#?}");
}
