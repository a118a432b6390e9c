//! Damaged and hostile bags (the corpus of tests/bag_damage_corpus.rs: truncations, bit flips
//! in chunk data, absurd and zero sizes in chunk headers and the summary index, damaged
//! header/footer/summary, maximal record lengths, tiny and non-MCAP files) through
//! [`BagReader`], [`recover`] and the `symtrack replay` / `symtrack bag recover` binaries run
//! as subprocesses (so an abort or a signal shows as such).
//!
//! Evidence kind: the expected messages come from the corpus module's own record walker and
//! the mcap crate's in-memory chunk decoder, not from `symtrack::bag` (independent); the
//! agreement of reader and recover is plumbing (they share the scanner); recovered files are
//! also read by the Python `mcap` package with CRC validation when `SYMTRACK_PYTHON` is set
//! (independent).

#[path = "bag_common.rs"]
mod bag_common;
#[path = "bag_damage_corpus.rs"]
mod bag_damage_corpus;

use std::collections::HashMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use bag_common::fresh_dir;
use bag_damage_corpus::*;
use symtrack::bag::*;

fn ids(r: BagReader) -> Result<Vec<MsgId>, BagError> {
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

fn counts(v: &[MsgId]) -> HashMap<&MsgId, usize> {
    let mut m = HashMap::new();
    for x in v {
        *m.entry(x).or_default() += 1;
    }
    m
}

/// `a ⊆ b` as multisets; `Err` names how many of `a` are missing from `b`.
fn subset(a: &[MsgId], b: &[MsgId]) -> Result<(), String> {
    let (ca, cb) = (counts(a), counts(b));
    let missing: usize = ca
        .iter()
        .map(|(k, n)| n.saturating_sub(*cb.get(k).unwrap_or(&0)))
        .sum();
    if missing == 0 {
        Ok(())
    } else {
        Err(format!("{missing} of {} messages missing", a.len()))
    }
}

fn cli(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run symtrack")
}

/// The process ended by itself (no signal: no abort, no crash) and printed no panic.
fn no_crash(o: &Output, what: &str) -> Result<(), String> {
    let stderr = String::from_utf8_lossy(&o.stderr);
    if let Some(sig) = o.status.signal() {
        return Err(format!("{what}: killed by signal {sig}; stderr: {stderr}"));
    }
    if stderr.contains("panicked") || o.status.code() == Some(101) {
        return Err(format!("{what}: panicked: {stderr}"));
    }
    Ok(())
}

/// An error exit with exactly one line on stderr, `error: …` containing `text`.
fn one_line_error(o: &Output, text: &str, what: &str) -> Result<(), String> {
    let stderr = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    if o.status.code() != Some(1)
        || lines.len() != 1
        || !lines[0].starts_with("error: ")
        || !lines[0].contains(text)
    {
        return Err(format!(
            "{what}: wanted exit 1 and one line 'error: …{text}…', got {:?}: {stderr}",
            o.status.code()
        ));
    }
    Ok(())
}

struct Case<'a> {
    spec: &'a CaseSpec,
    path: PathBuf,
}

