//! `symtrack check`: compare a measured (or synthetic) wayside passage with the prediction.
//!
//! The prediction is always the *healthy configured* model (parameter file + `--set`); the
//! record is either synthesised for a fault preset ([`symtrack::simulation`]) or read from a CSV
//! file. The Welch settings, band family and deviation rule are the parameter file's
//! `monitoring` section (change them with `--set monitoring.…`). Deviations are a result,
//! not an error: the exit status is 0 whatever the verdict, 2 for bad input.

use super::plot::{Highlight, Panel, Series, plot_panels};
use super::{CliError, CliResult, ParamArgs};
use clap::Args;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use symtrack::jobs::check::{self, CheckRequest, RecordRequest, Source, SyntheticRequest};
use symtrack::monitor::identify::TrackStateFit;
use symtrack::simulation::{Comparison, FaultPreset, MainsHum};
use symtrack::spectra::{DeviationFlag, ExclusionReason, Severity};

#[derive(Args, Debug)]
#[command(
    after_help = "Presets: healthy, pad-softening (K0 × 0.6), pad-hardening (K0 × 1.5), generator-missing \
(track configured with a generator, record without), generator-added (the reverse), rough-track (AAR grade − 2), \
loose-sensor (mount resonance 500 Hz, ζ = 0.1). The synthetic record is drawn from the model's predicted PSD \
(random-phase FFT synthesis), not simulated in time. Welch/band/rule settings: the parameter file's monitoring \
section, e.g. --set monitoring.deviation.model_margin_db=1. Exit status 0 whatever the verdict, 2 for bad input."
)]
pub struct CheckArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    /// Synthesise a passage with this fault preset (see below) and check it.
    #[arg(long, value_name = "PRESET", conflicts_with = "record")]
    synthetic: Option<String>,
    /// Check a measured record instead: CSV with columns time_s,accel_mps2 (header line optional).
    #[arg(long, value_name = "FILE.csv")]
    record: Option<PathBuf>,
    /// With --record: the passage interval START:END in s from the first sample (default: the whole record).
    #[arg(long, value_name = "START:END", requires = "record")]
    passage_s: Option<String>,
    /// Vehicle speed (m/s); sets vehicle.speed_mps (default: the parameter file's).
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    speed_mps: Option<String>,
    /// Seed of the synthetic record (same seed, same record).
    #[arg(
        long,
        value_name = "N",
        default_value = "1",
        allow_hyphen_values = true,
        conflicts_with = "record"
    )]
    seed: String,
    /// Passage interval (vehicle over the sensor) of the synthetic record, s [default: 20].
    #[arg(
        long,
        value_name = "T",
        allow_hyphen_values = true,
        conflicts_with = "record"
    )]
    duration_s: Option<String>,
    /// Sample rate of the synthetic record, Hz [default: 5120].
    #[arg(
        long,
        value_name = "FS",
        allow_hyphen_values = true,
        conflicts_with = "record"
    )]
    sample_rate_hz: Option<String>,
    /// Sensor noise floor, (m/s²)²/Hz: added to the synthetic record and to the prediction [default: node.pipeline.noise_floor_psd, 1e-6].
    #[arg(long, value_name = "PSD", allow_hyphen_values = true)]
    noise_floor: Option<String>,
    /// Mains hum frequency of the synthetic record, Hz (with --hum-amplitude).
    #[arg(
        long,
        value_name = "HZ",
        allow_hyphen_values = true,
        requires = "hum_amplitude",
        conflicts_with = "record"
    )]
    hum_hz: Option<String>,
    /// Mains hum amplitude, m/s² peak.
    #[arg(
        long,
        value_name = "A",
        allow_hyphen_values = true,
        requires = "hum_hz",
        conflicts_with = "record"
    )]
    hum_amplitude: Option<String>,
    /// K0 multiplier of pad-softening / pad-hardening [default: 0.6 / 1.5].
    #[arg(
        long,
        value_name = "X",
        allow_hyphen_values = true,
        conflicts_with = "record"
    )]
    pad_factor: Option<String>,
    /// Mount resonance of loose-sensor, Hz [default: 500].
    #[arg(
        long,
        value_name = "HZ",
        allow_hyphen_values = true,
        conflicts_with = "record"
    )]
    mount_hz: Option<String>,
    /// Mount damping ratio of loose-sensor [default: 0.1].
    #[arg(
        long,
        value_name = "ZETA",
        allow_hyphen_values = true,
        conflicts_with = "record"
    )]
    mount_damping: Option<String>,
    /// Draw measured vs predicted band PSD and Welch vs predicted PSD, flagged bands shaded (.svg or .png).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// Print the full report as JSON (schema symtrack.check/1) instead of the table.
    #[arg(long)]
    json: bool,
}

