//! `sensor_msgs/Imu` input: many accelerometer drivers publish one sample per `Imu` message
//! instead of an [`AccelerationBlock`]. [`ImuAssembler`] turns the `Imu` stream of one
//! configured sensor into `AccelerationBlock`s that go through the unchanged [`super::Monitor`]
//! pipeline ([`super::Event::Block`]).
//!
//! * The sample time is `header.stamp` of each message; the sample value is one component of
//!   `linear_acceleration` ([`ImuAxis`], m/s²), stored as `f32` like every block sample.
//! * A block holds [`ImuSensorConfig::block_samples`] samples. Its `header.stamp` is the stamp
//!   of its first sample and its `sample_rate_hz` is the rate estimated from its own stamps,
//!   `(n − 1) / (t_last − t_first)`, so that `stamp + k / sample_rate_hz` (the block's time
//!   base) goes through the first and the last sample time.
//! * Contiguity is broken by a stamp step larger than [`GAP_PERIODS`] nominal periods (missed
//!   messages) or by a stamp that does not increase (rejected). The current block is then
//!   closed early and the next block's `sequence` skips one number, so the monitor's
//!   `WelchStream` sees a missing block and never lets a Welch segment straddle the break.
//! * Every closed block consumes a sequence number, also when it is dropped (estimated rate
//!   outside the tolerance, or fewer than [`MIN_BLOCK_SAMPLES`] samples): downstream a dropped
//!   block is a missing block, not silently spliced-out data.
//! * A stamp must exceed the latest accepted stamp, also across blocks, so emitted blocks never
//!   overlap in time (the `WelchStream` rejects a block that starts before the previous one
//!   ends). After a clock step backwards, messages are rejected until their stamps pass the
//!   latest accepted one again, or until [`RESYNC_SAMPLES`] rejected messages in a row form
//!   a contiguous stream of their own (each stamp later than the previous rejected one by at
//!   most [`GAP_PERIODS`] periods): then the latest accepted stamp was the odd one out (one
//!   sample stamped in the future) and the assembler resynchronises on the new stream,
//!   starting a new block (a sequence break) with the message that completed the run.
//!
//! Deterministic (depends only on the message sequence) and never panics.

use super::error::MonitorError;
use super::events::BadCause;
use crate::msgs::names::validate_topic;
use crate::msgs::{AccelerationBlock, Header, Imu, Vector3};
use serde::{Deserialize, Serialize};

/// Fewest samples an emitted block may have: shorter fragments (cut off by a gap or a bad
/// stamp) carry too few stamps for a meaningful rate estimate and are dropped.
pub const MIN_BLOCK_SAMPLES: usize = 8;

/// A stamp step above this many nominal sample periods is a gap (≥ 1 message missing).
pub const GAP_PERIODS: f64 = 1.5;

/// Rejected (non-increasing) messages in a row, themselves contiguous, after which the
/// assembler resynchronises on them (see the module docs): 64 samples, 64 ms at 1 kHz — far
/// more than a burst of reordered messages, far less than waiting for a clock a year ahead.
pub const RESYNC_SAMPLES: usize = 64;

/// Largest accepted [`ImuSensorConfig::block_samples`] (2^20): bounds the buffer per sensor.
pub const MAX_BLOCK_SAMPLES: usize = 1 << 20;

/// Largest accepted [`ImuSensorConfig::sample_rate_hz`] (Hz): stamps have 1 ns resolution,
/// so the period has to be many nanoseconds for stamp steps to resolve it.
pub const MAX_SAMPLE_RATE_HZ: f64 = 1e6;

/// Largest accepted [`ImuSensorConfig::rate_tolerance`]: a wider tolerance would accept
/// rates so low that every sample step exceeds the gap threshold of [`GAP_PERIODS`].
pub const MAX_RATE_TOLERANCE: f64 = 0.25;

/// Which `Imu` `linear_acceleration` component is the sensor's measuring axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImuAxis {
    X,
    Y,
    Z,
}

impl ImuAxis {
    /// The matching `AccelerationBlock::AXIS_*` code.
    pub fn code(self) -> u8 {
        match self {
            ImuAxis::X => AccelerationBlock::AXIS_X,
            ImuAxis::Y => AccelerationBlock::AXIS_Y,
            ImuAxis::Z => AccelerationBlock::AXIS_Z,
        }
    }

    /// This component of `v`.
    pub fn component(self, v: &Vector3) -> f64 {
        match self {
            ImuAxis::X => v.x,
            ImuAxis::Y => v.y,
            ImuAxis::Z => v.z,
        }
    }
}

fn default_axis() -> ImuAxis {
    ImuAxis::Z
}

fn default_rate_tolerance() -> f64 {
    0.02
}

fn default_block_samples() -> usize {
    256
}

/// One `Imu`-publishing sensor. In a parameter file it is the entry `node.imu.<sensor_id>`
/// (the id is the key, so it is not a field there).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuSensorConfig {
    /// Absolute ROS topic of the `Imu` messages, e.g. `"/wayside/imu_03"`.
    pub topic: String,
    /// Sensor id the blocks carry; must be one of the monitor's configured sensors.
    #[serde(skip)]
    pub sensor_id: String,
    /// Measuring axis (default `z`).
    #[serde(default = "default_axis")]
    pub axis: ImuAxis,
    /// Nominal sampling rate (Hz), > 0; sets the gap threshold and the rate check.
    pub sample_rate_hz: f64,
    /// Accepted relative deviation of a block's estimated rate from the nominal one
    /// (dimensionless, default 0.02 = ±2 %).
    #[serde(default = "default_rate_tolerance")]
    pub rate_tolerance: f64,
    /// Samples per emitted block (default 256, ≥ 8).
    #[serde(default = "default_block_samples")]
    pub block_samples: usize,
}

