//! The pipeline on its own thread, so nothing it computes blocks the node's event loop.
//!
//! A track-state change makes the [`Pipeline`] prepare the new track (receptances, vehicle
//! condensation: tens of milliseconds). Running the pipeline here keeps the event loop
//! receiving, recording, ticking and answering signals meanwhile; messages that arrive during
//! a preparation wait in the (bounded) ingress queue and are processed in arrival order once it
//! is ready, so a passage is served with the track state valid at its start, exactly as a
//! replay of the node's bag serves it. For each message the worker reports how long it
//! waited behind a track preparation, so the node can state the delay beyond preparation.

use crate::monitor::{Emitted, MessageKind, MonitorSummary, Pipeline};
use crate::msgs::{RosMessage, TrackState, TrainPassage};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Instant;
use tokio::sync::mpsc as tmpsc;

/// Work for the pipeline, in event-loop order.
pub(crate) enum Job {
    /// One received message (CDR with its encapsulation header) at its recorded log time.
    Message {
        topic: String,
        type_name: &'static str,
        data: Vec<u8>,
        log_time_ns: u64,
        received: Instant,
    },
    /// A message that could not be decoded by the subscription.
    Undecodable,
    /// Diagnostics ticks due up to this time.
    Advance(u64),
    /// End of input at this time: pending passages, final diagnostics; the worker then stops.
    Finish(u64),
}

/// What one job produced.
pub(crate) struct Done {
    pub emitted: Vec<Emitted>,
    /// The job was a train passage: when it was received.
    pub passage_received: Option<Instant>,
    /// Time this job's message spent waiting behind track preparations (s).
    pub waited_for_preparation_s: f64,
    /// The job was a track state whose handling took this long (s): the preparation.
    pub track_prepared_s: Option<f64>,
    /// The summary, when bad-input counts changed or at a tick or finish.
    pub summary: Option<MonitorSummary>,
    /// The job was [`Job::Finish`].
    pub finished: bool,
}

/// Sending side of the worker.
pub(crate) struct Worker {
    tx: Option<mpsc::Sender<Job>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// The ingress queue's bound: messages received by the subscriptions and not yet processed by
/// the pipeline (in the event loop's channel or the worker's). Admission happens in the
/// subscription tasks, release when the pipeline took the message; a message that does not
/// fit is dropped there, before it is recorded, so the bag stays what the pipeline saw.
pub(crate) struct Ingress {
    max_messages: u64,
    max_bytes: u64,
    messages: AtomicU64,
    bytes: AtomicU64,
    pub dropped: AtomicU64,
    pub dropped_bytes: AtomicU64,
    pub peak_messages: AtomicU64,
}

impl Ingress {
    pub fn new(max_messages: u64, max_bytes: u64) -> Arc<Ingress> {
        Arc::new(Ingress {
            max_messages: max_messages.max(1),
            max_bytes: max_bytes.max(1),
            messages: AtomicU64::new(0),
            bytes: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            dropped_bytes: AtomicU64::new(0),
            peak_messages: AtomicU64::new(0),
        })
    }

    /// Takes a place for a message of `len` bytes, or counts it as dropped.
    pub fn admit(&self, len: usize) -> bool {
        let len = len as u64;
        let n = self.messages.load(Ordering::Relaxed);
        let b = self.bytes.load(Ordering::Relaxed);
        if n >= self.max_messages || b + len > self.max_bytes {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            self.dropped_bytes.fetch_add(len, Ordering::Relaxed);
            return false;
        }
        let n = self.messages.fetch_add(1, Ordering::Relaxed) + 1;
        self.bytes.fetch_add(len, Ordering::Relaxed);
        self.peak_messages.fetch_max(n, Ordering::Relaxed);
        true
    }

    /// Gives back the place of a message of `len` bytes.
    pub fn release(&self, len: usize) {
        self.messages.fetch_sub(1, Ordering::Relaxed);
        self.bytes.fetch_sub(len as u64, Ordering::Relaxed);
    }

    /// Messages dropped so far and their bytes.
    pub fn drops(&self) -> (u64, u64) {
        (
            self.dropped.load(Ordering::Relaxed),
            self.dropped_bytes.load(Ordering::Relaxed),
        )
    }
}

/// Preparation intervals kept to compute waits (a message waits behind at most a few).
const KEEP_PREPARATIONS: usize = 32;

impl Worker {
    /// Moves `pipeline` to a new thread; results arrive on `done`.
    pub fn start(
        mut pipeline: Pipeline,
        ingress: Arc<Ingress>,
        done: tmpsc::UnboundedSender<Done>,
    ) -> std::io::Result<Worker> {
        let (tx, rx) = mpsc::channel::<Job>();
        let thread = std::thread::Builder::new()
            .name("symtrack-pipeline".into())
            .spawn(move || {
                let mut preparations: VecDeque<(Instant, Instant)> = VecDeque::new();
                let mut bad_total = 0u64;
                for job in rx {
                    let mut d = Done {
                        emitted: Vec::new(),
                        passage_received: None,
                        waited_for_preparation_s: 0.0,
                        track_prepared_s: None,
                        summary: None,
                        finished: false,
                    };
                    let mut tick = false;
                    match job {
                        Job::Message {
                            topic,
                            type_name,
                            data,
                            log_time_ns,
                            received,
                        } => {
                            ingress.release(data.len());
                            d.waited_for_preparation_s = overlap_s(&preparations, received);
                            let t0 = Instant::now();
                            let (kind, out) =
                                pipeline.message(&topic, type_name, &data, log_time_ns);
                            let t1 = Instant::now();
                            if kind == MessageKind::Input {
                                if type_name == TrackState::TYPE_NAME {
                                    d.track_prepared_s = Some((t1 - t0).as_secs_f64());
                                    preparations.push_back((t0, t1));
                                    if preparations.len() > KEEP_PREPARATIONS {
                                        preparations.pop_front();
                                    }
                                } else if type_name == TrainPassage::TYPE_NAME {
                                    d.passage_received = Some(received);
                                }
                            }
                            d.emitted = out;
                        }
                        Job::Undecodable => pipeline.count_undecodable(),
                        Job::Advance(now) => {
                            d.emitted = pipeline.advance(now);
                            tick = !d.emitted.is_empty();
                        }
                        Job::Finish(now) => {
                            d.emitted = pipeline.finish(now);
                            d.finished = true;
                        }
                    }
                    let s = pipeline.monitor().summary();
                    let bad: u64 = s.bad.values().sum();
                    if bad != bad_total || tick || d.finished {
                        bad_total = bad;
                        d.summary = Some(s);
                    }
                    let finished = d.finished;
                    if done.send(d).is_err() || finished {
                        break;
                    }
                }
            })?;
        Ok(Worker {
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    /// Queues a job; `false` if the worker is gone.
    pub fn send(&self, job: Job) -> bool {
        self.tx.as_ref().is_some_and(|tx| tx.send(job).is_ok())
    }

    /// Waits for the thread to end (after [`Job::Finish`]).
    pub fn join(mut self) {
        drop(self.tx.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Seconds of `preparations` that ran after `since` (what a message received at `since`
/// waited behind before its own turn).
fn overlap_s(preparations: &VecDeque<(Instant, Instant)>, since: Instant) -> f64 {
    preparations
        .iter()
        .filter(|(_, end)| *end > since)
        .map(|(start, end)| (*end - (*start).max(since)).as_secs_f64())
        .sum()
}
