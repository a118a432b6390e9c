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