impl ImuSensorConfig {
    /// A configuration with the defaults (axis z, ±2 %, 256 samples per block).
    pub fn new(topic: &str, sensor_id: &str, sample_rate_hz: f64) -> ImuSensorConfig {
        ImuSensorConfig {
            topic: topic.into(),
            sensor_id: sensor_id.into(),
            axis: default_axis(),
            sample_rate_hz,
            rate_tolerance: default_rate_tolerance(),
            block_samples: default_block_samples(),
        }
    }

    /// Checks every field; the error names the field (relative to the entry), its value and
    /// the allowed range, e.g. `sample_rate_hz = -5: must be > 0 (Hz)`.
    pub fn validate(&self) -> Result<(), MonitorError> {
        validate_topic(&self.topic)
            .map_err(|e| MonitorError::invalid("topic", &self.topic, e.rule()))?;
        if self.sensor_id.trim().is_empty() {
            return Err(MonitorError::invalid(
                "sensor_id",
                format!("{:?}", self.sensor_id),
                "must not be empty",
            ));
        }
        let r = self.sample_rate_hz;
        if !r.is_finite() {
            return Err(MonitorError::invalid(
                "sample_rate_hz",
                r,
                "must be a finite number",
            ));
        }
        if r <= 0.0 {
            return Err(MonitorError::invalid(
                "sample_rate_hz",
                r,
                "must be > 0 (Hz)",
            ));
        }
        if r > MAX_SAMPLE_RATE_HZ {
            return Err(MonitorError::invalid(
                "sample_rate_hz",
                r,
                format!("must be ≤ {MAX_SAMPLE_RATE_HZ} (Hz; stamps have 1 ns resolution)"),
            ));
        }
        let tol = self.rate_tolerance;
        if !(tol.is_finite() && (0.0..=MAX_RATE_TOLERANCE).contains(&tol)) {
            return Err(MonitorError::invalid(
                "rate_tolerance",
                tol,
                format!("must be in [0, {MAX_RATE_TOLERANCE}] (relative)"),
            ));
        }
        let n = self.block_samples;
        if !(MIN_BLOCK_SAMPLES..=MAX_BLOCK_SAMPLES).contains(&n) {
            return Err(MonitorError::invalid(
                "block_samples",
                n,
                format!("must be an integer in [{MIN_BLOCK_SAMPLES}, {MAX_BLOCK_SAMPLES}]"),
            ));
        }
        Ok(())
    }
}

/// Checks a whole Imu sensor list against the monitor's sensor ids: every entry valid
/// (errors prefixed `imu[i]`), its `sensor_id` configured, and topics and sensor ids unique
/// (two streams under one id would interleave their sequences).
pub fn validate_imu_sensors(
    cfgs: &[ImuSensorConfig],
    sensors: &[String],
) -> Result<(), MonitorError> {
    for (i, c) in cfgs.iter().enumerate() {
        let prefix = format!("imu[{i}]");
        c.validate().map_err(|e| e.within(&prefix))?;
        if !sensors.contains(&c.sensor_id) {
            return Err(MonitorError::invalid(
                format!("{prefix}.sensor_id"),
                format!("{:?}", c.sensor_id),
                format!(
                    "must be one of the configured sensors ({})",
                    sensors.join(", ")
                ),
            ));
        }
        if let Some(j) = cfgs[..i].iter().position(|o| o.topic == c.topic) {
            return Err(MonitorError::invalid(
                format!("{prefix}.topic"),
                format!("{:?}", c.topic),
                format!("must be unique (also imu[{j}].topic)"),
            ));
        }
        if let Some(j) = cfgs[..i].iter().position(|o| o.sensor_id == c.sensor_id) {
            return Err(MonitorError::invalid(
                format!("{prefix}.sensor_id"),
                format!("{:?}", c.sensor_id),
                format!("must be unique (also imu[{j}].sensor_id)"),
            ));
        }
    }
    Ok(())
}

/// What one [`ImuAssembler::push`] (or [`ImuAssembler::finish`]) produced.
///
/// Every problem is reported exactly once: a driver that counts `bad` (with
/// [`super::Monitor::count_bad`]) sees each rejected message and each dropped block, except
/// for the rare push that does both (a rejected stamp that cuts off a block which is then
/// dropped), whose second cause is in `also_bad`; [`ImuPush::causes`] yields both.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImuPush {
    /// Completed blocks, oldest first (at most one per push).
    pub blocks: Vec<AccelerationBlock>,
    /// First problem of this push: why the message was rejected ([`BadCause::NonFiniteSamples`],
    /// [`BadCause::NonIncreasingStamp`]), else why a block it closed was dropped instead of
    /// emitted ([`BadCause::BadSampleRate`]: estimated rate outside the tolerance;
    /// [`BadCause::EmptyBlock`]: fewer than [`MIN_BLOCK_SAMPLES`] samples).
    pub bad: Option<BadCause>,
    /// The message was rejected (not buffered); then `bad` is its cause.
    pub rejected: bool,
    /// Why a block was dropped when the same push also rejected the message.
    pub also_bad: Option<BadCause>,
}

impl ImuPush {
    /// Every problem of this push, each once: what a driver passes to
    /// [`super::Monitor::count_bad`].
    pub fn causes(&self) -> impl Iterator<Item = BadCause> + '_ {
        self.bad.into_iter().chain(self.also_bad)
    }

    fn reject(&mut self, cause: BadCause) {
        self.rejected = true;
        self.bad = Some(cause);
    }

    fn drop_block(&mut self, cause: BadCause) {
        if self.bad.is_none() {
            self.bad = Some(cause);
        } else {
            self.also_bad = Some(cause);
        }
    }
}

