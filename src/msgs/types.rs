//! Rust mirrors of the ROS 2 messages the node publishes, subscribes to and records.
//!
//! * `symtrack_msgs` (this repository's interface package, `msg/*.msg`): [`AccelerationBlock`],
//!   [`TrainPassage`], [`TrackState`], [`PsdBands`], [`SpectrumDeviation`],
//!   [`TrackStateEstimate`] (with [`ParameterEstimate`]);
//! * standard interfaces, reused rather than re-invented: `builtin_interfaces/Time` ([`Time`]),
//!   `std_msgs/Header` ([`Header`]), `diagnostic_msgs/{DiagnosticArray, DiagnosticStatus,
//!   KeyValue}`, `sensor_msgs/Imu` (one acceleration sample per message) with
//!   `geometry_msgs/{Quaternion, Vector3}`, `rcl_interfaces/Log` (what the node logs).
//!
//! Field order is the wire order (CDR has no field names). Each struct is declared through
//! `ros_message!`, which also records its `.msg` text, its fields with types derived from the
//! Rust types and its constants, so `tests/ros_msgs.rs` can compare them with the `.msg` files.
//! Every type implements [`RosMessage`] (CDR, schema); the live node adds the ros2-client
//! marker trait.

use super::message::{ConstInfo, FieldInfo, RosMessage, RosType};
use super::schema::{TypeInfo, schema_text};

macro_rules! ros_message {
    (
        $type_name:literal, $definition:expr;
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* pub $field:ident : $fty:ty ),* $(,)?
        }
        $( consts { $( $(#[$cmeta:meta])* $cname:ident : $cty:ty = $cval:expr ; )* } )?
    ) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq, ::serde::Serialize, ::serde::Deserialize)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $fty, )*
        }

        impl $name {
            $( $( $(#[$cmeta])* pub const $cname: $cty = $cval; )* )?
        }

        impl RosType for $name {
            fn ros_type() -> String {
                super::msgdef::short_name($type_name)
            }
        }

        impl RosMessage for $name {
            const TYPE_NAME: &'static str = $type_name;
            const DEFINITION: &'static str = $definition;
            fn fields() -> Vec<FieldInfo> {
                vec![$(FieldInfo { name: stringify!($field), ros_type: <$fty as RosType>::ros_type() }),*]
            }
            fn constants() -> Vec<ConstInfo> {
                vec![$($(ConstInfo {
                    name: stringify!($cname),
                    ros_type: <$cty as RosType>::ros_type(),
                    value: Self::$cname.to_string(),
                }),*)?]
            }
            fn type_info() -> &'static TypeInfo {
                static INFO: ::std::sync::OnceLock<TypeInfo> = ::std::sync::OnceLock::new();
                INFO.get_or_init(|| {
                    let schema = schema_text($type_name)
                        .expect("definitions of all crate message types and their dependencies are built in");
                    TypeInfo::ros2msg($type_name, schema)
                })
            }
        }

    };
}

// ---------------------------------------------------------------- standard interfaces

ros_message! {
    "builtin_interfaces/msg/Time", include_str!("defs/builtin_interfaces_Time.msg");
    /// `builtin_interfaces/Time`: seconds + nanoseconds since the Unix epoch.
    #[derive(Copy, Default, Eq, Hash, PartialOrd, Ord)]
    pub struct Time {
        /// [s] Whole seconds (may be negative).
        pub sec: i32,
        /// [ns] In `[0, 1e9)`, added to `sec`.
        pub nanosec: u32,
    }
}

impl Time {
    /// Time from signed nanoseconds since the epoch (`nanosec` always in `[0, 1e9)`).
    /// Saturates outside the `int32` seconds range.
    pub fn from_nanos(ns: i64) -> Time {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        if sec > i32::MAX as i64 {
            Time {
                sec: i32::MAX,
                nanosec: 999_999_999,
            }
        } else if sec < i32::MIN as i64 {
            Time {
                sec: i32::MIN,
                nanosec: 0,
            }
        } else {
            Time {
                sec: sec as i32,
                nanosec,
            }
        }
    }

