//! End-to-end test of the live node (`symtrack node`) inside a private network namespace.
//!
//! The test process re-executes itself under `unshare -n` (loopback only, multicast route on
//! `lo` for RustDDS self-delivery), starts the node binary, and talks to it with ros2-client:
//! it publishes a track state, two passages (healthy, and with a strong +13 dB band fault)
//! and the two sensors' acceleration blocks in real time, interleaved with every kind of bad
//! message, and receives predicted bands, measured bands, deviations and diagnostics.
//!
//! Checked against the library, computed on the same data:
//! * what the node published = [`Pipeline`] run on the messages as sent (predicted bands up to
//!   their header stamp, which is the node's receipt time; measured bands and deviations
//!   exactly, CDR bytes compared, so NaN = NaN);
//! * live vs replay: [`Pipeline`] run on the node's own bag gives byte-identical predicted
//!   bands, measured bands and deviations, and identical diagnostics up to the last input;
//! * the bag holds every message sent (recording went on through the bad messages), the bad
//!   messages are counted per cause in /diagnostics, the node exits 0 on SIGINT.
#![cfg(feature = "node")]

mod netns;
mod node_process;

use node_process::{NodeProcess, run_folder};

use futures::StreamExt;
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, Publisher};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use symtrack::bag::{BagReader, now_ns};
use symtrack::config::LoadedParams;
use symtrack::monitor::{Monitor, Output, Pipeline, decode_event};
use symtrack::msgs::{
    AccelerationBlock, DiagnosticArray, Header, PsdBands, RosMessage, SpectrumDeviation, Time,
    TrackState, TrainPassage,
};
use symtrack::simulation::demo::{BandFault, DemoPassage, DemoSpec, demo_messages};

const NAMESPACE: &str = "/e2e";

fn overrides() -> Vec<String> {
    vec![
        format!("node.namespace={NAMESPACE}"),
        "node.pipeline.tick_s=0.5".into(),
        "node.pipeline.finalize_delay_s=0.5".into(),
        "node.pipeline.stale_timeout_s=3.0".into(),
        // Reliable sensor data: outputs are compared with the library bit for bit, so no block
        // may be lost (best-effort delivery is exercised by the replay --rate test below).
        "node.qos.sensor_data.reliability=reliable".into(),
        // The scenario's records are drawn from the vehicle-frame spectrum (DemoSpec): judge
        // them in that frame, not as the fixed wayside sensors site.yaml configures.
        "wayside.sensors.rail_z_1.frame=vehicle".into(),
        "wayside.sensors.rail_z_2.frame=vehicle".into(),
    ]
}

fn loaded() -> LoadedParams {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    symtrack::config::load(&root.join("config/site.yaml"), &overrides()).expect("site.yaml")
}

fn pipeline(loaded: &LoadedParams) -> Pipeline {
    let node = &loaded.params.node;
    let cfg = loaded.monitor_config(node.all_sensor_ids());
    let monitor =
        Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), cfg).unwrap();
    Pipeline::new(monitor, node.pipeline.tick_s, &node.imu_sensors()).unwrap()
}

/// One message to send: topic, type, offset from the start (ns), CDR bytes.
#[derive(Clone)]
struct ToSend {
    topic: String,
    type_name: &'static str,
    offset_ns: u64,
    data: Vec<u8>,
}

fn header(ns: i64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(ns),
        frame_id: frame.into(),
    }
}

