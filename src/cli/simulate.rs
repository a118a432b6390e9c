//! `symtrack simulate` (see README).

use super::{CliResult, ParamArgs};
use clap::Args;
use std::path::PathBuf;
use symtrack::simulation::demo::{DemoSpec, write_demo_bag};

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Bag file to write (.mcap; replaced if it exists).
    #[arg(long, value_name = "OUT.mcap", default_value = "bags/demo.mcap")]
    out: PathBuf,
    /// Seed of the random records (same seed, same bag contents).
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

pub fn run(a: SimulateArgs) -> CliResult<()> {
    let loaded = super::load(&a.params, &[])?;
    let spec = DemoSpec::demo(&loaded.track_model(), a.seed);
    if let Some(d) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(super::runtime("creating the output directory"))?;
    }
    if a.out.exists() {
        std::fs::remove_file(&a.out).map_err(super::runtime("replacing the output bag"))?;
    }
    let summary =
        write_demo_bag(&loaded.track_model(), &spec, &a.out).map_err(super::runtime("simulate"))?;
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
