//! A prediction's result (`symtrack.predict/1`): PSDs of every response on the grid, peaks,
//! overall RMS and 1/3-octave band summaries, with the validity warnings.

use super::grid::FrequencyGrid;
use super::inputs::EngineInputs;
use super::responses::{PsdTable, RESPONSES};
use crate::model::irregularity::Extrapolate;
use crate::model::pem::{RESPONSE_COUNT, RESPONSE_LANES, TrackMethod};
use crate::spectra::bands::{Band, band_mean_square_on_increasing_grid};
use crate::spectra::{BandKind, bands_between};
use serde::ser::{Serialize, SerializeMap, Serializer};

/// Schema tag of `predict --json`.
pub const PREDICT_SCHEMA: &str = "symtrack.predict/1";

/// Number of peaks reported per response.
pub const PEAKS_PER_OUTPUT: usize = 5;

/// A map serialised in insertion order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Ordered<T>(pub Vec<(String, T)>);

impl<T> Ordered<T> {
    pub fn get(&self, key: &str) -> Option<&T> {
        self.0.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }
}

impl<T: Serialize> Serialize for Ordered<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// A spectral peak.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Peak {
    pub frequency_hz: f64,
    pub psd: f64,
}

/// 1/3-octave band summary of every output.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BandTable {
    pub kind: &'static str,
    pub label: Vec<String>,
    pub center_hz: Vec<f64>,
    pub lower_hz: Vec<f64>,
    pub upper_hz: Vec<f64>,
    /// Band-averaged PSD (output unit).
    pub mean_psd: Ordered<Vec<f64>>,
    /// Band RMS (√ of the band mean square: m/s², rad/s² or N).
    pub rms: Ordered<Vec<f64>>,
}

/// The full result of one prediction (`symtrack.predict/1`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Prediction {
    pub schema: &'static str,
    pub speed_mps: f64,
    pub generator: bool,
    pub track_method: String,
    pub hertz_stiffness_n_per_m: f64,
    pub frequency_hz: Vec<f64>,
    pub psd: Ordered<Vec<f64>>,
    pub units: Ordered<&'static str>,
    pub peaks: Ordered<Vec<Peak>>,
    pub bands: BandTable,
    /// Overall RMS of each output over the grid (√∫S df, trapezoid).
    pub rms: Ordered<f64>,
    pub warnings: Vec<String>,
}

impl Prediction {
    pub fn psd_of(&self, name: &str) -> Option<&[f64]> {
        self.psd.get(name).map(Vec::as_slice)
    }

    /// Largest PSD value of `name` within [f_lo, f_hi] (Hz).
    pub fn max_in(&self, name: &str, f_lo: f64, f_hi: f64) -> Option<Peak> {
        let psd = self.psd_of(name)?;
        self.frequency_hz
            .iter()
            .zip(psd)
            .filter(|(f, _)| **f >= f_lo && **f <= f_hi)
            .map(|(f, p)| Peak {
                frequency_hz: *f,
                psd: *p,
            })
            .max_by(|a, b| a.psd.total_cmp(&b.psd))
    }
}

/// Peaks, bands, RMS and warnings of the PSD rows `table` on `freq`: [`summarise_reference`]
/// (bit for bit, tests/predict_prepared.rs, `fast_summary_equals_the_reference_bit_for_bit`)
/// with every response handled side by side in one pass over the rows per quantity — each
/// response's sums in the reference's order, so that its RMS and band sums equal
/// [`trapezoid`] and [`band_mean_square_on_increasing_grid`] of its PSD exactly, and peaks
/// kept as a running top [`PEAKS_PER_OUTPUT`] in [`find_peaks`]'s order.
pub(super) fn summarise(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
    freq: Vec<f64>,
    table: &PsdTable,
) -> Prediction {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (checked just above).
        let (psd, peaks, rms, bands) = unsafe { summaries_avx2(&freq, table.rows()) };
        return assemble(
            inputs,
            speed_mps,
            grid,
            pad_valid_max_hz,
            freq,
            psd,
            peaks,
            rms,
            bands,
        );
    }
    let (psd, peaks, rms, bands) = summaries(&freq, table.rows());
    assemble(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        freq,
        psd,
        peaks,
        rms,
        bands,
    )
}

