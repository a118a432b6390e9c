//! `symtrack simulate` (see README): the demo bag of Gaussian passages, or with
//! `--time-domain` passages simulated by the time-domain vehicle–track simulator (bag +
//! optional CSV). Both honour `node.recording.compression`.

use super::{CliError, CliResult, ParamArgs};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use symtrack::bag::BagCompression;
use symtrack::config::SensorFrame;
use symtrack::simulation::demo::{DemoSpec, write_demo_bag_with};
use symtrack::simulation::time_domain::{
    ContactLaw, HertzSpec, PassWindow, RecordingSpec, SensorPoint, TimeDomainConfig,
    TimeDomainResult, TimeDomainWarning, Train, simulate, write_recording,
};

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum Contact {
    /// Non-linear Hertz law P = C_H δ^{3/2} with loss of contact.
    Hertz,
    /// The frequency-domain engine's linearised stiffness (no loss of contact).
    Linear,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Bag file to write (.mcap; replaced if it exists).
    #[arg(long, value_name = "OUT.mcap", default_value = "bags/demo.mcap")]
    out: PathBuf,
    /// Seed of the random records (same seed, same bag contents); with --time-domain the
    /// irregularity of passage i has seed SEED + i.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulate in the time domain: the configured vehicle (or --cars cars) rolling over a
    /// finite FE rail on discrete pads past fixed rail sensors, over a random realisation
    /// of the configured irregularity (docs/model.md, 'Time-domain simulator').
    #[arg(long)]
    time_domain: bool,
    /// Time domain: passages (one seed each, 2 s quiet between).
    #[arg(long, default_value_t = 1, value_name = "N")]
    passages: usize,
    /// Time domain: speed (m/s); default vehicle.speed_mps of the parameter file.
    #[arg(long, value_name = "M_PER_S")]
    speed_mps: Option<f64>,
    /// Time domain: cars in the train. Default: the parameter file's `consist:` (cars,
    /// spacing and its per-wheel loads; one car unless configured).
    #[arg(long, value_name = "N")]
    cars: Option<usize>,
    /// Time domain: distance between consecutive car centres (m). Default: the
    /// `consist.car_spacing_m` of the parameter file (19 m unless configured).
    #[arg(long, value_name = "M")]
    car_spacing_m: Option<f64>,
    /// Time domain: rail sensor ID=POSITION_M (repeatable; supports at multiples of the
    /// spacing). Default: the sensors under `wayside.sensors` where their chainage and span
    /// fraction place them (the lowest chainage at its span fraction of the first span), then
    /// the node's other sensor ids (or rail_z_1 when there are none) at the following
    /// mid-spans.
    #[arg(long = "sensor", value_name = "ID=POSITION_M")]
    sensors: Vec<String>,
    /// Time domain: output sample rate (Hz). Default: the `sample_rate_hz` of the
    /// `wayside.sensors` when they all agree, else 5120 Hz.
    #[arg(long, value_name = "HZ")]
    sample_rate_hz: Option<f64>,
    /// Time domain: highest frequency of interest (Hz); the step is ≤ 1/(20 f_max).
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    fmax_hz: f64,
    /// Time domain: wheel–rail contact law.
    #[arg(long, value_enum, default_value_t = Contact::Hertz)]
    contact: Contact,
    /// Time domain: the TrainPassage window extends this long before the first axle
    /// reaches the first sensor and after the last axle has passed the last one (s).
    /// Default: 0 when every simulated sensor is a fixed sensor under `wayside.sensors`
    /// (the monitor anchors their intervals at `passage_start` = the first axle over the
    /// first sensor), else 0.5 s (a vehicle-frame sensor is evaluated over the window and
    /// needs at least one Welch segment in it).
    #[arg(long, value_name = "S")]
    window_s: Option<f64>,
    /// Time domain: also write CSV files into this directory (passage_<i>_sensors.csv:
    /// time and acceleration per sensor; passage_<i>_wheels.csv: per wheel position,
    /// contact force, rail, wheel and irregularity displacements).
    #[arg(long, value_name = "DIR")]
    csv: Option<PathBuf>,
}

