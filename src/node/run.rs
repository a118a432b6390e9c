//! The live monitoring node on ros2-client + tokio: subscriptions → [`Pipeline`] →
//! publications, everything recorded by a [`BackgroundRecorder`].
//!
//! Each received message is re-encoded to CDR once; those bytes are recorded and are what the
//! pipeline decodes, with the log time that is recorded, so `symtrack replay` of the node's bag
//! runs the identical event sequence. Names, topics, QoS and the pipeline come from the
//! parameter file's `node:` section; every parameter is declared (read-only) so the standard
//! parameter services answer `ros2 param list/get`.

use super::error::NodeError;
use super::recorder::BoundedRecorder;
use super::worker::{Done, Ingress, Job, Worker};
use crate::bag::{RecorderConfig, RecordingSummary, now_ns};
use crate::config::{DurabilityKind, LoadedParams, QosSetting, ReliabilityKind};
use crate::monitor::{Monitor, MonitorSummary, Output, Pipeline, output_cdr};
use crate::msgs::{
    AccelerationBlock, DiagnosticArray, DiagnosticStatus, Header, Imu, KeyValue, Log, PsdBands,
    RosMessage, SpectrumDeviation, Time, TrackState, TrackStateEstimate, TrainPassage, TypeInfo,
};
use futures::StreamExt;
use ros2_client::log::LogLevel;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher, rosout,
};
use serde::de::DeserializeOwned;
use std::collections::{BTreeMap, BTreeSet};
use std::net::Ipv4Addr;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// Evaluated passages the node's monitor keeps (see `MonitorConfig::max_retained_results`).
const RETAINED_RESULTS: usize = 4;

/// Logs on `/rosout` and records the same `rcl_interfaces/Log` (the node records what it says).
macro_rules! say {
    ($node:expr, $rec:expr, $lvl:expr, $($arg:tt)+) => {{
        let text = format!($($arg)+);
        rosout!($node, $lvl, "{}", text);
        if let Some(r) = $rec.as_mut() {
            let t = now_ns();
            let log = Log {
                stamp: crate::msgs::Time::from_nanos(t as i64),
                level: $lvl as u8,
                name: ros2_client::dds::RosoutRaw::base_name(&$node).to_string(),
                msg: text,
                file: file!().into(),
                function: String::new(),
                line: line!(),
            };
            r.write(ROSOUT, Log::type_info(), t, t, log.to_cdr());
        }
    }};
}

/// Topic of the node's log records.
const ROSOUT: &str = "/rosout";

/// How to run the node.
pub struct NodeRunOptions {
    pub loaded: LoadedParams,
    /// Recording settings; `None` = do not record.
    pub recording: Option<RecorderConfig>,
    /// Stop after this long (tests, demos); `None` = until SIGINT/SIGTERM.
    pub run_for: Option<Duration>,
    /// DDS domain (`ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// Restrict DDS to the loopback interface (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`).
    pub localhost_only: bool,
}

/// What the node did, printed at shutdown.
#[derive(Debug)]
pub struct NodeReport {
    pub fully_qualified_name: String,
    pub received: u64,
    pub published: u64,
    pub publish_errors: u64,
    pub summary: MonitorSummary,
    pub recording: Option<Result<RecordingSummary, String>>,
    /// Passage-start latencies: receipt of the passage to the last predicted band published (s).
    pub prediction_latency_s: Vec<f64>,
    /// For the same passages: the part of the latency spent waiting behind a track-state
    /// preparation (s). Latency minus this is the delay beyond preparation.
    pub prediction_waited_for_preparation_s: Vec<f64>,
    /// Durations of the track-state preparations run on the pipeline thread (s).
    pub track_preparation_s: Vec<f64>,
    /// Messages dropped because the ingress queue was full (and their bytes).
    pub ingress_dropped: (u64, u64),
    /// Most messages that waited for the pipeline at once.
    pub ingress_peak_messages: u64,
    /// Messages dropped because the recorder's queue was full (and their bytes).
    pub recorder_dropped: (u64, u64),
    /// Most bytes that waited for the recorder at once.
    pub recorder_peak_bytes: u64,
    /// Why the node stopped.
    pub stop_reason: String,
}

