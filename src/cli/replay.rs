//! `symtrack replay`: recorded bags through the monitoring pipeline ([`symtrack::monitor`]).

use super::plot::plot_panels;
use super::{CliError, CliResult, ParamArgs};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use symtrack::bag::{BagCompression, BagReader, FileDamage, ReadOptions, Recorder, RecorderConfig};
use symtrack::monitor::{Emitted, Monitor, PassageResult, Pipeline, output_cdr};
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
    msgs: Vec<(String, symtrack::msgs::TypeInfo, u64, u64, Vec<u8>)>,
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

/// Totals printed at the end.
struct Counts {
    messages: u64,
    other: u64,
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
    if let Some(t) = a.tick_s
        && !(t.is_finite() && t > 0.0)
    {
        return Err(CliError::Usage(format!("--tick-s {t}: must be > 0 s")));
    }
    for p in &a.inputs {
        if !p.exists() {
            return Err(CliError::Usage(format!(
                "replay: {} does not exist",
                p.display()
            )));
        }
    }
    let loaded = super::load(&a.params, &[])?;
    // The chunk compression of `--out` (validated with the parameter file).
    let compression: BagCompression = loaded
        .params
        .node
        .recording
        .compression
        .parse()
        .map_err(|e: String| CliError::Usage(format!("node.recording.compression: {e}")))?;
    let read_opts = ReadOptions {
        no_crc: a.no_crc,
        ..Default::default()
    };
    let open =
        || BagReader::open_with(&a.inputs, &read_opts).map_err(super::runtime("opening the bags"));

