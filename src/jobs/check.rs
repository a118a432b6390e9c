//! `symtrack check`: one wayside passage — synthesised for a fault preset or read from a CSV
//! record — compared band by band with the *healthy configured* model (parameter file and
//! overrides), and identified against it (docs/model.md, "Synthetic passages",
//! "Identification"). The Welch settings, band family and deviation rule are the parameter
//! set's `monitoring` section. Deviations are a result, not an error.

use super::JobError;
use crate::config::LoadedParams;
use crate::monitor::identify::{
    GridSpec, IdentifyConfig, MeasuredBins, PassageData, TrackGrid, TrackStateFit, fit,
};
use crate::predict::EngineInputs;
use crate::simulation::{
    self, CheckConfig, Comparison, DEFAULT_DURATION_S, DEFAULT_SAMPLE_RATE_HZ, Fault, FaultPreset,
    MainsHum, PassageInterval, PassageRecord, PassageSpec, SensorMount, SimulationError,
};
use crate::spectra::{Severity, SpectraError};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Schema tag of the check document.
pub const CHECK_SCHEMA: &str = "symtrack.check/1";

/// What to check.
#[derive(Clone, Debug)]
pub struct CheckRequest {
    pub record: RecordRequest,
    /// Sensor noise floor, (m/s²)²/Hz, added to the synthetic record and to the prediction
    /// (default: the parameter set's `node.pipeline.noise_floor_psd`).
    pub noise_floor_psd: Option<f64>,
}

/// Where the record comes from.
#[derive(Clone, Debug)]
pub enum RecordRequest {
    /// Synthesised from the model's PSD with a fault applied.
    Synthetic(SyntheticRequest),
    /// A measured record: CSV rows `time_s,accel_mps2` (header line optional).
    File {
        path: PathBuf,
        /// The passage interval `START:END` in s from the first sample, as the command line
        /// takes it (default: the whole record).
        passage_s: Option<String>,
    },
}

/// A synthetic passage; `None` fields take the preset's or [`PassageSpec`]'s defaults.
#[derive(Clone, Debug)]
pub struct SyntheticRequest {
    pub preset: FaultPreset,
    /// Same seed, same record.
    pub seed: u64,
    /// Passage interval (vehicle over the sensor), s [default 20].
    pub duration_s: Option<f64>,
    /// Hz [default 5120].
    pub sample_rate_hz: Option<f64>,
    pub mains_hum: Option<MainsHum>,
    /// K0 multiplier of pad-softening / pad-hardening [default 0.6 / 1.5].
    pub pad_factor: Option<f64>,
    /// Mount resonance of loose-sensor, Hz [default 500].
    pub mount_hz: Option<f64>,
    /// Mount damping ratio of loose-sensor [default 0.1].
    pub mount_damping: Option<f64>,
}

/// Where the record came from (the document's `source`).
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Source {
    Synthetic {
        preset: FaultPreset,
        fault: Fault,
        description: String,
        spec: PassageSpec,
    },
    Record {
        file: String,
        samples: usize,
        start_time_s: f64,
    },
}

/// The checked passage.
pub struct CheckOutcome {
    pub source: Source,
    /// Generator state of the healthy configured model the record is compared with.
    pub predicted_generator: bool,
    pub comparison: Comparison,
    /// The model-based identification of the same passage (configured model = calibrated
    /// site), or why it could not run.
    pub identification: Result<TrackStateFit, String>,
}

/// The document `symtrack check --json` prints (schema `symtrack.check/1`).
#[derive(Serialize)]
pub struct CheckReport<'a> {
    schema: &'static str,
    source: &'a Source,
    predicted_generator: bool,
    verdict: Severity,
    comparison: &'a Comparison,
    identification: Result<&'a TrackStateFit, &'a str>,
}

impl CheckOutcome {
    /// The JSON document of the check.
    pub fn report(&self) -> CheckReport<'_> {
        CheckReport {
            schema: CHECK_SCHEMA,
            source: &self.source,
            predicted_generator: self.predicted_generator,
            verdict: self.comparison.report.severity,
            comparison: &self.comparison,
            identification: self.identification.as_ref().map_err(String::as_str),
        }
    }
}

/// The fault preset called `name` (kebab case).
pub fn preset(name: &str) -> Result<FaultPreset, JobError> {
    FaultPreset::from_name(name).ok_or_else(|| {
        JobError::invalid(
            format!("--synthetic {name}"),
            format!("unknown preset; allowed: {}", FaultPreset::names()),
        )
    })
}

/// The command-line option of a library field, for messages.
fn flag_of(field: &str) -> &str {
    match field {
        "sample_rate_hz" => "--sample-rate-hz",
        "duration_s" => "--duration-s",
        "speed_mps" => "--speed-mps",
        "noise_floor_psd" => "--noise-floor",
        "hum_frequency_hz" => "--hum-hz",
        "hum_amplitude_mps2" => "--hum-amplitude",
        "pad_factor" => "--pad-factor",
        "mount_natural_hz" => "--mount-hz",
        "mount_damping_ratio" => "--mount-damping",
        "passage" => "--passage-s",
        other => other,
    }
}

