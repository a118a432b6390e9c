//! `symtrack node`: the live monitoring node ([`crate::ros::node`]), plus the translation of
//! the `--ros-args` tail that `ros2 run` / `ros2 launch` append.

use super::{CliError, CliResult, ParamArgs};
use crate::bag::{BagCompression, RecorderConfig};
use crate::ros::node::{NodeRunOptions, dds_environment, run as run_node};
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;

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

/// Rewrites a `--ros-args …` tail (ROS 2 launch/run conventions) into our flags:
/// `--params-file F` → `--params F`, `-p name:=value` → `--set name=value`,
/// `-r __node:=N` / `-r __ns:=/NS` → `--set node.name=N` / `--set node.namespace=/NS`.
/// Topic remaps (`-r from:=to`), `--log-level` and `--enclave` are not supported and are
/// reported on stderr; the tail ends at `--`.
pub fn translate_ros_args(args: Vec<String>) -> Vec<String> {
    let Some(start) = args.iter().position(|a| a == "--ros-args") else {
        return args;
    };
    let mut out: Vec<String> = args[..start].to_vec();
    let mut i = start + 1;
    while i < args.len() {
        let a = args[i].as_str();
        let next = args.get(i + 1).cloned();
        match a {
            "--" => {
                out.extend_from_slice(&args[i + 1..]);
                break;
            }
            "--params-file" => {
                if let Some(f) = next {
                    out.push("--params".into());
                    out.push(f);
                }
                i += 1;
            }
            "-p" | "--param" => {
                if let Some(kv) = next {
                    out.push("--set".into());
                    out.push(kv.replacen(":=", "=", 1));
                }
                i += 1;
            }
            "-r" | "--remap" => {
                match next.as_deref().and_then(|r| r.split_once(":=")) {
                    Some(("__node" | "__name", n)) => {
                        out.push("--set".into());
                        out.push(format!("node.name={n}"));
                    }
                    Some(("__ns", ns)) => {
                        out.push("--set".into());
                        out.push(format!("node.namespace={ns}"));
                    }
                    _ => eprintln!(
                        "symtrack: --ros-args remap {:?} ignored: set node.topics.* in the parameter file",
                        next.unwrap_or_default()
                    ),
                }
                i += 1;
            }
            "--log-level" | "-e" | "--enclave" => {
                eprintln!("symtrack: --ros-args {a} ignored");
                i += 1;
            }
            other => eprintln!("symtrack: --ros-args {other:?} ignored"),
        }
        i += 1;
    }
    out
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
    let (domain_id, localhost_only) = dds_environment().map_err(CliError::Usage)?;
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
    let report = rt.block_on(run_node(opts)).map_err(CliError::Runtime)?;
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

#[cfg(test)]
mod tests {
    use super::translate_ros_args;

    fn v(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn ros_args_tail_becomes_our_flags() {
        let got = translate_ros_args(v(
            "symtrack node --run-for 3 --ros-args -r __node:=mon -r __ns:=/wayside \
             --params-file /tmp/p.yaml -p node.pipeline.tick_s:=0.5 --log-level info -- --no-record",
        ));
        assert_eq!(
            got,
            v(
                "symtrack node --run-for 3 --set node.name=mon --set node.namespace=/wayside \
               --params /tmp/p.yaml --set node.pipeline.tick_s=0.5 --no-record"
            )
        );
        assert_eq!(translate_ros_args(v("symtrack node")), v("symtrack node"));
    }
}
