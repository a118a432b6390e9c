//! Streaming Welch estimation from blocks of samples, with gap detection.
//!
//! Blocks may have any size. Memory is bounded: one segment buffer of `N`
//! samples, one FFT buffer, the periodogram sums and at most
//! [`MAX_GAP_EVENTS`] recorded gap events (later ones are only counted). A
//! segment is transformed as soon as it completes; after it, only the `N − hop`
//! overlapping samples are kept. Pushing the same contiguous samples in any
//! block partition gives a bit-identical estimate to the batch [`welch`]
//! function (which is implemented on top of this type).
//!
//! Gaps — a sequence number that skips, a start time that jumps by more than
//! half a sample period, or non-finite samples — end the current contiguous
//! run: the partial segment is discarded and segments never straddle a gap.
//!
//! [`welch`]: super::welch::welch

use serde::Serialize;

use super::error::SpectraError;
use super::quality::{QualityConfig, QualityTracker, first_non_finite};
use super::welch::{SegmentAccumulator, WelchConfig, WelchEstimate, assemble, check_sample_rate};

/// Gap events kept in memory; further gaps are counted in
/// [`WelchStream::n_gaps`] only.
pub const MAX_GAP_EVENTS: usize = 1024;

/// Per-block metadata; both fields optional.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BlockMeta {
    /// Sequence number; consecutive blocks must increase by exactly 1.
    pub seq: Option<u64>,
    /// Time of the block's first sample (s); must equal the previous block's
    /// start plus its length / f_s within half a sample period.
    pub start_time_s: Option<f64>,
}

/// Why contiguity was broken.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum GapReason {
    /// Sequence numbers `expected_seq .. got_seq` are missing.
    MissingBlocks {
        /// Sequence number that was expected.
        expected_seq: u64,
        /// Sequence number received.
        got_seq: u64,
    },
    /// The block starts later than expected.
    TimeJump {
        /// Expected start time (s).
        expected_s: f64,
        /// Actual start time (s).
        got_s: f64,
        /// `round((got − expected)·f_s)`: estimated missing samples.
        missing_samples: u64,
    },
    /// Non-finite samples (NaN, ±inf) were dropped.
    NonFiniteSamples {
        /// Consecutive bad samples.
        count: u64,
    },
}

/// A detected gap.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gap {
    /// Index (over received samples, bad ones included) of the first sample
    /// after which contiguity was broken.
    pub at_sample: u64,
    /// Reason.
    pub reason: GapReason,
}

/// What happened to one pushed block.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BlockReport {
    /// Segments completed (and transformed) during this block.
    pub segments_completed: usize,
    /// Gaps detected at or inside this block.
    pub gaps: Vec<Gap>,
}

/// Streaming Welch estimator; see the module docs.
#[derive(Clone)]
pub struct WelchStream {
    sample_rate_hz: f64,
    config: WelchConfig,
    quality_config: QualityConfig,
    acc: SegmentAccumulator,
    seg_buf: Vec<f64>,
    hop: usize,
    quality: QualityTracker,
    gaps: Vec<Gap>,
    n_gaps: u64,
    /// Segments per contiguous run; the last entry is the current run.
    runs: Vec<usize>,
    /// Received samples (valid and non-finite).
    samples_received: u64,
    run_len: u64,
    longest_run: u64,
    last_seq: Option<u64>,
    next_time_s: Option<f64>,
}

impl std::fmt::Debug for WelchStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WelchStream")
            .field("sample_rate_hz", &self.sample_rate_hz)
            .field("config", &self.config)
            .field("n_segments", &self.acc.n_segments())
            .field("samples_received", &self.samples_received)
            .field("n_gaps", &self.n_gaps)
            .finish()
    }
}

impl WelchStream {
    /// New estimator at `sample_rate_hz` (finite, > 0).
    pub fn new(
        sample_rate_hz: f64,
        config: WelchConfig,
        quality: QualityConfig,
    ) -> Result<Self, SpectraError> {
        check_sample_rate(sample_rate_hz)?;
        config.validate()?;
        quality.validate()?;
        Ok(WelchStream {
            sample_rate_hz,
            acc: SegmentAccumulator::new(&config),
            seg_buf: Vec::with_capacity(config.segment_len),
            hop: config.hop_len(),
            quality: QualityTracker::new(&quality),
            quality_config: quality,
            config,
            gaps: Vec::new(),
            n_gaps: 0,
            runs: vec![0],
            samples_received: 0,
            run_len: 0,
            longest_run: 0,
            last_seq: None,
            next_time_s: None,
        })
    }

    /// Segments completed so far.
    pub fn n_segments(&self) -> usize {
        self.acc.n_segments()
    }

    /// Samples received so far (including dropped non-finite ones).
    pub fn samples_received(&self) -> u64 {
        self.samples_received
    }

    /// Recorded gap events (at most [`MAX_GAP_EVENTS`]).
    pub fn gaps(&self) -> &[Gap] {
        &self.gaps
    }

    /// Total gaps detected, including those not recorded.
    pub fn n_gaps(&self) -> u64 {
        self.n_gaps
    }

    /// Push a block known to follow the previous one without a gap.
    pub fn push(&mut self, samples: &[f64]) -> BlockReport {
        let mut report = BlockReport::default();
        self.ingest(samples, &mut report);
        report
    }

