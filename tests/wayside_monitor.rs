//! The monitor judges a fixed wayside sensor with the pass-by prediction, checked against the
//! independent time-domain simulator through the pipeline replay and the node use.
//!
//! Evidence: independent. The passages are simulated in the time domain (a car rolling over a
//! finite FE rail on discrete pads, Newmark integration, one random irregularity sample path
//! per seed, a sensor bolted at mid-span); the prediction is the frequency-domain
//! pseudo-excitation pass-by model of `predict::wayside` on the infinite periodic track.
//! They share the parameter types, the element matrices and the pad law only. The bag goes
//! through `BagReader` → `monitor::Pipeline` (decode, block buffering, the sensor's interval
//! from the TrainPassage, streaming Welch, `monitor::compare`, the deviation rule).
//!
//! Ensemble rule (a): per 1/3-octave band b, passage i has R_i = P_meas / E[P] and the
//! prediction's EDOF ν_b (the same for every passage at one speed). If the prediction is the
//! expectation and ν_b the right scatter, Σ_i ν_b R_i ~ χ²_{N ν_b} (passages independent: one
//! irregularity seed each, disjoint stretches of the sensor noise), so the ensemble mean R̄
//! lies in [χ²_{Nν; α/2}, χ²_{Nν; 1−α/2}] / (Nν) — two-sided 99 % family-wise (Bonferroni over
//! the tested bands) — widened by `MARGIN_DB` for the prediction's stated approximations
//! (docs/model.md, "Monitoring fixed sensors"): the contact forces of one frozen support phase
//! (mid-span) instead of the rolling wheels' average over all phases, the simulator's
//! trapezoidal frequency warping (≤ 0.5 % at 1 kHz) and its fitted pad (fit error printed by
//! `simulate`), and the linear contact of the prediction where the CI run uses the
//! linearised law too.
mod common_wayside;

use common_wayside::*;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::OnceLock;
use symtrack::config::SensorFrame;
use symtrack::monitor::PassageResult;
use symtrack::simulation::time_domain::ContactLaw;
use symtrack::spectra::{DeviationFlag, Severity, chi2_quantile};

/// Widening of the ensemble bounds for the prediction's approximations (dB, each side).
const MARGIN_DB: f64 = 1.0;
const FAMILY_CONFIDENCE: f64 = 0.99;

/// Per band over an ensemble: label, centre, passages, EDOF, mean R, bounds on mean R.
struct BandStat {
    label: String,
    center_hz: f64,
    n: usize,
    edof: f64,
    mean_ratio: f64,
    lower: f64,
    upper: f64,
    /// Passages outside the per-passage χ² bounds of the band (no margin).
    outside: usize,
}

/// Ensemble statistics of the tested bands of `results` (one sensor).
fn band_stats(results: &[PassageResult]) -> Vec<BandStat> {
    let mut acc: BTreeMap<i64, (String, f64, Vec<(f64, f64)>)> = BTreeMap::new();
    for r in results {
        let s = &r.sensors[0];
        let ch = &r.report.channels[0];
        for (i, b) in ch.bands.iter().enumerate() {
            if matches!(b.flag, DeviationFlag::Excluded | DeviationFlag::Unresolved) {
                continue;
            }
            let ratio = s.measured_psd[i] / s.predicted_psd[i].unwrap();
            acc.entry((b.band.center_hz * 1000.0).round() as i64)
                .or_insert_with(|| (b.band.label.clone(), b.band.center_hz, Vec::new()))
                .2
                .push((ratio, b.edof));
        }
    }
    let tested = acc.len().max(1) as f64;
    let alpha = (1.0 - FAMILY_CONFIDENCE) / tested;
    let m = 10f64.powf(MARGIN_DB / 10.0);
    acc.into_values()
        .map(|(label, center_hz, v)| {
            let nu_sum: f64 = v.iter().map(|(_, nu)| nu).sum();
            let mean_ratio = v.iter().map(|(r, nu)| r * nu).sum::<f64>() / nu_sum;
            let outside = v
                .iter()
                .filter(|(r, nu)| {
                    *r < chi2_quantile(*nu, 0.005).unwrap() / nu
                        || *r > chi2_quantile(*nu, 0.995).unwrap() / nu
                })
                .count();
            BandStat {
                label,
                center_hz,
                n: v.len(),
                edof: nu_sum / v.len() as f64,
                mean_ratio,
                lower: chi2_quantile(nu_sum, alpha / 2.0).unwrap() / nu_sum / m,
                upper: chi2_quantile(nu_sum, 1.0 - alpha / 2.0).unwrap() / nu_sum * m,
                outside,
            }
        })
        .collect()
}