/// The demo scenario starting at `t0_ns` plus one message of every bad kind, sorted by time;
/// offsets count from the returned base time (the earliest message, ns since the epoch).
fn scenario(loaded: &LoadedParams, t0_ns: i64) -> (u64, Vec<ToSend>) {
    let p = |v, generator, fault| DemoPassage {
        speed_mps: v,
        generator,
        fault,
    };
    let spec = DemoSpec {
        sensors: vec!["rail_z_1".into(), "rail_z_2".into()],
        sample_rate_hz: 5000.0,
        block_len: 512,
        passage_s: 2.5,
        gap_s: 1.5,
        floor_psd: 1e-8,
        passages: vec![
            p(18.0, false, None),
            p(22.0, true, Some(BandFault::strong())),
        ],
        seed: 11,
        t0_ns,
    };
    let topics = &loaded.params.node.topics;
    let demo = demo_messages(&loaded.track_model(), &spec).unwrap();
    let base = demo
        .iter()
        .map(|m| m.log_time_ns)
        .min()
        .unwrap()
        .min(t0_ns as u64);
    let at_t0 = t0_ns as u64 - base;
    // The second passage runs with the generator installed: its TrackState is moved to 2 ms
    // before the passage message, so the passage arrives while the node prepares the new
    // track (the node must serve it with that track, and no later than 20 ms after the
    // preparation).
    let mut demo = demo;
    let t_pas2 = demo
        .iter()
        .filter(|m| m.info.type_name == TrainPassage::TYPE_NAME)
        .nth(1)
        .map(|m| m.log_time_ns)
        .unwrap();
    let switch = demo
        .iter()
        .rposition(|m| m.info.type_name == TrackState::TYPE_NAME)
        .unwrap();
    assert!(
        TrackState::from_cdr(&demo[switch].data)
            .unwrap()
            .generator_installed,
        "the last track state switches the generator on"
    );
    demo[switch].log_time_ns = t_pas2 - 2_000_000;
    let mut out: Vec<ToSend> = demo
        .into_iter()
        .map(|m| {
            let type_name = match m.info.type_name.as_str() {
                n if n == AccelerationBlock::TYPE_NAME => AccelerationBlock::TYPE_NAME,
                n if n == TrainPassage::TYPE_NAME => TrainPassage::TYPE_NAME,
                n if n == TrackState::TYPE_NAME => TrackState::TYPE_NAME,
                n => panic!("unexpected demo type {n}"),
            };
            let topic = match type_name {
                t if t == AccelerationBlock::TYPE_NAME => &topics.acceleration,
                t if t == TrainPassage::TYPE_NAME => &topics.train_passage,
                _ => &topics.track_state,
            };
            ToSend {
                topic: topic.clone(),
                type_name,
                offset_ns: m.log_time_ns - base,
                data: m.data,
            }
        })
        .collect();
    // Bad input, in the quiet time before the first passage (0.4 … 0.9 s).
    let block = |id: &str, rate: f64, samples: Vec<f32>| AccelerationBlock {
        header: header(t0_ns + 400_000_000, id),
        sensor_id: id.into(),
        axis: AccelerationBlock::AXIS_Z,
        sample_rate_hz: rate,
        sequence: 1_000_000,
        full_scale_mps2: 0.0,
        samples_mps2: samples,
    };
    let passage = |id: &str, speed: f64, start: i64, end: i64| TrainPassage {
        header: header(t0_ns + 400_000_000, ""),
        passage_id: id.into(),
        train_id: "bad".into(),
        speed_mps: speed,
        passage_start: Time::from_nanos(t0_ns + start),
        passage_end: Time::from_nanos(t0_ns + end),
        ..Default::default()
    };
    let bad: Vec<(&'static str, &String, Vec<u8>)> = vec![
        (
            AccelerationBlock::TYPE_NAME,
            &topics.acceleration,
            block("rail_z_1", 5000.0, vec![0.1, f32::NAN, 0.2]).to_cdr(),
        ),
        (
            AccelerationBlock::TYPE_NAME,
            &topics.acceleration,
            block("rail_z_2", 0.0, vec![0.1; 16]).to_cdr(),
        ),
        (
            AccelerationBlock::TYPE_NAME,
            &topics.acceleration,
            block("rail_z_2", -5000.0, vec![0.1; 16]).to_cdr(),
        ),
        (
            AccelerationBlock::TYPE_NAME,
            &topics.acceleration,
            block("rail_z_1", 5000.0, vec![]).to_cdr(),
        ),
        (
            AccelerationBlock::TYPE_NAME,
            &topics.acceleration,
            block("rail_z_9", 5000.0, vec![0.1; 16]).to_cdr(),
        ),
        (
            TrainPassage::TYPE_NAME,
            &topics.train_passage,
            passage("bad-speed-0", 0.0, 0, 1).to_cdr(),
        ),
        (
            TrainPassage::TYPE_NAME,
            &topics.train_passage,
            passage("bad-speed-absurd", 9.0e3, 0, 1).to_cdr(),
        ),
        (
            TrainPassage::TYPE_NAME,
            &topics.train_passage,
            passage("bad-end", 12.0, 900_000_000, 800_000_000).to_cdr(),
        ),
    ];
    for (i, (type_name, topic, data)) in bad.into_iter().enumerate() {
        out.push(ToSend {
            topic: topic.clone(),
            type_name,
            offset_ns: at_t0 + 400_000_000 + 50_000_000 * i as u64,
            data,
        });
    }
    out.sort_by_key(|m| m.offset_ns);
    (base, out)
}

