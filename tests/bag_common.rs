//! Helpers shared by the bag tests (`#[path = "bag_common.rs"] mod bag_common;`). As a test
//! target of its own it holds only a check of the helpers themselves.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{SystemTime, UNIX_EPOCH};

use serde_json::{Value, json};
use symtrack::msgs::qos::QosProfile;
use symtrack::msgs::*;

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The Python interpreter with the packages of scripts/requirements-test.txt. Tests that need
/// it fail (they are not skipped) without it: run them through scripts/test.
pub fn python() -> PathBuf {
    match std::env::var_os("SYMTRACK_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => panic!(
            "SYMTRACK_PYTHON is not set: this test decodes bags with the Python mcap/mcap-ros2-support/rosbags \
             packages; run scripts/test (it creates .venv and sets SYMTRACK_PYTHON)"
        ),
    }
}

/// A fresh, empty directory under cargo's per-target temp dir.
pub fn fresh_dir(name: &str) -> PathBuf {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("{name}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Kills (SIGKILL) and reaps the child when dropped, so no test leaves a process behind.
pub struct ChildGuard(pub Option<Child>);

impl ChildGuard {
    pub fn child(&mut self) -> &mut Child {
        self.0.as_mut().expect("child present")
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A message as the test sent it: topic, type, times, CDR bytes and the field values as JSON
/// (serde_json of the Rust struct: field names = .msg names, f32 widened exactly to f64).
#[derive(Clone, Debug)]
pub struct Sent {
    pub topic: String,
    pub type_name: String,
    pub log_time: u64,
    pub publish_time: u64,
    pub cdr: Vec<u8>,
    pub json: Value,
}

impl Sent {
    pub fn of<M: RosMessage>(topic: &str, log_time: u64, publish_time: u64, m: &M) -> Sent {
        Sent {
            topic: topic.to_string(),
            type_name: M::TYPE_NAME.to_string(),
            log_time,
            publish_time,
            cdr: m.to_cdr(),
            json: serde_json::to_value(m).unwrap(),
        }
    }

    pub fn expect_json(&self) -> Value {
        json!({"topic": self.topic, "type": self.type_name, "log_time": self.log_time,
               "publish_time": self.publish_time, "msg": self.json})
    }
}

/// `offered_qos_profiles` entry as verify_bag.py prints rosbags' parse of it.
pub fn qos_json(q: &QosProfile) -> Value {
    let d = |d: qos::QosDuration| json!({"sec": d.sec, "nsec": d.nsec});
    json!({
        "history": q.history.code(), "depth": q.depth, "reliability": q.reliability.code(),
        "durability": q.durability.code(), "deadline": d(q.deadline), "lifespan": d(q.lifespan),
        "liveliness": q.liveliness.code(), "liveliness_lease_duration": d(q.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": q.avoid_ros_namespace_conventions,
    })
}

/// Writes EXPECT.json for verify_bag.py.
pub fn write_expect(
    dir: &Path,
    sent: &[Sent],
    qos: &BTreeMap<String, (String, Vec<QosProfile>)>,
    compression: Option<&str>,
) -> PathBuf {
    let topics: serde_json::Map<String, Value> = qos
        .iter()
        .map(|(t, (ty, q))| {
            (
                t.clone(),
                json!({"type": ty, "qos": q.iter().map(qos_json).collect::<Vec<_>>()}),
            )
        })
        .collect();
    let v = json!({
        "messages": sent.iter().map(Sent::expect_json).collect::<Vec<_>>(),
        "topics": topics,
        "compression": compression,
    });
    let p = dir.join(format!("expect-{}.json", sent.len()));
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    p
}

/// Runs scripts/verify_bag.py; panics with its output unless it succeeds; returns its report.
pub fn verify(files: &[PathBuf], expect: &Path, partial: bool) -> Value {
    let mut cmd = Command::new(python());
    cmd.arg(repo().join("scripts/verify_bag.py"))
        .arg("--expect")
        .arg(expect);
    if partial {
        cmd.arg("--partial");
    } else {
        cmd.arg("--msg-dir").arg(repo().join("msg/msg"));
    }
    cmd.args(files).stdin(Stdio::null());
    let out = cmd.output().expect("run verify_bag.py");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "verify_bag.py failed ({}):\nstdout: {stdout}\nstderr: {stderr}",
        out.status
    );
    let report: Value =
        serde_json::from_str(stdout.lines().last().unwrap_or("")).unwrap_or_else(|e| {
            panic!(
                "verify_bag.py printed no JSON report ({e}):\nstdout: {stdout}\nstderr: {stderr}"
            )
        });
    assert_eq!(report["ok"], true, "{report}");
    report
}

/// Exact JSON comparison where numbers compare by value (an f64 `5.0` equals an integer `5`).
/// An expected string `"f64:<decimal>"` (written by scripts/write_rosbags_bag.py) is a float
/// parsed here with `str::parse` (correctly rounded), compared exactly with an actual number.
pub fn json_eq(expected: &Value, actual: &Value, at: &str) -> Result<(), String> {
    match (expected, actual) {
        (Value::String(e), Value::Number(a)) if e.starts_with("f64:") => {
            let want: f64 = e[4..]
                .parse()
                .map_err(|err| format!("{at}: bad expected float {e}: {err}"))?;
            if a.as_f64() == Some(want) {
                Ok(())
            } else {
                Err(format!("{at}: {a} != expected {want:?}"))
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            let (ek, ak): (Vec<_>, Vec<_>) = (e.keys().collect(), a.keys().collect());
            if ek != ak {
                return Err(format!("{at}: fields {ak:?} != expected {ek:?}"));
            }
            e.iter()
                .try_for_each(|(k, v)| json_eq(v, &a[k], &format!("{at}.{k}")))
        }
        (Value::Array(e), Value::Array(a)) => {
            if e.len() != a.len() {
                return Err(format!("{at}: length {} != expected {}", a.len(), e.len()));
            }
            e.iter()
                .zip(a)
                .enumerate()
                .try_for_each(|(i, (x, y))| json_eq(x, y, &format!("{at}[{i}]")))
        }
        (Value::Number(e), Value::Number(a)) => {
            let same = match (e.as_u64(), a.as_u64(), e.as_i64(), a.as_i64()) {
                (Some(x), Some(y), _, _) => x == y,
                (_, _, Some(x), Some(y)) => x == y,
                _ => e.as_f64() == a.as_f64(),
            };
            if same {
                Ok(())
            } else {
                Err(format!("{at}: {a} != expected {e}"))
            }
        }
        (e, a) => {
            if e == a {
                Ok(())
            } else {
                Err(format!("{at}: {a} != expected {e}"))
            }
        }
    }
}

/// Re-encodes CDR data through the Rust struct (to compare bytes with the original).
pub fn reencode(type_name: &str, cdr: &[u8]) -> Vec<u8> {
    fn r<M: RosMessage>(cdr: &[u8]) -> Vec<u8> {
        M::from_cdr(cdr).unwrap().to_cdr()
    }
    match type_name {
        AccelerationBlock::TYPE_NAME => r::<AccelerationBlock>(cdr),
        Imu::TYPE_NAME => r::<Imu>(cdr),
        TrainPassage::TYPE_NAME => r::<TrainPassage>(cdr),
        TrackState::TYPE_NAME => r::<TrackState>(cdr),
        PsdBands::TYPE_NAME => r::<PsdBands>(cdr),
        SpectrumDeviation::TYPE_NAME => r::<SpectrumDeviation>(cdr),
        DiagnosticArray::TYPE_NAME => r::<DiagnosticArray>(cdr),
        TrackStateEstimate::TYPE_NAME => r::<TrackStateEstimate>(cdr),
        other => panic!("no Rust type for {other}"),
    }
}

/// Topic → (type name, offered QoS profiles).
pub type Topics = BTreeMap<String, (String, Vec<QosProfile>)>;

pub const T0: u64 = 1_700_000_000_123_456_789;

/// Deterministic probe messages of every recorded type, each field a distinct value. float32
/// values are multiples of 1/64 (exact in binary), float64 values are not representable as
/// float32 (e.g. 0.1, 1/3) so a float32/float64 mix-up shows as a mismatch. Returns
/// `(topic, type, QoS)` for each topic and the messages in log-time order.
pub fn probe_messages(t0: u64, rounds: usize) -> (Topics, Vec<Sent>) {
    let mut topics = BTreeMap::new();
    let mut sent = Vec::new();
    let sensor = QosProfile::sensor_data();
    let reliable = QosProfile::default_reliable();
    let latched = QosProfile::latched();
    let mut add = |topics: &mut BTreeMap<_, _>, s: Sent, q: QosProfile| {
        topics
            .entry(s.topic.clone())
            .or_insert((s.type_name.clone(), vec![q]));
        sent.push(s);
    };
    for r in 0..rounds {
        let base = t0 + r as u64 * 1_000_000_000;
        let stamp = |dt: u64| Time::from_nanos((base + dt) as i64);
        let rf = r as f64;
        let acc = AccelerationBlock {
            header: Header {
                stamp: stamp(0),
                frame_id: format!("rail_left_{r}"),
            },
            sensor_id: "rail_left_03".into(),
            axis: AccelerationBlock::AXIS_Z,
            sample_rate_hz: 25_600.0 + rf / 3.0,
            sequence: u64::MAX - r as u64,
            full_scale_mps2: 490.5,
            samples_mps2: (0..(64 + r))
                .map(|k| (k as f32 - 32.0) / 64.0 + r as f32)
                .collect(),
        };
        add(
            &mut topics,
            Sent::of("/symtrack/acceleration", base + 1_000, base + 500, &acc),
            sensor,
        );
        let imu = Imu {
            header: Header {
                stamp: stamp(10),
                frame_id: "imu_sleeper_7".into(),
            },
            orientation: Quaternion {
                x: 0.1,
                y: -0.2,
                z: 0.3 + rf,
                w: 0.9,
            },
            orientation_covariance: std::array::from_fn(|i| -1.0 + i as f64 * 0.1),
            angular_velocity: Vector3 {
                x: 1.0 / 3.0,
                y: -2.5e-3,
                z: rf,
            },
            angular_velocity_covariance: std::array::from_fn(|i| i as f64 * 0.01),
            linear_acceleration: Vector3 {
                x: 0.2,
                y: -9.80665,
                z: 1e-7 * (rf + 1.0),
            },
            linear_acceleration_covariance: std::array::from_fn(
                |i| if i % 4 == 0 { 0.7 } else { 0.0 },
            ),
        };
        add(
            &mut topics,
            Sent::of("/symtrack/imu", base + 2_000, base + 2_000, &imu),
            sensor,
        );
        let passage = TrainPassage {
            header: Header {
                stamp: stamp(20),
                frame_id: String::new(),
            },
            passage_id: format!("S12_{r}"),
            train_id: "U6 – Süd".into(),
            vehicle_type: if r % 2 == 0 {
                "metro_b".into()
            } else {
                String::new()
            },
            speed_mps: 22.2 + rf * 0.1,
            direction: TrainPassage::DIRECTION_DOWN,
            passage_start: Time {
                sec: i32::MAX - 1,
                nanosec: 999_999_999,
            },
            passage_end: Time {
                sec: -3,
                nanosec: 1,
            },
            axle_loads_n: if r % 2 == 0 {
                vec![]
            } else {
                vec![1.0e5 / 3.0, 98_765.432_1, 0.1]
            },
        };
        add(
            &mut topics,
            Sent::of("/symtrack/passage", base + 3_000, base + 2_999, &passage),
            reliable,
        );
        let track = TrackState {
            header: Header {
                stamp: stamp(30),
                frame_id: "section".into(),
            },
            section_id: "S12".into(),
            pad_temperature_c: -12.3 + rf,
            generator_installed: r % 2 == 1,
            irregularity_class: "aar5".into(),
        };
        add(
            &mut topics,
            Sent::of("/symtrack/track_state", base + 4_000, base + 4_000, &track),
            latched,
        );
        let n = 3 + r;
        let f = |k: usize| 10.0 * 2f64.powf(k as f64 / 3.0);
        let bands = PsdBands {
            header: Header {
                stamp: stamp(40),
                frame_id: String::new(),
            },
            passage_id: format!("S12_{r}"),
            channel: "rail_left_03".into(),
            band_centre_hz: (0..n).map(f).collect(),
            band_lower_hz: (0..n).map(|k| f(k) / 2f64.powf(1.0 / 6.0)).collect(),
            band_upper_hz: (0..n).map(|k| f(k) * 2f64.powf(1.0 / 6.0)).collect(),
            predicted_psd: (0..n).map(|k| 1e-3 / (k as f64 + 1.1)).collect(),
            lower_psd: (0..n).map(|k| 0.5e-3 / (k as f64 + 1.1)).collect(),
            upper_psd: (0..n).map(|k| 2e-3 / (k as f64 + 1.1)).collect(),
            measured_psd: (0..n).map(|k| 1.2e-3 / (k as f64 + 1.4)).collect(),
        };
        add(
            &mut topics,
            Sent::of("/symtrack/psd_bands", base + 5_000, base + 5_000, &bands),
            reliable,
        );
        let dev = SpectrumDeviation {
            header: Header {
                stamp: stamp(50),
                frame_id: String::new(),
            },
            passage_id: format!("S12_{r}"),
            sensor_id: "rail_left_03".into(),
            band_centre_hz: (0..n).map(f).collect(),
            band_lower_hz: (0..n).map(|k| f(k) * 0.89).collect(),
            band_upper_hz: (0..n).map(|k| f(k) * 1.12).collect(),
            measured_psd: (0..n).map(|k| 1.1e-3 / (k as f64 + 1.3)).collect(),
            predicted_psd: (0..n).map(|k| 1e-3 / (k as f64 + 1.1)).collect(),
            ratio_db: (0..n).map(|k| 0.3 * k as f64 - 0.7).collect(),
            lower_bound_db: (0..n).map(|k| -3.1 - 0.01 * k as f64).collect(),
            upper_bound_db: (0..n).map(|k| 3.7 + 0.01 * k as f64).collect(),
            flag: (0..n).map(|k| (k % 5) as u8).collect(),
            severity: (0..n).map(|k| (k % 3) as u8).collect(),
            n_tested: n as u32 - 1,
            n_flagged: 1,
            verdict: SpectrumDeviation::SEVERITY_WARN,
        };
        add(
            &mut topics,
            Sent::of("/symtrack/deviation", base + 6_000, base + 6_000, &dev),
            reliable,
        );
        let diag = DiagnosticArray {
            header: Header {
                stamp: stamp(60),
                frame_id: String::new(),
            },
            status: (0..(r % 3))
                .map(|i| DiagnosticStatus {
                    level: DiagnosticStatus::WARN + i as u8,
                    name: format!("symtrack_node: rail_left_0{i}"),
                    message: "gap in stream".into(),
                    hardware_id: if i == 0 {
                        String::new()
                    } else {
                        "acc-sn-0042".into()
                    },
                    values: vec![
                        KeyValue {
                            key: "missing_blocks".into(),
                            value: format!("{}", r + i),
                        },
                        KeyValue {
                            key: "rms_mps2".into(),
                            value: "0.125".into(),
                        },
                    ],
                })
                .collect(),
        };
        add(
            &mut topics,
            Sent::of("/diagnostics", base + 7_000, base + 7_000, &diag),
            reliable,
        );
    }
    (topics, sent)
}

#[test]
fn probe_messages_cover_every_recorded_type_and_round_trip_through_cdr() {
    let (topics, sent) = probe_messages(T0, 3);
    assert_eq!(topics.len(), 7);
    assert_eq!(sent.len(), 21);
    for s in &sent {
        // Round trip Rust → CDR → Rust, via the JSON view.
        let back = decode_json(&s.type_name, &s.cdr).unwrap();
        assert_eq!(reencode(&s.type_name, &s.cdr), s.cdr);
        json_eq(&s.json, &back, &s.topic).unwrap();
    }
}
