//! False alarms of the deviation rule measured through the node's own path: healthy
//! synthetic passages written to MCAP bags, read back with `BagReader` and fed to
//! `monitor::Pipeline` exactly as `symtrack replay` does (decode, block buffering, streaming
//! Welch over the passage interval, the shared comparison with the noise floor, the deviation
//! rule, persistence).
//!
//! Evidence: plumbing and statistics, not physics — the records are Gaussian with the model's
//! own predicted PSD (plus the white sensor floor the pipeline assumes), so a flag is a false
//! alarm by construction. 3 speeds × 200 passages of 8 s at 5 kHz (the demo bag's format),
//! one sensor, the parameter file's rule (99 % per band, 3 dB margin) and the same bags judged
//! with the margin set to 0 (a pure 99 % chi-square test per band, nominal rate 1 %).
//! The sensor is not under `wayside.sensors` in config/paper.yaml, so this is the
//! vehicle-frame path; the fixed-sensor path on time-domain passages is measured in
//! tests/wayside_monitor.rs (0 of 200 healthy passages flagged in its ignored long run).

use std::collections::BTreeMap;
use std::path::Path;
use symtrack::bag::BagReader;
use symtrack::config::{self, LoadedParams};
use symtrack::monitor::{Monitor, PassageResult, Pipeline};
use symtrack::simulation::demo::{DemoPassage, DemoSpec, write_demo_bag};
use symtrack::spectra::{DeviationFlag, Severity};

const PASSAGES_PER_BAG: usize = 25;
const BAGS_PER_SPEED: usize = 8; // 200 passages per speed
const SPEEDS_MPS: [f64; 3] = [12.0, 18.0, 22.2];

fn paper(overrides: &[&str]) -> LoadedParams {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &o,
    )
    .unwrap()
}

/// Replays `bag` through a pipeline built from `loaded` as replay builds it.
fn replay(loaded: &LoadedParams, bag: &Path) -> Vec<PassageResult> {
    let sensors = vec!["rail_z_1".to_string()];
    let monitor = Monitor::new(
        loaded.track_model(),
        loaded.params.monitoring.clone(),
        loaded.monitor_config(sensors),
    )
    .unwrap();
    let node = &loaded.params.node;
    let mut p = Pipeline::new(monitor, node.pipeline.tick_s, &node.imu_sensors()).unwrap();
    for m in BagReader::open([bag]).unwrap() {
        let m = m.unwrap();
        p.message(m.topic(), m.type_name(), &m.data, m.log_time_ns);
    }
    p.finish(0);
    p.monitor().results().to_vec()
}

#[derive(Default, Debug, Clone, Copy)]
struct Count {
    tested: usize,
    warn: usize,
    error: usize,
    high: usize,
    low: usize,
}