fn usage(m: impl Into<String>) -> CliError {
    CliError::Usage(m.into())
}

/// A number given on the command line; the library validates the range.
fn number(flag: &str, v: &str) -> CliResult<f64> {
    v.trim()
        .parse::<f64>()
        .map_err(|_| usage(format!("{flag} {v}: not a number")))
}

/// An optional number option.
fn maybe_number(flag: &str, v: &Option<String>) -> CliResult<Option<f64>> {
    v.as_deref().map(|v| number(flag, v)).transpose()
}

pub fn run(a: CheckArgs) -> CliResult<()> {
    if a.synthetic.is_none() && a.record.is_none() {
        return Err(usage(format!(
            "check: give --synthetic PRESET (one of {}) or --record FILE.csv",
            FaultPreset::names()
        )));
    }
    if let Some(p) = &a.plot {
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        if ext != "svg" && ext != "png" {
            return Err(usage(format!(
                "--plot {}: the file must end in .svg or .png",
                p.display()
            )));
        }
    }
    let preset = a.synthetic.as_deref().map(check::preset).transpose()?;
    let noise_floor_psd = maybe_number("--noise-floor", &a.noise_floor)?;
    let mut overrides = Vec::new();
    if let Some(v) = &a.speed_mps {
        overrides.push(format!("vehicle.speed_mps={v}"));
    }
    let loaded = super::load(&a.params, &overrides)?;
    let record = match preset {
        Some(preset) => RecordRequest::Synthetic(synthetic_request(&a, preset)?),
        None => RecordRequest::File {
            path: a.record.clone().expect("checked above"),
            passage_s: a.passage_s.clone(),
        },
    };
    let outcome = check::run(
        &loaded,
        &CheckRequest {
            record,
            noise_floor_psd,
        },
    )?;
    let cmp = &outcome.comparison;
    if let Some(path) = &a.plot {
        plot_check(path, cmp, &outcome.source)?;
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.json {
        serde_json::to_writer(&mut out, &outcome.report())
            .map_err(super::runtime("JSON output"))?;
        writeln!(out).map_err(super::runtime("stdout"))?;
    } else {
        for w in &cmp.warnings {
            eprintln!("warning: {w}");
        }
        write!(
            out,
            "{}",
            table(
                cmp,
                &outcome.source,
                outcome.predicted_generator,
                &loaded.params.monitoring,
                &outcome.identification
            )
        )
        .map_err(super::runtime("stdout"))?;
    }
    Ok(())
}

/// The synthetic passage of the options (numbers parsed here, ranges checked by the job).
fn synthetic_request(a: &CheckArgs, preset: FaultPreset) -> CliResult<SyntheticRequest> {
    let seed = a.seed.trim().parse::<u64>().map_err(|_| {
        usage(format!(
            "--seed {}: must be an integer in [0, {}]",
            a.seed,
            u64::MAX
        ))
    })?;
    let sample_rate_hz = maybe_number("--sample-rate-hz", &a.sample_rate_hz)?;
    let duration_s = maybe_number("--duration-s", &a.duration_s)?;
    let mains_hum = match (&a.hum_hz, &a.hum_amplitude) {
        (Some(f), Some(amp)) => Some(MainsHum {
            frequency_hz: number("--hum-hz", f)?,
            amplitude_mps2: number("--hum-amplitude", amp)?,
        }),
        _ => None,
    };
    Ok(SyntheticRequest {
        preset,
        seed,
        duration_s,
        sample_rate_hz,
        mains_hum,
        pad_factor: maybe_number("--pad-factor", &a.pad_factor)?,
        mount_hz: maybe_number("--mount-hz", &a.mount_hz)?,
        mount_damping: maybe_number("--mount-damping", &a.mount_damping)?,
    })
}

fn flag_name(flag: DeviationFlag) -> &'static str {
    match flag {
        DeviationFlag::High => "HIGH",
        DeviationFlag::Low => "LOW",
        DeviationFlag::Consistent => "ok",
        DeviationFlag::Unresolved => "unresolved",
        DeviationFlag::Excluded => "excluded",
    }
}

fn severity_name(s: Severity) -> &'static str {
    match s {
        Severity::Ok => "OK",
        Severity::Warn => "WARN",
        Severity::Error => "ERROR",
    }
}

