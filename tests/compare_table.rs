//! The paper-reproduction table (`symtrack compare --json`, README "Reproduction"), row by row,
//! against two independent references:
//!
//! 1. **the paper's numbers** with the acceptance each row can carry given what the paper does
//!    not state (docs/model.md, "The paper-reconstruction parameter set"): the natural
//!    frequencies are robust (±0.3 Hz for the calibrated #1, ±1 Hz for #2, ±1.5 Hz for the
//!    generator case #5, whose 0.8 % gap to the paper is unexplained), the generator-induced
//!    *changes* of the PSD peaks have the paper's sign and roughly its size (±1.5 percentage
//!    points for the 4–5 % changes, ±3 points for the 17 % one), the peak-B frequency ratio lies
//!    in 0.88–0.94 (Hertz spring against the rail's local mass: ≈ 0.89 from the generator's mass
//!    and stiffness alone, modulated by wheel interference), body and bogie are unchanged
//!    (< 0.1 %), and the rail below 200 Hz changes by "a few per cent" (< 10 %);
//! 2. **an independent NumPy/SciPy prototype** of the same reconstruction (same parameter set,
//!    written separately while the formulation was prepared) for the absolute peak values the
//!    paper's missing tables make unreproducible: frequencies within 2 % below 100 Hz (0.5 Hz
//!    grid steps, 1 % at 50 Hz, plus the ripple of the four-wheel interference) and 5 % for
//!    peak B (a multi-peak ripple region where the highest lobe can move between neighbours),
//!    PSD values within 6 %.
//!
//! The absolute peak frequencies are 30–40 % above the paper's (README explains why); they are
//! checked against the prototype, not the paper.

use serde_json::Value;
use std::process::Command;

fn table() -> Vec<Value> {
    let o = Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["compare", "--json"])
        .output()
        .expect("run symtrack compare");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).expect("compare --json is JSON");
    assert_eq!(v["schema"], "symtrack.compare/1");
    v["rows"].as_array().expect("rows").clone()
}

fn ours(rows: &[Value], id: &str) -> f64 {
    let r = rows
        .iter()
        .find(|r| r["id"] == id)
        .unwrap_or_else(|| panic!("row {id} missing"));
    r["symtrack"]
        .as_f64()
        .unwrap_or_else(|| panic!("row {id}: no value: {r}"))
}

fn within(rows: &[Value], id: &str, want: f64, tol: f64, what: &str) {
    let got = ours(rows, id);
    assert!(
        (got - want).abs() <= tol,
        "row {id} ({what}): {got} vs {want} ± {tol}"
    );
}

fn within_rel(rows: &[Value], id: &str, want: f64, rel: f64, what: &str) {
    let got = ours(rows, id);
    assert!(
        (got / want - 1.0).abs() <= rel,
        "row {id} ({what}): {got} vs {want} ± {:.0} %",
        rel * 100.0
    );
}

#[test]
fn reproduction_table_rows_match_the_paper_within_their_acceptance() {
    let rows = table();
    within(&rows, "1", 124.9, 0.3, "constant-stiffness rail mode");
    within(&rows, "2", 158.7, 1.0, "K(f) rail mode");
    within(&rows, "4", 36.0, 0.5, "constant-stiffness error vs test");
    within(&rows, "5", 142.1, 1.5, "generator rail mode");
    assert!(ours(&rows, "7") < 0.1, "body/bogie change");
    within(&rows, "8d", -4.56, 1.5, "wheelset peak change");
    within(&rows, "9d", -4.66, 1.5, "rail peak A change");
    within(&rows, "10e", 17.2, 3.0, "rail peak B change");
    let ratio = ours(&rows, "10f");
    assert!((0.88..=0.94).contains(&ratio), "peak B ratio {ratio}");
    assert!(ours(&rows, "11") < 10.0, "rail below 200 Hz");
    // Row 6: the generator-induced drop grows with mode order.
    let r6 = rows.iter().find(|r| r["id"] == "6").unwrap();
    let text = r6["symtrack_text"].as_str().unwrap();
    let nums: Vec<f64> = text
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|t| t.parse().ok())
        .collect();
    assert!(nums.len() == 2 && nums[1] > 2.0 * nums[0], "row 6: {text}");
}

#[test]
fn reproduction_table_peaks_match_the_independent_prototype() {
    let rows = table();
    within_rel(&rows, "8a", 53.0, 0.02, "wheelset peak frequency");
    within_rel(&rows, "8b", 1.03, 0.06, "wheelset peak, normal");
    within_rel(&rows, "8c", 0.98, 0.06, "wheelset peak, generator");
    within_rel(&rows, "9a", 54.5, 0.02, "rail peak A frequency");
    within_rel(&rows, "9b", 0.78, 0.06, "rail peak A, normal");
    within_rel(&rows, "9c", 0.75, 0.06, "rail peak A, generator");
    within_rel(&rows, "10a", 828.0, 0.05, "rail peak B frequency, normal");
    within_rel(
        &rows,
        "10b",
        766.0,
        0.05,
        "rail peak B frequency, generator",
    );
    within_rel(&rows, "10c", 0.49, 0.06, "rail peak B, normal");
    within_rel(&rows, "10d", 0.56, 0.06, "rail peak B, generator");
}