fn db(x: f64) -> f64 {
    10.0 * x.log10()
}

fn print_stats(title: &str, stats: &[BandStat]) {
    eprintln!("{title}");
    eprintln!("   band  passages  EDOF   bias dB   bounds on the mean dB   outside 99 %");
    for s in stats {
        eprintln!(
            "{:>7} {:>9} {:>5.1} {:>+9.2}   [{:+.2}, {:+.2}]   {}",
            s.label,
            s.n,
            s.edof,
            db(s.mean_ratio),
            db(s.lower),
            db(s.upper),
            s.outside
        );
    }
}

fn assert_within(stats: &[BandStat]) {
    assert!(stats.len() >= 12, "only {} bands tested", stats.len());
    let bad: Vec<_> = stats
        .iter()
        .filter(|s| s.mean_ratio < s.lower || s.mean_ratio > s.upper)
        .map(|s| (s.center_hz, db(s.mean_ratio)))
        .collect();
    assert!(
        bad.is_empty(),
        "bands outside their ensemble bounds: {bad:?}"
    );
}

/// CI size: 6 seeds at 80 km/h, one car, linearised contact, written once for the tests of
/// this file.
const CI_SEEDS: u64 = 6;
const SPEED_MPS: f64 = 80.0 / 3.6;

fn ci_bag() -> &'static PathBuf {
    static BAG: OnceLock<PathBuf> = OnceLock::new();
    BAG.get_or_init(|| {
        let loaded = site(&[], SensorFrame::Wayside);
        let runs = passages(&loaded, 0..CI_SEEDS, SPEED_MPS, ContactLaw::Linearised);
        let path = work_dir("wayside-monitor").join("healthy.mcap");
        write_bag(&loaded, &runs, &path, 7);
        path
    })
}

/// (a) CI: the ensemble mean of the fixed sensor's band estimates, judged by the pipeline,
/// lies within the wayside prediction's χ² bounds band by band (rule in the file doc).
#[test]
fn fixed_sensor_ensemble_lies_within_the_wayside_bounds() {
    let loaded = site(&[], SensorFrame::Wayside);
    let results = replay(&loaded, ci_bag());
    assert_eq!(results.len(), CI_SEEDS as usize);
    let stats = band_stats(&results);
    print_stats(
        &format!(
            "{CI_SEEDS} passages at {SPEED_MPS:.2} m/s, linearised contact, wayside prediction"
        ),
        &stats,
    );
    assert_within(&stats);
}

