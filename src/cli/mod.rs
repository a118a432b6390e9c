//! Command-line front end: thin layer over [`symtrack::config`], [`symtrack::predict`] and
//! [`symtrack::model::modes`]. Exit status: 0 success, 2 bad input (configuration or usage),
//! 1 any other failure.

mod bag;
mod calibrate;
mod check;
mod compare;
mod identify;
#[cfg(feature = "node")]
mod node;
pub mod plot;
mod replay;
mod report_html;
mod ros_args;
mod simulate;
mod tables;
mod wayside;
mod wayside_map;

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use symtrack::config::{self, ConfigError, LoadedParams};
use symtrack::jobs::{self, JobError};
use symtrack::predict::{Prediction, RESPONSES};

#[derive(Parser, Debug)]
#[command(
    name = "symtrack",
    version,
    about = "Random vibration of a vehicle on an infinite periodic (smart) track",
    long_about = "Predicts the random vertical vibration of a 10-DOF railway vehicle on an infinite rail on \
discrete supports (optionally carrying a rail-borne generator) by the symplectic method and the \
pseudo-excitation method. All values are SI; parameter files are ROS 2 parameter YAML \
(see config/paper.yaml). Exit status: 0 ok, 2 invalid input, 1 other failure."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Response PSDs, peaks and 1/3-octave band RMS for one speed or a speed sweep.
    Predict(PredictArgs),
    /// Natural frequencies of a finite rail: constant vs frequency-dependent pad stiffness.
    Modes(ModesArgs),
    /// Paper-reproduction table: headline numbers of the paper beside ours (generator off/on).
    Compare(CompareArgs),
    /// Print the validated parameter set.
    Config(ConfigArgs),
    /// Compare a wayside passage (measured or synthetic) with the prediction, band by band.
    Check(check::CheckArgs),
    /// Replay recorded MCAP bags through the monitoring pipeline.
    Replay(replay::ReplayArgs),
    /// Identify the track state (pad K0, generator) of each passage in bags and test it
    /// against the configured (calibrated) state.
    Identify(identify::IdentifyArgs),
    /// Fit the site's track state to healthy passages and write a parameter overlay.
    Calibrate(calibrate::CalibrateArgs),
    /// Bag maintenance (recover a bag cut short by a crash).
    Bag(bag::BagArgs),
    /// Write a demo bag of synthetic wayside passages.
    Simulate(simulate::SimulateArgs),
    /// Run the live ROS 2 monitoring node (parameters, topics and QoS from the parameter
    /// file's node: section; records everything to MCAP; SIGINT/SIGTERM stop it cleanly).
    /// Accepts a trailing `--ros-args` section as `ros2 run` / `ros2 launch` pass it.
    #[cfg(feature = "node")]
    Node(node::NodeArgs),
}

/// Parameter file and single-value overrides, shared by all subcommands.
#[derive(Args, Debug, Clone)]
pub struct ParamArgs {
    /// ROS 2 parameter file (YAML); repeatable: later files override earlier ones key by
    /// key (e.g. --params config/paper.yaml --params site.yaml, the overlay `calibrate` writes).
    #[arg(
        long,
        visible_alias = "params-file",
        value_name = "FILE",
        default_value = "config/paper.yaml",
        action = clap::ArgAction::Append
    )]
    pub params: Vec<PathBuf>,
    /// Override one value, KEY relative to ros__parameters (repeatable),
    /// e.g. --set vehicle.speed_mps=22.2 --set track.pad.k0_n_per_m=2e7.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ParamArgs {
    /// The first (base) parameter file.
    pub fn primary(&self) -> &Path {
        self.params
            .first()
            .map(PathBuf::as_path)
            .unwrap_or(Path::new("config/paper.yaml"))
    }
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum OnOff {
    On,
    Off,
}

/// `predict --plot-smoothing`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum PlotSmoothing {
    /// Fine curves only.
    None,
    /// 1/3-octave mean.
    Third,
    /// 1/12-octave mean.
    Twelfth,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum TrackMethodArg {
    /// Infinite periodic track (symplectic / doubling).
    Symplectic,
    /// Finite-element rail of analysis.fem_spans spans (cross-check).
    Fem,
}