/// The one-screen table.
fn table(
    cmp: &Comparison,
    source: &Source,
    generator: bool,
    spectra: &symtrack::spectra::SpectraConfig,
    identification: &Result<TrackStateFit, String>,
) -> String {
    let mut s = String::new();
    let ch = &cmp.report.channels[0];
    let w = &cmp.welch;
    let dev = &spectra.deviation;
    let p = cmp.passage;
    match source {
        Source::Synthetic {
            preset,
            description,
            spec,
            ..
        } => {
            let _ = writeln!(
                s,
                "symtrack check: synthetic passage, preset {preset} ({description}), seed {}",
                spec.seed
            );
            let _ = writeln!(
                s,
                "record: {:.1} s at {} Hz, passage interval {:.2}–{:.2} s ({} samples), {:.2} m/s ({:.1} km/h)",
                spec.envelope().total_s(),
                cmp.sample_rate_hz,
                p.start_s,
                p.end_s,
                cmp.n_samples_analysed,
                cmp.speed_mps,
                cmp.speed_mps * 3.6
            );
        }
        Source::Record { file, samples, .. } => {
            let _ = writeln!(s, "symtrack check: record {file}");
            let _ = writeln!(
                s,
                "record: {samples} samples at {:.2} Hz, passage interval {:.2}–{:.2} s ({} samples), {:.2} m/s ({:.1} km/h)",
                cmp.sample_rate_hz,
                p.start_s,
                p.end_s,
                cmp.n_samples_analysed,
                cmp.speed_mps,
                cmp.speed_mps * 3.6
            );
        }
    }
    let _ = writeln!(
        s,
        "prediction: healthy configured model (generator {}), {} + noise floor {:.1e} (m/s²)²/Hz",
        if generator { "on" } else { "off" },
        cmp.channel,
        cmp.noise_floor_psd
    );
    let _ = writeln!(
        s,
        "Welch: {:?} {}, {:.0} % overlap, Δf = {:.3} Hz, {} segments, ν = {:.1}; rule: {:.0} % per band{}, margin {} dB, ERROR > {} dB beyond",
        w.config.window,
        w.config.segment_len,
        100.0 * w.config.overlap_fraction,
        w.bin_width_hz(),
        w.n_segments,
        w.edof,
        100.0 * dev.confidence,
        if dev.bonferroni { " (Bonferroni)" } else { "" },
        dev.model_margin_db,
        dev.error_extra_db
    );
    let _ = writeln!(
        s,
        "\n{:>7} {:>11} {:>11} {:>9} {:>17} {:>6} {:>8}",
        "band", "measured", "predicted", "ratio", "bounds", "flag", "severity"
    );
    let _ = writeln!(
        s,
        "{:>7} {:>11} {:>11} {:>9} {:>17}",
        "Hz", "(m/s²)²/Hz", "(m/s²)²/Hz", "dB", "dB"
    );
    // Not-tested bands, grouped by reason.
    let mut skipped: Vec<(String, Vec<&str>)> = Vec::new();
    for (d, b) in ch.bands.iter().zip(&cmp.bands) {
        let reason = match d.flag {
            DeviationFlag::Unresolved => Some("unresolved (< 2 Welch bins)".to_string()),
            DeviationFlag::Excluded if b.noise_dominated => {
                Some("noise-dominated (noise > half the prediction)".to_string())
            }
            DeviationFlag::Excluded => Some(
                match d.excluded_reason {
                    Some(ExclusionReason::BelowFloor) => "below monitoring.deviation.min_freq_hz",
                    Some(ExclusionReason::AboveUsableBand) => "above the usable band",
                    _ => "no valid prediction",
                }
                .to_string(),
            ),
            _ => None,
        };
        match reason {
            Some(r) => match skipped.last_mut() {
                Some((last, labels)) if *last == r => labels.push(&d.band.label),
                _ => skipped.push((r, vec![&d.band.label])),
            },
            None => {
                let _ = writeln!(
                    s,
                    "{:>7} {:>11.3e} {:>11.3e} {:>+9.2} {:>17} {:>6} {:>8}",
                    d.band.label,
                    d.measured_psd,
                    d.predicted_psd.unwrap_or(f64::NAN),
                    d.ratio_db.unwrap_or(f64::NAN),
                    format!(
                        "[{:+.2}, {:+.2}]",
                        d.lower_db.unwrap_or(f64::NAN),
                        d.upper_db.unwrap_or(f64::NAN)
                    ),
                    flag_name(d.flag),
                    if d.severity == Severity::Ok {
                        ""
                    } else {
                        severity_name(d.severity)
                    }
                );
            }
        }
    }
    if !skipped.is_empty() {
        let parts: Vec<String> = skipped
            .iter()
            .map(|(r, l)| {
                if l.len() == 1 {
                    format!("{} Hz {r}", l[0])
                } else {
                    format!("{}–{} Hz {r}", l[0], l[l.len() - 1])
                }
            })
            .collect();
        let _ = writeln!(s, "not tested: {}", parts.join("; "));
    }
    let r = &cmp.report;
    let ident = match identification {
        Ok(f) if f.glrt.changed => "track state CHANGED (model-based identification)",
        Ok(_) => "track state as calibrated (model-based identification)",
        Err(_) => "identification not run",
    };
    let _ = writeln!(
        s,
        "\nverdict: {} — {} of {} tested bands flagged; {ident}",
        severity_name(r.severity),
        r.n_flagged,
        r.n_tested
    );
    let _ = match identification {
        Ok(f) => writeln!(
            s,
            "identification ({} bins, deviance/bin {:.2}): {}",
            f.n_bins,
            f.deviance_per_bin,
            super::identify::fit_line(f)
        ),
        Err(e) => writeln!(s, "identification: not run: {e}"),
    };
    if !r.top.is_empty() {
        let top: Vec<String> = r
            .top
            .iter()
            .map(|t| {
                format!(
                    "{} {} {:+.1} dB ({:.1} dB beyond the bound, {})",
                    t.label,
                    flag_name(t.flag),
                    t.ratio_db,
                    t.excess_db,
                    severity_name(t.severity)
                )
            })
            .collect();
        let _ = writeln!(s, "most deviating bands (Hz): {}", top.join("; "));
    }
    s
}

