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
    /// Remap a topic, ROS style (repeatable): FROM and TO are ROS names (absolute, `~/x`, or
    /// relative to node.namespace); every node topic equal to FROM becomes TO
    /// (`--ros-args -r FROM:=TO` arrives here).
    #[arg(long = "remap", value_name = "FROM:=TO")]
    remap: Vec<String>,
}

pub fn run(a: NodeArgs) -> CliResult<()> {
    if let Some(s) = a.run_for
        && !(s.is_finite() && s > 0.0)
    {
        return Err(CliError::Usage(format!("--run-for {s}: must be > 0 s")));
    }
    let mut loaded = super::load(&a.params, &[])?;
    let mut rules = Vec::new();
    for r in &a.remap {
        let Some((from, to)) = r.split_once(":=") else {
            return Err(CliError::Usage(format!("--remap {r}: expected FROM:=TO")));
        };
        rules.push((from.to_string(), to.to_string()));
    }
    let unmatched = loaded
        .params
        .node
        .apply_remaps(&rules)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    for r in unmatched {
        eprintln!("symtrack: remap {r} matches none of the node's topics: ignored");
    }
    if loaded.params.node.all_sensor_ids().is_empty() {
        return Err(CliError::Usage(format!(
            "node.sensors = [] in {}: the node needs at least one sensor (node.sensors, or node.imu.<id>; see config/site.yaml)",
            a.params.primary().display()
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
    let (ingress_dropped, ingress_dropped_bytes) = report.ingress_dropped;
    let (rec_dropped, rec_dropped_bytes) = report.recorder_dropped;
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
    eprintln!(
        "  queues: ingress peak {} messages, {ingress_dropped} dropped ({ingress_dropped_bytes} bytes); \
         recorder peak {} bytes, {rec_dropped} dropped ({rec_dropped_bytes} bytes)",
        report.ingress_peak_messages, report.recorder_peak_bytes
    );
    if !report.track_preparation_s.is_empty() {
        let p = &report.track_preparation_s;
        eprintln!(
            "  track states handled on the pipeline thread: {} (longest {:.1} ms)",
            p.len(),
            p.iter().copied().fold(0.0, f64::max) * 1e3
        );
    }
    if !report.prediction_latency_s.is_empty() {
        let mut l = report.prediction_latency_s.clone();
        l.sort_by(f64::total_cmp);
        let beyond: Vec<f64> = report
            .prediction_latency_s
            .iter()
            .zip(&report.prediction_waited_for_preparation_s)
            .map(|(l, w)| l - w)
            .collect();
        let waited = report
            .prediction_waited_for_preparation_s
            .iter()
            .filter(|w| **w > 0.0)
            .count();
        eprintln!(
            "  passage → predicted bands published: median {:.1} ms, max {:.1} ms over {} passages; \
             beyond track preparation: max {:.1} ms ({waited} passages waited for a preparation)",
            l[l.len() / 2] * 1e3,
            l[l.len() - 1] * 1e3,
            l.len(),
            beyond.iter().copied().fold(0.0, f64::max) * 1e3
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