    /// Push a block with sequence number and/or start time. A block whose
    /// sequence number does not increase, or that starts more than half a
    /// sample before the end of the previous block, is rejected with an error
    /// and leaves the state unchanged.
    pub fn push_block(
        &mut self,
        samples: &[f64],
        meta: BlockMeta,
    ) -> Result<BlockReport, SpectraError> {
        let mut report = BlockReport::default();
        let mut gap = None;
        if let Some(t) = meta.start_time_s
            && !t.is_finite()
        {
            return Err(SpectraError::NonFiniteTimestamp { value: t });
        }
        if let (Some(seq), Some(prev)) = (meta.seq, self.last_seq) {
            if seq <= prev {
                return Err(SpectraError::SequenceNotIncreasing {
                    previous: prev,
                    got: seq,
                });
            }
            if seq > prev + 1 {
                gap = Some(GapReason::MissingBlocks {
                    expected_seq: prev + 1,
                    got_seq: seq,
                });
            }
        }
        if let (Some(t), Some(expected)) = (meta.start_time_s, self.next_time_s) {
            let half = 0.5 / self.sample_rate_hz;
            if t < expected - half {
                return Err(SpectraError::TimeWentBackwards {
                    expected_s: expected,
                    got_s: t,
                });
            }
            if t > expected + half && gap.is_none() {
                let missing = ((t - expected) * self.sample_rate_hz).round() as u64;
                gap = Some(GapReason::TimeJump {
                    expected_s: expected,
                    got_s: t,
                    missing_samples: missing,
                });
            }
        }
        if let Some(reason) = gap {
            self.break_contiguity(reason, 0, &mut report);
        }
        if meta.seq.is_some() {
            self.last_seq = meta.seq;
        }
        if let Some(t) = meta.start_time_s {
            // Re-anchor on the reported time so that sub-half-sample jitter
            // does not accumulate into a false gap.
            self.next_time_s = Some(t + samples.len() as f64 / self.sample_rate_hz);
        } else if let Some(next) = self.next_time_s.as_mut() {
            *next += samples.len() as f64 / self.sample_rate_hz;
        }
        self.ingest(samples, &mut report);
        Ok(report)
    }

    /// Split at non-finite samples and feed the finite stretches.
    fn ingest(&mut self, samples: &[f64], report: &mut BlockReport) {
        let mut rest = samples;
        while !rest.is_empty() {
            let good = first_non_finite(rest).unwrap_or(rest.len());
            self.feed_contiguous(&rest[..good], report);
            rest = &rest[good..];
            if !rest.is_empty() {
                let bad = rest
                    .iter()
                    .position(|v| v.is_finite())
                    .unwrap_or(rest.len());
                self.break_contiguity(
                    GapReason::NonFiniteSamples { count: bad as u64 },
                    bad as u64,
                    report,
                );
                rest = &rest[bad..];
            }
        }
    }

    fn feed_contiguous(&mut self, mut x: &[f64], report: &mut BlockReport) {
        self.quality.feed(x, self.samples_received);
        self.samples_received += x.len() as u64;
        self.run_len += x.len() as u64;
        self.longest_run = self.longest_run.max(self.run_len);
        let (n, hop) = (self.config.segment_len, self.hop);
        while !x.is_empty() {
            if self.seg_buf.is_empty() && x.len() >= n {
                // Whole segments inside the block: transform them in place,
                // buffer only the tail that starts the next segment.
                let mut start = 0;
                while start + n <= x.len() {
                    self.acc.add_segment(&x[start..start + n]);
                    start += hop;
                }
                let done = start / hop;
                *self.runs.last_mut().expect("runs is never empty") += done;
                report.segments_completed += done;
                self.seg_buf.extend_from_slice(&x[start..]);
                break;
            }
            let take = (n - self.seg_buf.len()).min(x.len());
            self.seg_buf.extend_from_slice(&x[..take]);
            if self.seg_buf.len() == n {
                self.acc.add_segment(&self.seg_buf);
                *self.runs.last_mut().expect("runs is never empty") += 1;
                report.segments_completed += 1;
                if take >= n - hop {
                    // The next segment starts inside this block, at
                    // take − (n − hop): continue from there without copying.
                    self.seg_buf.clear();
                    x = &x[take - (n - hop)..];
                    continue;
                }
                self.seg_buf.drain(..hop);
            }
            x = &x[take..];
        }
    }

    fn break_contiguity(&mut self, reason: GapReason, n_bad: u64, report: &mut BlockReport) {
        let gap = Gap {
            at_sample: self.samples_received,
            reason,
        };
        self.samples_received += n_bad;
        self.quality.break_run(n_bad);
        self.seg_buf.clear();
        self.run_len = 0;
        if *self.runs.last().expect("runs is never empty") > 0 {
            self.runs.push(0);
        }
        self.n_gaps += 1;
        if self.gaps.len() < MAX_GAP_EVENTS {
            self.gaps.push(gap);
        }
        report.gaps.push(gap);
    }

    /// Estimate from the segments completed so far (the stream can continue).
    pub fn estimate(&self) -> Result<WelchEstimate, SpectraError> {
        let quality = self.quality.report();
        if quality.n_valid_samples > 0 && quality.max_abs == 0.0 {
            return Err(SpectraError::AllZero {
                len: quality.n_valid_samples,
            });
        }
        if let (true, Some(c)) = (self.quality_config.reject_clipped, quality.clipping) {
            return Err(SpectraError::Clipped {
                value: c.value,
                run_len: c.run_len,
                start_sample: c.start_sample,
            });
        }
        let runs: Vec<usize> = self.runs.iter().copied().filter(|&k| k > 0).collect();
        assemble(
            &self.acc,
            self.sample_rate_hz,
            &self.config,
            runs,
            quality,
            self.gaps.clone(),
        )
        .ok_or(SpectraError::NoCompleteSegment {
            longest_run: self.longest_run,
            segment_len: self.config.segment_len,
        })
    }
}
