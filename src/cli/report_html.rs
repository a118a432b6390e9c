//! `replay --html`: one self-contained HTML page (no script, no network, no external asset)
//! with a summary across passages — verdict timeline, per-band deviation over time, bad-input
//! counts, final diagnostics, damaged input — and per passage its verdict, sensors, the
//! measured vs predicted spectra (inline SVG of the `--plot` panels, flagged bands shaded)
//! and the band table with the acceptance bounds.
//!
//! Every number shown carries its exact value in a `data-value` attribute, written as
//! serde_json writes it in the `--report` JSON (same structs, same formatter), so the page can
//! be checked against the JSON; the cell text is that value rounded for reading.

use super::plot::{Highlight, Panel, PlotOptions, Series, render_svg};
use std::fmt::Write as _;
use std::path::Path;
use symtrack::bag::FileDamage;
use symtrack::monitor::{Monitor, PassageResult, SensorResult};
use symtrack::msgs::DiagnosticStatus;
use symtrack::spectra::{BandDeviation, DeviationFlag, Severity};

/// Renders the report and writes it to `path`.
pub fn write(
    path: &Path,
    inputs: &[String],
    monitor: &Monitor,
    damage: &[FileDamage],
) -> Result<(), String> {
    let html = render(inputs, monitor, damage)?;
    std::fs::write(path, html).map_err(|e| format!("writing --html {}: {e}", path.display()))
}

/// The whole page.
pub fn render(
    inputs: &[String],
    monitor: &Monitor,
    damage: &[FileDamage],
) -> Result<String, String> {
    let results = monitor.results();
    let mut h = String::with_capacity(64 * 1024 * (1 + results.len()));
    h.push_str(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>symtrack replay report</title>\n",
    );
    h.push_str(STYLE);
    h.push_str("</head>\n<body>\n<h1>symtrack replay report</h1>\n");
    let _ = writeln!(
        h,
        "<p class=\"inputs\">Inputs: {}</p>",
        inputs.iter().map(|i| esc(i)).collect::<Vec<_>>().join(", ")
    );
    summary(&mut h, monitor, damage);
    if !results.is_empty() {
        h.push_str("<nav><h2>Passages</h2><ol>");
        for r in results {
            let _ = write!(
                h,
                "<li><a href=\"#{}\">{}</a> <span class=\"v-{}\">{}</span></li>",
                anchor(&r.passage_id),
                esc(&r.passage_id),
                r.verdict.name(),
                r.verdict.name()
            );
        }
        h.push_str("</ol></nav>\n");
    }
    for r in results {
        passage(&mut h, r)?;
    }
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

const STYLE: &str = "<style>\n\
body{font-family:sans-serif;margin:1.5em;color:#222;max-width:1100px}\n\
table{border-collapse:collapse;margin:.5em 0 1em}\n\
td,th{border:1px solid #bbb;padding:2px 6px;text-align:right;font-size:13px}\n\
th{background:#eee}td.t{text-align:left}\n\
svg{max-width:100%;height:auto}\n\
.v-ok{color:#2a7d2a;font-weight:bold}.v-warn{color:#b36b00;font-weight:bold}\n\
.v-error{color:#c0262d;font-weight:bold}\n\
tr.flag-low td,tr.flag-high td{background:#ffe3c4}tr.sev-error td{background:#ffc9c9}\n\
section.passage{border-top:2px solid #888;margin-top:2em}\n\
</style>\n";

/// HTML-escapes text (passage, train and sensor ids come from the bags: hostile input).
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '&' => o.push_str("&amp;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c if c.is_control() => o.push('\u{fffd}'),
            c => o.push(c),
        }
    }
    o
}

/// A fragment id for a passage: `passage-` and the id's hex bytes (unique, always valid).
fn anchor(id: &str) -> String {
    let mut a = String::from("passage-");
    for b in id.bytes() {
        let _ = write!(a, "{b:02x}");
    }
    a
}