    // Pass 1: message count (progress) and sensor ids.
    let mut total = 0u64;
    let mut found = BTreeSet::new();
    for m in open()? {
        let Ok(m) = m else { break };
        total += 1;
        if a.sensors.is_empty()
            && m.type_name() == AccelerationBlock::TYPE_NAME
            && let Ok(b) = m.decode::<AccelerationBlock>()
            && !b.sensor_id.is_empty()
        {
            found.insert(b.sensor_id);
        }
    }
    // Sensors: --sensor, else those of the parameter file, else every block sensor in the bags;
    // Imu sensors of the parameter file are always added.
    let node_cfg = &loaded.params.node;
    let mut sensors: Vec<String> = if !a.sensors.is_empty() {
        a.sensors.clone()
    } else if !node_cfg.sensors.is_empty() {
        node_cfg.sensors.clone()
    } else {
        found.into_iter().collect()
    };
    for id in node_cfg.imu.keys() {
        if !sensors.contains(id) {
            sensors.push(id.clone());
        }
    }
    if sensors.is_empty() {
        let damaged = open()?.damage().to_vec();
        return Err(CliError::Runtime(format!(
            "replay: no AccelerationBlock messages in the bags and no sensors in node.sensors / node.imu{}",
            damaged
                .iter()
                .map(|d| format!("; {} is damaged: {}", d.path.display(), d.error))
                .collect::<String>()
        )));
    }
    let spectra = loaded.params.monitoring.clone();
    let node = loaded.params.node.clone();
    let cfg = loaded.monitor_config(sensors);
    // Which prediction each sensor is judged with: fixed wayside sensors (wayside.sensors)
    // get the pass-by prediction, the others the vehicle-frame one; say so for the latter.
    for w in loaded.frame_warnings(&cfg.sensors) {
        eprintln!("warning: {w}");
    }
    let monitor = Monitor::new(loaded.track_model(), spectra, cfg).map_err(monitor_error)?;
    let tick_s = a.tick_s.unwrap_or(node.pipeline.tick_s);
    let mut pipeline =
        Pipeline::new(monitor, tick_s, &node.imu_sensors()).map_err(monitor_error)?;

    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} messages {elapsed_precise} ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut written: Vec<(String, symtrack::msgs::TypeInfo, u64, u64, Vec<u8>)> = Vec::new();
    let keep = a.out.is_some() || a.rate.is_some();
    let topics = &node.topics;
    // A bag recorded by the node already holds derived topics: --out and --rate carry the
    // replay's own outputs instead of the recorded ones (identical up to the last input).
    let derived_topics: BTreeSet<&str> = [
        topics.predicted_bands.as_str(),
        topics.measured_bands.as_str(),
        topics.spectrum_deviation.as_str(),
        topics.diagnostics.as_str(),
    ]
    .into();
    let emit = |outs: Vec<Emitted>, written: &mut Vec<_>| {
        if keep {
            for e in outs {
                let (info, data) = output_cdr(&e.output);
                written.push((
                    topics.of(&e.output).to_string(),
                    info,
                    e.log_time_ns,
                    e.log_time_ns,
                    data,
                ));
            }
        }
    };
    let mut counts = Counts {
        messages: 0,
        other: 0,
    };
    let mut read_error = None;
    let reader = open()?;
    let damage: Vec<FileDamage> = reader.damage().to_vec();
    let unverified = reader.unverified();
    for m in reader {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                read_error = Some(e.to_string());
                break;
            }
        };
        bar.inc(1);
        counts.messages += 1;
        let (_, outs) = pipeline.message(m.topic(), m.type_name(), &m.data, m.log_time_ns);
        if keep && !derived_topics.contains(m.topic()) {
            written.push((
                m.topic().to_string(),
                m.channel.type_info(),
                m.log_time_ns,
                m.publish_time_ns,
                m.data.clone(),
            ));
        }
        emit(outs, &mut written);
    }
    counts.other = pipeline.other_messages();
    let outs = pipeline.finish(0);
    emit(outs, &mut written);
    let monitor = pipeline.monitor();
    bar.finish_and_clear();

    let republished = match a.rate {
        Some(rate) => Some(republish_all(&a, &written, rate)?),
        None => None,
    };
    if let Some(out) = &a.out {
        if out.exists() {
            std::fs::remove_file(out).map_err(super::runtime("replacing --out"))?;
        }
        written.sort_by_key(|w| w.2);
        write_out_bag(out, compression, written).map_err(super::runtime("writing --out"))?;
    }
    let results = monitor.results();
    if let Some(path) = &a.report {
        let inputs: Vec<String> = a.inputs.iter().map(|p| p.display().to_string()).collect();
        let doc = serde_json::json!({
            "schema": "symtrack.replay/1",
            "inputs": inputs,
            "config": monitor.config(),
            "summary": monitor.summary(),
            "passages": results,
            "damage": damage_json(&damage),
        });
        let text = serde_json::to_string_pretty(&doc).map_err(super::runtime("report"))?;
        std::fs::write(path, text + "\n").map_err(super::runtime("writing --report"))?;
    }
    if let Some(path) = &a.html {
        let inputs: Vec<String> = a.inputs.iter().map(|p| p.display().to_string()).collect();
        super::report_html::write(path, &inputs, monitor, &damage).map_err(CliError::Runtime)?;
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
    print_summary(&monitor, &counts, &damage, read_error.as_deref());
    warn_damage(&monitor, &damage, unverified, a.no_crc);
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

/// Each damaged part as JSON for `--report`.
fn damage_json(damage: &[FileDamage]) -> serde_json::Value {
    damage
        .iter()
        .flat_map(|d| {
            d.parts.iter().map(|p| {
                serde_json::json!({
                    "file": d.path.display().to_string(),
                    "offset": p.offset,
                    "length": p.length,
                    "what": p.what,
                    "messages_lost": p.lost.at_least,
                    "messages_lost_exact": p.lost.exact,
                    "log_time_ns": p.log_time_ns,
                })
            })
        })
        .collect()
}

/// One counted warning on stderr for damaged input, naming the passages evaluated after the
/// first lost message (their verdicts may differ from the undamaged bag's: lost blocks, lost
/// track state), and for data read without CRC check.
fn warn_damage(m: &Monitor, damage: &[FileDamage], unverified: (u64, u64), no_crc: bool) {
    let parts: usize = damage.iter().map(|d| d.parts.len()).sum();
    if parts > 0 {
        let lost: symtrack::bag::MessagesLost = damage.iter().map(|d| d.messages_lost()).sum();
        let first_lost = damage
            .iter()
            .filter_map(|d| d.first_lost_log_time_ns())
            .min();
        let after: Vec<&str> = m
            .results()
            .iter()
            .filter(|r| first_lost.is_some_and(|t| (t as i128) <= r.end_ns as i128))
            .map(|r| r.passage_id.as_str())
            .collect();
        let s = |n: usize| if n == 1 { "" } else { "s" };
        eprintln!(
            "warning: damaged input: {parts} damaged part{} in {} file{} skipped or repaired, {lost}{}",
            s(parts),
            damage.len(),
            s(damage.len()),
            if after.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} passages evaluated after lost data (verdicts may differ): {}",
                    after.len(),
                    after.join(", ")
                )
            }
        );
    }
    if unverified.1 > 0 && (no_crc || parts > 0) {
        eprintln!(
            "warning: {} messages in {} blocks read without a CRC check{}",
            unverified.1,
            unverified.0,
            if no_crc { " (--no-crc)" } else { "" }
        );
    }
}

fn print_summary(m: &Monitor, c: &Counts, damage: &[FileDamage], read_error: Option<&str>) {
    let s = m.summary();
    println!(
        "replayed {} messages ({} of other types), {} acceleration blocks accepted, sensors: {}",
        c.messages,
        c.other,
        s.blocks,
        m.config().sensors.join(", ")
    );
    for d in damage {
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
    if let Some(e) = read_error {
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
fn republish_all(
    a: &ReplayArgs,
    written: &[(String, symtrack::msgs::TypeInfo, u64, u64, Vec<u8>)],
    rate: f64,
) -> CliResult<String> {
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
fn republish_all(
    _a: &ReplayArgs,
    _written: &[(String, symtrack::msgs::TypeInfo, u64, u64, Vec<u8>)],
    _rate: f64,
) -> CliResult<String> {
    Err(CliError::Usage(
        "replay --rate: this symtrack was built without the `node` feature (no DDS)".into(),
    ))
}

/// A monitor that cannot be built from the parameter file is a usage error (exit 2).
fn monitor_error(e: symtrack::monitor::MonitorError) -> CliError {
    CliError::Usage(format!("replay: {e}"))
}