/// (a′) CI, Doppler regression: 6 seeds at 160 km/h (one car, linearised contact) lie within
/// the bounds band by band from 100 Hz too. At this speed a wheel's pseudo response at the sensor turns
/// its phase at the Doppler rate k(f)·v/2π (10 Welch bins at 1 kHz); when the exact expected
/// estimate kept only ±6 bins around each pseudo-excitation frequency, the power shifted
/// further was lost and the measured 500 Hz–1 kHz bands lay +2.4 … +5.9 dB above the
/// prediction (16 seeds), far outside these bounds (about ±2.5 dB at 1 kHz with 6 seeds).
#[test]
fn fixed_sensor_ensemble_at_160_kmh_lies_within_the_wayside_bounds() {
    let loaded = site(&[], SensorFrame::Wayside);
    let v = 160.0 / 3.6;
    let runs = passages(&loaded, 300..306, v, ContactLaw::Linearised);
    let path = work_dir("wayside-monitor-160").join("healthy-160.mcap");
    write_bag(&loaded, &runs, &path, 9);
    let results = replay(&loaded, &path);
    assert_eq!(results.len(), 6);
    // Bands from 100 Hz: below ≈ 80 Hz at this speed the prediction's quasi-static load
    // motion is not accurate (docs/model.md, "Approximations and their size").
    let stats: Vec<BandStat> = band_stats(&results)
        .into_iter()
        .filter(|s| s.center_hz >= 99.0)
        .collect();
    print_stats(
        &format!("6 passages at {v:.2} m/s, linearised contact, wayside prediction, from 100 Hz"),
        &stats,
    );
    assert_eq!(stats.len(), 11, "bands 100 Hz – 1 kHz");
    let bad: Vec<_> = stats
        .iter()
        .filter(|s| s.mean_ratio < s.lower || s.mean_ratio > s.upper)
        .map(|s| (s.center_hz, db(s.mean_ratio)))
        .collect();
    assert!(
        bad.is_empty(),
        "bands outside their ensemble bounds: {bad:?}"
    );
}

/// (c) Regression: the same healthy time-domain bag, judged with the vehicle-frame rail PSD
/// and the stationary EDOF (what the monitor did for every sensor before), flags bands in
/// most passages; judged as a fixed wayside sensor (the default for a sensor under
/// `wayside.sensors`) every passage is OK.
#[test]
fn time_domain_bag_is_ok_with_the_wayside_prediction_where_the_vehicle_frame_flagged() {
    let wayside = replay(&site(&[], SensorFrame::Wayside), ci_bag());
    let vehicle = replay(&site(&[], SensorFrame::Vehicle), ci_bag());
    let flagged = |r: &[PassageResult]| r.iter().filter(|p| p.sensors[0].n_flagged > 0).count();
    eprintln!(
        "passages flagged: vehicle frame {}/{}, wayside {}/{}",
        flagged(&vehicle),
        vehicle.len(),
        flagged(&wayside),
        wayside.len()
    );
    for p in &vehicle {
        let s = &p.sensors[0];
        let low: Vec<String> = (0..s.flag.len())
            .filter(|&i| s.flag[i] == DeviationFlag::Low || s.flag[i] == DeviationFlag::High)
            .map(|i| format!("{} {:+.1} dB", s.band_label[i], s.ratio_db[i].unwrap()))
            .collect();
        eprintln!("vehicle frame {}: {}", p.passage_id, low.join(", "));
    }
    assert!(
        flagged(&vehicle) * 2 > vehicle.len(),
        "the vehicle-frame comparison no longer flags this bag: the regression test lost its point"
    );
    for p in &wayside {
        assert_eq!(
            p.verdict,
            Severity::Ok,
            "{}: {:?}",
            p.passage_id,
            p.report.top
        );
    }
}

/// Passages with any flagged band, and flagged bands by severity.
fn false_alarms(results: &[PassageResult]) -> (usize, usize, usize, usize) {
    let mut passages = 0;
    let (mut tested, mut warn, mut error) = (0, 0, 0);
    for r in results {
        let s = &r.sensors[0];
        passages += usize::from(s.n_flagged > 0);
        tested += s.n_tested;
        for sev in &s.severity {
            match sev {
                Severity::Warn => warn += 1,
                Severity::Error => error += 1,
                Severity::Ok => {}
            }
        }
    }
    (passages, tested, warn, error)
}

