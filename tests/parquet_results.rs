//! `symtrack replay --parquet`: the fleet tables read back by pyarrow and DuckDB equal the
//! JSON report of the same replay, cell by cell (tests/python/check_parquet.py lists every
//! check). Needs `SYMTRACK_PYTHON` with pyarrow and duckdb (scripts/test sets it up).
#![cfg(feature = "parquet")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .current_dir(repo())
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
        .join(format!("parquet-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The Python interpreter with the packages of scripts/requirements-test.txt. The test fails
/// (it is not skipped) without it: run it through scripts/test.
fn python() -> PathBuf {
    match std::env::var_os("SYMTRACK_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => panic!(
            "SYMTRACK_PYTHON is not set: this test reads Parquet with pyarrow and DuckDB; \
             run scripts/test (it creates .venv and sets SYMTRACK_PYTHON)"
        ),
    }
}

/// Replays `bag` with `--report DIR/report.json --parquet DIR`.
fn replay_into(bag: &Path, dir: &Path) {
    let report = dir.join("report.json");
    let out = ok(&run(&[
        "replay",
        s(bag),
        "--report",
        s(&report),
        "--parquet",
        s(dir),
    ]));
    assert!(out.contains("passages: 6 received, 6 evaluated"), "{out}");
}

/// Kind of evidence: plumbing plus an independent reader. The bundled demo bag is replayed
/// twice — from bags/demo.mcap and from a copy under another path — into two folders, one
/// of them twice (the second run must replace its tables). The Python script then checks,
/// with pyarrow, every cell of both tables against the JSON report of the same replay
/// (floats exactly: both are written from the same f64, and serde_json's shortest
/// round-trip text parses back to the same double), row counts (6 passages, 6 × 2 sensors ×
/// bands), the units of every physical column and the schema version; and with one DuckDB
/// query over `runs/*/…` it checks per (replay, passage, sensor) band counts, flagged counts
/// (against the monitor's own `n_flagged`) and extreme ratios, and that the timestamp
/// columns are the ns columns. The demo bag has two faulted passages, so flags are
/// exercised (the script fails if no band is flagged).
#[test]
fn tables_equal_the_json_report_in_pyarrow_and_duckdb() {
    let root = tmp("runs");
    let runs = root.join("runs");
    let (a, b) = (runs.join("a"), runs.join("b"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    let copy = root.join("copy of demo.mcap");
    std::fs::copy(repo().join("bags/demo.mcap"), &copy).unwrap();

    replay_into(Path::new("bags/demo.mcap"), &a);
    replay_into(Path::new("bags/demo.mcap"), &a); // replaces the tables
    replay_into(&copy, &b);
    for d in [&a, &b] {
        let mut names: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            ["bands.parquet", "passages.parquet", "report.json"],
            "{} holds only the tables and the report (no temporary files)",
            d.display()
        );
    }

    let script = repo().join("tests/python/check_parquet.py");
    let o = Command::new(python())
        .arg(&script)
        .arg(&runs)
        .output()
        .expect("run the Python checker");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "check_parquet.py failed:\n{text}");
    assert!(
        text.contains("a: 6 passages, 360 bands equal to the report")
            && text.contains("b: 6 passages, 360 bands equal to the report")
            && text.contains("duckdb over 2 folders: 24 (replay, passage, sensor) groups"),
        "{text}"
    );
}

/// Kind of evidence: bad input. `--parquet` naming an existing regular file cannot become a
/// folder: the replay fails with one line naming the path, not a panic, and leaves the file
/// as it was.
#[test]
fn parquet_into_a_file_is_a_clear_error() {
    let dir = tmp("file");
    let file = dir.join("not-a-folder");
    std::fs::write(&file, b"keep").unwrap();
    let o = run(&["replay", "bags/demo.mcap", "--parquet", s(&file)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let line = err
        .lines()
        .find(|l| l.contains("--parquet"))
        .unwrap_or_else(|| panic!("no --parquet error line:\n{err}"));
    assert!(line.contains("not-a-folder"), "{line}");
    assert_eq!(std::fs::read(&file).unwrap(), b"keep");
}
