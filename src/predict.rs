//! The prediction pipeline shared by the CLI and the node: build the coupled model for one
//! speed, evaluate the pseudo responses on a frequency grid, and summarise them as PSDs,
//! peaks and 1/3-octave bands.

use crate::config::EngineInputs;
use crate::model::irregularity::Extrapolate;
use crate::model::pem::{
    CondensedFrequency, CoupledModel, PseudoResponse, SolveError, TrackMethod, pseudo_excitation,
};
use crate::model::track::Track;
use crate::model::vehicle::Vehicle;
use crate::spectra::bands::band_mean_square_on_increasing_grid;
use crate::spectra::{BandKind, bands_between};
use serde::ser::{Serialize, SerializeMap, Serializer};
use std::f64::consts::PI;

/// Schema tag of `predict --json`.
pub const PREDICT_SCHEMA: &str = "symtrack.predict/1";

/// Frequency grid (Hz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrequencyGrid {
    pub fmin_hz: f64,
    pub fmax_hz: f64,
    pub points: usize,
    pub log: bool,
}

impl FrequencyGrid {
    pub fn frequencies(&self) -> Vec<f64> {
        let n = self.points.max(2);
        (0..n)
            .map(|i| {
                let s = i as f64 / (n - 1) as f64;
                if self.log {
                    self.fmin_hz * (self.fmax_hz / self.fmin_hz).powf(s)
                } else {
                    self.fmin_hz + s * (self.fmax_hz - self.fmin_hz)
                }
            })
            .collect()
    }
}

/// A response the engine reports: JSON name, unit, and how it is read from the pseudo
/// response (accelerations are −ω² × displacement).
#[derive(Clone, Copy, Debug)]
pub struct Output {
    pub name: &'static str,
    pub unit: &'static str,
    source: Source,
}

#[derive(Clone, Copy, Debug)]
enum Source {
    Vehicle(usize),
    RailContact(usize),
    RailSensor,
    Force(usize),
}

const ACC: &str = "(m/s^2)^2/Hz";
const ANG: &str = "(rad/s^2)^2/Hz";
const FORCE: &str = "N^2/Hz";

/// All outputs, in the order of the JSON schema.
pub const OUTPUTS: [Output; 19] = [
    Output {
        name: "car_body_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(0),
    },
    Output {
        name: "car_body_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(1),
    },
    Output {
        name: "bogie1_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(2),
    },
    Output {
        name: "bogie1_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(3),
    },
    Output {
        name: "bogie2_bounce_accel",
        unit: ACC,
        source: Source::Vehicle(4),
    },
    Output {
        name: "bogie2_pitch_accel",
        unit: ANG,
        source: Source::Vehicle(5),
    },
    Output {
        name: "wheelset1_accel",
        unit: ACC,
        source: Source::Vehicle(6),
    },
    Output {
        name: "wheelset2_accel",
        unit: ACC,
        source: Source::Vehicle(7),
    },
    Output {
        name: "wheelset3_accel",
        unit: ACC,
        source: Source::Vehicle(8),
    },
    Output {
        name: "wheelset4_accel",
        unit: ACC,
        source: Source::Vehicle(9),
    },
    Output {
        name: "rail_contact1_accel",
        unit: ACC,
        source: Source::RailContact(0),
    },
    Output {
        name: "rail_contact2_accel",
        unit: ACC,
        source: Source::RailContact(1),
    },
    Output {
        name: "rail_contact3_accel",
        unit: ACC,
        source: Source::RailContact(2),
    },
    Output {
        name: "rail_contact4_accel",
        unit: ACC,
        source: Source::RailContact(3),
    },
    Output {
        name: "rail_sensor_accel",
        unit: ACC,
        source: Source::RailSensor,
    },
    Output {
        name: "contact_force1",
        unit: FORCE,
        source: Source::Force(0),
    },
    Output {
        name: "contact_force2",
        unit: FORCE,
        source: Source::Force(1),
    },
    Output {
        name: "contact_force3",
        unit: FORCE,
        source: Source::Force(2),
    },
    Output {
        name: "contact_force4",
        unit: FORCE,
        source: Source::Force(3),
    },
];

