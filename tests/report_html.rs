//! `replay --html` (issue 13 §1): the page parses with Python's html.parser (stdlib), is
//! self-contained (no script, no external reference), holds every passage with an inline SVG
//! plot and a band table per sensor, and every number it shows equals the `--report` JSON of
//! the same replay: `data-value` exactly (the JSON's own text), the cell text that value
//! rounded (within half a unit of its last shown digit).
//!
//! Evidence: plumbing (both outputs come from the same monitor run); what is checked is that
//! the page carries the JSON's numbers unaltered and readable, which the parser checks
//! independently of the Rust renderer.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("report-html-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn symtrack(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Parses the page with html.parser and prints, as JSON: per passage section its id, sensors
/// (id, number of inline svgs, band rows as {data-key: [data-value, text]}), the summary
/// tables as {data-key: data-value}, the tags seen, and every src/href attribute.
const PARSER: &str = r#"
import json, sys
from html.parser import HTMLParser

class P(HTMLParser):
    def __init__(self):
        super().__init__()
        self.passages, self.tags, self.refs, self.tables = [], set(), [], {}
        self.stack, self.cell, self.text = [], None, ""
        self.table = None
    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        for k in ("src", "href"):
            if k in a: self.refs.append(a[k])
        if tag == "section" and a.get("class") == "passage":
            self.passages.append({"id": a["data-passage-id"], "sensors": []})
        if tag == "div" and a.get("class") == "sensor":
            self.passages[-1]["sensors"].append({"id": a["data-sensor-id"], "svgs": 0, "rows": []})
        if tag == "svg" and self.passages and self.passages[-1]["sensors"]:
            self.passages[-1]["sensors"][-1]["svgs"] += 1
        if tag == "table":
            self.table = a.get("id") or a.get("class")
            if self.table in ("totals", "verdicts", "bad-input"): self.tables[self.table] = {}
        if tag == "tr" and self.table == "bands":
            self.passages[-1]["sensors"][-1]["rows"].append({})
        if tag == "td" and "data-key" in a:
            self.cell, self.text = (a["data-key"], a.get("data-value")), ""
    def handle_data(self, d):
        if self.cell: self.text += d
    def handle_endtag(self, tag):
        if tag == "td" and self.cell:
            k, v = self.cell
            if self.table == "bands":
                self.passages[-1]["sensors"][-1]["rows"][-1][k] = [v, self.text.strip()]
            elif self.table in self.tables:
                self.tables[self.table][k] = v
            self.cell = None
        if tag == "table": self.table = None

p = P()
p.feed(open(sys.argv[1], encoding="utf-8").read())
p.close()
print(json.dumps({"passages": p.passages, "tags": sorted(p.tags), "refs": p.refs, "tables": p.tables}))
"#;

fn python() -> PathBuf {
    std::env::var_os("SYMTRACK_PYTHON")
        .filter(|p| !p.is_empty())
        .map_or_else(|| PathBuf::from("python3"), PathBuf::from)
}

/// `text` is `value` rounded: |text − value| ≤ half a unit of the last digit shown (+1e-12
/// relative for the decimal conversion).
fn rounds(text: &str, value: f64) {
    let shown: f64 = text
        .parse()
        .unwrap_or_else(|_| panic!("cell text {text:?}"));
    let mantissa = text.split(['e', 'E']).next().unwrap();
    let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    let exp: i32 = text
        .split_once(['e', 'E'])
        .map_or(0, |(_, e)| e.parse().unwrap());
    let half_unit = 0.5 * 10f64.powi(exp - decimals);
    assert!(
        (shown - value).abs() <= half_unit + 1e-12 * value.abs(),
        "{text} shows {value}"
    );
}