/// The value as the JSON report writes it (`null` when not finite).
fn json_num(v: f64) -> String {
    serde_json::to_string(&v).unwrap_or_else(|_| "null".into())
}

/// A numeric cell: exact value in `data-value`, `text` shown.
fn num_cell(key: &str, v: Option<f64>, text: impl Fn(f64) -> String) -> String {
    match v.filter(|v| v.is_finite()) {
        Some(v) => format!(
            "<td data-key=\"{key}\" data-value=\"{}\">{}</td>",
            json_num(v),
            text(v)
        ),
        None => format!("<td data-key=\"{key}\" data-value=\"null\">–</td>"),
    }
}

fn sci(v: f64) -> String {
    format!("{v:.3e}")
}

fn hz(v: f64) -> String {
    format!("{v:.1}")
}

fn db(v: f64) -> String {
    format!("{v:+.2}")
}

fn flag_name(f: DeviationFlag) -> String {
    serde_json::to_value(f)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// UTC time of `ns` since the epoch, `YYYY-mm-dd HH:MM:SS.mmm`.
fn utc(ns: i64) -> String {
    let secs = ns.div_euclid(1_000_000_000);
    let ms = ns.rem_euclid(1_000_000_000) / 1_000_000;
    let days = secs.div_euclid(86_400);
    let sod = secs.rem_euclid(86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}.{ms:03}",
        sod / 3600,
        sod % 3600 / 60,
        sod % 60
    )
}

fn summary(h: &mut String, m: &Monitor, damage: &[FileDamage]) {
    let s = m.summary();
    h.push_str("<section id=\"summary\">\n<h2>Summary</h2>\n<table id=\"totals\">");
    for (k, v) in [
        ("events", s.events),
        ("blocks", s.blocks),
        ("passages_received", s.passages_received),
        ("passages_evaluated", s.passages_evaluated),
    ] {
        let _ = write!(
            h,
            "<tr><th>{}</th><td data-key=\"{k}\" data-value=\"{v}\">{v}</td></tr>",
            k.replace('_', " ")
        );
    }
    h.push_str("</table>\n<h3>Verdicts</h3>\n<table id=\"verdicts\"><tr><th>verdict</th><th>passages</th></tr>");
    for (k, v) in &s.verdicts {
        let _ = write!(
            h,
            "<tr><td class=\"t v-{0}\">{0}</td><td data-key=\"{0}\" data-value=\"{v}\">{v}</td></tr>",
            esc(k)
        );
    }
    h.push_str("</table>\n");
    let results = m.results();
    if !results.is_empty() {
        h.push_str("<h3>Verdict timeline</h3>\n");
        h.push_str(&timeline_svg(results));
        h.push_str("<h3>Per-band deviation over time</h3>\n");
        h.push_str(
            "<p>Measured/predicted per 1/3-octave band (dB) of each sensor, passages in time \
             order; blue below, red above the prediction, outlined cells flagged, grey not tested.</p>\n",
        );
        for sensor in &m.config().sensors {
            h.push_str(&deviation_svg(results, sensor));
        }
    }
    h.push_str(
        "<h3>Bad input</h3>\n<table id=\"bad-input\"><tr><th>cause</th><th>messages</th></tr>",
    );
    if s.bad.is_empty() {
        h.push_str("<tr><td class=\"t\" colspan=\"2\">none</td></tr>");
    }
    for (k, v) in &s.bad {
        let _ = write!(
            h,
            "<tr><td class=\"t\">{0}</td><td data-key=\"{0}\" data-value=\"{v}\">{v}</td></tr>",
            esc(k)
        );
    }
    h.push_str(
        "</table>\n<h3>Diagnostics at the end of the replay</h3>\n<table id=\"diagnostics\">\
                <tr><th>level</th><th>name</th><th>message</th><th>values</th></tr>",
    );
    for st in &m.diagnostics().status {
        let level = match st.level {
            DiagnosticStatus::OK => "ok",
            DiagnosticStatus::WARN => "warn",
            DiagnosticStatus::ERROR => "error",
            DiagnosticStatus::STALE => "stale",
            _ => "unknown",
        };
        let values: Vec<String> = st
            .values
            .iter()
            .map(|kv| format!("{}={}", esc(&kv.key), esc(&kv.value)))
            .collect();
        let _ = write!(
            h,
            "<tr><td class=\"t\">{level}</td><td class=\"t\">{}</td><td class=\"t\">{}</td><td class=\"t\">{}</td></tr>",
            esc(&st.name),
            esc(&st.message),
            values.join(", ")
        );
    }
    h.push_str("</table>\n");
    let parts: usize = damage.iter().map(|d| d.parts.len()).sum();
    let _ = write!(
        h,
        "<h3>Damaged input</h3>\n<table id=\"damage\"><tr><th>file</th><th>offset</th><th>length</th><th>what</th><th>messages lost (at least)</th></tr>"
    );
    if parts == 0 {
        h.push_str("<tr><td class=\"t\" colspan=\"5\">none</td></tr>");
    }
    for d in damage {
        for p in &d.parts {
            let _ = write!(
                h,
                "<tr><td class=\"t\">{}</td><td>{}</td><td>{}</td><td class=\"t\">{}</td><td>{}</td></tr>",
                esc(&d.path.display().to_string()),
                p.offset,
                p.length.map_or("?".to_string(), |l| l.to_string()),
                esc(&p.what.to_string()),
                p.lost.at_least
            );
        }
    }
    h.push_str("</table>\n</section>\n");
}

