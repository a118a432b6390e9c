//! `predict --plot` SVG contents (issue 13 §6): two panels, decade tick labels as plain
//! numbers, the fine curve faded under a fractional-octave mean, and that mean's pixels equal
//! to an average computed here by hand from `predict --json`.
//!
//! Evidence: the fractional-octave mean is re-implemented here directly from its definition
//! (an O(N²) sum, independent of the prefix-sum code in src/cli/plot.rs); the PSD itself is
//! only the input signal (plumbing for the plot path). The pixel mapping is not taken from
//! plotters: it is fitted (least squares, affine in log10 PSD and in log10 f or f) to the
//! fine curve's own polyline, whose values are known from the JSON.

use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("symtrack-plot-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `predict --json --plot <svg> extra…` on a 600-point 1–1200 Hz grid and returns
/// (JSON, SVG text).
fn predict(svg: &std::path::Path, extra: &[&str]) -> (serde_json::Value, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_symtrack"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["predict", "--json", "--points", "600", "--plot"])
        .arg(svg)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json = serde_json::from_slice(&o.stdout).unwrap();
    (json, std::fs::read_to_string(svg).unwrap())
}

/// One `<polyline>`: its attributes and points (px).
struct Polyline {
    attrs: String,
    points: Vec<(f64, f64)>,
}

fn polylines(svg: &str) -> Vec<Polyline> {
    svg.match_indices("<polyline ")
        .map(|(i, _)| {
            let end = i + svg[i..].find("/>").unwrap();
            let tag = &svg[i..end];
            let p0 = tag.find("points=\"").unwrap() + 8;
            let p1 = p0 + tag[p0..].find('"').unwrap();
            let points = tag[p0..p1]
                .split_whitespace()
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect();
            Polyline {
                attrs: tag[..p0].to_string(),
                points,
            }
        })
        .collect()
}

fn texts(svg: &str) -> Vec<String> {
    svg.match_indices("<text")
        .map(|(i, _)| {
            let a = i + svg[i..].find('>').unwrap() + 1;
            let b = a + svg[a..].find("</text>").unwrap();
            svg[a..b].trim().to_string()
        })
        .collect()
}

/// The 1/n-octave mean at each sample, straight from the definition: samples in
/// [f·2^(−1/2n), f·2^(1/2n)], each weighted by half the distance between its neighbours.
fn hand_mean(f: &[f64], v: &[f64], n: f64) -> Vec<f64> {
    let w = |j: usize| {
        let lo = if j > 0 { f[j - 1] } else { f[j] };
        let hi = if j + 1 < f.len() { f[j + 1] } else { f[j] };
        0.5 * (hi - lo)
    };
    let r = 2f64.powf(0.5 / n);
    (0..f.len())
        .map(|i| {
            let (mut num, mut den) = (0.0, 0.0);
            for j in 0..f.len() {
                if f[j] >= f[i] / r && f[j] <= f[i] * r {
                    num += w(j) * v[j];
                    den += w(j);
                }
            }
            num / den
        })
        .collect()
}

/// Least-squares a, b of px ≈ a + b·x.
fn fit(x: &[f64], px: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, px.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(px).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = x.iter().map(|x| (x - mx) * (x - mx)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

/// Polylines of the rail panel (the upper 380 px) in palette colour 0 (#1F77B4), legend
/// samples (2 points) left out.
fn rail_blue(svg: &str) -> Vec<Polyline> {
    polylines(svg)
        .into_iter()
        .filter(|p| {
            p.attrs.contains("stroke=\"#1F77B4\"")
                && p.points.len() > 2
                && p.points.iter().all(|(_, y)| *y < 380.0)
        })
        .collect()
}

/// Checks the rail-contact curve (palette colour #1F77B4, first series of the first panel):
/// a faded fine polyline with one point per frequency and a full-strength mean polyline whose
/// pixels equal the hand mean mapped through the mapping fitted to the fine one.
///
/// Tolerance 1.5 px: plotters rounds every coordinate to an integer pixel (±0.5 px on each of
/// the fitted and the checked point) and the fit itself carries about ±0.5 px of that rounding.
fn check_mean(json: &serde_json::Value, svg: &str, n: f64, log_x: bool) {
    let f: Vec<f64> = serde_json::from_value(json["frequency_hz"].clone()).unwrap();
    let v: Vec<f64> = serde_json::from_value(json["psd"]["rail_contact1_accel"].clone()).unwrap();
    let blue = rail_blue(svg);
    assert_eq!(blue.len(), 2, "one fine and one mean curve");
    let (fine, mean) = (&blue[0], &blue[1]);
    assert!(fine.attrs.contains("opacity=\"0.35\"") && fine.attrs.contains("stroke-width=\"1\""));
    assert!(mean.attrs.contains("stroke-width=\"2\"") && !mean.attrs.contains("opacity=\"0.35"));
    assert_eq!(fine.points.len(), f.len());
    assert_eq!(mean.points.len(), f.len());
    let xf: Vec<f64> = f
        .iter()
        .map(|f| if log_x { f.log10() } else { *f })
        .collect();
    let (ax, bx) = fit(&xf, &fine.points.iter().map(|p| p.0).collect::<Vec<_>>());
    let lv: Vec<f64> = v.iter().map(|v| v.log10()).collect();
    let (ay, by) = fit(&lv, &fine.points.iter().map(|p| p.1).collect::<Vec<_>>());
    for (i, (x, y)) in fine.points.iter().enumerate() {
        assert!((ax + bx * xf[i] - x).abs() < 1.0, "x mapping at {}", f[i]);
        assert!((ay + by * lv[i] - y).abs() < 1.0, "y mapping at {}", f[i]);
    }
    let want = hand_mean(&f, &v, n);
    let mut moved = 0.0_f64;
    for (i, (x, y)) in mean.points.iter().enumerate() {
        assert!((ax + bx * xf[i] - x).abs() < 1.5, "mean x at {} Hz", f[i]);
        let py = ay + by * want[i].log10();
        assert!(
            (py - y).abs() < 1.5,
            "mean at {} Hz: {y} px, want {py} px",
            f[i]
        );
        moved = moved.max((y - fine.points[i].1).abs());
    }
    // The mean is not the fine curve redrawn: somewhere it departs by many pixels.
    assert!(
        moved > 10.0,
        "mean departs from the fine curve by at most {moved} px"
    );
}

#[test]
fn log_plot_has_plain_decade_ticks_and_a_twelfth_octave_mean() {
    let dir = tmp("log");
    let (json, svg) = predict(&dir.join("p.svg"), &[]);
    assert!(svg.starts_with("<svg") && svg.contains("width=\"960\" height=\"760\""));
    let t = texts(&svg);
    assert!(t.iter().any(|s| s.starts_with("Rail acceleration PSD")));
    assert!(t.iter().any(|s| s.starts_with("Wheelset acceleration PSD")));
    for tick in ["1", "10", "100", "1000"] {
        assert_eq!(
            t.iter().filter(|s| *s == tick).count(),
            2,
            "tick {tick} on both panels"
        );
    }
    assert!(
        !t.iter()
            .any(|s| s.ends_with(".0") || s == "1e3" || s == "1e2"),
        "no 100.0 / 1e3 style ticks: {t:?}"
    );
    assert!(
        t.iter()
            .any(|s| s == "rail_contact1_accel, without generator, 1/12-octave mean")
    );
    check_mean(&json, &svg, 12.0, true);
}

#[test]
fn linear_plot_with_third_octave_mean() {
    let dir = tmp("lin");
    let (json, svg) = predict(
        &dir.join("p.svg"),
        &["--plot-linear", "--plot-smoothing", "third"],
    );
    let t = texts(&svg);
    // A linear axis over 1–1200 Hz has round hundreds, not decades.
    assert!(
        t.iter().any(|s| s == "200") && t.iter().any(|s| s == "1000"),
        "{t:?}"
    );
    assert!(!t.iter().any(|s| s == "10"));
    check_mean(&json, &svg, 3.0, false);
}

#[test]
fn smoothing_none_draws_the_fine_curve_only() {
    let dir = tmp("none");
    let (_, svg) = predict(&dir.join("p.svg"), &["--plot-smoothing", "none"]);
    assert_eq!(rail_blue(&svg).len(), 1);
    assert!(!svg.contains("octave mean"));
}
