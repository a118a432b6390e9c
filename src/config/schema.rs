//! The parameter-file schema. Key names carry their SI unit; physical parameters are
//! required, numerical settings have the defaults documented on each field.
#![allow(non_snake_case)]

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamFile {
    pub symtrack: NodeSection,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeSection {
    pub ros__parameters: Params,
}

/// All parameters (the content of `symtrack.ros__parameters`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    pub track: TrackConfig,
    pub vehicle: VehicleConfig,
    pub contact: ContactConfig,
    pub irregularity: IrregularityConfig,
    #[serde(default)]
    pub analysis: AnalysisConfig,
    #[serde(default)]
    pub modes: ModesConfig,
    /// Measured-spectrum statistics and the deviation rule (Welch, bands, bounds); all
    /// fields have defaults, see [`crate::spectra::SpectraConfig`].
    #[serde(default)]
    pub monitoring: crate::spectra::SpectraConfig,
    /// The monitoring node and the replay pipeline (names, topics, QoS, recording); all
    /// fields have defaults, see [`crate::config::NodeConfig`].
    #[serde(default)]
    pub node: super::NodeConfig,
    /// Fixed wayside rail sensors and the pass-by prediction; all fields have defaults, see
    /// [`crate::config::WaysideConfig`].
    #[serde(default)]
    pub wayside: super::WaysideConfig,
    /// The train the wayside prediction assumes when a `TrainPassage` does not say; all
    /// fields have defaults (one car), see [`crate::config::ConsistConfig`].
    #[serde(default)]
    pub consist: super::ConsistConfig,
    /// Per-passage identification of the track state in the monitor; all fields have
    /// defaults (off), see [`crate::config::IdentificationConfig`].
    #[serde(default)]
    pub identification: super::IdentificationConfig,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackConfig {
    pub rail: RailConfig,
    /// Distance between rail seats l (m).
    pub support_spacing_m: f64,
    /// Hermite elements per span (default 7 = the paper's 16 DOFs per substructure).
    #[serde(default = "default_elements")]
    pub elements_per_span: usize,
    /// How the infinite-track solver represents the rail within a span: `elements` (chains of
    /// `elements_per_span` Hermite elements, the paper's substructure; default) or `exact`
    /// (closed-form Euler–Bernoulli span, the elements' converged limit, ≈ 2.5× faster).
    #[serde(default)]
    pub span_model: SpanModelKind,
    pub pad: PadConfig,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sleeper: Option<SleeperConfig>,
    pub generator: GeneratorConfig,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
}

fn default_elements() -> usize {
    7
}

/// Rail representation within a span (see [`TrackConfig::span_model`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpanModelKind {
    #[default]
    Elements,
    Exact,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RailConfig {
    pub youngs_modulus_pa: f64,
    pub second_moment_m4: f64,
    pub mass_per_length_kg_per_m: f64,
    /// Structural loss factor η_r (default 0).
    #[serde(default)]
    pub loss_factor: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingModel {
    /// k* = K(f) + iωc.
    Viscous,
    /// k* = K(f)(1 + iη).
    Hysteretic,
    /// k* = K(f)(1 + iη) + iωc.
    ViscousHysteretic,
    /// k* = K(f)(1 + i tan(kπ/2)).
    Causal,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PadConfig {
    /// Low-frequency stiffness K0 per rail seat (N/m).
    pub k0_n_per_m: f64,
    /// Frequency at which K0 was measured (Hz).
    pub f0_hz: f64,
    /// Log–log slope k of K(f).
    pub exponent: f64,
    pub damping_model: DampingModel,
    /// Viscous pad damping c per rail seat (N·s/m; default 0).
    #[serde(default)]
    pub viscous_damping_n_s_per_m: f64,
    /// Hysteretic loss factor η (default 0).
    #[serde(default)]
    pub loss_factor: f64,
    /// Highest frequency of the pad measurements; above it the law is extrapolated and
    /// reported (Hz, default 1000).
    #[serde(default = "default_valid_max")]
    pub valid_max_hz: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature: Option<TemperatureConfig>,
}

fn default_valid_max() -> f64 {
    1000.0
}

/// Optional pad temperature table (scales K0 and k, linearly interpolated).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemperatureConfig {
    pub enabled: bool,
    /// Pad temperature (°C).
    pub temperature_c: f64,
    /// Table temperatures (°C), increasing.
    pub table_c: Vec<f64>,
    /// K0 multiplier at each table temperature.
    pub k0_scale: Vec<f64>,
    /// Exponent multiplier at each table temperature.
    pub exponent_scale: Vec<f64>,
}

/// Optional sleeper layer (not the paper's rigid-foundation case).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SleeperConfig {
    pub enabled: bool,
    /// Sleeper mass per rail seat (kg).
    pub mass_kg: f64,
    /// Foundation stiffness per rail seat (N/m).
    pub foundation_stiffness_n_per_m: f64,
    /// Foundation damping per rail seat (N·s/m).
    pub foundation_damping_n_s_per_m: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeneratorConfig {
    pub enabled: bool,
    /// Added mass per length Δm (kg/m).
    pub added_mass_kg_per_m: f64,
    /// Added second moment of area ΔI (m⁴).
    pub added_second_moment_m4: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationMethod {
    Spacing,
    PadStiffness,
    None,
}

/// Record of how the track was calibrated to a target frequency (docs/model.md, "Calibration of the support spacing"). The
/// derived value is recomputed on load and must agree to 0.1 %.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    pub target: String,
    pub target_value_hz: f64,
    pub method: CalibrationMethod,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub derived_spacing_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub derived_k0_n_per_m: Option<f64>,
    #[serde(default)]
    pub note: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VehicleConvention {
    /// Masses and inertias of the whole vehicle; the code halves them for one rail.
    FullVehicle,
    /// Already per rail.
    PerRail,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    pub convention: VehicleConvention,
    pub car_body_mass_kg: f64,
    pub car_body_pitch_inertia_kg_m2: f64,
    pub bogie_mass_kg: f64,
    pub bogie_pitch_inertia_kg_m2: f64,
    pub wheelset_mass_kg: f64,
    /// Per axle box (N/m).
    pub primary_stiffness_n_per_m: f64,
    pub primary_damping_n_s_per_m: f64,
    /// Per air spring, one per bogie side (N/m).
    pub secondary_stiffness_n_per_m: f64,
    pub secondary_damping_n_s_per_m: f64,
    /// l_c (m).
    pub half_bogie_distance_m: f64,
    /// l_t (m).
    pub half_wheelbase_m: f64,
    pub speed_mps: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactStiffness {
    /// Linearise Zhai's Hertz law at the static wheel load.
    Hertz,
    /// Use `stiffness_n_per_m` as given.
    Given,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TreadKind {
    Conical,
    Worn,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    pub stiffness: ContactStiffness,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness_n_per_m: Option<f64>,
    pub wheel_radius_m: f64,
    pub tread: TreadKind,
    /// Static load per wheel (N); derived from the vehicle masses when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_wheel_load_n: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpectrumKind {
    Aar,
    GermanLow,
    GermanHigh,
    ChineseBallastless,
    Table,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExtrapolateKind {
    None,
    Formula,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Abscissa {
    SpatialFrequencyPerM,
    WavelengthM,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PsdUnit {
    /// m²/(1/m)
    M2PerInvM,
    /// mm²/(1/m)
    Mm2PerInvM,
    /// cm²/(1/m)
    Cm2PerInvM,
}

/// CSV table of a one-sided spatial PSD: two columns, abscissa and PSD.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableConfig {
    /// CSV path, relative to the parameter file.
    pub file: PathBuf,
    pub abscissa: Abscissa,
    pub psd_unit: PsdUnit,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IrregularityConfig {
    pub spectrum: SpectrumKind,
    /// AAR grade 1–6 (6 = best track), for spectrum = aar.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grade: Option<u8>,
    /// Outside the valid wavelength range: none (S = 0) or formula (evaluate anyway).
    pub extrapolate: ExtrapolateKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<TableConfig>,
    /// Short-wave combined wheel + rail roughness used below the crossover wavelength
    /// (docs/model.md, "Short-wave roughness"); absent: the spectrum above is used at all
    /// wavelengths (the paper set).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roughness: Option<RoughnessConfig>,
    /// Attenuation of short wavelengths by the finite contact patch; absent or disabled: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_filter: Option<ContactFilterConfig>,
}

/// Rail roughness source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RailRoughnessKind {
    /// ISO 3095:2013 limit spectrum of the acoustic reference track (a very smooth rail).
    Iso3095Limit,
    /// Measured band levels from `rail_table`.
    Table,
}

/// Wheel roughness source, combined incoherently with the rail's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WheelRoughnessKind {
    /// Rail roughness alone (or a table that is already wheel + rail).
    None,
    /// CNOSSOS-EU (2015) wheel, cast-iron tread brakes.
    CastIronBlocks,
    /// CNOSSOS-EU (2015) wheel, composite tread brakes.
    CompositeBlocks,
    /// CNOSSOS-EU (2015) wheel, disc brakes only (metro cars).
    DiscBraked,
    /// Measured band levels from `wheel_table`.
    Table,
}

/// Unit of a band-level table's first column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BandAbscissaKind {
    WavelengthM,
    WavelengthCm,
    WavelengthMm,
    SpatialFrequencyPerM,
}

/// CSV of one-third-octave roughness levels: band centre, level in dB re 1 µm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoughnessTableConfig {
    /// CSV path, relative to the parameter file.
    pub file: PathBuf,
    pub abscissa: BandAbscissaKind,
}

/// Short-wave roughness joined to the long-wave spectrum.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoughnessConfig {
    pub rail: RailRoughnessKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rail_table: Option<RoughnessTableConfig>,
    #[serde(default = "wheel_none")]
    pub wheel: WheelRoughnessKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_table: Option<RoughnessTableConfig>,
    /// Wavelength (m) below which the roughness replaces the long-wave spectrum (default 1).
    #[serde(default = "default_crossover_m")]
    pub crossover_wavelength_m: f64,
}

fn wheel_none() -> WheelRoughnessKind {
    WheelRoughnessKind::None
}

fn default_crossover_m() -> f64 {
    crate::model::irregularity::DEFAULT_CROSSOVER_WAVELENGTH_M
}

/// Contact filter of a Hertzian patch: 2J₁(ka)/(ka) on the roughness amplitude.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactFilterConfig {
    pub enabled: bool,
    /// Patch semi-axis a in the rolling direction (m); absent: from Hertz theory with the
    /// static wheel load, `contact.wheel_radius_m` and `rail_crown_radius_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patch_half_length_m: Option<f64>,
    /// Transverse radius of the rail head crown (m, default 0.3: UIC60/CHN60 crown).
    #[serde(default = "default_crown_m")]
    pub rail_crown_radius_m: f64,
}

fn default_crown_m() -> f64 {
    0.3
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GridSpacing {
    Linear,
    Log,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackMethodKind {
    Symplectic,
    Fem,
}

/// Frequency grid and output options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisConfig {
    /// Lowest analysis frequency (Hz, default 1).
    pub fmin_hz: f64,
    /// Highest analysis frequency (Hz, default 1200).
    pub fmax_hz: f64,
    /// Number of frequencies (default 2400).
    pub points: usize,
    /// linear (default) or log spacing.
    pub spacing: GridSpacing,
    /// symplectic (default, infinite track) or fem (finite rail of `fem_spans` spans).
    pub track_method: TrackMethodKind,
    /// Spans of the finite-element rail (default 400).
    pub fem_spans: usize,
    /// Wheel 1 position within its span as a fraction of the spacing (default 0.5 = mid-span).
    pub contact_phase_fraction: f64,
    /// Rail sensor position relative to wheel 1, positive forward (m, default 0).
    pub sensor_offset_m: f64,
    /// Vehicle-frame outputs averaged over this many wheel phases within the span (default
    /// 1 = the single phase `contact_phase_fraction`, today's result bit for bit); N > 1
    /// averages the PSDs at phases contact_phase_fraction + j/N of the spacing, j = 0…N−1
    /// (docs/model.md, "Position averaging over the support period").
    pub position_average_phases: usize,
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        AnalysisConfig {
            fmin_hz: 1.0,
            fmax_hz: 1200.0,
            points: 2400,
            spacing: GridSpacing::Linear,
            track_method: TrackMethodKind::Symplectic,
            fem_spans: 400,
            contact_phase_fraction: 0.5,
            sensor_offset_m: 0.0,
            position_average_phases: 1,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    FreeOverhang,
    SupportedEnds,
}

/// Natural-frequency analysis of a finite rail.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModesConfig {
    /// Spans of the finite rail (default 40).
    pub spans: usize,
    /// Elements per span (default 4; even for free_overhang).
    pub elements_per_span: usize,
    /// free_overhang (default: half a span beyond the end supports) or supported_ends.
    pub boundary: BoundaryKind,
    /// Modes to report (default 20).
    pub count: usize,
    /// Fixed-point tolerance (Hz, default 0.1).
    pub tolerance_hz: f64,
    /// Iteration limit per mode (default 50).
    pub max_iterations: usize,
}

impl Default for ModesConfig {
    fn default() -> Self {
        ModesConfig {
            spans: 40,
            elements_per_span: 4,
            boundary: BoundaryKind::FreeOverhang,
            count: 20,
            tolerance_hz: 0.1,
            max_iterations: 50,
        }
    }
}