/// Library run on the sent messages with their scheduled times.
fn expected(loaded: &LoadedParams, msgs: &[ToSend], t0_ns: u64) -> Vec<Output> {
    let mut p = pipeline(loaded);
    let mut out = Vec::new();
    for m in msgs {
        let (_, e) = p.message(&m.topic, m.type_name, &m.data, t0_ns + m.offset_ns);
        out.extend(e.into_iter().map(|e| e.output));
    }
    out.extend(p.finish(0).into_iter().map(|e| e.output));
    out
}

fn cdr(o: &Output) -> Vec<u8> {
    symtrack::monitor::output_cdr(o).1
}

/// Predicted bands without the header (its stamp is the receipt time of the passage).
fn without_header(o: &Output) -> Vec<u8> {
    match o {
        Output::Predicted(p) => PsdBands {
            header: Header::default(),
            ..p.clone()
        }
        .to_cdr(),
        o => cdr(o),
    }
}

fn of_kind<'a>(outs: &'a [Output], kind: &str) -> Vec<&'a Output> {
    outs.iter()
        .filter(|o| {
            matches!(
                (kind, o),
                ("predicted", Output::Predicted(_))
                    | ("measured", Output::Measured(_))
                    | ("deviation", Output::Deviation(_))
                    | ("diagnostics", Output::Diagnostics(_))
            )
        })
        .collect()
}

fn ros_type<M: RosMessage>() -> MessageTypeName {
    let parts: Vec<&str> = M::TYPE_NAME.split('/').collect();
    MessageTypeName::new(parts[0], parts[2])
}

fn reliable(depth: usize) -> ros2_client::QosProfile {
    use ros2_client::qos::{History, WhenFull};
    ros2_client::QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(500)))
        .history(History::KeepLast { depth })
}

