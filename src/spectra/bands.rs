//! IEC 61260-1 (base-10) octave and one-third-octave bands, and band integration
//! of a PSD given on an arbitrary frequency grid.
//!
//! Mid-band frequencies are the *exact* base-10 values
//! (`f_m = 1000·10^(x/10)` Hz for one-third octaves, `f_m = 1000·10^(3x/10)` Hz
//! for octaves, `x` integer); band edges are `f_m·10^(∓1/20)` and
//! `f_m·10^(∓3/20)` respectively (docs/model.md, "One-third-octave bands"). Exact values are used for
//! all computation; the nominal values ("1.25", "31.5", "1k", …) are only used
//! for labels.

use serde::Serialize;

/// One frequency band. All frequencies in Hz.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Band {
    /// Band number `x` in the formula of its [`BandKind`]: one-third-octave
    /// index (`0` = 1 kHz, `-30` = 1 Hz) or octave index (`0` = 1 kHz,
    /// `-5` = 31.5 Hz).
    pub index: i32,
    /// Exact mid-band frequency (Hz).
    pub center_hz: f64,
    /// Exact lower band edge (Hz).
    pub lower_hz: f64,
    /// Exact upper band edge (Hz).
    pub upper_hz: f64,
    /// Nominal mid-band frequency as printed in IEC 61260-1 tables, e.g.
    /// `"1.25"`, `"31.5"`, `"1k"`, `"12.5k"`.
    pub label: String,
}

impl Band {
    /// Band width `upper_hz − lower_hz` (Hz).
    pub fn width_hz(&self) -> f64 {
        self.upper_hz - self.lower_hz
    }

    /// Build the band of `kind` with index `index` (see [`Band::index`]).
    pub fn new(kind: BandKind, index: i32) -> Band {
        let third_index = match kind {
            BandKind::ThirdOctave => index,
            BandKind::Octave => 3 * index,
        };
        let center_hz = 1000.0 * 10f64.powf(f64::from(third_index) / 10.0);
        let half_width_exp = match kind {
            BandKind::ThirdOctave => 1.0 / 20.0,
            BandKind::Octave => 3.0 / 20.0,
        };
        let edge = 10f64.powf(half_width_exp);
        Band {
            index,
            center_hz,
            lower_hz: center_hz / edge,
            upper_hz: center_hz * edge,
            label: nominal_label(third_index),
        }
    }
}

/// Band family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BandKind {
    /// One-third-octave bands (base 10: ratio 10^(1/10) between centres).
    ThirdOctave,
    /// Octave bands (base 10: ratio 10^(3/10) between centres).
    Octave,
}

/// Relative slack used when testing whether a band lies inside `[fmin, fmax]`,
/// so that passing an exactly computed band edge (e.g. `Band::new(..).lower_hz`
/// re-computed elsewhere with a different rounding) still selects that band.
const EDGE_REL_TOL: f64 = 1e-9;

/// IEC 61260-1 base-10 bands whose whole `[lower_hz, upper_hz]` lies inside
/// `[fmin_hz, fmax_hz]` (with a relative slack of 1e-9 on both ends), in
/// increasing frequency order.
///
/// One-third octave: `f_m = 1000·10^(x/10)`, edges `f_m·10^(∓1/20)`;
/// octave: `f_m = 1000·10^(3x/10)`, edges `f_m·10^(∓3/20)`.
/// Labels are the nominal values ("1", "1.25", "1.6", … "31.5", "1k", "1.25k", …).
///
/// Returns an empty vector when `fmin_hz` is not finite and positive, when
/// `fmax_hz` is not finite, or when no whole band fits.
pub fn bands_between(kind: BandKind, fmin_hz: f64, fmax_hz: f64) -> Vec<Band> {
    if !(fmin_hz.is_finite() && fmin_hz > 0.0 && fmax_hz.is_finite() && fmax_hz > fmin_hz) {
        return Vec::new();
    }
    // Index step in "tenths of a decade" per band.
    let step = match kind {
        BandKind::ThirdOctave => 1.0,
        BandKind::Octave => 3.0,
    };
    // Centre index estimate; scan one band beyond on both sides.
    let x_lo = (10.0 * (fmin_hz / 1000.0).log10() / step).floor() as i64 - 1;
    let x_hi = (10.0 * (fmax_hz / 1000.0).log10() / step).ceil() as i64 + 1;
    let lo_limit = fmin_hz * (1.0 - EDGE_REL_TOL);
    let hi_limit = fmax_hz * (1.0 + EDGE_REL_TOL);
    (x_lo..=x_hi)
        .filter_map(|x| i32::try_from(x).ok())
        .map(|x| Band::new(kind, x))
        .filter(|b| b.lower_hz >= lo_limit && b.upper_hz <= hi_limit)
        .collect()
}