/// (a) and (b), long run (`cargo test --release --test wayside_monitor -- --ignored
/// --nocapture`): 100 seeds at 80 and 100 at 120 km/h, non-linear Hertz contact (the
/// simulator's default; the prediction is linear), in bags of 10 passages. Asserts the
/// ensemble rule per speed and reports the false alarms of the default rule (99 % per band,
/// 3 dB margin, persistence 3 of 5) per passage; figures in docs/model.md, "Monitoring fixed
/// sensors".
///
/// Measured (2026-12-25, load ≈ 3 on 2 cores, 9 min, with the Doppler spread of the exact
/// band statistics): 0 of 200 passages flagged by the default rule (3000 bands tested,
/// 0 WARN, 0 ERROR); ensemble bias −1.2 … +0.5 dB at 80 km/h and −0.7 … +0.5 dB at 120 km/h,
/// every band within its bounds (1 kHz at 120 km/h +0.3 dB against ±1.3 dB). Before that
/// spread (2026-12-15) the 1 kHz band at 120 km/h was +2.7 dB, outside [−1.5, +1.5] dB.
#[test]
#[ignore]
fn fixed_sensor_ensemble_and_false_alarms_long() {
    let loaded = site(&[], SensorFrame::Wayside);
    let dir = work_dir("wayside-monitor-long");
    let mut all = Vec::new();
    for (k, v) in [80.0 / 3.6, 120.0 / 3.6].into_iter().enumerate() {
        let mut results = Vec::new();
        for chunk in 0..10u64 {
            let first = 1000 * (k as u64 + 1) + 10 * chunk;
            let runs = passages(&loaded, first..first + 10, v, ContactLaw::Hertz);
            let bag = dir.join(format!("long-{k}-{chunk}.mcap"));
            write_bag(&loaded, &runs, &bag, first);
            results.extend(replay(&loaded, &bag));
            let _ = std::fs::remove_file(&bag);
        }
        let stats = band_stats(&results);
        print_stats(
            &format!("{} passages at {v:.2} m/s, Hertz contact", results.len()),
            &stats,
        );
        let (p, t, w, e) = false_alarms(&results);
        eprintln!(
            "{v:.2} m/s: passages flagged {p}/{} ({:.2} %); bands tested {t}, WARN {w}, ERROR {e}",
            results.len(),
            100.0 * p as f64 / results.len() as f64
        );
        all.push(stats);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
    }
    for stats in &all {
        assert_within(stats);
    }
}

/// Diagnostic for the long run's former 1 kHz excess at 120 km/h: 20 seeds at 120 km/h with
/// the linearised contact law (the prediction's), same rule; separates the contact
/// non-linearity from the speed. Measured 2026-12-25: bias −2.2 … +0.9 dB, every band within
/// (1 kHz +0.03 dB against [−1.8, +1.75] dB); before the Doppler spread of the exact band
/// statistics 1 kHz was +2.4 dB against [−2.1, +2.0] dB.
#[test]
#[ignore]
fn fixed_sensor_ensemble_120_kmh_linearised() {
    let loaded = site(&[], SensorFrame::Wayside);
    let dir = work_dir("wayside-monitor-120-lin");
    let mut results = Vec::new();
    for chunk in 0..2u64 {
        let first = 5000 + 10 * chunk;
        let runs = passages(
            &loaded,
            first..first + 10,
            120.0 / 3.6,
            ContactLaw::Linearised,
        );
        let bag = dir.join(format!("lin-{chunk}.mcap"));
        write_bag(&loaded, &runs, &bag, first);
        results.extend(replay(&loaded, &bag));
    }
    let _ = std::fs::remove_dir_all(&dir);
    let stats = band_stats(&results);
    print_stats(
        &format!(
            "{} passages at 33.33 m/s, linearised contact",
            results.len()
        ),
        &stats,
    );
    assert_within(&stats);
}

