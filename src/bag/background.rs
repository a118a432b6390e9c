//! A [`Recorder`] on its own thread, so disk I/O and compression never delay the node's
//! message handling. Writes are queued on an unbounded channel; the first error is kept,
//! reported by [`BackgroundRecorder::error`] and [`BackgroundRecorder::finish`], and stops
//! further writing (what is on disk stays readable, see [`Recorder`]).
//! [`BackgroundRecorder::start_folder`] records into a new rosbag2 folder and keeps its
//! `metadata.yaml` up to date, as the node does ([`super::rosbag2`]).

use super::rosbag2::{FolderMetadata, recording_folder};
use super::time::now_ns;
use super::{BagError, Recorder, RecorderConfig, RecordingSummary};
use crate::msgs::{QosProfile, TypeInfo};
use std::path::{Path, PathBuf};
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
    metadata_error: Arc<Mutex<Option<String>>>,
    folder: Option<PathBuf>,
    queued: u64,
}

impl BackgroundRecorder {
    /// Checks `cfg`, creates the directory and starts the thread.
    pub fn start(cfg: RecorderConfig) -> Result<BackgroundRecorder, BagError> {
        BackgroundRecorder::spawn(cfg, None)
    }

    /// Like [`BackgroundRecorder::start`], into a new rosbag2 folder under `cfg.dir`
    /// ([`recording_folder`]) whose `metadata.yaml` is rewritten after every rotation and at
    /// finish ([`FolderMetadata`]).
    pub fn start_folder(cfg: RecorderConfig) -> Result<BackgroundRecorder, BagError> {
        let cfg = recording_folder(&cfg, now_ns())?;
        let meta = FolderMetadata::new(&cfg.dir);
        BackgroundRecorder::spawn(cfg, Some(meta))
    }

    fn spawn(
        cfg: RecorderConfig,
        mut meta: Option<FolderMetadata>,
    ) -> Result<BackgroundRecorder, BagError> {
        let folder = meta.as_ref().map(|m| m.dir().to_path_buf());
        let mut rec = Recorder::new(cfg)?;
        let (tx, rx) = mpsc::channel::<Job>();
        let error = Arc::new(Mutex::new(None));
        let err = Arc::clone(&error);
        let metadata_error = Arc::new(Mutex::new(None));
        let meta_err = Arc::clone(&metadata_error);
        let mut update = move |closed: &[super::FileSummary]| {
            if let Some(m) = meta.as_mut()
                && let Err(e) = m.update(closed)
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
                    update(rec.closed_files());
                }
                let summary = rec.finish()?;
                update(&summary.files);
                Ok(summary)
            })
            .map_err(|e| BagError::Thread(format!("cannot start: {e}")))?;
        Ok(BackgroundRecorder {
            tx: Some(tx),
            thread: Some(thread),
            error,
            metadata_error,
            folder,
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

    /// The rosbag2 folder ([`BackgroundRecorder::start_folder`] only).
    pub fn folder(&self) -> Option<&Path> {
        self.folder.as_deref()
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
        if let Some(e) = self.error.lock().ok().and_then(|e| e.clone()) {
            return Err(BagError::Thread(format!(
                "recording stopped early: {e} ({} files finished)",
                summary.files.len()
            )));
        }
        match (self.metadata_error(), &self.folder) {
            (Some(why), Some(path)) => Err(BagError::Rosbag2 {
                path: path.clone(),
                why: format!(
                    "{why} ({} files finished; `symtrack bag metadata` rewrites it)",
                    summary.files.len()
                ),
            }),
            _ => Ok(summary),
        }
    }
}

impl Drop for BackgroundRecorder {
    fn drop(&mut self) {
        let _ = self.finish_inner();
    }
}