fn compression(name: &str) -> BagCompression {
    match name {
        "lz4" => BagCompression::Lz4,
        "none" => BagCompression::None,
        _ => BagCompression::Zstd,
    }
}

fn prepare_out(out: &Path) -> CliResult<()> {
    if let Some(d) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(super::runtime("creating the output directory"))?;
    }
    if out.exists() {
        std::fs::remove_file(out).map_err(super::runtime("replacing the output bag"))?;
    }
    Ok(())
}

pub fn run(a: SimulateArgs) -> CliResult<()> {
    if a.time_domain {
        return run_time_domain(a);
    }
    let loaded = super::load(&a.params, &[])?;
    let spec = DemoSpec::demo(&loaded.track_model(), a.seed);
    prepare_out(&a.out)?;
    let summary = write_demo_bag_with(
        &loaded.track_model(),
        &spec,
        &a.out,
        compression(&loaded.params.node.recording.compression),
    )
    .map_err(super::runtime("simulate"))?;
    let bytes = std::fs::metadata(&a.out).map(|m| m.len()).unwrap_or(0);
    println!(
        "wrote {}: {} messages, {} passages ({} with a fault), sensors {}, {:.0} Hz, {:.1} MB",
        a.out.display(),
        summary.message_count(),
        spec.passages.len(),
        spec.passages.iter().filter(|p| p.fault.is_some()).count(),
        spec.sensors.join(", "),
        spec.sample_rate_hz,
        bytes as f64 / 1e6
    );
    Ok(())
}

fn parse_sensor(s: &str) -> CliResult<SensorPoint> {
    let bad = || {
        CliError::Usage(format!(
            "--sensor {s:?}: expected ID=POSITION_M, e.g. rail_z_1=0.3"
        ))
    };
    let (id, x) = s.split_once('=').ok_or_else(bad)?;
    let position_m: f64 = x.trim().parse().map_err(|_| bad())?;
    if id.trim().is_empty() || !position_m.is_finite() {
        return Err(bad());
    }
    Ok(SensorPoint {
        id: id.trim().to_string(),
        position_m,
    })
}

