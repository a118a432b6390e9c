//! The `node:` section of the parameter file: ROS names, topics, QoS, the monitoring pipeline
//! and recording. Every field has a default, so physics-only files stay valid; `symtrack replay`
//! reads the same section so a replay runs the pipeline exactly as the node did.
//!
//! ROS 2 parameters hold scalars and flat arrays only, so per-sensor settings are maps keyed
//! by sensor id (`node.imu.<sensor_id>.topic`), never lists of maps.

use super::ConfigError;
use crate::monitor::imu::{ImuAxis, ImuSensorConfig};
use crate::monitor::topics;
use crate::msgs::qos::{Durability, History, QosProfile, Reliability};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `node:` — everything the monitoring node needs besides the physics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeConfig {
    /// ROS node base name (default `symtrack`).
    pub name: String,
    /// ROS namespace, absolute (default `/`).
    pub namespace: String,
    /// Ids of the sensors that publish `symtrack_msgs/AccelerationBlock` on
    /// `topics.acceleration` (default: none).
    pub sensors: Vec<String>,
    /// Sensors that publish `sensor_msgs/Imu`, one sample per message, keyed by sensor id.
    pub imu: BTreeMap<String, ImuParams>,
    pub topics: TopicsConfig,
    pub qos: QosConfig,
    pub pipeline: PipelineConfig,
    pub recording: RecordingConfig,
}

impl Default for NodeConfig {
    fn default() -> Self {
        NodeConfig {
            name: "symtrack".into(),
            namespace: "/".into(),
            sensors: Vec::new(),
            imu: BTreeMap::new(),
            topics: TopicsConfig::default(),
            qos: QosConfig::default(),
            pipeline: PipelineConfig::default(),
            recording: RecordingConfig::default(),
        }
    }
}

/// `node.imu.<sensor_id>`: one Imu-publishing sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuParams {
    /// Absolute topic of its `sensor_msgs/Imu` messages.
    pub topic: String,
    /// Measuring axis: `x`, `y` or `z` of `linear_acceleration` (default z).
    #[serde(default = "default_axis")]
    pub axis: ImuAxis,
    /// Nominal sample rate (Hz); the rate estimated from the header stamps must agree.
    pub sample_rate_hz: f64,
    /// Allowed relative deviation of the estimated rate (default 0.02).
    #[serde(default = "default_rate_tolerance")]
    pub rate_tolerance: f64,
    /// Samples per assembled block (default 256).
    #[serde(default = "default_block_samples")]
    pub block_samples: usize,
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

/// `node.topics`: absolute topic names (defaults in [`crate::monitor::topics`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TopicsConfig {
    pub acceleration: String,
    pub train_passage: String,
    pub track_state: String,
    pub predicted_bands: String,
    pub measured_bands: String,
    pub spectrum_deviation: String,
    pub diagnostics: String,
}

impl Default for TopicsConfig {
    fn default() -> Self {
        TopicsConfig {
            acceleration: topics::ACCELERATION.into(),
            train_passage: topics::PASSAGE.into(),
            track_state: topics::TRACK_STATE.into(),
            predicted_bands: topics::PREDICTED.into(),
            measured_bands: topics::MEASURED.into(),
            spectrum_deviation: topics::DEVIATION.into(),
            diagnostics: topics::DIAGNOSTICS.into(),
        }
    }
}

impl TopicsConfig {
    /// Topic of a pipeline output.
    pub fn of(&self, o: &crate::monitor::Output) -> &str {
        use crate::monitor::Output;
        match o {
            Output::Predicted(_) => &self.predicted_bands,
            Output::Measured(_) => &self.measured_bands,
            Output::Deviation(_) => &self.spectrum_deviation,
            Output::Diagnostics(_) => &self.diagnostics,
        }
    }
}

/// QoS reliability in the parameter file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReliabilityKind {
    Reliable,
    BestEffort,
}

/// QoS durability in the parameter file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DurabilityKind {
    Volatile,
    TransientLocal,
}

/// One QoS profile: keep-last `depth`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QosSetting {
    pub reliability: ReliabilityKind,
    pub durability: DurabilityKind,
    /// History depth (keep last N), 1..=10000.
    pub depth: u32,
}

impl QosSetting {
    /// As recorded in the bag's `offered_qos_profiles`.
    pub fn profile(&self) -> QosProfile {
        let mut q = QosProfile::default_reliable();
        q.history = History::KeepLast;
        q.depth = self.depth;
        q.reliability = match self.reliability {
            ReliabilityKind::Reliable => Reliability::Reliable,
            ReliabilityKind::BestEffort => Reliability::BestEffort,
        };
        q.durability = match self.durability {
            DurabilityKind::Volatile => Durability::Volatile,
            DurabilityKind::TransientLocal => Durability::TransientLocal,
        };
        q
    }
}

