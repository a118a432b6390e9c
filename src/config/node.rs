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
use serde_norway::Value;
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
    pub queues: QueueConfig,
    pub foxglove: FoxgloveConfig,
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
            queues: QueueConfig::default(),
            foxglove: FoxgloveConfig::default(),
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
    /// Train passages (default reliable, volatile, depth 10: matches volatile and
    /// transient-local publishers; a restarted node must not re-evaluate old passages).
    pub events: QosSetting,
    /// Track state (default reliable, transient local, depth 1: a latched state, so a node
    /// started or restarted after the last change still receives it). Only a transient-local
    /// publisher matches a transient-local subscription; set `volatile` for a volatile one.
    pub track_state: QosSetting,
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
            track_state: QosSetting {
                reliability: ReliabilityKind::Reliable,
                durability: DurabilityKind::TransientLocal,
                depth: 1,
            },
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
    /// Directory of the recordings, relative to the working directory (default
    /// `recordings`): each run records into its own rosbag2 folder `<prefix>_<UTC stamp>/` in it.
    pub dir: String,
    /// Name prefix of the run folders and their files (default `symtrack`).
    pub prefix: String,
    /// `zstd` (default), `lz4` or `none`.
    pub compression: String,
    /// Uncompressed chunk size (bytes, default 1 MiB).
    pub chunk_size_bytes: u64,
    /// Rotate after this many bytes (0 = never; default 256 MiB, so a crash leaves at most
    /// one unfinished file of about that size to recover).
    pub max_file_bytes: u64,
    /// Rotate after this much log time (s, 0 = never; default 900 s = 15 min).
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
            max_file_bytes: DEFAULT_MAX_FILE_BYTES,
            max_file_duration_s: DEFAULT_MAX_FILE_DURATION_S,
            flush_interval_s: 2.0,
        }
    }
}

/// Default rotation size of node recordings (bytes): 256 MiB, about 2.7 min of 8 sensors at
/// 25.6 kHz uncompressed, small enough to recover in memory after a crash.
pub const DEFAULT_MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;
/// Default rotation interval of node recordings (s of log time).
pub const DEFAULT_MAX_FILE_DURATION_S: f64 = 900.0;

/// `node.queues`: how much may wait between the subscriptions, the pipeline and the disk. A
/// message that finds its queue full is dropped, counted, logged once and reported in
/// `/diagnostics` (status `<node>: queues`) and at shutdown.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QueueConfig {
    /// Messages received but not yet processed by the pipeline (default 20000: 25 s of
    /// 8 sensors × 100 blocks/s, far beyond a track preparation of ~50 ms).
    pub ingress_messages: u32,
    /// Their payload bytes (default 64 MiB).
    pub ingress_bytes: u64,
    /// Bytes of messages waiting for the recorder's disk writes (default 256 MiB: 160 s of
    /// 8 sensors × 25.6 kHz float64).
    pub recorder_bytes: u64,
}

impl Default for QueueConfig {
    fn default() -> Self {
        QueueConfig {
            ingress_messages: 20_000,
            ingress_bytes: 64 * 1024 * 1024,
            recorder_bytes: 256 * 1024 * 1024,
        }
    }
}

/// `node.foxglove`: the live view. The node serves the Foxglove WebSocket protocol
/// (subprotocol `foxglove.sdk.v1`) with one channel per topic it subscribes or publishes, CDR
/// messages with the `ros2msg` schemas its bags record, so Foxglove shows the node's data
/// without a ROS installation. Needs symtrack built with the cargo feature `foxglove`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FoxgloveConfig {
    /// Serve the live view (default false).
    pub enabled: bool,
    /// IP address to listen on (default `127.0.0.1`: this machine only; `0.0.0.0` for every
    /// interface — the protocol has no authentication).
    pub address: String,
    /// TCP port (default 8765, Foxglove's default; 0 = any free port, printed at start-up).
    pub port: u32,
}

impl Default for FoxgloveConfig {
    fn default() -> Self {
        FoxgloveConfig {
            enabled: false,
            address: "127.0.0.1".into(),
            port: 8765,
        }
    }
}

