//! Interoperability with an independent DDS implementation: `symtrack node` (ros2-client /
//! RustDDS) against a Python Eclipse Cyclone DDS peer (`tests/interop/cyclone_peer.py`, pip
//! package `cyclonedds`) on the ROS 2 topic names and types.
//!
//! The peer publishes a short simulated scenario ([`DemoSpec`]: 2 sensors at 5 kHz, one
//! healthy and one faulty passage) in real time and receives the node's outputs. Checked:
//! every predicted band set, measured band set and deviation the peer received equals what
//! [`Pipeline`] computes from the same messages (exactly, NaN = NaN; predicted bands without
//! their header, which is stamped with the receipt time), the healthy passage is judged OK and
//! the faulty one ERROR, diagnostics arrived, and the node's bag holds every message the peer
//! sent, byte for byte.
//!
//! DDS traffic stays inside a private network namespace: the test re-executes its own binary
//! under `unshare -n` (or `unshare -rn`) with only `lo` up. It fails, never skips, when no
//! namespace can be made or `SYMTRACK_PYTHON` (set by scripts/test) is missing. Every process
//! it starts is stopped on every path ([`Proc`] kills on drop).
#![cfg(feature = "node")]

mod netns;
// Only its run-folder lookup is used here (this test drives its own node processes).
#[allow(dead_code)]
mod node_process;

use node_process::run_folder;
use serde_json::{Value, json};
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};
use symtrack::bag::{BagReader, now_ns};
use symtrack::monitor::{Monitor, Output, Pipeline, decode_event, topics};
use symtrack::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, KeyValue, PsdBands, RosMessage, SpectrumDeviation,
    Time, TrainPassage,
};
use symtrack::simulation::demo::{BandFault, DemoMessage, DemoPassage, DemoSpec, demo_messages};

const TEST_NAME: &str = "node_exchanges_with_cyclone_dds_peer";
/// Run inside the new namespace: loopback up, multicast on it (RustDDS needs a multicast
/// route to receive its own discovery), then the test binary.
const FINALIZE_DELAY_S: f64 = 0.5;

#[test]
fn node_exchanges_with_cyclone_dds_peer() {
    if std::env::var_os("SYMTRACK_IN_NETNS").is_none() {
        python(); // fail here, before making a namespace, if the peer cannot run
    }
    if netns::enter(TEST_NAME) {
        run_in_netns();
    }
}

// ---------------------------------------------------------------- processes

/// A child process with its output collected line by line; killed on drop if still running,
/// and its output printed when the test is failing.
struct Proc {
    name: &'static str,
    child: Child,
    lines: Arc<Mutex<Vec<String>>>,
    rx: mpsc::Receiver<String>,
    readers: Vec<std::thread::JoinHandle<()>>,
}

impl Proc {
    fn spawn(name: &'static str, cmd: &mut Command) -> Proc {
        let mut child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name} ({cmd:?}): {e}"));
        let lines = Arc::new(Mutex::new(Vec::new()));
        let (tx, rx) = mpsc::channel();
        let mut readers = Vec::new();
        let out: Box<dyn Read + Send> = Box::new(child.stdout.take().unwrap());
        let err: Box<dyn Read + Send> = Box::new(child.stderr.take().unwrap());
        for (stream, pipe) in [("out", out), ("err", err)] {
            let (lines, tx) = (lines.clone(), tx.clone());
            readers.push(std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines() {
                    let Ok(line) = line else { break };
                    lines
                        .lock()
                        .unwrap()
                        .push(format!("[{name} {stream}] {line}"));
                    let _ = tx.send(line);
                }
            }));
        }
        Proc {
            name,
            child,
            lines,
            rx,
            readers,
        }
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Waits for an output line containing `needle`.
    fn wait_for_line(&self, needle: &str, timeout: Duration) -> Result<String, String> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(l) if l.contains(needle) => return Ok(l),
                Ok(_) => {}
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    return Err(format!(
                        "{}: no line {needle:?} within {timeout:?}",
                        self.name
                    ));
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(format!("{}: exited before printing {needle:?}", self.name));
                }
            }
        }
    }

    fn wait(&mut self, timeout: Duration) -> Result<ExitStatus, String> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.child.try_wait().map_err(|e| e.to_string())? {
                for r in self.readers.drain(..) {
                    let _ = r.join();
                }
                return Ok(s);
            }
            if Instant::now() > deadline {
                return Err(format!("{} still running after {timeout:?}", self.name));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn output(&self) -> String {
        self.lines.lock().unwrap().join("\n")
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
        if std::thread::panicking() {
            eprintln!("--- output of {}:\n{}", self.name, self.output());
        }
    }
}

