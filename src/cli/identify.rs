//! `symtrack identify BAGS… --params FILE`: per passage, the track state identified from the
//! measured narrow-band spectra (pad-stiffness scale with its interval, generator state) and
//! the likelihood-ratio test against the configured (calibrated) state. The bags go through
//! the monitor pipeline with its identification stage on
//! ([`symtrack::monitor::identify::stage`]), so the spectra and the identification are the
//! node's and `replay`'s. Also the shared pieces of `calibrate`: the passages of some bags,
//! and the site's track-state grid.

use super::{CliError, CliResult, ParamArgs};
use clap::Args;
use serde::Serialize;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use symtrack::bag::{BagReader, ReadOptions};
use symtrack::config::LoadedParams;
use symtrack::monitor::identify::{
    IdentificationSettings, IdentifyError, PassageData, TrackGrid, TrackStateFit, passage_data,
};
use symtrack::monitor::{MAX_SPEED_MPS, Monitor, PassageResult, Pipeline};
use symtrack::msgs::{AccelerationBlock, RosMessage, TrainPassage};
use symtrack::predict::EngineInputs;

/// Schema tag of `identify --json`.
pub const IDENTIFY_SCHEMA: &str = "symtrack.identify/1";

#[derive(Args, Debug)]
#[command(
    after_help = "The configured model (the parameter files, later ones overriding earlier) with the bags' TrackState \
messages (generator, pad temperature, irregularity class) is the calibrated site: a change is reported \
relative to it. The grid layout comes from the `identification:` section (its `enabled` is ignored). Identified: pad K0 (as a scale on the configured K0) and the \
generator (as configured or flipped); the passage's irregularity level and each sensor's gain are profiled \
out. Exit status 0 whatever the verdict, 2 for bad input."
)]
pub struct IdentifyArgs {
    /// Input bags (MCAP), as recorded by the node or `simulate demo`.
    #[arg(required = true, value_name = "BAG")]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub params: ParamArgs,
    /// Sensors to use (repeatable; default: node.sensors, else every sensor in the bags).
    #[arg(long = "sensor", value_name = "ID")]
    pub sensors: Vec<String>,
    /// Per-passage false-alarm probability of the test.
    #[arg(long, value_name = "P", default_value_t = 0.01)]
    pub false_alarm: f64,
    /// JSON (`symtrack.identify/1`) instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One identified passage.
#[derive(Serialize)]
struct PassageIdentification {
    passage_id: String,
    speed_mps: f64,
    sensors: Vec<String>,
    skipped_sensors: Vec<(String, String)>,
    fit: Option<TrackStateFit>,
    error: Option<String>,
}

fn ident_error(e: IdentifyError) -> CliError {
    CliError::Runtime(format!("identification: {e}"))
}

/// The grid's lowest speed for passages as slow as `slowest_mps`: 0.8 × it, within
/// 1–100 m/s (the margin keeps a passage measured a little slower inside the grid).
fn grid_min_speed(slowest_mps: f64) -> f64 {
    (0.8 * slowest_mps).clamp(1.0, 100.0)
}

/// The slowest plausible `TrainPassage` speed in `inputs` (m/s), `None` without any.
fn slowest_passage(inputs: &[PathBuf]) -> CliResult<Option<f64>> {
    let mut slowest: Option<f64> = None;
    let reader = BagReader::open_with(inputs, &ReadOptions::default())
        .map_err(super::runtime("opening the bags"))?;
    for m in reader {
        let Ok(m) = m else { break };
        if m.type_name() == TrainPassage::TYPE_NAME
            && let Ok(p) = m.decode::<TrainPassage>()
            && p.speed_mps.is_finite()
            && p.speed_mps > 0.0
            && p.speed_mps <= MAX_SPEED_MPS
        {
            slowest = Some(slowest.map_or(p.speed_mps, |s| s.min(p.speed_mps)));
        }
    }
    Ok(slowest)
}

/// The monitor's evaluated passages of `inputs` (the `replay` loop without outputs), with
/// the monitor's identification stage run on each when `identification` is given.
pub(super) fn monitor_passages(
    inputs: &[PathBuf],
    loaded: &LoadedParams,
    sensors: &[String],
    command: &str,
    identification: Option<IdentificationSettings>,
) -> CliResult<Vec<PassageResult>> {
    for p in inputs {
        if !p.exists() {
            return Err(CliError::Usage(format!(
                "{command}: {} does not exist",
                p.display()
            )));
        }
    }
    let open = || {
        BagReader::open_with(inputs, &ReadOptions::default())
            .map_err(super::runtime("opening the bags"))
    };
    let node = &loaded.params.node;
    let mut ids: Vec<String> = if !sensors.is_empty() {
        sensors.to_vec()
    } else if !node.sensors.is_empty() {
        node.sensors.clone()
    } else {
        let mut found = BTreeSet::new();
        for m in open()? {
            let Ok(m) = m else { break };
            if m.type_name() == AccelerationBlock::TYPE_NAME
                && let Ok(b) = m.decode::<AccelerationBlock>()
                && !b.sensor_id.is_empty()
            {
                found.insert(b.sensor_id);
            }
        }
        found.into_iter().collect()
    };
    for id in node.imu.keys() {
        if !ids.contains(id) {
            ids.push(id.clone());
        }
    }
    if ids.is_empty() {
        return Err(CliError::Runtime(format!(
            "{command}: no AccelerationBlock messages in the bags and no sensors configured"
        )));
    }
    let mut cfg = loaded.monitor_config(ids);
    cfg.identification = identification.unwrap_or_default();
    let usage = |e: symtrack::monitor::MonitorError| CliError::Usage(format!("{command}: {e}"));
    let monitor =
        Monitor::new(loaded.track_model(), loaded.params.monitoring.clone(), cfg).map_err(usage)?;
    let mut pipeline =
        Pipeline::new(monitor, node.pipeline.tick_s, &node.imu_sensors()).map_err(usage)?;
    for m in open()? {
        let m = m.map_err(super::runtime("reading the bags"))?;
        let _ = pipeline.message(m.topic(), m.type_name(), &m.data, m.log_time_ns);
    }
    let _ = pipeline.finish(0);
    Ok(pipeline.monitor().results().to_vec())
}

/// The site's track-state grid for `passages` (calibration): the configured model
/// (generator as configured), the layout of the `identification:` section (band from its
/// `fmin_hz` up to analysis.fmax_hz, K0 range and step) at the passages' sample rate and the
/// monitor's Welch settings, speeds down to 0.8 × the slowest passage — the grid the
/// monitor's identification stage prepares ([`IdentificationSettings::grid_spec`]).
pub(super) fn site_grid(loaded: &LoadedParams, passages: &[PassageResult]) -> CliResult<TrackGrid> {
    let Some(fs) = passages
        .iter()
        .flat_map(|p| p.sensors.iter())
        .map(|s| s.sample_rate_hz)
        .next()
    else {
        return Err(CliError::Runtime(
            "no evaluated passage with sensor data in the bags".into(),
        ));
    };
    let inputs = loaded.build(None);
    let generator = loaded.track_model().installed_generator;
    let slowest = passages
        .iter()
        .map(|p| p.speed_mps)
        .fold(f64::INFINITY, f64::min);
    let mut settings = loaded.params.identification.settings();
    settings.min_speed_mps = grid_min_speed(slowest);
    let spec = settings.grid_spec(
        fs,
        &loaded.params.monitoring.welch,
        inputs.sensor_offset_m,
        generator,
        &loaded.comparison_config(),
    );
    TrackGrid::prepare(&inputs, &spec).map_err(ident_error)
}

/// Each passage's data for `grid` (passages that cannot enter carry their reason).
pub(super) fn passages_data(
    loaded: &LoadedParams,
    grid: &TrackGrid,
    passages: &[PassageResult],
    min_snr: f64,
) -> Vec<(
    String,
    Result<(PassageData, Vec<(String, IdentifyError)>), IdentifyError>,
)> {
    let noise = loaded.comparison_config().noise_floor_psd;
    passages
        .iter()
        .map(|p| {
            (
                p.passage_id.clone(),
                passage_data(grid, p, &loaded.params.monitoring.welch, noise, min_snr),
            )
        })
        .collect()
}

pub fn run(a: IdentifyArgs) -> CliResult<()> {
    if !(a.false_alarm > 0.0 && a.false_alarm < 0.5) {
        return Err(CliError::Usage(format!(
            "--false-alarm {}: must be in (0, 0.5)",
            a.false_alarm
        )));
    }
    let loaded = super::load(&a.params, &[])?;
    for p in &a.inputs {
        if !p.exists() {
            return Err(CliError::Usage(format!(
                "identify: {} does not exist",
                p.display()
            )));
        }
    }
    // The monitor's identification stage, on whatever the `identification:` section says
    // about the grid, with the test at --false-alarm and the grid reaching the bags' slowest
    // passage.
    let mut settings = loaded.params.identification.settings();
    settings.enabled = true;
    settings.estimate.false_alarm_probability = a.false_alarm;
    if let Some(v) = slowest_passage(&a.inputs)? {
        settings.min_speed_mps = grid_min_speed(v);
    }
    let passages = monitor_passages(&a.inputs, &loaded, &a.sensors, "identify", Some(settings))?;
    if !passages.iter().any(|p| !p.sensors.is_empty()) {
        return Err(CliError::Runtime(
            "no evaluated passage with sensor data in the bags".into(),
        ));
    }
    let rows: Vec<PassageIdentification> = passages
        .iter()
        .map(|p| {
            let id = p.identification.clone();
            PassageIdentification {
                passage_id: p.passage_id.clone(),
                speed_mps: p.speed_mps,
                sensors: id.as_ref().map(|i| i.sensors.clone()).unwrap_or_default(),
                skipped_sensors: id
                    .as_ref()
                    .map(|i| i.skipped_sensors.clone())
                    .unwrap_or_default(),
                fit: id.as_ref().and_then(|i| i.fit.clone()),
                error: id.map_or(Some("not identified".into()), |i| i.error),
            }
        })
        .collect();
    let declared = loaded.build(None);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.json {
        let doc = serde_json::json!({
            "schema": IDENTIFY_SCHEMA,
            "configured_generator": declared.track.generator.is_some(),
            "configured_k0_n_per_m": declared.track.pad.k0_n_per_m,
            "false_alarm_probability": a.false_alarm,
            "passages": rows,
        });
        serde_json::to_writer(&mut out, &doc).map_err(super::runtime("JSON output"))?;
        writeln!(out).map_err(super::runtime("stdout"))?;
    } else {
        write!(out, "{}", table(&rows, &declared, a.false_alarm))
            .map_err(super::runtime("stdout"))?;
    }
    Ok(())
}

/// One line per fit, for `identify` and `check`.
pub(super) fn fit_line(f: &TrackStateFit) -> String {
    format!(
        "K0 × {:.3} [{}{:.3}, {:.3}{}] ({:.0} %), generator {}{}, Λ = {:.1} (threshold {:.2} at {:.1} %): {}",
        f.k0_scale,
        if f.interval_open.0 { "≤" } else { "" },
        f.k0_scale_interval.0,
        f.k0_scale_interval.1,
        if f.interval_open.1 { "+" } else { "" },
        f.confidence * 100.0,
        if f.generator_present {
            "present"
        } else {
            "absent"
        },
        if f.generator_changed {
            " (changed)"
        } else {
            ""
        },
        f.glrt.statistic,
        f.glrt.threshold,
        f.glrt.false_alarm_probability * 100.0,
        if f.glrt.changed {
            "CHANGED"
        } else {
            "as calibrated"
        },
    )
}

fn table(rows: &[PassageIdentification], declared: &EngineInputs, alpha: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "calibrated state: K0 = {:.4e} N/m, generator {}; test at {:.1} % false alarms per passage",
        declared.track.pad.k0_n_per_m,
        if declared.track.generator.is_some() {
            "present"
        } else {
            "absent"
        },
        alpha * 100.0
    );
    for r in rows {
        match (&r.fit, &r.error) {
            (Some(f), _) => {
                let _ = writeln!(
                    s,
                    "{} ({:.1} m/s, {} sensor(s), {} bins, deviance/bin {:.2}): {}",
                    r.passage_id,
                    r.speed_mps,
                    r.sensors.len(),
                    f.n_bins,
                    f.deviance_per_bin,
                    fit_line(f)
                );
            }
            (None, e) => {
                let _ = writeln!(
                    s,
                    "{} ({:.1} m/s): not identified: {}",
                    r.passage_id,
                    r.speed_mps,
                    e.as_deref().unwrap_or("?")
                );
            }
        }
        for (id, why) in &r.skipped_sensors {
            let _ = writeln!(s, "  sensor {id} left out: {why}");
        }
    }
    s
}