#[test]
fn healthy_passages_through_the_pipeline_raise_false_alarms_at_the_stated_rate() {
    let default = paper(&[]);
    let zero = paper(&["monitoring.deviation.model_margin_db=0"]);
    let model = default.track_model();
    let g = default.params.track.generator.enabled;
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("false-alarms-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // [rule][band] counts, and passages with any flag per rule.
    let mut counts: [BTreeMap<(i32, String), Count>; 2] = Default::default();
    let mut flagged_passages = [0usize; 2];
    let mut passages = 0usize;
    for (si, &speed) in SPEEDS_MPS.iter().enumerate() {
        for b in 0..BAGS_PER_SPEED {
            let mut spec = DemoSpec::demo(&model, 0);
            spec.sensors = vec!["rail_z_1".into()];
            // The sensor floor the pipeline adds to the prediction (node.pipeline default).
            spec.floor_psd = default.params.node.pipeline.noise_floor_psd;
            spec.seed = 1000 * si as u64 + b as u64;
            spec.passages = vec![
                DemoPassage {
                    speed_mps: speed,
                    generator: g,
                    fault: None,
                };
                PASSAGES_PER_BAG
            ];
            let bag = dir.join(format!("healthy-{si}-{b}.mcap"));
            write_demo_bag(&model, &spec, &bag).unwrap();
            for (rule, loaded) in [&default, &zero].into_iter().enumerate() {
                let results = replay(loaded, &bag);
                assert_eq!(results.len(), PASSAGES_PER_BAG);
                for r in &results {
                    assert_eq!(r.sensors.len(), 1, "{}: sensor missing", r.passage_id);
                    let s = &r.sensors[0];
                    if s.n_flagged > 0 {
                        flagged_passages[rule] += 1;
                    }
                    for i in 0..s.flag.len() {
                        if matches!(
                            s.flag[i],
                            DeviationFlag::Excluded | DeviationFlag::Unresolved
                        ) {
                            continue;
                        }
                        let c = counts[rule]
                            .entry((
                                (10.0 * s.band_centre_hz[i].log10()).round() as i32,
                                s.band_label[i].clone(),
                            ))
                            .or_default();
                        c.tested += 1;
                        match s.severity[i] {
                            Severity::Warn => c.warn += 1,
                            Severity::Error => c.error += 1,
                            Severity::Ok => {}
                        }
                        match s.flag[i] {
                            DeviationFlag::High => c.high += 1,
                            DeviationFlag::Low => c.low += 1,
                            _ => {}
                        }
                    }
                }
            }
            passages += PASSAGES_PER_BAG;
            let _ = std::fs::remove_file(&bag);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let mut pooled = [0.0; 2];
    for (rule, name) in ["default rule (3 dB margin)", "margin 0 dB"]
        .iter()
        .enumerate()
    {
        eprintln!("{name}: band  tested  warn  error  high  low  rate");
        for ((_, label), c) in &counts[rule] {
            eprintln!(
                "{label:>8} {:6} {:5} {:5} {:5} {:5}  {:.2} %",
                c.tested,
                c.warn,
                c.error,
                c.high,
                c.low,
                100.0 * (c.warn + c.error) as f64 / c.tested as f64
            );
        }
        let tested: usize = counts[rule].values().map(|c| c.tested).sum();
        let flagged: usize = counts[rule].values().map(|c| c.warn + c.error).sum();
        pooled[rule] = flagged as f64 / tested as f64;
        eprintln!(
            "{name}: per band {flagged}/{tested} = {:.3} %; per passage {}/{passages} = {:.2} %",
            100.0 * pooled[rule],
            flagged_passages[rule],
            100.0 * flagged_passages[rule] as f64 / passages as f64
        );
        assert!(
            counts[rule].len() >= 15,
            "{name}: {} bands",
            counts[rule].len()
        );
    }
    let alpha = 0.01;
    // Default rule: a false flag needs a 3 dB excursion beyond the 99 % bound — several
    // standard deviations of a band's log ratio even at the smallest band EDOF here
    // (≈ 60 at 16 Hz for 8 s): never ERROR, per-passage rate ≤ α (the nominal per-band level;
    // a passage tests ≈ 18 bands).
    for ((_, label), c) in &counts[0] {
        assert_eq!(c.error, 0, "healthy passage with an ERROR band {label}");
    }
    let per_passage = flagged_passages[0] as f64 / passages as f64;
    assert!(
        per_passage <= alpha,
        "default-rule per-passage rate {per_passage}"
    );
    // Margin 0: a 99 % two-sided chi-square test per band, nominal 1 %. The band EDOF is
    // exact for a spectrum flat within the band; the rail PSD's inter-wheel ripple and slopes
    // lower the effective EDOF by up to ≈ 20 % (measured in tests/synthetic_healthy.rs),
    // which widens a 99 % test to ≈ 98 %: pooled rate within [0.5 %, 2.5 %] (binomial sd of
    // the pool, n ≈ 11 000: 0.1 %), per band ≤ 2.5 % + 3 sd (n = 600: 0.6 %) = 4.3 %. The
    // lower limit fails if the bounds were too wide (an EDOF 2× too small gives ≈ 0.03 %),
    // the upper one if the records or the prediction were biased by ≳ 0.3 dB.
    assert!(
        (0.005..=0.025).contains(&pooled[1]),
        "margin-0 pooled rate {}",
        pooled[1]
    );
    for ((_, label), c) in &counts[1] {
        let rate = (c.warn + c.error) as f64 / c.tested as f64;
        assert!(rate <= 0.043, "band {label}: margin-0 rate {rate}");
    }
}