    /// Signed nanoseconds since the epoch.
    pub fn to_nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// Unsigned nanoseconds (MCAP log/publish time), 0 for times before the epoch.
    pub fn to_unix_nanos(&self) -> u64 {
        self.to_nanos().max(0) as u64
    }
}

ros_message! {
    "std_msgs/msg/Header", include_str!("defs/std_msgs_Header.msg");
    /// `std_msgs/Header` (ROS 2: no `seq`).
    #[derive(Default, Eq, Hash)]
    pub struct Header {
        /// Acquisition time of the data.
        pub stamp: Time,
        /// Coordinate frame of the data.
        pub frame_id: String,
    }
}

ros_message! {
    "rcl_interfaces/msg/Log", include_str!("defs/rcl_interfaces_Log.msg");
    /// `rcl_interfaces/Log`: what the node says on `/rosout` (recorded with everything else).
    #[derive(Default, Eq, Hash)]
    pub struct Log {
        /// Time the record was produced.
        pub stamp: Time,
        /// One of the level constants.
        pub level: u8,
        /// Logger name (the node's base name).
        pub name: String,
        /// The message.
        pub msg: String,
        /// Source file.
        pub file: String,
        /// Function ("" if unknown).
        pub function: String,
        /// Source line.
        pub line: u32,
    }
    consts {
        /// Pedantic information.
        DEBUG: u8 = 10;
        /// Expected information.
        INFO: u8 = 20;
        /// May cause issues.
        WARN: u8 = 30;
        /// The node cannot resolve it.
        ERROR: u8 = 40;
        /// Impending shutdown.
        FATAL: u8 = 50;
    }
}

ros_message! {
    "diagnostic_msgs/msg/KeyValue", include_str!("defs/diagnostic_msgs_KeyValue.msg");
    /// `diagnostic_msgs/KeyValue`.
    #[derive(Default, Eq, Hash)]
    pub struct KeyValue {
        /// Value name.
        pub key: String,
        /// Value as text.
        pub value: String,
    }
}

ros_message! {
    "diagnostic_msgs/msg/DiagnosticStatus", include_str!("defs/diagnostic_msgs_DiagnosticStatus.msg");
    /// `diagnostic_msgs/DiagnosticStatus`.
    #[derive(Default, Eq, Hash)]
    pub struct DiagnosticStatus {
        /// One of [`Self::OK`], [`Self::WARN`], [`Self::ERROR`], [`Self::STALE`] (`byte`).
        pub level: u8,
        /// Component, convention `"node: component"`.
        pub name: String,
        /// Short summary.
        pub message: String,
        /// Hardware id, `""` if none.
        pub hardware_id: String,
        /// Further values.
        pub values: Vec<KeyValue>,
    }
    consts {
        /// Level OK.
        OK: u8 = 0;
        /// Level WARN.
        WARN: u8 = 1;
        /// Level ERROR.
        ERROR: u8 = 2;
        /// Level STALE (set by aggregators on time-outs).
        STALE: u8 = 3;
    }
}

ros_message! {
    "diagnostic_msgs/msg/DiagnosticArray", include_str!("defs/diagnostic_msgs_DiagnosticArray.msg");
    /// `diagnostic_msgs/DiagnosticArray`, published on `/diagnostics`.
    #[derive(Default, Eq, Hash)]
    pub struct DiagnosticArray {
        /// Stamp of the report.
        pub header: Header,
        /// One status per component.
        pub status: Vec<DiagnosticStatus>,
    }
}

ros_message! {
    "geometry_msgs/msg/Vector3", include_str!("defs/geometry_msgs_Vector3.msg");
    /// `geometry_msgs/Vector3`.
    #[derive(Copy, Default)]
    pub struct Vector3 {
        /// x component.
        pub x: f64,
        /// y component.
        pub y: f64,
        /// z component.
        pub z: f64,
    }
}

