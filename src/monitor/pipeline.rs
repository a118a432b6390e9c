//! The one pipeline behind `symtrack replay` and `symtrack node`: raw CDR messages in log-time
//! order → [`Event`]s → [`Monitor`], with diagnostics ticks on a fixed log-time grid.
//!
//! Both front ends hand every message to [`Pipeline::message`] as the bytes that are (or were)
//! recorded, with the log time that is (or was) recorded, and the live node additionally calls
//! [`Pipeline::advance`] from its timer. Ticks fall on multiples of the tick period, starting
//! after the first message, and are always processed before a message with a later log time,
//! so a replay of the node's own bag sees the identical event sequence and gives bit-identical
//! outputs up to the last recorded input.

use super::error::MonitorError;
use super::events::{BadCause, Event, MAX_LOG_TIME_NS, decode_event};
use super::machine::Monitor;
use super::outputs::Output;
use crate::msgs::{AccelerationBlock, Imu, RosMessage, TrackState, TrainPassage, TypeInfo};
use std::collections::BTreeMap;

use super::imu::{ImuAssembler, ImuSensorConfig, validate_imu_sensors};

/// Most diagnostics ticks emitted for one message or timer call (see `ticks_until`). The live
/// node's timer never gets there; a replay of a node bag with more than this many periods of
/// input silence has fewer diagnostics inside that silence than the node published.
pub const MAX_TICKS_AT_ONCE: u64 = 3600;

/// An output with the log time at which the pipeline produced it (ns since the epoch).
#[derive(Clone, Debug)]
pub struct Emitted {
    pub log_time_ns: u64,
    pub output: Output,
}

/// What a message turned out to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MessageKind {
    /// Decoded and handed to the monitor (possibly rejected there as bad input).
    Input,
    /// A type the pipeline does not consume (its own outputs, rosout, …).
    Other,
    /// Could not be decoded; counted as [`BadCause::Undecodable`].
    Undecodable,
    /// Log time ≥ [`MAX_LOG_TIME_NS`]: dropped unread, counted as [`BadCause::BadLogTime`];
    /// the pipeline's clock does not move.
    BadLogTime,
}

/// Monitor + tick scheduling + Imu assembly.
pub struct Pipeline {
    monitor: Monitor,
    tick_ns: u64,
    next_tick_ns: Option<u64>,
    last_log_ns: u64,
    imu: BTreeMap<String, ImuAssembler>,
    other: u64,
}

impl Pipeline {
    /// `tick_s`: diagnostics period (s of log time, > 0). `imu`: sensors that publish
    /// `sensor_msgs/Imu`, by topic (their sensor ids must be sensors of the monitor).
    pub fn new(
        monitor: Monitor,
        tick_s: f64,
        imu: &[ImuSensorConfig],
    ) -> Result<Pipeline, MonitorError> {
        if !(tick_s.is_finite() && tick_s > 0.0) {
            return Err(MonitorError::invalid("tick_s", tick_s, "> 0 s"));
        }
        validate_imu_sensors(imu, &monitor.config().sensors)?;
        let mut assemblers = BTreeMap::new();
        for c in imu {
            assemblers.insert(c.topic.clone(), ImuAssembler::new(c.clone())?);
        }
        Ok(Pipeline {
            monitor,
            tick_ns: (tick_s * 1e9).round().max(1.0) as u64,
            next_tick_ns: None,
            last_log_ns: 0,
            imu: assemblers,
            other: 0,
        })
    }

    /// See [`Monitor::prepare`].
    pub fn prepare(&mut self) {
        self.monitor.prepare();
    }

    /// The monitor (results, summary, config).
    pub fn monitor(&self) -> &Monitor {
        &self.monitor
    }

    /// Counts a message that arrived but could not be decoded (live subscriptions).
    pub fn count_undecodable(&mut self) {
        self.monitor.count_bad(BadCause::Undecodable, None);
    }

    /// Messages of types the pipeline does not consume.
    pub fn other_messages(&self) -> u64 {
        self.other
    }

    /// The log time to record for a message received at `now_ns`: never earlier than the
    /// previous one, so recording order = processing order.
    pub fn log_time(&self, now_ns: u64) -> u64 {
        now_ns.max(self.last_log_ns)
    }

