//! Identification as a stage of the monitor: per evaluated passage, the track state fitted
//! to the sensors' Welch spectra ([`fit`]) relative to the declared track state (the
//! configured model with the passage's `TrackState`: generator, pad temperature,
//! irregularity class), so the node, `symtrack replay` and `symtrack identify` identify the
//! same data in the same way.
//!
//! The [`TrackGrid`] is the expensive part (one coupled solve per K0 node and generator
//! state); it is prepared once per declared track state, sample rate and grid layout and
//! kept ([`IdentificationStage`]), so a passage pays only the speed-dependent tail. Fixed
//! wayside sensors are left out: the grid models the vehicle-frame rail response.

use serde::Serialize;

use super::estimate::{IdentifyConfig, TrackStateFit, fit};
use super::grid::{GridSpec, TrackGrid};
use super::passage::passage_data;
use super::sequential::{Cusum, CusumConfig, CusumState, Drift, passage_score};
use super::{IdentifyError, wilks_threshold};
use crate::model::track::Generator;
use crate::monitor::compare::ComparisonConfig;
use crate::monitor::error::MonitorError;
use crate::monitor::results::PassageResult;
use crate::predict::EngineInputs;
use crate::spectra::WelchConfig;

/// Settings of the identification stage (the parameter file's `identification:` section;
/// the configuration layer fills them, tests build them directly).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdentificationSettings {
    /// Whether every evaluated passage is identified (default false).
    pub enabled: bool,
    /// Interval confidence, per-passage false-alarm probability, bin SNR threshold,
    /// whether the flipped generator is tested.
    pub estimate: IdentifyConfig,
    /// Smallest K0 scale on the grid (relative to the declared K0; default 0.5).
    pub k0_scale_min: f64,
    /// Largest K0 scale on the grid (default 2).
    pub k0_scale_max: f64,
    /// Relative K0 step between grid nodes (default 0.04: nodes at 1.04^i).
    pub k0_step: f64,
    /// Lower end of the fitted band (Hz, default 10; raised to the model band's lower end).
    /// The upper end is the model band's (`analysis.fmax_hz`).
    pub fmin_hz: f64,
    /// Lowest passage speed identified (m/s, default 8): sets the grid's fine-frequency
    /// oversampling, so a lower value costs time per passage; slower passages are reported
    /// not identified.
    pub min_speed_mps: f64,
    /// Average run length between false alarms of the across-passage CUSUM (passages,
    /// default 100; [`CusumConfig::for_arl`]).
    pub cusum_arl_passages: f64,
    /// Shift of the per-passage score the CUSUM is tuned to (standard units, default 2:
    /// reference κ = 1; K0 × 0.8 is ≈ 2 standard units for a single car).
    pub cusum_shift: f64,
}

impl Default for IdentificationSettings {
    fn default() -> Self {
        IdentificationSettings {
            enabled: false,
            estimate: IdentifyConfig::default(),
            k0_scale_min: 0.5,
            k0_scale_max: 2.0,
            k0_step: 0.04,
            fmin_hz: 10.0,
            min_speed_mps: 8.0,
            cusum_arl_passages: 100.0,
            cusum_shift: 2.0,
        }
    }
}

impl IdentificationSettings {
    /// Checks every field; the error names it, its value and the allowed range.
    pub fn validate(&self) -> Result<(), MonitorError> {
        let e = &self.estimate;
        wilks_threshold(e.false_alarm_probability).map_err(|_| {
            MonitorError::invalid(
                "false_alarm_probability",
                e.false_alarm_probability,
                "in (0, 0.5)",
            )
        })?;
        if !(e.confidence > 0.0 && e.confidence < 1.0) {
            return Err(MonitorError::invalid(
                "confidence",
                e.confidence,
                "in (0, 1)",
            ));
        }
        if !(e.min_snr.is_finite() && e.min_snr >= 0.0) {
            return Err(MonitorError::invalid("min_snr", e.min_snr, "≥ 0"));
        }
        if !(self.k0_scale_min > 0.0 && self.k0_scale_min <= 1.0) {
            return Err(MonitorError::invalid(
                "k0_scale_min",
                self.k0_scale_min,
                "in (0, 1]",
            ));
        }
        if !(self.k0_scale_max >= 1.0
            && self.k0_scale_max <= 10.0
            && self.k0_scale_max > self.k0_scale_min)
        {
            return Err(MonitorError::invalid(
                "k0_scale_max",
                self.k0_scale_max,
                "in [1, 10] and > k0_scale_min",
            ));
        }
        if !(self.k0_step > 1e-3 && self.k0_step <= 0.5) {
            return Err(MonitorError::invalid(
                "k0_step",
                self.k0_step,
                "in (0.001, 0.5]",
            ));
        }
        if !(self.fmin_hz.is_finite() && self.fmin_hz > 0.0) {
            return Err(MonitorError::invalid("fmin_hz", self.fmin_hz, "> 0 Hz"));
        }
        if !(self.min_speed_mps.is_finite()
            && self.min_speed_mps > 0.5
            && self.min_speed_mps <= 100.0)
        {
            return Err(MonitorError::invalid(
                "min_speed_mps",
                self.min_speed_mps,
                "in (0.5, 100] m/s",
            ));
        }
        if !(self.cusum_shift.is_finite() && self.cusum_shift > 0.0 && self.cusum_shift <= 20.0) {
            return Err(MonitorError::invalid(
                "cusum_shift",
                self.cusum_shift,
                "in (0, 20] standard units",
            ));
        }
        self.cusum_config().map_err(|_| {
            MonitorError::invalid(
                "cusum_arl_passages",
                self.cusum_arl_passages,
                "in [2, 1e9] passages and above the ARL of a zero threshold",
            )
        })?;
        Ok(())
    }

