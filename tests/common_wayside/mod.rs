//! Shared by the wayside-monitor tests: healthy passages of one car simulated in the time
//! domain past a fixed mid-span rail sensor, written as the MCAP recording `simulate
//! --time-domain` writes, and replayed through `BagReader` → `monitor::Pipeline` exactly as
//! `symtrack replay` and the node do.
#![allow(dead_code)]

use std::path::Path;
use symtrack::bag::{BagCompression, BagReader};
use symtrack::config::{self, LoadedParams};
use symtrack::config::{SensorFrame, WaysideSensorConfig};
use symtrack::monitor::{Monitor, PassageResult, Pipeline};
use symtrack::simulation::time_domain::{
    ContactLaw, HertzSpec, RecordingSpec, SensorPoint, TimeDomainConfig, TimeDomainResult, Train,
    simulate, write_recording,
};

/// Sensor id, output rate (the site's 12.8 kHz) and highest simulated frequency (Hz): the
/// monitor's bands reach 1 kHz (upper edge 1122 Hz, model band 1200 Hz).
pub const SENSOR: &str = "rail_z_1";
pub const FS_HZ: f64 = 12_800.0;
pub const SIM_FMAX_HZ: f64 = 1250.0;
/// White sensor floor of the recording ((m/s²)²/Hz), also the pipeline's noise floor.
pub const FLOOR_PSD: f64 = 1e-8;

/// config/paper.yaml with `overrides`, the recording's noise floor, and `rail_z_1` as a fixed
/// mid-span sensor at 12.8 kHz in `frame`.
pub fn site(overrides: &[&str], frame: SensorFrame) -> LoadedParams {
    let mut o: Vec<String> = vec![format!("node.pipeline.noise_floor_psd={FLOOR_PSD}")];
    o.extend(overrides.iter().map(|s| s.to_string()));
    let mut loaded = config::load(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
        &o,
    )
    .unwrap();
    let spacing = loaded.params.track.support_spacing_m;
    loaded.params.wayside.sensors.insert(
        SENSOR.into(),
        WaysideSensorConfig {
            chainage_m: 0.5 * spacing,
            span_fraction: 0.5,
            sample_rate_hz: FS_HZ,
            lead_m: 4.0,
            trail_m: 4.0,
            frame,
        },
    );
    loaded.params.wayside.validate().unwrap();
    loaded
}

/// One healthy passage per seed of the configured vehicle (one car) at `speed_mps` past a
/// sensor at mid-span, on two threads.
pub fn passages(
    loaded: &LoadedParams,
    seeds: std::ops::Range<u64>,
    speed_mps: f64,
    law: ContactLaw,
) -> Vec<TimeDomainResult> {
    train_passages(loaded, seeds, speed_mps, law, 1)
}

/// As [`passages`] for a train of `cars` cars of the configured vehicle, 19 m apart.
pub fn train_passages(
    loaded: &LoadedParams,
    seeds: std::ops::Range<u64>,
    speed_mps: f64,
    law: ContactLaw,
    cars: usize,
) -> Vec<TimeDomainResult> {
    let inputs = loaded.track_model().inputs;
    let train = Train::uniform(inputs.vehicle, cars, 19.0, Some(inputs.static_wheel_load_n));
    let mut cfg = TimeDomainConfig::new(
        speed_mps,
        HertzSpec::Linearised {
            stiffness_n_per_m: inputs.hertz_n_per_m,
            at_load_n: inputs.static_wheel_load_n,
        },
    );
    cfg.sensors = vec![SensorPoint {
        id: SENSOR.into(),
        position_m: 0.5 * inputs.track.spacing_m,
    }];
    cfg.sample_rate_hz = FS_HZ;
    cfg.max_freq_hz = SIM_FMAX_HZ;
    cfg.irregularity = Some(inputs.irregularity.clone());
    cfg.contact_law = law;
    // As `simulate --time-domain`: the leading wheel starts 8 m before the sensor.
    let cfg = cfg.passing(&train, 8.0, 8.0);
    let seeds: Vec<u64> = seeds.collect();
    let track = &inputs.track;
    std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(seeds.len().div_ceil(2).max(1))
            .map(|chunk| {
                let (cfg, train) = (&cfg, &train);
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|&seed| {
                            let c = TimeDomainConfig {
                                seed,
                                ..cfg.clone()
                            };
                            simulate(track, train, &c).unwrap()
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    })
}

/// The recording of `runs` (TrainPassage window = the axles' own, as the message defines it;
/// white floor [`FLOOR_PSD`]).
pub fn write_bag(loaded: &LoadedParams, runs: &[TimeDomainResult], path: &Path, seed: u64) {
    let spec = RecordingSpec {
        noise_seed: seed,
        floor_psd: FLOOR_PSD,
        ..RecordingSpec::new(
            "time-domain",
            loaded.track_model().inputs.track.generator.is_some(),
        )
    };
    write_recording(runs, &spec, path, BagCompression::Zstd).unwrap();
}

/// Replays `bag` through a pipeline built from `loaded` as `symtrack replay` builds it.
pub fn replay(loaded: &LoadedParams, bag: &Path) -> Vec<PassageResult> {
    let monitor = Monitor::new(
        loaded.track_model(),
        loaded.params.monitoring.clone(),
        loaded.monitor_config(vec![SENSOR.to_string()]),
    )
    .unwrap();
    let node = &loaded.params.node;
    let mut p = Pipeline::new(monitor, node.pipeline.tick_s, &node.imu_sensors()).unwrap();
    for m in BagReader::open([bag]).unwrap() {
        let m = m.unwrap();
        p.message(m.topic(), m.type_name(), &m.data, m.log_time_ns);
    }
    p.finish(0);
    let bad = p.monitor().summary().bad;
    assert!(bad.is_empty(), "bad inputs counted: {bad:?}");
    p.monitor().results().to_vec()
}

/// A fresh directory for this test's bags.
pub fn work_dir(name: &str) -> std::path::PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
