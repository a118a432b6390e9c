//! The sensor's receptance table: H(X_s, X_s + x; ω) for every relative load position x the
//! vehicle passes through, on every frequency of the prediction grid, truncated where it has
//! decayed by a stated amount (docs/model.md, "Fixed wayside sensor").
//!
//! Built on the public infinite-track solver only: by reciprocity H(X_s, X) = H(X, X_s), so one
//! unit load at the sensor and the chain sweep of [`InfiniteTrack::receptance`] give the whole
//! influence line at once, per frequency.

use super::error::WaysideError;
use crate::model::linalg::C64;
use crate::model::symplectic::InfiniteTrack;
use crate::model::track::Track;
use crate::predict::FrequencyGrid;
use num_complex::Complex32;

/// Where the sensor sits and what it is called.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct WaysideSensor {
    /// Sensor id (as in `AccelerationBlock.sensor_id`).
    pub id: String,
    /// Chainage of the sensor along the line (m). The track is periodic, so only the position
    /// within the span enters the physics; the chainage identifies the sensor and orders
    /// several sensors of one site.
    pub chainage_m: f64,
    /// Position within the span as a fraction of the support spacing, in [0, 1):
    /// 0 = over a rail seat, 0.5 = mid-span.
    pub span_fraction: f64,
}

impl WaysideSensor {
    /// Checks the position; the error names the field.
    pub fn validate(&self) -> Result<(), WaysideError> {
        if !self.chainage_m.is_finite() {
            return Err(WaysideError::invalid(
                "chainage_m",
                self.chainage_m,
                "must be finite (m)",
            ));
        }
        if !(self.span_fraction >= 0.0 && self.span_fraction < 1.0) {
            return Err(WaysideError::invalid(
                "span_fraction",
                self.span_fraction,
                "must be in [0, 1) (0 = over a rail seat, 0.5 = mid-span)",
            ));
        }
        Ok(())
    }

    /// Sensor position in the track model's coordinates (supports at multiples of the
    /// spacing), m.
    pub fn position_m(&self, spacing_m: f64) -> f64 {
        self.span_fraction * spacing_m
    }
}

/// Numerical settings of the receptance table.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SensorSettings {
    /// The influence line is cut where |H| has fallen this far below its peak at every grid
    /// frequency (dB, amplitude; default 60 = a factor 1000).
    pub truncation_db: f64,
    /// Table points per span (default 16); the table is interpolated (4-point Lagrange) between
    /// them, which resolves bending waves down to ≈ 8 points per wavelength.
    pub points_per_span: usize,
    /// Largest half-length of the influence line in spans (default 120); if the decay is not
    /// reached there, the achieved decay is reported instead.
    pub max_spans: usize,
    /// Points per span of the static influence line (default 64).
    pub static_points_per_span: usize,
}

impl Default for SensorSettings {
    fn default() -> Self {
        SensorSettings {
            truncation_db: 60.0,
            points_per_span: 16,
            max_spans: 120,
            static_points_per_span: 64,
        }
    }
}

impl SensorSettings {
    /// Checks ranges; the error names the field.
    pub fn validate(&self) -> Result<(), WaysideError> {
        if !(self.truncation_db.is_finite() && (10.0..=200.0).contains(&self.truncation_db)) {
            return Err(WaysideError::invalid(
                "truncation_db",
                self.truncation_db,
                "must be in [10, 200] dB",
            ));
        }
        if !(4..=256).contains(&self.points_per_span) {
            return Err(WaysideError::invalid(
                "points_per_span",
                self.points_per_span,
                "must be in 4..=256",
            ));
        }
        if !(2..=2000).contains(&self.max_spans) {
            return Err(WaysideError::invalid(
                "max_spans",
                self.max_spans,
                "must be in 2..=2000",
            ));
        }
        if !(8..=1024).contains(&self.static_points_per_span) {
            return Err(WaysideError::invalid(
                "static_points_per_span",
                self.static_points_per_span,
                "must be in 8..=1024",
            ));
        }
        Ok(())
    }
}

/// Samples of the point receptance H(ξ, ξ; 0) over one span, for the parametric excitation.
pub(crate) const RIPPLE_POINTS: usize = 64;

/// Everything about a sensor position that does not depend on the vehicle's speed: the
/// influence lines on the grid, the static influence line and its curvature, and the static
/// point receptance along a span. Prepare once per sensor position and track state.
#[derive(Clone, Debug)]
pub struct PreparedSensor {
    pub(crate) sensor: WaysideSensor,
    pub(crate) track: Track,
    pub(crate) settings: SensorSettings,
    pub(crate) grid: FrequencyGrid,
    pub(crate) freq: Vec<f64>,
    /// Table spacing (m).
    pub(crate) dx_m: f64,
    /// Table index range −half..=half.
    pub(crate) half: usize,
    /// H(X_s, X_s + i·dx; f), frequency-major, `2·half + 1` values per frequency (m/N).
    pub(crate) table: Vec<Complex32>,
    /// Static table spacing (m) and half range.
    pub(crate) static_dx_m: f64,
    pub(crate) static_half: usize,
    /// H(X_s, X_s + i·dx_s; 0) (m/N).
    pub(crate) static_h: Vec<f64>,
    /// ∂²H/∂x² of the static influence line (1/(N·m)).
    pub(crate) static_curvature: Vec<f64>,
    /// H(ξ, ξ; 0) at ξ = q·l/RIPPLE_POINTS (m/N).
    pub(crate) ripple: Vec<f64>,
    /// Smallest decay (dB) of |H| at the cut over the probed frequencies.
    pub(crate) achieved_decay_db: f64,
}

