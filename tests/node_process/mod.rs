//! A `symtrack node` child process for the DDS tests: stderr collected line by line, stopped
//! with a signal, killed on every path out of the test.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

pub struct NodeProcess {
    child: Child,
    stderr: Receiver<String>,
    pub log: Vec<String>,
}

impl NodeProcess {
    /// `symtrack node ARGS…` in the crate directory.
    pub fn start(args: &[String]) -> NodeProcess {
        let mut child = Command::new(env!("CARGO_BIN_EXE_symtrack"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .arg("node")
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start symtrack node");
        let err = child.stderr.take().expect("stderr");
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        NodeProcess {
            child,
            stderr: rx,
            log: Vec::new(),
        }
    }

    /// Waits for a stderr line containing `needle`.
    pub fn wait_for_line(&mut self, needle: &str, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            match self.stderr.recv_timeout(Duration::from_millis(100)) {
                Ok(l) => {
                    let hit = l.contains(needle);
                    self.log.push(l);
                    if hit {
                        return true;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(_) => return false,
            }
        }
        false
    }

    /// Sends `signal` (`INT`, `TERM`), then the exit status (None: killed after 20 s) and the
    /// whole stderr.
    pub fn stop(&mut self, signal: &str) -> (Option<i32>, Vec<String>) {
        let _ = Command::new("kill")
            .args([&format!("-{signal}"), &self.child.id().to_string()])
            .status();
        let end = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Ok(Some(s)) = self.child.try_wait() {
                break s.code();
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                break None;
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        while let Ok(l) = self.stderr.recv_timeout(Duration::from_millis(300)) {
            self.log.push(l);
        }
        (status, self.log.clone())
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The node records each run into its own rosbag2 folder under `--record-dir`
/// (`<prefix>_<UTC stamp>/`, with a metadata.yaml): the one folder of this run.
#[allow(dead_code)] // not every test binary that includes this module records
pub fn run_folder(record_dir: &std::path::Path) -> std::path::PathBuf {
    let mut runs: Vec<std::path::PathBuf> = std::fs::read_dir(record_dir)
        .expect("record dir")
        .map(|e| e.expect("record dir entry").path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(
        runs.len(),
        1,
        "one run folder in {}: {runs:?}",
        record_dir.display()
    );
    let run = runs.pop().unwrap();
    assert!(
        run.join("metadata.yaml").is_file(),
        "no metadata.yaml in {}",
        run.display()
    );
    run
}