    /// The CUSUM's reference and threshold for `cusum_arl_passages` and `cusum_shift`.
    pub fn cusum_config(&self) -> Result<CusumConfig, IdentifyError> {
        CusumConfig::for_arl(self.cusum_arl_passages, self.cusum_shift)
    }

    /// The grid layout for records at `sample_rate_hz` analysed with `welch`, around a
    /// track whose rail output point is `sensor_offset_m`, with `alternative` as the
    /// flipped generator when the declared track has none, over the model band of
    /// `comparison`.
    pub fn grid_spec(
        &self,
        sample_rate_hz: f64,
        welch: &WelchConfig,
        sensor_offset_m: f64,
        alternative: Generator,
        comparison: &ComparisonConfig,
    ) -> GridSpec {
        let mut spec = GridSpec::new(sample_rate_hz, welch.segment_len, alternative);
        spec.window = welch.window;
        spec.fmax_hz = comparison.model_fmax_hz;
        spec.fmin_hz = self.fmin_hz.max(comparison.model_fmin_hz);
        spec.k0_scale_min = self.k0_scale_min;
        spec.k0_scale_max = self.k0_scale_max;
        spec.ln_k0_step = (1.0 + self.k0_step).ln();
        spec.sensor_offsets_m = vec![sensor_offset_m];
        spec.min_speed_mps = self.min_speed_mps;
        spec
    }
}

/// The identification of one passage, part of its [`PassageResult`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PassageIdentification {
    /// Sensors whose spectra entered the fit.
    pub sensors: Vec<String>,
    /// Sensors left out, with the reason.
    pub skipped_sensors: Vec<(String, String)>,
    /// The estimate and the test (`None`: not identified, see `error`).
    pub fit: Option<TrackStateFit>,
    /// Why the passage was not identified.
    pub error: Option<String>,
    /// Declared pad K0 the scale is relative to (N/m), at the declared pad temperature
    /// (through the temperature table when one is configured).
    pub declared_k0_n_per_m: f64,
    /// Whether the declared state has the generator on the rail.
    pub declared_generator: bool,
    /// CUSUM across passages on the declared state ([`super::sequential`]): the larger of
    /// the two sums after this passage (standard units; `None`: not identified, or the
    /// CUSUM could not be set up).
    pub sequential_statistic: Option<f64>,
    /// The CUSUM after this passage, with its threshold and any drift alarm it raised
    /// (the sums restart after an alarm and whenever the declared state changes).
    pub sequential: Option<SequentialState>,
}

/// The across-passage CUSUM after one passage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SequentialState {
    /// Sums and score of the passage.
    pub state: CusumState,
    /// Decision threshold h (standard units).
    pub threshold: f64,
}

impl PassageIdentification {
    /// Whether the test rejected "as declared" for this passage.
    pub fn changed(&self) -> bool {
        self.fit.as_ref().is_some_and(|f| f.glrt.changed)
    }

    /// The drift the across-passage CUSUM signalled at this passage, if any.
    pub fn drift(&self) -> Option<Drift> {
        self.sequential.and_then(|s| s.state.alarm)
    }
}

/// What the CUSUM's scores are relative to: the declared generator and the configured
/// (reference-temperature) pad K0. Each score is standardised against the state declared
/// for its own passage, so a pad-temperature change does not restart the sums; a declared
/// generator change or a recalibrated K0 (maintenance) does.
type CusumKey = (bool, u64);

/// What one grid was prepared for: the declared model, the records' sample rate and the
/// layout.
type GridKey = (EngineInputs, GridSpec);

/// The stage: the settings and the grid of the last declared track state.
#[derive(Clone, Debug)]
pub struct IdentificationStage {
    settings: IdentificationSettings,
    /// A failed preparation is kept too: every passage on that state would fail the same way.
    grid: Option<(GridKey, Result<TrackGrid, IdentifyError>)>,
    /// The CUSUM and what it accumulates relative to (`None` until the first fit).
    cusum: Option<(CusumKey, Cusum)>,
}

