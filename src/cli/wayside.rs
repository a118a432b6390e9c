//! `symtrack predict --wayside SENSOR`: the pass-by prediction of a fixed rail sensor
//! (table, JSON `symtrack.wayside/1`, CSV, plot with the evolutionary PSD map).

use super::plot::{Panel, Series, plot_panels};
use super::{CliError, CliResult, ParamArgs, load, runtime};
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;
use symtrack::predict::wayside::WaysidePrediction;

/// Output options of the wayside prediction.
pub(crate) struct Outputs<'a> {
    pub json: bool,
    pub csv: Option<&'a Path>,
    pub plot: Option<&'a Path>,
}

/// Runs the pass-by prediction of sensor `id` with the parameter file and `overrides`, for
/// the train of the `consist:` section (one car by default).
pub(crate) fn run(p: &ParamArgs, overrides: &[String], id: &str, out: Outputs) -> CliResult<()> {
    let pred = symtrack::jobs::wayside::predict(&load(p, overrides)?, id)?;
    for warning in &pred.warnings {
        eprintln!("warning: {warning}");
    }
    if let Some(dir) = out.csv {
        write_csv(dir, &pred)?;
    }
    if let Some(path) = out.plot {
        plot(path, &pred)?;
    }
    let stdout = std::io::stdout();
    let mut o = stdout.lock();
    if out.json {
        serde_json::to_writer(&mut o, &pred).map_err(runtime("JSON output"))?;
        writeln!(o).map_err(runtime("stdout"))?;
    } else {
        write!(o, "{}", table(&pred)).map_err(runtime("stdout"))?;
    }
    Ok(())
}

fn db(x: f64) -> f64 {
    10.0 * x.log10()
}

/// The band table: expected levels (dB re 1e-6 m/s²), parts, degrees of freedom, bounds.
fn table(p: &WaysidePrediction) -> String {
    let mut s = String::new();
    let i = &p.interval;
    let _ = writeln!(
        s,
        "wayside sensor {} (chainage {} m, {:.3} of the span), {:.2} m/s, f_s = {} Hz",
        p.sensor.id, p.sensor.chainage_m, p.sensor.span_fraction, p.speed_mps, p.sample_rate_hz
    );
    let c = &p.consist;
    let _ = writeln!(
        s,
        "train: {} car(s) at {} m centre spacing, {} wheels per rail{}",
        c.cars,
        c.car_spacing_m,
        p.wheel_lags_m.len(),
        if c.wheel_loads_n.is_some() {
            ", per-wheel static loads"
        } else {
            ""
        }
    );
    let _ = writeln!(
        s,
        "interval {:.3} … {:.3} s (wheel 1 {} m before, last wheel {} m past), {} samples, {} Welch segments of {}",
        i.start_s, i.end_s, i.lead_m, i.trail_m, i.samples, i.segments, p.welch.segment_len
    );
    let _ = writeln!(
        s,
        "influence line ±{:.1} m (decayed {:.1} dB); bounds at {} %",
        p.truncation_half_length_m,
        p.truncation_decay_db,
        p.confidence * 100.0
    );
    let _ = writeln!(
        s,
        "{:>7} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7} {:>8} {:>8}  note",
        "band", "total dB", "random", "determ.", "PSD", "EDOF", "stat.", "lower", "upper"
    );
    let r = 1e-12;
    for b in &p.bands {
        let note = match (b.covered, b.resolved) {
            (false, _) => "not covered by the grid",
            (_, false) => "unresolved (< 2 bins)",
            _ => "",
        };
        let _ = writeln!(
            s,
            "{:>7} {:>9.1} {:>9.1} {:>9.1} {:>9.2e} {:>7.1} {:>7.1} {:>+8.1} {:>+8.1}  {}",
            b.label,
            db(b.mean_square / r),
            db(b.random_mean_square / r),
            db(b.deterministic_mean_square / r),
            b.psd,
            b.edof,
            b.stationary_edof,
            db(b.lower_mean_square / b.mean_square),
            db(b.upper_mean_square / b.mean_square),
            note
        );
    }
    if !p.lines.is_empty() {
        let _ = writeln!(s, "sleeper-passing lines (n·v/l):");
        for l in p.lines.iter().take(6) {
            let _ = writeln!(
                s,
                "  n = {:>2}  {:>8.2} Hz  r_eq {:.2e} m  P {:.2e} N  sensor {:.2e} m/s² peak",
                l.harmonic,
                l.freq_hz,
                l.equivalent_irregularity_m,
                l.contact_force_n,
                l.sensor_peak_accel_mps2
            );
        }
    }
    s
}

