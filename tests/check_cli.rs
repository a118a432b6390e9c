//! `symtrack check`, test 4: runs for every preset (exit 0 whatever the verdict), `--json`
//! parses and agrees with the table, `--plot` writes SVG and PNG, a CSV record gives the
//! same measured bands as the synthetic passage it was written from, and bad input exits 2
//! with one clear line naming the option, the value and the allowed range.

use std::path::PathBuf;
use std::process::{Command, Output};
use symtrack::simulation::{Fault, PassageSpec, synthesize};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("check")
        .args(args)
        .output()
        .expect("run symtrack")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("symtrack-check-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Extra arguments a preset needs with config/paper.yaml (no generator configured).
fn preset_args(preset: &str) -> Vec<&'static str> {
    if preset == "generator-missing" {
        vec!["--set", "track.generator.enabled=true"]
    } else {
        vec![]
    }
}

const PRESETS: [&str; 7] = [
    "healthy",
    "pad-softening",
    "pad-hardening",
    "generator-missing",
    "generator-added",
    "rough-track",
    "loose-sensor",
];

#[test]
fn every_preset_runs_and_json_matches_the_table() {
    for preset in PRESETS {
        let mut args = vec!["--synthetic", preset];
        args.extend(preset_args(preset));
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{preset}: {}", text(&o.stderr));
        let table = text(&o.stdout);
        assert!(
            table.starts_with(&format!(
                "symtrack check: synthetic passage, preset {preset} ("
            )),
            "{table}"
        );
        let verdict_line = table
            .lines()
            .find(|l| l.starts_with("verdict: "))
            .expect("verdict line");
        // One screen: header, 19 tested bands, summary lines.
        assert!(
            table.lines().count() <= 32,
            "{preset}: {} lines",
            table.lines().count()
        );

        args.push("--json");
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{preset}");
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
        assert_eq!(v["schema"], "symtrack.check/1");
        assert_eq!(v["source"]["kind"], "synthetic");
        assert_eq!(v["source"]["preset"], preset);
        assert_eq!(v["source"]["spec"]["seed"], 1);
        let report = &v["comparison"]["report"];
        let verdict = v["verdict"].as_str().unwrap();
        assert_eq!(report["severity"], verdict);
        // The table states the same verdict and count.
        let n_flagged = report["n_flagged"].as_u64().unwrap();
        let n_tested = report["n_tested"].as_u64().unwrap();
        // … followed by the model-based identification's decision, the same as in the JSON.
        let changed = v["identification"]["Ok"]["glrt"]["changed"]
            .as_bool()
            .expect("identification ran");
        assert_eq!(
            verdict_line,
            format!(
                "verdict: {} — {n_flagged} of {n_tested} tested bands flagged; track state {} (model-based identification)",
                verdict.to_uppercase(),
                if changed { "CHANGED" } else { "as calibrated" }
            ),
            "{preset}"
        );
        // Default setup: 5120 Hz, Welch 4096 ⇒ bands 16 Hz – 1 kHz resolved and tested.
        assert_eq!(n_tested, 19, "{preset}");
        let bands = report["channels"][0]["bands"].as_array().unwrap();
        assert_eq!(
            bands.len(),
            v["comparison"]["bands"].as_array().unwrap().len()
        );
        // Outcomes the physics makes certain with the default rule (test 3 derives them):
        match preset {
            "healthy" => assert_eq!(verdict, "ok"),
            "rough-track" => {
                // +5.1 dB everywhere: every band from 63 Hz up is HIGH, none LOW.
                for b in bands {
                    let c = b["band"]["center_hz"].as_f64().unwrap();
                    if c > 60.0 && b["lower_db"].is_number() {
                        assert_eq!(b["flag"], "high", "{b}");
                    }
                    assert_ne!(b["flag"], "low");
                }
            }
            "loose-sensor" => {
                assert_eq!(verdict, "error");
                assert_eq!(report["top"][0]["label"], "500");
            }
            "generator-missing" => assert_eq!(v["predicted_generator"], true),
            _ => {}
        }
    }
}

