//! A [`Recorder`] on its own thread, so disk I/O and compression never delay the node's
//! message handling. Writes are queued on an unbounded channel; the first error is kept,
//! reported by [`BackgroundRecorder::error`] and [`BackgroundRecorder::finish`], and stops
//! further writing (what is on disk stays readable, see [`Recorder`]).

use super::{BagError, Recorder, RecorderConfig, RecordingSummary};
use crate::msgs::{QosProfile, TypeInfo};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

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

/// Handle of the recording thread. Dropping it without [`BackgroundRecorder::finish`] still
/// finishes the file (errors are then lost).
pub struct BackgroundRecorder {
    tx: Option<mpsc::Sender<Job>>,
    thread: Option<JoinHandle<Result<RecordingSummary, BagError>>>,
    error: Arc<Mutex<Option<String>>>,
    queued: u64,
}

impl BackgroundRecorder {
    /// Checks `cfg`, creates the directory and starts the thread.
    pub fn start(cfg: RecorderConfig) -> Result<BackgroundRecorder, BagError> {
        let mut rec = Recorder::new(cfg)?;
        let (tx, rx) = mpsc::channel::<Job>();
        let error = Arc::new(Mutex::new(None));
        let err = Arc::clone(&error);
        let thread = std::thread::Builder::new()
            .name("symtrack-recorder".into())
            .spawn(move || {
                let mut failed = false;
                for job in rx {
                    if failed {
                        continue;
                    }
                    let r = match job {
                        Job::Topic(t, info, qos) => rec.add_topic(&t, &info, &qos),
                        Job::Write {
                            topic,
                            info,
                            log_time_ns,
                            publish_time_ns,
                            data,
                        } => rec.write(&topic, &info, log_time_ns, publish_time_ns, &data),
                        Job::Flush => rec.flush(),
                    };
                    if let Err(e) = r {
                        failed = true;
                        if let Ok(mut slot) = err.lock() {
                            slot.get_or_insert(e.to_string());
                        }
                    }
                }
                rec.finish()
            })
            .map_err(|e| BagError::Thread(format!("cannot start: {e}")))?;
        Ok(BackgroundRecorder {
            tx: Some(tx),
            thread: Some(thread),
            error,
            queued: 0,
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

    /// Queues one message (see [`Recorder::write`]).
    pub fn write(
        &mut self,
        topic: &str,
        info: &TypeInfo,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: Vec<u8>,
    ) {
        self.queued += 1;
        self.send(Job::Write {
            topic: topic.to_string(),
            info: info.clone(),
            log_time_ns,
            publish_time_ns,
            data,
        });
    }

    /// Closes the open chunk and hands it to the OS (call from a timer).
    pub fn flush(&mut self) {
        self.send(Job::Flush);
    }

    /// Messages queued so far.
    pub fn queued(&self) -> u64 {
        self.queued
    }

    /// The first recording error, if any.
    pub fn error(&self) -> Option<String> {
        self.error.lock().ok().and_then(|e| e.clone())
    }

    /// Writes everything queued, finishes the file and returns what was written.
    pub fn finish(mut self) -> Result<RecordingSummary, BagError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<RecordingSummary, BagError> {
        drop(self.tx.take());
        let Some(t) = self.thread.take() else {
            return Ok(RecordingSummary::default());
        };
        let summary = t
            .join()
            .map_err(|_| BagError::Thread("panicked".into()))??;
        match self.error() {
            Some(e) => Err(BagError::Thread(format!(
                "recording stopped early: {e} ({} files finished)",
                summary.files.len()
            ))),
            None => Ok(summary),
        }
    }
}

impl Drop for BackgroundRecorder {
    fn drop(&mut self) {
        let _ = self.finish_inner();
    }
}
