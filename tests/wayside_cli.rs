//! `symtrack predict --wayside SENSOR` end to end: JSON schema, CSV and plot files, and the
//! usage error for an unknown sensor (exit 2, one line naming the configured sensors).

use std::process::Command;

fn symtrack(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

const FAST: [&str; 8] = [
    "--set",
    "analysis.fmin_hz=5",
    "--set",
    "analysis.points=600",
    "--set",
    "analysis.spacing=log",
    "--params",
    "config/site.yaml",
];

/// The JSON result carries the schema, the sensor, bands in the monitor's layout with bounds
/// around their expectation, and (for the mid-span sensor at 80 km/h) pass-by degrees of
/// freedom below the stationary ones in every resolved band where the exact covariance applies
/// (the four wheels roll over the same rail at the sensor, so their responses are coherent).
#[test]
fn wayside_json_csv_and_plot() {
    let dir = std::env::temp_dir().join(format!("symtrack_wayside_cli_{}", std::process::id()));
    let plot = dir.join("w.svg");
    let csv = dir.join("csv");
    let mut args = vec!["predict", "--wayside", "rail_z_1", "--json"];
    args.extend(FAST);
    args.extend([
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    let o = symtrack(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["schema"], "symtrack.wayside/1");
    assert_eq!(v["sensor"]["id"], "rail_z_1");
    let bands = v["bands"].as_array().unwrap();
    assert!(bands.len() >= 15, "{} bands", bands.len());
    let mut fewer = 0;
    for b in bands {
        let (e, lo, hi) = (
            b["mean_square"].as_f64().unwrap(),
            b["lower_mean_square"].as_f64().unwrap(),
            b["upper_mean_square"].as_f64().unwrap(),
        );
        assert!(lo < e && e < hi, "{b}");
        if b["resolved"].as_bool().unwrap() && b["covered"].as_bool().unwrap() {
            assert!(
                b["edof"].as_f64().unwrap() < b["stationary_edof"].as_f64().unwrap(),
                "{b}"
            );
            fewer += 1;
        }
    }
    assert!(fewer >= 5);
    for f in ["wayside_bins.csv", "wayside_bands.csv", "wayside_map.csv"] {
        assert!(csv.join(f).metadata().unwrap().len() > 100, "{f}");
    }
    assert!(plot.exists() && dir.join("w_map.svg").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// An unknown sensor id is a usage error naming the configured ones.
#[test]
fn unknown_wayside_sensor_is_a_usage_error() {
    let mut args = vec!["predict", "--wayside", "nope"];
    args.extend(FAST);
    let o = symtrack(&args);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no such sensor") && e.contains("rail_z_1, rail_z_2"),
        "{e}"
    );
}
