//! Republishing recorded messages to ROS 2 topics in real time × rate (`symtrack replay
//! --rate R`, like `ros2 bag play`). Byte-exact and type-agnostic: raw DDS writers through
//! ros2-client's RustDDS escape hatch send each recorded CDR body unchanged, on `rt/<topic>`
//! with the DDS type name `pkg::msg::dds_::Type_` and the QoS the bag recorded.

use super::error::NodeError;
use crate::msgs::QosProfile as BagQos;
use crate::msgs::qos::{Durability, Reliability};
use ros2_client::dds::rustdds::{
    self, QosPolicies, RepresentationIdentifier, TopicKind, bytes::Bytes, no_key,
};
use std::collections::BTreeMap;
use std::net::Ipv4Addr;
use std::time::Duration;

/// One message to republish (CDR with its 4-byte encapsulation header, as recorded).
#[derive(Clone, Debug)]
pub struct Outgoing {
    pub topic: String,
    pub type_name: String,
    pub qos: Option<BagQos>,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// What was sent.
#[derive(Clone, Debug, Default)]
pub struct RepublishReport {
    pub sent: u64,
    /// Not little-endian plain CDR (cannot be forwarded unchanged) or rejected by DDS.
    pub skipped: u64,
    pub topics: usize,
    pub wall_s: f64,
}

#[derive(Debug)]
struct Never;
impl std::fmt::Display for Never {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("never")
    }
}
impl std::error::Error for Never {}

/// A CDR_LE body without its encapsulation header.
struct RawLe(Vec<u8>);
struct RawLeAdapter;
impl no_key::SerializerAdapter<RawLe> for RawLeAdapter {
    type Error = Never;
    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(v: &RawLe) -> Result<Bytes, Never> {
        Ok(Bytes::copy_from_slice(&v.0))
    }
}

/// `pkg/msg/Type` → `pkg::msg::dds_::Type_`.
pub fn dds_type_name(type_name: &str) -> String {
    let parts: Vec<&str> = type_name.split('/').collect();
    match parts.as_slice() {
        [pkg, kind, name] => format!("{pkg}::{kind}::dds_::{name}_"),
        [pkg, name] => format!("{pkg}::msg::dds_::{name}_"),
        _ => type_name.to_string(),
    }
}

fn policies(q: Option<&BagQos>) -> QosPolicies {
    use ros2_client::qos::{Durability as D, History, Reliability as R, WhenFull};
    let mut p = ros2_client::QosProfile::publisher_default()
        .reliability(R::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        })
        .history(History::KeepLast { depth: 10 });
    if let Some(q) = q {
        if q.reliability == Reliability::BestEffort {
            p = p.reliability(R::BestEffort);
        }
        if q.durability == Durability::TransientLocal {
            p = p.durability(D::TransientLocal);
        }
        p = p.history(History::KeepLast {
            depth: q.depth.clamp(1, 10_000) as usize,
        });
    }
    QosPolicies::from(&p)
}

/// Publishes `msgs` (in log-time order) with the recorded spacing divided by `rate`, after
/// waiting `discovery` for subscribers to match (writes before matching are lost).
pub async fn republish(
    msgs: Vec<Outgoing>,
    rate: f64,
    domain_id: u16,
    localhost_only: bool,
    discovery: Duration,
) -> Result<RepublishReport, NodeError> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(NodeError::invalid("--rate", rate, "> 0"));
    }
    let mut dpb = rustdds::DomainParticipantBuilder::new(domain_id);
    if localhost_only {
        dpb = dpb.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let dp = dpb
        .build()
        .map_err(|e| NodeError::dds("DDS participant", e))?;
    let mut writers: BTreeMap<(String, String), no_key::DataWriter<RawLe, RawLeAdapter>> =
        BTreeMap::new();
    for m in &msgs {
        let key = (m.topic.clone(), m.type_name.clone());
        if writers.contains_key(&key) {
            continue;
        }
        let q = policies(m.qos.as_ref());
        let topic = dp
            .create_topic(
                format!("rt{}", m.topic),
                dds_type_name(&m.type_name),
                &q,
                TopicKind::NoKey,
            )
            .map_err(|e| NodeError::dds(format!("topic {}", m.topic), e))?;
        let w = dp
            .create_publisher(&q)
            .and_then(|p| p.create_datawriter_no_key::<RawLe, RawLeAdapter>(&topic, None))
            .map_err(|e| NodeError::dds(format!("writer {}", m.topic), e))?;
        writers.insert(key, w);
    }
    tokio::time::sleep(discovery).await;
    let mut report = RepublishReport {
        topics: writers.len(),
        ..Default::default()
    };
    let Some(first) = msgs.first().map(|m| m.log_time_ns) else {
        return Ok(report);
    };
    let start = tokio::time::Instant::now();
    for m in msgs {
        let due = Duration::from_secs_f64(m.log_time_ns.saturating_sub(first) as f64 * 1e-9 / rate);
        tokio::time::sleep_until(start + due).await;
        let w = &writers[&(m.topic.clone(), m.type_name.clone())];
        if m.data.len() < 4 || m.data[..2] != [0, 1] {
            report.skipped += 1;
            continue;
        }
        match w.write(RawLe(m.data[4..].to_vec()), None) {
            Ok(()) => report.sent += 1,
            Err(_) => report.skipped += 1,
        }
    }
    // Let reliable writers deliver the tail before the participant goes.
    tokio::time::sleep(Duration::from_millis(300)).await;
    report.wall_s = start.elapsed().as_secs_f64();
    drop(writers);
    drop(dp);
    Ok(report)
}