impl Output {
    /// PSD value of this output from one pseudo response.
    fn psd(&self, r: &PseudoResponse) -> f64 {
        let w2 = (2.0 * PI * r.freq_hz).powi(2);
        let acc = |z: num_complex::Complex64| w2 * w2 * z.norm_sqr();
        match self.source {
            Source::Vehicle(i) => acc(r.vehicle[i]),
            Source::RailContact(i) => acc(r.rail_contact[i]),
            Source::RailSensor => acc(r.rail_sensor),
            Source::Force(i) => r.contact_force[i].norm_sqr(),
        }
    }
}

/// Looks an output up by its JSON name.
pub fn output(name: &str) -> Option<&'static Output> {
    OUTPUTS.iter().find(|o| o.name == name)
}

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

/// Pseudo responses on a grid.
pub fn pseudo_responses(
    model: &CoupledModel,
    freq_hz: &[f64],
) -> Result<Vec<PseudoResponse>, SolveError> {
    freq_hz.iter().map(|&f| model.pseudo_response(f)).collect()
}

/// Builds the coupled model for `inputs` at `speed_mps`.
pub fn coupled_model(inputs: &EngineInputs, speed_mps: f64) -> Result<CoupledModel, SolveError> {
    CoupledModel::new(
        inputs.vehicle,
        inputs.hertz_n_per_m,
        &inputs.track,
        inputs.track_method,
        inputs.irregularity.clone(),
        speed_mps,
        inputs.contact_phase_m,
        inputs.sensor_offset_m,
    )
}

/// Number of peaks reported per output.
pub const PEAKS_PER_OUTPUT: usize = 5;

/// Runs the prediction at `speed_mps` on `grid`.
pub fn predict(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
) -> Result<Prediction, SolveError> {
    let freq = grid.frequencies();
    let model = coupled_model(inputs, speed_mps)?;
    let responses = pseudo_responses(&model, &freq)?;
    Ok(summarise(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        freq,
        &responses,
    ))
}

/// The speed-independent part of [`predict`] for one track state on one grid: per grid
/// frequency the rail receptances at the four contacts and the sensor, the condensed vehicle
/// and the factorised coupled 4×4 matrix ([`CondensedFrequency`]).
///
/// The vehicle stands on the track and the irregularity moves under it (physics.md §9), so
/// none of this depends on the speed; the speed (and the irregularity spectrum) enter only
/// through the pseudo excitation r̃ = √S_r(f; v) e^{−iωt_j(v)}. Prepare once per track state
/// (generator, pad temperature, configuration) and call [`predict_prepared`] per passage.
///
/// Valid for the inputs it was built from, except `speed_mps` and `irregularity`:
/// [`matches`](Self::matches) tells. Every track method is supported (finite-element
/// receptances are speed-independent too).
#[derive(Clone, Debug)]
pub struct PreparedTrack {
    track: Track,
    vehicle: Vehicle,
    hertz_n_per_m: f64,
    track_method: TrackMethod,
    contact_phase_m: f64,
    sensor_offset_m: f64,
    grid: FrequencyGrid,
    freq: Vec<f64>,
    condensed: Vec<CondensedFrequency>,
}