fn run_time_domain(a: SimulateArgs) -> CliResult<()> {
    let loaded = super::load(&a.params, &[])?;
    let model = loaded.track_model();
    let inputs = &model.inputs;
    if a.passages == 0 || a.passages > 10_000 {
        return Err(CliError::Usage(format!(
            "--passages {}: 1 … 10000",
            a.passages
        )));
    }
    let consist = loaded.consist().map_err(CliError::Config)?;
    let cars = a.cars.unwrap_or(consist.cars);
    let car_spacing_m = a.car_spacing_m.unwrap_or(consist.car_spacing_m);
    if cars == 0 || cars > 64 {
        return Err(CliError::Usage(format!("--cars {cars}: 1 … 64")));
    }
    let extent = 2.0 * (inputs.vehicle.half_bogie_distance_m + inputs.vehicle.half_wheelbase_m);
    if cars > 1 && !(car_spacing_m > extent && car_spacing_m <= 1000.0) {
        return Err(CliError::Usage(format!(
            "--car-spacing-m {}: more than the car's wheel extent {extent:.2} m and ≤ 1000 m",
            car_spacing_m
        )));
    }
    let speed = a.speed_mps.unwrap_or(inputs.speed_mps);
    if !(speed > 0.0 && speed.is_finite()) {
        return Err(CliError::Usage(format!(
            "--speed-mps {speed}: a pass-by needs a positive speed"
        )));
    }
    if let Some(w) = a.window_s
        && !(0.0..=60.0).contains(&w)
    {
        return Err(CliError::Usage(format!("--window-s {w}: 0 … 60 s")));
    }
    let spacing_m = inputs.track.spacing_m;
    let sensors: Vec<SensorPoint> = if a.sensors.is_empty() {
        let (mut points, notes) = loaded.params.wayside.simulation_points(spacing_m);
        for n in notes {
            eprintln!("warning: {n}");
        }
        let mut others: Vec<String> = loaded
            .params
            .node
            .all_sensor_ids()
            .into_iter()
            .filter(|id| points.iter().all(|p| &p.id != id))
            .collect();
        if others.is_empty() && points.is_empty() {
            others.push("rail_z_1".into());
        }
        let next_span = points
            .iter()
            .map(|p| (p.position_m / spacing_m).floor() + 1.0)
            .fold(0.0, f64::max);
        points.extend(others.into_iter().enumerate().map(|(k, id)| SensorPoint {
            id,
            position_m: (next_span + k as f64 + 0.5) * spacing_m,
        }));
        points
    } else {
        a.sensors
            .iter()
            .map(|s| parse_sensor(s))
            .collect::<CliResult<_>>()?
    };
    let mut train = Train::uniform(
        inputs.vehicle,
        cars,
        car_spacing_m,
        Some(inputs.static_wheel_load_n),
    );
    // The configured per-wheel loads, when the train is the configured one.
    if let Some(q) = consist
        .wheel_loads_n
        .as_ref()
        .filter(|q| q.len() == 4 * cars)
    {
        for (car, loads) in train.cars.iter_mut().zip(q.chunks_exact(4)) {
            car.static_wheel_loads_n = Some([loads[0], loads[1], loads[2], loads[3]]);
        }
    }
    let mut cfg = TimeDomainConfig::new(
        speed,
        HertzSpec::Linearised {
            stiffness_n_per_m: inputs.hertz_n_per_m,
            at_load_n: inputs.static_wheel_load_n,
        },
    );
    cfg.sensors = sensors;
    cfg.sample_rate_hz = match a.sample_rate_hz {
        Some(r) => r,
        None => loaded
            .params
            .wayside
            .common_sample_rate_hz()
            .unwrap_or(5120.0),
    };
    cfg.max_freq_hz = a.fmax_hz;
    cfg.irregularity = Some(inputs.irregularity.clone());
    cfg.contact_law = match a.contact {
        Contact::Hertz => ContactLaw::Hertz,
        Contact::Linear => ContactLaw::Linearised,
    };
    // The leading wheel starts 8 m (plus the window) before the first sensor: the start
    // transient of the static-equilibrium start decays before the window opens; the run
    // ends when the last wheel is as far past the last sensor.
    let window_s = a.window_s.unwrap_or_else(|| {
        let fixed = |id: &str| {
            loaded.params.wayside.sensors.get(id).map(|c| c.frame) == Some(SensorFrame::Wayside)
        };
        if cfg.sensors.iter().all(|p| fixed(&p.id)) {
            0.0
        } else {
            0.5
        }
    });
    let lead_m = 8.0 + speed * window_s;
    let cfg = cfg.passing(&train, lead_m, lead_m);
    let mut runs: Vec<TimeDomainResult> = Vec::with_capacity(a.passages);
    let wall = std::time::Instant::now();
    for i in 0..a.passages {
        let c = TimeDomainConfig {
            seed: a.seed.wrapping_add(i as u64),
            ..cfg.clone()
        };
        let r = simulate(&inputs.track, &train, &c).map_err(super::runtime("simulate"))?;
        if i == 0 {
            print_setup(&r, &c, cars);
        }
        for w in &r.warnings {
            // The pad fit is the same for every passage: reported once.
            if i == 0 || !matches!(w, TimeDomainWarning::PadFitError { .. }) {
                eprintln!("warning: passage {}: {w}", i + 1);
            }
        }
        runs.push(r);
    }
    let wall_s = wall.elapsed().as_secs_f64();
    if let Some(dir) = &a.csv {
        std::fs::create_dir_all(dir).map_err(super::runtime("creating the CSV directory"))?;
        for (i, r) in runs.iter().enumerate() {
            let write = |name: String,
                         f: &dyn Fn(
                &mut std::io::BufWriter<std::fs::File>,
            ) -> std::io::Result<()>| {
                let path = dir.join(name);
                let file = std::fs::File::create(&path)
                    .map_err(|e| CliError::Runtime(format!("{}: {e}", path.display())))?;
                let mut w = std::io::BufWriter::new(file);
                f(&mut w).map_err(|e| CliError::Runtime(format!("{}: {e}", path.display())))
            };
            write(format!("passage_{:03}_sensors.csv", i + 1), &|w| {
                r.write_sensor_csv(w)
            })?;
            write(format!("passage_{:03}_wheels.csv", i + 1), &|w| {
                r.write_wheel_csv(w)
            })?;
        }
    }
    prepare_out(&a.out)?;
    let spec = RecordingSpec {
        noise_seed: a.seed,
        window: PassWindow {
            before_s: window_s,
            after_s: window_s,
        },
        ..RecordingSpec::new("time-domain", inputs.track.generator.is_some())
    };
    let summary = write_recording(
        &runs,
        &spec,
        &a.out,
        compression(&loaded.params.node.recording.compression),
    )
    .map_err(super::runtime("simulate"))?;
    let simulated: f64 = runs
        .iter()
        .map(|r| r.samples() as f64 / r.sample_rate_hz)
        .sum();
    let bytes = std::fs::metadata(&a.out).map(|m| m.len()).unwrap_or(0);
    println!(
        "wrote {}: {} messages, {} passage(s) at {speed:.2} m/s, sensors {}, {:.0} Hz, {:.1} MB; \
{simulated:.2} s simulated in {wall_s:.2} s",
        a.out.display(),
        summary.message_count(),
        runs.len(),
        cfg.sensors
            .iter()
            .map(|s| format!("{}@{} m", s.id, s.position_m))
            .collect::<Vec<_>>()
            .join(", "),
        cfg.sample_rate_hz,
        bytes as f64 / 1e6
    );
    if let Some(dir) = &a.csv {
        println!("wrote CSV files to {}", dir.display());
    }
    Ok(())
}

