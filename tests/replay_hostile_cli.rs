//! `symtrack replay` options that used to panic or be ignored (issue 9): `--rate` outside
//! [0.001, 1e6] (1e-300 overflowed a Duration), and `--out`, which always wrote zstd chunks
//! whatever `node.recording.compression` said.

use std::path::PathBuf;
use std::process::{Command, Output};
use symtrack::bag::BagReader;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run symtrack")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("replay-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every absurd rate is a usage error (exit 2) with one line naming `--rate`, before any
/// bag is read or DDS started; no panic.
#[test]
fn absurd_rates_are_one_line_usage_errors() {
    for bad in [
        "1e-300", "1e-4", "2e6", "1e300", "nan", "inf", "-inf", "-1", "0",
    ] {
        let o = run(&["replay", "bags/demo.mcap", &format!("--rate={bad}")]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "--rate {bad}: {err}");
        assert!(err.contains("--rate") && !err.contains("panicked"), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}

/// The chunk compression of every chunk index in the `--out` file (MCAP summary, read with
/// the mcap crate, independent of our reader), and the messages read back equal in number
/// to those of the default (zstd) output.
fn chunk_compressions(path: &std::path::Path) -> Vec<String> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|c| c.compression.clone())
        .collect()
}

/// `--out` honours `node.recording.compression` (none, lz4; zstd by default) and the files
/// hold the same messages.
#[test]
fn out_honours_the_recording_compression() {
    let dir = tmp("out");
    let paper =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")).unwrap();
    let mut counts = Vec::new();
    for (setting, expected) in [(None, "zstd"), (Some("none"), ""), (Some("lz4"), "lz4")] {
        let params = dir.join(format!("{expected}.yaml"));
        let text = match setting {
            Some(c) => format!("{paper}\n    node:\n      recording:\n        compression: {c}\n"),
            None => paper.clone(),
        };
        std::fs::write(&params, text).unwrap();
        let out = dir.join(format!("out-{expected}.mcap"));
        let o = run(&[
            "replay",
            "bags/demo.mcap",
            "--params",
            params.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let c = chunk_compressions(&out);
        assert!(!c.is_empty());
        assert!(c.iter().all(|c| c == expected), "{setting:?}: {c:?}");
        counts.push(BagReader::open([&out]).unwrap().count());
    }
    assert!(
        counts[0] > 1356 && counts.iter().all(|&n| n == counts[0]),
        "{counts:?}"
    );
}