/// Assembles the `Imu` messages of one sensor into [`AccelerationBlock`]s; see the module
/// docs.
#[derive(Clone, Debug)]
pub struct ImuAssembler {
    cfg: ImuSensorConfig,
    /// Largest stamp step that is not a gap (ns).
    max_step_ns: f64,
    samples: Vec<f32>,
    /// Header (stamp, frame) of the first buffered sample.
    first: Header,
    /// Stamp of the last buffered sample (ns since the epoch).
    last_buffered_ns: i64,
    /// Stamp of the last accepted sample (ns since the epoch, also across blocks): later
    /// stamps must exceed it.
    last_accepted_ns: Option<i64>,
    /// Sequence number of the next closed block.
    next_seq: u64,
    /// The sequence has skipped since the last accepted sample (one skip per break).
    skipped: bool,
    /// Rejected messages in a row forming a contiguous stream, and the last one's stamp (ns).
    rejected_run: usize,
    last_rejected_ns: i64,
}

impl ImuAssembler {
    /// An assembler for `cfg` (validated).
    pub fn new(cfg: ImuSensorConfig) -> Result<ImuAssembler, MonitorError> {
        cfg.validate()?;
        Ok(ImuAssembler {
            max_step_ns: GAP_PERIODS * 1e9 / cfg.sample_rate_hz,
            samples: Vec::with_capacity(cfg.block_samples),
            cfg,
            first: Header::default(),
            last_buffered_ns: 0,
            last_accepted_ns: None,
            next_seq: 0,
            skipped: false,
            rejected_run: 0,
            last_rejected_ns: 0,
        })
    }

    /// Settings.
    pub fn config(&self) -> &ImuSensorConfig {
        &self.cfg
    }

    /// Samples buffered for the next block.
    pub fn buffered(&self) -> usize {
        self.samples.len()
    }

    /// Feeds one message (in arrival / log-time order). Returns the completed block, if any,
    /// whether this message was rejected and whether a block was dropped ([`ImuPush`]).
    pub fn push(&mut self, imu: &Imu) -> ImuPush {
        let mut out = ImuPush::default();
        // A finite f64 beyond the f32 range would become ±inf in the block: reject it here.
        let value = self.cfg.axis.component(&imu.linear_acceleration) as f32;
        if !value.is_finite() {
            out.reject(BadCause::NonFiniteSamples);
            return out;
        }
        let t = imu.header.stamp.to_nanos();
        if let Some(last) = self.last_accepted_ns {
            if t <= last {
                let step = t as i128 - self.last_rejected_ns as i128;
                let coherent = self.rejected_run > 0 && step > 0 && step as f64 <= self.max_step_ns;
                self.rejected_run = if coherent { self.rejected_run + 1 } else { 1 };
                self.last_rejected_ns = t;
                if self.rejected_run < RESYNC_SAMPLES {
                    out.reject(BadCause::NonIncreasingStamp);
                    self.break_contiguity(&mut out);
                    return out;
                }
                // Resynchronise: accept this message as the start of a new block.
                self.break_contiguity(&mut out);
                self.last_accepted_ns = None;
            } else if (t - last) as f64 > self.max_step_ns {
                self.break_contiguity(&mut out);
            }
        }
        self.rejected_run = 0;
        if self.samples.is_empty() {
            self.first = imu.header.clone();
        }
        self.samples.push(value);
        self.last_buffered_ns = t;
        self.last_accepted_ns = Some(t);
        self.skipped = false;
        if self.samples.len() >= self.cfg.block_samples {
            self.close(&mut out);
        }
        out
    }

    /// Emits the partial block (e.g. at the end of a replay) if at least
    /// [`MIN_BLOCK_SAMPLES`] samples are buffered and their rate is within the tolerance;
    /// otherwise the buffered samples are dropped. Not a gap: a contiguous continuation goes
    /// on with the next sequence number.
    pub fn flush(&mut self) -> Option<AccelerationBlock> {
        self.finish().blocks.pop()
    }

    /// As [`ImuAssembler::flush`], also reporting a dropped partial block in
    /// [`ImuPush::bad`].
    pub fn finish(&mut self) -> ImuPush {
        let mut out = ImuPush::default();
        self.close(&mut out);
        out
    }

    /// Closes the current block early and makes the sequence skip one number (once per
    /// break, however many messages in a row break it).
    fn break_contiguity(&mut self, out: &mut ImuPush) {
        self.close(out);
        if !self.skipped {
            self.next_seq = self.next_seq.wrapping_add(1);
            self.skipped = true;
        }
    }

