//! Input-quality checks on accelerometer samples: clipping and dead sensors.
//!
//! Clipping rule: a run of at least [`QualityConfig::clip_run_len`] consecutive
//! *exactly equal* samples whose magnitude is the record's maximum `|x|` (or, if
//! [`QualityConfig::full_scale`] is set, at least that full-scale value). A
//! saturated ADC or amplifier holds its rail value, which random vibration
//! practically never does for 8 samples in a row.
//!
//! The tracker works sample by sample so that streaming and batch ingestion
//! reach the same verdict; runs never continue across a gap.

use serde::{Deserialize, Serialize};

use super::error::SpectraError;

/// Quality policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QualityConfig {
    /// Minimum run length (samples) of equal full-scale values that counts as
    /// clipping. Default 8. Must be ≥ 2.
    pub clip_run_len: u64,
    /// Sensor/ADC full scale in the sample unit (e.g. m/s²). `None`: use the
    /// record's own maximum `|x|`.
    pub full_scale: Option<f64>,
    /// `true`: a clipped record is an error; `false` (default): it is flagged
    /// in [`QualityReport::clipping`] and the estimate is still produced.
    pub reject_clipped: bool,
}

impl Default for QualityConfig {
    fn default() -> Self {
        QualityConfig {
            clip_run_len: 8,
            full_scale: None,
            reject_clipped: false,
        }
    }
}

impl QualityConfig {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), SpectraError> {
        if self.clip_run_len < 2 {
            return Err(SpectraError::InvalidConfig {
                field: "clip_run_len",
                value: self.clip_run_len.to_string(),
                allowed: "≥ 2 samples",
            });
        }
        if let Some(fs) = self.full_scale
            && !(fs.is_finite() && fs > 0.0)
        {
            return Err(SpectraError::InvalidConfig {
                field: "full_scale",
                value: fs.to_string(),
                allowed: "finite and > 0 (or absent)",
            });
        }
        Ok(())
    }
}

/// Detected clipping.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ClipEvent {
    /// The held value (sample unit).
    pub value: f64,
    /// Length of the longest qualifying run (samples).
    pub run_len: u64,
    /// Index of its first sample, counted over received samples.
    pub start_sample: u64,
    /// Number of qualifying runs at that magnitude.
    pub n_runs: u64,
}

/// Quality summary attached to every estimate.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct QualityReport {
    /// Finite samples received.
    pub n_valid_samples: u64,
    /// Non-finite samples dropped (streaming only; batch rejects them).
    pub n_non_finite_samples: u64,
    /// Largest `|x|` seen (sample unit).
    pub max_abs: f64,
    /// Clipping, if detected.
    pub clipping: Option<ClipEvent>,
}

/// Sample-by-sample tracker (internal).
#[derive(Clone, Debug)]
pub(crate) struct QualityTracker {
    run_len_min: u64,
    full_scale: Option<f64>,
    n_valid: u64,
    n_bad: u64,
    max_abs: f64,
    run_value: f64,
    run_start: u64,
    run_len: u64,
    /// Best qualifying run so far: (|value|, value, start, len, count at that |value|).
    best: Option<(f64, f64, u64, u64, u64)>,
}

impl QualityTracker {
    pub(crate) fn new(cfg: &QualityConfig) -> Self {
        QualityTracker {
            run_len_min: cfg.clip_run_len,
            full_scale: cfg.full_scale,
            n_valid: 0,
            n_bad: 0,
            max_abs: 0.0,
            run_value: f64::NAN,
            run_start: 0,
            run_len: 0,
            best: None,
        }
    }

    /// Feed finite samples; `first_index` is the received-sample index of `x[0]`.
    pub(crate) fn feed(&mut self, x: &[f64], first_index: u64) {
        let Some(&first) = x.first() else {
            return;
        };
        self.max_abs = max_abs_lanes(x, self.max_abs);
        self.n_valid += x.len() as u64;
        if first == self.run_value {
            self.run_len += 1;
        } else {
            self.close_run();
            (self.run_value, self.run_start, self.run_len) = (first, first_index, 1);
        }
        // Runs of equal samples are rare in real data: test chunks for any
        // equal neighbours (vectorisable) and do per-sample bookkeeping only
        // in chunks that have some.
        const CHUNK: usize = 64;
        let (mut run_start, mut run_len) = (self.run_start, self.run_len);
        let mut i = 1;
        while i < x.len() {
            let end = (i + CHUNK).min(x.len());
            let any_equal = x[i - 1..end - 1]
                .iter()
                .zip(&x[i..end])
                .fold(false, |a, (p, q)| a | (p == q));
            if !any_equal {
                if run_len > 1 {
                    (self.run_value, self.run_start, self.run_len) = (x[i - 1], run_start, run_len);
                    self.close_run();
                }
                (run_start, run_len) = (first_index + end as u64 - 1, 1);
            } else {
                for j in i..end {
                    if x[j] == x[j - 1] {
                        run_len += 1;
                    } else {
                        if run_len > 1 {
                            (self.run_value, self.run_start, self.run_len) =
                                (x[j - 1], run_start, run_len);
                            self.close_run();
                        }
                        (run_start, run_len) = (first_index + j as u64, 1);
                    }
                }
            }
            i = end;
        }
        (self.run_start, self.run_len) = (run_start, run_len);
        let prev = x[x.len() - 1];
        self.run_value = prev;
    }