    /// Processes one message (`data`: CDR with its encapsulation header, as recorded).
    pub fn message(
        &mut self,
        topic: &str,
        type_name: &str,
        data: &[u8],
        log_time_ns: u64,
    ) -> (MessageKind, Vec<Emitted>) {
        if log_time_ns >= MAX_LOG_TIME_NS {
            let sensor = self.imu.get(topic).map(|a| a.config().sensor_id.clone());
            self.monitor
                .count_bad(BadCause::BadLogTime, sensor.as_deref());
            return (MessageKind::BadLogTime, Vec::new());
        }
        let t = self.log_time(log_time_ns);
        self.last_log_ns = t;
        let mut out = Vec::new();
        // The tick grid starts at the first input: messages the pipeline does not consume
        // (the node's own outputs and logs in its bag) must not start it, or a replay of the
        // node's bag would tick where the node did not.
        let input = match type_name {
            t if t == Imu::TYPE_NAME => self.imu.contains_key(topic),
            t => {
                t == AccelerationBlock::TYPE_NAME
                    || t == TrainPassage::TYPE_NAME
                    || t == TrackState::TYPE_NAME
            }
        };
        if input && self.next_tick_ns.is_none() {
            // t < 2^63 and tick_ns ≤ 2^63 / 1e9 · 1e9: the product cannot overflow u64.
            self.next_tick_ns = t.div_ceil(self.tick_ns).checked_mul(self.tick_ns);
        }
        self.ticks_until(t, &mut out);
        let kind = if type_name == Imu::TYPE_NAME {
            self.imu_message(topic, data, t, &mut out)
        } else {
            match decode_event(type_name, data) {
                Ok(Some(ev)) => {
                    emit(&mut out, t, self.monitor.handle(ev, t));
                    MessageKind::Input
                }
                Ok(None) => {
                    self.other += 1;
                    MessageKind::Other
                }
                Err(_) => {
                    self.monitor.count_bad(BadCause::Undecodable, None);
                    MessageKind::Undecodable
                }
            }
        };
        (kind, out)
    }

    fn imu_message(
        &mut self,
        topic: &str,
        data: &[u8],
        t: u64,
        out: &mut Vec<Emitted>,
    ) -> MessageKind {
        let Some(a) = self.imu.get_mut(topic) else {
            self.other += 1;
            return MessageKind::Other;
        };
        let Ok(imu) = Imu::from_cdr(data) else {
            let id = a.config().sensor_id.clone();
            self.monitor.count_bad(BadCause::Undecodable, Some(&id));
            return MessageKind::Undecodable;
        };
        let r = a.push(&imu);
        let id = a.config().sensor_id.clone();
        for cause in r.causes() {
            self.monitor.count_bad(cause, Some(&id));
        }
        for b in r.blocks {
            emit(out, t, self.monitor.handle(Event::Block(b), t));
        }
        MessageKind::Input
    }

    /// Emits the ticks due up to `now_ns` (live timer). Does nothing before the first message;
    /// a time ≥ [`MAX_LOG_TIME_NS`] is treated as the last one below it.
    pub fn advance(&mut self, now_ns: u64) -> Vec<Emitted> {
        let now_ns = now_ns.min(MAX_LOG_TIME_NS - 1);
        let mut out = Vec::new();
        self.ticks_until(now_ns, &mut out);
        if let Some(nt) = self.next_tick_ns {
            self.last_log_ns = self
                .last_log_ns
                .max(nt.saturating_sub(self.tick_ns).min(now_ns));
        }
        out
    }

    /// The ticks due up to `t`. A jump of more than [`MAX_TICKS_AT_ONCE`] periods (a bag with
    /// a bogus log time, hours of silence) skips to the last due grid point instead of
    /// emitting every tick, identically live and in replay.
    ///
    /// Checked arithmetic: `t` < [`MAX_LOG_TIME_NS`] = 2^63 and every grid point is ≤ `t` +
    /// one period, so nothing here overflows; should a step overflow anyway the grid stops
    /// (no more ticks) instead of wrapping to the epoch and ticking forever.
    fn ticks_until(&mut self, t: u64, out: &mut Vec<Emitted>) {
        let Some(mut nt) = self.next_tick_ns else {
            return;
        };
        if nt <= t && (t - nt) / self.tick_ns >= MAX_TICKS_AT_ONCE {
            // (t − nt) / tick · tick ≤ t − nt: no overflow.
            nt += (t - nt) / self.tick_ns * self.tick_ns;
        }
        while nt <= t {
            let at = nt;
            match nt.checked_add(self.tick_ns) {
                Some(next) => nt = next,
                None => {
                    self.next_tick_ns = None;
                    emit(out, at, self.monitor.handle(Event::Tick, at));
                    return;
                }
            }
            emit(out, at, self.monitor.handle(Event::Tick, at));
        }
        self.next_tick_ns = Some(nt);
    }