#[test]
fn html_report_holds_every_passage_with_the_json_numbers() {
    let dir = tmp("demo");
    let bag = dir.join("demo.mcap");
    symtrack(&["simulate", "--out", bag.to_str().unwrap(), "--seed", "1"]);
    let (json, html) = (dir.join("r.json"), dir.join("r.html"));
    symtrack(&[
        "replay",
        bag.to_str().unwrap(),
        "--report",
        json.to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.starts_with("<!DOCTYPE html>"));
    let o = Command::new(python())
        .args(["-c", PARSER])
        .arg(&html)
        .output()
        .expect("python3");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();

    // Self-contained: no script, no link/img/iframe, only in-page fragment references.
    let tags: Vec<&str> = got["tags"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    for t in ["script", "link", "img", "iframe", "object", "embed"] {
        assert!(!tags.contains(&t), "<{t}> in the page");
    }
    for r in got["refs"].as_array().unwrap() {
        assert!(
            r.as_str().unwrap().starts_with('#'),
            "external reference {r}"
        );
    }
    assert!(
        !page.contains("http://")
            || page.matches("http://").count()
                == page.matches("xmlns=\"http://www.w3.org/2000/svg\"").count(),
        "only SVG namespace URIs"
    );

    // Summary tables equal the JSON summary.
    let summary = &doc["summary"];
    for k in [
        "events",
        "blocks",
        "passages_received",
        "passages_evaluated",
    ] {
        assert_eq!(got["tables"]["totals"][k], summary[k].to_string(), "{k}");
    }
    for (k, v) in summary["verdicts"].as_object().unwrap() {
        assert_eq!(got["tables"]["verdicts"][k], v.to_string(), "verdict {k}");
    }
    assert_eq!(
        got["tables"]["bad-input"].as_object().unwrap().len(),
        summary["bad"].as_object().unwrap().len()
    );

    // Every passage, every sensor, every band: the JSON's numbers.
    let passages = doc["passages"].as_array().unwrap();
    let shown = got["passages"].as_array().unwrap();
    assert_eq!(passages.len(), 6, "the demo bag's 6 passages");
    assert_eq!(shown.len(), passages.len());
    let mut cells = 0;
    for (p, s) in passages.iter().zip(shown) {
        assert_eq!(s["id"], p["passage_id"]);
        let sensors = p["sensors"].as_array().unwrap();
        assert_eq!(s["sensors"].as_array().unwrap().len(), sensors.len());
        for (js, hs) in sensors.iter().zip(s["sensors"].as_array().unwrap()) {
            assert_eq!(hs["id"], js["sensor_id"]);
            assert_eq!(hs["svgs"], 1, "one inline plot per sensor");
            let channel = p["report"]["channels"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["channel"] == js["sensor_id"])
                .unwrap();
            let rows = hs["rows"].as_array().unwrap();
            // The header row has no data cells.
            let rows: Vec<&serde_json::Value> = rows
                .iter()
                .filter(|r| !r.as_object().unwrap().is_empty())
                .collect();
            assert_eq!(rows.len(), js["band_label"].as_array().unwrap().len());
            for (i, row) in rows.iter().enumerate() {
                let bounds = &channel["bands"][i];
                for (key, want) in [
                    ("band_centre_hz", &js["band_centre_hz"][i]),
                    ("band_lower_hz", &js["band_lower_hz"][i]),
                    ("band_upper_hz", &js["band_upper_hz"][i]),
                    ("measured_psd", &js["measured_psd"][i]),
                    ("predicted_psd", &js["predicted_psd"][i]),
                    ("ratio_db", &js["ratio_db"][i]),
                    ("lower_db", &bounds["lower_db"]),
                    ("upper_db", &bounds["upper_db"]),
                ] {
                    let (value, text) =
                        (row[key][0].as_str().unwrap(), row[key][1].as_str().unwrap());
                    let what = format!("{} {} band {i} {key}", p["passage_id"], js["sensor_id"]);
                    match want.as_f64() {
                        None => assert_eq!(value, "null", "{what}"),
                        // Within 1 ulp: serde_json's parser (without its float_roundtrip
                        // feature) may read the JSON's text 1 ulp off; Rust's parse of
                        // data-value is correctly rounded.
                        Some(w) => {
                            let v: f64 = value.parse().unwrap();
                            assert!(
                                (v - w).abs() <= w.abs() * f64::EPSILON,
                                "{what}: {v} vs {w}"
                            );
                        }
                    }
                    if let Some(w) = want.as_f64() {
                        rounds(text, w);
                        cells += 1;
                    }
                }
                assert_eq!(row["flag"][1], js["flag"][i]);
                assert_eq!(row["severity"][1], js["severity"][i]);
            }
        }
    }
    assert!(cells > 100, "{cells} numeric cells checked");
}
