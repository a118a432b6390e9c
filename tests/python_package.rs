//! The Python package (python/, installed into the test virtualenv by scripts/test): its
//! `predict` equals `symtrack predict --json` bit for bit (file and dict parameters, with
//! overrides), bad input raises `SymtrackError` with one line, and `read_bag` decodes every
//! message of a replayed bag exactly as the Python `mcap` + `mcap-ros2-support` reader does
//! (an independent decoder). Plumbing evidence: the package must not change a number. The
//! checks are in tests/python/check_package.py. Needs `SYMTRACK_PYTHON` (scripts/test).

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