/// ROS_DOMAIN_ID (0..=232, default 0) and the localhost-only switches of ROS 2.
pub fn dds_environment() -> Result<(u16, bool), NodeError> {
    let domain = match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => {
            let d: u16 = s
                .trim()
                .parse()
                .map_err(|_| NodeError::invalid("ROS_DOMAIN_ID", &s, "an integer 0..=232"))?;
            if d > 232 {
                return Err(NodeError::invalid("ROS_DOMAIN_ID", d, "0..=232"));
            }
            d
        }
        _ => 0,
    };
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
    if range == "OFF" {
        return Err(NodeError::invalid(
            "ROS_AUTOMATIC_DISCOVERY_RANGE",
            "OFF",
            "LOCALHOST or SUBNET (OFF is not supported by RustDDS)",
        ));
    }
    let localhost =
        range == "LOCALHOST" || std::env::var("ROS_LOCALHOST_ONLY").as_deref() == Ok("1");
    Ok((domain, localhost))
}

/// One message from a subscription task: CDR bytes as recorded, or why it could not be read.
struct Incoming {
    topic: String,
    type_name: &'static str,
    info: &'static TypeInfo,
    data: Result<Vec<u8>, String>,
    publish_time_ns: Option<u64>,
}

fn type_name_of<M: RosMessage>() -> MessageTypeName {
    let mut parts = M::TYPE_NAME.split('/');
    let pkg = parts.next().unwrap_or_default();
    let name = parts.last().unwrap_or_default();
    MessageTypeName::new(pkg, name)
}

fn qos_profile(q: &QosSetting) -> ros2_client::QosProfile {
    use ros2_client::qos::{Durability, History, Reliability, WhenFull};
    ros2_client::QosProfile::subscription_default()
        .reliability(match q.reliability {
            ReliabilityKind::Reliable => Reliability::Reliable {
                when_full: WhenFull::Wait(Duration::from_millis(100)),
            },
            ReliabilityKind::BestEffort => Reliability::BestEffort,
        })
        .durability(match q.durability {
            DurabilityKind::Volatile => Durability::Volatile,
            DurabilityKind::TransientLocal => Durability::TransientLocal,
        })
        .history(History::KeepLast {
            depth: q.depth as usize,
        })
}