/// In-process checks of one case; returns the messages read (for the CLI checks).
fn check_library(c: &Case, bases: &[RawBag], dir: &Path) -> Result<Option<usize>, String> {
    let base = &bases[c.spec.base];
    let all = base.messages();
    let must = c.spec.must_read(bases);
    let name = &c.spec.name;
    let opened = BagReader::open([&c.path]);
    if let Expect::Error(text) = c.spec.expect {
        return match opened {
            Err(e) if e.to_string().contains(text) => Ok(None),
            Err(e) => Err(format!("{name}: error '{e}' does not say '{text}'")),
            Ok(_) => Err(format!("{name}: opened, wanted an error '{text}'")),
        };
    }
    let r = match opened {
        Ok(r) => r,
        // Nothing had to be read (e.g. cut inside the header): a clear error is right too.
        Err(e @ (BagError::Unreadable { .. } | BagError::NotMcap { .. })) if must.is_empty() => {
            let _ = e;
            return Ok(None);
        }
        Err(e) => return Err(format!("{name}: open failed: {e}")),
    };
    let damage: Vec<FileDamage> = r.damage().to_vec();
    let read = ids(r).map_err(|e| format!("{name}: read error: {e}"))?;
    subset(&read, &all).map_err(|e| format!("{name}: read a message not in the original: {e}"))?;
    subset(&must, &read).map_err(|e| format!("{name}: intact messages not read: {e}"))?;
    let lost: MessagesLost = damage.iter().map(|d| d.messages_lost()).sum();
    if read.len() < all.len() && !lost.any() {
        return Err(format!(
            "{name}: {} of {} read, no loss reported: {damage:?}",
            read.len(),
            all.len()
        ));
    }
    let accounted = read.len() as u64 + lost.at_least;
    if accounted > all.len() as u64 || (lost.exact && accounted != all.len() as u64) {
        return Err(format!(
            "{name}: {} read + {lost} ≠ {} in the original: {damage:#?}",
            read.len(),
            all.len()
        ));
    }
    if let Some(d) = damage.first()
        && d.messages_read != read.len() as u64
    {
        return Err(format!(
            "{name}: damage says {} read, {} were",
            d.messages_read,
            read.len()
        ));
    }
    // Recover writes exactly what the reader read, into a file that reads clean (strict).
    let out = dir.join(format!("{name}.recovered.mcap"));
    let rep = recover_with(
        &c.path,
        &out,
        &RecoverOptions {
            sync: false,
            ..Default::default()
        },
    )
    .map_err(|e| format!("{name}: recover failed: {e}"))?;
    if rep.messages != read.len() as u64 || rep.messages_lost != lost {
        return Err(format!(
            "{name}: recover saved {} ({}), the reader read {} ({lost})",
            rep.messages,
            rep.messages_lost,
            read.len()
        ));
    }
    let again = BagReader::open_with(
        [&out],
        &ReadOptions {
            strict: true,
            ..Default::default()
        },
    )
    .map_err(|e| format!("{name}: recovered file not clean: {e}"))?;
    let again = ids(again).map_err(|e| format!("{name}: {e}"))?;
    if counts(&again) != counts(&read) {
        return Err(format!("{name}: recovered messages differ from those read"));
    }
    std::fs::remove_file(&out).ok();
    Ok(Some(read.len()))
}

/// Subprocess checks of one case: replay and recover end by themselves with a clear outcome.
fn check_cli(c: &Case, read: Option<usize>, total: usize, dir: &Path) -> Result<(), String> {
    let name = &c.spec.name;
    let p = c.path.as_os_str();
    let o = cli(&["replay".as_ref(), p]);
    no_crash(&o, &format!("{name}: replay"))?;
    let stderr = String::from_utf8_lossy(&o.stderr);
    match (c.spec.expect.clone(), read) {
        (Expect::Error(text), _) => one_line_error(&o, text, &format!("{name}: replay"))?,
        (_, None) => one_line_error(&o, "MCAP file", &format!("{name}: replay"))?,
        (_, Some(n)) => {
            let ok = o.status.success();
            let no_blocks = o.status.code() == Some(1)
                && stderr.lines().count() == 1
                && stderr.contains("no AccelerationBlock");
            if !ok && !no_blocks {
                return Err(format!("{name}: replay failed: {stderr}"));
            }
            if n < total && !stderr.contains("damaged") {
                return Err(format!(
                    "{name}: replay read {n} of {total} without a warning: {stderr}"
                ));
            }
        }
    }
    let out = dir.join(format!("{name}.cli.mcap"));
    let o = cli(&["bag".as_ref(), "recover".as_ref(), p, out.as_os_str()]);
    no_crash(&o, &format!("{name}: bag recover"))?;
    match (c.spec.expect.clone(), read) {
        (Expect::Error(text), _) => one_line_error(&o, text, &format!("{name}: recover"))?,
        (_, None) => one_line_error(&o, "MCAP file", &format!("{name}: recover"))?,
        (_, Some(0)) => {
            one_line_error(&o, "nothing could be saved", &format!("{name}: recover"))?;
            if out.exists() {
                return Err(format!("{name}: recover saved nothing but left {out:?}"));
            }
        }
        (_, Some(n)) => {
            let stdout = String::from_utf8_lossy(&o.stdout);
            if !o.status.success() || !stdout.contains(&format!(": {n} messages")) {
                return Err(format!(
                    "{name}: recover: {stdout} {}",
                    String::from_utf8_lossy(&o.stderr)
                ));
            }
        }
    }
    std::fs::remove_file(&out).ok();
    Ok(())
}