/// Input problems named by their option; computation failures as they are.
fn simulation_error(e: SimulationError) -> JobError {
    match e {
        SimulationError::Invalid {
            field,
            value,
            allowed,
        } => JobError::invalid(format!("{} {value}", flag_of(field)), allowed),
        SimulationError::NotApplicable { preset, reason } => {
            JobError::invalid(format!("--synthetic {preset}"), reason)
        }
        SimulationError::Spectra(s) => spectra_error(s),
        e => JobError::Simulation(e),
    }
}

fn spectra_error(e: SpectraError) -> JobError {
    match e {
        // Problems of the record or of the monitoring settings: bad input.
        SpectraError::NotEnoughSamples { .. }
        | SpectraError::NonFiniteSample { .. }
        | SpectraError::AllZero { .. }
        | SpectraError::Clipped { .. }
        | SpectraError::InvalidSampleRate { .. }
        | SpectraError::InvalidConfig { .. } => JobError::invalid("record", e.to_string()),
        other => JobError::Spectra(other),
    }
}

/// Checks the requested passage against the healthy model of `loaded` (at its
/// `vehicle.speed_mps`).
pub fn run(loaded: &LoadedParams, req: &CheckRequest) -> Result<CheckOutcome, JobError> {
    if let Some(noise) = req.noise_floor_psd
        && !(noise.is_finite() && noise >= 0.0)
    {
        return Err(JobError::invalid(
            format!("--noise-floor {noise}"),
            "must be finite and ≥ 0 ((m/s²)²/Hz)",
        ));
    }
    let healthy = loaded.build(None);
    let spectra = &loaded.params.monitoring;
    // The comparison the monitor runs (model band, noise floor of node.pipeline), with the
    // requested noise floor when given.
    let mut comparison = loaded.comparison_config();
    if let Some(noise) = req.noise_floor_psd {
        comparison.noise_floor_psd = noise;
    }
    let noise = comparison.noise_floor_psd;
    let cmp_cfg = CheckConfig {
        pad_valid_max_hz: loaded.params.track.pad.valid_max_hz,
        comparison,
        ..Default::default()
    };

    let (source, samples, fs, passage) = match &req.record {
        RecordRequest::Synthetic(s) => {
            let spec = synthetic_spec(s, healthy.speed_mps, noise)?;
            let segment = spectra.welch.segment_len;
            if spec.duration_s * spec.sample_rate_hz < segment as f64 {
                return Err(JobError::invalid(
                    format!("--duration-s {}", spec.duration_s),
                    format!(
                        "the passage interval holds {:.0} samples at {} Hz, fewer than one Welch segment \
                         (monitoring.welch.segment_len = {segment}); need ≥ {:.3} s",
                        spec.duration_s * spec.sample_rate_hz,
                        spec.sample_rate_hz,
                        segment as f64 / spec.sample_rate_hz
                    ),
                ));
            }
            let fault = preset_fault(s, loaded)?;
            let rec = simulation::synthesize(&healthy, &fault, &spec).map_err(simulation_error)?;
            let source = Source::Synthetic {
                preset: s.preset,
                fault,
                description: fault.describe(),
                spec: spec.clone(),
            };
            (source, rec.samples, spec.sample_rate_hz, rec.passage)
        }
        RecordRequest::File { path, passage_s } => {
            let (t0, fs, samples) = read_record(path)?;
            let record_s = samples.len() as f64 / fs;
            let passage = match passage_s {
                Some(s) => parse_interval(s, record_s)?,
                None => PassageInterval {
                    start_s: 0.0,
                    end_s: record_s,
                },
            };
            let source = Source::Record {
                file: path.display().to_string(),
                samples: samples.len(),
                start_time_s: t0,
            };
            (source, samples, fs, passage)
        }
    };
    let record = PassageRecord {
        samples: &samples,
        sample_rate_hz: fs,
        passage,
        speed_mps: healthy.speed_mps,
    };
    let comparison = simulation::compare_passage(&healthy, spectra, &record, &cmp_cfg)
        .map_err(simulation_error)?;
    let identification = identify_passage(loaded, &healthy, &comparison);
    Ok(CheckOutcome {
        source,
        predicted_generator: healthy.track.generator.is_some(),
        comparison,
        identification,
    })
}

