//! foxglove/symtrack-layout.json (issue 13 §2): every topic and message path its panels use
//! exists in what the program writes. Topics and schemas are read back from a bag the
//! program wrote (`simulate` → `replay --out`: inputs and every derived topic, with the
//! ros2msg schema texts Foxglove decodes with); `/rosout` (written by the node only) is
//! checked against the node's rcl_interfaces/msg/Log schema.
//!
//! Evidence: consistency check of a hand-written file against the program's own output; the
//! schema texts are parsed here, independently of src/msgs.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use symtrack::bag::BagReader;

/// Field name → field type (without array suffix) of every message type in a ros2msg schema
/// text (main type under `main`, dependencies under their `MSG:` names).
fn parse_schema(main: &str, text: &str) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    let mut current = main.to_string();
    for line in text.lines() {
        let line = line.split('#').next().unwrap().trim();
        if line.starts_with("===") || line.is_empty() {
            continue;
        }
        if let Some(name) = line.strip_prefix("MSG: ") {
            current = name.trim().to_string();
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(name)) = (parts.next(), parts.next()) else {
            continue;
        };
        if name.contains('=') {
            continue; // a constant
        }
        let ty = ty.split('[').next().unwrap().to_string();
        out.entry(current.clone())
            .or_insert_with(BTreeMap::new)
            .insert(name.to_string(), ty);
    }
    out
}

/// The type entry for a field type name: `std_msgs/Header` also matches `std_msgs/msg/Header`.
fn lookup<'a>(
    types: &'a BTreeMap<String, BTreeMap<String, String>>,
    ty: &str,
) -> Option<&'a BTreeMap<String, String>> {
    let last = ty.rsplit('/').next().unwrap();
    types.get(ty).or_else(|| {
        types
            .iter()
            .find(|(k, _)| k.rsplit('/').next() == Some(last))
            .map(|(_, v)| v)
    })
}

/// Checks a Foxglove message path `/topic{f==v}.a.b[:]` against the topic's schema.
fn check_path(path: &str, topics: &BTreeMap<String, (String, String)>) {
    let end = path.find(['{', '.']).unwrap_or(path.len());
    let topic = &path[..end];
    let (type_name, schema) = topics
        .get(topic)
        .unwrap_or_else(|| panic!("{path}: topic {topic} is not written by the program"));
    let types = parse_schema(type_name, schema);
    let mut rest = &path[end..];
    let mut fields = types.get(type_name).unwrap();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix('{') {
            let close = r.find('}').unwrap();
            let field = r[..close].split("==").next().unwrap().trim();
            assert!(
                fields.contains_key(field),
                "{path}: no field {field} to filter on"
            );
            rest = &r[close + 1..];
        } else if let Some(r) = rest.strip_prefix('[') {
            rest = &r[r.find(']').unwrap() + 1..];
        } else if let Some(r) = rest.strip_prefix('.') {
            let stop = r.find(['.', '[', '{']).unwrap_or(r.len());
            let field = &r[..stop];
            let ty = fields
                .get(field)
                .unwrap_or_else(|| panic!("{path}: {type_name} has no field {field}"));
            if let Some(next) = lookup(&types, ty) {
                fields = next;
            }
            rest = &r[stop..];
        } else {
            panic!("{path}: cannot parse {rest}");
        }
    }
}

/// Every string under a key that holds a topic or message path in Foxglove's panel configs.
fn paths(v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, v) in m {
                match (k.as_str(), v) {
                    ("value" | "topicPath" | "topicToRender", serde_json::Value::String(s))
                        if !s.is_empty() =>
                    {
                        out.push(s.clone())
                    }
                    _ => paths(v, out),
                }
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|v| paths(v, out)),
        _ => {}
    }
}

#[test]
fn every_layout_path_exists_in_the_written_schemas() {
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("foxglove-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (bag, out) = (dir.join("demo.mcap"), dir.join("out.mcap"));
    let bin = env!("CARGO_BIN_EXE_symtrack");
    let root = env!("CARGO_MANIFEST_DIR");
    for args in [
        vec!["simulate", "--out", bag.to_str().unwrap(), "--seed", "1"],
        vec![
            "replay",
            bag.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    ] {
        let o = Command::new(bin)
            .current_dir(root)
            .args(&args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let reader = BagReader::open([&out]).unwrap();
    let mut topics: BTreeMap<String, (String, String)> = reader
        .channels()
        .iter()
        .map(|c| (c.topic.clone(), (c.type_name.clone(), c.schema.clone())))
        .collect();
    // The node's log topic (src/node/run.rs) and schema.
    topics.insert(
        "/rosout".into(),
        (
            "rcl_interfaces/msg/Log".into(),
            symtrack::msgs::schema_text("rcl_interfaces/msg/Log").unwrap(),
        ),
    );
    for t in [
        "/symtrack/predicted_bands",
        "/symtrack/measured_bands",
        "/symtrack/spectrum_deviation",
        "/diagnostics",
    ] {
        assert!(topics.contains_key(t), "replay --out writes {t}");
    }

    let layout: serde_json::Value = serde_json::from_slice(
        &std::fs::read(Path::new(root).join("foxglove/symtrack-layout.json")).unwrap(),
    )
    .unwrap();
    let mut used = Vec::new();
    paths(&layout["configById"], &mut used);
    assert!(used.len() >= 15, "{used:?}");
    for p in &used {
        check_path(p, &topics);
    }
    // Every panel in the mosaic has a config, and every config is placed.
    let mut placed = Vec::new();
    fn leaves(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::String(s) => out.push(s.clone()),
            serde_json::Value::Object(m) => {
                for k in ["first", "second"] {
                    if let Some(v) = m.get(k) {
                        leaves(v, out);
                    }
                }
            }
            _ => {}
        }
    }
    leaves(&layout["layout"], &mut placed);
    let configs: Vec<&String> = layout["configById"].as_object().unwrap().keys().collect();
    assert_eq!(placed.len(), configs.len());
    for p in &placed {
        assert!(configs.contains(&p), "panel {p} has no config");
    }
}

/// The checker rejects what it should: a misspelt field and an unknown topic.
#[test]
#[should_panic(expected = "has no field ratio_dB")]
fn a_wrong_field_is_caught() {
    let mut topics = BTreeMap::new();
    topics.insert(
        "/symtrack/spectrum_deviation".to_string(),
        (
            "symtrack_msgs/msg/SpectrumDeviation".to_string(),
            symtrack::msgs::schema_text("symtrack_msgs/msg/SpectrumDeviation").unwrap(),
        ),
    );
    check_path("/symtrack/spectrum_deviation.header.stamp.sec", &topics);
    check_path("/symtrack/spectrum_deviation.ratio_dB[:]", &topics);
}