fn write_csv(dir: &Path, p: &WaysidePrediction) -> CliResult<()> {
    std::fs::create_dir_all(dir).map_err(runtime("cannot create the CSV directory"))?;
    let mut bins = String::from("frequency_hz,random_psd,deterministic_psd,total_psd\n");
    let b = &p.bins;
    for k in 0..b.freq_hz.len() {
        let _ = writeln!(
            bins,
            "{},{:e},{:e},{:e}",
            b.freq_hz[k], b.random_psd[k], b.deterministic_psd[k], b.total_psd[k]
        );
    }
    let mut bands = String::from(
        "label,center_hz,lower_hz,upper_hz,mean_square,random_mean_square,deterministic_mean_square,noise_mean_square,edof,stationary_edof,lower_mean_square,upper_mean_square,resolved,covered\n",
    );
    for x in &p.bands {
        let _ = writeln!(
            bands,
            "{},{},{},{},{:e},{:e},{:e},{:e},{},{},{:e},{:e},{},{}",
            x.label,
            x.center_hz,
            x.lower_hz,
            x.upper_hz,
            x.mean_square,
            x.random_mean_square,
            x.deterministic_mean_square,
            x.noise_mean_square,
            x.edof,
            x.stationary_edof,
            x.lower_mean_square,
            x.upper_mean_square,
            x.resolved,
            x.covered
        );
    }
    let m = &p.evolutionary;
    let mut map = String::from("time_s,frequency_hz,psd\n");
    let step = m.freq_hz.len().div_ceil(400).max(1);
    for f in (0..m.freq_hz.len()).step_by(step) {
        for (t, v) in m.time_s.iter().zip(m.at_frequency(f)) {
            let _ = writeln!(map, "{t},{},{v:e}", m.freq_hz[f]);
        }
    }
    for (name, text) in [
        ("wayside_bins.csv", bins),
        ("wayside_bands.csv", bands),
        ("wayside_map.csv", map),
    ] {
        std::fs::write(dir.join(name), text).map_err(runtime("cannot write CSV"))?;
    }
    Ok(())
}

/// PSD panel (expected Welch bins, random and deterministic parts) and, beside the file, a
/// spectrogram-style map of the evolutionary PSD (`<stem>_map.<ext>`).
fn plot(path: &Path, p: &WaysidePrediction) -> CliResult<()> {
    let b = &p.bins;
    let keep = |v: &[f64]| -> (Vec<f64>, Vec<f64>) {
        b.freq_hz
            .iter()
            .zip(v)
            .filter(|(f, x)| **f > 0.0 && x.is_finite() && **x > 0.0)
            .map(|(f, x)| (*f, *x))
            .unzip()
    };
    let mut series = Vec::new();
    for (k, (label, v)) in [
        ("expected Welch, total", &b.total_psd),
        ("random part", &b.random_psd),
        ("deterministic part", &b.deterministic_psd),
    ]
    .into_iter()
    .enumerate()
    {
        let (f, x) = keep(v);
        series.push(Series {
            label: label.into(),
            freq_hz: f,
            values: x,
            dashed: k > 0,
            color: k,
        });
    }
    plot_panels(
        path,
        &[Panel {
            title: format!(
                "Wayside sensor {} — {:.2} m/s, expected pass-by Welch estimate",
                p.sensor.id, p.speed_mps
            ),
            y_label: "PSD ((m/s²)²/Hz)".into(),
            series,
            highlights: Vec::new(),
        }],
    )
    .map_err(CliError::Runtime)?;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("wayside");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("svg");
    let map_path = path.with_file_name(format!("{stem}_map.{ext}"));
    super::wayside_map::plot_map(&map_path, p).map_err(CliError::Runtime)
}