/// `node.qos`: subscriptions and publications.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QosConfig {
    /// Acceleration blocks and Imu samples (default: ROS sensor-data profile, best effort,
    /// volatile, but depth 100 so bursts are not dropped while a prediction runs).
    pub sensor_data: QosSetting,
    /// Train passages and track state (default reliable, volatile, depth 10; a transient-local
    /// publisher matches too).
    pub events: QosSetting,
    /// Published bands, deviations and diagnostics (default reliable, volatile, depth 10).
    pub outputs: QosSetting,
}

impl Default for QosConfig {
    fn default() -> Self {
        let reliable = QosSetting {
            reliability: ReliabilityKind::Reliable,
            durability: DurabilityKind::Volatile,
            depth: 10,
        };
        QosConfig {
            sensor_data: QosSetting {
                reliability: ReliabilityKind::BestEffort,
                durability: DurabilityKind::Volatile,
                depth: 100,
            },
            events: reliable.clone(),
            outputs: reliable,
        }
    }
}

/// `node.pipeline`: the monitoring pipeline ([`crate::monitor::MonitorConfig`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Prediction output compared with every sensor (default `rail_sensor_accel`).
    pub output: String,
    /// Prediction grid, log-spaced: lowest frequency (Hz, default 1).
    pub fmin_hz: f64,
    /// Highest frequency (Hz, default 2500).
    pub fmax_hz: f64,
    /// Frequencies (default 2048).
    pub points: usize,
    /// Diagnostics period (s, default 1).
    pub tick_s: f64,
    /// A sensor silent for longer than this is STALE (s, default 5).
    pub stale_timeout_s: f64,
    /// Evaluate a passage this long after its end (s, default 1).
    pub finalize_delay_s: f64,
    /// Keep unused blocks this long (s, default 60).
    pub retention_s: f64,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            output: "rail_sensor_accel".into(),
            fmin_hz: 1.0,
            fmax_hz: 2500.0,
            points: 2048,
            tick_s: 1.0,
            stale_timeout_s: 5.0,
            finalize_delay_s: 1.0,
            retention_s: 60.0,
        }
    }
}

/// `node.recording`: MCAP bags of everything received and published.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordingConfig {
    /// Record (default true).
    pub enabled: bool,
    /// Directory of the bags, relative to the working directory (default `recordings`).
    pub dir: String,
    /// File name prefix (default `symtrack`).
    pub prefix: String,
    /// `zstd` (default), `lz4` or `none`.
    pub compression: String,
    /// Uncompressed chunk size (bytes, default 1 MiB).
    pub chunk_size_bytes: u64,
    /// Rotate after this many bytes (0 = never, default 0).
    pub max_file_bytes: u64,
    /// Rotate after this much log time (s, 0 = never, default 0).
    pub max_file_duration_s: f64,
    /// Close the open chunk at least this often (s, default 2): bounds what a crash loses.
    pub flush_interval_s: f64,
}

impl Default for RecordingConfig {
    fn default() -> Self {
        RecordingConfig {
            enabled: true,
            dir: "recordings".into(),
            prefix: "symtrack".into(),
            compression: "zstd".into(),
            chunk_size_bytes: 1024 * 1024,
            max_file_bytes: 0,
            max_file_duration_s: 0.0,
            flush_interval_s: 2.0,
        }
    }
}