/// Mean square (∫ psd df over `[band.lower_hz, band.upper_hz]`) of a PSD
/// sampled on an arbitrary strictly increasing grid `freq_hz` (linear or log
/// spaced). Uses the trapezoid rule, with the PSD linearly interpolated at the
/// band edges, so it is exact for a PSD that is piecewise linear on the grid.
///
/// Units: if `psd` is in (m/s²)²/Hz the result is in (m/s²)².
///
/// Returns `None` if the lengths differ, the grid is not strictly increasing,
/// the grid does not cover `[lower, upper]`, fewer than 2 grid points lie inside
/// the (closed) band, or any PSD value used is not finite.
pub fn band_mean_square_from_grid(freq_hz: &[f64], psd: &[f64], band: &Band) -> Option<f64> {
    let (lower, upper) = (band.lower_hz, band.upper_hz);
    if freq_hz.len() != psd.len()
        || freq_hz.len() < 2
        || lower.partial_cmp(&upper) != Some(std::cmp::Ordering::Less)
    {
        return None;
    }
    if freq_hz.iter().any(|f| !f.is_finite()) || freq_hz.windows(2).any(|w| w[1] <= w[0]) {
        return None;
    }
    band_mean_square_on_increasing_grid(freq_hz, psd, band)
}

/// [`band_mean_square_from_grid`] for a grid the caller has already checked to be finite
/// and strictly increasing (saves the O(n) check when integrating many bands).
pub fn band_mean_square_on_increasing_grid(
    freq_hz: &[f64],
    psd: &[f64],
    band: &Band,
) -> Option<f64> {
    let (lower, upper) = (band.lower_hz, band.upper_hz);
    if freq_hz.len() != psd.len() || freq_hz.len() < 2 || !(lower < upper) {
        return None;
    }
    if freq_hz[0] > lower || freq_hz[freq_hz.len() - 1] < upper {
        return None;
    }
    // First grid index ≥ lower and last grid index ≤ upper.
    let i0 = freq_hz.partition_point(|&f| f < lower);
    let i1 = freq_hz.partition_point(|&f| f <= upper).checked_sub(1)?;
    if i1 < i0 || i1 - i0 + 1 < 2 {
        return None;
    }
    let interp = |i: usize, f: f64| -> f64 {
        // Linear interpolation between grid points i and i+1.
        let t = (f - freq_hz[i]) / (freq_hz[i + 1] - freq_hz[i]);
        psd[i] + t * (psd[i + 1] - psd[i])
    };
    let mut total = 0.0;
    // Partial interval [lower, f[i0]].
    if freq_hz[i0] > lower {
        let s_lower = interp(i0 - 1, lower);
        total += 0.5 * (s_lower + psd[i0]) * (freq_hz[i0] - lower);
    }
    // Whole grid intervals inside the band.
    for i in i0..i1 {
        total += 0.5 * (psd[i] + psd[i + 1]) * (freq_hz[i + 1] - freq_hz[i]);
    }
    // Partial interval [f[i1], upper].
    if freq_hz[i1] < upper {
        let s_upper = interp(i1, upper);
        total += 0.5 * (psd[i1] + s_upper) * (upper - freq_hz[i1]);
    }
    // Any non-finite PSD value that entered the sum makes the total non-finite.
    let lo_used = if freq_hz[i0] > lower { i0 - 1 } else { i0 };
    let hi_used = if freq_hz[i1] < upper { i1 + 1 } else { i1 };
    if psd[lo_used..=hi_used].iter().any(|p| !p.is_finite()) || !total.is_finite() {
        return None;
    }
    Some(total)
}

/// Nominal IEC 61260-1 mantissas (in hundredths) of the one-third-octave series
/// 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8.
const NOMINAL_HUNDREDTHS: [u64; 10] = [100, 125, 160, 200, 250, 315, 400, 500, 630, 800];

/// Nominal label of one-third-octave index `x` (octave bands use `3x`).
fn nominal_label(third_index: i32) -> String {
    let decade = third_index.div_euclid(10); // 1 kHz decade = 0
    let r = third_index.rem_euclid(10) as usize;
    // value = NOMINAL_HUNDREDTHS[r] · 10^(decade + 3 − 2) Hz
    let mut exp10 = i64::from(decade) + 1;
    let mut suffix = "";
    for s in ["k", "M", "G"] {
        // ≥ 1000 when hundredths·10^exp10 ≥ 1000, i.e. exp10 ≥ 1 (mantissa ≥ 1).
        if exp10 >= 1 {
            exp10 -= 3;
            suffix = s;
        } else {
            break;
        }
    }
    format!("{}{}", decimal_string(NOMINAL_HUNDREDTHS[r], exp10), suffix)
}

