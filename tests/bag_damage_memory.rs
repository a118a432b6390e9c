//! Reading and recovering stream: peak heap does not grow with the file, for finished files
//! and for unfinished ones (a crashed recording, no summary — the case that used to be read
//! whole into memory).
//!
//! Evidence kind: measurement with a counting global allocator (this test binary's own), on
//! bags written by the mcap crate's writer from the demo bag's messages repeated with shifted
//! log times; independent of the code under test except for the reading being measured.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Cursor;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use symtrack::bag::*;

struct Counting;
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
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

/// The counter is process-wide, so the tests of this file run one at a time: another test's
/// allocations would otherwise count in the measured peak.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Peak heap (bytes above the level at the start) while `f` runs.
fn peak_of<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = CURRENT.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let r = f();
    (r, PEAK.load(Ordering::Relaxed) - base)
}

/// The demo bag's 1356 messages `copies` times (log times shifted by 100 s per copy), zstd,
/// 1 MiB chunks; `finished: false` cuts it inside its last chunk (no summary, no footer).
fn big_bag(dir: &Path, copies: u64, finished: bool) -> (std::path::PathBuf, u64) {
    let demo = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/demo.mcap")).unwrap();
    let msgs: Vec<mcap::Message<'_>> = mcap::MessageStream::new(&demo)
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(1 << 20))
        .create(Cursor::new(Vec::new()))
        .unwrap();
    for k in 0..copies {
        for m in &msgs {
            let mut m = m.clone();
            m.log_time += k * 100_000_000_000;
            m.publish_time += k * 100_000_000_000;
            w.write(&m).unwrap();
        }
    }
    w.finish().unwrap();
    let mut bytes = w.into_inner().into_inner();
    if !finished {
        // Cut in the middle of the last chunk: drops the summary and the footer.
        let s = mcap::Summary::read(&bytes).unwrap().unwrap();
        let last = s
            .chunk_indexes
            .iter()
            .max_by_key(|c| c.chunk_start_offset)
            .unwrap();
        bytes.truncate((last.chunk_start_offset + last.chunk_length / 2) as usize);
    }
    let p = dir.join(format!("big-{copies}-{finished}.mcap"));
    std::fs::write(&p, &bytes).unwrap();
    (p, bytes.len() as u64)
}

/// Peak heap of reading (open + every message) and of recovering, for bags of 2 and 8 copies
/// of the demo (about 5 and 21 MB), finished and cut short. Bounds: below 4 MiB each — four
/// times the 1 MiB chunk size, room for one decoded chunk, the decoder's input buffer and the
/// output writer's open chunk (measured: about 1.3 MB) — and the 8-copy bag within 1.5 × +
/// 2 MB of the 2-copy one (memory does not follow the file size; the slack covers the spread
/// of chunk sizes and allocator growth steps).
#[test]
fn reading_and_recovering_need_memory_for_a_chunk_not_for_the_file() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bag-memory-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for finished in [true, false] {
        let mut peaks = Vec::new();
        for copies in [2, 8] {
            let (bag, size) = big_bag(&dir, copies, finished);
            let (n, read_peak) =
                peak_of(|| BagReader::open([&bag]).unwrap().map(|m| m.unwrap()).count());
            assert!(n as u64 >= 1356 * (copies - 1), "{n}");
            let out = dir.join(format!("rec-{copies}-{finished}.mcap"));
            let (rep, rec_peak) = peak_of(|| {
                recover_with(
                    &bag,
                    &out,
                    &RecoverOptions {
                        sync: false,
                        overwrite: true,
                        ..Default::default()
                    },
                )
                .unwrap()
            });
            assert_eq!(rep.messages, n as u64);
            eprintln!(
                "{copies} copies, finished {finished}: {size} bytes; read peak {read_peak} B, recover peak {rec_peak} B"
            );
            assert!(
                read_peak < 4 << 20 && rec_peak < 4 << 20,
                "{read_peak} {rec_peak}"
            );
            peaks.push((read_peak, rec_peak));
        }
        let (small, big) = (peaks[0], peaks[1]);
        assert!(
            big.0 as f64 <= small.0 as f64 * 1.5 + 2e6
                && big.1 as f64 <= small.1 as f64 * 1.5 + 2e6,
            "peaks grow with the file: {peaks:?}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A record of `opcode` with `body`.
fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut r = vec![opcode];
    r.extend((body.len() as u64).to_le_bytes());
    r.extend(body);
    r
}

fn string(s: &str) -> Vec<u8> {
    let mut v = (s.len() as u32).to_le_bytes().to_vec();
    v.extend(s.as_bytes());
    v
}

/// A zstd frame holding `content` in one raw block (RFC 8878: magic, a single-segment frame
/// header with a 1-byte content size, a last raw block).
fn zstd_raw(content: &[u8]) -> Vec<u8> {
    assert!(content.len() < 256);
    let mut f = vec![0x28, 0xb5, 0x2f, 0xfd, 0x20, content.len() as u8];
    let block = 1u32 | ((content.len() as u32) << 3);
    f.extend(&block.to_le_bytes()[..3]);
    f.extend(content);
    f
}

/// A 173-byte file whose one zstd chunk claims 250 MiB uncompressed and whose first record
/// inside claims 200 MiB: the claim is refused (more than zstd's densest encoding, 32768:1,
/// can expand 40 bytes to) before the decoder reserves anything — opening and reading it
/// peaks below 1 MiB of heap (the bound is the reader's own buffers; before the expansion
/// check it reserved the 200 MiB the record claims).
#[test]
fn a_few_hostile_bytes_cannot_make_the_reader_reserve_the_record_limit() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut inner = vec![mcap::records::op::MESSAGE];
    inner.extend((200u64 << 20).to_le_bytes());
    inner.extend([0u8; 22]);
    let data = zstd_raw(&inner);
    let mut chunk = Vec::new();
    chunk.extend(0u64.to_le_bytes());
    chunk.extend(0u64.to_le_bytes());
    chunk.extend((250u64 << 20).to_le_bytes());
    chunk.extend(0x1234_5678u32.to_le_bytes());
    chunk.extend(string("zstd"));
    chunk.extend((data.len() as u64).to_le_bytes());
    chunk.extend(&data);
    let mut file = mcap::MAGIC.to_vec();
    let mut header = string("ros2");
    header.extend(string("x"));
    file.extend(record(mcap::records::op::HEADER, &header));
    file.extend(record(mcap::records::op::CHUNK, &chunk));
    file.extend(record(mcap::records::op::DATA_END, &0u32.to_le_bytes()));
    let mut footer = 0u64.to_le_bytes().to_vec();
    footer.extend(0u64.to_le_bytes());
    footer.extend(0u32.to_le_bytes());
    file.extend(record(mcap::records::op::FOOTER, &footer));
    file.extend(mcap::MAGIC);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let p = dir.join(format!("hostile-expansion-{}.mcap", std::process::id()));
    std::fs::write(&p, &file).unwrap();
    let ((n, damage), peak) = peak_of(|| {
        let r = BagReader::open([&p]).unwrap();
        let d = r.damage().to_vec();
        (r.count(), d)
    });
    eprintln!("{} bytes: peak {peak} B; {}", file.len(), damage[0].error);
    assert_eq!(n, 0);
    assert!(
        damage[0]
            .error
            .contains("more than any zstd data expands to"),
        "{damage:?}"
    );
    assert!(peak < 1 << 20, "peak heap {peak} bytes");
    std::fs::remove_file(&p).ok();
}