    /// Closes the buffered block (if any): emits it or reports why it was dropped. Either
    /// way it consumes a sequence number.
    fn close(&mut self, out: &mut ImuPush) {
        let n = self.samples.len();
        if n == 0 {
            return;
        }
        let seq = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        let samples = std::mem::replace(
            &mut self.samples,
            Vec::with_capacity(self.cfg.block_samples),
        );
        if n < MIN_BLOCK_SAMPLES {
            out.drop_block(BadCause::EmptyBlock);
            return;
        }
        // Stamps strictly increase within a block, so the span is ≥ (n − 1) ns > 0. Both
        // operands are integers exact in f64 (< 2^53), so the quotient is the correctly
        // rounded rate: equal spans give bit-equal rates, and a whole-nanosecond period gives
        // exactly 1e9 / period when representable (1 ms → 1000 Hz).
        let span_ns = (self.last_buffered_ns - self.first.stamp.to_nanos()) as f64;
        let rate = (n - 1) as f64 * 1e9 / span_ns;
        let nominal = self.cfg.sample_rate_hz;
        if !(rate.is_finite() && (rate / nominal - 1.0).abs() <= self.cfg.rate_tolerance) {
            out.drop_block(BadCause::BadSampleRate);
            return;
        }
        out.blocks.push(AccelerationBlock {
            header: Header {
                stamp: self.first.stamp,
                frame_id: std::mem::take(&mut self.first.frame_id),
            },
            sensor_id: self.cfg.sensor_id.clone(),
            axis: self.cfg.axis.code(),
            sample_rate_hz: rate,
            sequence: seq,
            full_scale_mps2: 0.0,
            samples_mps2: samples,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::{Event, Monitor, Output};
    use crate::msgs::{Time, TrainPassage};
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::{Distribution, StandardNormal};

    const T0: i64 = 1_780_000_000_123_456_789;

    /// Stamp `t0_ns + k · period_ns`, rounded to whole nanoseconds.
    fn stamp_at(t0_ns: i64, k: usize, period_ns: f64) -> Time {
        Time::from_nanos(t0_ns + (k as f64 * period_ns).round() as i64)
    }

    fn imu(t: Time, acc: Vector3) -> Imu {
        Imu {
            header: Header {
                stamp: t,
                frame_id: "imu_03_link".into(),
            },
            linear_acceleration: acc,
            ..Default::default()
        }
    }

    fn imu_z(t: Time, z: f64) -> Imu {
        imu(t, Vector3 { x: 0.0, y: 0.0, z })
    }

    fn cfg(rate: f64, block: usize) -> ImuSensorConfig {
        ImuSensorConfig {
            block_samples: block,
            ..ImuSensorConfig::new("/wayside/imu_03", "rail_z_1", rate)
        }
    }

    /// Pushes `values` with stamps `t0 + k·period`; returns all pushes.
    fn feed(a: &mut ImuAssembler, t0: i64, period_ns: f64, values: &[f64]) -> Vec<ImuPush> {
        values
            .iter()
            .enumerate()
            .map(|(k, &v)| a.push(&imu_z(stamp_at(t0, k, period_ns), v)))
            .collect()
    }

    fn blocks_of(pushes: &[ImuPush]) -> Vec<AccelerationBlock> {
        pushes.iter().flat_map(|p| p.blocks.clone()).collect()
    }

    #[test]
    fn sine_round_trips_with_exact_stamps() {
        let n = 4 * 256 + 100;
        let x: Vec<f64> = (0..n)
            .map(|k| 2.5 * (2.0 * std::f64::consts::PI * 37.0 * k as f64 / 1000.0).sin())
            .collect();
        let mut a = ImuAssembler::new(cfg(1000.0, 256)).unwrap();
        let pushes = feed(&mut a, T0, 1e6, &x);
        assert!(
            pushes
                .iter()
                .all(|p| p.causes().count() == 0 && !p.rejected)
        );
        let mut blocks = blocks_of(&pushes);
        assert_eq!(blocks.len(), 4);
        assert_eq!(a.buffered(), 100);
        blocks.extend(a.flush());
        assert_eq!(a.buffered(), 0);
        assert_eq!(blocks.len(), 5);
        let joined: Vec<f32> = blocks.iter().flat_map(|b| b.samples_mps2.clone()).collect();
        let want: Vec<f32> = x.iter().map(|&v| v as f32).collect();
        assert_eq!(joined, want);
        let mut first = 0;
        for (i, b) in blocks.iter().enumerate() {
            assert_eq!(b.sequence, i as u64);
            assert_eq!(b.header.stamp, stamp_at(T0, first, 1e6));
            assert_eq!(b.header.frame_id, "imu_03_link");
            assert_eq!(b.sensor_id, "rail_z_1");
            assert_eq!(b.axis, AccelerationBlock::AXIS_Z);
            assert!(
                (b.sample_rate_hz / 1000.0 - 1.0).abs() < 1e-9,
                "{}",
                b.sample_rate_hz
            );
            first += b.samples_mps2.len();
        }
        // Flushing an empty buffer emits nothing.
        assert!(a.flush().is_none());
    }

    #[test]
    fn axis_selects_the_component() {
        for (axis, code, pick) in [
            (ImuAxis::X, AccelerationBlock::AXIS_X, 0),
            (ImuAxis::Y, AccelerationBlock::AXIS_Y, 1),
            (ImuAxis::Z, AccelerationBlock::AXIS_Z, 2),
        ] {
            let mut a = ImuAssembler::new(ImuSensorConfig {
                axis,
                ..cfg(1000.0, 8)
            })
            .unwrap();
            let mut blocks = Vec::new();
            for k in 0..8 {
                let v = [k as f64, 10.0 + k as f64, 20.0 + k as f64];
                let acc = Vector3 {
                    x: v[0],
                    y: v[1],
                    z: v[2],
                };
                blocks.extend(a.push(&imu(stamp_at(T0, k, 1e6), acc)).blocks);
            }
            assert_eq!(blocks.len(), 1, "{axis:?}");
            assert_eq!(blocks[0].axis, code);
            let want: Vec<f32> = (0..8).map(|k| (10 * pick + k) as f32).collect();
            assert_eq!(blocks[0].samples_mps2, want, "{axis:?}");
        }
    }

    #[test]
    fn gap_closes_the_block_and_skips_a_sequence_number() {
        let mut a = ImuAssembler::new(cfg(1000.0, 256)).unwrap();
        // 300 samples, 10 missing, 300 more: block 0 (256), early block 1 (44), block 3.
        let mut pushes = feed(&mut a, T0, 1e6, &vec![1.0; 300]);
        let t1 = T0 + 310 * 1_000_000;
        let at_gap = a.push(&imu_z(Time::from_nanos(t1), 2.0));
        assert_eq!(at_gap.bad, None, "the post-gap message is accepted");
        assert!(!at_gap.rejected);
        assert_eq!(at_gap.blocks.len(), 1);
        assert_eq!(at_gap.blocks[0].samples_mps2.len(), 44);
        assert_eq!(at_gap.blocks[0].sequence, 1);
        pushes.push(at_gap);
        pushes.extend(feed(&mut a, t1 + 1_000_000, 1e6, &vec![2.0; 299]));
        let blocks = blocks_of(&pushes);
        assert_eq!(blocks.len(), 3);
        assert_eq!(
            blocks.iter().map(|b| b.sequence).collect::<Vec<_>>(),
            [0, 1, 3]
        );
        assert_eq!(blocks[2].header.stamp, Time::from_nanos(t1));
        assert_eq!(blocks[2].samples_mps2, vec![2.0; 256]);

        // A gap right after a completed block (nothing buffered) still skips a number.
        let mut a = ImuAssembler::new(cfg(1000.0, 8)).unwrap();
        let b0 = blocks_of(&feed(&mut a, T0, 1e6, &[1.0; 8]));
        let b1 = blocks_of(&feed(&mut a, T0 + 20_000_000, 1e6, &[1.0; 8]));
        assert_eq!((b0[0].sequence, b1[0].sequence), (0, 2));

        // A fragment shorter than 8 samples is dropped and reported; the numbering skips it
        // and the gap.
        let mut a = ImuAssembler::new(cfg(1000.0, 256)).unwrap();
        feed(&mut a, T0, 1e6, &[1.0; 260]);
        let p = a.push(&imu_z(Time::from_nanos(T0 + 300 * 1_000_000), 1.0));
        assert!(p.blocks.is_empty());
        assert_eq!(p.bad, Some(BadCause::EmptyBlock));
        assert!(!p.rejected, "the post-gap message itself is accepted");
        assert_eq!(p.also_bad, None);
        let rest = blocks_of(&feed(&mut a, T0 + 301 * 1_000_000, 1e6, &[1.0; 255]));
        assert_eq!(rest[0].sequence, 3);
        assert_eq!(rest[0].header.stamp, Time::from_nanos(T0 + 300 * 1_000_000));

        // Steps up to 1.5 nominal periods are no gap.
        let mut a = ImuAssembler::new(ImuSensorConfig {
            rate_tolerance: 0.25,
            ..cfg(1000.0, 16)
        })
        .unwrap();
        let p = feed(&mut a, T0, 1.25e6, &[1.0; 16]);
        assert!(p.iter().all(|p| p.bad.is_none()));
        assert_eq!(blocks_of(&p).len(), 1);
    }

    #[test]
    fn rate_outside_tolerance_is_reported_once_per_block_and_not_emitted() {
        for actual in [1050.0, 1000.0 / 1.05] {
            let mut a = ImuAssembler::new(cfg(1000.0, 64)).unwrap();
            let pushes = feed(&mut a, T0, 1e9 / actual, &vec![0.5; 3 * 64]);
            assert!(blocks_of(&pushes).is_empty(), "{actual} Hz");
            let reports: Vec<_> = pushes.iter().flat_map(|p| p.causes()).collect();
            assert_eq!(reports, vec![BadCause::BadSampleRate; 3], "{actual} Hz");
            assert!(pushes.iter().all(|p| !p.rejected && p.also_bad.is_none()));
            // Dropped blocks consume sequence numbers: the next good block shows the loss.
            let t = T0 + (3 * 64) as i64 * (1e9 / actual) as i64;
            let good = blocks_of(&feed(&mut a, t, 1e6, &[0.5; 64]));
            assert_eq!(good.len(), 1);
            assert_eq!(good[0].sequence, 3);
        }
        for actual in [1015.0, 1000.0 / 1.015] {
            let mut a = ImuAssembler::new(cfg(1000.0, 64)).unwrap();
            let pushes = feed(&mut a, T0, 1e9 / actual, &vec![0.5; 3 * 64]);
            assert!(pushes.iter().all(|p| p.bad.is_none()));
            let blocks = blocks_of(&pushes);
            assert_eq!(blocks.len(), 3, "{actual} Hz");
            for b in &blocks {
                assert!((b.sample_rate_hz / actual - 1.0).abs() < 1e-6, "{b:?}");
            }
        }
    }

    #[test]
    fn non_finite_value_is_rejected_and_the_stream_continues() {
        let mut a = ImuAssembler::new(cfg(1000.0, 64)).unwrap();
        let mut pushes = feed(&mut a, T0, 1e6, &[1.0; 40]);
        for (k, bad) in [(40, f64::NAN), (41, f64::INFINITY), (42, 1e300)] {
            let p = a.push(&imu_z(stamp_at(T0, k, 1e6), bad));
            assert_eq!(p.bad, Some(BadCause::NonFiniteSamples), "{bad}");
            assert!(p.rejected && p.also_bad.is_none());
            assert!(p.blocks.is_empty());
        }
        assert_eq!(a.buffered(), 40, "rejected values are not buffered");
        // The three missing samples are a gap: block 0 (40 samples) closes, block 2 follows.
        pushes.extend((43..43 + 64).map(|k| a.push(&imu_z(stamp_at(T0, k, 1e6), 3.0))));
        let blocks = blocks_of(&pushes);
        assert_eq!(blocks.len(), 2);
        assert_eq!(blocks[0].samples_mps2, vec![1.0; 40]);
        assert_eq!(blocks[1].samples_mps2, vec![3.0; 64]);
        assert_eq!(blocks[1].sequence, 2);
        assert_eq!(blocks[1].header.stamp, stamp_at(T0, 43, 1e6));
        // A non-finite value on an unused axis does not matter.
        let acc = Vector3 {
            x: f64::NAN,
            y: f64::INFINITY,
            z: 1.0,
        };
        assert_eq!(a.push(&imu(stamp_at(T0, 200, 1e6), acc)).bad, None);
    }

    #[test]
    fn non_increasing_stamp_is_rejected_and_breaks_contiguity() {
        let mut a = ImuAssembler::new(cfg(1000.0, 64)).unwrap();
        feed(&mut a, T0, 1e6, &[1.0; 20]);
        let last = stamp_at(T0, 19, 1e6);
        // Duplicate: rejected, the 20 buffered samples are emitted as block 0.
        let p = a.push(&imu_z(last, 9.0));
        assert_eq!(p.bad, Some(BadCause::NonIncreasingStamp));
        assert_eq!(p.blocks.len(), 1);
        assert_eq!(p.blocks[0].samples_mps2, vec![1.0; 20]);
        assert_eq!(p.blocks[0].sequence, 0);
        // Backwards, twice in a row: rejected, nothing buffered, one sequence skip only.
        for back in [5, 1] {
            let p = a.push(&imu_z(stamp_at(T0, back, 1e6), 9.0));
            assert_eq!(p.bad, Some(BadCause::NonIncreasingStamp));
            assert!(p.blocks.is_empty() && p.rejected && p.also_bad.is_none());
        }
        assert_eq!(a.buffered(), 0);
        let next = blocks_of(
            &(20..84)
                .map(|k| a.push(&imu_z(stamp_at(T0, k, 1e6), 2.0)))
                .collect::<Vec<_>>(),
        );
        assert_eq!(next.len(), 1);
        assert_eq!(next[0].sequence, 2);
        assert_eq!(next[0].header.stamp, stamp_at(T0, 20, 1e6));
        assert_eq!(next[0].samples_mps2, vec![2.0; 64]);
        // A rejected stamp that cuts a short fragment reports both problems.
        feed(&mut a, T0 + 84_000_000, 1e6, &[1.0; 3]);
        let p = a.push(&imu_z(Time::from_nanos(T0), 1.0));
        assert_eq!(p.bad, Some(BadCause::NonIncreasingStamp));
        assert!(p.rejected);
        assert_eq!(p.also_bad, Some(BadCause::EmptyBlock));
        assert_eq!(
            p.causes().collect::<Vec<_>>(),
            [BadCause::NonIncreasingStamp, BadCause::EmptyBlock]
        );
    }

    #[test]
    fn flush_drops_short_or_off_rate_partial_blocks() {
        let mut a = ImuAssembler::new(cfg(1000.0, 64)).unwrap();
        feed(&mut a, T0, 1e6, &[1.0; 7]);
        let f = a.finish();
        assert!(f.blocks.is_empty());
        assert_eq!(f.bad, Some(BadCause::EmptyBlock));
        // A flush is no gap: contiguous data continues with the next number, no skip.
        let b = blocks_of(&feed(&mut a, T0 + 7_000_000, 1e6, &[1.0; 64]));
        assert_eq!(b[0].sequence, 1);
        feed(&mut a, T0 + 71_000_000, 1e9 / 1100.0, &[1.0; 20]);
        assert_eq!(a.finish().bad, Some(BadCause::BadSampleRate));
    }

    #[test]
    fn config_serde_defaults_and_validation() {
        // A parameter-file entry: the sensor id is its key, not a field.
        let c: ImuSensorConfig =
            serde_norway::from_str("topic: /wayside/imu_03\nsample_rate_hz: 1000\n").unwrap();
        assert_eq!(c, ImuSensorConfig::new("/wayside/imu_03", "", 1000.0));
        assert!(
            serde_norway::from_str::<ImuSensorConfig>(
                "{topic: /a, sensor_id: s, sample_rate_hz: 500}"
            )
            .is_err(),
            "sensor_id is the entry's key"
        );
        assert_eq!(
            (c.axis, c.rate_tolerance, c.block_samples),
            (ImuAxis::Z, 0.02, 256)
        );
        let c: ImuSensorConfig = serde_norway::from_str(
            "{topic: /a, axis: y, sample_rate_hz: 500, rate_tolerance: 0.05, block_samples: 64}",
        )
        .unwrap();
        assert_eq!(c.axis, ImuAxis::Y);
        assert!(
            serde_norway::from_str::<ImuSensorConfig>("{topic: /a, sample_rate_hz: 500, rate: 3}")
                .is_err(),
            "unknown fields are refused"
        );
        assert!(
            serde_norway::from_str::<ImuSensorConfig>("{topic: /a, sample_rate_hz: 500, axis: Z}")
                .is_err()
        );
        let ok = ImuSensorConfig::new("/wayside/imu_03", "rail_z_1", 1000.0);
        assert_eq!(ok.validate(), Ok(()));
        let cases: Vec<(ImuSensorConfig, &str)> = vec![
            (
                ImuSensorConfig {
                    sample_rate_hz: -5.0,
                    ..ok.clone()
                },
                "sample_rate_hz = -5: must be > 0",
            ),
            (
                ImuSensorConfig {
                    sample_rate_hz: f64::NAN,
                    ..ok.clone()
                },
                "sample_rate_hz = NaN: must be a finite number",
            ),
            (
                ImuSensorConfig {
                    sample_rate_hz: 2e6,
                    ..ok.clone()
                },
                "sample_rate_hz = 2000000: must be ≤ 1000000",
            ),
            (
                ImuSensorConfig {
                    rate_tolerance: 0.5,
                    ..ok.clone()
                },
                "rate_tolerance = 0.5: must be in [0, 0.25]",
            ),
            (
                ImuSensorConfig {
                    rate_tolerance: -0.01,
                    ..ok.clone()
                },
                "rate_tolerance = -0.01: must be in [0, 0.25]",
            ),
            (
                ImuSensorConfig {
                    block_samples: 7,
                    ..ok.clone()
                },
                "block_samples = 7: must be an integer in [8, 1048576]",
            ),
            (
                ImuSensorConfig {
                    topic: "wayside/imu".into(),
                    ..ok.clone()
                },
                "topic = wayside/imu: absolute ROS name: '/' then tokens",
            ),
            (
                ImuSensorConfig {
                    topic: "/wayside//imu".into(),
                    ..ok.clone()
                },
                "topic = /wayside//imu: absolute ROS name: '/' then tokens",
            ),
            (
                ImuSensorConfig {
                    topic: "/wayside/imu-3".into(),
                    ..ok.clone()
                },
                "topic = /wayside/imu-3: absolute ROS name: '/' then tokens of letters, digits",
            ),
            (
                ImuSensorConfig {
                    sensor_id: " ".into(),
                    ..ok.clone()
                },
                "sensor_id = \" \": must not be empty",
            ),
        ];
        for (c, want) in cases {
            let e = c.validate().unwrap_err();
            assert!(e.to_string().contains(want), "{e} should contain {want:?}");
            assert_eq!(ImuAssembler::new(c).unwrap_err(), e);
        }
        let sensors = vec!["rail_z_1".to_string(), "rail_z_2".to_string()];
        let second = ImuSensorConfig::new("/wayside/imu_04", "rail_z_2", 1000.0);
        assert_eq!(
            validate_imu_sensors(&[ok.clone(), second.clone()], &sensors),
            Ok(())
        );
        let e = validate_imu_sensors(
            &[ok.clone(), ImuSensorConfig::new("/b", "rail_z_9", 1000.0)],
            &sensors,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("imu[1].sensor_id = \"rail_z_9\": must be one of the configured sensors"),
            "{e}"
        );
        let dup_topic = ImuSensorConfig {
            topic: ok.topic.clone(),
            ..second.clone()
        };
        let e = validate_imu_sensors(&[ok.clone(), dup_topic], &sensors)
            .unwrap_err()
            .to_string();
        assert!(e.contains("imu[1].topic") && e.contains("unique"), "{e}");
        let dup_id = ImuSensorConfig::new("/b", "rail_z_1", 1000.0);
        let e = validate_imu_sensors(&[ok.clone(), dup_id], &sensors)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("imu[1].sensor_id") && e.contains("unique"),
            "{e}"
        );
        let e = validate_imu_sensors(
            &[ImuSensorConfig {
                block_samples: 0,
                ..ok
            }],
            &sensors,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("imu[0].block_samples = 0:"), "{e}");
    }

    /// Random stamps, values and steps including extreme ones: no panic, and everything
    /// emitted is a block the monitor accepts (≥ 8 finite samples, rate finite and within the
    /// tolerance, increasing sequence, strictly later stamps).
    #[test]
    fn arbitrary_input_never_panics_and_emits_valid_blocks() {
        let mut rng = StdRng::seed_from_u64(11);
        use rand::Rng;
        let mut a = ImuAssembler::new(cfg(1000.0, 16)).unwrap();
        let mut t: i64 = T0;
        let mut blocks = Vec::new();
        for _ in 0..50_000 {
            let step: i64 = match rng.random_range(0..100) {
                0..3 => -rng.random_range(0..5_000_000),
                3..5 => 0,
                5..8 => rng.random_range(0..50_000_000),
                8 => 100_000_000_000_000,
                _ => 1_000_000 + rng.random_range(-30_000..30_000),
            };
            t = t.saturating_add(step);
            let z = match rng.random_range(0..100) {
                0 => f64::NAN,
                1 => f64::MAX,
                2 => -f64::INFINITY,
                3 => f64::MIN_POSITIVE,
                _ => rng.random_range(-10.0..10.0),
            };
            blocks.extend(a.push(&imu_z(Time::from_nanos(t), z)).blocks);
        }
        blocks.extend(a.flush());
        assert!(blocks.len() > 100);
        for w in blocks.windows(2) {
            assert!(w[1].sequence > w[0].sequence);
            assert!(w[1].header.stamp > w[0].header.stamp);
        }
        for b in &blocks {
            assert!(b.samples_mps2.len() >= MIN_BLOCK_SAMPLES);
            assert!(b.samples_mps2.iter().all(|x| x.is_finite()));
            assert!((b.sample_rate_hz / 1000.0 - 1.0).abs() <= 0.02);
        }
        // Extreme stamps: the ends of the representable range.
        let mut a = ImuAssembler::new(cfg(1.0e6, 8)).unwrap();
        for s in [
            Time {
                sec: i32::MIN,
                nanosec: 0,
            },
            Time {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        ] {
            let _ = a.push(&imu_z(s, 1.0));
            let _ = a.push(&imu_z(s, 1.0));
        }
        let _ = a.flush();
    }

    /// Gaussian white noise sent as `Imu` messages, assembled and fed to a [`Monitor`], gives
    /// bit-identical measured band PSDs (and outputs) to the same samples sent as hand-made
    /// `AccelerationBlock`s of the same size: `Imu` input goes through the identical pipeline.
    #[test]
    fn imu_stream_gives_the_same_monitor_results_as_blocks() {
        let loaded = crate::config::load(
            concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml").as_ref(),
            &[],
        )
        .unwrap();
        let sensor = "rail_z_1";
        let monitor = || {
            let mut mc = loaded.monitor_config(vec![sensor.to_string()]);
            mc.grid.points = 256;
            Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), mc).unwrap()
        };
        let (fs, block, n) = (1000.0, 256usize, 20_000usize);
        let period_ns = 1_000_000i64;
        let mut rng = StdRng::seed_from_u64(2024);
        let x: Vec<f64> = (0..n)
            .map(|_| {
                let g: f64 = StandardNormal.sample(&mut rng);
                0.3 * g
            })
            .collect::<Vec<f64>>();
        let passage = TrainPassage {
            header: Header {
                stamp: Time::from_nanos(T0),
                frame_id: String::new(),
            },
            passage_id: "p1".into(),
            speed_mps: 18.0,
            passage_start: Time::from_nanos(T0 + 1_000_000_000),
            passage_end: Time::from_nanos(T0 + 19_000_000_000),
            ..Default::default()
        };

        // Hand-made blocks: samples k·block.., stamp of the first, nominal rate.
        let hand: Vec<AccelerationBlock> = x
            .chunks(block)
            .enumerate()
            .map(|(i, c)| AccelerationBlock {
                header: Header {
                    stamp: Time::from_nanos(T0 + (i * block) as i64 * period_ns),
                    frame_id: "imu_03_link".into(),
                },
                sensor_id: sensor.into(),
                axis: AccelerationBlock::AXIS_Z,
                sample_rate_hz: fs,
                sequence: i as u64,
                full_scale_mps2: 0.0,
                samples_mps2: c.iter().map(|&v| v as f32).collect(),
            })
            .collect();

        let mut a = ImuAssembler::new(ImuSensorConfig {
            sensor_id: sensor.into(),
            ..cfg(fs, block)
        })
        .unwrap();
        let mut from_imu = Vec::new();
        for (k, &v) in x.iter().enumerate() {
            let p = a.push(&imu_z(Time::from_nanos(T0 + k as i64 * period_ns), v));
            assert_eq!(p.causes().count(), 0);
            from_imu.extend(p.blocks);
        }
        from_imu.extend(a.flush());
        assert_eq!(from_imu.len(), n.div_ceil(block));
        assert_eq!(
            from_imu, hand,
            "the assembled blocks are the hand-made ones"
        );

        let run = |blocks: &[AccelerationBlock]| {
            let mut m = monitor();
            let mut out = m.handle(Event::Passage(passage.clone()), T0 as u64);
            for b in blocks {
                let end = b.header.stamp.to_nanos() + b.samples_mps2.len() as i64 * period_ns;
                out.extend(m.handle(Event::Block(b.clone()), end as u64));
            }
            out.extend(m.finish());
            (m.results().to_vec(), out)
        };
        let (ra, oa) = run(&from_imu);
        let (rb, ob) = run(&hand);
        assert_eq!(ra.len(), 1);
        let (sa, sb) = (&ra[0].sensors, &rb[0].sensors);
        assert_eq!(sa.len(), 1, "missing: {:?}", ra[0].missing_sensors);
        assert!(sa[0].segments >= 4 && sa[0].gaps == 0, "{:?}", sa[0]);
        assert!(sa[0].measured_psd.len() >= 10);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&sa[0].measured_psd), bits(&sb[0].measured_psd));
        assert_eq!(bits(&sa[0].welch_psd), bits(&sb[0].welch_psd));
        // White noise of variance σ² has the one-sided PSD 2σ²/fs: a sanity check that real
        // samples arrived (±25 %, far beyond the estimation noise of these bands).
        let white = 2.0 * 0.09 / fs;
        let mid = sa[0].measured_psd[sa[0].measured_psd.len() / 2];
        assert!((mid / white - 1.0).abs() < 0.25, "{mid} vs {white}");
        let measured = |o: &[Output]| {
            o.iter()
                .filter_map(|o| match o {
                    Output::Measured(m) => Some(bits(&m.measured_psd)),
                    _ => None,
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(measured(&oa), measured(&ob));
        assert_eq!(measured(&oa).len(), 1);

        // Real drivers stamp with jitter: ±20 µs uniform on a 1 ms period makes every block's
        // estimated rate slightly different (the blocks are rate-checked, not rate-equal). The
        // monitor must still use every block of the passage (relative rate spread ≈ 1e-4 <
        // SAME_RATE_TOLERANCE) and give a spectrum within the chi-square noise of the exact
        // one: the same bands, each within ±1 dB (20 segments per band estimate or more; the
        // jitter is a timing error of 2 % of a period, far above 500 Hz only).
        let mut a = ImuAssembler::new(ImuSensorConfig {
            sensor_id: sensor.into(),
            ..cfg(fs, block)
        })
        .unwrap();
        let mut jittered = Vec::new();
        for (k, &v) in x.iter().enumerate() {
            let j: f64 = rand::Rng::random_range(&mut rng, -20_000.0..20_000.0);
            let p = a.push(&imu_z(
                Time::from_nanos(T0 + k as i64 * period_ns + j as i64),
                v,
            ));
            assert_eq!(p.causes().count(), 0);
            jittered.extend(p.blocks);
        }
        jittered.extend(a.flush());
        let rates: Vec<f64> = jittered.iter().map(|b| b.sample_rate_hz).collect();
        assert!(rates.windows(2).any(|w| w[0] != w[1]), "rates all equal");
        let (rj, _) = run(&jittered);
        let sj = &rj[0].sensors;
        assert_eq!(sj.len(), 1, "missing: {:?}", rj[0].missing_sensors);
        assert_eq!(sj[0].segments, sa[0].segments);
        assert_eq!(sj[0].band_centre_hz, sa[0].band_centre_hz);
        for (a, b) in sj[0].measured_psd.iter().zip(&sa[0].measured_psd) {
            assert!((10.0 * (a / b).log10()).abs() < 1.0, "{a} vs {b}");
        }
    }
}