impl IdentificationStage {
    /// A stage with `settings` (validated by the caller).
    pub fn new(settings: IdentificationSettings) -> IdentificationStage {
        IdentificationStage {
            settings,
            grid: None,
            cusum: None,
        }
    }

    /// Settings.
    pub fn settings(&self) -> &IdentificationSettings {
        &self.settings
    }

    /// Prepares the grid for `base` and `spec` unless it is there.
    pub fn prepare(&mut self, base: &EngineInputs, spec: &GridSpec) {
        if self
            .grid
            .as_ref()
            .is_none_or(|((b, s), _)| b != base || s != spec)
        {
            let grid = TrackGrid::prepare(base, spec);
            self.grid = Some(((base.clone(), spec.clone()), grid));
        }
    }

    /// The sample rate and model of the grid last prepared, to re-prepare it ahead of the
    /// next passage when the declared track state changes.
    pub fn prepared_rate_hz(&self) -> Option<f64> {
        self.grid.as_ref().map(|((_, s), _)| s.sample_rate_hz)
    }

    /// Identifies `result` relative to the declared model `base` (`alternative`: the
    /// generator the flipped state puts on the rail when `base` has none). Sensors for which
    /// `excluded` gives a reason are left out; the grid's sample rate is that of the first
    /// remaining sensor.
    pub fn identify(
        &mut self,
        base: &EngineInputs,
        alternative: Generator,
        result: &PassageResult,
        welch: &WelchConfig,
        comparison: &ComparisonConfig,
        excluded: &dyn Fn(&str) -> Option<String>,
    ) -> PassageIdentification {
        let mut out = PassageIdentification {
            sensors: Vec::new(),
            skipped_sensors: Vec::new(),
            fit: None,
            error: None,
            declared_k0_n_per_m: base.track.pad.effective_k0_and_exponent().0,
            declared_generator: base.track.generator.is_some(),
            sequential_statistic: None,
            sequential: None,
        };
        let mut input = result.clone();
        input.sensors.retain(|s| match excluded(&s.sensor_id) {
            Some(why) => {
                out.skipped_sensors.push((s.sensor_id.clone(), why));
                false
            }
            None => true,
        });
        let Some(fs) = input.sensors.first().map(|s| s.sample_rate_hz) else {
            out.error = Some("no sensor with data to identify from".into());
            return out;
        };
        let spec =
            self.settings
                .grid_spec(fs, welch, base.sensor_offset_m, alternative, comparison);
        self.prepare(base, &spec);
        let Some((_, Ok(grid))) = &self.grid else {
            if let Some((_, Err(e))) = &self.grid {
                out.error = Some(e.to_string());
            }
            return out;
        };
        let cfg = &self.settings.estimate;
        match passage_data(grid, &input, welch, comparison.noise_floor_psd, cfg.min_snr) {
            Ok((data, skipped)) => {
                out.sensors = input
                    .sensors
                    .iter()
                    .map(|s| s.sensor_id.clone())
                    .filter(|s| !skipped.iter().any(|(k, _)| k == s))
                    .collect();
                out.skipped_sensors
                    .extend(skipped.into_iter().map(|(s, e)| (s, e.to_string())));
                match fit(grid, std::slice::from_ref(&data), cfg) {
                    Ok(f) => {
                        out.sequential = self.sequential(base, &f);
                        out.sequential_statistic =
                            out.sequential.map(|s| s.state.upper.max(s.state.lower));
                        out.fit = Some(f);
                    }
                    Err(e) => out.error = Some(e.to_string()),
                }
            }
            Err(e) => out.error = Some(e.to_string()),
        }
        out
    }

    /// Adds `fit` to the CUSUM, restarting it when the declared generator or the configured
    /// K0 changed since the last identified passage ([`CusumKey`]). A passage whose best state
    /// has the generator flipped is not added (its pad statistic is computed under a
    /// misspecified generator; the per-passage test reports it): the sums are returned as
    /// they stand, with a non-finite score.
    fn sequential(&mut self, base: &EngineInputs, fit: &TrackStateFit) -> Option<SequentialState> {
        let key = (
            base.track.generator.is_some(),
            base.track.pad.k0_n_per_m.to_bits(),
        );
        if self.cusum.as_ref().is_none_or(|(k, _)| *k != key) {
            let cusum = Cusum::new(self.settings.cusum_config().ok()?).ok()?;
            self.cusum = Some((key, cusum));
        }
        let (_, cusum) = self.cusum.as_mut()?;
        let threshold = cusum.config().threshold;
        let score = if fit.generator_changed {
            f64::NAN
        } else {
            passage_score(fit)
        };
        Some(SequentialState {
            state: cusum.update_score(score),
            threshold,
        })
    }
}
