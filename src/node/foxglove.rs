//! The live view (feature `foxglove`, parameters `node.foxglove`): the node serves the
//! Foxglove WebSocket protocol, so Foxglove shows what the node receives and publishes
//! without a ROS installation.
//!
//! One channel per topic the node subscribes or publishes, message encoding `cdr`, schema
//! encoding `ros2msg` with the schema text the node's MCAP bags record ([`TypeInfo`] from
//! [`crate::msgs`]), and each message logged with the bytes and log time the recorder gets.
//!
//! Never slows the node: logging a message on a channel nobody subscribes costs one atomic
//! load; otherwise the `foxglove` crate copies it into each subscribed client's outbox
//! (bounded at [`BACKLOG_MESSAGES`]) without waiting, and a client that falls behind loses
//! its oldest messages (the crate does not count those losses; it logs "outbox full").

use super::error::NodeError;
use crate::config::FoxgloveConfig;
use crate::monitor::{Output, TopicsConfig, output_cdr};
use crate::msgs::TypeInfo;
use foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer,
    WebSocketServerHandle,
};
use std::collections::BTreeMap;
use std::net::IpAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Messages each client's outbox holds before its oldest are dropped (the crate's default):
/// about 10 s of two sensors' acceleration blocks at 100 blocks/s, so a client that pauses
/// briefly misses nothing, and memory stays bounded at roughly this many messages per client.
pub const BACKLOG_MESSAGES: usize = 1024;

/// How long shutdown waits for clients to be closed cleanly.
const SHUTDOWN_WAIT: Duration = Duration::from_secs(2);

/// The running WebSocket server and its channels.
pub(crate) struct LiveView {
    /// Keeps the channels' context alive (dropping it closes them).
    _context: Arc<Context>,
    server: Option<WebSocketServerHandle>,
    channels: BTreeMap<String, Arc<RawChannel>>,
    topics: TopicsConfig,
    logged: AtomicU64,
    url: String,
}

impl LiveView {
    /// Starts the server on `cfg.address:cfg.port` with a channel per `(topic, type)` (the
    /// first type wins if a topic is listed twice). Must run inside the node's tokio runtime.
    pub async fn start(
        cfg: &FoxgloveConfig,
        server_name: &str,
        channels: &[(String, &TypeInfo)],
        topics: &TopicsConfig,
    ) -> Result<LiveView, NodeError> {
        let address: IpAddr = cfg.address.parse().map_err(|_| {
            NodeError::invalid("node.foxglove.address", &cfg.address, "an IP address")
        })?;
        let port = u16::try_from(cfg.port)
            .map_err(|_| NodeError::invalid("node.foxglove.port", cfg.port, "0..=65535"))?;
        let context = Context::new();
        let mut map = BTreeMap::new();
        for (topic, info) in channels {
            if map.contains_key(topic) {
                continue;
            }
            let schema = Schema::new(
                info.type_name.clone(),
                info.schema_encoding.clone(),
                info.schema.clone().into_bytes(),
            );
            let channel = ChannelBuilder::new(topic.clone())
                .context(&context)
                .message_encoding(crate::msgs::schema::MESSAGE_ENCODING_CDR)
                .schema(schema)
                .build_raw()
                .map_err(|e| NodeError::LiveView {
                    what: format!("channel {topic}"),
                    detail: e.to_string(),
                })?;
            map.insert(topic.clone(), channel);
        }
        let server = WebSocketServer::new()
            .name(server_name)
            .context(&context)
            .bind(address.to_string(), port)
            .message_backlog_size(BACKLOG_MESSAGES)
            .start()
            .await
            .map_err(|e| NodeError::Invalid {
                key: "node.foxglove".into(),
                value: format!("{}:{}", cfg.address, cfg.port),
                allowed: format!("an address and port the node can listen on ({e})"),
            })?;
        let host = match address {
            IpAddr::V6(a) => format!("[{a}]"),
            IpAddr::V4(a) => a.to_string(),
        };
        let url = format!("ws://{host}:{}", server.port());
        Ok(LiveView {
            _context: context,
            server: Some(server),
            channels: map,
            topics: topics.clone(),
            logged: AtomicU64::new(0),
            url,
        })
    }

    /// `ws://address:port` as bound (the actual port when 0 was configured).
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Logs one message on `topic` (CDR with its encapsulation header, as recorded) at
    /// `log_time_ns`; nothing if no client subscribes to it.
    pub fn log(&self, topic: &str, log_time_ns: u64, cdr: &[u8]) {
        if let Some(ch) = self.channels.get(topic)
            && ch.has_sinks()
        {
            ch.log_with_meta(cdr, PartialMetadata::with_log_time(log_time_ns));
            self.logged.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Logs an output of the pipeline or the node on its configured topic; encodes it only if
    /// a client subscribes to that topic.
    pub fn log_output(&self, o: &Output, log_time_ns: u64) {
        let topic = self.topics.of(o);
        if self.channels.get(topic).is_some_and(|c| c.has_sinks()) {
            let (_, data) = output_cdr(o);
            self.log(topic, log_time_ns, &data);
        }
    }

    /// Messages handed to subscribed clients so far (before any outbox drops).
    pub fn logged(&self) -> u64 {
        self.logged.load(Ordering::Relaxed)
    }

    /// Closes the clients' connections and stops listening.
    pub async fn stop(mut self) {
        if let Some(s) = self.server.take() {
            let _ = tokio::time::timeout(SHUTDOWN_WAIT, s.stop().wait()).await;
        }
    }
}
