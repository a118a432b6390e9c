//! The node's Foxglove live view (`node.foxglove`), end to end inside a private network
//! namespace: `symtrack node` with the view enabled on an ephemeral port, a WebSocket client
//! (tungstenite, subprotocol `foxglove.sdk.v1`, the protocol parsed here by hand from its
//! specification, not with the `foxglove` crate's own types), and a ros2-client publisher that
//! drives one passage with a strong band fault on two sensors.
//!
//! Checked:
//! * the advertised channels are exactly the node's topics (3 inputs, 4 outputs), each with
//!   encoding `cdr`, schema encoding `ros2msg`, schema name = the ROS type, and schema text
//!   equal to `symtrack::msgs` [`TypeInfo`] of that type and to the schema the node's own bag
//!   recorded for the topic;
//! * after subscribing, the client receives every message the node recorded on the input,
//!   band and deviation topics, the same bytes at the same log times in the same order, and a
//!   contiguous run of the recorded diagnostics (the ones before the subscription, and maybe
//!   the last ones at shutdown, are not sent);
//! * decoded with the crate's CDR decoders, the predicted bands, measured bands and
//!   deviations are those of the sent passage and both sensors, and the fault is flagged.
//!
//! Evidence kind: system test of the transport (plumbing): the reference is the node's bag,
//! i.e. what the node recorded and published on DDS (`tests/node_live.rs` shows the bag equals
//! DDS and the library). The verdict check uses an injected +13 dB fault, independent of the
//! live view. Every process started (the node) is stopped; the client thread ends when the
//! node closes the connection.
#![cfg(feature = "foxglove")]

mod netns;
mod node_process;

use node_process::{NodeProcess, run_folder};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, Publisher};
use serde_json::{Value, json};
use std::collections::{BTreeMap, BTreeSet};
use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};
use symtrack::bag::{BagReader, now_ns};
use symtrack::msgs::{
    AccelerationBlock, DiagnosticArray, PsdBands, RosMessage, SpectrumDeviation, TrackState,
    TrainPassage, TypeInfo,
};
use symtrack::simulation::demo::{BandFault, DemoPassage, DemoSpec, demo_messages};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;

const PASSAGE_SPEED_MPS: f64 = 20.0;

fn overrides() -> Vec<String> {
    vec![
        "node.namespace=/fox".into(),
        "node.pipeline.tick_s=0.5".into(),
        "node.pipeline.finalize_delay_s=0.5".into(),
        // Reliable sensor data: the bag and the live view must see every block.
        "node.qos.sensor_data.reliability=reliable".into(),
        // The demo records are drawn from the vehicle-frame spectrum.
        "wayside.sensors.rail_z_1.frame=vehicle".into(),
        "wayside.sensors.rail_z_2.frame=vehicle".into(),
        "node.foxglove.enabled=true".into(),
        "node.foxglove.port=0".into(),
    ]
}

/// One WebSocket message data frame: subscription id, log time, payload.
struct Frame {
    subscription: u32,
    log_time_ns: u64,
    data: Vec<u8>,
}

/// What the client saw: JSON text messages, binary message data.
#[derive(Default)]
struct Seen {
    texts: Vec<Value>,
    frames: Vec<Frame>,
}

/// Parses a binary server message: opcode 1 = message data (u32 subscription id, u64 log
/// time, payload, little endian), as the Foxglove WebSocket protocol specifies.
fn message_data(b: &[u8]) -> Option<Frame> {
    if b.len() < 13 || b[0] != 1 {
        return None;
    }
    Some(Frame {
        subscription: u32::from_le_bytes(b[1..5].try_into().unwrap()),
        log_time_ns: u64::from_le_bytes(b[5..13].try_into().unwrap()),
        data: b[13..].to_vec(),
    })
}

fn ros_type<M: RosMessage>() -> MessageTypeName {
    let parts: Vec<&str> = M::TYPE_NAME.split('/').collect();
    MessageTypeName::new(parts[0], parts[2])
}