fn record_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("symtrack-node-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn live_node_end_to_end() {
    if !netns::enter("live_node_end_to_end") {
        return;
    }
    let loaded = loaded();
    let dir = record_dir();
    let mut args: Vec<String> = ["--params-file", "config/site.yaml"]
        .map(String::from)
        .to_vec();
    for o in overrides() {
        args.extend(["--set".to_string(), o]);
    }
    args.extend(["--record-dir".to_string(), dir.display().to_string()]);
    args.extend(["--run-for", "120"].map(String::from));
    let mut node = NodeProcess::start(&args);
    assert!(
        node.wait_for_line(": ready", Duration::from_secs(60)),
        "node did not become ready: {:?}",
        node.log
    );

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let received: Vec<(Instant, Output)>;
    let sent: Vec<ToSend>;
    let t0_ns: u64;
    let mut passage_sent_at: BTreeMap<String, Instant> = BTreeMap::new();
    {
        let _guard = rt.enter();
        let ctx = Context::new().expect("DDS context");
        let mut client = ctx
            .new_node(
                NodeName::new("/e2e_client", "tester").unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap();
        let spin = rt.spawn(client.spinner().unwrap().spin());
        let topics = loaded.params.node.topics.clone();
        let topic = |client: &mut ros2_client::Node, name: &str, t: MessageTypeName| {
            client
                .create_topic(&Name::parse(name).unwrap(), t, &reliable(200))
                .unwrap()
        };
        let t_acc = topic(
            &mut client,
            &topics.acceleration,
            ros_type::<AccelerationBlock>(),
        );
        let t_pas = topic(
            &mut client,
            &topics.train_passage,
            ros_type::<TrainPassage>(),
        );
        // Track state latched (transient local), as the node subscribes it by default.
        let t_trk = client
            .create_topic(
                &Name::parse(&topics.track_state).unwrap(),
                ros_type::<TrackState>(),
                &reliable(1).durability(ros2_client::qos::Durability::TransientLocal),
            )
            .unwrap();
        let t_pre = topic(&mut client, &topics.predicted_bands, ros_type::<PsdBands>());
        let t_mea = topic(&mut client, &topics.measured_bands, ros_type::<PsdBands>());
        let t_dev = topic(
            &mut client,
            &topics.spectrum_deviation,
            ros_type::<SpectrumDeviation>(),
        );
        let t_dia = topic(
            &mut client,
            &topics.diagnostics,
            ros_type::<DiagnosticArray>(),
        );
        let p_acc: Publisher<AccelerationBlock> = client.create_publisher(&t_acc, None).unwrap();
        let p_pas: Publisher<TrainPassage> = client.create_publisher(&t_pas, None).unwrap();
        let p_trk: Publisher<TrackState> = client.create_publisher(&t_trk, None).unwrap();
        let s_pre = client
            .create_subscription::<PsdBands>(&t_pre, None)
            .unwrap();
        let s_mea = client
            .create_subscription::<PsdBands>(&t_mea, None)
            .unwrap();
        let s_dev = client
            .create_subscription::<SpectrumDeviation>(&t_dev, None)
            .unwrap();
        let s_dia = client
            .create_subscription::<DiagnosticArray>(&t_dia, None)
            .unwrap();

        let discovery = Instant::now();
        rt.block_on(async {
            let all = async {
                p_acc.wait_for_subscription(&client).await;
                p_pas.wait_for_subscription(&client).await;
                p_trk.wait_for_subscription(&client).await;
                s_pre.wait_for_publisher(&client).await;
                s_mea.wait_for_publisher(&client).await;
                s_dev.wait_for_publisher(&client).await;
                s_dia.wait_for_publisher(&client).await;
            };
            tokio::time::timeout(Duration::from_secs(30), all)
                .await
                .expect("node and test client did not match within 30 s");
        });
        println!("discovery: {:.2} s", discovery.elapsed().as_secs_f64());

        let (base, msgs) = scenario(&loaded, (now_ns() + 700_000_000) as i64);
        t0_ns = base;
        sent = msgs;
        let lead = Duration::from_nanos(base.saturating_sub(now_ns()));
        let start = Instant::now() + lead;
        let n_dev_expected = 4;
        let collected = rt.block_on(async {
            let mut got: Vec<(Instant, Output)> = Vec::new();
            let mut pre = Box::pin(s_pre.async_stream());
            let mut mea = Box::pin(s_mea.async_stream());
            let mut dev = Box::pin(s_dev.async_stream());
            let mut dia = Box::pin(s_dia.async_stream());
            let mut i = 0usize;
            let mut deadline: Option<tokio::time::Instant> = None;
            loop {
                let next_send = sent
                    .get(i)
                    .map(|m| start + Duration::from_nanos(m.offset_ns));
                let send_at = next_send.map(tokio::time::Instant::from_std);
                tokio::select! {
                    _ = async { tokio::time::sleep_until(send_at.unwrap()).await }, if send_at.is_some() => {
                        let m = &sent[i];
                        i += 1;
                        match m.type_name {
                            t if t == AccelerationBlock::TYPE_NAME => {
                                p_acc.async_publish(AccelerationBlock::from_cdr(&m.data).unwrap()).await.unwrap()
                            }
                            t if t == TrainPassage::TYPE_NAME => {
                                let p = TrainPassage::from_cdr(&m.data).unwrap();
                                passage_sent_at.insert(p.passage_id.clone(), Instant::now());
                                p_pas.async_publish(p).await.unwrap()
                            }
                            _ => p_trk.async_publish(TrackState::from_cdr(&m.data).unwrap()).await.unwrap(),
                        }
                        if i == sent.len() {
                            deadline = Some(tokio::time::Instant::now() + Duration::from_secs(20));
                        }
                    }
                    Some(Ok((m, _))) = pre.next() => got.push((Instant::now(), Output::Predicted(m))),
                    Some(Ok((m, _))) = mea.next() => got.push((Instant::now(), Output::Measured(m))),
                    Some(Ok((m, _))) = dev.next() => got.push((Instant::now(), Output::Deviation(m))),
                    Some(Ok((m, _))) = dia.next() => got.push((Instant::now(), Output::Diagnostics(m))),
                    _ = async { tokio::time::sleep_until(deadline.unwrap()).await }, if deadline.is_some() => break,
                }
                let n_dev = got.iter().filter(|(_, o)| matches!(o, Output::Deviation(_))).count();
                if i == sent.len() && n_dev >= n_dev_expected {
                    // One more diagnostics tick after the last deviation.
                    let until = tokio::time::Instant::now() + Duration::from_millis(1200);
                    while let Ok(Some(Ok((m, _)))) = tokio::time::timeout_at(until, dia.next()).await {
                        got.push((Instant::now(), Output::Diagnostics(m)));
                    }
                    break;
                }
            }
            got
        });
        received = collected;
        client.stop_spinner();
        let _ = rt.block_on(async { tokio::time::timeout(Duration::from_secs(1), spin).await });
    }

    let (status, log) = node.stop("INT");
    println!("node stderr:\n  {}", log.join("\n  "));
    assert_eq!(status, Some(0), "node exit status");
    assert!(log.iter().any(|l| l.contains("stopped (SIGINT)")));

    // Track change off the event loop: the passage sent 2 ms after the generator switch
    // waited for the preparation, and no passage's predicted bands were published more than
    // 20 ms (the requirement; the rest is one prepared prediction, a few ms) after the
    // preparation(s) it waited for.
    let line = log
        .iter()
        .find(|l| l.contains("beyond track preparation: max"))
        .expect("latency summary line");
    let num_after = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap_or_else(|| panic!("{key} in {line}")) + key.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    let beyond_ms = num_after("beyond track preparation: max");
    let waited = num_after("ms (");
    println!("delay beyond track preparation: max {beyond_ms} ms, {waited} passages waited");
    assert!(
        waited >= 1.0,
        "the passage after the track change did not wait for it: {line}"
    );
    assert!(
        beyond_ms <= 20.0,
        "predicted bands delayed > 20 ms beyond preparation: {line}"
    );
    assert!(
        log.iter()
            .any(|l| l.contains("track states handled on the pipeline thread: 2")),
        "two track states (initial, switch) handled on the pipeline thread"
    );

    // Passage → predicted bands at the test client (DDS both ways included).
    for (id, t) in &passage_sent_at {
        if let Some((at, _)) = received
            .iter()
            .find(|(_, o)| matches!(o, Output::Predicted(p) if &p.passage_id == id))
        {
            println!(
                "passage {id}: predicted bands after {:.1} ms",
                (*at - *t).as_secs_f64() * 1e3
            );
        }
    }

    let got: Vec<Output> = received.into_iter().map(|(_, o)| o).collect();
    let exp = expected(&loaded, &sent, t0_ns);
    for kind in ["predicted", "measured", "deviation"] {
        let g: Vec<Vec<u8>> = of_kind(&got, kind)
            .into_iter()
            .map(without_header)
            .collect();
        let e: Vec<Vec<u8>> = of_kind(&exp, kind)
            .into_iter()
            .map(without_header)
            .collect();
        assert_eq!(g.len(), 4, "{kind}: 2 passages × 2 sensors received");
        assert_eq!(g, e, "{kind}: node output = library on the same data");
    }
    let verdicts: Vec<(String, u8)> = of_kind(&got, "deviation")
        .into_iter()
        .map(|o| match o {
            Output::Deviation(d) => (d.sensor_id.clone(), d.verdict),
            _ => unreachable!(),
        })
        .collect();
    assert_eq!(
        verdicts.iter().map(|v| v.1).collect::<Vec<_>>(),
        vec![0, 0, 2, 2],
        "healthy passage OK, faulty passage ERROR: {verdicts:?}"
    );
    let measured_has_data = of_kind(&got, "measured").iter().all(|o| {
        matches!(o, Output::Measured(m) if !m.measured_psd.is_empty() && m.measured_psd.len() == m.predicted_psd.len())
    });
    assert!(measured_has_data);

    // Bad messages: counted per cause and reported in /diagnostics.
    let last_diag = of_kind(&got, "diagnostics")
        .into_iter()
        .next_back()
        .and_then(|o| match o {
            Output::Diagnostics(d) => Some(d.clone()),
            _ => None,
        })
        .expect("diagnostics received");
    let input = last_diag
        .status
        .iter()
        .find(|s| s.name == "symtrack_monitor: input")
        .expect("input status");
    let counts: BTreeMap<&str, &str> = input
        .values
        .iter()
        .map(|kv| (kv.key.as_str(), kv.value.as_str()))
        .collect();
    for (cause, n) in [
        ("non_finite_samples", "1"),
        ("bad_sample_rate", "2"),
        ("empty_block", "1"),
        ("unknown_sensor", "1"),
        ("bad_speed", "2"),
        ("end_before_start", "1"),
    ] {
        assert_eq!(counts.get(cause), Some(&n), "{cause} in {counts:?}");
    }
    assert!(
        log.iter().any(|l| l.contains("bad input:")),
        "summary reports bad input"
    );

    // The bag: every sent message, and its replay equals what the node published.
    let reader = BagReader::open([run_folder(&dir)]).expect("node bag");
    let msgs: Vec<_> = reader.map(|m| m.expect("bag message")).collect();
    let inputs: Vec<&_> = msgs
        .iter()
        .filter(|m| matches!(decode_event(m.type_name(), &m.data), Ok(Some(_))))
        .collect();
    assert_eq!(inputs.len(), sent.len(), "every sent message recorded");
    let mut sent_bytes: Vec<&[u8]> = sent.iter().map(|m| m.data.as_slice()).collect();
    let mut rec_bytes: Vec<&[u8]> = inputs.iter().map(|m| m.data.as_slice()).collect();
    sent_bytes.sort();
    rec_bytes.sort();
    assert!(sent_bytes == rec_bytes, "recorded payloads = sent payloads");

    // What the node said on /rosout is recorded too: each bad-input cause logged exactly once,
    // the faulty passage's deviations logged as errors.
    let logs: Vec<symtrack::msgs::Log> = msgs
        .iter()
        .filter(|m| m.topic() == "/rosout")
        .map(|m| m.decode::<symtrack::msgs::Log>().expect("Log"))
        .collect();
    for cause in [
        "non_finite_samples",
        "bad_sample_rate",
        "empty_block",
        "unknown_sensor",
        "bad_speed",
        "end_before_start",
    ] {
        let n = logs
            .iter()
            .filter(|l| l.msg.starts_with(&format!("bad input: {cause} ")))
            .count();
        assert_eq!(
            n,
            1,
            "{cause} logged once: {:?}",
            logs.iter().map(|l| &l.msg).collect::<Vec<_>>()
        );
    }
    let flagged = logs
        .iter()
        .filter(|l| l.level == symtrack::msgs::Log::ERROR && l.msg.starts_with("passage demo-002"))
        .count();
    assert_eq!(flagged, 2, "one error log per sensor of the faulty passage");
    assert!(logs.iter().all(|l| l.name == "symtrack"));

    let mut replay = pipeline(&loaded);
    let mut replayed = Vec::new();
    for m in &msgs {
        let (_, e) = replay.message(m.topic(), m.type_name(), &m.data, m.log_time_ns);
        replayed.extend(e.into_iter().map(|e| e.output));
    }
    let last_input_ns = inputs.last().unwrap().log_time_ns;
    for kind in ["predicted", "measured", "deviation"] {
        let g: Vec<Vec<u8>> = of_kind(&got, kind).into_iter().map(cdr).collect();
        let r: Vec<Vec<u8>> = of_kind(&replayed, kind).into_iter().map(cdr).collect();
        assert_eq!(
            g, r,
            "{kind}: live = replay of the node's bag, byte for byte"
        );
    }
    let diag_upto = |outs: &[Output]| -> Vec<Vec<u8>> {
        of_kind(outs, "diagnostics")
            .into_iter()
            .filter(|o| matches!(o, Output::Diagnostics(d) if d.header.stamp.to_unix_nanos() <= last_input_ns))
            .map(cdr)
            .collect()
    };
    let live_diag = diag_upto(&got);
    assert!(live_diag.len() >= 8, "{} diagnostics", live_diag.len());
    let replay_diag = diag_upto(&replayed);
    assert_eq!(
        live_diag.len(),
        replay_diag.len(),
        "diagnostics up to the last input"
    );
    let first_diff = live_diag.iter().zip(&replay_diag).position(|(a, b)| a != b);
    assert_eq!(
        first_diff, None,
        "diagnostics: live = replay up to the last input"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `symtrack replay --rate R` republishes the bag (originals with their recorded QoS, plus
/// the derived topics) in real time × R: a ros2-client subscriber receives every deviation
/// (reliable) and the acceleration blocks (best effort, loopback: none lost) with the
/// recorded spacing divided by R.
#[test]
fn replay_rate_republishes_to_ros_topics() {
    if !netns::enter("replay_rate_republishes_to_ros_topics") {
        return;
    }
    use ros2_client::qos::History;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bag = root.join("bags/demo.mcap");
    let blocks_in_bag: Vec<u64> = BagReader::open([&bag])
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.type_name() == AccelerationBlock::TYPE_NAME)
        .map(|m| m.log_time_ns)
        .collect();
    let span_s = (blocks_in_bag.last().unwrap() - blocks_in_bag[0]) as f64 * 1e-9;
    let rate = 16.0;

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let _guard = rt.enter();
    let ctx = Context::new().expect("DDS context");
    let mut client = ctx
        .new_node(
            NodeName::new("/e2e_client", "listener").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let spin = rt.spawn(client.spinner().unwrap().spin());
    let best_effort =
        ros2_client::QosProfile::subscription_default().history(History::KeepLast { depth: 2000 });
    let t_acc = client
        .create_topic(
            &Name::parse("/symtrack/acceleration").unwrap(),
            ros_type::<AccelerationBlock>(),
            &best_effort,
        )
        .unwrap();
    let t_dev = client
        .create_topic(
            &Name::parse("/symtrack/spectrum_deviation").unwrap(),
            ros_type::<SpectrumDeviation>(),
            &reliable(200),
        )
        .unwrap();
    let s_acc = client
        .create_subscription::<AccelerationBlock>(&t_acc, None)
        .unwrap();
    let s_dev = client
        .create_subscription::<SpectrumDeviation>(&t_dev, None)
        .unwrap();

    struct Kill(Option<Child>);
    impl Drop for Kill {
        fn drop(&mut self) {
            if let Some(c) = self.0.as_mut() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
    let mut child = Kill(Some(
        Command::new(env!("CARGO_BIN_EXE_symtrack"))
            .current_dir(root)
            .args(["replay", "bags/demo.mcap", "--params", "config/paper.yaml"])
            .args(["--rate", &rate.to_string(), "--discovery-wait-s", "1.5"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    let (acc, devs) = rt.block_on(async {
        let mut acc: Vec<Instant> = Vec::new();
        let mut devs: Vec<SpectrumDeviation> = Vec::new();
        let mut a = Box::pin(s_acc.async_stream());
        let mut d = Box::pin(s_dev.async_stream());
        let end = tokio::time::Instant::now() + Duration::from_secs(60);
        loop {
            tokio::select! {
                Some(Ok(_)) = a.next() => acc.push(Instant::now()),
                Some(Ok((m, _))) = d.next() => devs.push(m),
                _ = tokio::time::sleep_until(end) => break,
                _ = tokio::time::sleep(Duration::from_secs(2)), if !acc.is_empty() => break,
            }
        }
        (acc, devs)
    });
    let out = child.0.take().unwrap().wait_with_output().unwrap();
    client.stop_spinner();
    let _ = rt.block_on(async { tokio::time::timeout(Duration::from_secs(1), spin).await });
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "replay --rate failed");
    assert!(stdout.contains("republished"), "summary line");
    assert_eq!(
        devs.len(),
        12,
        "6 passages × 2 sensors of deviations (reliable)"
    );
    assert_eq!(
        devs.iter().filter(|d| d.verdict == 2).count(),
        4,
        "the two faulty passages"
    );
    // The blocks were recorded best effort and are republished so: no delivery guarantee. On
    // loopback nothing is lost on an idle machine; under CI load (parallel test binaries on two
    // cores) 7 of 1348 were once dropped by the receiving socket. Require ≥ 97 %: republishing
    // works and nothing systematic (a topic, a QoS mismatch, a rate error) is missing.
    assert!(
        acc.len() as f64 >= 0.97 * blocks_in_bag.len() as f64,
        "{} of {} acceleration blocks received",
        acc.len(),
        blocks_in_bag.len()
    );
    let got_s = (*acc.last().unwrap() - acc[0]).as_secs_f64();
    let want_s = span_s / rate;
    println!(
        "blocks: {} over {got_s:.2} s, recorded span {span_s:.1} s / {rate} = {want_s:.2} s",
        acc.len()
    );
    // Pacing: sleep_until on a tokio timer (1 ms resolution) ⇒ within 25 % of the recorded
    // spacing even on a loaded 2-core machine (late wake-ups only stretch the span).
    assert!(
        (got_s / want_s - 1.0).abs() < 0.25,
        "{got_s} s vs {want_s} s"
    );
}

/// The ament wrapper (`ros/symtrack_ros/scripts/symtrack_node`, what `ros2 run` and the launch
/// file start) with the `--ros-args` tail launch_ros generates: the node comes up under the
/// remapped name in the remapped namespace with the parameter file, and stops cleanly.
#[test]
fn launch_wrapper_accepts_ros_args() {
    if !netns::enter("launch_wrapper_accepts_ros_args") {
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(root.join("ros/symtrack_ros/scripts/symtrack_node"))
        .current_dir(root)
        .env("SYMTRACK_BIN", env!("CARGO_BIN_EXE_symtrack"))
        .args(["--run-for", "1", "--no-record", "--ros-args"])
        .args(["-r", "__node:=monitor_a", "-r", "__ns:=/site_7"])
        .args([
            "--params-file",
            "config/site.yaml",
            "-p",
            "node.pipeline.tick_s:=0.5",
        ])
        .output()
        .expect("run the wrapper");
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stderr}");
    assert!(out.status.success(), "wrapper exit status");
    assert!(
        stderr.contains("symtrack node /site_7/monitor_a: ready"),
        "{stderr}"
    );
    assert!(stderr.contains("stopped (run time elapsed)"), "{stderr}");
}
