//! The ROS-free monitoring pipeline (`symtrack::monitor`): verdicts on synthetic passages
//! recorded with our Recorder, determinism, bad input, staleness, track state.

use symtrack::bag::BagReader;
use symtrack::config::{self, LoadedParams};
use symtrack::monitor::{BadCause, Event, Monitor, Output, decode_event};
use symtrack::msgs::{
    AccelerationBlock, DiagnosticStatus, Header, RosMessage, Time, TrackState, TrainPassage,
};
use symtrack::simulation::demo::{BandFault, DemoPassage, DemoSpec, write_demo_bag};
use symtrack::spectra::{DeviationFlag, Severity};

const T0: i64 = 1_780_000_000_000_000_000;

fn paper() -> LoadedParams {
    config::load(
        concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml").as_ref(),
        &[],
    )
    .unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("monitor-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn monitor(loaded: &LoadedParams, sensors: &[&str]) -> Monitor {
    let cfg = loaded.monitor_config(sensors.iter().map(|s| s.to_string()).collect());
    Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), cfg).unwrap()
}

/// Feeds a bag through a monitor exactly like `symtrack replay` (without ticks).
fn replay(path: &std::path::Path, m: &mut Monitor) -> Vec<(u64, Output)> {
    let mut out = Vec::new();
    for msg in BagReader::open([path]).unwrap() {
        let msg = msg.unwrap();
        if let Some(ev) = decode_event(msg.type_name(), &msg.data).unwrap() {
            out.extend(
                m.handle(ev, msg.log_time_ns)
                    .into_iter()
                    .map(|o| (msg.log_time_ns, o)),
            );
        }
    }
    out.extend(m.finish().into_iter().map(|o| (u64::MAX, o)));
    out
}

fn small_spec(loaded: &LoadedParams) -> DemoSpec {
    let g = loaded.params.track.generator.enabled;
    let mut spec = DemoSpec::demo(&loaded.track_model(), 7);
    spec.passages = vec![
        DemoPassage {
            speed_mps: 18.0,
            generator: g,
            fault: None,
        },
        DemoPassage {
            speed_mps: 18.0,
            generator: g,
            fault: Some(BandFault::strong()),
        },
    ];
    spec
}

fn cdr(o: &Output) -> Vec<u8> {
    match o {
        Output::Predicted(m) | Output::Measured(m) => m.to_cdr(),
        Output::Deviation(m) => m.to_cdr(),
        Output::Diagnostics(m) => m.to_cdr(),
        Output::TrackStateEstimate(m) => m.to_cdr(),
    }
}

