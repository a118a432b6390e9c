//! Command-line behaviour (engine issue, test 6): every configuration error class gives
//! one clear message naming key, value and range, and exit status 2; the main commands run.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_symtrack"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run symtrack")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("symtrack-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_config_error_class_exits_2_with_its_message() {
    let paper =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")).unwrap();
    let dir = tmp("errors");
    let unknown = dir.join("unknown.yaml");
    std::fs::write(
        &unknown,
        paper.replace(
            "        loss_factor: 0.0                     # dimensionless; not used",
            "        loss_factr: 0.0 # typo\n        loss_factor: 0.0 # not used",
        ),
    )
    .unwrap();
    let missing = dir.join("missing.yaml");
    std::fs::write(
        &missing,
        paper.replace("        f0_hz: 4.0 ", "        # f0_hz removed "),
    )
    .unwrap();
    let unknown_s = unknown.to_str().unwrap();
    let missing_s = missing.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--params", unknown_s],
            "track.pad.loss_factr: unknown field `loss_factr`",
        ),
        (
            vec!["--params", missing_s],
            "track.pad: missing field `f0_hz`",
        ),
        (
            vec!["--set", "vehicle.bogie_mass_kg=.nan"],
            "vehicle.bogie_mass_kg = NaN: must be a finite number",
        ),
        (
            vec!["--set", "track.rail.youngs_modulus_pa=.inf"],
            "track.rail.youngs_modulus_pa = inf: must be a finite number",
        ),
        (
            vec!["--set", "vehicle.car_body_mass_kg=-3"],
            "vehicle.car_body_mass_kg = -3: must be > 0 (kg)",
        ),
        (
            vec![
                "--set",
                "track.pad.k0_n_per_m=0",
                "--set",
                "track.calibration.method=none",
            ],
            "track.pad.k0_n_per_m = 0: must be > 0 (N/m)",
        ),
        (
            vec![
                "--set",
                "track.support_spacing_m=0",
                "--set",
                "track.calibration.method=none",
            ],
            "track.support_spacing_m = 0: must be > 0 (m)",
        ),
        (
            vec!["--speed-mps", "-5"],
            "vehicle.speed_mps = -5: must be > 0 and ≤ 150 (m/s)",
        ),
        (
            vec!["--set", "track.pad.f0_hz=0"],
            "track.pad.f0_hz = 0: must be > 0 (Hz)",
        ),
        (
            vec!["--fmin", "500", "--fmax", "100"],
            "analysis.fmin_hz = 500: must be < analysis.fmax_hz = 100 (Hz)",
        ),
        (
            vec!["--set", "irregularity.grade=0"],
            "irregularity.grade = 0: AAR grade must be an integer in [1, 6]",
        ),
        (
            vec!["--set", "irregularity.grade=9"],
            "irregularity.grade = 9: AAR grade must be an integer in [1, 6]",
        ),
        (
            vec!["--set", "track.calibration.derived_spacing_m=0.6"],
            "track.calibration.derived_spacing_m = 0.6: disagrees with K0/((2π f)² m)",
        ),
        (
            vec!["--params", "does/not/exist.yaml"],
            "cannot read parameter file does/not/exist.yaml",
        ),
        (
            vec!["--speed-mps", "10:5:1"],
            "--speed-mps 10:5:1: need START ≤ STOP and STEP > 0",
        ),
    ];
    for (args, expected) in cases {
        let mut a = vec!["predict"];
        a.extend(&args);
        let o = run(&a);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(expected),
            "{args:?}: expected '{expected}' in '{err}'"
        );
        assert_eq!(err.lines().count(), 1, "one clear line: {err}");
        assert!(
            o.stdout.is_empty(),
            "nothing printed on stdout for {args:?}"
        );
    }
    // The same validation covers every subcommand.
    for sub in ["modes", "compare", "config"] {
        let o = run(&[sub, "--set", "vehicle.speed_mps=0"]);
        assert_eq!(o.status.code(), Some(2), "{sub}");
    }
    // A usage error (unknown flag) is also status 2.
    assert_eq!(run(&["predict", "--no-such-flag"]).status.code(), Some(2));
}