fn verdict_fill(v: Severity) -> &'static str {
    match v {
        Severity::Ok => "#3a9a3a",
        Severity::Warn => "#f0a020",
        Severity::Error => "#d03030",
    }
}

/// One square per passage in evaluation order, coloured by verdict, hover text id and time.
fn timeline_svg(results: &[PassageResult]) -> String {
    const W: usize = 18;
    let width = (results.len() * W + 20).max(420);
    let mut s = format!(
        "<svg id=\"verdict-timeline\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"46\" viewBox=\"0 0 {width} 46\">"
    );
    for (i, r) in results.iter().enumerate() {
        let _ = write!(
            s,
            "<rect class=\"passage-verdict\" data-passage-id=\"{}\" data-verdict=\"{}\" x=\"{}\" y=\"4\" width=\"{}\" height=\"24\" fill=\"{}\"><title>{} {} {}</title></rect>",
            esc(&r.passage_id),
            r.verdict.name(),
            10 + i * W,
            W - 3,
            verdict_fill(r.verdict),
            esc(&r.passage_id),
            utc(r.start_ns),
            r.verdict.name()
        );
    }
    if let (Some(a), Some(b)) = (results.first(), results.last()) {
        let _ = write!(
            s,
            "<text x=\"10\" y=\"42\" font-size=\"11\" font-family=\"sans-serif\">{}</text><text x=\"{}\" y=\"42\" font-size=\"11\" font-family=\"sans-serif\" text-anchor=\"end\">{}</text>",
            utc(a.start_ns),
            width - 10,
            utc(b.start_ns)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// Colour of a deviation (dB): blue below, white at 0, red above, saturating at ±12 dB.
fn deviation_fill(ratio_db: f64) -> String {
    let t = (ratio_db / 12.0).clamp(-1.0, 1.0);
    let (r, g, b) = if t >= 0.0 {
        (255.0, 255.0 * (1.0 - t), 255.0 * (1.0 - t))
    } else {
        (255.0 * (1.0 + t), 255.0 * (1.0 + t), 255.0)
    };
    format!("#{:02x}{:02x}{:02x}", r as u8, g as u8, b as u8)
}

/// Heat map of one sensor: rows the bands (low frequency at the bottom), columns the passages.
fn deviation_svg(results: &[PassageResult], sensor: &str) -> String {
    // Band labels in order of band centre over every passage of the sensor.
    let mut bands: Vec<(f64, String)> = Vec::new();
    for r in results {
        for s in r.sensors.iter().filter(|s| s.sensor_id == sensor) {
            for (c, l) in s.band_centre_hz.iter().zip(&s.band_label) {
                if !bands.iter().any(|(_, b)| b == l) {
                    bands.push((*c, l.clone()));
                }
            }
        }
    }
    if bands.is_empty() {
        return String::new();
    }
    bands.sort_by(|a, b| a.0.total_cmp(&b.0));
    const CW: usize = 18;
    const RH: usize = 10;
    let (left, top) = (50, 20);
    let width = left + results.len() * CW + 10;
    let height = top + bands.len() * RH + 10;
    let mut s = format!(
        "<svg class=\"band-deviation\" data-sensor-id=\"{}\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" font-family=\"sans-serif\" font-size=\"9\"><text x=\"0\" y=\"12\" font-size=\"12\">{}</text>",
        esc(sensor),
        esc(sensor)
    );
    for (k, (_, label)) in bands.iter().enumerate() {
        let y = top + (bands.len() - 1 - k) * RH;
        if k % 3 == 0 {
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{} Hz</text>",
                left - 4,
                y + RH - 1,
                esc(label)
            );
        }
    }
    for (i, r) in results.iter().enumerate() {
        let Some(sr) = r.sensors.iter().find(|s| s.sensor_id == sensor) else {
            continue;
        };
        for (j, label) in sr.band_label.iter().enumerate() {
            let Some(k) = bands.iter().position(|(_, l)| l == label) else {
                continue;
            };
            let y = top + (bands.len() - 1 - k) * RH;
            let x = left + i * CW;
            let ratio = sr
                .ratio_db
                .get(j)
                .copied()
                .flatten()
                .filter(|v| v.is_finite());
            let flag = sr.flag.get(j).copied().unwrap_or(DeviationFlag::Excluded);
            let tested = !matches!(flag, DeviationFlag::Excluded | DeviationFlag::Unresolved);
            let fill = match ratio {
                Some(v) if tested => deviation_fill(v),
                _ => "#dddddd".to_string(),
            };
            let stroke = if matches!(flag, DeviationFlag::Low | DeviationFlag::High) {
                " stroke=\"#000\" stroke-width=\"1.5\""
            } else {
                ""
            };
            let _ = write!(
                s,
                "<rect class=\"cell\" data-passage-id=\"{}\" data-band=\"{}\" data-value=\"{}\" data-flag=\"{}\" x=\"{x}\" y=\"{y}\" width=\"{}\" height=\"{}\" fill=\"{fill}\"{stroke}><title>{} {} Hz: {}</title></rect>",
                esc(&r.passage_id),
                esc(label),
                ratio.map_or("null".into(), json_num),
                flag_name(flag),
                CW - 1,
                RH - 1,
                esc(&r.passage_id),
                esc(label),
                ratio.map_or("not tested".into(), |v| format!(
                    "{} dB {}",
                    db(v),
                    flag_name(flag)
                ))
            );
        }
    }
    s.push_str("</svg>\n");
    s
}

fn passage(h: &mut String, r: &PassageResult) -> Result<(), String> {
    let _ = write!(
        h,
        "<section class=\"passage\" id=\"{}\" data-passage-id=\"{}\">\n<h2>Passage {} — <span class=\"verdict v-{}\">{}</span></h2>\n",
        anchor(&r.passage_id),
        esc(&r.passage_id),
        esc(&r.passage_id),
        r.verdict.name(),
        r.verdict.name()
    );
    h.push_str("<table class=\"passage-info\">");
    let row = |h: &mut String, k: &str, cell: String| {
        let _ = write!(h, "<tr><th>{}</th>{cell}</tr>", k.replace('_', " "));
    };
    row(
        h,
        "train_id",
        format!("<td class=\"t\">{}</td>", esc(&r.train_id)),
    );
    row(
        h,
        "speed_mps",
        num_cell("speed_mps", Some(r.speed_mps), |v| format!("{v:.2}")),
    );
    row(
        h,
        "start",
        format!(
            "<td class=\"t\" data-key=\"start_ns\" data-value=\"{}\">{} UTC</td>",
            r.start_ns,
            utc(r.start_ns)
        ),
    );
    row(
        h,
        "end",
        format!(
            "<td class=\"t\" data-key=\"end_ns\" data-value=\"{}\">{} UTC</td>",
            r.end_ns,
            utc(r.end_ns)
        ),
    );
    row(
        h,
        "generator",
        format!(
            "<td class=\"t\">{}</td>",
            if r.track.generator {
                "installed"
            } else {
                "not installed"
            }
        ),
    );
    row(
        h,
        "bands_tested",
        format!(
            "<td data-key=\"n_tested\" data-value=\"{0}\">{0}</td>",
            r.report.n_tested
        ),
    );
    row(
        h,
        "bands_flagged",
        format!(
            "<td data-key=\"n_flagged\" data-value=\"{0}\">{0}</td>",
            r.report.n_flagged
        ),
    );
    row(
        h,
        "sensors",
        format!(
            "<td class=\"t\">{}</td>",
            r.sensors
                .iter()
                .map(|s| esc(&s.sensor_id))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    if !r.missing_sensors.is_empty() {
        row(
            h,
            "missing_sensors",
            format!(
                "<td class=\"t missing\">{}</td>",
                r.missing_sensors
                    .iter()
                    .map(|s| esc(s))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        );
    }
    h.push_str("</table>\n");
    if !r.report.persistent.is_empty() {
        h.push_str("<p class=\"persistent\">Persistent deviations: ");
        let p: Vec<String> = r
            .report
            .persistent
            .iter()
            .map(|p| {
                format!(
                    "{} {} Hz flagged in {} of {}",
                    esc(&p.channel),
                    esc(&p.label),
                    p.flagged_in,
                    p.window
                )
            })
            .collect();
        h.push_str(&p.join("; "));
        h.push_str("</p>\n");
    }
    if let Some(id) = &r.identification {
        track_state(h, id);
    }
    for s in &r.sensors {
        let channel = r.report.channels.iter().find(|c| c.channel == s.sensor_id);
        let _ = write!(
            h,
            "<div class=\"sensor\" data-sensor-id=\"{}\">\n<h3>Sensor {} — <span class=\"verdict v-{}\">{}</span> ({} of {} bands flagged; {} samples at {} Hz)</h3>\n",
            esc(&s.sensor_id),
            esc(&s.sensor_id),
            s.verdict.name(),
            s.verdict.name(),
            s.n_flagged,
            s.n_tested,
            s.samples,
            s.sample_rate_hz
        );
        let svg = render_svg(&[sensor_panel(r, s)], &PlotOptions::default())
            .map_err(|e| format!("plot of {} {}: {e}", r.passage_id, s.sensor_id))?;
        h.push_str(strip_xml_declaration(&svg));
        h.push('\n');
        band_table(h, s, channel.map(|c| c.bands.as_slice()).unwrap_or(&[]));
        h.push_str("</div>\n");
    }
    h.push_str("</section>\n");
    Ok(())
}

/// The passage's identified track state: the decision (`data-decision` CHANGED, AS_DECLARED
/// or NOT_IDENTIFIED) and the estimates with their intervals and the test.
fn track_state(h: &mut String, id: &symtrack::monitor::identify::PassageIdentification) {
    let decision = match &id.fit {
        Some(f) if f.glrt.changed => "CHANGED",
        Some(_) => "AS_DECLARED",
        None => "NOT_IDENTIFIED",
    };
    let _ = write!(
        h,
        "<div class=\"track-state\" data-decision=\"{decision}\">\n<h3>Track state — <span class=\"decision\">{}</span></h3>\n",
        match decision {
            "CHANGED" => "track changed",
            "AS_DECLARED" => "as declared",
            _ => "not identified",
        }
    );
    let Some(f) = &id.fit else {
        let _ = writeln!(
            h,
            "<p class=\"not-identified\">{}</p>\n</div>",
            esc(id.error.as_deref().unwrap_or("no estimate"))
        );
        return;
    };
    h.push_str("<table class=\"track-state\">");
    let row = |h: &mut String, k: &str, cell: String| {
        let _ = write!(h, "<tr><th>{k}</th>{cell}</tr>");
    };
    let (lo, hi) = f.k0_scale_interval;
    row(
        h,
        "pad K0 scale (1)",
        num_cell("k0_scale", Some(f.k0_scale), |v| format!("{v:.4}")),
    );
    row(
        h,
        &format!("{:.0} % interval (1)", f.confidence * 100.0),
        format!(
            "<td data-key=\"k0_scale_interval\" data-value=\"[{},{}]\">{}{lo:.4} – {hi:.4}{}</td>",
            json_num(lo),
            json_num(hi),
            if f.interval_open.0 { "≤ " } else { "" },
            if f.interval_open.1 { " +" } else { "" }
        ),
    );
    row(
        h,
        "pad K0 (N/m)",
        num_cell(
            "pad_k0_n_per_m",
            Some(f.k0_scale * id.declared_k0_n_per_m),
            sci,
        ),
    );
    row(
        h,
        "generator",
        format!(
            "<td class=\"t\" data-key=\"generator_present\" data-value=\"{}\">{}{}</td>",
            f.generator_present,
            if f.generator_present {
                "present"
            } else {
                "absent"
            },
            if f.generator_changed {
                " (changed)"
            } else {
                ""
            }
        ),
    );
    row(
        h,
        "likelihood ratio Λ (1)",
        num_cell("glrt_statistic", Some(f.glrt.statistic), |v| {
            format!("{v:.2}")
        }),
    );
    row(
        h,
        &format!(
            "threshold at {:.1} % false alarms (1)",
            f.glrt.false_alarm_probability * 100.0
        ),
        num_cell("glrt_threshold", Some(f.glrt.threshold), |v| {
            format!("{v:.2}")
        }),
    );
    row(
        h,
        "deviance per bin (1)",
        num_cell("deviance_per_bin", Some(f.deviance_per_bin), |v| {
            format!("{v:.3}")
        }),
    );
    row(
        h,
        "sensors",
        format!(
            "<td class=\"t\">{}</td>",
            id.sensors
                .iter()
                .map(|s| esc(s))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    h.push_str("</table>\n</div>\n");
}

fn strip_xml_declaration(svg: &str) -> &str {
    match svg.strip_prefix("<?xml") {
        Some(rest) => rest.split_once("?>").map_or(svg, |(_, r)| r.trim_start()),
        None => svg,
    }
}

const BAND_COLUMNS: [&str; 11] = [
    "band",
    "centre (Hz)",
    "lower (Hz)",
    "upper (Hz)",
    "measured PSD ((m/s²)²/Hz)",
    "predicted PSD ((m/s²)²/Hz)",
    "ratio (dB)",
    "lower bound (dB)",
    "upper bound (dB)",
    "flag",
    "severity",
];

fn band_table(h: &mut String, s: &SensorResult, bands: &[BandDeviation]) {
    h.push_str("<table class=\"bands\"><tr>");
    for c in BAND_COLUMNS {
        let _ = write!(h, "<th>{c}</th>");
    }
    h.push_str("</tr>\n");
    for i in 0..s.band_label.len() {
        let flag = s.flag.get(i).copied().unwrap_or(DeviationFlag::Excluded);
        let sev = s.severity.get(i).copied().unwrap_or(Severity::Ok);
        let dev = bands.get(i);
        let _ = write!(
            h,
            "<tr class=\"flag-{} sev-{}\"><td class=\"t\" data-key=\"band_label\">{}</td>",
            flag_name(flag),
            sev.name(),
            esc(&s.band_label[i])
        );
        let get = |v: &[f64]| v.get(i).copied();
        h.push_str(&num_cell("band_centre_hz", get(&s.band_centre_hz), hz));
        h.push_str(&num_cell("band_lower_hz", get(&s.band_lower_hz), hz));
        h.push_str(&num_cell("band_upper_hz", get(&s.band_upper_hz), hz));
        h.push_str(&num_cell("measured_psd", get(&s.measured_psd), sci));
        h.push_str(&num_cell(
            "predicted_psd",
            s.predicted_psd.get(i).copied().flatten(),
            sci,
        ));
        h.push_str(&num_cell(
            "ratio_db",
            s.ratio_db.get(i).copied().flatten(),
            db,
        ));
        h.push_str(&num_cell("lower_db", dev.and_then(|d| d.lower_db), db));
        h.push_str(&num_cell("upper_db", dev.and_then(|d| d.upper_db), db));
        let _ = writeln!(
            h,
            "<td class=\"t\" data-key=\"flag\">{}</td><td class=\"t v-{1}\" data-key=\"severity\">{1}</td></tr>",
            flag_name(flag),
            sev.name()
        );
    }
    h.push_str("</table>\n");
}

/// The `--plot` panel of one sensor in one passage: Welch PSD, fine prediction, measured and
/// predicted band PSDs, flagged bands shaded (amber warn, red error).
pub fn sensor_panel(r: &PassageResult, s: &SensorResult) -> Panel {
    let keep = |f: &[f64], v: &[f64]| -> (Vec<f64>, Vec<f64>) {
        f.iter()
            .zip(v)
            .filter(|(f, v)| **f > 0.0 && v.is_finite() && **v > 0.0)
            .map(|(a, b)| (*a, *b))
            .unzip()
    };
    let pred: Vec<f64> = s
        .predicted_psd
        .iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect();
    let (wf, wv) = keep(&s.welch_freq_hz, &s.welch_psd);
    let (pf, pv) = keep(&r.predicted_freq_hz, &r.predicted_psd);
    let (mf, mv) = keep(&s.band_centre_hz, &s.measured_psd);
    let (bf, bv) = keep(&s.band_centre_hz, &pred);
    let highlights = s
        .flag
        .iter()
        .zip(&s.severity)
        .enumerate()
        .filter(|(_, (f, _))| matches!(f, DeviationFlag::Low | DeviationFlag::High))
        .filter_map(|(i, (_, sev))| {
            Some(Highlight {
                lower_hz: *s.band_lower_hz.get(i)?,
                upper_hz: *s.band_upper_hz.get(i)?,
                level: u8::from(*sev == Severity::Error),
            })
        })
        .collect();
    let series = |label: &str, freq_hz, values, dashed, color| Series {
        label: label.into(),
        freq_hz,
        values,
        dashed,
        color,
    };
    Panel {
        title: format!(
            "{} {} at {:.1} m/s: {} ({} of {} bands flagged)",
            r.passage_id,
            s.sensor_id,
            r.speed_mps,
            s.verdict.name(),
            s.n_flagged,
            s.n_tested
        ),
        y_label: "PSD ((m/s²)²/Hz)".into(),
        series: vec![
            series("measured (Welch)", wf, wv, false, 5),
            series("predicted", pf, pv, true, 0),
            series("measured 1/3 octave", mf, mv, false, 1),
            series("predicted 1/3 octave", bf, bv, false, 2),
        ],
        highlights,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hostile ids cannot break out of text or attributes.
    #[test]
    fn ids_are_escaped() {
        assert_eq!(
            esc("<a href='x'>&\"</a>"),
            "&lt;a href=&#39;x&#39;&gt;&amp;&quot;&lt;/a&gt;"
        );
        assert_eq!(anchor("p 1<"), "passage-7020313c");
    }

    /// Known instants (independent: the dates of these Unix times are standard reference
    /// values): the epoch, 2000-03-01 (leap-year day after Feb 29) and 2026-12-15 05:02:24.
    #[test]
    fn utc_formats_civil_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00:00.000");
        assert_eq!(utc(951_868_800_000_000_000), "2000-03-01 00:00:00.000");
        assert_eq!(utc(1_797_310_944_123_000_000), "2026-12-15 05:02:24.123");
    }
}
