//! `symtrack node`: the live monitoring node ([`symtrack::node`]).

use super::{CliError, CliResult, ParamArgs};
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;
use symtrack::bag::{BagCompression, RecorderConfig};
use symtrack::node::{NodeRunOptions, dds_environment, run as run_node};

#[derive(Args, Debug)]
pub struct NodeArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Record into DIR instead of node.recording.dir.
    #[arg(long, value_name = "DIR")]
    record_dir: Option<PathBuf>,
    /// Do not record (overrides node.recording.enabled).
    #[arg(long)]
    no_record: bool,
    /// Stop after S seconds (default: run until SIGINT/SIGTERM).
    #[arg(long, value_name = "S")]
    run_for: Option<f64>,
}

pub fn run(a: NodeArgs) -> CliResult<()> {
    if let Some(s) = a.run_for
        && !(s.is_finite() && s > 0.0)
    {
        return Err(CliError::Usage(format!("--run-for {s}: must be > 0 s")));
    }
    let loaded = super::load(&a.params, &[])?;
    if loaded.params.node.all_sensor_ids().is_empty() {
        return Err(CliError::Usage(format!(
            "node.sensors = [] in {}: the node needs at least one sensor (node.sensors, or node.imu.<id>; see config/site.yaml)",
            a.params.params.display()
        )));
    }
    let rc = &loaded.params.node.recording;
    let recording = if a.no_record || (!rc.enabled && a.record_dir.is_none()) {
        None
    } else {
        let dir = a
            .record_dir
            .clone()
            .unwrap_or_else(|| PathBuf::from(&rc.dir));
        let mut cfg = RecorderConfig::new(dir, rc.prefix.clone());
        cfg.compression = match rc.compression.as_str() {
            "lz4" => BagCompression::Lz4,
            "none" => BagCompression::None,
            _ => BagCompression::Zstd,
        };
        cfg.chunk_size_bytes = rc.chunk_size_bytes;
        cfg.max_file_bytes = (rc.max_file_bytes > 0).then_some(rc.max_file_bytes);
        cfg.max_file_duration =
            (rc.max_file_duration_s > 0.0).then(|| Duration::from_secs_f64(rc.max_file_duration_s));
        cfg.flush_interval = Some(Duration::from_secs_f64(rc.flush_interval_s));
        Some(cfg)
    };
    let (domain_id, localhost_only) = dds_environment().map_err(super::node_error)?;
    let opts = NodeRunOptions {
        loaded,
        recording,
        run_for: a.run_for.map(Duration::from_secs_f64),
        domain_id,
        localhost_only,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(super::runtime("starting the async runtime"))?;
    let report = rt.block_on(run_node(opts)).map_err(super::node_error)?;
    let s = &report.summary;
    eprintln!(
        "symtrack node {} stopped ({}): {} messages received, {} published ({} publish errors), \
         {} blocks accepted, {} passages evaluated",
        report.fully_qualified_name,
        report.stop_reason,
        report.received,
        report.published,
        report.publish_errors,
        s.blocks,
        s.passages_evaluated
    );
    if !s.bad.is_empty() {
        let bad: Vec<String> = s.bad.iter().map(|(k, v)| format!("{k} {v}")).collect();
        eprintln!("  bad input: {}", bad.join(", "));
    }
    if !report.prediction_latency_s.is_empty() {
        let mut l = report.prediction_latency_s.clone();
        l.sort_by(f64::total_cmp);
        eprintln!(
            "  passage → predicted bands published: median {:.1} ms, max {:.1} ms over {} passages",
            l[l.len() / 2] * 1e3,
            l[l.len() - 1] * 1e3,
            l.len()
        );
    }
    match report.recording {
        Some(Ok(r)) => {
            for f in &r.files {
                eprintln!(
                    "  recorded {} ({} messages, {} bytes)",
                    f.path.display(),
                    f.message_count,
                    f.bytes
                );
            }
        }
        Some(Err(e)) => return Err(CliError::Runtime(format!("recording: {e}"))),
        None => eprintln!("  recording off"),
    }
    Ok(())
}
