//! Log–log PSD plots (SVG or PNG by file extension). PNG text uses the bundled DejaVu
//! font, so plots render the same on machines without system fonts.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One curve.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub freq_hz: Vec<f64>,
    pub values: Vec<f64>,
    pub dashed: bool,
    /// Index into the palette.
    pub color: usize,
}

/// A shaded frequency band (e.g. a flagged 1/3-octave band).
#[derive(Clone, Debug)]
pub struct Highlight {
    pub lower_hz: f64,
    pub upper_hz: f64,
    /// 0 = warning (amber), 1 = error (red).
    pub level: u8,
}

/// One log–log panel.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub highlights: Vec<Highlight>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn register_font() {
    use std::sync::Once;
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Draws the panels stacked vertically into `path` (.svg or .png).
pub fn plot_panels(path: &Path, panels: &[Panel]) -> Result<(), String> {
    register_font();
    let size = (960, 380 * panels.len().max(1) as u32);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "svg" => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw(&root, panels)?;
            root.present().map_err(|e| e.to_string())
        }
        "png" => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw(&root, panels)?;
            root.present().map_err(|e| e.to_string())
        }
        _ => Err(format!(
            "plot file {} must end in .svg or .png",
            path.display()
        )),
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, panels: &[Panel]) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let finite = |v: &f64| v.is_finite() && *v > 0.0;
        let xs = panel
            .series
            .iter()
            .flat_map(|s| s.freq_hz.iter().copied().filter(finite));
        let (x0, x1) = xs.fold((f64::INFINITY, 0.0_f64), |(a, b), x| (a.min(x), b.max(x)));
        let ys = panel
            .series
            .iter()
            .flat_map(|s| s.values.iter().copied().filter(finite));
        let (ymin, ymax) = ys.fold((f64::INFINITY, 0.0_f64), |(a, b), y| (a.min(y), b.max(y)));
        if !(x0.is_finite() && x1 > x0 && ymin.is_finite() && ymax > 0.0) {
            continue;
        }
        // Show at most 8 decades below the maximum so numerical dust does not flatten it.
        let y0 = ymin.max(ymax * 1e-8) / 2.0;
        let y1 = ymax * 2.0;
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("frequency (Hz)")
            .y_desc(&panel.y_label)
            .label_style(("sans-serif", 13))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(err)?;
        for h in &panel.highlights {
            let color = if h.level >= 1 {
                RGBColor(255, 150, 150)
            } else {
                RGBColor(255, 220, 140)
            };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(h.lower_hz.max(x0), y0), (h.upper_hz.min(x1), y1)],
                    color.mix(0.5).filled(),
                )))
                .map_err(err)?;
        }
        for s in &panel.series {
            let color = PALETTE[s.color % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s
                .freq_hz
                .iter()
                .zip(&s.values)
                .filter(|(f, v)| finite(f) && finite(v))
                .map(|(f, v)| (*f, v.max(y0)))
                .collect();
            let style = ShapeStyle {
                color: color.to_rgba(),
                filled: false,
                stroke_width: 2,
            };
            let anno = if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                    .map_err(err)?
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(err)?
            };
            anno.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
    }
    Ok(())
}
