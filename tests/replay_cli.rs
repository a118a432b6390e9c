//! `symtrack simulate`, `symtrack replay` and `symtrack bag recover` end to end.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use symtrack::bag::BagReader;
use symtrack::monitor::topics;
use symtrack::msgs::{
    AccelerationBlock, DiagnosticArray, Header, PsdBands, RosMessage, SpectrumDeviation, Time,
    TrainPassage,
};
use symtrack::simulation::demo::write_bag;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run symtrack")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("replay-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// simulate → replay: the 6 demo passages get the verdicts of their presets (4 healthy OK,
/// 2 with the +13 dB fault ERROR; see tests/monitor_pipeline.rs for the tolerances), the
/// --out bag holds the inputs plus decodable derived topics, --plot writes one SVG per
/// passage and sensor, and a second replay writes a byte-identical report.
#[test]
fn simulate_then_replay_round_trip() {
    let dir = tmp("round");
    let bag = dir.join("demo.mcap");
    let out = ok(&run(&["simulate", "--out", s(&bag), "--seed", "1"]));
    assert!(out.contains("6 passages (2 with a fault)"), "{out}");
    let size = std::fs::metadata(&bag).unwrap().len();
    assert!(size < 5_000_000, "demo bag {size} bytes");

    let (derived, report, plots) = (
        dir.join("derived.mcap"),
        dir.join("r1.json"),
        dir.join("plots"),
    );
    let text = ok(&run(&[
        "replay",
        s(&bag),
        "--out",
        s(&derived),
        "--report",
        s(&report),
        "--plot",
        s(&plots),
    ]));
    assert!(text.contains("passages: 6 received, 6 evaluated"), "{text}");
    assert!(text.contains("verdicts: error 2, ok 4"), "{text}");
    assert!(text.contains("bad messages: none"), "{text}");

    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(doc["schema"], "symtrack.replay/1");
    let verdicts: Vec<&str> = doc["passages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["verdict"].as_str().unwrap())
        .collect();
    assert_eq!(verdicts, ["ok", "ok", "ok", "ok", "error", "error"]);
    let gen_: Vec<bool> = doc["passages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["track"]["generator"].as_bool().unwrap())
        .collect();
    assert_eq!(
        gen_,
        [false, false, false, true, true, true],
        "TrackState switches the generator"
    );

    // Derived bag: every input message plus the derived topics, all decodable.
    let n_in = BagReader::open([&bag]).unwrap().count();
    let mut n = std::collections::BTreeMap::<String, usize>::new();
    for m in BagReader::open([&derived]).unwrap() {
        let m = m.unwrap();
        *n.entry(m.topic().to_string()).or_default() += 1;
        match m.topic() {
            topics::PREDICTED | topics::MEASURED => {
                let b = m.decode::<PsdBands>().unwrap();
                assert_eq!(b.band_centre_hz.len(), b.predicted_psd.len());
            }
            topics::DEVIATION => {
                let d = m.decode::<SpectrumDeviation>().unwrap();
                assert_eq!(d.flag.len(), d.band_centre_hz.len());
            }
            topics::DIAGNOSTICS => {
                m.decode::<DiagnosticArray>().unwrap();
            }
            _ => {}
        }
    }
    let inputs = n[topics::ACCELERATION] + n[topics::PASSAGE] + n[topics::TRACK_STATE];
    assert_eq!(inputs, n_in);
    assert_eq!(n[topics::PREDICTED], 12);
    assert_eq!(n[topics::MEASURED], 12);
    assert_eq!(n[topics::DEVIATION], 12);
    assert!(
        n[topics::DIAGNOSTICS] > 60,
        "one per second of log time at least"
    );

    let svgs = std::fs::read_dir(&plots)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert_eq!(svgs, 12);

    let report2 = dir.join("r2.json");
    ok(&run(&["replay", s(&bag), "--report", s(&report2)]));
    assert_eq!(
        std::fs::read(&report).unwrap(),
        std::fs::read(&report2).unwrap(),
        "replay must be deterministic"
    );

    // bag recover on a truncated copy: readable up to its last complete chunk.
    let bytes = std::fs::read(&bag).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let fixed = dir.join("fixed.mcap");
    let text = ok(&run(&["bag", "recover", s(&cut), s(&fixed)]));
    assert!(!text.trim().is_empty());
    let got = BagReader::open([&fixed])
        .unwrap()
        .map(Result::unwrap)
        .count();
    assert!(got > 0 && got < n_in, "recovered {got} of {n_in}");
    // And replay accepts the recovered bag.
    ok(&run(&["replay", s(&fixed)]));
}

/// A bag from another writer with bad messages: undecodable payload, NaN samples, zero
/// sample rate, unknown sensor, bad speed, end before start. Each is counted, replay exits 0.
#[test]
fn replay_counts_bad_messages_and_continues() {
    let dir = tmp("bad");
    let bag = dir.join("bad.mcap");
    let t0: u64 = 1_780_000_000_000_000_000;
    let blk = |sensor: &str, fs: f64, x: f32| AccelerationBlock {
        header: Header {
            stamp: Time::from_nanos(t0 as i64),
            frame_id: String::new(),
        },
        sensor_id: sensor.into(),
        sample_rate_hz: fs,
        samples_mps2: vec![x; 256],
        ..Default::default()
    };
    let pas = |speed: f64, a: u64, b: u64| TrainPassage {
        passage_id: "x".into(),
        speed_mps: speed,
        passage_start: Time::from_nanos(a as i64),
        passage_end: Time::from_nanos(b as i64),
        ..Default::default()
    };
    let ai = AccelerationBlock::type_info().clone();
    let pi = TrainPassage::type_info().clone();
    let msgs = vec![
        (
            topics::ACCELERATION.to_string(),
            ai.clone(),
            t0,
            t0,
            vec![0, 1, 0, 0, 9],
        ),
        (
            topics::ACCELERATION.to_string(),
            ai.clone(),
            t0 + 1,
            t0,
            blk("s1", 5000.0, f32::NAN).to_cdr(),
        ),
        (
            topics::ACCELERATION.to_string(),
            ai.clone(),
            t0 + 2,
            t0,
            blk("s1", 0.0, 1.0).to_cdr(),
        ),
        (
            topics::ACCELERATION.to_string(),
            ai.clone(),
            t0 + 3,
            t0,
            blk("ghost", 5000.0, 1.0).to_cdr(),
        ),
        (
            topics::ACCELERATION.to_string(),
            ai.clone(),
            t0 + 4,
            t0,
            blk("s1", 5000.0, 1.0).to_cdr(),
        ),
        (
            topics::PASSAGE.to_string(),
            pi.clone(),
            t0 + 5,
            t0,
            pas(-3.0, t0, t0 + 10).to_cdr(),
        ),
        (
            topics::PASSAGE.to_string(),
            pi.clone(),
            t0 + 6,
            t0,
            pas(20.0, t0 + 10, t0).to_cdr(),
        ),
    ];
    write_bag(&bag, msgs).unwrap();
    let report = dir.join("r.json");
    let text = ok(&run(&[
        "replay",
        s(&bag),
        "--sensor",
        "s1",
        "--report",
        s(&report),
    ]));
    assert!(text.contains("replayed 7 messages"), "{text}");
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let bad = &doc["summary"]["bad"];
    for (k, v) in [
        ("undecodable", 1),
        ("non_finite_samples", 1),
        ("bad_sample_rate", 1),
        ("unknown_sensor", 1),
        ("bad_speed", 1),
        ("end_before_start", 1),
    ] {
        assert_eq!(bad[k], v, "{k}: {bad}");
    }
    assert!(text.contains("undecodable 1"), "{text}");
}

#[test]
fn replay_rate_out_of_range_is_a_usage_error() {
    for bad in ["0", "-2", "nan", "inf"] {
        let o = run(&["replay", "bags/demo.mcap", &format!("--rate={bad}")]);
        assert_eq!(o.status.code(), Some(2), "--rate {bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--rate") && err.contains("must be > 0"),
            "{err}"
        );
    }
}

/// The bundled `bags/demo.mcap` is what `symtrack simulate --seed 1` writes (README's claim):
/// both replay to the same verdicts and the same flag in every band of every sensor, with
/// band ratios within 0.01 dB. Bytes are not compared: the FFT synthesis may take a
/// different SIMD path on another CPU and change the last bits of the samples; 0.01 dB is
/// far above such rounding and far below any fault (the demo's is +13 dB).
#[test]
fn bundled_demo_bag_is_what_simulate_seed_1_writes() {
    let dir = tmp("bundled");
    let fresh = dir.join("demo.mcap");
    ok(&run(&["simulate", "--out", s(&fresh), "--seed", "1"]));
    let report = |bag: &str, name: &str| -> serde_json::Value {
        let r = dir.join(name);
        ok(&run(&["replay", bag, "--report", s(&r)]));
        serde_json::from_slice(&std::fs::read(&r).unwrap()).unwrap()
    };
    let (a, b) = (
        report("bags/demo.mcap", "a.json"),
        report(s(&fresh), "b.json"),
    );
    let (pa, pb) = (
        a["passages"].as_array().unwrap(),
        b["passages"].as_array().unwrap(),
    );
    assert_eq!(pa.len(), 6);
    assert_eq!(pa.len(), pb.len());
    for (x, y) in pa.iter().zip(pb) {
        assert_eq!(x["passage_id"], y["passage_id"]);
        assert_eq!(x["verdict"], y["verdict"], "{}", x["passage_id"]);
        let (sx, sy) = (
            x["sensors"].as_array().unwrap(),
            y["sensors"].as_array().unwrap(),
        );
        assert_eq!(sx.len(), sy.len());
        for (u, v) in sx.iter().zip(sy) {
            assert_eq!(
                u["flag"], v["flag"],
                "{} {}",
                x["passage_id"], u["sensor_id"]
            );
            for (ru, rv) in u["ratio_db"]
                .as_array()
                .unwrap()
                .iter()
                .zip(v["ratio_db"].as_array().unwrap())
            {
                match (ru.as_f64(), rv.as_f64()) {
                    (Some(ru), Some(rv)) => {
                        assert!(
                            (ru - rv).abs() <= 0.01,
                            "{} {ru} vs {rv} dB",
                            x["passage_id"]
                        )
                    }
                    // A band without a ratio (not tested) must be untested in both.
                    (None, None) => {}
                    other => panic!("{}: {other:?}", x["passage_id"]),
                }
            }
        }
    }
}
