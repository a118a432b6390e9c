//! The Python package (python/, installed into the test virtualenv by scripts/test): its
//! `predict`, `modes`, `wayside`, `check` (synthetic and CSV record) and `replay` (an intact
//! and a cut-short bag) equal `symtrack predict --json`, `modes --json`, `predict --wayside
//! --json`, `check --json` and `replay --report` bit for bit (same keys; every float compared
//! by its bits after the JSON round trip, no tolerance: the package must not change a
//! number), `replay`'s warnings are the CLI's warning lines, bad input raises `SymtrackError`
//! with the CLI's one line, and `read_bag` decodes every message of a replayed bag exactly as
//! the Python `mcap` + `mcap-ros2-support` reader does (an independent decoder). Plumbing
//! evidence except `read_bag` (independent decoder). The checks are in
//! tests/python/check_package.py. Needs `SYMTRACK_PYTHON` (scripts/test).

#[path = "bag_common.rs"]
mod bag_common;

use bag_common::{fresh_dir, python, repo};
use std::process::Command;

#[test]
fn python_package_matches_the_cli() {
    let work = fresh_dir("python-package");
    let out = Command::new(python())
        .arg(repo().join("tests/python/check_package.py"))
        .arg(env!("CARGO_BIN_EXE_symtrack"))
        .arg(repo())
        .arg(&work)
        .output()
        .expect("run the test virtualenv's python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "python package checks failed (is the package installed? scripts/test runs \
         `pip install ./python`):\n{stdout}\n{stderr}"
    );
    assert!(stdout.starts_with("ok:"), "{stdout}");
}