#[test]
fn predict_json_follows_the_documented_schema() {
    let o = run(&[
        "predict", "--points", "200", "--log", "--fmin", "0.5", "--fmax", "2000", "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["schema"], "symtrack.predict/1");
    assert_eq!(v["generator"], false);
    assert!((v["speed_mps"].as_f64().unwrap() - 22.2222).abs() < 1e-9);
    let f = v["frequency_hz"].as_array().unwrap();
    assert_eq!(f.len(), 200);
    let keys = [
        "car_body_bounce_accel",
        "car_body_pitch_accel",
        "bogie1_bounce_accel",
        "bogie2_bounce_accel",
        "wheelset1_accel",
        "wheelset2_accel",
        "wheelset3_accel",
        "wheelset4_accel",
        "rail_contact1_accel",
        "rail_contact2_accel",
        "rail_contact3_accel",
        "rail_contact4_accel",
        "rail_sensor_accel",
        "contact_force1",
        "contact_force2",
        "contact_force3",
        "contact_force4",
    ];
    for k in keys {
        let psd = v["psd"][k].as_array().unwrap_or_else(|| panic!("psd.{k}"));
        assert_eq!(psd.len(), 200);
        assert!(psd.iter().all(|x| x.as_f64().unwrap() >= 0.0));
        assert!(v["units"][k].is_string());
        assert!(v["peaks"][k].is_array());
        assert!(v["bands"]["rms"][k].is_array());
    }
    assert_eq!(v["units"]["contact_force1"], "N^2/Hz");
    assert_eq!(v["units"]["car_body_pitch_accel"], "(rad/s^2)^2/Hz");
}

#[test]
fn sweep_writes_one_result_per_speed_and_outputs_csv_and_plots() {
    let dir = tmp("sweep");
    let out = dir.join("sweep");
    let csv = dir.join("csv");
    let o = run(&[
        "predict",
        "--speed-mps",
        "10:14:2",
        "--points",
        "50",
        "--out-dir",
        out.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let files: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert_eq!(files.len(), 3, "10, 12, 14 m/s");
    let table = String::from_utf8_lossy(&o.stdout);
    assert_eq!(table.lines().count(), 4, "header + 3 speeds:\n{table}");
    let svg = dir.join("p.svg");
    let png = dir.join("p.png");
    for p in [&svg, &png] {
        let o = run(&[
            "predict",
            "--points",
            "100",
            "--plot",
            p.to_str().unwrap(),
            "--compare",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(std::fs::metadata(p).unwrap().len() > 10_000);
    }
    let csv1 = dir.join("csv1");
    assert!(
        run(&["predict", "--points", "30", "--csv", csv1.to_str().unwrap()])
            .status
            .success()
    );
    let text = std::fs::read_to_string(csv1.join("rail_sensor_accel.csv")).unwrap();
    assert!(
        text.starts_with("frequency_hz,psd_m_s22Hz\n") || text.starts_with("frequency_hz,psd_")
    );
    assert_eq!(text.lines().count(), 31);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn modes_config_and_compare_run() {
    let o = run(&["modes", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["schema"], "symtrack.modes/1");
    assert_eq!(v["constant_hz"].as_array().unwrap().len(), 20);
    assert_eq!(v["iterations"].as_array().unwrap().len(), 20);
    let o = run(&["config", "--resolved", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        (v["derived"]["hertz_stiffness_n_per_m"].as_f64().unwrap() / 1.189e9 - 1.0).abs() < 5e-4
    );
    // The YAML form is a loadable parameter file.
    let o = run(&["config", "--resolved"]);
    let dir = tmp("resolved");
    let f = dir.join("resolved.yaml");
    std::fs::write(&f, &o.stdout).unwrap();
    assert!(
        run(&["config", "--params", f.to_str().unwrap()])
            .status
            .success()
    );
    let o = run(&["compare", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `symtrack node` refuses bad configurations before touching the network: exit 2 and one
/// line naming the key (no DDS participant is created, so this runs outside a namespace).
#[cfg(feature = "node")]
#[test]
fn node_configuration_errors_exit_2_before_any_network_use() {
    for (args, want) in [
        (
            &["node", "--params-file", "config/paper.yaml"][..],
            "node.sensors = []",
        ),
        (
            &[
                "node",
                "--params-file",
                "config/site.yaml",
                "--set",
                "node.namespace=wayside",
            ],
            "node.namespace = wayside",
        ),
        (
            &[
                "node",
                "--params-file",
                "config/site.yaml",
                "--set",
                "node.qos.outputs.depth=0",
            ],
            "node.qos.outputs.depth = 0",
        ),
        (
            &["node", "--params-file", "config/site.yaml", "--run-for=0"],
            "--run-for 0",
        ),
    ] {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("ready"), "{args:?} started a node: {err}");
    }
}