/// Every case of the corpus (seed 20260911, 12 random variants per random class): the reader
/// reads every message of every chunk the damage did not touch and nothing that is not in
/// the original, accounts for every message (read + reported lost = original, or ≤ when a
/// count is unknown), recover saves exactly what the reader read into a file that reads clean,
/// and both binaries end with exit 0/1 and a clear message — a warning whenever messages are
/// missing, one `error:` line for unreadable input ("not an MCAP file" for non-MCAP), exit 1
/// from recover when nothing could be saved. No tolerance: all counts are exact.
#[test]
fn every_corpus_case_reads_what_is_intact_and_reports_the_rest() {
    let bases = bases();
    let specs = corpus(&bases, 20260911, 12);
    let dir = fresh_dir("bag-damage");
    let cases: Vec<Case> = specs
        .iter()
        .map(|s| {
            let path = dir.join(format!("{}.mcap", s.name));
            std::fs::write(&path, s.bytes(&bases)).unwrap();
            Case { spec: s, path }
        })
        .collect();
    let t0 = std::time::Instant::now();
    let mut failures = Vec::new();
    let mut reads = Vec::new();
    for c in &cases {
        match check_library(c, &bases, &dir) {
            Ok(n) => reads.push(n),
            Err(e) => {
                failures.push(e);
                reads.push(None);
            }
        }
    }
    let t_lib = t0.elapsed();
    // The binaries, two at a time.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let cli_failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(c) = cases.get(i) else { break };
                    let total = bases[c.spec.base].messages().len();
                    if let Err(e) = check_cli(c, reads[i], total, &dir) {
                        cli_failures.lock().unwrap().push(e);
                    }
                }
            });
        }
    });
    failures.extend(cli_failures.into_inner().unwrap());
    let mut per_class: std::collections::BTreeMap<&str, usize> = Default::default();
    for c in &specs {
        *per_class.entry(c.class).or_default() += 1;
    }
    eprintln!(
        "{} cases ({:.1} s in process, {:.1} s binaries): {per_class:?}",
        specs.len(),
        t_lib.as_secs_f64(),
        (t0.elapsed() - t_lib).as_secs_f64()
    );
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        specs.len(),
        failures.join("\n")
    );
    for c in &cases {
        std::fs::remove_file(&c.path).ok();
    }
}

