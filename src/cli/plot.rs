//! PSD plots (SVG or PNG by file extension, or an SVG string for the HTML report): log or
//! linear frequency axis, log PSD axis, tick labels as plain numbers (1, 10, 100, 1000), and
//! optionally a fractional-octave mean drawn over each fine curve. PNG text uses the bundled
//! DejaVu font, so plots render the same on machines without system fonts.

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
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

/// Frequency axis scale.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub enum XScale {
    /// Logarithmic (decades labelled 1, 10, 100, 1000).
    #[default]
    Log,
    /// Linear, like the figures of the paper.
    Linear,
}

/// How the panels are drawn.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct PlotOptions {
    pub x_scale: XScale,
    /// `Some(n)`: draw the 1/n-octave mean of every series ([`fractional_octave_mean`]) over
    /// it, the fine curve thin and faded beneath. For fine spectra whose ripple hides the
    /// trend (the four wheels' interference above ~500 Hz at 0.5 Hz resolution).
    pub octave_fraction: Option<u32>,
}

/// Fractional-octave mean of a PSD sampled at increasing `freq_hz` (Hz): at each `f_i`, the
/// bandwidth-weighted mean of the samples whose frequency lies in the 1/`n`-octave band
/// centred (geometrically) on `f_i`, `[f_i·2^(−1/2n), f_i·2^(1/2n)]`. Each sample's weight is
/// its cell width (half the distance to each neighbour), so on a uniform grid this is the
/// arithmetic mean of the samples in the band, i.e. the band-averaged PSD, and on a log grid
/// low-frequency samples do not dominate. Samples that are not finite and positive, and
/// `n == 0`, are passed through unchanged (weight 0 in every mean). Linear time (prefix sums).
pub fn fractional_octave_mean(freq_hz: &[f64], values: &[f64], n: u32) -> Vec<f64> {
    let len = freq_hz.len().min(values.len());
    let ok = |i: usize| {
        freq_hz[i].is_finite() && freq_hz[i] > 0.0 && values[i].is_finite() && values[i] > 0.0
    };
    if n == 0 || len == 0 {
        return values[..len].to_vec();
    }
    let weight = |i: usize| {
        let lo = if i > 0 { freq_hz[i - 1] } else { freq_hz[i] };
        let hi = if i + 1 < len {
            freq_hz[i + 1]
        } else {
            freq_hz[i]
        };
        let w = 0.5 * (hi - lo);
        if ok(i) && w.is_finite() && w > 0.0 {
            w
        } else {
            0.0
        }
    };
    // Prefix sums of w and w·v.
    let mut sw = vec![0.0; len + 1];
    let mut swv = vec![0.0; len + 1];
    for i in 0..len {
        let w = weight(i);
        sw[i + 1] = sw[i] + w;
        swv[i + 1] = swv[i] + if w > 0.0 { w * values[i] } else { 0.0 };
    }
    let half = 2f64.powf(0.5 / f64::from(n));
    let (mut lo, mut hi) = (0usize, 0usize);
    (0..len)
        .map(|i| {
            if !ok(i) {
                return values[i];
            }
            let (fa, fb) = (freq_hz[i] / half, freq_hz[i] * half);
            while lo < i && !(freq_hz[lo] >= fa) {
                lo += 1;
            }
            hi = hi.max(i);
            while hi + 1 < len && freq_hz[hi + 1] <= fb {
                hi += 1;
            }
            let w = sw[hi + 1] - sw[lo];
            if w > 0.0 {
                (swv[hi + 1] - swv[lo]) / w
            } else {
                values[i]
            }
        })
        .collect()
}

/// A tick value as a plain decimal number (3 significant digits, trailing zeros dropped;
/// integers ≥ 100 in full): 1, 10, 100, 1000, 0.5, 2500 — never `1e3` or `100.0`.
pub fn plain_number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{}", if v == 0.0 { 0.0 } else { v });
    }
    let decimals = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Canvas size (px) of `n` stacked panels.
fn canvas_size(n: usize) -> (u32, u32) {
    (960, 380 * n.max(1) as u32)
}

/// The panels as one SVG document (for inlining in HTML).
pub fn render_svg(panels: &[Panel], opts: &PlotOptions) -> Result<String, String> {
    register_font();
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, canvas_size(panels.len())).into_drawing_area();
        draw(&root, panels, opts)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

/// Draws the panels stacked vertically into `path` (.svg or .png), log–log.
pub fn plot_panels(path: &Path, panels: &[Panel]) -> Result<(), String> {
    plot_panels_with(path, panels, &PlotOptions::default())
}