impl FoxgloveConfig {
    /// Checks the address and port (whether or not the view is enabled, so a typo is found
    /// before someone switches it on).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.address.parse::<std::net::IpAddr>().is_err() {
            return Err(invalid(
                "node.foxglove.address",
                &self.address,
                "an IP address (e.g. 127.0.0.1, 0.0.0.0, ::1)",
            ));
        }
        if self.port > u16::MAX as u32 {
            return Err(invalid(
                "node.foxglove.port",
                self.port,
                "0..=65535 (0 = any free port)",
            ));
        }
        Ok(())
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
            ("track_state", &self.qos.track_state),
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
        let qc = &self.queues;
        for (k, v, lo, hi) in [
            (
                "ingress_messages",
                qc.ingress_messages as u64,
                16,
                10_000_000,
            ),
            ("ingress_bytes", qc.ingress_bytes, 1 << 16, 1 << 40),
            ("recorder_bytes", qc.recorder_bytes, 1 << 16, 1 << 40),
        ] {
            if !(lo..=hi).contains(&v) {
                return Err(invalid(
                    &format!("node.queues.{k}"),
                    v,
                    &format!("{lo}..={hi}"),
                ));
            }
        }
        self.foxglove.validate()?;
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

/// The parameter-file sections addressed to this node, merged into the one
/// `symtrack: { ros__parameters: … }` section the schema reads.
///
/// A ROS 2 parameter file addresses nodes by key: the fully qualified name (`/wayside/symtrack`,
/// or nested `/wayside: { symtrack: … }`), wildcards (`/**` any node, `*` one name token,
/// `**` any number), and here also the bare node name (`symtrack` or the configured
/// `node.name`, in any namespace; `symtrack` always applies, as in every file of this project).
/// Sections that apply are merged in file order, later wins (maps merge key by key, other
/// values are replaced); `--set` overrides (and `-p` from `--ros-args`) are applied after
/// that, in command-line order. So the precedence is: defaults < `/**` and other sections in
/// file order < command line. The node name used for matching is `node.name`/`node.namespace`
/// from the command line, else from the file's sections, else `/symtrack`. Sections for other
/// nodes are ignored (shared launch files); no section for this node is an error.
/// `use_sim_time: false` (common under `/**`) is accepted and dropped; `true` is refused (the
/// node stamps with the wall clock).
pub(super) fn select_node_sections(
    root: Value,
    overrides: &[String],
) -> Result<Value, ConfigError> {
    let Value::Mapping(top) = &root else {
        return Err(parse_err(
            "(file)",
            "expected a mapping of node names to { ros__parameters: … }",
        ));
    };
    let mut sections: Vec<(Vec<String>, Value)> = Vec::new();
    walk_sections(&mut Vec::new(), top, &mut sections)?;
    if sections.is_empty() {
        return Err(parse_err(
            "(file)",
            "no ros__parameters section (expected `symtrack: { ros__parameters: … }` or `/**: …`)",
        ));
    }
    // The node's name: command line, else the file (all sections merged), else the default.
    let mut all = Value::Mapping(Default::default());
    for (_, v) in &sections {
        merge(&mut all, v.clone());
    }
    let from_file = |k: &str| {
        all.get("node")
            .and_then(|n| n.get(k))
            .and_then(Value::as_str)
            .map(str::to_string)
    };
    let from_cli = |k: &str| {
        overrides.iter().rev().find_map(|o| {
            o.strip_prefix(&format!("node.{k}="))
                .map(|v| v.trim().trim_matches(['"', '\'']).to_string())
        })
    };
    let d = NodeConfig::default();
    let name = from_cli("name")
        .or_else(|| from_file("name"))
        .unwrap_or(d.name);
    let ns = from_cli("namespace")
        .or_else(|| from_file("namespace"))
        .unwrap_or(d.namespace);
    let fqn: Vec<String> = ns
        .split('/')
        .filter(|t| !t.is_empty())
        .map(str::to_string)
        .chain([name.clone()])
        .collect();
    let mut merged = Value::Mapping(Default::default());
    let mut matched = 0;
    for (key, v) in sections {
        let applies =
            glob(&key, &fqn) || (key.len() == 1 && (key[0] == name || key[0] == super::NODE_KEY));
        if applies {
            merge(&mut merged, v);
            matched += 1;
        }
    }
    if matched == 0 {
        return Err(parse_err(
            "(file)",
            &format!(
                "no section for node /{}: expected a key `{}`, `/**` or `/{}`",
                fqn.join("/"),
                super::NODE_KEY,
                fqn.join("/")
            ),
        ));
    }
    if let Value::Mapping(m) = &mut merged
        && let Some(v) = m.remove("use_sim_time")
        && v != Value::Bool(false)
    {
        return Err(invalid(
            "use_sim_time",
            format!("{v:?}"),
            "false (the node stamps with the wall clock; simulated time is not supported)",
        ));
    }
    let mut section = serde_norway::Mapping::new();
    section.insert("ros__parameters".into(), merged);
    let mut out = serde_norway::Mapping::new();
    out.insert(super::NODE_KEY.into(), Value::Mapping(section));
    Ok(Value::Mapping(out))
}

