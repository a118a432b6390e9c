//! Runs a test inside a private network namespace (loopback only), so DDS traffic never
//! leaves the test: the test re-executes its own binary under `unshare -n` (or `unshare -rn`
//! where unprivileged user namespaces are the only way), brings `lo` up with multicast
//! (RustDDS needs a multicast-capable interface to deliver its own samples) and asserts
//! that the inner run passed. Never skips: if no namespace can be made, the test fails.

use std::process::Command;

const INSIDE: &str = "SYMTRACK_IN_NETNS";

/// `true` inside the namespace (run the test body); `false` after the inner run passed.
pub fn enter(test_name: &str) -> bool {
    if std::env::var_os(INSIDE).is_some() {
        return true;
    }
    let exe = std::env::current_exe().expect("test binary path");
    let script = "ip link set lo up && ip link set lo multicast on && \
                  ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";
    let mut last_err = String::new();
    for flags in [&["-n"][..], &["-r", "-n"][..]] {
        let out = Command::new("unshare")
            .args(flags)
            .args(["sh", "-c", script])
            .arg(&exe)
            .args(["--exact", test_name, "--nocapture", "--test-threads=1"])
            .env(INSIDE, "1")
            .output();
        match out {
            Ok(o) => {
                let stdout = String::from_utf8_lossy(&o.stdout);
                let stderr = String::from_utf8_lossy(&o.stderr);
                let ran = stdout.contains("running 1 test");
                if ran || o.status.success() {
                    println!("{stdout}");
                    eprintln!("{stderr}");
                    assert!(
                        o.status.success() && stdout.contains("1 passed"),
                        "{test_name} failed inside the network namespace (unshare {flags:?})"
                    );
                    return false;
                }
                last_err = format!("unshare {flags:?}: {}{}", stdout, stderr);
            }
            Err(e) => last_err = format!("unshare {flags:?}: {e}"),
        }
    }
    panic!(
        "cannot run {test_name} in a private network namespace (needs `unshare` from util-linux, \
         `ip` from iproute2 and permission for network namespaces): {last_err}"
    );
}