#[derive(Args, Debug)]
struct PredictArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Rail-borne generator on or off (overrides track.generator.enabled).
    #[arg(long, value_enum)]
    generator: Option<OnOff>,
    /// Speed in m/s, or a sweep START:STOP:STEP (inclusive), e.g. 10:40:2.
    #[arg(long, value_name = "V|START:STOP:STEP", allow_hyphen_values = true)]
    speed_mps: Option<String>,
    /// Lowest frequency (Hz).
    #[arg(long, allow_hyphen_values = true)]
    fmin: Option<f64>,
    /// Highest frequency (Hz).
    #[arg(long, allow_hyphen_values = true)]
    fmax: Option<f64>,
    /// Number of frequencies.
    #[arg(long)]
    points: Option<usize>,
    /// Log-spaced frequencies (default: linear).
    #[arg(long)]
    log: bool,
    /// Track solver.
    #[arg(long, value_enum)]
    track_method: Option<TrackMethodArg>,
    /// Average the vehicle-frame PSDs over N wheel phases within the span (overrides
    /// analysis.position_average_phases; 1 = the single configured phase).
    #[arg(long, value_name = "N")]
    position_average: Option<usize>,
    /// Print the full result as JSON (schema symtrack.predict/1).
    #[arg(long)]
    json: bool,
    /// Write one CSV per response into DIR.
    #[arg(long, value_name = "DIR")]
    csv: Option<PathBuf>,
    /// Draw log-log PSDs of rail and wheelset into FILE (.svg or .png).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// With --plot: overlay a second run with the generator switched the other way.
    #[arg(long, requires = "plot")]
    compare: bool,
    /// With --plot: fractional-octave mean drawn over each fine curve (the fine one faded).
    #[arg(long, value_enum, default_value = "twelfth", requires = "plot")]
    plot_smoothing: PlotSmoothing,
    /// With --plot: linear frequency axis (like the paper's figures) instead of logarithmic.
    #[arg(long, requires = "plot")]
    plot_linear: bool,
    /// Speed sweep: directory for one JSON result per speed.
    #[arg(long, value_name = "DIR", default_value = "sweep")]
    out_dir: PathBuf,
    /// Pass-by prediction of the fixed rail sensor SENSOR (a key of wayside.sensors): the
    /// expected Welch estimate over its evaluated interval, bands with non-stationary bounds,
    /// and the evolutionary PSD map (JSON schema symtrack.wayside/1; --plot also writes
    /// <stem>_map.<ext>).
    #[arg(long, value_name = "SENSOR", conflicts_with = "compare")]
    wayside: Option<String>,
}

#[derive(Args, Debug)]
struct ModesArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Rail-borne generator on or off (overrides track.generator.enabled).
    #[arg(long, value_enum)]
    generator: Option<OnOff>,
    /// Print JSON (schema symtrack.modes/1).
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct CompareArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct ConfigArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Print the complete parameter set with defaults filled in and derived values.
    #[arg(long)]
    resolved: bool,
    /// JSON instead of YAML.
    #[arg(long)]
    json: bool,
}

/// A failure with its exit status.
#[derive(Debug)]
pub enum CliError {
    Config(ConfigError),
    Usage(String),
    Runtime(String),
}

impl From<ConfigError> for CliError {
    fn from(e: ConfigError) -> Self {
        CliError::Config(e)
    }
}

impl From<JobError> for CliError {
    /// Parameter errors keep their prefix; other bad input exits 2, failures 1.
    fn from(e: JobError) -> Self {
        match e {
            JobError::Config(c) => CliError::Config(c),
            e if e.is_input() => CliError::Usage(e.to_string()),
            e => CliError::Runtime(e.to_string()),
        }
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Config(e) => write!(f, "invalid parameter: {e}"),
            CliError::Usage(m) => write!(f, "{m}"),
            CliError::Runtime(m) => write!(f, "{m}"),
        }
    }
}

pub(crate) type CliResult<T> = Result<T, CliError>;

/// A node start-up failure: bad settings exit 2, the rest 1.
#[cfg(feature = "node")]
pub(crate) fn node_error(e: symtrack::node::NodeError) -> CliError {
    match e {
        symtrack::node::NodeError::Invalid { .. } | symtrack::node::NodeError::Monitor(_) => {
            CliError::Usage(e.to_string())
        }
        other => CliError::Runtime(other.to_string()),
    }
}