// ---------------------------------------------------------------- scenario → peer JSON

fn fields(m: &DemoMessage) -> Value {
    let ev = decode_event(&m.info.type_name, &m.data)
        .unwrap_or_else(|e| panic!("decoding a demo {}: {e}", m.info.type_name))
        .expect("demo messages are inputs");
    match ev {
        symtrack::monitor::Event::Block(b) => {
            let mut v = serde_json::to_value(&b).unwrap();
            // As f64 (exact), not as f32 shortest decimals: the peer parses doubles and packs
            // float32, which then gives back exactly these values.
            v["samples_mps2"] = b.samples_mps2.iter().map(|&x| x as f64).collect();
            v["full_scale_mps2"] = json!(b.full_scale_mps2 as f64);
            v
        }
        // NaN (TrackState.pad_temperature_c) becomes null, which the peer reads as NaN.
        symtrack::monitor::Event::Passage(p) => serde_json::to_value(&p).unwrap(),
        symtrack::monitor::Event::Track(t) => serde_json::to_value(&t).unwrap(),
        symtrack::monitor::Event::Tick => unreachable!(),
    }
}

// ---------------------------------------------------------------- peer JSON → messages

fn f(v: &Value) -> f64 {
    let s = v
        .as_str()
        .unwrap_or_else(|| panic!("peer float {v} is not a repr string"));
    s.parse()
        .unwrap_or_else(|e| panic!("peer float {s:?}: {e}"))
}
fn fv(v: &Value) -> Vec<f64> {
    v.as_array().expect("float array").iter().map(f).collect()
}
fn u(v: &Value) -> u64 {
    v.as_u64()
        .unwrap_or_else(|| panic!("{v} is not an unsigned integer"))
}
fn s(v: &Value) -> String {
    v.as_str()
        .unwrap_or_else(|| panic!("{v} is not a string"))
        .to_string()
}
fn u8v(v: &Value) -> Vec<u8> {
    v.as_array()
        .expect("uint8 array")
        .iter()
        .map(|x| u(x) as u8)
        .collect()
}
fn time(v: &Value) -> Time {
    Time {
        sec: v["sec"].as_i64().expect("sec") as i32,
        nanosec: u(&v["nanosec"]) as u32,
    }
}
fn header(v: &Value) -> Header {
    Header {
        stamp: time(&v["stamp"]),
        frame_id: s(&v["frame_id"]),
    }
}
fn psd_bands(v: &Value) -> PsdBands {
    PsdBands {
        header: header(&v["header"]),
        passage_id: s(&v["passage_id"]),
        channel: s(&v["channel"]),
        band_centre_hz: fv(&v["band_centre_hz"]),
        band_lower_hz: fv(&v["band_lower_hz"]),
        band_upper_hz: fv(&v["band_upper_hz"]),
        predicted_psd: fv(&v["predicted_psd"]),
        lower_psd: fv(&v["lower_psd"]),
        upper_psd: fv(&v["upper_psd"]),
        measured_psd: fv(&v["measured_psd"]),
    }
}
fn deviation(v: &Value) -> SpectrumDeviation {
    SpectrumDeviation {
        header: header(&v["header"]),
        passage_id: s(&v["passage_id"]),
        sensor_id: s(&v["sensor_id"]),
        band_centre_hz: fv(&v["band_centre_hz"]),
        band_lower_hz: fv(&v["band_lower_hz"]),
        band_upper_hz: fv(&v["band_upper_hz"]),
        measured_psd: fv(&v["measured_psd"]),
        predicted_psd: fv(&v["predicted_psd"]),
        ratio_db: fv(&v["ratio_db"]),
        lower_bound_db: fv(&v["lower_bound_db"]),
        upper_bound_db: fv(&v["upper_bound_db"]),
        flag: u8v(&v["flag"]),
        severity: u8v(&v["severity"]),
        n_tested: u(&v["n_tested"]) as u32,
        n_flagged: u(&v["n_flagged"]) as u32,
        verdict: u(&v["verdict"]) as u8,
    }
}
fn diagnostics(v: &Value) -> DiagnosticArray {
    DiagnosticArray {
        header: header(&v["header"]),
        status: v["status"]
            .as_array()
            .expect("status")
            .iter()
            .map(|st| DiagnosticStatus {
                level: u(&st["level"]) as u8,
                name: s(&st["name"]),
                message: s(&st["message"]),
                hardware_id: s(&st["hardware_id"]),
                values: st["values"]
                    .as_array()
                    .expect("values")
                    .iter()
                    .map(|kv| KeyValue {
                        key: s(&kv["key"]),
                        value: s(&kv["value"]),
                    })
                    .collect(),
            })
            .collect(),
    }
}

