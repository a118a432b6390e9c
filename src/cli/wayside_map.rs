//! Spectrogram-style plot of the evolutionary PSD of a wayside prediction: time × frequency
//! (log axis), colour = 10 log10 PSD over a 60 dB range.

use plotters::prelude::*;
use std::path::Path;
use symtrack::predict::wayside::WaysidePrediction;

/// Draws the map into `path` (.svg or .png).
pub fn plot_map(path: &Path, p: &WaysidePrediction) -> Result<(), String> {
    let is_png = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if is_png {
        let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
        draw(root, p)
    } else {
        let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
        draw(root, p)
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    p: &WaysidePrediction,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("plot: {e}");
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let m = &p.evolutionary;
    let (nt, nf) = (m.time_s.len(), m.freq_hz.len());
    if nt < 2 || nf < 2 {
        return Err("plot: empty evolutionary map".into());
    }
    let fmin = m.freq_hz.iter().copied().find(|f| *f > 0.0).unwrap_or(1.0);
    let fmax = m.freq_hz[nf - 1];
    let peak = m.psd.iter().copied().fold(0.0, f64::max);
    if !(peak > 0.0) {
        return Err("plot: the evolutionary PSD is zero".into());
    }
    let top = 10.0 * peak.log10();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Evolutionary PSD at sensor {} (dB re peak, 60 dB range)",
                p.sensor.id
            ),
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(m.time_s[0]..m.time_s[nt - 1], (fmin..fmax).log_scale())
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("time relative to wheel 1 over the sensor (s)")
        .y_desc("frequency (Hz)")
        .draw()
        .map_err(|e| err(&e))?;
    let fstep = nf.div_ceil(300).max(1);
    let tstep = nt.div_ceil(400).max(1);
    let mut cells = Vec::new();
    for fi in (0..nf - fstep).step_by(fstep) {
        let (f0, f1) = (m.freq_hz[fi].max(fmin), m.freq_hz[fi + fstep]);
        let row = m.at_frequency(fi);
        for ti in (0..nt - tstep).step_by(tstep) {
            let v = row[ti];
            let level = if v > 0.0 {
                10.0 * v.log10() - top
            } else {
                -60.0
            };
            let x = ((level + 60.0) / 60.0).clamp(0.0, 1.0);
            let c = HSLColor(0.7 * (1.0 - x), 0.9, 0.1 + 0.5 * x);
            cells.push(Rectangle::new(
                [(m.time_s[ti], f0), (m.time_s[ti + tstep], f1)],
                c.filled(),
            ));
        }
    }
    chart.draw_series(cells).map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