fn invalid(path: &str, value: impl std::fmt::Display, allowed: &str) -> ConfigError {
    ConfigError::Invalid {
        path: path.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// `/a/b`: absolute ROS name of `[A-Za-z_][A-Za-z0-9_]*` tokens, no `//`, `__` or trailing `/`.
fn check_ros_name(path: &str, name: &str, allow_root: bool) -> Result<(), ConfigError> {
    let rule = "absolute ROS name: '/' then tokens of letters, digits and '_' separated by '/', \
                not starting with a digit, no '__', no trailing '/'";
    if allow_root && name == "/" {
        return Ok(());
    }
    let Some(rest) = name.strip_prefix('/') else {
        return Err(invalid(path, name, rule));
    };
    let ok = !rest.contains("__")
        && rest.split('/').all(|t| {
            !t.is_empty()
                && !t.starts_with(|c: char| c.is_ascii_digit())
                && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        });
    if ok {
        Ok(())
    } else {
        Err(invalid(path, name, rule))
    }
}

impl NodeConfig {
    /// Checks names, topics, QoS and ranges; the first problem names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let base_ok = !self.name.is_empty()
            && !self.name.starts_with(|c: char| c.is_ascii_digit())
            && !self.name.contains("__")
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !base_ok {
            return Err(invalid(
                "node.name",
                &self.name,
                "letters, digits and '_', not starting with a digit",
            ));
        }
        check_ros_name("node.namespace", &self.namespace, true)?;
        let t = &self.topics;
        for (k, v) in [
            ("acceleration", &t.acceleration),
            ("train_passage", &t.train_passage),
            ("track_state", &t.track_state),
            ("predicted_bands", &t.predicted_bands),
            ("measured_bands", &t.measured_bands),
            ("spectrum_deviation", &t.spectrum_deviation),
            ("diagnostics", &t.diagnostics),
        ] {
            check_ros_name(&format!("node.topics.{k}"), v, false)?;
        }
        for (k, q) in [
            ("sensor_data", &self.qos.sensor_data),
            ("events", &self.qos.events),
            ("outputs", &self.qos.outputs),
        ] {
            if !(1..=10_000).contains(&q.depth) {
                return Err(invalid(
                    &format!("node.qos.{k}.depth"),
                    q.depth,
                    "1..=10000",
                ));
            }
        }
        let mut ids = std::collections::BTreeSet::new();
        for s in &self.sensors {
            if s.is_empty() || !ids.insert(s.clone()) {
                return Err(invalid(
                    "node.sensors",
                    format!("{s:?}"),
                    "non-empty, unique sensor ids",
                ));
            }
        }
        for (id, _) in &self.imu {
            if !ids.insert(id.clone()) {
                return Err(invalid(
                    &format!("node.imu.{id}"),
                    id,
                    "a sensor id not also in node.sensors",
                ));
            }
        }
        let mut input_topics: Vec<(String, &str)> = vec![
            ("node.topics.train_passage".into(), &t.train_passage),
            ("node.topics.track_state".into(), &t.track_state),
        ];
        if !self.sensors.is_empty() {
            input_topics.push(("node.topics.acceleration".into(), &t.acceleration));
        }
        for (id, p) in &self.imu {
            input_topics.push((format!("node.imu.{id}.topic"), &p.topic));
        }
        for (i, (key, topic)) in input_topics.iter().enumerate() {
            if let Some((other, _)) = input_topics[..i].iter().find(|(_, t)| t == topic) {
                return Err(invalid(
                    key,
                    topic,
                    &format!("must differ from {other} (one message type per topic)"),
                ));
            }
        }
        for c in self.imu_sensors() {
            check_ros_name(&format!("node.imu.{}.topic", c.sensor_id), &c.topic, false)?;
            // Messages read "<prefix>.<field> = <value>: <allowed>".
            c.validate_as(&format!("node.imu.{}", c.sensor_id))
                .map_err(|m| {
                    match m
                        .split_once(" = ")
                        .and_then(|(k, r)| Some((k, r.split_once(": ")?)))
                    {
                        Some((k, (v, why))) => invalid(k, v, why),
                        None => ConfigError::Parse {
                            path: format!("node.imu.{}", c.sensor_id),
                            message: m.clone(),
                        },
                    }
                })?;
        }
        let p = &self.pipeline;
        if crate::predict::response(&p.output).is_none() {
            return Err(invalid(
                "node.pipeline.output",
                &p.output,
                "a prediction output (see `symtrack predict --help`)",
            ));
        }
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(&format!("node.pipeline.{k}"), v, "> 0"))
            }
        };
        pos("fmin_hz", p.fmin_hz)?;
        pos("tick_s", p.tick_s)?;
        pos("stale_timeout_s", p.stale_timeout_s)?;
        pos("retention_s", p.retention_s)?;
        if !(p.fmax_hz.is_finite() && p.fmax_hz > p.fmin_hz) {
            return Err(invalid(
                "node.pipeline.fmax_hz",
                p.fmax_hz,
                "> node.pipeline.fmin_hz",
            ));
        }
        if !(16..=65_536).contains(&p.points) {
            return Err(invalid("node.pipeline.points", p.points, "16..=65536"));
        }
        if !(p.finalize_delay_s.is_finite() && p.finalize_delay_s >= 0.0) {
            return Err(invalid(
                "node.pipeline.finalize_delay_s",
                p.finalize_delay_s,
                "≥ 0 s",
            ));
        }
        let r = &self.recording;
        if !["zstd", "lz4", "none"].contains(&r.compression.as_str()) {
            return Err(invalid(
                "node.recording.compression",
                &r.compression,
                "zstd, lz4 or none",
            ));
        }
        if r.chunk_size_bytes == 0 {
            return Err(invalid("node.recording.chunk_size_bytes", 0, "≥ 1"));
        }
        if !(r.max_file_duration_s.is_finite() && r.max_file_duration_s >= 0.0) {
            return Err(invalid(
                "node.recording.max_file_duration_s",
                r.max_file_duration_s,
                "≥ 0 s (0 = no rotation by duration)",
            ));
        }
        if !(r.flush_interval_s.is_finite() && r.flush_interval_s > 0.0) {
            return Err(invalid(
                "node.recording.flush_interval_s",
                r.flush_interval_s,
                "> 0 s",
            ));
        }
        if r.prefix.is_empty() || r.prefix.contains(['/', '\\']) {
            return Err(invalid(
                "node.recording.prefix",
                &r.prefix,
                "a non-empty file name part without '/'",
            ));
        }
        Ok(())
    }

    /// Fully qualified node name, e.g. `/wayside/symtrack`.
    pub fn fully_qualified_name(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }

    /// The Imu sensors as pipeline settings.
    pub fn imu_sensors(&self) -> Vec<ImuSensorConfig> {
        self.imu
            .iter()
            .map(|(id, p)| ImuSensorConfig {
                topic: p.topic.clone(),
                sensor_id: id.clone(),
                axis: p.axis,
                sample_rate_hz: p.sample_rate_hz,
                rate_tolerance: p.rate_tolerance,
                block_samples: p.block_samples,
            })
            .collect()
    }

    /// All monitored sensor ids: block sensors, then Imu sensors.
    pub fn all_sensor_ids(&self) -> Vec<String> {
        let mut v = self.sensors.clone();
        v.extend(self.imu.keys().cloned());
        v
    }
}