/// (d) Whole trains through the pipeline: 4 healthy passages of a 2-car train (simulated in
/// the time domain, 8 wheels on the finite rail; the TrainPassage carries its 8 axle loads)
/// are judged with the 2-car pass-by prediction the monitor takes from the message. The
/// sensor's estimate covers the whole train: wheel 1 `lead_m` = 4 m before the sensor to the
/// last wheel (19 m + 14.8 m behind wheel 1) 4 m past it, 41.8 m at 80 km/h = 24 077 samples at
/// 12.8 kHz (±2: the interval ends are rounded to whole samples); every passage is OK and the
/// ensemble lies within the bounds band by band (rule in the file doc).
#[test]
fn two_car_train_is_judged_over_the_whole_train() {
    let loaded = site(&[], SensorFrame::Wayside);
    let runs = train_passages(&loaded, 100..104, SPEED_MPS, ContactLaw::Linearised, 2);
    let path = work_dir("wayside-monitor-train").join("two-car.mcap");
    write_bag(&loaded, &runs, &path, 11);
    let results = replay(&loaded, &path);
    assert_eq!(results.len(), 4);
    let want = (4.0 + 19.0 + 14.8 + 4.0) / SPEED_MPS * FS_HZ;
    for p in &results {
        let s = &p.sensors[0];
        assert!(
            (s.samples as f64 - want).abs() <= 2.0,
            "{}: {} samples in the interval, want {want:.0}",
            p.passage_id,
            s.samples
        );
        assert_eq!(
            p.verdict,
            Severity::Ok,
            "{}: {:?}",
            p.passage_id,
            p.report.top
        );
    }
    let stats = band_stats(&results);
    print_stats("4 two-car passages at 80 km/h, wayside prediction", &stats);
    assert_within(&stats);
}

/// (e) A TrainPassage whose axle loads describe no train of the configured vehicle (7 axles:
/// not 4 per car; or 4 axles, one of them with no load) leaves the fixed sensor unjudged in
/// that passage and is counted `prediction_failed` once per sensor and passage — not judged
/// with some other train — and does not spoil the passages after it, which are judged as
/// before (plumbing: the CI bag with its first two passages' axle loads rewritten).
#[test]
fn a_train_the_parameter_file_cannot_describe_is_counted_not_judged() {
    use symtrack::bag::BagReader;
    use symtrack::monitor::{Monitor, Pipeline, topics};
    use symtrack::msgs::{RosMessage, TrainPassage};
    let loaded = site(&[], SensorFrame::Wayside);
    let monitor = Monitor::new(
        loaded.track_model(),
        loaded.params.monitoring.clone(),
        loaded.monitor_config(vec![SENSOR.to_string()]),
    )
    .unwrap();
    let node = &loaded.params.node;
    let mut p = Pipeline::new(monitor, node.pipeline.tick_s, &node.imu_sensors()).unwrap();
    let mut passages = 0;
    for m in BagReader::open([ci_bag()]).unwrap() {
        let m = m.unwrap();
        let data = if m.topic() == topics::PASSAGE {
            passages += 1;
            let mut msg = m.decode::<TrainPassage>().unwrap();
            match passages {
                1 => msg.axle_loads_n = vec![140e3; 7],
                2 => msg.axle_loads_n = vec![140e3, 0.0, 140e3, 140e3],
                _ => {}
            }
            msg.to_cdr()
        } else {
            m.data.clone()
        };
        p.message(m.topic(), m.type_name(), &data, m.log_time_ns);
    }
    p.finish(0);
    let m = p.monitor();
    assert_eq!(
        m.summary().bad.get("prediction_failed").copied(),
        Some(2),
        "{:?}",
        m.summary().bad
    );
    let results = m.results();
    assert_eq!(results.len() as u64, passages);
    for (k, r) in results.iter().enumerate() {
        let judged = r.sensors.iter().any(|s| s.sensor_id == SENSOR);
        assert_eq!(
            judged,
            k >= 2,
            "passage {} ({}): judged {judged}",
            k + 1,
            r.passage_id
        );
    }
}