    /// End of input at `now_ns` (the live node passes the wall clock; a replay passes 0 to
    /// finish at its last log time): partial Imu blocks, pending passages, final diagnostics.
    pub fn finish(&mut self, now_ns: u64) -> Vec<Emitted> {
        self.last_log_ns = self.last_log_ns.max(now_ns.min(MAX_LOG_TIME_NS - 1));
        let t = self.last_log_ns;
        let mut out = Vec::new();
        let partial: Vec<AccelerationBlock> = self
            .imu
            .values_mut()
            .filter_map(ImuAssembler::flush)
            .collect();
        for b in partial {
            emit(&mut out, t, self.monitor.handle(Event::Block(b), t));
        }
        emit(&mut out, t, self.monitor.finish());
        out
    }
}

fn emit(out: &mut Vec<Emitted>, t: u64, outputs: Vec<Output>) {
    out.extend(outputs.into_iter().map(|output| Emitted {
        log_time_ns: t,
        output,
    }));
}

/// Type and CDR bytes (with encapsulation header) of an output, for recording.
pub fn output_cdr(o: &Output) -> (TypeInfo, Vec<u8>) {
    fn of<M: RosMessage>(m: &M) -> (TypeInfo, Vec<u8>) {
        (M::type_info().clone(), m.to_cdr())
    }
    match o {
        Output::Predicted(m) | Output::Measured(m) => of(m),
        Output::Deviation(m) => of(m),
        Output::Diagnostics(m) => of(m),
        Output::TrackStateEstimate(m) => of(m),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Time};

    fn pipeline() -> Pipeline {
        let loaded = crate::config::load(std::path::Path::new("config/paper.yaml"), &[]).unwrap();
        let mut cfg = loaded.monitor_config(vec!["s".into()]);
        cfg.grid.points = 64;
        let m = Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), cfg).unwrap();
        Pipeline::new(m, 1.0, &[]).unwrap()
    }

    fn track(t_ns: i64) -> Vec<u8> {
        TrackState {
            header: Header {
                stamp: Time::from_nanos(t_ns),
                frame_id: String::new(),
            },
            ..Default::default()
        }
        .to_cdr()
    }

    #[test]
    fn ticks_start_at_the_first_input_and_follow_the_grid() {
        let mut p = pipeline();
        let t0 = 1_780_000_000_300_000_000u64;
        // A message the pipeline does not consume does not start the grid.
        let (k, out) = p.message(
            "/rosout",
            "rcl_interfaces/msg/Log",
            &[0, 1, 0, 0],
            t0 - 5_000_000_000,
        );
        assert_eq!((k, out.len()), (MessageKind::Other, 0));
        assert!(p.advance(t0).is_empty());
        let (k, out) = p.message("/t", TrackState::TYPE_NAME, &track(t0 as i64), t0);
        assert_eq!((k, out.len()), (MessageKind::Input, 0));
        // Ticks at whole seconds after t0, up to the timer's time.
        let ticks: Vec<u64> = p
            .advance(t0 + 2_800_000_000)
            .iter()
            .map(|e| e.log_time_ns)
            .collect();
        assert_eq!(
            ticks,
            [t0 + 700_000_000, t0 + 1_700_000_000, t0 + 2_700_000_000]
        );
        // Undecodable input is counted, not fatal.
        let (k, _) = p.message(
            "/t",
            TrackState::TYPE_NAME,
            &[0, 1, 0, 0, 1],
            t0 + 2_900_000_000,
        );
        assert_eq!(k, MessageKind::Undecodable);
        assert_eq!(p.monitor().summary().bad.get("undecodable"), Some(&1));
    }

    #[test]
    fn a_bogus_jump_in_log_time_does_not_emit_every_tick() {
        let mut p = pipeline();
        let t0 = 1_780_000_000_000_000_000u64;
        p.message("/t", TrackState::TYPE_NAME, &track(t0 as i64), t0);
        let ten_years = 10 * 365 * 86_400 * 1_000_000_000u64;
        let (_, out) = p.message("/t", TrackState::TYPE_NAME, &track(0), t0 + ten_years);
        assert_eq!(out.len(), 1, "one tick at the last due grid point");
        assert_eq!(out[0].log_time_ns, t0 + ten_years);
        let (_, out) = p.message(
            "/t",
            TrackState::TYPE_NAME,
            &track(0),
            t0 + ten_years + 3_000_000_000,
        );
        assert_eq!(out.len(), 3, "back on the 1 s grid");
    }
}