fn parse_err(path: &str, message: &str) -> ConfigError {
    ConfigError::Parse {
        path: path.to_string(),
        message: message.to_string(),
    }
}

/// Collects `(key tokens, ros__parameters)` in file order; keys may hold several tokens
/// (`/wayside/symtrack`) and nest (`/wayside: { symtrack: … }`).
fn walk_sections(
    path: &mut Vec<String>,
    map: &serde_norway::Mapping,
    out: &mut Vec<(Vec<String>, Value)>,
) -> Result<(), ConfigError> {
    for (k, v) in map {
        let Some(k) = k.as_str() else {
            return Err(parse_err("(file)", &format!("non-string key {k:?}")));
        };
        if k == "ros__parameters" {
            if path.is_empty() {
                return Err(parse_err(
                    "ros__parameters",
                    "needs a node key above it (e.g. `symtrack:` or `/**:`)",
                ));
            }
            out.push((path.clone(), v.clone()));
            continue;
        }
        let Value::Mapping(m) = v else {
            let at = path
                .iter()
                .chain([&k.to_string()])
                .cloned()
                .collect::<Vec<_>>();
            return Err(parse_err(
                &at.join("/"),
                "expected a node or namespace key holding ros__parameters",
            ));
        };
        let n = path.len();
        path.extend(k.split('/').filter(|t| !t.is_empty()).map(str::to_string));
        walk_sections(path, m, out)?;
        path.truncate(n);
    }
    Ok(())
}

/// ROS parameter-file key matching: `*` = one name token, `**` = zero or more.
fn glob(p: &[String], n: &[String]) -> bool {
    match (p.first(), n.first()) {
        (None, None) => true,
        (Some(a), _) if a == "**" => glob(&p[1..], n) || (!n.is_empty() && glob(p, &n[1..])),
        (Some(a), Some(_)) if a == "*" => glob(&p[1..], &n[1..]),
        (Some(a), Some(b)) if a == b => glob(&p[1..], &n[1..]),
        _ => false,
    }
}

