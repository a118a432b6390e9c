//! `symtrack replay`: recorded bags through the monitoring pipeline ([`symtrack::jobs::replay`]);
//! the new bag, the report files, plots, republishing and the printed summary.

use super::plot::plot_panels;
use super::{CliError, CliResult, ParamArgs};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use symtrack::bag::{BagCompression, Recorder, RecorderConfig};
use symtrack::jobs::replay::{self, KeptMessage, ReplayEvent, ReplayOptions, ReplayOutcome};
use symtrack::monitor::PassageResult;
use symtrack::msgs::{AccelerationBlock, RosMessage};

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// Bag files or bag directories (ours, rosbag2's, any MCAP), merged in log-time order.
    #[arg(required = true, value_name = "IN.mcap")]
    inputs: Vec<PathBuf>,
    #[command(flatten)]
    params: ParamArgs,
    /// Write a new bag with the original messages plus the derived topics.
    #[arg(long, value_name = "OUT.mcap")]
    out: Option<PathBuf>,
    /// Write the per-passage results as JSON (schema symtrack.replay/1).
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Write a self-contained HTML report (summary, per-passage plots and band tables).
    #[arg(long, value_name = "FILE.html")]
    html: Option<PathBuf>,
    /// Write the fleet tables passages.parquet and bands.parquet into DIR (created; the
    /// tables are replaced).
    #[arg(long, value_name = "DIR")]
    parquet: Option<PathBuf>,
    /// Write one SVG per passage and sensor (measured vs predicted bands) into DIR.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Sensor ids to accept (repeatable); default: every sensor found in the bags.
    #[arg(long = "sensor", value_name = "ID")]
    sensors: Vec<String>,
    /// Diagnostics period (s of log time; default node.pipeline.tick_s of the parameters).
    #[arg(long, value_name = "S")]
    tick_s: Option<f64>,
    /// After processing, republish the bag's messages and the derived topics to ROS 2 at
    /// R × recorded speed (like `ros2 bag play --rate R`; ROS_DOMAIN_ID and
    /// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST are honoured).
    #[arg(long, value_name = "R")]
    rate: Option<f64>,
    /// With --rate: wait this long for subscribers to match before the first message (s).
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    discovery_wait_s: f64,
    /// Read chunks whose CRC does not match instead of skipping them (their data may be
    /// altered; a warning counts them).
    #[arg(long)]
    no_crc: bool,
}

/// Slowest and fastest `--rate` (× recorded speed).
const MIN_RATE: f64 = 1e-3;
const MAX_RATE: f64 = 1e6;

/// Writes the `--out` bag (one file at `path`, chunks compressed with `compression`, no
/// wall-clock flushes), the acceleration topic first with the sensor-data QoS.
fn write_out_bag(
    path: &Path,
    compression: BagCompression,
    msgs: Vec<KeptMessage>,
) -> Result<(), symtrack::bag::BagError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or(PathBuf::from("."), Path::to_path_buf);
    let mut cfg = RecorderConfig::new(&dir, format!(".tmp-{}", std::process::id()));
    cfg.flush_interval = None;
    cfg.compression = compression;
    let mut rec = Recorder::new(cfg)?;
    rec.add_topic(
        symtrack::monitor::topics::ACCELERATION,
        AccelerationBlock::type_info(),
        &[symtrack::msgs::QosProfile::sensor_data()],
    )?;
    for (topic, info, log, publish, data) in msgs {
        rec.write(&topic, &info, log, publish, &data)?;
    }
    let summary = rec.finish()?;
    if let Some(f) = summary.files.first() {
        std::fs::rename(&f.path, path).map_err(|source| symtrack::bag::BagError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    }
    Ok(())
}

