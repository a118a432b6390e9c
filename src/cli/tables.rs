//! Plain-text tables printed by the subcommands.

use std::fmt::Write;
use std::path::PathBuf;
use symtrack::model::modes::ModesResult;
use symtrack::predict::EngineInputs;
use symtrack::predict::{Prediction, RESPONSES};

fn peak_cell(p: Option<&symtrack::predict::Peak>) -> String {
    match p {
        Some(p) => format!("{:>8.2} Hz {:>9.3e}", p.frequency_hz, p.psd),
        None => format!("{:>21}", "—"),
    }
}

/// Peaks and RMS of every output, then band RMS of rail and wheelset.
pub fn prediction_table(p: &Prediction) -> String {
    let mut s = String::new();
    let f = &p.frequency_hz;
    let _ = writeln!(
        s,
        "symtrack predict: {:.3} m/s ({:.1} km/h), generator {}, {} track, k_h = {:.4e} N/m, {} frequencies {}–{} Hz",
        p.speed_mps,
        p.speed_mps * 3.6,
        if p.generator { "on" } else { "off" },
        p.track_method,
        p.hertz_stiffness_n_per_m,
        f.len(),
        f[0],
        f[f.len() - 1]
    );
    let _ = writeln!(
        s,
        "\n{:<24} {:<15} {:>21} {:>21} {:>11}",
        "response", "PSD unit", "highest peak", "second peak", "rms"
    );
    for o in &RESPONSES {
        let peaks = p.peaks.get(o.name).map(Vec::as_slice).unwrap_or(&[]);
        let rms = p.rms.get(o.name).copied().unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "{:<24} {:<15} {} {} {:>11.4e}",
            o.name,
            o.unit,
            peak_cell(peaks.first()),
            peak_cell(peaks.get(1)),
            rms
        );
    }
    let _ = writeln!(
        s,
        "\n(rms: m/s², rad/s² or N over the whole grid)\n\n1/3-octave band RMS (m/s²)"
    );
    let cols = [
        "rail_contact1_accel",
        "rail_sensor_accel",
        "wheelset1_accel",
        "car_body_bounce_accel",
    ];
    let _ = write!(s, "{:>7} {:>9}", "band", "centre Hz");
    for c in cols {
        let _ = write!(s, " {:>22}", c);
    }
    let _ = writeln!(s);
    let b = &p.bands;
    for i in 0..b.center_hz.len() {
        let _ = write!(s, "{:>7} {:>9.2}", b.label[i], b.center_hz[i]);
        for c in cols {
            let v = b.rms.get(c).map_or(f64::NAN, |r| r[i]);
            let _ = write!(s, " {:>22.4e}", v);
        }
        let _ = writeln!(s);
    }
    s
}

/// One line per speed of a sweep.
pub fn sweep_table(rows: &[(PathBuf, Prediction)]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>9} {:>26} {:>26} {:>26} {:>12}  file",
        "speed m/s",
        "wheelset1 peak (Hz, PSD)",
        "rail peak <200 Hz",
        "rail peak >300 Hz",
        "rail rms"
    );
    for (path, p) in rows {
        let cell = |name: &str, lo: f64, hi: f64| match p.max_in(name, lo, hi) {
            Some(k) => format!("{:>9.2} Hz {:>12.4e}", k.frequency_hz, k.psd),
            None => format!("{:>26}", "—"),
        };
        let _ = writeln!(
            s,
            "{:>9.3} {} {} {} {:>12.4e}  {}",
            p.speed_mps,
            cell("wheelset1_accel", 0.0, f64::INFINITY),
            cell("rail_contact1_accel", 0.0, 200.0),
            cell("rail_contact1_accel", 300.0, f64::INFINITY),
            p.rms
                .get("rail_contact1_accel")
                .copied()
                .unwrap_or(f64::NAN),
            path.display()
        );
    }
    s
}

pub fn modes_table(r: &ModesResult, inputs: &EngineInputs) -> String {
    let mut s = String::new();
    let m = &inputs.modes;
    let _ = writeln!(
        s,
        "symtrack modes: finite rail of {} spans × {} elements, {:?} ends, generator {}, fixed-point tolerance {} Hz",
        m.spans,
        m.elements_per_span,
        m.boundary,
        if inputs.track.generator.is_some() {
            "on"
        } else {
            "off"
        },
        m.tolerance_hz
    );
    let _ = writeln!(
        s,
        "\n{:>5} {:>16} {:>18} {:>11}",
        "mode", "constant K0 (Hz)", "K(f) fixed pt (Hz)", "iterations"
    );
    for i in 0..r.constant_hz.len() {
        let _ = writeln!(
            s,
            "{:>5} {:>16.2} {:>18.2} {:>11}",
            i + 1,
            r.constant_hz[i],
            r.frequency_dependent_hz[i],
            r.iterations[i]
        );
    }
    let _ = writeln!(
        s,
        "\nclosed forms: uniform mode √(K0/(m l))/2π = {:.2} Hz, its K(f) fixed point = {:.2} Hz, pinned–pinned = {:.1} Hz",
        r.uniform_mode_hz, r.uniform_mode_fixed_point_hz, r.pinned_pinned_hz
    );
    if let Some(sl) = &inputs.track.sleeper {
        let _ = writeln!(
            s,
            "sleeper layer: one {:.1} kg sleeper DOF per rail seat on {:.3e} N/m (pad K(f) between rail and sleeper)",
            sl.mass_kg, sl.foundation_stiffness_n_per_m
        );
    }
    s
}