/// The model-based identification of the checked passage (docs/model.md,
/// "Identification"): a track-state grid around the configured model (which stands for the
/// calibrated site), the passage's Welch estimate, one sensor.
fn identify_passage(
    loaded: &LoadedParams,
    healthy: &EngineInputs,
    cmp: &Comparison,
) -> Result<TrackStateFit, String> {
    let welch = &loaded.params.monitoring.welch;
    let generator = loaded
        .build(Some(true))
        .track
        .generator
        .unwrap_or(simulation::PAPER_GENERATOR);
    let mut spec = GridSpec::new(cmp.sample_rate_hz, welch.segment_len, generator);
    spec.window = welch.window;
    spec.fmin_hz = spec.fmin_hz.max(loaded.comparison_config().model_fmin_hz);
    spec.fmax_hz = loaded
        .comparison_config()
        .model_fmax_hz
        .min(0.45 * cmp.sample_rate_hz);
    spec.sensor_offsets_m = vec![healthy.sensor_offset_m];
    spec.min_speed_mps = (0.8 * cmp.speed_mps).max(1.0);
    let grid = TrackGrid::prepare(healthy, &spec).map_err(|e| e.to_string())?;
    let spectra = grid.spectra_at(cmp.speed_mps).map_err(|e| e.to_string())?;
    let cfg = IdentifyConfig::default();
    let bins = MeasuredBins::select(
        &grid,
        &spectra,
        &cmp.welch,
        0,
        cmp.noise_floor_psd,
        cfg.min_snr,
    )
    .map_err(|e| e.to_string())?;
    fit(
        &grid,
        &[PassageData {
            spectra,
            sensors: vec![bins],
        }],
        &cfg,
    )
    .map_err(|e| e.to_string())
}

fn synthetic_spec(
    s: &SyntheticRequest,
    speed_mps: f64,
    noise: f64,
) -> Result<PassageSpec, JobError> {
    let mut spec = PassageSpec {
        seed: s.seed,
        noise_floor_psd: noise,
        ..PassageSpec::new(speed_mps)
    };
    spec.sample_rate_hz = s.sample_rate_hz.unwrap_or(DEFAULT_SAMPLE_RATE_HZ);
    spec.duration_s = s.duration_s.unwrap_or(DEFAULT_DURATION_S);
    spec.mains_hum = s.mains_hum;
    spec.validate().map_err(simulation_error)?;
    Ok(spec)
}

fn preset_fault(s: &SyntheticRequest, loaded: &LoadedParams) -> Result<Fault, JobError> {
    let configured_generator = loaded.build(Some(true)).track.generator;
    let mut fault = s.preset.fault(configured_generator);
    let only = |option, presets| JobError::NotApplicable { option, presets };
    match (&mut fault, s.pad_factor) {
        (Fault::PadStiffness { factor }, Some(v)) => *factor = v,
        (_, Some(_)) => return Err(only("--pad-factor", "pad-softening or pad-hardening")),
        _ => {}
    }
    match &mut fault {
        Fault::LooseSensor(SensorMount {
            natural_hz,
            damping_ratio,
        }) => {
            if let Some(v) = s.mount_hz {
                *natural_hz = v;
            }
            if let Some(v) = s.mount_damping {
                *damping_ratio = v;
            }
        }
        _ if s.mount_hz.is_some() => return Err(only("--mount-hz", "loose-sensor")),
        _ if s.mount_damping.is_some() => return Err(only("--mount-damping", "loose-sensor")),
        _ => {}
    }
    Ok(fault)
}

/// `START:END` (s from the first sample) within a record of `record_s` seconds.
fn parse_interval(s: &str, record_s: f64) -> Result<PassageInterval, JobError> {
    let bad = |why: String| JobError::invalid(format!("--passage-s {s}"), why);
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| bad("expected START:END in s".into()))?;
    let start: f64 = a
        .trim()
        .parse()
        .map_err(|_| bad("START is not a number".into()))?;
    let end: f64 = b
        .trim()
        .parse()
        .map_err(|_| bad("END is not a number".into()))?;
    if !(start.is_finite()
        && end.is_finite()
        && start >= 0.0
        && end > start
        && end <= record_s * (1.0 + 1e-9))
    {
        return Err(bad(format!(
            "need 0 ≤ START < END ≤ {record_s} s (the record's length)"
        )));
    }
    Ok(PassageInterval {
        start_s: start,
        end_s: end,
    })
}

/// Reads `time_s,accel_mps2` rows; returns (first time s, sample rate Hz, samples m/s²).
fn read_record(path: &Path) -> Result<(f64, f64, Vec<f64>), JobError> {
    let name = path.display();
    let subject = || format!("--record {name}");
    let text = std::fs::read_to_string(path)
        .map_err(|e| JobError::invalid(subject(), format!("cannot be read: {e}")))?;
    let rows =
        crate::config::csv::two_columns(&text, &subject(), "two finite numbers time_s,accel_mps2")
            .map_err(JobError::RecordFormat)?;
    let (t, x): (Vec<f64>, Vec<f64>) = rows.iter().map(|r| (r.values[0], r.values[1])).unzip();
    if t.len() < 2 {
        return Err(JobError::invalid(
            subject(),
            format!("needs at least 2 samples, found {}", t.len()),
        ));
    }
    let n = t.len();
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(JobError::invalid(subject(), "time_s must increase"));
    }
    // Uniform sampling: every step within 1 % of the mean step.
    if let Some(k) = t
        .windows(2)
        .position(|w| ((w[1] - w[0]) / dt - 1.0).abs() > 0.01)
    {
        return Err(JobError::invalid(
            subject(),
            format!(
                "non-uniform sampling at sample {}: step {} s vs mean {dt} s (1 % allowed); resample first",
                k + 1,
                t[k + 1] - t[k]
            ),
        ));
    }
    Ok((t[0], 1.0 / dt, x))
}
