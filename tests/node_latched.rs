//! A node started after the track state was published still gets it: the TrackState
//! subscription is transient local by default (`node.qos.track_state`), so the latched sample
//! of a transient-local publisher reaches a node that starts (or restarts) later.
//!
//! Inside a private network namespace: a ros2-client publisher offers TrackState (generator
//! on) transient local and publishes once; only then is `symtrack node` started. Passes if the
//! node's bag holds that TrackState and the node reports one track state handled. Evidence
//! kind: system test of DDS durability (RustDDS on both sides; the Cyclone interop test covers
//! the other implementation). Every process it starts is stopped.
#![cfg(feature = "node")]

mod netns;
mod node_process;

use node_process::{NodeProcess, run_folder};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, Publisher};
use std::path::Path;
use std::time::Duration;
use symtrack::bag::BagReader;
use symtrack::msgs::{Header, RosMessage, TrackState};

#[test]
fn node_started_late_gets_the_latched_track_state() {
    if !netns::enter("node_started_late_gets_the_latched_track_state") {
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let loaded = symtrack::config::load(&root.join("config/site.yaml"), &[]).unwrap();
    let topic_name = loaded.params.node.topics.track_state.clone();
    let dir = std::env::temp_dir().join(format!("symtrack-latched-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let _guard = rt.enter();
    let ctx = Context::new().expect("DDS context");
    let mut client = ctx
        .new_node(
            NodeName::new("/latch_test", "publisher").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let spin = rt.spawn(client.spinner().unwrap().spin());
    use ros2_client::qos::{Durability, History, WhenFull};
    let qos = ros2_client::QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(500)))
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 });
    let t = client
        .create_topic(
            &Name::parse(&topic_name).unwrap(),
            MessageTypeName::new("symtrack_msgs", "TrackState"),
            &qos,
        )
        .unwrap();
    let p: Publisher<TrackState> = client.create_publisher(&t, None).unwrap();
    let state = TrackState {
        header: Header::default(),
        section_id: "latched".into(),
        pad_temperature_c: f64::NAN,
        generator_installed: true,
        irregularity_class: String::new(),
    };
    rt.block_on(p.async_publish(state.clone())).unwrap();

    // Only now the node.
    let mut args: Vec<String> = ["--params-file", "config/site.yaml", "--record-dir"]
        .map(String::from)
        .to_vec();
    args.push(dir.display().to_string());
    args.extend(["--run-for", "60"].map(String::from));
    let mut node = NodeProcess::start(&args);
    assert!(
        node.wait_for_line(": ready", Duration::from_secs(60)),
        "node not ready: {:?}",
        node.log
    );
    // Discovery and the late-joiner delivery take well under 5 s on loopback.
    std::thread::sleep(Duration::from_secs(5));
    let (status, log) = node.stop("INT");
    client.stop_spinner();
    let _ = rt.block_on(async { tokio::time::timeout(Duration::from_secs(1), spin).await });
    println!("node stderr:\n  {}", log.join("\n  "));
    assert_eq!(status, Some(0));
    assert!(
        log.iter()
            .any(|l| l.contains("track states handled on the pipeline thread: 1")),
        "the node did not handle the latched track state"
    );
    let got: Vec<TrackState> = BagReader::open([run_folder(&dir)])
        .expect("node bag")
        .map(|m| m.expect("bag message"))
        .filter(|m| m.type_name() == TrackState::TYPE_NAME)
        .map(|m| TrackState::from_cdr(&m.data).unwrap())
        .collect();
    assert_eq!(got.len(), 1, "one latched TrackState recorded");
    assert_eq!(got[0].section_id, "latched");
    assert!(got[0].generator_installed);
    let _ = std::fs::remove_dir_all(&dir);
}