// ---------------------------------------------------------------- exact comparison

/// Same value: identical bits, or both NaN (the peer writes every NaN as "nan").
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn cmp_f(errs: &mut Vec<String>, what: &str, field: &str, got: &[f64], want: &[f64]) {
    if got.len() != want.len() {
        errs.push(format!(
            "{what}.{field}: {} values, expected {}",
            got.len(),
            want.len()
        ));
    } else if let Some(i) = (0..got.len()).find(|&i| !same(got[i], want[i])) {
        errs.push(format!(
            "{what}.{field}[{i}] = {:e}, expected {:e} (bits {:#x} vs {:#x})",
            got[i],
            want[i],
            got[i].to_bits(),
            want[i].to_bits()
        ));
    }
}

fn cmp_eq<T: PartialEq + std::fmt::Debug>(
    errs: &mut Vec<String>,
    what: &str,
    field: &str,
    got: &T,
    want: &T,
) {
    if got != want {
        errs.push(format!("{what}.{field} = {got:?}, expected {want:?}"));
    }
}

fn cmp_bands(errs: &mut Vec<String>, what: &str, got: &PsdBands, want: &PsdBands, hdr: bool) {
    if hdr {
        cmp_eq(errs, what, "header", &got.header, &want.header);
    }
    cmp_eq(errs, what, "passage_id", &got.passage_id, &want.passage_id);
    cmp_eq(errs, what, "channel", &got.channel, &want.channel);
    cmp_f(
        errs,
        what,
        "band_centre_hz",
        &got.band_centre_hz,
        &want.band_centre_hz,
    );
    cmp_f(
        errs,
        what,
        "band_lower_hz",
        &got.band_lower_hz,
        &want.band_lower_hz,
    );
    cmp_f(
        errs,
        what,
        "band_upper_hz",
        &got.band_upper_hz,
        &want.band_upper_hz,
    );
    cmp_f(
        errs,
        what,
        "predicted_psd",
        &got.predicted_psd,
        &want.predicted_psd,
    );
    cmp_f(errs, what, "lower_psd", &got.lower_psd, &want.lower_psd);
    cmp_f(errs, what, "upper_psd", &got.upper_psd, &want.upper_psd);
    cmp_f(
        errs,
        what,
        "measured_psd",
        &got.measured_psd,
        &want.measured_psd,
    );
}