/// Draws the panels stacked vertically into `path` (.svg or .png) as `opts` says.
pub fn plot_panels_with(path: &Path, panels: &[Panel], opts: &PlotOptions) -> Result<(), String> {
    register_font();
    let size = canvas_size(panels.len());
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "svg" => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw(&root, panels, opts)?;
            root.present().map_err(|e| e.to_string())
        }
        "png" => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw(&root, panels, opts)?;
            root.present().map_err(|e| e.to_string())
        }
        _ => Err(format!(
            "plot file {} must end in .svg or .png",
            path.display()
        )),
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
    opts: &PlotOptions,
) -> Result<(), String>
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
        match opts.x_scale {
            XScale::Log => {
                let chart = ChartBuilder::on(area)
                    .caption(&panel.title, ("sans-serif", 18))
                    .margin(12)
                    .x_label_area_size(40)
                    .y_label_area_size(70)
                    .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                    .map_err(err)?;
                draw_panel(chart, panel, opts, (x0, x1), (y0, y1))?;
            }
            XScale::Linear => {
                let chart = ChartBuilder::on(area)
                    .caption(&panel.title, ("sans-serif", 18))
                    .margin(12)
                    .x_label_area_size(40)
                    .y_label_area_size(70)
                    .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(err)?;
                draw_panel(chart, panel, opts, (x0, x1), (y0, y1))?;
            }
        }
    }
    Ok(())
}

/// Mesh, highlights, curves and legend of one panel on a chart with either frequency scale.
fn draw_panel<'a, DB: 'a, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    panel: &Panel,
    opts: &PlotOptions,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let finite = |v: &f64| v.is_finite() && *v > 0.0;
    {
        chart
            .configure_mesh()
            .x_desc("frequency (Hz)")
            .y_desc(&panel.y_label)
            .label_style(("sans-serif", 13))
            .x_label_formatter(&|v| plain_number(*v))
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
            let smooth = opts.octave_fraction.filter(|n| *n > 0).map(|n| {
                let (f, v): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
                let m = fractional_octave_mean(&f, &v, n);
                (
                    n,
                    f.into_iter()
                        .zip(m)
                        .map(|(f, v)| (f, v.max(y0)))
                        .collect::<Vec<_>>(),
                )
            });
            // Under a smoothed curve the fine one is thin and faded.
            let style = ShapeStyle {
                color: if smooth.is_some() {
                    color.mix(0.35)
                } else {
                    color.to_rgba()
                },
                filled: false,
                stroke_width: if smooth.is_some() { 1 } else { 2 },
            };
            let legend_style = style;
            let anno = if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                    .map_err(err)?
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(err)?
            };
            anno.label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], legend_style));
            if let Some((n, m)) = smooth {
                let style = color.stroke_width(2);
                let anno = if s.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(m, 8, 5, style))
                        .map_err(err)?
                } else {
                    chart.draw_series(LineSeries::new(m, style)).map_err(err)?
                };
                anno.label(format!("{}, 1/{n}-octave mean", s.label))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed fractional-octave means (exact arithmetic, tolerance 1e-12 for rounding).
    /// Grid 100, 110, 120, 130 Hz: cell widths 5, 10, 10, 5 Hz; values 1, 2, 4, 8.
    /// 1/3 octave (band edges f·2^∓1/6 = f/1.1225, f·1.1225):
    /// at 100 Hz [89.1, 112.2] holds 100, 110: (5·1 + 10·2)/15 = 5/3;
    /// at 110 Hz [98.0, 123.5] holds 100–120: (5 + 20 + 40)/25 = 2.6;
    /// at 120 Hz [106.9, 134.7] holds 110–130: (20 + 40 + 40)/25 = 4;
    /// at 130 Hz [115.8, 145.9] holds 120, 130: (40 + 40)/15 = 16/3.
    /// 1/12 octave (f·2^∓1/24 = f/1.0293, f·1.0293) holds only the centre sample.
    #[test]
    fn fractional_octave_mean_matches_hand_computed_averages() {
        let f = [100.0, 110.0, 120.0, 130.0];
        let v = [1.0, 2.0, 4.0, 8.0];
        let m = fractional_octave_mean(&f, &v, 3);
        for (got, want) in m.iter().zip([5.0 / 3.0, 2.6, 4.0, 16.0 / 3.0]) {
            assert!((got - want).abs() < 1e-12, "{m:?}");
        }
        assert_eq!(fractional_octave_mean(&f, &v, 12), v.to_vec());
        assert_eq!(fractional_octave_mean(&f, &v, 0), v.to_vec());
    }

    /// A non-finite sample has weight 0 in its neighbours' means and passes through itself.
    #[test]
    fn fractional_octave_mean_ignores_bad_samples() {
        let f = [100.0, 110.0, 120.0, 130.0];
        let v = [1.0, f64::NAN, 4.0, 8.0];
        let m = fractional_octave_mean(&f, &v, 3);
        assert!(m[1].is_nan());
        // At 120 Hz: (10·4 + 5·8)/15.
        assert!((m[2] - 80.0 / 15.0).abs() < 1e-12, "{m:?}");
    }

    #[test]
    fn tick_labels_are_plain_numbers() {
        let got: Vec<String> = [1.0, 10.0, 100.0, 1000.0, 0.5, 0.25, 2500.0, 20.0]
            .iter()
            .map(|v| plain_number(*v))
            .collect();
        assert_eq!(got, ["1", "10", "100", "1000", "0.5", "0.25", "2500", "20"]);
    }
}