pub(crate) fn runtime<E: std::fmt::Display>(what: &str) -> impl FnOnce(E) -> CliError + '_ {
    move |e| CliError::Runtime(format!("{what}: {e}"))
}

/// Entry point used by `main`.
pub fn main() -> ExitCode {
    let cli = Cli::parse_from(ros_args::translate_ros_args(std::env::args().collect()));
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                CliError::Config(_) | CliError::Usage(_) => ExitCode::from(2),
                CliError::Runtime(_) => ExitCode::from(1),
            }
        }
    }
}

fn run(cli: Cli) -> CliResult<()> {
    match cli.command {
        Command::Predict(a) => cmd_predict(a),
        Command::Modes(a) => cmd_modes(a),
        Command::Compare(a) => compare::run(a.params.primary(), &a.params.set, a.json),
        Command::Config(a) => cmd_config(a),
        Command::Check(a) => check::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Bag(a) => bag::run(a),
        Command::Identify(a) => identify::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Simulate(a) => simulate::run(a),
        #[cfg(feature = "node")]
        Command::Node(a) => node::run(a),
    }
}

pub(crate) fn load(p: &ParamArgs, extra: &[String]) -> CliResult<LoadedParams> {
    let mut o = p.set.clone();
    o.extend_from_slice(extra);
    Ok(config::load_layered(&p.params, &o)?)
}

/// Parses "V" or "START:STOP:STEP" into speeds (m/s).
fn parse_speeds(s: &str) -> CliResult<Vec<String>> {
    let parts: Vec<&str> = s.split(':').collect();
    let bad = |why: &str| CliError::Usage(format!("--speed-mps {s}: {why}"));
    match parts.as_slice() {
        [v] => Ok(vec![v.to_string()]),
        [a, b, c] => {
            let (a, b, c): (f64, f64, f64) = (
                a.parse().map_err(|_| bad("START is not a number"))?,
                b.parse().map_err(|_| bad("STOP is not a number"))?,
                c.parse().map_err(|_| bad("STEP is not a number"))?,
            );
            if !(c > 0.0 && c.is_finite() && b >= a && a.is_finite() && b.is_finite()) {
                return Err(bad("need START ≤ STOP and STEP > 0"));
            }
            let n = ((b - a) / c + 1e-9).floor() as usize + 1;
            if n > 10_000 {
                return Err(bad("more than 10000 speeds"));
            }
            Ok((0..n).map(|i| format!("{}", a + i as f64 * c)).collect())
        }
        _ => Err(bad("expected V or START:STOP:STEP")),
    }
}

fn predict_overrides(a: &PredictArgs) -> Vec<String> {
    let mut o = Vec::new();
    if let Some(g) = a.generator {
        o.push(format!("track.generator.enabled={}", g == OnOff::On));
    }
    if let Some(v) = a.fmin {
        o.push(format!("analysis.fmin_hz={v}"));
    }
    if let Some(v) = a.fmax {
        o.push(format!("analysis.fmax_hz={v}"));
    }
    if let Some(v) = a.points {
        o.push(format!("analysis.points={v}"));
    }
    if a.log {
        o.push("analysis.spacing=log".into());
    }
    if let Some(n) = a.position_average {
        o.push(format!("analysis.position_average_phases={n}"));
    }
    if let Some(m) = a.track_method {
        o.push(format!(
            "analysis.track_method={}",
            if m == TrackMethodArg::Fem {
                "fem"
            } else {
                "symplectic"
            }
        ));
    }
    o
}

/// Loads, validates and runs one prediction with the given overrides.
fn run_prediction(p: &ParamArgs, overrides: &[String]) -> CliResult<Prediction> {
    load(p, overrides)?
        .predict()
        .map_err(runtime("prediction failed"))
}