impl PreparedTrack {
    /// Evaluates the receptances and the vehicle condensation on every frequency of `grid`
    /// (the cost of a full prediction minus the per-speed tail). Fails with the error
    /// [`predict`] would give for these inputs at any speed: the first failing frequency,
    /// in grid order, receptance before vehicle.
    pub fn new(inputs: &EngineInputs, grid: &FrequencyGrid) -> Result<PreparedTrack, SolveError> {
        let freq = grid.frequencies();
        // The speed only sets `CoupledModel::speed_mps`, which the track and vehicle parts
        // never read.
        let model = coupled_model(inputs, inputs.speed_mps)?;
        let condensed = freq
            .iter()
            .map(|&f| {
                let (h, hs) = model.track_receptance(f)?;
                model.condense(f, &h, &hs)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(PreparedTrack {
            track: inputs.track.clone(),
            vehicle: inputs.vehicle,
            hertz_n_per_m: inputs.hertz_n_per_m,
            track_method: inputs.track_method,
            contact_phase_m: inputs.contact_phase_m,
            sensor_offset_m: inputs.sensor_offset_m,
            grid: *grid,
            freq,
            condensed,
        })
    }

    /// Whether this preparation holds for `inputs` on `grid` (everything that determines
    /// it compares equal; speed and irregularity are free).
    pub fn matches(&self, inputs: &EngineInputs, grid: &FrequencyGrid) -> bool {
        self.grid == *grid
            && self.track == inputs.track
            && self.vehicle == inputs.vehicle
            && self.hertz_n_per_m == inputs.hertz_n_per_m
            && self.track_method == inputs.track_method
            && self.contact_phase_m == inputs.contact_phase_m
            && self.sensor_offset_m == inputs.sensor_offset_m
    }

    /// The grid frequencies (Hz).
    pub fn frequencies(&self) -> &[f64] {
        &self.freq
    }

    /// Per-frequency condensed quantities, in grid order.
    pub fn condensed(&self) -> &[CondensedFrequency] {
        &self.condensed
    }
}

/// [`predict`] from a [`PreparedTrack`]: only the per-speed work (pseudo excitation, 4×4
/// back-substitution, PSDs, peaks, bands). Bit-identical to `predict(inputs, speed_mps,
/// grid, pad_valid_max_hz)`: the prepared quantities are the operands `predict` computes
/// on its way (same functions, same arguments), and the per-speed tail runs the same
/// operations in the same order. If `prepared` does not [match](PreparedTrack::matches)
/// `inputs` and `grid`, falls back to [`predict`].
pub fn predict_prepared(
    prepared: &PreparedTrack,
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
) -> Result<Prediction, SolveError> {
    if !prepared.matches(inputs, grid) {
        return predict(inputs, speed_mps, grid, pad_valid_max_hz);
    }
    let responses = prepared
        .condensed
        .iter()
        .map(|c| {
            c.solve(pseudo_excitation(
                &inputs.vehicle,
                &inputs.irregularity,
                speed_mps,
                c.freq_hz,
            ))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(summarise(
        inputs,
        speed_mps,
        grid,
        pad_valid_max_hz,
        prepared.freq.clone(),
        &responses,
    ))
}

/// PSDs, peaks, bands and warnings from the pseudo responses on `freq`.
fn summarise(
    inputs: &EngineInputs,
    speed_mps: f64,
    grid: &FrequencyGrid,
    pad_valid_max_hz: f64,
    freq: Vec<f64>,
    responses: &[PseudoResponse],
) -> Prediction {
    let mut psd = Vec::with_capacity(OUTPUTS.len());
    for o in &OUTPUTS {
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
        crate::model::pem::TrackMethod::Symplectic => "symplectic".to_string(),
        crate::model::pem::TrackMethod::Fem { spans } => format!("fem ({spans} spans)"),
        crate::model::pem::TrackMethod::Rigid => "rigid".to_string(),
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
            OUTPUTS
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
    use crate::model::pad::PadDamping;
    use crate::model::pem::TrackMethod;
    use std::path::Path;

    fn paper(generator: bool) -> EngineInputs {
        crate::config::load(
            Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/paper.yaml")),
            &[],
        )
        .unwrap()
        .build(Some(generator))
    }

    /// Bit-for-bit equality of two predictions: every f64 compared by its bits (NaN bands
    /// included), strings and labels by value.
    fn assert_bit_identical(a: &Prediction, b: &Prediction, what: &str) {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.frequency_hz), bits(&b.frequency_hz), "{what}: grid");
        assert_eq!(a.psd.0.len(), b.psd.0.len());
        for ((na, pa), (nb, pb)) in a.psd.0.iter().zip(&b.psd.0) {
            assert_eq!(na, nb);
            assert_eq!(bits(pa), bits(pb), "{what}: psd {na}");
        }
        for ((na, pa), (_, pb)) in a.bands.mean_psd.0.iter().zip(&b.bands.mean_psd.0) {
            assert_eq!(bits(pa), bits(pb), "{what}: band mean {na}");
        }
        for ((na, pa), (_, pb)) in a.bands.rms.0.iter().zip(&b.bands.rms.0) {
            assert_eq!(bits(pa), bits(pb), "{what}: band rms {na}");
        }
        for ((na, ra), (_, rb)) in a.rms.0.iter().zip(&b.rms.0) {
            assert_eq!(ra.to_bits(), rb.to_bits(), "{what}: rms {na}");
        }
        for ((na, pa), (_, pb)) in a.peaks.0.iter().zip(&b.peaks.0) {
            let pk = |v: &[Peak]| {
                v.iter()
                    .map(|p| (p.frequency_hz.to_bits(), p.psd.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(pk(pa), pk(pb), "{what}: peaks {na}");
        }
        assert_eq!(a.bands.label, b.bands.label);
        assert_eq!(bits(&a.bands.center_hz), bits(&b.bands.center_hz));
        assert_eq!(a.warnings, b.warnings, "{what}: warnings");
        assert_eq!(
            (
                a.schema,
                a.speed_mps.to_bits(),
                a.generator,
                &a.track_method
            ),
            (
                b.schema,
                b.speed_mps.to_bits(),
                b.generator,
                &b.track_method
            )
        );
        assert_eq!(
            a.hertz_stiffness_n_per_m.to_bits(),
            b.hertz_stiffness_n_per_m.to_bits()
        );
    }

    const GRID: FrequencyGrid = FrequencyGrid {
        fmin_hz: 0.5,
        fmax_hz: 2500.0,
        points: 512,
        log: true,
    };

    /// The prepared path must reproduce `predict` exactly: it evaluates the same functions
    /// on the same operands (receptances and condensation are speed-independent), so any
    /// difference at all, even one ulp, would mean a speed-dependent quantity was cached or
    /// frequencies were mismatched. Speeds span the monitor's accepted range.
    #[test]
    fn prepared_prediction_is_bit_identical_to_predict() {
        let speeds = [0.5, 13.9, 22.2, 41.7, 83.3, 150.0];
        for generator in [false, true] {
            let inputs = paper(generator);
            let prepared = PreparedTrack::new(&inputs, &GRID).unwrap();
            assert!(prepared.matches(&inputs, &GRID));
            for v in speeds {
                let a = predict(&inputs, v, &GRID, 1000.0).unwrap();
                let b = predict_prepared(&prepared, &inputs, v, &GRID, 1000.0).unwrap();
                assert_bit_identical(&a, &b, &format!("generator {generator}, {v} m/s"));
            }
            // The irregularity is free too (the monitor switches class per track state).
            let mut other = inputs.clone();
            other.irregularity.spectrum = crate::model::irregularity::Spectrum::GermanHigh;
            assert!(prepared.matches(&other, &GRID));
            let a = predict(&other, 30.0, &GRID, 1000.0).unwrap();
            let b = predict_prepared(&prepared, &other, 30.0, &GRID, 1000.0).unwrap();
            assert_bit_identical(&a, &b, "German high irregularity");
        }
    }

    /// Same, over pad damping models (viscous is the paper's; undamped pads take the
    /// limiting-absorption branch of the symplectic solver; causal) and the other track
    /// methods: the finite-element rail (small grid, 50 spans — its cost) and the rigid rail.
    /// A failing preparation gives the error `predict` gives.
    #[test]
    fn prepared_prediction_is_bit_identical_for_damping_models_and_track_methods() {
        let base = paper(true);
        let mut cases = Vec::new();
        for damping in [
            PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: 0.0,
                loss_factor: 0.0,
            },
            PadDamping::ViscousHysteretic {
                viscous_n_s_per_m: 0.0,
                loss_factor: 0.25,
            },
            PadDamping::Causal,
        ] {
            let mut i = base.clone();
            i.track.pad.damping = damping;
            cases.push((format!("{damping:?}"), i, GRID));
        }
        let small = FrequencyGrid {
            fmin_hz: 1.0,
            fmax_hz: 2000.0,
            points: 48,
            log: true,
        };
        let mut fem = base.clone();
        fem.track_method = TrackMethod::Fem { spans: 30 };
        assert_eq!(
            PreparedTrack::new(&fem, &small).unwrap_err(),
            predict(&fem, 20.0, &small, 1000.0).unwrap_err(),
            "30 spans are shorter than the vehicle"
        );
        fem.track_method = TrackMethod::Fem { spans: 50 };
        cases.push(("fem".into(), fem, small));
        let mut rigid = base.clone();
        rigid.track_method = TrackMethod::Rigid;
        cases.push(("rigid".into(), rigid, GRID));
        for (name, inputs, grid) in cases {
            let prepared = PreparedTrack::new(&inputs, &grid).unwrap();
            for v in [8.0, 55.0, 120.0] {
                let a = predict(&inputs, v, &grid, 1000.0).unwrap();
                let b = predict_prepared(&prepared, &inputs, v, &grid, 1000.0).unwrap();
                assert_bit_identical(&a, &b, &format!("{name}, {v} m/s"));
            }
        }
    }

    /// A preparation for another track state (generator off), grid or method is detected
    /// and `predict_prepared` falls back to the full prediction instead of mixing states.
    #[test]
    fn mismatched_preparation_falls_back_to_predict() {
        let off = paper(false);
        let on = paper(true);
        let prepared = PreparedTrack::new(&off, &GRID).unwrap();
        assert!(!prepared.matches(&on, &GRID));
        let other_grid = FrequencyGrid {
            points: 300,
            ..GRID
        };
        assert!(!prepared.matches(&off, &other_grid));
        let mut warm = on.clone();
        warm.track.pad.k0_n_per_m *= 0.8;
        assert!(!prepared.matches(&warm, &GRID));
        let a = predict(&on, 40.0, &GRID, 1000.0).unwrap();
        let b = predict_prepared(&prepared, &on, 40.0, &GRID, 1000.0).unwrap();
        assert_bit_identical(&a, &b, "fallback");
        let c = predict_prepared(&prepared, &on, 40.0, &other_grid, 1000.0).unwrap();
        assert_eq!(c.frequency_hz.len(), 300);
    }

    /// Independent reference for the prepared path: the rail-sensor and wheelset PSDs at a
    /// few grid frequencies recomputed from the full 14×14 block system of physics.md §9.2
    /// ([`CoupledModel::solve_block`], no condensation, no caching) with receptances from a
    /// model built at the passage speed. Tolerance 1e-8 relative on the PSD: the two solves
    /// differ only by round-off (tests/pem.rs bounds the amplitudes at 1e-9, PSD ≈ 2×).
    #[test]
    fn prepared_prediction_matches_the_block_system() {
        let inputs = paper(true);
        let prepared = PreparedTrack::new(&inputs, &GRID).unwrap();
        for v in [15.0, 60.0, 110.0] {
            let pred = predict_prepared(&prepared, &inputs, v, &GRID, 1000.0).unwrap();
            let model = coupled_model(&inputs, v).unwrap();
            for i in (0..GRID.points).step_by(37) {
                let f = pred.frequency_hz[i];
                let (h, hs) = model.track_receptance(f).unwrap();
                let r = model.pseudo_excitation(f);
                let b = model.solve_block(f, &h, &hs, r).unwrap();
                let w4 = (2.0 * PI * f).powi(4);
                for (name, reference) in [
                    ("rail_sensor_accel", w4 * b.rail_sensor.norm_sqr()),
                    ("wheelset1_accel", w4 * b.vehicle[6].norm_sqr()),
                    ("contact_force3", b.contact_force[2].norm_sqr()),
                    ("car_body_bounce_accel", w4 * b.vehicle[0].norm_sqr()),
                ] {
                    let got = pred.psd_of(name).unwrap()[i];
                    let rel = (got - reference).abs() / reference;
                    assert!(
                        rel <= 1e-8,
                        "{name} at {f} Hz, {v} m/s: {got} vs {reference}"
                    );
                }
            }
        }
    }
}