ros_message! {
    "geometry_msgs/msg/Quaternion", include_str!("defs/geometry_msgs_Quaternion.msg");
    /// `geometry_msgs/Quaternion`; `Default` is the identity (w = 1) like the `.msg` defaults.
    #[derive(Copy)]
    pub struct Quaternion {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
        /// w.
        pub w: f64,
    }
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

ros_message! {
    "sensor_msgs/msg/Imu", include_str!("defs/sensor_msgs_Imu.msg");
    /// `sensor_msgs/Imu`: one sample per message. The node reads `linear_acceleration` (m/s²);
    /// covariance element 0 = −1 marks a quantity as not provided.
    #[derive(Default)]
    pub struct Imu {
        /// Sample time and sensor frame.
        pub header: Header,
        /// Orientation.
        pub orientation: Quaternion,
        /// [rad²] Row major about x, y, z.
        pub orientation_covariance: [f64; 9],
        /// [rad/s] Angular velocity.
        pub angular_velocity: Vector3,
        /// [(rad/s)²] Row major about x, y, z.
        pub angular_velocity_covariance: [f64; 9],
        /// [m/s²] Linear acceleration.
        pub linear_acceleration: Vector3,
        /// [(m/s²)²] Row major x, y, z.
        pub linear_acceleration_covariance: [f64; 9],
    }
}

// ---------------------------------------------------------------- symtrack_msgs

ros_message! {
    "symtrack_msgs/msg/AccelerationBlock", include_str!("../../msg/msg/AccelerationBlock.msg");
    /// A block of consecutive samples from one axis of one wayside accelerometer.
    /// Sample `k` was taken at `header.stamp + k / sample_rate_hz`.
    #[derive(Default)]
    pub struct AccelerationBlock {
        /// `stamp`: acquisition time of `samples_mps2[0]`; `frame_id`: sensor frame.
        pub header: Header,
        /// Sensor channel id.
        pub sensor_id: String,
        /// One of `AXIS_*`.
        pub axis: u8,
        /// [Hz] Sampling rate, > 0.
        pub sample_rate_hz: f64,
        /// Block counter of this sensor, +1 per block.
        pub sequence: u64,
        /// [m/s²] Clipping level of the sensor chain; 0 = unknown.
        pub full_scale_mps2: f32,
        /// [m/s²] Acceleration samples, static offset removed.
        pub samples_mps2: Vec<f32>,
    }
    consts {
        /// Longitudinal (along the rail).
        AXIS_X: u8 = 0;
        /// Lateral.
        AXIS_Y: u8 = 1;
        /// Vertical.
        AXIS_Z: u8 = 2;
    }
}

ros_message! {
    "symtrack_msgs/msg/TrainPassage", include_str!("../../msg/msg/TrainPassage.msg");
    /// One train passing the monitored section.
    #[derive(Default)]
    pub struct TrainPassage {
        /// `stamp`: time the passage was detected.
        pub header: Header,
        /// Unique id of this passage (referenced by [`PsdBands`], [`SpectrumDeviation`]).
        pub passage_id: String,
        /// Operator's train number; `""` = unknown.
        pub train_id: String,
        /// Vehicle model key; `""` = unknown.
        pub vehicle_type: String,
        /// [m/s] Mean speed over the section.
        pub speed_mps: f64,
        /// One of `DIRECTION_*`.
        pub direction: u8,
        /// First axle over the first sensor.
        pub passage_start: Time,
        /// Last axle past the last sensor.
        pub passage_end: Time,
        /// [N] Static load per axle, first axle first; empty = unknown.
        pub axle_loads_n: Vec<f64>,
    }
    consts {
        /// Direction unknown.
        DIRECTION_UNKNOWN: u8 = 0;
        /// Increasing chainage.
        DIRECTION_UP: u8 = 1;
        /// Decreasing chainage.
        DIRECTION_DOWN: u8 = 2;
    }
}

ros_message! {
    "symtrack_msgs/msg/TrackState", include_str!("../../msg/msg/TrackState.msg");
    /// Slowly varying state of one track section.
    #[derive(Default)]
    pub struct TrackState {
        /// `stamp`: time the state was measured or last changed.
        pub header: Header,
        /// Track section id.
        pub section_id: String,
        /// [°C] Rail pad temperature; NaN = not measured.
        pub pad_temperature_c: f64,
        /// Energy-harvesting generators fitted to the rails.
        pub generator_installed: bool,
        /// `"aar1"`..`"aar6"`, `"german_low"`, `"german_high"`; `""` = unknown.
        pub irregularity_class: String,
    }
}

ros_message! {
    "symtrack_msgs/msg/PsdBands", include_str!("../../msg/msg/PsdBands.msg");
    /// Band PSDs of one channel for one passage: the prediction with its bounds and, on the
    /// measured-bands topic, the measured band PSDs. All arrays have one entry per band
    /// (`measured_psd` is empty on predicted bands).
    #[derive(Default)]
    pub struct PsdBands {
        /// `stamp`: time of the prediction.
        pub header: Header,
        /// [`TrainPassage::passage_id`].
        pub passage_id: String,
        /// Sensor channel ([`AccelerationBlock::sensor_id`]).
        pub channel: String,
        /// [Hz] Exact band centre frequencies.
        pub band_centre_hz: Vec<f64>,
        /// [Hz] Lower band edges.
        pub band_lower_hz: Vec<f64>,
        /// [Hz] Upper band edges.
        pub band_upper_hz: Vec<f64>,
        /// [(m/s²)²/Hz] Band-averaged predicted PSD.
        pub predicted_psd: Vec<f64>,
        /// [(m/s²)²/Hz] Lower bound of the prediction.
        pub lower_psd: Vec<f64>,
        /// [(m/s²)²/Hz] Upper bound of the prediction.
        pub upper_psd: Vec<f64>,
        /// [(m/s²)²/Hz] Band-averaged measured PSD; empty on predicted bands.
        pub measured_psd: Vec<f64>,
    }
}

ros_message! {
    "symtrack_msgs/msg/SpectrumDeviation", include_str!("../../msg/msg/SpectrumDeviation.msg");
    /// Measured vs predicted band PSDs of one channel for one passage and the verdict. All
    /// arrays have one entry per band.
    #[derive(Default)]
    pub struct SpectrumDeviation {
        /// `stamp`: time of the evaluation.
        pub header: Header,
        /// [`TrainPassage::passage_id`].
        pub passage_id: String,
        /// [`AccelerationBlock::sensor_id`].
        pub sensor_id: String,
        /// [Hz] Exact band centre frequencies.
        pub band_centre_hz: Vec<f64>,
        /// [Hz] Lower band edges.
        pub band_lower_hz: Vec<f64>,
        /// [Hz] Upper band edges.
        pub band_upper_hz: Vec<f64>,
        /// [(m/s²)²/Hz] Band-averaged measured PSD.
        pub measured_psd: Vec<f64>,
        /// [(m/s²)²/Hz] Band-averaged predicted PSD; NaN = no valid prediction.
        pub predicted_psd: Vec<f64>,
        /// [dB] `10 log10(measured / predicted)`; NaN = not computed.
        pub ratio_db: Vec<f64>,
        /// [dB] Lower acceptance bound; NaN = not tested.
        pub lower_bound_db: Vec<f64>,
        /// [dB] Upper acceptance bound; NaN = not tested.
        pub upper_bound_db: Vec<f64>,
        /// Per band, one of `FLAG_*`.
        pub flag: Vec<u8>,
        /// Per band, one of `SEVERITY_*`.
        pub severity: Vec<u8>,
        /// Bands tested.
        pub n_tested: u32,
        /// Bands flagged LOW or HIGH.
        pub n_flagged: u32,
        /// Worst severity, one of `SEVERITY_*`.
        pub verdict: u8,
    }
    consts {
        /// Within the bounds.
        FLAG_CONSISTENT: u8 = 0;
        /// Significantly below the prediction.
        FLAG_LOW: u8 = 1;
        /// Significantly above the prediction.
        FLAG_HIGH: u8 = 2;
        /// Fewer than 2 full Welch bins: not tested.
        FLAG_UNRESOLVED: u8 = 3;
        /// Outside the usable band or no valid prediction: not tested.
        FLAG_EXCLUDED: u8 = 4;
        /// = `DiagnosticStatus::OK`.
        SEVERITY_OK: u8 = 0;
        /// = `DiagnosticStatus::WARN`.
        SEVERITY_WARN: u8 = 1;
        /// = `DiagnosticStatus::ERROR`.
        SEVERITY_ERROR: u8 = 2;
    }
}

ros_message! {
    "symtrack_msgs/msg/ParameterEstimate", include_str!("../../msg/msg/ParameterEstimate.msg");
    /// One identified track-state parameter with its confidence interval.
    #[derive(Default)]
    pub struct ParameterEstimate {
        /// Parameter name (`"k0_scale"`, `"pad_k0"`).
        pub name: String,
        /// Maximum-likelihood estimate, in `unit`.
        pub value: f64,
        /// Lower end of the interval, in `unit`; −∞ = open.
        pub lower: f64,
        /// Upper end of the interval, in `unit`; +∞ = open.
        pub upper: f64,
        /// SI unit (`"1"` = dimensionless).
        pub unit: String,
    }
}

ros_message! {
    "symtrack_msgs/msg/TrackStateEstimate", include_str!("../../msg/msg/TrackStateEstimate.msg");
    /// The track state identified from one passage relative to the declared state, and the
    /// likelihood-ratio test of "as declared" against "changed".
    #[derive(Default)]
    pub struct TrackStateEstimate {
        /// `stamp`: time of the evaluation.
        pub header: Header,
        /// [`TrackState::section_id`] (`""` = none received).
        pub section_id: String,
        /// [`TrainPassage::passage_id`].
        pub passage_id: String,
        /// Sensors whose spectra entered the fit.
        pub sensor_ids: Vec<String>,
        /// Identified parameters with their intervals.
        pub estimates: Vec<ParameterEstimate>,
        /// [1] Confidence of the intervals.
        pub interval_confidence: f64,
        /// The declared state has the generator on the rail.
        pub declared_generator: bool,
        /// The best state has the generator on the rail.
        pub generator_present: bool,
        /// [1] 2 × log-likelihood ratio, best state against declared.
        pub glrt_statistic: f64,
        /// [1] Rejection threshold (χ²₁ quantile).
        pub glrt_threshold: f64,
        /// [1] Per-passage false-alarm probability of the threshold.
        pub false_alarm_probability: f64,
        /// [1] χ²₁ tail probability of `glrt_statistic`; NaN = not identified.
        pub p_value: f64,
        /// One of `DECISION_*`.
        pub decision: u8,
        /// [1] Across-passage (CUSUM) statistic; NaN = not computed.
        pub sequential_statistic: f64,
        /// [1] Mean Gamma deviance per bin at the estimate (≈ 1 = good fit).
        pub deviance_per_bin: f64,
        /// [1] Welch bins used.
        pub n_bins: u32,
        /// Why not identified; `""` otherwise.
        pub message: String,
    }
    consts {
        /// The test accepts the declared state.
        DECISION_AS_DECLARED: u8 = 0;
        /// The test rejects it: the track changed.
        DECISION_CHANGED: u8 = 1;
        /// No estimate (see `message`).
        DECISION_NOT_IDENTIFIED: u8 = 2;
    }
}