/// The run's discretisation and the fitted pad with its error against the configured pad.
fn print_setup(r: &TimeDomainResult, c: &TimeDomainConfig, cars: usize) {
    println!(
        "time domain: {cars} car(s), {} wheels, {:.2} m/s, {:.3} s per passage; rail {:.1} … {:.1} m \
({} DOFs, {} elements per span); Δt = {:.2} µs ({} steps per output sample); Hertz C_H = {:.4e} N/m^1.5",
        r.wheels.len(),
        c.speed_mps,
        c.duration_s,
        r.rail.range_m.0,
        r.rail.range_m.1,
        r.rail.dofs,
        r.rail.elements_per_span,
        r.dt_s * 1e6,
        r.substeps,
        r.hertz_coefficient
    );
    let s = &r.pad_fit.series;
    println!(
        "pad as a generalised Maxwell series: k∞ = {:.4e} N/m, c = {:.4e} N·s/m, {} arms (k N/m @ relaxation Hz):{}",
        s.static_stiffness_n_per_m(),
        s.viscous_n_s_per_m(),
        s.arms().len(),
        s.arms()
            .iter()
            .map(|a| format!(
                " {:.3e} @ {:.2}",
                a.stiffness_n_per_m,
                1.0 / (2.0 * std::f64::consts::PI * a.relaxation_time_s)
            ))
            .collect::<String>()
    );
    println!("  fit error against the configured pad:     f Hz   |k| error   phase error");
    let f = &r.pad_fit;
    let n = f.freq_hz.len();
    for i in (0..n).step_by((n / 8).max(1)) {
        println!(
            "                                       {:8.2}   {:+7.2} %   {:+6.2}°",
            f.freq_hz[i],
            100.0 * f.magnitude_error[i],
            f.phase_error_deg[i]
        );
    }
    println!(
        "  largest over {:.1} … {:.0} Hz: {:.2} % in magnitude, {:.2}° in phase",
        f.freq_hz.first().copied().unwrap_or(0.0),
        f.freq_hz.last().copied().unwrap_or(0.0),
        100.0 * f.max_magnitude_error(),
        f.max_phase_error_deg()
    );
}