impl PreparedSensor {
    /// Builds the tables for `sensor` on `track` over `grid`.
    ///
    /// 1. Probe: at up to 64 grid frequencies, H between the sensor and the same point of the
    ///    spans ±1 … ±`max_spans` away; the half-length is the last span where |H| is still
    ///    above `truncation_db` below its peak, plus one span.
    /// 2. Table: H at `points_per_span` points per span over that half-length, every grid
    ///    frequency (one chain sweep per frequency).
    /// 3. Static influence line at `static_points_per_span`, its curvature by finite
    ///    differences that are exact at the nodes for the piecewise-cubic static deflection of
    ///    the Hermite rail, and the point receptance along a span.
    pub fn new(
        track: &Track,
        sensor: &WaysideSensor,
        grid: &FrequencyGrid,
        settings: &SensorSettings,
    ) -> Result<PreparedSensor, WaysideError> {
        sensor.validate()?;
        settings.validate()?;
        let freq = grid.frequencies();
        if freq.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(WaysideError::invalid(
                "grid",
                format!("{} … {} Hz", grid.fmin_hz, grid.fmax_hz),
                "frequencies must be finite and > 0",
            ));
        }
        let l = track.spacing_m;
        let xs = sensor.position_m(l);
        let thr = 10f64.powf(-settings.truncation_db / 20.0);

        // 1. Probe the decay per span.
        let ms = settings.max_spans as i64;
        let mut probe_pts = vec![xs];
        for k in 1..=ms {
            probe_pts.push(xs + k as f64 * l);
            probe_pts.push(xs - k as f64 * l);
        }
        let probe = InfiniteTrack::new(track, &probe_pts);
        let step = freq.len().div_ceil(64).max(1);
        let mut spans_needed = 1usize;
        let mut probe_idx: Vec<usize> = (0..freq.len()).step_by(step).collect();
        if probe_idx.last() != Some(&(freq.len() - 1)) {
            probe_idx.push(freq.len() - 1);
        }
        let mut probe_h = Vec::with_capacity(probe_idx.len());
        for &i in &probe_idx {
            let h = probe.receptance(freq[i], &[0])?;
            let peak = h.column(0).iter().map(|v| v.norm()).fold(0.0, f64::max);
            let mut last = 0usize;
            for k in 1..=settings.max_spans {
                let a = h[(2 * k - 1, 0)].norm().max(h[(2 * k, 0)].norm());
                if a > thr * peak {
                    last = k;
                }
            }
            spans_needed = spans_needed.max(last + 1);
            probe_h.push((h, peak));
        }
        let spans = spans_needed.min(settings.max_spans);
        let achieved_decay_db = probe_h
            .iter()
            .map(|(h, peak)| {
                let tail = (spans..=settings.max_spans)
                    .map(|k| h[(2 * k - 1, 0)].norm().max(h[(2 * k, 0)].norm()))
                    .fold(0.0, f64::max);
                if tail > 0.0 {
                    -20.0 * (tail / peak).log10()
                } else {
                    f64::INFINITY
                }
            })
            .fold(f64::INFINITY, f64::min);

        // 2. The table.
        let dx = l / settings.points_per_span as f64;
        let half = spans * settings.points_per_span;
        let n = 2 * half + 1;
        let mut pts = vec![xs];
        pts.extend((0..n).map(|i| xs + (i as f64 - half as f64) * dx));
        let it = InfiniteTrack::new(track, &pts);
        let mut table = Vec::with_capacity(freq.len() * n);
        for &f in &freq {
            let h = it.receptance(f, &[0])?;
            table.extend((1..=n).map(|p| Complex32::new(h[(p, 0)].re as f32, h[(p, 0)].im as f32)));
        }