#[cfg(test)]
mod tests {
    use crate::config::{ConfigError, load};
    use std::path::Path;

    fn err(overrides: &[&str]) -> String {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        match load(Path::new("config/site.yaml"), &o) {
            Err(e @ ConfigError::Invalid { .. }) => e.to_string(),
            other => panic!("{overrides:?}: expected an Invalid error, got {other:?}"),
        }
    }

    #[test]
    fn site_file_is_valid_and_names_the_node() {
        let l = load(Path::new("config/site.yaml"), &[]).unwrap();
        let n = &l.params.node;
        assert_eq!(n.fully_qualified_name(), "/wayside/symtrack");
        assert_eq!(n.all_sensor_ids(), ["rail_z_1", "rail_z_2"]);
        assert_eq!(n.qos.sensor_data.profile().depth, 100);
        // Physics-only files get the defaults.
        let p = load(Path::new("config/paper.yaml"), &[]).unwrap();
        assert_eq!(p.params.node, super::NodeConfig::default());
    }

    #[test]
    fn bad_node_settings_name_key_value_and_range() {
        for (o, want) in [
            (
                &["node.namespace=wayside"][..],
                "node.namespace = wayside: absolute ROS name",
            ),
            (&["node.name=1st"], "node.name = 1st:"),
            (
                &["node.topics.diagnostics=/a//b"],
                "node.topics.diagnostics = /a//b:",
            ),
            (
                &["node.qos.events.depth=0"],
                "node.qos.events.depth = 0: 1..=10000",
            ),
            (
                &["node.sensors=[a, a]"],
                "node.sensors = \"a\": non-empty, unique",
            ),
            (
                &["node.topics.track_state=/symtrack/train_passage"],
                "must differ from node.topics.train_passage",
            ),
            (
                &["node.imu.imu_1={topic: /imu_1, sample_rate_hz: -5}"],
                "node.imu.imu_1.sample_rate_hz = -5: must be > 0",
            ),
            (
                &["node.imu.imu_1={topic: /symtrack/acceleration, sample_rate_hz: 1000}"],
                "node.imu.imu_1.topic = /symtrack/acceleration: must differ",
            ),
            (
                &["node.pipeline.points=3"],
                "node.pipeline.points = 3: 16..=65536",
            ),
            (
                &["node.pipeline.output=nope"],
                "node.pipeline.output = nope:",
            ),
            (
                &["node.recording.compression=gzip"],
                "node.recording.compression = gzip: zstd, lz4 or none",
            ),
            (
                &["node.recording.flush_interval_s=0"],
                "node.recording.flush_interval_s = 0: > 0 s",
            ),
        ] {
            let e = err(o);
            assert!(e.contains(want), "{o:?}: {e}");
        }
    }
}
