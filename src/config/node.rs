//! The `node:` section of the parameter file: ROS names, topics, QoS, the monitoring pipeline
//! and recording. Every field has a default, so physics-only files stay valid; `symtrack replay`
//! reads the same section so a replay runs the pipeline exactly as the node did.
//!
//! ROS 2 parameters hold scalars and flat arrays only, so per-sensor settings are maps keyed
//! by sensor id (`node.imu.<sensor_id>.topic`), never lists of maps.

use super::ConfigError;
use crate::monitor::imu::ImuSensorConfig;
use crate::monitor::{MonitorError, PipelineConfig, TopicsConfig};
use crate::msgs::names::{fully_qualified_node_name, validate_namespace, validate_node_name};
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
    pub imu: BTreeMap<String, ImuSensorConfig>,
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

/// A monitor-layer problem as a configuration error under `prefix` (e.g. `node.pipeline`).
fn under(prefix: &str, e: MonitorError) -> ConfigError {
    match e.within(prefix) {
        MonitorError::Invalid {
            field,
            value,
            allowed,
        } => ConfigError::Invalid {
            path: field,
            value,
            allowed,
        },
        other => ConfigError::Parse {
            path: prefix.to_string(),
            message: other.to_string(),
        },
    }
}

impl NodeConfig {
    /// Checks names, topics, QoS and ranges; the first problem names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        validate_node_name(&self.name).map_err(|e| invalid("node.name", &self.name, &e.rule()))?;
        validate_namespace(&self.namespace)
            .map_err(|e| invalid("node.namespace", &self.namespace, &e.rule()))?;
        let t = &self.topics;
        t.validate().map_err(|e| under("node.topics", e))?;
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
            c.validate()
                .map_err(|e| under(&format!("node.imu.{}", c.sensor_id), e))?;
        }
        self.pipeline
            .validate()
            .map_err(|e| under("node.pipeline", e))?;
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
        fully_qualified_node_name(&self.namespace, &self.name)
    }

    /// The Imu sensors as pipeline settings.
    pub fn imu_sensors(&self) -> Vec<ImuSensorConfig> {
        self.imu
            .iter()
            .map(|(id, c)| ImuSensorConfig {
                sensor_id: id.clone(),
                ..c.clone()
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
