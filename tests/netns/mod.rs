//! Runs a test inside a private network namespace (loopback only), so DDS traffic never
//! leaves the test: the test re-executes its own binary under `unshare -n` (or `unshare -rn`
//! where unprivileged user namespaces are the only way), brings `lo` up with multicast
//! (RustDDS needs a multicast-capable interface to deliver its own samples) and asserts
//! that the inner run passed. Never skips: if no namespace can be made, the test fails.

use std::process::{Command, Stdio};
use std::time::Instant;

const INSIDE: &str = "SYMTRACK_IN_NETNS";
const SETUP: &str = r#"ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@""#;

/// `true` inside the namespace (run the test body); `false` after the inner run passed.
pub fn enter(test_name: &str) -> bool {
    if std::env::var_os(INSIDE).is_some() {
        return true;
    }
    let works = |flag: &str| {
        Command::new("unshare")
            .args([flag, "true"])
            .stdin(Stdio::null())
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let flag = ["-n", "-rn"].into_iter().find(|f| works(f)).unwrap_or_else(|| {
        panic!(
            "{test_name} needs a private network namespace (DDS must not reach any real network), \
             but neither `unshare -n true` nor `unshare -rn true` works here: run it as root or \
             enable unprivileged user namespaces; `unshare` is in util-linux, `ip` in iproute2"
        )
    });
    let exe = std::env::current_exe().expect("path of the test binary");
    let t = Instant::now();
    let out = Command::new("unshare")
        .args([flag, "sh", "-c", SETUP])
        .arg(&exe)
        .args(["--exact", test_name, "--nocapture", "--test-threads=1"])
        .env(INSIDE, "1")
        .stdin(Stdio::null())
        .output()
        .expect("running unshare");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!(
        "--- {test_name} in `unshare {flag}` ({:.1} s): stdout\n{stdout}--- stderr\n{stderr}---",
        t.elapsed().as_secs_f64()
    );
    assert!(
        out.status.success() && stdout.contains("1 passed"),
        "{test_name} failed inside the network namespace ({})",
        out.status
    );
    false
}