/// Healthy passage: every tested band within the bounds. Tolerance: the records are
/// Gaussian with exactly the predicted PSD, so only estimation noise (band EDOF ≥ ~60 →
/// 99 % chi-square bound ≤ ±2.5 dB) plus Hann leakage (< 0.5 dB on this smooth PSD) act
/// against the ±(3 dB margin + chi-square bound) acceptance band; a false flag would need a
/// deviation beyond the 99 % interval plus 3 dB, p ≪ 1e-6 per band.
/// Faulty passage: +13 dB in 200–500 Hz exceeds margin (3) + error step (6) + bound (< 1 dB
/// at EDOF > 500 there) by ≥ 3 dB, so the bands fully inside are HIGH with ERROR severity.
#[test]
fn recorded_passages_give_expected_verdicts() {
    let loaded = paper();
    let dir = tmp("verdicts");
    let bag = dir.join("two.mcap");
    let spec = small_spec(&loaded);
    write_demo_bag(&loaded.track_model(), &spec, &bag).unwrap();
    let mut m = monitor(&loaded, &["rail_z_1", "rail_z_2"]);
    let out = replay(&bag, &mut m);
    let r = m.results();
    assert_eq!(r.len(), 2);
    assert_eq!(r[0].passage_id, "demo-001");
    assert_eq!(r[0].verdict, Severity::Ok, "healthy: {:?}", r[0].report.top);
    assert_eq!(r[1].verdict, Severity::Error);
    for s in &r[0].sensors {
        assert!(s.n_tested >= 15, "{} tested {}", s.sensor_id, s.n_tested);
        assert_eq!(s.n_flagged, 0);
    }
    for s in &r[1].sensors {
        for i in 0..s.flag.len() {
            let inside = s.band_lower_hz[i] >= 200.0 && s.band_upper_hz[i] <= 500.0;
            let outside = s.band_upper_hz[i] < 200.0 || s.band_lower_hz[i] > 500.0;
            if inside {
                assert_eq!(
                    s.flag[i],
                    DeviationFlag::High,
                    "{} band {}",
                    s.sensor_id,
                    s.band_label[i]
                );
                assert_eq!(s.severity[i], Severity::Error);
            }
            if outside
                && s.flag[i] != DeviationFlag::Excluded
                && s.flag[i] != DeviationFlag::Unresolved
            {
                assert_eq!(
                    s.flag[i],
                    DeviationFlag::Consistent,
                    "{} band {}",
                    s.sensor_id,
                    s.band_label[i]
                );
            }
        }
    }
    // Predicted bands at passage start (one per sensor per passage), deviations at the end.
    let count = |f: fn(&Output) -> bool| out.iter().filter(|(_, o)| f(o)).count();
    assert_eq!(count(|o| matches!(o, Output::Predicted(_))), 4);
    assert_eq!(count(|o| matches!(o, Output::Measured(_))), 4);
    assert_eq!(count(|o| matches!(o, Output::Deviation(_))), 4);
    let dev: Vec<_> = out
        .iter()
        .filter_map(|(_, o)| {
            if let Output::Deviation(d) = o {
                Some(d)
            } else {
                None
            }
        })
        .collect();
    assert_eq!(dev[0].verdict, 0);
    assert_eq!(dev[3].verdict, 2);
    // Measured bands carry the measured PSD beside the prediction, band for band as in the
    // deviation; predicted bands leave `measured_psd` empty.
    let measured: Vec<_> = out
        .iter()
        .filter_map(|(_, o)| match o {
            Output::Measured(m) => Some(m),
            _ => None,
        })
        .collect();
    for (m, d) in measured.iter().zip(&dev) {
        assert_eq!(m.channel, d.sensor_id);
        assert_eq!(m.measured_psd, d.measured_psd);
        assert_eq!(m.band_centre_hz, d.band_centre_hz);
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
        };
        assert!(same(&m.predicted_psd, &d.predicted_psd));
        assert_eq!(m.header.stamp, d.header.stamp);
    }
    for (_, o) in &out {
        if let Output::Predicted(p) = o {
            assert!(p.measured_psd.is_empty());
        }
    }
    assert_eq!(dev[3].flag.len(), dev[3].band_centre_hz.len());

    // Determinism: a second monitor on the same bag gives bit-identical outputs.
    let mut m2 = monitor(&loaded, &["rail_z_1", "rail_z_2"]);
    let out2 = replay(&bag, &mut m2);
    assert_eq!(out.len(), out2.len());
    for ((t1, a), (t2, b)) in out.iter().zip(&out2) {
        assert_eq!(t1, t2);
        assert_eq!(cdr(a), cdr(b));
    }
    assert_eq!(
        serde_json::to_string(m.results()).unwrap(),
        serde_json::to_string(m2.results()).unwrap()
    );
}

fn block(sensor: &str, seq: u64, t_ns: i64, fs: f64, samples: Vec<f32>) -> AccelerationBlock {
    AccelerationBlock {
        header: Header {
            stamp: Time::from_nanos(t_ns),
            frame_id: String::new(),
        },
        sensor_id: sensor.into(),
        axis: AccelerationBlock::AXIS_Z,
        sample_rate_hz: fs,
        sequence: seq,
        full_scale_mps2: 0.0,
        samples_mps2: samples,
    }
}

fn passage(id: &str, speed: f64, start: i64, end: i64) -> TrainPassage {
    TrainPassage {
        passage_id: id.into(),
        speed_mps: speed,
        passage_start: Time::from_nanos(start),
        passage_end: Time::from_nanos(end),
        ..Default::default()
    }
}

fn bad_count(m: &Monitor, cause: BadCause) -> u64 {
    m.summary().bad.get(cause.name()).copied().unwrap_or(0)
}