/// Writes `bytes` as `name` in `dir`.
fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Messages an independent reader (Python `mcap`, indexed `make_reader` with
/// `validate_crcs=True`) gets from `path`, if `SYMTRACK_PYTHON` is set.
fn python_count(path: &Path) -> Option<u64> {
    let py = std::env::var_os("SYMTRACK_PYTHON").filter(|p| !p.is_empty())?;
    let script = "import sys\nfrom mcap.reader import make_reader\n\
                  with open(sys.argv[1], 'rb') as f:\n    r = make_reader(f, validate_crcs=True)\n\
                  \x20   print(sum(1 for _ in r.iter_messages()))\n";
    let o = Command::new(py)
        .args(["-c", script])
        .arg(path)
        .output()
        .expect("run python");
    assert!(
        o.status.success(),
        "python: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    Some(String::from_utf8_lossy(&o.stdout).trim().parse().unwrap())
}

fn replayed(stdout: &str) -> u64 {
    let l = stdout
        .lines()
        .find(|l| l.starts_with("replayed "))
        .unwrap_or_else(|| panic!("no 'replayed' line: {stdout}"));
    l.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// One flipped bit in chunk 1 of the demo bag: the chunk still decodes (zstd frames carry no
/// checksum) but one byte differs — exactly what the issue saw turn a healthy passage into
/// +715.8 dB. The chunk CRC catches it: replay skips the chunk, names its offset, the CRC
/// mismatch and the 492 messages its message index lists (the corpus parse), and warns on
/// stderr; `--no-crc` reads all 1356 messages (one of them altered) with a warning; recover
/// drops the chunk and writes none of its messages (the Python reader with CRC validation
/// agrees on the count).
#[test]
fn crc_failed_chunk_is_skipped_and_reported_and_no_crc_reads_it() {
    let bases = bases();
    let demo = &bases[0];
    let c1 = &demo.chunks[1];
    let mut bytes = demo.bytes.clone();
    bytes[c1.data_offset + 140_891] ^= 0x02;
    let dir = fresh_dir("bag-damage-crc");
    let bag = put(&dir, "flip.mcap", &bytes);

    // The flip alters data without breaking decompression (so only a CRC can catch it).
    let unchecked = ids(BagReader::open_with(
        [&bag],
        &ReadOptions {
            no_crc: true,
            ..Default::default()
        },
    )
    .unwrap())
    .unwrap();
    assert_eq!(unchecked.len(), 1356);
    assert!(
        subset(&unchecked, &demo.messages()).is_err(),
        "the flip changes a message"
    );

    let o = cli(&["replay".as_ref(), bag.as_os_str()]);
    no_crash(&o, "replay").unwrap();
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(replayed(&out), 1356 - c1.indexed);
    assert_eq!(c1.indexed, 492);
    let line = out
        .lines()
        .find(|l| l.contains(&format!("offset {}", c1.offset)))
        .unwrap_or_else(|| panic!("no line for the chunk: {out}"));
    assert!(
        line.contains("CRC") && line.contains("492 messages lost"),
        "{line}"
    );
    assert!(
        err.contains("warning: damaged input") && err.contains("492 messages lost"),
        "{err}"
    );

    let o = cli(&["replay".as_ref(), "--no-crc".as_ref(), bag.as_os_str()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(replayed(&out), 1356);
    assert!(err.contains("read without a CRC check (--no-crc)"), "{err}");

    let rec = dir.join("rec.mcap");
    let o = cli(&[
        "bag".as_ref(),
        "recover".as_ref(),
        bag.as_os_str(),
        rec.as_os_str(),
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("saved 864 messages, 492 messages lost"),
        "{out}"
    );
    let got: Vec<MsgId> = ids(BagReader::open([&rec]).unwrap()).unwrap();
    let lost: Vec<MsgId> = c1.messages.clone();
    let kept: Vec<MsgId> = demo.chunks[0]
        .messages
        .iter()
        .chain(&demo.chunks[2].messages)
        .cloned()
        .collect();
    assert_eq!(counts(&got), counts(&kept));
    assert!(got.iter().all(|m| !lost.contains(m)));
    if let Some(n) = python_count(&rec) {
        assert_eq!(n, 864);
    }
}

/// Zero size fields (the issue: a zero size made replay drop a chunk of 489 messages
/// silently, and recover save 0 of 1356). Where another copy of the size exists (chunk
/// header vs record length vs summary index), the chunk is read with it — accepted only
/// because its CRC then matches — and the repair is reported; without one (the unfinished
/// base has no summary), the chunk is skipped and reported with its message-index count.
#[test]
fn zero_size_chunk_fields_are_repaired_under_crc_or_reported() {
    let bases = bases();
    let demo = &bases[0];
    let c = &demo.chunks[1];
    let dir = fresh_dir("bag-damage-zero");
    let fields = [
        ("header-uncompressed", c.offset + 9 + 16, false),
        ("header-compressed", c.data_offset - 8, false),
        ("record-length", c.offset + 1, false),
        (
            "index-uncompressed",
            demo.index_field(1, IndexField::UncompressedSize).unwrap(),
            true,
        ),
        (
            "index-compressed",
            demo.index_field(1, IndexField::CompressedSize).unwrap(),
            true,
        ),
    ];
    for (what, at, fix) in fields {
        let spec = CaseSpec {
            name: what.into(),
            class: "zero chunk size",
            base: 0,
            muts: [Mutation::SetU64 { at, value: 0 }]
                .into_iter()
                .chain(fix.then_some(Mutation::FixSummaryCrc))
                .collect(),
            expect: Expect::Read,
        };
        let bag = put(&dir, &format!("{what}.mcap"), &spec.bytes(&bases));
        let o = cli(&["replay".as_ref(), bag.as_os_str()]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{what}: {err}");
        assert_eq!(replayed(&out), 1356, "{what}: {out}");
        assert!(
            out.contains("passages: 6 received, 6 evaluated"),
            "{what}: {out}"
        );
        assert!(
            out.contains("disagree") && err.contains("warning: damaged input"),
            "{what}: the repair is reported: {out}{err}"
        );
        let rec = dir.join(format!("{what}.rec.mcap"));
        let o = cli(&[
            "bag".as_ref(),
            "recover".as_ref(),
            bag.as_os_str(),
            rec.as_os_str(),
        ]);
        assert!(
            text(&o).0.contains("saved 1356 messages, no message lost"),
            "{what}: {:?}",
            text(&o)
        );
    }
    // No second copy: skipped and counted.
    let un = bases.iter().position(|b| b.name == "unfinished").unwrap();
    let c0 = &bases[un].chunks[0];
    let mut b = bases[un].bytes.clone();
    b[c0.offset + 9 + 16..c0.offset + 9 + 24].copy_from_slice(&0u64.to_le_bytes());
    let bag = put(&dir, "unfinished-zero.mcap", &b);
    let r = BagReader::open([&bag]).unwrap();
    let d = &r.damage()[0];
    let part = d
        .parts
        .iter()
        .find(|p| p.offset == c0.offset as u64)
        .unwrap();
    assert_eq!(part.lost, MessagesLost::exact(c0.indexed), "{part}");
    assert!(part.what.contains("0 bytes uncompressed"), "{part}");
}

/// Damage in the middle of a 41-chunk bag (small-zstd base): a flipped bit in chunk k, 64
/// bytes of garbage over the end of chunk k and the start of chunk k+1 (the walk loses its
/// place and must search), an absurd record length on chunk k. Recover saves exactly the
/// messages of every other chunk — those before and after the damage, counted against the
/// intact original (corpus parse) — and the output reads clean in our reader (strict) and in
/// the Python reader with CRC validation.
#[test]
fn recover_saves_every_intact_chunk_before_and_after_the_damage() {
    let bases = bases();
    let b = bases.iter().position(|b| b.name == "small-zstd").unwrap();
    let base = &bases[b];
    let k = base.chunks.len() / 2;
    let (ck, ck1) = (&base.chunks[k], &base.chunks[k + 1]);
    let garbage: Vec<Mutation> = (ck1.offset - 32..ck1.offset + 32)
        .map(|at| Mutation::Xor { at, mask: 0x5a })
        .collect();
    let cases = [
        (
            "flip",
            vec![Mutation::Xor {
                at: ck.data_offset + 1000,
                mask: 0x08,
            }],
        ),
        ("garbage", garbage),
        (
            "length",
            vec![Mutation::SetU64 {
                at: ck.offset + 1,
                value: 0x0123_4567_89ab_cdef,
            }],
        ),
    ];
    let dir = fresh_dir("bag-damage-recover");
    for (what, muts) in cases {
        let spec = CaseSpec {
            name: what.into(),
            class: "recover",
            base: b,
            muts,
            expect: Expect::Read,
        };
        let intact = spec.intact_chunks(&bases);
        let before = intact.iter().filter(|&&i| i < k).count();
        let after = intact.iter().filter(|&&i| i > k).count();
        assert!(before >= 10 && after >= 10, "{what}: {before} / {after}");
        let want: Vec<MsgId> = intact
            .iter()
            .flat_map(|&i| base.chunks[i].messages.clone())
            .collect();
        let indexed: u64 = intact.iter().map(|&i| base.chunks[i].indexed).sum();
        assert_eq!(want.len() as u64, indexed);
        let bag = put(&dir, &format!("{what}.mcap"), &spec.bytes(&bases));
        let rec = dir.join(format!("{what}.rec.mcap"));
        let o = cli(&[
            "bag".as_ref(),
            "recover".as_ref(),
            bag.as_os_str(),
            rec.as_os_str(),
        ]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{what}: {err}");
        let got = ids(BagReader::open_with(
            [&rec],
            &ReadOptions {
                strict: true,
                ..Default::default()
            },
        )
        .unwrap())
        .unwrap();
        // Every intact chunk, and (the repairable length field) possibly the damaged one.
        subset(&want, &got).unwrap_or_else(|e| panic!("{what}: {e}\n{out}"));
        subset(&got, &base.messages()).unwrap();
        if what != "length" {
            assert_eq!(got.len(), want.len(), "{what}: {out}");
        }
        assert!(
            out.contains(&format!("saved {} messages", got.len())),
            "{what}: {out}"
        );
        if let Some(n) = python_count(&rec) {
            assert_eq!(n, got.len() as u64, "{what}: Python");
        }
    }
}

/// Nothing to save: a bag cut inside its first chunk, a header followed by garbage. `bag
/// recover` exits 1 with one `error:` line and leaves no output file.
#[test]
fn recover_exits_nonzero_when_nothing_is_saved() {
    let bases = bases();
    let base = &bases[1];
    let dir = fresh_dir("bag-damage-nothing");
    let c0 = &base.chunks[0];
    let mut garbage = base.bytes[..c0.offset].to_vec();
    garbage.extend((0..5000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8));
    for (what, bytes) in [
        ("cut-in-chunk0", base.bytes[..c0.data_offset + 100].to_vec()),
        ("header-then-garbage", garbage),
    ] {
        let bag = put(&dir, &format!("{what}.mcap"), &bytes);
        let rec = dir.join(format!("{what}.rec.mcap"));
        let o = cli(&[
            "bag".as_ref(),
            "recover".as_ref(),
            bag.as_os_str(),
            rec.as_os_str(),
        ]);
        one_line_error(&o, "nothing could be saved", what).unwrap();
        assert!(!rec.exists(), "{what}");
        assert!(!dir.join(format!(".{what}.rec.mcap.recover-tmp")).exists());
    }
}

/// Non-MCAP input (a rosbag2 SQLite bag, text, an ELF file, a 5-byte file) gets one line
/// saying "not an MCAP file" (and what it looks like), from replay and from recover; a
/// magic-only file says it holds only the magic.
#[test]
fn non_mcap_input_says_not_an_mcap_file() {
    let dir = fresh_dir("bag-damage-notmcap");
    let mut db3 = b"SQLite format 3\0".to_vec();
    db3.resize(8192, 0);
    let elf = std::fs::read(env!("CARGO_BIN_EXE_symtrack")).unwrap()[..4096].to_vec();
    for (name, bytes, says) in [
        ("bag.db3", db3, "SQLite"),
        ("notes.txt", b"just some text\n".repeat(20), "(text)"),
        ("prog.elf", elf, "ELF"),
        (
            "five.mcap",
            b"\x89MCAP".to_vec(),
            "shorter than the 8-byte MCAP magic",
        ),
        (
            "magic.mcap",
            mcap::MAGIC.to_vec(),
            "only the 8-byte MCAP magic",
        ),
    ] {
        let p = put(&dir, name, &bytes);
        for args in [
            vec!["replay".as_ref(), p.as_os_str()],
            vec![
                "bag".as_ref(),
                "recover".as_ref(),
                p.as_os_str(),
                dir.join(format!("{name}.out")).into_os_string().leak() as &std::ffi::OsStr,
            ],
        ] {
            let o = cli(&args);
            let want = if name == "magic.mcap" {
                "unreadable MCAP file"
            } else {
                "not an MCAP file"
            };
            one_line_error(&o, want, name).unwrap();
            assert!(text(&o).1.contains(says), "{name}: {}", text(&o).1);
        }
    }
}

/// Sizes claimed by hostile files (a summary schema record of 1 TiB with a matching summary
/// CRC, chunk and index sizes of 2^40 and 2^63, a message of length 2^64 − 1 inside a chunk
/// whose CRC matches, a top-level schema of 1 TiB, magic + random bytes) are refused before
/// anything is allocated: replay and recover run under `ulimit -v 400000` (400 MB of address
/// space; the demo replay needs < 20 MB resident) and end normally. Control: under the same
/// limit a 2 GiB allocation fails (Python `bytearray`), so the limit is in force.
#[test]
fn hostile_sizes_allocate_nothing_under_an_address_space_limit() {
    let bases = bases();
    let specs = corpus(&bases, 1, 0);
    let pick = [
        ("demo-summary-schema-1TiB-crc-fixed", ""),
        ("demo-chunk", "-uncompressed-1099511627776"),
        (
            "demo-index",
            "-UncompressedSize-9223372036854775808-crc-fixed",
        ),
        ("demo-index", "-CompressedSize-1099511627776-crc-fixed"),
        (
            "small-none-chunk",
            "-message-len-18446744073709551615-crc-fixed",
        ),
        ("unchunked-schema-1TiB", ""),
        ("magic-random-1048576", ""),
    ];
    let dir = fresh_dir("bag-damage-ulimit");
    let limited = |args: &[&str]| -> Output {
        Command::new("sh")
            .arg("-c")
            .arg("ulimit -v 400000 && exec \"$@\"")
            .arg("sh")
            .args(args)
            .stdin(Stdio::null())
            .output()
            .unwrap()
    };
    let control = limited(&["python3", "-c", "bytearray(2 << 30)"]);
    assert!(
        !control.status.success(),
        "the address-space limit is not enforced"
    );
    let exe = env!("CARGO_BIN_EXE_symtrack");
    for (prefix, suffix) in pick {
        let spec = specs
            .iter()
            .find(|s| s.name.starts_with(prefix) && s.name.ends_with(suffix))
            .unwrap_or_else(|| panic!("no case {prefix}…{suffix}"));
        let name = &spec.name;
        let bag = put(&dir, &format!("{name}.mcap"), &spec.bytes(&bases));
        let bag = bag.to_str().unwrap();
        let out = dir.join(format!("{name}.rec.mcap"));
        for (what, o) in [
            ("replay", limited(&[exe, "replay", bag])),
            (
                "recover",
                limited(&[exe, "bag", "recover", bag, out.to_str().unwrap()]),
            ),
        ] {
            no_crash(&o, &format!("{name}: {what}")).unwrap();
            let (_, err) = text(&o);
            assert!(
                o.status.success() || (o.status.code() == Some(1) && err.lines().count() == 1),
                "{name}: {what}: {err}"
            );
            assert!(!err.contains("memory allocation"), "{name}: {what}: {err}");
        }
    }
}
