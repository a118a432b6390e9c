//! `symtrack calibrate BAGS… --params FILE --out site.yaml`: fits the site's track state
//! (pad K0 as a scale on the configured K0, generator present or not) to N healthy passages
//! jointly — each passage's irregularity level and each sensor's gain profiled out — and
//! writes it as a parameter overlay (`--params paper.yaml --params site.yaml`), with the
//! estimates, their intervals and the fit quality recorded in the file: as comments, and
//! machine-readable under a `symtrack_calibration` section (a section for another node name,
//! which parameter loading ignores).

use super::identify::{monitor_passages, passages_data, site_grid};
use super::{CliError, CliResult, ParamArgs};
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;
use symtrack::monitor::identify::{IdentifyConfig, fit};

/// Default number of healthy passages a calibration expects.
pub const DEFAULT_MIN_PASSAGES: usize = 10;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Bags (MCAP) of healthy passages.
    #[arg(required = true, value_name = "BAG")]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub params: ParamArgs,
    /// The overlay to write (YAML).
    #[arg(long, value_name = "site.yaml")]
    pub out: PathBuf,
    /// Sensors to use (repeatable; default: node.sensors, else every sensor in the bags).
    #[arg(long = "sensor", value_name = "ID")]
    pub sensors: Vec<String>,
    /// Fewest usable passages; fewer is an error.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MIN_PASSAGES)]
    pub min_passages: usize,
}

pub fn run(a: CalibrateArgs) -> CliResult<()> {
    let loaded = super::load(&a.params, &[])?;
    let passages = monitor_passages(&a.inputs, &loaded, &a.sensors, "calibrate", None)?;
    let grid = site_grid(&loaded, &passages)?;
    let cfg = IdentifyConfig::default();
    let mut used = Vec::new();
    let mut ids = Vec::new();
    for (id, d) in passages_data(&loaded, &grid, &passages, cfg.min_snr) {
        match d {
            Ok((d, skipped)) => {
                for (s, e) in skipped {
                    eprintln!("calibrate: passage {id}: sensor {s} left out: {e}");
                }
                used.push(d);
                ids.push(id);
            }
            Err(e) => eprintln!("calibrate: passage {id} left out: {e}"),
        }
    }
    if used.len() < a.min_passages.max(1) {
        return Err(CliError::Runtime(format!(
            "calibrate: {} usable passage(s), need ≥ {} (--min-passages)",
            used.len(),
            a.min_passages.max(1)
        )));
    }
    let f = fit(&grid, &used, &cfg).map_err(|e| CliError::Runtime(format!("calibrate: {e}")))?;
    let k0 = grid.base().track.pad.k0_n_per_m * f.k0_scale;
    let (lo, hi) = f.k0_scale_interval;
    let k0_base = grid.base().track.pad.k0_n_per_m;
    let files: Vec<String> = a
        .params
        .params
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Site calibration written by `symtrack calibrate` (load after the base file:"
    );
    let _ = writeln!(
        s,
        "#   --params {} --params {}).",
        files.join(" --params "),
        a.out.display()
    );
    let _ = writeln!(s, "# {} healthy passage(s): {}", ids.len(), ids.join(", "));
    let _ = writeln!(
        s,
        "# pad K0 = {k0:.5e} N/m = {:.4} x the base {k0_base:.5e} N/m; {:.0} % profile-likelihood interval \
         {:.4}-{:.4} x; Fisher s.e. of ln K0 {:.4}",
        f.k0_scale,
        f.confidence * 100.0,
        lo,
        hi,
        f.ln_k0_scale_sigma
    );
    let _ = writeln!(
        s,
        "# generator {} ({}); 2 x log-likelihood ratio of the other state: {:.1}",
        if f.generator_present {
            "present"
        } else {
            "absent"
        },
        if f.generator_changed {
            "changed from the base file"
        } else {
            "as in the base file"
        },
        -f.glrt.statistic_generator.abs()
    );
    let _ = writeln!(
        s,
        "# fit quality: mean Gamma deviance per bin {:.3} over {} bins (about 1 for a good fit)",
        f.deviance_per_bin, f.n_bins
    );
    // The base file's K0-derived support spacing stays (the grid kept it); its K0 check is off.
    let _ = writeln!(s, "symtrack:\n  ros__parameters:\n    track:");
    let _ = writeln!(s, "      calibration:\n        method: none\n      pad:");
    let _ = writeln!(s, "        k0_n_per_m: {k0:.6e}");
    let _ = writeln!(
        s,
        "      generator:\n        enabled: {}",
        f.generator_present
    );
    let _ = writeln!(s, "symtrack_calibration:\n  ros__parameters:");
    let _ = writeln!(s, "    passages: {}", ids.len());
    let _ = writeln!(s, "    k0_scale: {:.6}", f.k0_scale);
    let _ = writeln!(s, "    k0_scale_interval: [{lo:.6}, {hi:.6}]");
    let _ = writeln!(s, "    k0_scale_interval_confidence: {}", f.confidence);
    let _ = writeln!(s, "    ln_k0_scale_sigma: {:.6}", f.ln_k0_scale_sigma);
    let _ = writeln!(s, "    generator_present: {}", f.generator_present);
    let _ = writeln!(
        s,
        "    generator_statistic: {:.3}",
        f.glrt.statistic_generator
    );
    let _ = writeln!(s, "    deviance_per_bin: {:.4}", f.deviance_per_bin);
    let _ = writeln!(s, "    bins: {}", f.n_bins);
    std::fs::write(&a.out, s).map_err(super::runtime("writing --out"))?;
    println!(
        "calibrated on {} passage(s): K0 × {:.4} [{lo:.4}, {hi:.4}] = {k0:.4e} N/m, generator {}, deviance/bin {:.3}; wrote {}",
        ids.len(),
        f.k0_scale,
        if f.generator_present {
            "present"
        } else {
            "absent"
        },
        f.deviance_per_bin,
        a.out.display()
    );
    Ok(())
}