/// Every bad-input class is counted once, nothing panics, and a following good passage is
/// still evaluated.
#[test]
fn bad_messages_are_counted_and_processing_continues() {
    let loaded = paper();
    let mut m = monitor(&loaded, &["s1"]);
    let fs = 5000.0;
    let t = T0;
    let mut bad = vec![1.0f32; 512];
    bad[7] = f32::NAN;
    let events = vec![
        Event::Block(block("s1", 0, t, fs, bad)),
        Event::Block(block("s1", 0, t, 0.0, vec![1.0; 512])),
        Event::Block(block("s1", 0, t, -5.0, vec![1.0; 512])),
        Event::Block(block("s1", 0, t, fs, vec![])),
        Event::Block(block("nobody", 0, t, fs, vec![1.0; 512])),
        Event::Passage(passage("p0", 0.0, t, t + 1)),
        Event::Passage(passage("p1", 200.0, t, t + 1)),
        Event::Passage(passage("p2", f64::NAN, t, t + 1)),
        Event::Passage(passage("p3", 20.0, t + 10, t)),
        Event::Track(TrackState {
            irregularity_class: "aar9".into(),
            ..Default::default()
        }),
    ];
    for e in events {
        let out = m.handle(e, t as u64);
        assert!(out.is_empty(), "rejected input must not produce outputs");
    }
    m.count_bad(BadCause::Undecodable, None);
    assert_eq!(bad_count(&m, BadCause::NonFiniteSamples), 1);
    assert_eq!(bad_count(&m, BadCause::BadSampleRate), 2);
    assert_eq!(bad_count(&m, BadCause::EmptyBlock), 1);
    assert_eq!(bad_count(&m, BadCause::UnknownSensor), 1);
    assert_eq!(bad_count(&m, BadCause::BadSpeed), 3);
    assert_eq!(bad_count(&m, BadCause::EndBeforeStart), 1);
    assert_eq!(bad_count(&m, BadCause::UnknownIrregularityClass), 1);
    assert_eq!(bad_count(&m, BadCause::Undecodable), 1);
    assert_eq!(m.summary().passages_evaluated, 0);

    // A good passage afterwards: 4 s of a deterministic pseudo-random record.
    let mut state = 1u64;
    let n_blocks = 40;
    let start = t + 1_000_000_000;
    for j in 0..n_blocks {
        let samples: Vec<f32> = (0..512)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) as f32
            })
            .collect();
        let stamp = start + (j as f64 * 512.0 / fs * 1e9) as i64;
        m.handle(
            Event::Block(block("s1", j, stamp, fs, samples)),
            (stamp + 102_400_000) as u64,
        );
    }
    let end = start + 4_000_000_000;
    let out = m.handle(
        Event::Passage(passage("good", 20.0, start, end)),
        end as u64,
    );
    assert!(matches!(out.as_slice(), [Output::Predicted(_)]));
    let out = m.finish();
    assert_eq!(m.summary().passages_evaluated, 1);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::Deviation(d) if d.passage_id == "good"))
    );
    // Diagnostics report the bad counts: the input status is WARN and lists every cause.
    let Some(Output::Diagnostics(d)) = out.last() else {
        panic!("no diagnostics")
    };
    let input = d.status.iter().find(|s| s.name.ends_with("input")).unwrap();
    assert_eq!(input.level, DiagnosticStatus::WARN);
    assert_eq!(input.values.len(), 8);
}

/// STALE after more than `stale_timeout_s` (5 s) without blocks; OK while receiving.
#[test]
fn silent_sensor_goes_stale() {
    let loaded = paper();
    let mut m = monitor(&loaded, &["a", "b"]);
    let t = T0 as u64;
    m.handle(Event::Block(block("a", 0, T0, 5000.0, vec![0.1; 512])), t);
    let diag = |out: Vec<Output>| match out.as_slice() {
        [Output::Diagnostics(d)] => d.status.iter().map(|s| s.level).collect::<Vec<u8>>(),
        o => panic!("{o:?}"),
    };
    assert_eq!(
        diag(m.handle(Event::Tick, t + 1_000_000_000)),
        [
            DiagnosticStatus::OK,
            DiagnosticStatus::STALE,
            DiagnosticStatus::OK
        ]
    );
    assert_eq!(
        diag(m.handle(Event::Tick, t + 5_000_000_000)),
        [
            DiagnosticStatus::OK,
            DiagnosticStatus::STALE,
            DiagnosticStatus::OK
        ]
    );
    assert_eq!(
        diag(m.handle(Event::Tick, t + 5_000_000_001)),
        [
            DiagnosticStatus::STALE,
            DiagnosticStatus::STALE,
            DiagnosticStatus::OK
        ]
    );
}

/// TrackState switches generator and AAR grade of the next prediction: after each state
/// message the predicted bands equal, bit for bit, those of a fresh monitor whose parameter
/// file is configured in that state (generator switched; AAR grade 1), and the rougher grade
/// raises every band.
#[test]
fn track_state_changes_the_prediction() {
    let loaded = paper();
    let mut m = monitor(&loaded, &["s1"]);
    let t = T0;
    let pred = |m: &mut Monitor, id: &str| match m
        .handle(
            Event::Passage(passage(id, 20.0, t, t + 1_000_000_000)),
            t as u64,
        )
        .as_slice()
    {
        [Output::Predicted(p)] => p.predicted_psd.clone(),
        o => panic!("{o:?}"),
    };
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let configured = |overrides: &[&str], id: &str| {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let l = config::load(
            concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml").as_ref(),
            &o,
        )
        .unwrap();
        pred(&mut monitor(&l, &["s1"]), id)
    };
    let base = pred(&mut m, "a");
    let g = loaded.params.track.generator.enabled;
    m.handle(
        Event::Track(TrackState {
            generator_installed: !g,
            irregularity_class: "".into(),
            ..Default::default()
        }),
        t as u64,
    );
    let switched = pred(&mut m, "b");
    let generator = format!("track.generator.enabled={}", !g);
    assert_eq!(bits(&switched), bits(&configured(&[&generator], "b")));
    m.handle(
        Event::Track(TrackState {
            generator_installed: g,
            irregularity_class: "AAR1".into(),
            ..Default::default()
        }),
        t as u64,
    );
    let rough = pred(&mut m, "c");
    assert_eq!(
        bits(&rough),
        bits(&configured(&["irregularity.grade=1"], "c"))
    );
    let finite: Vec<(f64, f64)> = base
        .iter()
        .zip(&rough)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    assert!(!finite.is_empty());
    // Grade 1 is the roughest AAR class: every band's prediction is higher than grade 5's.
    assert!(finite.iter().all(|(a, b)| b > a), "{finite:?}");
    assert_eq!(bad_count(&m, BadCause::UnknownIrregularityClass), 0);
}

