//! The node's recorder: a [`Recorder`] on its own thread behind a queue bounded in bytes, so
//! a slow or stalled disk costs counted, reported drops instead of unbounded memory.
//!
//! [`crate::bag::BackgroundRecorder`] (used by `replay --out`/`simulate`, which can wait for
//! the disk) queues without limit; the live node cannot wait for the disk and must not grow
//! without bound, so it records through this queue instead. Topic declarations and flushes
//! are never dropped (they are tiny); a message whose bytes would take the queue past its
//! limit is dropped and counted.
//!
//! Each run records into its own rosbag2 folder ([`crate::bag::recording_folder`]:
//! `<dir>/<prefix>_<UTC stamp>/<folder>_<n>.mcap`) whose `metadata.yaml` the recording thread
//! rewrites after every rotation and at finish ([`crate::bag::FolderMetadata`]); it lists the
//! closed files only, so it exists from the first rotation (or the end of the run) on, and a
//! file cut short by a crash stays out of it until `symtrack bag recover` has saved it.

use super::error::NodeError;
use crate::bag::{
    FolderMetadata, Recorder, RecorderConfig, RecordingSummary, now_ns, recording_folder,
};
use crate::msgs::{QosProfile, TypeInfo};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Bytes a queued message is charged besides its payload (topic, type, times, the job).
const JOB_OVERHEAD_BYTES: u64 = 128;

enum Job {
    Topic(String, TypeInfo, Vec<QosProfile>),
    Write {
        topic: String,
        info: TypeInfo,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: Vec<u8>,
    },
    Flush,
}

/// Handle of the node's recording thread.
pub struct BoundedRecorder {
    tx: Option<mpsc::Sender<Job>>,
    thread: Option<JoinHandle<Result<RecordingSummary, crate::bag::BagError>>>,
    error: Arc<Mutex<Option<String>>>,
    metadata_error: Arc<Mutex<Option<String>>>,
    folder: std::path::PathBuf,
    queued_bytes: Arc<AtomicU64>,
    max_queued_bytes: u64,
    dropped: u64,
    dropped_bytes: u64,
    peak_queued_bytes: u64,
}

impl BoundedRecorder {
    /// Checks `cfg`, creates this run's folder under `cfg.dir` (see the module doc) and starts
    /// the thread; at most `max_queued_bytes` (≥ 1) of messages wait for the disk.
    pub fn start(cfg: RecorderConfig, max_queued_bytes: u64) -> Result<BoundedRecorder, NodeError> {
        let cfg = recording_folder(&cfg, now_ns())?;
        let folder = cfg.dir.clone();
        let mut meta = FolderMetadata::new(&folder);
        let mut rec = Recorder::new(cfg)?;
        let (tx, rx) = mpsc::channel::<Job>();
        let error = Arc::new(Mutex::new(None));
        let metadata_error = Arc::new(Mutex::new(None));
        let queued_bytes = Arc::new(AtomicU64::new(0));
        let (err, queued) = (Arc::clone(&error), Arc::clone(&queued_bytes));
        let meta_err = Arc::clone(&metadata_error);
        let keep_meta_error = move |r: Result<(), crate::bag::BagError>| {
            if let Err(e) = r
                && let Ok(mut slot) = meta_err.lock()
            {
                slot.get_or_insert(e.to_string());
            }
        };
        let thread = std::thread::Builder::new()
            .name("symtrack-recorder".into())
            .spawn(move || {
                let mut failed = false;
                for job in rx {
                    let r = match job {
                        Job::Topic(t, info, qos) if !failed => rec.add_topic(&t, &info, &qos),
                        Job::Write {
                            topic,
                            info,
                            log_time_ns,
                            publish_time_ns,
                            data,
                        } => {
                            let r = if failed {
                                Ok(())
                            } else {
                                rec.write(&topic, &info, log_time_ns, publish_time_ns, &data)
                            };
                            queued.fetch_sub(charge(&data), Ordering::Relaxed);
                            r
                        }
                        Job::Flush if !failed => rec.flush(),
                        _ => Ok(()),
                    };
                    if let Err(e) = r {
                        failed = true;
                        if let Ok(mut slot) = err.lock() {
                            slot.get_or_insert(e.to_string());
                        }
                    }
                    // A rotation closed a file: describe it in metadata.yaml now.
                    keep_meta_error(meta.update(rec.closed_files()));
                }
                let summary = rec.finish()?;
                keep_meta_error(meta.update(&summary.files));
                Ok(summary)
            })
            .map_err(|e| NodeError::Os {
                what: "recorder thread",
                source: e,
            })?;
        Ok(BoundedRecorder {
            tx: Some(tx),
            thread: Some(thread),
            error,
            metadata_error,
            folder,
            queued_bytes,
            max_queued_bytes: max_queued_bytes.max(1),
            dropped: 0,
            dropped_bytes: 0,
            peak_queued_bytes: 0,
        })
    }