        // 3. Static influence line, curvature, point receptance along a span.
        let dxs = l / settings.static_points_per_span as f64;
        let shalf = spans * settings.static_points_per_span;
        let sn = 2 * shalf + 1;
        let mut spts = vec![xs];
        spts.extend((0..sn).map(|i| xs + (i as f64 - shalf as f64) * dxs));
        let st = InfiniteTrack::new(track, &spts);
        let hs = st.receptance(0.0, &[0])?;
        let static_h: Vec<f64> = (1..=sn).map(|p| hs[(p, 0)].re).collect();
        // Central differences are exact for the piecewise-cubic line except at the nodes where
        // its third derivative jumps (the load point, the supports): there, the mean of the
        // two one-sided 4-point formulas (exact for a cubic on each side).
        let mut static_curvature = vec![0.0; sn];
        let h = &static_h;
        for i in 1..sn - 1 {
            let x = xs + (i as f64 - shalf as f64) * dxs;
            let kink = i == shalf || (x / l - (x / l).round()).abs() * l < 1e-9;
            static_curvature[i] = if kink && i >= 3 && i + 3 < sn {
                let right = 2.0 * h[i] - 5.0 * h[i + 1] + 4.0 * h[i + 2] - h[i + 3];
                let left = 2.0 * h[i] - 5.0 * h[i - 1] + 4.0 * h[i - 2] - h[i - 3];
                0.5 * (right + left) / (dxs * dxs)
            } else {
                (h[i + 1] - 2.0 * h[i] + h[i - 1]) / (dxs * dxs)
            };
        }
        let rpts: Vec<f64> = (0..RIPPLE_POINTS)
            .map(|q| q as f64 * l / RIPPLE_POINTS as f64)
            .collect();
        let rt = InfiniteTrack::new(track, &rpts);
        let all: Vec<usize> = (0..RIPPLE_POINTS).collect();
        let hr = rt.receptance(0.0, &all)?;
        let ripple = (0..RIPPLE_POINTS).map(|q| hr[(q, q)].re).collect();

        Ok(PreparedSensor {
            sensor: sensor.clone(),
            track: track.clone(),
            settings: *settings,
            grid: *grid,
            freq,
            dx_m: dx,
            half,
            table,
            static_dx_m: dxs,
            static_half: shalf,
            static_h,
            static_curvature,
            ripple,
            achieved_decay_db,
        })
    }

    /// The sensor.
    pub fn sensor(&self) -> &WaysideSensor {
        &self.sensor
    }

    /// The grid frequencies (Hz).
    pub fn frequencies(&self) -> &[f64] {
        &self.freq
    }

    /// Half-length of the influence line kept (m): loads farther from the sensor are ignored.
    pub fn half_length_m(&self) -> f64 {
        self.half as f64 * self.dx_m
    }

    /// Smallest decay of |H| at the cut over the probed frequencies (dB): ≥ `truncation_db`
    /// unless `max_spans` was reached.
    pub fn achieved_decay_db(&self) -> f64 {
        self.achieved_decay_db
    }

    /// Whether this preparation holds for `track` on `grid`.
    pub fn matches(&self, track: &Track, grid: &FrequencyGrid) -> bool {
        self.track == *track && self.grid == *grid
    }

    /// Memory held by the tables (bytes).
    pub fn table_bytes(&self) -> usize {
        self.table.len() * std::mem::size_of::<Complex32>()
            + (self.static_h.len() + self.static_curvature.len()) * 8
    }

    /// Row of the table at grid frequency index `f` (index i ↔ x = (i − half)·dx).
    pub(crate) fn row(&self, f: usize) -> &[Complex32] {
        let n = 2 * self.half + 1;
        &self.table[f * n..(f + 1) * n]
    }

    /// H(X_s, X_s + x; f_grid[f]) by 4-point Lagrange interpolation (0 beyond the cut).
    pub fn receptance_at(&self, f: usize, x_m: f64) -> C64 {
        let row = self.row(f);
        let (base, w) = lagrange(x_m / self.dx_m + self.half as f64);
        let mut acc = C64::new(0.0, 0.0);
        for (q, wq) in w.iter().enumerate() {
            let i = base + q as i64 - 1;
            if i >= 0 && (i as usize) < row.len() {
                let h = row[i as usize];
                acc += C64::new(h.re as f64, h.im as f64) * *wq;
            }
        }
        acc
    }

    /// Static influence line H(X_s, X_s + x; 0) (m/N), linear between its fine nodes.
    pub fn static_receptance_at(&self, x_m: f64) -> f64 {
        linear(
            &self.static_h,
            x_m / self.static_dx_m + self.static_half as f64,
        )
    }

    /// ∂²H(X_s, X_s + x; 0)/∂x² (1/(N·m)), linear between nodes (exact for a cubic line).
    pub fn static_curvature_at(&self, x_m: f64) -> f64 {
        linear(
            &self.static_curvature,
            x_m / self.static_dx_m + self.static_half as f64,
        )
    }
}

/// Linear interpolation of `v` at fractional index `p` (0 outside).
fn linear(v: &[f64], p: f64) -> f64 {
    if !(p >= 0.0) || p > (v.len() - 1) as f64 {
        return 0.0;
    }
    let i = (p.floor() as usize).min(v.len() - 2);
    let t = p - i as f64;
    v[i] * (1.0 - t) + v[i + 1] * t
}

/// 4-point Lagrange weights at fractional index `p`: nodes base−1 … base+2, base = ⌊p⌋.
pub(crate) fn lagrange(p: f64) -> (i64, [f64; 4]) {
    let base = p.floor();
    let t = p - base;
    (
        base as i64,
        [
            -t * (t - 1.0) * (t - 2.0) / 6.0,
            (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0,
            -(t + 1.0) * t * (t - 2.0) / 2.0,
            (t + 1.0) * t * (t - 1.0) / 6.0,
        ],
    )
}
