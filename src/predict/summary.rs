//! A prediction's result (`symtrack.predict/1`): PSDs of every response on the grid, peaks,
//! overall RMS and 1/3-octave band summaries, with the validity warnings.

use super::grid::FrequencyGrid;
use super::inputs::EngineInputs;
use super::responses::RESPONSES;
use crate::model::irregularity::Extrapolate;
use crate::model::pem::{PseudoResponse, TrackMethod};
use crate::spectra::bands::band_mean_square_on_increasing_grid;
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

/// PSDs, peaks, bands and warnings from the pseudo responses on `freq`.
pub(super) fn summarise(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
    freq: Vec<f64>,
    responses: &[PseudoResponse],
) -> Prediction {
    let mut psd = Vec::with_capacity(RESPONSES.len());
    for o in &RESPONSES {
        psd.push((
            o.name.to_string(),
            responses.iter().map(|r| o.psd(r)).collect::<Vec<f64>>(),
        ));
    }
    let peaks = psd
        .iter()
        .map(|(n, p)| (n.clone(), find_peaks(&freq, p, PEAKS_PER_OUTPUT)))
        .collect();
    let rms = psd
        .iter()
        .map(|(n, p)| (n.clone(), trapezoid(&freq, p).sqrt()))
        .collect();
    let bands = band_table(&freq, &psd);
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