/// Deep merge: maps key by key, anything else replaced by `v`.
pub(super) fn merge(into: &mut Value, v: Value) {
    match (into, v) {
        (Value::Mapping(a), Value::Mapping(b)) => {
            for (k, v) in b {
                match a.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        a.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

impl NodeConfig {
    /// Applies ROS topic remaps (`-r from:=to`) to the node's topics: `from` and `to` are
    /// resolved like ROS names (absolute, `~/x` = under the node, relative = under the
    /// namespace) and every configured topic equal to `from` becomes `to`; the result is
    /// validated again. Returns the rules that matched no topic (a remap for another node of
    /// a launch file, or a typo: the caller warns).
    pub fn apply_remaps(&mut self, rules: &[(String, String)]) -> Result<Vec<String>, ConfigError> {
        let mut unmatched = Vec::new();
        for (from, to) in rules {
            let (f, t) = (self.resolve_name(from), self.resolve_name(to));
            crate::msgs::names::validate_topic(&t)
                .map_err(|e| invalid("--remap", format!("{from}:={to}"), &e.rule()))?;
            let mut hit = false;
            let tp = &mut self.topics;
            for topic in [
                &mut tp.acceleration,
                &mut tp.train_passage,
                &mut tp.track_state,
                &mut tp.predicted_bands,
                &mut tp.measured_bands,
                &mut tp.spectrum_deviation,
                &mut tp.diagnostics,
            ]
            .into_iter()
            .chain(self.imu.values_mut().map(|c| &mut c.topic))
            {
                if *topic == f {
                    *topic = t.clone();
                    hit = true;
                }
            }
            if !hit {
                unmatched.push(format!("{from}:={to}"));
            }
        }
        self.validate()?;
        Ok(unmatched)
    }

    /// A ROS name as absolute: `/x` stays, `~/x` goes under the node, `x` under the namespace.
    fn resolve_name(&self, n: &str) -> String {
        let ns = self.namespace.trim_end_matches('/');
        if n.starts_with('/') {
            n.to_string()
        } else if let Some(rest) = n.strip_prefix("~/") {
            format!("{}/{rest}", self.fully_qualified_name())
        } else if n == "~" {
            self.fully_qualified_name()
        } else {
            format!("{ns}/{n}")
        }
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
            (
                &["node.foxglove.address=localhost"],
                "node.foxglove.address = localhost: an IP address",
            ),
            (
                &["node.foxglove.address=127.0.0.256"],
                "node.foxglove.address = 127.0.0.256: an IP address",
            ),
            (
                &["node.foxglove.port=65536"],
                "node.foxglove.port = 65536: 0..=65535",
            ),
        ] {
            let e = err(o);
            assert!(e.contains(want), "{o:?}: {e}");
        }
    }

    /// `/**` and node-name sections merge in file order (later wins), the command line wins
    /// over both; sections for other nodes are ignored; no section for the node is an error.
    /// Expected values are written here by hand from the rules (not computed by the code).
    #[test]
    fn wildcard_and_node_sections_merge_in_file_order() {
        let site = std::fs::read_to_string("config/site.yaml").unwrap();
        let body = site.replacen("symtrack:", "/wayside/symtrack:", 1);
        let text = format!(
            "/**:\n  ros__parameters:\n    use_sim_time: false\n    node:\n      queues:\n        ingress_messages: 500\n      recording:\n        prefix: from_wildcard\n\
             {body}\n\
             /other/node:\n  ros__parameters:\n    node:\n      recording:\n        prefix: not_ours\n\
             /**/symtrack:\n  ros__parameters:\n    node:\n      recording:\n        prefix: later_wins\n"
        );
        let base = Path::new("config");
        let l = crate::config::load_str(&text, &[], base).unwrap();
        let n = &l.params.node;
        assert_eq!(
            n.queues.ingress_messages, 500,
            "from /** (site.yaml does not set it)"
        );
        assert_eq!(n.recording.prefix, "later_wins");
        assert_eq!(n.fully_qualified_name(), "/wayside/symtrack");
        let l =
            crate::config::load_str(&text, &["node.recording.prefix=cli".into()], base).unwrap();
        assert_eq!(l.params.node.recording.prefix, "cli");
        // Renamed node: the `/wayside/symtrack` and `/**/symtrack` sections no longer apply,
        // so the physics (only there) is missing.
        let e = crate::config::load_str(&text, &["node.name=mon".into()], base).unwrap_err();
        assert!(e.to_string().contains("track"), "{e}");
        let e = crate::config::load_str("/other/node:\n  ros__parameters: {}\n", &[], base)
            .unwrap_err();
        assert!(
            e.to_string().contains("no section for node /symtrack"),
            "{e}"
        );
        let e = crate::config::load_str(
            &format!("/**:\n  ros__parameters:\n    use_sim_time: true\n{site}"),
            &[],
            base,
        )
        .unwrap_err();
        assert!(e.to_string().contains("use_sim_time"), "{e}");
    }

    /// Remaps: absolute, relative to the namespace and `~/` names; unmatched rules returned.
    #[test]
    fn remaps_rename_topics_and_report_unmatched_rules() {
        let mut n = load(Path::new("config/site.yaml"), &[])
            .unwrap()
            .params
            .node;
        let acc = n.topics.acceleration.clone();
        let rules = [
            (acc.clone(), "/site/acc".to_string()),
            ("~/diag".to_string(), "diag_out".to_string()),
            ("/nope".to_string(), "/x".to_string()),
        ];
        n.topics.diagnostics = "/wayside/symtrack/diag".into();
        let unmatched = n.apply_remaps(&rules).unwrap();
        assert_eq!(n.topics.acceleration, "/site/acc");
        assert_eq!(n.topics.diagnostics, "/wayside/diag_out");
        assert_eq!(unmatched, ["/nope:=/x"]);
        let e = n
            .apply_remaps(&[("/site/acc".into(), n.topics.train_passage.clone())])
            .unwrap_err();
        assert!(e.to_string().contains("must differ"), "{e}");
    }
}