/// Exact decimal rendering of `m · 10^e` without trailing zeros.
fn decimal_string(m: u64, e: i64) -> String {
    let digits = m.to_string();
    if e >= 0 {
        let mut s = digits;
        s.extend(std::iter::repeat_n('0', e as usize));
        s
    } else {
        let shift = (-e) as usize;
        let (int_part, frac_part) = if digits.len() > shift {
            let (a, b) = digits.split_at(digits.len() - shift);
            (a.to_string(), b.to_string())
        } else {
            (
                "0".to_string(),
                format!("{}{}", "0".repeat(shift - digits.len()), digits),
            )
        };
        let frac = frac_part.trim_end_matches('0');
        if frac.is_empty() {
            int_part
        } else {
            format!("{int_part}.{frac}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn third(x: i32) -> Band {
        Band::new(BandKind::ThirdOctave, x)
    }

    #[test]
    fn exact_centres_match_iec_table() {
        // docs/model.md, "One-third-octave bands": exact 1.000, 1.259, 1.585, 1.995, 2.512, 3.162, 3.981,
        // 5.012, 6.310, 7.943, 10.00 (given to 4 significant digits, hence 5e-4 abs).
        let exact = [
            1.000, 1.259, 1.585, 1.995, 2.512, 3.162, 3.981, 5.012, 6.310, 7.943, 10.00,
        ];
        for (i, &e) in exact.iter().enumerate() {
            let b = third(-30 + i as i32);
            assert!(
                (b.center_hz - e).abs() < 5e-4,
                "x={} centre {} vs {}",
                b.index,
                b.center_hz,
                e
            );
        }
        assert_eq!(third(0).center_hz, 1000.0);
    }

    #[test]
    fn exact_edges() {
        // 1 Hz band: 10^(∓1/20) = 0.891251, 1.122018 (to 1e-6).
        let b = third(-30);
        assert!((b.lower_hz - 0.891_251).abs() < 1e-6, "{}", b.lower_hz);
        assert!((b.upper_hz - 1.122_018).abs() < 1e-6, "{}", b.upper_hz);
        // 1 kHz octave: 1000·10^(∓0.15) = 707.946, 1412.538.
        let o = Band::new(BandKind::Octave, 0);
        assert!((o.lower_hz - 707.946).abs() < 1e-3);
        assert!((o.upper_hz - 1412.538).abs() < 1e-3);
        // Adjacent bands share edges (up to rounding, 1e-12 relative).
        for x in -40..40 {
            let (a, c) = (third(x), third(x + 1));
            assert!((a.upper_hz - c.lower_hz).abs() <= 1e-12 * c.lower_hz);
            let (a, c) = (
                Band::new(BandKind::Octave, x),
                Band::new(BandKind::Octave, x + 1),
            );
            assert!((a.upper_hz - c.lower_hz).abs() <= 1e-12 * c.lower_hz);
        }
    }

    #[test]
    fn nominal_labels() {
        let labels: Vec<String> = (-30..=-20).map(|x| third(x).label).collect();
        assert_eq!(
            labels,
            [
                "1", "1.25", "1.6", "2", "2.5", "3.15", "4", "5", "6.3", "8", "10"
            ]
        );
        assert_eq!(third(-15).label, "31.5");
        assert_eq!(third(-40).label, "0.1");
        assert_eq!(third(-39).label, "0.125");
        assert_eq!(third(-1).label, "800");
        assert_eq!(third(0).label, "1k");
        assert_eq!(third(1).label, "1.25k");
        assert_eq!(third(11).label, "12.5k");
        assert_eq!(third(13).label, "20k");
        let oct: Vec<String> = (-5..=4)
            .map(|x| Band::new(BandKind::Octave, x).label)
            .collect();
        assert_eq!(
            oct,
            [
                "31.5", "63", "125", "250", "500", "1k", "2k", "4k", "8k", "16k"
            ]
        );
    }

    #[test]
    fn bands_between_selects_whole_bands_only() {
        let v = bands_between(BandKind::ThirdOctave, 1.0, 10.0);
        // 1 Hz band starts at 0.891 < 1 and 10 Hz band ends at 11.2 > 10: excluded.
        let labels: Vec<&str> = v.iter().map(|b| b.label.as_str()).collect();
        assert_eq!(
            labels,
            ["1.25", "1.6", "2", "2.5", "3.15", "4", "5", "6.3", "8"]
        );
        // Passing exact edges includes the bands on the edges.
        let v = bands_between(
            BandKind::ThirdOctave,
            third(-30).lower_hz,
            third(-20).upper_hz,
        );
        assert_eq!(v.len(), 11);
        assert!(v.windows(2).all(|w| w[1].index == w[0].index + 1));
        let o = bands_between(BandKind::Octave, 20.0, 20_000.0);
        let labels: Vec<&str> = o.iter().map(|b| b.label.as_str()).collect();
        assert_eq!(
            labels,
            ["31.5", "63", "125", "250", "500", "1k", "2k", "4k", "8k"]
        );
        assert!(bands_between(BandKind::ThirdOctave, 0.0, 10.0).is_empty());
        assert!(bands_between(BandKind::ThirdOctave, f64::NAN, 10.0).is_empty());
        assert!(bands_between(BandKind::ThirdOctave, 10.0, f64::INFINITY).is_empty());
        assert!(bands_between(BandKind::ThirdOctave, 10.0, 5.0).is_empty());
        assert!(bands_between(BandKind::ThirdOctave, 10.0, 10.5).is_empty());
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn constant_psd_integrates_exactly_on_linear_and_log_grids() {
        let b = third(-20); // 10 Hz band
        let lin: Vec<f64> = (0..200).map(|i| 0.1 * i as f64).collect();
        let log: Vec<f64> = (0..200)
            .map(|i| 10f64.powf(-1.0 + 3.0 * i as f64 / 199.0))
            .collect();
        for f in [&lin, &log] {
            let psd = vec![2.5e-3; f.len()];
            let ms = band_mean_square_from_grid(f, &psd, &b).unwrap();
            // Pure rounding error only: 1e-13 relative.
            assert!(rel(ms, 2.5e-3 * b.width_hz()) < 1e-13, "{ms}");
        }
    }

    #[test]
    fn linear_psd_integrates_exactly() {
        let b = third(3); // 2 kHz band
        let f: Vec<f64> = (0..700).map(|i| 5.0 * i as f64 + 0.37).collect();
        let psd: Vec<f64> = f.iter().map(|&x| 1e-4 + 3e-7 * x).collect();
        let ms = band_mean_square_from_grid(&f, &psd, &b).unwrap();
        let (l, u) = (b.lower_hz, b.upper_hz);
        let exact = 1e-4 * (u - l) + 3e-7 * 0.5 * (u * u - l * l);
        assert!(rel(ms, exact) < 1e-12, "{ms} vs {exact}");
    }

    #[test]
    fn grid_point_exactly_on_edge() {
        let b = third(-30);
        let f = vec![b.lower_hz, 1.0, b.upper_hz];
        let psd = vec![1.0, 1.0, 1.0];
        let ms = band_mean_square_from_grid(&f, &psd, &b).unwrap();
        assert!(rel(ms, b.width_hz()) < 1e-14);
    }

    #[test]
    fn uncovered_or_sparse_grid_is_none() {
        let b = third(-20); // 10 Hz band: [8.913, 11.220]
        let psd = vec![1.0; 5];
        // Grid starts above the lower edge.
        assert_eq!(
            band_mean_square_from_grid(&[9.0, 10.0, 11.0, 12.0, 13.0], &psd, &b),
            None
        );
        // Grid ends below the upper edge.
        assert_eq!(
            band_mean_square_from_grid(&[5.0, 7.0, 9.0, 10.0, 11.0], &psd, &b),
            None
        );
        // Covers, but only one point inside [8.91, 11.22].
        assert_eq!(
            band_mean_square_from_grid(&[1.0, 5.0, 10.0, 20.0, 30.0], &psd, &b),
            None
        );
        // Length mismatch, non-increasing, NaN.
        assert_eq!(
            band_mean_square_from_grid(&[1.0, 9.0, 10.0, 20.0], &psd, &b),
            None
        );
        assert_eq!(
            band_mean_square_from_grid(&[1.0, 9.0, 9.0, 10.0, 20.0], &psd, &b),
            None
        );
        assert_eq!(
            band_mean_square_from_grid(
                &[1.0, 9.0, 10.0, 11.0, 20.0],
                &[1.0, f64::NAN, 1.0, 1.0, 1.0],
                &b
            ),
            None
        );
        assert_eq!(band_mean_square_from_grid(&[], &[], &b), None);
        // A NaN outside the band does not matter.
        let ok = band_mean_square_from_grid(
            &[1.0, 8.0, 9.0, 10.0, 11.0, 12.0, 30.0],
            &[f64::NAN, 1.0, 1.0, 1.0, 1.0, 1.0, f64::NAN],
            &b,
        );
        assert!(rel(ok.unwrap(), b.width_hz()) < 1e-14);
    }
}