fn cmd_predict(a: PredictArgs) -> CliResult<()> {
    let base = predict_overrides(&a);
    let speeds = match &a.speed_mps {
        Some(s) => parse_speeds(s)?,
        None => Vec::new(),
    };
    if speeds.len() > 1 {
        if a.wayside.is_some() {
            return Err(CliError::Usage(
                "--wayside takes one speed, not a sweep".into(),
            ));
        }
        return predict_sweep(&a, &base, &speeds);
    }
    let mut o = base.clone();
    if let Some(v) = speeds.first() {
        o.push(format!("vehicle.speed_mps={v}"));
    }
    if let Some(id) = &a.wayside {
        let out = wayside::Outputs {
            json: a.json,
            csv: a.csv.as_deref(),
            plot: a.plot.as_deref(),
        };
        return wayside::run(&a.params, &o, id, out);
    }
    let pred = run_prediction(&a.params, &o)?;
    for w in &pred.warnings {
        eprintln!("warning: {w}");
    }
    let second = if a.compare {
        let mut o2 = o.clone();
        o2.push(format!("track.generator.enabled={}", !pred.generator));
        Some(run_prediction(&a.params, &o2)?)
    } else {
        None
    };
    if let Some(dir) = &a.csv {
        write_csv(dir, &pred)?;
    }
    if let Some(path) = &a.plot {
        let opts = plot::PlotOptions {
            x_scale: if a.plot_linear {
                plot::XScale::Linear
            } else {
                plot::XScale::Log
            },
            octave_fraction: match a.plot_smoothing {
                PlotSmoothing::None => None,
                PlotSmoothing::Third => Some(3),
                PlotSmoothing::Twelfth => Some(12),
            },
        };
        plot_prediction(path, &pred, second.as_ref(), &opts)?;
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.json {
        serde_json::to_writer(&mut out, &pred).map_err(runtime("JSON output"))?;
        writeln!(out).map_err(runtime("stdout"))?;
    } else {
        write!(out, "{}", tables::prediction_table(&pred)).map_err(runtime("stdout"))?;
    }
    Ok(())
}

fn predict_sweep(a: &PredictArgs, base: &[String], speeds: &[String]) -> CliResult<()> {
    // Validate every speed before computing anything.
    for v in speeds {
        let mut o = base.to_vec();
        o.push(format!("vehicle.speed_mps={v}"));
        load(&a.params, &o)?;
    }
    std::fs::create_dir_all(&a.out_dir).map_err(runtime("cannot create the sweep directory"))?;
    let bar = indicatif::ProgressBar::new(speeds.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} speeds  {msg}  [{elapsed_precise}, eta {eta}]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut rows = Vec::new();
    let mut warnings = std::collections::BTreeSet::new();
    for v in speeds {
        bar.set_message(format!("{v} m/s"));
        let mut o = base.to_vec();
        o.push(format!("vehicle.speed_mps={v}"));
        let pred = run_prediction(&a.params, &o)?;
        warnings.extend(
            pred.warnings
                .iter()
                .map(|w| w.split("; the grid").next().unwrap_or(w).to_string()),
        );
        let stem = format!("speed_{:08.3}mps", pred.speed_mps);
        let path = a.out_dir.join(format!("{stem}.json"));
        let file =
            std::fs::File::create(&path).map_err(runtime("cannot write the sweep result"))?;
        serde_json::to_writer(std::io::BufWriter::new(file), &pred)
            .map_err(runtime("JSON output"))?;
        if let Some(dir) = &a.csv {
            write_csv(&dir.join(&stem), &pred)?;
        }
        rows.push((path, pred));
        bar.inc(1);
    }
    bar.finish_and_clear();
    for w in warnings {
        eprintln!("warning: {w}");
    }
    if a.json {
        let index: Vec<_> = rows
            .iter()
            .map(|(p, r)| serde_json::json!({"speed_mps": r.speed_mps, "file": p.display().to_string()}))
            .collect();
        println!(
            "{}",
            serde_json::json!({"schema": "symtrack.sweep/1", "results": index})
        );
    } else {
        print!("{}", tables::sweep_table(&rows));
    }
    Ok(())
}

fn write_csv(dir: &Path, pred: &Prediction) -> CliResult<()> {
    std::fs::create_dir_all(dir).map_err(runtime("cannot create the CSV directory"))?;
    for o in &RESPONSES {
        let psd = pred.psd_of(o.name).unwrap_or(&[]);
        let mut text = format!(
            "frequency_hz,psd_{}\n",
            o.unit.replace(['(', ')', '^', '/'], "").replace(' ', "")
        );
        for (f, p) in pred.frequency_hz.iter().zip(psd) {
            text.push_str(&format!("{f},{p:e}\n"));
        }
        std::fs::write(dir.join(format!("{}.csv", o.name)), text)
            .map_err(runtime("cannot write CSV"))?;
    }
    Ok(())
}

fn plot_prediction(
    path: &Path,
    pred: &Prediction,
    second: Option<&Prediction>,
    opts: &plot::PlotOptions,
) -> CliResult<()> {
    use plot::{Panel, Series};
    let tag = |p: &Prediction| {
        if p.generator {
            "with generator"
        } else {
            "without generator"
        }
    };
    let mut panels = Vec::new();
    for (title, names) in [
        (
            "Rail acceleration PSD",
            ["rail_contact1_accel", "rail_sensor_accel"],
        ),
        (
            "Wheelset acceleration PSD",
            ["wheelset1_accel", "wheelset4_accel"],
        ),
    ] {
        let mut series = Vec::new();
        for (k, p) in std::iter::once(pred).chain(second).enumerate() {
            for (c, name) in names.iter().enumerate() {
                // The sensor defaults to wheel 1's contact: skip a curve identical to another.
                if c == 1 && p.psd_of(names[1]) == p.psd_of(names[0]) {
                    continue;
                }
                series.push(Series {
                    label: format!("{name}, {}", tag(p)),
                    freq_hz: p.frequency_hz.clone(),
                    values: p.psd_of(name).unwrap_or(&[]).to_vec(),
                    dashed: k == 1,
                    color: c + 2 * k,
                });
            }
        }
        panels.push(Panel {
            title: format!("{title} — {:.2} m/s, {}", pred.speed_mps, pred.track_method),
            y_label: "PSD ((m/s²)²/Hz)".into(),
            series,
            highlights: Vec::new(),
        });
    }
    plot::plot_panels_with(path, &panels, opts).map_err(CliError::Runtime)
}

fn cmd_modes(a: ModesArgs) -> CliResult<()> {
    let mut o = Vec::new();
    if let Some(g) = a.generator {
        o.push(format!("track.generator.enabled={}", g == OnOff::On));
    }
    let modes = jobs::modes::compute(&load(&a.params, &o)?)?;
    if a.json {
        println!("{}", modes.document());
    } else {
        print!("{}", tables::modes_table(&modes.result, &modes.inputs));
    }
    Ok(())
}

fn cmd_config(a: ConfigArgs) -> CliResult<()> {
    let loaded = load(&a.params, &[])?;
    if !a.resolved {
        println!(
            "{}: valid (use --resolved to print it)",
            a.params.primary().display()
        );
        return Ok(());
    }
    let inputs = loaded.build(None);
    let t = &inputs.track;
    let derived = serde_json::json!({
        "per_rail_vehicle": {
            "car_body_mass_kg": inputs.vehicle.car_body_mass_kg,
            "car_body_pitch_inertia_kg_m2": inputs.vehicle.car_body_pitch_inertia_kg_m2,
            "bogie_mass_kg": inputs.vehicle.bogie_mass_kg,
            "bogie_pitch_inertia_kg_m2": inputs.vehicle.bogie_pitch_inertia_kg_m2,
            "wheel_mass_kg": inputs.vehicle.wheel_mass_kg,
        },
        "static_wheel_load_n": inputs.static_wheel_load_n,
        "hertz_stiffness_n_per_m": inputs.hertz_n_per_m,
        "rail_bending_stiffness_n_m2": t.bending_stiffness(),
        "rail_mass_per_length_kg_per_m": t.mass_per_length(),
        "uniform_mode_hz": t.uniform_mode_hz(t.pad.k0_n_per_m),
        "pinned_pinned_hz": t.pinned_pinned_hz(),
        "contact_phase_m": inputs.contact_phase_m,
        "wheel_time_lags_s": inputs.vehicle.time_lags_s(inputs.speed_mps),
        "irregularity_valid_band_hz": inputs.irregularity.valid_band_hz(inputs.speed_mps),
    });
    if a.json {
        let v = serde_json::json!({
            "schema": "symtrack.config/1",
            "parameters": loaded.params,
            "derived": derived,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(runtime("JSON output"))?
        );
    } else {
        let file = config::ParamFile {
            symtrack: config::NodeSection {
                ros__parameters: loaded.params.clone(),
            },
        };
        let yaml = serde_norway::to_string(&file).map_err(runtime("YAML output"))?;
        print!("# symtrack resolved parameters (SI units; re-loadable)\n{yaml}");
        let d = serde_norway::to_string(&derived).map_err(runtime("YAML output"))?;
        println!("# derived values (not read back):");
        for line in d.lines() {
            println!("#   {line}");
        }
    }
    Ok(())
}
