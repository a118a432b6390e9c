//! Buffered acceleration blocks → the Welch estimate over one passage interval: only the
//! samples stamped inside `[passage_start, passage_end]` are used, blocks of another sample
//! rate are left out, and sequence numbers are passed for whole blocks so a missing block is a
//! gap no Welch segment straddles.

use crate::msgs::AccelerationBlock;
use crate::spectra::{BlockMeta, SpectraConfig, WelchStream};
use std::collections::VecDeque;

/// Blocks of one passage whose sample rates differ by at most this (relative) are one
/// stream at the first block's rate. Rates estimated from jittery stamps (Imu input: 100 µs
/// jitter on 256 samples at 1 kHz moves the estimate by ~5e-4) still agree; a frequency
/// scale error of 1e-3 is far below a 1/3-octave band's width (23 %).
pub const SAME_RATE_TOLERANCE: f64 = 1e-3;

/// Streams the samples of `blocks` inside `[t0_ns, t1_ns]` (stamps, ns since the epoch)
/// through a [`WelchStream`] with the settings of `spectra`. Returns the stream, its
/// sample rate (Hz) and how many overlapping blocks the stream refused (one that starts before
/// the previous one ends, or does not advance the sequence number: the caller counts them),
/// or `None` when no block overlaps the interval.
pub(super) fn passage_stream(
    blocks: &VecDeque<AccelerationBlock>,
    t0_ns: i64,
    t1_ns: i64,
    spectra: &SpectraConfig,
) -> Option<(WelchStream, f64, u64)> {
    let mut stream: Option<(WelchStream, f64)> = None;
    let mut refused = 0u64;
    for b in blocks {
        let fs = b.sample_rate_hz;
        let b0 = b.header.stamp.to_nanos();
        let n = b.samples_mps2.len();
        let dt_ns = 1e9 / fs;
        let b_end = b0 as f64 + n as f64 * dt_ns;
        if b_end <= t0_ns as f64 || b0 > t1_ns {
            continue;
        }
        // Samples k with t0 ≤ b0 + k dt ≤ t1.
        let k0 = (((t0_ns - b0) as f64 / dt_ns).ceil().max(0.0)) as usize;
        let k1 = ((((t1_ns - b0) as f64 / dt_ns).floor() + 1.0).max(0.0) as usize).min(n);
        if k0 >= k1 {
            continue;
        }
        if stream
            .as_ref()
            .is_some_and(|(_, r)| (fs / *r - 1.0).abs() > SAME_RATE_TOLERANCE)
        {
            // Rate change inside a passage: keep the first rate only.
            continue;
        }
        if stream.is_none() {
            let s = WelchStream::new(fs, spectra.welch.clone(), spectra.quality.clone()).ok()?;
            stream = Some((s, fs));
        }
        let (s, _) = stream.as_mut()?;
        let samples: Vec<f64> = b.samples_mps2[k0..k1].iter().map(|&x| x as f64).collect();
        let start_s = ((b0 - t0_ns) as f64 + k0 as f64 * dt_ns) * 1e-9;
        // Sequence numbers are only consistent for whole blocks: pass them only then.
        let seq = (k0 == 0).then_some(b.sequence);
        if s.push_block(
            &samples,
            BlockMeta {
                seq,
                start_time_s: Some(start_s),
            },
        )
        .is_err()
        {
            refused += 1;
        }
    }
    stream.map(|(s, fs)| (s, fs, refused))
}