    /// Contiguity broken by `n_bad` non-finite samples or a gap: end the run.
    pub(crate) fn break_run(&mut self, n_bad: u64) {
        self.close_run();
        self.run_value = f64::NAN;
        self.run_len = 0;
        self.n_bad += n_bad;
    }

    fn close_run(&mut self) {
        if self.run_len >= self.run_len_min {
            let a = self.run_value.abs();
            match &mut self.best {
                Some(b) if a < b.0 => {}
                Some(b) if a == b.0 => {
                    b.4 += 1;
                    if self.run_len > b.3 {
                        (b.1, b.2, b.3) = (self.run_value, self.run_start, self.run_len);
                    }
                }
                _ => self.best = Some((a, self.run_value, self.run_start, self.run_len, 1)),
            }
        }
    }

    /// Report including the run in progress (does not alter the state).
    pub(crate) fn report(&self) -> QualityReport {
        let mut t = self.clone();
        t.close_run();
        let clipping = t
            .best
            .and_then(|(a, value, start_sample, run_len, n_runs)| {
                let at_full_scale = match t.full_scale {
                    Some(fs) => a >= fs,
                    None => a == t.max_abs && a > 0.0,
                };
                at_full_scale.then_some(ClipEvent {
                    value,
                    run_len,
                    start_sample,
                    n_runs,
                })
            });
        QualityReport {
            n_valid_samples: t.n_valid,
            n_non_finite_samples: t.n_bad,
            max_abs: t.max_abs,
            clipping,
        }
    }
}

/// `max(init, max |x|)` with 4 independent lanes (vectorisable).
fn max_abs_lanes(x: &[f64], init: f64) -> f64 {
    let mut lanes = [init; 4];
    let chunks = x.chunks_exact(4);
    let tail = chunks.remainder().iter().fold(init, |m, v| m.max(v.abs()));
    for c in chunks {
        for (l, v) in lanes.iter_mut().zip(c) {
            *l = l.max(v.abs());
        }
    }
    lanes.iter().fold(tail, |m, &l| m.max(l))
}