/// The subscriptions: one forwarding task per input topic, and what the bag declares for it.
struct Inputs {
    tx: mpsc::UnboundedSender<Incoming>,
    ingress: Arc<Ingress>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
    topics: Vec<(String, &'static TypeInfo, crate::msgs::QosProfile)>,
}

impl Inputs {
    fn subscribe<M>(
        &mut self,
        node: &mut Node,
        topic: &str,
        qos: &QosSetting,
    ) -> Result<(), NodeError>
    where
        M: RosMessage + ros2_client::Message + DeserializeOwned + Send + 'static,
    {
        let task = forward::<M>(node, topic, qos, self.tx.clone(), self.ingress.clone())?;
        self.tasks.push(task);
        self.topics
            .push((topic.to_string(), M::type_info(), qos.profile()));
        Ok(())
    }
}

/// Subscribes `topic` and forwards each message, re-encoded once to CDR, to `tx` if the
/// ingress queue has room for it (else it is dropped and counted in `ingress`).
fn forward<M>(
    node: &mut Node,
    topic: &str,
    qos: &QosSetting,
    tx: mpsc::UnboundedSender<Incoming>,
    ingress: Arc<Ingress>,
) -> Result<tokio::task::JoinHandle<()>, NodeError>
where
    M: RosMessage + ros2_client::Message + DeserializeOwned + Send + 'static,
{
    let name = Name::parse(topic).map_err(|e| NodeError::dds(format!("topic {topic}"), e))?;
    let t = node
        .create_topic(&name, type_name_of::<M>(), &qos_profile(qos))
        .map_err(|e| NodeError::dds(format!("topic {topic}"), e))?;
    let sub = node
        .create_subscription::<M>(&t, None)
        .map_err(|e| NodeError::dds(format!("subscription {topic}"), e))?;
    let topic = topic.to_string();
    Ok(tokio::spawn(async move {
        let mut stream = std::pin::pin!(sub.async_stream());
        while let Some(r) = stream.next().await {
            let item = match r {
                Ok((m, info)) => Incoming {
                    topic: topic.clone(),
                    type_name: M::TYPE_NAME,
                    info: M::type_info(),
                    data: Ok(m.to_cdr()),
                    publish_time_ns: info.source_timestamp().map(|t| t.to_nanos().max(0) as u64),
                },
                Err(e) => Incoming {
                    topic: topic.clone(),
                    type_name: M::TYPE_NAME,
                    info: M::type_info(),
                    data: Err(format!("{e:?}")),
                    publish_time_ns: None,
                },
            };
            let len = item.data.as_ref().map_or(0, Vec::len);
            if !ingress.admit(len) {
                continue;
            }
            if tx.send(item).is_err() {
                break;
            }
        }
    }))
}

fn publisher<M>(node: &mut Node, topic: &str, qos: &QosSetting) -> Result<Publisher<M>, NodeError>
where
    M: RosMessage + ros2_client::Message,
{
    let name = Name::parse(topic).map_err(|e| NodeError::dds(format!("topic {topic}"), e))?;
    let t = node
        .create_topic(&name, type_name_of::<M>(), &qos_profile(qos))
        .map_err(|e| NodeError::dds(format!("topic {topic}"), e))?;
    node.create_publisher::<M>(&t, None)
        .map_err(|e| NodeError::dds(format!("publisher {topic}"), e))
}

struct Publishers {
    predicted: Publisher<PsdBands>,
    measured: Publisher<PsdBands>,
    deviation: Publisher<SpectrumDeviation>,
    diagnostics: Publisher<DiagnosticArray>,
    /// Created only with `identification.enabled` (the only case the monitor emits it).
    track_state_estimate: Option<Publisher<TrackStateEstimate>>,
    /// The Foxglove live view (`node.foxglove.enabled`).
    #[cfg(feature = "foxglove")]
    live: Option<super::foxglove::LiveView>,
}

impl Publishers {
    /// Publishes one output on DDS (and to the live view's subscribed clients, at the log
    /// time it is recorded with): every message the node sends passes here.
    async fn publish(&self, o: Output, log_time_ns: u64) -> Result<(), NodeError> {
        #[cfg(feature = "foxglove")]
        if let Some(v) = &self.live {
            v.log_output(&o, log_time_ns);
        }
        #[cfg(not(feature = "foxglove"))]
        let _ = log_time_ns;
        let r = match o {
            Output::Predicted(m) => self
                .predicted
                .async_publish(m)
                .await
                .map_err(|e| NodeError::dds("publish", e)),
            Output::Measured(m) => self
                .measured
                .async_publish(m)
                .await
                .map_err(|e| NodeError::dds("publish", e)),
            Output::Deviation(m) => self
                .deviation
                .async_publish(m)
                .await
                .map_err(|e| NodeError::dds("publish", e)),
            Output::Diagnostics(m) => self
                .diagnostics
                .async_publish(m)
                .await
                .map_err(|e| NodeError::dds("publish", e)),
            Output::TrackStateEstimate(m) => match &self.track_state_estimate {
                Some(p) => p
                    .async_publish(m)
                    .await
                    .map_err(|e| NodeError::dds("publish", e)),
                None => Ok(()),
            },
        };
        r
    }
}

/// Runs the node until SIGINT/SIGTERM (or `run_for`), then finishes the bag and leaves the
/// DDS graph. Errors before the node is up are returned; afterwards bad input and publish or
/// recording failures are counted and logged, never fatal. The pipeline runs on its own
/// thread ([`Worker`]): a track preparation never stalls receiving, recording or signals.
pub async fn run(opts: NodeRunOptions) -> Result<NodeReport, NodeError> {
    let loaded = opts.loaded;
    let nc = loaded.params.node.clone();
    let sensors = nc.all_sensor_ids();
    if sensors.is_empty() {
        return Err(NodeError::invalid(
            "node.sensors",
            "[]",
            "configure at least one sensor (node.sensors or node.imu.<id>)",
        ));
    }
    if nc.foxglove.enabled && !cfg!(feature = "foxglove") {
        return Err(NodeError::invalid(
            "node.foxglove.enabled",
            true,
            "only in a symtrack built with the cargo feature `foxglove` \
             (cargo build --release --features foxglove)",
        ));
    }
    let spectra = loaded.params.monitoring.clone();
    let mut mcfg = loaded.monitor_config(sensors.clone());
    for w in loaded.frame_warnings(&sensors) {
        eprintln!("symtrack node: warning: {w}");
    }
    // The node publishes each result as it is made and never reads them back: keep only the
    // latest few, so memory does not grow with the number of passages (docs/robustness.md).
    mcfg.max_retained_results = Some(RETAINED_RESULTS);
    let params = crate::node::params::ros_parameters(&loaded.params);
    let monitor = Monitor::new(loaded.track_model(), spectra, mcfg)?;
    let mut pipeline = Pipeline::new(monitor, nc.pipeline.tick_s, &nc.imu_sensors())?;
    // Track receptances for the configured track state before the first passage arrives.
    pipeline.prepare();
    let initial_summary = pipeline.monitor().summary();

    // Signal streams made once, before anything is announced, keep a signal that arrives while
    // a message is being processed (a fresh `ctrl_c()` future per iteration could miss it).
    use tokio::signal::unix::{SignalKind, signal};
    let mut sigint = signal(SignalKind::interrupt()).map_err(|source| NodeError::Os {
        what: "SIGINT handler",
        source,
    })?;
    let mut sigterm = signal(SignalKind::terminate()).map_err(|source| NodeError::Os {
        what: "SIGTERM handler",
        source,
    })?;
    // Recording first: a node that cannot record must not pretend to run.
    let mut recorder = match opts.recording {
        Some(cfg) => Some(BoundedRecorder::start(cfg, nc.queues.recorder_bytes)?),
        None => None,
    };

    let mut dpb = ros2_client::dds::rustdds::DomainParticipantBuilder::new(opts.domain_id);
    if opts.localhost_only {
        dpb = dpb.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let dp = dpb
        .build()
        .map_err(|e| NodeError::dds("DDS participant", e))?;
    let ctx = Context::from_domain_participant(dp).map_err(|e| NodeError::dds("ROS context", e))?;

    let declared: BTreeMap<String, ParameterValue> = params.iter().cloned().collect();
    let mut options = NodeOptions::new().enable_rosout(true);
    for (k, v) in &params {
        options = options.declare_parameter(k, v.clone());
    }
    let frozen = declared.clone();
    options = options.parameter_validator(Box::new(move |name, v| {
        if name == "use_sim_time" && *v == ParameterValue::Boolean(false) {
            return Ok(());
        }
        match frozen.get(name) {
            Some(d) if d == v => Ok(()),
            _ => Err(format!(
                "{name}: symtrack parameters are read-only while the node runs; \
                 edit the parameter file and restart"
            )),
        }
    }));
    let node_name = NodeName::new(&nc.namespace, &nc.name)
        .map_err(|e| NodeError::dds("node.name / node.namespace", e))?;
    let mut node = ctx
        .new_node(node_name, options)
        .map_err(|e| NodeError::dds(format!("creating node {}", nc.fully_qualified_name()), e))?;
    let spinner = node.spinner().map_err(|e| NodeError::dds("spinner", e))?;
    let spin = tokio::spawn(spinner.spin());

    let ingress = Ingress::new(nc.queues.ingress_messages as u64, nc.queues.ingress_bytes);
    let (tx, mut rx) = mpsc::unbounded_channel::<Incoming>();
    let q = &nc.qos;
    let t = &nc.topics;
    let mut inputs = Inputs {
        tx,
        ingress: ingress.clone(),
        tasks: Vec::new(),
        topics: Vec::new(),
    };
    if !nc.sensors.is_empty() {
        inputs.subscribe::<AccelerationBlock>(&mut node, &t.acceleration, &q.sensor_data)?;
    }
    for c in nc.imu_sensors() {
        inputs.subscribe::<Imu>(&mut node, &c.topic, &q.sensor_data)?;
    }
    inputs.subscribe::<TrainPassage>(&mut node, &t.train_passage, &q.events)?;
    inputs.subscribe::<TrackState>(&mut node, &t.track_state, &q.track_state)?;
    let Inputs {
        tx,
        tasks,
        topics: in_topics,
        ..
    } = inputs;
    drop(tx);
    let identifying = loaded.params.identification.enabled;
    let mut out_topics = vec![
        (&t.predicted_bands, PsdBands::type_info()),
        (&t.measured_bands, PsdBands::type_info()),
        (&t.spectrum_deviation, SpectrumDeviation::type_info()),
        (&t.diagnostics, DiagnosticArray::type_info()),
    ];
    if identifying {
        out_topics.push((&t.track_state_estimate, TrackStateEstimate::type_info()));
    }
    #[allow(unused_mut)]
    let mut pubs = Publishers {
        predicted: publisher(&mut node, &t.predicted_bands, &q.outputs)?,
        measured: publisher(&mut node, &t.measured_bands, &q.outputs)?,
        deviation: publisher(&mut node, &t.spectrum_deviation, &q.outputs)?,
        diagnostics: publisher(&mut node, &t.diagnostics, &q.outputs)?,
        track_state_estimate: if identifying {
            Some(publisher(&mut node, &t.track_state_estimate, &q.outputs)?)
        } else {
            None
        },
        #[cfg(feature = "foxglove")]
        live: None,
    };
    #[cfg(feature = "foxglove")]
    if nc.foxglove.enabled {
        let channels: Vec<(String, &TypeInfo)> = in_topics
            .iter()
            .map(|(topic, info, _)| (topic.clone(), *info))
            .chain(
                out_topics
                    .iter()
                    .map(|(topic, info)| ((*topic).clone(), *info)),
            )
            .collect();
        let view = super::foxglove::LiveView::start(
            &nc.foxglove,
            &nc.fully_qualified_name(),
            &channels,
            t,
        )
        .await?;
        eprintln!(
            "symtrack node {}: foxglove live view on {} ({} channels)",
            nc.fully_qualified_name(),
            view.url(),
            channels.len()
        );
        pubs.live = Some(view);
    }
    if let Some(r) = recorder.as_mut() {
        for (topic, info, qos) in &in_topics {
            r.add_topic(topic, info, std::slice::from_ref(qos));
        }
        for (topic, info) in out_topics {
            r.add_topic(topic, info, &[q.outputs.profile()]);
        }
        // rclcpp's rosout QoS: reliable, transient local, keep last 1000.
        let mut rosout_qos = crate::msgs::QosProfile::latched();
        rosout_qos.depth = 1000;
        r.add_topic(ROSOUT, Log::type_info(), &[rosout_qos]);
    }
    let (done_tx, mut done_rx) = mpsc::unbounded_channel::<Done>();
    let worker =
        Worker::start(pipeline, ingress.clone(), done_tx).map_err(|source| NodeError::Os {
            what: "pipeline thread",
            source,
        })?;
    let fqn = nc.fully_qualified_name();
    say!(
        node,
        recorder,
        LogLevel::Info,
        "{fqn} up: {} sensors, {} parameters, recording {}",
        sensors.len(),
        params.len(),
        if recorder.is_some() { "on" } else { "off" }
    );
    eprintln!(
        "symtrack node {fqn}: ready (domain {}, {} sensors: {}; recording {})",
        opts.domain_id,
        sensors.len(),
        sensors.join(", "),
        recorder
            .as_ref()
            .map_or("off".to_string(), |_| "on".to_string())
    );

    let mut report = NodeReport {
        fully_qualified_name: fqn.clone(),
        received: 0,
        published: 0,
        publish_errors: 0,
        summary: initial_summary,
        recording: None,
        prediction_latency_s: Vec::new(),
        prediction_waited_for_preparation_s: Vec::new(),
        track_preparation_s: Vec::new(),
        ingress_dropped: (0, 0),
        ingress_peak_messages: 0,
        recorder_dropped: (0, 0),
        recorder_peak_bytes: 0,
        stop_reason: String::new(),
    };
    let mut logged_causes: BTreeSet<String> = BTreeSet::new();
    let mut logged_record_error = false;
    let tick_period = Duration::from_secs_f64((nc.pipeline.tick_s / 4.0).clamp(0.01, 0.25));
    let mut tick = tokio::time::interval(tick_period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let flush_every = Duration::from_secs_f64(nc.recording.flush_interval_s);
    let mut last_flush = Instant::now();
    let deadline = opts.run_for.map(|d| tokio::time::Instant::now() + d);
    let sleep_until = async move {
        match deadline {
            Some(d) => tokio::time::sleep_until(d).await,
            None => std::future::pending::<()>().await,
        }
    };
    tokio::pin!(sleep_until);
    // Log times given to the pipeline, never decreasing: recording order = processing order.
    let mut last_log_ns = 0u64;
    let mut queue_status = QueueStatus::default();

    loop {
        tokio::select! {
            _ = sigint.recv() => { report.stop_reason = "SIGINT".into(); break; }
            _ = sigterm.recv() => { report.stop_reason = "SIGTERM".into(); break; }
            _ = &mut sleep_until => { report.stop_reason = "run time elapsed".into(); break; }
            _ = tick.tick() => {
                last_log_ns = last_log_ns.max(now_ns());
                worker.send(Job::Advance(last_log_ns));
                if let Some(r) = recorder.as_mut() && last_flush.elapsed() >= flush_every {
                    r.flush();
                    last_flush = Instant::now();
                }
                let now = QueueStatus::now(&ingress, recorder.as_ref());
                if now.drops() > queue_status.drops() {
                    say!(
                        node,
                        recorder,
                        LogLevel::Warn,
                        "queues full: {} messages dropped at ingress ({} bytes), {} not recorded ({} bytes) so far (node.queues; reported in {})",
                        now.ingress.0, now.ingress.1, now.recorder.0, now.recorder.1, nc.topics.diagnostics
                    );
                    queue_status = now;
                }
            }
            inc = rx.recv() => {
                let Some(inc) = inc else { report.stop_reason = "all subscriptions closed".into(); break; };
                let received = Instant::now();
                report.received += 1;
                last_log_ns = last_log_ns.max(now_ns());
                let t = last_log_ns;
                match inc.data {
                    Ok(data) => {
                        #[cfg(feature = "foxglove")]
                        if let Some(v) = &pubs.live {
                            v.log(&inc.topic, t, &data);
                        }
                        if let Some(r) = recorder.as_mut() {
                            r.write(&inc.topic, inc.info, t, inc.publish_time_ns.unwrap_or(t), data.clone());
                        }
                        worker.send(Job::Message {
                            topic: inc.topic,
                            type_name: inc.type_name,
                            data,
                            log_time_ns: t,
                            received,
                        });
                    }
                    Err(e) => {
                        ingress.release(0);
                        worker.send(Job::Undecodable);
                        if logged_causes.insert(format!("undecodable:{}", inc.topic)) {
                            say!(node, recorder, LogLevel::Warn, "undecodable message on {}: {e} (logged once per topic)", inc.topic);
                        }
                    }
                }
            }
            done = done_rx.recv() => {
                let Some(done) = done else { report.stop_reason = "pipeline thread ended".into(); break; };
                let had_ticks = done.emitted.iter().any(|e| matches!(e.output, Output::Diagnostics(_)));
                handle_done(done, &nc, &node, &mut recorder, &pubs, &mut report, &mut logged_causes).await;
                if had_ticks && queue_status.drops() > 0 {
                    let st = queue_status_message(&fqn, last_log_ns, &QueueStatus::now(&ingress, recorder.as_ref()));
                    publish_own(Output::Diagnostics(st), last_log_ns, &nc, &mut recorder, &pubs, &mut report).await;
                }
            }
        }
        if !logged_record_error && let Some(err) = recorder.as_ref().and_then(|r| r.error()) {
            logged_record_error = true;
            say!(
                node,
                recorder,
                LogLevel::Error,
                "recording failed: {err}; the node keeps monitoring"
            );
        }
    }

    // Shutdown: stop receiving, let the pipeline work off what is queued, evaluate what is
    // pending, publish it, finish the bag, leave the graph.
    for t in tasks {
        t.abort();
    }
    drop(rx);
    worker.send(Job::Finish(last_log_ns.max(now_ns())));
    while let Some(done) = done_rx.recv().await {
        let finished = done.finished;
        handle_done(
            done,
            &nc,
            &node,
            &mut recorder,
            &pubs,
            &mut report,
            &mut logged_causes,
        )
        .await;
        if finished {
            break;
        }
    }
    worker.join();
    let qs = QueueStatus::now(&ingress, recorder.as_ref());
    report.ingress_dropped = qs.ingress;
    report.recorder_dropped = qs.recorder;
    report.ingress_peak_messages = ingress
        .peak_messages
        .load(std::sync::atomic::Ordering::Relaxed);
    report.recorder_peak_bytes = recorder.as_ref().map_or(0, |r| r.peak_queued_bytes());
    report.recording = recorder.map(BoundedRecorder::finish);
    #[cfg(feature = "foxglove")]
    if let Some(v) = pubs.live.take() {
        eprintln!(
            "symtrack node {fqn}: foxglove live view: {} messages sent to subscribed clients",
            v.logged()
        );
        v.stop().await;
    }
    node.stop_spinner();
    let _ = tokio::time::timeout(Duration::from_secs(1), spin).await;
    drop(pubs);
    drop(node);
    drop(ctx);
    Ok(report)
}

/// Drop counts of the node's queues: (messages, bytes) at ingress and at the recorder.
#[derive(Clone, Copy, Debug, Default)]
struct QueueStatus {
    ingress: (u64, u64),
    recorder: (u64, u64),
}

impl QueueStatus {
    fn now(ingress: &Ingress, recorder: Option<&BoundedRecorder>) -> QueueStatus {
        QueueStatus {
            ingress: ingress.drops(),
            recorder: recorder.map_or((0, 0), BoundedRecorder::dropped),
        }
    }

    fn drops(&self) -> u64 {
        self.ingress.0 + self.recorder.0
    }
}

/// The node's own diagnostics status (`<node>: queues`, WARN), published next to the
/// pipeline's diagnostics once anything was dropped. Kept out of the pipeline's messages so
/// a replay of the bag still reproduces those exactly.
fn queue_status_message(fqn: &str, t_ns: u64, s: &QueueStatus) -> DiagnosticArray {
    let kv = |k: &str, v: u64| KeyValue {
        key: k.into(),
        value: v.to_string(),
    };
    DiagnosticArray {
        header: Header {
            stamp: Time::from_nanos(t_ns as i64),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: format!("{fqn}: queues"),
            message: "messages dropped: a queue was full (see node.queues)".into(),
            hardware_id: String::new(),
            values: vec![
                kv("ingress_dropped", s.ingress.0),
                kv("ingress_dropped_bytes", s.ingress.1),
                kv("recorder_dropped", s.recorder.0),
                kv("recorder_dropped_bytes", s.recorder.1),
            ],
        }],
    }
}

/// Records and publishes one output the node made itself.
async fn publish_own(
    o: Output,
    t_ns: u64,
    nc: &crate::config::NodeConfig,
    recorder: &mut Option<BoundedRecorder>,
    pubs: &Publishers,
    report: &mut NodeReport,
) {
    if let Some(r) = recorder.as_mut() {
        let (info, data) = output_cdr(&o);
        r.write(nc.topics.of(&o), &info, t_ns, now_ns(), data);
    }
    match pubs.publish(o, t_ns).await {
        Ok(()) => report.published += 1,
        Err(_) => report.publish_errors += 1,
    }
}

/// Records and publishes what the pipeline produced for one job, logs verdicts, bad input
/// and track preparations, and keeps the latency figures.
async fn handle_done(
    done: Done,
    nc: &crate::config::NodeConfig,
    node: &Node,
    recorder: &mut Option<BoundedRecorder>,
    pubs: &Publishers,
    report: &mut NodeReport,
    logged_causes: &mut BTreeSet<String>,
) {
    if let Some(s) = done.track_prepared_s {
        report.track_preparation_s.push(s);
        say!(
            *node,
            recorder,
            LogLevel::Info,
            "track state handled in {:.1} ms on the pipeline thread (track preparation)",
            s * 1e3
        );
    }
    let had_prediction = done
        .emitted
        .iter()
        .any(|e| matches!(e.output, Output::Predicted(_)));
    for e in done.emitted {
        if let Some(r) = recorder.as_mut() {
            let (info, data) = output_cdr(&e.output);
            r.write(
                nc.topics.of(&e.output),
                &info,
                e.log_time_ns,
                now_ns(),
                data,
            );
        }
        if let Output::TrackStateEstimate(m) = &e.output
            && m.decision == TrackStateEstimate::DECISION_CHANGED
        {
            say!(
                *node,
                recorder,
                LogLevel::Warn,
                "passage {}: track changed (likelihood ratio {:.1} > {:.2})",
                m.passage_id,
                m.glrt_statistic,
                m.glrt_threshold
            );
        }
        if let Output::Deviation(d) = &e.output
            && d.verdict > 0
        {
            say!(
                *node,
                recorder,
                if d.verdict >= 2 {
                    LogLevel::Error
                } else {
                    LogLevel::Warn
                },
                "passage {} sensor {}: {} of {} bands flagged",
                d.passage_id,
                d.sensor_id,
                d.n_flagged,
                d.n_tested
            );
        }
        match pubs.publish(e.output, e.log_time_ns).await {
            Ok(()) => report.published += 1,
            Err(err) => {
                report.publish_errors += 1;
                if logged_causes.insert("publish".into()) {
                    say!(
                        *node,
                        recorder,
                        LogLevel::Warn,
                        "publish failed: {err} (logged once)"
                    );
                }
            }
        }
    }
    if had_prediction && let Some(t0) = done.passage_received {
        report.prediction_latency_s.push(t0.elapsed().as_secs_f64());
        report
            .prediction_waited_for_preparation_s
            .push(done.waited_for_preparation_s);
    }
    if let Some(s) = done.summary {
        for (cause, n) in &s.bad {
            if logged_causes.insert(cause.clone()) {
                say!(
                    *node,
                    recorder,
                    LogLevel::Warn,
                    "bad input: {cause} ({n} so far; counted in /diagnostics, logged once per cause)"
                );
            }
        }
        report.summary = s;
    }
}