pub fn run(a: ReplayArgs) -> CliResult<()> {
    // The bounds keep every republishing delay (log-time span / rate, at most 2^64 ns / 1e-3)
    // a representable Duration: `--rate 1e-300` would overflow it.
    if let Some(r) = a.rate
        && !(r.is_finite() && (MIN_RATE..=MAX_RATE).contains(&r))
    {
        return Err(CliError::Usage(format!(
            "--rate {r}: must be > 0, in [{MIN_RATE}, {MAX_RATE}] (1 = recorded speed)"
        )));
    }
    let opts = ReplayOptions {
        sensors: a.sensors.clone(),
        tick_s: a.tick_s,
        no_crc: a.no_crc,
        keep_messages: a.out.is_some() || a.rate.is_some(),
    };
    replay::validate(&a.inputs, &opts)?;
    let loaded = super::load(&a.params, &[])?;
    // The chunk compression of `--out` (validated with the parameter file).
    let compression: BagCompression = loaded
        .params
        .node
        .recording
        .compression
        .parse()
        .map_err(|e: String| CliError::Usage(format!("node.recording.compression: {e}")))?;

    let mut bar = None;
    let mut outcome = replay::run(&a.inputs, &loaded, &opts, &mut |event| match event {
        ReplayEvent::Warning(w) => eprintln!("warning: {w}"),
        ReplayEvent::Started { messages } => {
            let b = ProgressBar::new(messages);
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} messages {elapsed_precise} ETA {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar = Some(b);
        }
        ReplayEvent::Message => {
            if let Some(b) = &bar {
                b.inc(1);
            }
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let republished = match a.rate {
        Some(rate) => Some(republish_all(&a, &outcome.messages, rate)?),
        None => None,
    };
    if let Some(out) = &a.out {
        if out.exists() {
            std::fs::remove_file(out).map_err(super::runtime("replacing --out"))?;
        }
        let mut written = std::mem::take(&mut outcome.messages);
        written.sort_by_key(|w| w.2);
        write_out_bag(out, compression, written).map_err(super::runtime("writing --out"))?;
    }
    let monitor = outcome.monitor();
    let results = monitor.results();
    if let Some(path) = &a.report {
        let text =
            serde_json::to_string_pretty(&outcome.report()).map_err(super::runtime("report"))?;
        std::fs::write(path, text + "\n").map_err(super::runtime("writing --report"))?;
    }
    if let Some(path) = &a.html {
        super::report_html::write(path, &outcome.input_names(), monitor, &outcome.damage)
            .map_err(CliError::Runtime)?;
    }
    if let Some(dir) = &a.parquet {
        let inputs: Vec<String> = a.inputs.iter().map(|p| p.display().to_string()).collect();
        symtrack::export::write_tables(dir, &inputs, results)
            .map_err(|e| CliError::Runtime(format!("--parquet: {e}")))?;
    }
    if let Some(dir) = &a.plot {
        std::fs::create_dir_all(dir).map_err(super::runtime("creating --plot directory"))?;
        for r in results {
            plot_passage(dir, r).map_err(|e| CliError::Runtime(format!("plot: {e}")))?;
        }
    }
    print_summary(&outcome);
    for w in outcome.damage_warnings() {
        eprintln!("warning: {w}");
    }
    if let Some(line) = republished {
        println!("{line}");
    }
    Ok(())
}

fn safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// One SVG per sensor of the passage: the panel the HTML report shows.
fn plot_passage(dir: &Path, r: &PassageResult) -> Result<(), String> {
    for s in &r.sensors {
        let panel = super::report_html::sensor_panel(r, s);
        let path = dir.join(format!(
            "{}_{}.svg",
            safe(&r.passage_id),
            safe(&s.sensor_id)
        ));
        plot_panels(&path, &[panel])?;
    }
    Ok(())
}

fn print_summary(outcome: &ReplayOutcome) {
    let m = outcome.monitor();
    let c = &outcome.counts;
    let s = m.summary();
    println!(
        "replayed {} messages ({} of other types), {} acceleration blocks accepted, sensors: {}",
        c.messages,
        c.other,
        s.blocks,
        m.config().sensors.join(", ")
    );
    for d in &outcome.damage {
        println!(
            "damaged input: {}: {} messages read, {}",
            d.path.display(),
            d.messages_read,
            d.messages_lost()
        );
        for p in &d.parts {
            println!("damaged input: {}: {p}", d.path.display());
        }
    }
    if let Some(e) = &outcome.read_error {
        println!("read stopped early: {e}");
    }
    println!(
        "passages: {} received, {} evaluated",
        s.passages_received, s.passages_evaluated
    );
    if !m.results().is_empty() {
        println!(
            "{:<12} {:>7} {:>6}  {:<8} worst bands",
            "passage", "speed", "gen", "verdict"
        );
    }
    for r in m.results() {
        let top: Vec<String> = r
            .report
            .top
            .iter()
            .take(3)
            .map(|t| format!("{} {} {:+.1} dB", t.channel, t.label, t.ratio_db))
            .collect();
        println!(
            "{:<12} {:>5.1} m/s {:>4}  {:<8} {}",
            r.passage_id,
            r.speed_mps,
            if r.track.generator { "on" } else { "off" },
            r.verdict.name(),
            if top.is_empty() {
                "-".to_string()
            } else {
                top.join("; ")
            }
        );
        for p in &r.report.persistent {
            println!(
                "{:<12} persistent: {} {} flagged in {} of {}",
                "", p.channel, p.label, p.flagged_in, p.window
            );
        }
        if let Some(id) = &r.identification {
            match (&id.fit, &id.error) {
                (Some(f), _) => {
                    println!("{:<12} track state: {}", "", super::identify::fit_line(f))
                }
                (None, e) => println!(
                    "{:<12} track state: not identified: {}",
                    "",
                    e.as_deref().unwrap_or("no estimate")
                ),
            }
        }
    }
    let v: Vec<String> = s.verdicts.iter().map(|(k, n)| format!("{k} {n}")).collect();
    println!(
        "verdicts: {}",
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    );
    let b: Vec<String> = s.bad.iter().map(|(k, n)| format!("{k} {n}")).collect();
    println!(
        "bad messages: {}",
        if b.is_empty() {
            "none".into()
        } else {
            b.join(", ")
        }
    );
}

/// `--rate`: the original messages (with their recorded QoS) and the derived topics, in
/// log-time order, to ROS 2.
#[cfg(feature = "node")]
fn republish_all(a: &ReplayArgs, written: &[KeptMessage], rate: f64) -> CliResult<String> {
    use symtrack::bag::{BagReader, ReadOptions};
    use symtrack::node::republish::{Outgoing, republish};
    if !(a.discovery_wait_s.is_finite() && (0.0..=600.0).contains(&a.discovery_wait_s)) {
        return Err(CliError::Usage(format!(
            "--discovery-wait-s {}: must be 0..=600 s",
            a.discovery_wait_s
        )));
    }
    let opts = ReadOptions {
        no_crc: a.no_crc,
        ..Default::default()
    };
    let reader =
        BagReader::open_with(&a.inputs, &opts).map_err(super::runtime("opening the bags"))?;
    let qos: std::collections::BTreeMap<String, symtrack::msgs::QosProfile> = reader
        .channels()
        .iter()
        .filter_map(|c| Some((c.topic.clone(), c.offered_qos().ok()?.into_iter().next()?)))
        .collect();
    let mut msgs: Vec<Outgoing> = written
        .iter()
        .map(|(topic, info, log, _, data)| Outgoing {
            topic: topic.clone(),
            type_name: info.type_name.clone(),
            qos: qos.get(topic).cloned(),
            log_time_ns: *log,
            data: data.clone(),
        })
        .collect();
    msgs.sort_by_key(|m| m.log_time_ns);
    let (domain, localhost) = symtrack::node::dds_environment().map_err(super::node_error)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(super::runtime("starting the async runtime"))?;
    let wait = std::time::Duration::from_secs_f64(a.discovery_wait_s);
    let r = rt
        .block_on(republish(msgs, rate, domain, localhost, wait))
        .map_err(super::node_error)?;
    Ok(format!(
        "republished {} messages on {} topics in {:.1} s (rate {rate}){}",
        r.sent,
        r.topics,
        r.wall_s,
        if r.skipped > 0 {
            format!(", {} skipped (not little-endian CDR)", r.skipped)
        } else {
            String::new()
        }
    ))
}

/// Without the DDS stack there is nothing to republish to.
#[cfg(not(feature = "node"))]
fn republish_all(_a: &ReplayArgs, _written: &[KeptMessage], _rate: f64) -> CliResult<String> {
    Err(CliError::Usage(
        "replay --rate: this symtrack was built without the `node` feature (no DDS)".into(),
    ))
}