/// The straightforward form of [`summarise`], one response at a time with the public
/// functions ([`find_peaks`], [`trapezoid`], [`band_mean_square_on_increasing_grid`]): the
/// reference the fast summary is tested against.
pub(super) fn summarise_reference(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
    freq: Vec<f64>,
    psd: Vec<(String, Vec<f64>)>,
) -> Prediction {
    let peaks = psd
        .iter()
        .map(|(n, p)| (n.clone(), find_peaks(&freq, p, PEAKS_PER_OUTPUT)))
        .collect();
    let rms = psd
        .iter()
        .map(|(n, p)| (n.clone(), trapezoid(&freq, p).sqrt()))
        .collect();
    let bands = band_table(&freq, &psd);
    assemble_named(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        freq,
        psd,
        peaks,
        rms,
        bands,
    )
}

type Summaries = (Vec<Vec<f64>>, Vec<Vec<Peak>>, Vec<f64>, BandSums);

/// Band edges and per-response band mean squares (NaN where undefined).
struct BandSums {
    bands: Vec<Band>,
    mean_square: Vec<Vec<f64>>,
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn summaries_avx2(freq: &[f64], rows: &[[f64; RESPONSE_LANES]]) -> Summaries {
    summaries(freq, rows)
}

/// PSD arrays per response, peaks, overall RMS and band mean squares from the rows.
#[inline(always)]
fn summaries(freq: &[f64], rows: &[[f64; RESPONSE_LANES]]) -> Summaries {
    let n = freq.len().min(rows.len());
    let (freq, rows) = (&freq[..n], &rows[..n]);
    let psd: Vec<Vec<f64>> = (0..RESPONSE_COUNT)
        .map(|o| rows.iter().map(|r| r[o]).collect())
        .collect();
    // Trapezoid per response, the terms and their order of `trapezoid` (its sum starts at
    // −0, as `Iterator::sum` for f64 does).
    let mut total = [-0.0; RESPONSE_LANES];
    for (fw, rw) in freq.windows(2).zip(rows.windows(2)) {
        let df = fw[1] - fw[0];
        for o in 0..RESPONSE_LANES {
            total[o] += 0.5 * (rw[0][o] + rw[1][o]) * df;
        }
    }
    let rms = total[..RESPONSE_COUNT].iter().map(|t| t.sqrt()).collect();
    // Local maxima of every response at once; a frequency with none is one compare pass.
    let mut peaks: Vec<Vec<Peak>> = (0..RESPONSE_COUNT)
        .map(|_| Vec::with_capacity(PEAKS_PER_OUTPUT + 1))
        .collect();
    for (i, w) in rows.windows(3).enumerate() {
        let mut any = false;
        for o in 0..RESPONSE_LANES {
            any |= (w[1][o] > w[0][o]) & (w[1][o] >= w[2][o]);
        }
        if !any {
            continue;
        }
        for (o, kept) in peaks.iter_mut().enumerate() {
            let p = w[1][o];
            if p > w[0][o] && p >= w[2][o] {
                insert_peak(
                    kept,
                    Peak {
                        frequency_hz: freq[i + 1],
                        psd: p,
                    },
                );
            }
        }
    }
    // Every value of a response with a finite trapezoid total is finite (each value enters
    // a term ½(a + b)·Δf with Δf > 0 on a strictly increasing grid, and a non-finite term
    // keeps the sum non-finite): for those the reference's finiteness scan of the band's
    // values is implied by a finite band total.
    let increasing = freq.iter().all(|f| f.is_finite()) && freq.windows(2).all(|w| w[0] < w[1]);
    let finite: [bool; RESPONSE_COUNT] =
        std::array::from_fn(|o| increasing && total[o].is_finite());
    let bands = band_sums(freq, rows, &psd, increasing, &finite);
    (psd, peaks, rms, bands)
}

/// Inserts `p` into `kept` (largest first, at most [`PEAKS_PER_OUTPUT`]) after every kept
/// peak it does not exceed by `total_cmp`: the order of [`find_peaks`]'s stable sort of
/// the peaks in grid order, truncated.
#[inline]
fn insert_peak(kept: &mut Vec<Peak>, p: Peak) {
    let at = kept
        .iter()
        .position(|k| k.psd.total_cmp(&p.psd).is_lt())
        .unwrap_or(kept.len());
    if at < PEAKS_PER_OUTPUT {
        kept.insert(at, p);
        kept.truncate(PEAKS_PER_OUTPUT);
    }
}

/// The 1/3-octave bands of [`band_table`] and every response's band mean square: per band
/// the index range and interpolation weights of [`band_mean_square_on_increasing_grid`]
/// (which do not depend on the response), then all responses' sums side by side in its
/// order. Responses not known finite (`finite`) take the reference function itself.
#[inline(always)]
fn band_sums(
    freq: &[f64],
    rows: &[[f64; RESPONSE_LANES]],
    psd: &[Vec<f64>],
    increasing: bool,
    finite: &[bool; RESPONSE_COUNT],
) -> BandSums {
    let (f0, f1) = (freq[0], freq[freq.len() - 1]);
    let bands: Vec<Band> = bands_between(BandKind::ThirdOctave, f0, f1)
        .into_iter()
        .filter(|b| {
            // On a strictly increasing grid the count of grid points in [lower, upper] is
            // the difference of two partition points.
            let count = if increasing {
                freq.partition_point(|&f| f <= b.upper_hz)
                    .saturating_sub(freq.partition_point(|&f| f < b.lower_hz))
            } else {
                freq.iter()
                    .filter(|f| **f >= b.lower_hz && **f <= b.upper_hz)
                    .count()
            };
            count >= 2
        })
        .collect();
    let mut mean_square = vec![Vec::with_capacity(bands.len()); RESPONSE_COUNT];
    for b in &bands {
        let sums = band_sum_all(freq, rows, b);
        for (o, ms) in mean_square.iter_mut().enumerate() {
            let v = if finite[o] {
                match sums {
                    Some(t) if t[o].is_finite() => t[o],
                    _ => f64::NAN,
                }
            } else {
                band_mean_square_on_increasing_grid(freq, &psd[o], b).unwrap_or(f64::NAN)
            };
            ms.push(v);
        }
    }
    BandSums { bands, mean_square }
}

/// The band sums of [`band_mean_square_on_increasing_grid`] for every response at once,
/// before its finiteness test; None where it returns None for any PSD (grid not covering
/// the band, fewer than two points in it).
#[inline(always)]
fn band_sum_all(
    freq: &[f64],
    rows: &[[f64; RESPONSE_LANES]],
    band: &Band,
) -> Option<[f64; RESPONSE_LANES]> {
    let (lower, upper) = (band.lower_hz, band.upper_hz);
    if freq.len() < 2 || !(lower < upper) {
        return None;
    }
    if freq[0] > lower || freq[freq.len() - 1] < upper {
        return None;
    }
    let i0 = freq.partition_point(|&f| f < lower);
    let i1 = freq.partition_point(|&f| f <= upper).checked_sub(1)?;
    if i1 < i0 || i1 - i0 + 1 < 2 {
        return None;
    }
    let mut total = [0.0; RESPONSE_LANES];
    if freq[i0] > lower {
        let t = (lower - freq[i0 - 1]) / (freq[i0] - freq[i0 - 1]);
        let df = freq[i0] - lower;
        let (a, b) = (&rows[i0 - 1], &rows[i0]);
        for o in 0..RESPONSE_LANES {
            let s_lower = a[o] + t * (b[o] - a[o]);
            total[o] += 0.5 * (s_lower + b[o]) * df;
        }
    }
    for (fw, rw) in freq[i0..=i1].windows(2).zip(rows[i0..=i1].windows(2)) {
        let df = fw[1] - fw[0];
        for o in 0..RESPONSE_LANES {
            total[o] += 0.5 * (rw[0][o] + rw[1][o]) * df;
        }
    }
    if freq[i1] < upper {
        let t = (upper - freq[i1]) / (freq[i1 + 1] - freq[i1]);
        let df = upper - freq[i1];
        let (a, b) = (&rows[i1], &rows[i1 + 1]);
        for o in 0..RESPONSE_LANES {
            let s_upper = a[o] + t * (b[o] - a[o]);
            total[o] += 0.5 * (a[o] + s_upper) * df;
        }
    }
    Some(total)
}

#[allow(clippy::too_many_arguments)]
fn assemble(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
    freq: Vec<f64>,
    psd: Vec<Vec<f64>>,
    peaks: Vec<Vec<Peak>>,
    rms: Vec<f64>,
    sums: BandSums,
) -> Prediction {
    let name = |o: usize| RESPONSES[o].name.to_string();
    let BandSums { bands, mean_square } = sums;
    let mut mean_psd = Vec::with_capacity(RESPONSE_COUNT);
    let mut band_rms = Vec::with_capacity(RESPONSE_COUNT);
    for (o, ms) in mean_square.iter().enumerate() {
        mean_psd.push((
            name(o),
            ms.iter()
                .zip(&bands)
                .map(|(m, b)| m / (b.upper_hz - b.lower_hz))
                .collect(),
        ));
        band_rms.push((name(o), ms.iter().map(|m| m.sqrt()).collect()));
    }
    let bands = BandTable {
        kind: "third_octave",
        label: bands.iter().map(|b| b.label.clone()).collect(),
        center_hz: bands.iter().map(|b| b.center_hz).collect(),
        lower_hz: bands.iter().map(|b| b.lower_hz).collect(),
        upper_hz: bands.iter().map(|b| b.upper_hz).collect(),
        mean_psd: Ordered(mean_psd),
        rms: Ordered(band_rms),
    };
    assemble_named(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        freq,
        psd.into_iter()
            .enumerate()
            .map(|(o, p)| (name(o), p))
            .collect(),
        peaks
            .into_iter()
            .enumerate()
            .map(|(o, p)| (name(o), p))
            .collect(),
        rms.into_iter()
            .enumerate()
            .map(|(o, r)| (name(o), r))
            .collect(),
        bands,
    )
}

/// The prediction from its summaries, with the validity warnings.
#[allow(clippy::too_many_arguments)]
fn assemble_named(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
    freq: Vec<f64>,
    psd: Vec<(String, Vec<f64>)>,
    peaks: Vec<(String, Vec<Peak>)>,
    rms: Vec<(String, f64)>,
    bands: BandTable,
) -> Prediction {
    let mut warnings = Vec::new();
    let (lo, hi) = inputs.irregularity.valid_band_hz(speed_mps);
    if grid.fmin_hz < lo || grid.fmax_hz > hi {
        let (lmin, lmax) = inputs.irregularity.spectrum.valid_wavelengths_m();
        let action = match inputs.irregularity.extrapolate {
            Extrapolate::Formula => "evaluated by its formula outside it",
            Extrapolate::None => "set to zero outside it",
        };
        warnings.push(format!(
            "irregularity spectrum valid for wavelengths {lmin}–{lmax} m, i.e. {lo:.3}–{hi:.2} Hz at {speed_mps:.2} m/s; \
             the grid spans {:.3}–{:.1} Hz, so the spectrum is {action}",
            grid.fmin_hz, grid.fmax_hz
        ));
    }
    if grid.fmax_hz > pad_valid_max_hz && inputs.track.pad.exponent > 0.0 {
        warnings.push(format!(
            "pad stiffness law measured up to {pad_valid_max_hz} Hz, extrapolated up to {:.0} Hz",
            grid.fmax_hz
        ));
    }
    let track_method = match inputs.track_method {
        TrackMethod::Symplectic => "symplectic".to_string(),
        TrackMethod::Fem { spans } => format!("fem ({spans} spans)"),
        TrackMethod::Rigid => "rigid".to_string(),
    };
    Prediction {
        schema: PREDICT_SCHEMA,
        speed_mps,
        generator: inputs.track.generator.is_some(),
        track_method,
        hertz_stiffness_n_per_m: inputs.hertz_n_per_m,
        frequency_hz: freq,
        psd: Ordered(psd),
        units: Ordered(
            RESPONSES
                .iter()
                .map(|o| (o.name.to_string(), o.unit))
                .collect(),
        ),
        peaks: Ordered(peaks),
        bands,
        rms: Ordered(rms),
        warnings,
    }
}

/// ∫ y dx by the trapezoid rule.
pub fn trapezoid(x: &[f64], y: &[f64]) -> f64 {
    x.windows(2)
        .zip(y.windows(2))
        .map(|(xw, yw)| 0.5 * (yw[0] + yw[1]) * (xw[1] - xw[0]))
        .sum()
}

/// Local maxima (strictly above both neighbours; plateaus count once), largest first.
pub fn find_peaks(freq: &[f64], psd: &[f64], max: usize) -> Vec<Peak> {
    let mut peaks: Vec<Peak> = (1..psd.len().saturating_sub(1))
        .filter(|&i| psd[i] > psd[i - 1] && psd[i] >= psd[i + 1])
        .map(|i| Peak {
            frequency_hz: freq[i],
            psd: psd[i],
        })
        .collect();
    peaks.sort_by(|a, b| b.psd.total_cmp(&a.psd));
    peaks.truncate(max);
    peaks
}

fn band_table(freq: &[f64], psd: &[(String, Vec<f64>)]) -> BandTable {
    // The grid comes from FrequencyGrid: finite and strictly increasing by construction.
    let (f0, f1) = (freq[0], freq[freq.len() - 1]);
    let bands: Vec<_> = bands_between(BandKind::ThirdOctave, f0, f1)
        .into_iter()
        .filter(|b| {
            freq.iter()
                .filter(|f| **f >= b.lower_hz && **f <= b.upper_hz)
                .count()
                >= 2
        })
        .collect();
    let mut mean_psd = Vec::new();
    let mut rms = Vec::new();
    for (name, p) in psd {
        let ms: Vec<f64> = bands
            .iter()
            .map(|b| band_mean_square_on_increasing_grid(freq, p, b).unwrap_or(f64::NAN))
            .collect();
        mean_psd.push((
            name.clone(),
            ms.iter()
                .zip(&bands)
                .map(|(m, b)| m / (b.upper_hz - b.lower_hz))
                .collect(),
        ));
        rms.push((name.clone(), ms.iter().map(|m| m.sqrt()).collect()));
    }
    BandTable {
        kind: "third_octave",
        label: bands.iter().map(|b| b.label.clone()).collect(),
        center_hz: bands.iter().map(|b| b.center_hz).collect(),
        lower_hz: bands.iter().map(|b| b.lower_hz).collect(),
        upper_hz: bands.iter().map(|b| b.upper_hz).collect(),
        mean_psd: Ordered(mean_psd),
        rms: Ordered(rms),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `summaries` (all responses side by side) against the per-response reference
    /// functions, bit for bit, on PSDs built to hit every branch: NaN and ±∞ values (the
    /// reference's finiteness scan), finite values whose sums overflow, plateaus and more
    /// equal peaks than are kept (the stable order), −0; on an increasing log grid, one
    /// with a repeated point and a decreasing one (the paths that cannot assume a strictly
    /// increasing grid).
    #[test]
    fn side_by_side_summaries_equal_the_reference_functions() {
        let n = 700;
        let log: Vec<f64> = (0..n)
            .map(|i| 0.5 * 4000f64.powf(i as f64 / (n - 1) as f64))
            .collect();
        let mut repeated = log.clone();
        repeated[300] = repeated[299];
        let decreasing: Vec<f64> = log.iter().rev().copied().collect();
        let mut rows = vec![[0.0; RESPONSE_LANES]; n];
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for (i, row) in rows.iter_mut().enumerate() {
            for (o, x) in row.iter_mut().take(RESPONSE_COUNT).enumerate() {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                *x = (state >> 11) as f64 / (1u64 << 53) as f64 * (1.0 + o as f64);
                if o == 1 {
                    // Equal peaks every 50 points: more ties than PEAKS_PER_OUTPUT.
                    *x = if i % 50 == 25 { 7.0 } else { 1.0 };
                }
                if o == 2 && (100..104).contains(&i) {
                    *x = 9.0; // a plateau
                }
            }
        }
        rows[123][3] = f64::NAN;
        rows[400][5] = f64::INFINITY;
        rows[401][6] = f64::NEG_INFINITY;
        rows[402][6] = f64::INFINITY;
        for r in rows.iter_mut().skip(200).take(300) {
            r[7] = 1e308; // finite values, infinite sums
        }
        rows[10][8] = -0.0;
        rows[11][8] = -0.0;
        for freq in [&log, &repeated, &decreasing] {
            let (psd, peaks, rms, sums) = summaries(freq, &rows);
            let named: Vec<(String, Vec<f64>)> = (0..RESPONSE_COUNT)
                .map(|o| (format!("r{o}"), rows.iter().map(|r| r[o]).collect()))
                .collect();
            let reference = band_table(freq, &named);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let centres: Vec<f64> = sums.bands.iter().map(|b| b.center_hz).collect();
            assert_eq!(bits(&centres), bits(&reference.center_hz));
            for (o, (_, p)) in named.iter().enumerate() {
                assert_eq!(bits(&psd[o]), bits(p));
                let pk = |v: &[Peak]| {
                    v.iter()
                        .map(|q| (q.frequency_hz.to_bits(), q.psd.to_bits()))
                        .collect::<Vec<_>>()
                };
                assert_eq!(
                    pk(&peaks[o]),
                    pk(&find_peaks(freq, p, PEAKS_PER_OUTPUT)),
                    "{o}"
                );
                assert_eq!(rms[o].to_bits(), trapezoid(freq, p).sqrt().to_bits(), "{o}");
                let band_rms: Vec<f64> = sums.mean_square[o].iter().map(|m| m.sqrt()).collect();
                assert_eq!(bits(&band_rms), bits(&reference.rms.0[o].1), "{o}");
            }
        }
    }
}