fn cmp_deviation(errs: &mut Vec<String>, what: &str, g: &SpectrumDeviation, w: &SpectrumDeviation) {
    cmp_eq(errs, what, "header", &g.header, &w.header);
    cmp_eq(errs, what, "passage_id", &g.passage_id, &w.passage_id);
    cmp_eq(errs, what, "sensor_id", &g.sensor_id, &w.sensor_id);
    cmp_f(
        errs,
        what,
        "band_centre_hz",
        &g.band_centre_hz,
        &w.band_centre_hz,
    );
    cmp_f(
        errs,
        what,
        "band_lower_hz",
        &g.band_lower_hz,
        &w.band_lower_hz,
    );
    cmp_f(
        errs,
        what,
        "band_upper_hz",
        &g.band_upper_hz,
        &w.band_upper_hz,
    );
    cmp_f(errs, what, "measured_psd", &g.measured_psd, &w.measured_psd);
    cmp_f(
        errs,
        what,
        "predicted_psd",
        &g.predicted_psd,
        &w.predicted_psd,
    );
    cmp_f(errs, what, "ratio_db", &g.ratio_db, &w.ratio_db);
    cmp_f(
        errs,
        what,
        "lower_bound_db",
        &g.lower_bound_db,
        &w.lower_bound_db,
    );
    cmp_f(
        errs,
        what,
        "upper_bound_db",
        &g.upper_bound_db,
        &w.upper_bound_db,
    );
    cmp_eq(errs, what, "flag", &g.flag, &w.flag);
    cmp_eq(errs, what, "severity", &g.severity, &w.severity);
    cmp_eq(errs, what, "n_tested", &g.n_tested, &w.n_tested);
    cmp_eq(errs, what, "n_flagged", &g.n_flagged, &w.n_flagged);
    cmp_eq(errs, what, "verdict", &g.verdict, &w.verdict);
}

/// Matches received and expected outputs by (passage, sensor): each exactly once.
fn by_key<T>(
    what: &str,
    items: Vec<T>,
    key: impl Fn(&T) -> (String, String),
) -> Vec<((String, String), T)> {
    let mut v: Vec<_> = items.into_iter().map(|x| (key(&x), x)).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    for w in v.windows(2) {
        assert_ne!(w[0].0, w[1].0, "{what}: {:?} twice", w[0].0);
    }
    v
}

fn unique_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "symtrack-{tag}-{}-{}",
        std::process::id(),
        now_ns()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

// ---------------------------------------------------------------- the test proper

fn python() -> std::ffi::OsString {
    std::env::var_os("SYMTRACK_PYTHON").unwrap_or_else(|| {
        panic!(
            "SYMTRACK_PYTHON is not set: this test runs a Python Eclipse Cyclone DDS peer (pip \
             package cyclonedds); run scripts/test (it creates .venv and sets SYMTRACK_PYTHON)"
        )
    })
}

