//! Short version of the node load test (`scripts/node_load.py load`, which a soak runs for
//! ≥ 10 min): `symtrack node` in a private network namespace, fed by an Eclipse Cyclone DDS
//! publisher with 8 sensors × 25.6 kHz in blocks of 256 (800 blocks/s, reliable) for 20 s and
//! a passage every 10 s.
//!
//! Passes only if every block sent is in the node's bag exactly once (read with the Python
//! mcap indexed reader, CRCs checked, and with rosbags), RSS after warm-up (block retention
//! 4 s + 6 s) grows ≤ 10 % (the bound; the block buffer is then full and steady) and
//! every passage was evaluated. Evidence kind: system test against independent readers and an
//! independent DDS implementation. The script stops every process it starts.
#![cfg(feature = "node")]

use std::path::Path;
use std::process::Command;

#[test]
fn node_records_every_block_of_8_sensors_at_25_6_khz() {
    let python = std::env::var_os("SYMTRACK_PYTHON").unwrap_or_else(|| {
        panic!(
            "SYMTRACK_PYTHON is not set: this test runs a Python Cyclone DDS publisher (pip \
             cyclonedds, mcap, rosbags); run scripts/test (it creates .venv and sets it)"
        )
    });
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(python)
        .arg(root.join("scripts/node_load.py"))
        .args([
            "load",
            "--duration",
            "20",
            "--retention-s",
            "4",
            "--symtrack",
        ])
        .arg(env!("CARGO_BIN_EXE_symtrack"))
        .output()
        .expect("running scripts/node_load.py");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "node load test failed: {stdout}");
}