#[test]
fn live_view_serves_the_node_topics() {
    if !netns::enter("live_view_serves_the_node_topics") {
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let loaded = symtrack::config::load(&root.join("config/site.yaml"), &overrides()).unwrap();
    let topics = loaded.params.node.topics.clone();
    let dir = std::env::temp_dir().join(format!("symtrack-foxglove-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut args: Vec<String> = ["--params-file", "config/site.yaml"]
        .map(String::from)
        .to_vec();
    for o in overrides() {
        args.extend(["--set".to_string(), o]);
    }
    args.extend(["--record-dir".to_string(), dir.display().to_string()]);
    args.extend(["--run-for", "90"].map(String::from));
    let mut node = NodeProcess::start(&args);
    assert!(
        node.wait_for_line(": ready", Duration::from_secs(60)),
        "node did not become ready: {:?}",
        node.log
    );
    let url = node
        .log
        .iter()
        .find_map(|l| {
            let i = l.find("foxglove live view on ws://")?;
            l[i + "foxglove live view on ".len()..]
                .split_whitespace()
                .next()
                .map(str::to_string)
        })
        .unwrap_or_else(|| panic!("no live view line: {:?}", node.log));
    println!("live view at {url}");

    // The WebSocket client, on its own thread until the node closes the connection.
    let host_port = url.trim_start_matches("ws://").to_string();
    let stream = TcpStream::connect(&host_port).expect("TCP connect to the live view");
    stream
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let mut req = url.as_str().into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, resp) = tungstenite::client(req, stream).expect("WebSocket handshake");
    assert_eq!(
        resp.headers()
            .get("sec-websocket-protocol")
            .and_then(|v| v.to_str().ok()),
        Some("foxglove.sdk.v1")
    );
    let read = |ws: &mut tungstenite::WebSocket<TcpStream>, seen: &mut Seen| -> bool {
        match ws.read() {
            Ok(Message::Text(t)) => {
                seen.texts
                    .push(serde_json::from_str(&t).expect("JSON text message"));
                true
            }
            Ok(Message::Binary(b)) => {
                if let Some(f) = message_data(&b) {
                    seen.frames.push(f);
                }
                true
            }
            Ok(_) => true,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                true
            }
            Err(_) => false,
        }
    };
    // Server info and the advertisements arrive right after the handshake.
    let mut seen = Seen::default();
    let end = Instant::now() + Duration::from_secs(10);
    let advertised = |seen: &Seen| -> Vec<Value> {
        seen.texts
            .iter()
            .filter(|t| t["op"] == "advertise")
            .flat_map(|t| t["channels"].as_array().cloned().unwrap_or_default())
            .collect()
    };
    while advertised(&seen).len() < 7 && Instant::now() < end {
        assert!(read(&mut ws, &mut seen), "connection closed early");
    }
    assert!(
        seen.texts.iter().any(|t| t["op"] == "serverInfo"),
        "serverInfo: {:?}",
        seen.texts
    );
    let channels = advertised(&seen);
    let expect: BTreeMap<&str, &TypeInfo> = [
        (topics.acceleration.as_str(), AccelerationBlock::type_info()),
        (topics.train_passage.as_str(), TrainPassage::type_info()),
        (topics.track_state.as_str(), TrackState::type_info()),
        (topics.predicted_bands.as_str(), PsdBands::type_info()),
        (topics.measured_bands.as_str(), PsdBands::type_info()),
        (
            topics.spectrum_deviation.as_str(),
            SpectrumDeviation::type_info(),
        ),
        (topics.diagnostics.as_str(), DiagnosticArray::type_info()),
    ]
    .into_iter()
    .collect();
    let got_topics: BTreeSet<&str> = channels
        .iter()
        .map(|c| c["topic"].as_str().unwrap())
        .collect();
    assert_eq!(
        got_topics,
        expect.keys().copied().collect::<BTreeSet<_>>(),
        "advertised topics"
    );
    assert_eq!(channels.len(), 7, "one channel per topic");
    let mut topic_of: BTreeMap<u64, String> = BTreeMap::new();
    for c in &channels {
        let topic = c["topic"].as_str().unwrap();
        let info = expect[topic];
        assert_eq!(c["encoding"], "cdr", "{topic}");
        assert_eq!(c["schemaEncoding"], "ros2msg", "{topic}");
        assert_eq!(c["schemaName"].as_str(), Some(info.type_name.as_str()));
        assert_eq!(c["schema"].as_str(), Some(info.schema.as_str()), "{topic}");
        topic_of.insert(c["id"].as_u64().unwrap(), topic.to_string());
    }

    // Subscribe to everything; subscription id i ↔ channel.
    let subs: Vec<Value> = topic_of
        .keys()
        .enumerate()
        .map(|(i, id)| json!({"id": i as u32, "channelId": id}))
        .collect();
    let sub_topic: BTreeMap<u32, String> = topic_of
        .values()
        .enumerate()
        .map(|(i, t)| (i as u32, t.clone()))
        .collect();
    ws.send(Message::Text(
        json!({"op": "subscribe", "subscriptions": subs})
            .to_string()
            .into(),
    ))
    .unwrap();
    // Reads until the node closes the connection at shutdown.
    let reader = std::thread::spawn(move || {
        while read(&mut ws, &mut seen) {}
        seen
    });

    // One passage with a strong band fault, published in real time over DDS.
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let passage_id;
    {
        let _guard = rt.enter();
        let ctx = Context::new().expect("DDS context");
        let mut client = ctx
            .new_node(
                NodeName::new("/fox_client", "feeder").unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap();
        let spin = rt.spawn(client.spinner().unwrap().spin());
        use ros2_client::qos::{Durability, History, WhenFull};
        let reliable = ros2_client::QosProfile::publisher_default()
            .reliability_reliable(WhenFull::Wait(Duration::from_millis(500)))
            .history(History::KeepLast { depth: 200 });
        let topic = |client: &mut ros2_client::Node, name: &str, t, q: &ros2_client::QosProfile| {
            client
                .create_topic(&Name::parse(name).unwrap(), t, q)
                .unwrap()
        };
        let t_acc = topic(
            &mut client,
            &topics.acceleration,
            ros_type::<AccelerationBlock>(),
            &reliable,
        );
        let t_pas = topic(
            &mut client,
            &topics.train_passage,
            ros_type::<TrainPassage>(),
            &reliable,
        );
        let t_trk = topic(
            &mut client,
            &topics.track_state,
            ros_type::<TrackState>(),
            &reliable
                .clone()
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 1 }),
        );
        let p_acc: Publisher<AccelerationBlock> = client.create_publisher(&t_acc, None).unwrap();
        let p_pas: Publisher<TrainPassage> = client.create_publisher(&t_pas, None).unwrap();
        let p_trk: Publisher<TrackState> = client.create_publisher(&t_trk, None).unwrap();
        rt.block_on(async {
            tokio::time::timeout(Duration::from_secs(30), async {
                p_acc.wait_for_subscription(&client).await;
                p_pas.wait_for_subscription(&client).await;
                p_trk.wait_for_subscription(&client).await;
            })
            .await
            .expect("node and feeder did not match within 30 s");
        });
        let spec = DemoSpec {
            sensors: vec!["rail_z_1".into(), "rail_z_2".into()],
            sample_rate_hz: 5000.0,
            block_len: 512,
            passage_s: 2.5,
            gap_s: 1.0,
            floor_psd: 1e-8,
            passages: vec![DemoPassage {
                speed_mps: PASSAGE_SPEED_MPS,
                generator: loaded.track_model().inputs.track.generator.is_some(),
                fault: Some(BandFault::strong()),
            }],
            seed: 13,
            t0_ns: (now_ns() + 500_000_000) as i64,
        };
        let msgs = demo_messages(&loaded.track_model(), &spec).unwrap();
        let base = msgs.iter().map(|m| m.log_time_ns).min().unwrap();
        let start = Instant::now() + Duration::from_nanos(base.saturating_sub(now_ns()));
        let mut id = None;
        rt.block_on(async {
            for m in &msgs {
                let at = start + Duration::from_nanos(m.log_time_ns - base);
                tokio::time::sleep_until(tokio::time::Instant::from_std(at)).await;
                match m.info.type_name.as_str() {
                    t if t == AccelerationBlock::TYPE_NAME => p_acc
                        .async_publish(AccelerationBlock::from_cdr(&m.data).unwrap())
                        .await
                        .unwrap(),
                    t if t == TrainPassage::TYPE_NAME => {
                        let p = TrainPassage::from_cdr(&m.data).unwrap();
                        id = Some(p.passage_id.clone());
                        p_pas.async_publish(p).await.unwrap()
                    }
                    t if t == TrackState::TYPE_NAME => p_trk
                        .async_publish(TrackState::from_cdr(&m.data).unwrap())
                        .await
                        .unwrap(),
                    t => panic!("unexpected demo type {t}"),
                }
            }
        });
        passage_id = id.expect("the demo has a passage");
        // The passage is evaluated finalize_delay_s after its end; then one more tick.
        std::thread::sleep(Duration::from_secs(3));
        client.stop_spinner();
        let _ = rt.block_on(async { tokio::time::timeout(Duration::from_secs(1), spin).await });
    }
    let (status, log) = node.stop("INT");
    println!("node stderr:\n  {}", log.join("\n  "));
    assert_eq!(status, Some(0), "node exit status");
    let seen = reader.join().expect("client thread");

    // Live view vs the node's bag, topic by topic.
    let bag: Vec<_> = BagReader::open([run_folder(&dir)])
        .expect("node bag")
        .map(|m| m.expect("bag message"))
        .collect();
    let recorded_schema: BTreeMap<&str, &str> = bag
        .iter()
        .map(|m| (m.topic(), m.channel.schema.as_str()))
        .collect();
    for (topic, schema) in &recorded_schema {
        if let Some(info) = expect.get(topic) {
            assert_eq!(*schema, info.schema, "bag schema of {topic}");
        }
    }
    let live = |topic: &str| -> Vec<(u64, &[u8])> {
        seen.frames
            .iter()
            .filter(|f| sub_topic[&f.subscription] == topic)
            .map(|f| (f.log_time_ns, f.data.as_slice()))
            .collect()
    };
    let recorded = |topic: &str| -> Vec<(u64, &[u8])> {
        bag.iter()
            .filter(|m| m.topic() == topic)
            .map(|m| (m.log_time_ns, m.data.as_slice()))
            .collect()
    };
    for topic in [
        &topics.acceleration,
        &topics.train_passage,
        &topics.track_state,
        &topics.predicted_bands,
        &topics.measured_bands,
        &topics.spectrum_deviation,
    ] {
        let (l, r) = (live(topic), recorded(topic));
        println!("{topic}: {} live, {} recorded", l.len(), r.len());
        assert!(!r.is_empty(), "{topic}: nothing recorded");
        assert!(l == r, "{topic}: live view differs from the bag");
    }
    let (l, r) = (live(&topics.diagnostics), recorded(&topics.diagnostics));
    println!(
        "{}: {} live, {} recorded",
        topics.diagnostics,
        l.len(),
        r.len()
    );
    assert!(!l.is_empty(), "no diagnostics on the live view");
    assert!(
        r.windows(l.len()).any(|w| w == l.as_slice()),
        "live diagnostics are not a contiguous run of the recorded ones"
    );

    // Content, decoded with the crate's CDR decoders.
    let sensors = BTreeSet::from(["rail_z_1".to_string(), "rail_z_2".to_string()]);
    for topic in [&topics.predicted_bands, &topics.measured_bands] {
        let bands: Vec<PsdBands> = live(topic)
            .iter()
            .map(|(_, d)| PsdBands::from_cdr(d).unwrap())
            .collect();
        assert_eq!(bands.len(), 2, "{topic}: one message per sensor");
        assert!(bands.iter().all(|b| b.passage_id == passage_id));
        let ids: BTreeSet<String> = bands.iter().map(|b| b.channel.clone()).collect();
        assert_eq!(ids, sensors, "{topic}");
    }
    let devs: Vec<SpectrumDeviation> = live(&topics.spectrum_deviation)
        .iter()
        .map(|(_, d)| SpectrumDeviation::from_cdr(d).unwrap())
        .collect();
    assert_eq!(devs.len(), 2, "one deviation per sensor");
    for d in &devs {
        assert_eq!(d.passage_id, passage_id);
        assert!(
            d.verdict > 0 && d.n_flagged > 0,
            "the +13 dB fault is flagged on {}: verdict {}, {} of {} bands",
            d.sensor_id,
            d.verdict,
            d.n_flagged,
            d.n_tested
        );
    }
    assert!(
        log.iter()
            .any(|l| l.contains("foxglove live view:") && l.contains("messages sent")),
        "shutdown line of the live view"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