fn plot_check(path: &Path, cmp: &Comparison, source: &Source) -> CliResult<()> {
    let ch = &cmp.report.channels[0];
    let highlights: Vec<Highlight> = ch
        .bands
        .iter()
        .filter(|d| matches!(d.flag, DeviationFlag::High | DeviationFlag::Low))
        .map(|d| Highlight {
            lower_hz: d.band.lower_hz,
            upper_hz: d.band.upper_hz,
            level: u8::from(d.severity == Severity::Error),
        })
        .collect();
    let what = match source {
        Source::Synthetic { preset, spec, .. } => format!("synthetic {preset}, seed {}", spec.seed),
        Source::Record { file, .. } => file.clone(),
    };
    // Unresolved bands (< 2 bins) and the two lowest Welch bins are left out: the segment
    // mean removal leaks broadband power into bins 0 and 1, and an unresolved band is
    // dominated by one or two bins.
    let first_bin_hz = 1.5 * cmp.welch.bin_width_hz();
    let shown: Vec<usize> = (0..ch.bands.len())
        .filter(|&i| {
            ch.bands[i].flag != DeviationFlag::Unresolved
                && ch.bands[i].band.lower_hz >= first_bin_hz
        })
        .collect();
    let centers: Vec<f64> = shown.iter().map(|&i| ch.bands[i].band.center_hz).collect();
    let measured: Vec<f64> = shown.iter().map(|&i| ch.bands[i].measured_psd).collect();
    let predicted: Vec<f64> = shown
        .iter()
        .map(|&i| {
            cmp.bands[i]
                .model_psd
                .map_or(f64::NAN, |m| m + cmp.bands[i].noise_psd)
        })
        .collect();
    let (lo, hi) = cmp.band_range_hz;
    let lo = lo.max(first_bin_hz);
    let (wf, wp): (Vec<f64>, Vec<f64>) = cmp
        .welch
        .freq_hz
        .iter()
        .zip(&cmp.welch.psd)
        .filter(|(f, _)| **f >= lo && **f <= hi)
        .map(|(f, p)| (*f, *p))
        .unzip();
    let panels = vec![
        Panel {
            title: format!(
                "Band PSD, measured vs predicted (healthy model + noise) — {what}, {:.2} m/s",
                cmp.speed_mps
            ),
            y_label: "band PSD ((m/s²)²/Hz)".into(),
            series: vec![
                Series {
                    label: "measured (passage interval)".into(),
                    freq_hz: centers.clone(),
                    values: measured,
                    dashed: false,
                    color: 0,
                },
                Series {
                    label: "predicted".into(),
                    freq_hz: centers,
                    values: predicted,
                    dashed: true,
                    color: 1,
                },
            ],
            highlights: highlights.clone(),
        },
        Panel {
            title: format!(
                "Welch PSD (Δf = {:.2} Hz) vs predicted PSD — flagged bands shaded (amber WARN, red ERROR)",
                cmp.welch.bin_width_hz()
            ),
            y_label: "PSD ((m/s²)²/Hz)".into(),
            series: vec![
                Series {
                    label: "Welch, passage interval".into(),
                    freq_hz: wf,
                    values: wp,
                    dashed: false,
                    color: 0,
                },
                Series {
                    label: "predicted + noise floor".into(),
                    freq_hz: cmp.model.freq_hz.clone(),
                    values: cmp.predicted_psd_with_noise(),
                    dashed: false,
                    color: 1,
                },
            ],
            highlights,
        },
    ];
    plot_panels(path, &panels).map_err(CliError::Runtime)
}