/// Index of the first non-finite sample, scanning in chunks without early
/// exit inside a chunk (vectorisable).
pub(crate) fn first_non_finite(x: &[f64]) -> Option<usize> {
    const CHUNK: usize = 256;
    for (c, chunk) in x.chunks(CHUNK).enumerate() {
        if !chunk.iter().fold(true, |ok, v| ok & v.is_finite()) {
            return chunk
                .iter()
                .position(|v| !v.is_finite())
                .map(|i| c * CHUNK + i);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(x: &[f64], cfg: &QualityConfig) -> QualityReport {
        let mut t = QualityTracker::new(cfg);
        t.feed(x, 0);
        t.report()
    }

    #[test]
    fn detects_run_at_record_max() {
        let mut x: Vec<f64> = (0..100).map(|i| (i as f64 * 0.3).sin()).collect();
        for v in &mut x[40..48] {
            *v = -2.0;
        }
        let r = report(&x, &QualityConfig::default());
        let c = r.clipping.expect("8 samples at max |x| is clipping");
        assert_eq!(
            (c.value, c.run_len, c.start_sample, c.n_runs),
            (-2.0, 8, 40, 1)
        );
        // 7 samples is not enough.
        x[47] = 0.0;
        assert_eq!(report(&x, &QualityConfig::default()).clipping, None);
    }

    #[test]
    fn equal_runs_below_max_are_not_clipping() {
        let mut x = vec![0.0; 50];
        x[0] = 1.0; // max |x| = 1, long run of zeros is not at the max
        assert_eq!(report(&x, &QualityConfig::default()).clipping, None);
        // With an explicit full scale below the run value it is.
        let mut y = vec![0.5; 20];
        y[0] = 1.0;
        let cfg = QualityConfig {
            full_scale: Some(0.5),
            ..Default::default()
        };
        assert_eq!(report(&y, &cfg).clipping.unwrap().run_len, 19);
    }

    #[test]
    fn runs_do_not_cross_breaks_and_blocks_join() {
        let cfg = QualityConfig::default();
        let mut t = QualityTracker::new(&cfg);
        t.feed(&[3.0; 5], 0);
        t.break_run(1);
        t.feed(&[3.0; 5], 6);
        assert_eq!(t.report().clipping, None);
        assert_eq!(t.report().n_non_finite_samples, 1);
        // Same samples split over two blocks without a break: one run of 10.
        let mut t = QualityTracker::new(&cfg);
        t.feed(&[3.0; 5], 0);
        t.feed(&[3.0; 5], 5);
        assert_eq!(t.report().clipping.unwrap().run_len, 10);
    }

    #[test]
    fn config_validation() {
        assert!(QualityConfig::default().validate().is_ok());
        let bad = QualityConfig {
            clip_run_len: 1,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("clip_run_len")
        );
        let bad = QualityConfig {
            full_scale: Some(f64::NAN),
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("full_scale")
        );
    }

    #[test]
    fn runs_at_record_start_end_and_counted() {
        // Runs of 9 at −1 (start), 8 at +1 (middle, split over blocks), 10 at −1 (end).
        let mut x = vec![-1.0; 9];
        x.extend([0.5, 0.2]);
        x.extend([1.0; 8]);
        x.extend([0.3, -0.2]);
        x.extend([-1.0; 10]);
        let cfg = QualityConfig::default();
        for split in [0, 5, 12, 15, 25, x.len()] {
            let mut t = QualityTracker::new(&cfg);
            t.feed(&x[..split], 0);
            t.feed(&x[split..], split as u64);
            let c = t.report().clipping.unwrap();
            assert_eq!(
                (c.value, c.run_len, c.start_sample, c.n_runs),
                (-1.0, 10, 21, 3),
                "split {split}"
            );
            assert_eq!(t.report().max_abs, 1.0);
            assert_eq!(t.report().n_valid_samples, x.len() as u64);
        }
        assert_eq!(first_non_finite(&x), None);
        let mut y = vec![0.0; 1000];
        y[777] = f64::NAN;
        y[900] = f64::INFINITY;
        assert_eq!(first_non_finite(&y), Some(777));
        assert_eq!(max_abs_lanes(&[1.0, -3.0, 2.0, 0.0, -5.0], 0.0), 5.0);
    }

    /// Straightforward reference: longest run at the largest |value| among
    /// runs ≥ min_len, and the count of such runs at that |value|.
    fn naive(x: &[f64], min_len: u64) -> Option<(f64, u64, u64, u64)> {
        let mut runs = Vec::new();
        let mut i = 0;
        while i < x.len() {
            let mut j = i + 1;
            while j < x.len() && x[j] == x[i] {
                j += 1;
            }
            if (j - i) as u64 >= min_len {
                runs.push((x[i], i as u64, (j - i) as u64));
            }
            i = j;
        }
        let top = runs
            .iter()
            .map(|r| r.0.abs())
            .fold(f64::NEG_INFINITY, f64::max);
        let at_top: Vec<_> = runs.iter().filter(|r| r.0.abs() == top).collect();
        let best = at_top
            .iter()
            .fold(None::<&&(f64, u64, u64)>, |b, r| match b {
                Some(b) if b.2 >= r.2 => Some(b),
                _ => Some(r),
            })?;
        Some((best.0, best.2, best.1, at_top.len() as u64))
    }

    #[test]
    fn chunked_run_tracking_matches_naive_reference() {
        // Pseudo-random sequences over a small alphabet (many runs, some across
        // the 64-sample chunks and block boundaries), random block splits.
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as usize
        };
        let cfg = QualityConfig {
            clip_run_len: 3,
            full_scale: Some(1e-9),
            reject_clipped: false,
        };
        for _ in 0..300 {
            let len = next() % 400;
            let mut x = Vec::with_capacity(len);
            while x.len() < len {
                let v = [-2.0, -1.0, 0.5, 1.0, 2.0][next() % 5];
                let rep = 1 + next() % 6;
                x.extend(std::iter::repeat_n(v, rep.min(len - x.len())));
            }
            let mut t = QualityTracker::new(&cfg);
            let mut i = 0;
            while i < x.len() {
                let n = (1 + next() % 150).min(x.len() - i);
                t.feed(&x[i..i + n], i as u64);
                i += n;
            }
            let got = t
                .report()
                .clipping
                .map(|c| (c.value, c.run_len, c.start_sample, c.n_runs));
            let expected = naive(&x, 3);
            // Ties in |value| and length may pick a different but equivalent run.
            match (got, expected) {
                (Some(g), Some(e)) => {
                    assert_eq!((g.0.abs(), g.1, g.3), (e.0.abs(), e.1, e.3), "{x:?}");
                }
                (g, e) => assert_eq!(g, e, "{x:?}"),
            }
        }
    }
}