fn run_in_netns() {
    let python = python();
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let site = manifest.join("config/site.yaml");
    let peer = manifest.join("tests/interop/cyclone_peer.py");
    let cyclone_xml = manifest.join("tests/interop/cyclone_lo.xml");
    let work = unique_dir("node-cyclone");
    let rec_dir = work.join("rec");
    // Reliable sensor data: the outputs are compared with the library bit for bit, so no block
    // may be lost (best-effort delivery is exercised by tests/node_live.rs, replay --rate).
    let overrides = vec![
        format!("node.pipeline.finalize_delay_s={FINALIZE_DELAY_S}"),
        "node.qos.sensor_data.reliability=reliable".to_string(),
        // The scenario's records are drawn from the vehicle-frame spectrum (DemoSpec): judge
        // them in that frame, not as the fixed wayside sensors site.yaml configures.
        "wayside.sensors.rail_z_1.frame=vehicle".to_string(),
        "wayside.sensors.rail_z_2.frame=vehicle".to_string(),
    ];
    let loaded = symtrack::config::load(&site, &overrides).expect("config/site.yaml");
    let nc = loaded.params.node.clone();
    assert_eq!(
        (
            nc.topics.acceleration.as_str(),
            nc.topics.train_passage.as_str(),
            nc.topics.track_state.as_str(),
            nc.topics.predicted_bands.as_str(),
            nc.topics.measured_bands.as_str(),
            nc.topics.spectrum_deviation.as_str(),
            nc.topics.diagnostics.as_str()
        ),
        (
            topics::ACCELERATION,
            topics::PASSAGE,
            topics::TRACK_STATE,
            topics::PREDICTED,
            topics::MEASURED,
            topics::DEVIATION,
            topics::DIAGNOSTICS
        ),
        "the peer uses the default topic names, as config/site.yaml does"
    );

    // The node.
    let t_start = Instant::now();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_symtrack"));
    cmd.arg("node").arg("--params-file").arg(&site);
    for o in &overrides {
        cmd.arg("--set").arg(o);
    }
    cmd.arg("--record-dir")
        .arg(&rec_dir)
        .args(["--run-for", "120"])
        .current_dir(&work)
        .env_remove("ROS_DOMAIN_ID")
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .env_remove("ROS_LOCALHOST_ONLY");
    let mut node = Proc::spawn("node", &mut cmd);
    let ready = node
        .wait_for_line(": ready (", Duration::from_secs(30))
        .unwrap_or_else(|e| panic!("{e}"));
    let node_ready_s = t_start.elapsed().as_secs_f64();
    println!("node ready after {node_ready_s:.2} s: {ready}");

    // The scenario, stamped with current wall time (the peer sends it in real time).
    let t_gen = Instant::now();
    let generator = loaded.params.track.generator.enabled;
    let passage = |fault| DemoPassage {
        speed_mps: 18.0,
        generator,
        fault,
    };
    let spec = DemoSpec {
        sensors: nc.sensors.clone(),
        sample_rate_hz: 5000.0,
        block_len: 512,
        passage_s: 3.0,
        gap_s: 1.0,
        floor_psd: 1e-8,
        passages: vec![passage(None), passage(Some(BandFault::strong()))],
        seed: 7,
        // Lead time for the peer: start-up ~0.3 s, discovery ~0.1 s, settle 0.5 s.
        t0_ns: (now_ns() + 2_000_000_000) as i64,
    };
    assert_eq!(spec.sensors, ["rail_z_1", "rail_z_2"]);
    let msgs = demo_messages(&loaded.track_model(), &spec).expect("scenario");
    let t0 = spec.t0_ns as u64;
    let n_sensors = spec.sensors.len();
    let n_passages = spec.passages.len();
    let scenario = json!({
        "t0_unix_ns": t0,
        "settle_s": 0.5,
        "match_timeout_s": 30.0,
        "result_timeout_s": 30.0,
        "expect": {
            "deviations": n_sensors * n_passages,
            "measured": n_sensors * n_passages,
            "predicted": n_sensors * n_passages,
        },
        "messages": msgs.iter().map(|m| json!({
            "topic": m.topic,
            "type": m.info.type_name,
            "send_at_offset_s": (m.log_time_ns as f64 - t0 as f64) / 1e9,
            "fields": fields(m),
        })).collect::<Vec<_>>(),
    });
    let scenario_path = work.join("scenario.json");
    let result_path = work.join("received.json");
    std::fs::write(&scenario_path, serde_json::to_vec(&scenario).unwrap()).unwrap();
    println!(
        "scenario: {} messages over {:.1} s, generated in {:.2} s",
        msgs.len(),
        (msgs.last().unwrap().log_time_ns - t0) as f64 / 1e9,
        t_gen.elapsed().as_secs_f64()
    );

    // The Cyclone DDS peer.
    let t_peer = Instant::now();
    let mut peer_proc = Proc::spawn(
        "cyclone peer",
        Command::new(&python)
            .arg(&peer)
            .arg(&scenario_path)
            .arg(&result_path)
            .current_dir(&work)
            .env(
                "CYCLONEDDS_URI",
                format!("file://{}", cyclone_xml.display()),
            ),
    );
    let peer_status = peer_proc
        .wait(Duration::from_secs(120))
        .unwrap_or_else(|e| panic!("{e}"));
    let peer_s = t_peer.elapsed().as_secs_f64();
    println!("{}", peer_proc.output());
    assert!(
        peer_status.success(),
        "the Cyclone DDS peer failed ({peer_status})"
    );

    // Stop the node like an operator would (SIGINT): it must finish its bag and exit 0.
    let kill = Command::new("kill")
        .args(["-INT", &node.pid().to_string()])
        .status()
        .expect("running kill");
    assert!(kill.success(), "kill -INT {} failed", node.pid());
    let node_status = node
        .wait(Duration::from_secs(30))
        .unwrap_or_else(|e| panic!("{e}"));
    println!("{}", node.output());
    assert!(node_status.success(), "the node exited with {node_status}");
    let node_log = node.output();
    assert!(
        !node_log.contains("bad input:") && node_log.contains("(0 publish errors)"),
        "the node reports bad input or publish errors"
    );
    let total_s = t_start.elapsed().as_secs_f64();

    // What the peer received.
    let result: Value =
        serde_json::from_slice(&std::fs::read(&result_path).expect("peer result")).unwrap();
    let received = |topic: &str| -> Vec<Value> {
        result["received"][topic]
            .as_array()
            .cloned()
            .unwrap_or_default()
    };
    let got_dev: Vec<SpectrumDeviation> =
        received(topics::DEVIATION).iter().map(deviation).collect();
    let got_meas: Vec<PsdBands> = received(topics::MEASURED).iter().map(psd_bands).collect();
    let got_pred: Vec<PsdBands> = received(topics::PREDICTED).iter().map(psd_bands).collect();
    let got_diag: Vec<DiagnosticArray> = received(topics::DIAGNOSTICS)
        .iter()
        .map(diagnostics)
        .collect();

    // What the library computes from the same messages at their log times.
    let monitor = Monitor::new(
        loaded.track_model(),
        loaded.params.monitoring.clone(),
        loaded.monitor_config(nc.all_sensor_ids()),
    )
    .unwrap();
    let mut pipeline = Pipeline::new(monitor, nc.pipeline.tick_s, &nc.imu_sensors()).unwrap();
    let mut emitted = Vec::new();
    for m in &msgs {
        emitted.extend(
            pipeline
                .message(m.topic, &m.info.type_name, &m.data, m.log_time_ns)
                .1,
        );
    }
    emitted.extend(pipeline.finish(0));
    let (mut want_dev, mut want_meas, mut want_pred) = (Vec::new(), Vec::new(), Vec::new());
    for e in emitted {
        match e.output {
            Output::Deviation(d) => want_dev.push(d),
            Output::Measured(m) => want_meas.push(m),
            Output::Predicted(p) => want_pred.push(p),
            Output::Diagnostics(_) | Output::TrackStateEstimate(_) => {}
        }
    }
    let n = n_sensors * n_passages;
    assert_eq!(want_dev.len(), n, "reference deviations");

    let mut errs = Vec::new();
    let dev_key = |d: &SpectrumDeviation| (d.passage_id.clone(), d.sensor_id.clone());
    let band_key = |b: &PsdBands| (b.passage_id.clone(), b.channel.clone());
    for (kind, got, want) in [
        ("predicted", got_pred, want_pred),
        ("measured", got_meas, want_meas),
    ] {
        let got = by_key(kind, got, band_key);
        let want = by_key(kind, want, band_key);
        cmp_eq(
            &mut errs,
            kind,
            "(passage, channel) set",
            &got.iter().map(|x| x.0.clone()).collect::<Vec<_>>(),
            &want.iter().map(|x| x.0.clone()).collect::<Vec<_>>(),
        );
        for ((k, g), (_, w)) in got.iter().zip(&want) {
            cmp_bands(
                &mut errs,
                &format!("{kind} {k:?}"),
                g,
                w,
                kind == "measured",
            );
        }
    }
    let got_dev = by_key("deviation", got_dev, dev_key);
    let want_dev = by_key("deviation", want_dev, dev_key);
    cmp_eq(
        &mut errs,
        "deviation",
        "(passage, sensor) set",
        &got_dev.iter().map(|x| x.0.clone()).collect::<Vec<_>>(),
        &want_dev.iter().map(|x| x.0.clone()).collect::<Vec<_>>(),
    );
    for ((k, g), (_, w)) in got_dev.iter().zip(&want_dev) {
        cmp_deviation(&mut errs, &format!("deviation {k:?}"), g, w);
    }
    let n_bands: usize = got_dev.iter().map(|(_, d)| d.band_centre_hz.len()).sum();
    let n_nan: usize = got_dev
        .iter()
        .map(|(_, d)| {
            [
                &d.predicted_psd,
                &d.ratio_db,
                &d.lower_bound_db,
                &d.upper_bound_db,
            ]
            .iter()
            .map(|v| v.iter().filter(|x| x.is_nan()).count())
            .sum::<usize>()
        })
        .sum();
    assert!(n_bands > 0, "deviations without bands");
    assert!(
        errs.is_empty(),
        "node outputs received over Cyclone DDS differ from the library's:\n{}",
        errs.join("\n")
    );
    // Stamps of evaluation outputs: passage end + finalize delay.
    for (_, d) in &got_dev {
        let p = msgs
            .iter()
            .filter(|m| m.topic == topics::PASSAGE)
            .map(|m| TrainPassage::from_cdr(&m.data).unwrap())
            .find(|p| p.passage_id == d.passage_id)
            .unwrap();
        assert_eq!(
            d.header.stamp.to_nanos(),
            p.passage_end.to_nanos() + (FINALIZE_DELAY_S * 1e9) as i64
        );
    }
    // Healthy passage OK, faulty passage ERROR, on both sensors.
    let verdicts: Vec<(String, String, u8)> = got_dev
        .iter()
        .map(|((p, s), d)| (p.clone(), s.clone(), d.verdict))
        .collect();
    let want_verdicts: Vec<(String, String, u8)> = ["demo-001", "demo-002"]
        .iter()
        .zip([
            SpectrumDeviation::SEVERITY_OK,
            SpectrumDeviation::SEVERITY_ERROR,
        ])
        .flat_map(|(p, v)| {
            spec.sensors
                .iter()
                .map(move |s| (p.to_string(), s.clone(), v))
        })
        .collect();
    assert_eq!(
        verdicts, want_verdicts,
        "verdicts (passage, sensor, severity)"
    );
    // Diagnostics: a status per sensor.
    assert!(!got_diag.is_empty(), "no /diagnostics received");
    for s in &spec.sensors {
        assert!(
            got_diag
                .last()
                .unwrap()
                .status
                .iter()
                .any(|st| st.hardware_id == *s),
            "no diagnostic status for {s}"
        );
    }

    // The node's bag: every message the peer sent, byte for byte (the node records what it
    // received, re-encoded; our encoder made the scenario's bytes).
    let reader = BagReader::open([run_folder(&rec_dir)]).expect("node bag");
    let files = reader.files().to_vec();
    let mut recorded: HashMap<(String, Vec<u8>), usize> = HashMap::new();
    let mut n_recorded = 0;
    for m in reader {
        let m = m.expect("reading the node's bag");
        n_recorded += 1;
        *recorded
            .entry((m.topic().to_string(), m.data.clone()))
            .or_default() += 1;
    }
    let mut missing: Vec<String> = Vec::new();
    for m in &msgs {
        match recorded.get_mut(&(m.topic.to_string(), m.data.clone())) {
            Some(c) if *c > 0 => *c -= 1,
            _ => missing.push(format!(
                "{} at +{:.3} s",
                m.topic,
                (m.log_time_ns - t0) as f64 / 1e9
            )),
        }
    }
    assert!(
        missing.is_empty(),
        "{} of {} sent messages are not in the node's bag {files:?}: {:?}",
        missing.len(),
        msgs.len(),
        &missing[..missing.len().min(10)]
    );
    let rec_count = |t: &str| -> usize {
        recorded
            .iter()
            .filter(|((tt, _), _)| tt == t)
            .map(|(_, c)| *c)
            .sum()
    };
    println!(
        "OK: node ready {node_ready_s:.2} s; peer matched after {} s (late {} s, max send lag {} s), \
         ran {peer_s:.1} s; total {total_s:.1} s. Peer sent {}, received {} predicted, {} measured, \
         {} deviations ({n_bands} bands, {n_nan} NaN values, all equal), {} diagnostics; bag {n_recorded} messages ({} deviations) in {files:?}",
        result["matched_after_s"],
        result["late_s"],
        result["send_lag_max_s"],
        result["sent"],
        received(topics::PREDICTED).len(),
        received(topics::MEASURED).len(),
        got_dev.len(),
        got_diag.len(),
        rec_count(topics::DEVIATION),
    );
    std::fs::remove_dir_all(&work).ok();
}