#[test]
fn plots_are_written_as_svg_and_png() {
    let dir = tmp("plots");
    for (preset, ext) in [("loose-sensor", "svg"), ("pad-softening", "png")] {
        let path = dir.join(format!("{preset}.{ext}"));
        let o = run(&["--synthetic", preset, "--plot", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.len() > 10_000, "{preset}: {} bytes", bytes.len());
        match ext {
            "svg" => {
                let s = text(&bytes);
                assert!(s.contains("<svg") && s.contains("Band PSD, measured vs predicted"));
            }
            _ => assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n"),
        }
    }
}

#[test]
fn a_csv_record_is_judged_like_the_synthetic_passage_it_came_from() {
    let loaded = symtrack::config::load(
        &PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &[],
    )
    .unwrap();
    let healthy = loaded.build(None);
    let spec = PassageSpec {
        seed: 9,
        duration_s: 8.0,
        ..PassageSpec::new(healthy.speed_mps)
    };
    let rec = synthesize(&healthy, &Fault::Healthy, &spec).unwrap();
    let dir = tmp("record");
    let csv = dir.join("passage.csv");
    let mut body = String::from("time_s,accel_mps2\n");
    for (n, x) in rec.samples.iter().enumerate() {
        // Shortest round-trip representation: the samples are read back exactly.
        body.push_str(&format!(
            "{:?},{x:?}\n",
            10.0 + n as f64 / spec.sample_rate_hz
        ));
    }
    std::fs::write(&csv, body).unwrap();
    let passage = format!("{}:{}", rec.passage.start_s, rec.passage.end_s);
    let from_csv = run(&[
        "--record",
        csv.to_str().unwrap(),
        "--passage-s",
        &passage,
        "--json",
    ]);
    assert_eq!(
        from_csv.status.code(),
        Some(0),
        "{}",
        text(&from_csv.stderr)
    );
    let synthetic = run(&[
        "--synthetic",
        "healthy",
        "--seed",
        "9",
        "--duration-s",
        "8",
        "--json",
    ]);
    let (a, b): (serde_json::Value, serde_json::Value) = (
        serde_json::from_slice(&from_csv.stdout).unwrap(),
        serde_json::from_slice(&synthetic.stdout).unwrap(),
    );
    assert_eq!(a["source"]["kind"], "record");
    assert_eq!(a["source"]["start_time_s"], 10.0);
    assert_eq!(a["verdict"], "ok");
    let bands = |v: &serde_json::Value| {
        v["comparison"]["report"]["channels"][0]["bands"]
            .as_array()
            .unwrap()
            .clone()
    };
    let (ba, bb) = (bands(&a), bands(&b));
    assert_eq!(ba.len(), bb.len());
    for (x, y) in ba.iter().zip(&bb) {
        let (mx, my) = (
            x["measured_psd"].as_f64().unwrap(),
            y["measured_psd"].as_f64().unwrap(),
        );
        // Same samples; the sample rate inferred from the time column differs from 5120 Hz
        // only by the rounding of the times (≈ 1e-12 relative).
        assert!(
            (mx / my - 1.0).abs() < 1e-6,
            "{}: {mx} vs {my}",
            x["band"]["label"]
        );
        assert_eq!(x["flag"], y["flag"]);
    }
    // The whole record (ramps and quiet included) reads low: that is why the passage
    // interval must be given (docs/model.md, "The fixed-vehicle, moving-irregularity model").
    let whole = run(&["--record", csv.to_str().unwrap(), "--json"]);
    let w: serde_json::Value = serde_json::from_slice(&whole.stdout).unwrap();
    let ratios: Vec<f64> = bands(&w)
        .iter()
        .filter_map(|b| b["ratio_db"].as_f64())
        .collect();
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    // Power fraction of the envelope: (8 + 2·2·3/8)/14 s = 0.68 ⇒ ≈ −1.7 dB.
    assert!(
        (-2.3..-1.1).contains(&mean),
        "whole-record mean ratio {mean} dB"
    );

    // Bad records.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "time_s,accel_mps2\n0,1\n0.001,2\nfoo,3\n").unwrap();
    let o = run(&["--record", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr)
            .contains("bad.csv:4 = 'foo,3': expected two finite numbers time_s,accel_mps2"),
        "{}",
        text(&o.stderr)
    );
    std::fs::write(&bad, "0,1\n0.001,2\n0.0025,3\n0.003,1\n").unwrap();
    let o = run(&["--record", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("non-uniform sampling"),
        "{}",
        text(&o.stderr)
    );
    let o = run(&["--record", csv.to_str().unwrap(), "--passage-s", "5:99"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("--passage-s 5:99: need 0 ≤ START < END ≤ 14"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn bad_input_exits_2_with_one_clear_line() {
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--synthetic", "healthy", "--sample-rate-hz", "0"],
            "--sample-rate-hz 0: must be in [100, 200000] (Hz)",
        ),
        (
            vec!["--synthetic", "healthy", "--sample-rate-hz", "fast"],
            "--sample-rate-hz fast: not a number",
        ),
        (
            vec!["--synthetic", "healthy", "--duration-s", "-1"],
            "--duration-s -1: must be > 0 and ≤ 3600 (s)",
        ),
        (
            vec!["--synthetic", "healthy", "--duration-s", "0.5"],
            "--duration-s 0.5: the passage interval holds 2560 samples at 5120 Hz, fewer than one Welch segment (monitoring.welch.segment_len = 4096)",
        ),
        (
            vec!["--synthetic", "pad-soft"],
            "--synthetic pad-soft: unknown preset; allowed: healthy, pad-softening, pad-hardening, generator-missing, generator-added, rough-track, loose-sensor",
        ),
        (vec![], "check: give --synthetic PRESET"),
        (
            vec!["--synthetic", "healthy", "--speed-mps", "-5"],
            "vehicle.speed_mps = -5: must be > 0 and ≤ 150 (m/s)",
        ),
        (
            vec!["--synthetic", "healthy", "--seed", "-3"],
            "--seed -3: must be an integer",
        ),
        (
            vec!["--synthetic", "healthy", "--noise-floor", "-1"],
            "--noise-floor -1: must be finite and ≥ 0",
        ),
        (
            vec![
                "--synthetic",
                "healthy",
                "--hum-hz",
                "5000",
                "--hum-amplitude",
                "0.1",
            ],
            "--hum-hz 5000: must be > 0 and < f_s/2 = 2560 (Hz)",
        ),
        (
            vec!["--synthetic", "pad-softening", "--pad-factor", "0"],
            "--pad-factor 0: must be > 0 and ≤ 10",
        ),
        (
            vec!["--synthetic", "healthy", "--pad-factor", "0.5"],
            "--pad-factor only applies to --synthetic pad-softening or pad-hardening",
        ),
        (
            vec!["--synthetic", "loose-sensor", "--mount-damping", "2"],
            "--mount-damping 2: must be in (0, 1]",
        ),
        (
            vec!["--synthetic", "generator-missing"],
            "--synthetic generator-missing: the configured track has no generator (track.generator.enabled = false); use --set track.generator.enabled=true",
        ),
        (
            vec![
                "--synthetic",
                "rough-track",
                "--set",
                "irregularity.grade=2",
            ],
            "--synthetic rough-track: AAR grade 2 has no grade 2 step(s) rougher",
        ),
        (
            vec!["--synthetic", "healthy", "--plot", "out.pdf"],
            "--plot out.pdf: the file must end in .svg or .png",
        ),
        (
            vec![
                "--synthetic",
                "healthy",
                "--set",
                "monitoring.deviation.confidence=1.5",
            ],
            "monitoring = config field `confidence` = 1.5 is invalid",
        ),
        (
            vec![
                "--synthetic",
                "healthy",
                "--duration-s",
                "3000",
                "--sample-rate-hz",
                "200000",
            ],
            "--duration-s 3000: the record (passage + 2 × (ramp + quiet) = 3006.0 s at 200000 Hz) would hold 601200000 samples, more than 16777216",
        ),
        (
            vec!["--record", "does/not/exist.csv"],
            "--record does/not/exist.csv: cannot be read",
        ),
    ];
    for (args, expected) in cases {
        let o = run(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(expected),
            "{args:?}: expected '{expected}' in '{err}'"
        );
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
    // Synthesis-only options conflict with --record (a clap usage error, also status 2).
    assert_eq!(
        run(&["--record", "x.csv", "--seed", "3"]).status.code(),
        Some(2)
    );
}