/// Persistence reaches the published outputs: a moderate fault (+7 dB in 200–500 Hz: above
/// the 3 dB margin plus the chi-square bound, < 1 dB at these EDOFs, but less than the 6 dB
/// error step beyond it, so WARN on its own) in three consecutive passages is WARN, WARN, then
/// ERROR (3 of the last 5 flagged, the default rule) in `SpectrumDeviation.verdict` and in the
/// sensor's `/diagnostics` status; the healthy passage that follows is OK in both (judged on
/// its own, docs/model.md "Severity and persistence").
#[test]
fn persistent_deviation_escalates_in_deviation_and_diagnostics() {
    let loaded = paper();
    let dir = tmp("persistence");
    let bag = dir.join("four.mcap");
    let g = loaded.params.track.generator.enabled;
    let moderate = BandFault {
        lower_hz: 200.0,
        upper_hz: 500.0,
        gain: 10f64.powf(0.7),
    };
    let mut spec = DemoSpec::demo(&loaded.track_model(), 11);
    spec.sensors = vec!["rail_z_1".into()];
    spec.passages = [Some(moderate), Some(moderate), Some(moderate), None]
        .into_iter()
        .map(|fault| DemoPassage {
            speed_mps: 18.0,
            generator: g,
            fault,
        })
        .collect();
    write_demo_bag(&loaded.track_model(), &spec, &bag).unwrap();
    let mut m = monitor(&loaded, &["rail_z_1"]);
    let out = replay(&bag, &mut m);
    let verdicts: Vec<u8> = out
        .iter()
        .filter_map(|(_, o)| match o {
            Output::Deviation(d) => Some(d.verdict),
            _ => None,
        })
        .collect();
    assert_eq!(verdicts, [1, 1, 2, 0], "WARN, WARN, ERROR (persistent), OK");
    // The diagnostics emitted with each evaluation (right after its deviation message).
    let mut levels = Vec::new();
    let mut after_deviation = false;
    for (_, o) in &out {
        match o {
            Output::Deviation(_) => after_deviation = true,
            Output::Diagnostics(d) if after_deviation => {
                levels.push(d.status[0].level);
                after_deviation = false;
            }
            _ => {}
        }
    }
    assert_eq!(
        levels,
        [
            DiagnosticStatus::WARN,
            DiagnosticStatus::WARN,
            DiagnosticStatus::ERROR,
            DiagnosticStatus::OK
        ]
    );
    let r = m.results();
    assert!(r[2].report.persistent.iter().all(|p| p.flagged_in == 3));
    assert!(!r[2].report.persistent.is_empty() && r[3].report.persistent.is_empty());
}

/// `max_retained_results` bounds what the monitor keeps (the live node's memory) without
/// changing anything it outputs: with a limit of 1 only the last passage is kept, equal to
/// the last of an unbounded run, and the published outputs are identical.
#[test]
fn retained_results_are_bounded_without_changing_outputs() {
    let loaded = paper();
    let dir = tmp("retained");
    let bag = dir.join("two.mcap");
    write_demo_bag(&loaded.track_model(), &small_spec(&loaded), &bag).unwrap();
    let mut all = monitor(&loaded, &["rail_z_1", "rail_z_2"]);
    let out_all = replay(&bag, &mut all);
    let mut cfg = loaded.monitor_config(vec!["rail_z_1".into(), "rail_z_2".into()]);
    cfg.max_retained_results = Some(1);
    let mut one =
        Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), cfg).unwrap();
    let out_one = replay(&bag, &mut one);
    assert_eq!(all.results().len(), 2);
    assert_eq!(one.results().len(), 1);
    assert_eq!(
        serde_json::to_string(&one.results()[0]).unwrap(),
        serde_json::to_string(&all.results()[1]).unwrap()
    );
    assert_eq!(format!("{out_one:?}"), format!("{out_all:?}"));
    let _ = std::fs::remove_dir_all(&dir);
}
