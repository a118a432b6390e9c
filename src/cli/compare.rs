//! `symtrack compare`: the paper-reproduction table (docs/model.md, "Reproduction of the headline results") — each headline number
//! of the seed paper beside ours, generator off and on, printed as Markdown.

use super::{CliError, CliResult, runtime};
use std::fmt::Write;
use std::path::Path;
use symtrack::config;
use symtrack::model::modes::natural_frequencies;
use symtrack::predict::Prediction;

struct Row {
    id: &'static str,
    quantity: &'static str,
    paper: Option<f64>,
    paper_text: &'static str,
    ours: Option<f64>,
    ours_text: String,
    unit: &'static str,
    assumed: &'static str,
}

fn pct(a: f64, b: f64) -> f64 {
    100.0 * (a - b) / b
}

pub fn run(params: &Path, set: &[String], json: bool) -> CliResult<()> {
    let with = |g: bool| {
        let mut o = set.to_vec();
        o.push(format!("track.generator.enabled={g}"));
        config::load(params, &o).map_err(CliError::Config)
    };
    let (off, on) = (with(false)?, with(true)?);
    let (ioff, ion) = (off.build(None), on.build(None));
    let m_off =
        natural_frequencies(&ioff.track, &ioff.modes).map_err(runtime("natural frequencies"))?;
    let m_on =
        natural_frequencies(&ion.track, &ion.modes).map_err(runtime("natural frequencies"))?;
    let p_off = off.predict().map_err(runtime("prediction"))?;
    let p_on = on.predict().map_err(runtime("prediction"))?;
    let rows = rows(&m_off, &m_on, &p_off, &p_on);
    if json {
        let v: Vec<_> = rows
            .iter()
            .map(|r| {
                serde_json::json!({"id": r.id, "quantity": r.quantity, "unit": r.unit, "paper": r.paper,
                    "paper_text": r.paper_text, "symtrack": r.ours, "symtrack_text": r.ours_text,
                    "difference_percent": r.paper.zip(r.ours).map(|(p, o)| pct(o, p)), "depends_on_assumed": r.assumed})
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({"schema": "symtrack.compare/1", "rows": v})
        );
        return Ok(());
    }
    print!("{}", markdown(&rows, &p_off));
    Ok(())
}

fn rows(
    m_off: &symtrack::model::modes::ModesResult,
    m_on: &symtrack::model::modes::ModesResult,
    p_off: &Prediction,
    p_on: &Prediction,
) -> Vec<Row> {
    let num = |id, quantity, paper: f64, ours: f64, unit, assumed| Row {
        id,
        quantity,
        paper: Some(paper),
        paper_text: "",
        ours: Some(ours),
        ours_text: String::new(),
        unit,
        assumed,
    };
    let rail = "rail_contact1_accel";
    let wheel = "wheelset1_accel";
    let nan = symtrack::predict::Peak {
        frequency_hz: f64::NAN,
        psd: f64::NAN,
    };
    let pk = |p: &Prediction, n: &str, lo: f64, hi: f64| p.max_in(n, lo, hi).unwrap_or(nan);
    let (w0, w1) = (pk(p_off, wheel, 10.0, 200.0), pk(p_on, wheel, 10.0, 200.0));
    let (a0, a1) = (pk(p_off, rail, 10.0, 200.0), pk(p_on, rail, 10.0, 200.0));
    let (b0, b1) = (
        pk(p_off, rail, 300.0, 1200.0),
        pk(p_on, rail, 300.0, 1200.0),
    );
    let vehicle_change = ["car_body_bounce_accel", "bogie1_bounce_accel"]
        .iter()
        .map(|n| {
            let (x, y) = (
                pk(p_off, n, 0.0, f64::INFINITY),
                pk(p_on, n, 0.0, f64::INFINITY),
            );
            pct(y.psd, x.psd).abs()
        })
        .fold(0.0, f64::max);
    let below_200 = p_off
        .frequency_hz
        .iter()
        .enumerate()
        .filter(|(_, f)| **f < 200.0)
        .map(|(i, _)| {
            pct(
                p_on.psd_of(rail).unwrap()[i],
                p_off.psd_of(rail).unwrap()[i],
            )
            .abs()
        })
        .fold(0.0, f64::max);
    let d1 = m_off.frequency_dependent_hz[0] - m_on.frequency_dependent_hz[0];
    let dn = m_off
        .frequency_dependent_hz
        .last()
        .copied()
        .unwrap_or(f64::NAN)
        - m_on
            .frequency_dependent_hz
            .last()
            .copied()
            .unwrap_or(f64::NAN);
    let spacing = "support spacing (calibrated), rail mass";
    let dynamic = "pad damping c, k_h, vehicle data, spacing, speed, extrapolated AAR spectrum";
    vec![
        num(
            "1",
            "rail natural frequency, constant pad stiffness",
            124.9,
            m_off.constant_hz[0],
            "Hz",
            spacing,
        ),
        num(
            "2",
            "rail natural frequency, frequency-dependent pad",
            158.7,
            m_off.frequency_dependent_hz[0],
            "Hz",
            "f0 = 4 Hz (paper: 3–5 Hz)",
        ),
        num(
            "3",
            "measured first rail resonance (hammer test) vs model #2",
            160.9,
            m_off.frequency_dependent_hz[0],
            "Hz",
            "f0",
        ),
        num(
            "4",
            "constant-stiffness error vs test (160.9 Hz − #1)",
            36.0,
            160.9 - m_off.constant_hz[0],
            "Hz",
            spacing,
        ),
        num(
            "5",
            "first rail frequency with generator, K(f)",
            142.1,
            m_on.frequency_dependent_hz[0],
            "Hz",
            "Δm/m only (generator data stated)",
        ),
        Row {
            id: "6",
            quantity: "generator-induced drop grows with mode order (mode 1 → last)",
            paper: None,
            paper_text: "grows (Fig. 7b)",
            ours: None,
            ours_text: format!("{d1:.1} → {dn:.1} Hz"),
            unit: "Hz",
            assumed: "rail length and end conditions (40 spans, free overhang)",
        },
        Row {
            id: "7",
            quantity: "car body / bogie acceleration PSD peak change with generator",
            paper: None,
            paper_text: "nearly the same",
            ours: Some(vehicle_change),
            ours_text: format!("max {vehicle_change:.3} %"),
            unit: "%",
            assumed: "vehicle data",
        },
        num(
            "8a",
            "wheelset acceleration PSD peak frequency",
            38.2,
            w0.frequency_hz,
            "Hz",
            dynamic,
        ),
        num(
            "8b",
            "wheelset peak PSD, normal track",
            1.031,
            w0.psd,
            "(m/s²)²/Hz",
            dynamic,
        ),
        num(
            "8c",
            "wheelset peak PSD, with generator",
            0.984,
            w1.psd,
            "(m/s²)²/Hz",
            dynamic,
        ),
        num(
            "8d",
            "wheelset peak change with generator",
            -4.56,
            pct(w1.psd, w0.psd),
            "%",
            dynamic,
        ),
        num(
            "9a",
            "rail acceleration peak A frequency",
            41.6,
            a0.frequency_hz,
            "Hz",
            dynamic,
        ),
        num(
            "9b",
            "rail peak A PSD, normal track",
            0.815,
            a0.psd,
            "(m/s²)²/Hz",
            dynamic,
        ),
        num(
            "9c",
            "rail peak A PSD, with generator",
            0.777,
            a1.psd,
            "(m/s²)²/Hz",
            dynamic,
        ),
        num(
            "9d",
            "rail peak A change with generator",
            -4.66,
            pct(a1.psd, a0.psd),
            "%",
            dynamic,
        ),
        num(
            "10a",
            "rail acceleration peak B frequency, normal track",
            730.2,
            b0.frequency_hz,
            "Hz",
            dynamic,
        ),
        num(
            "10b",
            "rail peak B frequency, with generator",
            676.2,
            b1.frequency_hz,
            "Hz",
            dynamic,
        ),
        num(
            "10c",
            "rail peak B PSD, normal track",
            0.720,
            b0.psd,
            "(m/s²)²/Hz",
            dynamic,
        ),
        num(
            "10d",
            "rail peak B PSD, with generator",
            0.844,
            b1.psd,
            "(m/s²)²/Hz",
            dynamic,
        ),
        num(
            "10e",
            "rail peak B change with generator",
            17.2,
            pct(b1.psd, b0.psd),
            "%",
            dynamic,
        ),
        num(
            "10f",
            "rail peak B frequency ratio (generator / normal)",
            676.2 / 730.2,
            b1.frequency_hz / b0.frequency_hz,
            "—",
            "k_h, spacing, wheel positions",
        ),
        Row {
            id: "11",
            quantity: "rail PSD below 200 Hz changed by the generator",
            paper: None,
            paper_text: "unaffected",
            ours: Some(below_200),
            ours_text: format!("max {below_200:.1} %"),
            unit: "%",
            assumed: dynamic,
        },
    ]
}

fn fmt(v: f64) -> String {
    if !v.is_finite() {
        "—".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.1}")
    } else if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

fn markdown(rows: &[Row], p: &Prediction) -> String {
    let mut s = String::new();
    let f = &p.frequency_hz;
    let _ = writeln!(
        s,
        "Paper reproduction ({:.2} m/s, {} track, {} frequencies {}–{} Hz, rail output at wheel 1's contact)\n",
        p.speed_mps,
        p.track_method,
        f.len(),
        f[0],
        f[f.len() - 1]
    );
    let _ = writeln!(
        s,
        "| # | quantity | unit | paper | symtrack | difference | depends on assumed values |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for r in rows {
        let paper = r.paper.map(fmt).unwrap_or_else(|| r.paper_text.to_string());
        let ours = if r.ours_text.is_empty() {
            r.ours.map(fmt).unwrap_or_default()
        } else {
            r.ours_text.clone()
        };
        let diff = match (r.paper, r.ours) {
            (Some(p), Some(o)) if r.unit == "%" => format!("{:+.2} points", o - p),
            (Some(p), Some(o)) => format!("{:+.1} %", pct(o, p)),
            _ => "qualitative".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.id, r.quantity, r.unit, paper, ours, diff, r.assumed
        );
    }
    s
}