    fn send(&mut self, job: Job) {
        if let Some(tx) = &self.tx
            && tx.send(job).is_err()
            && let Ok(mut slot) = self.error.lock()
        {
            slot.get_or_insert("recorder thread ended".into());
        }
    }

    /// Declares a topic with its offered QoS (see [`Recorder::add_topic`]).
    pub fn add_topic(&mut self, topic: &str, info: &TypeInfo, qos: &[QosProfile]) {
        self.send(Job::Topic(topic.to_string(), info.clone(), qos.to_vec()));
    }

    /// Queues one message (see [`Recorder::write`]), or drops and counts it when the queue
    /// holds `max_queued_bytes` already. Returns whether it was queued.
    pub fn write(
        &mut self,
        topic: &str,
        info: &TypeInfo,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: Vec<u8>,
    ) -> bool {
        let c = charge(&data);
        let now = self.queued_bytes.load(Ordering::Relaxed);
        if now + c > self.max_queued_bytes {
            self.dropped += 1;
            self.dropped_bytes += data.len() as u64;
            return false;
        }
        let after = self.queued_bytes.fetch_add(c, Ordering::Relaxed) + c;
        self.peak_queued_bytes = self.peak_queued_bytes.max(after);
        self.send(Job::Write {
            topic: topic.to_string(),
            info: info.clone(),
            log_time_ns,
            publish_time_ns,
            data,
        });
        true
    }

    /// Closes the open chunk and hands it to the OS (call from a timer).
    pub fn flush(&mut self) {
        self.send(Job::Flush);
    }

    /// Messages dropped because the queue was full, and their payload bytes.
    pub fn dropped(&self) -> (u64, u64) {
        (self.dropped, self.dropped_bytes)
    }

    /// Largest number of bytes that waited for the disk so far.
    pub fn peak_queued_bytes(&self) -> u64 {
        self.peak_queued_bytes
    }

    /// This run's rosbag2 folder.
    pub fn folder(&self) -> &std::path::Path {
        &self.folder
    }

    /// The first recording error, if any (else the first `metadata.yaml` error).
    pub fn error(&self) -> Option<String> {
        self.error
            .lock()
            .ok()
            .and_then(|e| e.clone())
            .or_else(|| self.metadata_error())
    }

    fn metadata_error(&self) -> Option<String> {
        self.metadata_error
            .lock()
            .ok()
            .and_then(|e| e.clone())
            .map(|e| format!("metadata.yaml not updated: {e}"))
    }

    /// Writes everything queued, finishes the file and returns what was written.
    pub fn finish(mut self) -> Result<RecordingSummary, String> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<RecordingSummary, String> {
        drop(self.tx.take());
        let Some(t) = self.thread.take() else {
            return Ok(RecordingSummary::default());
        };
        let summary = t
            .join()
            .map_err(|_| "recorder thread panicked".to_string())?
            .map_err(|e| e.to_string())?;
        if let Some(e) = self.error.lock().ok().and_then(|e| e.clone()) {
            return Err(format!(
                "recording stopped early: {e} ({} files finished)",
                summary.files.len()
            ));
        }
        match self.metadata_error() {
            Some(e) => Err(format!(
                "{e} ({} files finished; `symtrack bag metadata {}` rewrites it)",
                summary.files.len(),
                self.folder.display()
            )),
            None => Ok(summary),
        }
    }
}

impl Drop for BoundedRecorder {
    fn drop(&mut self) {
        let _ = self.finish_inner();
    }
}

fn charge(data: &[u8]) -> u64 {
    data.len() as u64 + JOB_OVERHEAD_BYTES
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{RosMessage, TrackState};

    /// A queue of 1 KiB cannot hold a 4 KiB message: it is dropped and counted, a small one
    /// is recorded (plumbing: the limit is a constant chosen here, not derived from the code).
    #[test]
    fn a_message_larger_than_the_queue_is_dropped_and_counted() {
        let dir = std::env::temp_dir().join(format!("symtrack-boundedrec-{}", std::process::id()));
        let mut r = BoundedRecorder::start(RecorderConfig::new(&dir, "t"), 1024).unwrap();
        let info = TrackState::type_info();
        assert!(!r.write("/big", info, 1, 1, vec![0u8; 4096]));
        assert!(r.write("/small", info, 2, 2, vec![0, 1, 0, 0, 1, 0, 0, 0]));
        assert_eq!(r.dropped(), (1, 4096));
        let s = r.finish().unwrap();
        assert_eq!(s.message_count(), 1);
        std::fs::remove_dir_all(&dir).ok();
    }
}
